//! Multi-layer perceptrons: parameters, batched forward and backward passes,
//! and the single-sample forward shared with the controller crate.
//!
//! # Layout
//! - Parameters of a network are one flat vector, layer by layer
//!   `[W₁, b₁, W₂, b₂, …]`, each `W` row-major `outputs × inputs` (PyTorch's
//!   `Linear.weight`): the optimiser, gradient clipping, Polyak averaging
//!   and checkpoints all work on that one slice, and a layer's `W`/`b` are
//!   handed to [`rsddpg_controller::policy::dense_raw`] unchanged.
//! - Batches are feature-major: a batch of B vectors of width n is an n×B
//!   row-major matrix (row f = feature f of every sample). The layer forward
//!   is then `Y = W·X` (bias per row), and the batch dimension (128) is the
//!   contiguous, SIMD-friendly one.
//!
//! A layer may be layer-normalised (`norm`, the critic's hidden layers with
//! `critic_layernorm`): y = act(γ ⊙ (z − μ)/√(σ² + ε) + β) with z = W·x + b
//! and μ, σ² over the layer's outputs of each sample (ε = 1e-5, PyTorch's);
//! its γ, β follow its `b` in `params` (γ = 1, β = 0 at initialisation).
//! Normalised layers exist in the batched passes only (critics are never
//! deployed).
//!
//! Invariant: the batched passes allocate nothing; every buffer lives in a
//! [`Tape`] sized once for a batch size.

use crate::kernel::{multiversion, transpose, Backend, Gemm, Scalar};
use rand::Rng;
use rsddpg_controller::policy::{dense_raw, Layer};
use rsddpg_controller::Activation;

/// Width and activation of one dense layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerShape {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Activation.
    pub act: Activation,
    /// Layer normalisation before the activation.
    pub norm: bool,
}

/// LayerNorm's ε (PyTorch's default).
const LN_EPS: f64 = 1e-5;

/// `shapes` with every hidden (not the last) layer layer-normalised.
pub fn with_hidden_norm(mut shapes: Vec<LayerShape>) -> Vec<LayerShape> {
    let n = shapes.len();
    for s in &mut shapes[..n.saturating_sub(1)] {
        s.norm = true;
    }
    shapes
}

/// Shapes of an MLP with `hidden` ReLU layers and an `out_act` output layer.
pub fn mlp_shapes(
    inputs: usize,
    hidden: &[usize],
    outputs: usize,
    out_act: Activation,
) -> Vec<LayerShape> {
    let mut v = Vec::with_capacity(hidden.len() + 1);
    let mut w = inputs;
    for &h in hidden {
        v.push(LayerShape {
            inputs: w,
            outputs: h,
            act: Activation::Relu,
            norm: false,
        });
        w = h;
    }
    v.push(LayerShape {
        inputs: w,
        outputs,
        act: out_act,
        norm: false,
    });
    v
}

/// An MLP: shapes and the flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<T> {
    shapes: Vec<LayerShape>,
    /// Offsets of (W, b) of each layer in `params`.
    offs: Vec<(usize, usize)>,
    /// `[W₁, b₁, W₂, b₂, …]`.
    pub params: Vec<T>,
}

impl<T: Scalar> Mlp<T> {
    /// A network of the given shapes with all parameters zero.
    pub fn zeros(shapes: Vec<LayerShape>) -> Self {
        let mut offs = Vec::with_capacity(shapes.len());
        let mut n = 0;
        for s in &shapes {
            offs.push((n, n + s.inputs * s.outputs));
            n += s.inputs * s.outputs + s.outputs;
            if s.norm {
                n += 2 * s.outputs;
            }
        }
        Mlp {
            shapes,
            offs,
            params: vec![T::ZERO; n],
        }
    }

