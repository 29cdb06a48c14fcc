"""Disturbance observer: the external (arm) wrench at CO from the vehicle model and measured nu.

Generalised-momentum observer (De Luca & Mattone 2003, for manipulators; the disturbance-
observer idea Ryu, Kwon & Lee 2001 used on a UVMS, thesis ch. 2). It needs no acceleration
measurement. With the constant ``M = M_RB + M_A`` the vehicle model of eq. 3.30 (as in
:func:`uvms_fmu.physics.vehicle.accelerations`, current terms included) reads ::

    p = M nu,      p_dot = tau_thr + tau_ext + rho(q, nu)

``rho = -(C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(q)) + M_A nu_c_dot`` is computed as
``M @ accelerations(model, quat, nu, 0, v_c_n)`` (the model with zero force), ``tau_thr`` (6,)
is the thrusters' wrench (the *achieved* one, ``T f`` of the thruster model or allocation) and
``tau_ext`` (6,) the unknown wrench (the arm's, plus model error). The observer ::

    d_hat(t) = K_O [ p(t) - p(0) - int_0^t (tau_thr + rho + d_hat) ds ]

gives ``d_hat_dot = K_O (tau_ext - d_hat)``: a first-order low-pass of the true disturbance per
DOF with gain ``K_O`` (1/s, diagonal, ``observer_gain``). Discrete form (sampling period h, the
integral by the trapezoidal rule with the implicit ``d_hat`` term solved exactly, since K_O is
diagonal) ::

    I_k+1 = I_k + h/2 (phi_k + u_k+1 + d_hat_k+1),    u = tau_thr + rho,  phi_k = u_k + d_hat_k
    d_hat_k+1 = K_O (p_k+1 - p_0 - I_k - h/2 (phi_k + u_k+1)) / (1 + K_O h / 2)

All vectors (6,) in b at CO, N and N m. ``tau_thr`` is held between samples (its value at
sample k+1 is used for the interval), the quadrature error is O(h^2) in the estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObserverState:
    """p0 (6,) initial momentum; integral (6,) ``I_k``; phi (6,) ``u_k + d_hat_k``; d_hat (6,)
    estimate of tau_ext (N, N m, b at CO)."""

    p0: np.ndarray
    integral: np.ndarray
    phi: np.ndarray
    d_hat: np.ndarray


def _rho(model, quat, nu, v_c_n):
    from uvms_fmu.physics.vehicle import accelerations

    return (model.M_RB + model.M_A) @ accelerations(
        model, np.asarray(quat, float), np.asarray(nu, float), np.zeros(6), np.asarray(v_c_n, float)
    )


def observer_init(
    model, quat: np.ndarray, nu: np.ndarray, tau_thr: np.ndarray, gain: np.ndarray, v_c_n=np.zeros(3), d_hat0=None
) -> ObserverState:
    """Observer at the first sample. ``d_hat0`` (6,) preloads the estimate (e.g. the arm's
    static wrench at a trim start), default zero: ``I_0 = -d_hat0 / K_O`` so that
    ``d_hat_0 = K_O (p_0 - p_0 - I_0) = d_hat0``."""
    M = model.M_RB + model.M_A
    nu = np.asarray(nu, float)
    K = np.asarray(gain, float)
    d0 = np.zeros(6) if d_hat0 is None else np.asarray(d_hat0, float)
    u = np.asarray(tau_thr, float) + _rho(model, quat, nu, v_c_n)
    return ObserverState(M @ nu, -d0 / K, u + d0, d0)


def observer_step(
    model,
    state: ObserverState,
    quat: np.ndarray,
    nu: np.ndarray,
    tau_thr: np.ndarray,
    h: float,
    gain: np.ndarray,
    v_c_n=np.zeros(3),
) -> ObserverState:
    """Advance the observer by one sample of ``h`` s with the new measurement ``quat`` (4,),
    ``nu`` (6,) and the thrusters' wrench ``tau_thr`` (6,) over the interval (module docstring);
    ``gain`` (6,) 1/s is ``K_O``, ``v_c_n`` (3,) m/s the current in NED the model assumes."""
    K = np.asarray(gain, float)
    M = model.M_RB + model.M_A
    nu = np.asarray(nu, float)
    u = np.asarray(tau_thr, float) + _rho(model, quat, nu, v_c_n)
    p = M @ nu
    base = state.integral + 0.5 * h * (state.phi + u)
    d_hat = K * (p - state.p0 - base) / (1.0 + 0.5 * h * K)
    integral = base + 0.5 * h * d_hat
    return ObserverState(state.p0, integral, u + d_hat, d_hat)


__all__ = ["ObserverState", "observer_init", "observer_step"]
