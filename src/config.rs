//! Configuration files: TOML whose keys are the names of the variable table.
//!
//! ```toml
//! [lung]
//! compliance = 0.015     # L/hPa
//! [effort]
//! amplitude = 10.0       # hPa
//! [rig]
//! friction = 0.0         # N
//! [reference]
//! h_schedule = [[0, 16.6], [100, 13.0]]   # (s, mm) pairs
//! ```
//!
//! Every value is in the unit the table gives for its key (clinical units).
//! Unknown sections and keys, values of the wrong type and values outside
//! the table's range are rejected with the key's name. Cross-parameter
//! checks (T_i + T_e ≤ 1/f_mus, the schedule inside the working range, …)
//! run when the run is assembled. `reference.h_schedule`, a list, is the one
//! key outside the table (FMI has no arrays); its times are in s, its
//! heights in mm.

use std::path::{Path, PathBuf};

use crate::params::Params;
use crate::units::{self, fmt_edge};
use crate::variables::{self, Access, Scope, VariableError};

/// The `format` value that marks a controller file (see
/// [`crate::control::synthesis::CONTROLLER_FORMAT`]); a configuration file
/// that carries it is refused with a pointer to `--controller-file`.
const CONTROLLER_FORMAT_PREFIX: &str = "testlung-controller";

/// A configuration error; the message names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("config file {path} is not valid TOML: {msg}")]
    Syntax { path: String, msg: String },
    #[error("{}: {source}", place(.path))]
    Key { path: String, source: KeyError },
}

/// Where a key came from, for [`ConfigError::Key`]: `config file PATH`, or a
/// command-line option as given (a `path` starting with `--`).
fn place(path: &str) -> String {
    if path.starts_with("--") {
        path.to_string()
    } else {
        format!("config file {path}")
    }
}

/// A key that cannot be set; every message names the key (or section).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    #[error("unknown key `{key}`; known keys in [{section}]: {}", .known.join(", "))]
    UnknownKey { key: String, section: String, known: Vec<&'static str> },
    #[error("unknown section [{section}]; known sections: {}", .known.join(", "))]
    UnknownSection { section: String, known: Vec<&'static str> },
    #[error("top-level key `{key}` must be a section like [lung]; known sections: {}", .known.join(", "))]
    NotASection { key: String, known: Vec<&'static str> },
    #[error(
        "this is a controller file (format = \"{format}\", written by `testlung synthesize`), not a configuration; \
         pass it with --controller-file"
    )]
    ControllerFile { format: String },
    #[error("`{key}` exists only in the FMU; in a configuration use reference.h_schedule")]
    FmuOnly { key: String },
    #[error("`{key}` is an FMU {what} and cannot be configured")]
    NotConfigurable { key: String, what: &'static str },
    #[error("{key} must be {expected}, found {found}")]
    WrongType { key: String, expected: &'static str, found: &'static str },
    /// A choice key given a value of another type (a number for a choice
    /// of words, a boolean, a list, …).
    #[error("{key} must be one of {} (a string{}), found {found}", .allowed.join(", "), if *.numbers { " or a number" } else { "" })]
    NotAChoice { key: String, allowed: Vec<&'static str>, numbers: bool, found: &'static str },
    #[error(transparent)]
    Value(#[from] VariableError),
    #[error("reference.h_schedule: {0}")]
    Schedule(#[from] ScheduleError),
    #[error("`{spec}` must look like key=value, e.g. lung.compliance=0.02")]
    Override { spec: String },
    #[error("`{spec}`: the key before `=` is empty; known sections: {}", .known.join(", "))]
    EmptyKey { spec: String, known: Vec<&'static str> },
    #[error("`{spec}`: the value must be one TOML value; found more after it (`{rest}`)")]
    TrailingToml { spec: String, rest: String },
}

/// A malformed `reference.h_schedule` list (entries counted from 1).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    #[error("must be a list of [time s, h* mm] pairs")]
    NotAList,
    #[error("entry {0} must be a [time s, h* mm] pair")]
    NotAPair(usize),
    #[error("entry {0} must hold two numbers")]
    NotNumbers(usize),
}

/// Read a configuration file over the defaults. A relative
/// `reference.replay_file` is resolved against the file's directory.
pub fn load(path: &Path) -> Result<Params, ConfigError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: name.clone(), source })?;
    let mut p = Params::default();
    let given = apply_toml(&mut p, &text, &name)?;
    if let Some(dir) = path.parent() {
        rebase_replay_file(&mut p, &given, dir);
    }
    Ok(p)
}

