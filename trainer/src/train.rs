//! The training loop: episodes through an [`Env`], evaluation and
//! best-policy selection, the run directory, checkpoints and resume.
//!
//! # The loop ([`train`], [`resume`])
//! For each episode k = 0, 1, …, `episodes` − 1:
//! 1. **Start.** λ = [`Config::lambda`]`(k)`; x₀ = λ·c ⊙ U(−1, 1)ⁿ from the
//!    environment RNG; the plant variant's parameters ([`crate::plant`]:
//!    `fmu_set`, and episode k's `randomize` draws); `env.reset(x₀, params)`;
//!    the action history and the previous command are zeros.
//! 2. **Act.** The input is x = [obs / c, u_{t−1}, …, u_{t−k}]
//!    ([`network_input`], k = `action_history`). For `episode_steps` steps:
//!    during the first `warmup_steps` steps of the run a ~ U(−1, 1)ᵐ,
//!    afterwards a = clip(π(x) + N(0, σ²), −1, 1) with π through the
//!    controller crate's single-sample forward and σ = [`Config::noise`]`(k)`.
//!    The command is u = a, or with `base_law` clip(base(obs) + a) (a
//!    residual policy; a is what is stored).
//! 3. **Step and store.** `env.step(u)`; r = reward of the TRUE state s′
//!    ([`Env::state`], not the observation) minus the command penalties
//!    (`w_du`, `w_u`; [`step_reward`]); u becomes the newest history entry;
//!    store (x, a, r, x′, done): done only when the environment ends the
//!    episode in a true terminal state ([`Env::terminated`], a task's
//!    termination bounds), after which the episode stops; otherwise it
//!    ends at its time limit (or, with `truncate_settled`, once it has held
//!    the settling band that long), a truncation, so the target bootstraps
//!    there.
//!    With `n_step` > 1 the steps go through [`NStep`], which stores n-step
//!    transitions and, at the episode's end, the shorter tail ones (with
//!    factor 0 after a terminal state).
//! 4. **Learn.** From the `warmup_steps`-th step on, one [`Agent::update`]
//!    per environment step (critic every step, actor and targets every
//!    `policy_delay`-th). A non-finite loss stops the run with
//!    [`TrainError::Diverged`]; the last checkpoint stays as it was.
//! 5. **Evaluate.** Every `eval_every` episodes (and after the last): the
//!    deterministic actor from the fixed evaluation states
//!    ([`crate::evaluate`]) on the evaluation's plant (`eval_fmu_set`,
//!    `eval_seed_params`; with `eval_both` also on the nominal plant, and
//!    the worse of the two counts); a better evaluation than any before under the
//!    config's `select_on` rule ([`crate::evaluate::is_better`]: success,
//!    then median settling time, then return; or the return alone) makes
//!    it the selected policy (`policy.json`).
//! 6. **Record.** Append the episode's row to `curve.csv`; at every
//!    evaluation, write a checkpoint. On a stop request (Ctrl-C), write a
//!    checkpoint at the end of the episode and return.
//!
//! At the end: `final_policy.json` (the last actor) and `summary.json`.
//!
//! Invariant: nothing here reads the clock or depends on timing: the same
//! config and seed give byte-identical `curve.csv` and policies, and a run
//! resumed from a checkpoint continues exactly as if never interrupted.

use crate::agent::{Agent, AgentParams};
use crate::checkpoint::{atomic_write, Checkpoint};
use crate::config::{Config, SelectOn};
use crate::evaluate::{eval_states, evaluate, selection_reason, EvalPlant, EvalResult};
use crate::plant::PlantVariant;
use crate::replay::{NStep, ReplayBuffer};
use crate::task::{angle_error, clip_unit, network_input, push_command, step_reward};
use crate::TrainError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rsddpg_controller::policy::{PolicyFile, FORMAT};
use rsddpg_harness::Env;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// File names inside a run directory.
pub mod files {
    /// The full resolved config.
    pub const CONFIG: &str = "config.json";
    /// The learning curve.
    pub const CURVE: &str = "curve.csv";
    /// The selected (best-evaluation) policy.
    pub const POLICY: &str = "policy.json";
    /// The last policy.
    pub const FINAL_POLICY: &str = "final_policy.json";
    /// The checkpoint.
    pub const CHECKPOINT: &str = "checkpoint.bin";
    /// The run summary, written when the run completes.
    pub const SUMMARY: &str = "summary.json";
}

/// The header of `curve.csv` (a run with `randomize` adds one column
/// `param:NAME` per randomised parameter: the value its episode drew).
pub const CURVE_HEADER: &str =
    "episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time";

/// The columns `eval_both` adds after [`CURVE_HEADER`]: the two
/// evaluations the selection's worse one came from.
pub const CURVE_BOTH_HEADER: &str =
    "eval_ideal_return,eval_ideal_success,eval_ideal_settling_time,\
eval_real_return,eval_real_success,eval_real_settling_time";

/// The column `truncate_settled` adds after those: the environment steps
/// taken so far (its episodes differ in length).
pub const CURVE_STEPS_HEADER: &str = "total_steps";

