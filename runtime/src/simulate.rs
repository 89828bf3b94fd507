//! `testlung simulate` and `testlung experiment lung-model|replay`: run the
//! core's closed loop on the virtual rig, print the metrics, write
//! `trace.csv`, `metrics.json`, plots (Fig. 9 and 10 style), the breath
//! analysis ([`crate::breaths`]) and, for the experiments, `report.md` next
//! to the paper's numbers.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use testlung::closed_loop::{AnyController, ClosedLoop, Sample};
use testlung::config;
use testlung::experiment::{self, Experiment, RunResult, RunSummary, StreamError};
use testlung::metrics::{self, BreathMetrics, Metrics};
use testlung::files::write_atomic;
use testlung::params::{ControllerKind, Params};
use testlung::units;

use crate::run_outputs::{self, RunOutputs};
use crate::run_plots::RunPlots;

/// Options shared by `simulate` and the experiments.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CommonArgs {
    /// TOML configuration (keys as in `testlung config`); applied over the run's defaults.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Controller: hinf-2dof (default: the paper's H∞ + reference feed-forward and friction compensation), hinf-2dof-learn (the same + learning across breaths), hinf (the paper's, synthesized; the paper experiments' headline), pi (the paper's baseline), ideal (flow = reference).
    #[arg(long, value_name = "KIND")]
    pub controller: Option<String>,
    /// A controller written by `testlung synthesize` (overrides --controller).
    #[arg(long, value_name = "FILE.toml")]
    pub controller_file: Option<PathBuf>,
    /// Run length in s.
    #[arg(long, allow_negative_numbers = true, value_name = "S")]
    pub duration: Option<f64>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Override one parameter, e.g. --set rig.friction=0 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Use the ideal rig (no gravity, friction, noise or delay); the 2-DOF
    /// controller's preview and friction compensation (control.ff_lead,
    /// control.friction_comp) follow the rig (rig.delay_steps, rig.friction
    /// after --set) unless given.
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

/// Which keys the user gave (configuration file, `--patient` or `--set`),
/// by their full names, and where each came from: decided from the parsed
/// documents, never from the text or from a value that happens to equal
/// the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Given(Vec<GivenKey>);

/// One key the user gave.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenKey {
    pub key: String,
    /// Where: `--set lung.compliance=0.1`, `--patient copd`, `config file c.toml`.
    pub from: String,
    /// On the command line (`--set`, `--patient`): the user asked for this
    /// key. A configuration file's key may be a whole `testlung config`
    /// dump's restatement of a default ([`refuse_unused`] tells them apart).
    pub command_line: bool,
}

impl Given {
    /// Whether `key` (e.g. `reference.h_schedule`) was given.
    pub fn has(&self, key: &str) -> bool {
        self.0.iter().any(|k| k.key == key)
    }
    /// The keys a configuration file `name` set ([`config::apply_table`]).
    pub fn from_file(keys: &[String], name: &str) -> Self {
        Self(keys.iter().map(|k| GivenKey { key: k.clone(), from: format!("config file {name}"), command_line: false }).collect())
    }
    /// Where `key` was given last (the value that won), if it was.
    pub fn last(&self, key: &str) -> Option<&GivenKey> {
        self.0.iter().rev().find(|k| k.key == key)
    }
}

/// `start` with only the keys of `table` that rewrite groups of others
/// (`patient`, `rig.size`) applied: what each other key of the file would be
/// had the file not set it (the baseline of [`refuse_unused`]).
pub fn without_file_keys(mut start: Params, table: &toml::Table, name: &str) -> Result<Params> {
    let mut groups = toml::Table::new();
    if let Some(v) = table.get("patient") {
        groups.insert("patient".into(), v.clone());
    }
    if let Some(v) = table.get("rig").and_then(|r| r.get("size")) {
        groups.insert("rig".into(), toml::Value::Table([("size".to_string(), v.clone())].into_iter().collect()));
    }
    config::apply_table(&mut start, &groups, name)?;
    Ok(start)
}

/// The value of the table's key `key` in `p` as the configuration writes it
/// (None for an unknown key): how two parameter sets are compared key by key.
fn key_text(key: &str, p: &Params) -> Option<String> {
    testlung::variables::by_name(key).and_then(|v| config::value_text(v, p))
}

