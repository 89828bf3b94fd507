//! The one-compartment lung with spontaneous breathing, (14)–(17).
//!
//! `p_aw = R·V̇ + V/C + p_mus`: airway pressure `p_aw` (Pa), resistance `R`
//! (Pa·s/m³), compliance `C` (m³/Pa), lung volume `V` above the relaxed
//! volume (m³), flow `V̇` (m³/s, positive into the lung) and muscle pressure
//! `p_mus` (Pa, negative while the muscles pull air in).
//!
//! The muscle pressure (15)–(17) repeats with period `1/f_mus`:
//! - `0 < t ≤ T_i`: `p_mus = −p̂ (1 − e^{−5t/T_i})`
//! - `T_i < t ≤ T_i + T_e`: `p_mus = −p̂ e^{−4(t−T_i)/T_e}`
//! - otherwise 0.
//!
//! As a reference for a sampled actuator the lung reports, at step `k`, the
//! **mean flow over the coming step**, `(V(t_{k+1}) − V(t_k))/Ts`, with
//! `p_aw(t_k)` held over the step: a plate that delivers this mean flow in
//! every step reproduces the lung's volume exactly, and sums of flow·Ts are
//! volumes without quadrature error.
//!
//! The lung is linear, so a step is integrated exactly. With τ = RC and
//! `p_aw` held over the step `h`:
//! `V(t_k + h) = φ V(t_k) + (1 − φ) C p_aw − M_j`, `φ = e^{−h/τ}`,
//! `M_j = (1/R) ∫₀ʰ e^{−(h−s)/τ} p_mus(t_j + s) ds`,
//! where `M_j` depends only on the breath phase j and is tabulated once per
//! parameter change (5-point Gauss–Legendre on each piece between the jumps
//! of (15)–(17) at `T_i` and `T_i + T_e`, which are split off exactly, so a
//! jump inside a step costs no accuracy). A step is then two multiplications.
//!
//! The breath phase lives on the integer step grid: the period is
//! `N = round(1/(f_mus·Ts))` steps and the phase of step `k` is `k mod N`,
//! so results are exactly reproducible however long a run is. (With a
//! period that is not a multiple of Ts the breath is N·Ts long, within Ts/2
//! of the set period.) A step evaluates no exponential.

use serde::{Deserialize, Serialize};

use crate::params::{EffortParams, LungParams};

/// A parameter outside its allowed range, with the key and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value} {unit} is out of range: {allowed}")]
pub struct ParamError {
    pub name: &'static str,
    pub value: f64,
    pub unit: &'static str,
    pub allowed: String,
}

/// Check that the lung mechanics are physical: R > 0, C > 0, both finite.
pub fn validate_lung(p: &LungParams) -> Result<(), ParamError> {
    if !(p.resistance > 0.0 && p.resistance.is_finite()) {
        return Err(ParamError {
            name: "lung.resistance",
            value: crate::units::HPA_S_PER_L.from_si(p.resistance),
            unit: "hPa.s/L",
            allowed: "R > 0".into(),
        });
    }
    if !(p.compliance > 0.0 && p.compliance.is_finite()) {
        return Err(ParamError {
            name: "lung.compliance",
            value: crate::units::L_PER_HPA.from_si(p.compliance),
            unit: "L/hPa",
            allowed: "C > 0".into(),
        });
    }
    Ok(())
}

/// Check the effort timing: f_mus > 0, T_i > 0, T_e > 0, T_i + T_e ≤ 1/f_mus
/// (to 1e-12 relative: `T_i + T_e ≤ (1/f_mus)·(1 + 1e-12)`, so a sum that
/// equals the period up to the rounding of 1/f passes), and at least two
/// steps per breath at step `ts`.
pub fn validate_effort(e: &EffortParams, ts: f64) -> Result<(), ParamError> {
    let err = |name, value: f64, unit, allowed: String| Err(ParamError { name, value, unit, allowed });
    if !(e.amplitude.is_finite() && e.amplitude >= 0.0) {
        return err("effort.amplitude", crate::units::to_hpa(e.amplitude), "hPa", "p̂_mus ≥ 0".into());
    }
    if !(e.rate > 0.0 && e.rate.is_finite()) {
        return err("effort.rate", e.rate * 60.0, "1/min", "f_mus > 0".into());
    }
    let period = 1.0 / e.rate;
    if !(e.t_insp > 0.0 && e.t_insp.is_finite()) {
        return err("effort.t_insp", e.t_insp, "s", "T_i > 0".into());
    }
    if !(e.t_exp > 0.0 && e.t_exp.is_finite()) {
        return err("effort.t_exp", e.t_exp, "s", "T_e > 0".into());
    }
    if e.t_insp + e.t_exp > period * (1.0 + 1e-12) {
        return err(
            "effort.t_insp + effort.t_exp",
            e.t_insp + e.t_exp,
            "s",
            format!("T_i + T_e ≤ 1/f_mus = {} s (effort.rate = {} /min)", crate::units::fmt_edge(period), crate::units::fmt_edge(e.rate * 60.0)),
        );
    }
    if period < 2.0 * ts {
        return err("effort.rate", e.rate * 60.0, "1/min", format!("a breath must last at least two steps of {ts} s"));
    }
    Ok(())
}