/// The header line of a run's `curve.csv`.
fn curve_header(cfg: &Config, variant: &PlantVariant) -> String {
    let mut h = CURVE_HEADER.to_owned();
    if cfg.eval_both {
        h.push(',');
        h.push_str(CURVE_BOTH_HEADER);
    }
    if cfg.truncate_settled.is_some() {
        h.push(',');
        h.push_str(CURVE_STEPS_HEADER);
    }
    for n in variant.random_names() {
        h.push_str(",param:");
        h.push_str(n);
    }
    h.push('\n');
    h
}

/// Hooks into a running training.
#[derive(Default)]
pub struct TrainOptions<'a> {
    /// When set (e.g. by a Ctrl-C handler), the run stops after the current
    /// episode, writing a checkpoint first.
    pub stop: Option<&'a AtomicBool>,
    /// Called after every episode.
    pub progress: Option<&'a mut dyn FnMut(&Progress<'_>)>,
}

impl std::fmt::Debug for TrainOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainOptions")
            .field("stop", &self.stop)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// What a progress hook sees after an episode.
#[derive(Debug, Clone)]
pub struct Progress<'a> {
    /// Episodes completed (1-based number of the episode just finished).
    pub episode: usize,
    /// Episodes in the run.
    pub episodes: usize,
    /// The episode's return (with exploration).
    pub train_return: f64,
    /// The episode's curriculum factor.
    pub lambda: f64,
    /// Mean critic loss over the episode's updates.
    pub critic_loss: Option<f64>,
    /// Mean actor loss over the episode's actor updates.
    pub actor_loss: Option<f64>,
    /// Environment steps so far.
    pub total_steps: u64,
    /// Critic updates so far.
    pub critic_updates: u64,
    /// The evaluation of this episode, if it had one.
    pub eval: Option<&'a EvalResult>,
    /// The latest evaluation so far.
    pub last_eval: Option<&'a EvalResult>,
    /// The best evaluation so far and its episode.
    pub best: Option<(usize, &'a EvalResult)>,
}

/// The outcome of a run (also written as `summary.json` when complete).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run directory (not written into summary.json, so that a run
    /// folder's bytes do not depend on where it was trained).
    #[serde(skip)]
    pub out_dir: PathBuf,
    /// Preset name.
    pub preset: String,
    /// Seed.
    pub seed: u64,
    /// Episodes completed.
    pub episodes: usize,
    /// Environment steps.
    pub total_steps: u64,
    /// Critic updates.
    pub critic_updates: u64,
    /// Actor updates.
    pub actor_updates: u64,
    /// Episode of the selected policy.
    pub best_episode: Option<usize>,
    /// Evaluation of the selected policy.
    pub best_eval: Option<EvalResult>,
    /// The selection rule (absent in summaries written before it existed).
    #[serde(default)]
    pub select_on: Option<SelectOn>,
    /// Why the selected evaluation was chosen.
    #[serde(default)]
    pub selection: Option<String>,
    /// The last evaluation.
    pub final_eval: Option<EvalResult>,
    /// True when the run stopped early on request (resume to continue).
    pub stopped: bool,
    /// `confirm`: each candidate's episode and its evaluation on the
    /// confirmation states, in the order of their training evaluations
    /// (best first); the selected one is `best_episode`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmation: Option<Vec<ConfirmedCandidate>>,
}

/// One candidate of the end-of-run confirmation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ConfirmedCandidate {
    /// The episode of its training evaluation (0: before training).
    pub episode: usize,
    /// Its evaluation on the confirmation states: the mean return, success
    /// and median settling time ([`EvalResult::aggregates`]).
    pub eval: EvalResult,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Best {
    episode: usize,
    eval: EvalResult,
}

/// Everything that evolves during a run (what a checkpoint holds).
struct State {
    cfg: Config,
    agent: Agent<f32>,
    replay: ReplayBuffer,
    rng_env: ChaCha8Rng,
    rng_upd: ChaCha8Rng,
    episode: usize,
    total_steps: u64,
    best: Option<Best>,
    best_params: Vec<f32>,
    /// `confirm`: the best `top` evaluations so far, best first, and their
    /// actors.
    top: Vec<Best>,
    top_params: Vec<Vec<f32>>,
    /// `confirm`: the candidates' evaluations on the confirmation states.
    confirmation: Option<Vec<Best>>,
    last_eval: Option<EvalResult>,
    curve: String,
}

impl State {
    /// A fresh run: networks from stream 0 of the seed, the environment
    /// (initial states, exploration) from stream 1, the updates (minibatch
    /// indices, target smoothing) from stream 2; `privileged` extra critic
    /// inputs ([`privileged_dim`]) widen the replay's observation.
    fn new(cfg: Config, od: usize, ad: usize, privileged: usize, variant: &PlantVariant) -> Self {
        let input = cfg.input_dim(od, ad) + privileged;
        let mut rng_init = ChaCha8Rng::seed_from_u64(cfg.seed);
        let params = AgentParams::from_config(&cfg, od, ad).with_privileged(privileged);
        let agent = Agent::new(params, &mut rng_init);
        let mut rng_env = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng_env.set_stream(1);
        let mut rng_upd = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng_upd.set_stream(2);
        let cap = cfg
            .buffer_size
            .min(cfg.episodes.saturating_mul(cfg.episode_steps))
            .max(1);
        State {
            replay: ReplayBuffer::new(cap, input, ad),
            agent,
            rng_env,
            rng_upd,
            episode: 0,
            total_steps: 0,
            best: None,
            best_params: Vec::new(),
            top: Vec::new(),
            top_params: Vec::new(),
            confirmation: None,
            last_eval: None,
            curve: curve_header(&cfg, variant),
            cfg,
        }
    }

