//! Controller tools (control/*): invariants of the discretizations, the
//! interconnections and the sampled controller, from their definitions.

use nalgebra::DMatrix;
use testlung::control::lti::{StateSpace, C64};
use testlung::control::pi::PiController;
use testlung::control::Controller;

fn first_order(tau: f64, k: f64) -> StateSpace {
    // G = k/(τ s + 1): ẋ = −x/τ + u, y = (k/τ) x
    StateSpace::new(
        DMatrix::from_element(1, 1, -1.0 / tau),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, k / tau),
        DMatrix::zeros(1, 1),
    )
    .unwrap()
}

/// Catches: a DC gain with the wrong sign of C A⁻¹ B, discretizations that
/// do not keep the static gain (ZOH and Tustin both map s = 0 to z = 1).
#[test]
fn dc_gain_is_kept_by_both_discretizations() {
    let g = first_order(0.5, 3.0).parallel(&StateSpace::gain(DMatrix::from_element(1, 1, 0.25))).unwrap();
    assert!((g.dc_gain().unwrap()[(0, 0)] - 3.25).abs() < 1e-12);
    for gd in [g.c2d_zoh(0.01).unwrap(), g.c2d_tustin(0.01, None).unwrap(), g.c2d_tustin(0.01, Some(5.0)).unwrap()] {
        let z1 = gd.freq_resp(0.0).unwrap()[(0, 0)];
        assert!((z1 - C64::new(3.25, 0.0)).norm() < 1e-12, "{z1}");
        assert!(gd.is_stable().unwrap());
    }
    // the ZOH of a first-order lag is exact: a_d = e^{−T/τ}, b_d c = k(1 − a_d)
    let z = first_order(0.5, 3.0).c2d_zoh(0.1).unwrap();
    let ad = (-0.2f64).exp();
    assert!((z.a[(0, 0)] - ad).abs() < 1e-15);
    assert!((z.b[(0, 0)] * z.c[(0, 0)] - 3.0 * (1.0 - ad)).abs() < 1e-14);
    // a non-positive step is refused
    assert!(g.c2d_zoh(0.0).is_err() && g.c2d_tustin(-1.0, None).is_err());
}

/// Catches: the H∞ norm or the Hankel singular values of a first-order lag
/// wrong: ‖k/(τs+1)‖∞ = |k| at ω = 0, σ₁ = |k|/2; Gramians P = τ/2 for b = 1.
#[test]
fn norms_of_a_first_order_lag() {
    let g = first_order(0.2, -4.0);
    let (n, w) = g.hinf_norm(1e-9).unwrap();
    assert!((n - 4.0).abs() < 1e-8 && w == 0.0, "{n} at {w}");
    let p = g.gramian_c().unwrap();
    assert!((p[(0, 0)] - 0.1).abs() < 1e-14);
    let q = g.gramian_o().unwrap();
    // Q = c²τ/2 = (k/τ)²·τ/2
    assert!((q[(0, 0)] - 400.0 * 0.1).abs() < 1e-9);
    let h = g.hankel_singular_values().unwrap();
    assert!((h[0] - 2.0).abs() < 1e-12);
    // a resonance between the test frequencies: ωn²/(s² + 2ζωn s + ωn²) peaks
    // at 1/(2ζ sqrt(1 − ζ²)) at ωn sqrt(1 − 2ζ²) (above the value at ωn)
    let (wn, z) = (40.0, 0.1);
    let res = StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * z * wn]),
        DMatrix::from_row_slice(2, 1, &[0.0, wn * wn]),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        DMatrix::zeros(1, 1),
    )
    .unwrap();
    let (n, w) = res.hinf_norm(1e-10).unwrap();
    let want = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
    assert!((n - want).abs() < 1e-8 * want, "{n} vs {want}");
    assert!((w - wn * (1.0 - 2.0 * z * z).sqrt()).abs() < 1e-2 * wn, "{w}");
}

/// Catches: negative and positive feedback swapped: for static gains g and
/// h, y = g/(1 + g h) r with negative feedback, g/(1 − g h) with positive.
#[test]
fn feedback_sign_convention() {
    let g = first_order(1.0, 2.0);
    let h = StateSpace::gain(DMatrix::from_element(1, 1, 0.5));
    let neg = g.feedback(&h, true).unwrap();
    let pos = g.feedback(&h, false).unwrap();
    // DC: g(0) = 2 → 2/(1 + 1) = 1 and 2/(1 − 1) is infinite (a pole at 0)
    assert!((neg.dc_gain().unwrap()[(0, 0)] - 1.0).abs() < 1e-12);
    assert!(pos.poles().unwrap().iter().all(|p| p.norm() < 1e-12));
    assert!(neg.is_stable().unwrap() && !pos.is_stable().unwrap());
}

/// Catches: a PI controller that integrates the height error, integrates
/// with the wrong step, or forgets its integral on reset (module doc:
/// u = Kp·e_flow + Ki·∫e_flow dt, the height error ignored).
#[test]
fn pi_integrates_the_flow_error_only() {
    let mut c = PiController::new(3.0, 20.0, 0.01);
    let mut integral = 0.0;
    for k in 0..50 {
        let e = [(k as f64).cos(), 0.1 * k as f64 - 2.0];
        let u = c.output(e);
        assert!((u - (3.0 * e[1] + 20.0 * integral)).abs() < 1e-12, "k {k}");
        c.update(e);
        integral += e[1] * 0.01;
    }
    c.reset();
    assert_eq!(c.output([5.0, 0.0]), 0.0);
}

use testlung::control::synthesis::synthesize;
use testlung::params::{ControlParams, PlantParams, ReductionMethod};

