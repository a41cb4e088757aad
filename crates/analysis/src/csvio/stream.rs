//! The streaming [`CsvWriter`]: rows in blocks to one or two formatting threads, texts written in
//! block order by a writer thread (early `fdatasync`s), renamed into place at the end. Knows nothing
//! of where rows come from (no simulation types); spells no number itself (`number` does).

use super::number::format_rows;
use crate::atomic::AtomicFile;
use crate::error::{io_err, Error, Result};
use crate::rowblocks::{block_rows, Blocks, Producer};
use crate::writer::RowSink;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Bytes of CSV text between two early syncs of the file being written: the sync before the final
/// rename (`AtomicFile::commit`) then finds little left to do.
const SYNC_EVERY: usize = 16 << 20;

/// Formatting threads: two when the machine has at least two cores (the producer, e.g. a step loop,
/// and two formatters share them: formatting 8 numbers costs about as much as a small network's
/// step), else one. The file does not depend on it.
fn csv_formatters() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Where the text goes: a file under its temporary name, or a stream (standard output).
enum Output {
    /// A file, renamed into place by `finish`.
    File(AtomicFile),
    /// A stream, flushed at the end; `finish_partial` appends the note and ignores the path.
    Stream(Box<dyn Write + Send>),
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Output::File(f) => f.write(buf),
            Output::Stream(s) => s.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        match self {
            Output::File(f) => f.write_all(buf),
            Output::Stream(s) => s.write_all(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Output::File(f) => f.flush(),
            Output::Stream(s) => s.flush(),
        }
    }
}

/// A formatter's texts (buffer, length) in, and the emptied buffers back to it.
type Texts = (Receiver<(Vec<u8>, usize)>, Sender<Vec<u8>>);

/// The threads of a running writer.
struct Threads {
    /// The writer thread: the output, flushed, or its first write error (the output is then
    /// dropped: a file's temporary name is gone).
    writer: JoinHandle<io::Result<Output>>,
    /// The formatting threads and the sync thread.
    helpers: Vec<JoinHandle<()>>,
}

/// A streaming CSV writer: the header `time,<names...>` (a name with a comma or quote quoted), then
/// one line per [`RowSink::write_row`], numbers in a [`NumberStyle`]. A file goes to a temporary name
/// renamed to its path by [`RowSink::finish`] (see [`crate::atomic`]); a writer dropped before
/// `finish` leaves no file. A write error stops the writer: the next `write_row` (or `end_rows`,
/// `finish`) returns it.
pub struct CsvWriter {
    /// The producing side (closed once the rows are ended).
    producer: Producer,
    /// The running threads; `None` once joined.
    threads: Option<Threads>,
    /// The output once the threads have ended without error, until `finish`.
    out: Option<Output>,
    /// The file (for error messages; `standard output` for a stream).
    path: PathBuf,
}

/// The header line `time,<names...>\n`; a name with a comma or a quote is quoted.
fn header(names: &[&str]) -> Result<Vec<u8>> {
    let mut h = String::from("time");
    for n in names {
        if n.contains(['\n', '\r']) {
            return Err(Error::InvalidParameter {
                name: "channel name",
                message: format!("`{n}` contains a newline"),
            });
        }
        h.push(',');
        if n.contains([',', '"']) {
            h.push('"');
            h.push_str(&n.replace('"', "\"\""));
            h.push('"');
        } else {
            h.push_str(n);
        }
    }
    h.push('\n');
    Ok(h.into_bytes())
}

fn spawn<T: Send + 'static>(
    name: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> io::Result<JoinHandle<T>> {
    std::thread::Builder::new().name(name.into()).spawn(f)
}

impl CsvWriter {
    /// Create `path` (under its temporary name) for rows of `names`, numbers as
    /// [`crate::format_number`] spells them. Names must not contain newlines.
    pub fn create(path: &Path, names: &[&str]) -> Result<Self> {
        let header = header(names)?;
        let f = AtomicFile::create(path).map_err(io_err(path))?;
        let synced = crate::atomic::temp_path(path);
        let out = Output::File(f);
        Self::start(
            out,
            path,
            header,
            names.len(),
            (csv_formatters(), block_rows(names.len() + 1)),
            Some(&synced),
        )
    }

    /// A writer to a stream (standard output): no temporary name; `finish` flushes, and
    /// `finish_partial` appends the note line and ignores its path.
    pub fn to_stream(out: Box<dyn Write + Send>, names: &[&str]) -> Result<Self> {
        let header = header(names)?;
        let path = Path::new("standard output");
        let out = Output::Stream(out);
        let threads = (csv_formatters(), block_rows(names.len() + 1));
        Self::start(out, path, header, names.len(), threads, None)
    }

