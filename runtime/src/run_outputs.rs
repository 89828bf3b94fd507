//! The files of a simulated run written as the run goes, in constant
//! memory (docs/design.md §7): the samples go one at a time into
//! `trace.csv` (buffered, to a temporary file that is synced and renamed at
//! the end; every `sim.trace_every`-th step), the per-breath rows of
//! `metrics.json` (to a scratch file, spliced in at the end) and the plots'
//! accumulators ([`crate::run_plots`]) and the breath analysis
//! ([`crate::breaths::Recorder`]: breaths.csv, summary.json and the breath
//! plots, what `testlung analyze` writes for the same trace). Before the run, the trace's size is
//! checked against the free disk space, and a trace that cannot fit is
//! refused with the largest `sim.duration` and the smallest
//! `sim.trace_every` that fit.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use testlung::closed_loop::{ClosedLoop, Sample};
use testlung::experiment::{self, RunSummary, TraceWriter};
use testlung::files::AtomicFile;
use testlung::metrics::BreathMetrics;
use testlung::params::Params;
use testlung::units;

use testlung::ventilation::Summary;

use crate::breaths::{self, Recorder};
use crate::run_plots::RunPlots;

/// Room kept free beside the trace for metrics.json and the plots, bytes.
const RESERVE: u64 = 64 << 20;

/// The outputs of one run, fed sample by sample.
pub struct RunOutputs {
    out: PathBuf,
    trace: Option<TraceWriter<AtomicFile>>,
    breaths: ScratchBreaths,
    plots: RunPlots,
    recorder: Recorder,
    patient: bool,
    /// Why the breath analysis stopped (a sample it refuses, e.g. a
    /// non-finite flow of a diverged run): the other outputs go on, and
    /// breaths.csv holds the breaths before it.
    breaths_stopped: Option<String>,
}

/// What [`RunOutputs::finish`] wrote.
pub struct Written {
    pub files: Vec<PathBuf>,
    /// The summary of the breath analysis (summary.json).
    pub breaths: Summary,
}

impl RunOutputs {
    /// Open the outputs of the run `params` describe in `out` (created): `n`
    /// samples from time `t0`.
    pub fn create(out: &Path, params: &Params, t0: f64, n: u64) -> Result<Self> {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create output directory {}", out.display()))?;
        let trace = match params.sim.trace_every {
            0 => None,
            every => {
                let path = out.join("trace.csv");
                let f = AtomicFile::create(&path).with_context(|| format!("writing {}", path.display()))?;
                Some(TraceWriter::new(f, every).with_context(|| format!("writing {}", path.display()))?)
            }
        };
        Ok(Self {
            out: out.to_path_buf(),
            trace,
            breaths: ScratchBreaths::create(&out.join("metrics.json"))?,
            plots: RunPlots::new(params, t0, n, params.sim.ts),
            recorder: Recorder::new(out, params.monitor.thresholds(), breaths::WINDOW_SECONDS)?,
            patient: breaths::has_patient(params),
            breaths_stopped: None,
        })
    }

    /// The coupled ventilator's phase at the next sample, for the breath
    /// analysis' `monitor.breath_segment = "phase"`.
    #[inline]
    pub fn declare_phase(&mut self, inspiration: bool) {
        self.recorder.declare_phase(inspiration);
    }

    /// The next sample and the breath it completed.
    #[inline]
    pub fn push(&mut self, s: &Sample, b: Option<&BreathMetrics>) -> std::io::Result<()> {
        if let Some(t) = &mut self.trace {
            t.push(s)?;
        }
        if let Some(b) = b {
            self.breaths.push(b)?;
        }
        self.plots.push(s, b);
        if self.breaths_stopped.is_none() {
            if let Err(e) = self.recorder.push(&s.analysed(self.patient)) {
                self.breaths_stopped = Some(e.to_string());
            }
        }
        Ok(())
    }

    /// The temporary files being written (removed on an interrupt).
    pub fn temporary_paths(&self) -> Vec<PathBuf> {
        let mut v = vec![self.breaths.path.clone(), self.recorder.temporary_path().to_path_buf()];
        v.extend(self.trace.as_ref().map(|t| t.get_ref().temporary_path().to_path_buf()));
        v
    }

    /// Rows written to trace.csv so far.
    pub fn trace_rows(&self) -> u64 {
        self.trace.as_ref().map(|t| t.rows()).unwrap_or(0)
    }

    /// Drop the partial files after an error (the scratch file of
    /// metrics.json and the partial trace remove themselves).
    pub fn abort(self) {
        self.recorder.abort();
    }

    /// Commit trace.csv, write metrics.json (with the per-breath rows), the
    /// plots and the breath analysis; returns the files written.
    pub fn finish(self, summary: &RunSummary) -> Result<Written> {
        let mut files = Vec::new();
        if let Some(t) = self.trace {
            let f = t.into_inner();
            let path = f.path().to_path_buf();
            f.commit().with_context(|| format!("writing {}", path.display()))?;
            files.push(path);
        }
        let metrics = self.out.join("metrics.json");
        self.breaths.write_metrics(&metrics, summary).with_context(|| format!("writing {}", metrics.display()))?;
        files.push(metrics);
        files.extend(self.plots.draw(&self.out)?);
        let rec = self.recorder.finish()?;
        if let Some(why) = &self.breaths_stopped {
            out!("note: the breath analysis stopped at a sample it cannot use ({why}); breaths.csv has the breaths before it");
        }
        files.extend(rec.files);
        Ok(Written { files, breaths: rec.summary })
    }
}

