//! The breath outputs of every command (`analyze`, `simulate`, `simulate
//! --ventilator`, `experiment`, `run`): `breaths.csv` (one row per breath,
//! units in the header: the core's [`testlung::ventilation::edge`]),
//! `summary.json`, the plots of [`crate::breath_plot`], the printed
//! per-breath table and its Markdown form for `report.md`.
//!
//! [`Recorder`] consumes samples one at a time (the core's streaming
//! [`Analyzer`]), so it works on a trace held in memory, a file read row by
//! row, or a trace streamed to disk as it is computed. Glue only.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use testlung::closed_loop::Sample;
use testlung::experiment::RunResult;
use testlung::files::{write_atomic, AtomicFile};
use testlung::params::FlowSource;
use testlung::ventilation::edge;
use testlung::ventilation::{AnalysisError, Analyzer, Breath, Summary, Thresholds, VentSample};

use crate::breath_plot::{Bars, Window};

/// The plotted window of a run, s from its first sample.
pub const WINDOW_SECONDS: f64 = 30.0;

/// Where every breath goes: the CSV rows and the plots' records.
struct Sink {
    w: AtomicFile,
    io_err: Option<std::io::Error>,
    window: Window,
    bars: Bars,
}

impl Sink {
    fn breath(&mut self, b: Breath) {
        self.window.breath(&b);
        self.bars.breath(&b);
        if self.io_err.is_none() {
            if let Err(e) = writeln!(self.w, "{}", edge::row(&b)) {
                self.io_err = Some(e);
            }
        }
    }
}

/// The analysis of one trace into `out/`: `push` every sample, then
/// [`Recorder::finish`] (or [`Recorder::abort`] after an error: no
/// `breaths.csv` is left behind).
pub struct Recorder {
    an: Analyzer,
    sink: Sink,
    out: PathBuf,
}

/// What a finished recording wrote.
pub struct Recorded {
    pub summary: Summary,
    pub files: Vec<PathBuf>,
}

impl Recorder {
    /// Start `out/breaths.csv` (as a partial file until [`Recorder::finish`]);
    /// `window_seconds` of samples are kept for the plot (0: no plots).
    pub fn new(out: &Path, th: Thresholds, window_seconds: f64) -> Result<Self> {
        if !(window_seconds >= 0.0 && window_seconds <= 3600.0) {
            bail!("the plotted window of {window_seconds} s is out of range: allowed 0 ≤ S ≤ 3600");
        }
        let an = Analyzer::new(th)?;
        std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
        let csv = out.join("breaths.csv");
        let mut w = AtomicFile::create(&csv).with_context(|| format!("cannot write {}", csv.display()))?;
        writeln!(w, "{}", edge::header()).with_context(|| format!("writing {}", csv.display()))?;
        let sink = Sink { w, io_err: None, window: Window::new(window_seconds), bars: Bars::default() };
        Ok(Self { an, sink, out: out.to_path_buf() })
    }

    /// The ventilator's phase at the next sample (the coupled run;
    /// `Analyzer::declare_phase`).
    #[inline]
    pub fn declare_phase(&mut self, inspiration: bool) {
        self.an.declare_phase(inspiration);
    }

    /// One sample (SI).
    #[inline]
    pub fn push(&mut self, s: &VentSample) -> Result<(), AnalysisError> {
        self.sink.window.sample(s);
        let sink = &mut self.sink;
        self.an.push(s, &mut |b| sink.breath(b))
    }

    /// The partial breaths.csv being written.
    pub fn temporary_path(&self) -> &Path {
        self.sink.w.temporary_path()
    }

    /// Drop the partial file (after an error of the caller or of `push`;
    /// dropping the recorder does the same).
    pub fn abort(self) {}

    /// Flush the analysis; write `breaths.csv`, `summary.json` and (with a
    /// window) the plots. Returns the summary and the files.
    pub fn finish(self) -> Result<Recorded> {
        let Self { an, mut sink, out } = self;
        let summary = an.finish(&mut |b| sink.breath(b));
        let Sink { w, io_err, window, bars } = sink;
        let csv = out.join("breaths.csv");
        if let Some(e) = io_err {
            bail!("writing {}: {e}", csv.display());
        }
        w.commit().with_context(|| format!("writing {}", csv.display()))?;
        let json = out.join("summary.json");
        let text = serde_json::to_string_pretty(&edge::summary_json(&summary))?;
        write_atomic(&json, text.as_bytes()).with_context(|| format!("writing {}", json.display()))?;
        let mut files = vec![csv, json];
        if window.seconds > 0.0 {
            files.extend(window.plot(&out)?);
            files.extend(bars.plot(&out)?);
        }
        Ok(Recorded { summary, files })
    }
}

/// Whether a run's samples carry a patient (p_mus, p_alv): not for a replay.
pub fn has_patient(p: &testlung::params::Params) -> bool {
    p.reference.source != FlowSource::Replay
}

/// The breath outputs of a run (`simulate`, `experiment`, `run`) from its
/// samples, one at a time: what `testlung analyze` writes for its trace.csv.
pub fn write_run<'a>(out: &Path, params: &testlung::params::Params, samples: impl IntoIterator<Item = &'a Sample>) -> Result<Recorded> {
    let patient = has_patient(params);
    let mut rec = Recorder::new(out, params.monitor.thresholds(), WINDOW_SECONDS)?;
    for s in samples {
        if let Err(e) = rec.push(&s.analysed(patient)) {
            rec.abort();
            return Err(anyhow!("breath analysis of the run: {e}"));
        }
    }
    rec.finish()
}

/// [`write_run`] for a finished [`RunResult`]: the files only.
pub fn write_result(out: &Path, r: &RunResult) -> Result<Vec<PathBuf>> {
    Ok(write_run(out, &r.params, &r.trace)?.files)
}

