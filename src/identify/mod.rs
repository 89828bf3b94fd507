//! Parameter estimation of m, d, k from recorded bellow pressure and plate
//! height — the paper's section II-C and Table I.
//!
//! The model is (5) (see [`model`]): simulated from the measured `p_bel(t)`
//! (and `u(t)` when present) as a free-running output-error model, its
//! height compared with the measured height over a training window. The sum
//! of squared errors is minimised with the MINPACK-style Levenberg–Marquardt
//! of the `levenberg-marquardt` crate; the Jacobian comes from the forward
//! sensitivity equations of the exact ZOH discretization.
//!
//! Free parameters: m, d, k; optionally a constant offset force F_off and a
//! Coulomb friction force F_c ([`FitOptions`]).
//!
//! **Initial state** of each simulated window: height and velocity from a
//! least-squares line through the measured height over the first 20 ms of
//! the window (at least 3 samples); windows are best started where the plate
//! rests (end of expiration), where this is exact.
//!
//! **End stops**: the model clamps at 0 and the stroke exactly like the rig
//! (see [`model`]); no sample is excluded.
//!
//! **Statistics**: σ² = SSE/(N − p), cov = σ²(JᵀJ)⁻¹, standard errors its
//! diagonal, 95 % intervals θ ± t₀.₉₇₅,N−p·SE. These assume white residuals.
//! Residuals of 1 kHz data are strongly autocorrelated whenever the model is
//! not exact (unmodelled friction, say), so the nominal intervals are then
//! far too narrow; [`FitReport`] also gives the lag-1 autocorrelation ρ of the
//! residuals and standard errors inflated by √((1+ρ)/(1−ρ)) (an AR(1)
//! effective-sample-size correction), which are the more honest numbers for
//! real data — though they too ignore model error, which then dominates.
//!
//! **Plausibility** ([`checks`]): [`identify`] refuses data with a column
//! outside its plausible range or an isolated outlier before fitting, and
//! assesses the fit after it (estimates inside the configuration's physical
//! ranges, m, d, k determined by the data, the information matrix's
//! condition number, the share of the height's variance explained, the
//! whiteness of the residuals).
//!
//! A fit whose Levenberg–Marquardt run did not end in one of the crate's
//! successful terminations is returned as [`IdentifyError::NotConverged`],
//! never as a [`FitReport`].

pub mod checks;
pub mod data;
pub mod model;
pub mod protocol;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use crate::units::fmt_edge;

pub use data::{Recording, Window};
pub use model::{FreeSet, Hold, ModelConstants, ModelParams};

use model::SimInput;

/// Errors of loading data and fitting. Every message is meant for the user.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("{0}")]
    Io(String),
    #[error("line {line}: {msg}")]
    Csv { line: usize, msg: String },
    #[error("data: {0}")]
    Data(String),
    #[error("window: {0}")]
    BadWindow(String),
    #[error("data too short: {0}")]
    TooShort(String),
    #[error("options: {0}")]
    Options(String),
    #[error("the parameters are not identifiable from these data: {0}")]
    NotIdentifiable(String),
    #[error(
        "the fit did not converge ({termination} after {iterations} iterations, {evaluations} evaluations); \
         last parameters {last:?} are not an estimate"
    )]
    NotConverged { termination: String, iterations: usize, evaluations: usize, last: Vec<f64> },
}

/// Minimum number of samples per free parameter in the training window.
pub const MIN_SAMPLES_PER_PARAMETER: usize = 20;

/// Initial guess of F_c when friction is free and no positive guess is given, N.
pub const DEFAULT_INITIAL_FRICTION: f64 = 1.0;

