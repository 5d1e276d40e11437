"""CoupledLags: a pythonfmu (PyPI) Co-Simulation FMU, a coupled two-input
two-output process with the traits that defeat a naive controller (issue 26):
cross-coupling between the channels, a dead zone on the first input, input
saturation, an actuator lag, gains that differ from their nominal values
(g1, g2: a task draws them) and noisy measurements.

    v_i      = clip(u_i, -1, 1)
    w_1      = 0 if |v_1| <= dz, else v_1 - dz*sign(v_1)      dead zone (input 1)
    w_2      = v_2
    tau_a a_i' = w_i - a_i                                      actuator lag
    tau_1 y1' = g1 * (k11 a_1 + k12 a_2) - y1
    tau_2 y2' = g2 * (k21 a_1 + k22 a_2) - y2
    y_i_meas = y_i + sigma * N(0, 1)   (one draw per communication step,
                                        random.Random(noise_seed), reset at
                                        initialisation)

RK4 on `n_substeps` equal sub-steps per communication step, the inputs held
over the step (so the dead zone is constant inside it). Only the standard
library is imported.
"""

import math
import random

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real


class CoupledLags(Fmi2Slave):
    author = "rsddpg"
    description = (
        "Two coupled first-order lags behind an actuator lag, with a dead zone on "
        "input 1, saturated inputs, uncertain gains and measurement noise"
    )
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.05)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = 0.0
        self.u2 = 0.0
        self.tau1 = 1.0
        self.tau2 = 2.0
        self.tau_a = 0.1
        self.k11 = 1.0
        self.k12 = 0.4
        self.k21 = 0.3
        self.k22 = 0.8
        self.g1 = 1.0
        self.g2 = 1.0
        self.dz = 0.1
        self.y1_0 = 0.0
        self.y2_0 = 0.0
        self.sigma = 0.0
        self.noise_seed = 0
        self.n_substeps = 5
        self.y1 = 0.0
        self.y2 = 0.0
        self.y1_meas = 0.0
        self.y2_meas = 0.0
        self.a1 = 0.0
        self.a2 = 0.0
        self._rng = random.Random(0)

        for name in ("u1", "u2"):
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        description=f"command {name} in [-1, 1]"))
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, desc in [
            ("tau1", "time constant of y1 [s]"),
            ("tau2", "time constant of y2 [s]"),
            ("tau_a", "actuator time constant [s]"),
            ("k11", "gain u1 -> y1"),
            ("k12", "gain u2 -> y1"),
            ("k21", "gain u1 -> y2"),
            ("k22", "gain u2 -> y2"),
            ("g1", "gain multiplier of channel 1 (the uncertainty)"),
            ("g2", "gain multiplier of channel 2 (the uncertainty)"),
            ("dz", "dead zone of input 1, in [0, 0.9)"),
            ("y1_0", "initial y1"),
            ("y2_0", "initial y2"),
            ("sigma", "standard deviation of the measurement noise"),
        ]:
            self.register_variable(Real(name, description=desc, **fixed))
        self.register_variable(Integer("noise_seed", description="seed of the measurement noise", **fixed))
        self.register_variable(Integer("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("y1", "output 1 (true)"),
            ("y2", "output 2 (true)"),
            ("y1_meas", "output 1 as measured"),
            ("y2_meas", "output 2 as measured"),
            ("a1", "actuator 1 state"),
            ("a2", "actuator 2 state"),
        ]:
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("tau1", "tau2", "tau_a") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("sigma",) if not (getattr(self, n) >= 0.0)]
        if not (0.0 <= self.dz < 0.9):
            bad.append("dz")
        bad += [n for n in ("k11", "k12", "k21", "k22", "g1", "g2", "y1_0", "y2_0")
                if not math.isfinite(getattr(self, n))]
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("CoupledLags: out of range: " + ", ".join(bad))
        self.y1, self.y2 = self.y1_0, self.y2_0
        self.a1 = self.a2 = 0.0
        self._rng = random.Random(self.noise_seed)
        self._measure()

    def _measure(self):
        if self.sigma > 0.0:
            self.y1_meas = self.y1 + self.sigma * self._rng.gauss(0.0, 1.0)
            self.y2_meas = self.y2 + self.sigma * self._rng.gauss(0.0, 1.0)
        else:
            self.y1_meas, self.y2_meas = self.y1, self.y2

    def _f(self, s, w1, w2):
        y1, y2, a1, a2 = s
        return (
            (self.g1 * (self.k11 * a1 + self.k12 * a2) - y1) / self.tau1,
            (self.g2 * (self.k21 * a1 + self.k22 * a2) - y2) / self.tau2,
            (w1 - a1) / self.tau_a,
            (w2 - a2) / self.tau_a,
        )

    def do_step(self, current_time, step_size):
        v1 = min(max(self.u1, -1.0), 1.0)
        v2 = min(max(self.u2, -1.0), 1.0)
        w1 = 0.0 if abs(v1) <= self.dz else v1 - math.copysign(self.dz, v1)
        w2 = v2
        h = step_size / self.n_substeps
        s = (self.y1, self.y2, self.a1, self.a2)
        for _ in range(self.n_substeps):
            k1 = self._f(s, w1, w2)
            k2 = self._f(tuple(x + 0.5 * h * k for x, k in zip(s, k1)), w1, w2)
            k3 = self._f(tuple(x + 0.5 * h * k for x, k in zip(s, k2)), w1, w2)
            k4 = self._f(tuple(x + h * k for x, k in zip(s, k3)), w1, w2)
            s = tuple(x + h / 6.0 * (p + 2.0 * q + 2.0 * r + t)
                      for x, p, q, r, t in zip(s, k1, k2, k3, k4))
        self.y1, self.y2, self.a1, self.a2 = s
        self._measure()
        return True
