//! Identification (identify/*): the error statistics of Table I and the
//! statistics helpers, from their definitions.

use testlung::identify::{lag1_autocorrelation, t_quantile_975, ErrorStats};

/// Catches: RMSE or max |e| of the height error computed wrongly (Table I):
/// e = sim − meas = (+a, −a, +2a, −2a) → RMSE a·√(10/4), max 2a.
#[test]
fn error_stats_of_a_known_error() {
    let a = 1e-3;
    let meas = [0.01, 0.02, 0.03, 0.04];
    let sim = [0.01 + a, 0.02 - a, 0.03 + 2.0 * a, 0.04 - 2.0 * a];
    let s = ErrorStats::of(&sim, &meas);
    assert_eq!(s.n, 4);
    assert!((s.rmse - a * (10.0f64 / 4.0).sqrt()).abs() < 1e-15, "{}", s.rmse);
    assert!((s.max_abs - 2.0 * a).abs() < 1e-15);
    // unequal lengths: the common part
    let s = ErrorStats::of(&sim[..2], &meas);
    assert_eq!(s.n, 2);
    assert!((s.rmse - a).abs() < 1e-15);
    assert!(ErrorStats::of(&[], &[]).rmse.is_nan());
}

/// Catches: a lag-1 autocorrelation with the wrong lag or normalisation:
/// an alternating sequence has ρ₁ = −1 (up to the end effect), a constant-
/// sign smooth one ρ₁ near +1.
#[test]
fn lag1_autocorrelation_of_known_sequences() {
    let alt: Vec<f64> = (0..1000).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let r = lag1_autocorrelation(&alt);
    assert!((r + 1.0).abs() < 2e-3, "{r}");
    let smooth: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.001).sin()).collect();
    assert!(lag1_autocorrelation(&smooth) > 0.99);
}

/// Catches: a wrong Student-t quantile. t₀.₉₇₅ is 2.228139 at ν = 10,
/// 2.042272 at ν = 30, 1.983972 at ν = 100 and → 1.959964 (tables); and the
/// function is the Cornish–Fisher expansion to 1/ν³ (Abramowitz & Stegun
/// 26.7.5: g1 = (z³ + z)/4, g2 = (5z⁵ + 16z³ + 3z)/96, g3 = (3z⁷ + 19z⁵ +
/// 17z³ − 15z)/384), checked at ν = 5 where the 1/ν³ term matters. (The
/// omitted 1/ν⁴ term is ≈ 1.6/ν⁴: 2.8e-3 at ν = 5, below 1e-4 only from
/// ν ≈ 12 — the doc comment's "error < 1e-4 for ν ≥ 5" is too optimistic;
/// fits have thousands of degrees of freedom.)
#[test]
fn t_quantiles_match_the_tables() {
    for (nu, t) in [(12.0, 2.178813), (30.0, 2.042272), (100.0, 1.983972), (1e9, 1.959964)] {
        assert!((t_quantile_975(nu) - t).abs() < 1e-4, "ν {nu}: {}", t_quantile_975(nu));
    }
    assert!((t_quantile_975(10.0) - 2.228139).abs() < 3e-4);
    let z: f64 = 1.959_963_984_540_054;
    let cf = |nu: f64| {
        z + (z.powi(3) + z) / 4.0 / nu
            + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / 96.0 / nu.powi(2)
            + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / 384.0 / nu.powi(3)
    };
    for nu in [5.0, 10.0, 50.0] {
        assert!((t_quantile_975(nu) - cf(nu)).abs() < 1e-12, "ν {nu}: {} vs {}", t_quantile_975(nu), cf(nu));
    }
}

use testlung::identify::{Recording, Window};

fn rec(t: Vec<f64>) -> Recording {
    let n = t.len();
    Recording { p_bel: (0..n).map(|i| 100.0 * i as f64).collect(), h: (0..n).map(|i| 1e-3 * i as f64).collect(), u: None, t }
}

