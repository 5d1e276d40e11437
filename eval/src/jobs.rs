//! The study runner's per-job records: `DIR/jobs/<variant>/seed<k>.json`,
//! outside the run folders (wall clock and host never enter a run folder).
//! `rsddpg study run` writes them; `study summarize` and the reproduction
//! report read the training wall time from them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The records' folder, under a study (or results) folder.
pub const JOBS_DIR: &str = "jobs";

/// One attempt at a job.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Attempt {
    /// Host name.
    pub host: String,
    /// Process id.
    pub pid: u32,
    /// Start, s since the Unix epoch.
    pub start_unix: f64,
    /// End, s since the Unix epoch (None: still running, or killed).
    pub end_unix: Option<f64>,
    /// Episodes already in the folder when the attempt started.
    pub from_episode: usize,
    /// `running`, `completed`, `stopped` or `failed: …`.
    pub outcome: String,
}

/// `DIR/jobs/<variant>/seed<k>.json`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct JobRecord {
    /// Variant.
    pub variant: String,
    /// Seed.
    pub seed: u64,
    /// Every attempt, oldest first.
    pub attempts: Vec<Attempt>,
}

impl JobRecord {
    /// The record's path.
    pub fn path(study: &Path, variant: &str, seed: u64) -> PathBuf {
        study
            .join(JOBS_DIR)
            .join(variant)
            .join(format!("seed{seed}.json"))
    }

    /// Reads the record (empty if none).
    pub fn load(study: &Path, variant: &str, seed: u64) -> JobRecord {
        std::fs::read_to_string(Self::path(study, variant, seed))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_else(|| JobRecord {
                variant: variant.into(),
                seed,
                attempts: Vec::new(),
            })
    }

    /// Training wall time: the sum over attempts that ended (a killed
    /// attempt has no end and is not counted), s; None without any.
    pub fn wall_seconds(&self) -> Option<f64> {
        let ended: Vec<f64> = self
            .attempts
            .iter()
            .filter(|a| a.outcome != "skipped")
            .filter_map(|a| a.end_unix.map(|e| e - a.start_unix))
            .collect();
        (!ended.is_empty()).then(|| ended.iter().sum())
    }
}
