//! The network `emt scan` scans and the state of its switches: a netlist with its gate switches
//! in their state at t = 0 (`.emt switch ... closed` closed, the rest and the IGBTs off), or a DVR
//! case file's network with the DVR in a stated state (`--dvr idle|zero`); `--on`/`--off` then
//! close or open gate switches and IGBTs by name.

use crate::exit::Exit;
use emt_core::{Circuit, ElementId, ElementKind};
use std::path::Path;

/// The DVR's switch state for the scan of a DVR case's network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DvrState {
    /// Bypass closed, every IGBT off: the DVR is transparent (its filter capacitor shorted).
    Idle,
    /// Bypass open, every H-bridge cell outputting zero through its lower IGBTs (QAL, QBL on, the
    /// upper ones off): the LC filter and the injection transformer in series with the load,
    /// the transformer's inverter winding shorted through the cells.
    Zero,
}

/// The scanned network and its conducting gate switches and IGBTs.
pub struct Scanned {
    pub circuit: Circuit,
    pub closed: Vec<ElementId>,
    /// What the switch state is, for the report on stderr.
    pub state: String,
}

/// `*` (any run) and `?` (one character) wildcards; case-insensitive.
fn matches(pat: &str, s: &str) -> bool {
    let (p, s): (Vec<char>, Vec<char>) = (
        pat.to_ascii_lowercase().chars().collect(),
        s.to_ascii_lowercase().chars().collect(),
    );
    // dp over the pattern: reach[j] = the pattern's first j characters match the text so far
    let mut reach = vec![false; p.len() + 1];
    reach[0] = true;
    for j in 0..p.len() {
        reach[j + 1] = reach[j] && p[j] == '*';
    }
    for &c in &s {
        let mut next = vec![false; p.len() + 1];
        for j in 0..p.len() {
            next[j + 1] = match p[j] {
                '*' => next[j] || reach[j + 1],
                '?' => reach[j],
                x => reach[j] && x == c,
            };
        }
        reach = next;
    }
    reach[p.len()]
}

fn is_gate(c: &Circuit, e: ElementId) -> bool {
    matches!(
        c.element_kind(e),
        Some(ElementKind::GateSwitch { .. } | ElementKind::IgbtDiode { .. })
    )
}

/// The gate switches and IGBTs named by the comma-separated patterns of `flag`.
fn named(c: &Circuit, flag: &str, list: &str) -> Result<Vec<ElementId>, Exit> {
    let mut out = Vec::new();
    for pat in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let hit: Vec<ElementId> = (c.element_ids())
            .filter(|&e| matches(pat, c.element_name(e)))
            .collect();
        if hit.is_empty() {
            return Err(Exit::bad_input(format!(
                "{flag} `{pat}`: no element of that name in the network"
            )));
        }
        if let Some(&e) = hit.iter().find(|&&e| !is_gate(c, e)) {
            return Err(Exit::bad_input(format!(
                "{flag} `{pat}`: `{}` is not a gate switch (`.emt switch`) or an IGBT; only \
                 those take a stated state in the scan (time and threshold switches are in \
                 their initial state, diodes off)",
                c.element_name(e)
            )));
        }
        out.extend(hit);
    }
    Ok(out)
}

/// Apply `--on` and `--off` to `closed` (sorted, unique afterwards).
pub fn apply_on_off(s: &mut Scanned, on: Option<&str>, off: Option<&str>) -> Result<(), Exit> {
    if let Some(l) = on {
        let ids = named(&s.circuit, "--on", l)?;
        s.closed.extend(ids);
        s.state.push_str(&format!("; --on {l}"));
    }
    if let Some(l) = off {
        let ids = named(&s.circuit, "--off", l)?;
        s.closed.retain(|e| !ids.contains(e));
        s.state.push_str(&format!("; --off {l}"));
    }
    s.closed.sort_unstable();
    s.closed.dedup();
    Ok(())
}

/// A netlist's network with its gate switches as at t = 0.
pub fn netlist(path: &Path, dvr: Option<DvrState>) -> Result<Scanned, Exit> {
    if dvr.is_some() {
        return Err(Exit::bad_input(
            "--dvr: only for a DVR case file (`emt scan cases/case1_sag_rl.toml --dvr zero ...`); \
             state a netlist's switches with --on/--off"
                .to_string(),
        ));
    }
    let loaded = super::sim::load(path, true)?;
    let built = emt_netlist::build(&loaded.netlist).map_err(|e| match e {
        emt_netlist::NetlistError::Invalid { diagnostics } => {
            for d in &diagnostics {
                eprintln!("{d}");
            }
            Exit::bad_input(format!(
                "{} error(s) in {}",
                diagnostics.len(),
                path.display()
            ))
        }
        e => Exit::bad_input(e),
    })?;
    let closed = built.control.closed_at_start().to_vec();
    Ok(Scanned {
        circuit: built.circuit,
        state: format!(
            "switches as at t = 0 ({} gate switch(es) closed by `.emt switch ... closed`, the \
             other gate switches and the IGBTs off)",
            closed.len()
        ),
        closed,
    })
}

/// A DVR case's network (`--set` overrides applied) with the DVR in state `dvr`.
pub fn case(path: &Path, sets: &[String], dvr: Option<DvrState>) -> Result<Scanned, Exit> {
    let file = emt_cases::case::load(path)
        .and_then(|c| c.with_overrides(sets))
        .map_err(Exit::bad_input)?;
    if file.study != "dvr" {
        return Err(Exit::bad_input(format!(
            "{}: `emt scan` takes a netlist or a DVR case (study = \"dvr\"), not study = \"{}\"",
            path.display(),
            file.study
        )));
    }
    let Some(dvr) = dvr else {
        return Err(Exit::bad_input(format!(
            "{}: the scan of a DVR case needs the DVR's switch state: --dvr idle (bypass closed, \
             IGBTs off) or --dvr zero (bypass open, every cell's lower IGBTs on: the LC filter \
             and the injection transformer in circuit)",
            path.display()
        )));
    };
    let case = emt_cases::dvr::load(&file).map_err(super::run_dvr::exit_of)?;
    let net = emt_cases::dvr::network::load(&file.name, &case).map_err(super::run_dvr::exit_of)?;
    let mut closed = Vec::new();
    for ph in &net.dvr {
        match dvr {
            DvrState::Idle => closed.push(ph.bypass),
            DvrState::Zero => {
                for cell in &ph.cells {
                    closed.extend([cell.a.lower, cell.b.lower]);
                }
            }
        }
    }
    let state = match dvr {
        DvrState::Idle => "DVR idle: bypass closed, every IGBT off".to_string(),
        DvrState::Zero => format!(
            "DVR in circuit: bypass open, each of the {} cell(s) per phase outputting zero \
             (lower IGBTs QAL, QBL on, upper off)",
            net.stage.cells
        ),
    };
    Ok(Scanned {
        circuit: net.circuit,
        closed,
        state,
    })
}

#[cfg(test)]
mod tests {
    use super::matches;

    #[test]
    fn wildcards() {
        assert!(matches("xd?.x*.q?l", "xda.x1.qal"));
        assert!(matches("XDA.BYP", "xda.byp"));
        assert!(matches("*", ""));
        assert!(!matches("xd?.x*.q?l", "xda.x1.qau"));
        assert!(!matches("a?", "a"));
        assert!(matches("a*b*c", "axxbyyc"));
        assert!(!matches("a*b*c", "axxbyy"));
    }
}
