//! McFarlane–Glover normalized-coprime-factor H∞ loop shaping.
//!
//! References: D. McFarlane, K. Glover, IEEE TAC 37(6), 1992; S. Skogestad,
//! I. Postlethwaite, *Multivariable Feedback Control*, 2nd ed., §9.4.
//!
//! Procedure: the plant `G` is shaped, `G_s = W2·G·W1`; for the shaped plant
//! `G_s = (A, B, C, D)` with `S = I + DᵀD`, `R = I + DDᵀ`,
//! `A_r = A − B S⁻¹ Dᵀ C`, the two AREs
//!
//! - `A_rᵀ X + X A_r − X B S⁻¹ Bᵀ X + Cᵀ R⁻¹ C = 0` (control),
//! - `A_r Z + Z A_rᵀ − Z Cᵀ R⁻¹ C Z + B S⁻¹ Bᵀ = 0` (filter),
//!
//! give `γ_min = sqrt(1 + ρ(XZ))` (so the stability margin is
//! `ε_max = 1/γ_min`). For `γ = factor·γ_min`, `L = (1 − γ²)I + XZ`,
//! `F = −S⁻¹(DᵀC + BᵀX)`, the central controller in **positive feedback**
//! (`u = K_s y_s`, S&P (9.66)–(9.68)) is written in descriptor form
//!
//! `Lᵀ ẋ = [Lᵀ(A + BF) + γ² Z Cᵀ (C + DF)] x + γ² Z Cᵀ y_s`, `u = Bᵀ X x − Dᵀ y_s`,
//!
//! which is regular for `γ > γ_min`. At `γ = γ_min`, `L` is singular (its null
//! space is the top eigenvector of XZ) and the corresponding state is
//! algebraic; [`ncf_central_controller`] eliminates it through an SVD of `Lᵀ`,
//! which is what makes the optimal controller one order lower.
//!
//! **Sign convention.** The crate's controllers take `e = r − y` (negative
//! feedback). The positive-feedback controller of the textbook formulas is
//! therefore negated at the boundary: `K = −W1·K_s·W2`. It never leaves this
//! module: the public result hands out only an [`ErrorController`], whose
//! input is by construction the error `e = r − y`.

// `!(a > b)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::DMatrix;

use super::lti::{balance_state, psd_sqrt, LtiError, StateSpace};
use super::riccati::{care, RiccatiError};
use crate::params::ControlParams;

/// Failure of the loop-shaping design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoopShapingError {
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// One of the two Riccati equations has no (accurate) stabilizing solution:
    /// the shaped plant is not stabilizable/detectable.
    #[error("{which} Riccati equation: {source}")]
    Riccati { which: &'static str, source: RiccatiError },
    /// γ factor below 1 (no controller exists) or not finite.
    #[error("γ factor {0} must be a finite number ≥ 1")]
    Factor(f64),
    /// The descriptor form is not of index one (the algebraic part cannot be solved for).
    #[error("descriptor controller at γ_min is not of index one")]
    NotIndexOne,
    /// A design parameter is invalid (weights, scaling).
    #[error("invalid design parameter: {0}")]
    Param(String),
}

/// A continuous controller in the crate's convention: input the tracking
/// error `e = r − y` (h in m, flow in m³/s), output the duty `u`; closed
/// loop by negative feedback. Only this crate can construct one, from a
/// design whose sign has been checked, so a positive-feedback controller
/// cannot be passed where this is expected.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorController(StateSpace);

impl ErrorController {
    /// Wrap a system that is known to be in the `e = r − y` convention.
    pub(crate) fn from_error_convention(ss: StateSpace) -> Self {
        Self(ss)
    }
    /// The state-space realization (`e` → `u`).
    pub fn ss(&self) -> &StateSpace {
        &self.0
    }
    /// Number of states.
    pub fn order(&self) -> usize {
        self.0.order()
    }
}

