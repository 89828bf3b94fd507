//! The lung model (14)–(17): inflow under effort, a closed-form volume,
//! the breath phase on the step grid, the validated ranges.

use testlung::lung::{p_mus, period_steps, validate_effort, validate_lung, Lung};
use testlung::params::{EffortParams, LungParams};

/// Effort of (15)–(17) written out again from the paper: −p̂(1 − e^{−5t/T_i})
/// on (0, T_i], −p̂ e^{−4(t−T_i)/T_e} on (T_i, T_i+T_e], else 0.
fn paper_p_mus(e: &EffortParams, t: f64) -> f64 {
    let t = t.rem_euclid(1.0 / e.rate);
    if t > 0.0 && t <= e.t_insp {
        -e.amplitude * (1.0 - (-5.0 * t / e.t_insp).exp())
    } else if t > e.t_insp && t <= e.t_insp + e.t_exp {
        -e.amplitude * (-4.0 * (t - e.t_insp) / e.t_exp).exp()
    } else {
        0.0
    }
}

/// Closed-form volume of (14) for constant p_aw from rest V(0) = C·p_aw.
/// With W = V − C·p_aw, τ = RC: R Ẇ + W/C = −p_mus, so
/// W(t) = −(1/R) ∫₀ᵗ e^{−(t−s)/τ} p_mus(s) ds. Piecewise:
/// - inspiration (a = 5/T_i): W = p̂C(1 − e^{−t/τ}) − (p̂/R)(e^{−at} − e^{−t/τ})/(1/τ − a);
/// - expiration (b = 4/T_e, s = t − T_i): W = W(T_i)e^{−s/τ} + (p̂/R)(e^{−bs} − e^{−s/τ})/(1/τ − b);
/// - pause (s = t − T_i − T_e): W = W(T_i + T_e) e^{−s/τ}.
fn closed_form_volume(l: &LungParams, e: &EffortParams, p_aw: f64, t: f64) -> f64 {
    let (r, c, p) = (l.resistance, l.compliance, e.amplitude);
    let tau = r * c;
    let a = 5.0 / e.t_insp;
    let b = 4.0 / e.t_exp;
    let insp = |t: f64| p * c * (1.0 - (-t / tau).exp()) - p / r * ((-a * t).exp() - (-t / tau).exp()) / (1.0 / tau - a);
    let exp_ = |s: f64| insp(e.t_insp) * (-s / tau).exp() + p / r * ((-b * s).exp() - (-s / tau).exp()) / (1.0 / tau - b);
    let w = if t <= e.t_insp {
        insp(t)
    } else if t <= e.t_insp + e.t_exp {
        exp_(t - e.t_insp)
    } else {
        exp_(e.t_exp) * (-(t - e.t_insp - e.t_exp) / tau).exp()
    };
    c * p_aw + w
}

fn slow_lung() -> (LungParams, EffortParams) {
    // R = 2 hPa·s/L, C = 0.03 L/hPa: τ = 60 ms (not the default 15 ms), a
    // breath of 4 s with T_i = 1.2 s, T_e = 1.6 s, p̂ = 8 hPa.
    (
        LungParams { resistance: 2e5, compliance: 3e-7 },
        EffortParams { enabled: true, amplitude: 800.0, rate: 0.25, t_insp: 1.2, t_exp: 1.6 },
    )
}

