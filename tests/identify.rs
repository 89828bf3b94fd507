//! Integration tests of the identification (issue 4): recovery of known
//! parameters from the virtual rig, confidence intervals, friction, CSV errors.

use testlung::identify::protocol::IdentificationExperiment;
use testlung::identify::{identify, FitOptions, FreeSet, IdentifyError, ModelConstants, ModelParams, Recording, Window};
use testlung::params::{PlantParams, RigParams};

/// The rig with the identification aids on, no friction, no noise, no delay.
fn ideal_rig(plant: PlantParams) -> RigParams {
    RigParams {
        plant,
        virtual_enabled: true,
        friction: 0.0,
        noise_h: 0.0,
        noise_flow: 0.0,
        noise_p: 0.0,
        delay_steps: 0,
        ..RigParams::default()
    }
}

/// "True" parameters deliberately different from the paper's (and from the
/// default initial guess).
fn truth() -> PlantParams {
    PlantParams { mass: 1.20, damping: 65.0, stiffness: 210.0, ..PlantParams::default() }
}

fn far_guess() -> ModelParams {
    ModelParams { mass: 0.7, damping: 110.0, stiffness: 120.0, friction: 0.0, offset: 0.0 }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn noise_free_data_recover_m_d_k_to_0_1_percent() {
    let rig = ideal_rig(truth());
    let exp = IdentificationExperiment { rig, ..Default::default() };
    let rec = exp.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let opts = FitOptions { initial: far_guess(), ..Default::default() };
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &opts).unwrap();
    let p = id.fit.params;
    let t = truth();
    assert!(rel(p.mass, t.mass) < 1e-3, "m = {}", p.mass);
    assert!(rel(p.damping, t.damping) < 1e-3, "d = {}", p.damping);
    assert!(rel(p.stiffness, t.stiffness) < 1e-3, "k = {}", p.stiffness);
    // a clean fit of an exact model: tiny errors
    assert!(id.fit.train.rmse < 1e-7, "train rmse {}", id.fit.train.rmse);
    assert!(id.validation.unwrap().stats.rmse < 1e-6);
    assert!(id.fit.iterations >= 1);
}

#[test]
fn noisy_height_recovers_to_2_percent_and_intervals_contain_the_truth() {
    let mut rig = ideal_rig(truth());
    rig.noise_h = 0.1e-3;
    rig.seed = 7;
    let exp = IdentificationExperiment { rig, ..Default::default() };
    let rec = exp.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let opts = FitOptions { initial: far_guess(), ..Default::default() };
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &opts).unwrap();
    let t = truth();
    let true_vals = [t.mass, t.damping, t.stiffness];
    for (e, tv) in id.fit.estimates.iter().zip(true_vals) {
        assert!(rel(e.value, tv) < 0.02, "{} = {} vs {tv}", e.name, e.value);
        assert!(e.ci95.0 <= tv && tv <= e.ci95.1, "{}: 95 % interval {:?} misses {tv}", e.name, e.ci95);
        assert!(e.std_error > 0.0 && e.std_error < 0.01 * tv);
    }
    // residuals are the white sensor noise: RMSE ≈ 0.1 mm, no autocorrelation
    assert!((id.fit.train.rmse - 0.1e-3).abs() < 0.01e-3, "rmse {}", id.fit.train.rmse);
    assert!(id.fit.residual_rho1.abs() < 0.05, "rho1 {}", id.fit.residual_rho1);
}

#[test]
fn intervals_cover_the_truth_over_several_seeds() {
    // Coverage over seeds: with white noise the nominal 95 % intervals must
    // hold the truth in (nearly) every run; a wrong covariance fails this.
    let t = truth();
    let true_vals = [t.mass, t.damping, t.stiffness];
    let mut hits = 0;
    let mut total = 0;
    for seed in 1..=8 {
        let mut rig = ideal_rig(t);
        rig.noise_h = 0.1e-3;
        rig.seed = seed;
        let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
        let c = ModelConstants::identification(&rig);
        let id = identify(&c, &rec.data, Some(&rec.train), None, &FitOptions::default()).unwrap();
        for (e, tv) in id.fit.estimates.iter().zip(true_vals) {
            total += 1;
            if e.ci95.0 <= tv && tv <= e.ci95.1 {
                hits += 1;
            }
        }
    }
    assert!(hits >= total - 3, "coverage {hits}/{total}");
}

