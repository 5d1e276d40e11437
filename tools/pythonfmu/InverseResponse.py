"""InverseResponse: a pythonfmu (PyPI) Co-Simulation FMU, a process with an
inverse response (a right-half-plane zero, as a boiler drum's level or a
reactor's temperature), the classic plant on which a PID must be detuned
(issue 26): a step up of the input first drives the output down.

    v      = clip(u, -1, 1)
    T1 x1' = K v - x1
    T2 x2' = x1 - x2
    y      = x2 - Tz x2'          (Y / V = K (1 - Tz s) / ((1 + T1 s)(1 + T2 s)))
    y_meas = y + sigma N(0, 1),  x1_meas = x1 + sigma N(0, 1)
             (one draw per step each, random.Random(noise_seed))

The plant starts at rest at y0 (x1 = x2 = y0); holding it there takes
u = y0 / K. K and Tz are the uncertain parameters a task draws. RK4 on
`n_substeps` sub-steps per communication step, the input held over the step.
Only the standard library is imported.
"""

import math
import random

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real


class InverseResponse(Fmi2Slave):
    author = "rsddpg"
    description = (
        "A second-order process with a right-half-plane zero (inverse response), "
        "a saturated input, uncertain gain and zero, noisy measurements"
    )
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.K = 1.0
        self.T1 = 1.0
        self.T2 = 2.0
        self.Tz = 1.5
        self.y0 = 0.0
        self.sigma = 0.0
        self.noise_seed = 0
        self.n_substeps = 4
        self.x1 = 0.0
        self.x2 = 0.0
        self.y = 0.0
        self.y_meas = 0.0
        self.x1_meas = 0.0
        self._rng = random.Random(0)

        self.register_variable(Real("u", causality=Fmi2Causality.input,
                                    description="command, clipped to [-1, 1]"))
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, desc in [
            ("K", "static gain (uncertain)"),
            ("T1", "first time constant [s]"),
            ("T2", "second time constant [s]"),
            ("Tz", "time constant of the right-half-plane zero [s] (uncertain)"),
            ("y0", "initial output, at rest"),
            ("sigma", "standard deviation of the measurement noise"),
        ]:
            self.register_variable(Real(name, description=desc, **fixed))
        self.register_variable(Integer("noise_seed", description="seed of the measurement noise", **fixed))
        self.register_variable(Integer("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("y", "output (true)"),
            ("x1", "first lag's state (true)"),
            ("y_meas", "output as measured"),
            ("x1_meas", "first lag's state as measured"),
        ]:
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("T1", "T2") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("Tz", "sigma") if not (getattr(self, n) >= 0.0)]
        bad += [n for n in ("K", "T1", "T2", "Tz", "y0", "sigma") if not math.isfinite(getattr(self, n))]
        if self.K == 0.0:
            bad.append("K")
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("InverseResponse: out of range: " + ", ".join(sorted(set(bad))))
        self.x1 = self.x2 = self.y0
        self._rng = random.Random(self.noise_seed)
        self._output()

    def _output(self):
        self.y = self.x2 - self.Tz * (self.x1 - self.x2) / self.T2
        if self.sigma > 0.0:
            self.y_meas = self.y + self.sigma * self._rng.gauss(0.0, 1.0)
            self.x1_meas = self.x1 + self.sigma * self._rng.gauss(0.0, 1.0)
        else:
            self.y_meas, self.x1_meas = self.y, self.x1

    def _f(self, x1, x2, v):
        return (self.K * v - x1) / self.T1, (x1 - x2) / self.T2

    def do_step(self, current_time, step_size):
        v = min(max(self.u, -1.0), 1.0)
        h = step_size / self.n_substeps
        x1, x2 = self.x1, self.x2
        for _ in range(self.n_substeps):
            a1, b1 = self._f(x1, x2, v)
            a2, b2 = self._f(x1 + 0.5 * h * a1, x2 + 0.5 * h * b1, v)
            a3, b3 = self._f(x1 + 0.5 * h * a2, x2 + 0.5 * h * b2, v)
            a4, b4 = self._f(x1 + h * a3, x2 + h * b3, v)
            x1 += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            x2 += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        self.x1, self.x2 = x1, x2
        self._output()
        return True
