//! A fixed number of steps of one benchmark case, for instruction counts
//! under callgrind (the shared machine's wall clock is too noisy):
//!
//! ```sh
//! cargo build --release -p testlung --example step_count
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out \
//!     target/release/examples/step_count CASE STEPS
//! ```
//!
//! Instructions per step = (Ir(STEPS₂) − Ir(STEPS₁)) / (STEPS₂ − STEPS₁),
//! which removes the set-up (synthesis, tables). CASE is one of
//! `closed_loop_step` (the paper's lung and controller `hinf`; `closed_loop_step_no_breath_analysis`
//! the same with the on-line breath analysis off; `closed_loop_step_2dof`,
//! `closed_loop_step_2dof_learn` with `hinf-2dof`, `hinf-2dof-learn`), `closed_loop_step_rohrer_two_paper`
//! (the `two_compartment` preset with Rohrer K2 4, adult rig, as the
//! criterion bench `patient_step`), `patient_rohrer_two_paper` (the patient
//! alone; `_rk4`: every step through RK4, the scheme before), `breath_monitor`
//! (the on-line breath analysis alone on 100 000 recorded samples of the
//! paper's loop), or `preset:NAME` (a closed loop with that preset).

use std::hint::black_box;

use testlung::closed_loop::ClosedLoop;
use testlung::params::Params;
use testlung::patient::*;

#[path = "../benches/support/patient_cases.rs"]
mod patient_cases;

/// The loop of `overrides` on the paper's controller (`hinf`, pinned: the
/// default is `hinf-2dof` since issue 12; an override may change it).
fn closed_loop(overrides: &[String]) -> Result<ClosedLoop, String> {
    let mut p = Params::default();
    p.control.kind = testlung::params::ControllerKind::Hinf;
    for s in overrides {
        testlung::config::set_override(&mut p, s).map_err(|e| e.to_string())?;
    }
    ClosedLoop::from_params(&p).map_err(|e| e.to_string())
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(case), Some(n)) = (args.get(1), args.get(2)) else {
        return Err("usage: step_count CASE STEPS".into());
    };
    let n: u64 = n.parse().map_err(|e| format!("STEPS {n:?}: {e}"))?;
    let mut acc = 0.0;
    match case.as_str() {
        "patient_rohrer_two_paper" | "patient_rohrer_two_paper_rk4" => {
            let cfg = patient_cases::rohrer_two();
            let mut p = Patient::new(cfg, 1e-3, 500.0).map_err(|e| e.to_string())?;
            p.force_rk4(case.ends_with("_rk4"));
            for _ in 0..n {
                acc += p.step(black_box(500.0)).map(|o| o.flow).unwrap_or(0.0);
            }
            println!("RK4 steps (Taylor fallback) {} of {n}", p.lungs().rk4_steps());
        }
        "breath_monitor" => {
            // the on-line analysis alone on the samples of the paper's loop:
            // 100 000 samples recorded once (fixed set-up), pushed n times in
            // turn, shifted by 100 s per round so that time increases
            let mut cl = closed_loop(&[])?;
            cl.set_breath_analysis(false);
            let rec: Vec<_> = (0..100_000).map(|_| cl.step(500.0)).collect();
            let mut m = testlung::ventilation::BreathMonitor::new(testlung::ventilation::Thresholds::default()).map_err(|e| e.to_string())?;
            let mut off = 0.0;
            for k in 0..n as usize {
                let s = &rec[k % rec.len()];
                if k > 0 && k % rec.len() == 0 {
                    off += 100.0;
                }
                push_one(&mut m, s, off);
            }
            acc = m.outputs().vt_insp;
        }
        other => {
            let ov: Vec<String> = match other {
                "closed_loop_step" | "closed_loop_step_no_breath_analysis" => vec![],
                "closed_loop_step_2dof" => vec!["control.kind=hinf-2dof".to_string()],
                "closed_loop_step_2dof_learn" => vec!["control.kind=hinf-2dof-learn".to_string()],
                "closed_loop_step_rohrer_two_paper" => {
                    ["rig.size=adult", "patient=two_compartment", "lung.k2=4", "reference.volume_check=false"].iter().map(|s| s.to_string()).collect()
                }
                _ => match other.strip_prefix("preset:") {
                    Some(name) => vec![format!("rig.size={}", if name == "paper" { "paper" } else { "adult" }), format!("patient={name}")],
                    None => return Err(format!("unknown case {other:?}")),
                },
            };
            let mut cl = closed_loop(&ov)?;
            // the on-line breath analysis off: its cost per step is the difference
            cl.set_breath_analysis(other != "closed_loop_step_no_breath_analysis");
            for _ in 0..n {
                acc += cl.step(black_box(500.0)).flow;
            }
        }
    }
    println!("{case}: {n} steps, sum of flows {acc:e}");
    Ok(())
}

/// One on-line analysis sample (kept out of line so that its instructions
/// are its own under callgrind).
#[inline(never)]
fn push_one(m: &mut testlung::ventilation::BreathMonitor, s: &testlung::closed_loop::Sample, off: f64) {
    let mut v = s.analysed_values(true);
    v.t += off;
    m.push_values(v, true);
}
