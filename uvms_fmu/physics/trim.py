"""Trim start of the vehicle (issue 10 item 4): the static attitude equilibrium of the UVMS at rest
for the arm's initial configuration.

What is balanced. At rest (``nu = 0``, ``qd = qdd = 0``, still water) the static forces on the
vehicle at CO are the restoring force ``g(eta)`` of eq. 3.9 (weight and buoyancy of the vehicle,
on the left-hand side of eq. 3.30) and the arm's static wrench ``tau_arm(q, eta)`` (weight and
buoyancy of the links, thesis eq. 4.38-4.43, mapped to CO by the mount), so the generalised
acceleration at rest is ``M^-1 w(eta)`` with the static residual ::

    w(eta) = tau_arm(q, eta) - g(eta)            (6,) N, N m, body frame b at CO

Every one of these forces is vertical in NED, so the moment part of ``w`` is a horizontal NED
vector (``R_nb w[3:] . e_z = 0``): it vanishes when its roll and pitch components (K, M) vanish,
and the yaw angle does not enter (gravity in b depends on roll and pitch only). The trim is the
roll and pitch with ``w[3] = w[4] = 0`` (and then ``w[5] = 0``); the yaw stays the scenario's.

What is not balanced. The net vertical force: the vehicle alone is neutral (``W = B``,
minerva2.toml: volume = mass / rho), the arm weighs 38 kg in water (Table 1.1), so the UVMS
sinks with ``w_force = R_nb^T [0, 0, W_arm,wet]`` (373 N in NED down) from any attitude: open
loop, no attitude is a full equilibrium. The thesis cases run without thrust; a constant thrust
cancelling the 373 N would be a different experiment (and under DP the controller supplies it).
As the vehicle starts to sink, the attitude moves again: the linear acceleration couples into
the rotation through the arm's locked inertia (its centre of mass is not at CO) and the added
mass, and the sinking velocity brings damping and Munk moments. The trim therefore zeroes the
static moment at t = 0, not the angular acceleration, and the attitude drifts slowly from it.
Ocean current and arm drag are not part of the trim (drag vanishes at rest in still water).

Solved by Newton's method on the two unknowns (roll, pitch) with a central-difference
Jacobian, numpy only (this layer may not import scipy, docs/architecture.md; the test checks it
against ``scipy.optimize.least_squares``). The residual is smooth (sines and cosines of the
angles) and the restoring stiffness ``z_b B`` (3.8 kN m/rad at rest) dominates the arm's moment
(below 1.2 kN m in the thesis configurations), so the iteration converges from level in a few
steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_fmu.physics.control.feedforward import model_wrench
from uvms_fmu.physics.rotations import euler_to_quat, euler_to_rot
from uvms_fmu.physics.vehicle import restoring_force


@dataclass(frozen=True)
class Trim:
    """Trim solution. euler (3,) rad roll, pitch, yaw; residual (6,) ``w(eta)`` N, N m in b at CO
    at the solution; heave_force N: the unbalanced net force along NED down (positive: sinks);
    iterations: Newton steps taken."""

    euler: np.ndarray
    residual: np.ndarray
    heave_force: float
    iterations: int


def static_residual(vehicle, arm_model, mount, q, g: float, euler) -> np.ndarray:
    """``w(eta) = tau_arm(q, eta) - g(eta)`` (6,) N, N m, body frame b at CO, at rest (module
    docstring). vehicle: :class:`uvms_fmu.physics.vehicle.VehicleModel`; arm_model, mount: the
    arm and mount models; q (6,) rad; g m/s2; euler (3,) rad."""
    phi, theta, psi = (float(a) for a in euler)
    z6 = np.zeros(6)
    tau_arm = model_wrench(arm_model, mount, np.asarray(q, float), z6, z6, euler_to_quat(phi, theta, psi), z6, g)
    return tau_arm - restoring_force(vehicle.W, vehicle.B, vehicle.r_g, vehicle.r_b, euler_to_rot(phi, theta, psi))


def solve_trim(
    vehicle,
    arm_model,
    mount,
    q,
    g: float,
    yaw: float = 0.0,
    tol: float = 1e-9,
    max_iterations: int = 50,
    delta: float = 1e-6,
    max_step: float = 0.2,
) -> Trim:
    """Roll and pitch (rad) where the static moment at CO vanishes (module docstring), by Newton's
    method from level, each step at most ``max_step`` rad; ``tol`` N m on ``max(|K|, |M|)``.
    Raises ValueError (naming the moment left, N m) if it does not converge or an angle passes
    +-80 deg (the arm's moment then exceeds what the restoring can hold)."""
    x = np.zeros(2)
    res = lambda x: static_residual(vehicle, arm_model, mount, q, g, (x[0], x[1], yaw))
    w = res(x)
    for k in range(max_iterations + 1):
        if np.abs(w[3:5]).max() <= tol:
            R = euler_to_rot(x[0], x[1], yaw)
            return Trim(np.array([x[0], x[1], yaw]), w, float((R @ w[:3])[2]), k)
        if k == max_iterations:
            break
        J = np.empty((2, 2))
        for j in range(2):
            d = np.zeros(2)
            d[j] = delta
            J[:, j] = (res(x + d)[3:5] - res(x - d)[3:5]) / (2.0 * delta)
        step = np.linalg.solve(J, -w[3:5])
        n = float(np.abs(step).max())
        x = x + (step if n <= max_step else step * (max_step / n))  # damped: at most max_step rad per step
        if np.abs(x).max() > math.radians(80.0):
            break
        w = res(x)
    hold = float(np.linalg.norm(vehicle.W * np.asarray(vehicle.r_g) - vehicle.B * np.asarray(vehicle.r_b)))
    raise ValueError(
        f"trim not found: static moment at CO [K, M] = {np.round(w[3:5], 3).tolist()} N m left after {k} Newton steps "
        f"at roll, pitch = {np.round(np.degrees(x), 3).tolist()} deg (the restoring moment holds at most "
        f"|W r_g - B r_b| = {hold:.0f} N m; the arm's static moment at level is "
        f"{np.round(static_residual(vehicle, arm_model, mount, q, g, (0.0, 0.0, yaw))[3:5], 1).tolist()} N m)"
    )


__all__ = ["Trim", "static_residual", "solve_trim"]
