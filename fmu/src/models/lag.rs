//! Lag: a first-order lag, the smallest model of the FMI layer — it exists
//! to prove that the layer is model-agnostic (its own table, its own
//! `.fmu`, nothing shared with TestLung but the layer).
//!
//! Continuous model: τ·ẏ = K·u − y. On the grid t_k = t_start + k·Ts with
//! the input held over each tick (zero-order hold), the exact
//! discretization is
//!
//! y_{k+1} = a·y_k + (1 − a)·K·u_k,  a = e^(−Ts/τ),
//!
//! so from rest with a constant input, y(t_k) = K·u·(1 − e^(−t_k/τ)) at
//! every grid point. `1 − a` is computed as `−expm1(−Ts/τ)` (no
//! cancellation for Ts ≪ τ).
//!
//! Variables: input `u`, outputs `y` and `k` (ticks done, Integer),
//! parameters `tau` (s, tunable), `gain` (tunable), `y_start` (fixed) and
//! `ts` (s, fixed).

use std::path::Path;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use testlung::units;

use crate::fmi2::Causality::{Input, Output, Parameter};
use crate::fmi2::Variability::{Continuous, Discrete, Fixed, Tunable};
use crate::fmi2::{DefaultExperiment, Interface, Model, ModelError, ModelInfo, Variable};

/// The lag's state and parameters (SI: s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lag {
    pub u: f64,
    pub y: f64,
    pub tau: f64,
    pub gain: f64,
    pub y_start: f64,
    pub ts: f64,
    pub k: u64,
}

impl Default for Lag {
    fn default() -> Self {
        Lag { u: 0.0, y: 0.0, tau: 1.0, gain: 1.0, y_start: 0.0, ts: 0.01, k: 0 }
    }
}

/// The variable table.
pub fn variables() -> Vec<Variable<Lag>> {
    type V = Variable<Lag>;
    vec![
        V::real("u", 0, Input, Continuous, |m, _| Ok(m.u), Some(|m, _, x| {
            m.u = x;
            Ok(())
        }))
            .range(-1e12, 1e12)
            .describe("Input u"),
        V::real("y", 1, Output, Continuous, |m, _| Ok(m.y), None).describe("Output y (lags K·u by τ)"),
        V::integer("k", 2, Output, Discrete, |m, _| Ok(m.k.min(i32::MAX as u64) as i32), None)
            .range(0.0, i32::MAX as f64)
            .describe("Control ticks done since the start"),
        V::real("tau", 10, Parameter, Tunable, |m, _| Ok(m.tau), Some(|m, _, x| {
            m.tau = x;
            Ok(())
        }))
            .unit(units::SECOND)
            .range(1e-6, 1e6)
            .describe("Time constant τ"),
        V::real("gain", 11, Parameter, Tunable, |m, _| Ok(m.gain), Some(|m, _, x| {
            m.gain = x;
            Ok(())
        }))
            .range(-1e6, 1e6)
            .describe("Static gain K"),
        V::real("y_start", 12, Parameter, Fixed, |m, _| Ok(m.y_start), Some(|m, _, x| {
            m.y_start = x;
            Ok(())
        }))
            .range(-1e12, 1e12)
            .describe("Output at the start"),
        V::real("ts", 13, Parameter, Fixed, |m, _| Ok(m.ts), Some(|m, _, x| {
            m.ts = x;
            Ok(())
        }))
            .unit(units::SECOND)
            .range(1e-6, 10.0)
            .describe("Control step Ts"),
    ]
}

impl Model for Lag {
    const IDENTIFIER: &'static str = "Lag";

    fn info() -> ModelInfo {
        let d = Lag::default();
        ModelInfo {
            description: "First-order lag tau*dy/dt = K*u - y, discretized exactly (zero-order hold) on its own grid",
            log_events: "Initialization and parameter changes during the run",
            default_experiment: DefaultExperiment { start: 0.0, stop: 10.0, step: d.ts },
            doc_title: "Lag — a first-order lag FMU (test model of the FMI layer)",
            doc_body: "<p>τ·dy/dt = K·u − y, discretized exactly with the input held over each control step Ts: \
y<sub>k+1</sub> = a·y<sub>k</sub> + (1 − a)·K·u<sub>k</sub>, a = e<sup>−Ts/τ</sup>. The time rule is the layer's \
(ticks to the grid point nearest to the master's time).</p>\n"
                .into(),
            resources_readme: "Lag FMU resources (none are used).\n",
        }
    }

