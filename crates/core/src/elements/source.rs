//! Sources and known nodes: the source waveforms and their values per solve (sine sources sharing
//! one rotation), grounded voltage sources as known nodes, MNA voltage-source branches and current
//! sources with their right-hand-side injections. Knows nothing of switches or passive families.

use super::{Cur, ElemRef};
use crate::sim::compile::stamps::Stamper;
use crate::Waveform;

/// Sine sources sharing frequency, delay and damping share one sin/cos evaluation; on consecutive grid
/// steps it is advanced by an exact rotation (re-evaluated every 1024 steps to bound round-off).
#[derive(Debug, Clone)]
pub(crate) struct SinGroup {
    /// Frequency, Hz.
    freq: f64,
    /// Delay, s.
    pub td: f64,
    /// Damping factor, 1/s.
    pub theta: f64,
    /// cos of the rotation per grid step.
    rot_c: f64,
    /// sin of the rotation per grid step.
    rot_s: f64,
    /// Grid step of `s`, `c`.
    grid: u64,
    /// sin of the argument at step `grid`.
    s: f64,
    /// cos of the argument at step `grid`.
    c: f64,
    /// (sin, cos, damping factor) at the time of the last evaluation, for the group's sources.
    now: (f64, f64, f64),
}

impl SinGroup {
    fn exact(&self, t: f64) -> (f64, f64) {
        let tt = t - self.td;
        if tt <= 0.0 {
            return (0.0, 1.0);
        }
        let ph = (self.freq * tt).fract() * (2.0 * std::f64::consts::PI);
        ph.sin_cos()
    }

    /// (sin, cos) of the sine argument at `t`, `grid` = Some(n) when t = n dt exactly.
    #[inline]
    fn at(&mut self, t: f64, grid: Option<u64>, dt: f64) -> (f64, f64) {
        match grid {
            Some(n) if n == self.grid => (self.s, self.c),
            Some(n) => {
                let (s, c) = if n == self.grid.wrapping_add(1)
                    && n % 1024 != 0
                    && (n - 1) as i64 as f64 * dt > self.td
                {
                    (
                        self.s * self.rot_c + self.c * self.rot_s,
                        self.c * self.rot_c - self.s * self.rot_s,
                    )
                } else {
                    self.exact(t)
                };
                self.grid = n;
                self.s = s;
                self.c = c;
                (s, c)
            }
            None => self.exact(t),
        }
    }
}

/// A sine source: `vo + va damp (sin(arg) cos(phase) + cos(arg) sin(phase))`.
#[derive(Debug, Clone, Copy)]
struct SinSource {
    /// Source index.
    src: u32,
    /// Its group in `sin_groups`.
    group: u32,
    /// Offset, V or A.
    vo: f64,
    /// Amplitude, V or A.
    va: f64,
    /// cos of the phase.
    cos_ph: f64,
    /// sin of the phase.
    sin_ph: f64,
}

/// All voltage and current sources in element order, and their present values.
#[derive(Debug, Clone)]
pub(crate) struct Sources {
    /// Waveforms.
    pub w: Vec<Waveform>,
    /// Whether the waveform is [`Waveform::External`] (set by controllers).
    pub ext: Vec<bool>,
    /// Values at the time of the last evaluation, V or A.
    pub val: Vec<f64>,
    /// Sources evaluated generically (not sine, not external, not constant).
    generic: Vec<u32>,
    /// Sine groups (shared rotations).
    sin_groups: Vec<SinGroup>,
    /// Sine sources.
    sin: Vec<SinSource>,
    /// The sources with corners ([`Waveform::next_corner`]) and the next corner of each not yet
    /// passed, s.
    corners: Vec<(u32, f64)>,
    /// The first of them (infinite: none), s.
    pub next_corner: f64,
    /// The other sources with corners (not external), whose corners split the step they fall in
    /// (`Engine::advance`: the step is solved to the corner and goes on from there, as at an
    /// interpolated switching event), and the next corner of each not yet passed, s.
    split: Vec<(u32, f64)>,
    /// The first of them (infinite: none), s.
    pub next_split: f64,
    /// The corner the last [`Sources::extend_segments`] extended the segments to (infinite:
    /// none), s.
    pub split_at: f64,
}

