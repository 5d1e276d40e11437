//! [`FmuEnv`]: the [`Env`] of training and evaluation, backed by one FMU
//! instance.
//!
//! What the environment observes, actuates and initialises is data
//! ([`EnvSpec`]), so any Co-Simulation FMU with Real variables can serve; a
//! task file gives it (`rsddpg_task::Task::env_spec`).
//!
//! An episode reset is fmi2Reset → fmi2SetupExperiment → the initial-state
//! parameters and the overrides → fmi2EnterInitializationMode →
//! fmi2ExitInitializationMode. fmi2Reset returns every variable to its
//! model-description start value, so an override lasts exactly one episode.
//! (An FMU-state restore is cheaper still but cannot change fixed parameters
//! such as the initial state; see [`FmuEnv::snapshot`] / [`FmuEnv::restore`]
//! for branching from a saved point.)
//!
//! Invariant: `step` does not allocate; all value references are resolved in
//! [`FmuEnv::new`]. Communication point k is at `k as f64 * dt` (no
//! accumulated drift), as fmpy computes it.

use crate::env::{Env, ParamInfo};
use crate::error::{Error, Result};
use crate::fmu::Fmu;
use crate::instance::{FmuState, Instance};
use crate::model_description::{Causality, VarType};

/// Which variables an [`FmuEnv`] observes, actuates and initialises.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// Observed Real variables, in observation order: what a controller
    /// sees (e.g. a plant's measured outputs).
    pub obs: Vec<String>,
    /// The true-state Real variables a task scores ([`Env::state`]), in
    /// order; empty = the observation is the state.
    pub state: Vec<String>,
    /// Actuated Real inputs, in action order.
    pub act: Vec<String>,
    /// Real parameters that receive `x0` at reset, in `x0` order (empty
    /// when the FMU's start state is used; any number: a task's initial
    /// state need not be its observation).
    pub x0_params: Vec<String>,
    /// Control (communication) step, s.
    pub dt: f64,
}

/// A saved point of an episode (FMU state plus the step counter).
#[derive(Debug)]
pub struct EnvSnapshot {
    state: FmuState,
    steps: u64,
}

/// An [`Env`] over one FMU instance. `Send`: run one per thread, sharing
/// the [`Fmu`] (which is `Clone` + `Sync`).
#[derive(Debug)]
pub struct FmuEnv {
    inst: Instance,
    spec: EnvSpec,
    obs_vr: Vec<u32>,
    act_vr: Vec<u32>,
    x0_vr: Vec<u32>,
    /// The true state's value references (= `obs_vr` when the spec names none).
    state_vr: Vec<u32>,
    steps: u64,
    /// Never initialised yet: the first reset skips fmi2Reset.
    fresh: bool,
    /// An episode is running (reset succeeded, no step failed since).
    running: bool,
    /// Snapshots alive: while any is, fmi2DoStep is told that the state may
    /// be set back (noSetFMUStatePriorToCurrentPoint = false).
    snapshots: usize,
}

fn real_vrs(inst: &Instance, names: &[String], role: &str) -> Result<Vec<u32>> {
    names
        .iter()
        .map(|n| {
            let v = inst.variable(n)?;
            if v.ty != VarType::Real {
                return Err(Error::WrongType {
                    name: n.clone(),
                    message: format!("is {:?}; {role} variables must be Real", v.ty),
                });
            }
            Ok(v.value_reference)
        })
        .collect()
}

impl FmuEnv {
    /// Instantiates `fmu` (instance name = its model name) for `spec`.
    pub fn new(fmu: &Fmu, spec: EnvSpec) -> Result<Self> {
        let name = fmu.model_description().model_name.clone();
        Self::with_instance(Instance::new(fmu, &name)?, spec)
    }

