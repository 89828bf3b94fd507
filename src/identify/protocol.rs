//! The identification protocol of section II-C: a pressure-controlled
//! ventilator profile as the bellow pressure, run on the virtual rig with
//! the virtual force and spring of (5) active.
//!
//! Training: PEEP 6 hPa, inspiratory pressure 10 → 22 hPa in 2 hPa steps, one
//! step per breath, then back down to 10 hPa in equal steps (13 breaths, the
//! paper's Fig. 4). Validation: a similar sequence of 12 breaths at the odd
//! levels 11 → 21 → 11 hPa, recorded in the same run right after training, as
//! in the paper ("measured in the same experiment and look similar").
//!
//! Timing defaults: 16 breaths/min (3.75 s per breath), inspiration 1.25 s
//! (I:E = 1:2), linear pressure rise over 0.15 s and fall over 0.10 s, 1 s of
//! PEEP before the first breath: 49.75 s of training data, 45 s of validation.

use crate::params::RigParams;
use crate::plant::Rig;
use crate::sim_rig::SimulatedRig;
use crate::units;

use super::{IdentifyError, Recording, Window};

/// A pressure-controlled ventilation profile p_bel(t). SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct VentilatorProfile {
    /// PEEP, Pa.
    pub peep: f64,
    /// Inspiratory pressure of each breath, Pa.
    pub p_insp: Vec<f64>,
    /// Breath period, s.
    pub period: f64,
    /// Inspiratory time (from the start of the rise), s.
    pub t_insp: f64,
    /// Linear rise time PEEP → p_insp, s.
    pub rise_time: f64,
    /// Linear fall time p_insp → PEEP, s.
    pub fall_time: f64,
    /// Time at PEEP before the first breath, s.
    pub lead_in: f64,
}

impl VentilatorProfile {
    /// The training profile of the paper: 10, 12, …, 22, 20, …, 10 hPa.
    pub fn training() -> Self {
        let up: Vec<f64> = (0..=6).map(|i| 10.0 + 2.0 * i as f64).collect();
        let down: Vec<f64> = (0..6).rev().map(|i| 10.0 + 2.0 * i as f64).collect();
        Self::with_levels_hpa(&[up, down].concat(), 1.0)
    }
    /// The validation profile: 12 breaths, 11, 13, …, 21, 21, …, 11 hPa.
    pub fn validation() -> Self {
        let up: Vec<f64> = (0..6).map(|i| 11.0 + 2.0 * i as f64).collect();
        let down: Vec<f64> = up.iter().rev().copied().collect();
        Self::with_levels_hpa(&[up, down].concat(), 0.0)
    }
    /// A profile with the default timing and the given levels (hPa).
    pub fn with_levels_hpa(levels: &[f64], lead_in: f64) -> Self {
        Self {
            peep: units::hpa(6.0),
            p_insp: levels.iter().map(|&p| units::hpa(p)).collect(),
            period: 60.0 / 16.0,
            t_insp: 1.25,
            rise_time: 0.15,
            fall_time: 0.10,
            lead_in,
        }
    }
    /// Total length, s.
    pub fn duration(&self) -> f64 {
        self.lead_in + self.period * self.p_insp.len() as f64
    }
    /// Check the timing (period > 0 follows from t_insp > 0, fall ≥ 0
    /// and t_insp + fall ≤ period; NaN fails every comparison).
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let ok = self.t_insp > 0.0
            && self.rise_time >= 0.0
            && self.fall_time >= 0.0
            && self.rise_time <= self.t_insp
            && self.t_insp + self.fall_time <= self.period
            && self.lead_in >= 0.0
            && self.peep.is_finite()
            && self.p_insp.iter().all(|p| p.is_finite());
        if ok {
            Ok(())
        } else {
            Err(IdentifyError::Options(format!(
                "ventilator timing not consistent: need 0 ≤ rise ≤ t_insp and t_insp + fall ≤ period ({self:?})"
            )))
        }
    }
    /// The bellow pressure at time `t` (s from the start of the profile), Pa.
    pub fn pressure(&self, t: f64) -> f64 {
        let tb = t - self.lead_in;
        if tb < 0.0 {
            return self.peep;
        }
        let i = (tb / self.period).floor() as usize;
        let Some(&p_i) = self.p_insp.get(i) else {
            return self.peep;
        };
        let tau = tb - i as f64 * self.period;
        let amp = p_i - self.peep;
        if tau < self.t_insp {
            self.peep + amp * ramp(tau, self.rise_time)
        } else {
            p_i - amp * ramp(tau - self.t_insp, self.fall_time)
        }
    }
}

/// The fraction done of a linear ramp of `duration` s, `x` s after its
/// start: x/duration, at most 1. A zero duration is a step: 1 from the
/// start on, also at x = 0 and at the rounding-negative x (−1 ulp) that
/// `t − i·period` gives just before some breath starts.
fn ramp(x: f64, duration: f64) -> f64 {
    if duration > 0.0 {
        (x / duration).min(1.0)
    } else {
        1.0
    }
}

/// The identification experiment on the virtual rig.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentificationExperiment {
    /// The rig; `virtual_enabled` is forced on (model (5)).
    pub rig: RigParams,
    /// Sample interval, s.
    pub ts: f64,
    pub training: VentilatorProfile,
    pub validation: VentilatorProfile,
}

impl Default for IdentificationExperiment {
    fn default() -> Self {
        Self {
            rig: RigParams { virtual_enabled: true, ..RigParams::default() },
            ts: 1e-3,
            training: VentilatorProfile::training(),
            validation: VentilatorProfile::validation(),
        }
    }
}

