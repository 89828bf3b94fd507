//! One FMU instance, in safe Rust, over the core's [`ClosedLoop`].
//!
//! `ffi` owns the C side (pointers, strings, the logger); this module owns
//! the meaning of every call. Log messages are queued here
//! ([`Instance::take_messages`]) and handed to the importer's logger by
//! `ffi` after the call, so no callback is ever invoked from safe code.
//!
//! **Parameters.** Values at the FMU edge are in the clinical units of the
//! variable table ([`testlung::variables`]); they are converted there and
//! stored in a staged [`Params`] (SI). The closed loop (rig, reference,
//! synthesized controller) is built from the staged parameters when first
//! needed in initialization mode and rebuilt at `fmi2ExitInitializationMode`
//! if any fixed parameter changed since. Tunable parameters (lung mechanics
//! and effort) are applied to the running loop immediately: the next control
//! step uses them; the lung's volume and the breathing phase are kept.
//!
//! **Time.** The controller samples on its own grid `t_k = t_start + k·Ts`
//! whatever the communication step. The FMU's time is the master's: at each
//! `fmi2DoStep(t, h)` the FMU checks that `t` is its current time (to within
//! a millionth of a tick plus rounding) and afterwards its time is exactly
//! `t + h` as the master computes it. The number of ticks done is recomputed
//! from that absolute time, never accumulated, so nothing drifts over long
//! runs. The rule, with `g(τ) = round((τ − t_start)/Ts)` the grid index
//! nearest to a time τ:
//!
//! - `fmi2DoStep(t, h)` executes the ticks `k` with `g(t) ≤ k < g(t + h)`,
//!   each with the input `p_aw` the master set for this communication
//!   interval (so every tick samples the input within ±Ts/2 of its start);
//! - between ticks the outputs are sample-and-hold: at a communication point
//!   τ they are the sample of tick `g(τ)`, i.e. of the grid point nearest to
//!   τ (never more than Ts/2 away) — what the real, sampled test lung shows.
//!
//! Rounding to the nearest index, rather than flooring, makes the FMU immune
//! to the master's own rounding: a master that accumulates `t += 1 ms` drifts
//! by up to 0.1 ms from `k·1 ms` over 24 h, which a floor would turn into an
//! output one tick late. With a communication step equal to Ts the FMU
//! computes exactly the steps of `testlung simulate`, bit for bit.

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use testlung::closed_loop::{ClosedLoop, Sample};
use testlung::params::Params;
use testlung::reference::FlowReference;
use testlung::variables::{self, Access, Causality, Scope, Variability, Variable, VARIABLES};

use crate::model_description;
use crate::state::State;
use crate::types::Status;

/// Tolerance, in ticks, of the check that a communication point is the FMU's time.
const TIME_TOL: f64 = 1e-6;
/// Largest number of ticks one `fmi2DoStep` may ask for (about 11.6 days at 1 ms).
pub const MAX_TICKS_PER_STEP: f64 = 1e9;

/// Log categories of the FMU (declared in modelDescription.xml).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "Warnings"),
    ("logStatusDiscard", "Discarded steps"),
    ("logStatusError", "Errors (logged even when debug logging is off)"),
    ("logStatusFatal", "Fatal errors (logged even when debug logging is off)"),
    ("logEvents", "Initialization, re-synthesis, parameter changes during the run"),
    ("logCalls", "Every API call (verbose)"),
];

/// Which log categories are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogFlags([bool; 6]);

impl LogFlags {
    /// `loggingOn` of fmi2Instantiate: all on, or only errors and fatals.
    pub fn new(on: bool) -> Self {
        let mut f = [on; 6];
        f[2] = true;
        f[3] = true;
        f[5] = false; // calls only when asked for by name
        LogFlags(f)
    }
    fn index(cat: &str) -> Option<usize> {
        LOG_CATEGORIES.iter().position(|(c, _)| *c == cat)
    }
    /// Whether `logCalls` is on (checked on every call, so by index).
    #[inline]
    pub fn calls(&self) -> bool {
        self.0[5]
    }
    pub fn enabled(&self, cat: &str) -> bool {
        Self::index(cat).map(|i| self.0[i]).unwrap_or(false)
    }
}

/// A queued log message.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub status: Status,
    pub category: &'static str,
    pub text: String,
}

