//! The builder methods of the multi-terminal elements: controlled sources, coupled series R-L
//! branches and distributed-parameter lines, validated as they are added.

use super::{check_finite, check_nonneg, check_pos, Circuit, Element, ElementKind};
use crate::{Controlled, CoreError, ElementId, LineModel, NodeId};

impl Circuit {
    /// A current-controlled switch (SPICE W) between `a` and `b`: on when the current of the
    /// independent voltage source `vsrc` exceeds `m.vt + m.vh`, off below `m.vt - m.vh` (the model's
    /// thresholds read in amperes); `vsrc` is then solved as an MNA branch.
    pub fn add_current_switch(
        &mut self,
        name: &str,
        (a, b): (NodeId, NodeId),
        vsrc: ElementId,
        m: crate::VSwitchModel,
        initially_on: bool,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        super::check_switch(name, m.ron, m.roff)?;
        check_finite(name, "threshold current", m.vt)?;
        check_nonneg(name, "hysteresis current", m.vh)?;
        self.controlling_source(name, vsrc)?;
        self.push(
            name,
            ElementKind::CurrentSwitch {
                a,
                b,
                vsrc,
                m,
                initially_on,
            },
        )
    }

    /// `Ok` when `vsrc` is an independent voltage source of this circuit (the control of F, H, W).
    fn controlling_source(&self, name: &str, vsrc: ElementId) -> Result<(), CoreError> {
        match self.elements.get(vsrc.index()) {
            Some(Element {
                kind: ElementKind::VoltageSource { .. },
                ..
            }) => Ok(()),
            Some(e) => Err(CoreError::WrongElement {
                element: name.to_string(),
                reason: format!(
                    "its controlling element `{}` is not an independent voltage source",
                    e.name
                ),
            }),
            None => Err(CoreError::UnknownId {
                what: "element",
                index: vsrc.index(),
            }),
        }
    }

    /// A linear controlled source (SPICE E, F, G, H) from `pos` to `neg` (`by` says which, with
    /// its control), `gain` finite. The controlling source of F and H must be an independent
    /// voltage source of this circuit; it is then solved as an MNA branch (its current an unknown).
    pub fn add_controlled_source(
        &mut self,
        name: &str,
        (pos, neg): (NodeId, NodeId),
        by: Controlled,
        gain: f64,
    ) -> Result<ElementId, CoreError> {
        self.check_node(pos)?;
        self.check_node(neg)?;
        check_finite(name, "gain", gain)?;
        match by {
            Controlled::Vcvs { cp, cn } | Controlled::Vccs { cp, cn } => {
                self.check_node(cp)?;
                self.check_node(cn)?;
            }
            Controlled::Cccs { vsrc } | Controlled::Ccvs { vsrc } => {
                self.controlling_source(name, vsrc)?;
            }
        }
        self.push(name, ElementKind::Controlled { pos, neg, by, gain })
    }

    /// `m` coupled series R-L branches `a[k] -> b[k]` with full symmetric `m x m` resistance
    /// and inductance matrices (ohm, H; row-major): `L` positive definite, `R` with non-negative
    /// diagonal. Its current is branch 1's; `Probe::WindingCurrent(e, k)` gives branch `k + 1`'s.
    pub fn add_coupled_rl(
        &mut self,
        name: &str,
        (a, b): (&[NodeId], &[NodeId]),
        r: &[f64],
        l: &[f64],
    ) -> Result<ElementId, CoreError> {
        let m = a.len();
        let wrong = |reason: String| CoreError::WrongElement {
            element: name.to_string(),
            reason,
        };
        if m == 0 || b.len() != m || r.len() != m * m || l.len() != m * m {
            return Err(wrong(format!(
                "{m} coupled branches need {m} end nodes and {m} x {m} R and L matrices"
            )));
        }
        for &nd in a.iter().chain(b) {
            self.check_node(nd)?;
        }
        for (j, k) in (0..m).flat_map(|j| (0..m).map(move |k| (j, k))) {
            check_finite(name, "resistance matrix entry", r[j * m + k])?;
            check_finite(name, "inductance matrix entry", l[j * m + k])?;
            if r[j * m + k] != r[k * m + j] || l[j * m + k] != l[k * m + j] {
                return Err(wrong("the R and L matrices must be symmetric".into()));
            }
        }
        for j in 0..m {
            check_nonneg(name, "resistance", r[j * m + j])?;
        }
        // Cholesky: L positive definite
        let mut ch = l.to_vec();
        for j in 0..m {
            for k in 0..j {
                ch[j * m + j] -= ch[j * m + k] * ch[j * m + k];
            }
            if ch[j * m + j].is_nan() || ch[j * m + j] <= 0.0 {
                return Err(wrong(
                    "the inductance matrix is not positive definite".into(),
                ));
            }
            ch[j * m + j] = ch[j * m + j].sqrt();
            for i in j + 1..m {
                for k in 0..j {
                    ch[i * m + j] -= ch[i * m + k] * ch[j * m + k];
                }
                ch[i * m + j] /= ch[j * m + j];
            }
        }
        self.push(
            name,
            ElementKind::CoupledRl {
                a: a.to_vec(),
                b: b.to_vec(),
                r: r.to_vec(),
                l: l.to_vec(),
            },
        )
    }

    /// Distributed-parameter line (Bergeron model, [`LineModel`]): conductor k runs from
    /// `end1[k]` to `end2[k]`, each end's voltages taken against its reference node (`ref1`,
    /// `ref2`: ground for an overhead line, a SPICE `T` line's second and fourth nodes). Every
    /// mode needs `zc > 0`, `tau > 0`, `r >= 0` (finite), the transformation must be invertible,
    /// and no conductor may be its end's reference (a shorted port). The travel times are checked
    /// against the time step when the simulation is built (at least one step).
    pub fn add_line(
        &mut self,
        name: &str,
        (end1, ref1): (&[NodeId], NodeId),
        (end2, ref2): (&[NodeId], NodeId),
        model: LineModel,
    ) -> Result<ElementId, CoreError> {
        let n = model.conductors();
        let wrong = |reason: String| CoreError::WrongElement {
            element: name.to_string(),
            reason,
        };
        if n == 0 || end1.len() != n || end2.len() != n || model.ti.len() != n * n {
            return Err(wrong(format!(
                "a line of {n} modes needs {n} conductors at each end and a {n} x {n} \
                 transformation, got {} and {} conductors and {} entries",
                end1.len(),
                end2.len(),
                model.ti.len()
            )));
        }
        for &nd in end1.iter().chain(end2).chain([&ref1, &ref2]) {
            self.check_node(nd)?;
        }
        for m in &model.modes {
            check_pos(name, "surge impedance", m.zc)?;
            check_pos(name, "travel time", m.tau)?;
            check_nonneg(name, "series resistance", m.r)?;
        }
        for &t in &model.ti {
            check_finite(name, "transformation entry", t)?;
        }
        if crate::sim::dense::invert(n, &model.ti).is_none() {
            return Err(wrong("the modal transformation matrix is singular".into()));
        }
        for (e, (nodes, r)) in [(end1, ref1), (end2, ref2)].into_iter().enumerate() {
            if let Some(k) = nodes.iter().position(|&nd| nd == r) {
                return Err(wrong(format!(
                    "end {} is shorted: its conductor {} is its reference node `{}`",
                    e + 1,
                    k + 1,
                    self.node_names[r.index()]
                )));
            }
        }
        self.push(
            name,
            ElementKind::Line {
                ends: [end1.to_vec(), end2.to_vec()],
                refs: [ref1, ref2],
                model,
            },
        )
    }
}