/// Muscle pressure (15)–(17) at time `t` (s) since the start of the breath, Pa.
/// The intervals are closed on the right as in the paper (left-continuous).
pub fn p_mus(e: &EffortParams, t: f64) -> f64 {
    if !e.enabled {
        return 0.0;
    }
    let (ti, te) = (e.t_insp, e.t_exp);
    if t > 0.0 && t <= ti {
        -e.amplitude * (1.0 - (-5.0 * t / ti).exp())
    } else if t > ti && t <= ti + te {
        -e.amplitude * (-4.0 * (t - ti) / te).exp()
    } else {
        0.0
    }
}

/// Steps per breath on the grid of step `ts`: N = round(1/(f_mus·Ts)), ≥ 2.
pub fn period_steps(e: &EffortParams, ts: f64) -> u64 {
    ((1.0 / (e.rate * ts)).round() as u64).max(2)
}

/// 5-point Gauss–Legendre nodes and weights on [−1, 1].
const GL5: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// `(1/R) ∫₀ʰ e^{−(h−s)/τ} p_mus(t0 + s) ds`, split at the jumps of p_mus.
fn muscle_term(e: &EffortParams, lung: &LungParams, t0: f64, h: f64) -> f64 {
    let tau = lung.resistance * lung.compliance;
    let mut cuts = vec![0.0];
    for b in [e.t_insp, e.t_insp + e.t_exp] {
        if b > t0 && b < t0 + h {
            cuts.push(b - t0);
        }
    }
    cuts.push(h);
    let mut sum = 0.0;
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        for (x, wt) in GL5 {
            let s = mid + half * x;
            sum += wt * half * (-(h - s) / tau).exp() * p_mus(e, t0 + s);
        }
    }
    sum / lung.resistance
}

/// One breath tabulated for the exact step of every phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MuscleProfile {
    /// Steps per breath N.
    period_steps: u64,
    /// Per phase j: [p_mus(t_j) (the paper's value, reported), M_j (m³, see
    /// the module doc)].
    table: Vec<[f64; 2]>,
    /// The phase whose step first carries the effort after a step without
    /// (M_j ≠ 0, M_{j−1} = 0: the reference leaves rest there), and the
    /// direction of the flow it drives (+1 into the lung); `u64::MAX`: none.
    #[serde(default = "no_onset")]
    onset: (u64, f64),
}

fn no_onset() -> (u64, f64) {
    (u64::MAX, 0.0)
}

impl MuscleProfile {
    /// Tabulate for step `ts` (s). Validate `e` and `lung` first.
    pub fn new(e: &EffortParams, lung: &LungParams, ts: f64) -> Self {
        let n = period_steps(e, ts);
        let table = (0..n)
            .map(|j| {
                let t = j as f64 * ts;
                [p_mus(e, t), muscle_term(e, lung, t, ts)]
            })
            .collect::<Vec<[f64; 2]>>();
        let onset = (0..n as usize)
            .find(|&j| table[j][1] != 0.0 && table[(j + n as usize - 1) % n as usize][1] == 0.0)
            .map_or(no_onset(), |j| (j as u64, -table[j][1].signum()));
        Self { period_steps: n, table, onset }
    }
    /// The onset phase and its flow direction (see the field), `u64::MAX`: none.
    #[inline]
    pub fn onset(&self) -> (u64, f64) {
        self.onset
    }
    /// Steps per breath.
    pub fn period_steps(&self) -> u64 {
        self.period_steps
    }
    /// The tabulated values of step `k`.
    #[inline]
    pub fn at(&self, k: u64) -> [f64; 2] {
        self.at_phase(k % self.period_steps)
    }
    /// The same for the phase `j = k mod N` already reduced.
    #[inline]
    pub fn at_phase(&self, j: u64) -> [f64; 2] {
        self.table.get(j as usize).copied().unwrap_or([0.0; 2])
    }
}

