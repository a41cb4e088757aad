//! The DVR controller wired to the network through the core's `Controller` trait: PLL on the PCC, sag
//! detector, the magnitude (delta scheme) or dq (reference scheme) controller, optional active damping,
//! the bypass switches and the phase-shifted-carrier PWM of the cascaded H-bridges.
//!
//! The control law runs at a fixed sample period (`controller.ts`, a whole number of network steps);
//! between its samples the modulator compares the carriers with the reference sinusoids it set, which
//! are continuous in time, so every PWM edge is an exact crossing that does not depend on the network
//! step (the core places it by switching interpolation).

use super::design::{imc, tune_pi, LcPlant};
use super::harmonics::{HarmonicComp, HarmonicDesign};
use super::network::DvrNetwork;
use super::params::{ControllerKind, DvrCase, Scheme};
use emt_control::blocks::{LowPass, TfBlock};
use emt_control::pid::{AntiWindup, Pid, PidGains, PidOptions};
use emt_control::pwm::{CarrierPwm, Edge, PwmKind, SineRef};
use emt_control::signal::{abc_to_dq0, dq0_to_abc, Pll, PllParams};
use emt_control::state::{put_opt, StateError, StateReader, Stateful};
use emt_control::{Block, ControlError};
use emt_core::{ControlIo, Controller, ElementId, NodeId};
use std::f64::consts::{FRAC_PI_2, PI};

/// The start-up: the detector is disarmed for the first this many seconds of energisation (from zero
/// state), and the ITIC check starts after it.
pub const START_UP_S: f64 = 0.05;

/// Below this PCC magnitude (pu) its phase is not measured (an interruption): the feed-forward uses
/// the pre-disturbance phase instead (as the reference scheme does).
pub const PHASE_MIN_PU: f64 = 0.1;

/// The designed gains, for the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gains {
    /// IMC parallel form.
    Imc {
        /// Direct gain.
        k_inf: f64,
        /// Integral gain, 1/s.
        k_i: f64,
        /// Lag gain, 1/s.
        k_l: f64,
        /// Lag pole, rad/s.
        a: f64,
    },
    /// PI.
    Pi {
        /// Proportional gain.
        kp: f64,
        /// Integral gain, 1/s.
        ki: f64,
    },
}

struct PhaseIo {
    pcc: NodeId,
    load: NodeId,
    filter_l: ElementId,
    bypass: ElementId,
    legs: Vec<[ElementId; 4]>, // per cell: a upper, a lower, b upper, b lower
    state: Vec<[bool; 2]>,     // leg up-state per cell
    bypass_closed: bool,
}

