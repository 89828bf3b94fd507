//! The learning across breaths `hinf-2dof-learn` (docs/control-learning.md):
//! the error falls over breaths on a periodic reference, a change of the
//! breathing rate forgets and stays bounded, the convergence check refuses a
//! gain beyond its own condition, and the learning is a feed-forward (the
//! feedback loop is the paper's).

use testlung::closed_loop::{build_controller, AnyController, ClosedLoop, ClosedLoopError};
use testlung::control::learning::{check, LearningError, MAX_PERIOD_STEPS};
use testlung::experiment;
use testlung::params::{ControllerKind, Params};
use testlung::units;

/// The lung-model experiment's rig and lung (default rig: 2 N stick-slip
/// friction, noise, offset, one step of delay) with one set-point, `kind`.
fn params(kind: ControllerKind) -> Params {
    let mut p = experiment::lung_model_params();
    p.control.kind = kind;
    p.reference.h_schedule = vec![(0.0, units::mm(16.6))];
    p
}

/// Per breath of the lung (N steps): RMS of the true plate flow against the
/// noise-free reference (the lung driven by the true airway pressure: the
/// loop's own reference, which sees the measured one, is not used), m³/s.
fn per_breath_true_rmse(cl: &mut ClosedLoop, breaths: usize, p_aw: &dyn Fn(usize) -> f64, clean: &mut testlung::lung::Lung) -> Vec<f64> {
    let n = cl.control().reference().learning_phase().map_or(4000, |(_, n)| n as usize);
    (0..breaths)
        .map(|b| {
            let s2: f64 = (0..n)
                .map(|i| {
                    let pa = p_aw(b * n + i);
                    let s = cl.step(pa);
                    let r = clean.step(s.p_aw).flow;
                    (s.flow - r).powi(2)
                })
                .sum();
            (s2 / n as f64).sqrt()
        })
        .collect()
}

fn clean_lung(p: &Params) -> testlung::lung::Lung {
    testlung::lung::Lung::new(p.lung, p.effort, p.sim.ts, p.sim.p_aw).unwrap()
}

/// The repeating error alone (the default rig's 2 N stick-slip friction and
/// one step of delay, no sensor noise or offset): the true-flow error per
/// breath falls to less than half of the first breath's by breath 15 and
/// stays there; without the layer (hinf-2dof) it does not fall.
#[test]
fn error_falls_over_breaths_without_noise() {
    let mut p = params(ControllerKind::Hinf2dofLearn);
    (p.rig.noise_h, p.rig.noise_flow, p.rig.noise_p, p.rig.flow_offset) = (0.0, 0.0, 0.0, 0.0);
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let e = per_breath_true_rmse(&mut cl, 20, &|_| p.sim.p_aw, &mut clean_lung(&p));
    assert!(cl.control().learning().unwrap().learned >= 19);
    let mut q = p.clone();
    q.control.kind = ControllerKind::Hinf2dof;
    let mut c2 = ClosedLoop::from_params(&q).unwrap();
    let f = per_breath_true_rmse(&mut c2, 20, &|_| q.sim.p_aw, &mut clean_lung(&q));
    let lps = |v: &[f64]| v.iter().map(|x| format!("{:.4}", units::to_lps(*x))).collect::<Vec<_>>().join(" ");
    eprintln!("no noise: hinf-2dof-learn per breath (L/s): {}\n          hinf-2dof        per breath (L/s): {}", lps(&e), lps(&f));
    // the first breath is hinf-2dof's (nothing learned yet)
    assert_eq!(e[0], f[0], "breath 1");
    assert!(e[14] <= 0.5 * e[0], "breath 15 {} vs breath 1 {}", e[14], e[0]);
    assert!(e[15..].iter().all(|x| *x <= 0.5 * e[0]), "breaths 16–20 stay below half: {}", lps(&e));
    assert!(f[14] > 0.9 * f[0], "hinf-2dof alone does not learn: {}", lps(&f));
}

