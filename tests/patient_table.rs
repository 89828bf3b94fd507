//! The patient keys of the variable table: every preset written into the
//! flat keys reads back as the preset, runs 60 s of `simulate`'s loop on the
//! rig it names, and the sizing check refuses a patient the rig cannot hold.

use testlung::config::{apply_toml, set_override};
use testlung::experiment;
use testlung::params::Params;
use testlung::patient::table::{config_of, structured};
use testlung::patient::PRESETS;
use testlung::sizing::volume_need;

#[test]
fn presets_read_back_from_the_flat_keys() {
    for p in PRESETS {
        let mut params = Params::default();
        set_override(&mut params, &format!("patient={}", p.name)).unwrap();
        assert_eq!(structured(&params).unwrap(), p.config(), "{}", p.name);
        assert_eq!(config_of(&params).unwrap().is_none(), p.name == "paper", "{}: only the paper preset is the paper lung", p.name);
    }
}

#[test]
fn later_keys_override_the_preset_whatever_their_place_in_the_file() {
    let mut a = Params::default();
    apply_toml(&mut a, "patient = \"copd\"\n[lung]\ncompliance = 0.05\n", "a.toml").unwrap();
    assert!((a.lung.compliance - 5e-7).abs() < 1e-20);
    assert!(a.patient.resistance_exp > 0.0, "the rest of the preset stays");
    // rig.size is applied first even when it comes last
    let mut b = Params::default();
    apply_toml(&mut b, "[rig]\nfriction = 1.0\nsize = \"adult\"\n", "b.toml").unwrap();
    assert_eq!(b.rig.friction, 1.0);
    assert!((b.rig.plant.area - 2.0 * Params::default().rig.plant.area).abs() < 1e-15);
}

#[test]
fn every_preset_runs_60_s_on_the_rig_it_names() {
    for p in PRESETS {
        let mut params = Params::default();
        set_override(&mut params, &format!("rig.size={}", p.rig.name())).unwrap();
        set_override(&mut params, &format!("patient={}", p.name)).unwrap();
        set_override(&mut params, "reference.placement=auto").unwrap();
        params.sim.duration = 60.0;
        let r = experiment::run(&params, &mut |_, _| {}).unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert_eq!(r.trace.len(), 60_000);
        assert!(r.trace.iter().all(|s| s.flow.is_finite() && s.lung.volume.is_finite()), "{}", p.name);
        let onsets = r.trace.last().unwrap().lung.onset_count;
        assert!(onsets >= 5, "{}: {onsets} onsets", p.name);
        assert_eq!(r.metrics.rig.stop_episodes, 0, "{}: the plate touched a stop with placement auto", p.name);
    }
}

#[test]
fn a_patient_larger_than_the_rig_is_refused_with_both_volumes() {
    let mut params = Params::default();
    set_override(&mut params, "patient=normal_adult").unwrap();
    let need = volume_need(&params).unwrap().unwrap();
    assert!(!need.fits());
    let e = match testlung::closed_loop::ClosedLoop::from_params(&params) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a patient larger than the rig must be refused"),
    };
    assert!(e.contains("rig.size") && e.contains("0.360 L"), "{e}");
    // the paper's lung at 5 hPa fits; declaring a 20 hPa ventilator does not
    let mut paper = Params::default();
    assert!(volume_need(&paper).unwrap().unwrap().fits());
    set_override(&mut paper, "reference.p_aw_max=20").unwrap();
    let n = volume_need(&paper).unwrap().unwrap();
    // passive part alone: C·ΔP = 0.015 L/hPa · 15 hPa · (1 − e^{−T_i/RC}) ≈ 0.225 L, plus the effort's
    assert!(n.needed() > 0.225e-3 && !n.fits(), "{} m³", n.needed());
}
