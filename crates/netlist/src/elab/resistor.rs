//! The `R` element as ngspice reads it (`inp2r.c`, `ressetup.c`, `restemp.c`): a resistance given
//! or made from a semiconductor resistor's model and geometry (`(L - 2 SHORT) / (W - 2 NARROW)
//! RSH`), at its temperature through `TC1`/`TC2` or `TCE`, and ngspice's `m=`/`scale=`.

use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::diag::Span;
use crate::parse::{ElemSyn, ModelType, Name, RModelUse, RTemp, Val};
use std::collections::HashMap;
use std::rc::Rc;

/// The parameters of a resistor model that emt reads (with ngspice's aliases), and the noise and
/// safe-operating-area ones it ignores with a warning.
const R_MODEL_PARAMS: &[&str] = &[
    "rsh", "narrow", "dw", "short", "dlr", "tc1", "tc1r", "tc2", "tc2r", "tce", "defw", "w", "l",
    "tnom", "r", "res", "kf", "af", "lf", "wf", "ef", "bv_max",
];

/// Those of [`R_MODEL_PARAMS`] that only ngspice's noise analysis or its `bv_max` check read.
const R_MODEL_IGNORED: &[&str] = &["kf", "af", "lf", "wf", "ef", "bv_max"];

/// ngspice's defaults for a resistor model's `DEFW` and `L` (the default length), m.
const DEFAULT_WIDTH: f64 = 10e-6;
const DEFAULT_LENGTH: f64 = 10e-6;

/// What a resistor, capacitor or inductor model contributes, evaluated.
#[derive(Default)]
pub(super) struct RModel {
    /// Its parameters by ngspice's primary name (aliases folded in).
    pub(super) p: HashMap<&'static str, f64>,
}

impl RModel {
    pub(super) fn get(&self, k: &str) -> Option<f64> {
        self.p.get(k).copied()
    }
}

/// A resistor's, capacitor's or inductor's temperature coefficients after the instance's override
/// the model's.
pub(super) struct Coeffs {
    tc: [f64; 2],
    /// `TCE` when the instance or the model gives it (then the factor is `1.01^(TCE dT)`).
    tce: Option<f64>,
    /// The temperature the resistance is given at, C (the model's `TNOM`, else the circuit's).
    tnom: f64,
}