/// Index of the variable table by value reference.
fn vr_index() -> &'static [u16] {
    static INDEX: OnceLock<Vec<u16>> = OnceLock::new();
    INDEX.get_or_init(|| {
        let max = fmu_variables().map(|v| v.vr).max().unwrap_or(0) as usize;
        let mut idx = vec![u16::MAX; max + 1];
        for (i, v) in VARIABLES.iter().enumerate() {
            if v.scope != Scope::ConfigOnly {
                idx[v.vr as usize] = i as u16;
            }
        }
        idx
    })
}

/// The entries of the table the FMU exposes.
pub fn fmu_variables() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| v.scope != Scope::ConfigOnly)
}

/// The FMU variable with value reference `vr`.
#[inline]
pub fn lookup(vr: u32) -> Option<&'static Variable> {
    let i = *vr_index().get(vr as usize)?;
    VARIABLES.get(i as usize)
}

/// Everything that makes up the instance's simulation state (what an FMU
/// state stores). Log settings and the instance name are not part of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub state: StateTag,
    pub params: Params,
    /// Whether `params` changed since the loop was built.
    pub dirty: bool,
    pub lp: Option<ClosedLoop>,
    /// Input p_aw as set by the master, Pa.
    pub p_aw: f64,
    pub t_start: f64,
    pub time: f64,
    pub last_step: StatusTag,
}

/// `State` in a serializable form (only the states a snapshot may hold).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StateTag {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
}

impl StateTag {
    fn of(s: State) -> Option<Self> {
        Some(match s {
            State::Instantiated => StateTag::Instantiated,
            State::InitializationMode => StateTag::InitializationMode,
            State::StepComplete => StateTag::StepComplete,
            State::StepFailed => StateTag::StepFailed,
            State::Terminated => StateTag::Terminated,
            _ => return None,
        })
    }
    fn state(self) -> State {
        match self {
            StateTag::Instantiated => State::Instantiated,
            StateTag::InitializationMode => State::InitializationMode,
            StateTag::StepComplete => State::StepComplete,
            StateTag::StepFailed => State::StepFailed,
            StateTag::Terminated => State::Terminated,
        }
    }
}

/// Last DoStep status, serializable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StatusTag {
    Ok,
    Discard,
    Error,
}

/// An FMU instance.
pub struct Instance {
    pub name: String,
    pub state: State,
    pub log: LogFlags,
    /// Directory of the FMU's `resources/` (from fmuResourceLocation), if known.
    pub resources: Option<PathBuf>,
    sim: Snapshot,
    /// Cached sample of the tick in progress (invalidated by every change).
    cached: Option<Sample>,
    messages: Vec<Message>,
    /// Strings returned by fmi2GetString, alive until the next call.
    pub strings: Vec<CString>,
}

type R<T> = Result<T, String>;

impl Instance {
    /// A fresh instance with the default parameters (state `Instantiated`).
    pub fn new(name: &str, logging_on: bool, resources: Option<PathBuf>) -> Self {
        let params = Params::default();
        let p_aw = params.sim.p_aw;
        Instance {
            name: name.to_string(),
            state: State::Instantiated,
            log: LogFlags::new(logging_on),
            resources,
            sim: Snapshot {
                state: StateTag::Instantiated,
                params,
                dirty: true,
                lp: None,
                p_aw,
                t_start: 0.0,
                time: 0.0,
                last_step: StatusTag::Ok,
            },
            cached: None,
            messages: Vec::new(),
            strings: Vec::new(),
        }
    }

