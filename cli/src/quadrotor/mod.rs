//! The quadrotor's extension of the commands ([`crate::extension`]): the
//! scenarios of docs/spec.md §4 in `evaluate`, its inertia grid in `sweep`,
//! PD and the cascade as baselines, its study report, and `rsddpg
//! reproduce` (the paper's figures and REPORT.md). The plant's own
//! code (its scenarios, figures, report) is the `rsddpg-quadrotor` crate;
//! this module is what the command line adds on top.

pub mod evaluate;
pub mod reproduce;
pub mod study;
pub mod sweep;

use anyhow::{bail, Result};
use rsddpg_controller::{Controller, NamedLaw};
use rsddpg_task::Task;

use crate::extension::Extension;
use crate::study::plan::{Evaluation, Plan};
use crate::task::Loaded;

/// The quadrotor extension (`"extension": "quadrotor"`).
#[derive(Debug)]
pub struct Quadrotor;

impl Extension for Quadrotor {
    fn name(&self) -> &'static str {
        rsddpg_quadrotor::plant::EXTENSION
    }

    fn serves(&self, task: &Task) -> Result<(), String> {
        rsddpg_quadrotor::plant::serves(task)
    }

    fn baseline(&self, word: &str) -> Option<Box<dyn Controller + Send>> {
        NamedLaw::from_name(word).map(NamedLaw::controller)
    }

    fn plant_io(&self) -> (Vec<String>, Vec<String>) {
        let spec = rsddpg_quadrotor::plant::env_spec();
        (spec.obs, spec.act)
    }

    fn evaluate(&self, args: &crate::evaluate::Args, loaded: &Loaded) -> Result<()> {
        if args.randomized {
            bail!(
                "--randomized is the generic task's Monte Carlo; the quadrotor's uncertainty has its own scenarios (inertia, deployment)"
            );
        }
        evaluate::run(args, loaded)
    }

    fn sweep(&self, args: &crate::sweep::Args, loaded: &Loaded) -> Result<()> {
        sweep::run(args, loaded)
    }

    fn check_study(&self, ev: &Evaluation) -> Result<()> {
        if ev.randomized {
            bail!(
                "evaluation randomized is a generic task's; the quadrotor's uncertainty has its own evaluations (inertia_draws, deployment)"
            );
        }
        Ok(())
    }

    fn summarize_study(
        &self,
        args: &crate::study::summarize::Args,
        plan: &Plan,
        loaded: &Loaded,
        command: &str,
    ) -> Result<()> {
        study::summarize(args, plan, loaded, command)
    }
}
