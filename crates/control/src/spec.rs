//! Case-file (serde) descriptions of blocks and controllers, the registry that builds them, and
//! [`Diagram`]: a controller made of named blocks wired by name.
//!
//! A case selects a controller by `kind` without code changes, e.g. in TOML
//! `controller = { kind = "pi", kp = 0.5, ki = 200.0 }` or
//! `controller = { kind = "imc", plant_num = [1.667e7], plant_den = [1, 333.3, 1.667e7], lambda = 1e-4 }`.
//! Adding a block = one implementation + one [`BlockKind`] variant + one arm in [`BlockKind::build`].

use crate::block::{Block, MultiBlock, Siso};
use crate::blocks::{
    Gain, Integrator, LowPass, RateLimiter, Saturation, Sum, TfBlock, TransportDelay,
};
use crate::imc::{lc_filter_plant, ImcBlock, ImcDesign, ImcStructure};
use crate::pid::{Pid, PidGains, PidOptions};
use crate::pwm::{CarrierPwm, LevelShift, PwmKind};
use crate::signal::{
    InverseParkBlock, OneCycleRms, ParkBlock, Pll, PllParams, SagDetector, SpaceVectorMagnitude,
};
use crate::tf::{Discretisation, Tf};
use crate::tuning::{imc_pid, ImcPidForm};
use crate::ControlError;
use serde::{Deserialize, Serialize};

fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}
fn inf() -> f64 {
    f64::INFINITY
}

/// Discretisation method name in case files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MethodName {
    /// Bilinear transform (optionally prewarped with `prewarp_rad_s`).
    #[default]
    Tustin,
    /// Zero-order hold.
    Zoh,
}

fn discretisation(m: MethodName, prewarp: Option<f64>) -> Discretisation {
    match (m, prewarp) {
        (MethodName::Tustin, None) => Discretisation::Tustin,
        (MethodName::Tustin, Some(w)) => Discretisation::TustinPrewarp { prewarp_rad_s: w },
        (MethodName::Zoh, _) => Discretisation::Zoh,
    }
}

/// Modulator name in case files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModulatorName {
    /// Bipolar sine-triangle.
    Bipolar,
    /// Unipolar sine-triangle.
    Unipolar,
    /// Phase-shifted carriers for `cells` H-bridges.
    PhaseShifted,
    /// Level-shifted, phase disposition.
    Pd,
    /// Level-shifted, phase opposition disposition.
    Pod,
    /// Level-shifted, alternate phase opposition disposition.
    Apod,
}

