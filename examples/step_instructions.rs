//! Run the default closed loop (the FMU's and `simulate`'s step) for N steps
//! at a constant airway pressure, for instruction counts under callgrind
//! (`scripts/step_instructions.sh`): the difference of two runs of N and 2N
//! steps divided by N is the cost of one step without the setup (synthesis,
//! placement). Options: `--steps N`, `--no-breath-analysis` (the on-line
//! breath analysis off: its cost is the difference), `--set KEY=VALUE`.

use std::process::ExitCode;

use testlung::closed_loop::ClosedLoop;
use testlung::params::Params;

fn main() -> ExitCode {
    let mut p = Params::default();
    let (mut steps, mut analysis) = (100_000u64, true);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let r = match a.as_str() {
            "--steps" => args.next().and_then(|s| s.parse().ok()).map(|n| steps = n).ok_or("--steps needs a whole number".to_string()),
            "--no-breath-analysis" => Ok(analysis = false),
            "--set" => match args.next() {
                Some(kv) => testlung::config::set_override(&mut p, &kv).map(|_| ()).map_err(|e| e.to_string()),
                None => Err("--set needs KEY=VALUE".into()),
            },
            other => Err(format!("unknown argument {other} (allowed: --steps N, --no-breath-analysis, --set KEY=VALUE)")),
        };
        if let Err(e) = r {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    let mut cl = match ClosedLoop::from_params(&p) {
        Ok(cl) => cl,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    cl.set_breath_analysis(analysis);
    let p_aw = p.sim.p_aw;
    let mut acc = 0.0;
    for _ in 0..steps {
        acc += std::hint::black_box(cl.step(std::hint::black_box(p_aw))).meas.flow_m3ps;
    }
    println!("{steps} steps, mean measured flow {:.6e} m³/s", acc / steps as f64);
    ExitCode::SUCCESS
}
