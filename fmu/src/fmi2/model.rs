//! The model side of the layer: the [`Model`] trait, the variable table a
//! model declares ([`Variable`], [`Access`]) and its per-model statics
//! ([`Interface`]: table, value-reference index, GUID, live-handle registries).
//!
//! A model is a plain Rust value (`Clone + Serialize`, so FMU states are a
//! copy of it) that knows nothing of FMI: the layer owns the state machine,
//! the time rule, logging, snapshots and every check a variable table can
//! express (unknown value reference, wrong type, output or fixed parameter
//! set at the wrong time, range). A model only stores and reads values and
//! advances itself tick by tick.

use std::path::Path;
use std::sync::OnceLock;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use testlung::units::Unit;

use super::error::ModelError;
use super::log::Log;
use super::registry::Registry;

/// The FMI type, causality and variability names are the core variable
/// table's (defined once, in `testlung::variables`), so both tables speak
/// the same words.
pub use testlung::variables::{Causality, VarType, Variability};

/// Reads a value of type `T` at the edge unit; the `usize` is the entry's [`Variable::key`].
pub type Get<M, T> = fn(&M, usize) -> Result<T, ModelError>;
/// Writes a value of type `T` (already type-, causality- and range-checked by the layer).
pub type Set<M, T> = fn(&mut M, usize, T) -> Result<(), ModelError>;
/// Writes a String value.
pub type SetStr<M> = fn(&mut M, usize, &str) -> Result<(), ModelError>;

/// How the layer reads and writes one entry. `set: None` = read-only
/// (outputs). Values are in the entry's unit; the model converts.
pub enum Access<M> {
    Real { get: Get<M, f64>, set: Option<Set<M, f64>> },
    Integer { get: Get<M, i32>, set: Option<Set<M, i32>> },
    Boolean { get: Get<M, bool>, set: Option<Set<M, bool>> },
    String { get: Get<M, String>, set: Option<SetStr<M>> },
}

impl<M> Clone for Access<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Access<M> {}

/// One entry of a model's variable table.
pub struct Variable<M: 'static> {
    /// Name in modelDescription.xml (structured names use dots).
    pub name: &'static str,
    /// Value reference, unique in the table.
    pub vr: u32,
    pub description: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    /// Unit at the interface, with its SI factor (declared in `UnitDefinitions`).
    pub unit: Option<Unit>,
    /// Allowed range at the interface, inclusive (Real, Integer; ±∞ = open).
    /// The layer refuses a set outside it with an error naming both bounds.
    pub min: f64,
    pub max: f64,
    /// For outputs: depends on the inputs at the same instant (direct
    /// feed-through, declared in `ModelStructure`).
    pub feedthrough: bool,
    /// For inputs: acts from the next step on only, so no output depends on
    /// it at the same instant (left out of the feed-through outputs'
    /// dependencies in `ModelStructure`).
    pub delayed: bool,
    /// The model's own index passed to the accessors (e.g. a position in another table).
    pub key: usize,
    pub access: Access<M>,
}

impl<M> Clone for Variable<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Variable<M> {}

impl<M> Variable<M> {
    const fn new(name: &'static str, vr: u32, causality: Causality, variability: Variability, access: Access<M>) -> Self {
        Variable {
            name,
            vr,
            description: "",
            causality,
            variability,
            unit: None,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
            feedthrough: false,
            delayed: false,
            key: 0,
            access,
        }
    }
    /// A Real entry; `set` is required for parameters and inputs.
    pub const fn real(
        name: &'static str,
        vr: u32,
        causality: Causality,
        variability: Variability,
        get: Get<M, f64>,
        set: Option<Set<M, f64>>,
    ) -> Self {
        Self::new(name, vr, causality, variability, Access::Real { get, set })
    }
    /// An Integer entry (give it a finite [`Variable::range`]).
    pub const fn integer(
        name: &'static str,
        vr: u32,
        causality: Causality,
        variability: Variability,
        get: Get<M, i32>,
        set: Option<Set<M, i32>>,
    ) -> Self {
        let mut v = Self::new(name, vr, causality, variability, Access::Integer { get, set });
        v.min = i32::MIN as f64;
        v.max = i32::MAX as f64;
        v
    }
    pub const fn boolean(
        name: &'static str,
        vr: u32,
        causality: Causality,
        variability: Variability,
        get: Get<M, bool>,
        set: Option<Set<M, bool>>,
    ) -> Self {
        Self::new(name, vr, causality, variability, Access::Boolean { get, set })
    }
    /// A String entry (an enumeration-like mode is a String whose setter
    /// lists the allowed values in its error).
    pub const fn string(
        name: &'static str,
        vr: u32,
        causality: Causality,
        variability: Variability,
        get: Get<M, String>,
        set: Option<SetStr<M>>,
    ) -> Self {
        Self::new(name, vr, causality, variability, Access::String { get, set })
    }
    pub const fn describe(mut self, description: &'static str) -> Self {
        self.description = description;
        self
    }
    pub const fn unit(mut self, unit: Unit) -> Self {
        self.unit = Some(unit);
        self
    }
    pub const fn range(mut self, min: f64, max: f64) -> Self {
        self.min = min;
        self.max = max;
        self
    }
    pub const fn feedthrough(mut self) -> Self {
        self.feedthrough = true;
        self
    }
    /// An input no output depends on at the same instant ([`Variable::delayed`]).
    pub const fn delayed(mut self) -> Self {
        self.delayed = true;
        self
    }
    pub const fn key(mut self, key: usize) -> Self {
        self.key = key;
        self
    }

