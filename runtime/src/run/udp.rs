//! UDP backend (in progress).
use super::backend::*;
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UdpConfig {}
pub struct UdpBackend;
impl UdpBackend { pub fn new(_c: UdpConfig) -> Self { Self } }
impl Backend for UdpBackend {
    fn name(&self) -> &'static str { "udp" }
    fn configure(&mut self, _: f64) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::Config, "udp backend not implemented yet")) }
    fn activate(&mut self) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn read(&mut self, _: f64) -> Result<Reading, BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn write(&mut self, _: &PwmCommand) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn safe_stop(&mut self) -> Result<(), BackendError> { Ok(()) }
    fn deactivate(&mut self) -> Result<(), BackendError> { Ok(()) }
}