/// Options of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Which optional parameters are free.
    pub free: FreeSet,
    /// Initial guess, and the values of the parameters that are not free
    /// (friction 0 and offset 0 give the linear model (5)). A free friction
    /// starting at ≤ 0 starts at [`DEFAULT_INITIAL_FRICTION`].
    pub initial: ModelParams,
    /// Relative tolerance on the objective reduction (`ftol`) and the step (`xtol`).
    pub tol: f64,
    /// The crate's patience: at most `patience·(p + 1)` residual evaluations.
    pub patience: usize,
    /// How the bellow pressure is read between samples ([`model::Hold`]):
    /// ZOH for recordings of the virtual rig, FOH for a physical bellow.
    pub hold: model::Hold,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            free: FreeSet::default(),
            initial: ModelParams { mass: 0.95, damping: 81.0, stiffness: 157.0, friction: 0.0, offset: 0.0 },
            tol: 1e-10,
            patience: 100,
            hold: model::Hold::Zoh,
        }
    }
}

/// RMSE and maximum absolute error of the height, m (Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    pub rmse: f64,
    pub max_abs: f64,
    pub n: usize,
}

impl ErrorStats {
    pub fn of(sim: &[f64], meas: &[f64]) -> Self {
        let n = sim.len().min(meas.len());
        let (mut ss, mut mx) = (0.0f64, 0.0f64);
        for i in 0..n {
            let e = sim[i] - meas[i];
            ss += e * e;
            mx = mx.max(e.abs());
        }
        Self { rmse: if n > 0 { (ss / n as f64).sqrt() } else { f64::NAN }, max_abs: mx, n }
    }
}

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub name: &'static str,
    /// SI unit symbol.
    pub unit: &'static str,
    pub value: f64,
    /// Standard error assuming white residuals.
    pub std_error: f64,
    /// 95 % interval assuming white residuals.
    pub ci95: (f64, f64),
    /// Standard error inflated for AR(1)-correlated residuals.
    pub std_error_ar1: f64,
}

/// The result of a converged fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    pub params: ModelParams,
    pub free: FreeSet,
    pub estimates: Vec<Estimate>,
    /// Outer LM iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations (simulations).
    pub evaluations: usize,
    /// The crate's termination reason.
    pub termination: String,
    /// Sum of squared errors at the estimate, m².
    pub sse: f64,
    /// Number of residuals N and degrees of freedom N − p.
    pub n: usize,
    pub dof: usize,
    /// Lag-1 autocorrelation of the training residuals.
    pub residual_rho1: f64,
    /// Condition number of the information matrix JᵀJ at the estimate in
    /// its correlation form D^-1/2·JᵀJ·D^-1/2 (D = diag JᵀJ; independent of
    /// the parameters' units): how well the data excite the parameters
    /// separately (1 = orthogonal sensitivities; ≥ [`checks::MAX_INFORMATION_COND`]
    /// is a failed fit, see [`checks::assess`]).
    pub information_cond: f64,
    /// Sample interval used, s, and whether the data were resampled.
    pub ts: f64,
    pub resampled: bool,
    /// How the bellow pressure was read between samples.
    pub hold: model::Hold,
    /// Training error.
    pub train: ErrorStats,
    /// Initial guess the fit started from.
    pub initial: ModelParams,
}

/// A simulation of a window with the fitted parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowSim {
    pub t: Vec<f64>,
    pub measured: Vec<f64>,
    pub simulated: Vec<f64>,
    pub p_bel: Vec<f64>,
    pub stats: ErrorStats,
}

/// Data of one window prepared for simulation: uniform samples, known force,
/// initial state.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub rec: Recording,
    pub ts: f64,
    pub resampled: bool,
    pub f_known: Vec<f64>,
    /// The pressure ramp of a first-order hold (empty: held), N.
    pub f_ramp: Vec<f64>,
    pub hold: model::Hold,
    pub h0: f64,
    pub v0: f64,
}