/// Frequency response C (zI − A)⁻¹ B + D of the sampled controller (1×2),
/// from its matrices, at z.
fn discrete_response(k: &testlung::control::discrete::DiscreteController, z: C64) -> [C64; 2] {
    let (a, b, c, d) = k.matrices();
    let n = a.len();
    let m = DMatrix::<C64>::from_fn(n, n, |i, j| if i == j { z } else { C64::new(0.0, 0.0) } - C64::new(a[i][j], 0.0));
    let bm = DMatrix::<C64>::from_fn(n, 2, |i, j| C64::new(b[i][j], 0.0));
    let x = m.lu().solve(&bm).unwrap();
    let mut out = [C64::new(d[0], 0.0), C64::new(d[1], 0.0)];
    for j in 0..2 {
        for i in 0..n {
            out[j] += C64::new(c[i], 0.0) * x[(i, j)];
        }
    }
    out
}

/// Catches: a Tustin map or a conversion to the sampled controller that
/// changes the controller (rows/columns swapped, B or D scaled): the sampled
/// controller's response at z = e^{jωT} must equal the continuous reduced
/// controller's at s = (2/T)(z − 1)/(z + 1), for both channels.
#[test]
fn sampled_controller_is_the_bilinear_image_of_the_reduced_one() {
    let ts = 1e-3;
    let s = synthesize(&PlantParams::default(), &ControlParams::default(), ts).unwrap();
    assert_eq!(s.discrete.order(), s.reduced.order());
    assert_eq!(s.discrete.ts, ts);
    for w in [0.01, 1.0, 30.0, 300.0, 2000.0] {
        let z = C64::new(0.0, w * ts).exp();
        let sv = (z - 1.0) / (z + 1.0) * (2.0 / ts);
        let kc = s.reduced.ss().eval(sv).unwrap();
        let kd = discrete_response(&s.discrete, z);
        for j in 0..2 {
            assert!((kd[j] - kc[(0, j)]).norm() <= 1e-8 * kc[(0, j)].norm(), "ω {w}, input {j}: {} vs {}", kd[j], kc[(0, j)]);
        }
    }
}

/// Catches: a residualization that does not match the DC gain (balanced
/// residualization keeps G(0) exactly), a truncation that is not within the
/// bound 2 Σ σᵢ of the dropped Hankel singular values, and a reduced order
/// other than the one asked for.
#[test]
fn reduction_keeps_dc_and_stays_within_the_hankel_bound() {
    let ts = 1e-3;
    let plant = PlantParams::default();
    for method in [ReductionMethod::MatchDc, ReductionMethod::Truncate] {
        let c = ControlParams { reduction: method, ..ControlParams::default() };
        let s = synthesize(&plant, &c, ts).unwrap();
        let full = s.design.controller.ss();
        let red = s.reduced.ss();
        assert_eq!(red.order(), 3);
        assert!(full.order() > 3);
        assert_eq!(s.unstable_modes, 0);
        let bound = 2.0 * s.hsv.iter().skip(3).sum::<f64>();
        let mut err: f64 = 0.0;
        for k in 0..200 {
            let w = 10f64.powf(-4.0 + 8.0 * k as f64 / 199.0);
            let d = full.freq_resp(w).unwrap() - red.freq_resp(w).unwrap();
            err = err.max(testlung::control::lti::sigma_max(&d));
        }
        assert!(err <= bound * (1.0 + 1e-6), "{method:?}: {err} > {bound}");
        if method == ReductionMethod::MatchDc {
            let e = (full.dc_gain().unwrap() - red.dc_gain().unwrap()).amax();
            assert!(e <= 1e-9 * full.dc_gain().unwrap().amax(), "DC mismatch {e}");
        }
    }
}

/// Catches: a γ_min or margin inconsistent with its definition: γ = factor
/// γ_min, ε = 1/γ, γ_min > 1, both ARE residuals small, and a factor above 1
/// eliminating no state.
#[test]
fn design_summary_is_consistent() {
    let plant = PlantParams::default();
    for factor in [1.0, 1.2] {
        let c = ControlParams { gamma_factor: factor, order: 0, ..ControlParams::default() };
        let s = synthesize(&plant, &c, 1e-3).unwrap();
        let d = &s.design;
        assert!(d.gamma_min > 1.0);
        assert!((d.gamma - factor * d.gamma_min).abs() < 1e-12 * d.gamma);
        assert!((d.epsilon * d.gamma - 1.0).abs() < 1e-12);
        assert!(d.residual_x < 1e-8 && d.residual_z < 1e-8, "{} {}", d.residual_x, d.residual_z);
        assert_eq!(d.eliminated, if factor == 1.0 { 1 } else { 0 });
        assert_eq!(s.reduced.order(), d.controller.order());
        assert!(d.cond_x >= 1.0);
    }
    assert!(synthesize(&plant, &ControlParams { gamma_factor: 0.99, ..ControlParams::default() }, 1e-3).is_err());
    assert!(synthesize(&plant, &ControlParams::default(), 0.0).is_err());
}

use testlung::control::synthesis::{closed_loop, closed_loop_discrete, flow_loop, input_loop, margins, plant_ss, stability_range, stability_range_sampled, Varied};

