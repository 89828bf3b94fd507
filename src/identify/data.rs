//! Recorded identification data: the CSV format, its checks, time windows.
//!
//! CSV columns (header required, any order, extra columns ignored):
//! `t` (s), `p_bel` (hPa), `h` (mm), optional `u` (% of PWM duty, the VCA
//! command *beyond* the virtual force and spring of (5), i.e. the F_vc of
//! (5); 0 or absent when the VCA only realises the virtual terms). Header
//! names are matched case-insensitively and may carry a unit suffix such as
//! `t_s`, `p_bel_hPa`, `h_mm`, `u_percent` or `h [mm]`. Any sample rate;
//! time strictly increasing. Unit conversion goes through [`crate::units`].

use std::io::Read;
use std::path::Path;

use crate::units;

use super::IdentifyError;

/// A recording in SI units: time (s), bellow pressure (Pa), height (m) and
/// optionally the VCA duty beyond the virtual terms (1 = 100 %).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    pub t: Vec<f64>,
    pub p_bel: Vec<f64>,
    pub h: Vec<f64>,
    pub u: Option<Vec<f64>>,
}

/// A time window `[t0, t1]`, s (both samples included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub t0: f64,
    pub t1: f64,
}

impl Window {
    pub fn new(t0: f64, t1: f64) -> Self {
        Self { t0, t1 }
    }
    /// Parse `T0:T1` (seconds).
    pub fn parse(s: &str) -> Result<Self, IdentifyError> {
        let bad = || IdentifyError::BadWindow(format!("`{s}` is not a window T0:T1 in seconds (e.g. 0:50)"));
        let (a, b) = s.split_once(':').ok_or_else(bad)?;
        let t0: f64 = a.trim().parse().map_err(|_| bad())?;
        let t1: f64 = b.trim().parse().map_err(|_| bad())?;
        if !(t0.is_finite() && t1.is_finite()) || t1 <= t0 {
            return Err(IdentifyError::BadWindow(format!("`{s}`: need finite T0 < T1")));
        }
        Ok(Self { t0, t1 })
    }
}

impl std::fmt::Display for Window {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.t0, self.t1)
    }
}

