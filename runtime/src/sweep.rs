//! `testlung sweep --grid FILE.toml`: many runs of the same models — patient
//! presets, ventilator settings, rig perturbations, seeds — in parallel on
//! all cores (rayon's work-stealing pool), one summary row per run.
//!
//! Grid file (TOML; keys as in `testlung config`, plus `patient` and the
//! reference ventilator's `ventilator.*` keys of docs/ventilator.md):
//!
//! ```toml
//! [base]                      # applied to every run first
//! "sim.duration" = 60
//! [grid]                      # the cartesian product of these lists
//! patient = ["normal_adult", "copd"]
//! "rig.seed" = [1, 2, 3]
//! [[run]]                     # and/or an explicit list of runs
//! patient = "ards_severe"
//! "rig.size" = "adult"
//! ```
//!
//! A run with a `ventilator.mode` is closed with the reference ventilator
//! in-process (`simulate --ventilator`'s coupling) and analysed breath by
//! breath; any other run is `simulate`'s. Every run is built and checked
//! before the first one starts; a run that fails while running is a row
//! with its error, and the command then exits non-zero. Glue only: the runs
//! are the core's, each exactly what `testlung simulate --set …` does with
//! the same keys (tested in `runtime/tests/sweep.rs`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use testlung::closed_loop::ClosedLoop;
use testlung::experiment::{self, TraceWriter};
use testlung::files::{write_atomic, AtomicFile};
use testlung::params::Params;
use testlung::units;
use testlung::ventilation::{self, Analyzer};
use testlung::ventilator::VentParams;

use crate::couple;
use crate::simulate::{self, CommonArgs};

/// At most this many runs in one grid (a typo in a list can multiply it).
pub const MAX_RUNS: usize = 100_000;

/// `testlung sweep --grid FILE.toml [--out DIR] [--jobs N] [--traces]`
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// The grid: `[base]`, `[grid]` (lists, cartesian product) and/or `[[run]]` tables.
    #[arg(long, value_name = "FILE.toml")]
    pub grid: PathBuf,
    /// Output directory: summary.csv, summary.md (and run_NNNN/trace.csv with --traces).
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    pub out: PathBuf,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Also write each run's trace.csv.
    #[arg(long)]
    pub traces: bool,
}

/// One run: its `key=value` settings (base first, then its own).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    pub sets: Vec<(String, String)>,
}

/// The expanded grid: the keys that vary (the summary's parameter columns)
/// and the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub varied: Vec<String>,
    pub runs: Vec<RunSpec>,
}

fn scalar(key: &str, v: &toml::Value, file: &str) -> Result<String> {
    Ok(match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => f.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => bail!("{file}: `{key}` = {other}: a value must be a string, number or boolean"),
    })
}

/// Parse and expand a grid file's text (`file` names it in errors).
pub fn parse_grid(text: &str, file: &str) -> Result<Grid> {
    let doc: toml::Table = text.parse().map_err(|e| anyhow!("{file}: not valid TOML: {e}"))?;
    for k in doc.keys() {
        if !["base", "grid", "run"].contains(&k.as_str()) {
            bail!("{file}: unknown section `{k}`; allowed: [base], [grid], [[run]]");
        }
    }
    let table = |name: &str| -> Result<Option<&toml::Table>> {
        match doc.get(name) {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(t)),
            Some(_) => bail!("{file}: `{name}` must be a table ([{name}])"),
        }
    };
    let mut base = Vec::new();
    if let Some(t) = table("base")? {
        for (k, v) in t {
            base.push((k.clone(), scalar(k, v, file)?));
        }
    }
    let mut axes: Vec<(String, Vec<String>)> = Vec::new();
    if let Some(t) = table("grid")? {
        for (k, v) in t {
            let toml::Value::Array(items) = v else { bail!("{file}: [grid] `{k}` must be a list of values") };
            if items.is_empty() {
                bail!("{file}: [grid] `{k}` is an empty list (the product would have no runs)");
            }
            let vals = items.iter().map(|x| scalar(k, x, file)).collect::<Result<Vec<_>>>()?;
            axes.push((k.clone(), vals));
        }
    }
    let mut runs = Vec::new();
    let mut varied: Vec<String> = axes.iter().map(|(k, _)| k.clone()).collect();
    if !axes.is_empty() {
        let total = axes.iter().try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len()).filter(|n| *n <= MAX_RUNS));
        let Some(total) = total else { bail!("{file}: the [grid] product has more than {MAX_RUNS} runs") };
        for mut i in 0..total {
            let mut sets = base.clone();
            // the last key varies fastest
            let mut own = vec![(String::new(), String::new()); axes.len()];
            for (a, (k, vals)) in axes.iter().enumerate().rev() {
                own[a] = (k.clone(), vals[i % vals.len()].clone());
                i /= vals.len();
            }
            sets.extend(own);
            runs.push(RunSpec { sets });
        }
    }
    match doc.get("run") {
        None => {}
        Some(toml::Value::Array(list)) => {
            for (j, item) in list.iter().enumerate() {
                let toml::Value::Table(t) = item else { bail!("{file}: [[run]] {} must be a table", j + 1) };
                let mut sets = base.clone();
                for (k, v) in t {
                    sets.push((k.clone(), scalar(k, v, file).map_err(|e| anyhow!("[[run]] {}: {e}", j + 1))?));
                    if !varied.contains(k) {
                        varied.push(k.clone());
                    }
                }
                runs.push(RunSpec { sets });
            }
        }
        Some(_) => bail!("{file}: `run` must be an array of tables ([[run]])"),
    }
    if runs.is_empty() {
        bail!("{file}: no runs: give a [grid] with lists or [[run]] tables");
    }
    if runs.len() > MAX_RUNS {
        bail!("{file}: {} runs; at most {MAX_RUNS}", runs.len());
    }
    Ok(Grid { varied, runs })
}

