//! The builder methods of the nonlinear devices (SPICE diode, surge arrester), validated as they
//! are added.

use super::{check_nonneg, check_pos, Circuit, ElementKind};
use crate::{ArresterLaw, BehavLaw, CoreError, ElementId, NlDevice, NodeId, SpiceDiode};

impl Circuit {
    /// A SPICE diode from `anode` to `cathode` (its current positive from anode to cathode),
    /// solved by the Newton iteration of the step. A series resistance `d.rs > 0` becomes a
    /// resistor `<name>#rs` from the anode to an internal node `<name>#rs`, and the junction runs
    /// from there; the returned element is the junction (its current is the diode's, with the
    /// current of its charge when `d.has_charge()`).
    pub fn add_spice_diode(
        &mut self,
        name: &str,
        anode: NodeId,
        cathode: NodeId,
        d: SpiceDiode,
    ) -> Result<ElementId, CoreError> {
        self.check_node(anode)?;
        self.check_node(cathode)?;
        check_pos(name, "saturation current IS", d.is)?;
        check_pos(name, "emission coefficient N", d.n)?;
        check_pos(name, "breakdown emission coefficient NBV", d.nbv)?;
        check_pos(name, "breakdown current IBV", d.ibv)?;
        check_pos(name, "thermal voltage kT/q", d.vt)?;
        if let Some(bv) = d.bv {
            check_pos(name, "breakdown voltage BV", bv)?;
        }
        if !(d.rs.is_finite() && d.rs >= 0.0) {
            return Err(CoreError::InvalidValue {
                element: name.to_string(),
                what: "series resistance RS",
                value: d.rs,
            });
        }
        check_nonneg(name, "junction capacitance CJO", d.cjo)?;
        check_nonneg(name, "transit time TT", d.tt)?;
        check_pos(name, "junction potential VJ", d.vj)?;
        if let Some(sw) = d.sw {
            check_nonneg(name, "sidewall saturation current ISW", sw.is)?;
            check_nonneg(name, "sidewall capacitance CJSW", sw.cj)?;
            check_pos(name, "sidewall junction potential PHP", sw.vj)?;
            if let Some(ns) = sw.ns {
                check_pos(name, "sidewall emission coefficient NS", ns)?;
            }
        }
        let sw = d.sw.map_or([0.0; 2], |s| [s.m, s.fc]);
        for (what, v) in [
            ("grading coefficient M", d.m),
            ("coefficient FC", d.fc),
            ("sidewall grading coefficient MJSW", sw[0]),
            ("sidewall coefficient FCS", sw[1]),
        ] {
            // ngspice limits them to 0.9 and 0.95; at 1 the charge is infinite
            if !(0.0..1.0).contains(&v) {
                return Err(CoreError::InvalidValue {
                    element: name.to_string(),
                    what,
                    value: v,
                });
            }
        }
        let a = if d.rs > 0.0 {
            let inner = format!("{name}#rs");
            if self.find_node(&inner).is_some() {
                return Err(CoreError::DuplicateName { name: inner });
            }
            let n = self.node(&inner);
            self.add_resistor(&inner, anode, n, d.rs)?;
            n
        } else {
            anode
        };
        self.push(
            name,
            ElementKind::Nonlinear {
                a,
                b: cathode,
                dev: NlDevice::Junction(d),
            },
        )
    }

    /// A surge arrester (metal-oxide varistor) between `a` and `b` with V-I law `law`, solved by
    /// the Newton iteration of the step; its absorbed energy is [`crate::Probe::Energy`].
    pub fn add_arrester(
        &mut self,
        name: &str,
        (a, b): (NodeId, NodeId),
        law: ArresterLaw,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        match &law {
            ArresterLaw::Power { vref, iref, alpha } => {
                check_pos(name, "vref", *vref)?;
                check_pos(name, "iref", *iref)?;
                check_pos(name, "alpha", *alpha)?;
            }
            ArresterLaw::Table(pts) => {
                let bad = |value: f64| CoreError::InvalidValue {
                    element: name.to_string(),
                    what: "V-I table (two or more points, v and i positive and increasing)",
                    value,
                };
                if pts.len() < 2 {
                    return Err(bad(pts.len() as f64));
                }
                for (k, &(v, i)) in pts.iter().enumerate() {
                    check_pos(name, "table voltage", v)?;
                    check_pos(name, "table current", i)?;
                    if k > 0 && (v <= pts[k - 1].0 || i <= pts[k - 1].1) {
                        return Err(bad(v));
                    }
                }
            }
        }
        self.push(
            name,
            ElementKind::Nonlinear {
                a,
                b,
                dev: NlDevice::Arrester(law),
            },
        )
    }
}

impl Circuit {
    /// A behavioural current source from `a` to `b` (SPICE `B ... I={expr}`: its current flows
    /// from `a` through it to `b`) with law `law` (input 0 of its expression the time, input `k`
    /// the voltage of `law.sense[k - 1]`), solved by the Newton iteration of the step with its
    /// partial derivatives over the sensed voltages.
    pub fn add_behavioural_current(
        &mut self,
        name: &str,
        (a, b): (NodeId, NodeId),
        law: BehavLaw,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        self.check_behav_law(name, &law)?;
        self.push(
            name,
            ElementKind::Nonlinear {
                a,
                b,
                dev: NlDevice::Behavioural(law),
            },
        )
    }
}

impl Circuit {
    /// A behavioural voltage source from `a` to `b` (SPICE `B ... V={expr}`: `v(a) - v(b)` is the
    /// expression; its current, the returned element's, flows from `a` through it to `b`) with
    /// law `law` (inputs as in [`Circuit::add_behavioural_current`]). It is the exact composite
    /// of three elements: the expression as a behavioural current into an internal node
    /// `<name>#v` through a 1 ohm resistor `<name>#r` to ground (so `v(<name>#v)` is the
    /// expression's value, solved by the Newton iteration with its partial derivatives), and a
    /// unit-gain VCVS `<name>` from `a` to `b` controlled by that node, whose branch current is
    /// an MNA unknown. The behavioural current is `<name>#b`.
    pub fn add_behavioural_voltage(
        &mut self,
        name: &str,
        (a, b): (NodeId, NodeId),
        law: BehavLaw,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        self.check_behav_law(name, &law)?;
        let inner = format!("{name}#v");
        if self.find_node(&inner).is_some() {
            return Err(CoreError::DuplicateName { name: inner });
        }
        let x = self.node(&inner);
        self.add_resistor(&format!("{name}#r"), x, NodeId::GROUND, 1.0)?;
        self.add_behavioural_current(&format!("{name}#b"), (NodeId::GROUND, x), law)?;
        self.add_controlled_source(
            name,
            (a, b),
            crate::Controlled::Vcvs {
                cp: x,
                cn: NodeId::GROUND,
            },
            1.0,
        )
    }
}

impl Circuit {
    /// The sensed nodes of `law` exist and its expression reads time and one input per pair.
    fn check_behav_law(&self, name: &str, law: &BehavLaw) -> Result<(), CoreError> {
        for &(p, q) in &law.sense {
            self.check_node(p)?;
            self.check_node(q)?;
        }
        if law.expr.inputs() != law.sense.len() + 1 {
            return Err(CoreError::InvalidValue {
                element: name.to_string(),
                what: "behavioural expression inputs (time and one per sensed voltage)",
                value: law.expr.inputs() as f64,
            });
        }
        Ok(())
    }
}
