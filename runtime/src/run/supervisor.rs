//! The safety supervisor: checks every reading and every command of the
//! loop and decides a safe stop (PWM 0, enable off) in the same cycle.
//!
//! Checks, in this order, on every frame received (the loop hands each one,
//! not only the newest of a cycle, see `Backend::read_each`):
//! 1. missed bridge frames: more than `max_missed_in_row` cycles in a row
//!    without a new reading;
//! 2. the bridge's status: SENSOR_FAULT, WATCHDOG or SAFE set, or ENABLED not
//!    what the answered command asked for (the bridge is not doing what the
//!    host believes);
//! 3. stale data: a frame answering a command more than `max_echo_age`
//!    cycles old;
//! 4. any sensor not finite (NaN, ±∞);
//! 5. any sensor outside its range (pressures, flow, height within the stroke);
//! 6. the plate height outside the working range (2 … 31 mm by default);
//! 7. a sensor frozen: bit-identical on `frozen_cycles` fresh readings in a row.
//!
//! The defaults of 3 and 7 follow from what the plate can do in that time
//! ([`blind_time`]).
//!
//! and on the command: a non-finite duty demand (controller fault) or a
//! written duty beyond the PWM limit. The first violation wins and is
//! latched; a stop never clears itself. SI units throughout.
//!
//! Signals: [`StopFlag`] installs SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1,
//! SIGUSR2 and SIGPIPE handlers. The first signal
//! sets a flag the loop polls every cycle (→ safe stop, log flushed, exit 0);
//! a second signal writes 0 to the registered emergency files (the Linux
//! backend's duty and enable files, with async-signal-safe `write(2)`) and
//! ends the process at once with status 130.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;

use super::backend::{status, ErrorKind, Reading, Sensors};
use testlung::params::{PlantParams, RigParams};

/// A sensor channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    PAw,
    PBel,
    Flow,
    H,
}

impl Channel {
    pub const ALL: [Channel; 4] = [Channel::PAw, Channel::PBel, Channel::Flow, Channel::H];
    pub fn name(self) -> &'static str {
        match self {
            Channel::PAw => "p_aw",
            Channel::PBel => "p_bel",
            Channel::Flow => "flow",
            Channel::H => "h",
        }
    }
    #[inline]
    pub fn of(self, s: &Sensors) -> f64 {
        match self {
            Channel::PAw => s.p_aw_pa,
            Channel::PBel => s.p_bel_pa,
            Channel::Flow => s.flow_m3ps,
            Channel::H => s.h_m,
        }
    }
    pub fn parse(s: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// Why the loop stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The requested duration elapsed.
    Completed,
    /// SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1 or SIGUSR2.
    Signal,
    /// Height below the working range.
    HeightLow,
    /// Height above the working range.
    HeightHigh,
    /// A sensor value is NaN or infinite.
    NotFinite(Channel),
    /// A sensor value is outside its range.
    OutOfRange(Channel),
    /// A sensor repeated the identical value for too many cycles.
    Frozen(Channel),
    /// Too many cycles in a row without a new reading.
    MissedFrames,
    /// The controller's duty demand is not finite.
    ControllerFault,
    /// The written duty is beyond the PWM limit.
    DutyLimit,
    /// The arming phase did not bring the plate into its working range in time.
    ArmingTimeout,
    /// The backend's read failed.
    ReadError(ErrorKind),
    /// The backend's write failed.
    WriteError(ErrorKind),
    /// A cycle woke later after its deadline than the deadline monitor
    /// allows (see `rt::Deadlines`).
    DeadlineLate,
    /// Too many cycles in a row ended after the next deadline.
    DeadlineOverruns,
    /// The log could not be written (disk full, I/O error): nothing unlogged runs.
    LogWrite,
    /// The run's duration ended while the plate was still being armed: the
    /// experiment itself never ran.
    EndedDuringArming,
    /// The bridge reports a sensor fault (status SENSOR_FAULT).
    BridgeSensorFault,
    /// The bridge's watchdog fired while the host was commanding (status
    /// WATCHDOG): it went without commands long enough to switch its output off.
    BridgeWatchdog,
    /// The bridge is in its safe state while the host commands (status SAFE):
    /// an emergency stop on the bridge, or a SAFE_STOP from elsewhere.
    BridgeSafe,
    /// The bridge's ENABLED bit differs from the enable of the command it
    /// answers: its output stage is not doing what the host commanded.
    EnableMismatch,
    /// A frame answers a command older than `max_echo_age` cycles.
    StaleData,
}

