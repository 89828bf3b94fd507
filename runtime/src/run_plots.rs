//! The plots of a run (`simulate`, the experiments, `run`'s report),
//! accumulated online from its samples in bounded memory, whatever the run's
//! length:
//! - `overview`: the whole run, per horizontal pixel the min/max band of
//!   flow, airway pressure, p_mus, volume and plate height, and the worst
//!   breath's flow RMSE (breath-wise), readable at 300 s and at 24 h;
//! - `flow_height` (paper Fig. 9; Fig. 11 for a replay): 60 s around the
//!   first set-point change, or the first 60 s, from a bounded buffer;
//! - `breath` (Fig. 10): the first complete breath that ends after the
//!   middle of the run (the middle 4 s when no breath is scored), from a
//!   ring buffer of the last [`BREATH_RING_S`] seconds.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use anyhow::Result;
use testlung::closed_loop::Sample;
use testlung::metrics::BreathMetrics;
use testlung::params::{FlowSource, Params};
use testlung::units;

use crate::plot::{self, Band, BandPanel, Panel, Series};

/// Pixel columns of the overview's bands.
pub const COLUMNS: usize = 1200;
/// The longest breath the single-breath plot keeps whole, s.
pub const BREATH_RING_S: f64 = 60.0;

/// What the plots keep of one sample, clinical units.
#[derive(Debug, Clone, Copy)]
struct Pt {
    t: f64,
    flow: f64,
    flow_ref: f64,
    h: f64,
    h_ref: f64,
    u: f64,
}

impl Pt {
    fn of(s: &Sample) -> Self {
        Pt {
            t: s.t,
            flow: units::to_lps(s.meas.flow_m3ps),
            flow_ref: units::to_lps(s.flow_ref),
            h: units::to_mm(s.meas.h_m),
            h_ref: units::to_mm(s.h_ref),
            u: units::to_percent(s.u),
        }
    }
}

/// Per pixel column of [t0, t1): the lowest and highest value and their times.
#[derive(Debug, Clone)]
pub struct Envelope {
    t0: f64,
    t1: f64,
    /// Columns per second.
    scale: f64,
    cols: Vec<Option<((f64, f64), (f64, f64))>>,
}

impl Envelope {
    pub fn new(t0: f64, t1: f64, columns: usize) -> Self {
        let (t1, n) = (t1.max(t0 + 1e-9), columns.max(1));
        Self { t0, t1, scale: n as f64 / (t1 - t0), cols: vec![None; n] }
    }
    /// Add the value `y` at time `t` (non-finite values are skipped).
    #[inline]
    pub fn push(&mut self, t: f64, y: f64) {
        if !y.is_finite() {
            return;
        }
        let n = self.cols.len();
        let i = ((t - self.t0) * self.scale).floor();
        let i = if i.is_finite() { (i.max(0.0) as usize).min(n - 1) } else { 0 };
        match &mut self.cols[i] {
            Some((lo, hi)) => {
                if y < lo.1 {
                    *lo = (t, y);
                }
                if y > hi.1 {
                    *hi = (t, y);
                }
            }
            c @ None => *c = Some(((t, y), (t, y))),
        }
    }
    /// The band: per column the (t, min) and (t, max), at the column's centre
    /// time so lo and hi share an x.
    pub fn band(&self, label: &str, color: plotters::style::RGBColor) -> Band {
        let w = (self.t1 - self.t0) / self.cols.len() as f64;
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        for (i, c) in self.cols.iter().enumerate() {
            if let Some((l, h)) = c {
                let x = self.t0 + (i as f64 + 0.5) * w;
                lo.push((x, l.1));
                hi.push((x, h.1));
            }
        }
        Band { label: label.into(), color, lo, hi }
    }
}

/// The overview's channels.
#[derive(Debug, Clone, Copy)]
enum Ch {
    Flow,
    FlowRef,
    PawMeas,
    Paw,
    Pmus,
    VolTest,
    VolLung,
    H,
    HRef,
}
const CHANNELS: usize = 9;

/// The plots of one run, fed sample by sample ([`push`](Self::push)).
pub struct RunPlots {
    t0: f64,
    t_mid: f64,
    fig: &'static str,
    overview: Vec<Envelope>,
    breath_rmse: Envelope,
    v0: Option<(f64, f64)>,
    // Fig. 9 window: the first 60 s, or 20 s before to 40 s after the first set-point change
    first60: Vec<Pt>,
    before: VecDeque<Pt>,
    change: Option<f64>,
    window: Vec<Pt>,
    last_h_ref: Option<f64>,
    t_last: f64,
    // Fig. 10: the breath
    ring: VecDeque<Pt>,
    breath: Option<(f64, f64, Vec<Pt>)>,
    middle: Vec<Pt>,
}

