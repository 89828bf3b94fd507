//! Keys of the patient's part of the variable table (`patient`, `lung.*`,
//! `effort.*`) that have no effect on the run given the values of other
//! keys: the linear `lung.compliance` under the sigmoid law, the second
//! compartment's keys with one compartment, the trapezoid's timing under
//! another effort shape, … ([`unused_keys`]; docs/patients.md §11).
//!
//! A key is listed only when it cannot change anything of the run — the
//! lung, p_mus and its events, the metrics, the checks and the plate
//! placement before the run — judged from the code that reads it
//! ([`super::table::structured`], [`super::effort`], `lung.rs`,
//! `sizing.rs`, `experiment::metrics_setup`). Whoever knows which keys the
//! user gave (the command line, a configuration file, a scenario) refuses
//! those that are listed here; values written by a preset or left at their
//! defaults are not the user's and are never refused.

use crate::params::{ComplianceModel, FlowSource, Params, ShapeKind};
use crate::variables;

/// A key without effect, why, and what to set instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unused {
    /// The key that has no effect.
    pub key: &'static str,
    /// The keys whose values make it so.
    pub causes: &'static [&'static str],
    /// Why, in words (the causes' values are added by [`Unused::message`]).
    pub why: &'static str,
    /// What to set instead.
    pub instead: &'static str,
}

impl Unused {
    /// `KEY has no effect: WHY (CAUSE = VALUE, ORIGIN); INSTEAD`, where
    /// `origin(cause)` says where the cause's value came from ("from
    /// --patient ards_severe", "the default", …).
    pub fn message(&self, p: &Params, origin: &dyn Fn(&str) -> String) -> String {
        format!("{} has no effect: {}", self.key, self.reason(p, origin))
    }
    /// The message without its `KEY has no effect: `.
    pub fn reason(&self, p: &Params, origin: &dyn Fn(&str) -> String) -> String {
        let causes: Vec<String> = self
            .causes
            .iter()
            .map(|c| {
                let value = variables::by_name(c).and_then(|v| crate::config::value_text(v, p)).unwrap_or_default();
                format!("{c} = {value}, {}", origin(c))
            })
            .collect();
        format!("{} ({}); {}", self.why, causes.join("; "), self.instead)
    }
}

/// Every patient key of the table: what a replayed reference leaves unused.
fn patient_keys() -> impl Iterator<Item = &'static str> {
    variables::VARIABLES
        .iter()
        .filter(|v| v.causality == variables::Causality::Parameter)
        .map(|v| v.name)
        .filter(|n| *n == "patient" || n.starts_with("lung.") || n.starts_with("effort."))
}

