//! Respiratory mechanics: one compartment, or a shared airway feeding two
//! parallel compartments (R_i, C_i), and their integration over one step.
//!
//! Equations (SI; u = p_aw − p_mus is the driving pressure, the same for
//! every compartment because one effort acts on the whole lung):
//! - one compartment: `ΔP_aw(q) + R_1·q = u − P_el(V)`, `dV/dt = q`;
//! - two compartments: junction pressure `p_j = u − ΔP_aw(q)`,
//!   `q_i = (p_j − P_el,i(V_i))/R_i`, `q = q_1 + q_2`, `dV_i/dt = q_i`.
//!   Eliminating p_j: `(K1 + 1/G)·q + K2·q|q| = S/G`, `G = Σ 1/R_i`,
//!   `S = G·u − Σ P_el,i/R_i`, solved in closed form ([`Rohrer::flow`]).
//!
//! Integration over a step of `h = Ts` with `p_aw` held:
//! - **Exact** when everything is linear (airway linear and the same both
//!   ways, linear compliances): the ZOH of the 1- or 2-state linear system,
//!   `z⁺ = z + (Φ − I)z + Γ·p_aw − Σ_i K_i·p_mus(t + s_i)`, `Φ = e^{Ah}`,
//!   `Γ = A⁻¹(Φ − I)b`, with the muscle convolution
//!   `∫₀ʰ e^{A(h−s)} b p_mus(t+s) ds` by 5-point Gauss–Legendre on each piece
//!   between the breakpoints of the wave (jumps and kinks split off), kernels
//!   `K_i = w_i·e^{A(h−s_i)}·b` precomputed for the unsplit step. For one
//!   compartment this is `lung.rs`'s scheme term by term (φ − 1 by `exp_m1`).
//! - **Taylor** otherwise (Rohrer, inspiratory ≠ expiratory, sigmoid): the
//!   Taylor series of order K = 5 of the solution over the step, in the
//!   scaled time τ = (t − t0)/h ∈ [0, 1]. With `p_aw` held and p_mus given
//!   on the step as a degree-4 polynomial (through its values at the GL5
//!   nodes, tabulated per breath: [`StepEffort::taylor`]), the coefficients
//!   follow order by order from the equations above, each from the lower
//!   ones: the recoils' `E_k` from the volumes' `Z_k` (linear: `Z_k/C`;
//!   sigmoid: the series of ln y and ln(1 − y) by the recursion of
//!   `(ln f)' = f'/f`), the airway drive's `S_k`, the flow's `Q_k` from
//!   `(K1 + 2K2σQ_0)·Q_k = S_k − K2σ·Σ_{j=1}^{k−1} Q_j Q_{k−j}` (Rohrer's
//!   quadratic differentiated; `K1 + 2K2σQ_0 = √(K1² + 4K2|S_0|)` is the
//!   root of the closed-form order 0, [`Rohrer::flow`], so the whole step
//!   costs one square root and two divisions), then `Z_{k+1} = h·q_k/(k+1)`.
//!   The increment is `Σ_{k=1}^{K} Z_k`. For a linear system this is the
//!   degree-5 Taylor polynomial of `e^{Ah}`, one order above RK4's; its
//!   error per step is the first omitted term, `≈ |Z_5|·h·λ/6` for a mode
//!   of rate λ. Why Taylor and not a linearised ZOH step: the Rohrer law's
//!   linearisation changes with the flow at every step, so its Φ, Γ would be
//!   recomputed (a 2×2 exponential) or tabulated and interpolated (an error
//!   of its own) per step; the Taylor step is exact in its structure (the
//!   quadratic is differentiated, not linearised), needs no table of the
//!   mechanics, and its last term is a free error estimate.
//!
//!   **Error control and fallback.** The Taylor step is refused (and the
//!   step taken by RK4, below) when (i) the airway drive may change sign in
//!   the step, `|S_0| ≤ Σ_{k≥1} |S_k|` (a flow reversal: the Rohrer law
//!   switches branch, with insp ≠ exp its slope jumps, and the series of one
//!   branch does not describe the other), (ii) the last term exceeds
//!   [`TAYLOR_TOL`] = 1e-13 m³ (0.1 nL) in any compartment (a sigmoid near
//!   its asymptote, a very fast mode), so that the omitted remainder is
//!   below ≈ 1e-15 m³ per step where the step is taken, or (iii) p_mus has
//!   a breakpoint strictly inside the step (a jump or kink off the grid) or
//!   the end state leaves the sigmoid's range. On the presets this is a few
//!   steps per breath (copd 55, ards_severe 91 of 60 000 steps).
//! - **RK4** (the fallback, and the whole scheme with [`Lungs::force_rk4`]):
//!   classical Runge–Kutta, the step first cut at the breakpoints of p_mus
//!   inside it, each piece with `m` equal substeps, `m = ⌈2·h·λ_max⌉` from a
//!   bound of the fastest linearised rate (so `h/m·λ ≤ 0.5`), and as the
//!   fallback at least 16 (the kink of a flow reversal lies inside one
//!   substep, where the error is O(dt²): 16 substeps make it 256× smaller
//!   than one). Global error O((h/m)⁴) for smooth p_mus. Before the Taylor
//!   step this was the scheme of every nonlinear step (with m = 1 at most
//!   presets).
//!
//!   Accuracy (tests/patient_mechanics.rs, against the same run at Ts/100
//!   with every step through RK4): volume ≤ 2e-10 of the run's largest
//!   volume and mean flow per step ≤ 2.2e-7 L/s for Rohrer, insp ≠ exp,
//!   sigmoid near its asymptote, two compartments with pendelluft and jumps
//!   of p_mus; tested to 1e-8 and 1e-6 L/s (1/5000 of the flow sensor's σ).
//!   The scheme it replaces missed by up to 3e-5 L/s (flow reversal) and
//!   0.01 L/s (a jump inside a step) there.
//!
//! The reported flow is the mean over the step, `(V(t+h) − V(t))/h`, as in
//! `lung.rs`: a plate that delivers it reproduces the lung volume exactly.

