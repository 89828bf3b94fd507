//! `testlung identify` and `testlung experiment identification`: the paper's
//! parameter estimation (section II-C, Table I, Fig. 4 and 8) on recorded
//! data or on the virtual rig.
//!
//! Outputs in `--out DIR`: `params.toml` (read back by `simulate` and
//! `synthesize` with `--config`), `report.md` (estimates, Table I next to the
//! paper's values), `fit.json`, `fig4_pressure.{svg,png}`,
//! `fig8_validation.{svg,png}`, `fit_training.{svg,png}`; the experiment
//! also writes the recording `identification.csv`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;

use testlung::identify::protocol::IdentificationExperiment;
use testlung::identify::{
    identify, FitOptions, FreeSet, Hold, Identification, IdentifyError, ModelConstants, ModelParams, Recording, Window,
    WindowSim,
};
use testlung::params::{Params, RigParams};
use testlung::units;

/// The paper's Table I, mm: training RMSE, validation RMSE, training ē, validation ē.
pub const PAPER_TABLE_I_MM: [f64; 4] = [0.89, 0.96, 3.61, 3.75];
/// The paper's estimates (section III-A): m kg, d N·s/m, k N/m.
pub const PAPER_ESTIMATES: [f64; 3] = [0.95, 81.0, 157.0];

/// `testlung identify --data FILE.csv [--train T0:T1] [--validate T1:T2] [--fit friction,offset] [--out DIR]`
#[derive(Debug, Clone, clap::Args)]
pub struct IdentifyArgs {
    /// Recording: CSV with columns t (s), p_bel (hPa), h (mm), optional u (%,
    /// the VCA duty beyond the virtual force and spring of (5)).
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Training window T0:T1 in s (default: the first half of the data).
    #[arg(long, value_name = "T0:T1")]
    pub train: Option<String>,
    /// Validation window T1:T2 in s (default: the data after the training window).
    #[arg(long, value_name = "T1:T2")]
    pub validate: Option<String>,
    /// Extra free parameters, comma-separated: friction (Coulomb F_c), offset (constant force).
    #[arg(long, value_name = "friction,offset", default_value = "")]
    pub fit: String,
    /// Initial guess m,d,k (kg, N·s/m, N/m); default: the design model of the config.
    #[arg(long, value_name = "M,D,K")]
    pub initial: Option<String>,
    /// Configuration file for the known constants (area, VCA constants,
    /// gravity, virtual force/spring, stroke) and the default initial guess.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// The recording was made without the virtual force and spring (model (2) instead of (5)).
    #[arg(long)]
    pub no_virtual: bool,
    /// How the bellow pressure is read between samples: `foh` (linear from
    /// one sample to the next: a physical bellow, whose pressure varies within
    /// a sample) or `zoh` (held over the sample: a recording of the virtual
    /// rig, `experiment identification` or `run --backend sim`).
    #[arg(long, value_name = "foh|zoh", default_value = "foh")]
    pub pressure_hold: String,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "identify-out")]
    pub out: PathBuf,
}

/// `testlung experiment identification [--out DIR]`
#[derive(Debug, Clone, clap::Args)]
pub struct IdentificationExperimentArgs {
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "experiment-identification")]
    pub out: PathBuf,
    /// Configuration file for the virtual rig (its `[rig]` section is the
    /// simulated hardware; `virtual_enabled` is forced on).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Extra free parameters of the fit, comma-separated: friction, offset.
    #[arg(long, value_name = "friction,offset", default_value = "")]
    pub fit: String,
    /// Noise seed of the virtual rig (default: the config's rig.seed).
    #[arg(long)]
    pub seed: Option<u64>,
}

fn load_params(config: Option<&Path>) -> Result<Params> {
    match config {
        Some(p) => testlung::config::load(p).map_err(|e| anyhow!("{e}")),
        None => Ok(Params::default()),
    }
}

/// Parse the `--fit` list.
pub fn parse_fit(s: &str) -> Result<FreeSet> {
    let mut free = FreeSet::default();
    for item in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
        match item {
            "friction" => free.friction = true,
            "offset" => free.offset = true,
            "none" => {}
            other => bail!("--fit: unknown parameter `{other}`; allowed: friction, offset (m, d, k are always fitted)"),
        }
    }
    Ok(free)
}