/// What one run is, checked: a plain closed loop, or one coupled to the
/// reference ventilator.
#[derive(Debug, Clone)]
pub enum Plan {
    Lung(Params),
    Ventilated(Params, VentParams),
}

/// The parameters of one run, exactly as `testlung simulate --set K=V …`
/// (with `--ventilator MODE` when `ventilator.mode` is given) builds them.
pub fn plan(spec: &RunSpec) -> Result<Plan> {
    let mut patient = None;
    let mut mode = None;
    let mut set = Vec::new();
    for (k, v) in &spec.sets {
        match k.as_str() {
            "patient" => patient = Some(v.clone()),
            "ventilator.mode" => mode = Some(v.clone()),
            _ => set.push(format!("{k}={v}")),
        }
    }
    let args = CommonArgs { patient, set, ..CommonArgs::default() };
    match mode {
        Some(m) => {
            let (p, v) = couple::settings(&m, &args)?;
            Ok(Plan::Ventilated(p, v))
        }
        None => {
            if let Some(s) = args.set.iter().find(|s| s.starts_with("ventilator.")) {
                bail!("{s}: ventilator keys need ventilator.mode (psv, pcv, vcv or cpap)");
            }
            let mut p = Params::default();
            simulate::apply_common(&mut p, &args)?;
            Ok(Plan::Lung(p))
        }
    }
}

/// The summary of one finished run (SI).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunSummary {
    pub simulated_s: f64,
    pub flow_rmse: f64,
    pub flow_max_error: f64,
    pub compliance_rel_error: Option<f64>,
    pub peak_delay: Option<f64>,
    pub stop_time: f64,
    pub saturation_time: f64,
    pub tracking_lost_time: f64,
    /// Reference cycles whose tidal volume the rig missed, and the worst
    /// error of a scored cycle (fraction; `testlung::volume_follow`).
    pub volume_missed: u64,
    pub volume_worst: f64,
    /// Ventilated runs: breaths, mean Vt_insp (m³), mean trigger delay to
    /// the pressure rise (s), asynchrony index (%).
    pub breaths: Option<u64>,
    pub vt_insp: Option<f64>,
    pub trigger_delay: Option<f64>,
    pub asynchrony_index: Option<f64>,
    /// Ventilated runs: double triggers, ineffective efforts, premature and delayed cycles.
    pub asynchrony_counts: Option<[u64; 4]>,
}

/// Build what [`execute`] builds for `plan`, and drop it: the closed loop
/// (the rig's volume check, the controller's synthesis, a scenario) and the
/// ventilator.
pub fn check(plan: &Plan) -> Result<()> {
    match plan {
        Plan::Lung(p) => ClosedLoop::from_params(p).map(|_| ())?,
        Plan::Ventilated(p, v) => {
            ClosedLoop::from_params_declared(p)?;
            testlung::ventilator::Ventilator::new(*v)?;
        }
    }
    Ok(())
}

