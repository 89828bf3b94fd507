//! Scenario scripts: a timeline of parameter changes applied during a run
//! on the step grid (docs/patients.md §9).
//!
//! ```toml
//! [[event]]
//! t = 60                      # s from the start (or: breath = 20, the onset of breath 20)
//! at = "next_breath"          # "now" (default) or at the next effort onset after t
//! ramp = 30                   # s: Real keys move linearly from their values at the event to the target
//! set = { "lung.compliance" = 0.03, "effort.amplitude" = 6.0 }
//! ```
//!
//! Keys are those of the variable table, in its units; only tunable
//! parameters may appear. Everything is validated before the run
//! ([`Scenario::parse`] with the run's parameters): keys exist and are
//! tunable, every value is in range, times (and breath indices) do not
//! decrease, and the whole patient is consistent after every event and at
//! every step of every ramp (T_i + T_e ≤ 1/f, …) and keeps the kind of lung
//! model the run started with ([`crate::closed_loop::same_model_kind`]: a
//! cough needs the library patient, which a run on the paper's lung cannot
//! switch to); the rig holds the patient after every event (the volume
//! check, [`crate::sizing::check_volume`]). A ramp ends before the
//! next event starts. At run time an event fires on the first step k with
//! k·Ts ≥ t (rounded to the grid: `k = round(t/Ts)`), or on the step of the
//! onset of breath `breath`; `at = "next_breath"` waits from there for the
//! next onset. Ramped values are applied at every step.

use crate::params::Params;
use crate::variables::{self, Access, Variability};

/// A scenario that cannot be used; every message names the event (counted
/// from 1) and the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("scenario {file}: {msg}")]
    Invalid { file: String, msg: String },
    #[error("cannot read scenario file {file}: {msg}")]
    Io { file: String, msg: String },
}

/// The start of a scenario log entry for an event the running loop refused
/// (state-dependent: e.g. a sigmoid compartment the new parameters would put
/// past its asymptote); the run goes on with the patient as it was, and
/// `simulate` exits non-zero at the end, the FMU logs a warning.
pub const REFUSED: &str = "REFUSED";

/// The start of the entry [`Player::outcome`] adds for each event a run
/// ended before (a time after the run's end, a breath it did not reach):
/// the scenario was not played as written; `simulate` exits non-zero.
pub const NOT_REACHED: &str = "NOT REACHED";

/// How a log entry (time s, text) of [`Player::log`] / [`Player::outcome`]
/// is shown: by `simulate`, `simulate --ventilator` and the FMU's log.
pub fn entry_text(t: f64, what: &str) -> String {
    format!("scenario at {} s: {what}", crate::units::fmt_edge(t))
}

/// When an event fires.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum When {
    /// At step k.
    Step(u64),
    /// At the onset of breath n (onset count reaching n).
    Breath(u64),
}

