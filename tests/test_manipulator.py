"""Orion 7R kinematics and dynamics (thesis ch. 4-5).

Expected values: the thesis's geometry (Table 1.1 reach, eq. 8.1), analytic identities
(eq. 4.35 J^T F, M qdd + C qd + N of eq. 5.11 against the recursion), and an independent
rigid-body library (Pinocchio, test-only) for the recursive Newton-Euler on fixed and moving
bases and for the inertia blocks of eq. 6.23.
"""

from dataclasses import replace

import numpy as np
import pytest

from uvms_fmu.physics import manipulator as arm
from uvms_fmu.errors import ReachError

pin = pytest.importorskip("pinocchio", reason="Pinocchio (package 'pin') is a test dependency: pip install -e .[test]")

D = np.radians
STOWED = D([0, 0, 0, 0, -90, 0])
EXTENDED = D([0, -60, 120, 0, -60, 0])  # eq. 8.1
DOWN = D([0, -60, 60, 0, -90, 0])  # eq. 8.4


@pytest.fixture(scope="module")
def A(model):
    return replace(model.arm, drag_enabled=False)


def random_q(A, rng):
    return rng.uniform(A.lower, A.upper)


# ---- Pinocchio model of the same arm, built from Table 4.1 independently of forward_kinematics
def pin_model(A, floating: bool):
    model = pin.Model()
    parent = 0
    if floating:
        parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
    prev_K = np.eye(4)
    for i in range(6):
        Rz = np.eye(4)
        c, s = np.cos(A.offset[i]), np.sin(A.offset[i])
        Rz[:2, :2] = [[c, -s], [s, c]]
        P = prev_K @ Rz
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(P[:3, :3], P[:3, 3]), f"j{i + 1}")
        # DH frame i = joint frame * K_i: move link inertia into the joint frame
        ca, sa = np.cos(A.alpha[i]), np.sin(A.alpha[i])
        K = np.array([[1, 0, 0, A.a[i]], [0, ca, -sa, 0], [0, sa, ca, A.d[i]], [0, 0, 0, 1.0]])
        com = K[:3, :3] @ A.com[i] + K[:3, 3]
        I = K[:3, :3] @ A.inertia[i] @ K[:3, :3].T
        model.appendBodyToJoint(jid, pin.Inertia(A.mass[i], com, I), pin.SE3.Identity())
        prev_K, parent = K, jid
    return model


def test_forward_kinematics_reach_and_stow(A, params):
    """Eq. 8.1 reaches 1.5-1.75 m (Table 1.1: 1532 mm; the DH chain gives 1.718 m); the stowed pose
    stays in the stow box of orion7r.toml; eq. 8.4 points down (below the base)."""
    lo, hi = params["orion7r.extended_reach_check"]
    p_ext, _ = arm.end_effector_pose(A, EXTENDED)
    assert lo <= np.linalg.norm(p_ext) <= hi
    assert p_ext[0] == pytest.approx(1.7184, abs=1e-3)  # forward along x0
    kin = arm.forward_kinematics(A, STOWED)
    box = params["orion7r.stow_box"]
    assert np.all(kin.o >= box[:, 0]) and np.all(kin.o <= box[:, 1])
    p_down, _ = arm.end_effector_pose(A, DOWN)
    assert p_down[2] < -0.3


def test_forward_kinematics_matches_dh_product_and_pinocchio(A, rng):
    pm = pin_model(A, floating=False)
    pd = pm.createData()
    for _ in range(10):
        q = random_q(A, rng)
        T = np.eye(4)
        for i in range(6):
            T = T @ arm.dh_transform(A.alpha[i], A.a[i], A.d[i], q[i] + A.offset[i])  # eq. 4.4-4.6
        p, R = arm.end_effector_pose(A, q)
        assert np.allclose(T[:3, 3], p, atol=1e-14) and np.allclose(T[:3, :3], R, atol=1e-14)
        pin.forwardKinematics(pm, pd, q)
        # joint 6 frame origin == DH frame 5 origin == frame 6 origin (a6 = d6 = 0)
        assert np.allclose(pd.oMi[6].translation, p, atol=1e-12)


def test_jacobian_table_4_2_against_finite_differences(A, rng):
    q = random_q(A, rng)
    J = arm.jacobian(A, q)
    h = 1e-7
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        p1, R1 = arm.end_effector_pose(A, q + dq)
        p0, R0 = arm.end_effector_pose(A, q - dq)
        assert np.allclose((p1 - p0) / (2 * h), J[:3, i], atol=1e-7)
        W = (R1 - R0) / (2 * h) @ arm.end_effector_pose(A, q)[1].T
        assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], J[3:, i], atol=1e-7)


def test_singularity_measure(A):
    """The arm stretched straight (q2 = q3 = 0 with the forearm in line) is near a boundary
    singularity: the smallest singular value is far smaller than in the working pose of eq. 8.1."""
    s_ext, _ = arm.manipulability(arm.jacobian(A, EXTENDED))
    s_sing, _ = arm.manipulability(arm.jacobian(A, D([0, 0, 0, 0, 0, 0])))
    assert s_ext > 0.05
    assert s_sing < 1e-3 * s_ext


