//! Learning across breaths (`hinf-2dof-learn`, docs/control-learning.md):
//! an iterative-learning feed-forward over the effort period, added to the
//! duty of `hinf-2dof`.
//!
//! A *trial* is one breath of N = round(1/(f_mus·Ts)) steps (the lung's
//! phase grid, [`crate::lung::Lung::period_steps`]). Within a trial the
//! learned duty u_j(i), i = 0 … N−1, is a fixed sequence played against the
//! breath phase: a feed-forward, so the sampled closed loop inside a trial
//! is the paper's feedback loop, unchanged. After the trial's last sample the
//! duty of the next trial is computed from this trial's flow error
//! e_j(i) = V̇*(i) − V̇_meas(i) (m³/s):
//!
//! `u_{j+1} = Q( u_j + γ · z^n e_j )`, i.e.
//! `w(i) = u_j(i) + γ e_j((i + n) mod N)`,
//! `u_{j+1}(i) = Σ_{|m| ≤ M} q_|m| w((i + m) mod N) − mean`, then `|u| ≤ u_max`,
//!
//! with γ = `control.learn_gain` (duty per m³/s), the lead n =
//! `control.learn_lead` (steps: the error shows a duty change n steps
//! later), Q a zero-phase Gaussian low-pass of standard deviation σ =
//! `control.learn_q_sigma` (s; q_m ∝ exp(−(m Ts)²/(2σ²)), |m| ≤ M = ⌈3σ/Ts⌉,
//! Σ q = 1; σ = 0 is Q = 1) applied circularly over the breath (the breath
//! repeats), and the breath mean removed (Q(DC) = 0: a constant duty does
//! not move the flow in closed loop, so the mean of the error — the flow
//! sensor's offset — must not be integrated). u_max is the rig's duty limit.
//!
//! **Convergence.** With the nominal closed-loop process sensitivity
//! P(z) = [G(z) z^{−L} / (1 + K(z) G(z) z^{−L})]_flow from duty to measured
//! flow (nominal plant `plant.*` sampled by ZOH, the preview L =
//! `control.ff_lead` as its delay, the sampled H∞ controller K), the error of
//! a periodic disturbance d evolves over trials as
//! `e_{j+1} = Q (1 − γ z^n P) e_j + (1 − Q) d`, so the learning converges
//! monotonically (in the periodic steady state) if
//!
//! `ρ = max_ω |Q(e^{iω}) (1 − γ e^{iωn} P(e^{iω}))| < 1`
//!
//! over the harmonics of every period the layer may learn: ω from
//! 2π/[`MAX_PERIOD_STEPS`] to π (every breath rate the layer accepts; DC is
//! removed). [`check`] evaluates it on [`CHECK_POINTS`] log-spaced
//! frequencies of that band and the build refuses ρ ≥ 1 naming the keys.
//!
//! **Cost.** The next trial's table is computed during the trial: at step i,
//! w(i − n) and, once its window of 2M + 1 samples is complete,
//! u_{j+1}(i − n − M) (2M + 1 multiply-adds); at the trial's last step the
//! 2M + n entries whose window wraps around the breath, the mean and the
//! swap of the tables (callgrind, docs/control-learning.md §1: ≈470
//! instructions per step more than hinf-2dof, ≈96 000 at a breath's end).
//!
//! **Safety.** Memory: three buffers of one period (u_j, u_{j+1}, w) and n
//! samples of error, at most [`MAX_PERIOD_STEPS`] samples each; a longer
//! breath is refused. The
//! layer learns only from a complete, undisturbed trial: a phase that does
//! not follow the previous one (a retune moves the phase), a set-point
//! step of h* inside the trial, or a reference without a period (replay, a
//! patient with variability, sighs, coughs or apneas) drop the trial. A
//! change of the breath pattern (period, mechanics or effort: a retune, a
//! scenario event) forgets: the learned duty is zeroed and learning starts
//! again at the next breath start. With ρ < 1 the learned duty stays
//! bounded for any bounded error sequence (it is a contraction plus a
//! bounded input), and |u| ≤ u_max in any case.

