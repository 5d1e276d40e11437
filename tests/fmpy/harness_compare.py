"""Support script (not a pytest module) for tests/tests/harness_vs_fmpy.rs:
runs fmpy.simulate_fmu for each case of a JSON case file and compares it
with the trace the Rust harness wrote for the same case.

Case: {"name", "fmu", "start_values": {name: number}, "input": ZOH CSV or
null, "dt", "t_end", "harness": trace CSV}. The ZOH table (each row held
until the next) becomes fmpy's input by repeating each edge's time stamp
(fmpy interpolates linearly; a repeated time stamp is a step).

Prints one JSON line per case: rows compared, max abs difference per output;
exits 1 if any case differs by more than the tolerance or its grid rows do
not line up.
"""

import csv
import json
import math
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def fmpy_input(path, dt, t_end):
    """The ZOH table as fmpy input: each edge's time stamp repeated (a step),
    plus a sample at every communication point k * dt. The extra samples do
    not change the signal (it is constant between edges); they make fmpy's
    linear interpolation exact: between two samples it computes w0*v0 +
    w1*v1, which for v0 == v1 can be an ulp off v0 (and a 1e-17 change of
    the torque grows to ~1e-12 over a tumbling 10 s run); at a sample time
    it takes the sample itself."""
    names, rows = read_csv(path)
    edges = [r[0] for r in rows]

    def zoh(t):
        i = 0
        for j, e in enumerate(edges):
            if e <= t or math.isclose(e, t):
                i = j
        return rows[i][1:]

    out = []
    for i, r in enumerate(rows):
        if i > 0:
            out.append(tuple([r[0]] + rows[i - 1][1:]))
        out.append(tuple(r))
    n = int(round(t_end / dt))
    for k in range(n + 1):
        t = k * dt
        if not any(math.isclose(t, e) or t == e for e in edges):
            out.append(tuple([t] + zoh(t)))
    out.sort(key=lambda r: r[0])  # stable: an edge's two rows keep their order
    return np.array(out, dtype=[(n, np.float64) for n in names])


def run_case(case, tol):
    md = read_model_description(case["fmu"])
    types = {v.name: v.type for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    start_values = {}
    for k, v in case["start_values"].items():
        start_values[k] = int(v) if types[k] in ("Integer", "Enumeration") else (
            bool(v) if types[k] == "Boolean" else float(v))
    res = simulate_fmu(
        case["fmu"],
        start_values=start_values,
        input=fmpy_input(case["input"], case["dt"], case["t_end"]) if case["input"] else None,
        output=outputs,
        output_interval=case["dt"],
        stop_time=case["t_end"],
    )
    names, rows = read_csv(case["harness"])
    col = {n: i for i, n in enumerate(names)}
    harness_t = [r[0] for r in rows]
    # fmpy also records a row at every input edge: keep the grid rows, which
    # both tools compute as k * dt.
    by_time = {}
    for r in res:
        by_time[float(r["time"])] = r  # the last row at a time stamp
    missing = [t for t in harness_t if t not in by_time]
    report = {"name": case["name"], "rows": len(rows), "fmpy_rows": len(res), "missing": len(missing)}
    worst = {}
    for n in outputs:
        d = 0.0
        for r in rows:
            f = by_time.get(r[0])
            if f is None:
                continue
            x, y = r[col[n]], float(f[n])
            if math.isnan(x) or math.isnan(y):
                d = math.inf
            else:
                d = max(d, abs(x - y))
        worst[n] = d
    report["max_abs_diff"] = worst
    report["ok"] = not missing and all(d <= tol for d in worst.values()) and len(rows) > 1
    return report


def main():
    cases = json.load(open(sys.argv[1]))
    tol = float(sys.argv[2]) if len(sys.argv) > 2 else 1e-12
    ok = True
    for case in cases:
        rep = run_case(case, tol)
        print(json.dumps(rep), flush=True)
        ok = ok and rep["ok"]
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
