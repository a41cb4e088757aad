//! The `.meas tran` measurements of `emt sim`: the probes they read (added as hidden columns when not
//! in the output), the results printed as ngspice does (`name = value`, on standard error) and the
//! `--meas-out` JSON file (`{"name": value, ...}`, `null` for a measurement that has no value).
//! The numerics are `emt_analysis::meas`.

use crate::exit::Exit;
use emt_analysis::meas::{Kind, Measurer};
use emt_netlist::{MeasKind, Netlist, ProbeWhat};
use std::path::Path;

/// The measurements of a netlist, their signals as column indices.
pub(crate) struct Plan {
    /// The probe measurements, in the order of `Netlist::meas` without the `PARAM=` ones.
    kinds: Vec<Kind<usize>>,
}

impl Plan {
    /// The plan for `nl`'s measurements; `probes` (the output columns) is extended with the probes
    /// the measurements read that are not columns already.
    pub(crate) fn new(nl: &Netlist, probes: &mut Vec<(String, ProbeWhat)>) -> Plan {
        let mut kinds = Vec::new();
        for m in &nl.meas {
            if let MeasKind::Probe(k) = &m.kind {
                kinds.push(k.map(
                    &mut |p| match probes.iter().position(|(_, w)| *w == p.what) {
                        Some(i) => i,
                        None => {
                            probes.push((p.label.clone(), p.what.clone()));
                            probes.len() - 1
                        }
                    },
                ));
            }
        }
        Plan { kinds }
    }

    /// The streaming evaluator (`labels`: every column's label), `None` without measurements.
    pub(crate) fn measurer(&self, labels: Vec<String>) -> Option<Measurer> {
        (!self.kinds.is_empty()).then(|| Measurer::new(&self.kinds, labels))
    }
}

/// Every measurement's result in netlist order (`PARAM=` ones evaluated from the earlier ones).
pub(crate) fn results(nl: &Netlist, m: Option<&Measurer>) -> Vec<(String, Result<f64, String>)> {
    let mut probe = m.map(Measurer::results).unwrap_or_default().into_iter();
    let mut out: Vec<(String, Result<f64, String>)> = Vec::new();
    for meas in &nl.meas {
        let r = match &meas.kind {
            MeasKind::Probe(_) => probe
                .next()
                .unwrap_or_else(|| Err("internal: no result".into())),
            MeasKind::Param(e) => e.eval(&|n| {
                out.iter()
                    .find(|(name, _)| name == n)
                    .map(|(_, r)| r.as_ref().ok().copied())
            }),
        };
        let r = r.and_then(|v| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("the value is {v}"))
            }
        });
        out.push((meas.name.clone(), r));
    }
    out
}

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
