//! Fuzz target: bytes -> a `.csv` file -> `emt_analysis::read_csv` -> THD of the first channel (the
//! waveform readers only take paths, so each input is written to a per-process scratch file).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("emt-fuzz-csv-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("in.csv");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let Ok(w) = emt_analysis::read_csv(&path) else {
        return;
    };
    if let Some(ch) = w.channels.first() {
        let _ = emt_analysis::analyse(&w.time, &ch.values, &emt_analysis::ThdConfig::default());
    }
});
