//! `testlung analyze --trace FILE`: the ventilation analysis of any recorded
//! trace (the project's `trace.csv`, an fmpy result CSV, an external export).
//! Streams the file through the core's [`testlung::ventilation`] analyzer;
//! writes `breaths.csv` (one row per breath, units in the header) and
//! `summary.json`, and prints the summary table. Glue only.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use testlung::files::write_atomic;
use testlung::units::{self, Unit};
use testlung::ventilation::edge::{self, FLOW_UNITS, PRESSURE_UNITS};
use testlung::ventilation::trace::{ColumnMap, TraceOptions, TraceReader};
use testlung::ventilation::{Analyzer, SegmentOn, Summary, Thresholds};

/// Options of `testlung analyze`.
#[derive(clap::Args, Debug, Clone)]
pub struct AnalyzeArgs {
    /// The trace (CSV with a header row).
    #[arg(long, value_name = "FILE")]
    pub trace: PathBuf,
    /// Column mapping role=header name, roles t, p_aw, flow, volume, p_mus, p_alv
    /// (default: t or time, p_aw, flow, volume, p_mus, p_alv).
    #[arg(long, value_name = "t=…,flow=…,p_aw=…")]
    pub columns: Option<String>,
    /// Unit of the flow column: L/s, L/min or mL/s (default: the header's `[unit]`, else L/s).
    #[arg(long, value_name = "UNIT")]
    pub flow_unit: Option<String>,
    /// Unit of the pressure columns: hPa, cmH2O or kPa (default: the header's `[unit]`, else hPa).
    #[arg(long, value_name = "UNIT")]
    pub pressure_unit: Option<String>,
    /// Breath segmentation: `flow` (inspiratory flow; any trace) or `pressure` (the ventilator's pressure cycles).
    #[arg(long, value_name = "flow|pressure", default_value = "flow")]
    pub segment: String,
    /// Override an analysis threshold, e.g. --threshold cycle_late=0.2 (repeatable; units as in docs/ventilation.md).
    #[arg(long = "threshold", value_name = "KEY=VALUE")]
    pub threshold: Vec<String>,
    /// Plot the first S seconds of the trace (p_aw, flow, volume, p_mus, breath and effort markers) to
    /// `breaths_window.{svg,png}`; 0: no plot. Only this window is kept in memory.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub plot_seconds: f64,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

/// The samples and breaths of the plotted window (clinical units).
#[derive(Default)]
struct Window {
    t_end: f64,
    t: Vec<f64>,
    p_aw: Vec<f64>,
    flow: Vec<f64>,
    volume: Vec<f64>,
    p_mus: Vec<f64>,
    /// (t_start, t_insp_end, effort onset) of the breaths inside the window.
    breaths: Vec<(f64, f64, Option<f64>)>,
}

impl Window {
    fn plot(&self, out: &Path) -> Result<Vec<PathBuf>> {
        use crate::plot::{self, Panel, Series};
        if self.t.len() < 2 {
            return Ok(Vec::new());
        }
        let series = |label: &str, color, ys: &[f64]| Series {
            label: label.into(),
            color,
            dashed: false,
            points: self.t.iter().copied().zip(ys.iter().copied()).collect(),
        };
        // Markers: 1 during the ventilator's inspiration; 0.5 from effort onset to the breath start.
        let (mut insp, mut trig) = (Vec::new(), Vec::new());
        for &t in &self.t {
            let i = self.breaths.iter().any(|&(s, e, _)| t >= s && t < e);
            let g = self.breaths.iter().any(|&(s, _, o)| o.is_some_and(|o| t >= o && t < s));
            insp.push(if i { 1.0 } else { 0.0 });
            trig.push(if g { 0.5 } else { 0.0 });
        }
        let mut panels = vec![
            Panel { y_label: "p_aw (hPa)".into(), series: vec![series("p_aw", plot::MEASURED, &self.p_aw)] },
            Panel { y_label: "flow (L/s)".into(), series: vec![series("flow", plot::MEASURED, &self.flow)] },
            Panel { y_label: "volume (L)".into(), series: vec![series("volume", plot::MEASURED, &self.volume)] },
        ];
        if !self.p_mus.is_empty() {
            panels.push(Panel { y_label: "p_mus (hPa)".into(), series: vec![series("p_mus", plot::REFERENCE, &self.p_mus)] });
        }
        panels.push(Panel {
            y_label: "markers".into(),
            series: vec![series("inspiration", plot::MEASURED, &insp), series("effort onset → trigger", plot::REFERENCE, &trig)],
        });
        let files = plot::stacked(
            &out.join("breaths_window"),
            &format!("Breaths, first {:.0} s", self.t_end - self.t[0]),
            "t (s)",
            &panels,
            (1400, 1100),
        )?;
        Ok(files.to_vec())
    }
}

/// A settable threshold: key, unit at the edge, field accessor.
type Key = (&'static str, Unit, fn(&mut Thresholds) -> &mut f64);

/// The thresholds settable from the command line.
fn threshold_keys() -> [Key; 11] {
    [
        ("flow_on", units::L_PER_S, |t| &mut t.flow_on),
        ("flow_off", units::L_PER_S, |t| &mut t.flow_off),
        ("min_insp_time", units::SECOND, |t| &mut t.min_insp_time),
        ("min_exp_time", units::SECOND, |t| &mut t.min_exp_time),
        ("pressure_rise", units::HPA, |t| &mut t.pressure_rise),
        ("effort_onset", units::HPA, |t| &mut t.effort_onset),
        ("nadir_fraction", units::ONE, |t| &mut t.nadir_fraction),
        ("relax_fraction", units::ONE, |t| &mut t.relax_fraction),
        ("double_trigger_te_fraction", units::ONE, |t| &mut t.double_trigger_te_fraction),
        ("cycle_early", units::SECOND, |t| &mut t.cycle_early),
        ("cycle_late", units::SECOND, |t| &mut t.cycle_late),
    ]
}

/// Apply `--threshold KEY=VALUE` items (values in the edge unit of the key).
pub fn thresholds_from(items: &[String]) -> Result<Thresholds> {
    let mut th = Thresholds::default();
    let keys = threshold_keys();
    for item in items {
        let (k, v) = item.split_once('=').ok_or_else(|| anyhow!("--threshold {item}: expected KEY=VALUE"))?;
        let (_, unit, field) = keys.iter().find(|(name, _, _)| *name == k.trim()).ok_or_else(|| {
            let names: Vec<String> = keys.iter().map(|(n, u, _)| format!("{n} [{}]", u.symbol)).collect();
            anyhow!("--threshold {item}: unknown key `{}`; keys: {}", k.trim(), names.join(", "))
        })?;
        let x: f64 = v.trim().parse().map_err(|_| anyhow!("--threshold {item}: `{}` is not a number", v.trim()))?;
        *field(&mut th) = unit.to_si(x);
    }
    th.validate().map_err(|e| anyhow!("--threshold: {e}"))?;
    Ok(th)
}

fn unit_arg(flag: &str, value: &Option<String>, list: &[Unit]) -> Result<Option<Unit>> {
    match value {
        None => Ok(None),
        Some(s) => edge::find(list, s)
            .map(Some)
            .ok_or_else(|| anyhow!("{flag} {s}: unknown unit; allowed: {}", edge::symbols(list))),
    }
}

/// Run the analysis; returns the summary (the CLI prints it).
pub fn analyze_file(a: &AnalyzeArgs) -> Result<Summary> {
    let opts = TraceOptions {
        columns: match &a.columns {
            Some(c) => ColumnMap::parse(c)?,
            None => ColumnMap::default(),
        },
        flow_unit: unit_arg("--flow-unit", &a.flow_unit, &FLOW_UNITS)?,
        pressure_unit: unit_arg("--pressure-unit", &a.pressure_unit, &PRESSURE_UNITS)?,
    };
    let mut th = thresholds_from(&a.threshold)?;
    th.segment_on =
        SegmentOn::parse(&a.segment).ok_or_else(|| anyhow!("--segment {}: allowed values are flow, pressure", a.segment))?;
    let file = File::open(&a.trace).with_context(|| format!("cannot open trace {}", a.trace.display()))?;
    let mut reader = TraceReader::new(file, &opts)
        .with_context(|| format!("trace {}", a.trace.display()))?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    let breaths_path = a.out.join("breaths.csv");
    let tmp = a.out.join(".breaths.csv.partial");
    let mut w = BufWriter::new(File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?);
    writeln!(w, "{}", edge::header())?;
    if !(a.plot_seconds >= 0.0 && a.plot_seconds.is_finite() && a.plot_seconds <= 3600.0) {
        bail!("--plot-seconds {} is out of range: allowed 0 ≤ S ≤ 3600", a.plot_seconds);
    }
    let mut an = Analyzer::new(th)?;
    let mut io_err: Option<std::io::Error> = None;
    let mut win = Window::default();
    let t_first: std::cell::Cell<Option<f64>> = std::cell::Cell::new(None);
    let mut win_breaths = Vec::new();
    let mut write_row = |b: testlung::ventilation::Breath| {
        if a.plot_seconds > 0.0 && t_first.get().is_some_and(|t0| b.t_start < t0 + a.plot_seconds) {
            win_breaths.push((b.t_start, b.t_insp_end, if b.asynchrony.has(testlung::ventilation::Asynchrony::DOUBLE_TRIGGER) { None } else { b.effort_onset }));
        }
        if io_err.is_none() {
            if let Err(e) = writeln!(w, "{}", edge::row(&b)) {
                io_err = Some(e);
            }
        }
    };
    let result: Result<Summary> = (|| {
        while let Some(s) = reader.next().with_context(|| format!("trace {}", a.trace.display()))? {
            let t0 = t_first.get().unwrap_or(s.t);
            t_first.set(Some(t0));
            if a.plot_seconds > 0.0 && s.t <= t0 + a.plot_seconds {
                win.t_end = s.t;
                win.t.push(s.t);
                win.p_aw.push(units::to_hpa(s.p_aw));
                win.flow.push(units::to_lps(s.flow));
                win.volume.push(s.volume.map(units::to_litre).unwrap_or(f64::NAN));
                if let Some(p) = s.p_mus {
                    win.p_mus.push(units::to_hpa(p));
                }
            }
            an.push(&s, &mut write_row).map_err(|e| anyhow!("trace {}, line {}: {e}", a.trace.display(), reader.rows() + 1))?;
        }
        Ok(an.finish(&mut write_row))
    })();
    let summary = match result {
        Ok(s) => s,
        Err(e) => {
            drop(w);
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    };
    if let Some(e) = io_err {
        bail!("writing {}: {e}", tmp.display());
    }
    w.into_inner().map_err(|e| anyhow!("writing {}: {}", tmp.display(), e.error()))?.sync_all().ok();
    std::fs::rename(&tmp, &breaths_path).with_context(|| format!("writing {}", breaths_path.display()))?;
    let json = serde_json::to_string_pretty(&edge::summary_json(&summary))?;
    write_summary(&a.out.join("summary.json"), &json)?;
    if a.plot_seconds > 0.0 {
        win.breaths = win_breaths;
        // Volume integrated for the plot when the trace has none.
        if win.volume.iter().all(|v| v.is_nan()) {
            let mut v = 0.0;
            for i in 0..win.t.len() {
                if i > 0 {
                    v += 0.5 * (win.flow[i] + win.flow[i - 1]) * (win.t[i] - win.t[i - 1]);
                }
                win.volume[i] = v;
            }
        }
        win.plot(&a.out)?;
    }
    Ok(summary)
}

fn write_summary(path: &Path, json: &str) -> Result<()> {
    write_atomic(path, json.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// The printed summary table (clinical units; `n/a` where not computable).
pub fn table(s: &Summary) -> String {
    let f = |x: Option<f64>, u: Unit, prec: usize| match x {
        Some(v) => format!("{:.*}", prec, u.from_si(v)),
        None => "n/a".into(),
    };
    let ms = Unit { symbol: "ms", factor: 1e-3, base: units::SECOND.base };
    let p = |x: u64| if s.has_p_mus { x.to_string() } else { "n/a (needs p_mus)".into() };
    let mut t = String::new();
    t += &format!("samples               {} ({:.3} s)\n", s.samples, s.duration);
    t += &format!("breaths               {}\n", s.breaths);
    t += &format!("Vt insp / exp         {} / {} mL\n", f(s.vt_insp_mean, edge::ML, 1), f(s.vt_exp_mean, edge::ML, 1));
    t += &format!("PIP / PEEP            {} / {} hPa\n", f(s.pip_mean, units::HPA, 2), f(s.peep_mean, units::HPA, 2));
    t += &format!("T_i / rate            {} s / {} 1/min\n", f(s.t_i_mean, units::SECOND, 3), f(s.rate_mean, units::PER_MIN, 1));
    t += &format!(
        "trigger delay         {} ms to pressure rise, {} ms to flow\n",
        f(s.trigger_delay_pressure_mean, ms, 1),
        f(s.trigger_delay_flow_mean, ms, 1)
    );
    t += &format!("cycling delay         {} ms (negative = premature)\n", f(s.cycling_delay_mean, ms, 1));
    t += &format!("efforts               {}\n", p(s.efforts));
    t += &format!("ineffective efforts   {}\n", p(s.ineffective_efforts));
    t += &format!("double triggers       {}\n", s.double_triggers);
    t += &format!("auto-triggers         {}\n", p(s.auto_triggers));
    t += &format!("premature cycles      {}\n", p(s.premature_cycles));
    t += &format!("delayed cycles        {}\n", p(s.delayed_cycles));
    t += &format!("reverse triggers      {}\n", p(s.reverse_triggers));
    t += &format!(
        "asynchrony index      {} %\n",
        s.asynchrony_index.map(|x| format!("{x:.1}")).unwrap_or_else(|| "n/a".into())
    );
    t += &format!(
        "computable            ventilator side: {}; patient side: {}; volume: {}; intrinsic PEEP: {}\n",
        if s.breaths > 0 { "yes" } else { "no breaths" },
        if s.has_p_mus { "yes" } else { "no (no p_mus column)" },
        if s.has_volume { "volume column" } else { "integrated flow" },
        if s.has_p_alv { "yes" } else { "no (no p_alv column)" },
    );
    t
}

/// The subcommand.
pub fn run(a: &AnalyzeArgs) -> Result<()> {
    let s = analyze_file(a)?;
    if a.trace.extension().is_some_and(|e| e == "partial") {
        // a `testlung run` log left by a run that did not finish (killed,
        // crashed): its rows are complete, but it ends where the run ended
        outp!(
            "note: {} is a PARTIAL log (the run did not finish); every row is complete, the last breath may be cut off",
            a.trace.display()
        );
    }
    outp!("{}", table(&s));
    out!("wrote {} and {}", a.out.join("breaths.csv").display(), a.out.join("summary.json").display());
    Ok(())
}
