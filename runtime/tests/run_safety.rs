//! The runtime's safety contract (issue 14, the parts done so far): every
//! terminating signal is a safe stop, a stall is a deadline stop, a crash
//! leaves only complete rows, two runs on one log cannot mix, a run that
//! ends while arming is not a success, and the log target is checked before
//! anything is activated. Each test checks from the log that the stop came
//! in the promised cycle with PWM 0.

use std::path::{Path, PathBuf};

mod common;

use common::partials;
use testlung_runtime::run;

/// The child-process entry (see `common::child_main`).
#[test]
fn child_entry() {
    common::child_main();
}

/// `testlung <line>` as a child, with stdout discarded and stderr captured.
fn testlung(line: &str) -> std::process::Command {
    let mut c = common::testlung(line);
    c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
    c
}

/// Start a 60 s sim run logging into `dir`, wait until its loop has run
/// `after_ms`, and return the child.
fn start_run(dir: &Path, after_ms: u64) -> (std::process::Child, PathBuf) {
    start_run_with(dir, after_ms, "")
}

/// [`start_run`] with a `[runtime]` configuration (e.g. a deadline monitor
/// relaxed for tests about something else on a loaded machine).
fn start_run_with(dir: &Path, after_ms: u64, runtime_toml: &str) -> (std::process::Child, PathBuf) {
    let log = dir.join("run.csv");
    let cfg = dir.join("rig.toml");
    std::fs::write(&cfg, format!("[runtime]\n{runtime_toml}")).unwrap();
    let child =
        testlung(&format!("run --backend sim --duration 60 --no-plots --no-rt --config {} --log {}", cfg.display(), log.display()))
            .spawn()
            .unwrap();
    let t0 = std::time::Instant::now();
    while partials(dir).is_empty() {
        assert!(t0.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(after_ms));
    (child, log)
}

/// Header and rows of a log; every row must have the header's field count.
fn read_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.ends_with('\n'), "the last row of {} is cut", path.display());
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().expect("a header").split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {i} of {} is incomplete", path.display());
    }
    (header, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The last row is the only stop row, with `reason`, PWM 0 and enable off;
/// rows are complete and numbered 0, 1, 2, …
fn assert_safe_stop(log: &Path, reason: &str) -> usize {
    let (h, rows) = read_rows(log);
    let (cs, cst, cu, ce, ck) = (col(&h, "stop_reason"), col(&h, "state"), col(&h, "u [%]"), col(&h, "enable"), col(&h, "k"));
    assert!(rows.iter().enumerate().all(|(i, r)| r[ck] == i.to_string()), "rows in order");
    let first = rows.iter().position(|r| r[cst] == "1").expect("a stop row");
    assert_eq!(first, rows.len() - 1, "the stop row is the last row");
    let last = &rows[first];
    assert_eq!(last[cs], reason);
    assert_eq!((last[cu].parse::<f64>().unwrap(), last[ce].as_str()), (0.0, "0"), "PWM 0, enable off");
    rows.len()
}

#[test]
fn every_terminating_signal_is_a_safe_stop() {
    for (sig, name) in [(libc::SIGHUP, "SIGHUP"), (libc::SIGQUIT, "SIGQUIT"), (libc::SIGUSR1, "SIGUSR1"), (libc::SIGUSR2, "SIGUSR2"), (libc::SIGPIPE, "SIGPIPE")] {
        let dir = tempfile::tempdir().unwrap();
        // the test is about signals: a late wake-up on a loaded 2-core machine
        // (it happened once, 20 ms) must not pre-empt the signal under test
        let (child, log) = start_run_with(dir.path(), 500, "deadline_late = 2000\n");
        unsafe { libc::kill(child.id() as i32, sig) };
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{name}: exit {} ({})", out.status, String::from_utf8_lossy(&out.stderr));
        assert!(partials(dir.path()).is_empty(), "{name}: the log was renamed");
        let n = assert_safe_stop(&log, "signal");
        assert!(n > 100, "{name}: {n} rows");
    }
}

/// SIGKILL cannot be caught: the `.partial` must then hold a synced header
/// and only complete rows, at most FLUSH_EVERY (100 ms) behind the loop.
#[test]
fn sigkill_leaves_a_partial_log_of_complete_rows() {
    let dir = tempfile::tempdir().unwrap();
    // about SIGKILL: a late wake-up on a loaded machine (a deadline stop
    // within the 2 s, which renames the log) must not pre-empt it
    let (mut child, _log) = start_run_with(dir.path(), 2000, "deadline_late = 2000\n");
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    let _ = child.wait();
    let p = partials(dir.path());
    assert_eq!(p.len(), 1, "{p:?}");
    let (h, rows) = read_rows(&p[0]);
    assert!(h[0].starts_with("t [s]"));
    let ck = col(&h, "k");
    assert!(rows.iter().enumerate().all(|(i, r)| r[ck] == i.to_string()), "rows in order");
    // ≈ 2 s of a 1 kHz loop ran; all but the last ≤ 100 ms must be there.
    assert!(rows.len() > 1500, "{} rows after ≈ 2 s", rows.len());
}

/// A 2 s SIGSTOP stall: the loop must not run its missed cycles back to back
/// with the output enabled; the first cycle after it is a deadline stop.
#[test]
fn a_stall_is_a_deadline_stop() {
    let dir = tempfile::tempdir().unwrap();
    let (child, log) = start_run(dir.path(), 500);
    unsafe { libc::kill(child.id() as i32, libc::SIGSTOP) };
    std::thread::sleep(std::time::Duration::from_millis(2000));
    unsafe { libc::kill(child.id() as i32, libc::SIGCONT) };
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success(), "a deadline stop is not a success");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("deadline"), "{err}");
    let n = assert_safe_stop(&log, "deadline_late");
    // Stopped in the first cycle after the stall, not ≈ 2000 cycles later.
    let (h, rows) = read_rows(&log);
    let cw = col(&h, "wake_latency [us]");
    let late: Vec<usize> = (0..n).filter(|&i| rows[i][cw].parse::<f64>().unwrap() > 1e6).collect();
    assert_eq!(late, vec![n - 1], "the one cycle that woke > 1 s late is the stop cycle");
}

