//! `modelDescription.xml` and the GUID of a [`Model`], generated from its
//! variable table.
//!
//! Nothing here is model-specific: the capability flags are the layer's
//! (synchronous Co-Simulation, FMU states, no directional derivatives), the
//! log categories are [`LOG_CATEGORIES`], and variables, units, ranges,
//! start values (read from a freshly instantiated model) and the output
//! dependencies come from the model's table and [`ModelInfo`].
//!
//! The GUID is derived from the interface itself: a 128-bit FNV-1a hash of
//! the document rendered with a placeholder GUID. Any change of a name,
//! value reference, type, unit, range, start value or flag gives a new GUID,
//! and `fmi2Instantiate` refuses a GUID other than its own.
//!
//! `generationDateAndTime` is not part of this document (nor of the GUID):
//! the checked-in `modelDescription/<Model>.xml` must stay current across
//! commits, and the binary must compute its own GUID without knowing when
//! it is packed. The packed FMU's copy gets the attribute at pack time
//! ([`with_generation_date`], from the commit: `crate::pack`), after
//! `generationTool`; the GUID stays the one of the undated document, so the
//! packed description and the binary agree.

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use testlung::units::Unit;

use super::log::{LOG_CATEGORIES, LOG_DESCRIPTIONS};
use super::model::{Access, Causality, Model, ModelInfo, VarType, Variability, Variable};

/// Display units declared on the units a model uses (FMI 2.0 `DisplayUnit`:
/// value in the display unit = factor · value in the unit): clinical
/// alternatives a tool user may switch to. Factors follow from the units'
/// SI factors ([`testlung::units`]; cmH2O is the ventilation edge's).
pub const DISPLAY_UNITS: &[(&str, Unit)] = &[
    ("hPa", testlung::ventilation::edge::CMH2O),
    ("L/s", testlung::units::L_PER_MIN),
    ("L", testlung::units::ML),
];

/// `author` of every modelDescription.xml (the workspace's `authors`).
pub const AUTHOR: &str = env!("CARGO_PKG_AUTHORS");
/// `copyright`/`license` of every modelDescription.xml (the workspace's `license`).
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");

const PLACEHOLDER_GUID: &str = "{00000000-0000-0000-0000-000000000000}";

/// The GUID of this build's interface of `M`.
pub fn guid<M: Model>() -> &'static str {
    M::interface().guid.get_or_init(|| {
        let doc = render::<M>(PLACEHOLDER_GUID).unwrap_or_default();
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
pub fn guid_hash<M: Model>() -> u64 {
    let g: String = guid::<M>().chars().filter(|c| c.is_ascii_hexdigit()).take(16).collect();
    u64::from_str_radix(&g, 16).unwrap_or(0)
}

/// `doc` (a document of [`model_description`]) with
/// `generationDateAndTime="date"` after its `generationTool` attribute;
/// `date` must be an xs:dateTime in UTC, `YYYY-MM-DDTHH:MM:SSZ`. None if
/// `doc` has no generationTool attribute or `date` is malformed.
pub fn with_generation_date(doc: &str, date: &str) -> Option<String> {
    let b = date.as_bytes();
    let digits = |r: std::ops::Range<usize>| r.clone().all(|i| b.get(i).is_some_and(u8::is_ascii_digit));
    let shape = b.len() == 20
        && digits(0..4)
        && b[4] == b'-'
        && digits(5..7)
        && b[7] == b'-'
        && digits(8..10)
        && b[10] == b'T'
        && digits(11..13)
        && b[13] == b':'
        && digits(14..16)
        && b[16] == b':'
        && digits(17..19)
        && b[19] == b'Z';
    if !shape || doc.contains("generationDateAndTime=") {
        return None;
    }
    let at = doc.find(" generationTool=\"")?;
    let end = at + 1 + doc[at + 1..].find('"')? + 1;
    let end = end + doc[end..].find('"')? + 1;
    Some(format!("{} generationDateAndTime=\"{date}\"{}", &doc[..end], &doc[end..]))
}

/// The complete modelDescription.xml of `M`.
pub fn model_description<M: Model>() -> String {
    render::<M>(guid::<M>()).unwrap_or_else(|e| format!("<!-- modelDescription generation failed: {e} -->"))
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

pub fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

pub fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
        Variability::Discrete => "discrete",
    }
}

/// The units the model's variables use: those of `testlung::units::ALL` in
/// its order, then any other in order of first use.
pub fn used_units<M: Model>() -> Vec<Unit> {
    let vars = M::interface().variables();
    let uses = |u: &Unit| vars.iter().any(|v| v.unit.map(|x| x.symbol) == Some(u.symbol));
    let mut out: Vec<Unit> = testlung::units::ALL.iter().copied().filter(uses).collect();
    for v in vars {
        if let Some(u) = v.unit {
            if !out.iter().any(|x| x.symbol == u.symbol) {
                out.push(u);
            }
        }
    }
    out
}

/// The description of log category `i` of [`LOG_CATEGORIES`] for this model.
pub fn log_description(info: &ModelInfo, i: usize) -> &'static str {
    if LOG_CATEGORIES[i] == "logEvents" {
        info.log_events
    } else {
        LOG_DESCRIPTIONS[i]
    }
}

