//! Reading COMTRADE: [`read_cfg`] (the `.cfg` header) and [`read_comtrade`] (the `.dat` samples
//! scaled back to physical values, with their times), revisions 1991, 1999 and 2013. Writes no
//! files; timestamps are parsed by `time`.

use super::time::{parse_timestamp, Timestamp};
use super::{dat_path, DataFormat};
use crate::error::{io_err, Error, Result};
use crate::waveform::{Channel, Waveform};
use std::path::Path;

/// A parsed `.cfg` (the fields the reader needs; analog scaling per channel).
#[derive(Debug, Clone, PartialEq)]
pub struct ComtradeHeader {
    /// Station name.
    pub station: String,
    /// Recording device id.
    pub device: String,
    /// Revision year as written (`1991` when absent).
    pub revision_year: String,
    /// Analog channels: name, unit, a, b.
    pub analog: Vec<AnalogInfo>,
    /// Status (digital) channel names.
    pub status: Vec<String>,
    /// Line frequency, Hz.
    pub line_frequency: f64,
    /// (rate Hz, last sample number) segments; rate 0 means timestamps are critical.
    pub rates: Vec<(f64, usize)>,
    /// Start timestamp (first sample).
    pub start: Timestamp,
    /// Trigger timestamp.
    pub trigger: Timestamp,
    /// `.dat` encoding.
    pub format: DataFormat,
    /// Time-stamp multiplier.
    pub timemult: f64,
    /// Timestamp unit, s (1e-6, or 1e-9 for 2013 files with nanosecond date fields).
    pub time_base: f64,
}

/// One analog channel of a `.cfg`.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogInfo {
    /// Channel id.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Multiplier a (value = a * raw + b).
    pub a: f64,
    /// Offset b.
    pub b: f64,
}

