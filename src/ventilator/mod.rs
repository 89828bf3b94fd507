//! The reference ventilator (issue 11, item 4): a sampled model of a
//! ventilator in the modes PCV, PSV, VC-AC and CPAP, and its closed loop
//! with the test lung ([`couple`]). The module owns the ventilator's
//! settings and their key table, the per-tick state machine and the
//! in-process coupling; `Ventilator.fmu` (crate `testlung-fmu`) and
//! `testlung simulate --ventilator` are thin edges over it.
//! Specification: docs/ventilator.md.
//!
//! **Ports.** Input: the measured airway flow q_k at the ventilator's port
//! (m³/s, positive into the lung) at t_k = k·Ts. Output: the airway
//! pressure p_k (Pa) it applies over [t_k, t_{k+1}).
//!
//! **Tick k** (all times are whole ticks, settings rounded to the nearest
//! tick once):
//! 1. *Expiration* (not CPAP): the trigger is armed once ≥ `lockout` has
//!    passed since the last cycle-off. Flow trigger: q_k > `trigger_flow`;
//!    pressure trigger: the port pressure PEEP − R_exp·q_k is at least
//!    `trigger_pressure` below PEEP, i.e. R_exp·q_k ≥ Δp_trig. A mandatory
//!    breath starts when ≥ 60/`rate` has passed since the last breath start
//!    (the timer starts at t = 0: the first mandatory breath is at 60/rate,
//!    so a trace always begins in expiration). A breath that starts at tick k has its first
//!    inspiratory pressure over [t_k, t_{k+1}) (j = 0).
//! 2. *Inspiration*, tick j = k − k_start ≥ 1: V += q_k·Ts (rectangle rule),
//!    q_peak = max(q_peak, q_k); cycle-off when PCV: j ≥ n(T_i); PSV:
//!    q_k < `cycle_off`·q_peak (q_peak > 0) or j ≥ n(T_i,max); VC-AC:
//!    V ≥ V_t or j ≥ n(T_i,max). The pressure of a cycle-off tick is
//!    already the expiratory one, so PCV holds the inspiratory pressure for
//!    exactly n(T_i) ticks.
//! 3. *Pressure*: expiration p = PEEP − R_exp·q_k; PCV/PSV inspiration
//!    p = PEEP + ΔP·min(1, (j+1)·Ts/T_rise) (ΔP = `p_insp` or `p_support`;
//!    T_rise = 0: a step); VC-AC inspiration, a flow source realised by
//!    pressure (proportional on the volume error):
//!    p = clamp(PEEP + (q_set·(j+1)·Ts − V)/C_v, PEEP, p_max); always
//!    p ≤ p_max.
//!
//! For a lung p = R·q + V/C + p_mus, the VC-AC law is an integral flow
//! controller dp/dt = (q_set − q)/C_v with closed-loop time constant
//! R·C_v (for C_v ≪ C); volume cycling makes the delivered volume exact
//! to one sample whatever the flow's rise.

pub mod keys;
mod machine;
mod params;

pub use machine::{Event, Phase, VentOutput, VentStats, Ventilator};
pub use params::{Mode, Trigger, VentError, VentParams};

use crate::closed_loop::{ClosedLoop, Sample};

/// One coupled step: the lung's sample and the ventilator's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledStep {
    pub sample: Sample,
    pub vent: VentOutput,
}

/// Why a coupled run cannot start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum CoupleError {
    #[error("the ventilator's step ventilator.ts = {vent} s differs from the lung's sim.ts = {lung} s")]
    StepMismatch { vent: f64, lung: f64 },
    #[error(transparent)]
    Vent(#[from] VentError),
}

/// The closed loop ventilator → test lung → measured flow → ventilator,
/// in the order a co-simulation master with communication step Ts uses
/// for the two FMUs: at t_k the lung's measured flow q_k (evaluated with
/// the pressure still held from the previous step, as the FMU shows it),
/// the ventilator's tick k with q_k, then the lung's step with p_k.
pub fn couple(cl: &mut ClosedLoop, vent: &mut Ventilator, n: u64, mut each: impl FnMut(&CoupledStep)) -> Result<(), CoupleError> {
    let done: Result<(), std::convert::Infallible> = try_couple(cl, vent, n, |s| {
        each(s);
        Ok(())
    })?;
    let Ok(()) = done;
    Ok(())
}

