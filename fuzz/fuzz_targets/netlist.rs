//! Fuzz target: netlist text -> parse (subcircuits, parameters, expressions, includes) -> elaboration
//! -> emt-core circuit -> `Simulation::new` -> a few steps. Every `.include`/`.lib` of the input reads
//! the input itself (self-inclusion must be detected) or a small fixed library file.
#![no_main]

use emt_core::{NullSink, SimOptions, Simulation};
use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};

/// Include resolution from memory: `lib.cir` is a fixed subcircuit library, anything else is the
/// fuzzed text itself.
struct MemFiles<'a> {
    top: &'a str,
}

const LIB: &str =
    "* library\n.subckt rl a b r=1 l=1m\nR1 a m {r}\nL1 m b {l}\n.ends\n.param lp=2\n";

impl emt_netlist::Files for MemFiles<'_> {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        if path.file_name().is_some_and(|f| f == "lib.cir") {
            Ok(LIB.to_string())
        } else if path.file_name().is_some_and(|f| f == "missing.cir") {
            Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no such file",
            ))
        } else {
            Ok(self.top.to_string())
        }
    }
    /// Every path other than the library is the same (the input), so its key is one name: a path
    /// like `sub/x.cir` that includes `sub/x.cir` again is the same file, as on a real file system.
    fn canonical(&self, path: &Path) -> PathBuf {
        match path.file_name() {
            Some(f) if f == "lib.cir" || f == "missing.cir" => PathBuf::from(f),
            _ => PathBuf::from("input"),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let files = MemFiles { top: text };
    let Ok(loaded) = emt_netlist::load_str(Path::new("fuzz.cir"), text, &files) else {
        return;
    };
    let nl = &loaded.netlist;
    let Ok(built) = emt_netlist::build(nl) else {
        return;
    };
    // a fixed, moderate step: the netlist's own `.tran` may ask for absurd step counts
    let dt = nl.tran.as_ref().map_or(1e-6, |t| t.dt());
    let dt = if dt.is_finite() && dt > 0.0 { dt } else { 1e-6 };
    let Ok(mut sim) = Simulation::new(built.circuit, SimOptions::new(dt)) else {
        return;
    };
    let mut control = built.control;
    let _ = sim.run(10.0 * dt, &mut [&mut control], &mut NullSink);
});
