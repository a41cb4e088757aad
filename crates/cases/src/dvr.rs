//! The DVR case studies of the thesis (section 5.5): the test system with a cascaded-H-bridge DVR, a
//! PCC fault (sag or interruption), an RL or rectifier load, the IMC or PI controller in the thesis's
//! delta scheme or the in-phase reference scheme; the runner returns the waveforms, the powergui THD of
//! the load voltage, the DVR metrics and the acceptance criteria as data.

// Phase loops index several parallel three-element arrays; ranges read better than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod controller;
pub mod design;
pub mod harmonics;
pub mod itic;
pub mod metrics;
pub mod network;
pub mod params;
mod snapshot;

use crate::case::CaseFile;
use crate::Error;
use controller::{DvrController, Gains};
use emt_analysis::{ChannelSpec, RowSink, ThdConfig, ThdMode, ThdResult, Waveform};
use emt_core::{Probe, RunStats, SimOptions, Simulation, Sink, SinkError};
use network::{DvrNetwork, PHASES};
pub use params::DvrCase;
use params::{LoadKind, Scheme};
use serde::Serialize;
use std::time::Instant;

/// One acceptance criterion and its outcome.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Criterion {
    /// `thd_percent`, `load_voltage_pu` or `response_time_ms`.
    pub name: String,
    /// The limit (upper for THD and response time, lower for the load voltage).
    pub limit: f64,
    /// The measured value (null: never recovered).
    pub value: Option<f64>,
    /// Whether it is met.
    pub passed: bool,
    /// `itic`: the event that sets the worst margin (absent for the other criteria, or when the load
    /// never left the band).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub event: Option<itic::Event>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Case name (file stem).
    pub case: String,
    /// `"imc"` or `"pi"`.
    pub controller: String,
    /// True for the in-phase reference scheme, false for the thesis's delta scheme.
    pub reference: bool,
    /// Largest load-voltage THD of the three phases in the window, %.
    pub thd_percent: f64,
    /// Load-voltage THD per phase [a, b, c], %.
    pub thd_percent_phases: [f64; 3],
    /// Fundamental of the phase-a load voltage in the window, pu of the nominal phase peak (the number
    /// in the thesis's FFT figures).
    pub fundamental_pu: f64,
    /// Smallest load-voltage fundamental of the three phases in the window, pu.
    pub load_voltage_pu: f64,
    /// Smallest PCC-voltage fundamental of the three phases in the window, pu.
    pub pcc_voltage_pu: f64,
    /// From fault inception until the load-voltage space vector re-enters 0.9-1.1 pu for good, ms.
    pub response_time_ms: Option<f64>,
    /// Every excursion of the load voltage outside 0.9-1.1 pu after the start-up (space vector and
    /// per-phase Urms(1/2)), checked against the ITI (CBEMA) curve ([`itic`]).
    pub itic_events: Vec<itic::Event>,
    /// The acceptance criteria.
    pub criteria: Vec<Criterion>,
    /// All criteria met.
    pub passed: bool,
    /// False when the run was stopped early ([`RunOptions::progress`] returned false, e.g. Ctrl-C): the
    /// metrics are those of the simulated part (THD null if its window was not reached, response time
    /// null if stopped before the fault ended) and `passed` is false.
    pub complete: bool,
    /// Network time steps.
    pub steps: u64,
    /// Wall time of the simulation, s.
    pub wall_time_s: f64,
    /// FNV-1a (64 bit, `0x` and 16 hex digits) of the little-endian `f64::to_bits` of every waveform
    /// sample written, row by row (time, then the channels in file order): equal hashes mean
    /// bit-identical waveforms. See [`waveform_hash`].
    pub waveform_hash: String,
}