/// The lung model as a reference generator: given the measured airway
/// pressure at each step, it produces the flow the simulated patient draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lung {
    params: LungParams,
    effort: EffortParams,
    profile: MuscleProfile,
    ts: f64,
    /// Lung volume above the relaxed volume of the run's start, m³.
    volume: f64,
    /// Volume origin of the recoil, m³: P_el = (V − v0)/C. 0 at the start;
    /// moved by a compliance change so that P_el stays continuous.
    #[serde(default)]
    v0: f64,
    /// Effort phase of the previous step (0 rest, 1 insp, 2 exp), onsets so
    /// far and the step of the last one (the events of the patient library).
    #[serde(default)]
    prev_phase: u8,
    #[serde(default)]
    onsets: u64,
    #[serde(default)]
    last_onset: Option<u64>,
    /// Step counter (time = k·Ts).
    k: u64,
    /// Phase of the current step within the breath, `k mod N`.
    phase: u64,
    /// φ − 1 and (1 − φ)·C of the exact step (module doc), cached.
    phi_m1: f64,
    beta: f64,
}

/// One evaluation of the lung (or of any reference) at a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LungOutput {
    /// Flow into the lung, m³/s (mean over the coming step).
    pub flow: f64,
    /// Muscle pressure, Pa.
    pub p_mus: f64,
    /// Lung volume above relaxed, m³ (sum of the compartments).
    pub volume: f64,
    /// Per compartment (index 1 is 0 with one compartment): volume (m³),
    /// flow (m³/s, step mean) and alveolar pressure P_el,i + p_mus (Pa).
    pub volume_c: [f64; 2],
    pub flow_c: [f64; 2],
    pub p_alv: [f64; 2],
    /// Effort phase: 0 rest, 1 inspiratory, 2 expiratory.
    pub phase: u8,
    /// Effort onsets so far, this step's included (increments at the exact
    /// step of each onset), and the time since the last one, s.
    pub onset_count: u64,
    pub time_since_onset: f64,
}

/// φ − 1 and (1 − φ)·C for step `ts`; `exp_m1` keeps φ − 1 accurate for τ ≫ Ts.
fn step_constants(lung: &LungParams, ts: f64) -> (f64, f64) {
    let phi_m1 = (-ts / (lung.resistance * lung.compliance)).exp_m1();
    (phi_m1, -phi_m1 * lung.compliance)
}

impl Lung {
    /// A lung at rest for airway pressure `p_aw0` (V = C·p_aw0, so the first
    /// reference flow is zero rather than a start-up transient).
    pub fn new(params: LungParams, effort: EffortParams, ts: f64, p_aw0: f64) -> Result<Self, ParamError> {
        validate_lung(&params)?;
        validate_effort(&effort, ts)?;
        let profile = MuscleProfile::new(&effort, &params, ts);
        let volume = params.compliance * (p_aw0 - profile.at(0)[0]);
        let (phi_m1, beta) = step_constants(&params, ts);
        Ok(Self { params, effort, profile, ts, volume, v0: 0.0, prev_phase: 0, onsets: 0, last_onset: None, k: 0, phase: 0, phi_m1, beta })
    }

