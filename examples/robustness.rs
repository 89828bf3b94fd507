//! The robustness table of the README (issue 12): `hinf`, `hinf-2dof` and `hinf-2dof-learn` on
//! the cells of [`testlung::robustness`], each cell's sampled-loop spectral
//! radius and the three controllers' scores, as Markdown on stdout.
//!
//! `cargo run --release --example robustness [-- SECONDS]` (default 300 s
//! per lung-model run); `scripts/robustness.sh` runs it.

fn main() {
    let duration = match std::env::args().nth(1).map(|s| s.parse::<f64>()) {
        None => 300.0,
        Some(Ok(d)) if d > 0.0 && d.is_finite() => d,
        Some(_) => {
            eprintln!("robustness: the argument is the run length in seconds (a positive number)");
            std::process::exit(2);
        }
    };
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/data/synthetic_stimulation.csv");
    match testlung::robustness::table(duration, file) {
        Ok(rows) => {
            print!("{}", testlung::robustness::markdown(&rows));
            if rows.iter().any(|r| !(r.rho < 1.0)) {
                eprintln!("robustness: a cell is unstable");
                std::process::exit(1);
            }
        }
        Err(e) => {
            eprintln!("robustness: {e}");
            std::process::exit(2);
        }
    }
}
