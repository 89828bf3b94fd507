//! TestLung: the mechatronic test lung as an FMI model, over the core's
//! [`ClosedLoop`] and its variable table [`testlung::variables::VARIABLES`].
//!
//! Airway pressure `p_aw` (hPa) in from a ventilator model, the flow (L/s),
//! volume (L) and plate height (mm) of the simulated test lung out, with the
//! core's closed loop (lung-model reference → H∞ controller → virtual rig)
//! inside.
//!
//! **Variables.** The FMU's table is the core's table without the
//! configuration-only entries, in the same order, with the same value
//! references; each entry's `key` is its position in the core table, whose
//! accessors read and write [`Params`] and [`Sample`] in SI and convert to
//! the clinical unit at the edge.
//!
//! **Parameters.** Values are stored in a staged [`Params`]. The closed
//! loop (rig, reference, synthesized controller) is built from the staged
//! parameters when first needed in initialization mode and rebuilt at
//! `fmi2ExitInitializationMode` if any fixed parameter changed since.
//! Tunable parameters (lung mechanics and effort, `reference.h_ref`) are
//! applied to the running loop immediately through
//! [`ClosedLoop::retune_lung`] / [`ClosedLoop::set_h_ref`]: the next control
//! step uses them; the lung's volume and the breathing phase are kept. A
//! value the running loop refuses leaves the parameters as they were.
//!
//! **Outputs** are those of the tick in progress: `ClosedLoop::evaluate` of
//! the input as set, cached until the next set or step. With a
//! communication step equal to Ts the FMU computes exactly the steps of
//! `testlung simulate`, bit for bit.

use std::path::Path;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use testlung::closed_loop::{ClosedLoop, Sample};
use testlung::params::Params;
use testlung::units;
use testlung::ventilation::SegmentOn;
use testlung::variables::{self as core, Scope, VARIABLES};

use crate::fmi2::{
    Access, Cache, Causality, DefaultExperiment, Env, Interface, Model, ModelError, ModelInfo, Variability, Variable,
};

/// Outputs that depend on the input `p_aw` at the same instant (direct
/// feed-through). The measured flow, height and volume do not: they are the
/// rig's state. The reference flow does (the lung model is driven by the
/// measured airway pressure), and through it the duty; the measured
/// pressures are `p_aw` plus noise.
pub const DIRECT_FEEDTHROUGH: &[&str] =
    &["flow_ref", "u", "u_demand", "saturated", "p_aw_meas", "p_bel", "lung_flow_1", "lung_flow_2", "tracking_ok"];

/// Inputs no output depends on at the same instant: the ventilator's phase
/// is declared to the on-line analysis for the next step.
pub const DELAYED_INPUTS: &[&str] = &["ventilator_phase"];

/// The test lung: staged parameters, the closed loop once built, the input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestLung {
    params: Params,
    /// Whether `params` changed since the loop was built.
    dirty: bool,
    lp: Option<ClosedLoop>,
    /// Input p_aw as set by the master, Pa.
    p_aw: f64,
    /// After fmi2ExitInitializationMode (tunable changes go to the running loop).
    running: bool,
    /// The sample of the tick in progress.
    sample: Cache<Sample>,
    /// While running: the last consistent parameter set (what the loop
    /// uses), and whether tunable patient parameters were set since the
    /// last step (checked together at the next fmi2DoStep).
    applied: Params,
    pending: bool,
    /// Before the run: every set in order, so that the group keys
    /// (`rig.size`, `patient`) act the same whatever their place (the
    /// parameters are rebuilt as defaults → rig size → preset → the other
    /// sets in their order).
    explicit: Vec<(usize, SetValue)>,
    /// Rig events since the last fmi2DoStep returned (bits: end stop,
    /// saturation, tracking), and the breath (onset count) / tick of the
    /// last warning, for the rate limit of one warning per breath.
    events: u8,
    warned: Option<(u64, u64)>,
    /// Effort onsets as of the last tick stepped (for that rate limit,
    /// without evaluating the loop again after each step).
    #[serde(default)]
    onsets: u64,
    /// Entries of the scenario's log already reported (each fired event is
    /// logged once, a refused one as a warning).
    #[serde(default)]
    scenario_seen: usize,
    /// The final breath the `breath_*` outputs show: one on per
    /// communication step while later ones are final, so that breaths final
    /// at the same step (a triggered breath waits for its effort's nadir)
    /// are each readable ([`testlung::ventilation::BreathMonitor::next_shown`]).
    #[serde(default)]
    breath_shown: u64,
    /// Tidal-volume cycles scored as of the last tick stepped, and the
    /// error of the last missed one (fraction), for the warning.
    #[serde(default)]
    volume_seen: u64,
    #[serde(default)]
    volume_missed_error: f64,
    /// The input `ventilator_phase` (true: inspiration) once the master set
    /// it; `None` before (what `monitor.breath_segment = "phase"` refuses).
    #[serde(default)]
    vent_phase: Option<bool>,
}

/// A parameter value as set by the master (replayed on a group-key set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum SetValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    Str(String),
}

impl SetValue {
    fn apply(&self, v: &core::Variable, p: &mut Params) -> Result<(), String> {
        match self {
            SetValue::Real(x) => v.set_real(p, *x),
            SetValue::Integer(x) => v.set_integer(p, *x),
            SetValue::Boolean(x) => v.set_boolean(p, *x),
            SetValue::Str(x) => v.set_string(p, x),
        }
        .map_err(|e| e.to_string())
    }
}

const EV_STOP: u8 = 1;
const EV_SATURATED: u8 = 2;
const EV_TRACKING: u8 = 4;
const EV_VOLUME: u8 = 8;

/// Keys that rewrite a group of others, in the order they are applied.
const GROUP_KEYS: [&str; 2] = ["rig.size", "patient"];

fn entry(k: usize) -> &'static core::Variable {
    &VARIABLES[k]
}

fn wrong_kind(k: usize) -> ModelError {
    ModelError::Failed(format!("`{}` has no accessor of this type", entry(k).name))
}

// ── accessors (key = position in the core table) ─────────────────────────

