//! The loop of one step (closed_loop.rs): the error convention, the
//! feed-forward of the module doc, the duty limit, the ideal mode, the
//! start height, set-point and lung retunes mid-run.

use testlung::closed_loop::{AnyController, ClosedLoop, ControlStep, FeedForward};
use testlung::control::pi::PiController;
use testlung::lung::Lung;
use testlung::params::{ControllerKind, EffortParams, LungParams, Params, PlantParams, RigParams};
use testlung::plant::Sensors;
use testlung::reference::{FlowReference, Replay};

fn params() -> Params {
    let mut p = Params::default();
    p.rig = RigParams::ideal();
    p
}

fn replay(flow: Vec<f64>) -> FlowReference {
    FlowReference::Replay(Replay::new(flow, 1e-3, true, 1.0, (2.0, 31.0), 1.0).unwrap())
}

/// Catches: the feed-forward of the module doc with a wrong sign or term:
/// u_ff = (m g + [F_vt + k_vt (h − h_vt)] − [p_bel A]) / K.
#[test]
fn feed_forward_cancels_the_known_forces() {
    let nominal = PlantParams::default();
    let kf = nominal.force_constant * nominal.supply_voltage / nominal.coil_resistance;
    let s = Sensors { h_m: 0.02, p_bel_pa: 700.0, p_aw_pa: 9.0, flow_m3ps: 1e-3 };
    let rig = RigParams { gravity: 9.81, virtual_enabled: true, ..RigParams::default() };
    let want = (nominal.mass * 9.81 + rig.virtual_force + rig.virtual_spring * (0.02 - rig.virtual_rest) - 700.0 * nominal.area) / kf;
    assert!((FeedForward::new(&nominal, &rig, true).duty(&s) - want).abs() < 1e-12);
    let no_p = (nominal.mass * 9.81 + rig.virtual_force + rig.virtual_spring * (0.02 - rig.virtual_rest)) / kf;
    assert!((FeedForward::new(&nominal, &rig, false).duty(&s) - no_p).abs() < 1e-12);
    let plain = RigParams { gravity: 9.81, virtual_enabled: false, ..RigParams::default() };
    assert!((FeedForward::new(&nominal, &plain, false).duty(&s) - nominal.mass * 9.81 / kf).abs() < 1e-12);
    let ideal = RigParams::ideal();
    assert_eq!(FeedForward::new(&nominal, &ideal, false).duty(&s), 0.0);
}

/// Catches: the error computed as y − r instead of r − y, the channels
/// swapped, the duty limit with `<` for `<=` (a demand exactly at the limit
/// flagged), a NaN demand passed on. A PI controller with Kp = 100 per m³/s
/// on a constant replayed flow gives u = Kp (q_ref − q_meas).
#[test]
fn command_uses_r_minus_y_and_the_duty_limit() {
    let mut p = params();
    p.control.kind = ControllerKind::Pi;
    let kp = 100.0;
    let pi = AnyController::Pi(PiController::new(kp, 0.0, 1e-3));
    let mut cs = ControlStep::new(&p, replay(vec![2e-3; 10]), pi.clone()).unwrap();
    let meas = |q: f64, h: f64| Sensors { flow_m3ps: q, h_m: h, ..Sensors::default() };
    let c = cs.evaluate(&meas(1e-3, 0.01));
    assert_eq!(c.e, [p.reference.h_schedule[0].1 - 0.01, 2e-3 - 1e-3]);
    assert!((c.u - kp * 1e-3).abs() < 1e-15 && !c.saturated && c.flow_ref == 2e-3);
    // exactly at the limit: applied, not saturated; beyond: clamped, flagged
    let at = cs.evaluate(&meas(2e-3 - 1.0 / kp, 0.01));
    assert!((at.u_demand - 1.0).abs() < 1e-12);
    let lim = ControlStep::new(&Params { rig: RigParams { duty_limit: at.u_demand, ..p.rig }, ..p.clone() }, replay(vec![2e-3; 10]), pi.clone()).unwrap();
    let c = lim.evaluate(&meas(2e-3 - 1.0 / kp, 0.01));
    assert!(!c.saturated && c.u == c.u_demand, "{c:?}");
    let c = cs.evaluate(&meas(2e-3 - 3.0 / kp, 0.01));
    assert!(c.saturated && c.u == 1.0 && c.u_demand > 1.0, "{c:?}");
    let c = cs.evaluate(&meas(2e-3 + 3.0 / kp, 0.01));
    assert!(c.saturated && c.u == -1.0, "{c:?}");
    let c = cs.evaluate(&meas(f64::NAN, 0.01));
    assert!(c.saturated && c.u == 0.0, "{c:?}");
    // step advances the clock and the reference, evaluate does not
    assert_eq!(cs.step_index(), 0);
    let c0 = cs.step(&meas(1e-3, 0.01));
    let c1 = cs.step(&meas(1e-3, 0.01));
    assert_eq!((c0.t, c1.t, cs.step_index()), (0.0, 1e-3, 2));
    assert_eq!(cs.ts(), 1e-3);
    assert!(!cs.is_ideal());
    assert_eq!(cs.working_range(), (p.rig.h_min_safe(), p.rig.h_max_safe()));
}

