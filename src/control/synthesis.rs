//! The whole controller synthesis of the test lung, from parameters to the
//! sampled controller that runs in the loop, plus its file format.
//!
//! [`synthesize`]: nominal plant (6)–(9) → weights (12)–(13) → McFarlane–Glover
//! design ([`super::loopshaping`]) → balanced reduction ([`super::reduction`])
//! → Tustin discretization at the control step → [`DiscreteController`].
//! All controllers handed out take `e = r − y` (h in m, flow in m³/s) and
//! return the duty (negative feedback).
//!
//! [`controller_toml`] / [`load_controller_toml`] write and read the
//! controller file of `testlung synthesize` / `simulate --controller-file`.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::discrete::{DiscreteController, DiscreteError, MAX_ORDER};
use super::loopshaping::{self, ErrorController, LoopShapingDesign, LoopShapingError};
use super::lti::{DiscreteStateSpace, LtiError, StateSpace, C64};
use super::reduction::{self, Order, ReductionError};
use crate::params::{ControlParams, PlantParams, ReductionMethod};
use crate::plant::nominal_model;

/// Failure of the synthesis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthesisError {
    #[error("loop-shaping design: {0}")]
    Design(#[from] LoopShapingError),
    #[error("controller reduction: {0}")]
    Reduction(#[from] ReductionError),
    #[error("state-space operation: {0}")]
    Lti(#[from] LtiError),
    #[error("sampled controller: {0}")]
    Discrete(#[from] DiscreteError),
    #[error("invalid input: {0}")]
    Input(String),
}

/// Everything the synthesis produces. Controllers are in the `e = r − y`
/// convention (see [`ErrorController`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesis {
    /// The loop-shaping design: γ_min, γ, ε, ARE residuals, κ(X), the shaped
    /// plant `G_s = W2·G` and the full-order controller (`design.controller`).
    pub design: LoopShapingDesign,
    /// Hankel singular values of (the stable part of) the full controller.
    pub hsv: Vec<f64>,
    /// Unstable controller modes (kept by the reduction).
    pub unstable_modes: usize,
    /// The nominal plant `G` (u → (h, V̇)), SI.
    pub plant: StateSpace,
    /// The output weight `W2` of (13).
    pub w2: StateSpace,
    /// Reduced continuous controller (equal to the full one for order 0).
    pub reduced: ErrorController,
    /// Reduction method used.
    pub method: ReductionMethod,
    /// The reduced controller discretized by Tustin at `ts`.
    pub discrete: DiscreteController,
    /// Control step, s.
    pub ts: f64,
}

/// The nominal plant (6)–(9) as a dynamic state-space system, SI units,
/// positive B (docs/design.md §2.2): `x = (h, ḣ)`, `y = (h, V̇)`, input the duty.
pub fn plant_ss(p: &PlantParams) -> StateSpace {
    let m = nominal_model(p);
    StateSpace {
        a: DMatrix::from_fn(2, 2, |i, j| m.a[(i, j)]),
        b: DMatrix::from_fn(2, 1, |i, _| m.b[i]),
        c: DMatrix::from_fn(2, 2, |i, j| m.c[(i, j)]),
        d: DMatrix::from_fn(2, 1, |i, _| m.d[i]),
    }
}

/// Convert a 2-input, 1-output discrete system into the fixed-size
/// [`DiscreteController`] run in the loop.
pub fn to_discrete_controller(k: &DiscreteStateSpace) -> Result<DiscreteController, SynthesisError> {
    if k.b.ncols() != 2 || k.c.nrows() != 1 {
        return Err(SynthesisError::Input(format!(
            "controller must have 2 inputs and 1 output, has {} and {}",
            k.b.ncols(),
            k.c.nrows()
        )));
    }
    let n = k.order();
    let a: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| k.a[(i, j)]).collect()).collect();
    let b: Vec<[f64; 2]> = (0..n).map(|i| [k.b[(i, 0)], k.b[(i, 1)]]).collect();
    let c: Vec<f64> = (0..n).map(|j| k.c[(0, j)]).collect();
    Ok(DiscreteController::new(&a, &b, &c, [k.d[(0, 0)], k.d[(0, 1)]], k.ts)?)
}