/// The DVR controller.
pub struct DvrController {
    phases: Vec<PhaseIo>,
    scheme: Scheme,
    v_nom: f64,
    /// Volts of line-side injection per unit of modulation index.
    v_per_m: f64,
    m: f64,
    /// Delta scheme: PCC feed-forward on (see `ControllerSection::feedforward`).
    feedforward: bool,
    /// Feed-forward angle of the injection ahead of the PCC phasor, rad.
    beta: f64,
    /// Outer magnitude loop: integral gain (1/s) and its state (the magnitude target less 1, pu).
    mag_ki: f64,
    mag_x: f64,
    /// The PCC phase the feed-forward used at the last sample (rad, PLL frame).
    phi_hold: f64,
    rv: f64,
    /// Control sample period, s (a whole number of network steps).
    ts: f64,
    /// Network step, s.
    dt: f64,
    /// Network steps per control sample.
    per: u64,
    /// Filter-inductor currents at the previous sample, A.
    i_prev: [f64; 3],
    /// A phase's gates changed at the start of its control interval (its legs need setting).
    restarted: [bool; 3],
    /// SRF-PLL on the PCC (cosine-referenced: the sine-referenced angle of the references is
    /// `theta + pi/2`), error normalised by the nominal peak.
    pll: Pll,
    pcc_mag: TfBlock,
    load_mag: TfBlock,
    pcc_d: TfBlock,
    pcc_q: TfBlock,
    load_d: TfBlock,
    load_q: TfBlock,
    /// The magnitude (delta scheme) or d and q (reference scheme) controllers: PI, or the IMC in its
    /// exact PID-with-filter form.
    ctl: [Pid; 2],
    /// Phase-shifted-carrier PWM of each phase's cascade.
    pwm: Vec<CarrierPwm>,
    /// Edge buffer of one phase's step (capacity kept: no allocation per step).
    edges: Vec<Edge>,
    /// Selective harmonic compensation (`controller.harmonics`), when set.
    harm: Option<HarmonicComp>,
    threshold: f64,
    release: f64,
    release_hold: f64,
    /// `detector.release_step_pu` (0: off), the PCC phase voltages at the last sample (pu) and the
    /// time the injection started (s).
    release_step: f64,
    vp_prev: [f64; 3],
    /// Released on a recovery step: no new start until the PCC magnitude has been above `release` for
    /// `release_hold` (the other poles still open one by one, and the magnitude is below the threshold
    /// until they have); the time it went above.
    step_released: bool,
    recovered_since: Option<f64>,
    started_at: f64,
    above_since: Option<f64>,
    active: bool,
    releasing: bool,
    /// Detector transitions (time s, active).
    pub events: Vec<(f64, bool)>,
    /// The designed controller.
    pub gains: Gains,
    /// Control output at the last update (delta in rad, or u_d in pu).
    pub last_u: f64,
}