use serde::{Deserialize, Serialize};

use super::compliance::Compliance;
use super::effort::{gl5_taylor, gl_time, start_time, BreathWave, StepEffort, GL5};
use super::resistance::{Airway, Rohrer};
use super::PatientError;
use crate::units;

/// One compartment: its own (linear) resistance and elastic element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Compartment {
    /// R_i, Pa·s/m³ (> 0 with two compartments; ≥ 0 with one, in series with the airway).
    pub resistance: f64,
    pub compliance: Compliance,
}

/// Airway plus one or two compartments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mechanics {
    pub airway: Airway,
    pub compartments: Vec<Compartment>,
}

/// More substeps than this means the model is too stiff for the step.
const MAX_SUBSTEPS: usize = 1000;

impl Mechanics {
    /// The paper's lung: R (Pa·s/m³), C (m³/Pa), one compartment.
    pub fn one(r: f64, c: f64) -> Self {
        Self { airway: Airway::linear(r), compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::Linear { c } }] }
    }
    pub fn n(&self) -> usize {
        self.compartments.len()
    }
    pub fn is_linear(&self) -> bool {
        self.airway.is_linear() && self.compartments.iter().all(|c| c.compliance.is_linear())
    }
    pub fn validate(&self) -> Result<(), PatientError> {
        self.airway.validate("patient.airway")?;
        let n = self.n();
        if !(1..=2).contains(&n) {
            return Err(PatientError::param("patient.compartments", n as f64, "1", "1 or 2 compartments"));
        }
        for (i, c) in self.compartments.iter().enumerate() {
            let key = format!("patient.compartment[{i}]");
            let ok = c.resistance.is_finite() && if n == 2 { c.resistance > 0.0 } else { c.resistance >= 0.0 };
            if !ok {
                return Err(PatientError::param(
                    format!("{key}.resistance"),
                    units::HPA_S_PER_L.from_si(c.resistance),
                    "hPa.s/L",
                    if n == 2 { "R_i > 0 with two compartments" } else { "R_1 ≥ 0" },
                ));
            }
            c.compliance.validate(&key)?;
        }
        Ok(())
    }
    /// Series resistance seen after the airway: R_1 (one) or 1/G (two).
    fn series(&self) -> f64 {
        match self.n() {
            1 => self.compartments[0].resistance,
            _ => 1.0 / self.compartments.iter().map(|c| 1.0 / c.resistance).sum::<f64>(),
        }
    }
    /// Bound of the fastest linearised rate (1/s) at the recoil pressures
    /// `pel` (local compliances there; the Rohrer resistance is ≥ K1).
    fn rate_bound(&self, pel: [f64; 2]) -> f64 {
        let r0 = self.airway.k1_min();
        let c = &self.compartments;
        match self.n() {
            1 => 1.0 / ((r0 + c[0].resistance) * c[0].compliance.local(pel[0])),
            // Gershgorin on the linearised A: each row ≤ 2·g_i/C_i
            _ => (0..2).map(|i| 2.0 / (c[i].resistance * c[i].compliance.local(pel[i]))).fold(0.0, f64::max),
        }
    }

}

/// Derived coefficients of the hot loop (divisions done once per change).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Coef {
    n: usize,
    /// Conductances 1/R_i (two compartments).
    g: [f64; 2],
    /// Series resistance after the airway (R_1, or 1/G).
    series: f64,
    /// Airway branches, and the same with `series` added to K1.
    insp: Rohrer,
    exp: Rohrer,
    insp_s: Rohrer,
    exp_s: Rohrer,
    /// 1/C_i for linear compartments (0 where sigmoid).
    inv_c: [f64; 2],
    linear_c: [bool; 2],
    /// RK4 substeps when every compliance is linear (the bound is then
    /// state-independent); 0 otherwise.
    fixed_substeps: usize,
    /// Taylor step, linear compliances: `S_k = W_k − sig[0] Z_0,k − sig[1] Z_1,k`
    /// (two: `sig_i = series·g_i/C_i`; one: `1/C`), and `gh[i][k] = h·g_i/(k+1)`
    /// (two compartments; one: `h/(k+1)`).
    sig: [f64; 2],
    gh: [[f64; TAYLOR_ORDER]; 2],
    /// Every compliance linear.
    all_linear_c: bool,
}

impl Coef {
    fn new(m: &Mechanics, h: f64) -> Self {
        let series = m.series();
        let add = |r: Rohrer| Rohrer { k1: r.k1 + series, k2: r.k2 };
        let mut g = [0.0; 2];
        let mut inv_c = [0.0; 2];
        let mut linear_c = [false; 2];
        for (i, c) in m.compartments.iter().enumerate() {
            g[i] = if m.n() == 2 { 1.0 / c.resistance } else { 0.0 };
            if let Compliance::Linear { c } = c.compliance {
                inv_c[i] = 1.0 / c;
                linear_c[i] = true;
            }
        }
        let all_lin = linear_c[0] && (m.n() == 1 || linear_c[1]);
        let fixed_substeps = if all_lin { (2.0 * h * m.rate_bound([0.0; 2])).ceil().max(1.0).min(MAX_SUBSTEPS as f64) as usize } else { 0 };
        let sig = if m.n() == 2 { [series * g[0] * inv_c[0], series * g[1] * inv_c[1]] } else { [inv_c[0], 0.0] };
        let gi = if m.n() == 2 { g } else { [1.0, 0.0] };
        let gh = std::array::from_fn(|i| std::array::from_fn(|k| h * gi[i] / (k + 1) as f64));
        Self { n: m.n(), g, series, insp: m.airway.insp, exp: m.airway.exp, insp_s: add(m.airway.insp), exp_s: add(m.airway.exp), inv_c, linear_c, fixed_substeps, sig, gh, all_linear_c: all_lin }
    }
    /// Flows per compartment for the drive `u` and recoil pressures `pel`
    /// (the equations of [`Mechanics`], module doc).
    #[inline]
    fn flows(&self, u: f64, pel: [f64; 2]) -> [f64; 2] {
        if self.n == 1 {
            let dp = u - pel[0];
            let r = if dp >= 0.0 { &self.insp_s } else { &self.exp_s };
            return [r.flow(dp), 0.0];
        }
        let sg = u - self.series * (pel[0] * self.g[0] + pel[1] * self.g[1]);
        let (r, rs) = if sg >= 0.0 { (&self.insp, &self.insp_s) } else { (&self.exp, &self.exp_s) };
        let q = rs.flow(sg);
        let pj = u - r.drop(q);
        [self.g[0] * (pj - pel[0]), self.g[1] * (pj - pel[1])]
    }
}

