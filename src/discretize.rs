//! Exact discretizations of the plate's mass–spring–damper, defined once for
//! the virtual rig ([`crate::plant::Rig`]) and the identification model
//! ([`crate::identify::model`]).
//!
//! The continuous system, SI units, up positive (docs/design.md §3.3):
//!
//! `m ḧ + d ḣ + k h = F(t)`,  `x = (h, ḣ)`,  `ẋ = A x + b F`,
//! `A = [[0, 1], [−k/m, −d/m]]`, `b = (0, 1/m)`.
//!
//! - [`MsdZoh`]: **zero-order hold** — F constant over the step:
//!   `x⁺ = Φ x + Γ F` with `[[Φ, Γ], [0, 1]] = exp([[A, b], [0, 0]]·T)`.
//! - [`MsdFoh`]: **first-order hold** — F linear between the samples F_k and
//!   F_{k+1} (for sampled inputs that are ramps between samples, as a
//!   recorded pressure is): `x⁺ = Φ x + Γ₀ F_k + Γ₁ F_{k+1}`, from
//!   `exp([[A, b, 0], [0, 0, 1/T], [0, 0, 0]]·T) = [[Φ, Γ₀+Γ₁, Γ₁], …]`
//!   (the third input is the slope (F_{k+1} − F_k)/T; Franklin, Powell &
//!   Workman, *Digital Control of Dynamic Systems*, 1998, §6.3.2).
//! - [`MsdZoh::with_derivatives`]: Φ, Γ and their derivatives with respect to
//!   m, d, k, from the Fréchet derivative of the matrix exponential in the
//!   block form `exp([[M, E], [0, M]]) = [[e^M, L(M, E)], [0, e^M]]`
//!   (Van Loan 1978, "Computing integrals involving the matrix
//!   exponential"), for the identification's exact sensitivities;
//!   [`MsdFoh::with_derivatives`] the same for Φ, Γ₀, Γ₁ (8×8 block form).

use nalgebra::{Matrix3, Matrix4, Matrix6, SMatrix};
use serde::{Deserialize, Serialize};

/// `[[A, b], [0, 0]]·T` for the mass–spring–damper.
fn augmented(m: f64, d: f64, k: f64, ts: f64) -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, -k / m, -d / m, 1.0 / m, 0.0, 0.0, 0.0) * ts
}

/// Exact zero-order-hold discretization of `m ḧ + d ḣ + k h = F` over a
/// step `ts`: `x⁺ = Φ x + Γ F` (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MsdZoh {
    /// Φ = e^{A·T}.
    pub phi: [[f64; 2]; 2],
    /// Γ = ∫₀ᵀ e^{A·s} ds · b, (m/N, m/(s·N)).
    pub gamma: [f64; 2],
}

/// Derivatives of [`MsdZoh`]'s Φ and Γ with respect to (m, d, k).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsdZohDerivatives {
    /// ∂Φ/∂m, ∂Φ/∂d, ∂Φ/∂k.
    pub dphi: [[[f64; 2]; 2]; 3],
    /// ∂Γ/∂m, ∂Γ/∂d, ∂Γ/∂k.
    pub dgamma: [[f64; 2]; 3],
}

impl MsdZoh {
    /// Φ, Γ for mass `m` (kg), damping `d` (N·s/m), stiffness `k` (N/m) and
    /// step `ts` (s).
    pub fn new(m: f64, d: f64, k: f64, ts: f64) -> Self {
        let e = augmented(m, d, k, ts).exp();
        Self { phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]], gamma: [e[(0, 2)], e[(1, 2)]] }
    }

    /// Φ, Γ and their derivatives with respect to m, d and k (module doc).
    pub fn with_derivatives(m: f64, d: f64, k: f64, ts: f64) -> (Self, MsdZohDerivatives) {
        let a = augmented(m, d, k, ts);
        let zoh = Self::new(m, d, k, ts);
        let mut der = MsdZohDerivatives { dphi: [[[0.0; 2]; 2]; 3], dgamma: [[0.0; 2]; 3] };
        // ∂M/∂θ (times ts): only row 1 of the augmented matrix depends on θ.
        let dirs: [[f64; 3]; 3] = [
            [k / (m * m), d / (m * m), -1.0 / (m * m)], // ∂/∂m
            [0.0, -1.0 / m, 0.0],                       // ∂/∂d
            [-1.0 / m, 0.0, 0.0],                       // ∂/∂k
        ];
        for (j, row) in dirs.iter().enumerate() {
            let mut big = Matrix6::<f64>::zeros();
            big.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
            big.fixed_view_mut::<3, 3>(3, 3).copy_from(&a);
            for c in 0..3 {
                big[(1, 3 + c)] = row[c] * ts;
            }
            let e = big.exp();
            der.dphi[j] = [[e[(0, 3)], e[(0, 4)]], [e[(1, 3)], e[(1, 4)]]];
            der.dgamma[j] = [e[(0, 5)], e[(1, 5)]];
        }
        (zoh, der)
    }

    /// One step from `(h, v)` under the force `f` (N) held over the step.
    #[inline]
    pub fn step(&self, h: f64, v: f64, f: f64) -> (f64, f64) {
        (
            self.phi[0][0] * h + self.phi[0][1] * v + self.gamma[0] * f,
            self.phi[1][0] * h + self.phi[1][1] * v + self.gamma[1] * f,
        )
    }
}