/// Catches: a window check with `<`/`<=` swapped or the tolerance (half a
/// sample, at most 1 ms) dropped, and windows that lose their end sample
/// (both ends are included).
#[test]
fn window_indices_bounds() {
    let r = rec((0..=100).map(|i| i as f64 * 0.01).collect()); // 0 … 1 s at 100 Hz
    assert_eq!(r.window_indices(&Window::new(0.0, 1.0)).unwrap(), (0, 101));
    assert_eq!(r.window_indices(&Window::new(0.2, 0.5)).unwrap(), (20, 51));
    // tolerance 1 ms (< half a sample of 5 ms): 1 ms before the data is fine, 2 ms is not;
    // the data cover the last sample's interval too (1.0 … 1.01 s), plus the same tolerance
    assert!(r.window_indices(&Window::new(-0.0009, 0.5)).is_ok());
    assert!(r.window_indices(&Window::new(0.0, 1.0009)).is_ok());
    assert!(r.window_indices(&Window::new(-0.002, 0.5)).is_err());
    assert_eq!(r.window_indices(&Window::new(0.5, 1.01)).unwrap(), (50, 101));
    assert!(r.window_indices(&Window::new(0.0, 1.0109)).is_ok());
    assert!(r.window_indices(&Window::new(0.0, 1.012)).is_err());
    assert!(r.window_indices(&Window::new(0.5, 0.5)).is_err());
    assert!(r.window_indices(&Window::new(0.6, 0.5)).is_err());
    // at 10 kHz the tolerance is half a sample, 50 µs
    let fast = rec((0..=100).map(|i| i as f64 * 1e-4).collect());
    assert!(fast.window_indices(&Window::new(-4e-5, 0.005)).is_ok());
    assert!(fast.window_indices(&Window::new(-6e-5, 0.005)).is_err());
    assert!(Recording::default().window_indices(&Window::new(0.0, 1.0)).is_err());
    let s = r.slice(20, 51);
    assert_eq!((s.len(), s.t[0], s.h[30], s.p_bel[0]), (31, r.t[20], r.h[50], r.p_bel[20]));
}

/// Catches: `T0:T1` parsing that accepts an empty or reversed window.
#[test]
fn window_parse() {
    assert_eq!(Window::parse("0:50").unwrap(), Window::new(0.0, 50.0));
    assert_eq!(Window::parse(" 1.5 : 2 ").unwrap(), Window::new(1.5, 2.0));
    for bad in ["5:5", "6:5", "a:5", "5", "0:inf", "NaN:1", ""] {
        assert!(Window::parse(bad).is_err(), "{bad}");
    }
}

/// Catches: the uniformity test with the wrong tolerance (1 % of the mean
/// interval), and a resampling that is not linear interpolation at the
/// median interval.
#[test]
fn uniform_sampling_and_resampling() {
    // within 1 %: uniform, the mean interval
    let mut t: Vec<f64> = (0..=10).map(|i| i as f64 * 0.01).collect();
    t[5] += 0.00009;
    let (dt, re) = rec(t).uniform();
    assert!(re.is_none() && (dt - 0.01).abs() < 1e-12, "{dt}");
    // beyond 1 %: resampled at the median interval, linear in between
    let t = vec![0.0, 0.01, 0.02, 0.035, 0.045, 0.055, 0.065];
    let r = Recording { p_bel: t.iter().map(|x| 1000.0 * x).collect(), h: t.iter().map(|x| 0.5 * x + 0.01).collect(), u: Some(t.iter().map(|x| -x).collect()), t: t.clone() };
    let (dt, re) = r.uniform();
    let re = re.expect("non-uniform data are resampled");
    assert!((dt - 0.01).abs() < 1e-15, "{dt}");
    assert_eq!(re.len(), 7); // 0 … 0.06 s
    for i in 0..re.len() {
        let ti = i as f64 * 0.01;
        assert!((re.t[i] - ti).abs() < 1e-15);
        assert!((re.p_bel[i] - 1000.0 * ti).abs() < 1e-9, "i {i}: {}", re.p_bel[i]);
        assert!((re.h[i] - (0.5 * ti + 0.01)).abs() < 1e-12);
        assert!((re.u.as_ref().unwrap()[i] + ti).abs() < 1e-12);
    }
    assert_eq!(rec(vec![0.0]).uniform(), (1.0, None));
}

/// Catches: validation that lets a non-finite value, a column of another
/// length or a non-increasing time through, or names the wrong line.
#[test]
fn recording_validation() {
    assert!(rec(vec![0.0, 0.1, 0.2]).validate().is_ok());
    let mut r = rec(vec![0.0, 0.1, 0.2]);
    r.t[2] = 0.1;
    assert!(r.validate().unwrap_err().to_string().contains("line 4"));
    let mut r = rec(vec![0.0, 0.1, 0.2]);
    r.h[1] = f64::NAN;
    let e = r.validate().unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("h"), "{e}");
    let mut r = rec(vec![0.0, 0.1, 0.2]);
    r.p_bel.pop();
    assert!(r.validate().is_err());
    let mut r = rec(vec![0.0, 0.1, 0.2]);
    r.u = Some(vec![0.0, f64::INFINITY, 0.0]);
    assert!(r.validate().unwrap_err().to_string().contains("line 3"));
    r.u = Some(vec![0.0, 0.0]);
    assert!(r.validate().is_err());
}

