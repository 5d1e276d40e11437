"""The RsddpgController FMU (issue #11) in other tools.

- fmpy validate: no problems (template, pd, cascade, policy exports);
- the FMU's outputs on a grid of inputs equal the controller crate's
  `Controller::act` bit for bit (reference: the `act_grid` example);
- bad input: NaN inputs → fmi2Error, recovery after a good SetReal; a missing
  or malformed resources/policy.json → fmi2Instantiate returns NULL, the
  reason logged; FMU state get/set/serialise;
- the closed loop as an SSP in fmpy's `simulate_ssp` and in OSP libcosim
  (libcosimpy) from the nominal state equals `rsddpg simulate --controller …
  --controller-delay 1` (fill `zero` for fmpy, `initial` for libcosim) to
  ≤ 1e-12, and PD and the cascade settle;
- a policy with a task io (issue #18: the servo-like fixture of
  `rsddpg_fixtures::servo_io_policy`, an identity and an asymmetric
  range with a trim): fmpy validate clean, the variable table is the io's,
  and stepped once per point (setting the tunable setpoint too) it equals
  `Policy::act_raw` bit for bit (`act_grid --raw`);
- a policy with action history (issue #17: history 2, built here at random):
  the FMU stepped once per communication point equals `Controller::act`
  called once per step, and the closed loop in both masters equals `rsddpg
  simulate` bit for bit, in the ideal plant and (when the plant has them)
  with the deployment parameters (10 ms dead time + the master's 10 ms,
  30 ms lag, 0.2° / 0.01 rad/s sensor noise);
- the reproduction's selected policy (`results/rs-ddpg-policy.json`, or
  RSDDPG_SAVED_POLICY), trained for the real loop, in the deployment loop
  in both masters: bit for bit `rsddpg simulate`, and it settles from the
  nominal state (skipped for a policy trained in the ideal loop).

Environment (set by `cargo xtask test`; built on demand otherwise):
RSDDPG_CONTROLLER_FMU (the template .fmu), RSDDPG_BIN (the `rsddpg` binary),
RSDDPG_ACT_GRID (the act_grid example), plus conftest's RSDDPG_FMU / RSDDPG_ROOT;
RSDDPG_SAVED_POLICY (optional: another policy file as the saved policy).
"""

import json
import math
import os
import pathlib
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from conftest import ROOT

NOMINAL = {  # SPEC §4 nominal state: (30°, −20°, 45°, 0, 0, 0)
    "phi0": math.radians(30.0),
    "theta0": math.radians(-20.0),
    "psi0": math.radians(45.0),
}
OBS = ["phi", "theta", "psi", "p", "q", "r"]
CMD = ["u_x", "u_y", "u_z"]
PLANT_Y_VR = list(range(6, 12))  # QuadrotorAttitude: phi..r
PLANT_U_VR = [0, 1, 2]  # QuadrotorAttitude: u_x..u_z
CTRL_U_VR = [6, 7, 8]  # RsddpgController: u_x..u_z
# The reproduction's selected rs-ddpg policy (RSDDPG_SAVED_POLICY: another
# policy file in its place, e.g. a study's run).
SAVED_POLICY = pathlib.Path(os.environ.get("RSDDPG_SAVED_POLICY", ROOT / "results" / "rs-ddpg-policy.json"))
TOL = 1e-12  # the bar; measured: 0 (bit for bit) on the constant grid


def _cargo_artifact(args, name):
    cmd = ["cargo", "build", "--release", *args, "--message-format=json-render-diagnostics"]
    out = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        try:
            msg = json.loads(line)
        except ValueError:
            continue
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == name and msg.get("executable"):
            return msg["executable"]
    raise RuntimeError(f"cargo did not report {name}")


@pytest.fixture(scope="session")
def rsddpg():
    return os.environ.get("RSDDPG_BIN") or _cargo_artifact(["-p", "rsddpg", "--bin", "rsddpg"], "rsddpg")


@pytest.fixture(scope="session")
def act_grid():
    return os.environ.get("RSDDPG_ACT_GRID") or _cargo_artifact(
        ["-p", "rsddpg-controller-fmu", "--example", "act_grid"], "act_grid")


