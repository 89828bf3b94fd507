//! The sampled state-space controller run in the closed loop.
//!
//! `x[k+1] = A x[k] + B e[k]`, `u[k] = C x[k] + D e[k]`, with `e = r − y`
//! (h in m, flow in m³/s) and `u` the duty. Storage is fixed-size (order up
//! to [`MAX_ORDER`]) so a step allocates nothing and the compiler can unroll.

use serde::{Deserialize, Serialize};

use super::Controller;

/// Largest controller order the sampled form holds.
pub const MAX_ORDER: usize = 8;

/// A discrete-time controller with two error inputs and one duty output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscreteController {
    n: usize,
    a: [[f64; MAX_ORDER]; MAX_ORDER],
    b: [[f64; 2]; MAX_ORDER],
    c: [f64; MAX_ORDER],
    d: [f64; 2],
    x: [f64; MAX_ORDER],
    /// Sample time, s.
    pub ts: f64,
}

/// Error building a sampled controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscreteError {
    #[error("controller order {0} exceeds the supported maximum of {MAX_ORDER}")]
    TooLarge(usize),
    #[error("controller matrices have inconsistent sizes: {0}")]
    Shape(String),
    #[error("controller matrix {0} contains a non-finite number")]
    NonFinite(&'static str),
}

impl DiscreteController {
    /// Build from row-major matrices: `a` n×n, `b` n×2, `c` 1×n, `d` 1×2.
    pub fn new(a: &[Vec<f64>], b: &[[f64; 2]], c: &[f64], d: [f64; 2], ts: f64) -> Result<Self, DiscreteError> {
        let n = a.len();
        if n > MAX_ORDER {
            return Err(DiscreteError::TooLarge(n));
        }
        if b.len() != n || c.len() != n || a.iter().any(|r| r.len() != n) {
            return Err(DiscreteError::Shape(format!(
                "A has {n} rows, B {} rows, C {} columns",
                b.len(),
                c.len()
            )));
        }
        let mut s = Self { n, a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [[0.0; 2]; MAX_ORDER], c: [0.0; MAX_ORDER], d, x: [0.0; MAX_ORDER], ts };
        for i in 0..n {
            for j in 0..n {
                s.a[i][j] = a[i][j];
            }
            s.b[i] = b[i];
            s.c[i] = c[i];
        }
        if s.a.iter().flatten().any(|v| !v.is_finite()) {
            return Err(DiscreteError::NonFinite("A"));
        }
        if s.b.iter().flatten().any(|v| !v.is_finite()) {
            return Err(DiscreteError::NonFinite("B"));
        }
        if s.c.iter().any(|v| !v.is_finite()) {
            return Err(DiscreteError::NonFinite("C"));
        }
        if s.d.iter().any(|v| !v.is_finite()) {
            return Err(DiscreteError::NonFinite("D"));
        }
        Ok(s)
    }

    /// A static gain controller (no state): `u = d·e`.
    pub fn static_gain(d: [f64; 2], ts: f64) -> Self {
        Self { n: 0, a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [[0.0; 2]; MAX_ORDER], c: [0.0; MAX_ORDER], d, x: [0.0; MAX_ORDER], ts }
    }

    /// Controller order (number of states).
    pub fn order(&self) -> usize {
        self.n
    }

    /// Matrices as row-major vectors: (A, B, C, D).
    pub fn matrices(&self) -> (Vec<Vec<f64>>, Vec<[f64; 2]>, Vec<f64>, [f64; 2]) {
        let n = self.n;
        (
            (0..n).map(|i| self.a[i][..n].to_vec()).collect(),
            self.b[..n].to_vec(),
            self.c[..n].to_vec(),
            self.d,
        )
    }

    /// Current state vector.
    pub fn state(&self) -> &[f64] {
        &self.x[..self.n]
    }
}

impl Controller for DiscreteController {
    #[inline]
    fn output(&self, e: [f64; 2]) -> f64 {
        let mut u = self.d[0] * e[0] + self.d[1] * e[1];
        for i in 0..self.n.min(MAX_ORDER) {
            u += self.c[i] * self.x[i];
        }
        u
    }

    #[inline]
    fn update(&mut self, e: [f64; 2]) {
        let n = self.n.min(MAX_ORDER);
        let mut next = [0.0; MAX_ORDER];
        for i in 0..n {
            let mut s = self.b[i][0] * e[0] + self.b[i][1] * e[1];
            for j in 0..n {
                s += self.a[i][j] * self.x[j];
            }
            next[i] = s;
        }
        self.x = next;
    }

    fn reset(&mut self) {
        self.x = [0.0; MAX_ORDER];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_matches_recursion() {
        // x+ = 0.5 x + e_h ; u = 2 x + 0.1 e_f
        let mut k = DiscreteController::new(&[vec![0.5]], &[[1.0, 0.0]], &[2.0], [0.0, 0.1], 1e-3).unwrap();
        let mut x = 0.0;
        for step in 0..10 {
            let e = [1.0, step as f64];
            let u = k.output(e);
            assert_eq!(u, 2.0 * x + 0.1 * step as f64);
            k.update(e);
            x = 0.5 * x + 1.0;
        }
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(matches!(
            DiscreteController::new(&[vec![0.5, 0.1]], &[[1.0, 0.0]], &[2.0], [0.0; 2], 1e-3),
            Err(DiscreteError::Shape(_))
        ));
        let big: Vec<Vec<f64>> = vec![vec![0.0; 9]; 9];
        assert!(matches!(
            DiscreteController::new(&big, &[[0.0; 2]; 9], &[0.0; 9], [0.0; 2], 1e-3),
            Err(DiscreteError::TooLarge(9))
        ));
        assert!(matches!(
            DiscreteController::new(&[vec![f64::NAN]], &[[1.0, 0.0]], &[2.0], [0.0; 2], 1e-3),
            Err(DiscreteError::NonFinite("A"))
        ));
    }
}
