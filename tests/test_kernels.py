"""The compiled kernels (uvms_fmu/physics/kernels.c, loaded by physics/kernels.py) against the
numpy code they replace, on both paths.

Expected values: the numpy implementation (manipulator.py, vehicle.py, mount.py; itself tested
against Pinocchio, scipy and the thesis in the other test files) for the agreement tests, with a
tolerance of 1e-12 relative to each result's magnitude (the two paths differ only in the order
of floating-point operations); analytic properties for the tests parametrised over the two
paths (the Lagrangian form of eq. 5.4/5.12 computed independently from the link Jacobians; the
power balance of the rigid mount). The compiled path is skipped, with the loader's reason
printed, only when no library can be loaded (CI compiles it with gcc).
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from uvms_fmu.app.reference import UVMSModel
from uvms_fmu.physics import kernels
from uvms_fmu.physics import manipulator as arm
from uvms_fmu.physics import mount as mnt
from uvms_fmu.physics import vehicle as veh
from uvms_fmu.physics.modes import TRAJECTORY_PROFILE

MODEL = UVMSModel.from_parameters()
RTOL = 1e-12


def _compiled_available() -> bool:
    before = "c" if kernels.LIB is not None else "numpy"
    ok = kernels.use("c")
    kernels.use(before)
    return ok


@pytest.fixture(params=["numpy", "c"])
def backend(request):
    """Run the test on the numpy code and on the compiled kernels."""
    before = "c" if kernels.LIB is not None else "numpy"
    if not kernels.use(request.param) and request.param == "c":
        reason = kernels.REASON
        kernels.use(before)
        print(f"compiled kernels unavailable: {reason}")
        pytest.skip(f"compiled kernels unavailable: {reason}")
    yield request.param
    kernels.use(before)


def both(fn):
    """``fn()`` on the numpy code and on the compiled kernels (skip if they are unavailable)."""
    before = "c" if kernels.LIB is not None else "numpy"
    try:
        kernels.use("numpy")
        a = fn()
        if not kernels.use("c"):
            print(f"compiled kernels unavailable: {kernels.REASON}")
            pytest.skip(f"compiled kernels unavailable: {kernels.REASON}")
        b = fn()
    finally:
        kernels.use(before)
    return a, b


def close(a, b):
    for x, y in zip(
        np.atleast_1d(a) if not isinstance(a, tuple) else a, np.atleast_1d(b) if not isinstance(b, tuple) else b
    ):
        x, y = np.asarray(x), np.asarray(y)
        scale = max(1.0, float(np.max(np.abs(x))))
        assert np.max(np.abs(x - y)) <= RTOL * scale, (np.max(np.abs(x - y)), scale)


def test_library_name_convention_agrees():
    """The FMU build writes the library under the name the loader looks for."""
    from uvms_fmu.fmi.build import NATIVE_CFLAGS, native_library_name

    assert native_library_name(kernels.SOURCE) == kernels.library_filename()
    assert NATIVE_CFLAGS == kernels._CFLAGS


@pytest.mark.parametrize("drag", [False, True], ids=["no-drag", "drag"])
def test_arm_paths_agree(drag):
    """Forward kinematics, RNE with every input given or None, locked inertia, the arm FMU's
    outputs (free wrench, end-effector twist): compiled == numpy to 1e-12 over random
    configurations and base motions."""
    A = replace(MODEL.arm, drag_enabled=drag)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qd, qdd = rng.uniform(A.lower, A.upper), rng.normal(size=6), rng.normal(size=6)
        V0, A0, Fe = rng.normal(size=6) * 0.3, rng.normal(size=6), rng.normal(size=6) * 20
        g0 = np.array([0.5, -0.8, -9.75])
        vw = rng.normal(size=3) * 0.5
        close(*both(lambda: arm.forward_kinematics(A, q).T))
        close(*both(lambda: arm.inverse_dynamics_and_locked_inertia(A, q, qd, qdd, V0, A0, g0, vw, Fe)))
        close(*both(lambda: arm.arm_outputs(A, q, qd, qdd, V0, A0, g0, vw, Fe)[1:]))
        close(*both(lambda: arm.inverse_dynamics(A, q, qd, qdd)))
        close(*both(lambda: arm.inverse_dynamics(A, q, qd, qdd, V0=V0, g0=g0)))


@pytest.mark.parametrize("interface", [False, True], ids=["constant-M", "interface-M"])
@pytest.mark.parametrize("current", [False, True], ids=["still", "current"])
def test_vehicle_paths_agree(interface, current):
    """RK4 integration (held and ramped force, 1 and 3 sub-steps), end-of-step acceleration,
    accelerations: compiled == numpy to 1e-12 (the compiled code solves with M by Cholesky where
    the numpy code inverts it)."""
    V = MODEL.vehicle
    rng = np.random.default_rng(3)
    vc = np.array([0.3, -0.2, 0.05]) if current else np.zeros(3)
    M_b = MODEL.mount.X.T @ arm.locked_inertia(MODEL.arm, np.radians([0, -60, 60, 0, -90, 0])) @ MODEL.mount.X
    for k in range(3):
        x = veh.initial_state(rng.normal(size=3), rng.normal(size=3) * 0.3, rng.normal(size=6) * 0.3)
        tau, rate = rng.normal(size=6) * 200, rng.normal(size=6) * 50
        M = veh.interface_mass_matrix(V, M_b) if interface else None
        close(*both(lambda: veh.integrate(V, x, 0.01, 1 + 2 * (k % 2), tau, vc, tau_rate=rate if k else None, M=M)))
        close(
            *both(
                lambda: veh.manipulator_coupled_step(
                    V,
                    x,
                    0.01,
                    1,
                    tau,
                    tau[:6] * 0.1,
                    vc,
                    interface=interface,
                    extrapolation=(0, 1, 3)[k],
                    w_prev=tau * 0.09,
                    M_b=M_b if interface else None,
                    M_prev=M_b * 0.99 if interface else None,
                )[:3]
            )
        )
        close(*both(lambda: veh.accelerations(V, x[3:7], x[7:], tau, vc)))


def _packed_slices(order=mnt.VALUE_GROUPS, gaps=(0, 0, 0, 0)) -> dict[str, slice]:
    """Variable -> slice of a value array holding the mount's groups in ``order`` (each after
    ``gaps[i]`` unused values), then the power."""
    out, k = {}, 0
    for g, gap in zip(order, gaps):
        k += gap
        for f, n in g.fields:
            out[f] = slice(k, k + n)
            k += n
    out[mnt.POWER] = slice(k, k + 1)
    return out


S = _packed_slices()  # the coupling FMU's own order (its table: tests/test_kernels.py checks it)
N_MOUNT = S[mnt.POWER].stop


def _mount_inputs(rng, n=N_MOUNT, slices=S) -> np.ndarray:
    real = rng.normal(size=n)
    real[slices["quaternion"]] /= np.linalg.norm(real[slices["quaternion"]])
    return real


def _mount_eval(real, slices=S):
    ev = mnt.MountOutputs(MODEL.mount, [0.0, 0.0, 9.81], real, slices)
    ev.evaluate(True, True)
    return np.concatenate(
        [real[slices[f]] for g in mnt.VALUE_GROUPS[2:] for f, _ in g.fields] + [real[slices["mount_power"]]]
    )


def test_mount_paths_agree():
    """Every coupling FMU output (mount.MountOutputs): compiled == numpy to 1e-12."""
    rng = np.random.default_rng(5)
    for _ in range(5):
        real = _mount_inputs(rng)
        close(*both(lambda: _mount_eval(real.copy())))


def test_mount_outputs_follow_the_variables_wherever_they_lie(backend):
    """The groups placed in another order, with unused values between them: every output, read by
    its variable's name, equals the mount functions applied to the inputs read by name (so no
    output is written or read at a hand-kept offset), 1e-12 relative; the values outside the
    variables are left alone."""
    rng = np.random.default_rng(9)
    order = (mnt.VALUE_GROUPS[3], mnt.VALUE_GROUPS[0], mnt.VALUE_GROUPS[2], mnt.VALUE_GROUPS[1])
    sl = _packed_slices(order, gaps=(2, 3, 1, 5))
    real = _mount_inputs(rng, sl[mnt.POWER].stop + 4, sl)
    before = real.copy()
    mnt.MountOutputs(MODEL.mount, [0.0, 0.0, 9.81], real, sl).evaluate(True, True)
    m, v = MODEL.mount, {f: real[s] for f, s in sl.items()}
    expect = {
        "base_twist": mnt.base_twist(m, v["nu"]),
        "base_acceleration": mnt.base_acceleration(m, v["nu"], v["nu_dot"]),
        "gravity_base": mnt.ned_vector_in_base(m, v["quaternion"], np.array([0.0, 0.0, 9.81])),
        "water_velocity_base": mnt.ned_vector_in_base(m, v["quaternion"], v["current_ned"]),
        "tau_manipulator": mnt.wrench_to_body(m, v["wrench_base"]),
        "tau_manipulator_free": mnt.wrench_to_body(m, v["wrench_base_free"]),
        "tau_manipulator_free_rate": mnt.wrench_to_body(m, v["wrench_base_free_rate"]),
        "interface_inertia": mnt.inertia_to_body(m, v["locked_inertia"].reshape(6, 6)).ravel(),
        "mount_power": [mnt.power(v["wrench_base"], mnt.base_twist(m, v["nu"]))],
    }
    for f, e in expect.items():
        close(real[sl[f]], np.asarray(e))
    used = np.zeros(real.size, bool)
    for s_ in sl.values():
        used[s_] = True
    assert np.array_equal(real[~used], before[~used])
    for f in ("quaternion", "nu", "wrench_base", "locked_inertia"):  # inputs untouched
        assert np.array_equal(real[sl[f]], before[sl[f]])


def test_mount_groups_are_checked_against_the_records():
    """A variable moved within its group, resized or missing is refused, naming it; the coupling
    FMU's own table passes (its module checks it on import)."""
    from uvms_fmu.app.docgen import slave_class
    from uvms_fmu.fmi.interface import value_slices

    table = list(slave_class("coupling").VARIABLES)
    assert mnt.value_groups(value_slices(table))[:4] == tuple(
        slice(S[g.fields[0][0]].start, S[g.fields[0][0]].start + g.size) for g in mnt.VALUE_GROUPS
    )
    names = [v.name for v in table]
    swapped = list(table)
    i, j = names.index("nu"), names.index("nu_dot")
    swapped[i], swapped[j] = swapped[j], swapped[i]
    with pytest.raises(ValueError, match="variable 'nu'.*quaternion, nu, nu_dot, current_ned"):
        mnt.value_groups(value_slices(swapped))
    bad = dict(S)
    bad["nu_dot"] = slice(S["nu_dot"].start, S["nu_dot"].stop - 1)
    with pytest.raises(ValueError, match="nu_dot"):
        mnt.value_groups(bad)
    with pytest.raises(ValueError, match="mount_power"):
        mnt.value_groups({k: v for k, v in S.items() if k != "mount_power"})