/// Two runs on one `--log` at the same time: each writes its own temporary
/// file; the log under the final name is one whole run, not a mix.
#[test]
fn two_runs_on_one_log_path_do_not_mix() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("same.csv");
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let log = log.clone();
            std::thread::spawn(move || {
                let p = run::prepare(&run::RunArgs::sim(3.0, log.clone())).unwrap();
                run::execute_paced(p, &log, &run::supervisor::StopFlag::manual(), false, Some(10_000)).unwrap()
            })
        })
        .collect();
    for h in handles {
        let r = h.join().unwrap();
        assert_eq!(r.reason, run::supervisor::StopReason::Completed);
        assert_eq!(r.log.rows, 3000);
    }
    assert_eq!(assert_safe_stop(&log, "completed"), 3000);
    assert!(partials(dir.path()).is_empty());
}

/// A duration that ends before the plate was armed: the experiment never
/// ran, so the run is not `completed` (a fault, non-zero exit in `run`).
#[test]
fn a_run_that_ends_while_arming_is_reported_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("low.toml");
    // 0.5 mm: below the 2 mm working range; the 5 mm/s ramp to 16.6 mm takes ≈ 3.2 s.
    std::fs::write(&cfg, "[sim]\nh_start = 0.5\n").unwrap();
    let log = dir.path().join("arm.csv");
    let mut args = run::RunArgs::sim(1.0, log.clone());
    args.config = Some(cfg);
    let p = run::prepare(&args).unwrap();
    let r = run::execute_paced(p, &log, &run::supervisor::StopFlag::manual(), false, Some(10_000)).unwrap();
    assert_eq!(r.reason, run::supervisor::StopReason::EndedDuringArming, "{}", r.reason_text);
    assert!(r.reason.is_fault());
    assert_safe_stop(&log, "ended_during_arming");
}

/// The log target is checked before anything is activated: a directory (or
/// `/`) is refused at once, naming the path, instead of after the run.
#[test]
fn a_log_that_cannot_be_written_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    for target in [dir.path().to_path_buf(), PathBuf::from("/"), dir.path().join("no/such/dir/run.csv")] {
        let p = run::prepare(&run::RunArgs::sim(600.0, target.clone())).unwrap();
        let t0 = std::time::Instant::now();
        let e = run::execute(p, &target, &run::supervisor::StopFlag::manual(), false).unwrap_err().to_string();
        assert!(t0.elapsed().as_secs_f64() < 5.0, "refused only after {:?}", t0.elapsed());
        assert!(e.contains("--log"), "{e}");
    }
}

