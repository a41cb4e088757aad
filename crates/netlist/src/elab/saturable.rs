//! Saturable cores: `.emt nlind` (a saturable inductor) and the `sat=`/`phi0=` keys of `.emt xfmr`
//! and `.emt xfmr3`: the flux-current curve read as pairs and the residual fluxes counted. The
//! curve's shape (points, monotony, slopes) is checked by the core when the element is built.

use super::emt::EmtLine;
use super::{Elab, ElementKind, SatSpec};

impl Elab<'_> {
    /// The curve of list parameter `k` as `(current, flux)` pairs (`None` inside when not given).
    fn emt_curve(&mut self, a: &EmtLine, k: &str) -> Option<Option<Vec<(f64, f64)>>> {
        let Some(v) = self.emt_nums(a, k, None)? else {
            return Some(None);
        };
        if v.len() % 2 != 0 {
            let sp = a.get(k).map_or(a.sp, |(n, _)| &n.span);
            self.diags.error(
                sp,
                format!(
                    "`{k}=` of `{}` needs (current flux) pairs, got {} value(s)",
                    a.name,
                    v.len()
                ),
            );
            return None;
        }
        Some(Some(v.chunks_exact(2).map(|p| (p[0], p[1])).collect()))
    }

    /// `.emt nlind`: a saturable inductor with its curve and residual flux.
    pub(super) fn emt_nlind(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let curve = self.emt_curve(a, "table");
        let phi0 = self.emt_one(a, "phi0", Some(0.0));
        let (Some(curve), Some(phi0)) = (curve, phi0) else {
            return None;
        };
        let Some(curve) = curve else {
            self.diags.error(
                a.sp,
                format!(
                    "`.emt nlind {}` needs `table=(i1 flux1 i2 flux2 ...)`",
                    a.name
                ),
            );
            return None;
        };
        Some(ElementKind::Nlind {
            a: a.nodes[0].clone(),
            b: a.nodes[1].clone(),
            curve,
            phi0,
        })
    }

    /// The saturable magnetising branch of a transformer of `units` units (`sat=`, `phi0=`: one
    /// value, or one per unit); `phi0=` without `sat=` is an error.
    pub(super) fn emt_sat(&mut self, a: &EmtLine, units: usize) -> Option<Option<SatSpec>> {
        let curve = self.emt_curve(a, "sat")?;
        let phi0 = self.emt_nums(a, "phi0", None)?;
        let Some(curve) = curve else {
            if let Some((kn, _)) = a.get("phi0") {
                self.diags.error(
                    &kn.span,
                    format!(
                        "`phi0=` of `{}` needs a saturation curve `sat=(...)`",
                        a.name
                    ),
                );
                return None;
            }
            return Some(None);
        };
        let phi0 = match phi0 {
            None => vec![0.0; units],
            Some(v) if v.len() == 1 => vec![v[0]; units],
            Some(v) if v.len() == units => v,
            Some(v) => {
                let sp = a.get("phi0").map_or(a.sp, |(n, _)| &n.span);
                self.diags.error(
                    sp,
                    format!(
                        "`phi0=` of `{}` needs 1 or {units} value(s), got {}",
                        a.name,
                        v.len()
                    ),
                );
                return None;
            }
        };
        Some(Some(SatSpec { curve, phi0 }))
    }
}
