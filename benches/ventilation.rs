//! Throughput of the ventilation analysis core (samples/s) and the CSV trace
//! reader + analyzer (rows/s) in memory. Target (issue 11): ≥ 50 M samples/s.
//! Run: `cargo bench --bench ventilation`.

#[path = "../tests/ventilation_support/mod.rs"]
mod support;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use testlung::ventilation::trace::{TraceOptions, TraceReader};
use testlung::ventilation::{Analyzer, Thresholds, VentSample};

fn bench(c: &mut Criterion) {
    // 300 s at 1 kHz: the RC square wave (no p_mus) and the asynchrony scenario
    // repeated (with p_mus: both state machines run).
    let rc = support::RcSquare::standard();
    let plain = rc.regular(-0.5, 299.5, 1e-3, false);
    let one = support::asynchrony_scenario().samples();
    let span = one.last().map(|s| s.t).unwrap_or(0.0) + 1e-3;
    let patient: Vec<VentSample> = (0..8)
        .flat_map(|r| one.iter().map(move |s| VentSample { t: s.t + r as f64 * span, ..*s }))
        .collect();
    let mut g = c.benchmark_group("ventilation");
    for (name, tr) in [("analyzer_flow_only", &plain), ("analyzer_with_p_mus", &patient)] {
        g.throughput(Throughput::Elements(tr.len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut a = Analyzer::new(Thresholds::default()).unwrap();
                let mut n = 0u64;
                for s in tr.iter() {
                    a.push(black_box(s), &mut |_| n += 1).unwrap();
                }
                black_box(a.finish(&mut |_| n += 1));
                n
            })
        });
    }
    // The CSV path of `testlung analyze`, from memory (no disk).
    let mut csv = String::from("t [s],p_aw [hPa],flow [L/s],p_mus [hPa]\n");
    for s in &patient {
        csv += &format!("{},{},{},{}\n", s.t, s.p_aw / 100.0, s.flow * 1e3, s.p_mus.unwrap_or(0.0) / 100.0);
    }
    g.throughput(Throughput::Elements(patient.len() as u64));
    g.bench_function("csv_reader_plus_analyzer", |b| {
        b.iter(|| {
            let mut r = TraceReader::new(csv.as_bytes(), &TraceOptions::default()).unwrap();
            let mut a = Analyzer::new(Thresholds::default()).unwrap();
            let mut n = 0u64;
            while let Some(s) = r.next().unwrap() {
                a.push(&s, &mut |_| n += 1).unwrap();
            }
            black_box(a.finish(&mut |_| n += 1));
            n
        })
    });
    g.finish();
    // The on-line analysis inside the closed loop (the FMU's breath_*
    // outputs): the default loop's step with the analysis on and off, side
    // by side, alternating, and the analyzer alone on the loop's own stream.
    // the paper's controller, pinned (the default is hinf-2dof since issue 12)
    let mut p = testlung::params::Params::default();
    p.control.kind = testlung::params::ControllerKind::Hinf;
    let mut g = c.benchmark_group("online");
    let mut on = testlung::closed_loop::ClosedLoop::from_params(&p).unwrap();
    let mut off = on.clone();
    off.set_breath_analysis(false);
    let stream: Vec<VentSample> = {
        let mut lp = on.clone();
        (0..60_000).map(|_| { let s = lp.step(500.0); lp.analysed(&s) }).collect()
    };
    for round in 0..2 {
        g.bench_function(format!("closed_loop_step_analysis_on/{round}"), |b| b.iter(|| black_box(on.step(black_box(500.0)).breath.count)));
        g.bench_function(format!("closed_loop_step_analysis_off/{round}"), |b| b.iter(|| black_box(off.step(black_box(500.0)).breath.count)));
    }
    g.throughput(Throughput::Elements(stream.len() as u64));
    g.bench_function("breath_monitor_push_on_the_loop_stream", |b| {
        b.iter(|| {
            let mut m = testlung::ventilation::BreathMonitor::new(Thresholds::default()).unwrap();
            for s in &stream {
                m.push(black_box(s));
            }
            m.outputs().count
        })
    });
    g.finish();
    // The closed-loop step with the analysis on and off in this thread's CPU
    // time, alternating blocks of 500 000 steps (the machine may be shared).
    if cpu_ns().is_some() {
        let mut on = testlung::closed_loop::ClosedLoop::from_params(&p).unwrap();
        let mut off = on.clone();
        off.set_breath_analysis(false);
        let n = 500_000u64;
        let block = |lp: &mut testlung::closed_loop::ClosedLoop| {
            let c0 = cpu_ns().unwrap_or(0);
            for _ in 0..n {
                black_box(lp.step(black_box(500.0)).breath.count);
            }
            (cpu_ns().unwrap_or(0) - c0) as f64 / n as f64
        };
        let mut d = Vec::new();
        for round in 0..4 {
            let (a, b) = (block(&mut on), block(&mut off));
            d.push(a - b);
            println!("online/closed_loop_step CPU round {round}: analysis on {a:.1} ns, off {b:.1} ns, added {:.1} ns", a - b);
        }
        d.sort_by(f64::total_cmp);
        println!("online/closed_loop_step CPU: added per step min {:.1} / median {:.1} / max {:.1} ns", d[0], d[d.len() / 2], d[d.len() - 1]);
    }
    // The machine may be shared: also report throughput per second of this
    // thread's own CPU time (/proc/thread-self/schedstat, ns on CPU).
    for (name, tr) in [("analyzer_flow_only", &plain), ("analyzer_with_p_mus", &patient)] {
        let (c0, w0) = (cpu_ns(), std::time::Instant::now());
        let reps = 20;
        for _ in 0..reps {
            let mut a = Analyzer::new(Thresholds::default()).unwrap();
            for s in tr.iter() {
                a.push(black_box(s), &mut |b| {
                    black_box(b);
                })
                .unwrap();
            }
            black_box(a.finish(&mut |_| {}));
        }
        if let Some(c0) = c0 {
            let cpu = (cpu_ns().unwrap_or(c0) - c0) as f64 * 1e-9;
            let n = (reps * tr.len()) as f64;
            println!(
                "ventilation/{name}: {:.1} M samples per CPU second ({:.2} ns/sample CPU; wall {:.2} s for {n} samples)",
                n / cpu / 1e6,
                cpu / n * 1e9,
                w0.elapsed().as_secs_f64()
            );
        }
    }
}

/// This thread's time on CPU, ns (Linux), if readable.
fn cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
