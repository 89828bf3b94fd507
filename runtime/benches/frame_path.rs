//! The per-cycle cost that issue 14 adds to the loop, CPU only (no
//! syscalls, whose scheduling noise on a shared machine is ± tens of µs):
//! one command encoded and one sensor frame decoded and checked by the
//! supervisor, with protocol v1 (CRC-32) and with protocol v2 (HMAC-SHA256
//! tag and verification), side by side in alternating blocks. Prints
//! p50/p99 of each block, ns per cycle, and the spread over the rounds.
//! `cargo bench -p testlung-runtime --bench frame_path` (ROUNDS=…, N=…).

use std::hint::black_box;

use testlung_runtime::run::auth::Key;
use testlung_runtime::run::backend::{status, Reading};
use testlung_runtime::run::rt::now_ns;
use testlung_runtime::run::supervisor::{Supervisor, SupervisorConfig};
use testlung_runtime::run::udp::{flags, CommandFrame, Link, SensorFrame};

fn block(link: &Link, n: usize, sup: &mut Supervisor, samples: &mut Vec<i64>) {
    samples.clear();
    for i in 0..n {
        let seq = i as u32 + 1;
        // What the bridge sent (prepared outside the timed part).
        let f = SensorFrame { seq, echo_seq: seq, status: status::ENABLED, p_aw_pa: 500.0 + (i % 7) as f32, p_bel_pa: 501.0, flow_m3ps: 1e-4 * (i % 5) as f32, h_m: 0.0166 + 1e-6 * (i % 3) as f32, ..Default::default() };
        let wire = link.encode_sensor(&f);
        let t0 = now_ns();
        let g = link.decode_sensor(black_box(wire.bytes())).unwrap();
        let r = Reading { sensors: g.sensors(), fresh: true, status: g.status, missed_in_row: 0, echo_age: Some(0), echo_enable: Some(true) };
        let v = sup.check_reading(&r);
        let cmd = link.encode_command(&CommandFrame { seq, timestamp_us: i as u64, duty: 0.1, flags: flags::ENABLE });
        black_box((v, cmd.bytes()[0]));
        samples.push(now_ns() - t0);
    }
}

fn pct(v: &mut [i64], q: f64) -> f64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize] as f64
}

fn main() {
    let rounds: usize = std::env::var("ROUNDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    let n: usize = std::env::var("N").ok().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let key = Key::from_bytes(&[0x5Au8; 32]).unwrap();
    let v1 = Link::V1;
    let mut v2 = Link::v2(&key);
    v2.start_session(&[1; 16], &[2; 16]);
    // frozen check off: the synthetic values repeat with a short period.
    let cfg = SupervisorConfig { frozen_cycles: 0, ..Default::default() };
    let mut s = Vec::with_capacity(n);
    let (mut d50, mut d99) = (Vec::new(), Vec::new());
    println!("frame path per cycle (decode + check one sensor frame, encode one command), ns, {n} cycles per block");
    for r in 0..rounds {
        let mut out = [(0.0, 0.0); 2];
        for (j, link) in [&v1, &v2].into_iter().enumerate() {
            let mut sup = Supervisor::new(cfg);
            block(link, n, &mut sup, &mut s);
            out[j] = (pct(&mut s, 0.5), pct(&mut s, 0.99));
        }
        println!("  round {}: v1 (CRC) p50 {:.0} p99 {:.0}   v2 (HMAC) p50 {:.0} p99 {:.0}   v2 − v1: p50 {:+.0} p99 {:+.0}", r + 1, out[0].0, out[0].1, out[1].0, out[1].1, out[1].0 - out[0].0, out[1].1 - out[0].1);
        d50.push(out[1].0 - out[0].0);
        d99.push(out[1].1 - out[0].1);
    }
    let mm = |v: &[f64]| (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
    let (a, b) = mm(&d50);
    let (c, d) = mm(&d99);
    println!("  v2 − v1 over {rounds} rounds: p50 {a:+.0} … {b:+.0} ns, p99 {c:+.0} … {d:+.0} ns (target: ≤ +2000 ns)");
}
