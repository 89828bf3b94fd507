//! Model reduction by balancing: balanced truncation and balanced
//! residualization (singular perturbation, matching the DC gain — the
//! default of MATLAB's `balred`).
//!
//! A system is first split into its stable and its unstable (incl.
//! imaginary-axis) parts, `G = G_s + G_u`, through the spectral projectors
//! of the matrix sign function; only `G_s` is balanced and reduced, `G_u` is
//! kept as it is. The requested order counts both parts (like `balred`).
//!
//! Balancing uses the square-root method: with Gramians `P = R_P R_Pᵀ`,
//! `Q = R_Q R_Qᵀ` and the SVD `R_Qᵀ R_P = U Σ Vᵀ`, the balancing transform is
//! `T = R_P V Σ^{-1/2}`, `T⁻¹ = Σ^{-1/2} Uᵀ R_Qᵀ`; Σ holds the Hankel
//! singular values σ₁ ≥ σ₂ ≥ …. The H∞ error of either method is bounded
//! by `2 Σ_{i>r} σᵢ`.

use nalgebra::DMatrix;

use super::lti::{LtiError, StateSpace};
use super::riccati::sign_function;
use crate::params::ReductionMethod;

/// How the reduced order is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// A fixed total order (stable reduced + unstable kept); values above the
    /// (minimal) full order keep the full order, values below the number of
    /// unstable modes keep those modes.
    Fixed(usize),
    /// Gap rule: keep the stable states up to the largest ratio
    /// `σᵢ/σᵢ₊₁` among the Hankel singular values (at least one state).
    LargestGap,
}

/// Result of a reduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// The reduced system.
    pub sys: StateSpace,
    /// Hankel singular values of the stable part of the input system, descending.
    pub hsv: Vec<f64>,
    /// Number of unstable (kept) modes.
    pub unstable: usize,
    /// Error bound `2 Σ_{i>r} σᵢ` on ‖G − G_r‖∞.
    pub error_bound: f64,
}

/// Failure of a reduction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReductionError {
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// The stable/unstable split or a Gramian failed.
    #[error("reduction failed: {0}")]
    Failed(String),
}

/// Split `G = G_s + G_u` into its stable part (poles with `Re λ < −δ`,
/// `δ = 1e-9·max(1, ‖A‖)`) and the rest; `D` goes to the stable part.
/// Fails if the sign iteration does not converge (eigenvalue at −δ).
pub fn stable_unstable_split(sys: &StateSpace) -> Result<(StateSpace, StateSpace), ReductionError> {
    let n = sys.order();
    let empty = |s: &StateSpace| StateSpace {
        a: DMatrix::zeros(0, 0),
        b: DMatrix::zeros(0, s.inputs()),
        c: DMatrix::zeros(s.outputs(), 0),
        d: DMatrix::zeros(s.outputs(), s.inputs()),
    };
    let delta = 1e-9 * sys.a.norm().max(1.0);
    if sys.poles()?.iter().all(|p| p.re < -delta) {
        return Ok((sys.clone(), empty(sys)));
    }
    let shifted = &sys.a + DMatrix::<f64>::identity(n, n) * delta;
    let s = sign_function(&shifted).map_err(|e| ReductionError::Failed(format!("stable/unstable split: {e}")))?;
    let id = DMatrix::<f64>::identity(n, n);
    let ps = (&id - &s) * 0.5; // projector on the stable subspace
    let pu = (&id + &s) * 0.5;
    let ns = ps.trace().round().clamp(0.0, n as f64) as usize;
    let basis = |p: &DMatrix<f64>, k: usize| -> DMatrix<f64> {
        let svd = p.clone().svd(true, false);
        match svd.u {
            Some(u) => u.columns(0, k).into_owned(),
            None => DMatrix::zeros(n, k),
        }
    };
    let mut t = DMatrix::zeros(n, n);
    t.view_mut((0, 0), (n, ns)).copy_from(&basis(&ps, ns));
    t.view_mut((0, ns), (n, n - ns)).copy_from(&basis(&pu, n - ns));
    let ti = t.clone().lu().try_inverse().ok_or_else(|| ReductionError::Failed("stable/unstable bases are dependent".into()))?;
    let z = sys.transform(&t, &ti);
    let nu = n - ns;
    let gs = StateSpace::new(
        z.a.view((0, 0), (ns, ns)).into_owned(),
        z.b.rows(0, ns).into_owned(),
        z.c.columns(0, ns).into_owned(),
        z.d.clone(),
    )?;
    let gu = StateSpace::new(
        z.a.view((ns, ns), (nu, nu)).into_owned(),
        z.b.rows(ns, nu).into_owned(),
        z.c.columns(ns, nu).into_owned(),
        DMatrix::zeros(sys.outputs(), sys.inputs()),
    )?;
    Ok((gs, gu))
}

