//! The checked-in modelDescription/<Model>.xml of every model is exactly
//! what the code generates from its variable table. Refresh them with
//! `cargo run -p testlung-fmu --bin pack -- --write-model-description`.

use testlung_fmu::models::ALL;

#[test]
fn checked_in_model_descriptions_are_current() {
    assert!(["TestLung", "Lag", "Ventilator"].iter().all(|id| ALL.iter().any(|m| m.identifier == *id)));
    for m in ALL {
        let path = format!("{}/../modelDescription/{}.xml", env!("CARGO_MANIFEST_DIR"), m.identifier);
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        let generated = (m.model_description)();
        assert!(
            on_disk == generated,
            "modelDescription/{}.xml differs from the generated one; run \
             `cargo run -p testlung-fmu --bin pack -- --write-model-description` and commit it",
            m.identifier
        );
    }
}

#[test]
fn model_descriptions_are_well_formed_xml() {
    for m in ALL {
        let doc = (m.model_description)();
        let mut r = quick_xml::Reader::from_str(&doc);
        let mut depth = 0i32;
        loop {
            match r.read_event() {
                Ok(quick_xml::events::Event::Start(_)) => depth += 1,
                Ok(quick_xml::events::Event::End(_)) => depth -= 1,
                Ok(quick_xml::events::Event::Eof) => break,
                Ok(_) => {}
                Err(e) => panic!("{}: not well-formed: {e}", m.identifier),
            }
        }
        assert_eq!(depth, 0, "{}", m.identifier);
    }
}

/// Issue 15: what a tool user reads — display units on the declared units,
/// author and license, the paper cited, `volume` and `reference.h_ref` explained.
#[test]
fn metadata_a_tool_user_reads() {
    let doc = ALL.iter().find(|m| m.identifier == "TestLung").map(|m| (m.model_description)()).unwrap();
    for (unit, display, factor) in [("hPa", "cmH2O", 100.0 / 98.0665), ("L/s", "L/min", 60.0), ("L", "mL", 1000.0)] {
        let block = doc.split(&format!("<Unit name=\"{unit}\">")).nth(1).unwrap().split("</Unit>").next().unwrap();
        let f: f64 = block
            .split(&format!("<DisplayUnit name=\"{display}\" factor=\""))
            .nth(1)
            .unwrap_or_else(|| panic!("{unit} has no display unit {display}: {block}"))
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((f - factor).abs() < 1e-12 * factor, "{unit} → {display}: {f}");
    }
    assert!(doc.contains("author=\"testlung contributors\"") && doc.contains("license=\"MIT OR Apache-2.0\""));
    assert!(doc.contains("generationTool=\"testlung-fmu "), "no generationTool");
    // the date is not in the checked-in (undated) document: the packer adds it from the commit (pack.rs)
    assert!(!doc.contains("generationDateAndTime"), "a wall-clock date in the generated description");
    assert!(doc.contains("Robust Flow Control in a Mechatronic Test Lung with Spontaneous Breathing"));
    assert!(doc.contains("eq. (14) of Lohse et al."));
    assert!(doc.contains("A·h of the true plate height"));
    assert!(doc.contains("replaces reference.h_schedule, the configuration&apos;s list of (time, h*) set-points"));
}
