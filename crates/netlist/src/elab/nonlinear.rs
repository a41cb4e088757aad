//! The nonlinear devices: a SPICE `D` model without emt's `vf=`/`roff=` (SPICE's law with its
//! junction and diffusion charge, solved by the Newton iteration of the step) with a warning for every given parameter that
//! would change the result but is not modelled; `.emt mov` surge arresters.

use super::emt::EmtLine;
use super::{Elab, ElementKind};
use crate::parse::ModelSyn;
use std::collections::HashMap;

/// Parameters modelled by the SPICE diode (aliases included).
const MODELLED: &[&str] = &[
    "is", "js", "n", "rs", "bv", "vb", "ibv", "ib", "nbv", "area", "level", "cjo", "cj0", "cj",
    "vj", "pb", "m", "mj", "fc", "tt",
];

/// Parameters without effect at TEMP = TNOM = 27 °C (the temperature law), without sidewall
/// charge (its shape), or at any value (noise).
const NO_EFFECT: &[&str] = &["kf", "af", "eg", "xti", "php", "mjsw", "trs", "tbv", "tcv"];

/// Sidewall charge parameters: not modelled (a warning when nonzero).
const SIDEWALL: &[&str] = &["cjsw", "cjp"];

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
            let what = if SIDEWALL.contains(&name) {
                if v == 0.0 {
                    continue;
                }
                "sidewall (perimeter) charge is not modelled (emt's SPICE diode has the junction's CJO and TT)"
            } else if name == "tnom" || name == "tref" {
                if v == 27.0 {
                    continue;
                }
                "emt's SPICE diode is at TEMP = TNOM = 27 C (no temperature law)"
            } else if MODELLED.contains(&name) || NO_EFFECT.contains(&name) {
                continue;
            } else {
                "not modelled by emt's SPICE diode (IS N RS BV IBV NBV CJO VJ M FC TT AREA are)"
            };
            self.diags.warning(
                &n.span,
                format!("model `{}`: `{name}` ignored: {what}", model.name.name),
            );
        }
        let area = p.get("area").copied().unwrap_or(1.0);
        let n = p.get("n").copied().unwrap_or(1.0);
        let (m, fc, vj) = self.charge_shape(model, p);
        let d = emt_core::SpiceDiode {
            is: get("is", "js").unwrap_or(1e-14) * area,
            n,
            rs: get("rs", "rs").unwrap_or(0.0) / area,
            bv: get("bv", "vb").filter(|&b| b > 0.0),
            ibv: get("ibv", "ib").unwrap_or(1e-3) * area,
            nbv: p.get("nbv").copied().unwrap_or(n),
            cjo: p
                .get("cjo")
                .or_else(|| p.get("cj0"))
                .or_else(|| p.get("cj"))
                .copied()
                .unwrap_or(0.0)
                * area,
            vj,
            m,
            fc,
            tt: p.get("tt").copied().unwrap_or(0.0),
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
    /// The depletion charge's `M` (alias `MJ`, default 0.5), `FC` (0.5) and `VJ` (alias `PB`, 1 V)
    /// of `model`, limited as ngspice limits them (`M` to 0.9, `FC` to 0.95, `VJ` to 1 / `FC`),
    /// each limit a warning.
    fn charge_shape(&mut self, model: &ModelSyn, p: &HashMap<String, f64>) -> (f64, f64, f64) {
        let get = |a: &str, b: &str, d: f64| p.get(a).or_else(|| p.get(b)).copied().unwrap_or(d);
        let (mut m, mut fc, mut vj) = (
            get("m", "mj", 0.5),
            get("fc", "fc", 0.5),
            get("vj", "pb", 1.0),
        );
        let limit = |this: &mut Self, x: &mut f64, max: f64, what: &str| {
            if *x > max {
                this.diags.warning(
                    &model.name.span,
                    format!(
                        "model `{}`: `{what}` = {x} limited to {max} (as ngspice limits it)",
                        model.name.name
                    ),
                );
                *x = max;
            }
        };
        limit(self, &mut m, 0.9, "m");
        limit(self, &mut fc, 0.95, "fc");
        if fc > 0.0 {
            limit(self, &mut vj, 1.0 / fc, "vj");
        }
        (m, fc, vj)
    }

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