type M2 = [[f64; 2]; 2];

fn sinhc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 + x * x / 6.0
    } else {
        x.sinh() / x
    }
}

/// `e^{M} − I` for a 2×2 `M`, accurate for small ‖M‖ (expm1 on the
/// eigenvalues): `e^{M} = e^{μ}[cosh δ·I + sinhc δ·(M − μI)]`,
/// μ = tr/2, δ² = μ² − det (δ imaginary: cos/sinc).
pub fn expm1_2x2(m: &M2) -> M2 {
    let mu = 0.5 * (m[0][0] + m[1][1]);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let d2 = mu * mu - det;
    let (diag, coef) = if d2 >= 0.0 {
        let d = d2.sqrt();
        (0.5 * ((mu + d).exp_m1() + (mu - d).exp_m1()), mu.exp() * sinhc(d))
    } else {
        let w = (-d2).sqrt();
        let sinc = if w < 1e-4 { 1.0 - w * w / 6.0 } else { w.sin() / w };
        (mu.exp_m1() - 2.0 * mu.exp() * (0.5 * w).sin().powi(2), mu.exp() * sinc)
    };
    [[diag + coef * (m[0][0] - mu), coef * m[0][1]], [coef * m[1][0], diag + coef * (m[1][1] - mu)]]
}

/// The exact step of a linear system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Exact {
    n: usize,
    a: M2,
    b: [f64; 2],
    phi_m1: M2,
    gamma: [f64; 2],
    /// GL5 kernels on the unsplit step, `w_i·(h/2)·e^{A(h−s_i)}b`.
    kern: [[f64; 2]; 5],
    /// One compartment: τ = RC, 1/R (lung.rs's split-step arithmetic).
    tau: f64,
    inv_r: f64,
}

impl Exact {
    fn new(m: &Mechanics, h: f64) -> Self {
        let r0 = m.airway.insp.k1;
        let cs: Vec<f64> = m.compartments.iter().map(|c| match c.compliance {
            Compliance::Linear { c } => c,
            Compliance::Sigmoid { .. } => f64::NAN, // not reached: is_linear() checked
        }).collect();
        if m.n() == 1 {
            let r = r0 + m.compartments[0].resistance;
            let c = cs[0];
            let tau = r * c;
            let phi_m1 = (-h / tau).exp_m1();
            let mut kern = [[0.0; 2]; 5];
            for (i, (x, w)) in GL5.iter().enumerate() {
                let s = gl_time(0.0, h, *x);
                kern[i][0] = w * 0.5 * h * (-(h - s) / tau).exp() / r;
            }
            return Self {
                n: 1,
                a: [[-1.0 / tau, 0.0], [0.0, 0.0]],
                b: [1.0 / r, 0.0],
                phi_m1: [[phi_m1, 0.0], [0.0, 0.0]],
                gamma: [-phi_m1 * c, 0.0],
                kern,
                tau,
                inv_r: 1.0 / r,
            };
        }
        let g = [1.0 / m.compartments[0].resistance, 1.0 / m.compartments[1].resistance];
        let den = 1.0 + r0 * (g[0] + g[1]);
        let mut a = [[0.0; 2]; 2];
        for i in 0..2 {
            for k in 0..2 {
                a[i][k] = g[i] * (r0 * g[k] / (cs[k] * den) - if i == k { 1.0 / cs[i] } else { 0.0 });
            }
        }
        let b = [g[0] / den, g[1] / den];
        let ah = [[a[0][0] * h, a[0][1] * h], [a[1][0] * h, a[1][1] * h]];
        let phi_m1 = expm1_2x2(&ah);
        // Γ = A⁻¹(Φ − I)b
        let pb = [phi_m1[0][0] * b[0] + phi_m1[0][1] * b[1], phi_m1[1][0] * b[0] + phi_m1[1][1] * b[1]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let gamma = [(a[1][1] * pb[0] - a[0][1] * pb[1]) / det, (-a[1][0] * pb[0] + a[0][0] * pb[1]) / det];
        let mut e = Self { n: 2, a, b, phi_m1, gamma, kern: [[0.0; 2]; 5], tau: 0.0, inv_r: 0.0 };
        for (i, (x, w)) in GL5.iter().enumerate() {
            let s = gl_time(0.0, h, *x);
            let k = e.kernel(h - s);
            e.kern[i] = [w * 0.5 * h * k[0], w * 0.5 * h * k[1]];
        }
        e
    }
    /// `e^{A·t}·b`.
    fn kernel(&self, t: f64) -> [f64; 2] {
        if self.n == 1 {
            return [(-t / self.tau).exp() * self.inv_r, 0.0];
        }
        let at = [[self.a[0][0] * t, self.a[0][1] * t], [self.a[1][0] * t, self.a[1][1] * t]];
        let em = expm1_2x2(&at);
        [
            (1.0 + em[0][0]) * self.b[0] + em[0][1] * self.b[1],
            em[1][0] * self.b[0] + (1.0 + em[1][1]) * self.b[1],
        ]
    }
    /// `∫₀ʰ e^{A(h−s)} b p_mus(t0 + s) ds`.
    fn muscle(&self, w: &BreathWave, t0: f64, h: f64, fast: Option<&StepEffort>) -> [f64; 2] {
        if let Some(se) = fast {
            let k = &self.kern;
            let gl: [f64; 5] = std::array::from_fn(|i| se.gl(i));
            let m0 = k[0][0] * gl[0] + k[1][0] * gl[1] + k[2][0] * gl[2] + k[3][0] * gl[3] + k[4][0] * gl[4];
            let m1 = k[0][1] * gl[0] + k[1][1] * gl[1] + k[2][1] * gl[2] + k[3][1] * gl[3] + k[4][1] * gl[4];
            return [m0, m1];
        }
        if w.amp == 0.0 && w.cough.is_none() {
            return [0.0; 2];
        }
        let mut cuts = [0.0; 8];
        let mut nc = 1;
        for bp in w.breakpoints() {
            // (duplicates give empty windows, which add nothing)
            if bp > t0 && bp < t0 + h {
                cuts[nc] = bp - t0;
                nc += 1;
            }
        }
        if nc == 1 {
            let mut m = [0.0; 2];
            for (i, (x, _)) in GL5.iter().enumerate() {
                let p = w.p(gl_time(t0, h, *x));
                m[0] += self.kern[i][0] * p;
                m[1] += self.kern[i][1] * p;
            }
            return m;
        }
        cuts[nc] = h;
        cuts[..=nc].sort_by(|a, b| a.total_cmp(b));
        let mut m = [0.0; 2];
        for win in cuts[..=nc].windows(2) {
            let (lo, hi) = (win[0], win[1]);
            let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            for (x, wt) in GL5 {
                let s = mid + half * x;
                let k = self.kernel(h - s);
                let p = w.p(t0 + s);
                m[0] += wt * half * k[0] * p;
                m[1] += wt * half * k[1] * p;
            }
        }
        m
    }
}

/// How a step is integrated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Scheme {
    Exact(Exact),
    /// Taylor series of order [`TAYLOR_ORDER`], RK4 substeps where its
    /// checks fail (module doc).
    Nonlinear,
}

