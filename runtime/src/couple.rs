//! `testlung simulate --ventilator psv|pcv|vcv|cpap [--set ventilator.KEY=V]…`:
//! the in-process closed loop of the core's reference ventilator and the
//! test lung ([`testlung::ventilator::couple`]), for fast studies. Writes the
//! usual outputs of `simulate` (trace.csv, metrics.json, plots), the
//! ventilator's events (`ventilator_events.csv`) and the breath analysis
//! of [`crate::breaths`] segmented on the ventilator's own phase (flow for CPAP; `monitor.breath_segment`;
//! breaths.csv, summary.json, the breath plots), and prints the per-breath
//! table and the summary. Glue only.

use std::path::Path;

use anyhow::{bail, Context, Result};
use testlung::closed_loop::ClosedLoop;
use testlung::experiment::RunSummary;
use testlung::files::write_atomic;
use testlung::params::Params;
use testlung::ventilator::{self, Event, VentParams, Ventilator};

use crate::analyze;
use crate::run_outputs::{self, RunOutputs, Written};
use crate::simulate::{self, CommonArgs};

/// `testlung simulate`'s options plus `--ventilator`.
#[derive(clap::Args, Debug, Clone)]
pub struct SimulateArgs {
    /// Close the loop with the reference ventilator in this mode (psv, pcv, vcv, cpap);
    /// its settings are `--set ventilator.KEY=VALUE` (docs/ventilator.md).
    #[arg(long, value_name = "MODE")]
    pub ventilator: Option<String>,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// `testlung simulate [--ventilator MODE]`.
pub fn simulate(a: &SimulateArgs) -> Result<()> {
    match &a.ventilator {
        None => {
            if let Some(s) = a.common.set.iter().find(|s| s.trim_start().starts_with("ventilator.")) {
                bail!("--set {s}: ventilator keys need --ventilator psv|pcv|vcv|cpap");
            }
            simulate::simulate(&a.common)
        }
        Some(mode) => run(mode, &a.common),
    }
}

/// The lung and ventilator settings of a coupled run: `--set ventilator.…`
/// go to the ventilator, everything else to the lung as in `simulate`.
/// The ventilator's step is the lung's `sim.ts` unless given; the lung
/// starts at rest at PEEP unless `sim.p_aw` is given.
pub fn settings(mode: &str, a: &CommonArgs) -> Result<(Params, VentParams)> {
    let (vent_sets, lung_sets): (Vec<String>, Vec<String>) =
        a.set.iter().cloned().partition(|s| s.trim_start().starts_with("ventilator."));
    let mut p = Params::default();
    let given = simulate::apply_common(&mut p, &CommonArgs { set: lung_sets, ..a.clone() })?;
    let mut v = VentParams::default();
    v.set_key("mode", mode).map_err(|e| anyhow::anyhow!("--ventilator: {e}"))?;
    v.ts = p.sim.ts;
    for s in &vent_sets {
        v.set_override(s).map_err(|e| anyhow::anyhow!("--set {s}: {e}"))?;
    }
    v.validate()?;
    if !given.has("sim.p_aw") {
        p.sim.p_aw = v.peep;
    }
    if !given.has("monitor.breath_segment") {
        // the ventilator's cycles (double triggering is a ventilator cycle),
        // as the ventilator itself declares them: its phase; CPAP has none (a
        // constant pressure): the patient's breaths by flow
        p.monitor.breath_segment = if v.mode == testlung::ventilator::Mode::Cpap {
            testlung::ventilation::SegmentOn::Flow
        } else {
            testlung::ventilation::SegmentOn::Phase
        };
    }
    if !given.has("monitor.backup_rate") {
        // the ventilator's mandatory interval: its untriggered breaths there
        // are time-triggered, not auto-triggers (CPAP has none)
        p.monitor.backup_rate = if v.mode == testlung::ventilator::Mode::Cpap { 0.0 } else { v.rate };
    }
    if v.mode == testlung::ventilator::Mode::VcAc && !given.has("reference.vt_set") {
        // volume control: the check applies the pressure that delivers vt,
        // not the pressure limit p_max
        p.reference.vt_set = v.vt;
    }
    if !given.has("reference.p_aw_max") {
        // the volume check before the run uses the pressure this ventilator will apply
        p.reference.p_aw_max = v.peak_pressure();
    }
    Ok((p, v))
}

/// Run the coupled loop for `p.sim.duration`, streaming the samples into
/// the outputs in `out` (trace.csv, metrics.json, plots; constant memory,
/// as `simulate`, with the breath analysis); returns the run, the
/// ventilator's events (tick time, event) and what was written.
pub fn run_coupled(p: &Params, v: VentParams, out: &Path) -> Result<(RunSummary, Vec<(f64, Event)>, Written)> {
    // the step check first: it is about the settings, not the patient
    if (p.sim.ts - v.ts).abs() > 1e-12 * p.sim.ts {
        return Err(ventilator::CoupleError::StepMismatch { vent: v.ts, lung: p.sim.ts }.into());
    }
    if p.sim.trace_every != 1 {
        bail!(
            "sim.trace_every = {} is not allowed with --ventilator: the per-breath analysis reads every step of trace.csv (allowed: 1)",
            p.sim.trace_every
        );
    }
    let cl = ClosedLoop::from_params_declared(p)?;
    Ventilator::new(v)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
    run_outputs::check_trace_fits(out, p, &cl)?;
    let n = (p.sim.duration / p.sim.ts).round() as u64;
    let mut outputs = RunOutputs::create(out, p, 0.0, n)?;
    let mut events = Vec::new();
    let summary = ventilator::stream_coupled(p, v, &mut |s, b| {
        if let Some(e) = s.vent.event {
            events.push((s.sample.t, e));
        }
        outputs.declare_phase(s.vent.phase == ventilator::Phase::Inspiration);
        outputs.push(&s.sample, b)
    })
    .map_err(|e| match e {
        ventilator::StreamCoupledError::Sink(e) => anyhow::Error::from(e).context(format!("writing the outputs in {}", out.display())),
        other => other.into(),
    })?;
    let written = outputs.finish(&summary)?;
    Ok((summary, events, written))
}

/// `ventilator_events.csv`: one row per event.
pub fn events_csv(events: &[(f64, Event)]) -> String {
    let mut s = String::from("t [s],event [1],name\n");
    for (t, e) in events {
        let name = match e {
            Event::BreathStart { triggered: true } => "triggered_start",
            Event::BreathStart { triggered: false } => "mandatory_start",
            Event::CycleOff => "cycle_off",
        };
        s += &format!("{t},{},{name}\n", Event::code(Some(*e)));
    }
    s
}

/// `testlung simulate --ventilator MODE`.
pub fn run(mode: &str, a: &CommonArgs) -> Result<()> {
    if a.controller_file.is_some() {
        bail!("--controller-file is not supported with --ventilator (use --controller hinf-2dof|hinf-2dof-learn|hinf|pi|ideal)");
    }
    let (p, v) = settings(mode, a)?;
    let (summary, events, written) = run_coupled(&p, v, &a.out)?;
    let mut files = written.files;
    out!(
        "simulate --ventilator {}: {} s, trigger {}, PEEP {} hPa",
        v.mode.name(),
        p.sim.duration,
        v.trigger.name(),
        testlung::units::fmt_edge(testlung::units::to_hpa(v.peep))
    );
    // the lung as it runs: its laws, compartments, tube and effort (never a key the model ignores)
    out!("lung: {}", testlung::patient::table::describe(&p));
    let ev = a.out.join("ventilator_events.csv");
    write_atomic(&ev, events_csv(&events).as_bytes()).with_context(|| format!("writing {}", ev.display()))?;
    files.push(ev);
    let n_trig = events.iter().filter(|(_, e)| *e == Event::BreathStart { triggered: true }).count();
    let n_mand = events.iter().filter(|(_, e)| *e == Event::BreathStart { triggered: false }).count();
    out!(
        "ventilator: {} breath starts ({n_trig} triggered, {n_mand} mandatory; the analysis below counts the breaths it made final, the last one still open at the end is not)",
        n_trig + n_mand
    );
    // the test lung's own metrics, with the rig's limits (end stops, saturation, tracking)
    simulate::print_metrics(&summary.metrics);
    outp!("{}", crate::breaths::table(&a.out.join("breaths.csv"), 20)?);
    outp!("{}", analyze::table(&written.breaths));
    simulate::print_events(&summary.events);
    for f in files {
        out!("wrote {}", f.display());
    }
    simulate::outcome(&summary.events, &summary.metrics.rig)
}
