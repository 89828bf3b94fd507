//! The identification model (5) and its forward sensitivities.
//!
//! Equation of motion (SI, up positive, docs/design.md §2.2; the equation is §3.9):
//!
//! `m ḧ + d ḣ + (k + k_vt) h = K u + A p_bel − m g − F_vt + k_vt h_vt + F_off − F_c·sgn(ḣ)`
//!
//! with `K = K_vc V_vc / R_vc` (3), the virtual terms present when the
//! recording was made with the identification aids on, `F_off` an optional
//! constant offset force and `F_c` an optional Coulomb friction force.
//!
//! **Discretization.** The duty `u` is held over one sample (zero-order
//! hold: the PWM is). The bellow pressure `p_bel` is either held too
//! ([`Hold::Zoh`], as the virtual rig and an FMI master hold it) or taken as
//! linear between its samples ([`Hold::Foh`], first-order hold: a physical
//! pressure varies within a sample). The linear part is discretized
//! exactly ([`crate::discretize`]): ZOH `x⁺ = Φ x + Γ F_k` with
//! `[Φ Γ; 0 1] = exp([A b; 0 0]·T)`; FOH of the pressure force
//! `P_k = A·p_bel,k` adds `Γ₁·(P_{k+1} − P_k)` ([`crate::discretize::MsdFoh`]:
//! `Γ₀ + Γ₁ = Γ`, so `Γ F_k + Γ₁ ΔP_k = Γ₀ P_k + Γ₁ P_{k+1} + Γ (F_k − P_k)`).
//! With friction the ramp term is added to a free step after the
//! stick–slip rule, which judges the step by the force at its start. The friction force
//! is held over the step with the sign of the velocity at its start, and the
//! stick–slip and end-stop rules are those of the virtual rig
//! ([`crate::plant::Rig`]): a plate at rest stays at rest while the static
//! net force is within ±F_c; a velocity that would reverse within a step is
//! set to zero; the stops at 0 and the stroke are hard and inelastic.
//!
//! **End stops.** The model clamps at the stops exactly like the rig, so
//! samples where the measured plate rests on a stop are fitted, not dropped:
//! a model that hits the stop at the wrong time is penalised, and the
//! simulated height never leaves the stroke.
//!
//! **Sensitivities.** `S = ∂x/∂θ` obeys `S⁺ = Φ S + (∂Φ/∂θ) x + (∂Γ/∂θ) F
//! + Γ ∂F/∂θ`. `∂Φ/∂θ`, `∂Γ/∂θ` are the Fréchet derivatives of the matrix
//! exponential in the direction `∂M/∂θ`, taken from the upper-right block of
//! `exp([M E; 0 M])` (Van Loan 1978), so the Jacobian is exact for the
//! discrete model (up to rounding) — no finite differences. Where the plate
//! sticks or hits a stop the clamped state component does not depend on θ
//! locally and its sensitivity is set to zero: the derivative of the
//! piecewise-smooth map almost everywhere.

use crate::discretize::{MsdFoh, MsdZoh};
use crate::params::RigParams;
use crate::plant::VirtualTerms;

/// Known constants of the identification model: everything in (5) that is
/// not estimated. SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelConstants {
    /// Bellow area A, m².
    pub area: f64,
    /// VCA force at full duty K_vc·V_vc/R_vc, N.
    pub force_per_duty: f64,
    /// Gravitational acceleration g, m/s².
    pub gravity: f64,
    /// Whether the virtual force and spring of (5) were active in the recording.
    pub virtual_enabled: bool,
    /// Virtual downward force F_vt, N.
    pub virtual_force: f64,
    /// Virtual spring k_vt, N/m.
    pub virtual_spring: f64,
    /// Rest length of the virtual spring, m.
    pub virtual_rest: f64,
    /// Stroke between the hard stops, m (the model clamps to 0 … stroke).
    pub stroke: f64,
}