impl DvrController {
    /// Build the controller for a network.
    pub fn new(case: &DvrCase, net: &DvrNetwork) -> Result<Self, ControlError> {
        let c = &case.controller;
        // the power stage as the netlist has it (the case's values, checked by network::load)
        let d = &net.stage;
        let dt = case.sim.dt;
        let per = ((c.ts / dt).round() as u64).max(1);
        // the sample instants are j ts with the nominal period when it is a whole number of steps (so
        // that they are the same numbers whatever the step), otherwise the nearest multiple of dt
        let ts = if (per as f64 * dt - c.ts).abs() <= 1e-9 * c.ts {
            c.ts
        } else {
            per as f64 * dt
        };
        let plant = LcPlant {
            l: d.lf,
            r: d.rf + c.virtual_r,
            c: d.cf,
        };
        let beta = c.ff_angle_deg.to_radians();
        let (lo, hi) = match c.scheme {
            // with the feed-forward the controller's delta is a correction of the angle beta ahead of
            // the PCC, kept so that the total stays in (0, pi), where |V| falls as delta grows
            Scheme::Delta if c.feedforward => (-beta, PI - beta),
            Scheme::Delta => (0.0, PI),
            Scheme::Reference => (-1.5, 1.5),
        };
        let (gains, mk) = match c.kind {
            ControllerKind::Imc => {
                let g = imc(&plant, c.lambda);
                // k_inf + k_i/s + k_l/(s + a) = kp + k_i/s + kd s/(tf s + 1) with tf = 1/a,
                // kd = -k_l/a^2, kp = k_inf + k_l/a (k_l/(s+a) = k_l/a - (k_l/a^2) s/(s/a + 1))
                let pid = Pid::new(
                    PidGains::Parallel {
                        kp: g.k_inf + g.k_l / g.a,
                        ki: g.k_i,
                        kd: -g.k_l / (g.a * g.a),
                    },
                    PidOptions {
                        tf: 1.0 / g.a,
                        u_min: lo,
                        u_max: hi,
                        i0: 0.0,
                    },
                    ts,
                )?
                .with_anti_windup(AntiWindup::ClampToOutput);
                (
                    Gains::Imc {
                        k_inf: g.k_inf,
                        k_i: g.k_i,
                        k_l: g.k_l,
                        a: g.a,
                    },
                    pid,
                )
            }
            ControllerKind::Pi => {
                let tuned = if c.kp.is_none() || c.ki.is_none() {
                    Some(tune_pi(&plant, c.pi_ms))
                } else {
                    None
                };
                let kp = c.kp.unwrap_or_else(|| tuned.map_or(0.0, |t| t.kp));
                let ki = c.ki.unwrap_or_else(|| tuned.map_or(0.0, |t| t.ki));
                (
                    Gains::Pi { kp, ki },
                    Pid::pi(kp, ki, lo, hi, ts)?.with_anti_windup(AntiWindup::ClampToOutput),
                )
            }
        };
        let phases = (0..3)
            .map(|k| {
                let u = &net.dvr[k];
                PhaseIo {
                    pcc: net.pcc[k],
                    load: net.load[k],
                    filter_l: u.filter_l,
                    bypass: u.bypass,
                    legs: u
                        .cells
                        .iter()
                        .map(|c| [c.a.upper, c.a.lower, c.b.upper, c.b.lower])
                        .collect(),
                    state: vec![[false, false]; u.cells.len()],
                    bypass_closed: false,
                }
            })
            .collect();
        let f0 = d.f;
        let wn = 2.0 * PI * c.pll_hz;
        // the references' angle starts at 0 (sine-referenced), the PLL's at -pi/2 (cosine-referenced)
        let pll = Pll::new(PllParams::from_bandwidth(f0, wn, 0.707), -FRAC_PI_2, ts)?
            .with_fixed_amplitude(1.0)?;
        let ncell = d.cells.max(1);
        let pwm = (0..3)
            .map(|_| CarrierPwm::new(PwmKind::PhaseShifted { n: ncell }, case.dvr.carrier_hz, ts))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(DvrController {
            phases,
            scheme: c.scheme,
            v_nom: net.v_nom_pk,
            v_per_m: d.ratio * d.vdc,
            m: c.m,
            feedforward: c.feedforward,
            beta,
            mag_ki: c.magnitude_ki,
            mag_x: 0.0,
            phi_hold: 0.0,
            rv: c.virtual_r,
            ts,
            dt,
            per,
            i_prev: [0.0; 3],
            restarted: [false; 3],
            pll,
            pcc_mag: LowPass::new(case.detector.tau, ts)?,
            load_mag: LowPass::new(c.meas_tau, ts)?,
            pcc_d: LowPass::new(c.dq_tau, ts)?,
            pcc_q: LowPass::new(c.dq_tau, ts)?,
            load_d: LowPass::new(c.dq_tau, ts)?,
            load_q: LowPass::new(c.dq_tau, ts)?,
            ctl: [mk.clone(), mk],
            pwm,
            edges: Vec::with_capacity(64),
            harm: None,
            threshold: case.detector.threshold,
            release: case.detector.release,
            release_hold: case.detector.release_hold,
            release_step: case.detector.release_step_pu,
            vp_prev: [0.0; 3],
            step_released: false,
            recovered_since: None,
            started_at: 0.0,
            above_since: None,
            active: false,
            releasing: false,
            events: Vec::new(),
            gains,
            last_u: 0.0,
        })
    }

    /// Add the selective harmonic compensation of a checked design (see [`super::harmonics`]).
    pub fn with_harmonics(mut self, d: &HarmonicDesign) -> Result<Self, ControlError> {
        self.harm = Some(HarmonicComp::new(d, self.ts)?);
        Ok(self)
    }

    /// The control sample period, s (a whole number of network steps).
    pub fn sample_period(&self) -> f64 {
        self.ts
    }

    /// Whether the DVR is injecting.
    pub fn active(&self) -> bool {
        self.active
    }

    /// The DVR's maximum injection (m = 1) in pu of the nominal phase peak.
    fn capability_pu(&self) -> f64 {
        self.v_per_m / self.v_nom
    }

