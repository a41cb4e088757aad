//! The DVR test system read from the netlist a case names (`netlists/dvr/system.cir`): the case's keys
//! become top-level `.param` overrides ([`PARAMS`], documented in `docs/test-system.md`), emt-netlist
//! lowers it to an `emt-core` circuit, and the handles the controller and the probes need (PCC and load
//! nodes, each cell's IGBTs, the bypass switches, the filter inductors, the rectifier DC bus) are found by
//! name. The power-stage values the controller is designed on (LC filter, turns ratio, DC voltage,
//! nominal voltage, frequency) are read back from the elaborated elements, so the design and the
//! simulated circuit share one source: the netlist.

use super::params::{DvrCase, LoadKind};
use super::Error;
use emt_core::{Circuit, ElementId, NodeId, Waveform};
use emt_netlist::{Built, ElementKind, Netlist, NetlistControl};
use std::path::{Path, PathBuf};

/// Phase letters.
pub const PHASES: [&str; 3] = ["a", "b", "c"];

/// Case-file keys and the top-level netlist parameters they set (`docs/test-system.md`).
/// `load.kind` sets `rect` (0 RL, 1 rectifier); `load.rect_rdc` is passed only when given.
pub const PARAMS: &[(&str, &str)] = &[
    ("network.f", "f"),
    ("network.source_vll", "vsrc"),
    ("network.source_scl", "scl"),
    ("network.source_xr", "xr"),
    ("network.t1_s", "t1_s"),
    ("network.t1_r_pu", "t1_r"),
    ("network.t1_x_pu", "t1_x"),
    ("network.hv_vll", "vhv"),
    ("network.line_km", "line_km"),
    ("network.line_r_km", "line_r"),
    ("network.line_x_km", "line_x"),
    ("network.t2_s", "t2_s"),
    ("network.t2_r_pu", "t2_r"),
    ("network.t2_x_pu", "t2_x"),
    ("network.xfmr_m_pu", "xfmr_m"),
    ("network.mv_vll", "vmv"),
    ("network.load2_s", "load2_s"),
    ("network.load2_pf", "load2_pf"),
    ("fault.resistance", "rf"),
    ("fault.start", "tf1"),
    ("fault.end", "tf2"),
    ("dvr.vdc", "vdc"),
    ("dvr.cells", "cells"),
    ("dvr.ratio", "ratio"),
    ("dvr.xfmr_s", "dvr_xs"),
    ("dvr.xfmr_x_pu", "dvr_xpu"),
    ("dvr.xfmr_r_pu", "dvr_rpu"),
    ("dvr.lf", "lf"),
    ("dvr.rf", "rfil"),
    ("dvr.cf", "cf"),
    ("dvr.ron", "ron"),
    ("load.kind", "rect"),
    ("load.s", "load_s"),
    ("load.pf_deg", "load_pf_deg"),
    ("load.rect_ldc", "ldc"),
    ("load.rect_cdc", "cdc"),
    ("load.rect_rdc", "rdc"),
];

/// The value of a mapped case key (`None`: not passed, the netlist's default holds).
fn key_value(case: &DvrCase, key: &str) -> Option<f64> {
    let n = &case.network;
    let d = &case.dvr;
    let l = &case.load;
    Some(match key {
        "network.f" => n.f,
        "network.source_vll" => n.source_vll,
        "network.source_scl" => n.source_scl,
        "network.source_xr" => n.source_xr,
        "network.t1_s" => n.t1_s,
        "network.t1_r_pu" => n.t1_r_pu,
        "network.t1_x_pu" => n.t1_x_pu,
        "network.hv_vll" => n.hv_vll,
        "network.line_km" => n.line_km,
        "network.line_r_km" => n.line_r_km,
        "network.line_x_km" => n.line_x_km,
        "network.t2_s" => n.t2_s,
        "network.t2_r_pu" => n.t2_r_pu,
        "network.t2_x_pu" => n.t2_x_pu,
        "network.xfmr_m_pu" => n.xfmr_m_pu,
        "network.mv_vll" => n.mv_vll,
        "network.load2_s" => n.load2_s,
        "network.load2_pf" => n.load2_pf,
        "fault.resistance" => case.fault.resistance,
        "fault.start" => case.fault.start,
        "fault.end" => case.fault.end,
        "dvr.vdc" => d.vdc,
        "dvr.cells" => d.cells as f64,
        "dvr.ratio" => d.ratio,
        "dvr.xfmr_s" => d.xfmr_s,
        "dvr.xfmr_x_pu" => d.xfmr_x_pu,
        "dvr.xfmr_r_pu" => d.xfmr_r_pu,
        "dvr.lf" => d.lf,
        "dvr.rf" => d.rf,
        "dvr.cf" => d.cf,
        "dvr.ron" => d.ron,
        "load.kind" => match l.kind {
            LoadKind::Rl => 0.0,
            LoadKind::Rectifier => 1.0,
        },
        "load.s" => l.s,
        "load.pf_deg" => l.pf_deg,
        "load.rect_ldc" => l.rect_ldc,
        "load.rect_cdc" => l.rect_cdc,
        "load.rect_rdc" => return l.rect_rdc,
        _ => return None,
    })
}

