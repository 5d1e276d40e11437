//! `package-controller --so LIB.so --out FILE.fmu [--law WORD]`: writes an
//! RsddpgController.fmu for a named law around a built library. `cargo
//! xtask fmu` runs it for the template (`target/fmu/RsddpgController.fmu`,
//! the fixed table's default law); a policy export is
//! `rsddpg export-fmu --controller POLICY.json`. (A separate binary because
//! xtask links the plant crate, whose `fmi2*` symbols would collide with
//! this crate's.)

use std::path::PathBuf;
use std::process::ExitCode;

use rsddpg_controller_fmu::package::fmu_bytes;
use rsddpg_controller_fmu::variables::{FixedTable, Law};
use rsddpg_controller_fmu::Table;

fn usage() -> ExitCode {
    eprintln!(
        "usage: package-controller --so LIB.so --out FILE.fmu [--law {}]",
        named_laws().join("|")
    );
    ExitCode::from(2)
}

/// The words of the laws an export without a policy may select.
fn named_laws() -> Vec<&'static str> {
    Law::all()
        .filter(|l| *l != Law::Policy)
        .map(Law::word)
        .collect()
}

fn main() -> ExitCode {
    let mut so = None;
    let mut out = None;
    let mut law = Table::DEFAULT_LAW;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args.next();
        match (a.as_str(), v) {
            ("--so", Some(v)) => so = Some(PathBuf::from(v)),
            ("--out", Some(v)) => out = Some(PathBuf::from(v)),
            ("--law", Some(v)) => match Law::from_word(&v) {
                Some(l) if l != Law::Policy => law = l,
                _ => {
                    eprintln!(
                        "error: --law must be one of {}, got {v:?}",
                        named_laws().join(", ")
                    );
                    return ExitCode::from(2);
                }
            },
            _ => return usage(),
        }
    }
    let (Some(so), Some(out)) = (so, out) else {
        return usage();
    };
    rsddpg_fmi2::package::run_packager(&so, &out, |lib| fmu_bytes(lib, law, None))
}
