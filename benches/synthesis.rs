//! Benchmark of the whole controller synthesis: loop-shaping design (two
//! AREs, γ_min, central controller with descriptor elimination), balanced
//! reduction to order 3 and Tustin discretization. Target: ≤ 200 µs median.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use testlung::control::synthesis::synthesize;
use testlung::params::{ControlParams, PlantParams};

fn bench_synthesis(c: &mut Criterion) {
    let plant = PlantParams::default();
    let control = ControlParams::default();
    c.bench_function("synthesize_default", |b| {
        b.iter(|| synthesize(black_box(&plant), black_box(&control), black_box(1e-3)))
    });
    let c11 = ControlParams { gamma_factor: 1.1, ..control };
    c.bench_function("synthesize_factor_1.1", |b| b.iter(|| synthesize(black_box(&plant), black_box(&c11), black_box(1e-3))));
}

criterion_group!(benches, bench_synthesis);
criterion_main!(benches);
