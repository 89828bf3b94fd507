//! Lossless-by-design logging of the real-time loop: the loop pushes one
//! fixed-size [`LogRecord`] per cycle into a lock-free single-producer /
//! single-consumer ring buffer (`rtrb`, no allocation, no locks, no system
//! call); a writer thread drains it into a CSV file. If the ring is ever
//! full the record is dropped and counted, never waited for.
//!
//! The file is written as `<log>.partial` beside the target and renamed to
//! the target only when the run is complete and the data synced, so a log
//! under the final name is always whole.
//!
//! Columns: `t [s]`, then every output of the core's variable table
//! ([`testlung::variables`]) in its clinical unit (`flow [L/s]`, `h [mm]`,
//! `u [%]`, …; `saturated` 0/1), then the runtime's own columns: cycle
//! index `k`, `enable`, `fresh`, bridge `status` flags, `missed_in_row`,
//! supervisor `state` (0 active, 1 safe stop), `stop_reason`,
//! `wake_latency [us]` and `compute [us]`. On real hardware the `*_true`
//! columns repeat the measured values (the truth is unknown there).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use testlung::closed_loop::Sample;
use testlung::variables::{self, Access, Causality};

use super::supervisor::StopReason;

/// Everything logged for one cycle (plain, `Copy`, fixed size).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LogRecord {
    /// Cycle index.
    pub k: u64,
    /// The core's sample of the cycle (SI).
    pub sample: Sample,
    /// Enable line written.
    pub enable: bool,
    /// Whether the reading was new this cycle.
    pub fresh: bool,
    /// Status flags of the reading.
    pub status: u16,
    /// Missed frames in a row.
    pub missed_in_row: u32,
    /// The supervisor's latched stop, if any (state 1).
    pub stop: Option<StopReason>,
    /// Wake-up latency after the deadline, ns.
    pub wake_ns: i64,
    /// Compute time of the cycle (read → write), ns.
    pub compute_ns: u32,
}

/// Summary of a finished log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSummary {
    pub path: PathBuf,
    pub rows: u64,
    pub dropped: u64,
}

/// The producer side, owned by the real-time loop.
pub struct Logger {
    producer: rtrb::Producer<LogRecord>,
    dropped: u64,
    done: Arc<AtomicBool>,
    writer: Option<JoinHandle<io::Result<u64>>>,
    tmp: PathBuf,
    target: PathBuf,
}

/// The CSV header line (without newline).
pub fn header() -> String {
    let mut cols = vec!["t [s]".to_string()];
    for v in variables::VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
        match v.access {
            Access::Output { .. } => cols.push(format!("{} [{}]", v.name, v.unit_symbol())),
            Access::OutputBool { .. } => cols.push(v.name.to_string()),
            _ => {}
        }
    }
    for c in ["k", "enable", "fresh", "status", "missed_in_row", "state", "stop_reason", "wake_latency [us]", "compute [us]"] {
        cols.push(c.to_string());
    }
    cols.join(",")
}

fn write_row(w: &mut impl Write, r: &LogRecord) -> io::Result<()> {
    write!(w, "{}", r.sample.t)?;
    for v in variables::VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
        match v.access {
            Access::Output { .. } => {
                let x = v.output_real(&r.sample).unwrap_or(f64::NAN);
                write!(w, ",{x}")?;
            }
            Access::OutputBool { get, .. } => write!(w, ",{}", get(&r.sample) as u8)?,
            _ => {}
        }
    }
    writeln!(
        w,
        ",{},{},{},{},{},{},{},{:.3},{:.3}",
        r.k,
        r.enable as u8,
        r.fresh as u8,
        r.status,
        r.missed_in_row,
        r.stop.is_some() as u8,
        r.stop.map(|s| s.code()).unwrap_or(""),
        r.wake_ns as f64 * 1e-3,
        r.compute_ns as f64 * 1e-3
    )
}

impl Logger {
    /// Create `<target>.partial`, write the header and start the writer
    /// thread with a ring of `capacity` records.
    pub fn create(target: &Path, capacity: usize) -> io::Result<Self> {
        let mut name = target.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "log.csv".into());
        name.push(".partial");
        let tmp = target.with_file_name(name);
        let file = File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        writeln!(w, "{}", header())?;
        let (producer, mut consumer) = rtrb::RingBuffer::<LogRecord>::new(capacity.max(16));
        let done = Arc::new(AtomicBool::new(false));
        let done_w = Arc::clone(&done);
        let writer = std::thread::Builder::new().name("testlung-log".into()).spawn(move || -> io::Result<u64> {
            let mut rows = 0u64;
            loop {
                let mut any = false;
                while let Ok(r) = consumer.pop() {
                    write_row(&mut w, &r)?;
                    rows += 1;
                    any = true;
                }
                if !any {
                    if done_w.load(Ordering::Acquire) && consumer.is_empty() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
            }
            w.flush()?;
            let file = w.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            Ok(rows)
        })?;
        Ok(Self { producer, dropped: 0, done, writer: Some(writer), tmp, target: target.to_path_buf() })
    }

    /// Queue a record; counts it as dropped if the ring is full. Never blocks
    /// or allocates.
    #[inline]
    pub fn push(&mut self, r: &LogRecord) {
        if self.producer.push(*r).is_err() {
            self.dropped += 1;
        }
    }

    /// Records dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Drain, sync and rename the log to its final name.
    pub fn finish(mut self) -> io::Result<LogSummary> {
        self.done.store(true, Ordering::Release);
        let rows = match self.writer.take().map(|h| h.join()) {
            Some(Ok(r)) => r?,
            Some(Err(_)) => return Err(io::Error::other("the log writer thread panicked")),
            None => 0,
        };
        std::fs::rename(&self.tmp, &self.target)?;
        Ok(LogSummary { path: self.target.clone(), rows, dropped: self.dropped })
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        // Abandoned without finish(): stop the writer; the .partial file stays.
        self.done.store(true, Ordering::Release);
        if let Some(h) = self.writer.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_renames_and_counts_drops() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("run.csv");
        let mut log = Logger::create(&target, 16).unwrap();
        assert!(dir.path().join("run.csv.partial").exists());
        // Push far more than the ring holds without giving the writer time.
        for k in 0..100_000u64 {
            let mut r = LogRecord { k, ..Default::default() };
            r.sample.t = k as f64 * 1e-3;
            log.push(&r);
        }
        let s = log.finish().unwrap();
        assert!(target.exists());
        assert!(!dir.path().join("run.csv.partial").exists());
        let text = std::fs::read_to_string(&target).unwrap();
        let lines = text.lines().count() as u64;
        assert_eq!(lines - 1, s.rows);
        assert_eq!(s.rows + s.dropped, 100_000);
        assert!(text.starts_with("t [s],flow [L/s],"), "{}", &text[..80]);
        assert!(header().contains("stop_reason"));
    }
}
