//! The configured actor-critic agent (DDPG / TD3 / RS-DDPG, SPEC §3): the
//! networks, their targets and optimisers, and one gradient update.
//!
//! One update (`Agent::update`), for a minibatch (s, a, r, s′, 1−done):
//! 1. Target: a′ = π′(s′) (+ clip(N(0, σ²), −c, c), clipped to [−1, 1] with
//!    target smoothing); y = r + γ·(1−done)·minᵢ Q′ᵢ(s′, a′). Time-limit
//!    transitions are stored with done = false, so they bootstrap.
//! 2. Critics: L = Σᵢ mean_b (Qᵢ(s, a) − y)²; gradients clipped by their
//!    global L2 norm (if configured), one Adam step.
//! 3. Every `policy_delay`-th critic step: actor loss J = −mean_b Q₁(s, π(s))
//!    (through the just-updated critic), with CAPS (`caps_temporal` λ_T,
//!    `caps_spatial` λ_S, Mysore et al. 2021) plus λ_T·mean_b ‖π(s) −
//!    π(s′)‖² and λ_S·mean_b ‖π(s) − π(s + ε)‖², ε ~ N(0, caps_sigma²) on
//!    the scaled observation part of the input only; gradient clipped, Adam
//!    step; then every target network moves by Polyak averaging with τ.
//!
//! With CAPS the actor runs once over a wider batch, [s | s′ | s + ε]
//! (m·B columns, m = 1 + the terms on), so one backward pass gives the
//! exact gradient of every term.
//!
//! π and π′ are the actor networks under their output head
//! ([`crate::actor`]): with `actor_zero` they are exact at the setpoint,
//! and the gradient of step 3 flows through the correction.
//!
//! Invariant: `update` allocates nothing; its arithmetic is deterministic for
//! a given kernel backend, so a seeded run is reproducible bit for bit.

use crate::actor::{ActBuffers, ActorHead};
use crate::config::Config;
use crate::kernel::Scalar;
use crate::nn::{mlp_shapes, with_hidden_norm, Mlp, Scratch, Tape};
use crate::optim::{clip_grad_norm, polyak, Adam, AdamConfig};
use crate::replay::{Batch, ReplayBuffer};
use rand::Rng;
use rand_distr::StandardNormal;
use rsddpg_controller::Activation;

/// What the agent is built from: the run's [`Config`] (the update reads
/// its agent keys, e.g. `critics`, `policy_delay`, `gamma`, `batch_size`,
/// `backend`, documented there) and what the config does not hold.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentParams {
    /// The run's config.
    pub cfg: Config,
    /// The network input's width: the scaled observation and the action
    /// history ([`Config::input_dim`]).
    pub obs_dim: usize,
    /// Action width.
    pub act_dim: usize,
    /// The actor's input at the setpoint (the scaled setpoint observation,
    /// a zero history).
    pub x_ref: Vec<f32>,
    /// The scaled observation's width at the start of the input (the rest,
    /// `obs_dim − obs_part` values, is the action history): CAPS's spatial
    /// noise touches only this part.
    pub obs_part: usize,
    /// The privileged critic's extra inputs (0 without one,
    /// `Config::privileged_critic`): the critics read `obs_dim + privileged`
    /// observation values, the actor the first `obs_dim` of them.
    pub privileged: usize,
}

impl AgentParams {
    /// The agent of a run config (cloned once, here) for an environment of
    /// these widths (the network input adds the config's action history).
    pub fn from_config(cfg: &Config, obs_dim: usize, act_dim: usize) -> Self {
        AgentParams {
            cfg: cfg.clone(),
            obs_dim: cfg.input_dim(obs_dim, act_dim),
            act_dim,
            x_ref: crate::task::setpoint_input(cfg, obs_dim, act_dim),
            obs_part: obs_dim,
            privileged: 0,
        }
    }

    /// With `n` privileged critic inputs.
    pub fn with_privileged(self, n: usize) -> Self {
        AgentParams {
            privileged: n,
            ..self
        }
    }

    /// The critics' observation width: the actor's input and the
    /// privileged values.
    pub fn critic_obs_dim(&self) -> usize {
        self.obs_dim + self.privileged
    }
}

/// Losses of one update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateStats {
    /// Σᵢ mean (Qᵢ − y)².
    pub critic_loss: f64,
    /// −mean Q₁(s, π(s)), when the actor stepped.
    pub actor_loss: Option<f64>,
}

/// Networks, targets, optimisers, counters and the update's workspace.
#[derive(Debug, Clone)]
pub struct Agent<T> {
    /// The config and widths it was built from.
    pub p: AgentParams,
    /// π
    pub actor: Mlp<T>,
    /// π′
    pub actor_target: Mlp<T>,
    /// Q₁ (, Q₂)
    pub critics: Vec<Mlp<T>>,
    /// Q′₁ (, Q′₂)
    pub critic_targets: Vec<Mlp<T>>,
    /// Actor optimiser.
    pub actor_opt: Adam<T>,
    /// One optimiser per critic (Adam is elementwise: the same as one
    /// optimiser over both).
    pub critic_opts: Vec<Adam<T>>,
    /// Critic steps taken.
    pub critic_updates: u64,
    /// Actor (and target) steps taken.
    pub actor_updates: u64,
    /// The actor's output head (π from the network g).
    pub head: ActorHead,
    ws: Workspace<T>,
}

#[derive(Debug, Clone)]
struct Workspace<T> {
    /// The current minibatch.
    batch: Batch<T>,
    /// Tapes of the actor (`head.columns(B)` columns) and the critics; the
    /// target networks borrow the actor's and the first critic's (their
    /// outputs are consumed at once).
    tape_actor: Tape<T>,
    /// The actor's input with the head's extra columns, obs × columns.
    actor_in: Vec<T>,
    /// π(s) of the last batched actor pass, act × B.
    pi: Vec<T>,
    /// ∂J/∂g over the actor's columns, act × columns.
    d_g: Vec<T>,
    tape_critics: Vec<Tape<T>>,
    scratch: Scratch<T>,
    /// Target smoothing noise, act_dim × B.
    noise: Vec<T>,
    /// y, B.
    y: Vec<T>,
    /// min Q′, B.
    qmin: Vec<T>,
    /// ∂L/∂Q, B.
    dq: Vec<T>,
    /// (s, π(s)), (critic obs+act) × B (s with its privileged values).
    s_pi: Vec<T>,
    /// ∂J/∂(s, a), (critic obs+act) × B.
    d_sa: Vec<T>,
    /// ∂J/∂a, act × B.
    d_a: Vec<T>,
    /// Gradient buffers, one per critic; the actor's gradient reuses the
    /// first (the critics' are consumed before the actor step), which keeps
    /// the update's working set smaller.
    grads: Vec<Vec<T>>,
    /// The CAPS pass (None when both terms are off).
    caps: Option<CapsWorkspace<T>>,
}