/// One event, validated.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Event {
    pub when: When,
    pub next_breath: bool,
    /// Ramp length in steps (0 = at once).
    pub ramp: u64,
    /// (table index, edge value) for Real keys; others as TOML text.
    pub reals: Vec<(usize, f64)>,
    pub others: Vec<(usize, String)>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scenario {
    pub events: Vec<Event>,
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Scenario {
    /// Read and validate `path` against the run's parameters `p` (step `p.sim.ts`).
    pub fn load(path: &std::path::Path, p: &Params) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io { file: file.clone(), msg: e.to_string() })?;
        Self::parse(&text, &file, p)
    }

    /// Parse and validate TOML text (`file` names it in messages).
    pub fn parse(text: &str, file: &str, p: &Params) -> Result<Self, ScenarioError> {
        let bad = |msg: String| ScenarioError::Invalid { file: file.into(), msg };
        let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| bad(format!("not valid TOML: {}", e.message())))?;
        if let Some(k) = doc.keys().find(|k| *k != "event") {
            return Err(bad(format!("unknown top-level key `{k}`; a scenario holds [[event]] tables only")));
        }
        let list = match doc.get("event") {
            Some(toml::Value::Array(a)) => a.clone(),
            Some(_) => return Err(bad("`event` must be written as [[event]] tables".into())),
            None => Vec::new(),
        };
        let ts = p.sim.ts;
        let mut events = Vec::new();
        let mut params = p.clone();
        let mut last: Option<When> = None;
        let mut ramp_end_s = 0.0f64;
        // the parameters after each event and the keys it sets (for the keys without effect, below)
        let (mut states, mut event_keys): (Vec<Params>, Vec<Vec<&'static str>>) = (Vec::new(), Vec::new());
        for (n, e) in list.iter().enumerate() {
            let n = n + 1;
            let t = e.as_table().ok_or_else(|| bad(format!("event {n} must be a table")))?;
            if let Some(k) = t.keys().find(|k| !["t", "breath", "at", "ramp", "set"].contains(&k.as_str())) {
                return Err(bad(format!("event {n}: unknown key `{k}` (allowed: t, breath, at, ramp, set)")));
            }
            let num = |k: &str| t.get(k).map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
            let when = match (num("t"), t.get("breath")) {
                (Some(Some(x)), None) if x >= 0.0 && x <= p.sim.duration.max(1e7) && x.is_finite() => When::Step((x / ts).round() as u64),
                (None, Some(toml::Value::Integer(b))) if *b >= 1 => When::Breath(*b as u64),
                (Some(_), Some(_)) => return Err(bad(format!("event {n}: give t or breath, not both"))),
                (None, None) => return Err(bad(format!("event {n}: needs t (s) or breath (index ≥ 1)"))),
                _ => return Err(bad(format!("event {n}: t must be a time 0 … 1e7 s, breath an integer ≥ 1"))),
            };
            match (last, when) {
                (Some(When::Step(a)), When::Step(b)) if b < a => return Err(bad(format!("event {n}: times must not decrease"))),
                (Some(When::Breath(a)), When::Breath(b)) if b < a => return Err(bad(format!("event {n}: breath indices must not decrease"))),
                (Some(When::Step(_)), When::Breath(_)) | (Some(When::Breath(_)), When::Step(_)) => {
                    return Err(bad(format!("event {n}: a scenario uses either t or breath for every event, not both")))
                }
                _ => {}
            }
            if let When::Step(k) = when {
                if (k as f64) * ts < ramp_end_s - 1e-12 {
                    return Err(bad(format!("event {n} at {} s starts before the previous ramp ends ({ramp_end_s} s)", k as f64 * ts)));
                }
            }
            last = Some(when);
            let next_breath = match t.get("at").map(|v| v.as_str()) {
                None | Some(Some("now")) => false,
                Some(Some("next_breath")) => true,
                _ => return Err(bad(format!("event {n}: at must be \"now\" or \"next_breath\""))),
            };
            let ramp_s = match num("ramp") {
                None => 0.0,
                Some(Some(r)) if (0.0..=1e6).contains(&r) => r,
                _ => return Err(bad(format!("event {n}: ramp must be a duration 0 … 1e6 s"))),
            };
            if let When::Step(k) = when {
                ramp_end_s = k as f64 * ts + ramp_s;
            }
            let set = t.get("set").and_then(|v| v.as_table()).ok_or_else(|| bad(format!("event {n}: needs set = {{ \"key\" = value, … }}")))?;
            let before = params.clone();
            let (mut reals, mut others) = (Vec::new(), Vec::new());
            for (key, v) in set {
                let Some(idx) = variables::VARIABLES.iter().position(|x| x.name == key.as_str()) else {
                    return Err(bad(format!("event {n}: unknown key `{key}`")));
                };
                let var = &variables::VARIABLES[idx];
                if var.variability != Variability::Tunable || var.name == "reference.h_ref" {
                    return Err(bad(format!("event {n}: `{key}` is not a tunable parameter (only those may change during a run)")));
                }
                crate::config::set_value(&mut params, key, v).map_err(|e| bad(format!("event {n}: {e}")))?;
                match var.access {
                    Access::Real { .. } => reals.push((idx, var.get_real(&params).unwrap_or(f64::NAN))),
                    _ => others.push((idx, value_text(v))),
                }
            }
            // the consistent set after the event, and at every step of its ramp
            let check = |q: &Params, at: &str| {
                consistent(q).and_then(|()| crate::closed_loop::same_model_kind(p, q).map_err(|e| e.to_string())).map_err(|e| bad(format!("event {n}{at}: {e}")))
            };
            check(&params, "")?;
            // the rig holds the patient after the event (§12 of docs/patients.md)
            crate::sizing::check_volume(&params).map_err(|e| bad(format!("event {n}: {e}")))?;
            let ramp = (ramp_s / ts).round() as u64;
            if ramp > 0 {
                for j in 1..ramp {
                    let mut q = params.clone();
                    interpolate(&mut q, &before, &reals, j as f64 / ramp as f64);
                    check(&q, &format!(" (ramp step {j} of {ramp})"))?;
                }
            }
            event_keys.push(reals.iter().map(|r| r.0).chain(others.iter().map(|o| o.0)).map(|i| variables::VARIABLES[i].name).collect());
            states.push(params.clone());
            events.push(Event { when, next_breath, ramp, reals, others });
        }
        // a key an event sets that has no effect from then on (the linear
        // compliance of a sigmoid lung, …: crate::patient::unused) is refused
        for (i, keys) in event_keys.iter().enumerate() {
            let unused = crate::patient::unused::unused_throughout(&states[i..]);
            if let Some(u) = unused.iter().find(|u| keys.contains(&u.key)) {
                let origin = |c: &str| match (0..=i).rev().find(|j| event_keys[*j].contains(&c)) {
                    Some(j) => format!("set by event {}", j + 1),
                    None => "the run's value".to_string(),
                };
                return Err(bad(format!("event {}: {}", i + 1, u.message(&states[i], &origin))));
            }
        }
        Ok(Scenario { events })
    }
}

