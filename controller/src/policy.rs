//! The learned policy: an MLP actor loaded from a policy file.
//!
//! # Policy file (`rsddpg-policy/2`, JSON)
//!
//! ```json
//! { "format": "rsddpg-policy/2",
//!   "obs_scale": [0.5236, 0.5236, 0.7854, 1, 1, 1],
//!   "layers": [ { "inputs": 6, "outputs": 256, "activation": "relu",
//!                 "weights": [...], "bias": [...] }, ...,
//!               { "inputs": 128, "outputs": 3, "activation": "linear", ... } ],
//!   "actor_zero": { "form": "subtract", "x_ref": [0, 0, 0, 0, 0, 0],
//!                   "activation": "tanh" },
//!   "meta": { ... free-form: preset, seed, episode, eval score, config ... } }
//! ```
//!
//! `weights` is row-major `outputs × inputs` (PyTorch's `Linear.weight`), f32.
//! The network input is `obs[i] / obs_scale[i]` (SPEC §2: the observation
//! divided elementwise by c), computed in f64 and rounded to f32.
//!
//! # Action history (`"history": k`, `/2` only; absent = 0)
//!
//! With k > 0 the input is `[obs / obs_scale, u_{t-1}, …, u_{t-k}]`: the
//! scaled observation followed by the last k commands the policy issued
//! (newest first, act_dim values each, the final command — after the clip
//! or the residual's base law — unscaled, rounded to f32), zeros after
//! [`Controller::reset`]. The first layer then takes obs_dim + k·act_dim
//! inputs. [`network_input`] builds it and [`push_history`] records a
//! command: the one implementation, shared with the trainer. `x_ref` spans
//! the whole input and its history part is 0: the setpoint ("error zero")
//! is the all-zero input, observation and history alike, and the odd form
//! mirrors the history too (2·0 − u = −u).
//!
//! With `layers` computing g(x), `actor_zero` says how the output is made
//! exact at the setpoint input `x_ref` (the scaled setpoint observation; 0
//! for level hover), with `activation` (tanh) applied last:
//! - `subtract`: π(x) = act(g(x) − g(x_ref));
//! - `odd`: π(x) = act(½·(g(x) − g(2·x_ref − x))), odd about x_ref;
//! - absent (or `none`, or a `rsddpg-policy/1` file): π(x) = g(x), the last
//!   layer's activation being the output's.
//!
//! In both corrected forms π(x_ref) = act(0) = 0 exactly: g(x_ref) − g(x_ref)
//! is an exact zero in floating point. `/1` files (no `actor_zero`) load and
//! behave as they always did.
//!
//! A residual policy (`"base": NAME`, a [`NamedLaw`], or `{"pid": …}`, a
//! tuned baseline; `/2` only) adds its output to that classical law: u = clip(base(obs) +
//! π(x), −1, 1) ([`command`], the one implementation, shared with the
//! trainer).
//!
//! # Task io (`"io": {…}`, `/2` only; absent = a named law's io)
//!
//! A policy trained on a task file carries the task's controller-side
//! interface ([`TaskIo`]): which plant variable each observation reads (raw,
//! or minus a setpoint, optionally wrapped as an angle) and which plant
//! input each command drives over which physical range and trim. Its
//! inputs are `obs_scale`'s, its outputs the network's. [`Policy::act_raw`]
//! acts from raw plant values through it (`observe` → [`Controller::act`] →
//! `actuate`); [`Controller::act`] itself is unchanged (observation in,
//! command a ∈ [−1, 1] out), and the history holds the commands a. Files
//! without `io` keep their bytes.
//!
//! Invariant: [`dense`] is the one implementation of a layer's forward pass
//! for a single input, and [`ZeroForm::finish`] the one implementation of
//! the setpoint correction; the trainer acts and evaluates through both, so
//! a saved policy behaves here exactly (bit for bit) as it did in training.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::io::{IntegralState, TaskIo};
use crate::pid::PidFile;
use crate::{Controller, NamedLaw};

/// The format tag written into every new policy file.
pub const FORMAT: &str = "rsddpg-policy/2";

/// The first format (no `actor_zero`); still read.
pub const FORMAT_V1: &str = "rsddpg-policy/1";

/// How an actor is made exact at the setpoint (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ZeroForm {
    /// No correction: π(x) = g(x).
    None,
    /// π(x) = act(g(x) − g(x_ref)).
    Subtract,
    /// π(x) = act(½·(g(x) − g(2·x_ref − x))).
    Odd,
}

impl ZeroForm {
    /// Whether the form corrects the network's output (not `None`).
    pub fn is_corrected(self) -> bool {
        self != ZeroForm::None
    }

    /// The mirrored input 2·x_ref − x of the odd form.
    #[inline]
    pub fn mirror(x: &[f32], x_ref: &[f32], out: &mut [f32]) {
        for ((o, &xi), &r) in out.iter_mut().zip(x).zip(x_ref) {
            *o = 2.0 * r - xi;
        }
    }

    /// The corrected output from the raw network outputs: `g` = g(x) and
    /// `other` = g(x_ref) (subtract) or g(2·x_ref − x) (odd); `y` =
    /// act(g − other) or act(½·(g − other)). For `None`, `y` = g.
    #[inline]
    pub fn finish(self, act: Activation, g: &[f32], other: &[f32], y: &mut [f32]) {
        match self {
            ZeroForm::None => y.copy_from_slice(g),
            ZeroForm::Subtract => {
                for ((yi, &gi), &oi) in y.iter_mut().zip(g).zip(other) {
                    *yi = act.apply(gi - oi);
                }
            }
            ZeroForm::Odd => {
                for ((yi, &gi), &oi) in y.iter_mut().zip(g).zip(other) {
                    *yi = act.apply(0.5 * (gi - oi));
                }
            }
        }
    }
}

/// The classical law a residual policy adds to. In a file: a law's name
/// (`"base": "NAME"`, a [`NamedLaw`]) or `{"pid": {…}}`.
#[derive(Debug, Clone, PartialEq)]
pub enum BaseLaw {
    /// A named law with its default gains.
    Named(NamedLaw),
    /// A tuned baseline of any task (`rsddpg baseline`), stateless: its
    /// integrals are the task observation's ([`PidFile::is_stateless`]).
    Pid(Box<PidFile>),
}

impl BaseLaw {
    /// The law's name in a config (`base_law`) and in messages.
    pub fn name(&self) -> &'static str {
        match self {
            BaseLaw::Named(l) => l.name(),
            BaseLaw::Pid(_) => "pid",
        }
    }

    /// The (observations, commands) a named law is written for (None: a
    /// tuned baseline, which carries its own io).
    pub fn fixed_dims(&self) -> Option<(usize, usize)> {
        match self {
            BaseLaw::Named(_) => Some(NamedLaw::DIMS),
            BaseLaw::Pid(_) => None,
        }
    }
}

impl Serialize for BaseLaw {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            BaseLaw::Named(l) => s.serialize_str(l.name()),
            BaseLaw::Pid(f) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("pid", f)?;
                m.end()
            }
        }
    }
}

/// The error for a base law that is neither a named law nor `pid`.
fn unknown_base_law(word: &str) -> String {
    format!(
        "unknown base law {word:?} ({}, or {{\"pid\": …}})",
        NamedLaw::names()
    )
}

impl<'de> Deserialize<'de> for BaseLaw {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = BaseLaw;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a base law: {}, or {{\"pid\": …}}", NamedLaw::names())
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<BaseLaw, E> {
                NamedLaw::from_name(v)
                    .map(BaseLaw::Named)
                    .ok_or_else(|| E::custom(unknown_base_law(v)))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<BaseLaw, A::Error> {
                use serde::de::Error;
                let key: String = m
                    .next_key()?
                    .ok_or_else(|| A::Error::custom("an empty base law"))?;
                if key != "pid" {
                    return Err(A::Error::custom(unknown_base_law(&key)));
                }
                let file: Box<PidFile> = m.next_value()?;
                if m.next_key::<String>()?.is_some() {
                    return Err(A::Error::custom("a base law has one key, pid"));
                }
                Ok(BaseLaw::Pid(file))
            }
        }
        d.deserialize_any(Visit)
    }
}

/// The network input `[obs / obs_scale, history]` of a policy (see the
/// module docs): the observation divided by its scale in f64 and rounded to
/// f32, then the history (k commands, newest first) rounded to f32. The one
/// input layout of training and deployment. `x.len()` must be
/// `obs.len() + history.len()`.
pub fn network_input(obs_scale: &[f64], obs: &[f64], history: &[f64], x: &mut [f32]) {
    assert_eq!(
        x.len(),
        obs.len() + history.len(),
        "policy: network input width"
    );
    let (xo, xh) = x.split_at_mut(obs.len());
    for ((xi, &o), &c) in xo.iter_mut().zip(obs).zip(obs_scale) {
        *xi = (o / c) as f32;
    }
    for (xi, &h) in xh.iter_mut().zip(history) {
        *xi = h as f32;
    }
}

/// Records the command `u` as the newest entry of an action history (k
/// commands of `u.len()` values, newest first): the others move one back,
/// the oldest is dropped. An empty history (k = 0) stays empty.
pub fn push_history(history: &mut [f64], u: &[f64]) {
    let (len, n) = (history.len(), u.len());
    if len == 0 {
        return;
    }
    assert!(n > 0 && len.is_multiple_of(n), "policy: history width");
    history.copy_within(..len - n, n);
    history[..n].copy_from_slice(u);
}

/// A residual's gate: the correction fades near the setpoint, by g(obs) =
/// 1 − exp(−Σ_i (obs_i / width)²) over the tracking observations `inputs`,
/// so that inside a few widths of the setpoint the command is the base
/// law's, its linear behaviour there (and so its steady state under
/// sensor noise) untouched, and a transient far from it gets the whole
/// correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResidualGate {
    /// The observations (indices) whose errors open the gate.
    pub inputs: Vec<usize>,
    /// The error at which the gate is 1 − 1/e open, in those observations'
    /// units, > 0.
    pub width: f64,
}

