//! The paper's validation experiments as runnable reports.
//!
//! - `lung-model` (section III-B, Fig. 9/10): 300 s against the lung model
//!   with the paper's settings (R = 1 hPa·s/L, C = 0.015 L/hPa, T_i = 1.3 s,
//!   T_e = 1.5 s, f_mus = 15 /min, p̂_mus = 10 hPa, p_aw = 5 hPa) and a
//!   height schedule that changes levels between breaths, as in Fig. 9.
//! - `replay` (Fig. 11): a 60 s window of a recorded flow, scaled by 1/3.
//!
//! [`run`] drives a closed loop at constant airway pressure and returns the
//! trace and its metrics; [`report_markdown`] puts the metric table next to
//! the paper's numbers; [`trace_csv`] writes every channel in clinical units.

use crate::closed_loop::{ClosedLoop, ClosedLoopError, Sample};
use crate::metrics::{self, Breaths, Metrics, MetricsSetup};
use crate::params::{FlowSource, Params};
use crate::units;
use crate::variables::{self, Access};

/// The paper's reported numbers (section III-B).
pub mod paper {
    /// Flow RMSE against the lung model, L/s.
    pub const LUNG_FLOW_RMSE_LPS: f64 = 0.062;
    /// Mean compliance estimate, L/hPa.
    pub const LUNG_COMPLIANCE_L_PER_HPA: f64 = 1.41e-2;
    /// Relative compliance error, %.
    pub const LUNG_COMPLIANCE_ERROR_PCT: f64 = 5.88;
    /// Inspiratory peak delay, s.
    pub const LUNG_PEAK_DELAY_S: f64 = 0.01;
    /// Expiratory overshoot, % and L/s.
    pub const LUNG_OVERSHOOT_PCT: f64 = 13.0;
    pub const LUNG_OVERSHOOT_LPS: f64 = 4.5e-2;
    /// Flow RMSE of the replayed stimulation data, L/s.
    pub const REPLAY_FLOW_RMSE_LPS: f64 = 2.9e-2;
}

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    LungModel,
    Replay,
}

/// The lung-model experiment's parameters: the defaults (which are the
/// paper's evaluation settings), 300 s, and h* stepping 16.6 → 12 → 16.6 mm
/// at 100 s and 200 s (the paper's Fig. 9 changes h* between breaths; the
/// levels keep a breath's ≈12 mm excursion inside 2…31 mm).
pub fn lung_model_params() -> Params {
    let mut p = Params::default();
    // the paper's method is the headline of the paper's experiments, whatever the default
    p.control.kind = crate::params::ControllerKind::Hinf;
    p.sim.duration = 300.0;
    p.reference.h_schedule = vec![(0.0, units::mm(16.6)), (100.0, units::mm(12.0)), (200.0, units::mm(16.6))];
    p
}

/// The replay experiment's parameters: a 60 s window of `file` (flow in L/s,
/// or L/min with `lpm`), scaled by 1/3 as in the paper.
pub fn replay_params(file: &str, lpm: bool) -> Params {
    let mut p = Params::default();
    p.control.kind = crate::params::ControllerKind::Hinf;
    p.reference.source = FlowSource::Replay;
    p.reference.replay_file = file.to_string();
    p.reference.replay_lpm = lpm;
    p.reference.replay_length = 60.0;
    p.reference.replay_loop = false;
    p.sim.duration = 60.0;
    p
}

/// The centred set-point and start height
/// ([`crate::reference::centred_set_point`]) of the replay `params` describe, m.
pub fn replay_set_point(params: &Params) -> Result<(f64, f64), ClosedLoopError> {
    let r = &params.reference;
    let rec = crate::reference::read_recording(std::path::Path::new(&r.replay_file), r.replay_lpm)?;
    let q = rec.resample(params.sim.ts, r.replay_start, r.replay_length, r.replay_scale)?;
    let rig = &params.rig;
    Ok(crate::reference::centred_set_point(&q, params.sim.ts, rig.plant.area, rig.h_min_safe(), rig.h_max_safe()))
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub params: Params,
    pub trace: Vec<Sample>,
    pub metrics: Metrics,
    /// Scenario events as they fired: (time s, what was set).
    pub events: Vec<(f64, String)>,
}

