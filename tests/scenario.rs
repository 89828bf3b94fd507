//! Scenario scripts: validated before the run, applied on the exact step.

use testlung::closed_loop::ClosedLoop;
use testlung::experiment;
use testlung::params::Params;
use testlung::scenario::Scenario;

fn with_scenario(text: &str, name: &str) -> Params {
    let dir = std::env::temp_dir().join(format!("testlung-scenario-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.toml");
    std::fs::write(&f, text).unwrap();
    Params { scenario: f.display().to_string(), ..Params::default() }
}

#[test]
fn a_time_event_lands_on_its_step() {
    // effort off at t = 0.5 s (inside the first inspiration): p_mus is the
    // paper's up to step 499 and 0 from step 500
    let mut p = with_scenario("[[event]]\nt = 0.5\nset = { \"effort.enabled\" = false }\n", "time");
    p.sim.duration = 1.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    assert!(r.trace[499].lung.p_mus < -100.0, "{}", r.trace[499].lung.p_mus);
    assert_eq!(r.trace[500].lung.p_mus, 0.0);
    assert_eq!(r.events.len(), 1);
    assert!((r.events[0].0 - 0.5).abs() < 1e-12);
}

#[test]
fn a_breath_event_lands_on_the_onset_step() {
    // amplitude 10 → 5 hPa at the onset of breath 3 (step 2·4000 + 1 on the
    // 4 s grid, the first step with p_mus ≠ 0 of that breath)
    let mut p = with_scenario("[[event]]\nbreath = 3\nset = { \"effort.amplitude\" = 5.0 }\n", "breath");
    p.sim.duration = 9.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    let pm = |t: f64, a: f64| -a * (1.0 - (-5.0 * t / 1.3f64).exp());
    let k = 8001;
    assert_eq!(r.trace[k].lung.onset_count, 3);
    assert!((r.trace[k].lung.p_mus - pm(1e-3, 500.0)).abs() < 1e-9, "{}", r.trace[k].lung.p_mus);
    assert!((r.trace[4001].lung.p_mus - pm(1e-3, 1000.0)).abs() < 1e-9, "breath 2 keeps 10 hPa");
    assert!((r.trace[k + 499].lung.p_mus - pm(0.5, 500.0)).abs() < 1e-9);
}

#[test]
fn next_breath_waits_for_the_onset() {
    let mut p = with_scenario("[[event]]\nt = 1.0\nat = \"next_breath\"\nset = { \"effort.amplitude\" = 5.0 }\n", "next");
    p.sim.duration = 6.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    assert!((r.events[0].0 - 4.001).abs() < 1e-9, "fired at {}", r.events[0].0);
    assert!(r.trace[1100].lung.p_mus < -900.0, "breath 1 keeps 10 hPa after t = 1 s: {}", r.trace[1100].lung.p_mus);
}

/// The onset steps of a trace (where the onset counter increments).
fn onsets(r: &experiment::RunResult) -> Vec<usize> {
    (1..r.trace.len()).filter(|&k| r.trace[k].lung.onset_count > r.trace[k - 1].lung.onset_count).collect()
}

/// A library patient's effort change that fires at an onset — `breath = N`
/// or `at = "next_breath"` — times the breath that starts there (not the
/// one after it): ards_mild breathes at 17/min (3.529 s), 30/min with T_i
/// 0.8 s from the onset of breath 3 on, and the effort switched off at an
/// onset leaves that breath without p_mus.
#[test]
fn a_library_patients_effort_changes_with_the_breath_the_event_fires_at() {
    let preset = |text: &str, name: &str| {
        let mut p = with_scenario(text, name);
        testlung::config::set_override(&mut p, "patient=ards_mild").unwrap();
        for s in ["rig.size=adult", "reference.placement=auto"] {
            testlung::config::set_override(&mut p, s).unwrap();
        }
        p.sim.duration = 14.0;
        p
    };
    let ts: f64 = 1e-3;
    let n_old = (60.0f64 / 17.0 / ts).round() as usize;
    for (text, name) in [
        ("[[event]]\nbreath = 3\nset = { \"effort.rate\" = 30.0, \"effort.t_insp\" = 0.8, \"effort.t_exp\" = 1.0 }\n", "lib-breath"),
        ("[[event]]\nt = 5\nat = \"next_breath\"\nset = { \"effort.rate\" = 30.0, \"effort.t_insp\" = 0.8, \"effort.t_exp\" = 1.0 }\n", "lib-next"),
    ] {
        let r = experiment::run(&preset(text, name), &mut |_, _| {}).unwrap();
        let on = onsets(&r);
        assert!(on.len() >= 5, "{name}: {on:?}");
        assert_eq!(on[1] - on[0], n_old, "{name}: {on:?}");
        // breath 3 starts at on[2] and is the first at 30/min (2 s)
        assert_eq!(on[3] - on[2], 2000, "{name}: {on:?}");
        assert_eq!(on[4] - on[3], 2000, "{name}: {on:?}");
        assert!((r.events[0].0 - on[2] as f64 * ts).abs() < 1e-9, "{name}: fired at {} s, onset 3 at step {}", r.events[0].0, on[2]);
        // T_i 0.8 s: p_mus relaxes from 0.8 s into breath 3 (phase 2 or 0)
        let ph = |k: usize| r.trace[k].lung.phase;
        assert_eq!(ph(on[2] + 700), 1, "{name}");
        assert_ne!(ph(on[2] + 900), 1, "{name}");
    }
    let r = experiment::run(&preset("[[event]]\nbreath = 3\nset = { \"effort.enabled\" = false }\n", "lib-off"), &mut |_, _| {}).unwrap();
    let k3 = (2 * n_old) as f64 * ts;
    assert!((r.events[0].0 - k3).abs() < 1.5e-3, "fired at {} s", r.events[0].0);
    let after: Vec<f64> = r.trace.iter().filter(|s| s.t >= r.events[0].0).map(|s| s.lung.p_mus).collect();
    assert!(!after.is_empty() && after.iter().all(|&x| x == 0.0), "p_mus after the event: min {}", after.iter().cloned().fold(0.0, f64::min));
}

#[test]
fn a_ramp_moves_linearly() {
    let mut p = with_scenario("[[event]]\nt = 1\nramp = 2\nset = { \"lung.compliance\" = 0.025 }\n", "ramp");
    p.sim.duration = 4.0;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    for _ in 0..2001 {
        cl.step(500.0);
    }
    // half-way through the ramp (step 2000 applied): C = 0.015 + 0.5·0.01
    let c = cl.control().scenario().unwrap().params().lung.compliance;
    assert!((c - 2.0e-7).abs() < 1e-18, "{c}");
}

#[test]
fn bad_scenarios_are_refused_before_the_run_naming_event_and_key() {
    let p = Params::default();
    let cases: [(&str, &[&str]); 12] = [
        // a key without effect from the event on (the paper's effort has no trapezoid), naming its cause
        ("[[event]]\nt = 1\nset = { \"effort.rise\" = 30.0 }\n", &["event 1: effort.rise has no effect", "effort.shape = \"paper\", the run's value", "trapezoid"]),
        // a sigh factor that a later event does not put to use either (only the cough is switched on by then)
        (
            "[[event]]\nt = 1\nset = { \"effort.sigh_factor\" = 2.0 }\n[[event]]\nt = 2\nset = { \"effort.apnea_every\" = 0 }\n",
            &["event 1: effort.sigh_factor has no effect", "effort.sigh_every = 0, the run's value"],
        ),
        // a cough needs the library patient: a run on the paper's lung cannot switch to it
        ("[[event]]\nt = 0.7\nset = { \"effort.cough_every\" = 2, \"effort.cough_amplitude\" = 30.0 }\n", &["event 1", "kind of lung model", "cough"]),
        // so does Rohrer K2 > 0, at the ramp's first step already
        ("[[event]]\nt = 1\nramp = 2\nset = { \"lung.k2\" = 4.0 }\n", &["event 1", "kind of lung model"]),
        // four times the compliance: 2.3 L of tidal volume at the default effort, the 0.36 L rig cannot hold it
        ("[[event]]\nt = 1\nset = { \"lung.compliance\" = 0.06 }\n", &["event 1", "rig holds", "lung.compliance = 0.06"]),
        ("[[event]]\nt = 1\nset = { \"plant.mass\" = 1.0 }\n", &["event 1", "plant.mass", "tunable"]),
        ("[[event]]\nt = 1\nset = { \"lung.complianc\" = 1.0 }\n", &["event 1", "lung.complianc"]),
        ("[[event]]\nt = 1\nset = { \"lung.compliance\" = 9.0 }\n", &["event 1", "lung.compliance", "allowed"]),
        ("[[event]]\nt = 5\nset = { \"effort.amplitude\" = 1.0 }\n[[event]]\nt = 2\nset = { \"effort.amplitude\" = 2.0 }\n", &["event 2", "decrease"]),
        ("[[event]]\nt = 1\nset = { \"effort.rate\" = 30.0 }\n", &["event 1", "T_i + T_e"]),
        // endpoints consistent (1.5 s = 1/40 min), the ramp's step at 90 % is not (1.63 s > 1.6 s)
        (
            "[[event]]\nt = 1\nramp = 10\nset = { \"effort.rate\" = 40.0, \"effort.t_insp\" = 0.6, \"effort.t_exp\" = 0.9 }\n",
            &["event 1", "ramp step", "T_i + T_e"],
        ),
        ("[[event]]\nt = 1\nramp = 5\nset = { \"effort.amplitude\" = 1.0 }\n[[event]]\nt = 3\nset = { \"effort.amplitude\" = 2.0 }\n", &["event 2", "ramp"]),
    ];
    for (text, want) in cases {
        let e = Scenario::parse(text, "s.toml", &p).expect_err(text).to_string();
        for w in want {
            assert!(e.contains(w), "`{w}` missing in: {e}");
        }
    }
    // the shipped examples are valid for the paper's defaults or the presets they name
    for f in ["weaning", "apnea_recovery", "rate_change"] {
        let path = format!("{}/examples/scenarios/{f}.toml", env!("CARGO_MANIFEST_DIR"));
        Scenario::load(std::path::Path::new(&path), &p).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let mut ards = Params::default();
    testlung::config::set_override(&mut ards, "patient=ards_mild").unwrap();
    let path = format!("{}/examples/scenarios/ards_worsening.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::load(std::path::Path::new(&path), &ards).unwrap();
    // a key an event sets that a later event puts to use is kept (a library patient: sighs may start mid-run)
    let mut adult = Params::default();
    testlung::config::set_override(&mut adult, "patient=normal_adult").unwrap();
    testlung::config::set_override(&mut adult, "rig.size=adult").unwrap();
    let text = "[[event]]\nt = 1\nset = { \"effort.sigh_factor\" = 2.0 }\n[[event]]\nt = 2\nset = { \"effort.sigh_every\" = 4 }\n";
    Scenario::parse(text, "s.toml", &adult).unwrap();
    // the same key on a sigmoid lung: the linear compliance is refused
    let mut severe = adult.clone();
    testlung::config::set_override(&mut severe, "patient=ards_severe").unwrap();
    let e = Scenario::parse("[[event]]\nt = 1\nset = { \"lung.compliance\" = 0.03 }\n", "s.toml", &severe).unwrap_err().to_string();
    assert!(e.contains("event 1: lung.compliance has no effect") && e.contains("lung.compliance_model = \"sigmoid\", the run's value"), "{e}");
    Scenario::parse("[[event]]\nt = 1\nset = { \"lung.sigmoid_b\" = 1.0 }\n", "s.toml", &severe).unwrap();
}

/// An event the running loop refuses at its step (the checks before the
/// run cannot see every state-dependent refusal; this scenario is built by
/// hand, past [`Scenario::parse`], with a change of the model's kind) is
/// logged at the time of its step, and the run goes on with the patient as
/// it was.
#[test]
fn a_refused_event_is_logged_at_its_time() {
    let p = Params { sim: testlung::params::SimParams { duration: 1.0, ..Params::default().sim }, ..Params::default() };
    let k2 = testlung::variables::VARIABLES.iter().position(|v| v.name == "lung.k2").unwrap();
    let ev = testlung::scenario::Event { when: testlung::scenario::When::Step(700), next_breath: false, ramp: 0, reals: vec![(k2, 4.0)], others: vec![] };
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let fresh = cl.clone();
    cl.control_mut().set_scenario(testlung::scenario::Player::new(Scenario { events: vec![ev] }, p.clone()));
    let mut again = fresh;
    for k in 0..1000 {
        let (a, b) = (cl.step(500.0), again.step(500.0));
        // nothing changed: the trace is that of the run without the scenario
        assert_eq!(a, b, "step {k}");
    }
    let log = &cl.control().scenario().unwrap().log;
    // what was due, then its refusal, both at 0.7 s (the loop as it was: see
    // `a_refused_event_does_not_ride_along` for the events after it)
    assert_eq!(log.len(), 2, "{log:?}");
    assert!(log.iter().all(|(t, _)| (t - 0.7).abs() < 1e-12), "{log:?}");
    assert_eq!(log[0].1, "lung.k2 = 4");
    assert!(log[1].1.starts_with(testlung::scenario::REFUSED) && log[1].1.contains("structure"), "{:?}", log[1]);
}

/// An event the run ends before (a time after its end, a breath it does
/// not reach) and a ramp still running at the end are reported as not
/// reached, at the run's end; the events that fired are not.
#[test]
fn events_the_run_ends_before_are_reported_not_reached() {
    let text = "[[event]]\nt = 1\nramp = 5\nset = { \"effort.amplitude\" = 8.0 }\n[[event]]\nt = 50\nset = { \"effort.amplitude\" = 5.0 }\n";
    let mut p = with_scenario(text, "late");
    p.sim.duration = 2.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    let late: Vec<_> = r.events.iter().filter(|(_, m)| m.starts_with(testlung::scenario::NOT_REACHED)).collect();
    assert_eq!(late.len(), 2, "{:?}", r.events);
    assert!(late.iter().all(|(t, _)| (t - 2.0).abs() < 1e-12), "{late:?}");
    assert!(late[0].1.contains("event 2 (t = 50 s)"), "{late:?}");
    assert!(late[1].1.contains("ramp of event 1"), "{late:?}");
    assert!(r.events[0].1.contains("effort.amplitude = 8"), "{:?}", r.events);
    let mut p = with_scenario("[[event]]\nbreath = 1000\nset = { \"effort.amplitude\" = 5.0 }\n", "late-breath");
    p.sim.duration = 2.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    assert_eq!(r.events.len(), 1, "{:?}", r.events);
    assert!(r.events[0].1.starts_with(testlung::scenario::NOT_REACHED) && r.events[0].1.contains("breath = 1000"), "{:?}", r.events);
    // played to the end: nothing is reported
    let mut p = with_scenario("[[event]]\nt = 1\nset = { \"effort.amplitude\" = 5.0 }\n", "in-time");
    p.sim.duration = 2.0;
    let r = experiment::run(&p, &mut |_, _| {}).unwrap();
    assert_eq!(r.events.len(), 1, "{:?}", r.events);
}

/// After a refused event the scenario goes on from what the loop last
/// took: a later, valid event is applied, not refused again because the
/// refused change rides along with it.
#[test]
fn a_refused_event_does_not_ride_along() {
    let p = Params { sim: testlung::params::SimParams { duration: 1.0, ..Params::default().sim }, ..Params::default() };
    let idx = |n: &str| testlung::variables::VARIABLES.iter().position(|v| v.name == n).unwrap();
    let at = |k: u64, key: &str, x: f64| testlung::scenario::Event { when: testlung::scenario::When::Step(k), next_breath: false, ramp: 0, reals: vec![(idx(key), x)], others: vec![] };
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    cl.control_mut().set_scenario(testlung::scenario::Player::new(Scenario { events: vec![at(300, "lung.k2", 4.0), at(500, "effort.amplitude", 5.0)] }, p.clone()));
    let trace: Vec<_> = (0..1000).map(|_| cl.step(500.0)).collect();
    let log = &cl.control().scenario().unwrap().log;
    let refused: Vec<_> = log.iter().filter(|(_, m)| m.starts_with(testlung::scenario::REFUSED)).collect();
    assert_eq!(refused.len(), 1, "{log:?}");
    assert!((refused[0].0 - 0.3).abs() < 1e-12, "{log:?}");
    // the paper's p_mus (15) at 10 hPa up to step 499, at 5 hPa from step 500
    let pm = |t: f64, a: f64| -a * (1.0 - (-5.0 * t / 1.3f64).exp());
    assert!((trace[499].lung.p_mus - pm(0.499, 1000.0)).abs() < 1e-6, "{}", trace[499].lung.p_mus);
    assert!((trace[600].lung.p_mus - pm(0.600, 500.0)).abs() < 1e-6, "{}", trace[600].lung.p_mus);
}
