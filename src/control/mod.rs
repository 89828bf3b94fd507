//! Controllers of the test lung and the tools that design them.
//!
//! Feedback sign convention, used everywhere in this crate: a controller is
//! fed the **tracking error** `e = r − y` for the two measured outputs
//! (height h in m, flow V̇ in m³/s, in that order) and returns the duty `u`
//! (1 = +100 %, pushing the plate up). Closed loop = negative feedback of `y`.
//! Design routines that work in another convention convert at their boundary
//! and return a [`discrete::DiscreteController`], which can only be used this
//! way.
//!
//! Modules: [`lti`] state-space systems, [`riccati`] ARE/Lyapunov solvers,
//! [`loopshaping`] McFarlane–Glover H∞ design, [`reduction`] balanced
//! reduction, [`discrete`] the sampled controller run in the loop, [`pi`] the
//! paper's PI baseline, [`feedforward`] the reference feed-forward of the
//! two-degree-of-freedom controller, [`learning`] its learning across breaths.

pub mod discrete;
pub mod feedforward;
pub mod learning;
pub mod loopshaping;
pub mod lti;
pub mod pi;
pub mod reduction;
pub mod riccati;
pub mod synthesis;

/// Index of the height channel in error/measurement pairs.
pub const H: usize = 0;
/// Index of the flow channel in error/measurement pairs.
pub const FLOW: usize = 1;

/// A sampled feedback controller: error `e = r − y` (h in m, flow in m³/s) → duty.
///
/// Split in two so an FMU can evaluate outputs at a communication point
/// without committing: [`Controller::output`] is pure, [`Controller::update`]
/// advances the internal state by one step with the same error.
pub trait Controller {
    /// Duty the controller commands for the error `e` at the current step.
    fn output(&self, e: [f64; 2]) -> f64;
    /// Advance the controller state by one sample with the error `e`.
    fn update(&mut self, e: [f64; 2]);
    /// Return the state to its initial value.
    fn reset(&mut self);
    /// Bumpless start: place the state where the loop at rest holds it —
    /// no flow error, a constant height error whose steady response is the
    /// duty `u` (for a controller that integrates: zero error, a fixed
    /// point) — the state of a controller that has been holding the actuator
    /// at `u`. `false` (the state left as it is) when no state reaches the
    /// output.
    fn settle(&mut self, u: f64) -> bool;
}