    fn set_leg(
        io: &mut ControlIo<'_>,
        ph: &mut PhaseIo,
        j: usize,
        leg: usize,
        up: bool,
        edge: Option<f64>,
    ) {
        if ph.state[j][leg] == up {
            return;
        }
        ph.state[j][leg] = up;
        let (u, l) = (ph.legs[j][2 * leg], ph.legs[j][2 * leg + 1]);
        io.set_gate(u, up, edge);
        io.set_gate(l, !up, edge);
    }

    fn idle_phase(io: &mut ControlIo<'_>, ph: &mut PhaseIo) {
        for j in 0..ph.legs.len() {
            for leg in 0..2 {
                Self::set_leg(io, ph, j, leg, false, None);
            }
        }
        if !ph.bypass_closed {
            ph.bypass_closed = true;
            io.set_gate(ph.bypass, true, None);
        }
    }
}

impl Controller for DvrController {
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        let k = (t / self.dt).round() as u64;
        if k % self.per == 0 {
            self.sample((k / self.per) as f64 * self.ts, t, io);
        }
        self.modulate(t, io);
    }
}

impl DvrController {
    /// One control sample at the nominal instant `ts` (s; the network time is `t`): measurements, PLL,
    /// detector, control law; sets the phases' references for `[ts, ts + self.ts]`.
    fn sample(&mut self, ts: f64, t: f64, io: &mut ControlIo<'_>) {
        let g = NodeId::GROUND;
        let vn = self.v_nom;
        let mut vp = [0.0; 3];
        let mut vl = [0.0; 3];
        for k in 0..3 {
            vp[k] = io.voltage(self.phases[k].pcc, g) / vn;
            vl[k] = io.voltage(self.phases[k].load, g) / vn;
        }
        // filter-inductor currents (A) and their mean slope over the last period (A/s)
        let mut i_f = [0.0; 3];
        let mut di_f = [0.0; 3];
        for k in 0..3 {
            i_f[k] = io.current(self.phases[k].filter_l);
            di_f[k] = (i_f[k] - self.i_prev[k]) / self.ts;
            self.i_prev[k] = i_f[k];
        }
        if t == 0.0 {
            // initial state: idle, bypass closed, all cells in the zero state
            for j in 0..self.phases[0].legs.len() {
                for ph in &mut self.phases {
                    let l = ph.legs[j];
                    io.set_gate(l[1], true, None);
                    io.set_gate(l[3], true, None);
                }
            }
            for ph in &mut self.phases {
                ph.bypass_closed = true;
                io.set_gate(ph.bypass, true, None);
            }
        }
        // the PLL tracks the PCC while idle and free-runs while injecting (pre-disturbance phase)
        let (th, _, pd, pq) = if self.active {
            self.pll.update_frozen(vp[0], vp[1], vp[2])
        } else {
            self.pll.update(vp[0], vp[1], vp[2])
        };
        // the sine-referenced angle at this instant (v_a = V sin(theta)); the references advance from
        // it at the PLL's frequency until the next sample
        let theta = th + FRAC_PI_2;
        let w = self.pll.omega();
        let [ld, lq, _] = abc_to_dq0(vl[0], vl[1], vl[2], th);
        let pmag = self.pcc_mag.step(pd.hypot(pq));
        let lmag = self.load_mag.step(ld.hypot(lq));
        let pdf = self.pcc_d.step(pd);
        let pqf = self.pcc_q.step(pq);
        let ldf = self.load_d.step(ld);
        let lqf = self.load_q.step(lq);
        // the load's fundamental per phase (pu), for the harmonic compensation's error
        let fund = self.harm.as_mut().map(|h| h.fundamental(ld, lq, th));

        // Sag detector with release hold; ignores the first cycle (energisation from zero).
        let armed = t > START_UP_S;
        self.lockout(t, pmag);
        if !self.active && armed && !self.step_released && pmag < self.threshold {
            self.active = true;
            self.releasing = false;
            self.above_since = None;
            self.started_at = t;
            self.events.push((t, true));
            for ph in &mut self.phases {
                ph.bypass_closed = false;
                io.set_gate(ph.bypass, false, None);
            }
            self.start_controllers(pd, pq, lmag);
        }
        self.release_checks(t, pmag, &vp);
        if !self.active {
            return;
        }

        // Injection reference per phase, pu of the nominal phase peak: amplitude and phase at `ts`.
        let mut vref = [(0.0, 0.0); 3];
        // per-phase feed-forward (delta scheme with feed-forward): the PCC's departure from its
        // positive-sequence estimate (steps at the breakers' pole openings, unbalance, zero sequence),
        // pu, added to each phase's injection so that the load does not see it
        let mut corr = [0.0; 3];
        match self.scheme {
            Scheme::Delta if self.feedforward => {
                let (a, phase) = self.feedforward_ref(pdf, pqf, lmag);
                let est = dq0_to_abc(pdf, pqf, 0.0, th);
                for k in 0..3 {
                    corr[k] = est[k] - vp[k];
                }
                for (k, v) in vref.iter_mut().enumerate() {
                    *v = (a, theta + phase - k as f64 * 2.0 * PI / 3.0);
                }
            }
            Scheme::Delta => {
                // |V| falls as delta grows on (0, pi): the controller acts on |V| - 1
                let delta = if self.hold_delta(pdf.hypot(pqf)) {
                    self.last_u
                } else {
                    self.ctl[0].step(lmag - 1.0)
                };
                self.last_u = delta;
                let a = self.m * self.capability_pu();
                for (k, v) in vref.iter_mut().enumerate() {
                    *v = (a, theta + delta - k as f64 * 2.0 * PI / 3.0);
                }
            }
            Scheme::Reference => {
                // in-phase compensation: the load reference is the PCC phasor scaled to 1 pu (the
                // pre-disturbance phase when the PCC has collapsed below 0.1 pu)
                let pm = pdf.hypot(pqf);
                let (rd, rq) = if pm > 0.1 {
                    (pdf / pm, pqf / pm)
                } else {
                    (1.0, 0.0)
                };
                let ud = (rd - pdf) + self.ctl[0].step(rd - ldf);
                let uq = (rq - pqf) + self.ctl[1].step(rq - lqf);
                self.last_u = ud;
                // ud sin(th) + uq cos(th) = |u| sin(th + atan2(uq, ud))
                let (a, phi) = (ud.hypot(uq), uq.atan2(ud));
                for (k, v) in vref.iter_mut().enumerate() {
                    *v = (a, theta + phi - k as f64 * 2.0 * PI / 3.0);
                }
            }
        }

        // selective harmonic compensation on each phase's departure from the load's fundamental
        if let (Some(h), Some(f)) = (&mut self.harm, fund) {
            h.correct(f, &vl, &mut corr);
        }
        // PWM references (and the bypass hand-back at the injected voltage's zero crossing when
        // releasing).
        if self.releasing {
            corr = [0.0; 3];
            // the disturbance is over: stop injecting at once (the damped filter discharges within a
            // millisecond) and hand each phase to its bypass at its injected voltage's zero crossing
            vref = [(0.0, 0.0); 3];
        }
        let horizon = ts + self.ts;
        // the damping current goes on as it went over the last period (first-order-hold prediction,
        // which removes the hold's ts/2 delay from the damping loop); the ramp is kept below a quarter
        // of the carriers' slope (4 fc per s), so each carrier piece has at most one crossing
        let ramp_max = self.pwm[0].fc();
        let mut all_closed = true;
        for k in 0..3 {
            let ph = &mut self.phases[k];
            if ph.bypass_closed {
                continue;
            }
            if self.releasing && (vl[k] - vp[k]).abs() < 0.02 {
                Self::idle_phase(io, ph);
                continue;
            }
            all_closed = false;
            // modulation = (reference sinusoid - active damping) / (volts per unit m); the damping term
            // is sampled and held, the sinusoid runs on. The modulator compares the unclamped
            // reference: the carriers lie in [-1, 1], so that equals comparing the clamped one.
            let (i_f, di) = (i_f[k], di_f[k]);
            let (a, phase) = vref[k];
            let r = SineRef {
                amp: a * vn / self.v_per_m,
                w,
                t0: ts,
                phase,
                offset: (corr[k] * vn - self.rv * i_f) / self.v_per_m,
                ramp: (-self.rv * di / self.v_per_m).clamp(-ramp_max, ramp_max),
            };
            // the comparators that differ for the new reference switch now (at the step's start:
            // `modulate` sets the legs from the final gate states)
            self.edges.clear();
            self.pwm[k].start_interval(ts, horizon, r, &mut self.edges);
            self.restarted[k] = !self.edges.is_empty();
        }
        if self.releasing && all_closed {
            self.active = false;
            self.releasing = false;
            for c in &mut self.ctl {
                c.reset();
            }
        }
    }

