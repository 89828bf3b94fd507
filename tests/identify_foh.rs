//! The identification on a recording whose pressure varies within each
//! sample, as a physical bellow's does (issue 13, item 3).
//!
//! The recording is made here by an independent simulator, not by the fit
//! model: classical RK4 with 20 substeps per sample of the continuous
//! system (SI, virtual terms of (5) on, no duty, no friction, no noise)
//!
//!   m ḧ + d ḣ + (k + k_vt) h = A·p(t) − m g − F_vt + k_vt h_vt,
//!   ṗ = (c(t) − p)/τ,  τ = 15 ms,
//!
//! with a command c(t) stepping between pressure levels at sample instants:
//! the pressure is a first-order response within every sample, never
//! constant over one. Sampled at 1 kHz for 52 s. Read as a ramp between
//! samples (first-order hold) the fit recovers m, d, k to ≤ 1e-4
//! relative; read as held (zero-order hold, the virtual rig's convention)
//! the estimates are biased by an order of magnitude more.

use testlung::identify::{fit, FitOptions, Hold, ModelConstants, ModelParams, Prepared, Recording};
use testlung::params::RigParams;

const TRUE: (f64, f64, f64) = (0.95, 81.0, 157.0);
const TAU: f64 = 0.015;
const TS: f64 = 1e-3;