/// Synthesize the H∞ loop-shaping controller of the test lung.
///
/// `plant`: design model; `control`: weights (12)–(13), `gamma_factor ≥ 1`,
/// reduced `order` (0 = keep the full order) and reduction method; `ts`:
/// control step in s (> 0). Returns γ_min, γ, ε, the full and reduced
/// continuous controllers, the Hankel singular values and the Tustin-sampled
/// reduced controller.
///
/// Errors: [`SynthesisError::Input`] for a non-positive `ts` or a controller
/// order above [`MAX_ORDER`]; design, reduction and discretization failures.
pub fn synthesize(plant: &PlantParams, control: &ControlParams, ts: f64) -> Result<Synthesis, SynthesisError> {
    if !(ts > 0.0 && ts.is_finite()) {
        return Err(SynthesisError::Input(format!("control step {ts} s must be positive")));
    }
    let g = plant_ss(plant);
    let w2 = loopshaping::output_weight(control)?;
    let w1 = StateSpace::gain(DMatrix::identity(1, 1));
    let design = loopshaping::design(&g, &w1, &w2, control.gamma_factor)?;
    let full = design.controller.ss();
    let (reduced, hsv, unstable) = if control.order == 0 || control.order as usize >= full.order() {
        let hsv = match reduction::stable_unstable_split(full) {
            Ok((s, _)) => s.hankel_singular_values().unwrap_or_default(),
            Err(_) => Vec::new(),
        };
        (full.clone(), hsv, 0)
    } else {
        let r = reduction::balanced_reduce(full, Order::Fixed(control.order as usize), control.reduction)?;
        (r.sys, r.hsv, r.unstable)
    };
    if reduced.order() > MAX_ORDER {
        return Err(SynthesisError::Input(format!(
            "controller order {} exceeds the sampled controller's maximum {MAX_ORDER}",
            reduced.order()
        )));
    }
    let kd = reduced.c2d_tustin(ts, None)?;
    let discrete = to_discrete_controller(&kd)?;
    Ok(Synthesis {
        hsv,
        unstable_modes: unstable,
        plant: g,
        w2,
        reduced: ErrorController::from_error_convention(reduced),
        method: control.reduction,
        discrete,
        ts,
        design,
    })
}

// ---------------------------------------------------------------------------
// Closed-loop analysis
// ---------------------------------------------------------------------------

/// Closed loop `y = G K (r − y)` of a plant and an error-convention
/// controller; returns the system r → y (state (x_K, x_G)).
pub fn closed_loop(g: &StateSpace, k: &ErrorController) -> Result<StateSpace, LtiError> {
    let l = k.ss().series(g)?;
    l.feedback(&StateSpace::gain(DMatrix::identity(g.outputs(), g.outputs())), true)
}

/// Closed loop of the sampled plant (ZOH at `k.ts`, optional transport delay
/// of `delay` samples on the duty) with a sampled controller
/// (`x[k+1] = A x + B e`, `u = C x + D e`, `e = r − y`). Returns r → y.
pub fn closed_loop_discrete(g: &StateSpace, k: &DiscreteController, delay: usize) -> Result<DiscreteStateSpace, SynthesisError> {
    let ts = k.ts;
    let (a, b, c, d) = k.matrices();
    let n = k.order();
    let kd = DiscreteStateSpace {
        a: DMatrix::from_fn(n, n, |i, j| a[i][j]),
        b: DMatrix::from_fn(n, 2, |i, j| b[i][j]),
        c: DMatrix::from_fn(1, n, |_, j| c[j]),
        d: DMatrix::from_fn(1, 2, |_, j| d[j]),
        ts,
    };
    let gd = g.c2d_zoh(ts)?;
    let path = kd.series(&DiscreteStateSpace::delay(1, delay, ts))?.series(&gd)?;
    let id = DiscreteStateSpace {
        a: DMatrix::zeros(0, 0),
        b: DMatrix::zeros(0, 2),
        c: DMatrix::zeros(2, 0),
        d: DMatrix::identity(2, 2),
        ts,
    };
    Ok(path.feedback(&id, true)?)
}

/// Stability margins of a SISO loop gain `L(jω)` (negative feedback, 1 + L).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margins {
    /// Every gain crossover |L| = 1: (ω rad/s, phase margin in degrees,
    /// ∠L in degrees). ∠L is wrapped to (−180°, 180°] and the margin is its
    /// distance to ±180°, `180° − |∠L|` (phase lag for ∠L < 0, lead for ∠L > 0).
    pub gain_crossovers: Vec<(f64, f64, f64)>,
    /// Every phase crossover ∠L = −180°: (ω rad/s, gain margin 1/|L| in dB).
    pub phase_crossovers: Vec<(f64, f64)>,
}

