//! `testlung synthesize`: design the H∞ loop-shaping controller, print the
//! design report, write the controller file and the Bode plot (paper Fig. 6).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use testlung::control::loopshaping::ErrorController;
use testlung::control::lti::{StateSpace, C64};
use testlung::control::synthesis::{
    closed_loop, closed_loop_discrete, controller_toml, flow_loop, input_loop, margins, stability_range, stability_range_sampled, synthesize, Margins,
    Synthesis, Varied,
};
use testlung::params::{Params, ReductionMethod};

/// Reduction method on the command line; the names are
/// [`ReductionMethod::name`]'s (a test checks it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReduceArg {
    /// Balanced truncation.
    Truncate,
    /// Balanced residualization (DC gain matched; MATLAB balred's default).
    Matchdc,
}

/// Arguments of `testlung synthesize`.
#[derive(Debug, Clone, clap::Args)]
pub struct SynthesizeArgs {
    /// Configuration file (TOML); defaults to the paper's parameters.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Order of the reduced controller (0 keeps the full order).
    #[arg(long)]
    pub order: Option<u32>,
    /// γ = factor·γ_min (≥ 1; 1 is the optimal controller).
    #[arg(long, allow_negative_numbers = true)]
    pub factor: Option<f64>,
    /// Reduction method.
    #[arg(long, value_enum)]
    pub reduce: Option<ReduceArg>,
    /// Output directory for controller.toml, bode.svg, bode.png.
    #[arg(long, default_value = "out/synthesize")]
    pub out: PathBuf,
    /// Skip the plots (faster; no font needed).
    #[arg(long)]
    pub no_plot: bool,
}