impl Sources {
    /// Classify the waveforms `w` (time step `dt`, s) and set the constant values.
    pub(crate) fn new(w: Vec<Waveform>, dt: f64) -> Sources {
        let mut sin_groups: Vec<SinGroup> = Vec::new();
        let mut sin = Vec::new();
        let mut generic = Vec::new();
        for (k, w) in w.iter().enumerate() {
            match w {
                Waveform::Sin {
                    vo,
                    va,
                    freq,
                    td,
                    theta,
                    phase_deg,
                } => {
                    let gi = match sin_groups
                        .iter()
                        .position(|g| g.freq == *freq && g.td == *td && g.theta == *theta)
                    {
                        Some(i) => i,
                        None => {
                            let a = 2.0 * std::f64::consts::PI * freq * dt;
                            sin_groups.push(SinGroup {
                                freq: *freq,
                                td: *td,
                                theta: *theta,
                                rot_c: a.cos(),
                                rot_s: a.sin(),
                                grid: u64::MAX - 1,
                                s: 0.0,
                                c: 1.0,
                                now: (0.0, 1.0, 1.0),
                            });
                            sin_groups.len() - 1
                        }
                    };
                    let ph = phase_deg.to_radians();
                    sin.push(SinSource {
                        src: k as u32,
                        group: gi as u32,
                        vo: *vo,
                        va: *va,
                        cos_ph: ph.cos(),
                        sin_ph: ph.sin(),
                    });
                }
                // constant: evaluated once at build
                Waveform::External | Waveform::Dc(_) => {}
                _ => generic.push(k as u32),
            }
        }
        let ext = w.iter().map(|w| matches!(w, Waveform::External)).collect();
        let mut val = vec![0.0; w.len()];
        for (k, w) in w.iter().enumerate() {
            if let Waveform::Dc(v) = w {
                val[k] = *v;
            }
        }
        Sources {
            w,
            ext,
            val,
            generic,
            sin_groups,
            sin,
            corners: Vec::new(),
            next_corner: f64::INFINITY,
            split: Vec::new(),
            next_split: f64::INFINITY,
            split_at: f64::INFINITY,
        }
    }

    /// Damp the corners of the sources `keep[k]` (the others' none; `keep` may be shorter), from
    /// t = 0 (time step `dt`, s); every other source with corners splits the steps they fall in.
    pub(crate) fn keep_corners(&mut self, keep: &[bool], dt: f64) {
        let kept = |k: u32| keep.get(k as usize) == Some(&true);
        let w = &self.w;
        let ext = &self.ext;
        let has_corners =
            |k: u32| !ext[k as usize] && w[k as usize].next_corner(f64::NEG_INFINITY).is_finite();
        self.corners = (0..self.w.len() as u32)
            .filter(|&k| kept(k))
            .map(|k| (k, f64::NEG_INFINITY))
            .collect();
        // (an EXP curves away from its corners: the grid state continued back from after one
        // would be a chord of it, measured worse than the solve that samples it at the grid
        // points, so its corners are only damped where it forces storage, never split)
        let splits = |k: u32| !matches!(w[k as usize], Waveform::Exp { .. });
        self.split = (0..self.w.len() as u32)
            .filter(|&k| !kept(k) && has_corners(k) && splits(k))
            .map(|k| (k, f64::NEG_INFINITY))
            .collect();
        self.reset_corners(0.0, 1e-9 * dt);
    }

    /// The next corners from `t` on (the damped ones within `eps` before it included, the
    /// splitting ones from `t + eps` on), after a start or a load of the state at `t`.
    pub(crate) fn reset_corners(&mut self, t: f64, eps: f64) {
        for (k, c) in &mut self.corners {
            *c = self.w[*k as usize].next_corner(t - eps);
        }
        self.next_corner = first(&self.corners);
        for (k, c) in &mut self.split {
            *c = self.w[*k as usize].next_corner(t + eps);
        }
        self.next_split = first(&self.split);
    }

    /// Pass the splitting corners up to `t + eps`.
    pub(crate) fn pass_split(&mut self, t: f64, eps: f64) {
        for (k, c) in &mut self.split {
            while *c <= t + eps {
                *c = self.w[*k as usize].next_corner(*c);
            }
        }
        self.next_split = first(&self.split);
    }

    /// For a solve from `t_cur` to `t_to` with splitting corners inside (after `t_cur + eps`,
    /// before `t_to - eps`): the value at `t_to` of every source with such a corner on its
    /// segment before the corner, extended (the straight line through its values at `t_cur` and
    /// at the corner: PULSE and PWL are straight between corners, a delayed SIN constant before
    /// its start), so that the solve sees no corner and its state interpolated to the corner is
    /// the state there; the earliest such corner into [`Sources::split_at`]. A segment that
    /// would be stretched more than `max_stretch` times its change up to the corner (a steep edge
    /// early in the step) keeps its sampled value and its corner does not split the step.
    pub(crate) fn extend_segments(&mut self, t_cur: f64, t_to: f64, eps: f64, max_stretch: f64) {
        self.split_at = f64::INFINITY;
        let stretch = |c: f64| (t_to - t_cur) / (c - t_cur);
        for &(k, c) in &self.split {
            if c > t_cur + eps && c < t_to - eps {
                let w = &self.w[k as usize];
                let (v0, vc) = (w.eval(t_cur), w.eval(c));
                let f = stretch(c);
                if vc != v0 && f > max_stretch {
                    continue;
                }
                self.val[k as usize] = v0 + (vc - v0) * f;
                self.split_at = self.split_at.min(c);
            }
        }
    }