def test_kernel_layouts_are_the_c_declarations():
    """kernels.c exports its records (X-macros of its structs and flag enums) as text equal to
    kernels.py's declarations, and the check that guards loading fails on any declaration whose
    fields are permuted or resized (so an offset can never silently disagree)."""
    if not _compiled_available():
        print(f"compiled kernels unavailable: {kernels.REASON}")
        pytest.skip(f"compiled kernels unavailable: {kernels.REASON}")
    import ctypes

    before = "c" if kernels.LIB is not None else "numpy"
    kernels.use("c")
    try:
        kernels.LIB.uvms_kernels_layouts.restype = ctypes.c_char_p
        c_text = kernels.LIB.uvms_kernels_layouts().decode()
    finally:
        kernels.use(before)
    assert c_text == kernels.layouts_text()
    kernels.check_layouts(c_text)
    for k, lay in enumerate(kernels.LAYOUTS):
        if isinstance(lay, kernels.Layout):
            f = lay.fields
            variants = [f[1:2] + f[:1] + f[2:], f[:-1] + ((f[-1][0], f[-1][1] + 1),)]
            mutated = [kernels.Layout(lay.name, *v) for v in variants if v != f]
        else:
            mutated = [kernels.Flags(lay.name, *(lay.names[1:2] + lay.names[:1] + lay.names[2:]))]
        for m in mutated:
            with pytest.raises(OSError, match=lay.name):
                kernels.check_layouts(c_text, kernels.LAYOUTS[:k] + (m,) + kernels.LAYOUTS[k + 1 :])


