//! One FMU instance of a [`Model`], in safe Rust.
//!
//! `ffi` owns the C side (pointers, strings, the logger); this module owns
//! the meaning of every call: the lifecycle, the time rule, variable access
//! driven by the model's table, FMU states and their serialization. Log
//! messages are queued ([`Instance::take_messages`]) and handed to the
//! importer's logger by `ffi` after the call.
//!
//! **Variables.** `fmi2Get…`/`fmi2Set…` go through one generic path per
//! direction ([`Instance::get`], [`Instance::set`]) over the model's
//! [`Interface`](super::Interface): value reference → entry, then the checks
//! the table expresses (type; outputs are read-only; fixed parameters only
//! before `fmi2ExitInitializationMode`; the range of Real and Integer
//! entries), then the entry's accessor. Before the first output of a get
//! the model's [`Model::update`] brings derived values up to date.
//!
//! **Time.** The model samples on its own grid `t_k = t_start + k·Ts`
//! whatever the communication step. The FMU's time is the master's: at each
//! `fmi2DoStep(t, h)` the FMU checks that `t` is its current time (to within
//! a millionth of a tick plus rounding) and afterwards its time is exactly
//! `t + h` as the master computes it. The number of ticks done is recomputed
//! from that absolute time, never accumulated, so nothing drifts over long
//! runs. The rule, with `g(τ) = round((τ − t_start)/Ts)` the grid index
//! nearest to a time τ:
//!
//! - `fmi2DoStep(t, h)` executes the ticks `k` with `g(t) ≤ k < g(t + h)`,
//!   each with the inputs the master set for this communication interval
//!   (so every tick samples the inputs within ±Ts/2 of its start);
//! - between ticks the outputs are sample-and-hold: at a communication point
//!   τ they are those of tick `g(τ)`, i.e. of the grid point nearest to τ
//!   (never more than Ts/2 away) — what a real, sampled device shows.
//!
//! Rounding to the nearest index, rather than flooring, makes the FMU immune
//! to the master's own rounding: a master that accumulates `t += 1 ms` drifts
//! by up to 0.1 ms from `k·1 ms` over 24 h, which a floor would turn into an
//! output one tick late.

use std::ffi::CString;
use std::fmt::Display;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::description;
use super::error::{CallError, ModelError, StateError};
use super::log::{Log, Message, LOG_CATEGORIES};
use super::model::{Access, Causality, Env, Get, Model, VarType, Variability, Variable};
use super::state::State;
use super::types::Status;

/// Tolerance, in ticks, of the check that a communication point is the FMU's time.
const TIME_TOL: f64 = 1e-6;
/// Largest number of ticks one `fmi2DoStep` may ask for (about 11.6 days at 1 ms).
pub const MAX_TICKS_PER_STEP: f64 = 1e9;

/// Everything that makes up the instance's simulation state (what an FMU
/// state stores). Log settings, the instance name and the resources
/// directory are not part of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot<M> {
    pub state: StateTag,
    pub model: M,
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

/// A value type of the FMI API (`fmi2Real` … `fmi2String` on the Rust side):
/// how the generic get/set path finds the entry's accessor.
pub trait FmiValue: Sized {
    const TYPE: VarType;
    /// Names of the get and set functions (for messages).
    const GET: &'static str;
    const SET: &'static str;
    fn getter<M>(a: &Access<M>) -> Option<Get<M, Self>>;
    /// Call the entry's setter; None if it has none.
    fn call_setter<M>(a: &Access<M>, m: &mut M, key: usize, v: &Self) -> Option<Result<(), ModelError>>;
    /// The value as a number for the range check (Real, Integer).
    fn as_number(&self) -> Option<f64> {
        None
    }
    /// The value as a message shows it.
    fn show(&self) -> String;
}