use nalgebra::DMatrix;
use testlung::control::lti::StateSpace;
use testlung::identify::model::{known_force, simulate, SimInput};
use testlung::identify::{FreeSet, ModelConstants, ModelParams};
use testlung::params::RigParams;

/// Catches: a term of the identification model (5) with the wrong sign or
/// missing — A·p_bel, K·u, −m g, the virtual force and spring, the offset —
/// or a wrong discretization. Without friction the model is linear:
/// m ḧ + d ḣ + (k + k_vt) h = K u + A p − m g − F_vt + k_vt h_vt + F_off,
/// simulated here independently by `lti::StateSpace::c2d_zoh`.
#[test]
fn model_simulation_matches_an_independent_zoh_of_equation_5() {
    let rig = RigParams::default();
    let c = ModelConstants::identification(&rig);
    assert!(c.virtual_enabled && c.k_extra() == rig.virtual_spring);
    assert!((c.f_virtual() - (-rig.virtual_force + rig.virtual_spring * rig.virtual_rest)).abs() < 1e-15);
    let off = ModelConstants::from_rig(&RigParams { virtual_enabled: false, ..rig });
    assert_eq!((off.k_extra(), off.f_virtual()), (0.0, 0.0));
    let kf = rig.plant.force_constant * rig.plant.supply_voltage / rig.plant.coil_resistance;
    assert!((c.force_per_duty - kf).abs() < 1e-12 && c.area == rig.plant.area && c.stroke == rig.stroke);

    let p = ModelParams { mass: 1.1, damping: 70.0, stiffness: 180.0, friction: 0.0, offset: 0.7 };
    let ts = 1e-3;
    let n = 3000;
    let u: Vec<f64> = (0..n).map(|i| 0.02 * (i as f64 * 0.011).cos()).collect();
    // pressures that keep the plate inside the stroke in each set-up
    for (consts, duty, p0, dp) in [(c, Some(&u[..]), 1500.0, 500.0), (off, None, 1050.0, 100.0)] {
        let p_bel: Vec<f64> = (0..n).map(|i| p0 + dp * (i as f64 * 0.004).sin()).collect();
        let f = known_force(&consts, &p_bel, duty);
        for i in [0, 1234] {
            let want = consts.area * p_bel[i] + duty.map_or(0.0, |u| kf * u[i]) + consts.f_virtual();
            assert!((f[i] - want).abs() < 1e-12, "known force {i}");
        }
        let k_eff = p.stiffness + consts.k_extra();
        let ss = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k_eff / p.mass, -p.damping / p.mass]),
            DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / p.mass]),
            DMatrix::identity(2, 2),
            DMatrix::zeros(2, 1),
        )
        .unwrap();
        let z = ss.c2d_zoh(ts).unwrap();
        let (h0, v0) = (0.015, 0.01);
        let mut out = Vec::new();
        simulate(&consts, &p, &SimInput { ts, f_known: &f, f_ramp: &[], h0, v0 }, &mut out);
        assert_eq!(out.len(), n);
        let mut x = nalgebra::DVector::from_vec(vec![h0, v0]);
        for i in 0..n {
            assert!((out[i] - x[0]).abs() < 1e-12, "virtual {}: sample {i}: {} vs {}", consts.virtual_enabled, out[i], x[0]);
            let force = consts.area * p_bel[i] + duty.map_or(0.0, |u| kf * u[i]) + consts.f_virtual() - p.mass * rig.gravity + p.offset;
            x = &z.a * &x + &z.b * force;
        }
        assert!(out.iter().all(|h| *h > 0.0 && *h < rig.stroke), "stays inside the stroke");
    }
}

/// Catches: the free-parameter vector in another order than documented
/// (m, d, k, then F_off, then F_c) or `apply` not inverting `to_vec`.
#[test]
fn free_set_order_and_round_trip() {
    let p = ModelParams { mass: 1.0, damping: 2.0, stiffness: 3.0, friction: 5.0, offset: 4.0 };
    for (off, fr, names, v) in [
        (false, false, vec!["mass", "damping", "stiffness"], vec![1.0, 2.0, 3.0]),
        (true, false, vec!["mass", "damping", "stiffness", "offset"], vec![1.0, 2.0, 3.0, 4.0]),
        (false, true, vec!["mass", "damping", "stiffness", "friction"], vec![1.0, 2.0, 3.0, 5.0]),
        (true, true, vec!["mass", "damping", "stiffness", "offset", "friction"], vec![1.0, 2.0, 3.0, 4.0, 5.0]),
    ] {
        let f = FreeSet { offset: off, friction: fr };
        assert_eq!(f.len(), names.len());
        assert!(!f.is_empty());
        assert_eq!(f.names(), names);
        assert_eq!(f.to_vec(&p), v);
        let base = ModelParams { mass: 0.0, damping: 0.0, stiffness: 0.0, friction: -1.0, offset: -1.0 };
        let back = f.apply(&base, &v);
        assert_eq!(f.to_vec(&back), v);
        assert_eq!((back.offset, back.friction), (if off { 4.0 } else { -1.0 }, if fr { 5.0 } else { -1.0 }));
    }
}

