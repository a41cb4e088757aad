//! The probes of a one-engine network compiled into one flat program (issue 24): the common
//! probe kinds (a voltage between two solved or known nodes, an R-L branch current, a merged
//! chain's inner node voltage, a grounded source's KCL current) as small operations with their
//! indices resolved, each kind in a list of its own, the rest through their [`ProbePlan`]. Evaluated
//! once per recorded step into the sink's contiguous row, with the same arithmetic in the same order as
//! [`Engine::plan_value`], so the values are the same bits. Reads the state; writes the row only.

use super::probes::{NodeRef, ProbePlan};
use super::Engine;
use crate::elements::branch::Derived;
use crate::elements::Cur;

/// One compiled probe of a kind without a loop of its own ([`Gather::other`]).
#[derive(Debug, Clone, Copy)]
enum Op {
    /// The inner node `chain[d]` of a merged chain minus `x[b]`.
    Chain(u32, u32),
    /// The KCL current of a grounded source: `-sign` times the sum of `terms[s0..s1]`.
    Known(u32, u32, f64),
    /// Any other probe: `plans[k]`.
    Plan(u32),
}

/// A merged chain's inner node whose chain current is R-L branch `k` (most chains), minus
/// `x[b]`, into column `col`.
#[derive(Debug, Clone, Copy)]
struct ChainRl {
    col: u32,
    k: u32,
    b: u32,
    d: Derived,
}

/// The compiled probes of one engine: each common kind in a list of its own (column, indices),
/// evaluated by one loop without a dispatch per probe; the others through [`Op`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Gather {
    /// `x[a] - x[b]`: (column, a, b).
    diff: Vec<(u32, u32, u32)>,
    /// `rl_i[k]`: (column, k).
    rl: Vec<(u32, u32)>,
    /// `sign * rl_i[k]`: (column, k, sign).
    rl_signed: Vec<(u32, u32, f64)>,
    /// Merged chains' inner nodes with an R-L current.
    chain_rl: Vec<ChainRl>,
    /// A grounded source's KCL current when its only term is `sg * rl_i[k]` (a source feeding
    /// one merged chain): (column, k, sg, sign).
    known_rl: Vec<(u32, u32, f64, f64)>,
    /// The same when its only term is a resistor's current `sg * g (x[a] - x[b])`: (column, a,
    /// b, g, sg, sign).
    known_res: Vec<(u32, u32, u32, f64, f64, f64)>,
    /// The other probes: (column, operation).
    other: Vec<(u32, Op)>,
    /// The inner chain nodes read by [`Op::Chain`].
    chain: Vec<Derived>,
    /// The branch currents (with their signs) summed by [`Op::Known`].
    terms: Vec<(Cur, f64)>,
    /// The plans of the probes compiled to [`Op::Plan`].
    plans: Vec<ProbePlan>,
    /// Probes pushed (the next column).
    n: u32,
}

impl Gather {
    /// Append the probe planned as `p` in `eng` (the next column).
    pub(crate) fn push(&mut self, eng: &Engine, p: ProbePlan) {
        let col = self.n;
        self.n += 1;
        match p {
            ProbePlan::Voltage(NodeRef::Index(a), NodeRef::Index(b)) => self.diff.push((col, a, b)),
            ProbePlan::Voltage(NodeRef::Derived(d), NodeRef::Index(b)) => match d.cur {
                Cur::Rl(k) => self.chain_rl.push(ChainRl { col, k, b, d }),
                _ => {
                    self.chain.push(d);
                    let dk = self.chain.len() as u32 - 1;
                    self.other.push((col, Op::Chain(dk, b)));
                }
            },
            ProbePlan::Current(Cur::Rl(k), None) => self.rl.push((col, k)),
            ProbePlan::Current(Cur::Rl(k), Some(sign)) => self.rl_signed.push((col, k, sign)),
            ProbePlan::KnownSrc(k, sign) => match eng.known.inc[k as usize][..] {
                [(Cur::Rl(j), sg)] => self.known_rl.push((col, j, sg, sign)),
                [(Cur::Res { a, b, g }, sg)] => self.known_res.push((col, a, b, g, sg, sign)),
                ref terms => {
                    let s0 = self.terms.len() as u32;
                    self.terms.extend_from_slice(terms);
                    let op = Op::Known(s0, self.terms.len() as u32, sign);
                    self.other.push((col, op));
                }
            },
            p => {
                self.plans.push(p);
                let op = Op::Plan(self.plans.len() as u32 - 1);
                self.other.push((col, op));
            }
        }
    }
}

impl Engine {
    /// The values of the compiled probes `g` at the current time point into `out` (one per probe,
    /// in the order they were pushed; each kind's loop writes its columns).
    #[inline(always)]
    pub(crate) fn gather(&self, g: &Gather, out: &mut [f64]) {
        let (x, rl_i) = (&self.cur.x[..], &self.cur.rl_i[..]);
        for p in &g.chain_rl {
            let d = &p.d;
            let (va, vb) = (x[d.a as usize], x[d.b as usize]);
            out[p.col as usize] = d.voltage(va, vb, rl_i[p.k as usize]) - x[p.b as usize];
        }
        for &(col, a, b) in &g.diff {
            out[col as usize] = x[a as usize] - x[b as usize];
        }
        for &(col, k) in &g.rl {
            out[col as usize] = rl_i[k as usize];
        }
        for &(col, k, sign) in &g.rl_signed {
            out[col as usize] = sign * rl_i[k as usize];
        }
        // the one-term sum of `Op::Known` as `Iterator::sum` forms it (from -0.0)
        for &(col, k, sg, sign) in &g.known_rl {
            out[col as usize] = -sign * (-0.0 + sg * rl_i[k as usize]);
        }
        // (`cur_value` of `Cur::Res`)
        for &(col, a, b, gr, sg, sign) in &g.known_res {
            out[col as usize] = -sign * (-0.0 + sg * (gr * (x[a as usize] - x[b as usize])));
        }
        for &(col, op) in &g.other {
            out[col as usize] = match op {
                Op::Chain(d, b) => {
                    let d = &g.chain[d as usize];
                    let (va, vb) = (x[d.a as usize], x[d.b as usize]);
                    d.voltage(va, vb, self.cur_value(d.cur)) - x[b as usize]
                }
                Op::Known(s0, s1, sign) => {
                    let terms = &g.terms[s0 as usize..s1 as usize];
                    let s: f64 = terms.iter().map(|&(c, sg)| sg * self.cur_value(c)).sum();
                    -sign * s
                }
                Op::Plan(k) => self.plan_value(&g.plans[k as usize]),
            };
        }
    }
}
