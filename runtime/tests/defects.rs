//! Issue 9, item 5: one test per defect, each written before its fix and
//! seen failing on the unchanged code (see the commit messages).
//! - the controller file: one spelling of `matchdc`, a file that states its
//!   format and units and cannot be mistaken for a configuration;
//! - `simulate`/`experiment` decide from the parsed document, not the text;
//! - the `[runtime…]` keys: printed by `testlung config`, checked against a
//!   finite range, errors naming the right section;
//! - floats shown to the user without the SI round-trip artefact.

use std::path::Path;
use std::process::Output;

mod cli_support;
use cli_support::{assert_refused, stderr, synthesize_into, testlung};



fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into()
}



// ── defect: controller.toml ───────────────────────────────────────────────

#[test]
fn controller_file_states_format_and_units_and_spells_matchdc_like_the_config() {
    let dir = tempfile::tempdir().unwrap();
    let text = synthesize_into(dir.path());
    let doc: toml::Table = text.parse().expect("controller.toml is TOML");
    assert_eq!(doc.get("format").and_then(|v| v.as_str()), Some("testlung-controller/1"), "{text}");
    assert!(doc.get("units").and_then(|v| v.as_str()).is_some_and(|u| u.starts_with("SI")), "{text}");
    // No section a configuration file uses (they hold clinical units there).
    for section in ["plant", "control", "lung", "rig", "reference", "sim", "effort"] {
        assert!(!doc.contains_key(section), "controller.toml has a [{section}] section: {text}");
    }
    // The reduction is spelled as in the configuration and on the command line.
    let reduction = doc["design"]["reduction"].as_str().expect("design.reduction");
    assert_eq!(reduction, "matchdc");
    let printed = stdout(&testlung().arg("config").output().unwrap());
    assert!(printed.contains(&format!("reduction = \"{reduction}\"")), "{printed}");
    // And `--reduce` takes the same word.
    let o = testlung().args(["synthesize", "--no-plot", "--reduce", reduction, "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn simulate_reads_what_synthesize_writes_and_refuses_old_or_config_like_files() {
    let dir = tempfile::tempdir().unwrap();
    let text = synthesize_into(dir.path());
    let k = dir.path().join("controller.toml");
    let o = testlung()
        .args(["simulate", "--duration", "0.5", "--controller-file"])
        .arg(&k)
        .arg("--out")
        .arg(dir.path().join("sim"))
        .output()
        .unwrap();
    assert!(o.status.success(), "round trip synthesize → simulate --controller-file: {}", stderr(&o));

    // A file without the format line (the layout before format 1) is refused by name.
    let old: String = text.lines().filter(|l| !l.starts_with("format")).map(|l| format!("{l}\n")).collect();
    let f = dir.path().join("old.toml");
    std::fs::write(&f, old).unwrap();
    let o = testlung().args(["simulate", "--duration", "0.1", "--controller-file"]).arg(&f).arg("--out").arg(dir.path().join("refused")).output().unwrap();
    assert_refused(&o, &["old.toml", "testlung-controller/1"]);

    // A configuration file given as a controller file.
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(&cfg, "[plant]\nmass = 0.5\n[control]\nreduction = \"matchdc\"\n").unwrap();
    let o = testlung().args(["simulate", "--duration", "0.1", "--controller-file"]).arg(&cfg).arg("--out").arg(dir.path().join("refused")).output().unwrap();
    assert_refused(&o, &["cfg.toml", "testlung-controller/1", "configuration"]);

    // A controller file given as a configuration.
    let o = testlung().args(["simulate", "--duration", "0.1", "--config"]).arg(&k).arg("--out").arg(dir.path().join("refused")).output().unwrap();
    assert_refused(&o, &["controller file", "--controller-file"]);
}

// ── defect: simulate decides from the text / from a default-equal value ───

fn small_recording(path: &Path) {
    // 70 s of a gentle 0.1 L/s sine at 100 Hz: 0.03 L excursion after the 1/3 scale.
    let mut s = String::from("t,flow\n");
    for i in 0..=7000 {
        let t = i as f64 * 0.01;
        s += &format!("{t},{}\n", 0.1 * (std::f64::consts::TAU * t / 4.0).sin());
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn replay_file_in_a_comment_does_not_rebase_the_flow_path() {
    let dir = tempfile::tempdir().unwrap();
    small_recording(&dir.path().join("rec.csv"));
    let sub = dir.path().join("cfg");
    std::fs::create_dir(&sub).unwrap();
    // The word replay_file only in a comment: the file sets no replay_file,
    // so `--flow rec.csv` (relative to the working directory) must stay.
    std::fs::write(sub.join("c.toml"), "# reference.replay_file comes from --flow\n[rig]\nfriction = 0.0\n").unwrap();
    let o = testlung()
        .current_dir(dir.path())
        .args(["experiment", "replay", "--flow", "rec.csv", "--config", "cfg/c.toml", "--duration", "0.5", "--out", "out"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // A relative replay_file that the file does set is still taken relative to the file.
    small_recording(&sub.join("inner.csv"));
    std::fs::write(sub.join("d.toml"), "[reference]\nsource = \"replay\"\nreplay_file = \"inner.csv\"\nreplay_length = 60.0\n").unwrap();
    let o = testlung()
        .current_dir(dir.path())
        .args(["simulate", "--config", "cfg/d.toml", "--duration", "0.5", "--out", "out2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_schedule_equal_to_the_default_still_counts_as_given() {
    let dir = tempfile::tempdir().unwrap();
    small_recording(&dir.path().join("rec.csv"));
    let h_trace = |extra: &[&str]| -> (String, f64) {
        let out = dir.path().join(format!("out{}", extra.len()));
        let o = testlung()
            .current_dir(dir.path())
            .args(["experiment", "replay", "--flow", "rec.csv", "--duration", "0.5", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
        let header: Vec<&str> = trace.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|c| c.starts_with("h_ref")).expect("h_ref column");
        let h: f64 = trace.lines().nth(1).unwrap().split(',').nth(col).unwrap().parse().unwrap();
        (stdout(&o), h)
    };
    // Not given: centred (the recording's excursion is small, so h* moves off 16.6 mm).
    let (out, h) = h_trace(&[]);
    assert!(out.contains("centres"), "{out}");
    assert!((h - 16.5).abs() < 0.05, "h* {h} mm: the middle of 2 … 31 mm");
    // Given on the command line, equal to the default value: kept.
    let (out, h) = h_trace(&["--set", "reference.h_schedule=[[0, 16.6]]"]);
    assert!(!out.contains("centres"), "{out}");
    assert_eq!(h, 16.6);
    // Given in a configuration file, equal to the default value: kept.
    std::fs::write(dir.path().join("h.toml"), "[reference]\nh_schedule = [[0, 16.6]]\n").unwrap();
    let (out, h) = h_trace(&["--config", "h.toml", "--set", "rig.friction=2"]);
    assert!(!out.contains("centres"), "{out}");
    assert_eq!(h, 16.6);
}

// ── defect: the [runtime…] keys ───────────────────────────────────────────

fn run_with(toml: &str) -> (Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("rig.toml");
    std::fs::write(&cfg, toml).unwrap();
    let o = testlung()
        .args(["run", "--backend", "sim", "--no-rt", "--no-plots", "--duration", "0.2", "--config"])
        .arg(&cfg)
        .arg("--log")
        .arg(dir.path().join("run.csv"))
        .output()
        .unwrap();
    (o, dir)
}

#[test]
fn config_prints_every_runtime_key_with_unit_and_range() {
    let text = stdout(&testlung().arg("config").output().unwrap());
    for section in ["[runtime]", "[runtime.supervisor]", "[runtime.udp]", "[runtime.linux]", "[runtime.linux.calibration.flow]"] {
        assert!(text.lines().any(|l| l == section), "no {section} in:\n{text}");
    }
    for key in ["rate", "log_capacity", "arm_rate", "p_max", "max_missed_in_row", "handshake_timeout", "pwm_period_ns", "sfm3300_address", "gain"] {
        let line = text
            .lines()
            .find(|l| l.trim_start_matches("# ").starts_with(&format!("{key} = ")))
            .unwrap_or_else(|| panic!("no `{key}` in:\n{text}"));
        assert!(line.contains(" … "), "`{key}` has no range: {line}");
    }
    assert!(text.lines().any(|l| l.starts_with("handshake_timeout = 1") && l.contains("# s ")), "{text}");
}

#[test]
fn unknown_runtime_keys_name_their_section() {
    let (o, _d) = run_with("[runtime.linux]\nfoo = 1\n");
    assert_refused(&o, &["[runtime.linux]: unknown key foo", "known keys", "pwm_chip"]);
    let (o, _d) = run_with("[runtime]\nrat = 1000\n");
    assert_refused(&o, &["[runtime]: unknown key rat", "known keys", "rate"]);
    let (o, _d) = run_with("[runtime.supervisr]\nh_min = 2\n");
    assert_refused(&o, &["[runtime]: unknown key supervisr", "supervisor"]);
    let (o, _d) = run_with("[runtime.udp]\nhandshake_timeout = \"long\"\n");
    assert_refused(&o, &["runtime.udp.handshake_timeout", "number"]);
}

#[test]
fn absurd_runtime_values_are_refused_with_key_and_range_before_the_run() {
    for (toml, key) in [
        ("[runtime.supervisor]\np_max = nan\n", "runtime.supervisor.p_max"),
        ("[runtime.supervisor]\nh_min = -inf\n", "runtime.supervisor.h_min"),
        ("[runtime.supervisor]\nflow_max = inf\n", "runtime.supervisor.flow_max"),
        ("[runtime.supervisor]\nmax_missed_in_row = 4294967295\n", "runtime.supervisor.max_missed_in_row"),
        ("[runtime.supervisor]\nframes = 1\n", "runtime.supervisor"),
        ("[runtime]\nlog_capacity = 9223372036854775807\n", "runtime.log_capacity"),
        ("[runtime]\nlog_capacity = 1e12\n", "runtime.log_capacity"),
        ("[runtime]\nrt_priority = 1000\n", "runtime.rt_priority"),
        ("[runtime]\nduration = 1e300\n", "runtime.duration"),
        ("[runtime]\narm_rate = 0\n", "runtime.arm_rate"),
        ("[runtime.udp]\nhandshake_timeout = 1e20\n", "runtime.udp.handshake_timeout"),
        ("[runtime.udp]\nhandshake_timeout = nan\n", "runtime.udp.handshake_timeout"),
        ("[runtime.linux]\npwm_period_ns = -5\n", "runtime.linux.pwm_period_ns"),
        ("[runtime.linux]\nsfm3300_address = 300\n", "runtime.linux.sfm3300_address"),
        ("[runtime.linux.calibration.h]\ngain = inf\n", "runtime.linux.calibration.h.gain"),
    ] {
        let (o, d) = run_with(toml);
        let needles: &[&str] = if toml.contains("frames") { &[key, "unknown key frames"] } else { &[key, "allowed"] };
        assert_refused(&o, needles);
        // Refused before anything ran: no log was written.
        assert!(!d.path().join("run.csv").exists(), "{toml}: a log was written");
        assert!(!stdout(&o).contains("run:"), "{toml}: {}", stdout(&o));
    }
}

// ── defect: floats shown from their SI round trip ─────────────────────────

#[test]
fn config_shows_shortest_values_that_load_back_exactly() {
    let text = stdout(&testlung().arg("config").output().unwrap());
    assert!(text.contains("compliance = 0.015 "), "{text}");
    assert!(text.contains("flow_scale = 1.8 "), "{text}");
    // No decimal fraction with a run of 0s or 9s (the artefacts of the SI round trip).
    for tok in text.split(|c: char| c.is_whitespace() || c == '[' || c == ']' || c == ',') {
        if let Some((_, frac)) = tok.split_once('.').filter(|(i, _)| i.chars().all(|c| c.is_ascii_digit() || c == '-')) {
            assert!(!frac.contains("000000") && !frac.contains("999999"), "SI round-trip artefact `{tok}` in:\n{text}");
        }
    }
    // Parse back: exactly the defaults, core and runtime.
    let (p, rt) = testlung_runtime::run::parse_config(&text, "printed", None).expect("config output loads");
    assert_eq!(p, testlung::params::Params::default());
    assert_eq!(rt, testlung_runtime::run::RuntimeSection::default());
}

#[test]
fn messages_show_values_without_round_trip_noise() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("big.csv");
    let mut s = String::from("t,flow\n");
    for i in 0..=7000 {
        s += &format!("{},{}\n", i as f64 * 0.01, if i <= 200 { 1.0 } else { 0.0 });
    }
    std::fs::write(&f, s).unwrap();
    let o = testlung().args(["experiment", "replay", "--flow"]).arg(&f).arg("--out").arg(dir.path()).output().unwrap();
    assert_refused(&o, &["L of stroke", "(scale 0.333333333333333)"]);
    // A range error prints its bounds and the value in the unit shown.
    let o = testlung().args(["simulate", "--duration", "0.1", "--set", "lung.compliance=0.6"]).arg("--out").arg(dir.path().join("refused")).output().unwrap();
    assert_refused(&o, &["lung.compliance = 0.6 L/hPa", "allowed 0.0001 … 0.5 L/hPa"]);
}

// ── defect (issue 15): "98.99999999999999 Hz", "flow RMSE NaN L/s" ────────

/// The loop rate is 1/Ts of Ts = 1/rate: printed as given, not with the
/// round trip's noise (`--rate 107` printed "107.00000000000001 Hz").
#[test]
fn the_run_rate_is_printed_without_round_trip_noise() {
    let dir = tempfile::tempdir().unwrap();
    for rate in ["107", "3001"] {
        let o = testlung()
            .args(["run", "--backend", "sim", "--duration", "0.05", "--no-plots", "--no-rt", "--rate", rate, "--log"])
            .arg(dir.path().join(format!("r{rate}.csv")))
            .output()
            .unwrap();
        let so = stdout(&o);
        assert!(so.contains(&format!("sim backend, {rate} Hz,")), "{so}{}", stderr(&o));
    }
}

/// A run whose flow error is not finite (a NaN sensor reading) has no RMSE:
/// the metrics say what happened and when instead of "flow RMSE NaN L/s".
#[test]
fn a_nan_flow_says_what_happened_instead_of_an_rmse_of_nan() {
    use testlung::metrics::{compute, Breaths, MetricsSetup};
    let ts = 1e-3;
    let trace: Vec<testlung::closed_loop::Sample> = (0..2000)
        .map(|k| {
            let mut s = testlung::closed_loop::Sample { t: k as f64 * ts, flow_ref: 1e-4, ..Default::default() };
            s.meas.flow_m3ps = if (700..710).contains(&k) { f64::NAN } else { 1e-4 };
            s.meas.h_m = 0.01;
            s
        })
        .collect();
    let setup = MetricsSetup { ts, breaths: Breaths::Period(1000), effort: None, h_lo: 0.002, h_hi: 0.031 };
    let text = testlung_runtime::simulate::metrics_text(&compute(&trace, &setup));
    for nan in ["NaN L/s", "NaN %", "NaN s", "NaN mm"] {
        assert!(!text.contains(nan), "{text}");
    }
    assert!(text.contains("flow RMSE            undefined: 10 of 2000 samples have a non-finite flow error"), "{text}");
    assert!(text.contains("first at t = 0.7 s"), "{text}");
    // a clean run keeps its line
    let clean: Vec<_> = trace.iter().map(|s| testlung::closed_loop::Sample { meas: testlung::plant::Sensors { flow_m3ps: 2e-4, ..s.meas }, ..*s }).collect();
    assert!(testlung_runtime::simulate::metrics_text(&compute(&clean, &setup)).starts_with("flow RMSE            0.1000 L/s"));
}