    /// Start the threads: `formatters` formatting threads (at least one) taking blocks of `rows`
    /// rows (`threads` is the pair `(formatters, rows)`), the writer thread, and
    /// with `synced` (the path of the file `out` writes) a thread that asks the kernel every
    /// [`SYNC_EVERY`] bytes to write the file's data to disk while the rows go on; errors of these
    /// early syncs are left to the final one.
    fn start(
        out: Output,
        path: &Path,
        header: Vec<u8>,
        n: usize,
        threads: (usize, usize),
        synced: Option<&Path>,
    ) -> Result<Self> {
        let width = n + 1;
        let (formatters, rows) = (threads.0.max(1), threads.1);
        let stop = Arc::new(AtomicBool::new(false));
        let (back_tx, back_rx) = channel::<Vec<f64>>();
        let mut helpers = Vec::new();
        // at most one sync request waits; more while a sync runs are dropped (the next covers them)
        let (sync_tx, sync_rx) = sync_channel::<()>(1);
        let mut sync_tx = Some(sync_tx);
        match synced.and_then(|p| std::fs::File::open(p).ok()) {
            Some(f) => helpers.push(
                spawn("emt-csv-sync", move || {
                    for () in sync_rx {
                        let _ = f.sync_data();
                    }
                })
                .map_err(io_err(path))?,
            ),
            None => sync_tx = None,
        }
        // formatter k: blocks k, k + F, k + 2F, ... in; their texts (buffer, length) out, in order
        let mut block_txs = Vec::with_capacity(formatters);
        let mut texts = Vec::with_capacity(formatters);
        for _ in 0..formatters {
            let (block_tx, block_rx) = sync_channel::<Vec<f64>>(2);
            let (text_tx, text_rx) = sync_channel::<(Vec<u8>, usize)>(2);
            let (spare_tx, spare_rx) = channel::<Vec<u8>>();
            let back = back_tx.clone();
            let f = move || {
                let mut num = zmij::Buffer::new();
                for mut block in block_rx {
                    let mut text = spare_rx.try_recv().unwrap_or_default();
                    let len = format_rows(&block, width, &mut text, &mut num);
                    block.clear();
                    let _ = back.send(block);
                    if text_tx.send((text, len)).is_err() {
                        break;
                    }
                }
            };
            helpers.push(spawn("emt-csv-format", f).map_err(io_err(path))?);
            block_txs.push(block_tx);
            texts.push((text_rx, spare_tx));
        }
        drop(back_tx);
        let stop_w = Arc::clone(&stop);
        let writer = spawn("emt-csv-write", move || {
            write_texts(out, &header, texts, sync_tx, &stop_w)
        })
        .map_err(io_err(path))?;
        Ok(CsvWriter {
            producer: Producer::new(Blocks::new(width, rows, block_txs, back_rx), stop, n),
            threads: Some(Threads { writer, helpers }),
            out: None,
            path: path.to_path_buf(),
        })
    }

    /// The error to report once the writer has stopped: its own, from [`RowSink::end_rows`].
    fn stopped(&mut self) -> Error {
        match self.end_rows() {
            Err(e) => e,
            Ok(()) => Error::Io {
                path: self.path.clone(),
                source: io::Error::other("the CSV writer stopped"),
            },
        }
    }
}

/// The writer thread: the header, then the formatters' texts in block order (the first formatter
/// with nothing more ends the file); a write error sets `stop` (the producer stops at its next row)
/// and the formatters drain what was sent.
fn write_texts(
    mut out: Output,
    header: &[u8],
    texts: Vec<Texts>,
    sync_tx: Option<SyncSender<()>>,
    stop: &AtomicBool,
) -> io::Result<Output> {
    let mut err = out.write_all(header).err();
    if err.is_some() {
        stop.store(true, Ordering::Relaxed);
    }
    let mut unsynced = 0;
    for k in (0..texts.len()).cycle() {
        let Ok((text, len)) = texts[k].0.recv() else {
            break;
        };
        if err.is_none() {
            if let Err(e) = out.write_all(&text[..len]) {
                err = Some(e);
                stop.store(true, Ordering::Relaxed);
            }
            unsynced += len;
            if unsynced >= SYNC_EVERY {
                if let Some(tx) = &sync_tx {
                    let _ = tx.try_send(());
                }
                unsynced = 0;
            }
        }
        let _ = texts[k].1.send(text);
    }
    drop(sync_tx);
    drop(texts);
    if err.is_none() {
        if let Err(e) = out.flush() {
            err = Some(e);
        }
    }
    match err {
        None => Ok(out),
        Some(e) => Err(e),
    }
}