/// Buffers of the actor's CAPS pass over m·B columns: [s | s′ | s + ε]
/// (the blocks of the terms that are on, in that order).
#[derive(Debug, Clone)]
struct CapsWorkspace<T> {
    /// Column blocks: 1 + temporal + spatial.
    m: usize,
    /// The block of s′ and of s + ε (None when that term is off).
    temporal: Option<usize>,
    spatial: Option<usize>,
    /// The stacked input, obs × m·B.
    s: Vec<T>,
    /// The head's input with its extra columns, obs × columns(m·B).
    inp: Vec<T>,
    tape: Tape<T>,
    /// π over the m·B columns, act × m·B.
    pi: Vec<T>,
    /// ∂J/∂π, act × m·B.
    d_pi: Vec<T>,
    /// ∂J/∂g, act × columns(m·B).
    d_g: Vec<T>,
    /// ε, obs_part × B (drawn at each actor step).
    noise: Vec<T>,
}

impl<T: Scalar> Agent<T> {
    /// Fresh networks drawn from `rng` (actor, then each critic; targets are
    /// copies) and zero optimiser state.
    ///
    /// Panics unless `p.cfg.critics` is 1 or 2 and `p.cfg.policy_delay` ≥ 1
    /// ([`Config::validate`] checks both for user input).
    pub fn new(p: AgentParams, rng: &mut impl Rng) -> Self {
        assert!(
            (1..=2).contains(&p.cfg.critics) && p.cfg.policy_delay >= 1,
            "agent: 1 or 2 critics, delay ≥ 1"
        );
        let (od, ad, cd) = (p.obs_dim, p.act_dim, p.critic_obs_dim());
        assert_eq!(p.x_ref.len(), od, "agent: x_ref width");
        assert!(p.obs_part <= od, "agent: obs_part within the input");
        let head = ActorHead {
            form: p.cfg.actor_zero,
            x_ref: p.x_ref.clone(),
        };
        let actor = Mlp::init(
            mlp_shapes(od, &p.cfg.actor_hidden, ad, head.out_activation()),
            Some(p.cfg.actor_out_init),
            rng,
        );
        let critics: Vec<Mlp<T>> = (0..p.cfg.critics)
            .map(|_| {
                let shapes = mlp_shapes(cd + ad, &p.cfg.critic_hidden, 1, Activation::Linear);
                let shapes = if p.cfg.critic_layernorm {
                    with_hidden_norm(shapes)
                } else {
                    shapes
                };
                Mlp::init(shapes, None, rng)
            })
            .collect();
        let b = p.cfg.batch_size;
        let cols = head.columns(b);
        let caps = p.cfg.caps().then(|| {
            let temporal = (p.cfg.caps_temporal > 0.0).then_some(1);
            let spatial = (p.cfg.caps_spatial > 0.0).then_some(1 + usize::from(temporal.is_some()));
            let m = 1 + usize::from(temporal.is_some()) + usize::from(spatial.is_some());
            let ccols = head.columns(m * b);
            CapsWorkspace {
                m,
                temporal,
                spatial,
                s: vec![T::ZERO; od * m * b],
                inp: vec![T::ZERO; od * ccols],
                tape: Tape::new(&actor, ccols, p.cfg.backend),
                pi: vec![T::ZERO; ad * m * b],
                d_pi: vec![T::ZERO; ad * m * b],
                d_g: vec![T::ZERO; ad * ccols],
                noise: vec![T::ZERO; p.obs_part * b],
            }
        });
        let scratch_cols = caps
            .as_ref()
            .map_or(cols, |c| cols.max(head.columns(c.m * b)));
        let ws = Workspace {
            batch: Batch::new(b, cd, ad),
            tape_actor: Tape::new(&actor, cols, p.cfg.backend),
            actor_in: vec![T::ZERO; od * cols],
            pi: vec![T::ZERO; ad * b],
            d_g: vec![T::ZERO; ad * cols],
            tape_critics: critics
                .iter()
                .map(|c| Tape::new(c, b, p.cfg.backend))
                .collect(),
            scratch: Scratch::new(actor.max_width().max(critics[0].max_width()), scratch_cols),
            noise: vec![T::ZERO; ad * b],
            y: vec![T::ZERO; b],
            qmin: vec![T::ZERO; b],
            dq: vec![T::ZERO; b],
            s_pi: vec![T::ZERO; (cd + ad) * b],
            d_sa: vec![T::ZERO; (cd + ad) * b],
            d_a: vec![T::ZERO; ad * b],
            grads: critics
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    vec![
                        T::ZERO;
                        if i == 0 {
                            c.len().max(actor.len())
                        } else {
                            c.len()
                        }
                    ]
                })
                .collect(),
            caps,
        };
        let actor_opt = Adam::new(
            AdamConfig {
                lr: p.cfg.actor_lr,
                ..AdamConfig::default()
            },
            actor.len(),
        );
        let critic_opts = critics
            .iter()
            .map(|c| {
                Adam::new(
                    AdamConfig {
                        lr: p.cfg.critic_lr,
                        ..AdamConfig::default()
                    },
                    c.len(),
                )
            })
            .collect();
        Agent {
            actor_target: actor.clone(),
            critic_targets: critics.clone(),
            actor,
            critics,
            actor_opt,
            critic_opts,
            critic_updates: 0,
            actor_updates: 0,
            head,
            p,
            ws,
        }
    }

    /// The minibatch buffers (tests fill them by hand).
    pub fn batch_mut(&mut self) -> &mut Batch<T> {
        &mut self.ws.batch
    }

    /// Samples a minibatch from `replay` and runs one update.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> UpdateStats {
        replay.sample_into(rng, &mut self.ws.batch);
        self.update_on_batch(rng)
    }

    /// Step 1: the TD targets y for the current minibatch (into the
    /// workspace; returned for tests). Draws the smoothing noise from `rng`.
    pub fn td_targets(&mut self, rng: &mut impl Rng) -> &[T] {
        let (od, cd, b) = (
            self.p.obs_dim,
            self.p.critic_obs_dim(),
            self.p.cfg.batch_size,
        );
        let ws = &mut self.ws;
        // The actor reads the first od features (feature-major: a prefix).
        let s2 = &ws.batch.next_obs_act[..od * b];
        self.head.forward_batch(
            &self.actor_target,
            s2,
            b,
            &mut ws.actor_in,
            &mut ws.tape_actor,
            &mut ws.pi,
        );
        let (_, a2_slot) = ws.batch.next_obs_act.split_at_mut(cd * b);
        a2_slot.copy_from_slice(&ws.pi);
        if self.p.cfg.target_policy_noise > 0.0 {
            let c = self.p.cfg.target_noise_clip;
            for (n, a) in ws.noise.iter_mut().zip(a2_slot.iter_mut()) {
                let e: f64 = rng.sample(StandardNormal);
                *n = T::from_f64((self.p.cfg.target_policy_noise * e).clamp(-c, c));
                let v = *a + *n;
                *a = if v > T::ONE {
                    T::ONE
                } else if v < -T::ONE {
                    -T::ONE
                } else {
                    v
                };
            }
        }
        for (i, qt) in self.critic_targets.iter().enumerate() {
            let q = qt.forward(&ws.batch.next_obs_act, &mut ws.tape_critics[0]);
            if i == 0 {
                ws.qmin.copy_from_slice(q);
            } else {
                for (m, &v) in ws.qmin.iter_mut().zip(q) {
                    if v < *m {
                        *m = v;
                    }
                }
            }
        }
        let g = T::from_f64(self.p.cfg.gamma);
        for j in 0..b {
            ws.y[j] = ws.batch.reward[j] + g * ws.batch.not_done[j] * ws.qmin[j];
        }
        &ws.y
    }

    /// Steps 1–3 on the current minibatch.
    pub fn update_on_batch(&mut self, rng: &mut impl Rng) -> UpdateStats {
        self.td_targets(rng);
        let critic_loss = self.critic_step();
        self.critic_updates += 1;
        let mut actor_loss = None;
        if self
            .critic_updates
            .is_multiple_of(self.p.cfg.policy_delay as u64)
        {
            let tau = self.p.cfg.tau;
            // During the critic's burn-in the actor stays where it started.
            if self.critic_updates > self.p.cfg.critic_burn_in as u64 {
                self.draw_caps_noise(rng);
                actor_loss = Some(self.actor_step());
                self.actor_updates += 1;
                polyak(&mut self.actor_target.params, &self.actor.params, tau);
            }
            for (t, c) in self.critic_targets.iter_mut().zip(&self.critics) {
                polyak(&mut t.params, &c.params, tau);
            }
        }
        UpdateStats {
            critic_loss,
            actor_loss,
        }
    }

    /// The critic loss and its gradients for the current minibatch and
    /// targets, without stepping (for tests and `critic_step`).
    pub fn critic_loss_grad(&mut self) -> f64 {
        let b = self.p.cfg.batch_size;
        let ws = &mut self.ws;
        let inv_b = T::from_f64(1.0 / b as f64);
        let two_inv_b = T::from_f64(2.0 / b as f64);
        let mut loss = 0.0;
        for (i, c) in self.critics.iter().enumerate() {
            let q = c.forward(&ws.batch.obs_act, &mut ws.tape_critics[i]);
            let mut li = T::ZERO;
            for ((dq, &qj), &yj) in ws.dq.iter_mut().zip(q).zip(&ws.y) {
                let e = qj - yj;
                li += e * e;
                *dq = two_inv_b * e;
            }
            loss += (li * inv_b).to_f64();
            c.backward(
                &ws.batch.obs_act,
                &ws.tape_critics[i],
                &mut ws.scratch,
                &mut ws.dq,
                Some(&mut ws.grads[i][..c.len()]),
                None,
            );
        }
        loss
    }

    fn critic_step(&mut self) -> f64 {
        let loss = self.critic_loss_grad();
        let nc = self.critics[0].len();
        if let Some(maxn) = self.p.cfg.grad_clip {
            // One global norm over every critic's gradient (no allocation:
            // there are one or two).
            match self.ws.grads.as_mut_slice() {
                [g0] => {
                    clip_grad_norm(&mut [&mut g0[..nc]], maxn);
                }
                [g0, g1] => {
                    clip_grad_norm(&mut [&mut g0[..nc], &mut g1[..nc]], maxn);
                }
                _ => unreachable!("1 or 2 critics (checked by the config)"),
            }
        }
        for ((c, opt), g) in self
            .critics
            .iter_mut()
            .zip(&mut self.critic_opts)
            .zip(&self.ws.grads)
        {
            opt.step(&mut c.params, &g[..nc]);
        }
        loss
    }

    /// Draws CAPS's spatial perturbation ε ~ N(0, caps_sigma²) for the next
    /// actor step (nothing without the spatial term).
    fn draw_caps_noise(&mut self, rng: &mut impl Rng) {
        let sigma = self.p.cfg.caps_sigma;
        if let Some(c) = self.ws.caps.as_mut().filter(|c| c.spatial.is_some()) {
            for v in c.noise.iter_mut() {
                let e: f64 = rng.sample(StandardNormal);
                *v = T::from_f64(sigma * e);
            }
        }
    }

    /// CAPS's spatial perturbation (obs_part × B, feature-major), for tests
    /// to set by hand; None without the spatial term.
    pub fn caps_noise_mut(&mut self) -> Option<&mut [T]> {
        self.ws
            .caps
            .as_mut()
            .filter(|c| c.spatial.is_some())
            .map(|c| c.noise.as_mut_slice())
    }

    /// The actor loss J = −mean Q₁(s, π(s)) (+ the CAPS terms) and its
    /// gradient w.r.t. the actor (in the workspace), without stepping.
    pub fn actor_loss_grad(&mut self) -> f64 {
        if self.ws.caps.is_some() {
            return self.actor_loss_grad_caps();
        }
        let (od, ad, b) = (self.p.obs_dim, self.p.act_dim, self.p.cfg.batch_size);
        let cd = self.p.critic_obs_dim();
        let ws = &mut self.ws;
        let s = &ws.batch.obs_act[..od * b];
        self.head.forward_batch(
            &self.actor,
            s,
            b,
            &mut ws.actor_in,
            &mut ws.tape_actor,
            &mut ws.pi,
        );
        ws.s_pi[..cd * b].copy_from_slice(&ws.batch.obs_act[..cd * b]);
        ws.s_pi[cd * b..].copy_from_slice(&ws.pi);
        let q = self.critics[0].forward(&ws.s_pi, &mut ws.tape_critics[0]);
        let mut sum = T::ZERO;
        for &v in q {
            sum += v;
        }
        let loss = -(sum.to_f64()) / b as f64;
        ws.dq.fill(T::from_f64(-1.0 / b as f64));
        self.critics[0].backward(
            &ws.s_pi,
            &ws.tape_critics[0],
            &mut ws.scratch,
            &mut ws.dq,
            None,
            Some(&mut ws.d_sa),
        );
        ws.d_a.copy_from_slice(&ws.d_sa[cd * b..(cd + ad) * b]);
        let cols = self.head.columns(b);
        self.head.backward_batch(&ws.pi, &ws.d_a, b, &mut ws.d_g);
        let x = if self.head.form.is_corrected() {
            &ws.actor_in[..od * cols]
        } else {
            &ws.batch.obs_act[..od * b]
        };
        self.actor.backward(
            x,
            &ws.tape_actor,
            &mut ws.scratch,
            &mut ws.d_g[..ad * cols],
            Some(&mut ws.grads[0][..self.actor.len()]),
            None,
        );
        loss
    }

    /// [`Agent::actor_loss_grad`] with CAPS: one actor pass over
    /// [s | s′ | s + ε], the critic term on the first block, the smoothness
    /// terms between the first and the others, one backward pass.
    fn actor_loss_grad_caps(&mut self) -> f64 {
        let (od, ad, b) = (self.p.obs_dim, self.p.act_dim, self.p.cfg.batch_size);
        let (op, cd) = (self.p.obs_part, self.p.critic_obs_dim());
        let ws = &mut self.ws;
        let c = ws.caps.as_mut().expect("the CAPS workspace");
        let cb = c.m * b;
        let s = &ws.batch.obs_act[..od * b];
        let s2 = &ws.batch.next_obs_act[..od * b];
        for f in 0..od {
            let dst = &mut c.s[f * cb..(f + 1) * cb];
            let row = &s[f * b..(f + 1) * b];
            dst[..b].copy_from_slice(row);
            if let Some(k) = c.temporal {
                dst[k * b..(k + 1) * b].copy_from_slice(&s2[f * b..(f + 1) * b]);
            }
            if let Some(k) = c.spatial {
                let d = &mut dst[k * b..(k + 1) * b];
                if f < op {
                    let e = &c.noise[f * b..(f + 1) * b];
                    for ((d, &x), &e) in d.iter_mut().zip(row).zip(e) {
                        *d = x + e;
                    }
                } else {
                    d.copy_from_slice(row);
                }
            }
        }
        self.head
            .forward_batch(&self.actor, &c.s, cb, &mut c.inp, &mut c.tape, &mut c.pi);
        // The critic term on the first block.
        ws.s_pi[..cd * b].copy_from_slice(&ws.batch.obs_act[..cd * b]);
        for i in 0..ad {
            ws.s_pi[(cd + i) * b..(cd + i + 1) * b].copy_from_slice(&c.pi[i * cb..i * cb + b]);
        }
        let q = self.critics[0].forward(&ws.s_pi, &mut ws.tape_critics[0]);
        let mut sum = T::ZERO;
        for &v in q {
            sum += v;
        }
        let mut loss = -(sum.to_f64()) / b as f64;
        ws.dq.fill(T::from_f64(-1.0 / b as f64));
        self.critics[0].backward(
            &ws.s_pi,
            &ws.tape_critics[0],
            &mut ws.scratch,
            &mut ws.dq,
            None,
            Some(&mut ws.d_sa),
        );
        c.d_pi.fill(T::ZERO);
        for i in 0..ad {
            c.d_pi[i * cb..i * cb + b].copy_from_slice(&ws.d_sa[(cd + i) * b..(cd + i + 1) * b]);
        }
        // λ·mean_b ‖π(s) − π(block k)‖²: ∂/∂π(s) = 2λ/B·d, ∂/∂π(k) = −2λ/B·d.
        for (block, lambda) in [
            (c.temporal, self.p.cfg.caps_temporal),
            (c.spatial, self.p.cfg.caps_spatial),
        ] {
            let Some(k) = block else { continue };
            let g = T::from_f64(2.0 * lambda / b as f64);
            let mut sq = T::ZERO;
            for i in 0..ad {
                for j in 0..b {
                    let (a, o) = (i * cb + j, i * cb + k * b + j);
                    let d = c.pi[a] - c.pi[o];
                    sq += d * d;
                    c.d_pi[a] += g * d;
                    c.d_pi[o] -= g * d;
                }
            }
            loss += lambda * sq.to_f64() / b as f64;
        }
        let cols = self.head.columns(cb);
        self.head.backward_batch(&c.pi, &c.d_pi, cb, &mut c.d_g);
        let x = if self.head.form.is_corrected() {
            &c.inp[..od * cols]
        } else {
            &c.s[..]
        };
        self.actor.backward(
            x,
            &c.tape,
            &mut ws.scratch,
            &mut c.d_g[..ad * cols],
            Some(&mut ws.grads[0][..self.actor.len()]),
            None,
        );
        loss
    }

    fn actor_step(&mut self) -> f64 {
        let loss = self.actor_loss_grad();
        if let Some(maxn) = self.p.cfg.grad_clip {
            clip_grad_norm(&mut [&mut self.ws.grads[0][..self.actor.len()]], maxn);
        }
        let na = self.actor.len();
        self.actor_opt
            .step(&mut self.actor.params, &self.ws.grads[0][..na]);
        loss
    }

    /// The actor gradient of the last `actor_loss_grad`.
    pub fn actor_grad(&self) -> &[T] {
        &self.ws.grads[0][..self.actor.len()]
    }

    /// The gradient of critic `i` from the last `critic_loss_grad` (until
    /// the next `actor_loss_grad`, which reuses the first buffer).
    pub fn critic_grad(&self, i: usize) -> &[T] {
        &self.ws.grads[i][..self.critics[i].len()]
    }

    /// Floating-point operations of one update, counted: GEMMs (2·m·n·k),
    /// elementwise layer work, Adam (12 per parameter), clipping (3 per
    /// parameter) and Polyak (3 per parameter), with the actor/target part
    /// divided by the policy delay.
    pub fn flops_per_update(&self) -> f64 {
        let b = self.p.cfg.batch_size as f64;
        let fwd = |m: &Mlp<T>| {
            m.shapes()
                .iter()
                .map(|s| 2.0 * (s.inputs * s.outputs) as f64 * b + 2.0 * s.outputs as f64 * b)
                .sum::<f64>()
        };
        // Backward: act' and bias sum per output, dW always, dX for l > 0
        // (plus l = 0 when the input gradient is wanted).
        let bwd = |m: &Mlp<T>, dw: bool, dx0: bool| {
            m.shapes()
                .iter()
                .enumerate()
                .map(|(l, s)| {
                    let mn = (s.inputs * s.outputs) as f64 * b;
                    let mut f = 2.0 * s.outputs as f64 * b;
                    if dw {
                        f += 2.0 * mn;
                    }
                    if l > 0 || dx0 {
                        f += 2.0 * mn;
                    }
                    f
                })
                .sum::<f64>()
        };
        let a = &self.actor;
        let c = &self.critics[0];
        // The actor's passes run over the head's extra columns too.
        let acols = self.head.columns(self.p.cfg.batch_size) as f64 / b;
        // The actor step's passes run over the CAPS blocks too.
        let acols_step = self.ws.caps.as_ref().map_or(acols, |c| {
            self.head.columns(c.m * self.p.cfg.batch_size) as f64 / b
        });
        let nc = self.critics.len() as f64;
        let (na, ncp) = (a.len() as f64, c.len() as f64);
        let clip = if self.p.cfg.grad_clip.is_some() {
            3.0
        } else {
            0.0
        };
        let critic = acols * fwd(a) + nc * fwd(c) // targets
            + nc * (fwd(c) + bwd(c, true, false)) // critic loss and gradient
            + nc * ncp * (12.0 + clip);
        let actor = acols_step * fwd(a)
            + fwd(c)
            + bwd(c, false, true)
            + acols_step * bwd(a, true, false)
            + na * (12.0 + clip)
            + 3.0 * (na + nc * ncp);
        critic + actor / self.p.cfg.policy_delay as f64
    }
}

