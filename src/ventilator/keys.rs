//! The ventilator's key table: every numeric setting with its name, edge
//! unit (hPa, L/min, L, s, %, 1/min, …), allowed range in that unit and
//! description. The one definition used by `VentParams::validate`,
//! `testlung simulate --set ventilator.KEY=V`, the `Ventilator.fmu`
//! variable table and the parameter table of docs/ventilator.md
//! ([`markdown_table`], kept current by a test).

use crate::units::{self, Unit};

use super::params::{Mode, Trigger, VentError, VentParams};

/// One numeric setting. `get`/`set` read and write the SI value.
#[derive(Clone, Copy)]
pub struct Key {
    pub name: &'static str,
    pub unit: Unit,
    /// Allowed range at the edge (inclusive), in `unit`.
    pub min: f64,
    pub max: f64,
    pub description: &'static str,
    pub get: fn(&VentParams) -> f64,
    pub set: fn(&mut VentParams, f64),
}

impl Key {
    /// Refuse an SI value whose edge value is outside `min … max` (or not finite).
    pub fn check(&self, si: f64) -> Result<(), VentError> {
        let x = self.unit.from_si(si);
        // compare at the edge with a relative slack of 1e-12 so a bound given
        // exactly at the edge survives the SI round trip
        let slack = 1e-12 * self.max.abs().max(self.min.abs());
        if x.is_finite() && x >= self.min - slack && x <= self.max + slack {
            Ok(())
        } else {
            Err(VentError::OutOfRange {
                key: self.name,
                value: units::fmt_edge(x),
                unit: self.unit.symbol,
                min: units::fmt_edge(self.min),
                max: units::fmt_edge(self.max),
            })
        }
    }
    /// Set from a value in the edge unit, range-checked.
    pub fn set_edge(&self, p: &mut VentParams, x: f64) -> Result<(), VentError> {
        let si = self.unit.to_si(x);
        self.check(si)?;
        (self.set)(p, si);
        Ok(())
    }
    /// The current value in the edge unit.
    pub fn get_edge(&self, p: &VentParams) -> f64 {
        self.unit.from_si((self.get)(p))
    }
}

macro_rules! key {
    ($name:ident, $unit:expr, $min:expr, $max:expr, $desc:expr) => {
        Key {
            name: stringify!($name),
            unit: $unit,
            min: $min,
            max: $max,
            description: $desc,
            get: |p| p.$name,
            set: |p, x| p.$name = x,
        }
    };
}

/// Every numeric key, in the order of the docs and the FMU.
pub const KEYS: &[Key] = &[
    key!(peep, units::HPA, 0.0, 30.0, "PEEP: the airway pressure of expiration"),
    key!(p_insp, units::HPA, 0.0, 60.0, "PCV: inspiratory pressure above PEEP"),
    key!(p_support, units::HPA, 0.0, 60.0, "PSV: pressure support above PEEP"),
    key!(trigger_flow, units::L_PER_MIN, 0.1, 30.0, "Flow trigger: sensitivity (measured flow into the lung above it starts a breath)"),
    key!(trigger_pressure, units::HPA, 0.1, 20.0, "Pressure trigger: drop of the port pressure below PEEP that starts a breath"),
    key!(r_exp, units::HPA_S_PER_L, 0.0, 50.0, "Expiratory circuit resistance: p_aw = PEEP - r_exp*flow in expiration (0 = ideal PEEP source)"),
    key!(lockout, units::SECOND, 0.0, 5.0, "Trigger lockout: no trigger for this long after cycle-off"),
    key!(rise_time, units::SECOND, 0.0, 2.0, "PCV, PSV: rise time of the linear pressure ramp from PEEP to the target"),
    key!(cycle_off, units::PERCENT, 1.0, 90.0, "PSV: cycle to expiration when the flow falls below this % of the breath's peak flow"),
    key!(t_insp, units::SECOND, 0.1, 5.0, "PCV: inspiratory time (time-cycled)"),
    key!(t_insp_max, units::SECOND, 0.1, 5.0, "PSV, VC-AC: inspiratory time limit"),
    key!(rate, units::PER_MIN, 0.0, 60.0, "PCV, VC-AC: set rate; PSV: backup (apnea) rate; 0 = no mandatory breaths"),
    key!(vt, units::LITRE, 0.01, 2.0, "VC-AC: set tidal volume (volume-cycled on the integrated measured flow)"),
    key!(insp_flow, units::L_PER_MIN, 1.0, 120.0, "VC-AC: inspiratory flow target (square wave)"),
    key!(vc_compliance, units::L_PER_HPA, 1e-4, 1.0, "VC-AC: compliance of the flow-source realisation, p = PEEP + (e + integral(e dt)/vc_ti)/vc_compliance, e = V_ref - V"),
    key!(vc_ti, units::SECOND, 0.01, 10.0, "VC-AC: integral time of the volume-error PI law"),
    key!(p_max, units::HPA, 5.0, 100.0, "Pressure limit: p_aw never exceeds it"),
    key!(ts, units::SECOND, 1e-4, 0.1, "Sample step of the ventilator"),
];

/// The key named `name`.
pub fn by_name(name: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.name == name)
}

/// Every key name, `mode` and `trigger` first, comma-separated.
pub fn names() -> String {
    let mut v = vec!["mode", "trigger"];
    v.extend(KEYS.iter().map(|k| k.name));
    v.join(", ")
}

/// The parameter table of docs/ventilator.md (Markdown), generated from [`KEYS`]
/// and [`VentParams::default`].
pub fn markdown_table() -> String {
    let d = VentParams::default();
    let mut s = String::from("| key | unit | default | range | description |\n|---|---|---|---|---|\n");
    s += &format!(
        "| `mode` | – | {} | {} | pcv = pressure control A/C, psv = pressure support, vcv = volume control A/C, cpap |\n",
        d.mode.name(),
        Mode::NAMES.join(", ")
    );
    s += &format!("| `trigger` | – | {} | flow, pressure, off | what starts a patient-triggered breath |\n", Trigger::name(d.trigger));
    for k in KEYS {
        s += &format!(
            "| `{}` | {} | {} | {} … {} | {} |\n",
            k.name,
            k.unit.symbol,
            units::fmt_edge(k.get_edge(&d)),
            units::fmt_edge(k.min),
            units::fmt_edge(k.max),
            k.description
        );
    }
    s
}
