//! The plant: bellow + voice coil actuator (VCA).
//!
//! Two faces of the same physics (2)–(5):
//! - [`NominalModel`]: the linear model (6)–(9) used for design,
//!   `x = (h, ḣ)`, `y = (h, V̇)`, input the duty `u`.
//! - [`Rig`]: the true mechanics of the virtual hardware (docs/design.md §3):
//!   gravity, the virtual force/spring of (5) ([`VirtualTerms`]), Coulomb
//!   stick–slip friction and hard end stops. What the sensors and the
//!   actuator add (noise, the flow sensor's offset, duty saturation, the
//!   transport delay) is [`crate::sim_rig::SimulatedRig`]'s.
//! - [`saturate_duty`]: the one duty-saturation rule, used by the controller
//!   side and by the simulated actuator.
//!
//! Sign convention (docs/design.md §2.2): `h` is the plate height above the lower end
//! stop (m), positive up, and the rest position of the bellow's own spring;
//! volume grows with `h`; flow `V̇ = A·ḣ` is positive into the lung; positive
//! duty `u` and positive bellow pressure push the plate up (F_p = p·A). The
//! paper's negative B in (8) is its sensor orientation; ours is positive.
//!
//! Equation of motion of the rig (all forces in N, up positive):
//! `m ḧ = K·u + p_bel·A − d ḣ − k h − m g − [F_vt + k_vt (h − h_vt)] − F_fric`,
//! with `K = K_vc·V_vc/R_vc` (3) and the bracket present when the
//! identification aids are enabled (5).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::discretize::MsdZoh;
use crate::params::{PlantParams, RigParams};

/// The linear design model (6)–(9) with our sign convention.
/// `ẋ = A x + B u`, `y = C x + D u`, `x = (h, ḣ)`, `y = (h [m], V̇ [m³/s])`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalModel {
    pub a: Matrix2<f64>,
    pub b: Vector2<f64>,
    pub c: Matrix2<f64>,
    pub d: Vector2<f64>,
}

/// The nominal model of the given plant parameters.
pub fn nominal_model(p: &PlantParams) -> NominalModel {
    NominalModel {
        a: Matrix2::new(0.0, 1.0, -p.stiffness / p.mass, -p.damping / p.mass),
        b: Vector2::new(0.0, p.force_per_duty() / p.mass),
        c: Matrix2::new(1.0, 0.0, 0.0, p.area),
        d: Vector2::zeros(),
    }
}

/// Measured sensor values at one instant, SI units (the rig's sensor outputs;
/// the hardware backends of the runtime produce the same struct).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sensors {
    /// Airway pressure at the test-lung entrance, Pa.
    pub p_aw_pa: f64,
    /// Pressure at the plate (inside the bellow), Pa.
    pub p_bel_pa: f64,
    /// Airway flow, m³/s, positive into the lung.
    pub flow_m3ps: f64,
    /// Plate height above the lower end stop, m.
    pub h_m: f64,
}

impl Sensors {
    /// Channel-wise sum (true values + noise offsets).
    #[inline]
    pub fn plus(&self, o: &Sensors) -> Sensors {
        Sensors {
            p_aw_pa: self.p_aw_pa + o.p_aw_pa,
            p_bel_pa: self.p_bel_pa + o.p_bel_pa,
            flow_m3ps: self.flow_m3ps + o.flow_m3ps,
            h_m: self.h_m + o.h_m,
        }
    }
}

/// Largest transport delay, control steps.
pub const MAX_DELAY: usize = 10_000;

/// The duty-saturation rule: a demand `u` (1 = +100 %) is limited to
/// ±`limit`; NaN becomes 0 (no drive). Returns the duty and whether the
/// demand was beyond the limit (NaN counts as beyond).
#[inline]
pub fn saturate_duty(u: f64, limit: f64) -> (f64, bool) {
    (if u.is_nan() { 0.0 } else { u.clamp(-limit, limit) }, !(u.abs() <= limit))
}