@pytest.fixture(scope="session")
def template():
    path = pathlib.Path(os.environ.get("RSDDPG_CONTROLLER_FMU",
                                       ROOT / "target" / "fmu" / "RsddpgController.fmu"))
    if not path.exists():
        pytest.fail(f"{path} does not exist: run `cargo xtask fmu` (or `cargo xtask test`)")
    return path


@pytest.fixture(scope="session")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("controller_fmu")


@pytest.fixture(scope="session")
def tiny_policy(workdir):
    """A small random policy (6 → 8 relu → 3 tanh), format /1."""
    rng = np.random.default_rng(11)

    def layer(i, o, act):
        return {"inputs": i, "outputs": o, "activation": act,
                "weights": [float(np.float32(x)) for x in rng.normal(0, 0.8, i * o)],
                "bias": [float(np.float32(x)) for x in rng.normal(0, 0.1, o)]}

    path = workdir / "tiny-policy.json"
    path.write_text(json.dumps({
        "format": "rsddpg-policy/1",
        "obs_scale": [0.5235987755982988, 0.5235987755982988, 0.7853981633974483, 1.0, 1.0, 1.0],
        "layers": [layer(6, 8, "relu"), layer(8, 3, "tanh")],
        "meta": {"preset": "tiny-random"},
    }))
    return path


@pytest.fixture(scope="session")
def history_policy(workdir):
    """A small random policy with action history 2 (12 → 16 relu → 3, the
    subtract correction, tanh), format /2: the input is the scaled
    observation followed by the last two commands."""
    rng = np.random.default_rng(17)

    def layer(i, o, act, sd):
        return {"inputs": i, "outputs": o, "activation": act,
                "weights": [float(np.float32(x)) for x in rng.normal(0, sd, i * o)],
                "bias": [float(np.float32(x)) for x in rng.normal(0, 0.1, o)]}

    path = workdir / "history-policy.json"
    path.write_text(json.dumps({
        "format": "rsddpg-policy/2",
        "obs_scale": [0.5235987755982988, 0.5235987755982988, 0.7853981633974483, 1.0, 1.0, 1.0],
        "layers": [layer(12, 16, "relu", 0.6), layer(16, 3, "linear", 0.6)],
        "actor_zero": {"form": "subtract", "x_ref": [0.0] * 12, "activation": "tanh"},
        "history": 2,
        "meta": {"preset": "history-random"},
    }))
    return path


def servo_io_policy(rng, trim, history):
    """The policy of `rsddpg_fixtures::servo_io_policy` (the same fixed
    weights): inputs theta_meas (minus the setpoint theta_ref, start 1,
    wrapped) and omega_meas, output u over `rng` about `trim`."""
    def w(n, s, k):
        return [float(np.float32((((i * 7919 + k) % 23) / np.float32(11.5) - 1) * np.float32(s)))
                for i in range(n)]

    inputs = 2 + history
    return {
        "format": "rsddpg-policy/2",
        "obs_scale": [1.0, 10.0],
        "layers": [
            {"inputs": inputs, "outputs": 5, "activation": "relu", "weights": w(5 * inputs, 1.1, 3),
             "bias": w(5, 0.2, 5)},
            {"inputs": 5, "outputs": 1, "activation": "linear", "weights": w(5, 1.7, 11), "bias": w(1, 0.3, 2)},
        ],
        "actor_zero": {"form": "subtract", "x_ref": [0.0] * inputs, "activation": "tanh"},
        "history": history,
        "io": {
            "inputs": [{"name": "theta_meas", "plant": "theta_meas", "setpoint": 0, "wrap": True},
                       {"name": "omega_meas", "plant": "omega_meas"}],
            "setpoints": [{"name": "theta_ref", "start": 1.0}],
            "outputs": [{"name": "u", "range": list(rng), "trim": trim}],
        },
        "meta": {"preset": "servo-io-fixture"},
    }


@pytest.fixture(scope="session")
def io_policies(workdir):
    """Two servo-like io policies: the identity map, and an asymmetric range
    with a trim and an action history of 2."""
    out = {}
    for name, (rng, trim, k) in {"servo-io": ((-1.0, 1.0), 0.0, 0),
                                 "servo-io-trim": ((-2.0, 6.0), 0.5, 2)}.items():
        path = workdir / f"{name}.json"
        path.write_text(json.dumps(servo_io_policy(rng, trim, k)))
        out[name] = path
    return out


