"""The packaged ServoMotor.fmu (the second plant, issue #18) in fmpy:
`fmpy validate` clean, the model description, and `simulate_fmu` with a step
input equal to the Rust harness (`rsddpg_harness::simulate`, through the
servo crate's `servo_trace` example) bit for bit, with and without sensor
noise and a load-torque step off the communication grid.

Environment (set by `cargo xtask test`; defaults otherwise):
RSDDPG_SERVO_FMU (default <root>/target/fmu/ServoMotor.fmu, made by
`cargo xtask fmu`), RSDDPG_SERVO_TRACE (the `servo_trace` example; built on
demand with `cargo build --release -p rsddpg-servo-fmu --example
servo_trace`), RSDDPG_BIN (the `rsddpg` binary, for `rsddpg simulate` without a
task; built on demand likewise), RSDDPG_ROOT.
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ROOT
from harness_compare import fmpy_input, read_csv

OUTPUTS = ["theta", "omega", "tau_motor", "theta_meas", "omega_meas"]
DT = 0.01
T_END = 2.0


@pytest.fixture(scope="session")
def servo_fmu():
    path = pathlib.Path(os.environ.get("RSDDPG_SERVO_FMU", ROOT / "target" / "fmu" / "ServoMotor.fmu"))
    if not path.exists():
        pytest.fail(f"{path} does not exist: run `cargo xtask fmu` (or `cargo xtask test`)")
    return str(path)


def _cargo_executable(args, name):
    """The executable `name` that `cargo build --release ARGS` reports."""
    cmd = ["cargo", "build", "--release", *args, "--message-format=json-render-diagnostics"]
    out = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        try:
            msg = json.loads(line)
        except ValueError:
            continue
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == name \
                and msg.get("executable"):
            return msg["executable"]
    raise RuntimeError(f"cargo did not report the {name} executable")


@pytest.fixture(scope="session")
def servo_trace():
    return os.environ.get("RSDDPG_SERVO_TRACE") or _cargo_executable(
        ["-p", "rsddpg-servo-fmu", "--example", "servo_trace"], "servo_trace")


@pytest.fixture(scope="session")
def rsddpg():
    return os.environ.get("RSDDPG_BIN") or _cargo_executable(["-p", "rsddpg", "--bin", "rsddpg"], "rsddpg")


def test_fmpy_validate_reports_no_problem(servo_fmu):
    assert validate_fmu(servo_fmu) == []


def test_model_description(servo_fmu):
    md = read_model_description(servo_fmu)
    assert md.coSimulation.modelIdentifier == "ServoMotor"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert [v.name for v in md.modelVariables if v.causality == "output"] == OUTPUTS
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["u", "tau_load"]
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert float(params["dead_zone"].max) == 0.9 and float(params["J"].start) == 4e-4


# A step of the command (one edge on the grid, a second one off it), values
# beyond the clip and inside the dead zone; a load-torque step off the grid.
ZOH = [
    ("time", "u", "tau_load"),
    (0.0, 0.0, 0.0),
    (0.1, 0.8, 0.0),
    (0.4567, 1.7, 0.0),
    (0.8, 0.03, 0.0),
    (1.2345, -0.4, 0.004),
    (1.6, 0.2, 0.004),
]

CASES = {
    "step": {},
    "noise-and-friction": {"sensor_noise_theta": 0.002, "sensor_noise_omega": 0.3,
                           "sensor_noise_seed": 11, "tau_c": 0.003, "theta0": -0.2},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_simulate_equals_the_rust_harness_bit_for_bit(servo_fmu, servo_trace, tmp_path, case):
    zoh = tmp_path / "zoh.csv"
    zoh.write_text("\n".join(",".join(repr(x) if isinstance(x, float) else x for x in r) for r in ZOH) + "\n")
    trace = tmp_path / "harness.csv"
    start = CASES[case]
    cmd = [servo_trace, "--fmu", servo_fmu, "--input", str(zoh), "--dt", repr(DT),
           "--t-end", repr(T_END), "--out", str(trace)]
    for k, v in start.items():
        cmd += ["--set", f"{k}={v!r}"]
    subprocess.run(cmd, check=True)
    names, rows = read_csv(trace)
    col = {n: i for i, n in enumerate(names)}

    res = simulate_fmu(servo_fmu, start_values=start, input=fmpy_input(zoh, DT, T_END),
                       output=OUTPUTS, output_interval=DT, stop_time=T_END)
    by_time = {float(r["time"]): r for r in res}  # fmpy adds rows at input edges
    assert len(rows) == int(round(T_END / DT)) + 1
    for r in rows:
        f = by_time[r[0]]
        for n in OUTPUTS:
            assert float(f[n]) == r[col[n]], (case, r[0], n, float(f[n]), r[col[n]])
    theta = np.array([r[col["theta"]] for r in rows])
    assert theta.max() > 0.5, "the step moved the shaft"
    if case == "step":
        # inside the dead zone (u = 0.03 from 0.8 s) the drive gives 0 V: the
        # motor torque is the back-EMF braking alone, -K^2/R omega
        i, w = names.index("tau_motor"), names.index("omega")
        inside = [r for r in rows if 0.8 < r[0] < 1.2345]
        assert inside and all(abs(r[i] + 0.02 ** 2 / 4.0 * r[w]) < 1e-15 for r in inside)


@pytest.mark.parametrize("case", sorted(CASES))
def test_rsddpg_simulate_without_a_task_equals_fmpy(servo_fmu, rsddpg, tmp_path, case):
    """`rsddpg simulate --fmu` of an FMU that is not the quadrotor, open loop
    and with no `--task`: a plain FMU simulation (issue #24's regression: it
    used to check the FMU against the built-in quadrotor task and refuse)."""
    zoh = tmp_path / "zoh.csv"
    zoh.write_text("\n".join(",".join(repr(x) if isinstance(x, float) else x for x in r) for r in ZOH) + "\n")
    trace = tmp_path / "rsddpg.csv"
    start = CASES[case]
    cmd = [rsddpg, "simulate", "--fmu", servo_fmu, "--input", str(zoh), "--dt", repr(DT),
           "--t-end", repr(T_END), "--out", str(trace)]
    for k, v in start.items():
        cmd += ["--set", f"{k}={v!r}"]
    subprocess.run(cmd, check=True, cwd=tmp_path)
    names, rows = read_csv(trace)
    col = {n: i for i, n in enumerate(names)}
    res = simulate_fmu(servo_fmu, start_values=start, input=fmpy_input(zoh, DT, T_END),
                       output=OUTPUTS, output_interval=DT, stop_time=T_END)
    by_time = {float(r["time"]): r for r in res}
    assert len(rows) == int(round(T_END / DT)) + 1
    for r in rows:
        for n in OUTPUTS:
            assert float(by_time[r[0]][n]) == r[col[n]], (case, r[0], n)
