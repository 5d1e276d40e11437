"""Support script (not a pytest module) for tests/tests/fmi3_vs_fmpy.rs:
simulates each case with fmpy.simulate_fmu (FMI 3.0 Co-Simulation, no event
mode, no early return: what the Rust importer does) and compares it with
the trace `rsddpg simulate` wrote for the same case.

Case: {"name", "fmu", "start_values": {name: number}, "dt", "t_end",
"harness": trace CSV}; a start value may name an array element (`x[2]`). An FMI 3.0 array output `x` is fmpy's one column of
arrays and the harness's columns `x[1]`, `x[2]`, ... (row-major, 1-based).
Numbers must agree bit for bit (every numeric output, every row, the same
time stamps); String and Binary outputs are not compared (fmpy does not
record them).

Prints one JSON line per case; exits 1 if any case differs.
"""

import csv
import json
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def run_case(case):
    md = read_model_description(case["fmu"])
    numeric = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32",
               "UInt32", "Int64", "UInt64", "Boolean", "Enumeration")
    outputs, seen = [], set()
    for v in md.modelVariables:
        # An <Alias> is fmpy's variable of its own with its original's value
        # reference: compared once, under the original's name.
        if v.causality == "output" and v.type in numeric and v.valueReference not in seen:
            seen.add(v.valueReference)
            outputs.append(v)
    by_name = {v.name: v for v in md.modelVariables}

    def typed(t, v):
        return bool(v) if t == "Boolean" else (float(v) if t.startswith("Float") else int(v))

    start_values = {}
    for k, v in case["start_values"].items():
        if k in by_name:
            start_values[k] = typed(by_name[k].type, v)
            continue
        # An array element, x[i] or A[i,j] (1-based): the whole array, its
        # declared start with this element changed.
        base, idx = k[:-1].split("[")
        var = by_name[base]
        arr = start_values.get(base)
        if arr is None:
            arr = np.array([typed(var.type, x) for x in var.start.split()]).reshape(var.shape)
        arr[tuple(int(i) - 1 for i in idx.split(","))] = typed(var.type, v)
        start_values[base] = arr
    res = simulate_fmu(
        case["fmu"],
        fmi_type="CoSimulation",
        start_values=start_values,
        output=[v.name for v in outputs],
        output_interval=case["dt"],
        stop_time=case["t_end"],
    )
    names, rows = read_csv(case["harness"])
    col = {n: i for i, n in enumerate(names)}
    report = {"name": case["name"], "rows": len(rows), "fmpy_rows": len(res)}
    problems = []
    if len(rows) != len(res):
        problems.append(f"{len(rows)} harness rows, {len(res)} fmpy rows")
    times = [float(r[0]) for r in rows]
    if len(rows) == len(res) and any(a != float(b) for a, b in zip(times, res["time"])):
        problems.append("the time stamps differ")
    compared = 0
    for v in outputs:
        data = res[v.name]
        flat = data.reshape(len(res), -1) if data.ndim > 1 else data.reshape(len(res), 1)
        if flat.shape[1] == 1 and v.name in col:
            cols = [v.name]
        else:
            cols = [n for n in names if n.startswith(v.name + "[")]
        if len(cols) != flat.shape[1]:
            problems.append(f"{v.name}: {flat.shape[1]} fmpy values, harness columns {cols}")
            continue
        for j, c in enumerate(cols):
            for k in range(min(len(rows), len(res))):
                x = float(rows[k][col[c]])
                y = float(flat[k, j])
                if not (x == y or (np.isnan(x) and np.isnan(y))):
                    problems.append(f"{c} at t = {times[k]}: harness {x!r}, fmpy {y!r}")
                    break
            compared += 1
    report["columns_compared"] = compared
    report["problems"] = problems[:10]
    report["ok"] = not problems and compared > 0 and len(rows) > 1
    return report


def main():
    cases = json.load(open(sys.argv[1]))
    ok = True
    for case in cases:
        rep = run_case(case)
        print(json.dumps(rep), flush=True)
        ok = ok and rep["ok"]
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
