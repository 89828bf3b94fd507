//! A fixed number of FMU co-simulation cycles on the safe instance (no FFI),
//! for instruction counts under callgrind, like the core's `step_count`:
//!
//! ```sh
//! cargo build --release -p testlung-fmu --example fmu_cycle
//! valgrind --tool=callgrind target/release/examples/fmu_cycle CASE CYCLES
//! ```
//!
//! Instructions per cycle = (Ir(N₂) − Ir(N₁)) / (N₂ − N₁). CASE:
//! `set_step_get3` (setReal(p_aw) + doStep(1 ms) + getReal(flow, h, volume),
//! the bench `dostep`'s cycle), `step` (doStep alone), `get_u` (the cycle
//! reading the duty `u` too, which needs the full evaluation).

use testlung::variables::by_name;
use testlung_fmu::fmi2::Instance;
use testlung_fmu::models::test_lung::TestLung;

fn vr(name: &str) -> u32 {
    by_name(name).map(|v| v.vr).unwrap_or(u32::MAX)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(case), Some(n)) = (args.get(1), args.get(2)) else {
        return Err("usage: fmu_cycle CASE CYCLES".into());
    };
    let n: u64 = n.parse().map_err(|e| format!("CYCLES {n:?}: {e}"))?;
    let mut i = Instance::<TestLung>::new("cycle", false, None).map_err(|e| format!("{e:?}"))?;
    i.setup_experiment(0.0, None);
    i.enter_initialization_mode();
    i.exit_initialization_mode();
    let p_aw = vr("p_aw");
    let outs3 = [vr("flow"), vr("h"), vr("volume")];
    let outs4 = [vr("flow"), vr("h"), vr("volume"), vr("u")];
    let dt = 1e-3;
    let mut acc = 0.0;
    let mut out = [0.0; 4];
    for k in 0..n {
        let t = k as f64 * dt;
        match case.as_str() {
            "set_step_get3" => {
                i.set::<f64>(&[p_aw], &[5.0 + (k % 4000) as f64 * 1e-3]);
                i.do_step(t, dt);
                i.get::<f64>(&outs3, &mut out[..3]);
            }
            "step" => {
                i.do_step(t, dt);
            }
            "get_u" => {
                i.set::<f64>(&[p_aw], &[5.0 + (k % 4000) as f64 * 1e-3]);
                i.do_step(t, dt);
                i.get::<f64>(&outs4, &mut out);
            }
            other => return Err(format!("unknown case {other:?}")),
        }
        acc += out[0];
    }
    println!("{case}: {n} cycles, sum {acc:e}");
    Ok(())
}
