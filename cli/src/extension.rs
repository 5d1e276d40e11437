//! What a plant extension adds to the generic commands.
//!
//! Every command reaches a plant through its task ([`crate::task::Loaded`]).
//! A task file may name an extension (`"extension": "NAME"`): a plant's own
//! scenarios, classical laws, sweep grid and study report, which the
//! commands then use where the generic task has only its Monte Carlo
//! starts. The generic commands know extensions only through this trait;
//! each lives in its own module (the quadrotor's: [`crate::quadrotor`]).

use anyhow::Result;
use rsddpg_controller::Controller;
use rsddpg_task::Task;

use crate::study::plan::{Evaluation, Plan};
use crate::task::Loaded;
use crate::{evaluate, study, sweep};

/// A plant extension (module docs).
pub trait Extension: Sync + std::fmt::Debug {
    /// The name a task file declares.
    fn name(&self) -> &'static str;

    /// Ok when the extension serves `task` (its plant's variables and
    /// scales), else why not.
    fn serves(&self, task: &Task) -> Result<(), String>;

    /// One of the extension's laws named among the task's `baselines`
    /// (None: not one of its).
    fn baseline(&self, word: &str) -> Option<Box<dyn Controller + Send>>;

    /// The FMU outputs and inputs the extension's own controllers (its laws,
    /// policy files without a task io) read and write as they are, not
    /// through the task's observation scaling.
    fn plant_io(&self) -> (Vec<String>, Vec<String>);

    /// `rsddpg evaluate` on the task: the extension's scenarios replace the
    /// generic Monte Carlo.
    fn evaluate(&self, args: &evaluate::Args, loaded: &Loaded) -> Result<()>;

    /// `rsddpg sweep` without `--param`: the extension's own grid.
    fn sweep(&self, args: &sweep::Args, loaded: &Loaded) -> Result<()>;

    /// The study evaluation keys the extension reads
    /// ([`Evaluation::extension_keys`]); an error for a key it does not
    /// take.
    fn check_study(&self, ev: &Evaluation) -> Result<()>;

    /// `rsddpg study summarize` of a study on the task.
    fn summarize_study(
        &self,
        args: &study::summarize::Args,
        plan: &Plan,
        loaded: &Loaded,
        command: &str,
    ) -> Result<()>;
}

/// Every extension the tool has.
pub static ALL: [&dyn Extension; 1] = [&crate::quadrotor::Quadrotor];

/// The extension a task declares, checked against the task: None when it
/// declares none; an error for an unknown name or a task the extension
/// does not serve.
pub fn of(task: &Task) -> Result<Option<&'static dyn Extension>, String> {
    let Some(name) = task.extension.as_deref() else {
        return Ok(None);
    };
    let Some(ext) = ALL.iter().find(|e| e.name() == name) else {
        let known: Vec<&str> = ALL.iter().map(|e| e.name()).collect();
        return Err(format!(
            "extension {name:?} is not one this tool has ({})",
            known.join(", ")
        ));
    };
    ext.serves(task).map_err(|e| {
        format!(
            "extension {name:?} does not serve this task: {e} (remove \"extension\" to run it as a generic task)"
        )
    })?;
    Ok(Some(*ext))
}
