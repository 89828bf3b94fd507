//! testlung — the core library of a mechatronic test lung with spontaneous
//! breathing (bellow + voice coil actuator), after Lohse et al., "Robust Flow
//! Control in a Mechatronic Test Lung with Spontaneous Breathing".
//!
//! SI units inside (m, m/s, kg, N, Pa, m³, m³/s, s); clinical units (hPa,
//! L/s, L, mm, %) only at the edges, converted in [`units`]. Positive flow is
//! into the test lung; the plate height `h` is measured from the lower end
//! stop, positive up; positive duty and positive pressure push `h` up.

#![forbid(unsafe_code)]

pub mod closed_loop;
pub mod config;
pub mod control;
pub mod discretize;
pub mod experiment;
pub mod files;
pub mod identify;
pub mod lung;
pub mod metrics;
pub mod params;
pub mod patient;
pub mod plant;
pub mod reference;
pub mod robustness;
pub mod scenario;
pub mod sim_rig;
pub mod sizing;
pub mod units;
pub mod variables;
pub mod ventilation;
pub mod ventilator;
pub mod volume_follow;
