#!/usr/bin/env python3
"""Issue 26's goals, seed by seed, from the study.csv files of studies.

For each variant of each study: how many seeds meet each goal against the
study's baseline row (the tuned PID, evaluated on the same starts):

  success   >= 99 %
  t_s       median settling time <= the baseline's
  tracking  steady-state tracking error <= the baseline's
  |u|       steady-state mean |u| <= 2x the baseline's + ALLOW_U
  TV(u)     steady-state total variation of u <= 2x the baseline's + ALLOW_TV
  all       every one of the above

  python3 tools/results/goals.py results/studies/gate-cp results/studies/bound-cp
  python3 tools/results/goals.py --allow-u 0.01 --allow-tv 0.01 DIR...

Prints a Markdown table. Reads only what `rsddpg study summarize` wrote.
"""
import argparse
import csv
import math
import sys
from pathlib import Path


def num(s):
    return float(s) if s not in ("", None) else math.inf


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("studies", nargs="+", type=Path)
    ap.add_argument("--allow-u", type=float, default=0.01,
                    help="absolute allowance on mean |u| (fraction of range; default 0.01)")
    ap.add_argument("--allow-tv", type=float, default=0.01,
                    help="absolute allowance on TV(u), /s (default 0.01)")
    a = ap.parse_args()
    print(f"Seeds meeting each goal (|u| <= 2x + {a.allow_u:g}, TV(u) <= 2x + {a.allow_tv:g} /s):\n")
    print("| study | variant | seeds | success ≥ 99 % | t_s ≤ PID | tracking ≤ PID | \\|u\\| | TV(u) | all |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d in a.studies:
        path = d / "study.csv"
        if not path.is_file():
            sys.exit(f"goals.py: {path} not found (run `rsddpg study summarize {d}`)")
        rows = list(csv.DictReader(open(path)))
        base = [r for r in rows if r["seed"] == ""]
        if len(base) != 1:
            sys.exit(f"goals.py: {path}: expected one baseline row, found {len(base)}")
        b = base[0]
        variants = {}
        for r in rows:
            if r["seed"] == "" or r["status"] != "complete":
                continue
            checks = [
                num(r["success"]) >= 0.99,
                num(r["settling_median"]) <= num(b["settling_median"]),
                num(r["tracking_error_median"]) <= num(b["tracking_error_median"]),
                num(r["u_mean_abs"]) <= 2 * num(b["u_mean_abs"]) + a.allow_u,
                num(r["u_tv"]) <= 2 * num(b["u_tv"]) + a.allow_tv,
            ]
            variants.setdefault(r["variant"], []).append(checks + [all(checks)])
        for v, seeds in variants.items():
            counts = [sum(c[i] for c in seeds) for i in range(6)]
            cells = " | ".join(f"{c}/{len(seeds)}" for c in counts)
            print(f"| {d.name} | {v} | {len(seeds)} | {cells} |")


if __name__ == "__main__":
    main()
