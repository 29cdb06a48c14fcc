"""Inverse kinematics of the Orion 7R (thesis section 4.1.3) by damped least squares.

The Orion's wrist is not spherical (``a_5 = 0.259 m`` of Table 4.1 separates the wrist-pitch and
wrist-roll axes), so the closed-form decoupling of position and orientation that the geometric
method of section 4.1.3.2 relies on does not apply; eq. 4.11 is solved numerically instead:
Gauss-Newton on the geometric Jacobian (Table 4.2) with the variable damping of Nakamura and
Hanafusa (1986) / Chiaverini (1997) (Siciliano et al. 2009, section 3.7.1, eq. 3.59):

    dq = J^T (J J^T + lambda^2 I)^-1 e,
    lambda^2 = (1 - (sigma_min/epsilon)^2) lambda_max^2   if sigma_min < epsilon, else 0,

``sigma_min`` the smallest singular value of ``J``. Multiple solutions (section 4.1.3.1) are
handled with the thesis's criterion: the start ``q0`` (the current configuration) is tried
first, then further starts ordered by their distance from ``q0``, and the first that converges
is returned (the admissible solution nearest the current configuration, Fig. 4.5).

Frames: every position, rotation and error is in the arm base frame 0 (docs/glossary.md); the
end effector is the frame-6 origin with frame-6 axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_fmu.errors import ReachError
from uvms_fmu.physics.manipulator import ArmModel, forward_kinematics, jacobian, manipulability


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``theta k`` (3,) rad of a rotation matrix ``R`` (3,3): the inverse of
    Rodrigues' formula (Siciliano et al. 2009, eq. 2.22-2.23), robust at theta -> 0 and pi."""
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin(theta) k
    s = float(np.linalg.norm(w))
    c = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.atan2(s, c)
    if c > -0.9:
        return w * (theta / s) if s > 1e-300 else w
    # near pi sin(theta) k loses precision: the symmetric part of R is c I + (1 - c) k k^T
    B = 0.5 * (R + R.T) - c * np.eye(3)
    j = int(np.argmax(np.diag(B)))
    k = B[:, j] / np.linalg.norm(B[:, j])
    if k @ w < 0:
        k = -k
    return theta * k


