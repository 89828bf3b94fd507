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
