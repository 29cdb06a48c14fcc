"""Vehicle model (thesis ch. 2-3, 7.2): analytic properties and an independent matrix form.

Expected values are analytic properties (orthonormality, skew-symmetry, dissipation) or the
matrix equations of the thesis evaluated directly; tolerances are a few ulps of the numbers
involved unless stated.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uvms_fmu.physics import thrusters, vehicle as veh
from uvms_fmu.physics.rotations import (
    euler_rate_matrix,
    euler_to_quat,
    euler_to_rot,
    quat_rate,
    quat_to_euler,
    quat_to_rot,
)


def random_state(rng, scale=0.5):
    eul = rng.uniform([-np.pi, -1.4, -np.pi], [np.pi, 1.4, np.pi])
    return veh.initial_state(rng.normal(size=3), eul, rng.normal(size=6) * scale)


def test_rotation_orthonormal_and_matches_scipy(rng):
    for _ in range(20):
        eul = rng.uniform(-np.pi, np.pi, 3)
        eul[1] /= 2
        R = euler_to_rot(*eul)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)  # eq. 2.8
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        # independent: scipy, intrinsic z-y'-x'' == extrinsic x-y-z (eq. 2.6)
        Rs = Rotation.from_euler("ZYX", eul[::-1]).as_matrix()
        assert np.allclose(R, Rs, atol=1e-14)
        q = euler_to_quat(*eul)
        assert np.allclose(quat_to_rot(q), R, atol=1e-14)  # eq. 2.17 == eq. 2.6
        assert np.allclose(quat_to_euler(q), eul, atol=1e-12)


def test_quaternion_and_euler_kinematics_agree(rng):
    """Integrating quat_dot = T_q w and Theta_dot = T_Theta w (eq. 2.21) gives the same attitude."""
    eul = np.array([0.2, -0.3, 0.5])
    q = euler_to_quat(*eul)
    th = eul.copy()
    w = np.array([0.3, -0.2, 0.4])
    h = 1e-3
    for k in range(1000):  # RK4 on both, 1 s
        wf = lambda s: w * np.cos(k * h + s)
        f_q = lambda s, x: quat_rate(x, wf(s))
        f_e = lambda s, x: euler_rate_matrix(x[0], x[1]) @ wf(s)
        for f, name in ((f_q, "q"), (f_e, "e")):
            x = q if name == "q" else th
            k1 = f(0, x)
            k2 = f(h / 2, x + h / 2 * k1)
            k3 = f(h / 2, x + h / 2 * k2)
            k4 = f(h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if name == "q":
                q = x
            else:
                th = x
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-10)
    assert np.allclose(quat_to_euler(q), th, atol=1e-10)


def test_pitch_90_deg_is_no_singularity(model):
    """Pitching through +90 deg: the quaternion state stays finite and unit (eq. 2.21 would divide by 0)."""
    V = model.vehicle
    x = veh.initial_state(nu=(0, 0, 0, 0, 0.0, 0))
    # pitch at 1 rad/s for 2 s through theta = 90 deg, kinematics only (Euler step + normalise)
    q = x[3:7]
    for _ in range(2000):
        q = q + 1e-3 * quat_rate(q, np.array([0.0, 1.0, 0.0]))
        q /= np.linalg.norm(q)
    assert np.all(np.isfinite(q))
    R = quat_to_rot(q)
    assert np.allclose(R, Rotation.from_rotvec([0, 2.0, 0]).as_matrix(), atol=1e-5)  # 2 rad about y, past 90 deg
    # and the vehicle derivative is finite there
    xd = veh.state_derivative(
        V, np.concatenate([x[:3], euler_to_quat(0, np.pi / 2, 0), [0.1, 0, 0, 0, 0.2, 0]]), np.zeros(6), np.zeros(3)
    )
    assert np.all(np.isfinite(xd))


def test_mass_matrix_eq_7_1_and_general_form(model, params):
    M = model.vehicle.M_RB
    assert np.allclose(np.diag(M), [1700, 1700, 1700, 1381.6, 1314.6, 704.0])  # eq. 7.1
    r_g = np.array([0.1, -0.05, 0.2])
    Mg = veh.rigid_body_mass(1700.0, r_g, params["minerva2.inertia_cg"])
    assert np.allclose(Mg, Mg.T)
    assert Mg[1, 3] == pytest.approx(-1700 * 0.2)  # -m z_g, eq. 3.7
    assert Mg[0, 4] == pytest.approx(1700 * 0.2)  # m z_g
    assert np.all(np.linalg.eigvalsh(Mg) > 0)


def test_coriolis_skew_symmetric(model, rng):
    """nu^T C_RB(nu) nu = 0 and nu_r^T C_A(nu_r) nu_r = 0, and C + C^T = 0 (eq. 3.8, 3.12)."""
    M_RB = veh.rigid_body_mass(1700.0, np.array([0.05, -0.02, 0.1]), np.diag([1381.6, 1314.6, 704.0]))
    for _ in range(20):
        nu = rng.normal(size=6)
        for C in (veh.coriolis_rb(M_RB, nu), veh.coriolis_added(model.vehicle.M_A, nu)):
            assert abs(nu @ C @ nu) < 1e-9 * np.abs(C).max()
            assert np.allclose(C, -C.T, atol=1e-12 * np.abs(C).max())


def test_damping_dissipates(model, rng):
    for _ in range(20):
        nu = rng.normal(size=6)
        assert nu @ veh.damping_force(model.vehicle.D_L, model.vehicle.D_Q, nu) > 0


def test_restoring_zero_upright_when_neutral(model, rng):
    r = np.array([0.0, 0.0, -0.1])
    assert np.allclose(veh.restoring_force(1e4, 1e4, r, r, np.eye(3)), 0.0, atol=1e-12)
    # at any attitude with W = B and r_g = r_b there is no restoring force at all
    R = euler_to_rot(0.3, -0.4, 1.0)
    assert np.allclose(veh.restoring_force(1e4, 1e4, r, r, R), 0.0, atol=1e-9)
    # eq. 3.9 component form for W != B, r_g != r_b
    W, B, rg, rb = 1.2e4, 1.0e4, np.array([0.01, 0.02, 0.05]), np.array([-0.02, 0.01, -0.1])
    phi, th = 0.3, -0.4
    g_eq = np.array(
        [
            (W - B) * np.sin(th),
            -(W - B) * np.cos(th) * np.sin(phi),
            -(W - B) * np.cos(th) * np.cos(phi),
            -(rg[1] * W - rb[1] * B) * np.cos(th) * np.cos(phi) + (rg[2] * W - rb[2] * B) * np.cos(th) * np.sin(phi),
            (rg[2] * W - rb[2] * B) * np.sin(th) + (rg[0] * W - rb[0] * B) * np.cos(th) * np.cos(phi),
            -(rg[0] * W - rb[0] * B) * np.cos(th) * np.sin(phi) - (rg[1] * W - rb[1] * B) * np.sin(th),
        ]
    )
    assert np.allclose(veh.restoring_force(W, B, rg, rb, euler_to_rot(phi, th, 0.7)), g_eq, atol=1e-9)


def test_state_derivative_equals_matrix_form(model, rng):
    """The scalar-arithmetic derivative equals eq. 3.30 assembled from the matrices of eq.
    3.8, 3.12, 3.22, 3.9 and solved with numpy, with a current (eq. 3.4-3.5)."""
    V = model.vehicle
    for _ in range(10):
        x = random_state(rng)
        tau = rng.normal(size=6) * 200
        vc = rng.normal(size=3) * 0.5
        xd = veh.state_derivative(V, x, tau, vc)
        R = quat_to_rot(x[3:7])
        nu = x[7:]
        nu_r = nu.copy()
        nu_r[:3] -= R.T @ vc
        ncd = np.zeros(6)
        ncd[:3] = -np.cross(nu[3:], R.T @ vc)
        rhs = (
            tau
            - veh.coriolis_rb(V.M_RB, nu) @ nu
            - veh.coriolis_added(V.M_A, nu_r) @ nu_r
            - veh.damping_force(V.D_L, V.D_Q, nu_r)
            - veh.restoring_force(V.W, V.B, V.r_g, V.r_b, R)
            + V.M_A @ ncd
        )
        assert np.allclose(xd[7:], np.linalg.solve(V.M_RB + V.M_A, rhs), rtol=1e-12, atol=1e-12)
        assert np.allclose(xd[:3], R @ nu[:3], atol=1e-14)
        assert np.allclose(xd[3:7], quat_rate(x[3:7], nu[3:]), atol=1e-14)


def test_integrator_keeps_quaternion_unit_and_converges(model):
    """RK4 with normalisation: |q| = 1 to 1e-15; 4th-order convergence of the end state (ratio of
    errors for h and h/2 about 16, accepted 10-22)."""
    V = model.vehicle
    x0 = veh.initial_state(nu=(0.3, 0.1, -0.1, 0.2, -0.1, 0.3))
    tau = np.array([50.0, -20, 30, 10, -5, 8])
    fine = veh.integrate(V, x0, 2.0, 800, tau, np.zeros(3))
    errs = [np.abs(veh.integrate(V, x0, 2.0, n, tau, np.zeros(3)) - fine).max() for n in (20, 40)]
    assert 10 < errs[0] / errs[1] < 22
    assert abs(np.linalg.norm(fine[3:7]) - 1.0) < 1e-15


def test_thruster_configuration(params):
    """Tables 1.3-1.4 in the body frame: 6x7 of rank 6; thruster 1 is forward-port and points
    forward-starboard at 45 deg; the four horizontal thrusters together give surge and, as they
    sit 0.165 m above CO, a pitch moment z F_x = -0.165 * 4 cos(45 deg)."""
    T = thrusters.configuration_matrix(params["minerva2.thruster_positions_cad"], params["minerva2.thruster_angles"])
    assert T.shape == (6, 7)
    assert np.linalg.matrix_rank(T) == 6
    r = thrusters.cad_to_body(params["minerva2.thruster_positions_cad"]) / 1000
    assert np.allclose(r[0], [0.92, -0.52, -0.165])
    assert np.allclose(T[:3, 0], [np.sqrt(0.5), np.sqrt(0.5), 0.0])
    tau = T @ np.array([1, 1, 1, 1, 0, 0, 0.0])
    assert np.allclose(tau, [4 * np.sqrt(0.5), 0, 0, 0, -0.165 * 4 * np.sqrt(0.5), 0], atol=1e-12)
    # vertical thrusters push up (negative z_b)
    assert np.all(T[2, 4:] < 0)