use serde::{Deserialize, Serialize};

use crate::control::discrete::DiscreteController;
use crate::control::lti::{DiscreteStateSpace, C64};
use crate::control::synthesis::plant_ss;
use crate::params::{ControlParams, PlantParams};
use crate::units;

/// Longest breath the layer learns, steps (60 s at 1 ms): its three buffers
/// then hold 3 × 60 000 f64, 1.44 MB.
pub const MAX_PERIOD_STEPS: u64 = 60_000;

/// Frequencies at which [`check`] evaluates the condition.
pub const CHECK_POINTS: usize = 4000;

/// Error of the learning layer's parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearningError {
    /// The convergence condition fails.
    #[error(
        "hinf-2dof-learn: the learning would not converge with control.learn_gain = {gain_pct_per_lps} %/(L/s), \
         control.learn_lead = {lead} steps, control.learn_q_sigma = {sigma_s} s (nominal plant, control.ff_lead = {ff_lead} steps of delay): \
         max |Q(1 − γ z^n P)| = {rho:.6} ≥ 1 at {hz:.4} Hz; a smaller control.learn_gain, another control.learn_lead or a wider \
         control.learn_q_sigma (docs/control-learning.md §3)"
    )]
    Diverges { gain_pct_per_lps: f64, lead: u32, sigma_s: f64, ff_lead: u32, rho: f64, hz: f64 },
    /// The Q-filter is wider than half the breath.
    #[error(
        "hinf-2dof-learn: control.learn_q_sigma = {sigma_s} s makes the Q-filter {taps} steps wide, more than half the breath of {period} steps \
         less control.learn_lead (effort.rate = {rate_per_min} /min); allowed: 2·(2·⌈3σ/Ts⌉ + 1) + n ≤ N"
    )]
    FilterTooWide { sigma_s: f64, taps: usize, period: u64, rate_per_min: f64 },
    /// The breath is longer than the layer's memory.
    #[error(
        "hinf-2dof-learn: a breath of {period} steps (effort.rate = {rate_per_min} /min at sim.ts = {ts} s) is longer than the learning layer's \
         memory of {max} steps; allowed: 1/(effort.rate·sim.ts) ≤ {max}"
    )]
    PeriodTooLong { period: u64, max: u64, rate_per_min: f64, ts: f64 },
    /// The nominal loop could not be formed.
    #[error("hinf-2dof-learn: the nominal closed loop for the convergence check: {0}")]
    Loop(String),
}

/// The half kernel q_0 … q_M of the Gaussian Q-filter of standard deviation
/// `sigma` (s) at step `ts` (s): q_m ∝ exp(−(m·ts)²/(2σ²)), M = ⌈3σ/ts⌉,
/// q_0 + 2 Σ_{m≥1} q_m = 1. σ = 0 gives [1] (Q = 1).
pub fn q_kernel(sigma: f64, ts: f64) -> Vec<f64> {
    if !(sigma > 0.0) {
        return vec![1.0];
    }
    let m = (3.0 * sigma / ts).ceil() as usize;
    let mut q: Vec<f64> = (0..=m).map(|i| (-(i as f64 * ts).powi(2) / (2.0 * sigma * sigma)).exp()).collect();
    let sum = q[0] + 2.0 * q[1..].iter().sum::<f64>();
    q.iter_mut().for_each(|x| *x /= sum);
    q
}

/// Q(e^{iθ}) = q_0 + 2 Σ q_m cos(mθ) of the half kernel `q` (real: zero phase).
pub fn q_response(q: &[f64], theta: f64) -> f64 {
    q[0] + 2.0 * q.iter().enumerate().skip(1).map(|(m, x)| x * (m as f64 * theta).cos()).sum::<f64>()
}