/// Resolve a relative `reference.replay_file` against `dir` (the config
/// file's directory) when the file itself set that key (`given` are the
/// keys it set, as [`apply_table`] returns them).
/// The same for the `scenario` file.
pub fn rebase_replay_file(p: &mut Params, given: &[String], dir: &Path) {
    for (key, file) in [("reference.replay_file", &mut p.reference.replay_file), ("scenario", &mut p.scenario)] {
        if given.iter().any(|k| k == key) && !file.is_empty() {
            let f = PathBuf::from(&*file);
            if f.is_relative() {
                *file = dir.join(f).display().to_string();
            }
        }
    }
}

/// Parse TOML text (`name` is used in messages).
pub fn parse_table(text: &str, name: &str) -> Result<toml::Table, ConfigError> {
    text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax {
        path: name.into(),
        msg: e.message().to_string() + &e.span().map(|s| format!(" (at byte {})", s.start)).unwrap_or_default(),
    })
}

/// Apply TOML text to `p`; `name` is used in messages. Returns the full
/// names of the keys the text set, in file order (see [`apply_table`]).
pub fn apply_toml(p: &mut Params, text: &str, name: &str) -> Result<Vec<String>, ConfigError> {
    apply_table(p, &parse_table(text, name)?, name)
}

/// Apply a parsed configuration to `p`. Returns the full names of the keys
/// present in the document (`reference.h_schedule` included), so callers
/// can tell "given" from "equal to the default".
pub fn apply_table(p: &mut Params, table: &toml::Table, name: &str) -> Result<Vec<String>, ConfigError> {
    let key_err = |source: KeyError| ConfigError::Key { path: name.into(), source };
    if let Some(f) = table.get("format").and_then(|v| v.as_str()).filter(|f| f.starts_with(CONTROLLER_FORMAT_PREFIX)) {
        return Err(key_err(KeyError::ControllerFile { format: f.to_string() }));
    }
    let mut given = Vec::new();
    // keys that rewrite groups of others come first, whatever their place
    // in the file: the rig size, then the patient preset
    if let Some(v) = table.get("rig").and_then(|r| r.as_table()).and_then(|r| r.get("size")) {
        set_value(p, "rig.size", v).map_err(key_err)?;
    }
    for (key, value) in table.iter().filter(|(_, v)| !v.is_table()) {
        if !top_level_keys().contains(&key.as_str()) {
            return Err(key_err(KeyError::NotASection { key: key.clone(), known: sections() }));
        }
        set_value(p, key, value).map_err(key_err)?;
        given.push(key.clone());
    }
    for (section, value) in table {
        let Some(inner) = value.as_table() else {
            continue;
        };
        if !sections().contains(&section.as_str()) {
            return Err(key_err(KeyError::UnknownSection { section: section.clone(), known: sections() }));
        }
        for (key, v) in inner {
            let full = format!("{section}.{key}");
            if full == "reference.h_schedule" {
                p.reference.h_schedule = parse_schedule(v).map_err(|e| key_err(e.into()))?;
            } else if full == "rig.size" {
                // applied first, above
            } else {
                set_value(p, &full, v).map_err(key_err)?;
            }
            given.push(full);
        }
    }
    Ok(given)
}

