//! Linux backend (in progress).
use super::backend::*;
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinuxConfig {}
pub struct LinuxBackend;
impl LinuxBackend { pub fn new(_c: LinuxConfig) -> Self { Self } }
impl Backend for LinuxBackend {
    fn name(&self) -> &'static str { "linux" }
    fn configure(&mut self, _: f64) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::Config, "linux backend not implemented yet")) }
    fn activate(&mut self) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn read(&mut self, _: f64) -> Result<Reading, BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn write(&mut self, _: &PwmCommand) -> Result<(), BackendError> { Err(BackendError::new(ErrorKind::State, "not configured")) }
    fn safe_stop(&mut self) -> Result<(), BackendError> { Ok(()) }
    fn deactivate(&mut self) -> Result<(), BackendError> { Ok(()) }
}
impl LinuxConfig { pub fn resolve_relative(&mut self, _d: &std::path::Path) {} }
