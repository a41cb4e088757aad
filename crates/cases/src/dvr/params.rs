//! The DVR case-file schema (`study = "dvr"`): every parameter of the test system, the controller, the
//! run and the acceptance criteria, with the defaults documented in `docs/test-system.md`.
//!
//! All structs deny unknown keys, so a misspelt key is an error at its file position (see
//! [`crate::case`]). Units are SI (V, A, ohm, H, F, s, Hz, VA) unless a field says otherwise.

use serde::{Deserialize, Serialize};

/// A DVR case file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DvrCase {
    /// Always `"dvr"`.
    pub study: String,
    /// A one-line description for reports.
    #[serde(default)]
    pub title: String,
    /// The netlist of the test system, relative to the case file: the runner reads it with this case's
    /// parameters as top-level `.param` overrides (mapping: `docs/test-system.md`).
    #[serde(default)]
    pub netlist: Option<String>,
    /// `netlist` resolved against the case file's folder (set by [`crate::dvr::load`]).
    #[serde(skip)]
    pub netlist_path: Option<std::path::PathBuf>,
    /// Simulation settings.
    #[serde(default)]
    pub sim: SimSection,
    /// Upstream network (source, transformers, lines, feeder 2).
    #[serde(default)]
    pub network: NetworkSection,
    /// The fault at the PCC.
    pub fault: FaultSection,
    /// The sensitive load behind the DVR.
    #[serde(default)]
    pub load: LoadSection,
    /// The DVR power stage.
    #[serde(default)]
    pub dvr: DvrSection,
    /// The DVR controller.
    #[serde(default)]
    pub controller: ControllerSection,
    /// The sag detector.
    #[serde(default)]
    pub detector: DetectorSection,
    /// The THD window.
    pub thd: ThdSection,
    /// Acceptance criteria (absent: the case is run but not checked).
    #[serde(default)]
    pub criteria: Option<CriteriaSection>,
    /// The thesis's figures for this case (shown beside ours in the report).
    #[serde(default)]
    pub thesis: Option<ThesisSection>,
}

/// Simulation settings.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSection {
    /// Network time step, s.
    pub dt: f64,
    /// End time, s.
    pub t_stop: f64,
    /// Waveform files keep every `decimation`-th step.
    pub decimation: u32,
    /// Extra probes written to the waveform files: `v(node)`, `v(n1,n2)` or `i(element)`.
    pub probes: Vec<String>,
    /// Save the run state at `save_at` to this state file (relative to the working folder; see
    /// `docs/cases.md`, snapshots).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub save_state: Option<String>,
    /// The time of `save_state`, s (rounded to the step grid).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub save_at: Option<f64>,
    /// Continue from this state file (saved by `save_state` from this case, other settings may
    /// differ where the state allows) instead of starting at t = 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_state: Option<String>,
    /// How the run starts: `"rest"` (from zero: the thesis's start-up transient; the default) or
    /// `"steady"` (the periodic steady state of the network with the DVR idle: the bypass
    /// switches closed, the inverters' IGBTs off; `emt_core::Simulation::start_steady_with`).
    #[serde(skip_serializing_if = "is_rest")]
    pub init: String,
}

/// Whether `init` is the default start (left out of the serialised case, which is then as before).
fn is_rest(init: &str) -> bool {
    init == "rest"
}

impl Default for SimSection {
    fn default() -> Self {
        SimSection {
            dt: 1e-6,
            t_stop: 1.1,
            decimation: 20,
            probes: Vec::new(),
            save_state: None,
            save_at: None,
            load_state: None,
            init: "rest".into(),
        }
    }
}

