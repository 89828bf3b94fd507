//! `testlung analyze` end to end: the file formats and units it reads (checked
//! against the closed form of an RC lung under a square pressure), and its
//! errors (exit code 2, line and column named).

#[path = "../../tests/ventilation_support/mod.rs"]
mod ventilation_support;

use std::path::{Path, PathBuf};
use std::process::Command;

use ventilation_support::*;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_testlung")
}

/// Write the RC square-wave trace with the given header and SI→file factors.
fn write_trace(path: &Path, header: &str, flow_div: f64, p_div: f64, jitter: bool) {
    let rc = RcSquare::standard();
    let mut s = String::from(header);
    s.push('\n');
    let mut rng = Rng(12345);
    let mut k = 0i64;
    let mut t = -0.5f64;
    // to 12.05 s: the breath of 9 s ends when the one at 12 s has inspired
    // `min_insp_volume` (the flow rule's confirmation)
    while t <= 12.05 + 1e-9 {
        let x = rc.sample(t, false);
        s += &format!("{},{},{}\n", t, x.p_aw / p_div, x.flow / flow_div);
        k += 1;
        // jitter off the switching instants (kept exactly: every 1 ms multiple of 0.5 s)
        t = if jitter && (k % 500 != 0) { -0.5 + (k as f64 + 0.4 * (rng.uniform() - 0.5)) * 1e-3 } else { -0.5 + k as f64 * 1e-3 };
    }
    std::fs::write(path, s).unwrap();
}

fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(bin()).arg("analyze").args(args).output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

