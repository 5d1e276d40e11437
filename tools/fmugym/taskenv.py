"""An rsddpg task file (tasks/*.json, format rsddpg-task/1) as an fmugym
environment, and the task's evaluation metrics.

The task file is the one definition both sides read: `rsddpg train --task` and
this script. What it says and how this module applies it (the semantics of
/work/design-task.md, "The task file"):

- x0 = the `initial` parameters in order, then the setpoints of the targets
  whose `setpoint` is a range, in target order; each drawn mid + half*U(-1, 1)
  per episode (no curriculum here: lambda = 1, the full range); the nominal x0
  is the entries' `nominal` values.
- observation i = FMU output `variable` (minus its target's setpoint when
  `target` is set, wrapped into (-pi, pi] when `wrap`), divided by `scale`.
- errors (reward and every metric, on the TRUE variables): target.variable -
  setpoint for each target, rates: each `rates` variable; the reward and the
  settling band act on their Euclidean norms.
- action a in [-1, 1] -> u = trim + a*(hi - trim) (a >= 0), trim + a*(trim - lo)
  (a < 0): exactly a for range [-1, 1] and trim 0.
- reward: exponential w_eta*exp(-k_eta|e|) + w_omega*exp(-k_omega|w|) (+
  w_prec*exp(-k_prec|e|) when w_prec > 0), or quadratic -(q_eta e^2 + q_omega
  w^2); minus w_du*sum (u - u_prev)^2 + w_u*|u|^2 (u_prev = 0 at an episode's
  first step). On the state after the step.
- settling time: the first sample time t_k (samples at 0, dt, ..., T, the
  first at the reset) after which |e| stays within max(0.02*|e(0)|, floor) to
  the end; never settled = +inf; success = settled within success.time.

The environment is fmugym's own `FMUGym` (PyPI fmugym 0.2.0) subclassed through
the hooks its documentation lists (`_get_obs`, `_noisy_init`,
`_get_terminated`, `_create_action_space`, `_create_observation_space`,
`_process_action`, `compute_reward`), with fmugym's FMU handling (fmpy's
FMU2Slave, fmugym's `reset()`/`step()`) untouched. See README.md beside this
file for what fmugym's defaults would have done differently and why each hook
is overridden.
"""

import json
import math
import os
import time

import numpy as np
import gymnasium as gym
from fmugym import FMUGym, FMUGymConfig, VarSpace, TargetValue

# --------------------------------------------------------------------------
# The task file


