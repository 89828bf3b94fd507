//! The `[runtime…]` keys of a run configuration, declared once: name, unit,
//! inclusive range, description and accessor of every key, like the core's
//! variable table (`testlung::variables`) is for the other sections.
//!
//! The table drives reading (`[runtime]`, `[runtime.supervisor]`,
//! `[runtime.udp]`, `[runtime.linux]`, `[runtime.linux.calibration.<ch>]`:
//! unknown keys are named with their section and the section's known keys,
//! wrong types and out-of-range values with the key and its range), and
//! printing (`testlung config` appends [`to_toml`] to the core's keys).
//! Every number has a finite range, so NaN, ±∞ and absurd values are
//! refused while the file is read, before any backend is touched.
//!
//! Values are stored in [`RuntimeSection`] in the unit shown here (the
//! clinical unit at the edge); conversion to SI happens where they are used
//! (`supervisor_config`, `prepare`), through `testlung::units`.

use std::path::PathBuf;

use testlung::params::UnknownName;
use testlung::params::Params;
use testlung::units::{self, fmt_edge};
use testlung::variables::{check_range, VariableError};

use super::supervisor::SupervisorConfig;
use super::{BackendKind, RuntimeSection, MAX_RATE_HZ, MIN_RATE_HZ};

/// Largest log ring buffer, records (a record is a few hundred bytes; 2²⁰
/// of them are ≈ 0.3 GB of memory, allocated before the run).
pub const MAX_LOG_CAPACITY: f64 = 1_048_576.0;
/// Longest run, s (one week).
pub const MAX_DURATION_S: f64 = 7.0 * 86400.0;

/// The backends by their names in the file (the `--backend` names; a test checks it).
const BACKENDS: [(BackendKind, &str); 3] = [(BackendKind::Sim, "sim"), (BackendKind::Udp, "udp"), (BackendKind::Linux, "linux")];

/// How a key is read and written. `get` returns None for an optional key
/// that is unset (its meaning is [`RuntimeKey::unset`]).
#[derive(Clone, Copy)]
pub enum KeyAccess {
    Real { get: fn(&RuntimeSection) -> Option<f64>, set: fn(&mut RuntimeSection, f64) },
    /// An integer; the range guarantees that the value fits the field.
    Integer { get: fn(&RuntimeSection) -> Option<i64>, set: fn(&mut RuntimeSection, i64) },
    /// A switch (`true` / `false`).
    Bool { get: fn(&RuntimeSection) -> bool, set: fn(&mut RuntimeSection, bool) },
    /// Text (a path, an address, a choice); `set` validates choices.
    Text { get: fn(&RuntimeSection) -> Option<String>, set: fn(&mut RuntimeSection, &str) -> Result<(), UnknownName> },
}

/// One runtime key.
#[derive(Clone, Copy)]
pub struct RuntimeKey {
    /// Full name, e.g. `runtime.udp.handshake_timeout`; the part before the
    /// last dot is the TOML section.
    pub name: &'static str,
    /// Unit of the value in the file ("" for counts and text).
    pub unit: &'static str,
    /// Allowed range, inclusive, in `unit` (numbers only).
    pub min: f64,
    pub max: f64,
    pub description: &'static str,
    /// What an unset optional key means ("" for keys that always have a value).
    pub unset: &'static str,
    /// For an optional supervisor key: the value it takes when unset, in
    /// `unit`, from the core's parameters (the supervisor's own default or
    /// the rig's limit); printed by [`to_toml`] so no default is written twice.
    pub effective: Option<fn(&SupervisorConfig) -> f64>,
    pub access: KeyAccess,
}

impl RuntimeKey {
    /// The section (`runtime.udp`) and the key (`handshake_timeout`).
    pub fn split(&self) -> (&'static str, &'static str) {
        self.name.rsplit_once('.').unwrap_or(("", self.name))
    }
    /// Check a value (in the key's unit) against the range.
    pub fn check(&self, x: f64) -> Result<(), VariableError> {
        check_range(self.name, self.unit, self.min, self.max, x)
    }
}

