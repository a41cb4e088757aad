//! Coupled inductor groups and transformer windings: groups of magnetically coupled ports with
//! dense m x m companion matrices, struct-of-arrays over all groups; their compile step (group
//! specs, matrix inversion, stamps), history and update kernels. Knows nothing of switches or sources.

use std::collections::HashMap;

use super::branch::RlBranches;
use super::{Cur, ElemRef};
use crate::circuit::ElementKind;
use crate::sim::compile::stamps::Stamper;
use crate::sim::dense::{invert, matmul, Uf};
use crate::{Circuit, CoreError, NodeId, Winding};

/// All coupled groups, struct-of-arrays: group `g` has `m[g]` ports from `off[g]` in the port
/// arrays and its m x m matrices (row-major) from `moff[g]` in the matrix arrays. Port `p`:
/// `i = ih + Y v` with the history current `ih = Y v + Y Kt i` (trapezoidal) or `Y Lh i`
/// (backward Euler at half a step).
#[derive(Debug, Clone, Default)]
pub(crate) struct CoupledGroups {
    /// Ports per group.
    pub m: Vec<u32>,
    /// First port of each group in `pa`, `pb`.
    pub off: Vec<u32>,
    /// First matrix entry of each group in `y`, `ykt`, `ylh`.
    pub moff: Vec<u32>,
    /// Port terminal a (MNA index), per port.
    pub pa: Vec<u32>,
    /// Port terminal b (MNA index), per port.
    pub pb: Vec<u32>,
    /// Companion admittance matrices `(R + 2L/dt)^-1`, S.
    pub y: Vec<f64>,
    /// `Y (2L/dt - R)` (dimensionless).
    pub ykt: Vec<f64>,
    /// `Y 2L/dt` (dimensionless).
    pub ylh: Vec<f64>,
    /// Initial port currents, A (compile only).
    pub ic: Vec<f64>,
    /// Scratch for the port voltages and currents of groups of more than three ports (two halves
    /// of `pa.len()`, indexed like the ports).
    pub v: Vec<f64>,
}

/// A coupled group before compilation: ports, inductance matrix, series resistances.
pub(crate) struct GroupSpec {
    /// Port terminals a (MNA indices).
    pa: Vec<u32>,
    /// Port terminals b (MNA indices).
    pb: Vec<u32>,
    /// Inductance matrix, H, row-major m x m.
    l: Vec<f64>,
    /// Series resistance per port, ohm.
    r: Vec<f64>,
    /// Mutual resistances (the full m x m matrix, row-major, of which the off-diagonal entries
    /// are used), when there are any.
    r_mutual: Option<Vec<f64>>,
    /// Initial port currents, A.
    ic: Vec<f64>,
    /// Name of the element named in errors.
    name: String,
}

