//! Integration tests of `testlung run` (the hardware runtime). The runtime
//! module is compiled into this test binary directly, so the tests run the
//! loop in-process and can re-execute this binary as a child process
//! (`bridge-sim`, a run to be signalled) without depending on the CLI wiring.

#[allow(dead_code)]
mod common;

use common::{partials, testlung};
use testlung_runtime::run;

use std::path::Path;

fn read_log(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn num(row: &[String], i: usize) -> f64 {
    row[i].parse().unwrap_or_else(|_| panic!("not a number: {:?}", row[i]))
}

/// 10 s at 1 kHz on the sim backend reproduce the core's closed loop (what
/// `simulate` and the FMU run) sample by sample, so every metric agrees.
#[test]
fn sim_backend_matches_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("sim.csv");
    let args = run::RunArgs::sim(10.0, log.clone());
    let p = run::prepare(&args).unwrap();
    let params = p.params.clone();
    let stop = run::supervisor::StopFlag::manual();
    let r = run::execute_paced(p, &log, &stop, false, Some(100_000)).unwrap(); // logic, not timing: 10× real time
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "{}", r.reason_text);
    assert_eq!(r.log.dropped, 0);
    assert_eq!(r.cycles, 10_000);
    let (h, rows) = read_log(&log);
    assert_eq!(rows.len(), 10_000);
    let (ci_h, ci_f, ci_fr, ci_u) = (col(&h, "h [mm]"), col(&h, "flow [L/s]"), col(&h, "flow_ref [L/s]"), col(&h, "u [%]"));

    let mut cl = testlung::closed_loop::ClosedLoop::from_params(&params).unwrap();
    let (mut se_run, mut se_cl) = (0.0, 0.0);
    for (k, row) in rows.iter().enumerate() {
        let s = cl.step(params.sim.p_aw);
        let h_cl = testlung::units::to_mm(s.meas.h_m);
        let f_cl = testlung::units::to_lps(s.meas.flow_m3ps);
        assert!((num(row, ci_h) - h_cl).abs() <= 1e-9 * h_cl.abs().max(1.0), "h at k = {k}: {} vs {h_cl}", num(row, ci_h));
        assert!((num(row, ci_f) - f_cl).abs() <= 1e-9, "flow at k = {k}");
        if k + 1 < rows.len() {
            assert!((num(row, ci_u) - testlung::units::to_percent(s.u)).abs() <= 1e-9, "u at k = {k}");
        } else {
            assert_eq!(num(row, ci_u), 0.0, "the last command is PWM 0");
        }
        se_run += (num(row, ci_fr) - num(row, ci_f)).powi(2);
        se_cl += (testlung::units::to_lps(s.flow_ref) - f_cl).powi(2);
    }
    let n = rows.len() as f64;
    let (rmse_run, rmse_cl) = ((se_run / n).sqrt(), (se_cl / n).sqrt());
    assert!((rmse_run - rmse_cl).abs() <= 1e-9, "flow RMSE {rmse_run} vs {rmse_cl}");
    assert!(rmse_cl < 0.1, "flow RMSE {rmse_cl} L/s is implausible for the default controller");
}

/// A plate resting below the working range (as on a real rig, on its lower
/// end stop) is first ramped to h*: the run completes instead of tripping
/// the height check in cycle 0, and the lung clock starts after arming.
#[test]
fn arming_lifts_a_plate_resting_below_the_working_range() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("arm.toml");
    std::fs::write(&cfg, "[sim]\nh_start = 0.5\n").unwrap();
    let log = dir.path().join("arm.csv");
    let mut args = run::RunArgs::sim(8.0, log.clone());
    args.config = Some(cfg);
    let p = run::prepare(&args).unwrap();
    let stop = run::supervisor::StopFlag::manual();
    let r = run::execute_paced(p, &log, &stop, false, Some(100_000)).unwrap(); // logic, not timing
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "{}", r.reason_text);
    // 16.1 mm at 5 mm/s: about 3.2 s
    assert!(r.armed_after > 3000 && r.armed_after < 4500, "armed after {} cycles", r.armed_after);
    let (h, rows) = read_log(&log);
    let (ci_h, ci_p) = (col(&h, "h [mm]"), col(&h, "p_mus [hPa]"));
    assert!(num(&rows[0], ci_h) < 2.0);
    let armed = r.armed_after as usize;
    assert!(rows[..armed].iter().all(|row| num(row, ci_p) == 0.0), "no muscle effort while arming");
    assert!(rows[armed..].iter().all(|row| (2.0..=31.0).contains(&num(row, ci_h))));
    assert!(rows[armed..].iter().any(|row| num(row, ci_p) < -1.0), "the lung model runs after arming");
}

