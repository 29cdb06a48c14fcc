"""FMUs that survive any host: isolation, FMI 2.0 status semantics, call order, non-finite
values, initial values, serialised states, clean exits (issue 8).

Every FMI case runs in a fresh Python subprocess that has NOT imported ``uvms_fmu`` (a
pythonfmu FMU imports its code through the host's ``sys.modules``, so this test process would
hide the faults), so that a crash is a failed test, not the end of the suite. The scripts talk
to the FMUs through FMPy's FMI calls only. Expected statuses come from the FMI 2.0 standard
(section 2.1.3 status codes: 3 = fmi2Error, 4 = fmi2Fatal; section 4.2.4 state machine), the
expected values from the parameter files and the models' equations.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from uvms_fmu.app.system import FMU_BUNDLE, FMUS, fmu_paths

REPO = Path(__file__).resolve().parents[1]
IDS = {inst: mid for inst, (_, mid) in FMUS.items()}

#: prepended to every subprocess script: raw FMI calls through FMPy with a capturing logger
HARNESS = r'''
import atexit, json, math, shutil, sys, ctypes
assert "uvms_fmu" not in sys.modules
from fmpy import read_model_description, extract, calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
from fmpy.logging import addLoggerProxy

MSGS = []   # every message of every instance (FMPy's logger proxy is one per process)

class Inst:
    def __init__(self, path, name="inst", logging_on=False):
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.msgs = []
        self.dir = extract(path)
        atexit.register(shutil.rmtree, self.dir, True)   # FMPy's extract() leaves it behind
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        def logger(env, inst, status, cat, msg):
            self.msgs.append((status, msg.decode())); MSGS.append((status, msg.decode()))
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.cb))
        self.fmu.instantiate(callbacks=self.cb, loggingOn=logging_on)
    def st(self, name, *args, **kw):
        """FMI status of one call (0 OK, 3 Error, ...), and its result."""
        try:
            return 0, getattr(self.fmu, name)(*args, **kw)
        except FMICallException as e:
            return e.status, None
    def last(self):
        return MSGS[-1][1] if MSGS else ""
    def init(self, **reals):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for n, x in reals.items():
            self.fmu.setReal([self.vr[n]], [x])
        return self.st("exitInitializationMode")[0]
    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

out = {}
'''


def run_clean(
    code: str, *args: str, timeout: float = 120, cwd: Path | None = None, env_extra: dict | None = None
) -> subprocess.CompletedProcess:
    """Run ``HARNESS + code`` in a fresh interpreter whose sys.path does not reach the
    repository's uvms_fmu (FMPy and numpy come from the environment)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(env_extra or {})
    prelude = (
        f"import sys\nsys.path[:] = [p for p in sys.path if p not in ('', '.') and "
        f"(not p.startswith({str(REPO)!r}) or 'site-packages' in p)]\n"
        "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]\n"
    )
    return subprocess.run(
        [sys.executable, "-c", prelude + HARNESS + textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd or REPO / "tests",
        env=env,
    )


def result(r: subprocess.CompletedProcess) -> dict:
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def fmus(uvms_fmus) -> dict[str, str]:
    return {inst: str(p) for inst, p in fmu_paths(uvms_fmus).items()}


# ------------------------------------------------------------------------------------------
class TestIsolation:
    """Any number of loads of any mix of FMUs, of the same or different builds, in one
    process (issue 8 item 1)."""

    def test_simulate_fmu_every_ordered_pair_and_repeats(self, fmus):
        """9 ordered pairs of fmpy.simulate_fmu, then each FMU five more times: 24 loads, each
        unpacked into a fresh folder that FMPy deletes afterwards. Before the fix: a segfault
        or 'Failed to instantiate model' in 9 of 9 pairs."""
        r = run_clean(
            """
            from fmpy import simulate_fmu
            paths = json.loads(sys.argv[1])
            order = [(a, b) for a in paths for b in paths]
            n = 0
            for a, b in order:
                for p in (a, b):
                    res = simulate_fmu(paths[p], stop_time=0.05, step_size=0.01)
                    assert len(res) == 6 and all(math.isfinite(x) for x in res[-1]), p
                    n += 1
            for p in paths:
                for _ in range(5):
                    simulate_fmu(paths[p], stop_time=0.02, step_size=0.01); n += 1
            mods = sorted({m.split('.')[0] for m in sys.modules if m.startswith('_uvms_')
                           and not m.endswith('_entry')})
            out.update(loads=n, bundles=mods, uvms_fmu='uvms_fmu' in sys.modules)
            print(json.dumps(out))
        """,
            json.dumps(fmus),
        )
        res = result(r)
        assert res["loads"] == 9 * 2 + 15
        # one bundle per FMU build, none named uvms_fmu
        assert len(res["bundles"]) == 3 and not res["uvms_fmu"]
        assert sorted(b.split("_")[2] for b in res["bundles"]) == sorted(IDS.values())

    def test_installed_uvms_fmu_does_not_leak_into_the_fmu(self, fmus):
        """With the repository's uvms_fmu imported first (and a fake module shadowing a bundled
        name), the FMU still runs its own bundle."""
        r = subprocess.run(
            [
                sys.executable,
                "-c",
                textwrap.dedent(f"""
            import json, sys, types
            import uvms_fmu, uvms_fmu.physics.vehicle
            sys.modules['uvms_fmu.physics.vehicle'].VehicleModel = None    # a broken host copy
            from fmpy import simulate_fmu
            res = simulate_fmu({fmus["vehicle"]!r}, stop_time=0.1, step_size=0.01)
            files = [m.__file__ for n, m in sys.modules.items() if n.startswith('_uvms_Minerva2')
                     and getattr(m, '__file__', None)]
            print(json.dumps(dict(depth=float(res['position_ned.down'][-1]), files=files)))
        """),
            ],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=REPO,
        )
        res = result(r)
        clean = result(
            run_clean(
                """
            from fmpy import simulate_fmu
            res = simulate_fmu(sys.argv[1], stop_time=0.1, step_size=0.01)
            print(json.dumps(dict(depth=float(res['position_ned.down'][-1]))))
        """,
                fmus["vehicle"],
            )
        )
        # the same as in a process that never imported uvms_fmu, bit for bit
        assert res["depth"] == clean["depth"] and res["depth"] != 0.0
        assert res["files"] and all(
            "uvms_fmu/" not in f.replace("\\", "/").split("resources")[0] or "resources" in f for f in res["files"]
        )

    def test_two_builds_of_one_fmu_keep_their_own_code(self, uvms_fmus, tmp_path):
        """Two different builds of Minerva2Hydrodynamics (the second with a changed
        description string in its adapter) load side by side: each has its own bundle."""
        from uvms_fmu.fmi.build import build_fmu

        src = REPO / "fmus" / "minerva2" / "Minerva2Hydrodynamics.py"
        alt = tmp_path / "alt" / src.name
        alt.parent.mkdir()
        alt.write_text(src.read_text().replace('author = "uvms-fmu"', 'author = "uvms-fmu alt"'))
        other = build_fmu(alt, tmp_path / "out", REPO / "uvms_fmu", FMU_BUNDLE)
        r = run_clean(
            """
            a = Inst(sys.argv[1], "a"); b = Inst(sys.argv[2], "b")
            assert a.init() == 0 and b.init() == 0
            for k in range(5):
                a.fmu.doStep(k * 0.01, 0.01); b.fmu.doStep(k * 0.01, 0.01)
            out['a'], out['b'] = a.get('position_ned.down'), b.get('position_ned.down')
            out['bundles'] = sorted({m.split('.')[0] for m in sys.modules if m.startswith('_uvms_')
                                     and not m.endswith('_entry')})
            a.fmu.terminate(); b.fmu.terminate(); a.fmu.freeInstance(); b.fmu.freeInstance()
            print(json.dumps(out))
        """,
            str(fmu_paths(uvms_fmus)["vehicle"]),
            str(other),
        )
        res = result(r)
        assert len(res["bundles"]) == 2  # two builds, two bundles
        assert res["a"] == res["b"]  # same physics, bit for bit

    def test_bundle_is_the_allow_list(self, fmus):
        """Each FMU's resources hold the entry module, exactly the FMU_BUNDLE files of
        uvms_fmu (under the bundle's name), the adapter and the vendored pythonfmu runtime."""
        import fnmatch

        for inst, path in fmus.items():
            names = [n for n in zipfile.ZipFile(path).namelist() if n.startswith("resources/")]
            pkg = {n.split("/")[1] for n in names if n.startswith("resources/_uvms_") and n.count("/") > 1}
            assert len(pkg) == 1, (inst, pkg)
            pkg = pkg.pop()
            inner = [n[len(f"resources/{pkg}/") :] for n in names if n.startswith(f"resources/{pkg}/")]
            for f in inner:
                if f.startswith("_vendor/") or f.startswith("_adapter_"):
                    continue
                assert any(fnmatch.fnmatch(f, p) for p in FMU_BUNDLE), (inst, f)
            for host_only in (
                "master.py",
                "ssp.py",
                "cli.py",
                "engines.py",
                "study.py",
                "report.py",
                "scenario.py",
                "fmi/build.py",
            ):
                assert host_only not in inner, (inst, host_only)
            rest = [n for n in names if not n.startswith(f"resources/{pkg}/")]
            assert sorted(rest) == sorted([f"resources/{pkg}_entry.py", "resources/slavemodule.txt"]), rest


# ------------------------------------------------------------------------------------------
class TestParameters:
    """Rejected parameters: fmi2Error naming variable, value and unit; the instance can still
    be terminated, reset and freed (issue 8 items 2 and 3)."""

    @pytest.mark.parametrize(
        "inst, name, value, text",
        [
            ("vehicle", "volume", 0.0, "parameter 'volume' = 0.0 m3: must be > 0"),
            ("vehicle", "mass", -1.0, "parameter 'mass' = -1.0 kg outside its range"),
            ("vehicle", "euler_0.roll", float("nan"), "parameter 'euler_0.roll' = nan rad is not finite"),
            ("vehicle", "nu_0.u", 1e300, "parameter 'nu_0.u' = 1e+300 m/s"),
            ("vehicle", "position_ned_0.down", float("inf"), "parameter 'position_ned_0.down' = inf m is not finite"),
            ("arm", "qd_0.base_yaw", float("nan"), "parameter 'qd_0.base_yaw' = nan rad/s is not finite"),
            ("arm", "mass_water", 1000.0, "mass_water"),
            ("arm", "q_start.shoulder_pitch", 1.5, "q_start"),
            ("coupling", "g", -9.81, "parameter 'g' = -9.81 m/s2 outside its range"),
        ],
    )
    def test_rejected_parameter_is_an_error_and_the_instance_survives(self, fmus, inst, name, value, text):
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            name, value = sys.argv[2], float(sys.argv[3])
            i.fmu.setupExperiment(startTime=0.0)
            i.fmu.enterInitializationMode()
            s_set, _ = i.st('setReal', [i.vr[name]], [value])
            s_exit, _ = i.st('exitInitializationMode')
            out.update(set=s_set, exit=s_exit, msgs=[m for _, m in i.msgs])
            out['terminate'] = i.st('terminate')[0]
            out['reset'] = i.st('reset')[0]
            # after fmi2Reset the instance initialises again with its defaults
            out['again'] = i.init()
            out['step'] = i.st('doStep', 0.0, 0.01)[0]
            i.fmu.terminate(); i.fmu.freeInstance()
            print(json.dumps(out))
        """,
            fmus[inst],
            name,
            repr(value),
        )
        res = result(r)
        # rejected either by fmi2SetReal (bounds, finiteness: the value is not applied and the
        # initialisation then succeeds with the previous value) or at
        # fmi2ExitInitializationMode (the physics' checks): fmi2Error (3), never fmi2Fatal (4)
        assert (res["set"], res["exit"]) in ((3, 0), (0, 3)), res
        assert any(text in m for m in res["msgs"]), res["msgs"]
        assert res["terminate"] == 0 and res["reset"] == 0
        assert res["again"] == 0 and res["step"] == 0

    def test_declared_bounds_match_the_checks(self, fmus):
        """Every Real parameter and input has min/max in the modelDescription where the FMU
        checks a range (inputs: fmu_limits.toml), and a value just outside is rejected."""
        r = run_clean(
            """
            res = {}
            for inst, path in json.loads(sys.argv[1]).items():
                i = Inst(path)
                md = i.md
                bad = []
                for v in md.modelVariables:
                    if v.type != 'Real' or v.causality not in ('input',):
                        continue
                    if v.min is None or v.max is None:
                        bad.append(v.name); continue
                    i.fmu.setupExperiment(startTime=0.0) if not res.get(inst) else None
                    s, _ = i.st('setReal', [v.valueReference], [float(v.max) * 1.5])
                    if s != 3:
                        bad.append(v.name + ' accepted')
                    res[inst] = True
                out[inst] = bad
            print(json.dumps(out))
        """,
            json.dumps(fmus),
        )
        res = result(r)
        assert res == {inst: [] for inst in fmus}, res


# ------------------------------------------------------------------------------------------
class TestCallOrder:
    """The FMI 2.0 state machine (section 4.2.4) and the step checks (issue 8 item 2)."""

    def test_calls_on_freed_or_unknown_instances_are_errors_without_touching_memory(self, fmus):
        """The guard's registry of live instances (issue 20 item 5): a call on an instance
        already freed, on a pointer no fmi2Instantiate returned (a buffer of 0xFF bytes, an
        address in unmapped memory), and a second fmi2FreeInstance, are fmi2Error (3) or a
        no-op, without reading behind the pointer: the process survives (exit 0) and a new
        instance runs normally. Expected statuses from FMI 2.0 (fmi2Error for an invalid
        call); without the registry the first of these reads freed memory."""
        r = run_clean(
            """
            a = Inst(sys.argv[1], "a")
            dll, stale = a.fmu.dll, a.fmu.component
            live = dll.uvms_fmi_live_instances
            out['live_before'] = live()
            a.init()
            dll.fmi2FreeInstance(stale)
            out['live_after_free'] = live()
            vr = (ctypes.c_uint * 1)(a.vr['nu.u'])
            val = (ctypes.c_double * 1)()
            out['step_freed'] = dll.fmi2DoStep(stale, 0.0, 0.01, 1)
            out['get_freed'] = dll.fmi2GetReal(stale, vr, 1, val)
            out['set_freed'] = dll.fmi2SetReal(stale, vr, 1, val)
            out['terminate_freed'] = dll.fmi2Terminate(stale)
            dll.fmi2FreeInstance(stale)   # a second free: nothing to touch
            junk = ctypes.create_string_buffer(bytes([255]) * 4096)
            out['step_junk'] = dll.fmi2DoStep(ctypes.cast(junk, ctypes.c_void_p), 0.0, 0.01, 1)
            out['get_unmapped'] = dll.fmi2GetReal(ctypes.c_void_p(0x10), vr, 1, val)
            dll.fmi2FreeInstance(ctypes.c_void_p(0x10))
            b = Inst(sys.argv[1], "b")
            out['new_init'] = b.init()
            out['new_step'] = b.st('doStep', 0.0, 0.01)[0]
            out['live_with_b'] = b.fmu.dll.uvms_fmi_live_instances()  # b's own extracted copy
            print(json.dumps(out))
        """,
            fmus["vehicle"],
        )
        res = result(r)
        assert res["live_before"] == 1 and res["live_after_free"] == 0 and res["live_with_b"] == 1, res
        for k in ("step_freed", "get_freed", "set_freed", "terminate_freed", "step_junk", "get_unmapped"):
            assert res[k] == 3, (k, res[k])
        assert res["new_init"] == 0 and res["new_step"] == 0, res

    def test_calls_in_the_wrong_state_and_bad_steps(self, fmus):
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            vr = i.vr
            out['step_before_init'] = (i.st('doStep', 0.0, 0.01)[0], i.last())
            i.fmu.setupExperiment(startTime=0.0)
            i.fmu.enterInitializationMode()
            out['enter_twice'] = (i.st('enterInitializationMode')[0], i.last())
            i.fmu.exitInitializationMode()
            out['set_fixed_after_init'] = (i.st('setReal', [vr['mass']], [9000.0])[0], i.last())
            out['mass_read_back'] = i.get('mass')[0]
            out['set_output'] = (i.st('setReal', [vr['nu.u']], [1.0])[0], i.last())
            out['negative_step'] = (i.st('doStep', 0.0, -0.01)[0], i.last())
            out['nan_step'] = (i.st('doStep', 0.0, float('nan'))[0], i.last())
            out['zero_step'] = (i.st('doStep', 0.0, 0.0)[0], i.last())
            out['jump'] = (i.st('doStep', 5.0, 0.01)[0], i.last())
            out['unknown_vr_get'] = (i.st('getReal', [10**6])[0], i.last())
            out['unknown_vr_set'] = (i.st('setReal', [10**6], [1.0])[0], i.last())
            out['integer_vr_as_real'] = (i.st('getReal', [vr['coupling']])[0], i.last())
            # after all of that the instance steps normally from t = 0
            out['good_step'] = i.st('doStep', 0.0, 0.01)[0]
            out['next_step'] = i.st('doStep', 0.01, 0.01)[0]
            out['terminate'] = i.st('terminate')[0]
            out['step_after_terminate'] = (i.st('doStep', 0.02, 0.01)[0], i.last())
            i.fmu.freeInstance()
            print(json.dumps(out))
        """,
            fmus["vehicle"],
        )
        res = result(r)

        def err(key, *words):
            status, msg = res[key]
            assert status == 3, (key, res[key])
            for w in words:
                assert w in msg, (key, msg)

        err("step_before_init", "fmi2DoStep", "state Instantiated")
        err("enter_twice", "fmi2EnterInitializationMode", "InitializationMode")
        err("set_fixed_after_init", "parameter 'mass' is fixed")
        assert res["mass_read_back"] != 9000.0
        err("set_output", "'nu.u' is an output")
        err("negative_step", "communicationStepSize = -0.01")
        err("nan_step", "communicationStepSize = nan")
        err("zero_step", "must be positive")
        err("jump", "currentCommunicationPoint = 5", "does not match")
        err("unknown_vr_get", "unknown value reference 1000000")
        err("unknown_vr_set", "unknown value reference 1000000")
        err("integer_vr_as_real", "('coupling') is not a Real variable")
        assert res["good_step"] == 0 and res["next_step"] == 0 and res["terminate"] == 0
        err("step_after_terminate", "state Terminated")

    def test_fatal_never_crashes_the_host(self, fmus, tmp_path):
        """An internal failure of the Python side that escapes the checks (simulated by
        breaking the model object) is reported as fmi2Error; the instance can then be
        terminated and freed, and the process exits normally."""
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            assert i.init() == 0
            # find the Python instance through the bundle and break it
            import gc
            slaves = [o for o in gc.get_objects() if type(o).__name__ == 'Minerva2Hydrodynamics']
            slaves[0].model = None
            out['step'] = (i.st('doStep', 0.0, 0.01)[0], i.last())
            out['terminate'] = i.st('terminate')[0]
            i.fmu.freeInstance()
            print(json.dumps(out))
        """,
            fmus["vehicle"],
        )
        res = result(r)
        assert res["step"][0] == 3 and "internal error" in res["step"][1], res
        assert res["terminate"] == 0


# ------------------------------------------------------------------------------------------
class TestNonFinite:
    """Inputs too large for the physics are rejected; non-finite results are caught at their
    source (issue 8 item 3)."""

    @pytest.mark.parametrize(
        "inst, name",
        [
            ("vehicle", "tau_control.X"),
            ("vehicle", "tau_manipulator.M"),
            ("vehicle", "current_ned.north"),
            ("arm", "base_twist.wx"),
            ("arm", "water_velocity_base.x"),
            ("coupling", "quaternion.eta"),
            ("coupling", "wrench_base.fz"),
        ],
    )
    @pytest.mark.parametrize("value", [1e300, float("nan"), float("-inf")])
    def test_huge_or_nonfinite_input_is_rejected_naming_it(self, fmus, inst, name, value):
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            assert i.init() == 0
            s, _ = i.st('setReal', [i.vr[sys.argv[2]]], [float(sys.argv[3])])
            out['set'] = (s, i.last())
            out['step'] = i.st('doStep', 0.0, 0.01)[0]
            names = [v.name for v in i.md.modelVariables if v.causality == 'output']
            vals = i.get(*names)
            out['finite'] = all(math.isfinite(x) for x in vals)
            i.fmu.terminate(); i.fmu.freeInstance()
            print(json.dumps(out))
        """,
            fmus[inst],
            name,
            repr(value),
        )
        res = result(r)
        status, msg = res["set"]
        assert status == 3 and f"'{name}'" in msg and "value not applied" in msg, res
        assert res["step"] == 0 and res["finite"]  # the rejected value was not applied

    def test_unstable_step_is_caught_naming_the_output(self, fmus):
        """A finite but far too long step (100 s from 90 m/s surge; RK4 of the quadratic
        damping overflows) ends in fmi2Error naming the first non-finite output, not in NaN
        outputs with fmi2OK."""
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            assert i.init(**{'nu_0.u': 90.0, 'quadratic_damping.u': 1e5}) == 0
            st = 0; t = 0.0
            for k in range(50):
                st, _ = i.st('doStep', t, 100.0)
                if st: break
                t += 100.0
            out['status'], out['msg'] = st, i.last()
            print(json.dumps(out))
        """,
            fmus["vehicle"],
        )
        res = result(r)
        assert res["status"] == 3 and "is not finite" in res["msg"], res
        assert "step from t =" in res["msg"] and "output '" in res["msg"]


# ------------------------------------------------------------------------------------------
class TestInitialValues:
    """Outputs per FMI 2.0 section 2.2.8 (issue 8 item 4)."""

    def test_outputs_with_a_start_keep_it_and_calculated_ones_are_initial_unknowns(self, fmus):
        for inst, path in fmus.items():
            root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
            svs = root.find("ModelVariables").findall("ScalarVariable")
            init_unknowns = {int(u.get("index")) for u in root.find("ModelStructure/InitialUnknowns")}
            for k, sv in enumerate(svs, start=1):
                if sv.get("causality") != "output":
                    continue
                typ = sv[0]
                if sv.get("initial") == "calculated":
                    assert k in init_unknowns and typ.get("start") is None, (inst, sv.get("name"))
                else:
                    assert k not in init_unknowns, (inst, sv.get("name"))

    def test_values_after_initialisation_match_declared_starts_and_dependencies(self, fmus):
        """For every output: a declared start equals its value after
        fmi2ExitInitializationMode; a calculated output changes, when one Real parameter or
        input is perturbed before initialisation, only if InitialUnknowns lists it (the
        declared dependencies are a superset of the measured ones)."""
        r = run_clean(
            """
            res = {}
            for inst, path in json.loads(sys.argv[1]).items():
                i0 = Inst(path)
                assert i0.init() == 0
                outs = [v for v in i0.md.modelVariables if v.causality == 'output']
                base = i0.get(*[v.name for v in outs])
                starts_bad = [v.name for v, x in zip(outs, base)
                              if v.initial != 'calculated' and float(v.start) != x]
                i0.fmu.terminate(); i0.fmu.freeInstance()
                deps = {u.variable.name: {d.name for d in u.dependencies} if u.dependencies is not None
                        else None for u in i0.md.initialUnknowns}
                knowns = [v for v in i0.md.modelVariables if v.type == 'Real'
                          and v.causality in ('parameter', 'input')]
                undeclared = []
                for kv in knowns:
                    x0 = float(kv.start) if kv.start is not None else 0.0
                    x = x0 * (1 + 1e-3) + 1e-3
                    if kv.max is not None and x > float(kv.max): x = x0 - 1e-3 * (abs(x0) + 1)
                    i = Inst(path)
                    if i.init(**{kv.name: x}) != 0:
                        i.fmu.freeInstance(); continue     # outside what the physics accepts
                    vals = i.get(*[v.name for v in outs])
                    for v, a, b in zip(outs, base, vals):
                        if a != b and deps.get(v.name) is not None and kv.name not in deps[v.name]:
                            undeclared.append(f"{v.name} <- {kv.name}")
                        if a != b and v.name not in deps:
                            undeclared.append(f"{v.name} (exact) <- {kv.name}")
                    i.fmu.terminate(); i.fmu.freeInstance()
                res[inst] = dict(starts_bad=starts_bad, undeclared=undeclared[:10], n=len(knowns))
            print(json.dumps(res))
        """,
            json.dumps(fmus),
            timeout=600,
        )
        res = result(r)
        for inst, r_ in res.items():
            assert r_["starts_bad"] == [], (inst, r_)
            assert r_["undeclared"] == [], (inst, r_)
            assert r_["n"] > 10


# ------------------------------------------------------------------------------------------
class TestSerialisedState:
    """A versioned numbers-only state; bytes the FMU did not write give fmi2Error (issue 8
    item 5)."""

    def test_round_trip_and_rejections(self, fmus):
        r = run_clean(
            """
            import pickle, os
            i = Inst(sys.argv[1]); j = Inst(sys.argv[2], "other")
            assert i.init() == 0 and j.init() == 0
            for k in range(3): i.fmu.doStep(k * 0.01, 0.01)
            blob = i.fmu.serializeFMUstate(i.fmu.getFMUstate())
            ref = i.get('position_ned.down', 'nu.w')
            for k in range(3, 8): i.fmu.doStep(k * 0.01, 0.01)
            after = i.get('position_ned.down', 'nu.w')
            s = i.fmu.deSerializeFMUstate(blob)
            i.fmu.setFMUstate(s); i.fmu.freeFMUstate(s)
            out['restored'] = i.get('position_ned.down', 'nu.w') == ref and after != ref
            out['step_after_restore'] = i.st('doStep', 0.03, 0.01)[0]
            out['magic'] = bytes(blob[:8]).decode()
            out['pickle_in_blob'] = b'\\x80\\x04' in bytes(blob) or b'\\x80\\x05' in bytes(blob)
            def rej(data):
                s, _ = i.st('deSerializeFMUstate', data)
                return s, i.last()
            out['random'] = rej(os.urandom(200))
            out['pickle'] = rej(pickle.dumps({'x': 1}))
            flipped = bytearray(blob); flipped[120] ^= 0xFF
            out['flipped'] = rej(bytes(flipped))
            out['truncated'] = rej(bytes(blob[:-9]))
            other = j.fmu.serializeFMUstate(j.fmu.getFMUstate())
            out['other_fmu'] = rej(other)
            i.fmu.terminate(); i.fmu.freeInstance(); j.fmu.terminate(); j.fmu.freeInstance()
            print(json.dumps(out))
        """,
            fmus["vehicle"],
            fmus["arm"],
        )
        res = result(r)
        assert res["restored"] and res["step_after_restore"] == 0
        assert res["magic"] == "UVMSFST1" and not res["pickle_in_blob"]
        for key, word in (
            ("random", "did not write"),
            ("pickle", "did not write"),
            ("flipped", "checksum"),
            ("truncated", "length"),
            ("other_fmu", "GUID"),
        ):
            assert res[key][0] == 3 and word in res[key][1], (key, res[key])


# ------------------------------------------------------------------------------------------
class TestEngines:
    """Third-party hosts loading the FMUs more than once in one clean process."""

    def test_two_libcosim_executions_in_one_process(self, uvms_fmus):
        pytest.importorskip("libcosimpy", reason="libcosimpy is a test dependency (pyproject [test])")
        ssp = uvms_fmus / "uvms.ssp"
        r = run_clean(
            """
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimObserver import CosimObserver
            log_output_level(CosimLogLevel.ERROR)
            res = []
            for k in range(2):
                ex = CosimExecution.from_ssp_file(sys.argv[1], step_size=int(1e7))
                obs = CosimObserver.create_last_value()
                ex.add_observer(obs)
                ok = ex.step(20)
                idx = {s.name.decode(): s.index for s in ex.slave_infos()}
                vrs = {v.name.decode(): v.reference for v in ex.slave_variables(idx['vehicle'])}
                val = obs.last_real_values(idx['vehicle'], [vrs['position_ned.down']])[0]
                res.append((ok, val))
                del ex, obs
            out['runs'] = res
            print(json.dumps(out))
        """,
            str(ssp),
            timeout=300,
        )
        res = result(r)
        (ok1, z1), (ok2, z2) = res["runs"]
        assert ok1 and ok2 and z1 == z2 and z1 != 0.0  # same run twice, bit for bit

    def test_two_ecos_simulations_in_one_process(self, uvms_fmus):
        from uvms_fmu.cosim.engines import _preload_tbb, find_tbb_dir

        _preload_tbb()  # import ecospy needs libtbb.so.12 loaded first (order-independent: not left to earlier tests)
        pytest.importorskip("ecospy", reason="ecospy is a test dependency (pyproject [test])")

        ssp = uvms_fmus / "uvms.ssp"
        r = run_clean(
            """
            import ctypes, os
            ctypes.CDLL(os.path.join(sys.argv[2], 'libtbb.so.12'), mode=ctypes.RTLD_GLOBAL)
            from ecospy import EcosLib, EcosSimulation
            EcosLib.set_log_level('err')
            res = []
            for k in range(2):
                sim = EcosSimulation(step_size=0.01, ssp_path=sys.argv[1])
                assert sim.init(0, 'default'), EcosLib.get_last_error()
                sim.step(20)
                res.append(sim.get_real('vehicle::position_ned.down'))
                sim.terminate(); sim.free()
            out['runs'] = res
            print(json.dumps(out))
        """,
            str(ssp),
            str(find_tbb_dir()),
            timeout=300,
        )
        res = result(r)
        z1, z2 = res["runs"]
        # ecos can return zeros without raising on failure: a real result is non-zero
        assert z1 == z2 and z1 > 0.0


# ------------------------------------------------------------------------------------------
class TestCleanExit:
    """No heap corruption at exit (issue 8 item 6)."""

    def test_many_loads_in_one_process_exit_zero(self, fmus):
        """60 instantiate/free cycles of each FMU in one process, then a normal exit. Before the
        fix pythonfmu's loader freed the entry module's dict after a few dozen loads (segfault or
        'corrupted double-linked list' at exit)."""
        r = run_clean(
            """
            from fmpy import simulate_fmu
            for p in json.loads(sys.argv[1]).values():
                for k in range(60):
                    simulate_fmu(p, stop_time=0.01, step_size=0.01)
            print(json.dumps({'ok': True}))
        """,
            json.dumps(fmus),
            timeout=600,
        )
        assert result(r)["ok"] and "corrupted" not in r.stderr

    def test_consecutive_and_parallel_cli_runs_exit_zero(self, tmp_path, uvms_fmus):
        """Ten `uvms run` processes of a 1 s scenario, two at a time, all exit 0 (the full
        figure, 100 runs of the quick start, is in the README's bad-input section)."""
        scn = tmp_path / "short.toml"
        src = (REPO / "scenarios" / "8.3.2_downwards_moving.toml").read_text()
        lines = []
        for line in src.splitlines():
            if line.strip().startswith("stop_time"):
                line = "stop_time = 1.0"
            if line.strip().startswith("system"):
                line = f'system = "{uvms_fmus / "SystemStructure.ssd"}"'
            lines.append(line)
        scn.write_text("\n".join(lines) + "\n")
        env = dict(os.environ)
        first = subprocess.run(
            [
                sys.executable,
                "-m",
                "uvms_fmu.app.cli",
                "run",
                str(scn),
                "--out",
                str(tmp_path / "first"),
                "--no-plot",
                "--quiet",
            ],
            capture_output=True,
            text=True,
            env=env,
            cwd=REPO,
            timeout=600,
        )
        codes = [(first.returncode, first.stderr[-500:])]  # builds fmus/ if needed
        for k in range(5):
            ps = [
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "uvms_fmu.app.cli",
                        "run",
                        str(scn),
                        "--out",
                        str(tmp_path / f"out{k}_{j}"),
                        "--no-plot",
                        "--quiet",
                        "--reference",
                    ],
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    env=env,
                    cwd=REPO,
                )
                for j in range(2)
            ]
            for p in ps:
                _, err = p.communicate(timeout=300)
                codes.append((p.returncode, err.decode()[-500:]))
        assert all(c == 0 for c, _ in codes), codes


