//! `testlung sweep`: every row equals the same run made one by one with
//! `testlung simulate --set …` (and `--ventilator` for a ventilated run),
//! whatever the number of worker threads; bad grids are refused before any
//! run starts.

mod cli_support;

use cli_support::{stderr, testlung as bin};
use std::path::Path;

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    (header, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

fn cell(header: &[String], row: &[String], name: &str) -> f64 {
    let i = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    row[i].parse().unwrap_or_else(|_| panic!("{name}: `{}`", row[i]))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// metrics.json prints its values rounded to 15 significant digits
/// (`units::fmt_edge`), summary.csv at full precision.
fn same(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-14 * a.abs().max(b.abs()), "{what}: {a} vs {b}");
}

const GRID: &str = r#"
[base]
"sim.duration" = 8
[grid]
patient = ["paper", "child_1y"]
"rig.seed" = [3, 4]
[[run]]
"ventilator.mode" = "psv"
"ventilator.p_support" = 8
"rig.friction" = 0.5
"#;

#[test]
fn each_row_equals_the_run_made_alone_on_one_or_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("grid.toml");
    std::fs::write(&grid, GRID).unwrap();
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.path().join(format!("sweep{jobs}"));
        let o = bin().args(["sweep", "--grid"]).arg(&grid).args(["--jobs", jobs, "--out"]).arg(&out).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains(&format!("5 runs on {jobs} threads: 40 simulated s")), "{stdout}");
        tables.push(std::fs::read_to_string(out.join("summary.csv")).unwrap());
        assert!(out.join("summary.md").is_file());
    }
    assert_eq!(tables[0], tables[1], "the thread count changed a result");
    let (h, rows) = csv_rows(&dir.path().join("sweep1/summary.csv"));
    assert_eq!(rows.len(), 5);
    // the four lung runs, alone
    for (i, (patient, seed)) in [("paper", 3), ("paper", 4), ("child_1y", 3), ("child_1y", 4)].iter().enumerate() {
        assert_eq!((rows[i][1].as_str(), rows[i][2].as_str()), (*patient, seed.to_string().as_str()), "{h:?}");
        let out = dir.path().join(format!("alone{i}"));
        let o = bin()
            .args(["simulate", "--patient", patient, "--set", "sim.duration=8", "--set", &format!("rig.seed={seed}"), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let m = json(&out.join("metrics.json"));
        for (col, key) in [("flow_rmse [L/s]", "flow_rmse_lps"), ("flow_max_error [L/s]", "flow_max_error_lps"), ("end_stop_time [s]", "rig_end_stop_time_s")] {
            same(cell(&h, &rows[i], col), m[key].as_f64().unwrap(), &format!("run {i} {col}"));
        }
    }
    // the ventilated run, alone
    let out = dir.path().join("alone_psv");
    let o = bin()
        .args(["simulate", "--ventilator", "psv", "--set", "ventilator.p_support=8", "--set", "rig.friction=0.5", "--set", "sim.duration=8", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    // PSV on the paper's lung reaches the rig's end stops: alone, that run
    // completes and exits 2 naming the limits; in the sweep its row says so
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("could not follow its reference") && stderr(&o).contains("(outputs written)"), "{}", stderr(&o));
    let st = h.iter().position(|c| c == "status").unwrap();
    assert_eq!(rows[4][st], "rig limited");
    let m = json(&out.join("metrics.json"));
    same(cell(&h, &rows[4], "flow_rmse [L/s]"), m["flow_rmse_lps"].as_f64().unwrap(), "ventilated flow RMSE");
    let s = json(&out.join("summary.json"));
    assert_eq!(cell(&h, &rows[4], "breaths [1]"), s["breaths"].as_f64().unwrap());
    assert_eq!(cell(&h, &rows[4], "double_triggers [1]"), s["asynchrony"]["double_triggers"].as_f64().unwrap());
    let vt_ml = s["means"]["vt_insp_mL"].as_f64().unwrap();
    assert!((cell(&h, &rows[4], "vt_insp [mL]") / vt_ml - 1.0).abs() < 1e-6, "Vt {} vs {vt_ml} mL", cell(&h, &rows[4], "vt_insp [mL]"));
    let td = s["means"]["trigger_delay_pressure_s"].as_f64().unwrap();
    assert!((cell(&h, &rows[4], "trigger_delay [ms]") / 1e3 - td).abs() < 1e-9, "trigger delay");
    assert!(cell(&h, &rows[4], "breaths [1]") >= 1.0);
}

#[test]
fn a_bad_run_is_refused_before_any_run_starts() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("grid.toml");
    std::fs::write(&grid, "[grid]\n\"rig.friction\" = [1.0, -3.0]\n").unwrap();
    let out = dir.path().join("o");
    let o = bin().args(["sweep", "--grid"]).arg(&grid).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("run 1 (rig.friction=-3)") && e.contains("rig.friction"), "{e}");
    assert!(!out.join("summary.csv").exists(), "nothing runs when a run is refused");
    // a grid with a ventilator key but no mode
    std::fs::write(&grid, "[grid]\n\"ventilator.peep\" = [5]\n").unwrap();
    let o = bin().args(["sweep", "--grid"]).arg(&grid).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("ventilator keys need ventilator.mode"), "{}", stderr(&o));
    // a run the loop refuses when built (a patient the paper rig cannot hold):
    // refused before the first run starts, as `simulate` refuses it
    std::fs::write(&grid, "[grid]\npatient = [\"neonate_term\", \"normal_adult\"]\n").unwrap();
    let o = bin().args(["sweep", "--grid"]).arg(&grid).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("run 1 (patient=normal_adult)") && e.contains("rig holds"), "{e}");
    assert!(!out.join("summary.csv").exists(), "nothing runs when a run is refused");
}

/// A run that completes while the rig cannot follow (the adult patient on
/// the paper rig with the volume check off: end stops) is `rig limited`,
/// one that follows is `ok`.
#[test]
fn a_run_the_rig_cannot_follow_is_marked() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("grid.toml");
    std::fs::write(&grid, "[base]\n\"sim.duration\" = 8.0\n\"reference.volume_check\" = false\n[grid]\npatient = [\"paper\", \"normal_adult\"]\n").unwrap();
    let out = dir.path().join("o");
    let o = bin().args(["sweep", "--grid"]).arg(&grid).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (head, rows) = csv_rows(&out.join("summary.csv"));
    let st = head.iter().position(|h| h == "status").unwrap();
    assert_eq!(rows[0][st], "ok", "{rows:?}");
    assert!(cell(&head, &rows[1], "end_stop_time [s]") > 0.0, "{rows:?}");
    assert_eq!(rows[1][st], "rig limited", "{rows:?}");
}
