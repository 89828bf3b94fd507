//! One fixed step of the test lung: reference → controller → rig.
//!
//! Per step k (time k·Ts), with the true airway pressure `p_aw` held over
//! the step:
//! 1. sensors: the rig's true state plus this step's noise draw;
//! 2. reference: flow from the lung model driven by the *measured* p_aw (or
//!    the replay), plate height h* from the schedule;
//! 3. controller: `e = r − y` for (h, V̇) → feedback duty, plus the
//!    feed-forward duty (below);
//! 4. rig: the duty is saturated, delayed and applied over the step.
//!
//! The measured outputs at step k depend only on the rig's state, not on
//! `p_aw(t_k)` (no direct feed-through); the reference flow and the duty do.
//!
//! **Feed-forward** (duty, added to the feedback): the forces the rig is
//! known to carry are cancelled with the *nominal* plant's numbers:
//! `u_ff = ( m·g + [F_vt + k_vt·(h_meas − h_vt)] − [p_bel,meas·A] ) / (K_vc·V_vc/R_vc)`,
//! the first bracket when the rig's virtual force and spring are enabled,
//! the second when `control.pressure_feedforward` is on. Gravity uses the
//! rig's `gravity` (0 on the ideal rig).
//!
//! **Reference feed-forward** (`hinf-2dof` only): the duty of the nominal
//! plant's inverse for the previewed reference flow, with friction
//! compensation ([`ReferenceFeedForward`], docs/control-2dof.md); with it
//! the pressure term above is always on. It reads no plate measurement
//! but at an effort onset from rest (the break-away's preload estimate,
//! latched once and played as a clamped, faded pulse), so the feedback loop
//! is the paper's (docs/control-2dof.md §4).

use serde::{Deserialize, Serialize};

use crate::control::discrete::DiscreteController;
use crate::control::feedforward::{ReferenceFeedForward, U_AVG_ALPHA};
use crate::control::learning::{BreathLearning, LearningError};
use crate::control::pi::PiController;
use crate::control::Controller;
use crate::lung::LungOutput;
use crate::lung::Lung;
use crate::params::{ControllerKind, FlowSource, Params, PlantParams, RigParams};
use crate::reference::Replay;
use crate::units;
use crate::plant::{saturate_duty, RigError, Sensors, VirtualTerms};
use crate::sim_rig::SimulatedRig;
use crate::ventilation::{BreathMonitor, BreathOutputs, LoopSample, ThresholdError, VentSample};
use crate::volume_follow::VolumeFollow;
use crate::reference::{FlowReference, HeightSchedule, PatientReference};
use crate::patient::{Continuity, Patient};

/// The controller of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AnyController {
    /// The sampled H∞ loop-shaping controller (or any controller file).
    Hinf(DiscreteController),
    /// The PI flow baseline.
    Pi(PiController),
    /// No mechatronics: the flow equals the reference exactly.
    Ideal,
}

impl AnyController {
    pub fn kind(&self) -> ControllerKind {
        match self {
            AnyController::Hinf(_) => ControllerKind::Hinf,
            AnyController::Pi(_) => ControllerKind::Pi,
            AnyController::Ideal => ControllerKind::Ideal,
        }
    }
}

impl Controller for AnyController {
    #[inline]
    fn output(&self, e: [f64; 2]) -> f64 {
        match self {
            AnyController::Hinf(c) => c.output(e),
            AnyController::Pi(c) => c.output(e),
            AnyController::Ideal => 0.0,
        }
    }
    #[inline]
    fn update(&mut self, e: [f64; 2]) {
        match self {
            AnyController::Hinf(c) => c.update(e),
            AnyController::Pi(c) => c.update(e),
            AnyController::Ideal => {}
        }
    }
    fn reset(&mut self) {
        match self {
            AnyController::Hinf(c) => c.reset(),
            AnyController::Pi(c) => c.reset(),
            AnyController::Ideal => {}
        }
    }
    fn settle(&mut self, u: f64) -> bool {
        match self {
            AnyController::Hinf(c) => c.settle(u),
            AnyController::Pi(c) => c.settle(u),
            AnyController::Ideal => false,
        }
    }
}

/// The feed-forward of the module doc, precomputed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedForward {
    /// Constant duty (gravity, virtual force, virtual spring pre-load).
    constant: f64,
    /// Duty per metre of measured height (virtual spring), 1/m.
    per_height: f64,
    /// Duty per pascal of measured bellow pressure, 1/Pa (≤ 0).
    per_pressure: f64,
}

impl FeedForward {
    /// The feed-forward that cancels gravity and, when enabled, the virtual
    /// terms of (5) ([`VirtualTerms`]: the duty supplies −F_virtual(h)), with
    /// the nominal plant's force per duty; `pressure`: also −p_bel·A.
    pub fn new(nominal: &PlantParams, rig: &RigParams, pressure: bool) -> Self {
        let kf = nominal.force_per_duty();
        let vt = VirtualTerms::of(rig);
        let f = nominal.mass * rig.gravity - vt.f_const();
        Self { constant: f / kf, per_height: vt.k_extra() / kf, per_pressure: if pressure { -nominal.area / kf } else { 0.0 } }
    }
    /// No feed-forward at all (open loop: the duty is the feedback's alone).
    pub fn zero() -> Self {
        Self { constant: 0.0, per_height: 0.0, per_pressure: 0.0 }
    }

    /// The duty that *realises* the virtual terms of (5) with the VCA
    /// (`u = F_virtual(h_meas)/K`, [`VirtualTerms::force_at`]), for
    /// hardware whose bridge does not apply them itself: the identification
    /// protocol of section II-C. Gravity is not cancelled (model (5) has it).
    pub fn realising_virtual_terms(nominal: &PlantParams, rig: &RigParams) -> Self {
        let kf = nominal.force_per_duty();
        let vt = VirtualTerms { enabled: true, ..VirtualTerms::of(rig) };
        Self { constant: vt.f_const() / kf, per_height: -vt.k_extra() / kf, per_pressure: 0.0 }
    }