    /// PyTorch's `nn.Linear` default initialisation: weights and biases
    /// U(−1/√fan_in, 1/√fan_in), drawn layer by layer (weights then biases);
    /// with `out_init = Some(a)` the output layer is U(−a, a) instead
    /// (the DDPG actor's small final layer).
    pub fn init(shapes: Vec<LayerShape>, out_init: Option<f64>, rng: &mut impl Rng) -> Self {
        let mut net = Self::zeros(shapes);
        let last = net.shapes.len() - 1;
        for l in 0..net.shapes.len() {
            let s = net.shapes[l];
            let bound = match out_init {
                Some(a) if l == last => a,
                _ => 1.0 / (s.inputs as f64).sqrt(),
            };
            let (wo, bo) = net.offs[l];
            // A zero bound (`actor_out_init` 0) leaves the layer at zero
            // and draws nothing.
            if bound > 0.0 {
                for p in &mut net.params[wo..bo + s.outputs] {
                    *p = T::from_f64(rng.gen_range(-bound..bound));
                }
            }
            if s.norm {
                let g = bo + s.outputs;
                net.params[g..g + s.outputs].fill(T::ONE);
            }
        }
        net
    }

    /// Layer shapes, input first.
    pub fn shapes(&self) -> &[LayerShape] {
        &self.shapes
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.shapes[0].inputs
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.shapes[self.shapes.len() - 1].outputs
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// Whether the network has no parameters.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// The widest layer input or output.
    pub fn max_width(&self) -> usize {
        self.shapes
            .iter()
            .map(|s| s.inputs.max(s.outputs))
            .max()
            .unwrap_or(0)
    }

    /// Offsets of (W, b) of layer `l` in `params`.
    pub fn offs_of(&self, l: usize) -> (usize, usize) {
        self.offs[l]
    }

    /// (γ, β) of the normalised layer `l`.
    pub fn norm_params(&self, l: usize) -> (&[T], &[T]) {
        let s = self.shapes[l];
        assert!(s.norm, "layer {l} is not normalised");
        let g = self.offs[l].1 + s.outputs;
        (
            &self.params[g..g + s.outputs],
            &self.params[g + s.outputs..g + 2 * s.outputs],
        )
    }

    /// (W, b) of layer `l`.
    pub fn layer(&self, l: usize) -> (&[T], &[T]) {
        let s = self.shapes[l];
        let (wo, bo) = self.offs[l];
        (&self.params[wo..bo], &self.params[bo..bo + s.outputs])
    }

    /// Multiply-adds of one forward pass for one sample.
    pub fn macs(&self) -> usize {
        self.shapes.iter().map(|s| s.inputs * s.outputs).sum()
    }

    /// Batched forward: `x` is `inputs × B` (feature-major); the output of
    /// every layer is kept in `tape` for the backward pass and the last one
    /// is returned (`outputs × B`).
    pub fn forward<'t>(&self, x: &[T], tape: &'t mut Tape<T>) -> &'t [T] {
        let bsz = tape.batch;
        assert_eq!(x.len(), self.inputs() * bsz, "forward: input size");
        for l in 0..self.shapes.len() {
            let s = self.shapes[l];
            let (w, b) = self.layer(l);
            let (prev, rest) = tape.ys.split_at_mut(l);
            let input: &[T] = if l == 0 { x } else { &prev[l - 1] };
            let y = &mut rest[0][..s.outputs * bsz];
            let g = Gemm {
                m: s.outputs,
                n: bsz,
                k: s.inputs,
                rsa: s.inputs,
                csa: 1,
                ldb: bsz,
                ldc: bsz,
                acc: false,
            };
            T::gemm(tape.backend, &g, w, input, y);
            if s.norm {
                bias_act(y, b, bsz, Activation::Linear);
                let (gamma, beta) = self.norm_params(l);
                let xhat = &mut tape.xhat[l][..s.outputs * bsz];
                let rstd = &mut tape.rstd[l][..bsz];
                layer_norm(y, bsz, gamma, beta, xhat, rstd);
                bias_act(y, &tape.zero_bias[..s.outputs], bsz, s.act);
            } else {
                bias_act(y, b, bsz, s.act);
            }
        }
        &tape.ys[self.shapes.len() - 1]
    }

    /// Batched backward after [`Mlp::forward`] on the same `x` and `tape`
    /// (tape assertions check the shapes, not that the forward ran).
    ///
    /// `dout` is ∂L/∂output (`outputs × B`); it is overwritten. With `grads`
    /// (`len()` values) the parameter gradient is written there (not
    /// accumulated); with `dx` (`inputs × B`) the input gradient.
    pub fn backward(
        &self,
        x: &[T],
        tape: &Tape<T>,
        scratch: &mut Scratch<T>,
        dout: &mut [T],
        mut grads: Option<&mut [T]>,
        mut dx: Option<&mut [T]>,
    ) {
        let bsz = tape.batch;
        assert!(
            scratch.xt.len() >= self.max_width() * bsz,
            "backward: scratch too small"
        );
        let nl = self.shapes.len();
        assert_eq!(dout.len(), self.outputs() * bsz, "backward: dout size");
        if let Some(g) = grads.as_deref() {
            assert_eq!(g.len(), self.len(), "backward: grads size");
        }
        let Tape {
            ys,
            backend,
            xhat,
            rstd,
            ..
        } = tape;
        let Scratch {
            xt,
            g0,
            g1,
            col_a,
            col_b,
        } = scratch;
        let backend = *backend;
        // The gradient w.r.t. the current layer's output is `dout` for the
        // last layer, then alternates between the two tape buffers.
        let mut src: Option<bool> = None;
        for l in (0..nl).rev() {
            let s = self.shapes[l];
            let (w, _) = self.layer(l);
            let (cur, other): (&mut [T], &mut [T]) = match src {
                None => (&mut *dout, g0.as_mut_slice()),
                Some(false) => (g0.as_mut_slice(), g1.as_mut_slice()),
                Some(true) => (g1.as_mut_slice(), g0.as_mut_slice()),
            };
            let cur = &mut cur[..s.outputs * bsz];
            let y = &ys[l][..s.outputs * bsz];
            // dZ = dY ⊙ act'(Y)
            act_grad(cur, y, s.act);
            if s.norm {
                // Through y = γ·x̂ + β and x̂ = (z − μ)·rstd: dγ, dβ, then
                // dz = rstd·(dx̂ − mean(dx̂) − x̂·mean(dx̂ ⊙ x̂)) per sample.
                let (gamma, _) = self.norm_params(l);
                let xh = &xhat[l][..s.outputs * bsz];
                if let Some(grads) = grads.as_deref_mut() {
                    let g = self.offs[l].1 + s.outputs;
                    let (gg, gb) = grads[g..g + 2 * s.outputs].split_at_mut(s.outputs);
                    for o in 0..s.outputs {
                        let (d, x) = (&cur[o * bsz..(o + 1) * bsz], &xh[o * bsz..(o + 1) * bsz]);
                        let mut sg = T::ZERO;
                        for j in 0..bsz {
                            sg += d[j] * x[j];
                        }
                        gg[o] = sg;
                        gb[o] = row_sum(d);
                    }
                }
                layer_norm_backward(
                    cur,
                    bsz,
                    gamma,
                    xh,
                    &rstd[l][..bsz],
                    &mut col_a[..bsz],
                    &mut col_b[..bsz],
                );
            }
            let input: &[T] = if l == 0 {
                x
            } else {
                &ys[l - 1][..s.inputs * bsz]
            };
            if let Some(grads) = grads.as_deref_mut() {
                let (wo, bo) = self.offs[l];
                let (gw, gb) = grads[wo..bo + s.outputs].split_at_mut(bo - wo);
                for (o, gbo) in gb.iter_mut().enumerate() {
                    *gbo = row_sum(&cur[o * bsz..(o + 1) * bsz]);
                }
                // dW = dZ · Xᵀ, with X transposed to batch-major first.
                let xt = &mut xt[..s.inputs * bsz];
                transpose(input, s.inputs, bsz, xt);
                let g = Gemm {
                    m: s.outputs,
                    n: s.inputs,
                    k: bsz,
                    rsa: bsz,
                    csa: 1,
                    ldb: s.inputs,
                    ldc: s.inputs,
                    acc: false,
                };
                T::gemm(backend, &g, cur, xt, gw);
            }
            // dX = Wᵀ · dZ
            let g = Gemm {
                m: s.inputs,
                n: bsz,
                k: s.outputs,
                rsa: 1,
                csa: s.inputs,
                ldb: bsz,
                ldc: bsz,
                acc: false,
            };
            if l == 0 {
                if let Some(dx) = dx.as_deref_mut() {
                    assert_eq!(dx.len(), s.inputs * bsz, "backward: dx size");
                    T::gemm(backend, &g, w, cur, dx);
                }
            } else {
                T::gemm(backend, &g, w, cur, &mut other[..s.inputs * bsz]);
                src = Some(match src {
                    None | Some(true) => false,
                    Some(false) => true,
                });
            }
        }
    }
}

