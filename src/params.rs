//! Every parameter of the test lung, in SI, with the paper's values as defaults.
//!
//! One struct per concept; [`Params`] gathers them. The defaults are the
//! numbers printed in the paper (section and equation given beside each), or
//! a documented choice where the paper gives none. The user-facing names,
//! clinical units and allowed ranges of these fields are declared once, in
//! [`crate::variables`]; configuration files and the FMU both go through that
//! table, so a range is never written twice.

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Mechanical and electrical parameters of the bellow + voice coil actuator,
/// as in (2)–(4) and section III-A of the paper. SI units.
///
/// Sign convention (docs/design.md §2.2): `h` is the plate height above the lower end
/// stop (m), positive up; volume grows with `h`; positive duty `u` and
/// positive bellow pressure both push toward larger `h`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// Moving mass m (plate, coil, bellow), kg. Paper: 0.95 kg.
    pub mass: f64,
    /// Viscous damping d, N·s/m. Paper: 81 N·s/m.
    pub damping: f64,
    /// Bellow spring k, N/m (rest at h = 0). Paper: 157 N/m.
    pub stiffness: f64,
    /// Effective cross-section A of the bellow, m². Paper: 1.24e-2 m².
    pub area: f64,
    /// VCA force constant K_vc, N/A. Paper: 17 N/A.
    pub force_constant: f64,
    /// Supply voltage V_vc, V. Paper: 24 V.
    pub supply_voltage: f64,
    /// Coil resistance R_vc, Ω. Paper: 5.37 Ω.
    pub coil_resistance: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            mass: 0.95,
            damping: 81.0,
            stiffness: 157.0,
            area: 1.24e-2,
            force_constant: 17.0,
            supply_voltage: 24.0,
            coil_resistance: 5.37,
        }
    }
}

impl PlantParams {
    /// Force of the VCA at full duty, N: K_vc·V_vc/R_vc (3). ≈ 75.98 N.
    #[inline]
    pub fn force_per_duty(&self) -> f64 {
        self.force_constant * self.supply_voltage / self.coil_resistance
    }
}

/// The virtual rig: the simulated hardware around the plant (docs/design.md §3).
/// Every non-ideal effect is a named field; [`RigParams::ideal`] turns all off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigParams {
    /// The true mechanics of the simulated hardware (may differ from the
    /// design model in [`Params::plant`] to study robustness).
    pub plant: PlantParams,
    /// Gravitational acceleration acting on the moving mass, m/s² (0 = off).
    pub gravity: f64,
    /// Whether the identification aids of (5) — the virtual downward force
    /// and the virtual spring, realised by the VCA — are active.
    pub virtual_enabled: bool,
    /// Virtual downward force F_vt, N. Paper: 5.3 N.
    pub virtual_force: f64,
    /// Virtual spring k_vt, N/m. Paper: 490 N/m.
    pub virtual_spring: f64,
    /// Rest length of the virtual spring, m. Paper: 16.6 mm (centre of stroke).
    pub virtual_rest: f64,
    /// Coulomb friction force F_c, N (0 = off). Default 2 N: the paper's model
    /// error grew where the plate moved slowly, which points at friction of a
    /// few newtons; 2 N is below the virtual force F_vt = 5.3 N that was
    /// introduced to dominate it.
    pub friction: f64,
    /// Total stroke of the VCA between the hard end stops, m. Paper: 33 mm.
    pub stroke: f64,
    /// Safety margin kept at both ends of the stroke, m. Paper: 2 mm.
    pub margin: f64,
    /// Magnitude limit of the PWM duty (1 = ±100 %). The actuator saturates
    /// there physically; commands beyond it are flagged as saturated.
    pub duty_limit: f64,
    /// Standard deviation of the height sensor noise, m. Default 0.02 mm.
    pub noise_h: f64,
    /// Standard deviation of the flow sensor noise, m³/s. Default 0.005 L/s
    /// (SFM3300 class).
    pub noise_flow: f64,
    /// Constant zero-point offset of the flow sensor, m³/s. Default
    /// 0.001 L/s (0.06 L/min, the zero-point class of an SFM3300). Small as it
    /// is, it integrates to 0.3 L in 5 min: a flow-only controller lets the
    /// plate drift, which is why the paper added the height channel.
    pub flow_offset: f64,
    /// Standard deviation of the pressure sensor noise, Pa. Default 0.01 hPa.
    /// Mind that the lung-model reference turns measured pressure into flow
    /// through 1/R: with the paper's R = 1 hPa·s/L every 0.01 hPa of noise
    /// is 0.01 L/s of reference-flow noise.
    pub noise_p: f64,
    /// Seed of the sensor noise generator; equal seeds give equal runs.
    pub seed: u64,
    /// Transport delay of the actuator command, whole control steps.
    /// Default 1 (the PWM is updated one sample after it is computed).
    pub delay_steps: u32,
}