/// The `(netlist parameter, value)` overrides of a case.
pub fn overrides(case: &DvrCase) -> Vec<(&'static str, f64)> {
    PARAMS
        .iter()
        .filter_map(|&(key, param)| key_value(case, key).map(|v| (param, v)))
        .collect()
}

/// One H-bridge leg: the upper and lower IGBT/diode pairs.
#[derive(Debug, Clone, Copy)]
pub struct Leg {
    /// Upper device (DC+ to midpoint).
    pub upper: ElementId,
    /// Lower device (midpoint to DC-).
    pub lower: ElementId,
}

/// One H-bridge cell: legs A and B.
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    /// Leg A (the cell's first output terminal).
    pub a: Leg,
    /// Leg B (the second output terminal).
    pub b: Leg,
}

/// Handles of one DVR phase.
#[derive(Debug, Clone)]
pub struct DvrPhase {
    /// Cells in cascade order (from the inverter's output terminal down).
    pub cells: Vec<Cell>,
    /// Bypass switch across the series path (closed while the DVR is idle).
    pub bypass: ElementId,
    /// Filter inductor (its current is the inverter branch current, line side).
    pub filter_l: ElementId,
    /// Inverter output terminals (LV winding), (pos, neg).
    pub inv: (NodeId, NodeId),
}

/// The power-stage values the controller is designed on, as the netlist's elements have them
/// (phase a's unit; the three units are checked to agree with the case).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerStage {
    /// Filter inductance, H.
    pub lf: f64,
    /// Filter series resistance, ohm.
    pub rf: f64,
    /// Filter capacitance, F.
    pub cf: f64,
    /// Injection-transformer turns ratio (line side : inverter side).
    pub ratio: f64,
    /// Total DC voltage of the cascade, V.
    pub vdc: f64,
    /// Cells per phase.
    pub cells: usize,
    /// Nominal frequency (the source's), Hz.
    pub f: f64,
}

/// The built system and the handles the controller and the probes need.
pub struct DvrNetwork {
    /// The circuit.
    pub circuit: Circuit,
    /// The netlist's own controller (closes the bypass switches at t = 0; `ctrl=` gates if any).
    pub control: NetlistControl,
    /// The lowered netlist's name tables (for the case's extra probes).
    pub built: Built,
    /// PCC (11 kV bus of feeder 1) nodes.
    pub pcc: [NodeId; 3],
    /// Load terminal nodes (after the DVR).
    pub load: [NodeId; 3],
    /// The DVR units.
    pub dvr: [DvrPhase; 3],
    /// Rectifier DC bus (pos, neg), when the load is a rectifier.
    pub dc_bus: Option<(NodeId, NodeId)>,
    /// Nominal phase-voltage peak at the PCC, V.
    pub v_nom_pk: f64,
    /// The power stage as simulated.
    pub stage: PowerStage,
}

/// The netlist of a case: `netlist_path` when `load` resolved it, else `netlist` as given.
pub fn netlist_path(name: &str, case: &DvrCase) -> Result<PathBuf, Error> {
    if let Some(p) = &case.netlist_path {
        return Ok(p.clone());
    }
    match &case.netlist {
        Some(n) => Ok(PathBuf::from(n)),
        None => Err(Error::DvrParam {
            case: name.into(),
            key: "netlist",
            value: String::new(),
            reason: "a DVR case must name its netlist (for example \
                     `netlist = \"../netlists/dvr/system.cir\"`)"
                .into(),
        }),
    }
}

