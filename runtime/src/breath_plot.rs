//! The plots of the breath analysis: `breaths_window.{svg,png}` (airway
//! pressure, flow, volume and p_mus over a time window, with the
//! ventilator's inspirations and the effort onset → breath start intervals
//! as markers) and `breaths_bars.{svg,png}` (per-breath bars of Vt_insp and
//! of the trigger delay). Both are filled one sample / one breath at a time
//! by [`crate::breaths::Recorder`]; only the window's samples and one short
//! record per breath are kept.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use testlung::units;
use testlung::ventilation::{Asynchrony, Breath, VentSample};

use crate::plot::{self, Panel, Series};

/// The samples and breaths of the plotted window (clinical units).
#[derive(Default)]
pub struct Window {
    /// Length of the window from the first sample, s (0: no plot).
    pub seconds: f64,
    t: Vec<f64>,
    p_aw: Vec<f64>,
    flow: Vec<f64>,
    volume: Vec<f64>,
    p_mus: Vec<f64>,
    /// (t_start, t_insp_end, effort onset) of the breaths starting inside the window.
    breaths: Vec<(f64, f64, Option<f64>)>,
}

impl Window {
    pub fn new(seconds: f64) -> Self {
        Self { seconds, ..Self::default() }
    }

    fn t_end(&self) -> f64 {
        self.t.first().map_or(f64::NEG_INFINITY, |t0| t0 + self.seconds)
    }

    /// Keep the sample if it lies in the window.
    #[inline]
    pub fn sample(&mut self, s: &VentSample) {
        if self.seconds > 0.0 && (self.t.is_empty() || s.t <= self.t_end()) {
            self.t.push(s.t);
            self.p_aw.push(units::to_hpa(s.p_aw));
            self.flow.push(units::to_lps(s.flow));
            self.volume.push(s.volume.map(units::to_litre).unwrap_or(f64::NAN));
            if let Some(p) = s.p_mus {
                self.p_mus.push(units::to_hpa(p));
            }
        }
    }

    /// Keep the breath's markers if it starts in the window.
    pub fn breath(&mut self, b: &Breath) {
        if self.seconds > 0.0 && b.t_start < self.t_end() {
            let onset = if b.asynchrony.has(Asynchrony::DOUBLE_TRIGGER) { None } else { b.effort_onset };
            self.breaths.push((b.t_start, b.t_insp_end, onset));
        }
    }

    /// `out/breaths_window.{svg,png}`; nothing for fewer than two samples.
    pub fn plot(mut self, out: &Path) -> Result<Vec<PathBuf>> {
        if self.t.len() < 2 {
            return Ok(Vec::new());
        }
        // Volume integrated for the plot when the trace has none.
        if self.volume.iter().all(|v| v.is_nan()) {
            let mut v = 0.0;
            for i in 0..self.t.len() {
                if i > 0 {
                    v += 0.5 * (self.flow[i] + self.flow[i - 1]) * (self.t[i] - self.t[i - 1]);
                }
                self.volume[i] = v;
            }
        }
        let series = |label: &str, color, ys: &[f64]| Series {
            label: label.into(),
            color,
            dashed: false,
            points: self.t.iter().copied().zip(ys.iter().copied()).collect(),
        };
        // Markers: 1 during the ventilator's inspiration (its rising edge is
        // the breath start); 0.5 from the effort onset to the breath start.
        let (mut insp, mut trig) = (Vec::with_capacity(self.t.len()), Vec::with_capacity(self.t.len()));
        let mut j = 0;
        for &t in &self.t {
            while j + 1 < self.breaths.len() && self.breaths[j + 1].0 <= t {
                j += 1;
            }
            let near = self.breaths.get(j.saturating_sub(1)..(j + 2).min(self.breaths.len())).unwrap_or(&[]);
            let i = near.iter().any(|&(s, e, _)| t >= s && t < e);
            let g = near.iter().any(|&(s, _, o)| o.is_some_and(|o| t >= o && t < s));
            insp.push(if i { 1.0 } else { 0.0 });
            trig.push(if g { 0.5 } else { 0.0 });
        }
        let mut panels = vec![
            Panel { y_label: "p_aw (hPa)".into(), series: vec![series("p_aw", plot::MEASURED, &self.p_aw)] },
            Panel { y_label: "flow (L/s)".into(), series: vec![series("flow", plot::MEASURED, &self.flow)] },
            Panel { y_label: "volume (L)".into(), series: vec![series("volume", plot::MEASURED, &self.volume)] },
        ];
        if !self.p_mus.is_empty() {
            panels.push(Panel { y_label: "p_mus (hPa)".into(), series: vec![series("p_mus", plot::REFERENCE, &self.p_mus)] });
        }
        panels.push(Panel {
            y_label: "markers".into(),
            series: vec![
                series("inspiration", plot::MEASURED, &insp),
                series("onset → start", plot::REFERENCE, &trig),
            ],
        });
        let span = self.t[self.t.len() - 1] - self.t[0];
        let files = plot::stacked(&out.join("breaths_window"), &format!("Breaths, first {span:.0} s"), "t (s)", &panels, (1400, 1100))?;
        Ok(files.to_vec())
    }
}

