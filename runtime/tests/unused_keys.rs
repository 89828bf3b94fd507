//! Patient keys the user gives that the run would ignore are refused before
//! it starts, naming the key, the key and value that make it so and where
//! that value came from, and what to set instead (docs/patients.md §11);
//! preset values and defaults never trip it. The header lines describe the
//! lung actually simulated. `lung.tube` takes its diameters as numbers.

use std::process::Command;

fn testlung() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testlung"))
}

/// Run `testlung ARGS --out DIR`: (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = testlung().args(args).arg("--out").arg(dir.path().join("out")).output().expect("spawn");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

/// What is wrong with a run that should have been refused (None: refused as expected).
fn not_refused(code: i32, err: &str, needles: &[&str]) -> Option<String> {
    if code != 2 || err.contains("panicked") || !err.contains("refused before the run") {
        return Some(format!("exit code {code}, not refused before the run; stderr: {err}"));
    }
    needles.iter().find(|n| !err.contains(*n)).map(|n| format!("stderr lacks `{n}`: {err}"))
}

fn refused(code: i32, err: &str, needles: &[&str]) {
    if let Some(e) = not_refused(code, err, needles) {
        panic!("{e}");
    }
}

const ADULT: [&str; 4] = ["--set", "rig.size=adult", "--set", "reference.placement=auto"];

/// The reported command: the linear compliance under the preset's sigmoid
/// law was accepted and printed as "C 0.1 L/hPa" while the lung ran the
/// sigmoid.
#[test]
fn the_linear_compliance_of_a_sigmoid_preset_is_refused() {
    let mut args = vec!["simulate", "--ventilator", "psv", "--patient", "ards_severe"];
    args.extend(ADULT);
    args.extend(["--set", "lung.compliance=0.1"]);
    let (code, out, err) = run(&args);
    refused(
        code,
        &err,
        &[
            "lung.compliance (--set lung.compliance=0.1) has no effect",
            "the compliance law of compartment 1 is the sigmoid",
            "lung.compliance_model = \"sigmoid\", from --patient ards_severe",
            "lung.sigmoid_a … lung.sigmoid_d",
            "lung.compliance_model = \"linear\"",
        ],
    );
    assert!(!out.contains("C 0.1 L/hPa"), "{out}");
}