/// Derivatives of [`MsdFoh`]'s Φ, Γ₀ and Γ₁ with respect to (m, d, k).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsdFohDerivatives {
    /// ∂Φ/∂m, ∂Φ/∂d, ∂Φ/∂k.
    pub dphi: [[[f64; 2]; 2]; 3],
    /// ∂Γ₀/∂(m, d, k).
    pub dgamma0: [[f64; 2]; 3],
    /// ∂Γ₁/∂(m, d, k).
    pub dgamma1: [[f64; 2]; 3],
}

/// `[[A, b, 0], [0, 0, 1], [0, 0, 0]]·T`: states (h, v, F, Ḟ).
fn foh_augmented(m: f64, d: f64, k: f64, ts: f64) -> Matrix4<f64> {
    #[rustfmt::skip]
    let big = Matrix4::new(
        0.0, 1.0, 0.0, 0.0,
        -k / m, -d / m, 1.0 / m, 0.0,
        0.0, 0.0, 0.0, 1.0,
        0.0, 0.0, 0.0, 0.0,
    ) * ts;
    big
}

/// Exact first-order-hold discretization of `m ḧ + d ḣ + k h = F` over a
/// step `ts`, F linear from `F_k` to `F_{k+1}`: `x⁺ = Φ x + Γ₀ F_k + Γ₁ F_{k+1}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MsdFoh {
    /// Φ = e^{A·T}.
    pub phi: [[f64; 2]; 2],
    /// Weight of the force at the start of the step.
    pub gamma0: [f64; 2],
    /// Weight of the force at the end of the step.
    pub gamma1: [f64; 2],
}

impl MsdFoh {
    /// Φ, Γ₀, Γ₁ for mass `m` (kg), damping `d` (N·s/m), stiffness `k` (N/m)
    /// and step `ts` (s).
    pub fn new(m: f64, d: f64, k: f64, ts: f64) -> Self {
        // States (h, v, F, Ḟ): F' = Ḟ, Ḟ' = 0; over one step F(t) = F_k + Ḟ·t.
        // exp gives x⁺ = Φ x + G F_k + H (Ḟ·T)/T·… with the slope scaled by T:
        // the (·,3) column multiplies Ḟ, and Ḟ = (F_{k+1} − F_k)/T.
        let e = foh_augmented(m, d, k, ts).exp();
        Self::from_blocks(|r, c| e[(r, c)], ts)
    }

    /// Φ, Γ₀, Γ₁ from the top rows of `exp(foh_augmented)` read by `e(r, c)`.
    fn from_blocks(e: impl Fn(usize, usize) -> f64, ts: f64) -> Self {
        let g = [e(0, 2), e(1, 2)];
        let hcol = [e(0, 3) / ts, e(1, 3) / ts];
        Self { phi: [[e(0, 0), e(0, 1)], [e(1, 0), e(1, 1)]], gamma0: [g[0] - hcol[0], g[1] - hcol[1]], gamma1: hcol }
    }