/// A week at 10 kHz (both allowed) used to abort on a 48 GB allocation of
/// per-cycle timing after the backend was active. Timing is now a
/// fixed-size histogram; what remains is the log's disk space, checked
/// before anything is activated: refused at once with the needed and the
/// free space (unless the disk really has ≈ 2.4 TB free).
#[test]
fn a_week_at_10_khz_is_checked_against_the_disk_not_aborted() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("week.csv");
    let mut args = run::RunArgs::sim(604_800.0, log.clone());
    args.rate = Some(10_000.0);
    let p = run::prepare(&args).unwrap();
    assert_eq!(p.cycles, 6_048_000_000);
    let t0 = std::time::Instant::now();
    match run::execute(p, &log, &run::supervisor::StopFlag::manual(), false) {
        Err(e) => {
            let e = e.to_string();
            assert!(e.contains("MB free") && e.contains("6048000000 rows"), "{e}");
        }
        Ok(r) => panic!("a week-long run cannot have finished: {:?}", r.reason),
    }
    assert!(t0.elapsed().as_secs_f64() < 5.0);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing left behind");
}

// ── every frame checked, the bridge's status honoured (deterministic) ────

use run::backend::{status, Backend, BackendError, BackendStats, PwmCommand, Reading, Truth};

/// The sim backend with a scripted fault at cycle `at`: an extra frame
/// handed to the supervisor before the cycle's reading (as a UDP burst
/// does), and/or a change to the reading itself.
struct Scripted {
    inner: Box<dyn Backend + Send>,
    k: u64,
    at: u64,
    earlier: Option<fn(Reading) -> Reading>,
    newest: Option<fn(Reading) -> Reading>,
}

impl Backend for Scripted {
    fn name(&self) -> &'static str {
        "scripted"
    }
    fn configure(&mut self, ts: f64) -> Result<(), BackendError> {
        self.inner.configure(ts)
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        self.inner.activate()
    }
    fn read(&mut self, t: f64) -> Result<Reading, BackendError> {
        self.read_each(t, &mut |_| {})
    }
    fn read_each(&mut self, t: f64, earlier: &mut dyn FnMut(&Reading)) -> Result<Reading, BackendError> {
        let r = self.inner.read(t)?;
        let k = self.k;
        self.k += 1;
        if k == self.at {
            if let Some(f) = self.earlier {
                earlier(&f(r));
            }
            if let Some(f) = self.newest {
                return Ok(f(r));
            }
        }
        Ok(r)
    }
    fn write(&mut self, c: &PwmCommand) -> Result<(), BackendError> {
        self.inner.write(c)
    }
    fn safe_stop(&mut self) -> Result<(), BackendError> {
        self.inner.safe_stop()
    }
    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.inner.deactivate()
    }
    fn stats(&self) -> BackendStats {
        self.inner.stats()
    }
    fn truth(&self) -> Option<Truth> {
        self.inner.truth()
    }
}

/// Run 2 s of the sim loop with the scripted fault at cycle 500; the stop
/// must come in exactly that cycle with PWM 0 and the enable off, every
/// earlier cycle enabled.
fn scripted_stop(earlier: Option<fn(Reading) -> Reading>, newest: Option<fn(Reading) -> Reading>, reason: &str) -> Vec<Vec<String>> {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("s.csv");
    let mut p = run::prepare(&run::RunArgs::sim(2.0, log.clone())).unwrap();
    let inner = std::mem::replace(&mut p.backend, Box::new(run::sim::SimBackend::new(p.params.rig, 0.0, run::sim::PressureSource::Constant(0.0))));
    p.backend = Box::new(Scripted { inner, k: 0, at: 500, earlier, newest });
    let r = run::execute_paced(p, &log, &run::supervisor::StopFlag::manual(), false, Some(10_000)).unwrap();
    assert_eq!(r.reason.code(), reason, "{}", r.reason_text);
    assert_eq!(assert_safe_stop(&log, reason), 501, "stopped in cycle 500");
    let (h, rows) = read_rows(&log);
    let ce = col(&h, "enable");
    assert!(rows[..500].iter().all(|r| r[ce] == "1"));
    rows
}

