//! Linear time-invariant state-space systems for design-time work.
//!
//! Continuous: `ẋ = A x + B u`, `y = C x + D u` ([`StateSpace`]).
//! Discrete: `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + D u[k]` with sample
//! time `ts` in s ([`DiscreteStateSpace`]).
//!
//! Dynamic matrices (`nalgebra::DMatrix`) are used: these routines run at
//! design time (synthesis, analysis, plots), not inside the control loop.
//! Interconnections follow the usual block-diagram algebra; every function
//! checks dimensions and returns [`LtiError`] instead of panicking.

use nalgebra::{Complex, DMatrix, DVector};

/// Complex number type used for poles and frequency responses.
pub type C64 = Complex<f64>;

/// Error of an LTI operation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// Matrix dimensions do not fit together.
    #[error("dimension mismatch: {0}")]
    Shape(String),
    /// A matrix contains NaN or ±∞.
    #[error("matrix {0} contains a non-finite number")]
    NonFinite(&'static str),
    /// A matrix that had to be inverted is (numerically) singular.
    #[error("singular matrix: {0}")]
    Singular(String),
    /// An iterative method did not converge.
    #[error("no convergence: {0}")]
    NoConvergence(String),
    /// The operation needs a stable system.
    #[error("system is not stable: {0}")]
    Unstable(String),
}

/// A continuous-time state-space system `ẋ = A x + B u`, `y = C x + D u`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
}

/// A discrete-time state-space system with sample time `ts` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteStateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// Sample time, s.
    pub ts: f64,
}

/// Check the shapes of (A, B, C, D) and that all entries are finite.
fn check_abcd(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>) -> Result<(), LtiError> {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n || c.ncols() != n || d.nrows() != c.nrows() || d.ncols() != b.ncols() {
        return Err(LtiError::Shape(format!(
            "A {}x{}, B {}x{}, C {}x{}, D {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            c.nrows(),
            c.ncols(),
            d.nrows(),
            d.ncols()
        )));
    }
    for (m, name) in [(a, "A"), (b, "B"), (c, "C"), (d, "D")] {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(LtiError::NonFinite(name));
        }
    }
    Ok(())
}

/// Eigenvalues of a real square matrix (empty for a 0×0 matrix).
///
/// Fails with [`LtiError::NonFinite`] on NaN/∞ entries and with
/// [`LtiError::NoConvergence`] if the real Schur iteration does not converge.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<C64>, LtiError> {
    if m.nrows() != m.ncols() {
        return Err(LtiError::Shape("eigenvalues of a non-square matrix".into()));
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(LtiError::NonFinite("eigenvalue argument"));
    }
    let schur = nalgebra::Schur::try_new(m.clone(), f64::EPSILON, 100 * m.nrows().max(10))
        .ok_or_else(|| LtiError::NoConvergence("real Schur decomposition".into()))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Complex matrix `C (s I − A)⁻¹ B + D` at one complex point `s`.
fn transfer_at(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>, s: C64) -> Result<DMatrix<C64>, LtiError> {
    let n = a.nrows();
    let dc = d.map(|v| C64::new(v, 0.0));
    if n == 0 {
        return Ok(dc);
    }
    let mut m = a.map(|v| C64::new(-v, 0.0));
    for i in 0..n {
        m[(i, i)] += s;
    }
    let bc = b.map(|v| C64::new(v, 0.0));
    let x = m.lu().solve(&bc).ok_or_else(|| LtiError::Singular(format!("sI − A singular at s = {s}")))?;
    Ok(c.map(|v| C64::new(v, 0.0)) * x + dc)
}

/// Largest singular value of a complex matrix (0 for an empty one).
pub fn sigma_max(m: &DMatrix<C64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    m.clone().singular_values().iter().fold(0.0, |acc: f64, v| acc.max(*v))
}

