//! Issue 15, item 3: `identify` says when the data cannot support the fit.
//! Each test reproduces a defect of the code before `identify::checks`:
//! pure noise fitted "Converged", a 1e300 hPa sample and an isolated spike
//! accepted, nonsense estimates reported only through a params file, CIs
//! presented as reliable whatever the residuals.

use testlung::identify::checks::{assess, MAX_INFORMATION_COND};
use testlung::identify::protocol::IdentificationExperiment;
use testlung::identify::{identify, FitOptions, FreeSet, IdentifyError, ModelConstants, Recording};
use testlung::params::RigParams;

/// A seeded uniform → Box–Muller normal generator (independent of the core's noise).
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    let mut u = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n).map(|_| (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()).collect()
}

fn noise_recording(seed: u64) -> Recording {
    let n = 20_000;
    let p = normals(2 * seed, n);
    let h = normals(2 * seed + 1, n);
    Recording {
        t: (0..n).map(|i| i as f64 * 1e-3).collect(),
        p_bel: p.iter().map(|x| 100.0 * x).collect(),     // 1 hPa
        h: h.iter().map(|x| 16e-3 + 1e-3 * x).collect(),  // 16 ± 1 mm
        u: None,
    }
}

#[test]
fn pure_noise_with_friction_and_offset_is_a_failed_fit() {
    let c = ModelConstants::identification(&RigParams::default());
    let opts = FitOptions { free: FreeSet { friction: true, offset: true }, ..Default::default() };
    let w = testlung::identify::Window::new(0.0, 10.0);
    let mut assessed = 0;
    for seed in 1..=6 {
        match identify(&c, &noise_recording(seed), Some(&w), None, &opts) {
            // refused outright: fine
            Err(IdentifyError::NotIdentifiable(_) | IdentifyError::NotConverged { .. }) => {}
            Err(e) => panic!("seed {seed}: {e}"),
            // LM "converged" on noise: the assessment must call the fit failed
            Ok(id) => {
                assessed += 1;
                assert!(!id.assessment.ok(), "seed {seed}: pure noise fitted: {:?}", id.fit.estimates);
                let all = id.assessment.failures.join("\n");
                assert!(all.contains("variance"), "{all}");
                assert!(id.assessment.r_squared < 0.1, "{}", id.assessment.r_squared);
            }
        }
    }
    assert!(assessed >= 1, "no seed reached the assessment");
}