/// The output weight `W2 = De⁻¹·diag(g_h/(1 + τ_h s), g_f(1 + τ_z s)/(1 + τ_p s))` of (12)–(13).
///
/// Realization, states (w_h, w_f): `w_h' = −w_h/τ_h + y_h`, output
/// `(g_h/τ_h) w_h / h_scale`; `w_f' = −w_f/τ_p + y_f`, output
/// `[g_f(1 − τ_z/τ_p)/τ_p · w_f + g_f τ_z/τ_p · y_f] / flow_scale`.
/// Fails with [`LoopShapingError::Param`] for non-positive time constants or scales.
pub fn output_weight(c: &ControlParams) -> Result<StateSpace, LoopShapingError> {
    for (v, name) in [
        (c.h_scale, "h_scale"),
        (c.flow_scale, "flow_scale"),
        (c.w_h_tau, "w_h_tau"),
        (c.w_f_tau, "w_f_tau"),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(LoopShapingError::Param(format!("{name} = {v} must be positive")));
        }
    }
    if !(c.w_f_zero >= 0.0 && c.w_h_gain.is_finite() && c.w_f_gain.is_finite() && c.w_f_zero.is_finite()) {
        return Err(LoopShapingError::Param("weight gains and the zero time constant must be finite (zero ≥ 0)".into()));
    }
    let a = DMatrix::from_row_slice(2, 2, &[-1.0 / c.w_h_tau, 0.0, 0.0, -1.0 / c.w_f_tau]);
    let b = DMatrix::identity(2, 2);
    let cm = DMatrix::from_row_slice(
        2,
        2,
        &[
            c.w_h_gain / c.w_h_tau / c.h_scale,
            0.0,
            0.0,
            c.w_f_gain * (1.0 - c.w_f_zero / c.w_f_tau) / c.w_f_tau / c.flow_scale,
        ],
    );
    let d = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, c.w_f_gain * c.w_f_zero / c.w_f_tau / c.flow_scale]);
    Ok(StateSpace::new(a, b, cm, d)?)
}

/// Result of the normalized-coprime-factor design.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopShapingDesign {
    /// Optimal γ of the shaped plant, `sqrt(1 + ρ(XZ))`.
    pub gamma_min: f64,
    /// γ used for the central controller, `factor·γ_min`.
    pub gamma: f64,
    /// Achieved stability margin `ε = 1/γ` (normalized coprime factor uncertainty).
    pub epsilon: f64,
    /// Relative residuals of the control and filter AREs.
    pub residual_x: f64,
    pub residual_z: f64,
    /// Condition number of X (2-norm), for information.
    pub cond_x: f64,
    /// Number of algebraic states eliminated (1 at γ = γ_min, 0 above).
    pub eliminated: usize,
    /// The shaped plant `W2·G·W1`.
    pub shaped_plant: StateSpace,
    /// The full controller `K = −W1·K_s·W2` in the `e = r − y` convention.
    pub controller: ErrorController,
}

/// The positive-feedback central controller `K_s` of the shaped plant (private).
struct PositiveFeedbackController(StateSpace);

/// Central controller with (γ_min, γ, eliminated states, residual X, residual Z, κ(X)).
type CentralController = (PositiveFeedbackController, f64, f64, usize, f64, f64, f64);

/// Solve the two AREs of the shaped plant; returns (X, Z, residuals).
fn ncf_riccati(gs: &StateSpace) -> Result<(DMatrix<f64>, DMatrix<f64>, f64, f64), LoopShapingError> {
    let (a, b, c, d) = (&gs.a, &gs.b, &gs.c, &gs.d);
    let (m, p) = (gs.inputs(), gs.outputs());
    let s = DMatrix::<f64>::identity(m, m) + d.transpose() * d;
    let r = DMatrix::<f64>::identity(p, p) + d * d.transpose();
    let si = s.lu().try_inverse().ok_or_else(|| LoopShapingError::Param("I + DᵀD singular".into()))?;
    let ri = r.lu().try_inverse().ok_or_else(|| LoopShapingError::Param("I + DDᵀ singular".into()))?;
    let ar = a - b * &si * d.transpose() * c;
    let x = care(&ar, &(b * &si * b.transpose()), &(c.transpose() * &ri * c))
        .map_err(|source| LoopShapingError::Riccati { which: "control (X)", source })?;
    let z = care(&ar.transpose(), &(c.transpose() * &ri * c), &(b * &si * b.transpose()))
        .map_err(|source| LoopShapingError::Riccati { which: "filter (Z)", source })?;
    Ok((x.x, z.x, x.residual, z.residual))
}