/// FNV-1a offset basis: the hash of no samples.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// Fold the `f64::to_bits` (little-endian bytes) of `values` into the FNV-1a (64 bit) hash `h`: the
/// waveform hash of [`Summary::waveform_hash`] is this over every row `[t, channels...]` from
/// [`FNV_OFFSET`].
pub fn waveform_hash(mut h: u64, values: &[f64]) -> u64 {
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Everything a run produces.
pub struct DvrOutcome {
    /// The summary.
    pub summary: Summary,
    /// Decimated waveforms (V): load, pcc, injected, inverter output, rectifier DC, extra probes (see
    /// [`channels`]); every decimated row from [`run`], a thinned copy from [`run_with`] with `keep_rows`.
    pub waveforms: Waveform,
    /// Load-voltage THD analyses of phases a, b, c.
    pub thd: [ThdResult; 3],
    /// Full-rate load voltage of phase a in the THD window (time s, V), for the spectrum figure.
    pub window: (Vec<f64>, Vec<f64>),
    /// Detector transitions (time s, injecting).
    pub events: Vec<(f64, bool)>,
    /// The designed controller gains.
    pub gains: Gains,
    /// The checked selective harmonic compensation (`controller.harmonics`), when set.
    pub harmonics: Option<harmonics::HarmonicDesign>,
    /// Engine statistics.
    pub stats: RunStats,
    /// Nominal phase peak, V.
    pub v_nom_pk: f64,
    /// The case, with overrides applied.
    pub case: DvrCase,
}

/// Load a DVR case from a case file (overrides applied) and check its parameters.
pub fn load(file: &CaseFile) -> Result<DvrCase, Error> {
    let mut case: DvrCase = file.parse()?;
    validate(&file.name, &case)?;
    let Some(n) = &case.netlist else {
        return Err(Error::DvrParam {
            case: file.name.clone(),
            key: "netlist",
            value: String::new(),
            reason: "a DVR case must name its netlist (for example \
                     `netlist = \"../netlists/dvr/system.cir\"`)"
                .into(),
        });
    };
    let p = file
        .path
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(n);
    if !p.is_file() {
        return Err(Error::DvrParam {
            case: file.name.clone(),
            key: "netlist",
            value: n.clone(),
            reason: format!("{} does not exist", p.display()),
        });
    }
    case.netlist_path = Some(p);
    Ok(case)
}

/// Smallest controller and detector time constant, s (`controller.lambda`, `meas_tau`, `dq_tau`,
/// `detector.tau`): below it the discretised filters' coefficients are not finite.
pub const MIN_TIME_CONSTANT_S: f64 = 1e-12;

/// Most carrier periods per controller sample (`dvr.carrier_hz` times `controller.ts`): the PWM
/// resolves every crossing inside a sample, so its work per sample grows with this ratio.
pub const MAX_CARRIER_PERIODS_PER_SAMPLE: f64 = 10.0;

fn validate(name: &str, c: &DvrCase) -> Result<(), Error> {
    let bad = |key: &'static str, value: f64, reason: &str| {
        Err(Error::DvrParam {
            case: name.into(),
            key,
            value: value.to_string(),
            reason: reason.into(),
        })
    };
    let pos = [
        ("sim.dt", c.sim.dt),
        ("sim.t_stop", c.sim.t_stop),
        ("dvr.vdc", c.dvr.vdc),
        ("dvr.carrier_hz", c.dvr.carrier_hz),
        ("dvr.ratio", c.dvr.ratio),
        ("dvr.lf", c.dvr.lf),
        ("dvr.cf", c.dvr.cf),
        ("dvr.rf", c.dvr.rf),
        ("load.s", c.load.s),
        ("fault.resistance", c.fault.resistance),
        ("controller.lambda", c.controller.lambda),
        ("controller.meas_tau", c.controller.meas_tau),
        ("controller.dq_tau", c.controller.dq_tau),
        ("controller.pll_hz", c.controller.pll_hz),
        ("controller.ts", c.controller.ts),
        ("controller.pi_ms", c.controller.pi_ms - 1.0),
        ("detector.tau", c.detector.tau),
    ];
    for (k, v) in pos {
        if !(v.is_finite() && v > 0.0) {
            return bad(k, v, "must be a positive number");
        }
    }
    match (&c.sim.save_state, c.sim.save_at) {
        (Some(_), None) => return bad("sim.save_at", f64::NAN, "is needed with sim.save_state"),
        (None, Some(at)) => return bad("sim.save_at", at, "needs sim.save_state (the file)"),
        (Some(_), Some(at)) if !(at > 0.0 && at < c.sim.t_stop) => {
            return bad(
                "sim.save_at",
                at,
                "must be inside the run (0 .. sim.t_stop)",
            )
        }
        _ => {}
    }
    for (k, v) in [
        ("controller.lambda", c.controller.lambda),
        ("controller.meas_tau", c.controller.meas_tau),
        ("controller.dq_tau", c.controller.dq_tau),
        ("detector.tau", c.detector.tau),
    ] {
        if v < MIN_TIME_CONSTANT_S {
            return bad(k, v, "must be at least 1e-12 s (MIN_TIME_CONSTANT_S)");
        }
    }
    let step = c.detector.release_step_pu;
    if !(step.is_finite() && step >= 0.0) {
        return bad(
            "detector.release_step_pu",
            step,
            "must be 0 (off) or a positive number",
        );
    }
    let ts = c.controller.ts.max(c.sim.dt);
    if c.dvr.carrier_hz * ts > MAX_CARRIER_PERIODS_PER_SAMPLE {
        return bad(
            "dvr.carrier_hz",
            c.dvr.carrier_hz,
            "more than 10 carrier periods per controller sample (controller.ts)",
        );
    }
    if c.thd.cycles == 0 {
        return bad("thd.cycles", 0.0, "must be at least 1");
    }
    let steps = (c.sim.t_stop / c.sim.dt).ceil();
    if f64::from(c.sim.decimation) > steps {
        return bad(
            "sim.decimation",
            f64::from(c.sim.decimation),
            &format!("must be at most the number of steps, {steps}"),
        );
    }
    if c.dvr.cells < 1 {
        return bad("dvr.cells", c.dvr.cells as f64, "needs at least one cell");
    }
    if c.controller.order != 2 {
        return bad(
            "controller.order",
            c.controller.order as f64,
            "the LC-filter IMC is built for n = 2 (the thesis's order)",
        );
    }
    if !(c.controller.m > 0.0 && c.controller.m <= 1.0) {
        return bad("controller.m", c.controller.m, "must be in (0, 1]");
    }
    let beta = c.controller.ff_angle_deg;
    if !(beta > 0.0 && beta < 180.0) {
        return bad(
            "controller.ff_angle_deg",
            beta,
            "must be between 0 and 180 degrees (exclusive)",
        );
    }
    let ki = c.controller.magnitude_ki;
    if !(ki.is_finite() && ki >= 0.0) {
        return bad("controller.magnitude_ki", ki, "must be a number >= 0");
    }
    if !(c.fault.end > c.fault.start && c.fault.start > 0.0) {
        return bad("fault.end", c.fault.end, "must be after fault.start > 0");
    }
    let t_end = c.thd.start + c.thd.cycles as f64 / c.network.f;
    if c.thd.start < c.fault.start || t_end > c.fault.end + 1e-9 {
        return bad(
            "thd.start",
            c.thd.start,
            "the THD window must lie inside the fault",
        );
    }
    if t_end > c.sim.t_stop {
        return bad("sim.t_stop", c.sim.t_stop, "ends before the THD window");
    }
    if c.sim.init != "rest" && c.sim.init != "steady" {
        return Err(Error::DvrParam {
            case: name.into(),
            key: "sim.init",
            value: c.sim.init.clone(),
            reason: "expected \"rest\" or \"steady\"".into(),
        });
    }
    if c.thd.mode != "powergui" && c.thd.mode != "harmonic" {
        return Err(Error::DvrParam {
            case: name.into(),
            key: "thd.mode",
            value: c.thd.mode.clone(),
            reason: "expected \"powergui\" or \"harmonic\"".into(),
        });
    }
    if c.sim.decimation == 0 {
        return bad("sim.decimation", 0.0, "must be at least 1");
    }
    Ok(())
}