impl Mlp<f32> {
    /// Single-sample forward through the controller crate's `dense_raw`
    /// (bit-identical to a saved policy's inference). `bufs` are two
    /// scratch vectors of at least `max_width()` values; returns the output.
    pub fn forward_one<'b>(&self, x: &[f32], bufs: &'b mut [Vec<f32>; 2]) -> &'b [f32] {
        let [a, b] = bufs;
        a[..x.len()].copy_from_slice(x);
        let mut width = x.len();
        for l in 0..self.shapes.len() {
            let s = self.shapes[l];
            assert!(!s.norm, "forward_one: normalised layers are batched-only");
            let (w, bias) = self.layer(l);
            dense_raw(w, bias, s.inputs, s.act, &a[..width], &mut b[..s.outputs]);
            width = s.outputs;
            std::mem::swap(a, b);
        }
        &a[..width]
    }

    /// The layers in the controller's policy-file form.
    pub fn to_layers(&self) -> Vec<Layer> {
        (0..self.shapes.len())
            .map(|l| {
                let s = self.shapes[l];
                assert!(!s.norm, "to_layers: a policy file has no normalised layers");
                let (w, b) = self.layer(l);
                Layer {
                    inputs: s.inputs,
                    outputs: s.outputs,
                    activation: s.act,
                    weights: w.to_vec(),
                    bias: b.to_vec(),
                }
            })
            .collect()
    }
}