/// Find all gain and phase crossovers of `l(ω)` on `[w_lo, w_hi]` rad/s by a
/// logarithmic scan (`points` samples) and bisection refinement of each
/// sign change. Crossovers closer than the grid spacing may merge.
pub fn margins<F>(l: F, w_lo: f64, w_hi: f64, points: usize) -> Result<Margins, LtiError>
where
    F: Fn(f64) -> Result<C64, LtiError>,
{
    let ws: Vec<f64> = (0..points)
        .map(|k| w_lo * (w_hi / w_lo).powf(k as f64 / (points - 1) as f64))
        .collect();
    let mag = |w: f64| -> Result<f64, LtiError> { Ok(l(w)?.norm().ln()) };
    let im = |w: f64| -> Result<f64, LtiError> { Ok(l(w)?.im) };
    let bisect = |f: &dyn Fn(f64) -> Result<f64, LtiError>, mut a: f64, mut b: f64| -> Result<f64, LtiError> {
        let mut fa = f(a)?;
        for _ in 0..80 {
            let m = (a * b).sqrt();
            let fm = f(m)?;
            if (fm > 0.0) == (fa > 0.0) {
                a = m;
                fa = fm;
            } else {
                b = m;
            }
            if b / a - 1.0 < 1e-13 {
                break;
            }
        }
        Ok((a * b).sqrt())
    };
    let mut out = Margins { gain_crossovers: Vec::new(), phase_crossovers: Vec::new() };
    let mut prev: Option<(f64, f64, f64)> = None;
    for &w in &ws {
        let v = l(w)?;
        let (lm, li) = (v.norm().ln(), v.im);
        if let Some((wp, pm, pi)) = prev {
            if (lm > 0.0) != (pm > 0.0) {
                let wc = bisect(&mag, wp, w)?;
                let phase = l(wc)?.arg().to_degrees();
                out.gain_crossovers.push((wc, 180.0 - phase.abs(), phase));
            }
            if (li > 0.0) != (pi > 0.0) {
                let wc = bisect(&im, wp, w)?;
                let lc = l(wc)?;
                if lc.re < 0.0 {
                    out.phase_crossovers.push((wc, -20.0 * lc.norm().log10()));
                }
            }
        }
        prev = Some((w, lm, li));
    }
    Ok(out)
}

/// Loop gain at the plant input, `L_u(s) = K(s) G(s)` (break at u).
pub fn input_loop(g: &StateSpace, k: &ErrorController, w: f64) -> Result<C64, LtiError> {
    let gv = g.freq_resp(w)?;
    let kv = k.ss().freq_resp(w)?;
    Ok((kv * gv)[(0, 0)])
}

/// Loop gain of the flow channel with the height loop closed:
/// `L_f = G_f K_f / (1 + K_h G_h)`.
pub fn flow_loop(g: &StateSpace, k: &ErrorController, w: f64) -> Result<C64, LtiError> {
    let gv = g.freq_resp(w)?;
    let kv = k.ss().freq_resp(w)?;
    let one = C64::new(1.0, 0.0);
    Ok(gv[(1, 0)] * kv[(0, 1)] / (one + kv[(0, 0)] * gv[(0, 0)]))
}

/// Which plant parameter is varied in [`stability_range`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Varied {
    Mass,
    Damping,
    Stiffness,
}

fn varied(plant: &PlantParams, which: Varied, f: f64) -> PlantParams {
    let mut p = *plant;
    match which {
        Varied::Mass => p.mass *= f,
        Varied::Damping => p.damping *= f,
        Varied::Stiffness => p.stiffness *= f,
    }
    p
}