fn get_param(m: &TestLung, k: usize) -> Result<f64, ModelError> {
    entry(k).get_real(&m.params).ok_or_else(|| wrong_kind(k))
}
fn set_param(m: &mut TestLung, k: usize, x: f64) -> Result<(), ModelError> {
    m.set_with(k, SetValue::Real(x))
}
fn get_input(m: &TestLung, k: usize) -> Result<f64, ModelError> {
    Ok(entry(k).to_edge(m.p_aw))
}
fn set_input(m: &mut TestLung, k: usize, x: f64) -> Result<(), ModelError> {
    m.p_aw = entry(k).to_si(x);
    m.sample.clear();
    Ok(())
}
/// `ventilator_phase` (the layer has checked the range 0 … 1). No output of
/// the current tick depends on it (it is declared before the next step), so
/// the cached sample stays.
fn get_input_int(m: &TestLung, k: usize) -> Result<i32, ModelError> {
    match entry(k).access {
        core::Access::InputInt { start } => Ok(m.vent_phase.map_or(start as i32, i32::from)),
        _ => Err(wrong_kind(k)),
    }
}
fn set_input_int(m: &mut TestLung, _k: usize, x: i32) -> Result<(), ModelError> {
    m.vent_phase = Some(x == 1);
    Ok(())
}
#[inline]
fn get_output(m: &TestLung, k: usize) -> Result<f64, ModelError> {
    let v = entry(k);
    match (v.access, m.sample.get()) {
        (core::Access::Output { get, .. }, Some(s)) => Ok(v.to_edge(get(s))),
        (core::Access::Output { .. }, None) => Err(ModelError::Failed("no sample".into())),
        _ => Err(wrong_kind(k)),
    }
}
fn get_output_bool(m: &TestLung, k: usize) -> Result<bool, ModelError> {
    match (entry(k).access, m.sample.get()) {
        (core::Access::OutputBool { get, .. }, Some(s)) => Ok(get(s)),
        (core::Access::OutputBool { .. }, None) => Err(ModelError::Failed("no sample".into())),
        _ => Err(wrong_kind(k)),
    }
}
fn get_integer(m: &TestLung, k: usize) -> Result<i32, ModelError> {
    match (entry(k).access, m.sample.get()) {
        (core::Access::Integer { get, .. }, _) => Ok(get(&m.params).clamp(i32::MIN as i64, i32::MAX as i64) as i32),
        (core::Access::OutputInt { get, .. }, Some(s)) => Ok(get(s).clamp(i32::MIN as i64, i32::MAX as i64) as i32),
        (core::Access::OutputInt { .. }, None) => Err(ModelError::Failed("no sample".into())),
        _ => Err(wrong_kind(k)),
    }
}
fn set_integer(m: &mut TestLung, k: usize, x: i32) -> Result<(), ModelError> {
    m.set_with(k, SetValue::Integer(x as i64))
}
fn get_boolean(m: &TestLung, k: usize) -> Result<bool, ModelError> {
    match entry(k).access {
        core::Access::Boolean { get, .. } => Ok(get(&m.params)),
        _ => Err(wrong_kind(k)),
    }
}
fn set_boolean(m: &mut TestLung, k: usize, x: bool) -> Result<(), ModelError> {
    m.set_with(k, SetValue::Boolean(x))
}
fn get_string(m: &TestLung, k: usize) -> Result<String, ModelError> {
    match entry(k).access {
        core::Access::String { get, .. } => Ok(get(&m.params)),
        _ => Err(wrong_kind(k)),
    }
}
fn set_string(m: &mut TestLung, k: usize, x: &str) -> Result<(), ModelError> {
    m.set_with(k, SetValue::Str(x.to_string()))
}

/// The FMU's variable table: the core table without the configuration-only entries.
pub fn variables() -> Vec<Variable<TestLung>> {
    VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.scope != Scope::ConfigOnly)
        .map(|(k, v)| {
            let causality = match v.causality {
                core::Causality::Parameter => Causality::Parameter,
                core::Causality::Input => Causality::Input,
                core::Causality::Output => Causality::Output,
            };
            let variability = match v.variability {
                core::Variability::Fixed => Variability::Fixed,
                core::Variability::Tunable => Variability::Tunable,
                core::Variability::Continuous => Variability::Continuous,
                core::Variability::Discrete => Variability::Discrete,
            };
            let access = match v.access {
                core::Access::Real { .. } => Access::Real { get: get_param, set: Some(set_param) },
                core::Access::Input { .. } => Access::Real { get: get_input, set: Some(set_input) },
                core::Access::InputInt { .. } => Access::Integer { get: get_input_int, set: Some(set_input_int) },
                core::Access::Output { .. } => Access::Real { get: get_output, set: None },
                core::Access::OutputBool { .. } => Access::Boolean { get: get_output_bool, set: None },
                core::Access::Integer { .. } => Access::Integer { get: get_integer, set: Some(set_integer) },
                core::Access::OutputInt { .. } => Access::Integer { get: get_integer, set: None },
                core::Access::Boolean { .. } => Access::Boolean { get: get_boolean, set: Some(set_boolean) },
                core::Access::String { .. } => Access::String { get: get_string, set: Some(set_string) },
            };
            Variable {
                name: v.name,
                vr: v.vr,
                description: v.description,
                causality,
                variability,
                unit: v.unit,
                min: v.min,
                max: v.max,
                feedthrough: DIRECT_FEEDTHROUGH.contains(&v.name),
                delayed: DELAYED_INPUTS.contains(&v.name),
                key: k,
                access,
            }
        })
        .collect()
}

impl TestLung {
    /// Set a parameter through the core entry `k` (range-checked). Before
    /// the run it is staged (a group key rebuilds the staged set, see
    /// [`TestLung::explicit`]); while running, `reference.h_ref` applies at
    /// once and the patient's tunable keys are checked together at the next
    /// fmi2DoStep ([`Model::before_step`]), so a master may set them in any order.
    fn set_with(&mut self, k: usize, x: SetValue) -> Result<(), ModelError> {
        let v = entry(k);
        let old = self.params.clone();
        x.apply(v, &mut self.params).map_err(ModelError::Invalid)?;
        self.sample.clear();
        if !(self.running && self.lp.is_some()) {
            self.dirty = true;
            self.explicit.retain(|(j, _)| *j != k);
            self.explicit.push((k, x));
            if GROUP_KEYS.contains(&v.name) {
                self.params = self.rebuild().map_err(|e| {
                    self.params = old.clone();
                    ModelError::Invalid(e)
                })?;
            }
            return Ok(());
        }
        if v.variability != core::Variability::Tunable {
            self.params = old;
            return Err(ModelError::Rejected(format!("{} is a fixed parameter: set it before fmi2ExitInitializationMode", v.name)));
        }
        if v.name == "reference.h_ref" {
            let h = self.params.reference.h_schedule.first().map(|x| x.1);
            if let (Some(lp), Some(h)) = (self.lp.as_mut(), h) {
                if let Err(e) = lp.set_h_ref(h) {
                    self.params = old;
                    return Err(ModelError::Rejected(e.to_string()));
                }
            }
            self.applied.reference = self.params.reference.clone();
        } else {
            self.pending = true;
        }
        Ok(())
    }