impl Default for RigParams {
    fn default() -> Self {
        Self {
            plant: PlantParams::default(),
            gravity: STANDARD_GRAVITY,
            virtual_enabled: false,
            virtual_force: 5.3,
            virtual_spring: 490.0,
            virtual_rest: 16.6e-3,
            friction: 2.0,
            stroke: 33e-3,
            margin: 2e-3,
            duty_limit: 1.0,
            noise_h: 0.02e-3,
            noise_flow: 0.005e-3,
            flow_offset: 0.001e-3,
            noise_p: 1.0,
            seed: 1,
            delay_steps: 1,
        }
    }
}

impl RigParams {
    /// The ideal rig: the nominal linear plant alone — no gravity, no virtual
    /// forces, no friction, no noise, no delay. End stops and the duty limit
    /// stay (they are geometry and electrics, not imperfections).
    pub fn ideal() -> Self {
        Self {
            gravity: 0.0,
            virtual_enabled: false,
            friction: 0.0,
            noise_h: 0.0,
            noise_flow: 0.0,
            flow_offset: 0.0,
            noise_p: 0.0,
            delay_steps: 0,
            ..Self::default()
        }
    }
    /// Lower edge of the working range (margin above the lower stop), m.
    pub fn h_min_safe(&self) -> f64 {
        self.margin
    }
    /// Upper edge of the working range (margin below the upper stop), m.
    pub fn h_max_safe(&self) -> f64 {
        self.stroke - self.margin
    }
}

/// One-compartment lung (14): p_aw = R·V̇ + V/C + p_mus. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LungParams {
    /// Airway resistance R, Pa·s/m³. Paper: 1.0 hPa·s/L = 1e5 Pa·s/m³.
    pub resistance: f64,
    /// Compliance C, m³/Pa. Paper: 1.5e-2 L/hPa = 1.5e-7 m³/Pa.
    pub compliance: f64,
}

impl Default for LungParams {
    fn default() -> Self {
        Self { resistance: 1e5, compliance: 1.5e-7 }
    }
}

/// Spontaneous breathing effort p_mus (15)–(17). SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EffortParams {
    /// Whether the muscles act at all (off: p_mus ≡ 0, a passive lung).
    pub enabled: bool,
    /// Amplitude p̂_mus, Pa. Paper: 10 hPa.
    pub amplitude: f64,
    /// Breathing rate f_mus, breaths per second (Hz). Paper: 15 /min.
    pub rate: f64,
    /// Inspiratory time T_i, s. Paper: 1.3 s.
    pub t_insp: f64,
    /// Expiratory time T_e, s. Paper: 1.5 s.
    pub t_exp: f64,
}

impl Default for EffortParams {
    fn default() -> Self {
        Self { enabled: true, amplitude: 1000.0, rate: 15.0 / 60.0, t_insp: 1.3, t_exp: 1.5 }
    }
}

/// A word that names none of the allowed choices of a text parameter
/// (`what` says which kind of choice, `allowed` lists the words).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{value}`: allowed are {}", .allowed.join(", "))]
pub struct UnknownName {
    pub what: &'static str,
    pub value: String,
    pub allowed: Vec<&'static str>,
}

/// Look `s` up in a table of (choice, name) pairs.
pub(crate) fn parse_name<T: Copy>(all: &[(T, &'static str)], what: &'static str, s: &str) -> Result<T, UnknownName> {
    all.iter().find(|(_, n)| *n == s).map(|(k, _)| *k).ok_or_else(|| UnknownName {
        what,
        value: s.to_string(),
        allowed: all.iter().map(|(_, n)| *n).collect(),
    })
}

/// `name()` and `parse()` of a choice enum from its `ALL` table of
/// (choice, name) pairs; `$what` names the kind of choice in errors.
macro_rules! choice_names {
    ($t:ty, $what:literal) => {
        impl $t {
            /// The name used in files, the FMU and on the command line.
            pub fn name(self) -> &'static str {
                Self::ALL.iter().find(|(k, _)| *k == self).map(|(_, n)| *n).unwrap_or("?")
            }
            /// Parse a name; the error lists the allowed names.
            pub fn parse(s: &str) -> Result<Self, $crate::params::UnknownName> {
                $crate::params::parse_name(&Self::ALL, $what, s)
            }
        }
    };
}
pub(crate) use choice_names;

/// Which controller closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's McFarlane–Glover H∞ loop-shaping controller (the
    /// headline of the paper's experiments, `experiment lung-model`/`replay`).
    Hinf,
    /// The same feedback plus the reference feed-forward through the nominal
    /// plant's inverse with friction compensation (two degrees of freedom,
    /// [`crate::control::feedforward`], docs/control-2dof.md). The default of
    /// `simulate`, the FMU and `run`: it passes every cell of the robustness
    /// table (README, issue 12) and its feedback loop is the paper's.
    #[serde(rename = "hinf-2dof")]
    Hinf2dof,
    /// `hinf-2dof` plus the learning across breaths: an iterative-learning
    /// feed-forward over the effort period ([`crate::control::learning`],
    /// docs/control-learning.md).
    #[serde(rename = "hinf-2dof-learn")]
    Hinf2dofLearn,
    /// The paper's discarded baseline: PI on the flow error only.
    Pi,
    /// No mechatronics: the measured flow equals the reference.
    Ideal,
}

