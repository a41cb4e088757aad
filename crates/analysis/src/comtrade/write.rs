//! Writing COMTRADE: the streaming [`ComtradeWriter`] (rows spooled, then scaled and encoded into
//! the `.dat` at `finish`, and the `.cfg`), the `.dat` record encodings and [`write_comtrade`].
//! Reads no files back; timestamps' text comes from `time`, the rows' storage from `spool`.

use super::spool::{Spool, SPOOL_CHUNK_VALUES};
use super::{dat_path, ComtradeOptions, DataFormat, Revision};
use crate::atomic::AtomicFile;
use crate::error::{io_err, Error, Result};
use crate::waveform::{check_row, Waveform};
use crate::writer::{ChannelSpec, RowSink};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel};

/// `y.round()` (half away from zero) as an integer, without the libm call that `f64::round` is on
/// baseline x86-64: the same value for every finite |y| < 2^62 (the fractional part `y - trunc(y)`
/// is exact); NaN gives 0, like `NaN as i64`.
#[inline]
pub(crate) fn round_i64(y: f64) -> i64 {
    let t = y as i64;
    let f = y - t as f64;
    t + i64::from(f >= 0.5) - i64::from(f <= -0.5)
}

/// The scaled integer `round((x - b) / a)` within +-`imax` (|`imax`| < 2^62), as
/// `((x - b) / a).round().clamp(-imax, imax)`.
#[inline]
pub(crate) fn quantise(x: f64, a: f64, b: f64, imax: f64) -> i64 {
    // clamping first to one past the range does not change the clamped result
    let y = ((x - b) / a).clamp(-imax - 1.0, imax + 1.0);
    let imax = imax as i64;
    round_i64(y).clamp(-imax, imax)
}

/// Bytes of encoded records collected before a streamed `.dat` is written to.
const STREAM_CHUNK: usize = 1 << 20;

/// The timestamp unit for a record of `span` seconds: `timemult` (its `.cfg` text and value, µs),
/// the smallest power of ten from 1e-3 that keeps the last timestamp below 4e9.
fn timemult(span: f64) -> (String, f64) {
    let mut k = -3i32;
    while span * 1e6 / 10f64.powi(k) >= 4e9 {
        k += 1;
    }
    let text = if k >= 0 {
        format!("1{}", "0".repeat(k as usize))
    } else {
        format!("0.{}1", "0".repeat((-k - 1) as usize))
    };
    let value = text.parse().expect("timemult literal");
    (text, value)
}

/// A streamed FLOAT32 record's state: the timestamp unit fixed at creation, the encoded records
/// not yet written, and one row's scratch (time, then the values).
struct Streamed {
    timemult: (String, f64),
    buf: Vec<u8>,
    row: Vec<f64>,
    /// FLOAT32's scaling (a = 1, b = 0), for the shared encoder.
    ones: Vec<f64>,
    zeros: Vec<f64>,
}