/// Order of the Taylor step of the nonlinear mechanics.
const TAYLOR_ORDER: usize = 5;
/// Largest accepted last Taylor term |Z_K| of any compartment's volume, m³
/// (1e-10 L); above it the step is taken by RK4 substeps.
pub const TAYLOR_TOL: f64 = 1e-13;

/// Least RK4 substeps per piece of a step the Taylor step hands over (a
/// flow reversal puts a kink of the flow law inside the step, where RK4's
/// error is O(dt²) on the substep that holds it).
const FALLBACK_SUBSTEPS: usize = 16;

/// Why a Taylor step was not taken (the step then goes through RK4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NoTaylor {
    /// The driving pressure of the airway may change sign in the step (the
    /// Rohrer law switches branch: not analytic there).
    SignChange,
    /// The last term exceeds [`TAYLOR_TOL`].
    Error,
}

/// Mechanics with its state: volumes V_i (m³) and volume origins V₀_i.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lungs {
    mech: Mechanics,
    scheme: Scheme,
    h: f64,
    v: [f64; 2],
    v0: [f64; 2],
    last_substeps: usize,
    coef: Coef,
    /// Nonlinear steps taken by RK4 (fallback, or forced) so far.
    #[serde(default)]
    rk4_steps: u64,
    /// Integrate every nonlinear step by RK4 substeps (tests, benchmarks).
    #[serde(default)]
    force_rk4: bool,
}

/// Which quantity a mid-run mechanics change keeps continuous (besides the
/// volume, which is always continuous). See docs/patients.md §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Continuity {
    /// Elastic recoil P_el,i kept: the new P–V curve passes through the
    /// current operating point (origin moved). Flow stays continuous.
    Recoil,
    /// Volume origin kept: P_el jumps by the change of the curve at the
    /// current volume (a flow step of ΔP_el/R).
    Origin,
}

