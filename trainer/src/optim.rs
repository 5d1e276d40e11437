//! Optimisation primitives on flat parameter vectors: Adam (PyTorch
//! semantics), gradient clipping by global L2 norm, and Polyak averaging.

use crate::kernel::{multiversion, Scalar};

/// Adam hyperparameters (PyTorch's defaults, SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator term.
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam state for one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam<T> {
    /// Hyperparameters.
    pub cfg: AdamConfig,
    /// Steps taken.
    pub t: u64,
    /// First moments.
    pub m: Vec<T>,
    /// Second moments.
    pub v: Vec<T>,
}

impl<T: Scalar> Adam<T> {
    /// Zero moments for `n` parameters.
    pub fn new(cfg: AdamConfig, n: usize) -> Self {
        Adam {
            cfg,
            t: 0,
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
        }
    }

    /// One step, as `torch.optim.Adam` (no weight decay, no amsgrad):
    /// m ← β₁m + (1−β₁)g; v ← β₂v + (1−β₂)g²;
    /// p ← p − (lr/(1−β₁ᵗ)) · m / (√v/√(1−β₂ᵗ) + ε) (evaluated with one
    /// division, see the body; equal up to rounding).
    pub fn step(&mut self, params: &mut [T], grads: &[T]) {
        assert!(
            params.len() == self.m.len() && grads.len() == self.m.len(),
            "adam: sizes"
        );
        self.t += 1;
        let t = self.t as i32;
        let bc1 = 1.0 - self.cfg.beta1.powi(t);
        let bc2 = 1.0 - self.cfg.beta2.powi(t);
        // lr/bc1 · m / (√v/√bc2 + ε) = (lr·√bc2/bc1) · m / (√v + ε·√bc2):
        // the same update with one division per parameter instead of two.
        let c = [
            T::from_f64(self.cfg.lr * bc2.sqrt() / bc1),
            T::from_f64(self.cfg.beta1),
            T::from_f64(self.cfg.beta2),
            T::from_f64(1.0 - self.cfg.beta1),
            T::from_f64(1.0 - self.cfg.beta2),
            T::from_f64(self.cfg.eps * bc2.sqrt()),
        ];
        adam_update(params, grads, &mut self.m, &mut self.v, &c);
    }
}

multiversion!(
    /// One Adam step in place: updates the moments `m`, `v` and `params` from
    /// `grads` with the step constants `c = [lr·√bc2/bc1, β1, β2, 1−β1, 1−β2, ε·√bc2]`.
    adam_update => adam_impl<T>(params: &mut [T], grads: &[T], m: &mut [T], v: &mut [T], c: &[T; 6])
);

#[inline(always)]
fn adam_impl<T: Scalar>(params: &mut [T], grads: &[T], m: &mut [T], v: &mut [T], c: &[T; 6]) {
    let [step, b1, b2, one_b1, one_b2, eps] = *c;
    for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
        *m = b1 * *m + one_b1 * g;
        *v = b2 * *v + one_b2 * g * g;
        *p -= step * *m / (v.sqrt() + eps);
    }
}

/// The global L2 norm of `grads` (accumulated in f64, in order).
pub fn global_norm<T: Scalar>(grads: &[&[T]]) -> f64 {
    grads.iter().map(|g| sum_sq(g)).sum::<f64>().sqrt()
}

multiversion!(
    /// Σx² over `g`, accumulated in f64 in four fixed lanes.
    sum_sq => sum_sq_impl<T>(g: &[T]) -> f64
);

/// Σx² in f64, four fixed lanes.
#[inline(always)]
fn sum_sq_impl<T: Scalar>(g: &[T]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut chunks = g.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            let x = c[k].to_f64();
            acc[k] += x * x;
        }
    }
    for &x in chunks.remainder() {
        acc[0] += x.to_f64() * x.to_f64();
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `torch.nn.utils.clip_grad_norm_`: if the global norm exceeds `max_norm`,
/// scales every gradient by `max_norm / (norm + 1e-6)`. Returns the norm
/// before clipping.
pub fn clip_grad_norm<T: Scalar>(grads: &mut [&mut [T]], max_norm: f64) -> f64 {
    let norm = grads.iter().map(|g| sum_sq(g)).sum::<f64>().sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        let c = T::from_f64(coef);
        for g in grads.iter_mut() {
            scale(g, c);
        }
    }
    norm
}