/// The nominal closed-loop process sensitivity from a duty added to the
/// controller's output to the (h, flow) measurements: the nominal plant
/// `plant` sampled by ZOH at the controller's step, `delay` steps of
/// actuator delay, negative feedback of the measurements through `k`.
pub fn process_sensitivity(plant: &PlantParams, k: &DiscreteController, delay: usize) -> Result<DiscreteStateSpace, LearningError> {
    let ts = k.ts;
    let (a, b, c, d) = k.matrices();
    let n = k.order();
    let kd = DiscreteStateSpace {
        a: nalgebra::DMatrix::from_fn(n, n, |i, j| a[i][j]),
        b: nalgebra::DMatrix::from_fn(n, 2, |i, j| b[i][j]),
        c: nalgebra::DMatrix::from_fn(1, n, |_, j| c[j]),
        d: nalgebra::DMatrix::from_fn(1, 2, |_, j| d[j]),
        ts,
    };
    let err = |e: crate::control::lti::LtiError| LearningError::Loop(e.to_string());
    let gd = plant_ss(plant).c2d_zoh(ts).map_err(err)?;
    let path = DiscreteStateSpace::delay(1, delay, ts).series(&gd).map_err(err)?;
    path.feedback(&kd, true).map_err(err)
}

/// The result of [`check`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    /// ρ = max |Q(1 − γ z^n P)| over the band of the module doc.
    pub rho: f64,
    /// Where the maximum is, Hz.
    pub at_hz: f64,
}

/// The [`CHECK_POINTS`] log-spaced frequencies θ = ω·Ts (rad per step) of
/// the convergence band of the module doc, from 2π/[`MAX_PERIOD_STEPS`] to π
/// (both ends included).
pub fn check_grid() -> impl Iterator<Item = f64> {
    let lo = (2.0 * std::f64::consts::PI / MAX_PERIOD_STEPS as f64).ln();
    let hi = std::f64::consts::PI.ln();
    (0..CHECK_POINTS).map(move |j| (lo + (hi - lo) * j as f64 / (CHECK_POINTS - 1) as f64).exp())
}

/// The convergence condition of the module doc for the settings `control`
/// (γ, n, σ, L = `ff_lead`) on the nominal `plant` with the sampled H∞
/// controller `k`: ρ and where it peaks; an error naming the keys if ρ ≥ 1.
pub fn check(plant: &PlantParams, control: &ControlParams, k: &DiscreteController) -> Result<Convergence, LearningError> {
    let ts = k.ts;
    let p = process_sensitivity(plant, k, control.ff_lead as usize)?;
    let q = q_kernel(control.learn_q_sigma, ts);
    let (gain, n) = (control.learn_gain, control.learn_lead as f64);
    let mut worst = Convergence { rho: 0.0, at_hz: 0.0 };
    for theta in check_grid() {
        let pz = p.freq_resp(theta / ts).map_err(|e| LearningError::Loop(e.to_string()))?[(1, 0)];
        let r = q_response(&q, theta).abs() * (C64::new(1.0, 0.0) - C64::from_polar(gain, theta * n) * pz).norm();
        if !(r <= worst.rho) {
            worst = Convergence { rho: r, at_hz: theta / (2.0 * std::f64::consts::PI * ts) };
        }
    }
    if !(worst.rho < 1.0) {
        return Err(LearningError::Diverges {
            gain_pct_per_lps: units::PERCENT_PER_LPS.from_si(gain),
            lead: control.learn_lead,
            sigma_s: control.learn_q_sigma,
            ff_lead: control.ff_lead,
            rho: worst.rho,
            hz: worst.at_hz,
        });
    }
    Ok(worst)
}

/// The breath-phase index of a step: (phase i, period N) of the reference,
/// or None when the reference has no period to learn over.
pub type Phase = Option<(u64, u64)>;

