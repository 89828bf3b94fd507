//! Whether the rig delivers the patient's tidal volume, breath by breath
//! (the fourth "cannot follow" criterion of docs/patients.md §12, next to
//! the end stop, the duty saturation and the flow-tracking monitor).
//!
//! The flow-tracking monitor compares |V̇* − V̇| with an absolute threshold
//! (0.1 L/s): for a small patient (a preterm's peak flow is ≈ 0.13 L/s) a
//! plate that sticks at every flow reversal loses a fifth of each breath
//! without that threshold ever being crossed. This monitor compares volumes.
//!
//! The reference volume V*(t) = ∫V̇* dt and the delivered volume
//! V(t) = ∫V̇ dt (true plate flow) are integrated as step means (Σ q·Ts, as
//! [`crate::metrics`]). Cycles are the reference volume's own: a cycle
//! starts at a valley of V*, a minimum followed by a rise of more than the
//! hysteresis h = max(`floor`, [`HYSTERESIS`] × the largest excursion of the
//! last [`MEMORY`] cycles). The volume is the integral of the flow, so the
//! reference flow's sensor noise (±0.02 L/s on the paper's lung at rest,
//! from the pressure sensor's) starts no cycle, and a valley less than
//! [`MIN_CYCLE`] after the cycle's start does not end it (a transient, such
//! as the flow spike of the paper's p_mus step at T_i + T_e, is not a
//! breath). The part before the first valley and the first cycle (whose
//! hysteresis came from the start-up) are not scored. Over each cycle:
//!
//!   ΔV* = max V* − min V*,  ΔV = max V − min V  (m³, over the cycle),
//!   error = (ΔV − ΔV*) / ΔV*  (fraction; negative = the rig delivered less).
//!
//! A cycle with ΔV* below `floor` (or zero) is not scored (an apnea, a flat
//! reference). A scored cycle fails when |ΔV − ΔV*| exceeds both
//! `limit` · ΔV* and `floor`: the error is then larger than the tolerance a
//! ventilator's own volume reading is judged by, so it would be mistaken
//! for the ventilator's.

use serde::{Deserialize, Serialize};

/// Hysteresis of a valley, a fraction of the largest excursion of the
/// last [`MEMORY`] cycles.
pub const HYSTERESIS: f64 = 0.2;

/// Cycles the hysteresis remembers (a small cycle does not shrink it for
/// the next ones at once).
pub const MEMORY: usize = 4;

/// The shortest cycle, s: a valley sooner after the cycle's start does
/// not end it. A breath of 240/min lasts 0.25 s.
pub const MIN_CYCLE: f64 = 0.25;

/// Extremes of V* and V over a stretch of steps, m³.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Span {
    ref_min: f64,
    ref_max: f64,
    rig_min: f64,
    rig_max: f64,
}

/// The smaller and the larger of two volumes as one compare-and-select
/// each (`f64::min`/`max` also order NaN, several instructions more per
/// call; the integrated volumes are finite while the loop's flows are,
/// and a non-finite flow already fails the run).
#[inline(always)]
fn lower(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}
#[inline(always)]
fn higher(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

impl Span {
    fn at(v_ref: f64, v_rig: f64) -> Self {
        Self { ref_min: v_ref, ref_max: v_ref, rig_min: v_rig, rig_max: v_rig }
    }
    #[inline]
    fn add(&mut self, v_ref: f64, v_rig: f64) {
        self.ref_min = lower(self.ref_min, v_ref);
        self.ref_max = higher(self.ref_max, v_ref);
        self.rig_min = lower(self.rig_min, v_rig);
        self.rig_max = higher(self.rig_max, v_rig);
    }
    fn merge(&mut self, o: &Span) {
        self.add(o.ref_min, o.rig_min);
        self.add(o.ref_max, o.rig_max);
    }
}

/// The per-cycle volume comparison (module doc). O(1) memory, a few
/// additions and comparisons per step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VolumeFollow {
    /// Relative tolerance (fraction) and absolute floor (m³).
    limit: f64,
    floor: f64,
    /// Step Ts, s, and the steps of [`MIN_CYCLE`].
    ts: f64,
    min_steps: u64,
    /// V* and V since the start, m³.
    v_ref: f64,
    v_rig: f64,
    /// The current cycle from its start up to the candidate valley, and
    /// from the candidate valley on (the next cycle's beginning if the
    /// valley is confirmed).
    cur: Span,
    tail: Span,
    /// Falling: looking for a valley (V* fell by more than h from its
    /// peak); the candidate valley's V* and the steps from the cycle's
    /// start to it.
    falling: bool,
    cand: f64,
    cand_age: u64,
    /// Rising: V*'s peak since the valley.
    peak: f64,
    /// Steps since the current cycle's start.
    age: u64,
    /// The excursions of the last [`MEMORY`] cycles, m³ (scored or not),
    /// and the hysteresis h they give.
    recent: [f64; MEMORY],
    h: f64,
    /// Valleys confirmed (counted up to 2): the current cycle is scored at
    /// its end from the second on.
    valleys: u8,
    /// The last scored cycle: its error (fraction) and whether it passed.
    last_error: f64,
    ok: bool,
    /// Cycles scored so far.
    cycles: u64,
}

