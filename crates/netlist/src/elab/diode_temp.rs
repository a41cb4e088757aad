//! ngspice 39's diode temperature law (`diotemp.c`, `DIOtempUpdate`): a SPICE `D` model's
//! parameters at TNOM turned into the ones at the device's temperature. Pure arithmetic; the
//! elaborator (`nonlinear.rs`) reads the model and reports what this returns.

use emt_core::{Sidewall, SpiceDiode, K_OVER_Q};

/// ngspice's `CONSTboltz`, J/K.
const BOLTZ: f64 = 1.38064852e-23;
/// ngspice's `CHARGE`, C.
const CHARGE: f64 = 1.6021766208e-19;
/// ngspice's `CONSTCtoK`.
pub(super) const C_TO_K: f64 = 273.15;
/// ngspice's `REFTEMP` (27 °C), K.
const REFTEMP: f64 = 27.0 + C_TO_K;
/// ngspice's limit of the temperature-adjusted grading coefficient (`DIOgradingCoeffMax`).
const M_MAX: f64 = 0.9;

/// A diode model's parameters at TNOM (ngspice's names; area and multiplier not yet applied).
#[derive(Debug, Clone, Copy)]
pub(super) struct Nominal {
    /// `IS`, A; `N`; `RS`, ohm; `BV`, V (`None`: no breakdown); `IBV`, A; `NBV`.
    pub is: f64,
    pub n: f64,
    pub rs: f64,
    pub bv: Option<f64>,
    pub ibv: f64,
    pub nbv: f64,
    /// `CJO`, F; `VJ`, V; `M`; `FC`; `TT`, s (`M` and `FC` already limited as at TNOM).
    pub cjo: f64,
    pub vj: f64,
    pub m: f64,
    pub fc: f64,
    pub tt: f64,
    /// `EG`, eV (1.11); `XTI` (3).
    pub eg: f64,
    pub xti: f64,
    /// `TRS1`, `TRS2`; `TM1`, `TM2`; `TTT1`, `TTT2`; `TCV` (per K and K^2).
    pub trs: [f64; 2],
    pub tm: [f64; 2],
    pub ttt: [f64; 2],
    pub tcv: f64,
    /// `TLEV` (0: `BV - TCV dT`, 1: `BV (1 - TCV dT)`), `TLEVC` (0: the gap-energy law of
    /// `VJ` and `CJO`, 1: `VJ - TPB (T - 27 C)`, `CJO (1 + CTA (T - 27 C))`).
    pub tlev: u8,
    pub tlevc: u8,
    pub cta: f64,
    pub tpb: f64,
    /// The instance's area factor (model or instance `AREA`) times its multiplier `m`, and `m`.
    pub area: f64,
    pub mult: f64,
    /// The sidewall: `JSW` (A; `None`: not given, no sidewall current), `NS` (`None`: not given,
    /// the current joins `IS`), `CJSW` (F), `PHP` (V), `MJSW`, `FCS`, `CTP`, `TPHP`, and the
    /// perimeter factor `PJ` times `m`.
    pub jsw: Option<f64>,
    pub ns: Option<f64>,
    pub cjsw: f64,
    pub php: f64,
    pub mjsw: f64,
    pub fcs: f64,
    pub ctp: f64,
    pub tphp: f64,
    pub pj: f64,
    /// `IKF` (alias `IK`) and `IKR`, A (`None`: not given, or below ngspice's 1e-28 A, which
    /// disables them); `ISR`, A (`None`: no recombination current); `NR` (1).
    pub ikf: Option<f64>,
    pub ikr: Option<f64>,
    pub isr: Option<f64>,
    pub nr: f64,
}

/// What the law changed that ngspice reports: the grading coefficient and the junction potential
/// limited at the temperature.
#[derive(Debug, Default, PartialEq)]
pub(super) struct Limited {
    /// `M(T)` above 0.9, before the limit.
    pub m: Option<f64>,
    /// `VJ(T)` above `1 / FC`, before the limit.
    pub vj: Option<f64>,
    /// The sidewall's `PHP(T)` above `1 / FCS`, before the limit.
    pub php: Option<f64>,
}

