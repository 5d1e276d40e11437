//! [`PidLaw`]: the tuned classical baseline of any task (issue #26), a
//! saturated linear law on the task's observations with integral action:
//!
//! ```text
//! a_j = clamp(Σ_k K_jk · obs_k / scale_k  +  Σ_i Ki_ji · z_i / limit_i, −1, 1)
//! ```
//!
//! `obs` is the task's observation (errors against the setpoints, rates,
//! other outputs), `z` the integrals of the errors ([`IoIntegral`], with
//! their band and their freezing while a command saturates:
//! conditional-integration anti-windup): the task observation's own when
//! its io has them (the law is then stateless, and can be a residual
//! policy's base), else the law's own (`integral`). An error observation
//! with its gain is the P term, a rate observation the D term, `z` the I
//! term: a PID per target and command, with the cross terms a MIMO plant
//! needs. `rsddpg baseline` tunes the gains on the task's own distribution
//! and writes a [`PidFile`]; every command that takes a controller takes it.
//!
//! Invariant: `act` never allocates, and its commands are finite and inside
//! [−1, 1].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::io::{IntegralState, IoIntegral, TaskIo};
use crate::{Controller, PolicyError};

/// The format tag of a [`PidFile`].
pub const PID_FORMAT: &str = "rsddpg-pid/1";

/// A tuned baseline's file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidFile {
    /// [`PID_FORMAT`].
    pub format: String,
    /// The task's controller side (its own `integral` is ignored: the law
    /// keeps [`PidFile::integral`]).
    pub io: TaskIo,
    /// The observations' scales (the task's, one per input).
    pub obs_scale: Vec<f64>,
    /// K: one row per command, one gain per input.
    pub gain: Vec<Vec<f64>>,
    /// The law's integrals (none: a PD law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integral: Option<IoIntegral>,
    /// Ki: one row per command, one gain per integral.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub integral_gain: Vec<Vec<f64>>,
    /// Provenance (task, seed, search, cost).
    #[serde(default)]
    pub meta: serde_json::Map<String, serde_json::Value>,
}

impl PidFile {
    /// Every problem with the file, one line each (empty: none).
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.format != PID_FORMAT {
            p.push(format!(
                "format is {:?}, expected {PID_FORMAT:?}",
                self.format
            ));
        }
        p.extend(self.io.problems());
        let (n, k) = (self.io.inputs.len(), self.io.outputs.len());
        if self.obs_scale.len() != n || self.obs_scale.iter().any(|s| !(s.is_finite() && *s > 0.0))
        {
            p.push(format!("obs_scale: {n} finite values > 0 expected"));
        }
        let finite_rows = |m: &[Vec<f64>], w: usize| {
            m.len() == k
                && m.iter()
                    .all(|r| r.len() == w && r.iter().all(|g| g.is_finite()))
        };
        if !finite_rows(&self.gain, n) {
            p.push(format!("gain: {k} rows of {n} finite gains expected"));
        }
        if let Some(ig) = &self.integral {
            let io = TaskIo {
                integral: None,
                ..self.io.clone()
            };
            p.extend(ig.problems(&io));
            if self.io.integral.is_some() {
                p.push(
                    "integral: the io's observation has integrals already (the law reads those)"
                        .into(),
                );
            }
        }
        let n_int = self.n_integrals();
        if n_int == 0 && !self.integral_gain.is_empty() {
            p.push("integral_gain without integral".into());
        } else if n_int > 0 && !finite_rows(&self.integral_gain, n_int) {
            p.push(format!(
                "integral_gain: {k} rows of {n_int} finite gains expected"
            ));
        }
        p
    }

    /// The integrals the law's I terms read: its own (`integral`), else the
    /// io's observation's (its tail).
    pub fn n_integrals(&self) -> usize {
        self.integral
            .as_ref()
            .or(self.io.integral.as_ref())
            .map_or(0, |i| i.inputs.len())
    }

    /// Whether the law keeps no state: its integrals, if any, are the
    /// observation's (a residual policy's base must be).
    pub fn is_stateless(&self) -> bool {
        self.integral.is_none()
    }

    /// The law's command for the observation `obs` with the integrals
    /// `zn` (z / limit each): `clamp(K·obs/scale + Ki·zn, −1, 1)` per
    /// command (0 for a non-finite sum).
    fn law(&self, obs: &[f64], zn: &[f64], u: &mut [f64]) {
        let n = self.io.inputs.len();
        for (j, uj) in u.iter_mut().enumerate() {
            let mut v = 0.0;
            for ((g, o), s) in self.gain[j].iter().zip(&obs[..n]).zip(&self.obs_scale) {
                v += g * (o / s);
            }
            if let Some(row) = self.integral_gain.get(j) {
                for (g, z) in row.iter().zip(zn) {
                    v += g * z;
                }
            }
            *uj = if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            };
        }
    }

    /// The command of a stateless law ([`PidFile::is_stateless`]) for the
    /// full observation `obs` (the inputs, then the io's integrals).
    pub fn act_stateless(&self, obs: &[f64], u: &mut [f64]) {
        assert!(
            self.is_stateless(),
            "pid: a law with its own integrals keeps state"
        );
        let n = self.io.inputs.len();
        self.law(obs, &obs[n..], u);
    }

    /// Reads a file and checks it.
    pub fn read(path: &Path) -> Result<PidFile, PolicyError> {
        let text = std::fs::read_to_string(path).map_err(|e| PolicyError::Io {
            path: path.to_owned(),
            source: e,
        })?;
        let f: PidFile = serde_json::from_str(&text).map_err(|source| PolicyError::Parse {
            path: path.to_owned(),
            source,
        })?;
        let p = f.problems();
        if !p.is_empty() {
            return Err(PolicyError::Invalid {
                path: Some(path.to_owned()),
                reason: p.join("; "),
            });
        }
        Ok(f)
    }

    /// Whether the JSON text is a PID file (its `format`).
    pub fn is_pid_json(text: &str) -> bool {
        #[derive(Deserialize)]
        struct Tag {
            format: Option<String>,
        }
        serde_json::from_str::<Tag>(text).is_ok_and(|t| t.format.as_deref() == Some(PID_FORMAT))
    }
}