    /// At a start: the controllers' states (`pd`, `pq`: the PCC phasor, `lmag` the load magnitude, pu).
    fn start_controllers(&mut self, pd: f64, pq: f64, lmag: f64) {
        match self.scheme {
            Scheme::Delta if self.feedforward => {
                // the feed-forward gives 1 pu from the first sample: no preload
                self.ctl[0].reset();
                self.mag_x = 0.0;
            }
            Scheme::Delta => {
                // bumpless start: the angle that gives 1 pu with the measured PCC phasor
                let p = pd.hypot(pq).max(1e-6);
                let phi = pq.atan2(pd);
                let vi = self.m * self.capability_pu();
                let arg = ((1.0 - p * p - vi * vi) / (2.0 * p * vi)).clamp(-1.0, 1.0);
                let d0 = (phi + arg.acos()).clamp(0.0, PI);
                self.ctl[0].preload(d0, lmag - 1.0);
            }
            Scheme::Reference => {
                self.ctl[0].reset();
                self.ctl[1].reset();
            }
        }
        self.harm.iter_mut().for_each(HarmonicComp::reset);
    }

    /// The release conditions while injecting: a recovery step (`detector.release_step_pu`), or the
    /// PCC magnitude `pmag` (pu) above `release` for `release_hold`; `vp` the PCC phase voltages (pu).
    fn release_checks(&mut self, t: f64, pmag: f64, vp: &[f64; 3]) {
        if self.active && !self.releasing && self.recovery_step(t, vp) {
            self.releasing = true;
            self.step_released = true;
            self.recovered_since = None;
            self.events.push((t, false));
        }
        self.vp_prev = *vp;
        if self.active && !self.releasing {
            if pmag > self.release {
                let since = *self.above_since.get_or_insert(t);
                if t - since >= self.release_hold {
                    self.releasing = true;
                    self.events.push((t, false));
                }
            } else {
                self.above_since = None;
            }
        }
    }