impl StopReason {
    /// Whether this is a fault (as opposed to a normal end or a signal).
    pub fn is_fault(self) -> bool {
        !matches!(self, StopReason::Completed | StopReason::Signal)
    }
    /// A stable, allocation-free code for the log's `stop_reason` column.
    pub fn code(self) -> &'static str {
        use Channel::*;
        match self {
            StopReason::Completed => "completed",
            StopReason::Signal => "signal",
            StopReason::HeightLow => "height_low",
            StopReason::HeightHigh => "height_high",
            StopReason::NotFinite(PAw) => "nan_p_aw",
            StopReason::NotFinite(PBel) => "nan_p_bel",
            StopReason::NotFinite(Flow) => "nan_flow",
            StopReason::NotFinite(H) => "nan_h",
            StopReason::OutOfRange(PAw) => "range_p_aw",
            StopReason::OutOfRange(PBel) => "range_p_bel",
            StopReason::OutOfRange(Flow) => "range_flow",
            StopReason::OutOfRange(H) => "range_h",
            StopReason::Frozen(PAw) => "frozen_p_aw",
            StopReason::Frozen(PBel) => "frozen_p_bel",
            StopReason::Frozen(Flow) => "frozen_flow",
            StopReason::Frozen(H) => "frozen_h",
            StopReason::MissedFrames => "missed_frames",
            StopReason::ControllerFault => "controller_fault",
            StopReason::DutyLimit => "duty_limit",
            StopReason::ArmingTimeout => "arming_timeout",
            StopReason::ReadError(_) => "read_error",
            StopReason::WriteError(_) => "write_error",
            StopReason::DeadlineLate => "deadline_late",
            StopReason::DeadlineOverruns => "deadline_overruns",
            StopReason::LogWrite => "log_write",
            StopReason::EndedDuringArming => "ended_during_arming",
            StopReason::BridgeSensorFault => "bridge_sensor_fault",
            StopReason::BridgeWatchdog => "bridge_watchdog",
            StopReason::BridgeSafe => "bridge_safe",
            StopReason::EnableMismatch => "bridge_enable_mismatch",
            StopReason::StaleData => "stale_data",
        }
    }
    /// A sentence for the operator.
    pub fn describe(self, cfg: &SupervisorConfig) -> String {
        let mm = testlung::units::to_mm;
        match self {
            StopReason::Completed => "the run completed".into(),
            StopReason::Signal => "stopped by a signal (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1 or SIGUSR2)".into(),
            StopReason::HeightLow => format!("plate height below the working range ({} mm)", mm(cfg.h_min_m)),
            StopReason::HeightHigh => format!("plate height above the working range ({} mm)", mm(cfg.h_max_m)),
            StopReason::NotFinite(c) => format!("sensor {} is not finite (NaN or infinite)", c.name()),
            StopReason::OutOfRange(c) => format!("sensor {} is outside its range", c.name()),
            StopReason::Frozen(c) => format!("sensor {} frozen for {} cycles", c.name(), cfg.frozen_cycles),
            StopReason::MissedFrames => format!("more than {} bridge frames missed in a row", cfg.max_missed_in_row),
            StopReason::ControllerFault => "the controller's duty demand is not finite".into(),
            StopReason::DutyLimit => format!("duty beyond the PWM limit ±{} %", cfg.duty_limit * 100.0),
            StopReason::ArmingTimeout => "the arming ramp did not bring the plate into the working range in time".to_string(),
            StopReason::ReadError(k) => format!("backend read failed ({})", k.name()),
            StopReason::WriteError(k) => format!("backend write failed ({})", k.name()),
            StopReason::DeadlineLate => "a cycle woke too long after its deadline (deadline monitor)".into(),
            StopReason::DeadlineOverruns => "too many cycles in a row overran their period (deadline monitor)".into(),
            StopReason::LogWrite => "the log could not be written (disk full or I/O error)".into(),
            StopReason::EndedDuringArming => "the duration ended during arming: the experiment never started".into(),
            StopReason::BridgeSensorFault => "the bridge reports a sensor fault (status SENSOR_FAULT)".into(),
            StopReason::BridgeWatchdog => "the bridge's watchdog fired while the host was commanding (status WATCHDOG)".into(),
            StopReason::BridgeSafe => "the bridge is in its safe state while the host commands (status SAFE: an emergency stop on the bridge?)".into(),
            StopReason::EnableMismatch => "the bridge's output stage (status ENABLED) does not match the commanded enable".into(),
            StopReason::StaleData => format!("a bridge frame answered a command more than {} cycles old (stale data)", cfg.max_echo_age),
        }
    }
}