impl Recording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Check lengths, finiteness and strictly increasing time.
    /// Indices in errors are reported as CSV line numbers (`index + 2`).
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let n = self.t.len();
        if self.p_bel.len() != n || self.h.len() != n || self.u.as_ref().is_some_and(|u| u.len() != n) {
            return Err(IdentifyError::Data("columns of different length".into()));
        }
        for i in 0..n {
            let line = i + 2;
            let vals = [("t", self.t[i]), ("p_bel", self.p_bel[i]), ("h", self.h[i])];
            for (name, v) in vals {
                if !v.is_finite() {
                    return Err(IdentifyError::Csv { line, msg: format!("column `{name}` is not a finite number ({v})") });
                }
            }
            if let Some(u) = &self.u {
                if !u[i].is_finite() {
                    return Err(IdentifyError::Csv { line, msg: format!("column `u` is not a finite number ({})", u[i]) });
                }
            }
            if i > 0 && self.t[i] <= self.t[i - 1] {
                return Err(IdentifyError::Csv {
                    line,
                    msg: format!("time is not increasing: t = {} s after t = {} s", self.t[i], self.t[i - 1]),
                });
            }
        }
        Ok(())
    }

    /// Index range `[i0, i1)` of the samples in `w`; errors when the window
    /// is not inside the data. The data cover `first … last + Δt` (Δt the
    /// mean sample interval: the last sample stands for the interval after
    /// it, so `52:100` is the end of data sampled at 1 kHz up to 99.999 s),
    /// with 1 ms or half a sample of tolerance at both ends.
    pub fn window_indices(&self, w: &Window) -> Result<(usize, usize), IdentifyError> {
        let n = self.t.len();
        if n == 0 {
            return Err(IdentifyError::Data("no samples".into()));
        }
        let (first, last) = (self.t[0], self.t[n - 1]);
        let dt = if n > 1 { (last - first) / (n - 1) as f64 } else { 0.0 };
        let tol = if n > 1 { (0.5 * dt).min(1e-3) } else { 1e-3 };
        if w.t0 < first - tol || w.t1 > last + dt + tol || w.t1 <= w.t0 {
            return Err(IdentifyError::BadWindow(format!(
                "window {w} s is outside the data, which cover {first} … {} s (samples {first} … {last} s)",
                units::fmt_edge(last + dt)
            )));
        }
        let i0 = self.t.partition_point(|&t| t < w.t0 - tol);
        let i1 = self.t.partition_point(|&t| t <= w.t1 + tol);
        Ok((i0, i1))
    }

    /// The samples `[i0, i1)`.
    pub fn slice(&self, i0: usize, i1: usize) -> Recording {
        Recording {
            t: self.t[i0..i1].to_vec(),
            p_bel: self.p_bel[i0..i1].to_vec(),
            h: self.h[i0..i1].to_vec(),
            u: self.u.as_ref().map(|u| u[i0..i1].to_vec()),
        }
    }

    /// Read the CSV format of this module (see the module doc).
    pub fn read_csv_path(path: &Path) -> Result<Self, IdentifyError> {
        let file = std::fs::File::open(path)
            .map_err(|e| IdentifyError::Io(format!("cannot open {}: {e}", path.display())))?;
        Self::read_csv(file)
    }

    /// Read the CSV format of this module from any reader.
    pub fn read_csv<R: Read>(reader: R) -> Result<Self, IdentifyError> {
        let mut rdr = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).flexible(false).from_reader(reader);
        let headers = rdr
            .headers()
            .map_err(|e| IdentifyError::Csv { line: 1, msg: format!("cannot read the header: {e}") })?
            .clone();
        let find = |names: &[&str]| headers.iter().position(|h| names.contains(&normalise(h).as_str()));
        let missing = |col: &str, unit: &str| IdentifyError::Csv {
            line: 1,
            msg: format!(
                "missing column `{col}` ({unit}); the header has [{}]; required: t (s), p_bel (hPa), h (mm); optional: u (%)",
                headers.iter().collect::<Vec<_>>().join(", ")
            ),
        };
        let it = find(&["t", "time"]).ok_or_else(|| missing("t", "s"))?;
        let ip = find(&["p_bel", "pbel"]).ok_or_else(|| missing("p_bel", "hPa"))?;
        let ih = find(&["h", "height"]).ok_or_else(|| missing("h", "mm"))?;
        let iu = find(&["u", "duty", "pwm"]);
        let mut rec = Recording { u: iu.map(|_| Vec::new()), ..Default::default() };
        for result in rdr.records() {
            let record = result.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize).unwrap_or(0);
                IdentifyError::Csv { line, msg: format!("malformed row: {e}") }
            })?;
            let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
            let get = |i: usize, name: &str| -> Result<f64, IdentifyError> {
                let s = record.get(i).unwrap_or("");
                let v: f64 = s.parse().map_err(|_| IdentifyError::Csv {
                    line,
                    msg: format!("column `{name}`: `{s}` is not a number"),
                })?;
                if !v.is_finite() {
                    return Err(IdentifyError::Csv { line, msg: format!("column `{name}` is not a finite number (`{s}`)") });
                }
                Ok(v)
            };
            let t = get(it, "t")?;
            if let Some(&prev) = rec.t.last() {
                if t <= prev {
                    return Err(IdentifyError::Csv {
                        line,
                        msg: format!("time is not increasing: t = {t} s after t = {prev} s"),
                    });
                }
            }
            rec.t.push(t);
            rec.p_bel.push(units::hpa(get(ip, "p_bel")?));
            rec.h.push(units::mm(get(ih, "h")?));
            if let (Some(iu), Some(u)) = (iu, rec.u.as_mut()) {
                u.push(units::percent(get(iu, "u")?));
            }
        }
        if rec.t.is_empty() {
            return Err(IdentifyError::Data("the CSV has a header but no data rows".into()));
        }
        Ok(rec)
    }

    /// Write the CSV format (t s, p_bel hPa, h mm, u %), full precision.
    pub fn write_csv<W: std::io::Write>(&self, w: W) -> Result<(), IdentifyError> {
        let mut wr = csv::Writer::from_writer(w);
        let io = |e: csv::Error| IdentifyError::Io(e.to_string());
        if self.u.is_some() {
            wr.write_record(["t", "p_bel", "h", "u"]).map_err(io)?;
        } else {
            wr.write_record(["t", "p_bel", "h"]).map_err(io)?;
        }
        for i in 0..self.len() {
            let t = format!("{}", self.t[i]);
            let p = format!("{}", units::to_hpa(self.p_bel[i]));
            let h = format!("{}", units::to_mm(self.h[i]));
            match &self.u {
                Some(u) => wr.write_record([t, p, h, format!("{}", units::to_percent(u[i]))]).map_err(io)?,
                None => wr.write_record([t, p, h]).map_err(io)?,
            }
        }
        wr.flush().map_err(|e| IdentifyError::Io(e.to_string()))?;
        Ok(())
    }

    /// Uniform sampling: returns the sample interval when the data are
    /// uniformly sampled (every interval within 1 % of the mean), else a
    /// copy linearly resampled onto a uniform grid at the median interval.
    pub fn uniform(&self) -> (f64, Option<Recording>) {
        let n = self.t.len();
        if n < 2 {
            return (1.0, None);
        }
        let mean = (self.t[n - 1] - self.t[0]) / (n - 1) as f64;
        let uniform = self.t.windows(2).all(|w| ((w[1] - w[0]) - mean).abs() <= 0.01 * mean);
        if uniform {
            return (mean, None);
        }
        let mut dts: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let dt = dts[dts.len() / 2];
        let m = ((self.t[n - 1] - self.t[0]) / dt).floor() as usize + 1;
        let mut out = Recording { u: self.u.as_ref().map(|_| Vec::with_capacity(m)), ..Default::default() };
        let mut j = 0;
        for i in 0..m {
            let t = self.t[0] + i as f64 * dt;
            while j + 2 < n && self.t[j + 1] < t {
                j += 1;
            }
            let a = ((t - self.t[j]) / (self.t[j + 1] - self.t[j])).clamp(0.0, 1.0);
            let lerp = |x: &[f64]| x[j] + a * (x[j + 1] - x[j]);
            out.t.push(t);
            out.p_bel.push(lerp(&self.p_bel));
            out.h.push(lerp(&self.h));
            if let (Some(u), Some(uo)) = (&self.u, out.u.as_mut()) {
                uo.push(lerp(u));
            }
        }
        (dt, Some(out))
    }
}

