//! COMTRADE (IEEE C37.111-1999 and -2013) waveform files: `.cfg` + `.dat`, ASCII and BINARY
//! (and, for 2013, BINARY32 and FLOAT32), analog channels with names, units and scaling.
//!
//! # Writing (streaming)
//! [`ComtradeWriter`] accepts one row at a time. Because the integer encodings need each channel's
//! scaling (`a`, `b`) before the first sample can be encoded, rows are spooled as raw `f64`: in
//! memory up to 1 MiB, beyond that in a temporary file `.<name>.dat.tmp-<pid>.spool` beside the
//! output, written 1 MiB at a time (on this project's 2-core VM a 64 MiB spool in memory was no
//! faster than the file and cost more CPU time in page faults); [`RowSink::finish`]
//! then computes, per channel, `b = (max + min) / 2` and `a = (max - min) / (2 * IMAX)` from the
//! observed range, encodes the `.dat` from the spool (a block of rows at a time), writes the `.cfg`
//! (sample count, scaling, rates) and removes the spool. The quantisation error is therefore at most `a / 2` = range / (4 * IMAX):
//! IMAX = 99 998 (ASCII), 32 767 (BINARY), 2 147 483 647 (BINARY32); FLOAT32 stores `f32` with a = 1.
//! Non-finite values are written as the standard's "missing" code and read back as NaN.
//!
//! Times: if the steps are uniform (relative spread below 1e-6) the `.cfg` declares one sample
//! rate (`nrates = 1`); otherwise `nrates = 0` and the per-sample timestamps are critical. Timestamps
//! count from the first sample in units of `timemult` microseconds, `timemult` being the smallest
//! power of ten that keeps the last timestamp below 4e9 (never below 1e-3, i.e. 1 ns).
//! The start timestamp is `options.start + t_first`; the trigger timestamp is `options.start`
//! (our t = 0), so [`read_comtrade`] restores absolute times as `(start - trigger) + time`.

use crate::atomic::AtomicFile;
use crate::error::{io_err, Error, Result};
use crate::waveform::{check_row, Channel, Waveform};
use crate::writer::{ChannelSpec, RowSink};
use std::fs::File;
use std::io::{BufReader, Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel};

/// The standard revision written in the `.cfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Revision {
    /// IEEE C37.111-1999.
    R1999,
    /// IEEE C37.111-2013 (IEC 60255-24:2013).
    #[default]
    R2013,
}

impl Revision {
    fn year(self) -> &'static str {
        match self {
            Revision::R1999 => "1999",
            Revision::R2013 => "2013",
        }
    }
}

/// The `.dat` encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DataFormat {
    /// Comma-separated text, integer values.
    Ascii,
    /// Little-endian binary, 16-bit signed values.
    #[default]
    Binary,
    /// Little-endian binary, 32-bit signed values (2013 only).
    Binary32,
    /// Little-endian binary, IEEE 754 single-precision values (2013 only).
    Float32,
}

impl DataFormat {
    fn name(self) -> &'static str {
        match self {
            DataFormat::Ascii => "ASCII",
            DataFormat::Binary => "BINARY",
            DataFormat::Binary32 => "BINARY32",
            DataFormat::Float32 => "FLOAT32",
        }
    }
    /// The largest integer magnitude used for encoded values (FLOAT32: not applicable, 0).
    pub fn imax(self) -> f64 {
        match self {
            DataFormat::Ascii => 99_998.0,
            DataFormat::Binary => 32_767.0,
            DataFormat::Binary32 => 2_147_483_647.0,
            DataFormat::Float32 => 0.0,
        }
    }
    fn value_bytes(self) -> usize {
        match self {
            DataFormat::Binary => 2,
            _ => 4,
        }
    }
}

/// A calendar timestamp (the `.cfg` start/trigger fields), UTC unless the file says otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timestamp {
    /// Year, e.g. 2026.
    pub year: i32,
    /// Month 1..=12.
    pub month: u32,
    /// Day 1..=31.
    pub day: u32,
    /// Hour 0..=23.
    pub hour: u32,
    /// Minute 0..=59.
    pub minute: u32,
    /// Seconds 0 <= s < 60 (fractional part resolved to 1 us in the file).
    pub second: f64,
}