/// A streaming COMTRADE writer (see the module docs for the spool and the scaling).
pub struct ComtradeWriter {
    cfg_path: PathBuf,
    pub(super) spool_path: PathBuf,
    /// The spool of raw rows (integer encodings, or FLOAT32 without a span); `None` when streamed
    /// or once finished.
    pub(super) spool: Option<Spool>,
    /// A FLOAT32 record written as the rows come.
    stream: Option<Streamed>,
    /// The `.dat`, under its temporary name from the start (so that an unwritable folder is an error
    /// at creation), filled by `finish`.
    dat: Option<AtomicFile>,
    channels: Vec<ChannelSpec>,
    opts: ComtradeOptions,
    rows: usize,
    first_t: f64,
    last_t: Option<f64>,
    min_step: f64,
    max_step: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl ComtradeWriter {
    /// Start a COMTRADE file `cfg_path` (+ `.dat` beside it) with the given analog channels.
    pub fn create(
        cfg_path: &Path,
        channels: &[ChannelSpec],
        opts: &ComtradeOptions,
    ) -> Result<Self> {
        let bad = |name: &'static str, message: String| Error::InvalidParameter { name, message };
        for (what, s) in [("station", &opts.station), ("device", &opts.device)] {
            if s.contains([',', '\n', '\r']) {
                return Err(bad(what, format!("`{s}` contains a comma or newline")));
            }
        }
        for c in channels {
            if c.name.contains([',', '\n', '\r']) || c.unit.contains([',', '\n', '\r']) {
                return Err(bad(
                    "channel",
                    format!("`{}` [{}] contains a comma or newline", c.name, c.unit),
                ));
            }
        }
        if channels.is_empty() {
            return Err(bad(
                "channels",
                "at least one analog channel is needed".into(),
            ));
        }
        if opts.revision == Revision::R1999
            && matches!(opts.format, DataFormat::Binary32 | DataFormat::Float32)
        {
            return Err(bad(
                "format",
                format!("{} needs the 2013 revision", opts.format.name()),
            ));
        }
        if opts.line_frequency.is_nan() || opts.line_frequency <= 0.0 {
            return Err(bad(
                "line_frequency",
                format!("{} Hz must be positive", opts.line_frequency),
            ));
        }
        let spool_path = crate::atomic::temp_path(&dat_path(cfg_path)).with_extension("spool");
        let n = channels.len();
        let dat = AtomicFile::create(&dat_path(cfg_path)).map_err(io_err(cfg_path))?;
        let stream = match opts.span {
            Some(span) if opts.format == DataFormat::Float32 => {
                if span.is_nan() || span < 0.0 || span.is_infinite() {
                    return Err(bad("span", format!("{span} s must be finite and >= 0")));
                }
                Some(Streamed {
                    timemult: timemult(span),
                    buf: Vec::with_capacity(STREAM_CHUNK + 8 + 4 * n),
                    row: Vec::with_capacity(n + 1),
                    ones: vec![1.0; n],
                    zeros: vec![0.0; n],
                })
            }
            _ => None,
        };
        Ok(ComtradeWriter {
            cfg_path: cfg_path.to_path_buf(),
            spool_path,
            spool: stream.is_none().then(Spool::new),
            stream,
            dat: Some(dat),
            channels: channels.to_vec(),
            opts: opts.clone(),
            rows: 0,
            first_t: 0.0,
            last_t: None,
            min_step: f64::INFINITY,
            max_step: 0.0,
            lo: vec![f64::INFINITY; n],
            hi: vec![f64::NEG_INFINITY; n],
        })
    }

    fn finish_inner(&mut self) -> Result<()> {
        let Some(mut out) = self.dat.take() else {
            return Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice".into(),
            });
        };
        if self.rows == 0 {
            return Err(Error::BadSample {
                row: 0,
                message: "no rows were written".into(),
            });
        }
        let n = self.channels.len();
        let fmt = self.opts.format;
        let imax = fmt.imax();
        // Per-channel scaling.
        let mut a = vec![1.0; n];
        let mut b = vec![0.0; n];
        if fmt != DataFormat::Float32 {
            for i in 0..n {
                let (lo, hi) = (self.lo[i], self.hi[i]);
                if lo.is_finite() && hi.is_finite() {
                    b[i] = 0.5 * (hi + lo);
                    a[i] = (hi - lo) / (2.0 * imax);
                    if a[i] == 0.0 || !a[i].is_finite() {
                        a[i] = if b[i] == 0.0 { 1.0 } else { b[i].abs() * 1e-9 };
                    }
                }
            }
        }
        // Time encoding.
        let span = self.last_t.unwrap_or(self.first_t) - self.first_t;
        let uniform = self.rows >= 2 && (self.max_step - self.min_step) <= 1e-6 * self.max_step;
        let dat = dat_path(&self.cfg_path);
        let timemult_str = match self.stream.take() {
            Some(st) => {
                out.write_all(&st.buf).map_err(io_err(&dat))?;
                st.timemult.0
            }
            None => {
                let (text, value) = timemult(span);
                let enc = Encoding {
                    fmt,
                    a: &a,
                    b: &b,
                    imax,
                    first_t: self.first_t,
                    tick: 1e-6 * value,
                };
                out = self.encode_spool(out, &enc)?;
                text
            }
        };
        out.flush().map_err(io_err(&dat))?;

