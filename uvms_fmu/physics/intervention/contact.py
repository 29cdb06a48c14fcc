"""Compliant contact of the end effector with the environment (issue 11, item 4).

Surfaces are planes ``(point c, unit normal n)`` in a world frame ``w``, ``n`` pointing into the
water (the free side). The seabed is the plane ``z_n = z_seabed`` of NED (z down), normal
``[0, 0, -1]`` (up); the panel is vertical, its normal horizontal. For a contact point ``p``
(the tool tip, ``tool_offset`` m along z_6 from the frame-6 origin) moving with ``v``:

    penetration  d = (c - p) . n,      rate  d_dot = -v . n
    normal force F_n = max(0, k d^n (1 + alpha d_dot))       Hunt and Crossley (1975)
                 F_n = max(0, k d + b d_dot)                  spring-damper (Kelvin-Voigt)
    friction     f_t = -(mu F_n tanh(|v_t|/v_s) + b_v |v_t|) v_t/|v_t|,   v_t = v - (v.n) n

(F_n = 0 when d <= 0; the tanh regularises Coulomb's law, Andersson et al. 2007). The force on
the tool is ``F_n n + f_t``. :func:`end_effector_contact_wrench` sums it over the surfaces and
returns the wrench on the end effector in the form of the Orion FMU's ``wrench_ee`` input:
frame 0, ``[force N; moment N m about the ee origin]`` (fmus/orion7r/Orion7RDynamics.py), the
moment being ``r x f`` with ``r`` the tool offset vector. With the world frame = NED, pass
``R_w0 = R_n0`` (frame 0 to NED, the vehicle attitude times the mount rotation); for a fixed
arm studied in its own base frame, ``w = 0`` and ``R_w0 = I``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_fmu.physics.rotations import cross3

from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.manipulator import ArmModel, forward_kinematics, jacobian

MODELS = ("hunt-crossley", "spring-damper")


@dataclass(frozen=True)
class Plane:
    """Contact surface: ``point`` (3,) m on it and unit ``normal`` (3,) into the water, frame w."""

    point: np.ndarray
    normal: np.ndarray
    name: str = "plane"

    def __post_init__(self):
        n = np.asarray(self.normal, float).reshape(3)
        norm = float(np.linalg.norm(n))
        if not norm > 0 or not math.isfinite(norm):
            raise ParameterError(f"{self.name}.normal", "Plane", f"must be a non-zero vector, got {n.tolist()}")
        object.__setattr__(self, "normal", n / norm)
        object.__setattr__(self, "point", np.asarray(self.point, float).reshape(3))


def seabed(z_seabed: float) -> Plane:
    """Seabed ``z = z_seabed`` m in NED (z down), normal up ``[0, 0, -1]``."""
    return Plane(np.array([0.0, 0.0, z_seabed]), np.array([0.0, 0.0, -1.0]), "seabed")


def panel(point: np.ndarray, normal: np.ndarray) -> Plane:
    """Vertical panel through ``point`` (3,) m NED with horizontal outward ``normal`` (3,)."""
    n = np.asarray(normal, float)
    if abs(n[2]) > 1e-9 * np.linalg.norm(n):
        raise ParameterError("panel.normal", "panel", f"a vertical panel needs a horizontal normal (z_n = 0), got {n.tolist()}")
    return Plane(point, n, "panel")


@dataclass(frozen=True)
class ContactParameters:
    """``stiffness`` k (N/m^exponent), ``exponent`` n, ``damping`` (Hunt-Crossley: alpha s/m,
    ``c = alpha k``; spring-damper: b N s/m), ``mu`` Coulomb coefficient, ``v_slip`` v_s m/s,
    ``viscous`` b_v N s/m, ``model`` one of :data:`MODELS`."""

    stiffness: float
    exponent: float = 1.0
    damping: float = 0.0
    mu: float = 0.0
    v_slip: float = 0.005
    viscous: float = 0.0
    model: str = "hunt-crossley"

    def __post_init__(self):
        if self.model not in MODELS:
            raise ParameterError("contact.model", "ContactParameters", f"{self.model!r} is not one of {', '.join(MODELS)}")
        if not (self.stiffness > 0 and self.exponent > 0 and self.v_slip > 0 and self.damping >= 0 and self.mu >= 0 and self.viscous >= 0):
            raise ParameterError("contact", "ContactParameters", f"stiffness, exponent, v_slip must be > 0 and damping, mu, viscous >= 0: {self}")


def contact_parameters(ip) -> ContactParameters:
    """Hunt-Crossley :class:`ContactParameters` of ``intervention.toml`` (``contact_*``)."""
    return ContactParameters(ip["contact_stiffness"], ip["contact_exponent"], ip["contact_damping_ratio"],
                             ip["contact_friction_coefficient"], ip["contact_friction_velocity"], ip["contact_viscous_friction"])


def default_surfaces(ip) -> tuple[Plane, Plane]:
    """Seabed and panel of ``intervention.toml``, NED."""
    return seabed(ip["seabed_depth"]), panel(ip["panel_point"], ip["panel_normal"])


def plane_contact_force(plane: Plane, cp: ContactParameters, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Force (3,) N on a contact point at ``p`` (3,) m moving with ``v`` (3,) m/s, frame w, from
    ``plane`` (module docstring). Returns ``(force, d, F_n)``: also the penetration d (m, > 0 in
    contact) and the normal force F_n >= 0 (N)."""
    n = plane.normal
    d = float((plane.point - p) @ n)
    if d <= 0.0:
        return np.zeros(3), d, 0.0
    vn = float(v @ n)
    d_dot = -vn
    if cp.model == "hunt-crossley":
        Fn = cp.stiffness * d**cp.exponent * (1.0 + cp.damping * d_dot)
    else:
        Fn = cp.stiffness * d**cp.exponent + cp.damping * d_dot
    Fn = max(0.0, Fn)
    vt = v - vn * n
    s = float(np.linalg.norm(vt))
    x = s / cp.v_slip
    g = (math.tanh(x) / s) if x > 1e-8 else 1.0 / cp.v_slip  # tanh(s/v_s)/s, finite at s = 0
    ft = -(cp.mu * Fn * g + cp.viscous) * vt
    return Fn * n + ft, d, Fn