class Task:
    """A parsed rsddpg task file (the subset this comparison needs)."""

    def __init__(self, path, fmu_override=None):
        self.path = os.path.abspath(path)
        with open(self.path) as f:
            self.raw = json.load(f)
        t = self.raw
        if t.get("format") != "rsddpg-task/1":
            raise ValueError(f"{path}: format {t.get('format')!r}, expected 'rsddpg-task/1'")
        here = os.path.dirname(self.path)
        self.fmu = os.path.abspath(fmu_override or os.path.join(here, t["fmu"]))
        self.name = t["name"]
        self.dt = float(t["step"])
        self.episode_time = float(t["episode_time"])
        self.steps = int(round(self.episode_time / self.dt))
        if abs(self.steps * self.dt - self.episode_time) > 1e-9:
            raise ValueError(f"{path}: episode_time is not a whole number of steps")
        self.observations = t["observations"]
        self.targets = t["targets"]
        self.actions = t["actions"]
        self.rates = list(t.get("rates", []))
        self.initial = t.get("initial", [])
        self.reward = dict(t["reward"])
        self.success_floor = float(t["success"]["floor"])
        self.success_time = float(t["success"]["time"])
        self.settle_fraction = float(t["success"].get("fraction", 0.02))
        for key in ("termination", "fmu_set", "randomize"):
            if t.get(key):
                raise NotImplementedError(
                    f"{path}: '{key}' is not implemented by this comparison script")
        names = [tg["name"] for tg in self.targets]
        for o in self.observations:
            if o.get("target") is not None and o["target"] not in names:
                raise ValueError(f"{path}: observation {o['variable']}: unknown target {o['target']!r}")
        # x0 layout: initial parameters, then the ranged setpoints.
        self.x0_names, self.x0_ranges, self.x0_nominal = [], [], []
        for ini in self.initial:
            self.x0_names.append(ini["parameter"])
            self.x0_ranges.append([float(v) for v in ini["range"]])
            self.x0_nominal.append(float(ini["nominal"]))
        self.ranged_targets = []
        for i, tg in enumerate(self.targets):
            if isinstance(tg["setpoint"], list):
                self.ranged_targets.append(i)
                self.x0_names.append(tg["name"])
                self.x0_ranges.append([float(v) for v in tg["setpoint"]])
                self.x0_nominal.append(float(tg["nominal"]))
        self.n_initial = len(self.initial)

    def setpoints_of(self, x0):
        """The setpoint of every target (fixed ones from the file), for an x0."""
        sp, k = [], self.n_initial
        for tg in self.targets:
            if isinstance(tg["setpoint"], list):
                sp.append(float(x0[k]))
                k += 1
            else:
                sp.append(float(tg["setpoint"]))
        return sp

    def draw_x0(self, rng, n):
        """n full-range x0 draws (mid + half*U(-1, 1) per entry), shape (n, dim)."""
        lo = np.array([r[0] for r in self.x0_ranges])
        hi = np.array([r[1] for r in self.x0_ranges])
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return mid + half * rng.uniform(-1.0, 1.0, size=(n, len(lo)))

    def actuate(self, a):
        """Actor output a in [-1, 1] -> the physical FMU inputs."""
        u = []
        for ai, act in zip(np.asarray(a, dtype=np.float64).ravel(), self.actions):
            lo, hi = (float(v) for v in act["range"])
            trim = float(act.get("trim", 0.0))
            if lo == -1.0 and hi == 1.0 and trim == 0.0:
                u.append(float(ai))
            elif ai >= 0:
                u.append(trim + ai * (hi - trim))
            else:
                u.append(trim + ai * (trim - lo))
        return u

    def step_reward(self, e_norm, w_norm, u, u_prev):
        r = self.reward
        kind = r.get("reward", "exponential")
        if kind == "exponential":
            val = r["w_eta"] * math.exp(-r["k_eta"] * e_norm) + r["w_omega"] * math.exp(-r["k_omega"] * w_norm)
            if r.get("w_prec", 0.0) > 0.0:
                val += r["w_prec"] * math.exp(-r["k_prec"] * e_norm)
        elif kind == "quadratic":
            val = -(r["q_eta"] * e_norm * e_norm + r["q_omega"] * w_norm * w_norm)
        else:
            raise ValueError(f"unknown reward form {kind!r}")
        if r.get("w_du", 0.0) > 0.0:
            val -= r["w_du"] * sum((a - b) ** 2 for a, b in zip(u, u_prev))
        if r.get("w_u", 0.0) > 0.0:
            val -= r["w_u"] * sum(a * a for a in u)
        return val


def wrap_angle(x):
    """x wrapped into (-pi, pi]."""
    y = math.remainder(x, 2.0 * math.pi)
    return math.pi if y == -math.pi else y


# --------------------------------------------------------------------------
# The fmugym environment


def fmugym_config(task):
    """The FMUGymConfig of a task: fmugym's own configuration objects."""
    inputs = VarSpace("inputs")
    for act in task.actions:
        inputs.add_var_box(act["variable"], float(act["range"][0]), float(act["range"][1]))
    outputs = VarSpace("outputs")
    wanted = [o["variable"] for o in task.observations]
    wanted += [tg["variable"] for tg in task.targets] + task.rates
    for name in dict.fromkeys(wanted):
        outputs.add_var_box(name, -1e6, 1e6)
    # Initial-state parameters, drawn per episode (fmugym's "random_vars").
    random_vars = VarSpace("random_vars")
    for ini in task.initial:
        random_vars.add_var_box(ini["parameter"], float(ini["range"][0]), float(ini["range"][1]))
    # Setpoints: fmugym's set_point_stop (the goal range per output) and
    # set_point_nominal_start.
    set_point_stop = VarSpace("set_point_stop")
    nominal = TargetValue("set_point_nominal_start")
    for tg in task.targets:
        sp = tg["setpoint"]
        lo, hi = (sp if isinstance(sp, list) else [sp, sp])
        set_point_stop.add_var_box(tg["variable"], float(lo), float(hi))
        nominal.add_target(tg["variable"], float(tg.get("nominal", lo)))
    return FMUGymConfig(
        fmu_path=task.fmu,
        start_time=0.0,
        stop_time=task.episode_time,
        sim_step_size=task.dt,
        action_step_size=task.dt,
        inputs=inputs,
        input_noise=None,
        outputs=outputs,
        output_noise=None,
        random_vars=random_vars,
        set_point_map=None,
        set_point_nominal_start=nominal,
        set_point_stop=set_point_stop,
        terminations=VarSpace("terminations"),
    )