impl ResidualGate {
    /// g(obs) ∈ [0, 1].
    #[inline]
    pub fn gain(&self, obs: &[f64]) -> f64 {
        let s: f64 = self
            .inputs
            .iter()
            .map(|&i| {
                let e = obs[i] / self.width;
                e * e
            })
            .sum();
        -(-s).exp_m1()
    }

    /// What is wrong with it for `obs_dim` observations (empty: nothing).
    pub fn problems(&self, obs_dim: usize) -> Vec<String> {
        let mut p = Vec::new();
        if self.inputs.is_empty() {
            p.push("residual_gate has no inputs".to_owned());
        }
        if let Some(i) = self.inputs.iter().find(|&&i| i >= obs_dim) {
            p.push(format!("residual_gate reads observation {i}, of {obs_dim}"));
        }
        if !(self.width.is_finite() && self.width > 0.0) {
            p.push(format!(
                "residual_gate width is {}, expected a positive number",
                self.width
            ));
        }
        p
    }
}

/// What is wrong with a residual's bound b (None: b ∈ (0, 1]).
pub fn residual_bound_problem(b: f64) -> Option<String> {
    (!(b > 0.0 && b <= 1.0)).then(|| format!("residual_bound is {b}, expected a number in (0, 1]"))
}

/// The command from a policy output `a`: u = clip(a), or with a base law
/// u = clip(base(obs) + b·g(obs)·clip(a)), the correction bounded by b =
/// `bound` and faded by the `gate` g ([`ResidualGate`]; 1 without one) (a
/// NaN output counts as 0; b and g are not used without a base law). The
/// one rule, used by `Policy::act` and by the trainer's acting and
/// evaluation.
pub fn command(
    base: Option<&BaseLaw>,
    bound: f64,
    gate: Option<&ResidualGate>,
    obs: &[f64],
    a: &[f32],
    u: &mut [f64],
) {
    use crate::clip_unit;
    match base {
        None => {
            for (ui, &ai) in u.iter_mut().zip(a) {
                *ui = clip_unit(f64::from(ai));
            }
        }
        Some(law) => {
            match law {
                BaseLaw::Named(l) => l.act(obs, u),
                BaseLaw::Pid(f) => f.act_stateless(obs, u),
            }
            // At scale 1 (no bound, no gate) the product is exact: the
            // command of before the two existed, bit for bit.
            let scale = bound * gate.map_or(1.0, |g| g.gain(obs));
            for (ui, &ai) in u.iter_mut().zip(a) {
                *ui = clip_unit(*ui + scale * clip_unit(f64::from(ai)));
            }
        }
    }
}

/// The setpoint correction of a `/2` policy file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorZero {
    /// The correction's form.
    pub form: ZeroForm,
    /// The network input at the setpoint (the scaled setpoint observation).
    pub x_ref: Vec<f32>,
    /// Applied after the correction (tanh for the actor).
    pub activation: Activation,
}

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
    /// [`FORMAT`] (or [`FORMAT_V1`] for a file written before it).
    pub format: String,
    /// Observation scale c: the network sees `obs / obs_scale`.
    pub obs_scale: Vec<f64>,
    /// The layers, input first.
    pub layers: Vec<Layer>,
    /// The setpoint correction (`/2` only; absent = none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actor_zero: Option<ActorZero>,
    /// The law a residual policy adds to (`/2` only; absent = none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<BaseLaw>,
    /// The bound b on a residual's correction, u = clip(base(obs) +
    /// b·clip(a)), in (0, 1] (with a base law only; absent = 1, so files
    /// without it keep their bytes).
    #[serde(default = "unit_bound", skip_serializing_if = "is_unit_bound")]
    pub residual_bound: f64,
    /// The gate that fades a residual's correction near the setpoint
    /// ([`ResidualGate`]; with a base law only; absent = none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_gate: Option<ResidualGate>,
    /// Action history k: the network's input is the scaled observation
    /// followed by the last k commands sent (newest first, act_dim values
    /// each; zeros at an episode's start). Absent = 0, so files without
    /// history keep their bytes.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub history: usize,
    /// The task's controller-side interface (`/2` only; absent = the named
    /// laws' plant, read and written as it is, identity maps), so files
    /// without it keep their bytes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub io: Option<TaskIo>,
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
    /// A controller word that names no controller and no policy file.
    #[error("unknown controller '{0}' ({names}, zero, or a policy file)", names = crate::NamedLaw::names())]
    UnknownController(String),
    /// The file parsed but its contents are inconsistent.
    #[error("invalid policy{}: {reason}", .path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Invalid {
        /// The file, when loaded from one.
        path: Option<PathBuf>,
        /// What is wrong.
        reason: String,
    },
}

fn unit_bound() -> f64 {
    1.0
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if
fn is_unit_bound(b: &f64) -> bool {
    *b == 1.0
}

fn is_zero(k: &usize) -> bool {
    *k == 0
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
        if self.format != FORMAT && self.format != FORMAT_V1 {
            return Err(format!(
                "format is {:?}, expected {FORMAT:?} or {FORMAT_V1:?}",
                self.format
            ));
        }
        let first = self.layers.first().ok_or("no layers")?;
        let act_dim = self.layers.last().map_or(0, |l| l.outputs);
        if self.history > 0 && self.format == FORMAT_V1 {
            return Err(format!("{FORMAT_V1:?} files have no action history"));
        }
        if self.residual_bound != 1.0 {
            if self.base.is_none() {
                return Err(
                    "residual_bound without a base law (it bounds a residual's correction)".into(),
                );
            }
            if let Some(e) = residual_bound_problem(self.residual_bound) {
                return Err(e);
            }
        }
        if let Some(g) = &self.residual_gate {
            if self.base.is_none() {
                return Err(
                    "residual_gate without a base law (it fades a residual's correction)".into(),
                );
            }
            let p = g.problems(self.obs_scale.len());
            if !p.is_empty() {
                return Err(p.join("; "));
            }
        }
        if let Some(base) = &self.base {
            if self.format == FORMAT_V1 {
                return Err(format!("{FORMAT_V1:?} files have no base law"));
            }
            match base {
                BaseLaw::Named(l) => {
                    let (o, a) = NamedLaw::DIMS;
                    if self.obs_scale.len() != o || act_dim != a {
                        return Err(format!(
                            "a residual policy on {} acts on {o} observations and {a} commands, not {} → {act_dim}",
                            l.name(),
                            self.obs_scale.len()
                        ));
                    }
                }
                BaseLaw::Pid(f) => {
                    let p = f.problems();
                    if !p.is_empty() {
                        return Err(format!("base pid: {}", p.join("; ")));
                    }
                    if !f.is_stateless() {
                        return Err("base pid: a residual's base reads its integrals from the observation (tune it on the task with its integral on)".into());
                    }
                    if f.io.obs_dim() != self.obs_scale.len() || f.io.outputs.len() != act_dim {
                        return Err(format!(
                            "base pid: it reads {} observations and gives {} commands, the policy {} and {act_dim}",
                            f.io.obs_dim(),
                            f.io.outputs.len(),
                            self.obs_scale.len()
                        ));
                    }
                }
            }
        }
        if let Some(io) = &self.io {
            if self.format == FORMAT_V1 {
                return Err(format!("{FORMAT_V1:?} files have no io"));
            }
            io.validate()?;
            if io.obs_dim() != self.obs_scale.len() {
                return Err(format!(
                    "io has {} observations (inputs and integrals) but obs_scale has {} values",
                    io.obs_dim(),
                    self.obs_scale.len()
                ));
            }
            if io.outputs.len() != act_dim {
                return Err(format!(
                    "io has {} outputs but the network gives {act_dim} commands",
                    io.outputs.len()
                ));
            }
        }
        if let Some(z) = &self.actor_zero {
            if self.format == FORMAT_V1 {
                return Err(format!("{FORMAT_V1:?} files have no actor_zero"));
            }
            if z.x_ref.len() != first.inputs {
                return Err(format!(
                    "actor_zero.x_ref has {} values but the first layer takes {} inputs",
                    z.x_ref.len(),
                    first.inputs
                ));
            }
            if z.x_ref.iter().any(|v| !v.is_finite()) {
                return Err("actor_zero.x_ref has a non-finite value".into());
            }
            let last = self.layers.last().map(|l| l.activation);
            if z.form.is_corrected() && last != Some(Activation::Linear) {
                return Err(format!(
                    "actor_zero {:?} needs a linear last layer (its activation is applied after the correction)",
                    z.form
                ));
            }
            let past = z.x_ref.get(self.obs_scale.len()..).unwrap_or_default();
            if past.iter().any(|v| *v != 0.0) {
                return Err(
                    "actor_zero.x_ref: the history part (after the observation) must be 0: the setpoint input has no past command".into(),
                );
            }
        }
        let want = self
            .history
            .checked_mul(act_dim)
            .and_then(|h| h.checked_add(self.obs_scale.len()));
        if self.history == 0 && first.inputs != self.obs_scale.len() {
            return Err(format!(
                "obs_scale has {} values but the first layer takes {} inputs",
                self.obs_scale.len(),
                first.inputs
            ));
        }
        if want != Some(first.inputs) {
            return Err(format!(
                "the first layer takes {} inputs, but obs_scale ({} values) and history {} × {act_dim} commands make {}",
                first.inputs,
                self.obs_scale.len(),
                self.history,
                want.map_or_else(|| "too many".to_string(), |w| w.to_string())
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

/// The one summation order of every forward pass here: products accumulate
/// in 8 fixed lanes (lane k takes the indices ≡ k mod 8), reduced in a fixed
/// tree, then the tail is added in order; deterministic, and the loop
/// vectorizes without fast-math. The batched `dense_block_avx2` sums in the
/// same order.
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
    let mut s = reduce8(&acc);
    for (xa, xb) in ra.iter().zip(rb) {
        s += xa * xb;
    }
    s
}

/// The fixed reduction tree of the 8 lanes of [`dot`].
#[inline(always)]
fn reduce8<T: Copy + std::ops::Add<Output = T>>(l: &[T; 8]) -> T {
    ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]))
}

/// Samples in one block of the batched forward pass (one `__m512`, or two
/// `__m256`, per feature).
pub const BLOCK: usize = 16;

/// Fewer samples than this go through the single-sample pass instead of a
/// block (measured: one block costs about two to three single passes).
const MIN_BLOCK_FILL: usize = 4;

/// The instruction set the block forward pass runs with (the same
/// arithmetic in every one: only the register width differs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Simd {
    /// No block pass: [`Policy::act`] on each sample.
    None,
    /// Two `__m256` per feature.
    Avx2,
    /// One `__m512` per feature.
    Avx512,
}

