//! Incidence passes of the compile step: the history currents' incidence on the solved rows
//! (grouped by the rows' number of terms) with its right-hand-side kernel, and the branch
//! currents leaving known nodes and supernode members (for their sources' KCL currents).

use crate::elements::branch::RlBranches;
use crate::elements::capacitor::Capacitors;
use crate::elements::coupled::CoupledGroups;
use crate::elements::line::Lines;
use crate::elements::nonlinear::Nonlinear;
use crate::elements::saturable::Saturables;
use crate::elements::supernode::Member;
use crate::elements::switch::Switches;
use crate::elements::{Cur, ElemRef};

/// The history currents flowing into the solved rows, grouped by the rows' number of terms:
/// class `(k, m)` of `class` is the next `m` rows of `rows` with `k` terms each, the next `k m`
/// entries `(index into State::ih, sign)` of `terms` (+1 into the row, -1 out of it), row by row
/// in the order the stamps were made. Every row sums its terms from +0.0 in that order; the inner
/// loop runs the same number of times through a class, so it is predicted.
#[derive(Debug, Clone, Default)]
pub(crate) struct Incidence {
    /// Where the capacitors' history currents start in `State::ih` (after the R-L branches').
    pub ih_cap0: usize,
    /// Where the coupled-group ports' history currents start in `State::ih`.
    pub ih_grp0: usize,
    /// `(terms per row, rows)` per class.
    class: Vec<(u32, u32)>,
    /// The rows, class by class.
    rows: Vec<u32>,
    /// The terms, row by row.
    terms: Vec<(u32, f64)>,
    /// The rows without terms (only cleared).
    bare: Vec<u32>,
    /// Clear all `nu` rows at once (one `fill`) instead of the rows of `bare` one by one: when
    /// there are many of them (the fill's call costs about as much as clearing 8 rows).
    clear_all: bool,
}

impl Incidence {
    /// The incidence of the families' history currents on the `nu` solved rows (a supernode
    /// member's row folded to its root's), in stamping order: R-L branches, capacitors, ports.
    pub(crate) fn new(
        nu: usize,
        ng: usize,
        members: &[Member],
        (rl, caps, groups): (&RlBranches, &Capacitors, &CoupledGroups),
    ) -> Incidence {
        let ih_cap0 = rl.len();
        let ih_grp0 = rl.len() + caps.len();
        let mut row_to: Vec<u32> = (0..=ng as u32).collect();
        for o in members {
            row_to[o.node as usize] = o.root;
        }
        let mut terms: Vec<(u32, u32, f64)> = Vec::new(); // (row, index into State::ih, sign)
        let mut add = |row: u32, idx: usize, sign: f64| {
            let row = row_to[row as usize];
            if (row as usize) < nu {
                terms.push((row, idx as u32, sign));
            }
        };
        for k in 0..rl.len() {
            add(rl.a[k], k, -1.0);
            add(rl.b[k], k, 1.0);
        }
        for k in 0..caps.len() {
            add(caps.a[k], ih_cap0 + k, 1.0);
            add(caps.b[k], ih_cap0 + k, -1.0);
        }
        for k in 0..groups.ports() {
            add(groups.pa[k], ih_grp0 + k, -1.0);
            add(groups.pb[k], ih_grp0 + k, 1.0);
        }
        // stable by row: each row keeps the stamping order
        terms.sort_by_key(|t| t.0);
        let mut count = vec![0u32; nu];
        for t in &terms {
            count[t.0 as usize] += 1;
        }
        let mut start = vec![0usize; nu + 1];
        for r in 0..nu {
            start[r + 1] = start[r] + count[r] as usize;
        }
        // rows by (number of terms, row); rows without terms are only cleared
        let (mut rows, bare): (Vec<u32>, Vec<u32>) =
            (0..nu as u32).partition(|&r| count[r as usize] > 0);
        rows.sort_by_key(|&r| (count[r as usize], r));
        let mut inc = Incidence {
            ih_cap0,
            ih_grp0,
            clear_all: bare.len() > 8 + nu / 12,
            bare,
            ..Incidence::default()
        };
        for &r in &rows {
            let k = count[r as usize];
            match inc.class.last_mut() {
                Some((kk, m)) if *kk == k => *m += 1,
                _ => inc.class.push((k, 1)),
            }
            inc.rows.push(r);
            let (s0, s1) = (start[r as usize], start[r as usize + 1]);
            inc.terms.extend(terms[s0..s1].iter().map(|t| (t.1, t.2)));
        }
        inc
    }