/// One block (or a whole SISO controller) as written in a case file, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BlockKind {
    /// `y = k u`.
    Gain {
        /// Gain.
        k: f64,
    },
    /// `y = Σ sign_i u_i`.
    Sum {
        /// One sign (+1/-1) per input.
        signs: Vec<f64>,
    },
    /// Clamp to `[lo, hi]`.
    Saturation {
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// Slew-rate limiter.
    RateLimiter {
        /// Rising rate (units/s).
        rise: f64,
        /// Falling rate (units/s).
        fall: f64,
        /// Initial output.
        #[serde(default)]
        y0: f64,
    },
    /// First-order low-pass `1/(tau s + 1)`.
    LowPass {
        /// Time constant (s).
        tau: f64,
    },
    /// Transport delay.
    Delay {
        /// Delay (s).
        delay: f64,
        /// Output before the buffer fills.
        #[serde(default)]
        initial: f64,
    },
    /// Clamped integrator `k ∫ u dt`.
    Integrator {
        /// Gain (1/s).
        k: f64,
        /// Lower limit.
        #[serde(default = "neg_inf")]
        lo: f64,
        /// Upper limit.
        #[serde(default = "inf")]
        hi: f64,
        /// Initial output.
        #[serde(default)]
        y0: f64,
    },
    /// Continuous transfer function `num/den` (descending powers of s), discretised.
    Tf {
        /// Numerator coefficients.
        num: Vec<f64>,
        /// Denominator coefficients.
        den: Vec<f64>,
        /// Discretisation.
        #[serde(default)]
        method: MethodName,
        /// Tustin prewarp frequency (rad/s).
        #[serde(default)]
        prewarp_rad_s: Option<f64>,
    },
    /// PI controller `kp + ki/s` with limits and anti-windup. Input: error.
    Pi {
        /// Proportional gain.
        kp: f64,
        /// Integral gain (1/s).
        ki: f64,
        /// Lower output limit.
        #[serde(default = "neg_inf")]
        u_min: f64,
        /// Upper output limit.
        #[serde(default = "inf")]
        u_max: f64,
    },
    /// PID controller (parallel: kp/ki/kd, or ideal: kc/ti/td), derivative filter `tf`. Input: error.
    Pid {
        /// Parallel proportional gain.
        #[serde(default)]
        kp: Option<f64>,
        /// Parallel integral gain (1/s).
        #[serde(default)]
        ki: Option<f64>,
        /// Parallel derivative gain (s).
        #[serde(default)]
        kd: Option<f64>,
        /// Ideal-form gain.
        #[serde(default)]
        kc: Option<f64>,
        /// Ideal-form integral time (s).
        #[serde(default)]
        ti: Option<f64>,
        /// Ideal-form derivative time (s).
        #[serde(default)]
        td: Option<f64>,
        /// Derivative filter time constant (s).
        #[serde(default)]
        tf: f64,
        /// Lower output limit.
        #[serde(default = "neg_inf")]
        u_min: f64,
        /// Upper output limit.
        #[serde(default = "inf")]
        u_max: f64,
    },
    /// IMC controller from a rational plant with optional dead time. Input: error.
    Imc {
        /// Plant numerator (descending powers of s).
        plant_num: Vec<f64>,
        /// Plant denominator.
        plant_den: Vec<f64>,
        /// Plant dead time (s).
        #[serde(default)]
        delay: f64,
        /// Filter time constant λ (s).
        lambda: f64,
        /// Filter order (default: minimum for a proper q).
        #[serde(default)]
        order: Option<usize>,
        /// IMC structure or equivalent feedback controller.
        #[serde(default)]
        structure: ImcStructure,
        /// Lower output limit.
        #[serde(default = "neg_inf")]
        u_min: f64,
        /// Upper output limit.
        #[serde(default = "inf")]
        u_max: f64,
    },
    /// IMC controller for the LC output filter (L in series with R, C across the output).
    ImcLc {
        /// Filter inductance (H).
        l: f64,
        /// Series resistance (ohm).
        r: f64,
        /// Filter capacitance (F).
        c: f64,
        /// Filter time constant λ (s).
        lambda: f64,
        /// Filter order (default 2).
        #[serde(default)]
        order: Option<usize>,
        /// IMC structure or equivalent feedback controller.
        #[serde(default)]
        structure: ImcStructure,
        /// Lower output limit.
        #[serde(default = "neg_inf")]
        u_min: f64,
        /// Upper output limit.
        #[serde(default = "inf")]
        u_max: f64,
    },
    /// IMC-PID (Rivera-Morari-Skogestad) from a FOPDT model, realised as a PID block. Input: error.
    ImcPid {
        /// Process gain.
        k: f64,
        /// Time constant (s).
        tau: f64,
        /// Dead time (s).
        theta: f64,
        /// Filter time constant λ (s).
        lambda: f64,
        /// `pi`, `pid` or `pid-filter`.
        #[serde(default = "default_form")]
        form: ImcPidForm,
        /// Lower output limit.
        #[serde(default = "neg_inf")]
        u_min: f64,
        /// Upper output limit.
        #[serde(default = "inf")]
        u_max: f64,
    },
    /// SRF-PLL: inputs a, b, c; outputs theta, omega, d, q.
    Pll {
        /// Nominal frequency (Hz).
        f_nominal: f64,
        /// Loop natural frequency (rad/s).
        wn: f64,
        /// Loop damping.
        #[serde(default = "default_zeta")]
        zeta: f64,
        /// Initial angle (rad).
        #[serde(default)]
        theta0: f64,
    },
    /// abc -> dq0: inputs a, b, c, theta; outputs d, q, 0.
    Park,
    /// dq0 -> abc: inputs d, q, 0, theta; outputs a, b, c.
    InversePark,
    /// Space-vector magnitude: inputs a, b, c; output |v|.
    SpaceVector,
    /// One-cycle sliding RMS.
    Rms {
        /// Fundamental frequency (Hz).
        f: f64,
    },
    /// Sag detector with hysteresis: output 1 during a sag.
    SagDetector {
        /// Threshold (input units).
        threshold: f64,
        /// Hysteresis (input units).
        #[serde(default)]
        hysteresis: f64,
    },
    /// Carrier PWM: input reference; outputs gate states then the level.
    Pwm {
        /// Modulator.
        modulator: ModulatorName,
        /// Carrier frequency (Hz).
        fc: f64,
        /// Number of H-bridge cells (phase-shifted and level-shifted).
        #[serde(default = "one")]
        cells: usize,
    },
}

