"""Energy balance of vehicle plus arm (docs/coupling.md, "Energy").

``E = E_kin + E_pot`` with the kinetic energy of the vehicle (``M_RB`` on ``nu``, ``M_A`` on the
relative velocity) and of the arm's links, and the potential energy of weights and buoyancies in
NED (z down: a weight W at depth z has potential ``-W z``, a buoyancy B has ``+B z``). Its change
must equal the work of the vehicle's damping (eq. 3.22), of the thrusters, and of the arm's joint
torques (``tau_q . qd``): the residual ``E(t) - E(0) - W(t)`` measures how much energy a
solution creates. Link drag and current are left out (both are zero in the thesis scenarios);
a prescribed constant-rate trajectory changes the kinetic energy in a jump at its rate steps
(docs/trajectories.md), which ``balance`` reports separately.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_fmu.physics import manipulator as arm
from uvms_fmu.physics import vehicle as veh
from uvms_fmu.app.reference import UVMSModel, kinetic_energy
from uvms_fmu.physics.rotations import quat_to_rot


def potential_energy(model: UVMSModel, p_n: np.ndarray, quat: np.ndarray, q: np.ndarray) -> float:
    """Potential energy (J) of weights and buoyancies of vehicle and arm, NED."""
    R = quat_to_rot(quat)
    V = model.vehicle
    z_g = (p_n + R @ V.r_g)[2]
    z_b = (p_n + R @ V.r_b)[2]
    U = -V.W * z_g + V.B * z_b
    a = model.arm
    kin = arm.forward_kinematics(a, q)
    c, b, _ = arm._link_world(a, kin)
    M = model.mount
    zc = (p_n[None, :] + (R @ (M.r[:, None] + M.R_b0 @ c.T)).T)[:, 2]
    zb = (p_n[None, :] + (R @ (M.r[:, None] + M.R_b0 @ b.T)).T)[:, 2]
    U += float(np.sum(-a.mass * model.g * zc + a.rho * a.volume * model.g * zb))
    return float(U)


def damping_power(model: UVMSModel, nu: np.ndarray) -> float:
    """Power (W, <= 0) of the vehicle's damping, still water: ``-nu . D(nu) nu`` (eq. 3.22)."""
    V = model.vehicle
    return -float(nu @ veh.damping_force(V.D_L, V.D_Q, nu))


@dataclass
class Balance:
    t: np.ndarray
    E: np.ndarray  # total energy, J
    W_damping: np.ndarray  # cumulative work, J
    W_joints: np.ndarray
    W_thrust: np.ndarray
    residual: np.ndarray  # E - E0 - W, J

    @property
    def scale(self) -> float:
        """Energy scale for relative residuals: the largest of |E - E0| and the works, J."""
        return float(
            max(np.abs(self.E - self.E[0]).max(), np.abs(self.W_damping).max(), np.abs(self.W_joints).max(), 1e-12)
        )


def _cumtrapz(t, p):
    out = np.zeros_like(p)
    out[1:] = np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
    return out


def balance(model: UVMSModel, t, p_n, quat, nu, q, qd, tau_q, tau_thr=None, breaks=()) -> Balance:
    """Energy balance along a solution (arrays over time, shapes (n, .)). Work integrals by the
    trapezoidal rule; at the times in ``breaks`` (rate jumps of a prescribed trajectory) the
    jump of E between the samples either side is removed from the residual."""
    n = len(t)
    E = np.array(
        [kinetic_energy(model, nu[k], q[k], qd[k]) + potential_energy(model, p_n[k], quat[k], q[k]) for k in range(n)]
    )
    Pd = np.array([damping_power(model, nu[k]) for k in range(n)])
    Pj = np.einsum("ij,ij->i", tau_q, qd)
    Pt = np.zeros(n) if tau_thr is None else np.einsum("ij,ij->i", tau_thr, nu)
    # at a rate jump the power is two-valued: integrate each side separately
    Wd, Wj, Wt = _cumtrapz(t, Pd), _cumtrapz(t, Pj), _cumtrapz(t, Pt)
    res = E - E[0] - Wd - Wj - Wt
    for b in breaks:
        k = int(np.searchsorted(t, b - 1e-12))
        if 0 < k < n:
            res[k:] -= res[k] - res[k - 1]
    return Balance(t, E, Wd, Wj, Wt, res)


def from_master(model: UVMSModel, res, breaks=()) -> Balance:
    """Energy balance of a master result (needs the recorded vehicle and arm variables)."""
    from uvms_fmu.app import signals as s

    return balance(
        model,
        res["time"],
        s.POSITION.stack(res),
        s.QUATERNION.stack(res),
        s.NU.stack(res),
        s.Q.stack(res),
        s.QD.stack(res),
        s.TAU.stack(res),
        breaks=breaks,
    )


def from_reference(model: UVMSModel, r, breaks=()) -> Balance:
    """Energy balance of the monolithic reference: a :class:`~uvms_fmu.app.reference.ReferenceResult`
    or the :class:`~uvms_fmu.cosim.results.Results` of ``scenario.reference`` (the master's names)."""
    if not hasattr(r, "p_n"):
        return from_master(model, r, breaks=breaks)
    return balance(model, r.t, r.p_n, r.quat, r.nu, r.q, r.qd, r.tau_q, breaks=breaks)