impl RowSink for CsvWriter {
    #[inline]
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        if !self.producer.push(t, values)? {
            return Err(self.stopped());
        }
        Ok(())
    }

    fn write_rows(&mut self, n: usize, rows: &[f64]) -> Result<()> {
        if !self.producer.push_rows(n, rows)? {
            return Err(self.stopped());
        }
        Ok(())
    }

    fn end_rows(&mut self) -> Result<()> {
        if !self.producer.close() {
            return Ok(());
        }
        let Some(th) = self.threads.take() else {
            return Ok(());
        };
        let r = th
            .writer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the CSV writer thread panicked")));
        for h in th.helpers {
            let _ = h.join();
        }
        self.out = Some(r.map_err(io_err(&self.path))?);
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.end_rows()?;
        match self.out.take() {
            Some(Output::File(f)) => f.commit().map_err(io_err(&self.path)),
            Some(Output::Stream(mut s)) => s.flush().map_err(io_err(&self.path)),
            None => Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice or after a write error".into(),
            }),
        }
    }

    fn finish_partial(&mut self, path: &Path, note: &str) -> Result<()> {
        self.end_rows()?;
        let line = format!("# incomplete: {}\n", note.replace('\n', " "));
        match self.out.take() {
            Some(Output::File(mut f)) => f
                .write_all(line.as_bytes())
                .and_then(|()| f.commit_as(path))
                .map_err(io_err(path)),
            Some(Output::Stream(mut s)) => {
                let _ = s.write_all(line.as_bytes()).and_then(|()| s.flush());
                Ok(())
            }
            None => Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice or after a write error".into(),
            }),
        }
    }
}

impl Drop for CsvWriter {
    /// Not finished: stop the threads; a file's temporary name is removed.
    fn drop(&mut self) {
        let _ = self.end_rows();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("emt-analysis-stream-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    /// A disk with room for `.0` more bytes: then every write fails with ENOSPC.
    struct FullAfter(usize);

    impl Write for FullAfter {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if self.0 == 0 {
                return Err(io::Error::from_raw_os_error(28));
            }
            let n = b.len().min(self.0);
            self.0 -= n;
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// A stream whose bytes the test reads back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// The writer stops the producer (`write_row` fails) and hands back the ENOSPC error once
    /// the writer thread fails, instead of panicking or carrying on.
    #[test]
    fn a_full_disk_stops_the_rows_and_returns_the_error() {
        let mut w = CsvWriter::to_stream(Box::new(FullAfter(50_000)), &["v(a)"]).unwrap();
        let limit = 10_000_000u64;
        let mut k = 0u64;
        let e = loop {
            match w.write_row(k as f64 * 1e-6, &[1.0]) {
                Ok(()) => k += 1,
                Err(e) => break e,
            }
            assert!(k < limit, "the writer never stopped the rows");
        };
        let Error::Io { source, .. } = e else {
            panic!("{e}")
        };
        assert_eq!(source.raw_os_error(), Some(28), "{source}");
        assert_eq!(source.kind(), io::ErrorKind::StorageFull);
        assert!(w.finish().is_err());
    }

    /// One, two or three formatting threads and any block size (one row, 7 rows, the bound's 4096)
    /// write the same bytes: the rows in order, the header first, over many blocks and a last
    /// partial one.
    #[test]
    fn the_file_does_not_depend_on_the_formatter_count() {
        let labels = ["v(a)", "i(\"x\",y)", "v(c)"];
        let rows = 3 * crate::rowblocks::BLOCK_ROWS + 123;
        // the values of row k: the third column has zeros and non-finite values now and then, in
        // either place of the pairs the formatter converts together
        let values = |k: usize| {
            let t = k as f64 * 1e-6;
            let special = [
                0.0,
                f64::NAN,
                f64::INFINITY,
                -f64::INFINITY,
                -0.0,
                0.5,
                1e300,
            ];
            let c = if k % 3 == 0 {
                special[k / 3 % 7]
            } else {
                -t * 1e5
            };
            let a = if k % 11 == 0 {
                special[k % 7]
            } else {
                (t * 314.159).sin() * 8980.0
            };
            [a, 1.0 / (k as f64 + 0.5), c]
        };
        let write = |formatters: usize, block: usize| -> Vec<u8> {
            let s = Shared::default();
            let header = header(&labels).unwrap();
            let out = Output::Stream(Box::new(s.clone()));
            let p = Path::new("test");
            let mut w = CsvWriter::start(out, p, header, 3, (formatters, block), None).unwrap();
            for k in 2..rows {
                w.write_row(k as f64 * 1e-6, &values(k)).unwrap();
            }
            w.finish().unwrap();
            let b = s.0.lock().unwrap().clone();
            b
        };
        assert_eq!(block_rows(4), crate::rowblocks::BLOCK_ROWS);
        let one = write(1, block_rows(4));
        let text = std::str::from_utf8(&one).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "time,v(a),\"i(\"\"x\"\",y)\",v(c)");
        assert_eq!(lines.len(), 1 + rows - 2);
        for (k, l) in lines[1..].iter().enumerate() {
            let t = (k + 2) as f64 * 1e-6;
            let want: Vec<String> = [t]
                .iter()
                .chain(&values(k + 2))
                .map(|&v| super::super::number::format_number(v))
                .collect();
            assert_eq!(*l, want.join(","), "row {k}");
        }
        assert_eq!(write(2, block_rows(4)), one);
        assert_eq!(write(3, block_rows(4)), one);
        for block in [1, 7, 4095] {
            assert_eq!(write(1, block), one, "{block} rows per block");
            assert_eq!(write(2, block), one, "{block} rows per block");
        }
    }

    /// The rows of the shortest style are ryu's shortest text of every value (random bit patterns,
    /// non-finite ones included, spelled `nan`, `inf`, `-inf`), and read back as the same doubles.
    #[test]
    fn rows_are_ryus_shortest_text() {
        let p = tmp("ryu.csv");
        let mut cw = CsvWriter::create(&p, &["a", "b", "c"]).unwrap();
        let mut ryu_buf = ryu::Buffer::new();
        let mut want = String::from("time,a,b,c\n");
        let mut z = 0x9e37_79b9_7f4a_7c15u64;
        let mut rows = Vec::new();
        let spell = |v: f64, r: &mut ryu::Buffer| -> String {
            if v.is_nan() {
                "nan".into()
            } else {
                r.format(v).to_string()
            }
        };
        for k in 0..20_000u64 {
            let mut vals = [0.0; 3];
            for v in &mut vals {
                z ^= z << 13;
                z ^= z >> 7;
                z ^= z << 17;
                *v = f64::from_bits(z);
            }
            if k % 100 == 0 {
                vals[1] = [
                    f64::NAN,
                    f64::INFINITY,
                    -f64::INFINITY,
                    1e21,
                    0.0,
                    1e16,
                    9999999999999998.0,
                    -1.5e16,
                    1e15,
                ][(k / 100 % 9) as usize];
            }
            let t = k as f64 * 1e-6;
            cw.write_row(t, &vals).unwrap();
            want.push_str(&spell(t, &mut ryu_buf));
            for v in vals {
                want.push(',');
                want.push_str(&spell(v, &mut ryu_buf));
            }
            want.push('\n');
            rows.push((t, vals));
        }
        cw.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), want);
        let r = crate::read_csv(&p).unwrap();
        for (k, (t, vals)) in rows.iter().enumerate() {
            assert_eq!(r.time[k], *t);
            for (c, v) in r.channels.iter().zip(vals) {
                assert!(
                    c.values[k] == *v || (v.is_nan() && c.values[k].is_nan()),
                    "{v:?}"
                );
            }
        }
    }

