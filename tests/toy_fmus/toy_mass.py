"""Toy FMU: a point mass on a line, m x'' = F.

The state ``(x, v)`` is kept in a hidden integrator array (not an FMI variable, restored
through ``hidden_state``) and copied to the outputs; the step is exact for the force held
constant over the communication step (x += v h + F h^2/(2m), v += F h/m), so every error in a
co-simulation of these masses comes from the coupling.
"""

import numpy as np

from uvms_fmu.fmi.interface import Var
from uvms_fmu.fmi.slave import TableSlave


class ToyMass(TableSlave):
    author = "uvms_fmu tests"
    description = "Point mass on a line, m x'' = F (toy FMU for the master tests)"
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.01)

    VARIABLES = (
        Var("m", "parameter", "fixed", "kg", "mass, kg", 1.0),
        Var("x0", "parameter", "fixed", "m", "initial position, m, line frame", 0.0),
        Var("v0", "parameter", "fixed", "m/s", "initial velocity, m/s, line frame", 0.0),
        Var("F", "input", "continuous", "N", "force on the mass, N, line frame", 0.0),
        Var("x", "output", "continuous", "m", "position, m, line frame", 0.0),
        Var("v", "output", "continuous", "m/s", "velocity, m/s, line frame", 0.0),
        Var(
            "a",
            "output",
            "continuous",
            "m/s2",
            "acceleration F/m, m/s2, line frame (direct feedthrough of F)",
            0.0,
            depends_on=("F",),
        ),
    )

    def setup(self) -> None:
        if not self.v.m > 0.0:
            raise ValueError(f"parameter 'm' = {self.v.m} kg must be > 0")
        self._xv = np.array([self.v.x0, self.v.v0])
        self.v.x, self.v.v = self._xv

    def step(self, t: float, h: float) -> None:
        acc = self.v.F / self.v.m
        xv = self._xv
        xv[0] += xv[1] * h + 0.5 * acc * h * h
        xv[1] += acc * h
        self.v.x, self.v.v = xv

    def compute_outputs(self) -> None:
        self.v.a = self.v.F / self.v.m

    def hidden_state(self):
        return {"xv": self._xv}

    def restore_hidden_state(self, s) -> None:
        self._xv = s["xv"]
