"""The packaged QuadrotorAttitude.fmu in fmpy: validation, simulation equal
to the Rust model driven directly, disturbance modes, the real loop (dead
time, lag, sensor noise), FMU state, several instances, reset, error
handling."""

import ctypes
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import OUTPUTS

TOL = 1e-12

START_VALUES = {
    "Ixx": 0.01, "Izz": 0.02, "tau_max_z": 0.15,
    "phi0": 0.3, "theta0": -0.2, "psi0": 2.9,
    "p0": 0.5, "q0": -1.0, "r0": 2.0,
}


def input_signal():
    """u_x: steps (some beyond the clip) at off-grid times; u_y, u_z:
    piecewise linear through samples every 0.137 s; d_x: one step."""
    steps_ux = [(1.2345, 0.4), (3.3333, 1.5), (4.5678, -2.0), (7.0123, 0.1)]
    step_dx = (6.0071, 0.05)
    samples = np.arange(0.0, 10.0, 0.137)

    def ux(t, after):
        v = 0.0
        for ts, val in steps_ux:
            if t > ts or (after and t == ts):
                v = val
        return v

    def dx(t, after):
        return step_dx[1] if (t > step_dx[0] or (after and t == step_dx[0])) else 0.0

    def uy(t):
        return 0.6 * math.sin(0.9 * t)

    def uz(t):
        return 0.8 * math.cos(1.3 * t) - 0.2

    times = sorted(set(samples.tolist()) | {10.0})
    rows = []
    events = sorted([ts for ts, _ in steps_ux] + [step_dx[0]])
    pts = sorted(times + events)
    for t in pts:
        if t in events:
            rows.append((t, ux(t, False), uy(t), uz(t), dx(t, False)))
            rows.append((t, ux(t, True), uy(t), uz(t), dx(t, True)))
        else:
            rows.append((t, ux(t, True), uy(t), uz(t), dx(t, True)))
    return np.array(rows, dtype=[("time", np.float64), ("u_x", np.float64), ("u_y", np.float64),
                                 ("u_z", np.float64), ("d_x", np.float64)])


def max_diff(a, b):
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.array_equal(a["time"], b["time"])
    return max(float(np.max(np.abs(a[n] - b[n]))) for n in OUTPUTS)


def test_fmpy_validate_reports_no_problem(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_model_description(fmu_path):
    md = read_model_description(fmu_path)
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.modelIdentifier == "QuadrotorAttitude"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 10.0, 0.01)
    names = [v.name for v in md.modelVariables]
    for n in ["u_x", "d_z", "phi", "tau_z", "Ixx", "internal_step", "disturbance_mode",
              "disturbance_seed", "periodic_frequency", "disturbance_start", "actuator_dead_time",
              "actuator_time_constant", "sensor_noise_angle", "sensor_noise_rate", "sensor_noise_seed",
              "sensor_noise_hold", "phi_meas", "r_meas"]:
        assert n in names
    by_name = {v.name: v for v in md.modelVariables}
    for n, lo, hi in [("actuator_dead_time", 0, 0.5), ("actuator_time_constant", 0, 1),
                      ("sensor_noise_angle", 0, 1), ("sensor_noise_rate", 0, 10),
                      ("sensor_noise_hold", 1e-4, 1)]:
        v = by_name[n]
        assert (v.causality, v.variability, float(v.min), float(v.max)) == ("parameter", "fixed", lo, hi), n
    units = {u.name for u in md.unitDefinitions}
    assert {v.unit for v in md.modelVariables if v.unit} <= units
    assert [o.variable.name for o in md.outputs] == OUTPUTS


CASES = {
    "nominal": dict(start_values=START_VALUES, input=True),
    "random": dict(start_values={**START_VALUES, "disturbance_mode": 1, "disturbance_std": 0.3,
                                 "disturbance_seed": 42, "disturbance_hold": 0.013,
                                 "disturbance_start": 1.234}, input=True),
    "periodic": dict(start_values={"disturbance_mode": 2, "periodic_amplitude": 0.5,
                                   "periodic_frequency": 1.7, "disturbance_start": 5.0,
                                   "phi0": 0.5236, "theta0": -0.349, "psi0": 0.785},
                     input=False),
    "random-coarse-step": dict(start_values={"disturbance_mode": 1, "disturbance_seed": 7},
                               input=True, output_interval=0.02),
}

# SPEC 4's deployment plant (20 ms dead time, 30 ms lag, 0.2 deg / 0.01 rad/s
# noise), and a dead time off every grid (the sub-steps are cut at t_k + T_d).
DEPLOYMENT = {"actuator_dead_time": 0.02, "actuator_time_constant": 0.03,
              "sensor_noise_angle": math.radians(0.2), "sensor_noise_rate": 0.01,
              "sensor_noise_seed": 3}