impl VolumeFollow {
    /// A monitor with the relative tolerance `limit` (fraction), the floor
    /// `floor` (m³) and the step `ts` (s).
    pub fn new(limit: f64, floor: f64, ts: f64) -> Self {
        Self {
            limit,
            floor,
            ts,
            min_steps: (MIN_CYCLE / ts).round() as u64,
            v_ref: 0.0,
            v_rig: 0.0,
            cur: Span::at(0.0, 0.0),
            tail: Span::at(0.0, 0.0),
            falling: true,
            cand: 0.0,
            cand_age: 0,
            peak: 0.0,
            age: 0,
            recent: [0.0; MEMORY],
            h: floor,
            valleys: 0,
            last_error: 0.0,
            ok: true,
            cycles: 0,
        }
    }

    /// Add one step: the reference flow `q_ref` and the delivered flow
    /// `q` (m³/s, step means); the volumes after it belong to the cycle.
    #[inline]
    pub fn push(&mut self, q_ref: f64, q: f64) {
        self.v_ref += q_ref * self.ts;
        self.v_rig += q * self.ts;
        let (vr, vg) = (self.v_ref, self.v_rig);
        self.age += 1;
        if !self.falling {
            self.cur.add(vr, vg);
            self.peak = higher(self.peak, vr);
            if vr < self.peak - self.h {
                self.falling = true;
                (self.cand, self.cand_age, self.tail) = (vr, self.age, Span::at(vr, vg));
            }
        } else if vr < self.cand {
            // a deeper valley: what came since the old candidate is this cycle's
            self.cur.merge(&self.tail);
            (self.cand, self.cand_age, self.tail) = (vr, self.age, Span::at(vr, vg));
        } else {
            self.tail.add(vr, vg);
            if vr > self.cand + self.h {
                self.valley();
            }
        }
    }

    /// The candidate valley is confirmed (V* rose by more than h from it):
    /// the cycle before it ends there unless it is shorter than
    /// [`MIN_CYCLE`] (then it goes on through the valley).
    #[cold]
    fn valley(&mut self) {
        self.falling = false;
        self.peak = self.tail.ref_max;
        if self.valleys > 0 && self.cand_age < self.min_steps {
            self.cur.merge(&self.tail);
            return;
        }
        let want = self.cur.ref_max - self.cur.ref_min;
        let got = self.cur.rig_max - self.cur.rig_min;
        if self.valleys >= 2 && want > 0.0 && want >= self.floor {
            let miss = got - want;
            self.last_error = miss / want;
            self.ok = miss.abs() <= (self.limit * want).max(self.floor);
            self.cycles += 1;
        }
        if self.valleys > 0 {
            self.recent.rotate_right(1);
            self.recent[0] = want;
            let big = self.recent.iter().fold(0.0f64, |m, x| m.max(*x));
            self.h = (HYSTERESIS * big).max(self.floor);
        }
        self.valleys = self.valleys.saturating_add(1).min(2);
        self.cur = self.tail;
        self.age -= self.cand_age;
    }