/// Probe column layout.
struct Layout {
    /// Probe columns before the case's extra probes (load, pcc, inverter outputs, the DC bus if any).
    n_fixed: usize,
    /// Whether the rectifier's DC bus is probed (column 9).
    has_dc: bool,
}

fn parse_probe(case: &str, net: &DvrNetwork, text: &str) -> Result<Probe, Error> {
    let err = |reason: emt_netlist::ProbeError| Error::DvrProbe {
        case: case.into(),
        probe: text.into(),
        reason: reason.to_string(),
    };
    let what = emt_netlist::parse_probe(text).map_err(err)?;
    net.built.probe(&what).map_err(err)
}

/// The recording sink: decimated waveforms, full-rate THD window, response-time tracking, progress.
struct Recorder<'p> {
    /// The probe columns.
    layout: Layout,
    /// Record every `decimation`-th step.
    decimation: u64,
    /// Steps seen so far.
    count: u64,
    /// Decimated rows written so far.
    rows: u64,
    /// Keep every `keep_stride`-th decimated row in `wave` (1 without a stream).
    keep_stride: u64,
    /// Sinks that receive every decimated row.
    stream: &'p mut [&'p mut dyn RowSink],
    /// The decimated rows kept in memory (every `keep_stride`-th).
    wave: Waveform,
    /// The row being assembled (workspace).
    row: Vec<f64>,
    /// The THD window with a margin of two steps each side (start, end), s.
    win: (f64, f64),
    /// Full-rate times in the THD window, s.
    win_t: Vec<f64>,
    /// Full-rate load and PCC voltages a, b, c in the THD window, V.
    win_v: [Vec<f64>; 6],
    /// Nominal phase peak, V (the 1 pu base).
    v_nom: f64,
    /// Fault inception and clearing, s.
    fault: (f64, f64),
    /// The last time in the fault the load space vector was outside 0.9-1.1 pu, s.
    last_out: Option<f64>,
    /// Whether it was inside the band at the last sample of the fault so far.
    in_band_at_end: bool,
    /// Progress callback; `false` stops the run.
    progress: &'p mut dyn FnMut(f64) -> bool,
    /// Simulated time of the next progress call, s.
    next_progress: f64,
    /// The time the run was stopped at, if it was.
    stopped_at: Option<f64>,
    /// [`waveform_hash`] of the decimated rows so far.
    hash: u64,
    /// ITIC: the space-vector magnitude (every step) and the per-phase Urms(1/2) trackers.
    itic_sv: itic::Tracker,
    itic_ph: [itic::Tracker; 3],
    /// Urms(1/2): steps per half cycle, the steps counted in this half, and the sums of squares of the
    /// previous and the current half cycle per phase (V^2).
    half: u64,
    half_count: u64,
    sq_prev: [f64; 3],
    sq_cur: [f64; 3],
    /// Half cycles accumulated since the start-up.
    halves: u64,
}

