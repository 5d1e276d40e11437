//! The training configuration: every hyperparameter of SPEC §2–3 as a named
//! field whose default is the specification's value, and the seven presets.
//!
//! A run's config is resolved in layers: a [`Preset`] (default `rs-ddpg`),
//! then the keys of a JSON file, then `key=value` overrides; unknown keys
//! are errors, so a typo never silently trains the wrong thing.

use crate::kernel::Backend;
use crate::plant::Draw;
use crate::TrainError;
pub use rsddpg_controller::io::TaskIo;
pub use rsddpg_controller::policy::{BaseLaw, ResidualGate, ZeroForm};
pub use rsddpg_controller::NamedLaw;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The reward function (SPEC §2). η is the first half of the observation
/// (the angles), ω the second half (the rates).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// r = w_η·exp(−k_η‖η‖) + w_ω·exp(−k_ω‖ω‖) (RS-DDPG).
    Exponential,
    /// r = −(q_η‖η‖² + q_ω‖ω‖²) (the DDPG / TD3 baselines).
    Quadratic,
}

/// The shape of the exponential reward's precision term (`prec_shape`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrecShape {
    /// w_p·exp(−k_p‖η‖): a cusp at zero (slope −w_p·k_p at ‖η‖ = 0), which
    /// pays for the last 0.1° as much as for the degree before it.
    #[default]
    Exp,
    /// w_p·exp(−(k_p‖η‖)²): flat at zero (slope 0), the same 1/k_p width;
    /// pays for the last degree without asking for a gain at the setpoint.
    Gauss,
}

/// Which evaluation becomes a run's selected policy (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SelectOn {
    /// The highest evaluation success rate, ties broken by the lower median
    /// settling time, then by the higher mean return.
    Task,
    /// The highest evaluation success rate, ties broken by the higher mean
    /// return (which scores precision and the command as well as speed).
    #[serde(rename = "task-return")]
    TaskReturn,
    /// The highest mean evaluation return (the paper's rule).
    Return,
}

/// The named configurations: the paper's systems (SPEC §3 table) plus
/// `td3-exp` (TD3 with the exponential reward).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// 1 critic, delay 2, exponential reward, gradient clipping, curriculum.
    RsDdpg,
    /// 1 critic, delay 1, quadratic reward, no clipping, no curriculum.
    Ddpg,
    /// 2 critics (min), delay 2, target smoothing σ 0.2 / clip 0.5, quadratic.
    Td3,
    /// rs-ddpg with delay 1.
    RsDdpgNoDelay,
    /// rs-ddpg with the quadratic reward.
    RsDdpgNoExp,
    /// rs-ddpg without the curriculum (λ = 1).
    RsDdpgNoCurriculum,
    /// td3 with the exponential reward.
    Td3Exp,
    /// rs-ddpg as a residual on the cascade: u = clip(cascade(s) + π(s))
    /// (beyond the paper).
    RsDdpgResidual,
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Preset {
    /// Every preset, in the SPEC's order.
    pub const ALL: [Preset; 8] = [
        Preset::RsDdpg,
        Preset::Ddpg,
        Preset::Td3,
        Preset::RsDdpgNoDelay,
        Preset::RsDdpgNoExp,
        Preset::RsDdpgNoCurriculum,
        Preset::Td3Exp,
        Preset::RsDdpgResidual,
    ];

    /// The kebab-case name (`rs-ddpg`, `td3-exp`, …).
    pub fn name(self) -> &'static str {
        match self {
            Preset::RsDdpg => "rs-ddpg",
            Preset::Ddpg => "ddpg",
            Preset::Td3 => "td3",
            Preset::RsDdpgNoDelay => "rs-ddpg-no-delay",
            Preset::RsDdpgNoExp => "rs-ddpg-no-exp",
            Preset::RsDdpgNoCurriculum => "rs-ddpg-no-curriculum",
            Preset::Td3Exp => "td3-exp",
            Preset::RsDdpgResidual => "rs-ddpg-residual",
        }
    }

    /// Looks a preset up by name.
    pub fn from_name(name: &str) -> Result<Preset, TrainError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
                TrainError::Config(format!(
                    "unknown preset {name:?} (one of {})",
                    names.join(", ")
                ))
            })
    }

    /// The preset's full configuration.
    pub fn config(self) -> Config {
        let base = Config {
            preset: self,
            ..Config::default()
        };
        let quadratic_baseline = Config {
            reward: RewardKind::Quadratic,
            grad_clip: None,
            curriculum: false,
            ..base.clone()
        };
        match self {
            Preset::RsDdpg => base,
            Preset::RsDdpgNoDelay => Config {
                policy_delay: 1,
                ..base
            },
            Preset::RsDdpgNoExp => Config {
                reward: RewardKind::Quadratic,
                ..base
            },
            Preset::RsDdpgNoCurriculum => Config {
                curriculum: false,
                ..base
            },
            Preset::RsDdpgResidual => Config {
                base_law: Some(BaseLaw::Named(NamedLaw::Cascade)),
                ..base
            },
            Preset::Ddpg => Config {
                critics: 1,
                policy_delay: 1,
                ..quadratic_baseline
            },
            Preset::Td3 => Config {
                critics: 2,
                policy_delay: 2,
                target_policy_noise: 0.2,
                target_noise_clip: 0.5,
                ..quadratic_baseline
            },
            Preset::Td3Exp => Config {
                reward: RewardKind::Exponential,
                ..Preset::Td3.config()
            }
            .renamed(self),
        }
    }
}

