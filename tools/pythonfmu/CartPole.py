"""CartPole: a pythonfmu (PyPI) Co-Simulation FMU, an open-loop-unstable
plant (issue 26): a pole balanced upright on a cart driven by a saturated
force, the classic benchmark of Barto, Sutton and Anderson (1983) with cart
friction. theta = 0 is upright; theta > 0 leans toward +x.

    F_a   = clip(F, -F_max, F_max) - b * x_dot
    tmp   = (F_a + m l theta_dot^2 sin(theta)) / (M + m)
    theta'' = (g sin(theta) - cos(theta) tmp) / (l (4/3 - m cos^2(theta) / (M + m)))
    x''     = tmp - m l theta'' cos(theta) / (M + m)

with M the cart's mass, m the pole's, l the pole's half length. RK4 on
`n_substeps` equal sub-steps per communication step, the force held over the
step. Only the standard library is imported.
"""

import math

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real


class CartPole(Fmi2Slave):
    author = "rsddpg"
    description = "Cart-pole: a pole balanced on a cart driven by a saturated force (open-loop unstable)"
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.02)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.F = 0.0
        self.M = 1.0
        self.m = 0.1
        self.l = 0.5
        self.g = 9.81
        self.b = 0.1
        self.F_max = 10.0
        self.x0 = 0.0
        self.x_dot0 = 0.0
        self.theta0 = 0.0
        self.theta_dot0 = 0.0
        self.n_substeps = 4
        self.x = 0.0
        self.x_dot = 0.0
        self.theta = 0.0
        self.theta_dot = 0.0

        self.register_variable(Real("F", causality=Fmi2Causality.input, description="force command [N]"))
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, desc in [
            ("M", "cart mass [kg]"),
            ("m", "pole mass [kg]"),
            ("l", "pole half length [m]"),
            ("g", "gravity [m/s2]"),
            ("b", "cart viscous friction [N s/m]"),
            ("F_max", "force saturation [N]"),
            ("x0", "initial cart position [m]"),
            ("x_dot0", "initial cart velocity [m/s]"),
            ("theta0", "initial pole angle [rad], 0 upright"),
            ("theta_dot0", "initial pole rate [rad/s]"),
        ]:
            self.register_variable(Real(name, description=desc, **fixed))
        self.register_variable(Integer("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("x", "cart position [m]"),
            ("x_dot", "cart velocity [m/s]"),
            ("theta", "pole angle [rad], 0 upright"),
            ("theta_dot", "pole rate [rad/s]"),
        ]:
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("M", "m", "l", "g") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("b", "F_max") if not (getattr(self, n) >= 0.0)]
        bad += [n for n in ("x0", "x_dot0", "theta0", "theta_dot0") if not math.isfinite(getattr(self, n))]
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("CartPole: out of range: " + ", ".join(bad))
        self.x, self.x_dot = self.x0, self.x_dot0
        self.theta, self.theta_dot = self.theta0, self.theta_dot0

    def _f(self, s, f):
        x, xd, th, thd = s
        mt = self.M + self.m
        sin, cos = math.sin(th), math.cos(th)
        fa = f - self.b * xd
        tmp = (fa + self.m * self.l * thd * thd * sin) / mt
        thdd = (self.g * sin - cos * tmp) / (self.l * (4.0 / 3.0 - self.m * cos * cos / mt))
        xdd = tmp - self.m * self.l * thdd * cos / mt
        return (xd, xdd, thd, thdd)

    def do_step(self, current_time, step_size):
        f = min(max(self.F, -self.F_max), self.F_max)
        h = step_size / self.n_substeps
        s = (self.x, self.x_dot, self.theta, self.theta_dot)
        for _ in range(self.n_substeps):
            k1 = self._f(s, f)
            k2 = self._f(tuple(a + 0.5 * h * k for a, k in zip(s, k1)), f)
            k3 = self._f(tuple(a + 0.5 * h * k for a, k in zip(s, k2)), f)
            k4 = self._f(tuple(a + h * k for a, k in zip(s, k3)), f)
            s = tuple(a + h / 6.0 * (p + 2.0 * q + 2.0 * r + t)
                      for a, p, q, r, t in zip(s, k1, k2, k3, k4))
        self.x, self.x_dot, self.theta, self.theta_dot = s
        return True
