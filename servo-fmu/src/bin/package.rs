//! `package-servo-motor --so LIB.so --out FILE.fmu`: writes ServoMotor.fmu
//! around a built library. `cargo xtask fmu` runs it for
//! `target/fmu/ServoMotor.fmu` (a separate binary because xtask links the
//! quadrotor crate, whose `fmi2*` symbols would collide with this crate's).

use std::path::PathBuf;
use std::process::ExitCode;

use servo_motor::package::write_fmu_for;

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
    let result = std::fs::read(&so)
        .map_err(|e| format!("reading {}: {e}", so.display()))
        .and_then(|bytes| write_fmu_for(&out, &bytes, version));
    match result {
        Ok(()) => {
            println!("{}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