def test_layout_offsets():
    """Offsets, slices and byte offsets are the running sums of the declared sizes; pack puts each
    field at its slice and refuses a wrong size."""
    lay = kernels.VEHICLE_STATE
    assert [lay.offset(f) for f, _ in lay.fields] == [0, 3, 7] and lay.size == 13
    assert lay.byte_offset("nu") == 56 and lay.slice("quaternion") == slice(3, 7)
    x = veh.initial_state((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), np.arange(6.0))  # vehicle.py's state vector
    assert np.array_equal(x[lay.slice("position")], [1.0, 2.0, 3.0]) and np.array_equal(
        x[lay.slice("nu")], np.arange(6.0)
    )
    rec = kernels.MOUNT_MODEL.pack(X=np.eye(6), R_b0=np.eye(3), r=[1, 2, 3], g_n=[0, 0, 9.81])
    assert np.array_equal(rec[kernels.MOUNT_MODEL.slice("r")], [1, 2, 3]) and rec.size == 51
    with pytest.raises(ValueError, match="field r has 2 values"):
        kernels.MOUNT_MODEL.pack(X=np.eye(6), R_b0=np.eye(3), r=[1, 2], g_n=[0, 0, 9.81])


def test_rnea_is_the_lagrangian_form(backend):
    """Fixed base, no gravity: tau = M(q) qdd + C(q, qd) qd (eq. 5.4, 5.12-5.13), M and C from
    the link Jacobians and complex-step derivatives (independent of the recursion), 1e-9."""
    A = replace(MODEL.arm, drag_enabled=False)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qd, qdd = rng.uniform(A.lower, A.upper), rng.normal(size=6), rng.normal(size=6)
        tau, _ = arm.inverse_dynamics(A, q, qd, qdd)
        expect = arm.mass_matrix(A, q) @ qdd + arm.coriolis_matrix(A, q, qd) @ qd
        assert np.allclose(tau, expect, rtol=1e-9, atol=1e-9)