/// Error reading a `[runtime…]` key; every message names the key or section.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuntimeKeyError {
    #[error("[{section}]: unknown key {key}; known keys: {}", .known.join(", "))]
    UnknownKey { section: String, key: String, known: Vec<String> },
    #[error("[{section}] must be a section (a TOML table), found {found}")]
    NotASection { section: String, found: &'static str },
    #[error("{key} must be {expected}, found {found}")]
    WrongType { key: &'static str, expected: &'static str, found: &'static str },
    #[error(transparent)]
    Range(#[from] VariableError),
    #[error("{key}: {source}")]
    Choice { key: &'static str, source: UnknownName },
}

macro_rules! real {
    ($name:expr, $unit:expr, $min:expr, $max:expr, $desc:expr, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: $unit, min: $min, max: $max, description: $desc, unset: "", effective: None,
            access: KeyAccess::Real { get: |r| Some(r.$($f).+), set: |r, v| r.$($f).+ = v } }
    };
}
macro_rules! opt_real {
    ($name:literal, $unit:literal, $min:expr, $max:expr, $desc:literal, $unset:literal, $eff:expr, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: $unit, min: $min, max: $max, description: $desc, unset: $unset, effective: $eff,
            access: KeyAccess::Real { get: |r| r.$($f).+, set: |r, v| r.$($f).+ = Some(v) } }
    };
}
macro_rules! int {
    ($name:literal, $unit:literal, $min:expr, $max:expr, $desc:literal, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: $unit, min: $min, max: $max, description: $desc, unset: "", effective: None,
            access: KeyAccess::Integer { get: |r| Some(r.$($f).+ as i64), set: |r, v| r.$($f).+ = v as _ } }
    };
}
macro_rules! opt_int {
    ($name:literal, $unit:literal, $min:expr, $max:expr, $desc:literal, $unset:literal, $eff:expr, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: $unit, min: $min, max: $max, description: $desc, unset: $unset, effective: $eff,
            access: KeyAccess::Integer { get: |r| r.$($f).+.map(|v| v as i64), set: |r, v| r.$($f).+ = Some(v as _) } }
    };
}
macro_rules! text {
    ($name:literal, $desc:literal, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: "", min: 0.0, max: 0.0, description: $desc, unset: "", effective: None,
            access: KeyAccess::Text { get: |r| Some(r.$($f).+.to_string()), set: |r, v| { r.$($f).+ = v.into(); Ok(()) } } }
    };
}
macro_rules! path {
    ($name:literal, $desc:literal, $($f:ident).+) => {
        RuntimeKey { name: $name, unit: "", min: 0.0, max: 0.0, description: $desc, unset: "", effective: None,
            access: KeyAccess::Text { get: |r| Some(r.$($f).+.display().to_string()), set: |r, v| { r.$($f).+ = PathBuf::from(v); Ok(()) } } }
    };
}
macro_rules! calibration {
    ($ch:ident, $gain_unit:literal, $unit:literal, $what:literal) => {
        [
            real!(concat!("runtime.linux.calibration.", stringify!($ch), ".gain"), $gain_unit, -1e6, 1e6,
                concat!("Calibration gain of ", $what, ": value = gain · input + offset"), linux.calibration.$ch.gain),
            real!(concat!("runtime.linux.calibration.", stringify!($ch), ".offset"), $unit, -1e6, 1e6,
                concat!("Calibration offset of ", $what), linux.calibration.$ch.offset),
        ]
    };
}

const CAL_P_AW: [RuntimeKey; 2] = calibration!(p_aw, "hPa/mV", "hPa", "the airway pressure p_aw");
const CAL_P_BEL: [RuntimeKey; 2] = calibration!(p_bel, "hPa/mV", "hPa", "the bellow pressure p_bel");
const CAL_H: [RuntimeKey; 2] = calibration!(h, "mm/mV", "mm", "the plate height h");
const CAL_FLOW: [RuntimeKey; 2] = calibration!(flow, "1", "L/s", "the SFM3300 flow (input in L/s)");