/// An arming phase that cannot lift the plate (duty limited to 1 %) ends in
/// a safe stop at its timeout, with PWM 0 and enable off.
#[test]
fn arming_timeout_is_a_safe_stop() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("weak.toml");
    std::fs::write(&cfg, "[sim]\nh_start = 0.5\n[rig]\nduty_limit = 1.0\n[runtime]\narm_timeout = 0.5\n").unwrap();
    let log = dir.path().join("weak.csv");
    let mut args = run::RunArgs::sim(5.0, log.clone());
    args.config = Some(cfg);
    let p = run::prepare(&args).unwrap();
    let stop = run::supervisor::StopFlag::manual();
    let r = run::execute_paced(p, &log, &stop, false, Some(100_000)).unwrap(); // logic, not timing
    assert_eq!(r.reason, run::supervisor::StopReason::ArmingTimeout, "{}", r.reason_text);
    assert_eq!(r.cycles, 500);
    assert_eq!(r.last_command.duty, 0.0);
    assert!(!r.last_command.enable);
}

// ── child processes ──────────────────────────────────────────────────────

/// The child-process entry (see `common::child_main`).
#[test]
fn child_entry() {
    common::child_main();
}

/// One bridge-sim at a time: two real-time loops and two bridge children
/// on a 2-core machine starve each other into missed frames (seen with the
/// code before and after issue 9), which is not what these tests are about.
static ONE_BRIDGE: std::sync::Mutex<()> = std::sync::Mutex::new(());

struct Bridge {
    _one: std::sync::MutexGuard<'static, ()>,
    child: std::process::Child,
    addr: String,
    out: std::io::BufReader<std::process::ChildStdout>,
    /// The pre-shared key file (protocol v2), None with `--insecure`.
    key: Option<std::path::PathBuf>,
    _keydir: tempfile::TempDir,
}

/// A fresh random key in a file of mode 0600 in `dir`.
fn key_file(dir: &Path) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let mut k = [0u8; 32];
    use std::io::Read;
    std::fs::File::open("/dev/urandom").unwrap().read_exact(&mut k).unwrap();
    let p = dir.join("bridge.key");
    std::fs::write(&p, k.iter().map(|b| format!("{b:02x}")).collect::<String>() + "\n").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
    p
}

impl Bridge {
    /// A bridge-sim speaking protocol v2 with a fresh key (v1 when `opts`
    /// says `--insecure`). Its watchdog is 600 ms unless `opts` sets it: the
    /// host honours WATCHDOG now, and a loaded test machine can deschedule
    /// the host loop for more than the 100 ms default.
    fn start(opts: &str) -> Bridge {
        use std::io::BufRead;
        let one = ONE_BRIDGE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let keydir = tempfile::tempdir().unwrap();
        let key = (!opts.contains("--insecure")).then(|| key_file(keydir.path()));
        let mut opts = opts.to_string();
        if let Some(k) = &key {
            opts += &format!(" --key-file {}", k.display());
        }
        if !opts.contains("--watchdog-ms") {
            opts += " --watchdog-ms 600";
        }
        let mut child = testlung(&format!("bridge-sim --listen 127.0.0.1:0 {opts}"))
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        let addr = loop {
            line.clear();
            assert!(out.read_line(&mut line).unwrap() > 0, "bridge-sim ended before listening");
            // (libtest may print "test child_entry ... " before it)
            if let Some(i) = line.find("bridge-sim listening on ") {
                break line[i + "bridge-sim listening on ".len()..].trim().to_string();
            }
        };
        Bridge { _one: one, child, addr, out, key, _keydir: keydir }
    }
    /// [`Bridge::stop`] after giving the bridge 200 ms to read what the host
    /// sent last (its safe-stop frames): on a loaded machine the child may not
    /// have run since the host's run returned (seen once: last command unsafe).
    fn stop_drained(self) -> String {
        std::thread::sleep(std::time::Duration::from_millis(200));
        self.stop()
    }
    /// SIGTERM, wait, and return the summary line.
    fn stop(mut self) -> String {
        use std::io::Read;
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let status = self.child.wait().unwrap();
        let mut rest = String::new();
        self.out.read_to_string(&mut rest).unwrap();
        assert!(status.success(), "bridge-sim exit {status}: {rest}");
        rest.lines().find(|l| l.contains("bridge-sim: last command")).unwrap_or_else(|| panic!("no summary in {rest:?}")).to_string()
    }
}

