//! The `sim` backend: the core's simulated rig
//! ([`testlung::sim_rig::SimulatedRig`]) in-process, the default, so
//! `testlung run` works on any machine. Per cycle it does exactly what the
//! core's `ClosedLoop` does around its `ControlStep`: `read` is the rig's
//! `sense`, `write` its `apply` with the duty (0 when the enable is off).
//! The same parameters and seed therefore give the same trajectory as
//! `testlung simulate`, bit for bit (the golden test
//! `runtime/tests/golden.rs`).
//!
//! The airway pressure (the ventilator's side) is a [`PressureSource`]:
//! constant (`sim.p_aw`, the stand-alone experiment) or the identification
//! protocol's pressure-controlled profile.

use testlung::identify::protocol::VentilatorProfile;
use testlung::params::RigParams;
use testlung::sim_rig::SimulatedRig;

use super::backend::{Backend, BackendError, ErrorKind, PwmCommand, Reading, Truth};

/// The airway pressure the simulated ventilator applies, Pa.
#[derive(Debug, Clone, PartialEq)]
pub enum PressureSource {
    Constant(f64),
    Profile(VentilatorProfile),
}

impl PressureSource {
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self {
            PressureSource::Constant(p) => *p,
            PressureSource::Profile(v) => v.pressure(t),
        }
    }
}

/// The virtual rig as a backend.
pub struct SimBackend {
    params: RigParams,
    h0: f64,
    pressure: PressureSource,
    rig: Option<SimulatedRig>,
    p_aw: f64,
    frames: u64,
    sent: u64,
}

impl SimBackend {
    /// A rig with `params`, starting at rest at `h0` (m).
    pub fn new(params: RigParams, h0: f64, pressure: PressureSource) -> Self {
        Self { params, h0, pressure, rig: None, p_aw: 0.0, frames: 0, sent: 0 }
    }
    /// The rig (after `configure`).
    pub fn rig(&self) -> Option<&SimulatedRig> {
        self.rig.as_ref()
    }
}

const NOT_CONFIGURED: BackendError = BackendError::new(ErrorKind::State, "sim backend used before configure");

impl Backend for SimBackend {
    fn name(&self) -> &'static str {
        "sim"
    }
    fn configure(&mut self, ts_s: f64) -> Result<(), BackendError> {
        let rig = SimulatedRig::new(self.params, ts_s, self.h0).map_err(|e| BackendError::owned(ErrorKind::Config, e.to_string()))?;
        self.rig = Some(rig);
        Ok(())
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        if self.rig.is_none() {
            return Err(NOT_CONFIGURED);
        }
        Ok(())
    }
    #[inline]
    fn read(&mut self, t_s: f64) -> Result<Reading, BackendError> {
        let rig = self.rig.as_ref().ok_or(NOT_CONFIGURED)?;
        self.p_aw = self.pressure.at(t_s);
        self.frames += 1;
        Ok(Reading { sensors: rig.sense(self.p_aw), fresh: true, ..Reading::default() })
    }
    #[inline]
    fn write(&mut self, cmd: &PwmCommand) -> Result<(), BackendError> {
        let rig = self.rig.as_mut().ok_or(NOT_CONFIGURED)?;
        let u = if cmd.enable { cmd.duty } else { 0.0 };
        rig.apply(u, self.p_aw);
        self.sent += 1;
        Ok(())
    }
    fn safe_stop(&mut self) -> Result<(), BackendError> {
        // The rig holds no command between steps: the next write decides.
        Ok(())
    }
    fn deactivate(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    fn stats(&self) -> super::backend::BackendStats {
        super::backend::BackendStats { frames_ok: self.frames, commands_sent: self.sent, ..Default::default() }
    }
    fn truth(&self) -> Option<Truth> {
        self.rig.as_ref().map(|r| Truth { h_m: r.height(), flow_m3ps: r.flow(), p_aw_pa: self.p_aw })
    }
    /// The simulated plate rests at its start height held by the coil (as in
    /// the core's `ClosedLoop`), under the airway pressure of the last read.
    fn hold_at_rest(&mut self) -> Option<f64> {
        let p_aw = self.p_aw;
        self.rig.as_mut().map(|r| r.hold_at_rest(p_aw))
    }
}