/// A block of [`BLOCK`] samples of one feature: activations are stored
/// feature-major (`[feature][sample]`), so the samples sit in SIMD lanes.
pub type Lanes = [f32; BLOCK];

/// A loaded, validated policy with its scratch buffers.
#[derive(Debug, Clone)]
pub struct Policy {
    file: PolicyFile,
    name: String,
    bufs: [Vec<f32>; 2],
    /// g(x_ref) for the subtract form, computed once at load (the same
    /// `dense` arithmetic as every step, so the same bits).
    offset: Vec<f32>,
    /// g(x) and the mirrored input / g(mirror) of the odd form.
    g: Vec<f32>,
    mirror: Vec<f32>,
    y: Vec<f32>,
    /// The network input of one sample (the first layer's width).
    x: Vec<f32>,
    /// The last k commands of [`Controller::act`], newest first (k·act_dim).
    history: Vec<f64>,
    /// One history per [`Controller::act_batch`] lane, lane after lane
    /// (grown, zeroed, on the first call with more lanes; zeroed by reset).
    lane_history: Vec<f64>,
    /// Scratch of [`Controller::act_batch`]: one block's activations
    /// (feature-major, the widest layer each), g(x) of the odd form's
    /// first pass, and one sample's raw outputs; sized once here.
    block: [Vec<Lanes>; 2],
    block_g: Vec<Lanes>,
    g_one: Vec<f32>,
    /// What this CPU runs the block forward pass with.
    simd: Simd,
    /// Scratch of [`Policy::act_raw`] / [`Policy::peek_raw`]: the
    /// observation (obs_dim) and the command a (act_dim).
    raw_obs: Vec<f64>,
    raw_a: Vec<f64>,
    /// The io's integral-of-error observations over the episode
    /// ([`TaskIo::observe_full`]): advanced by [`Policy::act_raw`] and
    /// [`Policy::record`], cleared by reset.
    integral: IntegralState,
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
        let out = file.layers.last().map_or(0, |l| l.outputs);
        let inputs = file.layers.first().map_or(0, |l| l.inputs);
        let mut p = Self {
            name,
            bufs: [vec![0.0; width], vec![0.0; width]],
            offset: vec![0.0; out],
            g: vec![0.0; out],
            mirror: vec![0.0; inputs],
            y: vec![0.0; out],
            x: vec![0.0; inputs],
            history: vec![0.0; file.history * out],
            lane_history: Vec::new(),
            block: [vec![[0.0; BLOCK]; width], vec![[0.0; BLOCK]; width]],
            block_g: vec![[0.0; BLOCK]; out],
            g_one: vec![0.0; out],
            simd: detect_simd(),
            raw_obs: vec![0.0; file.obs_scale.len()],
            raw_a: vec![0.0; out],
            integral: file.io.as_ref().map(IntegralState::new).unwrap_or_default(),
            file,
        };
        if let Some(z) = &p.file.actor_zero {
            if z.form == ZeroForm::Subtract {
                let x_ref = z.x_ref.clone();
                let g = raw_forward(&p.file.layers, &mut p.bufs, &x_ref);
                p.offset.copy_from_slice(g);
            }
        }
        Ok(p)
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

    /// The task's controller-side interface, if the file has one.
    pub fn io(&self) -> Option<&TaskIo> {
        self.file.io.as_ref()
    }

    /// The number of setpoints [`Policy::act_raw`] takes (0 without io).
    pub fn setpoint_dim(&self) -> usize {
        self.file.io.as_ref().map_or(0, |io| io.setpoints.len())
    }

    /// The command from raw plant values, as a deployed controller acts:
    /// `obs = io.observe(raw, setpoints)` ([`TaskIo::observe`]), the
    /// command a of [`Controller::act`] for `obs` (the history advances and
    /// records a), `u = io.actuate(a)` ([`TaskIo::actuate`], the physical
    /// command). Without io, `raw` is the observation, `setpoints` is empty
    /// and `u` is `Controller::act`'s command, bit for bit. `raw` has
    /// obs_dim values, `setpoints` [`Policy::setpoint_dim`], `u` act_dim.
    /// Allocation-free.
    pub fn act_raw(&mut self, raw: &[f64], setpoints: &[f64], u: &mut [f64]) {
        let mut a = std::mem::take(&mut self.raw_a);
        self.peek_raw(raw, setpoints, &mut a, u);
        self.record(&a);
        self.raw_a = a;
    }

    /// [`Policy::act_raw`] without advancing the history (as
    /// [`Controller::peek`]), also writing the command a (what
    /// [`Policy::record`] takes when the command was held over a step): the
    /// controller FMU's output at a communication point.
    pub fn peek_raw(&mut self, raw: &[f64], setpoints: &[f64], a: &mut [f64], u: &mut [f64]) {
        let mut obs = std::mem::take(&mut self.raw_obs);
        match &self.file.io {
            Some(io) => io.observe_full(&mut self.integral, raw, setpoints, &mut obs),
            None => {
                assert!(setpoints.is_empty(), "policy: no io, so no setpoints");
                obs.copy_from_slice(raw);
            }
        }
        Controller::peek(self, &obs, a);
        self.raw_obs = obs;
        match &self.file.io {
            Some(io) => io.actuate(a, u),
            None => u.copy_from_slice(a),
        }
    }

    /// The action history's length k (commands; 0 = none).
    pub fn history_len(&self) -> usize {
        self.file.history
    }

    /// The action history of [`Controller::act`]: the last k commands,
    /// newest first (k·act_dim values; zeros after a reset).
    pub fn history(&self) -> &[f64] {
        &self.history
    }

    /// Replaces the action history of [`Controller::act`] (a saved
    /// controller state coming back); `h` is k·act_dim values, newest first.
    pub fn set_history(&mut self, h: &[f64]) {
        assert_eq!(h.len(), self.history.len(), "policy: history width");
        self.history.copy_from_slice(h);
    }

    /// Records `u` as the newest command of the history of
    /// [`Controller::act`] without acting: with [`Controller::peek`] the two
    /// halves of `act`, for a sampled controller whose output is read at a
    /// communication point and held over the following step (the controller
    /// FMU).
    pub fn record(&mut self, u: &[f64]) {
        push_history(&mut self.history, u);
        if self.integral_width() > 0 {
            self.integral.commit(u);
        }
    }

    /// The number of values of [`Policy::integral_values`]: the integrals,
    /// the last command and the flag; 0 without integrals.
    pub fn integral_width(&self) -> usize {
        self.file
            .io
            .as_ref()
            .and_then(|io| io.integral.as_ref())
            .map_or(0, |ig| ig.inputs.len() + self.act_dim() + 1)
    }

    /// The integral-of-error observations' state as values (a saved
    /// controller state): the committed integrals z, the last command, then
    /// 1.0 if a command was committed since the reset, else 0.0. Empty
    /// without integrals.
    pub fn integral_values(&self) -> Vec<f64> {
        if self.integral_width() == 0 {
            return Vec::new();
        }
        let (z, a, has_a) = self.integral.parts();
        let mut v = z.to_vec();
        v.extend_from_slice(a);
        v.push(if has_a { 1.0 } else { 0.0 });
        v
    }

    /// Restores [`Policy::integral_values`]; refuses values of another
    /// width, a non-finite value, |z| past its limit or a command outside
    /// [−1, 1].
    pub fn set_integral_values(&mut self, v: &[f64]) -> Result<(), String> {
        let Some(ig) = self.file.io.as_ref().and_then(|io| io.integral.as_ref()) else {
            return if v.is_empty() {
                Ok(())
            } else {
                Err("integral values for a policy without integrals".into())
            };
        };
        let (n, k) = (ig.inputs.len(), self.act_dim());
        if v.len() != self.integral_width() {
            return Err(format!(
                "{} integral values, this policy keeps {}",
                v.len(),
                self.integral_width()
            ));
        }
        let (z, rest) = v.split_at(n);
        let (a, flag) = rest.split_at(k);
        let within = |x: f64, l: f64| x.abs() <= l;
        if !z.iter().zip(&ig.limit).all(|(z, l)| within(*z, *l))
            || !a.iter().all(|a| within(*a, 1.0))
            || !(flag[0] == 0.0 || flag[0] == 1.0)
        {
            return Err("integral values out of range".into());
        }
        self.integral.set_parts(z, a, flag[0] == 1.0);
        Ok(())
    }

    /// The command for `obs` with the history `hist` (the network input
    /// built by [`network_input`], the correction, [`command`]).
    fn command_with(&mut self, obs: &[f64], hist: &[f64], u: &mut [f64]) {
        assert!(obs.len() == self.obs_dim(), "policy: observation width");
        let mut x = std::mem::take(&mut self.x);
        network_input(&self.file.obs_scale, obs, hist, &mut x);
        // Moved out and back (no allocation): y borrows self.
        let base = self.file.base.take();
        let gate = self.file.residual_gate.take();
        let bound = self.file.residual_bound;
        let y = self.forward_scaled(&x);
        command(base.as_ref(), bound, gate.as_ref(), obs, y, u);
        self.file.base = base;
        self.file.residual_gate = gate;
        self.x = x;
    }

    /// The setpoint correction's form.
    pub fn zero_form(&self) -> ZeroForm {
        self.file
            .actor_zero
            .as_ref()
            .map_or(ZeroForm::None, |z| z.form)
    }

