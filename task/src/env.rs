//! [`TaskEnv`]: a task file's MDP over any [`Env`] (an [`rsddpg_harness::FmuEnv`]
//! built from [`Task::env_spec`]), so that the trainer and the evaluation,
//! which only know `Env`, serve any task.
//!
//! - `reset(x0)`: x0 = [initial-state parameters…, drawn setpoints…]
//!   ([`crate::taskfile`]); the inner environment starts from the first part.
//! - the observation: [`TaskIo::observe_full`] of the inner environment's
//!   observed outputs and the episode's setpoints, then the task's
//!   integral-of-error observations (what the controller FMU computes from
//!   the same values: one implementation).
//! - `step(a)`: a ∈ [−1, 1] per action, [`TaskIo::actuate`]d onto the
//!   FMU input's range.
//! - `state()`: [tracked errors…, rates…] of the TRUE outputs; the first
//!   [`Env::error_dim`] values are the errors.
//! - `terminated()`: after a step, whether a `termination` bound of the task
//!   is violated (the true value of a tracked variable or rate, or an
//!   observed output as measured, outside its range or not finite).
//!
//! For a task with setpoints 0 and actions in [−1, 1] every value is
//! exactly the inner environment's: x − 0.0 is x, and the identity action
//! map does no arithmetic.

use rsddpg_controller::io::{wrap_angle, IntegralState, TaskIo};
use rsddpg_harness::{Env, ParamInfo};

use crate::taskfile::{Task, TermSource};

/// A task's MDP over the environment `E` (module docs).
#[derive(Debug)]
pub struct TaskEnv<E> {
    inner: E,
    io: TaskIo,
    /// Number of initial-state parameters (the first part of x0).
    n_init: usize,
    /// The target each drawn setpoint of x0 sets, in x0 order.
    drawn: Vec<usize>,
    /// The episode's setpoint per target.
    setpoints: Vec<f64>,
    /// Whether target i's error is wrapped.
    wrap: Vec<bool>,
    raw: Vec<f64>,
    u: Vec<f64>,
    /// The termination bounds (source, lo, hi).
    bounds: Vec<(TermSource, f64, f64)>,
    /// The inner true state, read for bounds on state variables.
    inner_state: Vec<f64>,
    /// `inner_state` holds the state after the last step (read for a
    /// bound): `state()` serves it instead of reading the plant again.
    inner_state_fresh: bool,
    /// The last step violated a bound.
    terminal: bool,
    /// The integral-of-error observations' state ([`TaskIo::observe_full`]).
    integral: IntegralState,
}

impl<E: Env> TaskEnv<E> {
    /// Wraps `inner` (built from `task.env_spec()`) as `task`'s MDP.
    pub fn new(task: &Task, inner: E) -> Self {
        let io = task.io();
        let setpoints = io.setpoints.iter().map(|s| s.start).collect();
        let bounds = task
            .termination_sources()
            .into_iter()
            .flatten()
            .map(|(src, [lo, hi])| (src, lo, hi))
            .collect();
        TaskEnv {
            bounds,
            inner_state: vec![0.0; inner.state_dim()],
            inner_state_fresh: false,
            terminal: false,
            raw: vec![0.0; inner.obs_dim()],
            u: vec![0.0; io.outputs.len()],
            n_init: task.initial.len(),
            drawn: task.drawn_targets().map(|(i, _, _)| i).collect(),
            wrap: task.targets.iter().map(|t| t.wrap).collect(),
            setpoints,
            integral: IntegralState::new(&io),
            io,
            inner,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }

    /// The task's controller side (observation and action maps).
    pub fn io(&self) -> &TaskIo {
        &self.io
    }

    /// The episode's setpoints, in target order.
    pub fn setpoints(&self) -> &[f64] {
        &self.setpoints
    }

    /// The physical command of the last step (after [`TaskIo::actuate`]).
    pub fn command(&self) -> &[f64] {
        &self.u
    }
}

impl<E: Env> Env for TaskEnv<E> {
    type Error = E::Error;

    fn obs_dim(&self) -> usize {
        self.io.obs_dim()
    }

    fn act_dim(&self) -> usize {
        self.io.outputs.len()
    }

    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    fn x0_dim(&self) -> usize {
        self.n_init + self.drawn.len()
    }

    fn error_dim(&self) -> usize {
        self.setpoints.len()
    }

    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }

    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), Self::Error> {
        let n = self.n_init.min(x0.len());
        for (s, d) in self.io.setpoints.iter().zip(&mut self.setpoints) {
            *d = s.start;
        }
        for (&t, &v) in self.drawn.iter().zip(&x0[n..]) {
            self.setpoints[t] = v;
        }
        self.u.fill(0.0);
        self.terminal = false;
        self.inner_state_fresh = false;
        self.inner.reset(&x0[..n], params, &mut self.raw)?;
        self.integral.reset();
        self.io
            .observe_full(&mut self.integral, &self.raw, &self.setpoints, obs);
        Ok(())
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), Self::Error> {
        self.io.actuate(action, &mut self.u);
        self.inner.step(&self.u, &mut self.raw)?;
        self.integral.commit(action);
        self.io
            .observe_full(&mut self.integral, &self.raw, &self.setpoints, obs);
        self.inner_state_fresh = false;
        if !self.bounds.is_empty() {
            if self
                .bounds
                .iter()
                .any(|(s, _, _)| matches!(s, TermSource::State(_)))
            {
                self.inner.state(&mut self.inner_state)?;
                self.inner_state_fresh = true;
            }
            self.terminal = self.bounds.iter().any(|&(src, lo, hi)| {
                let v = match src {
                    TermSource::State(i) => self.inner_state[i],
                    TermSource::Obs(i) => self.raw[i],
                };
                !(lo..=hi).contains(&v)
            });
        }
        // The plant itself may end the episode (an FMI 3.0 FMU's
        // terminateSimulation).
        self.terminal |= self.inner.terminated();
        Ok(())
    }

    fn terminated(&self) -> bool {
        self.terminal
    }

    fn state(&mut self, out: &mut [f64]) -> Result<(), Self::Error> {
        if self.inner_state_fresh {
            out.copy_from_slice(&self.inner_state);
        } else {
            self.inner.state(out)?;
        }
        for ((x, sp), &w) in out.iter_mut().zip(&self.setpoints).zip(&self.wrap) {
            *x -= sp;
            if w {
                *x = wrap_angle(*x);
            }
        }
        Ok(())
    }

    fn param_info(&self, name: &str) -> Result<ParamInfo, String> {
        self.inner.param_info(name)
    }
}