impl Prepared {
    /// Cut `w` out of `rec`, make it uniform and compute the known force,
    /// the pressure held over each sample ([`model::Hold::Zoh`]).
    pub fn new(c: &ModelConstants, rec: &Recording, w: Option<&Window>) -> Result<Self, IdentifyError> {
        Self::with_hold(c, rec, w, model::Hold::Zoh)
    }
    /// The same with the pressure read as `hold` between samples.
    pub fn with_hold(c: &ModelConstants, rec: &Recording, w: Option<&Window>, hold: model::Hold) -> Result<Self, IdentifyError> {
        rec.validate()?;
        let (i0, i1) = match w {
            Some(w) => rec.window_indices(w)?,
            None => (0, rec.len()),
        };
        let part = rec.slice(i0, i1);
        let (ts, resampled) = part.uniform();
        let resampled_flag = resampled.is_some();
        let part = resampled.unwrap_or(part);
        let f_known = model::known_force(c, &part.p_bel, part.u.as_deref());
        let f_ramp = model::pressure_ramp(c, &part.p_bel, hold);
        let (h0, v0) = initial_state(&part.t, &part.h);
        Ok(Self { rec: part, ts, resampled: resampled_flag, f_known, f_ramp, hold, h0, v0 })
    }
    pub fn len(&self) -> usize {
        self.rec.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rec.is_empty()
    }
    fn input(&self) -> SimInput<'_> {
        SimInput { ts: self.ts, f_known: &self.f_known, f_ramp: &self.f_ramp, h0: self.h0, v0: self.v0 }
    }
    /// Simulated height with parameters `p`.
    pub fn simulate(&self, c: &ModelConstants, p: &ModelParams) -> Vec<f64> {
        let mut out = Vec::new();
        model::simulate(c, p, &self.input(), &mut out);
        out
    }
    /// Simulate with `p` and compare with the measurement.
    pub fn evaluate(&self, c: &ModelConstants, p: &ModelParams) -> WindowSim {
        let simulated = self.simulate(c, p);
        let stats = ErrorStats::of(&simulated, &self.rec.h);
        WindowSim { t: self.rec.t.clone(), measured: self.rec.h.clone(), simulated, p_bel: self.rec.p_bel.clone(), stats }
    }
}

/// Height and velocity at the first sample from a least-squares line through
/// the first 20 ms (at least 3 samples, at most the whole window).
fn initial_state(t: &[f64], h: &[f64]) -> (f64, f64) {
    let n = t.len();
    if n < 3 {
        return (h.first().copied().unwrap_or(0.0), 0.0);
    }
    let mut m = t.partition_point(|&x| x <= t[0] + 0.020);
    m = m.clamp(3, n);
    let tm = t[..m].iter().map(|x| x - t[0]).sum::<f64>() / m as f64;
    let hm = h[..m].iter().sum::<f64>() / m as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for i in 0..m {
        let dx = t[i] - t[0] - tm;
        sxy += dx * (h[i] - hm);
        sxx += dx * dx;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (hm - slope * tm, slope)
}

/// Normal-equation summary of the residuals at one parameter vector (in
/// the scaled coordinates x = θ/θ₀): G = JᵀJ, b = Jᵀr, rr = ‖r‖².
#[derive(Debug, Clone)]
struct Gram {
    x: DVector<f64>,
    /// Upper Cholesky factor R of G (RᵀR = G), if G is positive definite.
    r: Option<DMatrix<f64>>,
    /// Compressed residual [R⁻ᵀ b; √(rr − ‖R⁻ᵀ b‖²)].
    rtilde: Option<DVector<f64>>,
}

/// The least-squares problem handed to the LM crate.
///
/// Parameters are scaled by the initial guess (x = θ/θ₀), so all are of
/// order one. The N residuals are presented to the crate in an exactly
/// equivalent compressed form of length p + 1: with RᵀR = JᵀJ (Cholesky of
/// the Gram matrix accumulated during the sensitivity pass),
/// r̃ = [R⁻ᵀJᵀr; √(‖r‖² − ‖R⁻ᵀJᵀr‖²)] and J̃ = [R; 0], one has ‖r̃‖ = ‖r‖,
/// J̃ᵀJ̃ = JᵀJ and J̃ᵀr̃ = Jᵀr, so the crate's trust-region steps, predicted
/// and actual reductions and convergence tests are those of the full
/// problem, while neither it nor we store or factor the N × p Jacobian
/// (the same idea as MINPACK's `lmstr`). Every residual evaluation therefore
/// runs the sensitivity pass; the Jacobian at an accepted point is the cached
/// factor of its residual evaluation.
struct Problem<'a> {
    c: &'a ModelConstants,
    data: &'a Prepared,
    base: ModelParams,
    free: FreeSet,
    scale: Vec<f64>,
    x: DVector<f64>,
    cache: std::cell::RefCell<Option<Gram>>,
    jac_evals: std::cell::Cell<usize>,
    singular: std::cell::Cell<bool>,
}

