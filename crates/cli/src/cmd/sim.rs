//! `emt sim`: simulate a netlist and stream the probed waveforms to CSV (file or stdout) or COMTRADE.

use crate::exit::{CmdResult, Exit};
use emt_analysis::atomic::{partial_path, AtomicFile};
use emt_analysis::{ChannelSpec, ComtradeOptions, ComtradeWriter, RowSink};
use emt_core::{Controller, SimOptions, Simulation, Sink, SinkError};
use emt_netlist::{NetlistError, ProbeWhat, Severity};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::time::Instant;

/// Arguments of `emt sim`.
#[derive(clap::Args)]
pub struct Args {
    /// The netlist file (SPICE subset, see docs/netlist.md).
    pub netlist: PathBuf,
    /// Stop time, s (SPICE suffixes allowed: 200m); default the netlist's `.tran` TSTOP.
    #[arg(long, value_name = "S")]
    pub tstop: Option<String>,
    /// Time step, s (SPICE suffixes allowed: 1u); default `.tran` TMAX, else TSTEP.
    #[arg(long, value_name = "S")]
    pub dt: Option<String>,
    /// A probe: v(node), v(n1,n2) or i(element); `x1.node`, `x1.r3` inside instances. Repeatable.
    /// Default: the netlist's .save/.probe/.print selection, else all top-level node voltages.
    #[arg(long = "probe", value_name = "EXPR")]
    pub probes: Vec<String>,
    /// Output: `out.csv`, `out.cfg` (COMTRADE, `.dat` beside it), or `-` for CSV on standard output
    /// (the default).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Refuse up front a run that needs more time steps than this.
    #[arg(long, value_name = "N", default_value_t = crate::exit::DEFAULT_MAX_STEPS)]
    pub max_steps: f64,
    /// Print the step loop's statistics and profile by phase to standard error.
    #[arg(long)]
    pub stats: bool,
}