/// Catches: the sign of the effort term in the volume increment flipped
/// (`− M_j` → `+ M_j`), a wrong step constant φ or (1 − φ)C, the volume not
/// advanced, p_aw entering with the wrong sign or scale. The lung's volume
/// at every step must equal the closed form above (an inspiratory effort,
/// p_mus ≤ 0, draws air in: the volume rises by ≈ C·p̂ during inspiration).
#[test]
fn volume_follows_the_closed_form_under_effort() {
    let (lp, e) = slow_lung();
    let (ts, p_aw) = (1e-3, 500.0);
    let mut lung = Lung::new(lp, e, ts, p_aw).unwrap();
    let n = lung.period_steps();
    assert_eq!(n, 4000);
    let scale = lp.compliance * e.amplitude; // 0.24 L
    let mut worst = 0.0f64;
    for k in 0..n {
        let t = k as f64 * ts;
        let o = lung.step(p_aw);
        let v = closed_form_volume(&lp, &e, p_aw, t);
        worst = worst.max((o.volume - v).abs());
        // the reported flow is the mean over the coming step
        let q = (closed_form_volume(&lp, &e, p_aw, t + ts) - v) / ts;
        assert!((o.flow - q).abs() <= 1e-9 * scale / ts, "t = {t}: flow {} vs {q}", o.flow);
        assert_eq!(o.p_mus, paper_p_mus(&e, t), "p_mus at t = {t}");
    }
    assert!(worst <= 1e-9 * scale, "max volume deviation {worst} m³");
    // the volume rose by almost C·p̂ at the end of inspiration
    let rise = closed_form_volume(&lp, &e, p_aw, e.t_insp) - lp.compliance * p_aw;
    assert!(rise > 0.95 * scale && rise < scale, "rise {rise}");
}

/// Catches: the effort pushing air out instead of in (sign of p_mus or of
/// its term in the increment). During the whole inspiration the flow into
/// the lung is positive, during the effort's relaxation negative, for any
/// constant airway pressure, and the lung at rest without effort has no flow.
#[test]
fn an_inspiratory_effort_produces_inflow() {
    let (lp, e) = slow_lung();
    let ts = 1e-3;
    for p_aw in [0.0, 500.0, 2000.0] {
        let mut lung = Lung::new(lp, e, ts, p_aw).unwrap();
        for k in 0..lung.period_steps() {
            let t = k as f64 * ts;
            let o = lung.step(p_aw);
            if t > 0.0 && t < e.t_insp {
                assert!(o.flow > 0.0 && o.p_mus < 0.0, "p_aw {p_aw}, t {t}: flow {} p_mus {}", o.flow, o.p_mus);
            }
            if t > e.t_insp + 0.2 && t < e.t_insp + e.t_exp {
                assert!(o.flow < 0.0, "p_aw {p_aw}, t {t}: flow {}", o.flow);
            }
        }
        let passive = EffortParams { enabled: false, ..e };
        let mut rest = Lung::new(lp, passive, ts, p_aw).unwrap();
        for _ in 0..100 {
            let o = rest.step(p_aw);
            assert!(o.flow.abs() <= 1e-15, "{}", o.flow);
            assert_eq!(o.p_mus, 0.0);
        }
    }
}

/// Catches: an airway-pressure step moving the volume the wrong way or by
/// the wrong amount. Without effort a step of Δp from rest fills
/// C·Δp·(1 − e^{−t/τ}) (here to more than 99.9 % within 10 τ).
#[test]
fn a_pressure_rise_fills_the_passive_lung_by_c_times_dp() {
    let (lp, e) = slow_lung();
    let passive = EffortParams { enabled: false, ..e };
    let ts = 1e-3;
    let mut lung = Lung::new(lp, passive, ts, 0.0).unwrap();
    let dp = 1500.0;
    let tau = lp.resistance * lp.compliance;
    for k in 0..600 {
        let o = lung.step(dp);
        let want = lp.compliance * dp * (1.0 - (-(k as f64) * ts / tau).exp());
        assert!((o.volume - want).abs() <= 1e-12 * lp.compliance * dp, "k = {k}");
    }
}

/// Catches: `Lung::output` advancing the lung (it is documented as pure)
/// or differing from what `step` returns for the same p_aw.
#[test]
fn output_is_pure_and_equals_the_step() {
    let (lp, e) = slow_lung();
    let mut lung = Lung::new(lp, e, 1e-3, 300.0).unwrap();
    for _ in 0..1500 {
        let a = lung.output(300.0);
        let b = lung.output(300.0);
        assert_eq!(a, b);
        assert_eq!(lung.step(300.0), a);
    }
}