use testlung::identify::protocol::VentilatorProfile;

/// Catches: a ventilator profile that is not the documented piecewise-linear
/// pressure (PEEP before and after, linear rise over `rise_time`, plateau
/// until `t_insp`, linear fall over `fall_time`), a wrong breath index, and
/// `<`/`<=` swaps in the timing check (rise = t_insp and t_insp + fall =
/// period are allowed).
#[test]
fn ventilator_profile_shape_and_timing_bounds() {
    let v = VentilatorProfile { peep: 500.0, p_insp: vec![1000.0, 2000.0], period: 4.0, t_insp: 1.5, rise_time: 0.25, fall_time: 0.5, lead_in: 1.0 };
    assert!(v.validate().is_ok());
    assert_eq!(v.duration(), 9.0);
    for (t, want) in [
        (0.0, 500.0),
        (0.999, 500.0),
        (1.0, 500.0),
        (1.125, 750.0),  // half-way up the first rise
        (1.25, 1000.0),  // top of the rise
        (2.0, 1000.0),   // plateau
        (2.75, 750.0),   // half-way down (t_insp + fall/2)
        (3.0, 500.0),    // back at PEEP
        (4.999, 500.0),
        (5.0625, 875.0), // a quarter up the second rise: 500 + 1500/4
        (6.0, 2000.0),
        (6.75, 1250.0),  // half-way down the second fall
        (9.0, 500.0),    // after the last breath
        (20.0, 500.0),
    ] {
        assert!((v.pressure(t) - want).abs() < 1e-9, "t {t}: {} vs {want}", v.pressure(t));
    }
    // zero rise and fall times: steps
    let steps = VentilatorProfile { rise_time: 0.0, fall_time: 0.0, ..v.clone() };
    assert!(steps.validate().is_ok());
    assert_eq!((steps.pressure(1.0), steps.pressure(2.4999), steps.pressure(2.5)), (1000.0, 1000.0, 500.0));
    // timing bounds
    assert!(VentilatorProfile { rise_time: 1.5, ..v.clone() }.validate().is_ok());
    assert!(VentilatorProfile { rise_time: 1.5 + 1e-9, ..v.clone() }.validate().is_err());
    assert!(VentilatorProfile { fall_time: 2.5, ..v.clone() }.validate().is_ok());
    assert!(VentilatorProfile { fall_time: 2.5 + 1e-9, ..v.clone() }.validate().is_err());
    for bad in [
        VentilatorProfile { period: 0.0, ..v.clone() },
        VentilatorProfile { t_insp: 0.0, rise_time: 0.0, ..v.clone() },
        VentilatorProfile { rise_time: -1e-9, ..v.clone() },
        VentilatorProfile { fall_time: -1e-9, ..v.clone() },
        VentilatorProfile { lead_in: -1e-9, ..v.clone() },
        VentilatorProfile { peep: f64::NAN, ..v.clone() },
        VentilatorProfile { p_insp: vec![1000.0, f64::INFINITY], ..v.clone() },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    assert!(VentilatorProfile { lead_in: 0.0, ..v.clone() }.validate().is_ok());
    // the paper's training and validation levels (6 hPa PEEP, 10 → 22 → 10 and 11 → 21 → 11)
    let tr = VentilatorProfile::training();
    let hpa: Vec<f64> = tr.p_insp.iter().map(|p| p / 100.0).collect();
    assert_eq!(hpa.len(), 13);
    assert!((hpa[0] - 10.0).abs() < 1e-12 && (hpa[6] - 22.0).abs() < 1e-12 && (hpa[12] - 10.0).abs() < 1e-12);
    assert!((tr.peep - 600.0).abs() < 1e-9 && (tr.duration() - 49.75).abs() < 1e-9);
    let va = VentilatorProfile::validation();
    assert_eq!(va.p_insp.len(), 12);
    assert!((va.duration() - 45.0).abs() < 1e-9 && (va.p_insp[5] - 2100.0).abs() < 1e-9 && va.lead_in == 0.0);
}

use testlung::identify::Prepared;

/// Catches: an initial state that is not the least-squares line through
/// the first 20 ms (at least 3 samples) of the window: for data that are
/// exactly linear there, h0 and v0 are the line's value and slope, whatever
/// the data do later; with fewer than 3 samples the plate starts at rest.
#[test]
fn initial_state_is_the_line_through_the_first_20_ms() {
    let c = ModelConstants::identification(&RigParams::default());
    let mk = |n: usize, dt: f64| {
        let t: Vec<f64> = (0..n).map(|i| 5.0 + i as f64 * dt).collect();
        // 0.01 m + 0.05 m/s · (t − 5) for 20 ms, then a kink to −0.2 m/s
        let h: Vec<f64> = t.iter().map(|&x| {
            let s = x - 5.0;
            if s <= 0.0205 { 0.01 + 0.05 * s } else { 0.01 + 0.05 * 0.0205 - 0.2 * (s - 0.0205) }
        }).collect();
        Recording { p_bel: vec![600.0; n], h, u: None, t }
    };
    for (n, dt) in [(500usize, 1e-3), (3, 1e-3), (100, 1e-4), (50, 0.01)] {
        let p = Prepared::new(&c, &mk(n, dt), None).unwrap();
        // (at 100 Hz the 20 ms hold only 3 samples, 0, 10 and 20 ms: the kink at 20.5 ms is outside)
        assert!((p.h0 - 0.01).abs() < 1e-12, "n {n}, dt {dt}: h0 {}", p.h0);
        assert!((p.v0 - 0.05).abs() < 1e-9, "n {n}, dt {dt}: v0 {}", p.v0);
        assert_eq!(p.len(), n);
    }
    let two = Prepared::new(&c, &mk(2, 1e-3), None).unwrap();
    assert_eq!((two.h0, two.v0), (0.01, 0.0));
}

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use testlung::identify::{fit, FitOptions};

/// Catches: standard errors and intervals that do not mean what the module
/// doc says (σ² = SSE/(N − p), cov = σ²(JᵀJ)⁻¹, CI = θ ± t₀.₉₇₅·SE, the AR(1)
/// inflation ≈ 1 for white residuals). Model-exact data plus white noise of
/// σ = 50 µm, 12 seeds: the spread of the estimates across seeds matches the
/// reported SE (within a factor 1.6), SSE ≈ N σ², the 95 % half-width is
/// 1.96·SE.
#[test]
fn standard_errors_match_the_spread_over_noise_seeds() {
    let c = ModelConstants::identification(&RigParams::default());
    let truth = ModelParams { mass: 1.2, damping: 65.0, stiffness: 210.0, friction: 0.0, offset: 0.0 };
    let (ts, n) = (1e-3, 20_000);
    let prof = VentilatorProfile::training();
    let p_bel: Vec<f64> = (0..n).map(|i| prof.pressure(i as f64 * ts)).collect();
    let f = known_force(&c, &p_bel, None);
    let h0 = (prof.peep * c.area - truth.mass * c.gravity + c.f_virtual()) / (truth.stiffness + c.k_extra());
    let mut clean = Vec::new();
    simulate(&c, &truth, &SimInput { ts, f_known: &f, f_ramp: &[], h0, v0: 0.0 }, &mut clean);
    let sigma = 50e-6;
    let opts = FitOptions { initial: ModelParams { mass: 1.0, damping: 80.0, stiffness: 180.0, friction: 0.0, offset: 0.0 }, ..FitOptions::default() };
    let (mut est, mut se) = (vec![Vec::new(); 3], vec![0.0; 3]);
    let seeds = 12;
    for seed in 0..seeds {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(100 + seed);
        let h: Vec<f64> = clean.iter().map(|x| x + sigma * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)).collect();
        let rec = Recording { t: (0..n).map(|i| i as f64 * ts).collect(), p_bel: p_bel.clone(), h, u: None };
        let prep = Prepared::new(&c, &rec, None).unwrap();
        let r = fit(&c, &prep, &opts).unwrap();
        assert_eq!((r.n, r.dof), (n, n - 3));
        assert!((r.sse / (n as f64 * sigma * sigma) - 1.0).abs() < 0.05, "SSE/(Nσ²) = {}", r.sse / (n as f64 * sigma * sigma));
        for (i, e) in r.estimates.iter().enumerate() {
            est[i].push(e.value);
            se[i] += e.std_error / seeds as f64;
            let half = 0.5 * (e.ci95.1 - e.ci95.0);
            assert!((half / e.std_error - 1.96).abs() < 0.01, "{}: half-width {half} vs SE {}", e.name, e.std_error);
            assert!((0.5 * (e.ci95.0 + e.ci95.1) - e.value).abs() <= 1e-12 * e.value.abs());
            assert!((e.std_error_ar1 / e.std_error - 1.0).abs() < 0.1, "{}: AR(1) SE {} vs {}", e.name, e.std_error_ar1, e.std_error);
        }
    }
    for i in 0..3 {
        let mean = est[i].iter().sum::<f64>() / seeds as f64;
        let sd = (est[i].iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64).sqrt();
        let ratio = sd / se[i];
        assert!(ratio > 1.0 / 1.6 && ratio < 1.6, "parameter {i}: spread {sd} vs mean SE {} (ratio {ratio})", se[i]);
    }
}