    /// The staged parameters from the defaults, the group keys and every
    /// other set in its order.
    fn rebuild(&self) -> Result<Params, String> {
        let mut p = Params::default();
        for g in GROUP_KEYS {
            for (k, x) in self.explicit.iter().filter(|(k, _)| entry(*k).name == g) {
                x.apply(entry(*k), &mut p)?;
            }
        }
        for (k, x) in self.explicit.iter().filter(|(k, _)| !GROUP_KEYS.contains(&entry(*k).name)) {
            x.apply(entry(*k), &mut p)?;
        }
        Ok(p)
    }

    /// The staged parameters with the replay and scenario files resolved
    /// against the resources directory.
    fn resolved(&self, env: &Env) -> Params {
        let mut p = self.params.clone();
        for f in [&mut p.reference.replay_file, &mut p.scenario] {
            if !f.is_empty() && Path::new(f.as_str()).is_relative() {
                if let Some(res) = env.resources {
                    *f = res.join(f.as_str()).to_string_lossy().into_owned();
                }
            }
        }
        p
    }

    /// The patient keys the master set before the run that have no effect
    /// on it given the other keys ([`testlung::patient::unused`]; a key a
    /// scenario event later puts to use is kept), as warning texts. A key
    /// set to the value it has anyway (its start value, or the preset's) is
    /// not listed: a master may set every start value. `simulate` refuses
    /// such keys; the FMU cannot tell a master's restatement from a request
    /// and warns (docs/patients.md §11).
    fn unused_warnings(&self, env: &Env) -> Vec<String> {
        let p = self.resolved(env);
        let mut states = vec![p.clone()];
        if !p.scenario.is_empty() {
            states.extend(testlung::scenario::planned_states(Path::new(&p.scenario), &p));
        }
        let mut base = Params::default();
        for g in GROUP_KEYS {
            for (k, x) in self.explicit.iter().filter(|(k, _)| entry(*k).name == g) {
                let _ = x.apply(entry(*k), &mut base);
            }
        }
        let set = |name: &str| self.explicit.iter().any(|(k, _)| entry(*k).name == name);
        let origin = |cause: &str| -> String {
            if set(cause) {
                "set by the master".into()
            } else if set("patient") && testlung::config::preset_sets(cause) {
                format!("from patient = \"{}\"", self.params.patient.preset)
            } else {
                "the start value".into()
            }
        };
        testlung::patient::unused::unused_throughout(&states)
            .iter()
            .filter_map(|u| {
                let v = core::by_name(u.key)?;
                (set(u.key) && differs(v, &self.params, &base)).then(|| {
                    format!(
                        "fmi2ExitInitializationMode: {} = {} has no effect on this run and is not used: {}",
                        u.key,
                        show(v, &self.params),
                        u.reason(&self.params, &origin)
                    )
                })
            })
            .collect()
    }

    /// Resolve the replay file against the resources directory and build
    /// the closed loop if the parameters changed.
    fn ensure_loop(&mut self, env: &mut Env) -> Result<(), ModelError> {
        if !self.dirty && self.lp.is_some() {
            return Ok(());
        }
        let p = self.resolved(env);
        // the phase rule segments on the input `ventilator_phase`, declared before every step
        let lp = if p.monitor.breath_segment == SegmentOn::Phase { ClosedLoop::from_params_declared(&p) } else { ClosedLoop::from_params(&p) }
            .map_err(|e| ModelError::Failed(e.to_string()))?;
        env.event(format!("closed loop built ({} controller)", p.control.kind.name()));
        self.lp = Some(lp);
        self.breath_shown = 0;
        self.volume_seen = 0;
        self.scenario_seen = 0;
        self.applied = self.params.clone();
        self.pending = false;
        self.dirty = false;
        self.sample.clear();
        Ok(())
    }

    /// The closed loop, once built.
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        self.lp.as_ref()
    }
}

/// Tick `k` as a time in s.
fn fmt_t(k: u64, ts: f64) -> String {
    units::fmt_edge(k as f64 * ts)
}

/// Whether entry `v` has different values in `a` and `b`.
fn differs(v: &core::Variable, a: &Params, b: &Params) -> bool {
    show(v, a) != show(v, b)
}

/// The value of parameter entry `v` in `p` at the edge, as text.
fn show(v: &core::Variable, p: &Params) -> String {
    match v.access {
        core::Access::Real { get, .. } => units::fmt_edge(v.to_edge(get(p))),
        core::Access::Integer { get, .. } => get(p).to_string(),
        core::Access::Boolean { get, .. } => get(p).to_string(),
        core::Access::String { get, .. } => get(p),
        _ => String::new(),
    }
}

const DESCRIPTION: &str = "Mechatronic test lung with spontaneous breathing (bellow + voice coil actuator, H-infinity loop-shaping flow control) after Lohse et al., Robust Flow Control in a Mechatronic Test Lung with Spontaneous Breathing; equation numbers in the variable descriptions are that paper's: airway pressure in, test-lung flow out";

const RESOURCES_README: &str = "TestLung FMU resources.\n\
A recorded flow for replay (CSV: time in s, flow in L/s or L/min) may be placed here and selected with\n\
reference.source = \"replay\" and reference.replay_file = \"<file name>\" (relative paths are resolved here).\n";

