//! The actor's output head: how the network g becomes the policy π, exact
//! at the setpoint by construction (SPEC §3, "shared mechanics").
//!
//! A rigid body has no restoring force: any output at the setpoint leaves a
//! standing error. With `actor_zero` (config key) the actor network ends in
//! a linear layer g and
//! - `subtract`: π(x) = tanh(g(x) − g(x_ref)),
//! - `odd`: π(x) = tanh(½·(g(x) − g(2·x_ref − x))),
//! - `none`: π(x) = tanh-layer output (the paper's actor),
//!
//! where x_ref is the scaled setpoint observation ([`crate::task::setpoint`]).
//! π(x_ref) = 0 exactly in both corrected forms.
//!
//! In training the correction runs batched, as extra columns of the actor's
//! minibatch: one reference column for `subtract` (B + 1 columns), the B
//! mirrored inputs for `odd` (2B columns); the gradient flows through both
//! terms ([`ActorHead::backward_batch`]). Acting, evaluation and the saved
//! policy use the controller crate's single-sample `dense` and
//! [`ZeroForm::finish`], so a saved `rsddpg-policy/2` file behaves bit for
//! bit as the actor did in training.

use crate::kernel::Scalar;
use crate::nn::{Mlp, Tape};
use rsddpg_controller::policy::{ActorZero, ZeroForm};
use rsddpg_controller::Activation;

/// The output head of an actor: the correction's form and the setpoint input.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorHead {
    /// The correction's form.
    pub form: ZeroForm,
    /// The network input at the setpoint.
    pub x_ref: Vec<f32>,
}

/// Scratch of the single-sample policy ([`ActorHead::act_one`]).
#[derive(Debug, Clone)]
pub struct ActBuffers {
    bufs: [Vec<f32>; 2],
    g: Vec<f32>,
    mirror: Vec<f32>,
}

impl ActBuffers {
    /// Buffers for `net`.
    pub fn new(net: &Mlp<f32>) -> Self {
        let w = net.max_width();
        ActBuffers {
            bufs: [vec![0.0; w], vec![0.0; w]],
            g: vec![0.0; net.outputs()],
            mirror: vec![0.0; net.inputs()],
        }
    }
}

impl ActorHead {
    /// The activation of the network's last layer: tanh without a
    /// correction, linear with one (tanh is applied after it).
    pub fn out_activation(&self) -> Activation {
        if self.form.is_corrected() {
            Activation::Linear
        } else {
            Activation::Tanh
        }
    }

    /// Columns of the actor's batched pass for a minibatch of `b`.
    pub fn columns(&self, b: usize) -> usize {
        match self.form {
            ZeroForm::None => b,
            ZeroForm::Subtract => b + 1,
            ZeroForm::Odd => 2 * b,
        }
    }

    /// The `actor_zero` entry of a policy file (None without a correction).
    pub fn policy_zero(&self) -> Option<ActorZero> {
        self.form.is_corrected().then(|| ActorZero {
            form: self.form,
            x_ref: self.x_ref.clone(),
            activation: Activation::Tanh,
        })
    }

    /// g(x_ref) for the subtract form (None otherwise): computed once per
    /// set of weights and handed to [`ActorHead::act_one`].
    pub fn offset(&self, net: &Mlp<f32>, buf: &mut ActBuffers) -> Option<Vec<f32>> {
        (self.form == ZeroForm::Subtract)
            .then(|| net.forward_one(&self.x_ref, &mut buf.bufs).to_vec())
    }