    /// Change R and C mid-run (volume and recoil kept; re-tabulates).
    pub fn set_mechanics(&mut self, params: LungParams) -> Result<(), ParamError> {
        self.retune(params, self.effort)
    }
    /// Change the effort mid-run (re-tabulates; the step counter is kept).
    pub fn set_effort(&mut self, effort: EffortParams) -> Result<(), ParamError> {
        self.retune(self.params, effort)
    }
    /// Change mechanics and effort together mid-run, tabulating once. The
    /// volume and the elastic recoil P_el = (V − v0)/C are kept continuous
    /// (the volume origin v0 moves with a compliance change), so the flow
    /// does not jump: a compliance step is a change of the P–V curve's
    /// slope through the current operating point (docs/patients.md §7).
    pub fn retune(&mut self, params: LungParams, effort: EffortParams) -> Result<(), ParamError> {
        validate_lung(&params)?;
        validate_effort(&effort, self.ts)?;
        if params == self.params && effort == self.effort {
            return Ok(());
        }
        if params.compliance != self.params.compliance {
            let p_el = (self.volume - self.v0) / self.params.compliance;
            self.v0 = self.volume - params.compliance * p_el;
        }
        self.params = params;
        self.effort = effort;
        (self.phi_m1, self.beta) = step_constants(&params, self.ts);
        self.profile = MuscleProfile::new(&effort, &params, self.ts);
        self.phase = self.k % self.profile.period_steps();
        Ok(())
    }
    pub fn mechanics(&self) -> &LungParams {
        &self.params
    }
    pub fn effort(&self) -> &EffortParams {
        &self.effort
    }
    /// Steps per breath.
    pub fn period_steps(&self) -> u64 {
        self.profile.period_steps()
    }
    /// Breath phase j = k mod N of the current step (the row of the muscle
    /// table the next step uses), 0 … N−1.
    pub fn phase(&self) -> u64 {
        self.phase
    }
    /// Current step index.
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// Exact volume increment over the coming step with `p_aw` (Pa) held,
    /// and the muscle pressure now.
    #[inline]
    fn increment(&self, p_aw: f64) -> (f64, f64) {
        let [now, m] = self.profile.at_phase(self.phase);
        (self.phi_m1 * (self.volume - self.v0) + self.beta * p_aw - m, now)
    }

    /// Effort phase of the current step: 1 on (0, T_i], 2 on (T_i, T_i + T_e]
    /// of the breath (as (15)–(17) are written), else 0.
    #[inline]
    fn effort_phase(&self) -> u8 {
        let t = self.phase as f64 * self.ts;
        let e = &self.effort;
        if !e.enabled || e.amplitude == 0.0 || t <= 0.0 {
            0
        } else if t <= e.t_insp {
            1
        } else if t <= e.t_insp + e.t_exp {
            2
        } else {
            0
        }
    }

    #[inline]
    fn out(&self, dv: f64, p_mus: f64) -> LungOutput {
        let flow = dv / self.ts;
        let phase = self.effort_phase();
        let onset = phase == 1 && self.prev_phase == 0;
        let last = if onset { Some(self.k) } else { self.last_onset };
        LungOutput {
            flow,
            p_mus,
            volume: self.volume,
            volume_c: [self.volume, 0.0],
            flow_c: [flow, 0.0],
            p_alv: [(self.volume - self.v0) / self.params.compliance + p_mus, 0.0],
            phase,
            onset_count: self.onsets + onset as u64,
            time_since_onset: last.map_or(0.0, |k0| (self.k - k0) as f64 * self.ts),
        }
    }

    /// Reference flow (mean over the coming step), muscle pressure, volume
    /// and effort events now, for the airway pressure `p_aw` (Pa). Pure.
    #[inline]
    pub fn output(&self, p_aw: f64) -> LungOutput {
        let (dv, p_mus) = self.increment(p_aw);
        self.out(dv, p_mus)
    }

    /// The reference flows (step means, m³/s) of steps k+`lead` and
    /// k+`lead`+1 with `p_aw` (Pa) held from now on: the lung's exact step
    /// iterated from its state without advancing it (pure; `lead` + 2 steps
    /// of two multiplications each). For the feed-forward's preview
    /// ([`crate::control::feedforward`]).
    #[inline]
    pub fn preview(&self, p_aw: f64, lead: u32) -> (f64, f64) {
        let n = self.profile.period_steps();
        let (mut v, mut j) = (self.volume - self.v0, self.phase);
        let drive = self.beta * p_aw;
        let mut dv = 0.0;
        for _ in 0..=lead {
            dv = self.phi_m1 * v + drive - self.profile.at_phase(j)[1];
            v += dv;
            j = if j + 1 == n { 0 } else { j + 1 };
        }
        let dv1 = self.phi_m1 * v + drive - self.profile.at_phase(j)[1];
        (dv / self.ts, dv1 / self.ts)
    }

