//! docs/variables.md is exactly what the variable table generates.

#[test]
fn docs_variables_md_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/variables.md");
    let generated = testlung::variables::markdown();
    if std::env::var_os("TESTLUNG_WRITE_DOCS").is_some() {
        std::fs::write(path, &generated).unwrap();
    }
    let on_disk = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        on_disk == generated,
        "docs/variables.md differs from the table; run `TESTLUNG_WRITE_DOCS=1 cargo test -p testlung --test variables_doc` and commit it"
    );
}
