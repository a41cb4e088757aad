* Energising T2 (the DVR test system's 115/11 kV feeder-1 transformer, docs/test-system.md) with
* residual flux: the circuit of the study in docs/inrush.md. The upstream network is the DVR test
* system's (grid.cir: source, T1, the two 115 kV lines, T3 with the feeder-2 load); the PCC carries
* the sensitive load (0.4 MVA, 45 degrees; the DVR bypassed). Parameters (set by the including file):
*   sat   1: T2's core saturates (the curve below, residual fluxes phi0a..c in pu); 0: T2 as in the
*         DVR system (linear 500 pu magnetising inductance), the baseline of the same start
*   ph    source phase (degrees): T2's delta winding a sees about vpk*sin(w*t + ph*pi/180)
*   phi0a, phi0b, phi0c  residual flux linkage of T2's units, pu of the rated peak flux
* The whole network is energised at t = 0 (emt has no steady-state start yet); the baseline run
* (sat = 0) shows what of the PCC voltage's start is not the inrush.
.include ../dvr/grid.cir
.include ../dvr/loads.cir

.param f=50 vsrc=13k scl=1000meg xr=10 t1_s=100meg t1_r=0.002 t1_x=0.04 vhv=115k
.param line_km=20 line_r=0.1 line_x=0.4 t2_s=15meg t2_r=0.002 t2_x=0.05 xfmr_m=500 vmv=11k
.param load2_s=3meg load2_pf=0.9 load_s=0.4meg load_pf=0.7071067811865476
* T2's winding-1 (delta, 115 kV) bases: impedance, inductance, peak current, peak flux linkage
.param zh={3*vhv^2/t2_s} w={2*pi*f} ib={sqrt(2)*t2_s/(3*vhv)} fb={sqrt(2)*vhv/w}

* the source behind its Thevenin impedance (grid13 of grid.cir, with a phase)
.param zs={vsrc^2/scl} rs={zs/sqrt(1+xr^2)}
.emt vsrc3 VS s_a s_b s_c 0 vll={vsrc} f={f} phase={ph}
Ra s_a m_a {rs}
La m_a src_a {rs*xr/w}
Rb s_b m_b {rs}
Lb m_b src_b {rs*xr/w}
Rc s_c m_c {rs}
Lc m_c src_c {rs*xr/w}

XT1 src_a src_b src_c hv1_a hv1_b hv1_c hv2_a hv2_b hv2_c t1bank params: vl={vsrc} vh={vhv} s={t1_s} r={t1_r} x={t1_x} mpu={xfmr_m} f={f}
XL1 hv1_a hv1_b hv1_c e1_a e1_b e1_c line params: km={line_km} r={line_r} x={line_x} f={f}
XL2 hv2_a hv2_b hv2_c e2_a e2_b e2_c line params: km={line_km} r={line_r} x={line_x} f={f}
XT3 e2_a e2_b e2_c f2_a f2_b f2_c t2 params: vh={vhv} vl={vmv} s={t2_s} r={t2_r} x={t2_x} mpu={xfmr_m} f={f}
XLD2 f2_a f2_b f2_c rlload params: s={load2_s} pf={load2_pf} vll={vmv} f={f}

* T2: D/Yg 115/11 kV 15 MVA, r = 0.002 pu and x = 0.05 pu per winding, core loss 500 pu.
* Saturation curve of each unit's delta winding (peak current pu of ib, flux linkage pu of fb):
* 500 pu to 1.0 pu flux, the knee (0.01, 1.15) and (0.05, 1.25), 0.21 pu to (1, 1.45), then the
* air-core slope 0.2 pu continued (about twice the leakage); in parallel the absent lm (1e6 H).
.param zl={vmv^2/t2_s}
.if (sat == 1)
.emt xfmr3 T2 e1_a e1_b e1_c pcc_a pcc_b pcc_c conn=d,yg vll={vhv},{vmv} r={t2_r*zh},{t2_r*zl} l={t2_x*zh/w},{t2_x*zl/w} rm={xfmr_m*zh}
+ sat=({0.002*ib} {1.0*fb} {0.01*ib} {1.15*fb} {0.05*ib} {1.25*fb} {1.0*ib} {1.45*fb} {2.0*ib} {1.65*fb})
+ phi0={phi0a*fb},{phi0b*fb},{phi0c*fb}
.else
.emt xfmr3 T2 e1_a e1_b e1_c pcc_a pcc_b pcc_c conn=d,yg vll={vhv},{vmv} r={t2_r*zh},{t2_r*zl} l={t2_x*zh/w},{t2_x*zl/w} rm={xfmr_m*zh} lm={xfmr_m*zh/w}
.endif
XLD pcc_a pcc_b pcc_c rlload params: s={load_s} pf={load_pf} vll={vmv} f={f}

.tran 10u 1 0 10u uic
.probe i(xl1.ra) i(xl1.rb) i(xl1.rc) v(pcc_a) v(pcc_b) v(pcc_c) v(e1_a,e1_b)