/// Catches: the step index counting backwards or not at all, and the phase
/// wrapping at the wrong step (`==` → `!=`, wrap at N ± 1): after n steps
/// `step_index()` is n, and the muscle pressure repeats with period N.
#[test]
fn step_index_counts_up_and_the_breath_repeats_every_n_steps() {
    let (lp, e) = slow_lung();
    let mut lung = Lung::new(lp, e, 1e-3, 0.0).unwrap();
    let n = lung.period_steps() as usize;
    let first: Vec<f64> = (0..n).map(|_| lung.step(0.0).p_mus).collect();
    assert_eq!(lung.step_index(), n as u64);
    for k in 0..2 * n {
        assert_eq!(lung.step(0.0).p_mus, first[k % n], "step {}", n + k);
    }
    assert_eq!(lung.step_index(), 3 * n as u64);
}

/// Catches: a mid-run retune that lands on the wrong breath phase (the step
/// counter reset, counted backwards, or the phase not re-derived as k mod N
/// for the new period). After the retune at step k0 the lung must give the
/// muscle pressure of a fresh lung with the new settings run for k0 steps,
/// and, once the old volume has decayed (many τ), the same flow.
#[test]
fn a_mid_run_retune_lands_on_the_same_breath_phase_as_a_fresh_run() {
    let (lp, e) = slow_lung();
    let ts = 1e-3;
    // new settings: another period (20 /min → 3000 steps), T_i, R and C
    let lp2 = LungParams { resistance: 1e5, compliance: 1.5e-7 };
    let e2 = EffortParams { rate: 20.0 / 60.0, t_insp: 1.0, t_exp: 1.2, amplitude: 1000.0, enabled: true };
    for k0 in [1234u64, 4000, 7777] {
        let mut a = Lung::new(lp, e, ts, 500.0).unwrap();
        for _ in 0..k0 {
            a.step(500.0);
        }
        a.retune(lp2, e2).unwrap();
        assert_eq!(a.step_index(), k0);
        assert_eq!(a.period_steps(), 3000);
        let mut b = Lung::new(lp2, e2, ts, 500.0).unwrap();
        for _ in 0..k0 {
            b.step(500.0);
        }
        for j in 0..4000 {
            let (oa, ob) = (a.step(500.0), b.step(500.0));
            assert_eq!(oa.p_mus, ob.p_mus, "k0 {k0}, step {}", k0 + j);
            assert_eq!(oa.p_mus, paper_p_mus(&e2, ((k0 + j) % 3000) as f64 * ts));
            if j > 500 {
                assert!((oa.flow - ob.flow).abs() <= 1e-12, "k0 {k0}, j {j}: {} vs {}", oa.flow, ob.flow);
            }
        }
        // set_effort / set_mechanics are the same retune, one half each
        let mut c = Lung::new(lp, e, ts, 500.0).unwrap();
        for _ in 0..k0 {
            c.step(500.0);
        }
        c.set_effort(e2).unwrap();
        c.set_mechanics(lp2).unwrap();
        assert_eq!((c.mechanics(), c.effort()), (&lp2, &e2));
        let mut d = Lung::new(lp2, e2, ts, 500.0).unwrap();
        for _ in 0..k0 {
            d.step(500.0);
        }
        for _ in 0..3000 {
            assert_eq!(c.step(500.0).p_mus, d.step(500.0).p_mus);
        }
    }
}

/// Catches: a retune that changes the kept volume or the elastic recoil
/// (a flow spike), or that applies the new mechanics only partly (φ and
/// (1 − φ)C not recomputed). A passive lung at rest under p is retuned to a
/// new C: the recoil stays p, so it stays at rest (no flow at all); then a
/// pressure step to p2 fills it along the closed-form exponential of the
/// new τ = R·C_new by C_new·(p2 − p).
#[test]
fn a_retune_keeps_the_volume_and_the_recoil_and_applies_the_new_mechanics() {
    let (lp, e) = slow_lung();
    let passive = EffortParams { enabled: false, ..e };
    let (ts, p, p2) = (1e-3, 1000.0, 1500.0);
    let mut l = Lung::new(lp, passive, ts, p).unwrap();
    for _ in 0..10 {
        l.step(p);
    }
    let v0 = lp.compliance * p;
    let lp2 = LungParams { resistance: 1e5, compliance: 1e-7 };
    l.set_mechanics(lp2).unwrap();
    for _ in 0..50 {
        let o = l.step(p);
        assert!(o.flow.abs() <= 1e-12 * v0 / ts, "flow after a compliance change at rest: {}", o.flow);
        assert!((o.volume - v0).abs() <= 1e-12 * v0);
    }
    let tau2 = lp2.resistance * lp2.compliance;
    for k in 0..100 {
        let o = l.step(p2);
        let want = v0 + lp2.compliance * (p2 - p) * (1.0 - (-(k as f64) * ts / tau2).exp());
        assert!((o.volume - want).abs() <= 1e-12 * v0, "k {k}: {} vs {want}", o.volume);
    }
}

