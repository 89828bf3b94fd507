//! `testlung analyze --trace FILE`: the ventilation analysis of any recorded
//! trace (the project's `trace.csv`, an fmpy result CSV, an external export).
//! Streams the file through the core's [`testlung::ventilation`] analyzer
//! ([`crate::breaths::Recorder`]); writes `breaths.csv` (one row per breath,
//! units in the header), `summary.json` and the plots, and prints the
//! summary table. Glue only.

use std::fs::File;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use testlung::units::{self, Unit};
use testlung::ventilation::edge::{self, FLOW_UNITS, PRESSURE_UNITS, VOLUME_UNITS};
use testlung::ventilation::trace::{ColumnMap, TraceOptions, TraceReader, PHASE};
use testlung::ventilation::gate::{self, PmusGate};
use testlung::ventilation::{SegmentOn, Summary, Thresholds, VentSample};

use crate::breaths::Recorder;

/// Options of `testlung analyze`.
#[derive(clap::Args, Debug, Clone)]
pub struct AnalyzeArgs {
    /// The trace (CSV with a header row).
    #[arg(long, value_name = "FILE")]
    pub trace: PathBuf,
    /// Column mapping role=header name, roles t, p_aw, flow, volume, p_mus, p_alv, phase
    /// (default: t or time, p_aw, flow, volume, p_mus, p_alv); an empty name (volume=) leaves an optional role out.
    #[arg(long, value_name = "t=…,flow=…,p_aw=…")]
    pub columns: Option<String>,
    /// Unit of the time column: s or ms (default: the header's `[unit]`, else s).
    #[arg(long, value_name = "UNIT")]
    pub time_unit: Option<String>,
    /// Unit of the flow column: L/s, L/min or mL/s (default: the header's `[unit]`, else L/s).
    #[arg(long, value_name = "UNIT")]
    pub flow_unit: Option<String>,
    /// Unit of the pressure columns: hPa, cmH2O or kPa (default: the header's `[unit]`, else hPa).
    #[arg(long, value_name = "UNIT")]
    pub pressure_unit: Option<String>,
    /// Unit of the volume column: L or mL (default: the header's `[unit]`, else L).
    #[arg(long, value_name = "UNIT")]
    pub volume_unit: Option<String>,
    /// Breath segmentation: `flow` (inspiratory flow; any trace), `pressure` (the ventilator's pressure cycles) or `phase` (the ventilator's own phase, from the column `--columns phase=NAME`: 1 inspiration, 0 expiration).
    #[arg(long, value_name = "flow|pressure|phase", default_value = "flow")]
    pub segment: String,
    /// Override an analysis threshold, e.g. --threshold cycle_late=0.2 (repeatable; units as in docs/ventilation.md).
    #[arg(long = "threshold", value_name = "KEY=VALUE")]
    pub threshold: Vec<String>,
    /// For a noisy p_mus: an excursion below -effort_onset is an effort only if it goes deeper than
    /// this, hPa (others are noise and read as rest); 0 = off (docs/ventilation.md § Efforts).
    #[arg(long, allow_negative_numbers = true, value_name = "HPA", default_value_t = 0.0)]
    pub effort_min_depth: f64,
    /// Plot the first S seconds of the trace (p_aw, flow, volume, p_mus, breath and effort markers) to
    /// `breaths_window.{svg,png}`; 0: no plot. Only this window is kept in memory.
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 30.0)]
    pub plot_seconds: f64,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