/// Catches: a set-point accepted outside the working range or refused at
/// its edges (2 mm and 31 mm), a set-point that does not take effect now.
#[test]
fn set_point_bounds_and_effect() {
    let mut p = params();
    p.control.kind = ControllerKind::Ideal;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let (lo, hi) = (p.rig.h_min_safe(), p.rig.h_max_safe());
    assert!(cl.set_h_ref(lo).is_ok());
    assert_eq!(cl.control().h_ref_now(), lo);
    assert!(cl.set_h_ref(hi).is_ok());
    assert_eq!(cl.step(0.0).h_ref, hi);
    for h in [lo - 1e-9, hi + 1e-9, f64::NAN] {
        let e = cl.set_h_ref(h).unwrap_err().to_string();
        assert!(e.contains("working range"), "{h}: {e}");
    }
    assert_eq!(cl.step(0.0).h_ref, hi);
}

/// Catches: the ideal mode's plate not integrating the reference flow
/// (h += q·Ts/A), the flow sensor not reading the reference, and the start
/// height ignoring `sim.h_start` (or using it when 0).
#[test]
fn ideal_mode_integrates_the_reference_and_starts_where_told() {
    let mut p = params();
    p.control.kind = ControllerKind::Ideal;
    p.sim.h_start = 0.012;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    assert_eq!(cl.evaluate(0.0).h, 0.012);
    let area = p.rig.plant.area;
    let mut h = 0.012;
    for _ in 0..3000 {
        let s = cl.step(500.0);
        assert!((s.h - h).abs() < 1e-15, "{} vs {h}", s.h);
        assert_eq!((s.meas.flow_m3ps, s.flow, s.u, s.saturated), (s.flow_ref, s.flow_ref, 0.0, false));
        assert_eq!(s.meas.h_m, s.h, "the height sensor reads the ideal plate");
        assert!((s.volume - area * s.h).abs() < 1e-18);
        h += s.flow_ref * p.sim.ts / area;
    }
    // h_start 0 means "at the first set-point"
    p.sim.h_start = 0.0;
    p.reference.h_schedule = vec![(0.0, 0.02)];
    let cl = ClosedLoop::from_params(&p).unwrap();
    assert_eq!(cl.evaluate(0.0).h, 0.02);
}