/// The coupled groups' kernels for a group of `m` ports, always inlined: called from `by_ports!`
/// with `m` a literal and stack arrays for the scratch (2 and 3 ports: the transformers), the
/// compiler unrolls them and keeps the scratch in registers. Each sum runs from left to right; `y`,
/// `ykt`, `ylh` are the group's m x m matrices, row-major.
mod group {
    /// The update phase: the port voltages `v` at `x`, the port currents after the step
    /// `i[p] = ih[p] + sum_q y[p][q] v[q]`, and their trapezoidal history currents for the next
    /// step (see [`trap`]). `v` and `iv` are scratch of at least `m` values.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn update(
        m: usize,
        (x, pa, pb): (&[f64], &[u32], &[u32]),
        (y, ykt): (&[f64], &[f64]),
        ih: &[f64],
        mut v: impl AsMut<[f64]>,
        mut iv: impl AsMut<[f64]>,
        i_out: &mut [f64],
        ih_out: &mut [f64],
    ) {
        let (v, iv) = (&mut v.as_mut()[..m], &mut iv.as_mut()[..m]);
        voltages(m, x, pa, pb, v);
        let (y, ih) = (&y[..m * m], &ih[..m]);
        for p in 0..m {
            let mut s = ih[p];
            for q in 0..m {
                s += y[p * m + q] * v[q];
            }
            iv[p] = s;
        }
        trap(m, y, ykt, v, iv, ih_out);
        i_out[..m].copy_from_slice(iv);
    }

    /// The trapezoidal history currents of the state with node voltages `x` and port currents `i`
    /// (see [`trap`]); `v` is scratch of at least `m` values.
    #[inline(always)]
    pub(super) fn history(
        m: usize,
        (x, pa, pb): (&[f64], &[u32], &[u32]),
        (y, ykt): (&[f64], &[f64]),
        i: &[f64],
        mut v: impl AsMut<[f64]>,
        ih_out: &mut [f64],
    ) {
        let v = &mut v.as_mut()[..m];
        voltages(m, x, pa, pb, v);
        trap(m, y, ykt, v, i, ih_out);
    }

    /// `v[q] = x[pa[q]] - x[pb[q]]`.
    #[inline(always)]
    fn voltages(m: usize, x: &[f64], pa: &[u32], pb: &[u32], v: &mut [f64]) {
        let (pa, pb, v) = (&pa[..m], &pb[..m], &mut v[..m]);
        for q in 0..m {
            v[q] = x[pa[q] as usize] - x[pb[q] as usize];
        }
    }

    /// The trapezoidal history currents, `ih[p] = sum_q y[p][q] v[q] + ykt[p][q] i[q]` from +0.0.
    #[inline(always)]
    fn trap(m: usize, y: &[f64], ykt: &[f64], v: &[f64], i: &[f64], ih: &mut [f64]) {
        let (y, ykt, v, i, ih) = (&y[..m * m], &ykt[..m * m], &v[..m], &i[..m], &mut ih[..m]);
        for p in 0..m {
            let mut s = 0.0;
            for q in 0..m {
                s += y[p * m + q] * v[q] + ykt[p * m + q] * i[q];
            }
            ih[p] = s;
        }
    }

    /// The backward-Euler (half-step) history currents, `ih[p] = sum_q ylh[p][q] i[q]` from +0.0.
    #[inline(always)]
    pub(super) fn be(m: usize, ylh: &[f64], i: &[f64], ih: &mut [f64]) {
        let (ylh, i, ih) = (&ylh[..m * m], &i[..m], &mut ih[..m]);
        for p in 0..m {
            let mut s = 0.0;
            for q in 0..m {
                s += ylh[p * m + q] * i[q];
            }
            ih[p] = s;
        }
    }
}

/// Run `$body` with `$k` bound to the number of ports `$m` and `$a`, `$b` to scratch of that size:
/// literals and stack arrays for two and three ports (so that the inlined kernels are unrolled),
/// else `$m` and the slices `$va`, `$vb`.
macro_rules! by_ports {
    ($m:expr, $va:expr, $vb:expr, |$k:ident, $a:ident, $b:ident| $body:expr) => {
        match $m {
            2 => {
                let ($k, $a, $b) = (2, [0.0f64; 2], [0.0f64; 2]);
                $body
            }
            3 => {
                let ($k, $a, $b) = (3, [0.0f64; 3], [0.0f64; 3]);
                $body
            }
            m => {
                let ($k, $a, $b) = (m, $va, $vb);
                $body
            }
        }
    };
}

impl CoupledGroups {
    /// Total number of ports.
    pub(crate) fn ports(&self) -> usize {
        self.pa.len()
    }