    /// The history currents `ihs` into the rows `inj[..nu]`: every row from +0.0, its terms in
    /// the stamping order (rows without terms are cleared; each of the others is written once, so
    /// they need no clearing first: the same values either way).
    #[inline(always)]
    pub(crate) fn inject(&self, ihs: &[f64], inj: &mut [f64], nu: usize) {
        let inj = &mut inj[..nu];
        if self.clear_all {
            inj.fill(0.0);
        } else {
            for &r in &self.bare {
                inj[r as usize] = 0.0;
            }
        }
        let (mut rows, mut terms) = (&self.rows[..], &self.terms[..]);
        for &(k, m) in &self.class {
            let (k, m) = (k as usize, m as usize);
            let (class_rows, rest_rows) = rows.split_at(m);
            let (class_terms, rest_terms) = terms.split_at(k * m);
            for (&r, row_terms) in class_rows.iter().zip(class_terms.chunks_exact(k)) {
                let mut acc = 0.0;
                for &(i, sg) in row_terms {
                    acc += sg * ihs[i as usize];
                }
                inj[r as usize] = acc;
            }
            (rows, terms) = (rest_rows, rest_terms);
        }
    }
}

/// The families' data the current incidence is read from.
pub(crate) struct Families<'a> {
    /// R-L branches.
    pub rl: &'a RlBranches,
    /// Capacitors.
    pub caps: &'a Capacitors,
    /// Coupled groups.
    pub groups: &'a CoupledGroups,
    /// Switching devices.
    pub switches: &'a Switches,
    /// Lines.
    pub lines: &'a Lines,
    /// Nonlinear devices.
    pub nl: &'a Nonlinear,
    /// Saturable inductors.
    pub sat: &'a Saturables,
}

/// The terminals (MNA indices) of the branch currents of `elem` in element order (`src_nodes`
/// gives a source element's terminals): `add(node, cur, sign)` receives each current at each of
/// its terminals, +1 at a (leaving), -1 at b.
pub(crate) fn for_each_terminal(
    elem: &[ElemRef],
    f: &Families<'_>,
    src_nodes: impl Fn(usize) -> (u32, u32),
    mut add: impl FnMut(u32, Cur, f64),
) {
    let (rl, caps, groups, sw) = (f.rl, f.caps, f.groups, f.switches);
    for (ei, er) in elem.iter().enumerate() {
        match er {
            ElemRef::Cur(cu) => {
                let (a, b) = match *cu {
                    Cur::Res { a, b, .. } => (a, b),
                    Cur::Rl(k) => (rl.a[k as usize], rl.b[k as usize]),
                    Cur::Cap(k) => (caps.a[k as usize], caps.b[k as usize]),
                    Cur::Grp(k) => (groups.pa[k as usize], groups.pb[k as usize]),
                    Cur::Mna(_) | Cur::Isrc { .. } => src_nodes(ei),
                    Cur::Sw(k) => (sw.a[k as usize], sw.b[k as usize]),
                    Cur::Line(k) => (f.lines.a[k as usize], f.lines.b[k as usize]),
                    Cur::Nl(k) => (f.nl.a[k as usize], f.nl.b[k as usize]),
                    Cur::Sat(k) => (f.sat.a[k as usize], f.sat.b[k as usize]),
                };
                add(a, *cu, 1.0);
                add(b, *cu, -1.0);
            }
            ElemRef::Switch(k) | ElemRef::Igbt { sw: k, .. } => {
                add(sw.a[*k as usize], Cur::Sw(*k), 1.0);
                add(sw.b[*k as usize], Cur::Sw(*k), -1.0);
                if let ElemRef::Igbt { d, .. } = er {
                    add(sw.a[*d as usize], Cur::Sw(*d), 1.0);
                    add(sw.b[*d as usize], Cur::Sw(*d), -1.0);
                }
            }
            ElemRef::Transformer {
                w1,
                rm,
                grp_off,
                m: mm,
                series,
            } => {
                if *series {
                    if let Cur::Res { a, b, .. } = w1 {
                        add(*a, *w1, 1.0);
                        add(*b, *w1, -1.0);
                    } else if let Cur::Rl(k) = w1 {
                        add(rl.a[*k as usize], *w1, 1.0);
                        add(rl.b[*k as usize], *w1, -1.0);
                    }
                }
                if let Some(r @ Cur::Res { a, b, .. }) = rm {
                    add(*a, *r, 1.0);
                    add(*b, *r, -1.0);
                }
                for p in 0..*mm {
                    let k = grp_off + p;
                    add(groups.pa[k as usize], Cur::Grp(k), 1.0);
                    add(groups.pb[k as usize], Cur::Grp(k), -1.0);
                }
            }
            ElemRef::Controlled { a, b, cur, gain } => {
                add(*a, *cur, *gain);
                add(*b, *cur, -gain);
            }
            ElemRef::Group { grp_off, m } => {
                for k in *grp_off..grp_off + m {
                    add(groups.pa[k as usize], Cur::Grp(k), 1.0);
                    add(groups.pb[k as usize], Cur::Grp(k), -1.0);
                }
            }
            ElemRef::Line { port0, ports } => {
                for k in *port0..port0 + ports {
                    add(f.lines.a[k as usize], Cur::Line(k), 1.0);
                    add(f.lines.b[k as usize], Cur::Line(k), -1.0);
                }
            }
            _ => {}
        }
    }
}