@pytest.fixture(scope="session")
def policies(tiny_policy, history_policy, io_policies):
    return {"tiny-policy": tiny_policy, "history-policy": history_policy, **io_policies}


def controller_spec(name, policies):
    return {"pd": "pd", "cascade": "cascade", "saved-policy": str(SAVED_POLICY),
            "tiny-policy": str(policies["tiny-policy"]),
            "history-policy": str(policies["history-policy"]),
            "servo-io": str(policies["servo-io"]),
            "servo-io-trim": str(policies["servo-io-trim"])}[name]


@pytest.fixture(scope="session")
def export(rsddpg, template, workdir):
    """export(spec) -> path of an exported RsddpgController.fmu (cached)."""
    cache = {}

    def run(spec):
        if spec not in cache:
            out = workdir / f"ctrl-{len(cache)}.fmu"
            subprocess.run([rsddpg, "export-fmu", "--controller", spec, "--controller-template",
                            str(template), "--out", str(out)], check=True)
            cache[spec] = out
        return cache[spec]

    return run


class Slave:
    """An instantiated, initialised controller FMU (fmpy's FMU2Slave)."""

    def __init__(self, path, unzip_to):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(path), unzipdir=str(unzip_to))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="c")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def act(self, y):
        self.fmu.setReal([self.vr[n] for n in OBS], [float(x) for x in y])
        return self.fmu.getReal([self.vr[n] for n in CMD])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def input_grid():
    """Zeros, each axis alone, saturating values and random states."""
    rng = np.random.default_rng(7)
    rows = [np.zeros(6)]
    for i in range(6):
        for v in (-2.0, -0.3, 1e-9, 0.3, 2.0):
            r = np.zeros(6)
            r[i] = v
            rows.append(r)
    c = np.array([0.5236, 0.5236, 0.7854, 1, 1, 1])
    rows += list(c * rng.uniform(-1, 1, (150, 6)))
    rows += list(4 * c * rng.uniform(-1, 1, (50, 6)))
    return np.array(rows)


def act_reference(act_grid, spec, grid):
    text = "\n".join(",".join(repr(float(x)) for x in row) for row in grid) + "\n"
    out = subprocess.run([act_grid, spec], input=text, check=True, stdout=subprocess.PIPE, text=True).stdout
    return np.array([[float(x) for x in line.split(",")] for line in out.splitlines()])


# ----- the FMU itself ---------------------------------------------------------

@pytest.mark.parametrize("name", ["template", "pd", "cascade", "saved-policy", "tiny-policy", "history-policy",
                                  "servo-io", "servo-io-trim"])
def test_fmpy_validate_no_problems(name, template, export, policies):
    from fmpy.validation import validate_fmu
    path = template if name == "template" else export(controller_spec(name, policies))
    assert validate_fmu(str(path)) == []


def has_history(spec):
    """Whether a controller spec is a policy file with action history: its
    command depends on the commands before, so the FMU must step between
    the points (a built-in law or a history-free policy is a pure map)."""
    path = pathlib.Path(spec)
    return path.suffix == ".json" and path.is_file() and \
        json.loads(path.read_text()).get("history", 0) > 0


def fmu_outputs(fmu_path, grid, workdir, stepped):
    """The FMU's commands for the rows of `grid`, read after each row is
    set; with `stepped` the FMU then steps (the held command pushed into
    its history), as act_grid calls Controller::act once per row."""
    s = Slave(fmu_path, workdir)
    try:
        got = []
        for k, y in enumerate(grid):
            got.append(s.act(y))
            if stepped:
                s.fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
                # after the step the outputs still hold the command (a Jacobi read)
                assert s.fmu.getReal([s.vr[n] for n in CMD]) == got[-1]
        return np.array(got)
    finally:
        s.close()