@dataclass(frozen=True)
class ContactState:
    """Per surface (same order as given): ``penetration`` (k,) m, ``normal_force`` (k,) N,
    ``force_w`` (k, 3) N in frame w; the contact point ``tip_w`` (3,) m."""

    penetration: np.ndarray
    normal_force: np.ndarray
    force_w: np.ndarray
    tip_w: np.ndarray


def end_effector_contact_wrench(
    surfaces,
    cp: ContactParameters,
    p_ee: np.ndarray,
    R_e: np.ndarray,
    v_ee: np.ndarray,
    w_ee: np.ndarray,
    R_w0: np.ndarray | None = None,
    tool_offset: float = 0.0,
) -> tuple[np.ndarray, ContactState]:
    """Contact wrench on the end effector for the Orion FMU's ``wrench_ee`` (module docstring).

    Inputs in frame w: ee (frame-6 origin) position ``p_ee`` (3,) m, orientation ``R_e`` (3,3) =
    R_w6, velocity ``v_ee`` (3,) m/s and angular velocity ``w_ee`` (3,) rad/s; ``R_w0`` (3,3)
    maps frame 0 into w (None: w is frame 0). The tool tip is ``r = tool_offset R_e[:, 2]``
    from the ee origin, with velocity ``v_ee + w_ee x r``. Returns ``(wrench (6,) frame 0
    [f; r x f about the ee origin], ContactState)``."""
    r = tool_offset * np.asarray(R_e, float)[:, 2]
    tip = np.asarray(p_ee, float) + r
    v_tip = np.asarray(v_ee, float) + cross3(w_ee, r)
    f = np.zeros(3)
    pen, fn, fw = [], [], []
    for plane in surfaces:
        fi, d, Fn = plane_contact_force(plane, cp, tip, v_tip)
        f += fi
        pen.append(d), fn.append(Fn), fw.append(fi)
    m = cross3(r, f)
    if R_w0 is not None:
        f, m = R_w0.T @ f, R_w0.T @ m
    return np.concatenate([f, m]), ContactState(np.array(pen), np.array(fn), np.array(fw).reshape(-1, 3), tip)


def end_effector_state(
    model: ArmModel,
    q: np.ndarray,
    qd: np.ndarray,
    p_w0: np.ndarray | None = None,
    R_w0: np.ndarray | None = None,
    V0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """End-effector pose and velocity in frame w for :func:`end_effector_contact_wrench`:
    ``(p_ee, R_w6, v_ee, w_ee)``, from the joint state (6,) and the base: frame 0's origin
    ``p_w0`` (3,) m and rotation ``R_w0`` (3,3) in w, base twist ``V0`` (6,) (absolute, frame 0).
    ``v = R_w0 (v_0 + w_0 x o_6 + J_v qd)``, ``w = R_w0 (w_0 + J_w qd)`` (Table 4.2)."""
    kin = forward_kinematics(model, q)
    J = jacobian(model, q, kin)
    V0 = np.zeros(6) if V0 is None else V0
    R = np.eye(3) if R_w0 is None else R_w0
    p = np.zeros(3) if p_w0 is None else p_w0
    o6 = kin.o[6]
    v0 = V0[:3] + cross3(V0[3:], o6) + J[:3] @ qd
    w0 = V0[3:] + J[3:] @ qd
    return p + R @ o6, R @ kin.R[6], R @ v0, R @ w0