    /// The history currents of the present state (node voltages `x`, port currents `i`) into
    /// `ih`: trapezoidal (`trap`) or backward Euler at half a step.
    #[inline]
    pub(crate) fn history(&mut self, x: &[f64], grp_i: &[f64], grp_ih: &mut [f64], trap: bool) {
        for gi in 0..self.m.len() {
            let mm = self.m[gi] as usize;
            let off = self.off[gi] as usize;
            let mo = self.moff[gi] as usize;
            let v = &mut self.v[off..off + mm];
            let (i, ih) = (&grp_i[off..], &mut grp_ih[off..]);
            if trap {
                let (y, ykt) = (&self.y[mo..], &self.ykt[mo..]);
                let (pa, pb) = (&self.pa[off..], &self.pb[off..]);
                by_ports!(mm, &mut *v, (), |m, v, _b| group::history(
                    m,
                    (x, pa, pb),
                    (y, ykt),
                    i,
                    v,
                    ih
                ));
            } else {
                let ylh = &self.ylh[mo..];
                by_ports!(mm, (), (), |m, _a, _b| group::be(m, ylh, i, ih));
            }
        }
    }

    /// The update phase: port currents after the step from the solved voltages `xn` and the
    /// history currents `ih` used by it into `i_out`, their trapezoidal history currents into
    /// `ih_out`.
    #[inline]
    pub(crate) fn update(&mut self, xn: &[f64], ih: &[f64], i_out: &mut [f64], ih_out: &mut [f64]) {
        for gi in 0..self.m.len() {
            let mm = self.m[gi] as usize;
            let off = self.off[gi] as usize;
            let mo = self.moff[gi] as usize;
            let (va, vb) = self.v.split_at_mut(self.pa.len());
            let (va, vb) = (&mut va[off..off + mm], &mut vb[off..off + mm]);
            let (y, ykt) = (&self.y[mo..], &self.ykt[mo..]);
            let (pa, pb) = (&self.pa[off..], &self.pb[off..]);
            let (i_new, ih_new) = (&mut i_out[off..], &mut ih_out[off..]);
            let ih = &ih[off..];
            by_ports!(mm, va, vb, |m, v, iv| group::update(
                m,
                (xn, pa, pb),
                (y, ykt),
                ih,
                v,
                iv,
                i_new,
                ih_new
            ));
        }
    }

    /// Compile the groups' matrices in the order of `specs` and stamp them.
    pub(crate) fn compile(
        specs: &[GroupSpec],
        st: &mut Stamper,
        dt: f64,
    ) -> Result<CoupledGroups, CoreError> {
        let mut gr = CoupledGroups::default();
        for g in specs {
            let mm = g.pa.len();
            let mut z = vec![0.0; mm * mm];
            let mut kt = vec![0.0; mm * mm];
            let mut lh = vec![0.0; mm * mm];
            for j in 0..mm {
                for k in 0..mm {
                    let l2 = 2.0 * g.l[j * mm + k] / dt;
                    z[j * mm + k] = l2;
                    kt[j * mm + k] = l2;
                    lh[j * mm + k] = l2;
                }
                z[j * mm + j] += g.r[j];
                kt[j * mm + j] -= g.r[j];
                if let Some(rm) = &g.r_mutual {
                    for k in (0..mm).filter(|&k| k != j) {
                        z[j * mm + k] += rm[j * mm + k];
                        kt[j * mm + k] -= rm[j * mm + k];
                    }
                }
            }
            let bad = |what: &'static str, m: &[f64]| match m.iter().find(|v| !v.is_finite()) {
                Some(&value) => Err(CoreError::InvalidValue {
                    element: g.name.clone(),
                    what,
                    value,
                }),
                None => Ok(()),
            };
            bad("impedance matrix R + 2L/dt", &z)?;
            bad("history matrix 2L/dt - R", &kt)?;
            let y = invert(mm, &z).ok_or_else(|| CoreError::InvalidValue {
                element: g.name.clone(),
                what: "inductance matrix (not positive definite)",
                value: f64::NAN,
            })?;
            bad("companion admittance matrix (R + 2L/dt)^-1", &y)?;
            gr.m.push(mm as u32);
            gr.off.push(gr.pa.len() as u32);
            gr.moff.push(gr.y.len() as u32);
            for j in 0..mm {
                for k in 0..mm {
                    let yv = y[j * mm + k];
                    st.stamp(g.pa[j], g.pa[k], yv);
                    st.stamp(g.pa[j], g.pb[k], -yv);
                    st.stamp(g.pb[j], g.pa[k], -yv);
                    st.stamp(g.pb[j], g.pb[k], yv);
                }
            }
            let (ykt, ylh) = (matmul(mm, &y, &kt), matmul(mm, &y, &lh));
            bad("history matrix Y (2L/dt - R)", &ykt)?;
            bad("history matrix Y 2L/dt", &ylh)?;
            gr.ykt.extend(ykt);
            gr.ylh.extend(ylh);
            gr.y.extend(y);
            gr.pa.extend(&g.pa);
            gr.pb.extend(&g.pb);
            gr.ic.extend(&g.ic);
        }
        gr.v = vec![0.0; 2 * gr.pa.len()];
        Ok(gr)
    }
}

