//! Issue 15 (bad input and first contact): child-process checks of the
//! exit codes and messages, one test per defect (docs/bad-input.md maps
//! each defect to its test). The tests down to `a_zero_length_run…` were
//! seen failing on the code before their fixes; the later ones were
//! written from the description after most fixes had landed: of
//! those, `a_missing_or_bad_input_file_is_named_once` (identify's "X:
//! cannot open X", a controller file's "controller file X: controller
//! file: …") and the fuzz through the binary (cross-check refusals that
//! named no key, `rig.margin`, `lung.compartments = 2`) failed and were
//! fixed here. The in-process fuzz over every configuration edge is
//! tests/config_edges.rs of the core; the fuzz here runs the binary.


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

// ── messages: the key and its unit, short numbers ─────────────────────────

/// "initial height = 0.2 is out of range: 0 … stroke": SI, no key. The
/// refusal names `sim.h_start`, in mm, with the stroke as a number.
#[test]
fn an_initial_height_beyond_the_stroke_names_the_key_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--set", "sim.h_start=200", "--out"]).arg(dir.path()).output().unwrap();
    assert_refused(&o, &["sim.h_start = 200 mm", "0 … 33 mm"]);
    let err = stderr(&o);
    assert!(!err.contains("0.2 ") && !err.contains("… stroke"), "{err}");
    assert!(!dir.path().join("trace.csv").exists());
}

/// The longest run of decimal digits in `s`.
fn longest_digit_run(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0)
}

/// "numbers with 200–300 digits": 1e300 printed as a 301-digit integer.
/// Every refusal of a huge or tiny value prints it in the short form.
#[test]
fn huge_and_tiny_values_are_printed_in_short_form() {
    let dir = tempfile::tempdir().unwrap();
    for (set, shown) in [
        ("lung.compliance=1e300", "1e300"),
        ("rig.friction=-1e250", "-1e250"),
        ("lung.resistance=1e-300", "1e-300"),
        ("rig.seed=1e300", "1e300"),
        ("sim.h_start=1e300", "1e300"),
    ] {
        let o = testlung().args(["simulate", "--duration", "1", "--set", set, "--out"]).arg(dir.path()).output().unwrap();
        let key = set.split('=').next().unwrap();
        assert_refused(&o, &[key, shown]);
        let err = stderr(&o);
        assert!(longest_digit_run(&err) < 20, "{set}: {err}");
    }
    // the same from a configuration file
    let c = dir.path().join("c.toml");
    std::fs::write(&c, "[lung]\ncompliance = 1e300\n").unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--config"]).arg(&c).arg("--out").arg(dir.path()).output().unwrap();
    assert_refused(&o, &["lung.compliance = 1e300 L/hPa"]);
    assert!(longest_digit_run(&stderr(&o)) < 20, "{}", stderr(&o));
}

/// A controller file with 1e300 gains ran with exit 0 (the plate outside
/// 2 … 31 mm for seconds): refused before the run, by the binary too.
#[test]
fn a_controller_file_with_absurd_gains_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = synthesize_into(dir.path());
    let body = text.split("[discrete]\n").nth(1).unwrap();
    // the sampled C, `c = [c1, c2, c3]` (one output)
    let c = body.lines().find(|l| l.starts_with("c = [")).unwrap();
    let rest = &c["c = [".len()..];
    let bad = text.replacen(c, &format!("c = [1e300{}", &rest[rest.find(',').unwrap()..]), 1);
    let f = dir.path().join("huge.toml");
    std::fs::write(&f, bad).unwrap();
    let out = dir.path().join("sim");
    let o = testlung().args(["simulate", "--duration", "1", "--controller-file"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["controller file", "huge.toml", "unstable: spectral radius"]);
    // the file is named once ("controller file X: controller file: …" repeated the source)
    assert_eq!(stderr(&o).matches("controller file").count(), 1, "{}", stderr(&o));
    assert!(!out.join("trace.csv").exists(), "nothing ran");
    // a `b` with one column too many, a `d` with one entry too many: refused, not truncated
    let b = body.lines().find(|l| l.starts_with("b = [[")).unwrap();
    let f = dir.path().join("wide_b.toml");
    std::fs::write(&f, text.replacen(b, &b.replacen("]", ", 5.0]", 1), 1)).unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--controller-file"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["wide_b.toml"]);
    let d = body.lines().find(|l| l.starts_with("d = [")).unwrap();
    let f = dir.path().join("long_d.toml");
    std::fs::write(&f, text.replacen(d, &d.replacen("]", ", 7.0]", 1), 1)).unwrap();
    let o = testlung().args(["simulate", "--duration", "1", "--controller-file"]).arg(&f).arg("--out").arg(&out).output().unwrap();
    assert_refused(&o, &["long_d.toml"]);
    assert!(!out.join("trace.csv").exists(), "nothing ran");
}