use testlung::identify::protocol::IdentificationExperiment;

/// Catches: the experiment not forcing the identification aids on (its doc:
/// "`virtual_enabled` is forced on"), a record of the wrong length, windows
/// that do not split it at the end of training.
#[test]
fn identification_experiment_forces_the_aids_and_splits_the_record() {
    let short = |levels: &[f64], lead: f64| VentilatorProfile { period: 2.0, ..VentilatorProfile::with_levels_hpa(levels, lead) };
    let base = RigParams { friction: 0.0, noise_h: 0.0, noise_p: 0.0, noise_flow: 0.0, flow_offset: 0.0, delay_steps: 0, ..RigParams::default() };
    let run = |virtual_enabled: bool| {
        IdentificationExperiment { rig: RigParams { virtual_enabled, ..base }, ts: 1e-3, training: short(&[10.0, 16.0], 0.5), validation: short(&[13.0], 0.0) }
            .run()
            .unwrap()
    };
    let (on, off) = (run(true), run(false));
    // the sample interval must lie in 0 < ts ≤ 0.1 s
    for (ts, ok) in [(0.1, true), (0.1 + 1e-9, false), (0.0, false), (-1e-3, false)] {
        let exp = IdentificationExperiment { rig: base, ts, training: short(&[10.0], 0.5), validation: short(&[13.0], 0.0) };
        assert_eq!(exp.run().is_ok(), ok, "ts {ts}");
    }
    assert_eq!(on.data, off.data);
    // 0.5 + 2·2 s of training, 2 s of validation, one sample per ms, both ends
    assert_eq!(on.data.len(), 6501);
    assert_eq!((on.train.t0, on.train.t1), (0.0, 4.5));
    assert!((on.validation.t0 - 4.5).abs() < 1e-12 && (on.validation.t1 - 6.5).abs() < 1e-9);
    // the plate starts at rest at the PEEP equilibrium of model (5)
    let c = ModelConstants::identification(&base);
    let h_eq = (600.0 * c.area - base.plant.mass * base.gravity + c.f_virtual()) / (base.plant.stiffness + c.k_extra());
    assert!((on.data.h[0] - h_eq).abs() < 1e-12, "{} vs {h_eq}", on.data.h[0]);
    assert!(on.data.u.as_ref().unwrap().iter().all(|&u| u == 0.0));
    assert!((on.data.p_bel[0] - 600.0).abs() < 1e-9 && (on.data.p_bel[1000] - 1000.0).abs() < 1e-9 && (on.data.p_bel[3000] - 1600.0).abs() < 1e-9);
}