impl Lungs {
    /// At rest under the driving pressure `u0` = p_aw − p_mus (Pa): every
    /// compartment at P_el,i = u0, no flow.
    pub fn new(mech: Mechanics, h: f64, u0: f64) -> Result<Self, PatientError> {
        mech.validate()?;
        let scheme = Self::scheme(&mech, h)?;
        let mut v = [0.0; 2];
        for (i, c) in mech.compartments.iter().enumerate() {
            v[i] = c.compliance.volume(u0);
        }
        let coef = Coef::new(&mech, h);
        let l = Self { mech, scheme, h, v, v0: [0.0; 2], last_substeps: 0, coef, rk4_steps: 0, force_rk4: false };
        if !l.mech.is_linear() {
            l.substeps_for(l.recoil()?)?;
        }
        Ok(l)
    }
    fn scheme(mech: &Mechanics, h: f64) -> Result<Scheme, PatientError> {
        if mech.is_linear() {
            return Ok(Scheme::Exact(Exact::new(mech, h)));
        }
        Ok(Scheme::Nonlinear)
    }
    /// RK4 substeps for the current state: `⌈2·h·λ⌉` with λ the local rate
    /// bound at the current recoil pressures (so `h/m·λ ≤ 0.5`).
    fn substeps_for(&self, pel: [f64; 2]) -> Result<usize, PatientError> {
        let m = (2.0 * self.h * self.mech.rate_bound(pel)).ceil().max(1.0);
        if !(m <= MAX_SUBSTEPS as f64) {
            return Err(PatientError::Inconsistent {
                keys: vec!["patient.airway", "patient.compartment[i].compliance"],
                reason: format!(
                    "the mechanics are too stiff at the current state for a step of {} s ({m} RK4 substeps needed, at most {MAX_SUBSTEPS}): a sigmoid compartment is near its asymptote (recoil {:?} hPa)",
                    self.h,
                    [units::to_hpa(pel[0]), units::to_hpa(pel[1])]
                ),
            });
        }
        Ok(m as usize)
    }
    pub fn mechanics(&self) -> &Mechanics {
        &self.mech
    }
    /// RK4 substeps the last step used (0 for the exact scheme and for a
    /// Taylor step).
    pub fn substeps(&self) -> usize {
        self.last_substeps
    }
    /// Nonlinear steps integrated by RK4 so far (the Taylor step's fallback,
    /// or every nonlinear step with [`Lungs::force_rk4`]).
    pub fn rk4_steps(&self) -> u64 {
        self.rk4_steps
    }
    /// Integrate every nonlinear step with the RK4 substeps instead of the
    /// Taylor step (the reference scheme of the tests and benchmarks).
    pub fn force_rk4(&mut self, on: bool) {
        self.force_rk4 = on;
    }
    /// Volumes V_i (m³).
    pub fn volumes(&self) -> [f64; 2] {
        self.v
    }
    /// Elastic recoil P_el,i (Pa) now.
    #[inline]
    pub fn recoil(&self) -> Result<[f64; 2], PatientError> {
        self.recoil_at(self.v)
    }
    /// Elastic recoil at volumes `v` (error names the compartment). The
    /// linear compliances inline; the sigmoid's branch is out of line.
    #[inline]
    fn recoil_at(&self, v: [f64; 2]) -> Result<[f64; 2], PatientError> {
        let co = &self.coef;
        if co.all_linear_c {
            return Ok([(v[0] - self.v0[0]) * co.inv_c[0], (v[1] - self.v0[1]) * co.inv_c[1]]);
        }
        self.recoil_nonlinear(v)
    }
    #[inline(never)]
    fn recoil_nonlinear(&self, v: [f64; 2]) -> Result<[f64; 2], PatientError> {
        let mut p = [0.0; 2];
        for (i, c) in self.mech.compartments.iter().enumerate() {
            let x = v[i] - self.v0[i];
            p[i] = match c.compliance.try_pressure(x) {
                Some(p) => p,
                None => return Err(c.compliance.outside(x, &format!("patient.compartment[{i}]"))),
            };
        }
        Ok(p)
    }

    /// Change the mechanics mid-run keeping `keep` continuous.
    pub fn set_mechanics(&mut self, mech: Mechanics, keep: Continuity) -> Result<(), PatientError> {
        mech.validate()?;
        if mech.n() != self.mech.n() {
            return Err(PatientError::param("patient.compartments", mech.n() as f64, "1", format!("the number of compartments cannot change mid-run (is {})", self.mech.n())));
        }
        let scheme = Self::scheme(&mech, self.h)?;
        let mut v0 = self.v0;
        let old = (self.mech.clone(), self.scheme.clone(), self.v0, self.coef);
        match keep {
            Continuity::Recoil => {
                let pel = self.recoil()?;
                for (i, c) in mech.compartments.iter().enumerate() {
                    v0[i] = self.v[i] - c.compliance.volume(pel[i]);
                }
            }
            Continuity::Origin => {
                for (i, c) in mech.compartments.iter().enumerate() {
                    c.compliance.pressure(self.v[i] - v0[i], &format!("patient.compartment[{i}]"))?;
                }
            }
        }
        self.coef = Coef::new(&mech, self.h);
        self.mech = mech;
        self.scheme = scheme;
        self.v0 = v0;
        if !self.mech.is_linear() {
            if let Err(e) = self.recoil().and_then(|p| self.substeps_for(p)) {
                (self.mech, self.scheme, self.v0, self.coef) = old;
                return Err(e);
            }
        }
        Ok(())
    }

    /// Advance one step with `p_aw` (Pa) held and the effort `w` from `t0`
    /// (s since its breath start); `fast` is the same effort tabulated for
    /// this step ([`super::Effort::step_effort`]), used when it applies.
    /// Returns the volume increments ΔV_i (m³).
    pub fn step(&mut self, p_aw: f64, w: &BreathWave, t0: f64, fast: Option<&StepEffort>) -> Result<[f64; 2], PatientError> {
        let (dv, ms) = self.increment(p_aw, w, t0, fast)?;
        self.apply(dv, ms);
        Ok(dv)
    }

    /// Commit the increments `dv` of [`Lungs::increment`] (`ms` substeps).
    #[inline]
    pub fn apply(&mut self, dv: [f64; 2], ms: usize) {
        self.last_substeps = ms;
        self.rk4_steps += (ms > 0) as u64;
        self.v[0] += dv[0];
        self.v[1] += dv[1];
    }

    /// The volume increments of [`Lungs::step`] and the RK4 substeps used
    /// (0 for the exact scheme and a Taylor step), without changing the state.
    pub fn increment(&self, p_aw: f64, w: &BreathWave, t0: f64, fast: Option<&StepEffort>) -> Result<([f64; 2], usize), PatientError> {
        let pel = self.recoil()?;
        self.increment_at(p_aw, w, t0, fast, pel)
    }

    /// [`Lungs::increment`] given the recoils now, `pel` = [`Lungs::recoil`].
    #[inline(always)]
    pub fn increment_at(&self, p_aw: f64, w: &BreathWave, t0: f64, fast: Option<&StepEffort>, pel: [f64; 2]) -> Result<([f64; 2], usize), PatientError> {
        let h = self.h;
        let mut used = 0;
        let dv = match &self.scheme {
            Scheme::Exact(e) => {
                let z = [self.v[0] - self.v0[0], self.v[1] - self.v0[1]];
                let m = e.muscle(w, t0, h, fast);
                if e.n == 1 {
                    [e.phi_m1[0][0] * z[0] + e.gamma[0] * p_aw - m[0], 0.0]
                } else {
                    [
                        e.phi_m1[0][0] * z[0] + e.phi_m1[0][1] * z[1] + e.gamma[0] * p_aw - m[0],
                        e.phi_m1[1][0] * z[0] + e.phi_m1[1][1] * z[1] + e.gamma[1] * p_aw - m[1],
                    ]
                }
            }
            Scheme::Nonlinear => {
                if !self.force_rk4 {
                    if let Some(pm) = Self::effort_taylor(w, t0, h, fast) {
                        if let Ok(dv) = self.taylor(p_aw, &pm, pel) {
                            return Ok((dv, 0));
                        }
                    }
                }
                let table = fast.map(|f| (f.start(), f.mid(), f.end()));
                let (dv, ms) = self.rk4(p_aw, w, t0, table, !self.force_rk4)?;
                used = ms;
                dv
            }
        };
        Ok((dv, used))
    }