    fn to_checkpoint(&self) -> Checkpoint {
        let a = &self.agent;
        let (pos, rb) = self.replay.parts();
        let header = CheckpointHeader {
            format: CHECKPOINT_FORMAT.to_owned(),
            config: self.cfg.clone(),
            obs_dim: a.p.obs_dim,
            act_dim: a.p.act_dim,
            episode: self.episode,
            total_steps: self.total_steps,
            critic_updates: a.critic_updates,
            actor_updates: a.actor_updates,
            actor_opt_t: a.actor_opt.t,
            critic_opt_t: a.critic_opts.iter().map(|o| o.t).collect(),
            rng_env: RngState::of(&self.rng_env),
            rng_upd: RngState::of(&self.rng_upd),
            best: self.best.clone(),
            top: self.top.clone(),
            last_eval: self.last_eval.clone(),
            curve: self.curve.clone(),
            replay: ReplayHeader {
                capacity: self.replay.capacity(),
                pos,
            },
        };
        let header = serde_json::to_value(&header).expect("a checkpoint header serialises");
        let mut arrays: Vec<(String, Vec<f32>)> = vec![
            ("actor".into(), a.actor.params.clone()),
            ("actor_target".into(), a.actor_target.params.clone()),
            ("actor_m".into(), a.actor_opt.m.clone()),
            ("actor_v".into(), a.actor_opt.v.clone()),
        ];
        for i in 0..a.critics.len() {
            arrays.push((format!("critic{i}"), a.critics[i].params.clone()));
            arrays.push((
                format!("critic{i}_target"),
                a.critic_targets[i].params.clone(),
            ));
            arrays.push((format!("critic{i}_m"), a.critic_opts[i].m.clone()));
            arrays.push((format!("critic{i}_v"), a.critic_opts[i].v.clone()));
        }
        arrays.push(("best_actor".into(), self.best_params.clone()));
        for (i, p) in self.top_params.iter().enumerate() {
            arrays.push((format!("top_actor{i}"), p.clone()));
        }
        for (name, data) in [
            "replay_obs",
            "replay_act",
            "replay_rew",
            "replay_next_obs",
            "replay_boot",
        ]
        .into_iter()
        .zip(rb)
        {
            arrays.push((name.into(), data.to_vec()));
        }
        Checkpoint { header, arrays }
    }

    fn from_checkpoint(
        mut ck: Checkpoint,
        od: usize,
        ad: usize,
        env: &impl Env,
    ) -> Result<(Self, PlantVariant), TrainError> {
        let bad = |m: &str| TrainError::Checkpoint(m.to_owned());
        let h: CheckpointHeader =
            serde_json::from_value(ck.header.clone()).map_err(|e| bad(&format!("header: {e}")))?;
        let cfg = h.config.clone();
        cfg.validate()?;
        cfg.check_env(od, ad)?;
        let variant = PlantVariant::resolve(&cfg, env)?;
        if (h.obs_dim, h.act_dim) != (cfg.input_dim(od, ad), ad) {
            return Err(bad(
                "the checkpoint's dimensions differ from the environment's",
            ));
        }
        let privileged = privileged_dim(&cfg, env, &variant);
        let mut st = State::new(cfg, od, ad, privileged, &variant);
        let take = |ck: &mut Checkpoint, name: &str, len: usize| -> Result<Vec<f32>, TrainError> {
            let v = ck.take(name)?;
            if v.len() != len {
                return Err(bad(&format!(
                    "array {name} has {} values, expected {len}",
                    v.len()
                )));
            }
            Ok(v)
        };
        {
            let a = &mut st.agent;
            let (na, nc) = (a.actor.len(), a.critics[0].len());
            a.actor.params = take(&mut ck, "actor", na)?;
            a.actor_target.params = take(&mut ck, "actor_target", na)?;
            a.actor_opt.m = take(&mut ck, "actor_m", na)?;
            a.actor_opt.v = take(&mut ck, "actor_v", na)?;
            a.actor_opt.t = h.actor_opt_t;
            let ts = &h.critic_opt_t;
            if ts.len() != a.critics.len() {
                return Err(bad("critic count differs"));
            }
            for (i, &t) in ts.iter().enumerate() {
                a.critics[i].params = take(&mut ck, &format!("critic{i}"), nc)?;
                a.critic_targets[i].params = take(&mut ck, &format!("critic{i}_target"), nc)?;
                a.critic_opts[i].m = take(&mut ck, &format!("critic{i}_m"), nc)?;
                a.critic_opts[i].v = take(&mut ck, &format!("critic{i}_v"), nc)?;
                a.critic_opts[i].t = t;
            }
            a.critic_updates = h.critic_updates;
            a.actor_updates = h.actor_updates;
        }
        st.best = h.best;
        st.best_params = ck.take("best_actor")?;
        if st.best.is_some() && st.best_params.len() != st.agent.actor.len() {
            return Err(bad("best_actor has the wrong size"));
        }
        st.top = h.top;
        st.top_params = (0..st.top.len())
            .map(|i| take(&mut ck, &format!("top_actor{i}"), st.agent.actor.len()))
            .collect::<Result<_, _>>()?;
        st.last_eval = h.last_eval;
        st.curve = h.curve;
        st.episode = h.episode;
        st.total_steps = h.total_steps;
        st.rng_env = h.rng_env.rng().ok_or_else(|| bad("rng_env"))?;
        st.rng_upd = h.rng_upd.rng().ok_or_else(|| bad("rng_upd"))?;
        let (cap, pos) = (h.replay.capacity, h.replay.pos);
        let parts = [
            ck.take("replay_obs")?,
            ck.take("replay_act")?,
            ck.take("replay_rew")?,
            ck.take("replay_next_obs")?,
            replay_boot(&mut ck, &h.format)?,
        ];
        st.replay = ReplayBuffer::from_parts(cap, st.agent.p.critic_obs_dim(), ad, pos, parts)
            .ok_or_else(|| bad("inconsistent replay buffer"))?;
        Ok((st, variant))
    }

