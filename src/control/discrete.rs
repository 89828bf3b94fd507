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

    /// The state of the loop at rest: a plate at rest has no flow error,
    /// and a constant height error ε holds the state still where
    /// `x = A x + B_h ε`, i.e. `x = w ε` with `w = (I − A)⁻¹ B_h` (the
    /// height column of B). ε is chosen so that `C x = u`: `x = u·w/(C w)`.
    /// With the paper's controller (slowest pole a lag of ≈ 80 s, no exact
    /// integrator) ε is a few µm: the plate is taken over where it rests and
    /// the state then moves by `B_h ε` per step. With an exact integrator
    /// (`I − A` singular) `w = (I − A + δI)⁻¹ B_h` with δ = [`SETTLE_LEAK`]
    /// points along the integrator's fixed direction (x = A x, ε → 0).
    /// Allocation-free (a fixed-size LU, the block beyond the order the
    /// identity): the runtime calls it in its control loop's first cycle.
    /// False (nothing changed) for a static gain or when `C w` vanishes.
    fn settle(&mut self, u: f64) -> bool {
        let n = self.n;
        if n == 0 || !u.is_finite() {
            return false;
        }
        let m = |leak: f64| {
            nalgebra::SMatrix::<f64, MAX_ORDER, MAX_ORDER>::from_fn(|i, j| {
                let a = if i < n && j < n { self.a[i][j] } else { 0.0 };
                f64::from(u8::from(i == j)) * (1.0 + leak) - a
            })
        };
        let bh = nalgebra::SVector::<f64, MAX_ORDER>::from_fn(|i, _| if i < n { self.b[i][super::H] } else { 0.0 });
        let Some(w) = m(0.0).lu().solve(&bh).or_else(|| m(SETTLE_LEAK).lu().solve(&bh)) else { return false };
        let cw: f64 = (0..n).map(|i| self.c[i] * w[i]).sum();
        let g = u / cw;
        if !(cw != 0.0 && g.is_finite() && (0..n).all(|i| (w[i] * g).is_finite())) {
            return false;
        }
        for i in 0..n {
            self.x[i] = w[i] * g;
        }
        true
    }
}

/// The leak δ that [`Controller::settle`] adds to a singular `I − A` (an
/// exact integrator) to find its fixed direction.
pub const SETTLE_LEAK: f64 = 1e-9;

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

    /// `settle(u)`, by hand. (a) an integrator beside a lag,
    /// A = [[1, 0.2], [0, 0.5]], C = [2, 1]: the fixed points x = A x have
    /// x₂ = 0, so x = (u/2, 0), and the output stays u at zero error;
    /// (b) two lags A = diag(0.9, 0.99), B_h = (1, 1), C = [1, 1]: the state
    /// held still by a constant height error ε is (ε/0.1, ε/0.01), output
    /// 110 ε = u, so x = (10, 100)·u/110, and with e = (ε, 0) it stays;
    /// (c) no state or C = 0 reaches no output: refused, state unchanged.
    #[test]
    fn settle_holds_the_output_with_the_least_moving_state() {
        let u = 0.077;
        let mut k = DiscreteController::new(&[vec![1.0, 0.2], vec![0.0, 0.5]], &[[1.0, 0.0], [0.0, 1.0]], &[2.0, 1.0], [0.3, 0.4], 1e-3).unwrap();
        assert!(k.settle(u));
        assert!((k.state()[0] - u / 2.0).abs() < 1e-15 && k.state()[1].abs() < 1e-15, "{:?}", k.state());
        for _ in 0..1000 {
            assert!((k.output([0.0; 2]) - u).abs() < 1e-14);
            k.update([0.0; 2]);
        }
        let mut k = DiscreteController::new(&[vec![0.9, 0.0], vec![0.0, 0.99]], &[[1.0, 0.5], [1.0, -2.0]], &[1.0, 1.0], [0.0; 2], 1e-3).unwrap();
        assert!(k.settle(u));
        let want = [10.0 * u / 110.0, 100.0 * u / 110.0];
        assert!(k.state().iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-14), "{:?} vs {want:?}", k.state());
        assert!((k.output([0.0; 2]) - u).abs() < 1e-15);
        let eps = u / 110.0;
        for _ in 0..100 {
            k.update([eps, 0.0]);
        }
        assert!(k.state().iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-13), "held by ε: {:?}", k.state());
        let mut g = DiscreteController::static_gain([1.0, 1.0], 1e-3);
        assert!(!g.settle(u));
        let mut z = DiscreteController::new(&[vec![1.0]], &[[1.0, 0.0]], &[0.0], [0.0; 2], 1e-3).unwrap();
        assert!(!z.settle(u));
        assert_eq!(z.state(), &[0.0]);
        assert!(!k.settle(f64::NAN));
        // (d) holding a duty of 0 is the loop at rest: the state goes to 0
        // (the driven state of (b) is not kept), and the output stays 0
        assert!(k.state().iter().any(|x| *x != 0.0));
        assert!(k.settle(0.0));
        assert_eq!(k.state(), &[0.0, 0.0]);
        assert_eq!(k.output([0.0; 2]), 0.0);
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