#[test]
fn friction_in_the_rig_fits_and_the_friction_flag_lowers_validation_error() {
    let mut rig = ideal_rig(truth());
    rig.friction = 2.0;
    rig.noise_h = 0.02e-3;
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let lin = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &FitOptions::default()).unwrap();
    let v_lin = lin.validation.as_ref().unwrap().stats;
    assert!(v_lin.rmse.is_finite() && v_lin.rmse > 0.0);
    let opts = FitOptions { free: FreeSet { friction: true, offset: false }, ..Default::default() };
    let fr = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &opts).unwrap();
    let v_fr = fr.validation.as_ref().unwrap().stats;
    assert!(v_fr.rmse < v_lin.rmse, "with friction {} vs without {}", v_fr.rmse, v_lin.rmse);
    let fc = fr.fit.params.friction;
    assert!((fc - 2.0).abs() < 0.2, "F_c = {fc}");
    // unmodelled friction leaves correlated residuals
    assert!(lin.fit.residual_rho1 > 0.5);
}

/// The window-to-window check: with unmodelled friction (the linear model
/// on a 2 N rig) the validation window's own fit moves the estimates by
/// far more than the nominal intervals, and the report says so with the
/// differences; the numbers are those of a separate fit on that window
/// (an independent call with the validation window as training). With the
/// model exact and white noise the two windows agree within the intervals
/// and nothing is said.
#[test]
fn the_validation_windows_own_fit_measures_the_model_error() {
    let mut rig = ideal_rig(truth());
    rig.friction = 2.0;
    rig.noise_h = 0.02e-3;
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &FitOptions::default()).unwrap();
    let v = id.validation_fit.as_ref().expect("a validation window").as_ref().expect("the validation window fits");
    let alone = identify(&c, &rec.data, Some(&rec.validation), None, &FitOptions { initial: id.fit.params, ..Default::default() }).unwrap();
    assert!(alone.validation_fit.is_none());
    for (a, b) in v.estimates.iter().zip(&alone.fit.estimates) {
        assert!(rel(a.value, b.value) < 1e-9, "{}: {} vs alone {}", a.name, a.value, b.value);
    }
    let moved = id.fit.estimates.iter().zip(&v.estimates).any(|(t, w)| (w.value - t.value).abs() > 3.0 * t.std_error.hypot(w.std_error));
    assert!(moved, "friction should move the estimates between windows beyond the nominal intervals");
    let w = id.assessment.warnings.iter().find(|w| w.starts_with("the validation window alone gives")).expect("the spread warning");
    assert!(w.contains(&format!("damping {}", &format!("{:.4}", v.params.damping)[..3])), "{w}");
    assert!(w.contains("take the differences between the windows as the uncertainty"), "{w}");
    // exact model, white noise: the windows agree, no warning (seeds 1 … 8)
    for seed in 1..=8 {
        let mut clean = ideal_rig(truth());
        clean.noise_h = 0.1e-3;
        clean.seed = seed;
        let rec = IdentificationExperiment { rig: clean, ..Default::default() }.run().unwrap();
        let c = ModelConstants::identification(&clean);
        let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &FitOptions { initial: far_guess(), ..Default::default() }).unwrap();
        assert!(matches!(id.validation_fit, Some(Ok(_))));
        assert!(!id.assessment.warnings.iter().any(|w| w.contains("validation window alone")), "seed {seed}: {:?}", id.assessment.warnings);
    }
}

