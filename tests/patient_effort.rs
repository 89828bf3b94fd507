//! Effort models against closed forms, variability statistics, sighs,
//! coughs, apneas and events on the exact step.

use testlung::patient::*;
use testlung::units::hpa;

/// One breath of reported p_mus at step `ts`.
fn breath(cfg: EffortConfig, ts: f64) -> Vec<f64> {
    let mut e = Effort::new(cfg, ts).unwrap();
    let n = e.breath_steps();
    (0..n).map(|_| {
        let s = e.sample();
        e.advance(&s);
        s.p_mus
    }).collect()
}

fn base(shape: EffortShape) -> EffortConfig {
    EffortConfig { shape, amplitude: hpa(10.0), rate: 0.25, t_insp: 1.3, t_exp: 1.5, ..EffortConfig::paper() }
}

#[test]
fn integral_and_peak_of_each_shape() {
    let ts = 1e-4;
    let (p, ti, te, t) = (hpa(10.0), 1.3, 1.5, 4.0);
    let e5 = (-5.0f64).exp();
    let e4 = (-4.0f64).exp();
    let pi = std::f64::consts::PI;
    // (shape, ∫ p_mus dt over a breath, peak (most negative value), tolerance on ∫)
    let cases = [
        (EffortShape::Paper, -p * (ti - ti / 5.0 * (1.0 - e5) + te / 4.0 * (1.0 - e4)), -p),
        (
            EffortShape::PaperContinuous,
            -p * (ti - ti / 5.0 * (1.0 - e5) + (1.0 - e5) * (te / 4.0 * (1.0 - e4) - te * e4) / (1.0 - e4)),
            -p * (1.0 - e5),
        ),
        (EffortShape::HalfSine, -p * 2.0 * ti / pi, -p),
        (EffortShape::Trapezoid { rise: 0.2, hold: 0.1, release: 0.25 }, -p * t * (0.1 + 0.1 + 0.125), -p),
    ];
    for (shape, integral, peak) in cases {
        let b = breath(base(shape), ts);
        assert_eq!(b.len(), 40_000);
        let sum: f64 = b.iter().sum::<f64>() * ts;
        let min = b.iter().cloned().fold(f64::INFINITY, f64::min);
        // left-continuous samples: Riemann error ≤ (jumps + total variation)·Ts
        assert!((sum - integral).abs() < 3.0 * p * ts, "{shape:?}: ∫ {sum} vs {integral}");
        assert!((min - peak).abs() < 4.0 * p * ts / te.min(0.8), "{shape:?}: peak {min} vs {peak}");
        assert!(b.iter().all(|x| *x <= 0.0), "{shape:?} must be ≤ 0");
    }
    // Fresnel: T_i = T/3, τ_c = T_i/3: |p(0.1 s)| = P0.1 exactly, peak P_max (1 − e⁻³),
    // ∫ = −P_max [T_i − τ_c(1 − e⁻³)] − P_max(1 − e⁻³)[τ_r(1 − e⁻⁵) − T_e e⁻⁵]/(1 − e⁻⁵)
    let p01 = hpa(3.0);
    let b = breath(EffortConfig { shape: EffortShape::Fresnel { p01 }, ..base(EffortShape::Paper) }, ts);
    let (ti, te) = (t / 3.0, 2.0 * t / 3.0);
    let (tc, tr) = (ti / 3.0, te / 5.0);
    let pmax = p01 / (1.0 - (-0.1 / tc).exp());
    assert!((b[1000] + p01).abs() < 1e-9 * p01, "p(0.1 s) = {}", b[1000]);
    let e3 = (-3.0f64).exp();
    let integral = -pmax * (ti - tc * (1.0 - e3)) - pmax * (1.0 - e3) * (tr * (1.0 - e5) - te * e5) / (1.0 - e5);
    let sum: f64 = b.iter().sum::<f64>() * ts;
    assert!((sum - integral).abs() < 3.0 * pmax * ts, "Fresnel ∫ {sum} vs {integral}");
    let min = b.iter().cloned().fold(f64::INFINITY, f64::min);
    // the last sample before T_i = 4/3 s is up to one step early: slope·Ts
    let slope_at_ti = pmax * e3 / tc;
    assert!((min + pmax * (1.0 - e3)).abs() <= 1.01 * slope_at_ti * ts, "Fresnel peak {min}");
}

