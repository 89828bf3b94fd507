//! The fixed-step real-time loop and its timing.
//!
//! Each cycle k: sleep to the absolute deadline `t0 + k·Ts` on
//! CLOCK_MONOTONIC (`clock_nanosleep` with TIMER_ABSTIME, so errors do not
//! accumulate) → read the sensors → supervisor → reference and controller
//! (the core's `ControlStep`) → supervisor on the command → write the PWM →
//! push one log record. Wake-up latency (wake time − deadline) and compute
//! time (wake → after write) go into storage preallocated before the loop;
//! a cycle that finishes after the next deadline counts as an overrun (the
//! loop then runs late rather than skipping steps, because the controller
//! and the reference are discretized for exactly Ts).
//!
//! A stop (fault, signal, or the last cycle) is handled in the cycle that
//! decides it: the command written in that cycle is PWM 0 with the enable
//! off, then `safe_stop` is called. Nothing in the loop allocates or blocks
//! (see the allocation test in `runtime/tests/run_alloc.rs`).

use testlung::closed_loop::{ControlStep, Sample};

use super::backend::{Backend, PwmCommand, Reading};
use super::histogram::Histogram;
use super::log::{LogRecord, Logger};
use super::supervisor::{StopFlag, StopReason, Supervisor};

/// Monotonic time in ns.
#[inline]
pub fn now_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer to a timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as i64 * 1_000_000_000 + ts.tv_nsec as i64
}

/// Sleep until the absolute monotonic time `t_ns` (retries on EINTR).
#[inline]
pub fn sleep_until_ns(t_ns: i64) {
    let ts = libc::timespec { tv_sec: (t_ns / 1_000_000_000) as libc::time_t, tv_nsec: (t_ns % 1_000_000_000) as libc::c_long };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if r != libc::EINTR {
            break;
        }
    }
}

/// What real-time setup achieved.
#[derive(Debug, Clone, Default)]
pub struct RtStatus {
    pub mlocked: bool,
    pub fifo_priority: Option<i32>,
    /// Human-readable warnings (why something was not possible).
    pub warnings: Vec<String>,
}

/// Lock all current and future memory (mlockall) and pre-fault some
/// stack. A failure becomes a warning with the reason.
pub fn lock_memory() -> RtStatus {
    let mut st = RtStatus::default();
    // SAFETY: plain system call with valid flags.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        st.mlocked = true;
    } else {
        let e = std::io::Error::last_os_error();
        st.warnings.push(format!(
            "mlockall failed ({e}); memory may be paged out during the run (needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK)"
        ));
    }
    prefault_stack();
    st
}

#[inline(never)]
fn prefault_stack() {
    let mut stack = [0u8; 256 * 1024];
    for i in (0..stack.len()).step_by(4096) {
        // SAFETY: in-bounds write, volatile so it is not optimized away.
        unsafe { std::ptr::write_volatile(stack.as_mut_ptr().add(i), 1) };
    }
    std::hint::black_box(&stack);
}

/// Switch the calling thread to SCHED_FIFO with `priority` (0 = do not
/// try). A failure becomes a warning with the reason.
pub fn set_fifo(priority: i32) -> RtStatus {
    let mut st = RtStatus::default();
    if priority <= 0 {
        return st;
    }
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pthread_self is always valid; param is a valid pointer.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        st.fifo_priority = Some(priority);
    } else {
        let e = std::io::Error::from_raw_os_error(r);
        st.warnings.push(format!(
            "SCHED_FIFO priority {priority} not permitted ({e}); running with the normal scheduler, expect larger wake-up latency (needs CAP_SYS_NICE or RLIMIT_RTPRIO ≥ {priority})"
        ));
    }
    st
}

/// Back to SCHED_OTHER and unlocked memory after the loop.
pub fn set_normal() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as in set_fifo; munlockall has no arguments.
    unsafe {
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param);
        libc::munlockall();
    }
}

/// Timing of a run in constant memory (a week at 10 kHz fits as well as a
/// second): histograms of the wake-up latency and the compute time per
/// cycle ([`Histogram`]); the per-cycle values themselves are in the log.
#[derive(Debug, Clone, Default)]
pub struct Timing {
    /// Wake-up latency per cycle, ns (negative = woke before the deadline).
    pub wake: Histogram,
    /// Compute time per cycle, ns.
    pub compute: Histogram,
    /// Cycles that ended after the next cycle's deadline.
    pub overruns: u64,
}