/// The identification aids of (5), realised by the VCA: a virtual downward
/// force F_vt and a virtual spring k_vt about the rest height h_vt. The one
/// definition used by the rig, the controller's feed-forward and the
/// identification model. Force on the plate (N, up positive):
/// `F_virtual(h) = −F_vt − k_vt·(h − h_vt) = f_const() − k_extra()·h`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VirtualTerms {
    /// Whether the terms act (false: every force is 0).
    pub enabled: bool,
    /// F_vt, N (downward when positive).
    pub force: f64,
    /// k_vt, N/m.
    pub spring: f64,
    /// h_vt, m.
    pub rest: f64,
}

impl VirtualTerms {
    /// The terms a rig is configured with.
    pub fn of(rig: &RigParams) -> Self {
        Self { enabled: rig.virtual_enabled, force: rig.virtual_force, spring: rig.virtual_spring, rest: rig.virtual_rest }
    }
    /// Stiffness the virtual spring adds, N/m (0 when off).
    #[inline]
    pub fn k_extra(&self) -> f64 {
        if self.enabled {
            self.spring
        } else {
            0.0
        }
    }
    /// The height-independent part of the force, N: −F_vt + k_vt·h_vt (0 when off).
    #[inline]
    pub fn f_const(&self) -> f64 {
        if self.enabled {
            -self.force + self.spring * self.rest
        } else {
            0.0
        }
    }
    /// The force on the plate at height `h` (m), N.
    #[inline]
    pub fn force_at(&self, h: f64) -> f64 {
        self.f_const() - self.k_extra() * h
    }
}

/// What one stick–slip step did (see [`stick_slip_step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// The plate stayed at rest (static friction held it).
    Stuck,
    /// The plate moved under the net force `f_ext − F_c·fric_sign`;
    /// `v_zeroed`: its velocity would have reversed and was set to 0.
    Free { fric_sign: f64, v_zeroed: bool },
}

/// One step of the plate with Coulomb stick–slip friction `fc` > 0 (N),
/// the rule of the virtual rig (also used by the identification model):
/// at rest (`v == 0`) the plate stays while the static net force
/// `f_ext − k_eff·h` is within ±F_c, else it moves against it; moving, it
/// feels −F_c·sign(v), and a velocity that would reverse within the step
/// is set to 0 (it sticks). `phi`, `gamma`: the exact discretization
/// `x⁺ = Φ x + Γ F` of the linear part; `f_ext` (N) the other forces.
#[inline]
pub fn stick_slip_step(
    phi: &[[f64; 2]; 2],
    gamma: &[f64; 2],
    h: f64,
    v: f64,
    f_ext: f64,
    fc: f64,
    k_eff: f64,
) -> (f64, f64, Motion) {
    let (sgn, f_ref) = if v == 0.0 {
        let f_static = f_ext - k_eff * h;
        if f_static.abs() <= fc {
            return (h, 0.0, Motion::Stuck);
        }
        (f_static.signum(), f_static)
    } else {
        (v.signum(), v)
    };
    let f = f_ext - fc * sgn;
    let hn = phi[0][0] * h + phi[0][1] * v + gamma[0] * f;
    let vn = phi[1][0] * h + phi[1][1] * v + gamma[1] * f;
    if vn * f_ref < 0.0 {
        (hn, 0.0, Motion::Free { fric_sign: sgn, v_zeroed: true })
    } else {
        (hn, vn, Motion::Free { fric_sign: sgn, v_zeroed: false })
    }
}

/// The hard, inelastic end stops at 0 and `stroke` (m): a plate beyond one
/// is put on it and stops moving into it. Returns whether it was clamped.
#[inline]
pub fn clamp_to_stops(h: &mut f64, v: &mut f64, stroke: f64) -> bool {
    if *h < 0.0 {
        *h = 0.0;
        *v = v.max(0.0);
        true
    } else if *h > stroke {
        *h = stroke;
        *v = v.min(0.0);
        true
    } else {
        false
    }
}

/// Error in the rig's parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error("rig.delay_steps = {0} is out of range: allowed 0 … {MAX_DELAY}")]
    Delay(u32),
    #[error("{name} = {} {unit} is out of range: {allowed}", crate::units::fmt_edge(*.value))]
    Range { name: &'static str, value: f64, unit: &'static str, allowed: String },
}