choice_names!(ControllerKind, "controller");

impl ControllerKind {
    /// All kinds with their names, for parsing and help texts.
    pub const ALL: [(ControllerKind, &'static str); 5] = [
        (ControllerKind::Hinf, "hinf"),
        (ControllerKind::Hinf2dof, "hinf-2dof"),
        (ControllerKind::Hinf2dofLearn, "hinf-2dof-learn"),
        (ControllerKind::Pi, "pi"),
        (ControllerKind::Ideal, "ideal"),
    ];
    /// Whether the kind's feedback is the synthesized H∞ controller.
    pub fn is_hinf(self) -> bool {
        matches!(self, ControllerKind::Hinf | ControllerKind::Hinf2dof | ControllerKind::Hinf2dofLearn)
    }
    /// Whether the kind adds the reference feed-forward (`hinf-2dof`, `hinf-2dof-learn`).
    pub fn is_two_dof(self) -> bool {
        matches!(self, ControllerKind::Hinf2dof | ControllerKind::Hinf2dofLearn)
    }
}

/// How the reduced controller is obtained from the full-order one. Its
/// one spelling (configuration, command line, controller file) is
/// [`ReductionMethod::name`]: `matchdc`, `truncate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReductionMethod {
    /// Balanced truncation.
    Truncate,
    /// Balanced residualization, matching the DC gain (MATLAB `balred` default).
    MatchDc,
}

choice_names!(ReductionMethod, "reduction");

