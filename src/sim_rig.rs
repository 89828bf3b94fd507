//! The simulated test-lung hardware: the true mechanics ([`Rig`]) behind
//! the sensors and the actuator a real rig has, defined once and used by the
//! core's [`crate::closed_loop::ClosedLoop`], the runtime's `sim` backend and
//! `testlung bridge-sim` (docs/design.md §3).
//!
//! Per step k:
//! - [`SimulatedRig::sense`]`(p_aw)`: the true sensors of the rig's state at
//!   t_k plus this step's sensor errors — seeded Gaussian noise on each
//!   channel (σ from [`RigParams`]) and the flow sensor's constant zero
//!   offset. Pure: asking twice gives the same reading.
//! - [`SimulatedRig::apply`]`(u, p_aw)`: the actuator — the demand is
//!   saturated by [`saturate_duty`], passes the transport delay line of
//!   `delay_steps` steps, and the coil drives the plate over the step with the
//!   airway pressure on the bellow; then the next step's sensor errors are
//!   drawn.
//!
//! Noise draws: four standard normals per step in the fixed channel order
//! (p_aw, p_bel, flow, h) when any channel is noisy, none on a noise-free
//! rig, so equal seeds give equal runs on every path.

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::params::RigParams;
use crate::plant::{saturate_duty, Rig, RigError, Sensors, MAX_DELAY};

/// What one actuator step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigStep {
    /// Duty the coil received during the step (after saturation and delay).
    pub u_applied: f64,
    /// Whether the command was beyond the duty limit.
    pub saturated: bool,
}

/// The virtual rig with its sensors and actuator (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulatedRig {
    rig: Rig,
    rng: Xoshiro256PlusPlus,
    /// Sensor errors of the current step (noise draw + flow offset).
    errors: Sensors,
    /// Delay line of length `delay_steps + 1` (allocated once).
    delay: Vec<f64>,
    delay_pos: usize,
}

impl SimulatedRig {
    /// The rig of `params` at rest at height `h0` (m), step `ts` (s); the
    /// first step's sensor errors are drawn.
    pub fn new(params: RigParams, ts: f64, h0: f64) -> Result<Self, RigError> {
        if params.delay_steps as usize > MAX_DELAY {
            return Err(RigError::Delay(params.delay_steps));
        }
        let rig = Rig::new(params, ts, h0)?;
        let mut s = Self {
            rig,
            rng: Xoshiro256PlusPlus::seed_from_u64(params.seed),
            errors: Sensors::default(),
            delay: vec![0.0; params.delay_steps as usize + 1],
            delay_pos: 0,
        };
        s.errors = s.draw_errors();
        Ok(s)
    }

    /// The true mechanics.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
    /// The parameters.
    pub fn params(&self) -> &RigParams {
        self.rig.params()
    }
    /// True plate height, m.
    #[inline]
    pub fn height(&self) -> f64 {
        self.rig.height()
    }
    /// True flow into the test lung, m³/s.
    #[inline]
    pub fn flow(&self) -> f64 {
        self.rig.flow()
    }

    /// The sensors at the current step for the true airway pressure `p_aw`
    /// (Pa): true values plus this step's errors.
    #[inline]
    pub fn sense(&self, p_aw: f64) -> Sensors {
        self.rig.true_sensors(p_aw).plus(&self.errors)
    }

    /// Drive the plate over one step with the demand `u` (1 = +100 %) and
    /// the true airway pressure `p_aw` (Pa) on the bellow, then draw the
    /// next step's sensor errors.
    #[inline]
    pub fn apply(&mut self, u: f64, p_aw: f64) -> RigStep {
        let (u_sat, saturated) = saturate_duty(u, self.rig.params().duty_limit);
        // Transport delay: the command written now is applied `delay_steps` later.
        let len = self.delay.len();
        self.delay[self.delay_pos] = u_sat;
        self.delay_pos = if self.delay_pos + 1 == len { 0 } else { self.delay_pos + 1 };
        let u_applied = self.delay[self.delay_pos]; // the oldest entry: written `len − 1` steps ago
        self.rig.step(u_applied, p_aw);
        self.errors = self.draw_errors();
        RigStep { u_applied, saturated }
    }

