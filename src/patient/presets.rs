//! Named patients. Each preset gives mechanics, effort, the tidal-volume
//! range it is meant to produce (so a rig can be sized for it) and its
//! sources; docs/patients.md has the table with what was verified in each
//! source. Values are in clinical units here (the edge) and converted once.

use super::compliance::Compliance;
use super::effort::{EffortConfig, EffortShape};
use super::mechanics::{Compartment, Mechanics};
use super::resistance::{Airway, Rohrer};
use super::{PatientConfig, PatientError};
use crate::params::RigSize;
use crate::units;

/// A named patient.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    /// Tidal-volume range the preset needs, L, from CPAP 5 hPa (unassisted,
    /// lower end ≥ the physiological minimum: 5 mL/kg normal/COPD, 4 mL/kg
    /// obese (predicted weight 70 kg) and neonates, 3 mL/kg ARDS/restrictive)
    /// to pressure support +10 hPa (upper end 20 mL/kg): the volume
    /// excursion a rig must hold for it.
    pub vt_range_l: (f64, f64),
    /// Body weight the range refers to, kg.
    pub weight_kg: f64,
    pub source: &'static str,
    /// The virtual rig the preset needs (its `vt_range_l` upper end fits).
    pub rig: RigSize,
    /// The on-line analysis' flow thresholds for this patient
    /// (`monitor.breath_flow_on`, `monitor.breath_flow_off`), L/s, where the
    /// default (0.05 L/s, `ventilation::Thresholds`) is too large: ≈ 10 % of
    /// its peak inspiratory flow at CPAP 5 hPa (a preterm's peak is 0.038
    /// L/s: with 0.05 its breaths are not seen). None: the default.
    pub breath_flow_l_s: Option<f64>,
    build: fn() -> PatientConfig,
}

impl Preset {
    pub fn config(&self) -> PatientConfig {
        (self.build)()
    }
}

fn one(r_hpa_s_l: f64, c_l_hpa: f64) -> Mechanics {
    Mechanics::one(units::HPA_S_PER_L.to_si(r_hpa_s_l), units::L_PER_HPA.to_si(c_l_hpa))
}

fn effort(shape: EffortShape, amp_hpa: f64, rate_min: f64, ti: f64, te: f64) -> EffortConfig {
    EffortConfig { shape, amplitude: units::hpa(amp_hpa), rate: rate_min / 60.0, t_insp: ti, t_exp: te, ..EffortConfig::paper() }
}

use EffortShape::{HalfSine, Paper, PaperContinuous};

