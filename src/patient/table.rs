//! The patient as the variable table sees it: flat fields in
//! [`Params`] (`lung.*`, `effort.*`, [`PatientParams`]) ↔ the structured
//! [`PatientConfig`] of the library.
//!
//! - [`config_of`]: the patient a parameter set describes, or `None` when it
//!   is exactly the paper's lung (14)–(17) — one compartment, linear R and
//!   C, the paper's effort, no variability, sighs, coughs or apneas — which
//!   runs on [`crate::lung::Lung`] (so the paper's experiments keep their
//!   numbers bit for bit).
//! - [`apply_preset`]: write a named preset into the flat fields (every
//!   patient field is reset first, so a preset is the same whatever was set
//!   before it).

use super::compliance::Compliance;
use super::effort::{Apnea, Cough, EffortConfig, EffortShape, Sigh, Variability};
use super::mechanics::{Compartment, Mechanics};
use super::presets;
use super::resistance::{Airway, Ett, Rohrer};
use super::{PatientConfig, PatientError};
use crate::params::{ComplianceModel, EffortParams, LungParams, Params, PatientParams, ShapeKind};

/// The patient `p` describes (`None`: the paper's lung, see the module doc).
pub fn config_of(p: &Params) -> Result<Option<PatientConfig>, PatientError> {
    let cfg = structured(p)?;
    Ok((!is_paper(&cfg)).then_some(cfg))
}

/// The structured patient of `p`, paper case included.
pub fn structured(p: &Params) -> Result<PatientConfig, PatientError> {
    let x = &p.patient;
    let insp = Rohrer { k1: p.lung.resistance, k2: x.k2 };
    let exp = if x.resistance_exp > 0.0 { Rohrer { k1: x.resistance_exp, k2: x.k2_exp } } else { insp };
    let mut airway = Airway { insp, exp };
    if x.tube_id > 0.0 {
        airway = airway.with_tube(Ett::from_id_mm(crate::units::to_mm(x.tube_id))?.coefficients());
    }
    let c1 = match x.compliance_model {
        ComplianceModel::Linear => Compliance::Linear { c: p.lung.compliance },
        ComplianceModel::Sigmoid => Compliance::Sigmoid { a: x.sigmoid_a, b: x.sigmoid_b, c: x.sigmoid_c, d: x.sigmoid_d },
    };
    if x.compartments == 2 && !(x.resistance_1 > 0.0) {
        // the mechanics would refuse it as patient.compartment[0]: name the key the user sets
        return Err(PatientError::param(
            "lung.resistance_1",
            crate::units::HPA_S_PER_L.from_si(x.resistance_1),
            "hPa.s/L",
            "> 0 with lung.compartments = 2 (the default 0 is for one compartment)",
        ));
    }
    let mut compartments = vec![Compartment { resistance: x.resistance_1, compliance: c1 }];
    if x.compartments == 2 {
        compartments.push(Compartment { resistance: x.resistance_2, compliance: Compliance::Linear { c: x.compliance_2 } });
    }
    Ok(PatientConfig { mechanics: Mechanics { airway, compartments }, effort: effort_of(&p.effort, x) })
}

/// The effort of the flat fields.
pub fn effort_of(e: &EffortParams, x: &PatientParams) -> EffortConfig {
    let shape = match x.shape {
        ShapeKind::Paper => EffortShape::Paper,
        ShapeKind::Continuous => EffortShape::PaperContinuous,
        ShapeKind::HalfSine => EffortShape::HalfSine,
        ShapeKind::Trapezoid => EffortShape::Trapezoid { rise: x.rise, hold: x.hold, release: x.release },
        ShapeKind::Fresnel => EffortShape::Fresnel { p01: x.p01 },
    };
    EffortConfig {
        enabled: e.enabled,
        shape,
        amplitude: e.amplitude,
        rate: e.rate,
        t_insp: e.t_insp,
        t_exp: e.t_exp,
        variability: (x.cv_rate > 0.0 || x.cv_amplitude > 0.0).then_some(Variability {
            cv_rate: x.cv_rate,
            cv_amplitude: x.cv_amplitude,
            seed: x.variability_seed,
        }),
        sigh: (x.sigh_every > 0).then_some(Sigh { every: x.sigh_every, factor: x.sigh_factor }),
        cough: (x.cough_every > 0).then_some(Cough { every: x.cough_every, amplitude: x.cough_amplitude, duration: x.cough_duration }),
        apnea: (x.apnea_every > 0).then_some(Apnea { every: x.apnea_every, duration: x.apnea_duration }),
    }
}

