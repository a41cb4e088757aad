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
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Past this many bytes since the last request, a large result file asks its write-back thread
/// to sync what has been written so far, so that the sync of [`AtomicFile::commit`] finds little
/// left to write (the write-back goes on while the run computes the next rows).
const EARLY_SYNC_BYTES: u64 = 4 << 20;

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
    /// Bytes written since the last early-sync request.
    since_sync: u64,
    /// The write-back thread of a large file (started at its first [`EARLY_SYNC_BYTES`]).
    syncer: Option<Syncer>,
}

/// A thread that syncs a file's data whenever asked, while the writer goes on writing.
#[derive(Debug)]
struct Syncer {
    /// A request to sync (a full channel: a sync is under way and one more is queued).
    tx: SyncSender<()>,
    /// The thread; its result is the first failed sync.
    handle: JoinHandle<io::Result<()>>,
}

impl Syncer {
    fn start(f: &File) -> io::Result<Syncer> {
        let f = f.try_clone()?;
        let (tx, rx) = sync_channel::<()>(1);
        let handle = std::thread::Builder::new()
            .name("emt-writeback".into())
            .spawn(move || {
                for () in rx {
                    f.sync_data()?;
                }
                Ok(())
            })?;
        Ok(Syncer { tx, handle })
    }

    /// Stop the thread and return its first error.
    fn stop(self) -> io::Result<()> {
        drop(self.tx);
        self.handle
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the write-back thread panicked")))
    }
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
            since_sync: 0,
            syncer: None,
        })
    }

    /// Count `n` bytes written; past [`EARLY_SYNC_BYTES`], ask the write-back thread (started the
    /// first time) to sync what the file holds so far.
    fn count(&mut self, n: usize) {
        self.since_sync += n as u64;
        if self.since_sync < EARLY_SYNC_BYTES {
            return;
        }
        self.since_sync = 0;
        if self.syncer.is_none() {
            // (an optimisation only: a thread that cannot start leaves the sync to the commit)
            let out = self.out.as_ref().expect("AtomicFile written after commit");
            self.syncer = Syncer::start(out.get_ref()).ok();
        }
        if let Some(s) = &self.syncer {
            match s.tx.try_send(()) {
                // busy: the queued request covers these bytes too
                Ok(()) | Err(TrySendError::Full(())) => {}
                // the thread ended on a failed sync: its error comes with the commit
                Err(TrySendError::Disconnected(())) => {}
            }
        }
    }

    /// Flush the buffer and stop the write-back thread: the file is complete, not yet synced.
    fn finish_writes(&mut self) -> io::Result<File> {
        let out = self.out.take().expect("AtomicFile committed once");
        let f = out.into_inner().map_err(|e| e.into_error());
        let s = self.syncer.take().map_or(Ok(()), Syncer::stop);
        let f = f?;
        s?;
        Ok(f)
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
        let r = self
            .finish_writes()
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&self.tmp, path));
        if r.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        r
    }

    /// Commit `self` as `path` and then `second` under its own name, the two syncs at once (a
    /// pair such as a COMTRADE `.dat` and its `.cfg`: one wait for the storage instead of two);
    /// `self` is renamed first. The error says which file failed (0: `self`, 1: `second`); on any
    /// error neither is left in place (if the second rename fails, the first's new file is
    /// removed: a `.dat` without its `.cfg` is no result).
    pub fn commit_pair(
        mut self,
        path: &Path,
        mut second: AtomicFile,
    ) -> Result<(), (usize, io::Error)> {
        let a = self.finish_writes();
        let b = second.finish_writes();
        let (a, b) = std::thread::scope(|s| {
            let hb = s.spawn(move || b.and_then(|f| f.sync_all()));
            let a = a.and_then(|f| f.sync_all());
            let b = hb
                .join()
                .unwrap_or_else(|_| Err(io::Error::other("the sync thread panicked")));
            (a, b)
        });
        let r = a
            .map_err(|e| (0, e))
            .and_then(|()| b.map_err(|e| (1, e)))
            .and_then(|()| std::fs::rename(&self.tmp, path).map_err(|e| (0, e)))
            .and_then(|()| {
                std::fs::rename(&second.tmp, &second.path).map_err(|e| {
                    let _ = std::fs::remove_file(path);
                    (1, e)
                })
            });
        if r.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
            let _ = std::fs::remove_file(&second.tmp);
        }
        r
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self
            .out
            .as_mut()
            .expect("AtomicFile written after commit")
            .write(buf)?;
        self.count(n);
        Ok(n)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.out
            .as_mut()
            .expect("AtomicFile written after commit")
            .write_all(buf)?;
        self.count(buf.len());
        Ok(())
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
            if let Some(s) = self.syncer.take() {
                let _ = s.stop();
            }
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

    #[test]
    fn a_large_file_is_synced_while_it_is_written_and_committed_whole() {
        let d = dir("early");
        let p = d.join("big.dat");
        let mut f = AtomicFile::create(&p).unwrap();
        let block: Vec<u8> = (0..1 << 16).map(|k| (k % 251) as u8).collect();
        let n = (3 * EARLY_SYNC_BYTES as usize) / block.len() + 1;
        for _ in 0..n {
            f.write_all(&block).unwrap();
        }
        assert!(f.syncer.is_some(), "the write-back thread started");
        f.commit().unwrap();
        let got = std::fs::read(&p).unwrap();
        assert_eq!(got.len(), n * block.len());
        assert!(got.chunks(block.len()).all(|c| c == &block[..]));
        assert_eq!(listing(&d), ["big.dat"]);
    }

    #[test]
    fn a_pair_is_committed_together_or_not_at_all() {
        let d = dir("pair");
        let (a, b) = (d.join("x.dat"), d.join("x.cfg"));
        let mut fa = AtomicFile::create(&a).unwrap();
        let mut fb = AtomicFile::create(&b).unwrap();
        fa.write_all(b"data").unwrap();
        fb.write_all(b"config").unwrap();
        fa.commit_pair(&a, fb).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"data");
        assert_eq!(std::fs::read(&b).unwrap(), b"config");
        // the second's folder gone before the commit: an error for it, neither renamed
        let sub = d.join("sub");
        std::fs::create_dir_all(&sub).unwrap();
        let (a2, b2) = (d.join("y.dat"), sub.join("y.cfg"));
        let mut fa = AtomicFile::create(&a2).unwrap();
        let mut fb = AtomicFile::create(&b2).unwrap();
        fa.write_all(b"data").unwrap();
        fb.write_all(b"config").unwrap();
        std::fs::remove_dir_all(&sub).unwrap();
        let (which, _) = fa.commit_pair(&a2, fb).unwrap_err();
        assert_eq!(which, 1);
        assert!(!a2.exists());
        assert_eq!(listing(&d), ["x.cfg", "x.dat"]);
    }
}
