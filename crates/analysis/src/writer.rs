//! Streaming waveform output: the [`RowSink`] trait and [`create_writer`], which picks CSV or
//! COMTRADE from the file extension (`.csv`, or `.cfg` with the `.dat` beside it). Encodes nothing
//! itself: the format modules do.
//!
//! A simulation pushes one row per accepted time step through `write_row` (no allocation per row)
//! and calls `finish` once at the end; nothing is guaranteed to be on disk before `finish`. Both
//! writers work on threads of their own (the CSV formatters, the COMTRADE spool): see
//! [`CsvWriter`] and [`crate::background`].

use crate::background::Background;
use crate::comtrade::{ComtradeOptions, ComtradeWriter};
use crate::csvio::CsvWriter;
use crate::error::{Error, Result};
use crate::waveform::Waveform;
use std::path::Path;

/// A destination for waveform rows: time (s) then one value per declared channel.
pub trait RowSink {
    /// Append one sample row. Times must strictly increase; `values.len()` must equal the channel count.
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()>;
    /// Append whole rows: `rows` holds rows of `n + 1` values, the time then `n` values each. The
    /// same rows as [`RowSink::write_row`] one by one (which the default does, up to the first
    /// error), the same bytes written; a threaded writer copies them into its blocks at once.
    fn write_rows(&mut self, n: usize, rows: &[f64]) -> Result<()> {
        for r in rows.chunks_exact(n + 1) {
            self.write_row(r[0], &r[1..])?;
        }
        Ok(())
    }
    /// No more rows: wait until the rows given so far are written (not yet synced or renamed) and
    /// return the first write error of a writer that writes on another thread. Optional before
    /// `finish` or `finish_partial` (which call it); a sink that writes as it goes has nothing to do.
    fn end_rows(&mut self) -> Result<()> {
        Ok(())
    }
    /// Flush everything and complete the file(s) (COMTRADE: write the `.cfg` and the `.dat`).
    /// Call exactly once, after the last row.
    fn finish(&mut self) -> Result<()>;
    /// Complete an incomplete record (an interrupted or failed run) under `path` instead of the name
    /// given at creation, marked with `note` (for example `interrupted (Ctrl-C) at t = 0.1 s`): CSV
    /// appends a last line `# incomplete: <note>`, COMTRADE puts `INCOMPLETE <note>` in the station
    /// name. Call instead of [`RowSink::finish`], once.
    fn finish_partial(&mut self, path: &Path, note: &str) -> Result<()>;
}

/// One output channel: name and unit (SI symbol such as `V`, `A`; may be empty).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ChannelSpec {
    /// Signal name (no commas).
    pub name: String,
    /// Unit symbol.
    pub unit: String,
}

impl ChannelSpec {
    /// A channel with a name and a unit.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        ChannelSpec {
            name: name.into(),
            unit: unit.into(),
        }
    }
}

/// The waveform file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// `.csv`
    Csv,
    /// `.cfg` + `.dat`
    Comtrade,
}

impl FileFormat {
    /// The format a path's extension names (case-insensitive), or an error naming the path.
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("csv") => Ok(FileFormat::Csv),
            Some("cfg") => Ok(FileFormat::Comtrade),
            _ => Err(Error::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// The options of [`create_writer_with`]: one set for each format.
#[derive(Debug, Clone, Default)]
pub struct WriterOptions {
    /// COMTRADE header fields and encoding.
    pub comtrade: ComtradeOptions,
}

/// Open a streaming writer for `path`, choosing the format from its extension.
/// `comtrade` gives the COMTRADE header fields and encoding (ignored for CSV); CSV numbers are
/// spelled as [`crate::format_number`] spells them.
pub fn create_writer(
    path: &Path,
    channels: &[ChannelSpec],
    comtrade: &ComtradeOptions,
) -> Result<Box<dyn RowSink + Send>> {
    let opts = WriterOptions {
        comtrade: comtrade.clone(),
    };
    create_writer_with(path, channels, &opts)
}

/// [`create_writer`] with the options of both formats. The COMTRADE writer spools its rows on a
/// thread of its own ([`Background`]); the CSV writer formats and writes on its own threads.
pub fn create_writer_with(
    path: &Path,
    channels: &[ChannelSpec],
    opts: &WriterOptions,
) -> Result<Box<dyn RowSink + Send>> {
    match FileFormat::from_path(path)? {
        FileFormat::Csv => {
            let names: Vec<&str> = channels.iter().map(|c| c.name.as_str()).collect();
            Ok(Box::new(CsvWriter::create(path, &names)?))
        }
        FileFormat::Comtrade => {
            let w = ComtradeWriter::create(path, channels, &opts.comtrade)?;
            Ok(Box::new(Background::new(Box::new(w), channels.len())?))
        }
    }
}

/// Write every row of `w` to `sink` (does not call `finish`).
pub fn write_all(sink: &mut dyn RowSink, w: &Waveform) -> Result<()> {
    let mut row = vec![0.0; w.channels.len()];
    for (k, &t) in w.time.iter().enumerate() {
        for (r, c) in row.iter_mut().zip(&w.channels) {
            *r = c.values[k];
        }
        sink.write_row(t, &row)?;
    }
    Ok(())
}

/// Write a whole waveform to `path` (format from the extension).
pub fn write_waveform(path: &Path, w: &Waveform, comtrade: &ComtradeOptions) -> Result<()> {
    let specs: Vec<ChannelSpec> = w
        .channels
        .iter()
        .map(|c| ChannelSpec::new(c.name.clone(), c.unit.clone()))
        .collect();
    let mut sink = create_writer(path, &specs, comtrade)?;
    write_all(sink.as_mut(), w)?;
    sink.finish()
}

/// Read a waveform file (format from the extension: `.csv`, or `.cfg` with the `.dat` beside it).
pub fn read_waveform(path: &Path) -> Result<Waveform> {
    match FileFormat::from_path(path)? {
        FileFormat::Csv => crate::csvio::read_csv(path),
        FileFormat::Comtrade => crate::comtrade::read_comtrade(path),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_follows_the_extension() {
        let d = std::env::temp_dir().join(format!("emt-analysis-writer-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let specs = [ChannelSpec::new("va", "V"), ChannelSpec::new("ia", "A")];
        for name in ["w.csv", "w.CFG"] {
            let p = d.join(name);
            let mut s = create_writer(&p, &specs, &ComtradeOptions::default()).unwrap();
            for k in 0..10 {
                s.write_row(k as f64 * 1e-4, &[k as f64, -(k as f64)])
                    .unwrap();
            }
            s.finish().unwrap();
            let w = read_waveform(&p).unwrap();
            assert_eq!(w.names(), ["va", "ia"]);
            assert_eq!(w.time.len(), 10);
            assert!((w.channels[1].values[9] + 9.0).abs() < 1e-3);
        }
        assert!(d.join("w.DAT").exists());
        assert!(matches!(
            create_writer(&d.join("w.txt"), &specs, &ComtradeOptions::default()),
            Err(Error::UnknownFormat { .. })
        ));
        assert!(matches!(
            read_waveform(&d.join("missing.csv")),
            Err(Error::Io { .. })
        ));
    }
}
