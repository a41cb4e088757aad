//! COMTRADE timestamps: [`Timestamp`] (calendar time, UTC), its conversions to and from Unix time,
//! and its `.cfg` text (`dd/mm/yyyy,hh:mm:ss.ssssss`) both ways. Pure conversions: no file I/O, no
//! knowledge of channels or samples.

use crate::error::{Error, Result};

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

    pub(crate) fn to_cfg(self) -> String {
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

/// Parse `dd/mm/yyyy,hh:mm:ss.ssssss` (1999 and 2013), or `mm/dd/yy...` when `month_first` (the
/// 1991 revision); every field is range-checked (the error names the field).
pub(crate) fn parse_timestamp(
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