fn parse_initial(s: &str) -> Result<(f64, f64, f64)> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow!("--initial `{s}`: expected three numbers M,D,K"))?;
    match v.as_slice() {
        [m, d, k] if *m > 0.0 && *d >= 0.0 && *k >= 0.0 && m.is_finite() && d.is_finite() && k.is_finite() => {
            Ok((*m, *d, *k))
        }
        _ => bail!("--initial `{s}`: expected three numbers M,D,K with M > 0, D ≥ 0, K ≥ 0"),
    }
}

fn initial_from(params: &Params) -> ModelParams {
    ModelParams {
        mass: params.plant.mass,
        damping: params.plant.damping,
        stiffness: params.plant.stiffness,
        friction: 0.0,
        offset: 0.0,
    }
}

/// Run `identify` on a recording.
pub fn run_identify(args: &IdentifyArgs) -> Result<()> {
    let hold = Hold::parse(&args.pressure_hold)
        .ok_or_else(|| anyhow!("--pressure-hold `{}`: allowed foh (linear between samples) or zoh (held)", args.pressure_hold))?;
    let params = load_params(args.config.as_deref())?;
    let free = parse_fit(&args.fit)?;
    let mut initial = initial_from(&params);
    if let Some(s) = &args.initial {
        let (m, d, k) = parse_initial(s)?;
        (initial.mass, initial.damping, initial.stiffness) = (m, d, k);
    }
    let c = if args.no_virtual {
        ModelConstants { virtual_enabled: false, ..ModelConstants::from_rig(&params.rig) }
    } else {
        ModelConstants::identification(&params.rig)
    };
    // the path named once: by the open error, or before the parser's (line-numbered) error
    let file = std::fs::File::open(&args.data).with_context(|| format!("cannot read recording {}", args.data.display()))?;
    let rec = Recording::read_csv(file).map_err(|e| anyhow!("{}: {e}", args.data.display()))?;
    rec.validate().map_err(|e| anyhow!("{}: {e}", args.data.display()))?;
    let (t_first, t_last) = (rec.t[0], rec.t[rec.len() - 1]);
    let parse_w = |s: &Option<String>| -> Result<Option<Window>> {
        s.as_deref().map(Window::parse).transpose().map_err(|e| anyhow!("{e}"))
    };
    let (train, val) = match (parse_w(&args.train)?, parse_w(&args.validate)?) {
        (Some(t), Some(v)) => (t, Some(v)),
        (Some(t), None) => (t, (t_last - t.t1 >= 1.0).then(|| Window::new(t.t1, t_last))),
        (None, Some(v)) => {
            if v.t0 - t_first < 1.0 {
                bail!("--validate {v} leaves no data before it for training; give --train too");
            }
            (Window::new(t_first, v.t0), Some(v))
        }
        (None, None) => {
            let mid = 0.5 * (t_first + t_last);
            (Window::new(t_first, mid), Some(Window::new(mid, t_last)))
        }
    };
    let opts = FitOptions { free, initial, hold, ..Default::default() };
    let started = std::time::Instant::now();
    let id = identify(&c, &rec, Some(&train), val.as_ref(), &opts).map_err(|e| fit_error(&args.data, e))?;
    let elapsed = started.elapsed();
    let src = format!("recording `{}`", args.data.display());
    report_fit(&args.out, &id, &c, &train, val.as_ref(), &src, elapsed, &params)
}

/// A failed fit ([`testlung::identify::checks::assess`]) is an error of the
/// command (exit ≠ 0), about the estimate.
fn verdict(id: &Identification, out: &Path) -> Result<()> {
    let a = &id.assessment;
    if a.ok() {
        return Ok(());
    }
    bail!(
        "the fit failed: {}; no params.toml was written (report.md and fit.json in {} show the attempt)",
        a.failures.join("; "),
        out.display()
    )
}

fn fit_error(data: &Path, e: IdentifyError) -> anyhow::Error {
    anyhow!("{}: {e}", data.display())
}

