"""Dynamic-positioning controller: nonlinear PID in the body frame with restoring-force
compensation, reference model, anti-windup, arm-wrench feed-forward, sampled-data form.

Coordinates (docs/glossary.md): ``eta = [N, E, D, phi, theta, psi]`` (m, rad; NED position of
CO and ZYX Euler angles, eq. 2.6), ``nu = [u, v, w, p, q, r]`` body velocity at CO, ``tau``
(6,) N, N m in b at CO. ``J(eta) = diag(R_nb(Theta), T_Theta(Theta))`` (eq. 2.19-2.21),
``eta_dot = J(eta) nu``.

Control law (Fossen 2011, section 12.2, MIMO nonlinear PID with gravity/buoyancy compensation
``tau = g(eta) - J^T(eta) (K_p eta~ + K_d eta~_dot + K_i int eta~)``, here with the gains
applied after the transformation to the body frame as in Fossen's DP form
``tau = -K_p R^T eta~ - K_d nu~ - K_i R^T int eta~``)::

    eta~   = eta - eta_d            (angles wrapped to [-pi, pi): shortest way)
    nu_d   = J(eta)^-1 eta_d_dot,   nu~ = nu - nu_d
    z      = int eta~ dt            (NED / Euler coordinates, integrated at the samples)
    tau_cmd = c * g(eta) - K_p J^T(eta) eta~ - K_d nu~ - K_i J^T(eta) z
              + [M J^-1(eta) eta_d_ddot + D_L nu_d]      (reference feed-forward, optional)
              - tau_ff

* ``c`` (6,) in {0, 1}: which restoring forces ``g(eta)`` (eq. 3.9, from the vehicle model's
  W, B, r_g, r_b) are compensated; the tuning rule counts the uncompensated stiffness.
* The attitude error is the Euler-angle error mapped by ``T_Theta^T`` (the transpose of
  ``J``'s attitude block: a generalised force in Euler coordinates times ``T_Theta^T`` is the
  body moment doing the same work). ``J`` is singular at pitch +-90 deg; the controller refuses
  ``|cos theta| < pitch_singularity_margin`` (a metacentrically stable ROV stays far from it).
* The feed-forward neglects ``J_dot`` in ``nu_d_dot = J^-1 (eta_d_ddot - J_dot nu_d)``
  (second order in the small DP rates).
* ``tau_ff`` (6,) N, N m, b at CO, is the predicted *external* wrench on the vehicle, the arm's
  ``tau_manipulator`` of eq. 3.1 (measured at the mount, from the arm model, or the observer's
  ``d_hat``): it enters the vehicle's equation on the right-hand side as ``+tau_manipulator``,
  so the controller *subtracts* it: ``tau_cmd = ... - tau_ff``.

Anti-windup (two mechanisms): clamping ``|K_i,i z_i| <= integral_limit_fraction x`` the
single-DOF thrust capacity ``sum_j |T_ij| f_max``; and conditional integration: while the
allocation saturates a thruster, ``z_i`` is not integrated in a DOF where ``eta~_i`` has the sign
of ``z_i`` (integration would increase ``|z_i|``).

Sampled data: the controller runs at ``t_k = t_0 + k T_s`` (``sample_period``). At a sample it
reads the inputs of that instant, computes ``tau_cmd`` with the reference state and integral of
``t_k``, allocates it, then advances the reference model by ``T_s`` (setpoint held) and the
integral by forward Euler ``z_k+1 = z_k + T_s eta~_k``. Between samples all outputs are held
(zero-order hold). :func:`dp_update` runs a sample when ``t >= t_next`` (at most one per call;
if the caller's step is longer than ``T_s`` the controller runs once per call, i.e. at the
caller's rate, and its integral uses ``T_s``: the adapter must call at least every ``T_s``).
State is an immutable :class:`DPState`: keeping the previous object is a rollback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from uvms_fmu.physics.rotations import cross3, euler_rate_matrix, euler_to_rot
from uvms_fmu.physics.vehicle import VehicleModel
from uvms_fmu.physics.control.allocation import AllocationResult, allocate, single_dof_capacity, weighted_pseudo_inverse
from uvms_fmu.physics.control.config import load_dp_parameters
from uvms_fmu.physics.control.reference_model import (
    ReferenceModelConfig,
    ReferenceState,
    reference_init,
    reference_step,
    wrap_angle,
)
from uvms_fmu.physics.control.tuning import PIDGains, tune_vehicle


@dataclass(frozen=True)
class DPConfig:
    """Everything the controller needs, derived once from the vehicle model and dp.toml.

    gains: :class:`PIDGains`; sample_period s; restoring_compensation (6,) 0/1; integral_limit
    (6,) N, N m (bound of ``|K_i z_i|``); reference: :class:`ReferenceModelConfig` or None (then
    the setpoint is used directly, with zero reference velocity and acceleration); T_thr (6, 7);
    T_pinv (7, 6); f_max (7,) N; the allocation weights; M (6, 6) = M_RB + M_A; D_L (6,);
    W, B N; r_g, r_b (3,) m.
    """

    gains: PIDGains
    sample_period: float
    restoring_compensation: np.ndarray
    integral_limit: np.ndarray
    conditional_integration: bool
    reference_feedforward: bool
    reference: ReferenceModelConfig | None
    T_thr: np.ndarray
    T_pinv: np.ndarray
    f_max: np.ndarray
    thrust_weight: np.ndarray
    wrench_weight: np.ndarray
    regularisation: float
    saturation_tolerance: float
    max_iterations: int
    M: np.ndarray
    D_L: np.ndarray
    W: float
    B: float
    r_g: np.ndarray
    r_b: np.ndarray
    time_tolerance: float
    pitch_margin: float


def build_config(
    model: VehicleModel,
    dp: Mapping | None = None,
    gains: PIDGains | None = None,
    use_reference_model: bool = True,
) -> DPConfig:
    """:class:`DPConfig` from the vehicle model and the entries of :func:`load_dp_parameters`
    (default file if None). ``gains`` replaces the tuned gains (:func:`tune_vehicle`)."""
    dp = load_dp_parameters() if dp is None else dp
    v = {k: (e.value if hasattr(e, "value") else e) for k, e in dp.items()}
    c = np.asarray(v["restoring_compensation"], float)
    if gains is None:
        gains = tune_vehicle(model, v["omega_n"], v["zeta"], v["ki_ratio"], c)
    T = np.asarray(model.T_thr, float)
    fmax = np.full(T.shape[1], float(model.f_max))
    ref = None
    if use_reference_model:
        ref = ReferenceModelConfig(
            np.asarray(v["reference_omega"], float),
            np.asarray(v["reference_zeta"], float),
            np.asarray(v["reference_velocity_max"], float),
            np.asarray(v["reference_acceleration_max"], float),
            float(v["reference_substep_ratio"]),
        )
    wf = np.asarray(v["allocation_thrust_weight"], float)
    return DPConfig(
        gains=gains,
        sample_period=float(v["sample_period"]),
        restoring_compensation=c,
        integral_limit=float(v["integral_limit_fraction"]) * single_dof_capacity(T, fmax),
        conditional_integration=bool(v["conditional_integration"]),
        reference_feedforward=bool(v["reference_feedforward"]),
        reference=ref,
        T_thr=T,
        T_pinv=weighted_pseudo_inverse(T, wf),
        f_max=fmax,
        thrust_weight=wf,
        wrench_weight=np.asarray(v["allocation_wrench_weight"], float),
        regularisation=float(v["allocation_regularisation"]),
        saturation_tolerance=float(v["allocation_saturation_tolerance"]),
        max_iterations=int(v["allocation_max_iterations"]),
        M=model.M_RB + model.M_A,
        D_L=np.asarray(model.D_L, float),
        W=float(model.W),
        B=float(model.B),
        r_g=np.asarray(model.r_g, float),
        r_b=np.asarray(model.r_b, float),
        time_tolerance=float(v["time_tolerance"]),
        pitch_margin=float(v["pitch_singularity_margin"]),
    )


@dataclass(frozen=True)
class DPState:
    """Controller state and held outputs.

    t_next s: time of the next sample; z (6,) m s, rad s: integral of eta~ (NED/Euler);
    ref: :class:`ReferenceState`; tau_cmd (6,) N, N m: commanded wrench (b at CO); f (7,) N;
    tau_achieved (6,) ``T f``; saturated (7,) bool; error (6,) eta~ at the last sample.
    """

    t_next: float
    z: np.ndarray
    ref: ReferenceState
    tau_cmd: np.ndarray
    f: np.ndarray
    tau_achieved: np.ndarray
    saturated: np.ndarray
    error: np.ndarray


def _jacobian_blocks(cfg: DPConfig, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    phi, theta, psi = (float(a) for a in eta[3:6])
    if abs(math.cos(theta)) < cfg.pitch_margin:
        raise ValueError(f"pitch {theta:.6f} rad too close to +-pi/2: Euler-angle transformation singular")
    return euler_to_rot(phi, theta, psi), euler_rate_matrix(phi, theta)


def restoring(cfg: DPConfig, eta: np.ndarray) -> np.ndarray:
    """``g(eta)`` (6,) N, N m in b (eq. 3.9) of the controller's vehicle model: the expression
    of :func:`uvms_fmu.physics.vehicle.restoring_force`, ``-[(W - B) k; (W r_g - B r_b) x k]`` with
    ``k = R_nb^T e_z``, written with a scalar cross product (np.cross costs ~60 us)."""
    k = euler_to_rot(*(float(a) for a in eta[3:6]))[2]
    a = cfg.W * cfg.r_g - cfg.B * cfg.r_b
    mom = cross3(a, k)
    return -np.concatenate([(cfg.W - cfg.B) * k, mom])


def pid_wrench(
    cfg: DPConfig,
    eta: np.ndarray,
    nu: np.ndarray,
    ref: ReferenceState,
    z: np.ndarray,
    tau_ff: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The control law of the module docstring: ``(tau_cmd (6,), eta~ (6,))``.

    eta (6,) measured pose; nu (6,) measured body velocity; ref: reference (eta_d, eta_d_dot,
    eta_d_ddot); z (6,) integral state; tau_ff (6,) external wrench to cancel (default 0).
    """
    eta = np.asarray(eta, float)
    nu = np.asarray(nu, float)
    R, T_th = _jacobian_blocks(cfg, eta)
    e = eta - ref.eta_d
    e[3:] = wrap_angle(e[3:])
    Jt_e = np.concatenate([R.T @ e[:3], T_th.T @ e[3:]])
    Jt_z = np.concatenate([R.T @ z[:3], T_th.T @ z[3:]])
    T_inv = np.linalg.inv(T_th)
    nu_d = np.concatenate([R.T @ ref.eta_d_dot[:3], T_inv @ ref.eta_d_dot[3:]])
    g = cfg.gains
    tau = cfg.restoring_compensation * restoring(cfg, eta) - g.Kp * Jt_e - g.Kd * (nu - nu_d) - g.Ki * Jt_z
    if cfg.reference_feedforward:
        nu_d_dot = np.concatenate([R.T @ ref.eta_d_ddot[:3], T_inv @ ref.eta_d_ddot[3:]])
        tau = tau + cfg.M @ nu_d_dot + cfg.D_L * nu_d
    if tau_ff is not None:
        tau = tau - np.asarray(tau_ff, float)
    return tau, e