/// Limits of the supervisor, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig {
    /// Working range of the plate height, m (default 2 … 31 mm).
    pub h_min_m: f64,
    pub h_max_m: f64,
    /// Physically possible height range (the stroke), m; outside → sensor fault.
    pub h_sensor_min_m: f64,
    pub h_sensor_max_m: f64,
    /// Pressure sensor range, Pa (both pressures).
    pub p_min_pa: f64,
    pub p_max_pa: f64,
    /// Flow sensor range ±, m³/s (SFM3300: ±250 slm ≈ ±4.17 L/s).
    pub flow_abs_max_m3ps: f64,
    /// Identical fresh readings in a row that count as frozen (0 = off).
    pub frozen_cycles: u32,
    /// Channels the frozen check watches.
    pub frozen_channels: [bool; 4],
    /// Cycles in a row without a new reading that are still tolerated.
    pub max_missed_in_row: u32,
    /// Oldest command (in cycles before the newest sent) a frame may answer.
    pub max_echo_age: u32,
    /// Largest allowed |duty| written.
    pub duty_limit: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            h_min_m: 2e-3,
            h_max_m: 31e-3,
            h_sensor_min_m: -1e-3,
            h_sensor_max_m: 34e-3,
            p_min_pa: -10_000.0,
            p_max_pa: 12_000.0,
            flow_abs_max_m3ps: 250.0 / 60.0 * 1e-3,
            frozen_cycles: 500,
            frozen_channels: [true; 4],
            max_missed_in_row: 10,
            max_echo_age: 2,
            duty_limit: 1.0,
        }
    }
}

