//! The plant: bellow + voice coil actuator (VCA).
//!
//! Two faces of the same physics (2)–(5):
//! - [`NominalModel`]: the linear model (6)–(9) used for design,
//!   `x = (h, ḣ)`, `y = (h, V̇)`, input the duty `u`.
//! - [`Rig`]: the virtual hardware — the nonlinear rig of DESIGN §3 with
//!   gravity, the virtual force/spring of (5), Coulomb friction, hard end
//!   stops, duty saturation, seeded sensor noise and a transport delay.
//!
//! Sign convention (DESIGN §2): `h` is the plate height above the lower end
//! stop (m), positive up, and the rest position of the bellow's own spring;
//! volume grows with `h`; flow `V̇ = A·ḣ` is positive into the lung; positive
//! duty `u` and positive bellow pressure push the plate up (F_p = p·A). The
//! paper's negative B in (8) is its sensor orientation; ours is positive.
//!
//! Equation of motion of the rig (all forces in N, up positive):
//! `m ḧ = K·u + p_bel·A − d ḣ − k h − m g − [F_vt + k_vt (h − h_vt)] − F_fric`,
//! with `K = K_vc·V_vc/R_vc` (3) and the bracket present when the
//! identification aids are enabled (5).

use nalgebra::{Matrix2, Matrix3, Vector2};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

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

/// Exact zero-order-hold discretization of the mass–spring–damper for a
/// constant net force over one step: `x⁺ = Φ x + Γ F` with `x = (h, ḣ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Discretization {
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
}

impl Discretization {
    /// For `m ḧ + d ḣ + k h = F` over a step `ts`, via the matrix exponential
    /// of the augmented system `[[A, b], [0, 0]]·ts`.
    fn new(m: f64, d: f64, k: f64, ts: f64) -> Self {
        let aug = Matrix3::new(0.0, 1.0, 0.0, -k / m, -d / m, 1.0 / m, 0.0, 0.0, 0.0) * ts;
        let e = aug.exp();
        Self { phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]], gamma: [e[(0, 2)], e[(1, 2)]] }
    }
    #[inline]
    fn step(&self, h: f64, v: f64, f: f64) -> (f64, f64) {
        (
            self.phi[0][0] * h + self.phi[0][1] * v + self.gamma[0] * f,
            self.phi[1][0] * h + self.phi[1][1] * v + self.gamma[1] * f,
        )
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
    #[error("{name} = {value} is out of range: {allowed}")]
    Range { name: &'static str, value: f64, allowed: &'static str },
}

/// The virtual rig: the simulated test-lung hardware, stepped at a fixed `ts`.
///
/// Per step the command is saturated to ±`duty_limit`, passes the transport
/// delay line, and the plate moves under the exact discretization of the
/// linear part with the constant forces (gravity, virtual force, Coulomb
/// friction) held over the step. Friction is a stick–slip model: a plate at
/// rest stays at rest while the static net force is within ±F_c; a moving
/// plate feels −F_c·sign(ḣ), and if its velocity would change sign within a
/// step it stops (sticks) at the end of that step. End stops at 0 and
/// `stroke` are inelastic: the plate stops there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    params: RigParams,
    ts: f64,
    disc: Discretization,
    /// Constant part of the net force (gravity, virtual force and the
    /// virtual spring's pre-load), N.
    force_const: f64,
    /// Spring constant the motion sees: k (+ k_vt when enabled), N/m.
    k_eff: f64,
    h: f64,
    v: f64,
    /// Delay line of length `delay_steps + 1` (allocated once).
    delay: Vec<f64>,
    delay_pos: usize,
    rng: Xoshiro256PlusPlus,
    /// Whether the last command exceeded the duty limit.
    saturated: bool,
    /// Duty applied in the last step (after saturation and delay).
    u_applied: f64,
    /// VCA force at full duty K_vc·V_vc/R_vc, N (cached).
    force_per_duty: f64,
}

/// Outcome of one rig step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigStep {
    /// Duty actually applied to the coil during the step (after saturation and delay).
    pub u_applied: f64,
    /// Whether the command was beyond the duty limit.
    pub saturated: bool,
}