use testlung::identify::model::simulate_with_sensitivities;

/// Catches: wrong forward sensitivities (the exact Jacobian the fit relies
/// on: derivatives of the matrix exponential, the friction and offset
/// columns): ∂h_i/∂θ_j must match central differences of `simulate`, with
/// and without friction.
#[test]
fn sensitivities_match_central_differences() {
    let c = ModelConstants::identification(&RigParams::default());
    let ts = 1e-3;
    let n = 1500;
    let prof = VentilatorProfile::training();
    let p_bel: Vec<f64> = (0..n).map(|i| prof.pressure(1.0 + i as f64 * ts)).collect();
    let f = known_force(&c, &p_bel, None);
    let inp = SimInput { ts, f_known: &f, f_ramp: &[], h0: 0.004, v0: 0.0 };
    for (friction, free) in [(0.0, FreeSet { offset: true, friction: false }), (1.5, FreeSet { offset: true, friction: true })] {
        let p = ModelParams { mass: 1.1, damping: 70.0, stiffness: 180.0, friction, offset: 0.3 };
        let (mut h, mut jac) = (Vec::new(), Vec::new());
        simulate_with_sensitivities(&c, &p, free, &inp, &mut h, &mut jac);
        let mut plain = Vec::new();
        simulate(&c, &p, &inp, &mut plain);
        assert_eq!(h, plain, "the sensitivity pass simulates the same heights");
        let theta = free.to_vec(&p);
        for j in 0..free.len() {
            let step = 1e-6 * theta[j].abs().max(1.0);
            let mut tp = theta.clone();
            tp[j] += step;
            let mut tm = theta.clone();
            tm[j] -= step;
            let (mut hp, mut hm) = (Vec::new(), Vec::new());
            simulate(&c, &free.apply(&p, &tp), &inp, &mut hp);
            simulate(&c, &free.apply(&p, &tm), &inp, &mut hm);
            let mut worst: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..n {
                let fd = (hp[i] - hm[i]) / (2.0 * step);
                worst = worst.max((jac[j * n + i] - fd).abs());
                scale = scale.max(fd.abs());
            }
            assert!(scale > 0.0);
            assert!(worst <= 1e-4 * scale, "friction {friction}, {}: worst {worst} of {scale}", free.names()[j]);
        }
    }
}