impl ModelConstants {
    /// The constants of a rig's set-up, with the identification aids on
    /// (the paper's set-up (5)), whatever `virtual_enabled` says in `rig`.
    pub fn identification(rig: &RigParams) -> Self {
        Self { virtual_enabled: true, ..Self::from_rig(rig) }
    }
    /// The constants exactly as the rig is configured.
    pub fn from_rig(rig: &RigParams) -> Self {
        Self {
            area: rig.plant.area,
            force_per_duty: rig.plant.force_per_duty(),
            gravity: rig.gravity,
            virtual_enabled: rig.virtual_enabled,
            virtual_force: rig.virtual_force,
            virtual_spring: rig.virtual_spring,
            virtual_rest: rig.virtual_rest,
            stroke: rig.stroke,
        }
    }
    /// The virtual terms of (5) these constants describe (the one
    /// definition in [`crate::plant::VirtualTerms`]).
    pub fn virtual_terms(&self) -> VirtualTerms {
        VirtualTerms { enabled: self.virtual_enabled, force: self.virtual_force, spring: self.virtual_spring, rest: self.virtual_rest }
    }
    /// Stiffness added by the virtual spring, N/m.
    pub fn k_extra(&self) -> f64 {
        self.virtual_terms().k_extra()
    }
    /// Constant force of the virtual terms, N: −F_vt + k_vt·h_vt.
    pub fn f_virtual(&self) -> f64 {
        self.virtual_terms().f_const()
    }
}

/// How the sampled bellow pressure is read between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hold {
    /// Held over the sample (zero-order hold): recordings of the virtual
    /// rig, whose pressure input is held over each step.
    #[default]
    Zoh,
    /// Linear from one sample to the next (first-order hold): recordings of
    /// a physical bellow, whose pressure varies within a sample.
    Foh,
}

impl Hold {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "zoh" => Some(Self::Zoh),
            "foh" => Some(Self::Foh),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Zoh => "zoh",
            Self::Foh => "foh",
        }
    }
}

/// One parameter set of the model. `friction` 0 and `offset` 0 give the
/// linear model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelParams {
    /// m, kg.
    pub mass: f64,
    /// d, N·s/m.
    pub damping: f64,
    /// k, N/m (the bellow's own spring, without the virtual spring).
    pub stiffness: f64,
    /// Coulomb friction F_c, N (≥ 0; negative values act as 0).
    pub friction: f64,
    /// Offset force F_off, N (up positive).
    pub offset: f64,
}

/// Which parameters are free, in the order of the parameter vector:
/// m, d, k, then F_off if fitted, then F_c if fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FreeSet {
    pub offset: bool,
    pub friction: bool,
}

impl FreeSet {
    /// Number of free parameters.
    pub fn len(&self) -> usize {
        3 + self.offset as usize + self.friction as usize
    }
    /// Never empty (m, d, k are always free).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Names of the free parameters, in order.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = vec!["mass", "damping", "stiffness"];
        if self.offset {
            v.push("offset");
        }
        if self.friction {
            v.push("friction");
        }
        v
    }
    /// Parameter vector of `p`.
    pub fn to_vec(&self, p: &ModelParams) -> Vec<f64> {
        let mut v = vec![p.mass, p.damping, p.stiffness];
        if self.offset {
            v.push(p.offset);
        }
        if self.friction {
            v.push(p.friction);
        }
        v
    }
    /// `base` with the free parameters replaced by `theta`.
    pub fn apply(&self, base: &ModelParams, theta: &[f64]) -> ModelParams {
        let mut p = *base;
        p.mass = theta[0];
        p.damping = theta[1];
        p.stiffness = theta[2];
        let mut i = 3;
        if self.offset {
            p.offset = theta[i];
            i += 1;
        }
        if self.friction {
            p.friction = theta[i];
        }
        p
    }
}

/// Exact discretization `x⁺ = Φ x + Γ F_k + Γ₁ ΔP_k` ([`MsdZoh`]; Γ₁ from
/// [`MsdFoh`] with a pressure ramp, 0 without) and, optionally, the
/// derivatives with respect to m, d, k (zero when not asked for).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disc {
    pub phi: [[f64; 2]; 2],
    pub gamma: [f64; 2],
    pub gamma1: [f64; 2],
    /// ∂Φ/∂(m, d, k), ∂Γ/∂(m, d, k) and ∂Γ₁/∂(m, d, k).
    pub dphi: [[[f64; 2]; 2]; 3],
    pub dgamma: [[f64; 2]; 3],
    pub dgamma1: [[f64; 2]; 3],
}