impl Agent<f32> {
    /// The deterministic action π(x) for one scaled observation, through the
    /// controller crate's `dense_raw` and setpoint correction (bit-identical
    /// to the saved policy).
    pub fn act(&self, x: &[f32], buf: &mut ActBuffers, out: &mut [f32]) {
        self.head.act_one(&self.actor, x, buf, None, out);
    }

    /// Scratch for [`Agent::act`].
    pub fn act_buffers(&self) -> ActBuffers {
        ActBuffers::new(&self.actor)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // finite differences index by parameter
mod tests {
    use super::*;
    use crate::kernel::Backend;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rsddpg_controller::policy::ZeroForm;

    pub(crate) fn small_params(critics: usize, delay: usize) -> AgentParams {
        AgentParams {
            cfg: Config {
                actor_hidden: vec![5, 4],
                critic_hidden: vec![6, 4],
                critic_layernorm: false,
                critics,
                policy_delay: delay,
                target_policy_noise: 0.0,
                target_noise_clip: 0.5,
                gamma: 0.9,
                tau: 0.1,
                actor_lr: 1e-3,
                critic_lr: 1e-3,
                grad_clip: None,
                batch_size: 7,
                actor_out_init: 0.5,
                backend: Backend::Portable,
                actor_zero: ZeroForm::None,
                ..Config::default()
            },
            obs_dim: 3,
            act_dim: 2,
            x_ref: vec![0.0; 3],
            obs_part: 3,
            privileged: 0,
        }
    }

    fn fill_batch<T: Scalar>(agent: &mut Agent<T>, rng: &mut impl Rng, not_done: T) {
        let b = agent.batch_mut();
        for v in b
            .obs_act
            .iter_mut()
            .chain(b.next_obs_act.iter_mut())
            .chain(b.reward.iter_mut())
        {
            *v = T::from_f64(rng.gen_range(-1.0..1.0));
        }
        b.not_done.fill(not_done);
    }

    #[test]
    fn delayed_update_steps_actor_and_targets_once_every_d_critic_steps() {
        for d in [1usize, 2, 3] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut ag = Agent::<f32>::new(small_params(2, d), &mut rng);
            let mut actor_changes = 0;
            let mut target_changes = 0;
            let mut critic_changes = 0;
            for _ in 0..12 {
                fill_batch(&mut ag, &mut rng, 1.0);
                let (a0, at0, c0, ct0) = (
                    ag.actor.params.clone(),
                    ag.actor_target.params.clone(),
                    ag.critics[1].params.clone(),
                    ag.critic_targets[1].params.clone(),
                );
                let st = ag.update_on_batch(&mut rng);
                actor_changes += usize::from(ag.actor.params != a0);
                target_changes += usize::from(ag.actor_target.params != at0);
                assert_eq!(
                    ag.critic_targets[1].params != ct0,
                    ag.actor_target.params != at0
                );
                critic_changes += usize::from(ag.critics[1].params != c0);
                assert_eq!(st.actor_loss.is_some(), ag.actor.params != a0);
            }
            assert_eq!(critic_changes, 12, "d = {d}");
            assert_eq!(actor_changes, 12 / d, "d = {d}");
            assert_eq!(target_changes, 12 / d, "d = {d}");
            assert_eq!((ag.critic_updates, ag.actor_updates), (12, (12 / d) as u64));
        }
    }

    #[test]
    fn the_actor_waits_out_the_critic_burn_in_and_the_targets_do_not() {
        let d = 2;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut p = small_params(2, d);
        p.cfg.critic_burn_in = 6;
        let mut ag = Agent::<f32>::new(p, &mut rng);
        for k in 1..=12u64 {
            fill_batch(&mut ag, &mut rng, 1.0);
            let (a0, ct0) = (ag.actor.params.clone(), ag.critic_targets[0].params.clone());
            let st = ag.update_on_batch(&mut rng);
            let actor_moved = ag.actor.params != a0;
            assert_eq!(actor_moved, k > 6 && k % 2 == 0, "update {k}");
            assert_eq!(st.actor_loss.is_some(), actor_moved, "update {k}");
            assert_eq!(ag.critic_targets[0].params != ct0, k % 2 == 0, "update {k}");
        }
        assert_eq!((ag.critic_updates, ag.actor_updates), (12, 3));
    }

    #[test]
    fn time_limit_transitions_bootstrap() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let base = small_params(1, 1);
        let p = AgentParams {
            cfg: Config {
                critics: 1,
                ..base.cfg
            },
            ..base
        };
        let mut ag = Agent::<f64>::new(p.clone(), &mut rng);
        // A transition stored at the time limit is done = false.
        let mut rb = ReplayBuffer::new(10, 3, 2);
        rb.push(
            &[0.1, 0.2, 0.3],
            &[0.5, -0.5],
            0.7,
            &[0.4, -0.1, 0.2],
            false,
        );
        let mut srng = ChaCha8Rng::seed_from_u64(0);
        rb.sample_into(&mut srng, ag.batch_mut());
        let y = ag.td_targets(&mut rng).to_vec();
        // By hand: Q′(s′, π′(s′)) through the single-sample path.
        let s2 = [0.4f32, -0.1, 0.2].map(f64::from);
        let mut a2 = [0.0; 2];
        let mut h = s2.to_vec();
        for l in 0..ag.actor_target.shapes().len() {
            h = dense_f64(&ag.actor_target, l, &h);
        }
        a2.copy_from_slice(&h);
        let mut x = vec![s2[0], s2[1], s2[2], a2[0], a2[1]];
        for l in 0..ag.critic_targets[0].shapes().len() {
            x = dense_f64(&ag.critic_targets[0], l, &x);
        }
        let want = f64::from(0.7f32) + 0.9 * x[0];
        for v in y {
            assert!((v - want).abs() < 1e-12, "{v} vs {want}");
        }
        assert!(x[0].abs() > 1e-3, "Q′ is not trivially zero");
        // A true terminal (done = true) would not bootstrap.
        ag.batch_mut().not_done.fill(0.0);
        let y = ag.td_targets(&mut rng).to_vec();
        assert!((y[0] - f64::from(0.7f32)).abs() < 1e-12);
    }

