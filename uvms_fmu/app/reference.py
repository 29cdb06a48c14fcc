"""Monolithic UVMS reference: the coupled equations of thesis ch. 6 (eq. 6.25-6.26) solved as one
system, independent of the FMU path. It is the truth the co-simulations are compared against.

State ``xi = [p_n, quat, q]``, ``zeta = [nu, qd]`` (eq. 6.1, quaternion attitude). With the
mount map ``X`` (``mount.py``), the arm's locked inertia ``M_bb`` and coupling block ``M_bq``
(eq. 6.23) and the arm's recursive Newton-Euler bias, the equations of motion are::

    [M_RB + M_A + X^T M_bb X   X^T M_bq ] [nu_dot]   [tau_v(nu, eta) + tau_thr + X^T F0_free]
    [M_qb X                    M_qq     ] [qdd   ] = [tau_q - tau_bias                      ]

where ``tau_v`` collects the vehicle's Coriolis, damping and restoring terms (eq. 3.30) and
``F0_free, tau_bias`` are the arm's base wrench and joint torques at zero joint acceleration and
zero rate of change of the base twist components (``A0 = [w_0 x v_0, 0]``), with link weight,
buoyancy and drag. For a prescribed joint trajectory only the first row is solved, with ``qdd``
given. Integrated with scipy's DOP853 (tight tolerances) between the trajectory's breakpoints.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from uvms_fmu.physics import manipulator as arm
from uvms_fmu.physics import mount as mnt
from uvms_fmu.physics import vehicle as veh
from uvms_fmu.physics.params import ParameterSet, load_parameters
from uvms_fmu.physics.rotations import normalize_quat, quat_rate, quat_to_euler, quat_to_rot
from uvms_fmu.physics.trajectory import JointTrajectory
from uvms_fmu.cosim.results import Results

_I6 = np.eye(6)


@dataclass(frozen=True)
class UVMSModel:
    """Vehicle, arm, mount and environment models of one parameter set."""

    vehicle: veh.VehicleModel
    arm: arm.ArmModel
    mount: mnt.MountModel
    g: float
    current_ned: np.ndarray
    params: ParameterSet

    @classmethod
    def from_parameters(cls, ps: ParameterSet | None = None) -> "UVMSModel":
        ps = ps or load_parameters()
        return cls(
            vehicle=veh.VehicleModel.from_parameters(ps),
            arm=arm.ArmModel.from_parameters(ps),
            mount=mnt.MountModel.from_parameters(ps),
            g=ps["environment.g"],
            current_ned=np.array(ps["environment.current_ned"]),
            params=ps,
        )

    def with_drag(self, enabled: bool) -> "UVMSModel":
        return replace(self, arm=replace(self.arm, drag_enabled=enabled))


def arm_inputs(model: UVMSModel, quat: np.ndarray, nu: np.ndarray):
    """Base twist V0 (6,), gravity g0 (3,) and water velocity (3,) in frame 0 for the vehicle state."""
    V0 = mnt.base_twist(model.mount, nu)
    R_0n = model.mount.R_b0.T @ quat_to_rot(quat).T
    g0 = R_0n @ np.array([0.0, 0.0, model.g])
    v_w0 = R_0n @ model.current_ned
    return V0, g0, v_w0


def free_base_acceleration(V0: np.ndarray) -> np.ndarray:
    """``A0`` with zero rate of change of the base twist components: ``[w_0 x v_0, 0]``."""
    return np.concatenate([np.cross(V0[3:], V0[:3]), np.zeros(3)])


@dataclass
class ReferenceResult:
    """Time series of the monolithic reference (SI units, see docs/glossary.md)."""

    t: np.ndarray  # (n,)
    p_n: np.ndarray  # (n, 3)
    quat: np.ndarray  # (n, 4)
    nu: np.ndarray  # (n, 6)
    q: np.ndarray  # (n, 6)
    qd: np.ndarray  # (n, 6)
    nu_dot: np.ndarray  # (n, 6)
    tau_arm: np.ndarray  # (n, 6) manipulator wrench on the vehicle at CO, b
    tau_q: np.ndarray  # (n, 6) joint torques

    @property
    def euler(self) -> np.ndarray:
        """ZYX Euler angles (n, 3) rad: roll, pitch, yaw."""
        return np.array([quat_to_euler(qq) for qq in self.quat])

    def to_results(self) -> Results:
        """The same time series as :class:`~uvms_fmu.cosim.results.Results` under the
        co-simulation's names (:mod:`uvms_fmu.app.signals`), so that a reference and a co-simulation
        are compared column by column."""
        cols = {"time": self.t}
        from uvms_fmu.app import signals as s

        for group, data in (
            (s.POSITION, self.p_n),
            (s.QUATERNION, self.quat),
            (s.EULER, self.euler),
            (s.NU, self.nu),
            (s.NU_DOT, self.nu_dot),
            (s.Q, self.q),
            (s.QD, self.qd),
            (s.TAU, self.tau_q),
            (s.TAU_MANIPULATOR, self.tau_arm),
        ):
            for j, name in enumerate(group):
                cols[name] = data[:, j]
        return Results.from_columns(cols)


class MonolithicUVMS:
    """The coupled UVMS of ch. 6 for one model; the arm is either prescribed by a
    :class:`JointTrajectory` or torque-driven by ``torque(t, q, qd) -> tau_q``."""

    def __init__(
        self,
        model: UVMSModel,
        trajectory: JointTrajectory | None = None,
        torque: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
        thrust: Callable[[float], np.ndarray] | None = None,
        F_ee: np.ndarray | None = None,
    ):
        if (trajectory is None) == (torque is None):
            raise ValueError("give exactly one of trajectory (prescribed arm) or torque (torque-driven arm)")
        self.model, self.trajectory, self.torque = model, trajectory, torque
        self.thrust = thrust
        self.F_ee = F_ee

    # ---- one evaluation of the coupled dynamics ------------------------------------------
    def evaluate(
        self, t: float, quat: np.ndarray, nu: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd_given=None, full=True
    ):
        """Return ``(nu_dot, qdd, tau_arm_CO, tau_q)`` of the coupled system (with ``full=False``
        the last two are ``None``: the integrator needs only the accelerations)."""
        m = self.model
        V0, g0, v_w0 = arm_inputs(m, quat, nu)
        A0f = free_base_acceleration(V0)
        kin = arm.forward_kinematics(m.arm, q)
        M_bb = arm.locked_inertia(m.arm, q, kin)
        X = m.mount.X
        tau_thr = self.thrust(t) if self.thrust is not None else np.zeros(6)
        # vehicle terms tau_v: accelerations() with M_inv = I returns the right-hand side
        rhs_v = veh.accelerations(m.vehicle, quat, nu, tau_thr, m.current_ned, M_inv=_I6)
        M_v = m.vehicle.M_RB + m.vehicle.M_A + X.T @ M_bb @ X
        if qdd_given is not None:
            tau_q, F0 = arm.inverse_dynamics(m.arm, q, qd, qdd_given, V0, A0f, g0, v_w0, self.F_ee, kin)
            nu_dot = np.linalg.solve(M_v, rhs_v + X.T @ F0)
            if not full:
                return nu_dot, qdd_given, None, None
            # joint torques with the actual base acceleration
            A0 = X @ nu_dot + A0f
            tau_q, F0 = arm.inverse_dynamics(m.arm, q, qd, qdd_given, V0, A0, g0, v_w0, self.F_ee, kin)
            return nu_dot, qdd_given, X.T @ F0, tau_q
        tau_bias, F0f = arm.inverse_dynamics(m.arm, q, qd, np.zeros(6), V0, A0f, g0, v_w0, self.F_ee, kin)
        M_bq = arm.coupling_inertia(m.arm, q, kin)
        M_qq = arm.mass_matrix(m.arm, q, kin)
        tq = self.torque(t, q, qd)
        Msys = np.zeros((12, 12))
        Msys[:6, :6] = M_v
        Msys[:6, 6:] = X.T @ M_bq
        Msys[6:, :6] = M_bq.T @ X
        Msys[6:, 6:] = M_qq
        rhs = np.concatenate([rhs_v + X.T @ F0f, tq - tau_bias])
        sol = np.linalg.solve(Msys, rhs)
        nu_dot, qdd = sol[:6], sol[6:]
        if not full:
            return nu_dot, qdd, None, None
        A0 = X @ nu_dot + A0f
        _, F0 = arm.inverse_dynamics(m.arm, q, qd, qdd, V0, A0, g0, v_w0, self.F_ee, kin)
        return nu_dot, qdd, X.T @ F0, tq

    # ---- integration ---------------------------------------------------------------------
    def _rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        quat = y[3:7] / np.sqrt(y[3:7] @ y[3:7])
        nu = y[7:13]
        R = quat_to_rot(quat)
        dy = np.empty_like(y)
        dy[:3] = R @ nu[:3]
        dy[3:7] = quat_rate(quat, nu[3:])
        if self.trajectory is not None:
            q, qd, qdd = self.trajectory(t)
            nu_dot, _, _, _ = self.evaluate(t, quat, nu, q, qd, qdd, full=False)
            dy[7:13] = nu_dot
        else:
            q, qd = y[13:19], y[19:25]
            nu_dot, qdd, _, _ = self.evaluate(t, quat, nu, q, qd, full=False)
            dy[7:13] = nu_dot
            dy[13:19] = qd
            dy[19:25] = qdd
        return dy

    def simulate(
        self,
        t_end: float,
        x0: np.ndarray | None = None,
        q0: np.ndarray | None = None,
        qd0: np.ndarray | None = None,
        t_eval: np.ndarray | None = None,
        rtol: float = 1e-10,
        atol: float = 1e-12,
        method: str = "DOP853",
        max_step: float = 0.5,
    ) -> ReferenceResult:
        """Integrate from rest (or ``x0`` (13,) vehicle state; ``q0, qd0`` for a torque-driven
        arm) to ``t_end`` s; outputs at ``t_eval`` (default: every 10 ms)."""
        x0 = veh.initial_state() if x0 is None else np.asarray(x0, float)
        if self.trajectory is None:
            y0 = np.concatenate([x0, np.asarray(q0, float), np.zeros(6) if qd0 is None else np.asarray(qd0, float)])
        else:
            y0 = x0.copy()
        if t_eval is None:
            t_eval = np.linspace(0.0, t_end, int(round(t_end / 0.01)) + 1)
        t_eval = np.asarray(t_eval, float)
        cuts = [0.0] + [b for b in (self.trajectory.breakpoints if self.trajectory else ()) if 0 < b < t_end] + [t_end]
        ys = np.empty((len(t_eval), len(y0)))
        y = y0
        for a, b in zip(cuts[:-1], cuts[1:]):
            sel = (t_eval >= a) & ((t_eval < b) | ((b == t_end) & (t_eval <= b)))
            sol = solve_ivp(
                self._rhs, (a, b), y, method=method, rtol=rtol, atol=atol, max_step=max_step, dense_output=True
            )
            if not sol.success:
                raise RuntimeError(f"reference integration failed on [{a}, {b}] s: {sol.message}")
            if np.any(sel):
                ys[sel] = sol.sol(t_eval[sel]).T
            y = sol.y[:, -1].copy()
            y[3:7] = normalize_quat(y[3:7])
        return self._result(t_eval, ys)

    def _result(self, t: np.ndarray, ys: np.ndarray) -> ReferenceResult:
        n = len(t)
        quat = ys[:, 3:7] / np.linalg.norm(ys[:, 3:7], axis=1, keepdims=True)
        q = np.empty((n, 6))
        qd = np.empty((n, 6))
        nu_dot = np.empty((n, 6))
        tau_arm = np.empty((n, 6))
        tau_q = np.empty((n, 6))
        for k in range(n):
            if self.trajectory is not None:
                qk, qdk, qddk = self.trajectory(t[k])
                nd, _, ta, tq = self.evaluate(t[k], quat[k], ys[k, 7:13], qk, qdk, qddk)
            else:
                qk, qdk = ys[k, 13:19], ys[k, 19:25]
                nd, _, ta, tq = self.evaluate(t[k], quat[k], ys[k, 7:13], qk, qdk)
            q[k], qd[k], nu_dot[k], tau_arm[k], tau_q[k] = qk, qdk, nd, ta, tq
        return ReferenceResult(
            t=t, p_n=ys[:, :3], quat=quat, nu=ys[:, 7:13], q=q, qd=qd, nu_dot=nu_dot, tau_arm=tau_arm, tau_q=tau_q
        )


# --------------------------------------------------------------------------------------------
def _link_velocities(model: UVMSModel, nu: np.ndarray, q: np.ndarray, qd: np.ndarray):
    """Absolute COM velocities (6,3), angular velocities (6,3), COM positions (6,3) and world
    inertias (6,3,3) of the links, frame 0 (an independent forward recursion, no accelerations)."""
    a = model.arm
    kin = arm.forward_kinematics(a, q)
    V0 = mnt.base_twist(model.mount, nu)
    z, o = kin.z, kin.o
    w = V0[3:] + np.cumsum(z * qd[:, None], axis=0)
    v_o = V0[:3] + np.cumsum(np.cross(w, o[1:] - o[:6]), axis=0)
    c, _, Iw = arm._link_world(a, kin)
    v_c = v_o + np.cross(w, c - o[1:])
    return v_c, w, c, Iw


def momentum(model: UVMSModel, p_n: np.ndarray, quat: np.ndarray, nu: np.ndarray, q: np.ndarray, qd: np.ndarray):
    """Linear momentum (3,) kg m/s and angular momentum about the NED origin (3,) kg m^2/s, both
    in NED, of vehicle (rigid body only, ``M_RB``) plus arm links."""
    R_nb = quat_to_rot(quat)
    hb = model.vehicle.M_RB @ nu  # [linear; angular about CO], b
    L = R_nb @ hb[:3]
    H = np.cross(p_n, L) + R_nb @ hb[3:]
    v_c, w, c, Iw = _link_velocities(model, nu, q, qd)
    R_n0 = R_nb @ model.mount.R_b0
    m = model.arm.mass
    for i in range(6):
        Li = R_n0 @ (m[i] * v_c[i])
        ci_n = p_n + R_nb @ (model.mount.r + model.mount.R_b0 @ c[i])
        L = L + Li
        H = H + np.cross(ci_n, Li) + R_n0 @ (Iw[i] @ w[i])
    return L, H


def kinetic_energy(
    model: UVMSModel, nu: np.ndarray, q: np.ndarray, qd: np.ndarray, nu_r: np.ndarray | None = None
) -> float:
    """Kinetic energy (J) of vehicle (``M_RB``, plus ``M_A`` on the relative velocity) and arm links."""
    nu_r = nu if nu_r is None else nu_r
    E = 0.5 * float(nu @ model.vehicle.M_RB @ nu) + 0.5 * float(nu_r @ model.vehicle.M_A @ nu_r)
    v_c, w, _, Iw = _link_velocities(model, nu, q, qd)
    E += 0.5 * float(np.sum(model.arm.mass * np.sum(v_c * v_c, axis=1)))
    E += 0.5 * float(np.einsum("ix,ixy,iy->", w, Iw, w))
    return E