    /// After a release on a recovery step: no new start until the PCC magnitude `pmag` (pu) has been
    /// above `release` for `release_hold`.
    fn lockout(&mut self, t: f64, pmag: f64) {
        if self.step_released {
            if pmag > self.release {
                let since = *self.recovered_since.get_or_insert(t);
                self.step_released = t - since < self.release_hold;
            } else {
                self.recovered_since = None;
            }
        }
    }

    /// Release on the measured recovery (`detector.release_step_pu`): whether one PCC phase voltage
    /// `vp` (pu) stepped by at least the threshold since the last sample, a cycle or more after the
    /// injection started (so the fault's own inception transient does not count). At 50 Hz a 1 pu
    /// sinusoid moves 0.003 pu in a 10 us sample: a step of tenths of a pu is a breaker pole opening.
    fn recovery_step(&self, t: f64, vp: &[f64; 3]) -> bool {
        self.release_step > 0.0
            && t - self.started_at >= 2.0 * PI / self.pll.omega()
            && (0..3).any(|k| (vp[k] - self.vp_prev[k]).abs() >= self.release_step)
    }

    /// Whether the delta scheme holds its controller's output at the PCC magnitude `p` (pu): with the
    /// selective harmonic compensation, where the PCC has collapsed (below [`PHASE_MIN_PU`], an
    /// interruption). There delta has no authority over the load's magnitude (there is no PCC phasor
    /// to turn the injection against), so it only turns the load's phase; the compensation's
    /// fundamental estimate (a half-cycle average) lags that turning, the terms take the lag for a
    /// disturbance, and with the IMC's gain the two close a loop around the fundamental that the
    /// design check on the LC filter does not see (measured in case 3: a 25 Hz modulation growing from
    /// 0.4 s, 39 % THD over the whole run). Without the compensation nothing changes (bit-identical).
    fn hold_delta(&self, p: f64) -> bool {
        self.harm.is_some() && p < PHASE_MIN_PU
    }