def test_mount_power_balance(backend):
    """The rigid mount transmits power unchanged: tau_manipulator . nu == wrench_base . V0 (the
    congruence X^T of eq. 4.41 with the twist map X of eq. 4.24), and the interface inertia is
    symmetric, 1e-12 relative."""
    rng = np.random.default_rng(2)
    real = _mount_inputs(rng)
    M0 = rng.normal(size=(6, 6))
    real[S["locked_inertia"]] = (M0 + M0.T).ravel()
    _mount_eval(real)
    nu, F0, V0, tau = (real[S[f]] for f in ("nu", "wrench_base", "base_twist", "tau_manipulator"))
    assert abs(tau @ nu - F0 @ V0) <= 1e-12 * max(1.0, abs(F0 @ V0))
    assert abs(real[S["mount_power"]][0] - F0 @ V0) <= 1e-12 * max(1.0, abs(F0 @ V0))
    Mb = real[S["interface_inertia"]].reshape(6, 6)
    assert np.allclose(Mb, Mb.T, rtol=0, atol=1e-12 * np.abs(Mb).max())


def test_fmus_carry_the_compiled_kernels(uvms_fmus):
    """Each built FMU's bundle holds the library beside kernels.c, and an FMU loaded in a fresh
    host with no compiler and an empty cache uses it (not the numpy fallback)."""
    from test_robustness import result, run_clean
    from uvms_fmu.app.system import fmu_paths

    if not _compiled_available():
        print(f"compiled kernels unavailable: {kernels.REASON}")
        pytest.skip(f"compiled kernels unavailable here: {kernels.REASON}")
    paths = fmu_paths(uvms_fmus)
    name = kernels.library_filename()
    for inst, p in paths.items():
        with zipfile.ZipFile(p) as z:
            assert any(n.endswith(f"/physics/{name}") for n in z.namelist()), inst
    r = run_clean(
        """
        p = sys.argv[1]
        i = Inst(p, "arm")
        assert i.init() == 0
        i.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        k = [m for n, m in sys.modules.items() if n.endswith(".physics.kernels")]
        out.update(n=len(k), lib=k[0].LIB is not None, reason=k[0].REASON)
        print(json.dumps(out))
    """,
        str(paths["arm"]),
        env_extra={"UVMS_KERNELS_CACHE": "/nonexistent/uvms_kernels", "CC": "false", "UVMS_KERNELS": "c"},
    )
    res = result(r)
    assert res["n"] == 1 and res["lib"], res
    assert res["reason"].startswith("prebuilt"), res