fn seconds(s: &str, what: &str) -> Result<f64, Exit> {
    match emt_netlist::parse_number(s.trim()) {
        Some(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(Exit::bad_input(format!(
            "--{what} `{s}` is not a positive time in seconds"
        ))),
    }
}

/// The CSV text: header `time,probe...`, then one row per step from TSTART, numbers with at least 10
/// significant digits (exact round trip) by [`push_num`], a block of rows at a time by
/// [`format_rows`] into one reused text buffer written with one `write_all`.
fn write_header<W: Write>(out: &mut W, labels: &[String]) -> std::io::Result<()> {
    let mut header = String::from("time");
    for l in labels {
        header.push(',');
        if l.contains([',', '"']) {
            header.push('"');
            header.push_str(&l.replace('"', "\"\""));
            header.push('"');
        } else {
            header.push_str(l);
        }
    }
    header.push('\n');
    out.write_all(header.as_bytes())
}

/// The longest number text [`push_num`] writes: zmij's longest shortest-round-trip form
/// (`-2.2250738585072014e-308`, 24 bytes); the padded form is at most 17 bytes.
const NUM_MAX: usize = 24;

/// Copy `s` (at most 32 bytes) to `out[pos..]` with at most two fixed-size copies (no `memcpy` call
/// for the usual 8..=32-byte number texts).
#[inline(always)]
fn put(out: &mut [u8], pos: usize, s: &[u8]) {
    let n = s.len();
    if n >= 16 {
        out[pos..pos + 16].copy_from_slice(&s[..16]);
        out[pos + n - 16..pos + n].copy_from_slice(&s[n - 16..]);
    } else if n >= 8 {
        out[pos..pos + 8].copy_from_slice(&s[..8]);
        out[pos + n - 8..pos + n].copy_from_slice(&s[n - 8..]);
    } else {
        out[pos..pos + n].copy_from_slice(s);
    }
}

/// Write `v` at `out[pos..]` and return the position after it; `out` must have [`NUM_MAX`] bytes of
/// room from `pos`. The text has at least 10 significant digits and never fewer than needed to read
/// back the same double: the shortest round-trip text (zmij's, which is ryu's with `e+` written `e`)
/// when it has 10 digits or more (`-6224.165725297748`, `1.2345678901e21`), else those digits padded
/// with zeros in scientific notation (`5.000000000e-1`). Zero is `0.000000000e0`, and non-finite
/// values `nan`, `inf`, `-inf`.
#[inline]
fn push_num(out: &mut [u8], pos: usize, v: f64, buf: &mut zmij::Buffer) -> usize {
    if !v.is_finite() {
        let s: &[u8] = if v.is_nan() {
            b"nan"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        };
        put(out, pos, s);
        return pos + s.len();
    }
    if v == 0.0 {
        put(out, pos, b"0.000000000e0");
        return pos + 13;
    }
    push_text(out, pos, v, buf.format_finite(v).as_bytes())
}

/// [`push_num`] for a finite nonzero `v` whose shortest text `s` zmij has written.
#[inline]
fn push_text(out: &mut [u8], pos: usize, v: f64, s: &[u8]) -> usize {
    let n = s.len();
    let lead = usize::from(s[0] == b'-');
    // 10 or more significant digits need 11 characters or more
    if n >= 11 + lead {
        // an exponent would be in the last 5 bytes (`e-308`)
        match s[n - 5..].iter().position(|&c| c == b'e') {
            // fixed notation with a nonzero leading digit: every digit is significant
            None if s[lead] != b'0' => {
                put(out, pos, s);
                return pos + n;
            }
            // `0.000ddd`
            None => {
                let zeros = s[lead + 2..].iter().take_while(|&&c| c == b'0').count();
                if n - lead - 2 - zeros >= 10 {
                    put(out, pos, s);
                    return pos + n;
                }
            }
            // `d.ddde-7` / `d.ddde+21`: digits = mantissa less the point
            Some(i) => {
                let e = n - 5 + i;
                if e - lead > 10 {
                    if s[e + 1] == b'+' {
                        put(out, pos, &s[..=e]);
                        put(out, pos + e + 1, &s[e + 2..]);
                        return pos + n - 1;
                    }
                    put(out, pos, s);
                    return pos + n;
                }
            }
        }
    }
    push_short(out, pos, v).unwrap_or_else(|| push_num_padded(out, pos, s))
}

/// 10^k for k = 0..=22, all exact in `f64`.
const POW10: [f64; 23] = {
    let mut p = [1.0; 23];
    let mut k = 1;
    while k < 23 {
        p[k] = p[k - 1] * 10.0;
        k += 1;
    }
    p
};

/// `00`, `01`, ..., `99`.
const DIGITS2: [[u8; 2]; 100] = {
    let mut d = [[0u8; 2]; 100];
    let mut k = 0;
    while k < 100 {
        d[k] = [b'0' + (k / 10) as u8, b'0' + (k % 10) as u8];
        k += 1;
    }
    d
};

/// Write `e` (|e| < 1000) as `e<digits>` or `e-<digits>` without leading zeros.
#[inline]
fn push_exp(out: &mut [u8], mut p: usize, e10: i32) -> usize {
    out[p] = b'e';
    p += 1;
    if e10 < 0 {
        out[p] = b'-';
        p += 1;
    }
    let e = e10.unsigned_abs();
    if e >= 100 {
        out[p] = b'0' + (e / 100) as u8;
        p += 1;
    }
    if e >= 10 {
        out[p] = b'0' + (e / 10 % 10) as u8;
        p += 1;
    }
    out[p] = b'0' + (e % 10) as u8;
    p + 1
}

/// `v` (finite, nonzero) in the padded form `d.ddddddddde<exp>` (10 digits) when it has at most 9
/// significant digits, without a shortest-digit search: with `e = floor(log10 |v|)` (or one less),
/// `r = round(|v| 10^(8-e))` is the candidate, and it is the value's digits exactly when
/// `r / 10^(8-e)`, one correctly rounded operation on exact operands, gives back `|v|` (the
/// decimals of 9 or 10 digits that read back as a double are unique: its rounding interval is
/// narrower than 1e-15 relative). `None` for a value with 10 or more digits, with `e` outside
/// -14..=29 (where 10^(8-e) is not exact), or in 8..=15 (see below).
#[inline]
fn push_short(out: &mut [u8], pos: usize, v: f64) -> Option<usize> {
    let a = v.abs();
    let bexp = ((a.to_bits() >> 52) & 0x7ff) as i64 - 1023;
    // floor(bexp log10 2) (exact for |bexp| < 5e6); log10 |v| is in [e, e + 1 + log10 2)
    let mut e = ((bexp * 661_971_961_083) >> 41) as i32;
    if !(-14..=29).contains(&e) {
        return None;
    }
    let k = 8 - e;
    let (r, back) = if k >= 0 {
        let p = POW10[k as usize];
        let r = (a * p).round();
        (r, r / p)
    } else {
        let p = POW10[(-k) as usize];
        let r = (a / p).round();
        (r, r * p)
    };
    if back != a || r >= 1e10 {
        return None;
    }
    let mut r = r as u64;
    if r >= 1_000_000_000 {
        // e was one low: 10 digits, of which the last must be a padding zero
        if r % 10 != 0 {
            return None;
        }
        r /= 10;
        e += 1;
    }
    if (8..=15).contains(&e) {
        // an integer of 9 to 16 digits: the shortest text `123000000.0` already has 10 characters
        // that count as digits, and is written as it is
        return None;
    }
    let r = r as u32;
    let mut p = pos;
    if v < 0.0 {
        out[p] = b'-';
        p += 1;
    }
    let rest = (r % 100_000_000) as usize;
    out[p] = b'0' + (r / 100_000_000) as u8;
    out[p + 1] = b'.';
    out[p + 2..p + 4].copy_from_slice(&DIGITS2[rest / 1_000_000]);
    out[p + 4..p + 6].copy_from_slice(&DIGITS2[rest / 10_000 % 100]);
    out[p + 6..p + 8].copy_from_slice(&DIGITS2[rest / 100 % 100]);
    out[p + 8..p + 10].copy_from_slice(&DIGITS2[rest % 100]);
    out[p + 10] = b'0';
    Some(push_exp(out, p + 11, e))
}

/// [`push_num`] for a shortest text `s` with fewer than 10 significant digits that
/// [`push_short`] did not take: its digits padded with zeros (also correct, if slower, for any text).
#[inline(never)]
fn push_num_padded(out: &mut [u8], pos: usize, s: &[u8]) -> usize {
    let neg = s[0] == b'-';
    let m = &s[usize::from(neg)..];
    // significant digits (from the first nonzero one, at most 17), prefilled with the zeros of the
    // padding; digits before the point; zeros before the first nonzero digit; where the exponent is
    let mut dig = [b'0'; 24];
    let (mut nd, mut point, mut zeros, mut e_at) = (0usize, None, 0i32, m.len());
    for (i, &c) in m.iter().enumerate() {
        match c {
            b'.' => point = Some(i as i32),
            b'e' => {
                e_at = i;
                break;
            }
            b'0' if nd == 0 => zeros += 1,
            _ => {
                dig[nd] = c;
                nd += 1;
            }
        }
    }
    if nd >= 10 {
        // enough digits: the text as it is, without the `+` of a positive exponent
        return match m[e_at..].get(1) {
            Some(b'+') => {
                let k = s.len() - m.len() + e_at + 1;
                put(out, pos, &s[..k]);
                put(out, pos + k, &s[k + 1..]);
                pos + s.len() - 1
            }
            _ => {
                put(out, pos, s);
                pos + s.len()
            }
        };
    }
    let mut exp = 0i32;
    if e_at < m.len() {
        let mut i = e_at + 1;
        let sign = match m.get(i) {
            Some(b'-') => {
                i += 1;
                -1
            }
            Some(b'+') => {
                i += 1;
                1
            }
            _ => 1,
        };
        for &c in &m[i..] {
            exp = exp * 10 + i32::from(c - b'0');
        }
        exp *= sign;
    }
    let point = point.unwrap_or(e_at as i32);
    let mut p = pos;
    if neg {
        out[p] = b'-';
        p += 1;
    }
    // d.ddddddddd: the digits then the prefilled zeros, 10 in all
    out[p] = dig[0];
    out[p + 1] = b'.';
    out[p + 2..p + 11].copy_from_slice(&dig[1..10]);
    push_exp(out, p + 11, exp + point - 1 - zeros)
}

/// Format the rows of `block` (`width` numbers each) as CSV lines into `text` (grown as needed, never
/// shrunk: its length is room, not content); returns the length of the text.
///
/// The values after the time are formatted two at a time into two buffers, both before either text
/// is copied: the copy of a text just written by zmij (in pieces) waits for those stores to retire,
/// and the second conversion fills that wait.
fn format_rows(
    block: &[f64],
    width: usize,
    text: &mut Vec<u8>,
    num: &mut [zmij::Buffer; 2],
) -> usize {
    let rows = block.len() / width.max(1);
    let room = rows * width * (NUM_MAX + 1);
    if text.len() < room {
        text.resize(room, 0);
    }
    let mut pos = 0;
    for row in block.chunks_exact(width) {
        // the time: usually few digits (k dt), so the padded form is tried first
        let t = row[0];
        let [na, nb] = num;
        pos = match t.is_finite() && t != 0.0 {
            true => push_short(text, pos, t).unwrap_or_else(|| push_num(text, pos, t, na)),
            false => push_num(text, pos, t, na),
        };
        let mut pairs = row[1..].chunks_exact(2);
        for xy in &mut pairs {
            let (x, y) = (xy[0], xy[1]);
            if x.is_finite() && y.is_finite() && x != 0.0 && y != 0.0 {
                let (sx, sy) = (
                    na.format_finite(x).as_bytes(),
                    nb.format_finite(y).as_bytes(),
                );
                text[pos] = b',';
                pos = push_text(text, pos + 1, x, sx);
                text[pos] = b',';
                pos = push_text(text, pos + 1, y, sy);
            } else {
                text[pos] = b',';
                pos = push_num(text, pos + 1, x, na);
                text[pos] = b',';
                pos = push_num(text, pos + 1, y, nb);
            }
        }
        for &v in pairs.remainder() {
            text[pos] = b',';
            pos = push_num(text, pos + 1, v, na);
        }
        text[pos] = b'\n';
        pos += 1;
    }
    pos
}

/// Rows per block handed to a formatting thread.
const BLOCK_ROWS: usize = 4096;

/// Formatting threads of the CSV output: two when the machine has at least two cores (the step loop
/// and two formatters share them: formatting 8 numbers costs about as much as a small network's step),
/// else one. The file does not depend on it.
fn csv_formatters() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// The simulation side of the output: rows (time first) are collected in blocks and handed, in turn,
/// to the receiving threads (CSV: the formatters, whose texts a writer thread writes in the same turn,
/// so that the rows stay in order and the file is the same as a single-threaded write; COMTRADE: the
/// spool thread). Block buffers are recycled, so the step loop does not allocate once warm.
struct BlockSink<'a> {
    block: Vec<f64>,
    width: usize,
    tstart: f64,
    tx: Vec<SyncSender<Vec<f64>>>,
    sent: usize,
    back: Receiver<Vec<f64>>,
    stop: &'a AtomicBool,
}

