//! The Rust harness's trace of the packaged ServoMotor.fmu, for the fmpy
//! cross-check (`tests/fmpy/test_servo_fmu.py`): `rsddpg_harness::simulate`
//! with start values and a zero-order-hold input table, written as CSV
//! (time, the outputs, the inputs; floats in shortest round-trip form).
//!
//! ```text
//! servo_trace --fmu ServoMotor.fmu [--set NAME=VALUE]... [--input ZOH.csv]
//!             [--dt H] [--t-end T] --out TRACE.csv
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use rsddpg_harness::{simulate, Fmu, InputTable, SimOptions};

fn run() -> Result<(), String> {
    let (mut fmu, mut input, mut out) = (None, None, None);
    let (mut dt, mut t_end) = (0.01, 2.0);
    let mut sets = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args.next().ok_or(format!("{a} needs a value"))?;
        match a.as_str() {
            "--fmu" => fmu = Some(PathBuf::from(v)),
            "--input" => input = Some(PathBuf::from(v)),
            "--out" => out = Some(PathBuf::from(v)),
            "--dt" => dt = v.parse().map_err(|e| format!("--dt: {e}"))?,
            "--t-end" => t_end = v.parse().map_err(|e| format!("--t-end: {e}"))?,
            "--set" => {
                let (k, x) = v.split_once('=').ok_or("--set needs NAME=VALUE")?;
                sets.push((k.to_string(), x.parse().map_err(|e| format!("{k}: {e}"))?));
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    let fmu = Fmu::open(fmu.ok_or("--fmu is required")?).map_err(|e| e.to_string())?;
    let opts = SimOptions {
        t_end,
        dt,
        start_values: sets,
        input: input
            .map(|p| InputTable::from_csv(&p))
            .transpose()
            .map_err(|e| e.to_string())?,
        ..SimOptions::from_default_experiment(&fmu)
    };
    let trace = simulate(&fmu, &opts, None).map_err(|e| e.to_string())?;
    trace
        .write_csv(&out.ok_or("--out is required")?)
        .map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("servo_trace: {e}");
            ExitCode::FAILURE
        }
    }
}
