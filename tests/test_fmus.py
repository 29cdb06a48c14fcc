"""The three UVMS FMUs through FMPy's FMI calls: validation, units, outputs against direct calls
of the physics core (same inputs; tolerances a few ulps unless stated), state rollback, errors."""

import atexit
import shutil
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from uvms_fmu.physics import manipulator as arm, mount as mnt, vehicle as veh
from uvms_fmu.physics.rotations import euler_to_quat, quat_to_euler
from uvms_fmu.app.system import fmu_paths

NAMES = ("vehicle", "arm", "coupling")


class Fmu:
    """A started FMU: ``set(name, values)``, ``get(name) -> array``, ``step(t, h)``."""

    def __init__(self, path, params=None, instance="x"):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.unzip = extract(str(path))
        atexit.register(shutil.rmtree, self.unzip, True)  # FMPy's extract() leaves it behind
        self.f = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzip,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance,
        )
        self.f.instantiate(loggingOn=True)
        self.f.setupExperiment(startTime=0.0)
        self.f.enterInitializationMode()
        for k, v in (params or {}).items():
            self.set(k, v)
        self.f.exitInitializationMode()

    def names(self, var):
        return [n for n in self.vr if n == var or n.startswith(var + ".") or n.startswith(var + "[")]

    def set(self, var, values):
        names = self.names(var)
        t = self.types[names[0]]
        vals = np.ravel(values) if t == "Real" else [values]
        vrs = [self.vr[n] for n in names]
        if t == "Real":
            self.f.setReal(vrs, [float(x) for x in vals])
        elif t in ("Integer", "Enumeration"):
            self.f.setInteger(vrs, [int(x) for x in vals])
        elif t == "Boolean":
            self.f.setBoolean(vrs, [bool(x) for x in vals])

    def get(self, var):
        return np.array(self.f.getReal([self.vr[n] for n in self.names(var)]))

    def step(self, t, h):
        self.f.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.f.terminate()
        self.f.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates_and_carries_units(uvms_fmus, name):
    path = fmu_paths(uvms_fmus)[name]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    units = {u.get("name") for u in root.iter("Unit")}
    assert {"m", "rad"} & units
    reals = [sv for sv in root.iter("ScalarVariable") if sv.find("Real") is not None]
    assert reals
    for sv in reals:
        assert sv.find("Real").get("unit") in units, sv.get("name")
        assert len(sv.get("description", "")) > 10, sv.get("name")
    assert root.find("DefaultExperiment") is not None


def test_vehicle_fmu_equals_physics_core(uvms_fmus, model):
    """Four macro steps of 0.05 s with 3 RK4 sub-steps, thrusters + manipulator wrench +
    generalised force + current, from a non-trivial initial state: outputs equal
    ``vehicle.integrate`` with the same inputs to 1e-12."""
    p0, e0, n0 = [1.0, -2.0, 5.0], [0.1, -0.2, 0.3], [0.2, -0.1, 0.05, 0.02, -0.03, 0.04]
    fmu = Fmu(fmu_paths(uvms_fmus)["vehicle"], {"position_ned_0": p0, "euler_0": e0, "nu_0": n0, "n_substeps": 3})
    rng = np.random.default_rng(1)
    x = np.concatenate([p0, euler_to_quat(*e0), n0])
    V = model.vehicle
    try:
        for k in range(4):
            f, tm, tc, vc = (
                rng.normal(size=7) * 100,
                rng.normal(size=6) * 50,
                rng.normal(size=6) * 20,
                rng.normal(size=3) * 0.3,
            )
            fmu.set("thruster_force", f)
            fmu.set("tau_manipulator", tm)
            fmu.set("tau_control", tc)
            fmu.set("current_ned", vc)
            fmu.step(0.05 * k, 0.05)
            tau = tm + tc + veh.thrust(V, f)
            x = veh.integrate(V, x, 0.05, 3, tau, vc)
            assert np.allclose(fmu.get("position_ned"), x[:3], rtol=1e-12, atol=1e-12)
            assert np.allclose(fmu.get("quaternion"), x[3:7], rtol=1e-12, atol=1e-12)
            assert np.allclose(fmu.get("nu"), x[7:], rtol=1e-12, atol=1e-12)
            assert np.allclose(fmu.get("euler"), quat_to_euler(x[3:7]), atol=1e-12)
            assert np.allclose(fmu.get("nu_dot"), veh.accelerations(V, x[3:7], x[7:], tau, vc), rtol=1e-12, atol=1e-12)
    finally:
        fmu.close()


