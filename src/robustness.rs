//! The robustness table of the controllers (README, issue 12): the paper's
//! `hinf`, the two-degree-of-freedom `hinf-2dof` and `hinf-2dof-learn` (the
//! learning across breaths on top, a feed-forward within a breath, so the
//! same ρ) on rigs that differ from
//! the design model, each cell's sampled loop checked for stability and its
//! lung-model run scored.
//!
//! Stability: the spectral radius ρ of the sampled closed loop
//! ([`crate::control::synthesis::closed_loop_discrete`]: the controller
//! synthesized on the design plant `params.plant`, the rig's linear plate
//! `params.rig.plant` sampled by ZOH, `rig.delay_steps` steps of actuator
//! delay); stable iff ρ < 1. The reference feed-forward of `hinf-2dof`
//! reads no plate measurement (tests/two_dof.rs proves the duty difference
//! independent of them), so ρ is the same for both controllers; friction
//! and noise do not enter the linear loop.
//!
//! Cells (one change at a time from the default rig of the lung-model
//! experiment): rig m, d, k each ×0.8 and ×1.2; friction 0, 2 (default)
//! and 4 N; noise ×1 and ×2; delay 0, 1 (default) and 3 steps (the 2-DOF
//! keeps its default preview of 1 step, so delay 0 and 3 are mismatched);
//! and the replay experiment on the synthetic recording.

use crate::closed_loop::ClosedLoopError;
use crate::control::synthesis::{closed_loop_discrete, plant_ss, synthesize, SynthesisError};
use crate::experiment;
use crate::metrics::Metrics;
use crate::params::{ControllerKind, Params};
use crate::units;

/// Spectral radius of the sampled loop of `params` (module doc) with
/// `delay` steps of actuator delay.
pub fn spectral_radius(params: &Params, delay: usize) -> Result<f64, SynthesisError> {
    let k = synthesize(&params.plant, &params.control, params.sim.ts)?.discrete;
    let cl = closed_loop_discrete(&plant_ss(&params.rig.plant), &k, delay)?;
    let poles = cl.poles().map_err(SynthesisError::from)?;
    Ok(poles.iter().fold(0.0f64, |m, z| if z.norm().is_nan() { f64::NAN } else { m.max(z.norm()) }))
}

/// One cell of the stability grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityCell {
    /// Scale of the rig's m, d, k against the design model.
    pub scale: [f64; 3],
    pub delay: u32,
    pub rho: f64,
}

/// ρ for every combination of m, d, k ×0.8, ×1, ×1.2 and 0, 1, 3 steps of delay.
pub fn stability_grid(params: &Params) -> Result<Vec<StabilityCell>, SynthesisError> {
    let s = [0.8, 1.0, 1.2];
    let mut out = Vec::with_capacity(81);
    for &sm in &s {
        for &sd in &s {
            for &sk in &s {
                for delay in [0u32, 1, 3] {
                    let mut p = params.clone();
                    p.rig.plant.mass *= sm;
                    p.rig.plant.damping *= sd;
                    p.rig.plant.stiffness *= sk;
                    out.push(StabilityCell { scale: [sm, sd, sk], delay, rho: spectral_radius(&p, delay as usize)? });
                }
            }
        }
    }
    Ok(out)
}

/// The scores of one controller in one cell, clinical units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scores {
    /// Measured flow vs reference, L/s.
    pub rmse_lps: f64,
    /// True plate flow vs noise-free reference, L/s.
    pub true_rmse_lps: f64,
    /// Compliance estimate error, % (lung-model cells).
    pub compliance_pct: Option<f64>,
    /// Inspiratory peak delay, ms (lung-model cells).
    pub peak_delay_ms: Option<f64>,
}