#[test]
fn continuous_variant_has_no_step() {
    let ts = 1e-3;
    let jump = |b: &[f64]| b.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
    let paper = breath(base(EffortShape::Paper), ts);
    let cont = breath(base(EffortShape::PaperContinuous), ts);
    // the paper's (17) drops −p̂e⁻⁴ → 0 at T_i + T_e; its largest slope step is p̂·5/T_i·Ts
    assert!(jump(&paper) > 0.9 * hpa(10.0) * (-4.0f64).exp());
    let max_slope = hpa(10.0) * (5.0 / 1.3) * ts;
    assert!(jump(&cont) <= 1.01 * max_slope, "{} vs {max_slope}", jump(&cont));
}

#[test]
fn events_land_on_the_exact_step() {
    let ts = 1e-3;
    let mut e = Effort::new(base(EffortShape::Paper), ts).unwrap();
    let (mut onsets, mut ends_i, mut ends_e) = (vec![], vec![], vec![]);
    for k in 0..12_000u64 {
        let s = e.sample();
        if s.onset {
            onsets.push(k);
            assert_eq!(s.onset_count as usize, onsets.len());
            assert_eq!(s.time_since_onset, 0.0);
        }
        if s.end_insp {
            ends_i.push(k);
        }
        if s.end_effort {
            ends_e.push(k);
        }
        // phase agrees with the closed form of the breath time t = (k mod 4000)·Ts
        let t = (k % 4000) as f64 * ts;
        let phase = if t > 0.0 && t <= 1.3 { 1 } else if t > 1.3 && t <= 1.3 + 1.5 { 2 } else { 0 };
        assert_eq!(s.phase, phase, "step {k}");
        if k == 1300 {
            assert!((s.time_since_onset - 1.299).abs() < 1e-12);
        }
        e.advance(&s);
    }
    // the rule on the grid: t_j = j·Ts (as f64), intervals closed on the right
    let first_after = |limit: f64| (0..4000u64).find(|&j| j as f64 * ts > limit).unwrap();
    let (ji, je) = (first_after(1.3), first_after(1.3 + 1.5));
    assert_eq!(ji, 1301);
    assert!(je == 2800 || je == 2801); // 2800·0.001 rounds to 2.8000000000000003 > 2.8
    assert_eq!(onsets, vec![1, 4001, 8001]); // p_mus(0) = 0, p_mus(Ts) < 0
    assert_eq!(ends_i, vec![ji, 4000 + ji, 8000 + ji]);
    assert_eq!(ends_e, vec![je, 4000 + je, 8000 + je]);
}