/// The summary of a run's breaths without writing anything (what
/// [`write_run`] wrote to summary.json, as the core's type).
pub fn summary_of(r: &RunResult) -> Result<Summary> {
    let patient = has_patient(&r.params);
    let mut an = Analyzer::new(r.params.monitor.thresholds())?;
    for s in &r.trace {
        an.push(&s.analysed(patient), &mut |_| {}).map_err(|e| anyhow!("breath analysis of the run: {e}"))?;
    }
    Ok(an.finish(&mut |_| {}))
}

/// The columns of the per-breath table: breaths.csv column, heading, decimals
/// (delays are shown in ms).
const TABLE: [(&str, &str, usize); 11] = [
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

/// The first `max_rows` rows of `breaths.csv` as table cells (heading row first).
fn table_cells(breaths_csv: &Path, max_rows: usize) -> Result<(Vec<Vec<String>>, usize)> {
    let text = std::fs::read_to_string(breaths_csv).with_context(|| format!("reading {}", breaths_csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(|h| h.split(" [").next().unwrap_or(h)).collect();
    let idx: Vec<Option<usize>> = TABLE.iter().map(|(c, _, _)| header.iter().position(|h| h == c)).collect();
    let mut rows = vec![TABLE.iter().map(|(_, h, _)| h.to_string()).collect::<Vec<_>>()];
    let mut total = 0;
    for line in lines {
        total += 1;
        if total > max_rows {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        rows.push(
            TABLE
                .iter()
                .zip(&idx)
                .map(|((name, _, prec), i)| {
                    let cell = i.and_then(|i| cells.get(i)).copied().unwrap_or("");
                    let ms = name.contains("delay");
                    match cell.parse::<f64>() {
                        Ok(x) if *name != "asynchrony" => format!("{:.*}", *prec, if ms { 1e3 * x } else { x }),
                        _ if cell.is_empty() => "–".into(),
                        _ => cell.to_string(),
                    }
                })
                .collect(),
        );
    }
    Ok((rows, total))
}

/// The per-breath table of `breaths.csv` for the terminal (first `max_rows` rows).
pub fn table(breaths_csv: &Path, max_rows: usize) -> Result<String> {
    let (rows, total) = table_cells(breaths_csv, max_rows)?;
    let mut t = String::new();
    for r in &rows {
        t += &r.iter().map(|c| format!("{c:>13}")).collect::<Vec<_>>().join(" ");
        t.push('\n');
    }
    if total > max_rows {
        t += &format!("… {} more breaths in {}\n", total - max_rows, breaths_csv.display());
    }
    Ok(t)
}

/// The section of `report.md`: the summary of the breath analysis
/// (`out/summary.json`) and the per-breath table (first `max_rows` breaths
/// of `out/breaths.csv`). Reads the files only, so it fits a run whose trace
/// was streamed to disk.
pub fn report_section(out: &Path, max_rows: usize) -> Result<String> {
    let path = out.join("summary.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let j: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
    let (rows, total) = table_cells(&out.join("breaths.csv"), max_rows)?;
    let v = |p: &str| match j.pointer(p) {
        Some(serde_json::Value::Number(n)) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            if x.fract() == 0.0 && x.abs() < 1e15 { format!("{x:.0}") } else { format!("{x:.4}") }
        }
        Some(serde_json::Value::Null) | None => "n/a".into(),
        Some(x) => x.to_string(),
    };
    let ms = |p: &str| match j.pointer(p).and_then(|x| x.as_f64()) {
        Some(x) => format!("{:.1}", 1e3 * x),
        None => "n/a".into(),
    };
    let mut s = String::from("\n## Breaths (ventilation analysis, docs/ventilation.md)\n\n| quantity | value |\n|---|---|\n");
    for (name, val) in [
        ("breaths", v("/breaths")),
        ("efforts (p_mus onsets)", v("/efforts")),
        ("mean Vt insp / exp (mL)", format!("{} / {}", v("/means/vt_insp_mL"), v("/means/vt_exp_mL"))),
        ("mean PIP / PEEP (hPa)", format!("{} / {}", v("/means/pip_hPa"), v("/means/peep_hPa"))),
        ("mean T_i (s) / rate (1/min)", format!("{} / {}", v("/means/t_i_s"), v("/means/rate_per_min"))),
        ("mean trigger delay (ms)", ms("/means/trigger_delay_pressure_s")),
        ("mean cycling delay (ms)", ms("/means/cycling_delay_s")),
        ("ineffective efforts", v("/asynchrony/ineffective_efforts")),
        ("double / auto triggers", format!("{} / {}", v("/asynchrony/double_triggers"), v("/asynchrony/auto_triggers"))),
        ("premature / delayed cycles", format!("{} / {}", v("/asynchrony/premature_cycles"), v("/asynchrony/delayed_cycles"))),
        ("reverse triggers", v("/asynchrony/reverse_triggers")),
        ("asynchrony index (%)", v("/asynchrony/index_percent")),
    ] {
        s += &format!("| {name} | {val} |\n");
    }
    s.push('\n');
    for (i, r) in rows.iter().enumerate() {
        s += &format!("| {} |\n", r.join(" | "));
        if i == 0 {
            s += &format!("|{}\n", "---|".repeat(r.len()));
        }
    }
    if total > max_rows {
        s += &format!("\n{} more breaths in `breaths.csv`.\n", total - max_rows);
    }
    s += "\nEvery breath: `breaths.csv`; plots: `breaths_window.svg` (the first 30 s with breath and trigger markers), `breaths_bars.svg` (Vt and trigger delay per breath).\n";
    Ok(s)
}