    #[inline]
    fn interface() -> &'static Interface<Self> {
        static I: OnceLock<Interface<Lag>> = OnceLock::new();
        I.get_or_init(|| Interface::new(variables()))
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, ModelError> {
        Ok(Lag::default())
    }

    fn ts(&self) -> f64 {
        self.ts
    }

    fn ticks(&self) -> u64 {
        self.k
    }

    fn step_to(&mut self, k_end: u64) -> Result<(), ModelError> {
        let x = -self.ts / self.tau;
        let (a, b) = (x.exp(), -x.exp_m1());
        let drive = b * self.gain * self.u;
        while self.k < k_end {
            self.y = a * self.y + drive;
            self.k += 1;
        }
        if self.y.is_finite() {
            Ok(())
        } else {
            Err(ModelError::NonFinite)
        }
    }

    fn exit_initialization(&mut self, _env: &mut crate::fmi2::Env) -> Result<(), ModelError> {
        self.y = self.y_start;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::types::Status;
    use crate::fmi2::{Instance, Model};

    type I = Instance<Lag>;

    fn vr(name: &str) -> u32 {
        Lag::interface().by_name(name).map(|v| v.vr).unwrap()
    }

    /// An instance with u = 1.5, τ = 0.5 s, K = 2, Ts = 10 ms, initialized at t = 0.
    fn running() -> I {
        let mut i = I::new("lag", true, None).unwrap();
        assert_eq!(i.set::<f64>(&[vr("u"), vr("tau"), vr("gain"), vr("ts")], &[1.5, 0.5, 2.0, 0.01]), Status::Ok);
        i.setup_experiment(0.0, None);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
        i
    }

    fn y(i: &mut I) -> f64 {
        let mut out = [0.0];
        assert_eq!(i.get::<f64>(&[vr("y")], &mut out), Status::Ok);
        out[0]
    }

    #[test]
    fn table_is_sound() {
        Lag::interface().check().unwrap();
    }

    /// Step response at the grid points against the closed form K·u·(1 − e^(−t/τ)).
    #[test]
    fn step_response_is_the_closed_form_at_the_grid_points() {
        let mut i = running();
        assert_eq!(y(&mut i), 0.0);
        for k in 0..500u32 {
            assert_eq!(i.do_step(k as f64 * 0.01, 0.01), Status::Ok);
            let t = (k + 1) as f64 * 0.01;
            let exact = 2.0 * 1.5 * (1.0 - (-t / 0.5).exp());
            assert!((y(&mut i) - exact).abs() < 1e-12, "t = {t}: {} vs {exact}", y(&mut i));
        }
    }

    /// Off-grid communication steps: at each communication point τ the
    /// output is that of the grid point nearest to τ.
    #[test]
    fn off_grid_points_show_the_nearest_tick() {
        let mut i = running();
        let mut t = 0.0;
        let mut k_out = [0];
        for _ in 0..300 {
            assert_eq!(i.do_step(t, 0.0037), Status::Ok);
            t += 0.0037;
            let g = (t / 0.01).round();
            assert_eq!(i.get::<i32>(&[vr("k")], &mut k_out), Status::Ok);
            assert_eq!(k_out[0] as f64, g);
            let exact = 3.0 * (1.0 - (-g * 0.01 / 0.5).exp());
            assert!((y(&mut i) - exact).abs() < 1e-12);
        }
    }

    /// τ is tunable: after a change the next tick uses a' = e^(−Ts/τ').
    #[test]
    fn tunable_tau_applies_at_the_next_tick() {
        let mut i = running();
        for k in 0..10 {
            i.do_step(k as f64 * 0.01, 0.01);
        }
        let y0 = y(&mut i);
        assert_eq!(i.set::<f64>(&[vr("tau")], &[2.0]), Status::Ok);
        assert!(i.take_messages().iter().any(|m| m.text.contains("tunable parameter tau set")));
        i.do_step(0.1, 0.01);
        let a = (-0.01f64 / 2.0).exp();
        assert!((y(&mut i) - (a * y0 + (1.0 - a) * 3.0)).abs() < 1e-14);
    }

    #[test]
    fn bad_values_are_refused_with_the_range() {
        let mut i = running();
        assert_eq!(i.set::<f64>(&[vr("tau")], &[-1.0]), Status::Error);
        assert_eq!(i.set::<f64>(&[vr("tau")], &[f64::NAN]), Status::Error);
        assert_eq!(i.set::<f64>(&[vr("ts")], &[0.02]), Status::Error); // fixed, after init
        assert_eq!(i.set::<f64>(&[vr("y")], &[1.0]), Status::Error); // output
        assert_eq!(i.set::<i32>(&[vr("k")], &[1]), Status::Error); // output
        assert_eq!(i.get::<f64>(&[77], &mut [0.0]), Status::Error);
        assert_eq!(i.get::<bool>(&[vr("y")], &mut [false]), Status::Error);
        let m: Vec<String> = i.take_messages().into_iter().map(|m| m.text).collect();
        let has = |s: &str| m.iter().any(|t| t.contains(s));
        assert!(has("fmi2SetReal: tau = -1 s is out of range: allowed 0.000001 … 1000000 s"), "{m:?}");
        assert!(has("tau = NaN s is out of range"), "{m:?}");
        assert!(has("`ts` is a fixed parameter"), "{m:?}");
        assert!(has("`y` is an output and cannot be set"), "{m:?}");
        assert!(has("`k` is an output"), "{m:?}");
        assert!(has("fmi2GetReal: unknown value reference 77"), "{m:?}");
        assert!(has("value reference 1 is `y`, a Real variable, not Boolean"), "{m:?}");
        // the instance still works and tau kept its value
        assert_eq!(i.do_step(0.0, 0.01), Status::Ok);
        assert!((y(&mut i) - 3.0 * (1.0 - (-0.01f64 / 0.5).exp())).abs() < 1e-12);
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut i = running();
        for k in 0..50 {
            i.do_step(k as f64 * 0.01, 0.01);
        }
        let snap = i.snapshot().unwrap();
        let bytes = I::serialize(&snap).unwrap();
        assert_eq!(I::deserialize(&bytes).unwrap(), snap);
        let mut bad = bytes.clone();
        let n = bad.len();
        bad[n - 3] ^= 1;
        assert!(I::deserialize(&bad).unwrap_err().to_string().contains("checksum"));
        // a TestLung state is not a Lag state
        let mut tl = Instance::<crate::models::test_lung::TestLung>::new("tl", false, None).unwrap();
        let tl_bytes = Instance::<crate::models::test_lung::TestLung>::serialize(&tl.snapshot().unwrap()).unwrap();
        assert!(I::deserialize(&tl_bytes).unwrap_err().to_string().contains("different interface"));
        for k in 50..60 {
            i.do_step(k as f64 * 0.01, 0.01);
        }
        let y_direct = y(&mut i);
        i.restore(&snap);
        for k in 50..60 {
            i.do_step(k as f64 * 0.01, 0.01);
        }
        assert_eq!(y(&mut i).to_bits(), y_direct.to_bits());
    }

    #[test]
    fn y_start_sets_the_initial_output() {
        let mut i = I::new("lag", false, None).unwrap();
        assert_eq!(i.set::<f64>(&[vr("y_start"), vr("u")], &[4.0, 0.0]), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
        assert_eq!(y(&mut i), 4.0);
        i.do_step(0.0, 1.0); // 100 ticks of decay towards 0 with τ = 1 s
        assert!((y(&mut i) - 4.0 * (-1.0f64).exp()).abs() < 1e-12);
    }
}
