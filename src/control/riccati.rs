//! Continuous algebraic Riccati and Lyapunov equation solvers.
//!
//! [`care`] solves `AᵀX + XA − XGX + Q = 0` for the stabilizing solution;
//! [`lyap`] solves `AX + XAᵀ + Q = 0`. Both return the solution together with
//! its relative residual, so a caller can see how well the equation is met.
//!
//! Accuracy for ill-conditioned solutions (κ(X) ~ 1e6 and more, as in the
//! loop-shaping design of the test lung) comes from a two-stage method: a
//! first solution from the matrix sign function of the Hamiltonian (Newton
//! iteration with determinant scaling), then Newton–Kleinman refinement in
//! correction form, each step solving a Lyapunov equation for the correction
//! with the current closed-loop matrix. The Lyapunov solver uses the
//! Kronecker form with LU and iterative refinement, which is exact to rounding
//! for the small orders of this crate (n ≤ [`LYAP_MAX_ORDER`]).

// `!(a > b)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::DMatrix;

use super::lti::eigenvalues;

/// Largest order the Kronecker Lyapunov solver accepts (n² unknowns).
pub const LYAP_MAX_ORDER: usize = 40;

/// Relative residual above which a solution is reported as inaccurate.
pub const MAX_RESIDUAL: f64 = 1e-8;

/// A solution with its relative residual.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The solution matrix (symmetric when the data are).
    pub x: DMatrix<f64>,
    /// Relative residual ‖R(X)‖_F / (sum of the Frobenius norms of the terms).
    pub residual: f64,
}

/// Failure of a Riccati/Lyapunov solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    #[error("dimension mismatch: {0}")]
    Shape(String),
    #[error("input contains NaN or infinity")]
    NonFinite,
    /// The Hamiltonian has eigenvalues on (or numerically at) the imaginary
    /// axis, or its stable invariant subspace is not a graph `[I; X]`: the
    /// pair is not stabilizable/detectable and no stabilizing solution exists.
    #[error("no stabilizing solution: {0}")]
    NoStabilizingSolution(String),
    /// The Lyapunov operator is singular: `λᵢ(A) + λⱼ(A) = 0` for some pair.
    #[error("singular Lyapunov equation: A has eigenvalues λi + λj ≈ 0")]
    SingularLyapunov,
    #[error("order {0} exceeds the solver's maximum {LYAP_MAX_ORDER}")]
    TooLarge(usize),
    /// The refined solution still misses the equation by more than [`MAX_RESIDUAL`].
    #[error("solution inaccurate: relative residual {0:e}")]
    Inaccurate(f64),
}

fn finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