/// Parse a `.cfg` file.
pub fn read_cfg(cfg_path: &Path) -> Result<ComtradeHeader> {
    let bytes = std::fs::read(cfg_path).map_err(io_err(cfg_path))?;
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text
        .lines()
        .map(|l| l.trim_end_matches(['\r', '\u{1a}']))
        .collect();
    let mut ln = 0usize;
    let perr_at = |line: usize, col: usize, message: String| Error::Parse {
        path: cfg_path.to_path_buf(),
        line,
        col,
        message,
    };
    let mut next = |what: &str| -> Result<(usize, Vec<String>)> {
        let l = lines.get(ln).ok_or_else(|| {
            perr_at(
                ln + 1,
                1,
                format!("unexpected end of file, expected {what}"),
            )
        })?;
        ln += 1;
        Ok((ln, l.split(',').map(|s| s.trim().to_string()).collect()))
    };
    let f64_at = |v: &[String], i: usize, line: usize| -> Result<f64> {
        let s = v.get(i).map(String::as_str).unwrap_or("");
        if s.is_empty() {
            return Ok(0.0);
        }
        s.parse()
            .map_err(|_| perr_at(line, i + 1, format!("`{s}` is not a number")))
    };
    let (_, l1) = next("station,device,revision")?;
    let (station, device, revision_year) = match l1.len() {
        2 => (l1[0].clone(), l1[1].clone(), "1991".to_string()),
        n if n >= 3 => (l1[0].clone(), l1[1].clone(), l1[2].clone()),
        _ => return Err(perr_at(1, 1, "expected `station,device,revision`".into())),
    };
    let (l2n, l2) = next("TT,##A,##D")?;
    if l2.len() < 3 {
        return Err(perr_at(l2n, 1, "expected `TT,##A,##D`".into()));
    }
    let count = |s: &str, suffix: char, col: usize| -> Result<usize> {
        s.trim_end_matches([suffix, suffix.to_ascii_lowercase()])
            .parse()
            .map_err(|_| {
                perr_at(
                    l2n,
                    col,
                    format!("`{s}` is not a channel count like `3{suffix}`"),
                )
            })
    };
    let na = count(&l2[1], 'A', 2)?;
    let nd = count(&l2[2], 'D', 3)?;
    let mut analog = Vec::with_capacity(na.min(lines.len()));
    for _ in 0..na {
        let (n, v) = next("an analog channel line")?;
        if v.len() < 10 {
            return Err(perr_at(
                n,
                1,
                format!(
                    "analog channel line has {} fields, expected 10 or 13",
                    v.len()
                ),
            ));
        }
        analog.push(AnalogInfo {
            name: v[1].clone(),
            unit: v[4].clone(),
            a: f64_at(&v, 5, n)?,
            b: f64_at(&v, 6, n)?,
        });
    }
    let mut status = Vec::with_capacity(nd.min(lines.len()));
    for _ in 0..nd {
        let (n, v) = next("a status channel line")?;
        if v.len() < 2 {
            return Err(perr_at(
                n,
                1,
                "status channel line needs at least `n,name`".into(),
            ));
        }
        status.push(v[1].clone());
    }
    let (n, v) = next("the line frequency")?;
    let line_frequency = f64_at(&v, 0, n)?;
    let (n, v) = next("nrates")?;
    let nrates: usize = v[0]
        .parse()
        .map_err(|_| perr_at(n, 1, format!("`{}` is not a count", v[0])))?;
    let mut rates = Vec::new();
    for _ in 0..nrates.max(1) {
        let (n, v) = next("`samp,endsamp`")?;
        let samp = f64_at(&v, 0, n)?;
        let end = f64_at(&v, 1, n)?;
        if !(samp.is_finite() && samp >= 0.0) {
            return Err(perr_at(
                n,
                1,
                format!("sample rate `{samp}` is not a rate in Hz"),
            ));
        }
        // Sample numbers have at most 10 digits (IEEE C37.111); a larger count is no record.
        if !(end.is_finite() && end >= 0.0 && end.fract() == 0.0 && end <= 9_999_999_999.0) {
            return Err(perr_at(
                n,
                2,
                format!("last sample number `{end}` is not a sample count (0..=9999999999)"),
            ));
        }
        rates.push((if nrates == 0 { 0.0 } else { samp }, end as usize));
    }
    let (n, v) = next("the start timestamp")?;
    let month_first = revision_year == "1991";
    let (start, ns1) = parse_timestamp(&v.join(","), month_first, &|c, m| perr_at(n, c, m))?;
    let (n, v) = next("the trigger timestamp")?;
    let (trigger, ns2) = parse_timestamp(&v.join(","), month_first, &|c, m| perr_at(n, c, m))?;
    let (n, v) = next("the file type")?;
    let format = match v[0].to_ascii_uppercase().as_str() {
        "ASCII" => DataFormat::Ascii,
        "BINARY" => DataFormat::Binary,
        "BINARY32" => DataFormat::Binary32,
        "FLOAT32" => DataFormat::Float32,
        other => {
            return Err(perr_at(
                n,
                1,
                format!("unknown file type `{other}` (ASCII, BINARY, BINARY32, FLOAT32)"),
            ))
        }
    };
    let timemult = match lines.get(ln) {
        Some(l) if revision_year != "1991" && !l.trim().is_empty() => {
            ln += 1;
            let s = l.trim();
            s.parse()
                .map_err(|_| perr_at(ln, 1, format!("timemult `{s}` is not a number")))?
        }
        _ => 1.0,
    };
    let time_base = if revision_year == "2013" && (ns1 || ns2) {
        1e-9
    } else {
        1e-6
    };
    Ok(ComtradeHeader {
        station,
        device,
        revision_year,
        analog,
        status,
        line_frequency,
        rates,
        start,
        trigger,
        format,
        timemult,
        time_base,
    })
}