/// The [`SinkError`] of a waveform writer's error (the same message).
fn sink_error(e: emt_analysis::Error) -> SinkError {
    match e {
        emt_analysis::Error::Io { path, source } => SinkError::io(path, &source),
        e => SinkError::rejected(e.to_string()),
    }
}

impl Recorder<'_> {
    /// ITIC tracking of the load voltage after the start-up.
    fn track_itic(&mut self, t: f64, v: &[f64]) {
        if t < controller::START_UP_S {
            return;
        }
        let mag = emt_control::signal::space_vector_magnitude(v[0], v[1], v[2]) / self.v_nom;
        self.itic_sv.push(t, mag);
        for k in 0..3 {
            self.sq_cur[k] += v[k] * v[k];
        }
        self.half_count += 1;
        if self.half_count == self.half {
            self.halves += 1;
            if self.halves >= 2 {
                let base = self.v_nom * std::f64::consts::FRAC_1_SQRT_2;
                for k in 0..3 {
                    let rms = ((self.sq_prev[k] + self.sq_cur[k]) / (2 * self.half) as f64).sqrt();
                    self.itic_ph[k].push(t, rms / base);
                }
            }
            self.sq_prev = self.sq_cur;
            self.sq_cur = [0.0; 3];
            self.half_count = 0;
        }
    }
}

