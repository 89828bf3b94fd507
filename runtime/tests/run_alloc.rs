//! A counting global allocator proves that the real-time loop allocates
//! nothing after activation: only allocations made on the loop's thread
//! while the loop runs are counted (the log writer thread and a UDP bridge
//! thread may allocate; they are not the real-time path).

#[allow(dead_code)]
use testlung_runtime::run;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Configure, activate, then run `cycles` with counting on; returns the
/// allocations made by the loop and its outcome.
fn count_loop(p: run::Prepared, cycles: u64) -> (u64, run::rt::LoopOutcome) {
    count_loop_early(p, cycles, 0)
}

fn count_loop_early(mut p: run::Prepared, cycles: u64, wake_early_ns: i64) -> (u64, run::rt::LoopOutcome) {
    let dir = tempfile::tempdir().unwrap();
    let ts = p.ctrl.ts();
    p.backend.configure(ts).unwrap();
    p.backend.activate().unwrap();
    let mut log = run::log::Logger::create(&dir.path().join("a.csv"), 1 << 14).unwrap();
    let mut sup = run::supervisor::Supervisor::new(p.supervisor);
    let stop = run::supervisor::StopFlag::manual();
    let mut timing = run::rt::Timing::new();
    let settings = run::rt::LoopSettings {
        period_ns: (ts * 1e9) as i64,
        cycles,
        area_m2: p.params.rig.plant.area,
        arm_rate_mps: run::ARM_RATE_MPS,
        arm_timeout_cycles: (run::ARM_TIMEOUT_S / ts) as u64,
        deadlines: run::rt::Deadlines::off(), // this test counts allocations, not time
        wake_early_ns,
    };
    ALLOCS.store(0, Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(true));
    let out = run::rt::run_loop(p.backend.as_mut(), &mut p.ctrl, &mut sup, &mut log, &stop, settings, &mut timing);
    COUNT_HERE.with(|c| c.set(false));
    let n = ALLOCS.load(Ordering::SeqCst);
    let s = log.finish().unwrap();
    assert_eq!(s.rows, out.cycles);
    (n, out)
}

#[test]
fn sim_loop_allocates_nothing() {
    let args = run::RunArgs::sim(2.0, "unused.csv".into());
    let p = run::prepare(&args).unwrap();
    let (n, out) = count_loop(p, 2000);
    assert_eq!(out.reason, run::supervisor::StopReason::Completed);
    assert_eq!(out.cycles, 2000);
    assert_eq!(n, 0, "{n} allocations in the loop");
}

/// The early wake-up's warm-up evaluation allocates nothing either.
#[test]
fn sim_loop_with_early_wake_allocates_nothing() {
    let args = run::RunArgs::sim(0.5, "unused.csv".into());
    let p = run::prepare(&args).unwrap();
    let (n, out) = count_loop_early(p, 500, 200_000);
    assert_eq!(out.reason, run::supervisor::StopReason::Completed);
    assert_eq!(n, 0, "{n} allocations in the loop");
}

/// The udp loop, protocol v2 (every frame tagged and verified with
/// HMAC-SHA256, every frame checked by the supervisor), allocates nothing.
#[test]
fn udp_loop_allocates_nothing() {
    use run::udp::{CommandFrame, Link, SensorFrame};
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let key_path = dir.path().join("k.key");
    std::fs::write(&key_path, "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f\n").unwrap();
    std::fs::set_permissions(&key_path, std::fs::Permissions::from_mode(0o600)).unwrap();
    let key = run::auth::Key::load(&key_path).unwrap();
    let bridge = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    bridge.set_read_timeout(Some(std::time::Duration::from_millis(200))).unwrap();
    let addr = bridge.local_addr().unwrap();
    // A minimal v2 bridge thread: the HELLO exchange, then answers every
    // command with a plausible frame whose ENABLED mirrors the command.
    let t = std::thread::spawn(move || {
        let mut link = Link::v2(&key);
        let mut buf = [0u8; 128];
        let mut seq = 0u32;
        while let Ok((n, src)) = bridge.recv_from(&mut buf) {
            let plausible = |seq: u32, echo_seq: u32, status: u16| SensorFrame { seq, echo_seq, status, p_aw_pa: 500.0 + (seq % 7) as f32, p_bel_pa: 500.0 - (seq % 5) as f32, flow_m3ps: 1e-6 * (seq % 11) as f32, h_m: 0.0166 + 1e-6 * (seq % 3) as f32, ..Default::default() };
            if let Ok((hseq, hn)) = link.decode_hello(&buf[..n]) {
                let bn = [0x5Au8; 16];
                link.start_session(&hn, &bn);
                seq += 1;
                let _ = bridge.send_to(link.encode_hello_ack(&plausible(seq, hseq, 0), &hn, &bn).bytes(), src);
                continue;
            }
            let Ok(c): Result<CommandFrame, _> = link.decode_command(&buf[..n]) else { continue };
            seq += 1;
            let status = (c.flags & run::udp::flags::ENABLE != 0) as u16 * run::backend::status::ENABLED;
            let _ = bridge.send_to(link.encode_sensor(&plausible(seq, c.seq, status)).bytes(), src);
            if c.flags & run::udp::flags::SAFE_STOP != 0 {
                break;
            }
        }
    });
    let cfg = dir.path().join("u.toml");
    std::fs::write(&cfg, format!("[runtime]\nbackend = \"udp\"\n[runtime.udp]\nbind = \"127.0.0.1:0\"\nbridge = \"{addr}\"\nkey_file = \"k.key\"\n[runtime.supervisor]\nmax_missed_in_row = 1000\nmax_echo_age = 1000\n")).unwrap();
    let args = run::RunArgs { config: Some(cfg), backend: None, ..run::RunArgs::sim(1.0, "unused.csv".into()) };
    let p = run::prepare(&args).unwrap();
    let (n, out) = count_loop(p, 1000);
    let _ = t.join();
    assert_eq!(out.reason, run::supervisor::StopReason::Completed, "{:?}", out);
    assert_eq!(n, 0, "{n} allocations in the loop");
}

/// The counter itself works (so a zero above means something).
#[test]
fn counter_counts() {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(true));
    let v = std::hint::black_box(vec![1u8; 100]);
    COUNT_HERE.with(|c| c.set(false));
    drop(v);
    assert!(ALLOCS.load(Ordering::SeqCst) >= 1);
}
