//! Issue 15 (bad input and first contact): child-process checks of the
//! exit codes and messages, one test per defect, each seen failing on the
//! code before its fix. The fuzz over every configuration edge runs
//! in-process (tests/config_edges.rs of the core); here only a handful of
//! child processes check that the binary turns refusals into exit 2.


mod cli_support;
use cli_support::{assert_refused, stderr, synthesize_into, testlung};





#[test]
fn synthesize_order_outside_the_config_range_is_refused_not_clamped() {
    let dir = tempfile::tempdir().unwrap();
    let o = testlung().args(["synthesize", "--no-plot", "--order", "100", "--out"]).arg(dir.path()).output().unwrap();
    assert_refused(&o, &["--order 100", "control.order = 100", "allowed 0 … 8"]);
    assert!(!dir.path().join("controller.toml").exists());
    // inside the range but above the full order: runs and says so
    let o = testlung().args(["synthesize", "--no-plot", "--order", "7", "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("above the full controller's order 5"), "{}", stderr(&o));
}

#[test]
fn unstable_controller_file_is_refused_before_the_run_with_its_spectral_radius() {
    let dir = tempfile::tempdir().unwrap();
    let text = synthesize_into(dir.path());
    // [discrete] a's first entry → 1.5
    let body = text.split("[discrete]\n").nth(1).unwrap();
    let a = body.lines().find(|l| l.starts_with("a = [[")).unwrap();
    let rest = &a["a = [[".len()..];
    let bad = text.replacen(a, &format!("a = [[1.5{}", &rest[rest.find(',').unwrap()..]), 1);
    let f = dir.path().join("unstable.toml");
    std::fs::write(&f, bad).unwrap();
    let out = dir.path().join("sim");
    let o = testlung().args(["simulate", "--duration", "1", "--controller-file"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["unstable.toml", "unstable: spectral radius 1."]);
    assert!(!out.join("trace.csv").exists(), "nothing ran");
    // an unknown field in a block
    let f2 = dir.path().join("unknown.toml");
    std::fs::write(&f2, text.replacen("[discrete]\n", "[discrete]\nfoo = 1\n", 1)).unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--controller-file"]).arg(&f2).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["unknown field `foo`"]);
}

#[test]
fn a_range_error_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let c = dir.path().join("c.toml");
    std::fs::write(&c, "[lung]\ncompliance = -1\n").unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--config"]).arg(&c).arg("--out").arg(dir.path()).output().unwrap();
    assert_refused(&o, &["lung.compliance = -1 L/hPa is out of range: allowed 0.0001 … 0.5 L/hPa"]);
    assert_eq!(stderr(&o).matches("out of range").count(), 1, "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
}

#[test]
fn set_with_an_empty_key_or_trailing_toml_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--set", "=5", "--out"]).arg(dir.path()).output().unwrap();
    assert_refused(&o, &["the key before `=` is empty", "known sections: lung"]);
    assert!(!stderr(&o).contains("known keys in []"), "{}", stderr(&o));
    let o = testlung()
        .args(["simulate", "--duration", "1", "--set", "lung.compliance=0.02\nresistance = 50", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_refused(&o, &["more after it", "resistance"]);
}

/// A seeded normal generator (LCG + Box–Muller), independent of the core.
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    let mut u = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n).map(|_| (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()).collect()
}

#[test]
fn identify_on_pure_noise_is_a_failed_fit_with_a_non_zero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let n = 20_000;
    let (p, h) = (normals(11, n), normals(12, n));
    let mut csv = String::from("t,p_bel,h\n");
    for i in 0..n {
        csv += &format!("{:.3},{:.4},{:.4}\n", i as f64 * 1e-3, p[i], 16.0 + h[i]);
    }
    let data = dir.path().join("noise.csv");
    std::fs::write(&data, csv).unwrap();
    let out = dir.path().join("fit");
    let o = testlung().args(["identify", "--fit", "friction,offset", "--data"]).arg(&data).arg("--out").arg(&out).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{text}");
    assert!(!text.contains("panicked"), "{text}");
    assert!(text.contains("fit failed") || text.contains("not identifiable"), "{text}");
    assert!(!text.contains("config file params.toml"), "{text}");
    assert!(!out.join("params.toml").exists(), "params.toml written for a failed fit");
}

#[test]
fn a_recording_shorter_than_the_window_replays_with_a_note_and_the_plot_says_fig_11() {
    let dir = tempfile::tempdir().unwrap();
    // 20 s of 4 s breaths at 200 Hz, L/s, no header (the first sample must not be lost)
    let mut csv = String::new();
    for i in 0..4000 {
        let t = i as f64 * 0.005;
        csv += &format!("{t:.3},{:.5}\n", 0.3 * (std::f64::consts::TAU * t / 4.0).sin());
    }
    let f = dir.path().join("short.csv");
    std::fs::write(&f, csv).unwrap();
    let out = dir.path().join("rp");
    let o = testlung().args(["experiment", "replay", "--duration", "25", "--flow"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("ends after the recording (19.995 s)"), "{}", stderr(&o));
    let svg = std::fs::read_to_string(out.join("flow_height.svg")).unwrap();
    assert!(svg.contains("Fig. 11") && !svg.contains("Fig. 9"), "replay plot title");
    // drift correction on request, refused when misspelt
    let o = testlung()
        .args(["experiment", "replay", "--duration", "5", "--drift", "highpass=0.02", "--flow"])
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("replay_input.csv").exists());
    let o = testlung().args(["experiment", "replay", "--drift", "often", "--flow"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["--drift", "allowed none, balance, highpass=HZ"]);
}

#[test]
fn a_zero_length_run_is_refused_wherever_it_comes_from() {
    let dir = tempfile::tempdir().unwrap();
    let c = dir.path().join("c.toml");
    std::fs::write(&c, "[sim]\nduration = 0\n").unwrap();
    let o = testlung().args(["simulate", "--config"]).arg(&c).arg("--out").arg(dir.path()).output().unwrap();
    assert_refused(&o, &["sim.duration = 0 s", "shorter than one control step"]);
    let o = testlung().args(["experiment", "lung-model", "--set", "sim.duration=0", "--out"]).arg(dir.path()).output().unwrap();
    assert_refused(&o, &["sim.duration = 0 s"]);
    assert!(!dir.path().join("trace.csv").exists());
}