# ------------------------------------------------------------------------------------------
#: parses and re-signs a serialised state in the subprocess (the guard's header, then the
#: Python record of uvms_fmu/fmi/slave.py _fmu_state_to_bytes, then the CRC-32 of all before,
#: zlib's polynomial as guard.c crc32_of)
FORGE = r"""
import struct, zlib
HEAD = 8 + 4 + 4 + 8 + 64 + 8          # guard.c SER_HEADER
def layout(blob):
    b = bytes(blob); p = HEAD + 8       # after the Python record's magic
    version, n_real, n_other, n_hid, t, su, ini = struct.unpack_from('<IIIId??', b, p)
    flags_at = p + struct.calcsize('<IIIId')
    p += struct.calcsize('<IIIId??')
    (n_names,) = struct.unpack_from('<I', b, p); p += 4 + n_names
    real_at = p; p += 8 * n_real
    other_at = p; p += 8 * n_other
    floats = list(range(real_at, p, 8))
    while p < len(b) - 4:               # hidden arrays: size, ndim, shape, data
        size, ndim = struct.unpack_from('<iI', b, p); p += 8 + 4 * ndim
        floats += list(range(p, p + 8 * max(size, 0), 8)); p += 8 * max(size, 0)
    return dict(real_at=real_at, other_at=other_at, flags_at=flags_at, floats=floats, n_real=n_real)
def resign(b):
    b = bytearray(b[:-4]); return bytes(b) + struct.pack('<I', zlib.crc32(bytes(b)) & 0xffffffff)
def forge(blob, at, fmt, value):
    b = bytearray(blob); struct.pack_into(fmt, b, at, value); return resign(b)
"""