/// A finished run whose samples went to sinks as they came
/// ([`stream_loop`]): everything of a [`RunResult`] but the trace.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub params: Params,
    pub metrics: Metrics,
    /// Scenario events as they fired: (time s, what was set).
    pub events: Vec<(f64, String)>,
}

/// What a report needs of a run, kept in memory ([`RunResult`]) or streamed ([`RunSummary`]).
pub trait RunRecord {
    fn params(&self) -> &Params;
    fn metrics(&self) -> &Metrics;
    fn events(&self) -> &[(f64, String)];
}

impl RunRecord for RunResult {
    fn params(&self) -> &Params {
        &self.params
    }
    fn metrics(&self) -> &Metrics {
        &self.metrics
    }
    fn events(&self) -> &[(f64, String)] {
        &self.events
    }
}

impl RunRecord for RunSummary {
    fn params(&self) -> &Params {
        &self.params
    }
    fn metrics(&self) -> &Metrics {
        &self.metrics
    }
    fn events(&self) -> &[(f64, String)] {
        &self.events
    }
}

/// Why a streamed run stopped: the loop could not be built, or a sink failed.
#[derive(Debug, thiserror::Error)]
pub enum StreamError<E: std::error::Error + 'static> {
    #[error(transparent)]
    Loop(#[from] ClosedLoopError),
    #[error(transparent)]
    Sink(E),
}

/// Run the given loop for `params.sim.duration` at the constant airway
/// pressure `params.sim.p_aw`, handing every sample to `sink` as it comes,
/// with the breath it completed (if any), and scoring it online
/// ([`metrics::Accumulator`]): memory does not grow with the run, and the
/// metrics equal [`run_loop`]'s bit for bit. Breaths delimited by the
/// reference's zero crossings need the reference's peak over the whole run
/// first: then a copy of the loop runs ahead once (twice the time, same
/// memory). Breaths go to the sink, not into [`Metrics::breaths`].
pub fn stream_loop<E: std::error::Error + 'static>(
    params: &Params,
    mut cl: ClosedLoop,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut dyn FnMut(&Sample, Option<&metrics::BreathMetrics>) -> Result<(), E>,
) -> Result<RunSummary, StreamError<E>> {
    let n = (params.sim.duration / params.sim.ts).round() as u64;
    let setup = metrics_setup(params);
    let (peak, total, offset) = match setup.breaths {
        Breaths::ZeroCrossings => {
            let mut peak = 0.0f64;
            let ahead: Result<(), std::convert::Infallible> = cl.clone().run_each(params.sim.p_aw, n, &mut |k, _| progress(k, 2 * n), |s| {
                peak = peak.max(s.flow_ref.abs());
                Ok(())
            });
            let Ok(()) = ahead;
            (peak, 2 * n, n)
        }
        Breaths::Period(_) => (0.0, n, 0),
    };
    let mut acc = metrics::Accumulator::new(&setup, peak, false);
    let mut clean = NoiseFree::new(params)?;
    cl.run_each(params.sim.p_aw, n, &mut |k, _| progress(offset + k, total), |s| {
        let b = acc.push(&s);
        if let Some(c) = &mut clean {
            c.push(&s);
        }
        sink(&s, b.as_ref())
    })
    .map_err(StreamError::Sink)?;
    let events = cl.control().scenario().map(|s| s.outcome(cl.step_index() as f64 * cl.ts(), cl.ts())).unwrap_or_default();
    let mut metrics = acc.finish();
    if let Some(c) = &clean {
        c.apply(&mut metrics);
    }
    Ok(RunSummary { params: params.clone(), metrics, events })
}

/// trace.csv written as a run goes ([`trace_header`], then a [`trace_row`]
/// for every `every`-th sample, from the first), through a reused line
/// buffer: constant memory. `every` = 0 writes the header only.
pub struct TraceWriter<W: std::io::Write> {
    out: W,
    every: u64,
    k: u64,
    rows: u64,
    line: String,
}

