"""Mount coupling (eq. 4.18-4.24, 4.41-4.43): kinematics against finite differences of the mount
point's NED trajectory, wrench and inertia maps against power and energy identities."""

import numpy as np

from uvms_fmu.physics import mount as mnt, vehicle as veh
from uvms_fmu.physics.rotations import quat_to_rot


def test_base_twist_and_acceleration_against_finite_differences(model):
    """Mount point p_m = p_n + R r, frame-0 axes R_n0 = R R_b0: the base twist and (absolute)
    acceleration equal the central differences of the mount point along a vehicle trajectory
    (tolerance 1e-6 relative, from h = 1e-4 s differences)."""
    V, M = model.vehicle, model.mount
    x = veh.initial_state((1, 2, 3), (0.2, -0.1, 0.5), (0.4, -0.2, 0.3, 0.3, -0.2, 0.4))
    tau = np.array([300.0, -100, 200, 150, -80, 60])
    f = lambda xx: veh.state_derivative(V, xx, tau, np.zeros(3))
    h = 1e-4
    xs = [x]
    for _ in range(2):
        xs.append(veh.rk4_step(lambda s, xx: f(xx), xs[-1], h))
    xm, x0, xp = xs[0], xs[1], xs[2]
    pm = [xx[:3] + quat_to_rot(xx[3:7]) @ M.r for xx in (xm, x0, xp)]
    R_n0 = quat_to_rot(x0[3:7]) @ M.R_b0
    nu, nu_dot = x0[7:], f(x0)[7:]
    V0 = mnt.base_twist(M, nu)
    A0 = mnt.base_acceleration(M, nu, nu_dot)
    v_fd = (pm[2] - pm[0]) / (2 * h)
    a_fd = (pm[2] - 2 * pm[1] + pm[0]) / h**2
    assert np.allclose(R_n0 @ V0[:3], v_fd, rtol=1e-6, atol=1e-8)
    assert np.allclose(R_n0 @ A0[:3], a_fd, rtol=1e-5, atol=1e-5)
    assert np.allclose(M.R_b0 @ V0[3:], nu[3:])


def test_wrench_map_preserves_power_and_inertia_map_energy(model, rng):
    """F0 . V0 = tau . nu for every nu (eq. 4.41 is the dual of the twist map) and
    0.5 V0^T M0 V0 = 0.5 nu^T (X^T M0 X) nu."""
    M = model.mount
    M0 = np.diag([54.0] * 3 + [3.0, 4.0, 5.0])
    for _ in range(10):
        nu, F0 = rng.normal(size=6), rng.normal(size=6)
        V0 = mnt.base_twist(M, nu)
        assert np.isclose(F0 @ V0, mnt.wrench_to_body(M, F0) @ nu, rtol=1e-12)
        assert np.isclose(V0 @ M0 @ V0, nu @ mnt.inertia_to_body(M, M0) @ nu, rtol=1e-12)
    # eq. 4.41 in components: force rotated, moment rotated plus r x f
    F0 = np.array([1.0, 2.0, 3.0, 0.5, -0.5, 0.2])
    tau = mnt.wrench_to_body(M, F0)
    f = M.R_b0 @ F0[:3]
    assert np.allclose(tau, np.concatenate([f, M.R_b0 @ F0[3:] + np.cross(M.r, f)]))
