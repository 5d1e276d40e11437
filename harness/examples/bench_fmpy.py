"""Benchmark (not a test): fmpy on the same FMU, to set beside
`cargo run --release -p rsddpg-harness --example bench_env`.

    .venv/bin/python harness/examples/bench_fmpy.py [FMU] [--reps N]

1. fmpy.simulate_fmu, 10 s open loop from SPEC's nominal state, output
   interval 0.01 (1000 steps): median wall time and steps/s.
2. The closed-loop PD episode of bench_env (1000 steps) written against
   fmpy's FMU2Slave (setReal / doStep / getReal per step), instance
   re-used: median steps/s.
"""

import math
import pathlib
import statistics
import sys
import time

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[2]
KP = (2.4, 2.4, 8.32)
KD = (0.6, 0.6, 2.08)
X0 = {"phi0": math.radians(30), "theta0": math.radians(-20), "psi0": math.radians(45)}


def main():
    args = sys.argv[1:]
    reps = 20
    if "--reps" in args:
        i = args.index("--reps")
        reps = int(args[i + 1])
        del args[i:i + 2]
    fmu = args[0] if args else str(ROOT / "target/fmu/QuadrotorAttitude.fmu")

    md = read_model_description(fmu)
    unzipdir = extract(fmu)

    sim = []
    for _ in range(reps):
        t = time.perf_counter()
        res = simulate_fmu(unzipdir, model_description=md, start_values=X0, output_interval=0.01, stop_time=10.0)
        sim.append(time.perf_counter() - t)
        assert len(res) == 1001
    sim_med = statistics.median(sim)

    vr = {v.name: v.valueReference for v in md.modelVariables}
    obs_vr = [vr[n] for n in ("phi", "theta", "psi", "p", "q", "r")]
    u_vr = [vr[n] for n in ("u_x", "u_y", "u_z")]
    x0_vr = [vr[n] for n in X0]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    loop = []
    first = True
    for _ in range(reps):
        if not first:
            slave.reset()
        first = False
        slave.setupExperiment(startTime=0.0)
        slave.setReal(x0_vr, list(X0.values()))
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        obs = slave.getReal(obs_vr)
        t0 = time.perf_counter()
        for k in range(1000):
            u = [max(-1.0, min(1.0, -KP[i] * obs[i] - KD[i] * obs[i + 3])) for i in range(3)]
            slave.setReal(u_vr, u)
            t, t1 = k * 0.01, (k + 1) * 0.01
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=t1 - t)
            obs = slave.getReal(obs_vr)
        loop.append(1000 / (time.perf_counter() - t0))
    slave.terminate()
    slave.freeInstance()

    print(f"fmpy simulate_fmu, 10 s open loop (1000 steps), median of {reps}: "
          f"{sim_med * 1e3:.1f} ms = {1000 / sim_med:.0f} steps/s")
    print(f"fmpy FMU2Slave closed-loop PD episode (1000 steps), median of {reps}: "
          f"{statistics.median(loop):.0f} steps/s ({1e6 / statistics.median(loop):.1f} us/step)")
    print(f"final phi {obs[0]!r}")


if __name__ == "__main__":
    main()