    /// Feed-forward duty for the measurements `s`.
    #[inline]
    pub fn duty(&self, s: &Sensors) -> f64 {
        self.constant + self.per_height * s.h_m + self.per_pressure * s.p_bel_pa
    }
}

/// Everything observable at one step, SI units (see [`crate::variables`] for
/// the clinical-unit names these appear under in files and the FMU).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// Time t_k, s.
    pub t: f64,
    /// True airway pressure (the input), Pa.
    pub p_aw: f64,
    /// Measured sensors.
    pub meas: Sensors,
    /// The lung model's (or patient's) outputs of this step: p_mus, lung
    /// volume, per-compartment values, effort phase and events (zero for a
    /// replay).
    pub lung: LungOutput,
    /// Reference flow (step mean), m³/s.
    pub flow_ref: f64,
    /// Reference height h*, m.
    pub h_ref: f64,
    /// True plate height, m.
    pub h: f64,
    /// True flow into the test lung, m³/s.
    pub flow: f64,
    /// Test-lung volume A·h above the lower end stop, m³.
    pub volume: f64,
    /// Duty demanded by feedback + feed-forward (before saturation).
    pub u_demand: f64,
    /// Duty written to the PWM (saturated to the duty limit).
    pub u: f64,
    /// Whether the demand exceeded the duty limit.
    pub saturated: bool,
    /// Whether the plate rests on an end stop (simulated rig).
    pub on_stop: bool,
    /// False while the flow error has exceeded `monitor.flow_error` for
    /// longer than `monitor.flow_error_time` ([`ClosedLoop`]).
    pub tracking_ok: bool,
    /// False when the last reference cycle's tidal volume was not delivered
    /// within `monitor.volume_error` ([`crate::volume_follow`], as of the
    /// samples before this one; true before the first scored cycle and
    /// where nothing scores, e.g. a `testlung run` log).
    #[serde(default)]
    pub volume_ok: bool,
    /// That cycle's (ΔV − ΔV*)/ΔV*, fraction (0 before the first).
    #[serde(default)]
    pub volume_error: f64,
    /// Reference cycles scored so far (the count changes at each new result).
    #[serde(default)]
    pub volume_cycles: u64,
    /// The on-line analysis' outputs of the last final breath, as of the
    /// samples before this one ([`crate::ventilation::online`]; 0 where no
    /// loop analyses, e.g. a `testlung run` log).
    #[serde(default)]
    pub breath: BreathOutputs,
}

impl Sample {
    /// What the breath analysis reads of this sample: the true airway
    /// pressure, the measured flow, the plate volume A·h and, with a patient
    /// model (`patient`; not for a replay), p_mus and the alveolar pressure
    /// of compartment 1: the trace columns `p_aw`, `flow`, `volume`,
    /// `p_mus`, `p_alv_1` that `testlung analyze` reads by default.
    #[inline]
    pub fn analysed(&self, patient: bool) -> VentSample {
        let v = self.analysed_values(patient);
        VentSample {
            t: v.t,
            p_aw: v.p_aw,
            flow: v.flow,
            volume: Some(v.volume),
            p_mus: patient.then_some(v.p_mus),
            p_alv: patient.then_some(v.p_alv),
        }
    }

    /// The same as [`Sample::analysed`] for the on-line analysis' hot path
    /// ([`LoopSample`]): p_mus and p_alv 0 without a patient model.
    #[inline]
    pub fn analysed_values(&self, patient: bool) -> LoopSample {
        let (p_mus, p_alv) = if patient { (self.lung.p_mus, self.lung.p_alv[0]) } else { (0.0, 0.0) };
        LoopSample { t: self.t, p_aw: self.p_aw, flow: self.meas.flow_m3ps, volume: self.volume, p_mus, p_alv }
    }

    /// The one `Command → Sample` path (the simulation and the runtime's
    /// log): the true airway pressure `p_aw` (Pa) and the sensors `meas` of
    /// step k, the controller's command `c`, the duty `u` actually written
    /// to the PWM (`c.u`, or 0 when a safe stop overrode it), and the true
    /// plate height `h` (m) and flow (m³/s) at the start of the step; the
    /// volume is `area`·h.
    #[inline]
    pub fn assemble(p_aw: f64, meas: Sensors, c: &Command, u: f64, h: f64, flow: f64, area: f64) -> Self {
        Sample {
            t: c.t,
            p_aw,
            meas,
            lung: c.lung,
            flow_ref: c.flow_ref,
            h_ref: c.h_ref,
            h,
            flow,
            volume: area * h,
            u_demand: c.u_demand,
            u,
            saturated: c.saturated,
            on_stop: false,
            tracking_ok: true,
            volume_ok: true,
            volume_error: 0.0,
            volume_cycles: 0,
            breath: BreathOutputs::default(),
        }
    }
}

