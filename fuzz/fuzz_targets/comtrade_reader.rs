//! Fuzz target: bytes -> a COMTRADE `.cfg` and `.dat` pair (split at the first `\0\0` of the input;
//! without it the whole input is the `.cfg` and the `.dat` is empty) -> `emt_analysis::read_comtrade`
//! -> THD of the first channel.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (cfg, dat) = match data.windows(2).position(|w| w == [0, 0]) {
        Some(i) => (&data[..i], &data[i + 2..]),
        None => (data, &[][..]),
    };
    let dir = std::env::temp_dir().join(format!("emt-fuzz-cmt-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let cfg_path = dir.join("in.cfg");
    if std::fs::write(&cfg_path, cfg).is_err() || std::fs::write(dir.join("in.dat"), dat).is_err() {
        return;
    }
    let Ok(w) = emt_analysis::read_comtrade(&cfg_path) else {
        return;
    };
    if let Some(ch) = w.channels.first() {
        let _ = emt_analysis::analyse(&w.time, &ch.values, &emt_analysis::ThdConfig::default());
    }
});
