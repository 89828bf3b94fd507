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

impl DiscreteController {
    /// `u = C x + D e` for a compile-time order `N` (unrolled by the compiler).
    #[inline(always)]
    fn output_n<const N: usize>(&self, e: [f64; 2]) -> f64 {
        let mut u = self.d[0] * e[0] + self.d[1] * e[1];
        for i in 0..N {
            u += self.c[i] * self.x[i];
        }
        u
    }
    /// `x ← A x + B e` for a compile-time order `N`.
    #[inline(always)]
    fn update_n<const N: usize>(&mut self, e: [f64; 2]) {
        let mut next = [0.0; N];
        for (i, nx) in next.iter_mut().enumerate() {
            let mut s = self.b[i][0] * e[0] + self.b[i][1] * e[1];
            for j in 0..N {
                s += self.a[i][j] * self.x[j];
            }
            *nx = s;
        }
        self.x[..N].copy_from_slice(&next);
    }
}

/// Dispatch on the order to a monomorphized, unrolled body (orders 0…8).
macro_rules! by_order {
    ($self:ident, $f:ident, $e:expr) => {
        match $self.n {
            0 => $self.$f::<0>($e),
            1 => $self.$f::<1>($e),
            2 => $self.$f::<2>($e),
            3 => $self.$f::<3>($e),
            4 => $self.$f::<4>($e),
            5 => $self.$f::<5>($e),
            6 => $self.$f::<6>($e),
            7 => $self.$f::<7>($e),
            _ => $self.$f::<MAX_ORDER>($e),
        }
    };
}

impl Controller for DiscreteController {
    #[inline]
    fn output(&self, e: [f64; 2]) -> f64 {
        by_order!(self, output_n, e)
    }

    #[inline]
    fn update(&mut self, e: [f64; 2]) {
        by_order!(self, update_n, e)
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
    fn every_order_matches_a_plain_matrix_recursion() {
        for n in 0..=MAX_ORDER {
            let a: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| 0.1 / (1.0 + i as f64 + 2.0 * j as f64)).collect()).collect();
            let b: Vec<[f64; 2]> = (0..n).map(|i| [1.0 + i as f64, -0.5]).collect();
            let c: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
            let mut k = DiscreteController::new(&a, &b, &c, [0.2, -0.7], 1e-3).unwrap();
            let mut x = vec![0.0; n];
            for step in 0..20 {
                let e = [(step as f64).sin(), (0.3 * step as f64).cos()];
                let u_ref: f64 = 0.2 * e[0] - 0.7 * e[1] + (0..n).map(|i| c[i] * x[i]).sum::<f64>();
                assert!((k.output(e) - u_ref).abs() < 1e-12, "order {n}");
                k.update(e);
                x = (0..n).map(|i| b[i][0] * e[0] + b[i][1] * e[1] + (0..n).map(|j| a[i][j] * x[j]).sum::<f64>()).collect();
                assert!(k.state().iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-12));
            }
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
