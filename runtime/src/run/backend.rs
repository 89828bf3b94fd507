//! The hardware interface of the runtime loop: one small trait in the spirit
//! of ros2_control's hardware component (lifecycle configure → activate →
//! read/write cycles → deactivate) and embedded-hal (small fallible calls,
//! every error reports a [`ErrorKind`]).
//!
//! Units: sensors are the core's [`Sensors`] (SI, unit-suffixed fields
//! `p_aw_pa`, `p_bel_pa`, `flow_m3ps`, `h_m`); the command is a duty in
//! [-1, 1] (positive pushes the plate up) plus an enable line.
//!
//! Real-time contract: [`Backend::read`] and [`Backend::write`] are called
//! once per cycle from the real-time thread. They must not allocate and must
//! not block beyond their own bounded I/O (a non-blocking socket, a sysfs
//! write). Errors raised there carry only `&'static str` context.

use std::borrow::Cow;
use std::fmt;

pub use testlung::plant::Sensors;

/// Status flags of a reading (bit set). Bits 0…7 mirror the UDP protocol's
/// status byte (see `docs/udp-protocol.md`); the runtime adds none of its own.
pub mod status {
    /// The bridge reports its PWM output enabled.
    pub const ENABLED: u16 = 1 << 0;
    /// The bridge's watchdog fired since the last frame (no command in time).
    pub const WATCHDOG: u16 = 1 << 1;
    /// The bridge's own sensor read failed; values are the last good ones.
    pub const SENSOR_FAULT: u16 = 1 << 2;
    /// The bridge saturated the duty to its own limit.
    pub const SATURATED: u16 = 1 << 3;
    /// The bridge is in its safe state (PWM 0, enable off) after a safe-stop command.
    pub const SAFE: u16 = 1 << 4;
}

/// One cycle's sensor reading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reading {
    /// The sensor values, SI.
    pub sensors: Sensors,
    /// Whether these values are new this cycle. `false` means the backend
    /// had nothing new (e.g. a lost UDP frame) and repeats the last values.
    pub fresh: bool,
    /// Status flags ([`status`]).
    pub status: u16,
    /// Frames missed in a row up to and including this cycle (0 when fresh).
    pub missed_in_row: u32,
    /// How many cycles late this frame is (UDP: the host's newest command
    /// sequence number minus the frame's `echo_seq`; 0 = the answer to the
    /// last command). None for backends that read their sensors directly.
    pub echo_age: Option<u32>,
    /// Whether the command this frame answers had the enable on (UDP: looked
    /// up by `echo_seq`), to hold against the bridge's ENABLED bit. None when
    /// unknown or for backends without a bridge.
    pub echo_enable: Option<bool>,
}

/// One cycle's actuator command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PwmCommand {
    /// Duty in [-1, 1]; the sign selects the H-bridge direction.
    pub duty: f64,
    /// Enable line of the H-bridge / the bridge's output stage.
    pub enable: bool,
}

impl PwmCommand {
    /// PWM 0, enable off.
    pub const SAFE: PwmCommand = PwmCommand { duty: 0.0, enable: false };
}

/// What kind of failure a backend reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad or missing configuration (paths, addresses, calibration).
    Config,
    /// An operating-system I/O call failed.
    Io,
    /// The device or bridge did not answer in time.
    Timeout,
    /// A frame or a transaction was malformed (CRC, length, version).
    Protocol,
    /// A sensor reported an error or an impossible value.
    Sensor,
    /// Called in the wrong lifecycle state.
    State,
}

impl ErrorKind {
    pub fn name(self) -> &'static str {
        match self {
            ErrorKind::Config => "config",
            ErrorKind::Io => "io",
            ErrorKind::Timeout => "timeout",
            ErrorKind::Protocol => "protocol",
            ErrorKind::Sensor => "sensor",
            ErrorKind::State => "state",
        }
    }
}

/// A backend error: a kind, a message and, for I/O, the OS error code.
/// Errors from `read`/`write` use a static message so they do not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendError {
    pub kind: ErrorKind,
    pub message: Cow<'static, str>,
    pub os_error: Option<i32>,
}

