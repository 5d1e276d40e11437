//! `rsddpg simulate`: one run of an FMU with an optional controller, a
//! zero-order-hold input table and parameter/start-value overrides; writes
//! a trace CSV (`time`, every output, every input) and a JSON sidecar
//! (units, parameter values, GUID) beside it.
//!
//! Without `--controller` the run is open loop: inputs keep their start
//! values unless the input table drives them. With a controller, it writes
//! u_x, u_y, u_z from (φ, θ, ψ, p, q, r) at every communication point; the
//! table may drive the other inputs (d_x, …) — a table column for an input
//! the controller drives is an error.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use rsddpg_harness::{simulate, EnvSpec, Feedback, InputTable, SimOptions};

use crate::fmu_path;

/// Arguments of `rsddpg simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The .fmu to simulate [default: target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
    /// Feedback controller: zero, pd, cascade, or a policy JSON file
    /// [default: none, open loop]
    #[arg(long, value_name = "zero|pd|cascade|POLICY.json")]
    pub controller: Option<String>,
    /// Input table: a CSV with a `time` column and FMU input names, each row
    /// held until the next (zero-order hold)
    #[arg(long, value_name = "IN.csv")]
    pub input: Option<PathBuf>,
    /// Set a parameter or start value by FMI name (repeatable), e.g.
    /// --set phi0=0.5236 --set disturbance_mode=1
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Stop time, s [default: the FMU's DefaultExperiment stopTime, else 10]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Communication step, s [default: the FMU's DefaultExperiment stepSize, else 0.01]
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// The trace CSV to write (the sidecar goes beside it, .json)
    #[arg(long, value_name = "TRACE.csv")]
    pub out: PathBuf,
}

/// Parses `NAME=VALUE` (VALUE a number, or true/false).
fn parse_set(s: &str) -> Result<(String, f64)> {
    let Some((name, value)) = s.split_once('=') else {
        bail!("--set {s:?}: expected NAME=VALUE");
    };
    let name = name.trim();
    if name.is_empty() {
        bail!("--set {s:?}: empty name");
    }
    let value = value.trim();
    let v = match value {
        "true" => 1.0,
        "false" => 0.0,
        _ => value
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("--set {name}: {value:?} is not a finite number"))?,
    };
    Ok((name.to_string(), v))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let start_values = args
        .set
        .iter()
        .map(|s| parse_set(s))
        .collect::<Result<Vec<_>>>()?;
    let input = args
        .input
        .as_deref()
        .map(InputTable::from_csv)
        .transpose()?;
    let path = fmu_path::resolve(args.fmu.as_deref())?;
    let fmu = fmu_path::open(&path)?;

    let mut opts = SimOptions::from_default_experiment(&fmu);
    if let Some(t) = args.t_end {
        opts.t_end = t;
    }
    if let Some(dt) = args.dt {
        opts.dt = dt;
    }
    if !(opts.dt > 0.0 && opts.dt.is_finite()) {
        bail!("--dt must be a positive number of seconds, got {}", opts.dt);
    }
    if !(opts.t_end >= 0.0 && opts.t_end.is_finite()) {
        bail!(
            "--t-end must be a non-negative number of seconds, got {}",
            opts.t_end
        );
    }
    opts.start_values = start_values;
    opts.input = input;

    let mut controller = args
        .controller
        .as_deref()
        .map(|spec| {
            rsddpg_controller::from_spec(spec).with_context(|| format!("--controller {spec}"))
        })
        .transpose()?;
    let controller_name = controller.as_ref().map(|c| c.name().to_string());
    let feedback = controller.as_mut().map(|c| {
        let spec = EnvSpec::quadrotor();
        c.reset();
        Feedback {
            obs: spec.obs,
            act: spec.act,
            law: Box::new(move |obs: &[f64], u: &mut [f64]| c.act(obs, u)),
        }
    });

    let mut trace = simulate(&fmu, &opts, feedback)
        .with_context(|| format!("simulating {}", path.display()))?;
    trace.meta.insert(
        "controller".into(),
        controller_name
            .map(Into::into)
            .unwrap_or(serde_json::Value::Null),
    );
    trace.meta.insert(
        "input".into(),
        args.input
            .as_ref()
            .map(|p| p.display().to_string().into())
            .unwrap_or(serde_json::Value::Null),
    );
    trace.meta.insert("set".into(), args.set.clone().into());
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    trace.write(&args.out)?;
    eprintln!(
        "wrote {} ({} rows) and {}",
        args.out.display(),
        trace.n_rows(),
        rsddpg_harness::Trace::sidecar_path(&args.out).display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_set;

    #[test]
    fn set_parses_numbers_and_booleans() {
        assert_eq!(parse_set("Ixx=0.01").unwrap(), ("Ixx".into(), 0.01));
        assert_eq!(parse_set(" phi0 = -0.5 ").unwrap(), ("phi0".into(), -0.5));
        assert_eq!(parse_set("flag=true").unwrap().1, 1.0);
        assert!(parse_set("Ixx").is_err());
        assert!(parse_set("=1").is_err());
        assert!(parse_set("Ixx=abc").is_err());
        assert!(parse_set("Ixx=nan").is_err());
    }
}
