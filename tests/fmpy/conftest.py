"""Shared fixtures for the fmpy checks of the packaged FMU.

Run through `cargo xtask test` (which builds everything and sets the
environment), or directly with `.venv/bin/python -m pytest tests/fmpy` after
`cargo xtask fmu`. Environment:

- RSDDPG_FMU          the .fmu (default <root>/target/fmu/QuadrotorAttitude.fmu)
- RSDDPG_MODEL_TRACE  the `model_trace` reference binary (default: built on
                      demand with `cargo build --release -p rsddpg-fmu
                      --example model_trace`)
- RSDDPG_ROOT         the workspace root (default: two levels up from here)

Fixtures for new test files: `fmu_path` (str), `reference` (runs the Rust
model directly with fmpy's input/step semantics, returns a structured numpy
array shaped like `fmpy.simulate_fmu`'s result: time and the 15 outputs),
`write_input_csv`.
"""

import csv
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("RSDDPG_ROOT", pathlib.Path(__file__).resolve().parents[2]))
OUTPUTS = ["phi", "theta", "psi", "p", "q", "r", "tau_x", "tau_y", "tau_z",
           "phi_meas", "theta_meas", "psi_meas", "p_meas", "q_meas", "r_meas"]


@pytest.fixture(scope="session")
def fmu_path():
    path = pathlib.Path(os.environ.get("RSDDPG_FMU", ROOT / "target" / "fmu" / "QuadrotorAttitude.fmu"))
    if not path.exists():
        pytest.fail(f"{path} does not exist: run `cargo xtask fmu` (or `cargo xtask test`)")
    return str(path)


def _build_model_trace():
    cmd = ["cargo", "build", "--release", "-p", "rsddpg-fmu", "--example", "model_trace",
           "--message-format=json-render-diagnostics"]
    out = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        try:
            msg = json.loads(line)
        except ValueError:
            continue
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "model_trace":
            return msg["executable"]
    raise RuntimeError("cargo did not report the model_trace executable")


@pytest.fixture(scope="session")
def model_trace():
    return os.environ.get("RSDDPG_MODEL_TRACE") or _build_model_trace()


def write_input_csv_impl(path, signal):
    """Writes a structured input array (first field `time`) as CSV with
    round-trip float formatting."""
    names = signal.dtype.names
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in signal:
            w.writerow([repr(float(row[n])) for n in names])


@pytest.fixture
def write_input_csv():
    return write_input_csv_impl


@pytest.fixture
def reference(model_trace, tmp_path):
    """reference(start_values={}, input=None, output_interval=0.01,
    start_time=0.0, stop_time=10.0) -> structured array (time + 15 outputs)
    from the Rust model driven directly, as fmpy.simulate_fmu would drive
    the FMU."""
    counter = [0]

    def run(start_values=None, input=None, output_interval=0.01, start_time=0.0, stop_time=10.0):
        counter[0] += 1
        out = tmp_path / f"ref{counter[0]}.csv"
        cmd = [model_trace, "--dt", repr(output_interval), "--t-start", repr(start_time),
               "--t-end", repr(stop_time), "--out", str(out)]
        for k, v in (start_values or {}).items():
            cmd += ["--set", f"{k}={v!r}"]
        if input is not None:
            inp = tmp_path / f"in{counter[0]}.csv"
            write_input_csv_impl(inp, input)
            cmd += ["--input", str(inp)]
        subprocess.run(cmd, check=True)
        with open(out) as f:
            rows = list(csv.reader(f))
        names = rows[0]
        data = [tuple(float(x) for x in r) for r in rows[1:]]
        return np.array(data, dtype=[(n, np.float64) for n in names])

    return run