/// Refuse before the run the patient keys the user gave that have no effect
/// on it given the other keys' values ([`testlung::patient::unused`]: the
/// linear `lung.compliance` under the sigmoid law, the second compartment's
/// keys with one compartment, …), naming each key, the key and value that
/// make it so and where that value came from, and what to set instead. A
/// key a scenario event later puts to use is kept. Command-line keys count
/// whatever their value; a configuration file's key counts when its value
/// differs from `base` (the command's defaults with the file's preset and
/// rig size: what the key would be had the file not set it), so that a
/// `testlung config` dump, which restates every default, loads. Preset
/// values and defaults never trip it.
pub fn refuse_unused(p: &Params, base: &Params, given: &Given) -> Result<()> {
    let mut states = vec![p.clone()];
    if !p.scenario.is_empty() {
        states.extend(testlung::scenario::planned_states(Path::new(&p.scenario), p));
    }
    let text = key_text;
    let preset = given.last("patient");
    let origin = |cause: &str| -> String {
        if let Some(g) = given.last(cause) {
            return format!("from {}", g.from);
        }
        if let (Some(g), true) = (preset, config::preset_sets(cause)) {
            return match g.command_line {
                true => format!("from {}", g.from),
                false => format!("from patient = {:?} in {}", p.patient.preset, g.from),
            };
        }
        if text(cause, p) == text(cause, &Params::default()) {
            "the default".into()
        } else {
            "this command's default".into()
        }
    };
    let refused: Vec<String> = testlung::patient::unused::unused_throughout(&states)
        .iter()
        .filter_map(|u| {
            let g = given.last(u.key)?;
            if !g.command_line && text(u.key, p) == text(u.key, base) {
                return None;
            }
            Some(format!("{} ({}) has no effect: {}", u.key, g.from, u.reason(p, &origin)))
        })
        .collect();
    match refused.len() {
        0 => Ok(()),
        1 => bail!("refused before the run: {}", refused[0]),
        n => bail!(
            "refused before the run: {n} keys given have no effect: {}",
            refused.iter().enumerate().map(|(i, r)| format!("[{}] {r}", i + 1)).collect::<Vec<_>>().join(" ")
        ),
    }
}