/// The learning layer of the module doc: its parameters, the learned duty
/// of the current trial and the error being recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BreathLearning {
    /// γ, duty per m³/s.
    gain: f64,
    /// n, steps.
    lead: usize,
    /// Half kernel of Q.
    q: Vec<f64>,
    /// σ of Q, s (for the error message of a breath too short for it).
    sigma: f64,
    ts: f64,
    /// |u| ≤ u_max (duty).
    limit: f64,
    /// Period the buffers hold (0: none yet, or refused).
    n: usize,
    /// u_j(i), duty: the table played in this trial.
    u: Vec<f64>,
    /// u_{j+1}(i) before the mean is removed, filled during the trial.
    u_next: Vec<f64>,
    /// w(i) = u_j(i) + γ e_j(i + n), filled during the trial.
    w: Vec<f64>,
    /// e_j(0 … n−1), m³/s: the error the last n entries of w wrap to.
    e_head: Vec<f64>,
    /// Every error of the trial finite.
    #[serde(default)]
    finite: bool,
    /// Phase expected next (None: waiting for a breath start).
    next: Option<usize>,
    /// Samples of the current trial recorded in phase order.
    filled: usize,
    /// No set-point step in the current trial.
    clean: bool,
    /// Trials learned from, and patterns forgotten, so far.
    pub learned: u64,
    pub forgotten: u64,
    /// The refusal of the current period, if any (the layer then idles).
    #[serde(default)]
    pub refused: Option<String>,
    /// The period refused (not retried every step).
    #[serde(default)]
    refused_period: Option<u64>,
    /// The convergence check's result.
    pub convergence: Convergence,
}

impl BreathLearning {
    /// The layer for `control` at step `ts` (s), duty limit `limit`, with the
    /// convergence `convergence` already checked ([`check`]).
    pub fn new(control: &ControlParams, ts: f64, limit: f64, convergence: Convergence) -> Self {
        Self {
            gain: control.learn_gain,
            lead: control.learn_lead as usize,
            q: q_kernel(control.learn_q_sigma, ts),
            sigma: control.learn_q_sigma,
            ts,
            limit,
            n: 0,
            u: Vec::new(),
            u_next: Vec::new(),
            w: Vec::new(),
            e_head: Vec::new(),
            finite: true,
            next: None,
            filled: 0,
            clean: true,
            learned: 0,
            forgotten: 0,
            refused: None,
            refused_period: None,
            convergence,
        }
    }

    /// Whether the period `n` can be learned: memory and filter width.
    pub fn admissible(&self, n: u64) -> Result<(), LearningError> {
        let rate_per_min = 60.0 / (n as f64 * self.ts);
        if n > MAX_PERIOD_STEPS {
            return Err(LearningError::PeriodTooLong { period: n, max: MAX_PERIOD_STEPS, rate_per_min, ts: self.ts });
        }
        let taps = 2 * (self.q.len() - 1) + 1;
        if 2 * taps + self.lead > n as usize {
            return Err(LearningError::FilterTooWide { sigma_s: self.sigma, taps, period: n, rate_per_min });
        }
        Ok(())
    }

    /// The learned duty of the phase `ph` (0 without a period, or before the
    /// first trial learned).
    #[inline]
    pub fn duty(&self, ph: Phase) -> f64 {
        match ph {
            Some((i, n)) if n as usize == self.n && (i as usize) < self.n => self.u[i as usize],
            _ => 0.0,
        }
    }

    /// The learned duty of the current trial, duty per phase (empty before
    /// the first period is seen).
    pub fn learned_duty(&self) -> &[f64] {
        &self.u
    }

    /// Forget the learned duty: zero, learning from the next breath start.
    pub fn forget(&mut self) {
        self.u.iter_mut().for_each(|x| *x = 0.0);
        self.next = None;
        self.filled = 0;
        self.forgotten += 1;
    }

    /// The current trial is not learned from (a set-point step in it).
    pub fn disturb(&mut self) {
        self.clean = false;
    }