/// On the default rig (noise included: the learning sees the measured
/// error, whose noise it cannot learn): breaths 11–20 are below 0.85 of
/// hinf-2dof's same breaths on the same noise seed.
#[test]
fn error_falls_over_breaths_on_the_default_rig() {
    let p = params(ControllerKind::Hinf2dofLearn);
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let e = per_breath_true_rmse(&mut cl, 20, &|_| p.sim.p_aw, &mut clean_lung(&p));
    let q = params(ControllerKind::Hinf2dof);
    let mut c2 = ClosedLoop::from_params(&q).unwrap();
    let f = per_breath_true_rmse(&mut c2, 20, &|_| q.sim.p_aw, &mut clean_lung(&q));
    let lps = |v: &[f64]| v.iter().map(|x| format!("{:.4}", units::to_lps(*x))).collect::<Vec<_>>().join(" ");
    eprintln!("default rig: hinf-2dof-learn per breath (L/s): {}\n             hinf-2dof        per breath (L/s): {}", lps(&e), lps(&f));
    assert_eq!(e[0], f[0], "breath 1");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&e[10..]) <= 0.85 * mean(&f[10..]), "breaths 11–20: {} vs {}", mean(&e[10..]), mean(&f[10..]));
}

/// The rate changes mid-run (15 → 20 /min after breath 8, as a scenario or
/// an FMU retune does): the layer forgets (its learned duty is zeroed and
/// the new breath is learned from scratch). hinf-2dof goes through the same
/// change on the same noise seed: no breath after the change is worse than
/// 1.1 × hinf-2dof's (the retune's own transient included: the lung's
/// phase jumps), and 10 breaths later the error is below 0.85 of it.
#[test]
fn rate_change_forgets_and_stays_bounded() {
    let run = |kind| {
        let p = params(kind);
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        let mut clean = clean_lung(&p);
        let before = per_breath_true_rmse(&mut cl, 8, &|_| p.sim.p_aw, &mut clean);
        if let Some(l) = cl.control().learning() {
            assert!(l.learned_duty().iter().any(|x| *x != 0.0) && l.forgotten == 0 && l.learned == 8, "{} {}", l.forgotten, l.learned);
        }
        let mut fast = p.effort;
        fast.rate = 20.0 / 60.0;
        cl.retune_lung(p.lung, fast).unwrap();
        clean.retune(p.lung, fast).unwrap();
        if let Some(l) = cl.control().learning() {
            assert_eq!(l.forgotten, 1, "a rate change forgets");
            assert!(l.learned_duty().iter().all(|x| *x == 0.0));
        }
        let after = per_breath_true_rmse(&mut cl, 14, &|_| p.sim.p_aw, &mut clean);
        assert_eq!(cl.control().reference().learning_phase().unwrap().1, 3000);
        if let Some(l) = cl.control().learning() {
            assert!(l.learned >= 8 + 12, "learning again at the new rate: {}", l.learned);
        }
        (before, after)
    };
    let (lb, la) = run(ControllerKind::Hinf2dofLearn);
    let (_, fa) = run(ControllerKind::Hinf2dof);
    let lps = |v: &[f64]| v.iter().map(|x| format!("{:.4}", units::to_lps(*x))).collect::<Vec<_>>().join(" ");
    eprintln!("after the rate change: hinf-2dof-learn {}\n                       hinf-2dof       {}", lps(&la), lps(&fa));
    assert!(lb.iter().all(|x| x.is_finite()));
    for (i, (a, b)) in la.iter().zip(&fa).enumerate() {
        assert!(*a <= 1.1 * b, "breath {} after the change: {a} vs hinf-2dof {b}", i + 1);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&la[10..]) <= 0.85 * mean(&fa[10..]), "learned again: {} vs {}", mean(&la[10..]), mean(&fa[10..]));
}