class TestForgedState:
    """A serialised state whose bytes were changed and re-signed (CRC recomputed) used to be
    accepted with fmi2OK when its contents were wrong: the last float64 set to NaN gave NaN
    outputs (MountCoupling) or a disabled valve turned active (ContactEnvironment). Now the
    contents are validated like any input at fmi2DeSerializeFMUstate (finite, within the
    declared ranges, flags consistent) and fmi2SetFMUstate (the adapter's physical checks of
    changed parameters), with fmi2Error naming the first bad quantity; the instance keeps
    working. Every FMU of the package, each in a fresh process."""

    @pytest.mark.parametrize(
        "model",
        [
            "Minerva2Hydrodynamics",
            "MountCoupling",
            "Orion7RDynamics",
            "DPController",
            "ArmController",
            "ContactEnvironment",
        ],
    )
    def test_forged_contents_are_refused_naming_the_quantity(self, uvms_fmus, model):
        r = run_clean(
            FORGE
            + textwrap.dedent(
                """
            i = Inst(sys.argv[1])
            assert i.init() == 0
            for k in range(3):
                assert i.st('doStep', k * 0.01, 0.01)[0] == 0
            blob = bytes(i.fmu.serializeFMUstate(i.fmu.getFMUstate()))
            L = layout(blob)
            V = i.md.modelVariables
            real_vars = sorted((v for v in V if v.type == 'Real'), key=lambda v: v.valueReference)
            def try_(label, data):
                n0 = len(MSGS)
                s, st = i.st('deSerializeFMUstate', data)
                msg = MSGS[-1][1] if len(MSGS) > n0 else ''
                if s == 0:  # accepted: setting it must then be refused, or work
                    s2, _ = i.st('setFMUstate', st); i.fmu.freeFMUstate(st)
                    msg = MSGS[-1][1] if len(MSGS) > n0 else ''
                    out[label] = ['set', s2, msg]
                else:
                    out[label] = ['deserialize', s, msg]
            try_('untouched', blob)
            try_('last_float_nan', forge(blob, L['floats'][-1], '<d', float('nan')))
            inp = next(v for v in real_vars if v.causality == 'input' and v.max is not None)
            try_('input_beyond_bound', forge(blob, L['real_at'] + 8 * inp.valueReference, '<d', 10 * float(inp.max) + 1))
            par = next(v for v in real_vars if v.causality == 'parameter')
            try_('parameter_nan', forge(blob, L['real_at'] + 8 * par.valueReference, '<d', float('nan')))
            try_('flags', forge(forge(blob, L['flags_at'], '?', False), L['flags_at'] + 1, '?', True))
            out['names'] = dict(input=inp.name, parameter=par.name)
            # the instance still steps and its outputs are finite
            out['step_after'] = i.st('doStep', 0.03, 0.01)[0]
            outs = [v.valueReference for v in real_vars if v.causality == 'output']
            out['finite_after'] = all(math.isfinite(x) for x in i.fmu.getReal(outs))
            i.fmu.terminate(); i.fmu.freeInstance()
            print(json.dumps(out))
            """
            ),
            str(uvms_fmus / f"{model}.fmu"),
        )
        res = result(r)
        assert res["untouched"] == ["set", 0, res["untouched"][2]], res["untouched"]
        names = res["names"]
        expect = {
            "last_float_nan": "not finite",
            "input_beyond_bound": f"input '{names['input']}'",
            "parameter_nan": f"parameter '{names['parameter']}' = nan",
            "flags": "inconsistent flags",
        }
        for key, needle in expect.items():
            where, status, msg = res[key]
            assert where == "deserialize" and status == 3, (key, res[key])
            assert needle in msg and "state not accepted" in msg, (key, msg)
        assert "outside its range" in res["input_beyond_bound"][2]
        assert res["step_after"] == 0 and res["finite_after"], res

    def test_a_state_with_physically_invalid_parameters_is_refused_at_set(self, uvms_fmus):
        """Within every declared range but failing the adapter's physical check (the arm's
        weight in water above its mass in air, Table 1.1): deserialised, then refused by
        fmi2SetFMUstate naming the parameter; the instance keeps its own state (the next step
        equals that of an instance never offered the state, to the bit)."""
        r = run_clean(
            FORGE
            + textwrap.dedent(
                """
            i = Inst(sys.argv[1]); j = Inst(sys.argv[1], "twin")
            assert i.init() == 0 and j.init() == 0
            for k in range(3):
                i.fmu.doStep(k * 0.01, 0.01); j.fmu.doStep(k * 0.01, 0.01)
            blob = bytes(i.fmu.serializeFMUstate(i.fmu.getFMUstate()))
            L = layout(blob)
            air = i.get('mass_air')[0]
            bad = forge(blob, L['real_at'] + 8 * i.vr['mass_water'], '<d', air + 5.0)
            s, st = i.st('deSerializeFMUstate', bad)
            out['deserialize'] = s
            out['set'] = [i.st('setFMUstate', st)[0], i.last()]
            i.fmu.freeFMUstate(st)
            taus = [i.vr[f'tau.{j_}'] for j_ in ('base_yaw', 'shoulder_pitch', 'elbow_pitch')]
            i.fmu.doStep(0.03, 0.01); j.fmu.doStep(0.03, 0.01)
            out['same'] = i.fmu.getReal(taus + [i.vr['mass_water']]) == j.fmu.getReal(taus + [j.vr['mass_water']])
            print(json.dumps(out))
            """
            ),
            str(uvms_fmus / "Orion7RDynamics.fmu"),
        )
        res = result(r)
        assert res["deserialize"] == 0, res
        assert res["set"][0] == 3 and "mass_water" in res["set"][1] and "state not accepted" in res["set"][1], res
        assert res["same"], res