/// Catches: a CSV reader that drops the optional `u` column, mixes up
/// columns given in another order, or converts units wrongly (module doc:
/// t s, p_bel hPa, h mm, u %; header names case-insensitive, unit suffixes
/// allowed, extra columns ignored).
#[test]
fn csv_columns_in_any_order_with_unit_suffixes() {
    let text = "H [mm],extra,T_s,u_percent,p_bel_hPa\n10,99,0,50,6\n12.5,98,0.001,-20,7.5\n";
    let r = Recording::read_csv(text.as_bytes()).unwrap();
    assert_eq!(r.t, vec![0.0, 0.001]);
    assert!((r.h[0] - 0.010).abs() < 1e-15 && (r.h[1] - 0.0125).abs() < 1e-15);
    assert!((r.p_bel[0] - 600.0).abs() < 1e-12 && (r.p_bel[1] - 750.0).abs() < 1e-12);
    let u = r.u.expect("the u column is read");
    assert!((u[0] - 0.5).abs() < 1e-15 && (u[1] + 0.2).abs() < 1e-15);
    // without a u column there is no duty
    let r = Recording::read_csv("t,p_bel,h\n0,6,10\n0.001,6,10\n".as_bytes()).unwrap();
    assert!(r.u.is_none());
    // a missing required column is named
    let e = Recording::read_csv("t,h\n0,10\n".as_bytes()).unwrap_err().to_string();
    assert!(e.contains("p_bel"), "{e}");
}

/// Catches: the minimum window length (20 samples per free parameter) not
/// enforced, and AR(1)-inflated standard errors that are not
/// SE·sqrt((1 + ρ₁)/(1 − ρ₁)) (module doc). Data from the model with 2 N
/// of Coulomb friction, fitted by the linear model: strongly correlated
/// residuals.
#[test]
fn window_length_and_ar1_inflation() {
    let c = ModelConstants::identification(&RigParams::default());
    let truth = ModelParams { mass: 1.2, damping: 65.0, stiffness: 210.0, friction: 2.0, offset: 0.0 };
    let (ts, n) = (1e-3, 8000);
    let prof = VentilatorProfile::training();
    let p_bel: Vec<f64> = (0..n).map(|i| prof.pressure(i as f64 * ts)).collect();
    let f = known_force(&c, &p_bel, None);
    let h0 = (prof.peep * c.area - truth.mass * c.gravity + c.f_virtual()) / (truth.stiffness + c.k_extra());
    let mut h = Vec::new();
    simulate(&c, &truth, &SimInput { ts, f_known: &f, f_ramp: &[], h0: h0.max(0.0), v0: 0.0 }, &mut h);
    let rec = Recording { t: (0..n).map(|i| i as f64 * ts).collect(), p_bel: p_bel.clone(), h, u: None };
    let opts = FitOptions { initial: ModelParams { friction: 0.0, ..truth }, ..FitOptions::default() };
    let r = fit(&c, &Prepared::new(&c, &rec, None).unwrap(), &opts).unwrap();
    let rho = r.residual_rho1;
    assert!(rho > 0.5, "ρ₁ = {rho}");
    let infl = ((1.0 + rho) / (1.0 - rho)).sqrt();
    for e in &r.estimates {
        assert!((e.std_error_ar1 / e.std_error - infl).abs() < 1e-9 * infl, "{}: {} vs {infl}", e.name, e.std_error_ar1 / e.std_error);
    }
    // 3 free parameters need at least 60 samples
    let short = |m: usize| Prepared::new(&c, &rec.slice(0, m), None).unwrap();
    let e = fit(&c, &short(59), &opts).unwrap_err().to_string();
    assert!(e.contains("59") && e.contains("60"), "{e}");
    let e60 = fit(&c, &short(60), &opts).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(!e60.contains("samples in the training window"), "{e60}");
}