/// Run the identification experiment on the virtual rig and fit it.
pub fn run_experiment(args: &IdentificationExperimentArgs) -> Result<()> {
    let params = load_params(args.config.as_deref())?;
    let free = parse_fit(&args.fit)?;
    let mut rig: RigParams = params.rig;
    rig.virtual_enabled = true;
    if let Some(seed) = args.seed {
        rig.seed = seed;
    }
    let exp = IdentificationExperiment { rig, ts: params.sim.ts, ..Default::default() };
    let rec = exp.run().map_err(|e| anyhow!("identification experiment: {e}"))?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let csv_path = args.out.join("identification.csv");
    let mut f = testlung::files::AtomicFile::create(&csv_path).with_context(|| format!("cannot write {}", csv_path.display()))?;
    rec.data.write_csv(&mut f).map_err(|e| anyhow!("{}: {e}", csv_path.display()))?;
    f.commit().with_context(|| format!("cannot write {}", csv_path.display()))?;
    let c = ModelConstants::identification(&rig);
    // the virtual rig holds its pressure input over each step
    let opts = FitOptions { free, initial: initial_from(&params), hold: Hold::Zoh, ..Default::default() };
    let started = std::time::Instant::now();
    let id = identify(&c, &rec.data, Some(&rec.train), Some(&rec.validation), &opts)
        .map_err(|e| anyhow!("identification experiment: {e}"))?;
    let elapsed = started.elapsed();
    let src = format!(
        "the virtual rig (true m = {} kg, d = {} N·s/m, k = {} N/m, Coulomb friction {} N, height noise {} mm, \
         pressure noise {} hPa, seed {}), recorded to `identification.csv`",
        rig.plant.mass,
        rig.plant.damping,
        rig.plant.stiffness,
        rig.friction,
        units::to_mm(rig.noise_h),
        units::to_hpa(rig.noise_p),
        rig.seed
    );
    report_fit(&args.out, &id, &c, &rec.train, Some(&rec.validation), &src, elapsed, &params)
}

fn pct(c: &ModelConstants, m: f64) -> f64 {
    100.0 * m / c.stroke
}

/// Table I as markdown: ours next to the paper's, in mm and % of the stroke.
pub fn table_one(id: &Identification, c: &ModelConstants) -> String {
    let tr = id.train.stats;
    let va = id.validation.as_ref().map(|v| v.stats);
    let mm = units::to_mm;
    let stroke_mm = mm(c.stroke);
    let cell = |v: Option<f64>| match v {
        Some(x) => format!("{:.3} mm ({:.2} %)", mm(x), pct(c, x)),
        None => "—".to_string(),
    };
    let paper = |x: f64| format!("{x:.2} mm ({:.2} %)", 100.0 * x / 33.0);
    let mut s = String::new();
    let _ = writeln!(s, "| Error | Training | Validation | Paper training | Paper validation |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let rows = [("RMSE", tr.rmse, va.map(|v| v.rmse), 0), ("ē (max)", tr.max_abs, va.map(|v| v.max_abs), 2)];
    for (name, train, valid, i) in rows {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} |",
            cell(Some(train)),
            cell(valid),
            paper(PAPER_TABLE_I_MM[i]),
            paper(PAPER_TABLE_I_MM[i + 1])
        );
    }
    let _ = writeln!(s, "\n(% of the {stroke_mm} mm stroke; the paper's percentages are of 33 mm.)");
    s
}

fn print_summary(id: &Identification, c: &ModelConstants, out: &Path, elapsed: std::time::Duration) {
    let f = &id.fit;
    out!("Levenberg–Marquardt: {} after {} iterations ({} evaluations), {:.1} ms", f.termination, f.iterations, f.evaluations, elapsed.as_secs_f64() * 1e3);
    for e in &f.estimates {
        out!(
            "  {:<9} = {:>10.4} {:<6} ± {:.4} (95 % CI {:.4} … {:.4}; AR(1)-corrected SE {:.4})",
            e.name, e.value, e.unit, e.std_error, e.ci95.0, e.ci95.1, e.std_error_ar1
        );
    }
    out!("  residual lag-1 autocorrelation ρ₁ = {:.3}", f.residual_rho1);
    out!(
        "  information matrix condition number {:.3e}, variance of h explained {:.1} %",
        f.information_cond,
        100.0 * id.assessment.r_squared
    );
    for w in &id.assessment.warnings {
        out!("  warning: {w}");
    }
    for w in &id.assessment.failures {
        out!("  FAILED: {w}");
    }
    out!("\nTable I — error of the simulated height h\n{}", table_one(id, c));
    out!("written to {}", out.display());
}