impl Sink for Recorder<'_> {
    fn record(&mut self, t: f64, v: &[f64]) -> Result<bool, SinkError> {
        self.track_itic(t, v);
        // response time: load-voltage space-vector magnitude vs the 0.9-1.1 pu band during the fault
        if t >= self.fault.0 && t <= self.fault.1 {
            let mag = emt_control::signal::space_vector_magnitude(v[0], v[1], v[2]) / self.v_nom;
            let inside = (0.9..=1.1).contains(&mag);
            if !inside {
                self.last_out = Some(t);
            }
            self.in_band_at_end = inside;
        }
        if t >= self.win.0 && t <= self.win.1 {
            self.win_t.push(t);
            for k in 0..6 {
                self.win_v[k].push(v[k]);
            }
        }
        if self.count % self.decimation == 0 {
            self.row.clear();
            self.row.extend_from_slice(&v[..3]); // load
            self.row.extend_from_slice(&v[3..6]); // pcc
            for k in 0..3 {
                self.row.push(v[k] - v[3 + k]); // injected
            }
            self.row.extend_from_slice(&v[6..9]); // inverter outputs
            let rest = if self.layout.has_dc { 10 } else { 9 };
            if self.layout.has_dc {
                self.row.push(v[9]);
            }
            self.row.extend_from_slice(&v[rest..]);
            debug_assert_eq!(rest, self.layout.n_fixed);
            self.hash = waveform_hash(waveform_hash(self.hash, &[t]), &self.row);
            for s in self.stream.iter_mut() {
                s.write_row(t, &self.row).map_err(sink_error)?;
            }
            if self.rows % self.keep_stride == 0 {
                self.wave.push(t, &self.row).map_err(sink_error)?;
            }
            self.rows += 1;
        }
        self.count += 1;
        if t >= self.next_progress {
            self.next_progress = t + 0.01;
            if !(self.progress)(t) {
                self.stopped_at = Some(t);
                return Ok(false);
            }
        }
        Ok(true)
    }
}

impl<'p> Recorder<'p> {
    /// A recorder for `case` (fundamental `f0` Hz, nominal phase peak `v_nom` V, probe columns `layout`)
    /// streaming to `stream`, keeping about `keep_rows` decimated rows, reporting to `progress`; the
    /// THD window's buffers are reserved in full.
    fn new(
        case: &DvrCase,
        f0: f64,
        v_nom: f64,
        layout: Layout,
        keep_rows: usize,
        stream: &'p mut [&'p mut dyn RowSink],
        progress: &'p mut dyn FnMut(f64) -> bool,
    ) -> Recorder<'p> {
        let specs = channels(case);
        let names: Vec<&str> = specs.iter().map(|c| c.name.as_str()).collect();
        let units: Vec<&str> = specs.iter().map(|c| c.unit.as_str()).collect();
        let win = (
            case.thd.start - 2.0 * case.sim.dt,
            case.thd.start + case.thd.cycles as f64 / f0 + 2.0 * case.sim.dt,
        );
        let decimation = case.sim.decimation as u64;
        let total_rows = (case.sim.t_stop / case.sim.dt).ceil() as u64 / decimation + 1;
        let keep_stride = if keep_rows == usize::MAX {
            1
        } else {
            total_rows.div_ceil(keep_rows.max(1) as u64).max(1)
        };
        let mut rec = Recorder {
            layout,
            decimation,
            count: 0,
            rows: 0,
            keep_stride,
            stream,
            wave: Waveform::with_channels(&names, &units),
            row: Vec::with_capacity(names.len()),
            win,
            win_t: Vec::new(),
            win_v: Default::default(),
            v_nom,
            fault: (case.fault.start, case.fault.end),
            last_out: None,
            in_band_at_end: false,
            progress,
            next_progress: 0.0,
            stopped_at: None,
            hash: FNV_OFFSET,
            itic_sv: itic::Tracker::new("sv", case.sim.dt, 1 << 16),
            itic_ph: PHASES.map(|p| itic::Tracker::new(p, 0.5 / f0, 256)),
            half: ((0.5 / (f0 * case.sim.dt)).round() as u64).max(1),
            half_count: 0,
            sq_prev: [0.0; 3],
            sq_cur: [0.0; 3],
            halves: 0,
        };
        // the THD window's samples are known in advance: no growth inside the step loop
        let win_samples = ((win.1 - win.0) / case.sim.dt).ceil() as usize + 2;
        rec.win_t.reserve_exact(win_samples);
        for v in &mut rec.win_v {
            v.reserve_exact(win_samples);
        }
        rec
    }
}

