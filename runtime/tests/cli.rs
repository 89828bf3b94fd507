//! The command line fails loudly and cleanly: bad configurations give a
//! clear message naming the key and a non-zero exit, never a panic.

use std::process::Command;

fn testlung() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testlung"))
}

fn run_with_config(toml: &str, extra: &[&str]) -> (i32, String, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, toml).expect("write");
    let out = testlung()
        .args(["simulate", "--duration", "0.5", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(extra)
        .output()
        .expect("spawn");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn assert_clean_failure(code: i32, err: &str, needles: &[&str]) {
    assert_eq!(code, 2, "exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
}

#[test]
fn unknown_key_is_named() {
    let (code, _, err) = run_with_config("[lung]\ncompliancy = 0.02\n", &[]);
    assert_clean_failure(code, &err, &["lung.compliancy", "compliance"]);
}

#[test]
fn negative_compliance_is_refused_with_the_range() {
    let (code, _, err) = run_with_config("[lung]\ncompliance = -0.015\n", &[]);
    assert_clean_failure(code, &err, &["lung.compliance", "allowed"]);
}

#[test]
fn effort_longer_than_the_breath_is_refused() {
    let (code, _, err) = run_with_config("[effort]\nt_insp = 2.5\nt_exp = 2.0\n", &[]);
    assert_clean_failure(code, &err, &["T_i + T_e", "1/f_mus"]);
}

#[test]
fn set_point_outside_the_working_range_is_refused() {
    let (code, _, err) = run_with_config("[reference]\nh_schedule = [[0, 40.0]]\n", &[]);
    assert_clean_failure(code, &err, &["h_schedule", "working range"]);
}

#[test]
fn missing_config_file_and_bad_override() {
    let out = testlung().args(["simulate", "--config", "/nonexistent/x.toml"]).output().expect("spawn");
    assert_clean_failure(out.status.code().unwrap_or(-1), &String::from_utf8_lossy(&out.stderr), &["/nonexistent/x.toml"]);
    let out = testlung().args(["simulate", "--set", "rig.friction=lots", "--duration", "0.1"]).output().expect("spawn");
    assert_clean_failure(out.status.code().unwrap_or(-1), &String::from_utf8_lossy(&out.stderr), &["rig.friction"]);
}

#[test]
fn replay_that_needs_too_much_stroke_is_refused_before_the_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = dir.path().join("big.csv");
    // 1 L/s for 2 s, then rest up to 70 s: 2 L, even scaled by 1/3 far more than the 0.36 L usable
    let mut s = String::from("t,flow\n");
    for i in 0..=7000 {
        s += &format!("{},{}\n", i as f64 * 0.01, if i <= 200 { 1.0 } else { 0.0 });
    }
    std::fs::write(&f, s).expect("write");
    let out = testlung().args(["experiment", "replay", "--flow"]).arg(&f).arg("--out").arg(dir.path()).output().expect("spawn");
    assert_clean_failure(out.status.code().unwrap_or(-1), &String::from_utf8_lossy(&out.stderr), &["needs", "L of stroke"]);
}

#[test]
fn simulate_writes_trace_metrics_and_plots() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = testlung()
        .args(["simulate", "--duration", "8", "--out"])
        .arg(dir.path())
        .output()
        .expect("spawn");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["trace.csv", "metrics.json", "flow_height.svg", "flow_height.png", "breath.svg", "breath.png"] {
        let p = dir.path().join(f);
        assert!(p.metadata().map(|m| m.len() > 100).unwrap_or(false), "{f} missing or empty");
    }
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["breaths_scored"], 2);
    assert!(m["flow_rmse_lps"].as_f64().unwrap() < 0.1);
    let trace = std::fs::read_to_string(dir.path().join("trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 8001);
}

/// A negative number is read as the option's value and refused with its
/// range (not as an unknown option); an unknown preset names `--patient`.
#[test]
fn negative_values_and_presets_on_the_command_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = testlung().args(["simulate", "--duration", "-1", "--out"]).arg(dir.path()).output().expect("spawn");
    assert_clean_failure(o.status.code().unwrap_or(-1), &String::from_utf8_lossy(&o.stderr), &["--duration -1 is out of range: allowed 0 < S ≤ 1e7 s"]);
    let o = testlung().args(["simulate", "--patient", "Normal_Adult", "--out"]).arg(dir.path()).output().expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_clean_failure(o.status.code().unwrap_or(-1), &err, &["--patient: patient: unknown patient preset `Normal_Adult`", "normal_adult"]);
    assert!(!err.contains("config file"), "{err}");
}

#[test]
fn config_prints_a_file_that_loads_back() {
    let out = testlung().arg("config").output().expect("spawn");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let (code, out, err) = run_with_config(&text, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("note:"), "{out}");
    // the dump with only the preset changed runs the file's values (later
    // keys override); the note says which, with the preset's values
    let edited = text.replacen("patient = \"paper\"", "patient = \"normal_adult\"", 1).replacen("size = \"paper\"", "size = \"adult\"", 1);
    assert_ne!(edited, text);
    let (code, out, err) = run_with_config(&edited, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("note:") && out.contains("patient = \"normal_adult\" is overridden"), "{out}");
    assert!(out.contains("lung.compliance = 0.015 (preset: 0.05)") && out.contains("lung.resistance = 1 (preset: 5)"), "{out}");
    // a file that names the preset and sets only other keys: no note
    let (code, out, err) = run_with_config("patient = \"normal_adult\"\n[rig]\nsize = \"adult\"\n[sim]\nts = 0.001\n", &[]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("note:"), "{out}");
}

/// `testlung simulate | head` and `testlung run | head` (issues 14, 15): a
/// stdout closed by its reader must not panic the command (exit 101) nor
/// lose its files; the command ends with its own exit code.
#[test]
fn a_closed_stdout_is_not_a_panic() {
    for args in [
        vec!["simulate", "--duration", "2"],
        vec!["run", "--backend", "sim", "--duration", "0.5", "--no-rt", "--no-plots"],
    ] {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut cmd = testlung();
        cmd.args(&args);
        if args[0] == "simulate" {
            cmd.arg("--out").arg(dir.path().join("out"));
        } else {
            cmd.arg("--log").arg(dir.path().join("run.csv"));
        }
        // A pipe whose read end is closed before the command writes to it.
        let mut child = cmd.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().expect("spawn");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        if args[0] == "simulate" {
            assert!(dir.path().join("out/trace.csv").exists(), "{args:?}: the trace was lost");
        } else {
            assert!(dir.path().join("run.csv").exists(), "{args:?}: the log was lost");
        }
    }
}

/// `testlung run` checks the patient against the rig before the backend is
/// activated (no log is created), and loads a scenario before the run.
#[test]
fn run_refuses_a_patient_the_rig_cannot_hold_before_activation() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = dir.path().join("rig.toml");
    std::fs::write(&cfg, "patient = \"normal_adult\"\n").expect("write");
    let log = dir.path().join("run.csv");
    let out = testlung()
        .args(["run", "--backend", "sim", "--duration", "1", "--config"])
        .arg(&cfg)
        .arg("--log")
        .arg(&log)
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("rig.size") && err.contains("L of plate volume"), "{err}");
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains("run.csv")), "no log before the check");
    // a scenario with an unknown key is refused the same way, before the run
    std::fs::write(dir.path().join("s.toml"), "[[event]]\nt = 0.1\nset = { \"lung.nonsense\" = 1 }\n").expect("write");
    std::fs::write(&cfg, "scenario = \"s.toml\"\n").expect("write");
    let out = testlung().args(["run", "--backend", "sim", "--duration", "1", "--config"]).arg(&cfg).arg("--log").arg(&log).output().expect("spawn");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("lung.nonsense") && err.contains("event 1"), "{err}");
}

