//! The DVR test system built on the `emt-core` circuit builder: 13 kV source, 13/115/115 kV three-winding
//! transformer, two 115 kV lines, two 115/11 kV transformers, feeder 2's load, the PCC fault, and on
//! feeder 1 the three single-phase DVR units (cascaded H-bridges, injection transformer, LC filter,
//! bypass switch) in series with the sensitive load. Values: `docs/test-system.md`.

use super::params::{DvrCase, LoadKind};
use emt_core::{
    Circuit, Connection, CoreError, DiodeModel, ElementId, NodeId, SwitchModel, ThreePhaseWinding,
    Waveform, Winding,
};
use std::f64::consts::PI;

/// Phase letters.
pub const PHASES: [&str; 3] = ["a", "b", "c"];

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
    /// Cells in cascade order.
    pub cells: Vec<Cell>,
    /// Bypass switch across the series path (closed while the DVR is idle).
    pub bypass: ElementId,
    /// Filter inductor (its current is the inverter branch current, line side).
    pub filter_l: ElementId,
    /// Inverter output terminals (LV winding), (pos, neg).
    pub inv: (NodeId, NodeId),
}

/// The built system and the handles the controller and the probes need.
pub struct DvrNetwork {
    /// The circuit.
    pub circuit: Circuit,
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
}

/// Series R-L branch from `a` to `b` named `name` (a mid node `name.m`); returns the inductor.
fn rl(
    c: &mut Circuit,
    name: &str,
    a: NodeId,
    b: NodeId,
    r: f64,
    l: f64,
) -> Result<ElementId, CoreError> {
    let m = c.node(&format!("{name}.m"));
    c.add_resistor(&format!("{name}.r"), a, m, r)?;
    c.add_inductor(&format!("{name}.l"), m, b, l, None)
}

fn nodes3(c: &mut Circuit, prefix: &str) -> [NodeId; 3] {
    [
        c.node(&format!("{prefix}_a")),
        c.node(&format!("{prefix}_b")),
        c.node(&format!("{prefix}_c")),
    ]
}

