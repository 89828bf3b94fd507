//! The library patient measured by `benches/patient_step.rs` and counted by
//! `examples/step_count.rs` (one definition for both): Rohrer airway
//! (K1 5 hPa·s/L, K2 10 hPa·s²/L²) feeding two compartments (2 hPa·s/L,
//! 0.03 L/hPa and 20 hPa·s/L, 0.02 L/hPa) with the paper's effort.

use testlung::patient::*;
use testlung::units;

pub fn rohrer_two() -> PatientConfig {
    PatientConfig {
        mechanics: Mechanics {
            airway: Airway::symmetric(Rohrer::from_clinical(5.0, 10.0)),
            compartments: vec![
                Compartment { resistance: units::HPA_S_PER_L.to_si(2.0), compliance: Compliance::linear_l_per_hpa(0.03) },
                Compartment { resistance: units::HPA_S_PER_L.to_si(20.0), compliance: Compliance::linear_l_per_hpa(0.02) },
            ],
        },
        effort: EffortConfig::paper(),
    }
}
