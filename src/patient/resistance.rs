//! Airway resistance: linear (the paper's `R`) or Rohrer's flow-dependent
//! law, optionally different for inspiration and expiration, and an
//! endotracheal-tube option by inner diameter.
//!
//! Pressure drop across the airway for a flow `q` (m³/s, positive into the
//! lung): `ΔP(q) = K1·q + K2·q·|q|` (Pa), with `K1` in Pa·s/m³ and `K2` in
//! Pa·s²/m⁶ inside the core. A linear resistor is `K2 = 0`. At the edge
//! `K1` is given in hPa·s/L and `K2` in hPa·s²/L² ([`HPA_S2_PER_L2`]).
//!
//! Endotracheal tubes ([`Ett`]): `K1`, `K2` fitted to the pressure drops at
//! 30 L/min of Futagawa et al. 2017 together with the Blasius law
//! (ΔP ∝ q^1.75) that Jarreau et al. 1999 report for adult tubes; see
//! [`Ett::coefficients`] and docs/patients.md for the fit.

use serde::{Deserialize, Serialize};

use super::PatientError;
use crate::units;

/// hPa·s²/L² (Rohrer K2 at the edge): 1 hPa·s²/L² = 100 Pa / (1e-3 m³/s)² · s⁰
/// = 1e8 Pa·s²/m⁶. (To move into `units.rs` when the patient is wired in.)
pub use crate::units::HPA_S2_PER_L2;

/// Rohrer's law `ΔP = K1·q + K2·q·|q|`, SI (Pa·s/m³, Pa·s²/m⁶).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rohrer {
    pub k1: f64,
    pub k2: f64,
}

impl Rohrer {
    /// A linear resistor `R` (Pa·s/m³).
    pub fn linear(r: f64) -> Self {
        Self { k1: r, k2: 0.0 }
    }
    /// From clinical units: `k1` hPa·s/L, `k2` hPa·s²/L².
    pub fn from_clinical(k1: f64, k2: f64) -> Self {
        Self { k1: units::HPA_S_PER_L.to_si(k1), k2: HPA_S2_PER_L2.to_si(k2) }
    }
    /// Pressure drop (Pa) at flow `q` (m³/s).
    #[inline]
    pub fn drop(&self, q: f64) -> f64 {
        self.k1 * q + self.k2 * q * q.abs()
    }
    /// The flow that a pressure difference `dp` (Pa) drives through it:
    /// the root of `K2·q|q| + K1·q = dp` with the sign of `dp`, written
    /// `q = 2·dp / (K1 + √(K1² + 4·K2·|dp|))` (no cancellation; K2 = 0 gives dp/K1).
    #[inline]
    pub fn flow(&self, dp: f64) -> f64 {
        2.0 * dp / (self.k1 + (self.k1 * self.k1 + 4.0 * self.k2 * dp.abs()).sqrt())
    }
    /// Check K1 > 0 (a zero resistance at zero flow is not Lipschitz) and K2 ≥ 0.
    pub fn validate(&self, key: &str) -> Result<(), PatientError> {
        if !(self.k1 > 0.0 && self.k1.is_finite()) {
            return Err(PatientError::param(format!("{key}.k1"), units::HPA_S_PER_L.from_si(self.k1), "hPa.s/L", "K1 > 0 (finite)"));
        }
        if !(self.k2 >= 0.0 && self.k2.is_finite()) {
            return Err(PatientError::param(format!("{key}.k2"), HPA_S2_PER_L2.from_si(self.k2), "hPa.s2/L2", "K2 ≥ 0 (finite)"));
        }
        Ok(())
    }
}

/// The airway resistance, possibly different for inspiration (q > 0) and
/// expiration (q < 0). The branch is chosen by the sign of the driving
/// pressure, which is the sign of the flow (ΔP is odd and increasing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Airway {
    pub insp: Rohrer,
    pub exp: Rohrer,
}

impl Airway {
    /// The same law both ways.
    pub fn symmetric(r: Rohrer) -> Self {
        Self { insp: r, exp: r }
    }
    /// A linear resistor `R` (Pa·s/m³) both ways (the paper's lung).
    pub fn linear(r: f64) -> Self {
        Self::symmetric(Rohrer::linear(r))
    }
    /// Add a tube in series (the Rohrer coefficients add).
    pub fn with_tube(self, t: Rohrer) -> Self {
        let add = |a: Rohrer| Rohrer { k1: a.k1 + t.k1, k2: a.k2 + t.k2 };
        Self { insp: add(self.insp), exp: add(self.exp) }
    }
    /// True if linear and equal both ways (then the exact integrator applies).
    pub fn is_linear(&self) -> bool {
        self.insp == self.exp && self.insp.k2 == 0.0
    }
    /// The law for a driving pressure of sign `dp`.
    #[inline]
    pub fn branch(&self, dp: f64) -> &Rohrer {
        if dp >= 0.0 {
            &self.insp
        } else {
            &self.exp
        }
    }
    /// Pressure drop (Pa) at flow `q`.
    pub fn drop(&self, q: f64) -> f64 {
        self.branch(q).drop(q)
    }
    /// Smallest K1 of both branches (sets the stiffest time constant).
    pub fn k1_min(&self) -> f64 {
        self.insp.k1.min(self.exp.k1)
    }
    pub fn validate(&self, key: &str) -> Result<(), PatientError> {
        self.insp.validate(&format!("{key}.insp"))?;
        self.exp.validate(&format!("{key}.exp"))
    }
}

