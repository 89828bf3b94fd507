//! The two-degree-of-freedom controller `hinf-2dof` (docs/control-2dof.md):
//! the feed-forward alone inverts the nominal plant, the feedback loop is the
//! paper's, and the paper's controller keeps its numbers.

use testlung::closed_loop::{AnyController, ClosedLoop, ControlStep};
use testlung::control::pi::PiController;
use testlung::experiment::{self, run};
use testlung::lung::Lung;
use testlung::params::{ControllerKind, Params, RigParams};
use testlung::plant::Sensors;
use testlung::reference::{FlowReference, Replay};
use testlung::units;

/// The ideal nominal rig with `delay` steps of actuator delay and the
/// 2-DOF keys matched to it (preview = delay, no friction to compensate).
fn ideal_2dof(delay: u32) -> Params {
    let mut p = experiment::lung_model_params();
    p.rig = RigParams { delay_steps: delay, ..RigParams::ideal() };
    p.control.kind = ControllerKind::Hinf2dof;
    p.control.ff_lead = delay;
    p.control.friction_comp = 0.0;
    p.reference.h_schedule = vec![(0.0, units::mm(16.6))];
    p
}

/// No feedback at all: a PI with zero gains (the duty is the feed-forward's).
fn no_feedback(p: &Params) -> AnyController {
    AnyController::Pi(PiController::new(0.0, 0.0, p.sim.ts))
}

/// Run the feed-forward alone for `n` steps at the true airway pressure
/// `p_aw` and return max |A·ḣ(t_k) − V̇*(k)| over the run and the peak |V̇*|.
fn ff_alone(p: &Params, reference: FlowReference, p_aw: f64, n: usize) -> (f64, f64) {
    let mut cl = ClosedLoop::new(p, reference, no_feedback(p)).unwrap();
    assert!(cl.control().reference_feedforward().is_some(), "hinf-2dof builds the reference feed-forward");
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let s = cl.step(p_aw);
        worst = worst.max((s.flow - s.flow_ref).abs());
        peak = peak.max(s.flow_ref.abs());
    }
    (worst, peak)
}

/// A smooth periodic flow (two harmonics, zero mean), m³/s per step, after
/// 10 steps at rest (a preview of L steps needs the reference L steps ahead
/// of the start: the first L commands are the delay line's zeros).
fn smooth_flow(n: usize, ts: f64) -> Vec<f64> {
    let w = 2.0 * std::f64::consts::PI * 0.25;
    (0..n)
        .map(|k| {
            let t = k.saturating_sub(10) as f64 * ts;
            0.1e-3 * (w * t).sin() + 0.03e-3 * (3.0 * w * t).sin()
        })
        .collect()
}

/// The lung model's reference flows (noise-free, at `p_aw`) from the pause
/// of its first breath on (where the lung is at rest, so a plate at rest is
/// a consistent start), `n` steps.
fn lung_flows_from_rest(p: &Params, p_aw: f64, n: usize) -> Vec<f64> {
    let mut lung = Lung::new(p.lung, p.effort, p.sim.ts, p_aw).unwrap();
    let skip = ((p.effort.t_insp + p.effort.t_exp + 1.0) / p.sim.ts) as usize; // 1 s into the pause
    let q: Vec<f64> = (0..skip + n).map(|_| lung.step(p_aw).flow).collect();
    assert!(q[skip].abs() < 1e-15, "the lung rests in its pause (to rounding): {}", q[skip]);
    q[skip..].to_vec()
}

