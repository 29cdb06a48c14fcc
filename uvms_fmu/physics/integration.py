"""The one fixed-step integrator of the FMUs: the classical fourth-order Runge-Kutta step.

Written out rather than taken from scipy: ``solve_ivp`` costs about 0.3 ms per call in set-up
alone, more than a whole FMU macro step may cost, and the FMUs integrate one macro step (or a few
sub-steps) at a time with their inputs held or extrapolated over it.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def rk4(f: Callable[..., np.ndarray], x: np.ndarray, h: float, *args) -> np.ndarray:
    """One RK4 step of ``x_dot = f(s, x, *args)`` over ``h`` (s); ``f`` receives the stage time
    offset ``s`` in ``[0, h]`` (seconds from the start of the step)."""
    k1 = f(0.0, x, *args)
    k2 = f(0.5 * h, x + 0.5 * h * k1, *args)
    k3 = f(0.5 * h, x + 0.5 * h * k2, *args)
    k4 = f(h, x + h * k3, *args)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


__all__ = ["rk4"]