    fn summary(&self, out: &Path, stopped: bool) -> RunSummary {
        RunSummary {
            out_dir: out.to_owned(),
            preset: self.cfg.preset.name().to_owned(),
            seed: self.cfg.seed,
            episodes: self.episode,
            total_steps: self.total_steps,
            critic_updates: self.agent.critic_updates,
            actor_updates: self.agent.actor_updates,
            best_episode: self.best.as_ref().map(|b| b.episode),
            best_eval: self.best.as_ref().map(|b| b.eval.clone()),
            select_on: Some(self.cfg.select_on),
            selection: self.best.as_ref().map(|b| {
                let evaluations = self.episode / self.cfg.eval_every.max(1)
                    + usize::from(!self.episode.is_multiple_of(self.cfg.eval_every.max(1)))
                    + usize::from(self.cfg.eval_at_start);
                let reason = selection_reason(self.cfg.select_on, b.episode, &b.eval, evaluations);
                match (&self.confirmation, self.cfg.confirm) {
                    (Some(c), Some(conf)) => {
                        let won = c.iter().find(|x| x.episode == b.episode).map(|x| &x.eval);
                        let episodes: Vec<String> =
                            c.iter().map(|x| x.episode.to_string()).collect();
                        format!(
                            "confirmed on {} fresh evaluation states among the best {} training \
                             evaluations (episodes {}): episode {}{}; in training, {reason}",
                            conf.states,
                            c.len(),
                            episodes.join(", "),
                            b.episode,
                            won.map(|e| format!(
                                " ({:.1} % success, median settling {:.2} s)",
                                100.0 * e.success,
                                e.median_settling_time
                            ))
                            .unwrap_or_default(),
                        )
                    }
                    _ => reason,
                }
            }),
            final_eval: self.last_eval.clone(),
            stopped,
            confirmation: self.confirmation.as_ref().map(|c| {
                c.iter()
                    .map(|b| ConfirmedCandidate {
                        episode: b.episode,
                        eval: b.eval.aggregates(),
                    })
                    .collect()
            }),
        }
    }
}

/// The checkpoint header's format tag. `/2` stores the replay's bootstrap
/// factors (`replay_boot`); `/1` stored terminal flags (`replay_done`).
const CHECKPOINT_FORMAT: &str = "rsddpg-checkpoint/2";

/// The replay's bootstrap factors from a `/2` checkpoint, or converted from
/// a `/1` checkpoint's terminal flags (boot = 1 − done).
fn replay_boot(ck: &mut Checkpoint, format: &str) -> Result<Vec<f32>, TrainError> {
    if format == "rsddpg-checkpoint/1" {
        Ok(ck
            .take("replay_done")?
            .into_iter()
            .map(|d| 1.0 - d)
            .collect())
    } else {
        ck.take("replay_boot")
    }
}

/// The JSON header of a checkpoint: everything but the arrays.
#[derive(Debug, Serialize, Deserialize)]
struct CheckpointHeader {
    /// [`CHECKPOINT_FORMAT`] (or `/1`).
    format: String,
    config: Config,
    obs_dim: usize,
    act_dim: usize,
    episode: usize,
    total_steps: u64,
    critic_updates: u64,
    actor_updates: u64,
    actor_opt_t: u64,
    critic_opt_t: Vec<u64>,
    rng_env: RngState,
    rng_upd: RngState,
    best: Option<Best>,
    /// `confirm`'s candidates (their actors are the `top_actor{i}` arrays).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    top: Vec<Best>,
    last_eval: Option<EvalResult>,
    curve: String,
    replay: ReplayHeader,
}

#[derive(Debug, Serialize, Deserialize)]
struct ReplayHeader {
    capacity: usize,
    pos: usize,
}

/// A ChaCha8 generator's position (the word position as a decimal string:
/// it is a u128).
#[derive(Debug, Serialize, Deserialize)]
struct RngState {
    seed: Vec<u8>,
    stream: u64,
    word_pos: String,
}

impl RngState {
    fn of(r: &ChaCha8Rng) -> Self {
        RngState {
            seed: r.get_seed().to_vec(),
            stream: r.get_stream(),
            word_pos: r.get_word_pos().to_string(),
        }
    }

    fn rng(&self) -> Option<ChaCha8Rng> {
        let seed: [u8; 32] = self.seed.clone().try_into().ok()?;
        let mut r = ChaCha8Rng::from_seed(seed);
        r.set_stream(self.stream);
        r.set_word_pos(self.word_pos.parse().ok()?);
        Some(r)
    }
}

