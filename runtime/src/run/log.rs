//! Lossless-by-design logging of the real-time loop: the loop pushes one
//! fixed-size [`LogRecord`] per cycle into a lock-free single-producer /
//! single-consumer ring buffer (`rtrb`, no allocation, no locks, no system
//! call); a writer thread drains it into a CSV file. If the ring is ever
//! full the record is dropped and counted, never waited for.
//!
//! The file is written under a name unique to the run,
//! `<log>.<pid>-<ns>.partial` beside the target (created exclusively, so two
//! runs on one `--log` cannot mix), and renamed to the target only when the
//! run is over and the data synced, so a log under the final name is always
//! whole. Durability while running: the header is written and synced before
//! the first cycle; rows are handed to the kernel at least every
//! [`FLUSH_EVERY`] (so a crash or SIGKILL loses at most that much) and synced
//! to the disk every [`SYNC_EVERY`]; every row is written whole (formatted
//! first, then one write), so a `.partial` left by a crash holds only
//! complete rows. A write error is latched ([`Logger::failed`]): the loop
//! then stops safely, since nothing may run unlogged.
//!
//! Columns: `t [s]`, then every output of the core's variable table
//! ([`testlung::variables`]) in its clinical unit (`flow [L/s]`, `h [mm]`,
//! `u [%]`, …; `saturated` 0/1), then the runtime's own columns: cycle
//! index `k`, `enable`, `fresh`, bridge `status` flags, `missed_in_row`,
//! supervisor `state` (0 active, 1 safe stop), `stop_reason`,
//! `wake_latency [us]`, `compute [us]`, `frames` (received in the cycle)
//! and `echo_age` (the oldest of them, cycles; empty without a bridge). On real hardware the `*_true`
//! columns repeat the measured values (the truth is unknown there).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use testlung::closed_loop::Sample;
use testlung::variables::{self, Access, Causality};
use testlung::units;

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
    /// Status flags: the OR over every frame received in the cycle.
    pub status: u16,
    /// Missed frames in a row.
    pub missed_in_row: u32,
    /// Frames received in the cycle (each one checked by the supervisor).
    pub frames: u32,
    /// The largest echo age among them, cycles (UDP; None otherwise).
    pub echo_age: Option<u32>,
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
    /// The log: the target when complete, else the `.partial` kept.
    pub path: PathBuf,
    /// Complete rows in the file.
    pub rows: u64,
    pub dropped: u64,
    /// Why the log is incomplete (a write failed: disk full, I/O error);
    /// it is then left as the `.partial`, cut back to its last complete row.
    pub error: Option<String>,
}

/// Rows reach the kernel at least this often (a crash loses at most this).
pub const FLUSH_EVERY: Duration = Duration::from_millis(100);
/// Rows are synced to the disk at least this often.
pub const SYNC_EVERY: Duration = Duration::from_secs(1);
/// Bytes per log row assumed when checking the free space before a run
/// (a row of the default columns is ≈ 250–330 bytes).
pub const ROW_BYTES_BOUND: u64 = 400;

/// The producer side, owned by the real-time loop.
pub struct Logger {
    producer: rtrb::Producer<LogRecord>,
    dropped: u64,
    done: Arc<AtomicBool>,
    writer: Option<JoinHandle<(u64, Option<io::Error>)>>,
    /// Set by the writer thread when a write, flush or sync failed.
    failed: Arc<AtomicBool>,
    tmp: PathBuf,
    target: PathBuf,
}

/// The CSV header line (without newline).
pub fn header() -> String {
    let mut cols = vec!["t [s]".to_string()];
    for v in variables::VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
        match v.access {
            Access::Output { .. } => cols.push(format!("{} [{}]", v.name, v.unit_symbol())),
            Access::OutputBool { .. } | Access::OutputInt { .. } => cols.push(v.name.to_string()),
            _ => {}
        }
    }
    for c in ["k", "enable", "fresh", "status", "missed_in_row", "state", "stop_reason", "wake_latency [us]", "compute [us]", "frames", "echo_age"] {
        cols.push(c.to_string());
    }
    cols.join(",")
}

