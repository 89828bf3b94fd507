//! The variable table: every parameter, input and output of the test lung,
//! declared once.
//!
//! This table drives the configuration file (TOML keys are the names, values
//! in the units given here), the FMU's `modelDescription.xml` and its
//! get/set dispatch, the generated documentation and the columns of trace
//! files. Names are structured with dots (`lung.compliance`); the part before
//! the first dot is the TOML section. Values at this edge are in the
//! clinical unit of the entry; accessors read and write [`Params`] and
//! [`Sample`] in SI, and the conversion happens in [`Variable::to_edge`] /
//! [`Variable::to_si`] through [`crate::units`]. Start values are read from
//! `Params::default()`, never written twice.

use crate::closed_loop::Sample;
use crate::params::{BreakawayReversal, ControllerKind, FlowSource, Params, ReductionMethod, UnknownName};
use crate::units::{self, fmt_edge, Unit};
use crate::ventilation::{edge, SegmentOn};

/// Error setting an entry of the table; every message names the entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VariableError {
    /// A number outside the entry's range (or NaN); value and bounds in
    /// the entry's edge unit.
    #[error("{name} = {} is out of range: allowed {} … {}", with_unit(*.value, .unit), fmt_edge(*.min), with_unit(*.max, .unit))]
    OutOfRange { name: &'static str, value: f64, unit: &'static str, min: f64, max: f64 },
    /// The entry is of another kind (`kind` with its article: "a Real").
    #[error("{name} is not {kind} parameter")]
    WrongKind { name: &'static str, kind: &'static str },
    /// A text value that is none of the allowed words.
    #[error("{name}: {source}")]
    Value { name: &'static str, source: UnknownName },
}

/// `value unit`, the value through [`fmt_edge`] (no unit for counts).
fn with_unit(x: f64, unit: &str) -> String {
    if unit.is_empty() {
        fmt_edge(x)
    } else {
        format!("{} {unit}", fmt_edge(x))
    }
}

/// Check `value` (in the edge unit `unit`) against the inclusive range
/// `min … max` of the entry `name`; NaN is always outside. Shared by this
/// table and the runtime's key table, so both say it the same way.
pub fn check_range(name: &'static str, unit: &'static str, min: f64, max: f64, value: f64) -> Result<(), VariableError> {
    if value.is_nan() || value < min || value > max {
        return Err(VariableError::OutOfRange { name, value, unit, min, max });
    }
    Ok(())
}

/// Digits with an optional decimal part (`7`, `7.0`, `6.50`): the
/// spellings of a number that a numeric choice accepts (no sign, exponent,
/// blanks or `inf`).
fn is_plain_decimal(s: &str) -> bool {
    let (int, frac) = s.split_once('.').unwrap_or((s, "0"));
    !int.is_empty() && !frac.is_empty() && int.bytes().all(|b| b.is_ascii_digit()) && frac.bytes().all(|b| b.is_ascii_digit())
}

/// The word of `words` that is a plain decimal equal to `x`.
fn numeric_word(words: &[&'static str], x: f64) -> Option<&'static str> {
    words.iter().copied().find(|w| is_plain_decimal(w) && w.parse::<f64>().is_ok_and(|y| y == x))
}

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

/// FMI variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Set before initialization only (the controller is re-synthesized).
    Fixed,
    /// May change during the run (applied at the next step).
    Tunable,
    /// Continuous-time signal.
    Continuous,
    /// Changes only at steps (Boolean outputs).
    Discrete,
}

/// Where an entry is available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// Configuration files, command line and FMU.
    All,
    /// Configuration files and command line only (e.g. run length).
    ConfigOnly,
    /// FMU only (a scalar view of something the configuration holds richer).
    FmuOnly,
}

