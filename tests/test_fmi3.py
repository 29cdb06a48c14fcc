"""The FMI 3.0 variants of the six FMUs (uvms_fmu/fmi/fmi3.py, guard3.c): built from the FMI 2.0
ones and the same variable tables, validated by FMPy, run by FMPy's FMU3Slave.

Expected values: the FMI 2.0 variant of the same FMU driven identically (FMU2Slave): the FMI 3.0
face maps every call onto the guard's FMI 2.0 call into the same Python slave, so every output
must be bit-identical (0 difference, not a tolerance); the statuses are the guard's (FMI 2.0
tests: tests/test_robustness.py, test_guard_values.py)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from uvms_fmu.app.components import package_components
from uvms_fmu.app.system import SOURCE_DIR
from uvms_fmu.fmi.fmi3 import ELEMENT_NAMES_ANNOTATION, build_fmi3_from_adapter


@pytest.fixture(scope="session")
def fmi3_fmus(uvms_fmus, tmp_path_factory):
    """The FMI 3.0 variant of every package FMU, from the session's FMI 2.0 build."""
    d = tmp_path_factory.mktemp("fmi3")
    for rec in package_components().values():
        build_fmi3_from_adapter(SOURCE_DIR / rec.source, uvms_fmus / f"{rec.model_identifier}.fmu", d)
    return d


MODELS = [rec.model_identifier for rec in package_components().values()]


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_variant_validates_with_arrays_enumerations_and_the_same_units(model, uvms_fmus, fmi3_fmus):
    """``fmpy validate`` clean; every FMI 2.0 scalar is an FMI 3.0 variable or an element of one,
    with the same unit, causality and start value; vectors of one unit are arrays with
    Dimension elements and their element names annotated; Enumerations native."""
    path = fmi3_fmus / f"{model}.fmu"
    assert validate_fmu(str(path)) == []
    md2 = read_model_description(str(uvms_fmus / f"{model}.fmu"))
    md3 = read_model_description(str(path))
    assert md3.fmiVersion == "3.0" and md3.instantiationToken == md2.guid
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        assert f"binaries/x86_64-linux/{model}.so" in z.namelist()
    elements = {}
    for e in root.find("ModelVariables"):
        dims = [int(d.get("start")) for d in e.findall("Dimension")]
        if dims:
            an = e.find(f"Annotations/Annotation[@type='{ELEMENT_NAMES_ANNOTATION}']")
            names = an.text.split() if an is not None else None
            n = math.prod(dims)
            names = names or (
                [f"{e.get('name')}[{i}]" for i in range(1, n + 1)]
                if len(dims) == 1
                else [f"{e.get('name')}[{i},{j}]" for i in range(1, dims[0] + 1) for j in range(1, dims[1] + 1)]
            )
            assert len(names) == n
            starts = (e.get("start") or "").split() or [None] * n
            for k, nm in enumerate(names):
                elements[nm] = (e.tag, e.get("unit"), e.get("causality"), starts[k])
        elif e.get("name") != "time":
            elements[e.get("name")] = (e.tag, e.get("unit"), e.get("causality"), e.get("start"))
    n_arrays = sum(1 for e in root.find("ModelVariables") if e.find("Dimension") is not None)
    assert n_arrays >= 1, model
    tag = {
        "Real": "Float64",
        "Integer": "Int32",
        "Enumeration": "Enumeration",
        "Boolean": "Boolean",
        "String": "String",
    }
    for v in md2.modelVariables:
        assert v.name in elements, (model, v.name)
        t3, unit3, caus3, start3 = elements[v.name]
        assert t3 == tag[v.type], v.name
        assert unit3 == v.unit and caus3 == v.causality, v.name
        if v.type == "Real" and v.start is not None:
            assert float(start3) == float(v.start), v.name
    enums = [v for v in md3.modelVariables if v.type == "Enumeration"]
    assert all(v.declaredType is not None and v.declaredType.items for v in enums)