/// Apply the common options to `p`; returns the keys given. A `[runtime…]`
/// section (a run configuration, or `testlung config`'s output) is checked
/// like `testlung run` checks it, and otherwise ignored.
pub fn apply_common(p: &mut Params, a: &CommonArgs) -> Result<Given> {
    let mut given = Given::default();
    let start = p.clone();
    let (mut table, name) = match &a.config {
        Some(c) => {
            let name = c.display().to_string();
            let text = std::fs::read_to_string(c).with_context(|| format!("cannot read config file {name}"))?;
            let mut table = config::parse_table(&text, &name)?;
            crate::run::take_runtime(&mut table, &name)?;
            (table, name)
        }
        None => (toml::Table::new(), "--patient".to_string()),
    };
    if let Some(pat) = &a.patient {
        // as if the file began with `patient = "NAME"`: its keys override the preset
        table.insert("patient".into(), toml::Value::String(pat.clone()));
    }
    let file_keys = config::apply_table(p, &table, &name)?;
    let over = config::preset_overrides(p, &table, &file_keys);
    if !over.is_empty() {
        outp!(
            "note: {name}: the preset patient = {} is overridden by {} key(s) the file sets again, whose values win: {}\n",
            table.get("patient").map(|v| v.to_string()).unwrap_or_default(),
            over.len(),
            over.join(", ")
        );
    }
    if let Some(dir) = a.config.as_ref().and_then(|c| c.parent()) {
        config::rebase_replay_file(p, &file_keys, dir);
    }
    // what each key of the file would be had the file not set it: the
    // command's defaults with the preset and the rig size (applied first)
    let base = without_file_keys(start, &table, &name)?;
    for key in file_keys {
        let (from, command_line) = match (&a.patient, key.as_str()) {
            (Some(pat), "patient") => (format!("--patient {pat}"), true),
            _ => (format!("config file {name}"), false),
        };
        given.0.push(GivenKey { key, from, command_line });
    }
    if let Some(sc) = &a.scenario {
        p.scenario = sc.display().to_string();
    }
    if a.ideal_rig {
        p.rig = testlung::params::RigParams::ideal();
    }
    for s in &a.set {
        let before = p.clone();
        let key = config::set_override(p, s).map_err(|e| anyhow::anyhow!("--set {s}: {e}"))?;
        if key == "patient" {
            // the preset rewrote every key it sets: a value given before it is gone
            let text = key_text;
            let lost: Vec<String> = given
                .0
                .iter()
                .filter(|g| config::preset_sets(&g.key))
                .filter(|g| g.command_line || text(&g.key, &before) != text(&g.key, &base))
                .map(|g| format!("{} ({})", g.key, g.from))
                .collect();
            if !lost.is_empty() {
                bail!(
                    "--set {s}: the preset rewrites every lung.* and effort.* key and monitor.breath_flow_on/_off, so {} given before it would have no effect; \
                     give the preset first (--patient NAME, or --set patient=NAME before the keys that change it)",
                    lost.join(", ")
                );
            }
            given.0.retain(|g| !config::preset_sets(&g.key));
        }
        given.0.push(GivenKey { key: key.to_string(), from: format!("--set {}", s.trim()), command_line: true });
    }
    if a.ideal_rig {
        // the 2-DOF's knowledge of the rig (the delay it previews, the friction
        // it compensates) describes the ideal rig, not the default one, unless
        // given; a `--set rig.…` effect on top of it is known to it as well
        if !given.has("control.ff_lead") {
            let max = testlung::variables::by_name("control.ff_lead").map_or(0.0, |v| v.max);
            if p.rig.delay_steps as f64 > max {
                bail!(
                    "--ideal-rig with rig.delay_steps = {}: the 2-DOF preview control.ff_lead follows the rig's delay but allows 0 … {} steps; \
                     give --set control.ff_lead=N (0 … {}) explicitly",
                    p.rig.delay_steps,
                    units::fmt_edge(max),
                    units::fmt_edge(max)
                );
            }
            p.control.ff_lead = p.rig.delay_steps;
        }
        if !given.has("control.friction_comp") {
            p.control.friction_comp = p.rig.friction;
        }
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
    refuse_unused(p, &base, &given)?;
    Ok(given)
}

/// A progress bar that appears when the run lasts more than a second.
struct Progress {
    start: Instant,
    bar: Option<ProgressBar>,
}

impl Progress {
    fn new() -> Self {
        Self { start: Instant::now(), bar: None }
    }
    fn update(&mut self, done: u64, total: u64) {
        if self.bar.is_none() && self.start.elapsed() > Duration::from_secs(1) {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template("{spinner} simulating [{bar:40}] {percent}% ({eta} left)")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.bar = Some(b);
        }
        if let Some(b) = &self.bar {
            b.set_length(total);
            b.set_position(done);
        }
    }
    fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}

/// The loop of the run: the controller of `controller_file`, or the one `p` selects.
fn build_loop(p: &Params, controller_file: Option<&Path>) -> Result<ClosedLoop> {
    Ok(match controller_file {
        None => ClosedLoop::from_params(p)?,
        Some(f) => {
            let text = std::fs::read_to_string(f).with_context(|| format!("cannot read controller file {}", f.display()))?;
            let k = testlung::control::synthesis::load_controller_toml(&text)
                .with_context(|| format!("controller file {}", f.display()))?;
            let reference = testlung::closed_loop::build_reference(p)?;
            ClosedLoop::new(p, reference, AnyController::Hinf(k))?
        }
    })
}

/// Run with a progress bar, keeping the trace in memory (short runs; the
/// command line streams instead: [`run_streamed`]).
pub fn run_with_progress(p: &Params, controller_file: Option<&Path>) -> Result<RunResult> {
    let cl = build_loop(p, controller_file)?;
    let mut progress = Progress::new();
    let result = experiment::run_loop(p, cl, &mut |d, t| progress.update(d, t))?;
    progress.finish();
    Ok(result)
}

/// A run with a progress bar scored as it goes, writing nothing (the
/// side-by-side run of the experiments).
pub fn run_summary(p: &Params) -> Result<RunSummary> {
    let cl = build_loop(p, None)?;
    let mut progress = Progress::new();
    let summary = experiment::stream_loop(p, cl, &mut |d, t| progress.update(d, t), &mut |_, _| Ok::<(), std::convert::Infallible>(()))
        .map_err(|e| match e {
            StreamError::Loop(e) => anyhow::Error::new(e),
            StreamError::Sink(e) => match e {},
        })?;
    progress.finish();
    Ok(summary)
}

/// What a streamed run wrote and how fast.
#[derive(Debug, Clone)]
pub struct Streamed {
    pub summary: RunSummary,
    pub files: Vec<PathBuf>,
    /// Rows written to trace.csv, and the run's wall time (s).
    pub trace_rows: u64,
    pub seconds: f64,
}

/// Run with a progress bar, streaming every sample into the outputs in
/// `out` (trace.csv, metrics.json, plots: [`RunOutputs`]) in constant
/// memory. A trace that cannot fit on the disk is refused before the run.
pub fn run_streamed(p: &Params, controller_file: Option<&Path>, out: &Path) -> Result<Streamed> {
    let cl = build_loop(p, controller_file)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
    run_outputs::check_trace_fits(out, p, &cl)?;
    let n = (p.sim.duration / p.sim.ts).round() as u64;
    let mut outputs = RunOutputs::create(out, p, 0.0, n)?;
    let mut progress = Progress::new();
    let t = Instant::now();
    // Ctrl-C or SIGTERM during a long run: remove the temporary files (a
    // partial trace can be GBs) and stop with a message; nothing is renamed
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let ids: Vec<_> = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM]
        .into_iter()
        .filter_map(|sig| signal_hook::flag::register(sig, interrupted.clone()).ok())
        .collect();
    let temporary = outputs.temporary_paths();
    let mut on_progress = |d, total| {
        if interrupted.load(std::sync::atomic::Ordering::Relaxed) {
            for f in &temporary {
                let _ = std::fs::remove_file(f);
            }
            eprintln!("error: interrupted after {d} of {total} steps; nothing written to {} (temporary files removed)", out.display());
            std::process::exit(130);
        }
        progress.update(d, total)
    };
    let summary = experiment::stream_loop(p, cl, &mut on_progress, &mut |s, b| outputs.push(s, b))
        .map_err(|e| match e {
            StreamError::Loop(e) => anyhow::Error::new(e),
            StreamError::Sink(e) => anyhow::Error::new(e).context(format!("writing the outputs in {}", out.display())),
        })?;
    for id in ids {
        signal_hook::low_level::unregister(id);
    }
    progress.finish();
    let trace_rows = outputs.trace_rows();
    let files = outputs.finish(&summary)?.files;
    Ok(Streamed { summary, files, trace_rows, seconds: t.elapsed().as_secs_f64() })
}