fn write_row(w: &mut impl Write, r: &LogRecord) -> io::Result<()> {
    let mut b = ryu::Buffer::new();
    w.write_all(units::full_precision(&mut b, r.sample.t).as_bytes())?;
    for v in variables::VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
        match v.access {
            Access::Output { .. } => {
                let x = v.output_real(&r.sample).unwrap_or(f64::NAN);
                w.write_all(b",")?;
                w.write_all(units::full_precision(&mut b, x).as_bytes())?;
            }
            Access::OutputBool { get, .. } => write!(w, ",{}", get(&r.sample) as u8)?,
            Access::OutputInt { get, .. } => write!(w, ",{}", get(&r.sample))?,
            _ => {}
        }
    }
    writeln!(
        w,
        ",{},{},{},{},{},{},{},{:.3},{:.3},{},{}",
        r.k,
        r.enable as u8,
        r.fresh as u8,
        r.status,
        r.missed_in_row,
        r.stop.is_some() as u8,
        r.stop.map(|s| s.code()).unwrap_or(""),
        r.wake_ns as f64 * 1e-3,
        r.compute_ns as f64 * 1e-3,
        r.frames,
        EchoAge(r.echo_age)
    )
}

/// An echo age for the log: the number, or empty when the backend has none.
struct EchoAge(Option<u32>);
impl std::fmt::Display for EchoAge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(a) => write!(f, "{a}"),
            None => Ok(()),
        }
    }
}