#[test]
fn variability_statistics_over_1000_breaths() {
    let ts = 1e-3;
    let cv = 0.1;
    let cfg = EffortConfig {
        shape: EffortShape::HalfSine,
        variability: Some(Variability { cv_rate: cv, cv_amplitude: cv, seed: 7 }),
        ..base(EffortShape::HalfSine)
    };
    let mut e = Effort::new(cfg, ts).unwrap();
    let (mut rates, mut amps) = (vec![], vec![]);
    let (mut n, mut peak, mut cur) = (0u64, 0.0f64, 0u64);
    while rates.len() < 1000 {
        let s = e.sample();
        if s.breath != cur {
            rates.push(1.0 / (n as f64 * ts));
            amps.push(-peak / hpa(10.0));
            n = 0;
            peak = 0.0;
            cur = s.breath;
        }
        n += 1;
        peak = peak.min(s.p_mus);
        e.advance(&s);
    }
    let stats = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        let sd = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt();
        (m, sd / m)
    };
    // rate: f(1 + cv z) has mean f; its CV is cv (±3σ clip: −1.5 %); standard
    // errors over 1000 breaths: mean 0.3 %, CV ≈ cv/√2000 ≈ 0.0022
    let (mr, cr) = stats(&rates);
    assert!((mr / 0.25 - 1.0).abs() < 0.012, "mean rate {mr}");
    assert!((cr - cv).abs() < 0.012, "rate CV {cr}");
    let (ma, ca) = stats(&amps);
    assert!((ma - 1.0).abs() < 0.012, "mean amplitude {ma}");
    assert!((ca - cv).abs() < 0.012, "amplitude CV {ca}");
    // same seed, same sequence; another seed, another one
    let seq = |seed: u64| {
        let c = EffortConfig { variability: Some(Variability { cv_rate: cv, cv_amplitude: cv, seed }), ..cfg };
        let mut e = Effort::new(c, ts).unwrap();
        (0..20_000).map(|_| { let s = e.sample(); e.advance(&s); s.p_mus }).collect::<Vec<f64>>()
    };
    assert_eq!(seq(7), seq(7));
    assert_ne!(seq(7), seq(8));
}

#[test]
fn sighs_coughs_and_apneas() {
    let ts = 1e-3;
    let cfg = EffortConfig {
        sigh: Some(Sigh { every: 3, factor: 2.0 }),
        cough: Some(Cough { every: 4, amplitude: hpa(40.0), duration: 0.3 }),
        apnea: Some(Apnea { every: 5, duration: 10.0 }),
        ..base(EffortShape::HalfSine)
    };
    let mut e = Effort::new(cfg, ts).unwrap();
    // per breath: (kind flags, min p, max p, steps, onsets)
    let mut rows: Vec<(bool, bool, bool, f64, f64, u64, u32)> = vec![];
    let mut cur = u64::MAX;
    for _ in 0..80_000 {
        let s = e.sample();
        if s.breath != cur {
            rows.push((s.sigh, s.cough, s.apnea, 0.0, 0.0, 0, 0));
            cur = s.breath;
        }
        let r = rows.last_mut().unwrap();
        r.3 = r.3.min(s.p_mus);
        r.4 = r.4.max(s.p_mus);
        r.5 += 1;
        r.6 += s.onset as u32;
        e.advance(&s);
    }
    // breaths 1..=5 regular, then an apnea, then 6..=10, apnea, …
    let regular: Vec<_> = rows.iter().filter(|r| !r.2).collect();
    let apneas: Vec<_> = rows.iter().enumerate().filter(|(_, r)| r.2).map(|(i, _)| i).collect();
    assert_eq!(&apneas[..2], &[5, 11]);
    for (i, r) in rows.iter().enumerate().filter(|(_, r)| r.2) {
        assert_eq!((r.3, r.4, r.5, r.6), (0.0, 0.0, 10_000, 0), "apnea breath {i}");
    }
    for (i, r) in regular.iter().enumerate().take(12) {
        let idx = i + 1;
        assert_eq!(r.0, idx % 3 == 0, "sigh flag of breath {idx}");
        assert_eq!(r.1, idx % 4 == 0, "cough flag of breath {idx}");
        let gain = if r.0 { 2.0 } else { 1.0 };
        assert!((r.3 + gain * hpa(10.0)).abs() < 1e-3 * hpa(10.0), "breath {idx} peak {}", r.3);
        if r.1 {
            assert!((r.4 - hpa(40.0)).abs() < 1e-3 * hpa(40.0), "cough peak {}", r.4);
        } else {
            assert_eq!(r.4, 0.0);
        }
        assert_eq!(r.6, 1, "one onset per breath");
    }
}