    fn dense_f64(m: &Mlp<f64>, l: usize, x: &[f64]) -> Vec<f64> {
        let s = m.shapes()[l];
        let (w, b) = m.layer(l);
        (0..s.outputs)
            .map(|o| {
                let z = b[o]
                    + (0..s.inputs)
                        .map(|i| w[o * s.inputs + i] * x[i])
                        .sum::<f64>();
                match s.act {
                    Activation::Relu => z.max(0.0),
                    Activation::Tanh => z.tanh(),
                    Activation::Linear => z,
                }
            })
            .collect()
    }

    /// Relative error ‖g − g_fd‖ / max(‖g_fd‖, tiny), and the worst element.
    fn compare(g: &[f64], fd: &[f64]) -> f64 {
        let num: f64 = g
            .iter()
            .zip(fd)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let den: f64 = fd.iter().map(|b| b * b).sum::<f64>().sqrt().max(1e-12);
        num / den
    }

    #[test]
    fn critic_td_loss_gradient_matches_finite_differences() {
        // One and two critics, with and without LayerNorm, with one-step
        // (bootstrap factor 1) and n-step (γ^(m−1) = 0.81) targets.
        for (critics, critic_layernorm, boot) in [
            (1, false, 1.0),
            (2, false, 1.0),
            (1, true, 1.0),
            (2, true, 0.81),
            (1, false, 0.81),
        ] {
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let base = small_params(critics, 1);
            let p = AgentParams {
                cfg: Config {
                    critic_layernorm,
                    ..base.cfg
                },
                ..base
            };
            let mut ag = Agent::<f64>::new(p, &mut rng);
            fill_batch(&mut ag, &mut rng, boot);
            ag.td_targets(&mut rng);
            for i in 0..critics {
                let (g, fd) = critic_grad_and_finite_differences(&mut ag, i);
                let err = compare(&g, &fd);
                assert!(
                    err < 1e-4,
                    "critic {i} (layernorm {critic_layernorm}, boot {boot}): relative error {err}"
                );
            }
        }
    }