/// The law of a [`PidFile`] (module docs).
#[derive(Debug, Clone)]
pub struct PidLaw {
    name: String,
    file: PidFile,
    state: IntegralState,
    /// Scratch: z / limit per integral.
    zn: Vec<f64>,
}

impl PidLaw {
    /// The law of a checked file.
    pub fn new(file: PidFile) -> Result<PidLaw, PolicyError> {
        let p = file.problems();
        if !p.is_empty() {
            return Err(PolicyError::Invalid {
                path: None,
                reason: p.join("; "),
            });
        }
        let n = file.integral.as_ref().map_or(0, |i| i.inputs.len());
        Ok(PidLaw {
            name: file
                .meta
                .get("name")
                .and_then(|v| v.as_str())
                .unwrap_or("pid")
                .to_owned(),
            state: IntegralState::with_widths(n, file.io.outputs.len()),
            zn: vec![0.0; n],
            file,
        })
    }

    /// Reads and checks a file.
    pub fn load(path: &Path) -> Result<PidLaw, PolicyError> {
        PidLaw::new(PidFile::read(path)?)
    }

    /// The file.
    pub fn file(&self) -> &PidFile {
        &self.file
    }

    /// Replaces the gains (the tuner's candidates): `theta` holds K row by
    /// row, then Ki row by row ([`PidLaw::n_gains`] values).
    pub fn set_gains(&mut self, theta: &[f64]) {
        assert_eq!(theta.len(), self.n_gains(), "pid: gain count");
        let mut it = theta.iter().copied();
        for row in &mut self.file.gain {
            row.iter_mut()
                .for_each(|g| *g = it.next().expect("counted"));
        }
        for row in &mut self.file.integral_gain {
            row.iter_mut()
                .for_each(|g| *g = it.next().expect("counted"));
        }
    }

    /// The gains as [`PidLaw::set_gains`] takes them.
    pub fn gains(&self) -> Vec<f64> {
        self.file
            .gain
            .iter()
            .chain(&self.file.integral_gain)
            .flatten()
            .copied()
            .collect()
    }

    /// The number of gains.
    pub fn n_gains(&self) -> usize {
        self.file
            .gain
            .iter()
            .chain(&self.file.integral_gain)
            .map(Vec::len)
            .sum()
    }
}