    pub fn var_type(&self) -> VarType {
        match self.access {
            Access::Real { .. } => VarType::Real,
            Access::Integer { .. } => VarType::Integer,
            Access::Boolean { .. } => VarType::Boolean,
            Access::String { .. } => VarType::String,
        }
    }
    pub fn unit_symbol(&self) -> &'static str {
        self.unit.map(|u| u.symbol).unwrap_or("")
    }
}

/// Start, stop and step of `<DefaultExperiment>`, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
}

/// The facts of a model that are not in its variable table.
#[derive(Debug, Clone)]
pub struct ModelInfo {
    /// `description` of `<fmiModelDescription>`.
    pub description: &'static str,
    /// Description of the `logEvents` category (what the model reports there).
    pub log_events: &'static str,
    pub default_experiment: DefaultExperiment,
    /// Title (`<h1>`) of documentation/index.html.
    pub doc_title: &'static str,
    /// HTML between the title and the generated tables of the documentation page.
    pub doc_body: String,
    /// `resources/README.txt` of the .fmu.
    pub resources_readme: &'static str,
}

/// What a model may use during a lifecycle call: the FMU's `resources/`
/// directory and the instance's log.
pub struct Env<'a> {
    pub resources: Option<&'a Path>,
    log: &'a mut Log,
}

impl<'a> Env<'a> {
    pub(crate) fn new(resources: Option<&'a Path>, log: &'a mut Log) -> Self {
        Env { resources, log }
    }
    /// Log to `logEvents`.
    pub fn event(&mut self, text: String) {
        self.log.event(text);
    }
    /// Log to `logStatusWarning`.
    pub fn warning(&mut self, text: String) {
        self.log.warning(text);
    }
}

/// A simulation model behind the FMI 2.0 Co-Simulation layer.
///
/// The layer calls, in FMI order: [`Model::instantiate`] (fmi2Instantiate,
/// fmi2Reset), the setters of the table (any time the state table and the
/// variability allow), [`Model::exit_initialization`], then per
/// `fmi2DoStep` [`Model::step_to`] with the tick index the time rule
/// computes; before the first output of an `fmi2Get…` it calls
/// [`Model::update`]. An FMU state is a clone of the model.
pub trait Model: Clone + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned + 'static {
    /// FMI model identifier: the name of the shared library, of the .fmu and of the model.
    const IDENTIFIER: &'static str;
    /// Description, default experiment, documentation.
    fn info() -> ModelInfo;
    /// The model's variable table and statics (one `static OnceLock` in the model file).
    fn interface() -> &'static Interface<Self>;
    /// A model with every variable at its start value.
    fn instantiate(resources: Option<&Path>) -> Result<Self, ModelError>;
    /// The fixed control step Ts, s (> 0; may be a fixed parameter).
    fn ts(&self) -> f64;
    /// Ticks done since the start of the experiment (tick k ends at t_start + k·Ts).
    fn ticks(&self) -> u64;
    /// Advance to tick `k_end` (≥ [`Model::ticks`]) with the inputs as set.
    /// `Err` if a value became non-finite or the model cannot step; the
    /// layer then reports `fmi2Error`.
    fn step_to(&mut self, k_end: u64) -> Result<(), ModelError>;
    /// Called by fmi2DoStep before [`Model::step_to`]: apply what was set
    /// since the last step (e.g. check a consistent set of tunable
    /// parameters). `Ok(true)`: something was logged as a warning (the step
    /// then returns fmi2Warning); `Err`: the step is refused with fmi2Error.
    fn before_step(&mut self, _env: &mut Env) -> Result<bool, ModelError> {
        Ok(false)
    }
    /// Called by fmi2DoStep after a successful [`Model::step_to`]; `true`
    /// if a warning was logged (the step returns fmi2Warning).
    fn after_step(&mut self, _env: &mut Env) -> bool {
        false
    }
    /// Bring derived outputs up to date after sets and steps (called before
    /// outputs are read; must be cheap when nothing changed).
    fn update(&mut self, _env: &mut Env) -> Result<(), ModelError> {
        Ok(())
    }
    /// fmi2ExitInitializationMode: build what the fixed parameters define.
    /// From here on only inputs and tunable parameters change.
    fn exit_initialization(&mut self, _env: &mut Env) -> Result<(), ModelError> {
        Ok(())
    }
    /// Check a deserialized state for consistency.
    fn check_state(&self) -> Result<(), ModelError> {
        Ok(())
    }
}