/// Time (s) the plate needs, starting at rest, to travel `dist_m` under the
/// largest force it can get: full duty `duty_limit`·K_vc·V_vc/R_vc (3) plus
/// gravity m·g in the same direction, against the nominal mass–spring–damper
/// m ẍ + d ẋ + k x = F of (6) (docs/design.md §9.3). Integrated with RK4
/// at 1 µs (an independent closed form checks it in the tests); capped at 10 s.
///
/// Paper values, 2 mm, full duty: F = 75.98 + 9.32 = 85.3 N, t = 7.38 ms;
/// in 2 ms the plate moves 0.17 mm.
pub fn blind_time(plant: &PlantParams, rig: &RigParams, duty_limit: f64, dist_m: f64) -> f64 {
    let (m, d, k) = (plant.mass, plant.damping, plant.stiffness);
    let f = duty_limit.abs() * plant.force_per_duty() + m * rig.gravity.abs();
    if !(m > 0.0 && f > 0.0 && dist_m > 0.0) {
        return 10.0;
    }
    let acc = |x: f64, v: f64| (f - d * v - k * x) / m;
    let dt = 1e-6;
    let (mut x, mut v, mut t) = (0.0f64, 0.0f64, 0.0f64);
    while t < 10.0 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * dt * k1v, acc(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
        let (k3x, k3v) = (v + 0.5 * dt * k2v, acc(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
        let (k4x, k4v) = (v + dt * k3v, acc(x + dt * k3x, v + dt * k3v));
        let xn = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn >= dist_m {
            // linear interpolation inside the last step
            return t + dt * (dist_m - x) / (xn - x);
        }
        x = xn;
        t += dt;
    }
    10.0
}

/// Default frozen-sensor window, cycles of `ts_s`: the [`blind_time`] over
/// the rig's margin, rounded down, at least 2 (paper values: 7.38 ms, i.e.
/// 7 cycles at 1 kHz, 73 at 10 kHz).
pub fn default_frozen_cycles(plant: &PlantParams, rig: &RigParams, duty_limit: f64, ts_s: f64) -> u32 {
    let t = blind_time(plant, rig, duty_limit, rig.margin);
    ((t / ts_s).floor() as u32).max(2)
}

/// Default largest echo age, cycles of `ts_s`: 2 ms (at least 2 cycles).
/// The protocol promises an answer within half a cycle; 2 ms of stale data
/// is one more step of delay than the controller was designed for at 1 kHz,
/// and in 2 ms the plate moves at most 0.17 mm from rest (full force,
/// paper values; [`blind_time`]).
pub fn default_max_echo_age(ts_s: f64) -> u32 {
    ((2e-3 / ts_s).floor() as u32).max(2)
}

/// Supervisor state (the log's `state` column: 0 active, 1 safe stop).
#[derive(Debug, Clone)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    last_bits: [u64; 4],
    same: [u32; 4],
    have_last: bool,
    stopped: Option<StopReason>,
    /// Arming phase: the working-range check of the height is suspended
    /// (the stroke/sensor range check stays).
    arming: bool,
}

impl Supervisor {
    pub fn new(cfg: SupervisorConfig) -> Self {
        Self { cfg, last_bits: [0; 4], same: [0; 4], have_last: false, stopped: None, arming: false }
    }
    pub fn config(&self) -> &SupervisorConfig {
        &self.cfg
    }
    /// Suspend (true) or restore (false) the working-range check of the height.
    pub fn set_arming(&mut self, on: bool) {
        self.arming = on;
    }
    /// Whether the height lies outside the working range (for arming decisions).
    pub fn outside_working_range(&self, h_m: f64) -> bool {
        !(h_m >= self.cfg.h_min_m && h_m <= self.cfg.h_max_m)
    }
    /// The latched stop reason, if any.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }
    /// Latch `reason` unless a stop is already latched; returns the latched one.
    pub fn trip(&mut self, reason: StopReason) -> StopReason {
        *self.stopped.get_or_insert(reason)
    }

    /// Check a reading; the first violation is latched and returned.
    #[inline]
    pub fn check_reading(&mut self, r: &Reading) -> Option<StopReason> {
        if let Some(s) = self.stopped {
            return Some(s);
        }
        let v = self.violation(r);
        if let Some(reason) = v {
            self.stopped = Some(reason);
        }
        v
    }

    #[inline]
    fn violation(&mut self, r: &Reading) -> Option<StopReason> {
        let c = &self.cfg;
        if r.missed_in_row > c.max_missed_in_row {
            return Some(StopReason::MissedFrames);
        }
        if r.fresh {
            // The bridge's own view of itself, on each new frame.
            if r.status & status::SENSOR_FAULT != 0 {
                return Some(StopReason::BridgeSensorFault);
            }
            if r.status & status::WATCHDOG != 0 {
                return Some(StopReason::BridgeWatchdog);
            }
            if r.status & status::SAFE != 0 {
                return Some(StopReason::BridgeSafe);
            }
            if let Some(e) = r.echo_enable {
                if (r.status & status::ENABLED != 0) != e {
                    return Some(StopReason::EnableMismatch);
                }
            }
            if r.echo_age.is_some_and(|a| a > c.max_echo_age) {
                return Some(StopReason::StaleData);
            }
        }
        let s = &r.sensors;
        for ch in Channel::ALL {
            if !ch.of(s).is_finite() {
                return Some(StopReason::NotFinite(ch));
            }
        }
        for ch in [Channel::PAw, Channel::PBel] {
            let p = ch.of(s);
            if p < c.p_min_pa || p > c.p_max_pa {
                return Some(StopReason::OutOfRange(ch));
            }
        }
        if s.flow_m3ps.abs() > c.flow_abs_max_m3ps {
            return Some(StopReason::OutOfRange(Channel::Flow));
        }
        if s.h_m < c.h_sensor_min_m || s.h_m > c.h_sensor_max_m {
            return Some(StopReason::OutOfRange(Channel::H));
        }
        if !self.arming && s.h_m < c.h_min_m {
            return Some(StopReason::HeightLow);
        }
        if !self.arming && s.h_m > c.h_max_m {
            return Some(StopReason::HeightHigh);
        }
        if c.frozen_cycles > 0 && r.fresh {
            for (i, ch) in Channel::ALL.into_iter().enumerate() {
                let bits = ch.of(s).to_bits();
                if self.have_last && bits == self.last_bits[i] {
                    self.same[i] = self.same[i].saturating_add(1);
                } else {
                    self.same[i] = 0;
                }
                self.last_bits[i] = bits;
                // `same` counts repeats; n identical readings = n − 1 repeats.
                if c.frozen_channels[i] && self.same[i] + 1 >= c.frozen_cycles {
                    return Some(StopReason::Frozen(ch));
                }
            }
            self.have_last = true;
        }
        None
    }

    /// Check the controller's demand and the duty about to be written.
    #[inline]
    pub fn check_command(&mut self, u_demand: f64, u_written: f64) -> Option<StopReason> {
        if let Some(s) = self.stopped {
            return Some(s);
        }
        let v = if !u_demand.is_finite() {
            Some(StopReason::ControllerFault)
        } else if !(u_written.abs() <= self.cfg.duty_limit) {
            Some(StopReason::DutyLimit)
        } else {
            None
        };
        if let Some(reason) = v {
            self.stopped = Some(reason);
        }
        v
    }
}

/// Files zeroed by the second signal (raw fds, -1 = unused).
static EMERGENCY_FDS: [AtomicI32; 4] = [AtomicI32::new(-1), AtomicI32::new(-1), AtomicI32::new(-1), AtomicI32::new(-1)];

/// Register an open file descriptor that the second signal overwrites with
/// "0\n" before the process exits (for sysfs duty and enable files).
pub fn register_emergency_fd(fd: i32) {
    for slot in &EMERGENCY_FDS {
        if slot.compare_exchange(-1, fd, Ordering::SeqCst, Ordering::SeqCst).is_ok() {
            return;
        }
    }
}

/// Forget all emergency descriptors (before their files are closed).
pub fn clear_emergency_fds() {
    for slot in &EMERGENCY_FDS {
        slot.store(-1, Ordering::SeqCst);
    }
}

/// The SIGINT/SIGTERM flag of a run.
pub struct StopFlag {
    flag: Arc<AtomicBool>,
    ids: Vec<signal_hook::SigId>,
}

impl StopFlag {
    /// Install the handlers. The first signal sets the flag; a second one
    /// zeroes the emergency files, says so on stderr and exits with status
    /// 130 at once.
    pub fn install() -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        let mut ids = Vec::new();
        use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGUSR1, SIGUSR2};
        // Every signal whose default action would end the process without a
        // safe stop (an SSH hang-up, a stray kill -USR1) stops it safely
        // instead. SIGPIPE (a closed stdout or pipe, or kill -PIPE) also
        // stops safely, but never escalates: the report written to a closed
        // stdout raises it once per write, and those writes are ignored
        // (`out!`), so a second SIGPIPE must not end the process.
        let f = Arc::clone(&flag);
        // SAFETY: only an atomic store in the handler.
        ids.push(unsafe { signal_hook::low_level::register(signal_hook::consts::SIGPIPE, move || f.store(true, Ordering::SeqCst)) }?);
        for sig in [SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2] {
            let f = Arc::clone(&flag);
            // SAFETY: the handler only does async-signal-safe things: atomic
            // loads/stores, write(2) on raw descriptors and _exit(2).
            let id = unsafe {
                signal_hook::low_level::register(sig, move || {
                    if f.swap(true, Ordering::SeqCst) {
                        for slot in &EMERGENCY_FDS {
                            let fd = slot.load(Ordering::SeqCst);
                            if fd >= 0 {
                                libc::pwrite(fd, b"0\n".as_ptr().cast(), 2, 0);
                            }
                        }
                        // say what happened (write(2) is async-signal-safe): no report follows
                        const MSG: &[u8] = b"testlung: a second signal during the safe stop: outputs zeroed, exiting at once (130); \
the log is the .partial file, without a stop row\n";
                        libc::write(2, MSG.as_ptr().cast(), MSG.len());
                        libc::_exit(130);
                    }
                })
            }?;
            ids.push(id);
        }
        Ok(Self { flag, ids })
    }
    /// A flag that is never set by a signal (for in-process tests).
    pub fn manual() -> Self {
        Self { flag: Arc::new(AtomicBool::new(false)), ids: Vec::new() }
    }
    #[inline]
    pub fn is_set(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
    /// The shared flag (e.g. to stop a run from another thread).
    pub fn handle(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.flag)
    }
}