    /// Φ, Γ₀, Γ₁ and their derivatives with respect to m, d and k: the
    /// Fréchet derivative of the 4×4 exponential from the upper-right block
    /// of `exp([[M, E], [0, M]])` (Van Loan 1978), `E = ∂M/∂θ` (only row 1
    /// of M depends on θ), mapped to Γ₀, Γ₁ by the same linear rule as in
    /// [`MsdFoh::new`].
    pub fn with_derivatives(m: f64, d: f64, k: f64, ts: f64) -> (Self, MsdFohDerivatives) {
        let a = foh_augmented(m, d, k, ts);
        let foh = Self::new(m, d, k, ts);
        let mut der = MsdFohDerivatives { dphi: [[[0.0; 2]; 2]; 3], dgamma0: [[0.0; 2]; 3], dgamma1: [[0.0; 2]; 3] };
        let dirs: [[f64; 3]; 3] = [
            [k / (m * m), d / (m * m), -1.0 / (m * m)], // ∂/∂m
            [0.0, -1.0 / m, 0.0],                       // ∂/∂d
            [-1.0 / m, 0.0, 0.0],                       // ∂/∂k
        ];
        for (j, row) in dirs.iter().enumerate() {
            let mut big = SMatrix::<f64, 8, 8>::zeros();
            big.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
            big.fixed_view_mut::<4, 4>(4, 4).copy_from(&a);
            for c in 0..3 {
                big[(1, 4 + c)] = row[c] * ts;
            }
            let e = big.exp();
            let dd = Self::from_blocks(|r, c| e[(r, 4 + c)], ts);
            der.dphi[j] = dd.phi;
            der.dgamma0[j] = dd.gamma0;
            der.dgamma1[j] = dd.gamma1;
        }
        (foh, der)
    }

