//! The `.meas tran` measurements of `emt sim`: the probes they read (added as hidden columns when not
//! in the output), the results printed as ngspice does (`name = value`, on standard error) and the
//! `--meas-out` JSON file (`{"name": value, ...}`, `null` for a measurement that has no value).
//! The plan and the results are `emt_cases::measure`'s, the numerics `emt_analysis::meas`.

use crate::exit::Exit;
use emt_netlist::Netlist;
use std::path::Path;

pub(crate) use emt_cases::measure::{results, Plan};

/// Print the results on standard error: `name = value`, or where the measurement is and why it has
/// no value.
pub(crate) fn print(nl: &Netlist, results: &[(String, Result<f64, String>)]) {
    for ((name, r), m) in results.iter().zip(&nl.meas) {
        match r {
            Ok(v) => eprintln!("{name:<20} = {v:.9e}"),
            Err(why) => eprintln!("{name:<20} = failed: {}: {why}", m.span),
        }
    }
}

/// The JSON text `{"name": value, ...}` (netlist order; `null` for no value).
pub(crate) fn json(results: &[(String, Result<f64, String>)]) -> String {
    let mut s = String::from("{");
    for (k, (name, r)) in results.iter().enumerate() {
        let key = serde_json::Value::String(name.clone());
        let val = match r {
            Ok(v) => serde_json::Value::from(*v),
            Err(_) => serde_json::Value::Null,
        };
        s.push_str(if k == 0 { "\n  " } else { ",\n  " });
        s.push_str(&format!("{key}: {val}"));
    }
    s.push_str(if results.is_empty() { "}\n" } else { "\n}\n" });
    s
}

/// Write the results to `path` atomically.
pub(crate) fn write(path: &Path, results: &[(String, Result<f64, String>)]) -> Result<(), Exit> {
    emt_analysis::atomic::write_atomic(path, json(results).as_bytes())
        .map_err(|e| Exit::failed(format!("writing `{}` failed: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_holds_null_for_failures() {
        let r = vec![
            ("a".to_string(), Ok(1.5)),
            ("b\"q".to_string(), Err("never".to_string())),
        ];
        let s = json(&r);
        assert_eq!(s, "{\n  \"a\": 1.5,\n  \"b\\\"q\": null\n}\n");
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["a"], 1.5);
        assert_eq!(json(&[]), "{}\n");
    }
}
