//! Timing histograms of a run (wake-up latency and compute time per cycle),
//! as SVG and PNG. The text needs a TrueType font: DejaVu Sans is loaded at
//! run time from [`FONT_PATH`] (Debian package `fonts-dejavu-core`); no font
//! is shipped with the project.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

/// The font registered for the plots' text.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

/// Register DejaVu Sans as "sans-serif" once; the error names the path.
pub fn register_font() -> Result<()> {
    FONT.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH).map_err(|e| {
            format!("plots need the font {FONT_PATH} ({e}); install the Debian package fonts-dejavu-core")
        })?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("the font {FONT_PATH} could not be parsed"))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Histogram bins of `v` (µs): (lower edge, count) with `n` bins from 0 (or
/// the minimum when negative) up to the 99.9th percentile, plus the last
/// bin collecting everything above.
fn bins(v: &[f64], n: usize) -> (f64, f64, Vec<u64>) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(|a, b| a.total_cmp(b));
    if s.is_empty() {
        return (0.0, 1.0, vec![0; n]);
    }
    let lo = s[0].min(0.0);
    let hi = s[((s.len() - 1) as f64 * 0.999) as usize].max(lo + 1e-3);
    let w = (hi - lo) / n as f64;
    let mut c = vec![0u64; n];
    for x in s {
        let i = (((x - lo) / w) as usize).min(n - 1);
        c[i] += 1;
    }
    (lo, w, c)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>, title: &str, series: &[(&str, &[f64])]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let title_area = root.titled(title, ("sans-serif", 20)).map_err(|e| anyhow!("{e}"))?;
    let panels = title_area.split_evenly((series.len(), 1));
    for (panel, (name, data)) in panels.iter().zip(series) {
        let (lo, w, counts) = bins(data, 100);
        let ymax = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
        let xmax = lo + w * counts.len() as f64;
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .caption(*name, ("sans-serif", 16))
            .build_cartesian_2d(lo..xmax, 0f64..ymax * 1.05)
            .map_err(|e| anyhow!("{e}"))?;
        let _ = chart.configure_mesh().x_desc("µs (last bin: ≥ p99.9)").y_desc("cycles").draw();
        chart
            .draw_series(counts.iter().enumerate().filter(|(_, &c)| c > 0).map(|(i, &c)| {
                let x0 = lo + w * i as f64;
                Rectangle::new([(x0, 0.0), (x0 + w, c as f64)], BLUE.mix(0.6).filled())
            }))
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Write `<stem>.svg` and `<stem>.png` with the histograms of wake-up
/// latency and compute time (µs).
pub fn timing_histograms(stem: &Path, title: &str, wake_us: &[f64], compute_us: &[f64]) -> Result<()> {
    let series: [(&str, &[f64]); 2] = [("wake-up latency", wake_us), ("compute time", compute_us)];
    // Text is laid out with ab_glyph for both backends: the font is needed for SVG too.
    register_font()?;
    let svg = stem.with_extension("svg");
    draw(SVGBackend::new(&svg, (900, 700)).into_drawing_area(), title, &series)
        .with_context(|| format!("writing {}", svg.display()))?;
    let png = stem.with_extension("png");
    draw(BitMapBackend::new(&png, (900, 700)).into_drawing_area(), title, &series)
        .with_context(|| format!("writing {}", png.display()))?;
    Ok(())
}