impl Logger {
    /// Check that a log of `rows` rows can be written to `target`: its
    /// directory exists and is writable (a probe file is created and removed)
    /// and holds at least `rows` × [`ROW_BYTES_BOUND`] bytes free; `target`
    /// is not a directory. The message names the path and the numbers.
    pub fn check_target(target: &Path, rows: u64) -> Result<(), String> {
        if target.is_dir() || target.file_name().is_none() {
            return Err(format!("--log {}: is a directory; give a file name, e.g. {}/run.csv", target.display(), target.display()));
        }
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let probe = unique_tmp(target, "probe");
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => return Err(format!("--log {}: cannot create a file in {}: {e}", target.display(), dir.display())),
        }
        let need = rows.saturating_mul(ROW_BYTES_BOUND);
        match free_bytes(&dir) {
            Some(free) if free < need => Err(format!(
                "--log {}: {} has {:.1} MB free, the planned {rows} rows need up to {:.1} MB; free space or shorten the run",
                target.display(),
                dir.display(),
                free as f64 / 1e6,
                need as f64 / 1e6
            )),
            _ => Ok(()),
        }
    }

    /// Create the run's unique temporary file beside `target`, write and
    /// sync the header, and start the writer thread with a ring of
    /// `capacity` records.
    pub fn create(target: &Path, capacity: usize) -> io::Result<Self> {
        let tmp = unique_tmp(target, "partial");
        let mut file = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let head = format!("{}\n", header());
        file.write_all(head.as_bytes())?;
        file.sync_all()?;
        sync_dir(&tmp);
        Self::start(file, head.len() as u64, tmp, target, capacity)
    }

    /// The writer thread over an open `sink` that already holds `written`
    /// bytes (the header).
    fn start<S: Sink>(sink: S, written: u64, tmp: PathBuf, target: &Path, capacity: usize) -> io::Result<Self> {
        let mut w = BufWriter::with_capacity(1 << 20, sink);
        let (producer, mut consumer) = rtrb::RingBuffer::<LogRecord>::new(capacity.max(16));
        let done = Arc::new(AtomicBool::new(false));
        let done_w = Arc::clone(&done);
        let failed = Arc::new(AtomicBool::new(false));
        let failed_w = Arc::clone(&failed);
        let writer = std::thread::Builder::new().name("testlung-log".into()).spawn(move || -> (u64, Option<io::Error>) {
            // Rows handed to the buffer, and how many of them (and their
            // bytes) are known to be in the file after the last good flush.
            let (mut rows, mut bytes) = (0u64, written);
            let (mut rows_ok, mut bytes_ok) = (0u64, written);
            let mut row = Vec::with_capacity(512);
            let mut last_flush = std::time::Instant::now();
            let mut last_sync = last_flush;
            let result = (|| -> io::Result<()> {
                loop {
                    let mut any = false;
                    while let Ok(r) = consumer.pop() {
                        row.clear();
                        write_row(&mut row, &r)?;
                        w.write_all(&row)?; // whole rows only
                        rows += 1;
                        bytes += row.len() as u64;
                        any = true;
                        if last_flush.elapsed() >= FLUSH_EVERY {
                            break;
                        }
                    }
                    if last_flush.elapsed() >= FLUSH_EVERY {
                        w.flush()?;
                        (rows_ok, bytes_ok) = (rows, bytes);
                        last_flush = std::time::Instant::now();
                        if last_sync.elapsed() >= SYNC_EVERY {
                            w.get_mut().sync()?;
                            last_sync = last_flush;
                        }
                    }
                    if !any {
                        if done_w.load(Ordering::Acquire) && consumer.is_empty() {
                            break;
                        }
                        std::thread::sleep(Duration::from_millis(2));
                    }
                }
                w.flush()?;
                (rows_ok, bytes_ok) = (rows, bytes);
                w.get_mut().sync()
            })();
            if let Err(e) = result {
                failed_w.store(true, Ordering::Release);
                // Discard what is buffered (no flush on drop) and cut the
                // file back to its last complete row, so even a failed log
                // holds only whole rows.
                let (mut sink, _unwritten) = w.into_parts();
                let _ = sink.truncate(bytes_ok);
                let _ = sink.sync();
                // Keep draining (and discarding) so the loop never sees a full ring
                // because of the failure; the loop stops on `failed()`.
                while !(done_w.load(Ordering::Acquire) && consumer.is_empty()) {
                    while consumer.pop().is_ok() {}
                    std::thread::sleep(Duration::from_millis(2));
                }
                return (rows_ok, Some(e));
            }
            (rows_ok, None)
        })?;
        Ok(Self { producer, dropped: 0, done, writer: Some(writer), failed, tmp, target: target.to_path_buf() })
    }

    /// Whether writing the log failed (the run must stop).
    #[inline]
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }

    /// The temporary file the rows go to until [`Logger::finish`].
    pub fn partial_path(&self) -> &Path {
        &self.tmp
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

    /// Drain, sync and rename the log to its final name. A log whose
    /// writing failed stays the `.partial` (only complete rows) and says why
    /// in [`LogSummary::error`]; the run's report is still due.
    pub fn finish(mut self) -> io::Result<LogSummary> {
        self.done.store(true, Ordering::Release);
        let (rows, error) = match self.writer.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => return Err(io::Error::other("the log writer thread panicked")),
            None => (0, None),
        };
        if let Some(e) = error {
            return Ok(LogSummary { path: self.tmp.clone(), rows, dropped: self.dropped, error: Some(e.to_string()) });
        }
        std::fs::rename(&self.tmp, &self.target)?;
        sync_dir(&self.target);
        Ok(LogSummary { path: self.target.clone(), rows, dropped: self.dropped, error: None })
    }
}

/// Where the writer thread puts the rows: a file, or a test's stand-in.
trait Sink: Write + Send + 'static {
    /// Make the written bytes durable (fdatasync for a file).
    fn sync(&mut self) -> io::Result<()>;
    /// Cut the data back to `len` bytes.
    fn truncate(&mut self, len: u64) -> io::Result<()>;
}

impl Sink for File {
    fn sync(&mut self) -> io::Result<()> {
        self.sync_data()
    }
    fn truncate(&mut self, len: u64) -> io::Result<()> {
        self.set_len(len)
    }
}

/// `<target>.<pid>-<ns>.<suffix>`: unique per process and call.
fn unique_tmp(target: &Path, suffix: &str) -> PathBuf {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let ns = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
    let mut name = target.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "log.csv".into());
    name.push(format!(".{}-{ns}-{}.{suffix}", std::process::id(), SEQ.fetch_add(1, Ordering::Relaxed)));
    target.with_file_name(name)
}

