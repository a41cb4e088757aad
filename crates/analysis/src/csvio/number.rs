//! Number text of the CSV writer: shortest round-trip text (zmij) in one of two [`NumberStyle`]s,
//! written into a byte buffer, and a block of rows formatted as CSV lines. Pure formatting: no I/O,
//! no threads.

/// How the CSV writer spells a number. Both are exact (the text reads back as the same double) and
/// spell non-finite values `nan`, `inf`, `-inf`; a positive exponent is written without `+` (`1e21`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NumberStyle {
    /// zmij's shortest round-trip text as it is (`0.5`, `0.0`, `-6224.165725297748`, `1e21`); the
    /// waveform files of `emt run` and [`crate::write_csv`].
    #[default]
    Shortest,
    /// The shortest round-trip text when it has 10 significant digits or more, else those digits
    /// padded with zeros in scientific notation (`5.000000000e-1`, zero `0.000000000e0`): columns
    /// of even width for `emt sim`.
    TenDigits,
}

/// The text of `v` in `style` (see [`NumberStyle`]), for callers that format single numbers.
pub fn format_number(v: f64, style: NumberStyle) -> String {
    let mut out = [0u8; NUM_MAX];
    let mut buf = zmij::Buffer::new();
    let n = match style {
        NumberStyle::Shortest => push_shortest(&mut out, 0, v, &mut buf),
        NumberStyle::TenDigits => push_num(&mut out, 0, v, &mut buf),
    };
    String::from_utf8_lossy(&out[..n]).into_owned()
}

/// The spelling of a non-finite value, the same in both styles.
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

/// The longest number text [`push_num`] writes: zmij's longest shortest-round-trip form
/// (`-2.2250738585072014e-308`, 24 bytes); the padded form is at most 17 bytes.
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

/// Write `v` at `out[pos..]` and return the position after it; `out` must have [`NUM_MAX`] bytes of
/// room from `pos`. The text has at least 10 significant digits and never fewer than needed to read
/// back the same double: the shortest round-trip text (zmij's, which is ryu's with `e+` written `e`)
/// when it has 10 digits or more (`-6224.165725297748`, `1.2345678901e21`), else those digits padded
/// with zeros in scientific notation (`5.000000000e-1`). Zero is `0.000000000e0`, and non-finite
/// values `nan`, `inf`, `-inf`.
#[inline]
fn push_num(out: &mut [u8], pos: usize, v: f64, buf: &mut zmij::Buffer) -> usize {
    if !v.is_finite() {
        let s = non_finite(v);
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

/// Format the rows of `block` (`width` numbers each) as CSV lines in `style` into `text` (grown as
/// needed, never shrunk: its length is room, not content); returns the length of the text.
pub(crate) fn format_rows(
    block: &[f64],
    width: usize,
    style: NumberStyle,
    text: &mut Vec<u8>,
    num: &mut [zmij::Buffer; 2],
) -> usize {
    let rows = block.len() / width.max(1);
    let room = rows * width * (NUM_MAX + 1);
    if text.len() < room {
        text.resize(room, 0);
    }
    match style {
        NumberStyle::Shortest => shortest_rows(block, width, text, &mut num[0]),
        NumberStyle::TenDigits => ten_digit_rows(block, width, text, num),
    }
}

/// [`format_rows`] in the [`NumberStyle::Shortest`] style; `text` has the room.
fn shortest_rows(block: &[f64], width: usize, text: &mut [u8], num: &mut zmij::Buffer) -> usize {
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

/// [`format_rows`] in the [`NumberStyle::TenDigits`] style; `text` has the room.
///
/// The values after the time are formatted two at a time into two buffers, both before either text
/// is copied: the copy of a text just written by zmij (in pieces) waits for those stores to retire,
/// and the second conversion fills that wait.
fn ten_digit_rows(
    block: &[f64],
    width: usize,
    text: &mut [u8],
    num: &mut [zmij::Buffer; 2],
) -> usize {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(v: f64) -> String {
        let mut s = vec![0u8; NUM_MAX];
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
            let mut b = [0u8; NUM_MAX];
            if let Some(n) = push_short(&mut b, 0, v) {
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
                        let mut b = [0u8; NUM_MAX];
                        let n = push_num_padded(&mut b, 0, ryu_buf.format_finite(v).as_bytes());
                        String::from_utf8(b[..n].to_vec()).unwrap()
                    };
                    assert_eq!(fmt(v), want, "{v:?}");
                    let mut b = [0u8; NUM_MAX];
                    if let Some(n) = push_short(&mut b, 0, v) {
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