impl Default for Timestamp {
    /// 2000-01-01 00:00:00, the default origin of simulated time.
    fn default() -> Self {
        Timestamp {
            year: 2000,
            month: 1,
            day: 1,
            hour: 0,
            minute: 0,
            second: 0.0,
        }
    }
}

impl Timestamp {
    /// Seconds since 1970-01-01 00:00:00 (proleptic Gregorian calendar).
    pub fn to_unix(&self) -> f64 {
        days_from_civil(self.year, self.month, self.day) as f64 * 86_400.0
            + self.hour as f64 * 3600.0
            + self.minute as f64 * 60.0
            + self.second
    }

    /// Whole microseconds since 1970-01-01 00:00:00 (exact in `i64`; seconds rounded to 1 us).
    pub fn to_unix_us(&self) -> i64 {
        let whole = days_from_civil(self.year, self.month, self.day) * 86_400
            + self.hour as i64 * 3600
            + self.minute as i64 * 60;
        whole * 1_000_000 + (self.second * 1e6).round() as i64
    }

    /// `self - other` in seconds, computed in whole microseconds (no loss of precision).
    pub fn seconds_since(&self, other: &Timestamp) -> f64 {
        (self.to_unix_us() - other.to_unix_us()) as f64 * 1e-6
    }

    /// This timestamp plus `s` seconds, rounded to 1 us.
    pub fn plus_seconds(&self, s: f64) -> Self {
        Self::from_unix_us(self.to_unix_us() + (s * 1e6).round() as i64)
    }

    /// The timestamp `s` seconds after 1970-01-01 00:00:00, rounded to 1 us.
    pub fn from_unix(s: f64) -> Self {
        Self::from_unix_us((s * 1e6).round() as i64)
    }

    /// The timestamp `us_total` microseconds after 1970-01-01 00:00:00.
    pub fn from_unix_us(us_total: i64) -> Self {
        let days = us_total.div_euclid(86_400_000_000);
        let rem = us_total.rem_euclid(86_400_000_000);
        let (year, month, day) = civil_from_days(days);
        let hour = (rem / 3_600_000_000) as u32;
        let minute = ((rem / 60_000_000) % 60) as u32;
        let second = (rem % 60_000_000) as f64 / 1e6;
        Timestamp {
            year,
            month,
            day,
            hour,
            minute,
            second,
        }
    }

    fn to_cfg(self) -> String {
        let us = (self.second * 1e6).round() as u64;
        format!(
            "{:02}/{:02}/{:04},{:02}:{:02}:{:02}.{:06}",
            self.day,
            self.month,
            self.year,
            self.hour,
            self.minute,
            us / 1_000_000,
            us % 1_000_000
        )
    }
}

// Howard Hinnant's days_from_civil / civil_from_days.
/// Days in month `m` (1..=12) of year `y` (proleptic Gregorian).
fn days_in_month(y: i32, m: u32) -> u32 {
    match m {
        4 | 6 | 9 | 11 => 30,
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        _ => 31,
    }
}

fn days_from_civil(y: i32, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y as i64 - 1 } else { y as i64 };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn civil_from_days(z: i64) -> (i32, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    ((if m <= 2 { y + 1 } else { y }) as i32, m, d)
}

/// Header fields and encoding of a COMTRADE file to write.
#[derive(Debug, Clone, PartialEq)]
pub struct ComtradeOptions {
    /// Station name (`.cfg` line 1; no commas).
    pub station: String,
    /// Recording device id (`.cfg` line 1; no commas).
    pub device: String,
    /// Standard revision.
    pub revision: Revision,
    /// `.dat` encoding.
    pub format: DataFormat,
    /// Nominal line frequency, Hz.
    pub line_frequency: f64,
    /// The calendar time of t = 0 s (the trigger timestamp).
    pub start: Timestamp,
}

impl Default for ComtradeOptions {
    fn default() -> Self {
        ComtradeOptions {
            station: "emt".into(),
            device: "emt-sim".into(),
            revision: Revision::R2013,
            format: DataFormat::Binary,
            line_frequency: 50.0,
            start: Timestamp::default(),
        }
    }
}