    // ── logging ──────────────────────────────────────────────────────────
    /// Queue a message if its category is on.
    pub fn log(&mut self, status: Status, category: &'static str, text: String) {
        if self.log.enabled(category) {
            self.messages.push(Message { status, category, text });
        }
    }
    /// Queue an error message (category logStatusError) and return `Status::Error`.
    pub fn error(&mut self, text: String) -> Status {
        self.log(Status::Error, "logStatusError", text);
        Status::Error
    }
    pub fn take_messages(&mut self) -> Vec<Message> {
        std::mem::take(&mut self.messages)
    }
    pub fn has_messages(&self) -> bool {
        !self.messages.is_empty()
    }
    /// fmi2SetDebugLogging: `categories` empty = all categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        if categories.is_empty() {
            self.log.0 = [on; 6];
            if !on {
                // errors are always reported unless switched off by name
                self.log.0[2] = true;
                self.log.0[3] = true;
            }
            return Status::Ok;
        }
        for c in categories {
            match LogFlags::index(c) {
                Some(i) => self.log.0[i] = on,
                None => {
                    let all: Vec<&str> = LOG_CATEGORIES.iter().map(|(c, _)| *c).collect();
                    return self.error(format!("fmi2SetDebugLogging: unknown log category `{c}`; known are {}", all.join(", ")));
                }
            }
        }
        Status::Ok
    }

    // ── lifecycle ────────────────────────────────────────────────────────
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if !start.is_finite() {
            return self.error(format!("fmi2SetupExperiment: startTime = {start} is not finite"));
        }
        if let Some(s) = stop {
            if s.is_nan() || s < start {
                return self.error(format!("fmi2SetupExperiment: stopTime = {s} s is before startTime = {start} s"));
            }
        }
        self.sim.t_start = start;
        self.sim.time = start;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        self.state = State::InitializationMode;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(e) = self.ensure_loop() {
            return self.error(format!("fmi2ExitInitializationMode: {e}"));
        }
        self.state = State::StepComplete;
        self.log(Status::Ok, "logEvents", format!("initialized: Ts = {} s, t_start = {} s", self.sim.params.sim.ts, self.sim.t_start));
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        self.state = State::Terminated;
        Status::Ok
    }

    /// fmi2Reset: back to the state right after instantiation (parameters
    /// at their start values); name, logging and resources are kept.
    pub fn reset(&mut self) -> Status {
        let fresh = Instance::new(&self.name, false, self.resources.clone());
        self.sim = fresh.sim;
        self.cached = None;
        self.state = State::Instantiated;
        Status::Ok
    }

    /// Resolve the replay file against the resources directory, build the
    /// closed loop if the parameters changed.
    fn ensure_loop(&mut self) -> R<()> {
        if !self.sim.dirty && self.sim.lp.is_some() {
            return Ok(());
        }
        let mut p = self.sim.params.clone();
        let f = &p.reference.replay_file;
        if !f.is_empty() && Path::new(f).is_relative() {
            if let Some(res) = &self.resources {
                p.reference.replay_file = res.join(f).to_string_lossy().into_owned();
            }
        }
        let lp = ClosedLoop::from_params(&p).map_err(|e| e.to_string())?;
        self.log(Status::Ok, "logEvents", format!("closed loop built ({} controller)", p.control.kind.name()));
        self.sim.lp = Some(lp);
        self.sim.dirty = false;
        self.cached = None;
        Ok(())
    }

    // ── variables ────────────────────────────────────────────────────────
    fn var(&mut self, func: &str, vr: u32, want: variables::VarType) -> R<&'static Variable> {
        let v = lookup(vr).ok_or_else(|| format!("{func}: unknown value reference {vr}"))?;
        if v.var_type() != want {
            return Err(format!("{func}: value reference {vr} is `{}`, a {:?} variable, not {want:?}", v.name, v.var_type()));
        }
        Ok(v)
    }

    /// Whether a parameter may be set now; the error says why not.
    fn check_settable(&self, func: &str, v: &Variable) -> R<()> {
        match v.causality {
            Causality::Output => Err(format!("{func}: `{}` is an output and cannot be set", v.name)),
            Causality::Input => Ok(()),
            Causality::Parameter => {
                if v.variability == Variability::Fixed && self.state == State::StepComplete {
                    Err(format!(
                        "{func}: `{}` is a fixed parameter; set it before fmi2ExitInitializationMode (after it, only tunable parameters change)",
                        v.name
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The sample of the tick in progress (cached).
    fn sample(&mut self) -> R<Sample> {
        self.refresh()?;
        self.cached.ok_or_else(|| "no sample".to_string())
    }

    /// Fill the cache with the sample of the tick in progress, in place.
    #[inline]
    fn refresh(&mut self) -> R<()> {
        if self.cached.is_some() {
            return Ok(());
        }
        if self.sim.dirty || self.sim.lp.is_none() {
            self.ensure_loop()?;
        }
        let p = self.sim.p_aw;
        if let Some(lp) = &self.sim.lp {
            self.cached = Some(lp.evaluate(p));
        }
        Ok(())
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        for (i, &vr) in vrs.iter().enumerate() {
            let v = match lookup(vr) {
                Some(v) if v.var_type() == variables::VarType::Real => v,
                _ => return self.bad_var("fmi2GetReal", vr, variables::VarType::Real),
            };
            out[i] = match v.access {
                Access::Output { get, .. } => {
                    if let Err(e) = self.refresh() {
                        return self.error(format!("fmi2GetReal({}): {e}", v.name));
                    }
                    match &self.cached {
                        Some(s) => v.to_edge(get(s)),
                        None => return self.error(format!("fmi2GetReal({}): no sample", v.name)),
                    }
                }
                Access::Input { .. } => v.to_edge(self.sim.p_aw),
                Access::Real { get, .. } => v.to_edge(get(&self.sim.params)),
                _ => return self.error(format!("fmi2GetReal: `{}` is not Real", v.name)),
            };
        }
        Status::Ok
    }

    /// The error for an unknown value reference or one of another type.
    #[cold]
    fn bad_var(&mut self, func: &str, vr: u32, want: variables::VarType) -> Status {
        match self.var(func, vr, want) {
            Err(e) => self.error(e),
            Ok(_) => self.error(format!("{func}: value reference {vr} rejected")),
        }
    }

    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        for (&vr, &x) in vrs.iter().zip(vals) {
            let v = match lookup(vr) {
                Some(v) if v.var_type() == variables::VarType::Real => v,
                _ => return self.bad_var("fmi2SetReal", vr, variables::VarType::Real),
            };
            if let Err(e) = self.check_settable("fmi2SetReal", v) {
                return self.error(e);
            }
            if let Err(e) = v.check_range(x) {
                return self.error(format!("fmi2SetReal: {e}"));
            }
            match v.access {
                Access::Input { .. } => {
                    self.sim.p_aw = v.to_si(x);
                    self.cached = None;
                }
                Access::Real { .. } => {
                    let old = self.sim.params.clone();
                    if let Err(e) = v.set_real(&mut self.sim.params, x) {
                        return self.error(format!("fmi2SetReal: {e}"));
                    }
                    if let Err(e) = self.param_changed(v) {
                        self.sim.params = old;
                        return self.error(format!("fmi2SetReal: {} = {x} {} rejected: {e}", v.name, v.unit_symbol()));
                    }
                }
                _ => return self.error(format!("fmi2SetReal: `{}` cannot be set", v.name)),
            }
        }
        Status::Ok
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        for (i, &vr) in vrs.iter().enumerate() {
            let v = match self.var("fmi2GetInteger", vr, variables::VarType::Integer) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            out[i] = match v.access {
                Access::Integer { get, .. } => get(&self.sim.params).clamp(i32::MIN as i64, i32::MAX as i64) as i32,
                _ => return self.error(format!("fmi2GetInteger: `{}` is not Integer", v.name)),
            };
        }
        Status::Ok
    }

    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        for (&vr, &x) in vrs.iter().zip(vals) {
            let v = match self.var("fmi2SetInteger", vr, variables::VarType::Integer) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            if let Err(e) = self.check_settable("fmi2SetInteger", v) {
                return self.error(e);
            }
            let old = self.sim.params.clone();
            if let Err(e) = v.set_integer(&mut self.sim.params, x as i64) {
                return self.error(format!("fmi2SetInteger: {e}"));
            }
            if let Err(e) = self.param_changed(v) {
                self.sim.params = old;
                return self.error(format!("fmi2SetInteger: {} = {x} rejected: {e}", v.name));
            }
        }
        Status::Ok
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        for (i, &vr) in vrs.iter().enumerate() {
            let v = match self.var("fmi2GetBoolean", vr, variables::VarType::Boolean) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            out[i] = match v.access {
                Access::Boolean { get, .. } => get(&self.sim.params),
                Access::OutputBool { get, .. } => match self.sample() {
                    Ok(s) => get(&s),
                    Err(e) => return self.error(format!("fmi2GetBoolean({}): {e}", v.name)),
                },
                _ => return self.error(format!("fmi2GetBoolean: `{}` is not Boolean", v.name)),
            };
        }
        Status::Ok
    }

    pub fn set_boolean(&mut self, vrs: &[u32], vals: &[bool]) -> Status {
        for (&vr, &x) in vrs.iter().zip(vals) {
            let v = match self.var("fmi2SetBoolean", vr, variables::VarType::Boolean) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            if let Err(e) = self.check_settable("fmi2SetBoolean", v) {
                return self.error(e);
            }
            let old = self.sim.params.clone();
            if let Err(e) = v.set_boolean(&mut self.sim.params, x) {
                return self.error(format!("fmi2SetBoolean: {e}"));
            }
            if let Err(e) = self.param_changed(v) {
                self.sim.params = old;
                return self.error(format!("fmi2SetBoolean: {} = {x} rejected: {e}", v.name));
            }
        }
        Status::Ok
    }

    /// fmi2GetString: fills `self.strings` (the pointers stay valid until the next call).
    pub fn get_string(&mut self, vrs: &[u32]) -> Status {
        self.strings.clear();
        for &vr in vrs {
            let v = match self.var("fmi2GetString", vr, variables::VarType::String) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            let s = match v.access {
                Access::String { get, .. } => get(&self.sim.params),
                _ => return self.error(format!("fmi2GetString: `{}` is not String", v.name)),
            };
            self.strings.push(CString::new(s.replace('\0', "?")).unwrap_or_default());
        }
        Status::Ok
    }

    pub fn set_string(&mut self, vrs: &[u32], vals: &[String]) -> Status {
        for (&vr, x) in vrs.iter().zip(vals) {
            let v = match self.var("fmi2SetString", vr, variables::VarType::String) {
                Ok(v) => v,
                Err(e) => return self.error(e),
            };
            if let Err(e) = self.check_settable("fmi2SetString", v) {
                return self.error(e);
            }
            let old = self.sim.params.clone();
            if let Err(e) = v.set_string(&mut self.sim.params, x) {
                return self.error(format!("fmi2SetString: {e}"));
            }
            if let Err(e) = self.param_changed(v) {
                self.sim.params = old;
                return self.error(format!("fmi2SetString: {} rejected: {e}", v.name));
            }
        }
        Status::Ok
    }

    /// A parameter of `self.sim.params` changed: mark the loop for rebuild
    /// (fixed) or apply it to the running loop (tunable, after init).
    fn param_changed(&mut self, v: &Variable) -> R<()> {
        self.cached = None;
        let running = matches!(self.state, State::StepComplete) && self.sim.lp.is_some();
        if v.variability == Variability::Tunable && running {
            let p = &self.sim.params;
            let (lung, effort) = (p.lung, p.effort);
            let h_ref = p.reference.h_schedule.first().map(|x| x.1);
            if let Some(lp) = self.sim.lp.as_mut() {
                if v.name == "reference.h_ref" {
                    if let Some(h) = h_ref {
                        lp.control_mut().set_h_ref(h)?;
                    }
                } else if let FlowReference::Lung(l) = lp.control_mut().reference_mut() {
                    l.retune(lung, effort).map_err(|e| e.to_string())?;
                }
            }
            self.log(Status::Ok, "logEvents", format!("tunable parameter {} changed at t = {} s", v.name, self.sim.time));
        } else {
            self.sim.dirty = true;
        }
        Ok(())
    }

    // ── stepping ─────────────────────────────────────────────────────────
    /// fmi2DoStep (module doc for the time rule).
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if !t.is_finite() {
            return self.error(format!("fmi2DoStep: currentCommunicationPoint = {t} is not finite"));
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.error(format!("fmi2DoStep: communicationStepSize = {h} s must be positive and finite"));
        }
        let ts = self.sim.params.sim.ts;
        let tol = TIME_TOL * ts + 4.0 * f64::EPSILON * t.abs();
        if (t - self.sim.time).abs() > tol {
            return self.error(format!(
                "fmi2DoStep: currentCommunicationPoint = {t} s differs from the FMU's time {} s (restore an FMU state to go back)",
                self.sim.time
            ));
        }
        let t_end = t + h;
        let x = (t_end - self.sim.t_start) / ts;
        if x > MAX_TICKS_PER_STEP + self.sim.lp.as_ref().map(|l| l.step_index() as f64).unwrap_or(0.0) {
            return self.error(format!("fmi2DoStep: step of {h} s needs more than {MAX_TICKS_PER_STEP:e} control steps of {ts} s; use shorter steps"));
        }
        // Nearest grid index of t_end (x > 0 here, so `as u64` truncates; this
        // also avoids libm's round() on baseline x86-64).
        let n_end = (x.max(0.0) + 0.5) as u64;
        let p_now = self.sim.p_aw;
        let Some(lp) = self.sim.lp.as_mut() else {
            return self.error("fmi2DoStep: the closed loop was not built".into());
        };
        let mut k = lp.step_index();
        let mut finite = true;
        while k < n_end {
            let s = lp.step(p_now);
            finite &= s.meas.h_m.is_finite() & s.meas.flow_m3ps.is_finite() & s.u.is_finite();
            k += 1;
        }
        self.sim.time = t_end;
        self.cached = None;
        if !finite {
            self.sim.last_step = StatusTag::Error;
            return self.error(format!("fmi2DoStep: the simulation produced a non-finite value before t = {t_end} s"));
        }
        self.sim.last_step = StatusTag::Ok;
        Status::Ok
    }

    /// Time of the FMU (the master's last communication point).
    pub fn time(&self) -> f64 {
        self.sim.time
    }
    pub fn last_step_status(&self) -> Status {
        match self.sim.last_step {
            StatusTag::Ok => Status::Ok,
            StatusTag::Discard => Status::Discard,
            StatusTag::Error => Status::Error,
        }
    }

    // ── FMU state ────────────────────────────────────────────────────────
    /// A copy of the simulation state (fmi2GetFMUstate).
    pub fn snapshot(&mut self) -> Result<Snapshot, Status> {
        let Some(tag) = StateTag::of(self.state) else {
            return Err(self.error(format!("fmi2GetFMUstate: cannot store the state `{}`", self.state.name())));
        };
        let mut s = self.sim.clone();
        s.state = tag;
        Ok(s)
    }
    /// Restore a snapshot (fmi2SetFMUstate).
    pub fn restore(&mut self, s: &Snapshot) -> Status {
        self.sim = s.clone();
        self.state = s.state.state();
        self.cached = None;
        Status::Ok
    }

    /// Serialize a snapshot: header (magic, format version, GUID hash,
    /// payload length, checksum) + bincode payload.
    pub fn serialize(s: &Snapshot) -> R<Vec<u8>> {
        let payload = bincode_options().serialize(s).map_err(|e| e.to_string())?;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&model_description::guid_hash().to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Parse bytes from [`Instance::serialize`]; every defect is named.
    pub fn deserialize(bytes: &[u8]) -> R<Snapshot> {
        if bytes.len() < HEADER_LEN {
            return Err(format!("serialized state has {} bytes, less than its {HEADER_LEN}-byte header", bytes.len()));
        }
        if &bytes[..8] != MAGIC {
            return Err("serialized state does not start with the TestLung state marker (not a TestLung state, or corrupted)".into());
        }
        let word = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        if word(8) != model_description::guid_hash() {
            return Err("serialized state was written by a TestLung FMU with a different interface (GUID)".into());
        }
        let len = word(16);
        let payload = &bytes[HEADER_LEN..];
        if payload.len() as u64 != len {
            return Err(format!("serialized state is truncated or padded: payload has {} bytes, header says {len}", payload.len()));
        }
        if fnv1a64(payload) != word(24) {
            return Err("serialized state is corrupted (checksum mismatch)".into());
        }
        let s: Snapshot = bincode_options().with_limit(len).deserialize(payload).map_err(|e| format!("serialized state cannot be decoded: {e}"))?;
        if let Some(lp) = &s.lp {
            if (lp.ts() - s.params.sim.ts).abs() > 0.0 {
                return Err("serialized state is inconsistent (loop step differs from sim.ts)".into());
            }
        }
        Ok(s)
    }
}

use bincode::Options;
fn bincode_options() -> impl Options {
    bincode::DefaultOptions::new().with_fixint_encoding().with_little_endian()
}

const MAGIC: &[u8; 8] = b"TLFMUst1";
const HEADER_LEN: usize = 32;

/// FNV-1a, 64 bit (checksum of serialized states; not cryptographic).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vr(name: &str) -> u32 {
        variables::by_name(name).map(|v| v.vr).unwrap_or(u32::MAX)
    }

    fn running() -> Instance {
        let mut i = Instance::new("t", true, None);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        i
    }

    #[test]
    fn comm_step_equal_ts_matches_closed_loop_bit_for_bit() {
        let mut i = running();
        let p = Params::default();
        let mut lp = ClosedLoop::from_params(&p).unwrap();
        let (flow, h) = (vr("flow"), vr("h"));
        let mut out = [0.0; 2];
        for k in 0..2000 {
            assert_eq!(i.get_real(&[flow, h], &mut out), Status::Ok);
            let s = lp.step(p.sim.p_aw);
            assert_eq!(out[0], variables::by_name("flow").unwrap().output_real(&s).unwrap(), "k = {k}");
            assert_eq!(out[1], variables::by_name("h").unwrap().output_real(&s).unwrap());
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        }
    }

    #[test]
    fn off_grid_steps_keep_time_and_tick_count() {
        let mut i = running();
        let mut t = 0.0;
        for _ in 0..1000 {
            assert_eq!(i.do_step(t, 0.0007), Status::Ok);
            t += 0.0007;
        }
        assert_eq!(i.time(), t);
        assert_eq!(i.sim.lp.as_ref().unwrap().step_index(), (t / 1e-3).round() as u64);
    }

    /// 24 h with a master that accumulates its time (`t += h`, the way that
    /// drifts most): the FMU's time is the master's bit for bit and its tick
    /// count is the grid index nearest to it, at every communication point.
    #[test]
    fn no_drift_over_24_hours() {
        let mut i = Instance::new("day", false, None);
        let ts = variables::by_name("sim.ts").map(|v| v.vr).unwrap();
        let kind = variables::by_name("control.kind").map(|v| v.vr).unwrap();
        assert_eq!(i.set_real(&[ts], &[0.01]), Status::Ok);
        assert_eq!(i.set_string(&[kind], &["ideal".to_string()]), Status::Ok);
        i.setup_experiment(0.0, None);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        let (mut t, h) = (0.0f64, 0.01f64);
        for _ in 0..8_640_000u32 {
            assert_eq!(i.do_step(t, h), Status::Ok);
            t += h;
            assert_eq!(i.time().to_bits(), t.to_bits());
            assert_eq!(i.sim.lp.as_ref().unwrap().step_index(), (t / 0.01).round() as u64);
        }
        assert!((t - 86_400.0).abs() < 1e-4, "{t}");
    }

    #[test]
    fn rejects_bad_steps_and_fixed_parameters() {
        let mut i = running();
        assert_eq!(i.do_step(0.0, 0.0), Status::Error);
        assert_eq!(i.do_step(0.0, f64::NAN), Status::Error);
        assert_eq!(i.do_step(1.0, 1e-3), Status::Error);
        assert_eq!(i.set_real(&[vr("plant.mass")], &[1.0]), Status::Error);
        assert_eq!(i.set_real(&[vr("lung.compliance")], &[0.02]), Status::Ok);
        assert_eq!(i.set_real(&[vr("p_aw")], &[f64::INFINITY]), Status::Error);
        assert_eq!(i.set_real(&[9999], &[1.0]), Status::Error);
        let m = i.take_messages();
        assert!(m.iter().any(|m| m.text.contains("plant.mass") && m.text.contains("fixed")), "{m:?}");
        assert!(m.iter().any(|m| m.text.contains("9999")));
    }

    #[test]
    fn h_ref_is_tunable_mid_run_and_range_checked() {
        let mut i = running();
        let (h_ref_par, h_ref_out) = (vr("reference.h_ref"), vr("h_ref"));
        let mut out = [0.0];
        for k in 0..100 {
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        }
        i.get_real(&[h_ref_out], &mut out);
        assert!((out[0] - 16.6).abs() < 1e-12);
        assert_eq!(i.set_real(&[h_ref_par], &[12.0]), Status::Ok, "{:?}", i.take_messages());
        assert_eq!(i.do_step(0.1, 1e-3), Status::Ok);
        i.get_real(&[h_ref_out], &mut out);
        assert!((out[0] - 12.0).abs() < 1e-12, "{}", out[0]);
        // 40 mm is inside the table's 0…200 mm but outside the 2…31 mm working range
        assert_eq!(i.set_real(&[h_ref_par], &[40.0]), Status::Error);
        assert!(i.take_messages().iter().any(|m| m.text.contains("working range")));
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut i = running();
        for k in 0..500 {
            i.do_step(k as f64 * 1e-3, 1e-3);
        }
        let snap = i.snapshot().unwrap();
        let bytes = Instance::serialize(&snap).unwrap();
        let back = Instance::deserialize(&bytes).unwrap();
        assert_eq!(back, snap);
        assert!(Instance::deserialize(&bytes[..bytes.len() - 1]).is_err());
        let mut bad = bytes.clone();
        bad[40] ^= 0xff;
        assert!(Instance::deserialize(&bad).unwrap_err().contains("checksum"));
    }
}