def test_inverse_kinematics_nearest_and_errors(A, rng):
    q_true = D([10, -40, 90, 20, -50, 30])
    p, R = arm.end_effector_pose(A, q_true)
    q0 = q_true + D([4, -3, 5, -4, 3, 2])
    q = arm.inverse_kinematics(A, p, q0, R_target=R)
    assert np.allclose(q, q_true, atol=1e-5)  # the solution nearest the start (4.1.3.1)
    assert arm.in_range(A, q)
    q = arm.inverse_kinematics(A, p, q0)  # position only: redundant, stays near q0
    assert np.linalg.norm(arm.end_effector_pose(A, q)[0] - p) < 1e-6
    with pytest.raises(ReachError, match="beyond the arm's reach"):
        arm.inverse_kinematics(A, [2.5, 0, 0], q0)
    with pytest.raises(ReachError, match="joint ranges"):
        arm.inverse_kinematics(A, [-1.0, 0.0, 0.2], q0)  # behind the base: needs q1 = 180 deg


def test_static_forces_eq_4_35_to_4_43(A, rng):
    q = random_q(A, rng)
    F = rng.normal(size=6) * 50
    tau, W = arm.static_wrench_propagation(A, q, F)
    assert np.allclose(tau, arm.jacobian(A, q).T @ F, atol=1e-10)  # eq. 4.35
    p, _ = arm.end_effector_pose(A, q)
    assert np.allclose(W[0], np.concatenate([F[:3], F[3:] + np.cross(p, F[:3])]), atol=1e-10)  # eq. 4.41
    # the same through the dynamics: a massless, motionless arm passes F_ee to its base
    tau_d, F0 = arm.inverse_dynamics(A, q, np.zeros(6), np.zeros(6), F_ee=F)
    tau_0, F0_0 = arm.inverse_dynamics(A, q, np.zeros(6), np.zeros(6))
    assert np.allclose(tau_0 - tau_d, tau, atol=1e-9)
    assert np.allclose(F0 - F0_0, W[0], atol=1e-9)


def test_rnea_equals_lagrangian_matrices(A, rng):
    """M(q) qdd + C(q, qd) qd + N(q) (eq. 5.4, 5.12-5.16) equals the recursion on a fixed base."""
    g0 = np.array([0, 0, -9.81])
    for _ in range(5):
        q, qd, qdd = random_q(A, rng), rng.normal(size=6), rng.normal(size=6)
        tau, _ = arm.inverse_dynamics(A, q, qd, qdd, g0=g0)
        M, C, N = arm.mass_matrix(A, q), arm.coriolis_matrix(A, q, qd), arm.potential_forces(A, q, g0)
        assert np.allclose(tau, M @ qdd + C @ qd + N, rtol=1e-10, atol=1e-9)
        assert np.allclose(M, M.T, atol=1e-12) and np.all(np.linalg.eigvalsh(M) > 0)
        # Mdot - 2C is skew-symmetric (property of the Christoffel form)
        h = 1e-6
        Md = (arm.mass_matrix(A, q + h * qd) - arm.mass_matrix(A, q - h * qd)) / (2 * h)
        S = Md - 2 * C
        assert np.allclose(S, -S.T, atol=1e-6)


def test_rnea_fixed_base_matches_pinocchio(A, rng):
    pm = pin_model(A, floating=False)
    pm.gravity.linear = np.array([0, 0, -9.81])
    pd = pm.createData()
    g0 = np.array([0, 0, -9.81])
    A0 = replace(A, rho=0.0)  # Pinocchio has no buoyancy
    for _ in range(10):
        q, qd, qdd = random_q(A, rng), rng.normal(size=6), rng.normal(size=6)
        tau, _ = arm.inverse_dynamics(A0, q, qd, qdd, g0=g0)
        assert np.allclose(tau, pin.rnea(pm, pd, q, qd, qdd), rtol=1e-10, atol=1e-9)