/// Catches: crossovers found at the wrong frequency, a phase margin or gain
/// margin with the wrong formula or sign. L(s) = 4/(s + 1)³: phase
/// crossover at ω = tan 60° = √3 with |L| = 4/8, so GM = 20 log10 2 dB;
/// gain crossover at ω_c = sqrt(4^{2/3} − 1), PM = 180° − 3 atan(ω_c).
#[test]
fn margins_of_a_third_order_loop() {
    let l = |w: f64| Ok(C64::new(4.0, 0.0) / (C64::new(1.0, w)).powi(3));
    let m = margins(l, 0.01, 100.0, 400).unwrap();
    assert_eq!(m.phase_crossovers.len(), 1, "{m:?}");
    let (wp, gm) = m.phase_crossovers[0];
    assert!((wp - 3f64.sqrt()).abs() < 1e-9, "{wp}");
    assert!((gm - 20.0 * 2f64.log10()).abs() < 1e-9, "{gm}");
    assert_eq!(m.gain_crossovers.len(), 1, "{m:?}");
    let (wc, pm, phase) = m.gain_crossovers[0];
    let wc_want = (4f64.powf(2.0 / 3.0) - 1.0).sqrt();
    assert!((wc - wc_want).abs() < 1e-9, "{wc} vs {wc_want}");
    let phase_want = -3.0 * wc_want.atan().to_degrees();
    assert!((phase - phase_want).abs() < 1e-6 && (pm - (180.0 + phase_want)).abs() < 1e-6, "{pm} {phase}");
    // the same loop with its frequency scaled by 1/4, L(s) = 4/(4s + 1)³:
    // crossovers below 1 rad/s, at the scaled frequencies (catches a
    // bisection whose stop test `b/a − 1 < tol` reads `b·a − 1`: it ends at
    // once when a·b < 1, a grid step away)
    let slow = margins(|w: f64| Ok(C64::new(4.0, 0.0) / (C64::new(1.0, 4.0 * w)).powi(3)), 0.01, 100.0, 400).unwrap();
    assert_eq!((slow.gain_crossovers.len(), slow.phase_crossovers.len()), (1, 1), "{slow:?}");
    assert!((slow.phase_crossovers[0].0 - 3f64.sqrt() / 4.0).abs() < 1e-9, "{slow:?}");
    assert!((slow.gain_crossovers[0].0 - wc_want / 4.0).abs() < 1e-9, "{slow:?}");
    // a loop that never reaches |L| = 1 or −180° has no crossover
    let small = margins(|w: f64| Ok(C64::new(0.5, 0.0) / C64::new(1.0, w)), 0.01, 100.0, 100).unwrap();
    assert!(small.gain_crossovers.is_empty() && small.phase_crossovers.is_empty());
}

/// Catches: loop gains that are not the documented ones: with one plant
/// input, det(I + G K) = 1 + K G (Sylvester), so 1 + L_u must equal the
/// return difference of the 2×2 loop; and with the height loop closed,
/// 1 + L_f = (1 + L_u)/(1 + K_h G_h).
#[test]
fn loop_gains_satisfy_the_return_difference_identities() {
    let plant = PlantParams::default();
    let s = synthesize(&plant, &ControlParams::default(), 1e-3).unwrap();
    let g = plant_ss(&plant);
    for w in [0.05, 1.0, 20.0, 400.0] {
        let gv = g.freq_resp(w).unwrap();
        let kv = s.reduced.ss().freq_resp(w).unwrap();
        let gk = &gv * &kv; // 2×2
        let one = C64::new(1.0, 0.0);
        let det = (one + gk[(0, 0)]) * (one + gk[(1, 1)]) - gk[(0, 1)] * gk[(1, 0)];
        let lu = input_loop(&g, &s.reduced, w).unwrap();
        assert!((one + lu - det).norm() < 1e-9 * det.norm(), "ω {w}: {} vs {det}", one + lu);
        let lf = flow_loop(&g, &s.reduced, w).unwrap();
        let want = (one + lu) / (one + kv[(0, 0)] * gv[(0, 0)]);
        assert!((one + lf - want).norm() < 1e-9 * want.norm(), "ω {w}");
    }
}

/// Catches: a stability range whose edges are not where the closed loop
/// changes stability, or that is not around 1. At each edge inside the
/// search limits the loop is stable just inside and unstable just outside;
/// the paper's requirement: stable for ±30 % in m, d and k.
#[test]
fn stability_range_edges_are_stability_changes() {
    let plant = PlantParams::default();
    let s = synthesize(&plant, &ControlParams::default(), 1e-3).unwrap();
    let vary = |which: Varied, f: f64| {
        let mut p = plant;
        match which {
            Varied::Mass => p.mass *= f,
            Varied::Damping => p.damping *= f,
            Varied::Stiffness => p.stiffness *= f,
        }
        p
    };
    let mut checked = 0;
    for which in [Varied::Mass, Varied::Damping, Varied::Stiffness] {
        let (lo, hi) = stability_range(&plant, &s.reduced, which).unwrap().expect("nominal loop stable");
        assert!(lo < 0.7 && hi > 1.3, "{which:?}: {lo} … {hi}");
        for (edge, inward) in [(lo, 1.0 + 1e-4), (hi, 1.0 - 1e-4)] {
            if edge <= 1e-3 * (1.0 + 1e-9) || edge >= 1e3 * (1.0 - 1e-9) {
                continue; // the search limit, not an edge
            }
            let inside = closed_loop(&plant_ss(&vary(which, edge * inward)), &s.reduced).unwrap().is_stable().unwrap();
            let outside = closed_loop(&plant_ss(&vary(which, edge / inward)), &s.reduced).unwrap().is_stable().unwrap();
            assert!(inside && !outside, "{which:?} edge {edge}");
            checked += 1;
        }
        for delay in [1usize, 4] {
        let (slo, shi) = stability_range_sampled(&plant, &s.discrete, delay, which).unwrap().expect("sampled loop stable");
        if delay == 1 {
            assert!(slo < 0.7 && shi > 1.3, "{which:?} sampled: {slo} … {shi}");
        }
        for (edge, inward) in [(slo, 1.0 + 1e-4), (shi, 1.0 - 1e-4)] {
            if edge <= 1e-3 * (1.0 + 1e-9) || edge >= 1e3 * (1.0 - 1e-9) {
                continue;
            }
            let st = |f: f64| closed_loop_discrete(&plant_ss(&vary(which, f)), &s.discrete, delay).unwrap().is_stable().unwrap();
            assert!(st(edge * inward) && !st(edge / inward), "{which:?} sampled edge {edge}, delay {delay}");
            checked += 1;
        }
        }
    }
    assert!(checked >= 2, "only {checked} edges inside the search limits");
}

