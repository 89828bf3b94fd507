//! The pressure-controlled case, coupled in-process with the
//! reference ventilator (the same models as Ventilator.fmu + TestLung.fmu):
//! PCV, PEEP 6 hPa, 4 s period (rate 15/min), T_i 1.3 s, the paper's
//! patient. What the volume check predicts before the run is compared with
//! what the run then does, and the plate placement `fixed` (the paper's
//! h* = 16.6 mm) with `auto` (docs/patients.md §12).
//!
//! The end-stop time is counted here from the samples' `on_stop` flag, not
//! through the metrics module.

use testlung::closed_loop::{ClosedLoop, ClosedLoopError, Sample};
use testlung::config::set_override;
use testlung::params::Params;
use testlung::sizing;
use testlung::ventilator::{couple, VentParams, Ventilator};

const DURATION_S: f64 = 40.0;

fn params(p_insp_hpa: f64, sets: &[&str]) -> (Params, VentParams) {
    let mut v = VentParams::default();
    for s in ["mode=pcv", "peep=6", "rate=15", "t_insp=1.3"] {
        v.set_override(&format!("ventilator.{s}")).unwrap();
    }
    v.set_override(&format!("ventilator.p_insp={p_insp_hpa}")).unwrap();
    v.validate().unwrap();
    let mut p = Params::default();
    // the pressures the run will see: PEEP at rest, the mode's peak declared
    p.sim.p_aw = v.peep;
    p.reference.p_aw_max = v.peak_pressure();
    p.sim.duration = DURATION_S;
    for s in sets {
        set_override(&mut p, s).unwrap();
    }
    (p, v)
}

struct Run {
    samples: Vec<Sample>,
}

impl Run {
    fn stop_time_s(&self) -> f64 {
        self.samples.iter().filter(|s| s.on_stop).count() as f64 * 1e-3
    }
    /// Range of the lung model's volume over the run, m³.
    fn lung_excursion(&self) -> f64 {
        let (lo, hi) = self.samples.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s.lung.volume), hi.max(s.lung.volume)));
        hi - lo
    }
    /// Volume the plate delivered into the lung in breath `b` (from the
    /// 4 s grid of the ventilator's mandatory/triggered breaths): the true
    /// plate flow integrated over the inspiratory 1.3 s after the breath's
    /// first sample of positive reference flow.
    fn plate_vs_model_insp(&self, b: usize) -> (f64, f64) {
        let t0 = 4.0 * b as f64;
        let win = self.samples.iter().filter(|s| s.t >= t0 && s.t < t0 + 1.3 + 0.05);
        win.fold((0.0, 0.0), |(p, m), s| (p + s.flow.max(0.0) * 1e-3, m + s.flow_ref.max(0.0) * 1e-3))
    }
}

fn run(p: &Params, v: VentParams) -> Result<Run, ClosedLoopError> {
    let mut cl = ClosedLoop::from_params(p)?;
    let mut vent = Ventilator::new(v).unwrap();
    let n = (p.sim.duration / p.sim.ts).round() as u64;
    let mut samples = Vec::with_capacity(n as usize);
    couple(&mut cl, &mut vent, n, |s| samples.push(s.sample)).unwrap();
    Ok(Run { samples })
}

/// +15 hPa on the paper rig: the check refuses it before the run, with both
/// volumes; and the run forced through (`volume_check = false`) confirms
/// the prediction: the lung model's excursion is what the check said.
#[test]
fn pcv_15_hpa_does_not_fit_the_paper_rig_and_the_check_predicts_the_run() {
    let (p, v) = params(15.0, &[]);
    let need = sizing::volume_need(&p).unwrap().unwrap();
    assert!(!need.fits());
    let e = match run(&p, v) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("an oversized patient ran"),
    };
    assert!(e.contains("needs 0.374 L") && e.contains("holds 0.360 L"), "{e}");
    // adult rig: fits, runs without touching a stop
    let (pa, va) = params(15.0, &["rig.size=adult", "reference.placement=auto"]);
    let r = run(&pa, va).unwrap();
    assert_eq!(r.stop_time_s(), 0.0);
    // the prediction (a synchronous square wave from each effort onset)
    // against the run with the ventilator: within 1 %
    let measured = r.lung_excursion();
    eprintln!("PCV +15 hPa: predicted {:.1} mL, adult-rig run {:.1} mL", need.needed() * 1e6, measured * 1e6);
    assert!((measured / need.needed() - 1.0).abs() < 0.01, "predicted {} L, the run {} L", need.needed() * 1e3, measured * 1e3);
    let (pf, vf) = params(15.0, &["reference.volume_check=false"]);
    let forced = run(&pf, vf).unwrap();
    eprintln!("PCV +15 hPa forced onto the paper rig: {:.2} s of 40 s on a stop", forced.stop_time_s());
    assert!(forced.stop_time_s() > 5.0, "{} s", forced.stop_time_s());
}