/// Catches: `>`/`>=` swaps and dropped conditions in the lung and effort
/// validation. Each bound: the value at the bound accepted (where the
/// documented range includes it), just beyond refused, naming the key.
#[test]
fn lung_and_effort_validation_bounds() {
    let ok = LungParams::default();
    assert!(validate_lung(&ok).is_ok());
    for (r, c, key) in [
        (0.0, 1.5e-7, "lung.resistance"),
        (-1.0, 1.5e-7, "lung.resistance"),
        (f64::INFINITY, 1.5e-7, "lung.resistance"),
        (f64::NAN, 1.5e-7, "lung.resistance"),
        (1e5, 0.0, "lung.compliance"),
        (1e5, -1e-9, "lung.compliance"),
        (1e5, f64::INFINITY, "lung.compliance"),
    ] {
        let e = validate_lung(&LungParams { resistance: r, compliance: c }).unwrap_err();
        assert!(e.to_string().contains(key), "R {r}, C {c}: {e}");
    }
    // the smallest positive values are physical
    assert!(validate_lung(&LungParams { resistance: f64::MIN_POSITIVE, compliance: f64::MIN_POSITIVE }).is_ok());

    let ts = 1e-3;
    // T_i + T_e = 1/f_mus exactly (1.5 + 2.5 = 4 s at 15 /min) is allowed
    let e = EffortParams { enabled: true, amplitude: 1000.0, rate: 0.25, t_insp: 1.5, t_exp: 2.5 };
    assert!(validate_effort(&e, ts).is_ok());
    let long = EffortParams { t_exp: 2.5 + 1e-9, ..e };
    assert!(validate_effort(&long, ts).unwrap_err().to_string().contains("T_i + T_e"));
    // the rounding tolerance of the doc, T_i + T_e ≤ (1/f)(1 + 1e-12): a sum
    // exactly at it passes, the next double above it does not (1 + (edge − 1)
    // is exact here: edge ≈ 4 is a multiple of ulp(3))
    let edge = 4.0 * (1.0 + 1e-12);
    let at = EffortParams { t_insp: 1.0, t_exp: edge - 1.0, ..e };
    assert_eq!(at.t_insp + at.t_exp, edge);
    assert!(validate_effort(&at, ts).is_ok());
    let next = f64::from_bits(edge.to_bits() + 1);
    let above = EffortParams { t_exp: next - 1.0, ..at };
    assert_eq!(above.t_insp + above.t_exp, next);
    assert!(validate_effort(&above, ts).unwrap_err().to_string().contains("T_i + T_e"));
    // p̂ = 0 is a valid (absent) effort, a negative one is not
    assert!(validate_effort(&EffortParams { amplitude: 0.0, ..e }, ts).is_ok());
    for (bad, key) in [
        (EffortParams { amplitude: -1e-9, ..e }, "effort.amplitude"),
        (EffortParams { amplitude: f64::INFINITY, ..e }, "effort.amplitude"),
        (EffortParams { rate: 0.0, ..e }, "effort.rate"),
        (EffortParams { rate: f64::INFINITY, ..e }, "effort.rate"),
        (EffortParams { t_insp: 0.0, ..e }, "effort.t_insp"),
        (EffortParams { t_insp: f64::NAN, ..e }, "effort.t_insp"),
        (EffortParams { t_exp: 0.0, ..e }, "effort.t_exp"),
        (EffortParams { t_exp: f64::INFINITY, ..e }, "effort.t_exp"),
    ] {
        let err = validate_effort(&bad, ts).unwrap_err().to_string();
        assert!(err.contains(key), "{bad:?}: {err}");
    }
    // at least two steps per breath: a period of exactly 2·Ts is allowed
    let fast = EffortParams { rate: 250.0, t_insp: 1e-3, t_exp: 3e-3, ..e }; // period 4 ms
    assert!(validate_effort(&fast, 2e-3).is_ok());
    let err = validate_effort(&fast, 2e-3 * (1.0 + 1e-9)).unwrap_err().to_string();
    assert!(err.contains("effort.rate") && err.contains("two steps"), "{err}");
    // …and it names the rate in the unit of the table (1/min): 250 Hz = 15000 /min.
    // Catches: a wrong Hz → 1/min conversion in the message.
    assert!(err.contains("15000"), "{err}");
    // Lung::new and retune refuse what validation refuses, and a refused
    // retune leaves the lung as it was
    assert!(Lung::new(LungParams { resistance: 0.0, ..ok }, e, ts, 0.0).is_err());
    assert!(Lung::new(ok, long, ts, 0.0).is_err());
    let mut l = Lung::new(ok, e, ts, 0.0).unwrap();
    assert!(l.retune(LungParams { compliance: 0.0, ..ok }, e).is_err());
    assert!(l.set_effort(long).is_err());
    assert!(l.set_mechanics(LungParams { resistance: -1.0, ..ok }).is_err());
    assert_eq!((l.mechanics(), l.effort()), (&ok, &e));
}