@pytest.mark.parametrize("name", ["pd", "cascade", "saved-policy", "tiny-policy", "history-policy"])
def test_outputs_equal_controller_act_bit_for_bit(name, export, act_grid, policies, tmp_path):
    """act_grid calls Controller::act once per row (a policy's history
    advancing); the FMU gets y_k, is read, and steps when the policy has
    history. The saved policy has history once it was trained for the real
    loop (issue 17)."""
    spec = controller_spec(name, policies)
    grid = input_grid()
    ref = act_reference(act_grid, spec, grid)
    stepped = has_history(spec)
    got = fmu_outputs(export(spec), grid, tmp_path / "x", stepped)
    assert got.shape == ref.shape == (len(grid), 3)
    mismatch = np.nonzero((got != ref).any(axis=1))[0]
    assert mismatch.size == 0, f"rows {mismatch[:5]}: FMU {got[mismatch[:1]]} vs act {ref[mismatch[:1]]}"
    if stepped:
        # the history matters: without steps (history stays 0) the commands differ
        frozen = fmu_outputs(export(spec), grid, tmp_path / "y", False)
        assert (frozen != ref).any(axis=1).sum() > len(grid) // 2


def act_raw_reference(act_grid, spec, rows):
    text = "\n".join(",".join(repr(float(x)) for x in row) for row in rows) + "\n"
    out = subprocess.run([act_grid, spec, "--raw"], input=text, check=True, stdout=subprocess.PIPE,
                         text=True).stdout
    return np.array([[float(x) for x in line.split(",")] for line in out.splitlines()])


@pytest.mark.parametrize("name", ["servo-io", "servo-io-trim"])
def test_io_policy_table_is_the_io_s(name, template, export, policies):
    from fmpy import read_model_description
    md = read_model_description(str(export(controller_spec(name, policies))))
    v = {x.name: x for x in md.modelVariables}
    assert list(v) == ["theta_meas", "omega_meas", "u", "theta_ref"]
    assert [v[n].causality for n in v] == ["input", "input", "output", "parameter"]
    assert v["theta_ref"].variability == "tunable" and float(v["theta_ref"].start) == 1.0
    rng = json.loads(policies[name].read_text())["io"]["outputs"][0]["range"]
    assert (float(v["u"].min), float(v["u"].max)) == tuple(rng)
    assert md.guid != read_model_description(str(template)).guid, "the io's own GUID"


