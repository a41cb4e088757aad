* Energisation of a 150 km transposed 400 kV line, open at the far end (issue 17's study).
* Included by energisation_400kv*.cir, which set before the include:
*   usepi=0|1    the line as a Bergeron line (0) or a nominal coupled pi-section cascade (1)
*   nsec=N    pi sections (used when usepi=1)
*   pir=0|1   closing without (0) or with (1) pre-insertion resistors
* The study and its results: docs/validation.md, "Line energisation study (400 kV, 150 km)".
*
* Line: typical textbook values of a 400 kV single-circuit line (quad or triple bundle), per km:
*   r1=0.03 ohm, l1=0.93 mH, c1=12.5 nF (Zc1 = 273 ohm, v1 = 293 km/ms, tau1 = 0.512 ms)
*   r0=0.30 ohm, l0=3.0 mH,  c0=8.0 nF  (Zc0 = 612 ohm, v0 = 204 km/ms, tau0 = 0.735 ms)
.param km=150 r1=0.03m l1=0.93u c1=12.5p r0=0.3m l0=3u c0=8p
* Source: 400 kV (rms line-to-line), 50 Hz, short-circuit power ssc = 10 GVA (14.4 kA) with
* X/R = 15, as an uncoupled R-L per phase (so X0 = X1 = 16 ohm, L = 50.8 mH)
.param vll=400k f=50 ssc=10g xr=15
.param zs={vll^2/ssc} rs={zs/sqrt(1+xr^2)} ls={rs*xr/(2*pi*f)}
* Pole closing instants (s): a at ta = 5.0 ms (v_a at its positive peak), c at 7.5 ms (v_c at
* -0.97 pu), b at 10.0 ms (v_b at +0.87 pu): a 5 ms spread, each pole near its own peak (a severe
* case). Poles b and c close dtb and dtc after pole a (the statistical study of
* netlists/studies/ draws ta, dtb and dtc; 5m + 5m and 5m + 2.5m are exactly 10m and 7.5m)
.param ta=5m dtb=5m dtc=2.5m
.param tb={ta+dtb} tc={ta+dtc}
* Pre-insertion: rpir ohm in series with an auxiliary contact closing at the pole's instant,
* bypassed by the main contact tins later
.param rpir=400 tins=8m
* breaker contact resistances (ohm)
.param ron=1m roff=1e9

.emt vsrc3 VS s_a s_b s_c 0 vll={vll} f={f} phase=0
RSA s_a m_a {rs}
LSA m_a src_a {ls}
RSB s_b m_b {rs}
LSB m_b src_b {ls}
RSC s_c m_c {rs}
LSC m_c src_c {ls}

.if (pir == 0)
.emt breaker BA src_a snd_a t={ta} ron={ron} roff={roff}
.emt breaker BB src_b snd_b t={tb} ron={ron} roff={roff}
.emt breaker BC src_c snd_c t={tc} ron={ron} roff={roff}
.else
* auxiliary contacts in series with the closing resistors, closing first
.emt breaker BXA src_a x_a t={ta} ron={ron} roff={roff}
.emt breaker BXB src_b x_b t={tb} ron={ron} roff={roff}
.emt breaker BXC src_c x_c t={tc} ron={ron} roff={roff}
RPA x_a snd_a {rpir}
RPB x_b snd_b {rpir}
RPC x_c snd_c {rpir}
* main contacts in parallel, closing tins later (the resistors are then shorted)
.emt breaker BA src_a snd_a t={ta+tins} ron={ron} roff={roff}
.emt breaker BB src_b snd_b t={tb+tins} ron={ron} roff={roff}
.emt breaker BC src_c snd_c t={tc+tins} ron={ron} roff={roff}
.endif

.if (usepi == 0)
.emt line L1 snd_a snd_b snd_c rcv_a rcv_b rcv_c r1={r1} l1={l1} c1={c1} r0={r0} l0={l0} c0={c0} length={km*1k}
.else
.emt line L1 snd_a snd_b snd_c rcv_a rcv_b rcv_c r1={r1} l1={l1} c1={c1} r0={r0} l0={l0} c0={c0} length={km*1k} model=pi sections={nsec}
.endif

* 60 ms at 1 us: the closings and four cycles after the last one
.tran 1u 60m 0 1u uic
.probe v(rcv_a) v(rcv_b) v(rcv_c) v(snd_a) v(snd_b) v(snd_c)
