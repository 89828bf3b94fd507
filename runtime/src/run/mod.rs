//! `testlung run`: the hardware runtime. The very same reference,
//! controller and feed-forward as `simulate` and the FMU (the core's
//! [`ControlStep`]) run at a fixed step against a [`backend::Backend`]:
//! the in-process virtual rig (`sim`, default), an I/O bridge or
//! microcontroller over UDP (`udp`, protocol in `docs/udp-protocol.md`), or
//! Linux devices (`linux`: sysfs PWM, IIO ADC, SFM3300 on I2C).
//!
//! Lifecycle (ros2_control's): configure → activate → run → safe stop →
//! finalize. The loop itself is in [`rt`]; the safety checks in
//! [`supervisor`]; the lock-free log in [`log`].
//!
//! Configuration: the run's TOML file is the core's configuration file
//! (`[lung]`, `[rig]`, `[control]`, …, see `testlung::config`) plus one
//! section of its own, `[runtime]`, read through the key table of
//! [`keys`] (every key with unit, range and description; `testlung config`
//! prints them all):
//!
//! ```toml
//! [runtime]
//! backend = "udp"          # sim | udp | linux
//! rate = 1000              # Hz
//! duration = 60            # s
//! rt_priority = 80         # SCHED_FIFO priority, 0 = do not ask
//! log_capacity = 65536     # ring-buffer records
//! [runtime.supervisor]
//! h_min = 2.0              # mm (default: rig margin)
//! h_max = 31.0             # mm (default: stroke − margin)
//! frozen_cycles = 7        # identical readings in a row = frozen (0 = off; default from the physics)
//! max_missed_in_row = 10   # cycles without a new frame still tolerated
//! max_echo_age = 2         # oldest command a frame may answer, cycles (default 2 ms)
//! duty_limit = 100.0       # % (default: rig.duty_limit)
//! p_min = -100.0           # hPa
//! p_max = 120.0            # hPa
//! flow_max = 4.17          # L/s
//! [runtime.udp]            # see udp::UdpConfig
//! [runtime.linux]          # see linux::LinuxConfig
//! [runtime.linux.calibration.h]   # gain, offset (also p_aw, p_bel, flow)
//! ```
//! Command-line options override the file. Clinical units in the file,
//! SI inside (conversions through `testlung::units`).

#![allow(dead_code)] // library-style API: parts are used only by tests and other backends

pub mod auth;
pub mod backend;
pub mod bridge_sim;
pub mod keys;
pub mod histogram;
pub mod linux;
pub mod log;
pub mod plot;
pub mod rt;
pub mod sfm3300;
pub mod sim;
pub mod supervisor;
pub mod udp;

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::Deserialize;
use testlung::closed_loop::{build_controller, build_reference, AnyController, ControlStep, FeedForward};
use testlung::control::pi::PiController;
use testlung::identify::protocol::VentilatorProfile;
use testlung::params::{ControllerKind, FlowSource, Params};
use testlung::units;

#[allow(unused_imports)]
pub use bridge_sim::{bridge_sim, BridgeSimArgs};

use backend::Backend;
use supervisor::{StopFlag, StopReason, Supervisor, SupervisorConfig};

/// Highest loop rate accepted, Hz (the core's smallest step, sim.ts ≥ 0.1 ms).
pub const MAX_RATE_HZ: f64 = 10_000.0;
/// Lowest loop rate accepted, Hz (the core's largest step, sim.ts ≤ 10 ms:
/// slower loops leave the plate uncontrolled for too long between looks).
pub const MIN_RATE_HZ: f64 = 100.0;
/// Default speed of the arming ramp that lifts a plate resting outside the
/// working range (e.g. on the lower end stop) to h* before the run, m/s
/// (5 mm/s; `[runtime] arm_rate` in mm/s).
pub const ARM_RATE_MPS: f64 = 5e-3;
/// Default longest arming phase before a safe stop, s (`[runtime] arm_timeout`).
pub const ARM_TIMEOUT_S: f64 = 15.0;

/// Which hardware the loop drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    /// The virtual rig, in-process.
    Sim,
    /// An I/O bridge or microcontroller over UDP.
    Udp,
    /// Linux devices: sysfs PWM, IIO ADC, SFM3300 on I2C.
    Linux,
}