REAL_LOOP_CASES = {
    "deployment": dict(start_values={**START_VALUES, **DEPLOYMENT}),
    "deployment-step-0.005": dict(start_values={**START_VALUES, **DEPLOYMENT}, output_interval=0.005),
    "dead-time-off-grid": dict(start_values={**START_VALUES, **DEPLOYMENT, "actuator_dead_time": 0.0237,
                                             "sensor_noise_hold": 0.013}),
}


@pytest.mark.parametrize("case", list(REAL_LOOP_CASES))
def test_real_loop_simulate_equals_rust_model_bit_for_bit(fmu_path, reference, case):
    c = REAL_LOOP_CASES[case]
    signal = input_signal()
    dt = c.get("output_interval", 0.01)
    res = simulate_fmu(fmu_path, start_values=c["start_values"], input=signal,
                       output_interval=dt, stop_time=10.0)
    ref = reference(start_values=c["start_values"], input=signal, output_interval=dt, stop_time=10.0)
    assert res.shape == ref.shape and np.array_equal(res["time"], ref["time"])
    for n in OUTPUTS:
        assert np.array_equal(res[n].view(np.uint64), ref[n].view(np.uint64)), (case, n)
    # the loop's imperfections are there: measured != true, and the torque
    # lags the command (zero until the dead time has passed)
    assert np.max(np.abs(res["phi_meas"] - res["phi"])) > 0.0
    assert np.max(np.abs(res["p_meas"] - res["p"])) > 0.0
    td = c["start_values"]["actuator_dead_time"]
    assert np.all(res["tau_y"][res["time"] <= td] == 0.0) and np.any(res["tau_y"] != 0.0)
    print(f"{case}: {len(res)} rows, fmpy == rust bit for bit")


def test_sensor_noise_is_independent_of_the_step_and_of_the_disturbance_seed(fmu_path):
    sv = {"sensor_noise_angle": 0.01, "sensor_noise_rate": 0.02, "sensor_noise_seed": 5}
    out = ["phi_meas", "theta_meas", "psi_meas", "p_meas", "q_meas", "r_meas"]
    # at rest the measured outputs are the noise itself: equal at every step size
    runs = {dt: simulate_fmu(fmu_path, start_values=sv, output_interval=dt, stop_time=2.0, output=out)
            for dt in (0.005, 0.01, 0.02)}
    base = runs[0.02]
    for dt, r in runs.items():
        sub = r[::round(0.02 / dt)]
        for n in out:
            assert np.array_equal(sub[n], base[n]), (dt, n)
    assert np.std(base["phi_meas"]) == pytest.approx(0.01, rel=0.2)
    # another disturbance seed moves the true state, not the noise
    dist = {"disturbance_mode": 1, "disturbance_std": 0.05}
    a, b = (simulate_fmu(fmu_path, start_values={**sv, **dist, "disturbance_seed": s}, output_interval=0.01,
                         stop_time=2.0, output=["phi", "phi_meas", "q", "q_meas"]) for s in (1, 2))
    assert not np.array_equal(a["phi"], b["phi"])
    assert np.allclose(a["phi_meas"] - a["phi"], b["phi_meas"] - b["phi"], rtol=0, atol=1e-15)
    assert np.allclose(a["q_meas"] - a["q"], b["q_meas"] - b["q"], rtol=0, atol=1e-15)


@pytest.mark.parametrize("case", list(CASES))
def test_simulate_equals_rust_model(fmu_path, reference, case):
    c = CASES[case]
    signal = input_signal() if c["input"] else None
    dt = c.get("output_interval", 0.01)
    res = simulate_fmu(fmu_path, start_values=c["start_values"], input=signal,
                       output_interval=dt, stop_time=10.0)
    assert res["time"][-1] == 10.0
    ref = reference(start_values=c["start_values"], input=signal, output_interval=dt, stop_time=10.0)
    d = max_diff(res, ref)
    print(f"{case}: {len(res)} rows, max |fmpy - rust| = {d:.3g}")
    assert d <= TOL
    # the run did something: attitude moved and torques were applied
    assert np.ptp(res["phi"]) > 0.1 and np.ptp(res["tau_x"]) > 0.0


def test_start_values_reach_the_outputs(fmu_path):
    res = simulate_fmu(fmu_path, start_values={"phi0": 4.0, "q0": 0.25}, stop_time=0.01,
                       output_interval=0.01)
    assert res["phi"][0] == pytest.approx(4.0 - 2 * math.pi, abs=1e-12)  # wrapped into (-pi, pi]
    assert res["q"][0] == 0.25