// ── replay of recordings that exist ───────────────────────────────────────

/// A breathing recording at 50 Hz in L/min whose volume drifts as a real
/// one does (expired/inspired volume 0.55 … 2.1 per breath, more in than
/// out overall): 0.5 L breaths of 4 s, 120 s.
fn drifting_recording() -> String {
    let ratios = [0.8, 0.55, 1.1, 0.7, 0.6, 2.1, 0.65, 0.75, 0.9, 0.6];
    let (ti, te, vt) = (1.5, 2.5, 0.5);
    let mut s = String::from("time,flow\n");
    for i in 0..6000 {
        let t = i as f64 * 0.02;
        let k = (t / 4.0).floor() as usize;
        let tau = t - 4.0 * k as f64;
        let pi = std::f64::consts::PI;
        let lps = if tau < ti {
            vt * pi / (2.0 * ti) * (pi * tau / ti).sin()
        } else {
            -ratios[k % ratios.len()] * vt * pi / (2.0 * te) * (pi * (tau - ti) / te).sin()
        };
        s += &format!("{t:.2},{:.4}\n", lps * 60.0);
    }
    s
}

/// Every single breath fits the stroke at scale 1/3, the drifting window
/// does not: refused with the largest scale that fits (and that scale
/// runs); `--drift balance` and `--drift highpass=0.02` replay it.
#[test]
fn a_drifting_recording_is_refused_with_the_largest_scale_and_replays_with_drift_handling() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("icu.csv");
    std::fs::write(&f, drifting_recording()).unwrap();
    let replay = |extra: &[&str], out: &str| {
        testlung()
            .args(["experiment", "replay", "--lpm", "--duration", "4", "--flow"])
            .arg(&f)
            .args(extra)
            .arg("--out")
            .arg(dir.path().join(out))
            .output()
            .unwrap()
    };
    let o = replay(&[], "plain");
    assert_refused(&o, &["the largest reference.replay_scale that fits is"]);
    let err = stderr(&o);
    let scale: f64 = err
        .split("the largest reference.replay_scale that fits is ")
        .nth(1)
        .and_then(|r| r.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')).next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no scale in: {err}"));
    assert!(scale > 0.0 && scale < 1.0 / 3.0, "{scale}: {err}");
    let o = replay(&["--set", &format!("reference.replay_scale={scale}")], "scaled");
    assert!(o.status.success(), "the largest scale that fits does not run: {}", stderr(&o));
    for drift in ["balance", "highpass=0.02"] {
        let o = replay(&["--drift", drift], drift);
        assert!(o.status.success(), "--drift {drift}: {}", stderr(&o));
        assert!(dir.path().join(drift).join("replay_input.csv").exists(), "{drift}");
    }
}

