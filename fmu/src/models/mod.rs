//! The models behind the FMI layer, one file each.
//!
//! [`ALL`] lists them for the packer: identifier, modelDescription.xml,
//! and the `.fmu` writer.

pub mod lag;
pub mod test_lung;
pub mod ventilator;

use std::path::Path;

use crate::fmi2::{description, Model};
use crate::pack::{self, PackError};

/// One packable model.
pub struct Packable {
    pub identifier: &'static str,
    /// Package of its cdylib crate (under `fmu/cdylib/<identifier>/`).
    pub cdylib_package: &'static str,
    pub model_description: fn() -> String,
    pub guid: fn() -> &'static str,
    pub write_fmu: fn(&Path, &Path, Option<&Path>) -> Result<(), PackError>,
}

const fn packable<M: Model>(cdylib_package: &'static str) -> Packable {
    Packable {
        identifier: M::IDENTIFIER,
        cdylib_package,
        model_description: description::model_description::<M>,
        guid: description::guid::<M>,
        write_fmu: pack::write_fmu::<M>,
    }
}

/// Every model with its own `.fmu`.
pub const ALL: &[Packable] = &[
    packable::<test_lung::TestLung>("testlung-fmu-testlung"),
    packable::<lag::Lag>("testlung-fmu-lag"),
    packable::<ventilator::Ventilator>("testlung-fmu-ventilator"),
];

/// The entry of `identifier`.
pub fn by_identifier(identifier: &str) -> Option<&'static Packable> {
    ALL.iter().find(|m| m.identifier == identifier)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every model has its cdylib crate, named as `ALL` and build_fmu.sh
    /// expect, and every cdylib crate is a listed model.
    #[test]
    fn every_model_has_its_cdylib_crate() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cdylib");
        for m in ALL {
            let toml = std::fs::read_to_string(root.join(m.identifier).join("Cargo.toml")).unwrap_or_default();
            assert!(toml.contains(&format!("name = \"{}\"", m.cdylib_package)), "{}: package", m.identifier);
            assert!(toml.contains(&format!("name = \"{}\"", m.identifier)), "{}: library name", m.identifier);
            assert_eq!(m.cdylib_package, format!("testlung-fmu-{}", m.identifier.to_lowercase()));
        }
        let dirs = std::fs::read_dir(&root).map(|d| d.filter_map(|e| e.ok()).count()).unwrap_or(0);
        assert_eq!(dirs, ALL.len());
    }
}