    /// Critic `i`'s gradient of `critic_loss_grad` and its f64 central
    /// differences (h = 1e-6) on the current minibatch and TD targets.
    fn critic_grad_and_finite_differences(ag: &mut Agent<f64>, i: usize) -> (Vec<f64>, Vec<f64>) {
        ag.critic_loss_grad();
        let g = ag.critic_grad(i).to_vec();
        let h = 1e-6;
        let mut fd = vec![0.0; g.len()];
        for k in 0..g.len() {
            let p0 = ag.critics[i].params[k];
            ag.critics[i].params[k] = p0 + h;
            let lp = ag.critic_loss_grad();
            ag.critics[i].params[k] = p0 - h;
            let lm = ag.critic_loss_grad();
            ag.critics[i].params[k] = p0;
            fd[k] = (lp - lm) / (2.0 * h);
        }
        (g, fd)
    }

    #[test]
    fn actor_loss_gradient_matches_finite_differences() {
        for critic_layernorm in [false, true] {
            actor_gradient_case(critic_layernorm);
        }
    }

    /// The actor gradient of `actor_loss_grad` and its f64 central
    /// differences (h = 1e-6) on the current minibatch.
    fn actor_grad_and_finite_differences(ag: &mut Agent<f64>) -> (Vec<f64>, Vec<f64>) {
        ag.actor_loss_grad();
        let g = ag.actor_grad().to_vec();
        let h = 1e-6;
        let mut fd = vec![0.0; g.len()];
        for k in 0..g.len() {
            let p0 = ag.actor.params[k];
            ag.actor.params[k] = p0 + h;
            let lp = ag.actor_loss_grad();
            ag.actor.params[k] = p0 - h;
            let lm = ag.actor_loss_grad();
            ag.actor.params[k] = p0;
            fd[k] = (lp - lm) / (2.0 * h);
        }
        (g, fd)
    }

