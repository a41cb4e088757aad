//! The `emt tune` objective: a DVR case at one point of a parameter search, simulated, and the error
//! index (ISE, IAE or ITAE) of its load voltage during the event. Simulates and computes only: no
//! search (the swarm is `emt_control::pso`), no printing, no files.
//!
//! The error is `e(t) = 1 - |v_load(t)| / V_nom`, the load space-vector magnitude in pu
//! ([`space_vector_pu`]), from fault inception to clearing, with `t` counted from inception.

use crate::case::CaseFile;
use crate::dvr::{self, metrics::space_vector_pu, DvrOutcome};
use crate::{sweep, Error};

/// The error index minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorIndex {
    /// Integral of the squared error.
    Ise,
    /// Integral of the absolute error.
    Iae,
    /// Integral of time times the absolute error.
    Itae,
}

impl ErrorIndex {
    /// The index's name in lower case: `ise`, `iae` or `itae`.
    pub fn name(self) -> &'static str {
        match self {
            ErrorIndex::Ise => "ise",
            ErrorIndex::Iae => "iae",
            ErrorIndex::Itae => "itae",
        }
    }
}

/// The case `base` with each key of `keys` set to the matching coordinate of `x` (the values written
/// by [`sweep::format_number`]).
pub fn case_at(base: &CaseFile, keys: &[String], x: &[f64]) -> Result<CaseFile, Error> {
    let point: Vec<(String, String)> = keys
        .iter()
        .zip(x)
        .map(|(k, v)| (k.clone(), sweep::format_number(*v)))
        .collect();
    sweep::with_point(base, &point)
}

/// Simulate the case at `x` ([`case_at`]) and return `index` of its load-voltage error during the
/// event ([`error_index`]).
pub fn evaluate(
    base: &CaseFile,
    keys: &[String],
    x: &[f64],
    index: ErrorIndex,
) -> Result<f64, Error> {
    let file = case_at(base, keys, x)?;
    let case = dvr::load(&file)?;
    let out = dvr::run(&file.name, &case, &mut |_| {})?;
    error_index(&out, index)
}

/// `index` of the load-voltage error `1 - |v_load| / V_nom` of a run over its fault (inception to
/// clearing, both included), by `emt_control::analysis::error_indices` (trapezoidal rule); an error if
/// the event holds fewer than 2 recorded samples.
pub fn error_index(out: &DvrOutcome, index: ErrorIndex) -> Result<f64, Error> {
    let w = &out.waveforms;
    let err = |message: String| Error::TuneObjective {
        case: out.summary.case.clone(),
        message,
    };
    let sig = |n: &str| w.signal(n).map_err(|e| err(e.to_string()));
    let sv = space_vector_pu(
        sig("v(load_a)")?,
        sig("v(load_b)")?,
        sig("v(load_c)")?,
        out.v_nom_pk,
    );
    let (t0, t1) = (out.case.fault.start, out.case.fault.end);
    let (mut t, mut e) = (Vec::new(), Vec::new());
    for (&ti, &m) in w.time.iter().zip(&sv) {
        if ti >= t0 && ti <= t1 {
            t.push(ti - t0);
            e.push(1.0 - m);
        }
    }
    if t.len() < 2 {
        return Err(err(format!(
            "the event ({t0} s to {t1} s) holds fewer than 2 recorded samples"
        )));
    }
    let ix = emt_control::analysis::error_indices(&t, &e);
    Ok(match index {
        ErrorIndex::Ise => ix.ise,
        ErrorIndex::Iae => ix.iae,
        ErrorIndex::Itae => ix.itae,
    })
}