    /// One step from `(h, v)` with the force going linearly from `f0` to `f1` (N).
    #[inline]
    pub fn step(&self, h: f64, v: f64, f0: f64, f1: f64) -> (f64, f64) {
        (
            self.phi[0][0] * h + self.phi[0][1] * v + self.gamma0[0] * f0 + self.gamma1[0] * f1,
            self.phi[1][0] * h + self.phi[1][1] * v + self.gamma0[1] * f0 + self.gamma1[1] * f1,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The paper's plant (section III-A): overdamped, d² > 4mk.
    const M: f64 = 0.95;
    const D: f64 = 81.0;
    const K: f64 = 157.0;

    /// Roots of m s² + d s + k (real, distinct here).
    fn poles() -> (f64, f64) {
        let disc = (D * D - 4.0 * M * K).sqrt();
        ((-D + disc) / (2.0 * M), (-D - disc) / (2.0 * M))
    }

    /// Closed-form response from rest to the ramp F(t) = c·t:
    /// h(t) = (c/k)·(t − d/k) + A e^{s1 t} + B e^{s2 t} with h(0) = ḣ(0) = 0.
    fn ramp_response(c: f64, t: f64) -> (f64, f64) {
        let (s1, s2) = poles();
        let hp0 = -c * D / (K * K); // particular solution at 0
        let vp = c / K; // its (constant) velocity
        // A + B = −hp0, s1 A + s2 B = −vp
        let b = (-vp + s1 * hp0) / (s2 - s1);
        let a = -hp0 - b;
        (c / K * (t - D / K) + a * (s1 * t).exp() + b * (s2 * t).exp(), vp + a * s1 * (s1 * t).exp() + b * s2 * (s2 * t).exp())
    }

    #[test]
    fn zoh_matches_the_closed_form_step_response() {
        let (s1, s2) = poles();
        let z = MsdZoh::new(M, D, K, 1e-3);
        let f = 3.0;
        let (mut h, mut v) = (0.0, 0.0);
        for n in 1..=2000 {
            (h, v) = z.step(h, v, f);
            let t = n as f64 * 1e-3;
            let exact = f / K * (1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2));
            assert!((h - exact).abs() < 1e-13, "t = {t}: {h} vs {exact}");
        }
    }

    #[test]
    fn foh_is_exact_for_a_ramp_and_zoh_is_not() {
        let ts = 2e-3;
        let c = 50.0; // N/s
        let foh = MsdFoh::new(M, D, K, ts);
        let zoh = MsdZoh::new(M, D, K, ts);
        let (mut x, mut z) = ((0.0, 0.0), (0.0, 0.0));
        let (mut worst_foh, mut worst_zoh) = (0.0f64, 0.0f64);
        for n in 0..1500 {
            let (t0, t1) = (n as f64 * ts, (n + 1) as f64 * ts);
            x = foh.step(x.0, x.1, c * t0, c * t1);
            z = zoh.step(z.0, z.1, c * t0);
            let (h, v) = ramp_response(c, t1);
            worst_foh = worst_foh.max((x.0 - h).abs()).max(1e-3 * (x.1 - v).abs());
            worst_zoh = worst_zoh.max((z.0 - h).abs());
        }
        assert!(worst_foh < 1e-13, "FOH deviates by {worst_foh} m");
        // ZOH lags the ramp by half a step: c·T/2/k ≈ 0.3 mm here.
        assert!(worst_zoh > 1e-4, "ZOH unexpectedly exact ({worst_zoh})");
    }

    #[test]
    fn foh_reduces_to_zoh_for_a_constant_force() {
        let foh = MsdFoh::new(M, D, K, 1e-3);
        let zoh = MsdZoh::new(M, D, K, 1e-3);
        for i in 0..2 {
            assert!((foh.gamma0[i] + foh.gamma1[i] - zoh.gamma[i]).abs() < 1e-18);
            for j in 0..2 {
                assert_eq!(foh.phi[i][j], zoh.phi[i][j]);
            }
        }
    }

    #[test]
    fn foh_derivatives_match_central_differences() {
        let (m, d, k, ts) = (0.95, 81.0, 647.0, 1e-3);
        let (_, der) = MsdFoh::with_derivatives(m, d, k, ts);
        let th = [m, d, k];
        for j in 0..3 {
            let eps = th[j] * 1e-4;
            let (mut a, mut b) = (th, th);
            a[j] += eps;
            b[j] -= eps;
            let (da, db) = (MsdFoh::new(a[0], a[1], a[2], ts), MsdFoh::new(b[0], b[1], b[2], ts));
            let close = |fd: f64, an: f64, floor: f64, what: &str| assert!((fd - an).abs() <= 1e-6 * (an.abs() + floor), "{what} j={j}: {fd} vs {an}");
            for r in 0..2 {
                for c in 0..2 {
                    close((da.phi[r][c] - db.phi[r][c]) / (2.0 * eps), der.dphi[j][r][c], 1e-9, "dphi");
                }
                close((da.gamma0[r] - db.gamma0[r]) / (2.0 * eps), der.dgamma0[j][r], 1e-12, "dgamma0");
                close((da.gamma1[r] - db.gamma1[r]) / (2.0 * eps), der.dgamma1[j][r], 1e-12, "dgamma1");
            }
        }
        // Φ's derivative is the ZOH's (the same exponential's top-left block)
        let (_, dz) = MsdZoh::with_derivatives(m, d, k, ts);
        for j in 0..3 {
            for r in 0..2 {
                for c in 0..2 {
                    assert!((dz.dphi[j][r][c] - der.dphi[j][r][c]).abs() <= 1e-12 * dz.dphi[j][r][c].abs().max(1e-9));
                }
                assert!((dz.dgamma[j][r] - der.dgamma0[j][r] - der.dgamma1[j][r]).abs() <= 1e-9 * dz.dgamma[j][r].abs().max(1e-12));
            }
        }
    }

    /// (Moved from the identification model's tests, assertions unchanged.)
    #[test]
    fn derivatives_of_the_discretization_match_central_differences() {
        let (m, d, k, ts) = (0.95, 81.0, 647.0, 1e-3);
        let (_, der) = MsdZoh::with_derivatives(m, d, k, ts);
        let th = [m, d, k];
        for j in 0..3 {
            let eps = th[j] * 1e-4;
            let mut a = th;
            let mut b = th;
            a[j] += eps;
            b[j] -= eps;
            let da = MsdZoh::new(a[0], a[1], a[2], ts);
            let db = MsdZoh::new(b[0], b[1], b[2], ts);
            for r in 0..2 {
                for cidx in 0..2 {
                    let fd = (da.phi[r][cidx] - db.phi[r][cidx]) / (2.0 * eps);
                    let an = der.dphi[j][r][cidx];
                    assert!((fd - an).abs() <= 1e-6 * (an.abs() + 1e-9), "dphi j={j} {r}{cidx}: {fd} vs {an}");
                }
                let fd = (da.gamma[r] - db.gamma[r]) / (2.0 * eps);
                let an = der.dgamma[j][r];
                assert!((fd - an).abs() <= 1e-6 * (an.abs() + 1e-12), "dgamma j={j} {r}: {fd} vs {an}");
            }
        }
    }
}
