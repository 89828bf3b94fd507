//! The reference feed-forward of the two-degree-of-freedom controller
//! `hinf-2dof` (docs/control-2dof.md): the duty that makes the *nominal*
//! plate follow the reference flow, added to the unchanged H∞ feedback.
//!
//! With the nominal plate `m ḧ + d ḣ + k h = F` sampled exactly
//! ([`MsdZoh`], the plant's one discretization: `x⁺ = Φ x + Γ F`,
//! `x = (h, ḣ)`), the force held over one step that takes the plate from
//! the velocity `v = V̇*(j)/A` at t_j to `v⁺ = V̇*(j+1)/A` at t_{j+1} is the
//! exact inverse of the velocity row,
//!
//! `F_j = (v⁺ − Φ₂₁ ĥ_j − Φ₂₂ v) / Γ₂`  (≈ `m (v⁺ − v)/Ts + d v + k ĥ`, i.e.
//! `m V̈*/A + d V̇*/A + k h` to first order in Ts),
//!
//! where ĥ is the nominal model's height, advanced with the same force
//! (`ĥ⁺ = Φ₁₁ ĥ + Φ₁₂ v + Γ₁ F`) and shifted by every step of the height
//! set-point h*. A command computed at step k reaches the coil `L` steps
//! later (the actuator's transport delay; `L` = `control.ff_lead`), so it
//! is computed for j = k + L from the reference's preview V̇*(k+L),
//! V̇*(k+L+1) ([`crate::reference::FlowReference::preview`]; a library
//! patient, which has no preview, is extrapolated linearly from its last
//! two flows).
//!
//! Coulomb friction (rig: −F_c·sign ḣ) is compensated with the estimate
//! F̂_c (`control.friction_comp`, the identification's `--fit friction`
//! result) in the direction of the *reference* velocity over the step,
//! `v̄ = (v + v⁺)/2` led by τ_f = `control.friction_lead` (default 0),
//! with a linear band around 0:
//! `F_fric = F̂_c · clamp((v̄ + τ_f (v⁺ − v)/Ts) / v_ε, −1, 1)`,
//! `v_ε = control.friction_band / A`.
//! So the compensation fades out where the reference rests or reverses,
//! instead of chattering on the sign of a noisy measured velocity.
//!
//! The duty is `(F_j + F_fric) / K` with the nominal `K = K_vc V_vc/R_vc`
//! ([`PlantParams::force_per_duty`]). Gravity, the virtual terms of (5) and
//! the bellow pressure are the measured-signal feed-forward of
//! [`crate::closed_loop::FeedForward`]. Nothing here reads a measurement of
//! the plate but the break-away at an effort onset from rest
//! ([`ReferenceFeedForward::preload`], [`ReferenceFeedForward::onset_extra`]):
//! one estimate of the resting plate's preload, latched at the onset,
//! clamped to ±F̂_c and faded out over `control.breakaway_time`, a bounded
//! pulse of finite duration; so the feedback loop (and its stability) is the
//! paper's (docs/control-2dof.md §4).

use serde::{Deserialize, Serialize};

use crate::discretize::MsdZoh;
use crate::params::{ControlParams, PlantParams};

/// The reference feed-forward of the module doc, with its nominal-model state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceFeedForward {
    zoh: MsdZoh,
    /// 1/Γ₂, N·s/m.
    inv_gamma_v: f64,
    /// 1/A, 1/m².
    inv_area: f64,
    /// 1/K, duty per N.
    duty_per_force: f64,
    /// Preview L, steps.
    lead: u32,
    /// F̂_c, N.
    friction: f64,
    /// 1/v_ε, s/m.
    inv_band: f64,
    /// τ_f/Ts, the friction direction's lead in steps.
    lead_steps: f64,
    /// ĥ at the step the next command is for, m.
    h_model: f64,
    /// The set-point ĥ was last shifted to, m.
    h_set: f64,
    /// The reference flow of the previous step, m³/s (patient extrapolation).
    q_prev: f64,
    /// Break-away (docs/control-2dof.md §3): the extra force beyond the
    /// preload cancel at an onset from rest, N (`control.breakaway`·F̂_c),
    /// and the window it is faded out over, steps (0: off).
    #[serde(default)]
    breakaway: f64,
    #[serde(default)]
    breakaway_steps: u32,
    /// The open window's direction (0: none) and the steps left in it.
    #[serde(default)]
    brk_dir: f64,
    #[serde(default)]
    brk_left: u32,
    /// Preload-aware break-away (docs/control-2dof.md §3): the fraction
    /// of the resting plate's estimated preload that is cancelled at the
    /// onset (`control.breakaway_preload`), the nominal spring k (N/m) the
    /// estimate uses, and the extra force latched at the onset (N), faded
    /// out linearly over the window.
    #[serde(default)]
    preload_gain: f64,
    #[serde(default)]
    stiffness: f64,
    #[serde(default)]
    brk_extra: f64,
    /// The faded extra force of the current step of the window,
    /// `brk_extra · brk_left / breakaway_steps`, N (set by `advance`).
    #[serde(default)]
    brk_x: f64,
    /// ū: average of the duty issued (all of it, saturated), weight
    /// [`U_AVG_ALPHA`] per step, for the preload estimate.
    #[serde(default)]
    u_avg: f64,
    /// Break-away also at the reversal (`control.breakaway_reversal`).
    #[serde(default)]
    reversal: bool,
}

