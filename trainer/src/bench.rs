//! Throughput measurements behind `rsddpg bench train`: gradient updates on
//! a filled replay buffer (no environment), and full training steps (act,
//! environment step, store, update) through an [`Env`].

use crate::agent::{Agent, AgentParams};
use crate::config::Config;
use crate::kernel::{hand_kernel_name, Backend};
use crate::replay::ReplayBuffer;
use crate::task::{network_input, push_command, step_reward};
use crate::TrainError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rsddpg_harness::Env;
use serde::Serialize;
use std::time::Instant;

/// Gradient-update throughput.
#[derive(Debug, Clone, Serialize)]
pub struct UpdateBench {
    /// Preset name.
    pub preset: String,
    /// Kernel backend.
    pub backend: String,
    /// What the backend ran (e.g. "avx512f 6x64").
    pub kernel: String,
    /// Minibatch size.
    pub batch_size: usize,
    /// Updates timed.
    pub updates: usize,
    /// Updates per second (wall clock).
    pub updates_per_s: f64,
    /// Updates per second of this thread's CPU time (Linux; robust against
    /// other processes competing for the cores), when available.
    pub updates_per_cpu_s: Option<f64>,
    /// Counted floating-point operations per update.
    pub flops_per_update: f64,
    /// Achieved GFLOP/s.
    pub gflops: f64,
}

/// Times `updates` gradient updates of the config's agent on a replay
/// buffer of `fill` random transitions (after a short warm-up).
pub fn bench_updates(
    cfg: &Config,
    obs_dim: usize,
    act_dim: usize,
    updates: usize,
    fill: usize,
) -> UpdateBench {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut agent = Agent::<f32>::new(AgentParams::from_config(cfg, obs_dim, act_dim), &mut rng);
    let fill = fill.max(cfg.batch_size).min(cfg.buffer_size);
    let input = cfg.input_dim(obs_dim, act_dim);
    let mut rb = ReplayBuffer::new(fill, input, act_dim);
    let mut o = vec![0.0f32; input];
    let mut o2 = vec![0.0f32; input];
    let mut a = vec![0.0f32; act_dim];
    for _ in 0..fill {
        o.iter_mut()
            .for_each(|v| *v = rng.sample::<f32, _>(StandardNormal));
        o2.iter_mut()
            .for_each(|v| *v = rng.sample::<f32, _>(StandardNormal));
        a.iter_mut().for_each(|v| *v = rng.gen_range(-1.0..1.0));
        rb.push(&o, &a, rng.gen_range(0.0..2.0), &o2, false);
    }
    let warm = (updates / 10).clamp(1, 100);
    for _ in 0..warm {
        agent.update(&rb, &mut rng);
    }
    let c0 = thread_cpu_ns();
    let t0 = Instant::now();
    for _ in 0..updates {
        agent.update(&rb, &mut rng);
    }
    let secs = t0.elapsed().as_secs_f64().max(1e-9);
    let cpu = c0
        .zip(thread_cpu_ns())
        .map(|(a, b)| (b.saturating_sub(a)) as f64 * 1e-9);
    let ups = updates as f64 / secs;
    let flops = agent.flops_per_update();
    UpdateBench {
        preset: cfg.preset.name().to_owned(),
        backend: cfg.backend.name().to_owned(),
        kernel: match cfg.backend {
            Backend::Hand => hand_kernel_name().to_owned(),
            b => b.name().to_owned(),
        },
        batch_size: cfg.batch_size,
        updates,
        updates_per_s: ups,
        updates_per_cpu_s: cpu.filter(|c| *c > 0.0).map(|c| updates as f64 / c),
        flops_per_update: flops,
        gflops: flops * ups / 1e9,
    }
}

/// Full-training-step throughput.
#[derive(Debug, Clone, Serialize)]
pub struct StepBench {
    /// Steps timed.
    pub steps: usize,
    /// Training steps (act, env step, store, update) per second.
    pub env_steps_per_s: f64,
    /// Bare environment steps per second (zero action, no learning).
    pub raw_env_steps_per_s: f64,
}

