//! Synthetic traces with known answers for the ventilation tests (SI units).
#![allow(dead_code)]

use testlung::ventilation::VentSample;

/// A passive RC lung driven by a square airway pressure, by its closed form.
/// R in Pa·s/m³, C in m³/Pa, pressures in Pa, times in s.
#[derive(Clone, Copy)]
pub struct RcSquare {
    pub r: f64,
    pub c: f64,
    pub peep: f64,
    pub dp: f64,
    pub t_i: f64,
    pub t_e: f64,
}

impl RcSquare {
    pub fn standard() -> Self {
        // R 10 hPa·s/L, C 50 mL/hPa (τ = 0.5 s), PEEP 5 hPa, ΔP 10 hPa, T_i 1 s, T_e 2 s.
        Self { r: 1e6, c: 5e-7, peep: 500.0, dp: 1000.0, t_i: 1.0, t_e: 2.0 }
    }
    pub fn tau(&self) -> f64 {
        self.r * self.c
    }
    pub fn period(&self) -> f64 {
        self.t_i + self.t_e
    }
    /// Periodic steady state: volume above FRC at the start (V0) and end (V1) of inspiration.
    pub fn v0_v1(&self) -> (f64, f64) {
        let a = (-self.t_i / self.tau()).exp();
        let b = (-self.t_e / self.tau()).exp();
        let vinf = self.c * self.dp;
        let v1 = vinf * (1.0 - a) / (1.0 - a * b);
        (v1 * b, v1)
    }
    /// Pressure (right-continuous), volume and flow at time t (inspiration starts at t = n·period).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let (v0, v1) = self.v0_v1();
        let ph = t - (t / self.period()).floor() * self.period();
        // Snap phases within 1e-9 s of a switch onto it (stamps are k·dt in floating point).
        let ph = if (ph - self.period()).abs() < 1e-9 { 0.0 } else { ph };
        let insp = ph < self.t_i - 1e-9;
        let (p, v) = if insp {
            let vinf = self.c * self.dp;
            (self.peep + self.dp, vinf + (v0 - vinf) * (-ph / self.tau()).exp())
        } else {
            (self.peep, v1 * (-(ph - self.t_i) / self.tau()).exp())
        };
        let q = (p - self.peep - v / self.c) / self.r;
        (p, v, q)
    }
    pub fn sample(&self, t: f64, with_volume: bool) -> VentSample {
        let (p, v, q) = self.at(t);
        VentSample { t, p_aw: p, flow: q, volume: with_volume.then_some(v), p_mus: None, p_alv: None }
    }
    /// Regular samples from t0 to t1 (inclusive) at dt.
    pub fn regular(&self, t0: f64, t1: f64, dt: f64, with_volume: bool) -> Vec<VentSample> {
        let k0 = (t0 / dt).round() as i64;
        let k1 = (t1 / dt).round() as i64;
        (k0..=k1).map(|k| self.sample(k as f64 * dt, with_volume)).collect()
    }
}

/// A tiny deterministic generator (xorshift) for jitter.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub const HPA: f64 = 100.0;
pub const LPS: f64 = 1e-3;

/// One patient effort: onset time (the first sample with p_mus < 0 is the
/// next one), time to the nadir, relaxation time, amplitude (Pa).
#[derive(Clone, Copy, Debug)]
pub struct Effort {
    pub onset: f64,
    pub t_n: f64,
    pub t_r: f64,
    pub amp: f64,
}
impl Effort {
    pub fn new(onset: f64, t_n: f64, t_r: f64) -> Self {
        Self { onset, t_n, t_r, amp: 5.0 * HPA }
    }
    pub fn p_mus(&self, t: f64) -> f64 {
        let x = t - self.onset;
        if x <= 1e-9 || x >= self.t_n + self.t_r - 1e-9 {
            0.0
        } else if x <= self.t_n + 1e-9 {
            -self.amp * (std::f64::consts::FRAC_PI_2 * x / self.t_n).sin()
        } else {
            -self.amp * (1.0 - (x - self.t_n) / self.t_r)
        }
    }
    pub fn nadir(&self) -> f64 {
        self.onset + self.t_n
    }
}