/// Every preset.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        description: "the paper's reference lung (14)–(17): R 1 hPa·s/L, C 0.015 L/hPa, 10 hPa, 15/min",
        vt_range_l: (0.1, 0.4),
        weight_kg: f64::NAN,
        source: "Lohse et al., Robust Flow Control in a Mechatronic Test Lung with Spontaneous Breathing, §II-E",
        rig: RigSize::Paper,
        breath_flow_l_s: None,
        build: PatientConfig::paper,
    },
    Preset {
        name: "normal_adult",
        description: "healthy adult, C 50 mL/hPa, R 5 hPa·s/L (no tube), 15/min",
        vt_range_l: (0.35, 1.4),
        weight_kg: 70.0,
        source: "ISO 80601-2-12 test-lung set C 50 mL/hPa / R 5 hPa·s/L (via the project's lead list, standard not read)",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig { mechanics: one(5.0, 0.05), effort: effort(PaperContinuous, 8.0, 15.0, 1.2, 1.6) },
    },
    Preset {
        name: "ards_mild",
        description: "ARDS mild: C 40 mL/hPa, R 10 hPa·s/L, 17/min",
        vt_range_l: (0.21, 1.4),
        weight_kg: 70.0,
        source: "rates and R range of Arnal et al. 2013/2018 as quoted by the Pulse engine validation (not verified)",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig { mechanics: one(10.0, 0.04), effort: effort(PaperContinuous, 7.0, 17.0, 1.0, 1.4) },
    },
    Preset {
        name: "ards_moderate",
        description: "ARDS moderate: C 30 mL/hPa, R 12 hPa·s/L, 20/min",
        vt_range_l: (0.21, 1.4),
        weight_kg: 70.0,
        source: "as ards_mild (not verified)",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig { mechanics: one(12.0, 0.03), effort: effort(PaperContinuous, 9.0, 20.0, 0.9, 1.2) },
    },
    Preset {
        name: "ards_severe",
        description: "ARDS severe: Venegas sigmoid a −0.04 L, b 1.2 L, c 20 hPa, d 6 hPa (≈ 27 mL/hPa at 10 hPa), R 15, 25/min",
        vt_range_l: (0.21, 1.4),
        weight_kg: 70.0,
        source: "sigmoid of Venegas, Harris, Simon 1998 (form only; parameters illustrative, not a fit); rate as ards_mild",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig {
            mechanics: Mechanics {
                airway: Airway::linear(units::HPA_S_PER_L.to_si(15.0)),
                compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::sigmoid_clinical(-0.04, 1.2, 20.0, 6.0) }],
            },
            effort: effort(PaperContinuous, 13.0, 25.0, 0.8, 1.0),
        },
    },
    Preset {
        name: "copd",
        description: "COPD: Rohrer insp K1 8 / K2 4, exp K1 14 / K2 8 (hPa·s/L, hPa·s²/L²), C 60 mL/hPa, 14/min",
        vt_range_l: (0.35, 1.4),
        weight_kg: 70.0,
        source: "R 17–26 (with tube), C 46–61 mL/cmH2O, 12–15/min of Arnal et al. as quoted by Pulse (not verified); Rohrer form",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig {
            mechanics: Mechanics {
                airway: Airway { insp: Rohrer::from_clinical(8.0, 4.0), exp: Rohrer::from_clinical(14.0, 8.0) },
                compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::linear_l_per_hpa(0.06) }],
            },
            effort: effort(PaperContinuous, 9.0, 14.0, 1.0, 2.0),
        },
    },
    Preset {
        name: "restrictive",
        description: "restrictive: C 25 mL/hPa, R 6 hPa·s/L, 22/min",
        vt_range_l: (0.21, 1.4),
        weight_kg: 70.0,
        source: "representative values (no source verified); profile named as in Chen et al. 2023, Eur J Med Res (bench profiles)",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig { mechanics: one(6.0, 0.025), effort: effort(PaperContinuous, 9.5, 22.0, 0.9, 1.3) },
    },
    Preset {
        name: "obese",
        description: "obese: C 35 mL/hPa, R 8 hPa·s/L, 18/min",
        vt_range_l: (0.28, 1.4),
        weight_kg: 70.0,
        source: "representative values (no source verified)",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig { mechanics: one(8.0, 0.035), effort: effort(PaperContinuous, 9.0, 18.0, 1.1, 1.5) },
    },
    Preset {
        name: "child_1y",
        description: "child ≈1 y (9.9 kg): C 14.6 mL/hPa, R 23 hPa·s/L, 30/min",
        vt_range_l: (0.04, 0.198),
        weight_kg: 9.9,
        source: "Thorax, infant lung function table (second test at 55.9 weeks: Crs 145.5 mL/kPa, Raw 2.33 kPa·s/L, 30/min); authors not verified",
        rig: RigSize::Paper,
        breath_flow_l_s: Some(0.02),
        build: || PatientConfig { mechanics: one(23.3, 0.01455), effort: effort(HalfSine, 7.0, 30.0, 0.8, 1.2) },
    },
    Preset {
        name: "neonate_term",
        description: "term neonate (3.5 kg): C 3.2 mL/hPa, R 38 hPa·s/L, 45/min",
        vt_range_l: (0.014, 0.07),
        weight_kg: 3.5,
        source: "Crs 3.17 mL/cmH2O in full-term newborns (Compliance of the total respiratory system in healthy preterm and full-term newborns, abstract); Rint 3.78 kPa·s/L (Fuchs et al. 2011, Eur Respir J 37:1208, abstract)",
        rig: RigSize::Paper,
        breath_flow_l_s: Some(0.01),
        build: || PatientConfig { mechanics: one(38.0, 0.00323), effort: effort(HalfSine, 8.0, 45.0, 0.5, 0.8) },
    },
    Preset {
        name: "preterm",
        description: "preterm with RDS (1 kg): C 0.7 mL/hPa, R 60 hPa·s/L, 60/min",
        vt_range_l: (0.004, 0.02),
        weight_kg: 1.0,
        source: "Crs-max 0.7 mL/cmH2O/kg in neonates with RDS (Pediatr Res, deflation P-V study, abstract; authors not verified); R representative",
        rig: RigSize::Paper,
        breath_flow_l_s: Some(0.004),
        build: || PatientConfig { mechanics: one(60.0, 0.0007), effort: effort(HalfSine, 8.0, 60.0, 0.35, 0.6) },
    },
    Preset {
        name: "two_compartment",
        description: "two compartments with different time constants (pendelluft): R_aw 5; R1 2, C1 30 mL/hPa; R2 20, C2 20 mL/hPa; 15/min",
        vt_range_l: (0.35, 1.4),
        weight_kg: 70.0,
        source: "two-compartment bench model as used for asynchrony studies (Thille et al. 2009, lead list, not verified); values illustrative",
        rig: RigSize::Adult,
        breath_flow_l_s: None,
        build: || PatientConfig {
            mechanics: Mechanics {
                airway: Airway::linear(units::HPA_S_PER_L.to_si(5.0)),
                compartments: vec![
                    Compartment { resistance: units::HPA_S_PER_L.to_si(2.0), compliance: Compliance::linear_l_per_hpa(0.03) },
                    Compartment { resistance: units::HPA_S_PER_L.to_si(20.0), compliance: Compliance::linear_l_per_hpa(0.02) },
                ],
            },
            effort: effort(Paper, 8.5, 15.0, 1.2, 1.6),
        },
    },
];

/// The configuration of preset `name`; the error lists every name.
pub fn config(name: &str) -> Result<PatientConfig, PatientError> {
    find(name).map(|p| p.config())
}

/// The preset `name`.
pub fn find(name: &str) -> Result<&'static Preset, PatientError> {
    PRESETS.iter().find(|p| p.name == name).ok_or_else(|| PatientError::UnknownPreset {
        name: name.to_string(),
        known: PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", "),
    })
}