/// The upstream network, ratings and impedances (defaults: `docs/test-system.md`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkSection {
    /// Frequency, Hz.
    pub f: f64,
    /// Source line-to-line voltage, V rms.
    pub source_vll: f64,
    /// Source short-circuit power, VA.
    pub source_scl: f64,
    /// Source X/R ratio.
    pub source_xr: f64,
    /// Three-winding transformer rating, VA.
    pub t1_s: f64,
    /// Its per-winding resistance and leakage reactance, pu on its own rating.
    pub t1_r_pu: f64,
    /// See `t1_r_pu`.
    pub t1_x_pu: f64,
    /// 115 kV voltage, V rms line-to-line.
    pub hv_vll: f64,
    /// Line length, km.
    pub line_km: f64,
    /// Line resistance, ohm/km.
    pub line_r_km: f64,
    /// Line reactance at `f`, ohm/km.
    pub line_x_km: f64,
    /// 115/11 kV transformer rating, VA.
    pub t2_s: f64,
    /// Its per-winding resistance and leakage reactance, pu.
    pub t2_r_pu: f64,
    /// See `t2_r_pu`.
    pub t2_x_pu: f64,
    /// Magnetising resistance and reactance of every transformer, pu.
    pub xfmr_m_pu: f64,
    /// Distribution voltage, V rms line-to-line.
    pub mv_vll: f64,
    /// Feeder-2 load, VA.
    pub load2_s: f64,
    /// Feeder-2 load power factor (lagging).
    pub load2_pf: f64,
}

impl Default for NetworkSection {
    fn default() -> Self {
        NetworkSection {
            f: 50.0,
            source_vll: 13e3,
            source_scl: 1000e6,
            source_xr: 10.0,
            t1_s: 100e6,
            t1_r_pu: 0.002,
            t1_x_pu: 0.04,
            hv_vll: 115e3,
            line_km: 20.0,
            line_r_km: 0.1,
            line_x_km: 0.4,
            t2_s: 15e6,
            t2_r_pu: 0.002,
            t2_x_pu: 0.05,
            xfmr_m_pu: 500.0,
            mv_vll: 11e3,
            load2_s: 3e6,
            load2_pf: 0.9,
        }
    }
}

/// The PCC fault: three phases to ground, each through `resistance`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    /// Fault resistance per phase, ohm.
    pub resistance: f64,
    /// Breaker closing time, s.
    pub start: f64,
    /// Breaker opening time, s (opens at the next current zero of each phase).
    pub end: f64,
}

/// Sensitive-load kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadKind {
    /// Star-grounded series RL at power factor angle `pf_deg`.
    Rl,
    /// Six-diode bridge with a DC-side LC filter and a resistor.
    Rectifier,
}

/// The sensitive load.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadSection {
    /// `"rl"` or `"rectifier"`.
    pub kind: LoadKind,
    /// RL load apparent power at nominal voltage, VA.
    pub s: f64,
    /// RL load power-factor angle, degrees (lagging).
    pub pf_deg: f64,
    /// Rectifier DC-side series inductance, H.
    pub rect_ldc: f64,
    /// Rectifier DC-side capacitance, F.
    pub rect_cdc: f64,
    /// Rectifier DC load resistance, ohm (absent: the value that takes `s` watts at the ideal DC voltage).
    pub rect_rdc: Option<f64>,
}

impl Default for LoadSection {
    fn default() -> Self {
        LoadSection {
            kind: LoadKind::Rl,
            s: 0.4e6,
            pf_deg: 45.0,
            rect_ldc: 0.5,
            rect_cdc: 5e-6,
            rect_rdc: None,
        }
    }
}

/// The DVR power stage (per phase: cascaded H-bridge, LC filter, injection transformer, bypass switch).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DvrSection {
    /// Total DC voltage per phase (sum over the cells), V.
    pub vdc: f64,
    /// H-bridge cells per phase (>= 1; the issue asks for >= 2).
    pub cells: u32,
    /// Carrier frequency of each cell, Hz (phase-shifted carriers give 2*cells*carrier_hz at the output).
    pub carrier_hz: f64,
    /// Injection-transformer turns ratio, line side : inverter side.
    pub ratio: f64,
    /// Injection-transformer rating per phase, VA (sets its leakage and magnetising branch).
    pub xfmr_s: f64,
    /// Its leakage reactance, pu (split equally between the windings).
    pub xfmr_x_pu: f64,
    /// Its winding resistance, pu (each winding).
    pub xfmr_r_pu: f64,
    /// Filter inductance, H (line side, thesis Table 5.1).
    pub lf: f64,
    /// Filter series resistance, ohm (thesis Table 5.1).
    pub rf: f64,
    /// Filter capacitance, F (thesis Table 5.1).
    pub cf: f64,
    /// IGBT and diode on-resistance, ohm.
    pub ron: f64,
}