/// Run the subcommand.
pub fn run(args: &SynthesizeArgs) -> Result<()> {
    let mut params = match &args.config {
        Some(p) => testlung::config::load(p).with_context(|| format!("reading configuration {}", p.display()))?,
        None => Params::default(),
    };
    if let Some(o) = args.order {
        // the configuration's key and range (no silent clamp)
        testlung::config::set_value(&mut params, "control.order", &toml::Value::Integer(i64::from(o)))
            .map_err(|e| anyhow::anyhow!("--order {o}: {e}"))?;
    }
    if let Some(f) = args.factor {
        if !(f >= 1.0 && f.is_finite()) {
            bail!("--factor {f}: must be a finite number ≥ 1");
        }
        params.control.gamma_factor = f;
    }
    if let Some(r) = args.reduce {
        params.control.reduction = match r {
            ReduceArg::Truncate => ReductionMethod::Truncate,
            ReduceArg::Matchdc => ReductionMethod::MatchDc,
        };
    }
    let ts = params.sim.ts;
    let s = synthesize(&params.plant, &params.control, ts).context("controller synthesis failed")?;
    if params.control.order as usize > s.design.controller.order() {
        eprintln!(
            "note: control.order = {} is above the full controller's order {}: the full controller is kept (not reduced)",
            params.control.order,
            s.design.controller.order()
        );
    }
    let text = report(&params, &s)?;
    {
        use std::io::Write as _;
        // A closed pipe (e.g. `| head`) is not an error of the synthesis.
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let toml = controller_toml(&s, &params.plant, &params.control)?;
    let file = args.out.join("controller.toml");
    testlung::files::write_atomic(&file, toml.as_bytes()).with_context(|| format!("writing {}", file.display()))?;
    testlung::files::write_atomic(&args.out.join("report.txt"), text.as_bytes()).with_context(|| "writing report.txt")?;
    eprintln!("wrote {}", file.display());
    if !args.no_plot {
        let svg = args.out.join("bode.svg");
        let png = args.out.join("bode.png");
        write_bode(&s, &svg, &png)?;
        eprintln!("wrote {} and {}", svg.display(), png.display());
    }
    Ok(())
}

fn fmt_c(p: &C64) -> String {
    if p.im.abs() < 1e-9 * p.norm().max(1e-300) {
        format!("{:.6e}", p.re)
    } else {
        format!("{:.6e} {} {:.6e}j", p.re, if p.im < 0.0 { "-" } else { "+" }, p.im.abs())
    }
}

fn fmt_poles(mut ps: Vec<C64>) -> String {
    ps.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    ps.iter().map(fmt_c).collect::<Vec<_>>().join(", ")
}

fn fmt_margins(m: &Margins) -> String {
    let mut s = String::new();
    if m.gain_crossovers.is_empty() {
        s.push_str("      no gain crossover in 1e-4 … 1e5 rad/s\n");
    }
    for (w, pm, ph) in &m.gain_crossovers {
        let _ = writeln!(
            s,
            "      gain crossover ω = {w:.5} rad/s ({:.4} Hz): phase margin {pm:.2}° {} (∠L = {ph:.2}°)",
            w / std::f64::consts::TAU,
            if *ph < 0.0 { "lag" } else { "lead" }
        );
    }
    if m.phase_crossovers.is_empty() {
        s.push_str("      no phase crossover (gain margin ∞)\n");
    }
    for (w, gm) in &m.phase_crossovers {
        let _ = writeln!(s, "      phase crossover ω = {w:.5} rad/s: gain margin {gm:.2} dB");
    }
    s
}

fn matrix_str(m: &nalgebra::DMatrix<f64>) -> String {
    (0..m.nrows())
        .map(|i| format!("[{}]", m.row(i).iter().map(|v| format!("{v:.6e}")).collect::<Vec<_>>().join(", ")))
        .collect::<Vec<_>>()
        .join(" ")
}

fn lim(v: f64) -> String {
    if v <= 1e-3 {
        "≤ 0.001 (search limit)".into()
    } else if v >= 1e3 {
        "≥ 1000 (search limit)".into()
    } else {
        format!("{v:.4}")
    }
}

/// The design report as text.
pub fn report(params: &Params, s: &Synthesis) -> Result<String> {
    let p = &params.plant;
    let c = &params.control;
    let mut o = String::new();
    let _ = writeln!(o, "== H∞ loop-shaping synthesis (McFarlane–Glover) ==");
    let _ = writeln!(
        o,
        "plant: m = {} kg, d = {} N·s/m, k = {} N/m, A = {} m², K_vc·V/R = {:.4} N per unit duty",
        p.mass,
        p.damping,
        p.stiffness,
        p.area,
        p.force_per_duty()
    );
    let _ = writeln!(o, "  A = {}", matrix_str(&s.plant.a));
    let _ = writeln!(o, "  B = {}", matrix_str(&s.plant.b));
    let _ = writeln!(o, "  C = {}  (y = h [m], flow [m³/s])", matrix_str(&s.plant.c));
    let _ = writeln!(o, "  poles: {}", fmt_poles(s.plant.poles()?));
    let _ = writeln!(
        o,
        "weights: W1 = 1, W2 = De⁻¹·diag({}/(1+{} s), {}(1+{} s)/(1+{} s)), De = diag({} m, {} m³/s)",
        c.w_h_gain, c.w_h_tau, c.w_f_gain, c.w_f_zero, c.w_f_tau, c.h_scale, c.flow_scale
    );
    let _ = writeln!(o, "γ_min = {:.10}   γ = {:.10} (factor {})   ε = 1/γ = {:.6}", s.design.gamma_min, s.design.gamma, c.gamma_factor, s.design.epsilon);
    let _ = writeln!(
        o,
        "ARE residuals: X {:.2e}, Z {:.2e}; κ(X) = {:.2e}",
        s.design.residual_x, s.design.residual_z, s.design.cond_x
    );
    let _ = writeln!(
        o,
        "controller order: full {}, reduced {} ({}), unstable modes {}",
        s.design.controller.order(),
        s.reduced.order(),
        s.method.name(),
        s.unstable_modes
    );
    let _ = writeln!(o, "Hankel singular values: {}", s.hsv.iter().map(|v| format!("{v:.6e}")).collect::<Vec<_>>().join(", "));
    let _ = writeln!(o, "controller poles (full):    {}", fmt_poles(s.design.controller.ss().poles()?));
    let _ = writeln!(o, "controller poles (reduced): {}", fmt_poles(s.reduced.ss().poles()?));
    let _ = writeln!(o, "closed-loop poles:");
    let _ = writeln!(o, "  full:    {}", fmt_poles(closed_loop(&s.plant, &s.design.controller)?.poles()?));
    let _ = writeln!(o, "  reduced: {}", fmt_poles(closed_loop(&s.plant, &s.reduced)?.poles()?));
    for delay in [0usize, 1] {
        let cl = closed_loop_discrete(&s.plant, &s.discrete, delay)?;
        let rho = cl.poles()?.iter().fold(0.0f64, |m, z| m.max(z.norm()));
        let _ = writeln!(
            o,
            "  sampled (Tustin, Ts = {} s, delay {delay}): spectral radius {:.9} → {}",
            s.ts,
            rho,
            if rho < 1.0 { "stable" } else { "UNSTABLE" }
        );
    }
    for (name, k) in [("full", &s.design.controller), ("reduced", &s.reduced)] {
        let _ = writeln!(o, "margins with the {name} controller:");
        let _ = writeln!(o, "    at the plant input (L = K·G):");
        o.push_str(&fmt_margins(&margins(|w| input_loop(&s.plant, k, w), 1e-4, 1e5, 3000)?));
        let _ = writeln!(o, "    flow loop, height loop closed (L = G_f K_f / (1 + K_h G_h)):");
        o.push_str(&fmt_margins(&margins(|w| flow_loop(&s.plant, k, w), 1e-4, 1e5, 3000)?));
    }
    let _ = writeln!(o, "stability range, one parameter varied (factor on nominal, searched in 1e-3 … 1e3):");
    for (name, k) in [("full", &s.design.controller), ("reduced", &s.reduced)] {
        for (pname, which) in [("m", Varied::Mass), ("d", Varied::Damping), ("k", Varied::Stiffness)] {
            let line = match stability_range(&params.plant, k, which)? {
                Some((lo, hi)) => format!("{} … {}", lim(lo), lim(hi)),
                None => "nominal loop unstable".into(),
            };
            let _ = writeln!(o, "  {name:7} {pname}: {line}");
        }
    }
    let delay = params.rig.delay_steps as usize;
    for (pname, which) in [("m", Varied::Mass), ("d", Varied::Damping), ("k", Varied::Stiffness)] {
        let line = match stability_range_sampled(&params.plant, &s.discrete, delay, which)? {
            Some((lo, hi)) => format!("{} … {}", lim(lo), lim(hi)),
            None => "nominal loop unstable".into(),
        };
        let _ = writeln!(o, "  sampled (Ts = {} s, delay {delay}) {pname}: {line}", s.ts);
    }
    Ok(o)
}

/// Bode data: (ω, |Gs_h|, ∠Gs_h, |Gs_f|, ∠Gs_f, |L_h|, ∠L_h, |L_f|, ∠L_f) in dB/deg,
/// with L = G·K (diagonal entries, negative-feedback loop gain).
fn bode_data(g: &StateSpace, gs: &StateSpace, k: &ErrorController) -> Result<Vec<[f64; 9]>> {
    let mut out = Vec::new();
    let mut unwrap = [0.0f64; 4];
    let mut prev: Option<[f64; 4]> = None;
    for i in 0..600 {
        let w = 10f64.powf(-3.0 + 7.0 * i as f64 / 599.0);
        let gsv = gs.freq_resp(w)?;
        let l = g.freq_resp(w)? * k.ss().freq_resp(w)?;
        let vals = [gsv[(0, 0)], gsv[(1, 0)], l[(0, 0)], l[(1, 1)]];
        let mut ph = [0.0; 4];
        for j in 0..4 {
            let mut a = vals[j].arg().to_degrees();
            if let Some(p) = prev {
                while a + unwrap[j] - p[j] > 180.0 {
                    unwrap[j] -= 360.0;
                }
                while a + unwrap[j] - p[j] < -180.0 {
                    unwrap[j] += 360.0;
                }
            }
            a += unwrap[j];
            ph[j] = a;
        }
        prev = Some(ph);
        let db = |v: C64| 20.0 * v.norm().max(1e-300).log10();
        out.push([w, db(vals[0]), ph[0], db(vals[1]), ph[1], db(vals[2]), ph[2], db(vals[3]), ph[3]]);
    }
    Ok(out)
}

fn draw_bode<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, data: &[[f64; 9]]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("plot: {e:?}"))?;
    let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
    let colors = [BLUE, RED];
    let names = ["height", "flow"];
    for (panel, area) in [(0usize, top), (1usize, bottom)] {
        let col = |j: usize| 1 + 2 * j + panel; // j: 0 Gs_h, 1 Gs_f, 2 L_h, 3 L_f
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for r in data {
            for j in 0..4 {
                lo = lo.min(r[col(j)]);
                hi = hi.max(r[col(j)]);
            }
        }
        let (lo, hi) = if panel == 0 { (lo.max(hi - 250.0), hi) } else { (lo.max(-400.0), hi.min(400.0)) };
        let mut chart = ChartBuilder::on(&area)
            .caption(
                if panel == 0 { "Loop shapes: desired Gs (dashed) vs achieved G·K (solid)" } else { "Phase" },
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d((1e-3f64..1e4f64).log_scale(), (lo - 5.0)..(hi + 5.0))
            .map_err(|e| anyhow::anyhow!("plot: {e:?}"))?;
        chart
            .configure_mesh()
            .x_desc("ω [rad/s]")
            .y_desc(if panel == 0 { "magnitude [dB]" } else { "phase [deg]" })
            .draw()
            .map_err(|e| anyhow::anyhow!("plot: {e:?}"))?;
        for ch in 0..2 {
            let c = colors[ch];
            chart
                .draw_series(DashedLineSeries::new(data.iter().map(|r| (r[0], r[col(ch)])), 6, 4, c.stroke_width(2)))
                .map_err(|e| anyhow::anyhow!("plot: {e:?}"))?
                .label(format!("Gs {}", names[ch]))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
            chart
                .draw_series(LineSeries::new(data.iter().map(|r| (r[0], r[col(ch + 2)])), c.stroke_width(2)))
                .map_err(|e| anyhow::anyhow!("plot: {e:?}"))?
                .label(format!("G·K {}", names[ch]))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.filled()));
        }
        if panel == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("plot: {e:?}"))?;
        }
    }
    root.present().map_err(|e| anyhow::anyhow!("plot: {e:?}"))?;
    Ok(())
}

/// Write the Bode plot of the desired loop shapes against the achieved loops
/// (paper Fig. 6), with the reduced controller, as SVG and PNG.
pub fn write_bode(s: &Synthesis, svg: &Path, png: &Path) -> Result<()> {
    let data = bode_data(&s.plant, &s.design.shaped_plant, &s.reduced)?;
    // rendered in memory, written atomically
    crate::plot::write_figure_to(svg, png, (1000, 800), |a| draw_bode(a, &data), |a| draw_bode(a, &data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn reduce_arg_names_are_the_config_names() {
        for a in ReduceArg::value_variants() {
            let name = a.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default();
            let m = ReductionMethod::parse(&name).unwrap_or_else(|e| panic!("--reduce {name}: {e}"));
            let mapped = match a {
                ReduceArg::Truncate => ReductionMethod::Truncate,
                ReduceArg::Matchdc => ReductionMethod::MatchDc,
            };
            assert_eq!(m, mapped);
        }
    }
}