    /// The rig has been holding the plate at rest before the first step:
    /// the transport delay line is filled with the duty that holds it under
    /// the airway pressure `p_aw` (Pa) ([`Rig::holding_duty`], saturated by
    /// [`saturate_duty`]), which is returned. Without it the line starts at
    /// zero duty and the plate falls for `delay_steps` steps (a coil that was
    /// off before t = 0, as on hardware at power-on). The plate does not move.
    pub fn hold_at_rest(&mut self, p_aw: f64) -> f64 {
        let (u, _) = saturate_duty(self.rig.holding_duty(p_aw), self.rig.params().duty_limit);
        self.delay.fill(u);
        u
    }

    /// Advance the sensor errors by one step without moving the plate (the
    /// ideal, mechanics-free mode of the closed loop).
    #[inline]
    pub fn hold(&mut self) {
        self.errors = self.draw_errors();
    }

    /// One step's sensor errors: the flow offset plus, when any channel is
    /// noisy, four normal draws scaled by each channel's σ.
    #[inline]
    fn draw_errors(&mut self) -> Sensors {
        let p = self.rig.params();
        let (np, nf, nh) = (p.noise_p, p.noise_flow, p.noise_h);
        let mut n = Sensors { flow_m3ps: p.flow_offset, ..Sensors::default() };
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
}

#[cfg(test)]
mod tests {

    /// A noise-free rig draws nothing (module doc): its generator stays
    /// where the seed put it, so stepping its sensor errors leaves the whole
    /// rig equal to a fresh one (a noisy rig's does not).
    #[test]
    fn a_noise_free_rig_draws_no_normals() {
        let quiet = RigParams { noise_p: 0.0, noise_flow: 0.0, noise_h: 0.0, flow_offset: 1e-6, ..RigParams::ideal() };
        let fresh = SimulatedRig::new(quiet, 1e-3, 0.01).unwrap();
        let mut r = fresh.clone();
        for _ in 0..10 {
            r.hold();
        }
        assert_eq!(r, fresh);
        let noisy = RigParams { noise_h: 1e-6, ..quiet };
        let fresh = SimulatedRig::new(noisy, 1e-3, 0.01).unwrap();
        let mut r = fresh.clone();
        r.hold();
        assert_ne!(r, fresh);
    }

    use super::*;

    #[test]
    fn saturation_and_delay() {
        let params = RigParams { delay_steps: 3, ..RigParams::ideal() };
        let mut rig = SimulatedRig::new(params, 1e-3, 0.0).unwrap();
        let s = rig.apply(2.0, 0.0);
        assert!(s.saturated);
        assert_eq!(s.u_applied, 0.0);
        rig.apply(0.1, 0.0);
        rig.apply(0.1, 0.0);
        let s = rig.apply(0.1, 0.0);
        assert_eq!(s.u_applied, 1.0); // the saturated first command, three steps late
        assert!(!s.saturated);
        // A NaN demand drives nothing and counts as saturated.
        let s = rig.apply(f64::NAN, 0.0);
        assert!(s.saturated);
        assert!(SimulatedRig::new(RigParams { delay_steps: 10_001, ..RigParams::ideal() }, 1e-3, 0.0).is_err());
        assert!(SimulatedRig::new(RigParams { delay_steps: 10_000, ..RigParams::ideal() }, 1e-3, 0.0).is_ok());
    }