impl Timing {
    /// Empty histograms (allocated here, before the loop).
    pub fn new() -> Self {
        Self::default()
    }
}

/// Percentiles of a set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    /// p50/p99/max of a histogram of ns, in µs.
    pub fn of_ns(h: &Histogram) -> Self {
        let max = h.min_max().map(|m| m.1 as f64).unwrap_or(0.0);
        Self { p50: h.quantile(0.5) * 1e-3, p99: h.quantile(0.99) * 1e-3, max: max * 1e-3 }
    }
}

/// The deadline monitor's limits. A cycle that wakes more than `max_late_ns`
/// after its deadline, or `max_overruns_in_row` cycles in a row that end
/// after the next deadline, stop the run safely in that (or the next)
/// cycle: after a stall (SIGSTOP, a swapped-out page, a starved CPU) the loop
/// never runs its missed cycles back to back with the output enabled.
///
/// Defaults ([`Deadlines::for_period`]; `[runtime] deadline_late`,
/// `deadline_overruns`): `max_late` = max(20 ms, 2 periods). At the paper
/// experiment's peak flow (≈ 1 L/s, i.e. ḣ = V̇/A ≈ 81 mm/s) a plate left
/// under its last command moves 1.6 mm in 20 ms — less than the 2 mm margin
/// between the working range and the stops, so a stall shorter than that
/// cannot carry it from the edge of the working range onto a stop unseen;
/// stalls below it are ordinary scheduling noise on a non-RT kernel (the
/// README's wake-up maxima are 2–3 ms). `max_overruns_in_row` = 1000 (1 s at 1 kHz):
/// consecutive overruns accumulate lag, so `max_late` usually fires first;
/// this bounds a loop that stays just behind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadlines {
    /// Longest tolerated wake-up latency, ns.
    pub max_late_ns: i64,
    /// Longest tolerated run of consecutive overruns.
    pub max_overruns_in_row: u32,
}

impl Deadlines {
    /// The defaults for a loop period of `period_ns` (type doc).
    pub fn for_period(period_ns: i64) -> Self {
        Self::new(period_ns, 20.0, 1000)
    }
    /// Limits from `[runtime] deadline_late` (ms, raised to 2 periods when
    /// shorter) and `deadline_overruns`.
    pub fn new(period_ns: i64, late_ms: f64, overruns: u32) -> Self {
        Self { max_late_ns: (2 * period_ns).max((late_ms * 1e6) as i64), max_overruns_in_row: overruns }
    }
    /// No deadline supervision (tests that run faster than real time).
    pub fn off() -> Self {
        Self { max_late_ns: i64::MAX, max_overruns_in_row: u32::MAX }
    }
}

/// Settings of one loop.
#[derive(Debug, Clone, Copy)]
pub struct LoopSettings {
    /// Period, ns.
    pub period_ns: i64,
    /// Number of cycles to run (the last one writes the safe command).
    pub cycles: u64,
    /// Bellow area A, m² (the logged volume is A·h).
    pub area_m2: f64,
    /// Arming ramp speed, m/s (see [`Arming`]).
    pub arm_rate_mps: f64,
    /// Cycles the arming phase may take before a safe stop.
    pub arm_timeout_cycles: u64,
    /// The deadline monitor.
    pub deadlines: Deadlines,
    /// Early wake-up, ns (0: sleep to the deadline). The loop sleeps to
    /// `deadline − wake_early_ns`, evaluates the controller once for the
    /// last reading without advancing it ([`ControlStep::evaluate`], pure:
    /// the run's samples are those without it) and reads the backend's
    /// truth (a simulated rig's state), which brings the controller's, the
    /// reference's, the lung model's and the rig's data back into the
    /// caches after the sleep, then spins to the deadline. A wake-up
    /// later than the deadline skips the spin; the latency is measured
    /// against the deadline either way.
    pub wake_early_ns: i64,
}