/// Build the test system for a case.
pub fn build(case: &DvrCase) -> Result<DvrNetwork, CoreError> {
    let n = &case.network;
    let w = 2.0 * PI * n.f;
    let mut c = Circuit::new();
    let g = NodeId::GROUND;

    // Source with Thevenin impedance.
    let src = nodes3(&mut c, "src");
    let bus13 = nodes3(&mut c, "bus13");
    c.add_three_phase_source("vs", src, g, n.source_vll, n.f, 0.0)?;
    let zs = n.source_vll * n.source_vll / n.source_scl;
    let rs = zs / (1.0 + n.source_xr * n.source_xr).sqrt();
    let xs = rs * n.source_xr;
    for k in 0..3 {
        rl(
            &mut c,
            &format!("zs_{}", PHASES[k]),
            src[k],
            bus13[k],
            rs,
            xs / w,
        )?;
    }

    // Three-winding transformer 13/115/115 kV Yg/D/D. Per-winding r and x in pu of the winding base.
    let hv1 = nodes3(&mut c, "hv1");
    let hv2 = nodes3(&mut c, "hv2");
    let side = |abc: [NodeId; 3], conn: Connection, vll: f64, s: f64, r_pu: f64, x_pu: f64| {
        let zb = match conn {
            Connection::Delta => 3.0 * vll * vll / s,
            _ => vll * vll / s,
        };
        ThreePhaseWinding {
            abc,
            conn,
            v_ll_rated: vll,
            r: r_pu * zb,
            l_leak: x_pu * zb / w,
        }
    };
    let zb1 = n.source_vll * n.source_vll / n.t1_s;
    c.add_three_phase_transformer(
        "t1",
        &[
            side(
                bus13,
                Connection::Yg,
                n.source_vll,
                n.t1_s,
                n.t1_r_pu,
                n.t1_x_pu,
            ),
            side(
                hv1,
                Connection::Delta,
                n.hv_vll,
                n.t1_s,
                n.t1_r_pu,
                n.t1_x_pu,
            ),
            side(
                hv2,
                Connection::Delta,
                n.hv_vll,
                n.t1_s,
                n.t1_r_pu,
                n.t1_x_pu,
            ),
        ],
        n.xfmr_m_pu * zb1,
        n.xfmr_m_pu * zb1 / w,
    )?;

    // The 115 kV delta system has no ground of its own: 1 Mohm per phase (a voltage transformer's worth)
    // gives it a reference without changing the fundamental-frequency behaviour.
    for (k, p) in PHASES.iter().enumerate() {
        c.add_resistor(&format!("hv1_gnd_{p}"), hv1[k], g, 1e6)?;
        c.add_resistor(&format!("hv2_gnd_{p}"), hv2[k], g, 1e6)?;
    }

    // Two 115 kV lines and two 115/11 kV D/Yg transformers.
    let pcc = nodes3(&mut c, "pcc");
    let f2 = nodes3(&mut c, "f2");
    let zb2 = 3.0 * n.hv_vll * n.hv_vll / n.t2_s;
    for (line, hv, mv) in [("line1", hv1, pcc), ("line2", hv2, f2)] {
        let end = nodes3(&mut c, &format!("{line}_end"));
        for k in 0..3 {
            rl(
                &mut c,
                &format!("{line}_{}", PHASES[k]),
                hv[k],
                end[k],
                n.line_r_km * n.line_km,
                n.line_x_km * n.line_km / w,
            )?;
        }
        let t = if line == "line1" { "t2" } else { "t3" };
        c.add_three_phase_transformer(
            t,
            &[
                side(
                    end,
                    Connection::Delta,
                    n.hv_vll,
                    n.t2_s,
                    n.t2_r_pu,
                    n.t2_x_pu,
                ),
                side(mv, Connection::Yg, n.mv_vll, n.t2_s, n.t2_r_pu, n.t2_x_pu),
            ],
            n.xfmr_m_pu * zb2,
            n.xfmr_m_pu * zb2 / w,
        )?;
    }

    // Feeder-2 load: star-grounded RL.
    let z2 = n.mv_vll * n.mv_vll / n.load2_s;
    let phi2 = n.load2_pf.acos();
    for k in 0..3 {
        rl(
            &mut c,
            &format!("load2_{}", PHASES[k]),
            f2[k],
            g,
            z2 * phi2.cos(),
            z2 * phi2.sin() / w,
        )?;
    }

    // The PCC fault: breaker + Rf per phase to ground.
    for k in 0..3 {
        let fnode = c.node(&format!("fault_{}", PHASES[k]));
        c.add_time_switch(
            &format!("fault_brk_{}", PHASES[k]),
            pcc[k],
            fnode,
            SwitchModel {
                ron: 1e-6,
                roff: 1e9,
            },
            false,
            vec![case.fault.start, case.fault.end],
            true,
        )?;
        c.add_resistor(
            &format!("fault_rf_{}", PHASES[k]),
            fnode,
            g,
            case.fault.resistance,
        )?;
    }

    // DVR, one unit per phase.
    let d = &case.dvr;
    let load = nodes3(&mut c, "load");
    let vph = n.mv_vll / 3f64.sqrt();
    let ncell = d.cells.max(1) as usize;
    let vcell = d.vdc / ncell as f64;
    let sw = SwitchModel {
        ron: d.ron,
        roff: 1e6,
    };
    let dm = DiodeModel {
        ron: d.ron,
        roff: 1e6,
        vf: 0.0,
    };
    let mut units = Vec::with_capacity(3);
    for k in 0..3 {
        let p = PHASES[k];
        let bypass = c.add_gate_switch(
            &format!("dvr_{p}.bypass"),
            pcc[k],
            load[k],
            SwitchModel {
                ron: 1e-3,
                roff: 1e6,
            },
        )?;
        c.add_capacitor(&format!("dvr_{p}.cf"), pcc[k], load[k], d.cf, None)?;
        // Injection transformer: winding 1 on the line side (pcc -> t), winding 2 on the inverter side.
        let t = c.node(&format!("dvr_{p}.t"));
        let zbh = vph * vph / d.xfmr_s;
        let vlv = vph / d.ratio;
        let zbl = vlv * vlv / d.xfmr_s;
        let inv_p = c.node(&format!("dvr_{p}.c0a"));
        let inv_n = g; // the bottom of the cascade is the inverter side's reference
        c.add_transformer(
            &format!("dvr_{p}.tx"),
            &[
                Winding {
                    pos: t,
                    neg: pcc[k],
                    v_rated: vph,
                    r: d.xfmr_r_pu * zbh,
                    l_leak: 0.5 * d.xfmr_x_pu * zbh / w,
                },
                Winding {
                    pos: inv_p,
                    neg: inv_n,
                    v_rated: vlv,
                    r: d.xfmr_r_pu * zbl,
                    l_leak: 0.5 * d.xfmr_x_pu * zbl / w,
                },
            ],
            n.xfmr_m_pu * zbh,
            n.xfmr_m_pu * zbh / w,
        )?;
        let filter_l = rl(&mut c, &format!("dvr_{p}.lf"), t, load[k], d.rf, d.lf)?;
        // Cascaded H-bridges from inv_p down to ground.
        let mut cells = Vec::with_capacity(ncell);
        let mut top = inv_p;
        for j in 0..ncell {
            let bottom = if j + 1 == ncell {
                inv_n
            } else {
                c.node(&format!("dvr_{p}.c{}a", j + 1))
            };
            let dp = c.node(&format!("dvr_{p}.c{j}p"));
            let dn = c.node(&format!("dvr_{p}.c{j}n"));
            c.add_voltage_source(&format!("dvr_{p}.c{j}.vdc"), dp, dn, Waveform::Dc(vcell))?;
            let mut leg = |name: &str, mid: NodeId| -> Result<Leg, CoreError> {
                Ok(Leg {
                    upper: c.add_igbt_diode(&format!("dvr_{p}.c{j}.{name}u"), dp, mid, sw, dm)?,
                    lower: c.add_igbt_diode(&format!("dvr_{p}.c{j}.{name}l"), mid, dn, sw, dm)?,
                })
            };
            let a = leg("a", top)?;
            let b = leg("b", bottom)?;
            cells.push(Cell { a, b });
            top = bottom;
        }
        units.push(DvrPhase {
            cells,
            bypass,
            filter_l,
            inv: (inv_p, inv_n),
        });
    }

    // The sensitive load.
    let l = &case.load;
    let mut dc_bus = None;
    match l.kind {
        LoadKind::Rl => {
            let z = n.mv_vll * n.mv_vll / l.s;
            let phi = l.pf_deg.to_radians();
            for k in 0..3 {
                rl(
                    &mut c,
                    &format!("load_{}", PHASES[k]),
                    load[k],
                    g,
                    z * phi.cos(),
                    z * phi.sin() / w,
                )?;
            }
        }
        LoadKind::Rectifier => {
            let dp = c.node("rect_p");
            let dn = c.node("rect_n");
            let dm2 = c.node("rect_m");
            let diode = DiodeModel {
                ron: 1e-3,
                roff: 1e6,
                vf: 0.0,
            };
            for k in 0..3 {
                c.add_diode(&format!("rect_d{}", k + 1), load[k], dp, diode)?;
                c.add_diode(&format!("rect_d{}", k + 4), dn, load[k], diode)?;
            }
            let vd = 3.0 * 2f64.sqrt() / PI * n.mv_vll;
            let rdc = l.rect_rdc.unwrap_or(vd * vd / l.s);
            c.add_inductor("rect_ldc", dp, dm2, l.rect_ldc, None)?;
            c.add_capacitor("rect_cdc", dm2, dn, l.rect_cdc, None)?;
            c.add_resistor("rect_rdc", dm2, dn, rdc)?;
            dc_bus = Some((dm2, dn));
        }
    }

    let dvr: [DvrPhase; 3] = units.try_into().map_err(|_| CoreError::WrongElement {
        element: "dvr".into(),
        reason: "three phases expected".into(),
    })?;
    Ok(DvrNetwork {
        circuit: c,
        pcc,
        load,
        dvr,
        dc_bus,
        v_nom_pk: vph * 2f64.sqrt(),
    })
}