/// Catches: a mid-run lung retune that restarts the breath (or shifts it):
/// after `retune_lung` at step k0 the muscle pressure of the loop equals
/// that of a fresh loop with the new lung run to k0.
#[test]
fn a_mid_run_lung_retune_keeps_the_breath_phase() {
    let mut p = params();
    p.control.kind = ControllerKind::Ideal;
    let lung2 = LungParams { resistance: 2e5, compliance: 1e-7 };
    let effort2 = EffortParams { rate: 0.3, t_insp: 1.1, t_exp: 1.4, ..p.effort };
    let k0 = 5300;
    let mut a = ClosedLoop::from_params(&p).unwrap();
    for _ in 0..k0 {
        a.step(500.0);
    }
    a.retune_lung(lung2, effort2).unwrap();
    let mut pb = p.clone();
    pb.lung = lung2;
    pb.effort = effort2;
    let mut b = ClosedLoop::from_params(&pb).unwrap();
    for _ in 0..k0 {
        b.step(500.0);
    }
    assert_eq!(a.step_index(), b.step_index());
    for j in 0..4000 {
        let (sa, sb) = (a.step(500.0), b.step(500.0));
        assert_eq!(sa.lung.p_mus, sb.lung.p_mus, "step {}", k0 + j);
        if j > 1000 {
            assert!((sa.flow_ref - sb.flow_ref).abs() < 1e-12, "step {}", k0 + j);
        }
    }
    // a refused retune names the key and leaves the lung running as before
    assert!(a.retune_lung(LungParams { resistance: 0.0, ..lung2 }, effort2).is_err());
    if let FlowReference::Lung(l) = a.control().reference() {
        assert_eq!(l.mechanics(), &lung2);
    } else {
        panic!("lung-model reference expected");
    }
    // and the loop's lung is the lung of the reference module
    let l = Lung::new(lung2, effort2, 1e-3, 500.0).unwrap();
    assert_eq!(l.period_steps(), b.control().reference().period_steps().unwrap());
}

/// Catches: the arming command (`step_manual`) combining feedback and
/// feed-forward other than by a sum, advancing the reference clock, or not
/// advancing the controller; its duty limit like `step`'s.
#[test]
fn manual_step_is_feedback_plus_feed_forward_on_the_given_references() {
    let mut p = params();
    p.rig.gravity = 9.81;
    let (kp, ki) = (100.0, 50.0);
    let pi = AnyController::Pi(PiController::new(kp, ki, 1e-3));
    let mut cs = ControlStep::new(&p, replay(vec![2e-3; 10]), pi).unwrap();
    let ff = p.plant.mass * 9.81 / (p.plant.force_constant * p.plant.supply_voltage / p.plant.coil_resistance);
    let meas = Sensors { flow_m3ps: 1e-3, h_m: 0.01, ..Sensors::default() };
    let c = cs.step_manual(&meas, 0.015, 4e-3);
    assert_eq!(c.e, [0.015 - 0.01, 4e-3 - 1e-3]);
    assert!((c.u_demand - (kp * 3e-3 + ff)).abs() < 1e-12, "{c:?}");
    assert_eq!((c.u, c.saturated, c.h_ref, c.flow_ref, c.lung.p_mus), (c.u_demand, false, 0.015, 4e-3, 0.0));
    // the clock stays, the integral moved on by e·Ts
    assert_eq!(cs.step_index(), 0);
    let c2 = cs.step_manual(&meas, 0.015, 4e-3);
    assert!((c2.u_demand - (kp * 3e-3 + ki * 3e-3 * 1e-3 + ff)).abs() < 1e-12, "{c2:?}");
    let big = cs.step_manual(&meas, 0.015, 1.0);
    assert!(big.saturated && big.u == 1.0);
    let nan = cs.step_manual(&Sensors { flow_m3ps: f64::NAN, ..meas }, 0.015, 4e-3);
    assert!(nan.saturated && nan.u == 0.0);
    // the reference was not advanced: the first regular step is at t = 0
    assert_eq!(cs.step(&meas).t, 0.0);
}