fn sym(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// Solve the continuous Lyapunov equation `A X + X Aᵀ + Q = 0`.
///
/// Returns `X` (symmetric if `Q` is) and the relative residual
/// `‖AX + XAᵀ + Q‖_F / (2‖A‖_F‖X‖_F + ‖Q‖_F)`. The solution is unique iff
/// `λᵢ(A) + λⱼ(A) ≠ 0` for all pairs; for stable `A` and `Q ⪰ 0` it is
/// positive semidefinite. Fails with [`RiccatiError::SingularLyapunov`] when
/// the operator is singular, [`RiccatiError::TooLarge`] above
/// [`LYAP_MAX_ORDER`], [`RiccatiError::NonFinite`] on NaN/∞ input.
///
/// Method: `(I ⊗ A + A ⊗ I) vec X = −vec Q` by LU with partial pivoting and
/// two steps of iterative refinement.
pub fn lyap(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<Solution, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n || q.shape() != (n, n) {
        return Err(RiccatiError::Shape(format!("A {:?}, Q {:?}", a.shape(), q.shape())));
    }
    if n > LYAP_MAX_ORDER {
        return Err(RiccatiError::TooLarge(n));
    }
    if !finite(a) || !finite(q) {
        return Err(RiccatiError::NonFinite);
    }
    if n == 0 {
        return Ok(Solution { x: DMatrix::zeros(0, 0), residual: 0.0 });
    }
    let nn = n * n;
    // Column-major vec: vec(AX) = (I⊗A) vec X, vec(XAᵀ) = (A⊗I) vec X.
    let mut k = DMatrix::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + j * n;
            for l in 0..n {
                k[(row, i_col(l, j, n))] += a[(i, l)]; // (AX)_{ij} = Σ_l A_il X_lj
                k[(row, i_col(i, l, n))] += a[(j, l)]; // (XAᵀ)_{ij} = Σ_l X_il A_jl
            }
        }
    }
    // The operator's eigenvalues are λᵢ + λⱼ: reject a (numerically) singular one.
    let lam = eigenvalues(a).map_err(|_| RiccatiError::NonFinite)?;
    let lmax = lam.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let mut smin = f64::INFINITY;
    for li in &lam {
        for lj in &lam {
            smin = smin.min((li + lj).norm());
        }
    }
    if smin <= 1e-13 * lmax.max(f64::MIN_POSITIVE) {
        return Err(RiccatiError::SingularLyapunov);
    }
    let lu = k.clone().lu();
    let rhs = DMatrix::from_iterator(nn, 1, q.iter().map(|v| -v));
    let mut v = lu.solve(&rhs).ok_or(RiccatiError::SingularLyapunov)?;
    for _ in 0..2 {
        let r = &rhs - &k * &v;
        if let Some(dv) = lu.solve(&r) {
            v += dv;
        }
    }
    let mut x = DMatrix::from_column_slice(n, n, v.as_slice());
    if (q - q.transpose()).amax() <= 1e-14 * q.amax() {
        x = sym(&x);
    }
    if !finite(&x) {
        return Err(RiccatiError::SingularLyapunov);
    }
    let residual = lyap_residual(a, q, &x);
    Ok(Solution { x, residual })
}

#[inline]
fn i_col(i: usize, j: usize, n: usize) -> usize {
    i + j * n
}

/// Relative residual of `AX + XAᵀ + Q = 0`.
pub fn lyap_residual(a: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let r = a * x + x * a.transpose() + q;
    let den = 2.0 * a.norm() * x.norm() + q.norm();
    if den == 0.0 {
        0.0
    } else {
        r.norm() / den
    }
}

/// Riccati residual `R(X) = AᵀX + XA − XGX + Q`.
pub fn care_residual_matrix(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> DMatrix<f64> {
    let ax = a.transpose() * x;
    &ax + ax.transpose() - x * g * x + q
}

/// Relative residual `‖R(X)‖_F / (2‖AᵀX‖_F + ‖XGX‖_F + ‖Q‖_F)` of the CARE.
pub fn care_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let r = care_residual_matrix(a, g, q, x);
    let den = 2.0 * (a.transpose() * x).norm() + (x * g * x).norm() + q.norm();
    if den == 0.0 {
        0.0
    } else {
        r.norm() / den
    }
}

/// Matrix sign function by the scaled Newton iteration
/// `Z ← (cZ + (cZ)⁻¹)/2`, `c = |det Z|^{-1/n}` while far from convergence.
/// Fails when an iterate is singular or the iteration stalls — both happen
/// when the matrix has eigenvalues on or near the imaginary axis.
pub fn sign_function(h: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = h.nrows();
    let mut z = h.clone();
    let mut scaling = true;
    let mut last_change = f64::INFINITY;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let zi = lu.try_inverse().ok_or_else(|| RiccatiError::NoStabilizingSolution("sign iteration: singular iterate (eigenvalue on the imaginary axis)".into()))?;
        let c = if scaling {
            let logdet: f64 = (0..n).map(|i| lu.u()[(i, i)].abs().ln()).sum();
            let c = (-logdet / n as f64).exp();
            if c.is_finite() && c > 0.0 { c } else { 1.0 }
        } else {
            1.0
        };
        let znew = (&z * c + &zi / c) * 0.5;
        if !finite(&znew) {
            return Err(RiccatiError::NoStabilizingSolution("sign iteration diverged".into()));
        }
        let change = (&znew - &z).norm() / znew.norm();
        z = znew;
        if change < 1e-2 {
            scaling = false;
        }
        // Converged, or stalled at rounding level (the change stops
        // decreasing once Newton's quadratic phase is over).
        if change < 1e-12 || (change < 1e-6 && change >= 0.5 * last_change) {
            return Ok(z);
        }
        last_change = change;
    }
    accept_unconverged(z)
}

