"""Each FMU alone in FMPy's ``fmpy.simulate_fmu`` with input signals from a CSV file, the way a
user tries one FMU before wiring a system, against the physics core.

How ``simulate_fmu`` applies inputs (FMPy 0.3.32, co-simulation): before every
``fmi2DoStep(t_k, h)`` it sets each continuous input to the CSV signal at t_k, interpolated
linearly, and at a time listed twice it takes the second row ("after event"). The CSV below
lists every communication point twice (value of the step before, value of the step after), so
the input is constant over each step and equals u_k on [t_k, t_k+1). ``output_interval`` is
the communication step; the result has one row per point, row 0 after initialisation (inputs
u_0 already set in initialisation mode), row k+1 after the step from t_k. So:

* vehicle: row k+1 = ``vehicle.integrate`` of row k with u_k (RK4, n_substeps);
* arm (mode 1, joint motion from inputs): row k = ``manipulator.inverse_dynamics(u_{k-1})``
  (row 0: u_0), the outputs being computed at the end of the step from the inputs it held;
* coupling (stateless, direct feedthrough): row k = the ``uvms_fmu.physics.mount`` functions of
  u_{k-1} (row 0: u_0): the recorder reads right after the step, before the next inputs.

Tolerances: 1e-12 relative / 1e-10 absolute (floating-point reordering only; measured
<= 1e-13 on 2026-12-13).
"""

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

from uvms_fmu.physics import manipulator as arm, mount as mnt, vehicle as veh
from uvms_fmu.physics.rotations import euler_to_quat, quat_to_euler
from uvms_fmu.app.system import fmu_paths

H, N = 0.05, 20  # communication step (s), number of steps


def input_csv(path, signals: dict[str, np.ndarray]) -> np.ndarray:
    """Write step-wise constant signals ({name: (N, ...) values per step}) as an FMPy input CSV
    (every interior point twice) and read it back as simulate_fmu's structured array."""
    names = list(signals)
    t = [0.0]
    rows = [np.concatenate([np.ravel(signals[n][0]) for n in names])]
    for k in range(1, N + 1):
        prev = np.concatenate([np.ravel(signals[n][k - 1]) for n in names])
        t.append(k * H)
        rows.append(prev)
        if k < N:
            t.append(k * H)
            rows.append(np.concatenate([np.ravel(signals[n][k]) for n in names]))
    cols = []
    for n in names:
        w = np.atleast_2d(signals[n][0]).size
        cols += [n] if w == 1 else [f"{n}{c}" for c in SUFFIX[n]]
    data = np.column_stack([t, np.array(rows)])
    np.savetxt(path, data, delimiter=",", header=",".join(["time"] + cols), comments="", fmt="%.17g")
    return read_csv(str(path))


SUFFIX = {
    "thruster_force": [f"[{i}]" for i in range(1, 8)],
    "tau_manipulator": [f".{c}" for c in "XYZKMN"],
    "q_in": None,
    "qd_in": None,
    "qdd_in": None,
    "base_twist": [f".{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")],
    "base_acceleration": [f".{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")],
    "gravity_base": [".x", ".y", ".z"],
    "quaternion": [".eta", ".eps1", ".eps2", ".eps3"],
    "nu": [f".{c}" for c in "uvwpqr"],
    "nu_dot": [f".{c}" for c in "uvwpqr"],
    "wrench_base": [f".{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz")],
}
J = ("base_yaw", "shoulder_pitch", "elbow_pitch", "forearm_roll", "wrist_pitch", "wrist_roll")
for _n in ("q_in", "qd_in", "qdd_in"):
    SUFFIX[_n] = [f".{j}" for j in J]


def cols(res, var, suffix):
    return np.column_stack([res[f"{var}{s}"] for s in suffix])


def test_vehicle_alone_with_thrusters_and_manipulator_wrench(uvms_fmus, model, tmp_path, rng):
    f = rng.normal(size=(N, 7)) * 150
    tm = rng.normal(size=(N, 6)) * np.array([50, 50, 50, 20, 20, 20])
    sig = input_csv(tmp_path / "vehicle_inputs.csv", {"thruster_force": f, "tau_manipulator": tm})
    e0 = [0.05, -0.1, 0.3]
    res = simulate_fmu(
        str(fmu_paths(uvms_fmus)["vehicle"]),
        stop_time=N * H,
        output_interval=H,
        input=sig,
        start_values={"n_substeps": 3, "euler_0.roll": e0[0], "euler_0.pitch": e0[1], "euler_0.yaw": e0[2]},
        output=[f"position_ned.{c}" for c in ("north", "east", "down")]
        + [f"euler.{c}" for c in ("roll", "pitch", "yaw")]
        + [f"nu.{c}" for c in "uvwpqr"],
    )
    assert len(res) == N + 1
    np.testing.assert_allclose(res["time"], np.arange(N + 1) * H, rtol=0, atol=1e-12)
    V = model.vehicle
    x = np.concatenate([np.zeros(3), euler_to_quat(*e0), np.zeros(6)])
    for k in range(N + 1):
        if k:
            x = veh.integrate(V, x, H, 3, tm[k - 1] + veh.thrust(V, f[k - 1]), np.zeros(3))
        np.testing.assert_allclose(
            cols(res[k : k + 1], "position_ned", (".north", ".east", ".down"))[0], x[:3], rtol=1e-12, atol=1e-10
        )
        np.testing.assert_allclose(
            cols(res[k : k + 1], "euler", (".roll", ".pitch", ".yaw"))[0], quat_to_euler(x[3:7]), rtol=1e-12, atol=1e-10
        )
        np.testing.assert_allclose(
            cols(res[k : k + 1], "nu", [f".{c}" for c in "uvwpqr"])[0], x[7:], rtol=1e-12, atol=1e-10
        )
    assert np.abs(x[7:]).max() > 1e-3  # the inputs did move it


