//! Writer throughput: 1e6 rows x 6 channels through the CSV and COMTRADE (BINARY) `RowSink`s.
//! Run with `cargo run -p emt-analysis --release --example write_speed`; prints seconds and rows/s.

use emt_analysis::{create_writer, ChannelSpec, ComtradeOptions};
use std::time::Instant;

fn main() -> Result<(), emt_analysis::Error> {
    let dir = std::env::temp_dir().join("emt-write-speed");
    std::fs::create_dir_all(&dir).map_err(|source| emt_analysis::Error::Io {
        path: dir.clone(),
        source,
    })?;
    let specs: Vec<ChannelSpec> = (0..6)
        .map(|i| ChannelSpec::new(format!("v{i}"), "V"))
        .collect();
    let n = 1_000_000;
    for name in ["out.csv", "out.cfg"] {
        let path = dir.join(name);
        let t0 = Instant::now();
        let mut w = create_writer(&path, &specs, &ComtradeOptions::default())?;
        let mut row = [0.0; 6];
        for k in 0..n {
            let t = k as f64 * 1e-6;
            for (i, r) in row.iter_mut().enumerate() {
                *r = 8980.0 * (314.159 * t - i as f64).sin();
            }
            w.write_row(t, &row)?;
        }
        w.finish()?;
        let s = t0.elapsed().as_secs_f64();
        println!(
            "{name}: {n} rows x 6 channels in {s:.3} s ({:.2e} rows/s)",
            n as f64 / s
        );
    }
    Ok(())
}
