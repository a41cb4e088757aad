//! The circuit temperature (`.temp`, `.options temp= tnom=`) and what follows it: a resistor's
//! `TC1`/`TC2` at its temperature (`temp=`, `dtemp=`), as ngspice's `restemp.c`
//! (`R (1 + TC1 dT + TC2 dT^2)`, `dT = T - TNOM`). The SPICE diode's law is `diode_temp.rs`;
//! emt's other models have no temperature law.

use super::scope::Scope;
use super::Elab;
use crate::diag::Span;
use crate::parse::{RTemp, Stmt, Val};
use std::rc::Rc;

/// SPICE's default TEMP and TNOM, degrees C.
pub(super) const TNOM_DEFAULT: f64 = 27.0;

impl Elab<'_> {
    /// The circuit temperature and TNOM from the top level's `.temp` and `.options temp= tnom=`
    /// (the last of each; of a `.temp` that lists several, the first, with a warning: emt runs one
    /// analysis). A TEMP other than TNOM is a warning that says what follows it: the resistors'
    /// TC1/TC2 and the SPICE diodes, and nothing else (emt's other models have no temperature law).
    pub(super) fn temperature(&mut self, stmts: &[Stmt], top: &Rc<Scope>) {
        let mut at: Option<Span> = None;
        for s in stmts {
            let Stmt::Temp { vals, tnom, span } = s else {
                continue;
            };
            let Some(v) = vals.first().and_then(|v| self.eval(v, top)) else {
                if vals.is_empty() {
                    self.diags.error(span, "`.temp` without a temperature");
                }
                continue;
            };
            if !v.is_finite() || v < -273.15 {
                self.diags
                    .error(span, format!("temperature {v} C is below absolute zero"));
                continue;
            }
            if vals.len() > 1 {
                self.diags.warning(
                    span,
                    format!(
                        "`.temp` lists {} temperatures: emt runs the first, {v} C",
                        vals.len()
                    ),
                );
            }
            if *tnom {
                self.temp.1 = v;
            } else {
                self.temp.0 = v;
                at = Some(span.clone());
            }
        }
        let (t, tn) = self.temp;
        if t != tn {
            let span = at.unwrap_or_else(|| Span::new(&std::sync::Arc::from("<netlist>"), 1, 1));
            self.diags.warning(
                &span,
                format!(
                    "TEMP = {t} C (TNOM {tn} C) sets the resistors' TC1/TC2 \
                     (R (1 + TC1 dT + TC2 dT^2)) and the SPICE diodes' temperature law \
                     (ngspice's); emt's other models have no temperature law and stay at TNOM"
                ),
            );
        }
    }

    /// The resistance `ohm` (at TNOM) of resistor `name` at its temperature: the instance's
    /// `temp=` (else TEMP) plus `dtemp=`, through `TC1`/`TC2`; `None` (an error at its value
    /// `v`) when the factor is not positive.
    pub(super) fn at_temperature(
        &mut self,
        name: &str,
        ohm: f64,
        rt: &RTemp,
        (v, scope): (&Val, &Rc<Scope>),
    ) -> Option<f64> {
        let (tc, temp) = (&rt.tc, &rt.t);
        if tc.iter().all(Option::is_none) {
            return Some(ohm);
        }
        let (temp_c, tnom) = self.temp;
        let mut ev = |x: &Option<Val>, d: f64| match x {
            Some(x) => self.eval(x, scope),
            None => Some(d),
        };
        let (tc1, tc2) = (ev(&tc[0], 0.0)?, ev(&tc[1], 0.0)?);
        let t = ev(&temp[0], temp_c)? + ev(&temp[1], 0.0)?;
        let dt = t - tnom;
        let f = 1.0 + tc1 * dt + tc2 * dt * dt;
        if !(f > 0.0 && f.is_finite()) {
            self.diags.error(
                &v.span,
                format!(
                    "resistor `{name}` at {t} C: 1 + TC1 dT + TC2 dT^2 = {f} (dT = {dt} K) is not \
                     a positive factor"
                ),
            );
            return None;
        }
        Some(ohm * f)
    }
}