impl ReductionMethod {
    /// All methods with their names.
    pub const ALL: [(ReductionMethod, &'static str); 2] = [(ReductionMethod::MatchDc, "matchdc"), (ReductionMethod::Truncate, "truncate")];
}

/// Loop-shaping design inputs (12)–(13) and the PI baseline's gains. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlParams {
    pub kind: ControllerKind,
    /// Maximum height h_max of the scaling D_e (12), m. Paper: 0.035 m.
    pub h_scale: f64,
    /// Maximum flow V̇_max of the scaling D_e (12), m³/s. Paper: 1.8 L/s.
    pub flow_scale: f64,
    /// Height weight gain (13). Paper: 1.77 (5 dB).
    pub w_h_gain: f64,
    /// Height weight low-pass time constant (13), s. Paper: 80 s.
    pub w_h_tau: f64,
    /// Flow weight gain (13). Paper: 17.8 (25 dB).
    pub w_f_gain: f64,
    /// Flow weight zero time constant (13), s. Paper: 0.02 s.
    pub w_f_zero: f64,
    /// Flow weight pole time constant (13), s. Paper: 2.0 s.
    pub w_f_tau: f64,
    /// γ = factor·γ_min; 1 gives the optimal (order-five) controller.
    pub gamma_factor: f64,
    /// Order of the reduced controller (paper: 3); 0 keeps the full order.
    pub order: u32,
    /// Reduction method.
    pub reduction: ReductionMethod,
    /// PI baseline: proportional gain on the flow error, duty per m³/s.
    pub pi_kp: f64,
    /// PI baseline: integral gain on the flow error, duty per m³.
    pub pi_ki: f64,
    /// Feed-forward of the measured bellow pressure force p_bel·A (off by
    /// default: the paper leaves the pressure to the feedback loop;
    /// `hinf-2dof` always applies it).
    pub pressure_feedforward: bool,
    /// `hinf-2dof`: preview L of the reference feed-forward, steps (the
    /// actuator delay it compensates). Default 1, the rig's default delay.
    #[serde(default = "default_ff_lead")]
    pub ff_lead: u32,
    /// `hinf-2dof`: Coulomb friction estimate F̂_c compensated, N. Default
    /// 2 N, what `testlung experiment identification` with the friction fit
    /// recovers on the default rig (2.00 N); `identify --fit friction` writes
    /// it to params.toml.
    #[serde(default = "default_friction_comp")]
    pub friction_comp: f64,
    /// `hinf-2dof`: reference flow below which the friction compensation
    /// fades out linearly (the band around v = 0), m³/s. Default 0.02 L/s.
    #[serde(default = "default_friction_band")]
    pub friction_band: f64,
    /// `hinf-2dof`: lead τ_f of the friction compensation's direction, s:
    /// the compensation follows `v̄ + τ_f·v̇*` (the reference velocity τ_f
    /// ahead), so it is complete when the reference leaves rest. Default 0.
    #[serde(default)]
    pub friction_lead: f64,
    /// `hinf-2dof`: extra break-away force at an effort onset from rest, as
    /// a fraction of F̂_c, beyond what cancels the resting plate's preload
    /// (docs/control-2dof.md §3): the reference previews the onset, and from
    /// the step its flow leaves rest the compensation is the full F̂_c in the
    /// effort's direction (until the reference is through the band) plus the
    /// extra force `breakaway·F̂_c − breakaway_preload·P̂` latched at the
    /// onset (P̂ the estimated preload, clamped to ±F̂_c), faded out linearly
    /// over `breakaway_time`. Default 0: the preload cancel alone.
    #[serde(default = "default_breakaway")]
    pub breakaway: f64,
    /// `hinf-2dof`: the break-away window after an onset, s (0: off).
    #[serde(default = "default_breakaway_time")]
    pub breakaway_time: f64,
    /// `hinf-2dof`: the fraction of the resting plate's estimated preload
    /// (the net non-friction force on it by the nominal model, from the
    /// issued duty and the measured height and pressures) that the
    /// break-away cancels at an onset (docs/control-2dof.md §3; 0: the
    /// fixed break-away alone).
    #[serde(default = "default_breakaway_preload")]
    pub breakaway_preload: f64,
    /// `hinf-2dof`: the break-away also at the reversal of a spontaneous
    /// breath, the first step after the end of the inspiratory effort
    /// (docs/control-2dof.md §3): announced as an onset in the expiratory
    /// direction, unless the previewed reference is then still through the
    /// friction band upwards (the paper's p_mus steps at T_i; a ventilator
    /// still inflating). [`BreakawayReversal::Auto`]: for the effort shapes
    /// where it was measured to help.
    #[serde(default = "default_breakaway_reversal")]
    pub breakaway_reversal: BreakawayReversal,
    /// `hinf-2dof-learn`: learning gain γ of the ILC law
    /// `u_{j+1} = Q(u_j + γ z^n e_j)`, duty per m³/s of flow error
    /// ([`crate::control::learning`]).
    #[serde(default = "default_learn_gain")]
    pub learn_gain: f64,
    /// `hinf-2dof-learn`: lead n of the learning law, steps.
    #[serde(default = "default_learn_lead")]
    pub learn_lead: u32,
    /// `hinf-2dof-learn`: standard deviation σ of the zero-phase Gaussian
    /// Q-filter, s (0: Q = 1; −3 dB at √(ln 2)/(2πσ) Hz).
    #[serde(default = "default_learn_q_sigma")]
    pub learn_q_sigma: f64,
}

fn default_learn_gain() -> f64 {
    LEARN_GAIN_DEFAULT
}
fn default_learn_lead() -> u32 {
    LEARN_LEAD_DEFAULT
}
fn default_learn_q_sigma() -> f64 {
    LEARN_Q_SIGMA_DEFAULT
}
/// Default γ, duty per m³/s: 20 %/(L/s) (docs/control-learning.md §4).
pub const LEARN_GAIN_DEFAULT: f64 = 200.0;
/// Default n, steps.
pub const LEARN_LEAD_DEFAULT: u32 = 0;
/// Default σ, s.
pub const LEARN_Q_SIGMA_DEFAULT: f64 = 1e-2;

fn default_ff_lead() -> u32 {
    1
}
fn default_friction_comp() -> f64 {
    2.0
}
fn default_friction_band() -> f64 {
    0.02e-3
}
fn default_breakaway() -> f64 {
    BREAKAWAY_DEFAULT
}
fn default_breakaway_preload() -> f64 {
    BREAKAWAY_PRELOAD_DEFAULT
}
fn default_breakaway_reversal() -> BreakawayReversal {
    BreakawayReversal::Auto
}

/// Whether the `hinf-2dof` break-away acts at the reversal of a spontaneous
/// breath too ([`ControlParams::breakaway_reversal`], docs/control-2dof.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BreakawayReversal {
    /// For the effort shapes whose inspiratory effort ends on a plateau of
    /// p_mus, so that the plate turns from near rest: `continuous` and
    /// `trapezoid` (measured to lower the largest true-flow error; not for
    /// `fresnel`, whose plate is still moving when the effort ends and is
    /// overdriven by the break-away, nor `half-sine`, whose flow reverses at
    /// T_i/2, nor `paper`, whose p_mus steps at T_i).
    Auto,
    On,
    Off,
}