/// How an entry is read and written. Real accessors work in SI.
#[derive(Clone, Copy)]
pub enum Access {
    Real { get: fn(&Params) -> f64, set: fn(&mut Params, f64) },
    Integer { get: fn(&Params) -> i64, set: fn(&mut Params, i64) },
    Boolean { get: fn(&Params) -> bool, set: fn(&mut Params, bool) },
    /// A string parameter; `set` validates and says what is allowed.
    /// `choices`: the words a choice key allows (`None` for free text such
    /// as a file name); a choice whose words are numbers (`lung.tube`:
    /// `6.0` … `8.0`) is also set from a number, or from the same number
    /// spelled otherwise (`7`, `7.0`, `"7"`): [`Variable::set_string`].
    String { get: fn(&Params) -> String, set: fn(&mut Params, &str) -> Result<(), UnknownName>, choices: Option<fn() -> Vec<&'static str>> },
    /// The FMU input (its start value is read from `Params`).
    Input { get: fn(&Params) -> f64 },
    /// An Integer FMU input of the model's own state, not of `Params`
    /// (start value `start`).
    InputInt { start: i64 },
    /// A Real output read from (and, for reading logs back, written to) the
    /// sample of a step (SI).
    Output { get: fn(&Sample) -> f64, set: fn(&mut Sample, f64) },
    /// A Boolean output.
    OutputBool { get: fn(&Sample) -> bool, set: fn(&mut Sample, bool) },
    /// An Integer output (counts and codes).
    OutputInt { get: fn(&Sample) -> i64, set: fn(&mut Sample, i64) },
}

/// One entry of the table.
#[derive(Clone, Copy)]
pub struct Variable {
    /// Structured name, e.g. `lung.compliance`; plain for inputs/outputs.
    pub name: &'static str,
    /// FMI value reference (unique per type; here unique overall).
    pub vr: u32,
    pub causality: Causality,
    pub variability: Variability,
    /// Unit at the edge (None = dimensionless count, flag or text).
    pub unit: Option<Unit>,
    /// Allowed range at the edge, inclusive, in `unit` (Real and Integer).
    pub min: f64,
    pub max: f64,
    pub description: &'static str,
    pub scope: Scope,
    pub access: Access,
}

/// Type of an entry as FMI names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl Variable {
    pub fn var_type(&self) -> VarType {
        match self.access {
            Access::Real { .. } | Access::Input { .. } | Access::Output { .. } => VarType::Real,
            Access::Integer { .. } | Access::OutputInt { .. } | Access::InputInt { .. } => VarType::Integer,
            Access::Boolean { .. } | Access::OutputBool { .. } => VarType::Boolean,
            Access::String { .. } => VarType::String,
        }
    }
    /// SI → edge unit.
    pub fn to_edge(&self, si: f64) -> f64 {
        match self.unit {
            Some(u) => u.from_si(si),
            None => si,
        }
    }
    /// Edge unit → SI.
    pub fn to_si(&self, edge: f64) -> f64 {
        match self.unit {
            Some(u) => u.to_si(edge),
            None => edge,
        }
    }
    /// Unit symbol, or "" when dimensionless.
    pub fn unit_symbol(&self) -> &'static str {
        self.unit.map(|u| u.symbol).unwrap_or("")
    }
    /// Check an edge value against the range; the error names the entry,
    /// the value, the unit and the allowed range.
    pub fn check_range(&self, edge: f64) -> Result<(), VariableError> {
        check_range(self.name, self.unit_symbol(), self.min, self.max, edge)
    }
    /// Start value at the edge for a Real entry (from `Params::default()`).
    pub fn start_real(&self, p: &Params) -> Option<f64> {
        match self.access {
            Access::Real { get, .. } | Access::Input { get } => Some(self.to_edge(get(p))),
            _ => None,
        }
    }
    /// Read a Real parameter/input of `p` at the edge (None for other kinds).
    pub fn get_real(&self, p: &Params) -> Option<f64> {
        self.start_real(p)
    }
    /// Set a Real parameter of `p` from an edge value, range-checked.
    pub fn set_real(&self, p: &mut Params, edge: f64) -> Result<(), VariableError> {
        match self.access {
            Access::Real { set, .. } => {
                self.check_range(edge)?;
                set(p, self.to_si(edge));
                Ok(())
            }
            _ => Err(VariableError::WrongKind { name: self.name, kind: "a Real" }),
        }
    }
    /// Set an Integer parameter, range-checked.
    pub fn set_integer(&self, p: &mut Params, v: i64) -> Result<(), VariableError> {
        match self.access {
            Access::Integer { set, .. } => {
                self.check_range(v as f64)?;
                set(p, v);
                Ok(())
            }
            _ => Err(VariableError::WrongKind { name: self.name, kind: "an Integer" }),
        }
    }
    /// Set a Boolean parameter.
    pub fn set_boolean(&self, p: &mut Params, v: bool) -> Result<(), VariableError> {
        match self.access {
            Access::Boolean { set, .. } => {
                set(p, v);
                Ok(())
            }
            _ => Err(VariableError::WrongKind { name: self.name, kind: "a Boolean" }),
        }
    }
    /// Set a String parameter (validated by the entry). A choice key whose
    /// words are numbers takes the same number spelled as digits with an
    /// optional decimal part too (`lung.tube`: `7`, `7.00` for `7.0`).
    pub fn set_string(&self, p: &mut Params, v: &str) -> Result<(), VariableError> {
        match self.access {
            Access::String { set, choices, .. } => {
                let word = match choices.map(|c| c()) {
                    Some(words) if !words.contains(&v) && is_plain_decimal(v) => {
                        v.parse::<f64>().ok().and_then(|x| numeric_word(&words, x)).unwrap_or(v)
                    }
                    _ => v,
                };
                set(p, word).map_err(|source| VariableError::Value { name: self.name, source })
            }
            _ => Err(VariableError::WrongKind { name: self.name, kind: "a String" }),
        }
    }
    /// The words a choice key allows (`None`: free text, or not a String).
    pub fn choices(&self) -> Option<Vec<&'static str>> {
        match self.access {
            Access::String { choices: Some(c), .. } => Some(c()),
            _ => None,
        }
    }
    /// Whether some word of this choice key is a number (then a number
    /// sets it: [`Variable::numeric_choice`]).
    pub fn has_numeric_choices(&self) -> bool {
        self.choices().is_some_and(|w| w.iter().any(|c| is_plain_decimal(c)))
    }
    /// The word of this choice key that is the number `x` (`lung.tube`:
    /// 7 → `7.0`), if any.
    pub fn numeric_choice(&self, x: f64) -> Option<&'static str> {
        numeric_word(&self.choices()?, x)
    }
    /// Read any output of a sample as a number at the edge (Booleans 0/1).
    #[inline]
    pub fn output_edge(&self, s: &Sample) -> Option<f64> {
        match self.access {
            Access::Output { get, .. } => Some(self.to_edge(get(s))),
            Access::OutputBool { get, .. } => Some(get(s) as u8 as f64),
            Access::OutputInt { get, .. } => Some(get(s) as f64),
            _ => None,
        }
    }
    /// Set any output of a sample from an edge number (reading traces back).
    pub fn set_output_edge(&self, s: &mut Sample, x: f64) {
        match self.access {
            Access::Output { set, .. } => set(s, self.to_si(x)),
            Access::OutputBool { set, .. } => set(s, x != 0.0),
            Access::OutputInt { set, .. } => set(s, x as i64),
            _ => {}
        }
    }
    /// Read a Real output of a sample at the edge.
    pub fn output_real(&self, s: &Sample) -> Option<f64> {
        match self.access {
            Access::Output { get, .. } => Some(self.to_edge(get(s))),
            _ => None,
        }
    }
}

macro_rules! real {
    ($name:literal, $vr:literal, $var:ident, $unit:expr, $min:expr, $max:expr, $desc:literal, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Parameter, variability: Variability::$var,
            unit: $unit, min: $min, max: $max, description: $desc, scope: Scope::All,
            access: Access::Real { get: |p| p.$($field).+, set: |p, v| p.$($field).+ = v },
        }
    };
}
macro_rules! boolean {
    ($name:literal, $vr:literal, $var:ident, $desc:literal, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Parameter, variability: Variability::$var,
            unit: None, min: 0.0, max: 1.0, description: $desc, scope: Scope::All,
            access: Access::Boolean { get: |p| p.$($field).+, set: |p, v| p.$($field).+ = v },
        }
    };
}
macro_rules! integer {
    ($name:literal, $vr:literal, $var:ident, $min:expr, $max:expr, $desc:literal, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Parameter, variability: Variability::$var,
            unit: None, min: $min, max: $max, description: $desc, scope: Scope::All,
            access: Access::Integer { get: |p| p.$($field).+ as i64, set: |p, v| p.$($field).+ = v as _ },
        }
    };
}
macro_rules! string {
    ($name:literal, $vr:literal, $var:ident, $desc:literal, $ty:ty, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Parameter, variability: Variability::$var,
            unit: None, min: 0.0, max: 0.0, description: $desc, scope: Scope::All,
            access: Access::String {
                get: |p| p.$($field).+.name().to_string(),
                set: |p, v| {
                    p.$($field).+ = <$ty>::parse(v)?;
                    Ok(())
                },
                choices: Some(|| <$ty>::ALL.iter().map(|x| x.1).collect()),
            },
        }
    };
}
macro_rules! output_bool {
    ($name:literal, $vr:literal, $desc:literal, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Output, variability: Variability::Discrete,
            unit: None, min: 0.0, max: 1.0, description: $desc, scope: Scope::All,
            access: Access::OutputBool { get: |s| s.$($field).+, set: |s, v| s.$($field).+ = v },
        }
    };
}
macro_rules! output_int {
    ($name:literal, $vr:literal, $desc:literal, $($field:ident).+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Output, variability: Variability::Discrete,
            unit: None, min: 0.0, max: i32::MAX as f64, description: $desc, scope: Scope::All,
            access: Access::OutputInt { get: |s| s.$($field).+ as i64, set: |s, v| s.$($field).+ = v as _ },
        }
    };
}
macro_rules! output_discrete {
    ($name:literal, $vr:literal, $unit:expr, $desc:literal, $($field:tt)+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Output, variability: Variability::Discrete,
            unit: Some($unit), min: f64::NEG_INFINITY, max: f64::INFINITY, description: $desc, scope: Scope::All,
            access: Access::Output { get: |s| s.$($field)+, set: |s, v| s.$($field)+ = v },
        }
    };
}
macro_rules! output {
    ($name:literal, $vr:literal, $unit:expr, $desc:literal, $($field:tt)+) => {
        Variable {
            name: $name, vr: $vr, causality: Causality::Output, variability: Variability::Continuous,
            unit: Some($unit), min: f64::NEG_INFINITY, max: f64::INFINITY, description: $desc, scope: Scope::All,
            access: Access::Output { get: |s| s.$($field)+, set: |s, v| s.$($field)+ = v },
        }
    };
}