/// [`couple`] with a fallible `each`: the run stops at its first error,
/// which is returned inside the `Ok` (the outer error is the coupling's).
pub fn try_couple<E>(
    cl: &mut ClosedLoop,
    vent: &mut Ventilator,
    n: u64,
    mut each: impl FnMut(&CoupledStep) -> Result<(), E>,
) -> Result<Result<(), E>, CoupleError> {
    if (cl.ts() - vent.ts()).abs() > 1e-12 * cl.ts() {
        return Err(CoupleError::StepMismatch { vent: vent.ts(), lung: cl.ts() });
    }
    let mut p_held = vent.params().peep;
    for _ in 0..n {
        let q = cl.evaluate(p_held).meas.flow_m3ps;
        let out = vent.step(q)?;
        cl.declare_ventilator_phase(out.phase == Phase::Inspiration);
        let sample = cl.step(out.p_aw);
        p_held = out.p_aw;
        if let Err(e) = each(&CoupledStep { sample, vent: out }) {
            return Ok(Err(e));
        }
    }
    Ok(Ok(()))
}

/// Why a streamed coupled run stopped.
#[derive(Debug, thiserror::Error)]
pub enum StreamCoupledError<E: std::error::Error + 'static> {
    #[error(transparent)]
    Loop(#[from] crate::closed_loop::ClosedLoopError),
    #[error(transparent)]
    Couple(#[from] CoupleError),
    #[error(transparent)]
    Sink(E),
}

/// The coupled run of `params.sim.duration` ([`try_couple`]) scored online
/// like [`crate::experiment::stream_loop`] scores a run at constant
/// pressure ([`crate::metrics::Accumulator`]; breaths delimited by the
/// reference's zero crossings need its peak first, from a copy of the loop
/// run ahead) and the true flow against the noise-free reference
/// ([`crate::experiment::NoiseFree`]): every step goes to `sink` with the
/// breath it completed.
/// Memory does not grow with the run.
pub fn stream_coupled<E: std::error::Error + 'static>(
    params: &crate::params::Params,
    vent: VentParams,
    sink: &mut dyn FnMut(&CoupledStep, Option<&crate::metrics::BreathMetrics>) -> Result<(), E>,
) -> Result<crate::experiment::RunSummary, StreamCoupledError<E>> {
    use crate::metrics::{Accumulator, Breaths};
    let mut cl = ClosedLoop::from_params_declared(params)?;
    let mut v = Ventilator::new(vent).map_err(CoupleError::from)?;
    let n = (params.sim.duration / params.sim.ts).round() as u64;
    let setup = crate::experiment::metrics_setup(params);
    let peak = match setup.breaths {
        Breaths::ZeroCrossings => {
            let mut peak = 0.0f64;
            couple(&mut cl.clone(), &mut v.clone(), n, |s| peak = peak.max(s.sample.flow_ref.abs()))?;
            peak
        }
        Breaths::Period(_) => 0.0,
    };
    let mut acc = Accumulator::new(&setup, peak, false);
    let mut clean = crate::experiment::NoiseFree::new(params)?;
    try_couple(&mut cl, &mut v, n, |s| {
        let b = acc.push(&s.sample);
        if let Some(c) = &mut clean {
            c.push(&s.sample);
        }
        sink(s, b.as_ref())
    })?
    .map_err(StreamCoupledError::Sink)?;
    let events = cl.control().scenario().map(|s| s.outcome(cl.step_index() as f64 * cl.ts(), cl.ts())).unwrap_or_default();
    let mut metrics = acc.finish();
    if let Some(c) = &clean {
        c.apply(&mut metrics);
    }
    Ok(crate::experiment::RunSummary { params: params.clone(), metrics, events })
}

/// A lung sample as the ventilation analysis reads it: the true airway
/// pressure, the *measured* flow (what a ventilator sees) and p_mus.
pub fn analysis_sample(s: &Sample) -> crate::ventilation::VentSample {
    crate::ventilation::VentSample { t: s.t, p_aw: s.p_aw, flow: s.meas.flow_m3ps, volume: None, p_mus: Some(s.lung.p_mus), p_alv: Some(s.lung.p_alv[0]) }
}

#[cfg(test)]
mod tests;
