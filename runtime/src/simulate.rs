//! `testlung simulate` and `testlung experiment lung-model|replay`: run the
//! core's closed loop on the virtual rig, print the metrics, write
//! `trace.csv`, `metrics.json`, plots (Fig. 9 and 10 style) and, for the
//! experiments, `report.md` next to the paper's numbers.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use testlung::closed_loop::{AnyController, ClosedLoop, Sample};
use testlung::config;
use testlung::experiment::{self, Experiment, RunResult};
use testlung::files::write_atomic;
use testlung::params::{ControllerKind, Params};
use testlung::units;

use crate::plot::{self, Panel, Series};

/// Options shared by `simulate` and the experiments.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CommonArgs {
    /// TOML configuration (keys as in `testlung config`); applied over the run's defaults.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Controller: hinf (default, the paper's, synthesized), hinf-2dof (the same + reference feed-forward and friction compensation), pi (the paper's baseline), ideal (flow = reference).
    #[arg(long, value_name = "KIND")]
    pub controller: Option<String>,
    /// A controller written by `testlung synthesize` (overrides --controller).
    #[arg(long, value_name = "FILE.toml")]
    pub controller_file: Option<PathBuf>,
    /// Run length in s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Override one parameter, e.g. --set rig.friction=0 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Use the ideal rig (no gravity, friction, noise or delay).
    #[arg(long)]
    pub ideal_rig: bool,
    /// Patient preset (docs/patients.md; `testlung config` lists the keys it
    /// sets); keys of --config and --set override it.
    #[arg(long, value_name = "NAME")]
    pub patient: Option<String>,
    /// Scenario file: a TOML timeline of parameter changes (docs/patients.md §9).
    #[arg(long, value_name = "FILE.toml")]
    pub scenario: Option<PathBuf>,
}

/// Which keys the user gave (configuration file or `--set`), by their full
/// names: decided from the parsed documents, never from the text or from a
/// value that happens to equal the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Given(Vec<String>);

impl Given {
    /// Whether `key` (e.g. `reference.h_schedule`) was given.
    pub fn has(&self, key: &str) -> bool {
        self.0.iter().any(|k| k == key)
    }
}

/// Apply the common options to `p`; returns the keys given. A `[runtime…]`
/// section (a run configuration, or `testlung config`'s output) is checked
/// like `testlung run` checks it, and otherwise ignored.
pub fn apply_common(p: &mut Params, a: &CommonArgs) -> Result<Given> {
    let mut given = Given::default();
    let (mut table, name) = match &a.config {
        Some(c) => {
            let name = c.display().to_string();
            let text = std::fs::read_to_string(c).with_context(|| format!("cannot read config file {name}"))?;
            let mut table = config::parse_table(&text, &name)?;
            crate::run::take_runtime(&mut table, &name)?;
            (table, name)
        }
        None => (toml::Table::new(), "the command line".to_string()),
    };
    if let Some(pat) = &a.patient {
        // as if the file began with `patient = "NAME"`: its keys override the preset
        table.insert("patient".into(), toml::Value::String(pat.clone()));
    }
    given.0 = config::apply_table(p, &table, &name)?;
    if let Some(dir) = a.config.as_ref().and_then(|c| c.parent()) {
        config::rebase_replay_file(p, &given.0, dir);
    }
    if let Some(sc) = &a.scenario {
        p.scenario = sc.display().to_string();
    }
    if a.ideal_rig {
        p.rig = testlung::params::RigParams::ideal();
    }
    for s in &a.set {
        let key = config::set_override(p, s).map_err(|e| anyhow::anyhow!("--set {s}: {e}"))?;
        given.0.push(key.to_string());
    }
    if let Some(k) = &a.controller {
        p.control.kind = ControllerKind::parse(k).map_err(|e| anyhow::anyhow!("--controller: {e}"))?;
    }
    if let Some(d) = a.duration {
        if !(d > 0.0 && d.is_finite() && d <= 1e7) {
            bail!("--duration {d} is out of range: allowed 0 < S ≤ 1e7 s");
        }
        p.sim.duration = d;
    }
    // a zero-length run (sim.duration = 0 in a file or --set) has no metrics to report
    if p.sim.duration.is_nan() || p.sim.duration < p.sim.ts {
        bail!(
            "sim.duration = {} s is shorter than one control step (sim.ts = {} s): nothing would run; allowed {} … 1e7 s",
            units::fmt_edge(p.sim.duration),
            units::fmt_edge(p.sim.ts),
            units::fmt_edge(p.sim.ts)
        );
    }
    Ok(given)
}