/// Run a DVR case. `name` is the case name (file stem); `progress` is called with the simulated time
/// about every 10 ms of simulated time. Every decimated waveform row is kept in memory
/// ([`DvrOutcome::waveforms`]); see [`run_with`] to stream them to files and to stop a run.
pub fn run(name: &str, case: &DvrCase, progress: &mut dyn FnMut(f64)) -> Result<DvrOutcome, Error> {
    run_with(
        name,
        case,
        RunOptions {
            progress: &mut |t| {
                progress(t);
                true
            },
            stream: &mut [],
            keep_rows: usize::MAX,
            profile: false,
        },
    )
}

/// How [`run_with`] reports progress and where the waveform rows go.
pub struct RunOptions<'a> {
    /// Called with the simulated time (s) about every 10 ms of simulated time; returning `false` stops
    /// the run there: the outcome is then partial (`summary.complete == false`, metrics of what was
    /// simulated, see [`Summary::complete`]).
    pub progress: &'a mut dyn FnMut(f64) -> bool,
    /// Sinks (files) that receive every decimated row as it is produced, in the column layout of
    /// [`channels`]; the caller calls their `finish`.
    pub stream: &'a mut [&'a mut dyn RowSink],
    /// At most about this many decimated rows are kept in [`DvrOutcome::waveforms`] (evenly thinned,
    /// for figures); `usize::MAX` keeps them all.
    pub keep_rows: usize,
    /// Time the step loop's phases ([`emt_core::SimOptions::profile`], for `--stats`).
    pub profile: bool,
}

/// The waveform columns of a case's rows (after the time): load, pcc, injected and inverter voltages of
/// phases a, b, c, the rectifier's DC bus when the load is a rectifier, then the case's extra probes.
pub fn channels(case: &DvrCase) -> Vec<ChannelSpec> {
    let mut out = Vec::new();
    for what in ["load", "pcc", "inj", "inv"] {
        for p in PHASES {
            out.push(ChannelSpec::new(format!("v({what}_{p})"), "V"));
        }
    }
    if case.load.kind == LoadKind::Rectifier {
        out.push(ChannelSpec::new("v(rect_dc)", "V"));
    }
    for p in &case.sim.probes {
        let name = p.trim().to_ascii_lowercase();
        let unit = if name.starts_with('i') { "A" } else { "V" };
        out.push(ChannelSpec::new(name, unit));
    }
    out
}

/// The case's DVR controller, with its harmonic compensation when `controller.harmonics` asks.
fn build_controller(
    name: &str,
    case: &DvrCase,
    net: &DvrNetwork,
) -> Result<(DvrController, Option<harmonics::HarmonicDesign>), Error> {
    let ctl = DvrController::new(case, net).map_err(|source| Error::DvrController {
        case: name.into(),
        source,
    })?;
    let plant = design::LcPlant {
        l: net.stage.lf,
        r: net.stage.rf + case.controller.virtual_r,
        c: net.stage.cf,
    };
    let harmonic_design = harmonics::design(
        name,
        &case.controller,
        &plant,
        net.stage.f,
        ctl.sample_period(),
    )?;
    let ctl = match &harmonic_design {
        Some(d) => ctl
            .with_harmonics(d)
            .map_err(|source| Error::DvrController {
                case: name.into(),
                source,
            })?,
        None => ctl,
    };
    Ok((ctl, harmonic_design))
}