/// Catches: the replay's usable volume not being A·(h_max − h_min) of the
/// working range (0.0124 m² · 29 mm = 0.3596 L): 0.35 L of replayed inflow
/// fits, 0.37 L does not; a replay without a file is refused.
#[test]
fn replay_reference_is_checked_against_the_working_range_volume() {
    use testlung::closed_loop::build_reference;
    use testlung::params::FlowSource;
    let dir = tempfile::tempdir().unwrap();
    let mut p = params();
    p.reference.source = FlowSource::Replay;
    p.reference.replay_scale = 1.0;
    p.reference.replay_loop = false;
    assert!(build_reference(&p).is_err(), "no replay_file");
    for (secs, ok) in [(3.5, true), (3.7, false)] {
        let f = dir.path().join(format!("q{secs}.csv"));
        std::fs::write(&f, format!("t,q\n0,0.1\n{secs},0.1\n")).unwrap();
        p.reference.replay_file = f.display().to_string();
        let r = build_reference(&p);
        assert_eq!(r.is_ok(), ok, "{secs} s at 0.1 L/s: {:?}", r.err().map(|e| e.to_string()));
        if let Ok(FlowReference::Replay(rp)) = r {
            assert_eq!(rp.len(), 3500);
        }
    }
}

/// Catches: accessors and the controller dispatch returning the wrong thing
/// (kind, reset, the loop's step and clock).
#[test]
fn loop_accessors_and_controller_dispatch() {
    use testlung::closed_loop::build_controller;
    use testlung::control::Controller;
    let mut p = params();
    for kind in [ControllerKind::Hinf, ControllerKind::Pi, ControllerKind::Ideal] {
        p.control.kind = kind;
        let c = build_controller(&p).unwrap();
        assert_eq!(c.kind(), kind);
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        assert_eq!(cl.control().controller().kind(), kind);
        assert_eq!(cl.ts(), p.sim.ts);
        assert_eq!(cl.control().is_ideal(), kind == ControllerKind::Ideal);
        for _ in 0..3 {
            cl.step(500.0);
        }
        assert_eq!((cl.step_index(), cl.control().step_index()), (3, 3));
        cl.control_mut().schedule_mut().hold_from(3, 0.02);
        assert_eq!(cl.control().h_ref_now(), 0.02);
        assert!(cl.control_mut().reference_mut().period_steps().is_some());
    }
    // the PI controller built from params has their gains and the loop's step
    p.control.kind = ControllerKind::Pi;
    let mut c = build_controller(&p).unwrap();
    assert!((c.output([1.0, 1e-3]) - p.control.pi_kp * 1e-3).abs() < 1e-12);
    c.update([0.0, 1e-3]);
    assert!((c.output([0.0, 0.0]) - p.control.pi_ki * 1e-3 * p.sim.ts).abs() < 1e-12);
    c.reset();
    assert_eq!(c.output([0.0, 0.0]), 0.0);
    // the H∞ controller is sampled at the loop's step; another step is refused
    p.control.kind = ControllerKind::Hinf;
    let AnyController::Hinf(k) = build_controller(&p).unwrap() else { panic!("H∞ expected") };
    assert_eq!(k.ts, p.sim.ts);
    let mut p2 = p.clone();
    p2.sim.ts = 2e-3;
    let lung = FlowReference::Lung(Lung::new(p2.lung, p2.effort, 2e-3, 0.0).unwrap());
    assert!(ControlStep::new(&p2, lung, AnyController::Hinf(k)).is_err());
}

/// `run_constant` reports progress every 10 000 steps and at the end, and
/// returns one sample per step in order. Catches: a wrong progress cadence
/// (e.g. `k % 10_000` changed), a missing or extra sample.
#[test]
fn run_constant_reports_progress_every_10000_steps_and_at_the_end() {
    let p = Params::default();
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let mut calls = Vec::new();
    let trace = cl.run_constant(500.0, 25_000, &mut |done, total| calls.push((done, total)));
    assert_eq!(calls, vec![(0, 25_000), (10_000, 25_000), (20_000, 25_000), (25_000, 25_000)]);
    assert_eq!(trace.len(), 25_000);
    assert!(trace.windows(2).all(|w| w[1].t > w[0].t));
    assert_eq!(cl.step_index(), 25_000);
}