/// The groups of mutually coupled inductors (by their `Coupling` elements), in the order of their
/// lowest member; sets the members' `elem` entries to their ports.
pub(crate) fn inductor_groups(
    c: &Circuit,
    coupled: &[bool],
    m: impl Fn(NodeId) -> u32,
    elem: &mut [ElemRef],
) -> Vec<GroupSpec> {
    let elems = &c.elements;
    let mut kuf = Uf::new(elems.len());
    for e in elems {
        if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
            kuf.union(l1.index(), l2.index());
        }
    }
    let mut groups: Vec<GroupSpec> = Vec::new();
    let mut group_of_root: HashMap<usize, (usize, Vec<usize>)> = HashMap::new();
    for (ei, &is_coupled) in coupled.iter().enumerate() {
        if is_coupled {
            let r = kuf.find(ei);
            group_of_root
                .entry(r)
                .or_insert_with(|| (0, Vec::new()))
                .1
                .push(ei);
        }
    }
    let mut roots: Vec<usize> = group_of_root.keys().copied().collect();
    roots.sort_unstable();
    let mut off = 0u32;
    for r in roots {
        let members = group_of_root[&r].1.clone();
        let mm = members.len();
        let mut g = GroupSpec {
            pa: vec![],
            pb: vec![],
            l: vec![0.0; mm * mm],
            r: vec![0.0; mm],
            r_mutual: None,
            ic: vec![],
            name: elems[members[0]].name.clone(),
        };
        for (p, &ei) in members.iter().enumerate() {
            if let ElementKind::Inductor { a, b, henry, ic } = &elems[ei].kind {
                g.pa.push(m(*a));
                g.pb.push(m(*b));
                g.l[p * mm + p] = *henry;
                g.ic.push(ic.unwrap_or(0.0));
            }
        }
        for e in elems {
            if let ElementKind::Coupling { l1, l2, k } = &e.kind {
                if kuf.find(l1.index()) == r {
                    let p = members.iter().position(|&x| x == l1.index()).unwrap_or(0);
                    let q = members.iter().position(|&x| x == l2.index()).unwrap_or(0);
                    let mv = k * (g.l[p * mm + p] * g.l[q * mm + q]).sqrt();
                    g.l[p * mm + q] = mv;
                    g.l[q * mm + p] = mv;
                }
            }
        }
        for (p, &ei) in members.iter().enumerate() {
            elem[ei] = ElemRef::Cur(Cur::Grp(off + p as u32));
        }
        off += g.pa.len() as u32;
        groups.push(g);
    }
    groups
}

/// A transformer's terminals and parameters, as in [`ElementKind::Transformer`].
pub(crate) struct TransformerSpec<'a> {
    /// The windings (winding 1 first).
    pub windings: &'a [Winding],
    /// Magnetising resistance, ohm (infinite: none).
    pub rm: f64,
    /// Magnetising inductance (referred to winding 1), H.
    pub lm: f64,
    /// Winding 1's magnetising node.
    pub mid: NodeId,
    /// Element name.
    pub name: &'a str,
}

