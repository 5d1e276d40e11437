//! The learned policy: an MLP actor loaded from a policy file.
//!
//! # Policy file (`rsddpg-policy/1`, JSON)
//!
//! ```json
//! { "format": "rsddpg-policy/1",
//!   "obs_scale": [0.5236, 0.5236, 0.7854, 1, 1, 1],
//!   "layers": [ { "inputs": 6, "outputs": 256, "activation": "relu",
//!                 "weights": [...], "bias": [...] }, ... ],
//!   "meta": { ... free-form: preset, seed, episode, eval score, config ... } }
//! ```
//!
//! `weights` is row-major `outputs × inputs` (PyTorch's `Linear.weight`), f32.
//! The network input is `obs[i] / obs_scale[i]` (SPEC §2: the observation
//! divided elementwise by c), computed in f64 and rounded to f32.
//!
//! Invariant: [`dense`] is the one implementation of a layer's forward pass
//! for a single input; the trainer acts and evaluates through it, so a saved
//! policy behaves here exactly (bit for bit) as it did in training.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::Controller;

/// The format tag written into every policy file.
pub const FORMAT: &str = "rsddpg-policy/1";

/// A layer's activation function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// max(0, x)
    Relu,
    /// tanh(x)
    Tanh,
    /// x
    Linear,
}

impl Activation {
    /// Applies the activation to one value.
    #[inline]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Relu => x.max(0.0),
            Activation::Tanh => x.tanh(),
            Activation::Linear => x,
        }
    }
}

/// One fully connected layer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Activation applied to the affine output.
    pub activation: Activation,
    /// Row-major `outputs × inputs`.
    pub weights: Vec<f32>,
    /// `outputs` values.
    pub bias: Vec<f32>,
}

/// The on-disk policy file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Observation scale c: the network sees `obs / obs_scale`.
    pub obs_scale: Vec<f64>,
    /// The layers, input first.
    pub layers: Vec<Layer>,
    /// Free-form provenance (preset, seed, episode, evaluation score, config).
    #[serde(default)]
    pub meta: serde_json::Value,
}

/// Why a policy could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file could not be read.
    #[error("cannot read policy file {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid JSON of the policy format.
    #[error("{path} is not a policy file")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// The file parsed but its contents are inconsistent.
    #[error("invalid policy{}: {reason}", .path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Invalid {
        /// The file, when loaded from one.
        path: Option<PathBuf>,
        /// What is wrong.
        reason: String,
    },
}

impl PolicyFile {
    /// Reads and parses a policy file (not yet validated: see [`Policy::new`]).
    pub fn read(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| PolicyError::Io {
            path: path.to_owned(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| PolicyError::Parse {
            path: path.to_owned(),
            source,
        })
    }

    /// Checks the format tag, the layer chain and that every number is finite.
    pub fn validate(&self) -> Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format is {:?}, expected {FORMAT:?}", self.format));
        }
        let first = self.layers.first().ok_or("no layers")?;
        if first.inputs != self.obs_scale.len() {
            return Err(format!(
                "obs_scale has {} values but the first layer takes {} inputs",
                self.obs_scale.len(),
                first.inputs
            ));
        }
        if let Some(bad) = self
            .obs_scale
            .iter()
            .find(|c| !(c.is_finite() && **c > 0.0))
        {
            return Err(format!("obs_scale value {bad} is not a positive number"));
        }
        for (k, l) in self.layers.iter().enumerate() {
            if l.weights.len() != l.inputs * l.outputs || l.bias.len() != l.outputs {
                return Err(format!(
                    "layer {k}: {}×{} needs {} weights and {} biases, found {} and {}",
                    l.outputs,
                    l.inputs,
                    l.inputs * l.outputs,
                    l.outputs,
                    l.weights.len(),
                    l.bias.len()
                ));
            }
            if k > 0 && self.layers[k - 1].outputs != l.inputs {
                return Err(format!(
                    "layer {k} takes {} inputs but layer {} gives {}",
                    l.inputs,
                    k - 1,
                    self.layers[k - 1].outputs
                ));
            }
            if l.weights.iter().chain(&l.bias).any(|w| !w.is_finite()) {
                return Err(format!("layer {k} has a non-finite weight"));
            }
        }
        Ok(())
    }
}

/// y = act(W·x + b) for one input: the single-sample forward pass shared by
/// the controller and the trainer (see the module invariant).
///
/// The dot products accumulate in 8 fixed lanes reduced in a fixed order, so
/// the result is deterministic and the loop vectorizes without fast-math.
pub fn dense(layer: &Layer, x: &[f32], y: &mut [f32]) {
    dense_raw(
        &layer.weights,
        &layer.bias,
        layer.inputs,
        layer.activation,
        x,
        y,
    );
}

/// [`dense`] on raw slices: `w` is row-major `y.len() × inputs`.
pub fn dense_raw(w: &[f32], b: &[f32], inputs: usize, act: Activation, x: &[f32], y: &mut [f32]) {
    assert_eq!(x.len(), inputs, "dense: input width");
    assert_eq!(w.len(), inputs * y.len(), "dense: weight shape");
    assert_eq!(b.len(), y.len(), "dense: bias width");
    for (o, out) in y.iter_mut().enumerate() {
        let row = &w[o * inputs..(o + 1) * inputs];
        *out = act.apply(b[o] + dot(row, x));
    }
}

