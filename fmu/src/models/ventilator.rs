//! Ventilator: the core's reference ventilator ([`testlung::ventilator`])
//! as an FMI model — modes PCV, PSV, VC-AC, CPAP (docs/ventilator.md).
//!
//! Ports match TestLung's: input `flow` (L/s, the measured airway flow,
//! TestLung's output `flow`), output `p_aw` (hPa, TestLung's input). `p_aw`
//! has direct feed-through from `flow` (the decision of tick k uses q_k);
//! TestLung's `flow` has none, so the pair forms no algebraic loop. A master
//! at t_k: read TestLung.flow, set Ventilator.flow, read Ventilator.p_aw,
//! set TestLung.p_aw, step both.
//!
//! **Variables.** The parameters are the core's key table
//! ([`testlung::ventilator::keys::KEYS`], edge units hPa, L/min, L, s, %,
//! 1/min) plus the words `mode` and `trigger`; all are fixed (set before
//! fmi2ExitInitializationMode, where the settings are cross-checked and
//! the ventilator is built). Outputs are those of the tick in progress:
//! the ventilator's decision for the current input, cached until the next
//! set or step (`event`: 1 triggered breath start, 2 mandatory breath
//! start, 3 cycle-off, 0 none at this tick).

use std::path::Path;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use testlung::units;
use testlung::ventilator::keys::{Key, KEYS};
use testlung::ventilator::{Event, Mode, Phase, Trigger, VentOutput, VentParams, VentStats, Ventilator as Core};

use crate::fmi2::Causality::{Input, Output, Parameter};
use crate::fmi2::Variability::{Continuous, Discrete, Fixed};
use crate::fmi2::{Cache, DefaultExperiment, Env, Interface, Model, ModelError, ModelInfo, Variable};

/// The FMU's model: staged settings, the running ventilator, the input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ventilator {
    params: VentParams,
    vent: Option<Core>,
    /// Input flow, m³/s.
    flow: f64,
    out: Cache<(VentOutput, VentStats)>,
}

/// First value reference of the numeric keys (vr = KEY_VR0 + position in `KEYS`).
const KEY_VR0: u32 = 110;

fn key(k: usize) -> Result<&'static Key, ModelError> {
    KEYS.get(k).ok_or_else(|| ModelError::Failed(format!("no ventilator key {k}")))
}

fn out(m: &Ventilator) -> Result<(VentOutput, VentStats), ModelError> {
    m.out.get().copied().ok_or_else(|| ModelError::Failed("outputs not evaluated".into()))
}

fn or_minus_one(t: Option<f64>) -> f64 {
    t.unwrap_or(-1.0)
}