/// The feed-forward alone, on the ideal nominal rig, makes the plate's
/// flow equal the reference at every sample to rounding (≤ 1e-9 of the
/// peak): the exact inverse of the sampled plate. A smooth two-harmonic
/// flow and the lung model's own reference (with the corners of (15)–(17)
/// at each onset), replayed at the airway pressure that holds the plate at
/// rest at h*(0) (the bellow pressure is fed forward too); without delay,
/// and with 3 steps of delay and a preview of 3 (the delay compensated
/// exactly). A preview one step short misses by ≈ the flow change per
/// step (checked: > 1e-3 of the peak).
#[test]
fn feedforward_alone_tracks_the_reference_to_integration_accuracy() {
    let n = 20_000;
    for delay in [0u32, 3] {
        let p = ideal_2dof(delay);
        let ts = p.sim.ts;
        // k·h*(0) = p·A: the plate rests at 16.6 mm with zero duty, so the first
        // `delay` (zero) commands in the delay line are right
        let p_hold = p.rig.plant.stiffness * units::mm(16.6) / p.rig.plant.area;
        for (name, q) in [("smooth", smooth_flow(n, ts)), ("lung", lung_flows_from_rest(&p, p_hold, n))] {
            let replay = FlowReference::Replay(Replay::new(q, ts, false, 1.0, (2.0, 31.0), 1.0).unwrap());
            let (worst, peak) = ff_alone(&p, replay, p_hold, n);
            assert!(peak > 0.05e-3, "{name}: a real flow ({peak})");
            assert!(worst <= 1e-9 * peak, "{name}, delay {delay}: max |flow − ref| {worst} of peak {peak}");
        }
    }
    let mut p = ideal_2dof(3);
    p.control.ff_lead = 2;
    let p_hold = p.rig.plant.stiffness * units::mm(16.6) / p.rig.plant.area;
    let q = lung_flows_from_rest(&p, p_hold, n);
    let replay = FlowReference::Replay(Replay::new(q, p.sim.ts, false, 1.0, (2.0, 31.0), 1.0).unwrap());
    let (worst, peak) = ff_alone(&p, replay, p_hold, n);
    assert!(worst > 1e-3 * peak, "a mismatched preview must show: {worst} of {peak}");
}

/// The lung's preview is its own future: with the pressure held, the flows
/// previewed L and L+1 steps ahead are the flows the lung then reports.
#[test]
fn lung_preview_is_the_lungs_future() {
    let p = experiment::lung_model_params();
    let p_aw = units::hpa(5.0);
    let mut lung = Lung::new(p.lung, p.effort, p.sim.ts, p_aw).unwrap();
    for _ in 0..1234 {
        lung.step(p_aw);
    }
    for lead in [0u32, 1, 3] {
        let (q0, q1) = lung.preview(p_aw, lead);
        let mut ahead = lung.clone();
        let future: Vec<f64> = (0..=lead + 1).map(|_| ahead.step(p_aw).flow).collect();
        let (f0, f1) = (future[lead as usize], future[lead as usize + 1]);
        assert!((q0 - f0).abs() <= 1e-15 * f0.abs() && (q1 - f1).abs() <= 1e-15 * f1.abs(), "lead {lead}: {q0} {q1} vs {f0} {f1}");
    }
}