choice_names!(BreakawayReversal, "break-away at the reversal");

impl BreakawayReversal {
    pub const ALL: [(BreakawayReversal, &'static str); 3] =
        [(BreakawayReversal::Auto, "auto"), (BreakawayReversal::On, "on"), (BreakawayReversal::Off, "off")];

    /// Whether the break-away acts at the reversal for the effort `shape`.
    pub fn applies_to(self, shape: ShapeKind) -> bool {
        match self {
            BreakawayReversal::On => true,
            BreakawayReversal::Off => false,
            BreakawayReversal::Auto => matches!(shape, ShapeKind::Continuous | ShapeKind::Trapezoid),
        }
    }
}
fn default_breakaway_time() -> f64 {
    BREAKAWAY_TIME_DEFAULT
}
/// Default fraction of the estimated preload cancelled at an onset.
pub const BREAKAWAY_PRELOAD_DEFAULT: f64 = 1.0;
/// Default break-away fraction of F̂_c (docs/control-2dof.md §3).
pub const BREAKAWAY_DEFAULT: f64 = 0.0;
/// Default break-away window, s (the extra force fades out over it).
pub const BREAKAWAY_TIME_DEFAULT: f64 = 0.08;

impl Default for ControlParams {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Hinf2dof,
            h_scale: 0.035,
            flow_scale: 1.8e-3,
            w_h_gain: 1.77,
            w_h_tau: 80.0,
            w_f_gain: 17.8,
            w_f_zero: 0.02,
            w_f_tau: 2.0,
            gamma_factor: 1.0,
            order: 3,
            reduction: ReductionMethod::MatchDc,
            pi_kp: 0.3 / 1e-3,
            pi_ki: 3.0 / 1e-3,
            pressure_feedforward: false,
            ff_lead: default_ff_lead(),
            friction_comp: default_friction_comp(),
            friction_band: default_friction_band(),
            friction_lead: 0.0,
            breakaway: default_breakaway(),
            breakaway_time: default_breakaway_time(),
            breakaway_preload: default_breakaway_preload(),
            breakaway_reversal: default_breakaway_reversal(),
            learn_gain: LEARN_GAIN_DEFAULT,
            learn_lead: LEARN_LEAD_DEFAULT,
            learn_q_sigma: LEARN_Q_SIGMA_DEFAULT,
        }
    }
}

/// Where the reference flow comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlowSource {
    /// The lung model (14)–(17) driven by the measured airway pressure.
    LungModel,
    /// A recorded flow replayed from a CSV file.
    Replay,
}

choice_names!(FlowSource, "source");

impl FlowSource {
    /// All sources with their names.
    pub const ALL: [(FlowSource, &'static str); 2] = [(FlowSource::LungModel, "lung-model"), (FlowSource::Replay, "replay")];
}

/// Reference settings: flow source, replay file and the height schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceParams {
    pub source: FlowSource,
    /// CSV file with columns time (s) and flow; empty when not replaying.
    pub replay_file: String,
    /// Whether the replay file's flow column is in L/min (else L/s).
    pub replay_lpm: bool,
    /// Scale applied to the recorded flow. Paper: 1/3.
    pub replay_scale: f64,
    /// Start of the replayed window in the recording, s.
    pub replay_start: f64,
    /// Length of the replayed window, s (0 = to the end of the recording).
    pub replay_length: f64,
    /// Whether the replay starts again at the end of the window.
    pub replay_loop: bool,
    /// Height set-point schedule: (time s, h* m), piecewise constant, sorted.
    pub h_schedule: Vec<(f64, f64)>,
    /// Highest airway pressure a ventilator will apply, Pa (0: only the
    /// constant `sim.p_aw`), for the volume check before a run.
    #[serde(default)]
    pub p_aw_max: f64,
    /// A volume-controlled ventilator's set tidal volume, m³ (0: the
    /// ventilator is pressure-controlled, or none): the volume check applies
    /// the pressure that delivers it, at most `p_aw_max` ([`crate::sizing`]).
    #[serde(default)]
    pub vt_set: f64,
    /// Refuse a patient the rig cannot hold before the run (off: run and
    /// let the rig report its end stops).
    #[serde(default = "yes")]
    pub volume_check: bool,
    /// Plate placement for the breath ([`crate::sizing`]).
    #[serde(default = "fixed")]
    pub placement: crate::sizing::Placement,
}

fn yes() -> bool {
    true
}

fn fixed() -> crate::sizing::Placement {
    crate::sizing::Placement::Fixed
}

impl Default for ReferenceParams {
    fn default() -> Self {
        Self {
            source: FlowSource::LungModel,
            replay_file: String::new(),
            replay_lpm: false,
            replay_scale: 1.0 / 3.0,
            replay_start: 0.0,
            replay_length: 0.0,
            replay_loop: true,
            h_schedule: vec![(0.0, 16.6e-3)],
            p_aw_max: 0.0,
            vt_set: 0.0,
            volume_check: true,
            placement: crate::sizing::Placement::Fixed,
        }
    }
}

/// Waveform of the spontaneous effort (see [`crate::patient::effort`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeKind {
    /// The paper's (15)–(17), with its step back to 0 at T_i + T_e.
    Paper,
    /// (15), then a relaxation that reaches 0 at T_i + T_e without a step.
    Continuous,
    /// −p̂·sin(π t/T_i) on (0, T_i].
    HalfSine,
    /// Linear rise, hold, linear release, in fractions of the breath.
    Trapezoid,
    /// RC charge/discharge (Fresnel et al. 2014), set by the rate and P0.1.
    Fresnel,
}