def test_rnea_moving_base_matches_pinocchio(A, rng):
    """Moving base: base twist and acceleration in frame 0, gravity in frame 0, buoyancy as
    external forces for Pinocchio; joint torques and the base reaction wrench agree to 1e-9."""
    pm = pin_model(A, floating=True)
    pd = pm.createData()
    for _ in range(10):
        q, qd, qdd = random_q(A, rng), rng.normal(size=6), rng.normal(size=6)
        V0, Adot = rng.normal(size=6), rng.normal(size=6)  # Adot: rate of the twist components
        Rwb = pin.Quaternion(rng.normal(size=4)).normalized()
        qf = np.concatenate([[0, 0, 0], Rwb.coeffs(), q])
        g_w = np.array([0, 0, -9.81])
        g0 = Rwb.toRotationMatrix().T @ g_w
        # our classical acceleration of the base origin: vdot + w x v
        A0 = Adot.copy()
        A0[:3] += np.cross(V0[3:], V0[:3])
        tau, F0 = arm.inverse_dynamics(A, q, qd, qdd, V0, A0, g0)
        # buoyancy of each link as an external force in its joint frame
        pin.forwardKinematics(pm, pd, qf)
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        for i in range(6):
            oMi = pd.oMi[i + 2]
            fb_w = -A.rho * A.volume[i] * g_w
            ca, sa = np.cos(A.alpha[i]), np.sin(A.alpha[i])
            K = np.array([[1, 0, 0, A.a[i]], [0, ca, -sa, 0], [0, sa, ca, A.d[i]], [0, 0, 0, 1.0]])
            cob = K[:3, :3] @ A.cob[i] + K[:3, 3]
            f_loc = oMi.rotation.T @ fb_w
            fext[i + 2] = pin.Force(f_loc, np.cross(cob, f_loc))
        pm.gravity.linear = g_w
        taup = pin.rnea(pm, pd, qf, np.concatenate([V0, qd]), np.concatenate([Adot, qdd]), fext)
        assert np.allclose(tau, taup[6:], rtol=1e-10, atol=1e-8)
        assert np.allclose(-F0, taup[:6], rtol=1e-10, atol=1e-8)  # base wrench on the arm


def test_inertia_blocks_match_pinocchio_crba(A, rng):
    """Locked inertia, coupling block and joint-space inertia (eq. 6.23) against Pinocchio's CRBA."""
    pm = pin_model(A, floating=True)
    pd = pm.createData()
    for _ in range(5):
        q = random_q(A, rng)
        qf = np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], q])
        Mp = pin.crba(pm, pd, qf)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert np.allclose(arm.locked_inertia(A, q), Mp[:6, :6], atol=1e-10)
        assert np.allclose(arm.coupling_inertia(A, q), Mp[:6, 6:], atol=1e-10)
        assert np.allclose(arm.mass_matrix(A, q), Mp[6:, 6:], atol=1e-10)


def test_forward_dynamics_inverts_inverse_dynamics(A, rng):
    q, qd, qdd = random_q(A, rng), rng.normal(size=6), rng.normal(size=6)
    V0, A0, g0 = rng.normal(size=6), rng.normal(size=6), np.array([0.0, 0.0, -9.81])
    Ad = replace(A, drag_enabled=True)
    tau, _ = arm.inverse_dynamics(Ad, q, qd, qdd, V0, A0, g0, np.array([0.2, 0, 0]))
    assert np.allclose(arm.forward_dynamics(Ad, q, qd, tau, V0, A0, g0, np.array([0.2, 0, 0])), qdd, atol=1e-9)


def test_link_masses_and_hydrostatics(model, params):
    """Table 1.1: 54 kg in air and 38 kg in water: the links (with gripper) weigh 54 kg and
    displace 16 kg of water; a still arm at any pose gets a net vertical force of 38 kg * g."""
    A = model.arm
    assert A.mass.sum() == pytest.approx(54.0, abs=1e-12)
    assert (A.rho * A.volume).sum() == pytest.approx(16.0, abs=1e-12)
    g0 = np.array([0, 0, -9.81])
    for q in (STOWED, EXTENDED, DOWN):
        _, F0 = arm.inverse_dynamics(A, q, np.zeros(6), np.zeros(6), g0=g0)
        assert np.allclose(F0[:3], 38.0 * g0, atol=1e-10)


def test_morison_drag(model):
    """Eq. 3.21 on cylinders: a still arm in a uniform current u feels, per link,
    0.5 rho Cd D L |u_n| u_n with u_n the part of u across the link axis (the Gauss weights sum to
    the length exactly); the arm passes that force to its base. Drag always takes power from the
    joints: qd . (tau_with_drag - tau_without) > 0."""
    A = replace(model.arm, drag_enabled=True)
    q = D([20, -30, 70, 10, -60, 0])
    u = np.array([0.5, -0.2, 0.1])
    _, F0 = arm.inverse_dynamics(A, q, np.zeros(6), np.zeros(6), v_w0=u)
    kin = arm.forward_kinematics(A, q)
    axes = np.einsum("ijk,ik->ij", kin.R[1:], A.drag_axis)
    f = np.zeros(3)
    for L, e in zip(A.lengths, axes):
        un = u - (u @ e) * e
        f += 0.5 * A.rho * 1.2 * A.diameter * L * np.linalg.norm(un) * un
    assert np.allclose(F0[:3], f, rtol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd = rng.uniform(A.lower, A.upper), rng.normal(size=6)
        tau, _ = arm.inverse_dynamics(A, q, qd, np.zeros(6))
        tau0, _ = arm.inverse_dynamics(replace(A, drag_enabled=False), q, qd, np.zeros(6))
        assert qd @ (tau - tau0) > 0