impl StateSpace {
    /// Build a system, checking shapes and finiteness.
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>, d: DMatrix<f64>) -> Result<Self, LtiError> {
        check_abcd(&a, &b, &c, &d)?;
        Ok(Self { a, b, c, d })
    }

    /// A static gain `y = D u` (order 0).
    pub fn gain(d: DMatrix<f64>) -> Self {
        let (p, m) = d.shape();
        Self { a: DMatrix::zeros(0, 0), b: DMatrix::zeros(0, m), c: DMatrix::zeros(p, 0), d }
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.c.nrows()
    }

    /// Series connection `self` then `next`: `y = next(self(u))`, i.e. the
    /// transfer matrix `G_next(s)·G_self(s)`. State is `(x_self, x_next)`.
    pub fn series(&self, next: &StateSpace) -> Result<StateSpace, LtiError> {
        if self.outputs() != next.inputs() {
            return Err(LtiError::Shape(format!(
                "series: {} outputs feed {} inputs",
                self.outputs(),
                next.inputs()
            )));
        }
        let (n1, n2) = (self.order(), next.order());
        let n = n1 + n2;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, 0), (n2, n1)).copy_from(&(&next.b * &self.c));
        a.view_mut((n1, n1), (n2, n2)).copy_from(&next.a);
        let mut b = DMatrix::zeros(n, self.inputs());
        b.view_mut((0, 0), (n1, self.inputs())).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, self.inputs())).copy_from(&(&next.b * &self.d));
        let mut c = DMatrix::zeros(next.outputs(), n);
        c.view_mut((0, 0), (next.outputs(), n1)).copy_from(&(&next.d * &self.c));
        c.view_mut((0, n1), (next.outputs(), n2)).copy_from(&next.c);
        let d = &next.d * &self.d;
        StateSpace::new(a, b, c, d)
    }

    /// Parallel connection `y = G_self(s) u + G_other(s) u`.
    pub fn parallel(&self, other: &StateSpace) -> Result<StateSpace, LtiError> {
        if self.inputs() != other.inputs() || self.outputs() != other.outputs() {
            return Err(LtiError::Shape("parallel: systems differ in inputs or outputs".into()));
        }
        let (n1, n2) = (self.order(), other.order());
        let n = n1 + n2;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DMatrix::zeros(n, self.inputs());
        b.view_mut((0, 0), (n1, self.inputs())).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, self.inputs())).copy_from(&other.b);
        let mut c = DMatrix::zeros(self.outputs(), n);
        c.view_mut((0, 0), (self.outputs(), n1)).copy_from(&self.c);
        c.view_mut((0, n1), (self.outputs(), n2)).copy_from(&other.c);
        StateSpace::new(a, b, c, &self.d + &other.d)
    }

    /// The system with output multiplied by `k` (`y ← k·y`), e.g. `k = −1`.
    pub fn scale_output(&self, k: f64) -> StateSpace {
        StateSpace { a: self.a.clone(), b: self.b.clone(), c: &self.c * k, d: &self.d * k }
    }

    /// Feedback interconnection `y = G(v)`, `v = r − H(y)` (negative
    /// feedback, `negative = true`) or `v = r + H(y)` (positive). Returns the
    /// system from `r` to `y`; state `(x_G, x_H)`. Fails with
    /// [`LtiError::Singular`] when the algebraic loop `I ± D_G D_H` is singular.
    pub fn feedback(&self, h: &StateSpace, negative: bool) -> Result<StateSpace, LtiError> {
        if self.outputs() != h.inputs() || h.outputs() != self.inputs() {
            return Err(LtiError::Shape("feedback: loop dimensions do not match".into()));
        }
        let sg = if negative { -1.0 } else { 1.0 };
        let (m, p) = (self.inputs(), self.outputs());
        // v = r + sg·(Ch xh + Dh y), y = Cg xg + Dg v
        // ⇒ (I − sg·Dg Dh) y = Cg xg + sg·Dg Ch xh + Dg r
        let lhs = DMatrix::<f64>::identity(p, p) - (&self.d * &h.d) * sg;
        let li = lhs.lu().try_inverse().ok_or_else(|| LtiError::Singular("feedback: I ± D_G·D_H".into()))?;
        let (n1, n2) = (self.order(), h.order());
        let n = n1 + n2;
        // y = Y1 xg + Y2 xh + Y3 r
        let y1 = &li * &self.c;
        let y2 = &li * &self.d * &h.c * sg;
        let y3 = &li * &self.d;
        // v = r + sg(Ch xh + Dh y) = V1 xg + V2 xh + V3 r
        let v1 = &h.d * &y1 * sg;
        let v2 = (&h.c + &h.d * &y2) * sg;
        let v3 = DMatrix::<f64>::identity(m, m) + &h.d * &y3 * sg;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n1, n1)).copy_from(&(&self.a + &self.b * &v1));
        a.view_mut((0, n1), (n1, n2)).copy_from(&(&self.b * &v2));
        a.view_mut((n1, 0), (n2, n1)).copy_from(&(&h.b * &y1));
        a.view_mut((n1, n1), (n2, n2)).copy_from(&(&h.a + &h.b * &y2));
        let mut b = DMatrix::zeros(n, m);
        b.view_mut((0, 0), (n1, m)).copy_from(&(&self.b * &v3));
        b.view_mut((n1, 0), (n2, m)).copy_from(&(&h.b * &y3));
        let mut c = DMatrix::zeros(p, n);
        c.view_mut((0, 0), (p, n1)).copy_from(&y1);
        c.view_mut((0, n1), (p, n2)).copy_from(&y2);
        StateSpace::new(a, b, c, y3)
    }

    /// Sub-system from input `j` to output `i`.
    pub fn siso(&self, i: usize, j: usize) -> Result<StateSpace, LtiError> {
        if i >= self.outputs() || j >= self.inputs() {
            return Err(LtiError::Shape(format!("siso({i},{j}) out of range")));
        }
        StateSpace::new(
            self.a.clone(),
            self.b.columns(j, 1).into_owned(),
            self.c.rows(i, 1).into_owned(),
            DMatrix::from_element(1, 1, self.d[(i, j)]),
        )
    }

    /// Similarity transform `x = T z`: `(T⁻¹AT, T⁻¹B, CT, D)` with `ti = T⁻¹`.
    pub fn transform(&self, t: &DMatrix<f64>, ti: &DMatrix<f64>) -> StateSpace {
        StateSpace { a: ti * &self.a * t, b: ti * &self.b, c: &self.c * t, d: self.d.clone() }
    }

    /// Poles (eigenvalues of A).
    pub fn poles(&self) -> Result<Vec<C64>, LtiError> {
        eigenvalues(&self.a)
    }

    /// Whether all poles have a negative real part (`Re λ < −tol·max(1,|λ|)`
    /// with `tol = 1e-12`; a pole on the imaginary axis counts as unstable).
    pub fn is_stable(&self) -> Result<bool, LtiError> {
        Ok(self.poles()?.iter().all(|p| p.re < -1e-12 * p.norm().max(1.0)))
    }

    /// Frequency response `G(jω)` at `ω` in rad/s.
    pub fn freq_resp(&self, w: f64) -> Result<DMatrix<C64>, LtiError> {
        transfer_at(&self.a, &self.b, &self.c, &self.d, C64::new(0.0, w))
    }

    /// Transfer matrix at an arbitrary complex point `s`.
    pub fn eval(&self, s: C64) -> Result<DMatrix<C64>, LtiError> {
        transfer_at(&self.a, &self.b, &self.c, &self.d, s)
    }

    /// Static gain `G(0) = D − C A⁻¹ B`; fails if A is singular.
    pub fn dc_gain(&self) -> Result<DMatrix<f64>, LtiError> {
        if self.order() == 0 {
            return Ok(self.d.clone());
        }
        let x = self.a.clone().lu().solve(&self.b).ok_or_else(|| LtiError::Singular("dc_gain: A singular".into()))?;
        Ok(&self.d - &self.c * x)
    }

    /// H∞ norm `sup_ω σ̄(G(jω))` of a stable system, with the frequency (rad/s)
    /// where it is attained (∞ is reported as `f64::INFINITY` for a peak at
    /// infinite frequency, i.e. σ̄(D)).
    ///
    /// Method: Bruinsma–Steinbuch two-step iteration. A lower bound from test
    /// frequencies (0, the pole magnitudes, ∞) is raised by evaluating σ̄ at the
    /// midpoints of the intervals where the Hamiltonian
    /// `H(γ) = [A − B R⁻¹ Dᵀ C, −γ B R⁻¹ Bᵀ; γ Cᵀ S⁻¹ C, −(A − B R⁻¹ Dᵀ C)ᵀ]`,
    /// `R = DᵀD − γ²I`, `S = DDᵀ − γ²I`, has imaginary eigenvalues `jω`
    /// (these are exactly the frequencies where σ(G(jω)) = γ). Stops when
    /// `H((1+2 tol)·γ_lb)` has none: then the norm lies in `[γ_lb, (1+2 tol)γ_lb]`.
    /// Fails with [`LtiError::Unstable`] for an unstable system.
    pub fn hinf_norm(&self, tol: f64) -> Result<(f64, f64), LtiError> {
        if !self.is_stable()? {
            return Err(LtiError::Unstable("H∞ norm of an unstable system".into()));
        }
        let n = self.order();
        let sd = sigma_max(&self.d.map(|v| C64::new(v, 0.0)));
        let (mut lb, mut wpk) = (sd, f64::INFINITY);
        let mut test = vec![0.0];
        for p in self.poles()? {
            test.push(if p.im.abs() > 0.0 { p.norm() } else { p.re.abs() });
        }
        for w in test {
            let s = sigma_max(&self.freq_resp(w)?);
            if s > lb {
                lb = s;
                wpk = w;
            }
        }
        if n == 0 || lb == 0.0 {
            return Ok((lb, wpk));
        }
        let (m, p) = (self.inputs(), self.outputs());
        for _ in 0..60 {
            let g = (1.0 + 2.0 * tol) * lb;
            let r = self.d.transpose() * &self.d - DMatrix::<f64>::identity(m, m) * (g * g);
            let s = &self.d * self.d.transpose() - DMatrix::<f64>::identity(p, p) * (g * g);
            let ri = r.lu().try_inverse().ok_or_else(|| LtiError::Singular("hinf_norm: R".into()))?;
            let si = s.lu().try_inverse().ok_or_else(|| LtiError::Singular("hinf_norm: S".into()))?;
            let ae = &self.a - &self.b * &ri * self.d.transpose() * &self.c;
            let mut h = DMatrix::zeros(2 * n, 2 * n);
            h.view_mut((0, 0), (n, n)).copy_from(&ae);
            h.view_mut((0, n), (n, n)).copy_from(&(&self.b * &ri * self.b.transpose() * (-g)));
            h.view_mut((n, 0), (n, n)).copy_from(&(self.c.transpose() * &si * &self.c * g));
            h.view_mut((n, n), (n, n)).copy_from(&(-ae.transpose()));
            let scale = h.amax().max(1.0);
            let mut ws: Vec<f64> = eigenvalues(&h)?
                .into_iter()
                .filter(|l| l.re.abs() <= 1e-8 * scale && l.im > 0.0)
                .map(|l| l.im)
                .collect();
            if ws.is_empty() {
                return Ok((lb, wpk));
            }
            ws.sort_by(|a, b| a.total_cmp(b));
            let mut mids = Vec::new();
            for k in 0..ws.len() {
                if k + 1 < ws.len() {
                    mids.push((ws[k] * ws[k + 1]).sqrt());
                }
            }
            if ws.len() == 1 {
                mids.push(ws[0]);
            }
            let before = lb;
            for w in mids {
                let s = sigma_max(&self.freq_resp(w)?);
                if s > lb {
                    lb = s;
                    wpk = w;
                }
            }
            if lb <= before {
                // Numerically tangent crossing: the bound cannot rise any more.
                return Ok((lb, wpk));
            }
        }
        Err(LtiError::NoConvergence("hinf_norm: 60 iterations".into()))
    }

    /// Controllability Gramian P of a stable system: `A P + P Aᵀ + B Bᵀ = 0`.
    pub fn gramian_c(&self) -> Result<DMatrix<f64>, LtiError> {
        super::riccati::lyap(&self.a, &(&self.b * self.b.transpose()))
            .map(|s| s.x)
            .map_err(|e| LtiError::Unstable(format!("controllability Gramian: {e}")))
    }

    /// Observability Gramian Q of a stable system: `Aᵀ Q + Q A + Cᵀ C = 0`.
    pub fn gramian_o(&self) -> Result<DMatrix<f64>, LtiError> {
        super::riccati::lyap(&self.a.transpose(), &(self.c.transpose() * &self.c))
            .map(|s| s.x)
            .map_err(|e| LtiError::Unstable(format!("observability Gramian: {e}")))
    }

    /// Hankel singular values of a stable system, descending:
    /// `σᵢ = sqrt(λᵢ(P Q))`, computed as the singular values of `R_Qᵀ R_P`
    /// with `P = R_P R_Pᵀ`, `Q = R_Q R_Qᵀ` (symmetric square roots).
    pub fn hankel_singular_values(&self) -> Result<Vec<f64>, LtiError> {
        if !self.is_stable()? {
            return Err(LtiError::Unstable("Hankel singular values need a stable system (split off unstable modes first)".into()));
        }
        let rp = psd_sqrt(&self.gramian_c()?);
        let rq = psd_sqrt(&self.gramian_o()?);
        let mut s: Vec<f64> = (rq.transpose() * rp).singular_values().iter().copied().collect();
        s.sort_by(|a, b| b.total_cmp(a));
        Ok(s)
    }

    /// Discretize by the bilinear (Tustin) transform
    /// `s = (1/β)(z − 1)/(z + 1)` with `β = ts/2`, or with pre-warping at
    /// `ω_p` rad/s: `β = tan(ω_p ts/2)/ω_p` (the responses then agree exactly
    /// at `ω_p`). Realization: `M = (I − βA)⁻¹`, `A_d = M(I + βA)`,
    /// `B_d = 2β·M B`, `C_d = C M`, `D_d = D + β C M B`.
    /// Fails if `I − βA` is singular (a pole at `s = 1/β`) or `ts ≤ 0`.
    pub fn c2d_tustin(&self, ts: f64, prewarp: Option<f64>) -> Result<DiscreteStateSpace, LtiError> {
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(LtiError::Shape(format!("sample time {ts} must be positive")));
        }
        let beta = match prewarp {
            Some(w) if w > 0.0 => {
                if w * ts / 2.0 >= std::f64::consts::FRAC_PI_2 {
                    return Err(LtiError::Shape(format!("pre-warp frequency {w} rad/s is above Nyquist")));
                }
                (w * ts / 2.0).tan() / w
            }
            _ => ts / 2.0,
        };
        let n = self.order();
        let id = DMatrix::<f64>::identity(n, n);
        let m = (&id - &self.a * beta)
            .lu()
            .try_inverse()
            .ok_or_else(|| LtiError::Singular("Tustin: I − βA".into()))?;
        let mb = &m * &self.b;
        Ok(DiscreteStateSpace {
            a: &m * (&id + &self.a * beta),
            b: &mb * (2.0 * beta),
            c: &self.c * &m,
            d: &self.d + &self.c * &mb * beta,
            ts,
        })
    }

    /// Discretize with a zero-order hold on the input:
    /// `exp([A B; 0 0]·ts) = [A_d B_d; 0 I]`, `C_d = C`, `D_d = D`.
    pub fn c2d_zoh(&self, ts: f64) -> Result<DiscreteStateSpace, LtiError> {
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(LtiError::Shape(format!("sample time {ts} must be positive")));
        }
        let (n, m) = (self.order(), self.inputs());
        let mut big = DMatrix::zeros(n + m, n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * ts));
        let e = big.exp();
        if e.iter().any(|v| !v.is_finite()) {
            return Err(LtiError::NonFinite("matrix exponential"));
        }
        Ok(DiscreteStateSpace {
            a: e.view((0, 0), (n, n)).into_owned(),
            b: e.view((0, n), (n, m)).into_owned(),
            c: self.c.clone(),
            d: self.d.clone(),
            ts,
        })
    }
}