def test_numpy_forced_by_environment():
    """UVMS_KERNELS=numpy selects the fallback in a fresh process."""
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", "from uvms_fmu.physics import kernels; print(kernels.LIB is None)"],
        env={**__import__("os").environ, "UVMS_KERNELS": "numpy"},
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert json.loads(out.strip().lower()) is True


def test_fmu_built_without_a_compiler_runs_the_numpy_fallback(uvms_fmus, tmp_path, monkeypatch):
    """The arm FMU built where the kernels cannot be compiled (issue 13: the FMUs must work in a
    host with only numpy) carries no kernel library; in a host with no compiler and an empty
    cache it runs the numpy code, and its outputs after 20 steps of thesis 8.3.2's motion equal
    the compiled FMU's to 1e-12 relative (the tolerance of the path comparisons above)."""
    from test_robustness import result, run_clean

    from uvms_fmu.app.system import FMU_BUNDLE, REPO, ALL_FMUS
    from uvms_fmu.fmi import build

    monkeypatch.setattr(build, "compile_native", lambda *a, **k: None)  # as if no compiler were found
    src, _ = ALL_FMUS["arm"]
    bare = build.build_fmu(REPO / "fmus" / src, tmp_path, REPO / "uvms_fmu", FMU_BUNDLE)
    with zipfile.ZipFile(bare) as z:
        assert not any(n.endswith(kernels.library_filename()) for n in z.namelist())
    code = """
        import math
        i = Inst(sys.argv[1], "arm")
        i.fmu.setupExperiment(startTime=0.0)
        i.fmu.enterInitializationMode()
        i.fmu.setReal([i.vr["q_start.shoulder_pitch"], i.vr["q_start.elbow_pitch"], i.vr["duration"]], [-math.pi / 3, math.pi / 3, 10.0])
        i.fmu.setInteger([i.vr["profile"]], [1])
        i.fmu.exitInitializationMode()
        for k in range(20):
            i.fmu.doStep(currentCommunicationPoint=0.01 * k, communicationStepSize=0.01)
        names = [f"wrench_base.{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz")] + [f"tau.{j}" for j in ("shoulder_pitch", "elbow_pitch", "wrist_pitch")]
        k = [m for n, m in sys.modules.items() if n.endswith(".physics.kernels")]
        out.update(y=i.get(*names), lib=k[0].LIB is not None, n=len(k))
        print(json.dumps(out))
    """
    from uvms_fmu.app.system import fmu_paths

    # one fresh process per FMU: the two builds of the same sources share a bundle name
    env = {"UVMS_KERNELS_CACHE": str(tmp_path / "empty_cache"), "CC": "false", "PATH": "/usr/bin/nonexistent"}
    fallback, compiled = (result(run_clean(code, str(p), env_extra=env)) for p in (bare, fmu_paths(uvms_fmus)["arm"]))
    assert not fallback["lib"] and compiled["lib"], (fallback["lib"], compiled["lib"])
    y0, y1 = np.array(fallback["y"]), np.array(compiled["y"])
    assert np.abs(y1).max() > 100.0  # the arm's weight and moments, N and N m: not a trivial output
    assert np.abs(y0 - y1).max() <= 1e-12 * np.abs(y1).max(), np.abs(y0 - y1).max()