    /// π(x) for one scaled observation, through the controller crate's
    /// single-sample forward. `offset` is [`ActorHead::offset`] of the same
    /// weights (computed here when None).
    pub fn act_one(
        &self,
        net: &Mlp<f32>,
        x: &[f32],
        buf: &mut ActBuffers,
        offset: Option<&[f32]>,
        out: &mut [f32],
    ) {
        match self.form {
            ZeroForm::None => out.copy_from_slice(net.forward_one(x, &mut buf.bufs)),
            ZeroForm::Subtract => {
                match offset {
                    Some(o) => buf.g.copy_from_slice(o),
                    None => buf
                        .g
                        .copy_from_slice(net.forward_one(&self.x_ref, &mut buf.bufs)),
                }
                let g = net.forward_one(x, &mut buf.bufs);
                ZeroForm::Subtract.finish(Activation::Tanh, g, &buf.g, out);
            }
            ZeroForm::Odd => {
                ZeroForm::mirror(x, &self.x_ref, &mut buf.mirror);
                buf.g.copy_from_slice(net.forward_one(x, &mut buf.bufs));
                let gm = net.forward_one(&buf.mirror, &mut buf.bufs);
                ZeroForm::Odd.finish(Activation::Tanh, &buf.g, gm, out);
            }
        }
    }

    /// Batched π for the minibatch `s` (`inputs × b`, feature-major) into
    /// `out` (`outputs × b`). `inp` (`inputs × columns(b)`) receives the
    /// network's input with the extra columns; `tape` must be sized for
    /// `columns(b)`.
    pub fn forward_batch<T: Scalar>(
        &self,
        net: &Mlp<T>,
        s: &[T],
        b: usize,
        inp: &mut [T],
        tape: &mut Tape<T>,
        out: &mut [T],
    ) {
        let (n_in, n_out) = (net.inputs(), net.outputs());
        let cols = self.columns(b);
        assert_eq!(tape.batch(), cols, "actor head: tape columns");
        if self.form == ZeroForm::None {
            out.copy_from_slice(net.forward(s, tape));
            return;
        }
        for f in 0..n_in {
            let row = &s[f * b..(f + 1) * b];
            let dst = &mut inp[f * cols..(f + 1) * cols];
            let r = T::from_f64(f64::from(self.x_ref[f]));
            dst[..b].copy_from_slice(row);
            if self.form == ZeroForm::Subtract {
                dst[b] = r;
            } else {
                let two_r = r + r;
                for (m, &v) in dst[b..].iter_mut().zip(row) {
                    *m = two_r - v;
                }
            }
        }
        let z = net.forward(&inp[..n_in * cols], tape);
        let half = T::from_f64(0.5);
        for i in 0..n_out {
            let zi = &z[i * cols..(i + 1) * cols];
            let oi = &mut out[i * b..(i + 1) * b];
            if self.form == ZeroForm::Subtract {
                for (o, &v) in oi.iter_mut().zip(&zi[..b]) {
                    *o = (v - zi[b]).tanh();
                }
            } else {
                for (j, o) in oi.iter_mut().enumerate() {
                    *o = (half * (zi[j] - zi[b + j])).tanh();
                }
            }
        }
    }

    /// ∂J/∂g over the `columns(b)` columns from ∂J/∂π (`d_pi`, `outputs × b`)
    /// and the π of [`ActorHead::forward_batch`] (`pi`); for `None` it is
    /// `d_pi` itself (the tanh is the network's own last layer).
    pub fn backward_batch<T: Scalar>(&self, pi: &[T], d_pi: &[T], b: usize, d_g: &mut [T]) {
        let cols = self.columns(b);
        let n_out = pi.len() / b;
        if self.form == ZeroForm::None {
            d_g[..n_out * b].copy_from_slice(d_pi);
            return;
        }
        let half = T::from_f64(0.5);
        for i in 0..n_out {
            let (p, dp) = (&pi[i * b..(i + 1) * b], &d_pi[i * b..(i + 1) * b]);
            let dg = &mut d_g[i * cols..(i + 1) * cols];
            if self.form == ZeroForm::Subtract {
                let mut sum = T::ZERO;
                for j in 0..b {
                    let dz = dp[j] * (T::ONE - p[j] * p[j]);
                    dg[j] = dz;
                    sum += dz;
                }
                dg[b] = -sum;
            } else {
                for j in 0..b {
                    let dz = half * dp[j] * (T::ONE - p[j] * p[j]);
                    dg[j] = dz;
                    dg[b + j] = -dz;
                }
            }
        }
    }
}
