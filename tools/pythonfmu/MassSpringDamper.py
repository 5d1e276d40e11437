"""MassSpringDamper: a pythonfmu (PyPI) Co-Simulation FMU, the rsddpg
importer's plant from another exporter (issue 18).

A mass on a spring and a damper with Coulomb friction (smoothed by tanh)
driven by a saturated force:

    F_applied = clip(F, -F_max, F_max)
    m * a = F_applied - k * x - c * v - F_c * tanh(v / v_eps)

integrated by classic RK4 on `n_substeps` equal sub-steps of each
communication step, the force held over the step. The initial state is the
parameters x0, v0 (applied at fmi2ExitInitializationMode). Only the standard
library is imported, so the FMU runs on any Python with the same minor
version as the one that built it. tests/tests/pythonfmu.rs integrates the
same equations in Rust and must agree bit for bit: keep the operation order
of `_acc` and `do_step` in step with `reference` there.
"""

import math

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real


class MassSpringDamper(Fmi2Slave):
    author = "rsddpg"
    description = (
        "Mass-spring-damper with Coulomb friction and a saturated input force, "
        "RK4 on n_substeps sub-steps per communication step"
    )
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # input
        self.F = 0.0
        # parameters
        self.m = 1.0
        self.k = 2.0
        self.c = 0.2
        self.F_c = 0.5
        self.v_eps = 0.01
        self.F_max = 5.0
        self.x0 = 0.0
        self.v0 = 0.0
        self.n_substeps = 10
        # outputs (the state, and the force after the clip)
        self.x = 0.0
        self.v = 0.0
        self.F_applied = 0.0

        self.register_variable(Real("F", causality=Fmi2Causality.input,
                                    description="force command [N]"))
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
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
            self.register_variable(Real(name, description=desc, **fixed))
        self.register_variable(Integer("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("x", "position [m]"),
            ("v", "velocity [m/s]"),
            ("F_applied", "applied force clip(F, -F_max, F_max) [N]"),
        ]:
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("m", "v_eps") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("k", "c", "F_c", "F_max") if not (getattr(self, n) >= 0.0)]
        bad += [n for n in ("x0", "v0") if not math.isfinite(getattr(self, n))]
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("MassSpringDamper: out of range: " + ", ".join(bad))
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
        return True
