//! `modelDescription.xml`, generated from the core's variable table.
//!
//! Nothing here is written by hand but the FMU-level facts (capability
//! flags, log categories, the list of outputs with direct feed-through from
//! `p_aw`, checked against the closed loop by a test). Variables, units,
//! ranges and start values come from [`testlung::variables::VARIABLES`],
//! [`testlung::units`] and `Params::default()`.
//!
//! The GUID is derived from the interface itself: a 128-bit FNV-1a hash of
//! the document rendered with a placeholder GUID. Any change of a name,
//! value reference, type, unit, range, start value or flag gives a new GUID,
//! and `fmi2Instantiate` refuses a GUID other than its own.

use std::sync::OnceLock;

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use testlung::params::Params;
use testlung::units::Unit;
use testlung::variables::{Access, Causality, VarType, Variability, Variable};

use crate::instance::{fmu_variables, LOG_CATEGORIES};

/// Model identifier (name of the shared library and of the model).
pub const MODEL_IDENTIFIER: &str = "TestLung";

/// Outputs that depend on the input `p_aw` at the same instant (direct
/// feed-through). The measured flow, height and volume do not: they are the
/// rig's state. The reference flow does (the lung model is driven by the
/// measured airway pressure), and through it the duty; the measured
/// pressures are `p_aw` plus noise.
pub const DIRECT_FEEDTHROUGH: &[&str] = &["flow_ref", "u", "u_demand", "saturated", "p_aw_meas", "p_bel"];

const PLACEHOLDER_GUID: &str = "{00000000-0000-0000-0000-000000000000}";

/// The GUID of this build's interface.
pub fn guid() -> &'static str {
    static G: OnceLock<String> = OnceLock::new();
    G.get_or_init(|| {
        let doc = render(PLACEHOLDER_GUID).unwrap_or_default();
        let a = fnv1a64_seeded(doc.as_bytes(), 0xcbf2_9ce4_8422_2325);
        let b = fnv1a64_seeded(doc.as_bytes(), 0x6c62_272e_07bb_0142);
        format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        )
    })
}

/// The first 64 bits of the GUID (marks serialized FMU states).
pub fn guid_hash() -> u64 {
    let g: String = guid().chars().filter(|c| c.is_ascii_hexdigit()).take(16).collect();
    u64::from_str_radix(&g, 16).unwrap_or(0)
}

/// The complete modelDescription.xml.
pub fn model_description() -> String {
    render(guid()).unwrap_or_else(|e| format!("<!-- modelDescription generation failed: {e} -->"))
}

fn fnv1a64_seeded(bytes: &[u8], seed: u64) -> u64 {
    let mut h = seed;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A double as xs:double, round-trip exact and short.
pub fn fmt_real(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-4..1e7).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn fmi_causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn fmi_variability(v: &Variable) -> &'static str {
    match v.variability {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
        Variability::Discrete => "discrete",
    }
}

/// The units the FMU's variables use, in `units::ALL` order.
pub fn used_units() -> Vec<Unit> {
    testlung::units::ALL
        .iter()
        .copied()
        .filter(|u| fmu_variables().any(|v| v.unit.map(|x| x.symbol) == Some(u.symbol)))
        .collect()
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn empty(w: &mut Writer<Vec<u8>>, name: &str, attrs: &[(&str, String)]) -> Res<()> {
    let mut e = BytesStart::new(name);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Empty(e))?;
    Ok(())
}

fn start(w: &mut Writer<Vec<u8>>, name: &str, attrs: &[(&str, String)]) -> Res<()> {
    let mut e = BytesStart::new(name);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Start(e))?;
    Ok(())
}

fn end(w: &mut Writer<Vec<u8>>, name: &str) -> Res<()> {
    w.write_event(Event::End(BytesEnd::new(name)))?;
    Ok(())
}

