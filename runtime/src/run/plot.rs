//! Timing histograms of a run (wake-up latency and compute time per cycle),
//! as SVG and PNG. The text needs a TrueType font: DejaVu Sans is loaded at
//! run time from [`FONT_PATH`] (Debian package `fonts-dejavu-core`); no font
//! is shipped with the project.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use plotters::prelude::*;

use super::histogram::Histogram;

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

/// `n` linear bins (µs) of a histogram of ns, from 0 (or the minimum when
/// negative) up to its 99.9th percentile, the last bin collecting everything
/// above: (lower edge, width, counts). Each bucket of the histogram counts in
/// the bin of its midpoint.
fn bins(h: &Histogram, n: usize) -> (f64, f64, Vec<u64>) {
    let Some((min, _)) = h.min_max() else { return (0.0, 1.0, vec![0; n]) };
    let lo = (min as f64 * 1e-3).min(0.0);
    let hi = (h.quantile(0.999) * 1e-3).max(lo + 1e-3);
    let w = (hi - lo) / n as f64;
    let mut c = vec![0u64; n];
    for (edge, width, count) in h.buckets() {
        let mid = (edge + 0.5 * width) * 1e-3;
        let i = (((mid - lo) / w).max(0.0) as usize).min(n - 1);
        c[i] += count;
    }
    (lo, w, c)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>, title: &str, series: &[(&str, &Histogram)]) -> Result<()>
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
/// latency and compute time (recorded in ns, drawn in µs).
pub fn timing_histograms(stem: &Path, title: &str, wake: &Histogram, compute: &Histogram) -> Result<()> {
    let series: [(&str, &Histogram); 2] = [("wake-up latency", wake), ("compute time", compute)];
    // Text is laid out with ab_glyph for both backends: the font is needed for SVG too.
    register_font()?;
    // rendered in memory, written atomically
    crate::plot::write_figure(stem, (900, 700), |a| draw(a, title, &series), |a| draw(a, title, &series))?;
    Ok(())
}