/// The table, in printing order (sections in the order of first appearance).
pub static RUNTIME_KEYS: &[RuntimeKey] = &[
    RuntimeKey {
        name: "runtime.backend", unit: "", min: 0.0, max: 0.0, unset: "", effective: None,
        description: "Hardware backend: sim (the virtual rig in-process), udp (an I/O bridge), linux (sysfs PWM, IIO, I2C)",
        access: KeyAccess::Text {
            get: |r| BACKENDS.iter().find(|(b, _)| *b == r.backend).map(|(_, n)| n.to_string()),
            set: |r, v| {
                r.backend = BACKENDS.iter().find(|(_, n)| *n == v).map(|(b, _)| *b).ok_or_else(|| UnknownName {
                    what: "backend",
                    value: v.into(),
                    allowed: BACKENDS.iter().map(|(_, n)| *n).collect(),
                })?;
                Ok(())
            },
        },
    },
    real!("runtime.rate", "Hz", MIN_RATE_HZ, MAX_RATE_HZ, "Loop rate (the core's step Ts = 1/rate must lie in 0.1 … 10 ms)", rate),
    opt_real!("runtime.duration", "s", 1e-3, MAX_DURATION_S, "Run length", "sim.duration (the identification protocol's length for --experiment identification)", None, duration),
    int!("runtime.rt_priority", "", 0.0, 99.0, "SCHED_FIFO priority of the loop thread (0 = do not ask)", rt_priority),
    int!("runtime.log_capacity", "records", 16.0, MAX_LOG_CAPACITY, "Ring buffer between the loop and the log writer", log_capacity),
    real!("runtime.arm_rate", "mm/s", 0.1, 50.0, "Speed of the arming ramp that lifts a resting plate to h*", arm_rate),
    real!("runtime.arm_timeout", "s", 0.1, 600.0, "Longest arming phase before a safe stop", arm_timeout),
    real!("runtime.deadline_late", "ms", 1.0, 10_000.0, "Deadline monitor: a cycle that wakes later than this after its deadline (at least 2 periods) is a safe stop", deadline_late),
    real!("runtime.wake_early", "µs", 0.0, 5000.0, "Wake this long before each deadline, run the controller once without advancing it (its data back into the caches after the sleep) and spin to the deadline; 0 = sleep to the deadline. Costs about this much CPU time per cycle; below half the period", wake_early),
    int!("runtime.deadline_overruns", "cycles", 1.0, 1_000_000.0, "Deadline monitor: this many cycles in a row ending after the next deadline are a safe stop", deadline_overruns),
    opt_real!("runtime.supervisor.h_min", "mm", 0.0, 200.0, "Lower end of the plate's working range", "rig.margin", Some(|c| units::to_mm(c.h_min_m)), supervisor.h_min),
    opt_real!("runtime.supervisor.h_max", "mm", 0.0, 200.0, "Upper end of the plate's working range", "rig.stroke − rig.margin", Some(|c| units::to_mm(c.h_max_m)), supervisor.h_max),
    opt_int!("runtime.supervisor.frozen_cycles", "cycles", 0.0, 100_000.0, "Identical sensor readings in a row that count as a frozen sensor (0 = off)", "the time the plate needs to cross rig.margin at full force from rest (7.4 ms with the paper's values), in cycles", Some(|c| c.frozen_cycles as f64), supervisor.frozen_cycles),
    opt_int!("runtime.supervisor.max_missed_in_row", "cycles", 0.0, 1000.0, "Cycles in a row without a new bridge frame still tolerated", "the supervisor's default", Some(|c| c.max_missed_in_row as f64), supervisor.max_missed_in_row),
    opt_int!("runtime.supervisor.max_echo_age", "cycles", 0.0, 1000.0, "Oldest command a bridge frame may answer (echo_seq), in cycles before the newest command sent; older is stale data", "2 ms in cycles, at least 2", Some(|c| c.max_echo_age as f64), supervisor.max_echo_age),
    opt_real!("runtime.supervisor.duty_limit", "%", 1.0, 100.0, "Largest |duty| written before a safe stop", "rig.duty_limit", Some(|c| units::to_percent(c.duty_limit)), supervisor.duty_limit),
    opt_real!("runtime.supervisor.p_min", "hPa", -1000.0, 1000.0, "Lower end of both pressure sensors' range", "the supervisor's default", Some(|c| units::to_hpa(c.p_min_pa)), supervisor.p_min),
    opt_real!("runtime.supervisor.p_max", "hPa", -1000.0, 1000.0, "Upper end of both pressure sensors' range", "the supervisor's default", Some(|c| units::to_hpa(c.p_max_pa)), supervisor.p_max),
    opt_real!("runtime.supervisor.flow_max", "L/s", 0.01, 20.0, "Flow sensor range ± (SFM3300: 250 slm)", "the supervisor's default", Some(|c| units::to_lps(c.flow_abs_max_m3ps)), supervisor.flow_max),
    text!("runtime.udp.bind", "Local address to bind (host:port)", udp.bind),
    text!("runtime.udp.bridge", "The bridge's address (host:port); frames from any other address are dropped", udp.bridge),
    real!("runtime.udp.handshake_timeout", "s", 0.01, 60.0, "How long activation waits for the bridge's first frame", udp.handshake_timeout),
    RuntimeKey {
        name: "runtime.udp.key_file", unit: "", min: 0.0, max: 0.0, unset: "", effective: None,
        description: "Pre-shared key of protocol v2 (HMAC-SHA256): a file of 32 … 128 hex digits, mode 0600; relative to the config file",
        access: KeyAccess::Text {
            get: |r| Some(r.udp.key_file.clone()),
            set: |r, v| {
                r.udp.key_file = v.to_string();
                Ok(())
            },
        },
    },
    RuntimeKey {
        name: "runtime.udp.insecure", unit: "", min: 0.0, max: 0.0, unset: "", effective: None,
        description: "Protocol v1 without authentication (no key_file): a spoofed datagram can steer the plate; only for bridges that cannot do v2",
        access: KeyAccess::Bool { get: |r| r.udp.insecure, set: |r, v| r.udp.insecure = v },
    },
    path!("runtime.linux.pwm_chip", "PWM chip directory", linux.pwm_chip),
    int!("runtime.linux.pwm_channel", "", 0.0, 1023.0, "PWM channel on the chip (exported if pwm<N> does not exist)", linux.pwm_channel),
    int!("runtime.linux.pwm_period_ns", "ns", 1000.0, 100_000_000.0, "PWM period (50000 ns = 20 kHz)", linux.pwm_period_ns),
    path!("runtime.linux.direction_gpio", "Direction line: a sysfs GPIO value file (1 = positive duty)", linux.direction_gpio),
    RuntimeKey {
        name: "runtime.linux.enable_gpio", unit: "", min: 0.0, max: 0.0, unset: "no enable line", effective: None,
        description: "H-bridge enable line: a sysfs GPIO value file",
        access: KeyAccess::Text {
            get: |r| r.linux.enable_gpio.as_ref().map(|p| p.display().to_string()),
            set: |r, v| {
                r.linux.enable_gpio = Some(PathBuf::from(v));
                Ok(())
            },
        },
    },
    path!("runtime.linux.iio_device", "IIO device directory of the ADC", linux.iio_device),
    int!("runtime.linux.p_aw_channel", "", 0.0, 255.0, "IIO channel of the airway pressure", linux.p_aw_channel),
    int!("runtime.linux.p_bel_channel", "", 0.0, 255.0, "IIO channel of the bellow pressure", linux.p_bel_channel),
    int!("runtime.linux.h_channel", "", 0.0, 255.0, "IIO channel of the plate height", linux.h_channel),
    path!("runtime.linux.i2c_bus", "I2C bus device of the SFM3300", linux.i2c_bus),
    int!("runtime.linux.sfm3300_address", "", 0.0, 127.0, "7-bit I2C address of the SFM3300", linux.sfm3300_address),
    CAL_P_AW[0], CAL_P_AW[1], CAL_P_BEL[0], CAL_P_BEL[1], CAL_H[0], CAL_H[1], CAL_FLOW[0], CAL_FLOW[1],
];

