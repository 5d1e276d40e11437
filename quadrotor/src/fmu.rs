//! The QuadrotorAttitude FMU as a [`Plant`]: an [`FmuEnv`] with
//! [`crate::plant::env_spec`] that also reads the applied torque (tau_x..tau_z).

use rsddpg_harness::{Env, Fmu, FmuEnv};

use crate::runner::{run_all, ControllerSource, Plant, RunResult};
use crate::scenario::{Scenario, ScenarioOptions};
use crate::summary::Summary;
use crate::EvalError;

/// The torque outputs of the plant (SPEC §1), N·m: the task crate's.
pub use crate::plant::TORQUE as TORQUE_OUTPUTS;

/// One instance of the FMU, observed and actuated as in SPEC §2.
#[derive(Debug)]
pub struct FmuPlant {
    env: FmuEnv,
    tau_vr: Vec<u32>,
}

impl FmuPlant {
    /// Instantiates the (already opened) FMU.
    pub fn new(fmu: &Fmu) -> Result<Self, EvalError> {
        let env = FmuEnv::new(fmu, crate::plant::env_spec()).map_err(EvalError::env)?;
        let tau_vr = env.resolve(&TORQUE_OUTPUTS).map_err(EvalError::env)?;
        Ok(Self { env, tau_vr })
    }

    /// Opens a .fmu file (see [`Fmu::open`]).
    pub fn open_fmu(path: &std::path::Path) -> Result<Fmu, EvalError> {
        Fmu::open(path).map_err(EvalError::env)
    }
}

impl Env for FmuPlant {
    type Error = rsddpg_harness::Error;

    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.env.act_dim()
    }
    fn dt(&self) -> f64 {
        self.env.dt()
    }
    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), Self::Error> {
        self.env.reset(x0, params, obs)
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), Self::Error> {
        self.env.step(action, obs)
    }
    fn state_dim(&self) -> usize {
        self.env.state_dim()
    }
    fn state(&mut self, out: &mut [f64]) -> Result<(), Self::Error> {
        self.env.state(out)
    }
}

impl Plant for FmuPlant {
    fn torque(&mut self, tau: &mut [f64; 3]) -> Result<(), Self::Error> {
        self.env.read_real(&self.tau_vr, tau)
    }
}

/// Runs one scenario of one controller through the FMU, `workers` plants
/// in parallel (0: one per rayon thread), recording the traces of the runs
/// for which `record(index)` holds.
pub fn evaluate(
    fmu: &Fmu,
    ctrl: &ControllerSource,
    scenario: Scenario,
    opts: &ScenarioOptions,
    workers: usize,
    record: &(dyn Fn(usize) -> bool + Sync),
) -> Result<(Summary, Vec<RunResult>), EvalError> {
    let plan = scenario.plan(opts)?;
    let results = run_all(
        &plan.specs,
        &plan.episode,
        workers,
        record,
        || FmuPlant::new(fmu),
        || Ok(ctrl.build()),
    )?;
    let summary = Summary::new(&plan, &ctrl.name(), opts.seed, &opts.overrides, &results);
    Ok((summary, results))
}
