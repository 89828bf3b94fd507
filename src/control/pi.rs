//! The paper's baseline: a PI controller on the flow error alone.
//!
//! `u = Kp·e_flow + Ki·∫e_flow dt` (forward-Euler integral). It ignores the
//! height error, so the plate drifts — which is exactly why the paper
//! discarded it (section IV); it is here for comparison.

use serde::{Deserialize, Serialize};

use super::{Controller, FLOW};

/// PI flow controller. Gains in SI: `kp` duty per m³/s, `ki` duty per m³.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PiController {
    pub kp: f64,
    pub ki: f64,
    /// Sample time, s.
    pub ts: f64,
    integral: f64,
}

impl PiController {
    pub fn new(kp: f64, ki: f64, ts: f64) -> Self {
        Self { kp, ki, ts, integral: 0.0 }
    }
}

impl Controller for PiController {
    #[inline]
    fn output(&self, e: [f64; 2]) -> f64 {
        self.kp * e[FLOW] + self.ki * self.integral
    }
    #[inline]
    fn update(&mut self, e: [f64; 2]) {
        self.integral += e[FLOW] * self.ts;
    }
    fn reset(&mut self) {
        self.integral = 0.0;
    }
    /// At zero flow error the output is `Ki·∫e`: the integral `u/Ki`.
    fn settle(&mut self, u: f64) -> bool {
        let integral = u / self.ki;
        if !integral.is_finite() {
            return false;
        }
        self.integral = integral;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_flow_error_only() {
        let mut c = PiController::new(2.0, 10.0, 0.1);
        assert_eq!(c.output([5.0, 1.0]), 2.0);
        c.update([5.0, 1.0]);
        assert!((c.output([123.0, 0.0]) - 1.0).abs() < 1e-12); // 10 * 0.1
        c.reset();
        assert_eq!(c.output([0.0, 0.0]), 0.0);
        // settled to hold 0.3 at zero flow error: Ki·∫e = 0.3, and it stays
        // (the height error is ignored)
        assert!(c.settle(0.3));
        for _ in 0..10 {
            assert!((c.output([7.0, 0.0]) - 0.3).abs() < 1e-15);
            c.update([7.0, 0.0]);
        }
        assert!(!PiController::new(1.0, 0.0, 0.1).settle(0.3), "no integral: nothing holds the duty");
    }
}