choice_names!(ShapeKind, "effort shape");

impl ShapeKind {
    pub const ALL: [(ShapeKind, &'static str); 5] = [
        (ShapeKind::Paper, "paper"),
        (ShapeKind::Continuous, "continuous"),
        (ShapeKind::HalfSine, "half-sine"),
        (ShapeKind::Trapezoid, "trapezoid"),
        (ShapeKind::Fresnel, "fresnel"),
    ];
}

/// Elastic law of compartment 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ComplianceModel {
    /// V = C·P (the paper's).
    Linear,
    /// Venegas: V = a + b/(1 + e^{−(P−c)/d}).
    Sigmoid,
}

choice_names!(ComplianceModel, "compliance model");

impl ComplianceModel {
    pub const ALL: [(ComplianceModel, &'static str); 2] = [(ComplianceModel::Linear, "linear"), (ComplianceModel::Sigmoid, "sigmoid")];
}

/// The patient beyond the paper's lung (14)–(17): the library of
/// [`crate::patient`] as flat, table-friendly fields (SI). With every field
/// at its default the patient *is* the paper's lung and the run uses
/// [`crate::lung::Lung`]; [`crate::patient::table`] converts both ways.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientParams {
    /// Name of the preset the patient fields were last set from ("paper":
    /// the paper's lung). Setting it rewrites every patient field.
    pub preset: String,
    /// Rohrer K2 of inspiration, Pa·s²/m⁶ (0 = linear; K1 is `lung.resistance`).
    pub k2: f64,
    /// Expiratory K1, Pa·s/m³; 0 = the same law as inspiration.
    pub resistance_exp: f64,
    /// Expiratory K2, Pa·s²/m⁶ (used when `resistance_exp` > 0).
    pub k2_exp: f64,
    /// Endotracheal tube inner diameter, m (0 = no tube).
    pub tube_id: f64,
    pub compliance_model: ComplianceModel,
    /// Venegas a (m³), b (m³), c (Pa), d (Pa) of compartment 1.
    pub sigmoid_a: f64,
    pub sigmoid_b: f64,
    pub sigmoid_c: f64,
    pub sigmoid_d: f64,
    /// 1 or 2 compartments.
    pub compartments: u32,
    /// Compartment resistances R_1, R_2 (Pa·s/m³; R_1 may be 0 with one
    /// compartment) and the second compartment's compliance (m³/Pa).
    pub resistance_1: f64,
    pub resistance_2: f64,
    pub compliance_2: f64,
    pub shape: ShapeKind,
    /// Trapezoid rise, hold and release, fractions of the breath period.
    pub rise: f64,
    pub hold: f64,
    pub release: f64,
    /// Fresnel: occlusion pressure P0.1, Pa.
    pub p01: f64,
    /// Breath-to-breath coefficients of variation (0 = off) and their seed.
    pub cv_rate: f64,
    pub cv_amplitude: f64,
    pub variability_seed: u64,
    /// Every `sigh_every`-th breath (0 = never) has `sigh_factor`·p̂.
    pub sigh_every: u32,
    pub sigh_factor: f64,
    /// Every `cough_every`-th breath (0 = never) a cough pulse (Pa, s).
    pub cough_every: u32,
    pub cough_amplitude: f64,
    pub cough_duration: f64,
    /// After every `apnea_every` breaths (0 = never) an apnea of `apnea_duration` s.
    pub apnea_every: u32,
    pub apnea_duration: f64,
}

impl Default for PatientParams {
    fn default() -> Self {
        Self {
            preset: "paper".into(),
            k2: 0.0,
            resistance_exp: 0.0,
            k2_exp: 0.0,
            tube_id: 0.0,
            compliance_model: ComplianceModel::Linear,
            sigmoid_a: -0.04e-3,
            sigmoid_b: 1.2e-3,
            sigmoid_c: 2000.0,
            sigmoid_d: 600.0,
            compartments: 1,
            resistance_1: 0.0,
            resistance_2: 2e6,
            compliance_2: 2e-7,
            shape: ShapeKind::Paper,
            rise: 0.3,
            hold: 0.1,
            release: 0.2,
            p01: 200.0,
            cv_rate: 0.0,
            cv_amplitude: 0.0,
            variability_seed: 1,
            sigh_every: 0,
            sigh_factor: 2.0,
            cough_every: 0,
            cough_amplitude: 5000.0,
            cough_duration: 0.3,
            apnea_every: 0,
            apnea_duration: 10.0,
        }
    }
}

/// The size of the virtual rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RigSize {
    /// The paper's hardware: A = 124 cm², 33 mm stroke, 0.36 L usable.
    Paper,
    /// A larger *virtual* rig for adult patients (not the paper's hardware):
    /// area ×2 and stroke ×2 (1.54 L usable), see [`RigSize::apply`].
    Adult,
}

