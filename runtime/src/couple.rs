//! `testlung simulate --ventilator psv|pcv|vcv|cpap [--set ventilator.KEY=V]…`:
//! the in-process closed loop of the core's reference ventilator and the
//! test lung ([`testlung::ventilator::couple`]), for fast studies. Writes the
//! usual outputs of `simulate` (trace.csv, metrics.json, plots), the
//! ventilator's events (`ventilator_events.csv`) and the ventilation
//! analysis of the trace (`testlung analyze --segment pressure` on
//! trace.csv: breaths.csv, summary.json, breaths_window plot), and prints
//! the per-breath table and the summary. Glue only.

use std::path::Path;

use anyhow::{bail, Context, Result};
use testlung::closed_loop::ClosedLoop;
use testlung::experiment::{self, RunResult};
use testlung::files::write_atomic;
use testlung::params::Params;
use testlung::ventilator::{self, Event, Mode, VentParams, Ventilator};

use crate::analyze::{self, AnalyzeArgs};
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
    if !given.has("reference.p_aw_max") {
        // the volume check before the run uses the pressure this ventilator will apply
        p.reference.p_aw_max = match v.mode {
            Mode::Pcv => v.peep + v.p_insp,
            Mode::Psv => v.peep + v.p_support,
            Mode::VcAc => v.p_max,
            Mode::Cpap => v.peep,
        };
    }
    Ok((p, v))
}

/// Run the coupled loop for `p.sim.duration`; returns the run and the
/// ventilator's events (tick time, event).
pub fn run_coupled(p: &Params, v: VentParams) -> Result<(RunResult, Vec<(f64, Event)>)> {
    // the step check first: it is about the settings, not the patient
    if (p.sim.ts - v.ts).abs() > 1e-12 * p.sim.ts {
        return Err(ventilator::CoupleError::StepMismatch { vent: v.ts, lung: p.sim.ts }.into());
    }
    let mut cl = ClosedLoop::from_params(p)?;
    let mut vent = Ventilator::new(v)?;
    let n = (p.sim.duration / p.sim.ts).round() as u64;
    let mut trace = Vec::with_capacity(n as usize);
    let mut events = Vec::new();
    ventilator::couple(&mut cl, &mut vent, n, |s| {
        if let Some(e) = s.vent.event {
            events.push((s.sample.t, e));
        }
        trace.push(s.sample);
    })?;
    let metrics = testlung::metrics::compute(&trace, &experiment::metrics_setup(p));
    let scenario = cl.control().scenario().map(|s| s.log.clone()).unwrap_or_default();
    Ok((RunResult { params: p.clone(), trace, metrics, events: scenario }, events))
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

/// A compact per-breath table from `breaths.csv` (selected columns, clinical units).
pub fn breath_table(breaths_csv: &Path, max_rows: usize) -> Result<String> {
    let text = std::fs::read_to_string(breaths_csv).with_context(|| format!("reading {}", breaths_csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(|h| h.split(" [").next().unwrap_or(h)).collect();
    let cols = [
        ("index", "#", 0),
        ("t_start", "t_start/s", 3),
        ("triggered", "trig", 0),
        ("t_i", "T_i/s", 3),
        ("vt_insp", "Vt_in/mL", 1),
        ("vt_exp", "Vt_ex/mL", 1),
        ("pip", "PIP/hPa", 2),
        ("peep", "PEEP/hPa", 2),
        ("trigger_delay_pressure", "trig_delay/ms", 1),
        ("cycling_delay", "cyc_delay/ms", 1),
        ("asynchrony", "asynchrony", 0),
    ];
    let idx: Vec<Option<usize>> = cols.iter().map(|(c, _, _)| header.iter().position(|h| h == c)).collect();
    let mut t = String::new();
    t += &cols.iter().map(|(_, h, _)| format!("{h:>13}")).collect::<Vec<_>>().join(" ");
    t.push('\n');
    for line in lines.take(max_rows) {
        let cells: Vec<&str> = line.split(',').collect();
        let row: Vec<String> = cols
            .iter()
            .zip(&idx)
            .map(|((name, _, prec), i)| {
                let cell = i.and_then(|i| cells.get(i)).copied().unwrap_or("");
                let ms = name.contains("delay");
                match cell.parse::<f64>() {
                    Ok(x) if *name != "asynchrony" => format!("{:>13.*}", *prec, if ms { 1e3 * x } else { x }),
                    _ => format!("{:>13}", if cell.is_empty() { "-" } else { cell }),
                }
            })
            .collect();
        t += &row.join(" ");
        t.push('\n');
    }
    Ok(t)
}

/// `testlung simulate --ventilator MODE`.
pub fn run(mode: &str, a: &CommonArgs) -> Result<()> {
    if a.controller_file.is_some() {
        bail!("--controller-file is not supported with --ventilator (use --controller hinf|hinf-2dof|pi|ideal)");
    }
    let (p, v) = settings(mode, a)?;
    let (r, events) = run_coupled(&p, v)?;
    out!(
        "simulate --ventilator {}: {} s, trigger {}, PEEP {} hPa; the lung: R {} hPa.s/L, C {} L/hPa",
        v.mode.name(),
        p.sim.duration,
        v.trigger.name(),
        testlung::units::fmt_edge(testlung::units::to_hpa(v.peep)),
        testlung::units::HPA_S_PER_L.fmt_si(p.lung.resistance),
        testlung::units::L_PER_HPA.fmt_si(p.lung.compliance)
    );
    let mut files = simulate::write_outputs(&a.out, &r)?;
    let ev = a.out.join("ventilator_events.csv");
    write_atomic(&ev, events_csv(&events).as_bytes()).with_context(|| format!("writing {}", ev.display()))?;
    files.push(ev);
    let an = AnalyzeArgs {
        trace: a.out.join("trace.csv"),
        columns: None,
        flow_unit: None,
        pressure_unit: None,
        segment: "pressure".into(),
        threshold: Vec::new(),
        plot_seconds: 30.0,
        out: a.out.clone(),
    };
    let summary = analyze::analyze_file(&an)?;
    let n_trig = events.iter().filter(|(_, e)| *e == Event::BreathStart { triggered: true }).count();
    let n_mand = events.iter().filter(|(_, e)| *e == Event::BreathStart { triggered: false }).count();
    out!("ventilator: {} breaths ({n_trig} triggered, {n_mand} mandatory)", n_trig + n_mand);
    outp!("{}", breath_table(&a.out.join("breaths.csv"), 20)?);
    outp!("{}", analyze::table(&summary));
    files.push(a.out.join("breaths.csv"));
    files.push(a.out.join("summary.json"));
    for f in files {
        out!("wrote {}", f.display());
    }
    Ok(())
}