/// Times `steps` full training steps (act with noise through the
/// single-sample forward, environment step, reward, store, one update) on
/// `env`, after a warm-up that fills the buffer past the batch size.
pub fn bench_env_steps<E: Env>(
    cfg: &Config,
    env: &mut E,
    steps: usize,
) -> Result<StepBench, TrainError> {
    let (od, ad) = (env.obs_dim(), env.act_dim());
    cfg.check_env(od, ad)?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut agent = Agent::<f32>::new(AgentParams::from_config(cfg, od, ad), &mut rng);
    let input = cfg.input_dim(od, ad);
    let mut rb = ReplayBuffer::new(cfg.buffer_size.min(steps + 10 * cfg.batch_size), input, ad);
    let mut obs = vec![0.0f64; od];
    let mut obs2 = vec![0.0f64; od];
    let mut state = vec![0.0f64; env.state_dim()];
    let mut x = vec![0.0f32; input];
    let mut x2 = vec![0.0f32; input];
    let mut hist = vec![0.0f64; cfg.action_history * ad];
    let mut a = vec![0.0f32; ad];
    let (mut u, mut u_prev) = (vec![0.0f64; ad], vec![0.0f64; ad]);
    let mut bufs = agent.act_buffers();
    let x0 = vec![0.0f64; od];
    let env_err = |e: E::Error| TrainError::Env(Box::new(e));
    env.reset(&x0, &[], &mut obs).map_err(env_err)?;
    let warm = 2 * cfg.batch_size;
    let mut t_in_ep = 0;
    let mut t0 = Instant::now();
    for k in 0..warm + steps {
        if k == warm {
            t0 = Instant::now();
        }
        if t_in_ep == cfg.episode_steps {
            env.reset(&x0, &[], &mut obs).map_err(env_err)?;
            hist.fill(0.0);
            u_prev.fill(0.0);
            t_in_ep = 0;
        }
        network_input(&obs, &cfg.obs_scale, &hist, &mut x);
        agent.act(&x, &mut bufs, &mut a);
        for (ai, ui) in a.iter_mut().zip(&mut u) {
            let e: f64 = rng.sample(StandardNormal);
            *ai = (f64::from(*ai) + cfg.exploration_noise * e).clamp(-1.0, 1.0) as f32;
            *ui = f64::from(*ai);
        }
        env.step(&u, &mut obs2).map_err(env_err)?;
        env.state(&mut state).map_err(env_err)?;
        let r = step_reward(cfg, &state, env.error_dim(), &u, &u_prev);
        push_command(&mut hist, &u);
        u_prev.copy_from_slice(&u);
        network_input(&obs2, &cfg.obs_scale, &hist, &mut x2);
        rb.push(&x, &a, r as f32, &x2, false);
        if rb.len() >= cfg.batch_size {
            agent.update(&rb, &mut rng);
        }
        std::mem::swap(&mut obs, &mut obs2);
        t_in_ep += 1;
    }
    let secs = t0.elapsed().as_secs_f64().max(1e-9);
    // Bare environment speed.
    let raw_n = steps.max(1000);
    env.reset(&x0, &[], &mut obs).map_err(env_err)?;
    u.fill(0.0);
    let t1 = Instant::now();
    let mut t_in_ep = 0;
    for _ in 0..raw_n {
        if t_in_ep == cfg.episode_steps {
            env.reset(&x0, &[], &mut obs).map_err(env_err)?;
            t_in_ep = 0;
        }
        env.step(&u, &mut obs).map_err(env_err)?;
        t_in_ep += 1;
    }
    let raw = raw_n as f64 / t1.elapsed().as_secs_f64().max(1e-9);
    Ok(StepBench {
        steps,
        env_steps_per_s: steps as f64 / secs,
        raw_env_steps_per_s: raw,
    })
}

/// CPU time of the calling thread, ns (Linux `/proc/thread-self/schedstat`).
pub fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}