    /// Pass the corners of the step from `t0` to `t1` (those before `t1 - eps`): the damping half
    /// steps they need, 2 when every one is in the step's first half (`t0 + h/2 + eps` or
    /// before: the step's two backward-Euler halves, the second after the corner, give the
    /// history a consistent start), 4 when one is in its second half (then the next step's two
    /// halves are after it).
    pub(crate) fn pass_corners(&mut self, t0: f64, t1: f64, eps: f64) -> u32 {
        let mid = 0.5 * (t0 + t1) + eps;
        let mut need = 0;
        for (k, c) in &mut self.corners {
            while *c < t1 - eps {
                need = need.max(if *c > mid { 4 } else { 2 });
                *c = self.w[*k as usize].next_corner(*c);
            }
        }
        self.next_corner = first(&self.corners);
        need
    }

    /// The source values at `t` (s; `grid` = Some(n) when t = n dt exactly).
    #[inline(always)]
    pub(crate) fn eval(&mut self, t: f64, grid: Option<u64>, dt: f64) {
        for &k in &self.generic {
            self.val[k as usize] = self.w[k as usize].eval(t);
        }
        // each group's argument and damping once (the values each of its sources used to get
        // from it: the first advanced the rotation, the others read the step's cached values)
        for grp in &mut self.sin_groups {
            let (sn, cs) = grp.at(t, grid, dt);
            let tt = t - grp.td;
            let damp = if grp.theta != 0.0 && tt > 0.0 {
                (-grp.theta * tt).exp()
            } else {
                1.0
            };
            grp.now = (sn, cs, damp);
        }
        for s in &self.sin {
            let (sn, cs, damp) = self.sin_groups[s.group as usize].now;
            self.val[s.src as usize] = s.vo + s.va * damp * (sn * s.cos_ph + cs * s.sin_ph);
        }
    }
}

/// A node fixed by a grounded voltage source: `x[node] = sign * val[src]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KnownNode {
    /// The node (MNA index).
    pub node: u32,
    /// Its source.
    pub src: u32,
    /// +1 if the node is the source's positive terminal, -1 if its negative one.
    pub sign: f64,
}

/// The known nodes, with the branch currents leaving each (for its source's current by KCL).
#[derive(Debug, Clone, Default)]
pub(crate) struct KnownNodes {
    /// The known nodes in node order.
    pub list: Vec<KnownNode>,
    /// MNA index -> position in `list` (`u32::MAX` for other nodes).
    pub pos: Vec<u32>,
    /// Per known node, the currents leaving it through the other elements (`Cur`, sign).
    pub inc: Vec<Vec<(Cur, f64)>>,
}

impl KnownNodes {
    /// Set the known node voltages in `x` from the source values `val`.
    #[inline]
    pub(crate) fn set(&self, val: &[f64], x: &mut [f64]) {
        for k in &self.list {
            x[k.node as usize] = k.sign * val[k.src as usize];
        }
    }
}

/// A voltage source solved by MNA: its branch-current unknown `row` carries `val[src]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MnaBranch {
    /// The branch unknown (row and column index).
    pub row: u32,
    /// Its source.
    pub src: u32,
}

/// A current source `val[src]` flowing a -> b through the source (out of a, into b).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CurrentSource {
    /// Positive terminal (MNA index).
    pub a: u32,
    /// Negative terminal (MNA index).
    pub b: u32,
    /// Its source.
    pub src: u32,
}

/// Compile an MNA voltage source with branch unknown `br` between `pos` and `neg`.
pub(crate) fn compile_mna_source(
    st: &mut Stamper,
    mna: &mut Vec<MnaBranch>,
    (pos, neg): (u32, u32),
    br: u32,
    src: u32,
) -> ElemRef {
    branch_stamps(st, (pos, neg), br);
    mna.push(MnaBranch { row: br, src });
    ElemRef::Cur(Cur::Mna(br))
}

/// The stamps of a voltage branch `br` between `pos` and `neg`: its current into the two rows and
/// `v(pos) - v(neg)` in its own row (the right-hand side or the control terms are the caller's).
fn branch_stamps(st: &mut Stamper, (pos, neg): (u32, u32), br: u32) {
    st.stamp(pos, br, 1.0);
    st.stamp(neg, br, -1.0);
    st.stamp(br, pos, 1.0);
    st.stamp(br, neg, -1.0);
}

