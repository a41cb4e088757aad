//! Parameters of the nonlinear two-terminal devices solved by the Newton iteration of the step
//! (`sim/newton.rs`): the SPICE junction diode and the surge arrester. Plain data; the device
//! equations are in `elements/nonlinear.rs` and `docs/models.md`.

/// Boltzmann's constant over the elementary charge with ngspice's constants (`CONSTKoverQ` =
/// `CONSTboltz` 1.38064852e-23 J/K / `CHARGE` 1.6021766208e-19 C), V/K.
pub const K_OVER_Q: f64 = 1.38064852e-23 / 1.6021766208e-19;

/// Thermal voltage kT/q at ngspice's default temperature 27 °C (300.15 K), V.
pub const VT_27C: f64 = K_OVER_Q * 300.15;

/// The static law of a SPICE diode (ngspice's `D` model, its parameters at the device's temperature: `vt`): forward and
/// reverse `Is (exp(v / (N Vt)) - 1)` (below `-3 N Vt` ngspice's cubic reverse law), breakdown
/// `-Is exp(-(v + BV') / (NBV Vt))` below `-BV'`, `BV'` matched to `IBV` at `BV` as ngspice does;
/// `gmin` (1e-12 S) across the junction. The series resistance `Rs` is a separate resistor to an
/// internal node (`Circuit::add_spice_diode`). Its charge (ngspice `dioload.c`): the depletion
/// charge of `CJO`, `VJ`, `M` (linearised above `FC VJ`) and the diffusion charge `TT` times the
/// junction current (without `gmin`); none when `cjo` and `tt` are 0. With `ISR` the
/// recombination current `ISR (exp(v/(NR Vt)) - 1) ((1 - v/VJ)^2 + 0.005)^(M/2)` joins the forward
/// region (`v >= -3 N Vt`); the high-injection knee `IKF` divides the total forward current `i > 0`
/// by `1 + sqrt(i/IKF)`, the reverse knee `IKR` a reverse current below `-3 N Vt` (breakdown
/// included) by `1 + sqrt(-i/IKR)` (ngspice 39's `dioload.c`; `gmin` added after the knee).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpiceDiode {
    /// Saturation current `IS` times the area factor, A.
    pub is: f64,
    /// Emission coefficient `N`.
    pub n: f64,
    /// Series resistance `RS` divided by the area factor, ohm (0: none).
    pub rs: f64,
    /// Reverse breakdown voltage `BV`, V (`None`: no breakdown).
    pub bv: Option<f64>,
    /// Current at the breakdown voltage `IBV` (times the area factor), A.
    pub ibv: f64,
    /// Breakdown emission coefficient `NBV` (ngspice's default: `N`).
    pub nbv: f64,
    /// Zero-bias junction capacitance `CJO` times the area factor, F (0: no depletion charge).
    pub cjo: f64,
    /// Junction potential `VJ`, V (ngspice's default 1).
    pub vj: f64,
    /// Grading coefficient `M` (ngspice's default 0.5; below 1).
    pub m: f64,
    /// Forward-bias depletion capacitance coefficient `FC` (ngspice's default 0.5; below 1).
    pub fc: f64,
    /// Transit time `TT`, s (0: no diffusion charge).
    pub tt: f64,
    /// The thermal voltage `k T / q` at the device's temperature, V ([`VT_27C`] at 27 °C; the
    /// other parameters are the ones at that temperature, from ngspice's `diotemp.c`).
    pub vt: f64,
    /// The sidewall (perimeter) junction, when the model has one (`JSW` or `CJSW`/`CJP`).
    pub sw: Option<Sidewall>,
    /// The forward knee current `IKF` times the area factor, A (`None`: no knee; positive).
    pub ikf: Option<f64>,
    /// The reverse knee current `IKR` times the area factor, A (`None`: no knee; positive).
    pub ikr: Option<f64>,
    /// The recombination saturation current `ISR` times the area factor at the device's
    /// temperature (ngspice's `DIOtRecSatCur`), A (0: no recombination current).
    pub isr: f64,
    /// The recombination emission coefficient `NR` (ngspice's default 1).
    pub nr: f64,
}

