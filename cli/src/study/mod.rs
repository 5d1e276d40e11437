//! `rsddpg study`: a study is configs × seeds as independent jobs.
//!
//! - [`plan`]: a study file (JSON: name, optionally a task file, base
//!   preset, named variants of config overrides, seeds, episodes, the
//!   summary's evaluation) resolves
//!   into `DIR/plan.json`, one entry per (variant, seed) job with its full
//!   config and config hash. Every input error is found here, before
//!   anything runs.
//! - [`mod@run`]: runs the jobs that are not complete (`--jobs N` locally, or
//!   exactly one with `--index I`: the entry point of a Slurm array, a
//!   Kubernetes Indexed Job, GNU parallel or the Ray driver in
//!   `tools/ray/`). A job trains into `DIR/runs/<variant>/seed<k>/`, a
//!   normal `rsddpg train` run folder, under a lock file.
//! - [`summarize`]: evaluates every finished job's selected policy and
//!   writes `DIR/STUDY.md`, `DIR/study.csv` and `DIR/study.png`: by
//!   [`summarize_task`] for a generic task (its Monte Carlo and nominal
//!   case, its baselines as reference rows), by the task's plant extension
//!   when it has one (the quadrotor's scenarios).
//!
//! Side files (never inside a run folder, so run folders stay byte-identical
//! whichever runner made them): `DIR/jobs/<variant>/seed<k>.json` (attempts:
//! host, pid, start/end, wall time) and `DIR/eval/<variant>/seed<k>/` (the
//! evaluation cache, keyed on the policy file's hash).

use anyhow::Result;
use clap::Subcommand;
use serde::Serialize;

pub mod job;
pub mod plan;
pub mod run;
pub mod summarize;
pub mod summarize_task;

/// Arguments of `rsddpg study`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Resolve a study file into DIR/plan.json (one job per variant × seed)
    Plan(plan::Args),
    /// Run the study's unfinished jobs (--jobs N), or exactly one (--index I)
    Run(run::Args),
    /// Evaluate the finished jobs and write DIR/STUDY.md, study.csv, study.png
    Summarize(summarize::Args),
}

/// Runs `rsddpg study`.
pub fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Plan(a) => plan::run(a),
        Command::Run(a) => run::run(a),
        Command::Summarize(a) => summarize::run(a),
    }
}

/// FNV-1a, 64 bit: a stable hash of bytes, printed as 16 hex digits.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The hash of a value's canonical JSON (serde_json's compact form of the
/// value tree, object keys sorted).
pub fn json_hash(v: &impl Serialize) -> Result<String> {
    let value = serde_json::to_value(v)?;
    Ok(fnv1a64(canonical(&value).as_bytes()))
}

/// Compact JSON with object keys sorted at every level (whatever map order
/// serde_json was built with).
pub fn canonical(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            let items: Vec<String> = keys
                .into_iter()
                .map(|k| format!("{}:{}", Value::String(k.clone()), canonical(&m[k])))
                .collect();
            format!("{{{}}}", items.join(","))
        }
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(canonical).collect();
            format!("[{}]", items.join(","))
        }
        other => other.to_string(),
    }
}

/// This machine's host name (for lock files and job records).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_owned())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// Seconds since the Unix epoch (job records only; never a result).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
    }

    #[test]
    fn canonical_json_sorts_keys() {
        let a = serde_json::json!({"b": 1, "a": {"d": [1, 2.5], "c": null}});
        assert_eq!(canonical(&a), r#"{"a":{"c":null,"d":[1,2.5]},"b":1}"#);
    }
}