/// Weight of the newest duty in the duty average ū (τ ≈ 32 steps: the pause
/// before an onset is much longer, the duty noise is averaged out).
pub const U_AVG_ALPHA: f64 = 1.0 / 32.0;

impl ReferenceFeedForward {
    /// For the nominal plant `nominal`, the settings of `control`, step `ts`
    /// (s), starting with the model plate at rest at the set-point `h0` (m).
    pub fn new(nominal: &PlantParams, control: &ControlParams, ts: f64, h0: f64) -> Self {
        let zoh = MsdZoh::new(nominal.mass, nominal.damping, nominal.stiffness, ts);
        Self {
            inv_gamma_v: 1.0 / zoh.gamma[1],
            zoh,
            inv_area: 1.0 / nominal.area,
            duty_per_force: 1.0 / nominal.force_per_duty(),
            lead: control.ff_lead,
            friction: control.friction_comp,
            // a zero band (not reachable through the configuration, whose range
            // starts at 1e-4 L/s) is the sign function, not a NaN at v = 0
            inv_band: nominal.area / control.friction_band.max(f64::MIN_POSITIVE),
            lead_steps: control.friction_lead / ts,
            h_model: h0,
            h_set: h0,
            q_prev: 0.0,
            breakaway: control.breakaway * control.friction_comp,
            breakaway_steps: (control.breakaway_time / ts).round() as u32,
            brk_dir: 0.0,
            brk_left: 0,
            preload_gain: control.breakaway_preload,
            stiffness: nominal.stiffness,
            brk_extra: 0.0,
            brk_x: 0.0,
            u_avg: 0.0,
            reversal: false,
        }
    }

    /// The same with the break-away at reversals on or off
    /// ([`crate::params::BreakawayReversal::applies_to`]).
    pub fn with_reversal(self, reversal: bool) -> Self {
        Self { reversal, ..self }
    }

    /// The direction of the friction compensation for the flows `q`
    /// (m³/s, [`ReferenceFeedForward::flows`]) in units of the band:
    /// `c = (v̄ + τ_f (v⁺ − v)/Ts)/v_ε` (|c| ≥ 1: through the band). Pure.
    #[inline]
    fn direction(&self, q: (f64, f64)) -> f64 {
        let (v, vn) = (q.0 * self.inv_area, q.1 * self.inv_area);
        (0.5 * (v + vn) + self.lead_steps * (vn - v)) * self.inv_band
    }

    /// The direction the break-away acts in at the reversal of a
    /// spontaneous breath (the first step after the end of the inspiratory
    /// effort) for the previewed flows `q`: −1 (expiratory), unless the
    /// reference is then still through the friction band upwards (c ≥ 1:
    /// the paper's p_mus steps at T_i; a ventilator still inflating), where
    /// −F̂_c would oppose the motion; then 0. Pure.
    #[inline]
    pub fn reversal(&self, q: (f64, f64)) -> f64 {
        if self.direction(q) < 1.0 {
            -1.0
        } else {
            0.0
        }
    }

    /// Whether the break-away acts at reversals too (`control.breakaway_reversal`).
    #[inline]
    pub fn reversal_on(&self) -> bool {
        self.reversal && self.breakaway_on()
    }

    /// The resting plate's preload (N, + up): the net force on it without
    /// friction by the nominal model, `K·(ū − u_m) − k·h`, from the duty ū
    /// acting on the coil (the average of the issued duty), the
    /// measured-signal feed-forward's duty `u_m` for the measurements
    /// (gravity, bellow pressure, virtual terms: [`crate::closed_loop::FeedForward`])
    /// and the measured height `h` (m). At rest static friction holds it,
    /// so it lies within ±F_c. Pure.
    #[inline]
    pub fn preload(&self, u_m: f64, h: f64) -> f64 {
        (self.u_avg - u_m) / self.duty_per_force - self.stiffness * h
    }