    #[test]
    fn writer_rejects_bad_rows_and_quotes_names() {
        let p = tmp("w.csv");
        let mut cw = CsvWriter::create(&p, &["a"]).unwrap();
        cw.write_row(0.0, &[1.0]).unwrap();
        assert!(cw.write_row(0.0, &[1.0]).is_err());
        assert!(cw.write_row(1.0, &[1.0, 2.0]).is_err());
        cw.finish().unwrap();
        assert!(cw.finish().is_err());
        assert!(CsvWriter::create(&p, &["a\nb"]).is_err());
        let mut cw = CsvWriter::create(&p, &["a,b"]).unwrap();
        cw.write_row(0.0, &[1.0]).unwrap();
        cw.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "time,\"a,b\"\n0.0,1.0\n"
        );
    }

    /// Dropped before `finish`, or ended as partial: no temporary file is left, and the partial
    /// record ends with its note.
    #[test]
    fn dropped_leaves_nothing_and_partial_is_marked() {
        let p = tmp("drop.csv");
        let _ = std::fs::remove_file(&p);
        {
            let mut cw = CsvWriter::create(&p, &["a"]).unwrap();
            cw.write_row(0.0, &[1.0]).unwrap();
        }
        assert!(!p.exists() && !crate::atomic::temp_path(&p).exists());
        let mut cw = CsvWriter::create(&p, &["a"]).unwrap();
        cw.write_row(0.0, &[0.5]).unwrap();
        let q = tmp("drop.partial.csv");
        cw.finish_partial(&q, "stopped\nhere").unwrap();
        assert!(!p.exists());
        assert_eq!(
            std::fs::read_to_string(&q).unwrap(),
            "time,a\n0.0,0.5\n# incomplete: stopped here\n"
        );
    }
}
