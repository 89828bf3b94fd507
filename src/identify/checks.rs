//! Whether identification data can support a fit, and whether a fit is one.
//!
//! **Before the fit** ([`inputs`]): every column inside a plausible range
//! (h within the stroke with a [`H_MARGIN`] of sensor slack, |p_bel| ≤
//! [`P_BEL_MAX`], |u| ≤ [`U_MAX`]) and no isolated outlier (a Hampel test:
//! a sample farther from the median of its ±[`HAMPEL_HALF_WIDTH`]
//! neighbours than [`OUTLIER_SIGMAS`] robust standard deviations of those
//! deviations *and* than [`OUTLIER_SPAN_FRACTION`] of the column's 1–99 %
//! span; a step of the protocol is not an outlier, because the median of a
//! window across a step is the level the sample is on). Errors give the CSV
//! line (index + 2, as [`super::Recording::validate`] does), the column and
//! the value in its edge unit.
//!
//! **After the fit** ([`assess`]): failures (the estimate is not usable,
//! `testlung identify` exits non-zero and writes no `params.toml`):
//! m, d, k or F_c outside the physical range of their configuration key
//! (`plant.mass`, `plant.damping`, `plant.stiffness`, `rig.friction`);
//! m, d or k not distinguishable from 0 (|θ| < t₀.₉₇₅·SE with the
//! AR(1)-corrected SE); the information matrix's condition number (in
//! correlation form, [`correlation_condition`]) at or above
//! [`MAX_INFORMATION_COND`] (the data do not excite the parameters
//! separately); the model explaining less than [`MIN_R_SQUARED`] of the
//! training height's variance. Warning: residuals that are not white
//! (|ρ₁| > 3/√N, outside the 99.7 % band of white noise) make the nominal
//! 95 % intervals too narrow; they are flagged unreliable.

use nalgebra::DMatrix;

use super::data::Recording;
use super::model::ModelConstants;
use super::{t_quantile_975, FitReport, IdentifyError, WindowSim};
use crate::units::{self, fmt_edge};

/// Slack of the height sensor beyond the hard stops, m (2 mm).
pub const H_MARGIN: f64 = 2e-3;
/// Largest plausible |p_bel|, Pa (200 hPa: the VCA holds the plate only for
/// −49.8 … 69 hPa, README "Rig limits"; beyond 200 hPa a reading is a sensor fault).
pub const P_BEL_MAX: f64 = 2e4;
/// Largest plausible |u|, duty (200 %: the total duty is bounded by 100 %
/// and the virtual terms' share by another 100 %).
pub const U_MAX: f64 = 2.0;
/// Half-width of the Hampel window, samples.
pub const HAMPEL_HALF_WIDTH: usize = 5;
/// Robust standard deviations beyond which a sample is an outlier.
pub const OUTLIER_SIGMAS: f64 = 10.0;
/// Fraction of the column's 1–99 % span a deviation must also exceed.
pub const OUTLIER_SPAN_FRACTION: f64 = 0.1;
/// Condition number of the correlation-form information matrix at which a
/// fit fails: two sensitivities correlated to within ~1e-8.
pub const MAX_INFORMATION_COND: f64 = 1e8;
/// Smallest share of the training height's variance the model must explain.
pub const MIN_R_SQUARED: f64 = 0.5;

/// The verdict on a fit.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Assessment {
    /// Reasons the estimate is not usable (empty: the fit stands).
    pub failures: Vec<String>,
    /// Qualifications (e.g. unreliable intervals).
    pub warnings: Vec<String>,
    /// 1 − SSE/SST of the training window.
    pub r_squared: f64,
    /// Whether the nominal 95 % intervals may be trusted (white residuals).
    pub ci_reliable: bool,
}

impl Assessment {
    /// Whether the fit stands.
    pub fn ok(&self) -> bool {
        self.failures.is_empty()
    }
}

/// A column to check: name, values (SI), plausible range (SI), SI → edge, edge unit.
type Column<'a> = (&'static str, &'a [f64], f64, f64, fn(f64) -> f64, &'static str);