/// breaths.csv as (header names, rows of optional numbers).
fn read_breaths(dir: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let text = std::fs::read_to_string(dir.join("breaths.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines
        .map(|l| l.split(',').take(head.len() - 1).map(|c| if c.is_empty() { None } else { Some(c.parse().unwrap()) }).collect())
        .collect();
    (head, rows)
}

/// Two breaths.csv tables agree cell by cell to `rel` (empty where the other is empty).
fn same_rows(a: &[Vec<Option<f64>>], b: &[Vec<Option<f64>>], rel: f64, what: &str) {
    for (x, y) in a.iter().zip(b) {
        for (p, q) in x.iter().zip(y) {
            match (p, q) {
                (Some(p), Some(q)) => assert!((p - q).abs() <= rel * q.abs().max(1.0), "{what}: {p} vs {q}"),
                (None, None) => {}
                _ => panic!("{what}: {x:?} vs {y:?}"),
            }
        }
    }
}

fn col(head: &[String], name: &str) -> usize {
    head.iter().position(|h| h.starts_with(&format!("{name} ["))).unwrap_or_else(|| panic!("no {name} in {head:?}"))
}

fn analyze_to(dir: &tempfile::TempDir, name: &str, trace: &Path, extra: &[&str]) -> PathBuf {
    let out = dir.path().join(name);
    let mut args = vec!["--trace", trace.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run(&args);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("patient side: no"), "{stdout}");
    out
}

#[test]
fn units_and_formats_agree_with_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let rc = RcSquare::standard();
    let (v0, v1) = rc.v0_v1();
    // 1. the project's header style, L/s and hPa
    let a = dir.path().join("a.csv");
    write_trace(&a, "t [s],p_aw [hPa],flow [L/s]", 1e-3, 100.0, false);
    // 2. an fmpy-style header without units; units given on the command line
    let b = dir.path().join("b.csv");
    write_trace(&b, "\"time\",\"p_aw\",\"flow\"", 1e-3 / 60.0, 98.0665, false);
    // 3. an external export with its own names and units in the header, irregular stamps
    let c = dir.path().join("c.csv");
    write_trace(&c, "Time [s],Paw [kPa],Flow [mL/s]", 1e-6, 1000.0, true);
    let oa = analyze_to(&dir, "oa", &a, &[]);
    let ob = analyze_to(&dir, "ob", &b, &["--flow-unit", "L/min", "--pressure-unit", "cmH2O"]);
    let oc = analyze_to(&dir, "oc", &c, &["--columns", "t=Time,p_aw=Paw,flow=Flow"]);
    let (head, ra) = read_breaths(&oa);
    let (_, rb) = read_breaths(&ob);
    let (_, rc_rows) = read_breaths(&oc);
    assert_eq!(ra.len(), 4);
    assert_eq!(rb.len(), 4);
    assert_eq!(rc_rows.len(), 4);
    let (vt, pip, peep, ti) = (col(&head, "vt_insp"), col(&head, "pip"), col(&head, "peep"), col(&head, "t_i"));
    assert!(head[vt].ends_with("[mL]") && head[pip].ends_with("[hPa]"), "{head:?}");
    for rows in [&ra, &rb, &rc_rows] {
        for r in rows.iter() {
            // Vt from the trapezoid over the flow: two jumps of ≤ 1.3 L/s, half a ≤1.2 ms step each
            assert!((r[vt].unwrap() - (v1 - v0) * 1e6).abs() < 1.6, "Vt {:?} vs {}", r[vt], (v1 - v0) * 1e6);
            assert!((r[pip].unwrap() - 15.0).abs() < 1e-9, "PIP {:?}", r[pip]);
            assert!((r[peep].unwrap() - 5.0).abs() < 1e-9, "PEEP {:?}", r[peep]);
            assert!((r[ti].unwrap() - 1.0).abs() < 1e-9, "T_i {:?}", r[ti]);
        }
    }
    // The same samples in other units give the same numbers (to rounding).
    same_rows(&ra, &rb, 1e-9, "L/min and cmH2O");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(oa.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["breaths"], 4);
    assert_eq!(summary["computable"]["patient_side"], false);
    assert!(summary["asynchrony"]["ineffective_efforts"].is_null());
}

/// The spellings exports use: a UTF-8 byte-order mark before the header,
/// `mbar` (= hPa), `cm H2O`, `l/min`, and a time column in milliseconds
/// (`[ms]` in the header, or `--time-unit ms`) all give the numbers of the
/// project's own spelling.
#[test]
fn export_spellings_of_units_and_a_bom_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    write_trace(&a, "t [s],p_aw [hPa],flow [L/s]", 1e-3, 100.0, false);
    let oa = analyze_to(&dir, "oa", &a, &[]);
    let (head, want) = read_breaths(&oa);
    let text = std::fs::read_to_string(&a).unwrap();
    // time in ms: the same rows with t × 1000
    let ms: String = text
        .lines()
        .skip(1)
        .map(|l| {
            let (t, rest) = l.split_once(',').unwrap();
            format!("{},{rest}\n", t.parse::<f64>().unwrap() * 1e3)
        })
        .collect();
    // cm H₂O and l/min: the same samples converted
    let conv: String = text
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            format!("{},{},{}\n", c[0], c[1] * 100.0 / 98.0665, c[2] * 60.0)
        })
        .collect();
    let cases: [(&str, String, Vec<&str>); 5] = [
        ("bom", format!("\u{feff}{text}"), vec![]),
        ("mbar", text.replacen("p_aw [hPa]", "p_aw [mbar]", 1), vec![]),
        ("cmh2o_lmin", format!("t [sec],p_aw [cm H₂O],flow [l/min]\n{conv}"), vec![]),
        ("time_ms", format!("Time [ms],Paw [mbar],Flow [L/S]\n{ms}"), vec!["--columns", "t=Time,p_aw=Paw,flow=Flow"]),
        ("time_ms_flag", format!("time,p_aw,flow\n{ms}"), vec!["--time-unit", "ms"]),
    ];
    for (name, body, extra) in cases {
        let f = dir.path().join(format!("{name}.csv"));
        std::fs::write(&f, body).unwrap();
        let o = analyze_to(&dir, name, &f, &extra);
        let (h, rows) = read_breaths(&o);
        assert_eq!(h, head, "{name}");
        assert_eq!(rows.len(), want.len(), "{name}");
        same_rows(&rows, &want, 1e-7, name);
    }
    // an unknown time unit is refused with the allowed ones
    let (code, _, err) = run(&["--trace", a.to_str().unwrap(), "--time-unit", "h", "--out", dir.path().join("x").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("--time-unit h") && err.contains("s|ms"), "{err}");
}