/// Catches: `set_feedforward` not replacing the feed-forward. With gravity
/// on, zero tracking error and a fresh PI controller (output 0), the duty
/// demand is the feed-forward alone: m·g/K_f with the default, exactly 0
/// after `set_feedforward(FeedForward::zero())`.
#[test]
fn set_feedforward_replaces_the_feed_forward() {
    let mut p = params();
    p.rig.gravity = 9.81;
    // the measured-signal feed-forward alone: not the reference feed-forward
    // the default kind (hinf-2dof since issue 12) adds
    p.control.kind = ControllerKind::Hinf;
    let pi = AnyController::Pi(PiController::new(100.0, 50.0, 1e-3));
    let mut cs = ControlStep::new(&p, replay(vec![2e-3; 10]), pi).unwrap();
    let meas = Sensors { flow_m3ps: 2e-3, h_m: cs.h_ref_now(), ..Sensors::default() };
    let kf = p.plant.force_constant * p.plant.supply_voltage / p.plant.coil_resistance;
    let c = cs.evaluate(&meas);
    assert_eq!(c.e, [0.0, 0.0]);
    assert!((c.u_demand - p.plant.mass * 9.81 / kf).abs() < 1e-12, "{c:?}");
    cs.set_feedforward(FeedForward::zero());
    assert_eq!(cs.evaluate(&meas).u_demand, 0.0);
}

/// Catches: `on_stop` not flagging a plate resting on either end stop (or
/// flagging one in between). No feedback, no feed-forward, no gravity: a
/// bellow pressure of ±5 kPa (positive pressure pushes h up) drives the
/// plate onto the upper stop (h = stroke) or the lower one (h = 0).
#[test]
fn on_stop_flags_both_end_stops_and_nothing_in_between() {
    let p = params();
    for (p_aw, h_end) in [(5000.0, p.rig.stroke), (-5000.0, 0.0)] {
        let pi = AnyController::Pi(PiController::new(0.0, 0.0, 1e-3));
        let mut cl = ClosedLoop::new(&p, replay(vec![0.0; 10]), pi).unwrap();
        cl.control_mut().set_feedforward(FeedForward::zero());
        let first = cl.step(p_aw);
        assert!(first.h > 0.0 && first.h < p.rig.stroke && !first.on_stop, "{first:?}");
        let mut last = first;
        for _ in 0..5000 {
            last = cl.step(p_aw);
        }
        assert_eq!(last.h, h_end, "{p_aw} Pa");
        assert!(last.on_stop, "{p_aw} Pa: {last:?}");
    }
}

/// A loop whose plate cannot move (static friction far above every force,
/// no feedback, no feed-forward): the true flow is exactly 0, so the flow
/// error is the replayed reference itself.
fn stuck_loop(p: &Params, flow: Vec<f64>) -> ClosedLoop {
    let mut p = p.clone();
    p.rig.friction = 1000.0;
    let pi = AnyController::Pi(PiController::new(0.0, 0.0, 1e-3));
    let mut cl = ClosedLoop::new(&p, replay(flow), pi).unwrap();
    cl.control_mut().set_feedforward(FeedForward::zero());
    cl
}