/// The working range between the margins must not be empty:
/// `2 · rig.margin < rig.stroke` (each key is in range on its own).
pub fn check_margin(rig: &RigParams) -> Result<(), RigError> {
    if rig.h_max_safe() > rig.h_min_safe() {
        return Ok(());
    }
    Err(RigError::Range {
        name: "rig.margin",
        value: crate::units::to_mm(rig.margin),
        unit: "mm",
        allowed: format!(
            "below half of rig.stroke = {} mm (the margin is kept at both ends; nothing of the stroke is left to work in)",
            crate::units::fmt_edge(crate::units::to_mm(rig.stroke))
        ),
    })
}

/// The true mechanics of the virtual rig, stepped at a fixed `ts`.
///
/// Per step the plate moves under the exact zero-order-hold discretization
/// ([`MsdZoh`]) of the linear part with the duty force, the bellow pressure
/// and the constant forces (gravity, the virtual terms of (5), Coulomb
/// friction) held over the step. Friction is a stick–slip model
/// ([`stick_slip_step`]): a plate at rest stays at rest while the static net
/// force is within ±F_c; a moving plate feels −F_c·sign(ḣ), and if its
/// velocity would change sign within a step it stops (sticks) at the end of
/// that step. End stops at 0 and `stroke` are inelastic ([`clamp_to_stops`]).
/// The duty given to [`Rig::step`] is the one the coil receives: saturation
/// and delay are the actuator's, in [`crate::sim_rig::SimulatedRig`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    params: RigParams,
    ts: f64,
    disc: MsdZoh,
    /// Constant part of the net force (gravity, virtual force and the
    /// virtual spring's pre-load), N.
    force_const: f64,
    /// Spring constant the motion sees: k (+ k_vt when enabled), N/m.
    k_eff: f64,
    h: f64,
    v: f64,
    /// VCA force at full duty K_vc·V_vc/R_vc, N (cached).
    force_per_duty: f64,
}

