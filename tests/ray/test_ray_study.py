"""The Ray runner (tools/ray/run_study.py) on a local Ray instance bound to
127.0.0.1: the tiny study (2 variants x 2 seeds, one job killed before)
gives run folders byte-identical to the local runner's
(`rsddpg study run DIR --jobs 1`).

Run by `cargo xtask test` with the .venv-ray python (tools/ray/setup.sh) and
RSDDPG_BIN / RSDDPG_FMU set. Without Ray this test fails: it never skips.
Writes the measured wall times to $RSDDPG_RAY_TIMING (default
target/ray-study-timing.json).
"""
import json
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
DRIVER = ROOT / "tools" / "ray" / "run_study.py"

TINY = {
    "name": "tiny",
    "preset": "rs-ddpg",
    "set": {
        "episode_steps": 50, "eval_every": 2, "eval_states": 2,
        "warmup_steps": 50, "batch_size": 16,
        "actor_hidden": [16, 16], "critic_hidden": [16, 16],
    },
    "episodes": 4,
    "seeds": [0, 1],
    "variants": [{"name": "base"}, {"name": "sharp", "set": {"k_eta": 20.0}}],
    "evaluation": {"mc_runs": 8, "mc_seed": 2027},
}


def env_path(name):
    v = os.environ.get(name)
    assert v, f"{name} is not set (run through `cargo xtask test`)"
    p = pathlib.Path(v)
    assert p.exists(), f"{name}={p} does not exist"
    return p


def run_files(study):
    runs = study / "runs"
    return {str(p.relative_to(runs)): p.read_bytes() for p in sorted(runs.rglob("*")) if p.is_file()}


def test_ray_runner_matches_the_local_runner(tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError as e:  # never a silent skip
        raise AssertionError(f"Ray is not installed in {sys.executable} (tools/ray/setup.sh): {e}")
    rsddpg, fmu = env_path("RSDDPG_BIN"), env_path("RSDDPG_FMU")
    src = tmp_path / "study.json"
    src.write_text(json.dumps(TINY))
    dirs = {}
    for name in ["local", "ray"]:
        dirs[name] = tmp_path / name
        subprocess.run([rsddpg, "study", "plan", src, "--out", dirs[name]], check=True)

    t0 = time.monotonic()
    subprocess.run([rsddpg, "study", "run", dirs["local"], "--jobs", "1", "--fmu", fmu], check=True)
    local_s = time.monotonic() - t0

    # Job 1 of the Ray study was killed after 3 episodes (a checkpoint after
    # episode 2, a stale lock): the Ray task resumes it.
    killed = subprocess.run(
        [rsddpg, "study", "run", dirs["ray"], "--index", "1", "--kill-after-episodes", "3", "--fmu", fmu],
        stderr=subprocess.PIPE, text=True,
    )
    assert killed.returncode != 0 and "simulated kill" in killed.stderr, killed.stderr
    assert (dirs["ray"] / "runs" / "sharp" / "seed0" / "study.lock").is_file()

    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, DRIVER, dirs["ray"], "--rsddpg", rsddpg, "--fmu", fmu, "--num-cpus", "2"],
        stdout=subprocess.PIPE, text=True, check=True,
    )
    ray_s = time.monotonic() - t0
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["done"] == 4 and report["failed"] == [], report

    local, remote = run_files(dirs["local"]), run_files(dirs["ray"])
    assert len(local) == 4 * 6, sorted(local)
    assert sorted(local) == sorted(remote)
    for k in local:
        assert local[k] == remote[k], f"{k} differs between the local and the Ray runner"

    # A second pass: every job is complete, Ray only dispatches skips.
    t0 = time.monotonic()
    subprocess.run(
        [sys.executable, DRIVER, dirs["ray"], "--rsddpg", rsddpg, "--fmu", fmu, "--num-cpus", "2"],
        stdout=subprocess.PIPE, check=True,
    )
    ray_skip_s = time.monotonic() - t0
    assert run_files(dirs["ray"]) == remote

    timing = {
        "jobs": 4,
        "local_jobs1_seconds": round(local_s, 2),
        "ray_total_seconds": round(ray_s, 2),
        "ray_init_seconds": report["ray_init_seconds"],
        "ray_jobs_wall_seconds": report["jobs_wall_seconds"],
        "ray_job_seconds": report["job_seconds"],
        "ray_all_skipped_total_seconds": round(ray_skip_s, 2),
        "ray_overhead_per_job_seconds": round((ray_s - local_s) / 4, 2),
    }
    out = pathlib.Path(os.environ.get("RSDDPG_RAY_TIMING", ROOT / "target" / "ray-study-timing.json"))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(timing, indent=1) + "\n")
    print(json.dumps(timing), file=sys.stderr)