@pytest.mark.parametrize("name", ["servo-io", "servo-io-trim"])
def test_io_policy_stepped_once_per_point_equals_act_raw_bit_for_bit(name, export, act_grid, policies, tmp_path):
    """fmpy sets theta_meas, omega_meas and the tunable theta_ref, reads u,
    steps; act_grid --raw calls Policy::act_raw once per row."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    spec = controller_spec(name, policies)
    rng = np.random.default_rng(23)
    rows = np.column_stack([rng.uniform(-4, 4, 300), rng.uniform(-12, 12, 300),
                            np.repeat([1.0, -0.4, 2.5], 100)])
    rows[:5] = [[1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [np.pi, 0.0, -np.pi], [3.0, 1e-9, -3.0], [0.2, -3.0, 0.2]]
    ref = act_raw_reference(act_grid, spec, rows)
    path = export(spec)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / "x")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="io")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        got = []
        for k, row in enumerate(rows):
            fmu.setReal([vr["theta_meas"], vr["omega_meas"], vr["theta_ref"]], [float(x) for x in row])
            got.append(fmu.getReal([vr["u"]]))
            fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        fmu.terminate()
    finally:
        fmu.freeInstance()
    got = np.array(got)
    assert got.shape == ref.shape == (len(rows), 1)
    mismatch = np.nonzero((got != ref).any(axis=1))[0]
    assert mismatch.size == 0, f"rows {mismatch[:5]}: FMU {got[mismatch[:1]]} vs act_raw {ref[mismatch[:1]]}"
    trim = json.loads(policies[name].read_text())["io"]["outputs"][0]["trim"]
    assert got[0, 0] == trim, "at the setpoint, at rest: the trim exactly"


def test_law_parameter_start_and_template_default(template, export, tiny_policy):
    from fmpy import read_model_description
    start = lambda p: next(v.start for v in read_model_description(str(p)).modelVariables if v.name == "law")
    assert start(template) == "1"
    assert start(export("cascade")) == "2"
    assert start(export(str(tiny_policy))) == "0"
    guids = {read_model_description(str(p)).guid for p in [template, export("cascade"), export(str(tiny_policy))]}
    assert len(guids) == 1, "one binary serves every law: the GUID does not depend on the law"


def test_nan_input_is_an_error_and_the_fmu_recovers(export, act_grid, tmp_path):
    s = Slave(export("pd"), tmp_path / "x")
    try:
        good = [0.1, -0.2, 0.3, 0.05, 0.0, -0.1]
        u_good = s.act(good)
        with pytest.raises(Exception, match="status 3|fmi2Error"):
            s.fmu.setReal([s.vr["phi"], s.vr["q"]], [0.5, float("nan")])
        # nothing was set: the outputs still hold law(last good inputs)
        assert s.fmu.getReal([s.vr[n] for n in CMD]) == u_good
        other = [-0.3, 0.2, 0.0, 0.0, 0.4, 0.0]
        assert s.act(other) == list(act_reference(act_grid, "pd", [other])[0])
    finally:
        s.close()


def test_fmu_state_get_set_and_serialise(export, tmp_path):
    s = Slave(export("cascade"), tmp_path / "x")
    try:
        y0 = [0.2, 0.1, -0.3, 0.0, 0.5, 0.0]
        u0 = s.act(y0)
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        state = s.fmu.getFMUstate()
        blob = s.fmu.serializeFMUstate(state)
        s.act([0.0] * 6)
        s.fmu.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.01)
        s.fmu.setFMUstate(state)
        assert s.fmu.getReal([s.vr[n] for n in CMD]) == u0
        s.act([0.0] * 6)
        restored = s.fmu.deSerializeFMUstate(blob)
        s.fmu.setFMUstate(restored)
        assert s.fmu.getReal([s.vr[n] for n in CMD]) == u0
        s.fmu.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.01)  # time restored too
        s.fmu.freeFMUstate(state)
        s.fmu.freeFMUstate(restored)
    finally:
        s.close()


@pytest.mark.parametrize("damage", ["missing", "malformed", "wrong-shape"])
def test_bad_policy_resource_makes_instantiate_return_null(damage, export, tiny_policy, tmp_path, capfd):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = export(str(tiny_policy))
    md = read_model_description(str(path))
    d = pathlib.Path(extract(str(path), unzipdir=str(tmp_path / "x")))
    policy = d / "resources" / "policy.json"
    if damage == "missing":
        policy.unlink()
    elif damage == "malformed":
        policy.write_text('{"format": "rsddpg-policy/1", "layers": [')
    else:
        p = json.loads(policy.read_text())
        p["obs_scale"] = p["obs_scale"][:5]
        p["layers"][0]["inputs"] = 5
        p["layers"][0]["weights"] = p["layers"][0]["weights"][:5 * p["layers"][0]["outputs"]]
        policy.write_text(json.dumps(p))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(d), modelIdentifier="RsddpgController",
                    instanceName="bad")
    with pytest.raises(Exception, match="[Ff]ailed to instantiate"):
        fmu.instantiate()
    log = capfd.readouterr().out
    assert "policy.json" in log, log
    shutil.rmtree(d)


# ----- the closed loop as an SSP in two masters -------------------------------

# SPEC §4 deployment scenario on the plant (the master's one-step exchange
# delay adds 10 ms to the plant's dead time: 20 ms of loop delay).
DEPLOYMENT = {
    "actuator_dead_time": 0.01,
    "actuator_time_constant": 0.03,
    "sensor_noise_angle": math.radians(0.2),
    "sensor_noise_rate": 0.01,
}


def simulate_cli(rsddpg, fmu, spec, delay, fill, out, grid="constant", extra=None):
    """`rsddpg simulate` of the plant `fmu` (the one the SSP carries)."""
    cmd = [rsddpg, "simulate", "--fmu", fmu, "--controller", spec, "--controller-delay", str(delay),
           "--controller-delay-fill", fill, "--step-grid", grid, "--t-end", "10", "--dt", "0.01",
           "--out", str(out)]
    for k, v in {**NOMINAL, **(extra or {})}.items():
        cmd += ["--set", f"{k}={v!r}"]
    subprocess.run(cmd, check=True)
    return np.genfromtxt(out, delimiter=",", names=True)


@pytest.fixture(scope="session")
def ssp(rsddpg, template, fmu_path, workdir):
    """ssp(spec) -> closed-loop.ssp with the nominal start values (cached)."""
    cache = {}

    def run(spec, extra=None):
        key = (spec, tuple(sorted((extra or {}).items())))
        if key not in cache:
            out = workdir / f"loop-{len(cache)}.ssp"
            cmd = [rsddpg, "export-ssp", "--controller", spec, "--fmu", fmu_path,
                   "--controller-template", str(template), "--out", str(out)]
            for k, v in {**NOMINAL, **(extra or {})}.items():
                cmd += ["--set", f"{k}={v!r}"]
            subprocess.run(cmd, check=True)
            cache[key] = out
        return cache[key]

    return run


def fmpy_closed_loop(path):
    """fmpy's simulate_ssp with the SSD's plant start values (simulate_ssp
    ignores ParameterBindings; its parameter_set takes `component.name`)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(path))
    plant = next(e for e in ssd.system.elements if e.name == "plant")
    params = plant.parameterBindings[0].parameterValues[0]
    for p in params.parameters:
        p.name = "plant." + p.name
    return simulate_ssp(str(path), stop_time=10.0, step_size=0.01, parameter_set=params)