# ------------------------------------------------------------------------------------------
# the arm FMU's outputs in one compiled call (manipulator.ArmOutputs, kernels.c uvms_arm_glue)
def _glue_layout():
    """A value array laid out like the arm FMU's (the slots ArmOutputs addresses)."""
    sizes = dict(q_in=6, qd_in=6, qdd_in=6, base_twist=6, base_acceleration=6, gravity_base=3)
    sizes.update(water_velocity_base=3, wrench_ee=6, contact_surfaces=14, locked_inertia=36)
    sizes.update(ee_position=3, ee_euler_zyz=3, ee_z_axis=3)
    slots, k = {}, 3  # an offset, so that no slot starts at 0
    for name in arm.ArmOutputs.SLOTS:
        n = sizes.get(name, 6)
        slots[name] = slice(k, k + n)
        k += n
    return slots, np.zeros(k + 2)


def _glue_numpy(model, traj, from_inputs, breakpoints, v, t, hist):
    """The numpy code the compiled call replaces (the arm FMU adapter's _outputs without contact
    and payload): None where the compiled call declines (a kink of the trajectory), else the
    outputs by name; ``hist`` updated."""
    from uvms_fmu.physics.trajectory import snap_to_breakpoint

    t = snap_to_breakpoint(t, breakpoints)
    prev = hist.prev
    kink = arm.crossed_breakpoint(None if prev is None else prev[0], t, breakpoints)
    if kink and not from_inputs:
        return None
    q, qd, qdd = (v["q_in"].copy(), v["qd_in"].copy(), v["qdd_in"].copy()) if from_inputs else traj(t)
    V0, A0, g0, vw, Fe = (
        v[k] for k in ("base_twist", "base_acceleration", "gravity_base", "water_velocity_base", "wrench_ee")
    )
    kin, tau, F0, M0, F_free, _, ee = arm.arm_outputs(model, q, qd, qdd, V0, A0, g0, vw, Fe)
    rate = arm.wrench_rate_three_point(t, F_free, prev, hist.prev2)
    hist.prev2 = None if kink else prev
    hist.prev = (t, F_free)
    out = dict(q=q, qd=qd, qdd=qdd, tau=tau, wrench_base=F0, wrench_base_free=F_free, locked_inertia=M0.ravel())
    out.update(wrench_base_free_rate=rate, ee_position=kin.o[6], ee_euler_zyz=arm.zyz_euler(kin.R[6]))
    out.update(ee_velocity=ee, ee_z_axis=kin.R[6][:, 2], contact_wrench=np.zeros(6))
    return out