/// Look a key up by its full name.
pub fn by_name(name: &str) -> Option<&'static RuntimeKey> {
    RUNTIME_KEYS.iter().find(|k| k.name == name)
}

/// The sections, in table order.
fn sections() -> Vec<&'static str> {
    let mut out: Vec<&str> = Vec::new();
    for k in RUNTIME_KEYS {
        let s = k.split().0;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    out
}

/// What may appear directly in `section`: its keys, then its sub-sections.
fn known_in(section: &str) -> Vec<String> {
    let mut known: Vec<String> = RUNTIME_KEYS.iter().filter(|k| k.split().0 == section).map(|k| k.split().1.to_string()).collect();
    let prefix = format!("{section}.");
    for s in sections() {
        if let Some(rest) = s.strip_prefix(&prefix) {
            let child = rest.split('.').next().unwrap_or(rest).to_string();
            if !known.contains(&child) {
                known.push(child);
            }
        }
    }
    known
}

/// Read the `[runtime]` table (with its sub-tables) over the defaults.
pub fn parse(value: &toml::Value) -> Result<RuntimeSection, RuntimeKeyError> {
    let mut r = RuntimeSection::default();
    apply(&mut r, "runtime", value)?;
    Ok(r)
}

fn apply(r: &mut RuntimeSection, section: &str, value: &toml::Value) -> Result<(), RuntimeKeyError> {
    let table = value.as_table().ok_or(RuntimeKeyError::NotASection { section: section.into(), found: value.type_str() })?;
    for (k, v) in table {
        let full = format!("{section}.{k}");
        if let Some(key) = by_name(&full) {
            set(r, key, v)?;
        } else if sections().iter().any(|s| *s == full || s.starts_with(&format!("{full}."))) {
            apply(r, &full, v)?;
        } else {
            return Err(RuntimeKeyError::UnknownKey { section: section.into(), key: k.clone(), known: known_in(section) });
        }
    }
    Ok(())
}