impl Rig {
    /// A rig at rest at height `h0` (m) with step `ts` (s).
    pub fn new(params: RigParams, ts: f64, h0: f64) -> Result<Self, RigError> {
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(RigError::Range { name: "sim.ts", value: ts, unit: "s", allowed: "a positive, finite step".into() });
        }
        check_margin(&params)?;
        if !(0.0..=params.stroke).contains(&h0) {
            return Err(RigError::Range {
                name: "sim.h_start",
                value: crate::units::to_mm(h0),
                unit: "mm",
                allowed: format!("0 … {} mm (the stroke)", crate::units::fmt_edge(crate::units::to_mm(params.stroke))),
            });
        }
        let p = params.plant;
        let vt = VirtualTerms::of(&params);
        let k_eff = p.stiffness + vt.k_extra();
        Ok(Self {
            disc: MsdZoh::new(p.mass, p.damping, k_eff, ts),
            force_const: -p.mass * params.gravity + vt.f_const(),
            k_eff,
            params,
            ts,
            h: h0,
            v: 0.0,
            force_per_duty: p.force_per_duty(),
        })
    }

    /// The rig's parameters.
    pub fn params(&self) -> &RigParams {
        &self.params
    }
    /// Step, s.
    pub fn ts(&self) -> f64 {
        self.ts
    }
    /// True plate height, m.
    pub fn height(&self) -> f64 {
        self.h
    }
    /// True plate velocity, m/s.
    pub fn velocity(&self) -> f64 {
        self.v
    }
    /// True flow into the lung, m³/s.
    pub fn flow(&self) -> f64 {
        self.params.plant.area * self.v
    }
    /// Place the plate at `h` (m) with velocity `v` (m/s), e.g. for tests.
    pub fn set_state(&mut self, h: f64, v: f64) {
        self.h = h.clamp(0.0, self.params.stroke);
        self.v = v;
    }

    /// The sensors without noise, for the true airway pressure `p_aw` (Pa);
    /// the bellow sees the same pressure.
    #[inline]
    pub fn true_sensors(&self, p_aw: f64) -> Sensors {
        Sensors { p_aw_pa: p_aw, p_bel_pa: p_aw, flow_m3ps: self.params.plant.area * self.v, h_m: self.h }
    }

    /// Advance one step with the coil's duty `u` (1 = +100 %, as applied:
    /// no saturation here) and bellow pressure `p_bel` (Pa), both held over
    /// the step.
    #[inline]
    pub fn step(&mut self, u: f64, p_bel: f64) {
        let p = &self.params;
        let f_ext = self.force_per_duty * u + p_bel * p.plant.area + self.force_const;
        let fc = p.friction;
        let (mut h, mut v) = if fc > 0.0 {
            let (h, v, _) = stick_slip_step(&self.disc.phi, &self.disc.gamma, self.h, self.v, f_ext, fc, self.k_eff);
            (h, v)
        } else {
            self.disc.step(self.h, self.v, f_ext)
        };
        clamp_to_stops(&mut h, &mut v, p.stroke);
        self.h = h;
        self.v = v;
    }

    /// The duty that holds the plate at rest where it is under the bellow
    /// pressure `p_bel` (Pa), without friction: the `u` of
    /// `K u = k_eff h − p_bel A − F_const` (the inverse of
    /// [`Rig::equilibrium`]; not saturated).
    pub fn holding_duty(&self, p_bel: f64) -> f64 {
        (self.k_eff * self.h - p_bel * self.params.plant.area - self.force_const) / self.force_per_duty
    }

    /// The static equilibrium height (m) for duty `u` and pressure `p_bel`
    /// without friction and end stops: `k_eff h = K u + p A + F_const`.
    /// May lie outside the stroke (then the plate rests on a stop).
    pub fn equilibrium(&self, u: f64, p_bel: f64) -> f64 {
        let plant = &self.params.plant;
        (plant.force_per_duty() * u + p_bel * plant.area + self.force_const) / self.k_eff
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ideal(ts: f64) -> Rig {
        Rig::new(RigParams::ideal(), ts, 0.0).unwrap()
    }

    /// Analytic step response of m ḧ + d ḣ + k h = F from rest at 0
    /// (overdamped for the paper's values: d² > 4mk).
    fn analytic_step(p: &PlantParams, f: f64, t: f64) -> f64 {
        let (m, d, k) = (p.mass, p.damping, p.stiffness);
        let disc = (d * d - 4.0 * m * k).sqrt();
        let s1 = (-d + disc) / (2.0 * m);
        let s2 = (-d - disc) / (2.0 * m);
        let hs = f / k;
        hs * (1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2))
    }

    /// The working range between the margins must not be empty (doc of
    /// `check_margin`: `2 · rig.margin < rig.stroke`, strict). A 40 mm stroke
    /// with the largest margin of the key, 20 mm, leaves nothing between the
    /// margins (40 − 20 = 20 exactly in binary: 0.04 = 2 · 0.02): refused, by
    /// `check_margin` and by `Rig::new`; 1 µm less margin leaves 2 µm: accepted.
    #[test]
    fn a_margin_of_half_the_stroke_leaves_no_working_range() {
        let at = |margin: f64| RigParams { stroke: 0.04, margin, ..RigParams::default() };
        assert_eq!(at(0.02).h_max_safe(), at(0.02).h_min_safe(), "the case is the exact boundary");
        assert!(matches!(check_margin(&at(0.02)), Err(RigError::Range { name: "rig.margin", .. })));
        assert!(Rig::new(at(0.02), 1e-3, 0.02).is_err());
        assert!(check_margin(&at(0.02 - 1e-6)).is_ok());
        assert!(Rig::new(at(0.02 - 1e-6), 1e-3, 0.02).is_ok());
    }

    #[test]
    fn step_response_matches_analytic_solution() {
        let mut rig = ideal(1e-3);
        let p = rig.params().plant;
        let u = 0.05;
        let f = p.force_per_duty() * u;
        let mut worst: f64 = 0.0;
        for k in 1..=3000 {
            rig.step(u, 0.0);
            let t = k as f64 * 1e-3;
            worst = worst.max((rig.height() - analytic_step(&p, f, t)).abs());
        }
        assert!(worst < 1e-12, "max deviation {worst} m");
        // static deflection F/k once the slow pole (≈ −2 rad/s) has settled
        for _ in 0..30000 {
            rig.step(u, 0.0);
        }
        assert!((rig.height() - f / p.stiffness).abs() < 1e-9);
    }

    #[test]
    fn free_response_matches_analytic_solution() {
        // from h0 with zero velocity and no force: h(t) = h0 (s1 e^{s2 t} − s2 e^{s1 t})/(s1 − s2)
        let mut rig = ideal(1e-4);
        let h0 = 0.02;
        rig.set_state(h0, 0.0);
        let p = rig.params().plant;
        let disc = (p.damping * p.damping - 4.0 * p.mass * p.stiffness).sqrt();
        let s1 = (-p.damping + disc) / (2.0 * p.mass);
        let s2 = (-p.damping - disc) / (2.0 * p.mass);
        for k in 1..=20000 {
            rig.step(0.0, 0.0);
            let t = k as f64 * 1e-4;
            let exact = h0 * (s1 * (s2 * t).exp() - s2 * (s1 * t).exp()) / (s1 - s2);
            assert!((rig.height() - exact).abs() < 1e-12, "t={t}");
        }
    }

    #[test]
    fn pressure_deflection_and_stops() {
        let mut rig = ideal(1e-3);
        // 10 hPa · A / k = 1000·0.0124/157 = 79 mm > stroke: the plate must stop at 33 mm.
        for _ in 0..5000 {
            rig.step(0.0, 1000.0);
            assert!(rig.height() <= rig.params().stroke && rig.height() >= 0.0);
        }
        assert_eq!(rig.height(), rig.params().stroke);
        for _ in 0..5000 {
            rig.step(-1.0, 0.0);
            assert!(rig.height() >= 0.0);
        }
        assert_eq!(rig.height(), 0.0);
    }

    #[test]
    fn identification_equilibria_match_design_notes() {
        // docs/design.md §3.4: with (5) active the equilibrium is below the stop at 0 hPa,
        // ≈1.5 mm at PEEP 6 hPa and ≈32 mm at 22 hPa.
        let params = RigParams { virtual_enabled: true, friction: 0.0, ..RigParams::default() };
        let rig = Rig::new(params, 1e-3, 0.0).unwrap();
        assert!(rig.equilibrium(0.0, 0.0) < 0.0);
        assert!((rig.equilibrium(0.0, 600.0) - 1.5e-3).abs() < 0.1e-3);
        assert!((rig.equilibrium(0.0, 2200.0) - 32e-3).abs() < 0.3e-3);
    }

    /// The virtual terms of (5) as the paper states them: a downward force
    /// F_vt and a spring k_vt about h_vt, F(h) = −F_vt − k_vt·(h − h_vt);
    /// nothing when disabled.
    #[test]
    fn virtual_terms_are_the_force_and_spring_of_eq_5() {
        let vt = VirtualTerms { enabled: true, force: 5.3, spring: 490.0, rest: 0.0166 };
        for h in [0.0, 0.0166, 0.03] {
            let want = -5.3 - 490.0 * (h - 0.0166);
            assert!((vt.force_at(h) - want).abs() < 1e-12, "h = {h}: {} vs {want}", vt.force_at(h));
        }
        assert_eq!(vt.k_extra(), 490.0);
        let off = VirtualTerms { enabled: false, ..vt };
        assert_eq!((off.force_at(0.01), off.k_extra(), off.f_const()), (0.0, 0.0, 0.0));
        assert_eq!(VirtualTerms::of(&RigParams::default()).enabled, RigParams::default().virtual_enabled);
    }

    #[test]
    fn friction_holds_the_plate_below_breakaway() {
        let params = RigParams { friction: 3.0, ..RigParams::ideal() };
        let mut rig = Rig::new(params, 1e-3, 0.01).unwrap();
        let k = rig.params().plant.stiffness;
        // spring force at 10 mm = 1.57 N; add a duty force of 1 N: |net| = 0.57 N < 3 N
        let u = 1.0 / rig.params().plant.force_per_duty() + k * 0.01 / rig.params().plant.force_per_duty() - 0.57 / rig.params().plant.force_per_duty();
        for _ in 0..1000 {
            rig.step(u, 0.0);
        }
        assert_eq!(rig.height(), 0.01);
        // above break-away it moves
        let mut rig2 = Rig::new(params, 1e-3, 0.01).unwrap();
        for _ in 0..100 {
            rig2.step(0.2, 0.0);
        }
        assert!(rig2.height() > 0.011);
    }
}