def libcosim_closed_loop(path, steps=1000):
    """(y, u) for each of `steps` libcosim steps: the plant outputs after
    step k (y_k+1) and the plant inputs applied during step k (u_k: the
    last-value observer samples after the step, before the transfer)."""
    from libcosimpy.CosimEnums import CosimVariableType  # noqa: F401  (import check)
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(path))
    idx = {(i.name.decode() if isinstance(i.name, bytes) else i.name): i.index for i in ex.slave_infos()}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ys, us = [], []
    for _ in range(steps):
        assert ex.step()
        ys.append(obs.last_real_values(idx["plant"], PLANT_Y_VR))
        us.append(obs.last_real_values(idx["plant"], PLANT_U_VR))
    ex.stop()
    return np.array(ys), np.array(us)


def trace_matrix(trace, names, rows):
    return np.column_stack([trace[n][rows] for n in names])


def settling_time(trace):
    """SPEC §4: the first time after which |eta| stays within
    max(2 % of |eta(0)|, 0.5 deg) (inf if it never does)."""
    eta = np.sqrt(trace["phi"] ** 2 + trace["theta"] ** 2 + trace["psi"] ** 2)
    band = max(0.02 * eta[0], math.radians(0.5))
    outside = np.nonzero(eta > band)[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] + 1 >= len(eta):
        return math.inf
    return float(trace["time"][outside[-1] + 1])


def assert_settles(trace, name):
    ts = settling_time(trace)
    print(f"{name}: settling time {ts:.2f} s")
    assert ts <= 3.0, f"{name}: settling time {ts} s"


LOOP_CASES = ["pd", "cascade", "saved-policy", "tiny-policy", "history-policy"]
# (controller, plant) cases: the ideal plant, and the deployment parameters
# (when the plant has them) for the history policy and the cascade.
PLANTS = {"ideal": {}, "deployment": DEPLOYMENT}
LOOP_PLANT_CASES = [(n, "ideal") for n in LOOP_CASES] + [
    ("history-policy", "deployment"), ("cascade", "deployment"), ("saved-policy", "deployment")]


def skip_ideal_loop_policy(name, plant):
    """A saved policy trained for the real loop has action history (issue
    17: the default since then sees its last commands); one trained in the
    ideal loop is known not to settle in the deployment loop (results/FINDINGS.md,
    "The real loop"), so it is not asserted there."""
    if name == "saved-policy" and plant == "deployment" and not has_history(SAVED_POLICY):
        assert SAVED_POLICY.is_file(), f"no saved policy at {SAVED_POLICY}"
        pytest.skip(f"{SAVED_POLICY} was trained in the ideal loop (no action history): "
                    "`rsddpg reproduce` writes the real-loop one")


def plant_extra(plant, fmu_path):
    extra = PLANTS[plant]
    if extra:
        from fmpy import read_model_description
        names = {v.name for v in read_model_description(fmu_path).modelVariables}
        if not set(extra) <= names:
            pytest.skip("the plant has no deployment parameters (actuator_dead_time, …)")
    return extra