/// Error building a closed loop.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error("monitor.breath_segment = \"phase\" segments on the ventilator's own phase, which only the in-process ventilator declares (`testlung simulate --ventilator MODE`); allowed here: flow, pressure")]
    PhaseNotDeclared,
    #[error("breath analysis: {0}")]
    Thresholds(#[from] ThresholdError),
    #[error(transparent)]
    Reference(#[from] crate::reference::ReferenceError),
    #[error("the controller's step {controller} s differs from the loop's step {loop_ts} s")]
    StepMismatch { controller: f64, loop_ts: f64 },
    #[error(transparent)]
    Param(#[from] crate::lung::ParamError),
    /// The synthesis of the design inputs failed; `keys` names the design
    /// inputs ([plant], [control]) that differ from their defaults.
    #[error("H∞ synthesis failed ({keys}): {source}")]
    Synthesis { source: crate::control::synthesis::SynthesisError, keys: String },
    #[error("reference.replay_file: {0}")]
    Replay(String),
    #[error(transparent)]
    Patient(#[from] crate::patient::PatientError),
    #[error(
        "the patient needs {needed_l:.3} L of plate volume under the expected airway pressure (up to {p_max_hpa} hPa) but the {rig} rig holds {available_l:.3} L; \
         with {keys}; ways out: {larger}a smaller effort, compliance or pressure (a ventilator's pressure, or reference.p_aw_max when it is below what the check assumes), reference.placement = \"auto\" (the plate placed for this patient), or reference.volume_check = false to run anyway and see the end stops (docs/patients.md §12)"
    )]
    PatientTooLarge { needed_l: f64, available_l: f64, rig: &'static str, p_max_hpa: f64, keys: String, larger: &'static str },
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("{0} cannot change during a run (it changes the kind of lung model); set it before the run")]
    ModelKind(String),
    #[error(transparent)]
    Learning(#[from] LearningError),
}

/// What decides the kind of lung model (the paper's [`crate::lung::Lung`] or
/// the library's [`crate::patient::Patient`], [`crate::patient::table::config_of`]),
/// which a run cannot change: named in [`ClosedLoopError::ModelKind`].
pub const MODEL_KIND_KEYS: &str =
    "the patient's structure (compartments, Rohrer K2, expiratory resistance, tube, compliance model, effort shape, variability, sigh, cough, apnea)";

/// Refuse the patient of `to` for a run started with that of `from` when it
/// needs the other kind of lung model ([`MODEL_KIND_KEYS`]); what
/// [`ControlStep::retune_patient`] refuses for that reason, checked before
/// a run (scenarios, [`crate::scenario::Scenario::parse`]).
pub fn same_model_kind(from: &Params, to: &Params) -> Result<(), ClosedLoopError> {
    if from.reference.source == crate::params::FlowSource::Replay {
        return Ok(());
    }
    let paper = |p: &Params| crate::patient::table::config_of(p).map(|c| c.is_none());
    if paper(from)? != paper(to)? {
        return Err(ClosedLoopError::ModelKind(MODEL_KIND_KEYS.into()));
    }
    Ok(())
}

/// The flow reference `params` describe: the lung model, starting at rest
/// for the constant pressure `params.sim.p_aw`, or the replay file
/// (resampled, scaled and checked against the usable stroke).
pub fn build_reference(params: &Params) -> Result<FlowReference, ClosedLoopError> {
    let ts = params.sim.ts;
    match params.reference.source {
        FlowSource::LungModel => match crate::patient::table::config_of(params)? {
            None => Ok(FlowReference::Lung(Lung::new(params.lung, params.effort, ts, params.sim.p_aw)?)),
            Some(cfg) => Ok(FlowReference::Patient(PatientReference::new(Patient::new(cfg, ts, params.sim.p_aw)?))),
        },
        FlowSource::Replay => {
            let r = &params.reference;
            if r.replay_file.is_empty() {
                return Err(ClosedLoopError::Replay("reference.source is replay but no replay_file is given".into()));
            }
            let rec = crate::reference::read_recording(std::path::Path::new(&r.replay_file), r.replay_lpm)?;
            let flow = rec.resample(ts, r.replay_start, r.replay_length, r.replay_scale)?;
            let rig = &params.rig;
            let usable = rig.plant.area * (rig.h_max_safe() - rig.h_min_safe());
            let margins = (units::to_mm(rig.h_min_safe()), units::to_mm(rig.h_max_safe()));
            Ok(FlowReference::Replay(Replay::new(flow, ts, r.replay_loop, usable, margins, r.replay_scale)?))
        }
    }
}

/// The design inputs of the H∞ synthesis (the `plant.*` and `control.*`
/// numbers, and `sim.ts`) that differ from their defaults, as `key = value
/// unit, …` ("the default design inputs" when none does).
pub fn changed_design_inputs(params: &Params) -> String {
    let d = Params::default();
    let changed: Vec<&'static str> = crate::variables::VARIABLES
        .iter()
        .filter(|v| v.name.starts_with("plant.") || v.name.starts_with("control.") || v.name == "sim.ts")
        .filter(|v| match (v.start_real(params), v.start_real(&d)) {
            (Some(a), Some(b)) => a.to_bits() != b.to_bits(),
            _ => false,
        })
        .map(|v| v.name)
        .collect();
    if changed.is_empty() {
        return "the default design inputs".into();
    }
    format!("design inputs changed from their defaults: {}", crate::sizing::key_values(params, &changed))
}

/// The controller `params` select; the H∞ controller is synthesized from
/// the nominal plant and the design inputs (and sampled at `sim.ts`).
pub fn build_controller(params: &Params) -> Result<AnyController, ClosedLoopError> {
    let ts = params.sim.ts;
    Ok(match params.control.kind {
        ControllerKind::Hinf | ControllerKind::Hinf2dof | ControllerKind::Hinf2dofLearn => {
            let k = crate::control::synthesis::synthesize(&params.plant, &params.control, ts)
                .map_err(|source| ClosedLoopError::Synthesis { source, keys: changed_design_inputs(params) })?;
            AnyController::Hinf(k.discrete)
        }
        ControllerKind::Pi => AnyController::Pi(PiController::new(params.control.pi_kp, params.control.pi_ki, ts)),
        ControllerKind::Ideal => AnyController::Ideal,
    })
}


/// The controller side of the loop, shared by the simulation ([`ClosedLoop`])
/// and the hardware runtime: measured sensors in, duty out. It owns the
/// reference, the height schedule, the feedback controller and the
/// feed-forward; the plant (virtual rig or real hardware) is outside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlStep {
    ts: f64,
    k: u64,
    reference: FlowReference,
    schedule: HeightSchedule,
    controller: AnyController,
    ff: FeedForward,
    /// The measured-signal feed-forward of the manual steps (the runtime's
    /// arming ramp): the paper's loop, without the pressure term that
    /// `hinf-2dof` switches on with its reference feed-forward (which the
    /// manual steps do not run). Equal to `ff` unless two-degree-of-freedom.
    #[serde(default = "FeedForward::zero")]
    ff_manual: FeedForward,
    duty_limit: f64,
    /// Working range of the plate, m (set-points must lie inside).
    h_lo: f64,
    h_hi: f64,
    /// A scenario being played ([`crate::scenario`]), if any.
    #[serde(default)]
    scenario: Option<Box<crate::scenario::Player>>,
    /// The reference feed-forward of `hinf-2dof` ([`ReferenceFeedForward`]).
    #[serde(default)]
    ref_ff: Option<ReferenceFeedForward>,
    /// The learning across breaths of `hinf-2dof-learn` ([`BreathLearning`]).
    #[serde(default)]
    learn: Option<Box<BreathLearning>>,
}