impl Rig {
    /// A rig at rest at height `h0` (m) with step `ts` (s).
    pub fn new(params: RigParams, ts: f64, h0: f64) -> Result<Self, RigError> {
        if params.delay_steps as usize > MAX_DELAY {
            return Err(RigError::Delay(params.delay_steps));
        }
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(RigError::Range { name: "sim.ts", value: ts, allowed: "a positive step in s" });
        }
        if !(0.0..=params.stroke).contains(&h0) {
            return Err(RigError::Range { name: "initial height", value: h0, allowed: "0 … stroke" });
        }
        let p = params.plant;
        let (k_eff, vt_const) = if params.virtual_enabled {
            (p.stiffness + params.virtual_spring, -params.virtual_force + params.virtual_spring * params.virtual_rest)
        } else {
            (p.stiffness, 0.0)
        };
        Ok(Self {
            disc: Discretization::new(p.mass, p.damping, k_eff, ts),
            force_const: -p.mass * params.gravity + vt_const,
            k_eff,
            params,
            ts,
            h: h0,
            v: 0.0,
            delay: vec![0.0; params.delay_steps as usize + 1],
            delay_pos: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(params.seed),
            saturated: false,
            u_applied: 0.0,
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

    /// Draw this step's sensor errors, to add to [`Rig::true_sensors`]: the
    /// seeded Gaussian noise (four draws per step when any channel is noisy,
    /// none on a noise-free rig) plus the flow sensor's constant zero offset.
    #[inline]
    pub fn draw_noise(&mut self) -> Sensors {
        let (np, nf, nh) = (self.params.noise_p, self.params.noise_flow, self.params.noise_h);
        let mut n = Sensors { flow_m3ps: self.params.flow_offset, ..Sensors::default() };
        if np > 0.0 || nf > 0.0 || nh > 0.0 {
            // Four draws per step in a fixed channel order (one call site, so
            // the sampler inlines); channels with zero noise multiply by 0.
            let rng = &mut self.rng;
            let z: [f64; 4] = std::array::from_fn(|_| rng.sample::<f64, _>(StandardNormal));
            n.p_aw_pa = np * z[0];
            n.p_bel_pa = np * z[1];
            n.flow_m3ps += nf * z[2];
            n.h_m = nh * z[3];
        }
        n
    }

    /// Read the sensors: true values plus a fresh draw of the sensor noise.
    #[inline]
    pub fn sense(&mut self, p_aw: f64) -> Sensors {
        let n = self.draw_noise();
        self.true_sensors(p_aw).plus(&n)
    }

    /// Advance one step with duty command `u` (1 = +100 %) and bellow
    /// pressure `p_bel` (Pa), both held over the step.
    #[inline]
    pub fn step(&mut self, u: f64, p_bel: f64) -> RigStep {
        let p = &self.params;
        let lim = p.duty_limit;
        self.saturated = !(u.abs() <= lim);
        let u_sat = if u.is_nan() { 0.0 } else { u.clamp(-lim, lim) };
        // Transport delay: the command written now is applied `delay_steps` later.
        let len = self.delay.len();
        self.delay[self.delay_pos] = u_sat;
        self.delay_pos = if self.delay_pos + 1 == len { 0 } else { self.delay_pos + 1 };
        let u_app = self.delay[self.delay_pos]; // the oldest entry: written `len − 1` steps ago
        self.u_applied = u_app;

        let f_ext = self.force_per_duty * u_app + p_bel * p.plant.area + self.force_const;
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
        RigStep { u_applied: u_app, saturated: self.saturated }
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
        // DESIGN §2: with (5) active the equilibrium is below the stop at 0 hPa,
        // ≈1.5 mm at PEEP 6 hPa and ≈32 mm at 22 hPa.
        let params = RigParams { virtual_enabled: true, friction: 0.0, ..RigParams::default() };
        let rig = Rig::new(params, 1e-3, 0.0).unwrap();
        assert!(rig.equilibrium(0.0, 0.0) < 0.0);
        assert!((rig.equilibrium(0.0, 600.0) - 1.5e-3).abs() < 0.1e-3);
        assert!((rig.equilibrium(0.0, 2200.0) - 32e-3).abs() < 0.3e-3);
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

    #[test]
    fn saturation_and_delay() {
        let params = RigParams { delay_steps: 3, ..RigParams::ideal() };
        let mut rig = Rig::new(params, 1e-3, 0.0).unwrap();
        let s = rig.step(2.0, 0.0);
        assert!(s.saturated);
        assert_eq!(s.u_applied, 0.0);
        rig.step(0.1, 0.0);
        rig.step(0.1, 0.0);
        let s = rig.step(0.1, 0.0);
        assert_eq!(s.u_applied, 1.0); // the saturated first command, three steps late
        assert!(!s.saturated);
        assert!(Rig::new(RigParams { delay_steps: 10_001, ..RigParams::ideal() }, 1e-3, 0.0).is_err());
    }

    #[test]
    fn noise_is_seeded_and_has_the_set_spread() {
        let params = RigParams { noise_h: 1e-4, ..RigParams::ideal() };
        let mut a = Rig::new(params, 1e-3, 0.01).unwrap();
        let mut b = Rig::new(params, 1e-3, 0.01).unwrap();
        let n = 20000;
        let mut ss = 0.0;
        for _ in 0..n {
            let x = a.sense(0.0);
            assert_eq!(x, b.sense(0.0));
            ss += (x.h_m - 0.01).powi(2);
        }
        let sd = (ss / n as f64).sqrt();
        assert!((sd - 1e-4).abs() < 3e-6, "sd {sd}");
    }
}