/// `params.toml`: the estimates under the config's keys, in its units.
pub fn params_toml(id: &Identification, src: &str) -> String {
    let p = &id.fit.params;
    let mut s = String::new();
    let _ = writeln!(s, "# Estimated by `testlung identify` from {src}.");
    let _ = writeln!(s, "# Read back with `--config params.toml` by simulate and synthesize.");
    let _ = writeln!(s, "[plant]");
    let _ = writeln!(s, "mass = {}        # kg", p.mass);
    let _ = writeln!(s, "damping = {}     # N.s/m", p.damping);
    let _ = writeln!(s, "stiffness = {}   # N/m", p.stiffness);
    if id.fit.free.friction {
        let _ = writeln!(s, "\n# The identified hardware as the virtual rig (friction was fitted).");
        let _ = writeln!(s, "[rig]");
        let _ = writeln!(s, "mass = {}", p.mass);
        let _ = writeln!(s, "damping = {}", p.damping);
        let _ = writeln!(s, "stiffness = {}", p.stiffness);
        let _ = writeln!(s, "friction = {}    # N", p.friction.max(0.0));
        let _ = writeln!(s, "\n# The friction the two-degree-of-freedom controller (hinf-2dof) compensates.");
        let _ = writeln!(s, "[control]");
        let _ = writeln!(s, "friction_comp = {}    # N", p.friction.max(0.0));
    }
    if id.fit.free.offset {
        let _ = writeln!(s, "\n# Fitted offset force {} N (no configuration key; informational).", p.offset);
    }
    s
}

/// The outputs, the printed summary and the verdict of a fit — the one
/// ending of `identify`, `experiment identification` and `run
/// --experiment identification`: `params.toml` (only for a fit that passes
/// its checks), report.md, fit.json and the plots in `out`; the estimates
/// with their intervals, warnings and failures printed; a failed fit an
/// error (exit ≠ 0).
#[allow(clippy::too_many_arguments)]
pub fn report_fit(
    out: &Path,
    id: &Identification,
    c: &ModelConstants,
    train: &Window,
    val: Option<&Window>,
    src: &str,
    elapsed: std::time::Duration,
    params: &Params,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let write = |name: &str, text: &str| -> Result<()> {
        let p = out.join(name);
        testlung::files::write_atomic(&p, text.as_bytes()).with_context(|| format!("cannot write {}", p.display()))
    };
    if id.assessment.ok() {
        let toml_text = params_toml(id, src);
        // the file must be readable by the project's config loader
        let mut check = Params::default();
        testlung::config::apply_toml(&mut check, &toml_text, "params.toml").map_err(|e| anyhow!("{e}"))?;
        write("params.toml", &toml_text)?;
    } else {
        // a failed fit leaves no estimate behind (not even an earlier run's)
        let stale = out.join("params.toml");
        if stale.exists() {
            std::fs::remove_file(&stale).with_context(|| format!("cannot remove the earlier {}", stale.display()))?;
        }
    }
    write("report.md", &report_md(id, c, train, val, src, elapsed, params))?;
    write("fit.json", &fit_json(id, c, elapsed).to_string())?;

    crate::plot::register_font()?;
    // Fig. 4: measured p_bel during identification (the training window).
    let tr = &id.train;
    plot(
        out,
        "fig4_pressure",
        "Fig. 4 — measured bellow pressure p_bel during identification",
        "p_bel / hPa",
        &tr.t,
        &[Series { label: "p_bel (measured)", y: tr.p_bel.iter().map(|&p| units::to_hpa(p)).collect(), color: BLUE }],
    )?;
    plot(
        out,
        "fit_training",
        "Measured vs simulated height — training",
        "h / mm",
        &tr.t,
        &height_series(tr),
    )?;
    if let Some(v) = &id.validation {
        plot(out, "fig8_validation", "Fig. 8 — measured vs simulated height during validation", "h / mm", &v.t, &height_series(v))?;
    }
    print_summary(id, c, out, elapsed);
    verdict(id, out)
}