/// Every hyperparameter of a run. `Default` is the rs-ddpg preset with the
/// SPEC §3 values; field names are the keys of `--set` and of config.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The preset this config was built from (a label; the fields decide).
    pub preset: Preset,
    /// Seed of the network initialisation, exploration and replay sampling.
    pub seed: u64,
    /// Training episodes (300).
    pub episodes: usize,
    /// Control steps per episode (1000 = 10 s at dt 0.01 s); episodes end by
    /// this time limit only, which the TD target treats as a truncation.
    pub episode_steps: usize,

    /// Number of critics: 1, or 2 with the TD3 minimum in the target.
    pub critics: usize,
    /// The actor and all targets step once every `policy_delay` critic steps.
    pub policy_delay: usize,
    /// Target policy smoothing noise σ (action units; 0 = off).
    pub target_policy_noise: f64,
    /// Clip of the smoothing noise (action units).
    pub target_noise_clip: f64,

    /// Reward function.
    pub reward: RewardKind,
    /// Exponential reward: weight of the angle term.
    pub w_eta: f64,
    /// Exponential reward: weight of the rate term.
    pub w_omega: f64,
    /// Exponential reward: angle decay, 1/rad.
    pub k_eta: f64,
    /// Exponential reward: rate decay, s/rad.
    pub k_omega: f64,
    /// Exponential reward: weight of the narrow precision term
    /// w_p·exp(−k_p‖η‖) added to it (0 = off, the SPEC reward; default 1).
    /// A config.json written before the key existed reads as 0.
    #[serde(default)]
    pub w_prec: f64,
    /// Exponential reward: decay of the precision term, 1/rad (57.3 = a
    /// width of 1°).
    #[serde(default = "default_k_prec")]
    pub k_prec: f64,
    /// Exponential reward: the precision term's shape, `exp` (default:
    /// exp(−k_p‖η‖)) or `gauss` (exp(−(k_p‖η‖)²), flat at the setpoint).
    #[serde(default)]
    pub prec_shape: PrecShape,
    /// Quadratic penalty: angle weight, 1/rad².
    pub q_eta: f64,
    /// Quadratic penalty: rate weight, s²/rad².
    pub q_omega: f64,

    /// Gradient clipping by global L2 norm per network (None = off).
    pub grad_clip: Option<f64>,
    /// Curriculum on the initial-state range (SPEC §2–3).
    pub curriculum: bool,
    /// Curriculum start λ₀.
    pub lambda0: f64,
    /// Episodes over which λ ramps from λ₀ to 1.
    pub curriculum_episodes: usize,

    /// Actor hidden widths (ReLU); output tanh.
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths (ReLU); output linear.
    pub critic_hidden: Vec<usize>,
    /// Layer normalisation in the critics' hidden layers (before the ReLU;
    /// default on). A config.json written before the key existed reads as
    /// off.
    #[serde(default)]
    pub critic_layernorm: bool,
    /// Actor Adam learning rate.
    pub actor_lr: f64,
    /// Critic Adam learning rate.
    pub critic_lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Polyak rate τ of the target networks.
    pub tau: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Replay capacity (transitions).
    pub buffer_size: usize,
    /// Steps of uniform random actions before learning starts.
    pub warmup_steps: usize,
    /// Exploration noise σ (action units), clipped to [−1, 1] after adding.
    pub exploration_noise: f64,
    /// With a value, σ decays linearly from `exploration_noise` at episode
    /// 0 to this at episode `noise_decay_episodes` and stays there (None =
    /// constant σ).
    #[serde(default)]
    pub exploration_noise_final: Option<f64>,
    /// Episodes of the exploration-noise decay.
    #[serde(default = "default_noise_decay_episodes")]
    pub noise_decay_episodes: usize,
    /// n of the n-step TD target Σ_{i<n} γ^i r_{t+i} + γ^n Q′(s_{t+n}, ·)
    /// (1 = the one-step target; at an episode's time limit the tail
    /// transitions bootstrap from its last state; default 3). A config.json
    /// written before the key existed reads as 1.
    #[serde(default = "legacy_n_step")]
    pub n_step: usize,
    /// One gradient update every this many environment steps (the
    /// update-to-data ratio is 1 / `update_every`; default 1, one update a
    /// step). Written to config.json only when it is not 1, so configs and
    /// policy files of runs at the default keep their bytes.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub update_every: usize,
    /// Critic updates before the actor's first step (a burn-in: the critic
    /// learns the value of the starting policy, on a residual the tuned
    /// baseline, before the actor follows its gradient; the targets move
    /// as usual). Default 0; written to config.json only when it is not 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub critic_burn_in: usize,
    /// A privileged (asymmetric) critic: the critics see, besides the
    /// actor's input, the true state (`Env::state`: each tracked error over
    /// the scale of the observation that tracks it, the other values as
    /// they are) and the plant parameters drawn for the episode
    /// (`randomize`, each mapped onto [−1, 1] over its range; whole-number
    /// draws such as a noise seed left out). The actor, and so the policy
    /// file and an exported controller FMU, sees only the observation and
    /// its history. Written to config.json only when on.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub privileged_critic: bool,
    /// Ends a training episode early, as a time limit (the TD target
    /// bootstraps there), once its true error has stayed inside the
    /// settling band (`floor`) for this many seconds: the rest of the
    /// episode would add hover transitions the replay already holds.
    /// Evaluation episodes always run their full length. None (the
    /// default): every training episode runs `episode_steps`. Written to
    /// config.json only when set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncate_settled: Option<f64>,
    /// The actor's output layer is initialised U(±actor_out_init); 0 leaves
    /// it at zero (π ≡ 0 until the first update: a residual starts as its
    /// base law).
    pub actor_out_init: f64,
    /// A classical law the policy is a residual on: the command is
    /// clip(base(obs) + a) (None: the policy alone).
    #[serde(default)]
    pub base_law: Option<BaseLaw>,
    /// The bound b on the residual's correction: with a `base_law` the
    /// command is clip(base(obs) + b·a), a ∈ [−1, 1] the actor's output
    /// with its exploration noise, so neither the noise nor the learned
    /// correction moves the command more than b from the base law. In
    /// (0, 1]; default 1 (the full range, as before the key existed),
    /// written to config.json and the policy file only when it is not 1.
    /// Ignored without a base law.
    #[serde(default = "unit", skip_serializing_if = "is_unit")]
    pub residual_bound: f64,
    /// A gate that fades the residual's correction near the setpoint,
    /// u = clip(base(obs) + b·g(obs)·a) ([`ResidualGate`]: g = 1 −
    /// exp(−Σ (obs_i / width)²) over its tracking observations). None (the
    /// default): g = 1; written to config.json only when set. Ignored
    /// without a base law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_gate: Option<ResidualGate>,
    /// How the actor is made exact at the setpoint ([`crate::actor`]):
    /// `subtract` π = tanh(g(x) − g(x_ref)), `odd` π = tanh(½(g(x) −
    /// g(2x_ref − x))), `none` (the paper's plain tanh actor). A config.json
    /// written before the key existed reads as `none`.
    #[serde(default = "legacy_actor_zero")]
    pub actor_zero: ZeroForm,

    /// Evaluate every this many episodes.
    pub eval_every: usize,
    /// Number of random full-difficulty evaluation states.
    pub eval_states: usize,
    /// Seed of the evaluation states (the same for every variant).
    pub eval_seed: u64,
    /// An extra evaluation state (a task's nominal case, SPEC §4); None for
    /// none.
    pub eval_nominal: Option<Vec<f64>>,
    /// Settling band floor, degrees (SPEC §4: 0.5° without noise).
    pub settle_floor_deg: f64,
    /// An evaluation episode succeeds when it settles within this time, s.
    pub success_time: f64,
    /// Which evaluation is selected: `task` (success, then median settling
    /// time, then return) or `return`. A config.json written before the key
    /// existed reads as `return`.
    #[serde(default = "legacy_select_on")]
    pub select_on: SelectOn,
    /// Success rates within this many standard errors of each other count
    /// as equal in the selection (`select_on` task or task-return), so that
    /// speed (or the return) decides between them
    /// ([`crate::evaluate::success_tied`]): one state in a hundred is
    /// noise, not a better policy. 0 (the default): exact
    /// comparison; written to config.json only when not 0.
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub select_tie_z: f64,

    /// Observation scale c: the network input is obs / c; the initial
    /// states are λ·c ⊙ U(−1, 1) unless `x0_range` says otherwise. Empty
    /// by default: the task's layer sets it.
    pub obs_scale: Vec<f64>,
    /// Action history k: the network input is `[obs / c, u_{t−1}, …,
    /// u_{t−k}]` (newest first), u the commands actually sent to the plant
    /// (after the base law and the clip), unscaled, zeros at an episode's
    /// start ([`crate::task::network_input`]); the actor and the critics
    /// take obs_dim + k·act_dim inputs, the replay stores the full input and
    /// the policy file records `history: k`. A delayed plant is Markov again
    /// in (observation, last commands) when k·dt covers the delay (0 = off,
    /// the SPEC's input; a config.json written before the key existed reads
    /// as 0).
    #[serde(default)]
    pub action_history: usize,
    /// Action-rate penalty w_du, in every reward form: r −= w_du·Σᵢ (u_t,i −
    /// u_{t−1},i)², u the commands sent, u_{−1} = 0 (0 = off; default 0.3,
    /// a config.json written before the default changed reads as 0).
    #[serde(default)]
    pub w_du: f64,
    /// Effort penalty w_u, in every reward form: r −= w_u·‖u_t‖² (0 = off).
    #[serde(default)]
    pub w_u: f64,
    /// CAPS temporal smoothness λ_T (Mysore et al. 2021) on the actor loss:
    /// J += λ_T·mean_b ‖π(x_t) − π(x′)‖², x′ the replay's next input of the
    /// same transition (x_{t+n} with `n_step` = n; 0 = off).
    #[serde(default)]
    pub caps_temporal: f64,
    /// CAPS spatial smoothness λ_S on the actor loss: J += λ_S·mean_b
    /// ‖π(x) − π(x̃)‖², x̃ = x + N(0, caps_sigma²) on the scaled observation
    /// part of the input (not the action history; 0 = off).
    #[serde(default)]
    pub caps_spatial: f64,
    /// σ of the CAPS spatial perturbation, in scaled-observation units
    /// (obs / c; 0.05 = 1.5° on an angle of c = 30°).
    #[serde(default = "default_caps_sigma")]
    pub caps_sigma: f64,
    /// Matrix-product kernel of the batched training passes.
    pub backend: Backend,

    /// The initial-state ranges [lo, hi], one per x0 entry (a task file's
    /// initial parameters, then its drawn setpoints): x0_i = mid_i +
    /// λ·half_i·U(−1, 1) ([`Config::draw_x0`]). None: ±obs_scale.
    #[serde(default)]
    pub x0_range: Option<Vec<[f64; 2]>>,
    /// The settling band's floor in the tracked errors' own units (a task
    /// file's `success.floor`); None: `settle_floor_deg` in rad.
    #[serde(default)]
    pub settle_floor: Option<f64>,
    /// The task's controller side (observation and command maps), written
    /// into every policy file so that the controller FMU and `simulate`
    /// act as the trainer did (None: the observation and command as they
    /// are, as in a policy file written before task files).
    #[serde(default)]
    pub io: Option<TaskIo>,
    /// The task file the run trains on (provenance and `--resume`; None:
    /// the command line's built-in task).
    #[serde(default)]
    pub task: Option<String>,

    /// FMU parameters fixed for every training episode, e.g.
    /// `{"Izz": 0.02, "disturbance_mode": 1}` ([`crate::plant`]).
    #[serde(default)]
    pub fmu_set: BTreeMap<String, f64>,
    /// FMU parameters drawn afresh at every training episode's reset, e.g.
    /// `{"Ixx": {"scale": [0.5, 1.5]}, "Iyy": {"same_as": "Ixx"}}`.
    #[serde(default)]
    pub randomize: BTreeMap<String, Draw>,
    /// FMU parameters of the evaluation episodes during training (default:
    /// none, the nominal plant, so selection is comparable across variants).
    #[serde(default)]
    pub eval_fmu_set: BTreeMap<String, f64>,
    /// FMU Integer parameters that evaluation episode i (0-based, in the
    /// order of the evaluation states) sets to i, e.g.
    /// `["sensor_noise_seed"]`: each evaluation state sees its own noise
    /// stream (default none: every state the FMU's start value or
    /// `eval_fmu_set`'s).
    #[serde(default)]
    pub eval_seed_params: Vec<String>,
    /// Select on the worse of two evaluations: the nominal plant and the
    /// evaluation overrides (`eval_fmu_set`, `eval_seed_params`), "worse"
    /// under `select_on` ([`crate::evaluate::worse`]); curve.csv then adds
    /// both evaluations' columns. Default off: one evaluation, with the
    /// overrides.
    #[serde(default)]
    pub eval_both: bool,
    /// Evaluate during training under the plant's uncertainty: evaluation
    /// episode i draws the `randomize` parameters from its own fixed
    /// stream ([`crate::plant::PlantVariant::eval_draw`]: the same plants
    /// at every evaluation, so evaluations compare), over `fmu_set` and
    /// under `eval_fmu_set`. Default off: the nominal plant.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub eval_randomize: bool,
    /// Evaluate the untrained actor before the first episode and make it
    /// the first candidate for selection (its episode is 0). With
    /// `actor_out_init` 0 (a zero output layer, so π ≡ 0) and a `base_law`
    /// this is the base law itself: a learned correction is then selected
    /// only if it evaluates better than the law it corrects. Default off.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub eval_at_start: bool,
    /// Confirm the selection at the end of the run on states no evaluation
    /// saw: the `top` best training evaluations' actors (under `select_on`)
    /// (with `eval_at_start` also the untrained actor's, whatever its
    /// rank: a residual's base law stays a candidate) are evaluated again
    /// on `states` fresh evaluation states (drawn like
    /// the evaluation states, from `eval_seed` + 1; under `eval_randomize`
    /// each with its own plant from that seed), and the best of them there
    /// becomes the selected policy. A selection among 20 states cannot see
    /// a failure rate of a few per cent; this can. Default top 5 on 100
    /// states (results/studies/servo-confirm, quad-confirm). A config.json
    /// without the key predates it and reads as none, as it was trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirm: Option<Confirm>,
    /// A quiet steady state is part of success during training (selection
    /// only; the §4 tables report success and smoothness separately): an
    /// evaluation state counts as a success only when it settled within
    /// `success_time` and its mean |u| over the smoothness window (SPEC §4:
    /// 5–10 s) is ≤ this. Default none: settling alone (SPEC §3). A policy
    /// that holds the level by chattering at full torque is then never the
    /// selected one.
    #[serde(default)]
    pub eval_u_max: Option<f64>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            preset: Preset::RsDdpg,
            seed: 0,
            episodes: 300,
            episode_steps: 1000,
            critics: 1,
            policy_delay: 2,
            target_policy_noise: 0.0,
            target_noise_clip: 0.5,
            reward: RewardKind::Exponential,
            w_eta: 1.0,
            w_omega: 1.0,
            k_eta: 5.0,
            k_omega: 1.0,
            // Off in the SPEC; on since results/studies/confirm-prec (8
            // seeds: 95.2 ± 13.5 % vs 74.4 ± 31.0 %, median t_s 1.50 vs
            // 2.49 s) and, with the two below, results/studies/confirm-n3-ln
            // (10 seeds: every seed 100 %, median t_s 0.60 ± 0.08 s). Only
            // the exponential reward has the term. README: "Deviations from
            // SPEC".
            w_prec: 1.0,
            k_prec: default_k_prec(),
            prec_shape: PrecShape::Exp,
            q_eta: 10.0,
            q_omega: 1.0,
            grad_clip: Some(1.0),
            curriculum: true,
            lambda0: 0.1,
            curriculum_episodes: 200,
            // SPEC Table 1 says 256→128; 64×64 won over seeds
            // (results/studies/screen-64 against results/studies/actor-zero):
            // every seed 100 % where 256×128 gave 77.8 ± 37.3 %, and faster
            // updates. README: "Deviations from SPEC".
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            // With n_step = 3 and w_prec = 1: results/studies/screen-prec
            // and confirm-n3-ln (no late collapse: the selected evaluations
            // are at episodes 230–300).
            critic_layernorm: true,
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            gamma: 0.99,
            // Quality sooner than the SPEC's 0.005 at the same final
            // quality (results/studies/tau); with the confirmation every
            // seed of servo-tau's plant stays at 100 %, which 0.02 alone
            // did not (servo-confirm). docs/deviations.md item 8.
            tau: 0.02,
            batch_size: 128,
            buffer_size: 1_000_000,
            warmup_steps: 1000,
            exploration_noise: 0.1,
            exploration_noise_final: None,
            noise_decay_episodes: default_noise_decay_episodes(),
            n_step: 3,
            update_every: 1,
            critic_burn_in: 0,
            privileged_critic: false,
            truncate_settled: None,
            actor_out_init: 3e-3,
            base_law: None,
            residual_bound: 1.0,
            residual_gate: None,
            actor_zero: ZeroForm::Subtract,
            eval_every: 10,
            eval_states: 20,
            eval_seed: 12345,
            eval_nominal: None,
            settle_floor_deg: 0.5,
            success_time: 3.0,
            select_on: SelectOn::Task,
            select_tie_z: 0.0,
            obs_scale: Vec::new(),
            action_history: 0,
            // results/studies/du-cp: the cart-pole residual's command 14×
            // quieter (TV(u) 1.1–3.3 /s against 24–38) and every seed
            // ≥ 99.2 %; du-cl, du-servo: no worse. docs/deviations.md 9.
            w_du: 0.3,
            w_u: 0.0,
            caps_temporal: 0.0,
            caps_spatial: 0.0,
            caps_sigma: default_caps_sigma(),
            backend: Backend::Hand,
            fmu_set: BTreeMap::new(),
            randomize: BTreeMap::new(),
            eval_fmu_set: BTreeMap::new(),
            eval_seed_params: Vec::new(),
            eval_both: false,
            eval_randomize: false,
            eval_at_start: false,
            // results/studies/quad-confirm: the worst seed's median
            // settling time from 0.97 to 0.66 s; servo-confirm: 100 % on
            // every seed.
            confirm: Some(Confirm {
                top: 5,
                states: 100,
            }),
            eval_u_max: None,
            x0_range: None,
            settle_floor: None,
            io: None,
            task: None,
        }
    }
}

