//! Writing `ServoMotor.fmu`: `modelDescription.xml` (generated from the
//! variable table), `binaries/linux64/ServoMotor.so` and
//! `resources/README.txt`, written atomically (a temporary file beside the
//! target, then a rename), with fixed zip timestamps so the same library
//! gives the same bytes.

use rsddpg_fmi2::package::{archive, binary_entry as entry};

use crate::model_description::{model_description_xml, model_description_xml3, MODEL_IDENTIFIER};

/// The library's path inside the FMI 2.0 archive.
pub fn binary_entry() -> String {
    entry(MODEL_IDENTIFIER, 2).expect("2 is a version")
}

const README: &str = "\
ServoMotor FMU (FMI 2.0 or 3.0 Co-Simulation, as modelDescription.xml says:
the binary exports both), built from Rust by the rsddpg project
(`cargo xtask fmu`). A DC motor position servo: voltage saturation, command
dead zone, Coulomb friction with stiction, load torque input, sensor noise on
theta_meas / omega_meas. Variables, units and defaults: modelDescription.xml.
License: MIT OR Apache-2.0. The FMU needs no resource files.
";

/// The archive bytes around the library `so`.
pub fn fmu_bytes(so: &[u8]) -> Result<Vec<u8>, String> {
    fmu_bytes_for(so, 2)
}

/// The archive for FMI `version` 2 or 3: the same binary (it exports both
/// ABIs), the version's model description and binaries folder.
pub fn fmu_bytes_for(so: &[u8], version: u8) -> Result<Vec<u8>, String> {
    let binary = entry(MODEL_IDENTIFIER, version)?;
    let xml = if version == 3 {
        model_description_xml3()
    } else {
        model_description_xml()
    };
    archive(&xml, &binary, so, &[("README.txt", README.as_bytes())])
}
