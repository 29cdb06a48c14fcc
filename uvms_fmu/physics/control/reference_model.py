"""Third-order reference model for DP setpoints, with velocity and acceleration saturation.

Fossen (2011), section 10.2.1 "Reference models for trajectory generation" (the same model is
section 12.1.1 of the 2021 edition): a first-order low-pass in cascade with a mass-damper-spring,
per DOF i ::

    eta_d,i / r_i (s) = omega_i^3 / ((s + omega_i)(s^2 + 2 zeta_i omega_i s + omega_i^2))

in state-space form (jerk ``j``) ::

    j = omega^3 (r - eta_d) - (2 zeta + 1) omega^2 eta_d_dot - (2 zeta + 1) omega eta_d_ddot

with saturation elements on the acceleration and the velocity (Fossen 2011, same section, the
saturating integrator chain): ``|eta_d_ddot_i| <= a_max,i``, ``|eta_d_dot_i| <= v_max,i``. While
the velocity is saturated, an acceleration that would push it further is set to zero (otherwise
the acceleration state winds up and the reference overshoots when it leaves the limit).

Coordinates: ``eta_d = [N, E, D, phi, theta, psi]`` (m, rad), position in NED, ZYX Euler
angles (eq. 2.6); velocity and acceleration are the time derivatives of those coordinates (not
body velocities; ``dp.py`` maps them with ``J(eta)^-1``). Angles: the error ``r - eta_d`` is
wrapped to [-pi, pi) (shortest way round, so a heading change from 179 deg to -179 deg is 2 deg,
not 358 deg) and ``eta_d``'s angles are kept in [-pi, pi).

Time stepping: :func:`reference_step` advances the state over ``h`` (the controller's sampling
period) in ``ceil(h / h_sub)`` equal sub-steps of semi-implicit Euler (acceleration, then
velocity, then position, each with the new value of the one before), ``h_sub = ratio /
max(omega)`` (``reference_substep_ratio``). The setpoint ``r`` is held over ``h``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ANGLES = slice(3, 6)


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angle(s) in rad wrapped to [-pi, pi)."""
    return np.mod(np.asarray(a, float) + math.pi, 2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class ReferenceModelConfig:
    """omega: (6,) rad/s; zeta: (6,) -; v_max: (6,) m/s, rad/s; a_max: (6,) m/s^2, rad/s^2;
    substep_ratio: h_sub = substep_ratio / max(omega)."""

    omega: np.ndarray
    zeta: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    substep_ratio: float = 0.01


@dataclass(frozen=True)
class ReferenceState:
    """eta_d (6,) m, rad (NED position, Euler angles); eta_d_dot (6,); eta_d_ddot (6,)."""

    eta_d: np.ndarray
    eta_d_dot: np.ndarray
    eta_d_ddot: np.ndarray


def reference_init(eta: np.ndarray) -> ReferenceState:
    """Reference at rest at ``eta`` (6,) (bumpless start from the measured pose)."""
    eta = np.asarray(eta, float).copy()
    eta[ANGLES] = wrap_angle(eta[ANGLES])
    return ReferenceState(eta, np.zeros(6), np.zeros(6))


def reference_step(cfg: ReferenceModelConfig, state: ReferenceState, r: np.ndarray, h: float) -> ReferenceState:
    """Advance the reference model by ``h`` s towards the setpoint ``r`` (6,) (module docstring)."""
    r = np.asarray(r, float)
    if h < 0:
        raise ValueError("h must be >= 0")
    w, z = np.asarray(cfg.omega, float), np.asarray(cfg.zeta, float)
    vmax, amax = np.asarray(cfg.v_max, float), np.asarray(cfg.a_max, float)
    h_sub = cfg.substep_ratio / float(w.max())
    n = max(1, math.ceil(h / h_sub - 1e-12))
    dt = h / n
    x, v, a = state.eta_d.copy(), state.eta_d_dot.copy(), state.eta_d_ddot.copy()
    k1, k2, k3 = w**3, (2.0 * z + 1.0) * w**2, (2.0 * z + 1.0) * w
    for _ in range(n):
        e = r - x
        e[ANGLES] = wrap_angle(e[ANGLES])
        j = k1 * e - k2 * v - k3 * a
        a = np.clip(a + dt * j, -amax, amax)
        v_free = v + dt * a
        v = np.clip(v_free, -vmax, vmax)
        pushing = (v_free != v) & (np.sign(a) == np.sign(v))
        a = np.where(pushing, 0.0, a)
        x = x + dt * v
        x[ANGLES] = wrap_angle(x[ANGLES])
    return ReferenceState(x, v, a)


def linear_step_response(omega: float, zeta: float, t: np.ndarray) -> np.ndarray:
    """Unit-step response of ``omega^3 / ((s + omega)(s^2 + 2 zeta omega s + omega^2))`` (the
    model without saturation), by the exact exponential of its state-space realisation."""
    den = np.polymul([1.0, omega], [1.0, 2.0 * zeta * omega, omega**2])
    return step_from_poly(np.array([omega**3]), den, np.asarray(t, float))


def _expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of an order-18 Taylor series (numpy only;
    accurate to rounding for the small, well-scaled matrices used here)."""
    nrm = float(np.abs(A).sum(axis=1).max())
    k = max(0, int(math.ceil(math.log2(nrm))) + 1) if nrm > 0.5 else 0
    X = A / 2.0**k
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for i in range(1, 19):
        term = term @ X / i
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


def step_from_poly(num: np.ndarray, den: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Unit-step response of the strictly proper ``num(s) / den(s)`` at times ``t`` >= 0: the
    controllable canonical realisation of the polynomials, ``y(t) = C x(t)`` with
    ``[x(t); 1] = expm([[A, B], [0, 0]] t) [0; 1]`` (exact for repeated poles too)."""
    den = np.asarray(den, float)
    num = np.atleast_1d(np.asarray(num, float)) / float(den[0])
    den = den / float(den[0])
    n = len(den) - 1
    b = np.zeros(n)
    b[n - len(num) :] = num
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -den[1:][::-1]
    Aug = np.zeros((n + 1, n + 1))
    Aug[:n, :n] = A
    Aug[n - 1, n] = 1.0
    C = b[::-1]
    t = np.asarray(t, float)
    y = np.empty(t.shape)
    flat = t.ravel()
    out = y.ravel()
    # uniform grids: one exponential and repeated products; otherwise one exponential per time
    if flat.size > 2 and np.allclose(np.diff(flat), flat[1] - flat[0], rtol=1e-9, atol=0) and flat[0] >= 0:
        Phi = _expm(Aug * (flat[1] - flat[0]))
        z = _expm(Aug * flat[0])[:, n]
        for i in range(flat.size):
            out[i] = C @ z[:n]
            z = Phi @ z
    else:
        for i, ti in enumerate(flat):
            out[i] = C @ _expm(Aug * ti)[:n, n]
    return out.reshape(t.shape)


__all__ = [
    "ReferenceModelConfig",
    "ReferenceState",
    "reference_init",
    "reference_step",
    "wrap_angle",
    "linear_step_response",
]
