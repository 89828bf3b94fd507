//! One patient step, side by side with today's `lung::Lung::step` and the
//! closed-loop step it will be part of:
//! - `lung_step`: the paper's lung (tabulated exact step);
//! - `patient_paper`: the patient library's special case (same equations, GL5
//!   of the effort evaluated per step);
//! - `patient_rohrer_two_paper`: Rohrer airway (K1 5, K2 10) + two
//!   compartments + the paper's effort (the Taylor step, RK4 at reversals);
//! - `patient_rohrer_two_paper_rk4`: the same with every step through RK4
//!   (the scheme before the Taylor step), for the side-by-side;
//! - `closed_loop_step`: today's closed-loop step (lung + H∞ + rig), for scale.
//! Run: `cargo bench -p testlung --bench patient_step`. Instruction counts
//! per step (deterministic): `scripts/callgrind_steps.sh` with
//! `examples/step_count.rs`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use testlung::closed_loop::ClosedLoop;
use testlung::lung::Lung;
use testlung::params::{EffortParams, LungParams, Params};
use testlung::patient::*;

#[path = "support/patient_cases.rs"]
mod patient_cases;
use patient_cases::rohrer_two;


fn bench(c: &mut Criterion) {
    let ts = 1e-3;
    let mut lung = match Lung::new(LungParams::default(), EffortParams::default(), ts, 500.0) {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    let mut paper = match Patient::new(PatientConfig::paper(), ts, 500.0) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let mut two = match Patient::new(rohrer_two(), ts, 500.0) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let mut two_rk4 = match Patient::new(rohrer_two(), ts, 500.0) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    two_rk4.force_rk4(true);
    // the paper's controller, pinned (the default is hinf-2dof since issue 12)
    let hinf = || Params { control: testlung::params::ControlParams { kind: testlung::params::ControllerKind::Hinf, ..Default::default() }, ..Params::default() };
    let mut cl = match ClosedLoop::from_params(&hinf()) {
        Ok(cl) => cl,
        Err(e) => panic!("{e}"),
    };
    let mut g = c.benchmark_group("patient_step");
    g.bench_function("lung_step", |b| b.iter(|| black_box(lung.step(black_box(500.0)))));
    g.bench_function("patient_paper", |b| b.iter(|| black_box(paper.step(black_box(500.0)).map(|o| o.flow).unwrap_or(0.0))));
    g.bench_function("patient_rohrer_two_paper", |b| b.iter(|| black_box(two.step(black_box(500.0)).map(|o| o.flow).unwrap_or(0.0))));
    g.bench_function("patient_rohrer_two_paper_rk4", |b| b.iter(|| black_box(two_rk4.step(black_box(500.0)).map(|o| o.flow).unwrap_or(0.0))));
    g.bench_function("closed_loop_step", |b| b.iter(|| black_box(cl.step(black_box(500.0)))));
    // the closed loop (H∞ + virtual rig) with a library patient in it: the
    // wired path, one step
    let mut cl_two = {
        let mut p = hinf();
        for s in ["rig.size=adult", "patient=two_compartment", "lung.k2=4", "reference.volume_check=false"] {
            if let Err(e) = testlung::config::set_override(&mut p, s) {
                panic!("{e}");
            }
        }
        match ClosedLoop::from_params(&p) {
            Ok(cl) => cl,
            Err(e) => panic!("{e}"),
        }
    };
    g.bench_function("closed_loop_step_rohrer_two_paper", |b| b.iter(|| black_box(cl_two.step(black_box(500.0)))));
    g.finish();
    // a whole preset run: 300 s at 1 ms (the compute only, no files)
    let mut g = c.benchmark_group("preset_300s");
    g.sample_size(10);
    for name in ["paper", "normal_adult", "copd", "ards_severe", "two_compartment"] {
        let mut p = hinf();
        for s in [format!("rig.size={}", if name == "paper" { "paper" } else { "adult" }), format!("patient={name}")] {
            if let Err(e) = testlung::config::set_override(&mut p, &s) {
                panic!("{e}");
            }
        }
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut cl = match ClosedLoop::from_params(&p) {
                    Ok(cl) => cl,
                    Err(e) => panic!("{e}"),
                };
                let mut acc = 0.0;
                for _ in 0..300_000 {
                    acc += cl.step(500.0).flow;
                }
                black_box(acc)
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