/// A value derived from a model's state but not part of it (e.g. the
/// outputs of the current tick): never serialized, never compared, and a
/// clone is empty, so a stored FMU state never carries a stale value.
#[derive(Debug, Default)]
pub struct Cache<T>(Option<T>);

impl<T> Cache<T> {
    pub const fn empty() -> Self {
        Cache(None)
    }
    #[inline]
    pub fn get(&self) -> Option<&T> {
        self.0.as_ref()
    }
    #[inline]
    pub fn is_set(&self) -> bool {
        self.0.is_some()
    }
    #[inline]
    pub fn set(&mut self, v: T) {
        self.0 = Some(v);
    }
    #[inline]
    pub fn clear(&mut self) {
        self.0 = None;
    }
}
impl<T> Clone for Cache<T> {
    fn clone(&self) -> Self {
        Cache(None)
    }
}
impl<T> PartialEq for Cache<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
impl<T> Serialize for Cache<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_unit()
    }
}
impl<'de, T> Deserialize<'de> for Cache<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <()>::deserialize(d)?;
        Ok(Cache(None))
    }
}

/// Largest value reference the dense index covers.
const MAX_INDEXED_VR: u32 = 1 << 16;

/// The per-model statics: the variable table, its index by value
/// reference, the GUID, and the registries of live instances and FMU states.
pub struct Interface<M: 'static> {
    vars: Vec<Variable<M>>,
    index: Vec<u32>,
    pub(crate) guid: OnceLock<String>,
    pub(crate) instances: Registry,
    pub(crate) states: Registry,
}

impl<M: 'static> Interface<M> {
    /// Index the table (entries with a value reference above 65536 are not
    /// indexed; [`Interface::check`] reports them).
    pub fn new(vars: Vec<Variable<M>>) -> Self {
        let max = vars.iter().map(|v| v.vr).filter(|&vr| vr < MAX_INDEXED_VR).max().unwrap_or(0) as usize;
        let mut index = vec![u32::MAX; max + 1];
        for (i, v) in vars.iter().enumerate() {
            if let Some(slot) = index.get_mut(v.vr as usize) {
                *slot = i as u32;
            }
        }
        Interface { vars, index, guid: OnceLock::new(), instances: Registry::new(), states: Registry::new() }
    }
    /// The table, in modelDescription.xml order.
    pub fn variables(&self) -> &[Variable<M>] {
        &self.vars
    }
    /// The entry with value reference `vr`.
    #[inline]
    pub fn lookup(&self, vr: u32) -> Option<&Variable<M>> {
        let i = *self.index.get(vr as usize)?;
        self.vars.get(i as usize)
    }
    pub fn by_name(&self, name: &str) -> Option<&Variable<M>> {
        self.vars.iter().find(|v| v.name == name)
    }
    /// Defects of the table: duplicate names or value references, value
    /// references beyond the index, missing setters, Integer entries
    /// without a finite range, empty ranges. Every model's tests call this.
    pub fn check(&self) -> Result<(), String> {
        let mut errs = Vec::new();
        for (i, a) in self.vars.iter().enumerate() {
            for b in &self.vars[i + 1..] {
                if a.name == b.name {
                    errs.push(format!("name `{}` twice", a.name));
                }
                if a.vr == b.vr {
                    errs.push(format!("value reference {} for `{}` and `{}`", a.vr, a.name, b.name));
                }
            }
            if a.vr >= MAX_INDEXED_VR {
                errs.push(format!("`{}`: value reference {} ≥ {MAX_INDEXED_VR}", a.name, a.vr));
            }
            let settable = match a.access {
                Access::Real { set, .. } => set.is_some(),
                Access::Integer { set, .. } => set.is_some(),
                Access::Boolean { set, .. } => set.is_some(),
                Access::String { set, .. } => set.is_some(),
            };
            if a.causality != Causality::Output && !settable {
                errs.push(format!("`{}` is an input or parameter without a setter", a.name));
            }
            if a.var_type() == VarType::Integer && !(a.min.is_finite() && a.max.is_finite()) {
                errs.push(format!("Integer `{}` needs a finite range", a.name));
            }
            if a.min > a.max || a.min.is_nan() || a.max.is_nan() {
                errs.push(format!("`{}`: empty range {} … {}", a.name, a.min, a.max));
            }
            if self.lookup(a.vr).is_none_or(|v| v.name != a.name) {
                errs.push(format!("`{}` not found by its value reference {}", a.name, a.vr));
            }
        }
        if errs.is_empty() {
            Ok(())
        } else {
            Err(errs.join("; "))
        }
    }
}