/// What the controller side computed for one step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Command {
    /// Time t_k, s.
    pub t: f64,
    /// Reference flow (step mean), m³/s.
    pub flow_ref: f64,
    /// The reference's lung outputs (p_mus, volume, events; zero for a replay).
    pub lung: LungOutput,
    /// Reference height h*, m.
    pub h_ref: f64,
    /// Tracking error e = r − y (h in m, flow in m³/s).
    pub e: [f64; 2],
    /// Duty demanded by feedback + feed-forward (before saturation).
    pub u_demand: f64,
    /// Duty to write to the PWM (limited to ±duty_limit; 0 for a NaN demand).
    pub u: f64,
    /// Whether the demand exceeded the duty limit.
    pub saturated: bool,
}

impl ControlStep {
    /// Assemble from `params` (schedule, feed-forward, duty limit, step) with
    /// the given reference and controller.
    pub fn new(params: &Params, reference: FlowReference, controller: AnyController) -> Result<Self, ClosedLoopError> {
        let ts = params.sim.ts;
        if let AnyController::Hinf(c) = &controller {
            if (c.ts - ts).abs() > 1e-12 * ts {
                return Err(ClosedLoopError::StepMismatch { controller: c.ts, loop_ts: ts });
            }
        }
        let rp = &params.rig;
        let schedule = HeightSchedule::new(&params.reference.h_schedule, ts, rp.h_min_safe(), rp.h_max_safe())?;
        let two_dof = params.control.kind.is_two_dof();
        let reversal = params.control.breakaway_reversal.applies_to(params.patient.shape);
        let ref_ff = two_dof.then(|| ReferenceFeedForward::new(&params.plant, &params.control, ts, schedule.at(0)).with_reversal(reversal));
        // the learning layer: its convergence condition is checked on the
        // nominal loop with this controller before anything runs, and the
        // reference's period against its memory
        let learn = match (&controller, params.control.kind) {
            (AnyController::Hinf(k), ControllerKind::Hinf2dofLearn) => {
                let conv = crate::control::learning::check(&params.plant, &params.control, k)?;
                let l = BreathLearning::new(&params.control, ts, rp.duty_limit, conv);
                if let Some((_, n)) = reference.learning_phase() {
                    l.admissible(n)?;
                }
                Some(Box::new(l))
            }
            _ => None,
        };
        Ok(Self {
            ts,
            k: 0,
            reference,
            schedule,
            controller,
            ff: FeedForward::new(&params.plant, rp, params.control.pressure_feedforward || two_dof),
            ff_manual: FeedForward::new(&params.plant, rp, params.control.pressure_feedforward),
            duty_limit: rp.duty_limit,
            h_lo: rp.h_min_safe(),
            h_hi: rp.h_max_safe(),
            scenario: None,
            ref_ff,
            learn,
        })
    }

    /// Bumpless start: the actuator has been holding the plate at rest with
    /// the duty `u` before this step, and the controller takes over from it.
    /// Its state is placed where the loop at rest holds it
    /// ([`Controller::settle`]) with the feed-forward of a plate at rest:
    /// the measured-signal feed-forward for `meas` plus, with `hinf-2dof`,
    /// the reference feed-forward for zero flows at h*(0) (the static force
    /// of the model's spring). So the state plus the static feed-forward
    /// give `u`; what the reference asks beyond rest at the first step (a
    /// breath that starts at t = 0) is added on top, as at any step. Done
    /// once, before the first step; false (nothing changed) in ideal mode,
    /// after the first step, or for a controller whose state does not reach
    /// the duty.
    pub fn start_from(&mut self, meas: &Sensors, u: f64) -> bool {
        if self.k != 0 || self.is_ideal() {
            return false;
        }
        let h_ref = self.schedule.at(0);
        let u_ref = self.ref_ff.as_ref().map_or(0.0, |f| f.duty((0.0, 0.0), h_ref, 0.0, 0.0).0);
        self.controller.settle(u - self.ff.duty(meas) - u_ref)
    }

    /// Play `player` from the current step on.
    pub fn set_scenario(&mut self, player: crate::scenario::Player) {
        self.scenario = Some(Box::new(player));
    }
    /// The scenario being played.
    pub fn scenario(&self) -> Option<&crate::scenario::Player> {
        self.scenario.as_deref()
    }

