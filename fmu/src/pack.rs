//! The `.fmu` archive of a model: `modelDescription.xml`,
//! `binaries/linux64/<Identifier>.so`, `documentation/index.html`
//! (generated from the variable table) and `resources/`. Zipped with the
//! `zip` crate.

use std::io::Write;
use std::path::Path;

use crate::fmi2::description::{self, causality_name, fmt_real, log_description, start_value, used_units};
use crate::fmi2::log::LOG_CATEGORIES;
use crate::fmi2::{Model, VarType};

/// Why a `.fmu` could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
    #[error("zip {entry}: {source}")]
    Zip { entry: String, source: zip::result::ZipError },
    #[error("resource {0} has no UTF-8 name")]
    ResourceName(String),
    #[error("zip: {0}")]
    Finish(zip::result::ZipError),
    #[error("generationDateAndTime `{0}` is not an xs:dateTime YYYY-MM-DDTHH:MM:SSZ")]
    Date(String),
}

fn io(what: String) -> impl FnOnce(std::io::Error) -> PackError {
    move |source| PackError::Io { what, source }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The documentation page, generated from the same table as the model description.
pub fn documentation_html<M: Model>() -> String {
    let info = M::info();
    let fresh = M::instantiate(None).ok();
    let id = M::IDENTIFIER;
    let mut h = String::new();
    h += &format!("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id} FMU</title>\n");
    h += "<style>body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top}code,pre{background:#f4f4f4}</style></head><body>\n";
    h += &format!("<h1>{}</h1>\n", esc(info.doc_title));
    h += &format!("<p>Version {}, GUID <code>{}</code>.</p>\n", env!("CARGO_PKG_VERSION"), description::guid::<M>());
    h += &info.doc_body;
    h += "<h2>Variables</h2>\n<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th>\
<th>unit</th><th>min</th><th>max</th><th>start</th><th>description</th></tr>\n";
    for v in M::interface().variables() {
        let start = match (&fresh, v.var_type()) {
            (Some(m), VarType::String) => start_value(m, v).map(|s| format!("\"{s}\"")).unwrap_or_default(),
            (Some(m), _) => start_value(m, v).unwrap_or_default(),
            (None, _) => String::new(),
        };
        let range = |x: f64| if x.is_finite() && !matches!(v.var_type(), VarType::Boolean | VarType::String) { fmt_real(x) } else { String::new() };
        h += &format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(v.name),
            v.vr,
            causality_name(v.causality),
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
    for u in used_units::<M>() {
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
    for (i, c) in LOG_CATEGORIES.iter().enumerate() {
        h += &format!("<li><code>{c}</code>: {}</li>\n", esc(log_description(&info, i)));
    }
    h += "</ul>\n<p>Errors are logged even when debug logging is off; <code>fmi2SetDebugLogging</code> switches categories by name.</p>\n</body></html>\n";
    h
}

/// The FMU's `generationDateAndTime`, reproducible: `SOURCE_DATE_EPOCH`
/// (seconds since 1970, the reproducible-builds convention) if set, else
/// the commit time of the source tree's HEAD (`git log -1 --format=%ct`),
/// else none (the attribute is left out). Never the wall clock, so packing
/// the same commit twice gives the same modelDescription.xml.
pub fn generation_date() -> Option<String> {
    let epoch = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(v) => v.trim().parse::<i64>().ok()?,
        Err(_) => {
            let o = std::process::Command::new("git")
                .args(["-C", env!("CARGO_MANIFEST_DIR"), "log", "-1", "--format=%ct"])
                .output()
                .ok()?;
            if !o.status.success() {
                return None;
            }
            String::from_utf8_lossy(&o.stdout).trim().parse::<i64>().ok()?
        }
    };
    utc_date_time(epoch)
}

/// Seconds since 1970-01-01T00:00:00Z as xs:dateTime in UTC (proleptic
/// Gregorian calendar; H. Hinnant's days-to-civil algorithm); None before
/// year 1 or after 9999.
pub fn utc_date_time(epoch: i64) -> Option<String> {
    let (days, secs) = (epoch.div_euclid(86_400), epoch.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    if !(1..=9999).contains(&y) {
        return None;
    }
    Some(format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", secs / 3600, secs % 3600 / 60, secs % 60))
}

/// Write the `.fmu` of `M` at `out` with the shared library `so`; every
/// regular file directly in `resources` (e.g. the repository's `data/`
/// recordings) goes into the FMU's `resources/`. The packed
/// modelDescription.xml carries [`generation_date`].
pub fn write_fmu<M: Model>(so: &Path, out: &Path, resources: Option<&Path>) -> Result<(), PackError> {
    write_fmu_dated::<M>(so, out, resources, generation_date().as_deref())
}

/// [`write_fmu`] with the given `generationDateAndTime` (xs:dateTime UTC;
/// none: left out), which also dates the archive's entries.
pub fn write_fmu_dated<M: Model>(so: &Path, out: &Path, resources: Option<&Path>, date: Option<&str>) -> Result<(), PackError> {
    let lib = std::fs::read(so).map_err(io(format!("cannot read the shared library {}", so.display())))?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(io(format!("cannot create {}", dir.display())))?;
    }
    let tmp = out.with_extension("fmu.part");
    let file = std::fs::File::create(&tmp).map_err(io(format!("cannot create {}", tmp.display())))?;
    let mut z = zip::ZipWriter::new(file);
    let mut opt = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut md = description::model_description::<M>();
    if let Some(d) = date {
        md = description::with_generation_date(&md, d).ok_or_else(|| PackError::Date(d.to_string()))?;
        let n = |r: std::ops::Range<usize>| d[r].parse::<u16>().unwrap_or(0);
        if let Ok(t) = zip::DateTime::from_date_and_time(n(0..4), n(5..7) as u8, n(8..10) as u8, n(11..13) as u8, n(14..16) as u8, n(17..19) as u8) {
            opt = opt.last_modified_time(t);
        }
    }
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), md.into_bytes()),
        (format!("binaries/linux64/{}.so", M::IDENTIFIER), lib),
        ("documentation/index.html".into(), documentation_html::<M>().into_bytes()),
        ("resources/README.txt".into(), M::info().resources_readme.as_bytes().to_vec()),
    ];
    if let Some(dir) = resources {
        let rd = std::fs::read_dir(dir).map_err(io(format!("cannot list resources {}", dir.display())))?;
        let mut files: Vec<_> = rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
        files.sort();
        for f in files {
            let name = f.file_name().and_then(|n| n.to_str()).ok_or_else(|| PackError::ResourceName(f.display().to_string()))?;
            let data = std::fs::read(&f).map_err(io(format!("cannot read resource {}", f.display())))?;
            entries.push((format!("resources/{name}"), data));
        }
    }
    for (name, data) in &entries {
        z.start_file(name.as_str(), opt).map_err(|source| PackError::Zip { entry: name.clone(), source })?;
        z.write_all(data).map_err(|e| PackError::Zip { entry: name.clone(), source: e.into() })?;
    }
    z.finish().map_err(PackError::Finish)?;
    std::fs::rename(&tmp, out).map_err(io(format!("cannot move {} to {}", tmp.display(), out.display())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::test_lung::TestLung;

    /// Dates from `date -u -d @N +%Y-%m-%dT%H:%M:%SZ` (GNU coreutils).
    #[test]
    fn epoch_seconds_as_utc_date_time() {
        for (e, d) in [
            (0, "1970-01-01T00:00:00Z"),
            (1_000_000_000, "2001-09-09T01:46:40Z"),
            (951_782_400, "2000-02-29T00:00:00Z"),
            (-1, "1969-12-31T23:59:59Z"),
            (4_102_444_800, "2100-01-01T00:00:00Z"),
            (253_402_300_799, "9999-12-31T23:59:59Z"),
        ] {
            assert_eq!(utc_date_time(e).as_deref(), Some(d), "{e}");
        }
        assert_eq!(utc_date_time(253_402_300_800), None);
    }

    /// The packed description is the checked-in one plus the date, after
    /// generationTool; its GUID is the undated document's (the binary's);
    /// the same date packs the same archive byte for byte.
    #[test]
    fn a_packed_description_is_dated_from_the_given_time_and_keeps_the_guid() {
        let dir = tempfile::tempdir().unwrap();
        let so = dir.path().join("x.so");
        std::fs::write(&so, b"not a library").unwrap();
        let date = "2001-09-09T01:46:40Z";
        let (a, b) = (dir.path().join("a.fmu"), dir.path().join("b.fmu"));
        write_fmu_dated::<TestLung>(&so, &a, None, Some(date)).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1100));
        write_fmu_dated::<TestLung>(&so, &b, None, Some(date)).unwrap();
        assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "not reproducible");
        let mut z = zip::ZipArchive::new(std::fs::File::open(&a).unwrap()).unwrap();
        let mut md = String::new();
        std::io::Read::read_to_string(&mut z.by_name("modelDescription.xml").unwrap(), &mut md).unwrap();
        let undated = description::model_description::<TestLung>();
        assert_eq!(md.replace(&format!(" generationDateAndTime=\"{date}\""), ""), undated);
        assert!(md.contains(&format!("(fmu/src/fmi2/description.rs)\" generationDateAndTime=\"{date}\"")), "{}", &md[..600]);
        assert!(md.contains(description::guid::<TestLung>()));
        assert!(write_fmu_dated::<TestLung>(&so, &a, None, Some("2001-09-09 01:46")).is_err());
        assert_eq!(description::with_generation_date(&md, date), None, "dated once only");
    }
}