/// Run a DVR case with a stoppable progress callback, streaming the decimated rows to `opts.stream`
/// and keeping only a thinned copy in memory: the metrics need only the full-rate THD window (kept) and
/// the response time (tracked on the fly), so the memory does not grow with the run's length.
pub fn run_with(name: &str, case: &DvrCase, run: RunOptions<'_>) -> Result<DvrOutcome, Error> {
    validate(name, case)?;
    let net = network::load(name, case)?;
    let (mut ctl, harmonic_design) = build_controller(name, case, &net)?;
    let extra: Vec<Probe> = case
        .sim
        .probes
        .iter()
        .map(|p| parse_probe(name, &net, p))
        .collect::<Result<_, _>>()?;
    let g = emt_core::NodeId::GROUND;
    let has_dc = case.load.kind == LoadKind::Rectifier;
    let v_nom = net.v_nom_pk;
    let mut opts = SimOptions::new(case.sim.dt);
    opts.cache_size = 4096;
    opts.profile = run.profile;
    let probes_fixed: Vec<Probe> = net
        .load
        .iter()
        .chain(net.pcc.iter())
        .map(|&n| Probe::Voltage(n, g))
        .chain(net.dvr.iter().map(|u| Probe::Voltage(u.inv.0, u.inv.1)))
        .chain(net.dc_bus.map(|(p, n)| Probe::Voltage(p, n)))
        .collect();
    let n_fixed = probes_fixed.len();
    let mut net_ctl = net.control;
    let mut sim = Simulation::new(net.circuit, opts).map_err(|source| Error::DvrBuild {
        case: name.into(),
        source,
    })?;
    for p in probes_fixed.into_iter().chain(extra) {
        sim.add_probe(p).map_err(|source| Error::DvrBuild {
            case: name.into(),
            source,
        })?;
    }
    if case.sim.init == "steady" && case.sim.load_state.is_none() {
        // the DVR idle: the netlist controller's bypass switches closed, no gate on
        let closed = net_ctl.closed_at_start().to_vec();
        let inits = net_ctl.initial_values().to_vec();
        sim.start_steady_with(&closed, &inits)
            .map_err(|source| Error::DvrBuild {
                case: name.into(),
                source,
            })?;
    }
    let f0 = net.stage.f;
    let layout = Layout { n_fixed, has_dc };
    let mut rec = Recorder::new(
        case,
        f0,
        v_nom,
        layout,
        run.keep_rows,
        run.stream,
        run.progress,
    );
    let t0 = Instant::now();
    let stats = snapshot::run(
        name,
        case,
        snapshot::Parts {
            sim: &mut sim,
            net_ctl: &mut net_ctl,
            ctl: &mut ctl,
            rec: &mut rec,
        },
    )?;
    let wall = t0.elapsed().as_secs_f64();
    let complete = rec.stopped_at.is_none();
    if complete {
        (rec.progress)(case.sim.t_stop);
    }

    // THD of the load (and PCC fundamental) in the window
    let cfg = ThdConfig {
        f0,
        start: case.thd.start,
        cycles: case.thd.cycles,
        mode: if case.thd.mode == "harmonic" {
            ThdMode::Harmonic
        } else {
            ThdMode::Powergui
        },
        max_freq: None,
        max_order: 50,
    };
    let analyse = |k: usize, label: &str| {
        emt_analysis::analyse(&rec.win_t, &rec.win_v[k], &cfg).map_err(|source| Error::DvrThd {
            case: name.into(),
            signal: label.into(),
            source,
        })
    };
    // a stopped run whose THD window was not simulated to its end has no THD (NaN, null in JSON)
    let missing = ThdResult {
        fundamental: f64::NAN,
        fundamental_phase_deg: f64::NAN,
        thd_percent: f64::NAN,
        dc: f64::NAN,
        harmonics: Vec::new(),
        spectrum: Vec::new(),
        window_start: cfg.start,
        window_end: cfg.start + cfg.cycles as f64 / f0,
        samples_per_cycle: 0,
        resampled: false,
    };
    let analyse = |k: usize, label: &str| match analyse(k, label) {
        Err(_) if !complete => Ok(missing.clone()),
        r => r,
    };
    let thd = [
        analyse(0, "v(load_a)")?,
        analyse(1, "v(load_b)")?,
        analyse(2, "v(load_c)")?,
    ];
    let mut pcc_min = f64::INFINITY;
    for k in 0..3 {
        let v = analyse(3 + k, PHASES[k])?.fundamental / v_nom;
        pcc_min = if v.is_nan() { v } else { pcc_min.min(v) };
    }
    let thd_phases = [thd[0].thd_percent, thd[1].thd_percent, thd[2].thd_percent];
    // NaN-propagating max/min: a missing THD window stays NaN
    let thd_max = thd_phases
        .iter()
        .fold(0.0, |a: f64, &b| if b.is_nan() { b } else { a.max(b) });
    let load_min = thd
        .iter()
        .map(|r| r.fundamental / v_nom)
        .fold(f64::INFINITY, |a, b| if b.is_nan() { b } else { a.min(b) });
    let response = if !complete && rec.stopped_at.is_some_and(|t| t < case.fault.end) {
        None // stopped before the fault ended: the response is not known yet
    } else if rec.in_band_at_end {
        Some(
            rec.last_out
                .map_or(0.0, |t| (t - case.fault.start).max(0.0))
                * 1e3,
        )
    } else {
        None
    };
    rec.itic_sv.finish();
    let mut itic_events = std::mem::take(&mut rec.itic_sv.events);
    for tr in &mut rec.itic_ph {
        tr.finish();
        itic_events.append(&mut tr.events);
    }
    let criteria = criteria(case, thd_max, load_min, response, &itic_events);
    let passed = complete && criteria.iter().all(|c| c.passed);
    let summary = Summary {
        complete,
        case: name.into(),
        controller: case.controller.kind.name().into(),
        reference: case.controller.scheme == Scheme::Reference,
        thd_percent: thd_max,
        thd_percent_phases: thd_phases,
        fundamental_pu: thd[0].fundamental / v_nom,
        load_voltage_pu: load_min,
        pcc_voltage_pu: pcc_min,
        response_time_ms: response,
        itic_events,
        criteria,
        passed,
        steps: stats.steps,
        wall_time_s: wall,
        waveform_hash: format!("0x{:016x}", rec.hash),
    };
    let window = (
        std::mem::take(&mut rec.win_t),
        std::mem::take(&mut rec.win_v[0]),
    );
    Ok(DvrOutcome {
        summary,
        waveforms: rec.wave,
        thd,
        window,
        events: std::mem::take(&mut ctl.events),
        gains: ctl.gains,
        harmonics: harmonic_design,
        stats,
        v_nom_pk: v_nom,
        case: case.clone(),
    })
}