/// An insane frame (h = 40 mm, beyond the stroke) followed at once by a
/// normal one: caught in that cycle, though the logged (newest) one is normal.
#[test]
fn an_insane_frame_before_a_normal_one_stops_in_its_cycle() {
    let rows = scripted_stop(Some(|r| Reading { sensors: run::backend::Sensors { h_m: 0.040, ..r.sensors }, ..r }), None, "range_h");
    // The logged reading of the stop cycle is the normal (newest) one.
    let h_mm: f64 = rows[500][header_index("h [mm]")].parse().unwrap();
    assert!((2.0..=31.0).contains(&h_mm), "{h_mm}");
}

fn header_index(name: &str) -> usize {
    run::log::header().split(',').position(|c| c == name).unwrap()
}

/// A SENSOR_FAULT frame followed at once by a normal one.
#[test]
fn a_sensor_fault_frame_before_a_normal_one_stops_in_its_cycle() {
    scripted_stop(Some(|r| Reading { status: status::SENSOR_FAULT, ..r }), None, "bridge_sensor_fault");
}

/// SAFE, WATCHDOG, an ENABLED that contradicts the command, a stale frame.
#[test]
fn bridge_status_and_stale_frames_stop_in_their_cycle() {
    scripted_stop(None, Some(|r| Reading { status: status::SAFE, ..r }), "bridge_safe");
    scripted_stop(None, Some(|r| Reading { status: status::WATCHDOG, ..r }), "bridge_watchdog");
    scripted_stop(None, Some(|r| Reading { status: 0, echo_enable: Some(true), ..r }), "bridge_enable_mismatch");
    // 1 kHz: the largest echo age is 2 cycles.
    scripted_stop(None, Some(|r| Reading { echo_age: Some(3), ..r }), "stale_data");
}

/// A full disk mid-run (RLIMIT_FSIZE of 300 kB on the child: its writes
/// beyond fail with EFBIG, as on a full filesystem): a safe stop
/// `log_write`, the report still printed with PWM 0 and the enable off, a
/// non-zero exit, and the `.partial` kept with only complete rows.
#[test]
fn a_full_disk_mid_run_is_a_safe_stop_with_the_report_printed() {
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("full.csv");
    // about the disk, not timing: a loaded test machine must not stop it first (deadline_late)
    let cfg = dir.path().join("tolerant.toml");
    std::fs::write(&cfg, "[runtime]\ndeadline_late = 2000\n").unwrap();
    let mut c = common::testlung(&format!("run --backend sim --duration 30 --no-plots --no-rt --config {} --log {}", cfg.display(), log.display()));
    c.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(|| {
            let lim = libc::rlimit { rlim_cur: 300_000, rlim_max: 300_000 };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            // SIGXFSZ at its default (terminate): the binary must ignore it itself
            libc::signal(libc::SIGXFSZ, libc::SIG_DFL);
            Ok(())
        });
    }
    let t0 = std::time::Instant::now();
    let out = c.output().unwrap();
    assert!(t0.elapsed().as_secs() < 20, "it ran {:?}: the failure did not stop it", t0.elapsed());
    let (so, se) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success(), "{so}\n{se}");
    assert!(so.contains("stop: log_write"), "{so}\n{se}");
    assert!(so.contains("last command duty 0 %, enable false"), "{so}");
    assert!(so.contains("log INCOMPLETE"), "{so}");
    assert!(se.contains("could not be written"), "{se}");
    assert!(!log.exists());
    let p = partials(dir.path());
    assert_eq!(p.len(), 1, "{p:?}");
    let (_, rows) = read_rows(&p[0]);
    assert!(rows.len() > 100, "{} rows", rows.len());
    assert!(std::fs::metadata(&p[0]).unwrap().len() <= 300_000);
}