    fn actor_gradient_case(critic_layernorm: bool) {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let base = small_params(1, 1);
        let p = AgentParams {
            cfg: Config {
                critic_layernorm,
                ..base.cfg
            },
            ..base
        };
        let mut ag = Agent::<f64>::new(p, &mut rng);
        fill_batch(&mut ag, &mut rng, 1.0);
        let (g, fd) = actor_grad_and_finite_differences(&mut ag);
        let err = compare(&g, &fd);
        assert!(err < 1e-4, "actor: relative error {err}");
        assert!(
            g.iter().any(|v| v.abs() > 1e-6),
            "gradient is not trivially zero"
        );
    }

    #[test]
    fn a_privileged_critic_reads_more_than_the_actor_and_its_gradients_hold() {
        // Two privileged values: the critics read 3 + 2 observation values
        // and the 2 actions, the actor the first 3 (a prefix of the
        // feature-major batch).
        for (caps, critics) in [(false, 1), (true, 2)] {
            let mut rng = ChaCha8Rng::seed_from_u64(26);
            let base = small_params(critics, 1).with_privileged(2);
            let p = AgentParams {
                cfg: Config {
                    caps_spatial: if caps { 0.5 } else { 0.0 },
                    caps_temporal: if caps { 0.3 } else { 0.0 },
                    ..base.cfg
                },
                ..base
            };
            let mut ag = Agent::<f64>::new(p, &mut rng);
            assert_eq!(ag.actor.shapes()[0].inputs, 3);
            assert_eq!(ag.critics[0].shapes()[0].inputs, 3 + 2 + 2);
            fill_batch(&mut ag, &mut rng, 1.0);
            ag.draw_caps_noise(&mut rng);
            // The actor's loss gradient through a critic that reads the
            // privileged rows.
            let (g, fd) = actor_grad_and_finite_differences(&mut ag);
            assert!(compare(&g, &fd) < 1e-4, "actor (caps {caps})");
            assert!(g.iter().any(|v| v.abs() > 1e-6));
            // The critics' TD gradient.
            ag.td_targets(&mut rng);
            let (g, fd) = critic_grad_and_finite_differences(&mut ag, 0);
            assert!(compare(&g, &fd) < 1e-4, "critic (caps {caps})");
            // The privileged rows move Q, not π: the TD targets change
            // with the next state's privileged values, the target
            // actor's actions do not.
            let b = ag.p.cfg.batch_size;
            let y0 = ag.td_targets(&mut rng).to_vec();
            let a0 = ag.batch_mut().next_obs_act[5 * b..].to_vec();
            for v in &mut ag.batch_mut().next_obs_act[3 * b..5 * b] {
                *v += 0.5;
            }
            let y1 = ag.td_targets(&mut rng).to_vec();
            assert_eq!(ag.batch_mut().next_obs_act[5 * b..], a0[..]);
            assert_ne!(y0, y1);
        }
    }