    /// Record the flow error `e` (m³/s) of the step with phase `ph` and do
    /// this step's share of the next trial's table: w(i − n) and, once its
    /// window is complete, u_{j+1}(i − n − M) (2M + 1 multiply-adds per step);
    /// after a complete, undisturbed trial the few entries whose window wraps,
    /// the mean, and the swap (module doc; no allocation). A new period
    /// forgets (and resizes the buffers: the only allocation, when the period
    /// grows).
    #[inline]
    pub fn record(&mut self, ph: Phase, e: f64) {
        let Some((i, n)) = ph else {
            self.next = None;
            return;
        };
        if n as usize != self.n && self.refused_period != Some(n) {
            self.set_period(n);
        }
        if self.n == 0 {
            return;
        }
        let i = i as usize;
        if i == 0 {
            self.filled = 0;
            self.clean = true;
            self.finite = true;
            self.next = Some(0);
        }
        if self.next != Some(i) {
            self.next = None;
            return;
        }
        self.finite &= e.is_finite();
        self.filled += 1;
        let (lead, m) = (self.lead, self.q.len() - 1);
        if i < lead {
            self.e_head[i] = e;
        } else {
            let k = i - lead;
            self.w[k] = self.u[k] + self.gain * e;
            // the window of k − M is complete and does not wrap
            if k >= 2 * m {
                self.filter_interior(k - m);
            }
        }
        if i + 1 == self.n {
            if self.filled == self.n && self.clean && self.finite {
                self.finish();
            }
            self.next = Some(0);
        } else {
            self.next = Some(i + 1);
        }
    }

    /// [`BreathLearning::filter_at`] for M ≤ i < N − M (no index wraps):
    /// the same operations in the same order, without the modulo.
    #[inline]
    fn filter_interior(&mut self, i: usize) {
        let m = self.q.len() - 1;
        let win = &self.w[i - m..=i + m];
        let mut acc = self.q[0] * win[m];
        // k = 1 … M: (w(i+k), w(i−k), q_k)
        for ((a, b), qk) in win[m + 1..].iter().zip(win[..m].iter().rev()).zip(&self.q[1..]) {
            acc += qk * (a + b);
        }
        self.u_next[i] = acc;
    }

    /// u_next(i) = q_0 w(i) + Σ_k q_k (w(i+k) + w(i−k)), indices mod N.
    #[inline]
    fn filter_at(&mut self, i: usize) {
        let n = self.n;
        let w = &self.w;
        let mut acc = self.q[0] * w[i];
        for (k, qk) in self.q.iter().enumerate().skip(1) {
            // k < N/2 ([`BreathLearning::admissible`])
            acc += qk * (w[(i + k) % n] + w[(i + n - k) % n]);
        }
        self.u_next[i] = acc;
    }

    #[cold]
    fn set_period(&mut self, n: u64) {
        // the first period seen is no change of pattern
        let first = self.n == 0 && self.refused.is_none() && self.learned == 0;
        self.forget();
        if first {
            self.forgotten -= 1;
        }
        match self.admissible(n) {
            Ok(()) => {
                self.n = n as usize;
                for b in [&mut self.u, &mut self.u_next, &mut self.w] {
                    b.clear();
                    b.resize(self.n, 0.0);
                }
                self.e_head.clear();
                self.e_head.resize(self.lead, 0.0);
                self.refused = None;
                self.refused_period = None;
            }
            Err(err) => {
                self.n = 0;
                self.u = Vec::new();
                self.u_next = Vec::new();
                self.w = Vec::new();
                self.e_head = Vec::new();
                self.refused = Some(err.to_string());
                self.refused_period = Some(n);
            }
        }
    }