/// One key of each rule, given on the command line, refused with its cause
/// and where the cause's value came from (a preset, the default, --set).
#[test]
fn keys_without_effect_are_named_with_their_cause() {
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--patient", "normal_adult", "--set", "lung.resistance_2=10"],
            vec!["lung.resistance_2 (--set lung.resistance_2=10) has no effect: there is one compartment", "lung.compartments = 1, from --patient normal_adult", "lung.compartments = 2"],
        ),
        (
            vec!["--set", "effort.rise=20"],
            vec!["effort.rise (--set effort.rise=20)", "effort.shape = \"paper\", the default", "effort.shape = \"trapezoid\""],
        ),
        (
            vec!["--set", "lung.k2_exp=5"],
            vec!["lung.k2_exp", "lung.resistance_exp = 0, the default", "lung.resistance_exp > 0"],
        ),
        (
            vec!["--set", "effort.shape=half-sine", "--set", "effort.t_exp=1"],
            vec!["effort.t_exp (--set effort.t_exp=1)", "effort.shape = \"half-sine\", from --set effort.shape=half-sine"],
        ),
        (
            vec!["--set", "effort.shape=fresnel", "--set", "effort.p01=2", "--set", "effort.amplitude=5"],
            vec!["effort.amplitude (--set effort.amplitude=5)", "the fresnel effort takes its amplitude from effort.p01"],
        ),
        (
            vec!["--set", "effort.p01=3"],
            vec!["effort.p01", "P0.1 sets the fresnel effort only", "effort.shape = \"fresnel\""],
        ),
        (
            vec!["--set", "effort.seed=7"],
            vec!["effort.seed", "effort.cv_rate = 0, the default; effort.cv_amplitude = 0, the default"],
        ),
        (
            vec!["--set", "effort.cough_amplitude=40", "--set", "effort.sigh_factor=2"],
            vec!["2 keys given have no effect", "[1] effort.sigh_factor", "there are no sighs", "[2] effort.cough_amplitude", "effort.cough_every > 0"],
        ),
        (
            vec!["--set", "effort.enabled=false", "--set", "effort.amplitude=12"],
            vec!["effort.amplitude", "the patient makes no inspiratory effort", "effort.enabled = false, from --set effort.enabled=false"],
        ),
    ];
    let mut failed = Vec::new();
    for (extra, needles) in cases {
        let mut args = vec!["simulate", "--duration", "0.3"];
        args.extend(ADULT);
        args.extend(extra.iter().copied());
        let (code, _, err) = run(&args);
        if let Some(e) = not_refused(code, &err, &needles) {
            failed.push(format!("{extra:?}: {e}"));
        }
    }
    assert!(failed.is_empty(), "{} case(s):\n{}", failed.len(), failed.join("\n"));
    // a preset set after a key rewrites it: the key would be lost
    let (code, _, err) = run(&["simulate", "--duration", "0.3", "--set", "lung.compliance=0.02", "--set", "patient=copd"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--set patient=copd: the preset rewrites every lung.* and effort.* key and monitor.breath_flow_on/_off, so lung.compliance (--set lung.compliance=0.02) given before it would have no effect"), "{err}");
    // and the breath analysis' flow thresholds it sizes for the patient
    let (code, _, err) = run(&["simulate", "--duration", "0.3", "--set", "monitor.breath_flow_on=0.01", "--set", "patient=preterm"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("monitor.breath_flow_on (--set monitor.breath_flow_on=0.01) given before it would have no effect"), "{err}");
    let (_, _, err) = run(&["simulate", "--duration", "0.3", "--set", "patient=preterm", "--set", "monitor.breath_flow_on=0.01"]);
    assert!(!err.contains("no effect"), "a key after the preset overrides it: {err}");
    // a replayed reference runs no lung model: a preset is refused too
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("r.csv");
    std::fs::write(&f, "t,flow\n0,0\n1,0.1\n2,0\n3,-0.1\n4,0\n").unwrap();
    let (code, _, err) = run(&["simulate", "--duration", "1", "--patient", "copd", "--set", "reference.source=replay", "--set", &format!("reference.replay_file=\"{}\"", f.display())]);
    refused(code, &err, &["patient (--patient copd) has no effect", "reference.source = \"replay\", from --set reference.source=replay", "reference.source = \"lung-model\""]);
}

/// Preset values and defaults are never the user's: a preset whose own
/// laws leave keys unused runs, and so does a key that has an effect. The
/// header names the laws that run.
#[test]
fn presets_and_keys_with_an_effect_run_and_the_header_says_what_runs() {
    let mut args = vec!["simulate", "--patient", "ards_severe", "--duration", "0.3"];
    args.extend(ADULT);
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("lung: patient ards_severe; airway R 15 hPa.s/L; sigmoid compliance a -0.04 L, b 1.2 L, c 20 hPa, d 6 hPa; no tube; effort continuous 13 hPa, 25 /min"), "{out}");
    // copd's expiratory law is its own: its K2 may be set
    let mut args = vec!["simulate", "--ventilator", "psv", "--patient", "copd", "--duration", "0.3", "--set", "lung.k2_exp=6", "--set", "lung.tube=7.0"];
    args.extend(ADULT);
    // (the rig may saturate at the first pressure-support breath: exit 2 after the run, not a refusal)
    let (_, out, err) = run(&args);
    assert!(!err.contains("refused") && !err.contains("no effect"), "{err}");
    assert!(out.contains("simulate --ventilator psv: 0.3 s"), "{out}");
    assert!(
        out.contains("lung: patient copd (changed by the given keys); airway inspiration K1 8 hPa.s/L + K2 4 hPa.s2/L2, expiration K1 14 hPa.s/L + K2 6 hPa.s2/L2; C 0.06 L/hPa; tube 7.0 mm in series (K1 1.906"),
        "{out}"
    );
    let mut args = vec!["simulate", "--patient", "two_compartment", "--duration", "0.3"];
    args.extend(ADULT);
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("two compartments: 1 R 2 hPa.s/L, C 0.03 L/hPa; 2 R 20 hPa.s/L, C 0.02 L/hPa"), "{out}");
}