    /// Wraps a freshly instantiated instance.
    pub fn with_instance(inst: Instance, spec: EnvSpec) -> Result<Self> {
        if !(spec.dt > 0.0 && spec.dt.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "dt must be positive and finite, got {}",
                spec.dt
            )));
        }
        let obs_vr = real_vrs(&inst, &spec.obs, "observed")?;
        let act_vr = real_vrs(&inst, &spec.act, "action")?;
        let x0_vr = real_vrs(&inst, &spec.x0_params, "initial-state")?;
        let state_vr = if spec.state.is_empty() {
            obs_vr.clone()
        } else {
            real_vrs(&inst, &spec.state, "state")?
        };
        Ok(Self {
            inst,
            spec,
            obs_vr,
            act_vr,
            x0_vr,
            state_vr,
            steps: 0,
            fresh: true,
            running: false,
            snapshots: 0,
        })
    }

    /// The spec this environment was built from.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The underlying instance (e.g. to read other variables by name).
    pub fn instance(&self) -> &Instance {
        &self.inst
    }

    /// The underlying instance, mutably. Stepping it directly desynchronises
    /// the environment's clock: use for reads and tunable writes.
    pub fn instance_mut(&mut self) -> &mut Instance {
        &mut self.inst
    }

    /// Current simulation time, s (`steps · dt`).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.spec.dt
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Value references of Real variables (to read them each step with
    /// [`FmuEnv::read_real`] without a name lookup), e.g. tau_x..tau_z.
    pub fn resolve(&self, names: &[&str]) -> Result<Vec<u32>> {
        let owned: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        real_vrs(&self.inst, &owned, "read")
    }

    /// Reads Real variables by value reference (no allocation).
    pub fn read_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        self.inst.get_real(vrs, out)
    }

    /// Saves the current point of the episode (fmi2GetFMUstate).
    pub fn snapshot(&mut self) -> Result<EnvSnapshot> {
        let state = self.inst.get_fmu_state()?;
        self.snapshots += 1;
        Ok(EnvSnapshot {
            state,
            steps: self.steps,
        })
    }

    /// Returns to a saved point (fmi2SetFMUstate) and writes its observation.
    pub fn restore(&mut self, snap: &EnvSnapshot, obs: &mut [f64]) -> Result<()> {
        self.inst.set_fmu_state(&snap.state)?;
        self.steps = snap.steps;
        self.running = true;
        self.inst.get_real(&self.obs_vr, obs)
    }

    /// Frees a snapshot's FMU state now (otherwise when the env is dropped).
    pub fn free_snapshot(&mut self, snap: EnvSnapshot) -> Result<()> {
        self.snapshots = self.snapshots.saturating_sub(1);
        self.inst.free_fmu_state(snap.state)
    }

    fn try_reset(&mut self, x0: &[f64], params: &[(&str, f64)], obs: &mut [f64]) -> Result<()> {
        if !self.fresh {
            self.inst.reset()?;
        }
        self.fresh = false;
        self.inst.setup_experiment(None, 0.0, None)?;
        if !self.x0_vr.is_empty() {
            self.inst.set_real(&self.x0_vr, x0)?;
        }
        for &(name, value) in params {
            self.inst.set_number(name, value)?;
        }
        self.inst.enter_initialization_mode()?;
        self.inst.exit_initialization_mode()?;
        self.steps = 0;
        self.inst.get_real(&self.obs_vr, obs)
    }
}

impl Env for FmuEnv {
    type Error = Error;

    fn obs_dim(&self) -> usize {
        self.obs_vr.len()
    }

    fn act_dim(&self) -> usize {
        self.act_vr.len()
    }

    fn state_dim(&self) -> usize {
        self.state_vr.len()
    }

    fn x0_dim(&self) -> usize {
        self.x0_vr.len()
    }

    fn state(&mut self, out: &mut [f64]) -> Result<()> {
        if out.len() != self.state_vr.len() {
            return Err(Error::InvalidArgument(format!(
                "state has {} slots, the spec has {} state variables",
                out.len(),
                self.state_vr.len()
            )));
        }
        self.inst.get_real(&self.state_vr, out)
    }

    fn dt(&self) -> f64 {
        self.spec.dt
    }

    fn reset(&mut self, x0: &[f64], params: &[(&str, f64)], obs: &mut [f64]) -> Result<()> {
        if x0.len() != self.x0_vr.len() {
            return Err(Error::InvalidArgument(format!(
                "x0 has {} values, the spec has {} initial-state parameters",
                x0.len(),
                self.x0_vr.len()
            )));
        }
        if obs.len() != self.obs_vr.len() {
            return Err(Error::InvalidArgument(format!(
                "obs has {} slots, the spec observes {} variables",
                obs.len(),
                self.obs_vr.len()
            )));
        }
        self.running = false;
        self.try_reset(x0, params, obs)?;
        self.running = true;
        Ok(())
    }

    /// A parameter of the model description (causality "parameter"),
    /// other than the initial-state parameters the episode sets itself.
    fn param_info(&self, name: &str) -> std::result::Result<ParamInfo, String> {
        let v = self.inst.variable(name).map_err(|e| e.to_string())?;
        let what = match v.causality {
            Causality::Parameter => None,
            Causality::CalculatedParameter => Some("a calculated parameter"),
            Causality::StructuralParameter => Some("a structural parameter"),
            Causality::Input => Some("an input"),
            Causality::Output => Some("an output"),
            Causality::Local => Some("a local variable"),
            Causality::Independent => Some("the independent variable"),
        };
        if let Some(what) = what {
            return Err(format!("{name:?} is {what}, not a parameter"));
        }
        if self.spec.x0_params.iter().any(|p| p == name) {
            return Err(format!(
                "{name:?} is part of the initial state, which each episode sets itself"
            ));
        }
        let real = match v.ty {
            VarType::Real => true,
            VarType::Integer | VarType::Enumeration | VarType::Boolean => false,
            VarType::String => return Err(format!("{name:?} is a String parameter")),
        };
        Ok(ParamInfo {
            real,
            start: v.start.as_ref().and_then(|s| s.as_f64()),
            min: v.min,
            max: v.max,
        })
    }

    /// An FMI 3.0 FMU asked to end the simulation in the last step
    /// (terminateSimulation): a true terminal state. (An FMI 2.0 FMU says it
    /// with fmi2Discard, which the step returns as an error.)
    fn terminated(&self) -> bool {
        self.inst.terminate_requested().is_some()
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<()> {
        if !self.running {
            return Err(Error::InvalidArgument(
                "step without a successful reset (call reset first)".into(),
            ));
        }
        self.running = false;
        self.inst.set_real(&self.act_vr, action)?;
        let t = self.steps as f64 * self.spec.dt;
        let t_next = (self.steps + 1) as f64 * self.spec.dt;
        self.inst.do_step(t, t_next - t, self.snapshots == 0)?;
        self.steps += 1;
        self.inst.get_real(&self.obs_vr, obs)?;
        self.running = true;
        Ok(())
    }
}