fn doc_body() -> String {
    let mut h = String::new();
    h += "<p>A simulated patient for ventilator models: the airway pressure <code>p_aw</code> (hPa) from the ventilator \
goes in; the flow, volume and plate height of a mechatronic test lung (bellow moved by a voice coil actuator, \
flow-controlled by an H∞ loop-shaping controller to follow a one-compartment lung model with spontaneous breathing, \
after Lohse et al.) come out. The virtual rig includes gravity, Coulomb friction, end stops, PWM saturation, \
an actuator delay and seeded sensor noise.</p>\n";
    h += "<h2>Conventions</h2><ul>\n\
<li>Units at the interface are clinical: hPa, L/s, L, mm, % of PWM duty; every unit is declared in \
<code>UnitDefinitions</code> with its SI factor, so unit-aware tools convert automatically.</li>\n\
<li>Positive flow is <em>into</em> the test lung (inspiration). The plate height <code>h</code> is measured from the lower end stop; \
volume = A·h grows with h; a positive duty <code>u</code> and a positive pressure push h up.</li>\n\
<li><b>Time.</b> The controller samples on its own grid t<sub>k</sub> = t<sub>start</sub> + k·Ts (<code>sim.ts</code>, default 1 ms) \
whatever the communication step; any positive step is accepted. The FMU's time is exactly the master's \
(t + h at the end of each <code>fmi2DoStep</code>); the number of control steps done is recomputed from that absolute time, \
so nothing drifts. With g(τ) the grid index nearest to τ, <code>fmi2DoStep(t, h)</code> executes the ticks g(t) ≤ k &lt; g(t+h), \
each with the input set for that communication interval (so each tick samples <code>p_aw</code> within ±Ts/2 of its start). \
Between ticks the outputs are sample-and-hold: at a communication point τ they are those of tick g(τ), the grid point nearest to τ. \
Rounding to the nearest tick makes the FMU immune to a master's accumulated rounding of its time.</li>\n\
<li><b>Input.</b> With a communication step equal to Ts the outputs equal <code>testlung simulate</code> bit for bit.</li>\n";
    h += &format!(
        "<li><b>Feed-through.</b> Outputs with direct feed-through from <code>p_aw</code>: {}. The measured flow, height and volume \
have none (they are the rig's state), so coupling with a ventilator forms no algebraic loop.</li>\n",
        DIRECT_FEEDTHROUGH.iter().map(|n| format!("<code>{n}</code>")).collect::<Vec<_>>().join(", ")
    );
    h += "<li><b>Per-breath outputs.</b> <code>breath_count</code>, <code>breath_vt_insp</code>, <code>breath_vt_exp</code>, \
<code>breath_pip</code>, <code>breath_peep</code>, <code>breath_t_i</code>, <code>breath_trigger_delay</code>, \
<code>breath_cycling_delay</code>, <code>breath_asynchrony</code> (bit set: 1 double trigger, 2 auto-trigger, 4 premature \
cycling, 8 delayed cycling, 16 reverse trigger), <code>breath_asynchrony_index</code> and <code>breath_triggered</code> are the \
on-line breath analysis of the FMU's own p_aw, flow, volume and p_mus (segmentation <code>monitor.breath_segment</code>; \
with <code>\"phase\"</code> on the Integer input <code>ventilator_phase</code>, the coupled ventilator's phase, 1 inspiration, \
which must then be set before every fmi2DoStep): the \
values of the last breath made final, updated when the next breath starts (a triggered breath also waits for its effort's \
p_mus nadir; breaths made final at the same step, e.g. a double-triggering ventilator's, are shown one per communication \
step, so <code>breath_count</code> rises by one at a time and none is skipped); 0 where not computable. They equal that \
breath's row of <code>testlung analyze</code> on the same trace (docs/ventilation.md).</li>\n";
    h += "<li><b>Parameters.</b> <em>Fixed</em> parameters (design model, rig, controller, reference, Ts) are set before \
<code>fmi2ExitInitializationMode</code>, where the closed loop is rebuilt and the H∞ controller re-synthesized. \
<em>Tunable</em> parameters (lung mechanics and effort) may change during the run; the next control step uses them \
(set together, checked together at the next <code>fmi2DoStep</code>; an effort change applies from the next breath start, or \
from the breath starting at that step). A <code>scenario</code> file's events are logged (logEvents) as they fire. \
Setting a fixed parameter after initialization returns fmi2Error with a message naming it. \
A patient key set to a value that cannot act given the other keys (e.g. <code>lung.compliance</code> under \
<code>lung.compliance_model = \"sigmoid\"</code>, <code>lung.resistance_2</code> with one compartment) is kept but unused: \
<code>fmi2ExitInitializationMode</code> logs a warning (logStatusWarning) naming it, the key that makes it so and what to set \
instead, for keys set to another value than their start or preset value; set during the run, <code>fmi2DoStep</code> warns \
and returns fmi2Warning; a scenario event setting one is refused (docs/patients.md §11). \
<code>reference.replay_file</code> may be absolute or relative to the FMU's <code>resources/</code>.</li>\n\
<li>FMU states can be stored, restored and serialized (e.g. for rollback); a serialized state is checked \
(marker, interface GUID, length, checksum) before it is used.</li>\n</ul>\n";
    h += "<h2>Example (fmpy)</h2><pre>\nfrom fmpy import simulate_fmu\n\
res = simulate_fmu('TestLung.fmu', stop_time=30, output_interval=1e-3,\n\
                   start_values={'lung.compliance': 0.02, 'p_aw': 5})\n\
import matplotlib.pyplot as plt\n\
plt.plot(res['time'], res['flow']); plt.show()\n</pre>\n";
    h
}

impl TestLung {
    /// One `logStatusWarning` per breath at most: at the first step of a
    /// breath, what the rig could not do in the breath before (touched an
    /// end stop, saturated, lost tracking); without breaths every 5 s.
    fn follow_warning(&mut self, env: &mut Env) -> bool {
        let Some(lp) = self.lp.as_ref() else { return false };
        let breath = self.onsets;
        let k = lp.step_index();
        let (b0, k0) = *self.warned.get_or_insert((breath, k));
        let gap = (5.0 / lp.ts()).round() as u64;
        if breath == b0 && !(breath == 0 && k >= k0 + gap) {
            return false;
        }
        self.warned = Some((breath, k));
        let ev = std::mem::take(&mut self.events);
        if ev == 0 {
            return false;
        }
        let mut what = Vec::new();
        if ev & EV_STOP != 0 {
            what.push("the plate touched an end stop".to_string());
        }
        if ev & EV_SATURATED != 0 {
            what.push("the duty saturated".to_string());
        }
        if ev & EV_TRACKING != 0 {
            what.push("the flow left the reference (tracking_ok false)".to_string());
        }
        if ev & EV_VOLUME != 0 {
            what.push(format!(
                "a cycle's tidal volume was missed by {:+.1} % (rig_volume_ok false; tolerance monitor.volume_error = {} %)",
                100.0 * self.volume_missed_error,
                units::fmt_edge(100.0 * self.params.monitor.volume_error)
            ));
        }
        let span = if breath == b0 { format!("{} … {} s", fmt_t(k0, lp.ts()), fmt_t(k, lp.ts())) } else { format!("breath {b0}") };
        env.warning(format!(
            "{span}: the test lung could not follow the patient: {} (rig {}: {} L usable; see rig.size, and when a ventilator is coupled reference.p_aw_max with reference.placement = auto: docs/patients.md §12)",
            what.join(", "),
            self.params.rig_size.name(),
            units::fmt_edge(units::to_litre(self.params.rig.plant.area * (self.params.rig.h_max_safe() - self.params.rig.h_min_safe())))
        ));
        true
    }

    /// The scenario's events since the last step: a fired one is logged
    /// (category `logEvents`), one the running loop refused
    /// ([`testlung::scenario::REFUSED`]) as a warning; returns whether one was.
    fn report_scenario(&mut self, env: &mut Env) -> bool {
        let Some(log) = self.lp.as_ref().and_then(|l| l.control().scenario()).map(|s| &s.log) else { return false };
        let mut warned = false;
        for (t, what) in log.iter().skip(self.scenario_seen) {
            let msg = testlung::scenario::entry_text(*t, what);
            if what.starts_with(testlung::scenario::REFUSED) {
                env.warning(msg);
                warned = true;
            } else {
                env.event(msg);
            }
        }
        self.scenario_seen = log.len();
        warned
    }
}

impl Model for TestLung {
    const IDENTIFIER: &'static str = "TestLung";