use testlung::control::reduction::{balanced_reduce, Order};
use testlung::control::riccati::{care, care_lq, care_residual, lyap, lyap_residual, sign_function, RiccatiError, LYAP_MAX_ORDER};

/// Catches: the gap rule keeping another order than the one after the
/// largest ratio σᵢ/σᵢ₊₁ of the Hankel singular values, and a fixed order
/// above the full one not keeping the full order.
#[test]
fn largest_gap_rule_picks_the_largest_ratio() {
    // four decoupled lags with very different weights: σ ≈ (5, 3, 1e-3, 1e-4)/2
    let mut g = StateSpace::gain(DMatrix::zeros(1, 1));
    for (tau, k) in [(1.0, 5.0), (0.3, 3.0), (0.05, 1e-3), (0.01, 1e-4)] {
        g = g.parallel(&first_order(tau, k)).unwrap();
    }
    let r = balanced_reduce(&g, Order::LargestGap, ReductionMethod::Truncate).unwrap();
    let h = &r.hsv;
    let ratios: Vec<f64> = h.windows(2).map(|w| w[0] / w[1]).collect();
    let best = ratios.iter().enumerate().fold((0, 0.0), |b, (i, &x)| if x > b.1 { (i, x) } else { b }).0 + 1;
    assert_eq!(best, 2, "{h:?}");
    assert_eq!(r.sys.order(), best);
    assert!((r.error_bound - 2.0 * h[2..].iter().sum::<f64>()).abs() < 1e-15);
    let full = balanced_reduce(&g, Order::Fixed(10), ReductionMethod::Truncate).unwrap();
    assert_eq!((full.sys.order(), full.error_bound), (4, 0.0));
}

/// Catches: residual functions that do not measure the equation (a residual
/// of 0 for a wrong X), shape checks with `&&` for `||`, a matrix sign
/// function with the wrong sign.
#[test]
fn residuals_shapes_and_the_sign_function() {
    // CAREX-type: A = [0 1; 0 0], G = diag(0, 1), Q = diag(1, 2): X = [2 1; 1 2]
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let g = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
    let x = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
    assert!(care_residual(&a, &g, &q, &x) < 1e-15);
    let wrong = &x * 1.01;
    assert!(care_residual(&a, &g, &q, &wrong) > 1e-3);
    // its value is the documented ‖R(X)‖_F / (2‖AᵀX‖_F + ‖XGX‖_F + ‖Q‖_F)
    let ax = a.transpose() * &wrong;
    let rm = &ax + ax.transpose() - &wrong * &g * &wrong + &q;
    let want = rm.norm() / (2.0 * ax.norm() + (&wrong * &g * &wrong).norm() + q.norm());
    assert!((care_residual(&a, &g, &q, &wrong) - want).abs() < 1e-14, "{} vs {want}", care_residual(&a, &g, &q, &wrong));
    let lw = lyap_residual(&(-DMatrix::<f64>::identity(2, 2)), &q, &q);
    let lwant = (-&q * 2.0 + &q).norm() / (2.0 * 2f64.sqrt() * q.norm() + q.norm());
    assert!((lw - lwant).abs() < 1e-14, "{lw} vs {lwant}");
    let s = care(&a, &g, &q).unwrap();
    assert!((&s.x - &x).amax() < 1e-12 && s.residual < 1e-12);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let c = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2f64.sqrt()]);
    let s2 = care_lq(&a, &b, &c, &DMatrix::identity(1, 1)).unwrap();
    assert!((&s2.x - &x).amax() < 1e-12);
    assert!(care_lq(&a, &b, &c, &DMatrix::identity(2, 2)).is_err());
    assert!(care_lq(&a, &DMatrix::zeros(3, 1), &c, &DMatrix::identity(1, 1)).is_err());
    // a B or a C that does not fit A alone is refused by care_lq itself, in
    // terms of the arguments the caller passed (not G = B R⁻¹ Bᵀ, Q = CᵀC)
    for (bb, cc) in [(DMatrix::zeros(3, 1), c.clone()), (b.clone(), DMatrix::zeros(2, 3))] {
        let e = care_lq(&a, &bb, &cc, &DMatrix::identity(1, 1)).unwrap_err().to_string();
        assert!(e.contains("care_lq") && e.contains("B, C or R"), "{e}");
    }
    assert!(care(&a, &DMatrix::zeros(3, 3), &q).is_err());
    // Lyapunov: A = −I, X = Q/2; residual 0 there, not elsewhere
    let am = -DMatrix::<f64>::identity(2, 2);
    let l = lyap(&am, &q).unwrap();
    assert!((&l.x - &q * 0.5).amax() < 1e-15 && lyap_residual(&am, &q, &l.x) < 1e-15);
    assert!(lyap_residual(&am, &q, &q) > 0.1);
    assert!(lyap(&DMatrix::zeros(2, 3), &q).is_err());
    // above the solver's maximum order it refuses (a dense n²×n² system);
    // the first order above is the boundary
    let big = -DMatrix::<f64>::identity(LYAP_MAX_ORDER + 1, LYAP_MAX_ORDER + 1);
    assert!(matches!(lyap(&big, &big), Err(RiccatiError::TooLarge(n)) if n == LYAP_MAX_ORDER + 1));
    // non-finite data in either argument are named as such
    let nan_q = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
    assert!(lyap(&am, &nan_q).unwrap_err().to_string().contains("NaN"));
    assert!(lyap(&DMatrix::from_element(2, 2, f64::INFINITY), &q).unwrap_err().to_string().contains("NaN"));
    assert!(lyap(&am, &DMatrix::zeros(3, 3)).is_err());
    // sign of diag(2, −3) rotated: T diag(1, −1) T⁻¹
    let t = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
    let ti = t.clone().try_inverse().unwrap();
    let m = &t * DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, -3.0]) * &ti;
    let sg = sign_function(&m).unwrap();
    let want = &t * DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]) * &ti;
    assert!((&sg - &want).amax() < 1e-12, "{sg}");
    // an eigenvalue on the imaginary axis has no sign
    assert!(sign_function(&DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0])).is_err());
}