impl<'a> BlockSink<'a> {
    /// Rows of `width` values (time first) from `tstart`, in blocks sent to `tx` in turn; emptied
    /// blocks come back through `back`; `stop` set by a consumer stops the run.
    fn new(
        width: usize,
        tstart: f64,
        tx: Vec<SyncSender<Vec<f64>>>,
        back: Receiver<Vec<f64>>,
        stop: &'a AtomicBool,
    ) -> Self {
        BlockSink {
            block: Vec::with_capacity(width * BLOCK_ROWS),
            width,
            tstart,
            tx,
            sent: 0,
            back,
            stop,
        }
    }

    /// Run `body` on this sink, then send the last block and close the channels.
    fn drive<R>(mut self, body: impl FnOnce(&mut dyn Sink) -> R) -> R {
        let r = body(&mut self);
        let _ = self.send();
        self.tx.clear();
        r
    }

    fn send(&mut self) -> Result<(), SinkError> {
        if self.block.is_empty() || self.tx.is_empty() {
            return Ok(());
        }
        let next = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.width * BLOCK_ROWS));
        let full = std::mem::replace(&mut self.block, next);
        let k = self.sent % self.tx.len();
        self.sent += 1;
        self.tx[k]
            .send(full)
            .map_err(|_| SinkError("the CSV writer stopped".into()))
    }
}

impl Sink for BlockSink<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if self.stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        if t < self.tstart {
            return Ok(true);
        }
        self.block.push(t);
        self.block.extend_from_slice(values);
        if self.block.len() >= self.width * BLOCK_ROWS {
            self.send()?;
        }
        Ok(true)
    }
}