/// What the run does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Experiment {
    /// Follow the lung model (14)–(17) driven by the measured airway pressure.
    LungModel,
    /// Follow a recorded flow (`reference.replay_file`).
    Replay,
    /// Identification (II-C): open loop, the virtual force and spring of (5)
    /// acting (applied by the simulated rig, or realised by the duty on
    /// hardware); the sim backend applies the protocol's pressure. A fit of
    /// model (5) over the run follows ([`identification_fit`]).
    Identification,
}

/// `testlung run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Configuration file (core sections plus `[runtime]`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Hardware backend (default: `[runtime].backend`, else sim).
    #[arg(long, value_enum)]
    pub backend: Option<BackendKind>,
    /// Loop rate, Hz (default `[runtime].rate`, else 1000; allowed 100 … 10000).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Run length, s, the arming ramp included (default `[runtime].duration`, else `sim.duration`).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Experiment (default: the configured reference source).
    #[arg(long, value_enum)]
    pub experiment: Option<Experiment>,
    /// CSV log (written to a temporary FILE.<pid>-<ns>-<n>.partial beside it, renamed to FILE when complete).
    #[arg(long, default_value = "testlung-run.csv")]
    pub log: PathBuf,
    /// Do not ask for SCHED_FIFO (and do not warn about it).
    #[arg(long)]
    pub no_rt: bool,
    /// Skip the plots after the run.
    #[arg(long)]
    pub no_plots: bool,
}

impl RunArgs {
    /// Arguments for a sim run of `duration` s logging to `log`.
    pub fn sim(duration: f64, log: PathBuf) -> Self {
        Self {
            config: None,
            backend: Some(BackendKind::Sim),
            rate: None,
            duration: Some(duration),
            experiment: None,
            log,
            no_rt: true,
            no_plots: true,
        }
    }
}

/// `[runtime.supervisor]`, clinical units; absent keys take the rig's limits.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSection {
    pub h_min: Option<f64>,
    pub h_max: Option<f64>,
    pub frozen_cycles: Option<u32>,
    pub max_missed_in_row: Option<u32>,
    pub max_echo_age: Option<u32>,
    pub duty_limit: Option<f64>,
    pub p_min: Option<f64>,
    pub p_max: Option<f64>,
    pub flow_max: Option<f64>,
}

/// The `[runtime]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeSection {
    pub backend: BackendKind,
    pub rate: f64,
    pub duration: Option<f64>,
    pub rt_priority: i32,
    pub log_capacity: usize,
    /// Speed of the arming ramp, mm/s (see `rt::Arming`).
    pub arm_rate: f64,
    /// Longest arming phase before a safe stop, s.
    pub arm_timeout: f64,
    /// Deadline monitor: the longest tolerated wake-up latency, ms
    /// (effective value: at least 2 periods; `rt::Deadlines`).
    pub deadline_late: f64,
    /// Deadline monitor: the longest tolerated run of consecutive overruns.
    pub deadline_overruns: u32,
    /// Early wake-up before each deadline, µs (`rt::LoopSettings::wake_early_ns`).
    pub wake_early: f64,
    pub supervisor: SupervisorSection,
    pub udp: udp::UdpConfig,
    pub linux: linux::LinuxConfig,
}

impl Default for RuntimeSection {
    fn default() -> Self {
        Self {
            backend: BackendKind::Sim,
            rate: 1000.0,
            duration: None,
            rt_priority: 80,
            log_capacity: 1 << 16,
            arm_rate: ARM_RATE_MPS * 1e3,
            arm_timeout: ARM_TIMEOUT_S,
            deadline_late: 20.0,
            deadline_overruns: 1000,
            wake_early: WAKE_EARLY_US,
            supervisor: SupervisorSection::default(),
            udp: udp::UdpConfig::default(),
            linux: linux::LinuxConfig::default(),
        }
    }
}

/// Default of `runtime.wake_early`, µs: README § Performance (the runtime
/// rows) has the compute-time percentiles and the CPU time with and without.
pub const WAKE_EARLY_US: f64 = 0.0;

/// Read a run configuration: the core's parameters and the `[runtime]`
/// section. Relative paths in `[runtime]` and `reference.replay_file` are
/// resolved against the file's directory.
pub fn load_config(path: &Path) -> Result<(Params, RuntimeSection)> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config file {name}"))?;
    parse_config(&text, &name, path.parent())
}