/// Catches: shape and finiteness checks of a state-space system that let a
/// mismatch through, a zero system whose H∞ norm is not 0, the order of a
/// delay line.
#[test]
fn state_space_checks_zero_system_and_delay_order() {
    use testlung::control::lti::DiscreteStateSpace;
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
    let b = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    assert!(StateSpace::new(a.clone(), b.clone(), c.clone(), DMatrix::zeros(1, 1)).is_ok());
    for (aa, bb, cc, dd) in [
        (DMatrix::zeros(2, 3), b.clone(), c.clone(), DMatrix::zeros(1, 1)),
        (a.clone(), DMatrix::zeros(3, 1), c.clone(), DMatrix::zeros(1, 1)),
        (a.clone(), b.clone(), DMatrix::zeros(1, 3), DMatrix::zeros(1, 1)),
        (a.clone(), b.clone(), c.clone(), DMatrix::zeros(2, 1)),
        (a.clone(), b.clone(), c.clone(), DMatrix::zeros(1, 2)),
        (a.clone(), b.clone(), c.clone(), DMatrix::from_element(1, 1, f64::NAN)),
        (a.clone(), DMatrix::from_element(2, 1, f64::INFINITY), c.clone(), DMatrix::zeros(1, 1)),
    ] {
        assert!(StateSpace::new(aa, bb, cc, dd).is_err());
    }
    let zero = StateSpace::new(a, b, DMatrix::zeros(1, 2), DMatrix::zeros(1, 1)).unwrap();
    assert_eq!(zero.hinf_norm(1e-9).unwrap().0, 0.0);
    assert_eq!(DiscreteStateSpace::delay(2, 3, 1e-3).order(), 6);
    assert_eq!(DiscreteStateSpace::delay(1, 0, 1e-3).order(), 0);
    // y[n] = u[n − k] channel by channel: an impulse on input j comes out of
    // output j (and only there) exactly k samples later
    let (m, k) = (3, 2);
    let dl = DiscreteStateSpace::delay(m, k, 1e-3);
    for j in 0..m {
        let mut x = DMatrix::<f64>::zeros(m * k, 1);
        for n in 0..5 {
            let u = DMatrix::from_fn(m, 1, |i, _| if n == 0 && i == j { 1.0 } else { 0.0 });
            let y = &dl.c * &x + &dl.d * &u;
            for i in 0..m {
                let want = if n == k && i == j { 1.0 } else { 0.0 };
                assert_eq!(y[(i, 0)], want, "impulse on input {j}: output {i} at sample {n}");
            }
            x = &dl.a * &x + &dl.b * &u;
        }
    }
    // a sub-system index out of range on either side is refused
    let g2 = StateSpace::gain(DMatrix::from_row_slice(2, 1, &[2.0, -3.0]));
    assert!(g2.siso(1, 0).is_ok());
    assert!(g2.siso(2, 0).is_err(), "output index out of range");
    assert!(g2.siso(0, 1).is_err(), "input index out of range");
    // a static gain's response is its D at every frequency
    let g = StateSpace::gain(DMatrix::from_row_slice(2, 1, &[2.0, -3.0]));
    assert_eq!((g.order(), g.inputs(), g.outputs()), (0, 1, 2));
    let r = g.freq_resp(7.0).unwrap();
    assert_eq!((r[(0, 0)], r[(1, 0)]), (C64::new(2.0, 0.0), C64::new(-3.0, 0.0)));
}

/// Catches: weight validation that lets a non-finite gain or a negative
/// zero time constant through (output_weight: "weight gains and the zero
/// time constant must be finite (zero ≥ 0)"; time constants and scales > 0).
#[test]
fn weight_parameters_are_validated() {
    use testlung::control::loopshaping::output_weight;
    let ok = ControlParams::default();
    assert!(output_weight(&ok).is_ok());
    assert!(output_weight(&ControlParams { w_f_zero: 0.0, ..ok }).is_ok());
    for bad in [
        ControlParams { w_f_zero: -1e-9, ..ok },
        ControlParams { w_f_zero: f64::INFINITY, ..ok },
        ControlParams { w_h_gain: f64::NAN, ..ok },
        ControlParams { w_f_gain: f64::INFINITY, ..ok },
        ControlParams { w_h_tau: 0.0, ..ok },
        ControlParams { w_f_tau: -1.0, ..ok },
        ControlParams { h_scale: 0.0, ..ok },
        ControlParams { flow_scale: f64::NAN, ..ok },
    ] {
        assert!(output_weight(&bad).is_err(), "{bad:?}");
        assert!(synthesize(&PlantParams::default(), &bad, 1e-3).is_err());
    }
    // W2 = De⁻¹ diag(g_h/(1 + τ_h s), g_f (1 + τ_z s)/(1 + τ_p s)) of (12)–(13)
    let w = output_weight(&ok).unwrap();
    for om in [0.0, 0.1, 10.0, 1000.0] {
        let r = w.freq_resp(om).unwrap();
        let s = C64::new(0.0, om);
        let wh = C64::new(ok.w_h_gain, 0.0) / (s * ok.w_h_tau + 1.0) / ok.h_scale;
        let wf = (s * ok.w_f_zero + 1.0) * ok.w_f_gain / (s * ok.w_f_tau + 1.0) / ok.flow_scale;
        assert!((r[(0, 0)] - wh).norm() < 1e-9 * wh.norm() && (r[(1, 1)] - wf).norm() < 1e-9 * wf.norm(), "ω {om}");
        assert!(r[(0, 1)].norm() == 0.0 && r[(1, 0)].norm() == 0.0);
    }
}