/// Per-batch record of one forward pass: every layer's output, kept for
/// the backward pass. (A tape fits any network of the same shapes, so a
/// target network can borrow its online twin's tape.)
#[derive(Debug, Clone)]
pub struct Tape<T> {
    batch: usize,
    backend: Backend,
    ys: Vec<Vec<T>>,
    /// x̂ of each normalised layer (empty for the others).
    xhat: Vec<Vec<T>>,
    /// 1/√(σ² + ε) per sample of each normalised layer.
    rstd: Vec<Vec<T>>,
    /// Zeros, the bias of a normalised layer's activation pass.
    zero_bias: Vec<T>,
}

/// Scratch of the backward pass (a transposed input and two gradient
/// buffers), shared by all networks of an agent to keep the working set
/// in L2.
#[derive(Debug, Clone)]
pub struct Scratch<T> {
    xt: Vec<T>,
    g0: Vec<T>,
    g1: Vec<T>,
    /// Two per-sample buffers of the LayerNorm backward pass.
    col_a: Vec<T>,
    col_b: Vec<T>,
}

impl<T: Scalar> Scratch<T> {
    /// Buffers for networks no wider than `max_width` at batch size `batch`.
    pub fn new(max_width: usize, batch: usize) -> Self {
        let w = max_width * batch;
        Scratch {
            xt: vec![T::ZERO; w],
            g0: vec![T::ZERO; w],
            g1: vec![T::ZERO; w],
            col_a: vec![T::ZERO; batch],
            col_b: vec![T::ZERO; batch],
        }
    }
}

impl<T: Scalar> Tape<T> {
    /// Buffers for `net` at batch size `batch`.
    pub fn new(net: &Mlp<T>, batch: usize, backend: Backend) -> Self {
        let per = |f: &dyn Fn(&LayerShape) -> usize| {
            net.shapes()
                .iter()
                .map(|s| vec![T::ZERO; if s.norm { f(s) } else { 0 }])
                .collect()
        };
        Tape {
            batch,
            backend,
            ys: net
                .shapes()
                .iter()
                .map(|s| vec![T::ZERO; s.outputs * batch])
                .collect(),
            xhat: per(&|s| s.outputs * batch),
            rstd: per(&|_| batch),
            zero_bias: vec![T::ZERO; net.max_width()],
        }
    }

    /// Batch size.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The last forward pass's output.
    pub fn output(&self) -> &[T] {
        &self.ys[self.ys.len() - 1]
    }
}