def rotation_matrix(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula (Siciliano et al. 2009, eq. 2.25): rotation (3,3) of the rotation
    vector ``r`` (3,) rad."""
    theta = float(np.linalg.norm(r))
    if theta < 1e-300:
        return np.eye(3)
    k = r / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * (K @ K)


def zyz_matrix(euler: np.ndarray) -> np.ndarray:
    """``R = R_z(alpha) R_y(beta) R_z(gamma)`` (3,3) of Z-Y-Z Euler angles ``[alpha, beta, gamma]``
    (rad): the inverse of :func:`uvms_fmu.physics.manipulator.zyz_euler` (thesis eq. 4.8-4.10)."""
    a, b, g = (float(x) for x in euler)
    ca, sa, cb, sb, cg, sg = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(g), math.sin(g)
    return np.array(
        [
            [ca * cb * cg - sa * sg, -ca * cb * sg - sa * cg, ca * sb],
            [sa * cb * cg + ca * sg, -sa * cb * sg + ca * cg, sa * sb],
            [-sb * cg, sb * sg, cb],
        ]
    )


def task_waypoints_to_joints(
    model: ArmModel, poses: np.ndarray, q0: np.ndarray, **ik_kwargs
) -> tuple[np.ndarray, list]:
    """Joint waypoints (n, 6) rad for task-space waypoints ``poses`` (n, 6): end-effector position
    x y z (m) and Z-Y-Z Euler angles (rad) of ``R_06``, frame 0; each solved by :func:`solve_ik`
    from the previous solution (the first from ``q0``), so consecutive solutions stay on one
    branch (the nearest-solution criterion of section 4.1.3.1). Raises :class:`ReachError`
    naming the waypoint when one is unreachable. Returns ``(Q, infos)``."""
    Q, infos, q = [], [], np.asarray(q0, float)
    for k, pose in enumerate(np.atleast_2d(np.asarray(poses, float))):
        try:
            q, info = solve_ik(model, pose[:3], zyz_matrix(pose[3:]), q, raise_unreachable=True, **ik_kwargs)
        except ReachError as exc:
            raise ReachError(f"task waypoint {k + 1}: {exc}") from None
        Q.append(q)
        infos.append(info)
    return np.array(Q).reshape(-1, 6), infos


def pose_error(p: np.ndarray, R: np.ndarray, target_pos: np.ndarray, target_R: np.ndarray | None) -> np.ndarray:
    """End-effector pose error, frame 0: ``[p_t - p; r]`` (6,) m and rad with ``r`` the rotation
    vector of ``R_t R^T`` (the axis-angle error of Siciliano et al. 2009, eq. 3.87), or the
    position part (3,) alone when ``target_R`` is None."""
    e_p = np.asarray(target_pos, float) - p
    if target_R is None:
        return e_p
    return np.concatenate([e_p, rotation_vector(np.asarray(target_R, float) @ R.T)])


def variable_damping(sigma_min: float, epsilon: float, lambda_max: float) -> float:
    """Damping ``lambda^2`` (same unit as the squared singular values) of Chiaverini (1997)
    (Siciliano et al. 2009, section 3.7.1): ``(1 - (sigma_min/epsilon)^2) lambda_max^2`` below
    ``epsilon``, zero above."""
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2


def dls_solve(J: np.ndarray, e: np.ndarray, lam2: float) -> np.ndarray:
    """Damped least-squares step ``J^T (J J^T + lambda^2 I)^-1 e`` (Siciliano et al. 2009,
    eq. 3.59); ``J`` (m, 6), ``e`` (m,). With ``lambda^2 = 0`` and a square ``J`` this is
    ``J^-1 e``."""
    return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), e)


def wrap_joints(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Joint angles kept in the ranges of Table 1.2: joints whose span is a full turn (wrist roll,
    360 deg) are wrapped into ``[lower, lower + 2 pi)``, the others clipped."""
    q = np.asarray(q, float).copy()
    full = model.upper - model.lower >= 2 * math.pi - 1e-9
    q[full] = model.lower[full] + np.mod(q[full] - model.lower[full], 2 * math.pi)
    return np.clip(q, model.lower, model.upper)


def arm_reach(model: ArmModel) -> float:
    """Upper bound (m) of the distance from frame 0's origin to the end effector: ``a_1`` plus
    the lengths ``sqrt(a_i^2 + d_i^2)`` of links 2-6 (Table 4.1)."""
    return float(abs(model.a[0]) + abs(model.d[0]) + np.sum(np.hypot(model.a[1:], model.d[1:])))


def halton_starts(model: ArmModel, n: int) -> np.ndarray:
    """``n`` deterministic starts (n, 6) rad spread over the joint ranges (Halton sequence in
    bases 2, 3, 5, 7, 11, 13)."""
    out = np.empty((n, 6))
    for j, b in enumerate((2, 3, 5, 7, 11, 13)):
        for i in range(n):
            f, r, k = 1.0, 0.0, i + 1
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            out[i, j] = r
    return model.lower + out * (model.upper - model.lower)


@dataclass(frozen=True)
class IKInfo:
    """Outcome of :func:`solve_ik`.

    ``converged``: both residuals below ``tol``; ``residual_position`` (m) and
    ``residual_orientation`` (rad) of the returned ``q`` (the best found when not converged);
    ``iterations`` over all starts; ``starts`` tried; ``sigma_min`` and ``manipulability``
    (``sqrt(det(J J^T))``, section 4.3.1) at the returned ``q``; ``message`` one line.
    """

    converged: bool
    residual_position: float
    residual_orientation: float
    iterations: int
    starts: int
    sigma_min: float
    manipulability: float
    message: str

    @property
    def residual(self) -> float:
        """Largest of the two residuals (m or rad)."""
        return max(self.residual_position, self.residual_orientation)


def _descend(model, q, target_pos, target_R, tol, max_iter, eps, lam_max, e_scale, step_max):
    """Damped Gauss-Newton from ``q``; returns (q, |e_p|, |e_o|, iterations)."""
    best = (q, np.inf, np.inf)
    history = []
    for it in range(1, max_iter + 1):
        kin = forward_kinematics(model, q)
        e = pose_error(kin.o[6], kin.R[6], target_pos, target_R)
        ep = float(np.linalg.norm(e[:3]))
        eo = float(np.linalg.norm(e[3:])) if e.size > 3 else 0.0
        if max(ep, eo) < max(best[1], best[2]):
            best = (q, ep, eo)
        if ep < tol and eo < tol:
            return q, ep, eo, it
        history.append(ep + eo)
        if len(history) > 30 and history[-1] > 0.999 * history[-31]:
            break  # stalled: a joint limit or a local minimum of |e|
        J = jacobian(model, q, kin)
        if target_R is None:
            J = J[:3]
        s = np.linalg.svd(J, compute_uv=False)
        lam2 = variable_damping(float(s.min()), eps, lam_max) * min(1.0, float(np.linalg.norm(e)) / e_scale)
        dq = dls_solve(J, e, lam2)
        n = float(np.abs(dq).max())
        if n > step_max:
            dq *= step_max / n
        q = wrap_joints(model, q + dq)
    return best[0], best[1], best[2], it


def solve_ik(
    model: ArmModel,
    target_pos: np.ndarray,
    target_R: np.ndarray | None,
    q0: np.ndarray,
    *,
    tol: float = 1e-11,
    max_iter: int = 200,
    restarts: int = 24,
    sigma_threshold: float = 0.05,
    damping_max: float = 0.1,
    damping_error_scale: float = 0.01,
    step_max: float = 0.5,
    raise_unreachable: bool = False,
) -> tuple[np.ndarray, IKInfo]:
    """Joint angles (6,) rad inside the ranges of Table 1.2 that put the end effector (frame-6
    origin) at ``target_pos`` (3,) m with orientation ``target_R`` (3,3) = ``R_06`` (or any
    orientation when None), frame 0: eq. 4.11 solved by damped least squares (module docstring).

    Defaults are those of ``intervention.toml`` (``ik_*``; :func:`ik_options` reads them).
    Returns ``(q, info)``; an unreachable pose (beyond the reach bound :func:`arm_reach`, or no
    start converging within the joint ranges) returns the best ``q`` found with
    ``info.converged = False`` and its residuals, or raises :class:`ReachError` naming the target
    and the residual when ``raise_unreachable``.
    """
    target_pos = np.asarray(target_pos, float)
    q0 = wrap_joints(model, np.asarray(q0, float))
    reach = arm_reach(model)
    dist = float(np.linalg.norm(target_pos))
    beyond = dist > reach + 1e-12
    starts = [q0]
    if not beyond and restarts > 0:
        extra = halton_starts(model, int(restarts))
        extra = extra[np.argsort(np.linalg.norm(extra - q0, axis=1))]
        starts += list(extra)
    best = None
    total = 0
    for k, qs in enumerate(starts):
        q, ep, eo, it = _descend(
            model,
            qs,
            target_pos,
            target_R,
            tol,
            int(max_iter),
            sigma_threshold,
            damping_max,
            damping_error_scale,
            step_max,
        )
        total += it
        if best is None or max(ep, eo) < max(best[1], best[2]):
            best = (q, ep, eo)
        if ep < tol and eo < tol:
            break
    q, ep, eo = best
    converged = ep < tol and eo < tol
    J = jacobian(model, q)
    smin, mu = manipulability(J)
    if converged:
        msg = f"reached to {max(ep, eo):.2e} (m, rad) from start {k + 1} of {len(starts)}"
    elif beyond:
        msg = (
            f"IK target {np.round(target_pos, 4).tolist()} m (frame 0) is {dist:.3f} m from the base, beyond the arm's "
            f"reach of {reach:.3f} m (Table 4.1): residual {ep:.3g} m, {eo:.3g} rad"
        )
    else:
        msg = (
            f"IK target {np.round(target_pos, 4).tolist()} m (frame 0) not reached within the joint ranges of Table 1.2 "
            f"from {len(starts)} starts: residual {ep:.3g} m, {eo:.3g} rad"
        )
    info = IKInfo(converged, ep, eo, total, len(starts) if not converged else k + 1, smin, mu, msg)
    if not converged and raise_unreachable:
        raise ReachError(msg)
    return q, info


def ik_options(ip) -> dict:
    """Keyword arguments of :func:`solve_ik` from an :class:`InterventionParameters`."""
    return dict(
        tol=ip["ik_tolerance"],
        max_iter=int(ip["ik_max_iterations"]),
        restarts=int(ip["ik_restarts"]),
        sigma_threshold=ip["ik_sigma_threshold"],
        damping_max=ip["ik_damping_max"],
        damping_error_scale=ip["ik_damping_error_scale"],
        step_max=ip["ik_step_max"],
    )