/// Connected interval of factors around 1 within `[1e-3, 1e3]` where
/// `stable(f)` holds: coarse logarithmic scan outward from 1, then bisection
/// of the first change to 1e-6 relative. `None` if `stable(1)` is false.
fn range_of<E>(stable: impl Fn(f64) -> Result<bool, E>) -> Result<Option<(f64, f64)>, E> {
    if !stable(1.0)? {
        return Ok(None);
    }
    let edge = |limit: f64| -> Result<f64, E> {
        let (mut good, mut bad) = (1.0f64, None);
        for k in 1..=60 {
            let f = limit.powf(k as f64 / 60.0);
            if !stable(f)? {
                bad = Some(f);
                break;
            }
            good = f;
        }
        let Some(mut bad) = bad else { return Ok(limit) };
        for _ in 0..60 {
            let m = (good * bad).sqrt();
            if stable(m)? {
                good = m;
            } else {
                bad = m;
            }
            if (bad / good).ln().abs() < 1e-6 {
                break;
            }
        }
        Ok(good)
    };
    Ok(Some((edge(1e-3)?, edge(1e3)?)))
}

/// Range of factors `[lo, hi]` ⊂ `[1e-3, 1e3]` around 1 by which one of
/// m, d, k may be multiplied (others nominal) while the continuous closed
/// loop of the true plant with the fixed controller `k` stays stable.
/// Returns `None` if the nominal loop itself is unstable; a bound equal to
/// the search limit means "stable up to there".
pub fn stability_range(plant: &PlantParams, k: &ErrorController, which: Varied) -> Result<Option<(f64, f64)>, LtiError> {
    range_of(|f| closed_loop(&plant_ss(&varied(plant, which, f)), k)?.is_stable())
}

/// As [`stability_range`] for the sampled loop: ZOH plant, the sampled
/// controller and a transport delay of `delay` samples.
pub fn stability_range_sampled(
    plant: &PlantParams,
    k: &DiscreteController,
    delay: usize,
    which: Varied,
) -> Result<Option<(f64, f64)>, SynthesisError> {
    range_of(|f| Ok(closed_loop_discrete(&plant_ss(&varied(plant, which, f)), k, delay)?.is_stable()?))
}

// ---------------------------------------------------------------------------
// Controller file
// ---------------------------------------------------------------------------

/// A continuous state-space block of the controller file (row-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatrixBlock {
    pub order: usize,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    pub d: Vec<Vec<f64>>,
}

impl MatrixBlock {
    fn from_ss(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>) -> Self {
        let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> { (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect() };
        Self { order: a.nrows(), a: rows(a), b: rows(b), c: rows(c), d: rows(d) }
    }
    /// As a continuous state-space system (checks shapes).
    pub fn to_ss(&self) -> Result<StateSpace, LtiError> {
        let n = self.order;
        let p = self.d.len();
        let m = self.d.first().map(|r| r.len()).unwrap_or(0);
        let mat = |v: &Vec<Vec<f64>>, r: usize, c: usize, name: &str| -> Result<DMatrix<f64>, LtiError> {
            if v.len() != r || v.iter().any(|row| row.len() != c) {
                return Err(LtiError::Shape(format!("{name} must be {r}×{c}")));
            }
            Ok(DMatrix::from_fn(r, c, |i, j| v[i][j]))
        };
        StateSpace::new(mat(&self.a, n, n, "a")?, mat(&self.b, n, m, "b")?, mat(&self.c, p, n, "c")?, mat(&self.d, p, m, "d")?)
    }
}

/// The sampled controller block of the file: `x⁺ = A x + B e`, `u = C x + D e`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscreteBlock {
    /// Control step, s.
    pub ts: f64,
    /// Discretization method ("tustin").
    pub method: String,
    pub order: usize,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<[f64; 2]>,
    pub c: Vec<f64>,
    pub d: [f64; 2],
}

/// Design summary of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignBlock {
    pub gamma_min: f64,
    pub gamma: f64,
    pub epsilon: f64,
    pub hankel_singular_values: Vec<f64>,
    pub full_order: usize,
    pub reduced_order: usize,
    pub reduction: ReductionMethod,
    /// Input/output convention of every controller block.
    pub convention: String,
}

/// The `format` line of a controller file: names the layout and its version.
pub const CONTROLLER_FORMAT: &str = "testlung-controller/1";

/// The `units` line of a controller file.
pub const CONTROLLER_UNITS: &str = "SI throughout: h in m, flow in m^3/s, time in s, duty 1 = 100 %; \
[design_plant_si] and [control_design_si] hold the design inputs in SI (kg, N.s/m, N/m, m2, N/A, V, Ohm, m, m^3/s, s, \
duty per m^3/s, duty per m^3), not in the clinical units of a configuration file";

