//! Line lowering: a Bergeron line to one `emt-core` line with its terminal currents, or a
//! `model=pi` line to its nominal pi-section cascade (per section: coupled series R-L branches,
//! half the shunt capacitance at each side, as capacitors to ground and between conductors).

use super::element::Lowering;
use crate::elab::{line_parts, ElementKind, PiSections};
use emt_core::{CoreError, NodeId};

impl Lowering {
    /// Add line `name` (`kind` is an `ElementKind::Line`).
    pub(super) fn line(&mut self, name: &str, kind: &ElementKind) -> Result<(), CoreError> {
        let ElementKind::Line {
            ends,
            refs,
            model,
            pi,
        } = kind
        else {
            return Ok(());
        };
        if let Some(p) = pi {
            return self.pi_sections(name, ends, p);
        }
        let e1: Vec<NodeId> = ends[0].iter().map(|n| self.c.node(n)).collect();
        let e2: Vec<NodeId> = ends[1].iter().map(|n| self.c.node(n)).collect();
        let (r1, r2) = (self.c.node(&refs[0]), self.c.node(&refs[1]));
        let id = self.c.add_line(name, (&e1, r1), (&e2, r2), model.clone())?;
        self.currents.insert(name.into(), (id, Some(0)));
        for (k, part) in line_parts(e1.len()).into_iter().enumerate() {
            self.currents
                .insert(format!("{name}.{part}"), (id, Some(k)));
        }
        Ok(())
    }

    /// The pi-section cascade of `p` from `ends[0]` to `ends[1]` (references: ground). Section
    /// `k` is `name.z<k>` (its series branches, probe `i(name.z<k>)`), its inner nodes
    /// `name.n<k>.<conductor>`.
    fn pi_sections(
        &mut self,
        name: &str,
        ends: &[Vec<String>; 2],
        p: &PiSections,
    ) -> Result<(), CoreError> {
        let n = ends[0].len();
        let ns = p.sections as usize;
        let dl = p.length / ns as f64;
        let scale = |m: &[f64]| -> Vec<f64> { m.iter().map(|x| x * dl).collect() };
        let (r, l, c) = (scale(&p.r), scale(&p.l), scale(&p.c));
        // the node columns: end 1, the inner nodes, end 2
        let mut cols: Vec<Vec<NodeId>> = Vec::with_capacity(ns + 1);
        cols.push(ends[0].iter().map(|x| self.c.node(x)).collect());
        for k in 1..ns {
            let col = (0..n)
                .map(|j| {
                    let nm = if n == 1 {
                        format!("{name}.n{k}")
                    } else {
                        format!("{name}.n{k}.{}", j + 1)
                    };
                    self.c.node(&nm)
                })
                .collect();
            cols.push(col);
        }
        cols.push(ends[1].iter().map(|x| self.c.node(x)).collect());
        for k in 0..ns {
            let zname = format!("{name}.z{}", k + 1);
            let id = self
                .c
                .add_coupled_rl(&zname, (&cols[k], &cols[k + 1]), &r, &l)?;
            self.currents.insert(zname, (id, None));
            if k == 0 {
                self.currents.insert(name.into(), (id, None));
            }
        }
        // shunt capacitance: half a section's at each end, a whole one at each inner column
        for (k, col) in cols.iter().enumerate() {
            let w = if k == 0 || k == ns { 0.5 } else { 1.0 };
            for j in 0..n {
                let to_ground: f64 = (0..n).map(|q| c[j * n + q]).sum::<f64>() * w;
                if to_ground > 0.0 {
                    let cname = format!("{name}.c{k}.{}", j + 1);
                    self.c
                        .add_capacitor(&cname, col[j], NodeId::GROUND, to_ground, None)?;
                }
                for q in j + 1..n {
                    let between = -c[j * n + q] * w;
                    if between > 0.0 {
                        let cname = format!("{name}.c{k}.{}{}", j + 1, q + 1);
                        self.c
                            .add_capacitor(&cname, col[j], col[q], between, None)?;
                    }
                }
            }
        }
        Ok(())
    }
}