struct Lookup<'a> {
    case: &'a str,
    path: &'a Path,
    netlist: &'a Netlist,
    built: &'a Built,
}

impl Lookup<'_> {
    fn missing(&self, what: String) -> Error {
        Error::DvrNetlist {
            case: self.case.into(),
            path: self.path.to_path_buf(),
            message: what,
        }
    }
    fn node(&self, n: &str) -> Result<NodeId, Error> {
        self.built
            .find_node(n)
            .ok_or_else(|| self.missing(format!("has no node `{n}`")))
    }
    fn element(&self, e: &str) -> Result<ElementId, Error> {
        self.built
            .find_element(e)
            .ok_or_else(|| self.missing(format!("has no element `{e}`")))
    }
    fn kind(&self, e: &str) -> Result<&ElementKind, Error> {
        self.netlist
            .elements
            .iter()
            .find(|x| x.name == e)
            .map(|x| &x.kind)
            .ok_or_else(|| self.missing(format!("has no element `{e}`")))
    }
    fn wrong(&self, e: &str, want: &str) -> Error {
        self.missing(format!("element `{e}` is not {want}"))
    }
    /// The netlist's value must be the case's (else the netlist does not take the key's parameter).
    fn agree(&self, key: &str, case: f64, element: &str, netlist: f64) -> Result<(), Error> {
        if (case - netlist).abs() <= 1e-9 * case.abs().max(netlist.abs()) {
            return Ok(());
        }
        let param = PARAMS.iter().find(|p| p.0 == key).map_or("?", |p| p.1);
        Err(self.missing(format!(
            "gives {netlist} at `{element}` where the case's `{key}` is {case}: the netlist does not \
             use its top-level `.param {param}` there"
        )))
    }
}