fn render(guid: &str) -> Res<String> {
    let p = Params::default();
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    start(
        &mut w,
        "fmiModelDescription",
        &[
            ("fmiVersion", "2.0".into()),
            ("modelName", MODEL_IDENTIFIER.into()),
            ("guid", guid.into()),
            (
                "description",
                "Mechatronic test lung with spontaneous breathing (bellow + voice coil actuator, H-infinity loop-shaping flow control, Lohse et al.): airway pressure in, test-lung flow out"
                    .into(),
            ),
            ("version", env!("CARGO_PKG_VERSION").into()),
            ("generationTool", concat!("testlung-fmu ", env!("CARGO_PKG_VERSION")).into()),
            ("variableNamingConvention", "structured".into()),
            ("numberOfEventIndicators", "0".into()),
        ],
    )?;
    empty(
        &mut w,
        "CoSimulation",
        &[
            ("modelIdentifier", MODEL_IDENTIFIER.into()),
            ("needsExecutionTool", "false".into()),
            ("canHandleVariableCommunicationStepSize", "true".into()),
            ("canInterpolateInputs", "false".into()),
            ("maxOutputDerivativeOrder", "0".into()),
            ("canRunAsynchronuously", "false".into()),
            ("canBeInstantiatedOnlyOncePerProcess", "false".into()),
            ("canNotUseMemoryManagementFunctions", "true".into()),
            ("canGetAndSetFMUstate", "true".into()),
            ("canSerializeFMUstate", "true".into()),
            ("providesDirectionalDerivative", "false".into()),
        ],
    )?;

    start(&mut w, "UnitDefinitions", &[])?;
    for u in used_units() {
        start(&mut w, "Unit", &[("name", u.symbol.into())])?;
        let mut a: Vec<(&str, String)> = Vec::new();
        let b = u.base;
        for (k, e) in [("kg", b.kg), ("m", b.m), ("s", b.s), ("A", b.a), ("rad", b.rad)] {
            if e != 0 {
                a.push((k, e.to_string()));
            }
        }
        if u.factor != 1.0 {
            a.push(("factor", fmt_real(u.factor)));
        }
        empty(&mut w, "BaseUnit", &a)?;
        end(&mut w, "Unit")?;
    }
    end(&mut w, "UnitDefinitions")?;

    start(&mut w, "LogCategories", &[])?;
    for (name, desc) in LOG_CATEGORIES {
        empty(&mut w, "Category", &[("name", (*name).into()), ("description", (*desc).into())])?;
    }
    end(&mut w, "LogCategories")?;

    empty(
        &mut w,
        "DefaultExperiment",
        &[("startTime", "0".into()), ("stopTime", fmt_real(p.sim.duration)), ("stepSize", fmt_real(p.sim.ts))],
    )?;

    start(&mut w, "ModelVariables", &[])?;
    let vars: Vec<&Variable> = fmu_variables().collect();
    for v in &vars {
        let mut a: Vec<(&str, String)> = vec![
            ("name", v.name.into()),
            ("valueReference", v.vr.to_string()),
            ("description", v.description.into()),
            ("causality", fmi_causality(v).into()),
            ("variability", fmi_variability(v).into()),
        ];
        if v.causality == Causality::Output {
            a.push(("initial", "calculated".into()));
        }
        start(&mut w, "ScalarVariable", &a)?;
        let mut t: Vec<(&str, String)> = Vec::new();
        let ty = match v.var_type() {
            VarType::Real => {
                if let Some(u) = v.unit {
                    t.push(("unit", u.symbol.into()));
                }
                if v.min.is_finite() {
                    t.push(("min", fmt_real(v.min)));
                }
                if v.max.is_finite() {
                    t.push(("max", fmt_real(v.max)));
                }
                if let Some(s) = v.start_real(&p) {
                    t.push(("start", fmt_real(s)));
                }
                "Real"
            }
            VarType::Integer => {
                t.push(("min", (v.min as i64).to_string()));
                t.push(("max", (v.max as i64).to_string()));
                if let Access::Integer { get, .. } = v.access {
                    t.push(("start", get(&p).to_string()));
                }
                "Integer"
            }
            VarType::Boolean => {
                if let Access::Boolean { get, .. } = v.access {
                    t.push(("start", if get(&p) { "true".into() } else { "false".into() }));
                }
                "Boolean"
            }
            VarType::String => {
                if let Access::String { get, .. } = v.access {
                    t.push(("start", get(&p)));
                }
                "String"
            }
        };
        empty(&mut w, ty, &t)?;
        end(&mut w, "ScalarVariable")?;
    }
    end(&mut w, "ModelVariables")?;

    // ModelStructure: indices are 1-based positions in ModelVariables.
    let index = |name: &str| vars.iter().position(|v| v.name == name).map(|i| i + 1);
    let inputs: Vec<usize> = vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Input).map(|(i, _)| i + 1).collect();
    let params: Vec<usize> =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Parameter).map(|(i, _)| i + 1).collect();
    let join = |xs: &[usize]| xs.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ");
    let kinds = |n: usize, k: &str| vec![k; n].join(" ");
    start(&mut w, "ModelStructure", &[])?;
    start(&mut w, "Outputs", &[])?;
    for v in vars.iter().filter(|v| v.causality == Causality::Output) {
        let i = index(v.name).unwrap_or(0);
        if DIRECT_FEEDTHROUGH.contains(&v.name) {
            empty(
                &mut w,
                "Unknown",
                &[("index", i.to_string()), ("dependencies", join(&inputs)), ("dependenciesKind", kinds(inputs.len(), "dependent"))],
            )?;
        } else {
            empty(&mut w, "Unknown", &[("index", i.to_string()), ("dependencies", String::new())])?;
        }
    }
    end(&mut w, "Outputs")?;
    // At initialization every output may depend on every parameter; only the
    // feed-through outputs depend on the input.
    start(&mut w, "InitialUnknowns", &[])?;
    for v in vars.iter().filter(|v| v.causality == Causality::Output) {
        let i = index(v.name).unwrap_or(0);
        let mut deps = params.clone();
        if DIRECT_FEEDTHROUGH.contains(&v.name) {
            deps.extend(&inputs);
        }
        deps.sort_unstable();
        empty(
            &mut w,
            "Unknown",
            &[("index", i.to_string()), ("dependencies", join(&deps)), ("dependenciesKind", kinds(deps.len(), "dependent"))],
        )?;
    }
    end(&mut w, "InitialUnknowns")?;
    end(&mut w, "ModelStructure")?;
    end(&mut w, "fmiModelDescription")?;
    let mut s = String::from_utf8(w.into_inner())?;
    s.push('\n');
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use testlung::closed_loop::ClosedLoop;

    #[test]
    fn guid_is_stable_and_well_formed() {
        let g = guid();
        assert_eq!(g.len(), 38, "{g}");
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert_eq!(g, guid());
        assert_ne!(guid_hash(), 0);
        assert!(model_description().contains(g));
    }

    #[test]
    fn real_formatting_round_trips() {
        for x in [1.5e-7, 0.001, 300.0, 1e5, 16.6, -100.0, 1.0 / 3.0, 2147483647.0] {
            assert_eq!(fmt_real(x).parse::<f64>().unwrap(), x);
        }
    }

    /// The declared feed-through is what the closed loop does: perturbing
    /// p_aw changes exactly the outputs listed (default parameters).
    #[test]
    fn declared_feedthrough_is_honest() {
        let lp = ClosedLoop::from_params(&Params::default()).expect("default loop");
        let (a, b) = (lp.evaluate(500.0), lp.evaluate(1500.0));
        for v in fmu_variables().filter(|v| v.causality == Causality::Output) {
            let changed = match v.access {
                Access::Output { get, .. } => get(&a) != get(&b),
                Access::OutputBool { get, .. } => get(&a) != get(&b),
                _ => false,
            };
            if !DIRECT_FEEDTHROUGH.contains(&v.name) {
                assert!(!changed, "{} depends on p_aw but is declared without feed-through", v.name);
            } else if v.name != "saturated" {
                assert!(changed, "{} is declared with feed-through but does not change with p_aw", v.name);
            }
        }
    }
}