/// Print the headline metrics ([`metrics_text`]).
pub fn print_metrics(m: &Metrics) {
    outp!("{}", metrics_text(m));
}

/// The headline metrics, one per line. A run with non-finite flow samples
/// (a sensor fault, a diverged run) has no RMSE: that is said instead.
pub fn metrics_text(m: &Metrics) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    match m.first_nonfinite {
        Some(t) => {
            let _ = writeln!(
                s,
                "flow RMSE            undefined: {} of {} samples have a non-finite flow error (NaN or ∞, first at t = {} s: a sensor fault or a diverged run)",
                m.nonfinite_samples,
                m.samples,
                units::fmt_edge(t)
            );
        }
        None => {
            let _ = writeln!(
                s,
                "flow RMSE            {:.4} L/s   (max |error| {:.4} L/s)",
                units::to_lps(m.flow_rmse),
                units::to_lps(m.flow_max_error)
            );
        }
    }
    if let (Some(t), Some(tm)) = (m.flow_true_rmse, m.flow_true_max_error) {
        let _ = writeln!(
            s,
            "true flow RMSE       {:.4} L/s   (true plate flow vs noise-free reference, max |error| after {} ms {:.4} L/s)",
            units::to_lps(t),
            1e3 * testlung::metrics::TRUE_FLOW_SETTLE,
            units::to_lps(tm)
        );
    }
    if let (Some(c), Some(e)) = (m.compliance_mean, m.compliance_rel_error) {
        let _ = writeln!(
            s,
            "compliance estimate  {:.5} L/hPa (relative error {:+.2} %, {} breaths)",
            units::L_PER_HPA.from_si(c),
            100.0 * e,
            m.breath_count
        );
    }
    if let Some(d) = m.peak_delay_mean {
        let _ = writeln!(s, "insp. peak delay     {d:.4} s");
    }
    if let (Some(o), Some(orel)) = (m.overshoot_mean, m.overshoot_rel_mean) {
        let _ = writeln!(s, "exp. overshoot       {:.1} % ({:.4} L/s)", 100.0 * orel, units::to_lps(o));
    }
    let _ = writeln!(
        s,
        "height               {:.2} … {:.2} mm, {:.3} s outside {}…{} mm",
        units::to_mm(m.h_min),
        units::to_mm(m.h_max),
        m.time_outside,
        units::to_mm(m.h_lo),
        units::to_mm(m.h_hi)
    );
    let _ = writeln!(s, "PWM saturation       {:.3} s", m.saturation_time);
    let g = &m.rig;
    if g.clean() {
        let _ = writeln!(s, "rig                  followed the reference throughout (no end stop, no saturation, tracking ok, {})", volume_text(g));
    } else {
        let _ = writeln!(s, "rig CANNOT FOLLOW    {}", rig_limits_text(g));
    }
    s
}