/// The per-breath rows of metrics.json as they come, in a scratch file
/// beside it (removed when done or dropped).
struct ScratchBreaths {
    path: PathBuf,
    file: BufWriter<File>,
    count: u64,
}

impl ScratchBreaths {
    fn create(metrics: &Path) -> Result<Self> {
        let name = metrics.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let path = metrics.with_file_name(format!(".{name}.breaths{}", std::process::id()));
        let f = File::create(&path).with_context(|| format!("writing {}", path.display()))?;
        Ok(Self { path, file: BufWriter::new(f), count: 0 })
    }

    fn push(&mut self, b: &BreathMetrics) -> std::io::Result<()> {
        if self.count > 0 {
            self.file.write_all(b",\n")?;
        }
        self.file.write_all(indented(&b.to_json(), 4).as_bytes())?;
        self.count += 1;
        Ok(())
    }

    /// metrics.json exactly as `serde_json::to_string_pretty(&metrics.to_json())`
    /// with every breath in `per_breath`, written atomically.
    fn write_metrics(mut self, path: &Path, summary: &RunSummary) -> Result<()> {
        self.file.flush()?;
        let mut m = summary.metrics.clone();
        m.breaths.clear(); // they are in the scratch file
        let full = serde_json::to_string_pretty(&m.to_json())?;
        const EMPTY: &str = "\"per_breath\": []";
        let at = full.find(EMPTY).context("metrics.json without per_breath")?;
        let mut f = AtomicFile::create(path)?;
        f.write_all(full[..at].as_bytes())?;
        if self.count == 0 {
            f.write_all(EMPTY.as_bytes())?;
        } else {
            f.write_all(b"\"per_breath\": [\n")?;
            std::io::copy(&mut File::open(&self.path)?, &mut f)?;
            f.write_all(b"\n  ]")?;
        }
        f.write_all(full[at + EMPTY.len()..].as_bytes())?;
        f.commit()?;
        Ok(())
    }
}

impl Drop for ScratchBreaths {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// `v` pretty-printed with every line indented by `by` spaces.
fn indented(v: &serde_json::Value, by: usize) -> String {
    let text = serde_json::to_string_pretty(v).unwrap_or_default();
    let pad = " ".repeat(by);
    text.lines().map(|l| format!("{pad}{l}")).collect::<Vec<_>>().join("\n")
}

/// Bytes trace.csv of the run `params` describe will take, estimated from
/// the rows of the loop's first steps (a copy is run; at most 2000 steps),
/// and the rows it will have.
pub fn trace_estimate(params: &Params, cl: &ClosedLoop, n: u64) -> (u64, u64) {
    let every = params.sim.trace_every;
    if every == 0 {
        return (0, 0);
    }
    let rows = n.div_ceil(every);
    let probe = n.min(2000);
    let mut line = String::new();
    let mut bytes = 0u64;
    let done: Result<(), std::convert::Infallible> = cl.clone().run_each(params.sim.p_aw, probe, &mut |_, _| {}, |s| {
        line.clear();
        experiment::trace_row(&mut line, &s);
        bytes += line.len() as u64;
        Ok(())
    });
    let Ok(()) = done;
    let per_row = bytes as f64 / probe.max(1) as f64;
    // 5 % for longer numbers later in the run
    let total = experiment::trace_header().len() as f64 + rows as f64 * per_row * 1.05;
    (total.min(u64::MAX as f64) as u64, rows)
}

/// Refuse a run whose trace.csv cannot fit into the free space of `out`:
/// the message names the largest `sim.duration` and the smallest
/// `sim.trace_every` that fit.
pub fn check_trace_fits(out: &Path, params: &Params, cl: &ClosedLoop) -> Result<()> {
    let n = (params.sim.duration / params.sim.ts).round() as u64;
    let (bytes, rows) = trace_estimate(params, cl, n);
    let Some(free) = crate::run::log::free_bytes(out) else { return Ok(()) };
    // metrics.json's per-breath rows, held twice at the end (scratch file and
    // metrics.json): ≈ 420 B per breath, breaths of the lung model's period
    // (or one per 2 s)
    let breath_s = match experiment::metrics_setup(params).breaths {
        testlung::metrics::Breaths::Period(k) if k > 0 => k as f64 * params.sim.ts,
        _ => 2.0,
    };
    let breath_bytes = (2.0 * 420.0 * params.sim.duration / breath_s) as u64;
    check_fits(bytes, rows, free.saturating_sub(breath_bytes), params, &out.display().to_string())
}

/// [`check_trace_fits`] for a trace of `bytes` in `rows` rows and `free` bytes free.
pub fn check_fits(bytes: u64, rows: u64, free: u64, params: &Params, dir: &str) -> Result<()> {
    let room = free.saturating_sub(RESERVE);
    if bytes <= room {
        return Ok(());
    }
    let every = params.sim.trace_every.max(1);
    let per_row = bytes as f64 / rows.max(1) as f64;
    let fit_rows = (room as f64 / per_row).floor();
    let fit_duration = fit_rows * every as f64 * params.sim.ts;
    let min_every = (bytes as f64 / room.max(1) as f64 * every as f64).ceil();
    bail!(
        "trace.csv would have {rows} rows, about {}, but {} has {} free: the largest sim.duration that fits is {} s (at sim.ts = {} s, sim.trace_every = {every}); \
         or keep every N-th step with sim.trace_every = {} or more (0 = no trace.csv); the metrics and plots use every step either way",
        bytes_text(bytes),
        dir,
        bytes_text(free),
        units::fmt_edge(shorten_down(fit_duration)),
        units::fmt_edge(params.sim.ts),
        units::fmt_edge(min_every.max(1.0))
    )
}

/// `x` rounded down to 3 significant digits.
fn shorten_down(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return x.max(0.0);
    }
    let e = 10f64.powi(x.log10().floor() as i32 - 2);
    (x / e).floor() * e
}

