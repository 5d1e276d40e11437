//! One job's run folder: its state, its lock and its attempt record.
//!
//! States (decided from the files, never from the clock):
//! - **complete**: `summary.json` says `stopped: false`;
//! - **resumable**: a `checkpoint.bin` and no complete summary;
//! - **fresh**: nothing, or only files written before the first checkpoint
//!   (`config.json`, `curve.csv`, `policy.json`): started over, which
//!   rewrites them with the same bytes (same config and seed).
//!
//! In every state but fresh-and-empty, the folder's config (its checkpoint's,
//! else its config.json, parsed through today's `Config`) must equal the
//! planned one; otherwise the job refuses and names the differing keys, and
//! nothing is overwritten.
//!
//! Lock: `study.lock` in the run folder, made with `create_new` (O_CREAT |
//! O_EXCL), holding `{pid, host}`; removed when the job ends. The holder
//! touches it after every episode (a heartbeat). A lock is stale, and taken
//! over, when its pid is dead on this host (a killed job) or when it has
//! not been touched for `stale_after` seconds (a job killed on another
//! node, e.g. a preempted Slurm task requeued elsewhere); `--force-unlock`
//! takes over any lock.
//!
//! Attempt record: `DIR/jobs/<variant>/seed<k>.json`, outside the run
//! folder: wall clock and host never enter a run folder.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rsddpg_eval::jobs::Attempt;
pub use rsddpg_eval::jobs::JobRecord;
use rsddpg_trainer::train::files;
use rsddpg_trainer::{Config, RunSummary};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{host_name, json_hash, unix_now};

/// The lock file's name inside a run folder.
pub const LOCK_FILE: &str = "study.lock";

/// What a run folder holds.
#[derive(Debug, Clone)]
pub enum State {
    /// Trained to the end.
    Complete(Box<RunSummary>),
    /// A checkpoint after `episode` episodes: resume.
    Resumable {
        /// Episodes in the checkpoint.
        episode: usize,
    },
    /// Nothing to keep: (re)start from scratch.
    Fresh,
}

/// The summary of a finished run, if it finished.
pub fn completed_summary(dir: &Path) -> Option<RunSummary> {
    std::fs::read_to_string(dir.join(files::SUMMARY))
        .ok()
        .and_then(|t| serde_json::from_str::<RunSummary>(&t).ok())
        .filter(|s| !s.stopped)
}

/// Keys whose values differ between two configs (as JSON objects).
fn differing_keys(a: &Value, b: &Value) -> Vec<String> {
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return vec!["(not objects)".into()];
    };
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            format!(
                "{k}: {} (run) vs {} (plan)",
                a.get(k).map_or("missing".into(), Value::to_string),
                b.get(k).map_or("missing".into(), Value::to_string)
            )
        })
        .collect()
}

/// Checks that the config of the run in `dir` equals `planned`.
fn check_config(dir: &Path, planned: &Config, what: &str) -> Result<()> {
    let found = rsddpg_trainer::run_config(dir).with_context(|| {
        format!(
            "{}: its {what} config does not parse as today's Config; it is left as it is (list it as an external run, or move it away)",
            dir.display()
        )
    })?;
    same_config(dir, &found, planned, "run")
}

/// Refuses a `kind` run in `dir` whose config `found` differs from
/// `planned`, naming the keys that differ.
fn same_config(dir: &Path, found: &Config, planned: &Config, kind: &str) -> Result<()> {
    if json_hash(found)? != json_hash(planned)? {
        let diff = differing_keys(
            &serde_json::to_value(found)?,
            &serde_json::to_value(planned)?,
        );
        bail!(
            "{} holds a {kind} whose config differs from the plan ({}); refusing to overwrite it (move it away, or plan a study that matches it)",
            dir.display(),
            diff.join("; ")
        );
    }
    Ok(())
}

/// The state of the run folder `dir` against the planned config.
pub fn inspect(dir: &Path, planned: &Config) -> Result<State> {
    if let Some(s) = completed_summary(dir) {
        // A finished run: its config.json is the config it trained with.
        let p = dir.join(files::CONFIG);
        let text = std::fs::read_to_string(&p)
            .with_context(|| format!("{}: a summary.json but no config.json", dir.display()))?;
        let found: Config = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: config.json does not parse as today's Config (made under older config keys?); it is left as it is — list it as an external run",
                p.display()
            )
        })?;
        same_config(dir, &found, planned, "finished run")?;
        return Ok(State::Complete(Box::new(s)));
    }
    let ck = dir.join(files::CHECKPOINT);
    if ck.is_file() {
        check_config(dir, planned, "checkpoint's")?;
        let c = rsddpg_trainer::checkpoint::Checkpoint::read(&ck)
            .with_context(|| format!("reading {}", ck.display()))?;
        let episode = c.header.get("episode").and_then(Value::as_u64).unwrap_or(0) as usize;
        return Ok(State::Resumable { episode });
    }
    if dir.join(files::CONFIG).is_file() {
        check_config(dir, planned, "config.json")?;
        return Ok(State::Fresh);
    }
    // No config: the folder must hold nothing of a run.
    if let Ok(rd) = std::fs::read_dir(dir) {
        let foreign: Vec<String> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != LOCK_FILE)
            .collect();
        if !foreign.is_empty() {
            bail!(
                "{} holds files but no config.json ({}); refusing to train over them",
                dir.display(),
                foreign.join(", ")
            );
        }
    }
    Ok(State::Fresh)
}

