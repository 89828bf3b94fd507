//! The configurable thresholds of breath segmentation, effort detection and
//! asynchrony classification, with their defaults and validation (SI).

use serde::{Deserialize, Serialize};

/// Which signal delimits the ventilator's inspiration (docs § Breaths).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentOn {
    /// Inspiratory flow: starts when flow > flow_on, ends when flow < −flow_off.
    /// Works for any trace, including spontaneous breathing at constant pressure.
    #[default]
    Flow,
    /// Airway pressure (the ventilator's cycles): starts when p_aw rises above
    /// the reference PEEP + pressure_rise, ends when it falls back to or below it.
    Pressure,
    /// The ventilator's own declared phase (`Analyzer::declare_phase`):
    /// inspiration from the first sample it declares inspiration to the
    /// first it declares expiration. Needs a producer that knows it: the
    /// coupled run of the in-process ventilator (`simulate --ventilator`).
    Phase,
}

impl SegmentOn {
    /// The name `parse` reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flow => "flow",
            Self::Pressure => "pressure",
            Self::Phase => "phase",
        }
    }

    /// Parse `flow`, `pressure` or `phase`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "flow" => Some(Self::Flow),
            "pressure" => Some(Self::Pressure),
            "phase" => Some(Self::Phase),
            _ => None,
        }
    }
}

/// Thresholds of the analysis, SI units. Defaults and their sources are in
/// `docs/ventilation.md` (§ Thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Thresholds {
    /// The segmentation rule (default: flow).
    pub segment_on: SegmentOn,
    /// Inspiration starts when the flow exceeds this, m³/s (default 0.05 L/s).
    pub flow_on: f64,
    /// Inspiration ends when the flow falls below −flow_off, m³/s (default 0.05 L/s).
    pub flow_off: f64,
    /// Debounce: an inspiration lasts at least this long, s (default 0.02).
    pub min_insp_time: f64,
    /// Flow rule: a candidate inspiration becomes a breath once it has
    /// inspired this volume since its start, m³ (default 0.5 mL); one whose
    /// flow falls to ≤ 0 before is noise and stays part of the expiration
    /// (docs/ventilation.md § Breaths). 0: every candidate is a breath.
    pub min_insp_volume: f64,
    /// Debounce: an expiration lasts at least this long before a new breath, s (default 0.02).
    pub min_exp_time: f64,
    /// Pressure rise of the ventilator, Pa (default 0.5 hPa): for the
    /// trigger delay, p_aw above its value before the effort onset by more
    /// than this; for pressure segmentation, p_aw above the reference PEEP.
    pub pressure_rise: f64,
    /// Effort onset: p_mus below −effort_onset, Pa (default 0: the first negative sample).
    pub effort_onset: f64,
    /// Nadir of p_mus (end of neural inspiration) confirmed once p_mus has
    /// risen above p_min + max(nadir_fraction·|p_min|, nadir_rise), fraction (default 0.02).
    pub nadir_fraction: f64,
    /// The absolute part of that rise, Pa (default 0): on a noisy p_mus,
    /// above the noise, so that a noise uptick during the descent does not
    /// confirm the nadir early (docs/ventilation.md § Efforts).
    #[serde(default)]
    pub nadir_rise: f64,
    /// Effort relaxed once p_mus ≥ −relax_fraction·|p_min|, fraction (default 0.1).
    pub relax_fraction: f64,
    /// Double triggering without p_mus (Thille et al. 2006): the expiratory
    /// time before a breath is shorter than this fraction of the mean T_i (default 0.5).
    pub double_trigger_te_fraction: f64,
    /// Premature cycling: cycling delay < −cycle_early, s (default 0.3).
    pub cycle_early: f64,
    /// Delayed cycling: cycling delay > cycle_late, s (default 0.3).
    pub cycle_late: f64,
    /// The ventilator's set (PCV, VC-AC) or backup (PSV) rate, 1/s (default
    /// 0: not known). An untriggered breath that starts at least
    /// (1 − mandatory_tolerance)/backup_rate after the previous breath's
    /// start (or the trace's first sample) is a mandatory, time-triggered
    /// breath, not an auto-trigger.
    pub backup_rate: f64,
    /// The tolerance of that interval, fraction (default 0.05: the breath
    /// starts as the segmentation sees them lag the ventilator's by a few
    /// samples, not always equally).
    pub mandatory_tolerance: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            segment_on: SegmentOn::Flow,
            flow_on: 0.05e-3,
            flow_off: 0.05e-3,
            min_insp_time: 0.02,
            min_insp_volume: 0.5e-6,
            min_exp_time: 0.02,
            pressure_rise: 50.0,
            effort_onset: 0.0,
            nadir_fraction: 0.02,
            nadir_rise: 0.0,
            relax_fraction: 0.1,
            double_trigger_te_fraction: 0.5,
            cycle_early: 0.3,
            cycle_late: 0.3,
            backup_rate: 0.0,
            mandatory_tolerance: 0.05,
        }
    }
}