/// The variable table.
pub fn variables() -> Vec<Variable<Ventilator>> {
    type V = Variable<Ventilator>;
    let mut v = vec![
        V::real("flow", 0, Input, Continuous, |m, _| Ok(units::to_lps(m.flow)), Some(|m, _, x| {
            m.flow = units::L_PER_S.to_si(x);
            m.out.clear();
            Ok(())
        }))
        .unit(units::L_PER_S)
        .range(-100.0, 100.0)
        .describe("Measured airway flow at the ventilator's port, positive into the lung (TestLung's output `flow`)"),
        V::real("p_aw", 1, Output, Continuous, |m, _| Ok(units::to_hpa(out(m)?.0.p_aw)), None)
            .unit(units::HPA)
            .feedthrough()
            .describe("Airway pressure applied over the coming step (TestLung's input `p_aw`)"),
        V::integer("phase", 2, Output, Discrete, |m, _| Ok(i32::from(out(m)?.0.phase == Phase::Inspiration)), None)
            .range(0.0, 1.0)
            .feedthrough()
            .describe("1 in inspiration, 0 in expiration"),
        V::integer("event", 3, Output, Discrete, |m, _| Ok(Event::code(out(m)?.0.event)), None)
            .range(0.0, 3.0)
            .feedthrough()
            .describe("Event of the current tick: 1 triggered breath start, 2 mandatory breath start, 3 cycle-off, 0 none"),
        V::integer("breaths", 4, Output, Discrete, |m, _| Ok(out(m)?.1.breaths.min(i32::MAX as u64) as i32), None)
            .range(0.0, i32::MAX as f64)
            .feedthrough()
            .describe("Breaths started since the start"),
        V::integer("triggered_breaths", 5, Output, Discrete, |m, _| Ok(out(m)?.1.triggered.min(i32::MAX as u64) as i32), None)
            .range(0.0, i32::MAX as f64)
            .feedthrough()
            .describe("Patient-triggered breaths"),
        V::integer("mandatory_breaths", 6, Output, Discrete, |m, _| Ok(out(m)?.1.mandatory.min(i32::MAX as u64) as i32), None)
            .range(0.0, i32::MAX as f64)
            .feedthrough()
            .describe("Mandatory breaths (set or backup rate)"),
        V::real("t_breath_start", 7, Output, Continuous, |m, _| Ok(or_minus_one(out(m)?.1.t_last_start)), None)
            .unit(units::SECOND)
            .feedthrough()
            .describe("Time of the last breath start (-1 before the first)"),
        V::real("t_cycle_off", 8, Output, Continuous, |m, _| Ok(or_minus_one(out(m)?.1.t_last_cycle)), None)
            .unit(units::SECOND)
            .feedthrough()
            .describe("Time of the last cycle-off (-1 before the first)"),
        V::real("vt_delivered", 9, Output, Continuous, |m, _| Ok(units::LITRE.from_si(out(m)?.1.vt_delivered)), None)
            .unit(units::LITRE)
            .feedthrough()
            .describe("Volume of the current or last inspiration (sum of the measured flow times Ts)"),
        V::real("peak_flow", 10, Output, Continuous, |m, _| Ok(units::to_lps(out(m)?.1.peak_flow)), None)
            .unit(units::L_PER_S)
            .feedthrough()
            .describe("Peak measured flow of the current or last inspiration"),
        V::string("mode", 100, Parameter, Fixed, |m, _| Ok(m.params.mode.name().to_string()), Some(|m, _, s| {
            m.params.mode = Mode::parse(s).map_err(|e| ModelError::Invalid(e.to_string()))?;
            Ok(())
        }))
        .describe("Mode: pcv (pressure control A/C), psv (pressure support), vcv (volume control A/C), cpap"),
        V::string("trigger", 101, Parameter, Fixed, |m, _| Ok(m.params.trigger.name().to_string()), Some(|m, _, s| {
            m.params.trigger = Trigger::parse(s).map_err(|e| ModelError::Invalid(e.to_string()))?;
            Ok(())
        }))
        .describe("Patient trigger: flow, pressure or off"),
    ];
    for (i, k) in KEYS.iter().enumerate() {
        v.push(
            V::real(k.name, KEY_VR0 + i as u32, Parameter, Fixed, |m, i| Ok(key(i)?.get_edge(&m.params)), Some(|m, i, x| {
                key(i)?.set_edge(&mut m.params, x).map_err(|e| ModelError::Invalid(e.to_string()))
            }))
            .unit(k.unit)
            .range(k.min, k.max)
            .describe(k.description)
            .key(i),
        );
    }
    v
}

impl Model for Ventilator {
    const IDENTIFIER: &'static str = "Ventilator";