#[test]
fn offset_flag_fits_an_offset_force() {
    let rig = ideal_rig(truth());
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    // the model believes in a 0.5 N weaker virtual force than the rig applies
    let mut c = ModelConstants::identification(&rig);
    c.virtual_force -= 0.5;
    let opts = FitOptions { free: FreeSet { offset: true, friction: false }, ..Default::default() };
    let id = identify(&c, &rec.data, Some(&rec.train), None, &opts).unwrap();
    let p = id.fit.params;
    assert!((p.offset + 0.5).abs() < 1e-3, "offset {}", p.offset);
    assert!(rel(p.mass, truth().mass) < 1e-3);
}

fn csv_err(text: &str) -> IdentifyError {
    let c = ModelConstants::identification(&RigParams::default());
    match Recording::read_csv(text.as_bytes()) {
        Err(e) => e,
        Ok(rec) => match identify(&c, &rec, None, None, &FitOptions::default()) {
            Err(e) => e,
            Ok(_) => panic!("no error for {text:?}"),
        },
    }
}

#[test]
fn bad_csv_cases_give_clear_errors_with_line_numbers() {
    let e = csv_err("t,h\n0,1\n");
    assert!(matches!(&e, IdentifyError::Csv { line: 1, msg } if msg.contains("p_bel")), "{e}");
    let e = csv_err("t,p_bel,h\n0,6,1\n0.001,NaN,1\n");
    assert!(matches!(&e, IdentifyError::Csv { line: 3, msg } if msg.contains("p_bel")), "{e}");
    let e = csv_err("t,p_bel,h\n0,6,1\n0.001,6,x\n");
    assert!(matches!(&e, IdentifyError::Csv { line: 3, msg } if msg.contains("not a number")), "{e}");
    let e = csv_err("t,p_bel,h\n0,6,1\n0.002,6,1\n0.001,6,1\n");
    assert!(matches!(&e, IdentifyError::Csv { line: 4, msg } if msg.contains("not increasing")), "{e}");
    let e = csv_err("t,p_bel,h\n0,6,1\n0.001,6,1\n0.002,6,1\n");
    assert!(matches!(&e, IdentifyError::TooShort(_)), "{e}");
    assert!(e.to_string().contains("3 parameters"), "{e}");
    let e = csv_err("t,p_bel,h\n");
    assert!(matches!(&e, IdentifyError::Data(_)), "{e}");
    let e = csv_err("t,p_bel,h\n0,6,1\n0.001,6\n");
    assert!(matches!(&e, IdentifyError::Csv { line: 3, .. }), "{e}");

    // a window outside the data
    let rec = Recording::read_csv("t,p_bel,h\n0,6,1\n1,6,1\n2,6,1\n".as_bytes()).unwrap();
    let c = ModelConstants::identification(&RigParams::default());
    let w = Window::new(0.0, 5.0);
    let e = identify(&c, &rec, Some(&w), None, &FitOptions::default()).unwrap_err();
    assert!(matches!(&e, IdentifyError::BadWindow(m) if m.contains("outside")), "{e}");
    assert!(Window::parse("3:1").is_err());
    assert!(Window::parse("abc").is_err());
    assert_eq!(Window::parse("0:50").unwrap(), Window::new(0.0, 50.0));
}