/// The last iterate of a sign iteration that used up its steps: accepted if
/// it is a sign matrix to 1e-6 (`‖Z² − I‖_F / √n < 1e-6`; quadratic
/// convergence stalls at rounding level for badly conditioned problems, and
/// the Riccati refinement follows anyway), refused naming the residual
/// otherwise.
fn accept_unconverged(z: DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = z.nrows();
    let e = (&z * &z - DMatrix::<f64>::identity(n, n)).norm() / (n as f64).sqrt();
    if e < 1e-6 {
        Ok(z)
    } else {
        Err(RiccatiError::NoStabilizingSolution(format!("sign iteration did not converge (‖Z²−I‖ = {e:e})")))
    }
}

/// Solve the continuous algebraic Riccati equation
///
/// `AᵀX + XA − XGX + Q = 0`, with `G = Gᵀ ⪰ 0`, `Q = Qᵀ`,
///
/// for the unique stabilizing solution `X = Xᵀ` (all eigenvalues of `A − GX`
/// in the open left half plane). For the LQ form `G = B R⁻¹ Bᵀ`, `Q = CᵀC`
/// see [`care_lq`]. It exists iff `(A, G)` is stabilizable and the
/// Hamiltonian `H = [A, −G; −Q, −Aᵀ]` has no imaginary-axis eigenvalues
/// (e.g. `(Q, A)` detectable with `Q ⪰ 0`).
///
/// Returns the solution and its relative residual (see [`care_residual`]).
/// Errors: [`RiccatiError::NoStabilizingSolution`] when the sign iteration
/// fails, the subspace is not a graph, or `A − GX` is not stable;
/// [`RiccatiError::Inaccurate`] when refinement cannot bring the residual
/// under [`MAX_RESIDUAL`]; [`RiccatiError::Shape`], [`RiccatiError::NonFinite`].
///
/// Method: `S = sign(H)`; `X` solves `[S₁₂; S₂₂ + I] X = −[S₁₁ + I; S₂₁]`
/// (least squares by SVD); then up to 8 Newton–Kleinman steps in correction
/// form `(A − GX)ᵀΔ + Δ(A − GX) = −R(X)`, `X ← X + Δ`, stopping when the
/// residual no longer decreases.
pub fn care(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<Solution, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n || g.shape() != (n, n) || q.shape() != (n, n) {
        return Err(RiccatiError::Shape(format!("A {:?}, G {:?}, Q {:?}", a.shape(), g.shape(), q.shape())));
    }
    if !finite(a) || !finite(g) || !finite(q) {
        return Err(RiccatiError::NonFinite);
    }
    if n == 0 {
        return Ok(Solution { x: DMatrix::zeros(0, 0), residual: 0.0 });
    }
    let g = sym(g);
    let q = sym(q);
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let s = sign_function(&h)?;
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&s.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(s.view((n, n), (n, n)) + DMatrix::<f64>::identity(n, n)));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(s.view((0, 0), (n, n)) + DMatrix::<f64>::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-s.view((n, 0), (n, n))));
    let svd = lhs.svd(true, true);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    if !(smin > 1e-13 * smax) {
        return Err(RiccatiError::NoStabilizingSolution("stable invariant subspace is not a graph [I; X]".into()));
    }
    let x0 = svd
        .solve(&rhs, 0.0)
        .map_err(|e| RiccatiError::NoStabilizingSolution(e.to_string()))?;
    let x = refine_care(a, &g, &q, sym(&x0))?;
    let residual = care_residual(a, &g, &q, &x);
    // Stabilizing?
    let acl = a - &g * &x;
    let poles = eigenvalues(&acl).map_err(|e| RiccatiError::NoStabilizingSolution(e.to_string()))?;
    let scale = acl.amax().max(f64::MIN_POSITIVE);
    if poles.iter().any(|p| p.re >= -1e-13 * scale) {
        return Err(RiccatiError::NoStabilizingSolution("A − GX is not stable".into()));
    }
    if !(residual <= MAX_RESIDUAL) {
        return Err(RiccatiError::Inaccurate(residual));
    }
    Ok(Solution { x, residual })
}