    fn info() -> ModelInfo {
        let mut body = String::from(
            "<p>The testlung reference ventilator (modes PCV, PSV, VC-AC, CPAP), sampled at <code>ts</code>. \
Input <code>flow</code> (L/s, the measured airway flow, TestLung's output), output <code>p_aw</code> (hPa, TestLung's \
input), with direct feed-through. Couple it with TestLung.fmu: at each communication point read TestLung.flow, set \
Ventilator.flow, read Ventilator.p_aw, set TestLung.p_aw, step both. Equations: docs/ventilator.md of the testlung \
project.</p>\n<h2>Parameters</h2>\n<table><tr><th>key</th><th>unit</th><th>range</th><th>description</th></tr>\n",
        );
        for k in KEYS {
            body += &format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{} … {}</td><td>{}</td></tr>\n",
                k.name,
                k.unit.symbol,
                units::fmt_edge(k.min),
                units::fmt_edge(k.max),
                k.description.replace('<', "&lt;")
            );
        }
        body += "</table>\n";
        ModelInfo {
            description: "Reference ventilator (PCV, PSV, VC-AC, CPAP): measured airway flow in, airway pressure out",
            log_events: "Initialization (the settings in force)",
            default_experiment: DefaultExperiment { start: 0.0, stop: 30.0, step: VentParams::default().ts },
            doc_title: "Ventilator — the testlung reference ventilator FMU",
            doc_body: body,
            resources_readme: "Ventilator FMU resources (none are used).\n",
        }
    }

    #[inline]
    fn interface() -> &'static Interface<Self> {
        static I: OnceLock<Interface<Ventilator>> = OnceLock::new();
        I.get_or_init(|| Interface::new(variables()))
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, ModelError> {
        Ok(Ventilator { params: VentParams::default(), vent: None, flow: 0.0, out: Cache::empty() })
    }

    fn ts(&self) -> f64 {
        self.params.ts
    }

    fn ticks(&self) -> u64 {
        self.vent.as_ref().map_or(0, Core::ticks)
    }

    fn step_to(&mut self, k_end: u64) -> Result<(), ModelError> {
        let q = self.flow;
        let v = self.vent.as_mut().ok_or_else(|| ModelError::Failed("the ventilator was not built".into()))?;
        while v.ticks() < k_end {
            v.step(q).map_err(|_| ModelError::NonFinite)?;
        }
        self.out.clear();
        Ok(())
    }

    fn update(&mut self, _env: &mut Env) -> Result<(), ModelError> {
        if self.out.is_set() {
            return Ok(());
        }
        let v = match &self.vent {
            Some(v) => v.clone(),
            // before initialization ends: a ventilator of the staged settings, or PEEP if they are inconsistent
            None => match Core::new(self.params) {
                Ok(v) => v,
                Err(_) => {
                    let stats = VentStats::default();
                    self.out.set((VentOutput { p_aw: self.params.peep, phase: Phase::Expiration, event: None }, stats));
                    return Ok(());
                }
            },
        };
        let mut c = v;
        let o = c.step(self.flow).map_err(|e| ModelError::Failed(e.to_string()))?;
        self.out.set((o, *c.stats()));
        Ok(())
    }

    fn exit_initialization(&mut self, env: &mut Env) -> Result<(), ModelError> {
        let v = Core::new(self.params).map_err(|e| ModelError::Invalid(e.to_string()))?;
        env.event(format!(
            "ventilator built: mode {}, trigger {}, PEEP {} hPa, ts {} s",
            self.params.mode.name(),
            self.params.trigger.name(),
            units::fmt_edge(units::to_hpa(self.params.peep)),
            self.params.ts
        ));
        self.vent = Some(v);
        self.out.clear();
        Ok(())
    }

    fn check_state(&self) -> Result<(), ModelError> {
        match &self.vent {
            Some(v) if v.params() != &self.params => Err(ModelError::Failed("the ventilator's settings differ from the parameters".into())),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::types::Status;
    use crate::fmi2::Instance;

    type I = Instance<Ventilator>;

    fn vr(name: &str) -> u32 {
        Ventilator::interface().by_name(name).map(|v| v.vr).unwrap()
    }

    #[test]
    fn table_is_sound_and_has_every_key() {
        Ventilator::interface().check().unwrap();
        for k in KEYS {
            let v = Ventilator::interface().by_name(k.name).unwrap();
            assert_eq!((v.min, v.max, v.unit.map(|u| u.symbol)), (k.min, k.max, Some(k.unit.symbol)));
        }
    }

    /// The FMU at a 1 ms communication step computes the core's ventilator
    /// tick for tick (a constructed flow: efforts every 2 s).
    #[test]
    fn fmu_reproduces_the_core_tick_by_tick() {
        let mut i = I::new("vent", false, None).unwrap();
        i.setup_experiment(0.0, None);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
        let mut core = Core::new(VentParams::default()).unwrap();
        let flow = |k: u32| if k % 2000 < 300 { 0.4 * (f64::from(k % 2000) / 300.0 * std::f64::consts::PI).sin() } else { -0.05 };
        let mut p = [0.0];
        let mut e = [0];
        let mut events = 0;
        for k in 0..10_000u32 {
            let q = flow(k);
            assert_eq!(i.set::<f64>(&[vr("flow")], &[q]), Status::Ok);
            assert_eq!(i.get::<f64>(&[vr("p_aw")], &mut p), Status::Ok);
            assert_eq!(i.get::<i32>(&[vr("event")], &mut e), Status::Ok);
            let o = core.step(units::L_PER_S.to_si(q)).unwrap();
            assert_eq!(p[0], units::to_hpa(o.p_aw), "k = {k}");
            assert_eq!(e[0], Event::code(o.event));
            events += i32::from(e[0] != 0);
            assert_eq!(i.do_step(f64::from(k) * 1e-3, 1e-3), Status::Ok);
        }
        assert!(events >= 8, "{events}");
        let mut b = [0];
        i.get::<i32>(&[vr("breaths")], &mut b);
        assert_eq!(b[0] as u64, core.stats().breaths);
    }

    #[test]
    fn bad_settings_are_refused_with_the_key_and_range() {
        let mut i = I::new("vent", false, None).unwrap();
        assert_eq!(i.set::<f64>(&[vr("peep")], &[40.0]), Status::Error);
        let m: Vec<String> = i.take_messages().into_iter().map(|m| m.text).collect();
        assert!(m.iter().any(|t| t.contains("peep = 40 hPa is out of range: allowed 0 … 30 hPa")), "{m:?}");
        let mut i = I::new("vent", false, None).unwrap();
        assert_eq!(i.set::<String>(&[vr("mode")], &["bipap".to_string()]), Status::Error);
        let m: Vec<String> = i.take_messages().into_iter().map(|m| m.text).collect();
        assert!(m.iter().any(|t| t.contains("ventilator.mode = `bipap` is not one of: pcv, psv, vcv")), "{m:?}");
        let mut i = I::new("vent", false, None).unwrap();
        assert_eq!(i.set::<String>(&[vr("trigger")], &["pressure".to_string()]), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Error);
        let m: Vec<String> = i.take_messages().into_iter().map(|m| m.text).collect();
        assert!(m.iter().any(|t| t.contains("needs ventilator.r_exp > 0")), "{m:?}");
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut i = I::new("vent", false, None).unwrap();
        assert_eq!(i.set::<String>(&[vr("mode")], &["pcv".to_string()]), Status::Ok);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
        for k in 0..500 {
            i.set::<f64>(&[vr("flow")], &[0.1]);
            i.do_step(k as f64 * 1e-3, 1e-3);
        }
        let snap = i.snapshot().unwrap();
        let bytes = I::serialize(&snap).unwrap();
        assert_eq!(I::deserialize(&bytes).unwrap(), snap);
        let run = |i: &mut I| {
            let mut p = [0.0];
            for k in 500..1500 {
                i.do_step(k as f64 * 1e-3, 1e-3);
            }
            i.get::<f64>(&[vr("p_aw")], &mut p);
            p[0]
        };
        let a = run(&mut i);
        i.restore(&snap);
        assert_eq!(run(&mut i).to_bits(), a.to_bits());
    }
}
