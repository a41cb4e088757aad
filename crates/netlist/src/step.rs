//! The EMT step of a `.tran` that gives no TMAX: SPICE's TSTEP is a print interval, so the step is
//! chosen from the network (its time constants and resonances) and the sources' waveforms, as an
//! integer fraction of TSTEP so that every TSTEP falls on the step grid and the output is the
//! simulation's own rows there (decimation, no interpolation). Pure arithmetic on the netlist.

use crate::elab::{ElementKind, Netlist, Tran};
use emt_core::Waveform;
use std::borrow::Cow;
use std::collections::HashMap;

/// The largest number of steps per TSTEP the choice may take (a coarser step is then used and said).
pub const MAX_STEPS_PER_TSTEP: u64 = 1000;

/// Steps per period of the fastest source frequency (trapezoidal phase error `(w h)^2 / 12`, 8e-5).
const PER_SOURCE_PERIOD: f64 = 200.0;
/// Steps per period of the fastest L-C resonance at one node (the same error).
const PER_RESONANCE: f64 = 200.0;
/// Steps per R-C or L/R time constant at one node.
const PER_TIME_CONSTANT: f64 = 20.0;
/// Steps per rise or fall time, pulse width and PWL segment.
const PER_EDGE: f64 = 5.0;
/// Steps per modal travel time of a Bergeron line (`T`, `O`, `.emt line`): the travel time is
/// read between step points (linear interpolation), which smooths a wavefront over a step; a
/// 10th of the shortest travel time brings the 4-line LTRA deck of the held-out suite to 1.12 %
/// of ngspice at 5 ps (0.46 % of emt at 0.5 ps), where a 3rd leaves 3.3 % (docs/validation.md).
const PER_TRAVEL_TIME: f64 = 10.0;

/// The chosen step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepChoice {
    /// The step, s (TSTEP / `every`).
    pub dt: f64,
    /// Steps per output row (TSTEP / dt).
    pub every: u64,
    /// What set it ("the 1 kHz source V1", "the resonance of L1 and C1 (15.9 kHz)"); empty when
    /// TSTEP itself is fine enough.
    pub reason: String,
    /// The step the network asks for, s (at most TSTEP); above `dt` only when the step was
    /// limited to [`MAX_STEPS_PER_TSTEP`] per row.
    pub need: f64,
    /// The fastest periodic source (its frequency, Hz, and what it is: "the SIN source v1"),
    /// which rows every TSTEP sample; `None` without one.
    pub fastest: Option<(f64, String)>,
}

/// The fastest periodic source of `nl`: SIN frequencies, PULSE periods and the modulated
/// sources' highest frequency.
fn fastest_source(nl: &Netlist) -> Option<(f64, String)> {
    let mut best: Option<(f64, String)> = None;
    let mut see = |f: f64, what: &dyn Fn() -> String| {
        if f.is_finite() && f > 0.0 && best.as_ref().is_none_or(|b| f > b.0) {
            best = Some((f, what()));
        }
    };
    for e in &nl.elements {
        if let ElementKind::Vsource { wave, .. } | ElementKind::Isource { wave, .. } = &e.kind {
            match wave {
                Waveform::Sin { freq, .. } => see(*freq, &|| format!("the SIN source {}", e.name)),
                Waveform::Pulse { per, .. } => {
                    see(1.0 / per, &|| format!("the PULSE train of {}", e.name))
                }
                _ => {}
            }
        }
    }
    for (name, f) in &nl.source_freqs {
        see(*f, &|| format!("the modulated source {name}"));
    }
    best
}