multiversion!(
    /// `y[o, :] = act(y[o, :] + b[o])` for every output row `o` of the
    /// feature-major batch `y` (`bsz` samples per row).
    bias_act => bias_act_impl<T>(y: &mut [T], b: &[T], bsz: usize, act: Activation)
);
multiversion!(
    /// `d ← d ⊙ act'(z)`, the derivative written in terms of the output `y = act(z)`.
    act_grad => act_grad_impl<T>(d: &mut [T], y: &[T], act: Activation)
);
multiversion!(
    /// The sum of the elements of `x`, in 8 fixed lanes (deterministic).
    row_sum => row_sum_impl<T>(x: &[T]) -> T
);

/// y[o, :] = act(y[o, :] + b[o])
#[inline(always)]
fn bias_act_impl<T: Scalar>(y: &mut [T], b: &[T], bsz: usize, act: Activation) {
    for (row, &bo) in y.chunks_exact_mut(bsz).zip(b) {
        match act {
            Activation::Relu => row.iter_mut().for_each(|v| *v = (*v + bo).max(T::ZERO)),
            Activation::Tanh => row.iter_mut().for_each(|v| *v = (*v + bo).tanh()),
            Activation::Linear => row.iter_mut().for_each(|v| *v += bo),
        }
    }
}

/// d ← d ⊙ act'(z) written in terms of the output y = act(z).
#[inline(always)]
fn act_grad_impl<T: Scalar>(d: &mut [T], y: &[T], act: Activation) {
    match act {
        Activation::Relu => d
            .iter_mut()
            .zip(y)
            .for_each(|(g, &v)| *g = if v > T::ZERO { *g } else { T::ZERO }),
        Activation::Tanh => d.iter_mut().zip(y).for_each(|(g, &v)| *g *= T::ONE - v * v),
        Activation::Linear => {}
    }
}

/// y ← γ ⊙ x̂ + β with x̂ = (y − μ)·rstd, rstd = 1/√(σ² + ε), μ and σ² over
/// the rows of each column (feature-major: a column is a sample); keeps x̂
/// and rstd for the backward pass. `rstd` holds μ, then σ², on the way.
fn layer_norm<T: Scalar>(
    y: &mut [T],
    bsz: usize,
    gamma: &[T],
    beta: &[T],
    xhat: &mut [T],
    rstd: &mut [T],
) {
    let inv_n = T::from_f64(1.0 / gamma.len() as f64);
    let eps = T::from_f64(LN_EPS);
    // μ per column.
    rstd.fill(T::ZERO);
    for row in y.chunks_exact(bsz) {
        for (m, &v) in rstd.iter_mut().zip(row) {
            *m += v;
        }
    }
    // x̂ ← y − μ.
    for (xr, yr) in xhat.chunks_exact_mut(bsz).zip(y.chunks_exact(bsz)) {
        for ((x, &v), &m) in xr.iter_mut().zip(yr).zip(rstd.iter()) {
            *x = v - m * inv_n;
        }
    }
    // σ² per column, then rstd.
    rstd.fill(T::ZERO);
    for xr in xhat.chunks_exact(bsz) {
        for (r, &x) in rstd.iter_mut().zip(xr) {
            *r += x * x;
        }
    }
    for r in rstd.iter_mut() {
        *r = T::ONE / (*r * inv_n + eps).sqrt();
    }
    // x̂ ← (y − μ)·rstd; y ← γ·x̂ + β.
    for (o, (xr, yr)) in xhat
        .chunks_exact_mut(bsz)
        .zip(y.chunks_exact_mut(bsz))
        .enumerate()
    {
        for ((x, v), &r) in xr.iter_mut().zip(yr.iter_mut()).zip(rstd.iter()) {
            *x *= r;
            *v = gamma[o] * *x + beta[o];
        }
    }
}