/// The case's acceptance criteria evaluated on the largest THD `thd_max` (%), the smallest load-voltage
/// fundamental `load_min` (pu) and the response time `response` (ms, `None`: never recovered).
fn criteria(
    case: &DvrCase,
    thd_max: f64,
    load_min: f64,
    response: Option<f64>,
    events: &[itic::Event],
) -> Vec<Criterion> {
    let mut criteria = Vec::new();
    if let Some(cr) = &case.criteria {
        if let Some(l) = cr.thd_percent_max {
            criteria.push(Criterion {
                name: "thd_percent".into(),
                limit: l,
                value: Some(thd_max),
                passed: thd_max < l,
                event: None,
            });
        }
        if let Some(l) = cr.load_voltage_pu_min {
            criteria.push(Criterion {
                name: "load_voltage_pu".into(),
                limit: l,
                value: Some(load_min),
                passed: load_min >= l,
                event: None,
            });
        }
        if let Some(l) = cr.response_time_ms_max {
            criteria.push(Criterion {
                name: "response_time_ms".into(),
                limit: l,
                value: response,
                passed: response.is_some_and(|r| r < l),
                event: None,
            });
        }
        if cr.itic {
            // the worst margin (pu, positive inside the curve); no excursion at all: inside
            let w = itic::worst(events);
            let margin = w.map_or(f64::INFINITY, |e| e.margin_pu);
            criteria.push(Criterion {
                name: "itic".into(),
                limit: 0.0,
                value: w.map(|e| e.margin_pu),
                passed: margin >= 0.0,
                event: w.cloned(),
            });
        }
    }
    criteria
}