impl Problem<'_> {
    fn theta_of(&self, x: &DVector<f64>) -> Vec<f64> {
        x.iter().zip(&self.scale).map(|(x, s)| x * s).collect()
    }
    fn theta(&self) -> Vec<f64> {
        self.theta_of(&self.x)
    }
    fn params(&self) -> ModelParams {
        self.free.apply(&self.base, &self.theta())
    }
    fn admissible(&self, p: &ModelParams) -> bool {
        p.mass > 0.0 && p.damping >= 0.0 && p.stiffness + self.c.k_extra() > 0.0 && p.mass.is_finite()
            && p.damping.is_finite() && p.stiffness.is_finite() && p.friction.is_finite() && p.offset.is_finite()
    }
    /// One sensitivity pass: G, b, rr in scaled coordinates.
    fn gram(&self) -> Gram {
        let np = self.free.len();
        let p = self.params();
        let meas = &self.data.rec.h;
        let mut g = [[0.0f64; 5]; 5];
        let mut b = [0.0f64; 5];
        let mut rr = 0.0;
        model::for_each_sensitivity(self.c, &p, self.free, &self.data.input(), |i, h, s| {
            let r = h - meas[i];
            rr += r * r;
            for j in 0..s.len() {
                b[j] += s[j] * r;
                for k in j..s.len() {
                    g[j][k] += s[j] * s[k];
                }
            }
        });
        let gm = DMatrix::from_fn(np, np, |j, k| {
            let (a, bb) = if j <= k { (j, k) } else { (k, j) };
            g[a][bb] * self.scale[j] * self.scale[k]
        });
        let bv = DVector::from_fn(np, |j, _| b[j] * self.scale[j]);
        let (r, rtilde) = match gm.cholesky() {
            Some(ch) => {
                let l = ch.l();
                // z = R⁻ᵀ b = L⁻¹ b
                match l.solve_lower_triangular(&bv) {
                    Some(z) => {
                        let rest = (rr - z.norm_squared()).max(0.0).sqrt();
                        let mut rt = DVector::zeros(np + 1);
                        rt.rows_mut(0, np).copy_from(&z);
                        rt[np] = rest;
                        (Some(l.transpose()), Some(rt))
                    }
                    None => (None, None),
                }
            }
            None => (None, None),
        };
        Gram { x: self.x.clone(), r, rtilde }
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let np = self.free.len();
        let p = self.params();
        if !self.admissible(&p) {
            // Outside the physical region: a huge but finite residual makes
            // the trust region shrink back (returning None would abort).
            let mut v = DVector::zeros(np + 1);
            v[np] = 1e6;
            return Some(v);
        }
        let gram = self.gram();
        let out = gram.rtilde.clone();
        if out.is_none() {
            self.singular.set(true);
        }
        *self.cache.borrow_mut() = Some(gram);
        out
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jac_evals.set(self.jac_evals.get() + 1);
        let np = self.free.len();
        let cached = self.cache.borrow().as_ref().filter(|g| g.x == self.x).and_then(|g| g.r.clone());
        let r = match cached {
            Some(r) => r,
            None => {
                let gram = self.gram();
                let r = gram.r.clone();
                *self.cache.borrow_mut() = Some(gram);
                match r {
                    Some(r) => r,
                    None => {
                        self.singular.set(true);
                        return None;
                    }
                }
            }
        };
        let mut j = DMatrix::zeros(np + 1, np);
        j.view_mut((0, 0), (np, np)).copy_from(&r);
        Some(j)
    }
}