#[test]
fn csv_round_trip_and_resampling() {
    let rig = ideal_rig(truth());
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    let mut buf = Vec::new();
    rec.data.write_csv(&mut buf).unwrap();
    let back = Recording::read_csv(buf.as_slice()).unwrap();
    assert_eq!(back.len(), rec.data.len());
    for i in (0..back.len()).step_by(997) {
        assert!((back.h[i] - rec.data.h[i]).abs() < 1e-12);
        assert!((back.p_bel[i] - rec.data.p_bel[i]).abs() < 1e-9);
    }
    // decimated to 200 Hz: still identifies; the zero-order hold of the 5 ms pressure
    // samples misrepresents the 0.15 s ramps slightly, so k to 1 %, d to 3 %
    let idx: Vec<usize> = (0..rec.data.len()).step_by(5).collect();
    let dec = Recording {
        t: idx.iter().map(|&i| rec.data.t[i]).collect(),
        p_bel: idx.iter().map(|&i| rec.data.p_bel[i]).collect(),
        h: idx.iter().map(|&i| rec.data.h[i]).collect(),
        u: None,
    };
    let c = ModelConstants::identification(&rig);
    let id = identify(&c, &dec, Some(&rec.train), None, &FitOptions::default()).unwrap();
    assert!((id.fit.ts - 5e-3).abs() < 1e-9);
    assert!(rel(id.fit.params.stiffness, truth().stiffness) < 0.01, "{:?}", id.fit.params);
    assert!(rel(id.fit.params.damping, truth().damping) < 0.03, "{:?}", id.fit.params);
}

#[test]
fn a_fit_that_cannot_converge_is_an_error() {
    // constant pressure at the lower stop: nothing moves, the dynamics are not excited
    let n = 2000;
    let rec = Recording {
        t: (0..n).map(|i| i as f64 * 1e-3).collect(),
        p_bel: vec![0.0; n],
        h: vec![0.0; n],
        u: None,
    };
    let c = ModelConstants::identification(&RigParams::default());
    let r = identify(&c, &rec, None, None, &FitOptions { patience: 5, ..Default::default() });
    assert!(r.is_err(), "{r:?}");
}