/// Lower-case a header and strip a unit suffix (`_s`, `_hpa`, `_mm`,
/// `_percent`, `_pct`, ` [unit]`, ` (unit)`).
fn normalise(h: &str) -> String {
    let mut s = h.trim().to_ascii_lowercase();
    if let Some(i) = s.find(['[', '(']) {
        s.truncate(i);
    }
    let s = s.trim().to_string();
    for suffix in ["_s", "_hpa", "_mm", "_percent", "_pct", "_%"] {
        if let Some(stripped) = s.strip_suffix(suffix) {
            return stripped.to_string();
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording that starts at 10 s (1 kHz, 10.000 … 19.999 s) covers up
    /// to 20 s: the mean interval is (last − first)/(n − 1) = 1 ms, so a
    /// window may end at 20 s (+ half a sample) and not beyond; the same at
    /// its start. (Catches a sample interval computed from last + first,
    /// which equals it only for data starting at 0.)
    #[test]
    fn a_recording_that_does_not_start_at_zero_covers_its_own_span() {
        let n = 10_000;
        let t: Vec<f64> = (0..n).map(|i| 10.0 + i as f64 * 1e-3).collect();
        let r = Recording { t, p_bel: vec![500.0; n], h: vec![0.02; n], u: None };
        assert_eq!(r.window_indices(&Window::new(15.0, 20.0)).unwrap().1, n);
        assert!(r.window_indices(&Window::new(15.0, 20.0004)).is_ok());
        assert!(r.window_indices(&Window::new(15.0, 20.002)).is_err());
        assert!(r.window_indices(&Window::new(9.9996, 12.0)).is_ok());
        assert!(r.window_indices(&Window::new(9.998, 12.0)).is_err());
    }

    /// `read_csv_path` reads the file's samples (as `read_csv` reads the
    /// same text), in SI; a missing file is an I/O error naming it.
    #[test]
    fn a_csv_file_is_read_from_its_path() {
        let text = "t [s],p_bel [hPa],h [mm]\n0,5,16.6\n0.001,5.5,16.7\n0.002,6,16.9\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ident.csv");
        std::fs::write(&path, text).unwrap();
        let r = Recording::read_csv_path(&path).unwrap();
        assert_eq!(r, Recording::read_csv(text.as_bytes()).unwrap());
        assert_eq!(r.len(), 3);
        assert_eq!(r.t, vec![0.0, 0.001, 0.002]);
        assert!((r.p_bel[1] - 550.0).abs() < 1e-9 && (r.h[2] - 16.9e-3).abs() < 1e-12);
        let missing = dir.path().join("nope.csv");
        let e = Recording::read_csv_path(&missing).unwrap_err().to_string();
        assert!(e.contains("nope.csv"), "{e}");
    }

    /// A non-uniform recording is resampled at its *median* interval: 1 ms
    /// samples with two 0.2 ms jitters in them give 1 ms, not the
    /// smallest interval.
    #[test]
    fn resampling_uses_the_median_interval() {
        let mut t: Vec<f64> = (0..20).map(|k| k as f64 * 1e-3).collect();
        t.insert(5, 4.2e-3);
        t.insert(12, 10.2e-3);
        let n = t.len();
        let rec = Recording { h: t.iter().map(|x| 0.01 + x).collect(), p_bel: vec![500.0; n], t, u: None };
        let (dt, resampled) = rec.uniform();
        assert!((dt - 1e-3).abs() < 1e-12, "{dt}");
        let r = resampled.expect("not uniform");
        assert_eq!(r.len(), 20);
        assert!((r.t[19] - 19e-3).abs() < 1e-12);
    }

    #[test]
    fn a_recording_is_empty_without_samples_only() {
        let empty = Recording { t: vec![], p_bel: vec![], h: vec![], u: None };
        assert!(empty.is_empty());
        let one = Recording { t: vec![0.0], p_bel: vec![0.0], h: vec![0.01], u: None };
        assert!(!one.is_empty() && one.len() == 1);
    }
}