impl Controller for PidLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        let f = &self.file;
        let n = f.io.inputs.len();
        assert!(obs.len() >= n, "pid: observation width");
        match &f.integral {
            Some(ig) => {
                ig.advance(&mut self.state, &obs[..n], &mut self.zn);
                f.law(obs, &self.zn, u);
                self.state.commit(u);
            }
            None => f.act_stateless(obs, u),
        }
    }

    fn peek(&mut self, obs: &[f64], u: &mut [f64]) {
        let saved = self.state.clone();
        self.act(obs, u);
        self.state = saved;
    }

    fn reset(&mut self) {
        self.state.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{IoInput, IoOutput, IoSetpoint};

    fn file(integral: bool) -> PidFile {
        PidFile {
            format: PID_FORMAT.into(),
            io: TaskIo {
                inputs: vec![
                    IoInput {
                        name: "y".into(),
                        plant: "y".into(),
                        setpoint: Some(0),
                        wrap: false,
                    },
                    IoInput {
                        name: "v".into(),
                        plant: "v".into(),
                        setpoint: None,
                        wrap: false,
                    },
                ],
                setpoints: vec![IoSetpoint {
                    name: "r".into(),
                    start: 0.0,
                }],
                outputs: vec![IoOutput {
                    name: "u".into(),
                    range: [-1.0, 1.0],
                    trim: 0.0,
                }],
                integral: None,
            },
            obs_scale: vec![0.5, 2.0],
            gain: vec![vec![-2.0, -0.5]],
            integral: integral.then(|| IoIntegral {
                inputs: vec![0],
                band: vec![0.2],
                limit: vec![0.1],
                saturation: 0.99,
                dt: 0.1,
            }),
            integral_gain: if integral { vec![vec![-3.0]] } else { vec![] },
            meta: Default::default(),
        }
    }

    #[test]
    fn the_law_is_p_plus_d_plus_i_saturated() {
        let mut l = PidLaw::new(file(true)).unwrap();
        let mut u = [0.0];
        // First step: no integral yet. −2·(0.1/0.5) − 0.5·(0.4/2) = −0.5.
        l.act(&[0.1, 0.4], &mut u);
        assert!((u[0] - -0.5).abs() < 1e-15, "{u:?}");
        // Second: z = 0.1·0.1 = 0.01, z/limit = 0.1, −3·0.1 more.
        l.act(&[0.1, 0.4], &mut u);
        assert!((u[0] - -0.8).abs() < 1e-12, "{u:?}");
        // Saturated: clamped to −1.
        l.act(&[1.0, 0.0], &mut u);
        assert_eq!(u, [-1.0]);
        // peek does not advance; reset clears the integral.
        let mut p1 = [0.0];
        let mut p2 = [0.0];
        l.peek(&[0.1, 0.0], &mut p1);
        l.peek(&[0.1, 0.0], &mut p2);
        assert_eq!(p1, p2);
        l.reset();
        l.act(&[0.1, 0.4], &mut u);
        assert!((u[0] - -0.5).abs() < 1e-15, "{u:?}");
    }

    #[test]
    fn gains_round_trip_and_bad_files_are_named() {
        let mut l = PidLaw::new(file(true)).unwrap();
        assert_eq!(l.gains(), vec![-2.0, -0.5, -3.0]);
        l.set_gains(&[1.0, 2.0, 3.0]);
        assert_eq!(l.gains(), vec![1.0, 2.0, 3.0]);
        let text = serde_json::to_string(l.file()).unwrap();
        assert!(PidFile::is_pid_json(&text));
        assert!(!PidFile::is_pid_json("{\"format\": \"rsddpg-policy/2\"}"));
        let mut f = file(true);
        f.gain[0].pop();
        f.integral_gain.clear();
        f.obs_scale[1] = 0.0;
        let p = f.problems().join("\n");
        for want in [
            "gain: 1 rows of 2",
            "integral_gain: 1 rows of 1",
            "obs_scale",
        ] {
            assert!(p.contains(want), "{want}: {p}");
        }
        let mut f = file(false);
        f.integral_gain = vec![vec![1.0]];
        assert!(f
            .problems()
            .join("")
            .contains("integral_gain without integral"));
    }
}
