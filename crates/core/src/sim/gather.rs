//! The probes of a one-engine network compiled into one flat program (issue 24): the common
//! probe kinds (a voltage between two solved or known nodes, an R-L branch current, a merged
//! chain's inner node voltage, a grounded source's KCL current) as small operations with their
//! indices resolved, the rest through their [`ProbePlan`]. Evaluated once per recorded step into
//! the sink's contiguous row, with the same arithmetic in the same order as
//! [`Engine::plan_value`], so the values are the same bits. Reads the state; writes the row only.

use super::probes::{NodeRef, ProbePlan};
use super::Engine;
use crate::elements::branch::Derived;
use crate::elements::Cur;

/// One compiled probe.
#[derive(Debug, Clone, Copy)]
enum Op {
    /// `x[a] - x[b]`.
    Diff(u32, u32),
    /// `rl_i[k]`.
    Rl(u32),
    /// `sign * rl_i[k]`.
    RlSigned(u32, f64),
    /// The inner node `chain[d]` of a merged chain minus `x[b]`.
    Chain(u32, u32),
    /// The same for a chain whose current is R-L branch `k` (most chains).
    ChainRl(u32, u32, u32),
    /// The KCL current of a grounded source: `-sign` times the sum of `terms[s0..s1]`.
    Known(u32, u32, f64),
    /// The same when its only term is `sg * rl_i[k]` (a source feeding one merged chain).
    KnownRl(u32, f64, f64),
    /// The same when its only term is a resistor's current `sg * g (x[a] - x[b])`.
    KnownRes(u32, u32, f64, f64, f64),
    /// Any other probe: `plans[k]`.
    Plan(u32),
}

/// The compiled probes of one engine, in column order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Gather {
    /// One operation per probe.
    ops: Vec<Op>,
    /// The inner chain nodes read by [`Op::Chain`].
    chain: Vec<Derived>,
    /// The branch currents (with their signs) summed by [`Op::Known`].
    terms: Vec<(Cur, f64)>,
    /// The plans of the probes compiled to [`Op::Plan`].
    plans: Vec<ProbePlan>,
}

impl Gather {
    /// Append the probe planned as `p` in `eng`.
    pub(crate) fn push(&mut self, eng: &Engine, p: ProbePlan) {
        let op = match p {
            ProbePlan::Voltage(NodeRef::Index(a), NodeRef::Index(b)) => Op::Diff(a, b),
            ProbePlan::Voltage(NodeRef::Derived(d), NodeRef::Index(b)) => {
                self.chain.push(d);
                let dk = self.chain.len() as u32 - 1;
                match d.cur {
                    Cur::Rl(k) => Op::ChainRl(dk, k, b),
                    _ => Op::Chain(dk, b),
                }
            }
            ProbePlan::Current(Cur::Rl(k), None) => Op::Rl(k),
            ProbePlan::Current(Cur::Rl(k), Some(sign)) => Op::RlSigned(k, sign),
            ProbePlan::KnownSrc(k, sign) => match eng.known.inc[k as usize][..] {
                [(Cur::Rl(j), sg)] => Op::KnownRl(j, sg, sign),
                [(Cur::Res { a, b, g }, sg)] => Op::KnownRes(a, b, g, sg, sign),
                ref terms => {
                    let s0 = self.terms.len() as u32;
                    self.terms.extend_from_slice(terms);
                    Op::Known(s0, self.terms.len() as u32, sign)
                }
            },
            p => {
                self.plans.push(p);
                Op::Plan(self.plans.len() as u32 - 1)
            }
        };
        self.ops.push(op);
    }
}

impl Engine {
    /// The values of the compiled probes `g` at the current time point into `out` (one per probe).
    #[inline]
    pub(crate) fn gather(&self, g: &Gather, out: &mut [f64]) {
        let (x, rl_i) = (&self.cur.x[..], &self.cur.rl_i[..]);
        for (v, op) in out.iter_mut().zip(&g.ops) {
            *v = match *op {
                Op::Diff(a, b) => x[a as usize] - x[b as usize],
                Op::Rl(k) => rl_i[k as usize],
                Op::RlSigned(k, sign) => sign * rl_i[k as usize],
                Op::Chain(d, b) => {
                    let d = &g.chain[d as usize];
                    let (va, vb) = (x[d.a as usize], x[d.b as usize]);
                    d.voltage(va, vb, self.cur_value(d.cur)) - x[b as usize]
                }
                Op::ChainRl(d, k, b) => {
                    let d = &g.chain[d as usize];
                    let (va, vb) = (x[d.a as usize], x[d.b as usize]);
                    d.voltage(va, vb, rl_i[k as usize]) - x[b as usize]
                }
                // the one-term sum of `Op::Known` as `Iterator::sum` forms it (from -0.0)
                Op::KnownRl(k, sg, sign) => -sign * (-0.0 + sg * rl_i[k as usize]),
                // (`cur_value` of `Cur::Res`)
                Op::KnownRes(a, b, g, sg, sign) => {
                    -sign * (-0.0 + sg * (g * (x[a as usize] - x[b as usize])))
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