/// [`load_config`] on text.
pub fn parse_config(text: &str, name: &str, dir: Option<&Path>) -> Result<(Params, RuntimeSection)> {
    let mut table = testlung::config::parse_table(text, name)?;
    let mut rt = take_runtime(&mut table, name)?;
    let mut p = Params::default();
    let given = testlung::config::apply_table(&mut p, &table, name)?;
    // patient keys without effect on this run are refused as `simulate` refuses them
    // (what a key would be without the file's setting: the defaults, the preset, the rig size)
    let base = crate::simulate::without_file_keys(Params::default(), &table, name)?;
    let keys = crate::simulate::Given::from_file(&given, name);
    if let Some(dir) = dir {
        testlung::config::rebase_replay_file(&mut p, &given, dir);
        rt.linux.resolve_relative(dir);
        if !rt.udp.key_file.is_empty() && Path::new(&rt.udp.key_file).is_relative() {
            rt.udp.key_file = dir.join(&rt.udp.key_file).display().to_string();
        }
    }
    crate::simulate::refuse_unused(&p, &base, &keys)?;
    Ok((p, rt))
}

/// Remove the `[runtime]` section from a parsed configuration and read it
/// through the key table (every key range-checked); the defaults when absent.
pub fn take_runtime(table: &mut toml::Table, name: &str) -> Result<RuntimeSection> {
    match table.remove("runtime") {
        Some(v) => keys::parse(&v).map_err(|e| anyhow!("config file {name}: {e}")),
        None => Ok(RuntimeSection::default()),
    }
}

/// The supervisor's limits for `params` and the `[runtime.supervisor]` overrides.
pub fn supervisor_config(params: &Params, s: &SupervisorSection) -> Result<SupervisorConfig> {
    let rig = &params.rig;
    let mut c = SupervisorConfig {
        h_min_m: rig.h_min_safe(),
        h_max_m: rig.h_max_safe(),
        h_sensor_min_m: -1e-3,
        h_sensor_max_m: rig.stroke + 1e-3,
        duty_limit: rig.duty_limit,
        ..SupervisorConfig::default()
    };
    if let Some(v) = s.h_min {
        c.h_min_m = units::mm(v);
    }
    if let Some(v) = s.h_max {
        c.h_max_m = units::mm(v);
    }
    if let Some(v) = s.duty_limit {
        c.duty_limit = units::percent(v);
    }
    // Scaled to the physics and the rate (supervisor::blind_time): the
    // time the plate needs to cross the rig's margin under full force.
    let ts = params.sim.ts;
    c.frozen_cycles = supervisor::default_frozen_cycles(&params.plant, rig, c.duty_limit, ts);
    c.max_echo_age = supervisor::default_max_echo_age(ts);
    if let Some(v) = s.frozen_cycles {
        c.frozen_cycles = v;
    }
    if let Some(v) = s.max_missed_in_row {
        c.max_missed_in_row = v;
    }
    if let Some(v) = s.max_echo_age {
        c.max_echo_age = v;
    }
    if let Some(v) = s.p_min {
        c.p_min_pa = units::hpa(v);
    }
    if let Some(v) = s.p_max {
        c.p_max_pa = units::hpa(v);
    }
    if let Some(v) = s.flow_max {
        c.flow_abs_max_m3ps = units::lps(v);
    }
    if !(c.h_min_m < c.h_max_m) {
        bail!(
            "[runtime.supervisor]: h_min {} mm must be below h_max {} mm",
            units::fmt_edge(units::to_mm(c.h_min_m)),
            units::fmt_edge(units::to_mm(c.h_max_m))
        );
    }
    if !(c.duty_limit > 0.0 && c.duty_limit <= 1.0) {
        bail!("[runtime.supervisor]: duty_limit {} % must be in (0, 100]", units::fmt_edge(units::to_percent(c.duty_limit)));
    }
    if c.p_min_pa.partial_cmp(&c.p_max_pa) != Some(std::cmp::Ordering::Less) {
        bail!(
            "[runtime.supervisor]: p_min {} hPa must be below p_max {} hPa",
            units::fmt_edge(units::to_hpa(c.p_min_pa)),
            units::fmt_edge(units::to_hpa(c.p_max_pa))
        );
    }
    Ok(c)
}