/// Check the recording's columns before a fit (see the module doc).
pub fn inputs(c: &ModelConstants, rec: &Recording) -> Result<(), IdentifyError> {
    rec.validate()?;
    let columns: [Column; 2] = [
        ("h", &rec.h, -H_MARGIN, c.stroke + H_MARGIN, units::to_mm, "mm"),
        ("p_bel", &rec.p_bel, -P_BEL_MAX, P_BEL_MAX, units::to_hpa, "hPa"),
    ];
    let u_col = rec.u.as_deref().map(|u| ("u", u, -U_MAX, U_MAX, units::to_percent as fn(f64) -> f64, "%"));
    for (name, x, lo, hi, edge, unit) in columns.into_iter().chain(u_col) {
        if let Some(i) = x.iter().position(|&v| !(lo..=hi).contains(&v)) {
            return Err(IdentifyError::Csv {
                line: i + 2,
                msg: format!(
                    "column `{name}` = {} {unit} is outside the plausible range {} … {} {unit}",
                    fmt_edge(edge(x[i])),
                    fmt_edge(edge(lo)),
                    fmt_edge(edge(hi))
                ),
            });
        }
        if let Some((i, med, sigma)) = hampel_outlier(x) {
            return Err(IdentifyError::Csv {
                line: i + 2,
                msg: format!(
                    "column `{name}` = {} {unit} is an outlier: {} {unit} from the median of its neighbours ({} {unit}), \
                     where the column's local noise is {} {unit}; repair or remove the sample",
                    fmt_edge(edge(x[i])),
                    fmt_edge(edge((x[i] - med).abs())),
                    fmt_edge(edge(med)),
                    fmt_edge(edge(sigma))
                ),
            });
        }
    }
    Ok(())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The first isolated outlier of `x`: (index, local median, robust σ).
fn hampel_outlier(x: &[f64]) -> Option<(usize, f64, f64)> {
    let n = x.len();
    if n < 2 * HAMPEL_HALF_WIDTH + 1 {
        return None;
    }
    let mut win = Vec::with_capacity(2 * HAMPEL_HALF_WIDTH + 1);
    let mut meds = Vec::with_capacity(n);
    for i in 0..n {
        let a = i.saturating_sub(HAMPEL_HALF_WIDTH);
        let b = (i + HAMPEL_HALF_WIDTH + 1).min(n);
        win.clear();
        win.extend_from_slice(&x[a..b]);
        meds.push(median(&mut win));
    }
    let dev: Vec<f64> = x.iter().zip(&meds).map(|(v, m)| (v - m).abs()).collect();
    let sigma = 1.4826 * median(&mut dev.clone());
    let mut sorted = x.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    let q = |p: f64| sorted[((n - 1) as f64 * p).round() as usize];
    let span = q(0.99) - q(0.01);
    let limit = (OUTLIER_SIGMAS * sigma).max(OUTLIER_SPAN_FRACTION * span);
    let i = dev.iter().position(|&d| d > limit)?;
    Some((i, meds[i], sigma))
}

/// Condition number of a symmetric positive semi-definite matrix `g` in
/// correlation form, `D^-1/2 g D^-1/2` with `D = diag g`: λ_max/λ_min
/// (∞ when a diagonal entry or λ_min is not positive).
pub fn correlation_condition(g: &DMatrix<f64>) -> f64 {
    let n = g.nrows();
    if n == 0 {
        return 1.0;
    }
    let d: Vec<f64> = (0..n).map(|i| g[(i, i)]).collect();
    if d.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
        return f64::INFINITY;
    }
    let c = DMatrix::from_fn(n, n, |i, j| g[(i, j)] / (d[i] * d[j]).sqrt());
    let ev = c.symmetric_eigenvalues();
    let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if lo.is_nan() || lo <= 0.0 {
        return f64::INFINITY;
    }
    hi / lo
}

/// Four significant digits (an estimate with its uncertainty).
fn sig4(x: f64) -> String {
    fmt_edge(format!("{x:.3e}").parse().unwrap_or(x))
}

/// The physical range of an estimate: its configuration key's (SI).
fn physical_range(name: &str) -> Option<(&'static str, f64, f64, &'static str)> {
    let key = match name {
        "mass" => "plant.mass",
        "damping" => "plant.damping",
        "stiffness" => "plant.stiffness",
        "friction" => "rig.friction",
        _ => return None,
    };
    let v = crate::variables::by_name(key)?;
    Some((v.name, v.to_si(v.min), v.to_si(v.max), v.unit_symbol()))
}

