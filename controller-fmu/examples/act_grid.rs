//! Reference commands for the FMU cross-checks (`tests/fmpy`): reads rows
//! of six observations (`phi,theta,psi,p,q,r`, comma-separated) from stdin
//! and prints `u_x,u_y,u_z` from the controller crate's `Controller::act`
//! for each, in shortest round-trip form, so Python can compare the FMU's
//! outputs bit for bit.
//!
//! ```text
//! act_grid pd|cascade|POLICY.json < grid.csv > commands.csv
//! ```

use std::io::{BufRead, Write};
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(spec) = std::env::args().nth(1) else {
        eprintln!("usage: act_grid pd|cascade|POLICY.json < grid.csv");
        return ExitCode::from(2);
    };
    let mut c = match rsddpg_controller::from_spec(&spec) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let Ok(line) = line else {
            return ExitCode::FAILURE;
        };
        if line.trim().is_empty() {
            continue;
        }
        let obs: Result<Vec<f64>, _> = line.split(',').map(|x| x.trim().parse::<f64>()).collect();
        let obs = match obs {
            Ok(o) if o.len() == 6 => o,
            _ => {
                eprintln!("error: line {}: expected six numbers", n + 1);
                return ExitCode::FAILURE;
            }
        };
        let mut u = [0.0; 3];
        c.act(&obs, &mut u);
        if writeln!(out, "{:?},{:?},{:?}", u[0], u[1], u[2]).is_err() {
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
