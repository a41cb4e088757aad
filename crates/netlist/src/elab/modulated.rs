//! ngspice's modulated sources `AM(...)` and `SFFM(...)` of a `V` or `I` element, which emt's
//! waveforms do not hold: each becomes a behavioural source of `time` (`B ... V=` or `I=`) whose
//! program is ngspice's formula (`vsrcload.c`), defaults and limits included. Solved by the
//! Newton iteration in one iteration per solve (no sensed voltages), exactly `f(t)`. Their
//! highest frequency goes to `Netlist::source_freqs` for the automatic step (`step.rs`). SPICE's
//! `EXP(...)`, with SPICE's defaults resolved here ([`Elab::exp_wave`]), is a waveform of the
//! core (`Waveform::Exp`: its `td1`/`td2` corners damped where it forces storage, not split).

use super::{Elab, ElementKind};
use crate::diag::Span;
use crate::parse::{Val, WaveSyn};
use emt_core::behav::Op;
use emt_core::Waveform;
use std::f64::consts::PI;
use std::rc::Rc;

use super::scope::Scope;

/// `t - td` onto the stack.
fn shifted_time(ops: &mut Vec<Op>, td: f64) {
    ops.extend([Op::Input(0), Op::Const(td), Op::Sub]);
}

/// `sin(w (t - td) + phase)` onto the stack.
fn sine(ops: &mut Vec<Op>, w: f64, td: f64, phase: f64) {
    ops.push(Op::Const(w));
    shifted_time(ops, td);
    ops.extend([Op::Mul, Op::Const(phase), Op::Add, Op::Sin]);
}

