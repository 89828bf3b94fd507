//! Will the patient fit the rig? The volume a lung-model reference needs,
//! checked before a run, and the plate placement that fits it.
//!
//! Before a run with a lung-model reference the reference is run alone (no
//! rig, no controller) for [`PRE_RUN_S`] s or four breaths, whichever is
//! longer, under the airway pressure the run expects: the constant
//! `sim.p_aw`, or, when `reference.p_aw_max` declares the highest pressure a
//! ventilator will apply, a synchronous square wave — `p_aw_max` from each
//! effort onset for the patient's inspiratory time T_i (the end of neural
//! inspiration of its effort shape), `sim.p_aw` (PEEP)
//! otherwise (every 1/f when the patient does not breathe). The lung volume's
//! range over that run (lo, hi, relative to the start at rest) is the
//! excursion the plate must hold: `needed = hi − lo` against the rig's
//! usable volume `A·(h_max − h_min)`. A patient that needs more is refused
//! with both numbers and the ways out (docs/patients.md §12).
//!
//! A volume-controlled ventilator (`reference.vt_set` > 0, its set tidal
//! volume; `simulate --ventilator vcv` sets it) does not apply `p_aw_max`
//! (its pressure limit): it applies the pressure that delivers its volume.
//! The square wave's pressure is then the one whose excursion equals
//! `vt_set`, found by bisection between `sim.p_aw` and `p_aw_max` (the
//! excursion grows with the pressure); PEEP alone if the patient's own
//! effort already moves that much, `p_aw_max` if even it moves less.
//!
//! **Placement** (`reference.placement = "auto"`): the rest volume is put
//! where the whole excursion fits with equal slack at both ends,
//! `h_start = h_min + (slack/2 − lo)/A`, `slack = usable − needed`, and the
//! height set-point at the time-mean of the excursion,
//! `h* = h_start + mean(V − V_rest)/A`, which is where the slow height loop
//! holds the plate's mean. `"fixed"` (the default, the paper's) keeps
//! `sim.h_start` and `reference.h_schedule` as given.

use crate::closed_loop::{build_reference, ClosedLoopError};
use crate::params::Params;
use crate::units;

/// Shortest pre-run, s.
pub const PRE_RUN_S: f64 = 20.0;

/// The volume a patient needs and the rig offers (m³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeNeed {
    /// Lung volume range over the pre-run, relative to the start at rest.
    pub lo: f64,
    pub hi: f64,
    /// Time mean of the volume relative to the start.
    pub mean: f64,
    /// The rig's usable volume A·(h_max − h_min).
    pub available: f64,
    /// The square wave's pressure, Pa (PEEP when constant).
    pub pressure: f64,
}

impl VolumeNeed {
    pub fn needed(&self) -> f64 {
        self.hi - self.lo
    }
    pub fn fits(&self) -> bool {
        self.needed() <= self.available
    }
}

/// How the plate is placed for the breath.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// `sim.h_start` and `reference.h_schedule` as given (the paper's).
    Fixed,
    /// From the expected excursion (module doc).
    Auto,
}

crate::params::choice_names!(Placement, "placement");

