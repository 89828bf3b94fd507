//! The clinical edge of the ventilation analysis: the units a breath record
//! is written in, and the one table of its columns (`breaths.csv`).
//!
//! Units missing from [`crate::units`] are defined here (mL, mL/s, cmH₂O,
//! kPa, hPa·s, J, J/L) with the same [`Unit`] type, so they can move there
//! unchanged.

use crate::units::{self, BaseUnit, Unit};

use super::analyzer::{Breath, Summary};

const PASCAL: BaseUnit = BaseUnit { kg: 1, m: -1, s: -2, a: 0, rad: 0 };
const CUBIC_METRE: BaseUnit = BaseUnit { kg: 0, m: 3, s: 0, a: 0, rad: 0 };
const CUBIC_METRE_PER_SECOND: BaseUnit = BaseUnit { kg: 0, m: 3, s: -1, a: 0, rad: 0 };

/// Millilitre: 1 mL = 1e-6 m³.
pub const ML: Unit = Unit { symbol: "mL", factor: 1e-6, base: CUBIC_METRE };
/// Millilitre per second: 1 mL/s = 1e-6 m³/s.
pub const ML_PER_S: Unit = Unit { symbol: "mL/s", factor: 1e-6, base: CUBIC_METRE_PER_SECOND };
/// Centimetre of water: 1 cmH2O = 98.0665 Pa (conventional, g_n = 9.80665 m/s²).
pub const CMH2O: Unit = Unit { symbol: "cmH2O", factor: 98.0665, base: PASCAL };
/// Kilopascal: 1 kPa = 1000 Pa.
pub const KPA: Unit = Unit { symbol: "kPa", factor: 1000.0, base: PASCAL };
/// Pressure–time product hPa·s = 100 Pa·s.
pub const HPA_S: Unit = Unit { symbol: "hPa.s", factor: 100.0, base: BaseUnit { kg: 1, m: -1, s: -1, a: 0, rad: 0 } };
/// Joule.
pub const JOULE: Unit = Unit { symbol: "J", factor: 1.0, base: BaseUnit { kg: 1, m: 2, s: -2, a: 0, rad: 0 } };
/// Joule per litre: 1 J/L = 1000 J/m³ (= Pa).
pub const J_PER_L: Unit = Unit { symbol: "J/L", factor: 1e3, base: PASCAL };

/// Flow units `analyze --flow-unit` accepts.
pub const FLOW_UNITS: [Unit; 3] = [units::L_PER_S, units::L_PER_MIN, ML_PER_S];
/// Pressure units `analyze --pressure-unit` accepts.
pub const PRESSURE_UNITS: [Unit; 3] = [units::HPA, CMH2O, KPA];
/// Volume units of a volume column.
pub const VOLUME_UNITS: [Unit; 2] = [units::LITRE, ML];

/// Millisecond, for a time column exported in ms.
pub const MS: Unit = Unit { symbol: "ms", factor: 1e-3, base: BaseUnit { kg: 0, m: 0, s: 1, a: 0, rad: 0 } };
/// Time units of the time column (`analyze --time-unit`).
pub const TIME_UNITS: [Unit; 2] = [units::SECOND, MS];

/// Other spellings of the symbols above that exports use: `mbar` is hPa
/// (1 mbar = 1 hPa, the Dräger unit), `lpm` is L/min, `sec` is s, `msec` is ms.
const ALIASES: [(&str, &str); 4] = [("mbar", "hpa"), ("lpm", "l/min"), ("sec", "s"), ("msec", "ms")];

/// A symbol as compared: lower case, no spaces, `₂` as `2`, `·` as `.`
/// (`cm H₂O`, `CMH2O` and `cmH2O` are one unit; so are `L/min` and `l/min`).
fn normalized(symbol: &str) -> String {
    let s: String = symbol.chars().filter(|c| !c.is_whitespace()).map(|c| match c {
        '₂' => '2',
        '·' => '.',
        c => c,
    }).collect::<String>().to_lowercase();
    ALIASES.iter().find(|(a, _)| *a == s).map(|(_, b)| b.to_string()).unwrap_or(s)
}

/// Look a unit up by symbol in one of the lists above (case, spaces, `₂`
/// and the [`ALIASES`] do not matter).
pub fn find(list: &[Unit], symbol: &str) -> Option<Unit> {
    let want = normalized(symbol);
    list.iter().copied().find(|u| normalized(u.symbol) == want)
}

/// Symbols of a list, for messages (`L/s|L/min|mL/s`).
pub fn symbols(list: &[Unit]) -> String {
    list.iter().map(|u| u.symbol).collect::<Vec<_>>().join("|")
}

type Get = fn(&Breath) -> Option<f64>;

/// One column of `breaths.csv`: name, unit, getter (SI).
pub struct Column {
    pub name: &'static str,
    pub unit: Unit,
    pub get: Get,
}

const S: Unit = units::SECOND;
const ONE: Unit = units::ONE;

macro_rules! col {
    ($name:literal, $unit:expr, $f:expr) => {
        Column { name: $name, unit: $unit, get: $f }
    };
}

