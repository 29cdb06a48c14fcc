"""Arm motion planning (issue 11, item 1): joint-space paths through waypoints under velocity and
acceleration limits, and task-space moves of the end effector.

Joint space (Siciliano et al. 2009, section 4.2.2, "sequence of points"): one quintic polynomial
per segment and joint, all joints of a segment sharing its duration (synchronised), with the
waypoint rates of the "computed velocities" rule (eq. 4.24 there)

    v_k = 0                          if sign(s_k) != sign(s_{k+1})
    v_k = (s_k + s_{k+1}) / 2        otherwise,     s_k = (q_k - q_{k-1}) / T_k,

zero rate at the first and last waypoint, zero acceleration at every waypoint; so position, rate
and acceleration are continuous. Time scaling: each segment starts at the shortest duration of a
rest-to-rest quintic within the limits (peak rate 15/8 |dq|/T, peak acceleration
10/sqrt(3) |dq|/T^2) and is stretched until the exact extrema of its rate and acceleration
polynomials (roots of their derivatives) are within the limits; a final common stretch
``T -> lambda T`` (rates scale by 1/lambda, accelerations by 1/lambda^2, exactly) guarantees
them.

Task space: the end effector moves on a straight line with the orientation turning about a
fixed axis (rotation vector interpolation), both on the quintic time law, tracked by closed-loop
inverse kinematics with damped least squares (Siciliano et al. 2009, eq. 3.70 with the DLS
inverse of eq. 3.59, variable damping of section 3.7.1); manipulability ``sqrt(det(J J^T))``
(Yoshikawa, section 4.3.1 of the thesis) is reported along the path.

Units: rad, rad/s, rad/s^2, s, m; task-space quantities in frame 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_fmu.physics.manipulator import ArmModel, forward_kinematics, jacobian
from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.intervention.ik import (
    dls_solve,
    pose_error,
    rotation_matrix,
    rotation_vector,
    solve_ik,
    variable_damping,
    wrap_joints,
)

_QUINTIC_V = 15.0 / 8.0  # peak rate of a rest-to-rest quintic per unit dq/T
_QUINTIC_A = 10.0 / math.sqrt(3.0)  # peak acceleration per unit dq/T^2


@dataclass(frozen=True)
class JointPath:
    """Piecewise-quintic joint path.

    ``times`` (n,) s: waypoint times (``times[0]`` the start); ``waypoints`` (n, 6) rad;
    ``rates`` (n, 6) rad/s at the waypoints; ``coeffs`` (n-1, 6, 6): per segment and joint the
    coefficients ``b_0..b_5`` of ``q(sigma) = sum b_k sigma^k`` in normalised time
    ``sigma = (t - times[k]) / T_k`` in [0, 1]. Before ``times[0]`` and after ``times[-1]`` the
    path holds its end points at rest. Call it (``path(t)``) or :func:`sample_path`.
    """

    times: np.ndarray
    waypoints: np.ndarray
    rates: np.ndarray
    coeffs: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return sample_path(self, t)


def _quintic_coeffs(q0, q1, v0, v1, T):
    """Normalised coefficients (..., 6) of the quintic with q, rate v, zero acceleration at both
    ends over duration T (rates in rad/s)."""
    h = q1 - q0
    w0, w1 = v0 * T, v1 * T  # rates per unit sigma
    b = np.zeros(np.shape(h) + (6,))
    b[..., 0] = q0
    b[..., 1] = w0
    b[..., 3] = 10 * h - 6 * w0 - 4 * w1
    b[..., 4] = -15 * h + 8 * w0 + 7 * w1
    b[..., 5] = 6 * h - 3 * w0 - 3 * w1
    return b


def sample_path(path: JointPath, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, qd, qdd)`` (6,) each, rad, rad/s, rad/s^2, of ``path`` at time ``t`` s."""
    tk = path.times
    if t <= tk[0]:
        return path.waypoints[0].copy(), np.zeros(6), np.zeros(6)
    if t >= tk[-1]:
        return path.waypoints[-1].copy(), np.zeros(6), np.zeros(6)
    k = int(np.searchsorted(tk, t, side="right")) - 1
    T = tk[k + 1] - tk[k]
    s = (t - tk[k]) / T
    b = path.coeffs[k]
    sp = np.array([1.0, s, s * s, s**3, s**4, s**5])
    q = b @ sp
    qd = (b[:, 1:] @ (np.arange(1, 6) * sp[:5])) / T
    qdd = (b[:, 2:] @ (np.array([2.0, 6.0, 12.0, 20.0]) * sp[:4])) / T**2
    return q, qd, qdd