/// The table. Value references are stable: append new entries with new
/// numbers, never renumber.
pub static VARIABLES: &[Variable] = &[
    // ── input ─────────────────────────────────────────────────────────────
    Variable {
        name: "p_aw", vr: 0, causality: Causality::Input, variability: Variability::Continuous,
        unit: Some(units::HPA), min: -100.0, max: 200.0,
        description: "Airway pressure at the test-lung entrance (from the ventilator)",
        scope: Scope::All, access: Access::Input { get: |p| p.sim.p_aw },
    },
    Variable {
        name: "ventilator_phase", vr: 41, causality: Causality::Input, variability: Variability::Discrete,
        unit: None, min: 0.0, max: 1.0,
        description: "The ventilator's phase over the coming communication step, 1 inspiration, 0 expiration (Ventilator.fmu: `phase`): what the on-line breath analysis segments on with monitor.breath_segment = \"phase\", which needs it set before every fmi2DoStep; no output depends on it at the same instant, and the other rules ignore it",
        scope: Scope::FmuOnly, access: Access::InputInt { start: 0 },
    },
    // ── outputs ───────────────────────────────────────────────────────────
    output!("flow", 1, units::L_PER_S, "Measured airway flow of the test lung, positive into the lung", meas.flow_m3ps),
    output!("volume", 2, units::LITRE, "Plate volume A·h of the true plate height above the lower end stop (not the lung model's volume, no FRC offset)", volume),
    output!("h", 3, units::MM, "Measured plate height above the lower end stop", meas.h_m),
    output!("u", 4, units::PERCENT, "PWM duty written to the VCA (positive pushes the plate up)", u),
    output!("flow_ref", 5, units::L_PER_S, "Reference flow (mean over the coming control step)", flow_ref),
    output!("h_ref", 6, units::MM, "Reference plate height h*", h_ref),
    output!("p_mus", 7, units::HPA, "Muscle pressure of the lung model (0 when replaying)", lung.p_mus),
    output!("p_aw_meas", 8, units::HPA, "Measured airway pressure (with sensor noise)", meas.p_aw_pa),
    output!("p_bel", 9, units::HPA, "Measured pressure at the plate", meas.p_bel_pa),
    output!("flow_true", 10, units::L_PER_S, "True flow of the virtual rig (no sensor noise)", flow),
    output!("h_true", 11, units::MM, "True plate height of the virtual rig", h),
    output!("u_demand", 12, units::PERCENT, "Duty demanded by feedback + feed-forward, before saturation", u_demand),
    Variable {
        name: "saturated", vr: 13, causality: Causality::Output, variability: Variability::Discrete,
        unit: None, min: 0.0, max: 1.0, description: "Whether the duty demand exceeded the duty limit",
        scope: Scope::All, access: Access::OutputBool { get: |s| s.saturated, set: |s, v| s.saturated = v },
    },
    // ── patient outputs ───────────────────────────────────────────────────
    output!("lung_volume", 14, units::LITRE, "Patient lung volume above its relaxed volume (sum of the compartments; sigmoid: the curve's volume)", lung.volume),
    output!("lung_volume_1", 15, units::LITRE, "Volume of compartment 1", lung.volume_c[0]),
    output!("lung_volume_2", 16, units::LITRE, "Volume of compartment 2 (0 with one compartment)", lung.volume_c[1]),
    output!("lung_flow_1", 17, units::L_PER_S, "Flow into compartment 1 (mean over the coming step)", lung.flow_c[0]),
    output!("lung_flow_2", 18, units::L_PER_S, "Flow into compartment 2 (opposite signs of the two: pendelluft)", lung.flow_c[1]),
    output!("p_alv_1", 19, units::HPA, "Alveolar pressure of compartment 1 (elastic recoil + p_mus)", lung.p_alv[0]),
    output!("p_alv_2", 20, units::HPA, "Alveolar pressure of compartment 2", lung.p_alv[1]),
    output_int!("effort_phase", 21, "Effort phase: 0 rest, 1 inspiratory, 2 expiratory", lung.phase),
    output_int!("onset_count", 22, "Effort onsets so far (increments at the exact step of each onset)", lung.onset_count),
    output!("time_since_onset", 23, units::SECOND, "Time since the last effort onset (0 before the first)", lung.time_since_onset),
    output_bool!("rig_on_stop", 24, "The plate rests on an end stop: the rig cannot deliver the patient's flow", on_stop),
    output_bool!("tracking_ok", 25, "False while the flow error exceeds monitor.flow_error for longer than monitor.flow_error_time", tracking_ok),
    output_bool!("rig_volume_ok", 37, "False while the last reference cycle's tidal volume was not delivered: the true plate volume's excursion over the cycle missed the reference's by more than monitor.volume_error and monitor.volume_floor (true before the first scored cycle; docs/patients.md §12)", volume_ok),
    output_discrete!("rig_volume_error", 38, units::PERCENT, "Last scored reference cycle: (delivered − reference) tidal excursion / reference, negative = the rig delivered less (0 before the first)", volume_error),
    output_int!("rig_volume_cycles", 39, "Reference cycles scored by the tidal-volume criterion so far (rig_volume_ok and rig_volume_error change when this does)", volume_cycles),
    // ── per-breath outputs of the on-line analysis (docs/ventilation.md § On-line outputs) ──
    output_int!("breath_count", 26, "Breaths the on-line analysis has made final (a breath is final at the next breath's start — under the flow rule once that one has inspired 0.5 mL — a triggered one also once its effort's p_mus nadir is confirmed); the breath_* outputs below are that breath's and change only when this count does; it rises by one at a time — breaths final at the same step are shown one per step, in the FMU one per communication step", breath.count),
    output_discrete!("breath_vt_insp", 27, edge::ML, "Last final breath: inspired volume V(end of inspiration) − V(start), from the plate volume", breath.vt_insp),
    output_discrete!("breath_vt_exp", 28, edge::ML, "Last final breath: expired volume V(end of inspiration) − V(next start)", breath.vt_exp),
    output_discrete!("breath_pip", 29, units::HPA, "Last final breath: peak airway pressure over the inspiration", breath.pip),
    output_discrete!("breath_peep", 30, units::HPA, "Last final breath: end-expiratory airway pressure before it (before the trigger dip of its effort)", breath.peep),
    output_discrete!("breath_t_i", 31, units::SECOND, "Last final breath: inspiratory time T_i", breath.t_i),
    output_discrete!("breath_trigger_delay", 32, units::SECOND, "Last final breath: effort onset → the first sample with p_aw above its pre-effort value + 0.5 hPa; 0 when not computable (untriggered or double-triggered breath)", breath.trigger_delay),
    output_discrete!("breath_cycling_delay", 33, units::SECOND, "Last final breath: end of inspiration − end of the effort's neural inspiration (p_mus nadir), negative = premature; 0 when not computable (untriggered breath)", breath.cycling_delay),
    output_int!("breath_asynchrony", 34, "Last final breath: asynchrony bit set, 0 synchronous; 1 double trigger, 2 auto-trigger, 4 premature cycling, 8 delayed cycling, 16 reverse trigger (docs/ventilation.md § Asynchrony)", breath.code),
    output_discrete!("breath_asynchrony_index", 35, units::PERCENT, "Running asynchrony index over the final breaths: 100·(asynchronous breaths + their ineffective efforts)/(breaths + their ineffective efforts)", breath.asynchrony_index),
    output_bool!("breath_mandatory", 40, "Last final breath: untriggered and at the ventilator's set or backup interval after the previous start (monitor.backup_rate): time-triggered, not an auto-trigger; false when the rate is not set", breath.mandatory),
    output_bool!("breath_triggered", 36, "Last final breath: an effort was in progress at its start (patient-triggered)", breath.triggered),
    // ── patient preset ────────────────────────────────────────────────────
    Variable {
        name: "patient", vr: 90, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Patient preset (docs/patients.md); setting it rewrites every lung.* and effort.* key and the breath analysis' monitor.breath_flow_on/_off (sized for its flow), later keys override",
        scope: Scope::All,
        access: Access::String {
            get: |p| p.patient.preset.clone(),
            set: |p, v| crate::patient::table::apply_preset(p, v).map_err(|_| UnknownName {
                what: "patient preset",
                value: v.to_string(),
                allowed: crate::patient::PRESETS.iter().map(|x| x.name).collect(),
            }),
            choices: Some(|| crate::patient::PRESETS.iter().map(|x| x.name).collect()),
        },
    },
    Variable {
        name: "scenario", vr: 91, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Scenario file (TOML timeline of parameter changes, docs/patients.md §9); absolute, or relative to the FMU resources / the config file",
        scope: Scope::All,
        access: Access::String { get: |p| p.scenario.clone(), set: |p, v| { p.scenario = v.to_string(); Ok(()) }, choices: None },
    },
    // ── lung mechanics and effort (tunable) ───────────────────────────────
    real!("lung.resistance", 100, Tunable, Some(units::HPA_S_PER_L), 0.01, 100.0, "Airway resistance R of the lung model, eq. (14) of Lohse et al.", lung.resistance),
    real!("lung.compliance", 101, Tunable, Some(units::L_PER_HPA), 1e-4, 0.5, "Compliance C of the lung model, eq. (14) of Lohse et al.", lung.compliance),
    real!("lung.k2", 102, Tunable, Some(units::HPA_S2_PER_L2), 0.0, 200.0, "Rohrer K2 of inspiration: ΔP = K1·q + K2·q·|q|, K1 = lung.resistance (0 = linear)", patient.k2),
    real!("lung.resistance_exp", 103, Tunable, Some(units::HPA_S_PER_L), 0.0, 100.0, "Expiratory K1 (0 = the inspiratory law both ways)", patient.resistance_exp),
    real!("lung.k2_exp", 104, Tunable, Some(units::HPA_S2_PER_L2), 0.0, 200.0, "Expiratory K2 (used when lung.resistance_exp > 0)", patient.k2_exp),
    Variable {
        name: "lung.tube", vr: 105, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Endotracheal tube in series by inner diameter: none, 6.0, 6.5, 7.0, 7.5, 8.0 (mm; Futagawa et al. 2017)",
        scope: Scope::All,
        access: Access::String {
            get: |p| crate::patient::tube_name(p.patient.tube_id),
            set: |p, v| {
                p.patient.tube_id = crate::patient::parse_tube(v)?;
                Ok(())
            },
            choices: Some(|| crate::patient::TUBE_NAMES.to_vec()),
        },
    },
    string!("lung.compliance_model", 106, Fixed, "Elastic law of compartment 1: linear (lung.compliance) or sigmoid (Venegas et al. 1998)", crate::params::ComplianceModel, patient.compliance_model),
    real!("lung.sigmoid_a", 107, Tunable, Some(units::LITRE), -5.0, 5.0, "Venegas a: lower asymptote volume", patient.sigmoid_a),
    real!("lung.sigmoid_b", 108, Tunable, Some(units::LITRE), 0.001, 10.0, "Venegas b: volume between the asymptotes", patient.sigmoid_b),
    real!("lung.sigmoid_c", 109, Tunable, Some(units::HPA), -50.0, 100.0, "Venegas c: pressure of maximum compliance", patient.sigmoid_c),
    real!("lung.sigmoid_d", 115, Tunable, Some(units::HPA), 0.1, 50.0, "Venegas d: width of the steep part", patient.sigmoid_d),
    integer!("lung.compartments", 116, Fixed, 1.0, 2.0, "Compartments behind the shared airway (1 or 2)", patient.compartments),
    real!("lung.resistance_1", 117, Tunable, Some(units::HPA_S_PER_L), 0.0, 100.0, "Resistance of compartment 1 (> 0 with two compartments)", patient.resistance_1),
    real!("lung.resistance_2", 118, Tunable, Some(units::HPA_S_PER_L), 0.01, 100.0, "Resistance of compartment 2", patient.resistance_2),
    real!("lung.compliance_2", 119, Tunable, Some(units::L_PER_HPA), 1e-4, 0.5, "Compliance of compartment 2 (linear)", patient.compliance_2),
    boolean!("effort.enabled", 110, Tunable, "Spontaneous breathing on (p_mus, eqs. (15)-(17) of Lohse et al.) or a passive lung", effort.enabled),
    real!("effort.amplitude", 111, Tunable, Some(units::HPA), 0.0, 50.0, "Muscle pressure amplitude p̂_mus, eqs. (15)-(17) of Lohse et al.", effort.amplitude),
    real!("effort.rate", 112, Tunable, Some(units::PER_MIN), 1.0, 120.0, "Spontaneous breathing rate f_mus", effort.rate),
    real!("effort.t_insp", 113, Tunable, Some(units::SECOND), 0.05, 30.0, "Inspiratory time T_i (T_i + T_e ≤ 1/f_mus)", effort.t_insp),
    real!("effort.t_exp", 114, Tunable, Some(units::SECOND), 0.05, 30.0, "Expiratory time T_e (T_i + T_e ≤ 1/f_mus)", effort.t_exp),
    string!("effort.shape", 120, Fixed, "p_mus waveform: paper, continuous, half-sine, trapezoid, fresnel (docs/patients.md §5)", crate::params::ShapeKind, patient.shape),
    real!("effort.rise", 121, Tunable, Some(units::PERCENT), 0.0, 100.0, "Trapezoid: rise time, % of the breath", patient.rise),
    real!("effort.hold", 122, Tunable, Some(units::PERCENT), 0.0, 100.0, "Trapezoid: hold time, % of the breath", patient.hold),
    real!("effort.release", 123, Tunable, Some(units::PERCENT), 0.0, 100.0, "Trapezoid: release time, % of the breath", patient.release),
    real!("effort.p01", 124, Tunable, Some(units::HPA), 0.0, 30.0, "Fresnel: occlusion pressure P0.1 (sets the amplitude)", patient.p01),
    real!("effort.cv_rate", 125, Tunable, Some(units::PERCENT), 0.0, 30.0, "Breath-to-breath coefficient of variation of the rate", patient.cv_rate),
    real!("effort.cv_amplitude", 126, Tunable, Some(units::PERCENT), 0.0, 30.0, "Breath-to-breath coefficient of variation of the amplitude", patient.cv_amplitude),
    integer!("effort.seed", 127, Fixed, 0.0, 2147483647.0, "Seed of the breath-to-breath variability", patient.variability_seed),
    integer!("effort.sigh_every", 128, Tunable, 0.0, 1000.0, "A sigh every N breaths (0 = none)", patient.sigh_every),
    real!("effort.sigh_factor", 129, Tunable, Some(units::ONE), 1.0, 5.0, "Amplitude factor of a sigh", patient.sigh_factor),
    integer!("effort.cough_every", 130, Tunable, 0.0, 1000.0, "A cough every N breaths (0 = none)", patient.cough_every),
    real!("effort.cough_amplitude", 131, Tunable, Some(units::HPA), 0.0, 150.0, "Cough: peak of the positive (expiratory) half-sine pulse added to p_mus from the end of neural inspiration (added to the relaxing effort, so p_mus itself peaks lower: 24.6 hPa for 30 on normal_adult)", patient.cough_amplitude),
    real!("effort.cough_duration", 132, Tunable, Some(units::SECOND), 0.0, 2.0, "Cough: duration of the pulse", patient.cough_duration),
    integer!("effort.apnea_every", 133, Tunable, 0.0, 1000.0, "An apnea after every N breaths (0 = none)", patient.apnea_every),
    real!("effort.apnea_duration", 134, Tunable, Some(units::SECOND), 0.0, 120.0, "Duration of an apnea", patient.apnea_duration),
    // ── rig monitor (fixed) ───────────────────────────────────────────────
    real!("monitor.flow_error", 700, Fixed, Some(units::L_PER_S), 0.001, 10.0, "Flow error |V̇* − V̇| above which the rig is not tracking", monitor.flow_error),
    real!("monitor.flow_error_time", 701, Fixed, Some(units::SECOND), 0.001, 10.0, "How long the flow error must last before tracking_ok turns false", monitor.flow_error_time),
    real!("monitor.volume_error", 703, Fixed, Some(units::PERCENT), 1.0, 100.0, "Tidal volume error per reference cycle (|delivered − reference| excursion / reference) above which rig_volume_ok turns false", monitor.volume_error),
    real!("monitor.backup_rate", 705, Fixed, Some(units::PER_MIN), 0.0, 60.0, "The coupled ventilator's set (PCV, VC-AC) or backup (PSV) rate, for the on-line analysis: an untriggered breath at least 95 % of that interval after the previous start is mandatory, not an auto-trigger (0 = not known: every untriggered breath is an auto-trigger)", monitor.backup_rate),
    real!("monitor.breath_flow_on", 706, Fixed, Some(units::L_PER_S), 0.001, 1.0, "On-line analysis, flow rule: a candidate inspiration starts at a flow above this (analyze's flow_on); a patient preset sets its own (10 % of its peak inspiratory flow, at most 0.05 L/s)", monitor.breath_flow_on),
    real!("monitor.breath_flow_off", 707, Fixed, Some(units::L_PER_S), 0.0, 1.0, "On-line analysis, flow rule: an inspiration ends at a flow below minus this (analyze's flow_off); a patient preset sets its own", monitor.breath_flow_off),
    real!("monitor.breath_min_volume", 708, Fixed, Some(edge::ML), 0.0, 100.0, "On-line analysis, flow rule: a candidate inspiration is a breath once it has inspired this; one whose flow falls to zero first is noise, part of the expiration (analyze's min_insp_volume)", monitor.breath_min_volume),
    real!("monitor.volume_floor", 704, Fixed, Some(edge::ML), 0.0, 1000.0, "Absolute floor of the tidal-volume criterion: a cycle fails only if it misses by more than this too; a cycle whose reference excursion is below it is not scored", monitor.volume_floor),
    Variable {
        name: "monitor.breath_segment", vr: 702, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Breath segmentation of the on-line analysis (breath_* outputs): flow (inspiratory flow; spontaneous breathing too), pressure (the ventilator's pressure cycles) or phase (the in-process ventilator's own phase: simulate --ventilator only); docs/ventilation.md",
        scope: Scope::All,
        access: Access::String {
            get: |p| p.monitor.breath_segment.name().to_string(),
            set: |p, v| {
                p.monitor.breath_segment = SegmentOn::parse(v)
                    .ok_or_else(|| UnknownName { what: "breath segmentation", value: v.to_string(), allowed: vec!["flow", "pressure", "phase"] })?;
                Ok(())
            },
            choices: Some(|| vec!["flow", "pressure", "phase"]),
        },
    },
    // ── nominal design model (fixed) ──────────────────────────────────────
    real!("plant.mass", 200, Fixed, Some(units::KG), 0.01, 100.0, "Design model: moving mass m", plant.mass),
    real!("plant.damping", 201, Fixed, Some(units::N_S_PER_M), 0.0, 1e4, "Design model: damping d", plant.damping),
    real!("plant.stiffness", 202, Fixed, Some(units::N_PER_M), 0.0, 1e5, "Design model: bellow spring k", plant.stiffness),
    real!("plant.area", 203, Fixed, Some(units::M2), 1e-4, 1.0, "Design model: bellow cross-section A", plant.area),
    real!("plant.force_constant", 204, Fixed, Some(units::N_PER_A), 0.01, 1e3, "Design model: VCA force constant K_vc", plant.force_constant),
    real!("plant.supply_voltage", 205, Fixed, Some(units::VOLT), 0.1, 1e3, "Design model: VCA supply voltage V_vc", plant.supply_voltage),
    real!("plant.coil_resistance", 206, Fixed, Some(units::OHM), 0.01, 1e3, "Design model: VCA coil resistance R_vc", plant.coil_resistance),
    // ── virtual rig (fixed) ───────────────────────────────────────────────
    Variable {
        name: "rig.size", vr: 322, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Virtual rig: paper (0.36 L) or adult (1.5 L, a virtual rig, not the paper's hardware); rewrites rig.*, plant.*, control.h_scale and h*, later keys override",
        scope: Scope::All,
        access: Access::String {
            get: |p| p.rig_size.name().to_string(),
            set: |p, v| {
                crate::params::RigSize::parse(v)?.apply(p);
                Ok(())
            },
            choices: Some(|| crate::params::RigSize::ALL.iter().map(|x| x.1).collect()),
        },
    },
    real!("rig.mass", 300, Fixed, Some(units::KG), 0.01, 100.0, "Virtual rig: true moving mass", rig.plant.mass),
    real!("rig.damping", 301, Fixed, Some(units::N_S_PER_M), 0.0, 1e4, "Virtual rig: true damping", rig.plant.damping),
    real!("rig.stiffness", 302, Fixed, Some(units::N_PER_M), 0.0, 1e5, "Virtual rig: true bellow spring", rig.plant.stiffness),
    real!("rig.area", 303, Fixed, Some(units::M2), 1e-4, 1.0, "Virtual rig: true bellow cross-section", rig.plant.area),
    real!("rig.force_constant", 304, Fixed, Some(units::N_PER_A), 0.01, 1e3, "Virtual rig: true VCA force constant", rig.plant.force_constant),
    real!("rig.supply_voltage", 305, Fixed, Some(units::VOLT), 0.1, 1e3, "Virtual rig: true supply voltage", rig.plant.supply_voltage),
    real!("rig.coil_resistance", 306, Fixed, Some(units::OHM), 0.01, 1e3, "Virtual rig: true coil resistance", rig.plant.coil_resistance),
    real!("rig.gravity", 307, Fixed, Some(units::M_PER_S2), 0.0, 20.0, "Gravity on the moving mass (0 = off)", rig.gravity),
    boolean!("rig.virtual_enabled", 308, Fixed, "Virtual force and spring of eq. (5) of Lohse et al. active (identification aids)", rig.virtual_enabled),
    real!("rig.virtual_force", 309, Fixed, Some(units::NEWTON), 0.0, 100.0, "Virtual downward force F_vt, eq. (5) of Lohse et al.", rig.virtual_force),
    real!("rig.virtual_spring", 310, Fixed, Some(units::N_PER_M), 0.0, 1e4, "Virtual spring k_vt, eq. (5) of Lohse et al.", rig.virtual_spring),
    real!("rig.virtual_rest", 311, Fixed, Some(units::MM), 0.0, 200.0, "Rest length of the virtual spring, eq. (5) of Lohse et al.", rig.virtual_rest),
    real!("rig.friction", 312, Fixed, Some(units::NEWTON), 0.0, 50.0, "Coulomb friction force (0 = off)", rig.friction),
    real!("rig.stroke", 313, Fixed, Some(units::MM), 5.0, 200.0, "Stroke between the hard end stops", rig.stroke),
    real!("rig.margin", 314, Fixed, Some(units::MM), 0.0, 20.0, "Safety margin kept at both ends of the stroke", rig.margin),
    real!("rig.duty_limit", 315, Fixed, Some(units::PERCENT), 1.0, 100.0, "PWM duty magnitude limit", rig.duty_limit),
    real!("rig.noise_h", 316, Fixed, Some(units::MM), 0.0, 5.0, "Height sensor noise (standard deviation)", rig.noise_h),
    real!("rig.noise_flow", 317, Fixed, Some(units::L_PER_S), 0.0, 1.0, "Flow sensor noise (standard deviation)", rig.noise_flow),
    real!("rig.flow_offset", 321, Fixed, Some(units::L_PER_S), -1.0, 1.0, "Constant zero offset of the flow sensor", rig.flow_offset),
    real!("rig.noise_p", 318, Fixed, Some(units::HPA), 0.0, 10.0, "Pressure sensor noise (standard deviation)", rig.noise_p),
    Variable {
        name: "rig.seed", vr: 319, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 2147483647.0, description: "Seed of the sensor noise (equal seeds, equal runs)",
        scope: Scope::All, access: Access::Integer { get: |p| p.rig.seed as i64, set: |p, v| p.rig.seed = v as u64 },
    },
    Variable {
        name: "rig.delay_steps", vr: 320, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: crate::plant::MAX_DELAY as f64, description: "Actuator transport delay in control steps",
        scope: Scope::All, access: Access::Integer { get: |p| p.rig.delay_steps as i64, set: |p, v| p.rig.delay_steps = v as u32 },
    },
    // ── controller design (fixed) ─────────────────────────────────────────
    string!("control.kind", 400, Fixed, "Controller: hinf-2dof (default: the paper's H∞ loop shaping + reference feed-forward and friction compensation), hinf-2dof-learn (hinf-2dof + learning across breaths), hinf (the paper's H∞ loop shaping alone, the paper experiments' headline), pi (flow PI baseline) or ideal", ControllerKind, control.kind),
    real!("control.h_scale", 401, Fixed, Some(units::MM), 1.0, 1000.0, "Scaling h_max of D_e, eq. (12) of Lohse et al.", control.h_scale),
    real!("control.flow_scale", 402, Fixed, Some(units::L_PER_S), 0.01, 100.0, "Scaling V̇_max of D_e, eq. (12) of Lohse et al.", control.flow_scale),
    real!("control.w_h_gain", 403, Fixed, Some(units::ONE), 1e-3, 1e3, "Height weight gain of W2, eq. (13) of Lohse et al.", control.w_h_gain),
    real!("control.w_h_tau", 404, Fixed, Some(units::SECOND), 1e-3, 1e4, "Height weight low-pass time constant, eq. (13) of Lohse et al.", control.w_h_tau),
    real!("control.w_f_gain", 405, Fixed, Some(units::ONE), 1e-3, 1e4, "Flow weight gain of W2, eq. (13) of Lohse et al.", control.w_f_gain),
    real!("control.w_f_zero", 406, Fixed, Some(units::SECOND), 0.0, 100.0, "Flow weight zero time constant, eq. (13) of Lohse et al.", control.w_f_zero),
    real!("control.w_f_tau", 407, Fixed, Some(units::SECOND), 1e-4, 1e4, "Flow weight low-pass time constant, eq. (13) of Lohse et al.", control.w_f_tau),
    real!("control.gamma_factor", 408, Fixed, Some(units::ONE), 1.0, 10.0, "γ = factor·γ_min (1 = optimal)", control.gamma_factor),
    Variable {
        name: "control.order", vr: 409, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: crate::control::discrete::MAX_ORDER as f64,
        description: "Order of the reduced H∞ controller (0 = full order)",
        scope: Scope::All, access: Access::Integer { get: |p| p.control.order as i64, set: |p, v| p.control.order = v as u32 },
    },
    string!("control.reduction", 410, Fixed, "Reduction: matchdc (balanced residualization) or truncate", ReductionMethod, control.reduction),
    real!("control.pi_kp", 411, Fixed, Some(units::PERCENT_PER_LPS), 0.0, 1e4, "PI baseline: proportional gain on the flow error", control.pi_kp),
    real!("control.pi_ki", 412, Fixed, Some(units::PERCENT_PER_L), 0.0, 1e6, "PI baseline: integral gain on the flow error", control.pi_ki),
    boolean!("control.pressure_feedforward", 413, Fixed, "Feed-forward of the measured bellow pressure force p_bel·A", control.pressure_feedforward),
    // two-degree-of-freedom control (hinf-2dof, docs/control-2dof.md): vr 800–819
    integer!("control.ff_lead", 800, Fixed, 0.0, 100.0, "hinf-2dof: preview of the reference feed-forward, steps (the actuator delay it compensates)", control.ff_lead),
    real!("control.friction_comp", 801, Fixed, Some(units::NEWTON), 0.0, 50.0, "hinf-2dof: Coulomb friction F_c compensated in the reference velocity's direction (identify --fit friction)", control.friction_comp),
    real!("control.friction_band", 802, Fixed, Some(units::L_PER_S), 1e-4, 1.0, "hinf-2dof: reference flow below which the friction compensation fades out linearly (band around v = 0)", control.friction_band),
    real!("control.friction_lead", 803, Fixed, Some(units::SECOND), 0.0, 1.0, "hinf-2dof: lead of the friction compensation's direction (the reference velocity this far ahead)", control.friction_lead),
    real!("control.breakaway", 807, Fixed, None, 0.0, 2.0, "hinf-2dof: extra break-away force at an effort onset from rest, as a fraction of control.friction_comp, beyond the full compensation and the cancelled preload (control.breakaway_preload; the preview sees the onset coming)", control.breakaway),
    real!("control.breakaway_time", 808, Fixed, Some(units::SECOND), 0.0, 1.0, "hinf-2dof: break-away window after an effort onset: the extra force latched at the onset fades out linearly over it (0 = off)", control.breakaway_time),
    real!("control.breakaway_preload", 809, Fixed, None, 0.0, 1.0, "hinf-2dof: fraction of the resting plate's estimated preload (net non-friction force by the nominal model from the issued duty, measured height and pressures, clamped to ±control.friction_comp) that the break-away cancels at an effort onset; 0 = the fixed break-away alone", control.breakaway_preload),
    string!("control.breakaway_reversal", 810, Fixed, "hinf-2dof: the break-away also at the reversal of a spontaneous breath (the first step after the end of the inspiratory effort, in the expiratory direction, unless the previewed reference is then still through the friction band upwards): auto (for effort.shape continuous and trapezoid, where it was measured to help), on or off", BreakawayReversal, control.breakaway_reversal),
    // learning across breaths (hinf-2dof-learn, docs/control-learning.md)
    real!("control.learn_gain", 804, Fixed, Some(units::PERCENT_PER_LPS), 0.0, 1e5, "hinf-2dof-learn: learning gain γ of u_{j+1} = Q(u_j + γ z^n e_j) (flow error of the previous breath → duty); refused if the convergence check fails", control.learn_gain),
    integer!("control.learn_lead", 805, Fixed, 0.0, 200.0, "hinf-2dof-learn: lead n of the learning law, steps (the error of step i+n corrects the duty of step i)", control.learn_lead),
    real!("control.learn_q_sigma", 806, Fixed, Some(units::SECOND), 0.0, 0.1, "hinf-2dof-learn: standard deviation σ of the zero-phase Gaussian Q-filter (0 = none; −3 dB at √(ln 2)/(2πσ))", control.learn_q_sigma),
    // ── reference ─────────────────────────────────────────────────────────
    string!("reference.source", 500, Fixed, "Reference flow: lung-model or replay", FlowSource, reference.source),
    Variable {
        name: "reference.replay_file", vr: 501, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 0.0,
        description: "Recorded flow CSV (time s, flow); absolute, or relative to the FMU resources / the config file",
        scope: Scope::All,
        access: Access::String { get: |p| p.reference.replay_file.clone(), set: |p, v| { p.reference.replay_file = v.to_string(); Ok(()) }, choices: None },
    },
    boolean!("reference.replay_lpm", 502, Fixed, "The replay file's flow column is in L/min (else L/s)", reference.replay_lpm),
    real!("reference.replay_scale", 503, Fixed, Some(units::ONE), 1e-3, 100.0, "Scale applied to the recorded flow (paper: 1/3)", reference.replay_scale),
    real!("reference.replay_start", 504, Fixed, Some(units::SECOND), 0.0, 1e7, "Start of the replayed window in the recording", reference.replay_start),
    real!("reference.replay_length", 505, Fixed, Some(units::SECOND), 0.0, 1e7, "Length of the replayed window (0 = to the end)", reference.replay_length),
    Variable {
        name: "reference.h_ref", vr: 507, causality: Causality::Parameter, variability: Variability::Tunable,
        unit: Some(units::MM), min: 0.0, max: 200.0,
        description: "Plate height set-point h* (inside the working range); setting it replaces reference.h_schedule, the configuration's list of (time, h*) set-points, by this one value from now on",
        scope: Scope::FmuOnly,
        access: Access::Real {
            get: |p| p.reference.h_schedule.first().map(|x| x.1).unwrap_or(0.0),
            set: |p, v| p.reference.h_schedule = vec![(0.0, v)],
        },
    },
    real!("reference.p_aw_max", 508, Fixed, Some(units::HPA), 0.0, 200.0, "Highest airway pressure the ventilator will apply, for the volume check before the run (0 = only sim.p_aw)", reference.p_aw_max),
    real!("reference.vt_set", 511, Fixed, Some(units::LITRE), 0.0, 5.0, "A volume-controlled ventilator's set tidal volume, for the volume check before the run: it applies the pressure (at most reference.p_aw_max) that delivers this volume (0 = pressure-controlled or none)", reference.vt_set),
    boolean!("reference.volume_check", 510, Fixed, "Refuse before the run a patient whose volume excursion exceeds the rig's (off: run, and the rig reports its end stops)", reference.volume_check),
    string!("reference.placement", 509, Fixed, "Plate placement: fixed (sim.h_start, h_schedule) or auto (start height and h* from the expected excursion)", crate::sizing::Placement, reference.placement),
    boolean!("reference.replay_loop", 506, Fixed, "Start the replay again at the end of the window", reference.replay_loop),
    // ── simulation ────────────────────────────────────────────────────────
    real!("sim.ts", 600, Fixed, Some(units::SECOND), 1e-4, 1e-2, "Control and integration step Ts", sim.ts),
    Variable {
        name: "sim.duration", vr: 601, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: Some(units::SECOND), min: 0.0, max: 1e7, description: "Run length of simulate/experiment",
        scope: Scope::ConfigOnly, access: Access::Real { get: |p| p.sim.duration, set: |p, v| p.sim.duration = v },
    },
    Variable {
        name: "sim.p_aw", vr: 602, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: Some(units::HPA), min: -100.0, max: 200.0, description: "Constant airway pressure of stand-alone runs (paper: 5 hPa)",
        scope: Scope::ConfigOnly, access: Access::Real { get: |p| p.sim.p_aw, set: |p, v| p.sim.p_aw = v },
    },
    real!("sim.h_start", 603, Fixed, Some(units::MM), 0.0, 200.0, "Initial plate height (0 = at the first set-point h*)", sim.h_start),
    Variable {
        name: "sim.trace_every", vr: 604, causality: Causality::Parameter, variability: Variability::Fixed,
        unit: None, min: 0.0, max: 1e9,
        description: "Write every N-th step to trace.csv (1 = every step; 0 = no trace.csv); metrics and plots always use every step",
        scope: Scope::ConfigOnly,
        access: Access::Integer { get: |p| p.sim.trace_every as i64, set: |p, v| p.sim.trace_every = v as u64 },
    },
];

/// The table as Markdown (docs/variables.md, proven current by a test):
/// every entry with its kind, unit, range, variability, where it is
/// available and its description; start values from `Params::default()`.
pub fn markdown() -> String {
    let p = Params::default();
    let mut s = String::from(
        "# Variables\n\nGenerated from `src/variables.rs` (the one table behind configuration files, `--set`, the FMU's \
         modelDescription and trace columns); `tests/variables_doc.rs` proves this file current \
         (`TESTLUNG_WRITE_DOCS=1 cargo test -p testlung --test variables_doc` rewrites it). Units are the edge \
         (clinical) units; `config` = configuration files and the command line only, `fmu` = the FMU only.\n\n\
         | name | vr | kind | unit | start | range | variability | where | description |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for v in VARIABLES {
        let kind = match (v.causality, v.var_type()) {
            (Causality::Input, VarType::Integer) => "input (Integer)",
            (Causality::Input, _) => "input",
            (Causality::Output, VarType::Boolean) => "output (Boolean)",
            (Causality::Output, VarType::Integer) => "output (Integer)",
            (Causality::Output, _) => "output",
            (_, VarType::Real) => "Real",
            (_, VarType::Integer) => "Integer",
            (_, VarType::Boolean) => "Boolean",
            (_, VarType::String) => "String",
        };
        let start = match v.access {
            Access::Real { get, .. } | Access::Input { get } => v.unit.map(|u| u.fmt_si(get(&p))).unwrap_or_else(|| fmt_edge(get(&p))),
            Access::Integer { get, .. } => get(&p).to_string(),
            Access::InputInt { start } => start.to_string(),
            Access::Boolean { get, .. } => get(&p).to_string(),
            Access::String { get, .. } => format!("`{}`", get(&p)),
            _ => String::new(),
        };
        let range = match v.access {
            Access::Real { .. } | Access::Integer { .. } | Access::Input { .. } | Access::InputInt { .. } => format!("{} … {}", fmt_edge(v.min), fmt_edge(v.max)),
            _ => String::new(),
        };
        let var = match v.variability {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
            Variability::Discrete => "discrete",
        };
        let scope = match v.scope {
            Scope::All => "all",
            Scope::ConfigOnly => "config",
            Scope::FmuOnly => "fmu",
        };
        s += &format!(
            "| `{}` | {} | {kind} | {} | {start} | {range} | {var} | {scope} | {} |\n",
            v.name,
            v.vr,
            v.unit_symbol(),
            v.description.replace('|', "\\|")
        );
    }
    s
}

/// Look an entry up by name.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// Look an entry up by value reference.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// Every output (Real, Boolean, Integer), in table order: the columns of a
/// trace after `t` and `p_aw`.
pub fn outputs() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| matches!(v.access, Access::Output { .. } | Access::OutputBool { .. } | Access::OutputInt { .. }))
}