/// The columns of `breaths.csv` in order (then `asynchrony`, the flag names).
pub const COLUMNS: &[Column] = &[
    col!("index", ONE, |b| Some(b.index as f64)),
    col!("t_start", S, |b| Some(b.t_start)),
    col!("t_insp_end", S, |b| Some(b.t_insp_end)),
    col!("t_end", S, |b| Some(b.t_end)),
    col!("t_i", S, |b| Some(b.t_i)),
    col!("t_e", S, |b| Some(b.t_e)),
    col!("rate", units::PER_MIN, |b| Some(b.rate)),
    col!("ie_ratio", ONE, |b| Some(b.ie_ratio)),
    col!("vt_insp", ML, |b| Some(b.vt_insp)),
    col!("vt_exp", ML, |b| Some(b.vt_exp)),
    col!("pip", units::HPA, |b| Some(b.pip)),
    col!("peep", units::HPA, |b| Some(b.peep)),
    col!("p_mean", units::HPA, |b| Some(b.p_mean)),
    col!("flow_insp_peak", units::L_PER_S, |b| Some(b.flow_insp_peak)),
    col!("flow_exp_peak", units::L_PER_S, |b| Some(b.flow_exp_peak)),
    col!("ptp", HPA_S, |b| Some(b.ptp)),
    col!("work_vent", JOULE, |b| Some(b.work_vent)),
    col!("work_vent_per_l", J_PER_L, |b| Some(b.work_vent_per_volume)),
    col!("triggered", ONE, |b| b.triggered.map(|x| x as u8 as f64)),
    col!("mandatory", ONE, |b| b.mandatory.map(|x| x as u8 as f64)),
    col!("effort_onset", S, |b| b.effort_onset),
    col!("trigger_delay_pressure", S, |b| b.trigger_delay_pressure),
    col!("trigger_delay_flow", S, |b| b.trigger_delay_flow),
    col!("trigger_pressure_drop", units::HPA, |b| b.trigger_pressure_drop),
    col!("ptp_trigger", HPA_S, |b| b.ptp_trigger),
    col!("neural_insp_end", S, |b| b.neural_insp_end),
    col!("cycling_delay", S, |b| b.cycling_delay),
    col!("work_patient", JOULE, |b| b.work_patient),
    col!("peep_intrinsic", units::HPA, |b| b.peep_intrinsic),
    col!("ineffective_efforts", ONE, |b| Some(b.ineffective_efforts as f64)),
    col!("asynchrony_code", ONE, |b| Some(b.asynchrony.0 as f64)),
];

/// The header line of `breaths.csv` (`name [unit]`, no newline).
pub fn header() -> String {
    let mut s: Vec<String> = COLUMNS.iter().map(|c| format!("{} [{}]", c.name, c.unit.symbol)).collect();
    s.push("asynchrony".into());
    s.join(",")
}

/// One row of `breaths.csv` in clinical units (an empty cell: not computable).
pub fn row(b: &Breath) -> String {
    let mut s = String::with_capacity(400);
    for c in COLUMNS {
        if let Some(x) = (c.get)(b) {
            s += &format!("{}", c.unit.from_si(x));
        }
        s.push(',');
    }
    s += &b.asynchrony.names();
    s
}

/// The summary in clinical units, as a JSON object: counts, the index, the
/// means, and which metric groups were computable.
pub fn summary_json(s: &Summary) -> serde_json::Value {
    let conv = |x: Option<f64>, u: Unit| x.map(|v| u.from_si(v));
    serde_json::json!({
        "samples": s.samples,
        "duration_s": s.duration,
        "breaths": s.breaths,
        "computable": {
            "ventilator_side": s.breaths > 0,
            "volume_from": if s.has_volume { "volume column" } else { "integrated flow (trapezoid)" },
            "patient_side": s.has_p_mus,
            "asynchrony": if s.has_p_mus { "all types (p_mus given)" } else { "double triggering only (Thille et al. 2006 waveform rule); the rest need p_mus" },
            "intrinsic_peep": s.has_p_alv,
        },
        "efforts": s.has_p_mus.then_some(s.efforts),
        "asynchrony": {
            "ineffective_efforts": s.has_p_mus.then_some(s.ineffective_efforts),
            "double_triggers": s.double_triggers,
            "auto_triggers": s.has_p_mus.then_some(s.auto_triggers),
            "mandatory_breaths": s.has_p_mus.then_some(s.mandatory_breaths),
            "premature_cycles": s.has_p_mus.then_some(s.premature_cycles),
            "delayed_cycles": s.has_p_mus.then_some(s.delayed_cycles),
            "reverse_triggers": s.has_p_mus.then_some(s.reverse_triggers),
            "asynchronous_breaths": s.asynchronous_breaths,
            "events": s.events(),
            "index_percent": s.asynchrony_index,
        },
        "means": {
            "vt_insp_mL": conv(s.vt_insp_mean, ML),
            "vt_exp_mL": conv(s.vt_exp_mean, ML),
            "pip_hPa": conv(s.pip_mean, units::HPA),
            "peep_hPa": conv(s.peep_mean, units::HPA),
            "t_i_s": s.t_i_mean,
            "rate_per_min": conv(s.rate_mean, units::PER_MIN),
            "trigger_delay_pressure_s": s.trigger_delay_pressure_mean,
            "trigger_delay_flow_s": s.trigger_delay_flow_mean,
            "cycling_delay_s": s.cycling_delay_mean,
        },
        "unresolved_cycling": s.unresolved_cycling,
    })
}