/// The largest gain the condition admits, found by bisection on [`check`]
/// itself; 5 % above it is refused with the keys and the computed margin,
/// 5 % below accepted; the same refusal from the loop's build.
#[test]
fn the_check_refuses_a_gain_beyond_its_condition() {
    let mut p = params(ControllerKind::Hinf2dofLearn);
    let AnyController::Hinf(k) = build_controller(&p).unwrap() else { panic!("hinf") };
    let ok = |p: &Params| check(&p.plant, &p.control, &k).is_ok();
    let (mut lo, mut hi) = (0.0, units::PERCENT_PER_LPS.to_si(1e4));
    p.control.learn_gain = hi;
    assert!(!ok(&p), "a huge gain diverges");
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        p.control.learn_gain = mid;
        if ok(&p) {
            lo = mid
        } else {
            hi = mid
        }
    }
    let g_max = lo;
    eprintln!("largest admissible gain: {} %/(L/s)", units::PERCENT_PER_LPS.from_si(g_max));
    assert!(g_max > testlung::params::LEARN_GAIN_DEFAULT, "the default lies inside: {g_max}");
    p.control.learn_gain = 0.95 * g_max;
    let c = check(&p.plant, &p.control, &k).unwrap();
    assert!(c.rho < 1.0);
    // the worst frequency lies in the checked band of the module doc: from
    // the longest accepted breath (MAX_PERIOD_STEPS samples) to Nyquist
    let f_lo = 1.0 / (testlung::control::learning::MAX_PERIOD_STEPS as f64 * p.sim.ts);
    let f_nyq = 0.5 / p.sim.ts;
    assert!(c.at_hz >= f_lo * (1.0 - 1e-9) && c.at_hz <= f_nyq * (1.0 + 1e-9), "worst at {} Hz, band {f_lo} … {f_nyq} Hz", c.at_hz);
    // …and is one of the checked points, reported in Hz: f = θ/(2π·Ts)
    let theta = 2.0 * std::f64::consts::PI * c.at_hz * p.sim.ts;
    assert!(
        testlung::control::learning::check_grid().any(|g| (g - theta).abs() <= 1e-12 * g),
        "worst at {} Hz, θ = {theta} rad/step is no point of the grid",
        c.at_hz
    );
    p.control.learn_gain = 1.05 * g_max;
    let e = check(&p.plant, &p.control, &k).unwrap_err();
    let LearningError::Diverges { rho, .. } = e else { panic!("{e}") };
    assert!(rho >= 1.0);
    let msg = ClosedLoop::from_params(&p).err().map(|e| e.to_string()).unwrap_or_default();
    for key in ["control.learn_gain", "control.learn_lead", "control.learn_q_sigma", "max |Q(1 − γ z^n P)|"] {
        assert!(msg.contains(key), "{key} in {msg}");
    }
    assert!(msg.contains(&format!("{rho:.6}")), "the computed margin in {msg}");
}

/// The condition's boundary: with γ = 0 and no Q-filter (σ = 0) the update
/// is u_{j+1} = u_j, so ρ = |1 − 0| = 1 exactly at every frequency — the
/// error is neither reduced nor amplified, which the strict condition ρ < 1
/// of the module doc does not admit (refused, naming ρ = 1); any Q-filter
/// (|Q| < 1 off θ = 0) brings ρ below 1.
#[test]
fn a_zero_gain_without_a_filter_sits_on_the_boundary_and_is_refused() {
    let mut p = params(ControllerKind::Hinf2dofLearn);
    let AnyController::Hinf(k) = build_controller(&p).unwrap() else { panic!("hinf") };
    p.control.learn_gain = 0.0;
    p.control.learn_q_sigma = 0.0;
    let e = check(&p.plant, &p.control, &k).unwrap_err();
    let LearningError::Diverges { rho, .. } = e else { panic!("{e}") };
    assert_eq!(rho, 1.0);
    p.control.learn_q_sigma = 0.002;
    let c = check(&p.plant, &p.control, &k).unwrap();
    assert!(c.rho < 1.0 && c.rho > 0.99, "{}", c.rho);
}