/// `ρ(XZ)` for symmetric positive semidefinite X, Z, as the largest
/// eigenvalue of the symmetric matrix `Rᵀ Z R` with `R Rᵀ = X`.
fn spectral_radius_xz(x: &DMatrix<f64>, z: &DMatrix<f64>) -> f64 {
    let r = psd_sqrt(x);
    let m = r.transpose() * z * &r;
    let m = (&m + m.transpose()) * 0.5;
    m.symmetric_eigenvalues().iter().fold(0.0f64, |acc, v| acc.max(*v))
}

/// The central controller of the shaped plant for `γ = factor·γ_min`, in
/// positive feedback, with the algebraic states of the descriptor form
/// eliminated. Returns (controller, γ_min, γ, eliminated, residuals, κ(X)).
fn ncf_central_controller(
    gs: &StateSpace,
    factor: f64,
) -> Result<CentralController, LoopShapingError> {
    if !(factor >= 1.0 && factor.is_finite()) {
        return Err(LoopShapingError::Factor(factor));
    }
    let (x, z, rx, rz) = ncf_riccati(gs)?;
    let rho = spectral_radius_xz(&x, &z);
    let gamma_min = (1.0 + rho).sqrt();
    let gamma = factor * gamma_min;
    let g2 = gamma * gamma;
    let (a, b, c, d) = (&gs.a, &gs.b, &gs.c, &gs.d);
    let (n, m, p) = (gs.order(), gs.inputs(), gs.outputs());
    let s = DMatrix::<f64>::identity(m, m) + d.transpose() * d;
    let si = s.lu().try_inverse().ok_or_else(|| LoopShapingError::Param("I + DᵀD singular".into()))?;
    let f = -(&si * (d.transpose() * c + b.transpose() * &x));
    // Descriptor form E ẋ = Ad x + Bd y, u = Cd x + Dd y with E = Lᵀ.
    let lt = (DMatrix::<f64>::identity(n, n) * (1.0 - g2) + &x * &z).transpose();
    let zc = &z * c.transpose();
    let ad = &lt * (a + b * &f) + &zc * (c + d * &f) * g2;
    let bd = &zc * g2;
    let cd = b.transpose() * &x;
    let dd = -d.transpose();
    // SVD of E: Uᵀ E V = Σ; z = Vᵀ x.
    let svd = lt.clone().svd(true, true);
    let (u, vt) = match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => return Err(LoopShapingError::NotIndexOne),
    };
    let sig = svd.singular_values;
    let smax = sig.max();
    // At the optimum (factor = 1) exactly the rank drop of L is eliminated:
    // the directions whose singular value is at rounding level of the
    // (ill-conditioned) XZ. Above the optimum, E is regular.
    let q = if factor == 1.0 {
        let tol = 1e-8 * smax;
        sig.iter().filter(|s| **s <= tol).count().max(1)
    } else {
        0
    };
    let r = n - q;
    if r > 0 && !(sig[r - 1] > 0.0) {
        return Err(LoopShapingError::NotIndexOne);
    }
    let v = vt.transpose();
    let at = u.transpose() * &ad * &v;
    let bt = u.transpose() * &bd;
    let ct = &cd * &v;
    let (a11, a12, a21, a22) = (
        at.view((0, 0), (r, r)).into_owned(),
        at.view((0, r), (r, q)).into_owned(),
        at.view((r, 0), (q, r)).into_owned(),
        at.view((r, r), (q, q)).into_owned(),
    );
    let (b1, b2) = (bt.rows(0, r).into_owned(), bt.rows(r, q).into_owned());
    let (c1, c2) = (ct.columns(0, r).into_owned(), ct.columns(r, q).into_owned());
    let (ak, bk, ck, dk) = if q == 0 {
        (a11, b1, c1, dd)
    } else {
        let lu = a22.lu();
        let a22_scale = at.amax().max(f64::MIN_POSITIVE);
        let pivmin = (0..q).map(|i| lu.u()[(i, i)].abs()).fold(f64::INFINITY, f64::min);
        if !(pivmin > 1e-12 * a22_scale) {
            return Err(LoopShapingError::NotIndexOne);
        }
        let x21 = lu.solve(&a21).ok_or(LoopShapingError::NotIndexOne)?;
        let xb2 = lu.solve(&b2).ok_or(LoopShapingError::NotIndexOne)?;
        (&a11 - &a12 * &x21, &b1 - &a12 * &xb2, &c1 - &c2 * &x21, &dd - &c2 * &xb2)
    };
    // Σ1 ż1 = …: scale rows by 1/σᵢ.
    let mut ak = ak;
    let mut bk = bk;
    for i in 0..r {
        let si = 1.0 / sig[i];
        ak.row_mut(i).scale_mut(si);
        bk.row_mut(i).scale_mut(si);
    }
    let _ = p;
    let cond_x = {
        let e = x.symmetric_eigenvalues();
        let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v.abs()), hi.max(v.abs())));
        if lo > 0.0 { hi / lo } else { f64::INFINITY }
    };
    let ks = StateSpace::new(ak, bk, ck, dk)?;
    Ok((PositiveFeedbackController(ks), gamma_min, gamma, q, rx, rz, cond_x))
}