/// The diode `nom` at `t` (K) with its parameters measured at `tnom` (K), as ngspice 39's
/// `diotemp.c`; `Err` naming the parameter whose temperature factor is not physical (a
/// non-positive `RS` factor, `BV(T)`, `TT(T)` or `M(T)` below 0). At `t == tnom` every parameter is
/// its nominal value bit for bit (the `TLEVC` = 0 junction law is skipped there: it is the
/// identity up to rounding).
pub(super) fn at_temperature(
    nom: &Nominal,
    t: f64,
    tnom: f64,
) -> Result<(SpiceDiode, Limited), String> {
    let vt = K_OVER_Q * t;
    let dt = t - tnom;
    let quad = |c: [f64; 2]| 1.0 + c[0] * dt + c[1] * dt * dt;
    let mut lim = Limited::default();
    let mut m = nom.m * quad(nom.tm);
    if m > M_MAX {
        lim.m = Some(m);
        m = M_MAX;
    }
    if m < 0.0 {
        return Err(format!("M(T) = {m} (TM1, TM2) is negative"));
    }
    let (vj, cjo) = junction(nom, m, t, tnom);
    let (mut vj, cjo) = (vj, cjo * nom.area);
    if nom.fc > 0.0 && vj > 1.0 / nom.fc {
        lim.vj = Some(vj);
        vj = 1.0 / nom.fc;
    }
    let vte = nom.n * vt;
    let arg1 = (t / tnom - 1.0) * nom.eg / vte;
    let arg2 = nom.xti / nom.n * (t / tnom).ln();
    let is = nom.is * nom.area * (arg1 + arg2).exp();
    let bv = match nom.bv {
        None => None,
        Some(bv) => {
            let b = if nom.tlev == 0 {
                bv - nom.tcv * dt
            } else {
                bv * (1.0 - nom.tcv * dt)
            };
            if !(b > 0.0 && b.is_finite()) {
                return Err(format!(
                    "BV(T) = {b} V (BV {bv}, TCV {}) is not positive",
                    nom.tcv
                ));
            }
            Some(b)
        }
    };
    let tt = nom.tt * quad(nom.ttt);
    if tt < 0.0 {
        return Err(format!("TT(T) = {tt} s (TTT1, TTT2) is negative"));
    }
    let mut rs = nom.rs / nom.area;
    if rs != 0.0 {
        let f = quad(nom.trs);
        if !(f > 0.0 && f.is_finite()) {
            return Err(format!(
                "RS(T): 1 + TRS1 dT + TRS2 dT^2 = {f} (dT = {dt} K) is not a positive factor"
            ));
        }
        rs *= f;
    }
    let sw = sidewall(nom, t, tnom, &mut lim);
    // ngspice's `DIOtRecSatCur`: the `IS` law with `NR`
    let isr = nom.isr.map_or(0.0, |isr| {
        let vtr = nom.nr * vt;
        let arg1 = (t / tnom - 1.0) * nom.eg / vtr;
        let arg2 = nom.xti / nom.nr * (t / tnom).ln();
        isr * nom.area * (arg1 + arg2).exp()
    });
    let d = SpiceDiode {
        ikf: nom.ikf.map(|k| k * nom.area),
        ikr: nom.ikr.map(|k| k * nom.area),
        isr,
        nr: nom.nr,
        sw,
        is,
        n: nom.n,
        rs,
        bv,
        ibv: nom.ibv * nom.mult,
        nbv: nom.nbv,
        cjo,
        vj,
        m,
        fc: nom.fc,
        tt,
        vt,
    };
    Ok((d, lim))
}

/// The sidewall at `t`: `JSW PJ` through the `IS` law with `NS` (1 when not given), `PHP(T)` and
/// `CJSW(T) PJ` through the junction law with `MJSW` (not temperature-adjusted, as in ngspice 39),
/// `PHP(T)` limited to `1 / FCS`; `None` without sidewall current and charge.
fn sidewall(nom: &Nominal, t: f64, tnom: f64, lim: &mut Limited) -> Option<Sidewall> {
    let isw = nom.jsw.map_or(0.0, |j| j * nom.pj);
    let cj = nom.cjsw * nom.pj;
    if isw == 0.0 && cj == 0.0 {
        return None;
    }
    let ns = nom.ns.unwrap_or(1.0);
    let vts = ns * K_OVER_Q * t;
    let arg1 = (t / tnom - 1.0) * nom.eg / vts;
    let arg2 = nom.xti / ns * (t / tnom).ln();
    let shape = (nom.php, nom.cjsw, nom.tphp, nom.ctp);
    let (mut vj, c) = junction_law(shape, nom.mjsw, (nom.tlevc, t, tnom));
    if nom.fcs > 0.0 && vj > 1.0 / nom.fcs {
        lim.php = Some(vj);
        vj = 1.0 / nom.fcs;
    }
    Some(Sidewall {
        is: isw * (arg1 + arg2).exp(),
        ns: nom.ns,
        cj: c * nom.pj,
        vj,
        m: nom.mjsw,
        fc: nom.fcs,
    })
}