/// Catches: the tracking monitor's comparison flipped or made inclusive,
/// its run not counted in a row, or its allowance not being
/// round(flow_error_time/Ts) steps (README/variables: "false while the flow
/// error exceeds monitor.flow_error for longer than monitor.flow_error_time").
/// Defaults: 0.1 mL/ms for 50 ms, i.e. 50 steps of 1 ms.
#[test]
fn tracking_monitor_flags_a_flow_error_lasting_longer_than_its_time() {
    let p = params();
    let (lim, n) = (p.monitor.flow_error, (p.monitor.flow_error_time / p.sim.ts).round() as usize);
    assert_eq!(n, 50);
    // an error of exactly the threshold never counts
    let mut cl = stuck_loop(&p, vec![lim; 200]);
    for k in 0..200 {
        let s = cl.step(0.0);
        assert_eq!(s.flow, 0.0);
        assert!(s.tracking_ok, "step {k}: error at the threshold");
    }
    // 2× the threshold for 80 steps, then 10 good steps (the run restarts)
    let mut flow = vec![2.0 * lim; 80];
    flow.extend([0.0; 10]);
    let mut cl = stuck_loop(&p, flow);
    for cycle in 0..2 {
        for k in 0..90 {
            let s = cl.step(0.0);
            let want = k >= 80 || k < n;
            assert_eq!(s.tracking_ok, want, "cycle {cycle}, step {k}: {s:?}");
            assert_eq!(cl.evaluate(0.0).tracking_ok, k + 1 >= 80 || k + 1 < n, "evaluate after step {k}");
        }
    }
}

/// Catches: the duty that realises the virtual terms of (5) for hardware
/// without them (`FeedForward::realising_virtual_terms`) not being
/// u = F_virtual(h_meas)/K = (−F_vt − k_vt·(h − h_vt))/K, e.g. a sign or
/// term lost, gravity or pressure mixed in, or the terms left off when the
/// rig's own flag is false.
#[test]
fn realising_feed_forward_is_the_virtual_force_over_k() {
    let nominal = PlantParams::default();
    let kf = nominal.force_constant * nominal.supply_voltage / nominal.coil_resistance;
    for enabled in [true, false] {
        let rig = RigParams { gravity: 9.81, virtual_enabled: enabled, ..RigParams::default() };
        let ff = FeedForward::realising_virtual_terms(&nominal, &rig);
        for (h, p_bel) in [(0.005, 0.0), (0.02, 900.0), (0.031, -300.0)] {
            let s = Sensors { h_m: h, p_bel_pa: p_bel, p_aw_pa: 7.0, flow_m3ps: 1e-3 };
            let want = (-rig.virtual_force - rig.virtual_spring * (h - rig.virtual_rest)) / kf;
            assert!((ff.duty(&s) - want).abs() < 1e-12 * want.abs().max(1.0), "{enabled} {h}: {} vs {want}", ff.duty(&s));
        }
    }
}

/// Catches: a retune of a library patient (here: Rohrer K2 > 0) that does
/// not apply changed mechanics (the `!=` test of `retune_patient` inverted),
/// and a retune that would need the other kind of lung model accepted.
#[test]
fn retune_patient_applies_new_mechanics_to_a_library_patient() {
    use testlung::patient::table::config_of;
    let mut p = params();
    p.control.kind = ControllerKind::Ideal;
    p.patient.k2 = 1e8;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    for _ in 0..100 {
        cl.step(500.0);
    }
    let mut p2 = p.clone();
    p2.lung.compliance *= 2.0;
    p2.lung.resistance *= 1.5;
    let want = config_of(&p2).unwrap().expect("a library patient").mechanics;
    assert_ne!(&want, &config_of(&p).unwrap().unwrap().mechanics);
    cl.retune_patient(&p2).unwrap();
    let FlowReference::Patient(pr) = cl.control().reference() else { panic!("library patient expected") };
    assert_eq!(pr.patient.lungs().mechanics(), &want);
    // the paper's lung (K2 = 0) is the other kind of model: refused, unchanged
    let mut paper = p2.clone();
    paper.patient.k2 = 0.0;
    let e = cl.retune_patient(&paper).unwrap_err().to_string();
    assert!(e.contains("cannot change during a run"), "{e}");
    let FlowReference::Patient(pr) = cl.control().reference() else { panic!() };
    assert_eq!(pr.patient.lungs().mechanics(), &want);
}