fn recording() -> Recording {
    let c = ModelConstants::identification(&RigParams::default());
    let (m, d, k) = TRUE;
    let k_eff = k + c.k_extra();
    let f_const = -m * c.gravity + c.f_virtual();
    // command levels (Pa), each held 0.8 s, inside the stroke at equilibrium
    let levels = [700.0, 1500.0, 1000.0, 1900.0, 800.0, 1300.0, 1700.0, 1100.0];
    let command = |i: usize| levels[(i / 800) % levels.len()];
    let rhs = |x: [f64; 3], cmd: f64| [x[1], (c.area * x[2] + f_const - d * x[1] - k_eff * x[0]) / m, (cmd - x[2]) / TAU];
    let n = 52_000;
    let p0 = command(0);
    let mut x = [(c.area * p0 + f_const) / k_eff, 0.0, p0];
    let mut rec = Recording { t: Vec::with_capacity(n), p_bel: Vec::with_capacity(n), h: Vec::with_capacity(n), u: None };
    let sub = 20;
    let dt = TS / sub as f64;
    for i in 0..n {
        rec.t.push(i as f64 * TS);
        rec.p_bel.push(x[2]);
        rec.h.push(x[0]);
        let cmd = command(i);
        for _ in 0..sub {
            let add = |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
            let k1 = rhs(x, cmd);
            let k2 = rhs(add(x, k1, 0.5 * dt), cmd);
            let k3 = rhs(add(x, k2, 0.5 * dt), cmd);
            let k4 = rhs(add(x, k3, dt), cmd);
            for j in 0..3 {
                x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
    }
    rec
}

fn estimate(hold: Hold) -> (ModelParams, f64) {
    let c = ModelConstants::identification(&RigParams::default());
    let rec = recording();
    assert!(rec.h.iter().all(|&h| h > 1e-3 && h < 31e-3), "the plate stays off the stops");
    let prep = Prepared::with_hold(&c, &rec, None, hold).unwrap();
    let opts = FitOptions {
        initial: ModelParams { mass: 0.8, damping: 70.0, stiffness: 180.0, friction: 0.0, offset: 0.0 },
        hold,
        ..FitOptions::default()
    };
    let r = fit(&c, &prep, &opts).unwrap();
    assert_eq!(r.hold, hold);
    (r.params, r.train.rmse)
}

fn rel(p: &ModelParams) -> [f64; 3] {
    [p.mass / TRUE.0 - 1.0, p.damping / TRUE.1 - 1.0, p.stiffness / TRUE.2 - 1.0]
}

#[test]
fn first_order_hold_recovers_m_d_k_from_a_pressure_varying_within_the_sample() {
    let (foh, rmse_foh) = estimate(Hold::Foh);
    let (zoh, rmse_zoh) = estimate(Hold::Zoh);
    let (ef, ez) = (rel(&foh), rel(&zoh));
    println!("FOH: m {:+.2e} d {:+.2e} k {:+.2e} rel, RMSE {:.2e} mm", ef[0], ef[1], ef[2], rmse_foh * 1e3);
    println!("ZOH: m {:+.2e} d {:+.2e} k {:+.2e} rel, RMSE {:.2e} mm", ez[0], ez[1], ez[2], rmse_zoh * 1e3);
    for e in ef {
        assert!(e.abs() <= 1e-4, "FOH estimate off by {e:e} (m, d, k: {ef:?})");
    }
    // the held reading is biased: at least one estimate off by > 1e-3
    assert!(ez.iter().any(|e| e.abs() > 1e-3), "ZOH unexpectedly unbiased: {ez:?}");
    assert!(rmse_foh < 0.1 * rmse_zoh, "FOH RMSE {rmse_foh} vs ZOH {rmse_zoh}");
}

/// The user's obvious spelling of "to the end": `26:52` on data sampled at
/// 1 kHz up to 51.999 s. The validation window then holds every sample
/// from 26 s on.
#[test]
fn a_window_may_end_where_the_last_sample_interval_ends() {
    use testlung::identify::{identify, Window};
    let c = ModelConstants::identification(&RigParams::default());
    let rec = recording();
    assert!((rec.t[rec.len() - 1] - 51.999).abs() < 1e-9);
    let opts = FitOptions { hold: Hold::Foh, ..FitOptions::default() };
    let id = identify(&c, &rec, Some(&Window::new(0.0, 26.0)), Some(&Window::new(26.0, 52.0)), &opts).unwrap();
    let v = id.validation.unwrap();
    assert_eq!(v.stats.n, 26_000);
    assert_eq!(v.t[v.t.len() - 1], rec.t[rec.len() - 1]);
    // one more sample interval (plus the 0.5 ms tolerance) is outside
    let e = identify(&c, &rec, Some(&Window::new(0.0, 26.0)), Some(&Window::new(26.0, 52.002)), &opts).unwrap_err();
    assert!(e.to_string().contains("outside the data, which cover 0 … 52 s"), "{e}");
}

/// The first-order hold with the stick–slip friction model: as F_c → 0 the
/// simulated height of the friction branch (every sample through the
/// stick–slip rule plus the pressure ramp) stays with the frictionless
/// branch's over 52 s on a plate that moves throughout. Not exactly: the
/// rule ends a step whose velocity changes sign at v = 0 (the plate stops,
/// the next step decides whether it breaks away), an O(v·Ts) error per
/// reversal that does not vanish with F_c (3.3 µm at most here); the bound
/// is 10 µm, 0.04 % of the 23 mm the plate travels. With F_c = 2 N
/// the trace differs visibly (the friction acts).
#[test]
fn foh_with_vanishing_friction_tends_to_the_frictionless_trace() {
    let c = ModelConstants::identification(&RigParams::default());
    let rec = recording();
    let prep = Prepared::with_hold(&c, &rec, None, Hold::Foh).unwrap();
    let p = |friction: f64| ModelParams { mass: TRUE.0, damping: TRUE.1, stiffness: TRUE.2, friction, offset: 0.0 };
    let free = prep.simulate(&c, &p(0.0));
    let tiny = prep.simulate(&c, &p(1e-9));
    let worst = free.iter().zip(&tiny).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
    assert!(worst < 1e-5, "F_c = 1e-9 N moves the trace by {worst} m");
    let (lo, hi) = rec.h.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi - lo > 20e-3, "the plate travels {} mm", (hi - lo) * 1e3);
    // and the frictionless FOH trace is the recording's (noise-free, same model)
    let fit_err = free.iter().zip(&rec.h).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
    assert!(fit_err < 1e-6, "{fit_err}");
    let stuck = prep.simulate(&c, &p(2.0));
    let d = stuck.iter().zip(&free).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
    assert!(d > 1e-5, "2 N of friction changes nothing: {d}");
}