impl Disc {
    /// Φ, Γ (and Γ₁ when `ramp`) only.
    pub fn new(m: f64, d: f64, k_eff: f64, ts: f64, ramp: bool) -> Self {
        let z = MsdZoh::new(m, d, k_eff, ts);
        let gamma1 = if ramp { MsdFoh::new(m, d, k_eff, ts).gamma1 } else { [0.0; 2] };
        Self { phi: z.phi, gamma: z.gamma, gamma1, dphi: [[[0.0; 2]; 2]; 3], dgamma: [[0.0; 2]; 3], dgamma1: [[0.0; 2]; 3] }
    }
    /// Φ, Γ, Γ₁ and their derivatives with respect to m, d and k (k_eff = k + k_extra).
    pub fn with_derivatives(m: f64, d: f64, k_eff: f64, ts: f64, ramp: bool) -> Self {
        let (z, der) = MsdZoh::with_derivatives(m, d, k_eff, ts);
        let mut disc = Self { phi: z.phi, gamma: z.gamma, gamma1: [0.0; 2], dphi: der.dphi, dgamma: der.dgamma, dgamma1: [[0.0; 2]; 3] };
        if ramp {
            let (f, fd) = MsdFoh::with_derivatives(m, d, k_eff, ts);
            disc.gamma1 = f.gamma1;
            disc.dgamma1 = fd.dgamma1;
        }
        disc
    }
}

/// Inputs of one simulation: uniformly sampled known force and the initial state.
#[derive(Debug, Clone, Copy)]
pub struct SimInput<'a> {
    /// Sample interval T, s.
    pub ts: f64,
    /// Known part of the net force per sample, N: K u + A p_bel + the
    /// virtual terms' constant (without −m g, F_off and friction).
    pub f_known: &'a [f64],
    /// With the pressure read as a ramp ([`Hold::Foh`]): its change over
    /// each sample, `ΔP_k = A·(p_bel,k+1 − p_bel,k)`, N (one per sample, the
    /// last 0). Empty: the pressure is held ([`Hold::Zoh`]).
    pub f_ramp: &'a [f64],
    /// Initial height, m.
    pub h0: f64,
    /// Initial velocity, m/s.
    pub v0: f64,
}

/// Known force per sample for the given inputs (SI) and constants.
pub fn known_force(c: &ModelConstants, p_bel: &[f64], u: Option<&[f64]>) -> Vec<f64> {
    let fv = c.f_virtual();
    match u {
        Some(u) => p_bel.iter().zip(u).map(|(p, u)| c.force_per_duty * u + c.area * p + fv).collect(),
        None => p_bel.iter().map(|p| c.area * p + fv).collect(),
    }
}

/// The pressure ramp of [`SimInput::f_ramp`] for `hold`: `A·(p_{k+1} − p_k)`
/// (N), the last entry 0; empty for [`Hold::Zoh`].
pub fn pressure_ramp(c: &ModelConstants, p_bel: &[f64], hold: Hold) -> Vec<f64> {
    match hold {
        Hold::Zoh => Vec::new(),
        Hold::Foh => {
            let mut r: Vec<f64> = p_bel.windows(2).map(|w| c.area * (w[1] - w[0])).collect();
            if !p_bel.is_empty() {
                r.push(0.0);
            }
            r
        }
    }
}

/// Whether `inp` reads the pressure as a ramp: `f_ramp` has one entry per
/// sample. (Empty is the held pressure; any other length is a caller's
/// error, caught in debug builds and read as held.)
fn has_ramp(inp: &SimInput<'_>) -> bool {
    debug_assert!(inp.f_ramp.is_empty() || inp.f_ramp.len() == inp.f_known.len(), "f_ramp: one entry per sample or none");
    !inp.f_ramp.is_empty() && inp.f_ramp.len() == inp.f_known.len()
}

/// Simulate the model: the height at every sample (m), `out.len() == f_known.len()`.
/// `out[0]` is the initial height; `out[i+1]` follows from the input held over
/// sample `i`.
pub fn simulate(c: &ModelConstants, p: &ModelParams, inp: &SimInput<'_>, out: &mut Vec<f64>) {
    let disc = Disc::new(p.mass, p.damping, p.stiffness + c.k_extra(), inp.ts, has_ramp(inp));
    let n = inp.f_known.len();
    out.clear();
    out.resize(n, 0.0);
    run_plain(c, p, inp, &disc, |i, h| out[i] = h);
}

