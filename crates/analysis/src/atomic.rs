//! Atomic result files: everything is written under a hidden temporary name in the destination's folder
//! and renamed into place only when complete, so a reader never sees half a file, a killed or failed
//! run leaves the previous version (or nothing) and never a truncated file under the final name.
//!
//! The temporary name of `dir/out.csv` is `dir/.out.csv.tmp-<pid>.csv`: hidden (shell globs such as
//! `*.csv` skip it), unique per process, in the same folder (so `rename` is atomic on POSIX), and with
//! the destination's extension kept (writers that pick the format from the extension, like plotters'
//! PNG encoder, work on it unchanged).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name for `path` (see the module documentation).
pub fn temp_path(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let mut tmp = format!(".{name}.tmp-{}", std::process::id());
    if let Some(ext) = path.extension() {
        tmp.push('.');
        tmp.push_str(&ext.to_string_lossy());
    }
    dir.join(tmp)
}

/// Flush `tmp` to stable storage and rename it to `path`; on failure `tmp` is removed.
pub fn commit(tmp: &Path, path: &Path) -> io::Result<()> {
    let r = File::open(tmp)
        .and_then(|f| f.sync_all())
        .and_then(|()| std::fs::rename(tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// Write `contents` to `path` atomically (temporary file, sync, rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(contents)?;
    f.commit()
}

/// `dir/name.partial.ext` for `dir/name.ext`: where an incomplete result (an interrupted or failed run)
/// is renamed, so that it is never mistaken for a complete file under the final name.
pub fn partial_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}.partial.{}", ext.to_string_lossy()),
        None => format!("{stem}.partial"),
    };
    path.with_file_name(name)
}

/// A buffered file written under [`temp_path`] and renamed to its final name by [`AtomicFile::commit`].
/// Dropped without `commit` (an error, a panic, an early return), it removes the temporary file.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Create the temporary file for `path` (the folder must exist).
    pub fn create(path: &Path) -> io::Result<Self> {
        let tmp = temp_path(path);
        let f = File::create(&tmp)?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            out: Some(BufWriter::with_capacity(1 << 16, f)),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush, sync and rename into place. On error the temporary file is removed and the final path is
    /// untouched.
    pub fn commit(self) -> io::Result<()> {
        let path = self.path.clone();
        self.commit_as(&path)
    }

    /// Like [`AtomicFile::commit`], but rename to `path` instead of the name given at creation (for
    /// example `out.partial.csv` for an interrupted run; `path` should be in the same folder).
    pub fn commit_as(mut self, path: &Path) -> io::Result<()> {
        let out = self.out.take().expect("AtomicFile committed once");
        let r = out
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&self.tmp, path));
        if r.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        r
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out
            .as_mut()
            .expect("AtomicFile written after commit")
            .write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.out
            .as_mut()
            .expect("AtomicFile written after commit")
            .write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out.as_mut().map_or(Ok(()), |o| o.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(out) = self.out.take() {
            // Not committed: discard the buffered bytes and the temporary file.
            let (_file, _unflushed) = out.into_parts();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("emt-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn temp_name_is_hidden_beside_and_keeps_the_extension() {
        let t = temp_path(Path::new("out/levels.png"));
        assert_eq!(
            t,
            PathBuf::from(format!("out/.levels.png.tmp-{}.png", std::process::id()))
        );
        assert_eq!(
            temp_path(Path::new("x")),
            PathBuf::from(format!(".x.tmp-{}", std::process::id()))
        );
    }

    #[test]
    fn partial_names() {
        assert_eq!(
            partial_path(Path::new("o/w.csv")),
            PathBuf::from("o/w.partial.csv")
        );
        assert_eq!(partial_path(Path::new("w")), PathBuf::from("w.partial"));
    }

    #[test]
    fn nothing_under_the_final_name_until_commit() {
        let d = dir("commit");
        let p = d.join("a.csv");
        std::fs::write(&p, "old\n").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(&vec![b'x'; 200_000]).unwrap();
        // Mid-write: the old file is intact, the new bytes are only under the temporary name.
        assert_eq!(std::fs::read(&p).unwrap(), b"old\n");
        assert_eq!(listing(&d).len(), 2);
        f.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap().len(), 200_000);
        assert_eq!(listing(&d), ["a.csv"]);
    }

    #[test]
    fn dropped_without_commit_leaves_the_old_file_and_no_temp() {
        let d = dir("drop");
        let p = d.join("b.json");
        std::fs::write(&p, "old\n").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(&vec![b'y'; 100_000]).unwrap();
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"old\n");
        assert_eq!(listing(&d), ["b.json"]);
        write_atomic(&p, b"new\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new\n");
        assert_eq!(listing(&d), ["b.json"]);
    }

    #[test]
    fn missing_folder_is_an_error_naming_nothing_created() {
        let d = dir("missing");
        assert!(AtomicFile::create(&d.join("no/such/c.csv")).is_err());
        assert!(write_atomic(&d.join("no/c.csv"), b"x").is_err());
        assert!(listing(&d).is_empty());
    }
}