/// For the udp tests that are about another fault: on a loaded test machine
/// the bridge-sim child can be descheduled for more than the default 10
/// cycles, and a `missed_frames` stop would pre-empt the fault under test.
/// (Late answers are also old ones: the echo-age rule is relaxed with it.)
const TOLERATE_LATE_ANSWERS: &str = "[runtime.supervisor]\nmax_missed_in_row = 500\nmax_echo_age = 500\n";

fn udp_run(bridge: &Bridge, duration: f64, extra: &str) -> (run::RunReport, std::path::PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("rig.toml");
    std::fs::write(
        &cfg,
        format!(
            "[runtime]\nbackend = \"udp\"\n# these tests are about the protocol, not timing: tolerate a loaded test machine\ndeadline_late = 500.0\n[runtime.udp]\nbind = \"127.0.0.1:0\"\nbridge = \"{}\"\n{}\n{extra}",
            bridge.addr,
            match &bridge.key {
                Some(k) => format!("key_file = \"{}\"", k.display()),
                None => "insecure = true".into(),
            }
        ),
    )
    .unwrap();
    let log = dir.path().join("udp.csv");
    let args = run::RunArgs { config: Some(cfg), backend: None, duration: Some(duration), ..run::RunArgs::sim(duration, log.clone()) };
    let p = run::prepare(&args).unwrap();
    assert_eq!(p.backend_kind, run::BackendKind::Udp);
    let stop = run::supervisor::StopFlag::manual();
    let r = run::execute(p, &log, &stop, false).unwrap();
    (r, log, dir)
}

fn last_command_is_safe(summary: &str) {
    assert!(summary.contains("duty=0 enable=0 safe=1"), "{summary}");
}

#[test]
fn udp_normal_run_completes() {
    let b = Bridge::start("");
    // Tolerant of a loaded CI machine: only a half-second blackout stops it.
    let (r, log, _d) = udp_run(&b, 10.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "{}", r.reason_text);
    assert_eq!(r.cycles, 10_000);
    let (h, rows) = read_log(&log);
    assert_eq!(rows.len(), 10_000);
    // The loop tracks: the flow error is small and the plate stays in range.
    let (cf, cr, ch) = (col(&h, "flow [L/s]"), col(&h, "flow_ref [L/s]"), col(&h, "h [mm]"));
    let rmse = (rows.iter().map(|r| (num(r, cf) - num(r, cr)).powi(2)).sum::<f64>() / rows.len() as f64).sqrt();
    assert!(rmse < 0.1, "flow RMSE {rmse} L/s");
    assert!(rows.iter().all(|r| (2.0..=31.0).contains(&num(r, ch))));
    assert!(r.backend.frames_ok >= 9_000, "{:?}", r.backend);
    last_command_is_safe(&summary);
}

#[test]
fn udp_with_five_percent_drops_runs_and_counts() {
    // v1, where a corrupted frame fails its CRC (under v2 it fails the MAC:
    // `v2_refuses_spoofed_replayed_and_mutated_frames`).
    let b = Bridge::start("--drop 0.05 --corrupt 0.01 --seed 3 --insecure");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "{}", r.reason_text);
    let s = r.backend;
    let missed = s.frames_missed as f64 / r.cycles as f64;
    assert!((0.03..0.25).contains(&missed), "missed fraction {missed}, {s:?}");
    assert!(s.dropped_crc > 0, "{s:?}");
    let (h, rows) = read_log(&log);
    let fresh = col(&h, "fresh");
    assert_eq!(rows.iter().filter(|r| r[fresh] == "0").count() as u64, s.frames_missed);
    last_command_is_safe(&summary);
}