/// Diagonal similarity scaling of the state (powers of 2, Parlett–Reinsch
/// balancing of A): the same transfer function, better-scaled matrices.
pub fn balance_state(sys: &StateSpace) -> StateSpace {
    if sys.order() == 0 {
        return sys.clone();
    }
    let mut a = sys.a.clone();
    let d = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let t = DMatrix::from_diagonal(&d);
    let ti = DMatrix::from_diagonal(&d.map(|v| 1.0 / v));
    sys.transform(&t, &ti)
}

/// Symmetric square root factor `R` with `R Rᵀ = P` of a symmetric positive
/// semidefinite matrix (negative rounding-level eigenvalues are set to 0).
pub fn psd_sqrt(p: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (p + p.transpose()) * 0.5;
    let e = sym.symmetric_eigen();
    let sq = DVector::from_iterator(e.eigenvalues.len(), e.eigenvalues.iter().map(|l| l.max(0.0).sqrt()));
    &e.eigenvectors * DMatrix::from_diagonal(&sq)
}

impl DiscreteStateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    /// Poles (eigenvalues of A), in the z-plane.
    pub fn poles(&self) -> Result<Vec<C64>, LtiError> {
        eigenvalues(&self.a)
    }
    /// Whether all poles lie strictly inside the unit circle.
    pub fn is_stable(&self) -> Result<bool, LtiError> {
        Ok(self.poles()?.iter().all(|p| p.norm() < 1.0 - 1e-12))
    }
    /// Frequency response `G(e^{jω ts})` at `ω` in rad/s.
    pub fn freq_resp(&self, w: f64) -> Result<DMatrix<C64>, LtiError> {
        let z = C64::new(0.0, w * self.ts).exp();
        transfer_at(&self.a, &self.b, &self.c, &self.d, z)
    }
    /// Series connection `self` then `next` (same sample time).
    pub fn series(&self, next: &DiscreteStateSpace) -> Result<DiscreteStateSpace, LtiError> {
        let a = StateSpace::new(self.a.clone(), self.b.clone(), self.c.clone(), self.d.clone())?;
        let b = StateSpace::new(next.a.clone(), next.b.clone(), next.c.clone(), next.d.clone())?;
        let s = a.series(&b)?;
        Ok(DiscreteStateSpace { a: s.a, b: s.b, c: s.c, d: s.d, ts: self.ts })
    }
    /// Feedback interconnection, as [`StateSpace::feedback`] (same algebra).
    pub fn feedback(&self, h: &DiscreteStateSpace, negative: bool) -> Result<DiscreteStateSpace, LtiError> {
        let a = StateSpace::new(self.a.clone(), self.b.clone(), self.c.clone(), self.d.clone())?;
        let b = StateSpace::new(h.a.clone(), h.b.clone(), h.c.clone(), h.d.clone())?;
        let s = a.feedback(&b, negative)?;
        Ok(DiscreteStateSpace { a: s.a, b: s.b, c: s.c, d: s.d, ts: self.ts })
    }
    /// A pure delay of `k` samples on each of `m` channels, `y[n] = u[n−k]`.
    pub fn delay(m: usize, k: usize, ts: f64) -> DiscreteStateSpace {
        if k == 0 {
            return DiscreteStateSpace {
                a: DMatrix::zeros(0, 0),
                b: DMatrix::zeros(0, m),
                c: DMatrix::zeros(m, 0),
                d: DMatrix::identity(m, m),
                ts,
            };
        }
        let n = m * k;
        let mut a = DMatrix::zeros(n, n);
        for i in m..n {
            a[(i, i - m)] = 1.0;
        }
        let mut b = DMatrix::zeros(n, m);
        let mut c = DMatrix::zeros(m, n);
        for i in 0..m {
            b[(i, i)] = 1.0;
            c[(i, n - m + i)] = 1.0;
        }
        DiscreteStateSpace { a, b, c, d: DMatrix::zeros(m, m), ts }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sample time of the Tustin transform must be a positive finite
    /// number: zero, negative, infinite and NaN are refused.
    #[test]
    fn tustin_refuses_a_sample_time_that_is_not_positive_and_finite() {
        let g = StateSpace::new(DMatrix::from_element(1, 1, -1.0), DMatrix::from_element(1, 1, 1.0), DMatrix::from_element(1, 1, 1.0), DMatrix::zeros(1, 1)).unwrap();
        for ts in [0.0, -1e-3, f64::INFINITY, f64::NAN] {
            assert!(g.c2d_tustin(ts, None).is_err(), "ts = {ts} accepted");
        }
        assert!(g.c2d_tustin(1e-3, None).is_ok());
    }

    /// The one-state system ẋ = a x + b u, y = c x + d u.
    fn scalar(a: f64, b: f64, c: f64, d: f64) -> StateSpace {
        let m = |v| DMatrix::from_element(1, 1, v);
        StateSpace::new(m(a), m(b), m(c), m(d)).unwrap()
    }

    fn first_order(tau: f64, k: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0 / tau),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, k / tau),
            DMatrix::zeros(1, 1),
        )
        .unwrap()
    }

    fn second_order(wn: f64, zeta: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * zeta * wn]),
            DMatrix::from_row_slice(2, 1, &[0.0, wn * wn]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap()
    }

    #[test]
    fn series_and_parallel_multiply_and_add_responses() {
        let g1 = first_order(0.5, 2.0);
        let g2 = second_order(3.0, 0.2);
        let s = g1.series(&g2).unwrap();
        let p = g1.parallel(&g2).unwrap();
        for w in [0.0, 0.3, 3.0, 30.0] {
            let a = g1.freq_resp(w).unwrap()[(0, 0)];
            let b = g2.freq_resp(w).unwrap()[(0, 0)];
            assert!((s.freq_resp(w).unwrap()[(0, 0)] - a * b).norm() < 1e-12);
            assert!((p.freq_resp(w).unwrap()[(0, 0)] - (a + b)).norm() < 1e-12);
        }
    }

    #[test]
    fn feedback_matches_closed_loop_formula() {
        let g = second_order(3.0, 0.2);
        let k = scalar(-2.0, 1.0, 3.0, 0.5);
        let cl = g.feedback(&k, true).unwrap();
        for w in [0.0, 1.0, 10.0] {
            let gv = g.freq_resp(w).unwrap()[(0, 0)];
            let kv = k.freq_resp(w).unwrap()[(0, 0)];
            let want = gv / (C64::new(1.0, 0.0) + gv * kv);
            assert!((cl.freq_resp(w).unwrap()[(0, 0)] - want).norm() < 1e-12);
        }
    }

    #[test]
    fn hinf_norm_of_resonant_second_order() {
        // Peak of a second-order low-pass: 1/(2ζ sqrt(1−ζ²)) at ω = ωn sqrt(1−2ζ²).
        let (wn, z) = (3.0, 0.05);
        let g = second_order(wn, z);
        let (n, w) = g.hinf_norm(1e-10).unwrap();
        let want = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        assert!((n - want).abs() < 1e-8 * want, "{n} vs {want}");
        assert!((w - wn * (1.0 - 2.0 * z * z).sqrt()).abs() < 1e-3);
        assert!(matches!(
            StateSpace::new(DMatrix::from_element(1, 1, 1.0), DMatrix::from_element(1, 1, 1.0), DMatrix::from_element(1, 1, 1.0), DMatrix::zeros(1, 1))
                .unwrap()
                .hinf_norm(1e-8),
            Err(LtiError::Unstable(_))
        ));
    }

    #[test]
    fn hankel_singular_values_of_first_order() {
        // G = k/(τs+1): σ = |k|/2.
        let g = first_order(0.5, 3.0);
        let h = g.hankel_singular_values().unwrap();
        assert!((h[0] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn tustin_matches_bilinear_map_and_prewarp() {
        let g = second_order(30.0, 0.3);
        let ts = 0.01;
        let gd = g.c2d_tustin(ts, None).unwrap();
        for w in [0.1, 10.0, 100.0] {
            let z = C64::new(0.0, w * ts).exp();
            let s = (z - 1.0) / (z + 1.0) * (2.0 / ts);
            let want = g.eval(s).unwrap()[(0, 0)];
            assert!((gd.freq_resp(w).unwrap()[(0, 0)] - want).norm() < 1e-12 * want.norm().max(1.0));
        }
        let gp = g.c2d_tustin(ts, Some(30.0)).unwrap();
        let a = gp.freq_resp(30.0).unwrap()[(0, 0)];
        let b = g.freq_resp(30.0).unwrap()[(0, 0)];
        assert!((a - b).norm() < 1e-10 * b.norm());
        // pre-warping at ω → 0 is the plain map (tan(ωT/2)/ω → T/2): ω = 0
        // (or a negative one) gives exactly the plain Tustin, a tiny ω
        // agrees with it to second order
        assert_eq!(g.c2d_tustin(ts, Some(0.0)).unwrap(), gd);
        assert_eq!(g.c2d_tustin(ts, Some(-1.0)).unwrap(), gd);
        let tiny = g.c2d_tustin(ts, Some(1e-4)).unwrap();
        assert!((&tiny.a - &gd.a).norm() < 1e-9 && (&tiny.b - &gd.b).norm() < 1e-9);
    }

    #[test]
    fn zoh_of_integrator_chain_is_exact() {
        // First order: a_d = e^{−ts/τ}, b_d = τ(1 − a_d).
        let g = first_order(0.5, 1.0);
        let gd = g.c2d_zoh(0.1).unwrap();
        let ad = (-0.2f64).exp();
        assert!((gd.a[(0, 0)] - ad).abs() < 1e-14);
        assert!((gd.b[(0, 0)] - 0.5 * (1.0 - ad)).abs() < 1e-14);
        assert!(gd.is_stable().unwrap());
    }

    #[test]
    fn delay_is_a_shift() {
        let d = DiscreteStateSpace::delay(1, 2, 1e-3);
        let z = C64::new(0.0, 0.7).exp();
        let h = d.freq_resp(0.7 / 1e-3).unwrap()[(0, 0)];
        assert!((h - z.powi(-2)).norm() < 1e-12);
    }

    /// `scale_output(k)` is y ← k·y: its frequency response is k times the
    /// system's at every frequency, through C and through the feedthrough D
    /// alike (G(s) = (s + 3)/(s + 1) = 1 + 2/(s + 1), k = 2.5 and −1).
    #[test]
    fn scale_output_multiplies_the_response() {
        let g = scalar(-1.0, 1.0, 2.0, 1.0);
        for k in [2.5, -1.0] {
            let gk = g.scale_output(k);
            for w in [0.0, 0.3, 1.0, 10.0, 1e4] {
                let want = C64::new(k, 0.0) * (C64::new(3.0, w) / C64::new(1.0, w));
                let got = gk.freq_resp(w).unwrap()[(0, 0)];
                assert!((got - want).norm() < 1e-12 * want.norm(), "k {k}, w {w}: {got} vs {want}");
            }
        }
    }
}
