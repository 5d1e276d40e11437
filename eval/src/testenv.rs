//! A small pure-Rust stand-in plant for tests: [`TrackPlant`], a
//! one-axis setpoint task behind `Env`.

use rsddpg_harness::Env;

/// Why the tracking plant refused a reset.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A parameter the plant does not have.
    #[error("unknown parameter {0:?}")]
    UnknownParameter(String),
    /// An `x0` of the wrong length.
    #[error("x0 has {0} values, the plant takes 3 (p0, v0, r)")]
    X0(usize),
}

/// A one-axis position servo for the generic task evaluation's tests
/// ([`crate::task`]), shaped like rsddpg-task's `TaskEnv`: a double
/// integrator p̈ = a_max·clamp(u, −1, 1) stepped exactly (zero-order hold:
/// p += v·dt + a·dt²/2, v += a·dt), tracking a setpoint r.
///
/// - `x0` = [p0, v0, r]: the initial-state values, then the setpoint
///   (`x0_dim()` = 3);
/// - observation [p − r + obs_offset, v] (`obs_offset` a parameter, 0 by
///   default: a sensor bias the true state does not have);
/// - state [p − r, v]: one tracked error, one rate (`error_dim()` = 1);
/// - parameters `a_max` (m/s² at |u| = 1) and `obs_offset` (m).
#[derive(Debug, Clone)]
pub struct TrackPlant {
    dt: f64,
    a_max_default: f64,
    a_max: f64,
    obs_offset: f64,
    p: f64,
    v: f64,
    r: f64,
}

impl TrackPlant {
    /// A plant with control step `dt` (s) and default `a_max`.
    pub fn new(dt: f64, a_max: f64) -> Self {
        Self {
            dt,
            a_max_default: a_max,
            a_max,
            obs_offset: 0.0,
            p: 0.0,
            v: 0.0,
            r: 0.0,
        }
    }

    fn observe(&self, obs: &mut [f64]) {
        obs[0] = self.p - self.r + self.obs_offset;
        obs[1] = self.v;
    }
}

impl Default for TrackPlant {
    /// dt = 0.01 s, a_max = 1.
    fn default() -> Self {
        Self::new(0.01, 1.0)
    }
}

impl Env for TrackPlant {
    type Error = TrackError;

    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn x0_dim(&self) -> usize {
        3
    }
    fn error_dim(&self) -> usize {
        1
    }

    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), TrackError> {
        let &[p0, v0, r] = x0 else {
            return Err(TrackError::X0(x0.len()));
        };
        self.a_max = self.a_max_default;
        self.obs_offset = 0.0;
        for &(name, v) in params {
            match name {
                "a_max" => self.a_max = v,
                "obs_offset" => self.obs_offset = v,
                other => return Err(TrackError::UnknownParameter(other.into())),
            }
        }
        (self.p, self.v, self.r) = (p0, v0, r);
        self.observe(obs);
        Ok(())
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), TrackError> {
        let a = self.a_max * action[0].clamp(-1.0, 1.0);
        let h = self.dt;
        self.p += self.v * h + 0.5 * a * h * h;
        self.v += a * h;
        self.observe(obs);
        Ok(())
    }

    fn state(&mut self, out: &mut [f64]) -> Result<(), TrackError> {
        out[0] = self.p - self.r;
        out[1] = self.v;
        Ok(())
    }
}