/// The `.dat` path beside a `.cfg` path (extension case follows the `.cfg`'s).
pub fn dat_path(cfg: &Path) -> PathBuf {
    let upper = cfg
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e == "CFG");
    cfg.with_extension(if upper { "DAT" } else { "dat" })
}

/// The spool is kept in memory up to this many `f64` values (1 MiB).
const SPOOL_MEM_VALUES: usize = 1 << 17;
/// Beyond that, values go to the spool file this many at a time (1 MiB), and the `.dat` is encoded
/// from blocks of rows of about this many values.
const SPOOL_CHUNK_VALUES: usize = 1 << 17;

/// The rows of a [`ComtradeWriter`] until `finish`: raw `f64`, time first, in memory and, past
/// [`SPOOL_MEM_VALUES`], the older ones in a temporary file.
struct Spool {
    /// The values not in the file (all of them while the spool is small).
    mem: Vec<f64>,
    /// The spool file, once the rows outgrew the memory, and the number of values in it.
    file: Option<(File, usize)>,
    /// Conversion buffer for the file writes.
    bytes: Vec<u8>,
    /// Values kept in memory before the first spill ([`SPOOL_MEM_VALUES`]; smaller in tests).
    mem_limit: usize,
}

impl Spool {
    fn new() -> Self {
        Spool {
            mem: Vec::new(),
            file: None,
            bytes: Vec::new(),
            mem_limit: SPOOL_MEM_VALUES,
        }
    }

    fn push(&mut self, t: f64, values: &[f64], path: &Path) -> std::io::Result<()> {
        self.mem.push(t);
        self.mem.extend_from_slice(values);
        let limit = if self.file.is_some() {
            SPOOL_CHUNK_VALUES
        } else {
            self.mem_limit
        };
        if self.mem.len() >= limit {
            self.spill(path)?;
        }
        Ok(())
    }

    /// Move the values in memory to the spool file (created at `path` the first time).
    fn spill(&mut self, path: &Path) -> std::io::Result<()> {
        if self.file.is_none() {
            let f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(path)?;
            self.file = Some((f, 0));
        }
        let Some((f, n)) = self.file.as_mut() else {
            return Ok(());
        };
        for chunk in self.mem.chunks(SPOOL_CHUNK_VALUES) {
            self.bytes.clear();
            for v in chunk {
                self.bytes.extend_from_slice(&v.to_le_bytes());
            }
            f.write_all(&self.bytes)?;
        }
        *n += self.mem.len();
        self.mem.clear();
        self.mem.shrink_to(SPOOL_CHUNK_VALUES + 4096);
        Ok(())
    }

    /// Call `each` with the rows in the spool file (if any) in order, in blocks of `block` values
    /// (whole rows); the rows in memory follow them, in `self.mem`.
    fn for_each_file_block(
        &mut self,
        block: usize,
        mut each: impl FnMut(&[f64]) -> Result<()>,
        err: impl Fn(std::io::Error) -> Error,
    ) -> Result<()> {
        if let Some((f, n)) = self.file.as_mut() {
            f.rewind().map_err(&err)?;
            let mut rd = BufReader::with_capacity(1 << 16, &*f);
            let mut vals = Vec::with_capacity(block);
            let mut left = *n;
            while left > 0 {
                let k = left.min(block);
                self.bytes.resize(8 * k, 0);
                rd.read_exact(&mut self.bytes).map_err(&err)?;
                vals.clear();
                vals.extend(
                    self.bytes
                        .chunks_exact(8)
                        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
                );
                each(&vals)?;
                left -= k;
            }
        }
        Ok(())
    }
}

/// `y.round()` (half away from zero) as an integer, without the libm call that `f64::round` is on
/// baseline x86-64: the same value for every finite |y| < 2^62 (the fractional part `y - trunc(y)`
/// is exact); NaN gives 0, like `NaN as i64`.
#[inline]
fn round_i64(y: f64) -> i64 {
    let t = y as i64;
    let f = y - t as f64;
    t + i64::from(f >= 0.5) - i64::from(f <= -0.5)
}

