"""Toy FMU: stateless spring-damper between two masses, with direct feedthrough.

F = k (x2 - x1) + c (v2 - v1) is the force on mass 1, F2 = -F the force on mass 2.
``F_nan_time`` is a fault-injection parameter for the tests: from that time on (s) the
outputs are NaN (negative = never).
"""

import math

from uvms_fmu.fmi.interface import Var
from uvms_fmu.fmi.slave import TableSlave

_IN = ("x1", "v1", "x2", "v2")


class ToySpring(TableSlave):
    author = "uvms_fmu tests"
    description = "Spring-damper coupling, F = k (x2 - x1) + c (v2 - v1) (toy FMU)"
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.01)

    VARIABLES = (
        Var("k", "parameter", "fixed", "N/m", "spring stiffness, N/m", 10.0, min=0.0),
        Var("c", "parameter", "fixed", "N.s/m", "damping coefficient, N s/m", 0.0, min=0.0),
        Var(
            "law",
            "parameter",
            "fixed",
            "1",
            "force law: 0 = spring-damper, 1 = spring only (c ignored)",
            0,
            type="Integer",
            min=0,
            max=1,
        ),
        Var("enabled", "parameter", "fixed", "1", "false: F = 0", True, type="Boolean"),
        Var("tag", "parameter", "fixed", "1", "free-text label, must not be empty", "spring", type="String"),
        Var(
            "F_nan_time",
            "parameter",
            "fixed",
            "s",
            "fault injection: outputs are NaN from this time on, s (negative = never)",
            -1.0,
        ),
        Var("x1", "input", "continuous", "m", "position of mass 1, m, line frame", 0.0),
        Var("v1", "input", "continuous", "m/s", "velocity of mass 1, m/s, line frame", 0.0),
        Var("x2", "input", "continuous", "m", "position of mass 2, m, line frame", 0.0),
        Var("v2", "input", "continuous", "m/s", "velocity of mass 2, m/s, line frame", 0.0),
        Var("F", "output", "continuous", "N", "force on mass 1, N, line frame", 0.0, depends_on=_IN),
        Var("F2", "output", "continuous", "N", "force on mass 2 (-F), N, line frame", 0.0, depends_on=_IN),
    )

    def setup(self) -> None:
        if not self.v.tag:
            raise ValueError("parameter 'tag' is empty")

    def step(self, t: float, h: float) -> None:
        pass  # stateless: outputs follow the inputs through compute_outputs

    def compute_outputs(self) -> None:
        v = self.v
        if not v.enabled:
            f = 0.0
        elif v.law == 1:
            f = v.k * (v.x2 - v.x1)
        else:
            f = v.k * (v.x2 - v.x1) + v.c * (v.v2 - v.v1)
        if 0.0 <= v.F_nan_time <= self.time:
            f = math.nan
        v.F = f
        v.F2 = -f