/// Feedback with direct feed-through on both sides, against the transfer
/// functions evaluated by hand: G = (s+3)/(s+1) (D = 1), H = (s/2+1)/(s+4)
/// (D = 1/2), closed loop T = G/(1 ± G·H) at several s. Catches: a sign error in
/// the terms that only appear when D_G·D_H ≠ 0, and a shape check that
/// tests one direction of the loop only.
#[test]
fn feedback_with_feedthrough_on_both_sides_matches_the_transfer_functions() {
    let m = |v: f64| DMatrix::from_element(1, 1, v);
    // (s+a)/(s+b) = 1 + (a−b)/(s+b): A = −b, B = 1, C = a − b, D = 1
    let g = StateSpace::new(m(-1.0), m(1.0), m(2.0), m(1.0)).unwrap();
    // (s/2 + 1)/(s + 4) = 1/2 − 1/(s + 4)
    let h = StateSpace::new(m(-4.0), m(1.0), m(-1.0), m(0.5)).unwrap();
    for negative in [true, false] {
        let t = g.feedback(&h, negative).unwrap();
        for s in [C64::new(0.0, 0.0), C64::new(0.0, 1.0), C64::new(0.5, 3.0), C64::new(0.0, 30.0)] {
            let gs = (s + 3.0) / (s + 1.0);
            let hs = (s * 0.5 + 1.0) / (s + 4.0);
            let want = if negative { gs / (1.0 + gs * hs) } else { gs / (1.0 - gs * hs) };
            let got = t.eval(s).unwrap()[(0, 0)];
            assert!((got - want).norm() < 1e-12 * want.norm().max(1.0), "negative = {negative}, s = {s}: {got} vs {want}");
        }
    }
    // An algebraic loop I − D_G·D_H = 0 (positive feedback, D_G·D_H = 1) is refused.
    let h1 = StateSpace::new(m(-4.0), m(1.0), m(-2.0), m(1.0)).unwrap();
    assert!(g.feedback(&h1, false).is_err());
    // A loop whose dimensions match in one direction only is refused.
    let two_in = StateSpace::new(m(-1.0), DMatrix::from_element(1, 2, 1.0), m(1.0), DMatrix::from_element(1, 2, 0.0)).unwrap();
    assert!(g.feedback(&two_in, true).is_err(), "H with 2 inputs for G's 1 output");
    let two_out = StateSpace::new(m(-1.0), m(1.0), DMatrix::from_element(2, 1, 1.0), DMatrix::from_element(2, 1, 0.0)).unwrap();
    assert!(g.feedback(&two_out, true).is_err(), "H with 2 outputs for G's 1 input");
}

/// Catches: a stable/unstable split that sizes the unstable part other than
/// n − n_s (doc: G = G_s + G_u, G_s holds the poles with Re λ < −δ and D,
/// G_u the rest). A third-order system with one stable and two unstable
/// poles (−1, 1, 2, coupled): orders 1 and 2, the poles where they belong,
/// and G_s(jω) + G_u(jω) = G(jω) at several frequencies.
#[test]
fn stable_unstable_split_with_two_unstable_poles() {
    use testlung::control::reduction::stable_unstable_split;
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 0.5, 0.2, 0.0, 1.0, 0.3, 0.0, 0.0, 2.0]);
    let b = DMatrix::from_row_slice(3, 1, &[1.0, 0.7, -0.4]);
    let c = DMatrix::from_row_slice(1, 3, &[0.3, -1.1, 0.9]);
    let d = DMatrix::from_element(1, 1, 0.25);
    let g = StateSpace::new(a, b, c, d).unwrap();
    let (gs, gu) = stable_unstable_split(&g).unwrap();
    assert_eq!((gs.order(), gu.order()), (1, 2));
    assert!(gs.poles().unwrap().iter().all(|p| (p.re + 1.0).abs() < 1e-9), "{:?}", gs.poles());
    let mut pu: Vec<f64> = gu.poles().unwrap().iter().map(|p| p.re).collect();
    pu.sort_by(|x, y| x.total_cmp(y));
    assert!((pu[0] - 1.0).abs() < 1e-9 && (pu[1] - 2.0).abs() < 1e-9, "{pu:?}");
    assert_eq!(gs.d[(0, 0)], 0.25);
    assert_eq!(gu.d[(0, 0)], 0.0);
    for w in [0.0, 0.3, 1.0, 7.0] {
        let sum = gs.freq_resp(w).unwrap() + gu.freq_resp(w).unwrap();
        let e = (sum - g.freq_resp(w).unwrap())[(0, 0)].norm();
        assert!(e < 1e-9, "ω = {w}: {e}");
    }
}

/// Catches: the varied parameter applied other than as a factor on the
/// nominal value (e.g. d/f for d·f), which the default loop cannot show:
/// there every damping edge is the search limit. With a transport delay of
/// 10 samples the sampled loop has interior edges in m (lower), d (lower,
/// ≈ 0.58) and k (upper, ≈ 91): at each, the loop with that parameter
/// multiplied by the factor is stable just inside and unstable just outside.
#[test]
fn sampled_stability_edges_with_a_long_delay_are_stability_changes() {
    let plant = PlantParams::default();
    let s = synthesize(&plant, &ControlParams::default(), 1e-3).unwrap();
    let delay = 10;
    let mut interior = Vec::new();
    for which in [Varied::Mass, Varied::Damping, Varied::Stiffness] {
        let vary = |f: f64| {
            let mut p = plant;
            match which {
                Varied::Mass => p.mass *= f,
                Varied::Damping => p.damping *= f,
                Varied::Stiffness => p.stiffness *= f,
            }
            p
        };
        let st = |f: f64| closed_loop_discrete(&plant_ss(&vary(f)), &s.discrete, delay).unwrap().is_stable().unwrap();
        let (lo, hi) = stability_range_sampled(&plant, &s.discrete, delay, which).unwrap().expect("stable at 10 samples");
        assert!(lo < 1.0 && hi > 1.0 && st(1.0), "{which:?}: {lo} … {hi}");
        for (edge, inward) in [(lo, 1.0 + 1e-4), (hi, 1.0 - 1e-4)] {
            if edge <= 1e-3 * (1.0 + 1e-9) || edge >= 1e3 * (1.0 - 1e-9) {
                assert!(st(edge), "{which:?}: stable up to the search limit {edge}");
                continue;
            }
            assert!(st(edge * inward) && !st(edge / inward), "{which:?} edge {edge}");
            interior.push(which);
        }
    }
    assert_eq!(interior, [Varied::Mass, Varied::Damping, Varied::Stiffness]);
}