/// Set one key from a TOML value (also used for `--set key=value` overrides).
pub fn set_value(p: &mut Params, full: &str, v: &toml::Value) -> Result<(), KeyError> {
    let Some(var) = variables::by_name(full) else {
        let section = full.split('.').next().unwrap_or("");
        if !sections().contains(&section) {
            return Err(KeyError::UnknownSection { section: section.into(), known: sections() });
        }
        return Err(KeyError::UnknownKey { key: full.into(), section: section.into(), known: keys_of(section) });
    };
    if var.scope == Scope::FmuOnly {
        return Err(KeyError::FmuOnly { key: full.into() });
    }
    let want = |expected: &'static str| KeyError::WrongType { key: full.into(), expected, found: v.type_str() };
    match var.access {
        Access::Real { .. } => {
            let x = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(want("a number")),
            };
            Ok(var.set_real(p, x)?)
        }
        Access::Integer { .. } => match v {
            toml::Value::Integer(i) => Ok(var.set_integer(p, *i)?),
            _ => Err(want("an integer")),
        },
        Access::Boolean { .. } => match v {
            toml::Value::Boolean(b) => Ok(var.set_boolean(p, *b)?),
            _ => Err(want("true or false")),
        },
        Access::String { .. } => match v {
            toml::Value::String(s) => Ok(var.set_string(p, s)?),
            // a choice whose words are numbers (`lung.tube = 7.0`, `--set lung.tube=7`)
            toml::Value::Integer(_) | toml::Value::Float(_) if var.has_numeric_choices() => {
                let (x, text) = match v {
                    toml::Value::Integer(i) => (*i as f64, i.to_string()),
                    toml::Value::Float(f) => (*f, f.to_string()),
                    _ => unreachable!("matched as a number above"),
                };
                // a number that is none of the words is refused by the entry, listing them
                Ok(var.set_string(p, var.numeric_choice(x).unwrap_or(&text))?)
            }
            _ => match var.choices() {
                Some(allowed) => Err(KeyError::NotAChoice { key: full.into(), allowed, numbers: var.has_numeric_choices(), found: v.type_str() }),
                None => Err(want("a string")),
            },
        },
        Access::Input { .. } | Access::InputInt { .. } | Access::Output { .. } | Access::OutputBool { .. } | Access::OutputInt { .. } => Err(KeyError::NotConfigurable {
            key: full.into(),
            what: if matches!(var.access, Access::Input { .. } | Access::InputInt { .. }) { "input" } else { "output" },
        }),
    }
}

/// Check every Real and Integer entry of the table in the given sections
/// (`["plant", "control"]`; all sections when empty) of an already
/// assembled `p` against its range, as if each had been set one by one:
/// for values that arrive as a whole (a controller file's design inputs,
/// a restored FMU state). NaN is out of every range. The comparison is in
/// SI against the converted bounds, so a value set exactly at an edge
/// passes; the error names the key and gives the value in its edge unit.
pub fn check_params(p: &Params, sections: &[&str]) -> Result<(), VariableError> {
    for v in variables::VARIABLES {
        let section = v.name.split_once('.').map(|(s, _)| s).unwrap_or("");
        if !sections.is_empty() && !sections.contains(&section) {
            continue;
        }
        let si = match v.access {
            Access::Real { get, .. } => get(p),
            Access::Integer { get, .. } => get(p) as f64,
            _ => continue,
        };
        let (lo, hi) = (v.to_si(v.min), v.to_si(v.max));
        if si.is_nan() || si < lo || si > hi {
            return Err(VariableError::OutOfRange { name: v.name, value: v.to_edge(si), unit: v.unit_symbol(), min: v.min, max: v.max });
        }
    }
    Ok(())
}

/// Parse `key=value` (value in TOML syntax, bare words taken as strings)
/// and set it. Returns the key that was set.
pub fn set_override<'s>(p: &mut Params, spec: &'s str) -> Result<&'s str, KeyError> {
    let (k, v) = spec.split_once('=').ok_or_else(|| KeyError::Override { spec: spec.into() })?;
    let (k, v) = (k.trim(), v.trim());
    if k.is_empty() {
        return Err(KeyError::EmptyKey { spec: spec.into(), known: sections() });
    }
    let doc = format!("x = {v}");
    let value = match doc.parse::<toml::Table>() {
        Ok(t) => {
            // `x = 0.02\ny = 5` parses as two keys: the second is not ignored
            if let Some(extra) = t.keys().find(|key| key.as_str() != "x") {
                return Err(KeyError::TrailingToml { spec: spec.into(), rest: extra.clone() });
            }
            t.get("x").cloned().unwrap_or(toml::Value::String(v.into()))
        }
        Err(_) => toml::Value::String(v.into()),
    };
    if k == "reference.h_schedule" {
        p.reference.h_schedule = parse_schedule(&value)?;
    } else {
        set_value(p, k, &value)?;
    }
    Ok(k)
}