/// Run `body` with a CSV sink writing to `out`; returns the body's result and the writer, flushed, or
/// its first write error (a broken pipe, e.g. `| head`, is `ErrorKind::BrokenPipe`: the caller stops
/// quietly).
fn with_csv<W: Write + Send, R>(
    out: W,
    labels: &[String],
    tstart: f64,
    body: impl FnOnce(&mut dyn Sink) -> R,
) -> (R, std::io::Result<W>) {
    with_csv_threads(out, labels, tstart, csv_formatters(), None, body)
}

/// Bytes of CSV text between two early syncs of the file being written (see [`with_csv_threads`]).
const SYNC_EVERY: usize = 16 << 20;

/// [`with_csv`] with `formatters` formatting threads (at least one). With `synced`, the path of the
/// file that `out` writes, a thread asks the kernel every [`SYNC_EVERY`] bytes to write the file's
/// data to disk (`fdatasync`) while the run goes on, so that the sync before the final rename
/// (`AtomicFile::commit`) finds little left to do; errors of these early syncs are left to that one.
fn with_csv_threads<W: Write + Send, R>(
    out: W,
    labels: &[String],
    tstart: f64,
    formatters: usize,
    synced: Option<&Path>,
    body: impl FnOnce(&mut dyn Sink) -> R,
) -> (R, std::io::Result<W>) {
    let width = labels.len() + 1;
    let formatters = formatters.max(1);
    let (back_tx, back_rx) = channel::<Vec<f64>>();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let stop_ref = &stop;
        // at most one sync request waits; more while a sync runs are dropped (the next one covers them)
        let (sync_tx, sync_rx) = sync_channel::<()>(1);
        let sync_tx = synced.and_then(|path| {
            let f = std::fs::File::open(path).ok()?;
            s.spawn(move || {
                for () in sync_rx {
                    let _ = f.sync_data();
                }
            });
            Some(sync_tx)
        });
        // formatter k: blocks k, k + F, k + 2F, ... in; their texts (buffer, length) out, in order
        let mut block_txs = Vec::with_capacity(formatters);
        let mut texts = Vec::with_capacity(formatters);
        for _ in 0..formatters {
            let (block_tx, block_rx) = sync_channel::<Vec<f64>>(2);
            let (text_tx, text_rx) = sync_channel::<(Vec<u8>, usize)>(2);
            let (spare_tx, spare_rx) = channel::<Vec<u8>>();
            let back = back_tx.clone();
            s.spawn(move || {
                let mut num = [zmij::Buffer::new(), zmij::Buffer::new()];
                for mut block in block_rx {
                    let mut text = spare_rx.try_recv().unwrap_or_default();
                    let len = format_rows(&block, width, &mut text, &mut num);
                    block.clear();
                    let _ = back.send(block);
                    if text_tx.send((text, len)).is_err() {
                        break;
                    }
                }
            });
            block_txs.push(block_tx);
            texts.push((text_rx, spare_tx));
        }
        drop(back_tx);
        let writer = s.spawn(move || -> std::io::Result<W> {
            let mut out = out;
            let mut err = write_header(&mut out, labels).err();
            if err.is_some() {
                stop_ref.store(true, Ordering::Relaxed);
            }
            // the texts in block order; the first formatter with nothing more ends the file
            let mut unsynced = 0;
            for k in (0..formatters).cycle() {
                let Ok((text, len)) = texts[k].0.recv() else {
                    break;
                };
                if err.is_none() {
                    if let Err(e) = out.write_all(&text[..len]) {
                        err = Some(e);
                        stop_ref.store(true, Ordering::Relaxed);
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
            // an error stops the run at its next step; the formatters drain what was sent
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
        });
        let r = BlockSink::new(width, tstart, block_txs, back_rx, stop_ref).drive(body);
        let w = writer
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the CSV writer thread panicked")));
        (r, w)
    })
}

/// Run `body` with a sink whose rows (from `tstart`) a second thread passes to the COMTRADE writer
/// `w` (which spools them for the `.dat`), in blocks as for the CSV output, so that the step loop only
/// copies each row once. Returns the body's result and the writer, to be finished, or its first
/// error (the writer is then dropped: no file is left).
fn with_cfg<R>(
    w: ComtradeWriter,
    width: usize,
    tstart: f64,
    body: impl FnOnce(&mut dyn Sink) -> R,
) -> (R, Result<ComtradeWriter, String>) {
    let (tx, rx) = sync_channel::<Vec<f64>>(4);
    let (back_tx, back_rx) = channel::<Vec<f64>>();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let stop_ref = &stop;
        let spooler = s.spawn(move || -> Result<ComtradeWriter, String> {
            let mut w = w;
            let mut err = None;
            for mut block in rx {
                if err.is_none() {
                    for row in block.chunks_exact(width) {
                        if let Err(e) = w.write_row(row[0], &row[1..]) {
                            err = Some(e.to_string());
                            stop_ref.store(true, Ordering::Relaxed);
                            break;
                        }
                    }
                }
                block.clear();
                let _ = back_tx.send(block);
            }
            match err {
                None => Ok(w),
                Some(e) => Err(e),
            }
        });
        let r = BlockSink::new(width, tstart, vec![tx], back_rx, stop_ref).drive(body);
        let w = spooler
            .join()
            .unwrap_or_else(|_| Err("the COMTRADE spool thread panicked".into()));
        (r, w)
    })
}

/// Stops the run at the first recorded step after Ctrl-C (`crate::interrupt`), after passing that
/// step on, and remembers the last recorded time.
struct Interruptible<'a> {
    inner: &'a mut dyn Sink,
    last_t: Option<f64>,
    interrupted: bool,
}

impl Sink for Interruptible<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        let go_on = self.inner.record(t, values)?;
        self.last_t = Some(t);
        if crate::interrupt::requested() {
            self.interrupted = true;
            return Ok(false);
        }
        Ok(go_on)
    }
}