/// The scaled integer `round((x - b) / a)` within +-`imax` (|`imax`| < 2^62), as
/// `((x - b) / a).round().clamp(-imax, imax)`.
#[inline]
fn quantise(x: f64, a: f64, b: f64, imax: f64) -> i64 {
    // clamping first to one past the range does not change the clamped result
    let y = ((x - b) / a).clamp(-imax - 1.0, imax + 1.0);
    let imax = imax as i64;
    round_i64(y).clamp(-imax, imax)
}

/// A streaming COMTRADE writer (see the module docs for the spool and the scaling).
pub struct ComtradeWriter {
    cfg_path: PathBuf,
    spool_path: PathBuf,
    spool: Option<Spool>,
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
        Ok(ComtradeWriter {
            cfg_path: cfg_path.to_path_buf(),
            spool_path,
            spool: Some(Spool::new()),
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
        let (Some(mut spool), Some(mut out)) = (self.spool.take(), self.dat.take()) else {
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
        let mut k = -3i32;
        while span * 1e6 / 10f64.powi(k) >= 4e9 {
            k += 1;
        }
        let timemult_str = if k >= 0 {
            format!("1{}", "0".repeat(k as usize))
        } else {
            format!("0.{}1", "0".repeat((-k - 1) as usize))
        };
        let timemult: f64 = timemult_str.parse().expect("timemult literal");
        let tick = 1e-6 * timemult;

        // Encode the .dat from the spool, a block of rows at a time, each written with one call
        // by a writer thread while the next block is encoded. Both files are written under
        // temporary names, then the `.dat` and last the `.cfg` are renamed into place
        // (crate::atomic): a reader that finds the `.cfg` finds a complete pair.
        let dat = dat_path(&self.cfg_path);
        let enc = Encoding {
            fmt,
            a: &a,
            b: &b,
            imax,
            first_t: self.first_t,
            tick,
        };
        let enc = &enc;
        let width = n + 1;
        let block = (SPOOL_CHUNK_VALUES / width).max(1) * width;
        let cfg_path = &self.cfg_path;
        let mut out = std::thread::scope(|s| -> Result<AtomicFile> {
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
        out.flush().map_err(io_err(&dat))?;
        drop(spool);
        let _ = std::fs::remove_file(&self.spool_path);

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
        out.commit_as(&dat).map_err(io_err(&dat))?;
        if let Err(e) = cfg.commit() {
            let _ = std::fs::remove_file(&dat);
            return Err(io_err(&self.cfg_path)(e));
        }
        Ok(())
    }
}

impl RowSink for ComtradeWriter {
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        check_row(self.rows + 1, self.last_t, t, values, self.channels.len())?;
        let Some(spool) = self.spool.as_mut() else {
            return Err(Error::BadSample {
                row: self.rows + 1,
                message: "write after finish".into(),
            });
        };
        spool
            .push(t, values, &self.spool_path)
            .map_err(io_err(&self.cfg_path))?;
        for (i, &v) in values.iter().enumerate() {
            if v.is_finite() {
                self.lo[i] = self.lo[i].min(v);
                self.hi[i] = self.hi[i].max(v);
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
        self.rows += 1;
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

impl Encoding<'_> {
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

/// Parse `dd/mm/yyyy,hh:mm:ss.ssssss` (1999 and 2013), or `mm/dd/yy...` when `month_first` (the
/// 1991 revision); every field is range-checked (the error names the field).
fn parse_timestamp(
    s: &str,
    month_first: bool,
    perr: &dyn Fn(usize, String) -> Error,
) -> Result<(Timestamp, bool)> {
    let (date, time) = s
        .split_once(',')
        .ok_or_else(|| perr(1, format!("`{s}` is not `dd/mm/yyyy,hh:mm:ss.ssssss`")))?;
    let d: Vec<&str> = date.trim().split('/').collect();
    let tm: Vec<&str> = time.trim().split(':').collect();
    if d.len() != 3 || tm.len() != 3 {
        return Err(perr(
            1,
            format!("`{s}` is not `dd/mm/yyyy,hh:mm:ss.ssssss`"),
        ));
    }
    let num = |x: &str, col: usize| -> Result<u32> {
        x.trim()
            .parse()
            .map_err(|_| perr(col, format!("`{x}` is not a number")))
    };
    let (first, second_field, year) = (num(d[0], 1)?, num(d[1], 1)?, num(d[2], 1)?);
    let (day, month) = if month_first {
        (second_field, first)
    } else {
        (first, second_field)
    };
    let (hour, minute) = (num(tm[0], 2)?, num(tm[1], 2)?);
    let second: f64 = tm[2]
        .trim()
        .parse()
        .map_err(|_| perr(2, format!("`{}` is not a number", tm[2])))?;
    let nanos = tm[2]
        .split_once('.')
        .is_some_and(|(_, f)| f.trim().len() > 6);
    // Range checks: an out-of-range field would otherwise shift the time axis silently, and a huge
    // year overflows the i64 microsecond arithmetic of `Timestamp::to_unix_us`.
    let field = |col: usize, name: &str, value: u32, lo: u32, hi: u32| -> Result<()> {
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(perr(
                col,
                format!("timestamp `{s}`: {name} {value} is out of range {lo}..={hi}"),
            ))
        }
    };
    field(1, "year", year, 1, 9999)?;
    let year = year as i32;
    field(1, "month", month, 1, 12)?;
    field(1, "day", day, 1, days_in_month(year, month))?;
    field(2, "hour", hour, 0, 23)?;
    field(2, "minute", minute, 0, 59)?;
    // 60.x is a leap second.
    if !(second.is_finite() && (0.0..61.0).contains(&second)) {
        return Err(perr(
            2,
            format!(
                "timestamp `{s}`: seconds {} is out of range 0 <= s < 61",
                tm[2].trim()
            ),
        ));
    }
    Ok((
        Timestamp {
            year,
            month,
            day,
            hour,
            minute,
            second,
        },
        nanos,
    ))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("emt-analysis-comtrade-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    fn sample(uniform: bool) -> Waveform {
        let mut w = Waveform::with_channels(&["Va", "Ib", "Vdc"], &["V", "A", "V"]);
        let mut t = 0.0;
        for k in 0..2000 {
            let x = 2.0 * std::f64::consts::PI * 50.0 * t;
            w.push(
                t,
                &[
                    8980.0 * x.sin(),
                    120.0 * (x - 2.1).sin() + 3.0,
                    1800.0 + 0.0 * t,
                ],
            )
            .unwrap();
            t = if uniform {
                (k + 1) as f64 * 2e-5
            } else {
                t + 1e-5 * (1.0 + 0.5 * ((k as f64) * 0.7).sin())
            };
        }
        w
    }

    fn check(format: DataFormat, revision: Revision, uniform: bool) {
        let w = sample(uniform);
        let p = tmp(&format!(
            "rt_{}_{}_{uniform}.cfg",
            format.name(),
            revision.year()
        ));
        let opts = ComtradeOptions {
            format,
            revision,
            station: "Bus 7".into(),
            ..Default::default()
        };
        write_comtrade(&p, &w, &opts).unwrap();
        assert!(!PathBuf::from(format!("{}.spool", dat_path(&p).display())).exists());
        let h = read_cfg(&p).unwrap();
        assert_eq!(h.station, "Bus 7");
        assert_eq!(h.revision_year, revision.year());
        assert_eq!(h.format, format);
        assert_eq!(h.rates.last().unwrap().1, 2000);
        assert_eq!(h.rates[0].0 > 0.0, uniform);
        let r = read_comtrade(&p).unwrap();
        assert_eq!(r.time.len(), w.time.len());
        for (a, b) in r.time.iter().zip(&w.time) {
            assert!((a - b).abs() < 1e-9, "time {a} vs {b}");
        }
        for (i, (rc, wc)) in r.channels.iter().zip(&w.channels).enumerate() {
            assert_eq!(rc.name, wc.name);
            assert_eq!(rc.unit, wc.unit);
            let (lo, hi) = wc
                .values
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
            // Quantisation bound: half a step of the scaling (FLOAT32: f32 rounding).
            let tol = match format {
                DataFormat::Float32 => hi.abs().max(lo.abs()) * 6e-8,
                _ => (hi - lo) / (2.0 * format.imax()) * 0.5 * (1.0 + 1e-9) + hi.abs() * 1e-15,
            };
            let err = rc
                .values
                .iter()
                .zip(&wc.values)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                err <= tol.max(1e-12 * hi.abs()),
                "{format:?} ch{i}: err {err} > {tol}"
            );
        }
    }

    /// The libm-free rounding is `f64::round` exactly: halves, near-halves, negatives, large values.
    #[test]
    fn quantise_is_round_then_clamp() {
        let mut vals = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
        ];
        for k in -70_000..70_000 {
            let x = k as f64 * 0.5;
            // the neighbouring doubles (away from and towards zero; MSRV 1.85 has no next_up)
            let (up, down) = (
                f64::from_bits(x.to_bits() + 1),
                f64::from_bits(x.to_bits().max(1) - 1),
            );
            vals.extend([x, up, down]);
        }
        let mut z = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200_000 {
            z ^= z << 13;
            z ^= z >> 7;
            z ^= z << 17;
            vals.push((z >> 11) as f64 / (1u64 << 53) as f64 * 80_000.0 - 40_000.0);
        }
        vals.extend([
            1e300,
            -1e300,
            f64::MAX,
            4.5e15,
            -4.5e15,
            2f64.powi(60) + 0.0,
        ]);
        for &y in &vals {
            if y.abs() < 2f64.powi(62) {
                assert_eq!(round_i64(y), y.round() as i64, "{y:?}");
            }
            for imax in [
                DataFormat::Ascii.imax(),
                DataFormat::Binary.imax(),
                DataFormat::Binary32.imax(),
            ] {
                let want = y.round().clamp(-imax, imax) as i64;
                assert_eq!(quantise(y, 1.0, 0.0, imax), want, "{y:?} {imax}");
            }
        }
        assert_eq!(round_i64(f64::NAN), 0);
    }

    /// A long record (many spool chunks, the file's last one partial) reads back from the spool
    /// file in order: the same bytes whether it spilled after 1000 values or after 1 MiB, and the
    /// values read back.
    #[test]
    fn a_long_spilled_record_writes_the_same_dat() {
        let specs = [ChannelSpec::new("a", "V"), ChannelSpec::new("b", "A")];
        // block = SPOOL_CHUNK_VALUES / 3 rows: five blocks and a bit
        let rows = 5 * SPOOL_CHUNK_VALUES / 3 + 17;
        let mut files = Vec::new();
        for limit in [SPOOL_MEM_VALUES, 1000] {
            let p = tmp(&format!("split_{limit}.cfg"));
            let mut cw = ComtradeWriter::create(&p, &specs, &ComtradeOptions::default()).unwrap();
            cw.spool.as_mut().unwrap().mem_limit = limit;
            for k in 0..rows {
                let t = k as f64 * 1e-6;
                cw.write_row(t, &[(t * 314.159).sin() * 8980.0, (k % 977) as f64])
                    .unwrap();
            }
            cw.finish().unwrap();
            files.push((
                std::fs::read(&p).unwrap(),
                std::fs::read(dat_path(&p)).unwrap(),
            ));
        }
        assert_eq!(files[0].1.len(), rows * (8 + 2 * 2));
        assert!(files[0] == files[1], "the .cfg/.dat differ");
        let w = read_comtrade(&tmp(&format!("split_{SPOOL_MEM_VALUES}.cfg"))).unwrap();
        assert_eq!(w.time.len(), rows);
        // 16-bit samples: within a / 2 = 976 / (4 * 32767) of the value
        let last = w.channels[1].values[rows - 1];
        assert!((last - ((rows - 1) % 977) as f64).abs() < 0.008, "{last}");
    }

    /// A spool too large for memory goes to its temporary file and back: the same `.cfg` and
    /// `.dat` bytes as an in-memory spool, and no spool file left.
    #[test]
    fn a_spilled_spool_writes_the_same_files() {
        let w = sample(false);
        let specs: Vec<ChannelSpec> = w
            .channels
            .iter()
            .map(|c| ChannelSpec::new(c.name.clone(), c.unit.clone()))
            .collect();
        for format in [DataFormat::Binary, DataFormat::Ascii, DataFormat::Float32] {
            let opts = ComtradeOptions {
                format,
                ..Default::default()
            };
            let mut files = Vec::new();
            for limit in [SPOOL_MEM_VALUES, 1000] {
                let p = tmp(&format!("spill_{}_{limit}.cfg", format.name()));
                let mut cw = ComtradeWriter::create(&p, &specs, &opts).unwrap();
                cw.spool.as_mut().unwrap().mem_limit = limit;
                crate::writer::write_all(&mut cw, &w).unwrap();
                assert_eq!(cw.spool.as_ref().unwrap().file.is_some(), limit == 1000);
                cw.finish().unwrap();
                assert!(!cw.spool_path.exists());
                files.push((
                    std::fs::read(&p).unwrap(),
                    std::fs::read(dat_path(&p)).unwrap(),
                ));
            }
            assert_eq!(files[0], files[1], "{}", format.name());
        }
    }

    #[test]
    fn round_trip_all_formats_and_revisions() {
        for uniform in [true, false] {
            check(DataFormat::Ascii, Revision::R1999, uniform);
            check(DataFormat::Binary, Revision::R1999, uniform);
            check(DataFormat::Ascii, Revision::R2013, uniform);
            check(DataFormat::Binary, Revision::R2013, uniform);
            check(DataFormat::Binary32, Revision::R2013, uniform);
            check(DataFormat::Float32, Revision::R2013, uniform);
        }
    }

    #[test]
    fn missing_values_and_bad_options() {
        let p = tmp("nan.cfg");
        let mut cw = ComtradeWriter::create(
            &p,
            &[ChannelSpec::new("x", "V")],
            &ComtradeOptions::default(),
        )
        .unwrap();
        cw.write_row(0.0, &[1.0]).unwrap();
        cw.write_row(1e-3, &[f64::NAN]).unwrap();
        cw.write_row(2e-3, &[-1.0]).unwrap();
        cw.finish().unwrap();
        let r = read_comtrade(&p).unwrap();
        assert!(r.channels[0].values[1].is_nan());
        assert_eq!(r.channels[0].values[2], -1.0);
        let o = ComtradeOptions {
            revision: Revision::R1999,
            format: DataFormat::Float32,
            ..Default::default()
        };
        assert!(ComtradeWriter::create(&p, &[ChannelSpec::new("x", "V")], &o).is_err());
        assert!(ComtradeWriter::create(
            &p,
            &[ChannelSpec::new("x,y", "V")],
            &ComtradeOptions::default()
        )
        .is_err());
    }

    #[test]
    fn truncated_cfg_reports_the_line() {
        let p = tmp("trunc.cfg");
        std::fs::write(
            &p,
            "st,dev,1999\r\n1,1A,0D\r\n1,x,,,V,0.1,0,0,-32767,32767,1,1,P\r\n50\r\n",
        )
        .unwrap();
        let e = read_comtrade(&p).unwrap_err().to_string();
        assert!(e.contains("trunc.cfg:5:1"), "{e}");
    }

    /// A hand-written 1991-style record (no revision year, no timemult, 10-field analog lines)
    /// with one status channel, ASCII.
    #[test]
    fn reads_1991_ascii_with_status_channel() {
        let p = tmp("old.cfg");
        let cfg = "Sub,Relay\r\n2,1A,1D\r\n1,IA,A,,A,0.5,1.0,0,-1000,1000\r\n1,TRIP,,,0\r\n60\r\n1\r\n1000,3\r\n\
                   01/02/1995,10:00:00.000000\r\n01/02/1995,10:00:00.001000\r\nASCII\r\n";
        std::fs::write(&p, cfg).unwrap();
        std::fs::write(dat_path(&p), "1,0,10,0\r\n2,1000,-4,1\r\n3,2000,,1\r\n").unwrap();
        let w = read_comtrade(&p).unwrap();
        assert_eq!(w.names(), ["IA", "TRIP"]);
        assert_eq!(w.channels[0].values[..2], [6.0, -1.0]);
        assert!(w.channels[0].values[2].is_nan());
        assert_eq!(w.channels[1].values, [0.0, 1.0, 1.0]);
        // start 1 ms before the trigger: times -1 ms, 0, +1 ms at 1000 Hz
        for (a, b) in w.time.iter().zip([-1e-3, 0.0, 1e-3]) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    /// Timestamp fields are range-checked; the error names the line, the column (1 date, 2 time)
    /// and the field (a huge year used to overflow the microsecond arithmetic).
    #[test]
    fn timestamp_fields_are_range_checked() {
        let cfg = |start: &str, rev: &str| {
            format!(
                "st,dev{rev}\n1,1A,0D\n1,va,,,V,1.0,0.0,0.0,-32767,32767,1,1,P\n50\n1\n1000,3\n\
                 {start}\n01/01/2026,00:00:00.000000\nASCII\n1\n"
            )
        };
        let p = tmp("ts_range.cfg");
        for (start, loc, needle) in [
            (
                "01/06/1202009,00:00:00.000000",
                ":7:1:",
                "year 1202009 is out of range 1..=9999",
            ),
            (
                "01/13/2026,00:00:00.000000",
                ":7:1:",
                "month 13 is out of range 1..=12",
            ),
            (
                "29/02/2025,00:00:00.000000",
                ":7:1:",
                "day 29 is out of range 1..=28",
            ),
            (
                "00/01/2026,00:00:00.000000",
                ":7:1:",
                "day 0 is out of range 1..=31",
            ),
            (
                "01/01/2026,24:00:00.000000",
                ":7:2:",
                "hour 24 is out of range 0..=23",
            ),
            (
                "01/01/2026,00:60:00.000000",
                ":7:2:",
                "minute 60 is out of range 0..=59",
            ),
            (
                "01/01/2026,00:00:61.000000",
                ":7:2:",
                "seconds 61.000000 is out of range",
            ),
            (
                "01/01/2026,00:00:inf",
                ":7:2:",
                "seconds inf is out of range",
            ),
        ] {
            std::fs::write(&p, cfg(start, ",1999")).unwrap();
            let e = read_cfg(&p).unwrap_err().to_string();
            assert!(
                e.contains("ts_range.cfg") && e.contains(loc) && e.contains(needle),
                "{start}: {e}"
            );
        }
        // The last sample number must be a count (found by fuzzing: 4e91 overflowed a capacity).
        let big = cfg("01/01/2026,00:00:00.000000", ",1999").replace("1000,3", "1000,4e91");
        std::fs::write(&p, big).unwrap();
        let e = read_cfg(&p).unwrap_err().to_string();
        assert!(
            e.contains(":6:2:") && e.contains("is not a sample count"),
            "{e}"
        );
        // A leap day and a leap second are valid.
        std::fs::write(&p, cfg("29/02/2024,23:59:60.500000", ",1999")).unwrap();
        let h = read_cfg(&p).unwrap();
        assert_eq!((h.start.day, h.start.month, h.start.second), (29, 2, 60.5));
        // 1991 files write mm/dd/yy: 12/25 is 25 December, not month 25.
        std::fs::write(&p, cfg("12/25/1995,00:00:00.000000", "")).unwrap();
        let h = read_cfg(&p).unwrap();
        assert_eq!((h.start.day, h.start.month, h.start.year), (25, 12, 1995));
    }

    #[test]
    fn calendar_conversions() {
        let t = Timestamp {
            year: 2024,
            month: 2,
            day: 29,
            hour: 23,
            minute: 59,
            second: 59.5,
        };
        let back = Timestamp::from_unix(t.to_unix() + 0.75);
        assert_eq!(
            (back.year, back.month, back.day, back.hour, back.minute),
            (2024, 3, 1, 0, 0)
        );
        assert!((back.second - 0.25).abs() < 1e-9);
        assert_eq!(Timestamp::default().to_unix(), 946_684_800.0);
    }
}
