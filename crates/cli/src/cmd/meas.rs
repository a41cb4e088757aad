//! The `.meas tran` results of `emt sim`, printed as ngspice does (`name = value`, on standard error)
//! and the `--meas-out` JSON file (`{"name": value, ...}`, `null` for a measurement that has no
//! value). The probes they read and their results are `emt_netlist::setup`; the numerics
//! `emt_analysis::meas`.

use crate::exit::Exit;
use emt_netlist::Netlist;
use std::path::Path;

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

/// The JSON text `{"name": value, ...}` (netlist order; `null` for no value; a name defined
/// again keeps its last value, at its last place).
pub(crate) fn json(results: &[(String, Result<f64, String>)]) -> String {
    let mut s = String::from("{");
    let last = |k: usize, name: &String| !results[k + 1..].iter().any(|(n, _)| n == name);
    let kept = results.iter().enumerate().filter(|(k, (n, _))| last(*k, n));
    for (k, (_, (name, r))) in kept.enumerate() {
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
        let again = vec![
            ("t".to_string(), Ok(1.0)),
            ("u".to_string(), Ok(2.0)),
            ("t".to_string(), Ok(3.0)),
        ];
        assert_eq!(json(&again), "{\n  \"u\": 2.0,\n  \"t\": 3.0\n}\n");
    }
}