/// Catches: a discrete stability test that is not strict (doc: "all poles
/// strictly inside the unit circle"): a sampled integrator (pole z = 1
/// exactly) and an oscillator on the unit circle are not stable; poles at
/// 0.999 are; a pole at the margin 1 − 1e-12 is not, 1 − 2e-12 is.
#[test]
fn discrete_stability_is_strictly_inside_the_unit_circle() {
    let one = |x: f64| DMatrix::from_element(1, 1, x);
    let integrator = StateSpace::new(one(0.0), one(1.0), one(1.0), one(0.0)).unwrap().c2d_zoh(1e-3).unwrap();
    assert_eq!(integrator.a[(0, 0)], 1.0);
    assert!(!integrator.is_stable().unwrap());
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let mut rot = integrator.clone();
    rot.a = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
    rot.b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
    rot.c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    assert!(!rot.is_stable().unwrap(), "|z| = {}", rot.poles().unwrap()[0].norm());
    rot.a *= 0.999;
    assert!(rot.is_stable().unwrap());
    // the margin of the doc comment: |z| must be below 1 − 1e-12, so a pole
    // exactly there is not stable and one 1e-12 further in is
    let mut edge = integrator.clone();
    edge.a = one(1.0 - 1e-12);
    assert_eq!(edge.poles().unwrap()[0].norm(), 1.0 - 1e-12);
    assert!(!edge.is_stable().unwrap());
    edge.a = one(1.0 - 2e-12);
    assert!(edge.is_stable().unwrap());
}

/// Catches: a Nyquist check of the pre-warped Tustin map at another
/// frequency than ω_p·Ts/2 = π/2 (doc: refused above Nyquist; the responses
/// agree exactly at ω_p). At ω_p = 0.9·π/Ts the map is accepted and exact
/// there; at π/Ts and above it is refused.
#[test]
fn prewarped_tustin_is_exact_at_omega_p_up_to_nyquist() {
    let g = first_order(0.01, 2.0);
    let ts = 1e-3;
    let nyquist = std::f64::consts::PI / ts;
    for f in [0.3, 0.6, 0.9] {
        let wp = f * nyquist;
        let gd = g.c2d_tustin(ts, Some(wp)).unwrap_or_else(|e| panic!("ω_p = {f}·Nyquist: {e}"));
        let e = (gd.freq_resp(wp).unwrap() - g.freq_resp(wp).unwrap())[(0, 0)].norm();
        assert!(e < 1e-9, "ω_p = {f}·Nyquist: {e}");
    }
    for f in [1.0, 1.2] {
        assert!(g.c2d_tustin(ts, Some(f * nyquist)).is_err(), "ω_p = {f}·Nyquist accepted");
    }
}

/// The H∞ norm of a system with feedthrough and more outputs than inputs
/// (D ≠ 0, not square), against an independent peak search on the closed-form
/// frequency response: G₁ = ωn²/(s² + 2ζωn s + ωn²) + d₁ (a resonance whose
/// peak lies off the pole magnitude ωn, so the norm needs the Hamiltonian
/// iteration, not only the test frequencies), G₂ = k/(s + a) + d₂;
/// σ̄(G(jω)) = √(|G₁|² + |G₂|²) for a column.
/// Catches: the Hamiltonian's R = DᵀD − γ²I or S = DDᵀ − γ²I built wrong.
#[test]
fn hinf_norm_with_feedthrough_and_a_tall_d_matches_a_frequency_search() {
    let (wn, zeta, d1, k, a, d2) = (10.0, 0.05, 0.3, 2.0, 1.0, -0.2);
    let am = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -wn * wn, -2.0 * zeta * wn, 0.0, 0.0, 0.0, -a]);
    let bm = DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 1.0]);
    let cm = DMatrix::from_row_slice(2, 3, &[wn * wn, 0.0, 0.0, 0.0, 0.0, k]);
    let dm = DMatrix::from_row_slice(2, 1, &[d1, d2]);
    let g = StateSpace::new(am, bm, cm, dm).unwrap();
    let resp = |w: f64| {
        let s = C64::new(0.0, w);
        let g1 = C64::new(wn * wn, 0.0) / (s * s + s * (2.0 * zeta * wn) + wn * wn) + d1;
        let g2 = C64::new(k, 0.0) / (s + a) + d2;
        (g1, g2)
    };
    let sigma = |w: f64| {
        let (g1, g2) = resp(w);
        (g1.norm_sqr() + g2.norm_sqr()).sqrt()
    };
    let (peak, w_peak) = peak_search(&sigma);
    // the peak is not at a test frequency: the pole magnitude ωn is below it
    assert!(peak > sigma(wn) * (1.0 + 1e-4), "peak {peak} vs σ(ωn) {}", sigma(wn));
    let (norm, w) = g.hinf_norm(1e-10).unwrap();
    assert!((norm - peak).abs() <= 1e-8 * peak, "hinf_norm {norm} vs frequency search {peak}");
    assert!((w - w_peak).abs() <= 1e-3 * w_peak, "peak frequency {w} vs {w_peak}");
    // the SISO part G₁ alone (square D = d₁ ≠ 0)
    let (peak1, w_peak1) = peak_search(&|w: f64| resp(w).0.norm());
    let (norm1, w1) = g.siso(0, 0).unwrap().hinf_norm(1e-10).unwrap();
    assert!((norm1 - peak1).abs() <= 1e-8 * peak1, "G₁: hinf_norm {norm1} vs frequency search {peak1}");
    assert!((w1 - w_peak1).abs() <= 1e-3 * w_peak1, "G₁: peak frequency {w1} vs {w_peak1}");
}