    /// The policy output π(x) (f32) for an already scaled input, with the
    /// setpoint correction applied.
    pub fn forward_scaled(&mut self, x: &[f32]) -> &[f32] {
        let Some(z) = &self.file.actor_zero else {
            return raw_forward(&self.file.layers, &mut self.bufs, x);
        };
        match z.form {
            ZeroForm::None => raw_forward(&self.file.layers, &mut self.bufs, x),
            ZeroForm::Subtract => {
                let g = raw_forward(&self.file.layers, &mut self.bufs, x);
                ZeroForm::Subtract.finish(z.activation, g, &self.offset, &mut self.y);
                &self.y
            }
            ZeroForm::Odd => {
                ZeroForm::mirror(x, &z.x_ref, &mut self.mirror);
                let g = raw_forward(&self.file.layers, &mut self.bufs, x);
                self.g.copy_from_slice(g);
                let gm = raw_forward(&self.file.layers, &mut self.bufs, &self.mirror);
                ZeroForm::Odd.finish(z.activation, &self.g, gm, &mut self.y);
                &self.y
            }
        }
    }
}

/// g(x): the layers' single-sample forward pass through [`dense`].
fn raw_forward<'b>(layers: &[Layer], bufs: &'b mut [Vec<f32>; 2], x: &[f32]) -> &'b [f32] {
    let [a, b] = bufs;
    a[..x.len()].copy_from_slice(x);
    let mut width = x.len();
    for layer in layers {
        dense(layer, &a[..width], &mut b[..layer.outputs]);
        width = layer.outputs;
        std::mem::swap(a, b);
    }
    &a[..width]
}

/// g(x) for a block of scaled inputs (`bufs[0][..inputs]`, feature-major)
/// through [`dense_block_avx2`] or [`dense_block_avx512`]; returns which
/// buffer holds the outputs. Every sample's outputs are bit for bit
/// [`raw_forward`]'s.
///
/// # Safety
/// The CPU must have the instruction set `simd` names (not `None`).
#[cfg(target_arch = "x86_64")]
unsafe fn block_forward(simd: Simd, layers: &[Layer], bufs: &mut [Vec<Lanes>; 2]) -> usize {
    let mut cur = 0;
    for layer in layers {
        let [a, b] = bufs;
        let (src, dst) = if cur == 0 { (a, b) } else { (b, a) };
        let (w, bias, n, act) = (&layer.weights, &layer.bias, layer.inputs, layer.activation);
        let (x, y) = (&src[..layer.inputs], &mut dst[..layer.outputs]);
        match simd {
            // SAFETY: the caller guarantees AVX2.
            Simd::Avx2 => unsafe { dense_block_avx2(w, bias, n, act, x, y) },
            // SAFETY: the caller guarantees AVX-512F.
            Simd::Avx512 => unsafe { dense_block_avx512(w, bias, n, act, x, y) },
            Simd::None => unreachable!("no block pass without SIMD"),
        }
        cur = 1 - cur;
    }
    cur
}

/// [`dense_raw`] on a block of [`BLOCK`] samples stored feature-major
/// (`x[i][s]`: input i of sample s), in SIMD registers `V` of
/// `V::LANES` samples each (a block is `BLOCK / V::LANES` of them), the
/// weight broadcast. Sample s's outputs are bit for bit [`dense_raw`]'s for
/// its input: each sum is the same sum as [`dot`]'s — a multiply and an add
/// per product (never fused), lane k of [`dot`] is accumulator k here, the
/// same reduction tree, the tail added in order, then the bias — and the
/// activation is the scalar [`Activation::apply`]. No shuffles: the SIMD
/// lanes are samples. The one body of [`dense_block_avx2`] and
/// [`dense_block_avx512`].
///
/// # Safety
/// The CPU must have `V`'s instruction set.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dense_block_simd<V: simd::Vf32>(
    w: &[f32],
    b: &[f32],
    inputs: usize,
    act: Activation,
    x: &[Lanes],
    y: &mut [Lanes],
) {
    assert_eq!(x.len(), inputs, "dense: input width");
    assert_eq!(w.len(), inputs * y.len(), "dense: weight shape");
    assert_eq!(b.len(), y.len(), "dense: bias width");
    const { assert!(BLOCK.is_multiple_of(V::LANES), "a block is whole registers") };
    let full = inputs - inputs % 8;
    for ((row, &bias), out) in w.chunks_exact(inputs).zip(b).zip(y.iter_mut()) {
        let mut lanes = [0.0f32; BLOCK];
        for h in (0..BLOCK).step_by(V::LANES) {
            // SAFETY: the caller guarantees `V`'s instruction set; every load
            // and store at offset h of a `[f32; BLOCK]` touches its floats
            // h..h + V::LANES ≤ BLOCK.
            unsafe {
                let mut acc = [V::zero(); 8];
                for (wc, xc) in row[..full].chunks_exact(8).zip(x[..full].chunks_exact(8)) {
                    for k in 0..8 {
                        acc[k] = acc[k].add(V::splat(wc[k]).mul(V::load(xc[k].as_ptr().add(h))));
                    }
                }
                let mut sum = (acc[0].add(acc[4]).add(acc[1].add(acc[5])))
                    .add(acc[2].add(acc[6]).add(acc[3].add(acc[7])));
                for (&wi, xi) in row[full..].iter().zip(&x[full..]) {
                    sum = sum.add(V::splat(wi).mul(V::load(xi.as_ptr().add(h))));
                }
                V::splat(bias).add(sum).store(lanes.as_mut_ptr().add(h));
            }
        }
        for (o, l) in out.iter_mut().zip(lanes) {
            *o = act.apply(l);
        }
    }
}

/// [`dense_block_simd`] in AVX2 registers (two `__m256` per feature).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dense_block_avx2(
    w: &[f32],
    b: &[f32],
    inputs: usize,
    act: Activation,
    x: &[Lanes],
    y: &mut [Lanes],
) {
    // SAFETY: the caller guarantees AVX2.
    unsafe { dense_block_simd::<std::arch::x86_64::__m256>(w, b, inputs, act, x, y) }
}

/// [`dense_block_simd`] in AVX-512 registers (one `__m512` per feature).
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dense_block_avx512(
    w: &[f32],
    b: &[f32],
    inputs: usize,
    act: Activation,
    x: &[Lanes],
    y: &mut [Lanes],
) {
    // SAFETY: the caller guarantees AVX-512F.
    unsafe { dense_block_simd::<std::arch::x86_64::__m512>(w, b, inputs, act, x, y) }
}

/// The SIMD registers of the block pass: the six operations it needs.
#[cfg(target_arch = "x86_64")]
mod simd {
    use std::arch::x86_64::{
        __m256, __m512, _mm256_add_ps, _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps,
        _mm256_setzero_ps, _mm256_storeu_ps, _mm512_add_ps, _mm512_loadu_ps, _mm512_mul_ps,
        _mm512_set1_ps, _mm512_setzero_ps, _mm512_storeu_ps,
    };

    /// A register of `LANES` f32 lanes. Every method needs the register's
    /// instruction set; `load` / `store` need `LANES` floats at the pointer.
    pub(super) trait Vf32: Copy {
        /// Lanes per register.
        const LANES: usize;
        /// All lanes 0.
        unsafe fn zero() -> Self;
        /// All lanes `x`.
        unsafe fn splat(x: f32) -> Self;
        /// `LANES` floats from `p` (unaligned).
        unsafe fn load(p: *const f32) -> Self;
        /// The lanes to `p` (unaligned).
        unsafe fn store(self, p: *mut f32);
        /// Lane-wise sum (one rounding per lane).
        unsafe fn add(self, o: Self) -> Self;
        /// Lane-wise product (one rounding per lane).
        unsafe fn mul(self, o: Self) -> Self;
    }

    /// Defines [`Vf32`] for one register type from its intrinsics.
    macro_rules! vf32 {
        ($t:ty, $feature:literal, $lanes:literal, $zero:ident, $splat:ident, $load:ident,
         $store:ident, $add:ident, $mul:ident) => {
            impl Vf32 for $t {
                const LANES: usize = $lanes;
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn zero() -> Self {
                    $zero()
                }
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn splat(x: f32) -> Self {
                    $splat(x)
                }
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn load(p: *const f32) -> Self {
                    // SAFETY: the caller guarantees LANES floats at `p`.
                    unsafe { $load(p) }
                }
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn store(self, p: *mut f32) {
                    // SAFETY: the caller guarantees room for LANES floats.
                    unsafe { $store(p, self) }
                }
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn add(self, o: Self) -> Self {
                    $add(self, o)
                }
                #[inline]
                #[target_feature(enable = $feature)]
                unsafe fn mul(self, o: Self) -> Self {
                    $mul(self, o)
                }
            }
        };
    }

    vf32!(
        __m256,
        "avx2",
        8,
        _mm256_setzero_ps,
        _mm256_set1_ps,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_add_ps,
        _mm256_mul_ps
    );
    vf32!(
        __m512,
        "avx512f",
        16,
        _mm512_setzero_ps,
        _mm512_set1_ps,
        _mm512_loadu_ps,
        _mm512_storeu_ps,
        _mm512_add_ps,
        _mm512_mul_ps
    );
}

/// The widest instruction set of the block forward pass this CPU has.
fn detect_simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Simd::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
    }
    Simd::None
}