impl<W: std::io::Write> TraceWriter<W> {
    /// Write the header to `out`.
    pub fn new(mut out: W, every: u64) -> std::io::Result<Self> {
        out.write_all(trace_header().as_bytes())?;
        Ok(Self { out, every, k: 0, rows: 0, line: String::with_capacity(1024) })
    }
    /// The next sample.
    #[inline]
    pub fn push(&mut self, s: &Sample) -> std::io::Result<()> {
        if self.every > 0 && self.k % self.every == 0 {
            self.line.clear();
            trace_row(&mut self.line, s);
            self.out.write_all(self.line.as_bytes())?;
            self.rows += 1;
        }
        self.k += 1;
        Ok(())
    }
    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }
    /// The writer.
    pub fn get_ref(&self) -> &W {
        &self.out
    }
    /// The writer, for a commit.
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// How breaths and the compliance reference follow from the parameters:
/// the lung model's period, or zero crossings of a replayed reference.
pub fn metrics_setup(params: &Params) -> MetricsSetup {
    // the paper's compliance estimate (∫ inflow / p̂) is its method for its
    // lung (14)–(17); a library patient (another shape, Rohrer, sigmoid, two
    // compartments) has no such reference, so none is scored; breaths of a
    // varying rate are delimited by the reference flow's zero crossings
    let library = crate::patient::table::config_of(params).ok().flatten();
    let (breaths, effort) = match (params.reference.source, library) {
        (FlowSource::LungModel, None) => (
            Breaths::Period(crate::lung::period_steps(&params.effort, params.sim.ts)),
            params.effort.enabled.then_some((params.effort.amplitude, params.lung.compliance)),
        ),
        (FlowSource::LungModel, Some(c)) if c.effort.variability.is_none() && c.effort.apnea.is_none() => {
            (Breaths::Period(crate::lung::period_steps(&params.effort, params.sim.ts)), None)
        }
        (FlowSource::LungModel, Some(_)) => (Breaths::ZeroCrossings, None),
        (FlowSource::Replay, _) => (Breaths::ZeroCrossings, None),
    };
    MetricsSetup { ts: params.sim.ts, breaths, effort, h_lo: params.rig.h_min_safe(), h_hi: params.rig.h_max_safe() }
}

/// Run `params.sim.duration` at the constant airway pressure `params.sim.p_aw`.
/// `progress(done, total)` is called every 10 000 steps.
pub fn run(params: &Params, progress: &mut dyn FnMut(u64, u64)) -> Result<RunResult, ClosedLoopError> {
    run_loop(params, ClosedLoop::from_params(params)?, progress)
}

/// Run the given loop for `params.sim.duration` at the constant airway
/// pressure `params.sim.p_aw` and compute the metrics (the one run loop of
/// `simulate` and the experiments).
pub fn run_loop(params: &Params, mut cl: ClosedLoop, progress: &mut dyn FnMut(u64, u64)) -> Result<RunResult, ClosedLoopError> {
    let n = (params.sim.duration / params.sim.ts).round() as u64;
    let trace = cl.run_constant(params.sim.p_aw, n, progress);
    let mut metrics = metrics::compute(&trace, &metrics_setup(params));
    if let Some(mut clean) = NoiseFree::new(params)? {
        trace.iter().for_each(|s| clean.push(s));
        clean.apply(&mut metrics);
    }
    let events = cl.control().scenario().map(|s| s.outcome(cl.step_index() as f64 * cl.ts(), cl.ts())).unwrap_or_default();
    Ok(RunResult { params: params.clone(), trace, metrics, events })
}

/// The reference flows (m³/s) of `trace` recomputed without sensor noise:
/// a fresh reference of `params` driven by the *true* airway pressure of
/// each sample (a replay is noise-free as it is).
pub fn noise_free_reference(params: &Params, trace: &[Sample]) -> Result<Vec<f64>, ClosedLoopError> {
    let mut r = clean_reference(params)?;
    Ok(trace.iter().map(|s| r.step(s.p_aw).flow).collect())
}

/// A fresh reference of `params`, placed as the run places it.
fn clean_reference(params: &Params) -> Result<crate::reference::FlowReference, ClosedLoopError> {
    Ok(crate::closed_loop::build_reference(&crate::sizing::check_and_place(params)?)?)
}

/// The true-flow score of a run as it goes ([`metrics::TrueFlow`]): the
/// true plate flow of each sample against [`noise_free_reference`]'s flow,
/// computed one sample at a time (constant memory).
pub struct NoiseFree {
    reference: crate::reference::FlowReference,
    acc: metrics::TrueFlow,
}