/// A replay file above TESTLUNG_REPLAY_MAX_BYTES is refused by the binary
/// with the file, the limit and the variable, before anything is read.
#[test]
fn a_replay_file_above_the_configured_limit_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("big.csv");
    std::fs::write(&f, drifting_recording()).unwrap();
    let o = testlung()
        .env("TESTLUNG_REPLAY_MAX_BYTES", "1000")
        .args(["experiment", "replay", "--lpm", "--duration", "1", "--flow"])
        .arg(&f)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_refused(&o, &["big.csv", "1000", "TESTLUNG_REPLAY_MAX_BYTES"]);
    assert!(!dir.path().join("out/trace.csv").exists());
}

// ── plots ─────────────────────────────────────────────────────────────────

/// The points of every `<polygon>` of an SVG, in order.
fn svg_polygons(svg: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polygon ")
        .skip(1)
        .map(|p| {
            let tag = p.split('>').next().unwrap_or("");
            tag.split(" points=\"")
                .nth(1)
                .unwrap_or("")
                .split('"')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|xy| xy.split_once(',').and_then(|(x, y)| Some((x.parse().ok()?, y.parse().ok()?))))
                .collect()
        })
        .collect()
}

/// The x of the `<text>` element whose content is `label`.
fn svg_text_x(svg: &str, label: &str) -> Option<f64> {
    let end = svg.find(&format!(">\n{label}\n</text>")).or_else(|| svg.find(&format!(">{label}</text>")))?;
    let start = svg[..end].rfind("<text")?;
    let x = svg[start..end].split(" x=\"").nth(1)?.split('"').next()?;
    x.parse().ok()
}

