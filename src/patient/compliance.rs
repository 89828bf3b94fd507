//! Elastic element of a compartment: linear (the paper's `C`) or the
//! sigmoid of Venegas, Harris and Simon 1998.
//!
//! The state of a compartment is its volume `V` (m³) above the resting
//! volume of the run's start (functional residual capacity at zero
//! recoil). The elastic recoil pressure is `P_el = g(V − V₀)` (Pa), where
//! `V₀` is the compartment's volume origin (0 at start; moved by a
//! mechanics change that keeps the recoil continuous, see
//! [`super::Continuity`]).
//! - Linear: `g(x) = x / C`, `C` in m³/Pa.
//! - Sigmoid: the curve `V(P) = a + b / (1 + e^{−(P−c)/d})` (V, a, b in m³;
//!   P, c, d in Pa; b > 0, d > 0), inverted on its open range `(a, a + b)`:
//!   `P(V) = c − d·ln(b/(V − a) − 1)`. Outside that range the recoil is
//!   undefined (the lung would be below its lower or above its upper
//!   asymptote); [`Compliance::pressure`] returns an error there, never NaN.

use serde::{Deserialize, Serialize};

use super::PatientError;
use crate::units;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Compliance {
    /// `V = C·P`, C in m³/Pa.
    Linear { c: f64 },
    /// `V = a + b/(1 + e^{−(P−c)/d})`, SI (m³, m³, Pa, Pa).
    Sigmoid { a: f64, b: f64, c: f64, d: f64 },
}

impl Compliance {
    /// Linear, from L/hPa.
    pub fn linear_l_per_hpa(c: f64) -> Self {
        Self::Linear { c: units::L_PER_HPA.to_si(c) }
    }
    /// Sigmoid from clinical units: a, b in L; c, d in hPa.
    pub fn sigmoid_clinical(a: f64, b: f64, c: f64, d: f64) -> Self {
        Self::Sigmoid { a: units::litre(a), b: units::litre(b), c: units::hpa(c), d: units::hpa(d) }
    }
    /// Volume (m³, relative to the origin) at recoil pressure `p` (Pa). Total.
    pub fn volume(&self, p: f64) -> f64 {
        match *self {
            Self::Linear { c } => c * p,
            Self::Sigmoid { a, b, c, d } => a + b / (1.0 + (-(p - c) / d).exp()),
        }
    }
    /// Recoil pressure (Pa) at volume `x` (m³, relative to the origin).
    /// Error (naming `key`) if `x` is outside the sigmoid's open range (a, a+b).
    pub fn pressure(&self, x: f64, key: &str) -> Result<f64, PatientError> {
        self.try_pressure(x).ok_or_else(|| self.outside(x, key))
    }
    /// The same without building an error: `None` outside (a, a+b).
    #[inline]
    pub fn try_pressure(&self, x: f64) -> Option<f64> {
        match *self {
            Self::Linear { c } => Some(x / c),
            Self::Sigmoid { a, b, c, d } => {
                let y = (x - a) / b; // in (0, 1)
                // b/(V − a) − 1 = (1 − y)/y
                (y > 0.0 && y < 1.0).then(|| c - d * ((1.0 - y) / y).ln())
            }
        }
    }
    /// `x` (m³, relative to the origin) lies where the recoil is defined
    /// (always for linear; inside (a, a+b) for the sigmoid), as
    /// [`Compliance::try_pressure`] decides it, without the logarithm.
    #[inline]
    pub fn contains(&self, x: f64) -> bool {
        match *self {
            Self::Linear { .. } => true,
            Self::Sigmoid { a, b, .. } => {
                let y = (x - a) / b;
                y > 0.0 && y < 1.0
            }
        }
    }
    /// The error for a volume `x` outside the range.
    #[cold]
    pub fn outside(&self, x: f64, key: &str) -> PatientError {
        let (lo, hi) = match *self {
            Self::Linear { .. } => (f64::NEG_INFINITY, f64::INFINITY),
            Self::Sigmoid { a, b, .. } => (a, a + b),
        };
        PatientError::OutsideCompliance {
            key: key.to_string(),
            volume_l: units::to_litre(x),
            lower_l: units::to_litre(lo),
            upper_l: units::to_litre(hi),
        }
    }
    /// Local compliance dV/dP (m³/Pa) at recoil pressure `p`.
    pub fn local(&self, p: f64) -> f64 {
        match *self {
            Self::Linear { c } => c,
            Self::Sigmoid { b, c, d, .. } => {
                let e = (-(p - c).abs() / d).exp(); // symmetric, no overflow
                b / d * e / ((1.0 + e) * (1.0 + e))
            }
        }
    }
    pub fn is_linear(&self) -> bool {
        matches!(self, Self::Linear { .. })
    }
    /// Check C > 0, or b > 0, d > 0 and all finite.
    pub fn validate(&self, key: &str) -> Result<(), PatientError> {
        match *self {
            Self::Linear { c } => {
                if !(c > 0.0 && c.is_finite()) {
                    return Err(PatientError::param(format!("{key}.compliance"), units::L_PER_HPA.from_si(c), "L/hPa", "C > 0 (finite)"));
                }
            }
            Self::Sigmoid { a, b, c, d } => {
                if !a.is_finite() {
                    return Err(PatientError::param(format!("{key}.sigmoid.a"), units::to_litre(a), "L", "finite"));
                }
                if !(b > 0.0 && b.is_finite()) {
                    return Err(PatientError::param(format!("{key}.sigmoid.b"), units::to_litre(b), "L", "b > 0 (finite)"));
                }
                if !c.is_finite() {
                    return Err(PatientError::param(format!("{key}.sigmoid.c"), units::to_hpa(c), "hPa", "finite"));
                }
                if !(d > 0.0 && d.is_finite()) {
                    return Err(PatientError::param(format!("{key}.sigmoid.d"), units::to_hpa(d), "hPa", "d > 0 (finite)"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigmoid_inverse_and_limits() {
        let s = Compliance::sigmoid_clinical(-0.2, 2.0, 15.0, 5.0);
        for p_hpa in [-20.0, 0.0, 5.0, 15.0, 30.0, 60.0] {
            let p = units::hpa(p_hpa);
            let v = s.volume(p);
            let back = s.pressure(v, "x").unwrap();
            assert!((back - p).abs() < 1e-6 * p.abs().max(100.0), "{p_hpa}: {back}");
        }
        assert!(s.pressure(units::litre(1.8), "x").is_err());
        assert!(s.pressure(units::litre(-0.2), "x").is_err());
        let e = s.pressure(units::litre(2.5), "patient.compartment[0]").unwrap_err();
        assert!(e.to_string().contains("patient.compartment[0]"), "{e}");
    }
}