/// The 2-DOF duty minus the paper's duty does not depend on the plate's
/// measurements (h, flow) except in the break-away window after an effort
/// onset: the feed-forward reads only the reference, the set-point and the
/// airway/bellow pressure, so the feedback loop — and its sampled-loop
/// spectral radius — is the paper's, whatever the rig. The preload-aware
/// break-away (docs/control-2dof.md §3) latches one estimate from the
/// measurements at the onset and plays it, faded, over `breakaway_time`:
/// there the two measurement sequences may differ, by at most the clamp
/// (2·`breakaway_preload`·F̂_c of force), and nowhere else; with
/// `breakaway_preload = 0` they do not differ at all.
#[test]
fn the_feedback_loop_is_the_papers() {
    let base = experiment::lung_model_params();
    let mut two = base.clone();
    two.control.kind = ControllerKind::Hinf2dof;
    let build = |p: &Params| {
        let r = testlung::closed_loop::build_reference(p).unwrap();
        ControlStep::new(p, r, testlung::closed_loop::build_controller(p).unwrap()).unwrap()
    };
    // two measurement sequences of the plate with the same pressures
    let meas = |k: usize, seq: u64| {
        let x = ((k as u64 * 2654435761 + seq * 97) % 1000) as f64 / 1000.0 - 0.5;
        Sensors { p_aw_pa: 500.0, p_bel_pa: 500.0, h_m: 0.0166 + 0.004 * x, flow_m3ps: 0.4e-3 * x * (seq as f64 + 1.0) }
    };
    let window = (two.control.breakaway_time / two.sim.ts).round() as usize;
    let bound = 2.0 * two.control.breakaway_preload * two.control.friction_comp / two.plant.force_per_duty();
    let mut no_preload = two.clone();
    no_preload.control.breakaway_preload = 0.0;
    let n = 9000; // two onsets of the lung model's 4 s breath
    for (p2, allowed) in [(&two, bound), (&no_preload, 0.0)] {
        let mut diffs: Vec<Vec<f64>> = Vec::new();
        let mut onsets = Vec::new();
        for seq in [0u64, 1] {
            let (mut a, mut b) = (build(&base), build(p2));
            let mut count = 0;
            diffs.push(
                (0..n)
                    .map(|k| {
                        let c = b.step(&meas(k, seq));
                        if c.lung.onset_count != count {
                            count = c.lung.onset_count;
                            onsets.push(k);
                        }
                        c.u_demand - a.step(&meas(k, seq)).u_demand
                    })
                    .collect(),
            );
        }
        assert!(onsets.len() >= 4, "onsets {onsets:?}");
        let ff_size = diffs[0].iter().fold(0.0f64, |m, d| m.max(d.abs()));
        assert!(ff_size > 0.01, "the feed-forward acts ({ff_size})");
        let (mut inside, mut worst) = (0, 0.0f64);
        for (k, (x, y)) in diffs[0].iter().zip(&diffs[1]).enumerate() {
            let in_window = onsets.iter().any(|&o| k + 5 >= o && k < o + window);
            let d = (x - y).abs();
            if in_window {
                inside += 1;
                worst = worst.max(d);
                assert!(d <= allowed + 1e-12, "step {k}: in the window the difference is bounded by {allowed}: {x} vs {y}");
            } else {
                assert!(d <= 1e-12, "step {k}: outside the break-away window the 2-DOF difference depends on the measurements: {x} vs {y}");
            }
        }
        assert!(inside > 0);
        if allowed > 0.0 {
            assert!(worst > 1e-6, "the preload estimate reads the measurements (the check can fail): {worst}");
        }
    }
}

/// The sampled loop (design controller, perturbed rig, actuator delay) is
/// stable over the robustness grid: m, d, k each ×0.8, ×1, ×1.2 (all 27
/// combinations) and 0, 1, 3 steps of delay. By the test above this is the
/// loop of `hinf` and of `hinf-2dof` alike.
#[test]
fn sampled_loop_is_stable_over_the_robustness_grid() {
    let rows = testlung::robustness::stability_grid(&Params::default()).unwrap();
    assert_eq!(rows.len(), 27 * 3);
    for r in &rows {
        assert!(r.rho < 1.0, "m×{} d×{} k×{} delay {}: spectral radius {}", r.scale[0], r.scale[1], r.scale[2], r.delay, r.rho);
    }
    // the check can fail: a far lighter rig with 3 steps of delay is unstable
    let mut p = Params::default();
    p.rig.plant.mass *= 0.02;
    let rho = testlung::robustness::spectral_radius(&p, 3).unwrap();
    assert!(rho >= 1.0, "m×0.02, delay 3: ρ = {rho}");
}