/// The parameters after each event of the scenario file `path` played over
/// `p`, as far as the file can be read: nothing is validated and what
/// cannot be read or set is skipped ([`Scenario::load`] refuses it with the
/// reason). For the keys without effect before the run: a key the run's
/// parameters leave unused may be put to use by a later event
/// ([`crate::patient::unused::unused_throughout`]).
pub fn planned_states(path: &std::path::Path, p: &Params) -> Vec<Params> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    let Ok(doc) = text.parse::<toml::Table>() else { return Vec::new() };
    let Some(toml::Value::Array(list)) = doc.get("event") else { return Vec::new() };
    let mut q = p.clone();
    let mut out = Vec::new();
    for set in list.iter().filter_map(|e| e.get("set").and_then(|s| s.as_table())) {
        for (key, v) in set {
            let _ = crate::config::set_value(&mut q, key, v);
        }
        out.push(q.clone());
    }
    out
}

/// Whether the patient of `p` is consistent (the checks of the run's start).
pub fn consistent(p: &Params) -> Result<(), String> {
    let cfg = crate::patient::table::structured(p).map_err(|e| e.to_string())?;
    if crate::patient::table::is_paper(&cfg) {
        crate::lung::validate_lung(&p.lung).map_err(|e| e.to_string())?;
        crate::lung::validate_effort(&p.effort, p.sim.ts).map_err(|e| e.to_string())
    } else {
        cfg.validate(p.sim.ts).map_err(|e| e.to_string())
    }
}

/// Real keys at fraction `f` between their values in `from` and the targets.
fn interpolate(p: &mut Params, from: &Params, reals: &[(usize, f64)], f: f64) {
    for &(idx, target) in reals {
        let v = &variables::VARIABLES[idx];
        if let Some(a) = v.get_real(from) {
            let _ = v.set_real(p, a + (target - a) * f);
        }
    }
}

/// A scenario being played: which event is next, the ramp in progress.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Player {
    scenario: Scenario,
    /// The parameters the scenario acts on (a copy of the run's).
    params: Params,
    next: usize,
    /// The next event is due and waits for the next onset (onset count then).
    waiting: Option<u64>,
    /// Ramp in progress: event index, start step, values at its start.
    ramp: Option<(usize, u64, Params)>,
    /// What fired, for the report: (time s, text).
    pub log: Vec<(f64, String)>,
    /// The parameters the running loop last took, the run's own at the
    /// start ([`Player::refused`] returns to them; `None` only in a state
    /// written before this field existed).
    #[serde(default)]
    applied: Option<Params>,
}