fn default_form() -> ImcPidForm {
    ImcPidForm::Pid
}
fn default_zeta() -> f64 {
    std::f64::consts::FRAC_1_SQRT_2
}
fn one() -> usize {
    1
}

/// A SISO controller selected by `kind` in a case file (any single-input single-output [`BlockKind`]).
pub type ControllerSpec = BlockKind;

impl BlockKind {
    /// The `kind` string as written in case files.
    pub fn name(&self) -> &'static str {
        match self {
            BlockKind::Gain { .. } => "gain",
            BlockKind::Sum { .. } => "sum",
            BlockKind::Saturation { .. } => "saturation",
            BlockKind::RateLimiter { .. } => "rate-limiter",
            BlockKind::LowPass { .. } => "low-pass",
            BlockKind::Delay { .. } => "delay",
            BlockKind::Integrator { .. } => "integrator",
            BlockKind::Tf { .. } => "tf",
            BlockKind::Pi { .. } => "pi",
            BlockKind::Pid { .. } => "pid",
            BlockKind::Imc { .. } => "imc",
            BlockKind::ImcLc { .. } => "imc-lc",
            BlockKind::ImcPid { .. } => "imc-pid",
            BlockKind::Pll { .. } => "pll",
            BlockKind::Park => "park",
            BlockKind::InversePark => "inverse-park",
            BlockKind::SpaceVector => "space-vector",
            BlockKind::Rms { .. } => "rms",
            BlockKind::SagDetector { .. } => "sag-detector",
            BlockKind::Pwm { .. } => "pwm",
        }
    }

    /// Build a single-input single-output block with sample period `ts` (s); multi-input kinds
    /// (sum, pll, park, pwm...) are an error here (use [`BlockKind::build`]).
    pub fn build_siso(&self, ts: f64) -> Result<Box<dyn Block>, ControlError> {
        let b: Box<dyn Block> = match self {
            BlockKind::Gain { k } => Box::new(Gain::new(*k, ts)?),
            BlockKind::Saturation { lo, hi } => Box::new(Saturation::new(*lo, *hi, ts)?),
            BlockKind::RateLimiter { rise, fall, y0 } => {
                Box::new(RateLimiter::new(*rise, *fall, *y0, ts)?)
            }
            BlockKind::LowPass { tau } => Box::new(LowPass::new(*tau, ts)?),
            BlockKind::Delay { delay, initial } => {
                Box::new(TransportDelay::new(*delay, *initial, ts)?)
            }
            BlockKind::Integrator { k, lo, hi, y0 } => {
                Box::new(Integrator::new(*k, *lo, *hi, *y0, ts)?)
            }
            BlockKind::Tf {
                num,
                den,
                method,
                prewarp_rad_s,
            } => Box::new(TfBlock::new(
                &Tf::new(num, den)?,
                ts,
                discretisation(*method, *prewarp_rad_s),
            )?),
            BlockKind::Pi {
                kp,
                ki,
                u_min,
                u_max,
            } => Box::new(Pid::pi(*kp, *ki, *u_min, *u_max, ts)?),
            BlockKind::Pid {
                kp,
                ki,
                kd,
                kc,
                ti,
                td,
                tf,
                u_min,
                u_max,
            } => {
                let gains = match (kp.is_some() || ki.is_some() || kd.is_some(), kc.is_some()) {
                    (true, false) => PidGains::Parallel {
                        kp: kp.unwrap_or(0.0),
                        ki: ki.unwrap_or(0.0),
                        kd: kd.unwrap_or(0.0),
                    },
                    (false, true) => PidGains::Ideal {
                        kc: kc.unwrap_or(0.0),
                        ti: ti.unwrap_or(f64::INFINITY),
                        td: td.unwrap_or(0.0),
                    },
                    _ => {
                        return Err(ControlError::Spec {
                            block: "pid".into(),
                            reason: "give either kp/ki/kd (parallel form) or kc/ti/td (ideal form)"
                                .into(),
                        })
                    }
                };
                let opt = PidOptions {
                    tf: *tf,
                    u_min: *u_min,
                    u_max: *u_max,
                    i0: 0.0,
                };
                Box::new(Pid::new(gains, opt, ts)?)
            }
            BlockKind::Imc {
                plant_num,
                plant_den,
                delay,
                lambda,
                order,
                structure,
                u_min,
                u_max,
            } => {
                let g = Tf::new(plant_num, plant_den)?;
                let d = ImcDesign::new(&g, *delay, *lambda, *order)?;
                Box::new(ImcBlock::new(
                    &d,
                    ts,
                    *structure,
                    Discretisation::Tustin,
                    *u_min,
                    *u_max,
                )?)
            }
            BlockKind::ImcLc {
                l,
                r,
                c,
                lambda,
                order,
                structure,
                u_min,
                u_max,
            } => {
                let g = lc_filter_plant(*l, *r, *c)?;
                let d = ImcDesign::new(&g, 0.0, *lambda, *order)?;
                Box::new(ImcBlock::new(
                    &d,
                    ts,
                    *structure,
                    Discretisation::Tustin,
                    *u_min,
                    *u_max,
                )?)
            }
            BlockKind::ImcPid {
                k,
                tau,
                theta,
                lambda,
                form,
                u_min,
                u_max,
            } => {
                let t = imc_pid(*k, *tau, *theta, *lambda, *form)?;
                let gains = PidGains::Ideal {
                    kc: t.kc,
                    ti: t.ti,
                    td: t.td,
                };
                let opt = PidOptions {
                    tf: t.tf,
                    u_min: *u_min,
                    u_max: *u_max,
                    i0: 0.0,
                };
                Box::new(Pid::new(gains, opt, ts)?)
            }
            BlockKind::SagDetector {
                threshold,
                hysteresis,
            } => Box::new(SagDetector::new(*threshold, *hysteresis, ts)?),
            BlockKind::Rms { f } => Box::new(OneCycleRms::new(*f, ts)?),
            other => {
                return Err(ControlError::Spec {
                    block: other.name().into(),
                    reason: "is not a single-input single-output block".into(),
                })
            }
        };
        Ok(b)
    }

    /// Build any block as a [`MultiBlock`] with sample period `ts` (s).
    pub fn build(&self, ts: f64) -> Result<Box<dyn MultiBlock>, ControlError> {
        let b: Box<dyn MultiBlock> = match self {
            BlockKind::Sum { signs } => Box::new(Sum::new(signs, ts)?),
            BlockKind::Pll {
                f_nominal,
                wn,
                zeta,
                theta0,
            } => Box::new(Pll::new(
                PllParams::from_bandwidth(*f_nominal, *wn, *zeta),
                *theta0,
                ts,
            )?),
            BlockKind::Park => Box::new(ParkBlock::new(ts)?),
            BlockKind::InversePark => Box::new(InverseParkBlock::new(ts)?),
            BlockKind::SpaceVector => Box::new(SpaceVectorMagnitude::new(ts)?),
            BlockKind::Pwm {
                modulator,
                fc,
                cells,
            } => {
                let n = *cells;
                let kind = match modulator {
                    ModulatorName::Bipolar => PwmKind::Bipolar,
                    ModulatorName::Unipolar => PwmKind::Unipolar,
                    ModulatorName::PhaseShifted => PwmKind::PhaseShifted { n },
                    ModulatorName::Pd => PwmKind::LevelShifted {
                        n,
                        shift: LevelShift::Pd,
                    },
                    ModulatorName::Pod => PwmKind::LevelShifted {
                        n,
                        shift: LevelShift::Pod,
                    },
                    ModulatorName::Apod => PwmKind::LevelShifted {
                        n,
                        shift: LevelShift::Apod,
                    },
                };
                Box::new(CarrierPwm::new(kind, *fc, ts)?)
            }
            siso => Box::new(Siso(BoxedBlock(siso.build_siso(ts)?))),
        };
        Ok(b)
    }
}