    /// Apply the patient of `params` to the running reference (see
    /// [`ClosedLoop::retune_patient`]).
    pub fn retune_patient(&mut self, params: &Params) -> Result<(), ClosedLoopError> {
        let cfg = crate::patient::table::config_of(params)?;
        let mut changed = false;
        match (&mut self.reference, cfg) {
            (FlowReference::Lung(l), None) => {
                changed = l.mechanics() != &params.lung || l.effort() != &params.effort;
                l.retune(params.lung, params.effort)?
            }
            (FlowReference::Patient(p), Some(c)) => {
                let pat = &mut p.patient;
                c.validate(pat.ts())?;
                if pat.lungs().mechanics() != &c.mechanics {
                    pat.set_mechanics(c.mechanics, Continuity::Recoil)?;
                    changed = true;
                }
                if pat.effort().config() != &c.effort {
                    pat.set_effort(c.effort)?;
                    changed = true;
                }
            }
            (FlowReference::Replay(_), _) => {}
            (FlowReference::Lung(_), Some(_)) | (FlowReference::Patient(_), None) => return Err(ClosedLoopError::ModelKind(MODEL_KIND_KEYS.into())),
        }
        if changed {
            self.forget_learning();
        }
        Ok(())
    }

    /// The breath pattern changed: the learning layer (if any) forgets its
    /// learned duty and learns again from the next breath start.
    pub fn forget_learning(&mut self) {
        if let Some(l) = &mut self.learn {
            l.forget();
        }
    }
    /// The learning layer of `hinf-2dof-learn`, if any.
    pub fn learning(&self) -> Option<&BreathLearning> {
        self.learn.as_deref()
    }

    /// The scenario's changes due at this step, applied before it.
    fn play(&mut self, p_aw_meas: f64) {
        let Some(mut pl) = self.scenario.take() else { return };
        let onsets = self.reference.output(p_aw_meas).onset_count;
        if let Some(p) = pl.due(self.k, onsets, self.ts).cloned() {
            match self.retune_patient(&p) {
                Ok(()) => pl.accepted(),
                Err(e) => {
                    pl.log.push((self.k as f64 * self.ts, format!("{}: {e}", crate::scenario::REFUSED)));
                    pl.refused();
                }
            }
        }
        self.scenario = Some(pl);
    }

    /// Hold the set-point h* = `h` (m) from the current step on. Refused
    /// outside the working range, naming it.
    pub fn set_h_ref(&mut self, h: f64) -> Result<(), crate::reference::ReferenceError> {
        if !(h >= self.h_lo && h <= self.h_hi) {
            return Err(crate::reference::ReferenceError::SetpointOutside {
                h_mm: units::to_mm(h),
                lo_mm: units::to_mm(self.h_lo),
                hi_mm: units::to_mm(self.h_hi),
            });
        }
        self.schedule.hold_from(self.k, h);
        Ok(())
    }

    /// Replace the reference feed-forward (None: the paper's one-degree-of-
    /// freedom loop).
    pub fn set_reference_feedforward(&mut self, ff: Option<ReferenceFeedForward>) {
        self.ref_ff = ff;
    }
    /// The reference feed-forward, if any.
    pub fn reference_feedforward(&self) -> Option<&ReferenceFeedForward> {
        self.ref_ff.as_ref()
    }

    /// Replace the feed-forward (e.g. [`FeedForward::zero`] for the
    /// identification protocol on a rig that applies the virtual terms itself).
    pub fn set_feedforward(&mut self, ff: FeedForward) {
        self.ff = ff;
        self.ff_manual = ff;
    }

    /// Step Ts, s.
    pub fn ts(&self) -> f64 {
        self.ts
    }
    /// Index k of the current step (time k·Ts).
    pub fn step_index(&self) -> u64 {
        self.k
    }
    /// Set-point h* (m) at the current step.
    pub fn h_ref_now(&self) -> f64 {
        self.schedule.at(self.k)
    }
    pub fn reference(&self) -> &FlowReference {
        &self.reference
    }
    pub fn reference_mut(&mut self) -> &mut FlowReference {
        &mut self.reference
    }
    pub fn schedule_mut(&mut self) -> &mut HeightSchedule {
        &mut self.schedule
    }
    pub fn controller(&self) -> &AnyController {
        &self.controller
    }
    pub fn is_ideal(&self) -> bool {
        matches!(self.controller, AnyController::Ideal)
    }

    /// The command for the references (h* in m, flow and p_mus of `r`):
    /// feedback on `e = r − y` plus the feed-forward, saturated by
    /// [`saturate_duty`]; nothing in ideal mode.
    #[inline(always)]
    fn command_for(&self, ff: &FeedForward, meas: &Sensors, h_ref: f64, r: LungOutput, u_ref: f64) -> Command {
        let e = [h_ref - meas.h_m, r.flow - meas.flow_m3ps];
        let (u_demand, u, saturated) = if self.is_ideal() {
            (0.0, 0.0, false)
        } else {
            let d = self.controller.output(e) + ff.duty(meas) + u_ref;
            let (u, sat) = saturate_duty(d, self.duty_limit);
            (d, u, sat)
        };
        Command { t: self.k as f64 * self.ts, flow_ref: r.flow, lung: r, h_ref, e, u_demand, u, saturated }
    }

    /// The previewed flows of the reference feed-forward for the measured
    /// airway pressure `p_aw` (Pa), from the reference as it stands (for
    /// [`ControlStep::evaluate`]; [`ControlStep::step`] previews after the
    /// reference's step, [`FlowReference::preview_after_step`]).
    #[inline]
    fn preview(&self, p_aw: f64) -> Option<(f64, f64)> {
        match &self.ref_ff {
            Some(f) => self.reference.preview(p_aw, f.lead()),
            None => None,
        }
    }

    /// The command for the reference output `r` and the preview `pv`
    /// (see [`ControlStep::preview`]); returns it with the feed-forward's
    /// next model height, for [`ReferenceFeedForward::advance`].
    /// `ph`: the breath phase of the step for the learned duty.
    /// `onset`: the direction of an effort onset at the step the feed-forward's
    /// command is for ([`FlowReference::onset_ahead`]; 0: none).
    /// `extra`: the break-away's latched extra force at an onset ([`ControlStep::onset_extra`]).
    #[inline]
    fn command(&self, meas: &Sensors, r: LungOutput, pv: Option<(f64, f64)>, ph: Option<(u64, u64)>, onset: f64, extra: f64) -> (Command, f64) {
        let h_ref = self.schedule.at(self.k);
        match &self.ref_ff {
            None => (self.command_for(&self.ff, meas, h_ref, r, 0.0), 0.0),
            Some(f) => {
                let (u, h_next) = f.duty(f.flows(pv, r.flow), h_ref, onset, extra);
                let u_learn = self.learn.as_ref().map_or(0.0, |l| l.duty(ph));
                (self.command_for(&self.ff, meas, h_ref, r, u + u_learn), h_next)
            }
        }
    }