multiversion!(
    /// `g ← c·g` in place.
    scale => scale_impl<T>(g: &mut [T], c: T)
);

#[inline(always)]
fn scale_impl<T: Scalar>(g: &mut [T], c: T) {
    g.iter_mut().for_each(|x| *x *= c);
}

/// Polyak averaging (soft target update): θ' ← (1−τ)·θ' + τ·θ.
pub fn polyak<T: Scalar>(target: &mut [T], source: &[T], tau: f64) {
    assert_eq!(target.len(), source.len(), "polyak: sizes");
    polyak_update(target, source, T::from_f64(1.0 - tau), T::from_f64(tau));
}

multiversion!(
    /// `target ← a·target + b·source` elementwise (the body of [`polyak`]).
    polyak_update => polyak_impl<T>(target: &mut [T], source: &[T], a: T, b: T)
);

#[inline(always)]
fn polyak_impl<T: Scalar>(target: &mut [T], source: &[T], a: T, b: T) {
    for (t, &s) in target.iter_mut().zip(source) {
        *t = *t * a + s * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_two_steps_by_hand() {
        // One parameter p0 = 1, lr 0.1, gradients 0.5 then −0.25.
        let mut adam = Adam::<f64>::new(
            AdamConfig {
                lr: 0.1,
                ..AdamConfig::default()
            },
            1,
        );
        let mut p = [1.0f64];
        adam.step(&mut p, &[0.5]);
        // m = 0.05, v = 0.00025; m̂ = 0.5, v̂ = 0.25 → p = 1 − 0.1·0.5/(0.5+1e-8)
        let p1 = 1.0 - 0.1 * 0.5 / (0.5 + 1e-8);
        assert!((p[0] - p1).abs() < 1e-15, "{} vs {p1}", p[0]);
        adam.step(&mut p, &[-0.25]);
        // m = 0.9·0.05 − 0.1·0.25 = 0.02; v = 0.999·0.00025 + 0.001·0.0625
        let m = 0.02;
        let v = 0.999 * 0.00025 + 0.001 * 0.0625;
        let (bc1, bc2) = (1.0 - 0.9f64.powi(2), 1.0 - 0.999f64.powi(2));
        let p2 = p1 - (0.1 / bc1) * m / (v.sqrt() / bc2.sqrt() + 1e-8);
        assert!((p[0] - p2).abs() < 1e-15, "{} vs {p2}", p[0]);
        assert_eq!(adam.t, 2);
        // And in f32 the same numbers to f32 precision.
        let mut a32 = Adam::<f32>::new(
            AdamConfig {
                lr: 0.1,
                ..AdamConfig::default()
            },
            1,
        );
        let mut q = [1.0f32];
        a32.step(&mut q, &[0.5]);
        a32.step(&mut q, &[-0.25]);
        assert!((f64::from(q[0]) - p2).abs() < 1e-6);
    }

    #[test]
    fn clipping_scales_a_large_gradient_to_the_max_norm() {
        let mut a = [3.0f32, 0.0];
        let mut b = [4.0f32];
        let norm = clip_grad_norm(&mut [&mut a[..], &mut b[..]], 1.0);
        assert!((norm - 5.0).abs() < 1e-12);
        let after = global_norm(&[&a[..], &b[..]]);
        assert!((after - 1.0).abs() < 1e-5, "{after}");
        assert!((a[0] / b[0] - 0.75).abs() < 1e-6, "direction kept");
        // A small gradient is untouched.
        let mut c = vec![0.3f32, 0.4];
        clip_grad_norm(&mut [&mut c[..]], 1.0);
        assert_eq!(c, vec![0.3, 0.4]);
    }

    #[test]
    fn polyak_moves_by_tau() {
        let mut t = vec![0.0f64, 1.0];
        polyak(&mut t, &[1.0, 1.0], 0.25);
        assert_eq!(t, vec![0.25, 1.0]);
    }
}