    /// The delta scheme's injection with the PCC feed-forward, from the PCC phasor `(pd, pq)` (pu, PLL
    /// frame, 0.1 ms filter) and the filtered load magnitude `lmag` (pu): the amplitude (pu) and the
    /// angle in the PLL frame (rad).
    ///
    /// With the injection at `phi + beta + delta` (phi the PCC phase, delta the controller's output) and
    /// the magnitude target `1 + x` (x the outer integral loop), the amplitude solving
    /// `|P + A e^{j beta}| = 1 + x` is `A = -p cos(beta) + sqrt((1 + x)^2 - p^2 sin^2(beta))`: it falls to
    /// zero as the PCC returns to 1 pu, and the angle follows the PCC phase, so the injection tracks the
    /// recovery instead of adding a fixed phasor to it. The controller corrects what the feed-forward
    /// misses (the drops), with the thesis's sign (|V| falls as delta grows on (0, pi)); where the PCC has
    /// collapsed (interruption) delta has no authority and the outer loop sets the magnitude.
    fn feedforward_ref(&mut self, pd: f64, pq: f64, lmag: f64) -> (f64, f64) {
        let p = pd.hypot(pq);
        // the PCC phase, or the pre-disturbance phase (0 in the frozen PLL frame) where the PCC has
        // collapsed and its phase is noise
        self.phi_hold = if p >= PHASE_MIN_PU { pq.atan2(pd) } else { 0.0 };
        let cap = self.capability_pu();
        let target = 1.0 + self.mag_x;
        let s = p * self.beta.sin();
        let a = (-p * self.beta.cos() + (target * target - s * s).max(0.0).sqrt()).clamp(0.0, cap);
        let delta = if self.hold_delta(p) {
            self.last_u
        } else {
            self.ctl[0].step(lmag - 1.0)
        };
        self.last_u = delta;
        // outer magnitude loop, clamped so that the target stays within the capability
        self.mag_x = (self.mag_x + self.mag_ki * self.ts * (1.0 - lmag)).clamp(-0.2, cap - 1.0);
        (a, self.phi_hold + self.beta + delta)
    }