/// At most this many breaths get a bar (the first ones of the run).
pub const MAX_BARS: usize = 300;

/// Per-breath bars: index, Vt_insp (mL), trigger delay (ms) if computable, asynchronous.
#[derive(Default)]
pub struct Bars {
    rows: Vec<(u64, f64, Option<f64>, bool)>,
    total: u64,
}

impl Bars {
    pub fn breath(&mut self, b: &Breath) {
        self.total += 1;
        if self.rows.len() < MAX_BARS {
            let ms = b.trigger_delay_pressure.map(|d| 1e3 * d);
            self.rows.push((b.index, units::to_litre(b.vt_insp) * 1e3, ms, b.asynchrony.0 != 0));
        }
    }

    /// `out/breaths_bars.{svg,png}`; nothing without breaths.
    pub fn plot(&self, out: &Path) -> Result<Vec<PathBuf>> {
        if self.rows.is_empty() {
            return Ok(Vec::new());
        }
        let title = if self.total as usize > self.rows.len() {
            format!("Per breath: Vt and trigger delay (breaths 0–{} of {})", self.rows.len() - 1, self.total)
        } else {
            format!("Per breath: Vt and trigger delay ({} breaths)", self.total)
        };
        let stem = out.join("breaths_bars");
        let (svg, png) = (stem.with_extension("svg"), stem.with_extension("png"));
        plot::register_font()?;
        let size = (1400, 800);
        self.draw(SVGBackend::new(&svg, size).into_drawing_area(), &title).with_context(|| format!("writing {}", svg.display()))?;
        self.draw(BitMapBackend::new(&png, size).into_drawing_area(), &title).with_context(|| format!("writing {}", png.display()))?;
        Ok(vec![svg, png])
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, title: &str) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        let areas = root.split_evenly((2, 1));
        let x0 = self.rows[0].0 as f64 - 0.5;
        let x1 = self.rows[self.rows.len() - 1].0 as f64 + 0.5;
        let panels: [(&str, Vec<(f64, f64, bool)>); 2] = [
            ("Vt_insp (mL)", self.rows.iter().map(|r| (r.0 as f64, r.1, r.3)).collect()),
            ("trigger delay (ms)", self.rows.iter().filter_map(|r| r.2.map(|d| (r.0 as f64, d, r.3))).collect()),
        ];
        for (area, (label, bars)) in areas.iter().zip(panels) {
            let lo = bars.iter().map(|b| b.1).fold(0.0f64, f64::min);
            let hi = bars.iter().map(|b| b.1).fold(0.0f64, f64::max);
            let pad = ((hi - lo) * 0.08).max(1e-6);
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, (lo - if lo < 0.0 { pad } else { 0.0 })..(hi + pad))
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("breath (index; red: asynchronous)")
                .y_desc(label)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(e)?;
            chart
                .draw_series(bars.iter().map(|&(x, y, asy)| {
                    let c = if asy { plot::REFERENCE } else { plot::MEASURED };
                    Rectangle::new([(x - 0.35, 0.0), (x + 0.35, y)], c.filled())
                }))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }
}