/// A prepared run (everything built, nothing started).
pub struct Prepared {
    pub params: Params,
    pub runtime: RuntimeSection,
    pub backend_kind: BackendKind,
    pub experiment: Experiment,
    pub ctrl: ControlStep,
    pub backend: Box<dyn Backend + Send>,
    pub supervisor: SupervisorConfig,
    pub cycles: u64,
    pub notes: Vec<String>,
}

/// Build the parameters, control step, supervisor and backend of a run.
pub fn prepare(args: &RunArgs) -> Result<Prepared> {
    let (mut params, rt) = match &args.config {
        Some(p) => load_config(p)?,
        None => (Params::default(), RuntimeSection::default()),
    };
    let mut notes = Vec::new();
    let rate = args.rate.unwrap_or(rt.rate);
    if let Some(key) = keys::by_name("runtime.rate") {
        key.check(rate).map_err(|e| anyhow!("--rate: {e} (the core's step Ts = 1/rate must lie in 0.1 … 10 ms)"))?;
    }
    params.sim.ts = 1.0 / rate;
    let experiment = args.experiment.unwrap_or(match params.reference.source {
        FlowSource::LungModel => Experiment::LungModel,
        FlowSource::Replay => Experiment::Replay,
    });
    let backend_kind = args.backend.unwrap_or(rt.backend);
    let mut pressure = sim::PressureSource::Constant(params.sim.p_aw);
    let mut default_duration = rt.duration.unwrap_or(params.sim.duration);
    match experiment {
        Experiment::LungModel => params.reference.source = FlowSource::LungModel,
        Experiment::Replay => {
            params.reference.source = FlowSource::Replay;
            if params.reference.replay_file.is_empty() {
                bail!("--experiment replay needs reference.replay_file in the config");
            }
        }
        Experiment::Identification => {
            params.reference.source = FlowSource::LungModel;
            if !params.rig.virtual_enabled {
                params.rig.virtual_enabled = true;
                notes.push("identification: rig.virtual_enabled switched on (the virtual force and spring of (5))".into());
            }
            let profile = VentilatorProfile::training();
            if rt.duration.is_none() {
                default_duration = profile.duration();
            }
            pressure = sim::PressureSource::Profile(profile);
        }
    }
    let duration = args.duration.unwrap_or(default_duration);
    if !(duration.is_finite() && duration > 0.0 && duration <= keys::MAX_DURATION_S) {
        bail!("--duration {} s is out of range: allowed (0, {}] s", units::fmt_edge(duration), units::fmt_edge(keys::MAX_DURATION_S));
    }
    let cycles = (duration * rate).round().max(1.0) as u64;
    let period_us = 1e6 / rate;
    if !(rt.wake_early < 0.5 * period_us) {
        bail!(
            "runtime.wake_early = {} µs must be below half the period ({} µs at runtime.rate = {} Hz)",
            units::fmt_edge(rt.wake_early),
            units::fmt_edge(0.5 * period_us),
            units::fmt_edge(rate)
        );
    }
    // before anything is activated: a patient the rig cannot hold is refused,
    // and the plate placed for the breath when asked (testlung::sizing)
    let params = testlung::sizing::check_and_place(&params)?;
    let reference = build_reference(&params)?;
    let controller = match experiment {
        Experiment::Identification => AnyController::Pi(PiController::new(0.0, 0.0, params.sim.ts)),
        _ => {
            if params.control.kind == ControllerKind::Ideal {
                bail!("control.kind = ideal has no hardware: choose hinf-2dof, hinf-2dof-learn, hinf or pi for `testlung run`");
            }
            build_controller(&params)?
        }
    };
    if backend_kind != BackendKind::Sim
        && experiment != Experiment::Identification
        && params.control.kind.is_two_dof()
        && params.control.friction_comp == testlung::params::ControlParams::default().friction_comp
    {
        // hinf-2dof's default F̂_c is the virtual rig's; an over-compensation is worse
        // than none (robustness table, friction 0 N), so say so on hardware
        notes.push(format!(
            "{}: control.friction_comp = {} N is the virtual rig's default, not this rig's: identify the friction with \
             `testlung identify --fit friction` (it writes params.toml; run with --config params.toml), or set control.friction_comp = 0",
            params.control.kind.name(),
            params.control.friction_comp
        ));
    }
    let mut ctrl = ControlStep::new(&params, reference, controller)?;
    if !params.scenario.is_empty() {
        let sc = testlung::scenario::Scenario::load(std::path::Path::new(&params.scenario), &params)?;
        notes.push(format!("scenario {}: {} events", params.scenario, sc.events.len()));
        ctrl.set_scenario(testlung::scenario::Player::new(sc, params.clone()));
    }
    if experiment == Experiment::Identification {
        // The protocol needs the virtual force and spring of (5) acting, not
        // cancelled, and gravity left in (model (5) contains it): the
        // simulated rig applies the virtual terms itself (rig.virtual_enabled),
        // so its duty is 0; on hardware the duty realises them.
        let ff = match backend_kind {
            BackendKind::Sim => FeedForward::zero(),
            BackendKind::Udp | BackendKind::Linux => {
                notes.push("identification: the duty realises the virtual force and spring of (5); the bridge must not add them itself".into());
                FeedForward::realising_virtual_terms(&params.plant, &params.rig)
            }
        };
        ctrl.set_feedforward(ff);
        // the protocol's duty is the profile's alone: no reference feed-forward
        // of the configured controller kind (hinf-2dof by default)
        ctrl.set_reference_feedforward(None);
    }
    let mut supervisor = supervisor_config(&params, &rt.supervisor)?;
    let backend: Box<dyn Backend + Send> = match backend_kind {
        BackendKind::Sim => {
            let rig = &params.rig;
            for (i, (noise, name)) in
                [(rig.noise_p, "p_aw"), (rig.noise_p, "p_bel"), (rig.noise_flow, "flow"), (rig.noise_h, "h")].into_iter().enumerate()
            {
                if noise == 0.0 && supervisor.frozen_cycles > 0 {
                    supervisor.frozen_channels[i] = false;
                    notes.push(format!("sim: no sensor noise on {name}, so its frozen-sensor check is off"));
                }
            }
            if let sim::PressureSource::Profile(_) = pressure {
                // The profile holds the pressure constant for long stretches.
                supervisor.frozen_channels[0] = false;
                supervisor.frozen_channels[1] = false;
            }
            Box::new(sim::SimBackend::new(params.rig, testlung::closed_loop::start_height(&params, ctrl.h_ref_now()), pressure))
        }
        BackendKind::Udp => {
            if rt.udp.insecure {
                notes.push("udp: protocol v1 without authentication (runtime.udp.insecure = true): any host that can send to this port can steer the plate".into());
            }
            Box::new(udp::UdpBackend::new(rt.udp.clone()))
        }
        BackendKind::Linux => Box::new(linux::LinuxBackend::new(rt.linux.clone())),
    };
    Ok(Prepared { params, runtime: rt, backend_kind, experiment, ctrl, backend, supervisor, cycles, notes })
}