/// The arming phase. A rig usually starts with the plate resting on its
/// lower end stop, outside the working range, where the supervisor would
/// stop it in cycle 0. When the first reading lies outside the working range
/// (but inside the stroke), the loop first ramps the plate to the first
/// set-point h*: the height reference moves from the measured height toward
/// h* at `arm_rate_mps` and the flow reference is the ramp's own flow
/// A·dh*/dt, so the fast flow channel of the controller carries the plate.
/// Meanwhile the supervisor's working-range check is suspended (every other
/// check stays). Arming ends when the ramp has arrived and the measured
/// height is inside the working range within 1 mm of h*; then the run proper
/// starts — the lung model's clock starts at that cycle. It is a safe stop
/// if this takes longer than `arm_timeout_cycles`. The ramp runs the
/// feedback with the paper's measured-signal feed-forward
/// (`ControlStep::step_manual`): `hinf-2dof`'s reference feed-forward and its
/// bellow-pressure term start with the run proper (with the pressure term but
/// without the inverse's spring force the plate stuck 1.2 mm short of h* on
/// the default virtual rig, `runtime/tests/run_hw.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arming {
    h_cmd: f64,
    target: f64,
    step: f64,
    area: f64,
}

impl Arming {
    /// The reference (h*, flow*) for this cycle; advances the ramp.
    fn reference(&mut self, ts: f64) -> (f64, f64) {
        let d = self.target - self.h_cmd;
        let dh = d.clamp(-self.step, self.step);
        self.h_cmd += dh;
        (self.h_cmd, self.area * dh / ts)
    }
    fn arrived(&self, h_meas: f64) -> bool {
        self.h_cmd == self.target && (h_meas - self.target).abs() < 1e-3
    }
}

/// Outcome of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOutcome {
    pub cycles: u64,
    /// Cycles spent arming (0 when the plate started inside the working range).
    pub armed_after: u64,
    pub reason: StopReason,
    /// The last command written.
    pub last_command: PwmCommand,
    /// Error of the final `safe_stop` call, if it failed.
    pub safe_stop_failed: bool,
}