impl NoiseFree {
    /// None for a run with a scenario (its retunes are not replayed on the
    /// noise-free copy, so the score would not be about noise).
    pub fn new(params: &Params) -> Result<Option<Self>, ClosedLoopError> {
        if !params.scenario.is_empty() {
            return Ok(None);
        }
        Ok(Some(Self { reference: clean_reference(params)?, acc: metrics::TrueFlow::default() }))
    }
    /// The next sample of the run.
    #[inline]
    pub fn push(&mut self, s: &Sample) {
        let q = self.reference.step(s.p_aw).flow;
        self.acc.push(s.t, s.flow, q);
    }
    /// Set the true-flow fields of `m`.
    pub fn apply(&self, m: &mut Metrics) {
        self.acc.apply(m);
    }
}

/// The trace as CSV: `t`, the input `p_aw` and every output of the
/// variable table in table order (Booleans as 0/1), in clinical units,
/// units in the header (`flow [L/s]`, `saturated [1]`).
pub fn trace_csv(trace: &[Sample]) -> String {
    let mut s = trace_header();
    for x in trace {
        trace_row(&mut s, x);
    }
    s
}

/// The header line of [`trace_csv`] (newline included).
pub fn trace_header() -> String {
    let mut s = String::from("t [s],p_aw [hPa]");
    for v in variables::outputs() {
        let u = v.unit_symbol();
        s += &format!(",{} [{}]", v.name, if u.is_empty() { "1" } else { u });
    }
    s.push('\n');
    s
}

/// One row of [`trace_csv`] appended to `s` (newline included).
pub fn trace_row(s: &mut String, x: &Sample) {
    let mut b = ryu::Buffer::new();
    s.push_str(units::full_precision(&mut b, x.t));
    s.push(',');
    s.push_str(units::full_precision(&mut b, units::to_hpa(x.p_aw)));
    for v in variables::outputs() {
        if let Some(y) = v.output_edge(x) {
            s.push(',');
            s.push_str(units::full_precision(&mut b, y));
        }
    }
    s.push('\n');
}

/// Read a trace written by [`trace_csv`] — or any CSV whose header names
/// columns `name [unit]` after the variable table, such as the runtime's log
/// — back into samples. `t [s]` is required; `p_aw [hPa]` is optional (taken
/// from `p_aw_meas` when absent); columns the table does not know are
/// ignored; a table output missing from the file stays 0. Errors name the
/// line.
pub fn parse_trace_csv(text: &str) -> Result<Vec<Sample>, TraceError> {
    let mut lines = text.lines();
    let header = lines.next().ok_or(TraceError::Empty)?;
    let names: Vec<&str> = header.split(',').map(|c| c.split(" [").next().unwrap_or(c).trim()).collect();
    let col = |n: &str| names.iter().position(|c| *c == n);
    let t_col = col("t").ok_or(TraceError::NoTime)?;
    let p_col = col("p_aw");
    let cols: Vec<(usize, &variables::Variable)> =
        variables::VARIABLES.iter().filter_map(|v| col(v.name).map(|i| (i, v))).collect();
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, TraceError> {
            let s = f.get(i).ok_or(TraceError::TooFewColumns { line: n + 2 })?.trim();
            s.parse::<f64>().map_err(|_| TraceError::NotANumber { line: n + 2, value: s.to_string(), column: names[i].to_string() })
        };
        let mut s = Sample { t: num(t_col)?, ..Sample::default() };
        for &(i, v) in &cols {
            if matches!(v.access, Access::Output { .. } | Access::OutputBool { .. } | Access::OutputInt { .. }) {
                v.set_output_edge(&mut s, num(i)?);
            }
        }
        s.p_aw = match p_col {
            Some(i) => units::hpa(num(i)?),
            None => s.meas.p_aw_pa,
        };
        out.push(s);
    }
    Ok(out)
}

fn row(out: &mut String, name: &str, ours: String, paper: &str) {
    out.push_str(&format!("| {name} | {ours} | {paper} |\n"));
}

/// A trace CSV that cannot be read back; lines counted from 1 (the header).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TraceError {
    #[error("the trace is empty")]
    Empty,
    #[error("the trace has no `t [s]` column")]
    NoTime,
    #[error("line {line}: too few columns")]
    TooFewColumns { line: usize },
    #[error("line {line}: `{value}` in column {column} is not a number")]
    NotANumber { line: usize, value: String, column: String },
}