class TaskFMUEnv(FMUGym):
    """fmugym's FMUGym for an rsddpg task: goal-conditioned observation
    (error to the episode's setpoint), the task's reward on the true state,
    a time-limit truncation after exactly `task.steps` steps.

    `set_next_x0(x0)` fixes the next reset's initial state and setpoints
    (evaluation); otherwise each reset draws them from `self.np_random`
    (seeded by `reset(seed=...)`, gymnasium's convention).
    """

    def __init__(self, task):
        self.task = task
        self.init_states = {}
        self._next_x0 = None
        self.x0 = list(task.x0_nominal)
        self.setpoints = task.setpoints_of(self.x0)
        self.k = 0
        self.u_prev = [0.0] * len(task.actions)
        self.last_u = list(self.u_prev)
        self.reward_calls = 0
        super().__init__(fmugym_config(task))

    # -- spaces --------------------------------------------------------------
    def _create_action_space(self, inputs):
        # The actor's normalised command; `_process_action` maps it onto the
        # FMU input's physical range (identity for the servo's [-1, 1]).
        return gym.spaces.Box(low=-1.0, high=1.0, shape=(len(self.task.actions),), dtype=np.float32)

    def _create_observation_space(self, outputs):
        n = len(self.task.observations)
        return gym.spaces.Box(low=-np.inf, high=np.inf, shape=(n,), dtype=np.float32)

    # -- episode start -------------------------------------------------------
    def set_next_x0(self, x0):
        self._next_x0 = [float(v) for v in x0]

    def _noisy_init(self):
        task = self.task
        if self._next_x0 is not None:
            x0, self._next_x0 = self._next_x0, None
        else:
            # fmugym's own ranges (random_vars, set_point_stop), drawn from the
            # env's seeded generator in float64 (Box.sample() would use the
            # space's separate generator and float32).
            x0 = []
            for ini in task.initial:
                box = self.random_vars_refs[ini["parameter"]][1]
                x0.append(float(self.np_random.uniform(float(box.low[0]), float(box.high[0]))))
            for i in task.ranged_targets:
                box = self.y_stop_range[task.targets[i]["variable"]]
                x0.append(float(self.np_random.uniform(float(box.low[0]), float(box.high[0]))))
        self.x0 = x0
        self.setpoints = task.setpoints_of(x0)
        for tg, sp in zip(task.targets, self.setpoints):
            self.y_stop[tg["variable"]] = sp
        self.init_states = {}
        for ini, v in zip(task.initial, x0):
            self.init_states[self.random_vars_refs[ini["parameter"]][0]] = v
        self.k = 0
        self.u_prev = [0.0] * len(task.actions)
        self.last_u = [0.0] * len(task.actions)
        return self.init_states

    # -- observation ---------------------------------------------------------
    def _get_obs(self):
        self._get_fmu_output()
        noise = self._get_output_noise()  # zeros (no output noise in this task)
        names = list(self.output_dict)
        sp_of = {tg["name"]: sp for tg, sp in zip(self.task.targets, self.setpoints)}
        obs = np.empty(len(self.task.observations), dtype=np.float32)
        for i, o in enumerate(self.task.observations):
            raw = float(self.observation[o["variable"]][0]) + float(noise[names.index(o["variable"])])
            if o.get("target") is not None:
                raw -= sp_of[o["target"]]
                if o.get("wrap", False):
                    raw = wrap_angle(raw)
            obs[i] = raw / float(o["scale"])
        self.obs_dict = obs
        return obs

    def errors(self):
        """(|errors|, |rates|) of the TRUE state now (last FMU read)."""
        es = []
        for tg, sp in zip(self.task.targets, self.setpoints):
            e = float(self.observation[tg["variable"]][0]) - sp
            if tg.get("wrap", False):
                e = wrap_angle(e)
            es.append(e)
        ws = [float(self.observation[r][0]) for r in self.task.rates]
        return math.sqrt(sum(e * e for e in es)), math.sqrt(sum(w * w for w in ws)), es

    # -- step ----------------------------------------------------------------
    def _process_action(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).ravel(), -1.0, 1.0)
        u = self.task.actuate(a)
        # (the reset made last_u zeros: u_prev = 0 at an episode's first step)
        self.u_prev, self.last_u = self.last_u, u
        return np.array(u) + self._get_input_noise()

    def _get_terminated(self):
        # Called by FMUGym.step() BEFORE the FMU step: the step about to be
        # taken is number k + 1 of the episode; the task's episode ends,
        # truncated (a time limit, not a terminal state), after `steps`.
        self.k += 1
        return False, self.k >= self.task.steps

    def compute_reward(self, obs, info):
        e, w, _ = self.errors()
        self.reward_calls += 1
        return self.task.step_reward(e, w, self.last_u, self.u_prev)

    def _get_info(self):
        return {}


