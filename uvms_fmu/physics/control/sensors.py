"""Sensor models of the DP controller's measurements (issue 10 item 3): white Gaussian noise on
position, attitude and the force-torque sensor, and a pure delay of the force-torque sensor.
Both are off by default (zero standard deviations, zero delay).

Noise is reproducible and rollback-safe without a stored generator state: the sample ``k`` of a
run with seed ``s`` draws from ``numpy.random.default_rng([s, k])`` (a SeedSequence of the two
integers, NumPy's documented way to derive independent streams), so re-running a sample after an
``fmi2SetFMUstate`` gives the same noise. The delay is a line of ``n`` past samples
(``n = round(delay / T_s)``, the delay rounded to whole sampling periods): the value used at
sample k is the one read at sample k - n (the first reading until n samples have passed).
"""

from __future__ import annotations

import numpy as np


def noise(seed: int, k: int, sigma: np.ndarray) -> np.ndarray:
    """Gaussian noise of standard deviations ``sigma`` (n,) for sample ``k`` of stream ``seed``;
    zeros (and no draw) where every sigma is 0."""
    sigma = np.asarray(sigma, float)
    if not sigma.any():
        return np.zeros(sigma.shape)
    return sigma * np.random.default_rng([int(seed), int(k)]).standard_normal(sigma.shape)


def delay_samples(delay: float, sample_period: float) -> int:
    """Whole sampling periods of a delay (s): ``round(delay / T_s)``, >= 0."""
    if delay < 0:
        raise ValueError(f"delay {delay} s must be >= 0")
    return int(round(delay / sample_period))


def delay_line(line: np.ndarray | None, x: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Push ``x`` (m,) into a delay line of ``n`` past values (``line`` (n, m) or None at the
    first sample, then filled with ``x``); returns ``(value n samples ago, new line)``. ``n = 0``:
    ``x`` itself and an empty line."""
    x = np.asarray(x, float)
    if n == 0:
        return x.copy(), np.zeros((0, x.size))
    if line is None or len(line) != n:
        line = np.tile(x, (n, 1))
    out = line[0].copy()
    return out, np.vstack([line[1:], x[None, :]])


__all__ = ["noise", "delay_samples", "delay_line"]
