//! The p_mus gate: drops the excursions of a noisy p_mus that never reach a
//! depth, before the effort rules see them (docs/ventilation.md § Efforts,
//! "A noisy p_mus").
//!
//! The effort rules start an effort at the first sample with p_mus below
//! −`effort_onset`; on a recorded p_mus (an oesophageal-pressure estimate)
//! every dip of the noise at rest is such a sample. The gate holds the
//! samples of an excursion below −`effort_onset` until it is decided: when
//! p_mus goes below −`depth` the excursion is an effort and its samples pass
//! unchanged (its onset is the excursion's first sample, as without the
//! gate); when it returns to ≥ −`effort_onset` first it was noise and its
//! samples pass with p_mus raised to −`effort_onset` (at rest for the rules).
//! An excursion held longer than `max_hold` samples passes unchanged; at the
//! end of the trace one still undecided is noise. Samples leave in order, each with
//! the tag it came with (e.g. its line in a file); the memory is the longest
//! undecided excursion, at most `max_hold` samples.
//!
//! A real effort whose start the noise crosses back and forth loses the
//! shallow runs before the one that reaches the depth: its onset is the last
//! crossing of −`effort_onset` before it, later than the true start by the
//! time p_mus takes to rise above the noise there.

use std::collections::VecDeque;

use super::analyzer::VentSample;

/// Undecided excursions longer than this pass unchanged, samples (10 s at 1 kHz).
pub const MAX_HOLD: usize = 10_000;

/// The gate; `T` is the tag a sample travels with.
#[derive(Debug, Clone, PartialEq)]
pub struct PmusGate<T> {
    /// −p_mus above which a sample is at rest for the rules, Pa (`effort_onset`).
    onset: f64,
    /// Depth an excursion must reach to be an effort, Pa (> `onset`).
    depth: f64,
    max_hold: usize,
    held: VecDeque<(VentSample, T)>,
    /// Inside an excursion decided to be an effort (passing until it ends).
    deep: bool,
    /// Excursions dropped as noise so far.
    dropped: u64,
}

impl<T> PmusGate<T> {
    /// A gate for `effort_onset` and `depth` (Pa, 0 ≤ onset < depth, finite).
    pub fn new(onset: f64, depth: f64, max_hold: usize) -> Result<Self, String> {
        if !(onset >= 0.0 && depth > onset && depth.is_finite() && max_hold > 0) {
            return Err(format!("the p_mus gate needs 0 ≤ effort_onset < depth (finite) and a hold above 0; got {onset} Pa, {depth} Pa, {max_hold}"));
        }
        Ok(Self { onset, depth, max_hold, held: VecDeque::new(), deep: false, dropped: 0 })
    }

    /// Excursions dropped as noise so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Take one sample with its `tag`; hand every sample that is decided to
    /// `out` with its tag, in order. A sample without p_mus ends an excursion
    /// (decided as noise if undecided).
    pub fn push<E>(&mut self, s: VentSample, tag: T, out: &mut impl FnMut(&VentSample, T) -> Result<(), E>) -> Result<(), E> {
        let below = s.p_mus.is_some_and(|p| p < -self.onset);
        if self.deep {
            self.deep = below;
            return out(&s, tag);
        }
        if !below {
            self.release(false, out)?;
            return out(&s, tag);
        }
        let deep_now = s.p_mus.is_some_and(|p| p < -self.depth);
        self.held.push_back((s, tag));
        if deep_now || self.held.len() > self.max_hold {
            self.deep = true;
            return self.release(true, out);
        }
        Ok(())
    }

    /// The end of the trace: an excursion still undecided is noise.
    pub fn finish<E>(&mut self, out: &mut impl FnMut(&VentSample, T) -> Result<(), E>) -> Result<(), E> {
        self.release(false, out)
    }

    fn release<E>(&mut self, effort: bool, out: &mut impl FnMut(&VentSample, T) -> Result<(), E>) -> Result<(), E> {
        if self.held.is_empty() {
            return Ok(());
        }
        self.dropped += (!effort) as u64;
        while let Some((mut h, tag)) = self.held.pop_front() {
            if !effort {
                h.p_mus = h.p_mus.map(|p| p.max(-self.onset));
            }
            out(&h, tag)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(p: &[f64], onset: f64, depth: f64, hold: usize) -> (Vec<f64>, Vec<f64>, u64) {
        let mut g = PmusGate::<u64>::new(onset, depth, hold).unwrap();
        let mut out = Vec::new();
        let mut ts = Vec::new();
        for (k, &x) in p.iter().enumerate() {
            let s = VentSample { t: k as f64, p_mus: Some(x), ..VentSample::default() };
            g.push(s, k as u64, &mut |o: &VentSample, tag| -> Result<(), ()> {
                assert_eq!(o.t, tag as f64, "the tag travels with its sample");
                out.push(o.p_mus.unwrap());
                ts.push(o.t);
                Ok(())
            })
            .unwrap();
        }
        g.finish(&mut |o: &VentSample, _| -> Result<(), ()> {
            out.push(o.p_mus.unwrap());
            ts.push(o.t);
            Ok(())
        })
        .unwrap();
        (out, ts, g.dropped())
    }

    /// Shallow excursions are raised to −onset, deep ones pass whole (from
    /// their first sample below −onset), every sample once and in order.
    #[test]
    fn shallow_excursions_are_raised_and_deep_ones_pass_whole() {
        let p = [0.0, -10.0, -20.0, 5.0, 0.0, -10.0, -60.0, -100.0, -30.0, 0.0, -49.0, 0.0];
        let (out, ts, dropped) = run(&p, 0.0, 50.0, 100);
        assert_eq!(ts, (0..p.len()).map(|k| k as f64).collect::<Vec<_>>());
        assert_eq!(out, [0.0, 0.0, 0.0, 5.0, 0.0, -10.0, -60.0, -100.0, -30.0, 0.0, 0.0, 0.0]);
        assert_eq!(dropped, 2);
        // with an onset threshold the raised samples sit at −onset (at rest for the rules)
        let (out, _, _) = run(&[-3.0, -8.0, 0.0], 5.0, 50.0, 100);
        assert_eq!(out, [-3.0, -5.0, 0.0]);
    }

    /// An excursion longer than the hold passes unchanged; one still open at
    /// the end is noise.
    #[test]
    fn a_long_excursion_passes_and_an_open_one_at_the_end_is_noise() {
        let (out, _, dropped) = run(&[-1.0, -1.0, -1.0, -1.0, 0.0], 0.0, 50.0, 3);
        assert_eq!((out, dropped), (vec![-1.0, -1.0, -1.0, -1.0, 0.0], 0));
        let (out, _, dropped) = run(&[0.0, -1.0, -2.0], 0.0, 50.0, 100);
        assert_eq!((out, dropped), (vec![0.0, 0.0, 0.0], 1));
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(PmusGate::<()>::new(0.0, 0.0, 10).is_err());
        assert!(PmusGate::<()>::new(10.0, 5.0, 10).is_err());
        assert!(PmusGate::<()>::new(-1.0, 5.0, 10).is_err());
        assert!(PmusGate::<()>::new(0.0, f64::NAN, 10).is_err());
        assert!(PmusGate::<()>::new(0.0, 5.0, 0).is_err());
    }
}