#[test]
fn running_out_of_patience_is_reported_as_not_converged() {
    let rig = ideal_rig(truth());
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let opts = FitOptions { initial: far_guess(), patience: 1, ..Default::default() };
    match identify(&c, &rec.data, Some(&rec.train), None, &opts) {
        Err(IdentifyError::NotConverged { termination, .. }) => assert!(termination.contains("LostPatience"), "{termination}"),
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

/// The physical region of the fit (m > 0, d ≥ 0, k + k_vt > 0) applies to
/// the initial guess too: a guess exactly on the stiffness boundary
/// k = −k_vt is refused before the fit with the rule and the numbers; a
/// guess on the damping boundary d = 0 is inside the region and fits.
#[test]
fn an_initial_guess_on_the_boundary_of_the_physical_region() {
    let rig = ideal_rig(truth());
    let exp = IdentificationExperiment { rig, ..Default::default() };
    let rec = exp.run().unwrap();
    let c = ModelConstants::identification(&rig);
    assert!(c.k_extra() != 0.0, "the protocol's virtual spring");
    let on_k = ModelParams { stiffness: -c.k_extra(), ..far_guess() };
    let opts = FitOptions { initial: on_k, ..Default::default() };
    match identify(&c, &rec.data, Some(&rec.train), None, &opts) {
        Err(IdentifyError::Options(msg)) => assert!(msg.contains("k + k_vt > 0") && msg.contains("initial guess"), "{msg}"),
        other => panic!("a guess on k = −k_vt must be refused, got {:?}", other.map(|i| i.fit.params)),
    }
    // the mass boundary m = 0 (and beyond) is outside the region: refused
    // before the fit, as a non-finite guess is
    for (what, guess) in [
        ("m = 0", ModelParams { mass: 0.0, ..far_guess() }),
        ("m < 0", ModelParams { mass: -0.5, ..far_guess() }),
        ("d = NaN", ModelParams { damping: f64::NAN, ..far_guess() }),
    ] {
        let opts = FitOptions { initial: guess, ..Default::default() };
        match identify(&c, &rec.data, Some(&rec.train), None, &opts) {
            Err(IdentifyError::Options(msg)) => assert!(msg.contains("initial guess"), "{what}: {msg}"),
            other => panic!("a guess with {what} must be refused, got {:?}", other.map(|i| i.fit.params)),
        }
    }
    let on_d = ModelParams { damping: 0.0, ..far_guess() };
    let opts = FitOptions { initial: on_d, ..Default::default() };
    let id = identify(&c, &rec.data, Some(&rec.train), None, &opts).unwrap();
    assert!(rel(id.fit.params.damping, truth().damping) < 1e-3, "d = {}", id.fit.params.damping);
    // the region is on the net spring k + k_vt, not on k: a negative
    // mechanical k that the virtual spring outweighs is inside it and fits
    let below_zero = ModelParams { stiffness: -0.5 * c.k_extra(), ..far_guess() };
    let opts = FitOptions { initial: below_zero, ..Default::default() };
    let id = identify(&c, &rec.data, Some(&rec.train), None, &opts).unwrap();
    assert!(rel(id.fit.params.stiffness, truth().stiffness) < 1e-3, "k = {}", id.fit.params.stiffness);
}

/// The recording is the documented protocol (docs/design.md, identification):
/// 1 s at PEEP, the 13 training breaths at 16/min (10, 12, …, 22, …, 10 hPa),
/// then the 12 validation breaths (11, 13, …, 21, 21, …, 11 hPa) with no
/// lead-in, each level held in its breath. On the noise-free rig the
/// recorded bellow pressure is the applied one, so each breath's maximum
/// is its level. Catches a validation profile played from the wrong time.
#[test]
fn the_recording_plays_the_documented_training_and_validation_breaths() {
    let rig = ideal_rig(truth());
    let exp = IdentificationExperiment { rig, ..Default::default() };
    let rec = exp.run().unwrap();
    let period = 60.0 / 16.0;
    let t_train = 1.0 + 13.0 * period;
    let training: Vec<f64> = [10, 12, 14, 16, 18, 20, 22, 20, 18, 16, 14, 12, 10].iter().map(|&p| p as f64).collect();
    let validation: Vec<f64> = [11, 13, 15, 17, 19, 21, 21, 19, 17, 15, 13, 11].iter().map(|&p| p as f64).collect();
    let peak_hpa = |t0: f64, t1: f64| {
        rec.data.t.iter().zip(&rec.data.p_bel).filter(|(t, _)| **t >= t0 && **t < t1).map(|(_, p)| p / 100.0).fold(f64::NEG_INFINITY, f64::max)
    };
    for (i, &level) in training.iter().enumerate() {
        let t0 = 1.0 + i as f64 * period;
        assert!((peak_hpa(t0, t0 + period) - level).abs() < 1e-9, "training breath {i}: {} hPa, want {level}", peak_hpa(t0, t0 + period));
    }
    for (i, &level) in validation.iter().enumerate() {
        let t0 = t_train + i as f64 * period;
        assert!((peak_hpa(t0, t0 + period) - level).abs() < 1e-9, "validation breath {i}: {} hPa, want {level}", peak_hpa(t0, t0 + period));
    }
    let end = *rec.data.t.last().unwrap();
    assert!((end - (t_train + 12.0 * period)).abs() < 1e-9, "the recording ends at {end} s");
}

/// The validation window needs two samples, the fewest a simulated
/// trajectory can be scored on: a window holding exactly two is used (its
/// simulation has two points), one holding a single sample is refused
/// before the fit, naming the count.
#[test]
fn a_validation_window_of_two_samples_is_the_shortest_accepted() {
    let rig = ideal_rig(truth());
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let ts = rec.data.t[1] - rec.data.t[0];
    let t0 = rec.data.t[rec.data.t.len() - 10];
    let two = Window::new(t0 - 0.25 * ts, t0 + 1.25 * ts);
    let one = Window::new(t0 - 0.25 * ts, t0 + 0.25 * ts);
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&two), &FitOptions::default()).unwrap();
    assert_eq!(id.validation.map(|v| v.t.len()), Some(2));
    match identify(&c, &rec.data, Some(&rec.train), Some(&one), &FitOptions::default()) {
        Err(IdentifyError::TooShort(m)) => assert!(m.contains("validation window has 1 sample"), "{m}"),
        other => panic!("{:?}", other.map(|i| i.validation.map(|v| v.t.len()))),
    }
}