    #[test]
    fn corrected_actor_gradients_match_finite_differences() {
        for form in [ZeroForm::Subtract, ZeroForm::Odd] {
            let mut rng = ChaCha8Rng::seed_from_u64(16);
            let base = small_params(1, 1);
            let p = AgentParams {
                cfg: Config {
                    actor_zero: form,
                    ..base.cfg
                },
                // A non-zero setpoint input exercises the reference term.
                x_ref: vec![0.1, -0.2, 0.3],
                ..base
            };
            let mut ag = Agent::<f64>::new(p, &mut rng);
            fill_batch(&mut ag, &mut rng, 1.0);
            let (g, fd) = actor_grad_and_finite_differences(&mut ag);
            let err = compare(&g, &fd);
            assert!(err < 1e-4, "{form:?}: relative error {err}");
            // The last layer's bias cancels in both forms: its gradient is 0.
            let nl = ag.actor.shapes().len();
            let (_, bo) = ag.actor.offs_of(nl - 1);
            assert!(
                g[bo..].iter().all(|v| v.abs() < 1e-12),
                "{form:?}: {:?}",
                &g[bo..]
            );
            assert!(g.iter().any(|v| v.abs() > 1e-6), "{form:?}: trivially zero");
        }
    }

    #[test]
    fn corrected_actors_are_exactly_zero_at_the_setpoint() {
        for form in [ZeroForm::Subtract, ZeroForm::Odd] {
            for seed in 0..20 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let base = small_params(1, 1);
                let p = AgentParams {
                    cfg: Config {
                        actor_zero: form,
                        actor_out_init: 1.0,
                        ..base.cfg
                    },
                    ..base
                };
                let mut ag = Agent::<f32>::new(p, &mut rng);
                // Weights far from their initialisation, biases included.
                for v in ag.actor.params.iter_mut() {
                    *v += rng.gen_range(-1.0f32..1.0);
                }
                let mut buf = ag.act_buffers();
                let mut out = [1.0f32; 2];
                ag.act(&[0.0; 3], &mut buf, &mut out);
                assert_eq!(out, [0.0, 0.0], "{form:?} seed {seed}");
                // Away from the setpoint it is not trivially zero, and the
                // batched pass agrees with the single-sample one.
                ag.act(&[0.5, -0.3, 0.8], &mut buf, &mut out);
                assert!(out.iter().any(|v| v.abs() > 1e-4), "{form:?}");
                let b = ag.p.cfg.batch_size;
                let mut s = vec![0.0f32; 3 * b];
                for j in 0..b {
                    s[j] = 0.5;
                    s[b + j] = -0.3;
                    s[2 * b + j] = 0.8;
                }
                s[0] = 0.0;
                s[b] = 0.0;
                s[2 * b] = 0.0;
                let ws = &mut ag.ws;
                ag.head.forward_batch(
                    &ag.actor,
                    &s,
                    b,
                    &mut ws.actor_in,
                    &mut ws.tape_actor,
                    &mut ws.pi,
                );
                assert_eq!((ws.pi[0], ws.pi[b]), (0.0, 0.0), "{form:?} batched π(0)");
                for (i, o) in out.iter().enumerate() {
                    assert!((ws.pi[i * b + 1] - o).abs() < 1e-5, "{form:?}");
                }
            }
        }
    }

    /// An agent whose input has 2 observation features and 1 history
    /// feature, with the CAPS weights given.
    fn caps_agent(form: ZeroForm, temporal: f64, spatial: f64, seed: u64) -> Agent<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let base = small_params(1, 1);
        let p = AgentParams {
            cfg: Config {
                actor_zero: form,
                caps_temporal: temporal,
                caps_spatial: spatial,
                caps_sigma: 0.1,
                ..base.cfg
            },
            obs_part: 2,
            ..base
        };
        Agent::<f64>::new(p, &mut rng)
    }

    #[test]
    fn caps_actor_gradients_match_finite_differences() {
        for (form, temporal, spatial) in [
            (ZeroForm::None, 0.7, 0.0),
            (ZeroForm::None, 0.0, 1.3),
            (ZeroForm::Subtract, 0.7, 1.3),
            (ZeroForm::Odd, 0.5, 0.9),
        ] {
            let mut ag = caps_agent(form, temporal, spatial, 21);
            let mut rng = ChaCha8Rng::seed_from_u64(22);
            fill_batch(&mut ag, &mut rng, 1.0);
            if let Some(n) = ag.caps_noise_mut() {
                n.iter_mut().for_each(|v| *v = rng.gen_range(-0.2..0.2));
            }
            let (g, fd) = actor_grad_and_finite_differences(&mut ag);
            let err = compare(&g, &fd);
            assert!(
                err < 1e-4,
                "{form:?} λ_T {temporal} λ_S {spatial}: relative error {err}"
            );
            assert!(g.iter().any(|v| v.abs() > 1e-6), "{form:?}: trivially zero");
        }
    }

    #[test]
    fn caps_terms_by_hand() {
        // The same networks and minibatch with and without CAPS: the loss
        // difference is λ_T·mean‖π(s) − π(s′)‖² + λ_S·mean‖π(s) − π(s + ε)‖²,
        // with ε on the observation features only (not the history).
        for form in [ZeroForm::None, ZeroForm::Subtract, ZeroForm::Odd] {
            let (lt, ls) = (0.7, 1.3);
            let mut plain = caps_agent(form, 0.0, 0.0, 31);
            let mut caps = caps_agent(form, lt, ls, 31);
            assert_eq!(plain.actor.params, caps.actor.params);
            let mut rng = ChaCha8Rng::seed_from_u64(32);
            fill_batch(&mut plain, &mut rng, 1.0);
            caps.ws.batch.obs_act.clone_from(&plain.ws.batch.obs_act);
            caps.ws
                .batch
                .next_obs_act
                .clone_from(&plain.ws.batch.next_obs_act);
            let b = plain.p.cfg.batch_size;
            let eps: Vec<f64> = (0..2 * b).map(|_| rng.gen_range(-0.2..0.2)).collect();
            caps.caps_noise_mut().unwrap().copy_from_slice(&eps);
            let l0 = plain.actor_loss_grad();
            let l1 = caps.actor_loss_grad();
            // π of a feature-major batch of B through the plain agent's head.
            let mut pi_of = |x: &[f64]| {
                let ws = &mut plain.ws;
                plain.head.forward_batch(
                    &plain.actor,
                    x,
                    b,
                    &mut ws.actor_in,
                    &mut ws.tape_actor,
                    &mut ws.pi,
                );
                ws.pi.clone()
            };
            let s = plain_obs(&caps.ws.batch.obs_act, 3 * b);
            let s2 = plain_obs(&caps.ws.batch.next_obs_act, 3 * b);
            let mut sn = s.clone();
            for (v, e) in sn[..2 * b].iter_mut().zip(&eps) {
                *v += e;
            }
            let (p, p2, pn) = (pi_of(&s), pi_of(&s2), pi_of(&sn));
            let msq = |a: &[f64], c: &[f64]| {
                a.iter().zip(c).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / b as f64
            };
            let want = lt * msq(&p, &p2) + ls * msq(&p, &pn);
            assert!(want > 1e-6, "{form:?}: the terms are not trivially zero");
            assert!(
                ((l1 - l0) - want).abs() < 1e-12,
                "{form:?}: {} vs {want}",
                l1 - l0
            );
        }
    }

    fn plain_obs(v: &[f64], n: usize) -> Vec<f64> {
        v[..n].to_vec()
    }

    #[test]
    fn f32_update_matches_f64_reference_closely() {
        // The f32 kernel path computes the same gradients as the f64 path.
        let mut r32 = ChaCha8Rng::seed_from_u64(8);
        let mut r64 = ChaCha8Rng::seed_from_u64(8);
        let base = small_params(1, 1);
        let p = AgentParams {
            cfg: Config {
                batch_size: 37,
                backend: Backend::Hand,
                ..base.cfg
            },
            ..base
        };
        let mut a32 = Agent::<f32>::new(p.clone(), &mut r32);
        let mut a64 = Agent::<f64>::new(p, &mut r64);
        let mut r = ChaCha8Rng::seed_from_u64(9);
        fill_batch(&mut a64, &mut r, 1.0);
        let to32 =
            |d: &mut Vec<f32>, s: &Vec<f64>| d.iter_mut().zip(s).for_each(|(d, s)| *d = *s as f32);
        let to64 = |d: &mut Vec<f64>, s: &Vec<f32>| {
            d.iter_mut().zip(s).for_each(|(d, s)| *d = f64::from(*s))
        };
        to32(&mut a32.ws.batch.obs_act, &a64.ws.batch.obs_act);
        to32(&mut a32.ws.batch.next_obs_act, &a64.ws.batch.next_obs_act);
        to32(&mut a32.ws.batch.reward, &a64.ws.batch.reward);
        to64(&mut a64.ws.batch.obs_act, &a32.ws.batch.obs_act);
        to64(&mut a64.ws.batch.next_obs_act, &a32.ws.batch.next_obs_act);
        to64(&mut a64.ws.batch.reward, &a32.ws.batch.reward);
        to64(&mut a64.actor.params, &a32.actor.params);
        to64(&mut a64.actor_target.params, &a32.actor_target.params);
        to64(&mut a64.critics[0].params, &a32.critics[0].params);
        to64(
            &mut a64.critic_targets[0].params,
            &a32.critic_targets[0].params,
        );
        a32.td_targets(&mut r32);
        a64.td_targets(&mut r64);
        a32.critic_loss_grad();
        a64.critic_loss_grad();
        let g32: Vec<f64> = a32.critic_grad(0).iter().map(|v| f64::from(*v)).collect();
        assert!(compare(&g32, a64.critic_grad(0)) < 1e-4);
        a32.actor_loss_grad();
        a64.actor_loss_grad();
        let g32: Vec<f64> = a32.actor_grad().iter().map(|v| f64::from(*v)).collect();
        assert!(compare(&g32, a64.actor_grad()) < 1e-4);
    }
}