impl Player {
    pub fn new(scenario: Scenario, params: Params) -> Self {
        Self { applied: Some(params.clone()), scenario, params, next: 0, waiting: None, ramp: None, log: Vec::new() }
    }

    /// The loop took the parameters [`Player::due`] gave.
    pub fn accepted(&mut self) {
        self.applied = Some(self.params.clone());
    }

    /// The loop refused them: the scenario goes on from the parameters it
    /// last took, so that a refused change does not ride along with (and
    /// refuse) every later event.
    pub fn refused(&mut self) {
        if let Some(a) = &self.applied {
            self.params = a.clone();
        }
    }
    /// The parameters as the scenario has set them so far.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// What happened, for the end of a run at `t_end` (s): the log, then one
    /// [`NOT_REACHED`] entry at `t_end` per event that never fired (and a
    /// ramp still running, which is reported as not finished).
    pub fn outcome(&self, t_end: f64, ts: f64) -> Vec<(f64, String)> {
        let mut out = self.log.clone();
        for (i, e) in self.scenario.events.iter().enumerate().skip(self.next) {
            let when = match e.when {
                When::Step(k) => format!("t = {} s", crate::units::fmt_edge(k as f64 * ts)),
                When::Breath(b) => format!("breath = {b}"),
            };
            let wait = if e.next_breath { ", at the next breath" } else { "" };
            out.push((t_end, format!("{NOT_REACHED}: event {} ({when}{wait}) was due after the run ended at {} s", i + 1, crate::units::fmt_edge(t_end))));
        }
        if let Some((i, k0, _)) = &self.ramp {
            let e = &self.scenario.events[*i];
            out.push((
                t_end,
                format!(
                    "{NOT_REACHED}: the ramp of event {} ({} s from {} s) was still running when the run ended at {} s",
                    i + 1,
                    crate::units::fmt_edge(e.ramp as f64 * ts),
                    crate::units::fmt_edge(*k0 as f64 * ts),
                    crate::units::fmt_edge(t_end)
                ),
            ));
        }
        out
    }
    /// Before step `k` (effort onsets so far `onsets`, this step's included):
    /// the parameters to apply now, if anything changed.
    pub fn due(&mut self, k: u64, onsets: u64, ts: f64) -> Option<&Params> {
        let mut changed = false;
        if let Some((i, k0, from)) = &self.ramp {
            let e = &self.scenario.events[*i];
            let f = ((k - k0) as f64 / e.ramp as f64).min(1.0);
            interpolate(&mut self.params, from, &e.reals, f);
            changed = true;
            if f >= 1.0 {
                self.ramp = None;
            }
        }
        while let Some(e) = self.scenario.events.get(self.next) {
            let fire_time = match e.when {
                When::Step(s) => k >= s,
                When::Breath(b) => onsets >= b,
            };
            if !fire_time {
                break;
            }
            if e.next_breath {
                match self.waiting {
                    None => {
                        self.waiting = Some(onsets);
                        break;
                    }
                    Some(o) if onsets == o => break,
                    Some(_) => self.waiting = None,
                }
            }
            let from = self.params.clone();
            for (idx, text) in &e.others {
                let v = &variables::VARIABLES[*idx];
                let _ = crate::config::set_override(&mut self.params, &format!("{}={text}", v.name));
            }
            let mut what: Vec<String> = e.others.iter().map(|(i, t)| format!("{} = {t}", variables::VARIABLES[*i].name)).collect();
            what.extend(e.reals.iter().map(|(i, x)| format!("{} = {}", variables::VARIABLES[*i].name, crate::units::fmt_edge(*x))));
            if e.ramp > 0 {
                self.ramp = Some((self.next, k, from));
                what.push(format!("ramp {} s", crate::units::fmt_edge(e.ramp as f64 * ts)));
            } else {
                interpolate(&mut self.params, &from, &e.reals, 1.0);
            }
            self.log.push((k as f64 * ts, what.join(", ")));
            self.next += 1;
            changed = true;
        }
        changed.then_some(&self.params)
    }
}