    /// The end of a complete, undisturbed trial: the last n entries of w
    /// (their error is the trial's first n, the breath repeating), the
    /// entries of u_next whose window wraps (M at the start, M + n at the
    /// end), the breath mean removed, the limit, and u_{j+1} becomes the
    /// table. (2M + n)(2M + 1) + 2N operations, once per breath.
    #[cold]
    fn finish(&mut self) {
        let (n, lead, m) = (self.n, self.lead, self.q.len() - 1);
        for (k, e) in (n - lead..n).zip(0..lead) {
            self.w[k] = self.u[k] + self.gain * self.e_head[e];
        }
        for i in (0..m).chain(n - m - lead..n) {
            self.filter_at(i);
        }
        let sum: f64 = self.u_next.iter().fold(0.0, |s, x| s + x);
        let mean = sum / n as f64;
        let lim = self.limit;
        for u in &mut self.u_next {
            *u = (*u - mean).max(-lim).min(lim);
        }
        std::mem::swap(&mut self.u, &mut self.u_next);
        self.learned += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel sums to one; its response at θ = 0 is 1 and at the −3 dB
    /// frequency √(ln 2)/σ (rad/s) of the continuous Gaussian ≈ 1/√2.
    #[test]
    fn q_kernel_is_a_unit_gain_gaussian() {
        let (sigma, ts) = (5e-3, 1e-3);
        let q = q_kernel(sigma, ts);
        assert_eq!(q.len(), 16);
        assert!((q_response(&q, 0.0) - 1.0).abs() < 1e-15);
        let wc = (2f64.ln()).sqrt() / sigma; // rad/s
        let g = q_response(&q, wc * ts);
        // sampled at σ/Ts = 5 and cut at 3σ (0.27 % of the mass): within 5e-3
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 5e-3, "{g}");
        assert_eq!(q_kernel(0.0, ts), vec![1.0]);
    }

    /// P(e^{iθ}) of [`process_sensitivity`] against the scalar closed form
    /// `P = z^{−L} G_f / (1 + z^{−L} (K_h G_h + K_f G_f))` built from the
    /// plate's own exact discretization ([`crate::discretize::MsdZoh`]:
    /// `G = c (zI − Φ)⁻¹ Γ K_F`) and the controller's matrices (K(z) =
    /// c (zI − A)⁻¹ B + D), at a few frequencies.
    #[test]
    fn process_sensitivity_is_the_scalar_closed_form() {
        use crate::closed_loop::{build_controller, AnyController};
        let p = crate::params::Params::default();
        let AnyController::Hinf(k) = build_controller(&p).unwrap() else { panic!("hinf") };
        let ts = k.ts;
        let pl = &p.plant;
        let zoh = crate::discretize::MsdZoh::new(pl.mass, pl.damping, pl.stiffness, ts);
        let (ka, kb, kc, kd) = k.matrices();
        let one = C64::new(1.0, 0.0);
        for delay in [0usize, 1, 3] {
            let ps = process_sensitivity(pl, &k, delay).unwrap();
            for hz in [0.3, 2.0, 15.0, 120.0] {
                let th = 2.0 * std::f64::consts::PI * hz * ts;
                let z = C64::from_polar(1.0, th);
                // (zI − Φ)⁻¹ Γ for the 2×2 plate, by the adjugate
                let (a, b, c, d) = (z - zoh.phi[0][0], -zoh.phi[0][1], -zoh.phi[1][0], z - zoh.phi[1][1]);
                let det = a * d - b * c;
                let x = [(d * zoh.gamma[0] - b * zoh.gamma[1]) / det, (-c * zoh.gamma[0] + a * zoh.gamma[1]) / det];
                let f = pl.force_per_duty();
                let (gh, gf) = (x[0] * f, x[1] * f * pl.area);
                // K(z) by Gaussian elimination on (zI − A) X = B
                let n = k.order();
                let mut m: Vec<Vec<C64>> = (0..n)
                    .map(|i| {
                        let mut row: Vec<C64> = (0..n).map(|j| C64::new(-ka[i][j], 0.0)).collect();
                        row[i] += z;
                        row.push(C64::new(kb[i][0], 0.0));
                        row.push(C64::new(kb[i][1], 0.0));
                        row
                    })
                    .collect();
                for col in 0..n {
                    let piv = (col..n).max_by(|&r, &s| m[r][col].norm().total_cmp(&m[s][col].norm())).unwrap();
                    m.swap(col, piv);
                    for r in 0..n {
                        if r != col {
                            let fct = m[r][col] / m[col][col];
                            for c2 in col..n + 2 {
                                let v = m[col][c2];
                                m[r][c2] -= fct * v;
                            }
                        }
                    }
                }
                let kz = |ch: usize| (0..n).map(|i| kc[i] * m[i][n + ch] / m[i][i]).sum::<C64>() + kd[ch];
                let zl = C64::from_polar(1.0, -th * delay as f64);
                let want = zl * gf / (one + zl * (kz(0) * gh + kz(1) * gf));
                let got = ps.freq_resp(2.0 * std::f64::consts::PI * hz).unwrap()[(1, 0)];
                assert!((got - want).norm() <= 1e-9 * want.norm(), "delay {delay}, {hz} Hz: {got} vs {want}");
            }
        }
    }