/// The controller file written by `testlung synthesize` (format
/// [`CONTROLLER_FORMAT`]). Every number is SI; the design inputs sit in
/// `[design_plant_si]` and `[control_design_si]`, names no configuration
/// file uses (configurations hold `[plant]`/`[control]` in clinical units),
/// so neither file can be taken for the other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerFile {
    /// [`CONTROLLER_FORMAT`].
    pub format: String,
    /// [`CONTROLLER_UNITS`].
    pub units: String,
    pub design: DesignBlock,
    pub discrete: DiscreteBlock,
    pub continuous_full: MatrixBlock,
    pub continuous_reduced: MatrixBlock,
    /// The nominal design plant, SI (as `PlantParams`).
    #[serde(rename = "design_plant_si")]
    pub plant: PlantParams,
    /// The design inputs (weights, scalings, order, reduction), SI (as `ControlParams`).
    #[serde(rename = "control_design_si")]
    pub control: ControlParams,
}

/// Error reading a controller file. The messages do not name the file:
/// the caller does, once (`controller file PATH: …`).
#[derive(Debug, thiserror::Error)]
pub enum ControllerFileError {
    #[error("not valid TOML of the controller file layout: {0}")]
    Parse(String),
    #[error("{0}")]
    Invalid(String),
    #[error(
        "not a controller file of format {CONTROLLER_FORMAT}: {found}; files written before format 1 are not read, \
         re-create it with `testlung synthesize`"
    )]
    Format { found: String },
    #[error(
        "not a controller file of format {CONTROLLER_FORMAT}: it has the sections [{}] of a configuration file \
         (clinical units); pass it with --config, or give the controller.toml written by `testlung synthesize`",
        .sections.join("], [")
    )]
    Configuration { sections: Vec<String> },
    #[error("{0}")]
    Discrete(#[from] DiscreteError),
    /// A design input outside the configuration's range (named by its
    /// configuration key, in the configuration's unit).
    #[error("[design_plant_si]/[control_design_si] (checked as the configuration keys): {0}")]
    DesignInput(#[from] crate::variables::VariableError),
    /// The sampled controller does not stabilize its own design plant.
    #[error(
        "the sampled loop of [discrete] with the design plant [design_plant_si] and {delay} step(s) \
         of actuator delay is unstable: spectral radius {} (must be < 1)", crate::units::fmt_edge(*.rho)
    )]
    Unstable { delay: usize, rho: f64 },
}

/// Convention string stored in controller files.
pub const CONVENTION: &str = "input e = r - y (h [m], flow [m^3/s]), output duty u (1 = 100 %), negative feedback";

/// Serialize a synthesis (with its design inputs) as the controller TOML.
pub fn controller_toml(s: &Synthesis, plant: &PlantParams, control: &ControlParams) -> Result<String, ControllerFileError> {
    let (a, b, c, d) = s.discrete.matrices();
    let f = s.design.controller.ss();
    let r = s.reduced.ss();
    let file = ControllerFile {
        format: CONTROLLER_FORMAT.into(),
        units: CONTROLLER_UNITS.into(),
        design: DesignBlock {
            gamma_min: s.design.gamma_min,
            gamma: s.design.gamma,
            epsilon: s.design.epsilon,
            hankel_singular_values: s.hsv.clone(),
            full_order: f.order(),
            reduced_order: r.order(),
            reduction: s.method,
            convention: CONVENTION.into(),
        },
        discrete: DiscreteBlock { ts: s.ts, method: "tustin".into(), order: s.discrete.order(), a, b, c, d },
        continuous_full: MatrixBlock::from_ss(&f.a, &f.b, &f.c, &f.d),
        continuous_reduced: MatrixBlock::from_ss(&r.a, &r.b, &r.c, &r.d),
        plant: *plant,
        control: *control,
    };
    toml::to_string(&file).map_err(|e| ControllerFileError::Parse(e.to_string()))
}

/// Parse a controller file (the whole layout). A file without the
/// `format = "testlung-controller/1"` line (an older controller file or a
/// configuration file) is refused before its layout is looked at.
pub fn parse_controller_file(text: &str) -> Result<ControllerFile, ControllerFileError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| ControllerFileError::Parse(e.message().to_string()))?;
    match table.get("format") {
        Some(toml::Value::String(f)) if f == CONTROLLER_FORMAT => {}
        Some(v) => return Err(ControllerFileError::Format { found: format!("format = {v}") }),
        None => {
            let config_like: Vec<String> = table
                .keys()
                .filter(|k| crate::variables::VARIABLES.iter().any(|v| v.name.split_once('.').is_some_and(|(s, _)| s == k.as_str())))
                .cloned()
                .collect();
            if !config_like.is_empty() {
                return Err(ControllerFileError::Configuration { sections: config_like });
            }
            return Err(ControllerFileError::Format { found: "it has no `format` line".into() });
        }
    }
    table.try_into().map_err(|e: toml::de::Error| ControllerFileError::Parse(e.message().to_string()))
}

