//! The sampled ventilator: one tick per step Ts, input the measured flow at
//! its port, output the airway pressure it applies over the coming step.
//! Equations and the order of decisions: docs/ventilator.md and the module
//! docs of [`super`].

use serde::{Deserialize, Serialize};

use super::params::{Mode, Trigger, VentError, VentParams};

/// Phase of the ventilator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Expiration,
    Inspiration,
}

/// What happened at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Event {
    /// A breath started: `triggered` by the patient (flow or pressure
    /// trigger) or mandatory (set rate, backup rate).
    BreathStart { triggered: bool },
    /// Inspiration ended (time-, flow- or volume-cycled, or the time limit).
    CycleOff,
}

impl Event {
    /// Integer code of the FMU's `event` output and the events CSV:
    /// 1 triggered start, 2 mandatory start, 3 cycle-off (0 = none).
    pub fn code(e: Option<Event>) -> i32 {
        match e {
            None => 0,
            Some(Event::BreathStart { triggered: true }) => 1,
            Some(Event::BreathStart { triggered: false }) => 2,
            Some(Event::CycleOff) => 3,
        }
    }
}

/// The result of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VentOutput {
    /// Airway pressure applied over [t_k, t_{k+1}), Pa.
    pub p_aw: f64,
    /// Phase in force over [t_k, t_{k+1}).
    pub phase: Phase,
    /// The event decided at this tick, if any.
    pub event: Option<Event>,
}

/// Counters and the last breath's figures.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VentStats {
    pub breaths: u64,
    pub triggered: u64,
    pub mandatory: u64,
    /// Start and cycle-off time of the last breath, s (None before the first).
    pub t_last_start: Option<f64>,
    pub t_last_cycle: Option<f64>,
    /// Volume of the current or last inspiration, integrated from the measured flow, m³.
    pub vt_delivered: f64,
    /// Peak measured flow of the current or last inspiration, m³/s.
    pub peak_flow: f64,
}

/// The ventilator. Times are counted in ticks (settings rounded to the
/// nearest tick once, at construction), so every decision is exact on the
/// grid t_k = k·Ts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ventilator {
    p: VentParams,
    /// Ticks: lockout, inspiratory time, time limit, rise time, breath period (0 = no mandatory breaths).
    n_lockout: u64,
    n_insp: u64,
    n_insp_max: u64,
    n_period: u64,
    /// Tick index k of the next tick.
    k: u64,
    phase: Phase,
    /// Tick of the last breath start (None before the first) and of the last cycle-off.
    k_start: Option<u64>,
    k_cycle: Option<u64>,
    /// VC-AC: ∫(V_ref − V) dt over the inspiration, m³·s.
    vc_integral: f64,
    stats: VentStats,
}

fn ticks(t: f64, ts: f64) -> u64 {
    (t / ts).round() as u64
}

impl Ventilator {
    /// A validated ventilator in expiration at k = 0.
    pub fn new(p: VentParams) -> Result<Self, VentError> {
        p.validate()?;
        let n_period = if p.rate > 0.0 { ticks(1.0 / p.rate, p.ts).max(1) } else { 0 };
        Ok(Ventilator {
            p,
            n_lockout: ticks(p.lockout, p.ts),
            n_insp: ticks(p.t_insp, p.ts).max(1),
            n_insp_max: ticks(p.t_insp_max, p.ts).max(1),
            n_period,
            k: 0,
            phase: Phase::Expiration,
            k_start: None,
            k_cycle: None,
            vc_integral: 0.0,
            stats: VentStats::default(),
        })
    }
    pub fn params(&self) -> &VentParams {
        &self.p
    }
    /// Index of the next tick.
    pub fn ticks(&self) -> u64 {
        self.k
    }
    pub fn phase(&self) -> Phase {
        self.phase
    }
    pub fn stats(&self) -> &VentStats {
        &self.stats
    }
    pub fn ts(&self) -> f64 {
        self.p.ts
    }

    /// The output of the next tick for the measured flow `q` (m³/s), without advancing.
    pub fn evaluate(&self, q: f64) -> Result<VentOutput, VentError> {
        let mut c = self.clone();
        c.step(q)
    }