/// Catches: a period not rounded to the nearest whole step, or the floor of
/// two steps dropped: N = round(1/(f_mus·Ts)), at least 2.
#[test]
fn period_is_the_nearest_whole_number_of_steps() {
    let e = EffortParams::default();
    let ts = 1e-3;
    assert_eq!(period_steps(&EffortParams { rate: 1.0 / 4.0004, ..e }, ts), 4000);
    assert_eq!(period_steps(&EffortParams { rate: 1.0 / 4.0006, ..e }, ts), 4001);
    assert_eq!(period_steps(&EffortParams { rate: 1.0 / 3.9996, ..e }, ts), 4000);
    assert_eq!(period_steps(&EffortParams { rate: 1e6, ..e }, ts), 2);
}

/// Catches: p_mus intervals closed on the wrong side or the branches
/// swapped: the paper's intervals are (0, T_i], (T_i, T_i + T_e].
#[test]
fn muscle_pressure_is_left_continuous_at_the_jumps() {
    let e = EffortParams { enabled: true, amplitude: 1000.0, rate: 0.25, t_insp: 1.0, t_exp: 2.0 };
    assert_eq!(p_mus(&e, 0.0), 0.0);
    assert_eq!(p_mus(&e, 1.0), -1000.0 * (1.0 - (-5.0f64).exp()));
    assert_eq!(p_mus(&e, 3.0), -1000.0 * (-4.0f64).exp());
    assert_eq!(p_mus(&e, 3.0 + 1e-12), 0.0);
    assert!(p_mus(&e, -0.1) == 0.0 && p_mus(&e, 3.9) == 0.0);
    for t in [0.01, 0.5, 1.0 + 1e-9, 2.0, 2.999] {
        assert!((p_mus(&e, t) - paper_p_mus(&e, t)).abs() < 1e-9, "t {t}");
    }
    assert_eq!(p_mus(&EffortParams { enabled: false, ..e }, 0.5), 0.0);
}