/// Run one checked plan, streaming (memory does not grow with the run);
/// with `trace` its trace.csv is written there as the run goes.
pub fn execute(plan: &Plan, trace: Option<&Path>) -> Result<RunSummary> {
    let mut writer = match trace {
        Some(path) => {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
            }
            let f = AtomicFile::create(path).with_context(|| format!("cannot create {}", path.display()))?;
            let every = match plan {
                Plan::Lung(p) | Plan::Ventilated(p, _) => p.sim.trace_every,
            };
            Some(TraceWriter::new(f, every).with_context(|| format!("writing {}", path.display()))?)
        }
        None => None,
    };
    let (run, vent) = match plan {
        Plan::Lung(p) => {
            let cl = ClosedLoop::from_params(p)?;
            let r = experiment::stream_loop(p, cl, &mut |_, _| {}, &mut |s, _| writer.as_mut().map_or(Ok(()), |w| w.push(s)))
                .map_err(|e| anyhow!("{e}"))?;
            (r, None)
        }
        Plan::Ventilated(p, v) => {
            // as `simulate --ventilator` analyses its trace.csv: with the test lung's volume column
            // and the thresholds of the run's monitor keys (set from the ventilator by couple::settings)
            let th = p.monitor.thresholds();
            let mut an = Analyzer::new(th).map_err(|e| anyhow!("breath analysis: {e}"))?;
            let mut failed: Option<String> = None;
            let r = testlung::ventilator::stream_coupled(p, *v, &mut |s, _| {
                let vs = ventilation::VentSample { volume: Some(s.sample.volume), ..testlung::ventilator::analysis_sample(&s.sample) };
                an.declare_phase(s.vent.phase == testlung::ventilator::Phase::Inspiration);
                if let Err(e) = an.push(&vs, &mut |_| {}) {
                    failed.get_or_insert_with(|| e.to_string());
                }
                writer.as_mut().map_or(Ok(()), |w| w.push(&s.sample))
            })
            .map_err(|e| anyhow!("{e}"))?;
            if let Some(e) = failed {
                bail!("breath analysis: {e}");
            }
            (r, Some(an.finish(&mut |_| {})))
        }
    };
    if let (Some(w), Some(path)) = (writer, trace) {
        w.into_inner().commit().with_context(|| format!("writing {}", path.display()))?;
    }
    let m = &run.metrics;
    // the compliance estimate and the peak delay are the paper's metrics of
    // a constant airway pressure (docs/design.md); under a ventilator they
    // do not mean what their names say, so they are left out
    let paper_metrics = vent.is_none();
    Ok(RunSummary {
        simulated_s: m.duration,
        flow_rmse: m.flow_rmse,
        flow_max_error: m.flow_max_error,
        compliance_rel_error: m.compliance_rel_error.filter(|_| paper_metrics),
        peak_delay: m.peak_delay_mean.filter(|_| paper_metrics),
        stop_time: m.rig.stop_time,
        saturation_time: m.rig.saturation_time,
        tracking_lost_time: m.rig.tracking_lost_time,
        volume_missed: m.rig.volume_missed,
        volume_worst: m.rig.volume_worst,
        breaths: vent.as_ref().map(|s| s.breaths),
        vt_insp: vent.as_ref().and_then(|s| s.vt_insp_mean),
        trigger_delay: vent.as_ref().and_then(|s| s.trigger_delay_pressure_mean),
        asynchrony_index: vent.as_ref().and_then(|s| s.asynchrony_index),
        asynchrony_counts: vent.as_ref().map(|s| [s.double_triggers, s.ineffective_efforts, s.premature_cycles, s.delayed_cycles]),
    })
}

/// The summary's metric columns: (CSV header with unit, Markdown header, value in edge units).
type Column = (&'static str, &'static str, fn(&RunSummary) -> Option<f64>);