fn height_series(w: &WindowSim) -> Vec<Series> {
    vec![
        Series { label: "measured", y: w.measured.iter().map(|&h| units::to_mm(h)).collect(), color: BLUE },
        Series { label: "simulated", y: w.simulated.iter().map(|&h| units::to_mm(h)).collect(), color: RED },
    ]
}

fn fit_json(id: &Identification, c: &ModelConstants, elapsed: std::time::Duration) -> serde_json::Value {
    let f = &id.fit;
    let est: Vec<serde_json::Value> = f
        .estimates
        .iter()
        .map(|e| {
            serde_json::json!({
                "name": e.name, "unit": e.unit, "value": e.value, "std_error": e.std_error,
                "ci95": [e.ci95.0, e.ci95.1], "std_error_ar1": e.std_error_ar1,
            })
        })
        .collect();
    let stats = |s: &testlung::identify::ErrorStats| {
        serde_json::json!({
            "rmse_mm": units::to_mm(s.rmse), "max_error_mm": units::to_mm(s.max_abs),
            "rmse_percent_stroke": pct(c, s.rmse), "max_error_percent_stroke": pct(c, s.max_abs), "samples": s.n,
        })
    };
    serde_json::json!({
        "estimates": est,
        "iterations": f.iterations,
        "evaluations": f.evaluations,
        "termination": f.termination,
        "converged": true,
        "fit_ms": elapsed.as_secs_f64() * 1e3,
        "sse_m2": f.sse,
        "samples": f.n,
        "dof": f.dof,
        "residual_rho1": f.residual_rho1,
        "information_cond": f.information_cond,
        "r_squared": id.assessment.r_squared,
        "ci_reliable": id.assessment.ci_reliable,
        "fit_ok": id.assessment.ok(),
        "failures": id.assessment.failures,
        "warnings": id.assessment.warnings,
        "ts_s": f.ts,
        "resampled": f.resampled,
        "pressure_hold": f.hold.name(),
        "training": stats(&id.train.stats),
        "validation": id.validation.as_ref().map(|v| stats(&v.stats)),
        // the same fit on the validation window alone (the window-to-window spread)
        "validation_window_fit": match &id.validation_fit {
            Some(Ok(v)) => serde_json::json!(v.estimates.iter().map(|e| (e.name, e.value)).collect::<std::collections::BTreeMap<_, _>>()),
            Some(Err(e)) => serde_json::json!({ "error": e }),
            None => serde_json::Value::Null,
        },
    })
}