    /// The volume increments of the exact (linear) scheme from the volumes
    /// `v` instead of the state's (as [`Lungs::increment`] would give there),
    /// or `None` for nonlinear mechanics. Pure; for the preview of
    /// [`super::Patient::preview`].
    #[inline]
    pub fn exact_increment_from(&self, v: [f64; 2], p_aw: f64, w: &BreathWave, t0: f64, fast: Option<&StepEffort>) -> Option<[f64; 2]> {
        let Scheme::Exact(e) = &self.scheme else { return None };
        let z = [v[0] - self.v0[0], v[1] - self.v0[1]];
        let m = e.muscle(w, t0, self.h, fast);
        Some(if e.n == 1 {
            [e.phi_m1[0][0] * z[0] + e.gamma[0] * p_aw - m[0], 0.0]
        } else {
            [
                e.phi_m1[0][0] * z[0] + e.phi_m1[0][1] * z[1] + e.gamma[0] * p_aw - m[0],
                e.phi_m1[1][0] * z[0] + e.phi_m1[1][1] * z[1] + e.gamma[1] * p_aw - m[1],
            ]
        })
    }

    /// p_mus over the step as Taylor coefficients in τ ([`StepEffort::taylor`]):
    /// from the table, zero without effort, from the wave at the GL5 nodes
    /// when no breakpoint is inside the step, else `None`.
    #[inline]
    fn effort_taylor(w: &BreathWave, t0: f64, h: f64, fast: Option<&StepEffort>) -> Option<[f64; 5]> {
        if let Some(f) = fast {
            return Some(std::array::from_fn(|k| f.taylor(k)));
        }
        if w.amp == 0.0 && w.cough.is_none() {
            return Some([0.0; 5]);
        }
        if w.breakpoints().iter().any(|&b| b > t0 && b < t0 + h) {
            return None;
        }
        let gl: [f64; 5] = std::array::from_fn(|i| w.p(gl_time(t0, h, GL5[i].0)));
        Some(gl5_taylor(&gl))
    }

    /// The Taylor step of order K = [`TAYLOR_ORDER`] in the scaled time
    /// τ = (t − t0)/h: the coefficients Z_k of the volumes, E_k of the
    /// recoils, S_k of the airway's driving pressure and Q_k of the airway
    /// flow follow order by order from the equations of [`Mechanics`]
    /// (module doc), from the recoils `pel` now. `Err` when a check fails
    /// (then RK4 is used).
    #[inline]
    fn taylor(&self, p_aw: f64, pm: &[f64; 5], pel: [f64; 2]) -> Result<[f64; 2], NoTaylor> {
        let co = &self.coef;
        if co.all_linear_c {
            return self.taylor_linear_c(p_aw, pm);
        }
        self.taylor_general(p_aw, pm, pel)
    }

    /// [`Lungs::taylor`] with linear compliances (E_k = Z_k/C), unrolled.
    #[inline]
    fn taylor_linear_c(&self, p_aw: f64, pm: &[f64; 5]) -> Result<[f64; 2], NoTaylor> {
        let co = &self.coef;
        let za = self.v[0] - self.v0[0];
        let zb = self.v[1] - self.v0[1];
        let (ica, icb) = (co.inv_c[0], co.inv_c[1]);
        let [sa, sb] = co.sig;
        let w0 = p_aw - pm[0];
        let s0 = w0 - sa * za - sb * zb;
        let insp = s0 >= 0.0;
        let (r, rs) = if insp { (&co.insp, &co.insp_s) } else { (&co.exp, &co.exp_s) };
        let k2s = if insp { rs.k2 } else { -rs.k2 };
        let root = (rs.k1 * rs.k1 + 4.0 * rs.k2 * s0.abs()).sqrt();
        let q0 = 2.0 * s0 / (rs.k1 + root);
        let d = 1.0 / root;
        let [ga, gb] = &co.gh;
        let (dv, s_var, z5) = if co.n == 1 {
            // Z_{k+1} = h/(k+1)·Q_k
            let z1 = ga[0] * q0;
            let s1 = -pm[1] - sa * z1;
            let q1 = d * s1;
            let z2 = ga[1] * q1;
            let s2 = -pm[2] - sa * z2;
            let q2 = d * (s2 - k2s * q1 * q1);
            let z3 = ga[2] * q2;
            let s3 = -pm[3] - sa * z3;
            let q3 = d * (s3 - k2s * 2.0 * q1 * q2);
            let z4 = ga[3] * q3;
            let s4 = -pm[4] - sa * z4;
            let q4 = d * (s4 - k2s * (2.0 * q1 * q3 + q2 * q2));
            let z5 = ga[4] * q4;
            ([z1 + z2 + z3 + z4 + z5, 0.0], s1.abs() + s2.abs() + s3.abs() + s4.abs(), [z5, 0.0])
        } else {
            // junction pressure P_j,k = W_k − K1 Q_k − K2σ (Q²)_k; Z_i,k+1 = h g_i/(k+1)·(P_j,k − Z_i,k/C_i)
            let k1 = r.k1;
            let pj0 = w0 - (k1 + k2s * q0) * q0;
            let (a1, b1) = (ga[0] * (pj0 - ica * za), gb[0] * (pj0 - icb * zb));
            let s1 = -pm[1] - sa * a1 - sb * b1;
            let q1 = d * s1;
            let k1q = k1 + 2.0 * k2s * q0; // ∂P_drop/∂Q_k at order k ≥ 1
            let pj1 = -pm[1] - k1q * q1;
            let (a2, b2) = (ga[1] * (pj1 - ica * a1), gb[1] * (pj1 - icb * b1));
            let s2 = -pm[2] - sa * a2 - sb * b2;
            let c2 = k2s * q1 * q1;
            let q2 = d * (s2 - c2);
            let pj2 = -pm[2] - k1q * q2 - c2;
            let (a3, b3) = (ga[2] * (pj2 - ica * a2), gb[2] * (pj2 - icb * b2));
            let s3 = -pm[3] - sa * a3 - sb * b3;
            let c3 = k2s * 2.0 * q1 * q2;
            let q3 = d * (s3 - c3);
            let pj3 = -pm[3] - k1q * q3 - c3;
            let (a4, b4) = (ga[3] * (pj3 - ica * a3), gb[3] * (pj3 - icb * b3));
            let s4 = -pm[4] - sa * a4 - sb * b4;
            let c4 = k2s * (2.0 * q1 * q3 + q2 * q2);
            let q4 = d * (s4 - c4);
            let pj4 = -pm[4] - k1q * q4 - c4;
            let (a5, b5) = (ga[4] * (pj4 - ica * a4), gb[4] * (pj4 - icb * b4));
            ([a1 + a2 + a3 + a4 + a5, b1 + b2 + b3 + b4 + b5], s1.abs() + s2.abs() + s3.abs() + s4.abs(), [a5, b5])
        };
        if !(s0.abs() > s_var || (s0 == 0.0 && s_var == 0.0)) {
            return Err(NoTaylor::SignChange);
        }
        if !(z5[0].abs() <= TAYLOR_TOL && z5[1].abs() <= TAYLOR_TOL) {
            return Err(NoTaylor::Error);
        }
        Ok(dv)
    }