/// Simulate and compute the sensitivities of the height to the free
/// parameters: `jac` is column-major `n × free.len()` (`jac[j*n + i] = ∂h_i/∂θ_j`).
pub fn simulate_with_sensitivities(
    c: &ModelConstants,
    p: &ModelParams,
    free: FreeSet,
    inp: &SimInput<'_>,
    out: &mut Vec<f64>,
    jac: &mut Vec<f64>,
) {
    let n = inp.f_known.len();
    let np = free.len();
    out.clear();
    out.resize(n, 0.0);
    jac.clear();
    jac.resize(n * np, 0.0);
    for_each_sensitivity(c, p, free, inp, |i, h, s| {
        out[i] = h;
        for (j, sj) in s.iter().enumerate() {
            jac[j * n + i] = *sj;
        }
    });
}

/// Run the model with sensitivities and call `visit(i, h_i, ∂h_i/∂θ)` for
/// every sample, without storing the Jacobian (the fit accumulates JᵀJ, Jᵀr
/// and ‖r‖² on the fly).
pub fn for_each_sensitivity<F: FnMut(usize, f64, &[f64])>(
    c: &ModelConstants,
    p: &ModelParams,
    free: FreeSet,
    inp: &SimInput<'_>,
    visit: F,
) {
    let ramp = has_ramp(inp);
    let disc = Disc::with_derivatives(p.mass, p.damping, p.stiffness + c.k_extra(), inp.ts, ramp);
    match free.len() {
        // the pressure ramp's terms only where there is a ramp (a loop each)
        3 if !ramp => run_sens::<3, false, F>(c, p, free, inp, &disc, visit),
        3 => run_sens::<3, true, F>(c, p, free, inp, &disc, visit),
        4 if !ramp => run_sens::<4, false, F>(c, p, free, inp, &disc, visit),
        4 => run_sens::<4, true, F>(c, p, free, inp, &disc, visit),
        _ if !ramp => run_sens::<5, false, F>(c, p, free, inp, &disc, visit),
        _ => run_sens::<5, true, F>(c, p, free, inp, &disc, visit),
    }
}

use crate::plant::{clamp_to_stops as clamp_stops, stick_slip_step as friction_step, Motion as StepKind};

fn run_plain<F: FnMut(usize, f64)>(c: &ModelConstants, p: &ModelParams, inp: &SimInput<'_>, disc: &Disc, mut visit: F) {
    let k_eff = p.stiffness + c.k_extra();
    let fc = p.friction.max(0.0);
    let f_const = -p.mass * c.gravity + p.offset;
    let stroke = c.stroke;
    let ph = disc.phi;
    let g = disc.gamma;
    let g1 = disc.gamma1;
    let (mut h, mut v) = (inp.h0.clamp(0.0, stroke), inp.v0);
    let ramp = has_ramp(inp);
    for (i, fk) in inp.f_known.iter().enumerate() {
        visit(i, h);
        let f_ext = fk + f_const;
        let dp = if ramp { inp.f_ramp[i] } else { 0.0 };
        if fc == 0.0 {
            let mut hn = ph[0][0] * h + ph[0][1] * v + g[0] * f_ext;
            let mut vn = ph[1][0] * h + ph[1][1] * v + g[1] * f_ext;
            if ramp {
                hn += g1[0] * dp;
                vn += g1[1] * dp;
            }
            (h, v) = (hn, vn);
        } else {
            let (hn, vn, kind) = friction_step(&ph, &g, h, v, f_ext, fc, k_eff);
            (h, v) = if ramp { ramped(hn, vn, kind, g1, dp) } else { (hn, vn) };
        }
        clamp_stops(&mut h, &mut v, stroke);
    }
}

/// A free step of the stick–slip rule plus the pressure ramp `Γ₁·ΔP`
/// (a stuck plate stays stuck; a zeroed velocity stays zero).
#[inline]
fn ramped(hn: f64, vn: f64, kind: StepKind, g1: [f64; 2], dp: f64) -> (f64, f64) {
    match kind {
        StepKind::Stuck => (hn, vn),
        StepKind::Free { v_zeroed: true, .. } => (hn + g1[0] * dp, vn),
        StepKind::Free { v_zeroed: false, .. } => (hn + g1[0] * dp, vn + g1[1] * dp),
    }
}