def _segment_peaks(b: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact max |qd| and |qdd| (6,) of one segment's quintics over sigma in [0, 1]."""
    vmax, amax = np.zeros(6), np.zeros(6)
    for j in range(6):
        c = b[j]
        dv = np.array([1, 2, 3, 4, 5.0]) * c[1:]  # rate poly (per sigma), ascending
        da = np.array([1, 2, 3, 4.0]) * dv[1:]  # acceleration poly
        dj = np.array([1, 2, 3.0]) * da[1:]  # jerk poly
        for poly, deriv, out in ((dv, da, vmax), (da, dj, amax)):
            cand = [0.0, 1.0]
            if np.any(deriv[1:] != 0):
                r = np.roots(deriv[::-1])
                cand += [x.real for x in r if abs(x.imag) < 1e-12 and 0.0 < x.real < 1.0]
            vals = np.polynomial.polynomial.polyval(np.array(cand), poly)
            out[j] = float(np.abs(vals).max())
    return vmax / T, amax / T**2


def path_peaks(path: JointPath) -> tuple[np.ndarray, np.ndarray]:
    """Exact largest |qd| (6,) rad/s and |qdd| (6,) rad/s^2 of ``path`` over its whole duration."""
    vm, am = np.zeros(6), np.zeros(6)
    for k in range(len(path.times) - 1):
        v, a = _segment_peaks(path.coeffs[k], path.times[k + 1] - path.times[k])
        vm, am = np.maximum(vm, v), np.maximum(am, a)
    return vm, am


def _waypoint_rates(W, T):
    s = np.diff(W, axis=0) / T[:, None]  # (n-1, 6) mean slopes
    V = np.zeros_like(W)
    same = np.sign(s[:-1]) == np.sign(s[1:])
    V[1:-1] = np.where(same & (s[:-1] != 0), 0.5 * (s[:-1] + s[1:]), 0.0)
    return V


def _build(W, T, t_start):
    V = _waypoint_rates(W, T)
    coeffs = _quintic_coeffs(W[:-1], W[1:], V[:-1], V[1:], T[:, None])
    times = t_start + np.concatenate([[0.0], np.cumsum(T)])
    return JointPath(times, W.copy(), V, coeffs)


def plan_joint_path(
    waypoints: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    t_start: float = 0.0,
    min_duration: float = 1e-3,
    max_iter: int = 100,
    dwell: float = 0.0,
) -> JointPath:
    """Smooth path (module docstring) through ``waypoints`` (n, 6) rad, n >= 1, starting at rest
    at ``t_start`` s and ending at rest, with |qd_j| <= ``v_max[j]`` (6,) rad/s and
    |qdd_j| <= ``a_max[j]`` (6,) rad/s^2 everywhere; every segment lasts at least
    ``min_duration`` s. Consecutive equal waypoints are kept (a pause of ``min_duration``).
    ``dwell`` > 0 s: the path rests at every intermediate waypoint for at least ``dwell`` s (the
    waypoint repeated, a segment of zero motion; the computed-velocities rule then gives zero
    rate there)."""
    W = np.atleast_2d(np.asarray(waypoints, float))
    if dwell > 0 and W.ndim == 2 and W.shape[0] > 2:
        W = np.vstack([np.repeat(W[:-1], 2, axis=0)[1:], W[-1:]])
    v_max, a_max = np.asarray(v_max, float), np.asarray(a_max, float)
    if W.ndim != 2 or W.shape[1] != 6 or W.shape[0] < 1:
        raise ParameterError("waypoints", "plan_joint_path", f"must have shape (n, 6), got {W.shape}")
    if np.any(v_max <= 0) or np.any(a_max <= 0):
        raise ParameterError("v_max/a_max", "plan_joint_path", "limits must be > 0")
    if W.shape[0] == 1:
        W = np.vstack([W, W])
    dq = np.abs(np.diff(W, axis=0))
    T = np.maximum(np.max(np.maximum(_QUINTIC_V * dq / v_max, np.sqrt(_QUINTIC_A * dq / a_max)), axis=1), min_duration)
    if dwell > 0:
        T = np.where(np.all(dq == 0, axis=1), np.maximum(T, dwell), T)
    for _ in range(max_iter):
        path = _build(W, T, t_start)
        f = np.ones(len(T))
        for k in range(len(T)):
            v, a = _segment_peaks(path.coeffs[k], T[k])
            f[k] = max(1.0, float(np.max(v / v_max)), math.sqrt(float(np.max(a / a_max))))
        if np.all(f <= 1.0 + 1e-12):
            break
        T = T * np.where(f > 1.0, f * (1.0 + 1e-9), 1.0)
    vm, am = path_peaks(path)
    lam = max(1.0, float(np.max(vm / v_max)), math.sqrt(float(np.max(am / a_max))))
    if lam > 1.0:
        path = _build(W, T * lam * (1.0 + 1e-12), t_start)
    return path


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskMove:
    """Samples of a task-space move (:func:`task_space_move`), N samples.

    ``t`` (N,) s; ``q``, ``qd`` (N, 6) rad, rad/s; ``p_ref`` (N, 3) m and ``R_ref`` (N, 3, 3)
    the reference pose, frame 0; ``error_position`` (N,) m and ``error_orientation`` (N,) rad
    (norms of the tracking error, eq. 3.87 of Siciliano et al. 2009); ``manipulability`` (N,)
    ``sqrt(det(J J^T))`` and ``sigma_min`` (N,) of the geometric Jacobian; ``damping`` (N,) the
    ``lambda^2`` used.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    p_ref: np.ndarray
    R_ref: np.ndarray
    error_position: np.ndarray
    error_orientation: np.ndarray
    manipulability: np.ndarray
    sigma_min: np.ndarray
    damping: np.ndarray


def task_space_move(
    model: ArmModel,
    q0: np.ndarray,
    target_pos: np.ndarray,
    target_R: np.ndarray,
    duration: float,
    *,
    dt: float = 0.01,
    gain: float = 20.0,
    settle: float = 0.5,
    sigma_threshold: float = 0.05,
    damping_max: float = 0.1,
    v_max: np.ndarray | None = None,
) -> TaskMove:
    """End effector from its pose at ``q0`` (6,) rad to ``target_pos`` (3,) m, ``target_R``
    (3,3) = R_06, frame 0, in ``duration`` s, then held for ``settle`` s.

    Reference: ``p(s) = p_0 + s (p_t - p_0)``, ``R(s) = R_0 Rot(s r)`` with ``r`` the rotation
    vector of ``R_0^T R_t``, ``s`` the quintic ``10 tau^3 - 15 tau^4 + 6 tau^5``. Closed-loop
    inverse kinematics (Siciliano et al. 2009, eq. 3.70) with the DLS inverse (eq. 3.59):
    ``qd = J^T (J J^T + lambda^2 I)^-1 ([v_d; w_d] + gain e)``, ``lambda^2`` from the smallest
    singular value (Chiaverini 1997), integrated with explicit Euler at ``dt`` s and kept inside
    the joint ranges (a joint at its limit and driven outwards is removed from ``J``);
    ``v_max`` (6,) rad/s, when given, scales ``qd`` down to the rate limits. The reported
    ``qd`` is the rate applied over each step.
    """
    if not duration > 0:
        raise ParameterError("duration", "task_space_move", f"{duration} s must be > 0")
    q = wrap_joints(model, np.asarray(q0, float))
    kin = forward_kinematics(model, q)
    p0, R0 = kin.o[6].copy(), kin.R[6].copy()
    dp = np.asarray(target_pos, float) - p0
    r = rotation_vector(R0.T @ np.asarray(target_R, float))
    n = int(round((duration + settle) / dt)) + 1
    full = model.upper - model.lower >= 2 * math.pi - 1e-9  # wrapped joints (wrist roll)
    out = {k: [] for k in ("t", "q", "qd", "p", "R", "ep", "eo", "mu", "sm", "lam")}
    for i in range(n):
        t = i * dt
        tau = min(1.0, t / duration)
        s = tau**3 * (10 - 15 * tau + 6 * tau * tau)
        sd = 30 * tau**2 * (1 - tau) ** 2 / duration if t < duration else 0.0
        p_ref = p0 + s * dp
        R_ref = R0 @ rotation_matrix(s * r)
        v_ref = np.concatenate([sd * dp, sd * (R0 @ r)])
        kin = forward_kinematics(model, q)
        e = pose_error(kin.o[6], kin.R[6], p_ref, R_ref)
        J = jacobian(model, q, kin)
        sv = np.linalg.svd(J, compute_uv=False)
        lam2 = variable_damping(float(sv.min()), sigma_threshold, damping_max)
        qd = dls_solve(J, v_ref + gain * e, lam2)
        # a joint at its limit and driven outwards is taken out of the Jacobian (clamping)
        stuck = ((q <= model.lower + 1e-12) & (qd < 0) | (q >= model.upper - 1e-12) & (qd > 0)) & ~full
        if stuck.any():
            Jr = J.copy()
            Jr[:, stuck] = 0.0
            qd = dls_solve(Jr, v_ref + gain * e, max(lam2, 1e-12))
            qd[stuck] = 0.0
        if v_max is not None:
            ratio = float(np.max(np.abs(qd) / v_max))
            if ratio > 1.0:
                qd = qd / ratio
        q_next = q + dt * qd
        q_next[~full] = np.clip(q_next[~full], model.lower[~full], model.upper[~full])
        qd = (q_next - q) / dt  # the rate actually applied
        for k, v in zip(
            out,
            (
                t,
                q.copy(),
                qd,
                p_ref,
                R_ref,
                np.linalg.norm(e[:3]),
                np.linalg.norm(e[3:]),
                float(np.prod(sv)),
                float(sv.min()),
                lam2,
            ),
        ):
            out[k].append(v)
        q = wrap_joints(model, q_next)
    a = {k: np.array(v) for k, v in out.items()}
    return TaskMove(a["t"], a["q"], a["qd"], a["p"], a["R"], a["ep"], a["eo"], a["mu"], a["sm"], a["lam"])


def plan_to_pose(
    model: ArmModel,
    q0: np.ndarray,
    target_pos: np.ndarray,
    target_R: np.ndarray | None,
    v_max: np.ndarray,
    a_max: np.ndarray,
    t_start: float = 0.0,
    **ik_kwargs,
) -> tuple[JointPath, "object"]:
    """Joint-space move to a task-space target: :func:`solve_ik` (raising
    :class:`uvms_fmu.errors.ReachError` if unreachable) then :func:`plan_joint_path` from ``q0``
    to the solution. Returns ``(path, ik_info)``."""
    q_goal, info = solve_ik(model, target_pos, target_R, q0, raise_unreachable=True, **ik_kwargs)
    return plan_joint_path(np.vstack([q0, q_goal]), v_max, a_max, t_start), info


def path_manipulability(model: ArmModel, path: JointPath, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """``(t, w)``: manipulability ``sqrt(det(J J^T))`` (n,) at ``n`` evenly spaced times over
    ``path`` (section 4.3.1)."""
    t = np.linspace(path.times[0], path.times[-1], n)
    w = np.array([abs(float(np.linalg.det(jacobian(model, sample_path(path, ti)[0])))) for ti in t])
    return t, w