def test_arm_alone_in_mode_1_on_a_moving_base(uvms_fmus, model, tmp_path, rng):
    lo, hi = model.arm.lower, model.arm.upper
    q = lo + (hi - lo) * rng.uniform(0.2, 0.8, size=(N, 6))
    qd, qdd = rng.normal(size=(N, 6)) * 0.2, rng.normal(size=(N, 6)) * 0.5
    V0, A0 = rng.normal(size=(N, 6)) * 0.1, rng.normal(size=(N, 6)) * 0.2
    g0 = np.array([0.3, -0.2, -9.80]) + rng.normal(size=(N, 3)) * 0.05
    sig = input_csv(
        tmp_path / "arm_inputs.csv",
        {"q_in": q, "qd_in": qd, "qdd_in": qdd, "base_twist": V0, "base_acceleration": A0, "gravity_base": g0},
    )
    res = simulate_fmu(
        str(fmu_paths(uvms_fmus)["arm"]),
        stop_time=N * H,
        output_interval=H,
        input=sig,
        start_values={"mode": 1},
        output=[f"tau.{j}" for j in J] + [f"wrench_base.{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz")],
    )
    assert len(res) == N + 1
    for k in range(N + 1):
        u = max(k - 1, 0)
        tau, F0 = arm.inverse_dynamics(model.arm, q[u], qd[u], qdd[u], V0[u], A0[u], g0[u], np.zeros(3), np.zeros(6))
        np.testing.assert_allclose(cols(res[k : k + 1], "tau", [f".{j}" for j in J])[0], tau, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(
            cols(res[k : k + 1], "wrench_base", SUFFIX["wrench_base"])[0], F0, rtol=1e-12, atol=1e-10
        )


def test_coupling_alone_with_vehicle_motion_and_arm_wrench(uvms_fmus, model, tmp_path, rng):
    quat = np.array([euler_to_quat(*e) for e in rng.normal(size=(N, 3)) * 0.3])
    nu, nud = rng.normal(size=(N, 6)) * 0.3, rng.normal(size=(N, 6)) * 0.5
    F0 = rng.normal(size=(N, 6)) * 100
    sig = input_csv(tmp_path / "coupling_inputs.csv", {"quaternion": quat, "nu": nu, "nu_dot": nud, "wrench_base": F0})
    TW = SUFFIX["base_twist"]
    res = simulate_fmu(
        str(fmu_paths(uvms_fmus)["coupling"]),
        stop_time=N * H,
        output_interval=H,
        input=sig,
        output=[f"base_twist{s}" for s in TW]
        + [f"base_acceleration{s}" for s in TW]
        + ["gravity_base.x", "gravity_base.y", "gravity_base.z"]
        + [f"tau_manipulator{s}" for s in SUFFIX["tau_manipulator"]]
        + ["mount_power"],
    )
    M = model.mount
    for k in range(N + 1):
        u = max(k - 1, 0)
        r = res[k : k + 1]
        np.testing.assert_allclose(cols(r, "base_twist", TW)[0], mnt.base_twist(M, nu[u]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            cols(r, "base_acceleration", TW)[0], mnt.base_acceleration(M, nu[u], nud[u]), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            cols(r, "gravity_base", (".x", ".y", ".z"))[0],
            mnt.ned_vector_in_base(M, quat[u], np.array([0, 0, 9.81])),
            rtol=1e-12,
            atol=1e-12,
        )
        np.testing.assert_allclose(
            cols(r, "tau_manipulator", SUFFIX["tau_manipulator"])[0],
            mnt.wrench_to_body(M, F0[u]),
            rtol=1e-12,
            atol=1e-10,
        )
        assert r["mount_power"][0] == pytest.approx(F0[u] @ mnt.base_twist(M, nu[u]), rel=1e-12, abs=1e-10)