const COLUMNS: [Column; 17] = [
    ("flow_rmse [L/s]", "flow RMSE L/s", |s| Some(units::to_lps(s.flow_rmse))),
    ("flow_max_error [L/s]", "max error L/s", |s| Some(units::to_lps(s.flow_max_error))),
    ("compliance_error [%]", "C error %", |s| s.compliance_rel_error.map(|e| 100.0 * e)),
    ("peak_delay [ms]", "peak delay ms", |s| s.peak_delay.map(|d| 1e3 * d)),
    ("end_stop_time [s]", "on stop s", |s| Some(s.stop_time)),
    ("saturation_time [s]", "saturated s", |s| Some(s.saturation_time)),
    ("tracking_lost_time [s]", "tracking lost s", |s| Some(s.tracking_lost_time)),
    ("volume_missed [1]", "Vt missed", |s| Some(s.volume_missed as f64)),
    ("volume_worst [%]", "worst Vt error %", |s| Some(100.0 * s.volume_worst)),
    ("breaths [1]", "breaths", |s| s.breaths.map(|b| b as f64)),
    ("vt_insp [mL]", "Vt insp mL", |s| s.vt_insp.map(|v| 1e6 * v)),
    ("trigger_delay [ms]", "trigger delay ms", |s| s.trigger_delay.map(|d| 1e3 * d)),
    ("asynchrony_index [%]", "AI %", |s| s.asynchrony_index),
    ("double_triggers [1]", "double trig.", |s| s.asynchrony_counts.map(|c| c[0] as f64)),
    ("ineffective_efforts [1]", "ineffective", |s| s.asynchrony_counts.map(|c| c[1] as f64)),
    ("premature_cycles [1]", "premature cyc.", |s| s.asynchrony_counts.map(|c| c[2] as f64)),
    ("delayed_cycles [1]", "delayed cyc.", |s| s.asynchrony_counts.map(|c| c[3] as f64)),
];

