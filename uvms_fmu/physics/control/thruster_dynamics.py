"""Thruster dynamics on the vehicle side: a first-order lag with a rate limit per thruster.

Model (per thruster i, force f_i in N, commanded force f_cmd,i held constant over a step)::

    f_dot = clip((f_cmd - f) / T_f, -r_max, r_max)

``T_f`` the time constant (s), ``r_max`` the rate limit (N/s); parameters in
``control/data/dp.toml`` (``thruster_time_constant``, ``thruster_rate_limit``, both
assumptions: the thesis gives no thruster data). :func:`thruster_step` advances it *exactly* for
a constant command: while ``|f_cmd - f| > r_max T_f`` the force ramps at ``r_max``, then it
decays exponentially, ``e(t) = e_1 exp(-(t - t_1) / T_f)``. ``T_f = 0`` gives a pure rate
limiter, ``r_max = inf`` a pure lag. The lag never overshoots the command.
"""

from __future__ import annotations

import numpy as np


def thruster_step(
    f: np.ndarray,
    f_cmd: np.ndarray,
    h: float,
    time_constant: float | np.ndarray,
    rate_limit: float | np.ndarray,
) -> np.ndarray:
    """Thruster forces (7,) N after ``h`` s of the rate-limited first-order lag (module docstring).

    f, f_cmd: (n,) N; h >= 0 s; time_constant: scalar or (n,) s >= 0; rate_limit: scalar or
    (n,) N/s > 0 (``inf`` allowed). Exact for ``f_cmd`` constant over the step.
    """
    f = np.asarray(f, float)
    f_cmd = np.asarray(f_cmd, float)
    if h < 0:
        raise ValueError("h must be >= 0")
    Tf = np.broadcast_to(np.asarray(time_constant, float), f.shape)
    r = np.broadcast_to(np.asarray(rate_limit, float), f.shape)
    if np.any(Tf < 0) or np.any(r <= 0):
        raise ValueError("time_constant must be >= 0 and rate_limit > 0")
    if h == 0:
        return f.copy()
    e0 = f_cmd - f
    s = np.sign(e0)
    a0 = np.abs(e0)
    knee = r * Tf  # |error| below which the lag, not the rate limit, sets the rate
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(a0 > knee, (a0 - knee) / r, 0.0)  # time spent on the ramp
        a1 = np.where(a0 > knee, knee, a0)  # |error| when the ramp ends
        rest = np.maximum(h - t1, 0.0)
        decay = np.where(Tf > 0, np.exp(-rest / np.where(Tf > 0, Tf, 1.0)), 0.0)
        a_ramp = a0 - r * np.minimum(h, t1)
        a = np.where(h <= t1, a_ramp, a1 * decay)
    return f_cmd - s * a


__all__ = ["thruster_step"]