#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, ra) = a.split_at(a.len() - a.len() % 8);
    let (cb, rb) = b.split_at(ca.len());
    for (xa, xb) in ca.chunks_exact(8).zip(cb.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += xa[k] * xb[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (xa, xb) in ra.iter().zip(rb) {
        s += xa * xb;
    }
    s
}

/// A loaded, validated policy with its scratch buffers.
#[derive(Debug, Clone)]
pub struct Policy {
    file: PolicyFile,
    name: String,
    bufs: [Vec<f32>; 2],
}

impl Policy {
    /// Validates a policy file's contents.
    pub fn new(file: PolicyFile) -> Result<Self, PolicyError> {
        file.validate()
            .map_err(|reason| PolicyError::Invalid { path: None, reason })?;
        let width = file
            .layers
            .iter()
            .map(|l| l.inputs.max(l.outputs))
            .max()
            .unwrap_or(0);
        let name = file
            .meta
            .get("preset")
            .and_then(|p| p.as_str())
            .unwrap_or("policy")
            .to_owned();
        Ok(Self {
            file,
            name,
            bufs: [vec![0.0; width], vec![0.0; width]],
        })
    }

    /// Reads, parses and validates a policy file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let path = path.as_ref();
        Self::new(PolicyFile::read(path)?).map_err(|e| match e {
            PolicyError::Invalid { reason, .. } => PolicyError::Invalid {
                path: Some(path.to_owned()),
                reason,
            },
            other => other,
        })
    }

    /// The underlying file (weights and provenance).
    pub fn file(&self) -> &PolicyFile {
        &self.file
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.file.obs_scale.len()
    }

    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.file.layers.last().map_or(0, |l| l.outputs)
    }

    /// The network output (f32) for an already scaled input.
    pub fn forward_scaled(&mut self, x: &[f32]) -> &[f32] {
        let [a, b] = &mut self.bufs;
        a[..x.len()].copy_from_slice(x);
        let mut width = x.len();
        for layer in &self.file.layers {
            dense(layer, &a[..width], &mut b[..layer.outputs]);
            width = layer.outputs;
            std::mem::swap(a, b);
        }
        &a[..width]
    }
}

impl Controller for Policy {
    fn name(&self) -> &str {
        &self.name
    }
    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        let mut x = [0.0f32; 16];
        let n = obs.len();
        assert!(
            n <= x.len() && n == self.obs_dim(),
            "policy: observation width"
        );
        for i in 0..n {
            x[i] = (obs[i] / self.file.obs_scale[i]) as f32;
        }
        let y = self.forward_scaled(&x[..n]);
        for (ui, yi) in u.iter_mut().zip(y) {
            *ui = crate::classical::clip_unit(f64::from(*yi));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> PolicyFile {
        PolicyFile {
            format: FORMAT.into(),
            obs_scale: vec![2.0, 1.0],
            layers: vec![
                Layer {
                    inputs: 2,
                    outputs: 2,
                    activation: Activation::Relu,
                    weights: vec![1.0, 0.0, -1.0, 0.5],
                    bias: vec![0.0, 0.25],
                },
                Layer {
                    inputs: 2,
                    outputs: 1,
                    activation: Activation::Tanh,
                    weights: vec![1.0, 1.0],
                    bias: vec![0.0],
                },
            ],
            meta: serde_json::json!({"preset": "tiny"}),
        }
    }

    #[test]
    fn forward_by_hand() {
        let mut p = Policy::new(tiny()).unwrap();
        let mut u = [0.0];
        // scaled x = (1, 1): h = relu(1, -1 + 0.5 + 0.25) = (1, 0); y = tanh(1)
        p.act(&[2.0, 1.0], &mut u);
        assert_eq!(u[0], f64::from(1.0f32.tanh()));
        assert_eq!(p.name(), "tiny");
    }

    #[test]
    fn json_round_trip_is_exact() {
        let f = tiny();
        let text = serde_json::to_string(&f).unwrap();
        let back: PolicyFile = serde_json::from_str(&text).unwrap();
        assert_eq!(f, back);
    }

    #[test]
    fn inconsistent_files_are_refused() {
        let mut f = tiny();
        f.layers[1].inputs = 3;
        assert!(Policy::new(f).is_err());
        let mut f = tiny();
        f.obs_scale = vec![1.0];
        assert!(Policy::new(f).is_err());
        let mut f = tiny();
        f.layers[0].weights[0] = f32::NAN;
        assert!(Policy::new(f).is_err());
        let mut f = tiny();
        f.format = "other".into();
        assert!(Policy::new(f).is_err());
    }

    #[test]
    fn dot_matches_plain_sum_closely() {
        let a: Vec<f32> = (0..37).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..37).map(|i| (i as f32 * 0.11).cos()).collect();
        let plain: f64 = a
            .iter()
            .zip(&b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum();
        assert!((f64::from(dot(&a, &b)) - plain).abs() < 1e-5);
    }
}