/// The paper's controller reproduces today's numbers unchanged (the values
/// `scripts/main.sh` printed before the 2-DOF controller existed: flow RMSE
/// 0.0302 L/s, compliance −4.29 %, peak delay 0.0134 s; since the bumpless
/// start of 2026-12-17 — the plate no longer falls during the first delay
/// step — the compliance estimate reads −4.31 %, the other two unchanged),
/// and `hinf-2dof` meets the targets on the same rig and noise seed.
#[test]
fn paper_numbers_unchanged_and_2dof_meets_the_targets() {
    let p = experiment::lung_model_params();
    assert_eq!(p.control.kind, ControllerKind::Hinf, "the paper's experiment keeps the paper's controller");
    let m = run(&p, &mut |_, _| {}).unwrap().metrics;
    assert_eq!(format!("{:.4}", units::to_lps(m.flow_rmse)), "0.0302");
    assert_eq!(format!("{:.2}", 100.0 * m.compliance_rel_error.unwrap()), "-4.31");
    assert_eq!(format!("{:.4}", m.peak_delay_mean.unwrap()), "0.0134");
    let mut q = p.clone();
    q.control.kind = ControllerKind::Hinf2dof;
    let m2 = run(&q, &mut |_, _| {}).unwrap().metrics;
    let true_rmse = m2.flow_true_rmse.unwrap();
    eprintln!(
        "hinf-2dof: RMSE {} L/s, true {} L/s, compliance {} %, delay {} s",
        units::to_lps(m2.flow_rmse),
        units::to_lps(true_rmse),
        100.0 * m2.compliance_rel_error.unwrap(),
        m2.peak_delay_mean.unwrap()
    );
    assert!(units::to_lps(m2.flow_rmse) <= 0.016);
    assert!(units::to_lps(true_rmse) <= 0.008);
    assert!(m2.compliance_rel_error.unwrap().abs() <= 0.015);
    assert!(m2.peak_delay_mean.unwrap().abs() <= 0.003);
    // the sensor-noise floor is visible: the paper's true-flow error is below its measured one
    assert!(m.flow_true_rmse.unwrap() < m.flow_rmse);
}

/// The noise-free reference of the metric is the reference driven by the
/// true airway pressure: on a noise-free rig it equals the run's reference.
#[test]
fn noise_free_reference_equals_the_reference_without_noise() {
    let mut p = experiment::lung_model_params();
    p.sim.duration = 10.0;
    p.rig.noise_p = 0.0;
    let r = run(&p, &mut |_, _| {}).unwrap();
    let clean = experiment::noise_free_reference(&p, &r.trace).unwrap();
    for (s, q) in r.trace.iter().zip(&clean) {
        assert_eq!(s.flow_ref, *q);
    }
    p.rig.noise_p = 1.0;
    let r = run(&p, &mut |_, _| {}).unwrap();
    let clean = experiment::noise_free_reference(&p, &r.trace).unwrap();
    let differ = r.trace.iter().zip(&clean).filter(|(s, q)| s.flow_ref != **q).count();
    assert!(differ > r.trace.len() / 2, "pressure noise makes the run's reference noisy");
}


/// The robustness table (README; `scripts/robustness.sh` prints it for
/// 300 s runs), here with 40 s runs: every cell's sampled loop is stable,
/// and the 2-DOF controller tracks better than the paper's in every cell but
/// one — on the frictionless rig its 2 N compensation is 2 N too much (an
/// estimate error; matched to the rig, F̂_c = 0, it is better there too).
#[test]
fn robustness_table_is_stable_and_2dof_is_better_where_its_model_holds() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/data/synthetic_stimulation.csv");
    let rows = testlung::robustness::table(40.0, file).unwrap();
    assert_eq!(rows.len(), 13);
    for r in &rows {
        assert!(r.rho < 1.0, "{}: ρ = {}", r.cell, r.rho);
        eprintln!("{}: hinf {:.4} / 2dof {:.4} L/s", r.cell, r.hinf.rmse_lps, r.two_dof.rmse_lps);
        if r.cell != "friction 0 N" {
            assert!(r.two_dof.rmse_lps < r.hinf.rmse_lps, "{}: 2dof {} vs hinf {}", r.cell, r.two_dof.rmse_lps, r.hinf.rmse_lps);
            assert!(r.two_dof.true_rmse_lps < r.hinf.true_rmse_lps, "{}: true-flow RMSE", r.cell);
        }
    }
    let mut p = experiment::lung_model_params();
    p.sim.duration = 40.0;
    p.rig.friction = 0.0;
    let hinf = run(&p, &mut |_, _| {}).unwrap().metrics.flow_rmse;
    p.control.kind = ControllerKind::Hinf2dof;
    p.control.friction_comp = 0.0;
    let matched = run(&p, &mut |_, _| {}).unwrap().metrics.flow_rmse;
    assert!(matched < hinf, "frictionless rig, F̂_c = 0: 2dof {matched} vs hinf {hinf}");
}