/// The policy file of an actor under its head, with provenance in `meta`.
pub fn policy_file(
    cfg: &Config,
    actor: &crate::nn::Mlp<f32>,
    head: &crate::actor::ActorHead,
    episode: usize,
    eval: Option<&EvalResult>,
) -> PolicyFile {
    PolicyFile {
        format: FORMAT.to_owned(),
        obs_scale: cfg.obs_scale.clone(),
        layers: actor.to_layers(),
        actor_zero: head.policy_zero(),
        base: cfg.base_law.clone(),
        // The bound is the residual's: a pure policy has none.
        residual_bound: if cfg.base_law.is_some() {
            cfg.residual_bound
        } else {
            1.0
        },
        residual_gate: cfg.residual_gate.clone().filter(|_| cfg.base_law.is_some()),
        history: cfg.action_history,
        io: cfg.io.clone(),
        meta: serde_json::json!({
            "preset": cfg.preset,
            "seed": cfg.seed,
            "episode": episode,
            "eval_return": eval.map(|e| e.mean_return),
            "eval_success": eval.map(|e| e.success),
            "eval_settling_time": eval.map(|e| e.median_settling_time),
            "config": cfg,
        }),
    }
}

fn write_json(path: &Path, v: &impl Serialize) -> Result<(), TrainError> {
    let mut text =
        serde_json::to_vec_pretty(v).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    text.push(b'\n');
    atomic_write(path, &text)
}

/// A policy file on one line (serde_json writes the shortest float that
/// round-trips, so the weights are exact): a third of the pretty size.
fn write_policy(path: &Path, pf: &PolicyFile) -> Result<(), TrainError> {
    let mut text = serde_json::to_vec(pf).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    text.push(b'\n');
    atomic_write(path, &text)
}

/// The privileged critic's extra inputs (`Config::privileged_critic`): the
/// true state and the episode's randomised Real parameters; 0 when off.
fn privileged_dim(cfg: &Config, env: &impl Env, variant: &PlantVariant) -> usize {
    if cfg.privileged_critic {
        env.state_dim() + variant.privileged_dim()
    } else {
        0
    }
}

/// The scale of each true-state value for the privileged critic: a tracked
/// error (the first `n_err`) over the scale of the observation that tracks
/// it (its io input's), every other value 1.
fn privileged_scales(cfg: &Config, state_dim: usize, n_err: usize) -> Vec<f64> {
    (0..state_dim)
        .map(|i| {
            let tracking = cfg.io.as_ref().and_then(|io| {
                (i < n_err)
                    .then(|| io.inputs.iter().position(|inp| inp.setpoint == Some(i)))
                    .flatten()
            });
            tracking
                .and_then(|k| cfg.obs_scale.get(k).copied())
                .unwrap_or(1.0)
        })
        .collect()
}

/// The privileged critic's values: the true state over `scale`, then the
/// episode's draws on [−1, 1] ([`PlantVariant::privileged`]).
fn privileged_input(
    scale: &[f64],
    state: &[f64],
    variant: &PlantVariant,
    drawn: &[f64],
    out: &mut [f32],
) {
    let (head, tail) = out.split_at_mut(state.len());
    for ((o, &v), &c) in head.iter_mut().zip(state).zip(scale) {
        *o = (v / c) as f32;
    }
    variant.privileged(drawn, tail);
}

/// Starts a new run in `out_dir` (created if needed; refused if it already
/// holds a checkpoint — resume that instead) and trains to the end or to a
/// stop request. See the module documentation for the steps.
pub fn train<E: Env>(
    cfg: &Config,
    env: &mut E,
    out_dir: &Path,
    opts: TrainOptions<'_>,
) -> Result<RunSummary, TrainError> {
    cfg.validate()?;
    let (od, ad) = (env.obs_dim(), env.act_dim());
    cfg.check_env(od, ad)?;
    let variant = PlantVariant::resolve(cfg, env)?;
    variant.probe(env, &cfg.probe_x0())?;
    std::fs::create_dir_all(out_dir).map_err(|e| TrainError::Io {
        path: out_dir.to_owned(),
        cause: e,
    })?;
    if out_dir.join(files::CHECKPOINT).exists() {
        return Err(TrainError::Config(format!(
            "{} already holds a run (resume it, or choose another output folder)",
            out_dir.display()
        )));
    }
    write_json(&out_dir.join(files::CONFIG), cfg)?;
    let privileged = privileged_dim(cfg, env, &variant);
    let st = State::new(cfg.clone(), od, ad, privileged, &variant);
    atomic_write(&out_dir.join(files::CURVE), st.curve.as_bytes())?;
    run(st, &variant, env, out_dir, opts)
}

/// Continues the run in `out_dir` from its checkpoint (`curve.csv` is cut
/// back to the checkpoint's episode first), exactly as if it had never
/// stopped.
pub fn resume<E: Env>(
    out_dir: &Path,
    env: &mut E,
    opts: TrainOptions<'_>,
) -> Result<RunSummary, TrainError> {
    let ck = Checkpoint::read(&out_dir.join(files::CHECKPOINT))?;
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let (st, variant) = State::from_checkpoint(ck, od, ad, env)?;
    atomic_write(&out_dir.join(files::CURVE), st.curve.as_bytes())?;
    run(st, &variant, env, out_dir, opts)
}