/// The row at which the run stopped: it must be the last row, carry the
/// expected reason, and its command must be PWM 0 with the enable off.
fn assert_stop_row(log: &Path, reason: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let (h, rows) = read_log(log);
    let (cs, cst, cu, ce) = (col(&h, "stop_reason"), col(&h, "state"), col(&h, "u [%]"), col(&h, "enable"));
    let first = rows.iter().position(|r| r[cst] == "1").expect("a stop row");
    assert_eq!(first, rows.len() - 1, "the stop row is the last row");
    let last = &rows[first];
    assert_eq!(last[cs], reason);
    assert_eq!((num(last, cu), last[ce].as_str()), (0.0, "0"));
    assert!(rows[..first].iter().all(|r| r[ce] == "1"));
    (h, rows)
}

#[test]
fn udp_nan_sensor_stops_in_the_same_cycle() {
    let b = Bridge::start("--nan flow --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::NotFinite(run::supervisor::Channel::Flow));
    let (h, rows) = assert_stop_row(&log, "nan_flow");
    let cf = col(&h, "flow [L/s]");
    let first_nan = rows.iter().position(|r| num(r, cf).is_nan()).unwrap();
    assert_eq!(first_nan, rows.len() - 1, "stopped in the cycle the NaN arrived");
    last_command_is_safe(&summary);
}

#[test]
fn udp_height_excursion_stops_in_the_same_cycle() {
    let b = Bridge::start("--height-excursion-mm 32.5 --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::HeightHigh);
    let (h, rows) = assert_stop_row(&log, "height_high");
    let ch = col(&h, "h [mm]");
    assert_eq!(rows.iter().position(|r| num(r, ch) > 31.0).unwrap(), rows.len() - 1);
    last_command_is_safe(&summary);
}

#[test]
fn udp_stuck_sensor_stops_after_n_identical_readings() {
    let b = Bridge::start("--stuck h --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, "[runtime.supervisor]\nfrozen_cycles = 200\nmax_missed_in_row = 500\nmax_echo_age = 500\n");
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::Frozen(run::supervisor::Channel::H));
    let (h, rows) = assert_stop_row(&log, "frozen_h");
    let (ch, cfr, cn) = (col(&h, "h [mm]"), col(&h, "fresh"), col(&h, "frames"));
    // The first fresh row completing 200 identical fresh readings is the stop
    // row. Every frame counts (a row of a cycle that received two frames
    // holds the newest; once stuck, both carry the stuck value).
    let fresh: Vec<usize> = (0..rows.len()).filter(|&i| rows[i][cfr] == "1").collect();
    let mut run_len = 0;
    let mut stop_at = None;
    for w in 0..fresh.len() {
        let frames: u32 = rows[fresh[w]][cn].parse().unwrap();
        run_len = if w > 0 && rows[fresh[w]][ch] == rows[fresh[w - 1]][ch] { run_len + frames } else { 1 };
        if run_len >= 200 {
            stop_at = Some(fresh[w]);
            break;
        }
    }
    assert_eq!(stop_at, Some(rows.len() - 1));
    last_command_is_safe(&summary);
}

#[test]
fn udp_run_of_lost_frames_stops() {
    let b = Bridge::start("--lose-frames 50 --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, "[runtime.supervisor]\nmax_missed_in_row = 10\nmax_echo_age = 500\n");
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::MissedFrames);
    let (h, rows) = assert_stop_row(&log, "missed_frames");
    let cm = col(&h, "missed_in_row");
    assert_eq!(rows.iter().position(|r| num(r, cm) > 10.0).unwrap(), rows.len() - 1);
    assert_eq!(num(&rows[rows.len() - 1], cm), 11.0);
    last_command_is_safe(&summary);
}

#[test]
fn sigterm_stops_safely_with_exit_0_and_a_complete_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("sig.csv");
    // about SIGTERM: a late wake-up on a loaded machine (a deadline stop,
    // exit 1, before the signal) must not pre-empt it (as run_safety.rs)
    let cfg = dir.path().join("rig.toml");
    std::fs::write(&cfg, "[runtime]\ndeadline_late = 2000\n").unwrap();
    let mut child = testlung(&format!("run --backend sim --duration 60 --no-plots --config {} --log {}", cfg.display(), log.display()))
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while partials(dir.path()).is_empty() {
        assert!(t0.elapsed().as_secs() < 30, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    assert!(status.success(), "exit {status}");
    assert!(log.exists() && partials(dir.path()).is_empty());
    let (h, rows) = assert_stop_row(&log, "signal");
    assert!(rows.len() > 1000, "{} rows", rows.len());
    let ck = col(&h, "k");
    assert!(rows.iter().enumerate().all(|(i, r)| r[ck] == i.to_string()), "rows are complete and in order");
}

/// Talk to a bridge-sim directly: send `cmd` (seq set here), return the answer.
fn exchange(sock: &std::net::UdpSocket, addr: &str, seq: u32, duty: f32, fl: u8) -> run::udp::SensorFrame {
    let cmd = run::udp::CommandFrame { seq, timestamp_us: 0, duty, flags: fl };
    sock.send_to(&cmd.encode(), addr).unwrap();
    let mut buf = [0u8; 128];
    let (n, _) = sock.recv_from(&mut buf).expect("bridge-sim answers");
    run::udp::SensorFrame::decode(&buf[..n]).unwrap()
}

/// Issue 9 defect: bridge-sim started at `h_schedule[0]` whatever
/// `sim.h_start` said, and its watchdog zeroed a copy of the last command
/// that stepping never read (nor did the WATCHDOG bit ever reach the host).
/// Now it starts at `sim.h_start`, and after the watchdog the output is off
/// and the plate, no longer held by the coil, falls in real time.
#[test]
fn bridge_sim_starts_at_h_start_and_its_watchdog_turns_the_output_off() {
    use run::udp::flags;
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bridge.toml");
    // No noise, so heights compare exactly; 5 hPa and gravity hold the plate
    // on the lower stop once the coil lets go (docs/design.md §4).
    std::fs::write(&cfg, "[sim]\nh_start = 10.0\n[rig]\nnoise_h = 0.0\nnoise_flow = 0.0\nnoise_p = 0.0\n").unwrap();
    let bridge = Bridge::start(&format!("--config {} --watchdog-ms 50 --insecure", cfg.display()));
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(std::time::Duration::from_secs(2))).unwrap();
    let hello = exchange(&sock, &bridge.addr, 1, 0.0, flags::HELLO);
    assert!((hello.h_m as f64 - 10e-3).abs() < 1e-6, "starts at {} m, not sim.h_start = 10 mm", hello.h_m);
    // Hold the plate up with the coil (the duty that balances gravity, the
    // spring and 5 hPa at ≈ 20 mm is ≈ 0.07; 0.2 drives it to the upper stop).
    let mut seq = 2;
    let mut last = hello;
    for _ in 0..300 {
        last = exchange(&sock, &bridge.addr, seq, 0.2, flags::ENABLE);
        seq += 1;
    }
    assert!(last.h_m > 0.030, "the coil lifted the plate to {} m", last.h_m);
    assert_eq!(last.status & run::backend::status::WATCHDOG, 0);
    // Go silent. With the output off the plate falls from the upper stop
    // with the time constant d/k = 81/157 ≈ 0.52 s toward the equilibrium
    // (−m g + p A + F_c)/k ≈ −7 mm (friction opposing the fall), so it
    // reaches the lower stop after ≈ 0.52·ln(40/7) ≈ 0.9 s; wait 1.5 s.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let after = exchange(&sock, &bridge.addr, seq, 0.0, 0);
    assert_ne!(after.status & run::backend::status::WATCHDOG, 0, "the first answer after the watchdog fired reports it");
    assert!(after.h_m < 0.002, "with the output off the plate falls to the lower stop; it is at {} m", after.h_m);
    let summary = bridge.stop();
    assert!(summary.contains("watchdog 1"), "{summary}");
}

/// Issue 14: bridge-sim's numbers are bounded before it starts: a NaN
/// watchdog or fault time used to switch them off silently, a huge delay
/// panicked in a Duration conversion.
#[test]
fn bridge_sim_refuses_nan_and_huge_numbers() {
    for (opt, key) in [
        ("--watchdog-ms nan", "--watchdog-ms"),
        ("--fault-at nan", "--fault-at"),
        ("--delay-ms 1e300", "--delay-ms"),
        ("--watchdog-ms inf", "--watchdog-ms"),
        ("--height-excursion-mm nan", "--height-excursion-mm"),
    ] {
        let out = testlung(&format!("bridge-sim --listen 127.0.0.1:0 {opt}")).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{opt}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key) && err.contains("out of range"), "{opt}: {err}");
        assert!(!String::from_utf8_lossy(&out.stdout).contains("listening"), "{opt}: it started");
    }
}