/// The ventilator profile of the identification protocol: its timing rule
/// 0 ≤ rise ≤ t_insp, t_insp > 0, t_insp + fall ≤ period, lead-in ≥ 0, at
/// and just beyond each edge.
#[test]
fn ventilator_profile_timing_edges() {
    use testlung::identify::protocol::VentilatorProfile;
    let base = VentilatorProfile::with_levels_hpa(&[10.0, 15.0], 2.0);
    assert!(base.validate().is_ok());
    let ok = |f: &dyn Fn(&mut VentilatorProfile)| {
        let mut v = base.clone();
        f(&mut v);
        v.validate().is_ok()
    };
    let tight = 1e-9;
    // t_insp + fall = period is allowed, a little more is not; period 0 never
    assert!(ok(&|v| v.period = v.t_insp + v.fall_time));
    assert!(!ok(&|v| v.period = v.t_insp + v.fall_time - tight));
    assert!(!ok(&|v| v.period = 0.0));
    assert!(!ok(&|v| v.period = f64::NAN));
    // rise = t_insp allowed, more not; rise 0 and fall 0 allowed, negative not
    assert!(ok(&|v| v.rise_time = v.t_insp));
    assert!(!ok(&|v| v.rise_time = v.t_insp + tight));
    assert!(ok(&|v| v.rise_time = 0.0));
    assert!(!ok(&|v| v.rise_time = -tight));
    assert!(ok(&|v| v.fall_time = 0.0));
    assert!(!ok(&|v| v.fall_time = -tight));
    // t_insp must be positive
    assert!(!ok(&|v| {
        v.t_insp = 0.0;
        v.rise_time = 0.0
    }));
    assert!(ok(&|v| v.lead_in = 0.0));
    assert!(!ok(&|v| v.lead_in = -tight));
    assert!(!ok(&|v| v.peep = f64::INFINITY));
    assert!(!ok(&|v| v.p_insp[1] = f64::NAN));
}

/// The window's tolerance is inclusive at both ends (docs: "with 1 ms or
/// half a sample of tolerance at both ends"): on samples k·2⁻⁹ s (so the
/// tolerance is half a sample, 2⁻¹⁰ s, and every time is exact in binary),
/// a window from one tolerance after a sample starts at that sample and one
/// ending one tolerance before a sample ends with it.
#[test]
fn window_tolerance_includes_the_sample_exactly_at_it() {
    use testlung::identify::{Recording, Window};
    let dt = 2f64.powi(-9);
    let n = 2048;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let rec = Recording { t: t.clone(), p_bel: vec![0.0; n], h: vec![0.0; n], u: None };
    let tol = 0.5 * dt;
    let w = Window { t0: 1.0 + tol, t1: 2.0 - tol };
    let (i0, i1) = rec.window_indices(&w).unwrap();
    assert_eq!(t[i0], 1.0, "the sample at t0 − tol is inside");
    assert_eq!(t[i1 - 1], 2.0, "the sample at t1 + tol is inside");
    // a hair further and they are outside
    let w = Window { t0: 1.0 + tol + dt / 64.0, t1: 2.0 - tol - dt / 64.0 };
    let (i0, i1) = rec.window_indices(&w).unwrap();
    assert_eq!((t[i0], t[i1 - 1]), (1.0 + dt, 2.0 - dt));
}

/// Lag-1 autocorrelation ρ₁ = Σ(rₖ − r̄)(rₖ₊₁ − r̄) / Σ(rₖ − r̄)², from three
/// samples on (by hand for [1, 2, 4]: r̄ = 7/3, Σ products −1/9, Σ squares
/// 42/9, ρ₁ = −1/42); 0 for fewer than three (no estimate) and for a
/// constant series.
#[test]
fn lag1_autocorrelation_by_hand() {
    use testlung::identify::lag1_autocorrelation;
    assert!((lag1_autocorrelation(&[1.0, 2.0, 4.0]) + 1.0 / 42.0).abs() < 1e-15);
    assert_eq!(lag1_autocorrelation(&[1.0, 2.0]), 0.0);
    assert_eq!(lag1_autocorrelation(&[]), 0.0);
    assert_eq!(lag1_autocorrelation(&[3.0; 10]), 0.0);
}