/// Newtype so a boxed [`Block`] can sit in [`Siso`].
struct BoxedBlock(Box<dyn Block>);

impl Block for BoxedBlock {
    fn step(&mut self, u: f64) -> f64 {
        self.0.step(u)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
    fn ts(&self) -> f64 {
        self.0.ts()
    }
}

/// One named block in a [`DiagramSpec`] with the names of the signals it reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockSpec {
    /// Unique block name.
    pub name: String,
    /// Input signals: an external input name, `block` (its output 0) or `block.k` (output k).
    #[serde(default)]
    pub inputs: Vec<String>,
    /// The block.
    #[serde(flatten)]
    pub kind: BlockKind,
}

/// A controller made of named blocks wired by name (case-file form).
///
/// Blocks are evaluated in the order written; an input that names a block later in the list (or the
/// block itself) reads that block's output from the previous sample (an implicit unit delay), which
/// is how feedback loops inside a controller are written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagramSpec {
    /// Sample period (s).
    pub ts: f64,
    /// Names of the external inputs (measurements, references), in the order `step` receives them.
    pub inputs: Vec<String>,
    /// The blocks.
    pub blocks: Vec<BlockSpec>,
    /// Signals exposed as the diagram's outputs, in order.
    pub outputs: Vec<String>,
}