/// The normal-equation summary at the problem's current parameters (the
/// estimate, after the LM run): the cached one of the last residual
/// evaluation when that was at these parameters, else a fresh sensitivity
/// pass (the last evaluation may have been a rejected trial point).
fn gram_at_estimate(problem: &Problem) -> Gram {
    let cached = problem.cache.borrow().clone().filter(|g| g.x == problem.x);
    cached.unwrap_or_else(|| problem.gram())
}

/// Fit the model to the training data `train` (already prepared).
pub fn fit(c: &ModelConstants, train: &Prepared, opts: &FitOptions) -> Result<FitReport, IdentifyError> {
    let free = opts.free;
    let np = free.len();
    let n = train.len();
    if n < MIN_SAMPLES_PER_PARAMETER * np {
        return Err(IdentifyError::TooShort(format!(
            "{n} samples in the training window; at least {} are needed to identify {np} parameters \
             ({MIN_SAMPLES_PER_PARAMETER} per parameter)",
            MIN_SAMPLES_PER_PARAMETER * np
        )));
    }
    let mut initial = opts.initial;
    if free.friction && initial.friction <= 0.0 {
        initial.friction = DEFAULT_INITIAL_FRICTION;
    }
    // (a guess outside the physical region, non-finite included, is refused
    // below by `admissible`, with the rule and the numbers)
    let theta0 = free.to_vec(&initial);
    let scale: Vec<f64> = theta0.iter().map(|v| if v.abs() > 1e-6 { v.abs() } else { 1.0 }).collect();
    let x0 = DVector::from_iterator(np, theta0.iter().zip(&scale).map(|(v, s)| v / s));
    let problem = Problem {
        c,
        data: train,
        base: initial,
        free,
        scale,
        x: x0,
        cache: std::cell::RefCell::new(None),
        jac_evals: std::cell::Cell::new(0),
        singular: std::cell::Cell::new(false),
    };
    let p0 = problem.params();
    if !problem.admissible(&p0) {
        // the fit would start where every residual is the out-of-region penalty
        return Err(IdentifyError::Options(format!(
            "initial guess m = {} kg, d = {} N·s/m, k = {} N/m is outside the physical region: \
             m > 0, d ≥ 0 and k + k_vt > 0 (k_vt = {} N/m, the virtual spring of the protocol), all finite",
            fmt_edge(p0.mass),
            fmt_edge(p0.damping),
            fmt_edge(p0.stiffness),
            fmt_edge(c.k_extra())
        )));
    }
    let lm = LevenbergMarquardt::new()
        .with_ftol(opts.tol)
        .with_xtol(opts.tol)
        .with_gtol(opts.tol)
        .with_patience(opts.patience);
    let (problem, report) = lm.minimize(problem);
    let iterations = problem.jac_evals.get();
    let termination = format!("{:?}", report.termination);
    if !report.termination.was_successful() {
        if problem.singular.get() {
            return Err(IdentifyError::NotIdentifiable(format!(
                "JᵀJ is singular at θ = {:?} (the data do not excite all parameters)",
                problem.theta()
            )));
        }
        return Err(IdentifyError::NotConverged {
            termination,
            iterations,
            evaluations: report.number_of_evaluations,
            last: problem.theta(),
        });
    }
    let params = problem.params();
    let theta = problem.theta();
    // Statistics at the estimate, in physical units: cov = σ² (JᵀJ)⁻¹ with
    // JᵀJ = S⁻¹ RᵀR S⁻¹ from the scaled Cholesky factor R (S = diag(θ₀)).
    let gram = gram_at_estimate(&problem);
    let r = gram.r.ok_or_else(|| {
        IdentifyError::NotIdentifiable("JᵀJ is singular at the estimate (the data do not excite all parameters)".into())
    })?;
    let information_cond = checks::correlation_condition(&(r.transpose() * &r));
    let r_inv = r.try_inverse().ok_or_else(|| {
        IdentifyError::NotIdentifiable("JᵀJ is singular at the estimate (the data do not excite all parameters)".into())
    })?;
    let g_inv_scaled = &r_inv * r_inv.transpose();
    let cov_unit = DMatrix::from_fn(np, np, |i, k| g_inv_scaled[(i, k)] * problem.scale[i] * problem.scale[k]);
    let sim = train.simulate(c, &params);
    let res: Vec<f64> = sim.iter().zip(&train.rec.h).map(|(s, m)| s - m).collect();
    let sse: f64 = res.iter().map(|r| r * r).sum();
    let dof = n - np;
    let sigma2 = sse / dof as f64;
    let rho1 = lag1_autocorrelation(&res);
    let inflation = ((1.0 + rho1.max(0.0)) / (1.0 - rho1.max(0.0)).max(1e-12)).sqrt();
    let tq = t_quantile_975(dof as f64);
    let names = free.names();
    let mut estimates = Vec::with_capacity(np);
    for i in 0..np {
        let var = sigma2 * cov_unit[(i, i)];
        if !(var.is_finite() && var >= 0.0) {
            return Err(IdentifyError::NotIdentifiable(format!("variance of {} is {var}", names[i])));
        }
        let se = var.sqrt();
        estimates.push(Estimate {
            name: names[i],
            unit: unit_of(names[i]),
            value: theta[i],
            std_error: se,
            ci95: (theta[i] - tq * se, theta[i] + tq * se),
            std_error_ar1: se * inflation,
        });
    }
    Ok(FitReport {
        params,
        free,
        estimates,
        iterations,
        evaluations: report.number_of_evaluations,
        termination,
        sse,
        n,
        dof,
        residual_rho1: rho1,
        information_cond,
        ts: train.ts,
        resampled: train.resampled,
        hold: train.hold,
        train: ErrorStats::of(&sim, &train.rec.h),
        initial,
    })
}