/// Run with a progress bar that appears when the run lasts more than a second.
pub fn run_with_progress(p: &Params, controller_file: Option<&Path>) -> Result<RunResult> {
    let start = Instant::now();
    let mut bar: Option<ProgressBar> = None;
    let mut progress = |done: u64, total: u64| {
        if bar.is_none() && start.elapsed() > Duration::from_secs(1) {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template("{spinner} simulating [{bar:40}] {percent}% ({eta} left)")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let result = match controller_file {
        None => experiment::run(p, &mut progress)?,
        Some(f) => {
            let text = std::fs::read_to_string(f).with_context(|| format!("cannot read controller file {}", f.display()))?;
            let k = testlung::control::synthesis::load_controller_toml(&text)
                .with_context(|| format!("controller file {}", f.display()))?;
            let reference = testlung::closed_loop::build_reference(p)?;
            experiment::run_loop(p, ClosedLoop::new(p, reference, AnyController::Hinf(k))?, &mut progress)?
        }
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(result)
}

/// Print the headline metrics.
pub fn print_metrics(r: &RunResult) {
    let m = &r.metrics;
    out!("flow RMSE            {:.4} L/s   (max |error| {:.4} L/s)", units::to_lps(m.flow_rmse), units::to_lps(m.flow_max_error));
    if let (Some(t), Some(tm)) = (m.flow_true_rmse, m.flow_true_max_error) {
        out!("true flow RMSE       {:.4} L/s   (true plate flow vs noise-free reference, max |error| {:.4} L/s)", units::to_lps(t), units::to_lps(tm));
    }
    if let (Some(c), Some(e)) = (m.compliance_mean, m.compliance_rel_error) {
        out!(
            "compliance estimate  {:.5} L/hPa (relative error {:+.2} %, {} breaths)",
            units::L_PER_HPA.from_si(c),
            100.0 * e,
            m.breaths.len()
        );
    }
    if let Some(d) = m.peak_delay_mean {
        out!("insp. peak delay     {d:.4} s");
    }
    if let (Some(o), Some(orel)) = (m.overshoot_mean, m.overshoot_rel_mean) {
        out!("exp. overshoot       {:.1} % ({:.4} L/s)", 100.0 * orel, units::to_lps(o));
    }
    out!(
        "height               {:.2} … {:.2} mm, {:.3} s outside {}…{} mm",
        units::to_mm(m.h_min),
        units::to_mm(m.h_max),
        m.time_outside,
        units::to_mm(m.h_lo),
        units::to_mm(m.h_hi)
    );
    out!("PWM saturation       {:.3} s", m.saturation_time);
    let g = &m.rig;
    if g.clean() {
        out!("rig                  followed the reference throughout (no end stop, no saturation, tracking ok)");
    } else {
        out!(
            "rig CANNOT FOLLOW    end stop {} times ({:.3} s), duty saturated {} times ({:.3} s), tracking lost {} times ({:.3} s)",
            g.stop_episodes, g.stop_time, g.saturation_episodes, g.saturation_time, g.tracking_lost_episodes, g.tracking_lost_time
        );
    }
}

/// Write trace.csv, metrics.json and the plots into `out`.
pub fn write_outputs(out: &Path, r: &RunResult) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
    let mut written = Vec::new();
    let trace = out.join("trace.csv");
    write_atomic(&trace, experiment::trace_csv(&r.trace).as_bytes()).with_context(|| format!("writing {}", trace.display()))?;
    written.push(trace);
    let metrics = out.join("metrics.json");
    let json = serde_json::to_string_pretty(&r.metrics.to_json())?;
    write_atomic(&metrics, json.as_bytes()).with_context(|| format!("writing {}", metrics.display()))?;
    written.push(metrics);
    written.extend(plot_run(out, r)?);
    Ok(written)
}

/// Fig. 9 (flow and height over the run; Fig. 11 for a replay) and Fig. 10 (one breath: flow and PWM).
pub fn plot_run(out: &Path, r: &RunResult) -> Result<Vec<PathBuf>> {
    let tr = &r.trace;
    let series = |label: &str, color, dashed, f: &dyn Fn(&Sample) -> f64, part: &[Sample]| Series {
        label: label.into(),
        color,
        dashed,
        points: part.iter().map(|s| (s.t, f(s))).collect(),
    };
    let flow_panel = |part: &[Sample]| Panel {
        y_label: "flow (L/s)".into(),
        series: vec![
            series("measured", plot::MEASURED, false, &|s| units::to_lps(s.meas.flow_m3ps), part),
            series("reference", plot::REFERENCE, true, &|s| units::to_lps(s.flow_ref), part),
        ],
    };
    let mut files = Vec::new();
    let height_panel = |part: &[Sample]| Panel {
        y_label: "plate height (mm)".into(),
        series: vec![
            series("measured h", plot::MEASURED, false, &|s| units::to_mm(s.meas.h_m), part),
            series("reference h*", plot::REFERENCE, true, &|s| units::to_mm(s.h_ref), part),
        ],
    };
    // Fig. 9 shows a time window: 60 s around the first set-point change
    // (or the first 60 s); the whole run goes to overview.{svg,png}.
    let change = tr.windows(2).position(|w| w[1].h_ref != w[0].h_ref).map(|i| tr[i + 1].t);
    let t_end = tr.last().map(|s| s.t).unwrap_or(0.0);
    let (w0, w1) = match change {
        Some(tc) => ((tc - 20.0).max(0.0), (tc + 40.0).min(t_end)),
        None => (0.0, 60.0f64.min(t_end)),
    };
    let window: Vec<Sample> = tr.iter().filter(|s| s.t >= w0 && s.t <= w1).copied().collect();
    // the lung-model runs are Fig. 9, a replayed recording is Fig. 11
    let fig = match r.params.reference.source {
        testlung::params::FlowSource::Replay => "Fig. 11",
        testlung::params::FlowSource::LungModel => "Fig. 9",
    };
    files.extend(plot::stacked(
        &out.join("flow_height"),
        &format!("Flow and plate height, {w0:.0} … {w1:.0} s (cf. paper {fig})"),
        "time (s)",
        &[flow_panel(&window), height_panel(&window)],
        (1400, 800),
    )?);
    files.extend(plot::stacked(
        &out.join("overview"),
        "Whole run: flow and plate height",
        "time (s)",
        &[flow_panel(tr), height_panel(tr)],
        (1400, 800),
    )?);
    // One breath from the middle of the run (or the middle 4 s without breaths).
    let (a, b) = match r.metrics.breaths.get(r.metrics.breaths.len() / 2) {
        Some(br) => (br.t_start, br.t_end),
        None => {
            let mid = tr.len() as f64 * r.params.sim.ts / 2.0;
            (mid - 2.0, mid + 2.0)
        }
    };
    let part: Vec<Sample> = tr.iter().filter(|s| s.t >= a && s.t < b).copied().collect();
    let fig10 = [
        flow_panel(&part),
        Panel { y_label: "PWM (%)".into(), series: vec![series("u", plot::OTHER, false, &|s| units::to_percent(s.u), &part)] },
    ];
    files.extend(plot::stacked(
        &out.join("breath"),
        &format!("Single breath {a:.1} … {b:.1} s (cf. paper Fig. 10)"),
        "time (s)",
        &fig10,
        (1000, 700),
    )?);
    Ok(files)
}

fn controller_note(p: &Params, file: Option<&Path>) -> String {
    match (file, p.control.kind) {
        (Some(f), _) => format!("controller file {}", f.display()),
        (None, ControllerKind::Hinf) => format!(
            "H∞ loop shaping synthesized at start (γ factor {}, reduced to order {}, Tustin at Ts)",
            p.control.gamma_factor, p.control.order
        ),
        (None, ControllerKind::Hinf2dof) => format!(
            "H∞ loop shaping (γ factor {}, order {}) + reference feed-forward through the nominal inverse, preview {} step(s), friction compensation {} N (hinf-2dof)",
            p.control.gamma_factor, p.control.order, p.control.ff_lead, p.control.friction_comp
        ),
        (None, ControllerKind::Pi) => "PI flow baseline".into(),
        (None, ControllerKind::Ideal) => "ideal (flow = reference)".into(),
    }
}

/// `testlung simulate`.
pub fn simulate(a: &CommonArgs) -> Result<()> {
    let mut p = Params::default();
    apply_common(&mut p, a)?;
    if p.reference.source == testlung::params::FlowSource::Replay && !p.reference.replay_file.is_empty() {
        fit_replay_window(&mut p)?;
    }
    let r = run_with_progress(&p, a.controller_file.as_deref())?;
    out!("simulate: {} s, {}", p.sim.duration, controller_note(&p, a.controller_file.as_deref()));
    print_metrics(&r);
    for (t, what) in &r.events {
        out!("scenario at {} s: {what}", units::fmt_edge(*t));
    }
    for f in write_outputs(&a.out, &r)? {
        out!("wrote {}", f.display());
    }
    Ok(())
}

/// `testlung experiment replay` options.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// Recorded flow CSV: time (s), flow (L/s, or L/min with --lpm).
    #[arg(long, value_name = "FILE.csv")]
    pub flow: PathBuf,
    /// The flow column is in L/min.
    #[arg(long)]
    pub lpm: bool,
    /// Start of the 60 s window in the recording, s.
    #[arg(long, default_value_t = 0.0)]
    pub start: f64,
    /// Volume drift of a real recording: none (default, the paper's
    /// experiment), balance (per-breath volume balancing) or highpass=HZ (a
    /// high-pass of the integrated volume with cut-off HZ, e.g. 0.02). The
    /// corrected recording is written to OUT/replay_input.csv and replayed.
    #[arg(long, value_name = "none|balance|highpass=HZ", default_value = "none")]
    pub drift: String,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// A replay window longer than the recording plays what is there: the
/// window is shortened to the recording (with a note; a looping replay
/// loops it). Returns the recording.
fn fit_replay_window(p: &mut Params) -> Result<testlung::reference::Recording> {
    let rf = &p.reference;
    let rec = testlung::reference::read_recording(Path::new(&rf.replay_file), rf.replay_lpm)?;
    if let Some(note) = rec.window_note(rf.replay_start, rf.replay_length) {
        eprintln!("{note}{}", if rf.replay_loop { ", in a loop" } else { "" });
        p.reference.replay_length = rec.fitting_length(rf.replay_start, rf.replay_length);
    }
    Ok(rec)
}

/// The replay's recording as it will be played: drift removed if asked
/// (then written to `out/replay_input.csv`, L/s, and replayed from there),
/// and a note when the window is longer than the recording.
fn prepare_replay(p: &mut Params, r: &ReplayArgs, out: &Path) -> Result<()> {
    use testlung::reference::Drift;
    let drift = Drift::parse(&r.drift).map_err(|e| anyhow::anyhow!("--drift {e}"))?;
    let rec = fit_replay_window(p)?;
    if drift == Drift::None {
        return Ok(());
    }
    let fixed = rec.without_drift(drift);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
    let file = out.join("replay_input.csv");
    let mut csv = String::from("t_s,flow_lps\n");
    for (t, q) in fixed.t.iter().zip(&fixed.flow) {
        csv += &format!("{t:?},{:?}\n", units::to_lps(*q));
    }
    write_atomic(&file, csv.as_bytes()).with_context(|| format!("writing {}", file.display()))?;
    eprintln!("replay: drift corrected ({}), replaying {}", r.drift, file.display());
    p.reference.replay_file = file.display().to_string();
    p.reference.replay_lpm = false;
    Ok(())
}

/// `testlung experiment lung-model|replay`.
pub fn experiment(exp: Experiment, a: &CommonArgs, replay: Option<&ReplayArgs>) -> Result<()> {
    let mut p = match (exp, replay) {
        (Experiment::LungModel, _) => experiment::lung_model_params(),
        (Experiment::Replay, Some(r)) => {
            let mut p = experiment::replay_params(&r.flow.display().to_string(), r.lpm);
            p.reference.replay_start = r.start;
            p
        }
        (Experiment::Replay, None) => bail!("the replay experiment needs --flow FILE.csv"),
    };
    let given = apply_common(&mut p, a)?;
    if let (Experiment::Replay, Some(r)) = (exp, replay) {
        prepare_replay(&mut p, r, &a.out)?;
    }
    if exp == Experiment::Replay && !given.has("reference.h_schedule") {
        // No set-point given: centre the recording's excursion in the working range.
        let (h, h0) = experiment::replay_set_point(&p)?;
        // `sim.h_start` = 0 means "at the first set-point"; a start height the user gave is kept.
        out!(
            "replay: h* = {:.2} mm (start at {:.2} mm) centres the recording's height excursion in the working range",
            units::to_mm(h),
            units::to_mm(h0)
        );
        p.reference.h_schedule = vec![(0.0, h)];
        if !given.has("sim.h_start") {
            p.sim.h_start = h0;
        }
    }
    let r = run_with_progress(&p, a.controller_file.as_deref())?;
    let note = controller_note(&p, a.controller_file.as_deref());
    let mut report = experiment::report_markdown(exp, &r, &note);
    if p.control.kind == ControllerKind::Hinf && a.controller_file.is_none() {
        // the improved controller on the same rig and noise seed, side by side (issue 12)
        let q = testlung::params::Params { control: testlung::params::ControlParams { kind: ControllerKind::Hinf2dof, ..p.control }, ..p.clone() };
        report += &experiment::comparison_markdown(exp, &r, &run_with_progress(&q, None)?);
    }
    out!("{report}");
    let mut files = write_outputs(&a.out, &r)?;
    let rp = a.out.join("report.md");
    write_atomic(&rp, report.as_bytes()).with_context(|| format!("writing {}", rp.display()))?;
    files.push(rp);
    for f in files {
        out!("wrote {}", f.display());
    }
    Ok(())
}