def _slaves(uvms_fmus, fmi3_fmus, model):
    out = []
    for path, cls in ((uvms_fmus / f"{model}.fmu", FMU2Slave), (fmi3_fmus / f"{model}.fmu", FMU3Slave)):
        md = read_model_description(str(path))
        s = cls(
            guid=md.guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=model,
        )
        out.append((md, s))
    return out


def test_the_arm_runs_bit_identically_as_fmi2_and_fmi3(uvms_fmus, fmi3_fmus):
    """Orion7RDynamics in trajectory mode (mode 0, quintic profile = 2, from its default start
    to q_end over its default 10 s), its base moving with a time-varying twist and acceleration
    (set every step, scalar inputs), 300 steps of 10 ms: every Real output of the FMI 3.0
    variant (arrays read whole) equals the FMI 2.0 variant's, bit for bit; so do the state
    saved, serialised and restored mid-run and the steps after it."""
    (md2, s2), (md3, s3) = _slaves(uvms_fmus, fmi3_fmus, "Orion7RDynamics")
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    with zipfile.ZipFile(fmi3_fmus / "Orion7RDynamics.fmu") as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    arrays = {}
    for e in root.find("ModelVariables"):
        an = e.find(f"Annotations/Annotation[@type='{ELEMENT_NAMES_ANNOTATION}']")
        if an is not None:
            arrays[e.get("name")] = an.text.split()
    outs3 = [v for v in md3.modelVariables if v.causality == "output" and v.type == "Float64"]
    outs2 = [v2[n].valueReference for v in outs3 for n in arrays.get(v.name, [v.name])]
    q_end = np.radians([20.0, 60.0, 100.0, 10.0, -30.0, 5.0])  # within the joint limits
    s2.instantiate()
    s2.setupExperiment(startTime=0.0)
    s2.enterInitializationMode()
    s2.setInteger([v2["mode"].valueReference, v2["profile"].valueReference], [0, 2])
    s2.setReal([v2[n].valueReference for n in arrays["q_end"]], list(q_end))
    s2.exitInitializationMode()
    s3.instantiate()
    s3.enterInitializationMode(startTime=0.0)
    s3.setInt64([v3["mode"].valueReference, v3["profile"].valueReference], [0, 2])
    s3.setFloat64([v3["q_end"].valueReference], list(q_end))
    s3.exitInitializationMode()
    twist2 = [v2[f"base_twist.{c}"].valueReference for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
    twist3 = [v3[f"base_twist.{c}"].valueReference for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
    n_out = len(outs2)
    h, saved = 0.01, None
    rows2, rows3 = [], []
    for k in range(300):
        t = k * h
        tw = [0.1 * math.sin(t), 0.0, 0.05 * math.cos(2 * t), 0.02 * math.sin(3 * t), 0.01, 0.0]
        s2.setReal(twist2, tw)
        s3.setFloat64(twist3, tw)
        if k == 150:
            saved = (s2.serializeFMUstate(s2.getFMUstate()), s3.serializeFMUState(s3.getFMUState()))
        s2.doStep(t, h)
        s3.doStep(t, h)
        rows2.append(s2.getReal(outs2))
        rows3.append(s3.getFloat64([v.valueReference for v in outs3], nValues=n_out))
    r2, r3 = np.array(rows2), np.array(rows3)
    assert r2.shape == r3.shape == (300, n_out) and np.abs(r2[:, :6]).max() > 0.1  # the arm moved
    np.testing.assert_array_equal(r3, r2)
    # restore mid-run in both and repeat the step after it
    st2, st3 = s2.deSerializeFMUstate(saved[0]), s3.deserializeFMUState(saved[1])
    s2.setFMUstate(st2)
    s3.setFMUState(st3)
    s2.doStep(1.5, h)
    s3.doStep(1.5, h)
    np.testing.assert_array_equal(s3.getFloat64([v.valueReference for v in outs3], nValues=n_out), rows2[150])
    np.testing.assert_array_equal(np.array(s2.getReal(outs2)), r2[150])
    assert s3.getFloat64([v3["time"].valueReference]) == [1.5 + h]
    for s in (s2, s3):
        s.terminate()
        s.freeInstance()


def test_fmi3_statuses_are_the_guards(uvms_fmus, fmi3_fmus):
    """A non-finite input: fmi3Error and the guard's message, the instance usable afterwards; a
    step from a wrong time: fmi3Error; fmi3DoStep before initialisation: fmi3Error (state
    machine); a wrong nValues or an unknown value reference: fmi3Error; serialised state bytes
    of another FMU refused."""
    (_, _), (md3, s3) = _slaves(uvms_fmus, fmi3_fmus, "Minerva2Hydrodynamics")
    v3 = {v.name: v for v in md3.modelVariables}
    messages = []

    def log(env, status, category, message):
        messages.append((status, message.decode()))

    s3.instantiate(logMessage=log)
    with pytest.raises(FMICallException, match="status 3"):
        s3.doStep(0.0, 0.01)
    assert "fmi2DoStep is not allowed in state Instantiated" in messages[-1][1]
    s3.enterInitializationMode(startTime=0.0)
    s3.exitInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):
        s3.setFloat64([v3["tau_manipulator.X"].valueReference], [float("inf")])
    assert messages[-1][0] == 3 and "'tau_manipulator.X' = inf N is not finite" in messages[-1][1]
    with pytest.raises(FMICallException, match="status 3"):
        s3.getFloat64([v3["thruster_force"].valueReference], nValues=3)
    assert "have 7 values, the call gives nValues = 3" in messages[-1][1]
    with pytest.raises(FMICallException, match="status 3"):
        s3.getFloat64([100000], nValues=1)
    assert "unknown value reference 100000" in messages[-1][1]
    with pytest.raises(FMICallException, match="status 3"):
        s3.doStep(0.5, 0.01)
    s3.doStep(0.0, 0.01)
    assert s3.getFloat64([v3["thruster_force"].valueReference], nValues=7) == [0.0] * 7
    with pytest.raises(FMICallException, match="status 3"):
        s3.deserializeFMUState(b"\x00" * 64)
    s3.terminate()
    s3.freeInstance()


def test_libcosim_refuses_fmi3_and_ecos_runs_its_scalars(uvms_fmus, fmi3_fmus, tmp_path):
    """libcosim 0.11 (libcosimpy 0.0.6) refuses an FMI 3.0 FMU at load with its own message
    (observed 2026-12-21; not the segfault issue 23 reported for another FMU). ecos 0.7.2
    (ecospy) loads the arm's FMI 3.0 variant and its scalar outputs equal the FMI 2.0 variant's
    in ecos bit for bit over 50 steps (the arrays it does not address by element:
    docs/other_tools.md)."""
    from uvms_fmu.cosim.engines.hostenv import _preload_tbb
    from uvms_fmu.cosim.engines.libcosim import libcosim_load_error

    (tmp_path / "Orion7RDynamics.fmu").write_bytes((fmi3_fmus / "Orion7RDynamics.fmu").read_bytes())
    osp = tmp_path / "OspSystemStructure.xml"
    osp.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">'
        "<BaseStepSize>0.01</BaseStepSize><Algorithm>fixedStep</Algorithm><Simulators>"
        '<Simulator name="arm" source="Orion7RDynamics.fmu"/></Simulators></OspSystemStructure>'
    )
    err = libcosim_load_error(osp)
    print("libcosim on an FMI 3.0 FMU:", err)
    assert err is not None and "Unsupported FMI version" in err
    _preload_tbb()
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")
    names = ["arm::wrench_base.fz", "arm::wrench_base.my", "arm::ee_velocity.vx"]
    out = {}
    for tag, path in (("2", uvms_fmus / "Orion7RDynamics.fmu"), ("3", fmi3_fmus / "Orion7RDynamics.fmu")):
        ss = EcosSimulationStructure()
        ss.add_model("arm", str(path))
        sim = EcosSimulation(structure=ss, step_size=0.01)
        assert sim.init(), EcosLib.get_last_error()
        rows = []
        for _ in range(50):
            sim.step(1)
            rows.append([sim.get_real(n) for n in names])
        sim.terminate()
        sim.free()
        out[tag] = np.array(rows)
    assert np.abs(out["2"][:, 0]).max() > 100.0  # the arm's weight on its base, N
    np.testing.assert_array_equal(out["3"], out["2"])