/// (T, T⁻¹, Hankel singular values).
type Balancing = (DMatrix<f64>, DMatrix<f64>, Vec<f64>);

/// Balanced realization data of a stable system: (T, T⁻¹, σ) restricted to
/// the `k` states whose σᵢ exceed `1e-12·σ₁` (the others are uncontrollable
/// or unobservable to rounding and are dropped exactly).
fn balance(sys: &StateSpace) -> Result<Balancing, ReductionError> {
    let p = sys.gramian_c()?;
    let q = sys.gramian_o()?;
    let rp = super::lti::psd_sqrt(&p);
    let rq = super::lti::psd_sqrt(&q);
    let svd = (rq.transpose() * &rp).svd(true, true);
    let (u, vt) = match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => return Err(ReductionError::Failed("SVD of the Gramian factors".into())),
    };
    let sig: Vec<f64> = svd.singular_values.iter().copied().collect();
    let s1 = sig.first().copied().unwrap_or(0.0);
    let k = sig.iter().filter(|s| **s > 1e-12 * s1).count();
    let mut t = &rp * vt.transpose().columns(0, k);
    let mut ti = u.columns(0, k).transpose() * rq.transpose();
    for (i, s) in sig.iter().enumerate().take(k) {
        let w = 1.0 / s.sqrt();
        t.column_mut(i).scale_mut(w);
        ti.row_mut(i).scale_mut(w);
    }
    Ok((t, ti, sig))
}

