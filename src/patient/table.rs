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

/// Write the preset `name` into `p` (lung, effort and patient fields, and
/// the breath analysis' flow thresholds `monitor.breath_flow_on`/`_off`;
/// the other sections are untouched). The error lists the presets.
pub fn apply_preset(p: &mut Params, name: &str) -> Result<(), PatientError> {
    let preset = presets::find(name)?;
    apply_config(p, &preset.config())?;
    p.patient.preset = preset.name.to_string();
    // the breath analysis sized for the patient's flow
    let th = crate::ventilation::Thresholds::default();
    let flow = |f: f64| preset.breath_flow_l_s.map_or(f, |x| crate::units::L_PER_S.to_si(x));
    p.monitor.breath_flow_on = flow(th.flow_on);
    p.monitor.breath_flow_off = flow(th.flow_off);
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

/// The lung `p` simulates, in one line (the header of `simulate` and
/// `simulate --ventilator`): the preset it came from (and whether given
/// keys changed it), the airway law with K1/K2 per direction, the
/// compliance law, the compartments, the tube and the effort — each from the
/// fields the run uses ([`structured`]), never a key the model ignores
/// (the linear C under the sigmoid law, [`super::unused`]).
pub fn describe(p: &Params) -> String {
    use crate::units::{self, HPA_S2_PER_L2, HPA_S_PER_L, LITRE, L_PER_HPA};
    if p.reference.source == crate::params::FlowSource::Replay {
        return format!(
            "no lung model: the reference flow is replayed from {} (scale {})",
            p.reference.replay_file,
            units::fmt_edge(p.reference.replay_scale)
        );
    }
    let r = |x: f64| format!("{} {}", HPA_S_PER_L.fmt_si(x), HPA_S_PER_L.symbol);
    let k2 = |x: f64| format!("{} {}", HPA_S2_PER_L2.fmt_si(x), HPA_S2_PER_L2.symbol);
    let c = |x: f64| format!("{} {}", L_PER_HPA.fmt_si(x), L_PER_HPA.symbol);
    let law = |k1: f64, kk2: f64| if kk2 > 0.0 { format!("K1 {} + K2 {}", r(k1), k2(kk2)) } else { format!("R {}", r(k1)) };
    let x = &p.patient;
    let cfg = structured(p).ok();
    let mut parts = Vec::new();
    // where it came from
    let paper = cfg.as_ref().is_some_and(is_paper);
    let mut from = Params::default();
    let name = x.preset.as_str();
    let head = if !name.is_empty() && apply_preset(&mut from, name).is_ok() {
        let same = cfg.is_some() && structured(&from).ok() == cfg;
        format!("patient {name}{}", if same { "" } else { " (changed by the given keys)" })
    } else {
        "patient (custom)".to_string()
    };
    parts.push(format!("{head}{}", if paper { ", the paper's lung model (14)–(17)" } else { "" }));
    // airway
    let insp = law(p.lung.resistance, x.k2);
    parts.push(if x.resistance_exp > 0.0 {
        format!("airway inspiration {insp}, expiration {}", law(x.resistance_exp, x.k2_exp))
    } else if x.k2 > 0.0 {
        format!("airway Rohrer {insp} both ways")
    } else {
        format!("airway {insp}")
    });
    // compartment 1's elastic law
    let c1 = match x.compliance_model {
        ComplianceModel::Linear => format!("C {}", c(p.lung.compliance)),
        ComplianceModel::Sigmoid => format!(
            "sigmoid compliance a {} L, b {} L, c {} hPa, d {} hPa",
            LITRE.fmt_si(x.sigmoid_a),
            LITRE.fmt_si(x.sigmoid_b),
            units::HPA.fmt_si(x.sigmoid_c),
            units::HPA.fmt_si(x.sigmoid_d)
        ),
    };
    if x.compartments >= 2 {
        parts.push(format!(
            "two compartments: 1 R {}, {c1}; 2 R {}, C {}",
            r(x.resistance_1),
            r(x.resistance_2),
            c(x.compliance_2)
        ));
    } else if x.resistance_1 > 0.0 {
        parts.push(format!("{c1}, R₁ {} in series", r(x.resistance_1)));
    } else {
        parts.push(c1);
    }
    parts.push(if x.tube_id > 0.0 {
        match Ett::from_id_mm(units::to_mm(x.tube_id)) {
            Ok(t) => {
                let k = t.coefficients();
                format!("tube {} mm in series (K1 {} + K2 {})", super::tube_name(x.tube_id), r(k.k1), k2(k.k2))
            }
            Err(_) => format!("tube {} mm", super::tube_name(x.tube_id)),
        }
    } else {
        "no tube".to_string()
    });
    // effort
    let e = &p.effort;
    let hpa = |v: f64| units::HPA.fmt_si(v);
    let rate = units::fmt_edge(e.rate * 60.0);
    let pct = |v: f64| units::fmt_edge(100.0 * v);
    let shape = x.shape.name();
    let effort = if !e.enabled {
        "no effort (passive lung)".to_string()
    } else {
        match x.shape {
            ShapeKind::Paper | ShapeKind::Continuous => format!(
                "effort {shape} {} hPa, {rate} /min, T_i {} s, T_e {} s",
                hpa(e.amplitude),
                units::fmt_edge(e.t_insp),
                units::fmt_edge(e.t_exp)
            ),
            ShapeKind::HalfSine => format!("effort {shape} {} hPa, {rate} /min, T_i {} s", hpa(e.amplitude), units::fmt_edge(e.t_insp)),
            ShapeKind::Trapezoid => format!(
                "effort {shape} {} hPa, {rate} /min, rise {} %, hold {} %, release {} %",
                hpa(e.amplitude),
                pct(x.rise),
                pct(x.hold),
                pct(x.release)
            ),
            ShapeKind::Fresnel => format!("effort {shape} P0.1 {} hPa, {rate} /min (T_i = T/3)", hpa(x.p01)),
        }
    };
    let mut extras = Vec::new();
    if x.cv_rate > 0.0 || x.cv_amplitude > 0.0 {
        extras.push(format!("CV rate {} %, amplitude {} % (seed {})", pct(x.cv_rate), pct(x.cv_amplitude), x.variability_seed));
    }
    if x.sigh_every > 0 && e.enabled {
        extras.push(format!("a sigh every {} breaths (×{})", x.sigh_every, units::fmt_edge(x.sigh_factor)));
    }
    if x.cough_every > 0 {
        extras.push(format!("a cough every {} breaths ({} hPa, {} s)", x.cough_every, hpa(x.cough_amplitude), units::fmt_edge(x.cough_duration)));
    }
    if x.apnea_every > 0 {
        extras.push(format!("an apnea after every {} breaths ({} s)", x.apnea_every, units::fmt_edge(x.apnea_duration)));
    }
    parts.push(if extras.is_empty() { effort } else { format!("{effort}, {}", extras.join(", ")) });
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset(name: &str) -> Params {
        let mut p = Params::default();
        apply_preset(&mut p, name).unwrap();
        p
    }

    /// The header says the law the run uses: the sigmoid (not the linear C
    /// it ignores), Rohrer K1/K2 per direction, both compartments, the tube.
    #[test]
    fn describe_names_the_lung_that_runs() {
        let d = describe(&Params::default());
        assert_eq!(
            d,
            "patient paper, the paper's lung model (14)–(17); airway R 1 hPa.s/L; C 0.015 L/hPa; no tube; effort paper 10 hPa, 15 /min, T_i 1.3 s, T_e 1.5 s"
        );
        let mut p = preset("ards_severe");
        p.lung.compliance = units_c(0.1);
        let d = describe(&p);
        assert!(d.starts_with("patient ards_severe; airway R 15 hPa.s/L; sigmoid compliance a -0.04 L, b 1.2 L, c 20 hPa, d 6 hPa;"), "{d}");
        assert!(!d.contains("0.1 L/hPa") && !d.contains("changed"), "{d}");
        let d = describe(&preset("copd"));
        assert!(d.contains("airway inspiration K1 8 hPa.s/L + K2 4 hPa.s2/L2, expiration K1 14 hPa.s/L + K2 8 hPa.s2/L2; C 0.06 L/hPa"), "{d}");
        let d = describe(&preset("two_compartment"));
        assert!(d.contains("airway R 5 hPa.s/L; two compartments: 1 R 2 hPa.s/L, C 0.03 L/hPa; 2 R 20 hPa.s/L, C 0.02 L/hPa; no tube"), "{d}");
        let mut p = preset("normal_adult");
        p.patient.tube_id = crate::units::mm(7.0);
        let d = describe(&p);
        assert!(d.contains("patient normal_adult (changed by the given keys)") && d.contains("tube 7.0 mm in series (K1 1.9"), "{d}");
        p.patient.k2 = crate::units::HPA_S2_PER_L2.to_si(3.0);
        assert!(describe(&p).contains("airway Rohrer K1 5 hPa.s/L + K2 3 hPa.s2/L2 both ways"), "{}", describe(&p));
        let d = describe(&preset("child_1y"));
        assert!(d.contains("effort half-sine 7 hPa, 30 /min, T_i 0.8 s") && !d.contains("T_e"), "{d}");
    }

    fn units_c(l_per_hpa: f64) -> f64 {
        crate::units::L_PER_HPA.to_si(l_per_hpa)
    }
}
