//! A small pure-Rust stand-in for the QuadrotorAttitude FMU in tests:
//! [`ToyPlant`].
//!
//! [`ToyPlant`] has the same variables, parameters and units as the FMU
//! (SPEC §1), simpler physics: Euler's rigid-body equations for the rates,
//! but small-angle kinematics (η̇ = ω) and explicit Euler integration on 4 sub-steps. The
//! real loop's parameters exist too, coarser: `actuator_dead_time` in whole
//! communication steps (rounded), `actuator_time_constant` exact per
//! sub-step, Gaussian sensor noise (`sensor_noise_angle`, `_rate`, `_seed`)
//! drawn once per step on the observation only (the state stays true). It is
//! good enough to exercise the runner, the scenarios and the tables; every
//! number that is reported comes from the FMU, never from these.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsddpg_harness::Env;

use crate::runner::Plant;

/// Why the toy plant refused a reset.
#[derive(Debug, thiserror::Error)]
pub enum ToyError {
    /// A parameter name the FMU does not have.
    #[error("unknown parameter {0:?}")]
    UnknownParameter(String),
    /// A parameter value out of range.
    #[error("parameter {0} = {1} is out of range")]
    OutOfRange(String, f64),
}

/// The stand-in plant; see the module doc.
#[derive(Debug, Clone)]
pub struct ToyPlant {
    x: [f64; 6],
    t: f64,
    inertia: [f64; 3],
    tau_max: [f64; 3],
    mode: i64,
    std: f64,
    start: f64,
    amplitude: f64,
    frequency: f64,
    rng: ChaCha8Rng,
    held: [f64; 3],
    tau: [f64; 3],
    /// Commands not yet applied (dead time), oldest first.
    pipe: std::collections::VecDeque<[f64; 3]>,
    dead_steps: usize,
    lag: f64,
    a: [f64; 3],
    noise: [f64; 2],
    noise_rng: ChaCha8Rng,
}

impl Default for ToyPlant {
    fn default() -> Self {
        Self {
            x: [0.0; 6],
            t: 0.0,
            inertia: [7.5e-3, 7.5e-3, 1.3e-2],
            tau_max: [0.2, 0.2, 0.1],
            mode: 0,
            std: 0.1,
            start: 0.0,
            amplitude: 1.0,
            frequency: 1.0,
            rng: ChaCha8Rng::seed_from_u64(0),
            held: [0.0; 3],
            tau: [0.0; 3],
            pipe: Default::default(),
            dead_steps: 0,
            lag: 0.0,
            a: [0.0; 3],
            noise: [0.0; 2],
            noise_rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl ToyPlant {
    /// The observation: the state plus the sensor noise.
    fn observe(&mut self, obs: &mut [f64]) {
        for (i, o) in obs.iter_mut().enumerate() {
            let sigma = self.noise[i / 3];
            *o = self.x[i];
            if sigma > 0.0 {
                // Box–Muller.
                let (u1, u2): (f64, f64) = (self.noise_rng.gen(), self.noise_rng.gen());
                let z = (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                *o += sigma * z;
            }
        }
    }

    fn disturbance(&self, t: f64) -> [f64; 3] {
        if t < self.start {
            return [0.0; 3];
        }
        match self.mode {
            1 => self.held,
            2 => {
                [self.amplitude
                    * (2.0 * std::f64::consts::PI * self.frequency * (t - self.start)).sin();
                    3]
            }
            _ => [0.0; 3],
        }
    }
}

impl Env for ToyPlant {
    type Error = ToyError;

    fn obs_dim(&self) -> usize {
        6
    }
    fn act_dim(&self) -> usize {
        3
    }
    fn dt(&self) -> f64 {
        0.01
    }

    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), ToyError> {
        *self = Self::default();
        for &(name, v) in params {
            let positive = |v: f64| {
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(ToyError::OutOfRange(name.into(), v))
                }
            };
            match name {
                "Ixx" => self.inertia[0] = positive(v)?,
                "Iyy" => self.inertia[1] = positive(v)?,
                "Izz" => self.inertia[2] = positive(v)?,
                "tau_max_x" => self.tau_max[0] = v,
                "tau_max_y" => self.tau_max[1] = v,
                "tau_max_z" => self.tau_max[2] = v,
                "disturbance_mode" => self.mode = v as i64,
                "disturbance_std" => self.std = v,
                "disturbance_seed" => self.rng = ChaCha8Rng::seed_from_u64(v as u64),
                "disturbance_start" => self.start = v,
                "periodic_amplitude" => self.amplitude = v,
                "periodic_frequency" => self.frequency = v,
                "actuator_dead_time" if (0.0..=0.5).contains(&v) => {
                    self.dead_steps = (v / 0.01).round() as usize
                }
                "actuator_time_constant" if (0.0..=1.0).contains(&v) => self.lag = v,
                "sensor_noise_angle" if (0.0..=1.0).contains(&v) => self.noise[0] = v,
                "sensor_noise_rate" if (0.0..=10.0).contains(&v) => self.noise[1] = v,
                "sensor_noise_seed" => self.noise_rng = ChaCha8Rng::seed_from_u64(v as u64),
                "actuator_dead_time"
                | "actuator_time_constant"
                | "sensor_noise_angle"
                | "sensor_noise_rate" => return Err(ToyError::OutOfRange(name.into(), v)),
                "disturbance_hold" | "internal_step" | "sensor_noise_hold" => {}
                other => return Err(ToyError::UnknownParameter(other.into())),
            }
        }
        self.x.copy_from_slice(x0);
        self.observe(obs);
        Ok(())
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), ToyError> {
        let n = 4;
        let h = self.dt() / n as f64;
        if self.mode == 1 {
            for d in &mut self.held {
                *d = self.std * (self.rng.gen::<f64>() * 2.0 - 1.0) * 3f64.sqrt();
            }
        }
        let u: [f64; 3] = std::array::from_fn(|i| action[i].clamp(-1.0, 1.0));
        self.pipe.push_back(u);
        let ud = if self.pipe.len() > self.dead_steps {
            self.pipe.pop_front().expect("a command")
        } else {
            [0.0; 3]
        };
        for _ in 0..n {
            let d = self.disturbance(self.t);
            let decay = if self.lag > 0.0 {
                (-h / self.lag).exp()
            } else {
                0.0
            };
            for (a, ud) in self.a.iter_mut().zip(ud) {
                *a = ud + (*a - ud) * decay;
            }
            let [ixx, iyy, izz] = self.inertia;
            let [_, _, _, p, q, r] = self.x;
            self.tau = std::array::from_fn(|i| self.tau_max[i] * (self.a[i] + d[i]));
            let dp = ((iyy - izz) * q * r + self.tau[0]) / ixx;
            let dq = ((izz - ixx) * p * r + self.tau[1]) / iyy;
            let dr = ((ixx - iyy) * p * q + self.tau[2]) / izz;
            self.x[3] += h * dp;
            self.x[4] += h * dq;
            self.x[5] += h * dr;
            for i in 0..3 {
                self.x[i] += h * self.x[i + 3];
            }
            self.t += h;
        }
        self.observe(obs);
        Ok(())
    }

    fn state(&mut self, out: &mut [f64]) -> Result<(), ToyError> {
        out.copy_from_slice(&self.x);
        Ok(())
    }
}

impl Plant for ToyPlant {
    fn torque(&mut self, tau: &mut [f64; 3]) -> Result<(), ToyError> {
        *tau = self.tau;
        Ok(())
    }
}
