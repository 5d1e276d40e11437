#!/usr/bin/env python3
"""fmugym + Stable-Baselines3 against rsddpg on the same FMU and task file.

Both sides read one task file (default tasks/servo.json). For each learner:
- time to target: the deterministic policy is evaluated every --eval-every
  environment steps on a fixed probe set (--probe-states random starts drawn
  with --probe-seed, plus the task's nominal start); the first training wall
  time and environment step count at which the probe success reaches >= 95 %
  and 100 % are recorded, within a budget of --max-steps steps or
  --max-minutes minutes, whichever comes first ("not reached" otherwise);
- final quality: success, median/p95 settling time, tracking error (IAE) over
  --mc-runs Monte Carlo starts (drawn with --mc-seed) of the final policy and
  of the best probe policy.

SB3 trains through fmugym's FMUGym (tools/fmugym/taskenv.py) with the
algorithm's defaults. rsddpg (when --rsddpg BIN is given) runs as
`BIN train --task TASK --seed S --out DIR [--fmu FMU]` (its probe: its own periodic
evaluation in curve.csv, whose rows are timestamped as they appear) and
`BIN evaluate --task TASK --controller DIR/policy.json --runs N --json`.

Every invocation writes its sides' JSON into --out (results/fmugym by default)
and rewrites the table (table.md, comparison.json) from all the JSON files
there. Progress goes to stderr.
"""

import argparse
import copy
import csv
import datetime as _dt
import hashlib
import io
import json
import math
import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)


def log(msg):
    print(f"[{_dt.datetime.now().strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def jsonable(x):
    """JSON without NaN/inf literals: non-finite floats become strings."""
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    return x


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(jsonable(obj), f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def machine_info():
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            mem = f.readline().split(":", 1)[1].strip()
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory": mem,
        "os": platform.platform(),
        "python": platform.python_version(),
    }


def git_commit():
    try:
        out = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True, text=True)
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", "tools/fmugym", "tasks"],
                               capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + ("+dirty" if dirty else "")
    except OSError:
        return ""


def probe_set(task, n, seed):
    import numpy as np
    x0s = task.draw_x0(np.random.default_rng(seed), n).tolist()
    return x0s + [list(task.x0_nominal)]


def mc_set(task, n, seed):
    import numpy as np
    return task.draw_x0(np.random.default_rng(seed), n).tolist()


def first_reach(curve, level, key="success"):
    for row in curve:
        if row[key] is not None and row[key] >= level - 1e-12:
            return row
    return None


# --------------------------------------------------------------------------
# fmugym + SB3