choice_names!(RigSize, "rig size");

impl RigSize {
    pub const ALL: [(RigSize, &'static str); 2] = [(RigSize::Paper, "paper"), (RigSize::Adult, "adult")];
    /// Area scale s_A and stroke scale s_h against the paper's rig.
    pub fn scales(self) -> (f64, f64) {
        match self {
            RigSize::Paper => (1.0, 1.0),
            RigSize::Adult => (2.0, 2.0),
        }
    }
    /// Set the true rig, the design model, the controller's height scaling,
    /// the virtual-spring rest and the height schedule for this size, from
    /// the paper's values. The adult rig keeps the paper rig's dynamics *in
    /// volume coordinates*: with x = A·h the bellow obeys
    /// (m/A²)ẍ + (d/A²)ẋ + (k/A²)x = (K_vc V/R)/A·u − p, so m, d and k scale
    /// with s_A² and the force constant with s_A, and the duty-to-flow
    /// transfer function is the paper's exactly; the stroke scales with
    /// s_h, the working range and h* with it.
    pub fn apply(self, p: &mut Params) {
        let (sa, sh) = self.scales();
        let base = PlantParams::default();
        let scaled = PlantParams {
            mass: base.mass * sa * sa,
            damping: base.damping * sa * sa,
            stiffness: base.stiffness * sa * sa,
            area: base.area * sa,
            force_constant: base.force_constant * sa,
            ..base
        };
        let rig0 = RigParams::default();
        p.plant = scaled;
        p.rig.plant = scaled;
        p.rig.stroke = rig0.stroke * sh;
        p.rig.virtual_rest = rig0.virtual_rest * sh;
        p.control.h_scale = ControlParams::default().h_scale * sh;
        p.reference.h_schedule = vec![(0.0, rig0.virtual_rest * sh)];
        p.rig_size = self;
    }
}

/// What the rig monitor calls "cannot follow" (docs/patients.md §12).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonitorParams {
    /// Flow error |V̇* − V̇| above which the rig is not tracking, m³/s.
    /// Default 0.1 L/s (6 L/min: three times a 2 L/min flow trigger, and
    /// more than 3× the paper's whole-run RMSE of 0.03 L/s).
    pub flow_error: f64,
    /// How long the error must last to count, s. Default 50 ms.
    pub flow_error_time: f64,
    /// Breath segmentation of the on-line analysis (docs/ventilation.md):
    /// flow (default; spontaneous breathing at constant pressure too) or
    /// pressure (the ventilator's cycles).
    #[serde(default)]
    pub breath_segment: crate::ventilation::SegmentOn,
    /// Tidal volume error per reference cycle above which the rig did not
    /// deliver the patient's volume ([`crate::volume_follow`]), fraction.
    /// Default 0.10.
    #[serde(default = "default_volume_error")]
    pub volume_error: f64,
    /// The absolute floor of that criterion, m³: a cycle fails only when its
    /// volume misses by more than this too, and a cycle whose reference
    /// excursion is below it is not scored. Default 0.5 mL.
    #[serde(default = "default_volume_floor")]
    pub volume_floor: f64,
    /// The coupled ventilator's set or backup rate for the on-line analysis,
    /// 1/s (0: not known; `simulate --ventilator` sets it from
    /// `ventilator.rate`): an untriggered breath at that interval is
    /// mandatory, not an auto-trigger (docs/ventilation.md § Asynchrony).
    #[serde(default)]
    pub backup_rate: f64,
    /// The on-line analysis' flow rule (docs/ventilation.md § Breaths): a
    /// candidate inspiration starts at a flow above this, m³/s. Default
    /// 0.05 L/s; a patient preset sets its own ([`crate::patient::presets`]:
    /// a preterm's whole inspiration stays below 0.05 L/s).
    #[serde(default = "default_breath_flow")]
    pub breath_flow_on: f64,
    /// An inspiration ends at a flow below −this, m³/s. Default 0.05 L/s; a
    /// preset sets its own.
    #[serde(default = "default_breath_flow")]
    pub breath_flow_off: f64,
    /// A candidate inspiration is a breath once it has inspired this, m³.
    /// Default 0.5 mL.
    #[serde(default = "default_breath_min_volume")]
    pub breath_min_volume: f64,
}

fn default_breath_flow() -> f64 {
    crate::ventilation::Thresholds::default().flow_on
}
fn default_breath_min_volume() -> f64 {
    crate::ventilation::Thresholds::default().min_insp_volume
}

fn default_volume_error() -> f64 {
    0.10
}
fn default_volume_floor() -> f64 {
    0.5e-6
}

impl MonitorParams {
    /// The on-line analysis' thresholds: the defaults with the run's
    /// segmentation, the ventilator's mandatory rate and the flow rule's
    /// keys (docs/ventilation.md § Thresholds).
    pub fn thresholds(&self) -> crate::ventilation::Thresholds {
        crate::ventilation::Thresholds {
            segment_on: self.breath_segment,
            backup_rate: self.backup_rate,
            flow_on: self.breath_flow_on,
            flow_off: self.breath_flow_off,
            min_insp_volume: self.breath_min_volume,
            ..crate::ventilation::Thresholds::default()
        }
    }
}

impl Default for MonitorParams {
    fn default() -> Self {
        Self {
            flow_error: 0.1e-3,
            flow_error_time: 0.05,
            breath_segment: crate::ventilation::SegmentOn::Flow,
            volume_error: default_volume_error(),
            volume_floor: default_volume_floor(),
            backup_rate: 0.0,
            breath_flow_on: default_breath_flow(),
            breath_flow_off: crate::ventilation::Thresholds::default().flow_off,
            breath_min_volume: default_breath_min_volume(),
        }
    }
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Control and integration step Ts, s. Default 1 ms; 0.1 ms allowed.
    pub ts: f64,
    /// Run length, s.
    pub duration: f64,
    /// Constant airway pressure of the stand-alone experiment, Pa. Paper: 5 hPa.
    pub p_aw: f64,
    /// Initial plate height, m; 0 (the lower end stop, never a sensible
    /// start) means "at the first set-point h*(0)".
    pub h_start: f64,
    /// Every how many steps a row goes to trace.csv (1 = all, 0 = no
    /// trace.csv). The metrics and plots use every step regardless.
    #[serde(default = "one")]
    pub trace_every: u64,
}

fn one() -> u64 {
    1
}

impl Default for SimParams {
    fn default() -> Self {
        Self { ts: 1e-3, duration: 300.0, p_aw: 500.0, h_start: 0.0, trace_every: 1 }
    }
}

/// All parameters of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// The nominal design model (used for synthesis and feed-forward).
    pub plant: PlantParams,
    /// The simulated hardware.
    pub rig: RigParams,
    pub lung: LungParams,
    pub effort: EffortParams,
    /// The patient library's fields beyond (14)–(17).
    pub patient: PatientParams,
    /// Which virtual rig `rig` and `plant` were last sized as.
    pub rig_size: RigSize,
    pub monitor: MonitorParams,
    /// Scenario file ([`crate::scenario`]); empty = none.
    #[serde(default)]
    pub scenario: String,
    pub control: ControlParams,
    pub reference: ReferenceParams,
    pub sim: SimParams,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            plant: PlantParams::default(),
            rig: RigParams::default(),
            lung: LungParams::default(),
            effort: EffortParams::default(),
            patient: PatientParams::default(),
            rig_size: RigSize::Paper,
            monitor: MonitorParams::default(),
            scenario: String::new(),
            control: ControlParams::default(),
            reference: ReferenceParams::default(),
            sim: SimParams::default(),
        }
    }
}
