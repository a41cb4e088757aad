//! CSV waveforms (header `time,name1,...`, one row per sample, time (s) first; `#` lines are
//! comments): whole files by [`read_csv`] and [`write_csv`]; streaming in `stream`, number text in
//! `number` (exact round trip). Knows nothing of simulations.

mod number;
mod stream;

pub use number::format_number;
pub use stream::CsvWriter;

use crate::error::{io_err, Error, Result};
use crate::waveform::{Channel, Waveform};
use crate::writer::RowSink;
use std::fs::File;
use std::path::Path;

/// Write a whole waveform to `path` as CSV.
pub fn write_csv(path: &Path, w: &Waveform) -> Result<()> {
    let names = w.names();
    let mut cw = CsvWriter::create(path, &names)?;
    crate::writer::write_all(&mut cw, w)?;
    cw.finish()
}

/// Read a CSV waveform: the first column is time (s) whatever its header says.
pub fn read_csv(path: &Path) -> Result<Waveform> {
    let f = File::open(path).map_err(io_err(path))?;
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .has_headers(true)
        .from_reader(f);
    let perr = |line: usize, col: usize, message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        col,
        message,
    };
    let headers = rdr
        .headers()
        .map_err(|e| perr(1, 1, e.to_string()))?
        .clone();
    if headers.len() < 2 {
        return Err(perr(
            1,
            1,
            "the header needs a time column and at least one signal".into(),
        ));
    }
    let mut w = Waveform {
        time: Vec::new(),
        channels: headers
            .iter()
            .skip(1)
            .map(|h| Channel {
                name: h.to_string(),
                unit: String::new(),
                values: Vec::new(),
            })
            .collect(),
    };
    let mut rec = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map(|p| p.line() as usize).unwrap_or(0);
                return Err(perr(line, 1, e.to_string()));
            }
        }
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if rec.len() != headers.len() {
            return Err(perr(
                line,
                1,
                format!("{} fields, the header has {}", rec.len(), headers.len()),
            ));
        }
        let mut t = f64::NAN;
        for (i, field) in rec.iter().enumerate() {
            let v: f64 = field
                .parse()
                .map_err(|_| perr(line, i + 1, format!("`{field}` is not a number")))?;
            if i == 0 {
                t = v;
            } else {
                w.channels[i - 1].values.push(v);
            }
        }
        if !t.is_finite() {
            return Err(perr(line, 1, format!("time `{t}` is not finite")));
        }
        if let Some(&p) = w.time.last() {
            if t <= p {
                return Err(perr(
                    line,
                    1,
                    format!("time {t} s is not after the previous {p} s"),
                ));
            }
        }
        w.time.push(t);
    }
    if w.time.is_empty() {
        return Err(perr(2, 1, "no data rows".into()));
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("emt-analysis-csv-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn round_trip_is_exact() {
        let mut w = Waveform::with_channels(&["va", "vb"], &["V", "V"]);
        for k in 0..100 {
            let t = k as f64 * 1.3e-5 + (k as f64).sin() * 1e-7;
            w.push(t, &[(t * 314.159).sin() * 8980.0, -1.0 / 3.0 + t])
                .unwrap();
        }
        let p = tmp("rt.csv");
        write_csv(&p, &w).unwrap();
        let r = read_csv(&p).unwrap();
        assert_eq!(r.time, w.time);
        for (a, b) in r.channels.iter().zip(&w.channels) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.values, b.values);
        }
    }

    #[test]
    fn bad_number_reports_line_and_column() {
        let p = tmp("bad.csv");
        std::fs::write(&p, "# comment\ntime,a,b\n0,1,2\n1e-3,x,4\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains(":4:2:"), "{e}");
        std::fs::write(&p, "time,a\n0,1\n0,2\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("not after"), "{e}");
    }
}
