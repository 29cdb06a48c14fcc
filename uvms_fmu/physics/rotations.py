"""Rotations, quaternions and the cross-product operator (thesis ch. 2; Fossen 2011 ch. 2).

Conventions (docs/glossary.md): quaternions are scalar-first ``[eta, eps1, eps2, eps3]``
(eq. 2.10-2.16); ``R_nb`` maps body coordinates into NED (eq. 2.7, 2.17); ZYX Euler angles
``[phi, theta, psi]`` give ``R_nb = Rz(psi) Ry(theta) Rx(phi)`` (eq. 2.6).

These are hand-written rather than taken from ``scipy.spatial.transform.Rotation`` because
they sit in the FMUs' inner loop: a scipy ``Rotation`` construction costs about 10 us per call,
these cost about 1-2 us. The tests check them against scipy.
"""

from __future__ import annotations

import math

import numpy as np


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two (3,) vectors (the package's one scalar cross product; ``np.cross`` costs
    several microseconds on small arrays, this about 1 us; same arithmetic, same result)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def vcross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis of (..., 3) arrays, broadcasting the others (the batched
    form of :func:`cross3`)."""
    return a.take(_I1, axis=-1) * b.take(_I2, axis=-1) - a.take(_I2, axis=-1) * b.take(_I1, axis=-1)


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product operator ``S(a)`` with ``S(a) b = a x b`` (eq. 4.20). a: (3,) -> (3, 3)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def quat_to_rot(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R_nb(q) = I + 2 eta S(eps) + 2 S(eps)^2`` (eq. 2.17). quat: (4,) unit."""
    e, x, y, z = float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * e), 2.0 * (x * z + y * e)],
            [2.0 * (x * y + z * e), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * e)],
            [2.0 * (x * z - y * e), 2.0 * (y * z + x * e), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def quat_rate(quat: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Quaternion kinematics ``q_dot = T_q(q) omega`` (Fossen 2011 eq. 2.72-2.73).

    quat: (4,) scalar-first; omega: (3,) rad/s body angular velocity ``[p, q, r]``.
    """
    e, x, y, z = quat
    p, q, r = omega
    return 0.5 * np.array(
        [
            -x * p - y * q - z * r,
            e * p - z * q + y * r,
            z * p + e * q - x * r,
            -y * p + x * q + e * r,
        ]
    )


def euler_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """ZYX Euler angles (rad, eq. 2.6) -> unit quaternion, scalar first, with eta >= 0."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    q = np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
    return q if q[0] >= 0 else -q


def quat_to_euler(quat: np.ndarray) -> np.ndarray:
    """Unit quaternion -> ZYX Euler angles ``[phi, theta, psi]`` (rad).

    Derived output only: at pitch = +-90 deg roll and yaw are not unique (eq. 2.21-2.22), the
    quaternion state is unaffected. theta is clipped into [-pi/2, pi/2].
    """
    e, x, y, z = (float(v) for v in quat)
    phi = math.atan2(2.0 * (e * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (e * y - x * z)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (e * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi])


def euler_to_rot(phi: float, theta: float, psi: float) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` (eq. 2.6, 2.22)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ]
    )


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """``T_Theta`` of eq. 2.21: ``Theta_dot = T_Theta omega``. Singular at theta = +-pi/2."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sphi * tth, cphi * tth], [0.0, cphi, -sphi], [0.0, sphi / cth, cphi / cth]])


def normalize_quat(quat: np.ndarray) -> np.ndarray:
    """Return ``quat / |quat|`` (keeps the unit constraint of eq. 2.16 under integration)."""
    return quat / math.sqrt(float(quat @ quat))