def test_arm_fmu_equals_physics_core(uvms_fmus, model):
    """Mode 0 (quintic trajectory) and mode 2 (torque-driven) on a moving base with drag and
    an end-effector wrench: torques, base wrench, joint motion and ee pose equal the core's."""
    rng = np.random.default_rng(2)
    A = replace(model.arm, drag_enabled=True)
    qs, qe = np.radians([0, -60, 60, 0, -90, 0]), np.radians([30, -20, 90, 10, -60, 20])
    fmu = Fmu(
        fmu_paths(uvms_fmus)["arm"],
        {"mode": 0, "q_start": qs, "q_end": qe, "t_start": 0.1, "duration": 1.0, "profile": 2, "drag_enabled": True},
    )
    from uvms_fmu.physics.trajectory import JointTrajectory

    tr = JointTrajectory(qs, qe, 0.1, 1.0, "quintic")
    try:
        for k in range(5):
            V0, A0, g0, vw, Fe = (
                rng.normal(size=6),
                rng.normal(size=6),
                np.array([0.3, -0.2, -9.8]),
                rng.normal(size=3) * 0.2,
                rng.normal(size=6) * 10,
            )
            for n, val in (
                ("base_twist", V0),
                ("base_acceleration", A0),
                ("gravity_base", g0),
                ("water_velocity_base", vw),
                ("wrench_ee", Fe),
            ):
                fmu.set(n, val)
            fmu.step(0.2 * k, 0.2)
            q, qd, qdd = tr(0.2 * (k + 1))
            tau, F0 = arm.inverse_dynamics(A, q, qd, qdd, V0, A0, g0, vw, Fe)
            assert np.allclose(fmu.get("q"), q, atol=1e-14)
            assert np.allclose(fmu.get("tau"), tau, rtol=1e-12, atol=1e-10)
            assert np.allclose(fmu.get("wrench_base"), F0, rtol=1e-12, atol=1e-10)
            # interface-inertia outputs: locked inertia (eq. 6.23) and the wrench at A0 = [w0 x v0, 0]
            assert np.allclose(fmu.get("locked_inertia"), arm.locked_inertia(A, q).ravel(), rtol=1e-12, atol=1e-12)
            A0f = np.concatenate([np.cross(V0[3:], V0[:3]), np.zeros(3)])
            assert np.allclose(
                fmu.get("wrench_base_free"),
                arm.inverse_dynamics(A, q, qd, qdd, V0, A0f, g0, vw, Fe)[1],
                rtol=1e-10,
                atol=1e-9,
            )
            p, R = arm.end_effector_pose(A, q)
            assert np.allclose(fmu.get("ee_position"), p, atol=1e-14)
            assert np.allclose(fmu.get("ee_euler_zyz"), arm.zyz_euler(R), atol=1e-12)
    finally:
        fmu.close()
    # torque-driven: one step of 0.01 s with 4 RK4 sub-steps against the core's forward dynamics
    fmu = Fmu(fmu_paths(uvms_fmus)["arm"], {"mode": 2, "q_start": qs, "drag_enabled": True, "n_substeps": 4})
    try:
        tq = rng.normal(size=6) * 20
        V0, A0, g0 = rng.normal(size=6) * 0.1, rng.normal(size=6) * 0.1, np.array([0, 0, -9.81])
        for n, val in (("tau_in", tq), ("base_twist", V0), ("base_acceleration", A0), ("gravity_base", g0)):
            fmu.set(n, val)
        fmu.step(0.0, 0.01)
        f = lambda y: np.concatenate(
            [y[6:], arm.forward_dynamics(A, y[:6], y[6:], tq, V0, A0, g0, np.zeros(3), np.zeros(6))]
        )
        y, dt = np.concatenate([qs, np.zeros(6)]), 0.0025
        for _ in range(4):
            k1 = f(y)
            k2 = f(y + dt / 2 * k1)
            k3 = f(y + dt / 2 * k2)
            k4 = f(y + dt * k3)
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert np.allclose(fmu.get("q"), y[:6], atol=1e-13)
        assert np.allclose(fmu.get("qd"), y[6:], atol=1e-11)
    finally:
        fmu.close()


def test_coupling_fmu_equals_mount_functions_with_feedthrough(uvms_fmus, model):
    """Outputs follow the inputs within a communication point (set, then get, no doStep)."""
    rng = np.random.default_rng(3)
    M = model.mount
    fmu = Fmu(fmu_paths(uvms_fmus)["coupling"])
    try:
        for _ in range(3):
            quat = euler_to_quat(*rng.normal(size=3) * 0.3)
            nu, nud, vc, F0 = rng.normal(size=6), rng.normal(size=6), rng.normal(size=3), rng.normal(size=6) * 100
            for n, val in (("quaternion", quat), ("nu", nu), ("nu_dot", nud), ("current_ned", vc), ("wrench_base", F0)):
                fmu.set(n, val)
            assert np.allclose(fmu.get("base_twist"), mnt.base_twist(M, nu), atol=1e-14)
            assert np.allclose(fmu.get("base_acceleration"), mnt.base_acceleration(M, nu, nud), atol=1e-13)
            assert np.allclose(
                fmu.get("gravity_base"), mnt.ned_vector_in_base(M, quat, np.array([0, 0, 9.81])), atol=1e-13
            )
            assert np.allclose(fmu.get("water_velocity_base"), mnt.ned_vector_in_base(M, quat, vc), atol=1e-14)
            assert np.allclose(fmu.get("tau_manipulator"), mnt.wrench_to_body(M, F0), atol=1e-12)
            assert np.isclose(fmu.get("mount_power")[0], F0 @ mnt.base_twist(M, nu), rtol=1e-12)
    finally:
        fmu.close()


@pytest.mark.parametrize(
    "name,params",
    [
        ("vehicle", {"nu_0": [0.3, 0.1, 0.0, 0.0, 0.1, 0.2]}),
        ("arm", {"mode": 2, "qd_0": [0.3, -0.2, 0.1, 0.5, 0.2, -0.4]}),
    ],
)
def test_state_rollback_is_bit_for_bit(uvms_fmus, name, params):
    """getFMUstate, 20 steps, setFMUstate, the same 20 steps: identical outputs (hidden state too)."""
    fmu = Fmu(fmu_paths(uvms_fmus)[name], params)
    outs = [v.name for v in fmu.md.modelVariables if v.causality == "output"]
    vrs = [fmu.vr[n] for n in outs]
    try:
        for k in range(5):
            fmu.step(0.01 * k, 0.01)
        s = fmu.f.getFMUstate()
        runs = []
        for _ in range(2):
            fmu.f.setFMUstate(s)
            for k in range(5, 25):
                fmu.step(0.01 * k, 0.01)
            runs.append(fmu.f.getReal(vrs))
        fmu.f.freeFMUstate(s)
        assert runs[0] == runs[1]
        assert np.abs(np.array(runs[0])).max() > 0
    finally:
        fmu.close()