impl FmiValue for f64 {
    const TYPE: VarType = VarType::Real;
    const GET: &'static str = "fmi2GetReal";
    const SET: &'static str = "fmi2SetReal";
    #[inline]
    fn getter<M>(a: &Access<M>) -> Option<Get<M, Self>> {
        match *a {
            Access::Real { get, .. } => Some(get),
            _ => None,
        }
    }
    #[inline]
    fn call_setter<M>(a: &Access<M>, m: &mut M, key: usize, v: &Self) -> Option<Result<(), ModelError>> {
        match *a {
            Access::Real { set: Some(set), .. } => Some(set(m, key, *v)),
            _ => None,
        }
    }
    #[inline]
    fn as_number(&self) -> Option<f64> {
        Some(*self)
    }
    fn show(&self) -> String {
        fmt_number(*self)
    }
}

impl FmiValue for i32 {
    const TYPE: VarType = VarType::Integer;
    const GET: &'static str = "fmi2GetInteger";
    const SET: &'static str = "fmi2SetInteger";
    fn getter<M>(a: &Access<M>) -> Option<Get<M, Self>> {
        match *a {
            Access::Integer { get, .. } => Some(get),
            _ => None,
        }
    }
    fn call_setter<M>(a: &Access<M>, m: &mut M, key: usize, v: &Self) -> Option<Result<(), ModelError>> {
        match *a {
            Access::Integer { set: Some(set), .. } => Some(set(m, key, *v)),
            _ => None,
        }
    }
    fn as_number(&self) -> Option<f64> {
        Some(*self as f64)
    }
    fn show(&self) -> String {
        self.to_string()
    }
}

impl FmiValue for bool {
    const TYPE: VarType = VarType::Boolean;
    const GET: &'static str = "fmi2GetBoolean";
    const SET: &'static str = "fmi2SetBoolean";
    fn getter<M>(a: &Access<M>) -> Option<Get<M, Self>> {
        match *a {
            Access::Boolean { get, .. } => Some(get),
            _ => None,
        }
    }
    fn call_setter<M>(a: &Access<M>, m: &mut M, key: usize, v: &Self) -> Option<Result<(), ModelError>> {
        match *a {
            Access::Boolean { set: Some(set), .. } => Some(set(m, key, *v)),
            _ => None,
        }
    }
    fn show(&self) -> String {
        self.to_string()
    }
}

impl FmiValue for String {
    const TYPE: VarType = VarType::String;
    const GET: &'static str = "fmi2GetString";
    const SET: &'static str = "fmi2SetString";
    fn getter<M>(a: &Access<M>) -> Option<Get<M, Self>> {
        match *a {
            Access::String { get, .. } => Some(get),
            _ => None,
        }
    }
    fn call_setter<M>(a: &Access<M>, m: &mut M, key: usize, v: &Self) -> Option<Result<(), ModelError>> {
        match *a {
            Access::String { set: Some(set), .. } => Some(set(m, key, v)),
            _ => None,
        }
    }
    fn show(&self) -> String {
        String::new() // a String value is not repeated in messages (it may be long)
    }
}

/// A bound of a range as messages print it.
fn fmt_bound(x: f64) -> String {
    if x.is_infinite() {
        return if x > 0.0 { "∞".into() } else { "-∞".into() };
    }
    fmt_number(x)
}

/// A number in a message: as Rust displays it (`0.000001`) when that is
/// short, otherwise through [`testlung::units::fmt_edge`] (`1e300`, not 301
/// digits; `-0.01`, not `-0.009999999999999998`).
fn fmt_number(x: f64) -> String {
    let plain = format!("{x}");
    if plain.len() <= 12 {
        plain
    } else {
        testlung::units::fmt_edge(x)
    }
}

/// An FMU instance of model `M`.
pub struct Instance<M: Model> {
    pub name: String,
    pub state: State,
    pub log: Log,
    /// Directory of the FMU's `resources/` (from fmuResourceLocation), if known.
    pub resources: Option<PathBuf>,
    sim: Snapshot<M>,
    /// Strings returned by fmi2GetString, alive until the next call.
    pub strings: Vec<CString>,
}