impl Policy {
    /// The block forward pass; only called when `simd` is not `None`.
    fn block_forward(&mut self) -> usize {
        assert!(
            self.simd != Simd::None,
            "policy: the block forward pass needs SIMD"
        );
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `simd` names an instruction set `detect_simd` found on
            // this CPU at construction (a test may lower it, never raise it).
            unsafe { block_forward(self.simd, &self.file.layers, &mut self.block) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("detect_simd is None off x86_64")
    }

    /// Loads block input lane `s` with the network input of `obs` and the
    /// history `hist` ([`network_input`], as [`Controller::act`] builds it;
    /// mirrored about x_ref when `mirror`).
    fn load_lane(&mut self, s: usize, obs: &[f64], hist: &[f64], mirror: bool) {
        network_input(&self.file.obs_scale, obs, hist, &mut self.x);
        let x = match (mirror, &self.file.actor_zero) {
            (true, Some(z)) => {
                ZeroForm::mirror(&self.x, &z.x_ref, &mut self.mirror);
                &self.mirror
            }
            _ => &self.x,
        };
        for (lane, &xi) in self.block[0].iter_mut().zip(x) {
            lane[s] = xi;
        }
    }
}

impl Controller for Policy {
    fn name(&self) -> &str {
        &self.name
    }
    /// With AVX-512 or AVX2: blocks of [`BLOCK`] observations through one
    /// forward pass each (the samples in the SIMD lanes); without:
    /// [`Policy::act`] on each.
    /// Either way the commands are bit for bit those of [`Policy::act`], and
    /// nothing is allocated (but on the first call with more lanes than
    /// before, for a policy with action history). Lane i (the i-th
    /// observation) keeps its own action history, apart from `act`'s.
    fn act_batch(&mut self, n: usize, obs: &[f64], u: &mut [f64]) {
        let (od, ad) = (self.obs_dim(), self.act_dim());
        assert_eq!(obs.len(), n * od, "policy: observation batch shape");
        assert_eq!(u.len(), n * ad, "policy: command batch shape");
        let hk = self.history.len();
        if self.lane_history.len() < n * hk {
            self.lane_history.resize(n * hk, 0.0);
        }
        let mut lanes = std::mem::take(&mut self.lane_history);
        let form = self.zero_form();
        let activation = self.file.actor_zero.as_ref().map(|z| z.activation);
        // Moved out for the block path (its y borrows self) and back around
        // the one-sample path (which reads it from the file): no allocation.
        let mut base = self.file.base.take();
        let mut gate = self.file.residual_gate.take();
        let bound = self.file.residual_bound;
        for (b, (obs_b, u_b)) in obs
            .chunks(BLOCK * od)
            .zip(u.chunks_mut(BLOCK * ad))
            .enumerate()
        {
            let m = obs_b.len() / od;
            let hist_b = &mut lanes[b * BLOCK * hk..(b * BLOCK + m) * hk];
            let hist = |s: usize| s * hk..(s + 1) * hk;
            // Without SIMD, or for a block this empty (a block costs about
            // as much as two or three single passes): one at a time.
            if self.simd == Simd::None || m < MIN_BLOCK_FILL {
                for (s, (o, ui)) in obs_b
                    .chunks_exact(od)
                    .zip(u_b.chunks_exact_mut(ad))
                    .enumerate()
                {
                    self.file.base = base.take();
                    self.file.residual_gate = gate.take();
                    self.command_with(o, &hist_b[hist(s)], ui);
                    base = self.file.base.take();
                    gate = self.file.residual_gate.take();
                    push_history(&mut hist_b[hist(s)], ui);
                }
                continue;
            }
            for (s, o) in obs_b.chunks_exact(od).enumerate() {
                self.load_lane(s, o, &hist_b[hist(s)], false);
            }
            let mut out = self.block_forward();
            if form == ZeroForm::Odd {
                self.block_g.copy_from_slice(&self.block[out][..ad]);
                for (s, o) in obs_b.chunks_exact(od).enumerate() {
                    self.load_lane(s, o, &hist_b[hist(s)], true);
                }
                out = self.block_forward();
            }
            for s in 0..m {
                for (g, lanes) in self.g_one.iter_mut().zip(&self.block[out]) {
                    *g = lanes[s];
                }
                let y: &[f32] = match (form, activation) {
                    (ZeroForm::Subtract, Some(act)) => {
                        ZeroForm::Subtract.finish(act, &self.g_one, &self.offset, &mut self.y);
                        &self.y
                    }
                    (ZeroForm::Odd, Some(act)) => {
                        // g(x) from the first pass; g_one holds g(mirror).
                        for (g, lanes) in self.g.iter_mut().zip(&self.block_g) {
                            *g = lanes[s];
                        }
                        ZeroForm::Odd.finish(act, &self.g, &self.g_one, &mut self.y);
                        &self.y
                    }
                    _ => &self.g_one,
                };
                let ui = &mut u_b[s * ad..(s + 1) * ad];
                command(
                    base.as_ref(),
                    bound,
                    gate.as_ref(),
                    &obs_b[s * od..(s + 1) * od],
                    y,
                    ui,
                );
                push_history(&mut hist_b[hist(s)], ui);
            }
        }
        self.lane_history = lanes;
        self.file.base = base;
        self.file.residual_gate = gate;
    }
    /// The command for `obs` and the history; then records it.
    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        self.peek(obs, u);
        push_history(&mut self.history, u);
    }
    /// The command `act` would write, the history left as it is.
    fn peek(&mut self, obs: &[f64], u: &mut [f64]) {
        let h = std::mem::take(&mut self.history);
        self.command_with(obs, &h, u);
        self.history = h;
    }
    /// Zeros the action histories (`act`'s and every lane's).
    fn reset(&mut self) {
        self.history.fill(0.0);
        self.lane_history.fill(0.0);
        self.integral.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A named law as a residual's base (the last: a rate-limited one).
    const LAW: NamedLaw = NamedLaw::ALL[NamedLaw::ALL.len() - 1];

    #[test]
    fn a_base_law_is_a_name_or_a_pid_and_a_wrong_one_says_which() {
        let text = format!("\"{}\"", LAW.name());
        let law: BaseLaw = serde_json::from_str(&text).unwrap();
        assert_eq!(law, BaseLaw::Named(LAW));
        assert_eq!(serde_json::to_string(&law).unwrap(), text);
        for bad in ["\"pdd\"", "{\"pi\": {}}", "{}", "3"] {
            let e = serde_json::from_str::<BaseLaw>(bad)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("base law") && (bad.len() < 3 || !e.contains("untagged")),
                "{bad}: {e}"
            );
        }
    }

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
            actor_zero: None,
            base: None,
            residual_bound: 1.0,
            residual_gate: None,
            history: 0,
            io: None,
            meta: serde_json::json!({"preset": "tiny"}),
        }
    }

    /// `tiny` with a linear last layer and a setpoint correction.
    fn tiny_zero(form: ZeroForm) -> PolicyFile {
        let mut f = tiny();
        f.layers[1].activation = Activation::Linear;
        f.layers[1].bias = vec![0.3];
        f.actor_zero = Some(ActorZero {
            form,
            x_ref: vec![0.0, 0.0],
            activation: Activation::Tanh,
        });
        f
    }

    /// A 6 → 37 → 20 → 3 network with pseudo-random weights (widths that
    /// are not multiples of the 8 summation lanes).
    fn random_file(seed: u64, form: ZeroForm, base: Option<BaseLaw>) -> PolicyFile {
        random_file_k(seed, form, base, 0)
    }

    /// [`random_file`] with an action history of k commands (6 + 3k inputs).
    fn random_file_k(seed: u64, form: ZeroForm, base: Option<BaseLaw>, k: usize) -> PolicyFile {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.8
        };
        let dims = [6 + 3 * k, 37, 20, 3];
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, d)| Layer {
                inputs: d[0],
                outputs: d[1],
                activation: if i == 2 {
                    Activation::Linear
                } else {
                    Activation::Relu
                },
                weights: (0..d[0] * d[1]).map(|_| next()).collect(),
                bias: (0..d[1]).map(|_| next()).collect(),
            })
            .collect();
        PolicyFile {
            format: FORMAT.into(),
            obs_scale: vec![0.52, 0.52, 0.79, 1.0, 1.0, 1.0],
            layers,
            actor_zero: form.is_corrected().then(|| ActorZero {
                form,
                x_ref: vec![0.0; 6 + 3 * k],
                activation: Activation::Tanh,
            }),
            base,
            residual_bound: 1.0,
            residual_gate: None,
            history: k,
            io: None,
            meta: serde_json::json!({}),
        }
    }

    /// Observation s of lane i at step t (varied, some saturating).
    fn obs_at(t: usize, i: usize, a: usize) -> f64 {
        (((t * 31 + i * 7 + a) as f64) * 0.37).sin() * (1 + (i + a) % 3) as f64
    }

    const CASES: [(ZeroForm, Option<BaseLaw>); 5] = [
        (ZeroForm::None, None),
        (ZeroForm::Subtract, None),
        (ZeroForm::Odd, None),
        (ZeroForm::Subtract, Some(BaseLaw::Named(LAW))),
        (ZeroForm::Odd, Some(BaseLaw::Named(NamedLaw::Pd))),
    ];

    #[test]
    fn a_history_batch_acts_bit_for_bit_as_one_policy_per_lane() {
        for (c, (form, base)) in CASES.into_iter().enumerate() {
            for k in [1usize, 2, 3] {
                let file = random_file_k(40 + c as u64, form, base.clone(), k);
                let fast = Policy::new(file.clone()).unwrap();
                for level in [Simd::Avx512, Simd::Avx2, Simd::None] {
                    if simd_rank(level) > simd_rank(fast.simd) {
                        continue;
                    }
                    let mut batch = Policy {
                        simd: level,
                        ..fast.clone()
                    };
                    let mut singles: Vec<Policy> = (0..40)
                        .map(|_| Policy::new(file.clone()).unwrap())
                        .collect();
                    // Batch sizes change between steps: the lanes keep their
                    // histories, a larger n grows them (new lanes start at 0).
                    for (t, n) in [3usize, 17, 17, 33, 5, 40, 40, 16, 2, 40]
                        .into_iter()
                        .enumerate()
                    {
                        if t == 7 {
                            batch.reset();
                            singles.iter_mut().for_each(Controller::reset);
                        }
                        let obs: Vec<f64> = (0..n * 6).map(|j| obs_at(t, j / 6, j % 6)).collect();
                        let mut u = vec![f64::NAN; n * 3];
                        batch.act_batch(n, &obs, &mut u);
                        for (i, single) in singles.iter_mut().take(n).enumerate() {
                            let mut one = [0.0; 3];
                            single.act(&obs[i * 6..(i + 1) * 6], &mut one);
                            for a in 0..3 {
                                assert_eq!(
                                    u[i * 3 + a].to_bits(),
                                    one[a].to_bits(),
                                    "{form:?} {base:?} k {k} {level:?}: step {t}, batch {n}, lane {i}, axis {a}"
                                );
                            }
                        }
                    }
                    // The batch's lanes never touched `act`'s own history.
                    assert!(batch.history().iter().all(|h| *h == 0.0));
                }
            }
        }
    }

    #[test]
    fn the_history_is_the_last_commands_newest_first_and_reset_zeros_it() {
        let mut p = Policy::new(random_file_k(3, ZeroForm::Subtract, None, 2)).unwrap();
        assert_eq!(p.history_len(), 2);
        let mut us = Vec::new();
        for t in 0..4 {
            let obs: Vec<f64> = (0..6).map(|a| obs_at(t, 0, a)).collect();
            // act = the forward pass of [obs / c, history] (by hand), then a push.
            let mut x = vec![0.0f32; 12];
            network_input(&p.file().obs_scale, &obs, p.history(), &mut x);
            for (i, &xi) in x[..6].iter().enumerate() {
                assert_eq!(xi, (obs[i] / p.file().obs_scale[i]) as f32);
            }
            let want: Vec<f64> = p
                .forward_scaled(&x)
                .iter()
                .map(|&a| f64::from(a).clamp(-1.0, 1.0))
                .collect();
            let mut peeked = [0.0; 3];
            p.peek(&obs, &mut peeked);
            let mut u = [0.0; 3];
            p.act(&obs, &mut u);
            assert_eq!(u.to_vec(), want, "step {t}");
            assert_eq!(peeked, u, "peek is act without the push");
            us.push(u);
            let h = p.history();
            assert_eq!(&h[..3], &us[t][..]);
            if t > 0 {
                assert_eq!(&h[3..], &us[t - 1][..]);
            } else {
                assert_eq!(&h[3..], &[0.0; 3]);
            }
        }
        p.reset();
        assert_eq!(p.history(), &[0.0; 6]);
        p.set_history(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
        p.record(&[-1.0, 0.0, 1.0]);
        assert_eq!(p.history(), &[-1.0, 0.0, 1.0, 0.1, 0.2, 0.3]);
    }

    #[test]
    fn the_residual_history_records_the_final_command() {
        let mut p = Policy::new(random_file_k(
            5,
            ZeroForm::Subtract,
            Some(BaseLaw::Named(LAW)),
            1,
        ))
        .unwrap();
        let obs = [0.4, -0.3, 0.2, 0.1, 0.0, -0.2];
        let mut u = [0.0; 3];
        p.act(&obs, &mut u);
        assert_eq!(p.history(), &u[..]);
        assert!(u.iter().any(|x| *x != 0.0));
    }

    #[test]
    fn corrected_history_policies_are_exactly_zero_at_the_all_zero_input() {
        for form in [ZeroForm::Subtract, ZeroForm::Odd] {
            for base in [None, Some(BaseLaw::Named(LAW))] {
                let mut p = Policy::new(random_file_k(7, form, base.clone(), 2)).unwrap();
                let mut u = [1.0; 3];
                p.act(&[0.0; 6], &mut u);
                assert_eq!(u, [0.0; 3], "{form:?} {base:?}");
                // With a past command the zero observation is no setpoint.
                p.set_history(&[0.5, -0.5, 0.25, 0.0, 0.0, 0.0]);
                p.act(&[0.0; 6], &mut u);
                assert_ne!(u, [0.0; 3], "{form:?} {base:?}");
            }
        }
    }

    /// A servo-like io for a 6-observation, 3-command file: input 0 an
    /// error against setpoint 0 (wrapped), input 1 against setpoint 1,
    /// the rest raw; outputs: the identity, an asymmetric range with a trim,
    /// a shifted range.
    fn io6() -> TaskIo {
        use crate::io::{IoInput, IoOutput, IoSetpoint};
        TaskIo {
            integral: None,
            inputs: (0..6)
                .map(|i| IoInput {
                    name: format!("y{i}"),
                    plant: format!("y{i}_meas"),
                    setpoint: (i < 2).then_some(i),
                    wrap: i == 0,
                })
                .collect(),
            setpoints: vec![
                IoSetpoint {
                    name: "r0".into(),
                    start: 1.0,
                },
                IoSetpoint {
                    name: "r1".into(),
                    start: -0.5,
                },
            ],
            outputs: vec![
                IoOutput {
                    name: "u0".into(),
                    range: [-1.0, 1.0],
                    trim: 0.0,
                },
                IoOutput {
                    name: "u1".into(),
                    range: [0.0, 12.0],
                    trim: 3.0,
                },
                IoOutput {
                    name: "u2".into(),
                    range: [-0.2, 0.6],
                    trim: 0.0,
                },
            ],
        }
    }

    #[test]
    fn act_raw_without_io_is_act_bit_for_bit() {
        for (k, base) in [(0, None), (2, None), (1, Some(BaseLaw::Named(LAW)))] {
            let f = random_file_k(11, ZeroForm::Subtract, base, k);
            let (mut p, mut q) = (Policy::new(f.clone()).unwrap(), Policy::new(f).unwrap());
            for t in 0..6 {
                let obs: Vec<f64> = (0..6).map(|a| obs_at(t, 0, a)).collect();
                let (mut u, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                if t % 2 == 0 {
                    p.act(&obs, &mut u);
                    q.act_raw(&obs, &[], &mut v);
                } else {
                    p.peek(&obs, &mut u);
                    q.peek_raw(&obs, &[], &mut a, &mut v);
                    assert_eq!(a.map(f64::to_bits), v.map(f64::to_bits));
                }
                assert_eq!(u.map(f64::to_bits), v.map(f64::to_bits), "k {k} step {t}");
                assert_eq!(p.history(), q.history());
            }
        }
    }

    #[test]
    fn act_raw_is_observe_then_act_then_actuate() {
        let mut f = random_file_k(4, ZeroForm::Odd, None, 2);
        f.io = Some(io6());
        let mut p = Policy::new(f.clone()).unwrap();
        // The same network without io, acting on the observation by hand.
        let mut plain = Policy::new(PolicyFile { io: None, ..f }).unwrap();
        let io = io6();
        assert_eq!(p.io(), Some(&io));
        assert_eq!(p.setpoint_dim(), 2);
        assert_eq!(plain.setpoint_dim(), 0);
        for t in 0..8 {
            let raw: Vec<f64> = (0..6).map(|a| 4.0 * obs_at(t, 1, a)).collect();
            let sp = [0.3 * t as f64 - 1.0, 0.25];
            let mut obs = [0.0; 6];
            io.observe(&raw, &sp, &mut obs);
            let (mut a, mut want) = ([0.0; 3], [0.0; 3]);
            plain.act(&obs, &mut a);
            io.actuate(&a, &mut want);
            let (mut peeked_a, mut peeked_u, mut u) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            p.peek_raw(&raw, &sp, &mut peeked_a, &mut peeked_u);
            p.act_raw(&raw, &sp, &mut u);
            assert_eq!(u.map(f64::to_bits), want.map(f64::to_bits), "step {t}");
            assert_eq!(peeked_u, u);
            assert_eq!(peeked_a, a);
            // The history holds the commands a, not the physical u.
            assert_eq!(&p.history()[..3], &a[..]);
            assert_eq!(p.history(), plain.history());
            assert_eq!(u[0], a[0], "the identity output");
            assert!(u[1] >= 0.0 && u[1] <= 12.0 && u[2] >= -0.2 && u[2] <= 0.6);
        }
        // Controller::act on a policy with io is still the observation-space act.
        let mut q = Policy::new(PolicyFile {
            io: Some(io6()),
            ..plain.file().clone()
        })
        .unwrap();
        plain.reset();
        let obs = [0.1, -0.2, 0.3, 0.0, 0.5, -0.1];
        let (mut u, mut v) = ([0.0; 3], [0.0; 3]);
        q.act(&obs, &mut u);
        plain.act(&obs, &mut v);
        assert_eq!(u, v);
    }

    #[test]
    fn io_files_are_checked_and_files_without_io_keep_their_bytes() {
        let mut f = random_file_k(2, ZeroForm::Subtract, None, 1);
        let text = serde_json::to_string(&f).unwrap();
        assert!(!text.contains("\"io\""), "{text}");
        f.io = Some(io6());
        assert!(Policy::new(f.clone()).is_ok());
        let text = serde_json::to_string(&f).unwrap();
        assert!(text.contains("\"io\":{\"inputs\""), "{text}");
        let back: PolicyFile = serde_json::from_str(&text).unwrap();
        assert_eq!(back, f);
        let e = |f: PolicyFile| Policy::new(f).unwrap_err().to_string();
        let mut bad = f.clone();
        bad.io.as_mut().unwrap().inputs.pop();
        assert!(
            e(bad).contains(
                "io has 5 observations (inputs and integrals) but obs_scale has 6 values"
            ),
            "inputs"
        );
        let mut bad = f.clone();
        bad.io.as_mut().unwrap().outputs.pop();
        assert!(e(bad).contains("io has 2 outputs but the network gives 3 commands"));
        let mut bad = f.clone();
        bad.io.as_mut().unwrap().outputs[1].trim = 13.0;
        assert!(e(bad).contains("io.outputs[1] (u1): trim 13 is outside its range [0, 12]"));
        let mut bad = random_file_k(2, ZeroForm::None, None, 0);
        bad.format = FORMAT_V1.into();
        bad.io = Some(io6());
        assert!(e(bad).contains("files have no io"));
        // Unknown keys inside io are refused.
        let text = text.replace("\"wrap\":true", "\"wrap\":true,\"scale\":2");
        let err = serde_json::from_str::<PolicyFile>(&text)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `scale`"), "{err}");
    }

    #[test]
    fn the_servo_io_fixture_is_exact_at_the_setpoint_and_acts_through_its_io() {
        for (range, trim, k) in [([-1.0, 1.0], 0.0, 0), ([-2.0, 6.0], 0.5, 2)] {
            let text = rsddpg_fixtures::servo_io_policy(range, trim, k);
            let f: PolicyFile = serde_json::from_str(&text).unwrap();
            let mut p = Policy::new(f).unwrap();
            assert_eq!((p.obs_dim(), p.act_dim(), p.setpoint_dim()), (2, 1, 1));
            let mut u = [f64::NAN];
            // theta_meas = theta_ref, at rest: the trim exactly.
            p.act_raw(&[0.3, 0.0], &[0.3], &mut u);
            assert_eq!(u[0], trim);
            p.act_raw(&[0.0, 0.0], &[0.8], &mut u);
            assert!(
                u[0] != trim && u[0] >= range[0] && u[0] <= range[1],
                "{u:?}"
            );
        }
    }

    #[test]
    fn history_files_are_checked() {
        let good = random_file_k(1, ZeroForm::Odd, None, 2);
        assert!(Policy::new(good.clone()).is_ok());
        let text = serde_json::to_string(&good).unwrap();
        assert!(text.contains("\"history\":2"), "{text}");
        // The first layer must take obs_dim + k·act_dim inputs.
        let mut bad = good.clone();
        bad.history = 3;
        let e = Policy::new(bad).unwrap_err().to_string();
        assert!(
            e.contains("the first layer takes 12 inputs, but obs_scale (6 values) and history 3 × 3 commands make 15"),
            "{e}"
        );
        let mut bad = random_file_k(1, ZeroForm::None, None, 0);
        bad.history = 1;
        assert!(Policy::new(bad).is_err());
        // x_ref's history part is the zero command.
        let mut bad = good.clone();
        bad.actor_zero.as_mut().unwrap().x_ref[7] = 0.1;
        let e = Policy::new(bad).unwrap_err().to_string();
        assert!(e.contains("history part"), "{e}");
        // x_ref spans the whole input.
        let mut bad = good.clone();
        bad.actor_zero.as_mut().unwrap().x_ref.truncate(6);
        assert!(Policy::new(bad).is_err());
        // /1 files have none.
        let mut bad = random_file_k(1, ZeroForm::None, None, 2);
        bad.format = FORMAT_V1.into();
        assert!(Policy::new(bad).is_err());
    }

    #[test]
    fn push_history_shifts_and_an_empty_history_stays_empty() {
        let mut h = [1.0, 2.0, 3.0, 4.0];
        push_history(&mut h, &[5.0, 6.0]);
        assert_eq!(h, [5.0, 6.0, 1.0, 2.0]);
        push_history(&mut [], &[5.0, 6.0]);
        let mut x = [9.0f32; 3];
        network_input(&[2.0], &[1.0], &[0.1, -0.2], &mut x);
        assert_eq!(x, [0.5, 0.1f64 as f32, -0.2f64 as f32]);
    }

    #[test]
    fn a_batch_acts_bit_for_bit_as_one_observation_at_a_time() {
        for (k, (form, base)) in [
            (ZeroForm::None, None),
            (ZeroForm::Subtract, None),
            (ZeroForm::Odd, None),
            (ZeroForm::Subtract, Some(BaseLaw::Named(LAW))),
            (ZeroForm::Odd, Some(BaseLaw::Named(LAW))),
        ]
        .into_iter()
        .enumerate()
        {
            let mut single_file = random_file(k as u64, form, base.clone());
            // The last case's correction is bounded and gated.
            if k == 4 {
                single_file.residual_bound = 0.3;
                single_file.residual_gate = Some(ResidualGate {
                    inputs: vec![0, 2],
                    width: 0.4,
                });
            }
            let mut single = Policy::new(single_file.clone()).unwrap();
            // Every block pass this CPU has (AVX-512, AVX2), and the portable one.
            let fast = Policy::new(single_file).unwrap();
            let levels: Vec<Policy> = [Simd::Avx512, Simd::Avx2, Simd::None]
                .into_iter()
                .filter(|&l| simd_rank(l) <= simd_rank(fast.simd))
                .map(|l| Policy {
                    simd: l,
                    ..fast.clone()
                })
                .collect();
            let runs: Vec<(Policy, usize)> = [1usize, 3, 4, 7, 15, 16, 17, 33, 2]
                .into_iter()
                .flat_map(|n| levels.iter().map(move |p| (p.clone(), n)))
                .collect();
            for (mut p, n) in runs {
                let obs: Vec<f64> = (0..n * 6)
                    .map(|i| ((i * 7 + n) as f64 * 0.37).sin() * (1 + i % 3) as f64)
                    .collect();
                let mut u = vec![f64::NAN; n * 3];
                p.act_batch(n, &obs, &mut u);
                for i in 0..n {
                    let mut one = [0.0; 3];
                    single.act(&obs[i * 6..(i + 1) * 6], &mut one);
                    for a in 0..3 {
                        assert_eq!(
                            u[i * 3 + a].to_bits(),
                            one[a].to_bits(),
                            "{form:?} {base:?}: batch {n}, sample {i}, axis {a}"
                        );
                    }
                }
            }
        }
    }

    fn simd_rank(s: Simd) -> u8 {
        match s {
            Simd::None => 0,
            Simd::Avx2 => 1,
            Simd::Avx512 => 2,
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn a_block_layer_equals_the_single_sample_layer_bit_for_bit() {
        let have = detect_simd();
        if have == Simd::None {
            eprintln!("no AVX2 on this CPU: the block layer is never used");
            return;
        }
        let f = random_file(9, ZeroForm::None, None);
        let l = &f.layers[1];
        let x: Vec<Lanes> = (0..l.inputs)
            .map(|i| std::array::from_fn(|s| ((i * BLOCK + s) as f32 * 0.13).cos()))
            .collect();
        for level in [Simd::Avx2, Simd::Avx512] {
            if simd_rank(level) > simd_rank(have) {
                continue;
            }
            let mut y = vec![[0.0; BLOCK]; l.outputs];
            let (w, b, n, act) = (&l.weights, &l.bias, l.inputs, l.activation);
            match level {
                // SAFETY: AVX2 was detected (`have` ranks at least AVX2).
                Simd::Avx2 => unsafe { dense_block_avx2(w, b, n, act, &x, &mut y) },
                // SAFETY: AVX-512F was detected (`have` is AVX-512).
                _ => unsafe { dense_block_avx512(w, b, n, act, &x, &mut y) },
            }
            for s in 0..BLOCK {
                let xs: Vec<f32> = x.iter().map(|lanes| lanes[s]).collect();
                let mut one = vec![0.0; l.outputs];
                dense(l, &xs, &mut one);
                for (o, (a, b)) in y.iter().zip(&one).enumerate() {
                    assert_eq!(
                        a[s].to_bits(),
                        b.to_bits(),
                        "{level:?}: sample {s}, output {o}"
                    );
                }
            }
        }
    }

    #[test]
    fn corrected_forms_are_exactly_zero_at_the_setpoint() {
        for form in [ZeroForm::Subtract, ZeroForm::Odd] {
            let mut p = Policy::new(tiny_zero(form)).unwrap();
            let mut u = [1.0];
            p.act(&[0.0, 0.0], &mut u);
            assert_eq!(u[0], 0.0, "{form:?}");
            // Away from it the output is the corrected network.
            // scaled x = (1, 1): g = 1 + 0.3; g(0) = relu(0, 0.25)·1 + 0.3 = 0.55;
            // mirror (−1, −1): h = relu(−1, 1 − 0.5 + 0.25) = (0, 0.75) → g = 1.05
            p.act(&[2.0, 1.0], &mut u);
            let want = match form {
                ZeroForm::Subtract => (1.3f32 - 0.55f32).tanh(),
                _ => (0.5 * (1.3f32 - 1.05f32)).tanh(),
            };
            assert!((u[0] - f64::from(want)).abs() < 1e-6, "{form:?}: {}", u[0]);
        }
    }

    #[test]
    fn a_residual_policy_adds_to_its_base_law() {
        let mut f = tiny_zero(ZeroForm::Subtract);
        // A 6 → 3 network: the first layer reads φ and θ only.
        f.obs_scale = vec![1.0; 6];
        f.layers[0].inputs = 6;
        f.layers[0].weights = vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.5, 0.0, 0.0, 0.0, 0.0];
        f.layers[1].outputs = 3;
        f.layers[1].weights = vec![1.0, 1.0, 0.5, 0.0, -0.2, 0.3];
        f.layers[1].bias = vec![0.3, 0.0, 0.1];
        f.actor_zero.as_mut().unwrap().x_ref = vec![0.0; 6];
        f.base = Some(BaseLaw::Named(LAW));
        let mut p = Policy::new(f.clone()).unwrap();
        let mut plain = Policy::new(PolicyFile { base: None, ..f }).unwrap();
        let obs = [0.1, -0.05, 0.2, 0.3, 0.0, -0.4];
        let (mut u, mut a, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        p.act(&obs, &mut u);
        plain.act(&obs, &mut a);
        LAW.act(&obs, &mut c);
        for i in 0..3 {
            assert_eq!(u[i], (c[i] + a[i]).clamp(-1.0, 1.0), "axis {i}");
        }
        p.act(&[0.0; 6], &mut u);
        assert_eq!(u, [0.0; 3]);
    }

    #[test]
    fn a_bounded_residual_moves_the_command_at_most_its_bound_from_the_base() {
        let mut f = random_file(9, ZeroForm::None, Some(BaseLaw::Named(LAW)));
        // An output layer that saturates: the correction is ±1 before its bound.
        for w in &mut f.layers[2].weights {
            *w *= 50.0;
        }
        let mut full = Policy::new(f.clone()).unwrap();
        let mut bounded = Policy::new(PolicyFile {
            residual_bound: 0.25,
            ..f.clone()
        })
        .unwrap();
        let mut plain = Policy::new(PolicyFile { base: None, ..f }).unwrap();
        let mut most = 0.0f64;
        for k in 0..50 {
            let obs: Vec<f64> = (0..6)
                .map(|i| ((k * 7 + i * 3) % 11) as f64 / 20.0 - 0.25)
                .collect();
            let (mut u, mut b, mut a, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
            full.act(&obs, &mut u);
            bounded.act(&obs, &mut b);
            plain.act(&obs, &mut a);
            LAW.act(&obs, &mut c);
            for i in 0..3 {
                assert_eq!(u[i], (c[i] + a[i]).clamp(-1.0, 1.0), "axis {i}");
                assert_eq!(b[i], (c[i] + 0.25 * a[i]).clamp(-1.0, 1.0), "axis {i}");
                most = most.max((b[i] - c[i].clamp(-1.0, 1.0)).abs());
            }
        }
        assert!(most > 0.2 && most <= 0.25, "{most}");
    }

    #[test]
    fn a_gated_residual_is_the_base_at_the_setpoint_and_whole_far_from_it() {
        let gate = ResidualGate {
            inputs: vec![0, 1],
            width: 0.1,
        };
        assert_eq!(gate.gain(&[0.0, 0.0, 5.0]), 0.0);
        // 1 − 1/e at one width; quadratic near the setpoint; → 1 far off.
        assert!((gate.gain(&[0.1, 0.0, 0.0]) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        assert!((gate.gain(&[1e-4, 0.0, 0.0]) / 1e-6 - 1.0).abs() < 1e-5);
        assert_eq!(gate.gain(&[0.0, -1.0, 0.0]), 1.0);
        let mut f = random_file(11, ZeroForm::None, Some(BaseLaw::Named(LAW)));
        f.residual_gate = Some(ResidualGate {
            inputs: vec![0, 1],
            width: 0.2,
        });
        f.residual_bound = 0.5;
        let mut gated = Policy::new(f.clone()).unwrap();
        let mut plain = Policy::new(PolicyFile {
            base: None,
            residual_gate: None,
            residual_bound: 1.0,
            ..f.clone()
        })
        .unwrap();
        for k in 0..40 {
            let obs: Vec<f64> = (0..6)
                .map(|i| ((k * 5 + i * 3) % 13) as f64 / 15.0 - 0.4)
                .collect();
            let (mut u, mut a, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            gated.act(&obs, &mut u);
            plain.act(&obs, &mut a);
            LAW.act(&obs, &mut c);
            let g = f.residual_gate.as_ref().unwrap().gain(&obs);
            for i in 0..3 {
                assert_eq!(u[i], (c[i] + 0.5 * g * a[i]).clamp(-1.0, 1.0), "axis {i}");
            }
        }
        // At the setpoint of its inputs the command is the base law's.
        let obs = [0.0, 0.0, 0.3, -0.2, 0.1, 0.05];
        let (mut u, mut c) = ([0.0; 3], [0.0; 3]);
        gated.act(&obs, &mut u);
        LAW.act(&obs, &mut c);
        assert_eq!(u, c.map(|x| x.clamp(-1.0, 1.0)));
    }

    #[test]
    fn a_residual_gate_needs_a_base_inputs_it_has_and_a_positive_width() {
        let f = random_file(5, ZeroForm::None, Some(BaseLaw::Named(LAW)));
        let with = |inputs: Vec<usize>, width: f64, base: bool| {
            Policy::new(PolicyFile {
                residual_gate: Some(ResidualGate { inputs, width }),
                base: if base { f.base.clone() } else { None },
                ..f.clone()
            })
            .map(|_| ())
            .map_err(|e| e.to_string())
        };
        assert_eq!(with(vec![0], 0.1, true), Ok(()));
        for (inputs, width, base, says) in [
            (vec![0], 0.1, false, "without a base law"),
            (vec![], 0.1, true, "no inputs"),
            (vec![6], 0.1, true, "reads observation 6, of 6"),
            (vec![0], 0.0, true, "expected a positive number"),
            (vec![0], f64::NAN, true, "expected a positive number"),
        ] {
            let e = with(inputs, width, base).unwrap_err();
            assert!(e.contains(says), "{e}");
        }
        assert!(!serde_json::to_string(&f).unwrap().contains("residual_gate"));
    }

    #[test]
    fn a_residual_bound_is_in_the_unit_interval_and_only_with_a_base() {
        let f = random_file(3, ZeroForm::None, Some(BaseLaw::Named(LAW)));
        for b in [0.0, -0.5, 1.5, f64::NAN] {
            let e = Policy::new(PolicyFile {
                residual_bound: b,
                ..f.clone()
            })
            .unwrap_err()
            .to_string();
            assert!(
                e.contains("residual_bound is") && e.contains("(0, 1]"),
                "{e}"
            );
        }
        let e = Policy::new(PolicyFile {
            residual_bound: 0.5,
            base: None,
            ..f.clone()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("without a base law"), "{e}");
        // Written only when it is not 1: a file without it keeps its bytes.
        let text = serde_json::to_string(&f).unwrap();
        assert!(!text.contains("residual_bound"), "{text}");
        let half = PolicyFile {
            residual_bound: 0.5,
            ..f
        };
        let back: PolicyFile =
            serde_json::from_str(&serde_json::to_string(&half).unwrap()).unwrap();
        assert_eq!(back, half);
    }

    /// A stateless tuned baseline over io6's first four inputs and the
    /// integrals of its two errors (6 observations, 3 commands).
    fn pid_base() -> PidFile {
        let mut io = io6();
        io.inputs.truncate(4);
        io.integral = Some(crate::io::IoIntegral {
            inputs: vec![0, 1],
            band: vec![0.5, 0.5],
            limit: vec![1.0, 1.0],
            saturation: 0.99,
            dt: 0.01,
        });
        PidFile {
            format: crate::pid::PID_FORMAT.into(),
            io,
            obs_scale: vec![1.0, 2.0, 0.5, 4.0],
            gain: vec![
                vec![-1.5, 0.2, -0.3, 0.0],
                vec![0.4, -2.0, 0.0, -0.7],
                vec![0.1, 0.1, -1.0, 0.3],
            ],
            integral: None,
            integral_gain: vec![vec![-0.8, 0.0], vec![0.0, -1.2], vec![0.2, 0.2]],
            meta: Default::default(),
        }
    }

    #[test]
    fn a_residual_on_a_tuned_baseline_starts_at_the_baseline_exactly() {
        let base = pid_base();
        let mut f = random_file(
            21,
            ZeroForm::Subtract,
            Some(BaseLaw::Pid(Box::new(base.clone()))),
        );
        f.io = Some(base.io.clone());
        f.obs_scale = vec![1.0; 6];
        // A zero last layer: the correction is tanh(0 − 0) = 0 everywhere.
        let last = f.layers.last_mut().unwrap();
        last.weights.iter_mut().for_each(|w| *w = 0.0);
        last.bias.iter_mut().for_each(|b| *b = 0.0);
        let mut p = Policy::new(f.clone()).unwrap();
        let obs: Vec<[f64; 6]> = (0..40)
            .map(|i| std::array::from_fn(|j| ((i * 6 + j) as f64 * 0.77).sin() * 1.5))
            .collect();
        let (mut u, mut want) = ([0.0; 3], [0.0; 3]);
        for o in &obs {
            p.act(o, &mut u);
            base.act_stateless(o, &mut want);
            assert_eq!(u.map(f64::to_bits), want.map(f64::to_bits), "{o:?}");
        }
        // Batched: the same commands.
        let flat: Vec<f64> = obs.iter().flatten().copied().collect();
        let mut ub = vec![0.0; 3 * obs.len()];
        p.act_batch(obs.len(), &flat, &mut ub);
        for (o, ui) in obs.iter().zip(ub.chunks_exact(3)) {
            base.act_stateless(o, &mut want);
            assert_eq!(ui, want, "{o:?}");
        }
        // A trained correction adds to it, clipped.
        let f2 = random_file(
            21,
            ZeroForm::Subtract,
            Some(BaseLaw::Pid(Box::new(base.clone()))),
        );
        let f2 = PolicyFile {
            io: Some(base.io.clone()),
            obs_scale: vec![1.0; 6],
            ..f2
        };
        let mut r = Policy::new(f2.clone()).unwrap();
        let mut plain = Policy::new(PolicyFile { base: None, ..f2 }).unwrap();
        let mut a = [0.0; 3];
        for o in &obs {
            r.act(o, &mut u);
            plain.act(o, &mut a);
            base.act_stateless(o, &mut want);
            for i in 0..3 {
                assert_eq!(u[i], (want[i] + a[i]).clamp(-1.0, 1.0));
            }
        }
        // A base with its own integrals, or of other widths, is refused.
        let mut own = base.clone();
        own.io.integral = None;
        own.integral = Some(crate::io::IoIntegral {
            inputs: vec![0],
            band: vec![0.5],
            limit: vec![1.0],
            saturation: 0.99,
            dt: 0.01,
        });
        own.integral_gain = vec![vec![0.0]; 3];
        let e = Policy::new(PolicyFile {
            base: Some(BaseLaw::Pid(Box::new(own))),
            ..f.clone()
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("reads its integrals from the observation"),
            "{e}"
        );
        let mut narrow = base;
        narrow.io.integral = None;
        narrow.integral_gain.clear();
        let e = Policy::new(PolicyFile {
            base: Some(BaseLaw::Pid(Box::new(narrow))),
            ..f
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("it reads 4 observations"), "{e}");
    }

    #[test]
    fn version_1_files_still_load_and_version_2_rules_are_checked() {
        let mut f = tiny();
        f.format = FORMAT_V1.into();
        let mut p = Policy::new(f.clone()).unwrap();
        let mut u = [0.0];
        p.act(&[2.0, 1.0], &mut u);
        assert_eq!(u[0], f64::from(1.0f32.tanh()));
        assert_eq!(p.zero_form(), ZeroForm::None);
        // A /1 file with a correction, a tanh last layer under a correction,
        // and a wrong-width x_ref are refused.
        let mut bad = tiny_zero(ZeroForm::Subtract);
        bad.format = FORMAT_V1.into();
        assert!(Policy::new(bad).is_err());
        let mut bad = tiny_zero(ZeroForm::Odd);
        bad.layers[1].activation = Activation::Tanh;
        assert!(Policy::new(bad).is_err());
        let mut bad = tiny_zero(ZeroForm::Subtract);
        bad.actor_zero.as_mut().unwrap().x_ref = vec![0.0];
        assert!(Policy::new(bad).is_err());
        let text = serde_json::to_string(&tiny_zero(ZeroForm::Odd)).unwrap();
        assert!(text.contains("\"form\":\"odd\""), "{text}");
        assert!(!serde_json::to_string(&tiny())
            .unwrap()
            .contains("actor_zero"));
        assert!(!serde_json::to_string(&tiny()).unwrap().contains("history"));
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
