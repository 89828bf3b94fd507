//! Issue 15: a fuzz over configuration values at and beyond every range
//! edge, through the core's configuration path (in-process; the binary's
//! exit codes for the same refusals are checked by a handful of child
//! processes in runtime/tests/bad_input.rs). Every value either is refused
//! with an error that names its key, or is accepted and then a 1 s run
//! either completes or is refused before it starts — never a panic, and
//! never a completed run with non-finite samples reported as a success.

use proptest::prelude::*;
use testlung::config::set_value;
use testlung::params::Params;
use testlung::variables::{Access, Scope, Variable, VARIABLES};

/// The configurable numeric entries (Real and Integer, not FMU-only).
fn numeric() -> Vec<&'static Variable> {
    VARIABLES
        .iter()
        .filter(|v| v.scope != Scope::FmuOnly && matches!(v.access, Access::Real { .. } | Access::Integer { .. }))
        .collect()
}

/// Set `key = value` on the defaults and, when accepted, run 1 s.
/// Returns a description of what happened (for the failure message).
fn probe(v: &Variable, value: toml::Value) -> Result<String, String> {
    let mut p = Params::default();
    p.sim.duration = 1.0;
    let shown = value.to_string();
    let outcome = std::panic::catch_unwind(move || {
        let mut p = p;
        match set_value(&mut p, v.name, &value) {
            Err(e) => {
                let msg = e.to_string();
                if !msg.contains(v.name) {
                    return Err(format!("{} = {shown}: refusal does not name the key: {msg}", v.name));
                }
                Ok(format!("refused: {msg}"))
            }
            Ok(()) => {
                if v.name == "sim.duration" {
                    // a 1 s run is the point; the duration itself is checked by the binary (memory, zero length)
                    p.sim.duration = p.sim.duration.clamp(0.0, 1.0);
                }
                match testlung::experiment::run(&p, &mut |_, _| {}) {
                    Err(e) => {
                        let msg = e.to_string();
                        if msg.trim().is_empty() {
                            return Err(format!("{} = {shown}: empty refusal", v.name));
                        }
                        Ok(format!("refused before the run: {msg}"))
                    }
                    Ok(r) => {
                        let bad = r.trace.iter().any(|s| !(s.h.is_finite() && s.u.is_finite() && s.flow_ref.is_finite()));
                        if bad {
                            return Err(format!("{} = {shown}: ran to non-finite samples", v.name));
                        }
                        Ok(format!("ran {} steps", r.trace.len()))
                    }
                }
            }
        }
    });
    outcome.unwrap_or_else(|_| Err(format!("{}: panicked", v.name)))
}

fn as_value(v: &Variable, x: f64) -> toml::Value {
    match v.access {
        Access::Integer { .. } if x.is_finite() && x.abs() < 9e18 => toml::Value::Integer(x.round() as i64),
        Access::Integer { .. } => toml::Value::Float(x),
        _ => toml::Value::Float(x),
    }
}

#[test]
fn every_range_edge_runs_or_is_refused_with_the_key() {
    let mut failures = Vec::new();
    for v in numeric() {
        let span = if (v.max - v.min).is_finite() { v.max - v.min } else { 1.0 };
        let mut xs = vec![v.min, v.max, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300];
        if v.min.is_finite() {
            xs.extend([v.min - 1e-9 * span.max(1.0), v.min - span, v.min + 0.5 * span]);
        }
        if v.max.is_finite() {
            xs.extend([v.max + 1e-9 * span.max(1.0), v.max + span, v.max * 10.0]);
        }
        for x in xs {
            if let Err(e) = probe(v, as_value(v, x)) {
                failures.push(e);
            }
        }
        // wrong types are refused with the key too
        for bad in [toml::Value::String("lots".into()), toml::Value::Boolean(true)] {
            if let Err(e) = probe(v, bad) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]
    /// Random values around each range (a span beyond each edge).
    #[test]
    fn random_values_around_the_ranges(i in 0usize..1000, u in -1.0f64..2.0) {
        let vars = numeric();
        let v = vars[i % vars.len()];
        let (lo, hi) = if (v.max - v.min).is_finite() { (v.min, v.max) } else { (-1e3, 1e3) };
        let x = lo + u * (hi - lo);
        if let Err(e) = probe(v, as_value(v, x)) {
            prop_assert!(false, "{}", e);
        }
    }
}