/// Timing figures of a run, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimingSummary {
    pub wake_us: rt::Percentiles,
    pub compute_us: rt::Percentiles,
    pub overruns: u64,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub reason: StopReason,
    pub reason_text: String,
    pub cycles: u64,
    /// Cycles of the arming phase before the run proper (0 = none).
    pub armed_after: u64,
    pub last_command: backend::PwmCommand,
    pub timing: TimingSummary,
    pub log: log::LogSummary,
    pub backend: backend::BackendStats,
    pub rt: rt::RtStatus,
    pub rate_hz: f64,
    /// Histograms of the wake-up latency and compute time (ns).
    pub timing_hist: rt::Timing,
}

/// Run a prepared loop to its end: activate, loop, safe stop, finalize.
/// Returns the report even for a supervisor stop (check `reason`).
pub fn execute(p: Prepared, log_path: &Path, stop: &StopFlag, want_rt: bool) -> Result<RunReport> {
    execute_paced(p, log_path, stop, want_rt, None)
}

/// [`execute`] with the loop's wall-clock period overridden (`period_ns`;
/// None = the control step Ts). The control grid stays Ts: a shorter period
/// runs the same cycles faster than real time, for tests of the sim backend.
pub fn execute_paced(mut p: Prepared, log_path: &Path, stop: &StopFlag, want_rt: bool, period_ns: Option<i64>) -> Result<RunReport> {
    let ts = p.ctrl.ts();
    let rate = 1.0 / ts;
    // 0. The log first: creatable, writable, room for the planned rows; its
    //    header written and synced. Nothing is activated before it exists.
    log::Logger::check_target(log_path, p.cycles).map_err(|e| anyhow!("{e}"))?;
    let mut logger = log::Logger::create(log_path, p.runtime.log_capacity)
        .map_err(|e| anyhow!("cannot create the log beside {}: {e}", log_path.display()))?;
    // 1. Memory: lock first so every later allocation is resident.
    let mut rt_status = rt::RtStatus::default();
    if want_rt {
        rt_status = rt::lock_memory();
    }
    let mut timing = rt::Timing::new();
    // 2. Configure and activate the hardware (may block, may allocate).
    let setup = p.backend.configure(ts).map_err(|e| anyhow!("{} backend: configure: {e}", p.backend.name())).and_then(|()| {
        p.backend.activate().map_err(|e| {
            let _ = p.backend.safe_stop();
            anyhow!("{} backend: activate: {e}", p.backend.name())
        })
    });
    if let Err(e) = setup {
        // Nothing ran: leave no header-only .partial behind.
        let partial = logger.partial_path().to_path_buf();
        drop(logger);
        let _ = std::fs::remove_file(partial);
        return Err(e);
    }
    // 3. Real-time scheduling (after the log writer thread exists, so it
    //    does not inherit SCHED_FIFO).
    if want_rt {
        let fifo = rt::set_fifo(p.runtime.rt_priority);
        rt_status.fifo_priority = fifo.fifo_priority;
        rt_status.warnings.extend(fifo.warnings);
    }
    for w in &rt_status.warnings {
        eprintln!("warning: {w}");
    }
    let mut sup = Supervisor::new(p.supervisor);
    let settings = rt::LoopSettings {
        period_ns: period_ns.unwrap_or((ts * 1e9).round() as i64),
        cycles: p.cycles,
        area_m2: p.params.rig.plant.area,
        arm_rate_mps: units::mm(p.runtime.arm_rate),
        arm_timeout_cycles: (p.runtime.arm_timeout / ts).round() as u64,
        wake_early_ns: (p.runtime.wake_early * 1e3).round() as i64,
        // A paced-down test loop runs faster than real time: no deadlines.
        deadlines: if period_ns.is_some() {
            rt::Deadlines::off()
        } else {
            rt::Deadlines::new((ts * 1e9).round() as i64, p.runtime.deadline_late, p.runtime.deadline_overruns)
        },
    };
    // 4. Run.
    let out = rt::run_loop(p.backend.as_mut(), &mut p.ctrl, &mut sup, &mut logger, stop, settings, &mut timing);
    // 5. Finalize: back to normal scheduling, release the hardware, close the log.
    if want_rt {
        rt::set_normal();
    }
    if out.safe_stop_failed {
        eprintln!("warning: the backend's safe_stop reported an error; check the hardware");
    }
    if let Err(e) = p.backend.deactivate() {
        eprintln!("warning: {} backend: deactivate: {e}", p.backend.name());
    }
    let log = logger.finish().with_context(|| format!("finishing the log {}", log_path.display()))?;
    let summary = TimingSummary {
        wake_us: rt::Percentiles::of_ns(&timing.wake),
        compute_us: rt::Percentiles::of_ns(&timing.compute),
        overruns: timing.overruns,
    };
    Ok(RunReport {
        reason: out.reason,
        reason_text: out.reason.describe(&p.supervisor),
        armed_after: out.armed_after,
        cycles: out.cycles,
        last_command: out.last_command,
        timing: summary,
        log,
        backend: p.backend.stats(),
        rt: rt_status,
        rate_hz: rate,
        timing_hist: timing,
    })
}

