//! A long synthetic ventilation trace for `scripts/bench_analyze.sh`:
//! `cargo run --release --example synthetic_trace -- HOURS RATE_HZ FILE`
//! writes `t [s],p_aw [hPa],flow [L/s],p_mus [hPa]` rows (HOURS·3600·RATE_HZ
//! of them) and prints the row count. The signal repeats every 4 s: an
//! effort (p_mus −5 hPa, sine to the nadir in 1 s, linear relaxation over
//! 1 s) triggers a 1 s pressure-support breath (5 → 15 hPa) 0.1 s after its
//! onset; the flow is that of an RC lung (R 10 hPa·s/L, C 0.05 L/hPa), the
//! exact step response per sample. Clinical units; only a load for the reader.

use std::io::{BufWriter, Write};

fn main() -> std::io::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 4 {
        eprintln!("usage: synthetic_trace HOURS RATE_HZ FILE");
        std::process::exit(2);
    }
    let (hours, rate): (f64, f64) = match (a[1].parse(), a[2].parse()) {
        (Ok(h), Ok(r)) if h > 0.0 && r > 0.0 => (h, r),
        _ => {
            eprintln!("HOURS and RATE_HZ must be positive numbers");
            std::process::exit(2);
        }
    };
    let n = (hours * 3600.0 * rate).round() as u64;
    let dt = 1.0 / rate;
    let (r, c) = (10.0, 0.05); // hPa·s/L, L/hPa
    let decay = (-dt / (r * c)).exp();
    let mut w = BufWriter::with_capacity(1 << 20, std::fs::File::create(&a[3])?);
    writeln!(w, "t [s],p_aw [hPa],flow [L/s],p_mus [hPa]")?;
    let mut v = 0.0f64; // L above FRC
    for k in 0..n {
        let t = k as f64 * dt;
        let x = t % 4.0;
        let p_mus = if x <= 0.0 || x >= 2.0 {
            0.0
        } else if x <= 1.0 {
            -5.0 * (std::f64::consts::FRAC_PI_2 * x).sin()
        } else {
            -5.0 * (2.0 - x)
        };
        let p_aw = if (0.1..1.1).contains(&x) { 15.0 } else { 5.0 };
        let drive = p_aw - 5.0 - p_mus; // hPa above PEEP driving the lung
        let flow = (drive - v / c) / r;
        writeln!(w, "{t:.3},{p_aw:.2},{flow:.5},{p_mus:.3}")?;
        let target = drive * c;
        v = target + (v - target) * decay;
    }
    w.flush()?;
    println!("{n}");
    Ok(())
}