/// Read a COMTRADE record (`cfg_path` and the `.dat` beside it) into a waveform.
/// Analog values are `a * raw + b`; missing values are NaN; status channels become 0/1 channels.
/// Times are `(start - trigger) + time of the sample`, the sample time coming from the sample
/// rates when declared, otherwise from the timestamps.
pub fn read_comtrade(cfg_path: &Path) -> Result<Waveform> {
    let h = read_cfg(cfg_path)?;
    let dat = dat_path(cfg_path);
    let bytes = std::fs::read(&dat).map_err(io_err(&dat))?;
    let na = h.analog.len();
    let nd = h.status.len();
    let total = h.rates.last().map(|r| r.1).unwrap_or(0);
    // Preallocate no more samples than the .dat can hold (each takes at least one byte).
    let capacity = total.min(bytes.len());
    let perr = |line: usize, col: usize, message: String| Error::Parse {
        path: dat.clone(),
        line,
        col,
        message,
    };
    let offset = h.start.seconds_since(&h.trigger);
    // Rate segments: (rate, end sample, first sample number, its time).
    let mut segs = Vec::new();
    let (mut n0, mut t0) = (1usize, 0.0f64);
    for &(rate, end) in &h.rates {
        segs.push((rate, end, n0, t0));
        if rate > 0.0 {
            t0 += (end as f64 - n0 as f64) / rate;
        }
        n0 = end;
    }
    let time_of = |n: usize, ts: f64| -> f64 {
        let seg = segs.iter().find(|s| n <= s.1).or(segs.last()).copied();
        match seg {
            Some((rate, _, n0, t0)) if rate > 0.0 => offset + t0 + (n as f64 - n0 as f64) / rate,
            _ => offset + ts * h.time_base * h.timemult,
        }
    };
    let mut w = Waveform {
        time: Vec::with_capacity(capacity),
        channels: h
            .analog
            .iter()
            .map(|c| Channel {
                name: c.name.clone(),
                unit: c.unit.clone(),
                values: Vec::with_capacity(capacity),
            })
            .chain(h.status.iter().map(|s| Channel {
                name: s.clone(),
                unit: String::new(),
                values: Vec::new(),
            }))
            .collect(),
    };
    let push_time = |w: &mut Waveform, t: f64, row: usize, line: usize| -> Result<()> {
        if let Some(&p) = w.time.last() {
            if t <= p {
                return Err(perr(
                    line,
                    2,
                    format!("sample {row}: time {t} s is not after the previous {p} s"),
                ));
            }
        }
        w.time.push(t);
        Ok(())
    };
    if h.format == DataFormat::Ascii {
        let text = String::from_utf8_lossy(&bytes);
        for (li, l) in text.lines().enumerate() {
            let l = l.trim_end_matches(['\r', '\u{1a}']);
            if l.trim().is_empty() {
                continue;
            }
            if w.time.len() == total {
                break;
            }
            let f: Vec<&str> = l.split(',').collect();
            if f.len() < 2 + na + nd {
                return Err(perr(
                    li + 1,
                    1,
                    format!("{} fields, expected {}", f.len(), 2 + na + nd),
                ));
            }
            let num = |i: usize| -> Result<f64> {
                let s = f[i].trim();
                s.parse()
                    .map_err(|_| perr(li + 1, i + 1, format!("`{s}` is not a number")))
            };
            let n = num(0)? as usize;
            let ts = if f[1].trim().is_empty() {
                f64::NAN
            } else {
                num(1)?
            };
            let t = time_of(n, ts);
            if !t.is_finite() {
                return Err(perr(
                    li + 1,
                    2,
                    "missing timestamp and no sample rate".into(),
                ));
            }
            push_time(&mut w, t, n, li + 1)?;
            for i in 0..na {
                let s = f[2 + i].trim();
                let v = if s == "99999" || s.is_empty() {
                    f64::NAN
                } else {
                    h.analog[i].a * num(2 + i)? + h.analog[i].b
                };
                w.channels[i].values.push(v);
            }
            for i in 0..nd {
                w.channels[na + i].values.push(num(2 + na + i)?);
            }
        }
    } else {
        let vb = h.format.value_bytes();
        let groups = nd.div_ceil(16);
        let row = 8 + na * vb + 2 * groups;
        let rows = (bytes.len() / row).min(total);
        for r in 0..rows {
            let p = &bytes[r * row..(r + 1) * row];
            let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().expect("4 bytes"));
            let n = u32_at(0) as usize;
            let ts = u32_at(4);
            let t = time_of(n, if ts == u32::MAX { f64::NAN } else { ts as f64 });
            if !t.is_finite() {
                return Err(perr(
                    r + 1,
                    2,
                    "missing timestamp and no sample rate".into(),
                ));
            }
            push_time(&mut w, t, n, r + 1)?;
            for i in 0..na {
                let o = 8 + i * vb;
                let raw = match h.format {
                    DataFormat::Binary => {
                        let q = i16::from_le_bytes([p[o], p[o + 1]]);
                        if q == i16::MIN {
                            f64::NAN
                        } else {
                            q as f64
                        }
                    }
                    DataFormat::Binary32 => {
                        let q = i32::from_le_bytes(p[o..o + 4].try_into().expect("4 bytes"));
                        if q == i32::MIN {
                            f64::NAN
                        } else {
                            q as f64
                        }
                    }
                    _ => f32::from_le_bytes(p[o..o + 4].try_into().expect("4 bytes")) as f64,
                };
                w.channels[i]
                    .values
                    .push(h.analog[i].a * raw + h.analog[i].b);
            }
            for g in 0..groups {
                let o = 8 + na * vb + 2 * g;
                let word = u16::from_le_bytes([p[o], p[o + 1]]);
                for bit in 0..16.min(nd - 16 * g) {
                    w.channels[na + 16 * g + bit]
                        .values
                        .push(((word >> bit) & 1) as f64);
                }
            }
        }
    }
    if w.time.len() < total {
        return Err(perr(
            w.time.len() + 1,
            1,
            format!(
                "the .cfg declares {total} samples, the .dat holds {}",
                w.time.len()
            ),
        ));
    }
    Ok(w)
}