    /// Whether the last scored cycle delivered its tidal volume within
    /// the tolerance (true before the first).
    pub fn ok(&self) -> bool {
        self.ok
    }
    /// The last scored cycle's (ΔV − ΔV*)/ΔV*, fraction (0 before the first).
    pub fn last_error(&self) -> f64 {
        self.last_error
    }
    /// Cycles scored so far.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Show the results so far in the sample `s` (`volume_ok`,
    /// `volume_error`, `volume_cycles`: as of the samples before it).
    #[inline]
    pub fn show(&self, s: &mut crate::closed_loop::Sample) {
        (s.volume_ok, s.volume_error, s.volume_cycles) = (self.ok, self.last_error, self.cycles);
    }
}

/// The criterion over a recorded trace (a `testlung run` log, whose loop
/// does not score it during the control cycle): fills each sample's
/// `volume_ok`, `volume_error` and `volume_cycles` as [`crate::closed_loop::ClosedLoop`]
/// does on-line (as of the samples before it), from its `flow_ref` and
/// `flow` (the log's flow: the true flow of a simulated rig, else the
/// measured one), with `monitor`'s tolerance and floor and the step `ts` (s).
pub fn annotate(trace: &mut [crate::closed_loop::Sample], monitor: &crate::params::MonitorParams, ts: f64) {
    let mut f = VolumeFollow::new(monitor.volume_error, monitor.volume_floor, ts);
    for s in trace.iter_mut() {
        f.show(s);
        f.push(s.flow_ref, s.flow);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recorded trace annotated after the fact carries the same results
    /// as the monitor fed on-line, and RigEvents counts them.
    #[test]
    fn a_recorded_trace_is_annotated_as_the_loop_would() {
        use crate::closed_loop::Sample;
        let mut trace: Vec<Sample> = (0..6_000)
            .map(|k| {
                let q = sine(0.13e-3, 1.0, k);
                Sample { t: k as f64 * TS, flow_ref: q, flow: 0.8 * q, tracking_ok: true, volume_ok: true, ..Sample::default() }
            })
            .collect();
        annotate(&mut trace, &crate::params::MonitorParams::default(), TS);
        let mut online = VolumeFollow::new(0.10, 0.5e-6, TS);
        for s in &trace {
            assert_eq!((s.volume_ok, s.volume_error, s.volume_cycles), (online.ok(), online.last_error(), online.cycles()));
            online.push(s.flow_ref, s.flow);
        }
        let e = crate::metrics::RigEvents::of(&trace, TS);
        // valleys at 0 … 5 s: cycles 1–2 … 4–5 s scored, each 20 % short
        assert_eq!((e.volume_cycles, e.volume_missed), (4, 4));
        assert!((e.volume_worst + 0.2).abs() < 1e-3 && !e.clean());
    }

    const TS: f64 = 1e-3;

    /// A sine flow of amplitude `a` (m³/s) and period `period` (s): its
    /// volume a·T/(2π)·(1 − cos 2πt/T) has its valleys at t = 0, T, 2T, …
    /// and the excursion 2a·T/(2π) per cycle.
    fn sine(a: f64, period: f64, k: usize) -> f64 {
        a * (2.0 * std::f64::consts::PI * k as f64 * TS / period).sin()
    }

    #[test]
    fn a_rig_delivering_a_fifth_less_fails_every_cycle_with_its_error() {
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        for k in 0..10_000 {
            let q = sine(0.13e-3, 1.0, k);
            m.push(q, 0.8 * q);
        }
        // valleys at 0, 1, …, 9 s: the cycles 1–2 … 8–9 s are scored (the
        // one from the start-up valley at 0 s is not)
        assert_eq!(m.cycles(), 8);
        assert!(!m.ok());
        assert!((m.last_error() + 0.2).abs() < 1e-3, "{}", m.last_error());
    }

    #[test]
    fn within_the_tolerance_or_the_floor_a_cycle_passes() {
        // 9 % less: inside 10 %
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        for k in 0..5_000 {
            let q = sine(0.5e-3, 1.0, k);
            m.push(q, 0.91 * q);
        }
        assert!(m.ok() && m.cycles() == 3, "{m:?}");
        assert!((m.last_error() + 0.09).abs() < 1e-3);
        // a 0.4 mL excursion is below the 0.5 mL floor: no cycle is scored
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        let a = 0.4e-6 * std::f64::consts::PI; // excursion 2a/(2π)·1 s = 0.4 mL
        for k in 0..5_000 {
            let q = sine(a, 1.0, k);
            m.push(q, 0.5 * q);
        }
        assert_eq!(m.cycles(), 0);
        assert!(m.ok());
        // 30 % less of a 1 mL excursion: 0.3 mL missing is under the 0.5 mL floor
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        let a = 1e-6 * std::f64::consts::PI;
        for k in 0..5_000 {
            let q = sine(a, 1.0, k);
            m.push(q, 0.7 * q);
        }
        assert_eq!(m.cycles(), 3);
        assert!(m.ok(), "{}", m.last_error());
        assert!((m.last_error() + 0.3).abs() < 1e-3);
    }

    #[test]
    fn a_lagging_rig_with_the_same_excursion_passes() {
        // the criterion is about volume, not timing: a 20 ms lag keeps it
        let mut m = VolumeFollow::new(0.01, 1e-9, TS);
        for k in 0..10_000 {
            m.push(sine(0.13e-3, 2.0, k), sine(0.13e-3, 2.0, k + 10_000 - 20));
        }
        // valleys at 0, 2, 4, 6, 8 s: 3 scored cycles
        assert_eq!(m.cycles(), 3);
        assert!(m.ok(), "{}", m.last_error());
        assert!(m.last_error().abs() < 0.01);
    }

    /// White noise of σ 0.02 L/s on the reference flow (the paper's lung at
    /// rest, from the pressure sensor's noise) on a 0.15 L breath every 4 s
    /// with a 2 s pause: one cycle per breath, the delivered volume scored
    /// against the noisy reference's excursion.
    #[test]
    fn reference_noise_and_short_dips_start_no_cycle() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        let breath = |k: usize| {
            let t = (k % 4000) as f64 * TS;
            // 1 s in at 0.15 L/s·π/2 peak (half-sine), 1 s out, 2 s pause
            let a = 0.15e-3 * std::f64::consts::PI / 2.0;
            if t < 1.0 {
                a * (std::f64::consts::PI * t).sin()
            } else if t < 2.0 {
                -a * (std::f64::consts::PI * (t - 1.0)).sin()
            } else if (2.5..2.52).contains(&t) {
                // a 20 ms spike of −0.2 L/s in the pause (0.4 mL out, and back)
                -0.2e-3
            } else if (2.52..2.54).contains(&t) {
                0.2e-3
            } else {
                0.0
            }
        };
        for k in 0..40_000 {
            let n: f64 = rng.sample::<f64, _>(rand_distr::StandardNormal) * 0.02e-3;
            let q = breath(k);
            m.push(q + n, q);
        }
        // 10 breaths: valleys at 0, 4, …, 36 s; scored from the third: 8
        assert_eq!(m.cycles(), 8, "{m:?}");
        assert!(m.ok(), "{}", m.last_error());
        // the delivered excursion is the noise-free 0.15 L; the noisy
        // reference's is within a few mL of it
        assert!(m.last_error().abs() < 0.03, "{}", m.last_error());
    }

    /// A dip of 3 mL within 0.1 s of a breath's start (a double breath
    /// closer than MIN_CYCLE to the valley before it: the expiration ends
    /// at the next breath's start, no pause) does not split the cycle.
    #[test]
    fn a_valley_closer_than_the_shortest_cycle_does_not_end_it() {
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        for k in 0..12_000 {
            let t = (k % 2000) as f64 * TS;
            let q = if t < 0.05 {
                0.06e-3 // 3 mL in
            } else if t < 0.10 {
                -0.06e-3 // and out again
            } else if t < 0.6 {
                0.02e-3 // 10 mL in
            } else {
                -10e-6 / 1.4 // 10 mL out until the next start
            };
            m.push(q, q);
        }
        // one cycle per 2 s: valleys at 0, 2, …, 10 s (the one at 0.10 s
        // after each is too close to it); scored from the third: 4
        assert_eq!(m.cycles(), 4, "{m:?}");
        assert!(m.ok() && m.last_error().abs() < 1e-12);
    }

    #[test]
    fn a_rig_delivering_more_fails_with_a_positive_error() {
        let mut m = VolumeFollow::new(0.10, 0.5e-6, TS);
        for k in 0..4_000 {
            let q = sine(0.3e-3, 1.0, k);
            m.push(q, 1.25 * q);
        }
        assert!(!m.ok());
        assert!((m.last_error() - 0.25).abs() < 1e-3);
    }
}