/// A breath longer than the layer's memory is refused at build, naming the key.
#[test]
fn a_breath_longer_than_the_memory_is_refused() {
    let mut p = params(ControllerKind::Hinf2dofLearn);
    p.effort.rate = 1.0 / ((MAX_PERIOD_STEPS + 10) as f64 * p.sim.ts);
    p.effort.t_insp = 1.3;
    p.effort.t_exp = 1.5;
    match ClosedLoop::from_params(&p) {
        Err(ClosedLoopError::Learning(e @ LearningError::PeriodTooLong { .. })) => {
            assert!(e.to_string().contains("effort.rate"), "{e}")
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted a breath of {} steps", MAX_PERIOD_STEPS + 10),
    }
}

/// The learning is a feed-forward in the trial domain: within a breath the
/// learned duty is a fixed table, so the duty difference between
/// hinf-2dof-learn and hinf-2dof does not depend on the measurements. Two
/// copies of a learned loop are fed two different measurement sequences
/// for a breath; the duty difference to hinf-2dof loops fed the same is
/// identical (so the feedback loop, and its stability, is the paper's).
#[test]
fn the_learning_is_a_feedforward_within_a_breath() {
    use testlung::plant::Sensors;
    let p = params(ControllerKind::Hinf2dofLearn);
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    for _ in 0..3 * 4000 {
        cl.step(p.sim.p_aw);
    }
    let (mut a, mut b) = (cl.control().clone(), cl.control().clone());
    let mut q = p.clone();
    q.control.kind = ControllerKind::Hinf2dof;
    let mut two = ClosedLoop::from_params(&q).unwrap();
    for _ in 0..3 * 4000 {
        two.step(q.sim.p_aw);
    }
    let (mut a2, mut b2) = (two.control().clone(), two.control().clone());
    assert!(a.learning().unwrap().learned >= 2);
    let mut worst = 0.0f64;
    for i in 0..4000 {
        let t = i as f64 * 1e-3;
        let m1 = Sensors { p_aw_pa: 500.0, p_bel_pa: 500.0, flow_m3ps: 1e-4 * (7.0 * t).sin(), h_m: 0.0166 + 1e-3 * (3.0 * t).cos() };
        let m2 = Sensors { p_aw_pa: 500.0, p_bel_pa: 480.0, flow_m3ps: -2e-4 * (5.0 * t).cos(), h_m: 0.015 };
        let d1 = a.step(&m1).u_demand - a2.step(&m1).u_demand;
        let d2 = b.step(&m2).u_demand - b2.step(&m2).u_demand;
        worst = worst.max((d1 - d2).abs());
    }
    assert!(worst <= 1e-12, "duty difference depends on the measurements by {worst}");
}

/// The convergence condition with the default keys holds not only on the
/// nominal plant it is checked on but on every rig of the robustness grid
/// (m, d, k each ×0.8, ×1, ×1.2, delay 0, 1 and 3 steps: the process
/// sensitivity of the rig's plate with the nominal design's controller);
/// the worst ρ is printed.
#[test]
fn the_default_keys_converge_on_the_robustness_grid() {
    use testlung::control::learning::{process_sensitivity, q_kernel};
    let p = params(ControllerKind::Hinf2dofLearn);
    let AnyController::Hinf(k) = build_controller(&p).unwrap() else { panic!("hinf") };
    let q = q_kernel(p.control.learn_q_sigma, p.sim.ts);
    let mut worst = (0.0f64, String::new());
    for sm in [0.8, 1.0, 1.2] {
        for sd in [0.8, 1.0, 1.2] {
            for sk in [0.8, 1.0, 1.2] {
                for delay in [0usize, 1, 3] {
                    let mut rig = p.plant;
                    rig.mass *= sm;
                    rig.damping *= sd;
                    rig.stiffness *= sk;
                    let ps = process_sensitivity(&rig, &k, delay).unwrap();
                    // the harmonics of the default breath (4000 steps) up to Nyquist
                    for h in 1..=2000 {
                        let th = 2.0 * std::f64::consts::PI * h as f64 / 4000.0;
                        let pz = ps.freq_resp(th / p.sim.ts).unwrap()[(1, 0)];
                        let qz = testlung::control::learning::q_response(&q, th);
                        let one = testlung::control::lti::C64::new(1.0, 0.0);
                        let r = qz.abs() * (one - testlung::control::lti::C64::from_polar(p.control.learn_gain, th * p.control.learn_lead as f64) * pz).norm();
                        if r > worst.0 {
                            worst = (r, format!("m ×{sm}, d ×{sd}, k ×{sk}, delay {delay}, harmonic {h} ({:.2} Hz)", h as f64 / 4.0));
                        }
                    }
                }
            }
        }
    }
    eprintln!("worst ρ over the grid: {:.6} at {}", worst.0, worst.1);
    assert!(worst.0 < 1.0, "ρ = {} at {}", worst.0, worst.1);
}

/// A library patient (the continuous effort shape) whose breaths repeat is
/// learned over its configured period, and the error falls (without sensor
/// noise: with it, this patient's error is the noise's, 0.0180 vs 0.0180
/// L/s, measured); the same with
/// breath-to-breath variability has no period: nothing is learned, the run
/// is hinf-2dof's.
#[test]
fn a_library_patient_is_learned_only_when_its_breaths_repeat() {
    let run = |extra: &[&str], kind| {
        let mut p = params(kind);
        // the repeating error alone (no sensor noise or offset), as above
        (p.rig.noise_h, p.rig.noise_flow, p.rig.noise_p, p.rig.flow_offset) = (0.0, 0.0, 0.0, 0.0);
        for s in ["effort.shape=continuous"].iter().chain(extra) {
            testlung::config::set_override(&mut p, s).unwrap();
        }
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        assert!(matches!(cl.control().reference(), testlung::reference::FlowReference::Patient(_)));
        let flows: Vec<f64> = (0..12 * 4000).map(|_| cl.step(p.sim.p_aw)).map(|s| s.flow - s.flow_ref).collect();
        (cl.control().learning().map_or(0, |l| l.learned), cl.control().reference().learning_phase(), flows)
    };
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let (learned, ph, e) = run(&[], ControllerKind::Hinf2dofLearn);
    assert_eq!(ph.map(|x| x.1), Some(4000), "the configured period");
    assert!(learned >= 10, "learned from {learned} breaths");
    let (_, _, f) = run(&[], ControllerKind::Hinf2dof);
    eprintln!("continuous effort, breaths 9–12: learn {} vs hinf-2dof {} L/s", units::to_lps(rms(&e[32000..])), units::to_lps(rms(&f[32000..])));
    assert!(rms(&e[32000..]) < 0.9 * rms(&f[32000..]));
    let (learned, ph, e) = run(&["effort.cv_rate=10"], ControllerKind::Hinf2dofLearn);
    assert_eq!((learned, ph), (0, None), "variability: no period, nothing learned");
    let (_, _, f) = run(&["effort.cv_rate=10"], ControllerKind::Hinf2dof);
    assert_eq!(e, f, "and the run is hinf-2dof's");
}

/// A patient retune that changes nothing (a master restating its start
/// values, a scenario event at the current value) keeps what was learned; a
/// real change (the compliance) forgets it.
#[test]
fn a_retune_to_the_same_patient_keeps_the_learning() {
    let mut p = params(ControllerKind::Hinf2dofLearn);
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let mut clean = clean_lung(&p);
    per_breath_true_rmse(&mut cl, 3, &|_| p.sim.p_aw, &mut clean);
    let learned = |cl: &ClosedLoop| cl.control().learning().map(|l| (l.forgotten, l.learned_duty().iter().any(|x| *x != 0.0))).unwrap();
    assert_eq!(learned(&cl), (0, true));
    cl.retune_patient(&p).unwrap();
    assert_eq!(learned(&cl), (0, true), "the same patient: nothing forgotten");
    p.lung.compliance *= 1.2;
    cl.retune_patient(&p).unwrap();
    assert_eq!(learned(&cl), (1, false), "a compliance change forgets");
}