    /// [`Lungs::taylor`] for any compliances (the sigmoid's recoil series
    /// from those of ln y and ln(1 − y)).
    fn taylor_general(&self, p_aw: f64, pm: &[f64; 5], e0: [f64; 2]) -> Result<[f64; 2], NoTaylor> {
        const K: usize = TAYLOR_ORDER;
        let co = &self.coef;
        let h = self.h;
        let n2 = co.n == 2;
        // volume (relative to the origin) and recoil coefficients per compartment
        let mut z = [[0.0; K + 1]; 2];
        let mut e = [[0.0; K]; 2];
        z[0][0] = self.v[0] - self.v0[0];
        z[1][0] = self.v[1] - self.v0[1];
        e[0][0] = e0[0];
        e[1][0] = e0[1];
        // sigmoid: ln y and ln(1 − y) coefficients, y = (x − a)/b
        let mut ly = [[0.0; K]; 2];
        let mut lm = [[0.0; K]; 2];
        let mut sig = [(0.0, 0.0, 0.0); 2]; // (1/b, 1/y0, 1/(1 − y0)), d
        let mut sig_d = [0.0; 2];
        let lin = [co.linear_c[0], co.linear_c[1] || !n2];
        for i in 0..co.n {
            if let Compliance::Sigmoid { a, b, d, .. } = self.mech.compartments[i].compliance {
                let y0 = (z[i][0] - a) / b;
                sig[i] = (1.0 / b, 1.0 / y0, 1.0 / (1.0 - y0));
                sig_d[i] = d;
            }
        }
        let mut q = [0.0; K];
        let mut s = [0.0; K];
        // order 0: the closed-form Rohrer flow
        let w0 = p_aw - pm[0];
        s[0] = if n2 { w0 - co.series * (co.g[0] * e[0][0] + co.g[1] * e[1][0]) } else { w0 - e[0][0] };
        let insp = s[0] >= 0.0;
        let (r, rs) = if insp { (&co.insp, &co.insp_s) } else { (&co.exp, &co.exp_s) };
        let k2s = if insp { rs.k2 } else { -rs.k2 };
        let root = (rs.k1 * rs.k1 + 4.0 * rs.k2 * s[0].abs()).sqrt();
        q[0] = 2.0 * s[0] / (rs.k1 + root);
        let dinv = 1.0 / root;
        let mut s_var = 0.0;
        // one order of the recursion; expanded for k = 0…K−1 (constant k:
        // the inner sums unroll)
        macro_rules! order {
            ($k:expr) => {{
                let k: usize = $k;
            if k > 0 {
                // recoil coefficients of order k from the volumes'
                for i in 0..co.n {
                    e[i][k] = if lin[i] {
                        z[i][k] * co.inv_c[i]
                    } else {
                        let (ib, iy, iy1) = sig[i];
                        let yk = z[i][k] * ib;
                        // (f ln f)' recursion: L_k = (f_k − (1/k) Σ_{j=1}^{k−1} j L_j f_{k−j}) / f_0
                        let (mut cy, mut cm) = (0.0, 0.0);
                        for j in 1..k {
                            let yj = z[i][k - j] * ib;
                            cy += j as f64 * ly[i][j] * yj;
                            cm -= j as f64 * lm[i][j] * yj;
                        }
                        ly[i][k] = (yk - cy / k as f64) * iy;
                        lm[i][k] = (-yk - cm / k as f64) * iy1;
                        sig_d[i] * (ly[i][k] - lm[i][k])
                    };
                }
                let wk = -pm[k];
                s[k] = if n2 { wk - co.series * (co.g[0] * e[0][k] + co.g[1] * e[1][k]) } else { wk - e[0][k] };
                s_var += s[k].abs();
                // (K1s + 2 K2σ Q_0) Q_k = S_k − K2σ Σ_{j=1}^{k−1} Q_j Q_{k−j}, K1s + 2K2σQ_0 = root
                let mut c = 0.0;
                for j in 1..k {
                    c += q[j] * q[k - j];
                }
                q[k] = dinv * (s[k] - k2s * c);
            }
            let hk = h / (k + 1) as f64;
            if n2 {
                // junction pressure, then the compartments' flows
                let mut qq = 0.0;
                for j in 0..=k {
                    qq += q[j] * q[k - j];
                }
                let pj = if k == 0 { w0 } else { -pm[k] } - r.k1 * q[k] - k2s * qq;
                z[0][k + 1] = hk * co.g[0] * (pj - e[0][k]);
                z[1][k + 1] = hk * co.g[1] * (pj - e[1][k]);
            } else {
                z[0][k + 1] = hk * q[k];
            }
                    }};
        }
        order!(0);
        order!(1);
        order!(2);
        order!(3);
        order!(4);
        const _: () = assert!(TAYLOR_ORDER == 5, "order! is expanded for k = 0…4");
        // no branch switch inside the step: |S_0| > Σ_{k≥1} |S_k| ≥ max |S(τ) − S_0|
        if !(s[0].abs() > s_var || (s[0] == 0.0 && s_var == 0.0)) {
            return Err(NoTaylor::SignChange);
        }
        if !(z[0][K].abs() <= TAYLOR_TOL && z[1][K].abs() <= TAYLOR_TOL) {
            return Err(NoTaylor::Error);
        }
        let mut dv = [0.0; 2];
        for i in 0..2 {
            for k in 1..=K {
                dv[i] += z[i][k];
            }
        }
        // the end state must lie in the compliance domain (else RK4 decides)
        for i in 0..co.n {
            if !self.mech.compartments[i].compliance.contains(z[i][0] + dv[i]) {
                return Err(NoTaylor::Error);
            }
        }
        Ok(dv)
    }

