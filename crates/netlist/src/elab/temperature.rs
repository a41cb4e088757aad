//! The circuit temperature (`.temp`, `.options temp= tnom=`). What follows it: a resistor's
//! `TC1`/`TC2`/`TCE` (`resistor.rs`, ngspice's `restemp.c`), a capacitor's or inductor's
//! `TC1`/`TC2` (`reactive.rs`) and the SPICE diode's law
//! (`diode_temp.rs`); emt's other models have no temperature law.

use super::scope::Scope;
use super::Elab;
use crate::diag::Span;
use crate::parse::Stmt;
use std::rc::Rc;

/// SPICE's default TEMP and TNOM, degrees C.
pub(super) const TNOM_DEFAULT: f64 = 27.0;

impl Elab<'_> {
    /// The circuit temperature and TNOM from the top level's `.temp` and `.options temp= tnom=`
    /// (the last of each; of a `.temp` that lists several, the first, with a warning: emt runs one
    /// analysis). A TEMP other than TNOM is a warning that says what follows it: the resistors',
    /// capacitors' and inductors' TC1/TC2 and the SPICE diodes, and nothing else (emt's other
    /// models have no temperature law).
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
                    "TEMP = {t} C (TNOM {tn} C) sets the resistors', capacitors' and \
                     inductors' TC1/TC2 (R (1 + TC1 dT + TC2 dT^2)), the resistors' TCE \
                     (R 1.01^(TCE dT)) and the SPICE diodes' temperature law (ngspice's); emt's \
                     other models have no temperature law and stay at TNOM"
                ),
            );
        }
    }
}