@pytest.mark.parametrize("name,plant", LOOP_PLANT_CASES)
def test_closed_loop_fmpy_simulate_ssp_equals_rsddpg_simulate_delay_1_zero(
        name, plant, ssp, rsddpg, policies, fmu_path, tmp_path):
    """fmpy's simulate_ssp is Jacobi: every FMU steps with the values of the
    previous exchange, connections start at 0.0 and no initial values are
    exchanged; row k holds the values after step k (time label t_k)."""
    spec = controller_spec(name, policies)
    extra = plant_extra(plant, fmu_path)
    skip_ideal_loop_policy(name, plant)
    res = fmpy_closed_loop(ssp(spec, extra))
    tr = simulate_cli(rsddpg, fmu_path, spec, 1, "zero", tmp_path / "t.csv", extra=extra)
    n = 1000
    assert len(res) >= n and len(tr) == n + 1
    # simulate_ssp records the connected variables: the plant's measured
    # outputs (what the controller sees; the true state bit for bit on the
    # ideal plant) and the commands.
    meas = [v + "_meas" for v in OBS]
    got_y = np.column_stack([res["plant." + v][:n] for v in meas])
    got_u = np.column_stack([res["plant." + v][:n] for v in CMD])
    want_y = trace_matrix(tr, meas, slice(1, n + 1))
    want_u = trace_matrix(tr, CMD, slice(1, n + 1))
    err = max(np.abs(got_y - want_y).max(), np.abs(got_u - want_u).max())
    print(f"fmpy simulate_ssp vs rsddpg simulate --controller-delay 1 --controller-delay-fill zero "
          f"[{name}, {plant} plant]: max |diff| = {err:.3g}")
    assert err <= TOL
    if name in ("pd", "cascade", "saved-policy"):
        assert_settles(tr, name)


@pytest.mark.parametrize("name,plant", LOOP_PLANT_CASES)
def test_closed_loop_libcosim_equals_rsddpg_simulate_delay_1_initial(
        name, plant, ssp, rsddpg, policies, fmu_path, tmp_path):
    """libcosim's fixed-step algorithm is Jacobi too (all slaves step in
    parallel, then outputs are transferred), but it iterates the connections
    in initialization mode, so the first command is law(y_0) (a read without
    a step: a history policy's history starts with the first step's command)."""
    spec = controller_spec(name, policies)
    extra = plant_extra(plant, fmu_path)
    skip_ideal_loop_policy(name, plant)
    ys, us = libcosim_closed_loop(ssp(spec, extra))
    tr = simulate_cli(rsddpg, fmu_path, spec, 1, "initial", tmp_path / "t.csv", grid="nanoseconds", extra=extra)
    n = 1000
    want_y = trace_matrix(tr, OBS, slice(1, n + 1))
    want_u = trace_matrix(tr, CMD, slice(0, n))
    err = max(np.abs(ys - want_y).max(), np.abs(us - want_u).max())
    print(f"libcosim vs rsddpg simulate --controller-delay 1 [{name}, {plant} plant]: max |diff| = {err:.3g}")
    assert err <= TOL
    if name in ("pd", "cascade", "saved-policy"):
        assert_settles(tr, name)


def test_the_delay_matters(rsddpg, fmu_path, tmp_path):
    """Without the delay option the traces differ (so the equalities above
    are not vacuous); PD and the saved policy settle either way."""
    for spec in ("pd", str(SAVED_POLICY)):
        t0 = simulate_cli(rsddpg, fmu_path, spec, 0, "initial", tmp_path / "a.csv", grid="regular")
        t1 = simulate_cli(rsddpg, fmu_path, spec, 1, "initial", tmp_path / "b.csv", grid="regular")
        assert np.abs(t0["phi"] - t1["phi"]).max() > 1e-3
        assert settling_time(t0) <= 3.0 and settling_time(t1) <= 3.0


def test_ssp_archive_layout(ssp):
    with zipfile.ZipFile(ssp("pd")) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"SystemStructure.ssd", "resources/QuadrotorAttitude.fmu", "resources/RsddpgController.fmu"} <= names
    assert 'version="1.0"' in ssd and 'stopTime="10.0"' in ssd and 'baseStepSize="0.01"' in ssd
    for k, v in NOMINAL.items():
        assert f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/>' in ssd