fn report_md(
    id: &Identification,
    c: &ModelConstants,
    train: &Window,
    val: Option<&Window>,
    src: &str,
    elapsed: std::time::Duration,
    params: &Params,
) -> String {
    let f = &id.fit;
    let mut s = String::new();
    let _ = writeln!(s, "# Parameter estimation (paper section II-C, Table I)\n");
    let _ = writeln!(s, "Data: {src}.\n");
    let _ = writeln!(
        s,
        "Training window {train} s ({} samples at {:.1} Hz{}, the pressure read {}); validation window {}.\n",
        f.n,
        1.0 / f.ts,
        if f.resampled { ", resampled to a uniform grid" } else { "" },
        match f.hold {
            Hold::Foh => "as linear between samples (foh)",
            Hold::Zoh => "as held over each sample (zoh)",
        },
        match (val, &id.validation) {
            (Some(w), Some(v)) => format!("{w} s ({} samples)", v.stats.n),
            _ => "none".into(),
        }
    );
    let _ = writeln!(
        s,
        "Model (5): m ḧ + d ḣ + (k + k_vt) h = K_vc V_vc/R_vc · u + A p_bel − m g − F_vt + k_vt h_vt{}{}, \
         with A = {} m², K_vc V_vc/R_vc = {:.3} N, g = {} m/s², {}.\n",
        if f.free.offset { " + F_off" } else { "" },
        if f.free.friction { " − F_c sgn(ḣ)" } else { "" },
        c.area,
        c.force_per_duty,
        c.gravity,
        if c.virtual_enabled {
            format!("F_vt = {} N, k_vt = {} N/m, h_vt = {} mm", c.virtual_force, c.virtual_spring, units::to_mm(c.virtual_rest))
        } else {
            "virtual force and spring off (model (2))".into()
        }
    );
    let a = &id.assessment;
    if !a.ok() {
        let _ = writeln!(s, "## FIT FAILED\n");
        for x in &a.failures {
            let _ = writeln!(s, "- {x}");
        }
        let _ = writeln!(s, "\nThe numbers below are the attempt, not an estimate; no `params.toml` was written.\n");
    }
    for x in &a.warnings {
        let _ = writeln!(s, "**Warning:** {x}\n");
    }
    let _ = writeln!(
        s,
        "Information matrix (correlation form) condition number {:.3e}; the model explains {:.1} % of the training \
         height's variance.\n",
        f.information_cond,
        100.0 * a.r_squared
    );
    let _ = writeln!(s, "## Estimates\n");
    let val_fit = match &id.validation_fit {
        Some(Ok(v)) => Some(v),
        _ => None,
    };
    let _ = writeln!(
        s,
        "| Parameter | Estimate | SE (white residuals) | 95 % interval | SE (AR(1)-corrected) | Validation window alone | Paper | Initial guess |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for (i, e) in f.estimates.iter().enumerate() {
        let paper = PAPER_ESTIMATES.get(i).map(|v| format!("{v}")).unwrap_or_else(|| "—".into());
        let init = f.free.to_vec(&f.initial).get(i).copied().unwrap_or(f64::NAN);
        let alone = match val_fit.and_then(|v| v.estimates.get(i)) {
            Some(v) if e.value != 0.0 => format!("{:.5} ({:+.2} %)", v.value, 100.0 * (v.value - e.value) / e.value.abs()),
            Some(v) => format!("{:.5}", v.value),
            None => "—".into(),
        };
        let _ = writeln!(
            s,
            "| {} ({}) | {:.5} | {:.3e} | {:.5} … {:.5} | {:.3e} | {} | {} | {} |",
            e.name, e.unit, e.value, e.std_error, e.ci95.0, e.ci95.1, e.std_error_ar1, alone, paper, init
        );
    }
    if let Some(Err(e)) = &id.validation_fit {
        let _ = writeln!(s, "\nThe validation window alone could not be fitted: {e}.");
    }
    let _ = writeln!(
        s,
        "\nLevenberg–Marquardt (`levenberg-marquardt` crate, MINPACK-style trust region): **{}** after {} iterations \
         ({} residual evaluations) in {:.1} ms; SSE = {:.4e} m², N = {}, N − p = {}.\n",
        f.termination,
        f.iterations,
        f.evaluations,
        elapsed.as_secs_f64() * 1e3,
        f.sse,
        f.n,
        f.dof
    );
    let _ = writeln!(s, "## Table I — error of the simulated height\n");
    s.push_str(&table_one(id, c));
    let _ = writeln!(s, "\n## Notes\n");
    let _ = writeln!(
        s,
        "- **Standard errors** are σ̂·√diag((JᵀJ)⁻¹) with σ̂² = SSE/(N − p) and J the exact sensitivity Jacobian; \
         the 95 % intervals use Student's t. They assume white residuals. Residuals of 1 kHz data are strongly \
         autocorrelated as soon as the model is not exact (here ρ₁ = {:.4}), so the nominal intervals are then far too \
         narrow; the AR(1)-corrected SE (×√((1+ρ₁)/(1−ρ₁)) = ×{:.1}) is the more honest figure, and even it ignores \
         model error (bias), which dominates on real hardware.",
        f.residual_rho1,
        ((1.0 + f.residual_rho1.max(0.0)) / (1.0 - f.residual_rho1.max(0.0)).max(1e-12)).sqrt()
    );
    let _ = writeln!(
        s,
        "- **End stops**: the model clamps at 0 and {} mm with inelastic stops, exactly like the rig, so samples \
         where the plate rests on a stop are fitted, not excluded (with the paper's parameters the static equilibrium \
         is below the lower stop at 0 hPa and ≈ 1.5 mm at PEEP 6 hPa).",
        units::to_mm(c.stroke)
    );
    let _ = writeln!(
        s,
        "- **Simulation**: free-run output-error model from the measured p_bel (and u), exact zero-order-hold \
         discretization; each window starts from the height and velocity of a line fitted to its first 20 ms."
    );
    let _ = writeln!(
        s,
        "- The paper's Table I comes from the real test lung. On the virtual rig the imperfections are its Coulomb \
         friction, sensor noise and command delay (u = 0 here, so the delay does not act); {}",
        if f.free.friction {
            "with the friction flag the model contains the rig's stick–slip friction, so the remaining error is \
             essentially sensor noise."
        } else {
            "the linear model (5) cannot represent friction: the plate sticks a few millimetres away from its \
             equilibrium when it slows down (the paper's observation in its Fig. 8), the fit compensates with biased \
             m, d, k, and the error is of the paper's size. `--fit friction` adds F_c to the model."
        }
    );
    let _ = writeln!(
        s,
        "- `params.toml` sets `[plant] mass, damping, stiffness`{} in the units of the configuration (kg, N·s/m, N/m).\n",
        if f.free.friction { " and the virtual rig `[rig]` to the identified hardware including `friction` (N), and `[control] friction_comp` (N) for `hinf-2dof`" } else { "" }
    );
    let _ = writeln!(s, "Figures: `fig4_pressure.svg/png`, `fit_training.svg/png`, `fig8_validation.svg/png`.");
    let _ = params; // the config used is recorded by the caller's command line
    s
}