/// Catches: a simulated run at rest that does not start at rest (the
/// bumpless start, `ClosedLoop::start`). Default rig without sensor noise,
/// offset and friction (so any net force moves the plate), 3 steps of delay,
/// a passive lung at the airway pressure it rests at: over the first second
/// the true flow stays within 1e-3 L/s (0.06 L/min, 3 % of a 2 L/min
/// trigger) and the plate within 20 µm of h0 (the paper's controller has no
/// exact integrator: the loop's rest lies a few µm from h*, where the
/// constant height error holds the state; the plate creeps there), for
/// `hinf`, `hinf-2dof` and `pi`, and the first duty is the force balance
/// at rest, `K u = m g + k h0 − F_virtual(h0) − p A` with
/// `F_virtual(h) = −F_vt − k_vt (h − h_vt)` (plant.rs module doc; virtual
/// terms on in this case). Without the start the delay
/// line held zero duty and the plate fell (−0.05 L/s after one step on the
/// paper rig), and the paper's controller, starting from a zero state, moved
/// it by 0.08 L/s within 10 ms — enough for a ventilator's 2 L/min trigger.
#[test]
fn a_run_at_rest_starts_at_rest() {
    for kind in [ControllerKind::Hinf, ControllerKind::Hinf2dof, ControllerKind::Pi] {
        let mut p = Params::default();
        p.control.kind = kind;
        p.effort.enabled = false;
        (p.rig.noise_h, p.rig.noise_flow, p.rig.noise_p, p.rig.flow_offset, p.rig.friction) = (0.0, 0.0, 0.0, 0.0, 0.0);
        p.rig.delay_steps = 3;
        p.rig.virtual_enabled = true;
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        let h0 = cl.rig().height();
        let pa = p.sim.p_aw;
        let pl = p.rig.plant;
        let f_virtual = -p.rig.virtual_force - p.rig.virtual_spring * (h0 - p.rig.virtual_rest);
        let hold = (pl.mass * p.rig.gravity + pl.stiffness * h0 - f_virtual - pa * pl.area) / pl.force_per_duty();
        let first = cl.evaluate(pa);
        assert!((first.u - hold).abs() < 1e-9, "{kind:?}: first duty {} vs the force balance {hold}", first.u);
        let (mut worst_h, mut worst_q) = (0.0f64, 0.0f64);
        for _ in 0..1000 {
            let s = cl.step(pa);
            worst_h = worst_h.max((s.h - h0).abs());
            worst_q = worst_q.max(s.flow.abs());
        }
        eprintln!("{kind:?}: |h − h0| ≤ {worst_h:.3e} m, |flow| ≤ {worst_q:.3e} m³/s");
        assert!(worst_h < 2e-5 && worst_q < 1e-6, "{kind:?}: |h − h0| ≤ {worst_h} m, |flow| ≤ {worst_q} m³/s");
    }
}

/// `Controller::reset` returns the state to its initial value (trait doc):
/// the H∞ controller, driven for 50 steps (its output then differs from a
/// fresh one's) and reset, answers an error sequence exactly as a freshly
/// built controller does. (The PI's reset is checked in invariants/control.rs.)
#[test]
fn a_reset_hinf_controller_answers_as_a_fresh_one() {
    use testlung::control::Controller;
    let mut p = Params::default();
    p.control.kind = ControllerKind::Hinf;
    let AnyController::Hinf(fresh) = testlung::closed_loop::build_controller(&p).unwrap() else { panic!("H∞ expected") };
    let mut c = fresh.clone();
    for k in 0..50 {
        c.update([1e-3 * (k as f64 * 0.3).sin(), 0.02 * (k as f64 * 0.1).cos()]);
    }
    assert_ne!(c.output([0.0, 0.0]), fresh.output([0.0, 0.0]), "the driven state reaches the output");
    c.reset();
    let mut f = fresh.clone();
    for k in 0..100 {
        let e = [1e-3 * (k as f64 * 0.7).cos(), 0.01 * (k as f64 * 0.2).sin()];
        assert_eq!(c.output(e), f.output(e), "step {k}");
        c.update(e);
        f.update(e);
    }
}