/// +12 hPa fits the paper rig (0.329 of 0.360 L). With the paper's fixed
/// placement the plate starts mid-stroke and spends seconds on the upper
/// stop, clipping the breaths; `auto` places it for the excursion.
#[test]
fn pcv_12_hpa_auto_placement_keeps_the_plate_off_the_stops() {
    let (p, v) = params(12.0, &[]);
    let need = sizing::volume_need(&p).unwrap().unwrap();
    assert!(need.fits(), "{need:?}");
    let fixed = run(&p, v.clone()).unwrap();
    let (pa, va) = params(12.0, &["reference.placement=auto"]);
    let auto = run(&pa, va).unwrap();
    assert!((auto.lung_excursion() / need.needed() - 1.0).abs() < 0.01);
    let (pf, mf) = fixed.plate_vs_model_insp(1);
    let (pa_, ma) = auto.plate_vs_model_insp(1);
    eprintln!(
        "PCV +12 hPa, 40 s: predicted {:.1} mL, run {:.1} mL; on a stop fixed {:.2} s, auto {:.2} s; breath 1 delivered fixed {:.0}/{:.0} mL, auto {:.0}/{:.0} mL",
        need.needed() * 1e6, auto.lung_excursion() * 1e6, fixed.stop_time_s(), auto.stop_time_s(), pf * 1e6, mf * 1e6, pa_ * 1e6, ma * 1e6
    );
    assert!(fixed.stop_time_s() > 5.0, "fixed: {} s on a stop", fixed.stop_time_s());
    assert!(auto.stop_time_s() < 1.0, "auto: {} s on a stop", auto.stop_time_s());
    // the first full breath: fixed clips it, auto delivers what the model asks
    assert!(pf < 0.9 * mf, "fixed delivered {pf} of {mf} m³");
    assert!((pa_ / ma - 1.0).abs() < 0.05, "auto delivered {pa_} of {ma} m³");
}

/// A volume-controlled ventilator applies the pressure that delivers its
/// set volume, not its pressure limit (src/sizing.rs): on the paper's lung
/// without effort (R, C linear), a square wave of ΔP above PEEP for T_i from
/// rest moves C·ΔP·(1 − e^(−T_i/RC)), so the check's pressure is
/// PEEP + vt/(C·(1 − e^(−T_i/RC))) and its excursion vt. With the pressure
/// limit alone (vt_set = 0), the excursion is the limit's.
#[test]
fn a_volume_controlled_ventilator_is_checked_at_the_pressure_of_its_volume() {
    let mut p = Params::default();
    for s in ["effort.amplitude=0", "sim.p_aw=5", "reference.p_aw_max=60", "reference.vt_set=0.25"] {
        set_override(&mut p, s).unwrap();
    }
    let need = sizing::volume_need(&p).unwrap().unwrap();
    let (r, c) = (p.lung.resistance, p.lung.compliance);
    // passive: a breath every 4 s, inspiration for the effort shape's T_i
    let t_i = p.effort.t_insp;
    let dp = 0.25e-3 / (c * (1.0 - (-t_i / (r * c)).exp()));
    assert!((need.needed() - 0.25e-3).abs() < 1e-3 * 0.25e-3, "excursion {} L", need.needed() * 1e3);
    assert!((need.pressure - (500.0 + dp)).abs() < 0.05 * 100.0, "pressure {} hPa vs {} hPa", need.pressure / 100.0, (500.0 + dp) / 100.0);
    assert!(sizing::check_volume(&p).is_ok(), "0.25 L fits the paper rig");
    // the limit alone: 55 hPa above PEEP on C — far beyond the rig
    set_override(&mut p, "reference.vt_set=0").unwrap();
    let limit = sizing::volume_need(&p).unwrap().unwrap();
    assert!((limit.needed() - c * 5500.0 * (1.0 - (-t_i / (r * c)).exp())).abs() < 1e-3 * limit.needed());
    let e = sizing::check_volume(&p).unwrap_err().to_string();
    assert!(e.contains("60 hPa") && e.contains("reference.vt_set = 0 L"), "{e}");
    // a volume the limit cannot deliver: checked at the limit
    set_override(&mut p, "reference.vt_set=5").unwrap();
    let capped = sizing::volume_need(&p).unwrap().unwrap();
    assert_eq!(capped.pressure, 6000.0);
}