/// How a run ended, for the output files.
enum Ending {
    /// Reached the stop time: the file goes to its final name.
    Complete,
    /// Stopped by Ctrl-C: the rows so far go to `<name>.partial.<ext>`, marked with this note
    /// ("interrupted (Ctrl-C) at t = ... s of ... s"); exit code 130.
    Interrupted(String),
    /// The simulation failed: the rows so far go to `<name>.partial.<ext>` with this note; exit 1.
    Failed(String),
    /// Writing the output failed (full disk, ...): no file is left.
    OutputFailed,
}

/// Run the simulation through an [`Interruptible`] wrapper around `sink`; returns the result and how
/// the run ended.
fn run_to_end(
    sim: &mut Simulation,
    tstop: f64,
    controllers: &mut [&mut dyn Controller],
    sink: &mut dyn Sink,
) -> (Result<emt_core::RunStats, emt_core::SimError>, Ending) {
    let mut w = Interruptible {
        inner: sink,
        last_t: None,
        interrupted: false,
    };
    let r = sim.run(tstop, controllers, &mut w);
    let reached = w
        .last_t
        .map_or_else(|| "no step".to_string(), |t| format!("t = {t} s"));
    let ending = match &r {
        Ok(_) if w.interrupted => Ending::Interrupted(format!(
            "interrupted ({}) at {reached} of {tstop} s",
            crate::interrupt::reason()
        )),
        Ok(_) => Ending::Complete,
        Err(emt_core::SimError::Sink { .. }) => Ending::OutputFailed,
        Err(e) => Ending::Failed(format!("simulation failed after {reached}: {e}")),
    };
    (r, ending)
}

/// The `--stats` table of `emt sim` and `emt run`: speed, solver counts and the step loop's profile by
/// phase (`emt_core::PhaseTimes`; the phases other than factorisation are sampled estimates).
pub(crate) fn stats_table(s: &emt_core::RunStats, simulated_s: f64) -> String {
    use std::fmt::Write as _;
    let p = &s.phases;
    let run = p.run_ns as f64 * 1e-9;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "  step loop: {:.3} s wall for {:.4} s simulated = {:.3} s per simulated second, {:.0} steps/s, {:.0} ns/step",
        run,
        simulated_s,
        if simulated_s > 0.0 { run / simulated_s } else { f64::NAN },
        s.steps as f64 / run.max(1e-12),
        p.run_ns as f64 / (s.steps.max(1)) as f64
    );
    let _ = writeln!(
        o,
        "  network: {} unknowns, {} nonzeros in L+U (critical path {}); {} solves, {} re-solves (max {} in a step), {} interpolated events",
        s.unknowns, s.lu_nonzeros, s.solve_critical_path, s.solves, s.resolves, s.max_resolves_in_step, s.interpolated_events
    );
    let _ = writeln!(
        o,
        "  switching states: {} factorisations, {} cache hits, {} cached",
        s.factorisations, s.cache_hits, s.cached_states
    );
    let phases = [
        ("assembly (sources, history injections)", p.assembly_ns),
        ("triangular solve", p.solve_ns),
        ("history update (branch states)", p.update_ns),
        ("switching (events, interpolation, cache)", p.switching_ns),
        ("factorisation (cache misses, measured)", p.factorise_ns),
        ("controllers", p.controllers_ns),
        ("output (probes, sink)", p.output_ns),
    ];
    let listed: u64 = phases.iter().map(|x| x.1).sum();
    let _ = writeln!(
        o,
        "  {:<42} {:>9} {:>7} {:>9}   ({} of {} steps timed, {} dropped as descheduled)",
        "phase", "s", "%", "ns/step", p.sampled_steps, s.steps, p.dropped_samples
    );
    let other = p.run_ns.saturating_sub(listed);
    for (name, ns) in phases
        .iter()
        .copied()
        .chain([("other (checks, loop; time descheduled)", other)])
    {
        let _ = writeln!(
            o,
            "  {:<42} {:>9.4} {:>6.1}% {:>9.1}",
            name,
            ns as f64 * 1e-9,
            100.0 * ns as f64 / p.run_ns.max(1) as f64,
            ns as f64 / s.steps.max(1) as f64
        );
    }
    o
}

