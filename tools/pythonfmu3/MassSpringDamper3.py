"""MassSpringDamper3: tools/pythonfmu/MassSpringDamper.py's plant exported
as an FMI 3.0 Co-Simulation FMU by pythonfmu3 (PyPI), the rsddpg importer's
FMI 3.0 FMU from another exporter (issue 25).

The same equations, in the same operation order, as the FMI 2.0 one:

    F_applied = clip(F, -F_max, F_max)
    m * a = F_applied - k * x - c * v - F_c * tanh(v / v_eps)

classic RK4 on `n_substeps` equal sub-steps of each communication step, the
force held over the step, the initial state from the parameters x0, v0 at
fmi3ExitInitializationMode. tests/tests/pythonfmu3.rs integrates the same
equations in Rust and must agree bit for bit: keep `_acc` and `do_step` in
step with MassSpringDamper.py and the `reference` there.
"""

import math

from pythonfmu3 import DefaultExperiment, Fmi3Causality, Fmi3Slave, Fmi3Variability
from pythonfmu3 import Float64, Int32


class MassSpringDamper3(Fmi3Slave):
    author = "rsddpg"
    description = (
        "Mass-spring-damper with Coulomb friction and a saturated input force, "
        "RK4 on n_substeps sub-steps per communication step (FMI 3.0)"
    )
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.F = 0.0
        self.m = 1.0
        self.k = 2.0
        self.c = 0.2
        self.F_c = 0.5
        self.v_eps = 0.01
        self.F_max = 5.0
        self.x0 = 0.0
        self.v0 = 0.0
        self.n_substeps = 10
        self.x = 0.0
        self.v = 0.0
        self.F_applied = 0.0

        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("F", causality=Fmi3Causality.input,
                                       description="force command [N]"))
        fixed = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed)
        for name, desc in [
            ("m", "mass [kg]"),
            ("k", "spring constant [N/m]"),
            ("c", "viscous damping [N s/m]"),
            ("F_c", "Coulomb friction force [N]"),
            ("v_eps", "friction smoothing velocity [m/s]: F_c tanh(v / v_eps)"),
            ("F_max", "force saturation [N]"),
            ("x0", "initial position [m]"),
            ("v0", "initial velocity [m/s]"),
        ]:
            self.register_variable(Float64(name, description=desc, **fixed))
        self.register_variable(Int32("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("x", "position [m]"),
            ("v", "velocity [m/s]"),
            ("F_applied", "applied force clip(F, -F_max, F_max) [N]"),
        ]:
            self.register_variable(Float64(name, causality=Fmi3Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("m", "v_eps") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("k", "c", "F_c", "F_max") if not (getattr(self, n) >= 0.0)]
        bad += [n for n in ("x0", "v0") if not math.isfinite(getattr(self, n))]
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("MassSpringDamper3: out of range: " + ", ".join(bad))
        self.x = self.x0
        self.v = self.v0
        self.F_applied = self._clip(self.F)

    def _clip(self, f):
        return min(max(f, -self.F_max), self.F_max)

    def _acc(self, x, v, f):
        return (f - self.k * x - self.c * v - self.F_c * math.tanh(v / self.v_eps)) / self.m

    def do_step(self, current_time, step_size):
        f = self._clip(self.F)
        hs = step_size / self.n_substeps
        x, v = self.x, self.v
        for _ in range(self.n_substeps):
            k1x = v
            k1v = self._acc(x, v, f)
            k2x = v + 0.5 * hs * k1v
            k2v = self._acc(x + 0.5 * hs * k1x, v + 0.5 * hs * k1v, f)
            k3x = v + 0.5 * hs * k2v
            k3v = self._acc(x + 0.5 * hs * k2x, v + 0.5 * hs * k2v, f)
            k4x = v + hs * k3v
            k4v = self._acc(x + hs * k3x, v + hs * k3v, f)
            x = x + hs / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            v = v + hs / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        self.x, self.v = x, v
        self.F_applied = f
        self.time = current_time + step_size
        return True