def dp_init(cfg: DPConfig, eta: np.ndarray, t0: float = 0.0, z0: np.ndarray | None = None) -> DPState:
    """State at ``t0`` with the reference at rest at the measured ``eta`` (bumpless start) and
    the integral ``z0`` (default 0; see :func:`preload_integral`). First sample at ``t0``."""
    z = np.zeros(6) if z0 is None else np.asarray(z0, float).copy()
    return DPState(
        float(t0),
        z,
        reference_init(eta),
        np.zeros(6),
        np.zeros(cfg.T_thr.shape[1]),
        np.zeros(6),
        np.zeros(cfg.T_thr.shape[1], bool),
        np.zeros(6),
    )


def preload_integral(cfg: DPConfig, eta: np.ndarray, tau_hold: np.ndarray) -> np.ndarray:
    """Integral state ``z`` (6,) such that, at rest at the setpoint ``eta`` (eta~ = 0, nu = 0),
    the integral term supplies ``tau_hold`` (6,) N, N m in b beyond ``c g(eta)``: solves
    ``-K_i J^T(eta) z = tau_hold`` (trim start). DOFs with ``K_i = 0`` get ``z = 0``."""
    R, T_th = _jacobian_blocks(cfg, np.asarray(eta, float))
    Ki = cfg.gains.Ki
    with np.errstate(divide="ignore", invalid="ignore"):
        Jt_z = np.where(Ki > 0, -np.asarray(tau_hold, float) / Ki, 0.0)
    return np.concatenate([R @ Jt_z[:3], np.linalg.solve(T_th.T, Jt_z[3:])])