    fn info() -> ModelInfo {
        let p = Params::default();
        ModelInfo {
            description: DESCRIPTION,
            log_events: "Initialization, re-synthesis, parameter changes during the run",
            default_experiment: DefaultExperiment { start: 0.0, stop: p.sim.duration, step: p.sim.ts },
            doc_title: "TestLung — FMI 2.0 Co-Simulation FMU of a mechatronic test lung",
            doc_body: doc_body(),
            resources_readme: RESOURCES_README,
        }
    }

    #[inline]
    fn interface() -> &'static Interface<Self> {
        static I: OnceLock<Interface<TestLung>> = OnceLock::new();
        I.get_or_init(|| Interface::new(variables()))
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, ModelError> {
        let params = Params::default();
        let p_aw = params.sim.p_aw;
        Ok(TestLung {
            applied: params.clone(),
            params,
            dirty: true,
            lp: None,
            p_aw,
            running: false,
            sample: Cache::empty(),
            pending: false,
            explicit: Vec::new(),
            events: 0,
            warned: None,
            onsets: 0,
            scenario_seen: 0,
            breath_shown: 0,
            volume_seen: 0,
            volume_missed_error: 0.0,
            vent_phase: None,
        })
    }

    #[inline]
    fn ts(&self) -> f64 {
        self.params.sim.ts
    }

    #[inline]
    fn ticks(&self) -> u64 {
        self.lp.as_ref().map(|l| l.step_index()).unwrap_or(0)
    }

    #[inline]
    fn step_to(&mut self, k_end: u64) -> Result<(), ModelError> {
        let p_now = self.p_aw;
        let Some(lp) = self.lp.as_mut() else {
            return Err(ModelError::Failed("the closed loop was not built".into()));
        };
        let mut k = lp.step_index();
        let mut finite = true;
        let mut ev = 0u8;
        if let Some(insp) = self.vent_phase {
            // held over the communication step; the other rules ignore it
            lp.declare_ventilator_phase(insp);
        }
        while k < k_end {
            let s = lp.step(p_now);
            finite &= s.meas.h_m.is_finite() & s.meas.flow_m3ps.is_finite() & s.u.is_finite();
            ev |= (s.on_stop as u8 * EV_STOP) | (s.saturated as u8 * EV_SATURATED) | (!s.tracking_ok as u8 * EV_TRACKING);
            if s.volume_cycles != self.volume_seen {
                self.volume_seen = s.volume_cycles;
                if !s.volume_ok {
                    ev |= EV_VOLUME;
                    self.volume_missed_error = s.volume_error;
                }
            }
            self.onsets = s.lung.onset_count;
            k += 1;
        }
        self.events |= ev;
        self.breath_shown = lp.breath_monitor().next_shown(self.breath_shown);
        self.sample.clear();
        if finite {
            Ok(())
        } else {
            Err(ModelError::NonFinite)
        }
    }

    #[inline]
    fn update(&mut self, env: &mut Env) -> Result<(), ModelError> {
        if self.sample.is_set() {
            return Ok(());
        }
        if self.dirty || self.lp.is_none() {
            self.ensure_loop(env)?;
        }
        if let Some(lp) = &self.lp {
            let mut s = lp.evaluate(self.p_aw);
            s.breath = lp.breath_monitor().get(self.breath_shown).unwrap_or(s.breath);
            self.sample.set(s);
        }
        Ok(())
    }

    /// The patient keys set since the last step, as one consistent set: the
    /// running loop takes them, or (inconsistent, e.g. T_i + T_e > 1/f) the
    /// whole batch is discarded, the last consistent set stays, a warning
    /// names every key involved and the step goes on (fmi2Warning).
    fn before_step(&mut self, env: &mut Env) -> Result<bool, ModelError> {
        if self.vent_phase.is_none() && self.params.monitor.breath_segment == SegmentOn::Phase {
            return Err(ModelError::Failed(
                "monitor.breath_segment = \"phase\" segments breaths on the input ventilator_phase, which was never set: \
connect the ventilator's phase output to it (Ventilator.fmu: phase; 1 inspiration, 0 expiration) and set it before every \
fmi2DoStep, or choose monitor.breath_segment = \"flow\" or \"pressure\""
                    .into(),
            ));
        }
        if !self.pending {
            return Ok(false);
        }
        self.pending = false;
        self.sample.clear();
        let Some(lp) = self.lp.as_mut() else { return Ok(false) };
        match lp.retune_patient(&self.params) {
            Ok(()) => {
                let changed: Vec<&str> = core::VARIABLES
                    .iter()
                    .filter(|v| v.variability == core::Variability::Tunable && differs(v, &self.applied, &self.params))
                    .map(|v| v.name)
                    .collect();
                env.event(format!("applied {}", changed.join(", ")));
                // a changed key the patient does not use now (the linear C of a sigmoid lung, …): said, not silent
                let unused: Vec<String> = testlung::patient::unused::unused_keys(&self.params)
                    .iter()
                    .filter(|u| changed.contains(&u.key))
                    .map(|u| u.message(&self.params, &|_| "its current value".into()))
                    .collect();
                for w in &unused {
                    env.warning(format!("fmi2DoStep: {w} (the value is kept; it has no effect now)"));
                }
                self.applied = self.params.clone();
                Ok(!unused.is_empty())
            }
            Err(e) => {
                let keys: Vec<String> = core::VARIABLES
                    .iter()
                    .filter(|v| differs(v, &self.applied, &self.params))
                    .map(|v| format!("{} = {}", v.name, show(v, &self.params)))
                    .collect();
                env.warning(format!(
                    "fmi2DoStep: the parameters set since the last step ({}) were discarded, the last consistent set stays in use: {e}",
                    keys.join(", ")
                ));
                self.params = self.applied.clone();
                Ok(true)
            }
        }
    }

    /// After each step: the scenario's events ([`TestLung::report_scenario`])
    /// and the rig's limits ([`TestLung::follow_warning`]).
    fn after_step(&mut self, env: &mut Env) -> bool {
        let refused = self.report_scenario(env);
        self.follow_warning(env) | refused
    }

    fn exit_initialization(&mut self, env: &mut Env) -> Result<(), ModelError> {
        self.ensure_loop(env)?;
        for w in self.unused_warnings(env) {
            env.warning(w);
        }
        self.running = true;
        Ok(())
    }

