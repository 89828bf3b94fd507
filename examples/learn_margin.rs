//! The convergence margin of the learning across breaths
//! (docs/control-learning.md §3) for a grid of gains and leads on the
//! default nominal plant and controller: `cargo run --release --example
//! learn_margin [sigma_s]`. Prints ρ = max |Q(1 − γ z^n P)| and where it
//! peaks, and |P| and ∠P at a few frequencies.

use testlung::closed_loop::{build_controller, AnyController};
use testlung::control::learning::{check, process_sensitivity, LearningError};
use testlung::params::{ControllerKind, Params};
use testlung::units;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut p = Params::default();
    p.control.kind = ControllerKind::Hinf2dofLearn;
    if let Some(s) = std::env::args().nth(1) {
        p.control.learn_q_sigma = s.parse()?;
    }
    let AnyController::Hinf(k) = build_controller(&p)? else { return Err("not an H∞ controller".into()) };
    let ps = process_sensitivity(&p.plant, &k, p.control.ff_lead as usize)?;
    println!("nominal process sensitivity P (duty → measured flow), L = {} step(s):", p.control.ff_lead);
    for f in [0.25, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0] {
        let z = ps.freq_resp(2.0 * std::f64::consts::PI * f)?[(1, 0)];
        println!("  {f:>6} Hz: |P| = {:.4e} (L/s)/%, ∠P = {:.1}°", units::to_lps(z.norm()) / 100.0, z.arg().to_degrees());
    }
    println!("σ = {} s; ρ (at Hz) for gain (%/(L/s)) × lead (steps):", p.control.learn_q_sigma);
    for g in [10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0] {
        let mut line = format!("{g:>6}:");
        for n in [0u32, 1, 2, 3, 5, 8, 12, 20] {
            p.control.learn_gain = units::PERCENT_PER_LPS.to_si(g);
            p.control.learn_lead = n;
            match check(&p.plant, &p.control, &k) {
                Ok(c) => line += &format!(" {:.4}@{:.1}", c.rho, c.at_hz),
                Err(LearningError::Diverges { rho, hz, .. }) => line += &format!(" X{rho:.3}@{hz:.1}"),
                Err(e) => return Err(e.into()),
            }
        }
        println!("{line}");
    }
    Ok(())
}