/// Print the report.
pub fn print_report(r: &RunReport, backend: &str) {
    let t = &r.timing;
    // the rate is 1/Ts of a Ts = 1/rate: printed by the one path for values at the edge (no round-trip noise)
    out!(
        "testlung run: {backend} backend, {} Hz, {} cycles ({:.3} s)",
        testlung::units::fmt_edge(r.rate_hz),
        r.cycles,
        r.cycles as f64 / r.rate_hz
    );
    out!("  stop: {} ({}); last command duty {} %, enable {}", r.reason.code(), r.reason_text, units::to_percent(r.last_command.duty), r.last_command.enable);
    if r.armed_after > 0 {
        out!("  arming: the plate started outside the working range and was ramped to h* in {:.3} s", r.armed_after as f64 / r.rate_hz);
    }
    out!(
        "  real time: mlockall {}, SCHED_FIFO {}",
        if r.rt.mlocked { "yes" } else { "no" },
        r.rt.fifo_priority.map(|p| format!("priority {p}")).unwrap_or_else(|| "no".into())
    );
    out!("  wake-up latency µs: p50 {:.2}  p99 {:.2}  max {:.2}", t.wake_us.p50, t.wake_us.p99, t.wake_us.max);
    out!("  compute time µs:    p50 {:.2}  p99 {:.2}  max {:.2}", t.compute_us.p50, t.compute_us.p99, t.compute_us.max);
    out!("  overruns: {}", t.overruns);
    out!("  log: {} ({} rows, {} dropped samples)", r.log.path.display(), r.log.rows, r.log.dropped);
    if let Some(e) = &r.log.error {
        out!("  log INCOMPLETE: writing it failed ({e}); the {} complete rows are kept in {}", r.log.rows, r.log.path.display());
    }
    let b = &r.backend;
    if b.dropped_source + b.dropped_crc + b.dropped_stale + b.dropped_malformed + b.dropped_auth + b.dropped_window + b.frames_missed > 0 || backend == "udp" {
        out!(
            "  frames: {} ok, {} missed cycles; dropped: {} wrong source, {} bad CRC, {} stale sequence, {} malformed; {} commands sent",
            b.frames_ok, b.frames_missed, b.dropped_source, b.dropped_crc, b.dropped_stale, b.dropped_malformed, b.commands_sent
        );
        out!("  link: {} bad MAC (protocol v2), {} outside the sequence window", b.dropped_auth, b.dropped_window);
    }
}