impl Drop for StopFlag {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(h_mm: f64) -> Reading {
        Reading {
            sensors: Sensors { p_aw_pa: 500.0, p_bel_pa: 500.0, flow_m3ps: 0.0, h_m: h_mm * 1e-3 },
            fresh: true,
            ..Reading::default()
        }
    }

    #[test]
    fn height_limits() {
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_reading(&reading(16.6)), None);
        assert_eq!(s.check_reading(&reading(31.5)), Some(StopReason::HeightHigh));
        // latched
        assert_eq!(s.check_reading(&reading(16.6)), Some(StopReason::HeightHigh));
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_reading(&reading(1.9)), Some(StopReason::HeightLow));
    }

    #[test]
    fn nan_range_and_missed() {
        let mut s = Supervisor::new(SupervisorConfig::default());
        let mut r = reading(10.0);
        r.sensors.flow_m3ps = f64::NAN;
        assert_eq!(s.check_reading(&r), Some(StopReason::NotFinite(Channel::Flow)));
        let mut s = Supervisor::new(SupervisorConfig::default());
        let mut r = reading(10.0);
        r.sensors.p_bel_pa = 50_000.0;
        assert_eq!(s.check_reading(&r), Some(StopReason::OutOfRange(Channel::PBel)));
        let mut s = Supervisor::new(SupervisorConfig { max_missed_in_row: 3, ..Default::default() });
        let mut r = reading(10.0);
        r.missed_in_row = 3;
        assert_eq!(s.check_reading(&r), None);
        r.missed_in_row = 4;
        assert_eq!(s.check_reading(&r), Some(StopReason::MissedFrames));
    }

    #[test]
    fn frozen_after_n_identical_fresh_readings() {
        let mut s = Supervisor::new(SupervisorConfig { frozen_cycles: 5, ..Default::default() });
        let mut r = reading(10.0);
        for i in 0..4 {
            r.sensors.p_aw_pa = 500.0 + i as f64; // p_aw changes, h stays
            r.sensors.p_bel_pa = 500.0 + i as f64;
            r.sensors.flow_m3ps = 1e-6 * i as f64;
            assert_eq!(s.check_reading(&r), None, "cycle {i}");
        }
        r.sensors.p_aw_pa = 1.0;
        r.sensors.p_bel_pa = 1.0;
        r.sensors.flow_m3ps = 1.0e-5;
        assert_eq!(s.check_reading(&r), Some(StopReason::Frozen(Channel::H)));
    }

    #[test]
    fn stale_repeats_do_not_count_as_frozen() {
        let mut s = Supervisor::new(SupervisorConfig { frozen_cycles: 3, ..Default::default() });
        let mut r = reading(10.0);
        r.fresh = false;
        for _ in 0..10 {
            r.missed_in_row = 1;
            assert_eq!(s.check_reading(&r), None);
        }
    }

    #[test]
    fn command_checks() {
        let mut s = Supervisor::new(SupervisorConfig { duty_limit: 0.8, ..Default::default() });
        assert_eq!(s.check_command(2.0, 0.8), None);
        assert_eq!(s.check_command(0.5, 0.81), Some(StopReason::DutyLimit));
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_command(f64::NAN, 0.0), Some(StopReason::ControllerFault));
    }

    #[test]
    fn bridge_status_bits_and_stale_data() {
        use crate::run::backend::status as st;
        for (bits, want) in [
            (st::SENSOR_FAULT | st::ENABLED, StopReason::BridgeSensorFault),
            (st::WATCHDOG, StopReason::BridgeWatchdog),
            (st::SAFE, StopReason::BridgeSafe),
        ] {
            let mut s = Supervisor::new(SupervisorConfig::default());
            let r = Reading { status: bits, ..reading(10.0) };
            assert_eq!(s.check_reading(&r), Some(want), "{bits:#x}");
        }
        // ENABLED against the echoed command's enable.
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_reading(&Reading { status: st::ENABLED, echo_enable: Some(true), ..reading(10.0) }), None);
        assert_eq!(s.check_reading(&Reading { status: 0, echo_enable: Some(false), ..reading(10.0) }), None);
        assert_eq!(s.check_reading(&Reading { status: 0, echo_enable: Some(true), ..reading(10.0) }), Some(StopReason::EnableMismatch));
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_reading(&Reading { status: st::ENABLED, echo_enable: Some(false), ..reading(10.0) }), Some(StopReason::EnableMismatch));
        // SATURATED alone is information, not a fault.
        let mut s = Supervisor::new(SupervisorConfig::default());
        assert_eq!(s.check_reading(&Reading { status: st::SATURATED, ..reading(10.0) }), None);
        // Echo age: max_echo_age is still fine, one more is stale.
        let mut s = Supervisor::new(SupervisorConfig { max_echo_age: 3, ..Default::default() });
        assert_eq!(s.check_reading(&Reading { echo_age: Some(3), ..reading(10.0) }), None);
        assert_eq!(s.check_reading(&Reading { echo_age: Some(4), ..reading(10.0) }), Some(StopReason::StaleData));
    }

    /// blind_time against the closed-form step response of the overdamped
    /// mass–spring–damper (an independent method), and the defaults it gives.
    #[test]
    fn blind_time_matches_the_closed_form_and_scales_the_defaults() {
        let params = testlung::params::Params::default();
        let (pl, rig) = (params.plant, params.rig);
        let f = pl.force_per_duty() + pl.mass * rig.gravity;
        let (m, d, k) = (pl.mass, pl.damping, pl.stiffness);
        let disc = (d * d - 4.0 * m * k).sqrt();
        assert!(disc.is_finite() && disc > 0.0, "the paper's plant is overdamped");
        let (r1, r2) = ((-d + disc) / (2.0 * m), (-d - disc) / (2.0 * m));
        let x = |t: f64| f / k * (1.0 - (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1));
        let t = blind_time(&pl, &rig, 1.0, 2e-3);
        assert!((x(t) - 2e-3).abs() < 1e-9, "x({t}) = {}", x(t));
        assert!((t - 7.375e-3).abs() < 1e-5, "{t}");
        assert!((x(2e-3) - 0.17e-3).abs() < 0.01e-3);
        assert_eq!(default_frozen_cycles(&pl, &rig, 1.0, 1e-3), 7);
        assert_eq!(default_frozen_cycles(&pl, &rig, 1.0, 1e-4), 73);
        assert_eq!(default_frozen_cycles(&pl, &rig, 1.0, 1e-2), 2);
        // Half the force: slower, so a longer window.
        assert!(blind_time(&pl, &rig, 0.5, 2e-3) > t);
        assert_eq!((default_max_echo_age(1e-3), default_max_echo_age(1e-4)), (2, 20));
    }

    mod prop {
        use super::*;
        use crate::run::backend::status as st;
        use proptest::prelude::*;

        fn any_reading() -> impl Strategy<Value = Reading> {
            let val = prop_oneof![
                4 => -0.05f64..0.05,
                1 => Just(f64::NAN),
                1 => Just(f64::INFINITY),
                1 => any::<f64>(),
                2 => Just(0.0166),
            ];
            (val.clone(), val.clone(), val.clone(), val, any::<bool>(), any::<u16>(), 0u32..30, proptest::option::of(0u32..10), proptest::option::of(any::<bool>()))
                .prop_map(|(a, b, f, h, fresh, status, missed, echo_age, echo_enable)| Reading {
                    sensors: Sensors { p_aw_pa: a * 1e5, p_bel_pa: b * 1e5, flow_m3ps: f * 1e-1, h_m: h },
                    fresh,
                    status,
                    missed_in_row: missed,
                    echo_age,
                    echo_enable,
                })
        }

        proptest! {
            #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

            /// Random frame sequences: the supervisor never panics, a stop
            /// is latched for good (so no later cycle may enable the
            /// output), and a frame it lets pass is sane by every rule.
            #[test]
            fn supervisor_latches_and_passes_only_sane_frames(rs in proptest::collection::vec(any_reading(), 1..60), arming in any::<bool>()) {
                let cfg = SupervisorConfig { frozen_cycles: 3, ..Default::default() };
                let mut s = Supervisor::new(cfg);
                s.set_arming(arming);
                let mut stopped: Option<StopReason> = None;
                for r in &rs {
                    let v = s.check_reading(r);
                    if let Some(first) = stopped {
                        prop_assert_eq!(v, Some(first), "a stop never clears itself");
                        continue;
                    }
                    match v {
                        Some(reason) => stopped = Some(reason),
                        None => {
                            prop_assert!(r.missed_in_row <= cfg.max_missed_in_row);
                            for ch in Channel::ALL { prop_assert!(ch.of(&r.sensors).is_finite()); }
                            prop_assert!(r.sensors.h_m >= cfg.h_sensor_min_m && r.sensors.h_m <= cfg.h_sensor_max_m);
                            prop_assert!(r.sensors.flow_m3ps.abs() <= cfg.flow_abs_max_m3ps);
                            if !arming { prop_assert!(r.sensors.h_m >= cfg.h_min_m && r.sensors.h_m <= cfg.h_max_m); }
                            if r.fresh {
                                prop_assert_eq!(r.status & (st::SENSOR_FAULT | st::WATCHDOG | st::SAFE), 0);
                                prop_assert!(r.echo_age.unwrap_or(0) <= cfg.max_echo_age);
                                if let Some(e) = r.echo_enable { prop_assert_eq!(r.status & st::ENABLED != 0, e); }
                            }
                        }
                    }
                    // The command check after a stop also reports the stop.
                    if stopped.is_some() {
                        prop_assert_eq!(s.check_command(0.1, 0.1), stopped);
                    }
                }
            }
        }
    }
}