/// The config of the run in `out_dir` (from its checkpoint, else its
/// config.json).
pub fn run_config(out_dir: &Path) -> Result<Config, TrainError> {
    let ck = out_dir.join(files::CHECKPOINT);
    if ck.exists() {
        let c = Checkpoint::read(&ck)?;
        let h: CheckpointHeader = serde_json::from_value(c.header)
            .map_err(|e| TrainError::Checkpoint(format!("{}: header: {e}", ck.display())))?;
        return Ok(h.config);
    }
    let p = out_dir.join(files::CONFIG);
    let text = std::fs::read_to_string(&p).map_err(|e| TrainError::Io {
        path: p.clone(),
        cause: e,
    })?;
    serde_json::from_str(&text).map_err(|e| TrainError::Config(format!("{}: {e}", p.display())))
}

/// The evaluation of step 5 on the actor as it is now: the evaluation
/// that counts (with `eval_both` the worse of the two, which are returned
/// too) and, when it is better than the best so far, the selected policy.
fn evaluate_and_select<E: Env>(
    st: &mut State,
    env: &mut E,
    states: &[Vec<f64>],
    plant: EvalPlant<'_>,
    out: &Path,
) -> Result<(EvalResult, Option<(EvalResult, EvalResult)>), TrainError> {
    let cfg = &st.cfg;
    let (actor, head) = (&st.agent.actor, &st.agent.head);
    let real = evaluate(cfg, actor, head, env, states, plant)?;
    let mut both = None;
    let ev = if cfg.eval_both {
        let ideal = evaluate(cfg, actor, head, env, states, EvalPlant::default())?;
        both = Some((ideal.clone(), real.clone()));
        cfg.worse(ideal, real)
    } else {
        real
    };
    if cfg.is_better(&ev, st.best.as_ref().map(|b| &b.eval)) {
        st.best = Some(Best {
            episode: st.episode,
            eval: ev.clone(),
        });
        st.best_params.clone_from(&st.agent.actor.params);
        let pf = policy_file(cfg, actor, head, st.episode, Some(&ev));
        write_policy(&out.join(files::POLICY), &pf)?;
    }
    if let Some(c) = cfg.confirm {
        // Ranked best first; a tie goes to the earlier evaluation. With
        // eval_at_start the untrained actor (the base law of a residual)
        // stays a candidate whatever its rank: a correction must beat it
        // on the fresh states too.
        let pinned = |b: &Best| cfg.eval_at_start && b.episode == 0;
        let at = st
            .top
            .iter()
            .position(|b| cfg.is_better(&ev, Some(&b.eval)))
            .unwrap_or(st.top.len());
        let new = Best {
            episode: st.episode,
            eval: ev.clone(),
        };
        if ev.mean_return.is_finite() && (at < c.top || pinned(&new)) {
            st.top.insert(at, new);
            st.top_params.insert(at, st.agent.actor.params.clone());
            // The K best, and the pinned one below them.
            let keep: Vec<bool> = st
                .top
                .iter()
                .enumerate()
                .map(|(i, b)| i < c.top || pinned(b))
                .collect();
            let mut k = keep.iter();
            st.top.retain(|_| *k.next().unwrap_or(&false));
            let mut k = keep.iter();
            st.top_params.retain(|_| *k.next().unwrap_or(&false));
        }
    }
    st.last_eval = Some(ev.clone());
    Ok((ev, both))
}

/// `confirm`: evaluates the best training evaluations' actors on fresh
/// states and makes the best of them there the selected policy
/// (`policy.json`). The agent's own actor is left as it was.
fn confirm_selection<E: Env>(
    st: &mut State,
    variant: &PlantVariant,
    env: &mut E,
    plant: EvalPlant<'_>,
    out: &Path,
) -> Result<(), TrainError> {
    let Some(c) = st.cfg.confirm else {
        return Ok(());
    };
    if st.top.is_empty() {
        return Ok(());
    }
    let cfg = st.cfg.clone();
    let mut ccfg = cfg.clone();
    ccfg.eval_seed = cfg.eval_seed.wrapping_add(1);
    ccfg.eval_states = c.states;
    let states = eval_states(&ccfg);
    let plants = eval_plants(&ccfg, variant, states.len());
    let plant = EvalPlant {
        state_params: &plants,
        ..plant
    };
    let own = std::mem::take(&mut st.agent.actor.params);
    let mut confirmed = Vec::with_capacity(st.top.len());
    let mut winner: Option<usize> = None;
    for (i, params) in st.top_params.iter().enumerate() {
        st.agent.actor.params.clone_from(params);
        let (actor, head) = (&st.agent.actor, &st.agent.head);
        let real = evaluate(&cfg, actor, head, env, &states, plant);
        let ev = match real {
            Ok(real) if cfg.eval_both => {
                evaluate(&cfg, actor, head, env, &states, EvalPlant::default())
                    .map(|ideal| cfg.worse(ideal, real))
            }
            other => other,
        };
        let ev = match ev {
            Ok(ev) => ev,
            Err(e) => {
                st.agent.actor.params = own;
                return Err(e);
            }
        };
        let better = winner.is_none_or(|w: usize| cfg.is_better(&ev, Some(&confirmed[w])));
        if better {
            winner = Some(i);
        }
        confirmed.push(ev);
    }
    st.agent.actor.params = own;
    let w = winner.unwrap_or(0);
    st.best = Some(st.top[w].clone());
    st.best_params.clone_from(&st.top_params[w]);
    st.confirmation = Some(
        st.top
            .iter()
            .zip(confirmed)
            .map(|(b, eval)| Best {
                episode: b.episode,
                eval,
            })
            .collect(),
    );
    let mut actor = st.agent.actor.clone();
    actor.params.clone_from(&st.best_params);
    let b = &st.top[w];
    let pf = policy_file(&cfg, &actor, &st.agent.head, b.episode, Some(&b.eval));
    write_policy(&out.join(files::POLICY), &pf)
}