/// `testlung run`.
pub fn run(args: &RunArgs) -> Result<()> {
    crate::ignore_file_size_signal();
    let p = prepare(args)?;
    for n in &p.notes {
        eprintln!("note: {n}");
    }
    let backend_name = p.backend.name();
    // the sim backend holds its pressure over each step; a physical bellow's varies within it
    let hold = match p.backend_kind {
        BackendKind::Sim => testlung::identify::Hold::Zoh,
        BackendKind::Udp | BackendKind::Linux => testlung::identify::Hold::Foh,
    };
    let experiment = p.experiment;
    let stop = StopFlag::install().context("installing the SIGINT/SIGTERM handlers")?;
    let params = p.params.clone();
    let report = execute(p, &args.log, &stop, !args.no_rt)?;
    print_report(&report, backend_name);
    if !args.no_plots {
        let stem = args.log.with_extension("");
        let mut timing_stem = stem.clone().into_os_string();
        timing_stem.push("_timing");
        let timing_stem = PathBuf::from(timing_stem);
        let title = format!("testlung run — {backend_name}, {} Hz", testlung::units::fmt_edge(report.rate_hz));
        match plot::timing_histograms(&timing_stem, &title, &report.timing_hist.wake, &report.timing_hist.compute) {
            Ok(()) => out!("  timing histogram: {}.svg, .png", timing_stem.display()),
            Err(e) => eprintln!("warning: timing histogram not written: {e:#}"),
        }
        // The same metrics and plots as `simulate`, from the completed log.
        if let Err(e) = after_run_metrics(&report.log.path, &params, report.armed_after as usize) {
            eprintln!("warning: metrics of the run not written: {e:#}");
        }
    }
    if let Some(e) = &report.log.error {
        bail!(
            "safe stop: {} — PWM 0, enable off; the log could not be written ({e}): {} complete rows in {}",
            report.reason_text,
            report.log.rows,
            report.log.path.display()
        );
    }
    if report.reason.is_fault() {
        bail!("safe stop: {} — PWM 0, enable off; the log {} is complete", report.reason_text, report.log.path.display());
    }
    if experiment == Experiment::Identification {
        let started = std::time::Instant::now();
        let (id, train, val) = identification_fit(&report.log.path, &params, report.armed_after as usize, hold)?;
        let elapsed = started.elapsed();
        let c = testlung::identify::model::ModelConstants::identification(&params.rig);
        out!("identification fit of the run (model (5); first half training, second half validation):");
        let src = format!("the run log `{}` ({backend_name} backend)", report.log.path.display());
        // as `testlung identify` on the log: params.toml only for a fit that passes its checks, else exit ≠ 0
        crate::identify::report_fit(&report_dir(&report.log.path), &id, &c, &train, Some(&val), &src, elapsed, &params)?;
    }
    Ok(())
}