/// A threshold outside its allowed range: the field, its value in the unit
/// it is set in (`--threshold`, docs/ventilation.md: L/s, hPa, s, or a
/// plain fraction) and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("ventilation threshold `{field}` = {}{} is out of range: allowed {allowed}", crate::units::fmt_edge(*.value), if .unit.is_empty() { String::new() } else { format!(" {}", .unit) })]
pub struct ThresholdError {
    pub field: &'static str,
    /// In `unit`.
    pub value: f64,
    pub unit: &'static str,
    pub allowed: &'static str,
}

impl Thresholds {
    /// Check every field is finite and inside its range.
    pub fn validate(&self) -> Result<(), ThresholdError> {
        use crate::units::{Unit, HPA, L_PER_S, ONE, SECOND};
        let check = |field, value: f64, unit: Unit, ok: bool, allowed| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                // a fraction is written bare
                let symbol = if unit == ONE { "" } else { unit.symbol };
                Err(ThresholdError { field, value: unit.from_si(value), unit: symbol, allowed })
            }
        };
        check("flow_on", self.flow_on, L_PER_S, self.flow_on > 0.0, "0 < flow_on")?;
        check("flow_off", self.flow_off, L_PER_S, self.flow_off >= 0.0, "0 ≤ flow_off")?;
        check("min_insp_time", self.min_insp_time, SECOND, self.min_insp_time >= 0.0, "0 ≤ min_insp_time")?;
        check("min_insp_volume", self.min_insp_volume, crate::units::ML, self.min_insp_volume >= 0.0, "0 ≤ min_insp_volume")?;
        check("min_exp_time", self.min_exp_time, SECOND, self.min_exp_time >= 0.0, "0 ≤ min_exp_time")?;
        check("pressure_rise", self.pressure_rise, HPA, self.pressure_rise > 0.0, "0 < pressure_rise")?;
        check("effort_onset", self.effort_onset, HPA, self.effort_onset >= 0.0, "0 ≤ effort_onset")?;
        let frac = |x: f64| x > 0.0 && x < 1.0;
        check("nadir_fraction", self.nadir_fraction, ONE, frac(self.nadir_fraction), "0 < nadir_fraction < 1")?;
        check("relax_fraction", self.relax_fraction, ONE, frac(self.relax_fraction), "0 < relax_fraction < 1")?;
        check("nadir_rise", self.nadir_rise, HPA, self.nadir_rise >= 0.0 && self.nadir_rise.is_finite(), "0 ≤ nadir_rise, finite")?;
        check(
            "double_trigger_te_fraction",
            self.double_trigger_te_fraction,
            ONE,
            self.double_trigger_te_fraction >= 0.0,
            "0 ≤ double_trigger_te_fraction",
        )?;
        check("cycle_early", self.cycle_early, SECOND, self.cycle_early >= 0.0, "0 ≤ cycle_early")?;
        check("cycle_late", self.cycle_late, SECOND, self.cycle_late >= 0.0, "0 ≤ cycle_late")?;
        check("backup_rate", self.backup_rate, crate::units::PER_MIN, self.backup_rate >= 0.0, "0 ≤ backup_rate (0: not known)")?;
        check(
            "mandatory_tolerance",
            self.mandatory_tolerance,
            ONE,
            (0.0..1.0).contains(&self.mandatory_tolerance),
            "0 ≤ mandatory_tolerance < 1",
        )?;
        Ok(())
    }
}