/// Read the netlist of a case with the case's parameters, lower it and find the handles.
pub fn load(name: &str, case: &DvrCase) -> Result<DvrNetwork, Error> {
    let path = netlist_path(name, case)?;
    let params = overrides(case);
    let loaded = emt_netlist::load_with_params(&path, &params).map_err(|source| {
        Error::DvrNetlistInvalid {
            case: name.into(),
            source,
        }
    })?;
    let built = emt_netlist::build(&loaded.netlist).map_err(|source| Error::DvrNetlistInvalid {
        case: name.into(),
        source,
    })?;
    let lk = Lookup {
        case: name,
        path: &path,
        netlist: &loaded.netlist,
        built: &built,
    };
    let nodes3 = |prefix: &str| -> Result<[NodeId; 3], Error> {
        Ok([
            lk.node(&format!("{prefix}_a"))?,
            lk.node(&format!("{prefix}_b"))?,
            lk.node(&format!("{prefix}_c"))?,
        ])
    };
    let pcc = nodes3("pcc")?;
    let load = nodes3("load")?;
    let g = NodeId::GROUND;

    // the power stage, phase by phase
    let d = &case.dvr;
    let mut units = Vec::with_capacity(3);
    let mut stage = None;
    for p in PHASES {
        let x = format!("xd{p}");
        let mut cells = Vec::new();
        let mut vdc = 0.0;
        while lk
            .built
            .find_element(&format!("{x}.x{}.qau", cells.len() + 1))
            .is_some()
        {
            let c = format!("{x}.x{}", cells.len() + 1);
            let leg = |l: &str| -> Result<Leg, Error> {
                Ok(Leg {
                    upper: lk.element(&format!("{c}.q{l}u"))?,
                    lower: lk.element(&format!("{c}.q{l}l"))?,
                })
            };
            cells.push(Cell {
                a: leg("a")?,
                b: leg("b")?,
            });
            let src = format!("{c}.vdc");
            match lk.kind(&src)? {
                ElementKind::Vsource {
                    wave: Waveform::Dc(v),
                    ..
                } => vdc += v,
                _ => return Err(lk.wrong(&src, "a DC voltage source")),
            }
        }
        if cells.len() != d.cells as usize {
            return Err(lk.missing(format!(
                "has {} H-bridge cells in `{x}` (elements `{x}.x1.qau`, `{x}.x2.qau`, ...) where the \
                 case's `dvr.cells` is {}",
                cells.len(),
                d.cells
            )));
        }
        let lf_name = format!("{x}.lf");
        let lf = match lk.kind(&lf_name)? {
            ElementKind::Inductor { henry, .. } => *henry,
            _ => return Err(lk.wrong(&lf_name, "an inductor")),
        };
        let rf_name = format!("{x}.rf");
        let rf = match lk.kind(&rf_name)? {
            ElementKind::Resistor { ohm, .. } => *ohm,
            _ => return Err(lk.wrong(&rf_name, "a resistor")),
        };
        let cf_name = format!("{x}.cf");
        let cf = match lk.kind(&cf_name)? {
            ElementKind::Capacitor { farad, .. } => *farad,
            _ => return Err(lk.wrong(&cf_name, "a capacitor")),
        };
        let tx = format!("{x}.tx");
        let ratio = match lk.kind(&tx)? {
            ElementKind::Xfmr { windings, .. } if windings.len() == 2 => {
                windings[0].v / windings[1].v
            }
            _ => return Err(lk.wrong(&tx, "a two-winding transformer")),
        };
        lk.agree("dvr.lf", d.lf, &lf_name, lf)?;
        lk.agree("dvr.rf", d.rf, &rf_name, rf)?;
        lk.agree("dvr.cf", d.cf, &cf_name, cf)?;
        lk.agree("dvr.ratio", d.ratio, &tx, ratio)?;
        lk.agree("dvr.vdc", d.vdc, &format!("{x}.x*.vdc"), vdc)?;
        stage.get_or_insert((lf, rf, cf, ratio, vdc, cells.len()));
        units.push(DvrPhase {
            cells,
            bypass: lk.element(&format!("{x}.byp"))?,
            filter_l: lk.element(&lf_name)?,
            inv: (lk.node(&format!("{x}.c0a"))?, g),
        });
    }

    // nominal voltage and frequency: the PCC transformer's rated secondary, the source's frequency
    let vmv = match lk.kind("xt2.t")? {
        ElementKind::Xfmr3 { sides, .. } => sides[1].vll,
        _ => return Err(lk.wrong("xt2.t", "a three-phase transformer")),
    };
    lk.agree("network.mv_vll", case.network.mv_vll, "xt2.t", vmv)?;
    let f = match lk.kind("xg.vs")? {
        ElementKind::Vsrc3 { freq, .. } => *freq,
        _ => return Err(lk.wrong("xg.vs", "a three-phase source")),
    };
    lk.agree("network.f", case.network.f, "xg.vs", f)?;

    let dc_bus = match case.load.kind {
        LoadKind::Rl => None,
        LoadKind::Rectifier => Some((lk.node("xld.dm")?, lk.node("xld.dn")?)),
    };
    let (lf, rf, cf, ratio, vdc, cells) = stage.unwrap_or_default();
    let dvr: [DvrPhase; 3] = units
        .try_into()
        .map_err(|_| lk.missing("does not have three DVR phases".into()))?;
    let control = built.control.clone();
    Ok(DvrNetwork {
        circuit: built.circuit.clone(),
        control,
        built,
        pcc,
        load,
        dvr,
        dc_bus,
        v_nom_pk: vmv / 3f64.sqrt() * 2f64.sqrt(),
        stage: PowerStage {
            lf,
            rf,
            cf,
            ratio,
            vdc,
            cells,
            f,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::CaseFile;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    fn case(sets: &[&str]) -> DvrCase {
        let f = crate::case::load(&root().join("cases/case1_sag_rl.toml"))
            .and_then(|f: CaseFile| f.with_overrides(sets))
            .unwrap();
        crate::dvr::load(&f).unwrap()
    }

    /// A copy of system.cir in a scratch folder (includes by absolute path) with `edit` applied.
    fn edited(tag: &str, edit: impl Fn(String) -> String) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("emt-dvr-net-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let src = root().join("netlists/dvr");
        let mut text = std::fs::read_to_string(src.join("system.cir")).unwrap();
        for f in ["grid.cir", "loads.cir", "dvr.cir"] {
            text = text.replace(
                &format!(".include {f}"),
                &format!(".include {}", src.join(f).display()),
            );
        }
        let p = dir.join("system.cir");
        std::fs::write(&p, edit(text)).unwrap();
        p
    }

    #[test]
    fn netlist_defaults_are_the_case_file_defaults() {
        // with the netlist's own fault settings, overriding every mapped parameter with the case's
        // defaults (docs/test-system.md) changes no element: the two sets of defaults agree
        let c = case(&[
            "fault.resistance=0.66",
            "fault.start=0.1",
            "fault.end=0.2",
            "thd.start=0.14",
            "thd.cycles=3",
            "sim.t_stop=0.2",
        ]);
        let p = root().join("netlists/dvr/system.cir");
        let plain = emt_netlist::load(&p).unwrap().netlist;
        let over = emt_netlist::load_with_params(&p, &overrides(&c))
            .unwrap()
            .netlist;
        assert_eq!(plain.elements.len(), over.elements.len());
        for (a, b) in plain.elements.iter().zip(&over.elements) {
            assert_eq!(a.name, b.name);
            // values computed through different expressions may differ in the last bits
            let (da, db) = (format!("{:?}", a.kind), format!("{:?}", b.kind));
            assert_eq!(da, db, "{}", a.name);
        }
        // every mapped key reaches a parameter the netlist has (else load_with_params fails)
        let mut c2 = c.clone();
        c2.load.rect_rdc = Some(500.0);
        assert_eq!(overrides(&c2).len(), PARAMS.len());
        emt_netlist::load_with_params(&p, &overrides(&c2)).unwrap();
    }

    #[test]
    fn handles_and_power_stage_come_from_the_netlist() {
        let net = load("t", &case(&[])).unwrap();
        assert_eq!(net.stage.cells, 3);
        assert_eq!(net.dvr[0].cells.len(), 3);
        assert!(net.dc_bus.is_none());
        let s = net.stage;
        assert_eq!(
            (s.lf, s.rf, s.cf, s.ratio, s.vdc, s.f),
            (3e-3, 1.0, 20e-6, 6.0, 1800.0, 50.0)
        );
        assert!((net.v_nom_pk - 8981.462).abs() < 1e-3, "{}", net.v_nom_pk);
        // the load kind and the cell count select branches of the netlist's .if blocks
        let net = load(
            "t",
            &case(&["load.kind=\"rectifier\"", "dvr.cells=2", "dvr.vdc=2000"]),
        )
        .unwrap();
        assert!(net.dc_bus.is_some());
        assert_eq!(net.dvr[2].cells.len(), 2);
        assert_eq!(net.stage.vdc, 2000.0);
        assert!(net.built.find_element("xld.d1").is_some());
        assert!(net.built.find_element("xld.ra").is_none());
    }

    #[test]
    fn missing_handles_and_unused_parameters_are_named() {
        let err = |path: PathBuf, sets: &[&str]| {
            let mut c = case(sets);
            c.netlist_path = Some(path);
            match load("t", &c) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("expected an error"),
            }
        };
        let p = edited("node", |t| t.replace("load_a", "lx_a"));
        let e = err(p.clone(), &[]);
        assert!(
            e.contains(&p.display().to_string()) && e.contains("`load_a`"),
            "{e}"
        );
        let p = edited("lf", |t| t.replacen("lf={lf}", "lf=4m", 1));
        let e = err(p, &[]);
        assert!(
            e.contains("`dvr.lf`") && e.contains("`xda.lf`") && e.contains(".param lf"),
            "{e}"
        );
        let e = err(root().join("netlists/dvr/system.cir"), &["dvr.cells=5"]);
        assert!(
            e.contains("0 H-bridge cells") && e.contains("`dvr.cells` is 5"),
            "{e}"
        );
        // a netlist without a mapped parameter: the override error points at its first line
        let p = edited("param", |t| {
            t.replace(" rfil=1 ", " ").replace("rf={rfil}", "rf=1")
        });
        let e = err(p.clone(), &[]);
        assert!(
            e.contains(&format!("{}:1:1", p.display())) && e.contains("`rfil=1`"),
            "{e}"
        );
    }
}
