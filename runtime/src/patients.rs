//! `testlung patients`: the preset table, and with `--plot DIR` one breath
//! of every effort shape (docs/img/efforts.{svg,png} is drawn with it).

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use testlung::patient::{Effort, EffortConfig, EffortShape, PRESETS};
use testlung::units;

use crate::plot::{self, Panel, Series};

/// Options of `testlung patients`.
#[derive(clap::Args, Debug, Clone)]
pub struct PatientsArgs {
    /// Also draw one breath of each effort shape into DIR/efforts.svg and .png.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

/// p_mus over one breath of `shape` (10 hPa, 15/min, T_i 1.3 s, T_e 1.5 s;
/// Fresnel: P0.1 2 hPa), as (t s, hPa).
fn breath(shape: EffortShape) -> Result<Vec<(f64, f64)>> {
    let ts = 1e-3;
    let cfg = EffortConfig { shape, ..EffortConfig::paper() };
    let mut e = Effort::new(cfg, ts).map_err(|e| anyhow!("{e}"))?;
    let n = e.breath_steps();
    Ok((0..n)
        .map(|k| {
            let s = e.sample();
            e.advance(&s);
            (k as f64 * ts, units::to_hpa(s.p_mus))
        })
        .collect())
}

/// The subcommand.
pub fn run(a: &PatientsArgs) -> Result<()> {
    out!("{:<16} {:<6} {:<14} description", "preset", "rig", "Vt range (L)");
    for p in PRESETS {
        out!("{:<16} {:<6} {:<14} {}", p.name, p.rig.name(), format!("{} … {}", p.vt_range_l.0, p.vt_range_l.1), p.description);
    }
    out!("use: testlung simulate --patient NAME --set rig.size=RIG [--set reference.placement=auto]; sources: docs/patients.md §8");
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| anyhow!("cannot create {}: {e}", dir.display()))?;
        let shapes = [
            ("paper (15)–(17)", EffortShape::Paper),
            ("continuous", EffortShape::PaperContinuous),
            ("half-sine", EffortShape::HalfSine),
            ("trapezoid 30/10/20 %", EffortShape::Trapezoid { rise: 0.3, hold: 0.1, release: 0.2 }),
            ("fresnel, P0.1 2 hPa", EffortShape::Fresnel { p01: units::hpa(2.0) }),
        ];
        let mut panels = Vec::new();
        for (label, shape) in shapes {
            panels.push(Panel {
                y_label: "p_mus (hPa)".into(),
                series: vec![Series { label: label.into(), color: plot::MEASURED, dashed: false, points: breath(shape)? }],
            });
        }
        for f in plot::stacked(&dir.join("efforts"), "One breath of each effort shape (p_mus ≤ 0: inspiratory effort; 15/min)", "time since breath start (s)", &panels, (1000, 1100))? {
            out!("wrote {}", f.display());
        }
    }
    Ok(())
}
