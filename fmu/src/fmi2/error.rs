//! The typed errors of the FMI layer. Every message names the function, the
//! variable (name or value reference) and what is allowed; the instance
//! queues the text in `logStatusError` and returns `fmi2Error`.

use testlung::units::fmt_edge;

use super::model::VarType;

/// What a model reports to the layer (from an accessor or a lifecycle hook).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The value is not acceptable; the text names the variable and what is
    /// allowed. Logged as `"{function}: {text}"`.
    #[error("{0}")]
    Invalid(String),
    /// The value was acceptable but the running model refused to apply it
    /// (the model keeps its previous value). Logged as
    /// `"{function}: {name} = {value} rejected: {text}"`.
    #[error("{0}")]
    Rejected(String),
    /// Anything else the model could not do (build itself, step, read a value).
    #[error("{0}")]
    Failed(String),
    /// A tick produced a non-finite value (the model still advanced).
    #[error("the simulation produced a non-finite value")]
    NonFinite,
}

/// Why a call of the FMI API was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CallError {
    #[error("{func}: unknown value reference {vr}")]
    UnknownVr { func: &'static str, vr: u32 },
    #[error("{func}: value reference {vr} is `{name}`, a {is:?} variable, not {want:?}")]
    WrongType { func: &'static str, vr: u32, name: &'static str, is: VarType, want: VarType },
    #[error("{func}: `{name}` is an output and cannot be set")]
    Output { func: &'static str, name: &'static str },
    #[error(
        "{func}: `{name}` is a fixed parameter; set it before fmi2ExitInitializationMode (after it, only tunable parameters change)"
    )]
    FixedAfterInit { func: &'static str, name: &'static str },
    #[error("{func}: `{name}` cannot be set")]
    ReadOnly { func: &'static str, name: &'static str },
    #[error("{func}: {name} = {value} {unit} is out of range: allowed {min} … {max} {unit}")]
    OutOfRange { func: &'static str, name: &'static str, value: String, unit: &'static str, min: String, max: String },
    /// A value the model found invalid (its text names it).
    #[error("{func}: {source}")]
    Invalid { func: &'static str, source: ModelError },
    /// A value the running model refused to apply.
    #[error("{func}: {name} = {value} rejected: {source}")]
    Rejected { func: &'static str, name: &'static str, value: String, source: ModelError },
    /// Reading a variable failed.
    #[error("{func}({name}): {source}")]
    Read { func: &'static str, name: &'static str, source: ModelError },
    /// A lifecycle step of the model failed.
    #[error("{func}: {source}")]
    Model { func: &'static str, source: ModelError },
    #[error("fmi2SetupExperiment: startTime = {} is not finite", fmt_edge(*.0))]
    StartTime(f64),
    /// A start time so large that the model's step cannot advance it (t + Ts == t).
    #[error(
        "fmi2SetupExperiment: startTime = {} s is too large for the step Ts = {} s: t + Ts rounds back to t, \
         the time could not advance (at most {max:.3e} s)", fmt_edge(*.start), fmt_edge(*.ts)
    )]
    StartTimeTooLarge { start: f64, ts: f64, max: f64 },
    /// An fmi2Boolean that is neither fmi2True (1) nor fmi2False (0).
    #[error("fmi2SetBoolean: value {value} for value reference {vr} is neither fmi2True (1) nor fmi2False (0); nothing was set")]
    NotABoolean { vr: u32, value: i32 },
    /// fmuResourceLocation given but not a file URI this FMU can read.
    #[error("fmuResourceLocation `{0}` is not a file:// URI with a valid percent-encoded UTF-8 path")]
    ResourceUri(String),
    #[error("fmi2SetupExperiment: stopTime = {} s is before startTime = {} s", fmt_edge(*.stop), fmt_edge(*.start))]
    StopTime { start: f64, stop: f64 },
    #[error("fmi2DoStep: currentCommunicationPoint = {} is not finite", fmt_edge(*.0))]
    CommunicationPoint(f64),
    #[error("fmi2DoStep: communicationStepSize = {} s must be positive and finite", fmt_edge(*.0))]
    StepSize(f64),
    #[error("fmi2DoStep: currentCommunicationPoint = {} s differs from the FMU's time {} s (restore an FMU state to go back)", fmt_edge(*.t), fmt_edge(*.time))]
    NotNow { t: f64, time: f64 },
    #[error("fmi2DoStep: step of {} s needs more than {max:e} control steps of {} s; use shorter steps", fmt_edge(*.h), fmt_edge(*.ts))]
    TooManyTicks { h: f64, max: f64, ts: f64 },
    #[error("fmi2DoStep: the simulation produced a non-finite value before t = {} s", fmt_edge(*.0))]
    NonFinite(f64),
    #[error("fmi2GetFMUstate: cannot store the state `{0}`")]
    StateNotStorable(&'static str),
    #[error("fmi2SetDebugLogging: unknown log category `{category}`; known are {known}")]
    UnknownCategory { category: String, known: String },
    #[error("{func}: {source}")]
    State { func: &'static str, source: StateError },
}

/// Why a serialized FMU state cannot be used (or written).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    #[error("serialized state has {len} bytes, less than its {header}-byte header")]
    TooShort { len: usize, header: usize },
    #[error("serialized state does not start with the {model} state marker (not a {model} state, or corrupted)")]
    Marker { model: &'static str },
    #[error("serialized state was written by a {model} FMU with a different interface (GUID)")]
    Guid { model: &'static str },
    #[error("serialized state is truncated or padded: payload has {have} bytes, header says {header}")]
    Length { have: usize, header: u64 },
    #[error("serialized state is corrupted (checksum mismatch)")]
    Checksum,
    #[error("serialized state cannot be decoded: {0}")]
    Decode(String),
    #[error("{0}")]
    Encode(String),
    #[error("serialized state is inconsistent ({0})")]
    Inconsistent(ModelError),
    /// A parameter or input of the state that a set would refuse.
    #[error("serialized state holds {name} = {value} {unit}, out of range: allowed {min} … {max} {unit}; the state was not restored")]
    OutOfRange { name: &'static str, value: String, unit: &'static str, min: String, max: String },
    /// The state's time or start time is not finite (or the time before the start).
    #[error("serialized state has time {} s with start time {} s; the state was not restored", fmt_edge(*.time), fmt_edge(*.t_start))]
    Time { time: f64, t_start: f64 },
}