/// Who holds a lock.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LockInfo {
    /// Process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
}

/// A held lock; removed on drop.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
}

impl Lock {
    /// The heartbeat: sets the lock file's modification time to now.
    pub fn touch(&self) {
        if let Ok(f) = std::fs::OpenOptions::new().append(true).open(&self.path) {
            let _ = f.set_modified(std::time::SystemTime::now());
        }
    }
}

/// Seconds since the file at `path` was last modified.
fn age_seconds(path: &Path) -> Option<f64> {
    let m = std::fs::metadata(path).ok()?.modified().ok()?;
    Some(
        std::time::SystemTime::now()
            .duration_since(m)
            .map_or(0.0, |d| d.as_secs_f64()),
    )
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn pid_alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Takes the lock of run folder `dir` (created if needed). A stale lock (a
/// dead pid on this host, or untouched for `stale_after` seconds) is taken
/// over; `force` takes over any lock.
pub fn lock(dir: &Path, force: bool, stale_after: f64) -> Result<Lock> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(LOCK_FILE);
    let me = LockInfo {
        pid: std::process::id(),
        host: host_name(),
    };
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                f.write_all(serde_json::to_string(&me)?.as_bytes())
                    .and_then(|_| f.write_all(b"\n"))
                    .with_context(|| format!("writing {}", path.display()))?;
                return Ok(Lock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let holder: Option<LockInfo> = std::fs::read_to_string(&path)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
                let age = age_seconds(&path).unwrap_or(0.0);
                let stale = age > stale_after
                    || match &holder {
                        Some(h) => h.host == me.host && !pid_alive(h.pid),
                        // Unreadable: a writer that died between create and
                        // write, or one still writing.
                        None => false,
                    };
                if force || stale {
                    eprintln!(
                        "{}: taking over a {} lock ({})",
                        dir.display(),
                        if stale { "stale" } else { "forced" },
                        holder.map_or("unreadable".into(), |h| format!(
                            "pid {} on {}",
                            h.pid, h.host
                        ))
                    );
                    std::fs::remove_file(&path)
                        .with_context(|| format!("removing {}", path.display()))?;
                    continue;
                }
                bail!(
                    "{} is locked by {} (another runner is training this job; its lock was touched {age:.0} s ago); if that process is gone, re-run with --force-unlock",
                    dir.display(),
                    holder.map_or("an unreadable lock file".into(), |h| format!(
                        "pid {} on host {}",
                        h.pid, h.host
                    )),
                );
            }
            Err(e) => return Err(e).with_context(|| format!("creating {}", path.display())),
        }
    }
    bail!("{}: could not take the lock", dir.display())
}

/// What only the runner does with a [`JobRecord`]: write it, start and end
/// attempts.
pub trait RecordWrite {
    /// Writes the record (only the lock holder does).
    fn save(&self, study: &Path) -> Result<()>;
    /// Starts an attempt.
    fn begin(&mut self, from_episode: usize);
    /// Ends the last attempt.
    fn end(&mut self, outcome: &str);
}

impl RecordWrite for JobRecord {
    fn save(&self, study: &Path) -> Result<()> {
        let p = Self::path(study, &self.variant, self.seed);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
        }
        let mut text = serde_json::to_vec_pretty(self)?;
        text.push(b'\n');
        rsddpg_trainer::checkpoint::atomic_write(&p, &text)
            .with_context(|| format!("writing {}", p.display()))
    }

    fn begin(&mut self, from_episode: usize) {
        self.attempts.push(Attempt {
            host: host_name(),
            pid: std::process::id(),
            start_unix: unix_now(),
            end_unix: None,
            from_episode,
            outcome: "running".into(),
        });
    }

    fn end(&mut self, outcome: &str) {
        if let Some(a) = self.attempts.last_mut() {
            a.end_unix = Some(unix_now());
            a.outcome = outcome.into();
        }
    }
}