/// The sim loop under a random sequence of frame faults (an earlier frame
/// and/or the cycle's reading replaced by a faulty one, or nothing): never
/// a panic, the stop comes in the first cycle that carried a faulty frame,
/// and no cycle at or after it has the enable on (checked from the log and
/// from the commands the backend received).
struct Sequenced {
    inner: Box<dyn Backend + Send>,
    k: usize,
    plan: Vec<(u8, u8)>,
    writes: std::sync::Arc<std::sync::Mutex<Vec<PwmCommand>>>,
}

/// Fault palette: 0 = none; 1… a faulty frame of one kind.
fn faulty(kind: u8, r: Reading) -> Reading {
    use run::backend::Sensors;
    match kind {
        1 => Reading { sensors: Sensors { h_m: 0.040, ..r.sensors }, ..r },
        2 => Reading { sensors: Sensors { flow_m3ps: f64::NAN, ..r.sensors }, ..r },
        3 => Reading { status: status::SENSOR_FAULT, ..r },
        4 => Reading { status: status::WATCHDOG, ..r },
        5 => Reading { status: status::SAFE, ..r },
        6 => Reading { echo_age: Some(50), ..r },
        7 => Reading { sensors: Sensors { p_aw_pa: 1e9, ..r.sensors }, ..r },
        _ => r,
    }
}
const KINDS: u8 = 8;

impl Backend for Sequenced {
    fn name(&self) -> &'static str {
        "sequenced"
    }
    fn configure(&mut self, ts: f64) -> Result<(), BackendError> {
        self.inner.configure(ts)
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        self.inner.activate()
    }
    fn read(&mut self, t: f64) -> Result<Reading, BackendError> {
        self.read_each(t, &mut |_| {})
    }
    fn read_each(&mut self, t: f64, earlier: &mut dyn FnMut(&Reading)) -> Result<Reading, BackendError> {
        let r = self.inner.read(t)?;
        let (e, n) = self.plan.get(self.k).copied().unwrap_or((0, 0));
        self.k += 1;
        if e != 0 {
            earlier(&faulty(e, r));
        }
        Ok(faulty(n, r))
    }
    fn write(&mut self, c: &PwmCommand) -> Result<(), BackendError> {
        self.writes.lock().unwrap().push(*c);
        self.inner.write(c)
    }
    fn safe_stop(&mut self) -> Result<(), BackendError> {
        self.inner.safe_stop()
    }
    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.inner.deactivate()
    }
    fn truth(&self) -> Option<Truth> {
        self.inner.truth()
    }
}

mod prop {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        #[test]
        fn no_cycle_enabled_at_or_after_a_faulty_frame(
            plan in proptest::collection::vec((prop_oneof![6 => Just(0u8), 1 => 1..KINDS], prop_oneof![6 => Just(0u8), 1 => 1..KINDS]), 1..300)
        ) {
            let dir = tempfile::tempdir().unwrap();
            let log = dir.path().join("p.csv");
            let mut p = run::prepare(&run::RunArgs::sim(0.3, log.clone())).unwrap();
            let inner = std::mem::replace(&mut p.backend, Box::new(run::sim::SimBackend::new(p.params.rig, 0.0, run::sim::PressureSource::Constant(0.0))));
            let writes = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            let first_fault = plan.iter().position(|&(e, n)| e != 0 || n != 0);
            p.backend = Box::new(Sequenced { inner, k: 0, plan, writes: writes.clone() });
            let r = run::execute_paced(p, &log, &run::supervisor::StopFlag::manual(), false, Some(10_000)).unwrap();
            let w = writes.lock().unwrap();
            match first_fault {
                Some(k) => {
                    prop_assert!(r.reason.is_fault(), "{:?}", r.reason);
                    prop_assert_eq!(w.len(), k + 1, "stopped in the first faulty cycle");
                }
                None => prop_assert_eq!(r.reason, run::supervisor::StopReason::Completed),
            }
            prop_assert!(w[..w.len() - 1].iter().all(|c| c.enable));
            prop_assert_eq!(*w.last().unwrap(), PwmCommand::SAFE);
            let (h, rows) = read_rows(&log);
            let (ce, cst) = (col(&h, "enable"), col(&h, "state"));
            prop_assert_eq!(rows.len(), w.len());
            prop_assert!(rows.iter().all(|r| !(r[ce] == "1" && r[cst] == "1")), "enable on in a stopped cycle");
        }
    }
}