/// Sync the directory holding `path` (so a created or renamed entry is
/// durable); best effort.
fn sync_dir(path: &Path) {
    if let Some(d) = path.parent() {
        let d = if d.as_os_str().is_empty() { Path::new(".") } else { d };
        if let Ok(f) = File::open(d) {
            let _ = f.sync_all();
        }
    }
}

/// Free bytes for an unprivileged writer in directory `dir` (statvfs).
pub(crate) fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::zeroed();
    // SAFETY: `c` is a valid NUL-terminated path; `st` is writable storage
    // of the right type, read only after statvfs reported success.
    let r = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) };
    if r != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it initialised `st`.
    let st = unsafe { st.assume_init() };
    Some(st.f_bavail as u64 * st.f_frsize as u64)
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
        assert!(log.partial_path().exists());
        assert!(log.partial_path().to_string_lossy().ends_with(".partial"));
        let partial = log.partial_path().to_path_buf();
        // Push far more than the ring holds without giving the writer time.
        for k in 0..100_000u64 {
            let mut r = LogRecord { k, ..Default::default() };
            r.sample.t = k as f64 * 1e-3;
            log.push(&r);
        }
        let s = log.finish().unwrap();
        assert!(target.exists());
        assert!(!partial.exists());
        let text = std::fs::read_to_string(&target).unwrap();
        let lines = text.lines().count() as u64;
        assert_eq!(lines - 1, s.rows);
        assert_eq!(s.rows + s.dropped, 100_000);
        assert!(text.starts_with("t [s],flow [L/s],"), "{}", &text[..80]);
        assert!(header().contains("stop_reason"));
    }

    /// A file that fills up after `room` bytes (ENOSPC from then on, and
    /// a short write at the edge, as a full disk does).
    struct Full {
        data: Arc<std::sync::Mutex<Vec<u8>>>,
        room: usize,
    }
    impl Write for Full {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            let mut d = self.data.lock().unwrap();
            let free = self.room.saturating_sub(d.len());
            if free == 0 {
                return Err(io::Error::from_raw_os_error(libc::ENOSPC));
            }
            let n = free.min(b.len());
            d.extend_from_slice(&b[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    impl Sink for Full {
        fn sync(&mut self) -> io::Result<()> {
            Ok(())
        }
        fn truncate(&mut self, len: u64) -> io::Result<()> {
            self.data.lock().unwrap().truncate(len as usize);
            Ok(())
        }
    }

    /// Disk full in the middle of a run: the failure is latched for the
    /// loop, the summary says so and keeps the `.partial`, and the data is
    /// cut back to whole rows (the last write was cut mid-row).
    #[test]
    fn a_full_disk_is_latched_and_leaves_whole_rows() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("full.csv");
        let data = Arc::new(std::sync::Mutex::new(b"h\n".to_vec()));
        let sink = Full { data: Arc::clone(&data), room: 1_000_000 };
        let tmp = dir.path().join("full.csv.x.partial");
        let mut log = Logger::start(sink, 2, tmp.clone(), &target, 1 << 12).unwrap();
        let t0 = std::time::Instant::now();
        let mut k = 0u64;
        while !log.failed() {
            assert!(t0.elapsed().as_secs() < 20, "the failure was never reported");
            let mut r = LogRecord { k, ..Default::default() };
            r.sample.t = k as f64 * 1e-3;
            log.push(&r);
            k += 1;
            if k.is_multiple_of(100) {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        let s = log.finish().unwrap();
        assert_eq!(s.path, tmp, "an incomplete log keeps its temporary name");
        assert!(s.error.as_deref().is_some_and(|e| e.contains("No space left")), "{:?}", s.error);
        assert!(!target.exists());
        let text = String::from_utf8(data.lock().unwrap().clone()).unwrap();
        assert!(text.ends_with('\n'), "cut back to a row boundary");
        let n = header().split(',').count();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(rows.len() as u64, s.rows);
        assert!(s.rows > 10 && s.rows < k, "{} rows of {k}", s.rows);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.split(',').count(), n, "row {i} complete");
        }
    }
}