def run_sb3(args, task, algo):
    import numpy as np
    import torch
    import stable_baselines3 as sb3
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.noise import NormalActionNoise
    import taskenv as T

    torch.set_num_threads(args.threads)
    probe = probe_set(task, args.probe_states, args.probe_seed)
    mc = mc_set(task, args.mc_runs, args.mc_seed)
    eval_envs = [T.TaskFMUEnv(task) for _ in range(args.eval_batch)]

    env = Monitor(T.TaskFMUEnv(task))
    kwargs = {}
    if algo == "td3" and args.td3_noise > 0:
        kwargs["action_noise"] = NormalActionNoise(mean=np.zeros(1), sigma=args.td3_noise * np.ones(1))
    cls = {"sac": SAC, "td3": TD3}[algo]
    model = cls("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0, **kwargs)
    hyper = {k: (v if isinstance(v, (int, float, str, bool, type(None))) else repr(v))
             for k, v in [("learning_rate", model.learning_rate), ("buffer_size", model.buffer_size),
                          ("learning_starts", model.learning_starts), ("batch_size", model.batch_size),
                          ("tau", model.tau), ("gamma", model.gamma), ("train_freq", repr(model.train_freq)),
                          ("gradient_steps", model.gradient_steps),
                          ("net_arch", repr(model.policy.net_arch)),
                          ("action_noise", repr(getattr(model, "action_noise", None)))]}
    if algo == "sac":
        hyper["ent_coef"] = repr(model.ent_coef)
    if algo == "td3":
        hyper["policy_delay"] = model.policy_delay
        hyper["target_policy_noise"] = model.target_policy_noise

    def policy_act(obs, first):
        a, _ = model.policy.predict(obs, deterministic=True)
        return a

    def evaluate(x0s):
        was_training = model.policy.training
        model.policy.set_training_mode(False)
        runs = T.run_episodes(task, eval_envs, policy_act, x0s)
        model.policy.set_training_mode(was_training)
        return runs

    class Probe(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t_start = None
            self.c_start = None
            self.eval_time = 0.0
            self.eval_cpu = 0.0
            self.curve = []
            self.best = None  # (key, state_dict, row)
            self.at_target = None
            self.stop_reason = None

        def _on_training_start(self):
            self.t_start = time.perf_counter()
            self.c_start = time.process_time()

        def train_cpu(self):
            return time.process_time() - self.c_start - self.eval_cpu

        def train_wall(self):
            return time.perf_counter() - self.t_start - self.eval_time

        def probe_now(self):
            t0, c0 = time.perf_counter(), time.process_time()
            runs = evaluate(probe)
            s = T.summarize(runs)
            self.eval_time += time.perf_counter() - t0
            self.eval_cpu += time.process_time() - c0
            row = {
                "steps": int(self.num_timesteps),
                "episodes": int(self.num_timesteps // task.steps),
                "train_wall_s": self.train_wall(),
                "total_wall_s": time.perf_counter() - self.t_start,
                "train_cpu_s": self.train_cpu(),
                "loadavg_1min": os.getloadavg()[0],
                "success": s["success"],
                "median_settling_time": s["median_settling_time"],
                "mean_return": s["mean_return"],
                "mean_iae": s["mean_iae"],
            }
            self.curve.append(row)
            key = (s["success"], -s["median_settling_time"], s["mean_return"])
            if self.best is None or key > self.best[0]:
                self.best = (key, copy.deepcopy(model.policy.state_dict()), row)
            if s["success"] >= 1.0 and self.at_target is None:
                self.at_target = row
            log(f"{algo} step {row['steps']:>7} ep {row['episodes']:>4} "
                f"train {row['train_wall_s']:7.1f} s (total {row['total_wall_s']:7.1f} s) "
                f"probe success {100 * s['success']:5.1f} % median t_s {s['median_settling_time']:.2f} s "
                f"return {s['mean_return']:.1f} ({self.num_timesteps / max(row['train_wall_s'], 1e-9):.0f} steps/s)")
            return s

        def _on_step(self):
            n = self.num_timesteps
            if n % args.eval_every == 0:
                s = self.probe_now()
                if args.stop_at_target and s["success"] >= 1.0:
                    self.stop_reason = "target reached (--stop-at-target)"
                    return False
            if (time.perf_counter() - self.t_start) > 60.0 * args.max_minutes:
                self.stop_reason = f"time budget {args.max_minutes} min"
                if n % args.eval_every != 0:
                    self.probe_now()
                return False
            return True

    cb = Probe()
    log(f"{algo}: training through fmugym {T_version('fmugym')} + SB3 {sb3.__version__} "
        f"(seed {args.seed}, budget {args.max_steps} steps / {args.max_minutes} min, "
        f"probe every {args.eval_every} steps on {len(probe)} states)")
    wall0 = time.perf_counter()
    model.learn(total_timesteps=args.max_steps, callback=cb, progress_bar=False)
    total_wall = time.perf_counter() - wall0
    if cb.stop_reason is None:
        cb.stop_reason = f"step budget {args.max_steps}"
        if not cb.curve or cb.curve[-1]["steps"] != model.num_timesteps:
            cb.probe_now()
    steps_done = int(model.num_timesteps)
    train_wall = cb.train_wall()
    log(f"{algo}: stopped ({cb.stop_reason}) after {steps_done} steps, train {train_wall:.1f} s, "
        f"total {total_wall:.1f} s")

    result = {
        "side": f"fmugym+sb3-{algo}",
        "algo": algo.upper(),
        "seed": args.seed,
        "hyperparameters": hyper,
        "budget": {"max_steps": args.max_steps, "max_minutes": args.max_minutes},
        "stop_reason": cb.stop_reason,
        "steps": steps_done,
        "episodes": steps_done // task.steps,
        "train_wall_s": train_wall,
        "probe_wall_s": cb.eval_time,
        "total_wall_s": total_wall,
        "train_steps_per_s": steps_done / train_wall,
        "train_cpu_s": cb.train_cpu(),
        "loadavg_during": [r["loadavg_1min"] for r in cb.curve],
        "probe": {"states": len(probe), "seed": args.probe_seed, "every_steps": args.eval_every,
                  "curve": cb.curve},
    }
    for name, level in (("to_95", 0.95), ("to_100", 1.0)):
        row = first_reach(cb.curve, level)
        result[name] = None if row is None else {
            "steps": row["steps"], "episodes": row["episodes"],
            "train_wall_s": row["train_wall_s"], "total_wall_s": row["total_wall_s"],
            "train_cpu_s": row["train_cpu_s"]}
    final_sd = copy.deepcopy(model.policy.state_dict())
    pol_dir = os.path.join(args.out, "policies")
    os.makedirs(pol_dir, exist_ok=True)
    stem = f"sb3-{algo}-s{args.seed}"
    model.save(os.path.join(pol_dir, f"{stem}-final.zip"))
    mc_results = {}
    for label, sd in (("final", final_sd), ("best_probe", cb.best[1] if cb.best else final_sd)):
        model.policy.load_state_dict(sd)
        if label == "best_probe":
            model.save(os.path.join(pol_dir, f"{stem}-best.zip"))
        log(f"{algo}: Monte Carlo of the {label} policy over {len(mc)} starts")
        t0 = time.perf_counter()
        runs = evaluate(mc)
        s = T.summarize(runs)
        s["wall_s"] = time.perf_counter() - t0
        if label == "best_probe" and cb.best:
            s["probe_row"] = cb.best[2]
        nominal = evaluate([list(task.x0_nominal)])[0]
        s["nominal"] = nominal
        mc_results[label] = s
        log(f"{algo} {label}: success {100 * s['success']:.1f} %, median t_s {s['median_settling_time']:.3f} s, "
            f"p95 {s['p95_settling_time']:.3f} s, mean IAE {s['mean_iae']:.4f} rad*s; nominal t_s "
            f"{nominal['settling_time']:.2f} s ({s['wall_s']:.0f} s)")
    result["monte_carlo"] = {"runs": len(mc), "seed": args.mc_seed, **mc_results}
    for e in eval_envs:
        e.close()
    env.close()
    return result


def T_version(dist):
    from importlib.metadata import version, PackageNotFoundError
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


# --------------------------------------------------------------------------
# the Python servo-pid (a check of the environment and the metric)


def run_pid(args, task):
    import taskenv as T
    envs = [T.TaskFMUEnv(task) for _ in range(args.eval_batch)]
    pid = T.ServoPid(task, len(envs))
    out = {"side": "servo-pid (Python, fmugym env)", "seed": None}
    for label, x0s in (("probe", probe_set(task, args.probe_states, args.probe_seed)),
                       ("monte_carlo", mc_set(task, args.mc_runs, args.mc_seed))):
        t0 = time.perf_counter()
        runs = T.run_episodes(task, envs, pid, x0s)
        s = T.summarize(runs)
        s["wall_s"] = time.perf_counter() - t0
        s["eval_steps_per_s"] = len(x0s) * task.steps / s["wall_s"]
        out[label] = s
    out["monte_carlo"]["seed"] = args.mc_seed
    out["nominal"] = T.run_episodes(task, envs[:1], T.ServoPid(task, 1), [list(task.x0_nominal)])[0]
    for e in envs:
        e.close()
    log(f"servo-pid (Python): MC success {100 * out['monte_carlo']['success']:.1f} %, median t_s "
        f"{out['monte_carlo']['median_settling_time']:.3f} s, nominal t_s {out['nominal']['settling_time']:.2f} s")
    out["random_action_steps_per_s"] = T.steps_per_second(task, n=3000, seed=0)
    log(f"fmugym env, random actions: {out['random_action_steps_per_s']:.0f} steps/s")
    return out


# --------------------------------------------------------------------------
# rsddpg through its CLI


def read_curve(path):
    try:
        with open(path) as f:
            text = f.read()
    except OSError:
        return []
    rows = list(csv.DictReader(io.StringIO(text)))
    return rows


def fnum(s):
    try:
        return float(s) if s not in (None, "") else None
    except ValueError:
        return None


def run_rsddpg(args, task):
    bin_ = os.path.abspath(args.rsddpg)
    run_dir = os.path.abspath(args.rsddpg_out or os.path.join(args.out, "runs", f"{args.rsddpg_name}-s{args.seed}"))
    result = {"side": "rsddpg", "name": args.rsddpg_name, "seed": args.seed, "binary": bin_}
    try:
        ver = subprocess.run([bin_, "--version"], capture_output=True, text=True).stdout.strip()
    except OSError as e:
        raise SystemExit(f"--rsddpg {bin_}: {e}")
    result["version"] = ver
    # The same FMU as the Python side: --fmu given to this script goes to rsddpg too.
    fmu_arg = ["--fmu", task.fmu] if args.fmu else []
    if args.rsddpg_policy:
        policy = os.path.abspath(args.rsddpg_policy)
        result["policy"] = policy
        result["trained_here"] = False
    else:
        if os.path.exists(run_dir):
            raise SystemExit(f"{run_dir} exists: remove it or give --rsddpg-out")
        os.makedirs(os.path.dirname(run_dir), exist_ok=True)
        cmd = [bin_, "train", "--task", task.path, "--seed", str(args.seed), "--out", run_dir] + fmu_arg + args.rsddpg_arg
        result["command"] = cmd
        log("rsddpg: " + " ".join(cmd))
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=sys.stderr, cwd=ROOT)
        seen = {}  # episode -> wall time its row first appeared
        curve_path = os.path.join(run_dir, "curve.csv")
        while True:
            done = proc.poll() is not None
            now = time.perf_counter() - t0
            for r in read_curve(curve_path):
                ep = int(r["episode"])
                seen.setdefault(ep, now)
            if done:
                break
            if now > 60.0 * args.max_minutes:
                log("rsddpg: time budget reached; interrupting (it stops after the episode)")
                proc.send_signal(2)
                proc.wait()
                result["stop_reason"] = f"time budget {args.max_minutes} min"
                break
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, None, 130) and proc.returncode != -2:
            raise SystemExit(f"rsddpg train exited {proc.returncode}")
        rows = read_curve(curve_path)
        for r in rows:
            seen.setdefault(int(r["episode"]), wall)
        curve = []
        for r in rows:
            s = fnum(r.get("eval_success"))
            if s is None:
                continue
            ep = int(r["episode"])
            curve.append({"episodes": ep, "steps": ep * task.steps, "total_wall_s": seen[ep],
                          "train_wall_s": seen[ep], "success": s,
                          "median_settling_time": fnum(r.get("eval_settling_time")),
                          "mean_return": fnum(r.get("eval_return"))})
        summary = {}
        try:
            with open(os.path.join(run_dir, "summary.json")) as f:
                summary = json.load(f)
        except (OSError, ValueError):
            pass
        steps = summary.get("total_steps", len(rows) * task.steps)
        result.update({
            "stop_reason": result.get("stop_reason", "episodes done"),
            "run_dir": os.path.relpath(run_dir, ROOT),
            "steps": steps, "episodes": len(rows),
            "train_wall_s": wall, "total_wall_s": wall,
            "train_steps_per_s": steps / wall if wall > 0 else None,
            "probe": {"note": "rsddpg's own periodic evaluation (curve.csv eval_success); "
                              "the wall time of a row is when it appeared in curve.csv (polled every 0.05 s), "
                              "training and its evaluations included",
                      "curve": curve},
            "summary": summary,
        })
        for name, level in (("to_95", 0.95), ("to_100", 1.0)):
            row = first_reach(curve, level)
            result[name] = None if row is None else {
                "steps": row["steps"], "episodes": row["episodes"],
                "train_wall_s": row["train_wall_s"], "total_wall_s": row["total_wall_s"]}
        policy = os.path.join(run_dir, "policy.json")
        result["policy"] = os.path.relpath(policy, ROOT)
        result["trained_here"] = True
        log(f"rsddpg: {len(rows)} episodes in {wall:.1f} s; to 95 %: {result['to_95']}; to 100 %: {result['to_100']}")
    evals = {}
    for label, controller in (("selected", policy), ("servo-pid", "servo-pid")):
        cmd = [bin_, "evaluate", "--task", task.path, "--controller", controller, "--runs", str(args.mc_runs),
               "--json"] + fmu_arg + args.rsddpg_eval_arg
        log("rsddpg: " + " ".join(cmd))
        t0 = time.perf_counter()
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=sys.stderr, text=True, cwd=ROOT)
        if p.returncode != 0:
            evals[label] = {"error": f"exit {p.returncode}", "command": cmd}
            continue
        try:
            evals[label] = {"command": cmd, "wall_s": time.perf_counter() - t0, "json": json.loads(p.stdout)}
        except ValueError as e:
            evals[label] = {"error": f"stdout is not JSON: {e}", "stdout": p.stdout[:2000], "command": cmd}
    result["evaluate"] = evals
    return result