def test_random_disturbance_is_independent_of_the_step(fmu_path):
    sv = {"disturbance_mode": 1, "disturbance_std": 0.2, "disturbance_seed": 3}
    runs = {dt: simulate_fmu(fmu_path, start_values=sv, output_interval=dt, stop_time=2.0,
                             output=["tau_x", "tau_y", "tau_z", "phi"])
            for dt in (0.005, 0.01, 0.02)}
    base = runs[0.02]
    for dt, r in runs.items():
        stride = round(0.02 / dt)
        sub = r[::stride]
        assert np.allclose(sub["time"], base["time"], rtol=0, atol=1e-12)
        for n in ("tau_x", "tau_y", "tau_z"):
            assert np.array_equal(sub[n], base[n]), (dt, n)
        assert np.max(np.abs(sub["phi"] - base["phi"])) < 1e-10
    other = simulate_fmu(fmu_path, start_values={**sv, "disturbance_seed": 4}, output_interval=0.02,
                         stop_time=2.0, output=["tau_x"])
    assert not np.array_equal(other["tau_x"], base["tau_x"])


def _slave(fmu_path, name="a", callbacks=None):
    from fmpy import extract
    md = read_model_description(fmu_path)
    unzip = extract(fmu_path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="QuadrotorAttitude",
                  instanceName=name)
    s.instantiate(loggingOn=False, callbacks=callbacks)
    return s, md


def _vr(md):
    return {v.name: v.valueReference for v in md.modelVariables}


def _run(s, vr, steps, u=0.3):
    out = []
    t = 0.0
    for _ in range(steps):
        s.setReal([vr["u_x"]], [u])
        s.doStep(t, 0.01)
        t += 0.01
        out.append(s.getReal([vr[n] for n in OUTPUTS]))
    return np.array(out)


def _init(s, vr, phi0=0.2):
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["phi0"], vr["r0"]], [phi0, 1.0])
    s.enterInitializationMode()
    s.exitInitializationMode()


def test_two_instances_reset_and_fmu_state(fmu_path):
    a, md = _slave(fmu_path, "a")
    b, _ = _slave(fmu_path, "b")
    vr = _vr(md)
    _init(a, vr)
    _init(b, vr)
    ya = _run(a, vr, 50)
    yb = _run(b, vr, 50)
    assert np.array_equal(ya, yb)
    # FMU state: save, run, restore, replay bit for bit
    st = a.getFMUstate()
    y1 = _run_from(a, vr, 0.5, 30)
    a.setFMUstate(st)
    y2 = _run_from(a, vr, 0.5, 30)
    assert np.array_equal(y1, y2)
    # serialize round trip
    blob = a.serializeFMUstate(st)
    st2 = a.deSerializeFMUstate(blob)
    a.setFMUstate(st2)
    y3 = _run_from(a, vr, 0.5, 30)
    assert np.array_equal(y1, y3)
    a.freeFMUstate(st)
    a.freeFMUstate(st2)
    # reset replays the run
    a.reset()
    _init(a, vr)
    assert np.array_equal(_run(a, vr, 50), ya)
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def _run_from(s, vr, t0, steps):
    out = []
    t = t0
    for _ in range(steps):
        s.setReal([vr["u_x"]], [-0.4])
        s.doStep(t, 0.01)
        t += 0.01
        out.append(s.getReal([vr[n] for n in OUTPUTS]))
    return np.array(out)


def test_errors_are_refused_and_logged(fmu_path):
    from ctypes import byref
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
        fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
    from fmpy.logging import addLoggerProxy
    from fmpy import calloc, free

    messages = []

    def record(env, name, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(record)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))  # fmpy's C proxy formats the "%s" varargs
    s, md = _slave(fmu_path, "err", callbacks=cb)
    vr = _vr(md)
    with pytest.raises(FMICallException):
        s.doStep(0.0, 0.01)  # wrong state
    assert messages[-1][1] == "logStatusError" and "fmi2DoStep" in messages[-1][2], messages
    with pytest.raises(FMICallException):
        s.setReal([vr["u_x"]], [float("nan")])
    assert "not finite" in messages[-1][2]
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["Ixx"]], [-1.0])
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "Ixx" in messages[-1][2]
    s.setReal([vr["Ixx"]], [0.01])
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.setReal([vr["Izz"]], [0.02])  # fixed after init
    with pytest.raises(FMICallException):
        s.doStep(0.5, 0.01)  # wrong communication point
    s.doStep(0.0, 0.01)  # still usable
    s.terminate()
    s.freeInstance()