    /// The break-away's extra force at an onset in the direction `onset`
    /// ([`ReferenceFeedForward::onset_extra`]): the preload is estimated from
    /// the feed-forward's average of the issued duty and `meas` when the
    /// measured flow says the plate rests (|q| within the friction band)
    /// and the average has settled (3/[`U_AVG_ALPHA`] steps into the run),
    /// else taken as 0.
    #[inline(never)]
    fn onset_extra(&self, f: &ReferenceFeedForward, meas: &Sensors, onset: f64) -> f64 {
        let settled = self.k as f64 * U_AVG_ALPHA >= 3.0;
        let pre = if settled && meas.flow_m3ps.abs() <= f.band() { f.preload(self.ff.duty(meas), meas.h_m) } else { 0.0 };
        f.onset_extra(onset, pre)
    }

    /// The direction the break-away acts in at the step `ahead` steps from
    /// the reference's current one ([`ReferenceFeedForward::reversal`]):
    /// an effort onset there ([`FlowReference::onset_ahead`]) or, with
    /// `control.breakaway_reversal`, the end of the inspiratory effort
    /// ([`FlowReference::reversal_ahead`]) with the previewed flows `pv`
    /// (or the extrapolation from `q_now`, m³/s).
    #[inline]
    fn announced(&self, f: &ReferenceFeedForward, ahead: u32, pv: Option<(f64, f64)>, q_now: f64) -> f64 {
        let onset = self.reference.onset_ahead(ahead);
        if onset == 0.0 && f.reversal_on() && self.reference.reversal_ahead(ahead) {
            f.reversal(f.flows(pv, q_now))
        } else {
            onset
        }
    }

    /// The breath phase the learning layer plays and records at this step.
    #[inline]
    fn learning_phase(&self) -> Option<(u64, u64)> {
        match &self.learn {
            Some(_) => self.reference.learning_phase(),
            None => None,
        }
    }

    /// The command for the measurements `meas`, without advancing (pure).
    /// In ideal mode the flow error is computed against `meas` as given.
    pub fn evaluate(&self, meas: &Sensors) -> Command {
        let pv = self.preview(meas.p_aw_pa);
        let r = self.reference.output(meas.p_aw_pa);
        // the command is for step k+L, the onset that matters the flow of k+L+1
        let (onset, extra) = match &self.ref_ff {
            Some(f) if f.breakaway_on() => {
                let onset = self.announced(f, f.lead() + 1, pv, r.flow);
                (onset, if onset != 0.0 { self.onset_extra(f, meas, onset) } else { 0.0 })
            }
            _ => (0.0, 0.0),
        };
        self.command(meas, r, pv, self.learning_phase(), onset, extra).0
    }

    /// Compute the command for `meas` and advance the reference and the
    /// controller to the next step. Allocates nothing.
    #[inline]
    pub fn step(&mut self, meas: &Sensors) -> Command {
        if self.scenario.is_some() {
            self.play(meas.p_aw_pa);
        }
        let ph = self.learning_phase();
        let r = self.reference.step(meas.p_aw_pa);
        let (pv, onset, extra) = match &self.ref_ff {
            // the reference now stands at k+1: the flow of k+L+1 is L ahead
            Some(f) => {
                let pv = self.reference.preview_after_step(meas.p_aw_pa, f.lead(), r.flow);
                let onset = if f.breakaway_on() { self.announced(f, f.lead(), pv, r.flow) } else { 0.0 };
                let extra = if onset != 0.0 { self.onset_extra(f, meas, onset) } else { 0.0 };
                (pv, onset, extra)
            }
            None => (None, 0.0, 0.0),
        };
        let (c, h_next) = self.command(meas, r, pv, ph, onset, extra);
        self.controller.update(c.e);
        if let Some(f) = &mut self.ref_ff {
            if f.h_set() != c.h_ref {
                // a set-point step: not a breath to learn from
                if let Some(l) = &mut self.learn {
                    l.disturb();
                }
            }
            f.advance(h_next, c.h_ref, r.flow, onset, extra, c.u);
        }
        if let Some(l) = &mut self.learn {
            l.record(ph, c.e[crate::control::FLOW]);
        }
        self.k += 1;
        c
    }

    /// A command for references given by the caller (h* in m, flow in m³/s)
    /// instead of the schedule and the flow reference, which stay where they
    /// are (their clock does not advance); the controller state advances.
    /// Used by the runtime's arming phase, which ramps the plate into its
    /// working range before the run proper starts.
    pub fn step_manual(&mut self, meas: &Sensors, h_ref: f64, flow_ref: f64) -> Command {
        let c = self.command_for(&self.ff_manual, meas, h_ref, LungOutput { flow: flow_ref, ..LungOutput::default() }, 0.0);
        self.controller.update(c.e);
        c
    }

    /// Working range of the plate (lo, hi), m.
    pub fn working_range(&self) -> (f64, f64) {
        (self.h_lo, self.h_hi)
    }

    /// Ideal mode only: the reference flow for `p_aw_meas` without advancing.
    fn reference_flow(&self, p_aw_meas: f64) -> LungOutput {
        self.reference.output(p_aw_meas)
    }
}

/// Where a simulated plate starts: `sim.h_start`, or the first set-point
/// `h_ref0` (m) when that is 0.
pub fn start_height(params: &Params, h_ref0: f64) -> f64 {
    if params.sim.h_start > 0.0 {
        params.sim.h_start
    } else {
        h_ref0
    }
}