#[derive(Debug, Clone, Copy)]
enum Src {
    Ext(usize),
    Out(usize),
}

/// A built block diagram; `step` never allocates.
pub struct Diagram {
    blocks: Vec<Box<dyn MultiBlock>>,
    wires: Vec<Vec<Src>>,
    offsets: Vec<usize>,
    values: Vec<f64>,
    inbuf: Vec<f64>,
    outputs: Vec<Src>,
    n_ext: usize,
    ts: f64,
}

impl DiagramSpec {
    /// Build the diagram: every block, every wire checked (unknown names, arity).
    pub fn build(&self) -> Result<Diagram, ControlError> {
        crate::error::check_ts(self.ts)?;
        let mut blocks = Vec::with_capacity(self.blocks.len());
        let mut offsets = Vec::with_capacity(self.blocks.len());
        let mut total = 0;
        for (i, b) in self.blocks.iter().enumerate() {
            if self.blocks[..i].iter().any(|o| o.name == b.name) || self.inputs.contains(&b.name) {
                return Err(ControlError::Spec {
                    block: b.name.clone(),
                    reason: "duplicate name".into(),
                });
            }
            let built = b.kind.build(self.ts).map_err(|e| ControlError::Spec {
                block: b.name.clone(),
                reason: e.to_string(),
            })?;
            if built.n_inputs() != b.inputs.len() {
                return Err(ControlError::Spec {
                    block: b.name.clone(),
                    reason: format!(
                        "kind `{}` takes {} inputs, {} given",
                        b.kind.name(),
                        built.n_inputs(),
                        b.inputs.len()
                    ),
                });
            }
            offsets.push(total);
            total += built.n_outputs();
            blocks.push(built);
        }
        let resolve = |who: &str, sig: &str| -> Result<Src, ControlError> {
            if let Some(k) = self.inputs.iter().position(|n| n == sig) {
                return Ok(Src::Ext(k));
            }
            let (name, port) = match sig.rsplit_once('.') {
                Some((n, p)) if p.chars().all(|c| c.is_ascii_digit()) && !p.is_empty() => {
                    (n, p.parse::<usize>().unwrap_or(usize::MAX))
                }
                _ => (sig, 0),
            };
            let bi = self
                .blocks
                .iter()
                .position(|b| b.name == name)
                .ok_or_else(|| ControlError::Spec {
                    block: who.to_string(),
                    reason: format!("unknown signal `{sig}` (not an input nor a block)"),
                })?;
            if port >= blocks[bi].n_outputs() {
                return Err(ControlError::Spec {
                    block: who.to_string(),
                    reason: format!(
                        "`{name}` has {} outputs; `{sig}` does not exist",
                        blocks[bi].n_outputs()
                    ),
                });
            }
            Ok(Src::Out(offsets[bi] + port))
        };
        let mut wires = Vec::with_capacity(self.blocks.len());
        for b in &self.blocks {
            wires.push(
                b.inputs
                    .iter()
                    .map(|s| resolve(&b.name, s))
                    .collect::<Result<Vec<_>, _>>()?,
            );
        }
        let outputs = self
            .outputs
            .iter()
            .map(|s| resolve("outputs", s))
            .collect::<Result<Vec<_>, _>>()?;
        let max_in = blocks.iter().map(|b| b.n_inputs()).max().unwrap_or(0);
        Ok(Diagram {
            blocks,
            wires,
            offsets,
            values: vec![0.0; total],
            inbuf: vec![0.0; max_in],
            outputs,
            n_ext: self.inputs.len(),
            ts: self.ts,
        })
    }
}