impl Default for DvrSection {
    fn default() -> Self {
        DvrSection {
            vdc: 1800.0,
            cells: 3,
            carrier_hz: 1000.0,
            ratio: 6.0,
            xfmr_s: 0.25e6,
            xfmr_x_pu: 0.002,
            xfmr_r_pu: 0.001,
            lf: 3e-3,
            rf: 1.0,
            cf: 20e-6,
            ron: 1e-3,
        }
    }
}

/// Controller kinds (the magnitude or dq controller).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Internal model control designed from the LC-filter model.
    Imc,
    /// PI tuned by maximising the integral gain subject to a maximum-sensitivity bound.
    Pi,
}

impl ControllerKind {
    /// `"imc"` or `"pi"`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Imc => "imc",
            ControllerKind::Pi => "pi",
        }
    }
}

/// Control schemes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scheme {
    /// The thesis's scheme: load-voltage magnitude error -> controller -> angle delta of fixed-amplitude
    /// reference sinusoids.
    Delta,
    /// In-phase compensation: PLL-synchronised feed-forward of the missing voltage plus dq feedback.
    Reference,
}

impl Scheme {
    /// `"delta"` or `"reference"`.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Delta => "delta",
            Scheme::Reference => "reference",
        }
    }
}

/// The DVR controller.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `"imc"` (default) or `"pi"`.
    pub kind: ControllerKind,
    /// `"delta"` (the thesis's, default) or `"reference"`.
    pub scheme: Scheme,
    /// IMC filter time constant, s.
    pub lambda: f64,
    /// IMC filter order (2, as in the thesis).
    pub order: u32,
    /// PI: explicit proportional gain (absent: tuned, see `pi_ms`).
    pub kp: Option<f64>,
    /// PI: explicit integral gain, 1/s (absent: tuned).
    pub ki: Option<f64>,
    /// PI tuning: the largest integral gain whose nominal loop keeps the maximum sensitivity below this.
    pub pi_ms: f64,
    /// Delta scheme: amplitude of the reference sinusoids, as a fraction of the inverter's linear range
    /// (with `feedforward`, the largest amplitude the feed-forward may ask for is the full range).
    pub m: f64,
    /// Delta scheme: feed the measured PCC phasor forward (default): the injection's amplitude is the
    /// one that gives the magnitude target with the injection at `ff_angle_deg` ahead of the PCC
    /// phasor, and its angle follows the PCC phase, the controller's delta correcting both; `false` is
    /// the thesis's fixed amplitude `m` (the injection then does not follow the PCC's recovery).
    pub feedforward: bool,
    /// Delta scheme with `feedforward`: the injection's angle ahead of the PCC phasor, degrees (0 < x < 180).
    pub ff_angle_deg: f64,
    /// Delta scheme with `feedforward`: gain of the outer integral loop on the magnitude target, 1/s
    /// (holds the load at 1 pu where delta has no authority: interruptions); 0 disables it.
    pub magnitude_ki: f64,
    /// Active damping: virtual series resistance in the filter-inductor branch, ohm (0 disables it).
    pub virtual_r: f64,
    /// Selective harmonic compensation: the harmonic orders (each 2 or more) that get a resonant term
    /// on each phase's load-voltage error, added to the modulation reference (empty, the default: none;
    /// `--set controller.harmonics=5,7,11,13` or a TOML array). See `crate::dvr::harmonics`.
    #[serde(deserialize_with = "orders")]
    pub harmonics: Vec<u32>,
    /// Gain of each resonant term at its harmonic (the loop gain there is this times the plant's).
    pub harmonic_gain: f64,
    /// Half-bandwidth of each resonant term, rad/s.
    pub harmonic_wc: f64,
    /// Time constant of the voltage-magnitude measurement filter (delta scheme), s.
    pub meas_tau: f64,
    /// Time constant of the dq measurement filters (reference scheme), s.
    pub dq_tau: f64,
    /// PLL natural frequency, Hz (damping 0.707).
    pub pll_hz: f64,
    /// Control sample period, s: the measurements, PLL, detector and control law run at these instants
    /// only (rounded to a whole number of network steps, at least one); the modulator's reference is
    /// the sinusoid they set, continuous in time in between.
    pub ts: f64,
}