impl<M: Model> Instance<M> {
    /// A fresh instance with every variable at its start value (state `Instantiated`).
    pub fn new(name: &str, logging_on: bool, resources: Option<PathBuf>) -> Result<Self, CallError> {
        let model = M::instantiate(resources.as_deref()).map_err(|e| CallError::Model { func: "fmi2Instantiate", source: e })?;
        Ok(Instance {
            name: name.to_string(),
            state: State::Instantiated,
            log: Log::new(logging_on),
            resources,
            sim: Snapshot { state: StateTag::Instantiated, model, t_start: 0.0, time: 0.0, last_step: StatusTag::Ok },
            strings: Vec::new(),
        })
    }

    /// The model (read-only; tests and benchmarks).
    pub fn model(&self) -> &M {
        &self.sim.model
    }

    // ── logging ──────────────────────────────────────────────────────────
    /// Queue a message if its category is on.
    pub fn log(&mut self, status: Status, category: &'static str, text: String) {
        self.log.push(status, category, text);
    }
    /// Queue an error message (category logStatusError) and return `Status::Error`.
    #[cold]
    pub fn error(&mut self, e: impl Display) -> Status {
        self.log.push(Status::Error, "logStatusError", e.to_string());
        Status::Error
    }
    pub fn take_messages(&mut self) -> Vec<Message> {
        self.log.take()
    }
    #[inline]
    pub fn has_messages(&self) -> bool {
        !self.log.is_empty()
    }
    /// fmi2SetDebugLogging: `categories` empty = all categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.flags.set(on, categories) {
            Ok(()) => Status::Ok,
            Err(category) => self.error(CallError::UnknownCategory { category, known: LOG_CATEGORIES.join(", ") }),
        }
    }

    // ── lifecycle ────────────────────────────────────────────────────────
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if !start.is_finite() {
            return self.error(CallError::StartTime(start));
        }
        if let Err(e) = Self::check_start_time(start, self.sim.model.ts()) {
            return self.error(e);
        }
        if let Some(s) = stop {
            if s.is_nan() || s < start {
                return self.error(CallError::StopTime { start, stop: s });
            }
        }
        self.sim.t_start = start;
        self.sim.time = start;
        Status::Ok
    }

    /// The grid `t_start + k·Ts` must be resolvable at `start`: the rounding
    /// of a time near `start` (|start|·ε) must stay below Ts/1024, far inside
    /// the half step the time rule rounds to; beyond that `t + Ts` may even
    /// round back to `t` (1e300 + 1e-3 == 1e300) and the FMU's time could
    /// never advance.
    fn check_start_time(start: f64, ts: f64) -> Result<(), CallError> {
        let max = ts / (1024.0 * f64::EPSILON);
        if start.abs() > max || start + ts == start {
            return Err(CallError::StartTimeTooLarge { start, ts, max });
        }
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        self.state = State::InitializationMode;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        // Ts may have been set after fmi2SetupExperiment
        if let Err(e) = Self::check_start_time(self.sim.t_start, self.sim.model.ts()) {
            return self.error(e);
        }
        let mut env = Env::new(self.resources.as_deref(), &mut self.log);
        if let Err(e) = self.sim.model.exit_initialization(&mut env) {
            return self.error(CallError::Model { func: "fmi2ExitInitializationMode", source: e });
        }
        self.state = State::StepComplete;
        let text = format!("initialized: Ts = {} s, t_start = {} s", self.sim.model.ts(), self.sim.t_start);
        self.log.event(text);
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        self.state = State::Terminated;
        Status::Ok
    }

    /// fmi2Reset: back to the state right after instantiation (every
    /// variable at its start value); name, logging and resources are kept.
    pub fn reset(&mut self) -> Status {
        match M::instantiate(self.resources.as_deref()) {
            Ok(model) => {
                self.sim = Snapshot { state: StateTag::Instantiated, model, t_start: 0.0, time: 0.0, last_step: StatusTag::Ok };
                self.state = State::Instantiated;
                Status::Ok
            }
            Err(e) => self.error(CallError::Model { func: "fmi2Reset", source: e }),
        }
    }

    // ── variables ────────────────────────────────────────────────────────
    /// The entry behind `vr` if it has type `T` (the error is built by [`Self::bad_entry`]).
    #[inline]
    fn entry<T: FmiValue>(vr: u32) -> Option<&'static Variable<M>> {
        match M::interface().lookup(vr) {
            Some(v) if v.var_type() == T::TYPE => Some(v),
            _ => None,
        }
    }

    /// The error for an unknown value reference or one of another type.
    #[cold]
    #[inline(never)]
    fn bad_entry<T: FmiValue>(&mut self, vr: u32, func: &'static str) -> Status {
        match M::interface().lookup(vr) {
            None => self.error(CallError::UnknownVr { func, vr }),
            Some(v) => self.error(CallError::WrongType { func, vr, name: v.name, is: v.var_type(), want: T::TYPE }),
        }
    }

    /// fmi2Get{Real,Integer,Boolean,String}: `out[i]` = value of `vrs[i]`.
    pub fn get<T: FmiValue>(&mut self, vrs: &[u32], out: &mut [T]) -> Status {
        let mut updated = false;
        for (o, &vr) in out.iter_mut().zip(vrs) {
            let Some((v, get)) = Self::entry::<T>(vr).and_then(|v| Some((v, T::getter(&v.access)?))) else {
                return self.bad_entry::<T>(vr, T::GET);
            };
            if v.causality == Causality::Output && !updated {
                let mut env = Env::new(self.resources.as_deref(), &mut self.log);
                if let Err(e) = self.sim.model.update(&mut env) {
                    return self.error(CallError::Read { func: T::GET, name: v.name, source: e });
                }
                updated = true;
            }
            match get(&self.sim.model, v.key) {
                Ok(x) => *o = x,
                Err(e) => return self.error(CallError::Read { func: T::GET, name: v.name, source: e }),
            }
        }
        Status::Ok
    }

    /// Whether `v` may be set now (outputs never; fixed parameters only
    /// before fmi2ExitInitializationMode).
    #[inline]
    fn settable_now(&self, v: &Variable<M>) -> bool {
        match v.causality {
            Causality::Output => false,
            Causality::Input => true,
            Causality::Parameter => !(v.variability == Variability::Fixed && self.state == State::StepComplete),
        }
    }

    /// The error for an entry that may not be set now.
    #[cold]
    #[inline(never)]
    fn not_settable(&mut self, func: &'static str, v: &Variable<M>) -> Status {
        match v.causality {
            Causality::Output => self.error(CallError::Output { func, name: v.name }),
            _ => self.error(CallError::FixedAfterInit { func, name: v.name }),
        }
    }

    #[cold]
    #[inline(never)]
    fn out_of_range<T: FmiValue>(&mut self, v: &Variable<M>, x: &T) -> Status {
        self.error(CallError::OutOfRange {
            func: T::SET,
            name: v.name,
            value: x.show(),
            unit: v.unit_symbol(),
            min: fmt_bound(v.min),
            max: fmt_bound(v.max),
        })
    }

    /// fmi2Set{Real,Integer,Boolean,String}: `vrs[i]` = `vals[i]`, in order,
    /// all or nothing: every value is checked against the table (known
    /// value reference of this type, settable now, inside its range) before
    /// any is applied, and if the model still rejects one while applying a
    /// batch, the model is put back as it was before the call.
    pub fn set<T: FmiValue>(&mut self, vrs: &[u32], vals: &[T]) -> Status {
        for (&vr, x) in vrs.iter().zip(vals) {
            let Some(v) = Self::entry::<T>(vr) else {
                return self.bad_entry::<T>(vr, T::SET);
            };
            if !self.settable_now(v) {
                return self.not_settable(T::SET, v);
            }
            if let Some(n) = x.as_number() {
                if n.is_nan() || n < v.min || n > v.max {
                    return self.out_of_range(v, x);
                }
            }
        }
        // a batch is undone as a whole if the model rejects a later value
        let backup = if vrs.len() > 1 { Some(self.sim.model.clone()) } else { None };
        for (&vr, x) in vrs.iter().zip(vals) {
            let Some(v) = Self::entry::<T>(vr) else {
                return self.bad_entry::<T>(vr, T::SET);
            };
            let refused = match T::call_setter(&v.access, &mut self.sim.model, v.key, x) {
                None => CallError::ReadOnly { func: T::SET, name: v.name },
                Some(Ok(())) => {
                    if v.variability == Variability::Tunable && self.state == State::StepComplete {
                        let text = format!("tunable parameter {} set at t = {} s, for the next fmi2DoStep", v.name, self.sim.time);
                        self.log.event(text);
                    }
                    continue;
                }
                Some(Err(e @ ModelError::Rejected(_))) => {
                    let shown = x.show();
                    let value = match (shown.is_empty(), v.unit_symbol()) {
                        (true, _) => String::new(),
                        (false, "") => format!(" = {shown}"),
                        (false, u) => format!(" = {shown} {u}"),
                    };
                    CallError::Rejected { func: T::SET, name: v.name, value, source: e }
                }
                Some(Err(e)) => CallError::Invalid { func: T::SET, source: e },
            };
            if let Some(m) = backup {
                self.sim.model = m;
                let st = self.error(refused);
                self.log.push(Status::Error, "logStatusError", format!("{}: none of the {} values of the call was set", T::SET, vrs.len()));
                return st;
            }
            return self.error(refused);
        }
        Status::Ok
    }

    /// fmi2GetString: fills `self.strings` (the pointers stay valid until the next call).
    pub fn get_strings(&mut self, vrs: &[u32]) -> Status {
        let mut vals = vec![String::new(); vrs.len()];
        let s = self.get::<String>(vrs, &mut vals);
        self.strings = vals.into_iter().map(|v| CString::new(v.replace('\0', "?")).unwrap_or_default()).collect();
        s
    }

    // ── stepping ─────────────────────────────────────────────────────────
    /// fmi2DoStep (module doc for the time rule).
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if !t.is_finite() {
            return self.error(CallError::CommunicationPoint(t));
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.error(CallError::StepSize(h));
        }
        let ts = self.sim.model.ts();
        let tol = TIME_TOL * ts + 4.0 * f64::EPSILON * t.abs();
        if (t - self.sim.time).abs() > tol {
            return self.error(CallError::NotNow { t, time: self.sim.time });
        }
        let t_end = t + h;
        let x = (t_end - self.sim.t_start) / ts;
        if x > MAX_TICKS_PER_STEP + self.sim.model.ticks() as f64 {
            return self.error(CallError::TooManyTicks { h, max: MAX_TICKS_PER_STEP, ts });
        }
        // Nearest grid index of t_end (x > 0 here, so `as u64` truncates; this
        // also avoids libm's round() on baseline x86-64).
        let n_end = (x.max(0.0) + 0.5) as u64;
        let mut env = Env::new(self.resources.as_deref(), &mut self.log);
        let warned = match self.sim.model.before_step(&mut env) {
            Ok(w) => w,
            Err(e) => return self.error(CallError::Model { func: "fmi2DoStep", source: e }),
        };
        match self.sim.model.step_to(n_end) {
            Ok(()) => {
                self.sim.time = t_end;
                self.sim.last_step = StatusTag::Ok;
                let mut env = Env::new(self.resources.as_deref(), &mut self.log);
                if self.sim.model.after_step(&mut env) | warned {
                    Status::Warning
                } else {
                    Status::Ok
                }
            }
            Err(ModelError::NonFinite) => {
                self.sim.time = t_end;
                self.sim.last_step = StatusTag::Error;
                self.error(CallError::NonFinite(t_end))
            }
            Err(e) => self.error(CallError::Model { func: "fmi2DoStep", source: e }),
        }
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
    pub fn snapshot(&mut self) -> Result<Snapshot<M>, Status> {
        let Some(tag) = StateTag::of(self.state) else {
            return Err(self.error(CallError::StateNotStorable(self.state.name())));
        };
        let mut s = self.sim.clone();
        s.state = tag;
        Ok(s)
    }
    /// Restore a snapshot (fmi2SetFMUstate).
    pub fn restore(&mut self, s: &Snapshot<M>) -> Status {
        self.sim = s.clone();
        self.state = s.state.state();
        Status::Ok
    }

    /// Serialize a snapshot: header (marker, GUID hash, payload length,
    /// checksum) + bincode payload.
    pub fn serialize(s: &Snapshot<M>) -> Result<Vec<u8>, StateError> {
        let payload = bincode_options().serialize(s).map_err(|e| StateError::Encode(e.to_string()))?;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&description::guid_hash::<M>().to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Parse bytes from [`Instance::serialize`]; every defect is named.
    pub fn deserialize(bytes: &[u8]) -> Result<Snapshot<M>, StateError> {
        if bytes.len() < HEADER_LEN {
            return Err(StateError::TooShort { len: bytes.len(), header: HEADER_LEN });
        }
        if &bytes[..8] != MAGIC {
            return Err(StateError::Marker { model: M::IDENTIFIER });
        }
        let word = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        if word(8) != description::guid_hash::<M>() {
            return Err(StateError::Guid { model: M::IDENTIFIER });
        }
        let len = word(16);
        let payload = &bytes[HEADER_LEN..];
        if payload.len() as u64 != len {
            return Err(StateError::Length { have: payload.len(), header: len });
        }
        if fnv1a64(payload) != word(24) {
            return Err(StateError::Checksum);
        }
        let s: Snapshot<M> = bincode_options().with_limit(len).deserialize(payload).map_err(|e| StateError::Decode(e.to_string()))?;
        Self::check_values(&s)?;
        s.model.check_state().map_err(StateError::Inconsistent)?;
        Ok(s)
    }

    /// A decoded state is checked like a set of start values before it may
    /// replace the live one: its times finite (and the time not before the
    /// start), every Real and Integer parameter and input finite and inside
    /// the range a set would allow (read through the table's getters, so
    /// this holds for every model of the layer).
    fn check_values(s: &Snapshot<M>) -> Result<(), StateError> {
        if !(s.time.is_finite() && s.t_start.is_finite() && s.time >= s.t_start) {
            return Err(StateError::Time { time: s.time, t_start: s.t_start });
        }
        for v in M::interface().variables() {
            if v.causality == Causality::Output {
                continue;
            }
            let x = match v.access {
                Access::Real { get, .. } => get(&s.model, v.key).ok(),
                Access::Integer { get, .. } => get(&s.model, v.key).ok().map(f64::from),
                _ => continue,
            };
            // a getter that fails on the state is as bad as a value out of range
            let x = x.unwrap_or(f64::NAN);
            if x.is_nan() || x < v.min || x > v.max {
                return Err(StateError::OutOfRange {
                    name: v.name,
                    value: fmt_number(x),
                    unit: v.unit_symbol(),
                    min: fmt_bound(v.min),
                    max: fmt_bound(v.max),
                });
            }
        }
        Ok(())
    }
}

use bincode::Options;
fn bincode_options() -> impl Options {
    bincode::DefaultOptions::new().with_fixint_encoding().with_little_endian()
}

/// Marker of a serialized state of this layer (format version 1).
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