// ── issue 14: the bridge's status, every frame, stale data, protocol v2 ──

/// The first row whose `status` (the OR over the cycle's frames) has `bit`.
fn first_with_status(h: &[String], rows: &[Vec<String>], bit: u16) -> Option<usize> {
    let cs = col(h, "status");
    rows.iter().position(|r| r[cs].parse::<u16>().unwrap() & bit != 0)
}

/// An emergency stop on the bridge (status SAFE) while the host commands:
/// a safe stop `bridge_safe` in the cycle the first SAFE frame arrived.
#[test]
fn udp_bridge_safe_state_is_a_safe_stop() {
    let b = Bridge::start("--e-stop --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop();
    assert_eq!(r.reason, run::supervisor::StopReason::BridgeSafe, "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "bridge_safe");
    assert_eq!(first_with_status(&h, &rows, run::backend::status::SAFE), Some(rows.len() - 1));
    assert!(rows.len() > 900, "{} rows: the fault is at 1 s", rows.len());
    assert!(summary.contains("protocol v2"), "{summary}");
}

/// The bridge hangs for 300 ms, its 100 ms watchdog cuts the output: the
/// host stops `bridge_watchdog` in the cycle the WATCHDOG frame arrived.
#[test]
fn udp_bridge_watchdog_is_a_safe_stop() {
    let b = Bridge::start("--stall-ms 300 --watchdog-ms 100 --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::BridgeWatchdog, "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "bridge_watchdog");
    assert_eq!(first_with_status(&h, &rows, run::backend::status::WATCHDOG), Some(rows.len() - 1));
    // The 300 ms without frames came right before it.
    let cm = col(&h, "missed_in_row");
    assert!(rows[rows.len() - 2][cm].parse::<u32>().unwrap() >= 200, "{:?}", rows[rows.len() - 2][cm]);
    last_command_is_safe(&summary);
}

/// SENSOR_FAULT with plausible values is a stop (`bridge_sensor_fault`).
#[test]
fn udp_bridge_sensor_fault_is_a_safe_stop() {
    let b = Bridge::start("--sensor-fault --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    let summary = b.stop_drained();
    assert_eq!(r.reason, run::supervisor::StopReason::BridgeSensorFault, "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "bridge_sensor_fault");
    assert_eq!(first_with_status(&h, &rows, run::backend::status::SENSOR_FAULT), Some(rows.len() - 1));
    last_command_is_safe(&summary);
}

/// The bridge's output stage drops out (ENABLED clear while the host
/// enables it): `bridge_enable_mismatch` in the first such cycle.
#[test]
fn udp_bridge_output_off_is_an_enable_mismatch() {
    let b = Bridge::start("--output-off --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    b.stop();
    assert_eq!(r.reason, run::supervisor::StopReason::EnableMismatch, "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "bridge_enable_mismatch");
    let (cs, cf) = (col(&h, "status"), col(&h, "fresh"));
    // From cycle 2 on (the answers to enabled commands) every fresh row
    // before the stop has ENABLED; the stop row does not.
    for r in &rows[2..rows.len() - 1] {
        if r[cf] == "1" {
            assert_ne!(r[cs].parse::<u16>().unwrap() & run::backend::status::ENABLED, 0);
        }
    }
    // (The status column is the OR over the cycle's frames: when a frame
    // from before the fault arrived in the same cycle, ENABLED shows too.)
    let last = &rows[rows.len() - 1];
    if last[col(&h, "frames")] == "1" {
        assert_eq!(last[cs].parse::<u16>().unwrap() & run::backend::status::ENABLED, 0);
    }
    assert!(rows.len() > 900);
}

/// Network jitter: one answer with h = 40 mm (outside the stroke) held back
/// and delivered together with the next, normal one. Only the newest frame
/// used to be checked, so this passed as "ok"; now the stop is `range_h`
/// in the cycle the pair arrived.
#[test]
fn udp_an_insane_frame_hidden_behind_a_normal_one_is_caught() {
    let b = Bridge::start("--glitch-h-mm 40 --fault-at 1.0");
    let (r, log, _d) = udp_run(&b, 5.0, TOLERATE_LATE_ANSWERS);
    b.stop();
    assert_eq!(r.reason, run::supervisor::StopReason::OutOfRange(run::supervisor::Channel::H), "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "range_h");
    let last = &rows[rows.len() - 1];
    let (ch, cn) = (col(&h, "h [mm]"), col(&h, "frames"));
    let h_logged = num(last, ch);
    if last[cn] != "1" {
        // The usual case: both (or, after the host was descheduled, more) in
        // one cycle; the logged (newest) height is normal.
        assert!((2.0..=31.0).contains(&h_logged), "{h_logged}");
    } else {
        // The host happened to read between the two datagrams.
        assert_eq!((last[cn].as_str(), h_logged), ("1", 40.0f32 as f64 * 1.0), "{last:?}");
    }
    assert!(rows[..rows.len() - 1].iter().all(|r| (2.0..=31.0).contains(&num(r, ch))));
}

/// Every answer 5 ms late (5 cycles at 1 kHz): stale data by the echo age
/// (default 2 cycles at 1 kHz) in the first cycle such a frame arrived.
#[test]
fn udp_delayed_frames_are_stale_data() {
    let b = Bridge::start("--delay-ms 5");
    let (r, log, _d) = udp_run(&b, 5.0, "");
    b.stop();
    assert_eq!(r.reason, run::supervisor::StopReason::StaleData, "{}", r.reason_text);
    let (h, rows) = assert_stop_row(&log, "stale_data");
    let ca = col(&h, "echo_age");
    let age = |r: &Vec<String>| r[ca].parse::<u32>().ok();
    assert!(age(&rows[rows.len() - 1]).unwrap() > 2);
    assert!(rows[..rows.len() - 1].iter().all(|r| age(r).is_none_or(|a| a <= 2)));
    assert!(rows.len() < 50, "stopped within the first cycles, not after {}", rows.len());
}

/// Protocol v2 against bridge-sim, the test in the host's seat: frames of
/// an old session, a replayed HELLO, commands without the key (v1 frames
/// with a valid CRC, v2 frames under another key) move nothing and get no
/// answer; the genuine session works.
#[test]
fn bridge_sim_v2_refuses_spoofed_and_replayed_frames() {
    use run::udp::{flags, CommandFrame, Link};
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("b.toml");
    std::fs::write(&cfg, "[rig]\nnoise_h = 0.0\nnoise_flow = 0.0\nnoise_p = 0.0\n").unwrap();
    let bridge = Bridge::start(&format!("--config {} --watchdog-ms 0", cfg.display()));
    let key = run::auth::Key::load(bridge.key.as_ref().unwrap()).unwrap();
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(std::time::Duration::from_millis(300))).unwrap();
    let mut buf = [0u8; 128];
    let recv = |link: &Link, hn: Option<&[u8; 16]>| -> Option<(run::udp::SensorFrame, [u8; 16])> {
        let mut buf = [0u8; 128];
        let (n, _) = sock.recv_from(&mut buf).ok()?;
        Some(match hn {
            Some(hn) => link.decode_hello_ack(&buf[..n], hn).unwrap(),
            None => (link.decode_sensor(&buf[..n]).unwrap(), [0; 16]),
        })
    };
    let hello = |link: &mut Link, seq: u32, hn: [u8; 16]| {
        let w = link.encode_hello(seq, 0, &hn);
        sock.send_to(w.bytes(), &bridge.addr).unwrap();
        w
    };
    // Session 1.
    let mut s1 = Link::v2(&key);
    let hn1 = [0x11u8; 16];
    let hello1 = hello(&mut s1, 1, hn1);
    let (_, bn1) = recv(&s1, Some(&hn1)).expect("HELLO answered");
    s1.start_session(&hn1, &bn1);
    let up = CommandFrame { seq: 2, timestamp_us: 0, duty: 0.5, flags: flags::ENABLE };
    let old = s1.encode_command(&up);
    sock.send_to(old.bytes(), &bridge.addr).unwrap();
    let (f, _) = recv(&s1, None).expect("session 1 works");
    assert_eq!(f.echo_seq, 2);
    // Session 2.
    let mut s2 = Link::v2(&key);
    let hn2 = [0x22u8; 16];
    hello(&mut s2, 10, hn2);
    let (f0, bn2) = recv(&s2, Some(&hn2)).expect("HELLO 2 answered");
    s2.start_session(&hn2, &bn2);
    // A command of session 1, replayed: no answer, no step.
    sock.send_to(old.bytes(), &bridge.addr).unwrap();
    assert!(recv(&s2, None).is_none(), "a command of the old session was answered");
    // The old HELLO, replayed: refused (no new session, no answer).
    sock.send_to(hello1.bytes(), &bridge.addr).unwrap();
    assert!(sock.recv_from(&mut buf).is_err(), "a replayed HELLO was answered");
    // Without the key: a v1 command with a valid CRC, a v2 command under another key.
    let v1 = CommandFrame { seq: 11, timestamp_us: 0, duty: 1.0, flags: flags::ENABLE };
    sock.send_to(&v1.encode(), &bridge.addr).unwrap();
    let mut forger = Link::v2(&run::auth::Key::from_bytes(&[9u8; 32]).unwrap());
    forger.start_session(&hn2, &bn2);
    sock.send_to(forger.encode_command(&v1).bytes(), &bridge.addr).unwrap();
    assert!(sock.recv_from(&mut buf).is_err(), "a frame without the key was answered");
    // The genuine session 2 still works, and the plate has not moved.
    sock.send_to(s2.encode_command(&CommandFrame { seq: 11, timestamp_us: 0, duty: 0.0, flags: 0 }).bytes(), &bridge.addr).unwrap();
    let (f1, _) = recv(&s2, None).expect("session 2 works");
    assert_eq!(f1.echo_seq, 11);
    assert!((f1.h_m - f0.h_m).abs() < 1e-4, "the rig moved under forged commands: {} → {}", f0.h_m, f1.h_m);
    let summary = bridge.stop();
    assert!(summary.contains("replayed hellos 1"), "{summary}");
    assert!(summary.contains("commands 4,"), "{summary}");
}

/// A run with a key file readable by others is refused before anything is
/// activated, naming the key and the mode (and never printing the key);
/// without a key and without `insecure` it is refused too.
#[test]
fn udp_key_file_is_checked_and_v1_needs_insecure() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let secret = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";
    std::fs::write(dir.path().join("k"), secret).unwrap();
    std::fs::set_permissions(dir.path().join("k"), std::fs::Permissions::from_mode(0o644)).unwrap();
    for (extra, needles) in [
        ("key_file = \"k\"\n", vec!["runtime.udp.key_file", "mode 0644", "chmod 600"]),
        ("", vec!["runtime.udp.key_file", "insecure"]),
    ] {
        let cfg = dir.path().join("c.toml");
        std::fs::write(&cfg, format!("[runtime]\nbackend = \"udp\"\n[runtime.udp]\nbind = \"127.0.0.1:0\"\nbridge = \"127.0.0.1:9\"\n{extra}")).unwrap();
        let log = dir.path().join("u.csv");
        let args = run::RunArgs { config: Some(cfg), backend: None, ..run::RunArgs::sim(1.0, log.clone()) };
        let p = run::prepare(&args).unwrap();
        let e = format!("{:#}", run::execute(p, &log, &run::supervisor::StopFlag::manual(), false).unwrap_err());
        for n in needles {
            assert!(e.contains(n), "{e}");
        }
        assert!(!e.contains(secret) && !e.contains("00112233"), "{e}");
        assert!(partials(dir.path()).is_empty(), "nothing left behind");
    }
}
