"""Feed-forward of the arm's wrench on the vehicle (issue 10 item 3): the model-based variant.

The measured variant is the force-torque sensor at the mount (the coupling FMU's
``tau_manipulator``, used as it is); the observer variant is :mod:`.observer`. The model-based
variant predicts the arm's reaction wrench from the joint states with the arm model, the
recursive Newton-Euler inverse dynamics of :func:`uvms_fmu.physics.manipulator.inverse_dynamics`
(thesis eq. 4.38-4.39, weight, buoyancy and Morison drag of the links), on a base moving with the
*measured* vehicle velocity ``nu`` and attitude; the vehicle's acceleration is not measured and
is taken as zero in the base acceleration (``A0 = base_acceleration(mount, nu, 0)``: the
centripetal terms of the mount point remain). The missing term is the arm's locked inertia times
the vehicle acceleration, small under DP (the vehicle is held nearly at rest). The result is
mapped to CO in b by the mount (eq. 4.41-4.43)::

    tau_arm = X^T F0(q, qd, qdd, V0 = X nu, A0, g0 = R_0b R_nb^T [0 0 g], v_w0)

All vectors SI: q (6,) rad, qd rad/s, qdd rad/s2; nu (6,) m/s, rad/s; quat (4,) body to NED;
current (3,) m/s NED; returns (6,) N, N m in b at CO.
"""

from __future__ import annotations

import numpy as np

from uvms_fmu.physics import manipulator as arm
from uvms_fmu.physics import mount as mnt


def model_wrench(arm_model, mount, q, qd, qdd, quat, nu, g: float, current_ned=np.zeros(3)) -> np.ndarray:
    """Predicted ``tau_manipulator`` (6,) N, N m at CO in b (module docstring)."""
    nu = np.asarray(nu, float)
    V0 = mnt.base_twist(mount, nu)
    A0 = mnt.base_acceleration(mount, nu, np.zeros(6))
    g0 = mnt.ned_vector_in_base(mount, np.asarray(quat, float), np.array([0.0, 0.0, float(g)]))
    v_w0 = mnt.ned_vector_in_base(mount, np.asarray(quat, float), np.asarray(current_ned, float))
    _, F0 = arm.inverse_dynamics(
        arm_model, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float), V0, A0, g0, v_w0
    )
    return mnt.wrench_to_body(mount, F0)


__all__ = ["model_wrench"]