#[test]
fn patients_lists_every_preset_with_its_rig() {
    let out = testlung().arg("patients").output().expect("spawn");
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for p in testlung::patient::PRESETS {
        assert!(text.lines().any(|l| l.starts_with(p.name) && l.contains(p.rig.name())), "{}: {text}", p.name);
    }
}

/// `--rate` is bounded by what the core's step allows (Ts 0.1 … 10 ms), with
/// the reason, before anything runs; both edges are accepted.
#[test]
fn run_rate_outside_100_to_10000_hz_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (rate, ok) in [("50", false), ("99.9", false), ("20000", false), ("nan", false), ("100", true), ("10000", true)] {
        let out = testlung()
            .args(["run", "--backend", "sim", "--duration", "0.05", "--rate", rate, "--log"])
            .arg(dir.path().join(format!("r{rate}.csv")))
            .output()
            .expect("spawn");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{err}");
        if ok {
            assert_eq!(out.status.code(), Some(0), "--rate {rate}: {err}");
        } else {
            assert_eq!(out.status.code(), Some(2), "--rate {rate}: {err}");
            assert!(err.contains("runtime.rate") && err.contains("100 … 10000 Hz") && err.contains("Ts"), "--rate {rate}: {err}");
        }
    }
}

/// `run --experiment identification` ends like `testlung identify` on its
/// log: a fit that fails its checks (here: 2 s, far too short for the
/// protocol) is an error naming the failed check, the attempt is in the
/// report, and no params.toml is written (the whole protocol passes:
/// `run_identification.rs`).
#[test]
fn a_failed_identification_run_is_an_error_without_params() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = dir.path().join("id.csv");
    let o = testlung()
        .args(["run", "--backend", "sim", "--experiment", "identification", "--duration", "2", "--no-rt", "--no-plots", "--log"])
        .arg(&log)
        .output()
        .expect("spawn");
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_clean_failure(o.status.code().unwrap_or(-1), &err, &["the fit failed", "outside the physical range", "no params.toml was written"]);
    assert!(out.contains("FAILED:") && out.contains("Levenberg"), "{out}");
    let report = dir.path().join("id_report");
    assert!(report.join("report.md").exists() && report.join("fit.json").exists());
    assert!(!report.join("params.toml").exists());
}