        // The .cfg.
        let o = &self.opts;
        let mut c = String::new();
        let nl = "\r\n";
        c += &format!("{},{},{}{nl}", o.station, o.device, o.revision.year());
        c += &format!("{n},{n}A,0D{nl}");
        for i in 0..n {
            let (cmin, cmax) = if fmt == DataFormat::Float32 {
                let lo = if self.lo[i].is_finite() {
                    self.lo[i]
                } else {
                    0.0
                };
                let hi = if self.hi[i].is_finite() {
                    self.hi[i]
                } else {
                    0.0
                };
                (format!("{lo}"), format!("{hi}"))
            } else {
                (format!("{}", -imax as i64), format!("{}", imax as i64))
            };
            let ch = &self.channels[i];
            c += &format!(
                "{},{},,,{},{},{},0,{cmin},{cmax},1,1,P{nl}",
                i + 1,
                ch.name,
                ch.unit,
                a[i],
                b[i]
            );
        }
        c += &format!("{}{nl}", o.line_frequency);
        if uniform {
            let rate = (self.rows - 1) as f64 / span;
            // 49999.99999999999 from accumulated steps is declared as the intended 50000.
            let rate = if (rate - rate.round()).abs() <= 1e-9 * rate {
                rate.round()
            } else {
                rate
            };
            c += &format!("1{nl}{rate},{}{nl}", self.rows);
        } else {
            c += &format!("0{nl}0,{}{nl}", self.rows);
        }
        c += &format!("{}{nl}", o.start.plus_seconds(self.first_t).to_cfg());
        c += &format!("{}{nl}", o.start.to_cfg());
        c += &format!("{}{nl}", fmt.name());
        c += &format!("{timemult_str}{nl}");
        if o.revision == Revision::R2013 {
            c += &format!("0,0{nl}0,0{nl}");
        }
        let mut cfg = AtomicFile::create(&self.cfg_path).map_err(io_err(&self.cfg_path))?;
        cfg.write_all(c.as_bytes())
            .map_err(io_err(&self.cfg_path))?;
        // the two syncs at once, then the `.dat` and last the `.cfg` renamed into place
        out.commit_pair(&dat, cfg)
            .map_err(|(which, e)| match which {
                0 => io_err(&dat)(e),
                _ => io_err(&self.cfg_path)(e),
            })
    }

    /// Encode the `.dat` from the spool, a block of rows at a time, each written with one call by a
    /// writer thread while the next block is encoded; removes the spool. Both files are written
    /// under temporary names, then the `.dat` and last the `.cfg` are renamed into place
    /// (crate::atomic): a reader that finds the `.cfg` finds a complete pair.
    fn encode_spool(&mut self, mut out: AtomicFile, enc: &Encoding) -> Result<AtomicFile> {
        let Some(mut spool) = self.spool.take() else {
            return Err(Error::InvalidParameter {
                name: "finish",
                message: "called twice".into(),
            });
        };
        let dat = dat_path(&self.cfg_path);
        let width = self.channels.len() + 1;
        let block = (SPOOL_CHUNK_VALUES / width).max(1) * width;
        let cfg_path = &self.cfg_path;
        let out = std::thread::scope(|s| -> Result<AtomicFile> {
            let (tx, rx) = sync_channel::<Vec<u8>>(4);
            let (back_tx, back_rx) = channel::<Vec<u8>>();
            let writer = s.spawn(move || -> std::io::Result<AtomicFile> {
                let mut err = None;
                for buf in rx {
                    if err.is_none() {
                        err = out.write_all(&buf).err();
                    }
                    let _ = back_tx.send(buf);
                }
                match err {
                    None => out.flush().map(|()| out),
                    Some(e) => Err(e),
                }
            });
            let mut row = 0u64;
            let encode_send = |rows: &[f64], row: &mut u64| {
                let mut buf = back_rx.try_recv().unwrap_or_default();
                buf.clear();
                *row = enc.block(&mut buf, *row, rows);
                // a send fails only if the writer is gone: its join below gives the reason
                let _ = tx.send(buf);
            };
            spool.for_each_file_block(
                block,
                |rows| {
                    encode_send(rows, &mut row);
                    Ok(())
                },
                |e| io_err(cfg_path)(e),
            )?;
            for rows in spool.mem.chunks(block) {
                encode_send(rows, &mut row);
            }
            drop(tx);
            writer
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("the .dat writer thread panicked")))
                .map_err(io_err(&dat))
        })?;
        drop(spool);
        let _ = std::fs::remove_file(&self.spool_path);
        Ok(out)
    }

    /// Encode one row into a streamed record's buffer, and write the buffer when it is full.
    fn stream_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        let Some(st) = self.stream.as_mut() else {
            return Ok(());
        };
        let first_t = if self.rows == 0 { t } else { self.first_t };
        let tick = 1e-6 * st.timemult.1;
        if (t - first_t) / tick > f64::from(u32::MAX) {
            return Err(Error::BadSample {
                row: self.rows + 1,
                message: format!(
                    "t = {t} s is beyond the record's declared span ({} us timestamp unit)",
                    st.timemult.0
                ),
            });
        }
        st.row.clear();
        st.row.push(t);
        st.row.extend_from_slice(values);
        let enc = Encoding::float32((&st.ones, &st.zeros), first_t, tick);
        enc.block(&mut st.buf, self.rows as u64, &st.row);
        if st.buf.len() >= STREAM_CHUNK {
            let dat = dat_path(&self.cfg_path);
            let out = self.dat.as_mut().ok_or_else(|| Error::BadSample {
                row: self.rows + 1,
                message: "write after finish".into(),
            })?;
            out.write_all(&st.buf).map_err(io_err(&dat))?;
            st.buf.clear();
        }
        Ok(())
    }
}

