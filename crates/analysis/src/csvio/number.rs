//! Number text of the CSV writer: the shortest round-trip text (zmij's, with `e+` written `e`) of
//! every value, written into a byte buffer, and a block of rows formatted as CSV lines. Pure
//! formatting: no I/O, no threads.

/// The text of `v` as every CSV file of emt spells it: the shortest text that reads back as the
/// same double (`0.5`, `0.0`, `-6224.165725297748`, `1e21`, `1e-7`); non-finite values `nan`,
/// `inf`, `-inf`. For callers that format single numbers (sweep and tune tables).
pub fn format_number(v: f64) -> String {
    let mut out = [0u8; NUM_MAX];
    let mut buf = zmij::Buffer::new();
    let n = push_shortest(&mut out, 0, v, &mut buf);
    String::from_utf8_lossy(&out[..n]).into_owned()
}

/// The spelling of a non-finite value.
#[inline]
fn non_finite(v: f64) -> &'static [u8] {
    if v.is_nan() {
        b"nan"
    } else if v > 0.0 {
        b"inf"
    } else {
        b"-inf"
    }
}

/// Write `v` in the [`NumberStyle::Shortest`] style at `out[pos..]` (room: [`NUM_MAX`] bytes) and
/// return the position after it.
#[inline]
fn push_shortest(out: &mut [u8], pos: usize, v: f64, buf: &mut zmij::Buffer) -> usize {
    if !v.is_finite() {
        let s = non_finite(v);
        put(out, pos, s);
        return pos + s.len();
    }
    let s = buf.format_finite(v).as_bytes();
    // zmij writes an exponent `e+` only for the values of 1e16 and more
    if v.abs() < 1e15 {
        put(out, pos, s);
        return pos + s.len();
    }
    match s.iter().position(|&c| c == b'+') {
        Some(k) => {
            put(out, pos, &s[..k]);
            put(out, pos + k, &s[k + 1..]);
            pos + s.len() - 1
        }
        None => {
            put(out, pos, s);
            pos + s.len()
        }
    }
}

/// The longest number text [`push_shortest`] writes: zmij's longest shortest-round-trip form
/// (`-2.2250738585072014e-308`, 24 bytes).
pub(crate) const NUM_MAX: usize = 24;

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

/// Format the rows of `block` (`width` numbers each) as CSV lines into `text` (grown as needed,
/// never shrunk: its length is room, not content); returns the length of the text.
pub(crate) fn format_rows(
    block: &[f64],
    width: usize,
    text: &mut Vec<u8>,
    num: &mut zmij::Buffer,
) -> usize {
    let rows = block.len() / width.max(1);
    let room = rows * width * (NUM_MAX + 1);
    if text.len() < room {
        text.resize(room, 0);
    }
    let mut pos = 0;
    for row in block.chunks_exact(width) {
        pos = push_shortest(text, pos, row[0], num);
        for &v in &row[1..] {
            text[pos] = b',';
            pos = push_shortest(text, pos + 1, v, num);
        }
        text[pos] = b'\n';
        pos += 1;
    }
    pos
}