/// `evaluate` (the FMU's outputs between steps) and `step` compute the same
/// 2-DOF command: the preview from the reference as it stands equals the
/// preview after its step.
#[test]
fn evaluate_and_step_agree() {
    // the paper's effort, and the continuous one of the library patient,
    // whose onsets and reversals both announce the break-away (`auto`;
    // with lead 0 the onset at a breath's step 0 is looked at from the
    // breath itself in `step` and from the previous breath in `evaluate`)
    for shape in ["paper", "continuous"] {
        for lead in [0u32, 1, 3] {
            let mut p = experiment::lung_model_params();
            p.control.kind = ControllerKind::Hinf2dof;
            p.control.ff_lead = lead;
            let p = with_key(p, "effort.shape", shape);
            let mut cl = ClosedLoop::from_params(&p).unwrap();
            for k in 0..9000 {
                let e = cl.evaluate(500.0);
                let s = cl.step(500.0);
                assert_eq!(e.u_demand, s.u_demand, "{shape}, lead {lead}, step {k}");
            }
        }
    }
}

/// A library patient with linear mechanics previews its own future exactly
/// (the feed-forward's preview, `Patient::preview`): with the pressure held,
/// the flows previewed L and L+1 steps ahead are the flows the patient then
/// reports, across a breath boundary too (the continuous effort variant).
#[test]
fn linear_patient_preview_is_the_patients_future() {
    let mut p = experiment::lung_model_params();
    testlung::config::set_override(&mut p, "effort.shape=continuous").unwrap();
    let FlowReference::Patient(mut r) = testlung::closed_loop::build_reference(&p).unwrap() else { panic!("continuous effort is a library patient") };
    let p_aw = units::hpa(5.0);
    let n = (1.0 / (p.effort.rate * p.sim.ts)).round() as usize;
    for k in 0..2 * n + 10 {
        // every step of the first breaths, the last ones before a boundary included
        for lead in [0u32, 1, 3] {
            let (q0, q1) = r.patient.preview(p_aw, lead).expect("a linear patient previews");
            let mut ahead = r.patient.clone();
            let future: Vec<f64> = (0..=lead + 1).map(|_| ahead.step(p_aw).unwrap().flow).collect();
            let (f0, f1) = (future[lead as usize], future[lead as usize + 1]);
            let tol = |f: f64| 1e-12 * f.abs().max(1e-6);
            assert!((q0 - f0).abs() <= tol(f0) && (q1 - f1).abs() <= tol(f1), "step {k}, lead {lead}: {q0} {q1} vs {f0} {f1}");
            // the onset is announced at the step whose flow leaves rest
            let on = r.patient.onset_ahead(lead + 1);
            assert_eq!(on != 0.0, future[lead as usize].abs() < 1e-12 && future[lead as usize + 1] > 0.0, "step {k}, lead {lead}: onset {on}");
        }
        r.patient.step(p_aw).unwrap();
    }
}