    /// A rig that has held its plate before the run ([`SimulatedRig::hold_at_rest`])
    /// keeps it at rest through the delay line: the duty is the force balance
    /// of the equation of motion (plant.rs module doc) at rest,
    /// `K u = m g + k h0 − p A` (no virtual terms, no friction), and the
    /// plate, given that duty on, does not move; with the line at zero (no
    /// hold) it falls during the delay. With the virtual terms on, the plate
    /// stays at rest too; a holding duty beyond the limit is saturated.
    #[test]
    fn a_plate_held_before_the_run_stays_at_rest() {
        let params = RigParams { delay_steps: 3, virtual_enabled: false, friction: 0.0, noise_h: 0.0, noise_flow: 0.0, noise_p: 0.0, flow_offset: 0.0, ..RigParams::default() };
        let (h0, p) = (0.0166, 500.0);
        let pl = params.plant;
        let expect = (pl.mass * params.gravity + pl.stiffness * h0 - p * pl.area) / pl.force_per_duty();
        let mut rig = SimulatedRig::new(params, 1e-3, h0).unwrap();
        let mut cold = rig.clone();
        let u = rig.hold_at_rest(p);
        assert!((u - expect).abs() < 1e-12 * expect.abs(), "{u} vs {expect}");
        assert!(u > 0.0 && u < params.duty_limit, "the case holds within the limit");
        for _ in 0..50 {
            assert_eq!(rig.apply(u, p).u_applied, u);
            assert!((rig.height() - h0).abs() < 1e-12 && rig.flow().abs() < 1e-15, "h {} flow {}", rig.height(), rig.flow());
        }
        for _ in 0..3 {
            cold.apply(u, p);
        }
        assert!(cold.flow() < -1e-6, "a cold line lets the plate fall: {}", cold.flow());

        let virt = RigParams { virtual_enabled: true, ..params };
        let mut rig = SimulatedRig::new(virt, 1e-3, h0).unwrap();
        let u = rig.hold_at_rest(p);
        for _ in 0..50 {
            rig.apply(u, p);
        }
        assert!((rig.height() - h0).abs() < 1e-12, "virtual terms: h {}", rig.height());

        let weak = RigParams { duty_limit: 0.5 * expect, ..params };
        let mut rig = SimulatedRig::new(weak, 1e-3, h0).unwrap();
        assert_eq!(rig.hold_at_rest(p), weak.duty_limit);
    }

    #[test]
    fn zero_delay_applies_the_command_in_the_same_step() {
        let params = RigParams { delay_steps: 0, ..RigParams::ideal() };
        let mut rig = SimulatedRig::new(params, 1e-3, 0.0).unwrap();
        assert_eq!(rig.apply(0.3, 0.0).u_applied, 0.3);
        assert_eq!(rig.apply(-0.2, 0.0).u_applied, -0.2);
    }

    /// The configured noise is applied with its σ on each channel, with zero
    /// mean, independently between channels, on top of the flow offset; equal
    /// seeds give equal draws and another seed other draws (10⁵ samples).
    #[test]
    fn sensor_noise_statistics() {
        let params = RigParams {
            noise_p: 2.0,
            noise_flow: 5e-6,
            noise_h: 2e-5,
            flow_offset: 1e-6,
            seed: 7,
            ..RigParams::ideal()
        };
        let h0 = 0.0166;
        let p_aw = 500.0;
        let mut a = SimulatedRig::new(params, 1e-3, h0).unwrap();
        let mut b = SimulatedRig::new(params, 1e-3, h0).unwrap();
        let mut c = SimulatedRig::new(RigParams { seed: 8, ..params }, 1e-3, h0).unwrap();
        let n = 100_000;
        let mut sum = [0.0f64; 4];
        let mut sq = [0.0f64; 4];
        let mut cross = 0.0; // Σ z_flow·z_h, standardized
        let mut same_as_c = 0;
        for _ in 0..n {
            // Hold the plate still: zero duty at a pressure balanced by the spring
            // is not needed — compare against the rig's own true sensors.
            let truth = a.rig().true_sensors(p_aw);
            let x = a.sense(p_aw);
            assert_eq!(x, a.sense(p_aw), "sense is pure");
            assert_eq!(x, b.sense(p_aw), "same seed, same draws");
            if x == c.sense(p_aw) {
                same_as_c += 1;
            }
            let e = [x.p_aw_pa - truth.p_aw_pa, x.p_bel_pa - truth.p_bel_pa, x.flow_m3ps - truth.flow_m3ps, x.h_m - truth.h_m];
            for i in 0..4 {
                sum[i] += e[i];
                sq[i] += e[i] * e[i];
            }
            cross += ((e[2] - 1e-6) / 5e-6) * (e[3] / 2e-5);
            a.apply(0.0, p_aw);
            b.apply(0.0, p_aw);
            c.apply(0.0, p_aw);
        }
        assert_eq!(same_as_c, 0, "another seed must give other draws");
        let nf = n as f64;
        let want_mean = [0.0, 0.0, 1e-6, 0.0];
        let want_sd = [2.0, 2.0, 5e-6, 2e-5];
        for i in 0..4 {
            let mean = sum[i] / nf;
            let sd = (sq[i] / nf - mean * mean).sqrt();
            // Standard error of the mean σ/√n ≈ 0.0032σ; of σ ≈ σ/√(2n) ≈ 0.0022σ: 5 SE bounds.
            assert!((mean - want_mean[i]).abs() < 5.0 * want_sd[i] / nf.sqrt(), "channel {i}: mean {mean}");
            assert!((sd - want_sd[i]).abs() < 5.0 * want_sd[i] / (2.0 * nf).sqrt(), "channel {i}: σ {sd}");
        }
        // Independent channels: the sample correlation is O(1/√n).
        let rho = cross / nf;
        assert!(rho.abs() < 5.0 / nf.sqrt(), "flow/h correlation {rho}");
    }