/// A byte count as kB/MB/GB/TB, 3 significant digits.
pub fn bytes_text(b: u64) -> String {
    let b = b as f64;
    let (v, u) = match b {
        x if x >= 1e12 => (x / 1e12, "TB"),
        x if x >= 1e9 => (x / 1e9, "GB"),
        x if x >= 1e6 => (x / 1e6, "MB"),
        x => (x / 1e3, "kB"),
    };
    format!("{v:.3} {u}").replace(".000 ", " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_that_does_not_fit_names_the_duration_and_the_decimation_that_do() {
        let mut p = Params::default();
        p.sim.duration = 1e7;
        // 1e10 rows of 300 B = 3 TB into 10 GB (+ the reserve)
        let (rows, bytes) = (10_000_000_000u64, 3_000_000_000_000u64);
        let e = check_fits(bytes, rows, 10_000_000_000 + RESERVE, &p, "out").unwrap_err().to_string();
        // 10 GB / 300 B = 3.33e7 rows = 33 333 s at 1 ms
        assert!(e.contains("largest sim.duration that fits is 33300 s"), "{e}");
        // 3 TB / 10 GB = 300
        assert!(e.contains("sim.trace_every = 300 or more"), "{e}");
        assert!(e.contains("about 3 TB") && e.contains("10.067 GB free"), "{e}"); // 10 GB + the 64 MiB reserve
        assert!(check_fits(bytes, rows, bytes + RESERVE, &p, "out").is_ok());
        // with every 300th step it fits (300 times fewer rows)
        p.sim.trace_every = 300;
        assert!(check_fits(bytes / 300, rows / 300, 10_000_000_000 + RESERVE, &p, "out").is_ok());
    }

    #[test]
    fn indentation_matches_the_pretty_printer() {
        let v = serde_json::json!({"a": [{"x": 1, "y": [1, 2]}, {"x": 2, "y": []}]});
        let inner: Vec<String> = v["a"].as_array().unwrap().iter().map(|e| indented(e, 4)).collect();
        let ours = format!("{{\n  \"a\": [\n{}\n  ]\n}}", inner.join(",\n"));
        assert_eq!(ours, serde_json::to_string_pretty(&v).unwrap());
    }

    /// A sample the breath analysis refuses (a non-finite flow of a
    /// diverged run) does not cost the run its outputs: trace.csv,
    /// metrics.json and breaths.csv are still written, the breaths up to
    /// the bad sample kept.
    #[test]
    fn a_refused_sample_stops_the_breath_analysis_not_the_outputs() {
        let d = tempfile::tempdir().unwrap();
        let p = Params::default();
        let mut cl = ClosedLoop::from_params(&p).unwrap();
        let n = 10_000u64;
        let mut o = RunOutputs::create(d.path(), &p, 0.0, n).unwrap();
        let mut acc = testlung::metrics::Accumulator::new(&experiment::metrics_setup(&p), 0.0, false);
        for k in 0..n {
            let mut s = cl.step(p.sim.p_aw);
            if k == 9_000 {
                s.meas.flow_m3ps = f64::NAN;
            }
            let b = acc.push(&s);
            o.push(&s, b.as_ref()).unwrap();
        }
        let summary = RunSummary { params: p.clone(), metrics: acc.finish(), events: Vec::new() };
        let w = o.finish(&summary).unwrap();
        for f in ["trace.csv", "metrics.json", "breaths.csv"] {
            assert!(w.files.contains(&d.path().join(f)), "{f} in {:?}", w.files);
        }
        // 9 s of 4 s breaths: the first breath is final once the second starts
        assert!(w.breaths.breaths >= 1, "{:?}", w.breaths);
        let rows = std::fs::read_to_string(d.path().join("breaths.csv")).unwrap().lines().count() - 1;
        assert_eq!(rows as u64, w.breaths.breaths);
    }
}