/// The full loop-shaping design: shaped plant `G_s = W2·G·W1`, central
/// controller `K_s` for `γ = factor·γ_min`, returned as
/// `K = −W1·K_s·W2` in the `e = r − y` convention.
///
/// `g`: plant (inputs u, outputs y); `w1`: input weight (square, inputs u);
/// `w2`: output weight (square, outputs y). `factor ≥ 1`.
/// Errors: [`LoopShapingError::Factor`], [`LoopShapingError::Riccati`] if
/// the shaped plant is not stabilizable and detectable,
/// [`LoopShapingError::NotIndexOne`], [`LoopShapingError::Lti`] on shape errors.
pub fn design(g: &StateSpace, w1: &StateSpace, w2: &StateSpace, factor: f64) -> Result<LoopShapingDesign, LoopShapingError> {
    let gs = w1.series(g)?.series(w2)?;
    let (ks, gamma_min, gamma, eliminated, residual_x, residual_z, cond_x) = ncf_central_controller(&gs, factor)?;
    // Positive feedback u = W1 K_s W2 y  ⇔  u = K (r − y) with K = −W1 K_s W2.
    let k = balance_state(&w2.series(&ks.0)?.series(w1)?.scale_output(-1.0));
    Ok(LoopShapingDesign {
        gamma_min,
        gamma,
        epsilon: 1.0 / gamma,
        residual_x,
        residual_z,
        cond_x,
        eliminated,
        shaped_plant: gs,
        controller: ErrorController::from_error_convention(k),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lti::C64;

    /// SISO first-order plant 1/(s+1) with unit weights: known closed form.
    /// The AREs read −2X − X² + 1 = 0, so X = Z = sqrt(2) − 1 and
    /// γ_min = sqrt(1 + X Z).
    #[test]
    fn first_order_gamma_closed_form() {
        let g = StateSpace::new(
            DMatrix::from_element(1, 1, -1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let one = StateSpace::gain(DMatrix::identity(1, 1));
        let d = design(&g, &one, &one, 1.0).unwrap();
        let x = 2f64.sqrt() - 1.0;
        let want = (1.0 + x * x).sqrt();
        assert!((d.gamma_min - want).abs() < 1e-13, "{} vs {want}", d.gamma_min);
        assert_eq!(d.eliminated, 1);
        // Optimal controller of a first-order plant is static.
        assert_eq!(d.controller.order(), 0);
    }

    /// A plant with feedthrough, G = 0.5 + 1/(s+1), unit weights: the
    /// generalized AREs of the normalized coprime factors (Skogestad &
    /// Postlethwaite 2005, Multivariable Feedback Control, §9.4.1) with
    /// S = R = 1 + d² = 1.25 and A_r = a − b S⁻¹ d c = −1.4 read
    /// 2·A_r·X − X²/S + 1/R = 0, i.e. X² + 3.5 X − 1 = 0, and Z = X by
    /// symmetry: X = (√16.25 − 3.5)/2 and γ_min = √(1 + X Z).
    /// G = 0.5 + 1/(s+1): a = −1, b = c = 1, d = 0.5.
    fn with_feedthrough() -> StateSpace {
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        StateSpace::new(m(-1.0), m(1.0), m(1.0), m(0.5)).unwrap()
    }

    #[test]
    fn gamma_with_feedthrough_closed_form() {
        let g = with_feedthrough();
        let one = StateSpace::gain(DMatrix::identity(1, 1));
        let d = design(&g, &one, &one, 1.0).unwrap();
        let x = (16.25f64.sqrt() - 3.5) / 2.0;
        let want = (1.0 + x * x).sqrt();
        assert!((d.gamma_min - want).abs() < 1e-12, "{} vs {want}", d.gamma_min);
    }

    /// The central controller of a plant with feedthrough achieves its γ:
    /// for γ > γ_min the loop (positive feedback u = K_s y) is stable and
    /// the four-block ‖[I; K_s](I − G K_s)⁻¹[I, G]‖∞ lies in [γ_min, γ]
    /// (McFarlane & Glover 1990; Skogestad & Postlethwaite 2005, §9.4.1:
    /// no controller does better than γ_min = 1/b_opt). For SISO the
    /// four-block is the rank-one u vᵀ/(1 − G K_s), u = [1; K_s], v = [1, G],
    /// so σ̄ = √(1 + |K_s|²)·√(1 + |G|²)/|1 − G K_s|, with G = 0.5 + 1/(s+1)
    /// in closed form. Catches the controller formulas' S = I + DᵀD.
    #[test]
    fn central_controller_with_feedthrough_achieves_its_gamma() {
        let g = with_feedthrough();
        for factor in [1.05, 1.3] {
            let (ks, gamma_min, gamma, ..) = ncf_central_controller(&g, factor).unwrap();
            let loop_ = g.feedback(&ks.0, false).unwrap();
            assert!(loop_.is_stable().unwrap(), "factor {factor}: the closed loop is unstable");
            let mut worst: f64 = 0.0;
            for i in 0..=4000 {
                let w = 10f64.powf(-3.0 + 6.0 * i as f64 / 4000.0);
                let s = C64::new(0.0, w);
                let gj = C64::new(1.0, 0.0) / (s + 1.0) + 0.5;
                let kj = ks.0.freq_resp(w).unwrap()[(0, 0)];
                let sv = (1.0 + kj.norm_sqr()).sqrt() * (1.0 + gj.norm_sqr()).sqrt() / (C64::new(1.0, 0.0) - gj * kj).norm();
                worst = worst.max(sv);
            }
            assert!(worst <= gamma * (1.0 + 1e-9), "factor {factor}: four-block {worst} > γ = {gamma}");
            assert!(worst >= gamma_min * (1.0 - 1e-3), "factor {factor}: four-block {worst} below γ_min = {gamma_min}");
            // and it is the textbook central controller (Skogestad &
            // Postlethwaite 2005, eq. 9.66), written out here for the
            // one-state plant a = −1, b = c = 1, d = 0.5 with X = Z the
            // root of X² + 3.5 X − 1 = 0 (gamma_with_feedthrough_closed_form):
            // F = −S⁻¹(dc + bX), L = 1 − γ² + XZ,
            // K_s = [a + bF + γ²Zc(c + dF)/L, γ²Zc/L; bX, −d]
            let (a, b, c, dd) = (-1.0, 1.0, 1.0, 0.5);
            let x = (16.25f64.sqrt() - 3.5) / 2.0;
            let z = x;
            let g2 = gamma * gamma;
            let f = -(dd * c + b * x) / (1.0 + dd * dd);
            let l = 1.0 - g2 + x * z;
            let (ak, bk, ck, dk) = (a + b * f + g2 * z * c * (c + dd * f) / l, g2 * z * c / l, b * x, -dd);
            for w in [0.0, 0.3, 1.0, 3.0, 30.0] {
                let want = C64::new(ck * bk, 0.0) / (C64::new(0.0, w) - ak) + dk;
                let got = ks.0.freq_resp(w).unwrap()[(0, 0)];
                assert!((got - want).norm() <= 1e-9 * want.norm().max(1.0), "factor {factor}, ω = {w}: K_s = {got}, textbook {want}");
            }
        }
    }

    /// At γ_min exactly the rank drop of L = (1 − γ²)I + XZ is eliminated,
    /// judged relative to L's largest singular value: two decoupled
    /// channels 1/(s+1) and 1/(s+1.0002) (X_i = √(a_i² + 1) − a_i) give L
    /// one zero singular value and one of ≈5e-5 — small, but not a rank
    /// drop — so one state goes and the controller keeps one.
    #[test]
    fn only_the_rank_drop_is_eliminated_at_gamma_min() {
        let (a1, a2) = (1.0f64, 1.0002f64);
        let g = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[-a1, 0.0, 0.0, -a2]),
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2),
            DMatrix::zeros(2, 2),
        )
        .unwrap();
        let one = StateSpace::gain(DMatrix::identity(2, 2));
        let d = design(&g, &one, &one, 1.0).unwrap();
        let x = |a: f64| (a * a + 1.0).sqrt() - a;
        let want = (1.0 + x(a1).powi(2)).sqrt();
        assert!((d.gamma_min - want).abs() < 1e-12, "{} vs {want}", d.gamma_min);
        assert!((x(a1).powi(2) - x(a2).powi(2)).abs() < 1e-4, "the second singular value is small");
        assert_eq!(d.eliminated, 1);
        assert_eq!(d.controller.order(), 1);
        // κ(X) of the diagonal X = diag(x(a1), x(a2)) reported with the design
        assert!((d.cond_x - x(a1) / x(a2)).abs() < 1e-9, "κ(X) = {}", d.cond_x);
    }

    /// The defining property: the central controller achieves
    /// ‖[I; K](I − G_s K)⁻¹ [I, G_s]‖∞ = γ (positive feedback form), here
    /// checked for the shaped test-lung plant with factor 1.1 and 1.
    #[test]
    fn central_controller_achieves_gamma() {
        let p = crate::params::PlantParams::default();
        let c = ControlParams::default();
        let nm = crate::plant::nominal_model(&p);
        let g = StateSpace::new(
            DMatrix::from_column_slice(2, 2, nm.a.as_slice()),
            DMatrix::from_column_slice(2, 1, nm.b.as_slice()),
            DMatrix::from_column_slice(2, 2, nm.c.as_slice()),
            DMatrix::zeros(2, 1),
        )
        .unwrap();
        let w2 = output_weight(&c).unwrap();
        let one = StateSpace::gain(DMatrix::identity(1, 1));
        for factor in [1.1, 1.0] {
            let d = design(&g, &one, &w2, factor).unwrap();
            // Build K_s (positive feedback, shaped-plant coordinates): the
            // controller seen from y_s is −K W2⁻¹, so evaluate pointwise.
            let gs = &d.shaped_plant;
            let mut peak: f64 = 0.0;
            for k in 0..400 {
                let w = 10f64.powf(-4.0 + 9.0 * k as f64 / 399.0);
                let gsv = gs.freq_resp(w).unwrap(); // 2×1
                let kv = d.controller.ss().freq_resp(w).unwrap(); // 1×2, e → u
                let w2v = w2.freq_resp(w).unwrap(); // 2×2
                let w2i = w2v.clone().try_inverse().unwrap();
                let ks = -(kv * w2i); // 1×2, positive feedback on y_s
                // T = [I; Ks](I − Gs Ks)⁻¹ [I, Gs]  (3×3)
                let i2 = DMatrix::<C64>::identity(2, 2);
                let sinv = (&i2 - &gsv * &ks).try_inverse().unwrap();
                let mut left = DMatrix::<C64>::zeros(3, 2);
                left.view_mut((0, 0), (2, 2)).copy_from(&i2);
                left.view_mut((2, 0), (1, 2)).copy_from(&ks);
                let mut right = DMatrix::<C64>::zeros(2, 3);
                right.view_mut((0, 0), (2, 2)).copy_from(&i2);
                right.view_mut((0, 2), (2, 1)).copy_from(&gsv);
                let t = left * sinv * right;
                peak = peak.max(crate::control::lti::sigma_max(&t));
            }
            assert!(peak <= d.gamma * (1.0 + 1e-6), "factor {factor}: peak {peak} > γ {}", d.gamma);
            assert!(peak >= d.gamma_min * 0.98, "factor {factor}: peak {peak} ≪ γ_min {}", d.gamma_min);
            if factor == 1.0 {
                assert_eq!(d.controller.order(), 5);
            } else {
                assert_eq!(d.controller.order(), 6);
            }
        }
    }
}