/// A gap in the recording (here 2.5 s of the 1 ms trace missing, from 4.0 s)
/// is bridged by the integrals and said: count, length and where; a trace
/// without one says nothing (jittered stamps, ±0.2 ms, are no gap).
#[test]
fn a_gap_in_the_recording_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    write_trace(&a, "t [s],p_aw [hPa],flow [L/s]", 1e-3, 100.0, true);
    let (code, stdout, _) = run(&["--trace", a.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(!stdout.contains("gap"), "{stdout}");
    let text = std::fs::read_to_string(&a).unwrap();
    let cut: String = text
        .lines()
        .enumerate()
        .filter(|(i, l)| *i == 0 || !(4.0..6.5).contains(&l.split(',').next().unwrap().parse::<f64>().unwrap()))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let g = dir.path().join("gap.csv");
    std::fs::write(&g, cut).unwrap();
    let (code, stdout, stderr) = run(&["--trace", g.to_str().unwrap(), "--out", dir.path().join("g").to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let line = stdout.lines().find(|l| l.contains("gap(s)")).unwrap_or_else(|| panic!("no gap note: {stdout}"));
    assert!(line.contains("1 gap(s)") && line.contains("the longest is 2.5") && line.contains("at t = 3.99"), "{line}");
}

/// A failed analysis leaves no results behind, not even an earlier run's
/// in the same directory (docs/ventilation.md § `testlung analyze`).
#[test]
fn a_failed_run_removes_the_earlier_results() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    write_trace(&a, "t [s],p_aw [hPa],flow [L/s]", 1e-3, 100.0, false);
    let out = analyze_to(&dir, "o", &a, &[]);
    assert!(out.join("breaths.csv").exists() && out.join("summary.json").exists());
    let bad = dir.path().join("bad.csv");
    let mut text = std::fs::read_to_string(&a).unwrap();
    text.push_str("12.5,5,nan\n");
    std::fs::write(&bad, text).unwrap();
    let (code, _, err) = run(&["--trace", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.join("breaths.csv").exists() && !out.join("summary.json").exists(), "stale results left in {}", out.display());
    // a header error too (before any sample)
    let out2 = analyze_to(&dir, "o2", &a, &[]);
    std::fs::write(&bad, "x,y\n1,2\n").unwrap();
    let (code, _, _) = run(&["--trace", bad.to_str().unwrap(), "--out", out2.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(!out2.join("breaths.csv").exists());
}

#[test]
fn patient_side_from_a_p_mus_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("async.csv");
    let mut s = String::from("time,p_aw,flow,p_mus\n");
    for x in asynchrony_scenario().samples() {
        s += &format!("{},{},{},{}\n", x.t, x.p_aw / 100.0, x.flow * 1e3, x.p_mus.unwrap() / 100.0);
    }
    std::fs::write(&path, s).unwrap();
    let out = dir.path().join("o");
    let (code, stdout, stderr) = run(&["--trace", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("patient side: yes"), "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let a = &summary["asynchrony"];
    for k in ["ineffective_efforts", "double_triggers", "auto_triggers", "premature_cycles", "delayed_cycles", "reverse_triggers"] {
        assert_eq!(a[k], 1, "{k}: {a}");
    }
    assert!((a["index_percent"].as_f64().unwrap() - 60.0).abs() < 1e-9);
    let (head, rows) = read_breaths(&out);
    let td = col(&head, "trigger_delay_flow");
    assert!((rows[0][td].unwrap() - 0.099).abs() < 1e-9);
    assert!(std::fs::read_to_string(out.join("breaths.csv")).unwrap().contains(",double_trigger\n"));
}

#[test]
fn thresholds_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sync.csv");
    let mut s = String::from("t [s],p_aw [hPa],flow [L/s],p_mus [hPa]\n");
    for x in synchronous_scenario().samples() {
        s += &format!("{},{},{},{}\n", x.t, x.p_aw / 100.0, x.flow * 1e3, x.p_mus.unwrap() / 100.0);
    }
    std::fs::write(&path, s).unwrap();
    let out = dir.path().join("o");
    let p = path.to_str().unwrap();
    let (code, stdout, _) = run(&["--trace", p, "--out", out.to_str().unwrap(), "--threshold", "cycle_late=0.05"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("delayed cycles        10"), "{stdout}");
    let (code, _, stderr) = run(&["--trace", p, "--out", out.to_str().unwrap(), "--threshold", "relax_fraction=2"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("relax_fraction` = 2 is out of range") && stderr.contains("< 1"), "{stderr}");
    // in the unit it is set in (L/s, hPa), not SI
    let (code, _, stderr) = run(&["--trace", p, "--out", out.to_str().unwrap(), "--threshold", "pressure_rise=-0.5"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("`pressure_rise` = -0.5 hPa is out of range"), "{stderr}");
    // a negative number is a value, not an option
    let (code, _, stderr) = run(&["--trace", p, "--out", out.to_str().unwrap(), "--plot-seconds", "-1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--plot-seconds -1 is out of range: allowed 0 ≤ S ≤ 3600"), "{stderr}");
    let (code, _, stderr) = run(&["--trace", p, "--out", out.to_str().unwrap(), "--threshold", "bogus=1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("unknown key `bogus`"), "{stderr}");
}

#[test]
fn errors_name_the_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let case = |name: &str, text: &str, extra: &[&str]| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let mut args = vec!["--trace", p.to_str().unwrap(), "--out", o];
        args.extend_from_slice(extra);
        let (code, _, stderr) = run(&args);
        assert_eq!(code, 2, "{name}: {stderr}");
        stderr
    };
    let e = case("missing.csv", "t [s],p_aw [hPa]\n0,5\n", &[]);
    assert!(e.contains("no column `flow`") && e.contains("t, p_aw"), "{e}");
    let e = case("mono.csv", "t,p_aw,flow\n0,5,0\n0.001,5,0\n0.001,5,0\n", &[]);
    assert!(e.contains("line 4") && e.contains("column `t`") && e.contains("increase"), "{e}");
    let e = case("nonnum.csv", "t,p_aw,flow\n0,5,0\n0.001,five,0\n", &[]);
    assert!(e.contains("line 3") && e.contains("column `p_aw`") && e.contains("`five`"), "{e}");
    let e = case("unit.csv", "t [s],p_aw [psi],flow [L/s]\n0,5,0\n", &[]);
    assert!(e.contains("unknown unit `psi`") && e.contains("hPa|cmH2O|kPa"), "{e}");
    let e = case("ok.csv", "t,p_aw,flow\n0,5,0\n", &["--flow-unit", "gal/h"]);
    assert!(e.contains("--flow-unit gal/h") && e.contains("L/s|L/min|mL/s"), "{e}");
    let e = case("map.csv", "t,p_aw,flow\n0,5,0\n", &["--columns", "flow=Q"]);
    assert!(e.contains("no column `Q` for `flow`"), "{e}");
    assert!(!out.join("breaths.csv").exists(), "no partial breaths.csv after an error");
    // a role given twice, one column for two roles: named, not a misleading cell error
    let e = case("twice.csv", "t,p_aw,flow,p_mus\n0,5,0,0\n", &["--columns", "t=t,t=p_mus"]);
    assert!(e.contains("role `t` is given twice"), "{e}");
    let e = case("shared.csv", "t,p_aw,flow\n0,5,0\n", &["--columns", "flow=p_aw"]);
    assert!(e.contains("column `p_aw` would be both `p_aw` and `flow`"), "{e}");
    let e = case("ok.csv", "t,p_aw,flow\n0,5,0\n", &["--volume-unit", "gal"]);
    assert!(e.contains("--volume-unit gal") && e.contains("L|mL"), "{e}");
    let e = case("semicolon.csv", "t;p_aw;flow\n0;5;0\n", &[]);
    assert!(e.contains("no comma but `;`"), "{e}");
    let e = case("tabs.csv", "t\tp_aw\tflow\n0\t5\t0\n", &[]);
    assert!(e.contains("no comma but tabs"), "{e}");
    // no breath in the trace: the outputs are written, the goal (breaths) is not met
    let e = case("header_only.csv", "t,p_aw,flow\n", &[]);
    assert!(e.contains("no breath found in 0 samples"), "{e}");
    let e = case("two_rows.csv", "t,p_aw,flow\n0,5,0\n0.001,5,0\n", &[]);
    assert!(e.contains("no breath found in 2 samples"), "{e}");
}

/// A volume column in mL: read as litres by default (a unitless header),
/// which gives an implausible Vt that the report points out; with
/// `--volume-unit mL` the breaths equal those of the same trace in litres.
#[test]
fn a_volume_column_in_millilitres() {
    let dir = tempfile::tempdir().unwrap();
    let rc = RcSquare::standard();
    let (mut l, mut ml) = (String::from("t,p_aw,flow,volume\n"), String::from("t,p_aw,flow,volume\n"));
    let mut v = 0.0f64;
    for k in 0..12_500 {
        let t = -0.5 + k as f64 * 1e-3;
        let x = rc.sample(t, false);
        l += &format!("{t},{},{},{}\n", x.p_aw / 100.0, x.flow * 1e3, v * 1e3);
        ml += &format!("{t},{},{},{}\n", x.p_aw / 100.0, x.flow * 1e3, v * 1e6);
        v += x.flow * 1e-3;
    }
    let (a, b) = (dir.path().join("l.csv"), dir.path().join("ml.csv"));
    std::fs::write(&a, l).unwrap();
    std::fs::write(&b, ml).unwrap();
    let oa = dir.path().join("oa");
    let (code, stdout, stderr) = run(&["--trace", a.to_str().unwrap(), "--out", oa.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stdout.contains("note:"), "{stdout}");
    let ob = dir.path().join("ob");
    let (code, stdout, stderr) = run(&["--trace", b.to_str().unwrap(), "--out", ob.to_str().unwrap(), "--volume-unit", "mL"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stdout.contains("note:"), "{stdout}");
    let (head, ra) = read_breaths(&oa);
    let (_, rb) = read_breaths(&ob);
    let vt = col(&head, "vt_insp");
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        assert!((x[vt].unwrap() - y[vt].unwrap()).abs() < 1e-6, "{:?} vs {:?}", x[vt], y[vt]);
    }
    let oc = dir.path().join("oc");
    let (code, stdout, _) = run(&["--trace", b.to_str().unwrap(), "--out", oc.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(stdout.contains("note: the mean Vt") && stdout.contains("--volume-unit"), "{stdout}");
}

#[test]
fn plot_of_the_first_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    write_trace(&a, "t [s],p_aw [hPa],flow [L/s]", 1e-3, 100.0, false);
    let out = analyze_to(&dir, "o", &a, &["--plot-seconds", "5"]);
    for f in ["breaths_window.svg", "breaths_window.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    let off = analyze_to(&dir, "off", &a, &["--plot-seconds", "0"]);
    assert!(!off.join("breaths_window.png").exists());
    let (code, _, stderr) = run(&["--trace", a.to_str().unwrap(), "--out", off.to_str().unwrap(), "--plot-seconds=-1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--plot-seconds") && stderr.contains("0 ≤ S ≤ 3600"), "{stderr}");
}

/// A `.partial` log (a run that did not finish) is read like any trace, and
/// the output says that it is partial; a complete file does not say so.
#[test]
fn a_partial_log_is_read_and_said_to_be_partial() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::from("time,p_aw,flow,p_mus\n");
    for x in asynchrony_scenario().samples() {
        s += &format!("{},{},{},{}\n", x.t, x.p_aw / 100.0, x.flow * 1e3, x.p_mus.unwrap() / 100.0);
    }
    for name in ["run.csv.1234-5-0.partial", "run.csv"] {
        let path = dir.path().join(name);
        std::fs::write(&path, &s).unwrap();
        let out = dir.path().join(format!("o-{name}"));
        let (code, stdout, stderr) = run(&["--trace", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{stderr}");
        assert_eq!(stdout.contains("PARTIAL log"), name.ends_with(".partial"), "{name}: {stdout}");
    }
}

/// `experiment lung-model` writes the breath analysis of its own samples:
/// breaths.csv equals `testlung analyze` of its trace.csv (to the rounding of
/// the trace's decimal columns), the trace's `breath_*` columns (the on-line
/// analysis) step to each breath's values when it becomes final, and
/// report.md ends with the per-breath section.
#[test]
fn runs_write_the_breaths_of_their_own_trace() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("exp");
    let o = Command::new(bin())
        .args(["experiment", "lung-model", "--duration", "20", "--out", sim.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["breaths.csv", "summary.json", "breaths_window.svg", "breaths_bars.png"] {
        assert!(sim.join(f).exists(), "{f}");
    }
    let report = std::fs::read_to_string(sim.join("report.md")).unwrap();
    assert!(report.contains("## Breaths") && report.contains("| # | t_start/s |"), "{report}");
    let an = analyze_patient(&dir, &sim.join("trace.csv"));
    let ((h1, own), (_, again)) = (read_breaths(&sim), read_breaths(&an));
    assert!(own.len() >= 4, "{} breaths in 20 s at 15/min", own.len());
    assert_eq!(own.len(), again.len());
    for (a, b) in own.iter().zip(&again) {
        for (x, y) in a.iter().zip(b) {
            match (x, y) {
                (Some(x), Some(y)) => assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}"),
                _ => assert_eq!(x.is_some(), y.is_some()),
            }
        }
    }
    // the on-line columns of trace.csv
    let text = std::fs::read_to_string(sim.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let (cc, cv, ct) = (col(&head, "breath_count"), col(&head, "breath_vt_insp"), col(&head, "breath_t_i"));
    let (vt, ti) = (col(&h1, "vt_insp"), col(&h1, "t_i"));
    let mut last = 0usize;
    for l in lines {
        let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let n = c[cc] as usize;
        if n != last {
            assert_eq!(n, last + 1);
            let row = &own[n - 1];
            assert!((c[cv] - row[vt].unwrap()).abs() <= 1e-9 * c[cv].abs(), "breath {n}: {} vs {:?}", c[cv], row[vt]);
            assert!((c[ct] - row[ti].unwrap()).abs() <= 1e-9, "breath {n}");
            last = n;
        }
    }
    assert!(last + 2 >= own.len() && last > 0, "{last} of {}", own.len());
}

fn analyze_patient(dir: &tempfile::TempDir, trace: &Path) -> PathBuf {
    let out = dir.path().join("an");
    let (code, stdout, stderr) = run(&["--trace", trace.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("patient side: yes"), "{stdout}");
    out
}

/// A preterm's whole inspiration stays below the default flow thresholds
/// (peak ≈ 0.04 L/s against flow_on 0.05 L/s). `simulate --patient preterm`
/// analyzes with the preset's own (0.004 L/s): a breath per effort, none
/// ineffective; `analyze` on the same trace with the defaults finds almost
/// nothing and says why, and with the preset's thresholds finds what
/// simulate found.
#[test]
fn a_preterm_is_analyzed_with_thresholds_for_its_flow() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let o = Command::new(bin())
        .args(["simulate", "--patient", "preterm", "--duration", "30", "--out", sim.to_str().unwrap()])
        .output()
        .unwrap();
    // the paper rig misses the preterm's tidal volume (exit 2, issue 10's criterion); the outputs are written
    assert!(sim.join("summary.json").exists(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap()).unwrap();
    let (breaths, efforts) = (summary["breaths"].as_u64().unwrap(), summary["efforts"].as_u64().unwrap());
    let ineffective = summary["asynchrony"]["ineffective_efforts"].as_u64().unwrap();
    // 60/min for 30 s; the first effort is in progress before the analysis arms
    assert!(efforts >= 29 && breaths + 1 >= efforts && ineffective == 0, "{breaths} breaths, {efforts} efforts, {ineffective} ineffective");
    assert_eq!(summary["asynchrony"]["events"].as_u64(), Some(0), "{summary}");
    let trace = sim.join("trace.csv");
    let (code, stdout, _) = run(&["--trace", trace.to_str().unwrap(), "--out", dir.path().join("a").to_str().unwrap()]);
    assert!(stdout.contains("note: the trace's peak inspiratory flow") && stdout.contains("--threshold flow_on="), "{stdout}");
    let few = std::fs::read_to_string(dir.path().join("a/summary.json")).ok();
    let few_breaths = few.map(|t| serde_json::from_str::<serde_json::Value>(&t).unwrap()["breaths"].as_u64().unwrap()).unwrap_or(0);
    assert!(few_breaths * 4 < breaths, "exit {code}: {few_breaths} breaths with the defaults");
    let out = dir.path().join("b");
    let (code, stdout, stderr) =
        run(&["--trace", trace.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threshold", "flow_on=0.004", "--threshold", "flow_off=0.004"]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(!stdout.contains("peak inspiratory flow"), "{stdout}");
    let (_, ours) = read_breaths(&out);
    let (_, sims) = read_breaths(&sim);
    assert_eq!(ours.len(), sims.len());
    same_rows(&ours, &sims, 1e-9, "analyze vs simulate's breaths.csv");
}

/// A noisy p_mus is said, not read as an asynchronous patient: the effort
/// rules take every dip below −effort_onset (0) for an onset, so Gaussian
/// noise of σ 0.1 hPa on the 60 s paper trace's p_mus (15 efforts) makes
/// thousands of "ineffective efforts". `analyze` notes it (the counts, the
/// 0.5 hPa depth) and calls the patient side not reliable. The clean trace,
/// at 1 kHz and decimated to 100 Hz, and every preset's clean trace (other
/// shapes: half-sine, continuous paper), have no such note.
#[test]
fn a_noisy_p_mus_is_said_and_a_clean_one_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let sim = |args: &[&str], name: &str| -> PathBuf {
        let out = dir.path().join(name);
        let o = Command::new(bin()).arg("simulate").args(args).args(["--duration", "60", "--out", out.to_str().unwrap()]).output().unwrap();
        assert!(out.join("trace.csv").exists(), "{}", String::from_utf8_lossy(&o.stderr));
        out.join("trace.csv")
    };
    let full = sim(&[], "paper");
    // from t = 3 s on, at rest between two efforts (the first starts at t = 0:
    // with noise on its first sample it would be in progress at the start, not counted)
    let text: String = std::fs::read_to_string(&full)
        .unwrap()
        .lines()
        .enumerate()
        .filter(|(i, l)| *i == 0 || l.split(',').next().and_then(|t| t.parse::<f64>().ok()).is_some_and(|t| t >= 3.0))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let clean = dir.path().join("clean.csv");
    std::fs::write(&clean, &text).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let ip = head.iter().position(|h| h.starts_with("p_mus")).unwrap();
    // Box–Muller on the support's seeded uniform generator
    let mut rng = Rng(7);
    let mut normal = || (-2.0 * (1.0 - rng.uniform()).ln()).sqrt() * (2.0 * std::f64::consts::PI * rng.uniform()).cos();
    let (mut noisy, mut decimated) = (String::new(), String::new());
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            noisy += line;
            decimated += line;
        } else {
            let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
            if i % 10 == 1 {
                decimated += &f.join(",");
                decimated.push('\n');
            }
            f[ip] = format!("{}", f[ip].parse::<f64>().unwrap() + 0.1 * normal());
            noisy += &f.join(",");
        }
        noisy.push('\n');
        if i == 0 {
            decimated.push('\n');
        }
    }
    let write = |name: &str, s: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, s).unwrap();
        p
    };
    let analyze = |trace: &Path, name: &str| -> String {
        let out = dir.path().join(name);
        let (code, stdout, stderr) = run(&["--trace", trace.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{stdout}\n{stderr}");
        stdout
    };
    let noisy_trace = write("noisy.csv", &noisy);
    let n = analyze(&noisy_trace, "an");
    assert!(n.contains("note: p_mus looks noisy") && n.contains("patient side: not reliable"), "{n}");
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(name).join("summary.json")).unwrap()).unwrap()
    };
    assert!(read("an")["efforts"].as_u64().unwrap() > 1000, "{}", read("an"));
    // the note estimates the noise (σ 0.1 hPa, to 10 %) and gives the recipe at about 10 σ
    let sigma: f64 = n.split("σ ≈ ").nth(1).and_then(|r| r.split(' ').next()).and_then(|x| x.parse().ok()).unwrap();
    assert!((sigma - 0.1).abs() < 0.01, "σ {sigma}: {n}");
    assert!(n.contains("--effort-min-depth 1 --threshold nadir_rise=1"), "{n}");
    // the recipe: the clean trace's efforts, none ineffective, no asynchrony, its trigger delay to 1 ms
    let out = dir.path().join("ag");
    let (code, g, err) = run(&[
        "--trace", noisy_trace.to_str().unwrap(), "--out", out.to_str().unwrap(),
        "--effort-min-depth", "1", "--threshold", "nadir_rise=1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!g.contains("p_mus looks noisy") && g.contains("patient side: yes"), "{g}");
    let _ = analyze(&clean, "ac0");
    let (gs, cs) = (read("ag"), read("ac0"));
    assert_eq!(gs["efforts"], cs["efforts"], "gated {gs}\nclean {cs}");
    assert_eq!(gs["asynchrony"]["ineffective_efforts"], 0, "{gs}");
    assert_eq!(gs["asynchrony"]["index_percent"].as_f64(), Some(0.0), "{gs}");
    let td = |v: &serde_json::Value| v["means"]["trigger_delay_flow_s"].as_f64().unwrap_or(f64::NAN);
    assert!((td(&gs) - td(&cs)).abs() < 1e-3, "trigger delay to flow {} vs {} s", td(&gs), td(&cs));
    // without nadir_rise the noise confirms each nadir early: every breath reads as a delayed cycle
    let out2 = dir.path().join("ag2");
    let (code, _, err) = run(&["--trace", noisy_trace.to_str().unwrap(), "--out", out2.to_str().unwrap(), "--effort-min-depth", "1"]);
    assert_eq!(code, 0, "{err}");
    let g2 = read("ag2");
    assert_eq!(g2["efforts"], cs["efforts"], "{g2}");
    assert!(g2["asynchrony"]["delayed_cycles"].as_u64().unwrap() >= 5, "{g2}");
    // bad depths are refused, naming the option and its range
    for bad in ["-1", "200", "nan"] {
        let (code, _, err) = run(&["--trace", noisy_trace.to_str().unwrap(), "--out", out.to_str().unwrap(), "--effort-min-depth", bad]);
        assert!(code != 0 && err.contains("--effort-min-depth") && err.contains("100 hPa"), "{bad}: {err}");
    }
    let (code, _, err) = run(&[
        "--trace", noisy_trace.to_str().unwrap(), "--out", out.to_str().unwrap(),
        "--effort-min-depth", "0.2", "--threshold", "effort_onset=0.3",
    ]);
    assert!(code != 0 && err.contains("deeper than effort_onset"), "{err}");
    for (trace, name) in [(clean.clone(), "ac"), (write("dec.csv", &decimated), "ad")] {
        let c = analyze(&trace, name);
        assert!(!c.contains("p_mus looks noisy") && c.contains("patient side: yes"), "{name}: {c}");
    }
    for p in ["normal_adult", "neonate_term", "preterm", "copd"] {
        let t = sim(&["--patient", p, "--set", "rig.size=adult"], p);
        let c = analyze(&t, &format!("a_{p}"));
        assert!(!c.contains("p_mus looks noisy"), "{p}: {c}");
    }
}

/// An export whose volume column restarts at 0 at each breath start hides a
/// leak (Vt_exp = Vt_insp by construction): `analyze` notes the steps the
/// flow does not explain and `--columns volume=` leaves the column out, so
/// the integrated flow shows the leak. The trace: the paper's 60 s run with
/// 10 % of each expiration lost (the negative flow scaled by 0.9) and its
/// volume integrated from that flow, reset at the breath starts its clean
/// analysis found.
#[test]
fn a_volume_column_that_resets_at_each_breath_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let o = Command::new(bin()).args(["simulate", "--duration", "60", "--out", sim.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (head, rows) = read_breaths(&sim);
    let starts: Vec<f64> = rows.iter().map(|r| r[col(&head, "t_start")].unwrap()).collect();
    let text = std::fs::read_to_string(sim.join("trace.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| h.split(" [").next() == Some(name)).unwrap();
    let (it, iq, iv) = (at("t"), at("flow"), at("volume"));
    let mut out = String::from(text.lines().next().unwrap());
    out.push('\n');
    let (mut v, mut prev, mut next) = (0.0, None::<(f64, f64)>, 0);
    for line in text.lines().skip(1) {
        let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
        let t: f64 = f[it].parse().unwrap();
        let q0: f64 = f[iq].parse().unwrap();
        let q = if q0 > 0.0 { q0 } else { 0.9 * q0 };
        if let Some((tp, qp)) = prev {
            v += 0.5 * (q + qp) * (t - tp);
        }
        if next < starts.len() && t >= starts[next] - 1e-9 {
            v = 0.0;
            next += 1;
        }
        prev = Some((t, q));
        f[iq] = format!("{q}");
        f[iv] = format!("{v}");
        out += &f.join(",");
        out.push('\n');
    }
    let trace = dir.path().join("reset.csv");
    std::fs::write(&trace, out).unwrap();
    let vt = |out: &Path| -> (f64, f64) {
        let (h, r) = read_breaths(out);
        let mean = |c: usize| r.iter().map(|x| x[c].unwrap()).sum::<f64>() / r.len() as f64;
        (mean(col(&h, "vt_insp")), mean(col(&h, "vt_exp")))
    };
    let a = dir.path().join("a");
    let (code, stdout, stderr) = run(&["--trace", trace.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("note: the volume column steps") && stdout.contains("--columns volume="), "{stdout}");
    let (vi, ve) = vt(&a);
    assert!((vi - ve).abs() < 0.02 * vi, "with the resetting column the leak is hidden: {vi} / {ve} mL");
    let b = dir.path().join("b");
    let (code, stdout, stderr) = run(&["--trace", trace.to_str().unwrap(), "--columns", "volume=", "--out", b.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("volume: integrated flow") && !stdout.contains("volume column steps"), "{stdout}");
    let (vi2, ve2) = vt(&b);
    assert!(ve2 < 0.95 * vi2 && (vi2 - vi).abs() < 0.01 * vi, "the integrated flow shows the leak: {vi2} / {ve2} mL");
    // the simulation's own trace has no such steps; a required role cannot be left out
    let (_, stdout, _) = run(&["--trace", sim.join("trace.csv").to_str().unwrap(), "--out", dir.path().join("c").to_str().unwrap()]);
    assert!(!stdout.contains("volume column steps"), "{stdout}");
    let (code, _, stderr) = run(&["--trace", trace.to_str().unwrap(), "--columns", "flow=", "--out", b.to_str().unwrap()]);
    assert!(code != 0 && stderr.contains("`flow` is required"), "{stderr}");
}