/// One ventilator breath: inspiration [start, end) at +0.5 L/s and 15 hPa,
/// expiration at −0.3 L/s for `exp_flow_time` then 0, PEEP 5 hPa.
#[derive(Clone, Copy, Debug)]
pub struct VentBreath {
    pub start: f64,
    pub end: f64,
    pub exp_flow_time: f64,
}

/// A scenario: ventilator breaths and efforts on a 1 ms grid. Between an
/// effort's onset and the start of the breath it triggers, p_aw dips 1 hPa
/// below PEEP (the trigger pressure drop).
pub struct Scenario {
    pub breaths: Vec<VentBreath>,
    pub efforts: Vec<Effort>,
    pub t_end: f64,
    pub dt: f64,
}

pub const PEEP: f64 = 5.0 * HPA;
pub const PINSP: f64 = 15.0 * HPA;
pub const DIP: f64 = 1.0 * HPA;

impl Scenario {
    pub fn samples(&self) -> Vec<VentSample> {
        let n = (self.t_end / self.dt).round() as i64;
        (0..=n)
            .map(|k| {
                let t = k as f64 * self.dt;
                let mut p = PEEP;
                let mut q = 0.0;
                for b in &self.breaths {
                    if t >= b.start - 1e-9 && t < b.end - 1e-9 {
                        p = PINSP;
                        q = 0.5 * LPS;
                    } else if t >= b.end - 1e-9 && t < b.end + b.exp_flow_time - 1e-9 {
                        q = -0.3 * LPS;
                    }
                }
                let mut pm = 0.0;
                for e in &self.efforts {
                    pm += e.p_mus(t);
                    // the dip before a triggered breath
                    if let Some(b) = self.breaths.iter().find(|b| b.start > e.onset && b.start < e.nadir()) {
                        if t > e.onset + 1e-9 && t < b.start - 1e-9 {
                            p = PEEP - DIP;
                        }
                    }
                }
                VentSample { t, p_aw: p, flow: q, volume: None, p_mus: Some(pm), p_alv: None }
            })
            .collect()
    }
}

pub fn vb(start: f64, end: f64) -> VentBreath {
    VentBreath { start, end, exp_flow_time: 0.08 }
}

/// One of each asynchrony, and synchronous breaths around them (see the test).
pub fn asynchrony_scenario() -> Scenario {
    let breaths = vec![
        vb(1.1, 2.1),   // a: synchronous (cycling delay +0.1)
        vb(5.1, 6.1),   // b: synchronous
        vb(9.1, 9.5),   // c: premature (−0.5 s)
        vb(13.1, 13.75), // d1: cycling delay −0.25 s (synchronous)
        vb(13.85, 14.2), // d2: double trigger (same effort)
        vb(20.0, 21.0), // f: auto-trigger (no effort)
        vb(24.1, 25.2), // g: delayed (+0.6 s)
        vb(28.0, 29.0), // h: ventilator-initiated, effort starts inside: reverse trigger
        vb(32.1, 33.1), // i: synchronous
        vb(36.1, 36.8), // closes i (incomplete itself)
    ];
    let efforts = vec![
        Effort::new(1.0, 1.0, 1.0),
        Effort::new(5.0, 1.0, 1.0),
        Effort::new(9.0, 1.0, 1.0),
        Effort::new(13.0, 1.0, 1.0),
        Effort::new(17.0, 0.5, 0.5), // e: ineffective
        Effort::new(24.0, 0.6, 1.0),
        Effort::new(28.3, 0.5, 0.5),
        Effort::new(32.0, 1.0, 1.0),
        Effort::new(36.0, 1.0, 0.5),
    ];
    Scenario { breaths, efforts, t_end: 37.0, dt: 1e-3 }
}

/// Ten synchronous patient-triggered breaths, 4 s apart.
pub fn synchronous_scenario() -> Scenario {
    let mut breaths = Vec::new();
    let mut efforts = Vec::new();
    for n in 0..11 {
        let t0 = 1.0 + 4.0 * n as f64;
        efforts.push(Effort::new(t0, 1.0, 1.0));
        breaths.push(VentBreath { start: t0 + 0.1, end: t0 + 1.1, exp_flow_time: 0.8 });
    }
    Scenario { breaths, efforts, t_end: 43.0, dt: 1e-3 }
}