/// `VJ(T)` and `CJO(T)` (per unit area) with the grading coefficient `m` at `t`.
fn junction(nom: &Nominal, m: f64, t: f64, tnom: f64) -> (f64, f64) {
    let shape = (nom.vj, nom.cjo, nom.tpb, nom.cta);
    junction_law(shape, m, (nom.tlevc, t, tnom))
}

/// A junction's potential and zero-bias capacitance `(vj, cj)` with their `TLEVC` = 1
/// coefficients `(tpb, cta)` at `t` (the bottom's and the sidewall's alike).
fn junction_law(
    (vj0, cj0, tpb, cta): (f64, f64, f64, f64),
    m: f64,
    (tlevc, t, tnom): (u8, f64, f64),
) -> (f64, f64) {
    if tlevc == 1 {
        let d = t - REFTEMP;
        return (vj0 - tpb * d, cj0 * (1.0 + cta * d));
    }
    if t == tnom {
        return (vj0, cj0);
    }
    // the gap energy EG(T) = 1.16 - 7.02e-4 T^2 / (T + 1108) of silicon in the junction potential
    let pbfact = |t: f64| {
        let egfet = 1.16 - (7.02e-4 * t * t) / (t + 1108.0);
        let arg = -egfet / (2.0 * BOLTZ * t) + 1.1150877 / (BOLTZ * (REFTEMP + REFTEMP));
        -2.0 * (K_OVER_Q * t) * (1.5 * (t / REFTEMP).ln() + CHARGE * arg)
    };
    let (fact1, fact2) = (tnom / REFTEMP, t / REFTEMP);
    let pbo = (vj0 - pbfact(tnom)) / fact1;
    let gmaold = (vj0 - pbo) / pbo;
    let mut cap = cj0 / (1.0 + m * (400e-6 * (tnom - REFTEMP) - gmaold));
    let vj = pbfact(t) + fact2 * pbo;
    let gmanew = (vj - pbo) / pbo;
    cap *= 1.0 + m * (400e-6 * (t - REFTEMP) - gmanew);
    (vj, cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> Nominal {
        Nominal {
            is: 2.52e-9,
            n: 1.752,
            rs: 0.568,
            bv: Some(100.0),
            ibv: 1e-4,
            nbv: 1.752,
            cjo: 4e-12,
            vj: 0.75,
            m: 0.4,
            fc: 0.5,
            tt: 20e-9,
            eg: 1.11,
            xti: 3.0,
            trs: [0.0, 0.0],
            tm: [0.0, 0.0],
            ttt: [0.0, 0.0],
            tcv: 0.0,
            tlev: 0,
            tlevc: 0,
            cta: 0.0,
            tpb: 0.0,
            area: 1.0,
            mult: 1.0,
            jsw: None,
            ns: None,
            cjsw: 0.0,
            php: 1.0,
            mjsw: 0.33,
            fcs: 0.5,
            ctp: 0.0,
            tphp: 0.0,
            pj: 0.0,
            ikf: None,
            ikr: None,
            isr: None,
            nr: 1.0,
        }
    }

    fn close(a: f64, b: f64, what: &str) {
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{what}: {a} vs {b}");
    }

    #[test]
    fn at_tnom_the_parameters_are_the_nominal_ones_bit_for_bit() {
        let nom = nominal();
        let (d, lim) = at_temperature(&nom, REFTEMP, REFTEMP).unwrap();
        assert_eq!(lim, Limited::default());
        let want = SpiceDiode {
            is: nom.is,
            n: nom.n,
            rs: nom.rs,
            bv: nom.bv,
            ibv: nom.ibv,
            nbv: nom.nbv,
            cjo: nom.cjo,
            vj: nom.vj,
            m: nom.m,
            fc: nom.fc,
            tt: nom.tt,
            vt: emt_core::VT_27C,
            sw: None,
            ikf: None,
            ikr: None,
            isr: 0.0,
            nr: 1.0,
        };
        assert_eq!(d, want);
        // the knees and ISR times the area (which holds the multiplier), ISR itself at TNOM
        let nom = Nominal {
            ikf: Some(0.1),
            ikr: Some(1e-3),
            isr: Some(1e-11),
            nr: 2.0,
            area: 3.0,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, REFTEMP, REFTEMP).unwrap();
        assert_eq!(
            (d.ikf, d.ikr, d.isr, d.nr),
            (Some(0.1 * 3.0), Some(1e-3 * 3.0), 1e-11 * 3.0, 2.0)
        );
    }

    #[test]
    fn the_law_at_85_c_and_at_minus_40_c_is_ngspice_s() {
        // Independently, in python3 from diotemp.c's formulas (k = 1.38064852e-23,
        // q = 1.6021766208e-19, T = 358.15 K, TNOM = 300.15 K):
        //   vt = k/q*T; IS = 2.52e-9*exp((T/TN-1)*1.11/(1.752*vt) + 3/1.752*log(T/TN))
        //   eg = lambda t: 1.16-7.02e-4*t*t/(t+1108)
        //   pbf = lambda t: -2*k/q*t*(1.5*log(t/300.15)
        //                   + q*(-eg(t)/(2*k*t) + 1.1150877/(2*k*300.15)))
        //   pbo = (0.75-pbf(TN))/(TN/300.15); VJ = pbf(T)+T/300.15*pbo
        //   CJO = 4e-12/(1+0.4*(400e-6*(TN-300.15)-(0.75-pbo)/pbo))
        //         *(1+0.4*(400e-6*(T-300.15)-(VJ-pbo)/pbo))
        //   RS = 0.568*(1+3e-3*58+1e-5*58**2); BV = 100-0.05*58; TT = 20e-9*(1+1e-3*58)
        // vt 0.030862968602743446, IS 1.8011220248298585e-07, VJ 0.6465892593287225,
        // CJO 4.2577295983203165e-12, RS 0.68593952, BV 97.1, TT 2.116e-08
        let nom = Nominal {
            trs: [3e-3, 1e-5],
            tcv: 0.05,
            ttt: [1e-3, 0.0],
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, 85.0 + C_TO_K, REFTEMP).unwrap();
        close(d.vt, 0.030862968602743446, "vt");
        close(d.is, 1.8011220248298585e-07, "is");
        close(d.vj, 0.6465892593287225, "vj");
        close(d.cjo, 4.2577295983203165e-12, "cjo");
        close(d.rs, 0.68593952, "rs");
        close(d.bv.unwrap(), 97.1, "bv");
        close(d.tt, 2.116e-8, "tt");
        // -40 C with TNOM = 25 C, IS 1e-14, N 1, M 0.5 (the same python, T = 233.15, TN = 298.15):
        // vt 0.020091305681221933, IS 2.809873142282261e-20, VJ 0.8604573068683006,
        // CJO 3.651105591718179e-12
        let nom = Nominal {
            is: 1e-14,
            n: 1.0,
            m: 0.5,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, -40.0 + C_TO_K, 25.0 + C_TO_K).unwrap();
        close(d.vt, 0.020091305681221933, "vt");
        close(d.is, 2.809873142282261e-20, "is");
        close(d.vj, 0.8604573068683006, "vj");
        close(d.cjo, 3.651105591718179e-12, "cjo");
    }

    #[test]
    fn the_recombination_current_at_85_c_and_at_minus_40_c_is_ngspice_s() {
        // diotemp.c's DIOtRecSatCur in python3 (k, q as above): ISR AREA exp((T/TN - 1) EG /
        // (NR vt) + XTI/NR log(T/TN)); ISR 1e-11, NR 2.1, AREA 2 at T = 358.15, TN = 300.15 K:
        // 7.045546343730061e-10; ISR 1e-11, NR 1.8, EG 1.2, XTI 2.5 at 233.15 K, TN 298.15 K:
        // 5.128339341333274e-15
        let nom = Nominal {
            isr: Some(1e-11),
            nr: 2.1,
            area: 2.0,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, 85.0 + C_TO_K, REFTEMP).unwrap();
        close(d.isr, 7.045546343730061e-10, "isr 85 C");
        let nom = Nominal {
            isr: Some(1e-11),
            nr: 1.8,
            eg: 1.2,
            xti: 2.5,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, -40.0 + C_TO_K, 25.0 + C_TO_K).unwrap();
        close(d.isr, 5.128339341333274e-15, "isr -40 C");
        // without ISR none, whatever NR
        let (d, _) = at_temperature(
            &Nominal {
                nr: 3.0,
                ..nominal()
            },
            358.15,
            REFTEMP,
        )
        .unwrap();
        assert_eq!(d.isr, 0.0);
    }

    #[test]
    fn the_sidewall_at_85_c_is_ngspice_s() {
        // The same python (pbf, T = 358.15, TN = 300.15), JSW 5e-15, NS 1.3, PJ 4, PHP 0.9,
        // CJSW 2p, MJSW 0.25:
        //   ISW = 5e-15*4*exp((T/TN-1)*1.11/(1.3*vt) + 3/1.3*log(T/TN))
        //   pbo = (0.9-pbf(TN))/(TN/300.15); PHP = pbf(T)+T/300.15*pbo
        //   CJSW = 4*2e-12/(1+0.25*(0-(0.9-pbo)/pbo))*(1+0.25*(400e-6*58-(PHP-pbo)/pbo))
        // ISW 6.3073032195997395e-12, PHP 0.8255747665750994, CJSW 8.21178941785295e-12;
        // TLEVC 1 (PHP 0.8, TPHP 1e-3, CTP 4e-3, PJ 2): 0.8 - 1e-3*58 = 0.742, 2p*(1+4e-3*58)
        let nom = Nominal {
            jsw: Some(5e-15),
            ns: Some(1.3),
            cjsw: 2e-12,
            php: 0.9,
            mjsw: 0.25,
            pj: 4.0,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, 85.0 + C_TO_K, REFTEMP).unwrap();
        let sw = d.sw.unwrap();
        close(sw.is, 6.3073032195997395e-12, "isw");
        close(sw.vj, 0.8255747665750994, "php");
        close(sw.cj, 8.21178941785295e-12, "cjsw");
        assert_eq!((sw.ns, sw.m, sw.fc), (Some(1.3), 0.25, 0.5));
        let nom = Nominal {
            cjsw: 1e-12,
            php: 0.8,
            tphp: 1e-3,
            ctp: 4e-3,
            tlevc: 1,
            pj: 2.0,
            ..nominal()
        };
        let (d, _) = at_temperature(&nom, 85.0 + C_TO_K, REFTEMP).unwrap();
        let sw = d.sw.unwrap();
        close(sw.vj, 0.742, "php tlevc 1");
        close(sw.cj, 2.464e-12, "cjsw tlevc 1");
        assert_eq!(sw.is, 0.0);
        // no perimeter: no sidewall
        let nom = Nominal {
            jsw: Some(1e-14),
            cjsw: 1e-12,
            ..nominal()
        };
        assert!(at_temperature(&nom, 85.0 + C_TO_K, REFTEMP)
            .unwrap()
            .0
            .sw
            .is_none());
    }

    #[test]
    fn the_limits_and_the_refusals() {
        // M(T) above 0.9 is limited; VJ(T) above 1 / FC too (FC = 0.95, VJ 1.05 at -40 C)
        let nom = Nominal {
            vj: 1.0,
            fc: 0.95,
            ..nominal()
        };
        let (d, lim) = at_temperature(&nom, -40.0 + C_TO_K, REFTEMP).unwrap();
        assert!(
            lim.vj.is_some_and(|v| v > 1.0 / 0.95) && d.vj == 1.0 / 0.95,
            "{lim:?}"
        );
        let nom = Nominal {
            tm: [3e-2, 0.0],
            ..nominal()
        };
        let (d, lim) = at_temperature(&nom, 100.0 + C_TO_K, REFTEMP).unwrap();
        assert!(lim.m.is_some_and(|m| (m - 0.4 * 3.19).abs() < 1e-12) && d.m == 0.9);
        assert!(at_temperature(&nom, -40.0 + C_TO_K, REFTEMP)
            .unwrap_err()
            .contains("M(T)"));
        // BV(T) through zero, a negative RS factor
        let bad = Nominal {
            tcv: 2.0,
            ..nominal()
        };
        assert!(at_temperature(&bad, 85.0 + C_TO_K, REFTEMP)
            .unwrap_err()
            .contains("BV(T)"));
        let bad = Nominal {
            trs: [-0.1, 0.0],
            ..nominal()
        };
        assert!(at_temperature(&bad, 85.0 + C_TO_K, REFTEMP)
            .unwrap_err()
            .contains("RS(T)"));
    }
}