    /// The extra force (N) latched at an onset in the direction `onset`
    /// (±1) for the estimated preload `pre` (N, [`ReferenceFeedForward::preload`];
    /// 0 when the plate is not known to rest): `onset·breakaway − g·pre`,
    /// the preload clamped to ±F̂_c (what static friction can hold) and
    /// cancelled with the gain g = `control.breakaway_preload`, so that the
    /// net static force at the onset is `onset·(1 + breakaway)·F̂_c` plus
    /// what the reference needs. Bounded by (breakaway + g)·F̂_c. Pure.
    #[inline]
    pub fn onset_extra(&self, onset: f64, pre: f64) -> f64 {
        onset * self.breakaway - self.preload_gain * pre.max(-self.friction).min(self.friction)
    }

    /// Whether the break-away at onsets is on (a window of at least a step).
    #[inline]
    pub fn breakaway_on(&self) -> bool {
        self.breakaway_steps > 0
    }

    /// The friction band v_ε as a flow, m³/s.
    #[inline]
    pub fn band(&self) -> f64 {
        1.0 / (self.inv_band * self.inv_area)
    }

    /// The set-point ĥ was last shifted to, m.
    #[inline]
    pub fn h_set(&self) -> f64 {
        self.h_set
    }

    /// The preview L, steps.
    pub fn lead(&self) -> u32 {
        self.lead
    }

    /// The flows V̇*(k+L), V̇*(k+L+1) (m³/s): the reference's own preview, or
    /// (None) the linear extrapolation from the current flow `q_now`.
    #[inline]
    pub fn flows(&self, preview: Option<(f64, f64)>, q_now: f64) -> (f64, f64) {
        preview.unwrap_or_else(|| {
            let dq = q_now - self.q_prev;
            let q0 = q_now + self.lead as f64 * dq;
            (q0, q0 + dq)
        })
    }

    /// Force of the inverse (N, friction included) and the model height it
    /// leads to, for the flows `q` and the set-point `h_set` (m). Pure.
    /// `onset`: the direction of an effort onset from rest at the step
    /// the command is for (0: none; [`crate::reference::FlowReference::onset_ahead`]).
    #[inline]
    fn force(&self, q: (f64, f64), h_set: f64, onset: f64, extra: f64) -> (f64, f64) {
        let (phi, gamma) = (&self.zoh.phi, &self.zoh.gamma);
        let h = self.h_model + (h_set - self.h_set);
        let (v, vn) = (q.0 * self.inv_area, q.1 * self.inv_area);
        let f = (vn - phi[1][0] * h - phi[1][1] * v) * self.inv_gamma_v;
        let c = self.direction(q);
        // break-away: from the onset until the reference is through the band
        // in the effort's direction the full F̂_c; over the whole window the
        // extra force latched at the onset, faded out linearly
        let (d, x) = if onset != 0.0 { (onset, extra) } else { (self.brk_dir, self.brk_x) };
        let mut fric = if d != 0.0 && d * c < 1.0 { d * self.friction } else { self.friction * c.max(-1.0).min(1.0) };
        if d != 0.0 {
            fric += x;
        }
        (f + fric, phi[0][0] * h + phi[0][1] * v + gamma[0] * f)
    }

    /// The feed-forward duty (1 = 100 %) for the flows `q` (from
    /// [`ReferenceFeedForward::flows`]) and the set-point `h_set` (m), and
    /// the model height ĥ it leads to (m, for [`ReferenceFeedForward::advance`]). Pure.
    #[inline]
    /// `extra`: at an onset, the latched extra force ([`ReferenceFeedForward::onset_extra`]).
    pub fn duty(&self, q: (f64, f64), h_set: f64, onset: f64, extra: f64) -> (f64, f64) {
        let (f, h_next) = self.force(q, h_set, onset, extra);
        (f * self.duty_per_force, h_next)
    }