/// The closed loop of one simulated run: [`ControlStep`] + [`SimulatedRig`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    ctrl: ControlStep,
    rig: SimulatedRig,
    /// Ideal mode: height integrated from the reference flow, m.
    ideal_h: f64,
    area: f64,
    /// Stroke between the end stops, m.
    stroke: f64,
    /// Tracking monitor: threshold (m³/s), allowed steps, steps in a row
    /// above the threshold so far.
    track_limit: f64,
    track_steps: u64,
    #[serde(default)]
    track_bad: u64,
    /// The tidal-volume comparison of the delivered and the reference flow.
    volume: VolumeFollow,
    /// The on-line breath analysis of the loop's own samples.
    monitor: BreathMonitor,
    /// Whether the reference is a patient model (p_mus and p_alv are
    /// analysed) or a replay (no patient side).
    patient: bool,
    /// The on-line analysis is switched off ([`ClosedLoop::set_breath_analysis`]).
    #[serde(default)]
    breath_off: bool,
    /// The bumpless start ([`ClosedLoop::start`]) is done.
    #[serde(default)]
    started: bool,
}

impl ClosedLoop {
    /// Assemble a loop. The plate starts at rest at `sim.h_start`, or at the
    /// first set-point h*(0) when that is 0.
    pub fn new(params: &Params, reference: FlowReference, controller: AnyController) -> Result<Self, ClosedLoopError> {
        let patient = !matches!(reference, FlowReference::Replay(_));
        let ctrl = ControlStep::new(params, reference, controller)?;
        let h0 = start_height(params, ctrl.h_ref_now());
        let rig = SimulatedRig::new(params.rig, params.sim.ts, h0)?;
        let m = &params.monitor;
        Ok(Self {
            ctrl,
            area: params.rig.plant.area,
            stroke: params.rig.stroke,
            rig,
            ideal_h: h0,
            track_limit: m.flow_error,
            track_steps: (m.flow_error_time / params.sim.ts).round() as u64,
            track_bad: 0,
            volume: VolumeFollow::new(m.volume_error, m.volume_floor, params.sim.ts),
            monitor: BreathMonitor::new(m.thresholds())?,
            patient,
            breath_off: false,
            started: false,
        })
    }

    /// The loop `params` describe (reference and controller built from them).
    /// The volume the patient needs is checked first and, with
    /// `reference.placement = "auto"`, the plate placed for it ([`crate::sizing`]).
    pub fn from_params(params: &Params) -> Result<Self, ClosedLoopError> {
        if params.monitor.breath_segment == crate::ventilation::SegmentOn::Phase {
            return Err(ClosedLoopError::PhaseNotDeclared);
        }
        Self::from_params_declared(params)
    }

    /// [`ClosedLoop::from_params`] for a loop whose ventilator declares its
    /// phase before every step ([`ClosedLoop::declare_ventilator_phase`]; the
    /// coupled run, [`crate::ventilator::try_couple`]), so
    /// `monitor.breath_segment = "phase"` is allowed.
    pub fn from_params_declared(params: &Params) -> Result<Self, ClosedLoopError> {
        let p = crate::sizing::check_and_place(params)?;
        let mut cl = Self::new(&p, build_reference(&p)?, build_controller(&p)?)?;
        if !p.scenario.is_empty() {
            let sc = crate::scenario::Scenario::load(std::path::Path::new(&p.scenario), &p)?;
            cl.ctrl.set_scenario(crate::scenario::Player::new(sc, p.clone()));
        }
        Ok(cl)
    }

    /// The coupled ventilator's phase over the next step (true:
    /// inspiration), for the on-line analysis' `monitor.breath_segment =
    /// "phase"` (ignored by the other rules).
    #[inline]
    pub fn declare_ventilator_phase(&mut self, inspiration: bool) {
        self.monitor.declare_phase(inspiration);
    }

    /// Step Ts, s.
    pub fn ts(&self) -> f64 {
        self.ctrl.ts
    }
    /// Index k of the current step (time k·Ts).
    pub fn step_index(&self) -> u64 {
        self.ctrl.k
    }
    pub fn control(&self) -> &ControlStep {
        &self.ctrl
    }
    pub fn control_mut(&mut self) -> &mut ControlStep {
        &mut self.ctrl
    }
    /// The simulated hardware.
    pub fn rig(&self) -> &SimulatedRig {
        &self.rig
    }

    /// Change the lung model's mechanics and effort mid-run (tunable
    /// parameters): the lung's volume, its elastic recoil and its breathing
    /// phase are kept, the next step uses the new values. A replay reference
    /// has no lung; then this does nothing.
    pub fn retune_lung(&mut self, lung: crate::params::LungParams, effort: crate::params::EffortParams) -> Result<(), ClosedLoopError> {
        if let FlowReference::Lung(l) = self.ctrl.reference_mut() {
            let changed = l.mechanics() != &lung || l.effort() != &effort;
            l.retune(lung, effort)?;
            if changed {
                self.ctrl.forget_learning();
            }
        }
        Ok(())
    }

    /// Apply the patient of `params` to the running reference: the paper's
    /// lung retunes ([`Lung::retune`]); a library patient changes its
    /// mechanics now with the elastic recoil continuous
    /// ([`Continuity::Recoil`]: no flow spike) and its effort from the next
    /// breath start. Refused (nothing changed) if the change needs the other
    /// kind of lung model, or the patient refuses it.
    pub fn retune_patient(&mut self, params: &Params) -> Result<(), ClosedLoopError> {
        self.ctrl.retune_patient(params)
    }

    /// Hold the plate set-point h* = `h` (m) from the current step on;
    /// refused outside the working range (see [`ControlStep::set_h_ref`]).
    pub fn set_h_ref(&mut self, h: f64) -> Result<(), crate::reference::ReferenceError> {
        self.ctrl.set_h_ref(h)
    }

