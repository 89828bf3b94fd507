//! The checked-in modelDescription/modelDescription.xml is exactly what the
//! code generates from the variable table. Refresh it with
//! `cargo run -p testlung-fmu --bin pack -- --write-model-description`.

#[test]
fn checked_in_model_description_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../modelDescription/modelDescription.xml");
    let on_disk = std::fs::read_to_string(path).unwrap_or_default();
    let generated = TestLung::model_description::model_description();
    assert!(
        on_disk == generated,
        "modelDescription/modelDescription.xml differs from the generated one; run \
         `cargo run -p testlung-fmu --bin pack -- --write-model-description` and commit it"
    );
}

#[test]
fn model_description_is_well_formed_xml() {
    let doc = TestLung::model_description::model_description();
    let mut r = quick_xml::Reader::from_str(&doc);
    let mut depth = 0i32;
    loop {
        match r.read_event() {
            Ok(quick_xml::events::Event::Start(_)) => depth += 1,
            Ok(quick_xml::events::Event::End(_)) => depth -= 1,
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(_) => {}
            Err(e) => panic!("not well-formed: {e}"),
        }
    }
    assert_eq!(depth, 0);
}
