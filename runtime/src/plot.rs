//! Plots of the command line, written as SVG and PNG side by side.
//!
//! Text layout needs a font (for PNG and SVG alike): DejaVu Sans is loaded from the system at run time
//! (Debian package `fonts-dejavu-core`); the error names the path when it is
//! missing. SVG needs none. Long traces are reduced to a min/max envelope
//! per horizontal pixel, so a 300 s run at 1 kHz draws every extreme and
//! still makes a small file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Where the PNG font is read from.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Register the PNG font once per process.
pub fn register_font() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH)
            .map_err(|e| format!("PNG plots need the font {FONT_PATH} (Debian package fonts-dejavu-core): {e}"))?;
        let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, leaked)
            .map_err(|_| format!("{FONT_PATH} is not a usable TrueType font"))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// One line of a panel.
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
}

/// One panel of stacked time plots.
pub struct Panel {
    pub y_label: String,
    pub series: Vec<Series>,
}

/// The measured line (blue, as in the paper) and the reference (red dashed).
pub const MEASURED: RGBColor = RGBColor(31, 90, 200);
pub const REFERENCE: RGBColor = RGBColor(210, 40, 40);
pub const OTHER: RGBColor = RGBColor(60, 60, 60);

/// Reduce `pts` (sorted by x) to at most ~2·`buckets` points keeping each
/// bucket's minimum and maximum, in order.
pub fn envelope(pts: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if pts.len() <= 2 * buckets || buckets == 0 {
        return pts.to_vec();
    }
    let per = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for chunk in pts.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, x_label: &str, panels: &[Panel]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|e| anyhow!("{e:?}"))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.into_iter().zip(panels) {
        let all = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in all {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = ((y1 - y0) * 0.06).max(1e-9);
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))
            .map_err(|e| anyhow!("{e:?}"))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e:?}"))?;
        // Dashed (reference) lines first, so the measured line stays visible on top.
        let mut order: Vec<&Series> = panel.series.iter().collect();
        order.sort_by_key(|s| !s.dashed);
        for s in order {
            let pts = envelope(&s.points, 1500);
            let style = s.color.stroke_width(if s.dashed { 2 } else { 1 });
            let anno = if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, style)).map_err(|e| anyhow!("{e:?}"))?
            } else {
                chart.draw_series(LineSeries::new(pts, style)).map_err(|e| anyhow!("{e:?}"))?
            };
            let c = s.color;
            anno.label(s.label.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e:?}"))?;
    }
    root.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}

/// Write `stem.svg` and `stem.png` with stacked panels sharing the x axis.
/// Returns the two paths.
pub fn stacked(stem: &Path, title: &str, x_label: &str, panels: &[Panel], size: (u32, u32)) -> Result<[PathBuf; 2]> {
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    register_font()?; // text layout needs the font for SVG too
    draw(SVGBackend::new(&svg, size).into_drawing_area(), title, x_label, panels)
        .with_context(|| format!("writing {}", svg.display()))?;
    draw(BitMapBackend::new(&png, size).into_drawing_area(), title, x_label, panels)
        .with_context(|| format!("writing {}", png.display()))?;
    Ok([svg, png])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_in_order() {
        let pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64)).collect();
        let e = envelope(&pts, 100);
        assert!(e.len() <= 200);
        assert!(e.windows(2).all(|w| w[0].0 < w[1].0));
        let max = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!(e.iter().any(|p| p.1 == max));
    }
}