    /// The direction (+1 into the lung, −1 out) of the effort whose first
    /// step is `ahead` steps from the current one (the step where the
    /// reference leaves rest, [`MuscleProfile::onset`]), or 0 when that step
    /// is no onset. For the feed-forward's break-away. Pure.
    #[inline]
    pub fn onset_ahead(&self, ahead: u32) -> f64 {
        let (j_on, dir) = self.profile.onset();
        let (n, mut j) = (self.profile.period_steps(), self.phase + ahead as u64);
        if j >= n {
            j %= n;
        }
        if j == j_on {
            dir
        } else {
            0.0
        }
    }

    /// Whether the step `ahead` steps from the current one is the first
    /// after the end of the inspiratory effort (the effort phase leaves 1
    /// there: `t_{j−1} ≤ T_i < t_j` within the breath), where a spontaneous
    /// patient's flow turns from inspiration to expiration. For the
    /// feed-forward's break-away at the reversal (docs/control-2dof.md §3). Pure.
    #[inline]
    pub fn reversal_ahead(&self, ahead: u32) -> bool {
        let e = &self.effort;
        let j = (self.phase + ahead as u64) % self.profile.period_steps();
        e.enabled && e.amplitude != 0.0 && j >= 2 && (j - 1) as f64 * self.ts <= e.t_insp && j as f64 * self.ts > e.t_insp
    }