/// `eval_randomize`: evaluation state i's plant, drawn once from the
/// config's `eval_seed` (empty without `eval_randomize`).
fn eval_plants(cfg: &Config, variant: &PlantVariant, n: usize) -> Vec<Vec<(String, f64)>> {
    if !cfg.eval_randomize {
        return Vec::new();
    }
    let mut d = Vec::new();
    let mut p = Vec::new();
    (0..n)
        .map(|i| {
            variant.eval_draw(cfg.eval_seed, i, &mut d);
            variant.training_params(&d, &mut p);
            p.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect()
        })
        .collect()
}

fn opt_cell(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

fn run<E: Env>(
    mut st: State,
    variant: &PlantVariant,
    env: &mut E,
    out: &Path,
    mut opts: TrainOptions<'_>,
) -> Result<RunSummary, TrainError> {
    let cfg = st.cfg.clone();
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let input = cfg.input_dim(od, ad);
    let env_err = |e: E::Error| TrainError::Env(Box::new(e));
    let states = eval_states(&cfg);
    let mut abuf = st.agent.act_buffers();
    let (mut x0, mut obs) = (vec![0.0f64; cfg.x0_dim()], vec![0.0f64; od]);
    let n_err = env.error_dim();
    let mut state = vec![0.0f64; env.state_dim()];
    // The replay's observation: the actor's input, then the privileged
    // critic's values (none without one).
    let np = st.agent.p.privileged;
    let pscale = privileged_scales(&cfg, env.state_dim(), n_err);
    let (mut x, mut x2) = (vec![0.0f32; input + np], vec![0.0f32; input + np]);
    let mut hist = vec![0.0f64; cfg.action_history * ad];
    let mut a = vec![0.0f32; ad];
    let (mut u, mut u_prev) = (vec![0.0f64; ad], vec![0.0f64; ad]);
    let mut nstep = NStep::new(cfg.n_step, cfg.gamma, input + np, ad);
    let eval_params = variant.eval_params();
    let eval_seeds: Vec<&str> = variant.eval_seed_params().collect();
    // eval_randomize: each evaluation state's plant, drawn once.
    let eval_plants = eval_plants(&cfg, variant, states.len());
    let plant = EvalPlant {
        params: &eval_params,
        seed_params: &eval_seeds,
        state_params: &eval_plants,
    };
    // eval_at_start: the untrained actor is the first candidate (with a
    // zero output layer and a base law, the base law itself).
    if cfg.eval_at_start && st.episode == 0 && st.best.is_none() {
        evaluate_and_select(&mut st, env, &states, plant, out)?;
    }
    let (mut drawn, mut params) = (Vec::new(), Vec::new());
    // truncate_settled: the steps in the band that end a training episode.
    let hold_steps = cfg
        .truncate_settled
        .map(|h| (h / env.dt() - 1e-9).ceil().max(1.0) as usize);
    let floor = cfg.floor();
    let mut stopped = false;
    while st.episode < cfg.episodes {
        // 1. Start.
        let k = st.episode;
        rsddpg_harness::breadcrumb::at(|| {
            format!("training episode {} of {}", k + 1, cfg.episodes)
        });
        let lambda = cfg.lambda(k);
        let sigma = cfg.noise(k);
        cfg.draw_x0(Some(lambda), &mut st.rng_env, &mut x0);
        variant.draw(cfg.seed, k, &mut drawn);
        variant.training_params(&drawn, &mut params);
        env.reset(&x0, &params, &mut obs).map_err(env_err)?;
        hist.fill(0.0);
        u_prev.fill(0.0);
        network_input(&obs, &cfg.obs_scale, &hist, &mut x[..input]);
        if np > 0 {
            env.state(&mut state).map_err(env_err)?;
            privileged_input(&pscale, &state, variant, &drawn, &mut x[input..]);
        }
        let mut ret = 0.0;
        let (mut closs, mut nc, mut aloss, mut na) = (0.0, 0u64, 0.0, 0u64);
        let mut in_band = 0usize;
        for t in 0..cfg.episode_steps {
            // 2. Act.
            if st.total_steps < cfg.warmup_steps as u64 {
                for ai in a.iter_mut() {
                    *ai = st.rng_env.gen_range(-1.0f32..1.0);
                }
            } else {
                st.agent.act(&x[..input], &mut abuf, &mut a);
                for ai in a.iter_mut() {
                    let e: f64 = st.rng_env.sample(StandardNormal);
                    *ai = clip_unit(f64::from(*ai) + sigma * e) as f32;
                }
            }
            cfg.command(&obs, &a, &mut u);
            // 3. Step and store (a time limit is not a terminal state).
            env.step(&u, &mut obs).map_err(env_err)?;
            env.state(&mut state).map_err(env_err)?;
            let r = step_reward(&cfg, &state, n_err, &u, &u_prev);
            ret += r;
            push_command(&mut hist, &u);
            u_prev.copy_from_slice(&u);
            network_input(&obs, &cfg.obs_scale, &hist, &mut x2[..input]);
            if np > 0 {
                privileged_input(&pscale, &state, variant, &drawn, &mut x2[input..]);
            }
            // A task's termination bound ends the episode in a true
            // terminal state: no bootstrap through it.
            let terminal = env.terminated();
            if terminal {
                nstep.push_terminal(&x, &a, r as f32, &x2, &mut st.replay);
            } else {
                nstep.push(&x, &a, r as f32, &x2, &mut st.replay);
            }
            st.total_steps += 1;
            // 4. Learn.
            if st.total_steps >= cfg.warmup_steps as u64
                && st.replay.len() >= cfg.batch_size
                && st.total_steps.is_multiple_of(cfg.update_every as u64)
            {
                let s = st.agent.update(&st.replay, &mut st.rng_upd);
                let diverged = |what: &str, value: f64| TrainError::Diverged {
                    episode: k + 1,
                    step: t + 1,
                    what: what.to_owned(),
                    value,
                };
                if !s.critic_loss.is_finite() {
                    return Err(diverged("critic loss", s.critic_loss));
                }
                closs += s.critic_loss;
                nc += 1;
                if let Some(l) = s.actor_loss {
                    if !l.is_finite() {
                        return Err(diverged("actor loss", l));
                    }
                    aloss += l;
                    na += 1;
                }
            }
            std::mem::swap(&mut x, &mut x2);
            if terminal {
                break;
            }
            if let Some(hold) = hold_steps {
                in_band = if angle_error(&state, n_err) <= floor {
                    in_band + 1
                } else {
                    0
                };
                if in_band >= hold {
                    // Settled: a time limit, so the tail bootstraps below.
                    break;
                }
            }
        }
        // The time limit: the pending n-step tail bootstraps from the last
        // state (x, after the swap); nothing is pending after a terminal
        // state.
        nstep.flush(&x, &mut st.replay);
        st.episode += 1;
        // 5. Evaluate.
        let evaluated = st.episode.is_multiple_of(cfg.eval_every) || st.episode == cfg.episodes;
        let mut eval = None;
        let mut both = None;
        if evaluated {
            let (ev, b) = evaluate_and_select(&mut st, env, &states, plant, out)?;
            both = b;
            eval = Some(ev);
        }
        // 6. Record.
        let mean = |s: f64, n: u64| (n > 0).then(|| s / n as f64);
        let mut row = format!(
            "{},{},{},{},{},{},{},{}",
            st.episode,
            ret,
            lambda,
            opt_cell(mean(closs, nc)),
            opt_cell(mean(aloss, na)),
            opt_cell(eval.as_ref().map(|e| e.mean_return)),
            opt_cell(eval.as_ref().map(|e| e.success)),
            opt_cell(eval.as_ref().map(|e| e.median_settling_time)),
        );
        if cfg.eval_both {
            for e in [both.as_ref().map(|b| &b.0), both.as_ref().map(|b| &b.1)] {
                row.push_str(&format!(
                    ",{},{},{}",
                    opt_cell(e.map(|e| e.mean_return)),
                    opt_cell(e.map(|e| e.success)),
                    opt_cell(e.map(|e| e.median_settling_time)),
                ));
            }
        }
        if cfg.truncate_settled.is_some() {
            row.push_str(&format!(",{}", st.total_steps));
        }
        for v in &drawn {
            row.push_str(&format!(",{v}"));
        }
        row.push('\n');
        st.curve.push_str(&row);
        atomic_write(&out.join(files::CURVE), st.curve.as_bytes())?;
        if evaluated {
            st.to_checkpoint().write(&out.join(files::CHECKPOINT))?;
        }
        if let Some(p) = opts.progress.as_deref_mut() {
            p(&Progress {
                episode: st.episode,
                episodes: cfg.episodes,
                train_return: ret,
                lambda,
                critic_loss: mean(closs, nc),
                actor_loss: mean(aloss, na),
                total_steps: st.total_steps,
                critic_updates: st.agent.critic_updates,
                eval: eval.as_ref(),
                last_eval: st.last_eval.as_ref(),
                best: st.best.as_ref().map(|b| (b.episode, &b.eval)),
            });
        }
        if opts.stop.is_some_and(|s| s.load(Ordering::SeqCst)) && st.episode < cfg.episodes {
            if !evaluated {
                st.to_checkpoint().write(&out.join(files::CHECKPOINT))?;
            }
            stopped = true;
            break;
        }
    }
    if !stopped {
        confirm_selection(&mut st, variant, env, plant, out)?;
        let pf = policy_file(
            &cfg,
            &st.agent.actor,
            &st.agent.head,
            st.episode,
            st.last_eval.as_ref(),
        );
        write_policy(&out.join(files::FINAL_POLICY), &pf)?;
        write_json(&out.join(files::SUMMARY), &st.summary(out, false))?;
    }
    Ok(st.summary(out, stopped))
}
