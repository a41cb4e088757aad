//! Fuzz target: case-file TOML -> `emt_cases::case::from_str` -> the DVR and tank study loaders (the
//! schema checks with file:line:col). The first line of the input, if it starts with `#set `, is
//! used as one `--set KEY=VALUE` override to exercise the override path too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let sets: Vec<&str> = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("#set "))
        .into_iter()
        .collect();
    let Ok(file) = emt_cases::case::from_str(Path::new("fuzz.toml"), text.to_string()) else {
        return;
    };
    let Ok(file) = file.with_overrides(&sets) else {
        return;
    };
    let _ = file.table();
    let _ = emt_cases::dvr::load(&file);
    let _ = emt_cases::tank::TankCase::from_case(&file);
});