impl ComtradeWriter {
    /// A written row's channel ranges (finite values only) and the time steps' bounds.
    #[inline]
    fn note(&mut self, t: f64, values: &[f64]) {
        let n = values.len();
        let (lo, hi) = (&mut self.lo[..n], &mut self.hi[..n]);
        for ((lo, hi), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(values) {
            if v.is_finite() {
                *lo = lo.min(v);
                *hi = hi.max(v);
            }
        }
        match self.last_t {
            None => self.first_t = t,
            Some(p) => {
                let h = t - p;
                self.min_step = self.min_step.min(h);
                self.max_step = self.max_step.max(h);
            }
        }
        self.last_t = Some(t);
    }

    /// [`RowSink::write_row`] of each of `rows` (checked: finite increasing times within the
    /// span, `first_t` the record's first time) into a streamed record, in one pass: the records
    /// encoded as one block, then the ranges and steps in row order, as row by row.
    fn stream_rows(&mut self, first_t: f64, rows: &[f64]) -> Result<()> {
        let Some(st) = self.stream.as_mut() else {
            return Ok(());
        };
        let n = self.channels.len();
        let enc = Encoding::float32((&st.ones, &st.zeros), first_t, 1e-6 * st.timemult.1);
        enc.block(&mut st.buf, self.rows as u64, rows);
        if st.buf.len() >= STREAM_CHUNK {
            if let Some(out) = self.dat.as_mut() {
                out.write_all(&st.buf)
                    .map_err(io_err(&dat_path(&self.cfg_path)))?;
                st.buf.clear();
            }
        }
        for r in rows.chunks_exact(n + 1) {
            self.note(r[0], &r[1..]);
        }
        self.rows += rows.len() / (n + 1);
        Ok(())
    }
}

impl RowSink for ComtradeWriter {
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        check_row(self.rows + 1, self.last_t, t, values, self.channels.len())?;
        if self.dat.is_none() {
            return Err(Error::BadSample {
                row: self.rows + 1,
                message: "write after finish".into(),
            });
        }
        match self.spool.as_mut() {
            Some(spool) => spool
                .push(t, values, &self.spool_path)
                .map_err(io_err(&self.cfg_path))?,
            None => self.stream_row(t, values)?,
        }
        self.note(t, values);
        self.rows += 1;
        Ok(())
    }

    /// A streamed FLOAT32 record takes the block at once: the rows before the first one that
    /// [`RowSink::write_row`] would refuse are encoded in one pass, with the same bytes and the
    /// same ranges, then that row gives its error. Any other record takes them row by row.
    fn write_rows(&mut self, n: usize, rows: &[f64]) -> Result<()> {
        let w = n + 1;
        let good = match self.stream.as_ref() {
            Some(st) if n == self.channels.len() && self.dat.is_some() => {
                let tick = 1e-6 * st.timemult.1;
                let first_t = match (self.rows, rows.first()) {
                    (0, Some(&t)) => t,
                    _ => self.first_t,
                };
                // the rows whose times are finite, increasing and within the declared span
                let mut last = self.last_t;
                let mut good = 0;
                for r in rows.chunks_exact(w) {
                    let t = r[0];
                    if !t.is_finite()
                        || last.is_some_and(|p| t <= p)
                        || (t - first_t) / tick > f64::from(u32::MAX)
                    {
                        break;
                    }
                    last = Some(t);
                    good += 1;
                }
                if good > 0 {
                    self.stream_rows(first_t, &rows[..good * w])?;
                }
                good
            }
            _ => 0,
        };
        for r in rows.chunks_exact(w).skip(good) {
            self.write_row(r[0], &r[1..])?;
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        let r = self.finish_inner();
        // The spool is scratch: gone whether the files were completed or not.
        let _ = std::fs::remove_file(&self.spool_path);
        r
    }

    /// Complete an incomplete record (an interrupted or failed run) under `cfg_path` (and its `.dat`)
    /// instead of the name given at creation, with `note` (for example `interrupted at t = 0.1 s`)
    /// appended to the station name, the only free-text field of the `.cfg`: the rows written so far
    /// stay readable and the record says it is incomplete. Commas in `note` become `;`.
    fn finish_partial(&mut self, cfg_path: &Path, note: &str) -> Result<()> {
        self.cfg_path = cfg_path.to_path_buf();
        self.opts.station = format!(
            "{} INCOMPLETE {}",
            self.opts.station,
            note.replace(',', ";")
        );
        RowSink::finish(self)
    }
}

impl Drop for ComtradeWriter {
    fn drop(&mut self) {
        if self.spool.take().is_some_and(|s| s.file.is_some()) {
            let _ = std::fs::remove_file(&self.spool_path);
        }
    }
}

/// How `.dat` records are encoded: the format, the channels' scaling `a`, `b` (value =
/// `a * raw + b`) and the time base.
struct Encoding<'a> {
    fmt: DataFormat,
    a: &'a [f64],
    b: &'a [f64],
    imax: f64,
    /// Time of the first sample, s.
    first_t: f64,
    /// Timestamp unit, s.
    tick: f64,
}

