//! What the run log costs (issue 14: "rows flushed at least every 100 ms and
//! at every stop, with the cost measured"):
//! - `push`: the control loop's side, one record into the lock-free ring
//!   (the only log work inside the cycle);
//! - `flush_100ms_1khz` / `flush_100ms_10khz`: the writer thread's periodic
//!   flush — 100 (1000) rows of the real width written and flushed to a file,
//!   what the writer does every `FLUSH_EVERY` = 100 ms at 1 kHz (10 kHz);
//! - `sync`: the `fdatasync` the writer adds every `SYNC_EVERY` = 1 s and at
//!   every stop (with the final flush).
//! `cargo bench -p testlung-runtime --bench log_cost`.

use std::io::Write;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use testlung_runtime::run::log::{header, LogRecord, Logger};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut g = c.benchmark_group("log_cost");
    let mut logger = Logger::create(&dir.path().join("push.csv"), 1 << 20).expect("logger");
    let rec = LogRecord::default();
    g.bench_function("push", |b| b.iter(|| logger.push(black_box(&rec))));
    // a row as wide as the log's (every column of the header, typical digits)
    let cols = header().split(',').count();
    let row: String = (0..cols).map(|i| format!("{:.6}", 1.234567 + i as f64)).collect::<Vec<_>>().join(",") + "\n";
    for (name, rows) in [("flush_100ms_1khz", 100usize), ("flush_100ms_10khz", 1000)] {
        let f = std::fs::File::create(dir.path().join(format!("{name}.csv"))).expect("file");
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        g.bench_function(name, |b| {
            b.iter(|| {
                for _ in 0..rows {
                    w.write_all(row.as_bytes()).expect("write");
                }
                w.flush().expect("flush");
            })
        });
    }
    let f = std::fs::File::create(dir.path().join("sync.csv")).expect("file");
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    g.sample_size(20);
    g.bench_function("sync_after_1s_at_1khz", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                w.write_all(row.as_bytes()).expect("write");
            }
            w.flush().expect("flush");
            w.get_ref().sync_data().expect("sync");
        })
    });
    g.finish();
    drop(logger);
}

criterion_group!(benches, bench);
criterion_main!(benches);