    /// Each channel alone noisy gets its noise (and the others none): the
    /// "any channel noisy" rule must look at every channel.
    #[test]
    fn each_channel_alone_is_noisy_with_its_sigma() {
        for ch in 0..3 {
            let params = RigParams {
                noise_p: if ch == 0 { 1.0 } else { 0.0 },
                noise_flow: if ch == 1 { 1e-5 } else { 0.0 },
                noise_h: if ch == 2 { 1e-5 } else { 0.0 },
                ..RigParams::ideal()
            };
            let mut r = SimulatedRig::new(params, 1e-3, 0.01).unwrap();
            assert_eq!(r.params(), &params);
            let n = 2000;
            let mut sq = [0.0f64; 3];
            for _ in 0..n {
                let (t, s) = (r.rig().true_sensors(100.0), r.sense(100.0));
                let e = [s.p_aw_pa - t.p_aw_pa, s.flow_m3ps - t.flow_m3ps, s.h_m - t.h_m];
                for i in 0..3 {
                    sq[i] += e[i] * e[i];
                }
                r.apply(0.0, 100.0);
            }
            let sigma = [1.0, 1e-5, 1e-5];
            for i in 0..3 {
                let sd = (sq[i] / n as f64).sqrt();
                if i == ch {
                    assert!((sd / sigma[i] - 1.0).abs() < 0.1, "channel {ch} alone: σ {sd}");
                } else {
                    assert_eq!(sd, 0.0, "channel {i} must be exact when only {ch} is noisy");
                }
            }
        }
    }

    /// `hold` (the mechanics-free step) advances the sensor errors and
    /// leaves the plate where it is.
    #[test]
    fn hold_draws_new_errors_without_moving_the_plate() {
        let params = RigParams { noise_h: 1e-5, ..RigParams::ideal() };
        let mut r = SimulatedRig::new(params, 1e-3, 0.01).unwrap();
        let a = r.sense(0.0);
        r.hold();
        let b = r.sense(0.0);
        assert_ne!(a.h_m, b.h_m, "new errors");
        assert_eq!(r.height(), 0.01, "the plate did not move");
    }

    #[test]
    fn a_noise_free_rig_reads_the_truth_plus_the_offset() {
        let params = RigParams { flow_offset: 2e-6, ..RigParams::ideal() };
        let mut r = SimulatedRig::new(params, 1e-3, 0.01).unwrap();
        for _ in 0..10 {
            let t = r.rig().true_sensors(300.0);
            let s = r.sense(300.0);
            assert_eq!(s.h_m, t.h_m);
            assert_eq!(s.p_aw_pa, t.p_aw_pa);
            assert_eq!(s.flow_m3ps, t.flow_m3ps + 2e-6);
            r.apply(0.1, 300.0);
        }
    }
}