/// Newton–Kleinman refinement in correction form (see [`care`]).
fn refine_care(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, mut x: DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let mut res = care_residual(a, g, q, &x);
    for _ in 0..8 {
        if res < 1e-15 {
            break;
        }
        let ak = a - g * &x;
        let r = care_residual_matrix(a, g, q, &x);
        let d = match lyap(&ak.transpose(), &r) {
            Ok(s) => s.x,
            Err(_) => break,
        };
        let xn = sym(&(&x + d));
        let rn = care_residual(a, g, q, &xn);
        if !(rn < res) {
            break;
        }
        x = xn;
        res = rn;
    }
    Ok(x)
}

/// The LQ-form CARE `AᵀX + XA − X B R⁻¹ Bᵀ X + CᵀC = 0` (R positive
/// definite). Same solution, residual and failures as [`care`]; also fails
/// with [`RiccatiError::Shape`] if R is not invertible.
pub fn care_lq(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<Solution, RiccatiError> {
    if b.nrows() != a.nrows() || c.ncols() != a.nrows() || r.shape() != (b.ncols(), b.ncols()) {
        return Err(RiccatiError::Shape("care_lq: B, C or R do not fit A".into()));
    }
    let ri = r.clone().lu().try_inverse().ok_or_else(|| RiccatiError::Shape("R is singular".into()))?;
    care(a, &(b * ri * b.transpose()), &(c.transpose() * c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    /// CAREX 1.1 (Abels & Benner): A = [0 1; 0 0], B = [0; 1], R = 1,
    /// Q = diag(1, 0)·... here Q = [1 0; 0 2]: X = [2 1; 1 2].
    #[test]
    fn carex_1_1() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let g = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let q = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let s = care(&a, &g, &q).unwrap();
        let want = m(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        assert!((&s.x - want).norm() < 1e-12, "{}", s.x);
        assert!(s.residual <= 1e-10);
    }

    /// CAREX 1.2: A = [4 3; −4.5 −3.5], B = [1; −1], R = 1, Q = [9 6; 6 4]:
    /// X = (1 + sqrt(2)) [9 6; 6 4].
    #[test]
    fn carex_1_2() {
        let a = m(2, 2, &[4.0, 3.0, -4.5, -3.5]);
        let b = m(2, 1, &[1.0, -1.0]);
        let q = m(2, 2, &[9.0, 6.0, 6.0, 4.0]);
        let s = care(&a, &(&b * b.transpose()), &q).unwrap();
        let want = q * (1.0 + 2f64.sqrt());
        assert!((&s.x - &want).norm() < 1e-11 * want.norm(), "{}", s.x);
        assert!(s.residual <= 1e-10);
    }

    /// CAREX 4.1-type parameter family (Abels & Benner 1.6/2.x style): the
    /// scalar ARE `2aX − X²b²/r + q = 0` has `X = r(a + sqrt(a² + b²q/r))/b²`;
    /// ill-conditioned for small r. Tested over r = 1 … 1e-8 on a
    /// block-diagonal embedding with a rotation (dense, known solution).
    #[test]
    fn carex_scalar_family_rotated() {
        for &r in &[1.0, 1e-2, 1e-4, 1e-6, 1e-8] {
            let (a1, a2, b, q) = (1.0, -2.0, 1.0, 1.0);
            let xs = |a: f64| r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            let (c, s) = (0.6, 0.8);
            let t = m(2, 2, &[c, -s, s, c]);
            let a = &t * m(2, 2, &[a1, 0.0, 0.0, a2]) * t.transpose();
            let g = &t * m(2, 2, &[b * b / r, 0.0, 0.0, b * b / r]) * t.transpose();
            let qq = &t * m(2, 2, &[q, 0.0, 0.0, q]) * t.transpose();
            let want = &t * m(2, 2, &[xs(a1), 0.0, 0.0, xs(a2)]) * t.transpose();
            let sol = care(&a, &g, &qq).unwrap();
            assert!((&sol.x - &want).norm() <= 1e-10 * want.norm(), "r = {r}: {} vs {}", sol.x, want);
            assert!(sol.residual <= 1e-10, "r = {r}: residual {}", sol.residual);
        }
    }

    /// CAREX-type cheap-control double integrator (ill-conditioned as ε → 0):
    /// `A = [0 1; 0 0]`, `G = diag(0, 1/ε)`, `Q = I`. Closed form:
    /// `x12 = sqrt(ε)`, `x22 = sqrt(ε(1 + 2 sqrt(ε)))`, `x11 = x12 x22/ε`.
    #[test]
    fn carex_double_integrator_cheap_control() {
        for &eps in &[1.0, 1e-4, 1e-8] {
            let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
            let g = m(2, 2, &[0.0, 0.0, 0.0, 1.0 / eps]);
            let q = DMatrix::identity(2, 2);
            // Equations: x12²/ε = 1; 2x12 − x22²/ε + 1 = 0; x11 − x12 x22/ε = 0.
            let x12 = eps.sqrt();
            let x22 = (eps * (2.0 * x12 + 1.0)).sqrt();
            let x11 = x12 * x22 / eps;
            let want = m(2, 2, &[x11, x12, x12, x22]);
            let sol = care(&a, &g, &q).unwrap();
            assert!((&sol.x - &want).norm() <= 1e-10 * want.norm(), "ε = {eps}");
            assert!(sol.residual <= 1e-10);
        }
    }

    #[test]
    fn random_stabilizable_problems() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for trial in 0..40 {
            let n = 2 + trial % 7;
            let mm = 1 + trial % 3;
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-2.0..2.0));
            let b = DMatrix::from_fn(n, mm, |_, _| rng.random_range(-1.0..1.0));
            let c = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let r = DMatrix::identity(mm, mm);
            let sol = care_lq(&a, &b, &c, &r).unwrap();
            assert!(sol.residual <= 1e-10, "trial {trial}: residual {}", sol.residual);
            let acl = &a - &b * b.transpose() * &sol.x;
            assert!(eigenvalues(&acl).unwrap().iter().all(|p| p.re < 0.0));
        }
    }

    #[test]
    fn no_stabilizing_solution_is_an_error() {
        // Unstable mode uncontrollable: A = diag(1, −1), B = [0; 1].
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let g = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert!(matches!(care(&a, &g, &q), Err(RiccatiError::NoStabilizingSolution(_))));
        // Imaginary-axis Hamiltonian eigenvalue: undamped oscillator, Q = 0 on it.
        let a = m(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let q = DMatrix::zeros(2, 2);
        assert!(care(&a, &g, &q).is_err());
    }

    #[test]
    fn lyapunov_known_and_random() {
        // A = −I: X = Q/2.
        let a = -DMatrix::<f64>::identity(3, 3);
        let q = m(3, 3, &[2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0]);
        let s = lyap(&a, &q).unwrap();
        assert!((&s.x - &q * 0.5).norm() < 1e-14);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for n in 1..9 {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0)) - DMatrix::identity(n, n) * 3.0;
            let b = DMatrix::from_fn(n, 2, |_, _| rng.random_range(-1.0..1.0));
            let s = lyap(&a, &(&b * b.transpose())).unwrap();
            assert!(s.residual <= 1e-13, "n = {n}: {}", s.residual);
        }
        // Singular operator: eigenvalues ±1.
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        assert!(matches!(lyap(&a, &DMatrix::identity(2, 2)), Err(RiccatiError::SingularLyapunov)));
        // Numerically singular at every scale: the smallest λᵢ + λⱼ (2λ₂ =
        // −1e-14·s) is below 1e-13 of the largest |λ| (s), for s from 1e-3 to
        // 1e3 — the test is relative, so scaling A does not change the verdict;
        // a little further from singular (−1e-12·s) it solves at every scale.
        for s in [1e-3, 1.0, 1e3] {
            let near = m(2, 2, &[-s, 0.0, 0.0, -0.5e-14 * s]);
            assert!(matches!(lyap(&near, &DMatrix::identity(2, 2)), Err(RiccatiError::SingularLyapunov)), "s = {s}");
            let fine = m(2, 2, &[-s, 0.0, 0.0, -0.5e-12 * s]);
            assert!(lyap(&fine, &DMatrix::identity(2, 2)).is_ok(), "s = {s}");
        }
    }

    /// The sign function of ill-conditioned similarities H = T D T⁻¹
    /// (cond T from 1e2 to 1e7, six real eigenvalues of both signs): either
    /// T·sign(D)·T⁻¹ to within the rounding that cond T allows
    /// (≤ 1e-16·cond² + 1e-12, relative) or, where the iteration cannot converge
    /// (from cond ≈ 2e6 on), the error that says so with ‖Z² − I‖ —
    /// never a wrong matrix and never a panic.
    #[test]
    fn sign_of_ill_conditioned_similarities_is_right_or_refused() {
        use rand::{Rng, SeedableRng};
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 6;
        let mut rand_orth = || DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5).qr().q();
        let (mut ok, mut refused) = (0, 0);
        for k in 0..=50 {
            let cond = 10f64.powf(2.0 + k as f64 / 10.0);
            let sv: Vec<f64> = (0..n).map(|i| cond.powf(-(i as f64) / (n - 1) as f64)).collect();
            let t = rand_orth() * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(sv)) * rand_orth().transpose();
            let ti = t.clone().try_inverse().unwrap();
            let ev = [1.0f64, -2.0, 3.0, -0.5, 0.7, -1.5];
            let d = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&ev));
            let sd = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(ev.iter().map(|x| x.signum()).collect()));
            let want = &t * &sd * &ti;
            match sign_function(&(&t * &d * &ti)) {
                Ok(z) => {
                    let err = (&z - &want).norm() / want.norm();
                    assert!(err <= 1e-16 * cond * cond + 1e-12, "cond {cond:e}: {err:e}");
                    ok += 1;
                }
                Err(e) => {
                    assert!(cond > 1e6 && e.to_string().contains("did not converge (‖Z²−I‖"), "cond {cond:e}: {e}");
                    refused += 1;
                }
            }
        }
        assert!(ok >= 40 && refused >= 1, "{ok} solved, {refused} refused");
    }

    /// An iterate that used up its steps is kept only if it squares to I:
    /// a sign matrix T·diag(±1)·T⁻¹ (cond T = 1e3, Z² = I to ≈1e-13) is
    /// accepted as it is; a matrix with eigenvalues ±1.01 (Z² − I = 0.0201·I,
    /// far above 1e-6) and one with a single eigenvalue 1 + 2e-6 are refused,
    /// naming the residual.
    #[test]
    fn an_unconverged_iterate_is_kept_only_if_it_squares_to_the_identity() {
        let t = m(3, 3, &[1.0, 2.0, 0.0, 0.0, 1.0, 3.0, 1e-3, 0.0, 1.0]);
        let ti = t.clone().try_inverse().unwrap();
        let sign = &t * DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[1.0, -1.0, 1.0])) * &ti;
        let sq = (&sign * &sign - DMatrix::<f64>::identity(3, 3)).norm();
        assert!(sq < 1e-9, "test matrix: ‖Z² − I‖ = {sq:e}");
        let kept = accept_unconverged(sign.clone()).expect("a sign matrix is accepted");
        assert_eq!(kept, sign);
        for d in [[1.01, -1.01, 1.01], [1.0, -1.0, 1.0 + 2e-6]] {
            let z = &t * DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&d)) * &ti;
            let e = accept_unconverged(z).unwrap_err().to_string();
            assert!(e.contains("did not converge (‖Z²−I‖"), "{d:?}: {e}");
        }
        // the bound is on ‖Z² − I‖_F/√n: with n = 3, a Frobenius residual of
        // 1.5e-6 (0.87e-6 after the √3) is kept, one of 2e-6 (1.15e-6) is not
        let diag = |r: f64| DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[1.0, -1.0, (1.0 + r).sqrt()]));
        let fro = |z: &DMatrix<f64>| (z * z - DMatrix::<f64>::identity(3, 3)).norm();
        let (keep, drop) = (diag(1.5e-6), diag(2e-6));
        assert!((fro(&keep) - 1.5e-6).abs() < 1e-12 && (fro(&drop) - 2e-6).abs() < 1e-12);
        assert!(accept_unconverged(keep).is_ok());
        assert!(accept_unconverged(drop).is_err());
    }


}