# --------------------------------------------------------------------------
# Evaluation


def settled_from(abs_e, band):
    """First index k with abs_e[j] <= band for all j >= k; None if the last is outside."""
    bad = np.flatnonzero(~(abs_e <= band))  # NaN counts as outside
    if len(abs_e) == 0:
        return None
    if len(bad) == 0:
        return 0
    if bad[-1] == len(abs_e) - 1:
        return None
    return int(bad[-1]) + 1


def run_episodes(task, envs, act_batch, x0s):
    """Runs one episode per x0 with a deterministic controller, len(envs) at a
    time in lockstep (the controller sees the batch of observations).

    act_batch(obs[n, d], first[n]) -> actions[n, a]: `first` marks each
    episode's first step (for stateful baselines). Returns a list of per-run
    dicts (x0, t_s, success, iae, rms_after, mean_abs_u, tv_u, final_e, return).
    """
    out = []
    nb = len(envs)
    for start in range(0, len(x0s), nb):
        chunk = x0s[start:start + nb]
        live = envs[:len(chunk)]
        obs, e_hist, u_hist, rets = [], [], [], []
        for env, x0 in zip(live, chunk):
            env.set_next_x0(x0)
            o, _ = env.reset()
            obs.append(o)
            e_hist.append([env.errors()[0]])
            u_hist.append([])
            rets.append(0.0)
        obs = np.array(obs)
        for k in range(task.steps):
            acts = act_batch(obs, k == 0)
            nxt = []
            for i, env in enumerate(live):
                o, r, term, trunc, _ = env.step(acts[i])
                assert not term and (trunc == (k == task.steps - 1)), "episode length"
                nxt.append(o)
                e_hist[i].append(env.errors()[0])
                u_hist[i].append(list(env.last_u))
                rets[i] += r
            obs = np.array(nxt)
        for x0, eh, uh, ret in zip(chunk, e_hist, u_hist, rets):
            out.append(episode_metrics(task, np.array(eh), np.array(uh), ret, x0))
    return out


def episode_metrics(task, e, u, ret, x0):
    dt = task.dt
    band = max(task.settle_fraction * abs(e[0]), task.success_floor)
    k = settled_from(np.abs(e), band)
    ts = math.inf if k is None else k * dt
    t = np.arange(len(e)) * dt
    iae = float(np.sum(0.5 * (e[1:] + e[:-1])) * dt)  # trapezoid of |e| (e >= 0 here: norms)
    after = t >= task.success_time - 1e-9
    rms_after = float(np.sqrt(np.mean(e[after] ** 2)))
    # rsddpg evaluate's tracking error: the mean ||e|| over the states with t
    # in the episode's second half [T/2, T] (1e-9 s tolerance).
    T = task.steps * dt
    half = (t >= 0.5 * T - 1e-9) & (t <= T + 1e-9)
    tracking = float(np.mean(e[half])) if np.any(half) else math.inf
    # Commands u_k held on [t_k, t_k+1): those issued at t_k >= success.time.
    ku = np.arange(len(u)) * dt >= task.success_time - 1e-9
    uw = u[ku]
    mean_abs_u = float(np.mean(np.abs(uw))) if len(uw) else math.nan
    first = int(np.argmax(ku))
    prev = u[first - 1] if first > 0 else np.zeros(u.shape[1])
    tv = float(np.sum(np.abs(np.diff(np.vstack([prev, uw]), axis=0)))) / (len(uw) * dt) if len(uw) else math.nan
    return {
        "x0": [float(v) for v in x0],
        "settling_time": ts,
        "success": bool(ts <= task.success_time + 1e-9),
        "iae": iae,
        "rms_after": rms_after,
        "tracking_error": tracking if math.isfinite(tracking) else math.inf,
        "final_error": float(e[-1]),
        "mean_abs_u": mean_abs_u,
        "tv_u": tv,
        "return": float(ret),
    }