/// The value a run gives `key` (its last setting), or `default` when the
/// run leaves the key at its default.
fn value_of(spec: &RunSpec, key: &str) -> String {
    spec.sets.iter().rev().find(|(k, _)| k == key).map_or_else(|| "default".to_string(), |(_, v)| v.clone())
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `summary.csv`: one row per run, the varied keys, then the metrics in
/// edge units at full precision (empty where not computable), then the status.
/// A row's status: `ok`; `rig limited` when the run completed but the rig
/// could not follow the patient (time on an end stop, saturated, with
/// tracking lost, or a cycle's tidal volume missed: its numbers include the
/// rig's limits, as `simulate`'s "rig CANNOT FOLLOW"); or the failure.
fn status(r: &Result<RunSummary, String>) -> String {
    match r {
        Err(e) => e.clone(),
        Ok(s) if s.stop_time > 0.0 || s.saturation_time > 0.0 || s.tracking_lost_time > 0.0 || s.volume_missed > 0 => {
            "rig limited".into()
        }
        Ok(_) => "ok".into(),
    }
}

pub fn summary_csv(grid: &Grid, results: &[Result<RunSummary, String>]) -> String {
    let mut s = String::from("run");
    for k in &grid.varied {
        s += &format!(",{}", csv_cell(k));
    }
    for (h, _, _) in COLUMNS {
        s += &format!(",{h}");
    }
    s += ",status\n";
    for (i, (spec, r)) in grid.runs.iter().zip(results).enumerate() {
        s += &i.to_string();
        for k in &grid.varied {
            s += &format!(",{}", csv_cell(&value_of(spec, k)));
        }
        for (_, _, f) in COLUMNS {
            let cell = r.as_ref().ok().and_then(f).map(|x| x.to_string()).unwrap_or_default();
            s += &format!(",{cell}");
        }
        s += &format!(",{}\n", csv_cell(&status(r)));
    }
    s
}

/// `summary.md`: the same as a Markdown table, rounded to 4 significant
/// digits for reading, without the metric columns no run has.
pub fn summary_md(grid: &Grid, results: &[Result<RunSummary, String>]) -> String {
    let cols: Vec<&Column> = COLUMNS.iter().filter(|(_, _, f)| results.iter().any(|r| r.as_ref().ok().and_then(f).is_some())).collect();
    let mut s = String::from("| run |");
    for k in &grid.varied {
        s += &format!(" {k} |");
    }
    for (_, h, _) in &cols {
        s += &format!(" {h} |");
    }
    s += " status |\n|---|";
    s += &"---|".repeat(grid.varied.len() + cols.len() + 1);
    s.push('\n');
    for (i, (spec, r)) in grid.runs.iter().zip(results).enumerate() {
        s += &format!("| {i} |");
        for k in &grid.varied {
            s += &format!(" {} |", value_of(spec, k));
        }
        for (_, _, f) in &cols {
            match r.as_ref().ok().and_then(f) {
                Some(x) => s += &format!(" {} |", units::fmt_sig(x, 4)),
                None => s += " – |",
            }
        }
        s += &format!(" {} |\n", status(r).replace('|', "/"));
    }
    s
}

/// `testlung sweep`.
pub fn run(a: &SweepArgs) -> Result<()> {
    let name = a.grid.display().to_string();
    let text = std::fs::read_to_string(&a.grid).with_context(|| format!("cannot read grid file {name}"))?;
    let grid = parse_grid(&text, &name)?;
    // every run is checked before the first one starts
    let plans = grid
        .runs
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let what = spec.sets.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
            plan(spec).map_err(|e| anyhow!("{name}: run {i} ({what}): {}", crate::error_line(&e)))
        })
        .collect::<Result<Vec<_>>>()?;
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: allowed 1 … the number of threads the machine can run"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().context("starting the worker threads")?;
    // ... and built (the rig's volume check, the controller, a scenario), in
    // parallel, so that a run the loop would refuse stops the sweep before
    // any has run
    pool.install(|| {
        plans.par_iter().enumerate().try_for_each(|(i, p)| {
            check(p).map_err(|e| {
                let what = grid.runs[i].sets.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
                anyhow!("{name}: run {i} ({what}): {}", crate::error_line(&e))
            })
        })
    })?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let bar = ProgressBar::new(plans.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} sweep [{bar:40}] {pos}/{len} runs ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let results: Vec<Result<RunSummary, String>> = pool.install(|| {
        plans
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let trace = a.traces.then(|| a.out.join(format!("run_{:04}", i)).join("trace.csv"));
                let r = execute(p, trace.as_deref()).map_err(|e| crate::error_line(&e));
                bar.inc(1);
                r
            })
            .collect()
    });
    let wall = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let mut written = Vec::new();
    for (file, body) in [("summary.csv", summary_csv(&grid, &results)), ("summary.md", summary_md(&grid, &results))] {
        let f = a.out.join(file);
        write_atomic(&f, body.as_bytes()).with_context(|| format!("writing {}", f.display()))?;
        written.push(f);
    }
    let simulated: f64 = results.iter().filter_map(|r| r.as_ref().ok()).map(|s| s.simulated_s).sum();
    let failed = results.iter().filter(|r| r.is_err()).count();
    let shown = 40;
    let md = summary_md(&grid, &results);
    let lines: Vec<&str> = md.lines().collect();
    out!("{}", lines.iter().take(shown + 2).copied().collect::<Vec<_>>().join("\n"));
    if lines.len() > shown + 2 {
        out!("… {} more rows in {}", lines.len() - shown - 2, a.out.join("summary.md").display());
    }
    out!(
        "{} runs on {jobs} threads: {} simulated s in {} s wall, {} simulated s per wall second",
        plans.len(),
        units::fmt_sig(simulated, 6),
        units::fmt_sig(wall, 4),
        units::fmt_sig(simulated / wall.max(1e-9), 4)
    );
    for f in &written {
        out!("wrote {}", f.display());
    }
    if failed > 0 {
        bail!("{failed} of {} runs failed (their rows in summary.csv say why)", plans.len());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_and_the_list_expand_in_order() {
        let g = parse_grid(
            "[base]\n\"sim.duration\" = 2\n[grid]\n\"rig.seed\" = [1, 2]\npatient = [\"copd\", \"paper\", \"child\"]\n[[run]]\n\"rig.friction\" = 0.5\n",
            "g.toml",
        )
        .unwrap();
        assert_eq!(g.runs.len(), 2 * 3 + 1);
        assert_eq!(g.varied, vec!["patient", "rig.seed", "rig.friction"]);
        let s = |i: usize| g.runs[i].sets.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
        // keys of a TOML table come sorted; the last varies fastest
        assert_eq!(s(0), "sim.duration=2 patient=copd rig.seed=1");
        assert_eq!(s(1), "sim.duration=2 patient=copd rig.seed=2");
        assert_eq!(s(2), "sim.duration=2 patient=paper rig.seed=1");
        assert_eq!(s(5), "sim.duration=2 patient=child rig.seed=2");
        assert_eq!(s(6), "sim.duration=2 rig.friction=0.5");
    }

    #[test]
    fn bad_grids_are_refused_with_the_reason() {
        let e = |t: &str| parse_grid(t, "g.toml").unwrap_err().to_string();
        assert!(e("[grids]\na = [1]\n").contains("unknown section `grids`"));
        assert!(e("[grid]\na = 1\n").contains("[grid] `a` must be a list"));
        assert!(e("[grid]\na = []\n").contains("empty list"));
        assert!(e("[base]\na = 1\n").contains("no runs"));
        assert!(e("[grid]\na = [[1]]\n").contains("must be a string, number or boolean"));
        let big = format!("[grid]\na = [{}]\nb = [{}]\n", vec!["1"; 400].join(","), vec!["1"; 400].join(","));
        assert!(e(&big).contains("more than 100000 runs"));
        assert!(e("x").contains("not valid TOML"));
    }
}
