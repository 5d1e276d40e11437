"""HeatedTank: a pythonfmu (PyPI) Co-Simulation FMU, a process-control plant in
physical units (kelvin, watts, seconds) with the traits that defeat a naive
controller (issue 26): a one-sided actuator (the heater heats; only the losses
cool), a transport delay on the heater power, a lagging heater element,
uncertain losses, heat capacity and ambient temperature, and a noisy sensor.

    Q_a(t)     = clip(Q(t - delay), 0, Q_max)           (zero-order hold of the
                                                          commands, 0 before t = delay)
    C_h T_h'   = Q_a - k_h (T_h - T)                    heater element
    C   T'     = k_h (T_h - T) - UA (T - T_amb)         fluid
    T_meas     = T + sigma * N(0, 1)                     (one draw per step,
                                                          random.Random(noise_seed))
    T_h_meas   = T_h + sigma * N(0, 1)

The fluid and the element start at T0. The loss time constant C / UA is 100 s
at the defaults, so cooling by 40 K takes about two minutes and cannot be
hurried; heating at full power climbs about 1.5 K/s. RK4 on `n_substeps`
equal sub-steps per communication step, the applied power held over the step.
Only the standard library is imported.
"""

import math
import random

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real


class HeatedTank(Fmi2Slave):
    author = "rsddpg"
    description = (
        "A stirred tank heated through a lagging element with a transport delay: "
        "heating only, uncertain losses, heat capacity and ambient temperature, "
        "noisy sensors; SI units (K, W, s)"
    )
    license = "MIT OR Apache-2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=240.0, step_size=1.0)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Q = 0.0
        self.Q_max = 3000.0
        self.C = 2000.0
        self.UA = 20.0
        self.C_h = 200.0
        self.k_h = 50.0
        self.T_amb = 293.15
        self.delay = 3.0
        self.T0 = 293.15
        self.sigma = 0.0
        self.noise_seed = 0
        self.n_substeps = 4
        self.T = self.T0
        self.T_h = self.T0
        self.T_meas = self.T0
        self.T_h_meas = self.T0
        self.Q_applied = 0.0
        self._rng = random.Random(0)
        self._queue = []

        self.register_variable(Real("Q", causality=Fmi2Causality.input,
                                    description="heater power command [W], clipped to [0, Q_max]"))
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, desc in [
            ("Q_max", "heater power limit [W]"),
            ("C", "heat capacity of the fluid [J/K] (uncertain)"),
            ("UA", "loss conductance to ambient [W/K] (uncertain)"),
            ("C_h", "heat capacity of the heater element [J/K]"),
            ("k_h", "conductance element -> fluid [W/K]"),
            ("T_amb", "ambient temperature [K] (uncertain)"),
            ("delay", "transport delay of the heater power [s]"),
            ("T0", "initial temperature of fluid and element [K]"),
            ("sigma", "standard deviation of the sensor noise [K]"),
        ]:
            self.register_variable(Real(name, description=desc, **fixed))
        self.register_variable(Integer("noise_seed", description="seed of the sensor noise", **fixed))
        self.register_variable(Integer("n_substeps", description="RK4 sub-steps per communication step", **fixed))
        for name, desc in [
            ("T", "fluid temperature [K] (true)"),
            ("T_h", "heater element temperature [K] (true)"),
            ("T_meas", "fluid temperature as measured [K]"),
            ("T_h_meas", "element temperature as measured [K]"),
            ("Q_applied", "heater power reaching the element [W]"),
        ]:
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc))

    def exit_initialization_mode(self):
        bad = [n for n in ("Q_max", "C", "UA", "C_h", "k_h", "T_amb", "T0") if not (getattr(self, n) > 0.0)]
        bad += [n for n in ("delay", "sigma") if not (getattr(self, n) >= 0.0)]
        bad += [n for n in ("Q_max", "C", "UA", "C_h", "k_h", "T_amb", "T0", "delay", "sigma")
                if not math.isfinite(getattr(self, n))]
        if self.n_substeps < 1:
            bad.append("n_substeps")
        if bad:
            raise ValueError("HeatedTank: out of range: " + ", ".join(sorted(set(bad))))
        self.T = self.T_h = self.T0
        self.Q_applied = 0.0
        self._queue = []
        self._rng = random.Random(self.noise_seed)
        self._measure()

    def _measure(self):
        if self.sigma > 0.0:
            self.T_meas = self.T + self.sigma * self._rng.gauss(0.0, 1.0)
            self.T_h_meas = self.T_h + self.sigma * self._rng.gauss(0.0, 1.0)
        else:
            self.T_meas, self.T_h_meas = self.T, self.T_h

    def _f(self, T, T_h, q):
        flow = self.k_h * (T_h - T)
        return (flow - self.UA * (T - self.T_amb)) / self.C, (q - flow) / self.C_h

    def do_step(self, current_time, step_size):
        # The command issued at current_time reaches the element `delay`
        # later: the applied power is the latest command issued at or before
        # current_time - delay (a 1e-9 s tolerance for the float times).
        self._queue.append((current_time, self.Q))
        due = current_time - self.delay + 1e-9
        applied = None
        while self._queue and self._queue[0][0] <= due:
            applied = self._queue.pop(0)[1]
        if applied is not None:
            self.Q_applied = min(max(applied, 0.0), self.Q_max)
        q = self.Q_applied
        h = step_size / self.n_substeps
        T, T_h = self.T, self.T_h
        for _ in range(self.n_substeps):
            a1, b1 = self._f(T, T_h, q)
            a2, b2 = self._f(T + 0.5 * h * a1, T_h + 0.5 * h * b1, q)
            a3, b3 = self._f(T + 0.5 * h * a2, T_h + 0.5 * h * b2, q)
            a4, b4 = self._f(T + h * a3, T_h + h * b3, q)
            T += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            T_h += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        self.T, self.T_h = T, T_h
        self._measure()
        return True