/// Run `emt sim`.
pub fn run(args: Args) -> CmdResult {
    let started = Instant::now();
    if std::fs::metadata(&args.netlist).is_ok_and(|m| m.is_file() && m.len() == 0) {
        return Err(Exit::bad_input(format!(
            "{}: the netlist is empty (a title line, elements and a `.tran` are expected)",
            args.netlist.display()
        )));
    }
    let loaded = match emt_netlist::load(&args.netlist) {
        Ok(l) => l,
        Err(NetlistError::Invalid { diagnostics }) => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            let n = diagnostics
                .iter()
                .filter(|d| d.severity == Severity::Error)
                .count();
            return Err(Exit::bad_input(format!(
                "{n} error(s) in {}",
                args.netlist.display()
            )));
        }
        Err(e) => return Err(Exit::bad_input(e)),
    };
    for d in &loaded.diagnostics {
        eprintln!("{d}");
    }
    let nl = &loaded.netlist;
    let tran = nl.tran.as_ref();
    let tstop = match (&args.tstop, tran) {
        (Some(s), _) => seconds(s, "tstop")?,
        (None, Some(t)) => t.tstop,
        (None, None) => {
            return Err(Exit::bad_input(format!(
                "{}: no `.tran` in the netlist and no --tstop",
                args.netlist.display()
            )))
        }
    };
    let dt = match (&args.dt, tran) {
        (Some(s), _) => seconds(s, "dt")?,
        (None, Some(t)) => t.dt(),
        (None, None) => {
            return Err(Exit::bad_input(format!(
                "{}: no `.tran` in the netlist and no --dt",
                args.netlist.display()
            )))
        }
    };
    let tstart = tran.map_or(0.0, |t| t.tstart);
    if dt > tstop {
        return Err(Exit::bad_input(format!(
            "time step {dt} s is longer than the stop time {tstop} s"
        )));
    }
    crate::exit::check_steps(
        &args.netlist.display().to_string(),
        tstop,
        dt,
        args.max_steps,
    )?;
    // probes: command line, netlist selection, all top-level nodes
    let mut probes: Vec<(String, ProbeWhat)> = Vec::new();
    if !args.probes.is_empty() {
        let mut bad = Vec::new();
        for p in &args.probes {
            match emt_netlist::parse_probe(p).and_then(|w| nl.check_probe(&w).map(|_| w)) {
                Ok(w) => probes.push((p.to_ascii_lowercase(), w)),
                Err(e) => bad.push(format!("--probe `{p}`: {e}")),
            }
        }
        if !bad.is_empty() {
            return Err(Exit::bad_input(bad.join("\n")));
        }
    } else if !nl.probes.is_empty() {
        probes = nl
            .probes
            .iter()
            .map(|p| (p.label.clone(), p.what.clone()))
            .collect();
    } else {
        probes = nl
            .top_nodes
            .iter()
            .map(|n| (format!("v({n})"), ProbeWhat::V(n.clone(), None)))
            .collect();
    }
    let built = match emt_netlist::build(nl) {
        Ok(b) => b,
        Err(NetlistError::Invalid { diagnostics }) => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            return Err(Exit::bad_input(format!(
                "{} error(s) in {}",
                diagnostics.len(),
                args.netlist.display()
            )));
        }
        Err(e) => return Err(Exit::bad_input(e)),
    };
    let mut core_probes = Vec::with_capacity(probes.len());
    for (label, w) in &probes {
        core_probes.push(
            built
                .probe(w)
                .map_err(|e| Exit::bad_input(format!("probe `{label}`: {e}")))?,
        );
    }
    let mut control = built.control.clone();
    let needs_control = control.is_needed();
    for e in &nl.elements {
        if let emt_netlist::ElementKind::Igbt { ctrl: None, .. } = e.kind {
            eprintln!("warning: {}: IGBT `{}` has no `ctrl=` and no controller drives it in `emt sim`: it stays off", e.span, e.name);
        }
    }
    let mut sim_opts = SimOptions::new(dt);
    sim_opts.profile = args.stats;
    let mut sim = Simulation::new(built.circuit, sim_opts)
        .map_err(|e| Exit::bad_input(format!("{}: {e}", args.netlist.display())))?;
    for p in core_probes {
        sim.add_probe(p)
            .map_err(|e| Exit::bad_input(format!("{}: {e}", args.netlist.display())))?;
    }
    let labels: Vec<String> = probes.iter().map(|p| p.0.clone()).collect();
    let mut controllers: Vec<&mut dyn Controller> = Vec::new();
    if needs_control {
        controllers.push(&mut control);
    }

    let out = args.output.as_deref().filter(|p| *p != Path::new("-"));
    let ext = out
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    if let Err(e) = crate::interrupt::install() {
        eprintln!("warning: {e}");
    }
    let cannot_create = |path: &Path, e: &dyn std::fmt::Display| {
        Exit::bad_input(format!("cannot create `{}`: {e}", path.display()))
    };
    let write_failed = |path: &Path, e: &dyn std::fmt::Display| {
        Exit::failed(format!(
            "writing `{}` failed: {e} (no output file was left)",
            path.display()
        ))
    };
    // Each arm runs the simulation and leaves its output complete under the final name, incomplete
    // under `<name>.partial.<ext>` (Ctrl-C, failed simulation) or absent (the output failed).
    let (result, ending, written) = match (out, ext.as_deref()) {
        (None, _) => {
            let stdout = BufWriter::with_capacity(1 << 16, std::io::stdout());
            let ((r, ending), w) = with_csv(stdout, &labels, tstart, |sink| {
                run_to_end(&mut sim, tstop, &mut controllers, sink)
            });
            match w {
                Ok(mut o) => {
                    if let Ending::Interrupted(note) | Ending::Failed(note) = &ending {
                        let _ = writeln!(o, "# incomplete: {note}").and_then(|()| o.flush());
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(Exit::failed(format!("standard output: {e}"))),
            }
            (r, ending, PathBuf::from("standard output"))
        }
        (Some(path), Some("csv")) => {
            let f = AtomicFile::create(path).map_err(|e| cannot_create(path, &e))?;
            let tmp = emt_analysis::atomic::temp_path(path);
            let ((r, ending), w) =
                with_csv_threads(f, &labels, tstart, csv_formatters(), Some(&tmp), |sink| {
                    run_to_end(&mut sim, tstop, &mut controllers, sink)
                });
            // On a write error the writer thread dropped the file: its temporary name is gone.
            let mut f = w.map_err(|e| write_failed(path, &e))?;
            let written = match &ending {
                Ending::Complete => {
                    f.commit().map_err(|e| write_failed(path, &e))?;
                    path.to_path_buf()
                }
                Ending::Interrupted(note) | Ending::Failed(note) => {
                    let p = partial_path(path);
                    writeln!(f, "# incomplete: {note}")
                        .and_then(|()| f.commit_as(&p))
                        .map_err(|e| write_failed(&p, &e))?;
                    p
                }
                Ending::OutputFailed => PathBuf::new(),
            };
            (r, ending, written)
        }
        (Some(path), Some("cfg")) => {
            let specs: Vec<ChannelSpec> = probes
                .iter()
                .map(|(l, w)| {
                    ChannelSpec::new(
                        l.replace(',', ";"),
                        if matches!(w, ProbeWhat::V(..)) {
                            "V"
                        } else {
                            "A"
                        },
                    )
                })
                .collect();
            let w = ComtradeWriter::create(path, &specs, &ComtradeOptions::default())
                .map_err(|e| cannot_create(path, &e))?;
            let ((r, ending), w) = with_cfg(w, labels.len() + 1, tstart, |sink| {
                run_to_end(&mut sim, tstop, &mut controllers, sink)
            });
            let mut w = w.map_err(|e| write_failed(path, &e))?;
            let written = match &ending {
                Ending::Complete => {
                    w.finish().map_err(|e| write_failed(path, &e))?;
                    path.to_path_buf()
                }
                Ending::Interrupted(note) | Ending::Failed(note) => {
                    let p = partial_path(path);
                    match w.finish_partial(&p, note) {
                        Ok(()) => p,
                        // No rows yet (stopped before the first sample): nothing to keep.
                        Err(emt_analysis::Error::BadSample { .. }) => {
                            PathBuf::from("(no file: no rows)")
                        }
                        Err(e) => return Err(write_failed(&p, &e)),
                    }
                }
                Ending::OutputFailed => PathBuf::new(),
            };
            (r, ending, written)
        }
        (Some(path), _) => {
            return Err(Exit::bad_input(format!(
                "output `{}`: unknown format (use .csv, .cfg or -)",
                path.display()
            )))
        }
    };
    let stats = match (result, ending) {
        (Ok(stats), Ending::Complete) => stats,
        (_, Ending::Interrupted(note)) => {
            eprintln!(
                "emt sim: {note}; the waveforms up to there are in {} (marked incomplete)",
                written.display()
            );
            return Ok(ExitCode::from(crate::interrupt::exit_code()));
        }
        (Err(e), Ending::OutputFailed) => {
            let file = out.map_or_else(|| "standard output".into(), |p| p.display().to_string());
            return Err(Exit::failed(format!(
                "writing `{file}` failed: {e} (no output file was left)"
            )));
        }
        (r, _) => {
            if let Err(e) = &r {
                eprintln!(
                    "emt sim: the waveforms up to the failure are in {} (marked incomplete)",
                    written.display()
                );
                return Err(Exit::failed(format!(
                    "simulation of {} failed: {e}",
                    args.netlist.display()
                )));
            }
            return Err(Exit::failed("internal: inconsistent run ending"));
        }
    };
    eprintln!(
        "emt sim: {} steps, {} re-solves, {} factorisations, {} cache hits, {:.3} s wall",
        stats.steps,
        stats.resolves,
        stats.factorisations,
        stats.cache_hits,
        started.elapsed().as_secs_f64()
    );
    if args.stats {
        eprint!("{}", stats_table(&stats, tstop));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::push_num;

    /// A disk with room for `.0` more bytes: then every write fails with ENOSPC.
    struct FullAfter(usize);

    impl std::io::Write for FullAfter {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.0 == 0 {
                return Err(std::io::Error::from_raw_os_error(28));
            }
            let n = b.len().min(self.0);
            self.0 -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// The CSV output stops the run (the sink answers `Ok(false)`) and hands back the ENOSPC error
    /// once the writer fails, instead of panicking or carrying on.
    #[test]
    fn a_full_disk_stops_the_run_and_returns_the_error() {
        let labels = vec!["v(a)".to_string()];
        let limit = 10_000_000u64;
        let (recorded, w) = super::with_csv(FullAfter(50_000), &labels, 0.0, |sink| {
            let mut k = 0u64;
            while k < limit && matches!(sink.record(k as f64 * 1e-6, &[1.0]), Ok(true)) {
                k += 1;
            }
            k
        });
        let e = w.err().expect("the write error");
        assert_eq!(e.raw_os_error(), Some(28), "{e}");
        assert_eq!(e.kind(), std::io::ErrorKind::StorageFull);
        assert!(recorded < limit, "the sink never asked the run to stop");
    }

    /// One, two or three formatting threads write the same bytes: the rows in order, the header
    /// first, over many blocks and a last partial one.
    #[test]
    fn the_file_does_not_depend_on_the_formatter_count() {
        let labels = vec![
            "v(a)".to_string(),
            "i(\"x\",y)".to_string(),
            "v(c)".to_string(),
        ];
        let rows = 3 * super::BLOCK_ROWS + 123;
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
        let write = |formatters: usize| -> Vec<u8> {
            let (n, w) =
                super::with_csv_threads(Vec::new(), &labels, 2e-6, formatters, None, |sink| {
                    let mut n = 0;
                    for k in 0..rows {
                        if sink.record(k as f64 * 1e-6, &values(k)).unwrap() {
                            n += 1;
                        }
                    }
                    n
                });
            assert_eq!(n, rows);
            w.unwrap()
        };
        let one = write(1);
        let text = std::str::from_utf8(&one).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "time,v(a),\"i(\"\"x\"\",y)\",v(c)");
        // rows before TSTART = 2 us are not written
        assert_eq!(lines.len(), 1 + rows - 2);
        assert!(lines[1].starts_with("2.000000000e-6,"), "{}", lines[1]);
        for (k, l) in lines[1..].iter().enumerate() {
            let t = (k + 2) as f64 * 1e-6;
            let want: Vec<String> = [t].iter().chain(&values(k + 2)).map(|&v| fmt(v)).collect();
            assert_eq!(*l, want.join(","), "row {k}");
        }
        assert_eq!(write(2), one);
        assert_eq!(write(3), one);
    }

    fn fmt(v: f64) -> String {
        let mut s = vec![0u8; super::NUM_MAX];
        let n = push_num(&mut s, 0, v, &mut zmij::Buffer::new());
        s.truncate(n);
        String::from_utf8(s).unwrap()
    }

    /// The significant digits of a number text (from the first nonzero digit, trailing zeros
    /// dropped) and whether it has an exponent.
    fn digits(s: &str) -> String {
        let mant = s.trim_start_matches('-').split('e').next().unwrap();
        let d: String = mant.chars().filter(|c| c.is_ascii_digit()).collect();
        d.trim_start_matches('0').trim_end_matches('0').to_string()
    }

    /// Random bit patterns (every exponent and sign, subnormals included): the text reads back as
    /// the same double, has at least 10 significant digits, and carries exactly ryu's shortest
    /// round-trip digits (padding zeros aside); a text with 10 or more digits is ryu's own text.
    #[test]
    fn random_bits_round_trip_exactly_with_at_least_ten_digits() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut ryu_buf = ryu::Buffer::new();
        let (mut checked, mut shorts) = (0, 0);
        for k in 0..400_000u64 {
            // splitmix64
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            // every fourth value a "simulation-like" one: few digits, or a modest magnitude
            let v = match k % 4 {
                0 => (z % 2_000_001) as f64 / 1e6,
                1 => f64::from_bits(z) % 1e4,
                _ => f64::from_bits(z),
            };
            let s = fmt(v);
            if !v.is_finite() {
                assert_eq!(s, format!("{v}").to_lowercase(), "{v:?}");
                continue;
            }
            let back: f64 = s.parse().unwrap_or_else(|_| panic!("{s} does not parse"));
            if v == 0.0 {
                assert_eq!(s, "0.000000000e0");
                continue;
            }
            assert_eq!(back.to_bits(), v.to_bits(), "{v:?} -> {s}");
            let mant = s.trim_start_matches('-').split('e').next().unwrap();
            let sig = mant
                .trim_start_matches(['0', '.'])
                .chars()
                .filter(|c| c.is_ascii_digit())
                .count();
            assert!(sig >= 10, "{v:?} -> {s}: {sig} significant digits");
            let r = ryu_buf.format_finite(v);
            assert_eq!(digits(&s), digits(r), "{v:?}: {s} vs ryu {r}");
            if digits(r).len() >= 10 {
                assert_eq!(s, r, "{v:?}");
            }
            // the time column's short-form shortcut writes the same bytes when it applies
            let mut b = [0u8; super::NUM_MAX];
            if let Some(n) = super::push_short(&mut b, 0, v) {
                assert_eq!(std::str::from_utf8(&b[..n]).unwrap(), s, "{v:?}");
                shorts += 1;
            } else if digits(r).len() <= 9
                && (1e-14..1e29).contains(&v.abs())
                && !(1e8..1e16).contains(&v.abs())
            {
                panic!("{v:?} ({s}) has at most 9 digits but push_short missed it");
            }
            checked += 1;
        }
        assert!(checked > 390_000, "{checked}");
        assert!(shorts > 90_000, "{shorts}");
    }

    /// Around every power of ten where the short form applies (and beyond): the shortcut, the
    /// general path and the digit-by-digit padding of ryu's text write the same bytes.
    #[test]
    fn short_form_agrees_with_the_padded_ryu_text_at_the_decade_edges() {
        let mut ryu_buf = ryu::Buffer::new();
        let mut hits = 0;
        for e in -17..=32 {
            for m in [
                "1",
                "1.5",
                "2.5",
                "9.99999999",
                "9.999999999",
                "1.00000001",
                "1.000000001",
                "1.23456789",
                "9.9",
                "5",
            ] {
                for sign in ["", "-"] {
                    let v: f64 = format!("{sign}{m}e{e}").parse().unwrap();
                    let want = {
                        let mut b = [0u8; super::NUM_MAX];
                        let n =
                            super::push_num_padded(&mut b, 0, ryu_buf.format_finite(v).as_bytes());
                        String::from_utf8(b[..n].to_vec()).unwrap()
                    };
                    assert_eq!(fmt(v), want, "{v:?}");
                    let mut b = [0u8; super::NUM_MAX];
                    if let Some(n) = super::push_short(&mut b, 0, v) {
                        assert_eq!(std::str::from_utf8(&b[..n]).unwrap(), want, "{v:?}");
                        hits += 1;
                    }
                }
            }
        }
        assert_eq!(
            hits,
            8 * 2 * 36,
            "short values with e in -14..=7 or 16..=29"
        );
    }

    #[test]
    fn at_least_ten_significant_digits_and_exact() {
        for (v, want) in [
            (0.5, "5.000000000e-1"),
            (-0.5, "-5.000000000e-1"),
            (1e-6, "1.000000000e-6"),
            (0.0, "0.000000000e0"),
            (15556.349186174146, "15556.349186174146"),
            (123.456, "1.234560000e2"),
            (1e21, "1.000000000e21"),
            (0.000123, "1.230000000e-4"),
            (1.0, "1.000000000e0"),
            (100.0, "1.000000000e2"),
        ] {
            assert_eq!(fmt(v), want, "{v}");
        }
        // round trip on awkward values
        for v in [
            std::f64::consts::PI,
            1.0 / 3.0,
            -2.2250738585072014e-308,
            1.7976931348623157e308,
            4.9e-324,
            0.1 + 0.2,
        ] {
            let s = fmt(v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
            let mant = s
                .trim_start_matches('-')
                .split('e')
                .next()
                .unwrap()
                .replace('.', "");
            assert!(mant.len() >= 10, "{s}");
        }
    }
}