/// Judge a converged fit (see the module doc); `train` is the training
/// window simulated with the estimate.
pub fn assess(fit: &FitReport, train: &WindowSim) -> Assessment {
    let mut a = Assessment { ci_reliable: true, ..Default::default() };
    let tq = t_quantile_975(fit.dof as f64);
    for e in &fit.estimates {
        if !e.value.is_finite() {
            a.failures.push(format!("the estimate {} = {} is not a number", e.name, e.value));
            continue;
        }
        if let Some((key, lo, hi, unit)) = physical_range(e.name) {
            if e.value < lo || e.value > hi {
                a.failures.push(format!(
                    "the estimate {} = {} {unit} is outside the physical range {} … {} {unit} (of {key})",
                    e.name,
                    // six significant digits: an estimate, not a value to load back
                    crate::units::fmt_sig(e.value, 6),
                    fmt_edge(lo),
                    fmt_edge(hi)
                ));
                continue;
            }
        }
        if matches!(e.name, "mass" | "damping" | "stiffness") && e.value.abs() < tq * e.std_error_ar1 {
            a.failures.push(format!(
                "the data do not determine {}: {} ± {} {} (95 %, AR(1)-corrected) includes 0",
                e.name,
                sig4(e.value),
                sig4(tq * e.std_error_ar1),
                e.unit
            ));
        }
    }
    if fit.information_cond.is_nan() || fit.information_cond >= MAX_INFORMATION_COND {
        a.failures.push(format!(
            "the data do not excite the parameters separately: the information matrix's condition number is {:.3e} \
             (at most {:.0e})",
            fit.information_cond, MAX_INFORMATION_COND
        ));
    }
    let n = train.measured.len().max(1) as f64;
    let mean = train.measured.iter().sum::<f64>() / n;
    let sst: f64 = train.measured.iter().map(|h| (h - mean).powi(2)).sum();
    let sse: f64 = train.measured.iter().zip(&train.simulated).map(|(m, s)| (m - s).powi(2)).sum();
    a.r_squared = if sst > 0.0 { 1.0 - sse / sst } else { f64::NEG_INFINITY };
    if a.r_squared.is_nan() || a.r_squared < MIN_R_SQUARED {
        a.failures.push(format!(
            "the model explains {:.1} % of the training height's variance (at least {:.0} % needed): \
             the height does not follow the pressure and duty the way model (5) says",
            100.0 * a.r_squared.max(-9.99),
            100.0 * MIN_R_SQUARED
        ));
    }
    let white = 3.0 / (fit.n.max(1) as f64).sqrt();
    if fit.residual_rho1.abs() > white {
        a.ci_reliable = false;
        a.warnings.push(format!(
            "the 95 % intervals are unreliable: the residuals are not white (lag-1 autocorrelation ρ₁ = {:.3}, white \
             residuals would give |ρ₁| < {:.3}), so the nominal intervals are too narrow; the AR(1)-corrected standard \
             errors are wider but still assume the model is right, and correlated residuals usually mean it is not \
             (friction, a hold, a sensor's dynamics): neither bounds that error — compare the estimates from other \
             windows (e.g. --train and --validate swapped)",
            fit.residual_rho1, white
        ));
    }
    a
}

/// How many combined standard errors two windows' estimates may differ by
/// before [`window_spread`] speaks: 3 (for independent white-noise
/// estimates a false alarm in 0.27 % of the parameters).
pub const WINDOW_SPREAD_SIGMAS: f64 = 3.0;

