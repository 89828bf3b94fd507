//! Integration tests of the public synthesis API, as the closed loop and the
//! CLI use it: the sampled controller stabilizes the nominal plant and the
//! plant with m, d, k each varied by ±30 %, at both allowed control steps.

use testlung::control::synthesis::{closed_loop, closed_loop_discrete, load_controller_toml, controller_toml, plant_ss, synthesize};
use testlung::control::Controller;
use testlung::params::{ControlParams, PlantParams, ReductionMethod};

fn perturbed(which: usize, f: f64) -> PlantParams {
    let mut p = PlantParams::default();
    match which {
        0 => p.mass *= f,
        1 => p.damping *= f,
        _ => p.stiffness *= f,
    }
    p
}

#[test]
fn sampled_loops_stable_at_both_steps_and_under_30_percent_variation() {
    for ts in [1e-3, 1e-4] {
        for reduction in [ReductionMethod::MatchDc, ReductionMethod::Truncate] {
            let c = ControlParams { reduction, ..ControlParams::default() };
            let s = synthesize(&PlantParams::default(), &c, ts).unwrap();
            assert_eq!(s.discrete.order(), 3);
            for which in 0..3 {
                for f in [0.7, 1.0, 1.3] {
                    let g = plant_ss(&perturbed(which, f));
                    assert!(closed_loop(&g, &s.design.controller).unwrap().is_stable().unwrap());
                    assert!(closed_loop(&g, &s.reduced).unwrap().is_stable().unwrap());
                    for delay in [0, 1] {
                        let cl = closed_loop_discrete(&g, &s.discrete, delay).unwrap();
                        assert!(cl.is_stable().unwrap(), "ts {ts}, {reduction:?}, param {which} × {f}, delay {delay}");
                    }
                }
            }
        }
    }
}

#[test]
fn a_destabilized_controller_is_detected() {
    // The checks must be able to fail: flipping the controller sign (positive
    // feedback) must give an unstable loop.
    let s = synthesize(&PlantParams::default(), &ControlParams::default(), 1e-3).unwrap();
    let text = controller_toml(&s, &PlantParams::default(), &ControlParams::default()).unwrap();
    let mut f = testlung::control::synthesis::parse_controller_file(&text).unwrap();
    for v in f.discrete.c.iter_mut() {
        *v = -*v;
    }
    for v in f.discrete.d.iter_mut() {
        *v = -*v;
    }
    // the loader checks the sampled loop with the design plant and refuses it
    match load_controller_toml(&toml::to_string(&f).unwrap()) {
        Err(testlung::control::synthesis::ControllerFileError::Unstable { rho, .. }) => assert!(rho > 1.0, "{rho}"),
        other => panic!("the flipped controller must be refused as unstable, got {other:?}"),
    }
    // and the unflipped one builds a stable loop
    let k = load_controller_toml(&text).unwrap();
    assert!(closed_loop_discrete(&s.plant, &k, 0).unwrap().is_stable().unwrap());
}

#[test]
fn controller_file_drives_the_same_outputs() {
    let s = synthesize(&PlantParams::default(), &ControlParams::default(), 1e-3).unwrap();
    let text = controller_toml(&s, &PlantParams::default(), &ControlParams::default()).unwrap();
    let mut a = load_controller_toml(&text).unwrap();
    let mut b = s.discrete.clone();
    for k in 0..1000 {
        let e = [1e-3 * (k as f64 * 0.01).sin(), 1e-4 * (k as f64 * 0.1).cos()];
        assert_eq!(a.output(e), b.output(e));
        a.update(e);
        b.update(e);
    }
}

/// A synthesis failure names the design inputs that differ from their
/// defaults (the [plant] and [control] numbers and sim.ts), each with its
/// value in the file's unit, and nothing else: a lung or rig key is not a
/// design input.
#[test]
fn the_changed_design_inputs_are_named() {
    use testlung::closed_loop::changed_design_inputs;
    use testlung::params::Params;
    let d = Params::default();
    assert_eq!(changed_design_inputs(&d), "the default design inputs");
    let mut p = d.clone();
    p.lung.compliance *= 2.0; // not a design input
    p.rig.friction = 3.0; // nor this
    assert_eq!(changed_design_inputs(&p), "the default design inputs");
    p.plant.mass = 1.25;
    p.control.w_f_gain = d.control.w_f_gain * 2.0;
    let s = changed_design_inputs(&p);
    assert!(s.starts_with("design inputs changed from their defaults: "), "{s}");
    assert!(s.contains("plant.mass = 1.25 kg"), "{s}");
    assert!(s.contains("control.w_f_gain = "), "{s}");
    assert_eq!(s.matches(" = ").count(), 2, "exactly the two changed keys: {s}");
}