/// The PSV case of issue 12 (`scripts/vent_rig_effects.py --patient
/// within-limits --modes psv`, 40 s here): per breath, effort onset →
/// triggered breath start on the default rig with `hinf-2dof`, minus the
/// same breath (same onset) with no mechatronics (`control.kind = ideal` on
/// the ideal rig: the port flow is the lung model's). Per breath, not the
/// difference of the means: early and late breaths must not cancel. With
/// the preload-aware break-away the rig adds at most 3 ms on average over
/// the breaths (|·|) and no breath is more than 6 ms off; without the
/// preload cancel (`control.breakaway_preload = 0`, the plate stays stuck
/// for ≈20 ms in the first breaths) the mean |·| is above 3 ms (the check
/// can fail).
#[test]
fn psv_trigger_delay_added_by_the_rig_is_within_3_ms_per_breath() {
    use testlung::ventilator::{couple, Event, VentParams, Ventilator};
    let seconds = 40.0;
    let delays = |sets: &[&str]| -> Vec<(u64, f64)> {
        let mut v = VentParams::default();
        for s in ["mode=psv", "p_support=8", "p_insp=8", "vt=0.1"] {
            v.set_override(&format!("ventilator.{s}")).unwrap();
        }
        v.validate().unwrap();
        let mut p = Params::default();
        p.sim.p_aw = v.peep;
        p.sim.duration = seconds;
        p.reference.p_aw_max = v.peak_pressure();
        for s in ["reference.volume_check=false", "lung.resistance=5", "lung.compliance=0.01", "effort.amplitude=5"].iter().chain(sets) {
            testlung::config::set_override(&mut p, s).unwrap();
        }
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        let mut vent = Ventilator::new(v).unwrap();
        let (mut onsets, mut last_onset, mut out) = (0u64, None::<(u64, f64)>, Vec::new());
        couple(&mut cl, &mut vent, (seconds / p.sim.ts).round() as u64, |s| {
            if s.sample.lung.onset_count != onsets {
                onsets = s.sample.lung.onset_count;
                last_onset = Some((onsets, s.sample.t));
            }
            if s.vent.event == Some(Event::BreathStart { triggered: true }) {
                if let Some((n, t0)) = last_onset.take() {
                    out.push((n, s.sample.t - t0));
                }
            }
        })
        .unwrap();
        out
    };
    // (mean |added|, max |added|, min added) over the breaths both runs triggered, ms
    let added = |rig: &[(u64, f64)], ideal: &[(u64, f64)]| -> (f64, f64, f64, usize) {
        let a: Vec<f64> = rig.iter().filter_map(|(n, d)| ideal.iter().find(|(m, _)| m == n).map(|(_, d0)| 1e3 * (d - d0))).collect();
        let n = a.len();
        (a.iter().map(|x| x.abs()).sum::<f64>() / n as f64, a.iter().fold(0.0f64, |m, x| m.max(x.abs())), a.iter().fold(f64::MAX, |m, x| m.min(*x)), n)
    };
    let ideal = delays(&["control.kind=ideal", "rig.gravity=0", "rig.friction=0", "rig.noise_h=0", "rig.noise_flow=0", "rig.noise_p=0", "rig.flow_offset=0", "rig.delay_steps=0"]);
    assert!(ideal.len() >= 9, "ideal: {} triggered onsets", ideal.len());
    let rig = delays(&["control.kind=hinf-2dof"]);
    let without = delays(&["control.kind=hinf-2dof", "control.breakaway_preload=0"]);
    let (r, w) = (added(&rig, &ideal), added(&without, &ideal));
    eprintln!("PSV added per breath: rig mean|.| {:.1} max|.| {:.1} min {:+.1} ms ({}), without the preload cancel {:.1} / {:.1} / {:+.1} ms ({})", r.0, r.1, r.2, r.3, w.0, w.1, w.2, w.3);
    assert!(r.3 >= 9 && w.3 >= 9, "matched breaths: {} {}", r.3, w.3);
    assert!(r.0 <= 3.0 && r.1 <= 6.0, "rig: mean |added| {:.1} ms, max {:.1} ms", r.0, r.1);
    assert!(w.0 > 3.0, "without the preload cancel: mean |added| {:.1} ms", w.0);
}

/// `params` with the table key `key` set to `value` (as `--set key=value`).
fn with_key(mut p: Params, key: &str, value: &str) -> Params {
    testlung::variables::by_name(key).unwrap().set_string(&mut p, value).unwrap();
    p
}

