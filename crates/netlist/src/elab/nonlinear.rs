//! The nonlinear devices: a SPICE `D` model without emt's `vf=`/`roff=` (SPICE's law with its
//! junction and diffusion charge at the device's temperature, solved by the Newton iteration of
//! the step) with a warning for every given parameter that would change the result but is not
//! modelled; `.emt mov` surge arresters.

use super::diode_temp::{self, Nominal, C_TO_K};
use super::emt::EmtLine;
use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::parse::{DInst, ModelSyn, Val};
use std::collections::HashMap;
use std::rc::Rc;

/// Parameters modelled by the SPICE diode (aliases included).
const MODELLED: &[&str] = &[
    "is", "js", "n", "rs", "bv", "vb", "ibv", "ib", "nbv", "area", "level", "cjo", "cj0", "cj",
    "vj", "pb", "m", "mj", "fc", "tt", "eg", "xti", "tnom", "tref", "trs", "trs1", "trs2", "tm1",
    "tm2", "ttt1", "ttt2", "tcv", "tlev", "tlevc", "cta", "ctc", "tpb", "tvj", "jsw", "ns", "cjsw",
    "cjp", "php", "mjsw", "fcs", "ctp", "tphp", "pj", "ikf", "ik", "ikr", "isr", "nr",
];

/// Parameters without effect at any value (noise).
const NO_EFFECT: &[&str] = &["kf", "af"];