fn set(r: &mut RuntimeSection, key: &'static RuntimeKey, v: &toml::Value) -> Result<(), RuntimeKeyError> {
    let wrong = |expected| RuntimeKeyError::WrongType { key: key.name, expected, found: v.type_str() };
    match key.access {
        KeyAccess::Real { set, .. } => {
            let x = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(wrong("a number")),
            };
            key.check(x)?;
            set(r, x);
        }
        KeyAccess::Integer { set, .. } => match v {
            toml::Value::Integer(i) => {
                key.check(*i as f64)?;
                set(r, *i);
            }
            toml::Value::Float(f) => {
                // Say the range first: `1e12` is refused as too large, not only as a float.
                key.check(*f)?;
                return Err(wrong("an integer"));
            }
            _ => return Err(wrong("an integer")),
        },
        KeyAccess::Bool { set, .. } => match v {
            toml::Value::Boolean(b) => set(r, *b),
            _ => return Err(wrong("true or false")),
        },
        KeyAccess::Text { set, .. } => match v {
            toml::Value::String(s) => set(r, s).map_err(|source| RuntimeKeyError::Choice { key: key.name, source })?,
            _ => return Err(wrong("a string")),
        },
    }
    Ok(())
}

/// The `[runtime…]` sections as TOML, every key with its value, unit,
/// description and range; an unset optional key is printed as a comment
/// with the value it takes with `params` (the supervisor's limits) and what
/// unset means. `testlung config` prints this after the core's keys.
pub fn to_toml(r: &RuntimeSection, params: &Params) -> String {
    let limits = super::supervisor_config(params, &r.supervisor).ok();
    let mut out = String::from("\n# [runtime…]: `testlung run` only (other commands check and ignore them).\n");
    let mut current = "";
    for key in RUNTIME_KEYS {
        let (section, name) = key.split();
        if section != current {
            out += &format!("\n[{section}]\n");
            current = section;
        }
        let (value, numeric) = match key.access {
            KeyAccess::Real { get, .. } => (get(r).map(fmt_edge), true),
            KeyAccess::Integer { get, .. } => (get(r).map(|v| v.to_string()), true),
            KeyAccess::Text { get, .. } => (get(r).map(|s| format!("{s:?}")), false),
            KeyAccess::Bool { get, .. } => (Some(get(r).to_string()), false),
        };
        let range = if numeric { format!(" [{} … {}]", fmt_edge(key.min), fmt_edge(key.max)) } else { String::new() };
        match value {
            Some(v) => out += &format!("{name} = {v}  # {} {}{range}\n", key.unit, key.description),
            None => {
                let v = key.effective.zip(limits.as_ref()).map(|(f, c)| fmt_edge(f(c))).unwrap_or_default();
                out += &format!("# {name} = {v}  # {} {}{range}; unset: {}\n", key.unit, key.description, key.unset)
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_ranges_finite_and_hold_the_defaults() {
        let d = RuntimeSection::default();
        for (i, a) in RUNTIME_KEYS.iter().enumerate() {
            assert!(RUNTIME_KEYS[i + 1..].iter().all(|b| b.name != a.name), "{}", a.name);
            assert!(a.name.starts_with("runtime."), "{}", a.name);
            match a.access {
                KeyAccess::Real { get, .. } => {
                    assert!(a.min.is_finite() && a.max.is_finite() && a.min < a.max, "{}", a.name);
                    if let Some(v) = get(&d) {
                        a.check(v).unwrap();
                    }
                }
                KeyAccess::Integer { get, .. } => {
                    assert!(a.min.is_finite() && a.max.is_finite() && a.min < a.max, "{}", a.name);
                    if let Some(v) = get(&d) {
                        a.check(v as f64).unwrap();
                    }
                }
                KeyAccess::Text { .. } | KeyAccess::Bool { .. } => {}
            }
        }
    }

    #[test]
    fn backend_names_are_the_command_line_names() {
        use clap::ValueEnum;
        let cli: Vec<String> = BackendKind::value_variants().iter().filter_map(|b| b.to_possible_value()).map(|p| p.get_name().to_string()).collect();
        assert_eq!(cli, BACKENDS.iter().map(|(_, n)| n.to_string()).collect::<Vec<_>>());
        for (b, n) in BACKENDS {
            assert_eq!(BackendKind::from_str(n, false), Ok(b));
        }
    }

    #[test]
    fn printed_defaults_read_back() {
        let text = to_toml(&RuntimeSection::default(), &Params::default());
        assert!(text.contains("\n# h_min = 2  # mm "), "{text}");
        assert!(text.contains("\n# p_max = 120  # hPa "), "{text}");
        let t: toml::Table = text.parse().unwrap();
        assert_eq!(parse(&t["runtime"]).unwrap(), RuntimeSection::default());
        let mut r = RuntimeSection::default();
        r.supervisor.h_min = Some(3.0);
        r.linux.enable_gpio = Some("/x/value".into());
        r.backend = BackendKind::Udp;
        let t: toml::Table = to_toml(&r, &Params::default()).parse().unwrap();
        assert_eq!(parse(&t["runtime"]).unwrap(), r);
    }

    #[test]
    fn errors_name_key_section_and_range() {
        let p = |s: &str| parse(&s.parse::<toml::Table>().unwrap()["runtime"]).unwrap_err().to_string();
        assert_eq!(
            p("[runtime.udp]\nhandshake_timeout = 1e20\n"),
            "runtime.udp.handshake_timeout = 1e20 s is out of range: allowed 0.01 … 60 s"
        );
        assert!(p("[runtime.linux]\nfoo = 1\n").starts_with("[runtime.linux]: unknown key foo; known keys: pwm_chip, pwm_channel"));
        assert!(p("[runtime.linux]\nfoo = 1\n").ends_with("sfm3300_address, calibration"));
        assert!(p("[runtime.linux.calibration]\nq = {gain = 1}\n").contains("known keys: p_aw, p_bel, h, flow"));
        assert_eq!(p("[runtime]\nbackend = \"can\"\n"), "runtime.backend: unknown backend `can`: allowed are sim, udp, linux");
        assert_eq!(p("[runtime]\nsupervisor = 3\n"), "[runtime.supervisor] must be a section (a TOML table), found integer");
        assert_eq!(p("[runtime]\nlog_capacity = 1024.0\n"), "runtime.log_capacity must be an integer, found float");
    }

    /// Every numeric key of the table refuses NaN, ±∞, a value just beyond
    /// each end and an absurd one, naming the key and its range; the switch
    /// refuses anything but a boolean.
    #[test]
    fn every_numeric_key_refuses_nan_inf_and_out_of_range() {
        let mut numeric = 0;
        for key in RUNTIME_KEYS {
            let (section, name) = key.split();
            let doc = |v: &str| format!("[{section}]\n{name} = {v}\n").parse::<toml::Table>().unwrap();
            let parse_at = |t: &toml::Table| parse(&t["runtime"]).map(|_| ());
            match key.access {
                KeyAccess::Real { .. } | KeyAccess::Integer { .. } => {
                    numeric += 1;
                    let span = key.max - key.min;
                    let is_int = matches!(key.access, KeyAccess::Integer { .. });
                    let fmt = |x: f64| if is_int { format!("{}", x as i128) } else { format!("{x:?}") };
                    for v in ["nan".to_string(), "inf".into(), "-inf".into(), "1e300".into(), fmt(key.max + span.max(1.0)), fmt(key.min - span.max(1.0))] {
                        let e = parse_at(&doc(&v)).unwrap_err().to_string();
                        assert!(e.contains(key.name), "{} = {v}: {e}", key.name);
                        assert!(e.contains("allowed") || e.contains("integer"), "{} = {v}: {e}", key.name);
                    }
                }
                KeyAccess::Bool { .. } => {
                    let e = parse_at(&doc("1")).unwrap_err().to_string();
                    assert_eq!(e, format!("{} must be true or false, found integer", key.name));
                    parse_at(&doc("true")).unwrap();
                }
                KeyAccess::Text { .. } => {}
            }
        }
        assert!(numeric >= 30, "{numeric} numeric keys");
    }
}