/// Run the loop. The backend must be activated.
#[allow(clippy::too_many_arguments)]
pub fn run_loop<B: Backend + ?Sized>(
    backend: &mut B,
    ctrl: &mut ControlStep,
    sup: &mut Supervisor,
    log: &mut Logger,
    stop: &StopFlag,
    settings: LoopSettings,
    timing: &mut Timing,
) -> LoopOutcome {
    let ts = ctrl.ts();
    let period = settings.period_ns;
    let cycles = settings.cycles.max(1);
    let mut last = Reading::default();
    let mut last_cmd;
    let t0 = now_ns() + period; // first deadline one period ahead
    let mut k: u64 = 0;
    let mut arming: Option<Arming> = None;
    let mut armed_after: u64 = 0;
    let mut overruns_in_row: u32 = 0;
    let reason = loop {
        let deadline = t0 + k as i64 * period;
        if settings.wake_early_ns > 0 {
            sleep_until_ns(deadline - settings.wake_early_ns);
            std::hint::black_box(ctrl.evaluate(std::hint::black_box(&last.sensors)));
            std::hint::black_box(backend.truth());
            while now_ns() < deadline {
                std::hint::spin_loop();
            }
        } else {
            sleep_until_ns(deadline);
        }
        let t_wake = now_ns();
        let t = k as f64 * ts;

        let mut reason: Option<StopReason> = None;
        if stop.is_set() {
            reason = Some(sup.trip(StopReason::Signal));
        }
        if reason.is_none() && t_wake - deadline > settings.deadlines.max_late_ns {
            reason = Some(sup.trip(StopReason::DeadlineLate));
        }
        if reason.is_none() && overruns_in_row > settings.deadlines.max_overruns_in_row {
            reason = Some(sup.trip(StopReason::DeadlineOverruns));
        }
        if reason.is_none() && log.failed() {
            reason = Some(sup.trip(StopReason::LogWrite));
        }
        // Every frame of the cycle is checked, the earlier ones here (a fault
        // frame followed at once by a normal one must not pass), the newest
        // below; the log's status is the OR over all of them.
        let mut frames: u32 = 0;
        let mut status_seen: u16 = 0;
        let mut oldest_age: Option<u32> = None;
        // A plate resting outside the working range is armed (below); in the
        // first cycle that is decided on the first frame, before its check.
        let mut start_outside = false;
        let read = backend.read_each(t, &mut |f: &Reading| {
            if k == 0 && frames == 0 && f.sensors.h_m.is_finite() && sup.outside_working_range(f.sensors.h_m) {
                start_outside = true;
                sup.set_arming(true);
            }
            frames += 1;
            status_seen |= f.status;
            oldest_age = oldest_age.max(f.echo_age);
            if reason.is_none() {
                reason = sup.check_reading(f);
            }
        });
        let reading = match read {
            Ok(r) => r,
            Err(e) => {
                let r = sup.trip(StopReason::ReadError(e.kind));
                reason.get_or_insert(r);
                Reading { fresh: false, ..last }
            }
        };
        if reading.fresh {
            frames += 1;
            status_seen |= reading.status;
            oldest_age = oldest_age.max(reading.echo_age);
        }
        last = reading;
        if k == 0 && reading.sensors.h_m.is_finite() && (start_outside || sup.outside_working_range(reading.sensors.h_m)) {
            arming = Some(Arming {
                h_cmd: reading.sensors.h_m,
                target: ctrl.h_ref_now(),
                step: settings.arm_rate_mps * ts,
                area: settings.area_m2,
            });
            sup.set_arming(true);
        }
        if reason.is_none() {
            reason = sup.check_reading(&reading);
        }
        if k == 0 && arming.is_none() && reason.is_none() {
            // a simulated rig held its plate before the run: take over bumplessly
            if let Some(u) = backend.hold_at_rest() {
                ctrl.start_from(&reading.sensors, u);
            }
        }
        let c = match arming.as_mut() {
            Some(a) => {
                let (h_ref, flow_ref) = a.reference(ts);
                let c = ctrl.step_manual(&reading.sensors, h_ref, flow_ref);
                if a.arrived(reading.sensors.h_m) && !sup.outside_working_range(reading.sensors.h_m) {
                    arming = None;
                    armed_after = k + 1;
                    sup.set_arming(false);
                } else if k + 1 >= settings.arm_timeout_cycles && reason.is_none() {
                    reason = Some(sup.trip(StopReason::ArmingTimeout));
                }
                c
            }
            None => ctrl.step(&reading.sensors),
        };
        if reason.is_none() {
            reason = sup.check_command(c.u_demand, c.u);
        }
        if reason.is_none() && k + 1 >= cycles {
            reason = Some(sup.trip(if arming.is_some() { StopReason::EndedDuringArming } else { StopReason::Completed }));
        }
        let cmd = if reason.is_some() { PwmCommand::SAFE } else { PwmCommand { duty: c.u, enable: true } };
        // The true state of a simulated rig at the start of the step (before
        // the write moves it), as the simulation's samples hold it.
        let truth = backend.truth();
        if let Err(e) = backend.write(&cmd) {
            let r = sup.trip(StopReason::WriteError(e.kind));
            reason.get_or_insert(r);
        }
        last_cmd = cmd;
        let mut safe_stop_failed = false;
        if reason.is_some() {
            safe_stop_failed = backend.safe_stop().is_err();
        }
        let t_done = now_ns();
        let wake = t_wake - deadline;
        let compute = (t_done - t_wake).clamp(0, u32::MAX as i64) as u32;
        timing.wake.record(wake);
        timing.compute.record(compute as i64);
        if t_done > deadline + period {
            timing.overruns += 1;
            overruns_in_row = overruns_in_row.saturating_add(1);
        } else {
            overruns_in_row = 0;
        }

        let s = &reading.sensors;
        let (h, flow, p_aw) = match truth {
            Some(tr) => (tr.h_m, tr.flow_m3ps, tr.p_aw_pa),
            None => (s.h_m, s.flow_m3ps, s.p_aw_pa),
        };
        // The log's clock is the loop's: it runs during arming, while the
        // lung's clock (the command's t) waits for the run proper.
        let sample = Sample { t, ..Sample::assemble(p_aw, *s, &c, cmd.duty, h, flow, settings.area_m2) };
        log.push(&LogRecord {
            k,
            sample,
            enable: cmd.enable,
            fresh: reading.fresh,
            status: status_seen,
            missed_in_row: reading.missed_in_row,
            frames,
            echo_age: oldest_age,
            stop: sup.stopped(),
            wake_ns: wake,
            compute_ns: compute,
        });
        k += 1;
        if let Some(r) = reason {
            break (r, safe_stop_failed);
        }
    };
    LoopOutcome { cycles: k, armed_after, reason: reason.0, last_command: last_cmd, safe_stop_failed: reason.1 }
}