/// Endotracheal tube by inner diameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ett {
    Id6_0,
    Id6_5,
    Id7_0,
    Id7_5,
    Id8_0,
}

/// Pressure drop of the tubular part of uncompressed tubes at 30 L/min, Pa
/// (Futagawa et al. 2017, abstract: 651.6, 453.4, 336.5, 225.2, 179.0 Pa for
/// ID 6.0, 6.5, 7.0, 7.5, 8.0 mm).
pub const FUTAGAWA_DP30_PA: [(Ett, f64, f64); 5] = [
    (Ett::Id6_0, 6.0, 651.6),
    (Ett::Id6_5, 6.5, 453.4),
    (Ett::Id7_0, 7.0, 336.5),
    (Ett::Id7_5, 7.5, 225.2),
    (Ett::Id8_0, 8.0, 179.0),
];

/// Fit factors of `K1 q + K2 q²` to `ΔP30 (q/q30)^1.75` by least squares on
/// q ∈ [0, 1 L/s] (closed form of the 2×2 normal equations, docs/patients.md):
/// `K1 = 0.566499·ΔP30` per L/s, `K2 = 2.832493·ΔP30` per (L/s)².
pub const ETT_FIT_K1_PER_DP30: f64 = 0.566_498_6;
pub const ETT_FIT_K2_PER_DP30: f64 = 2.832_493_2;

impl Ett {
    /// By inner diameter in mm (6.0, 6.5, 7.0, 7.5, 8.0).
    pub fn from_id_mm(id: f64) -> Result<Self, PatientError> {
        FUTAGAWA_DP30_PA
            .iter()
            .find(|(_, d, _)| (d - id).abs() < 1e-9)
            .map(|(e, _, _)| *e)
            .ok_or_else(|| PatientError::param("patient.ett_id", id, "mm", "one of 6.0, 6.5, 7.0, 7.5, 8.0 mm"))
    }
    /// ΔP at 30 L/min, Pa (the cited datum).
    pub fn dp30(self) -> f64 {
        FUTAGAWA_DP30_PA.iter().find(|(e, _, _)| *e == self).map(|t| t.2).unwrap_or(f64::NAN)
    }
    /// Rohrer coefficients of the tube, SI.
    pub fn coefficients(self) -> Rohrer {
        let dp_hpa = units::to_hpa(self.dp30());
        Rohrer::from_clinical(ETT_FIT_K1_PER_DP30 * dp_hpa, ETT_FIT_K2_PER_DP30 * dp_hpa)
    }
}

/// Name of the tube of inner diameter `id` (m) as the table spells it
/// (`none` for 0).
pub fn tube_name(id: f64) -> String {
    if id <= 0.0 {
        "none".into()
    } else {
        format!("{:.1}", units::to_mm(id))
    }
}

/// The words of `lung.tube`: no tube, or the inner diameter in mm as
/// [`tube_name`] spells it (the variable table also takes the same numbers
/// spelled `7` or given as TOML numbers, [`crate::variables::Variable::set_string`]).
pub const TUBE_NAMES: [&str; 6] = ["none", "6.0", "6.5", "7.0", "7.5", "8.0"];

/// The inner diameter (m) of a tube named as in [`tube_name`].
pub fn parse_tube(s: &str) -> Result<f64, crate::params::UnknownName> {
    if s == "none" {
        return Ok(0.0);
    }
    match FUTAGAWA_DP30_PA.iter().find(|(_, d, _)| format!("{d:.1}") == s) {
        Some((_, d, _)) => Ok(units::mm(*d)),
        None => Err(crate::params::UnknownName { what: "tube", value: s.into(), allowed: TUBE_NAMES.to_vec() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_factors_solve_the_normal_equations() {
        // ∫₀¹ basis products: [1/3 1/4; 1/4 1/5] x = 2^1.75 [1/3.75; 1/4.75]
        let s = 2f64.powf(1.75);
        let (r1, r2) = (s / 3.75, s / 4.75);
        let det = 1.0 / 15.0 - 1.0 / 16.0;
        let a = (r1 / 5.0 - r2 / 4.0) / det;
        let b = (r2 / 3.0 - r1 / 4.0) / det;
        assert!((a - ETT_FIT_K1_PER_DP30).abs() < 1e-6, "{a}");
        assert!((b - ETT_FIT_K2_PER_DP30).abs() < 1e-6, "{b}");
    }

    #[test]
    fn flow_inverts_drop() {
        let r = Rohrer::from_clinical(3.0, 12.0);
        for dp in [-3000.0, -10.0, 0.0, 1e-3, 50.0, 2500.0] {
            let q = r.flow(dp);
            assert!((r.drop(q) - dp).abs() <= 1e-12 * dp.abs().max(1.0));
        }
    }
}