    /// [`Lung::output`] and then advance one step with the same `p_aw`.
    #[inline]
    pub fn step(&mut self, p_aw: f64) -> LungOutput {
        let (dv, p_mus) = self.increment(p_aw);
        let out = self.out(dv, p_mus);
        if out.onset_count != self.onsets {
            self.onsets = out.onset_count;
            self.last_onset = Some(self.k);
        }
        self.prev_phase = out.phase;
        self.volume += dv;
        self.k += 1;
        self.phase += 1;
        if self.phase == self.profile.period_steps() {
            self.phase = 0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units;

    /// `reversal_ahead` names the first step whose reported effort phase is
    /// no longer inspiratory, from every step of two breaths and leads 0…3,
    /// and nothing with the effort off.
    #[test]
    fn reversal_ahead_is_the_step_where_the_inspiratory_phase_ends() {
        for ts in [1e-3, 7e-4] {
            let mut l = Lung::new(LungParams::default(), EffortParams::default(), ts, 0.0).unwrap();
            let n = l.period_steps() as usize;
            let (mut phases, mut said) = (Vec::new(), Vec::new());
            for _ in 0..2 * n {
                said.push((0..4u32).map(|a| l.reversal_ahead(a)).collect::<Vec<_>>());
                phases.push(l.step(0.0).phase);
            }
            let ends: Vec<usize> = (1..2 * n).filter(|&k| phases[k - 1] == 1 && phases[k] != 1).collect();
            assert_eq!(ends.len(), 2, "ts {ts}");
            for (k, s) in said.iter().enumerate().take(2 * n - 4) {
                for (a, &r) in s.iter().enumerate() {
                    assert_eq!(r, ends.contains(&(k + a)), "ts {ts}: step {k}, {a} ahead");
                }
            }
        }
        let off = Lung::new(LungParams::default(), EffortParams { enabled: false, ..EffortParams::default() }, 1e-3, 0.0).unwrap();
        assert!((0..5000).all(|a| !off.reversal_ahead(a)));
    }

    /// Compliance steps keep the volume and the elastic recoil: across
    /// each of two successive steps (the second from a moved origin v0 ≠ 0)
    /// the alveolar pressure P_el + p_mus = (V − v0)/C + p_mus reported
    /// just before equals the one just after, and the flow of the next step
    /// is the first-order solution of the new lung from that recoil, with no
    /// spike.
    #[test]
    fn successive_compliance_steps_keep_the_recoil_continuous() {
        let p_aw = units::hpa(5.0);
        let effort = EffortParams { enabled: false, ..EffortParams::default() };
        let mut l = Lung::new(LungParams::default(), effort, 1e-3, 0.0).unwrap();
        for _ in 0..30 {
            l.step(p_aw);
        }
        for c in [0.03e-5, 0.02e-5] {
            let before = l.output(p_aw);
            l.set_mechanics(LungParams { compliance: c, ..LungParams::default() }).unwrap();
            let after = l.output(p_aw);
            assert_eq!(before.volume, after.volume);
            assert!((before.p_alv[0] - after.p_alv[0]).abs() <= 1e-9 * before.p_alv[0].abs(), "{} vs {}", before.p_alv[0], after.p_alv[0]);
            // the exact step of dV/dt = (p_aw − P_el)/R over Ts from P_el
            let r = LungParams::default().resistance;
            let tau = r * c;
            let want = c * (p_aw - after.p_alv[0]) * (1.0 - (-1e-3 / tau).exp()) / 1e-3;
            let q = l.step(p_aw).flow;
            assert!((q - want).abs() <= 1e-9 * want.abs().max(1e-9), "flow {q} vs {want}");
            for _ in 0..20 {
                l.step(p_aw);
            }
        }
    }

    #[test]
    fn pressure_step_follows_first_order_solution() {
        let lung = LungParams::default();
        let effort = EffortParams { enabled: false, ..EffortParams::default() };
        let mut l = Lung::new(lung, effort, 1e-3, 0.0).unwrap();
        let dp = units::hpa(10.0);
        let tau = lung.resistance * lung.compliance;
        for k in 1..=200 {
            l.step(dp);
            let t = k as f64 * 1e-3;
            let exact = lung.compliance * dp * (1.0 - (-t / tau).exp());
            let got = l.output(dp).volume;
            assert!(((got - exact) / exact).abs() < 1e-12, "t={t}: {got} vs {exact}");
        }
    }

    #[test]
    fn muscle_pressure_matches_paper_equations() {
        let e = EffortParams::default();
        assert_eq!(p_mus(&e, 0.0), 0.0);
        assert!((p_mus(&e, 1.3) - -1000.0 * (1.0 - (-5.0f64).exp())).abs() < 1e-9);
        assert!((p_mus(&e, 1.3 + 1e-9) - -1000.0).abs() < 1e-3);
        assert!((p_mus(&e, 2.8) - -1000.0 * (-4.0f64).exp()).abs() < 1e-9);
        assert_eq!(p_mus(&e, 3.5), 0.0);
        let lung = LungParams::default();
        let prof = MuscleProfile::new(&e, &lung, 1e-3);
        assert_eq!(prof.period_steps(), 4000);
        assert_eq!(prof.at(4000 + 650)[0], p_mus(&e, 0.65));
        // at T_i the reported value is the paper's (inspiration branch)
        assert_eq!(prof.at(1300)[0], p_mus(&e, 1.3));
        // M_j against a fine midpoint rule (10⁵ points): the step right after
        // T_i is all expiration, the pause is zero
        let fine = |t0: f64| {
            let (h, n) = (1e-3, 100_000);
            let tau = lung.resistance * lung.compliance;
            (0..n).map(|i| {
                let s = (i as f64 + 0.5) * h / n as f64;
                (-(h - s) / tau).exp() * p_mus(&e, t0 + s) * h / n as f64
            }).sum::<f64>() / lung.resistance
        };
        for j in [0u64, 1, 650, 1299, 1300, 2799, 2800, 3500] {
            let m = prof.at(j)[1];
            let r = fine(j as f64 * 1e-3);
            assert!((m - r).abs() <= 1e-9 * r.abs().max(1e-16), "phase {j}: {m} vs {r}");
        }
        // a jump inside a step (T_i = 1.3005 s) is split off exactly
        let e2 = EffortParams { t_insp: 1.3005, ..e };
        let prof2 = MuscleProfile::new(&e2, &lung, 1e-3);
        let fine2 = {
            let (h, n) = (1e-3, 100_000);
            let tau = lung.resistance * lung.compliance;
            (0..n).map(|i| {
                let s = (i as f64 + 0.5) * h / n as f64;
                (-(h - s) / tau).exp() * p_mus(&e2, 1.3 + s) * h / n as f64
            }).sum::<f64>() / lung.resistance
        };
        assert!((prof2.at(1300)[1] - fine2).abs() <= 1e-6 * fine2.abs(), "{} vs {fine2}", prof2.at(1300)[1]);
    }

    /// The onset of `MuscleProfile` (doc of the field and of `onset`): the
    /// first step carrying effort after a step without, with the direction of
    /// the flow it drives, and `u64::MAX` when the reference never leaves
    /// rest. The paper's effort starts at t = 0 after a pause (p_mus = 0 from
    /// 3.5 s to the 4 s period): onset at phase 0, an inspiratory (negative)
    /// p_mus drives flow into the lung, +1. Without effort (amplitude 0) and
    /// with an effort that fills the whole period (T_i + T_e = 1/f_mus, no
    /// step at rest) there is no onset: `u64::MAX`, and `onset_ahead` is 0
    /// at every step of a breath.
    #[test]
    fn an_effort_without_rest_or_without_amplitude_has_no_onset() {
        let lung = LungParams::default();
        let e = EffortParams::default();
        assert_eq!(MuscleProfile::new(&e, &lung, 1e-3).onset(), (0, 1.0));
        let period = 1.0 / e.rate;
        for none in [EffortParams { amplitude: 0.0, ..e }, EffortParams { t_exp: period - e.t_insp, ..e }] {
            validate_effort(&none, 1e-3).unwrap();
            let prof = MuscleProfile::new(&none, &lung, 1e-3);
            if none.amplitude != 0.0 {
                assert!((0..prof.period_steps()).all(|j| prof.at(j)[1] != 0.0), "the effort must fill every step");
            }
            assert_eq!(prof.onset().0, u64::MAX, "{none:?}");
            let mut l = Lung::new(lung, none, 1e-3, 0.0).unwrap();
            for _ in 0..prof.period_steps() {
                assert_eq!(l.onset_ahead(0), 0.0);
                l.step(0.0);
            }
        }
    }

    #[test]
    fn validation_names_parameter_and_range() {
        let bad = LungParams { compliance: -1e-7, ..LungParams::default() };
        let e = validate_lung(&bad).unwrap_err();
        assert_eq!(e.name, "lung.compliance");
        let long = EffortParams { t_insp: 2.0, t_exp: 2.5, ..EffortParams::default() };
        let e = validate_effort(&long, 1e-3).unwrap_err();
        assert!(e.to_string().contains("T_i + T_e"), "{e}");
        assert!(Lung::new(LungParams::default(), long, 1e-3, 0.0).is_err());
    }

    /// Independent reference: the same ODE integrated with explicit Euler at
    /// a 1000× finer step, p_mus evaluated from the closed form.
    fn fine_breath(lung: &LungParams, e: &EffortParams, p_aw: f64) -> (f64, f64) {
        let dt = 1e-6;
        let n = (1.0 / (e.rate * dt)).round() as usize;
        let mut v = lung.compliance * p_aw;
        let (mut vmax, mut vmin, mut pos) = (v, v, 0.0);
        for i in 0..n {
            let t = i as f64 * dt;
            let f = (p_aw - p_mus(e, t) - v / lung.compliance) / lung.resistance;
            if f > 0.0 {
                pos += f * dt;
            }
            v += f * dt;
            vmax = vmax.max(v);
            vmin = vmin.min(v);
        }
        (vmax - vmin, pos)
    }

    #[test]
    fn tidal_volume_and_compliance_estimate_of_ideal_lung() {
        let lung = LungParams::default();
        let e = EffortParams::default();
        let p_aw = units::hpa(5.0);
        let mut l = Lung::new(lung, e, 1e-3, p_aw).unwrap();
        let n = l.period_steps();
        let (mut vmax, mut vmin, mut pos) = (f64::MIN, f64::MAX, 0.0);
        for _ in 0..n {
            let o = l.step(p_aw);
            vmax = vmax.max(o.volume);
            vmin = vmin.min(o.volume);
            // step-mean flows: the positive volume is Σ max(q, 0)·Ts
            pos += o.flow.max(0.0) * 1e-3;
        }
        let (tv_ref, pos_ref) = fine_breath(&lung, &e, p_aw);
        assert!(((vmax - vmin) - tv_ref).abs() / tv_ref < 1e-4, "tidal {} vs {}", vmax - vmin, tv_ref);
        let c_est = pos / e.amplitude;
        let c_ref = pos_ref / e.amplitude;
        assert!((c_est - c_ref).abs() / c_ref < 1e-4, "C est {c_est} vs {c_ref}");
        // about 0.6–0.7 % below C, because p_mus reaches only (1 − e⁻⁵)·p̂
        let rel = (c_est - lung.compliance) / lung.compliance;
        assert!(rel < -0.006 && rel > -0.007, "relative compliance error {rel}");
    }
}
