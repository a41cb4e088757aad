//! The range check of the compiled stamps, once after the element pass: every companion
//! conductance and history constant of every element finite (and the conductances nonzero), the
//! error naming the element and the derived quantity. Reads the families; computes nothing new.

use crate::elements::branch::RlBranches;
use crate::elements::capacitor::Capacitors;
use crate::elements::saturable::Saturables;
use crate::elements::switch::Switches;
use crate::elements::{Cur, ElemRef};
use crate::CoreError;

/// The compiled families that the check reads.
pub(super) struct Families<'a> {
    /// R-L branches.
    pub rl: &'a RlBranches,
    /// Capacitors.
    pub caps: &'a Capacitors,
    /// Switching devices.
    pub switches: &'a Switches,
    /// Saturable inductors.
    pub sat: &'a Saturables,
}

/// `Err((what, value))` unless `v` is finite and (if `nonzero`) not zero.
fn finite(what: &'static str, v: f64, nonzero: bool) -> Result<(), (&'static str, f64)> {
    if v.is_finite() && !(nonzero && v == 0.0) {
        Ok(())
    } else {
        Err((what, v))
    }
}

/// The derived quantities of one elementary branch current.
fn check_cur(f: &Families<'_>, c: Cur) -> Result<(), (&'static str, f64)> {
    match c {
        Cur::Res { g, .. } => finite("conductance 1/R", g, true),
        Cur::Rl(k) => {
            let k = k as usize;
            finite("companion conductance 1/(R + 2L/dt)", f.rl.g[k], true)?;
            finite("history constant 2L/dt - R", f.rl.kt[k], false)?;
            finite("history constant 2L/dt", f.rl.kb[k], false)
        }
        Cur::Cap(k) => finite("companion conductance 2C/dt", f.caps.g[k as usize], true),
        Cur::Sw(k) => {
            let k = k as usize;
            finite("on conductance 1/Ron", f.switches.gon[k], true)?;
            finite("off conductance 1/Roff", f.switches.goff[k], false)
        }
        Cur::Sat(k) => finite(
            "companion conductance dt/(2 L) of a segment",
            f.sat.max_conductance(k as usize),
            true,
        ),
        Cur::Grp(_) | Cur::Mna(_) | Cur::Isrc { .. } | Cur::Line(_) | Cur::Nl(_) => Ok(()),
    }
}

/// Check the compiled stamps of every element (`elem`, named by `names`): the first element
/// (in element order) with a non-finite or vanishing derived quantity is an
/// [`CoreError::InvalidValue`] naming that quantity.
pub(super) fn check_stamps(
    f: &Families<'_>,
    elem: &[ElemRef],
    names: impl Fn(usize) -> String,
) -> Result<(), CoreError> {
    for (ei, e) in elem.iter().enumerate() {
        let r = match e {
            ElemRef::Cur(c) | ElemRef::Chain { cur: c, .. } => check_cur(f, *c),
            ElemRef::Switch(k) => check_cur(f, Cur::Sw(*k)),
            ElemRef::Igbt { sw, d } => {
                check_cur(f, Cur::Sw(*sw)).and_then(|()| check_cur(f, Cur::Sw(*d)))
            }
            ElemRef::Transformer { w1, rm, series, .. } => {
                let w = if *series { check_cur(f, *w1) } else { Ok(()) };
                w.and_then(|()| rm.map_or(Ok(()), |r| check_cur(f, r)))
            }
            // a line's conductances are checked by its compile
            ElemRef::None
            | ElemRef::KnownSrc { .. }
            | ElemRef::OffSrc { .. }
            | ElemRef::Group { .. }
            | ElemRef::Controlled { .. }
            | ElemRef::Line { .. } => Ok(()),
        };
        if let Err((what, value)) = r {
            return Err(CoreError::InvalidValue {
                element: names(ei),
                what,
                value,
            });
        }
    }
    Ok(())
}