/// Compile a transformer: winding 1's series branch (leakage R-L branch or resistor) and the
/// magnetising resistance as branches, the magnetising inductance and the other windings as one
/// coupled group appended to `groups`.
pub(crate) fn compile_transformer(
    t: TransformerSpec<'_>,
    m: impl Fn(NodeId) -> u32,
    (st, rl, groups): (&mut Stamper, &mut RlBranches, &mut Vec<GroupSpec>),
    dt: f64,
) -> ElemRef {
    let TransformerSpec {
        windings,
        rm,
        lm,
        mid,
        name,
    } = t;
    let w1 = windings[0];
    let series = mid.index() != w1.pos.index();
    let w1cur = if series {
        st.edges.push((m(w1.pos), m(mid)));
        if w1.l_leak > 0.0 {
            rl.compile_rl(st, (m(w1.pos), m(mid)), (w1.r, w1.l_leak), 0.0, dt)
        } else {
            st.conductance(m(w1.pos), m(mid), 1.0 / w1.r);
            Cur::Res {
                a: m(w1.pos),
                b: m(mid),
                g: 1.0 / w1.r,
            }
        }
    } else {
        Cur::Res { a: 0, b: 0, g: 0.0 }
    };
    let rmc = if rm.is_finite() {
        st.conductance(m(mid), m(w1.neg), 1.0 / rm);
        Some(Cur::Res {
            a: m(mid),
            b: m(w1.neg),
            g: 1.0 / rm,
        })
    } else {
        None
    };
    let mm = windings.len();
    let u: Vec<f64> = windings.iter().map(|w| w1.v_rated / w.v_rated).collect();
    // u[k] = N1/Nk; port k inductance Lm/(a_j a_k) with a = N1/Nk
    let mut l = vec![0.0; mm * mm];
    let mut r = vec![0.0; mm];
    for j in 0..mm {
        for k in 0..mm {
            l[j * mm + k] = lm / (u[j] * u[k]);
        }
        if j > 0 {
            l[j * mm + j] += windings[j].l_leak;
            r[j] = windings[j].r;
        }
    }
    let mut g = GroupSpec {
        pa: vec![],
        pb: vec![],
        l,
        r,
        r_mutual: None,
        ic: vec![0.0; mm],
        name: name.to_string(),
    };
    g.pa.push(m(mid));
    g.pb.push(m(w1.neg));
    st.edges.push((m(mid), m(w1.neg)));
    for w in &windings[1..] {
        g.pa.push(m(w.pos));
        g.pb.push(m(w.neg));
        st.edges.push((m(w.pos), m(w.neg)));
    }
    let off: u32 = groups.iter().map(|g| g.pa.len() as u32).sum();
    groups.push(g);
    ElemRef::Transformer {
        w1: w1cur,
        rm: rmc,
        grp_off: off,
        m: mm as u32,
        series,
    }
}

/// Compile `m` coupled series R-L branches (`ElementKind::CoupledRl`) into a group spec after
/// `groups`; returns its ports.
pub(crate) fn compile_coupled_rl(
    name: &str,
    (pa, pb): (Vec<u32>, Vec<u32>),
    (r, l): (&[f64], &[f64]),
    st: &mut Stamper,
    groups: &mut Vec<GroupSpec>,
) -> ElemRef {
    let mm = pa.len();
    for (&a, &b) in pa.iter().zip(&pb) {
        st.edges.push((a, b));
    }
    let off: u32 = groups.iter().map(|g| g.pa.len() as u32).sum();
    groups.push(GroupSpec {
        pa,
        pb,
        l: l.to_vec(),
        r: (0..mm).map(|j| r[j * mm + j]).collect(),
        r_mutual: Some(r.to_vec()),
        ic: vec![0.0; mm],
        name: name.to_string(),
    });
    ElemRef::Group {
        grp_off: off,
        m: mm as u32,
    }
}