impl Elab<'_> {
    /// SPICE's diode of `model` (values `p`) from `anode` to `cathode` with its instance
    /// parameters `inst` (evaluated in `scope`), at its temperature (ngspice 39's `diotemp.c`,
    /// `diode_temp.rs`); warnings for given parameters emt does not model.
    pub(super) fn spice_diode(
        &mut self,
        model: &ModelSyn,
        p: &HashMap<String, f64>,
        (inst, scope): (&DInst, &Rc<Scope>),
        (anode, cathode): (String, String),
    ) -> Option<ElementKind> {
        let get = |a: &str, b: &str| p.get(a).or_else(|| p.get(b)).copied();
        for (n, _) in &model.params {
            let name = n.name.as_str();
            let what = if MODELLED.contains(&name) || NO_EFFECT.contains(&name) {
                continue;
            } else {
                "not modelled by emt's SPICE diode (IS N RS BV IBV NBV IKF IKR ISR NR CJO VJ M FC \
                 TT AREA, the sidewall's JSW NS CJSW PHP MJSW FCS PJ and the temperature law's \
                 TNOM EG XTI TRS1 TRS2 TM1 TM2 TTT1 TTT2 TCV TLEV TLEVC CTA TPB CTP TPHP are)"
            };
            self.diags.warning(
                &n.span,
                format!("model `{}`: `{name}` ignored: {what}", model.name.name),
            );
        }
        let level = |this: &mut Self, k: &str| {
            let v = p.get(k).copied().unwrap_or(0.0);
            if v == 0.0 || v == 1.0 {
                return Some(v as u8);
            }
            this.diags.error(
                &model.name.span,
                format!("model `{}`: `{k}` must be 0 or 1, got {v}", model.name.name),
            );
            None
        };
        let (tlev, tlevc) = (level(self, "tlev")?, level(self, "tlevc")?);
        let (area, mult, pj, t) = self.diode_instance(inst, scope, p)?;
        let n = p.get("n").copied().unwrap_or(1.0);
        let (m, fc, vj) = self.charge_shape(model, p);
        let pair = |a: &str, b: &str| [get(a, a).unwrap_or(0.0), get(b, b).unwrap_or(0.0)];
        let nom = Nominal {
            is: get("is", "js").unwrap_or(1e-14),
            n,
            rs: get("rs", "rs").unwrap_or(0.0),
            bv: get("bv", "vb").filter(|&b| b > 0.0),
            ibv: get("ibv", "ib").unwrap_or(1e-3),
            nbv: p.get("nbv").copied().unwrap_or(n),
            cjo: p
                .get("cjo")
                .or_else(|| p.get("cj0"))
                .or_else(|| p.get("cj"))
                .copied()
                .unwrap_or(0.0),
            vj,
            m,
            fc,
            tt: p.get("tt").copied().unwrap_or(0.0),
            eg: get("eg", "eg").unwrap_or(1.11),
            xti: get("xti", "xti").unwrap_or(3.0),
            trs: [
                get("trs1", "trs").unwrap_or(0.0),
                get("trs2", "trs2").unwrap_or(0.0),
            ],
            tm: pair("tm1", "tm2"),
            ttt: pair("ttt1", "ttt2"),
            tcv: get("tcv", "tcv").unwrap_or(0.0),
            tlev,
            tlevc,
            cta: get("cta", "ctc").unwrap_or(0.0),
            tpb: get("tpb", "tvj").unwrap_or(0.0),
            area,
            mult,
            jsw: p.get("jsw").copied(),
            ns: p.get("ns").copied(),
            cjsw: get("cjsw", "cjp").unwrap_or(0.0),
            php: get("php", "php").unwrap_or(1.0),
            mjsw: get("mjsw", "mjsw").unwrap_or(0.33),
            fcs: get("fcs", "fcs").unwrap_or(0.5),
            ctp: get("ctp", "ctp").unwrap_or(0.0),
            tphp: get("tphp", "tphp").unwrap_or(0.0),
            pj,
            ikf: self.knee(model, "ikf", get("ikf", "ik")),
            ikr: self.knee(model, "ikr", get("ikr", "ikr")),
            isr: get("isr", "isr"),
            nr: get("nr", "nr").unwrap_or(1.0),
        };
        if nom.isr.is_none() && p.contains_key("nr") {
            self.diags.warning(
                param_span(model, &["nr"]),
                format!(
                    "model `{}`: `nr` has no effect without `isr` (as in ngspice)",
                    model.name.name
                ),
            );
        }
        if nom.is <= 0.0 || nom.ibv <= 0.0 || nom.nbv <= 0.0 {
            self.diags.error(
                &model.name.span,
                format!(
                    "model `{}`: IS, IBV and NBV must be positive for SPICE's diode law",
                    model.name.name
                ),
            );
            return None;
        }
        let tnom = get("tnom", "tref").unwrap_or(self.temp.1);
        if !(tnom > -C_TO_K && tnom.is_finite()) {
            self.diags.error(
                &model.name.span,
                format!(
                    "model `{}`: TNOM {tnom} C is below absolute zero",
                    model.name.name
                ),
            );
            return None;
        }
        let at = format!("model `{}` at {} C", model.name.name, t);
        match diode_temp::at_temperature(&nom, t + C_TO_K, tnom + C_TO_K) {
            Ok((d, lim)) => {
                let php = d.sw.map_or(0.0, |s| s.vj);
                for (what, x, to) in [
                    ("m", lim.m, d.m),
                    ("vj", lim.vj, d.vj),
                    ("php", lim.php, php),
                ] {
                    if let Some(x) = x {
                        self.diags.warning(
                            &model.name.span,
                            format!("{at}: `{what}` = {x} limited to {to} (as ngspice limits it)"),
                        );
                    }
                }
                Some(ElementKind::SpiceDiode { anode, cathode, d })
            }
            Err(e) => {
                self.diags.error(&model.name.span, format!("{at}: {e}"));
                None
            }
        }
    }

    /// The instance's area factor times its multiplier, the multiplier, its perimeter factor (`pj=`,
    /// else the model's `PJ`, 0) times the multiplier, and its temperature (C):
    /// its `temp=` if given (its `dtemp=` then unused, as in ngspice 39), else TEMP + `dtemp=`.
    fn diode_instance(
        &mut self,
        inst: &DInst,
        scope: &Rc<Scope>,
        p: &HashMap<String, f64>,
    ) -> Option<(f64, f64, f64, f64)> {
        let mut ev = |x: &Option<Val>, what: &str, positive: bool| -> Option<Option<f64>> {
            let Some(x) = x else {
                return Some(None);
            };
            let v = self.eval(x, scope)?;
            if positive && !(v > 0.0 && v.is_finite()) {
                self.diags
                    .error(&x.span, format!("diode `{what}` must be positive, got {v}"));
                return None;
            }
            Some(Some(v))
        };
        let area = ev(&inst.area, "area", true)?;
        let mult = ev(&inst.mult, "m", true)?.unwrap_or(1.0);
        let pj = ev(&inst.pj, "pj", false)?;
        let temp = ev(&inst.temp, "temp", false)?;
        let dtemp = ev(&inst.dtemp, "dtemp", false)?;
        if let (Some(_), Some(d), Some(x)) = (temp, dtemp, &inst.dtemp) {
            self.diags.warning(
                &x.span,
                format!("`dtemp={d}` ignored: `temp=` is given (as ngspice 39 does)"),
            );
        }
        let area = area.unwrap_or_else(|| p.get("area").copied().unwrap_or(1.0));
        if let (Some(v), Some(x)) = (pj, &inst.pj) {
            if !(v >= 0.0 && v.is_finite()) {
                self.diags
                    .error(&x.span, format!("diode `pj` must not be negative, got {v}"));
                return None;
            }
        }
        let pj = pj.unwrap_or_else(|| p.get("pj").copied().unwrap_or(0.0));
        let t = temp.unwrap_or(self.temp.0 + dtemp.unwrap_or(0.0));
        if !(t > -C_TO_K && t.is_finite()) {
            let at = inst.temp.as_ref().or(inst.dtemp.as_ref());
            if let Some(x) = at {
                self.diags.error(
                    &x.span,
                    format!("diode temperature {t} C is below absolute zero"),
                );
            }
            return None;
        }
        Some((area * mult, mult, pj * mult, t))
    }
}

/// The span of the first of `names` given in `model` (else the model's name).
fn param_span<'a>(model: &'a ModelSyn, names: &[&str]) -> &'a crate::diag::Span {
    model
        .params
        .iter()
        .find(|(n, _)| names.contains(&n.name.as_str()))
        .map_or(&model.name.span, |(n, _)| &n.span)
}

impl Elab<'_> {
    /// A knee current `IKF` (`which`, alias `IK`) or `IKR` of `model` as ngspice 39 takes it
    /// (`diosetup.c`): below `CKTepsmin` (1e-28 A; 0 included) it disables the knee, a warning.
    fn knee(&mut self, model: &ModelSyn, which: &str, v: Option<f64>) -> Option<f64> {
        let v = v?;
        if v >= 1e-28 {
            return Some(v);
        }
        let names: &[&str] = if which == "ikf" {
            &["ikf", "ik"]
        } else {
            &["ikr"]
        };
        self.diags.warning(
            param_span(model, names),
            format!(
                "model `{}`: `{which}` = {v} below 1e-28 A disables the knee (as ngspice does)",
                model.name.name
            ),
        );
        None
    }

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