impl Elab<'_> {
    /// The behavioural source of `V`/`I` element `name` with modulated waveform `w` between
    /// `pos` and `neg`; `None` for any other waveform (or after an error, reported).
    pub(super) fn modulated(
        &mut self,
        (name, voltage): (&str, bool),
        (pos, neg): (&str, &str),
        w: &WaveSyn,
        (scope, span): (&Rc<Scope>, &Span),
    ) -> Option<Option<ElementKind>> {
        let (args, am): (&[Val], bool) = match w {
            WaveSyn::Am(a) => (a, true),
            WaveSyn::Sffm(a) => (a, false),
            _ => return Some(None),
        };
        let mut v = Vec::with_capacity(args.len());
        for a in args {
            v.push(self.eval(a, scope)?);
        }
        let (_, tstop) = self.tstop_hint.unwrap_or((0.0, 0.0));
        let g = |i: usize, d: f64| v.get(i).copied().unwrap_or(d);
        if v.len() < 5 && tstop <= 0.0 {
            self.diags.error(
                span,
                format!("`{name}`: a modulated source without its frequencies needs `.tran` (defaults from TSTOP)"),
            );
            return None;
        }
        let (vo, td) = (v[0], g(5, 0.0));
        let (pm, pc) = (g(6, 0.0) * PI / 180.0, g(7, 0.0) * PI / 180.0);
        let mut ops = Vec::new();
        // (t - td <= 0) ? 0 : value
        shifted_time(&mut ops, td);
        ops.extend([Op::Const(0.0), Op::Le, Op::Const(0.0)]);
        if am {
            // vo + (vmo + vma sin(2 pi fm t + pm)) sin(2 pi fc t + pc)
            let (vmo, vma) = (v[1], g(2, 1.0));
            let fm = g(3, 5.0 / tstop);
            let fc = g(4, 500.0 / tstop);
            if v.len() >= 5 && fc == 0.0 {
                // the older order AM(VA VO MF FC TD) with TD = 0 reads as a carrier of 0 Hz
                let old = format!("AM(0 {} {} {} {} {})", v[0] * v[1], v[0], v[2], v[3], v[4]);
                self.diags.warning(
                    span,
                    format!(
                        "`{name}`: AM's carrier frequency FC (its fifth value) is 0, so the source \
                         is the constant VO = {vo}: emt reads AM as ngspice 43 and later do, \
                         AM(VO VMO VMA FM FC TD PHASEM PHASEC); ngspice 42 and earlier (and \
                         SpiceSharp) read AM(VA VO MF FC TD), which is {old} in this order"
                    ),
                );
            }
            let top = fc.abs() + fm.abs();
            (self.out.source_freqs).push((name.to_string(), top));
            ops.extend([Op::Const(vo), Op::Const(vmo), Op::Const(vma)]);
            sine(&mut ops, 2.0 * PI * fm, td, pm);
            ops.extend([Op::Mul, Op::Add]);
            sine(&mut ops, 2.0 * PI * fc, td, pc);
            ops.extend([Op::Mul, Op::Add]);
        } else {
            // vo + va sin(2 pi fc t + pc + mdi sin(2 pi fm t + pm)), mdi limited to [0, fc/fm]
            let va = v[1];
            let fc = g(2, 5.0 / tstop);
            let fm = match v.get(4) {
                Some(f) if *f != 0.0 => *f,
                _ => 500.0 / tstop,
            };
            let mut mdi = g(3, 90.0);
            if mdi > fc / fm || mdi < 0.0 {
                let lim = if mdi < 0.0 { 0.0 } else { fc / fm };
                self.diags.warning(
                    span,
                    format!("`{name}`: SFFM modulation index {mdi} limited to {lim} (0 to FC/FM, as ngspice)"),
                );
                mdi = lim;
            }
            let top = fc.abs() + mdi * fm.abs();
            (self.out.source_freqs).push((name.to_string(), top));
            ops.extend([Op::Const(vo), Op::Const(va)]);
            ops.push(Op::Const(2.0 * PI * fc));
            shifted_time(&mut ops, td);
            ops.extend([Op::Mul, Op::Const(pc), Op::Add, Op::Const(mdi)]);
            sine(&mut ops, 2.0 * PI * fm, td, pm);
            ops.extend([Op::Mul, Op::Add, Op::Sin, Op::Mul, Op::Add]);
        }
        ops.push(Op::Select);
        Some(Some(ElementKind::Behav {
            pos: pos.to_string(),
            neg: neg.to_string(),
            ops,
            sense: Vec::new(),
            voltage,
        }))
    }

    /// `EXP(v1 v2 td1 tau1 td2 tau2)` as ngspice's `vsrcload.c` reads it: a `td1`, `tau1` or
    /// `tau2` missing or 0 is TSTEP, a `td2` missing or 0 is `td1 + TSTEP` (said, as these
    /// replace a value written as 0); a time constant that is not positive is an error at it.
    pub(super) fn exp_wave(
        &mut self,
        name: &str,
        args: &[Val],
        scope: &Rc<Scope>,
    ) -> Option<Waveform> {
        let mut v = Vec::with_capacity(args.len());
        for a in args {
            v.push(self.eval(a, scope)?);
        }
        let (tstep, _) = self.tstop_hint.unwrap_or((0.0, 0.0));
        let span = &args[0].span;
        let mut given = |i: usize, d: f64, what: &str| -> Option<f64> {
            match v.get(i) {
                Some(&x) if x != 0.0 => Some(x),
                got => {
                    if d <= 0.0 {
                        self.diags.error(
                            span,
                            format!(
                                "`{name}`: `EXP` without its {what} needs `.tran` (default TSTEP)"
                            ),
                        );
                        return None;
                    }
                    if got.is_some() {
                        self.diags.warning(
                            span,
                            format!("`{name}`: `EXP` {what} 0 is {d:e} s, as in SPICE (the .tran default)"),
                        );
                    }
                    Some(d)
                }
            }
        };
        let (v1, v2) = (v[0], v[1]);
        let td1 = given(2, tstep, "delay td1")?;
        let tau1 = given(3, tstep, "time constant tau1")?;
        let td2 = given(4, td1 + tstep, "delay td2")?;
        let tau2 = given(5, tstep, "time constant tau2")?;
        for (i, tau, what) in [(3, tau1, "tau1"), (5, tau2, "tau2")] {
            if tau.is_nan() || tau <= 0.0 {
                let at = args.get(i).map_or(span, |a| &a.span);
                self.diags.error(
                    at,
                    format!("`{name}`: the `EXP` time constant {what} must be positive, got {tau}"),
                );
                return None;
            }
        }
        Some(Waveform::Exp {
            v1,
            v2,
            td1,
            tau1,
            td2,
            tau2,
        })
    }
}