    /// Tick k: decide with the measured flow q_k (m³/s, positive into the
    /// lung), return the pressure for [t_k, t_{k+1}) and advance to k+1.
    pub fn step(&mut self, q: f64) -> Result<VentOutput, VentError> {
        let k = self.k;
        let ts = self.p.ts;
        if !q.is_finite() {
            return Err(VentError::NonFiniteFlow { t: k as f64 * ts, flow: q });
        }
        let mut event = None;
        match self.phase {
            Phase::Expiration => {
                if self.p.mode != Mode::Cpap {
                    let armed = self.k_cycle.is_none_or(|c| k - c >= self.n_lockout);
                    let triggered = armed
                        && match self.p.trigger {
                            Trigger::Flow => q > self.p.trigger_flow,
                            Trigger::Pressure => self.p.r_exp * q >= self.p.trigger_pressure,
                            Trigger::Off => false,
                        };
                    // the mandatory timer starts at t = 0 as if a breath had started there,
                    // so every trace begins in expiration
                    let mandatory = self.n_period > 0 && k - self.k_start.unwrap_or(0) >= self.n_period;
                    if triggered || mandatory {
                        event = Some(Event::BreathStart { triggered });
                        self.phase = Phase::Inspiration;
                        self.k_start = Some(k);
                        self.stats.breaths += 1;
                        if triggered {
                            self.stats.triggered += 1;
                        } else {
                            self.stats.mandatory += 1;
                        }
                        self.stats.t_last_start = Some(k as f64 * ts);
                        self.stats.vt_delivered = 0.0;
                        self.stats.peak_flow = q;
                        self.vc_integral = 0.0;
                    }
                }
            }
            Phase::Inspiration => {
                let j = k - self.k_start.unwrap_or(k);
                self.stats.vt_delivered += q * ts;
                self.stats.peak_flow = self.stats.peak_flow.max(q);
                let cycle = match self.p.mode {
                    Mode::Pcv => j >= self.n_insp,
                    Mode::Psv => j >= self.n_insp_max || (self.stats.peak_flow > 0.0 && q < self.p.cycle_off * self.stats.peak_flow),
                    Mode::VcAc => j >= self.n_insp_max || self.stats.vt_delivered >= self.p.vt,
                    Mode::Cpap => true,
                };
                if cycle {
                    event = Some(Event::CycleOff);
                    self.phase = Phase::Expiration;
                    self.k_cycle = Some(k);
                    self.stats.t_last_cycle = Some(k as f64 * ts);
                }
            }
        }
        let p_aw = self.pressure(k, q);
        if self.phase == Phase::Inspiration && self.p.mode == Mode::VcAc && p_aw < self.p.p_max {
            // conditional integration: no wind-up while the pressure limit binds
            self.vc_integral += self.vc_error(k) * self.p.ts;
        }
        self.k += 1;
        Ok(VentOutput { p_aw, phase: self.phase, event })
    }

    /// VC-AC volume error V_ref − V at tick k of the inspiration, m³:
    /// V_ref = q_set·(j+1)·Ts, V the rectangle sum of the measured flow.
    fn vc_error(&self, k: u64) -> f64 {
        let j = k - self.k_start.unwrap_or(k);
        self.p.insp_flow * (j + 1) as f64 * self.p.ts - self.stats.vt_delivered
    }

    /// Pressure over [t_k, t_{k+1}) in the phase now in force.
    fn pressure(&self, k: u64, q: f64) -> f64 {
        let p = &self.p;
        match self.phase {
            Phase::Expiration => p.peep - p.r_exp * q,
            Phase::Inspiration => {
                let j = k - self.k_start.unwrap_or(k);
                let ramp = |dp: f64| {
                    let r = if p.rise_time > 0.0 { ((j + 1) as f64 * p.ts / p.rise_time).min(1.0) } else { 1.0 };
                    p.peep + dp * r
                };
                match p.mode {
                    Mode::Pcv => ramp(p.p_insp),
                    Mode::Psv => ramp(p.p_support),
                    Mode::VcAc => {
                        let e = self.vc_error(k);
                        (p.peep + (e + (self.vc_integral + e * p.ts) / p.vc_ti) / p.vc_compliance).clamp(p.peep, p.p_max)
                    }
                    Mode::Cpap => p.peep,
                }
            }
        }
        .min(p.p_max)
    }
}
