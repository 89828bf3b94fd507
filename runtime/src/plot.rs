//! Plots of the command line, written as SVG and PNG side by side.
//!
//! Text layout needs a font (for PNG and SVG alike): DejaVu Sans is loaded from the system at run time
//! (Debian package `fonts-dejavu-core`); the error names the path when it is
//! missing. Long traces are reduced to a min/max envelope
//! per horizontal pixel, so a 300 s run at 1 kHz draws every extreme and
//! still makes a small file; [`banded`] draws such envelopes as filled
//! bands (readable from 300 s to 24 h). Legends stand right of the data.
//! Every file is rendered in memory and written atomically
//! ([`write_figure`]): a full disk leaves no truncated file under the
//! final name.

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

/// A min/max band of one channel: per horizontal pixel the lowest and the
/// highest value (`lo`, `hi`: (x, y) in x order, one of each per pixel).
pub struct Band {
    pub label: String,
    pub color: RGBColor,
    pub lo: Vec<(f64, f64)>,
    pub hi: Vec<(f64, f64)>,
}

/// One panel of [`banded`]: bands under lines.
pub struct BandPanel {
    pub y_label: String,
    pub bands: Vec<Band>,
    pub lines: Vec<Series>,
}

/// Width of the legend column right of each panel, px.
const LEGEND_W: i32 = 190;

struct View<'a> {
    y_label: &'a str,
    bands: &'a [Band],
    series: &'a [Series],
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, x_label: &str, panels: &[View]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.into_iter().zip(panels) {
        let w = area.dim_in_pixel().0 as i32;
        let (area, legend) = area.split_horizontally(w - LEGEND_W);
        let band_pts = panel.bands.iter().flat_map(|b| b.lo.iter().chain(b.hi.iter()));
        let all = panel.series.iter().flat_map(|s| s.points.iter()).chain(band_pts);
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
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for b in panel.bands {
            // the polygon: hi forward, lo backward (non-finite values dropped)
            let poly: Vec<(f64, f64)> =
                b.hi.iter().chain(b.lo.iter().rev()).copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            if poly.len() >= 3 {
                chart.draw_series(std::iter::once(Polygon::new(poly, b.color.mix(0.3).filled()))).map_err(err)?;
            }
            chart.draw_series(LineSeries::new(b.hi.iter().copied(), b.color.stroke_width(1))).map_err(err)?;
            chart.draw_series(LineSeries::new(b.lo.iter().copied(), b.color.stroke_width(1))).map_err(err)?;
        }
        // Dashed (reference) lines first, so the measured line stays visible on top.
        let mut order: Vec<&Series> = panel.series.iter().collect();
        order.sort_by_key(|s| !s.dashed);
        for s in order {
            let pts = envelope(&s.points, 1500);
            let style = s.color.stroke_width(if s.dashed { 2 } else { 1 });
            if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, style)).map_err(err)?;
            } else {
                chart.draw_series(LineSeries::new(pts, style)).map_err(err)?;
            }
        }
        // the legend, right of the data
        let mut y = 24;
        for b in panel.bands {
            legend.draw(&Rectangle::new([(6, y - 6), (30, y + 6)], b.color.mix(0.3).filled())).map_err(err)?;
            legend.draw(&Rectangle::new([(6, y - 6), (30, y + 6)], b.color.stroke_width(1))).map_err(err)?;
            legend.draw(&Text::new(b.label.clone(), (36, y - 8), ("sans-serif", 14))).map_err(err)?;
            y += 22;
        }
        for s in panel.series {
            let style = s.color.stroke_width(2);
            if s.dashed {
                legend.draw(&PathElement::new(vec![(6, y), (14, y)], style)).map_err(err)?;
                legend.draw(&PathElement::new(vec![(20, y), (30, y)], style)).map_err(err)?;
            } else {
                legend.draw(&PathElement::new(vec![(6, y), (30, y)], style)).map_err(err)?;
            }
            legend.draw(&Text::new(s.label.clone(), (36, y - 8), ("sans-serif", 14))).map_err(err)?;
            y += 22;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Render `stem.svg` and `stem.png` in memory (`draw_svg`, `draw_png`: the
/// same drawing on either backend) and write each atomically
/// ([`testlung::files::write_atomic`]). Returns the two paths.
pub fn write_figure(
    stem: &Path,
    size: (u32, u32),
    draw_svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> Result<()>,
    draw_png: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<[PathBuf; 2]> {
    let (svg, png) = (stem.with_extension("svg"), stem.with_extension("png"));
    write_figure_to(&svg, &png, size, draw_svg, draw_png)?;
    Ok([svg, png])
}

/// [`write_figure`] to the given paths.
pub fn write_figure_to(
    svg: &Path,
    png: &Path,
    size: (u32, u32),
    draw_svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> Result<()>,
    draw_png: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<()> {
    register_font()?; // text layout needs the font for SVG too
    let mut text = String::new();
    draw_svg(SVGBackend::with_string(&mut text, size).into_drawing_area()).with_context(|| format!("drawing {}", svg.display()))?;
    testlung::files::write_atomic(svg, text.as_bytes()).with_context(|| format!("writing {}", svg.display()))?;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    draw_png(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area()).with_context(|| format!("drawing {}", png.display()))?;
    let bytes = encode_png(&rgb, size).with_context(|| format!("encoding {}", png.display()))?;
    testlung::files::write_atomic(png, &bytes).with_context(|| format!("writing {}", png.display()))?;
    Ok(())
}

/// An 8-bit RGB image as PNG bytes.
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Default);
    enc.set_filter(png::FilterType::Paeth);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Write `stem.svg` and `stem.png` with stacked panels sharing the x axis.
/// Returns the two paths.
pub fn stacked(stem: &Path, title: &str, x_label: &str, panels: &[Panel], size: (u32, u32)) -> Result<[PathBuf; 2]> {
    let views: Vec<View> = panels.iter().map(|p| View { y_label: &p.y_label, bands: &[], series: &p.series }).collect();
    write_figure(stem, size, |a| draw(a, title, x_label, &views), |a| draw(a, title, x_label, &views))
}

/// Like [`stacked`], with min/max bands under the lines.
pub fn banded(stem: &Path, title: &str, x_label: &str, panels: &[BandPanel], size: (u32, u32)) -> Result<[PathBuf; 2]> {
    let views: Vec<View> = panels.iter().map(|p| View { y_label: &p.y_label, bands: &p.bands, series: &p.lines }).collect();
    write_figure(stem, size, |a| draw(a, title, x_label, &views), |a| draw(a, title, x_label, &views))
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