/// d ← ∂L/∂z from d = ∂L/∂(γ·x̂ + β) in place (see [`layer_norm`]).
fn layer_norm_backward<T: Scalar>(
    d: &mut [T],
    bsz: usize,
    gamma: &[T],
    xhat: &[T],
    rstd: &[T],
    m1: &mut [T],
    m2: &mut [T],
) {
    let inv_n = T::from_f64(1.0 / gamma.len() as f64);
    m1.fill(T::ZERO);
    m2.fill(T::ZERO);
    // dx̂ = d·γ; m1 = mean(dx̂), m2 = mean(dx̂ ⊙ x̂) per column.
    for (o, (dr, xr)) in d
        .chunks_exact_mut(bsz)
        .zip(xhat.chunks_exact(bsz))
        .enumerate()
    {
        for (((dv, &x), a), b) in dr.iter_mut().zip(xr).zip(m1.iter_mut()).zip(m2.iter_mut()) {
            *dv *= gamma[o];
            *a += *dv;
            *b += *dv * x;
        }
    }
    for (dr, xr) in d.chunks_exact_mut(bsz).zip(xhat.chunks_exact(bsz)) {
        for ((((dv, &x), &a), &b), &r) in dr
            .iter_mut()
            .zip(xr)
            .zip(m1.iter())
            .zip(m2.iter())
            .zip(rstd)
        {
            *dv = r * (*dv - a * inv_n - x * b * inv_n);
        }
    }
}