/// Write trace.csv, metrics.json and the plots into `out` from a run kept
/// in memory (the same writers as a streamed run, fed from the trace).
pub fn write_outputs(out: &Path, r: &RunResult) -> Result<Vec<PathBuf>> {
    let t0 = r.trace.first().map(|s| s.t).unwrap_or(0.0);
    let mut o = RunOutputs::create(out, &r.params, t0, r.trace.len() as u64)?;
    feed(r, &mut |s, b| o.push(s, b)).with_context(|| format!("writing the outputs in {}", out.display()))?;
    let summary = RunSummary { params: r.params.clone(), metrics: r.metrics.clone(), events: r.events.clone() };
    Ok(o.finish(&summary)?.files)
}

/// Hand the trace of `r` to `sink` with the breaths as they complete.
fn feed(r: &RunResult, sink: &mut dyn FnMut(&Sample, Option<&BreathMetrics>) -> std::io::Result<()>) -> std::io::Result<()> {
    let setup = experiment::metrics_setup(&r.params);
    let mut acc = metrics::Accumulator::new(&setup, metrics::reference_peak(&r.trace), false);
    for s in &r.trace {
        let b = acc.push(s);
        sink(s, b.as_ref())?;
    }
    Ok(())
}

/// Fig. 9 (flow and height; Fig. 11 for a replay), the overview and Fig. 10
/// (one breath: flow and PWM) of a run kept in memory ([`RunPlots`]).
pub fn plot_run(out: &Path, r: &RunResult) -> Result<Vec<PathBuf>> {
    let t0 = r.trace.first().map(|s| s.t).unwrap_or(0.0);
    let mut plots = RunPlots::new(&r.params, t0, r.trace.len() as u64, r.params.sim.ts);
    feed(r, &mut |s, b| {
        plots.push(s, b);
        Ok(())
    })?;
    plots.draw(out)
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
        (None, ControllerKind::Hinf2dofLearn) => format!(
            "H∞ loop shaping (γ factor {}, order {}) + reference feed-forward (preview {} step(s), friction compensation {} N) + learning across breaths (gain {} %/(L/s), lead {} steps, Q σ {} s) (hinf-2dof-learn)",
            p.control.gamma_factor,
            p.control.order,
            p.control.ff_lead,
            p.control.friction_comp,
            units::PERCENT_PER_LPS.from_si(p.control.learn_gain),
            p.control.learn_lead,
            p.control.learn_q_sigma
        ),
        (None, ControllerKind::Pi) => "PI flow baseline".into(),
        (None, ControllerKind::Ideal) => "ideal (flow = reference)".into(),
    }
}

