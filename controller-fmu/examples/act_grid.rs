//! Reference commands for the FMU cross-checks (`tests/fmpy`): reads rows
//! of six observations (`phi,theta,psi,p,q,r`, comma-separated) from stdin
//! and prints `u_x,u_y,u_z` from the controller crate's `Controller::act`
//! for each, in shortest round-trip form, so Python can compare the FMU's
//! outputs bit for bit.
//!
//! With `--raw` (a policy file only; for a policy with a task io) each row
//! is the raw inputs followed by the setpoints (the io's orders) and the
//! output is `Policy::act_raw`'s physical commands, one row per call (the
//! history advancing), as the FMU stepped once per row.
//!
//! ```text
//! act_grid pd|cascade|POLICY.json < grid.csv > commands.csv
//! act_grid POLICY.json --raw < raw-and-setpoints.csv > commands.csv
//! ```

use std::io::{BufRead, Write};
use std::process::ExitCode;

use rsddpg_controller::{Controller, Policy};

/// One row's command(s): the widths it reads and writes, and the law.
enum Law {
    /// `Controller::act` on six observations, three commands.
    Act(Box<dyn Controller + Send>),
    /// `Policy::act_raw` on obs_dim raw values and the setpoints.
    Raw(Box<Policy>),
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (spec, raw) = match args.as_slice() {
        [spec] => (spec, false),
        [spec, flag] if flag == "--raw" => (spec, true),
        _ => {
            eprintln!("usage: act_grid pd|cascade|POLICY.json [--raw] < grid.csv");
            return ExitCode::from(2);
        }
    };
    let law = if raw {
        Policy::load(spec).map(|p| Law::Raw(Box::new(p)))
    } else {
        rsddpg_controller::from_spec(spec).map(Law::Act)
    };
    let mut law = match law {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (n_in, n_out) = match &law {
        Law::Act(_) => (6, 3),
        Law::Raw(p) => (p.obs_dim() + p.setpoint_dim(), p.act_dim()),
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut u = vec![0.0; n_out];
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let Ok(line) = line else {
            return ExitCode::FAILURE;
        };
        if line.trim().is_empty() {
            continue;
        }
        let row: Result<Vec<f64>, _> = line.split(',').map(|x| x.trim().parse::<f64>()).collect();
        let row = match row {
            Ok(o) if o.len() == n_in => o,
            _ => {
                eprintln!("error: line {}: expected {n_in} numbers", n + 1);
                return ExitCode::FAILURE;
            }
        };
        match &mut law {
            Law::Act(c) => c.act(&row, &mut u),
            Law::Raw(p) => {
                let (y, sp) = row.split_at(p.obs_dim());
                p.act_raw(y, sp, &mut u);
            }
        }
        let text: Vec<String> = u.iter().map(|x| format!("{x:?}")).collect();
        if writeln!(out, "{}", text.join(",")).is_err() {
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