impl RunPlots {
    /// A run of `n` samples of step `ts` from time `t0` (s) with `params`.
    pub fn new(params: &Params, t0: f64, n: u64, ts: f64) -> Self {
        let t1 = t0 + n as f64 * ts;
        Self {
            t0,
            t_mid: t0 + n as f64 * ts / 2.0,
            fig: match params.reference.source {
                FlowSource::Replay => "Fig. 11",
                FlowSource::LungModel => "Fig. 9",
            },
            overview: (0..CHANNELS).map(|_| Envelope::new(t0, t1, COLUMNS)).collect(),
            breath_rmse: Envelope::new(t0, t1, COLUMNS / 4),
            v0: None,
            first60: Vec::new(),
            before: VecDeque::new(),
            change: None,
            window: Vec::new(),
            last_h_ref: None,
            t_last: t0,
            ring: VecDeque::new(),
            breath: None,
            middle: Vec::new(),
        }
    }

    /// The next sample, and the breath it completed (if any).
    #[inline]
    pub fn push(&mut self, s: &Sample, done: Option<&BreathMetrics>) {
        let t = s.t;
        let (v_test, v_lung) = (units::to_litre(s.volume), units::to_litre(s.lung.volume));
        let (v0t, v0l) = *self.v0.get_or_insert((v_test, v_lung));
        let vals = [
            (Ch::Flow, units::to_lps(s.meas.flow_m3ps)),
            (Ch::FlowRef, units::to_lps(s.flow_ref)),
            (Ch::PawMeas, units::to_hpa(s.meas.p_aw_pa)),
            (Ch::Paw, units::to_hpa(s.p_aw)),
            (Ch::Pmus, units::to_hpa(s.lung.p_mus)),
            (Ch::VolTest, v_test - v0t),
            (Ch::VolLung, v_lung - v0l),
            (Ch::H, units::to_mm(s.meas.h_m)),
            (Ch::HRef, units::to_mm(s.h_ref)),
        ];
        for (c, y) in vals {
            self.overview[c as usize].push(t, y);
        }
        let p = Pt::of(s);
        self.t_last = t;
        // Fig. 9 window
        match self.change {
            None => {
                if self.last_h_ref.is_some_and(|h| h != s.h_ref) {
                    self.change = Some(t);
                    self.window = self.before.drain(..).filter(|q| q.t >= t - 20.0).collect();
                    self.window.push(p);
                    self.first60 = Vec::new();
                } else {
                    if t - self.t0 <= 60.0 {
                        self.first60.push(p);
                    }
                    self.before.push_back(p);
                    while self.before.front().is_some_and(|q| t - q.t > 20.0) {
                        self.before.pop_front();
                    }
                }
            }
            Some(tc) => {
                if t <= tc + 40.0 {
                    self.window.push(p);
                }
            }
        }
        self.last_h_ref = Some(s.h_ref);
        // Fig. 10 breath
        if self.breath.is_none() {
            self.ring.push_back(p);
            while self.ring.front().is_some_and(|q| t - q.t > BREATH_RING_S) {
                self.ring.pop_front();
            }
            if (self.t_mid - 2.0..self.t_mid + 2.0).contains(&t) {
                self.middle.push(p);
            }
            if let Some(b) = done {
                if b.t_end > self.t_mid {
                    let pts = self.ring.iter().filter(|q| q.t >= b.t_start && q.t < b.t_end).copied().collect();
                    self.breath = Some((b.t_start, b.t_end, pts));
                    self.ring = VecDeque::new();
                    self.middle = Vec::new();
                }
            }
        }
        if let Some(b) = done {
            self.breath_rmse.push(b.t_start, units::to_lps(b.rmse));
        }
    }