/// The record of one run of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentRecord {
    /// t (s), measured p_bel (Pa), u (the duty beyond the virtual terms: 0)
    /// and measured h (m), one sample per step.
    pub data: Recording,
    /// Training window (the 13-breath sweep, with its lead-in).
    pub train: Window,
    /// Validation window (the 12 breaths that follow).
    pub validation: Window,
}

impl IdentificationExperiment {
    /// Run training and validation profiles back to back on the virtual rig,
    /// starting at rest at the static equilibrium for PEEP (clamped into the
    /// stroke). At each step: read the sensors, record, apply the pressure.
    pub fn run(&self) -> Result<ExperimentRecord, IdentifyError> {
        self.training.validate()?;
        self.validation.validate()?;
        if !(self.ts > 0.0 && self.ts <= 0.1) {
            return Err(IdentifyError::Options(format!("sample interval {} s: need 0 < ts ≤ 0.1 s", self.ts)));
        }
        let params = RigParams { virtual_enabled: true, ..self.rig };
        let probe = Rig::new(params, self.ts, 0.0).map_err(|e| IdentifyError::Options(e.to_string()))?;
        let h0 = probe.equilibrium(0.0, self.training.peep).clamp(0.0, params.stroke);
        let mut rig = SimulatedRig::new(params, self.ts, h0).map_err(|e| IdentifyError::Options(e.to_string()))?;
        let t_train = self.training.duration();
        let t_total = t_train + self.validation.duration();
        let n = (t_total / self.ts).round() as usize + 1;
        let mut data = Recording {
            t: Vec::with_capacity(n),
            p_bel: Vec::with_capacity(n),
            h: Vec::with_capacity(n),
            u: Some(Vec::with_capacity(n)),
        };
        for i in 0..n {
            let t = i as f64 * self.ts;
            let p = if t < t_train { self.training.pressure(t) } else { self.validation.pressure(t - t_train) };
            let s = rig.sense(p);
            let u = 0.0;
            data.t.push(t);
            data.p_bel.push(s.p_bel_pa);
            data.h.push(s.h_m);
            if let Some(uv) = data.u.as_mut() {
                uv.push(u);
            }
            rig.apply(u, p);
        }
        let t_end = (n - 1) as f64 * self.ts;
        Ok(ExperimentRecord { data, train: Window::new(0.0, t_train), validation: Window::new(t_train, t_end) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_profile_has_the_papers_levels() {
        let p = VentilatorProfile::training();
        let hpa: Vec<f64> = p.p_insp.iter().map(|&x| units::to_hpa(x)).collect();
        assert_eq!(hpa, vec![10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 20.0, 18.0, 16.0, 14.0, 12.0, 10.0]);
        assert_eq!(VentilatorProfile::validation().p_insp.len(), 12);
        assert!((p.duration() - 49.75).abs() < 1e-12);
        // PEEP before, plateau during inspiration, PEEP in expiration
        assert_eq!(p.pressure(0.5), units::hpa(6.0));
        assert!((p.pressure(1.0 + 0.5) - units::hpa(10.0)).abs() < 1e-9);
        assert!((p.pressure(1.0 + 6.0 * p.period + 1.0) - units::hpa(22.0)).abs() < 1e-9);
        assert!((p.pressure(1.0 + 2.0) - units::hpa(6.0)).abs() < 1e-9);
        assert_eq!(p.pressure(1000.0), units::hpa(6.0));
        // rise halfway
        assert!((p.pressure(1.0 + 0.075) - units::hpa(8.0)).abs() < 1e-9);
    }

    /// The profile is a pressure between PEEP and its inspiratory levels at
    /// every instant, with zero rise and fall times (steps) too, also one
    /// ulp either side of each breath start, where `t − i·period` can come
    /// out at −1 ulp (here at 7/min: period 60/7 s, e.g. breath 3).
    #[test]
    fn a_step_profile_stays_between_peep_and_its_levels_at_every_breath_start() {
        let levels = [10.0, 14.0, 18.0, 22.0, 20.0, 16.0, 12.0];
        for lead_in in [0.0, 1.0] {
            let p = VentilatorProfile { period: 60.0 / 7.0, t_insp: 2.0, rise_time: 0.0, fall_time: 0.0, ..VentilatorProfile::with_levels_hpa(&levels, lead_in) };
            p.validate().unwrap();
            let (lo, hi) = (units::hpa(6.0), units::hpa(22.0));
            let mut negative_tau = 0;
            for n in 1..levels.len() {
                let x = lead_in + n as f64 * p.period;
                for t in [x.next_down(), x, x.next_up()] {
                    let tb = t - lead_in;
                    negative_tau += (tb - (tb / p.period).floor() * p.period < 0.0) as u32;
                    let v = p.pressure(t);
                    assert!((lo..=hi).contains(&v), "t = {t:?}: {v} Pa outside PEEP … the highest level");
                }
            }
            // the case this test is for occurs
            assert!(negative_tau > 0, "no breath start with t − i·period < 0 at lead-in {lead_in}");
        }
    }

    #[test]
    fn experiment_covers_the_stroke_and_stays_inside() {
        let exp = IdentificationExperiment {
            rig: RigParams { noise_h: 0.0, noise_p: 0.0, ..IdentificationExperiment::default().rig },
            ..Default::default()
        };
        let rec = exp.run().unwrap();
        let hmax = rec.data.h.iter().cloned().fold(f64::MIN, f64::max);
        let hmin = rec.data.h.iter().cloned().fold(f64::MAX, f64::min);
        assert!(hmax > 25e-3 && hmax <= 33e-3, "hmax {hmax}");
        assert!(hmin >= 0.0 && hmin < 3e-3, "hmin {hmin}");
        assert!((rec.train.t1 - 49.75).abs() < 1e-9);
        assert!(rec.validation.t1 > 94.0);
    }
}