/// The H∞ norm of a two-state 2×2 system with a resonance (poles −0.955 ±
/// 6.909j) whose σ̄(D) = 0.280 exceeds σ̄(G) at ω = 0 and at |Re p| = 0.955 rad/s
/// (0.212, 0.213), against an independent peak search: G(jω) = C adj(jωI − A) B
/// / det(jωI − A) + D written out for 2 × 2, and σ̄ of a 2 × 2 matrix M from
/// σ̄² = (‖M‖F² + √(‖M‖F⁴ − 4|det M|²))/2 (the larger root of the characteristic
/// polynomial of MᴴM). The documented lower bound starts from the pole
/// magnitude |p| = 6.97 rad/s, near the peak at 7.08 rad/s; started from σ̄(D)
/// instead, the Hamiltonian at γ = (1 + 2 tol)·σ̄(D) has R = DᵀD − γ²I within
/// 1e-10 of singular, its entries reach 1e10 and, in this generic (dense)
/// system, its eigenvalues near the crossings come out real: the iteration
/// ends at σ̄(D), far from the norm, at tol = 1e-10. (The matrices are a random
/// system rounded to two decimals; structured ones — diagonal channels under
/// rotations and a state transform — kept their crossings in a trial of 400.)
/// Catches: the test frequency of a complex pole taken as |Re p| instead of |p|.
#[test]
fn hinf_norm_of_a_resonance_under_a_larger_feedthrough_matches_a_frequency_search() {
    let (a, b, c, d) = ([-2.18, 5.84, -8.43, 0.27], [-0.02, -0.61, -0.31, -0.47], [-0.66, -0.74, 0.26, -0.88], [-0.09, 0.23, 0.2, 0.15]);
    let m = |v: &[f64; 4]| DMatrix::from_row_slice(2, 2, v);
    let g = StateSpace::new(m(&a), m(&b), m(&c), m(&d)).unwrap();
    // row-major 2 × 2 complex products, written out
    let mul = |x: [C64; 4], y: [C64; 4]| [x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2], x[2] * y[1] + x[3] * y[3]];
    let cx = |v: [f64; 4]| v.map(|r| C64::new(r, 0.0));
    let resp = |w: f64| {
        let s = C64::new(0.0, w);
        // (sI − A)⁻¹ = adj/det, adj [p q; r t] = [t −q; −r p]
        let (p, q, r, t) = (s - a[0], C64::new(-a[1], 0.0), C64::new(-a[2], 0.0), s - a[3]);
        let det = p * t - q * r;
        let inv = [t / det, -q / det, -r / det, p / det];
        let g = mul(mul(cx(c), inv), cx(b));
        [g[0] + d[0], g[1] + d[1], g[2] + d[2], g[3] + d[3]]
    };
    let sigma = |w: f64| {
        let x = resp(w);
        let f2: f64 = x.iter().map(|v| v.norm_sqr()).sum();
        let dt = (x[0] * x[3] - x[1] * x[2]).norm_sqr();
        ((f2 + (f2 * f2 - 4.0 * dt).max(0.0).sqrt()) / 2.0).sqrt()
    };
    let sigma_d = {
        let f2: f64 = d.iter().map(|v| v * v).sum();
        let dt = (d[0] * d[3] - d[1] * d[2]).powi(2);
        ((f2 + (f2 * f2 - 4.0 * dt).sqrt()) / 2.0).sqrt()
    };
    let re_p = -(a[0] + a[3]) / 2.0; // −Re p of the complex pair (trace/2)
    assert!(sigma_d > sigma(0.0) && sigma_d > sigma(re_p), "σ̄(D) {sigma_d}, σ̄(0) {}, σ̄(|Re p|) {}", sigma(0.0), sigma(re_p));
    let (peak, w_peak) = peak_search(&sigma);
    for tol in [1e-3, 1e-6, 1e-10] {
        let (norm, w) = g.hinf_norm(tol).unwrap();
        // the documented band [‖G‖∞/(1 + 2 tol), ‖G‖∞], with rounding
        assert!(norm <= peak * (1.0 + 1e-9) && norm * (1.0 + 2.0 * tol) >= peak * (1.0 - 1e-9), "tol {tol}: {norm} at {w} vs {peak}");
        assert!((w - w_peak).abs() <= 0.05 * w_peak, "tol {tol}: peak frequency {w} vs {w_peak}");
    }
}

/// The maximum of `f` over ω ∈ [0.01, 1000] rad/s and where it is: a dense
/// logarithmic grid, then golden-section refinement around its best point.
fn peak_search(f: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let sigma = f;
    // dense logarithmic grid, then golden-section refinement around the best point
    let n = 20_000;
    let grid: Vec<f64> = (0..=n).map(|i| 10f64.powf(-2.0 + 5.0 * i as f64 / n as f64)).collect();
    let i = (0..=n).max_by(|&x, &y| sigma(grid[x]).total_cmp(&sigma(grid[y]))).unwrap();
    let (mut lo, mut hi) = (grid[i.saturating_sub(1)], grid[(i + 1).min(n)]);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (x1, x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if sigma(x1) > sigma(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let w_peak = 0.5 * (lo + hi);
    (sigma(w_peak), w_peak)
}