/// The window-to-window spread of the estimates: a warning when the fit on
/// the validation window alone (`val`, started from the training estimate)
/// differs from the training fit in m, d or k by more than
/// [`WINDOW_SPREAD_SIGMAS`] combined standard errors of white residuals,
/// √(SE₁² + SE₂²) (two independent estimates of the same value), or that it
/// could not be made. The intervals then understate the uncertainty; the
/// differences, listed for every free parameter with whether they also
/// exceed the AR(1)-corrected standard errors combined the same way, are
/// the data's own measure of it. `None`: the windows agree.
pub fn window_spread(train: &FitReport, val: &Result<FitReport, String>) -> Option<String> {
    let v = match val {
        Ok(v) => v,
        Err(e) => {
            return Some(format!(
                "the validation window alone could not be fitted ({e}), so there is no window-to-window check of the \
                 estimates' uncertainty"
            ))
        }
    };
    let k = WINDOW_SPREAD_SIGMAS;
    let mut beyond_white = false;
    let mut beyond_ar1 = Vec::new();
    let mut parts = Vec::new();
    for (a, b) in train.estimates.iter().zip(&v.estimates) {
        let d = b.value - a.value;
        if matches!(a.name, "mass" | "damping" | "stiffness") {
            beyond_white |= !(d.abs() <= k * a.std_error.hypot(b.std_error));
        }
        if !(d.abs() <= k * a.std_error_ar1.hypot(b.std_error_ar1)) {
            beyond_ar1.push(a.name);
        }
        let rel = if a.value != 0.0 { format!(" ({:+.2} %)", 100.0 * d / a.value.abs()) } else { String::new() };
        parts.push(format!("{} {} {}{rel}", a.name, sig4(b.value), a.unit));
    }
    if !beyond_white {
        return None;
    }
    Some(format!(
        "the validation window alone gives {} against the training estimate: more than {k} combined standard errors \
         of white residuals allow{}, so the intervals understate the uncertainty (model error: friction, a hold, the \
         sensors); take the differences between the windows as the uncertainty of the estimate",
        parts.join(", "),
        if beyond_ar1.is_empty() {
            String::from(" (within the AR(1)-corrected ones)")
        } else {
            format!(", and for {} also more than the AR(1)-corrected ones", beyond_ar1.join(", "))
        }
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The median of an odd count is the middle value; of an even count the
    /// mean of the two middle values (the Hampel filter's windows are even
    /// at the edges of the record), whatever the order given.
    /// Every estimate with a configuration key has that key's range as its
    /// physical range (the friction is the rig's); the offset has none.
    #[test]
    fn physical_ranges_are_the_keys_ranges() {
        for (name, key) in [("mass", "plant.mass"), ("damping", "plant.damping"), ("stiffness", "plant.stiffness"), ("friction", "rig.friction")] {
            let (k, lo, hi, _) = physical_range(name).unwrap_or_else(|| panic!("{name} has no range"));
            let v = crate::variables::by_name(key).unwrap();
            assert_eq!((k, lo, hi), (key, v.to_si(v.min), v.to_si(v.max)));
        }
        assert!(physical_range("offset").is_none());
    }

    /// The span term of the outlier rule (module doc): on a record whose
    /// local noise is zero (MAD 0, a noise-free staircase), a deviation is
    /// an outlier only beyond 10 % of the 1–99 % span. Levels 10 and 20
    /// (span 10, ratio 2): a glitch of 0.5 is below 0.1·10 = 1 and passes,
    /// one of 1.5 is above it and is flagged at its index.
    #[test]
    fn with_no_local_noise_the_span_decides() {
        let stair = |glitch: f64| {
            let mut x: Vec<f64> = (0..400).map(|i| if (i / 100) % 2 == 0 { 10.0 } else { 20.0 }).collect();
            x[250] += glitch;
            x
        };
        assert_eq!(hampel_outlier(&stair(0.0)), None);
        assert_eq!(hampel_outlier(&stair(0.5)), None, "below 10 % of the span");
        let (i, med, sigma) = hampel_outlier(&stair(1.5)).expect("above 10 % of the span");
        assert_eq!((i, med, sigma), (250, 10.0, 0.0));
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [5.0, 1.0, 3.0]), 3.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [10.0, -2.0, 7.0, 0.0, 1.0, 30.0]), 0.5 * (1.0 + 7.0));
        assert_eq!(median(&mut [2.0]), 2.0);
    }

    #[test]
    fn correlation_condition_of_known_matrices() {
        // diag(1, 1e6): correlation form is the identity → 1, whatever the units
        assert!((correlation_condition(&DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e6])) - 1.0).abs() < 1e-12);
        // correlation ρ: eigenvalues 1 ± ρ → (1+ρ)/(1−ρ)
        let r = 0.9;
        let g = DMatrix::from_row_slice(2, 2, &[4.0, 2.0 * 3.0 * r, 2.0 * 3.0 * r, 9.0]);
        assert!((correlation_condition(&g) - 19.0).abs() < 1e-9, "{}", correlation_condition(&g));
        assert_eq!(correlation_condition(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0])), f64::INFINITY);
        // a diagonal entry that is not a positive finite number (a parameter
        // with no information, or broken data) makes the matrix singular in
        // correlation form: ∞, whatever the other entries
        for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            let g = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, bad]);
            assert_eq!(correlation_condition(&g), f64::INFINITY, "diagonal entry {bad}");
        }
    }

    #[test]
    fn hampel_finds_a_spike_but_not_a_step() {
        let mut x: Vec<f64> = (0..200).map(|i| if i < 100 { 10.0 } else { 22.0 } + 0.01 * ((i * 7919) % 13) as f64).collect();
        assert_eq!(hampel_outlier(&x), None, "a step is not an outlier");
        x[150] = 40.0;
        assert_eq!(hampel_outlier(&x).map(|o| o.0), Some(150));
        let flat = vec![16.6; 100];
        assert_eq!(hampel_outlier(&flat), None);
    }

    /// The filter needs one full window, 2·HAMPEL_HALF_WIDTH + 1 samples: at
    /// exactly that length a spike is found; one sample shorter nothing is
    /// checked (a window that short has no neighbourhood to judge by).
    #[test]
    fn hampel_checks_from_one_full_window_on() {
        let w = 2 * HAMPEL_HALF_WIDTH + 1;
        let series = |n: usize| -> Vec<f64> {
            let mut x: Vec<f64> = (0..n).map(|i| 10.0 + 0.01 * ((i * 7919) % 13) as f64).collect();
            x[n / 2] = 40.0;
            x
        };
        assert_eq!(hampel_outlier(&series(w)).map(|o| o.0), Some(w / 2));
        assert_eq!(hampel_outlier(&series(w - 1)), None);
    }
}