impl Placement {
    pub const ALL: [(Placement, &'static str); 2] = [(Placement::Fixed, "fixed"), (Placement::Auto, "auto")];
}

/// The excursion of the lung-model reference of `params` (module doc);
/// `None` for a replay (checked by the replay itself).
pub fn volume_need(params: &Params) -> Result<Option<VolumeNeed>, ClosedLoopError> {
    if params.reference.source != crate::params::FlowSource::LungModel {
        return Ok(None);
    }
    let (peep, pmax) = (params.sim.p_aw, params.reference.p_aw_max);
    let vt = params.reference.vt_set;
    if vt <= 0.0 || pmax <= peep {
        return need_at(params, pmax).map(Some);
    }
    // volume control: the pressure that delivers vt (module doc)
    let at_peep = need_at(params, peep)?;
    if at_peep.needed() >= vt {
        return Ok(Some(at_peep));
    }
    let at_max = need_at(params, pmax)?;
    if at_max.needed() <= vt {
        return Ok(Some(at_max));
    }
    let (mut lo, mut hi) = (peep, pmax);
    let mut best = at_max;
    for _ in 0..VC_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        let n = need_at(params, mid)?;
        if n.needed() < vt {
            lo = mid;
        } else {
            (hi, best) = (mid, n);
        }
    }
    Ok(Some(best))
}

/// Bisection steps of the volume-controlled case: (p_aw_max − PEEP)/2^20,
/// below 0.001 hPa for any allowed p_aw_max.
const VC_BISECTIONS: u32 = 20;

/// The excursion under the square wave of pressure `pmax` (Pa; the
/// constant PEEP `sim.p_aw` when `pmax` ≤ it) — module doc.
fn need_at(params: &Params, pmax: f64) -> Result<VolumeNeed, ClosedLoopError> {
    let mut r = build_reference(params)?;
    let ts = params.sim.ts;
    let e = &params.effort;
    // the shape's own amplitude and end of neural inspiration (a fresnel
    // effort's amplitude is P0.1's, its T_i = T/3; a trapezoid's inspiration
    // ends after rise + hold), not effort.amplitude and effort.t_insp
    let wave = crate::patient::table::effort_of(e, &params.patient).nominal_wave();
    let breathes = wave.amp > 0.0;
    let period = if breathes { 1.0 / e.rate } else { 4.0 };
    let n = ((PRE_RUN_S.max(4.0 * period)) / ts).round() as u64;
    let peep = params.sim.p_aw;
    let swing = pmax > peep;
    let t_insp = wave.t_end_insp.min(period);
    let passive_steps = ((period / ts).round() as u64).max(1);
    let (mut v, mut lo, mut hi, mut sum) = (0.0f64, 0.0f64, 0.0f64, 0.0);
    let (mut onsets, mut k_onset) = (0u64, None::<u64>);
    for k in 0..n {
        // inspiration from each effort onset for T_i (every 1/f when passive)
        let o = r.output(peep);
        if o.onset_count != onsets {
            onsets = o.onset_count;
            k_onset = Some(k);
        }
        let since = match k_onset {
            Some(k0) => k - k0,
            None if !breathes => k % passive_steps,
            None => u64::MAX,
        };
        let p = if swing && (since as f64) * ts < t_insp { pmax } else { peep };
        let out = r.step(p);
        v += out.flow * ts;
        lo = lo.min(v);
        hi = hi.max(v);
        sum += v;
    }
    let rig = &params.rig;
    Ok(VolumeNeed {
        lo,
        hi,
        mean: sum / n.max(1) as f64,
        available: rig.plant.area * (rig.h_max_safe() - rig.h_min_safe()),
        pressure: if swing { pmax } else { peep },
    })
}

/// Refuse a patient the rig cannot hold (module doc; unless
/// `reference.volume_check` is off); with placement
/// `auto`, return the parameters with the start height and h* placed.
pub fn check_and_place(params: &Params) -> Result<Params, ClosedLoopError> {
    crate::plant::check_margin(&params.rig)?;
    let Some(need) = checked_need(params)? else { return Ok(params.clone()) };
    let mut p = params.clone();
    if params.reference.placement == Placement::Auto {
        let rig = &params.rig;
        let a = rig.plant.area;
        let slack = need.available - need.needed();
        let h_start = rig.h_min_safe() + (0.5 * slack - need.lo) / a;
        // inside the working range by construction: lo ≤ mean ≤ hi
        let h_star = h_start + need.mean / a;
        p.sim.h_start = h_start;
        p.reference.h_schedule = vec![(0.0, h_star)];
    }
    Ok(p)
}

/// The volume check alone (module doc; nothing placed): the patient of
/// `params` fits the rig, or `reference.volume_check` is off. Also run on
/// every event of a scenario ([`crate::scenario::Scenario::parse`]).
pub fn check_volume(params: &Params) -> Result<(), ClosedLoopError> {
    checked_need(params).map(|_| ())
}

/// The excursion of `params`, refused if the rig cannot hold it.
fn checked_need(params: &Params) -> Result<Option<VolumeNeed>, ClosedLoopError> {
    let need = volume_need(params)?;
    if let Some(need) = &need {
        if !need.fits() && params.reference.volume_check {
            return Err(ClosedLoopError::PatientTooLarge {
                needed_l: units::to_litre(need.needed()),
                available_l: units::to_litre(need.available),
                rig: params.rig_size.name(),
                p_max_hpa: units::to_hpa(need.pressure),
                keys: key_values(params, VOLUME_KEYS),
                // the larger rig is a way out only where it is not in use
                larger: match params.rig_size {
                    crate::params::RigSize::Paper => "rig.size = \"adult\" (a larger virtual rig), ",
                    crate::params::RigSize::Adult => "",
                },
            });
        }
    }
    Ok(need)
}

/// The configuration keys the volume check depends on (named in its refusal).
pub const VOLUME_KEYS: &[&str] =
    &["lung.compliance", "effort.amplitude", "sim.p_aw", "reference.p_aw_max", "reference.vt_set", "rig.area", "rig.stroke", "rig.margin"];

/// `key = value unit, …` of `keys` in `params` (clinical units, as printed by `testlung config`).
pub fn key_values(params: &Params, keys: &[&str]) -> String {
    keys.iter()
        .filter_map(|k| {
            let v = crate::variables::by_name(k)?;
            let x = v.start_real(params)?;
            let unit = v.unit_symbol();
            Some(if unit.is_empty() { format!("{k} = {}", units::fmt_edge(x)) } else { format!("{k} = {} {unit}", units::fmt_edge(x)) })
        })
        .collect::<Vec<_>>()
        .join(", ")
}