    /// RK4 with `m` substeps (`m` from the stiffness bound, [`Lungs::substeps_for`]);
    /// `table` the tabulated p_mus (start, mid, end) of the step, used with
    /// one substep. The step is first cut at the breakpoints of p_mus inside
    /// it (each piece takes `m` substeps), and with `refine` (the Taylor
    /// step's fallback) every piece takes at least `FALLBACK_SUBSTEPS`.
    /// Returns the increments and the substeps taken.
    fn rk4(&self, p_aw: f64, w: &BreathWave, t0: f64, table: Option<(f64, f64, f64)>, refine: bool) -> Result<([f64; 2], usize), PatientError> {
        let h = self.h;
        let co = self.coef;
        let all_linear_c = co.all_linear_c;
        // with linear compliances the stiffness bound is constant (cached)
        let ms = match (all_linear_c, co.fixed_substeps) {
            (true, m) if m > 0 => m,
            _ => self.substeps_for(self.recoil()?)?,
        };
        // pieces [cuts[i], cuts[i+1]] of the step (s since t0)
        let mut cuts = [0.0; 8];
        let mut nc = 1;
        for bp in w.breakpoints() {
            if bp > t0 && bp < t0 + h {
                cuts[nc] = bp - t0;
                nc += 1;
            }
        }
        cuts[nc] = h;
        cuts[..=nc].sort_by(|a, b| a.total_cmp(b));
        let m_piece = if refine { ms.max(FALLBACK_SUBSTEPS) } else { ms };
        let table = if ms == 1 && !refine && nc == 1 { table } else { None };
        let mut v = self.v;
        let v0 = self.v0;
        let mut total = 0;
        for piece in cuts[..=nc].windows(2) {
            let (lo, hi) = (piece[0], piece[1]);
            if hi <= lo {
                continue;
            }
            let dt = (hi - lo) / m_piece as f64;
            total += m_piece;
            for s in 0..m_piece {
                let ta = t0 + lo + s as f64 * dt;
                let tb = if s + 1 == m_piece { t0 + hi } else { ta + dt };
                // p_mus at the stage times: tabulated (one substep) or direct;
                // the right limit at the substep's start, the left limit at its end
                let (pa, pm, pe) = match table {
                    Some(se) => se,
                    None => (w.p(start_time(ta, dt)), w.p(0.5 * (ta + tb)), w.p(tb - dt * 1e-9)),
                };
                let add = |v: [f64; 2], k: [f64; 2], c: f64| [v[0] + c * k[0], v[1] + c * k[1]];
                let (k1, k2, k3, k4);
                if all_linear_c {
                    // no domain to leave: no error path in the hot loop
                    let f = |v: [f64; 2], pmus: f64| co.flows(p_aw - pmus, [(v[0] - v0[0]) * co.inv_c[0], (v[1] - v0[1]) * co.inv_c[1]]);
                    k1 = f(v, pa);
                    k2 = f(add(v, k1, 0.5 * dt), pm);
                    k3 = f(add(v, k2, 0.5 * dt), pm);
                    k4 = f(add(v, k3, dt), pe);
                } else {
                    let f = |v: [f64; 2], pmus: f64| -> Result<[f64; 2], PatientError> { Ok(co.flows(p_aw - pmus, self.recoil_at(v)?)) };
                    k1 = f(v, pa)?;
                    k2 = f(add(v, k1, 0.5 * dt), pm)?;
                    k3 = f(add(v, k2, 0.5 * dt), pm)?;
                    k4 = f(add(v, k3, dt), pe)?;
                }
                for i in 0..2 {
                    v[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
        }
        if !all_linear_c {
            // the end state must lie in the compliance domain
            self.recoil_at(v)?;
        }
        Ok(([v[0] - self.v[0], v[1] - self.v[1]], total))
    }

    /// Instantaneous flows (total, per compartment) at the current state for
    /// the driving pressure `u` (diagnostics; the step reports mean flows).
    pub fn instantaneous_flows(&self, u: f64) -> Result<(f64, [f64; 2]), PatientError> {
        let q = self.coef.flows(u, self.recoil()?);
        Ok((q[0] + q[1], q))
    }
}