/// A settable threshold: key, unit at the edge, field accessor.
type Key = (&'static str, Unit, fn(&mut Thresholds) -> &mut f64);

/// The thresholds settable from the command line.
fn threshold_keys() -> [Key; 15] {
    [
        ("flow_on", units::L_PER_S, |t| &mut t.flow_on),
        ("flow_off", units::L_PER_S, |t| &mut t.flow_off),
        ("min_insp_time", units::SECOND, |t| &mut t.min_insp_time),
        ("min_insp_volume", units::ML, |t| &mut t.min_insp_volume),
        ("min_exp_time", units::SECOND, |t| &mut t.min_exp_time),
        ("pressure_rise", units::HPA, |t| &mut t.pressure_rise),
        ("effort_onset", units::HPA, |t| &mut t.effort_onset),
        ("nadir_fraction", units::ONE, |t| &mut t.nadir_fraction),
        ("nadir_rise", units::HPA, |t| &mut t.nadir_rise),
        ("relax_fraction", units::ONE, |t| &mut t.relax_fraction),
        ("double_trigger_te_fraction", units::ONE, |t| &mut t.double_trigger_te_fraction),
        ("cycle_early", units::SECOND, |t| &mut t.cycle_early),
        ("cycle_late", units::SECOND, |t| &mut t.cycle_late),
        ("backup_rate", units::PER_MIN, |t| &mut t.backup_rate),
        ("mandatory_tolerance", units::ONE, |t| &mut t.mandatory_tolerance),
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

/// Run the analysis; returns the summary (the CLI prints it), notes on
/// the recording (gaps, thresholds, a noisy p_mus) and whether p_mus looked
/// too noisy for the patient side ([`PmusExcursions`]).
pub fn analyze_file(a: &AnalyzeArgs) -> Result<(Summary, Vec<String>, bool)> {
    if !(a.plot_seconds >= 0.0 && a.plot_seconds.is_finite() && a.plot_seconds <= 3600.0) {
        bail!("--plot-seconds {} is out of range: allowed 0 ≤ S ≤ 3600", a.plot_seconds);
    }
    let opts = TraceOptions {
        columns: match &a.columns {
            Some(c) => ColumnMap::parse(c)?,
            None => ColumnMap::default(),
        },
        time_unit: unit_arg("--time-unit", &a.time_unit, &edge::TIME_UNITS)?,
        flow_unit: unit_arg("--flow-unit", &a.flow_unit, &FLOW_UNITS)?,
        pressure_unit: unit_arg("--pressure-unit", &a.pressure_unit, &PRESSURE_UNITS)?,
        volume_unit: unit_arg("--volume-unit", &a.volume_unit, &VOLUME_UNITS)?,
    };
    let mut th = thresholds_from(&a.threshold)?;
    let depth = units::HPA.to_si(a.effort_min_depth);
    if !(a.effort_min_depth >= 0.0 && a.effort_min_depth <= 100.0) {
        bail!("--effort-min-depth {} is out of range: allowed 0 (off) … 100 hPa", a.effort_min_depth);
    }
    let mut gate = if depth > 0.0 {
        if depth <= th.effort_onset {
            bail!(
                "--effort-min-depth {} hPa must be deeper than effort_onset ({} hPa), or 0 (off)",
                units::fmt_edge(a.effort_min_depth),
                units::fmt_edge(units::to_hpa(th.effort_onset))
            );
        }
        Some(PmusGate::new(th.effort_onset, depth, gate::MAX_HOLD).map_err(|e| anyhow::anyhow!(e))?)
    } else {
        None
    };
    let has_phase = opts.columns.names[PHASE].is_some();
    th.segment_on = match SegmentOn::parse(&a.segment) {
        Some(SegmentOn::Phase) if !has_phase => bail!(
            "--segment phase segments on the ventilator's own phase: name its column with --columns phase=NAME (1 inspiration, 0 expiration); without one, allowed values are flow, pressure"
        ),
        Some(s) => s,
        None => bail!("--segment {}: allowed values are flow, pressure, phase (with --columns phase=NAME)", a.segment),
    };
    // an earlier run's results must not survive a run that fails
    for stale in ["breaths.csv", "summary.json"] {
        let f = a.out.join(stale);
        if f.exists() {
            std::fs::remove_file(&f).with_context(|| format!("cannot remove the earlier {}", f.display()))?;
        }
    }
    let file = File::open(&a.trace).with_context(|| format!("cannot open trace {}", a.trace.display()))?;
    let mut reader = TraceReader::new(file, &opts)
        .with_context(|| format!("trace {}", a.trace.display()))?;
    let mut rec = Recorder::new(&a.out, th, a.plot_seconds)?;
    let mut gaps = Gaps::default();
    let mut excursions = PmusExcursions { onset: th.effort_onset, ..PmusExcursions::default() };
    let mut steps = VolumeSteps::default();
    let mut peak_flow = f64::NEG_INFINITY;
    loop {
        let s = match reader.next().with_context(|| format!("trace {}", a.trace.display())) {
            Ok(Some(s)) => s,
            Ok(None) => break,
            Err(e) => {
                rec.abort();
                return Err(e);
            }
        };
        gaps.push(s.t);
        steps.push(&s);
        peak_flow = peak_flow.max(s.flow);
        let tag = (reader.rows() + 1, reader.phase());
        let mut feed = |x: &VentSample, tag: Tag| feed_one(&mut rec, &mut excursions, &a.trace, x, tag);
        let fed = match &mut gate {
            Some(g) => g.push(s, tag, &mut feed),
            None => feed(&s, tag),
        };
        if let Err(e) = fed {
            rec.abort();
            return Err(e);
        }
    }
    if let Some(g) = &mut gate {
        let mut feed = |x: &VentSample, tag: Tag| feed_one(&mut rec, &mut excursions, &a.trace, x, tag);
        if let Err(e) = g.finish(&mut feed) {
            rec.abort();
            return Err(e);
        }
    }
    let summary = rec.finish()?.summary;
    let noisy = excursions.note(&summary);
    let noisy_pmus = noisy.is_some();
    let notes = gaps.note().into_iter().chain(small_flow(&th, peak_flow)).chain(noisy).chain(steps.note()).collect();
    Ok((summary, notes, noisy_pmus))
}

/// A step of the volume column the flow does not explain: more than
/// [`VOLUME_STEP`] and more than half the flow's own volume over the sample
/// interval apart from it, |ΔV − ½(q_k + q_k−1)·Δt| (an export that resets
/// its volume at each breath start, or a column that is not this flow's
/// volume). Breath volumes from such a column hide a leak (Vt_exp equals
/// Vt_insp by construction when each breath starts from 0): said, with the
/// way out.
const VOLUME_STEP: f64 = 10e-6;

#[derive(Default)]
struct VolumeSteps {
    prev: Option<(f64, f64, f64)>,
    count: u64,
    largest: (f64, f64),
}

impl VolumeSteps {
    fn push(&mut self, s: &VentSample) {
        let Some(v) = s.volume else { return };
        if let Some((t0, q0, v0)) = self.prev {
            let by_flow = 0.5 * (s.flow + q0) * (s.t - t0);
            let miss = (v - v0 - by_flow).abs();
            if miss > VOLUME_STEP && miss > 0.5 * by_flow.abs() {
                self.count += 1;
                if miss > self.largest.0 {
                    self.largest = (miss, s.t);
                }
            }
        }
        self.prev = Some((s.t, s.flow, v));
    }
    fn note(&self) -> Option<String> {
        (self.count >= 2).then(|| {
            format!(
                "the volume column steps {} times by more than the flow explains (the largest {} mL at t = {} s): an export that resets \
                 its volume at each breath start gives Vt_exp = Vt_insp and hides a leak; analyse without it (--columns volume= leaves it \
                 out: the flow is integrated) to see what the flow says",
                self.count,
                units::fmt_sig(1e6 * self.largest.0, 3),
                units::fmt_sig(self.largest.1, 6)
            )
        })
    }
}

/// What a sample of the file carries to the analysis besides its values:
/// its line (for errors) and the recorded ventilator phase (if any).
type Tag = (u64, Option<bool>);

/// One sample (after the p_mus gate, if any) into the analysis: its phase
/// declared first, its p_mus counted by the excursions; an error names the line.
fn feed_one(rec: &mut Recorder, ex: &mut PmusExcursions, trace: &Path, x: &VentSample, (line, phase): Tag) -> Result<()> {
    if let Some(pm) = x.p_mus {
        ex.push(pm);
    }
    if let Some(inspiration) = phase {
        rec.declare_phase(inspiration);
    }
    rec.push(x).map_err(|e| anyhow!("trace {}, line {line}: {e}", trace.display()))
}

/// Depth below which an excursion of p_mus under −effort_onset counts as
/// shallow for [`PmusExcursions`], Pa (0.5 hPa: 5 % of the presets' efforts
/// of 7 … 13 hPa, far above a clean recording's rounding).
const SHALLOW_PMUS: f64 = 50.0;

/// The excursions of p_mus below −`effort_onset` (where the effort rules
/// start an effort, docs/ventilation.md § Efforts) and how deep each went.
/// A clean p_mus makes one deep excursion per effort; noise at rest makes
/// many shallow ones, each of which the rules take for an effort (σ 0.1 hPa
/// on a 60 s trace of 15 efforts: 4531 efforts, 4512 ineffective). Said,
/// so that a noisy p_mus is not read as an asynchronous patient.
/// The noise's σ is estimated from the second differences of p_mus near
/// rest (|p_mus| < [`SHALLOW_PMUS`] at three samples in a row), where a
/// smooth p_mus has next to none: E|Δ²| = √6·√(2/π)·σ ≈ 1.954 σ for white noise.
#[derive(Default)]
struct PmusExcursions {
    onset: f64,
    inside: bool,
    depth: f64,
    shallow: u64,
    deep: u64,
    last: [f64; 2],
    n_last: u8,
    sum_d2: f64,
    n_d2: u64,
}

impl PmusExcursions {
    fn push(&mut self, pmus: f64) {
        if !pmus.is_finite() {
            return;
        }
        let near_rest = |x: f64| x.abs() < SHALLOW_PMUS;
        if self.n_last == 2 && near_rest(pmus) && near_rest(self.last[0]) && near_rest(self.last[1]) {
            self.sum_d2 += (pmus - 2.0 * self.last[1] + self.last[0]).abs();
            self.n_d2 += 1;
        }
        self.last = [self.last[1], pmus];
        self.n_last = (self.n_last + 1).min(2);
        if pmus < -self.onset {
            self.depth = if self.inside { self.depth.max(-pmus) } else { -pmus };
            self.inside = true;
        } else if self.inside {
            self.close();
        }
    }
    fn close(&mut self) {
        self.inside = false;
        if self.depth < SHALLOW_PMUS {
            self.shallow += 1;
        } else {
            self.deep += 1;
        }
    }
    /// σ of the noise near rest, Pa (0 without such samples).
    fn sigma(&self) -> f64 {
        if self.n_d2 == 0 {
            0.0
        } else {
            self.sum_d2 / self.n_d2 as f64 / (6.0f64.sqrt() * (2.0 / std::f64::consts::PI).sqrt())
        }
    }
    /// The suggested depth and nadir rise, hPa: 10 σ rounded up to 0.1 hPa.
    fn suggestion(&self) -> String {
        units::fmt_edge((100.0 * units::to_hpa(self.sigma())).ceil().max(1.0) / 10.0)
    }
    /// The note, when shallow excursions are at least 10 and outnumber the deep ones.
    fn note(&mut self, s: &Summary) -> Option<String> {
        if self.inside {
            self.close();
        }
        (self.shallow >= 10 && self.shallow > self.deep).then(|| {
            let d = self.suggestion();
            format!(
                "p_mus looks noisy: it went below -effort_onset ({} hPa) {} times, {} of them never deeper than {} hPa; the effort rules start an \
                 effort at each (efforts {}, ineffective {}), so the patient-side metrics (efforts, trigger delays, cycling, the asynchrony index) \
                 are not reliable on this p_mus. Its noise near rest is σ ≈ {} hPa (from its second differences): run again with \
                 --effort-min-depth {d} --threshold nadir_rise={d} (about 10 σ: an excursion is an effort only if it goes deeper, \
                 and a nadir needs that rise), or low-pass p_mus without phase shift first; a larger --threshold effort_onset=… \
                 instead delays every onset by the time p_mus takes to reach it (docs/ventilation.md § Efforts)",
                units::fmt_edge(units::to_hpa(self.onset)),
                self.shallow + self.deep,
                self.shallow,
                units::fmt_edge(units::to_hpa(SHALLOW_PMUS)),
                s.efforts,
                s.ineffective_efforts,
                units::fmt_sig(units::to_hpa(self.sigma()), 2),
            )
        })
    }
}

/// A note when the flow rule's thresholds are too large for the trace: its
/// peak inspiratory flow below twice `flow_on` (a small patient's — a
/// preterm's peak is ≈ 0.04 L/s — whose breaths the default 0.05 L/s misses).
fn small_flow(th: &Thresholds, peak: f64) -> Option<String> {
    (th.segment_on == SegmentOn::Flow && peak < 2.0 * th.flow_on).then(|| {
        let l = |x: f64| format!("{:.3}", units::L_PER_S.from_si(x));
        format!(
            "the trace's peak inspiratory flow ({} L/s) is below twice flow_on ({} L/s): a small patient's breaths are missed or cut; \
             set --threshold flow_on=… --threshold flow_off=… to about 10 % of that peak (docs/ventilation.md § Thresholds)",
            l(peak.max(0.0)),
            l(th.flow_on)
        )
    })
}

/// A gap in a recording: an interval longer than [`GAP_FACTOR`] times the
/// typical one (the median of the first [`GAP_TYPICAL_OF`] intervals). The
/// analysis bridges it (the trapezoid integrals run straight across it), so
/// the breaths around it are not what the patient did: said, not refused.
const GAP_FACTOR: f64 = 10.0;
const GAP_TYPICAL_OF: usize = 101;

#[derive(Default)]
struct Gaps {
    t_prev: Option<f64>,
    /// The first intervals with their end time, until the typical one is known.
    early: Vec<(f64, f64)>,
    typical: Option<f64>,
    count: u64,
    longest: (f64, f64),
}

impl Gaps {
    fn push(&mut self, t: f64) {
        if let Some(p) = self.t_prev.replace(t) {
            let dt = t - p;
            match self.typical {
                Some(typ) => self.check(dt, t, typ),
                None => {
                    self.early.push((dt, t));
                    if self.early.len() == GAP_TYPICAL_OF {
                        self.settle();
                    }
                }
            }
        }
    }
    fn settle(&mut self) {
        let mut f: Vec<f64> = self.early.iter().map(|(dt, _)| *dt).collect();
        f.sort_by(f64::total_cmp);
        let typ = f.get(f.len() / 2).copied().unwrap_or(0.0);
        self.typical = Some(typ);
        for (dt, t) in std::mem::take(&mut self.early) {
            self.check(dt, t, typ);
        }
    }
    fn check(&mut self, dt: f64, t: f64, typ: f64) {
        if dt > GAP_FACTOR * typ {
            self.count += 1;
            if dt > self.longest.0 {
                self.longest = (dt, t - dt);
            }
        }
    }
    fn note(&mut self) -> Option<String> {
        if self.typical.is_none() && !self.early.is_empty() {
            self.settle();
        }
        let typ = self.typical?;
        (self.count > 0).then(|| {
            format!(
                "the trace has {} gap(s) longer than {GAP_FACTOR} × its typical sample interval ({} ms); the longest is {} s at t = {} s. \
                 The analysis bridges a gap (straight across it): the breaths around one are not what was recorded",
                self.count,
                units::fmt_sig(1e3 * typ, 4),
                units::fmt_sig(self.longest.0, 4),
                units::fmt_sig(self.longest.1, 6)
            )
        })
    }
}

/// The printed summary table (clinical units; `n/a` where not computable).
pub fn table(s: &Summary) -> String {
    table_noted(s, false)
}

/// [`table`], saying the patient side is unreliable when p_mus looked noisy.
fn table_noted(s: &Summary, noisy_pmus: bool) -> String {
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
    t += &format!("mandatory breaths     {}\n", p(s.mandatory_breaths));
    t += &format!("premature cycles      {}\n", p(s.premature_cycles));
    t += &format!("delayed cycles        {}\n", p(s.delayed_cycles));
    t += &format!("reverse triggers      {}\n", p(s.reverse_triggers));
    t += &format!(
        "asynchrony index      {} %{}\n",
        s.asynchrony_index.map(|x| format!("{x:.1}")).unwrap_or_else(|| "n/a".into()),
        if s.has_p_mus { "" } else { " (double triggers only: the other types need p_mus)" }
    );
    if s.unresolved_cycling > 0 {
        t += &format!("unresolved cycling    {} breath(s) without a cycling delay (their effort's nadir came too late or not at all)\n", s.unresolved_cycling);
    }
    t += &format!(
        "computable            ventilator side: {}; patient side: {}; volume: {}; intrinsic PEEP: {}\n",
        if s.breaths > 0 { "yes" } else { "no breaths" },
        match (s.has_p_mus, noisy_pmus) {
            (false, _) => "no (no p_mus column)",
            (true, false) => "yes",
            (true, true) => "not reliable (p_mus looks noisy: see the note)",
        },
        if s.has_volume { "volume column" } else { "integrated flow" },
        if s.has_p_alv { "yes" } else { "no (no p_alv column)" },
    );
    t
}

/// The subcommand.
pub fn run(a: &AnalyzeArgs) -> Result<()> {
    let (s, notes, noisy_pmus) = analyze_file(a)?;
    if a.trace.extension().is_some_and(|e| e == "partial") {
        // a `testlung run` log left by a run that did not finish (killed,
        // crashed): its rows are complete, but it ends where the run ended
        out!(
            "note: {} is a PARTIAL log (the run did not finish); every row is complete, the last breath may be cut off",
            a.trace.display()
        );
    }
    outp!("{}", table_noted(&s, noisy_pmus));
    for n in implausible(&s).into_iter().chain(notes) {
        out!("note: {n}");
    }
    out!("wrote {} and {}", a.out.join("breaths.csv").display(), a.out.join("summary.json").display());
    if s.breaths == 0 {
        bail!(
            "no breath found in {} samples ({:.3} s) of {} (segmentation --segment {}): nothing to report; check the columns, their units and the thresholds",
            s.samples,
            s.duration,
            a.trace.display(),
            a.segment
        );
    }
    Ok(())
}

/// Plausibility limits of a human breath for [`implausible`]: mean Vt (m³)
/// and mean |PIP|, |PEEP| (Pa). Well beyond any patient (an adult's Vt is
/// < 2 L, a ventilator's pressure < 120 hPa), so a value past them is a
/// unit mistake, not physiology.
const PLAUSIBLE: (f64, f64) = (5e-3, 200e2);

/// Notes on results no patient produces — the usual cause is a wrong unit
/// (mL read as L, L/min as L/s): said, not refused, as the data are what they are.
fn implausible(s: &Summary) -> Vec<String> {
    let (vt, p) = PLAUSIBLE;
    let mut n = Vec::new();
    let over = |x: Option<f64>, lim: f64| x.is_some_and(|v| v.abs() > lim);
    if over(s.vt_insp_mean, vt) || over(s.vt_exp_mean, vt) {
        n.push(format!(
            "the mean Vt ({} L) is above {} L, more than any patient breathes: check the volume and flow units (--volume-unit, --flow-unit, the header's [unit])",
            units::fmt_edge(units::to_litre(s.vt_insp_mean.unwrap_or(0.0).abs().max(s.vt_exp_mean.unwrap_or(0.0).abs()))),
            units::fmt_edge(units::to_litre(vt))
        ));
    }
    if over(s.pip_mean, p) || over(s.peep_mean, p) {
        n.push(format!("a mean PIP or PEEP is beyond ±{} hPa: check the pressure unit (--pressure-unit)", units::fmt_edge(units::to_hpa(p))));
    }
    n
}