impl Default for ControllerSection {
    fn default() -> Self {
        ControllerSection {
            kind: ControllerKind::Imc,
            scheme: Scheme::Delta,
            lambda: 1e-4,
            order: 2,
            kp: None,
            ki: None,
            pi_ms: 1.4,
            m: 0.9,
            feedforward: true,
            ff_angle_deg: 20.0,
            magnitude_ki: 100.0,
            virtual_r: 11.0,
            harmonics: Vec::new(),
            harmonic_gain: 8.0,
            harmonic_wc: 7.0,
            meas_tau: 1e-3,
            dq_tau: 1e-4,
            pll_hz: 20.0,
            ts: 1e-5,
        }
    }
}

/// Harmonic orders as a TOML array of integers or a comma-separated string (`"5,7,11,13"`, what a
/// `--set controller.harmonics=5,7,11,13` gives).
fn orders<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<u32>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Orders {
        One(u32),
        List(Vec<u32>),
        Text(String),
    }
    match Orders::deserialize(d)? {
        Orders::One(h) => Ok(vec![h]),
        Orders::List(v) => Ok(v),
        Orders::Text(t) => t
            .split(',')
            .map(str::trim)
            .filter(|x| !x.is_empty())
            .map(|x| {
                x.parse::<u32>().map_err(|_| {
                    serde::de::Error::custom(format!(
                        "harmonic order `{x}` is not a whole number (expected e.g. \"5,7,11,13\")"
                    ))
                })
            })
            .collect(),
    }
}

/// The sag detector on the PCC voltage magnitude.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorSection {
    /// Start injecting below this magnitude, pu.
    pub threshold: f64,
    /// Stop once the PCC is above this magnitude for `release_hold` seconds, pu.
    pub release: f64,
    /// See `release`, s.
    pub release_hold: f64,
    /// Release on the measured recovery: while injecting (and at least one cycle after the start), a
    /// step of at least this much (pu of the nominal phase peak) in one PCC phase voltage between two
    /// control samples (a breaker pole opening) releases the DVR at once, before the magnitude has
    /// been above `release` for `release_hold`. Default 0.3 (issue 21: it keeps the clearing swell of
    /// the sag cases below 1.25 pu); 0 is off (the release on the magnitude alone).
    pub release_step_pu: f64,
    /// Time constant of the PCC magnitude filter, s.
    pub tau: f64,
}

impl Default for DetectorSection {
    fn default() -> Self {
        DetectorSection {
            threshold: 0.9,
            release: 0.95,
            release_hold: 2e-3,
            release_step_pu: 0.3,
            tau: 0.3e-3,
        }
    }
}

/// The THD window (powergui: N whole cycles from `start`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ThdSection {
    /// Window start, s.
    pub start: f64,
    /// Window length, cycles of the fundamental.
    pub cycles: usize,
    /// `"powergui"` (default) or `"harmonic"`.
    #[serde(default = "default_mode")]
    pub mode: String,
}

fn default_mode() -> String {
    "powergui".into()
}

/// Acceptance criteria.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CriteriaSection {
    /// Load-voltage THD of every phase below this, %.
    pub thd_percent_max: Option<f64>,
    /// Load-voltage fundamental in the window at least this, pu.
    pub load_voltage_pu_min: Option<f64>,
    /// Response time below this, ms.
    pub response_time_ms_max: Option<f64>,
    /// Every excursion of the load voltage after the start-up inside the ITI (CBEMA) curve (default
    /// true; see `crate::dvr::itic`).
    #[serde(default = "yes")]
    pub itic: bool,
}

fn yes() -> bool {
    true
}

/// The thesis's published figures for a case.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ThesisSection {
    /// Figure number(s).
    pub figure: String,
    /// THD, %.
    pub thd_percent: f64,
    /// The powergui "Fundamental" in the figure, pu.
    pub fundamental_pu: f64,
    /// Load voltage stated in the text, pu (absent when the text gives none).
    pub load_voltage_pu: Option<f64>,
    /// Response time stated in the text ("less than"), ms.
    pub response_time_ms: Option<f64>,
}
