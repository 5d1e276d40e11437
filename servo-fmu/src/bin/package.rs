//! `package-servo-motor --so LIB.so --out FILE.fmu`: writes ServoMotor.fmu
//! around a built library. `cargo xtask fmu` runs it for
//! `target/fmu/ServoMotor.fmu` (a separate binary because xtask links the
//! quadrotor crate, whose `fmi2*` symbols would collide with this crate's).

use std::path::PathBuf;
use std::process::ExitCode;

use servo_motor::package::write_fmu;

const USAGE: &str = "usage: package-servo-motor --so LIB.so --out FILE.fmu";

fn main() -> ExitCode {
    let (mut so, mut out) = (None, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--so", Some(v)) => so = Some(PathBuf::from(v)),
            ("--out", Some(v)) => out = Some(PathBuf::from(v)),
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
        .and_then(|bytes| write_fmu(&out, &bytes));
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