/// The files written, and the trace's rate.
fn print_written(run: &Streamed) {
    for f in &run.files {
        out!("wrote {}", f.display());
    }
    if run.trace_rows > 0 {
        out!(
            "trace: {} rows (every {} step(s)) in {:.1} s, {:.0} rows/s",
            run.trace_rows,
            run.summary.params.sim.trace_every,
            run.seconds,
            run.trace_rows as f64 / run.seconds.max(1e-9)
        );
    }
}

/// The scenario's log, one line per entry.
pub(crate) fn print_events(events: &[(f64, String)]) {
    for (t, what) in events {
        out!("{}", testlung::scenario::entry_text(*t, what));
    }
}

/// How the run ended against what the user asked for: an error (exit 2,
/// after the outputs are written) when the running loop refused a scenario
/// event or the run ended before one ([`testlung::scenario::REFUSED`],
/// [`testlung::scenario::NOT_REACHED`]: not the scenario as written), or
/// when the simulated test lung could not follow its reference (end stop,
/// duty saturation, tracking lost: the delivered flow is then not the
/// patient's, [`metrics::RigEvents`]). Each cause is named.
pub(crate) fn outcome(events: &[(f64, String)], rig: &metrics::RigEvents) -> Result<()> {
    let refused: Vec<String> = events
        .iter()
        .filter(|(_, w)| w.starts_with(testlung::scenario::REFUSED) || w.starts_with(testlung::scenario::NOT_REACHED))
        .map(|(t, w)| format!("at {} s: {w}", units::fmt_edge(*t)))
        .collect();
    let mut failed = Vec::new();
    if !refused.is_empty() {
        failed.push(format!(
            "the scenario was not played as written: {} event(s) refused or not reached: {}",
            refused.len(),
            refused.join("; ")
        ));
    }
    if !rig.clean() {
        failed.push(format!(
            "the test lung could not follow its reference (its flow is not the patient's there): {}",
            rig_limits_text(rig)
        ));
    }
    if !failed.is_empty() {
        bail!("{} (outputs written)", failed.join("; and "));
    }
    Ok(())
}

/// The rig's limits of a run, as printed after "rig CANNOT FOLLOW".
fn rig_limits_text(g: &metrics::RigEvents) -> String {
    format!(
        "end stop {} times ({:.3} s), duty saturated {} times ({:.3} s), tracking lost {} times ({:.3} s), {}",
        g.stop_episodes,
        g.stop_time,
        g.saturation_episodes,
        g.saturation_time,
        g.tracking_lost_episodes,
        g.tracking_lost_time,
        volume_text(g)
    )
}

/// The tidal-volume criterion of a run ([`testlung::volume_follow`]): how
/// many reference cycles missed the tolerance, of how many, and the worst.
fn volume_text(g: &metrics::RigEvents) -> String {
    if g.volume_cycles == 0 {
        return "tidal volume: no cycle scored".into();
    }
    if g.volume_missed == 0 {
        return format!("tidal volume within tolerance in all {} cycles", g.volume_cycles);
    }
    format!(
        "tidal volume missed in {} of {} cycles (worst {:+.1} %)",
        g.volume_missed,
        g.volume_cycles,
        100.0 * g.volume_worst
    )
}

