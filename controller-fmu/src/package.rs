//! Writing and reading `RsddpgController.fmu` archives.
//!
//! An archive holds `modelDescription.xml` (generated for the chosen law, or
//! from the policy's task io when it has one: [`crate::variables::IoTable`]),
//! `binaries/linux64/RsddpgController.so`, `resources/controller.json`
//! (`{"law": …}`: the export's law, which fmi2Instantiate reads) and, for a
//! policy export, `resources/policy.json` (the policy file, byte for byte).
//! Used by `cargo xtask fmu` (through the `package-controller`
//! binary) and by `rsddpg export-fmu` / `export-ssp`.

use std::path::Path;

use rsddpg_controller::PolicyFile;
pub use rsddpg_fmi2::package::write_atomically;
use rsddpg_fmi2::package::{archive, binary_entry as entry, read_entry};

use crate::instance::{MANIFEST, POLICY_FILE};
use crate::model_description::{
    io_model_description_xml_for, model_description_xml_for, MODEL_IDENTIFIER,
};
use crate::variables::{FixedTable, IoTable, Law};
use crate::Table;

/// The library's path inside the FMI 2.0 archive.
pub fn binary_entry() -> String {
    entry(MODEL_IDENTIFIER, 2).expect("2 is a version")
}

const IO_README: &str = "\
rsddpg policy controller FMU (FMI 2.0 or 3.0 Co-Simulation, as
modelDescription.xml says), built from Rust by the rsddpg project. A sampled law with direct feedthrough: the learned policy in
policy.json acting through its task io (the inputs are raw plant values, the
setpoints tunable parameters, the outputs plant inputs in the plant's units;
the variable table is generated from the io). controller.json names the law
(policy). License: MIT OR Apache-2.0.
";

/// The model description for `law` and, for a policy, the policy file's
/// bytes: the io's table when the policy has one (with `experiment` as its
/// DefaultExperiment, when given).
fn description_for(
    law: Law,
    policy: Option<&[u8]>,
    experiment: Option<(f64, f64, f64)>,
    version: u8,
) -> Result<(String, &'static str), String> {
    let io = match policy {
        Some(p) => {
            serde_json::from_slice::<PolicyFile>(p)
                .map_err(|e| format!("the policy file is not a policy: {e}"))?
                .io
        }
        None => None,
    };
    Ok(match io {
        Some(io) => {
            io.validate().map_err(|e| format!("the policy's io: {e}"))?;
            (
                io_model_description_xml_for(&IoTable::new(&io), experiment, version),
                IO_README,
            )
        }
        None => (model_description_xml_for(law, version), Table::readme()),
    })
}

/// The archive bytes for `law` with the library `so` and, for
/// [`Law::Policy`], the policy file's bytes (validated by the caller; its
/// task io, if any, gives the variable table).
pub fn fmu_bytes(so: &[u8], law: Law, policy: Option<&[u8]>) -> Result<Vec<u8>, String> {
    fmu_bytes_with_experiment(so, law, policy, None)
}

/// [`fmu_bytes`] with a task's DefaultExperiment (start, stop, step \[s\])
/// for a policy with a task io, so that a tool simulating the controller
/// FMU by its defaults samples at the task's step.
pub fn fmu_bytes_with_experiment(
    so: &[u8],
    law: Law,
    policy: Option<&[u8]>,
    experiment: Option<(f64, f64, f64)>,
) -> Result<Vec<u8>, String> {
    fmu_bytes_for(so, law, policy, experiment, 2)
}

/// [`fmu_bytes_with_experiment`] for FMI `version` 2 or 3: the same binary
/// (it exports both ABIs), the version's model description and binaries
/// folder.
pub fn fmu_bytes_for(
    so: &[u8],
    law: Law,
    policy: Option<&[u8]>,
    experiment: Option<(f64, f64, f64)>,
    version: u8,
) -> Result<Vec<u8>, String> {
    if (law == Law::Policy) != policy.is_some() {
        return Err("a policy file is needed exactly for the policy law".into());
    }
    let binary = entry(MODEL_IDENTIFIER, version)?;
    let (md, readme) = description_for(law, policy, experiment, version)?;
    let manifest = format!("{{\"law\": \"{}\"}}\n", law.word());
    let mut resources: Vec<(&str, &[u8])> = vec![(MANIFEST, manifest.as_bytes())];
    if let Some(p) = policy {
        resources.push((POLICY_FILE, p));
    }
    resources.push(("README.txt", readme.as_bytes()));
    archive(&md, &binary, so, &resources)
}

/// Writes [`fmu_bytes`] to `out` atomically (a temporary file beside it,
/// then a rename): on any error nothing is left at `out`.
pub fn write_fmu(out: &Path, so: &[u8], law: Law, policy: Option<&[u8]>) -> Result<(), String> {
    let bytes = fmu_bytes(so, law, policy)?;
    write_atomically(out, &bytes)
}

/// The library inside an existing RsddpgController.fmu (the template).
pub fn read_binary(fmu: &Path) -> Result<Vec<u8>, String> {
    read_entry(fmu, &binary_entry())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model_description::{io_model_description_xml, model_description_xml};
    use rsddpg_controller::NamedLaw;
    use std::io::Read;

    #[test]
    fn archive_layout_and_policy_rule() {
        let b = fmu_bytes(b"ELF", Law::Named(NamedLaw::ALL[1]), None).unwrap();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(b)).unwrap();
        let names: Vec<_> = z.file_names().map(String::from).collect();
        assert!(names.contains(&"modelDescription.xml".to_string()));
        assert!(names.contains(&binary_entry()));
        let mut m = String::new();
        z.by_name("resources/controller.json")
            .unwrap()
            .read_to_string(&mut m)
            .unwrap();
        assert!(m.contains(&format!("\"{}\"", NamedLaw::ALL[1].name())));
        assert!(!names.iter().any(|n| n.ends_with("policy.json")));
        assert!(fmu_bytes(b"ELF", Law::Policy, None).is_err());
        assert!(fmu_bytes(b"ELF", Law::Named(NamedLaw::Pd), Some(b"{}")).is_err());
    }

    #[test]
    fn an_io_policy_gets_the_io_table() {
        let policy = rsddpg_fixtures::servo_io_policy([-2.0, 6.0], 0.5, 1);
        let b = fmu_bytes(b"ELF", Law::Policy, Some(policy.as_bytes())).unwrap();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(b)).unwrap();
        let mut md = String::new();
        z.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut md)
            .unwrap();
        let io = serde_json::from_str::<PolicyFile>(&policy)
            .unwrap()
            .io
            .unwrap();
        assert_eq!(md, io_model_description_xml(&IoTable::new(&io), None));
        assert!(md.contains(r#"name="theta_ref""#) && !md.contains(r#"name="law""#));
        let mut p = String::new();
        z.by_name("resources/policy.json")
            .unwrap()
            .read_to_string(&mut p)
            .unwrap();
        assert_eq!(p, policy, "byte for byte");
        // Without io: today's table.
        let plain = rsddpg_fixtures::servo_io_policy([-1.0, 1.0], 0.0, 0);
        let mut f: PolicyFile = serde_json::from_str(&plain).unwrap();
        f.io = None;
        let text = serde_json::to_vec(&f).unwrap();
        let b = fmu_bytes(b"ELF", Law::Policy, Some(&text)).unwrap();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(b)).unwrap();
        md.clear();
        z.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut md)
            .unwrap();
        assert_eq!(md, model_description_xml(Law::Policy));
        assert!(fmu_bytes(b"ELF", Law::Policy, Some(b"not json")).is_err());
    }
}