#[test]
fn a_good_fit_stands_and_flags_correlated_residuals() {
    let rig = RigParams::default(); // 2 N friction: the linear fit's residuals are far from white
    let rec = IdentificationExperiment { rig: RigParams { virtual_enabled: true, ..rig }, ..Default::default() }.run().unwrap();
    let c = ModelConstants::identification(&rig);
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &FitOptions::default()).unwrap();
    assert!(id.assessment.ok(), "{:?}", id.assessment.failures);
    assert!(id.fit.information_cond < MAX_INFORMATION_COND && id.fit.information_cond >= 1.0);
    assert!(id.fit.residual_rho1 > 0.9, "{}", id.fit.residual_rho1);
    assert!(!id.assessment.ci_reliable);
    assert!(id.assessment.warnings.iter().any(|w| w.contains("unreliable") && w.contains("ρ₁")), "{:?}", id.assessment.warnings);
    // the same fit with its estimate replaced by nonsense fails about the estimate, naming the key's range
    let mut bad = id.fit.clone();
    bad.estimates[0].value = 2e-8;
    bad.estimates[2].value = -5.0;
    let a = assess(&bad, &id.train);
    let all = a.failures.join("\n");
    assert!(all.contains("mass = 2e-8 kg is outside the physical range 0.01 … 100 kg (of plant.mass)"), "{all}");
    assert!(all.contains("stiffness = -5 N/m is outside the physical range 0 … 100000 N/m (of plant.stiffness)"), "{all}");
    // an estimate is printed to six significant digits, not in its 17-digit round-trip form
    bad.estimates[0].value = 8.36828629228867e-8;
    let a = assess(&bad, &id.train);
    assert!(a.failures.iter().any(|f| f.contains("mass = 8.36829e-8 kg is outside")), "{:?}", a.failures);
    assert!(!all.contains("params.toml"), "{all}");
    // the range is closed: estimates exactly on its bounds (mass 100 kg,
    // stiffness 0 N/m, the documented range of the keys) are inside
    let mut edge = id.fit.clone();
    edge.estimates[0].value = 100.0;
    edge.estimates[2].value = 0.0;
    let a = assess(&edge, &id.train);
    assert!(!a.failures.iter().any(|f| f.contains("physical range")), "{:?}", a.failures);
    // and just beyond them outside
    edge.estimates[0].value = 100.0 * (1.0 + 1e-12);
    edge.estimates[2].value = -1e-12;
    let all = assess(&edge, &id.train).failures.join("\n");
    assert!(all.contains("mass") && all.contains("stiffness") && all.contains("physical range"), "{all}");
    // the same fit with an information matrix that does not separate the
    // parameters (its correlation-form condition at the limit, beyond it,
    // or undefined) fails saying so; just below the limit it stands
    for (cond, fails) in [(MAX_INFORMATION_COND * (1.0 - 1e-12), false), (MAX_INFORMATION_COND, true), (1e12, true), (f64::INFINITY, true), (f64::NAN, true)] {
        let mut c = id.fit.clone();
        c.information_cond = cond;
        let a = assess(&c, &id.train);
        assert_eq!(a.failures.iter().any(|f| f.contains("do not excite the parameters separately")), fails, "cond {cond}: {:?}", a.failures);
        assert_eq!(a.ok(), !fails, "cond {cond}");
    }
    // the module doc's whiteness rule: residuals whose lag-1 autocorrelation
    // lies inside the 99.7 % band of white noise, |ρ₁| ≤ 3/√N, leave the
    // nominal intervals reliable and warn about nothing; just outside the
    // band (either sign) they are flagged unreliable with a warning
    let band = 3.0 / (id.fit.n as f64).sqrt();
    for (rho1, reliable) in [(0.0, true), (0.999 * band, true), (-0.999 * band, true), (1.001 * band, false), (-1.001 * band, false)] {
        let mut w = id.fit.clone();
        w.residual_rho1 = rho1;
        let a = assess(&w, &id.train);
        assert_eq!(a.ci_reliable, reliable, "ρ₁ = {rho1}, band {band}");
        assert_eq!(a.warnings.iter().any(|s| s.contains("unreliable")), !reliable, "ρ₁ = {rho1}: {:?}", a.warnings);
        assert!(a.ok(), "ρ₁ = {rho1}: {:?}", a.failures);
    }
}

fn experiment_data() -> (ModelConstants, Recording) {
    let rig = RigParams { virtual_enabled: true, ..RigParams::default() };
    let rec = IdentificationExperiment { rig, ..Default::default() }.run().unwrap();
    (ModelConstants::identification(&rig), rec.data)
}

#[test]
fn one_absurd_sample_is_refused_with_its_line() {
    let (c, mut rec) = experiment_data();
    rec.p_bel[1234] = 1e302; // 1e300 hPa
    match identify(&c, &rec, None, None, &FitOptions::default()) {
        Err(IdentifyError::Csv { line, msg }) => {
            assert_eq!(line, 1236);
            assert!(msg.contains("p_bel") && msg.contains("plausible range -200 … 200 hPa"), "{msg}");
        }
        other => panic!("{:?}", other.map(|i| i.fit.estimates)),
    }
    let (_, mut rec) = experiment_data();
    rec.h[4000] = 0.5; // 500 mm, beyond the stroke
    let e = identify(&c, &rec, None, None, &FitOptions::default()).unwrap_err();
    assert!(e.to_string().contains("line 4002") && e.to_string().contains("-2 … 35 mm"), "{e}");
}

#[test]
fn an_isolated_spike_is_refused_as_an_outlier() {
    let (c, mut rec) = experiment_data();
    // a 60 hPa spike in one sample, inside the plausible range
    let i = rec.p_bel.len() / 3;
    rec.p_bel[i] += 6000.0;
    let e = identify(&c, &rec, None, None, &FitOptions::default()).unwrap_err();
    let s = e.to_string();
    assert!(s.contains(&format!("line {}", i + 2)) && s.contains("outlier") && s.contains("p_bel"), "{s}");
    // the unmodified protocol (with its pressure steps) has none
    let (_, rec) = experiment_data();
    testlung::identify::checks::inputs(&c, &rec).unwrap();
}