    /// Advance to the next step: `h_next` from [`ReferenceFeedForward::duty`]
    /// for the set-point `h_set` and the onset direction `onset` it was
    /// given; `q_now` is this step's reference flow; `extra` the latched
    /// break-away force given to it at an onset; `u` the duty issued.
    #[inline]
    pub fn advance(&mut self, h_next: f64, h_set: f64, q_now: f64, onset: f64, extra: f64, u: f64) {
        self.u_avg += U_AVG_ALPHA * (u - self.u_avg);
        self.h_model = h_next;
        self.h_set = h_set;
        self.q_prev = q_now;
        if onset != 0.0 {
            self.brk_left = self.breakaway_steps.saturating_sub(1);
            self.brk_dir = if self.brk_left > 0 { onset } else { 0.0 };
            self.brk_extra = extra;
        } else if self.brk_left > 0 {
            self.brk_left -= 1;
            if self.brk_left == 0 {
                self.brk_dir = 0.0;
            }
        } else {
            return;
        }
        if self.breakaway_steps > 0 {
            self.brk_x = self.brk_extra * self.brk_left as f64 / self.breakaway_steps as f64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A set-point step Δh moves the inverse's model height with it: at rest
    /// (zero flows) the force that holds the plate is the spring's k·h, so
    /// after h* steps by Δh it is k·Δh more, and the model height it leads
    /// to is shifted by Δh (the plate held there stays there).
    #[test]
    fn a_set_point_step_moves_the_model_height_with_it() {
        let p = PlantParams::default();
        let c = ControlParams { friction_comp: 0.0, ..ControlParams::default() };
        let (h0, dh) = (0.0166, -0.0046);
        let ff = ReferenceFeedForward::new(&p, &c, 1e-3, h0);
        let (f0, n0) = ff.force((0.0, 0.0), h0, 0.0, 0.0);
        let (f1, n1) = ff.force((0.0, 0.0), h0 + dh, 0.0, 0.0);
        assert!((f0 - p.stiffness * h0).abs() < 1e-9 * f0.abs(), "rest at h*: k·h = {} vs {f0}", p.stiffness * h0);
        assert!((f1 - f0 - p.stiffness * dh).abs() < 1e-9, "k·Δh = {} vs {}", p.stiffness * dh, f1 - f0);
        assert!((n0 - h0).abs() < 1e-12 && (n1 - (h0 + dh)).abs() < 1e-12, "held: {n0}, {n1}");
    }

    /// The inverse's force against the continuous form m·v̇ + d·v + k·h for a
    /// slow ramp (first order in Ts), and the friction band.
    #[test]
    fn force_is_the_plants_inverse_to_first_order_and_friction_fades_in_the_band() {
        let p = PlantParams::default();
        let c = ControlParams { friction_comp: 0.0, ..ControlParams::default() };
        let ts = 1e-4;
        let ff = ReferenceFeedForward::new(&p, &c, ts, 0.01);
        let (v, a) = (0.02, 0.5); // m/s, m/s²
        let q = (v * p.area, (v + a * ts) * p.area);
        let want = p.mass * a + p.damping * v + p.stiffness * 0.01;
        let (f, _) = ff.force(q, 0.01, 0.0, 0.0);
        assert!((f - want).abs() < 2e-3 * want, "{f} vs {want}");
        let c = ControlParams { friction_comp: 3.0, friction_band: 1e-5, ..ControlParams::default() };
        let ff2 = ReferenceFeedForward::new(&p, &c, ts, 0.01);
        let (f2, _) = ff2.force(q, 0.01, 0.0, 0.0);
        assert!((f2 - f - 3.0).abs() < 1e-9, "full F_c beyond the band");
        let vb = 0.25e-5 / p.area; // a quarter of the band
        let (f3, _) = ff2.force((vb * p.area, vb * p.area), 0.01, 0.0, 0.0);
        let (f0, _) = ff.force((vb * p.area, vb * p.area), 0.01, 0.0, 0.0);
        assert!((f3 - f0 - 0.75).abs() < 1e-9, "a quarter of the band: F_c/4: {}", f3 - f0);
        // with a lead of 0.5 ms (5 steps) the direction is v̄ + 5·(v⁺ − v): a
        // velocity rising by a tenth of the band per step gets half of F_c more
        let c = ControlParams { friction_comp: 3.0, friction_band: 1e-5, friction_lead: 5e-4, ..ControlParams::default() };
        let ff3 = ReferenceFeedForward::new(&p, &c, ts, 0.01);
        let (qa, qb) = (0.25e-5, 0.35e-5);
        let (f4, _) = ff3.force((qa, qb), 0.01, 0.0, 0.0);
        let (f5, _) = ff.force((qa, qb), 0.01, 0.0, 0.0);
        assert!((f4 - f5 - 3.0 * (0.30 + 0.5)).abs() < 1e-9, "led direction: {}", f4 - f5);
    }

    /// The preload-aware break-away: the latched extra force cancels the
    /// estimated preload (clamped to ±F̂_c), adds `breakaway·F̂_c` in the
    /// effort's direction, and fades out linearly over the window; the
    /// preload estimate is the nominal static force balance.
    #[test]
    fn breakaway_cancels_the_clamped_preload_and_fades_over_the_window() {
        let p = PlantParams::default();
        let ts = 1e-3;
        let c = ControlParams { friction_comp: 2.0, breakaway: 0.1, breakaway_preload: 1.0, breakaway_time: 4e-3, ..ControlParams::default() };
        let mut ff = ReferenceFeedForward::new(&p, &c, ts, 0.0166);
        let k = p.force_per_duty();
        // duty 5.46 %, measured-signal duty 3.126 N/K, h 16.28 mm: −1.54 N (the PSV case)
        ff.u_avg = 0.0546;
        let pre = ff.preload(3.126 / k, 16.28e-3);
        assert!((pre - (0.0546 * k - 3.126 - p.stiffness * 16.28e-3)).abs() < 1e-12 && (pre + 1.54).abs() < 0.01, "{pre}");
        assert!((ff.onset_extra(1.0, pre) - (0.2 - pre)).abs() < 1e-12);
        assert_eq!(ff.onset_extra(1.0, -5.0), 0.2 + 2.0, "clamped to F̂_c");
        assert_eq!(ff.onset_extra(-1.0, 5.0), -0.2 - 2.0, "and downward");
        let c0 = ControlParams { breakaway_preload: 0.0, ..c };
        assert_eq!(ReferenceFeedForward::new(&p, &c0, ts, 0.0166).onset_extra(1.0, pre), 0.2, "gain 0: the fixed break-away");
        // a reference at rest: the force over the window is the full F̂_c plus extra·(4, 3, 2, 1)/4 of the latched extra, then nothing
        let q = (0.0, 0.0);
        let (f_rest, _) = ff.force(q, 0.0166, 0.0, 0.0);
        let x = 1.0;
        let mut got = vec![ff.force(q, 0.0166, 1.0, x).0 - f_rest];
        ff.advance(0.0166, 0.0166, 0.0, 1.0, x, 0.0);
        for _ in 0..4 {
            got.push(ff.force(q, 0.0166, 0.0, 0.0).0 - f_rest);
            ff.advance(0.0166, 0.0166, 0.0, 0.0, 0.0, 0.0);
        }
        let want = [3.0, 2.75, 2.5, 2.25, 0.0];
        assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-9), "{got:?}");
    }