impl Diagram {
    /// Number of external inputs.
    pub fn n_inputs(&self) -> usize {
        self.n_ext
    }
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }
    /// Sample period (s).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// One sample: external inputs in, diagram outputs out.
    pub fn step(&mut self, ext: &[f64], out: &mut [f64]) {
        for (bi, b) in self.blocks.iter_mut().enumerate() {
            let n_in = self.wires[bi].len();
            for (k, src) in self.wires[bi].iter().enumerate() {
                self.inbuf[k] = match *src {
                    Src::Ext(i) => ext[i],
                    Src::Out(j) => self.values[j],
                };
            }
            let off = self.offsets[bi];
            let n_out = b.n_outputs();
            b.step_multi(&self.inbuf[..n_in], &mut self.values[off..off + n_out]);
        }
        for (o, src) in out.iter_mut().zip(&self.outputs) {
            *o = match *src {
                Src::Ext(i) => ext[i],
                Src::Out(j) => self.values[j],
            };
        }
    }

    /// Reset every block and clear the stored signals.
    pub fn reset(&mut self) {
        for b in &mut self.blocks {
            b.reset_multi();
        }
        self.values.fill(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct Case {
        controller: ControllerSpec,
    }

    #[test]
    fn case_file_selects_kind_without_code_changes() {
        let pi: Case = toml::from_str("controller = { kind = \"pi\", kp = 2, ki = 10.0 }").unwrap();
        let imc: Case = toml::from_str(
            "[controller]\nkind = \"imc-lc\"\nl = 3e-3\nr = 1.0\nc = 20e-6\nlambda = 1e-4\nstructure = \"feedback\"",
        )
        .unwrap();
        for c in [pi.controller, imc.controller] {
            let mut b = c.build_siso(1e-5).unwrap();
            let u0 = b.step(1.0);
            assert!(u0.is_finite() && u0 > 0.0, "{} -> {u0}", c.name());
        }
        let bad = toml::from_str::<Case>("controller = { kind = \"pi\", kp = 2, ki = 1, kx = 3 }");
        assert!(bad.is_err());
        let bad = toml::from_str::<Case>("controller = { kind = \"nope\" }");
        assert!(bad.is_err());
        let imc_bad: Case = toml::from_str(
            "controller = { kind = \"imc\", plant_num = [1], plant_den = [1, -1], lambda = 1 }",
        )
        .unwrap();
        assert!(matches!(
            imc_bad.controller.build_siso(1e-3),
            Err(ControlError::UnstablePlant { .. })
        ));
    }

    #[test]
    fn lc_filter_imc_from_a_case_file_controls_the_lc_plant() {
        // The DVR use: IMC for L = 3 mH, R = 1 ohm, C = 20 uF, lambda = 1e-4 s, sampled at 5 us,
        // closing the loop on the exact ZOH LC plant: y follows 1 - (1 + t/λ) e^{-t/λ}.
        let (l, r, c, lam, ts) = (3e-3, 1.0, 20e-6, 1e-4, 5e-6);
        for structure in ["imc", "feedback"] {
            let text = format!(
                "controller = {{ kind = \"imc-lc\", l = {l:e}, r = {r:e}, c = {c:e}, lambda = {lam:e}, structure = \"{structure}\" }}"
            );
            let case: Case = toml::from_str(&text).unwrap();
            let mut ctl = case.controller.build_siso(ts).unwrap();
            let g = crate::imc::lc_filter_plant(l, r, c).unwrap();
            let mut plant = TfBlock::new(&g, ts, Discretisation::Zoh).unwrap();
            let mut y = 0.0;
            let mut worst: f64 = 0.0;
            for k in 0..400 {
                let u = ctl.step(1.0 - y);
                plant.step(u);
                y = plant.state_output();
                let t = (k + 1) as f64 * ts;
                worst = worst.max((y - (1.0 - (1.0 + t / lam) * (-t / lam).exp())).abs());
            }
            // Measured: 8.7e-5 (IMC structure, its ZOH model matches the plant exactly) and 5.7e-3
            // (feedback form: Tustin Gc does not cancel the lightly damped plant poles exactly).
            let tol = if structure == "imc" { 1e-3 } else { 1e-2 };
            assert!(worst < tol, "{structure}: worst {worst}");
        }
    }

    #[test]
    fn diagram_wires_blocks_by_name() {
        // e = r - y; u = PI(e); a first-order plant inside the diagram fed back by name (unit delay).
        let text = r#"
            ts = 1e-3
            inputs = ["r"]
            outputs = ["plant", "pi"]
            [[blocks]]
            name = "err"
            kind = "sum"
            signs = [1, -1]
            inputs = ["r", "plant"]
            [[blocks]]
            name = "pi"
            kind = "pi"
            kp = 1.0
            ki = 5.0
            inputs = ["err"]
            [[blocks]]
            name = "plant"
            kind = "tf"
            num = [1]
            den = [0.1, 1]
            method = "zoh"
            inputs = ["pi"]
        "#;
        let spec: DiagramSpec = toml::from_str(text).unwrap();
        let mut d = spec.build().unwrap();
        let mut out = [0.0; 2];
        for _ in 0..5000 {
            d.step(&[1.0], &mut out);
        }
        assert!((out[0] - 1.0).abs() < 1e-6, "{out:?}");
        let mut bad = spec.clone();
        bad.blocks[1].inputs = vec!["nothing".into()];
        assert!(matches!(bad.build(), Err(ControlError::Spec { .. })));
        let mut bad = spec.clone();
        bad.blocks[0].inputs.pop();
        assert!(bad.build().is_err());
    }
}