fn parse_schedule(v: &toml::Value) -> Result<Vec<(f64, f64)>, ScheduleError> {
    let arr = v.as_array().ok_or(ScheduleError::NotAList)?;
    let num = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
    arr.iter()
        .enumerate()
        .map(|(i, e)| {
            let pair = e.as_array().filter(|a| a.len() == 2).ok_or(ScheduleError::NotAPair(i + 1))?;
            match (num(&pair[0]), num(&pair[1])) {
                (Some(t), Some(h)) => Ok((t, units::mm(h))),
                _ => Err(ScheduleError::NotNumbers(i + 1)),
            }
        })
        .collect()
}

/// Entries of the table without a section (`patient`), written at the top
/// of a file before any `[section]`.
fn top_level_keys() -> Vec<&'static str> {
    variables::VARIABLES.iter().filter(|v| v.causality == variables::Causality::Parameter && !v.name.contains('.')).map(|v| v.name).collect()
}

fn sections() -> Vec<&'static str> {
    let mut s: Vec<&str> = variables::VARIABLES.iter().filter_map(|v| v.name.split_once('.').map(|x| x.0)).collect();
    s.dedup();
    s
}

fn keys_of(section: &str) -> Vec<&'static str> {
    let mut keys: Vec<&str> = variables::VARIABLES
        .iter()
        .filter(|v| v.scope == Scope::All || v.scope == Scope::ConfigOnly)
        .filter_map(|v| v.name.split_once('.').filter(|(s, _)| *s == section).map(|(_, k)| k))
        .collect();
    if section == "reference" {
        keys.push("h_schedule");
    }
    keys
}

/// The value of parameter `v` in `p` as a configuration file writes it (its
/// edge unit; strings quoted), `None` for an entry without a value there.
pub fn value_text(v: &variables::Variable, p: &Params) -> Option<String> {
    Some(match v.access {
        Access::Real { get, .. } => match v.unit {
            Some(u) => u.fmt_si(get(p)),
            None => fmt_edge(get(p)),
        },
        Access::Integer { get, .. } => format!("{}", get(p)),
        Access::Boolean { get, .. } => format!("{}", get(p)),
        Access::String { get, .. } => format!("{:?}", get(p)),
        _ => return None,
    })
}

/// A patient preset a configuration names and then overrides: with
/// `patient = NAME` in `table` (applied first, [`apply_table`]), the keys of
/// `given` that the file also sets and whose values in `p` differ from the
/// preset's, as `key = value (preset: x)`. Empty when nothing overrides the
/// preset (or no preset is named). The trap it shows: a whole configuration
/// (`testlung config`) with only `patient` changed runs the file's patient.
pub fn preset_overrides(p: &Params, table: &toml::Table, given: &[String]) -> Vec<String> {
    let Some(name) = table.get("patient").and_then(|v| v.as_str()) else { return Vec::new() };
    let mut preset = Params::default();
    if crate::patient::table::apply_preset(&mut preset, name).is_err() {
        return Vec::new();
    }
    given
        .iter()
        .filter(|k| k.as_str() != "patient")
        .filter_map(|k| variables::by_name(k))
        .filter_map(|v| {
            let (ours, theirs) = (value_text(v, p)?, value_text(v, &preset)?);
            (preset_sets(v.name) && ours != theirs).then(|| format!("{} = {ours} (preset: {theirs})", v.name))
        })
        .collect()
}

/// Whether a preset writes the key (the patient's groups, and the breath
/// analysis' flow thresholds it sizes for the patient).
pub fn preset_sets(name: &str) -> bool {
    name.starts_with("lung.") || name.starts_with("effort.") || name.starts_with("monitor.breath_flow_")
}

/// ` [one of "a", "b"]` for a choice key, each word as the file writes it
/// (quoted: `lung.tube = "7.0"`, which reads back as written), "" otherwise.
fn choices_text(v: &variables::Variable) -> String {
    match v.choices() {
        Some(words) => format!(" [one of {}]", words.iter().map(|w| format!("{w:?}")).collect::<Vec<_>>().join(", ")),
        None => String::new(),
    }
}