def find_key(obj, names):
    """The first value under any of `names`, searching a JSON tree breadth-first."""
    queue = [obj]
    while queue:
        cur = queue.pop(0)
        if isinstance(cur, dict):
            for n in names:
                if n in cur and isinstance(cur[n], (int, float, str)):
                    return cur[n]
            queue.extend(cur.values())
        elif isinstance(cur, list):
            queue.extend(cur)
    return None


# --------------------------------------------------------------------------
# the table


def fmt(x, spec="{:.2f}", none="–"):
    if x is None:
        return none
    if isinstance(x, str):
        try:
            x = float(x)
        except ValueError:
            return x
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return spec.format(x)


def reach_cell(r, key):
    if r is None:
        return "not reached"
    cpu = f" (CPU {fmt(r['train_cpu_s'], '{:.0f}')} s)" if r.get("train_cpu_s") is not None else ""
    spec = '{:.1f}' if r[key] is not None and r[key] < 10 else '{:.0f}'
    return f"{fmt(r[key], spec)} s{cpu}"


def write_table(out_dir, task, meta):
    files = sorted(f for f in os.listdir(out_dir) if f.endswith(".json") and f != "comparison.json")
    sides = []
    for f in files:
        with open(os.path.join(out_dir, f)) as fh:
            sides.append((f, json.load(fh)))
    lines = [
        f"# fmugym + Stable-Baselines3 vs rsddpg: {task.name}",
        "",
        f"Task file `{os.path.relpath(task.path, ROOT)}`; written by `tools/fmugym/compare.py` "
        f"(`tools/fmugym/run.sh`) from the JSON files in this folder. Time to target: the first training wall "
        f"time / environment steps at which the deterministic policy's success on the probe set (20 random starts "
        f"+ the nominal) reaches the level; SB3's probe time is excluded, rsddpg's own evaluations are included. "
        f"Final quality: Monte Carlo over the task's full initial-state and setpoint ranges. Tracking error: the "
        f"mean ‖e‖ over the episode's second half, median over the starts (rsddpg evaluate's "
        f"`tracking_error_median`, computed the same way on the Python side; rad).",
        "",
        "| learner | seed | time to 95 % | steps to 95 % | time to 100 % | steps to 100 % | trained steps (wall) "
        "| train steps/s | MC runs | MC success | median t_s | p95 t_s | tracking error | nominal t_s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for f, s in sides:
        side = s.get("side", f)
        if side.startswith("fmugym+sb3"):
            for label in ("final", "best_probe"):
                mc = s["monte_carlo"][label]
                lines.append(
                    f"| fmugym + SB3 {s['algo']} ({label.replace('_', ' ')}) | {s['seed']} | "
                    f"{reach_cell(s['to_95'], 'train_wall_s')} | {fmt(s['to_95'] and s['to_95']['steps'], '{:d}', 'not reached')} | "
                    f"{reach_cell(s['to_100'], 'train_wall_s')} | {fmt(s['to_100'] and s['to_100']['steps'], '{:d}', 'not reached')} | "
                    f"{s['steps']} ({fmt(s['train_wall_s'], '{:.0f}')} s) | {fmt(s['train_steps_per_s'], '{:.0f}')} | "
                    f"{mc['runs']} | {fmt(100 * mc['success'], '{:.1f}')} % | {fmt(mc['median_settling_time'], '{:.3f}')} s | "
                    f"{fmt(mc['p95_settling_time'], '{:.3f}')} s | {fmt(mc.get('median_tracking_error'), '{:.2e}')} | "
                    f"{fmt(mc['nominal']['settling_time'], '{:.2f}')} s |")
            la = s.get("loadavg_during") or []
            load = f"; 1-min load average during training {min(la):.1f}–{max(la):.1f} on {s['meta']['machine']['cores']} cores" if la else ""
            notes.append(f"- `{f}`: {s['algo']} stopped by {s['stop_reason']}; train CPU time "
                         f"{fmt(s.get('train_cpu_s'), '{:.0f}')} s of {fmt(s['train_wall_s'], '{:.0f}')} s wall "
                         f"({fmt(s['steps'] / s['train_cpu_s'] if s.get('train_cpu_s') else None, '{:.0f}')} steps per CPU second){load}; SB3 defaults "
                         f"({', '.join(f'{k}={v}' for k, v in s['hyperparameters'].items())}).")
        elif side == "rsddpg":
            ev = s.get("evaluate", {})
            for label in ("selected", "servo-pid"):
                if label == "servo-pid" and s.get("name", "rsddpg") != "rsddpg":
                    continue  # the baseline's row comes once, from the primary rsddpg side
                e = ev.get(label, {})
                j = e.get("json")
                succ = find_key(j, ["success", "success_rate"]) if j else None
                med = find_key(j, ["median_settling_time", "settling_time_median", "median_ts"]) if j else None
                p95 = find_key(j, ["p95_settling_time", "settling_time_p95", "p95_ts"]) if j else None
                iae = find_key(j, ["tracking_error_median"]) if j else None
                nom = None
                if j and isinstance(j, dict) and isinstance(j.get("nominal"), dict):
                    nom = find_key(j["nominal"], ["settling_time", "median_settling_time"])
                succ_cell = "error" if "error" in e else fmt(succ if succ is None else 100 * float(succ), "{:.1f}") + " %"
                if label == "selected":
                    lines.append(
                        f"| {s.get('name', 'rsddpg')} (selected) | {s['seed']} | {reach_cell(s.get('to_95'), 'total_wall_s')} | "
                        f"{fmt(s.get('to_95') and s['to_95']['steps'], '{:d}', 'not reached')} | "
                        f"{reach_cell(s.get('to_100'), 'total_wall_s')} | "
                        f"{fmt(s.get('to_100') and s['to_100']['steps'], '{:d}', 'not reached')} | "
                        f"{s.get('steps', '–')} ({fmt(s.get('train_wall_s'), '{:.0f}')} s) | "
                        f"{fmt(s.get('train_steps_per_s'), '{:.0f}')} | {args_runs(j)} | {succ_cell} | "
                        f"{fmt(med, '{:.3f}')} s | {fmt(p95, '{:.3f}')} s | {fmt(iae, '{:.2e}')} | {fmt(nom)} s |")
                else:
                    lines.append(
                        f"| servo-pid (rsddpg evaluate) | – | – | – | – | – | – | – | {args_runs(j)} | {succ_cell} | "
                        f"{fmt(med, '{:.3f}')} s | {fmt(p95, '{:.3f}')} s | {fmt(iae, '{:.2e}')} | {fmt(nom)} s |")
            notes.append(f"- `{f}`: rsddpg {s.get('version', '')}, {s.get('stop_reason', '')}; the evaluate "
                         f"JSON is kept whole in the file (the table reads its success / settling / tracking_error_median keys).")
        elif side.startswith("servo-pid"):
            mc = s["monte_carlo"]
            lines.append(
                f"| servo-pid (Python, same fmugym env) | – | – | – | – | – | – | – | {mc['runs']} | "
                f"{fmt(100 * mc['success'], '{:.1f}')} % | {fmt(mc['median_settling_time'], '{:.3f}')} s | "
                f"{fmt(mc['p95_settling_time'], '{:.3f}')} s | {fmt(mc.get('median_tracking_error'), '{:.2e}')} | "
                f"{fmt(s['nominal']['settling_time'])} s |")
            notes.append(f"- `{f}`: the repository's servo-pid law re-implemented in Python on the same fmugym "
                         f"environment: a check of the environment and the metric (not a learner). The fmugym "
                         f"environment alone, random actions: {fmt(s['random_action_steps_per_s'], '{:.0f}')} steps/s.")
    lines += ["", "Notes:"] + notes
    lines += ["", "Runs (each side's own record):"]
    seen = set()
    for f, s in sides:
        m = s.get("meta", {})
        la = m.get("loadavg_at_start")
        lines.append(f"- `{f}`: {m.get('date', '?')}, git {m.get('git', '?')}, FMU sha256 "
                     f"{str(m.get('fmu_sha256', '?'))[:16]}…, torch threads {m.get('torch_threads', '?')}, "
                     f"load average at start {', '.join(f'{x:.1f}' for x in la) if la else '?'}; "
                     f"command `{' '.join(os.path.basename(c) if i == 0 else c for i, c in enumerate(m.get('command', [])))}`")
        for key, title in (("versions", "Packages"), ("machine", "Machine")):
            v = m.get(key)
            if isinstance(v, dict):
                line = f"{title}: " + ", ".join(f"{k} {x}" for k, x in v.items())
                if line not in seen:
                    seen.add(line)
                    lines.append(f"- {line}")
    with open(os.path.join(out_dir, "table.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    write_json(os.path.join(out_dir, "comparison.json"), {"meta": meta, "sides": {f: s for f, s in sides}})
    return "\n".join(lines)


def args_runs(j):
    r = find_key(j, ["runs", "n_runs"]) if j else None
    return "–" if r is None else str(r)


# --------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default=os.path.join(ROOT, "tasks", "servo.json"))
    ap.add_argument("--fmu", help="the .fmu [default: the task file's `fmu`, relative to it]")
    ap.add_argument("--algo", default="sac", help="SB3 algorithms, comma-separated: sac, td3, or none")
    ap.add_argument("--td3-noise", type=float, default=0.1,
                    help="TD3's Gaussian action-noise sigma (SB3's default is no noise; its docs' example uses 0.1); "
                         "0 for SB3's bare default")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=200_000)
    ap.add_argument("--max-minutes", type=float, default=40.0)
    ap.add_argument("--eval-every", type=int, default=3000, help="probe every N env steps (SB3)")
    ap.add_argument("--probe-states", type=int, default=20)
    ap.add_argument("--probe-seed", type=int, default=12345)
    ap.add_argument("--mc-runs", type=int, default=1000)
    ap.add_argument("--mc-seed", type=int, default=2024)
    ap.add_argument("--eval-batch", type=int, default=25, help="evaluation episodes run in lockstep")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--stop-at-target", action="store_true", help="stop SB3 at the first 100 %% probe")
    ap.add_argument("--pid", action="store_true", help="also evaluate the Python servo-pid on the fmugym env")
    ap.add_argument("--rsddpg", metavar="BIN", help="the rsddpg binary: also train and evaluate rsddpg")
    ap.add_argument("--rsddpg-name", default="rsddpg",
                    help="the rsddpg side's name: its JSON file (NAME-s<seed>.json), run folder and table row "
                         "(e.g. a second rsddpg run with other --rsddpg-arg)")
    ap.add_argument("--rsddpg-policy", help="evaluate this rsddpg policy instead of training one")
    ap.add_argument("--rsddpg-out", help="rsddpg's run folder [default: OUT/runs/rsddpg-s<seed>]")
    ap.add_argument("--rsddpg-arg", action="append", default=[], help="extra argument for rsddpg train (repeatable)")
    ap.add_argument("--rsddpg-eval-arg", action="append", default=[],
                    help="extra argument for rsddpg evaluate (repeatable)")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "fmugym"))
    ap.add_argument("--table-only", action="store_true", help="only rewrite table.md from the JSON files in --out")
    args = ap.parse_args()

    import taskenv as T
    task = T.Task(args.task, fmu_override=args.fmu)
    if not os.path.isfile(task.fmu):
        raise SystemExit(f"{task.fmu}: no such FMU (build it with `cargo xtask fmu`, or give --fmu)")
    args.out = os.path.abspath(args.out)
    os.makedirs(args.out, exist_ok=True)
    versions = {d: T_version(d) for d in ("fmugym", "stable-baselines3", "torch", "numpy", "gymnasium", "fmpy")}
    meta = {
        "date": _dt.datetime.now().isoformat(timespec="seconds"),
        "git": git_commit(),
        "task": os.path.relpath(task.path, ROOT),
        "fmu": task.fmu,
        "fmu_sha256": sha256(task.fmu),
        "torch_threads": args.threads,
        "versions": versions,
        "machine": machine_info(),
        "command": sys.argv,
        "loadavg_at_start": list(os.getloadavg()),
    }
    if args.table_only:
        print(write_table(args.out, task, meta))
        return
    log(f"task {task.name}: {task.fmu} (sha256 {meta['fmu_sha256'][:12]}), {task.steps} steps of {task.dt} s; "
        f"x0 {task.x0_names} in {task.x0_ranges}")
    if args.pid:
        r = run_pid(args, task)
        r["meta"] = meta
        write_json(os.path.join(args.out, "servo-pid-python.json"), r)
    for algo in [a.strip().lower() for a in args.algo.split(",") if a.strip() and a.strip() != "none"]:
        if algo not in ("sac", "td3"):
            raise SystemExit(f"--algo {algo}: sac or td3")
        r = run_sb3(args, task, algo)
        r["meta"] = meta
        write_json(os.path.join(args.out, f"sb3-{algo}-s{args.seed}.json"), r)
    if args.rsddpg:
        r = run_rsddpg(args, task)
        r["meta"] = meta
        write_json(os.path.join(args.out, f"{args.rsddpg_name}-s{args.seed}.json"), r)
    table = write_table(args.out, task, meta)
    print(table)


if __name__ == "__main__":
    main()
