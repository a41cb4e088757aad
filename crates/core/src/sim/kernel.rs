//! The step kernel made of the families a network has (issue 24): which passes of a step the
//! network needs, found once at build ([`Kernel`]), and the plain grid step of the commonest
//! shape (R, L, C, coupled groups, sources; no switches, saturable inductors, lines, nonlinear
//! devices, current sources): one trapezoidal solve with no event search, running only the passes
//! of the families present. The passes it runs are the general step's ([`Engine::solve`],
//! [`Engine::advance`]) in the same order on the same values, so the results are the same bits.

use super::profile::{PH_SWITCHING, PH_UPDATE};
use super::Engine;
use crate::elements::source::inject_mna_sources;

/// The passes of a step a network needs.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Kernel {
    /// The network takes the plain step: nothing switches or changes segment (no switches,
    /// saturable inductors), no lines, no nonlinear devices, no current sources.
    pub plain: bool,
    /// R-L branches.
    pub rl: bool,
    /// Capacitors.
    pub caps: bool,
    /// Coupled groups.
    pub groups: bool,
    /// Voltage sources solved by MNA.
    pub mna: bool,
    /// Supernode members (voltage sources eliminated into supernodes).
    pub members: bool,
    /// Lines.
    pub lines: bool,
    /// Saturable inductors.
    pub sat: bool,
}

impl Kernel {
    /// The passes `eng` needs (its families are fixed once built).
    pub(crate) fn of(eng: &Engine) -> Kernel {
        let inc = &eng.inc;
        Kernel {
            plain: eng.switches.is_empty()
                && eng.sat.is_empty()
                && eng.lines.is_empty()
                && eng.nl.dev.is_empty()
                && eng.isrc.is_empty(),
            rl: inc.ih_cap0 > 0,
            caps: inc.ih_grp0 > inc.ih_cap0,
            groups: eng.cur.ih.len() > inc.ih_grp0,
            mna: !eng.mna.is_empty(),
            members: !eng.supernodes.members.is_empty(),
            lines: !eng.lines.is_empty(),
            sat: !eng.sat.is_empty(),
        }
    }
}

impl Engine {
    /// The grid step of a plain network ([`Kernel::plain`], no damping half steps left) to
    /// `target`, the next grid point: the one trapezoidal solve that [`Engine::advance`] takes
    /// when nothing switches, and its bookkeeping.
    #[inline(always)]
    pub(super) fn advance_plain<const P: bool>(&mut self, target: f64) {
        if P {
            self.prof.lap(PH_SWITCHING);
        }
        self.solve_plain::<P>(target, self.step + 1);
        std::mem::swap(&mut self.cur, &mut self.next);
        if P {
            self.prof.lap(PH_SWITCHING);
        }
        self.step += 1;
        self.t = target;
        self.stats.steps += 1;
    }

    /// [`Engine::solve`] of a plain network, trapezoidal, to grid step `grid` at `t_to`: only the
    /// passes of the families it has.
    #[inline(always)]
    fn solve_plain<const P: bool>(&mut self, t_to: f64, grid: u64) {
        // (the flags read where they are tested, not the kernel copied)
        self.sources.eval(t_to, Some(grid), self.dt);
        if !self.cur.ih_ok {
            self.history(true);
        }
        let inj = &mut self.inj;
        self.inc.inject(&self.cur.ih, inj, self.nu);
        let val = &self.sources.val;
        if self.kern.mna {
            inject_mna_sources(&self.mna, val, inj);
        }
        self.solve_rows::<P>(self.kern.members);
        let (ih, next) = (&self.cur.ih, &mut self.next);
        let (ih_cap0, ih_grp0) = (self.inc.ih_cap0, self.inc.ih_grp0);
        let xn = &next.x;
        let (rl_ih, rest) = next.ih.split_at_mut(ih_cap0);
        let (cap_ih, grp_ih) = rest.split_at_mut(ih_grp0 - ih_cap0);
        if self.kern.rl {
            self.rl.update(xn, &ih[..ih_cap0], &mut next.rl_i, rl_ih);
        }
        if self.kern.caps {
            let cap_out = (&mut next.cap_v[..], &mut next.cap_i[..]);
            self.caps.update(xn, &ih[ih_cap0..ih_grp0], cap_out, cap_ih);
        }
        if self.kern.groups {
            self.groups
                .update(xn, &ih[ih_grp0..], &mut next.grp_i, grp_ih);
        }
        next.ih_ok = true;
        if P {
            self.prof.lap(PH_UPDATE);
        }
    }
}