/// The current sources' injections into their terminals' rows.
#[inline]
pub(crate) fn inject_current_sources(isrc: &[CurrentSource], val: &[f64], inj: &mut [f64]) {
    for s in isrc {
        let i = val[s.src as usize];
        inj[s.a as usize] -= i;
        inj[s.b as usize] += i;
    }
}

/// The MNA source rows' right-hand side: the source values.
#[inline]
pub(crate) fn inject_mna_sources(mna: &[MnaBranch], val: &[f64], inj: &mut [f64]) {
    for m in mna {
        inj[m.row as usize] = val[m.src as usize];
    }
}

/// Compile a linear controlled source between `(pos, neg)` (MNA indices): E and H as a branch
/// unknown `br` (`v(pos) - v(neg) - gain * control = 0`, the control a voltage across `(cp, cn)` or
/// the controlling source's branch current `ctl`), G and F as current stamps into the rows of
/// `pos` and `neg`.
pub(crate) fn compile_controlled(
    st: &mut Stamper,
    (pos, neg): (u32, u32),
    by: ControlRef,
    gain: f64,
) -> ElemRef {
    match by {
        ControlRef::VoltageOut { br, cp, cn } => {
            branch_stamps(st, (pos, neg), br);
            st.stamp(br, cp, -gain);
            st.stamp(br, cn, gain);
            st.edges.push((pos, neg));
            ElemRef::Cur(Cur::Mna(br))
        }
        ControlRef::CurrentOut { br, ctl } => {
            branch_stamps(st, (pos, neg), br);
            st.stamp(br, ctl, -gain);
            st.edges.push((pos, neg));
            ElemRef::Cur(Cur::Mna(br))
        }
        ControlRef::Vccs { cp, cn } => {
            st.stamp(pos, cp, gain);
            st.stamp(pos, cn, -gain);
            st.stamp(neg, cp, -gain);
            st.stamp(neg, cn, gain);
            ElemRef::Controlled {
                a: pos,
                b: neg,
                cur: Cur::Res {
                    a: cp,
                    b: cn,
                    g: 1.0,
                },
                gain,
            }
        }
        ControlRef::Cccs { ctl } => {
            st.stamp(pos, ctl, gain);
            st.stamp(neg, ctl, -gain);
            ElemRef::Controlled {
                a: pos,
                b: neg,
                cur: Cur::Mna(ctl),
                gain,
            }
        }
    }
}

/// A controlled source's output and control, resolved to MNA indices.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ControlRef {
    /// E: branch `br`, control voltage across `(cp, cn)`.
    VoltageOut {
        /// The branch current's index.
        br: u32,
        /// Control +.
        cp: u32,
        /// Control -.
        cn: u32,
    },
    /// H: branch `br`, control current the branch unknown `ctl`.
    CurrentOut {
        /// The branch current's index.
        br: u32,
        /// The controlling source's branch current.
        ctl: u32,
    },
    /// G: control voltage across `(cp, cn)`.
    Vccs {
        /// Control +.
        cp: u32,
        /// Control -.
        cn: u32,
    },
    /// F: control current the branch unknown `ctl`.
    Cccs {
        /// The controlling source's branch current.
        ctl: u32,
    },
}

impl Sources {
    /// The run state for a snapshot (`sim::snapshot`): the values of the last evaluation (the
    /// controller-set ones among them) and the sine groups' rotations.
    pub(crate) fn visit_state(&mut self, v: &mut dyn crate::sim::snapshot::Visitor) {
        let params: Vec<f64> = (self.sin_groups.iter())
            .flat_map(|g| [g.freq, g.td, g.theta, g.rot_c, g.rot_s])
            .collect();
        v.fixed("sources.sin_params", &params);
        v.f64s("sources.val", &mut self.val);
        let mut grid: Vec<u64> = self.sin_groups.iter().map(|g| g.grid).collect();
        v.u64s("sources.sin_grid", &mut grid);
        let mut sc: Vec<f64> = self.sin_groups.iter().flat_map(|g| [g.s, g.c]).collect();
        v.f64s("sources.sin_sc", &mut sc);
        for ((g, n), p) in self.sin_groups.iter_mut().zip(grid).zip(sc.chunks_exact(2)) {
            g.grid = n;
            g.s = p[0];
            g.c = p[1];
        }
    }
}

/// The earliest corner of a list of (source, next corner) (infinite: none), s.
fn first(corners: &[(u32, f64)]) -> f64 {
    corners.iter().map(|c| c.1).fold(f64::INFINITY, f64::min)
}