    /// Measured sensors now for the true airway pressure `p_aw` (Pa). In
    /// ideal mode the plate is the integral of the reference flow and the
    /// flow sensor reads the reference.
    #[inline]
    fn measure(&self, p_aw: f64) -> Sensors {
        let m = self.rig.sense(p_aw);
        if self.ctrl.is_ideal() {
            let flow = self.ctrl.reference_flow(m.p_aw_pa).flow;
            Sensors { h_m: self.ideal_h, flow_m3ps: flow, ..m }
        } else {
            m
        }
    }

    #[inline]
    fn sample(&self, p_aw: f64, meas: Sensors, c: &Command) -> Sample {
        let (h, flow) = if self.ctrl.is_ideal() { (self.ideal_h, c.flow_ref) } else { (self.rig.height(), self.rig.flow()) };
        let mut s = Sample::assemble(p_aw, meas, c, c.u, h, flow, self.area);
        s.on_stop = h <= 0.0 || h >= self.stroke;
        s.tracking_ok = self.track_run(&s) <= self.track_steps;
        self.volume.show(&mut s);
        s.breath = self.monitor.shown();
        s
    }

    /// What the on-line analysis reads of a sample ([`Sample::analysed`]).
    #[inline]
    pub fn analysed(&self, s: &Sample) -> VentSample {
        s.analysed(self.patient)
    }

    /// The on-line breath analysis (its outputs are in every sample).
    pub fn breath_monitor(&self) -> &BreathMonitor {
        &self.monitor
    }

    /// Switch the on-line breath analysis on (the default) or off (its
    /// outputs then stay where they are; the cost it adds per step is the
    /// difference, `cargo bench --bench ventilation`).
    pub fn set_breath_analysis(&mut self, on: bool) {
        self.breath_off = !on;
    }

    /// Steps in a row, this one included, with the true flow off the
    /// reference by more than the monitor's threshold.
    #[inline]
    fn track_run(&self, s: &Sample) -> u64 {
        if (s.flow_ref - s.flow).abs() > self.track_limit {
            self.track_bad + 1
        } else {
            0
        }
    }

    /// The sample of the current step for the true airway pressure `p_aw`
    /// (Pa), without advancing anything (for an FMU's outputs between steps).
    pub fn evaluate(&self, p_aw: f64) -> Sample {
        if !self.started && self.ctrl.k == 0 {
            // the first step's sample is the started loop's (once, before step 0)
            let mut started = self.clone();
            started.start(p_aw);
            return started.evaluate(p_aw);
        }
        let meas = self.measure(p_aw);
        let c = self.ctrl.evaluate(&meas);
        self.sample(p_aw, meas, &c)
    }

    /// Compute the current step's sample for `p_aw` (Pa) and advance to k+1.
    #[inline]
    pub fn step(&mut self, p_aw: f64) -> Sample {
        if !self.started && self.ctrl.k == 0 {
            self.start(p_aw);
        }
        let meas = self.measure(p_aw);
        let c = self.ctrl.step(&meas);
        let s = self.sample(p_aw, meas, &c);
        self.track_bad = self.track_run(&s);
        self.volume.push(s.flow_ref, s.flow);
        if !self.breath_off {
            self.monitor.push_values(s.analysed_values(self.patient), self.patient);
            self.monitor.show_next();
        }
        if self.ctrl.is_ideal() {
            self.ideal_h += c.flow_ref * self.ctrl.ts / self.area;
            // No mechanics; the sensor errors still advance.
            self.rig.hold();
        } else {
            self.rig.apply(c.u_demand, p_aw);
        }
        s
    }

    /// The start of a simulated run (before its first step, with that
    /// step's true airway pressure `p_aw`, Pa): the plate rests at its start
    /// height, held there by the actuator since before t = 0 — the rig's
    /// delay line holds the holding duty ([`SimulatedRig::hold_at_rest`])
    /// and the controller takes over from it ([`ControlStep::start_from`]).
    /// So a run at rest starts at rest: no fall of the plate while the first
    /// commands travel the delay line, no transient of a controller state
    /// that starts at zero (which made a flow spike at t = 0 that could fire
    /// a ventilator's flow trigger). The runtime does the same on its `sim`
    /// backend; on hardware the coil is off before the run.
    fn start(&mut self, p_aw: f64) {
        self.started = true;
        if self.ctrl.is_ideal() {
            return;
        }
        let u = self.rig.hold_at_rest(p_aw);
        let meas = self.measure(p_aw);
        self.ctrl.start_from(&meas, u);
    }

    /// Run `n` steps at the constant airway pressure `p_aw` (Pa) and return
    /// their samples; `progress(done, n)` is called every 10 000 steps and at
    /// the end.
    pub fn run_constant(&mut self, p_aw: f64, n: u64, progress: &mut dyn FnMut(u64, u64)) -> Vec<Sample> {
        let mut trace = Vec::with_capacity(n as usize);
        let done: Result<(), std::convert::Infallible> = self.run_each(p_aw, n, progress, |s| {
            trace.push(s);
            Ok(())
        });
        let Ok(()) = done;
        trace
    }

    /// Run `n` steps at the constant airway pressure `p_aw` (Pa), handing
    /// each sample to `each` as it comes (constant memory); stops at the
    /// first error of `each`. `progress(done, n)` is called every 10 000
    /// steps and at the end.
    pub fn run_each<E>(
        &mut self,
        p_aw: f64,
        n: u64,
        progress: &mut dyn FnMut(u64, u64),
        mut each: impl FnMut(Sample) -> Result<(), E>,
    ) -> Result<(), E> {
        for k in 0..n {
            each(self.step(p_aw))?;
            if k % 10_000 == 0 {
                progress(k, n);
            }
        }
        progress(n, n);
        Ok(())
    }
}