def allocate_wrench(cfg: DPConfig, tau: np.ndarray) -> AllocationResult:
    """:func:`allocation.allocate` with the configuration's matrix, bounds and weights."""
    return allocate(
        cfg.T_thr,
        tau,
        cfg.f_max,
        cfg.thrust_weight,
        cfg.wrench_weight,
        cfg.regularisation,
        cfg.saturation_tolerance,
        cfg.max_iterations,
        T_pinv=cfg.T_pinv,
    )


def dp_sample(
    cfg: DPConfig,
    state: DPState,
    eta: np.ndarray,
    nu: np.ndarray,
    setpoint: np.ndarray,
    tau_ff: np.ndarray | None = None,
) -> DPState:
    """One controller sample at ``state.t_next`` (module docstring): command, allocation,
    anti-windup integral update, reference-model advance. setpoint (6,) ``[N, E, D, phi,
    theta, psi]`` m, rad."""
    Ts = cfg.sample_period
    tau, e = pid_wrench(cfg, eta, nu, state.ref, state.z, tau_ff)
    res = allocate_wrench(cfg, tau)
    dz = Ts * e
    if cfg.conditional_integration and res.saturated.any():
        dz = np.where(np.sign(e) * np.sign(state.z) > 0, 0.0, dz)
    Ki = cfg.gains.Ki
    with np.errstate(divide="ignore"):
        zmax = np.where(Ki > 0, cfg.integral_limit / np.where(Ki > 0, Ki, 1.0), np.inf)
    z = np.clip(state.z + dz, -zmax, zmax)
    setpoint = np.asarray(setpoint, float)
    if cfg.reference is not None:
        ref = reference_step(cfg.reference, state.ref, setpoint, Ts)
    else:
        sp = setpoint.copy()
        sp[3:] = wrap_angle(sp[3:])
        ref = ReferenceState(sp, np.zeros(6), np.zeros(6))
    return DPState(state.t_next + Ts, z, ref, tau, res.f, res.tau_achieved, res.saturated, e)


def dp_update(
    cfg: DPConfig,
    state: DPState,
    t: float,
    eta: np.ndarray,
    nu: np.ndarray,
    setpoint: np.ndarray,
    tau_ff: np.ndarray | None = None,
) -> DPState:
    """Sampled-data wrapper: runs :func:`dp_sample` if a sample is due at time ``t`` (s),
    otherwise returns ``state`` unchanged (outputs held). If ``t`` has passed several sample
    instants (caller slower than ``T_s``), one sample runs and ``t_next`` moves to the first
    instant after ``t``."""
    Ts = cfg.sample_period
    if t < state.t_next - cfg.time_tolerance * Ts:
        return state
    new = dp_sample(cfg, state, eta, nu, setpoint, tau_ff)
    if new.t_next <= t + cfg.time_tolerance * Ts:
        k = math.floor((t - state.t_next) / Ts + cfg.time_tolerance) + 1
        new = replace(new, t_next=state.t_next + k * Ts)
    return new


__all__ = [
    "DPConfig",
    "DPState",
    "build_config",
    "pid_wrench",
    "dp_init",
    "dp_sample",
    "dp_update",
    "preload_integral",
    "allocate_wrench",
    "restoring",
]