impl<'a> Encoding<'a> {
    /// FLOAT32's encoding (`a` = 1 and `b` = 0 per channel), from `first_t` in ticks of `tick` s.
    fn float32((a, b): (&'a [f64], &'a [f64]), first_t: f64, tick: f64) -> Self {
        Encoding {
            fmt: DataFormat::Float32,
            a,
            b,
            imax: 0.0,
            first_t,
            tick,
        }
    }
    /// Append the records of the rows of `block` (time then one value per channel), numbered from
    /// `last + 1`, to `out`; returns the last sample number. Non-finite values get the "missing" code.
    fn block(&self, out: &mut Vec<u8>, last: u64, block: &[f64]) -> u64 {
        let n = self.a.len();
        let rows = block.chunks_exact(n + 1);
        let count = rows.len() as u64;
        let ts = |t: f64| round_i64((t - self.first_t) / self.tick).max(0) as u64;
        let (a, b, imax) = (self.a, self.b, self.imax);
        match self.fmt {
            DataFormat::Ascii => {
                for (k, r) in rows.clone().enumerate() {
                    let _ = write!(out, "{},{}", last + 1 + k as u64, ts(r[0]));
                    for (i, &x) in r[1..].iter().enumerate() {
                        if x.is_finite() {
                            let _ = write!(out, ",{}", quantise(x, a[i], b[i], imax));
                        } else {
                            out.extend_from_slice(b",99999");
                        }
                    }
                    out.extend_from_slice(b"\r\n");
                }
            }
            DataFormat::Binary => binary_records(out, block, n, last, ts, |i, x| {
                if x.is_finite() {
                    (quantise(x, a[i], b[i], imax) as i16).to_le_bytes()
                } else {
                    i16::MIN.to_le_bytes()
                }
            }),
            DataFormat::Binary32 => binary_records(out, block, n, last, ts, |i, x| {
                if x.is_finite() {
                    (quantise(x, a[i], b[i], imax) as i32).to_le_bytes()
                } else {
                    i32::MIN.to_le_bytes()
                }
            }),
            DataFormat::Float32 => {
                binary_records(out, block, n, last, ts, |_, x| (x as f32).to_le_bytes())
            }
        }
        last + count
    }
}

/// Append fixed-size binary records (sample number and timestamp as `u32`, then `value(channel, x)`
/// for each of the `n` values) for the rows of `block`, numbered from `last + 1`, written in place.
#[inline]
fn binary_records<const SIZE: usize>(
    out: &mut Vec<u8>,
    block: &[f64],
    n: usize,
    last: u64,
    ts: impl Fn(f64) -> u64,
    value: impl Fn(usize, f64) -> [u8; SIZE],
) {
    let rec = 8 + SIZE * n;
    let rows = block.chunks_exact(n + 1);
    let start = out.len();
    out.resize(start + rec * rows.len(), 0);
    for (k, (r, d)) in rows.zip(out[start..].chunks_exact_mut(rec)).enumerate() {
        d[..4].copy_from_slice(&((last + 1 + k as u64) as u32).to_le_bytes());
        d[4..8].copy_from_slice(&(ts(r[0]) as u32).to_le_bytes());
        for (i, (&x, v)) in r[1..].iter().zip(d[8..].chunks_exact_mut(SIZE)).enumerate() {
            v.copy_from_slice(&value(i, x));
        }
    }
}

/// Write a whole waveform as COMTRADE (`cfg_path` + `.dat`).
pub fn write_comtrade(cfg_path: &Path, w: &Waveform, opts: &ComtradeOptions) -> Result<()> {
    let specs: Vec<ChannelSpec> = w
        .channels
        .iter()
        .map(|c| ChannelSpec::new(c.name.clone(), c.unit.clone()))
        .collect();
    let mut cw = ComtradeWriter::create(cfg_path, &specs, opts)?;
    crate::writer::write_all(&mut cw, w)?;
    cw.finish()
}
