//! CSV waveforms: a header row (`time,name1,name2,...`), then one row per sample, time (s) first.
//!
//! Lines starting with `#` are comments (golden files use them for their provenance header).
//! Values are written in the shortest round-trip form (zmij; the same text as ryu's, a positive
//! exponent without `+`: `1e21`), so a write/read cycle is exact.

use crate::atomic::AtomicFile;
use crate::error::{io_err, Error, Result};
use crate::waveform::{check_row, Channel, Waveform};
use crate::writer::RowSink;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A streaming CSV writer: the header at creation, one row per [`RowSink::write_row`] call. The rows go
/// to a temporary file renamed to `path` by [`RowSink::finish`] (see [`crate::atomic`]); a writer
/// dropped before `finish` leaves no file.
pub struct CsvWriter {
    out: Option<AtomicFile>,
    path: PathBuf,
    n: usize,
    rows: usize,
    last_t: Option<f64>,
    num: zmij::Buffer,
    line: Vec<u8>,
}

/// Append the shortest round-trip text of `v` (`NaN`, `inf`, `-inf` for non-finite values), with a
/// positive exponent written without `+` (`1e21`, as ryu writes it).
fn push_shortest(line: &mut Vec<u8>, num: &mut zmij::Buffer, v: f64) {
    let s = num.format(v).as_bytes();
    // zmij writes an exponent `e+` only for the values of 1e16 and more
    if v.abs() < 1e15 {
        line.extend_from_slice(s);
        return;
    }
    match s.iter().position(|&c| c == b'+') {
        Some(k) => {
            line.extend_from_slice(&s[..k]);
            line.extend_from_slice(&s[k + 1..]);
        }
        None => line.extend_from_slice(s),
    }
}

impl CsvWriter {
    /// Create `path` and write the header `time,<names...>`. Names must not contain `,`, `"` or newlines.
    pub fn create(path: &Path, names: &[&str]) -> Result<Self> {
        for n in names {
            if n.contains([',', '"', '\n', '\r']) {
                return Err(Error::InvalidParameter {
                    name: "channel name",
                    message: format!("`{n}` contains a comma, quote or newline"),
                });
            }
        }
        let mut out = AtomicFile::create(path).map_err(io_err(path))?;
        let mut header = String::from("time");
        for n in names {
            header.push(',');
            header.push_str(n);
        }
        writeln!(out, "{header}").map_err(io_err(path))?;
        Ok(CsvWriter {
            out: Some(out),
            path: path.to_path_buf(),
            n: names.len(),
            rows: 0,
            last_t: None,
            num: zmij::Buffer::new(),
            line: Vec::new(),
        })
    }
}

impl RowSink for CsvWriter {
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        check_row(self.rows + 1, self.last_t, t, values, self.n)?;
        let p = &self.path;
        let Some(out) = self.out.as_mut() else {
            return Err(Error::BadSample {
                row: self.rows + 1,
                message: "write after finish".into(),
            });
        };
        self.line.clear();
        push_shortest(&mut self.line, &mut self.num, t);
        for &v in values {
            self.line.push(b',');
            push_shortest(&mut self.line, &mut self.num, v);
        }
        self.line.push(b'\n');
        out.write_all(&self.line).map_err(io_err(p))?;
        self.rows += 1;
        self.last_t = Some(t);
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        match self.out.take() {
            Some(out) => out.commit().map_err(io_err(&self.path)),
            None => Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice".into(),
            }),
        }
    }

    fn finish_partial(&mut self, path: &Path, note: &str) -> Result<()> {
        match self.out.take() {
            Some(mut out) => writeln!(out, "# incomplete: {}", note.replace('\n', " "))
                .and_then(|()| out.commit_as(path))
                .map_err(io_err(path)),
            None => Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice".into(),
            }),
        }
    }
}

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

    /// The row text is ryu's shortest text of every value (random bit patterns, non-finite ones
    /// included), and reads back as the same doubles.
    #[test]
    fn rows_are_ryus_shortest_text() {
        let p = tmp("ryu.csv");
        let mut cw = CsvWriter::create(&p, &["a", "b", "c"]).unwrap();
        let mut ryu_buf = ryu::Buffer::new();
        let mut want = String::from("time,a,b,c\n");
        let mut z = 0x9e37_79b9_7f4a_7c15u64;
        let mut rows = Vec::new();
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
            want.push_str(ryu_buf.format(t));
            for v in vals {
                want.push(',');
                want.push_str(ryu_buf.format(v));
            }
            want.push('\n');
            rows.push((t, vals));
        }
        cw.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), want);
        let r = read_csv(&p).unwrap();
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
    fn bad_number_reports_line_and_column() {
        let p = tmp("bad.csv");
        std::fs::write(&p, "# comment\ntime,a,b\n0,1,2\n1e-3,x,4\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains(":4:2:"), "{e}");
        std::fs::write(&p, "time,a\n0,1\n0,2\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("not after"), "{e}");
    }

    #[test]
    fn writer_rejects_bad_rows() {
        let p = tmp("w.csv");
        let mut cw = CsvWriter::create(&p, &["a"]).unwrap();
        cw.write_row(0.0, &[1.0]).unwrap();
        assert!(cw.write_row(0.0, &[1.0]).is_err());
        assert!(cw.write_row(1.0, &[1.0, 2.0]).is_err());
        assert!(CsvWriter::create(&p, &["a,b"]).is_err());
    }
}
