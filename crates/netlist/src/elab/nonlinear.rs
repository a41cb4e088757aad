//! The nonlinear devices: a SPICE `D` model without emt's `vf=`/`roff=` (SPICE's static law,
//! solved by the Newton iteration of the step) with a warning for every given parameter that
//! would change the result but is not modelled; `.emt mov` surge arresters.

use super::emt::EmtLine;
use super::{Elab, ElementKind};
use crate::parse::ModelSyn;
use std::collections::HashMap;

/// Parameters modelled by the SPICE diode (aliases included).
const MODELLED: &[&str] = &[
    "is", "js", "n", "rs", "bv", "vb", "ibv", "ib", "nbv", "area", "level",
];

/// Parameters without effect on a static law at 27 °C when zero / absent (charge storage) or
/// at any value (noise; the temperature law at TEMP = TNOM = 27 °C; the capacitance's shape).
const NO_EFFECT: &[&str] = &[
    "kf", "af", "eg", "xti", "vj", "pb", "m", "mj", "fc", "php", "mjsw", "trs", "tbv", "tcv",
];

/// Charge-storage parameters: not modelled (a warning when nonzero).
const CHARGE: &[&str] = &["cjo", "cj0", "cj", "tt", "cjsw", "cjp"];

impl Elab<'_> {
    /// SPICE's diode of `model` (values `p`) from `anode` to `cathode`; warnings for given
    /// parameters emt does not model.
    pub(super) fn spice_diode(
        &mut self,
        model: &ModelSyn,
        p: &HashMap<String, f64>,
        (anode, cathode): (String, String),
    ) -> Option<ElementKind> {
        let get = |a: &str, b: &str| p.get(a).or_else(|| p.get(b)).copied();
        for (n, _) in &model.params {
            let name = n.name.as_str();
            let v = p.get(name).copied().unwrap_or(0.0);
            let what = if CHARGE.contains(&name) {
                if v == 0.0 {
                    continue;
                }
                "junction and diffusion charge are not modelled (emt's SPICE diode is its static law)"
            } else if name == "tnom" || name == "tref" {
                if v == 27.0 {
                    continue;
                }
                "emt's SPICE diode is at TEMP = TNOM = 27 C (no temperature law)"
            } else if MODELLED.contains(&name) || NO_EFFECT.contains(&name) {
                continue;
            } else {
                "not modelled by emt's SPICE diode (IS N RS BV IBV NBV AREA are)"
            };
            self.diags.warning(
                &n.span,
                format!("model `{}`: `{name}` ignored: {what}", model.name.name),
            );
        }
        let area = p.get("area").copied().unwrap_or(1.0);
        let n = p.get("n").copied().unwrap_or(1.0);
        let d = emt_core::SpiceDiode {
            is: get("is", "js").unwrap_or(1e-14) * area,
            n,
            rs: get("rs", "rs").unwrap_or(0.0) / area,
            bv: get("bv", "vb").filter(|&b| b > 0.0),
            ibv: get("ibv", "ib").unwrap_or(1e-3) * area,
            nbv: p.get("nbv").copied().unwrap_or(n),
        };
        if d.is <= 0.0 || d.ibv <= 0.0 || d.nbv <= 0.0 {
            self.diags.error(
                &model.name.span,
                format!(
                    "model `{}`: IS, IBV and NBV must be positive for SPICE's diode law",
                    model.name.name
                ),
            );
            return None;
        }
        Some(ElementKind::SpiceDiode { anode, cathode, d })
    }
}

impl Elab<'_> {
    /// `.emt mov NAME n1 n2 vref=V iref=A alpha=Q` or `table=v1,i1,v2,i2,...`.
    pub(super) fn emt_mov(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let one = |this: &mut Self, k: &str| -> Option<Option<f64>> {
            Some(this.emt_nums(a, k, Some(1))?.map(|v| v[0]))
        };
        let table = self.emt_nums(a, "table", None)?;
        let (vref, iref, alpha) = (one(self, "vref")?, one(self, "iref")?, one(self, "alpha")?);
        let law = match (table, vref, iref, alpha) {
            (Some(t), None, None, None) => {
                if t.len() < 4 || t.len() % 2 != 0 {
                    self.diags.error(
                        a.sp,
                        format!(
                            "`.emt mov {}`: `table=` needs pairs `v i`, two or more",
                            a.name
                        ),
                    );
                    return None;
                }
                let pts: Vec<(f64, f64)> = t.chunks(2).map(|c| (c[0], c[1])).collect();
                let ok = pts.iter().enumerate().all(|(k, &(v, i))| {
                    v > 0.0 && i > 0.0 && (k == 0 || (v > pts[k - 1].0 && i > pts[k - 1].1))
                });
                if !ok {
                    self.diags.error(
                        a.sp,
                        format!(
                            "`.emt mov {}`: the table's voltages and currents must be positive and increasing",
                            a.name
                        ),
                    );
                    return None;
                }
                emt_core::ArresterLaw::Table(pts)
            }
            (None, Some(vref), Some(iref), Some(alpha)) => {
                if !(vref > 0.0 && iref > 0.0 && alpha > 0.0) {
                    self.diags.error(
                        a.sp,
                        format!(
                            "`.emt mov {}`: vref, iref and alpha must be positive",
                            a.name
                        ),
                    );
                    return None;
                }
                emt_core::ArresterLaw::Power { vref, iref, alpha }
            }
            _ => {
                self.diags.error(
                    a.sp,
                    format!(
                        "`.emt mov {}` needs either vref=, iref= and alpha= or table=v1,i1,v2,i2,...",
                        a.name
                    ),
                );
                return None;
            }
        };
        Some(ElementKind::Mov {
            a: a.nodes[0].clone(),
            b: a.nodes[1].clone(),
            law,
        })
    }
}
