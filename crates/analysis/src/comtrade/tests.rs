//! Tests of the COMTRADE writer and reader: round trips over every format and revision, the
//! spool, quantisation, timestamps and malformed files.

use super::spool::{SPOOL_CHUNK_VALUES, SPOOL_MEM_VALUES};
use super::write::{quantise, round_i64};
use super::*;
use crate::waveform::Waveform;
use crate::writer::{ChannelSpec, RowSink};
use std::path::PathBuf;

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

/// A FLOAT32 record streamed with its exact span (the rows encoded as they come, the `.dat`
/// written 1 MiB at a time) is byte for byte the spooled one; with a longer declared span only the
/// timestamp unit differs (10 ns for 100 times the span) and the read-back times are within half a
/// unit; a row beyond what the unit can
/// count is an error naming its row.
#[test]
fn a_streamed_float32_record_equals_the_spooled_one() {
    // 60 000 rows of 3 channels: 1.2 MB of records, more than one streamed chunk
    let mut w = Waveform::with_channels(&["Va", "Ib", "Vdc"], &["V", "A", "V"]);
    for k in 0..60_000u32 {
        let t = f64::from(k) * 1e-6 * (1.0 + 0.25 * f64::from(k % 7) / 7.0);
        let t = if k == 0 {
            0.0
        } else {
            t.max(w.time[k as usize - 1] + 1e-7)
        };
        let x = 2.0 * std::f64::consts::PI * 50.0 * t;
        w.push(t, &[8980.0 * x.sin(), 120.0 * x.cos(), f64::from(k)])
            .unwrap();
    }
    let specs: Vec<ChannelSpec> = w
        .channels
        .iter()
        .map(|c| ChannelSpec::new(c.name.clone(), c.unit.clone()))
        .collect();
    let span = w.time[w.time.len() - 1];
    let write = |name: &str, span: Option<f64>| {
        let p = tmp(name);
        let opts = ComtradeOptions {
            format: DataFormat::Float32,
            span,
            ..Default::default()
        };
        let mut cw = ComtradeWriter::create(&p, &specs, &opts).unwrap();
        assert_eq!(cw.spool.is_none(), span.is_some());
        crate::writer::write_all(&mut cw, &w).unwrap();
        cw.finish().unwrap();
        assert!(!cw.spool_path.exists());
        p
    };
    let spooled = write("stream_spooled.cfg", None);
    let streamed = write("stream_exact.cfg", Some(span));
    for f in [|p: &PathBuf| p.clone(), |p: &PathBuf| dat_path(p)] {
        assert_eq!(
            std::fs::read(f(&spooled)).unwrap(),
            std::fs::read(f(&streamed)).unwrap()
        );
    }
    let longer = write("stream_longer.cfg", Some(span * 100.0));
    let (a, b) = (
        read_comtrade(&spooled).unwrap(),
        read_comtrade(&longer).unwrap(),
    );
    assert_ne!(read_cfg(&spooled).unwrap(), read_cfg(&longer).unwrap());
    assert_eq!(a.channels, b.channels);
    for (x, y) in a.time.iter().zip(&b.time) {
        assert!((x - y).abs() <= 5e-9 + 1e-15, "{x} {y}");
    }
    // a 1 ms span: 1 ns ticks, so u32::MAX ticks is 4.29 s
    let p = tmp("stream_beyond.cfg");
    let opts = ComtradeOptions {
        format: DataFormat::Float32,
        span: Some(1e-3),
        ..Default::default()
    };
    let mut cw = ComtradeWriter::create(&p, &specs[..1], &opts).unwrap();
    cw.write_row(0.0, &[1.0]).unwrap();
    cw.write_row(4.0, &[1.0]).unwrap();
    let e = cw.write_row(5.0, &[1.0]).expect_err("beyond the span");
    assert!(e.to_string().contains("row 3"), "{e}");
    assert!(e.to_string().contains("declared span"), "{e}");
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let opts = ComtradeOptions {
            format: DataFormat::Float32,
            span: Some(bad),
            ..Default::default()
        };
        assert!(ComtradeWriter::create(&p, &specs, &opts).is_err());
    }
}

/// A streamed FLOAT32 record given its rows in blocks of uneven sizes (`write_rows`) is byte for
/// byte the one given them row by row, a non-finite value included; a block with a refused row
/// (a time going back, then one beyond the span) writes the rows before it, returns that row's
/// error, and the record completed after it equals the row-by-row one stopped at the same row.
#[test]
fn streamed_blocks_of_rows_write_the_bytes_of_rows_one_by_one() {
    let specs = [ChannelSpec::new("Va", "V"), ChannelSpec::new("Ib", "A")];
    let opts = ComtradeOptions {
        format: DataFormat::Float32,
        span: Some(0.05),
        ..Default::default()
    };
    let mut rows = Vec::new();
    for k in 0..20_000u32 {
        let t = f64::from(k) * 1e-6;
        let x = 2.0 * std::f64::consts::PI * 50.0 * t;
        let ib = if k == 777 { f64::NAN } else { -120.0 * x.cos() };
        rows.extend_from_slice(&[t, 8980.0 * x.sin(), ib]);
    }
    // `bad`: the row index from which the rows are replaced by a refused one
    let write = |name: &str, blocks: bool, bad: Option<(usize, f64)>| {
        let p = tmp(name);
        let mut cw = ComtradeWriter::create(&p, &specs, &opts).unwrap();
        let mut rows = rows.clone();
        if let Some((i, t)) = bad {
            rows[3 * i] = t;
        }
        let mut err = None;
        if blocks {
            let mut rest = &rows[..];
            for n in [1usize, 255, 1000, 7, 4096].iter().cycle() {
                let (b, r) = rest.split_at((3 * n).min(rest.len()));
                if let Err(e) = cw.write_rows(2, b) {
                    err = Some(e.to_string());
                    break;
                }
                rest = r;
                if rest.is_empty() {
                    break;
                }
            }
        } else {
            for r in rows.chunks_exact(3) {
                if let Err(e) = cw.write_row(r[0], &r[1..]) {
                    err = Some(e.to_string());
                    break;
                }
            }
        }
        cw.finish().unwrap();
        (
            std::fs::read(&p).unwrap(),
            std::fs::read(dat_path(&p)).unwrap(),
            err,
        )
    };
    let one = write("blocks_rows.cfg", false, None);
    assert_eq!(one, write("blocks_blocks.cfg", true, None));
    assert!(one.0.len() > 100 && one.1.len() == 20_000 * 16);
    for (i, t) in [(5000, 1e-3), (12_345, 10.0)] {
        let a = write("blocks_bad_rows.cfg", false, Some((i, t)));
        let b = write("blocks_bad_blocks.cfg", true, Some((i, t)));
        assert!(
            a.2.as_ref()
                .is_some_and(|e| e.contains(&format!("row {}", i + 1))),
            "{:?}",
            a.2
        );
        assert_eq!(a, b);
        assert_eq!(b.1.len(), i * 16);
    }
}