impl Scores {
    fn of(m: &Metrics) -> Self {
        Self {
            rmse_lps: units::to_lps(m.flow_rmse),
            true_rmse_lps: m.flow_true_rmse.map_or(f64::NAN, units::to_lps),
            compliance_pct: m.compliance_rel_error.map(|x| 100.0 * x),
            peak_delay_ms: m.peak_delay_mean.map(|x| 1e3 * x),
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub cell: String,
    pub rho: f64,
    pub hinf: Scores,
    pub two_dof: Scores,
    /// `hinf-2dof-learn` (on the replay cell, which has no breath period, it
    /// learns nothing and equals `hinf-2dof`).
    pub learn: Scores,
}

/// The cells of the module doc as (name, parameters); `duration` s per run,
/// `replay_file` the recording of the replay cell (flow in L/min).
pub fn cells(duration: f64, replay_file: &str) -> Result<Vec<(String, Params)>, ClosedLoopError> {
    let mut base = experiment::lung_model_params();
    base.sim.duration = duration;
    let mut out = vec![("nominal (default rig)".to_string(), base.clone())];
    for (i, name) in ["m", "d", "k"].iter().enumerate() {
        for s in [0.8, 1.2] {
            let mut p = base.clone();
            let f = match i {
                0 => &mut p.rig.plant.mass,
                1 => &mut p.rig.plant.damping,
                _ => &mut p.rig.plant.stiffness,
            };
            *f *= s;
            out.push((format!("rig {name} ×{s}"), p));
        }
    }
    for fc in [0.0, 4.0] {
        let mut p = base.clone();
        p.rig.friction = fc;
        out.push((format!("friction {fc} N"), p));
    }
    let mut p = base.clone();
    p.rig.noise_h *= 2.0;
    p.rig.noise_flow *= 2.0;
    p.rig.noise_p *= 2.0;
    out.push(("noise ×2".to_string(), p));
    for d in [0u32, 3] {
        let mut p = base.clone();
        p.rig.delay_steps = d;
        out.push((format!("delay {d} steps"), p));
    }
    let mut p = experiment::replay_params(replay_file, true);
    let (h, h0) = experiment::replay_set_point(&p)?;
    p.reference.h_schedule = vec![(0.0, h)];
    p.sim.h_start = h0;
    out.push(("replay (synthetic recording, 60 s)".to_string(), p));
    Ok(out)
}

/// Error of the robustness table.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    #[error(transparent)]
    Loop(#[from] ClosedLoopError),
    #[error(transparent)]
    Synthesis(#[from] SynthesisError),
}

/// Run every cell with the three controllers (same rig, same noise seed).
pub fn table(duration: f64, replay_file: &str) -> Result<Vec<Row>, RobustnessError> {
    let mut rows = Vec::new();
    for (cell, p) in cells(duration, replay_file)? {
        let rho = spectral_radius(&p, p.rig.delay_steps as usize)?;
        let mut q = p.clone();
        q.control.kind = ControllerKind::Hinf2dof;
        let mut l = p.clone();
        l.control.kind = ControllerKind::Hinf2dofLearn;
        let a = experiment::run(&p, &mut |_, _| {})?;
        let b = experiment::run(&q, &mut |_, _| {})?;
        let c = experiment::run(&l, &mut |_, _| {})?;
        rows.push(Row { cell, rho, hinf: Scores::of(&a.metrics), two_dof: Scores::of(&b.metrics), learn: Scores::of(&c.metrics) });
    }
    Ok(rows)
}

/// The table as Markdown.
pub fn markdown(rows: &[Row]) -> String {
    let opt = |x: Option<f64>, d: usize| x.map_or("–".to_string(), |v| format!("{v:.d$}"));
    let mut s = String::from(
        "| cell | ρ (sampled loop) | stable | RMSE hinf / 2dof / learn (L/s) | true-flow RMSE hinf / 2dof / learn (L/s) | compliance error hinf / 2dof / learn (%) | peak delay hinf / 2dof / learn (ms) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {:.6} | {} | {:.4} / {:.4} / {:.4} | {:.4} / {:.4} / {:.4} | {} / {} / {} | {} / {} / {} |\n",
            r.cell,
            r.rho,
            if r.rho < 1.0 { "yes" } else { "**no**" },
            r.hinf.rmse_lps,
            r.two_dof.rmse_lps,
            r.learn.rmse_lps,
            r.hinf.true_rmse_lps,
            r.two_dof.true_rmse_lps,
            r.learn.true_rmse_lps,
            opt(r.hinf.compliance_pct, 2),
            opt(r.two_dof.compliance_pct, 2),
            opt(r.learn.compliance_pct, 2),
            opt(r.hinf.peak_delay_ms, 1),
            opt(r.two_dof.peak_delay_ms, 1),
            opt(r.learn.peak_delay_ms, 1),
        );
    }
    s
}