/// Read the sampled controller from a controller file's text and validate
/// the whole file before anything runs: the layout (no unknown field, see
/// [`parse_controller_file`]), the sample time and method, every order
/// against its matrices (exact dimensions) and [`MAX_ORDER`], every number
/// finite, the design inputs inside the configuration's ranges
/// ([`crate::config::check_params`]) and the sampled closed loop of
/// `[discrete]` with the design plant `[design_plant_si]` stable (spectral
/// radius < 1) with 0 and with 1 step of actuator delay (the checks the
/// synthesis report prints).
pub fn load_controller_toml(text: &str) -> Result<DiscreteController, ControllerFileError> {
    let f = parse_controller_file(text)?;
    let invalid = |m: String| ControllerFileError::Invalid(m);
    let k = &f.discrete;
    if !(k.ts > 0.0 && k.ts.is_finite()) {
        return Err(invalid(format!("discrete.ts = {} s must be positive and finite", crate::units::fmt_edge(k.ts))));
    }
    if k.method != "tustin" {
        return Err(invalid(format!("discrete.method = {:?}: only \"tustin\" is written by `testlung synthesize`", k.method)));
    }
    if k.order != k.a.len() {
        return Err(invalid(format!("discrete.order = {} but A has {} rows", k.order, k.a.len())));
    }
    for (name, block) in [("continuous_full", &f.continuous_full), ("continuous_reduced", &f.continuous_reduced)] {
        let ss = block.to_ss().map_err(|e| invalid(format!("{name}: {e}")))?;
        if ss.b.ncols() != 2 || ss.c.nrows() != 1 {
            return Err(invalid(format!("{name}: must have 2 inputs (e_h, e_flow) and 1 output (duty), has {} and {}", ss.b.ncols(), ss.c.nrows())));
        }
        if [&ss.a, &ss.b, &ss.c, &ss.d].iter().any(|m| m.iter().any(|v| !v.is_finite())) {
            return Err(invalid(format!("{name}: contains a non-finite number")));
        }
    }
    let d = &f.design;
    if d.full_order != f.continuous_full.order || d.reduced_order != f.continuous_reduced.order || d.reduced_order != k.order {
        return Err(invalid(format!(
            "design.full_order = {}, design.reduced_order = {} disagree with the blocks (continuous_full {}, continuous_reduced {}, discrete {})",
            d.full_order, d.reduced_order, f.continuous_full.order, f.continuous_reduced.order, k.order
        )));
    }
    if ![d.gamma_min, d.gamma, d.epsilon].iter().chain(&d.hankel_singular_values).all(|v| v.is_finite()) {
        return Err(invalid("design: gamma_min, gamma, epsilon and hankel_singular_values must be finite".into()));
    }
    let design = crate::params::Params { plant: f.plant, control: f.control, ..Default::default() };
    crate::config::check_params(&design, &["plant", "control"])?;
    let ctrl = DiscreteController::new(&k.a, &k.b, &k.c, k.d, k.ts)?;
    let g = plant_ss(&f.plant);
    for delay in [0usize, 1] {
        let rho = closed_loop_discrete(&g, &ctrl, delay)
            .ok()
            .and_then(|cl| cl.poles().ok())
            .map(|ps| ps.iter().fold(0.0f64, |m, z| if z.norm().is_nan() { f64::NAN } else { m.max(z.norm()) }))
            .unwrap_or(f64::NAN);
        if rho.is_nan() || rho >= 1.0 {
            return Err(ControllerFileError::Unstable { delay, rho });
        }
    }
    Ok(ctrl)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Controller;

    fn nominal() -> Synthesis {
        synthesize(&PlantParams::default(), &ControlParams::default(), 1e-3).unwrap()
    }

    #[test]
    fn default_design_orders_and_gamma() {
        let s = nominal();
        assert_eq!(s.design.controller.order(), 5);
        assert_eq!(s.reduced.order(), 3);
        assert_eq!(s.discrete.order(), 3);
        assert!(s.design.gamma_min > 1.0 && s.design.gamma_min < 10.0, "γ_min = {}", s.design.gamma_min);
        assert!((s.design.epsilon - 1.0 / s.design.gamma).abs() < 1e-15);
        assert!(s.design.residual_x < 1e-10 && s.design.residual_z < 1e-10);
        assert_eq!(s.hsv.len(), 5);
    }

    #[test]
    fn nominal_closed_loops_are_stable() {
        let s = nominal();
        assert!(closed_loop(&s.plant, &s.design.controller).unwrap().is_stable().unwrap());
        assert!(closed_loop(&s.plant, &s.reduced).unwrap().is_stable().unwrap());
        for delay in [0, 1] {
            let cl = closed_loop_discrete(&s.plant, &s.discrete, delay).unwrap();
            assert!(cl.is_stable().unwrap(), "sampled loop with delay {delay} unstable");
        }
    }

    #[test]
    fn stable_for_mdk_within_30_percent() {
        let s = nominal();
        for f in [0.7, 1.3] {
            for which in 0..3 {
                let mut p = PlantParams::default();
                match which {
                    0 => p.mass *= f,
                    1 => p.damping *= f,
                    _ => p.stiffness *= f,
                }
                let g = plant_ss(&p);
                assert!(closed_loop(&g, &s.design.controller).unwrap().is_stable().unwrap());
                assert!(closed_loop(&g, &s.reduced).unwrap().is_stable().unwrap());
                assert!(closed_loop_discrete(&g, &s.discrete, 1).unwrap().is_stable().unwrap());
            }
        }
    }

    #[test]
    fn factor_above_one_gives_order_six() {
        let c = ControlParams { gamma_factor: 1.1, order: 0, ..ControlParams::default() };
        let s = synthesize(&PlantParams::default(), &c, 1e-3).unwrap();
        assert_eq!(s.design.controller.order(), 6);
        assert!((s.design.gamma - 1.1 * s.design.gamma_min).abs() < 1e-12 * s.design.gamma);
        assert!(closed_loop(&s.plant, &s.design.controller).unwrap().is_stable().unwrap());
    }

    #[test]
    fn controller_file_round_trip() {
        let s = nominal();
        let text = controller_toml(&s, &PlantParams::default(), &ControlParams::default()).unwrap();
        let k = load_controller_toml(&text).unwrap();
        assert_eq!(k, s.discrete);
        assert!(k.output([1e-3, 0.0]).is_finite());
        assert!(load_controller_toml("nonsense = 1").is_err());
        // the format line names the layout; its absence or another version is refused
        assert!(text.starts_with(&format!("format = \"{CONTROLLER_FORMAT}\"")), "{text}");
        let old = text.replace(&format!("format = \"{CONTROLLER_FORMAT}\"\n"), "");
        assert!(matches!(load_controller_toml(&old), Err(ControllerFileError::Format { .. })));
        let v2 = text.replace(CONTROLLER_FORMAT, "testlung-controller/2");
        assert!(matches!(load_controller_toml(&v2), Err(ControllerFileError::Format { .. })));
        let cfg = "[plant]\nmass = 0.5\n[control]\norder = 3\n";
        let e = load_controller_toml(cfg).unwrap_err();
        assert!(matches!(e, ControllerFileError::Configuration { .. }), "{e}");
        assert!(e.to_string().contains("[control], [plant]"), "{e}");
        let bad = text.replace("ts = 0.001", "ts = -1.0");
        assert!(load_controller_toml(&bad).is_err());
    }

    /// Issue 15: every part of a controller file is validated before a run.
    /// Each edit below was accepted (and ran) before: unknown fields in the
    /// blocks, a wrong `b`/`d` size in the continuous blocks, an unstable or
    /// absurdly large controller, design inputs outside the ranges.
    #[test]
    fn controller_file_is_validated_whole() {
        let s = nominal();
        let text = controller_toml(&s, &PlantParams::default(), &ControlParams::default()).unwrap();
        assert!(load_controller_toml(&text).is_ok());
        let edit = |from: &str, to: &str| {
            assert!(text.contains(from), "{from}");
            load_controller_toml(&text.replacen(from, to, 1)).unwrap_err()
        };
        // unknown fields, in every block
        for sec in ["[discrete]\n", "[design]\n", "[continuous_full]\n", "[design_plant_si]\n", "[control_design_si]\n"] {
            let e = edit(sec, &format!("{sec}foo = 1\n"));
            assert!(e.to_string().contains("unknown field `foo`"), "{sec}: {e}");
        }
        // the line of `key` in `[section]`
        let line = |section: &str, key: &str| -> String {
            let body = text.split(&format!("[{section}]\n")).nth(1).unwrap();
            body.lines().find(|l| l.starts_with(&format!("{key} = "))).unwrap().to_string()
        };
        // its first number replaced
        let first = |l: &str, to: &str| -> String {
            let start = l.find(|ch: char| ch == '-' || ch.is_ascii_digit()).unwrap();
            let end = start + l[start..].find(',').unwrap();
            format!("{}{to}{}", &l[..start], &l[end..])
        };
        // exact dimensions: an extra column in the sampled B and D
        let b = line("discrete", "b");
        assert!(matches!(edit(&b, &b.replacen("]", ", 5.0]", 1)), ControllerFileError::Parse(_)));
        let d = line("discrete", "d");
        assert!(matches!(edit(&d, &d.replacen("]", ", 7.0]", 1)), ControllerFileError::Parse(_)));
        // … and in a continuous block (only its D row is changed)
        let cont_d = line("continuous_reduced", "d");
        let e = edit(&cont_d, &cont_d.replace("]]", ", 1.0]]"));
        assert!(e.to_string().contains("continuous_reduced"), "{e}");
        // … and a second output row (C and D consistent, one output too many)
        let cont_c = line("continuous_reduced", "c");
        let twice = |l: &str| {
            let (head, rest) = l.split_once("[[").unwrap();
            let inner = rest.trim_end().trim_end_matches("]]");
            format!("{head}[[{inner}], [{inner}]]")
        };
        let two_rows = text.replacen(&cont_c, &twice(&cont_c), 1).replacen(&cont_d, &twice(&cont_d), 1);
        let e = load_controller_toml(&two_rows).unwrap_err();
        assert!(e.to_string().contains("continuous_reduced") && e.to_string().contains("1 output (duty), has 2 and 2"), "{e}");
        // an unstable controller: A's first entry 1.5 (an eigenvalue outside the unit circle)
        let a = line("discrete", "a");
        let e = edit(&a, &first(&a, "1.5"));
        match &e {
            ControllerFileError::Unstable { delay: 0, rho } => assert!(*rho > 1.0, "{rho}"),
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("spectral radius 1.") && e.to_string().contains("must be < 1"), "{e}");
        // 1e300 gains: not finite in the loop, refused
        let c = line("discrete", "c");
        assert!(matches!(edit(&c, &first(&c, "1e300")), ControllerFileError::Unstable { .. }));
        // design inputs: the configuration's key and range
        let e = edit("mass = 0.95", "mass = -1.0");
        assert!(e.to_string().contains("plant.mass") && e.to_string().contains("allowed"), "{e}");
        // … in the control design inputs as in the plant's: a γ factor below
        // the key's range 1 … 10 (a γ under γ_min has no stabilizing controller)
        let gf = line("control_design_si", "gamma_factor");
        assert_eq!(text.matches(&gf).count(), 1, "{gf}");
        let e = edit(&gf, "gamma_factor = 0.5");
        assert!(e.to_string().contains("control.gamma_factor") && e.to_string().contains("allowed"), "{e}");
        let e = edit("gamma = 2.", "gamma = nan\ngamma_x = 2.");
        assert!(matches!(e, ControllerFileError::Parse(_)), "{e}");
        let e = edit("method = \"tustin\"", "method = \"zoh\"");
        assert!(e.to_string().contains("discrete.method"), "{e}");
        let e = edit("reduced_order = 3", "reduced_order = 2");
        assert!(e.to_string().contains("reduced_order"), "{e}");
    }

    #[test]
    fn rejects_bad_inputs() {
        let c = ControlParams { gamma_factor: 0.9, ..ControlParams::default() };
        assert!(matches!(synthesize(&PlantParams::default(), &c, 1e-3), Err(SynthesisError::Design(LoopShapingError::Factor(_)))));
        assert!(matches!(synthesize(&PlantParams::default(), &ControlParams::default(), 0.0), Err(SynthesisError::Input(_))));
    }
}
