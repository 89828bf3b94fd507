//! `testlung simulate --ventilator`: the files it writes, the breaths of a
//! controlled PCV run where every time is known in advance, and the errors.

use std::process::Command;

fn testlung() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testlung"))
}

/// PCV without patient trigger at 12/min on a passive lung: mandatory breaths
/// at 5, 10, 15 s (the timer starts at t = 0), cycle-off 1 s after each; the analysis (pressure
/// segmentation) sees the same breaths with T_i = 1 s and PIP = PEEP + 10 hPa.
#[test]
fn pcv_controlled_breaths_are_where_the_settings_put_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = testlung()
        .args(["simulate", "--ventilator", "pcv", "--duration", "16", "--set", "effort.enabled=false"])
        .args(["--set", "ventilator.trigger=off", "--set", "ventilator.rise_time=0", "--set", "ventilator.p_insp=8"])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    // a pressure step with no rise time asks the paper's lung (R 1 hPa·s/L)
    // for ≈ 8 L/s at each breath start: the rig saturates there for a few
    // ms, so the run completes, writes everything and exits 2 saying so
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("could not follow its reference") && stderr.contains("duty saturated 3 times"), "{stderr}");
    assert!(stdout.contains("ventilator: 3 breath starts (0 triggered, 3 mandatory;"), "{stdout}");
    let ev = std::fs::read_to_string(dir.path().join("ventilator_events.csv")).unwrap();
    let rows: Vec<&str> = ev.lines().skip(1).collect();
    assert_eq!(
        rows,
        ["5,2,mandatory_start", "6,3,cycle_off", "10,2,mandatory_start", "11,3,cycle_off", "15,2,mandatory_start", "16,3,cycle_off"][..5]
    );
    let breaths = std::fs::read_to_string(dir.path().join("breaths.csv")).unwrap();
    let header: Vec<&str> = breaths.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.split(" [").next() == Some(name)).unwrap();
    let rows: Vec<Vec<f64>> =
        breaths.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap_or(f64::NAN)).collect()).collect();
    // the breath at 15 s is still open at 16 s
    assert_eq!(rows.len(), 2, "{breaths}");
    assert_eq!([rows[0][col("t_start")], rows[1][col("t_start")]], [5.0, 10.0]);
    for r in &rows {
        assert!((r[col("t_i")] - 1.0).abs() < 1.5e-3, "T_i {}", r[col("t_i")]);
        assert!((r[col("pip")] - 13.0).abs() < 1e-9, "PIP {}", r[col("pip")]);
        assert!((r[col("peep")] - 5.0).abs() < 1e-9);
    }
    for f in ["trace.csv", "metrics.json", "summary.json", "breaths_window.svg"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
}

#[test]
fn bad_ventilator_settings_are_refused_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = testlung().args(args).arg("--out").arg(dir.path()).output().unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
    };
    let (c, e) = run(&["simulate", "--ventilator", "psv", "--set", "ventilator.peep=31"]);
    assert_eq!(c, Some(2));
    assert!(e.contains("ventilator.peep = 31 hPa is out of range: allowed 0 … 30 hPa"), "{e}");
    let (c, e) = run(&["simulate", "--ventilator", "bipap"]);
    assert_eq!(c, Some(2));
    assert!(e.contains("--ventilator: ventilator.mode = `bipap` is not one of"), "{e}");
    let (c, e) = run(&["simulate", "--set", "ventilator.peep=5"]);
    assert_eq!(c, Some(2));
    assert!(e.contains("ventilator keys need --ventilator"), "{e}");
    let (c, e) = run(&["simulate", "--ventilator", "psv", "--set", "ventilator.ts=0.002"]);
    assert_eq!(c, Some(2));
    assert!(e.contains("differs from the lung's sim.ts"), "{e}");
}

/// CPAP has no ventilator cycles (a constant pressure): the analysis takes
/// the patient's breaths by flow. normal_adult breathes at 15/min: in 30 s 7
/// complete breaths 4 s apart, each triggered by its effort, none flagged
/// (pressure segmentation found none and called all 7 efforts ineffective).
#[test]
fn cpap_breaths_are_the_patients_breaths() {
    let dir = tempfile::tempdir().unwrap();
    let out = testlung()
        .args(["simulate", "--ventilator", "cpap", "--patient", "normal_adult", "--set", "rig.size=adult", "--set", "reference.placement=auto"])
        .args(["--duration", "30", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["breaths"].as_u64(), Some(7), "{s}");
    assert_eq!(s["asynchrony"]["ineffective_efforts"].as_u64(), Some(0), "{s}");
    assert_eq!(s["asynchrony"]["index_percent"].as_f64(), Some(0.0), "{s}");
    let breaths = std::fs::read_to_string(dir.path().join("breaths.csv")).unwrap();
    let header: Vec<&str> = breaths.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.split(" [").next() == Some(name)).unwrap();
    for (n, l) in breaths.lines().skip(1).enumerate() {
        let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        assert!((c[col("t_start")] - 4.0 * n as f64).abs() < 0.02, "{l}");
        assert_eq!(c[col("triggered")], 1.0, "{l}");
        assert!((c[col("vt_insp")] - 380.0).abs() < 20.0, "Vt {l}");
    }
}

