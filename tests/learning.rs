//! The learning across breaths `hinf-2dof-learn` (docs/control-learning.md).

use testlung::closed_loop::ClosedLoop;
use testlung::experiment;
use testlung::params::{ControllerKind, Params};
use testlung::units;

/// The lung-model experiment's rig and lung with one set-point, `kind`.
fn params(kind: ControllerKind) -> Params {
    let mut p = experiment::lung_model_params();
    p.control.kind = kind;
    p.reference.h_schedule = vec![(0.0, units::mm(16.6))];
    p
}

/// RMS of (true plate flow − reference flow) per breath of `n` steps, over `breaths` breaths, m³/s.
fn per_breath_rmse(p: &Params, breaths: usize) -> Vec<f64> {
    let mut cl = ClosedLoop::from_params(p).unwrap();
    let n = (1.0 / (p.effort.rate * p.sim.ts)).round() as usize;
    (0..breaths)
        .map(|_| {
            let s2: f64 = (0..n).map(|_| cl.step(p.sim.p_aw)).map(|s| (s.flow - s.flow_ref).powi(2)).sum();
            (s2 / n as f64).sqrt()
        })
        .collect()
}

#[test]
fn explore() {
    let g: f64 = std::env::var("G").map(|s| s.parse().unwrap()).unwrap_or(20.0);
    let n: u32 = std::env::var("N").map(|s| s.parse().unwrap()).unwrap_or(0);
    let sig: f64 = std::env::var("S").map(|s| s.parse().unwrap()).unwrap_or(5e-3);
    let mut p = params(ControllerKind::Hinf2dofLearn);
    p.rig.noise_h = 0.0; p.rig.noise_flow = 0.0; p.rig.noise_p = 0.0; p.rig.flow_offset = 0.0;
    p.control.learn_gain = units::PERCENT_PER_LPS.to_si(g);
    p.control.learn_lead = n;
    p.control.learn_q_sigma = sig;
    let a = per_breath_rmse(&p, 15);
    let mut q = p.clone(); q.control.kind = ControllerKind::Hinf2dof;
    let b = per_breath_rmse(&q, 3);
    println!("2dof {:?}", b.iter().map(|x| units::to_lps(*x)).collect::<Vec<_>>());
    println!("learn {:?}", a.iter().map(|x| units::to_lps(*x)).collect::<Vec<_>>());
}