def percentile(values, p):
    """The p-th percentile with linear interpolation between the closest
    ranks (numpy's default), +inf where the interpolation touches an infinite
    value, NaN for none: rsddpg-task's `percentile_sorted`."""
    v = sorted(float(x) for x in values)
    if not v:
        return math.nan
    pos = min(max(p / 100.0, 0.0), 1.0) * (len(v) - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    frac = pos - lo
    if lo == hi or frac == 0.0:
        return v[lo]
    if math.isinf(v[lo]) or math.isinf(v[hi]):
        return math.inf
    return v[lo] + (v[hi] - v[lo]) * frac


def summarize(runs):
    ts = np.array([r["settling_time"] for r in runs])
    fin = ts[np.isfinite(ts)]

    def pct(p):
        return percentile(ts, p)

    return {
        "runs": len(runs),
        "success": float(np.mean([r["success"] for r in runs])),
        "median_settling_time": pct(50),
        "p95_settling_time": pct(95),
        "settled_fraction": float(len(fin) / len(ts)) if len(ts) else math.nan,
        "mean_iae": float(np.mean([r["iae"] for r in runs])),
        "median_iae": float(np.median([r["iae"] for r in runs])),
        "mean_rms_after": float(np.mean([r["rms_after"] for r in runs])),
        # As rsddpg evaluate's tracking_error_median (a run without one = +inf).
        "median_tracking_error": percentile([r["tracking_error"] for r in runs], 50),
        "median_final_error": float(np.median([abs(r["final_error"]) for r in runs])),
        "mean_abs_u_after": float(np.mean([r["mean_abs_u"] for r in runs])),
        "mean_tv_u_after": float(np.mean([r["tv_u"] for r in runs])),
        "mean_return": float(np.mean([r["return"] for r in runs])),
    }


class ServoPid:
    """The repository's servo-pid baseline (controller/src/servo.rs) on the
    task's observation: e = r - theta = -obs[0]*scale0, w = obs[1]*scale1.
    A check of this environment against `rsddpg evaluate --controller
    servo-pid` (same plant, same metric), not part of the comparison."""

    def __init__(self, task, n, kp=15.5, ki=11.5, kd=0.8, c=0.05):
        self.s0 = float(task.observations[0]["scale"])
        self.s1 = float(task.observations[1]["scale"])
        self.kp, self.ki, self.kd, self.c, self.dt = kp, ki, kd, c, task.dt
        self.integral = np.zeros(n)

    def _compensate(self, v):
        # The dead-zone feedforward v + c*sign(v), 0 at v = 0.
        return v + self.c * np.sign(v)

    def __call__(self, obs, first):
        if first:
            self.integral[:] = 0.0
        n = len(obs)
        e = -obs[:, 0].astype(np.float64) * self.s0
        w = obs[:, 1].astype(np.float64) * self.s1
        integ = self.integral[:n]
        nxt = integ + e * self.dt
        raw = self._compensate(self.kp * e + self.ki * nxt - self.kd * w)
        # AntiWindup::Saturated: hold the integral whenever saturated.
        hold = np.abs(raw) > 1.0
        integ[:] = np.where(hold, integ, nxt)
        u = np.clip(self._compensate(self.kp * e + self.ki * integ - self.kd * w), -1.0, 1.0)
        return u[:, None]


def steps_per_second(task, n=3000, seed=0):
    """Random-action throughput of one env (fmugym's reset and step), steps/s."""
    env = TaskFMUEnv(task)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    t0 = time.perf_counter()
    for _ in range(n):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return n / dt