impl Elab<'_> {
    /// The resistor `name` from its syntax: `None` when an error was reported or the element is
    /// left out (an infinite resistance: open, with a warning).
    pub(super) fn resistor(
        &mut self,
        name: &str,
        syn: &ElemSyn,
        scope: &Rc<Scope>,
    ) -> Option<ElementKind> {
        let ElemSyn::R {
            nodes: n,
            value: v,
            temp,
            model: rm,
            mult,
        } = syn
        else {
            return None;
        };
        let (a, b) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        let model = match rm {
            Some(u) => Some(self.r_model(name, &u.model, scope)?),
            None => None,
        };
        let (ohm, at) = match (v, &model) {
            (Some(v), _) => (self.eval(v, scope)?, v.span.clone()),
            (None, Some(m)) => {
                let u = rm.as_deref()?;
                (self.r_geometry(name, m, u, scope)?, u.model.span.clone())
            }
            (None, None) => return None,
        };
        if ohm == 0.0 {
            self.diags
                .error(&at, format!("resistor `{name}` has zero resistance"));
            return None;
        }
        if ohm.is_infinite() {
            self.diags.warning(
                &at,
                format!(
                    "resistor `{name}`: W - 2 NARROW = 0 makes its resistance infinite, so it is \
                     left out (open), as ngspice's conductance 0"
                ),
            );
            return None;
        }
        let c = self.r_coeffs(temp, model.as_ref(), scope)?;
        let ohm = self.at_temperature(("resistor", name), ohm, &c, (temp, scope, &at))?;
        // ngspice's `restemp.c`: the conductance m / (R factor scale)
        let (m, scale) = self.multiplier(mult, scope)?;
        Some(ElementKind::Resistor {
            a,
            b,
            ohm: ohm * scale / m,
        })
    }

    /// The resistor model `m` of `name`, its parameters evaluated (ngspice's aliases folded in).
    fn r_model(&mut self, name: &str, m: &Name, scope: &Rc<Scope>) -> Option<RModel> {
        if !self.has_model(scope, &m.name) {
            self.diags.error(
                &m.span,
                format!(
                    "`{name}`: `{}` is neither a value nor a resistor model (`.model {} R(RSH= \
                     ...)`); a parameter as the value needs braces, `{{{}}}`",
                    m.name, m.name, m.name
                ),
            );
            return None;
        }
        let (model, mscope) = self.model(scope, m, ModelType::R)?;
        let p = self.model_params(&model, &mscope, R_MODEL_PARAMS);
        let mut out = RModel::default();
        for (k, _) in model.params.iter().filter(|(k, _)| p.contains_key(&k.name)) {
            if R_MODEL_IGNORED.contains(&k.name.as_str()) {
                self.diags.warning(
                    &k.span,
                    format!(
                        "model parameter `{}` ignored (ngspice's noise analysis and `bv_max` \
                         check; emt has neither)",
                        k.name
                    ),
                );
            }
        }
        for (primary, alias) in [
            ("rsh", "rsh"),
            ("narrow", "dw"),
            ("short", "dlr"),
            ("tc1", "tc1r"),
            ("tc2", "tc2r"),
            ("tce", "tce"),
            ("defw", "w"),
            ("l", "l"),
            ("tnom", "tnom"),
            ("r", "res"),
        ] {
            if let Some(x) = p.get(primary).or_else(|| p.get(alias)) {
                out.p.insert(primary, *x);
            }
        }
        Some(out)
    }

    /// Whether a model named `name` is visible from `scope`.
    pub(super) fn has_model(&self, scope: &Rc<Scope>, name: &str) -> bool {
        let mut s = Some(scope.clone());
        while let Some(sc) = s {
            if sc.models.contains_key(name) {
                return true;
            }
            s = sc.parent.clone();
        }
        false
    }

    /// ngspice's `RESupdate_conduct`: `(L - 2 SHORT) / (W - 2 NARROW) RSH` when `L W RSH > 0`,
    /// else the model's `R`, else 1 mOhm with a warning.
    fn r_geometry(
        &mut self,
        name: &str,
        m: &RModel,
        u: &RModelUse,
        scope: &Rc<Scope>,
    ) -> Option<f64> {
        let mut dim = |x: &Option<Val>, d: f64| match x {
            Some(x) => self.eval(x, scope),
            None => Some(d),
        };
        let l = dim(&u.lw[0], m.get("l").unwrap_or(DEFAULT_LENGTH))?;
        let w = dim(&u.lw[1], m.get("defw").unwrap_or(DEFAULT_WIDTH))?;
        let rsh = m.get("rsh").unwrap_or(0.0);
        if l * w * rsh > 0.0 {
            let (short, narrow) = (
                m.get("short").unwrap_or(0.0),
                m.get("narrow").unwrap_or(0.0),
            );
            let ohm = (l - 2.0 * short) / (w - 2.0 * narrow) * rsh;
            if ohm < 0.0 {
                self.diags.warning(
                    &u.model.span,
                    format!(
                        "resistor `{name}`: (L - 2 SHORT) / (W - 2 NARROW) RSH = {ohm} ohm is \
                         negative (L = {l}, W = {w}); taken as it is, as ngspice does"
                    ),
                );
            }
            return Some(ohm);
        }
        if let Some(r) = m.get("r") {
            return Some(r);
        }
        self.diags.warning(
            &u.model.span,
            format!(
                "resistor `{name}`: no resistance (L W RSH = {}, no model R=): set to 1 mOhm, as \
                 ngspice does",
                l * w * rsh
            ),
        );
        Some(1e-3)
    }

    /// The temperature coefficients of a resistor, capacitor or inductor: the instance's, else its
    /// model's.
    pub(super) fn r_coeffs(
        &mut self,
        temp: &Option<Box<RTemp>>,
        model: Option<&RModel>,
        scope: &Rc<Scope>,
    ) -> Option<Coeffs> {
        let from_model = |k: &str| model.and_then(|m| m.get(k));
        let mut c = Coeffs {
            tc: [
                from_model("tc1").unwrap_or(0.0),
                from_model("tc2").unwrap_or(0.0),
            ],
            tce: from_model("tce"),
            tnom: from_model("tnom").unwrap_or(self.temp.1),
        };
        if let Some(rt) = temp {
            for (k, x) in rt.tc.iter().enumerate() {
                if let Some(x) = x {
                    c.tc[k] = self.eval(x, scope)?;
                }
            }
            if let Some(x) = &rt.tce {
                c.tce = Some(self.eval(x, scope)?);
            }
        }
        Some(c)
    }

    /// The value `ohm` (at TNOM) of resistor (capacitor, inductor: `what`) `name` at its
    /// temperature (the instance's `temp=`, else TEMP plus `dtemp=`), as ngspice's `restemp.c`
    /// (`captemp.c`, `indtemp.c`): `1 + TC1 dT + TC2 dT^2`, or `1.01^(TCE dT)` when a `TCE` is
    /// given; `None` (an error at `at`) when the factor is not positive.
    pub(super) fn at_temperature(
        &mut self,
        (what, name): (&str, &str),
        ohm: f64,
        c: &Coeffs,
        (rt, scope, at): (&Option<Box<RTemp>>, &Rc<Scope>, &Span),
    ) -> Option<f64> {
        if c.tc == [0.0, 0.0] && c.tce.is_none_or(|x| x == 0.0) {
            return Some(ohm);
        }
        let mut t = self.temp.0;
        if let Some(rt) = rt {
            match &rt.t {
                [Some(x), d] => {
                    t = self.eval(x, scope)?;
                    if let Some(d) = d {
                        self.diags.warning(
                            &d.span,
                            format!("`{name}`: instance temperature given, `dtemp=` ignored (as ngspice)"),
                        );
                    }
                }
                [None, Some(d)] => t += self.eval(d, scope)?,
                [None, None] => {}
            }
        }
        let dt = t - c.tnom;
        let f = match c.tce {
            Some(tce) => 1.01_f64.powf(tce * dt),
            None => 1.0 + c.tc[0] * dt + c.tc[1] * dt * dt,
        };
        if !(f > 0.0 && f.is_finite()) {
            self.diags.error(
                at,
                format!(
                    "{what} `{name}` at {t} C: 1 + TC1 dT + TC2 dT^2 = {f} (dT = {dt} K) is not \
                     a positive factor"
                ),
            );
            return None;
        }
        Some(ohm * f)
    }
}