/// Catches: the paper lung's effort events off the documented grid rule
/// (`LungOutput`: phase 1 on (0, T_i], 2 on (T_i, T_i + T_e] of the breath
/// time t = (k mod N)·Ts, else 0; an onset at the step where the phase turns
/// 0 → 1, counted including that step; time since the last onset), and its
/// per-compartment and alveolar outputs (one compartment: volume_c = [V, 0],
/// flow_c = [V̇, 0], p_alv = V/C + p_mus). No effort (off or p̂ = 0): phase
/// 0 throughout, no onsets.
#[test]
fn effort_events_and_alveolar_pressure_follow_the_grid_rule() {
    let ts = 1e-3;
    let lp = LungParams::default();
    let e = EffortParams::default(); // 15 /min, T_i = 1.3 s, T_e = 1.5 s: N = 4000
    let mut l = Lung::new(lp, e, ts, 300.0).unwrap();
    let (mut onsets, mut last) = (0u64, None::<u64>);
    for k in 0..12_500u64 {
        let o = l.output(300.0);
        let s = l.step(300.0);
        assert_eq!(o, s, "step {k}: output and step agree");
        let t = (k % 4000) as f64 * ts;
        let phase = if t > 0.0 && t <= 1.3 { 1 } else if t > 1.3 && t <= 2.8 { 2 } else { 0 };
        assert_eq!(s.phase, phase, "step {k}");
        if k % 4000 == 1 {
            onsets += 1;
            last = Some(k);
        }
        assert_eq!(s.onset_count, onsets, "step {k}");
        let since = last.map_or(0.0, |k0| (k - k0) as f64 * ts);
        assert!((s.time_since_onset - since).abs() < 1e-12, "step {k}: {} vs {since}", s.time_since_onset);
        assert_eq!((s.volume_c, s.flow_c), ([s.volume, 0.0], [s.flow, 0.0]), "step {k}");
        let p_alv = s.volume / lp.compliance + s.p_mus;
        assert!((s.p_alv[0] - p_alv).abs() < 1e-9 * p_alv.abs().max(1.0) && s.p_alv[1] == 0.0, "step {k}: {:?} vs {p_alv}", s.p_alv);
        assert!(s.flow.is_finite());
    }
    assert_eq!(onsets, 4);
    for quiet in [EffortParams { enabled: false, ..e }, EffortParams { amplitude: 0.0, ..e }] {
        let mut l = Lung::new(lp, quiet, ts, 300.0).unwrap();
        for k in 0..4500 {
            let s = l.step(300.0);
            assert_eq!((s.phase, s.onset_count, s.time_since_onset), (0, 0, 0.0), "step {k}");
        }
    }
}

/// Catches: the T_i + T_e bound's message naming another value than the
/// sum it bounds (2 s + 2.5 s = 4.5 s against 1/f_mus = 4 s at 15 /min).
#[test]
fn the_breath_length_error_names_the_sum_and_the_period() {
    let e = EffortParams { enabled: true, amplitude: 1000.0, rate: 0.25, t_insp: 2.0, t_exp: 2.5 };
    let err = validate_effort(&e, 1e-3).unwrap_err();
    assert_eq!((err.name, err.value, err.unit), ("effort.t_insp + effort.t_exp", 4.5, "s"));
    let msg = err.to_string();
    assert!(msg.contains("= 4.5 s") && msg.contains("1/f_mus = 4 s") && msg.contains("15 /min"), "{msg}");
    // a negative rate is named in 1/min: −0.5 Hz = −30 /min
    let err = validate_effort(&EffortParams { rate: -0.5, ..e }, 1e-3).unwrap_err();
    assert_eq!((err.name, err.value, err.unit), ("effort.rate", -30.0, "1/min"));
}

/// A compliance change mid-run keeps the elastic recoil P_el = (V − v0)/C
/// continuous (lung.rs, retune), so the alveolar pressure p_alv = P_el +
/// p_mus of the current step is the same just before and just after the
/// change, while the volume stays and its origin v0 moves: after C
/// 0.015 → 0.03 L/hPa at V ≠ 0, p_alv equals the value before, not V/C'.
#[test]
fn a_compliance_change_keeps_the_alveolar_pressure() {
    let lp = LungParams::default();
    let mut lung = Lung::new(lp, EffortParams::default(), 1e-3, 500.0).unwrap();
    for _ in 0..700 {
        lung.step(500.0); // into the inspiration: volume above its start
    }
    let before = lung.output(500.0);
    assert!(before.volume.abs() > 1e-5, "volume {}", before.volume);
    let softer = LungParams { compliance: 2.0 * lp.compliance, ..lp };
    lung.set_mechanics(softer).unwrap();
    let after = lung.output(500.0);
    assert_eq!(after.volume, before.volume);
    assert!((after.p_alv[0] - before.p_alv[0]).abs() < 1e-9 * before.p_alv[0].abs().max(1.0), "{} vs {}", after.p_alv[0], before.p_alv[0]);
    let naive = after.volume / softer.compliance + after.p_mus;
    assert!((after.p_alv[0] - naive).abs() > 1.0, "p_alv {} should not be V/C' + p_mus = {naive}", after.p_alv[0]);
}
