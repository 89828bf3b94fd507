//! Ventilator-side analysis of a breathing trace: breath segmentation,
//! per-breath ventilator and patient metrics, and patient–ventilator
//! asynchrony (issue 11; every rule, formula, default and citation is in
//! `docs/ventilation.md`).
//!
//! The module owns the streaming [`Analyzer`]: one [`VentSample`] in at a
//! time (time, airway pressure, flow, and optionally volume, muscle pressure
//! p_mus and alveolar pressure), completed [`Breath`] records out, a
//! [`Summary`] at the end. Memory is O(1) per sample: the current breath and
//! the current effort are scalar accumulators; completed breaths wait in a
//! fixed-capacity queue only until the neural end of their triggering effort
//! is known. [`analyze`] (batch) is the stream run over a slice.
//!
//! SI inside (s, Pa, m³, m³/s, J); clinical units only in [`edge`], which
//! converts a record for files and tables.
//!
//! Signs: positive flow = into the lung; p_mus ≤ 0 during an inspiratory
//! effort; work is positive when done on the respiratory system.

mod analyzer;
pub mod edge;
pub mod gate;
pub mod online;
mod thresholds;
pub mod trace;

pub use analyzer::{analyze, Analysis, AnalysisError, Analyzer, Asynchrony, Breath, LoopSample, Summary, VentSample};
pub use online::{BreathMonitor, BreathOutputs};
pub use thresholds::{SegmentOn, ThresholdError, Thresholds};