/// Sum in 8 fixed lanes (deterministic, vectorizable).
#[inline(always)]
fn row_sum_impl<T: Scalar>(x: &[T]) -> T {
    let mut acc = [T::ZERO; 8];
    let mut chunks = x.chunks_exact(8);
    for c in &mut chunks {
        for k in 0..8 {
            acc[k] += c[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for &v in chunks.remainder() {
        s += v;
    }
    s
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // finite differences index by parameter
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// L = Σ c ⊙ net(x) for fixed random c.
    fn loss(net: &Mlp<f64>, x: &[f64], c: &[f64], bsz: usize) -> f64 {
        let mut tape = Tape::new(net, bsz, Backend::Portable);
        net.forward(x, &mut tape)
            .iter()
            .zip(c)
            .map(|(y, c)| y * c)
            .sum()
    }

    fn rel_err(g: &[f64], fd: &[f64]) -> f64 {
        let num: f64 = g
            .iter()
            .zip(fd)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let den: f64 = fd.iter().map(|b| b * b).sum::<f64>().sqrt().max(1e-12);
        num / den
    }

    fn check(shapes: Vec<LayerShape>, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut net = Mlp::<f64>::init(shapes, None, &mut rng);
        if net.shapes().iter().any(|s| s.norm) {
            // γ, β off their initial 1 and 0.
            for p in net.params.iter_mut() {
                *p += rng.gen_range(-0.2..0.2);
            }
        }
        // Move biases off zero so ReLU kinks are not hit exactly.
        let bsz = 5;
        let x: Vec<f64> = (0..net.inputs() * bsz)
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let c: Vec<f64> = (0..net.outputs() * bsz)
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let mut tape = Tape::new(&net, bsz, Backend::Portable);
        let mut scratch = Scratch::new(net.max_width(), bsz);
        net.forward(&x, &mut tape);
        let mut dout = c.clone();
        let mut grads = vec![0.0; net.len()];
        let mut dx = vec![0.0; x.len()];
        net.backward(
            &x,
            &tape,
            &mut scratch,
            &mut dout,
            Some(&mut grads),
            Some(&mut dx),
        );
        let h = 1e-6;
        let mut fd = vec![0.0; net.len()];
        for k in 0..net.len() {
            let p0 = net.params[k];
            net.params[k] = p0 + h;
            let lp = loss(&net, &x, &c, bsz);
            net.params[k] = p0 - h;
            let lm = loss(&net, &x, &c, bsz);
            net.params[k] = p0;
            fd[k] = (lp - lm) / (2.0 * h);
        }
        let e = rel_err(&grads, &fd);
        assert!(e < 1e-4, "parameter gradient: relative error {e}");
        let mut fdx = vec![0.0; x.len()];
        let mut xp = x.clone();
        for k in 0..x.len() {
            xp[k] = x[k] + h;
            let lp = loss(&net, &xp, &c, bsz);
            xp[k] = x[k] - h;
            let lm = loss(&net, &xp, &c, bsz);
            xp[k] = x[k];
            fdx[k] = (lp - lm) / (2.0 * h);
        }
        let e = rel_err(&dx, &fdx);
        assert!(e < 1e-4, "input gradient: relative error {e}");
        assert!(grads.iter().any(|g| g.abs() > 1e-3));
    }

    #[test]
    fn every_layer_type_matches_finite_differences() {
        for (i, act) in [Activation::Relu, Activation::Tanh, Activation::Linear]
            .into_iter()
            .enumerate()
        {
            check(
                vec![LayerShape {
                    inputs: 4,
                    outputs: 3,
                    act,
                    norm: false,
                }],
                i as u64,
            );
            check(mlp_shapes(3, &[7, 5], 2, act), 10 + i as u64);
        }
        check(
            vec![
                LayerShape {
                    inputs: 3,
                    outputs: 6,
                    act: Activation::Tanh,
                    norm: false,
                },
                LayerShape {
                    inputs: 6,
                    outputs: 4,
                    act: Activation::Relu,
                    norm: false,
                },
                LayerShape {
                    inputs: 4,
                    outputs: 2,
                    act: Activation::Linear,
                    norm: false,
                },
            ],
            20,
        );
    }

    #[test]
    fn layer_norm_layers_match_finite_differences() {
        // Hidden layers normalised (the critic's form), and a normalised
        // tanh layer; γ and β moved off their initial 1 and 0.
        for (seed, shapes) in [
            (
                30,
                with_hidden_norm(mlp_shapes(5, &[7, 6], 1, Activation::Linear)),
            ),
            (
                31,
                vec![
                    LayerShape {
                        inputs: 3,
                        outputs: 4,
                        act: Activation::Tanh,
                        norm: true,
                    },
                    LayerShape {
                        inputs: 4,
                        outputs: 2,
                        act: Activation::Linear,
                        norm: false,
                    },
                ],
            ),
        ] {
            check(shapes, seed);
        }
    }

    #[test]
    fn layer_norm_normalises_each_sample() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let net = Mlp::<f64>::init(
            with_hidden_norm(mlp_shapes(3, &[8], 1, Activation::Linear)),
            None,
            &mut rng,
        );
        assert_eq!(net.len(), 3 * 8 + 8 + 2 * 8 + 8 + 1);
        let (g, b) = net.norm_params(0);
        assert!(g.iter().all(|v| *v == 1.0) && b.iter().all(|v| *v == 0.0));
        let bsz = 4;
        let x: Vec<f64> = (0..3 * bsz).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let mut tape = Tape::new(&net, bsz, Backend::Portable);
        net.forward(&x, &mut tape);
        for j in 0..bsz {
            let col: Vec<f64> = (0..8).map(|o| tape.xhat[0][o * bsz + j]).collect();
            let mean = col.iter().sum::<f64>() / 8.0;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 8.0;
            assert!(
                mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-3,
                "{mean} {var}"
            );
        }
    }

    #[test]
    fn init_follows_pytorch_bounds() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let net = Mlp::<f32>::init(
            mlp_shapes(6, &[256, 128], 3, Activation::Tanh),
            Some(3e-3),
            &mut rng,
        );
        let (w1, b1) = net.layer(0);
        let bound = 1.0 / 6f32.sqrt();
        assert!(w1.iter().chain(b1).all(|w| w.abs() <= bound));
        assert!(w1.iter().any(|w| w.abs() > 0.9 * bound));
        let (w2, _) = net.layer(1);
        assert!(w2.iter().all(|w| w.abs() <= 1.0 / 16.0));
        let (w3, b3) = net.layer(2);
        assert!(w3.iter().chain(b3).all(|w| w.abs() <= 3e-3));
        assert_eq!(net.len(), 6 * 256 + 256 + 256 * 128 + 128 + 128 * 3 + 3);
    }

    #[test]
    fn batched_forward_agrees_with_single_sample_forward() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let net = Mlp::<f32>::init(
            mlp_shapes(6, &[256, 128], 3, Activation::Tanh),
            None,
            &mut rng,
        );
        let bsz = 19;
        let x: Vec<f32> = (0..6 * bsz).map(|_| rng.gen_range(-1.0..1.0)).collect();
        for be in Backend::ALL {
            let mut tape = Tape::new(&net, bsz, be);
            let y = net.forward(&x, &mut tape).to_vec();
            let mut bufs = [vec![0.0; 256], vec![0.0; 256]];
            for j in 0..bsz {
                let xj: Vec<f32> = (0..6).map(|f| x[f * bsz + j]).collect();
                let yj = net.forward_one(&xj, &mut bufs);
                for o in 0..3 {
                    assert!((y[o * bsz + j] - yj[o]).abs() < 1e-5, "{be:?}");
                }
            }
        }
    }
}
