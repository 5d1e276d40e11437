//! `package-servo-motor --so LIB.so --out FILE.fmu`: writes ServoMotor.fmu
//! around a built library. `cargo xtask fmu` runs it for
//! `target/fmu/ServoMotor.fmu` (a separate binary because xtask links the
//! quadrotor crate, whose `fmi2*` symbols would collide with this crate's).

use std::path::PathBuf;
use std::process::ExitCode;

use servo_motor::package::fmu_bytes_for;

const USAGE: &str = "usage: package-servo-motor --so LIB.so --out FILE.fmu [--fmi 2|3]";

fn main() -> ExitCode {
    let (mut so, mut out, mut version) = (None, None, 2u8);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--so", Some(v)) => so = Some(PathBuf::from(v)),
            ("--out", Some(v)) => out = Some(PathBuf::from(v)),
            ("--fmi", Some(v)) if v == "2" || v == "3" => version = if v == "3" { 3 } else { 2 },
            _ => {
                eprintln!("{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    let (Some(so), Some(out)) = (so, out) else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    rsddpg_fmi2::package::run_packager(&so, &out, |lib| fmu_bytes_for(lib, version))
}
