//! The `.fmu` archive: `modelDescription.xml`, `binaries/linux64/TestLung.so`,
//! `documentation/index.html` (generated from the variable table) and
//! `resources/`. Zipped with the `zip` crate.

use std::io::Write;
use std::path::Path;

use testlung::params::Params;
use testlung::variables::{Access, Causality, VarType};

use crate::instance::{fmu_variables, LOG_CATEGORIES};
use crate::model_description::{self, fmt_real, used_units, DIRECT_FEEDTHROUGH, MODEL_IDENTIFIER};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The documentation page, generated from the same table as the model description.
pub fn documentation_html() -> String {
    let p = Params::default();
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>TestLung FMU</title>\n";
    h += "<style>body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top}code,pre{background:#f4f4f4}</style></head><body>\n";
    h += "<h1>TestLung — FMI 2.0 Co-Simulation FMU of a mechatronic test lung</h1>\n";
    h += &format!("<p>Version {}, GUID <code>{}</code>.</p>\n", env!("CARGO_PKG_VERSION"), model_description::guid());
    h += "<p>A simulated patient for ventilator models: the airway pressure <code>p_aw</code> (hPa) from the ventilator \
goes in; the flow, volume and plate height of a mechatronic test lung (bellow moved by a voice coil actuator, \
flow-controlled by an H∞ loop-shaping controller to follow a one-compartment lung model with spontaneous breathing, \
after Lohse et al.) come out. The virtual rig includes gravity, Coulomb friction, end stops, PWM saturation, \
an actuator delay and seeded sensor noise.</p>\n";
    h += "<h2>Conventions</h2><ul>\n\
<li>Units at the interface are clinical: hPa, L/s, L, mm, % of PWM duty; every unit is declared in \
<code>UnitDefinitions</code> with its SI factor, so unit-aware tools convert automatically.</li>\n\
<li>Positive flow is <em>into</em> the test lung (inspiration). The plate height <code>h</code> is measured from the lower end stop; \
volume = A·h grows with h; a positive duty <code>u</code> and a positive pressure push h up.</li>\n\
<li><b>Time.</b> The controller samples on its own grid t<sub>k</sub> = t<sub>start</sub> + k·Ts (<code>sim.ts</code>, default 1 ms) \
whatever the communication step; any positive step is accepted. The FMU's time is exactly the master's \
(t + h at the end of each <code>fmi2DoStep</code>); the number of control steps done is recomputed from that absolute time, \
so nothing drifts. With g(τ) the grid index nearest to τ, <code>fmi2DoStep(t, h)</code> executes the ticks g(t) ≤ k &lt; g(t+h), \
each with the input set for that communication interval (so each tick samples <code>p_aw</code> within ±Ts/2 of its start). \
Between ticks the outputs are sample-and-hold: at a communication point τ they are those of tick g(τ), the grid point nearest to τ. \
Rounding to the nearest tick makes the FMU immune to a master's accumulated rounding of its time.</li>\n\
<li><b>Input.</b> With a communication step equal to Ts the outputs equal <code>testlung simulate</code> bit for bit.</li>\n";
    h += &format!(
        "<li><b>Feed-through.</b> Outputs with direct feed-through from <code>p_aw</code>: {}. The measured flow, height and volume \
have none (they are the rig's state), so coupling with a ventilator forms no algebraic loop.</li>\n",
        DIRECT_FEEDTHROUGH.iter().map(|n| format!("<code>{n}</code>")).collect::<Vec<_>>().join(", ")
    );
    h += "<li><b>Parameters.</b> <em>Fixed</em> parameters (design model, rig, controller, reference, Ts) are set before \
<code>fmi2ExitInitializationMode</code>, where the closed loop is rebuilt and the H∞ controller re-synthesized. \
<em>Tunable</em> parameters (lung mechanics and effort) may change during the run; the next control step uses them. \
Setting a fixed parameter after initialization returns fmi2Error with a message naming it. \
<code>reference.replay_file</code> may be absolute or relative to the FMU's <code>resources/</code>.</li>\n\
<li>FMU states can be stored, restored and serialized (e.g. for rollback); a serialized state is checked \
(marker, interface GUID, length, checksum) before it is used.</li>\n</ul>\n";
    h += "<h2>Example (fmpy)</h2><pre>\nfrom fmpy import simulate_fmu\n\
res = simulate_fmu('TestLung.fmu', stop_time=30, output_interval=1e-3,\n\
                   start_values={'lung.compliance': 0.02, 'p_aw': 5})\n\
import matplotlib.pyplot as plt\n\
plt.plot(res['time'], res['flow']); plt.show()\n</pre>\n";
    h += "<h2>Variables</h2>\n<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th>\
<th>unit</th><th>min</th><th>max</th><th>start</th><th>description</th></tr>\n";
    for v in fmu_variables() {
        let start = match v.access {
            Access::Real { .. } | Access::Input { .. } => v.start_real(&p).map(fmt_real).unwrap_or_default(),
            Access::Integer { get, .. } => get(&p).to_string(),
            Access::Boolean { get, .. } => get(&p).to_string(),
            Access::String { get, .. } => format!("\"{}\"", get(&p)),
            _ => String::new(),
        };
        let range = |x: f64| if x.is_finite() && !matches!(v.var_type(), VarType::Boolean | VarType::String) { fmt_real(x) } else { String::new() };
        let caus = match v.causality {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        };
        h += &format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(v.name),
            v.vr,
            caus,
            v.variability,
            v.var_type(),
            esc(v.unit_symbol()),
            range(v.min),
            range(v.max),
            esc(&start),
            esc(v.description)
        );
    }
    h += "</table>\n<h2>Units</h2>\n<table><tr><th>unit</th><th>SI factor</th><th>SI base exponents (kg, m, s, A)</th></tr>\n";
    for u in used_units() {
        h += &format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}, {}, {}, {}</td></tr>\n",
            esc(u.symbol),
            fmt_real(u.factor),
            u.base.kg,
            u.base.m,
            u.base.s,
            u.base.a
        );
    }
    h += "</table>\n<h2>Log categories</h2><ul>\n";
    for (c, d) in LOG_CATEGORIES {
        h += &format!("<li><code>{c}</code>: {}</li>\n", esc(d));
    }
    h += "</ul>\n<p>Errors are logged even when debug logging is off; <code>fmi2SetDebugLogging</code> switches categories by name.</p>\n</body></html>\n";
    h
}