/// The report: settings, the metric table next to the paper's numbers.
pub fn report_markdown(exp: Experiment, r: &dyn RunRecord, controller_note: &str) -> String {
    let m = r.metrics();
    let p = r.params();
    let mut s = String::new();
    let title = match exp {
        Experiment::LungModel => "Lung-model experiment (paper section III-B, Fig. 9 and 10)",
        Experiment::Replay => "Replay experiment (paper section III-B, Fig. 11)",
    };
    s += &format!("# {title}\n\n");
    s += &format!(
        "Duration {} s at Ts = {} ms, p_aw = {} hPa, controller: {controller_note}.\n",
        m.duration,
        p.sim.ts * 1e3,
        units::to_hpa(p.sim.p_aw)
    );
    let rig = &p.rig;
    s += &format!(
        "Rig: gravity {} m/s², friction {} N, noise h/flow/p = {} mm / {} L/s / {} hPa, delay {} step(s), virtual forces {}.\n",
        rig.gravity,
        rig.friction,
        units::to_mm(rig.noise_h),
        units::to_lps(rig.noise_flow),
        units::to_hpa(rig.noise_p),
        rig.delay_steps,
        if rig.virtual_enabled { "on" } else { "off" }
    );
    if exp == Experiment::LungModel && crate::patient::table::config_of(p).ok().flatten().is_some() {
        // a library patient (--patient, Rohrer, sigmoid, …): the laws that run, not R and C alone
        s += &format!("Lung: {}.\n", crate::patient::table::describe(p));
    } else if exp == Experiment::LungModel {
        s += &format!(
            "Lung: R = {:.4} hPa·s/L, C = {:.5} L/hPa, p̂_mus = {:.3} hPa, f_mus = {:.3} /min, T_i = {} s, T_e = {} s.\n",
            units::HPA_S_PER_L.from_si(p.lung.resistance),
            units::L_PER_HPA.from_si(p.lung.compliance),
            units::to_hpa(p.effort.amplitude),
            p.effort.rate * 60.0,
            p.effort.t_insp,
            p.effort.t_exp
        );
    } else {
        s += &format!(
            "Replay: {} from {} s, {} s long, scale {:.4}.\n",
            p.reference.replay_file,
            units::fmt_edge(p.reference.replay_start),
            units::fmt_edge(p.reference.replay_length),
            p.reference.replay_scale
        );
    }
    s += &format!("\n{} complete breaths scored.\n\n| metric | this run | paper |\n|---|---|---|\n", m.breath_count);
    let paper_rmse = match exp {
        Experiment::LungModel => format!("{}", paper::LUNG_FLOW_RMSE_LPS),
        Experiment::Replay => format!("{}", paper::REPLAY_FLOW_RMSE_LPS),
    };
    let rmse = match m.first_nonfinite {
        // a NaN sensor reading or a diverged run: no RMSE, say what happened
        Some(t) => format!("undefined: {} non-finite samples, the first at t = {} s", m.nonfinite_samples, units::fmt_edge(t)),
        None => format!("{:.4}", units::to_lps(m.flow_rmse)),
    };
    row(&mut s, "flow RMSE (L/s)", rmse, &paper_rmse);
    row(&mut s, "flow max abs error (L/s)", format!("{:.4}", units::to_lps(m.flow_max_error)), "–");
    if let Some(t) = m.flow_true_rmse {
        row(&mut s, "true plate flow vs noise-free reference, RMSE (L/s)", format!("{:.4}", units::to_lps(t)), "–");
    }
    if let Some(t) = m.flow_true_max_error {
        let what = format!("true plate flow vs noise-free reference, max abs error after {} ms (L/s)", 1e3 * metrics::TRUE_FLOW_SETTLE);
        row(&mut s, &what, format!("{:.4}", units::to_lps(t)), "–");
    }
    if exp == Experiment::LungModel {
        let c = |x: Option<f64>| x.map(|v| format!("{:.5}", units::L_PER_HPA.from_si(v))).unwrap_or("–".into());
        row(&mut s, "mean compliance estimate (L/hPa)", c(m.compliance_mean), &format!("{}", paper::LUNG_COMPLIANCE_L_PER_HPA));
        row(
            &mut s,
            "compliance relative error (%)",
            m.compliance_rel_error.map(|x| format!("{:.2}", 100.0 * x)).unwrap_or("–".into()),
            &format!("{} (magnitude)", paper::LUNG_COMPLIANCE_ERROR_PCT),
        );
        row(
            &mut s,
            "inspiratory peak delay (s)",
            m.peak_delay_mean.map(|x| format!("{x:.4}")).unwrap_or("–".into()),
            &format!("{}", paper::LUNG_PEAK_DELAY_S),
        );
        row(
            &mut s,
            "expiratory overshoot (%)",
            m.overshoot_rel_mean.map(|x| format!("{:.1}", 100.0 * x)).unwrap_or("–".into()),
            &format!("≈{}", paper::LUNG_OVERSHOOT_PCT),
        );
        row(
            &mut s,
            "expiratory overshoot (L/s)",
            m.overshoot_mean.map(|x| format!("{:.4}", units::to_lps(x))).unwrap_or("–".into()),
            &format!("{}", paper::LUNG_OVERSHOOT_LPS),
        );
    }
    row(&mut s, "height range (mm)", format!("{:.2} … {:.2}", units::to_mm(m.h_min), units::to_mm(m.h_max)), "–");
    row(
        &mut s,
        &format!("time outside {}…{} mm (s)", units::fmt_edge(units::to_mm(m.h_lo)), units::fmt_edge(units::to_mm(m.h_hi))),
        format!("{:.3}", m.time_outside),
        "–",
    );
    row(&mut s, "PWM saturation time (s)", format!("{:.3}", m.saturation_time), "–");
    let g = &m.rig;
    row(&mut s, "end stop: episodes, time (s)", format!("{}, {:.3}", g.stop_episodes, g.stop_time), "–");
    row(&mut s, "tracking lost: episodes, time (s)", format!("{}, {:.3}", g.tracking_lost_episodes, g.tracking_lost_time), "–");
    row(
        &mut s,
        "tidal volume missed: cycles of scored, worst (%)",
        format!("{} of {}, {:+.1}", g.volume_missed, g.volume_cycles, 100.0 * g.volume_worst),
        "–",
    );
    if !r.events().is_empty() {
        s += "\n## Scenario events\n\n| t (s) | set |\n|---|---|\n";
        for (t, what) in r.events() {
            s += &format!("| {} | {what} |\n", units::fmt_edge(*t));
        }
    }
    s += "\nThe paper's numbers come from the physical rig; ours from the virtual rig described above. \
          Compliance error here is (estimate − C)/C (negative = the test lung moves less volume than the lung model).\n";
    s
}