# ------------------------------------------------------------------------------------------
class TestPhysicalRanges:
    """Every physical parameter declares its physically valid range in the modelDescription and
    the FMU checks it; every error names the FMU variable (not a physics field such as `v_slip`,
    not a dataclass repr). Before: `orion7r.mass_water = -1000` was accepted (1 m3 of buoyancy
    on a 54 kg arm), ContactEnvironment's `panel_normal = 0` did not name it and
    `friction_velocity = 0` named `v_slip` and printed `ContactParameters(...)`."""

    def test_the_declared_ranges_follow_the_parameter_schema(self, uvms_fmus):
        """The expected ranges come from elsewhere than the variable tables: the schema of the
        data files (uvms_fmu/physics/params.py SCHEMA: a positive or non-negative quantity has
        min 0; a positive-(semi)definite matrix a non-negative diagonal), Table 1.2's joint
        ranges (orion7r.toml) for every joint configuration, and the arm's contact_law and valve
        inputs for the environment's parameters of the same quantities."""
        from fmpy import read_model_description

        from uvms_fmu import boundary
        from uvms_fmu.physics import params as P

        mds = {
            p.stem: {v.name: v for v in read_model_description(str(p)).modelVariables} for p in uvms_fmus.glob("*.fmu")
        }
        maps = {**boundary.VEHICLE_PARAMS, **boundary.ARM_PARAMS, **boundary.MOUNT_PARAMS}
        checked = 0
        for model, vars_ in mds.items():
            for name, key in maps.items():
                file, field = key.split(".", 1)
                rule = P.SCHEMA[file][field][1]
                scal = [
                    v for n, v in vars_.items() if n == name or n.startswith(name + ".") or n.startswith(name + "[")
                ]
                if not scal or scal[0].type != "Real":
                    continue
                if rule in (P.positive, P.nonnegative):
                    assert all(v.min is not None and float(v.min) >= 0 for v in scal), (model, name)
                    checked += 1
                elif rule in (P._spd, P._psd):
                    diag = [
                        v
                        for v in scal
                        if v.name.endswith(tuple(f"[{i},{i}]" for i in range(1, 7)))
                        or v.name.endswith((".xx", ".yy", ".zz"))
                    ]
                    assert diag and all(v.min is not None and float(v.min) == 0 for v in diag), (model, name)
                    checked += 1
        assert checked >= 20, checked  # six FMUs share these rows
        ps = P.load_parameters()
        lo, hi = np.radians(ps["orion7r.joint_lower_deg"]), np.radians(ps["orion7r.joint_upper_deg"])
        for model, name in [
            ("Orion7RDynamics", "q_start"),
            ("Orion7RDynamics", "q_end"),
            ("ArmController", "q_start"),
            ("ArmController", "q_end"),
            ("ArmController", "tuning_configuration"),
        ]:
            joints = [mds[model][f"{name}.{j}"] for j in boundary.JOINTS]
            np.testing.assert_allclose([float(v.min) for v in joints], lo, atol=2e-9, err_msg=f"{model}.{name}")
            np.testing.assert_allclose([float(v.max) for v in joints], hi, atol=2e-9, err_msg=f"{model}.{name}")
        arm, env = mds["Orion7RDynamics"], mds["ContactEnvironment"]
        pairs = {
            "stiffness": "stiffness",
            "exponent": "exponent",
            "damping": "damping",
            "friction_coefficient": "mu",
            "friction_velocity": "v_slip",
            "viscous_friction": "viscous",
            "tool_offset": "tool_offset",
        }
        for e_name, a_comp in pairs.items():
            a = arm[f"contact_law.{a_comp}"]
            assert (env[e_name].min, env[e_name].max) == (a.min, a.max), (e_name, env[e_name].min, a.min)
        for e_name, a_comp in (("valve_stiffness", "stiffness"), ("valve_damping", "damping")):
            a = arm[f"valve.{a_comp}"]
            assert (env[e_name].min, env[e_name].max) == (a.min, a.max), e_name

    @pytest.mark.parametrize(
        "model, values, text",
        [
            (
                "Orion7RDynamics",
                {"mass_water": -1000.0},
                "parameter 'mass_water' = -1000.0 kg outside its range [0, inf]",
            ),
            ("Minerva2Hydrodynamics", {"linear_damping.u": -1.0}, "parameter 'linear_damping.u' = -1.0 N.s/m outside"),
            ("Minerva2Hydrodynamics", {"inertia_cg.yy": -5.0}, "parameter 'inertia_cg.yy' = -5.0 kg.m2 outside"),
            (
                "ContactEnvironment",
                {"friction_velocity": 0.0},
                "parameter 'friction_velocity' = 0.0 m/s outside its range",
            ),
            ("ContactEnvironment", {"exponent": 50.0}, "parameter 'exponent' = 50.0 outside its range [1e-12, 10]"),
            (
                "ContactEnvironment",
                {"panel_normal.north": 0.0, "panel_normal.east": 0.0, "panel_normal.down": 0.0},
                "parameter 'panel_normal' = [0.0, 0.0, 0.0]: must be a non-zero vector",
            ),
            (
                "ContactEnvironment",
                {"panel_normal.down": 1.0},
                "parameter 'panel_normal' = [-1.0, 0.0, 1.0]: a vertical panel",
            ),
            (
                "ContactEnvironment",
                {"valve_key_direction.north": 1.0, "valve_key_direction.east": 0.0},
                "parameter 'valve_key_direction' = [1.0, 0.0, 0.0]: ",
            ),
            ("ArmController", {"mass_water": -1.0}, "parameter 'mass_water' = -1.0 kg outside its range [0, inf]"),
            ("DPController", {"quadratic_damping.w": -3.0}, "parameter 'quadratic_damping.w' = -3.0 N.s2/m2 outside"),
        ],
    )
    def test_out_of_range_is_an_error_naming_the_fmu_variable(self, uvms_fmus, model, values, text):
        """fmi2SetReal refuses a value outside the declared range, fmi2ExitInitializationMode
        one the adapter's physics refuses (a zero or vertical panel normal, a valve key along
        the panel's normal): fmi2Error naming the FMU variable, without a physics field name
        or a repr; the instance then initialises with its defaults. Fresh process per case."""
        r = run_clean(
            """
            i = Inst(sys.argv[1])
            vals = json.loads(sys.argv[2])
            i.fmu.setupExperiment(startTime=0.0)
            i.fmu.enterInitializationMode()
            out['set'] = [i.st('setReal', [i.vr[n]], [x])[0] for n, x in vals.items()]
            out['exit'] = i.st('exitInitializationMode')[0]
            out['msgs'] = [m for _, m in i.msgs]
            out['reset'] = i.st('reset')[0]
            out['again'] = i.init()
            i.fmu.terminate(); i.fmu.freeInstance()
            print(json.dumps(out))
            """,
            str(uvms_fmus / f"{model}.fmu"),
            json.dumps(values),
        )
        res = result(r)
        assert 3 in res["set"] + [res["exit"]] and 4 not in res["set"] + [res["exit"]], res
        msg = next((m for m in res["msgs"] if text in m), None)
        assert msg is not None, (text, res["msgs"])
        for internal in ("v_slip", "ContactParameters", "Plane", "panel.normal", "contact parameters:"):
            assert internal not in msg, (internal, msg)
        assert res["reset"] == 0 and res["again"] == 0, res