const RESOURCES_README: &str = "TestLung FMU resources.\n\
A recorded flow for replay (CSV: time in s, flow in L/s or L/min) may be placed here and selected with\n\
reference.source = \"replay\" and reference.replay_file = \"<file name>\" (relative paths are resolved here).\n";

/// Write the `.fmu` at `out` with the shared library `so`; every regular
/// file directly in `resources` (e.g. the repository's `data/` recordings)
/// goes into the FMU's `resources/`, where a relative
/// `reference.replay_file` finds it.
pub fn write_fmu(so: &Path, out: &Path, resources: Option<&Path>) -> Result<(), String> {
    let lib = std::fs::read(so).map_err(|e| format!("cannot read the shared library {}: {e}", so.display()))?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let tmp = out.with_extension("fmu.part");
    let file = std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opt = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), model_description::model_description().into_bytes()),
        (format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), lib),
        ("documentation/index.html".into(), documentation_html().into_bytes()),
        ("resources/README.txt".into(), RESOURCES_README.as_bytes().to_vec()),
    ];
    if let Some(dir) = resources {
        let rd = std::fs::read_dir(dir).map_err(|e| format!("cannot list resources {}: {e}", dir.display()))?;
        let mut files: Vec<_> = rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
        files.sort();
        for f in files {
            let name = f.file_name().and_then(|n| n.to_str()).ok_or_else(|| format!("resource {} has no UTF-8 name", f.display()))?;
            let data = std::fs::read(&f).map_err(|e| format!("cannot read resource {}: {e}", f.display()))?;
            entries.push((format!("resources/{name}"), data));
        }
    }
    for (name, data) in &entries {
        z.start_file(name.as_str(), opt).map_err(|e| format!("zip {name}: {e}"))?;
        z.write_all(data).map_err(|e| format!("zip {name}: {e}"))?;
    }
    z.finish().map_err(|e| format!("zip: {e}"))?;
    std::fs::rename(&tmp, out).map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), out.display()))?;
    Ok(())
}
