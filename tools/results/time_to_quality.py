#!/usr/bin/env python3
"""Episodes, updates and wall time to quality of a study's runs (issue 26).

For every run folder of a study (its plan's trained jobs and external
runs), reads the learning curve (curve.csv or curve.csv.gz) and reports the
first training evaluation at which the success is at least THRESHOLD in
both loops (eval_ideal_success and eval_real_success; eval_success when the
run evaluates one loop), the gradient updates until then (the curve's
environment steps, episodes x episode_steps or its total_steps column,
/ update_every, after the warm-up), and the training's wall time per
step times those steps (from the jobs/ record beside the run's runs/
folder: the study's own, the reproduction's results/jobs/ or another
study's for an external run). Wall times from runs that shared the machine with other
work are indicative only; the episode and update counts are exact.

Usage: tools/results/time_to_quality.py results/studies/NAME [--threshold 0.99]
Prints a Markdown table.
"""
import argparse
import csv
import gzip
import io
import json
import pathlib
import statistics


def read_curve(run):
    for name, opener in (("curve.csv", open), ("curve.csv.gz", gzip.open)):
        p = run / name
        if p.exists():
            with opener(p, "rt") as f:
                return list(csv.DictReader(io.StringIO(f.read())))
    raise SystemExit(f"{run}: no curve.csv(.gz)")


def first_quality(rows, threshold):
    """The first row whose evaluation meets the threshold, or None."""
    for r in rows:
        ideal, real = r.get("eval_ideal_success", ""), r.get("eval_real_success", "")
        if ideal and real:
            ok = float(ideal) >= threshold and float(real) >= threshold
        elif r.get("eval_success"):
            ok = float(r["eval_success"]) >= threshold
        else:
            continue
        if ok:
            return r
    return None


def wall_time(record):
    if not record.exists():
        return None
    attempts = json.loads(record.read_text())["attempts"]
    return sum(a["end_unix"] - a["start_unix"] for a in attempts if a.get("end_unix"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study", type=pathlib.Path)
    ap.add_argument("--threshold", type=float, default=0.99)
    a = ap.parse_args()
    plan = json.loads((a.study / "plan.json").read_text())
    runs = []
    for job in plan["jobs"]:
        runs.append((job["variant"], job["seed"], a.study / job["run"],
                     a.study / "jobs" / job["variant"] / f"seed{job['seed']}.json"))
    for ext in plan.get("external", []):
        run = (a.study / ext["run"]).resolve()
        # <dir>/runs/<variant>/seed<k> -> <dir>/jobs/<variant>/seed<k>.json
        # (the reproduction's results/, or another study's folder)
        record = run.parents[2] / "jobs" / run.parts[-2] / f"{run.parts[-1]}.json"
        runs.append((ext["variant"], ext["seed"], run, record))
    print(f"| variant | seed | first eval ≥ {a.threshold:.0%} (both loops) | updates to it | "
          f"training wall time | est. wall time to it |")
    print("|---|---|---|---|---|---|")
    per_variant = {}
    for variant, seed, run, record in sorted(runs, key=lambda r: (r[0], r[1])):
        if not (run / "summary.json").exists():
            print(f"| {variant} | {seed} | not finished | | | |")
            continue
        cfg = json.loads((run / "config.json").read_text())
        rows = read_curve(run)
        row = first_quality(rows, a.threshold)
        ep = None if row is None else int(row["episode"])
        every = cfg.get("update_every", 1)
        wall = wall_time(record)
        # Episodes of one length, unless truncate_settled ends them early:
        # then the curve counts the steps (total_steps).
        if "total_steps" in rows[-1]:
            done = lambda r: int(r["total_steps"])
        else:
            done = lambda r: int(r["episode"]) * cfg["episode_steps"]
        upd = None if row is None else max(0, done(row) - cfg["warmup_steps"]) // every
        est = None if row is None or wall is None else wall * done(row) / done(rows[-1])
        per_variant.setdefault(variant, []).append((ep, upd, wall, est))
        fmt = lambda x, f: "never" if x is None else f.format(x)
        print(f"| {variant} | {seed} | {fmt(ep, '{}')} | {fmt(upd, '{:,}')} | "
              f"{fmt(wall, '{:.0f} s')} | {fmt(est, '{:.0f} s')} |")
    print()
    print("| variant | median first episode | median updates | median wall time | median est. time to quality |")
    print("|---|---|---|---|---|")
    for v, xs in sorted(per_variant.items()):
        def med(i):
            vals = [x[i] for x in xs if x[i] is not None]
            return statistics.median(vals) if len(vals) == len(xs) else None
        fmt = lambda x, f: "—" if x is None else f.format(x)
        print(f"| {v} | {fmt(med(0), '{:.0f}')} | {fmt(med(1), '{:,.0f}')} | "
              f"{fmt(med(2), '{:.0f} s')} | {fmt(med(3), '{:.0f} s')} |")


if __name__ == "__main__":
    main()