/// The Real outputs, in table order.
pub fn real_outputs() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| matches!(v.access, Access::Output { .. }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_value_references_are_unique() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(a.name, b.name);
                assert_ne!(a.vr, b.vr, "{} and {}", a.name, b.name);
            }
        }
    }

    #[test]
    fn defaults_lie_within_their_ranges() {
        let p = Params::default();
        for v in VARIABLES {
            match v.access {
                Access::Real { get, .. } | Access::Input { get } => {
                    v.check_range(v.to_edge(get(&p))).unwrap_or_else(|e| panic!("default of {e}"));
                }
                Access::Integer { get, .. } => v.check_range(get(&p) as f64).unwrap(),
                _ => {}
            }
        }
    }

    #[test]
    fn real_set_converts_units_and_checks_range() {
        let mut p = Params::default();
        let c = by_name("lung.compliance").unwrap();
        c.set_real(&mut p, 0.02).unwrap();
        assert!((p.lung.compliance - 2e-7).abs() < 1e-20);
        let e = c.set_real(&mut p, -0.01).unwrap_err().to_string();
        assert!(e.contains("lung.compliance") && e.contains("allowed") && e.contains("L/hPa"), "{e}");
        assert!(c.set_real(&mut p, f64::NAN).is_err());
        assert_eq!(by_name("p_aw").unwrap().start_real(&Params::default()), Some(5.0));
        assert_eq!(by_name("rig.virtual_rest").unwrap().start_real(&Params::default()), Some(16.6));
    }

    #[test]
    fn range_errors_print_value_and_bounds_in_the_unit_shown() {
        let mut p = Params::default();
        let c = by_name("lung.compliance").unwrap();
        let e = c.set_real(&mut p, 0.6).unwrap_err();
        assert_eq!(e.to_string(), "lung.compliance = 0.6 L/hPa is out of range: allowed 0.0001 … 0.5 L/hPa");
        assert!(matches!(e, VariableError::OutOfRange { name: "lung.compliance", .. }));
        let seed = by_name("rig.seed").unwrap();
        assert_eq!(seed.set_integer(&mut p, -1).unwrap_err().to_string(), "rig.seed = -1 is out of range: allowed 0 … 2147483647");
        assert_eq!(
            seed.set_real(&mut p, 1.0).unwrap_err(),
            VariableError::WrongKind { name: "rig.seed", kind: "a Real" }
        );
        let r = by_name("control.reduction").unwrap();
        assert_eq!(r.set_string(&mut p, "match-dc").unwrap_err().to_string(), "control.reduction: unknown reduction `match-dc`: allowed are matchdc, truncate");
    }

    /// The words a choice key lists are the words its parser allows (one
    /// truth for `testlung config`, the numeric spellings and the errors);
    /// free-text keys list none.
    #[test]
    fn choices_are_the_words_the_parser_allows() {
        let mut n = 0;
        for v in VARIABLES.iter().filter(|v| matches!(v.access, Access::String { .. })) {
            let mut p = Params::default();
            match v.choices() {
                Some(words) => match v.set_string(&mut p, "no-such-word") {
                    Err(VariableError::Value { source, .. }) => {
                        assert_eq!(source.allowed, words, "{}", v.name);
                        n += 1;
                    }
                    other => panic!("{}: {other:?}", v.name),
                },
                None => assert!(v.set_string(&mut p, "free text.toml").is_ok(), "{}", v.name),
            }
        }
        assert!(n >= 10, "{n}");
        // the tube's words are numbers: spelled as digits with or without decimals they name it, otherwise not
        let tube = by_name("lung.tube").unwrap();
        assert!(tube.has_numeric_choices() && !by_name("control.kind").unwrap().has_numeric_choices());
        for (s, id) in [("7", "7.0"), ("7.0", "7.0"), ("7.00", "7.0"), ("06.5", "6.5"), ("8", "8.0"), ("none", "none")] {
            let mut p = Params::default();
            tube.set_string(&mut p, s).unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(crate::patient::tube_name(p.patient.tube_id), id, "{s}");
        }
        for s in ["+7", "7.", ".5", "7e0", " 7", "7 mm", "7,0", "", "NaN", "6.25"] {
            let e = tube.set_string(&mut Params::default(), s).unwrap_err().to_string();
            assert!(e.contains("allowed are none, 6.0, 6.5, 7.0, 7.5, 8.0"), "{s}: {e}");
        }
        assert_eq!(tube.numeric_choice(7.5), Some("7.5"));
        assert_eq!(tube.numeric_choice(7.25), None);
    }

    #[test]
    fn string_parameters_list_allowed_values() {
        let mut p = Params::default();
        let k = by_name("control.kind").unwrap();
        k.set_string(&mut p, "pi").unwrap();
        assert_eq!(p.control.kind, ControllerKind::Pi);
        let e = k.set_string(&mut p, "lqr").unwrap_err().to_string();
        assert!(e.contains("hinf") && e.contains("control.kind"), "{e}");
    }
}