/// `testlung simulate`.
pub fn simulate(a: &CommonArgs) -> Result<()> {
    let mut p = Params::default();
    apply_common(&mut p, a)?;
    if p.reference.source == testlung::params::FlowSource::Replay && !p.reference.replay_file.is_empty() {
        fit_replay_window(&mut p)?;
    }
    let run = run_streamed(&p, a.controller_file.as_deref(), &a.out)?;
    let r = &run.summary;
    out!("simulate: {} s, {}", units::fmt_edge(p.sim.duration), controller_note(&p, a.controller_file.as_deref()));
    out!("lung: {}", testlung::patient::table::describe(&p));
    print_metrics(&r.metrics);
    print_events(&r.events);
    print_written(&run);
    outcome(&r.events, &r.metrics.rig)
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
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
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
    let mut run = run_streamed(&p, a.controller_file.as_deref(), &a.out)?;
    let note = controller_note(&p, a.controller_file.as_deref());
    let mut report = experiment::report_markdown(exp, &run.summary, &note);
    if p.control.kind == ControllerKind::Hinf && a.controller_file.is_none() {
        // the improved controller on the same rig and noise seed, side by side (issue 12); streamed, nothing kept
        let with = |kind| testlung::params::Params { control: testlung::params::ControlParams { kind, ..p.control }, ..p.clone() };
        let two = run_summary(&with(ControllerKind::Hinf2dof))?;
        let mut improved: Vec<(&str, &dyn testlung::experiment::RunRecord)> = vec![("hinf-2dof", &two)];
        // the learning layer needs a breath period: the lung model's, not a replay's
        let learn = match exp {
            Experiment::LungModel => Some(run_summary(&with(ControllerKind::Hinf2dofLearn))?),
            Experiment::Replay => None,
        };
        if let Some(l) = &learn {
            improved.push(("hinf-2dof-learn", l));
        }
        report += &experiment::comparison_markdown(exp, &run.summary, &improved);
    }
    out!("{report}");
    let rp = a.out.join("report.md");
    let report = report + &crate::breaths::report_section(&a.out, 30)?;
    write_atomic(&rp, report.as_bytes()).with_context(|| format!("writing {}", rp.display()))?;
    run.files.push(rp);
    print_written(&run);
    outcome(&run.summary.events, &run.summary.metrics.rig)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fired events on a rig that followed pass; a refused one is an error
    /// naming its time and reason.
    #[test]
    fn a_refused_scenario_event_fails_the_run() {
        let clean = metrics::RigEvents::default();
        let fired = vec![(0.5, "effort.amplitude = 5".to_string())];
        assert!(outcome(&fired, &clean).is_ok());
        let mut both = fired;
        both.push((0.7, format!("{}: the patient's structure cannot change", testlung::scenario::REFUSED)));
        let e = outcome(&both, &clean).unwrap_err().to_string();
        assert!(e.contains("1 event(s) refused or not reached") && e.contains("at 0.7 s: REFUSED: the patient's structure"), "{e}");
        assert!(e.ends_with("(outputs written)") && !e.contains("could not follow"), "{e}");
        let late = vec![(20.0, format!("{}: event 1 (t = 50 s) was due after the run ended at 20 s", testlung::scenario::NOT_REACHED))];
        assert!(outcome(&late, &clean).unwrap_err().to_string().contains("NOT REACHED: event 1"));
    }

    /// Any episode of each of the rig's limits fails the run, naming it
    /// with its count and time; both causes are named when both occur.
    #[test]
    fn a_rig_that_could_not_follow_fails_the_run() {
        let one = |f: fn(&mut metrics::RigEvents)| {
            let mut g = metrics::RigEvents::default();
            f(&mut g);
            g
        };
        let cases = [
            (one(|g| (g.stop_episodes, g.stop_time) = (2, 0.25)), "end stop 2 times (0.250 s)"),
            (one(|g| (g.saturation_episodes, g.saturation_time) = (1, 0.002)), "duty saturated 1 times (0.002 s)"),
            (one(|g| (g.tracking_lost_episodes, g.tracking_lost_time) = (3, 1.5)), "tracking lost 3 times (1.500 s)"),
            (
                one(|g| (g.volume_cycles, g.volume_missed, g.volume_worst) = (20, 17, -0.213)),
                "tidal volume missed in 17 of 20 cycles (worst -21.3 %)",
            ),
        ];
        for (g, said) in cases {
            let e = outcome(&[], &g).unwrap_err().to_string();
            assert!(e.contains("could not follow its reference") && e.contains(said), "{e}");
        }
        let refused = vec![(1.0, format!("{}: x", testlung::scenario::REFUSED))];
        let e = outcome(&refused, &one(|g| (g.stop_episodes, g.stop_time) = (1, 0.001))).unwrap_err().to_string();
        assert!(e.contains("REFUSED: x") && e.contains("could not follow"), "{e}");
    }
}
