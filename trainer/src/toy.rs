//! A toy environment for tests and examples: the 1-D double integrator
//! ẍ = u (|u| ≤ 1), observed as (x, v), through the same [`Env`] trait as
//! the FMU. Its "angle" is the position and its "rate" the velocity, so the
//! rewards and settling metrics of [`crate::task`] apply unchanged.

use rsddpg_harness::Env;

/// Never fails.
#[derive(Debug, thiserror::Error)]
#[error("double integrator: {0}")]
pub struct ToyError(String);

/// x⁺ = x + v·dt + ½u·dt², v⁺ = v + u·dt (exact for a held u).
#[derive(Debug, Clone)]
pub struct DoubleIntegrator {
    /// Control step, s.
    pub dt: f64,
    x: f64,
    v: f64,
}

impl DoubleIntegrator {
    /// A double integrator with control step `dt`.
    pub fn new(dt: f64) -> Self {
        DoubleIntegrator { dt, x: 0.0, v: 0.0 }
    }
}

impl Default for DoubleIntegrator {
    fn default() -> Self {
        Self::new(0.05)
    }
}

impl Env for DoubleIntegrator {
    type Error = ToyError;

    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        self.dt
    }

    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), ToyError> {
        if x0.len() != 2 || obs.len() != 2 {
            return Err(ToyError(format!(
                "expected 2 values, got x0 {} / obs {}",
                x0.len(),
                obs.len()
            )));
        }
        if let Some((name, _)) = params.first() {
            return Err(ToyError(format!("no parameter {name:?}")));
        }
        (self.x, self.v) = (x0[0], x0[1]);
        obs.copy_from_slice(&[self.x, self.v]);
        Ok(())
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), ToyError> {
        let u = action.first().copied().unwrap_or(0.0).clamp(-1.0, 1.0);
        let dt = self.dt;
        self.x += self.v * dt + 0.5 * u * dt * dt;
        self.v += u * dt;
        obs.copy_from_slice(&[self.x, self.v]);
        Ok(())
    }

    fn state(&mut self, out: &mut [f64]) -> Result<(), ToyError> {
        if out.len() != 2 {
            return Err(ToyError(format!(
                "expected 2 state slots, got {}",
                out.len()
            )));
        }
        out.copy_from_slice(&[self.x, self.v]);
        Ok(())
    }
}