/// A configuration file's keys: a value the file changes is refused (named
/// with the file), a restatement of the preset's or the default value (a
/// `testlung config` dump) is not.
#[test]
fn a_configuration_file_is_refused_only_for_what_it_changes() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    let with = |text: &str| {
        std::fs::write(&cfg, text).unwrap();
        let mut args = vec!["simulate", "--duration", "0.3", "--config", cfg.to_str().unwrap()];
        args.extend(ADULT);
        run(&args)
    };
    let (code, _, err) = with("patient = \"ards_severe\"\n[lung]\ncompliance = 0.1\n");
    refused(code, &err, &["lung.compliance (config file", "lung.compliance_model = \"sigmoid\", from patient = \"ards_severe\" in config file"]);
    let (code, _, err) = with("patient = \"ards_severe\"\n[lung]\ncompliance = 0.015\nsigmoid_b = 1.2\n");
    assert_eq!(code, 0, "{err}");
    // the whole dump, with a sigmoid: every linear key in it restates its default
    let dump = String::from_utf8(testlung().arg("config").output().unwrap().stdout).unwrap();
    let edited = dump.replacen("compliance_model = \"linear\"", "compliance_model = \"sigmoid\"", 1);
    assert_ne!(edited, dump);
    let (code, _, err) = with(&edited);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = with(&edited.replacen("\ncompliance = 0.015 ", "\ncompliance = 0.02 ", 1));
    refused(code, &err, &["lung.compliance (config file", "lung.compliance_model = \"sigmoid\", from config file"]);
}

/// A scenario: an event that sets a key without effect from then on is
/// refused naming the event; a key given before the run that a later event
/// puts to use is kept.
#[test]
fn scenarios_are_judged_over_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("s.toml");
    std::fs::write(&sc, "[[event]]\nt = 0.1\nset = { \"lung.compliance\" = 0.03 }\n").unwrap();
    let mut args = vec!["simulate", "--patient", "ards_severe", "--duration", "0.3", "--scenario", sc.to_str().unwrap()];
    args.extend(ADULT);
    let (code, _, err) = run(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("event 1: lung.compliance has no effect") && err.contains("lung.compliance_model = \"sigmoid\", the run's value"), "{err}");
    std::fs::write(&sc, "[[event]]\nt = 0.1\nset = { \"effort.sigh_every\" = 3 }\n").unwrap();
    let mut args = vec!["simulate", "--patient", "normal_adult", "--duration", "0.3", "--set", "effort.sigh_factor=2", "--scenario", sc.to_str().unwrap()];
    args.extend(ADULT);
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
}

/// `--set lung.tube=7.0` failed with "must be a string, found float": every
/// obvious spelling of an offered diameter runs, anything else is refused
/// with the allowed values.
#[test]
fn a_tube_is_given_as_a_number() {
    for spec in ["lung.tube=7.0", "lung.tube=7", "lung.tube=\"7.0\"", "lung.tube=\"7\""] {
        let mut args = vec!["simulate", "--patient", "normal_adult", "--duration", "0.2", "--set", spec];
        args.extend(ADULT);
        let (code, out, err) = run(&args);
        assert_eq!(code, 0, "{spec}: {err}");
        assert!(out.contains("; tube 7.0 mm in series"), "{spec}: {out}");
    }
    let (code, _, err) = run(&["simulate", "--duration", "0.2", "--set", "lung.tube=7.2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("lung.tube: unknown tube `7.2`: allowed are none, 6.0, 6.5, 7.0, 7.5, 8.0"), "{err}");
}

/// `testlung run` refuses them too, before the backend is activated.
#[test]
fn run_refuses_a_key_without_effect_before_activation() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("rig.toml");
    std::fs::write(&cfg, "[lung]\nresistance_2 = 7\n").unwrap();
    let log = dir.path().join("run.csv");
    let out = testlung()
        .args(["run", "--backend", "sim", "--duration", "0.2", "--no-rt", "--no-plots", "--config"])
        .arg(&cfg)
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("lung.resistance_2 (config file") && err.contains("lung.compartments = 1, the default"), "{err}");
    assert!(!log.exists());
}
