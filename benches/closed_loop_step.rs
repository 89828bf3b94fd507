//! One closed-loop step: lung model + the synthesized 3-state discrete H∞
//! controller + the virtual rig with every effect on (gravity, virtual force
//! and spring, friction, sensor noise on four channels, delay).
//! `closed_loop_step_2dof`: the same with `hinf-2dof` (reference feed-forward),
//! between two runs of the paper's step for a side-by-side comparison;
//! `closed_loop_step_2dof_learn`: `hinf-2dof-learn`;
//! `closed_loop_step_no_breath_analysis`: the paper's step with the on-line
//! breath analysis (issue 11) off — the work the numba twin of
//! `scripts/bench_step.py` does.
//! Run: `cargo bench --bench closed_loop_step`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use testlung::closed_loop::ClosedLoop;
use testlung::params::Params;

/// The paper's controller (`hinf`, pinned: the default is `hinf-2dof`
/// since issue 12) on the rig with every effect on.
fn all_effects() -> Params {
    let mut p = Params::default();
    p.control.kind = testlung::params::ControllerKind::Hinf;
    p.rig.virtual_enabled = true;
    p
}

fn bench(c: &mut Criterion) {
    let p = all_effects();
    let mut cl = match ClosedLoop::from_params(&p) {
        Ok(cl) => cl,
        Err(e) => panic!("cannot build the loop: {e}"),
    };
    assert!(cl.control().reference_feedforward().is_none(), "the paper's step");
    c.bench_function("closed_loop_step", |b| b.iter(|| black_box(cl.step(black_box(500.0)))));
    // the same step with the two-degree-of-freedom controller (issue 12:
    // ≤ 10 ns more than the line above, side by side in one run)
    let mut p2 = p.clone();
    p2.control.kind = testlung::params::ControllerKind::Hinf2dof;
    let mut cl2 = match ClosedLoop::from_params(&p2) {
        Ok(cl) => cl,
        Err(e) => panic!("cannot build the 2-DOF loop: {e}"),
    };
    assert!(cl2.control().reference_feedforward().is_some());
    c.bench_function("closed_loop_step_2dof", |b| b.iter(|| black_box(cl2.step(black_box(500.0)))));
    // the same step without the on-line breath analysis: what the numba twin
    // of scripts/bench_step.py computes (it has no analysis)
    let mut cl_bare = match ClosedLoop::from_params(&p) {
        Ok(cl) => cl,
        Err(e) => panic!("cannot build the loop: {e}"),
    };
    cl_bare.set_breath_analysis(false);
    c.bench_function("closed_loop_step_no_breath_analysis", |b| b.iter(|| black_box(cl_bare.step(black_box(500.0)))));
    c.bench_function("closed_loop_step_again", |b| b.iter(|| black_box(cl.step(black_box(500.0)))));
    // the learning across breaths on top (a table look-up and a store per
    // step, the batch update once per breath: the mean over many breaths)
    let mut p3 = p.clone();
    p3.control.kind = testlung::params::ControllerKind::Hinf2dofLearn;
    let mut cl3 = match ClosedLoop::from_params(&p3) {
        Ok(cl) => cl,
        Err(e) => panic!("cannot build the learning loop: {e}"),
    };
    c.bench_function("closed_loop_step_2dof_learn", |b| b.iter(|| black_box(cl3.step(black_box(500.0)))));
    c.bench_function("experiment_300s_compute", |b| {
        b.iter(|| {
            let mut cl = ClosedLoop::from_params(&p).ok();
            let mut acc = 0.0;
            if let Some(cl) = cl.as_mut() {
                for _ in 0..300_000 {
                    acc += cl.step(500.0).meas.flow_m3ps;
                }
            }
            black_box(acc)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