/// The keys of the patient's part of the table without effect in `p`, in
/// table order of the rules (each key once, with the first reason).
pub fn unused_keys(p: &Params) -> Vec<Unused> {
    let mut out: Vec<Unused> = Vec::new();
    let mut push = |keys: &[&'static str], causes: &'static [&'static str], why: &'static str, instead: &'static str| {
        for &key in keys {
            if !out.iter().any(|u| u.key == key) {
                out.push(Unused { key, causes, why, instead });
            }
        }
    };
    if p.reference.source == FlowSource::Replay {
        let keys: Vec<&'static str> = patient_keys().collect();
        push(
            &keys,
            &["reference.source"],
            "the reference flow is replayed from reference.replay_file, the lung model does not run",
            "set reference.source = \"lung-model\" to simulate the patient",
        );
        return out;
    }
    let x = &p.patient;
    match x.compliance_model {
        ComplianceModel::Sigmoid => push(
            &["lung.compliance"],
            &["lung.compliance_model"],
            "the compliance law of compartment 1 is the sigmoid, lung.compliance is the linear law's",
            "shape the sigmoid with lung.sigmoid_a … lung.sigmoid_d, or set lung.compliance_model = \"linear\" to use lung.compliance",
        ),
        ComplianceModel::Linear => push(
            &["lung.sigmoid_a", "lung.sigmoid_b", "lung.sigmoid_c", "lung.sigmoid_d"],
            &["lung.compliance_model"],
            "the compliance law of compartment 1 is linear (lung.compliance)",
            "set lung.compliance_model = \"sigmoid\" to use the sigmoid, or lung.compliance for the linear law",
        ),
    }
    if !(x.resistance_exp > 0.0) {
        push(
            &["lung.k2_exp"],
            &["lung.resistance_exp"],
            "expiration uses the inspiratory law (lung.resistance, lung.k2) while lung.resistance_exp is 0",
            "set lung.resistance_exp > 0 (the expiratory K1) to give expiration its own law with lung.k2_exp, or lung.k2 for the K2 of both directions",
        );
    }
    if x.compartments < 2 {
        push(
            &["lung.resistance_2", "lung.compliance_2"],
            &["lung.compartments"],
            "there is one compartment",
            "set lung.compartments = 2 (and lung.resistance_1 > 0) for a second compartment",
        );
    }
    if x.shape != ShapeKind::Trapezoid {
        push(
            &["effort.rise", "effort.hold", "effort.release"],
            &["effort.shape"],
            "rise, hold and release time the trapezoid effort only",
            "set effort.shape = \"trapezoid\" to use them",
        );
    }
    match x.shape {
        ShapeKind::Fresnel => push(
            &["effort.amplitude", "effort.t_insp", "effort.t_exp"],
            &["effort.shape"],
            "the fresnel effort takes its amplitude from effort.p01 and its timing from effort.rate (T_i = T/3, T_e = 2T/3)",
            "set effort.p01 and effort.rate, or another effort.shape",
        ),
        ShapeKind::Trapezoid => push(
            &["effort.t_insp", "effort.t_exp"],
            &["effort.shape"],
            "the trapezoid effort is timed by effort.rise, effort.hold and effort.release (fractions of the breath 1/effort.rate)",
            "set effort.rise, effort.hold, effort.release, or another effort.shape",
        ),
        ShapeKind::HalfSine => push(
            &["effort.t_exp"],
            &["effort.shape"],
            "the half-sine effort ends at T_i, it has no expiratory part",
            "set effort.t_insp, or effort.shape = \"paper\" or \"continuous\" for a relaxation over T_e",
        ),
        ShapeKind::Paper | ShapeKind::Continuous => {}
    }
    if x.shape != ShapeKind::Fresnel {
        push(
            &["effort.p01"],
            &["effort.shape"],
            "P0.1 sets the fresnel effort only; this shape's amplitude is effort.amplitude",
            "set effort.shape = \"fresnel\" to use it, or effort.amplitude",
        );
    }
    if !p.effort.enabled {
        push(
            &["effort.amplitude", "effort.p01", "effort.sigh_factor"],
            &["effort.enabled"],
            "the patient makes no inspiratory effort",
            "set effort.enabled = true",
        );
    }
    if !(x.cv_rate > 0.0 || x.cv_amplitude > 0.0) {
        push(
            &["effort.seed"],
            &["effort.cv_rate", "effort.cv_amplitude"],
            "there is no breath-to-breath variability to draw",
            "set effort.cv_rate or effort.cv_amplitude > 0",
        );
    }
    if x.sigh_every == 0 {
        push(&["effort.sigh_factor"], &["effort.sigh_every"], "there are no sighs", "set effort.sigh_every > 0");
    }
    if x.cough_every == 0 {
        push(&["effort.cough_amplitude", "effort.cough_duration"], &["effort.cough_every"], "there are no coughs", "set effort.cough_every > 0");
    }
    if x.apnea_every == 0 {
        push(&["effort.apnea_duration"], &["effort.apnea_every"], "there are no apneas", "set effort.apnea_every > 0");
    }
    out
}

/// The keys without effect in every one of `states` (the run's parameters,
/// then after each scenario event: a key a later event puts to use is not
/// listed), with the reason of the first state.
pub fn unused_throughout(states: &[Params]) -> Vec<Unused> {
    let Some((first, rest)) = states.split_first() else { return Vec::new() };
    let later: Vec<Vec<Unused>> = rest.iter().map(unused_keys).collect();
    unused_keys(first).into_iter().filter(|u| later.iter().all(|l| l.iter().any(|v| v.key == u.key))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patient::table::apply_preset;

    fn keys(p: &Params) -> Vec<&'static str> {
        unused_keys(p).into_iter().map(|u| u.key).collect()
    }

    /// The documented rules, one by one, on the defaults (the paper's lung:
    /// linear, one compartment, the paper's effort, nothing else).
    #[test]
    fn the_defaults_leave_the_documented_keys_unused() {
        let k = keys(&Params::default());
        for key in [
            "lung.sigmoid_a",
            "lung.sigmoid_d",
            "lung.k2_exp",
            "lung.resistance_2",
            "lung.compliance_2",
            "effort.rise",
            "effort.hold",
            "effort.release",
            "effort.p01",
            "effort.seed",
            "effort.sigh_factor",
            "effort.cough_amplitude",
            "effort.cough_duration",
            "effort.apnea_duration",
        ] {
            assert!(k.contains(&key), "{key}: {k:?}");
        }
        for key in ["lung.compliance", "lung.resistance", "lung.k2", "lung.resistance_exp", "lung.tube", "lung.resistance_1", "effort.amplitude", "effort.t_insp", "effort.t_exp", "effort.rate", "patient"] {
            assert!(!k.contains(&key), "{key} is used: {k:?}");
        }
    }

    #[test]
    fn each_condition_turns_its_keys_on_and_off() {
        let mut p = Params::default();
        apply_preset(&mut p, "ards_severe").unwrap();
        let k = keys(&p);
        assert!(k.contains(&"lung.compliance") && !k.contains(&"lung.sigmoid_a"), "{k:?}");
        let u = unused_keys(&p).into_iter().find(|u| u.key == "lung.compliance").unwrap();
        let m = u.message(&p, &|_| "from --patient ards_severe".into());
        assert!(m.starts_with("lung.compliance has no effect: the compliance law of compartment 1 is the sigmoid"), "{m}");
        assert!(m.contains("(lung.compliance_model = \"sigmoid\", from --patient ards_severe)") && m.contains("lung.sigmoid_a"), "{m}");

        apply_preset(&mut p, "copd").unwrap();
        assert!(!keys(&p).contains(&"lung.k2_exp"));
        apply_preset(&mut p, "two_compartment").unwrap();
        let k = keys(&p);
        assert!(!k.contains(&"lung.resistance_2") && !k.contains(&"lung.compliance_2"), "{k:?}");

        let mut p = Params::default();
        p.patient.shape = ShapeKind::Trapezoid;
        let k = keys(&p);
        assert!(!k.contains(&"effort.rise") && k.contains(&"effort.t_insp") && k.contains(&"effort.t_exp") && !k.contains(&"effort.amplitude"), "{k:?}");
        p.patient.shape = ShapeKind::Fresnel;
        let k = keys(&p);
        assert!(!k.contains(&"effort.p01") && k.contains(&"effort.amplitude") && k.contains(&"effort.t_insp") && k.contains(&"effort.rise"), "{k:?}");
        p.patient.shape = ShapeKind::HalfSine;
        let k = keys(&p);
        assert!(!k.contains(&"effort.t_insp") && k.contains(&"effort.t_exp"), "{k:?}");
        p.patient.shape = ShapeKind::Continuous;
        p.patient.cv_amplitude = 0.1;
        p.patient.sigh_every = 3;
        p.patient.cough_every = 4;
        p.patient.apnea_every = 5;
        let k = keys(&p);
        for key in ["effort.seed", "effort.sigh_factor", "effort.cough_amplitude", "effort.cough_duration", "effort.apnea_duration", "effort.t_exp"] {
            assert!(!k.contains(&key), "{key}: {k:?}");
        }
        p.effort.enabled = false;
        let k = keys(&p);
        assert!(k.contains(&"effort.amplitude") && k.contains(&"effort.sigh_factor") && !k.contains(&"effort.rate") && !k.contains(&"effort.t_insp"), "{k:?}");

        let mut p = Params::default();
        p.reference.source = FlowSource::Replay;
        let k = keys(&p);
        assert!(k.contains(&"patient") && k.contains(&"lung.compliance") && k.contains(&"effort.rate") && k.contains(&"lung.tube"), "{k:?}");
        assert!(!k.iter().any(|k| k.starts_with("rig.") || k.starts_with("reference.")), "{k:?}");
    }

    /// A key a later state puts to use is not unused throughout.
    #[test]
    fn a_later_state_that_uses_the_key_clears_it() {
        let p = Params::default();
        let mut q = p.clone();
        q.patient.sigh_every = 4;
        let all = unused_throughout(&[p.clone(), q.clone()]);
        assert!(!all.iter().any(|u| u.key == "effort.sigh_factor"));
        assert!(all.iter().any(|u| u.key == "effort.cough_amplitude"));
        assert!(unused_throughout(&[q, p]).iter().all(|u| u.key != "effort.sigh_factor"));
        assert!(unused_throughout(&[]).is_empty());
    }
}