/// Reduce a system by balanced truncation ([`ReductionMethod::Truncate`]) or
/// balanced residualization ([`ReductionMethod::MatchDc`]: `A_r = A₁₁ −
/// A₁₂A₂₂⁻¹A₂₁`, `B_r = B₁ − A₁₂A₂₂⁻¹B₂`, `C_r = C₁ − C₂A₂₂⁻¹A₂₁`,
/// `D_r = D − C₂A₂₂⁻¹B₂`, so `G_r(0) = G(0)`).
///
/// Unstable modes are kept unreduced and added back. Errors: Gramian or
/// split failures ([`ReductionError`]), a singular `A₂₂` in residualization.
pub fn balanced_reduce(sys: &StateSpace, order: Order, method: ReductionMethod) -> Result<Reduced, ReductionError> {
    let (gs, gu) = stable_unstable_split(sys)?;
    let nu = gu.order();
    if gs.order() == 0 {
        return Ok(Reduced { sys: sys.clone(), hsv: Vec::new(), unstable: nu, error_bound: 0.0 });
    }
    let gs = super::lti::balance_state(&gs);
    let (t, ti, hsv) = balance(&gs)?;
    let k = t.ncols();
    let r = match order {
        Order::Fixed(total) => total.saturating_sub(nu).min(k),
        Order::LargestGap => {
            let mut best = (1usize, 0.0f64);
            for i in 0..k.saturating_sub(1) {
                let ratio = hsv[i] / hsv[i + 1];
                if ratio > best.1 {
                    best = (i + 1, ratio);
                }
            }
            best.0.min(k)
        }
    };
    let bal = gs.transform(&t, &ti);
    let error_bound = 2.0 * hsv.iter().skip(r).sum::<f64>();
    let red = if r == k {
        bal
    } else {
        let q = k - r;
        let a11 = bal.a.view((0, 0), (r, r)).into_owned();
        let b1 = bal.b.rows(0, r).into_owned();
        let c1 = bal.c.columns(0, r).into_owned();
        match method {
            ReductionMethod::Truncate => StateSpace::new(a11, b1, c1, bal.d.clone())?,
            ReductionMethod::MatchDc => {
                let a12 = bal.a.view((0, r), (r, q)).into_owned();
                let a21 = bal.a.view((r, 0), (q, r)).into_owned();
                let a22 = bal.a.view((r, r), (q, q)).into_owned();
                let b2 = bal.b.rows(r, q).into_owned();
                let c2 = bal.c.columns(r, q).into_owned();
                let lu = a22.lu();
                let x21 = lu.solve(&a21).ok_or_else(|| ReductionError::Failed("residualization: A22 singular".into()))?;
                let xb2 = lu.solve(&b2).ok_or_else(|| ReductionError::Failed("residualization: A22 singular".into()))?;
                StateSpace::new(&a11 - &a12 * &x21, &b1 - &a12 * &xb2, &c1 - &c2 * &x21, &bal.d - &c2 * &xb2)?
            }
        }
    };
    let out = if nu == 0 { red } else { red.parallel(&gu)? };
    Ok(Reduced { sys: out, hsv, unstable: nu, error_bound })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lti::sigma_max;

    fn example() -> StateSpace {
        // Three real poles, well separated, plus a fast weak mode.
        StateSpace::new(
            DMatrix::from_row_slice(4, 4, &[-1.0, 0.2, 0.0, 0.0, 0.0, -3.0, 0.5, 0.0, 0.0, 0.0, -10.0, 1.0, 0.0, 0.0, 0.0, -200.0]),
            DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.5, 1.0, 0.0, 1.0, 1.0, 0.3]),
            DMatrix::from_row_slice(1, 4, &[1.0, -0.5, 0.2, 0.1]),
            DMatrix::from_row_slice(1, 2, &[0.0, 0.1]),
        )
        .unwrap()
    }

    #[test]
    fn error_within_twice_the_tail_and_dc_matched() {
        let g = example();
        for method in [ReductionMethod::Truncate, ReductionMethod::MatchDc] {
            let r = balanced_reduce(&g, Order::Fixed(2), method).unwrap();
            assert_eq!(r.sys.order(), 2);
            let mut err: f64 = 0.0;
            for k in 0..300 {
                let w = 10f64.powf(-3.0 + 7.0 * k as f64 / 299.0);
                err = err.max(sigma_max(&(g.freq_resp(w).unwrap() - r.sys.freq_resp(w).unwrap())));
            }
            assert!(err <= r.error_bound * (1.0 + 1e-9), "{method:?}: {err} > {}", r.error_bound);
            if method == ReductionMethod::MatchDc {
                let e = (g.dc_gain().unwrap() - r.sys.dc_gain().unwrap()).amax();
                assert!(e < 1e-12, "DC mismatch {e}");
            }
        }
    }

    #[test]
    fn hsv_are_balanced_gramians() {
        let g = example();
        let r = balanced_reduce(&g, Order::Fixed(4), ReductionMethod::Truncate).unwrap();
        let p = r.sys.gramian_c().unwrap();
        let q = r.sys.gramian_o().unwrap();
        for i in 0..4 {
            assert!((p[(i, i)] - r.hsv[i]).abs() < 1e-10 * r.hsv[0]);
            assert!((q[(i, i)] - r.hsv[i]).abs() < 1e-10 * r.hsv[0]);
        }
    }

    #[test]
    fn unstable_modes_are_kept() {
        let mut g = example();
        g.a[(0, 0)] = 0.5; // unstable mode
        let r = balanced_reduce(&g, Order::Fixed(2), ReductionMethod::MatchDc).unwrap();
        assert_eq!(r.unstable, 1);
        assert_eq!(r.sys.order(), 2);
        let ps = r.sys.poles().unwrap();
        assert!(ps.iter().any(|p| (p.re - 0.5).abs() < 1e-10 && p.im.abs() < 1e-10), "{ps:?}");
    }
}
