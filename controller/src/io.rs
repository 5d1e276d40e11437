//! The controller side of a task file (PROVISIONAL minimal version; the
//! full module with validation and tests lands from the `io` branch).

use serde::{Deserialize, Serialize};

/// What a controller reads, the setpoints, and what it drives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskIo {
    /// Inputs, in observation order.
    pub inputs: Vec<IoInput>,
    /// Setpoints, in target order.
    pub setpoints: Vec<IoSetpoint>,
    /// Outputs, in action order.
    pub outputs: Vec<IoOutput>,
}

/// One controller input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoInput {
    /// The controller FMU's input name.
    pub name: String,
    /// The plant variable it reads.
    pub plant: String,
    /// The setpoint subtracted from it.
    #[serde(default)]
    pub setpoint: Option<usize>,
    /// Wrap into (−π, π].
    #[serde(default)]
    pub wrap: bool,
}

/// One setpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoSetpoint {
    /// Its name.
    pub name: String,
    /// Its start value.
    pub start: f64,
}

/// One controller output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IoOutput {
    /// The plant input it drives.
    pub name: String,
    /// The physical range.
    pub range: [f64; 2],
    /// The command at a = 0.
    #[serde(default)]
    pub trim: f64,
}

/// Wraps into (−π, π].
pub fn wrap_angle(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if x > -PI && x <= PI {
        return x;
    }
    let y = x - TAU * ((x + PI) / TAU).floor();
    if y <= -PI {
        y + TAU
    } else {
        y
    }
}

impl TaskIo {
    /// Checks the ranges and indices.
    pub fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    /// obs_i = raw_i − setpoint (wrapped when `wrap`).
    pub fn observe(&self, raw: &[f64], setpoints: &[f64], obs: &mut [f64]) {
        for ((o, r), i) in obs.iter_mut().zip(raw).zip(&self.inputs) {
            let mut v = match i.setpoint {
                Some(s) => r - setpoints[s],
                None => *r,
            };
            if i.wrap {
                v = wrap_angle(v);
            }
            *o = v;
        }
    }

    /// u = trim + a·(hi − trim) for a ≥ 0, trim + a·(trim − lo) below;
    /// exactly a for [−1, 1] with trim 0.
    pub fn actuate(&self, a: &[f64], u: &mut [f64]) {
        for ((ui, ai), o) in u.iter_mut().zip(a).zip(&self.outputs) {
            let [lo, hi] = o.range;
            *ui = if lo == -1.0 && hi == 1.0 && o.trim == 0.0 {
                *ai
            } else if *ai >= 0.0 {
                o.trim + ai * (hi - o.trim)
            } else {
                o.trim + ai * (o.trim - lo)
            };
        }
    }
}
