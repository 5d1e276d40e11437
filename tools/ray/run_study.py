#!/usr/bin/env python3
"""Runs an rsddpg study on a Ray cluster: one Ray task per job.

Each job of DIR/plan.json becomes a Ray task with ``num_cpus=1`` that runs
``rsddpg study run DIR --index I`` (a complete job is skipped, a killed one
resumes from its checkpoint, a job held by another runner refuses), retried
by Ray when it fails (``--retries``). DIR must be a folder every node sees
at the same path (a shared file system), and the rsddpg binary and the FMU
must be at the same paths on every node.

    tools/ray/setup.sh                       # once: .venv-ray with pinned Ray
    .venv-ray/bin/python tools/ray/run_study.py results/studies/k-eta \\
        --rsddpg target/release/rsddpg [--address HOST:6379]

Without ``--address`` a local Ray instance is started, bound to 127.0.0.1
only (no dashboard, no usage statistics). Prints one JSON line at the end:
jobs, wall time, failures. Exits non-zero when a job failed after its
retries.
"""
import argparse
import json
import os
import subprocess
import sys
import time


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("dir", help="the study folder (with plan.json), on a shared file system")
    p.add_argument("--rsddpg", default="rsddpg", help="the rsddpg binary (same path on every node)")
    p.add_argument("--fmu", help="the .fmu (same path on every node; default: rsddpg's)")
    p.add_argument("--address", help="join this Ray cluster (default: start a local one on 127.0.0.1)")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray instance (default: all)")
    p.add_argument("--retries", type=int, default=2, help="Ray retries of a failed job (default 2)")
    p.add_argument("--index", type=int, action="append", help="run only these jobs (repeatable)")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    study = os.path.abspath(args.dir)
    with open(os.path.join(study, "plan.json")) as f:
        plan = json.load(f)
    indices = args.index if args.index else [j["index"] for j in plan["jobs"]]
    rsddpg = os.path.abspath(args.rsddpg) if os.sep in args.rsddpg else args.rsddpg
    fmu = os.path.abspath(args.fmu) if args.fmu else None

    # No usage reporting, no dashboard: a local instance talks to nobody.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    # Keep today's accelerator handling and its warning quiet (no GPUs used).
    os.environ.setdefault("RAY_ACCEL_ENV_VAR_OVERRIDE_ON_ZERO", "0")
    import ray

    t0 = time.monotonic()
    if args.address:
        ray.init(address=args.address, include_dashboard=False, log_to_driver=True)
    else:
        # "local": always a new instance, never one found on the machine.
        ray.init(
            address="local",
            num_cpus=args.num_cpus,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            log_to_driver=True,
        )
    t_init = time.monotonic() - t0

    @ray.remote(num_cpus=1, max_retries=args.retries, retry_exceptions=True)
    def run_job(index):
        cmd = [rsddpg, "study", "run", study, "--index", str(index)]
        if fmu:
            cmd += ["--fmu", fmu]
        start = time.monotonic()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if proc.returncode != 0:
            raise RuntimeError(
                f"job {index}: `{' '.join(cmd)}` exited with {proc.returncode}:\n{proc.stdout}"
            )
        return {"index": index, "seconds": time.monotonic() - start}

    t1 = time.monotonic()
    pending = {run_job.remote(i): i for i in indices}
    done, failed = [], []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            i = pending.pop(ref)
            try:
                r = ray.get(ref)
                done.append(r)
                print(f"run_study: job {i} done in {r['seconds']:.1f} s", file=sys.stderr)
            except Exception as e:  # a RayTaskError after the retries
                failed.append(i)
                print(f"run_study: job {i} FAILED: {e}", file=sys.stderr)
    t_jobs = time.monotonic() - t1
    ray.shutdown()
    print(json.dumps({
        "jobs": len(indices),
        "done": len(done),
        "failed": sorted(failed),
        "ray_init_seconds": round(t_init, 3),
        "jobs_wall_seconds": round(t_jobs, 3),
        "job_seconds": {str(r["index"]): round(r["seconds"], 3) for r in sorted(done, key=lambda r: r["index"])},
    }))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