fn unit_of(name: &str) -> &'static str {
    match name {
        "mass" => "kg",
        "damping" => "N.s/m",
        "stiffness" => "N/m",
        "offset" | "friction" => "N",
        _ => "",
    }
}

/// Lag-1 sample autocorrelation.
pub fn lag1_autocorrelation(r: &[f64]) -> f64 {
    let n = r.len();
    if n < 3 {
        return 0.0;
    }
    let mean = r.iter().sum::<f64>() / n as f64;
    let var: f64 = r.iter().map(|x| (x - mean).powi(2)).sum();
    if var == 0.0 {
        return 0.0;
    }
    let cov: f64 = r.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    cov / var
}

/// 0.975 quantile of Student's t with `nu` degrees of freedom (Cornish–Fisher
/// expansion about the normal quantile; error 2.8e-3 at ν = 5, below 1e-4 from ν ≈ 12 on: the 1/ν⁴ term is left out; fits here have thousands of degrees of freedom).
pub fn t_quantile_975(nu: f64) -> f64 {
    let z: f64 = 1.959_963_984_540_054;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * nu)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * nu * nu)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * nu.powi(3))
}

/// Everything `identify` does on a recording: prepare the windows, fit on
/// training, simulate the validation window.
#[derive(Debug, Clone)]
pub struct Identification {
    pub fit: FitReport,
    pub train: WindowSim,
    pub validation: Option<WindowSim>,
    /// Whether the data support the fit ([`checks::assess`]): failures make
    /// the estimate unusable, warnings qualify its intervals.
    pub assessment: checks::Assessment,
    /// The same fit on the validation window alone, started from the
    /// training estimate (`Err`: why it could not be made; `None`: no
    /// validation window). The difference between the two windows'
    /// estimates is what the data say about the estimate's uncertainty
    /// when the model is not exact, which the intervals do not bound
    /// ([`checks::window_spread`]). Not used for the estimate itself.
    pub validation_fit: Option<Result<FitReport, String>>,
}