@pytest.mark.parametrize("profile", [*map(str, TRAJECTORY_PROFILE), "inputs"])  # every profile, then the inputs mode
def test_arm_outputs_in_one_call_agree_with_numpy(profile):
    """ArmOutputs (one compiled call) against the numpy code it replaces, over a run of 40 outputs
    on an uneven time grid (steps 10 ms and 7 ms, one repeated time) crossing the trajectory's
    start and end: every output and the wrench history to 1e-12 relative; it declines exactly at
    the kinks of the trajectory (where the numpy code takes the rate along the trajectory) and
    writes nothing then, and always while a contact surface is active."""
    from uvms_fmu.physics.trajectory import JointTrajectory

    if not _compiled_available():
        print(f"compiled kernels unavailable: {kernels.REASON}")
        pytest.skip(f"compiled kernels unavailable: {kernels.REASON}")
    before = "c" if kernels.LIB is not None else "numpy"
    kernels.use("c")
    try:
        A = MODEL.arm
        rng = np.random.default_rng(11)
        q0 = np.radians([10, -30, 40, 5, -90, 15])
        q1 = np.radians([-20, 10, 70, -15, -60, 40])
        traj = JointTrajectory(q0, q1, 0.05, 0.2, "hold" if profile == "inputs" else profile)
        bps = tuple(traj.breakpoints)
        from_inputs = profile == "inputs"
        slots, real = _glue_layout()
        glue = arm.ArmOutputs(real, slots, traj, bps, from_inputs, (7, 6))  # contact.SURFACE: 7 values, active last
        h_c, h_np = arm.WrenchHistory(), arm.WrenchHistory()
        times = np.cumsum([0.0] + [0.01, 0.007] * 19 + [0.0])
        declined = 0
        for k, t in enumerate(times):
            for name, s in slots.items():  # fresh inputs every time
                if name in arm.ArmOutputs.SLOTS[:9]:
                    real[s] = rng.normal(size=s.stop - s.start) * 0.3
            real[slots["gravity_base"]] = [0.4, -0.6, -9.78]
            real[slots["contact_surfaces"]] = 0.0
            v = {name: real[s].copy() for name, s in slots.items()}
            ref = _glue_numpy(A, traj, from_inputs, bps, v, float(t), h_np)
            snapshot = real.copy()
            done = glue.evaluate(A, float(t), h_c)
            if ref is None:
                declined += 1
                assert not done and np.array_equal(real, snapshot), f"t = {t}: no decline at a kink"
                # the caller then computes the outputs and the history itself, as the adapter does
                q, qd, qdd = traj(float(t))
                F_free = arm.arm_outputs(A, q, qd, qdd, *(v[n] for n in arm.ArmOutputs.SLOTS[3:8]))[4]
                h_np.prev2, h_np.prev = None, (float(t), F_free)
                h_c.prev2, h_c.prev = None, (float(t), F_free)
                continue
            assert done, f"t = {t}: declined without a kink"
            for name, x in ref.items():
                close(np.asarray(x, float), real[slots[name]])
            close(h_np.buf, h_c.buf)
        # declined at t = 0 (no history yet) and, with a motion, where it starts and ends (0.05 s, 0.25 s)
        assert declined == {"inputs": 0, "hold": 1}.get(profile, 3), declined
        real[slots["contact_surfaces"].start + 13] = 1.0  # surface 2 active
        snapshot = real.copy()
        assert not glue.evaluate(A, float(times[-1]) + 0.01, h_c) and np.array_equal(real, snapshot)
    finally:
        kernels.use(before)


