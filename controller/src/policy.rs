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
//! A residual policy (`"base": "cascade"` or `"pd"`, `/2` only) adds its
//! output to a classical law with the default gains: u = clip(base(obs) +
//! π(x), −1, 1) ([`command`], the one implementation, shared with the
//! trainer).
//!
//! Invariant: [`dense`] is the one implementation of a layer's forward pass
//! for a single input, and [`ZeroForm::finish`] the one implementation of
//! the setpoint correction; the trainer acts and evaluates through both, so
//! a saved policy behaves here exactly (bit for bit) as it did in training.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::Controller;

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

/// The classical law a residual policy adds to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BaseLaw {
    /// [`crate::Pd`] with the default (SPEC §4) gains.
    Pd,
    /// [`crate::Cascade`] with the default gains.
    Cascade,
}

/// The command from a policy output `a`: u = clip(a), or with a base law
/// u = clip(base(obs) + clip(a)) (a NaN output counts as 0). The one rule,
/// used by `Policy::act` and by the trainer's acting and evaluation.
pub fn command(base: Option<BaseLaw>, obs: &[f64], a: &[f32], u: &mut [f64]) {
    use crate::classical::clip_unit;
    match base {
        None => {
            for (ui, &ai) in u.iter_mut().zip(a) {
                *ui = clip_unit(f64::from(ai));
            }
        }
        Some(law) => {
            match law {
                BaseLaw::Pd => crate::Pd::default().act(obs, u),
                BaseLaw::Cascade => crate::Cascade::default().act(obs, u),
            }
            for (ui, &ai) in u.iter_mut().zip(a) {
                *ui = clip_unit(*ui + clip_unit(f64::from(ai)));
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
    /// Action history k: the network's input is the scaled observation
    /// followed by the last k commands sent (newest first, act_dim values
    /// each; zeros at an episode's start). Absent = 0, so files without
    /// history keep their bytes.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub history: usize,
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
    #[error("unknown controller '{0}' (pd, cascade, zero, or a policy file)")]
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
        if self.base.is_some() {
            if self.format == FORMAT_V1 {
                return Err(format!("{FORMAT_V1:?} files have no base law"));
            }
            let out = self.layers.last().map_or(0, |l| l.outputs);
            if first.inputs != 6 || out != 3 {
                return Err(format!(
                    "a residual policy acts on the quadrotor (6 observations, 3 commands), not {} → {out}",
                    first.inputs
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
        }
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
    /// Scratch of [`Controller::act_batch`]: one block's activations
    /// (feature-major, the widest layer each), g(x) of the odd form's
    /// first pass, and one sample's raw outputs; sized once here.
    block: [Vec<Lanes>; 2],
    block_g: Vec<Lanes>,
    g_one: Vec<f32>,
    /// What this CPU runs the block forward pass with.
    simd: Simd,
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
        let mut p = Self {
            name,
            bufs: [vec![0.0; width], vec![0.0; width]],
            offset: vec![0.0; out],
            g: vec![0.0; out],
            mirror: vec![0.0; file.obs_scale.len()],
            y: vec![0.0; out],
            block: [vec![[0.0; BLOCK]; width], vec![[0.0; BLOCK]; width]],
            block_g: vec![[0.0; BLOCK]; out],
            g_one: vec![0.0; out],
            simd: detect_simd(),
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

    /// The network input for `obs` (f64 division by the scale, rounded to
    /// f32: the one scaling of the single and the batched pass), in the
    /// first `obs.len()` ≤ 16 entries.
    fn scaled_input(&self, obs: &[f64]) -> [f32; 16] {
        let mut x = [0.0f32; 16];
        assert!(obs.len() <= x.len(), "policy: observation width");
        for ((xi, &o), &c) in x.iter_mut().zip(obs).zip(&self.file.obs_scale) {
            *xi = (o / c) as f32;
        }
        x
    }

    /// Loads block input lane `s` with the scaled observation `obs`
    /// (mirrored about x_ref when `mirror`), as [`Controller::act`] scales it.
    fn load_lane(&mut self, s: usize, obs: &[f64], mirror: bool) {
        let n = obs.len();
        let mut x = self.scaled_input(obs);
        if let (true, Some(z)) = (mirror, &self.file.actor_zero) {
            let mut m = [0.0f32; 16];
            ZeroForm::mirror(&x[..n], &z.x_ref, &mut m[..n]);
            x = m;
        }
        for (lane, &xi) in self.block[0][..n].iter_mut().zip(&x[..n]) {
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
    /// nothing is allocated.
    fn act_batch(&mut self, n: usize, obs: &[f64], u: &mut [f64]) {
        let (od, ad) = (self.obs_dim(), self.act_dim());
        assert_eq!(obs.len(), n * od, "policy: observation batch shape");
        assert_eq!(u.len(), n * ad, "policy: command batch shape");
        let form = self.zero_form();
        let activation = self.file.actor_zero.as_ref().map(|z| z.activation);
        let base = self.file.base;
        for (obs_b, u_b) in obs.chunks(BLOCK * od).zip(u.chunks_mut(BLOCK * ad)) {
            let m = obs_b.len() / od;
            // Without SIMD, or for a block this empty (a block costs about
            // as much as two or three single passes): one at a time.
            if self.simd == Simd::None || m < MIN_BLOCK_FILL {
                for (o, ui) in obs_b.chunks_exact(od).zip(u_b.chunks_exact_mut(ad)) {
                    self.act(o, ui);
                }
                continue;
            }
            for (s, o) in obs_b.chunks_exact(od).enumerate() {
                self.load_lane(s, o, false);
            }
            let mut out = self.block_forward();
            if form == ZeroForm::Odd {
                self.block_g.copy_from_slice(&self.block[out][..ad]);
                for (s, o) in obs_b.chunks_exact(od).enumerate() {
                    self.load_lane(s, o, true);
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
                command(
                    base,
                    &obs_b[s * od..(s + 1) * od],
                    y,
                    &mut u_b[s * ad..(s + 1) * ad],
                );
            }
        }
    }
    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        let n = obs.len();
        assert!(n == self.obs_dim(), "policy: observation width");
        let x = self.scaled_input(obs);
        let base = self.file.base;
        let y = self.forward_scaled(&x[..n]);
        command(base, obs, y, u);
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
            actor_zero: None,
            base: None,
            history: 0,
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
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.8
        };
        let dims = [6, 37, 20, 3];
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
                x_ref: vec![0.0; 6],
                activation: Activation::Tanh,
            }),
            base,
            history: 0,
            meta: serde_json::json!({}),
        }
    }

    #[test]
    fn a_batch_acts_bit_for_bit_as_one_observation_at_a_time() {
        for (k, (form, base)) in [
            (ZeroForm::None, None),
            (ZeroForm::Subtract, None),
            (ZeroForm::Odd, None),
            (ZeroForm::Subtract, Some(BaseLaw::Cascade)),
        ]
        .into_iter()
        .enumerate()
        {
            let single_file = random_file(k as u64, form, base);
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
        f.base = Some(BaseLaw::Cascade);
        let mut p = Policy::new(f.clone()).unwrap();
        let mut plain = Policy::new(PolicyFile { base: None, ..f }).unwrap();
        let obs = [0.1, -0.05, 0.2, 0.3, 0.0, -0.4];
        let (mut u, mut a, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        p.act(&obs, &mut u);
        plain.act(&obs, &mut a);
        crate::Cascade::default().act(&obs, &mut c);
        for i in 0..3 {
            assert_eq!(u[i], (c[i] + a[i]).clamp(-1.0, 1.0), "axis {i}");
        }
        p.act(&[0.0; 6], &mut u);
        assert_eq!(u, [0.0; 3]);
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
