//! TestLung: the FMI 2.0 Co-Simulation FMU of the mechatronic test lung.
//!
//! Airway pressure `p_aw` (hPa) in from a ventilator model, the flow (L/s),
//! volume (L) and plate height (mm) of the simulated test lung out, with the
//! core's closed loop (lung-model reference → H∞ controller → virtual rig)
//! inside. Layout:
//! - [`types`]: the FMI 2.0 C types, hand-written from the standard;
//! - [`state`]: the allowed-states table and the status escalation rule;
//! - [`instance`]: the safe instance (parameters, tick grid, FMU states);
//! - `ffi`: the exported `fmi2…` functions — every `unsafe` line;
//! - [`model_description`]: modelDescription.xml and the GUID, generated
//!   from the core's variable table;
//! - [`pack`]: the `.fmu` archive and its documentation page.

#![deny(unsafe_op_in_unsafe_fn)]
#![allow(non_snake_case)] // the library must be called TestLung (FMI model identifier)

mod ffi;
pub mod instance;
pub mod model_description;
pub mod pack;
pub mod state;
pub mod types;
