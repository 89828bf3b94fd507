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
use crate::units;
use crate::variables::{self, Access, Scope};

/// A configuration error; the message names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("config file {path} is not valid TOML: {msg}")]
    Syntax { path: String, msg: String },
    #[error("config file {path}: {msg}")]
    Key { path: String, msg: String },
}

/// Read a configuration file over the defaults. A relative
/// `reference.replay_file` is resolved against the file's directory.
pub fn load(path: &Path) -> Result<Params, ConfigError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: name.clone(), source })?;
    let mut p = Params::default();
    apply_toml(&mut p, &text, &name)?;
    if !p.reference.replay_file.is_empty() {
        let f = PathBuf::from(&p.reference.replay_file);
        if f.is_relative() {
            if let Some(dir) = path.parent() {
                p.reference.replay_file = dir.join(f).display().to_string();
            }
        }
    }
    Ok(p)
}

/// Apply TOML text to `p`; `name` is used in messages.
pub fn apply_toml(p: &mut Params, text: &str, name: &str) -> Result<(), ConfigError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax {
        path: name.into(),
        msg: e.message().to_string() + &e.span().map(|s| format!(" (at byte {})", s.start)).unwrap_or_default(),
    })?;
    let key_err = |msg: String| ConfigError::Key { path: name.into(), msg };
    for (section, value) in &table {
        let Some(inner) = value.as_table() else {
            return Err(key_err(format!(
                "top-level key `{section}` must be a section like [lung]; known sections: {}",
                sections().join(", ")
            )));
        };
        if !sections().contains(&section.as_str()) {
            return Err(key_err(format!("unknown section [{section}]; known sections: {}", sections().join(", "))));
        }
        for (key, v) in inner {
            let full = format!("{section}.{key}");
            if full == "reference.h_schedule" {
                p.reference.h_schedule = parse_schedule(v).map_err(|m| key_err(format!("reference.h_schedule: {m}")))?;
                continue;
            }
            set_value(p, &full, v).map_err(key_err)?;
        }
    }
    Ok(())
}

/// Set one key from a TOML value (also used for `--set key=value` overrides).
pub fn set_value(p: &mut Params, full: &str, v: &toml::Value) -> Result<(), String> {
    let Some(var) = variables::by_name(full) else {
        let section = full.split('.').next().unwrap_or("");
        return Err(format!("unknown key `{full}`; known keys in [{section}]: {}", keys_of(section).join(", ")));
    };
    if var.scope == Scope::FmuOnly {
        return Err(format!("`{full}` exists only in the FMU; in a configuration use reference.h_schedule"));
    }
    let want = |kind: &str| format!("{full} must be {kind}, found {}", v.type_str());
    match var.access {
        Access::Real { .. } => {
            let x = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(want("a number")),
            };
            var.set_real(p, x)
        }
        Access::Integer { .. } => match v {
            toml::Value::Integer(i) => var.set_integer(p, *i),
            _ => Err(want("an integer")),
        },
        Access::Boolean { .. } => match v {
            toml::Value::Boolean(b) => var.set_boolean(p, *b),
            _ => Err(want("true or false")),
        },
        Access::String { .. } => match v {
            toml::Value::String(s) => var.set_string(p, s),
            _ => Err(want("a string")),
        },
        Access::Input { .. } | Access::Output { .. } | Access::OutputBool { .. } => {
            Err(format!("`{full}` is an FMU {} and cannot be configured", if matches!(var.access, Access::Input { .. }) { "input" } else { "output" }))
        }
    }
}

/// Parse `key=value` (value in TOML syntax, bare words taken as strings).
pub fn set_override(p: &mut Params, spec: &str) -> Result<(), String> {
    let (k, v) = spec.split_once('=').ok_or_else(|| format!("`{spec}` must look like key=value, e.g. lung.compliance=0.02"))?;
    let (k, v) = (k.trim(), v.trim());
    let doc = format!("x = {v}");
    let value = match doc.parse::<toml::Table>() {
        Ok(t) => t.get("x").cloned().unwrap_or(toml::Value::String(v.into())),
        Err(_) => toml::Value::String(v.into()),
    };
    if k == "reference.h_schedule" {
        p.reference.h_schedule = parse_schedule(&value)?;
        return Ok(());
    }
    set_value(p, k, &value)
}

fn parse_schedule(v: &toml::Value) -> Result<Vec<(f64, f64)>, String> {
    let arr = v.as_array().ok_or("must be a list of [time s, h* mm] pairs")?;
    let num = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
    arr.iter()
        .enumerate()
        .map(|(i, e)| {
            let pair = e.as_array().filter(|a| a.len() == 2).ok_or(format!("entry {} must be a [time s, h* mm] pair", i + 1))?;
            match (num(&pair[0]), num(&pair[1])) {
                (Some(t), Some(h)) => Ok((t, units::mm(h))),
                _ => Err(format!("entry {} must hold two numbers", i + 1)),
            }
        })
        .collect()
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

/// The whole configuration as TOML, every key with its current value, unit
/// and range in a comment (`testlung config` prints the defaults this way).
pub fn to_toml(p: &Params) -> String {
    let mut out = String::from("# testlung configuration: every key, in the unit given beside it.\n");
    let mut current = "";
    for v in variables::VARIABLES.iter().filter(|v| v.scope != Scope::FmuOnly) {
        let Some((section, key)) = v.name.split_once('.') else { continue };
        if section != current {
            out += &format!("\n[{section}]\n");
            current = section;
        }
        let value = match v.access {
            Access::Real { get, .. } => format!("{:?}", v.to_edge(get(p))),
            Access::Integer { get, .. } => format!("{}", get(p)),
            Access::Boolean { get, .. } => format!("{}", get(p)),
            Access::String { get, .. } => format!("{:?}", get(p)),
            _ => continue,
        };
        let range = match v.access {
            Access::Real { .. } | Access::Integer { .. } => format!(" [{} … {}]", v.min, v.max),
            _ => String::new(),
        };
        out += &format!("{key} = {value}  # {} {}{range}\n", v.unit_symbol(), v.description);
        if v.name == "reference.replay_loop" {
            let pts: Vec<String> =
                p.reference.h_schedule.iter().map(|(t, h)| format!("[{t:?}, {:?}]", units::to_mm(*h))).collect();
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
}