/// "overview.png of a 300 s run is a solid band; legends cover data; no
/// plot shows airway pressure, p_mus or volume". At 300 s the flow band
/// follows the breaths (most pixel columns span a fraction of the breath's
/// range), every legend entry stands right of every band, and there are
/// panels for airway pressure, p_mus and volume.
#[test]
fn the_overview_of_300_s_is_readable_with_legends_outside_and_pressure_volume_panels() {
    let dir = tempfile::tempdir().unwrap();
    let o = testlung().args(["simulate", "--duration", "300", "--set", "sim.trace_every=0", "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.path().join("overview.svg")).unwrap();
    assert!(dir.path().join("overview.png").exists());
    for label in ["airway pressure (hPa)", "p_mus (hPa)", "volume − V(0) (L)", "flow (L/s)", "plate height (mm)"] {
        assert!(svg.contains(label), "no panel `{label}`");
    }
    let polys = svg_polygons(&svg);
    // bands: per column a high and a low point (hi forward, lo backward); legend swatches are rectangles
    let bands: Vec<&Vec<(f64, f64)>> = polys.iter().filter(|p| p.len() > 100).collect();
    assert!(bands.len() >= 7, "{} bands", bands.len());
    // the first band is the reference flow: its column widths against its full height
    let b = bands[0];
    let n = b.len() / 2;
    let mut widths: Vec<f64> = (0..n).map(|i| (b[2 * n - 1 - i].1 - b[i].1).abs()).collect();
    let full = b.iter().map(|p| p.1).fold(f64::MIN, f64::max) - b.iter().map(|p| p.1).fold(f64::MAX, f64::min);
    widths.sort_by(f64::total_cmp);
    let median = widths[n / 2];
    assert!(median < 0.5 * full, "a solid band: median column {median:.1} px of {full:.1} px");
    // legends right of the data
    let right = bands.iter().flat_map(|p| p.iter().map(|q| q.0)).fold(f64::MIN, f64::max);
    for label in ["measured p_aw", "applied p_aw", "lung model", "test lung A·h", "reference h*", "measured h", "reference", "measured"] {
        let x = svg_text_x(&svg, label).unwrap_or_else(|| panic!("no legend entry `{label}`"));
        assert!(x > right, "legend `{label}` at x = {x} over the data (right edge {right})");
    }
}

// ── docs a new user reads ─────────────────────────────────────────────────

fn repo_file(rel: &str) -> String {
    let p = format!("{}/../{rel}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

/// "The README assumes `testlung` is on PATH; it does not say bridge-sim's
/// default address". The README says how `testlung` gets on PATH (or which
/// binary to use), what address bridge-sim listens on and that it is the
/// one `run --backend udp` expects (the runtime's default), and links the
/// hardware and bad-input documents.
#[test]
fn the_readme_says_how_to_get_testlung_and_where_bridge_sim_listens() {
    let readme = repo_file("README.md");
    assert!(readme.contains("cargo install --path runtime"), "no install command");
    assert!(readme.contains("target/release/testlung"), "no path to the built binary");
    let bridge = testlung_runtime::run::RuntimeSection::default().udp.bridge;
    let line = readme
        .lines()
        .find(|l| l.trim_start().starts_with("testlung bridge-sim"))
        .expect("a bridge-sim command in the README");
    assert!(line.contains(&format!("--listen {bridge}")), "{line}");
    assert!(readme.contains(&format!("{bridge} is what `run --backend udp` expects")), "the default address is not explained");
    assert!(readme.contains("docs/hardware.md") && readme.contains("docs/bad-input.md"));
    // bridge-sim without --listen says what is missing instead of picking an address silently
    let o = testlung().arg("bridge-sim").output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--listen"), "{}", stderr(&o));
}

/// "the linux backend's keys, calibration and wiring are not documented":
/// docs/hardware.md names every `[runtime.linux…]` key of the key table,
/// the calibration steps, the wiring and a step-by-step bring-up.
#[test]
fn docs_hardware_md_documents_every_linux_key_the_calibration_and_the_bring_up() {
    let doc = repo_file("docs/hardware.md");
    for k in testlung_runtime::run::keys::RUNTIME_KEYS.iter().filter(|k| k.name.starts_with("runtime.linux.")) {
        let short = k.name.rsplit('.').next().unwrap();
        assert!(doc.contains(&format!("`{short}`")), "docs/hardware.md does not document {}", k.name);
    }
    for section in ["## Keys", "## Wiring", "## Calibration", "## Bring-up"] {
        assert!(doc.contains(section), "no {section}");
    }
    for word in ["end stop", "Pressure offset", "zero", "PWM", "direction", "enable", "SFM3300", "ADC", "bridge"] {
        assert!(doc.contains(word), "docs/hardware.md does not mention {word}");
    }
}

// ── the fuzz over configuration values, through the binary ────────────────

use testlung::variables::{Access, Scope, Variable, VARIABLES};

/// The configurable numeric keys (Real and Integer, not FMU-only).
fn numeric_keys() -> Vec<&'static Variable> {
    VARIABLES
        .iter()
        .filter(|v| v.scope != Scope::FmuOnly && matches!(v.access, Access::Real { .. } | Access::Integer { .. }))
        .collect()
}

/// `x` as the TOML text of a value of `v` (integers as integers when they fit).
fn toml_text(v: &Variable, x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    match v.access {
        Access::Integer { .. } if x.abs() < 9e18 => format!("{}", x.round() as i64),
        _ => format!("{x:?}"),
    }
}

/// `testlung simulate` of 1 s with `key = value`: exit 0, exit 2 with the
/// key named in the message, or exit 2 after a complete run whose rig could
/// not follow (an extreme rig or patient: the run ran and says so); never a
/// panic (101) or an abort (134).
fn simulate_with(v: &Variable, value: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let mut c = testlung();
    c.arg("simulate");
    if v.name != "sim.duration" {
        c.args(["--duration", "1"]);
    }
    if v.name != "sim.trace_every" {
        c.args(["--set", "sim.trace_every=0"]);
    }
    let o = c.args(["--set", &format!("{}={value}", v.name), "--out"]).arg(dir.path()).output().map_err(|e| e.to_string())?;
    let err = stderr(&o);
    match o.status.code() {
        Some(0) => Ok(()),
        Some(2) if err.contains(v.name) && !err.contains("panicked") => Ok(()),
        Some(2) if err.contains("could not follow its reference") && err.contains("(outputs written)") && !err.contains("panicked") => Ok(()),
        code => Err(format!("{} = {value}: exit {code:?}: {err}", v.name)),
    }
}

/// Just beyond each finite edge, NaN and ±inf: refused with exit 2 and the key.
#[test]
fn every_value_beyond_a_range_edge_is_refused_by_the_binary_with_the_key() {
    let mut failures = Vec::new();
    for v in numeric_keys() {
        let span = if (v.max - v.min).is_finite() { (v.max - v.min).max(1.0) } else { 1.0 };
        let mut xs = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        if v.min.is_finite() {
            xs.push(v.min - span);
        }
        if v.max.is_finite() {
            xs.push(v.max + span);
        }
        for x in xs {
            let value = toml_text(v, x);
            let dir = tempfile::tempdir().unwrap();
            let o = testlung()
                .args(["simulate", "--duration", "1", "--set", &format!("{}={value}", v.name), "--out"])
                .arg(dir.path())
                .output()
                .unwrap();
            let err = stderr(&o);
            if o.status.code() != Some(2) || !err.contains(v.name) || err.contains("panicked") {
                failures.push(format!("{} = {value}: exit {:?}: {err}", v.name, o.status.code()));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every key at each of its edges (a long sim.duration is run at 1 s: the
/// documented maximum is checked by tests/stream.rs).
#[test]
fn every_range_edge_runs_a_second_or_is_refused_with_the_key() {
    let mut failures = Vec::new();
    for v in numeric_keys() {
        for x in [v.min, v.max].into_iter().filter(|x| x.is_finite()) {
            if v.name == "sim.duration" && x > 1.0 {
                continue;
            }
            if let Err(e) = simulate_with(v, &toml_text(v, x)) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, failure_persistence: None, ..Default::default() })]
    /// Random values from a span below to a span above each range.
    #[test]
    fn random_values_around_each_range_run_or_are_refused_with_the_key(i in 0usize..10_000, u in -1.0f64..2.0) {
        let keys = numeric_keys();
        let v = keys[i % keys.len()];
        let (lo, hi) = if (v.max - v.min).is_finite() { (v.min, v.max) } else { (-1e3, 1e3) };
        let mut x = lo + u * (hi - lo);
        if v.name == "sim.duration" && (0.0..=v.max).contains(&x) {
            x = x.min(1.0); // inside the range a long run is checked by tests/stream.rs
        }
        if let Err(e) = simulate_with(v, &toml_text(v, x)) {
            proptest::prop_assert!(false, "{}", e);
        }
    }
}

/// "`…: X: X` repeated sources": a file that cannot be read or parsed is
/// named once, whichever command reads it.
#[test]
fn a_missing_or_bad_input_file_is_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing_input.csv");
    let m = missing.to_str().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let bad = dir.path().join("bad_rows.csv");
    std::fs::write(&bad, "t,p_bel,h\n0,1,16\nx,2,16\n").unwrap();
    let b = bad.to_str().unwrap();
    for args in [
        vec!["identify", "--data", m, "--out", o],
        vec!["identify", "--data", b, "--out", o],
        vec!["simulate", "--config", m, "--out", o],
        vec!["simulate", "--controller-file", m, "--out", o],
        vec!["simulate", "--scenario", m, "--out", o],
        vec!["experiment", "replay", "--flow", m, "--out", o],
        vec!["experiment", "replay", "--flow", b, "--out", o],
    ] {
        let r = testlung().args(&args).output().unwrap();
        let err = stderr(&r);
        assert_ne!(r.status.code(), Some(0), "{args:?}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        let name = if args.contains(&m) { "missing_input.csv" } else { "bad_rows.csv" };
        assert_eq!(err.matches(name).count(), 1, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}