/// The sensitivity pass; `RAMP` says whether `inp.f_ramp` holds one entry
/// per sample (FOH pressure) or is empty (ZOH: the ramp terms vanish).
fn run_sens<const NP: usize, const RAMP: bool, F: FnMut(usize, f64, &[f64])>(
    c: &ModelConstants,
    p: &ModelParams,
    free: FreeSet,
    inp: &SimInput<'_>,
    disc: &Disc,
    mut visit: F,
) {
    debug_assert_eq!(free.len(), NP);
    let k_eff = p.stiffness + c.k_extra();
    let fc = p.friction.max(0.0);
    let f_const = -p.mass * c.gravity + p.offset;
    let stroke = c.stroke;
    let ph = disc.phi;
    let g = disc.gamma;
    let dph = disc.dphi;
    let dg = disc.dgamma;
    let g1 = disc.gamma1;
    let dg1 = disc.dgamma1;
    // ∂F/∂θ: −g for m, 1 for the offset, −sgn for the friction (set per step).
    let mut df = [0.0f64; NP];
    df[0] = -c.gravity;
    if free.offset {
        df[3] = 1.0;
    }
    let i_fc = if free.friction { Some(3 + free.offset as usize) } else { None };
    let (mut h, mut v) = (inp.h0.clamp(0.0, stroke), inp.v0);
    // sh[j] = ∂h/∂θ_j, sv[j] = ∂v/∂θ_j
    let mut sh = [0.0f64; NP];
    let mut sv = [0.0f64; NP];
    for (i, fk) in inp.f_known.iter().enumerate() {
        visit(i, h, &sh);
        let f_ext = fk + f_const;
        let dp = if RAMP { inp.f_ramp[i] } else { 0.0 };
        let (hn, vn, kind) = if fc == 0.0 {
            let mut hn = ph[0][0] * h + ph[0][1] * v + g[0] * f_ext;
            let mut vn = ph[1][0] * h + ph[1][1] * v + g[1] * f_ext;
            if RAMP {
                hn += g1[0] * dp;
                vn += g1[1] * dp;
            }
            (hn, vn, StepKind::Free { fric_sign: 0.0, v_zeroed: false })
        } else {
            let (hn, vn, kind) = friction_step(&ph, &g, h, v, f_ext, fc, k_eff);
            let (hn, vn) = if RAMP { ramped(hn, vn, kind, g1, dp) } else { (hn, vn) };
            (hn, vn, kind)
        };
        match kind {
            StepKind::Stuck => {
                // h held, v = 0: ∂h carries over, ∂v = 0.
                sv = [0.0; NP];
            }
            StepKind::Free { fric_sign, v_zeroed } => {
                let f = f_ext - fc * fric_sign;
                if let Some(k) = i_fc {
                    df[k] = -fric_sign;
                }
                let mut nh = [0.0f64; NP];
                let mut nv = [0.0f64; NP];
                for j in 0..NP {
                    // Φ S + Γ ∂F/∂θ
                    nh[j] = ph[0][0] * sh[j] + ph[0][1] * sv[j] + g[0] * df[j];
                    nv[j] = ph[1][0] * sh[j] + ph[1][1] * sv[j] + g[1] * df[j];
                }
                for j in 0..3 {
                    // + ∂Φ x + ∂Γ F (+ ∂Γ₁ ΔP) for m, d, k
                    nh[j] += dph[j][0][0] * h + dph[j][0][1] * v + dg[j][0] * f;
                    nv[j] += dph[j][1][0] * h + dph[j][1][1] * v + dg[j][1] * f;
                    if RAMP {
                        nh[j] += dg1[j][0] * dp;
                        nv[j] += dg1[j][1] * dp;
                    }
                }
                sh = nh;
                sv = if v_zeroed { [0.0; NP] } else { nv };
            }
        }
        (h, v) = (hn, vn);
        if clamp_stops(&mut h, &mut v, stroke) {
            sh = [0.0; NP];
            if v == 0.0 {
                sv = [0.0; NP];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consts() -> ModelConstants {
        ModelConstants::identification(&RigParams::default())
    }

    #[test]
    fn sensitivities_match_finite_differences_of_the_simulation() {
        let c = consts();
        let n = 3000;
        let ts = 1e-3;
        let p_bel: Vec<f64> = (0..n).map(|i| if (i / 700) % 2 == 0 { 600.0 } else { 1400.0 }).collect();
        let f = known_force(&c, &p_bel, None);
        let inp = SimInput { ts, f_known: &f, f_ramp: &[], h0: 1.5e-3, v0: 0.0 };
        let free = FreeSet { offset: true, friction: false };
        let p = ModelParams { mass: 0.95, damping: 81.0, stiffness: 157.0, friction: 0.0, offset: 0.3 };
        let (mut out, mut jac) = (Vec::new(), Vec::new());
        simulate_with_sensitivities(&c, &p, free, &inp, &mut out, &mut jac);
        let th = free.to_vec(&p);
        for j in 0..free.len() {
            let eps = 1e-6 * th[j].abs().max(1.0);
            let mut a = th.clone();
            let mut b = th.clone();
            a[j] += eps;
            b[j] -= eps;
            let (mut oa, mut ob) = (Vec::new(), Vec::new());
            simulate(&c, &free.apply(&p, &a), &inp, &mut oa);
            simulate(&c, &free.apply(&p, &b), &inp, &mut ob);
            let scale = (0..n).map(|i| jac[j * n + i].abs()).fold(0.0, f64::max);
            for i in 0..n {
                let fd = (oa[i] - ob[i]) / (2.0 * eps);
                assert!((fd - jac[j * n + i]).abs() <= 1e-5 * scale, "j={j} i={i}: fd {fd} vs {}", jac[j * n + i]);
            }
        }
    }

    /// The same with the pressure as a ramp (FOH), with and without friction.
    #[test]
    fn ramp_sensitivities_match_finite_differences() {
        let c = consts();
        let n = 3000;
        let ts = 1e-3;
        let p_bel: Vec<f64> = (0..n).map(|i| 1000.0 + 400.0 * (i as f64 * 0.004).sin() + if (i / 700) % 2 == 0 { 0.0 } else { 300.0 }).collect();
        let f = known_force(&c, &p_bel, None);
        let ramp = pressure_ramp(&c, &p_bel, Hold::Foh);
        assert_eq!(ramp.len(), n);
        assert!(pressure_ramp(&c, &p_bel, Hold::Zoh).is_empty());
        let inp = SimInput { ts, f_known: &f, f_ramp: &ramp, h0: 1.5e-2, v0: 0.0 };
        for (free, fric) in [(FreeSet { offset: true, friction: false }, 0.0), (FreeSet { offset: false, friction: true }, 0.4)] {
            let p = ModelParams { mass: 0.95, damping: 81.0, stiffness: 157.0, friction: fric, offset: 0.3 };
            let (mut out, mut jac) = (Vec::new(), Vec::new());
            simulate_with_sensitivities(&c, &p, free, &inp, &mut out, &mut jac);
            let mut plain = Vec::new();
            simulate(&c, &p, &inp, &mut plain);
            assert_eq!(out, plain, "the sensitivity pass and the plain simulation agree");
            let th = free.to_vec(&p);
            for j in 0..3 {
                let eps = 1e-6 * th[j].abs().max(1.0);
                let (mut a, mut b) = (th.clone(), th.clone());
                a[j] += eps;
                b[j] -= eps;
                let (mut oa, mut ob) = (Vec::new(), Vec::new());
                simulate(&c, &free.apply(&p, &a), &inp, &mut oa);
                simulate(&c, &free.apply(&p, &b), &inp, &mut ob);
                let scale = (0..n).map(|i| jac[j * n + i].abs()).fold(0.0, f64::max);
                let bad = (0..n).filter(|&i| ((oa[i] - ob[i]) / (2.0 * eps) - jac[j * n + i]).abs() > 1e-5 * scale).count();
                // with friction, samples next to a stick/slip switch are not differentiable
                assert!(bad <= if fric > 0.0 { n / 100 } else { 0 }, "j={j} friction {fric}: {bad} samples off");
            }
        }
    }

    /// The ramp changes the response like a half-sample earlier input: a
    /// pressure ramp read as FOH gives the exact response to the ramp
    /// (closed form of the discretization's own test), ZOH lags it.
    #[test]
    fn foh_pressure_is_exact_for_a_pressure_ramp() {
        let c = ModelConstants { virtual_enabled: false, gravity: 0.0, stroke: 1.0, ..consts() };
        let ts = 1e-3;
        let n = 2000;
        let slope = 2000.0; // Pa/s
        let p_bel: Vec<f64> = (0..n).map(|i| slope * i as f64 * ts).collect();
        let f = known_force(&c, &p_bel, None);
        let ramp = pressure_ramp(&c, &p_bel, Hold::Foh);
        let p = ModelParams { mass: 0.95, damping: 81.0, stiffness: 157.0, friction: 0.0, offset: 0.0 };
        let (mut foh, mut zoh) = (Vec::new(), Vec::new());
        simulate(&c, &p, &SimInput { ts, f_known: &f, f_ramp: &ramp, h0: 0.0, v0: 0.0 }, &mut foh);
        simulate(&c, &p, &SimInput { ts, f_known: &f, f_ramp: &[], h0: 0.0, v0: 0.0 }, &mut zoh);
        // closed form: m h'' + d h' + k h = A·slope·t from rest
        let cf = c.area * slope;
        let disc = (81.0f64 * 81.0 - 4.0 * 0.95 * 157.0).sqrt();
        let (s1, s2) = ((-81.0 + disc) / 1.9, (-81.0 - disc) / 1.9);
        let hp0 = -cf * 81.0 / (157.0 * 157.0);
        let vp = cf / 157.0;
        let b = (-vp + s1 * hp0) / (s2 - s1);
        let a = -hp0 - b;
        let exact = |t: f64| cf / 157.0 * (t - 81.0 / 157.0) + a * (s1 * t).exp() + b * (s2 * t).exp();
        let worst = |v: &[f64]| (0..n).map(|i| (v[i] - exact(i as f64 * ts)).abs()).fold(0.0, f64::max);
        assert!(worst(&foh) < 1e-13, "FOH {}", worst(&foh));
        assert!(worst(&zoh) > 1e-6, "ZOH {}", worst(&zoh));
    }

    #[test]
    fn model_reproduces_the_virtual_rig_exactly() {
        use crate::plant::Rig;
        let rig_p = RigParams {
            virtual_enabled: true,
            friction: 1.5,
            noise_h: 0.0,
            noise_flow: 0.0,
            noise_p: 0.0,
            delay_steps: 0,
            ..RigParams::default()
        };
        let mut rig = Rig::new(rig_p, 1e-3, 0.0).unwrap();
        let n = 8000;
        let p_bel: Vec<f64> = (0..n).map(|i| [0.0, 600.0, 2200.0, 1000.0][(i / 2000) % 4]).collect();
        let mut h_rig = Vec::with_capacity(n);
        for &p in &p_bel {
            h_rig.push(rig.height());
            rig.step(0.0, p);
        }
        let c = ModelConstants::from_rig(&rig_p);
        let f = known_force(&c, &p_bel, None);
        let pl = rig_p.plant;
        let mp = ModelParams { mass: pl.mass, damping: pl.damping, stiffness: pl.stiffness, friction: 1.5, offset: 0.0 };
        let mut out = Vec::new();
        simulate(&c, &mp, &SimInput { ts: 1e-3, f_known: &f, f_ramp: &[], h0: 0.0, v0: 0.0 }, &mut out);
        let worst = out.iter().zip(&h_rig).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "worst {worst}");
        // and the stops were exercised (0 hPa: below the lower stop; 22 hPa: ≈ 32 mm)
        assert!(h_rig.iter().any(|&h| h == 0.0));
    }

    /// `--pressure-hold` spellings: each name reads back to its hold, and
    /// anything else (other case, empty, the other tool's words) is refused.
    #[test]
    fn hold_names_read_back_and_nothing_else_parses() {
        for h in [Hold::Zoh, Hold::Foh] {
            assert_eq!(Hold::parse(h.name()), Some(h));
        }
        assert_eq!(Hold::parse("foh"), Some(Hold::Foh));
        for bad in ["", "FOH", "linear", "zoh ", "first-order"] {
            assert_eq!(Hold::parse(bad), None, "{bad:?}");
        }
    }
}
