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