/// Whether `cfg` is the paper's lung (14)–(17) (any R, C, p̂, rate, T_i, T_e).
pub fn is_paper(cfg: &PatientConfig) -> bool {
    let m = &cfg.mechanics;
    let e = &cfg.effort;
    m.n() == 1
        && m.airway.is_linear()
        && m.compartments[0].resistance == 0.0
        && m.compartments[0].compliance.is_linear()
        && e.shape == EffortShape::Paper
        && e.variability.is_none()
        && e.sigh.is_none()
        && e.cough.is_none()
        && e.apnea.is_none()
}

/// Write the preset `name` into `p` (lung, effort and patient fields; the
/// other sections are untouched). The error lists the presets.
pub fn apply_preset(p: &mut Params, name: &str) -> Result<(), PatientError> {
    let preset = presets::find(name)?;
    apply_config(p, &preset.config())?;
    p.patient.preset = preset.name.to_string();
    Ok(())
}

/// Write a structured patient into the flat fields (after resetting them).
/// A second compartment must be linear (the table has no sigmoid for it).
pub fn apply_config(p: &mut Params, cfg: &PatientConfig) -> Result<(), PatientError> {
    let mut x = PatientParams::default();
    let mut lung = LungParams::default();
    let m = &cfg.mechanics;
    lung.resistance = m.airway.insp.k1;
    x.k2 = m.airway.insp.k2;
    if m.airway.exp != m.airway.insp {
        x.resistance_exp = m.airway.exp.k1;
        x.k2_exp = m.airway.exp.k2;
    }
    let Some(c1) = m.compartments.first() else {
        return Err(PatientError::param("lung.compartments", 0.0, "", "1 or 2"));
    };
    x.resistance_1 = c1.resistance;
    match c1.compliance {
        Compliance::Linear { c } => lung.compliance = c,
        Compliance::Sigmoid { a, b, c, d } => {
            x.compliance_model = ComplianceModel::Sigmoid;
            (x.sigmoid_a, x.sigmoid_b, x.sigmoid_c, x.sigmoid_d) = (a, b, c, d);
        }
    }
    x.compartments = m.n() as u32;
    if let Some(c2) = m.compartments.get(1) {
        x.resistance_2 = c2.resistance;
        match c2.compliance {
            Compliance::Linear { c } => x.compliance_2 = c,
            Compliance::Sigmoid { .. } => {
                return Err(PatientError::param("lung.compliance_2", f64::NAN, "L/hPa", "a linear second compartment"))
            }
        }
    }
    let e = &cfg.effort;
    let effort = EffortParams { enabled: e.enabled, amplitude: e.amplitude, rate: e.rate, t_insp: e.t_insp, t_exp: e.t_exp };
    x.shape = match e.shape {
        EffortShape::Paper => ShapeKind::Paper,
        EffortShape::PaperContinuous => ShapeKind::Continuous,
        EffortShape::HalfSine => ShapeKind::HalfSine,
        EffortShape::Trapezoid { rise, hold, release } => {
            (x.rise, x.hold, x.release) = (rise, hold, release);
            ShapeKind::Trapezoid
        }
        EffortShape::Fresnel { p01 } => {
            x.p01 = p01;
            ShapeKind::Fresnel
        }
    };
    if let Some(v) = e.variability {
        (x.cv_rate, x.cv_amplitude, x.variability_seed) = (v.cv_rate, v.cv_amplitude, v.seed);
    }
    if let Some(s) = e.sigh {
        (x.sigh_every, x.sigh_factor) = (s.every, s.factor);
    }
    if let Some(c) = e.cough {
        (x.cough_every, x.cough_amplitude, x.cough_duration) = (c.every, c.amplitude, c.duration);
    }
    if let Some(a) = e.apnea {
        (x.apnea_every, x.apnea_duration) = (a.every, a.duration);
    }
    x.preset = String::new();
    p.patient = x;
    p.lung = lung;
    p.effort = effort;
    Ok(())
}