#[test]
fn validation_names_keys() {
    let ts = 1e-3;
    let e = Effort::new(EffortConfig { shape: EffortShape::Trapezoid { rise: 0.5, hold: 0.3, release: 0.3 }, ..base(EffortShape::Paper) }, ts).unwrap_err();
    assert!(e.to_string().contains("effort.rise") && e.to_string().contains("≤ 100 %"), "{e}");
    let e = Effort::new(EffortConfig { variability: Some(Variability { cv_rate: 0.5, cv_amplitude: 0.0, seed: 1 }), ..base(EffortShape::Paper) }, ts).unwrap_err();
    assert!(e.to_string().contains("effort.cv_rate"), "{e}");
    let e = Effort::new(EffortConfig { cough: Some(Cough { every: 1, amplitude: hpa(30.0), duration: 3.0 }), ..base(EffortShape::Paper) }, ts).unwrap_err();
    assert!(e.to_string().contains("effort.cough_duration"), "{e}");
    let e = Effort::new(EffortConfig { shape: EffortShape::Fresnel { p01: 0.0 }, ..base(EffortShape::Paper) }, ts).unwrap_err();
    assert!(e.to_string().contains("effort.p01"), "{e}");
    let e = Effort::new(EffortConfig { rate: 0.0, ..base(EffortShape::Paper) }, ts).unwrap_err();
    assert!(e.to_string().contains("effort.rate"), "{e}");
}

/// `Effort::reversal_ahead` names the first step whose effort phase is no
/// longer inspiratory (the sample's `phase` leaves 1 there), looked at from
/// every step of the breath and every lead up to 3, for each shape; never
/// in a breath with a cough (its burst starts there) or in an apnea.
#[test]
fn reversal_ahead_is_the_step_where_the_inspiratory_phase_ends() {
    let ts = 1e-3;
    let shapes = [EffortShape::Paper, EffortShape::PaperContinuous, EffortShape::HalfSine, EffortShape::Trapezoid { rise: 0.2, hold: 0.1, release: 0.25 }];
    for shape in shapes {
        let mut e = Effort::new(base(shape), ts).unwrap();
        let n = e.breath_steps() as usize;
        // phases of two breaths, and at each step which leads say "reversal"
        let mut phases = Vec::new();
        let mut said = Vec::new();
        for _ in 0..2 * n {
            said.push((0..4u64).map(|a| e.reversal_ahead(a)).collect::<Vec<_>>());
            let s = e.sample();
            phases.push(s.phase);
            e.advance(&s);
        }
        let ends: Vec<usize> = (1..2 * n).filter(|&k| phases[k - 1] == 1 && phases[k] != 1).collect();
        assert_eq!(ends.len(), 2, "{shape:?}: one end of inspiration per breath");
        for (k, s) in said.iter().enumerate().take(2 * n - 4) {
            for (a, &r) in s.iter().enumerate() {
                assert_eq!(r, ends.contains(&(k + a)), "{shape:?}: step {k}, {a} ahead");
            }
        }
    }
    let cough = EffortConfig { cough: Some(Cough { every: 1, amplitude: hpa(30.0), duration: 0.3 }), ..base(EffortShape::PaperContinuous) };
    let mut e = Effort::new(cough, ts).unwrap();
    let mut apnea = Effort::new(EffortConfig { apnea: Some(Apnea { every: 1, duration: 5.0 }), ..base(EffortShape::PaperContinuous) }, ts).unwrap();
    let n = e.breath_steps();
    for _ in 0..3 * n {
        assert!(!e.reversal_ahead(1));
        let s = e.sample();
        e.advance(&s);
    }
    let mut seen = 0;
    for _ in 0..(4.0 / ts + 5.0 / ts) as usize {
        seen += apnea.reversal_ahead(0) as u32;
        let s = apnea.sample();
        apnea.advance(&s);
    }
    assert_eq!(seen, 1, "the one regular breath before the apnea");
}