    /// The reversal's gate: −1 unless the previewed reference is through the
    /// band upwards (c ≥ 1); the friction direction c is the mean of the two
    /// previewed velocities (no lead) over the band.
    #[test]
    fn reversal_is_announced_unless_the_reference_is_through_the_band_upwards() {
        let p = PlantParams::default();
        let c = ControlParams { friction_band: 0.02e-3, ..ControlParams::default() };
        let ff = ReferenceFeedForward::new(&p, &c, 1e-3, 0.0166);
        assert!(!ff.reversal_on(), "off unless asked for");
        assert!(ff.clone().with_reversal(true).reversal_on());
        let band = 0.02e-3;
        assert_eq!(ff.reversal((0.0, 0.0)), -1.0, "from rest");
        assert_eq!(ff.reversal((-0.3e-3, -0.3e-3)), -1.0, "already down through the band");
        assert_eq!(ff.reversal((0.99 * band, 0.99 * band)), -1.0, "within the band");
        assert_eq!(ff.reversal((0.9 * band, 1.12 * band)), 0.0, "mean 1.01 band: through it upwards");
        assert_eq!(ff.reversal((0.5e-3, 0.4e-3)), 0.0, "a ventilator still inflating");
        let no_break = ControlParams { breakaway_time: 0.0, ..c };
        assert!(!ReferenceFeedForward::new(&p, &no_break, 1e-3, 0.0166).with_reversal(true).reversal_on(), "no window, no break-away");
    }

    /// Without a preview the flows V̇*(k+L), V̇*(k+L+1) are the straight
    /// line through the last two reference flows (module doc): after a step
    /// at 0.10 L/s, now 0.13 L/s, lead 2: 0.19 and 0.22 L/s; a preview is
    /// taken as it is.
    #[test]
    fn without_a_preview_the_flows_are_extrapolated_linearly() {
        let p = PlantParams::default();
        let c = ControlParams { ff_lead: 2, ..ControlParams::default() };
        let mut ff = ReferenceFeedForward::new(&p, &c, 1e-3, 0.0166);
        ff.advance(0.0166, 0.0166, 0.10e-3, 0.0, 0.0, 0.0);
        let (a, b) = ff.flows(None, 0.13e-3);
        assert!((a - 0.19e-3).abs() < 1e-15 && (b - 0.22e-3).abs() < 1e-15, "{a} {b}");
        assert_eq!(ff.flows(Some((1.0, 2.0)), 0.13e-3), (1.0, 2.0));
    }
}