/// The step for `tran` without TMAX: `TSTEP / n` with the smallest `n` (at most
/// [`MAX_STEPS_PER_TSTEP`]) that makes the step no longer than any of: a 200th of the period of every
/// SIN source's frequency; a 5th of every PULSE rise, fall and width (non-zero) and a 100th of its
/// period; a 5th of every PWL segment; a 20th of every `EXP` time constant and a 200th of the period of
/// the highest frequency of every `AM`/`SFFM` source; a 20th of every R-C time constant and L/R time constant formed
/// by a capacitor or inductor with a resistor at one of its nodes (the smallest such R for C, the
/// largest for L); a 200th of the period `2 pi sqrt(L C)` of every inductor and capacitor sharing a
/// node, and of every inductor and SPICE diode sharing a node with the diode's `CJO` as `C`; a 10th of the shortest modal travel time of every Bergeron line, and for a line built as `N`
/// pi sections a 200th of a section's L-C period `2 pi tau / N` (its shortest mode's `tau`).
pub fn choose_step(nl: &Netlist, tran: &Tran) -> StepChoice {
    let mut need = f64::INFINITY;
    let mut reason = String::new();
    let mut take = |h: f64, why: &dyn Fn() -> String| {
        if h.is_finite() && h > 0.0 && h < need {
            need = h;
            reason = why();
        }
    };
    // resistors by node: the smallest and the largest
    let mut rmin: HashMap<&str, f64> = HashMap::new();
    let mut rmax: HashMap<&str, f64> = HashMap::new();
    // capacitances by node: capacitors, and SPICE diodes' zero-bias junction capacitance (with an
    // inductor it rings, e.g. a converter's diode and choke in discontinuous conduction; the
    // capacitance falls with reverse bias, so the ringing is at least as fast as at CJO)
    let mut caps: HashMap<&str, Vec<(Cow<str>, f64)>> = HashMap::new();
    for e in &nl.elements {
        if let ElementKind::Resistor { a, b, ohm } = &e.kind {
            for n in [a.as_str(), b.as_str()] {
                let lo = rmin.entry(n).or_insert(f64::INFINITY);
                *lo = lo.min(*ohm);
                let hi = rmax.entry(n).or_insert(0.0);
                *hi = hi.max(*ohm);
            }
        }
        if let ElementKind::Capacitor { a, b, farad, .. } = &e.kind {
            for n in [a.as_str(), b.as_str()] {
                caps.entry(n)
                    .or_default()
                    .push((Cow::Borrowed(&e.name), *farad));
            }
        }
        if let ElementKind::SpiceDiode { anode, cathode, d } = &e.kind {
            if d.cjo > 0.0 {
                let what: Cow<str> = Cow::Owned(format!("the junction capacitance of {}", e.name));
                for n in [anode.as_str(), cathode.as_str()] {
                    caps.entry(n).or_default().push((what.clone(), d.cjo));
                }
            }
        }
    }
    let node = |n: &str| n != "0";
    for e in &nl.elements {
        let name = e.name.as_str();
        match &e.kind {
            ElementKind::Vsource { wave, .. } | ElementKind::Isource { wave, .. } => {
                wave_needs(wave, name, &mut take)
            }
            ElementKind::Capacitor { a, b, farad, .. } => {
                let r = [a, b]
                    .iter()
                    .filter(|n| node(n))
                    .filter_map(|n| rmin.get(n.as_str()).copied())
                    .fold(f64::INFINITY, f64::min);
                let tau = r * farad;
                take(tau / PER_TIME_CONSTANT, &|| {
                    format!("the time constant of {name} ({tau:.3e} s)")
                });
            }
            ElementKind::Inductor { a, b, henry, .. } => {
                let r = [a, b]
                    .iter()
                    .filter(|n| node(n))
                    .filter_map(|n| rmax.get(n.as_str()).copied())
                    .fold(0.0, f64::max);
                let tau = henry / r;
                take(tau / PER_TIME_CONSTANT, &|| {
                    format!("the time constant of {name} ({tau:.3e} s)")
                });
                for n in [a, b].into_iter().filter(|n| node(n)) {
                    for (c, farad) in caps.get(n.as_str()).into_iter().flatten() {
                        let per = std::f64::consts::TAU * (henry * farad).sqrt();
                        take(per / PER_RESONANCE, &|| {
                            format!("the resonance of {name} and {c} ({:.4e} Hz)", 1.0 / per)
                        });
                    }
                }
            }
            ElementKind::Line { model, pi, .. } => line_needs(model, pi.as_ref(), name, &mut take),
            _ => {}
        }
    }
    for (name, f) in &nl.source_freqs {
        take(1.0 / (f * PER_SOURCE_PERIOD), &|| {
            format!("the {f:.4e} Hz modulated source {name}")
        });
    }
    let tstep = tran.tstep;
    if need >= tstep {
        return StepChoice {
            dt: tstep,
            every: 1,
            reason: String::new(),
            need: tstep,
            fastest: fastest_source(nl),
        };
    }
    let n = ((tstep / need).ceil() as u64).clamp(1, MAX_STEPS_PER_TSTEP);
    StepChoice {
        dt: tstep / n as f64,
        every: n,
        reason,
        need,
        fastest: fastest_source(nl),
    }
}

/// The step a line needs (its shortest mode), to `take` with its reason.
fn line_needs(
    model: &emt_core::LineModel,
    pi: Option<&crate::elab::PiSections>,
    name: &str,
    take: &mut impl FnMut(f64, &dyn Fn() -> String),
) {
    let tau = model
        .modes
        .iter()
        .map(|m| m.tau)
        .fold(f64::INFINITY, f64::min);
    match pi {
        None => take(tau / PER_TRAVEL_TIME, &|| {
            format!("the travel time of line {name} ({tau:.3e} s, its fastest mode)")
        }),
        Some(p) => {
            let per = std::f64::consts::TAU * tau / p.sections.max(1) as f64;
            take(per / PER_RESONANCE, &|| {
                format!(
                    "the section resonance of line {name} ({} pi sections, {:.4e} Hz)",
                    p.sections,
                    1.0 / per
                )
            })
        }
    }
}

/// The step a waveform needs, to `take` with its reason.
fn wave_needs(wave: &Waveform, name: &str, take: &mut impl FnMut(f64, &dyn Fn() -> String)) {
    match wave {
        Waveform::Sin { freq, .. } if *freq > 0.0 => {
            take(1.0 / (freq * PER_SOURCE_PERIOD), &|| {
                format!("the {freq:.4e} Hz source {name}")
            })
        }
        Waveform::Pulse {
            tr, tf, pw, per, ..
        } => {
            for (x, what) in [(tr, "rise"), (tf, "fall"), (pw, "width")] {
                take(x / PER_EDGE, &|| {
                    format!("the pulse {what} of {name} ({x:.3e} s)")
                });
            }
            take(per / 100.0, &|| {
                format!("the pulse period of {name} ({per:.3e} s)")
            });
        }
        Waveform::Exp { tau1, tau2, .. } => {
            for tau in [tau1, tau2] {
                take(tau / PER_TIME_CONSTANT, &|| {
                    format!("the EXP time constant of {name} ({tau:.3e} s)")
                });
            }
        }
        Waveform::Pwl { points, .. } => {
            for w in points.windows(2) {
                let seg = w[1].0 - w[0].0;
                take(seg / PER_EDGE, &|| {
                    format!(
                        "the PWL segment of {name} at {:.3e} s ({seg:.3e} s)",
                        w[0].0
                    )
                });
            }
        }
        _ => {}
    }
}
