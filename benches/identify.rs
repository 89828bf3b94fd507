//! The whole identification fit of issue 4: ≈ 50 s of 1 kHz training data
//! (the 13-breath sweep of the paper's Fig. 4) from the default virtual rig
//! with the identification aids on — exactly the data `testlung experiment
//! identification` writes to `identification.csv` — fitted from the paper's
//! values as initial guess. Target ≤ 10 ms. Run: `cargo bench --bench identify`.
//! `scripts/bench_identify.py` runs the same fit with scipy for comparison.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use testlung::identify::protocol::IdentificationExperiment;
use testlung::identify::{fit, FitOptions, FreeSet, Hold, ModelConstants, ModelParams, Prepared};

fn bench(cr: &mut Criterion) {
    let exp = IdentificationExperiment::default();
    let rec = match exp.run() {
        Ok(r) => r,
        Err(e) => panic!("experiment: {e}"),
    };
    let c = ModelConstants::identification(&exp.rig);
    let train = match Prepared::new(&c, &rec.data, Some(&rec.train)) {
        Ok(p) => p,
        Err(e) => panic!("prepare: {e}"),
    };
    assert!(train.len() > 49_000);
    let lin = FitOptions::default();
    let fric = FitOptions { free: FreeSet { friction: true, offset: false }, ..Default::default() };
    for (name, opts) in [("fit_m_d_k_50s_1kHz", &lin), ("fit_m_d_k_friction_50s_1kHz", &fric)] {
        match fit(&c, &train, opts) {
            Ok(r) => eprintln!(
                "{name}: {:?}, {} iterations, {} evaluations, {}",
                r.params, r.iterations, r.evaluations, r.termination
            ),
            Err(e) => panic!("{name}: {e}"),
        }
        cr.bench_function(name, |b| b.iter(|| black_box(fit(&c, black_box(&train), opts).is_ok())));
    }
    // the same data with the pressure read as linear between samples (the
    // default of `testlung identify` on a recording)
    let train_foh = match Prepared::with_hold(&c, &rec.data, Some(&rec.train), Hold::Foh) {
        Ok(p) => p,
        Err(e) => panic!("prepare: {e}"),
    };
    let foh = FitOptions { hold: Hold::Foh, ..Default::default() };
    cr.bench_function("fit_m_d_k_50s_1kHz_foh", |b| b.iter(|| black_box(fit(&c, black_box(&train_foh), &foh).is_ok())));
    let p = ModelParams { mass: 0.95, damping: 81.0, stiffness: 157.0, friction: 0.0, offset: 0.0 };
    cr.bench_function("simulate_50s_1kHz", |b| b.iter(|| black_box(train.simulate(&c, black_box(&p)))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