# ------------------------------------------------------------------------------------------
# the project's master with FMI 3.0 and mixed systems
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def fmi3_dir(uvms_fmus, fmi3_fmus):
    """The session's FMU folder with the FMI 3.0 variants in its fmi3/ (the layout of uvms build --fmi 3)."""
    import shutil

    d = uvms_fmus / "fmi3"
    if not d.exists():
        shutil.copytree(fmi3_fmus, d)
    return uvms_fmus


@pytest.mark.parametrize(
    "scenario_file, system, fmi3, stop",
    [
        ("8.1_stowed.toml", "uvms", None, 1.0),
        ("8.2.1_extended_still.toml", "uvms", None, 1.0),
        ("8.2.2_extended_moving.toml", "uvms", None, 2.0),
        ("8.3.1_downwards_still.toml", "uvms", ("arm",), 1.0),
        ("8.3.2_downwards_moving.toml", "uvms", ("vehicle",), 2.0),
        ("dp/8.2.2_extended_moving_dp_measured.toml", "uvms_dp", ("dp", "vehicle"), 1.0),
        ("dp/8.2.2_extended_moving_dp_measured.toml", "uvms_dp", ("dp",), 1.0),
    ],
)
def test_master_runs_fmi3_and_mixed_systems_with_the_fmi2_results(
    fmi3_dir, tmp_path, scenario_file, system, fmi3, stop
):
    """The thesis scenarios (all three FMUs FMI 3.0, or one of them: a mixed system) and a DP
    scenario (the DP controller's seven-thruster array into the vehicle's, FMI 3.0 onto FMI 3.0
    and onto FMI 2.0) through the project's master from a system file naming the FMI 3.0
    variants: the same columns as with the FMI 2.0 FMUs and every value equal (measured 0
    difference; bound 1e-12 as issue 23 asks)."""
    from uvms_fmu.app import scenario
    from uvms_fmu.app.system import SYSTEMS, load_system, write_fmi3_system_file

    scn = scenario.load_scenario(scenario_file)
    f = write_fmi3_system_file(system, fmi3, tmp_path / "fmi3.toml", fmu_dir=fmi3_dir)
    spec = load_system(f, fmi3_dir)
    versions = {i: read_model_description(str(spec.fmu_path(i))).fmiVersion for i in spec.components}
    want3 = set(SYSTEMS[system].components) if fmi3 is None else set(fmi3)
    assert {i for i, v in versions.items() if v == "3.0"} == want3
    ssd = fmi3_dir / SYSTEMS[system].ssd
    r2 = scenario.run(scn, system=ssd, stop_time=stop, progress=False)
    r3 = scenario.run(scn, system=f, stop_time=stop, progress=False)
    assert r3.dtype.names == r2.dtype.names and len(r3) == len(r2) == round(stop / scn.step) + 1
    worst = max(float(np.abs(r3[n] - r2[n]).max()) for n in r2.dtype.names)
    assert worst <= 1e-12, worst
    # the run is not trivial (the comparison can fail): recorded forces and torques vary by newtons or more
    assert max(float(np.ptp(r2[n])) for n in r2.dtype.names if n != "time") > 1.0