/// The start value of a parameter or input as modelDescription.xml writes
/// it (read from a freshly instantiated model); None for outputs.
pub fn start_value<M: Model>(m: &M, v: &Variable<M>) -> Option<String> {
    if v.causality == Causality::Output {
        return None;
    }
    match v.access {
        Access::Real { get, .. } => get(m, v.key).ok().map(fmt_real),
        Access::Integer { get, .. } => get(m, v.key).ok().map(|x| x.to_string()),
        Access::Boolean { get, .. } => get(m, v.key).ok().map(|b| if b { "true".into() } else { "false".into() }),
        Access::String { get, .. } => get(m, v.key).ok(),
    }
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

fn render<M: Model>(guid: &str) -> Res<String> {
    let info = M::info();
    let fresh = M::instantiate(None)?;
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    start(
        &mut w,
        "fmiModelDescription",
        &[
            ("fmiVersion", "2.0".into()),
            ("modelName", M::IDENTIFIER.into()),
            ("guid", guid.into()),
            ("description", info.description.into()),
            ("author", AUTHOR.into()),
            ("version", env!("CARGO_PKG_VERSION").into()),
            ("license", LICENSE.into()),
            ("generationTool", concat!("testlung-fmu ", env!("CARGO_PKG_VERSION"), " (fmu/src/fmi2/description.rs)").into()),
            ("variableNamingConvention", "structured".into()),
            ("numberOfEventIndicators", "0".into()),
        ],
    )?;
    empty(
        &mut w,
        "CoSimulation",
        &[
            ("modelIdentifier", M::IDENTIFIER.into()),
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

    let units = used_units::<M>();
    if !units.is_empty() {
        start(&mut w, "UnitDefinitions", &[])?;
        for u in units {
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
            for (_, d) in DISPLAY_UNITS.iter().filter(|(sym, _)| *sym == u.symbol) {
                empty(&mut w, "DisplayUnit", &[("name", d.symbol.into()), ("factor", testlung::units::fmt_edge(u.factor / d.factor))])?;
            }
            end(&mut w, "Unit")?;
        }
        end(&mut w, "UnitDefinitions")?;
    }

    start(&mut w, "LogCategories", &[])?;
    for (i, name) in LOG_CATEGORIES.iter().enumerate() {
        empty(&mut w, "Category", &[("name", (*name).into()), ("description", log_description(&info, i).into())])?;
    }
    end(&mut w, "LogCategories")?;

    let de = info.default_experiment;
    empty(
        &mut w,
        "DefaultExperiment",
        &[("startTime", fmt_real(de.start)), ("stopTime", fmt_real(de.stop)), ("stepSize", fmt_real(de.step))],
    )?;

    start(&mut w, "ModelVariables", &[])?;
    let vars = M::interface().variables();
    for v in vars {
        let mut a: Vec<(&str, String)> = vec![
            ("name", v.name.into()),
            ("valueReference", v.vr.to_string()),
            ("description", v.description.into()),
            ("causality", causality_name(v.causality).into()),
            ("variability", variability_name(v.variability).into()),
        ];
        if v.causality == Causality::Output {
            a.push(("initial", "calculated".into()));
        }
        start(&mut w, "ScalarVariable", &a)?;
        let mut t: Vec<(&str, String)> = Vec::new();
        let start_value = start_value(&fresh, v);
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
                "Real"
            }
            VarType::Integer => {
                t.push(("min", (v.min as i64).to_string()));
                t.push(("max", (v.max as i64).to_string()));
                "Integer"
            }
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        };
        if let Some(s) = start_value {
            t.push(("start", s));
        }
        empty(&mut w, ty, &t)?;
        end(&mut w, "ScalarVariable")?;
    }
    end(&mut w, "ModelVariables")?;

    // ModelStructure: indices are 1-based positions in ModelVariables.
    // the inputs the feed-through outputs depend on (a delayed input acts from the next step)
    let inputs: Vec<usize> =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Input && !v.delayed).map(|(i, _)| i + 1).collect();
    let params: Vec<usize> =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Parameter).map(|(i, _)| i + 1).collect();
    let join = |xs: &[usize]| xs.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ");
    let kinds = |n: usize, k: &str| vec![k; n].join(" ");
    let outputs: Vec<(usize, &Variable<M>)> =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(i, v)| (i + 1, v)).collect();
    start(&mut w, "ModelStructure", &[])?;
    start(&mut w, "Outputs", &[])?;
    for (i, v) in &outputs {
        if v.feedthrough {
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
    // feed-through outputs depend on the inputs.
    start(&mut w, "InitialUnknowns", &[])?;
    for (i, v) in &outputs {
        let mut deps = params.clone();
        if v.feedthrough {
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

    #[test]
    fn real_formatting_round_trips() {
        for x in [1.5e-7, 0.001, 300.0, 1e5, 16.6, -100.0, 1.0 / 3.0, 2147483647.0] {
            assert_eq!(fmt_real(x).parse::<f64>().unwrap(), x);
        }
    }
}