# the vehicle FMU's step in one compiled call (vehicle.VehicleStep, kernels.c uvms_vehicle_glue)
@pytest.mark.parametrize(
    "interface, extrapolation",
    # extrapolation 2 (the arm's rate) exists with the interface-inertia coupling only (the FMU rejects it otherwise)
    [(False, 0), (False, 1), (False, 3), (True, 0), (True, 1), (True, 2), (True, 3)],
)
def test_vehicle_step_in_one_call_agrees_with_numpy(interface, extrapolation):
    """VehicleStep (one compiled call) against the numpy code it replaces (the vehicle FMU
    adapter's step: vehicle.manipulator_coupled_step on the numpy path, then the outputs with
    rotations.quat_to_euler), over 12 steps of 10 ms and 4 ms with fresh inputs each step, thrust
    on every other step and ocean current: the outputs and the memory (x, w_prev, M_prev, h_prev)
    to 1e-12 relative."""
    from uvms_fmu.physics.rotations import quat_to_euler

    if not _compiled_available():
        print(f"compiled kernels unavailable: {kernels.REASON}")
        pytest.skip(f"compiled kernels unavailable: {kernels.REASON}")
    V = MODEL.vehicle
    sizes = dict(interface_inertia=36, current_ned=3, position_ned=3, quaternion=4, euler=3)
    slots, k = {}, 5
    for name in veh.VehicleStep.SLOTS:
        n = sizes.get(name, 6)
        slots[name] = slice(k, k + n)
        k += n
    real = np.zeros(k + 1)
    x0 = np.array([1.0, -2.0, 30.0, 0.99, 0.05, -0.08, 0.1, 0.3, -0.1, 0.05, 0.02, -0.03, 0.04])
    x0[3:7] /= np.linalg.norm(x0[3:7])
    st_c, st_np = veh.VehicleState(x0), veh.VehicleState(x0)
    rng = np.random.default_rng(5)
    before = "c" if kernels.LIB is not None else "numpy"
    try:
        for j, h in enumerate([0.01, 0.004] * 6):
            real[slots["tau_manipulator"]] = rng.normal(size=6) * 200
            real[slots["tau_manipulator_free"]] = rng.normal(size=6) * 200
            real[slots["tau_control"]] = rng.normal(size=6) * 50
            real[slots["tau_manipulator_free_rate"]] = rng.normal(size=6) * 1000
            Mb = rng.normal(size=(6, 6)) * 2
            real[slots["interface_inertia"]] = (Mb @ Mb.T + 5 * np.eye(6)).ravel()
            real[slots["current_ned"]] = [0.2, -0.1, 0.05]
            thrust = veh.thrust(V, rng.normal(size=7) * 300) if j % 2 else None
            v = {n: real[s].copy() for n, s in slots.items()}
            kernels.use("numpy")  # the reference: the numpy code of the adapter's step
            w = v["tau_manipulator_free"] if interface else v["tau_manipulator"]
            tau = w + v["tau_control"]
            tau = tau + thrust if thrust is not None else tau
            hp = st_np.h_prev
            x, _, nd, st_np.w_prev, st_np.M_prev = veh.manipulator_coupled_step(
                V, st_np.x, h, 2, tau, w, v["current_ned"], interface=interface, extrapolation=extrapolation,
                w_prev=st_np.w_prev, M_b=v["interface_inertia"].reshape(6, 6) if interface else None,
                M_prev=st_np.M_prev, w_rate=v["tau_manipulator_free_rate"] if extrapolation == 2 else None,
                h_prev=None if hp is None else float(hp[0]),
            )  # fmt: skip
            st_np.x, st_np.h_prev = x, np.array([h])
            ref = dict(position_ned=x[:3], quaternion=x[3:7], euler=quat_to_euler(x[3:7]), nu=x[7:13], nu_dot=nd)
            kernels.use("c")
            fast = veh.VehicleStep(V, real, slots, st_c, 2, interface, extrapolation)
            assert fast.step(V, h, thrust)
            for name, x_ref in ref.items():
                close(x_ref, real[slots[name]])
            for name in ("x", "w_prev", "M_prev", "h_prev"):
                a, b = getattr(st_np, name), getattr(st_c, name)
                assert (a is None) == (b is None), name
                if a is not None:
                    close(np.ravel(a), np.ravel(b))
    finally:
        kernels.use(before)