/// Fit on `train_w` of `rec` and validate on `val_w` (if given).
pub fn identify(
    c: &ModelConstants,
    rec: &Recording,
    train_w: Option<&Window>,
    val_w: Option<&Window>,
    opts: &FitOptions,
) -> Result<Identification, IdentifyError> {
    checks::inputs(c, rec)?;
    let train = Prepared::with_hold(c, rec, train_w, opts.hold)?;
    let val = match val_w {
        Some(w) => Some(Prepared::with_hold(c, rec, Some(w), opts.hold)?),
        None => None,
    };
    if let Some(v) = &val {
        if v.len() < 2 {
            return Err(IdentifyError::TooShort(format!("the validation window has {} sample(s)", v.len())));
        }
    }
    let fit = fit(c, &train, opts)?;
    let train_sim = train.evaluate(c, &fit.params);
    let mut assessment = checks::assess(&fit, &train_sim);
    let validation_fit = val.as_ref().map(|v| {
        let again = FitOptions { initial: fit.params, ..opts.clone() };
        self::fit(c, v, &again).map_err(|e| e.to_string())
    });
    if let Some(w) = validation_fit.as_ref().and_then(|v| checks::window_spread(&fit, v)) {
        assessment.warnings.push(w);
    }
    let validation = val.map(|v| v.evaluate(c, &fit.params));
    Ok(Identification { fit, train: train_sim, validation, assessment, validation_fit })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The statistics are taken at the estimate even when the cache holds
    /// another point (the last residual evaluation of an LM run can be a
    /// rejected trial): with the cache filled at x₁ and the parameters moved
    /// to x₂, the summary is x₂'s (its factor equals a fresh pass at x₂ and
    /// differs from x₁'s); with the cache at x₂ it is the cached one.
    #[test]
    fn the_statistics_use_the_gram_matrix_of_the_estimate() {
        let exp = protocol::IdentificationExperiment::default();
        let rec = exp.run().unwrap();
        let c = ModelConstants::identification(&exp.rig);
        let train = Prepared::with_hold(&c, &rec.data, Some(&rec.train), model::Hold::Zoh).unwrap();
        let opts = FitOptions::default();
        let scale: Vec<f64> = opts.free.to_vec(&opts.initial).iter().map(|v| v.abs()).collect();
        let np = scale.len();
        let problem = |x: DVector<f64>| Problem {
            c: &c,
            data: &train,
            base: opts.initial,
            free: opts.free,
            scale: scale.clone(),
            x,
            cache: std::cell::RefCell::new(None),
            jac_evals: std::cell::Cell::new(0),
            singular: std::cell::Cell::new(false),
        };
        let (x1, x2) = (DVector::from_element(np, 1.0), DVector::from_element(np, 1.1));
        let mut p = problem(x1.clone());
        assert!(p.residuals().is_some());
        let at_x1 = p.cache.borrow().clone().unwrap().r.unwrap();
        p.set_params(&x2);
        let fresh = problem(x2.clone()).gram().r.unwrap();
        assert!((&fresh - &at_x1).norm() > 1e-6 * fresh.norm(), "x₁ and x₂ must differ for the test to mean anything");
        let g = gram_at_estimate(&p);
        assert_eq!(g.x, x2);
        assert_eq!(g.r.unwrap(), fresh, "the stale cache of x₁ was used");
        // cache current: the cached summary, same values
        assert!(p.residuals().is_some());
        assert_eq!(gram_at_estimate(&p).r.unwrap(), fresh);
    }
}