/// The whole configuration as TOML, every key with its current value, unit
/// and range in a comment (`testlung config` prints the defaults this way,
/// followed by the runtime's `[runtime…]` keys). Values are printed in the
/// shortest form that loads back to the same SI number ([`units::Unit::fmt_si`]).
pub fn to_toml(p: &Params) -> String {
    let mut out = String::from("# testlung configuration: every key, in the unit given beside it.\n");
    for v in variables::VARIABLES.iter().filter(|v| top_level_keys().contains(&v.name)) {
        if let Access::String { get, .. } = v.access {
            out += &format!("{} = {:?}  # {}{}\n", v.name, get(p), v.description, choices_text(v));
        }
    }
    let mut current = "";
    for v in variables::VARIABLES.iter().filter(|v| v.scope != Scope::FmuOnly) {
        let Some((section, key)) = v.name.split_once('.') else { continue };
        if section != current {
            out += &format!("\n[{section}]\n");
            current = section;
        }
        let Some(value) = value_text(v, p) else { continue };
        let range = match v.access {
            Access::Real { .. } | Access::Integer { .. } => format!(" [{} … {}]", fmt_edge(v.min), fmt_edge(v.max)),
            _ => choices_text(v),
        };
        out += &format!("{key} = {value}  # {} {}{range}\n", v.unit_symbol(), v.description);
        if v.name == "reference.replay_loop" {
            let pts: Vec<String> = p
                .reference
                .h_schedule
                .iter()
                .map(|(t, h)| format!("[{}, {}]", units::SECOND.fmt_si(*t), units::MM.fmt_si(*h)))
                .collect();
            out += &format!("h_schedule = [{}]  # (s, mm) set-points of the plate height h*\n", pts.join(", "));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_of_the_defaults() {
        let d = Params::default();
        let text = to_toml(&d);
        let mut p = Params::default();
        p.lung.compliance = 1.0; // must be overwritten
        apply_toml(&mut p, &text, "defaults").unwrap();
        assert!((p.lung.compliance - d.lung.compliance).abs() < 1e-18);
        assert_eq!(p.reference.h_schedule.len(), d.reference.h_schedule.len());
        assert!((p.rig.virtual_rest - d.rig.virtual_rest).abs() < 1e-15);
    }

    #[test]
    fn errors_name_the_key() {
        let mut p = Params::default();
        let e = apply_toml(&mut p, "[lung]\ncompliancy = 0.01\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("a.toml") && e.contains("lung.compliancy") && e.contains("compliance"), "{e}");
        let e = apply_toml(&mut p, "[lung]\ncompliance = -0.01\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("lung.compliance") && e.contains("allowed"), "{e}");
        let e = apply_toml(&mut p, "[lungs]\nR = 1\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("[lungs]"), "{e}");
        let e = apply_toml(&mut p, "[rig]\nfriction = \"lots\"\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("rig.friction must be a number"), "{e}");
        let e = apply_toml(&mut p, "[lung\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("not valid TOML"), "{e}");
        let e = apply_toml(&mut p, "[reference]\nh_schedule = [[0, 16.6], [1]]\n", "a.toml").unwrap_err().to_string();
        assert!(e.contains("entry 2"), "{e}");
    }

    #[test]
    fn overrides() {
        let mut p = Params::default();
        set_override(&mut p, "control.kind=pi").unwrap();
        set_override(&mut p, "rig.friction = 0").unwrap();
        set_override(&mut p, "reference.h_schedule=[[0, 10], [5, 20]]").unwrap();
        assert_eq!(p.control.kind, crate::params::ControllerKind::Pi);
        assert_eq!(p.rig.friction, 0.0);
        assert_eq!(p.reference.h_schedule, vec![(0.0, 0.01), (5.0, 0.02)]);
        assert!(set_override(&mut p, "nonsense").is_err());
    }

    /// Issue 15: `--set =5` answered "known keys in []:", an unknown
    /// section listed no keys, and trailing TOML after the value was ignored.
    #[test]
    fn override_errors_say_what_is_wrong() {
        let mut p = Params::default();
        let e = set_override(&mut p, "=5").unwrap_err();
        assert!(matches!(e, KeyError::EmptyKey { .. }), "{e}");
        assert!(e.to_string().contains("known sections: lung"), "{e}");
        assert!(!e.to_string().contains("[]"), "{e}");
        let e = set_override(&mut p, "lungs.compliance=0.02").unwrap_err();
        assert!(matches!(e, KeyError::UnknownSection { .. }) && e.to_string().contains("[lungs]"), "{e}");
        let before = p.clone();
        let e = set_override(&mut p, "lung.compliance=0.02\nresistance = 5").unwrap_err();
        assert!(matches!(e, KeyError::TrailingToml { .. }) && e.to_string().contains("resistance"), "{e}");
        let e = set_override(&mut p, "lung.compliance=0.02\n[rig]\nfriction = 9").unwrap_err();
        assert!(matches!(e, KeyError::TrailingToml { .. }), "{e}");
        assert_eq!(p, before, "a refused override changes nothing");
        set_override(&mut p, "lung.compliance=0.02 # a comment is fine").unwrap();
        assert!((p.lung.compliance - 2e-7).abs() < 1e-20);
    }

    /// The whole-struct check: the defaults pass, each table edge passes
    /// (set through the table, so at the exact converted bound), one step
    /// beyond fails naming the key, NaN fails.
    #[test]
    fn check_params_matches_the_table_edges() {
        assert_eq!(check_params(&Params::default(), &[]), Ok(()));
        for v in variables::VARIABLES.iter().filter(|v| matches!(v.access, Access::Real { .. })) {
            for edge in [v.min, v.max].into_iter().filter(|x| x.is_finite()) {
                let mut p = Params::default();
                v.set_real(&mut p, edge).unwrap();
                assert_eq!(check_params(&p, &[]), Ok(()), "{} = {edge}", v.name);
            }
            let Access::Real { set, .. } = v.access else { unreachable!() };
            let mut p = Params::default();
            set(&mut p, f64::NAN);
            let e = check_params(&p, &[]).unwrap_err();
            assert!(e.to_string().starts_with(v.name), "{e}");
            if v.max.is_finite() {
                let mut p = Params::default();
                set(&mut p, v.to_si(v.max) * (1.0 + 1e-9) + 1e-300);
                assert!(check_params(&p, &[]).is_err(), "{} above max", v.name);
                let sec = v.name.split_once('.').unwrap().0;
                let other = if sec == "lung" { "rig" } else { "lung" };
                assert_eq!(check_params(&p, &[other]), Ok(()), "only the named sections are checked");
            }
        }
    }

    #[test]
    fn printed_defaults_load_back_exactly_and_read_as_written() {
        let d = Params::default();
        let text = to_toml(&d);
        assert!(text.contains("\ncompliance = 0.015 "), "{text}");
        assert!(text.contains("\nflow_scale = 1.8 "), "{text}");
        assert!(text.contains("\nh_schedule = [[0, 16.6]] "), "{text}");
        let mut p = Params::default();
        p.lung.compliance = 1.0;
        p.control.flow_scale = 1.0;
        apply_toml(&mut p, &text, "defaults").unwrap();
        assert_eq!(p, d);
    }

    /// `lung.tube`'s words are diameters: `--set lung.tube=7.0` was refused
    /// ("must be a string, found float"), only `'lung.tube="7.0"'` worked.
    /// Every obvious spelling of an offered diameter names it; anything else
    /// is refused with the list of allowed values.
    #[test]
    fn a_tube_is_set_by_any_spelling_of_its_diameter() {
        for spec in ["lung.tube=7.0", "lung.tube=7", "lung.tube=\"7.0\"", "lung.tube=\"7\"", "lung.tube = 7.00", "lung.tube='7'"] {
            let mut p = Params::default();
            set_override(&mut p, spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
            assert_eq!(crate::patient::tube_name(p.patient.tube_id), "7.0", "{spec}");
        }
        for (text, want) in [("[lung]\ntube = 6.5\n", "6.5"), ("[lung]\ntube = 8\n", "8.0"), ("[lung]\ntube = \"6\"\n", "6.0"), ("[lung]\ntube = \"none\"\n", "none")] {
            let mut p = Params::default();
            apply_toml(&mut p, text, "t.toml").unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(crate::patient::tube_name(p.patient.tube_id), want, "{text}");
        }
        let mut p = Params::default();
        for spec in ["lung.tube=7.2", "lung.tube=\"7.2\"", "lung.tube=true", "lung.tube=[7]", "lung.tube=7mm", "lung.tube=-7", "lung.tube=inf", "lung.tube=\" 7.0\"", "lung.tube=7.", "lung.tube=\"+7\""] {
            let e = set_override(&mut p, spec).unwrap_err().to_string();
            assert!(e.contains("lung.tube") && e.contains("none, 6.0, 6.5, 7.0, 7.5, 8.0"), "{spec}: {e}");
        }
        assert_eq!(p, Params::default(), "a refused tube changes nothing");
        // a choice of words given a number says what it takes
        let e = set_override(&mut p, "control.kind=3").unwrap_err().to_string();
        assert_eq!(e, "control.kind must be one of hinf, hinf-2dof, hinf-2dof-learn, pi, ideal (a string), found integer");
        let e = set_override(&mut p, "lung.tube=false").unwrap_err().to_string();
        assert_eq!(e, "lung.tube must be one of none, 6.0, 6.5, 7.0, 7.5, 8.0 (a string or a number), found boolean");
    }

    /// `testlung config` printed the tube's options as bare numbers: every
    /// choice key now lists its words quoted, and each of them, written as
    /// the dump writes it, loads back to that word.
    #[test]
    fn the_dump_lists_every_choice_in_a_form_that_reads_back() {
        let text = to_toml(&Params::default());
        assert!(text.contains("\ntube = \"none\" ") && text.contains(" [one of \"none\", \"6.0\", \"6.5\", \"7.0\", \"7.5\", \"8.0\"]\n"), "{text}");
        let mut n = 0;
        for v in variables::VARIABLES.iter().filter(|v| v.scope != Scope::FmuOnly) {
            let (Some(words), Access::String { get, .. }) = (v.choices(), v.access) else { continue };
            assert!(text.contains(&choices_text(v)), "{}", v.name);
            for w in words {
                let doc = match v.name.split_once('.') {
                    Some((section, key)) => format!("[{section}]\n{key} = {w:?}\n"),
                    None => format!("{} = {w:?}\n", v.name),
                };
                let mut p = Params::default();
                apply_toml(&mut p, &doc, "dump").unwrap_or_else(|e| panic!("{doc}: {e}"));
                assert_eq!(get(&p), w, "{doc}");
                n += 1;
            }
        }
        assert!(n > 30, "{n} words");
    }

    #[test]
    fn given_keys_come_from_the_document_not_the_text() {
        let mut p = Params::default();
        let given = apply_toml(&mut p, "# replay_file = \"x.csv\" is set elsewhere\n[rig]\nfriction = 0\n", "a.toml").unwrap();
        assert_eq!(given, vec!["rig.friction".to_string()]);
        let given = apply_toml(&mut p, "[reference]\nh_schedule = [[0, 16.6]]\nreplay_file = \"r.csv\"\n", "a.toml").unwrap();
        assert_eq!(given, vec!["reference.h_schedule".to_string(), "reference.replay_file".to_string()]);
        rebase_replay_file(&mut p, &given, Path::new("/cfg"));
        assert_eq!(p.reference.replay_file, "/cfg/r.csv");
        let mut q = Params::default();
        q.reference.replay_file = "r.csv".into();
        rebase_replay_file(&mut q, &["rig.friction".to_string()], Path::new("/cfg"));
        assert_eq!(q.reference.replay_file, "r.csv");
    }

    #[test]
    fn a_controller_file_is_not_a_configuration() {
        let mut p = Params::default();
        let e = apply_toml(&mut p, "format = \"testlung-controller/1\"\n[design]\ngamma = 2.0\n", "k.toml").unwrap_err();
        assert!(matches!(e, ConfigError::Key { source: KeyError::ControllerFile { .. }, .. }), "{e}");
        assert!(e.to_string().contains("--controller-file"), "{e}");
    }
}