/// The break-away at the reversal (docs/control-2dof.md §3, key
/// `control.breakaway_reversal`): with the continuous effort the plate
/// turns from near rest at the end of the inspiratory effort and lags
/// there; announcing the reversal as an expiratory onset lowers the largest
/// true-flow error after the start-up (300 s, the run). Measured
/// over rig seeds 1…8 (docs/control-2dof.md §6): 0.042 … 0.073 L/s with it
/// (`auto` is `on` for this shape), 0.056 … 0.073 without; lower in 7 of
/// 8 seeds (seed 4's largest error is at an onset). Checked here on seeds
/// 1…3, each at least 5 mL/s lower, and within the 0.05 L/s there.
#[test]
fn continuous_effort_reversal_breakaway_lowers_the_largest_true_flow_error() {
    let mut p = experiment::lung_model_params();
    p.control.kind = ControllerKind::Hinf2dof;
    let p = with_key(p, "effort.shape", "continuous");
    let max = |p: &Params| units::to_lps(run(p, &mut |_, _| {}).unwrap().metrics.flow_true_max_error.unwrap());
    for seed in 1..=3 {
        let p = Params { rig: RigParams { seed, ..p.rig }, ..p.clone() };
        let (auto, off) = (max(&p), max(&with_key(p.clone(), "control.breakaway_reversal", "off")));
        eprintln!("continuous effort, 300 s, seed {seed}: true-flow max |error| after the start-up {auto:.4} L/s (reversal off: {off:.4})");
        assert!(auto <= off - 0.005, "seed {seed}: {auto} vs {off} L/s");
        assert!(auto <= 0.05, "seed {seed}: {auto} L/s");
    }
}

/// With the paper's effort the reversal break-away never acts: its p_mus
/// steps down at T_i (an inflow pulse), so the previewed reference is then
/// through the friction band upwards and the gate holds it back; the trace
/// is the same bit for bit with it on or off.
#[test]
fn reversal_breakaway_leaves_the_papers_effort_untouched() {
    let mut p = experiment::lung_model_params();
    p.control.kind = ControllerKind::Hinf2dof;
    p.sim.duration = 12.0;
    let trace = |p: &Params| run(p, &mut |_, _| {}).unwrap().trace;
    let (on, off) = (trace(&with_key(p.clone(), "control.breakaway_reversal", "on")), trace(&with_key(p.clone(), "control.breakaway_reversal", "off")));
    assert!(on.iter().zip(&off).all(|(a, b)| a.u == b.u && a.flow == b.flow));
    // … while on the continuous effort it does act
    let p = with_key(p, "effort.shape", "continuous");
    let (on, off) = (trace(&with_key(p.clone(), "control.breakaway_reversal", "on")), trace(&with_key(p, "control.breakaway_reversal", "off")));
    assert!(on.iter().zip(&off).any(|(a, b)| a.u != b.u));
}

/// What the loop hands the on-line analysis of each sample
/// (`ClosedLoop::analysed`, the FMU's breath outputs read it): the true
/// airway pressure, the *measured* flow, the plate volume and, with a lung
/// model, its p_mus and alveolar pressure; a replay has no patient, so no
/// p_mus or p_alv.
#[test]
fn the_loop_analyses_true_pressure_measured_flow_and_the_patients_pressures() {
    let p = experiment::lung_model_params();
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let mut seen_effort = false;
    for _ in 0..1500 {
        let s = cl.step(units::hpa(5.0));
        let v = cl.analysed(&s);
        assert_eq!((v.t, v.p_aw, v.flow, v.volume), (s.t, s.p_aw, s.meas.flow_m3ps, Some(s.volume)));
        assert_eq!((v.p_mus, v.p_alv), (Some(s.lung.p_mus), Some(s.lung.p_alv[0])));
        assert_ne!(v.flow, s.flow, "measured, not the true flow (the rig is noisy)");
        seen_effort |= s.lung.p_mus < 0.0;
    }
    assert!(seen_effort);
    let q = vec![1e-4; 2000];
    let replay = FlowReference::Replay(Replay::new(q, p.sim.ts, false, 1.0, (2.0, 31.0), 1.0).unwrap());
    let mut cl = ClosedLoop::new(&p, replay, no_feedback(&p)).unwrap();
    let s = cl.step(0.0);
    let v = cl.analysed(&s);
    assert_eq!((v.p_mus, v.p_alv, v.volume), (None, None, Some(s.volume)));
}
