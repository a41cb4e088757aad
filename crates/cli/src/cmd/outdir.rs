//! Output paths checked before a run (exit 2): an output file that is a folder, an output folder
//! that is a file. Without these the run would go to the end and fail when renaming its results.

use crate::exit::Exit;
use std::path::Path;

/// Refuse an output folder `dir` (given with `flag`) when it, or the first of its ancestors that
/// exists, is not a folder: the folder could not be created.
pub(crate) fn refuse_non_folder(flag: &str, given: &Path, dir: &Path) -> Result<(), Exit> {
    let Some(there) = dir.ancestors().find(|a| a.exists()) else {
        return Ok(());
    };
    if there.is_dir() {
        return Ok(());
    }
    Err(Exit::bad_input(format!(
        "{flag} `{}`: `{}` is a file, not a folder",
        given.display(),
        there.display()
    )))
}

/// Refuse output files that exist as folders (`flag` names the option they come from): the result
/// could not be renamed into place.
pub(crate) fn refuse_folders<P: AsRef<Path>>(flag: &str, files: &[P]) -> Result<(), Exit> {
    for f in files {
        let f = f.as_ref();
        if f.is_dir() {
            return Err(Exit::bad_input(format!(
                "{flag}: the output file `{}` is a folder",
                f.display()
            )));
        }
    }
    Ok(())
}