/// VC-AC (vt 150 mL, 30 L/min) on `normal_adult` with its 8 hPa effort on the
/// adult rig: the patient pulls more than the set flow, so the pressure
/// barely rises above PEEP (PIP 5.9–7.5 hPa) and the pressure rule cut the
/// breaths short (Vt_insp 90–114 mL, T_i 0.16–0.26 s: a ventilator that
/// "under-delivers" by a third, which it does not). Segmented on the
/// ventilator's own phase (the coupled run's default), every breath starts
/// and cycles at the ventilator's events (ventilator_events.csv, to the
/// step) and its Vt_insp is the set 150 mL within 2 mL (the ventilator cycles
/// on its integral of the measured flow, the analysis integrates the same
/// flow); `monitor.breath_segment = pressure` still gives the old, shorter
/// breaths (so the check can fail).
#[test]
fn volume_control_breaths_are_the_ventilators_own() {
    let run = |extra: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let out = testlung()
            .args(["simulate", "--ventilator", "vcv", "--patient", "normal_adult", "--set", "rig.size=adult", "--duration", "12"])
            .args(extra)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let ev: Vec<(f64, String)> = std::fs::read_to_string(dir.path().join("ventilator_events.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].parse().unwrap(), f[2].to_string())
            })
            .collect();
        let text = std::fs::read_to_string(dir.path().join("breaths.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| h.split(" [").next() == Some(name)).unwrap();
        let (ts, te, vt) = (col("t_start"), col("t_insp_end"), col("vt_insp"));
        let rows: Vec<(f64, f64, f64)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
                (f[ts], f[te], f[vt])
            })
            .collect();
        (ev, rows)
    };
    let (ev, rows) = run(&[]);
    let starts: Vec<f64> = ev.iter().filter(|(_, n)| n.ends_with("_start")).map(|(t, _)| *t).collect();
    let offs: Vec<f64> = ev.iter().filter(|(_, n)| n == "cycle_off").map(|(t, _)| *t).collect();
    assert!(rows.len() >= 5, "{rows:?}");
    for (i, (t0, t1, v)) in rows.iter().enumerate() {
        assert!((t0 - starts[i]).abs() < 0.5e-3, "breath {i} starts at {t0}, the ventilator at {}", starts[i]);
        assert!((t1 - offs[i]).abs() < 0.5e-3, "breath {i} ends at {t1}, the ventilator cycled at {}", offs[i]);
        assert!((v - 150.0).abs() < 2.0, "breath {i}: Vt_insp {v} mL, set 150");
    }
    let (_, by_pressure) = run(&["--set", "monitor.breath_segment=pressure"]);
    assert!(by_pressure.iter().any(|(_, _, v)| *v < 130.0), "the pressure rule's breaths: {by_pressure:?}");
}

/// `monitor.breath_segment = phase` needs the in-process ventilator: without
/// it `simulate` refuses it naming the key, and `analyze --segment phase` too.
#[test]
fn phase_segmentation_needs_the_ventilator() {
    let dir = tempfile::tempdir().unwrap();
    let out = testlung()
        .args(["simulate", "--duration", "1", "--set", "monitor.breath_segment=phase", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("monitor.breath_segment = \"phase\"") && err.contains("--ventilator"), "{err}");
    let trace = dir.path().join("mini.csv");
    std::fs::write(&trace, "t [s],p_aw [hPa],flow [L/s]\n0,5,0\n0.001,5,0\n").unwrap();
    let out = testlung().args(["analyze", "--segment", "phase", "--trace"]).arg(&trace).arg("--out").arg(dir.path().join("a")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--segment phase") && err.contains("--columns phase=NAME"), "{err}");
}

/// A recording with the ventilator's phase as a column (1 inspiration, 0
/// expiration) — here simulate's VC-AC trace with the phase rebuilt from its
/// ventilator_events.csv: `analyze --segment phase --columns phase=…` finds
/// the breaths the in-process run found with the ventilator's declared phase,
/// cell for cell.
#[test]
fn analyze_segments_on_a_recorded_phase_column() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let out = testlung()
        .args(["simulate", "--ventilator", "vcv", "--patient", "normal_adult", "--set", "rig.size=adult", "--duration", "12", "--out"])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // the phase at each tick: inspiration from a breath start's tick up to a cycle-off's
    let events: Vec<(f64, bool)> = std::fs::read_to_string(sim.join("ventilator_events.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let t: f64 = f[0].parse().unwrap();
            if f[2].ends_with("_start") {
                Some((t, true))
            } else {
                (f[2] == "cycle_off").then_some((t, false))
            }
        })
        .collect();
    let text = std::fs::read_to_string(sim.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    let mut with_phase = format!("{},vent_phase [1]\n", lines.next().unwrap());
    for l in lines {
        let t: f64 = l.split(',').next().unwrap().parse().unwrap();
        let insp = events.iter().rev().find(|(te, _)| *te <= t + 1e-9).is_some_and(|e| e.1);
        with_phase += &format!("{l},{}\n", insp as u8);
    }
    let trace = dir.path().join("with_phase.csv");
    std::fs::write(&trace, with_phase).unwrap();
    let an = dir.path().join("an");
    let out = testlung()
        .args(["analyze", "--segment", "phase", "--columns", "phase=vent_phase", "--threshold", "backup_rate=15", "--trace"])
        .arg(&trace)
        .arg("--out")
        .arg(&an)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let ours = std::fs::read_to_string(an.join("breaths.csv")).unwrap();
    let theirs = std::fs::read_to_string(sim.join("breaths.csv")).unwrap();
    assert!(ours.lines().count() >= 6, "{ours}");
    // the same breaths; the numbers to the decimals trace.csv keeps (the
    // in-process run analyzed the unrounded samples)
    assert_eq!(ours.lines().count(), theirs.lines().count(), "{ours}\n{theirs}");
    assert_eq!(ours.lines().next(), theirs.lines().next());
    for (a, b) in ours.lines().zip(theirs.lines()).skip(1) {
        for (x, y) in a.split(',').zip(b.split(',')) {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!((x - y).abs() <= 1e-9 * y.abs().max(1e-3), "{x} vs {y}\n{a}\n{b}"),
                _ => assert_eq!(x, y, "{a}\n{b}"),
            }
        }
    }
}