struct Series {
    label: &'static str,
    y: Vec<f64>,
    color: RGBColor,
}


/// Min/max decimation to at most ~2·`buckets` points, keeping peaks.
fn decimate(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 2 * buckets {
        return (0..n).map(|i| (x[i], y[i])).collect();
    }
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut imin, mut imax) = (start, start);
        for i in start..end {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, b) = if imin < imax { (imin, imax) } else { (imax, imin) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    }
    out
}

fn plot(out: &Path, stem: &str, title: &str, y_label: &str, t: &[f64], series: &[Series]) -> Result<()> {
    let svg = out.join(format!("{stem}.svg"));
    let png = out.join(format!("{stem}.png"));
    // rendered in memory, written atomically
    crate::plot::write_figure_to(
        &svg,
        &png,
        (1000, 420),
        |root| {
            draw(&root, title, y_label, t, series).map_err(|e| anyhow!("plot {}: {e}", svg.display()))?;
            root.present().map_err(|e| anyhow!("plot {}: {e}", svg.display()))
        },
        |root| {
            draw(&root, title, y_label, t, series).map_err(|e| anyhow!("plot {}: {e}", png.display()))?;
            root.present().map_err(|e| anyhow!("plot {}: {e}", png.display()))
        },
    )
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    t: &[f64],
    series: &[Series],
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (t0, t1) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &v in &s.y {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-9), (lo - pad)..(hi + pad))?;
    chart.configure_mesh().x_desc("t / s").y_desc(y_label).label_style(("sans-serif", 14)).draw()?;
    for s in series {
        let pts = decimate(t, &s.y, 4000);
        let color = s.color;
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(1)))?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_list_parses() {
        assert_eq!(parse_fit("").unwrap(), FreeSet::default());
        assert_eq!(parse_fit("friction, offset").unwrap(), FreeSet { friction: true, offset: true });
        assert!(parse_fit("mass").is_err());
        assert!(parse_initial("1,2").is_err());
        assert!(parse_initial("-1,2,3").is_err());
        assert_eq!(parse_initial("1,2,3").unwrap(), (1.0, 2.0, 3.0));
    }
}