/// `<log stem>_report/`, where a run's metrics, plots and fit are written.
fn report_dir(log: &Path) -> PathBuf {
    let mut dir = log.with_extension("").into_os_string();
    dir.push("_report");
    PathBuf::from(dir)
}

/// The identification fit over a finished identification run's log (from
/// the end of arming, `skip` rows, on): model (5) with the virtual terms as
/// configured, m, d, k free, fitted on the first half of the run and
/// validated on the second (as `testlung identify` does by default). The
/// recording is the measured bellow pressure and plate height; the duty
/// beyond the virtual terms is 0 in this protocol, so `u` is left out.
pub fn identification_fit(
    log: &Path,
    params: &Params,
    skip: usize,
    hold: testlung::identify::Hold,
) -> Result<(testlung::identify::Identification, testlung::identify::Window, testlung::identify::Window)> {
    use testlung::identify::model::ModelConstants;
    use testlung::identify::{FitOptions, Recording, Window};
    let text = std::fs::read_to_string(log).with_context(|| format!("reading the log {}", log.display()))?;
    let trace = testlung::experiment::parse_trace_csv(&text).map_err(|e| anyhow!("log {}: {e}", log.display()))?;
    let trace = trace.get(skip..).unwrap_or(&[]);
    if trace.len() < 4 {
        bail!("the identification run logged {} samples after arming; too few to fit", trace.len());
    }
    let rec = Recording {
        t: trace.iter().map(|s| s.t).collect(),
        p_bel: trace.iter().map(|s| s.meas.p_bel_pa).collect(),
        h: trace.iter().map(|s| s.meas.h_m).collect(),
        u: None,
    };
    rec.validate().map_err(|e| anyhow!("log {}: {e}", log.display()))?;
    let (t0, t1) = (rec.t[0], rec.t[rec.len() - 1]);
    let mid = 0.5 * (t0 + t1);
    let c = ModelConstants::identification(&params.rig);
    let pl = params.plant;
    let initial = testlung::identify::model::ModelParams {
        mass: pl.mass,
        damping: pl.damping,
        stiffness: pl.stiffness,
        friction: 0.0,
        offset: 0.0,
    };
    let opts = FitOptions { initial, hold, ..Default::default() };
    let (train, val) = (Window::new(t0, mid), Window::new(mid, t1));
    let id = testlung::identify::identify(&c, &rec, Some(&train), Some(&val), &opts)
        .map_err(|e| anyhow!("identification fit of the run {}: {e}", log.display()))?;
    Ok((id, train, val))
}

/// Metrics and `simulate`'s plots over a finished run log, from the end of
/// the arming phase (`skip` rows) on: printed, and written to
/// `<log stem>_report/` (metrics.json, flow_height, overview, breath as SVG
/// and PNG; breaths.csv, summary.json and the breath plots of
/// [`crate::breaths`]).
fn after_run_metrics(log: &Path, params: &Params, skip: usize) -> Result<()> {
    let text = std::fs::read_to_string(log).with_context(|| format!("reading the log {}", log.display()))?;
    let mut trace = testlung::experiment::parse_trace_csv(&text).map_err(|e| anyhow::anyhow!("log {}: {e}", log.display()))?;
    trace.drain(..skip.min(trace.len()));
    if trace.is_empty() {
        return Ok(());
    }
    // the tidal-volume criterion is scored here, off the control cycle
    testlung::volume_follow::annotate(&mut trace, &params.monitor, params.sim.ts);
    let metrics = testlung::metrics::compute(&trace, &testlung::experiment::metrics_setup(params));
    let result = testlung::experiment::RunResult { params: params.clone(), trace, metrics, events: Vec::new() };
    crate::simulate::print_metrics(&result.metrics);
    let dir = report_dir(log);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let json = serde_json::to_string_pretty(&result.metrics.to_json())?;
    testlung::files::write_atomic(&dir.join("metrics.json"), json.as_bytes())?;
    crate::simulate::plot_run(&dir, &result)?;
    crate::breaths::write_result(&dir, &result)?;
    out!("  metrics, plots and breaths.csv: {}/", dir.display());
    Ok(())
}