/// A SPICE diode's sidewall junction (ngspice 39's `dioload.c`): its current `ISW (exp(v/(NS Vt))
/// - 1)` with the bottom junction's three regions (the breakdown `BV'` and `NBV` the bottom's) when
/// `NS` is given, else `ISW` added to `IS` in the bottom junction's law; its depletion charge of
/// `CJSW`, `PHP`, `MJSW` (linearised above `FCS PHP`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sidewall {
    /// Saturation current `JSW` times the perimeter factor `PJ`, A (0: none).
    pub is: f64,
    /// Its own emission coefficient `NS` (`None`: `ISW` joins `IS`).
    pub ns: Option<f64>,
    /// Zero-bias capacitance `CJSW` times `PJ`, F (0: no sidewall charge).
    pub cj: f64,
    /// Junction potential `PHP`, V (ngspice's default 1).
    pub vj: f64,
    /// Grading coefficient `MJSW` (ngspice's default 0.33; below 1).
    pub m: f64,
    /// Forward-bias coefficient `FCS` (ngspice's default 0.5; below 1).
    pub fc: f64,
}

impl SpiceDiode {
    /// Whether the junction stores charge (`CJO`, `TT` or the sidewall's `CJSW` nonzero).
    pub fn has_charge(&self) -> bool {
        self.cjo != 0.0 || self.tt != 0.0 || self.sw.is_some_and(|s| s.cj != 0.0)
    }
}

impl Default for SpiceDiode {
    /// ngspice's defaults: `IS` 1e-14 A, `N` 1, no `RS`, no breakdown, `IBV` 1e-3 A, `NBV` = `N`,
    /// no charge (`CJO` 0, `TT` 0; `VJ` 1 V, `M` 0.5, `FC` 0.5), no knees, no recombination
    /// current (`NR` 1), at 27 °C.
    fn default() -> Self {
        SpiceDiode {
            is: 1e-14,
            n: 1.0,
            rs: 0.0,
            bv: None,
            ibv: 1e-3,
            nbv: 1.0,
            cjo: 0.0,
            vj: 1.0,
            m: 0.5,
            fc: 0.5,
            tt: 0.0,
            vt: VT_27C,
            sw: None,
            ikf: None,
            ikr: None,
            isr: 0.0,
            nr: 1.0,
        }
    }
}

/// The V-I law of a surge arrester (metal-oxide varistor), odd-symmetric in `v`.
#[derive(Debug, Clone, PartialEq)]
pub enum ArresterLaw {
    /// `i = iref sgn(v) |v / vref|^alpha`.
    Power {
        /// Reference voltage, V.
        vref: f64,
        /// Current at the reference voltage, A.
        iref: f64,
        /// Exponent.
        alpha: f64,
    },
    /// V-I points `(v, i)` with `v` and `i` positive and increasing, interpolated linearly in
    /// `log v` - `log i`; beyond the last point its last slope continues, below the first point the
    /// first segment's slope (a power law through the first two points) continues to 0.
    Table(Vec<(f64, f64)>),
}

/// A nonlinear two-terminal device of the circuit (current from terminal a to terminal b).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum NlDevice {
    /// The junction of a SPICE diode (anode a, cathode b; `rs` is the builder's separate resistor).
    Junction(SpiceDiode),
    /// A surge arrester.
    Arrester(ArresterLaw),
    /// A behavioural current source (SPICE `B ... I={expr}`): current a -> b through it.
    Behavioural(BehavLaw),
}

/// The law of a behavioural current source: `expr` over the inputs `time` (input 0, s) and the
/// voltages `v(p) - v(q)` of `sense` (input `k` is `sense[k - 1]`, V).
#[derive(Debug, Clone, PartialEq)]
pub struct BehavLaw {
    /// The compiled expression (`1 + sense.len()` inputs).
    pub expr: crate::behav::Expr,
    /// The sensed node pairs.
    pub sense: Vec<(crate::NodeId, crate::NodeId)>,
}