/// The paper's method and the improved controllers side by side (same rig,
/// same noise seed), next to the paper's numbers: a Markdown section for the
/// report. `improved`: (controller name, run) in column order, e.g.
/// `hinf-2dof` and `hinf-2dof-learn`.
pub fn comparison_markdown(exp: Experiment, paper_run: &dyn RunRecord, improved: &[(&str, &dyn RunRecord)]) -> String {
    let mut runs: Vec<(&str, &Metrics)> = vec![("hinf (paper's method)", paper_run.metrics())];
    runs.extend(improved.iter().map(|(n, r)| (*n, r.metrics())));
    let mut s = String::from(
        "\n## The paper's method and the two-degree-of-freedom controller\n\n\
         Same rig, same noise seed; `hinf` is the paper's H∞ loop shaping (the headline above), `hinf-2dof` adds the \
         reference feed-forward through the nominal plant's inverse with friction compensation (docs/control-2dof.md), \
         `hinf-2dof-learn` adds to that the learning across breaths (docs/control-learning.md).\n\n",
    );
    s += "| metric |";
    for (n, _) in &runs {
        s += &format!(" {n} |");
    }
    s += " paper |\n|---|";
    s += &"---|".repeat(runs.len() + 1);
    s += "\n";
    let line = |s: &mut String, name: &str, f: &dyn Fn(&Metrics) -> String, paper: &str| {
        *s += &format!("| {name} |");
        for (_, m) in &runs {
            *s += &format!(" {} |", f(m));
        }
        *s += &format!(" {paper} |\n");
    };
    let lps = |x: f64| format!("{:.4}", units::to_lps(x));
    let opt = |x: Option<f64>, f: &dyn Fn(f64) -> String| x.map_or("–".to_string(), f);
    let paper_rmse = match exp {
        Experiment::LungModel => paper::LUNG_FLOW_RMSE_LPS,
        Experiment::Replay => paper::REPLAY_FLOW_RMSE_LPS,
    };
    line(&mut s, "flow RMSE, measured vs reference (L/s)", &|m| lps(m.flow_rmse), &paper_rmse.to_string());
    line(&mut s, "flow RMSE, true plate flow vs noise-free reference (L/s)", &|m| opt(m.flow_true_rmse, &lps), "–");
    line(&mut s, "flow max abs error (L/s)", &|m| lps(m.flow_max_error), "–");
    let what = format!("flow max abs error, true plate flow after {} ms (L/s)", 1e3 * metrics::TRUE_FLOW_SETTLE);
    line(&mut s, &what, &|m| opt(m.flow_true_max_error, &lps), "–");
    if exp == Experiment::LungModel {
        let pct = |x: f64| format!("{:.2}", 100.0 * x);
        let sec = |x: f64| format!("{x:.4}");
        line(
            &mut s,
            "compliance relative error (%)",
            &|m| opt(m.compliance_rel_error, &pct),
            &format!("{} (magnitude)", paper::LUNG_COMPLIANCE_ERROR_PCT),
        );
        line(&mut s, "inspiratory peak delay (s)", &|m| opt(m.peak_delay_mean, &sec), &paper::LUNG_PEAK_DELAY_S.to_string());
        line(
            &mut s,
            "expiratory overshoot (%)",
            &|m| opt(m.overshoot_rel_mean, &|x| format!("{:.1}", 100.0 * x)),
            &format!("≈{}", paper::LUNG_OVERSHOOT_PCT),
        );
    }
    line(&mut s, "PWM saturation time (s)", &|m| format!("{:.3}", m.saturation_time), "–");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{ControllerKind, RigParams};

    #[test]
    fn ideal_mode_reproduces_the_lung_model_compliance_estimate() {
        let mut p = lung_model_params();
        p.control.kind = ControllerKind::Ideal;
        p.rig = RigParams::ideal();
        p.sim.duration = 40.0;
        let r = run(&p, &mut |_, _| {}).unwrap();
        assert_eq!(r.metrics.breaths.len(), 10);
        assert!(r.metrics.flow_rmse == 0.0);
        let rel = r.metrics.compliance_rel_error.unwrap();
        assert!(rel < -0.006 && rel > -0.007, "{rel}");
    }

    #[test]
    fn trace_csv_reads_back() {
        let mut p = lung_model_params();
        p.sim.duration = 0.5;
        let r = run(&p, &mut |_, _| {}).unwrap();
        let back = parse_trace_csv(&trace_csv(&r.trace)).unwrap();
        assert_eq!(back.len(), r.trace.len());
        for (a, b) in r.trace.iter().zip(&back) {
            // Rust prints the shortest round-tripping decimal; the unit
            // conversion there and back costs at most an ulp or two.
            for (x, y) in [(a.meas.flow_m3ps, b.meas.flow_m3ps), (a.flow_ref, b.flow_ref), (a.h, b.h), (a.u, b.u), (a.p_aw, b.p_aw)] {
                assert!((x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(1e-12), "{x} vs {y}");
            }
            assert_eq!(a.saturated, b.saturated);
        }
        assert!(parse_trace_csv("x,y\n1,2\n").unwrap_err().to_string().contains("`t [s]`"));
        assert!(parse_trace_csv("t [s],flow [L/s]\n0,abc\n").unwrap_err().to_string().contains("line 2"));
    }

    #[test]
    fn trace_csv_has_units_in_the_header() {
        let mut p = lung_model_params();
        p.sim.duration = 0.01;
        p.control.kind = ControllerKind::Pi;
        let r = run(&p, &mut |_, _| {}).unwrap();
        let csv = trace_csv(&r.trace);
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with("t [s],p_aw [hPa],flow [L/s],volume [L],h [mm],u [%]"), "{header}");
        assert_eq!(csv.lines().count(), 11);
        let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(first[1], "5");
    }
}