    /// A restored state is checked like start values: every entry of the
    /// core table in range (the configuration-only ones too, which the
    /// layer's table does not hold), after initialization the cross-checks
    /// of the lung and the effort, a finite input, and a loop (if built) with the state's step
    /// whose next sample is finite.
    fn check_state(&self) -> Result<(), ModelError> {
        let bad = |e: String| ModelError::Failed(e);
        testlung::config::check_params(&self.params, &[]).map_err(|e| bad(e.to_string()))?;
        if self.running {
            // the cross-checks ExitInitializationMode applied (mid-initialization they may not hold yet)
            testlung::lung::validate_lung(&self.params.lung).map_err(|e| bad(e.to_string()))?;
            testlung::lung::validate_effort(&self.params.effort, self.params.sim.ts).map_err(|e| bad(e.to_string()))?;
        }
        if !self.p_aw.is_finite() {
            return Err(bad(format!("p_aw = {} Pa is not finite", self.p_aw)));
        }
        match &self.lp {
            Some(lp) if (lp.ts() - self.params.sim.ts).abs() > 0.0 => Err(bad("loop step differs from sim.ts".into())),
            Some(lp) => {
                let s = lp.evaluate(self.p_aw);
                if [s.meas.h_m, s.meas.flow_m3ps, s.u, s.flow_ref, s.h].iter().all(|v| v.is_finite()) {
                    Ok(())
                } else {
                    Err(bad("the closed loop's state is not finite".into()))
                }
            }
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::description::{guid, guid_hash, model_description};
    use crate::fmi2::types::Status;
    use crate::fmi2::Instance;
    use testlung::units;

    type I = Instance<TestLung>;

    fn vr(name: &str) -> u32 {
        core::by_name(name).map(|v| v.vr).unwrap_or(u32::MAX)
    }

    fn running() -> I {
        let mut i = I::new("t", true, None).unwrap();
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        i
    }

    #[test]
    fn table_is_sound() {
        TestLung::interface().check().unwrap();
        let n = VARIABLES.iter().filter(|v| v.scope != Scope::ConfigOnly).count();
        assert_eq!(TestLung::interface().variables().len(), n);
    }

    #[test]
    fn guid_is_stable_and_well_formed() {
        let g = guid::<TestLung>();
        assert_eq!(g.len(), 38, "{g}");
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert_eq!(g, guid::<TestLung>());
        assert_ne!(guid_hash::<TestLung>(), 0);
        assert!(model_description::<TestLung>().contains(g));
    }

    /// The declared feed-through is what the closed loop does: perturbing
    /// p_aw changes exactly the outputs listed (default parameters).
    #[test]
    fn declared_feedthrough_is_honest() {
        let lp = ClosedLoop::from_params(&Params::default()).expect("default loop");
        let (a, b) = (lp.evaluate(500.0), lp.evaluate(1500.0));
        for v in VARIABLES.iter().filter(|v| v.scope != Scope::ConfigOnly && v.causality == core::Causality::Output) {
            let changed = match v.access {
                core::Access::Output { get, .. } => get(&a) != get(&b),
                core::Access::OutputBool { get, .. } => get(&a) != get(&b),
                core::Access::OutputInt { get, .. } => get(&a) != get(&b),
                _ => false,
            };
            if !DIRECT_FEEDTHROUGH.contains(&v.name) {
                assert!(!changed, "{} depends on p_aw but is declared without feed-through", v.name);
            } else if !["saturated", "tracking_ok", "lung_flow_2"].contains(&v.name) {
                // (flags that need a large change, and compartment 2 which the default lung has not)
                assert!(changed, "{} is declared with feed-through but does not change with p_aw", v.name);
            }
        }
    }

    #[test]
    fn comm_step_equal_ts_matches_closed_loop_bit_for_bit() {
        let mut i = running();
        let p = Params::default();
        let mut lp = ClosedLoop::from_params(&p).unwrap();
        let (flow, h) = (vr("flow"), vr("h"));
        let mut out = [0.0; 2];
        for k in 0..2000 {
            assert_eq!(i.get::<f64>(&[flow, h], &mut out), Status::Ok);
            let s = lp.step(p.sim.p_aw);
            assert_eq!(out[0], core::by_name("flow").unwrap().output_real(&s).unwrap(), "k = {k}");
            assert_eq!(out[1], core::by_name("h").unwrap().output_real(&s).unwrap());
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        }
    }

    /// The per-breath outputs: at every communication point (step = Ts) they
    /// are the core loop's, bit for bit, and the breaths they report are the
    /// batch analysis of the loop's own samples (a square-wave airway
    /// pressure, 20/min, on the default patient breathing at 15/min: triggered,
    /// untriggered and asynchronous breaths).
    #[test]
    fn breath_outputs_are_the_analysis_of_the_own_trace() {
        use testlung::ventilation::{analyze, Thresholds};
        let mut i = running();
        let p = Params::default();
        let mut lp = ClosedLoop::from_params(&p).unwrap();
        let names = [
            "breath_vt_insp", "breath_vt_exp", "breath_pip", "breath_peep", "breath_t_i",
            "breath_trigger_delay", "breath_cycling_delay", "breath_asynchrony_index",
        ];
        let reals: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let ints = [vr("breath_count"), vr("breath_asynchrony")];
        let (mut out, mut iout, mut bout) = (vec![0.0; reals.len()], [0i32; 2], [false]);
        let (mut samples, mut reported) = (Vec::new(), Vec::new());
        let p_of = |k: u64| if k % 3000 < 1000 { 15.0 } else { 5.0 };
        for k in 0..30_000u64 {
            assert_eq!(i.set::<f64>(&[vr("p_aw")], &[p_of(k)]), Status::Ok);
            assert_eq!(i.get::<f64>(&reals, &mut out), Status::Ok);
            assert_eq!(i.get::<i32>(&ints, &mut iout), Status::Ok);
            assert_eq!(i.get::<bool>(&[vr("breath_triggered")], &mut bout), Status::Ok);
            let s = lp.step(units::HPA.to_si(p_of(k)));
            for (n, x) in names.iter().zip(&out) {
                assert_eq!(*x, core::by_name(n).unwrap().output_real(&s).unwrap(), "{n}, k = {k}");
            }
            assert_eq!((iout[0] as u64, iout[1] as u8, bout[0]), (s.breath.count, s.breath.code, s.breath.triggered));
            if reported.last().map_or(s.breath.count > 0, |b: &testlung::ventilation::BreathOutputs| b.count != s.breath.count) {
                reported.push(s.breath);
            }
            samples.push(lp.analysed(&s));
            // (a warning: the rig reaches its end stop on this patient at 15 hPa)
            assert!(matches!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok | Status::Warning));
        }
        assert!(!lp.breath_monitor().stopped());
        let batch = analyze(&samples, &Thresholds::default()).unwrap();
        assert!(reported.len() >= 8, "{} breaths", reported.len());
        assert_eq!(batch.summary.unresolved_cycling, 0);
        assert!(reported.iter().any(|b| b.code != 0) && reported.iter().any(|b| b.triggered));
        for (j, (o, b)) in reported.iter().zip(&batch.breaths).enumerate() {
            assert_eq!(o.count, j as u64 + 1);
            assert_eq!((o.vt_insp, o.vt_exp, o.pip, o.peep, o.t_i), (b.vt_insp, b.vt_exp, b.pip, b.peep, b.t_i), "breath {j}");
            assert_eq!(o.trigger_delay, b.trigger_delay_pressure.unwrap_or(0.0));
            assert_eq!(o.cycling_delay, b.cycling_delay.unwrap_or(0.0));
            assert_eq!((o.code, Some(o.triggered)), (b.asynchrony.0, b.triggered));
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
        assert_eq!(i.model().closed_loop().unwrap().step_index(), (t / 1e-3).round() as u64);
    }

    /// 24 h with a master that accumulates its time (`t += h`, the way that
    /// drifts most): the FMU's time is the master's bit for bit and its tick
    /// count is the grid index nearest to it, at every communication point.
    #[test]
    fn no_drift_over_24_hours() {
        let mut i = I::new("day", false, None).unwrap();
        let ts = core::by_name("sim.ts").map(|v| v.vr).unwrap();
        let kind = core::by_name("control.kind").map(|v| v.vr).unwrap();
        assert_eq!(i.set::<f64>(&[ts], &[0.01]), Status::Ok);
        assert_eq!(i.set::<String>(&[kind], &["ideal".to_string()]), Status::Ok);
        i.setup_experiment(0.0, None);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        let (mut t, h) = (0.0f64, 0.01f64);
        for _ in 0..8_640_000u32 {
            assert_eq!(i.do_step(t, h), Status::Ok);
            t += h;
            assert_eq!(i.time().to_bits(), t.to_bits());
            assert_eq!(i.model().closed_loop().unwrap().step_index(), (t / 0.01).round() as u64);
        }
        assert!((t - 86_400.0).abs() < 1e-4, "{t}");
    }

    /// At a 10 ms communication step with a pressure-support ventilator
    /// that double-triggers (several breaths final at the same step), the
    /// `breath_*` outputs show every breath in turn: `breath_count` rises by
    /// at most one per communication step through every value up to the
    /// breaths the loop has made final.
    #[test]
    fn every_breath_is_readable_at_a_10_ms_communication_step() {
        use testlung::ventilator::{VentParams, Ventilator};
        let mut i = I::new("t", true, None).unwrap();
        assert_eq!(i.set::<bool>(&[vr("reference.volume_check")], &[false]), Status::Ok);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        let h = 0.01;
        let mut vent = Ventilator::new(VentParams { ts: h, ..VentParams::default() }).unwrap();
        let (mut last, mut flow) = (0i32, [0.0f64]);
        let mut n = [0i32];
        for k in 0..3000u32 {
            assert_eq!(i.get::<f64>(&[vr("flow")], &mut flow), Status::Ok);
            let p = vent.step(units::LITRE.to_si(flow[0])).unwrap().p_aw;
            assert_eq!(i.set::<f64>(&[vr("p_aw")], &[units::HPA.from_si(p)]), Status::Ok);
            assert!(matches!(i.do_step(k as f64 * h, h), Status::Ok | Status::Warning));
            assert_eq!(i.get::<i32>(&[vr("breath_count")], &mut n), Status::Ok);
            assert!(n[0] == last || n[0] == last + 1, "breath_count {} after {last} at t = {} s", n[0], (k + 1) as f64 * h);
            last = n[0];
        }
        let done = i.model().closed_loop().unwrap().breath_monitor().outputs().count;
        assert!(done >= 20, "{done} breaths final");
        // the outputs may trail the last few final breaths by a step each, never more
        assert!(last as u64 + 3 >= done, "shown {last} of {done}");
    }

    /// A scenario's event is logged (logEvents) at the step it fires, once.
    #[test]
    fn scenario_events_are_logged_when_they_fire() {
        let dir = std::env::temp_dir().join(format!("testlung-fmu-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.toml");
        std::fs::write(&f, "[[event]]\nt = 0.5\nset = { \"effort.amplitude\" = 5.0 }\n").unwrap();
        let mut i = I::new("t", true, None).unwrap();
        assert_eq!(i.set::<String>(&[vr("scenario")], &[f.display().to_string()]), Status::Ok);
        assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        let mut fired = Vec::new();
        for k in 0..1000u32 {
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
            for m in i.take_messages() {
                if m.text.contains("scenario at") {
                    fired.push((k, m.category, m.text));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(fired.len(), 1, "{fired:?}");
        // the step from 0.5 s (k = 500) is the one the event is due at
        assert_eq!(fired[0].0, 500, "{fired:?}");
        assert_eq!(fired[0].1, "logEvents");
        assert!(fired[0].2.contains("scenario at 0.5 s: effort.amplitude = 5"), "{fired:?}");
    }

    /// The FMU cannot refuse a key without effect as `simulate` does (a
    /// master may set every start value): one set to another value than the
    /// one it has anyway is warned at ExitInitializationMode, naming its
    /// cause; set during the run, the step warns (fmi2Warning).
    #[test]
    fn a_key_without_effect_is_warned_not_silent() {
        let start = |sets: &[(&str, f64)]| {
            let mut i = I::new("t", true, None).unwrap();
            assert_eq!(i.set::<String>(&[vr("rig.size")], &["adult".to_string()]), Status::Ok);
            assert_eq!(i.set::<String>(&[vr("patient")], &["ards_severe".to_string()]), Status::Ok);
            for (k, x) in sets {
                assert_eq!(i.set::<f64>(&[vr(k)], &[*x]), Status::Ok, "{k}");
            }
            assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
            i.enter_initialization_mode();
            assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
            let w: Vec<String> = i.take_messages().into_iter().filter(|m| m.category == "logStatusWarning").map(|m| m.text).collect();
            (i, w)
        };
        let (_, w) = start(&[("lung.compliance", 0.1), ("effort.rise", 35.0)]);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("lung.compliance = 0.1 has no effect on this run and is not used: the compliance law of compartment 1 is the sigmoid"), "{w:?}");
        assert!(w[0].contains("(lung.compliance_model = \"sigmoid\", from patient = \"ards_severe\")") && w[0].contains("lung.sigmoid_a"), "{w:?}");
        assert!(w[1].contains("effort.rise = 35 has no effect") && w[1].contains("effort.shape = \"continuous\", from patient = \"ards_severe\""), "{w:?}");
        // a master that sets every tunable patient key to its start value: nothing unused is warned
        let restated: Vec<(&str, f64)> = core::VARIABLES
            .iter()
            .filter(|v| v.variability == core::Variability::Tunable && matches!(v.access, core::Access::Real { .. }))
            .filter(|v| v.name.starts_with("lung.") || v.name.starts_with("effort."))
            .filter(|v| !["lung.resistance", "effort.amplitude", "effort.rate", "effort.t_insp", "effort.t_exp"].contains(&v.name))
            .map(|v| (v.name, v.start_real(&Params::default()).unwrap()))
            .collect();
        assert!(restated.len() > 15, "{restated:?}");
        let (mut i, w) = start(&restated);
        assert!(w.is_empty(), "{w:?}");
        // set during the run: the step says so
        assert_eq!(i.set::<f64>(&[vr("lung.compliance")], &[0.03]), Status::Ok);
        assert_eq!(i.do_step(0.0, 1e-3), Status::Warning);
        let m: Vec<String> = i.take_messages().into_iter().filter(|m| m.category == "logStatusWarning").map(|m| m.text).collect();
        assert!(m.iter().any(|t| t.contains("fmi2DoStep: lung.compliance has no effect") && t.contains("it has no effect now")), "{m:?}");
        assert_eq!(i.do_step(1e-3, 1e-3), Status::Ok);
    }

    #[test]
    fn rejects_bad_steps_and_fixed_parameters() {
        let mut i = running();
        assert_eq!(i.do_step(0.0, 0.0), Status::Error);
        assert_eq!(i.do_step(0.0, f64::NAN), Status::Error);
        assert_eq!(i.do_step(1.0, 1e-3), Status::Error);
        assert_eq!(i.set::<f64>(&[vr("plant.mass")], &[1.0]), Status::Error);
        assert_eq!(i.set::<f64>(&[vr("lung.compliance")], &[0.02]), Status::Ok);
        assert_eq!(i.set::<f64>(&[vr("p_aw")], &[f64::INFINITY]), Status::Error);
        assert_eq!(i.set::<f64>(&[9999], &[1.0]), Status::Error);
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
        i.get::<f64>(&[h_ref_out], &mut out);
        assert!((out[0] - 16.6).abs() < 1e-12);
        assert_eq!(i.set::<f64>(&[h_ref_par], &[12.0]), Status::Ok, "{:?}", i.take_messages());
        assert_eq!(i.do_step(0.1, 1e-3), Status::Ok);
        i.get::<f64>(&[h_ref_out], &mut out);
        assert!((out[0] - 12.0).abs() < 1e-12, "{}", out[0]);
        // 40 mm is inside the table's 0…200 mm but outside the 2…31 mm working range
        assert_eq!(i.set::<f64>(&[h_ref_par], &[40.0]), Status::Error);
        assert!(i.take_messages().iter().any(|m| m.text.contains("working range")));
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut i = running();
        for k in 0..500 {
            i.do_step(k as f64 * 1e-3, 1e-3);
        }
        let snap = i.snapshot().unwrap();
        let bytes = I::serialize(&snap).unwrap();
        let back = I::deserialize(&bytes).unwrap();
        assert_eq!(back, snap);
        assert!(I::deserialize(&bytes[..bytes.len() - 1]).is_err());
        let mut bad = bytes.clone();
        bad[40] ^= 0xff;
        assert!(I::deserialize(&bad).unwrap_err().to_string().contains("checksum"));
    }

    /// Issue 15: a serialized state with a valid checksum but values a set
    /// would refuse (NaN, negative, 1e305 compliance; a NaN input; T_i + T_e
    /// beyond the breath) was accepted and getReal returned NaN with fmi2OK.
    #[test]
    fn a_restored_state_is_checked_like_start_values() {
        let mut i = running();
        for k in 0..50 {
            i.do_step(k as f64 * 1e-3, 1e-3);
        }
        let snap = i.snapshot().unwrap();
        for c in [f64::NAN, -0.01, 1e305] {
            let mut s = snap.clone();
            s.model.params.lung.compliance = units::L_PER_HPA.to_si(c);
            let e = I::deserialize(&I::serialize(&s).unwrap()).unwrap_err().to_string();
            assert!(e.contains("lung.compliance") && e.contains("out of range"), "{c}: {e}");
        }
        let mut s = snap.clone();
        s.model.p_aw = f64::NAN;
        let e = I::deserialize(&I::serialize(&s).unwrap()).unwrap_err().to_string();
        assert!(e.contains("p_aw"), "{e}");
        let mut s = snap.clone();
        s.model.params.sim.duration = f64::INFINITY; // a configuration-only entry (not in the FMU's table)
        let e = I::deserialize(&I::serialize(&s).unwrap()).unwrap_err().to_string();
        assert!(e.contains("sim.duration"), "{e}");
        let mut s = snap.clone();
        s.model.params.effort.t_insp = 3.9; // rate 15/min: T_i + T_e > 4 s
        let e = I::deserialize(&I::serialize(&s).unwrap()).unwrap_err().to_string();
        assert!(e.contains("inconsistent"), "{e}");
        let mut s = snap.clone();
        s.time = f64::NAN;
        assert!(I::deserialize(&I::serialize(&s).unwrap()).unwrap_err().to_string().contains("time"));
        // the untouched state still restores
        assert_eq!(I::deserialize(&I::serialize(&snap).unwrap()).unwrap(), snap);
    }

    /// Issue 15: setReal([0.03, NaN]) applied the first value although the call failed.
    #[test]
    fn a_batch_is_set_all_or_nothing() {
        let mut i = running();
        let (c, r, h) = (vr("lung.compliance"), vr("lung.resistance"), vr("reference.h_ref"));
        let before = i.model().clone();
        assert_eq!(i.set::<f64>(&[c, r], &[0.03, f64::NAN]), Status::Error);
        assert_eq!(*i.model(), before, "nothing set by a refused batch");
        // a value the running model rejects (outside the working range) undoes the batch too
        assert_eq!(i.set::<f64>(&[c, h], &[0.03, 40.0]), Status::Error);
        assert_eq!(i.model().params.lung, before.params.lung);
        let m = i.take_messages();
        assert!(m.iter().any(|m| m.text.contains("none of the 2 values")), "{m:?}");
        assert_eq!(i.set::<f64>(&[c, r], &[0.03, 2.0]), Status::Ok);
        assert!((i.model().params.lung.compliance - 3e-7).abs() < 1e-20);
    }

    /// Issue 15: startTime = 1e300 was accepted and doStep returned OK while the time could not advance.
    #[test]
    fn a_start_time_where_the_grid_cannot_advance_is_refused() {
        let mut i = I::new("t", true, None).unwrap();
        assert_eq!(i.setup_experiment(1e300, None), Status::Error);
        assert!(i.take_messages().iter().any(|m| m.text.contains("startTime = 1e300") && m.text.contains("could not advance")));
        assert_eq!(i.setup_experiment(1e6, None), Status::Ok, "11.6 days at 1 ms is fine");
        // Ts set after the start time: checked again at ExitInitializationMode
        let mut i = I::new("t", true, None).unwrap();
        assert_eq!(i.setup_experiment(4.0e9, None), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.set::<f64>(&[vr("sim.ts")], &[1e-4]), Status::Ok);
        assert_eq!(i.exit_initialization_mode(), Status::Error);
    }
}