/// 1° in rad.
const DEG: f64 = std::f64::consts::PI / 180.0;

fn default_k_prec() -> f64 {
    1.0 / DEG
}

fn default_caps_sigma() -> f64 {
    0.05
}

fn default_noise_decay_episodes() -> usize {
    300
}

/// The longest action history (1 s of commands at dt = 0.01 s): a bound
/// against a typo, not a limit of the method.
pub const MAX_ACTION_HISTORY: usize = 100;

fn one() -> usize {
    1
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if
fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

fn unit() -> f64 {
    1.0
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if
fn is_unit(b: &f64) -> bool {
    *b == 1.0
}

/// What a config.json without `n_step` meant: the one-step target.
fn legacy_n_step() -> usize {
    1
}

/// What a config.json without `actor_zero` meant: no correction.
fn legacy_actor_zero() -> ZeroForm {
    ZeroForm::None
}

/// What a config.json without `select_on` meant: the best return.
fn legacy_select_on() -> SelectOn {
    SelectOn::Return
}

impl Config {
    fn renamed(mut self, preset: Preset) -> Self {
        self.preset = preset;
        self
    }

    /// Resolves a run's config: the preset (`preset`, else the file's
    /// `"preset"` key, else `rs-ddpg`), then the file's keys, then the
    /// `key=value` overrides (a value is JSON when it parses, else a
    /// string: `reward=quadratic`, `grad_clip=null`, `actor_hidden=[64,64]`;
    /// a dotted key sets one entry of a map: `fmu_set.Ixx=0.015`,
    /// `randomize.Ixx={"scale":[0.5,1.5]}`).
    pub fn resolve(
        preset: Option<&str>,
        file: Option<&serde_json::Value>,
        sets: &[String],
    ) -> Result<Config, TrainError> {
        Config::resolve_task(preset, None, file, sets)
    }

    /// [`Config::resolve`] with a task file's layer (its
    /// `config_defaults`) between the preset and the file: preset → task
    /// → file → overrides.
    pub fn resolve_task(
        preset: Option<&str>,
        task: Option<&serde_json::Map<String, serde_json::Value>>,
        file: Option<&serde_json::Value>,
        sets: &[String],
    ) -> Result<Config, TrainError> {
        let file_obj = match file {
            None => None,
            Some(serde_json::Value::Object(m)) => Some(m),
            Some(_) => {
                return Err(TrainError::Config(
                    "a config file must hold a JSON object".into(),
                ))
            }
        };
        let name = match (preset, file_obj.and_then(|m| m.get("preset"))) {
            (Some(p), _) => p.to_owned(),
            (None, Some(serde_json::Value::String(p))) => p.clone(),
            (None, Some(other)) => {
                return Err(TrainError::Config(format!(
                    "\"preset\" must be a string, found {other}"
                )))
            }
            (None, None) => "rs-ddpg".to_owned(),
        };
        let base = Preset::from_name(&name)?.config();
        let mut v = serde_json::to_value(&base).map_err(|e| TrainError::Config(e.to_string()))?;
        let obj = v
            .as_object_mut()
            .ok_or_else(|| TrainError::Config("config is not an object".into()))?;
        // Keys a config.json leaves out at their default are still keys.
        obj.entry("update_every")
            .or_insert_with(|| base.update_every.into());
        obj.entry("critic_burn_in")
            .or_insert_with(|| base.critic_burn_in.into());
        obj.entry("residual_bound")
            .or_insert_with(|| base.residual_bound.into());
        obj.entry("residual_gate")
            .or_insert(serde_json::Value::Null);
        obj.entry("select_tie_z")
            .or_insert_with(|| base.select_tie_z.into());
        obj.entry("eval_randomize")
            .or_insert_with(|| base.eval_randomize.into());
        obj.entry("eval_at_start")
            .or_insert_with(|| base.eval_at_start.into());
        obj.entry("confirm").or_insert(serde_json::Value::Null);
        obj.entry("privileged_critic")
            .or_insert_with(|| base.privileged_critic.into());
        obj.entry("truncate_settled")
            .or_insert(serde_json::Value::Null);
        for (k, val) in task.into_iter().flatten() {
            set_key(obj, k, val.clone())
                .map_err(|e| TrainError::Config(format!("the task: {e}")))?;
        }
        if let Some(m) = file_obj {
            for (k, val) in m {
                if k == "preset" {
                    continue;
                }
                set_key(obj, k, val.clone())?;
            }
        }
        for s in sets {
            let (k, raw) = s
                .split_once('=')
                .ok_or_else(|| TrainError::Config(format!("--set {s:?}: expected KEY=VALUE")))?;
            let val = serde_json::from_str(raw.trim())
                .unwrap_or_else(|_| serde_json::Value::String(raw.trim().to_owned()));
            set_key(obj, k.trim(), val)?;
        }
        let cfg: Config = serde_json::from_value(v)
            .map_err(|e| TrainError::Config(format!("invalid config: {e}")))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks ranges and consistency (not the environment's dimensions:
    /// see [`Config::check_env`]).
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |m: String| Err(TrainError::Config(m));
        if !(1..=2).contains(&self.critics) {
            return bad(format!("critics must be 1 or 2, found {}", self.critics));
        }
        if self.policy_delay == 0 {
            return bad("policy_delay must be ≥ 1".into());
        }
        if self.episodes == 0 || self.episode_steps == 0 {
            return bad("episodes and episode_steps must be ≥ 1".into());
        }
        if self.batch_size == 0 || self.buffer_size < self.batch_size {
            return bad(format!(
                "batch_size ({}) must be ≥ 1 and ≤ buffer_size ({})",
                self.batch_size, self.buffer_size
            ));
        }
        if self.n_step == 0 {
            return bad("n_step must be ≥ 1".into());
        }
        if self.update_every == 0 {
            return bad("update_every must be ≥ 1".into());
        }
        if let Some(h) = self.truncate_settled {
            if !(h.is_finite() && h > 0.0) {
                return bad(format!(
                    "truncate_settled must be a time > 0 s (or null: off), found {h}"
                ));
            }
        }
        if let Some(f) = self.exploration_noise_final {
            if !(f.is_finite() && f >= 0.0) {
                return bad(format!("exploration_noise_final must be ≥ 0, found {f}"));
            }
        }
        if self.eval_every == 0 {
            return bad("eval_every must be ≥ 1".into());
        }
        if !self.backend.is_compiled() {
            return bad(format!(
                "backend \"{}\" is not compiled into this build (rebuild with \
                 `--features bench-backends`)",
                self.backend.name()
            ));
        }
        if self.eval_states == 0 && self.eval_nominal.is_none() {
            return bad("no evaluation states (eval_states = 0 and no eval_nominal)".into());
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.tau) {
            return bad("gamma and tau must be in [0, 1]".into());
        }
        // Empty: no task layer yet (the environment check says so).
        if self.obs_scale.iter().any(|c| !(c.is_finite() && *c > 0.0)) {
            return bad("obs_scale values must be positive".into());
        }
        if let Some(r) = &self.x0_range {
            if let Some([lo, hi]) = r
                .iter()
                .find(|[lo, hi]| !(lo.is_finite() && hi.is_finite() && lo <= hi))
            {
                return bad(format!(
                    "x0_range: [{lo}, {hi}] is not a finite range lo ≤ hi"
                ));
            }
        }
        if let Some(n) = &self.eval_nominal {
            if n.len() != self.x0_dim() {
                return bad(format!(
                    "eval_nominal has {} values, the initial state {} ({})",
                    n.len(),
                    self.x0_dim(),
                    if self.x0_range.is_some() {
                        "x0_range"
                    } else {
                        "obs_scale"
                    }
                ));
            }
        }
        if let Some(f) = self.settle_floor {
            if !(f.is_finite() && f > 0.0) {
                return bad(format!("settle_floor must be positive, found {f}"));
            }
        }
        if let Some(io) = &self.io {
            io.validate()
                .map_err(|e| TrainError::Config(format!("io: {e}")))?;
            if io.obs_dim() != self.obs_scale.len() {
                return bad(format!(
                    "io has {} observations (inputs and integrals), obs_scale {} values",
                    io.obs_dim(),
                    self.obs_scale.len()
                ));
            }
        }
        if let Some(e) = rsddpg_controller::policy::residual_bound_problem(self.residual_bound) {
            return bad(e);
        }
        if let Some(c) = self.grad_clip {
            if c.is_nan() || c <= 0.0 {
                return bad(format!("grad_clip must be positive or null, found {c}"));
            }
        }
        let finite = [
            self.actor_lr,
            self.critic_lr,
            self.exploration_noise,
            self.target_policy_noise,
            self.target_noise_clip,
            self.lambda0,
            self.w_eta,
            self.w_omega,
            self.k_eta,
            self.k_omega,
            self.w_prec,
            self.k_prec,
            self.q_eta,
            self.q_omega,
            self.actor_out_init,
            self.settle_floor_deg,
            self.success_time,
            self.w_du,
            self.w_u,
            self.caps_temporal,
            self.caps_spatial,
            self.caps_sigma,
            self.select_tie_z,
        ];
        if finite.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return bad(
                "learning rates, noises, reward constants, penalties, CAPS weights and λ₀ \
                 must be finite and ≥ 0"
                    .into(),
            );
        }
        if self.action_history > MAX_ACTION_HISTORY {
            return bad(format!(
                "action_history must be ≤ {MAX_ACTION_HISTORY}, found {}",
                self.action_history
            ));
        }
        if self
            .eval_u_max
            .is_some_and(|m| !(m.is_finite() && m >= 0.0))
        {
            return bad(format!(
                "eval_u_max must be finite and ≥ 0, found {:?}",
                self.eval_u_max
            ));
        }
        if let Some(c) = self.confirm {
            if c.top == 0 || c.states == 0 {
                return bad(format!(
                    "confirm needs top ≥ 1 and states ≥ 1, not top {} and states {}",
                    c.top, c.states
                ));
            }
        }
        if self.eval_randomize && self.randomize.is_empty() {
            return bad("eval_randomize needs randomize (the parameters to draw)".into());
        }
        if self.eval_both && self.eval_fmu_set.is_empty() && self.eval_seed_params.is_empty() {
            return bad(
                "eval_both needs evaluation overrides (eval_fmu_set or eval_seed_params)".into(),
            );
        }
        Ok(())
    }

    /// Number of x0 values: `x0_range`'s, else one per observation.
    pub fn x0_dim(&self) -> usize {
        self.x0_range
            .as_ref()
            .map_or(self.obs_scale.len(), Vec::len)
    }

    /// The command for the policy output `a` at `obs`: the controller's
    /// one rule ([`rsddpg_controller::policy::command`]) with this run's
    /// base law, bound and gate.
    #[inline]
    pub fn command(&self, obs: &[f64], a: &[f32], u: &mut [f64]) {
        rsddpg_controller::policy::command(
            self.base_law.as_ref(),
            self.residual_bound,
            self.residual_gate.as_ref(),
            obs,
            a,
            u,
        );
    }

    /// Whether evaluation `new` should replace the selected `old` under
    /// this run's `select_on` and `select_tie_z`
    /// ([`crate::evaluate::is_better`]).
    pub fn is_better(
        &self,
        new: &crate::evaluate::EvalResult,
        old: Option<&crate::evaluate::EvalResult>,
    ) -> bool {
        crate::evaluate::is_better(self.select_on, self.select_tie_z, new, old)
    }

    /// The worse of two evaluations under this run's selection rule
    /// ([`crate::evaluate::worse`]).
    pub fn worse(
        &self,
        a: crate::evaluate::EvalResult,
        b: crate::evaluate::EvalResult,
    ) -> crate::evaluate::EvalResult {
        crate::evaluate::worse(self.select_on, self.select_tie_z, a, b)
    }

    /// The initial state [`crate::plant::PlantVariant::probe`] resets
    /// from: `eval_nominal`, else the middle of `x0_range`, else the
    /// setpoint (zeros).
    pub fn probe_x0(&self) -> Vec<f64> {
        match (&self.eval_nominal, &self.x0_range) {
            (Some(x), _) => x.clone(),
            (None, Some(r)) => r.iter().map(|[lo, hi]| 0.5 * (lo + hi)).collect(),
            (None, None) => vec![0.0; self.x0_dim()],
        }
    }

    /// Draws an initial state into `x0` ([`Config::x0_dim`] values): x0_i =
    /// mid_i + λ·half_i·U(−1, 1), one `gen_range(−1..1)` per entry in order
    /// (an entry with mid 0 is exactly λ·half·U, today's λ·c·U); `lambda`
    /// None is the evaluation's full range (half·U, no λ).
    pub fn draw_x0(&self, lambda: Option<f64>, rng: &mut impl rand::Rng, x0: &mut [f64]) {
        let term = |half: f64, u: f64| match lambda {
            Some(l) => l * half * u,
            None => half * u,
        };
        match &self.x0_range {
            None => {
                for (xi, c) in x0.iter_mut().zip(&self.obs_scale) {
                    *xi = term(*c, rng.gen_range(-1.0..1.0));
                }
            }
            Some(r) => {
                for (xi, [lo, hi]) in x0.iter_mut().zip(r) {
                    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                    let t = term(half, rng.gen_range(-1.0..1.0));
                    *xi = if mid == 0.0 { t } else { mid + t };
                }
            }
        }
    }

    /// The settling band's floor in the errors' units: `settle_floor`, else
    /// `settle_floor_deg` in rad.
    pub fn floor(&self) -> f64 {
        self.settle_floor
            .unwrap_or_else(|| self.settle_floor_deg.to_radians())
    }

    /// Checks the config against an environment's dimensions.
    pub fn check_env(&self, obs_dim: usize, act_dim: usize) -> Result<(), TrainError> {
        if self.obs_scale.is_empty() {
            return Err(TrainError::Config(format!(
                "obs_scale is empty: the config has no task layer (a task file's observation \
                 scales; `rsddpg train` adds the task's), and the environment observes {obs_dim}"
            )));
        }
        if self.obs_scale.len() != obs_dim {
            return Err(TrainError::Config(format!(
                "obs_scale has {} values but the environment observes {obs_dim}",
                self.obs_scale.len()
            )));
        }
        if let Some(g) = &self.residual_gate {
            let p = g.problems(obs_dim);
            if !p.is_empty() {
                return Err(TrainError::Config(p.join("; ")));
            }
        }
        match &self.base_law {
            Some(law) if law.fixed_dims().is_some_and(|d| d != (obs_dim, act_dim)) => {
                let (o, a) = law.fixed_dims().expect("checked");
                return Err(TrainError::Config(format!(
                    "base_law {} is written for {o} observations and {a} commands, not {obs_dim} and {act_dim} (a task's residual base is a tuned baseline: train --residual FILE)",
                    law.name()
                )));
            }
            Some(BaseLaw::Pid(f)) => {
                let p = f.problems();
                if !p.is_empty() || !f.is_stateless() {
                    return Err(TrainError::Config(format!(
                        "base_law pid: {}",
                        if p.is_empty() {
                            "it keeps its own integrals; a residual's base reads the task observation's (tune it on the task with its integral on)".to_owned()
                        } else {
                            p.join("; ")
                        }
                    )));
                }
                if f.io.obs_dim() != obs_dim || f.io.outputs.len() != act_dim {
                    return Err(TrainError::Config(format!(
                        "base_law pid reads {} observations and gives {} commands; the environment observes {obs_dim} and takes {act_dim}",
                        f.io.obs_dim(),
                        f.io.outputs.len()
                    )));
                }
                if self.io.as_ref().is_some_and(|io| *io != f.io) {
                    return Err(TrainError::Config(
                        "base_law pid was tuned on another task (its io is not this run's)".into(),
                    ));
                }
            }
            _ => {}
        }
        if act_dim == 0 || obs_dim == 0 {
            return Err(TrainError::Config(
                "environment has no observations or actions".into(),
            ));
        }
        Ok(())
    }

    /// The network input's width for an environment of these widths:
    /// obs_dim + `action_history`·act_dim.
    pub fn input_dim(&self, obs_dim: usize, act_dim: usize) -> usize {
        obs_dim + self.action_history * act_dim
    }

    /// Whether the actor loss has a CAPS term.
    pub fn caps(&self) -> bool {
        self.caps_temporal > 0.0 || self.caps_spatial > 0.0
    }

    /// Exploration σ for episode `k` (0-based): `exploration_noise`, or the
    /// linear decay to `exploration_noise_final`.
    pub fn noise(&self, k: usize) -> f64 {
        match self.exploration_noise_final {
            None => self.exploration_noise,
            Some(f) => {
                let t = if self.noise_decay_episodes == 0 {
                    1.0
                } else {
                    (k as f64 / self.noise_decay_episodes as f64).min(1.0)
                };
                self.exploration_noise * (1.0 - t) + f * t
            }
        }
    }

    /// Curriculum factor λ for episode `k` (0-based):
    /// min(1, λ₀ + (1 − λ₀)·k/ramp), or 1 without the curriculum.
    pub fn lambda(&self, k: usize) -> f64 {
        if !self.curriculum || self.curriculum_episodes == 0 {
            return 1.0;
        }
        (self.lambda0 + (1.0 - self.lambda0) * k as f64 / self.curriculum_episodes as f64).min(1.0)
    }
}

fn set_key(
    obj: &mut serde_json::Map<String, serde_json::Value>,
    key: &str,
    val: serde_json::Value,
) -> Result<(), TrainError> {
    if let Some((map, entry)) = key.split_once('.') {
        return match obj.get_mut(map) {
            Some(serde_json::Value::Object(m)) => {
                m.insert(entry.to_owned(), val);
                Ok(())
            }
            Some(_) => Err(TrainError::Config(format!(
                "{key:?}: {map:?} is not a map (only fmu_set, randomize and eval_fmu_set take KEY.NAME)"
            ))),
            None => set_key(obj, map, serde_json::Value::Null),
        };
    }
    match obj.get_mut(key) {
        Some(slot) => {
            *slot = val;
            Ok(())
        }
        None => {
            let keys: Vec<&str> = obj.keys().map(String::as_str).collect();
            Err(TrainError::Config(format!(
                "unknown config key {key:?} (keys: {})",
                keys.join(", ")
            )))
        }
    }
}

/// The end-of-run confirmation of the selection (`confirm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Confirm {
    /// How many of the best training evaluations are confirmed.
    pub top: usize,
    /// On how many fresh evaluation states.
    pub states: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plant_probe_starts_from_the_nominal_state() {
        let mut c = Config {
            obs_scale: vec![1.0, 2.0],
            ..Config::default()
        };
        assert_eq!(c.probe_x0(), [0.0, 0.0], "no task: the setpoint");
        c.x0_range = Some(vec![[293.15, 353.15], [-1.0, 1.0]]);
        assert_eq!(c.probe_x0(), [323.15, 0.0], "the middle of the ranges");
        c.eval_nominal = Some(vec![300.0, 0.5]);
        assert_eq!(c.probe_x0(), [300.0, 0.5], "the nominal case");
    }

    #[test]
    fn presets_follow_the_spec_table() {
        let c = Preset::RsDdpg.config();
        assert_eq!(
            (c.critics, c.policy_delay, c.reward),
            (1, 2, RewardKind::Exponential)
        );
        assert_eq!(
            (c.grad_clip, c.curriculum, c.target_policy_noise),
            (Some(1.0), true, 0.0)
        );
        let d = Preset::Ddpg.config();
        assert_eq!(
            (d.critics, d.policy_delay, d.reward),
            (1, 1, RewardKind::Quadratic)
        );
        assert_eq!((d.grad_clip, d.curriculum), (None, false));
        let t = Preset::Td3.config();
        assert_eq!(
            (
                t.critics,
                t.policy_delay,
                t.target_policy_noise,
                t.target_noise_clip
            ),
            (2, 2, 0.2, 0.5)
        );
        assert_eq!(
            (t.reward, t.grad_clip, t.curriculum),
            (RewardKind::Quadratic, None, false)
        );
        assert_eq!(Preset::RsDdpgNoDelay.config().policy_delay, 1);
        assert_eq!(Preset::RsDdpgNoExp.config().reward, RewardKind::Quadratic);
        assert!(!Preset::RsDdpgNoCurriculum.config().curriculum);
        let te = Preset::Td3Exp.config();
        assert_eq!(
            (te.critics, te.reward, te.preset),
            (2, RewardKind::Exponential, Preset::Td3Exp)
        );
        for p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()).unwrap(), p);
            assert_eq!(p.config().preset, p);
            assert_eq!(
                serde_json::to_value(p).unwrap(),
                serde_json::json!(p.name())
            );
            assert_eq!(p.config().actor_lr, 1e-4, "shared hyperparameters");
        }
    }

    #[test]
    fn overrides_apply_in_order_and_typos_fail() {
        let file = serde_json::json!({"preset": "td3", "episodes": 7, "gamma": 0.9});
        let c = Config::resolve(
            None,
            Some(&file),
            &[
                "episodes=3".into(),
                "reward=exponential".into(),
                "grad_clip=null".into(),
                "actor_hidden=[8,4]".into(),
            ],
        )
        .unwrap();
        assert_eq!((c.preset, c.episodes, c.gamma), (Preset::Td3, 3, 0.9));
        assert_eq!(
            (c.reward, c.grad_clip, c.actor_hidden.clone()),
            (RewardKind::Exponential, None, vec![8, 4])
        );
        assert!(Config::resolve(None, None, &["episods=3".into()]).is_err());
        assert!(Config::resolve(Some("nope"), None, &[]).is_err());
        assert!(Config::resolve(None, None, &["critics=3".into()]).is_err());
        assert!(Config::resolve(None, None, &["reward=cubic".into()]).is_err());
        for bad in [
            "w_du=-1",
            "caps_spatial=-0.1",
            "caps_sigma=-1",
            "action_history=101",
            "residual_bound=0",
            "residual_bound=1.5",
            "residual_bound=-0.2",
        ] {
            assert!(Config::resolve(None, None, &[bad.into()]).is_err(), "{bad}");
        }
        let c = Config::resolve(
            None,
            None,
            &["action_history=3".into(), "caps_temporal=0.5".into()],
        )
        .unwrap();
        assert_eq!((c.input_dim(6, 3), c.caps()), (15, true));
    }

    #[test]
    fn curriculum_ramps_to_one() {
        let c = Config::default();
        assert_eq!(c.lambda(0), 0.1);
        assert!((c.lambda(100) - 0.55).abs() < 1e-12);
        assert_eq!(c.lambda(200), 1.0);
        assert_eq!(c.lambda(299), 1.0);
        assert_eq!(Preset::Ddpg.config().lambda(0), 1.0);
    }

    #[test]
    fn noise_decays_linearly_to_its_final_value() {
        let c = Config::default();
        assert_eq!((c.noise(0), c.noise(299)), (0.1, 0.1));
        let d = Config {
            exploration_noise_final: Some(0.02),
            noise_decay_episodes: 100,
            ..Config::default()
        };
        assert_eq!(d.noise(0), 0.1);
        assert!((d.noise(50) - 0.06).abs() < 1e-15);
        assert_eq!((d.noise(100), d.noise(250)), (0.02, 0.02));
    }

    #[test]
    fn a_config_json_from_before_the_new_keys_reads_as_it_meant() {
        let mut v = serde_json::to_value(Config::default()).unwrap();
        let m = v.as_object_mut().unwrap();
        for k in [
            "actor_zero",
            "select_on",
            "w_prec",
            "k_prec",
            "prec_shape",
            "exploration_noise_final",
            "noise_decay_episodes",
            "n_step",
            "critic_layernorm",
            "action_history",
            "w_du",
            "w_u",
            "caps_temporal",
            "caps_spatial",
            "caps_sigma",
            "eval_seed_params",
            "eval_both",
            "eval_u_max",
            "confirm",
        ] {
            m.remove(k);
        }
        let c: Config = serde_json::from_value(v).unwrap();
        assert_eq!(
            (c.actor_zero, c.select_on),
            (ZeroForm::None, SelectOn::Return)
        );
        assert_eq!(
            (
                c.w_prec,
                c.n_step,
                c.exploration_noise_final,
                c.critic_layernorm
            ),
            (0.0, 1, None, false)
        );
        // The real-loop keys read as off, which is also their default.
        let d = Config::default();
        assert_eq!(
            (
                c.action_history,
                c.w_du,
                c.w_u,
                c.caps_temporal,
                c.caps_spatial
            ),
            (0, 0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!((c.caps_sigma, c.eval_both), (d.caps_sigma, false));
        assert!(c.eval_seed_params.is_empty());
        assert_eq!((c.eval_u_max, d.eval_u_max), (None, None));
        // A run from before the confirmation was confirmed by nothing.
        assert_eq!(c.confirm, None);
        assert_eq!(
            d.confirm,
            Some(Confirm {
                top: 5,
                states: 100
            })
        );
        assert!(!c.caps() && !d.caps());
        assert_eq!(
            (d.action_history, d.w_du, d.w_u, d.eval_both),
            (0, 0.3, 0.0, false)
        );
        // What the keys' defaults are today (the studies' winners).
        assert_eq!((d.w_prec, d.n_step, d.critic_layernorm), (1.0, 3, true));
    }

    #[test]
    fn config_json_round_trips() {
        for p in Preset::ALL {
            let c = p.config();
            let back: Config = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
            assert_eq!(c, back);
        }
    }
}