/// `--ideal-rig` describes the rig to the 2-DOF controller too: its preview
/// and friction compensation follow the rig (no delay, no friction), unless
/// given. Measured on 10 s of the default patient: matched ≈ 0.0025 L/s; the
/// default rig's keys (1 step, 2 N) given explicitly, on the command line or
/// in a configuration file, are kept and track ≈ 5× worse on the ideal rig.
#[test]
fn the_ideal_rig_matches_the_two_dof_keys_unless_given() {
    let rmse = |extra: &[&str], config: Option<&str>| -> f64 {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut cmd = testlung();
        cmd.args(["simulate", "--ideal-rig", "--controller", "hinf-2dof", "--duration", "10", "--out"]).arg(dir.path().join("out"));
        if let Some(toml) = config {
            let cfg = dir.path().join("c.toml");
            std::fs::write(&cfg, toml).expect("write");
            cmd.arg("--config").arg(&cfg);
        }
        let out = cmd.args(extra).output().expect("spawn");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/metrics.json")).unwrap()).unwrap();
        m["flow_rmse_lps"].as_f64().unwrap()
    };
    let matched = rmse(&[], None);
    assert!(matched < 0.004, "ideal rig, matched keys: {matched} L/s");
    let given = rmse(&["--set", "control.ff_lead=1", "--set", "control.friction_comp=2"], None);
    assert!(given > 3.0 * matched, "given keys {given} vs matched {matched} L/s");
    let from_file = rmse(&[], Some("[control]\nff_lead = 1\nfriction_comp = 2\n"));
    assert_eq!(from_file, given, "keys from a configuration file are kept as from --set");
    // a delay the preview cannot follow is refused, naming the key and its range
    let out = testlung()
        .args(["simulate", "--ideal-rig", "--set", "rig.delay_steps=500", "--duration", "1", "--out"])
        .arg(tempfile::tempdir().unwrap().path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("control.ff_lead") && err.contains("0 … 100"), "{err}");
}