impl BackendError {
    /// An error with a static message (allocation-free).
    pub const fn new(kind: ErrorKind, message: &'static str) -> Self {
        Self { kind, message: Cow::Borrowed(message), os_error: None }
    }
    /// An error with a formatted message (for configure/activate only).
    pub fn owned(kind: ErrorKind, message: String) -> Self {
        Self { kind, message: Cow::Owned(message), os_error: None }
    }
    /// An I/O error with a static context (allocation-free).
    pub fn io(context: &'static str, e: &std::io::Error) -> Self {
        Self { kind: ErrorKind::Io, message: Cow::Borrowed(context), os_error: e.raw_os_error() }
    }
}

impl fmt::Display for BackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} error: {}", self.kind.name(), self.message)?;
        if let Some(code) = self.os_error {
            write!(f, " ({})", std::io::Error::from_raw_os_error(code))?;
        }
        Ok(())
    }
}

impl std::error::Error for BackendError {}

/// Counters a backend keeps (reported after the run).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BackendStats {
    /// Valid frames/readings received.
    pub frames_ok: u64,
    /// Cycles without a new reading.
    pub frames_missed: u64,
    /// Frames dropped: from an unexpected source address.
    pub dropped_source: u64,
    /// Frames dropped: bad CRC.
    pub dropped_crc: u64,
    /// Frames dropped: stale or repeated sequence number.
    pub dropped_stale: u64,
    /// Frames dropped: wrong length, magic, version or type.
    pub dropped_malformed: u64,
    /// Frames dropped: bad message authentication code (protocol v2).
    pub dropped_auth: u64,
    /// Frames dropped: a sequence number that jumps beyond what the bridge
    /// can have sent, or an `echo_seq` of a command never sent.
    pub dropped_window: u64,
    /// Commands sent.
    pub commands_sent: u64,
}

/// The virtual rig's true state, when the backend knows it (sim only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// True plate height, m.
    pub h_m: f64,
    /// True flow into the test lung, m³/s.
    pub flow_m3ps: f64,
    /// True airway pressure, Pa.
    pub p_aw_pa: f64,
}

/// A test-lung hardware backend.
///
/// Lifecycle: `configure` (open devices, check paths; may allocate and
/// block) → `activate` (outputs still safe, first reading available) → per
/// cycle `read` then `write` → `safe_stop` (PWM 0, enable off; must work in
/// any state and be idempotent) → `deactivate` (release devices).
pub trait Backend {
    /// Short name for messages (`sim`, `udp`, `linux`).
    fn name(&self) -> &'static str;
    /// Prepare for a run with control step `ts_s` (s).
    fn configure(&mut self, ts_s: f64) -> Result<(), BackendError>;
    /// Bring the hardware to the active state with safe outputs.
    fn activate(&mut self) -> Result<(), BackendError>;
    /// This cycle's sensors. `t_s` is the cycle's nominal time. A backend
    /// that can receive several frames per cycle returns the newest here.
    fn read(&mut self, t_s: f64) -> Result<Reading, BackendError>;
    /// [`Backend::read`], handing every frame received this cycle *before*
    /// the newest to `earlier`, oldest first, so the supervisor checks each
    /// one (a fault frame followed at once by a normal one must not pass);
    /// the newest is returned. The loop calls this one. Default: `read`
    /// (backends that read their sensors once per cycle have no earlier frames).
    fn read_each(&mut self, t_s: f64, earlier: &mut dyn FnMut(&Reading)) -> Result<Reading, BackendError> {
        let _ = earlier;
        self.read(t_s)
    }
    /// Apply this cycle's command.
    fn write(&mut self, cmd: &PwmCommand) -> Result<(), BackendError>;
    /// PWM 0 and enable off, now.
    fn safe_stop(&mut self) -> Result<(), BackendError>;
    /// Release the hardware (after `safe_stop`).
    fn deactivate(&mut self) -> Result<(), BackendError>;
    /// Counters so far.
    fn stats(&self) -> BackendStats {
        BackendStats::default()
    }
    /// The true state of a simulated rig (None for real hardware).
    fn truth(&self) -> Option<Truth> {
        None
    }
    /// A simulated rig that has been holding its plate at rest before the
    /// run: called once, after the first `read` and before the first
    /// `write`; makes the actuator hold the plate under this cycle's airway
    /// pressure and returns that duty, which the controller takes over from
    /// (bumpless start, `ControlStep::start_from`). None (the default): real
    /// hardware, whose coil is off before the run.
    fn hold_at_rest(&mut self) -> Option<f64> {
        None
    }
}