    /// The tap-by-tap Q of the update against the plain circular
    /// convolution Σ_m q_|m| w((i+m) mod N), sample by sample, bit for bit
    /// (the same additions in the same order), on a 50-sample breath with a
    /// 7-tap kernel and a lead of 3.
    #[test]
    fn update_matches_the_plain_circular_convolution() {
        let c = ControlParams { learn_gain: 3.0, learn_lead: 3, learn_q_sigma: 2.0, ..ControlParams::default() };
        let mut l = BreathLearning::new(&c, 1.0, 1e9, Convergence { rho: 0.5, at_hz: 0.0 });
        let n = 50usize;
        let e: Vec<f64> = (0..n).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.1 + (i as f64 * 0.3).sin()).collect();
        for (i, x) in e.iter().enumerate() {
            l.record(Some((i as u64, n as u64)), *x);
        }
        let q = q_kernel(2.0, 1.0);
        assert_eq!(q.len(), 7);
        let w: Vec<f64> = (0..n).map(|i| 0.0 + 3.0 * e[(i + 3) % n]).collect();
        let mut want: Vec<f64> = (0..n)
            .map(|i| {
                let mut acc = q[0] * w[i];
                for (k, qk) in q.iter().enumerate().skip(1) {
                    acc += qk * (w[(i + k) % n] + w[(i + n - k) % n]);
                }
                acc
            })
            .collect();
        let mut sum = 0.0;
        for x in &want {
            sum += x;
        }
        let mean = sum / n as f64;
        want.iter_mut().for_each(|x| *x -= mean);
        assert_eq!(l.learned_duty(), &want[..]);
    }

    /// The batch update by hand on a 8-sample period with Q = 1: w = u + γ e
    /// shifted by the lead, mean removed.
    #[test]
    fn update_is_the_ilc_law_by_hand() {
        let c = ControlParams { learn_gain: 2.0, learn_lead: 1, learn_q_sigma: 0.0, ..ControlParams::default() };
        let mut l = BreathLearning::new(&c, 1.0, 1e9, Convergence { rho: 0.5, at_hz: 0.0 });
        let e = [1.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0];
        for (i, x) in e.iter().enumerate() {
            l.record(Some((i as u64, 8)), *x);
        }
        // w(i) = 2·e(i+1): [0, 0, 6, 0, 0, 0, 8, 2], mean 2
        let want = [-2.0, -2.0, 4.0, -2.0, -2.0, -2.0, 6.0, 0.0];
        assert_eq!(l.learned_duty(), &want);
        assert_eq!(l.learned, 1);
        assert_eq!(l.duty(Some((2, 8))), 4.0);
        assert_eq!(l.duty(Some((2, 9))), 0.0, "another period plays nothing");
        // an out-of-order phase drops the trial
        for i in [0u64, 1, 3, 4, 5, 6, 7] {
            l.record(Some((i, 8)), 1.0);
        }
        assert_eq!(l.learned, 1);
        // a disturbed trial is not learned from
        for i in 0..8u64 {
            if i == 4 {
                l.disturb();
            }
            l.record(Some((i, 8)), 1.0);
        }
        assert_eq!(l.learned, 1);
        assert_eq!(l.learned_duty(), &want);
        // a new period forgets
        l.record(Some((0, 10)), 1.0);
        assert!(l.learned_duty().iter().all(|x| *x == 0.0) && l.learned_duty().len() == 10);
        assert_eq!(l.forgotten, 1);
        // a period beyond the memory idles, refused once (not every step)
        let big = MAX_PERIOD_STEPS + 1;
        for i in 0..5 {
            l.record(Some((i, big)), 1.0);
        }
        assert_eq!(l.forgotten, 2);
        assert!(l.refused.as_deref().is_some_and(|r| r.contains("effort.rate")), "{:?}", l.refused);
        assert_eq!(l.duty(Some((0, big))), 0.0);
        // and a period it can hold learns again
        l.record(Some((0, 8)), 1.0);
        assert!(l.refused.is_none() && l.learned_duty().len() == 8);
    }

    /// The filter-width rule of `admissible` from its documented numbers:
    /// σ = 10 ms at 1 ms gives M = ⌈3σ/ts⌉ = 30, 2M + 1 = 61 taps, so a
    /// breath needs ≥ 2·61 + n steps; one step less is refused with the
    /// taps named, and the lead counts.
    #[test]
    fn admissible_needs_twice_the_filter_width_plus_the_lead() {
        let c = ControlParams { learn_q_sigma: 0.01, learn_lead: 0, ..ControlParams::default() };
        let l = BreathLearning::new(&c, 1e-3, 1.0, Convergence { rho: 0.5, at_hz: 0.0 });
        assert!(l.admissible(122).is_ok());
        match l.admissible(121) {
            Err(LearningError::FilterTooWide { taps, period, rate_per_min, .. }) => {
                assert_eq!((taps, period), (61, 121));
                assert!((rate_per_min - 60.0 / 0.121).abs() < 1e-9, "the breath rate the message names: {rate_per_min}");
            }
            other => panic!("{other:?}"),
        }
        let c = ControlParams { learn_lead: 5, ..c };
        let l = BreathLearning::new(&c, 1e-3, 1.0, Convergence { rho: 0.5, at_hz: 0.0 });
        assert!(l.admissible(127).is_ok() && l.admissible(126).is_err());
        assert!(matches!(l.admissible(MAX_PERIOD_STEPS + 1), Err(LearningError::PeriodTooLong { .. })));
        assert!(l.admissible(MAX_PERIOD_STEPS).is_ok());
    }

    /// The check's grid spans the documented band: from the lowest
    /// harmonic of the longest learnable breath, 2π/N_max, to the Nyquist
    /// frequency π (the high end is where a delay-dominated loop's
    /// |1 − γ z^n P| peaks), log-spaced: a constant ratio between points.
    #[test]
    fn check_grid_spans_the_band_to_nyquist() {
        let g: Vec<f64> = check_grid().collect();
        let pi = std::f64::consts::PI;
        assert_eq!(g.len(), CHECK_POINTS);
        assert!((g[0] - 2.0 * pi / MAX_PERIOD_STEPS as f64).abs() < 1e-15 * pi);
        assert!((g[CHECK_POINTS - 1] - pi).abs() < 1e-12, "{}", g[CHECK_POINTS - 1]);
        let r = g[1] / g[0];
        assert!(g.windows(2).all(|w| (w[1] / w[0] - r).abs() < 1e-9 * r));
    }
}