    /// Every network step: advance each injecting phase's modulator over `(t, t + dt]` and set its legs,
    /// each with the exact time of its last edge in the step (an edge at a sample instant acts from the
    /// step's start).
    fn modulate(&mut self, t: f64, io: &mut ControlIo<'_>) {
        if !self.active {
            return;
        }
        let t1 = t + self.dt;
        for k in 0..3 {
            let ph = &mut self.phases[k];
            if ph.bypass_closed {
                continue;
            }
            let pwm = &mut self.pwm[k];
            self.edges.clear();
            pwm.advance_interval(t1, &mut self.edges);
            if self.edges.is_empty() && !self.restarted[k] {
                continue; // no gate changed: the legs are as they were
            }
            self.restarted[k] = false;
            for j in 0..ph.legs.len() {
                let (a, b) = pwm.cell_gates(j);
                for (leg, up) in [(0, a), (1, b)] {
                    let gate = 2 * j + leg;
                    let edge = self
                        .edges
                        .iter()
                        .rev()
                        .find(|e| e.gate == gate)
                        .map(|e| e.t)
                        .filter(|&te| te > t);
                    Self::set_leg(io, ph, j, leg, up, edge);
                }
            }
        }
    }
}

impl Stateful for DvrController {
    /// The run state (snapshots): the cells' leg states and bypasses, the loops' and filters'
    /// states, the PLL, the modulators, the detector and its events; not the settings.
    fn save_state(&self, out: &mut Vec<f64>) {
        for ph in &self.phases {
            out.extend(ph.state.iter().flatten().map(|&b| b as u8 as f64));
            out.push(ph.bypass_closed as u8 as f64);
        }
        out.extend([self.mag_x, self.phi_hold, self.last_u]);
        out.extend(self.i_prev);
        out.extend(self.restarted.map(|b| b as u8 as f64));
        self.pll.save_state(out);
        for b in self.filters() {
            b.save_state(out);
        }
        for c in &self.ctl {
            c.save_state(out);
        }
        for p in &self.pwm {
            p.save_state(out);
        }
        put_opt(out, self.above_since);
        out.extend([self.active, self.releasing].map(|b| b as u8 as f64));
        out.extend(self.vp_prev);
        out.extend([self.step_released as u8 as f64, self.started_at]);
        put_opt(out, self.recovered_since);
        if let Some(h) = &self.harm {
            h.save_state(out);
        }
        out.push(self.events.len() as f64);
        out.extend(self.events.iter().flat_map(|&(t, a)| [t, a as u8 as f64]));
    }

    fn load_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        for ph in &mut self.phases {
            for s in ph.state.iter_mut().flatten() {
                *s = r.bool()?;
            }
            ph.bypass_closed = r.bool()?;
        }
        self.mag_x = r.f64()?;
        self.phi_hold = r.f64()?;
        self.last_u = r.f64()?;
        r.fill(&mut self.i_prev)?;
        for s in &mut self.restarted {
            *s = r.bool()?;
        }
        self.pll.load_state(r)?;
        for b in self.filters_mut() {
            b.load_state(r)?;
        }
        for c in &mut self.ctl {
            c.load_state(r)?;
        }
        for p in &mut self.pwm {
            p.load_state(r)?;
        }
        self.above_since = r.opt()?;
        self.active = r.bool()?;
        self.releasing = r.bool()?;
        r.fill(&mut self.vp_prev)?;
        self.step_released = r.bool()?;
        self.started_at = r.f64()?;
        self.recovered_since = r.opt()?;
        if let Some(h) = &mut self.harm {
            h.load_state(r)?;
        }
        let n = r.count(1 << 20)?;
        self.events.clear();
        for _ in 0..n {
            let t = r.f64()?;
            self.events.push((t, r.bool()?));
        }
        Ok(())
    }
}

impl DvrController {
    /// The measurement filters, in a fixed order.
    fn filters(&self) -> [&TfBlock; 6] {
        [
            &self.pcc_mag,
            &self.load_mag,
            &self.pcc_d,
            &self.pcc_q,
            &self.load_d,
            &self.load_q,
        ]
    }

    fn filters_mut(&mut self) -> [&mut TfBlock; 6] {
        [
            &mut self.pcc_mag,
            &mut self.load_mag,
            &mut self.pcc_d,
            &mut self.pcc_q,
            &mut self.load_d,
            &mut self.load_q,
        ]
    }
}
