//! The `L` and `C` elements as ngspice reads them (`inp2c.c`, `inp2l.c`, `captemp.c`,
//! `indtemp.c`): a value given, or the model's `CAP` / `IND`; at the element's temperature through
//! `TC1`/`TC2` (the instance's override the model's, `TNOM` the model's else the circuit's);
//! ngspice's `m=` and `scale=`. A capacitance that reads the circuit goes to `behav.rs`.

use super::behav::Sensors;
use super::resistor::RModel;
use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::parse::{ElemSyn, ModelType, Name, ValueKind};
use std::rc::Rc;

/// The model parameters emt reads, per kind (ngspice's `cap.c`, `ind.c`): the value, the kind
/// flag (`c`, `l`), the temperature law, and `bv_max` (ignored with a warning).
const C_READ: &[&str] = &["cap", "c", "tc1", "tc2", "tnom", "bv_max"];
const L_READ: &[&str] = &["ind", "l", "tc1", "tc2", "tnom"];

/// The geometry parameters of each model, which ngspice computes a value from and emt refuses.
const C_GEOMETRY: &[&str] = &[
    "cj", "cox", "cjsw", "capsw", "defw", "w", "defl", "l", "narrow", "short", "del", "di", "thick",
];
const L_GEOMETRY: &[&str] = &["csect", "length", "nt", "mu"];

impl Elab<'_> {
    /// The inductor or capacitor `name` from its syntax, with the hidden sensors of a capacitance
    /// that reads the circuit; `None` when an error was reported.
    pub(super) fn reactor(
        &mut self,
        name: &str,
        syn: &ElemSyn,
        scope: &Rc<Scope>,
    ) -> Option<(ElementKind, Sensors)> {
        let inductor = matches!(syn, ElemSyn::L { .. });
        let (n, v, ic, temp, model, mult) = match syn {
            ElemSyn::L {
                nodes,
                value,
                ic,
                temp,
                model,
                mult,
            }
            | ElemSyn::C {
                nodes,
                value,
                ic,
                temp,
                model,
                mult,
            } => (nodes, value, ic, temp, model, mult),
            _ => return None,
        };
        if let Some(v) = v.as_ref() {
            if matches!(&v.kind, ValueKind::Expr(x) if x.reads_circuit()) {
                if let Some(m) = model {
                    self.diags.error(
                        &m.span,
                        format!(
                            "`{name}`: a capacitance that is an expression of the circuit takes no \
                             model (`{}`)",
                            m.name
                        ),
                    );
                    return None;
                }
                return self.nonlinear_reactor(name, inductor, (n, v, ic.as_ref()), mult, scope);
            }
        }
        let (a, b) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        let params = match model {
            Some(m) => Some(self.reactor_model(name, inductor, m, scope)?),
            None => None,
        };
        let (x, at) = match (v, &params) {
            (Some(v), _) => {
                let x = self.eval(v, scope);
                let what = format!("the value of `{name}`");
                (self.positive(x, &v.span, &what)?, v.span.clone())
            }
            (None, Some(p)) => {
                let m = model.as_ref()?;
                let x = self.model_value(name, inductor, m, p)?;
                (x, m.span.clone())
            }
            (None, None) => return None,
        };
        let ic = match ic {
            Some(ic) => Some(self.eval(ic, scope)?),
            None => None,
        };
        let c = self.r_coeffs(temp, params.as_ref(), scope)?;
        let what = if inductor { "inductor" } else { "capacitor" };
        let x = self.at_temperature((what, name), x, &c, (temp, scope, &at))?;
        // ngspice's `indtemp.c`/`indload.c` (L scale / m) and `captemp.c`/`capload.c` (C scale m)
        let (m, scale) = self.multiplier(mult, scope)?;
        let kind = if inductor {
            ElementKind::Inductor {
                a,
                b,
                henry: x * scale / m,
                ic,
            }
        } else {
            ElementKind::Capacitor {
                a,
                b,
                farad: x * scale * m,
                ic,
            }
        };
        Some((kind, Vec::new()))
    }

    /// The capacitor or inductor model `m` of `name`: its value and temperature parameters
    /// evaluated; its geometry parameters (which ngspice computes a capacitance or an inductance
    /// from when no value is given) an error.
    fn reactor_model(
        &mut self,
        name: &str,
        inductor: bool,
        m: &Name,
        scope: &Rc<Scope>,
    ) -> Option<RModel> {
        let (letter, kind) = if inductor {
            ('L', "an inductor")
        } else {
            ('C', "a capacitor")
        };
        if !self.has_model(scope, &m.name) {
            self.diags.error(
                &m.span,
                format!(
                    "`{name}`: `{}` is neither a value nor {kind} model (`.model {} {letter}(...)`); \
                     a parameter as the value needs braces, `{{{}}}`",
                    m.name, m.name, m.name
                ),
            );
            return None;
        }
        let want = if inductor { ModelType::L } else { ModelType::C };
        let (model, mscope) = self.model(scope, m, want)?;
        let (read, geometry) = if inductor {
            (L_READ, L_GEOMETRY)
        } else {
            (C_READ, C_GEOMETRY)
        };
        let known: Vec<&str> = read.iter().chain(geometry).copied().collect();
        let p = self.model_params(&model, &mscope, &known);
        let mut ok = true;
        for (k, _) in &model.params {
            if k.name == "bv_max" {
                self.diags.warning(
                    &k.span,
                    "model parameter `bv_max` ignored (ngspice's safe-operating-area check; emt \
                     has none)",
                );
            } else if geometry.contains(&k.name.as_str()) {
                self.diags.error(
                    &k.span,
                    format!(
                        "model parameter `{}` of `{}`: emt does not compute {kind}'s value from \
                         its geometry; give the value on the element or as the model's `{}=`",
                        k.name,
                        m.name,
                        if inductor { "ind" } else { "cap" }
                    ),
                );
                ok = false;
            }
        }
        let mut out = RModel::default();
        for &k in read {
            if let Some(x) = p.get(k) {
                out.p.insert(k, *x);
            }
        }
        ok.then_some(out)
    }

    /// The value a model gives an element that has none: `CAP` or `IND`. ngspice reads a model's
    /// `c=` (`l=`) as the flag that names the model's kind, not as a value, and gives the element
    /// 0 F (0 H): an error here, which says so.
    fn model_value(&mut self, name: &str, inductor: bool, m: &Name, p: &RModel) -> Option<f64> {
        let (key, flag, unit, what) = if inductor {
            ("ind", "l", "H", "a short")
        } else {
            ("cap", "c", "F", "an open circuit")
        };
        if let Some(x) = p.get(key) {
            return self.positive(Some(x), &m.span, &format!("`{key}=` of model `{}`", m.name));
        }
        let hint = match p.get(flag) {
            Some(x) => format!(
                ": its `{flag}={x:e}` is not the value: ngspice reads `{flag}` in a model as the \
                 flag that names its kind and gives `{name}` 0 {unit} ({what}); write `{key}={x:e}`"
            ),
            None => format!(" (`{key}=`)"),
        };
        self.diags.error(
            &m.span,
            format!(
                "`{name}` has no value and its model `{}` gives none{hint}",
                m.name
            ),
        );
        None
    }
}