    /// Draw the three figures into `out` (SVG and PNG each, written atomically).
    pub fn draw(&self, out: &Path) -> Result<Vec<PathBuf>> {
        let mut files = Vec::new();
        let line = |label: &str, color, dashed, pts: &[Pt], f: fn(&Pt) -> f64| Series {
            label: label.into(),
            color,
            dashed,
            points: pts.iter().map(|p| (p.t, f(p))).collect(),
        };
        let flow_panel = |pts: &[Pt]| Panel {
            y_label: "flow (L/s)".into(),
            series: vec![
                line("measured", plot::MEASURED, false, pts, |p| p.flow),
                line("reference", plot::REFERENCE, true, pts, |p| p.flow_ref),
            ],
        };
        let height_panel = |pts: &[Pt]| Panel {
            y_label: "plate height (mm)".into(),
            series: vec![
                line("measured h", plot::MEASURED, false, pts, |p| p.h),
                line("reference h*", plot::REFERENCE, true, pts, |p| p.h_ref),
            ],
        };
        let window: &[Pt] = if self.change.is_some() { &self.window } else { &self.first60 };
        let (w0, w1) = match self.change {
            Some(tc) => ((tc - 20.0).max(self.t0), (tc + 40.0).min(self.t_last)),
            None => (self.t0, (self.t0 + 60.0).min(self.t_last)),
        };
        files.extend(plot::stacked(
            &out.join("flow_height"),
            &format!("Flow and plate height, {w0:.0} … {w1:.0} s (cf. paper {})", self.fig),
            "time (s)",
            &[flow_panel(window), height_panel(window)],
            (1400, 800),
        )?);
        files.extend(self.draw_overview(out)?);
        let (a, b, part) = match &self.breath {
            Some((a, b, pts)) => (*a, *b, pts.as_slice()),
            None => (self.t_mid - 2.0, self.t_mid + 2.0, self.middle.as_slice()),
        };
        let kept = part.first().map(|p| p.t).unwrap_or(a);
        let note = if kept > a + 1e-9 { format!(", the first {:.1} s not kept", kept - a) } else { String::new() };
        let fig10 = [
            flow_panel(part),
            Panel { y_label: "PWM (%)".into(), series: vec![line("u", plot::OTHER, false, part, |p| p.u)] },
        ];
        files.extend(plot::stacked(
            &out.join("breath"),
            &format!("Single breath {a:.1} … {b:.1} s{note} (cf. paper Fig. 10)"),
            "time (s)",
            &fig10,
            (1000, 700),
        )?);
        Ok(files)
    }

    fn draw_overview(&self, out: &Path) -> Result<[PathBuf; 2]> {
        let band = |c: Ch, label: &str, color| self.overview[c as usize].band(label, color);
        let panels = [
            BandPanel {
                y_label: "flow (L/s)".into(),
                bands: vec![band(Ch::FlowRef, "reference", plot::REFERENCE), band(Ch::Flow, "measured", plot::MEASURED)],
                lines: vec![],
            },
            BandPanel {
                y_label: "airway pressure (hPa)".into(),
                bands: vec![band(Ch::PawMeas, "measured p_aw", plot::MEASURED), band(Ch::Paw, "applied p_aw", plot::OTHER)],
                lines: vec![],
            },
            BandPanel {
                y_label: "p_mus (hPa)".into(),
                bands: vec![band(Ch::Pmus, "p_mus (≤ 0: effort)", plot::OTHER)],
                lines: vec![],
            },
            BandPanel {
                y_label: "volume − V(0) (L)".into(),
                bands: vec![band(Ch::VolLung, "lung model", plot::REFERENCE), band(Ch::VolTest, "test lung A·h", plot::MEASURED)],
                lines: vec![],
            },
            BandPanel {
                y_label: "plate height (mm)".into(),
                bands: vec![band(Ch::HRef, "reference h*", plot::REFERENCE), band(Ch::H, "measured h", plot::MEASURED)],
                lines: vec![],
            },
            BandPanel {
                y_label: "breath RMSE (L/s)".into(),
                bands: vec![self.breath_rmse.band("per breath (min…max)", plot::OTHER)],
                lines: vec![],
            },
        ];
        let span = self.overview[0].t1 - self.t0;
        let col = span / COLUMNS as f64;
        plot::banded(
            &out.join("overview"),
            &format!(
                "Whole run, {} s: min…max per {} s column",
                units::fmt_edge((span * 1e3).round() / 1e3),
                units::fmt_edge(shorten(col))
            ),
            "time (s)",
            &panels,
            (1400, 1500),
        )
    }
}

/// `x` to 3 significant digits.
fn shorten(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = 10f64.powi(x.abs().log10().floor() as i32 - 2);
    (x / e).round() * e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_keeps_each_columns_extremes() {
        let mut e = Envelope::new(0.0, 10.0, 10);
        for k in 0..1000 {
            let t = k as f64 / 100.0;
            e.push(t, (t * 7.0).sin() + if k == 555 { 5.0 } else { 0.0 });
        }
        e.push(3.0, f64::NAN);
        let b = e.band("x", plot::OTHER);
        assert_eq!(b.lo.len(), 10);
        assert_eq!(b.hi[5].1, (555.0f64 / 100.0 * 7.0).sin() + 5.0, "the spike is the max of column 5");
        for (i, (lo, hi)) in b.lo.iter().zip(&b.hi).enumerate() {
            let vals: Vec<f64> = (i * 100..(i + 1) * 100)
                .map(|k| (k as f64 / 100.0 * 7.0).sin() + if k == 555 { 5.0 } else { 0.0 })
                .collect();
            assert_eq!(lo.1, vals.iter().cloned().fold(f64::INFINITY, f64::min));
            assert_eq!(hi.1, vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
        }
    }
}
