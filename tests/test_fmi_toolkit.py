"""Tests of uvms_fmu.fmi (variable tables, TableSlave, builder) and uvms_fmu.cosim.ssp.

Expected values come from the SI definitions (unit exponents), the FMI 2.0 standard
(structured names, ModelStructure indices), the toy models' equations (tests/toy_fmus) and
FMPy's own validator / SSP reader.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy.validation import validate_fmu

from toy_fmus.build_toys import K, C, cached_toys, two_mass_system
from uvms_fmu.errors import InterfaceError, SystemFileError
from uvms_fmu.fmi.interface import Var, markdown_table, unit_exponents
from uvms_fmu.fmi.slave import TableSlave
from uvms_fmu.cosim.ssp import read_ssd, write_ssd, write_ssp_archive, write_ssp_folder

REPO = Path(__file__).resolve().parents[1]
_ABANDONED: list = []  # instances left after fmi2Fatal (kept alive with their callbacks)


@pytest.fixture(scope="session")
def toys(tmp_path_factory) -> dict[str, Path]:
    return cached_toys(tmp_path_factory.getbasetemp())


# ------------------------------------------------------------------------------------------
# interface
# ------------------------------------------------------------------------------------------
NU = Var(
    "nu",
    "output",
    "continuous",
    ("m/s",) * 3 + ("rad/s",) * 3,
    "body velocity [u v w p q r], m/s and rad/s, frame b at CO",
    [0.0] * 6,
    components=("u", "v", "w", "p", "q", "r"),
)


def test_unit_exponents_match_si_definitions():
    # N = kg m s^-2, so N.m = kg m^2 s^-2; N.s/m = kg s^-1; '1' is dimensionless
    assert unit_exponents("N.m") == {"kg": 1, "m": 2, "s": -2}
    assert unit_exponents("N.s/m") == {"kg": 1, "s": -1}
    assert unit_exponents("m/s2") == {"m": 1, "s": -2}
    assert unit_exponents("kg.m2") == {"kg": 1, "m": 2}
    assert unit_exponents("rad/s") == {"rad": 1, "s": -1}
    assert unit_exponents("m3") == {"m": 3}
    assert unit_exponents("1") == {}
    with pytest.raises(InterfaceError, match="'deg'"):
        unit_exponents("deg/s")


def test_vector_expansion_structured_names_and_units():
    assert NU.scalar_names() == ("nu.u", "nu.v", "nu.w", "nu.p", "nu.q", "nu.r")
    assert [s.unit for s in NU.scalars()] == ["m/s"] * 3 + ["rad/s"] * 3
    q = Var("q", "input", "continuous", "rad", "joint angles, rad", [0.1, 0.2, 0.3])
    assert q.scalar_names() == ("q[1]", "q[2]", "q[3]")  # FMI 2.0 structured, 1-based
    assert [s.start for s in q.scalars()] == [0.1, 0.2, 0.3]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(unit="deg"), "'deg'"),
        (dict(variability="fixed"), "not allowed for causality 'input'"),
        (dict(type="Integer", start=0, unit="1"), "cannot be continuous"),
        (dict(depends_on=("u",)), "only allowed on outputs"),
        (dict(start=[0.0, 1.0], components=("a",)), "1 component names"),
        (dict(start=math.nan), "not finite"),
        (dict(name="_x"), "not starting with '_'"),
    ],
)
def test_var_rejects_inconsistent_declarations(kwargs, match):
    base = dict(
        name="F", causality="input", variability="continuous", unit="N", description="force, N, frame n", start=0.0
    )
    base.update(kwargs)
    with pytest.raises(InterfaceError, match=match):
        Var(**base)


def test_markdown_table_rows():
    md = markdown_table([NU, Var("m", "parameter", "fixed", "kg", "mass, kg", 2.0)])
    lines = md.splitlines()
    assert lines[0].startswith("| name | causality |")
    assert "| `nu.{u,v,w,p,q,r}` | output | continuous | Real | m/s, rad/s |" in md  # each unit once
    assert "| `m` | parameter | fixed | Real | kg | 2 | - | mass, kg |" in md
    assert len(lines) == 4


# ------------------------------------------------------------------------------------------
# TableSlave in-process (no FMI): binding of getters/setters to the arrays
# ------------------------------------------------------------------------------------------
class _VecSlave(TableSlave):
    VARIABLES = (
        Var("k", "parameter", "fixed", "1", "gain, 1", 2.0),
        Var("u", "input", "continuous", "m/s", "input vector, m/s", [1.0, 2.0, 3.0], components=("a", "b", "c")),
        Var("y", "output", "continuous", "m/s", "k*u, m/s", [0.0, 0.0, 0.0], depends_on=("u",)),
        Var("mode", "parameter", "fixed", "1", "mode switch", 1, type="Integer"),
    )

    def step(self, t, h):
        pass

    def compute_outputs(self):
        self.v.y = self.v.k * self.v.u


def test_table_slave_binds_fmi_variables_to_array_views():
    s = _VecSlave(instance_name="vec")
    names = [v.name for v in s.vars.values()]
    assert names == ["k", "u.a", "u.b", "u.c", "y[1]", "y[2]", "y[3]", "mode"]
    assert isinstance(s.v.u, np.ndarray) and s.v.u.tolist() == [1.0, 2.0, 3.0]
    s.set_real([2], [5.0])  # u.b
    assert s.v.u[1] == 5.0  # the view sees the FMI write
    s.exit_initialization_mode()
    assert s.get_real([4, 5, 6]) == [2.0, 10.0, 6.0]  # lazily computed y = k*u
    s.v.u[:] = [0.5, 0.5, 0.5]  # adapter writes are what FMI reads
    assert s.get_real([1, 2, 3]) == [0.5, 0.5, 0.5]
    assert s.get_integer([7]) == [1] and s.v.mode == 1


# ------------------------------------------------------------------------------------------
# built FMUs
# ------------------------------------------------------------------------------------------
def test_built_fmus_pass_fmpy_validation(toys):
    for p in toys.values():
        assert validate_fmu(str(p)) == []


def test_model_description_units_dependencies_and_experiment(toys):
    root = ET.fromstring(zipfile.ZipFile(toys["spring"]).read("modelDescription.xml"))
    assert root.get("variableNamingConvention") == "structured"
    units = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    assert units["N"] == {"kg": "1", "m": "1", "s": "-2"}
    assert units["N.s/m"] == {"kg": "1", "s": "-1"}
    svs = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): i for i, sv in enumerate(svs, start=1)}
    for sv in svs:
        real = sv.find("Real")
        if real is not None:
            assert real.get("unit"), sv.get("name")
    outs = {u.get("index"): u.get("dependencies") for u in root.find("ModelStructure/Outputs")}
    expected = " ".join(str(index[n]) for n in ("x1", "v1", "x2", "v2"))
    assert outs == {str(index["F"]): expected, str(index["F2"]): expected}
    init = [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")]
    assert init == [str(index["F"]), str(index["F2"])]
    de = root.find("DefaultExperiment").attrib
    assert float(de["stepSize"]) == 0.01 and float(de["stopTime"]) == 1.0

    md = read_model_description(str(toys["mass"]))
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert deps == {"x": [], "v": [], "a": ["F"]}  # only the acceleration feeds through


def test_bundle_excludes_host_only_modules(toys):
    """The toy bundle holds exactly its allow-list (TOY_BUNDLE), under a build-unique name."""
    names = zipfile.ZipFile(toys["mass"]).namelist()
    pkgs = {n.split("/")[1] for n in names if n.startswith("resources/_uvms_ToyMass_") and n.count("/") > 1}
    assert len(pkgs) == 1, pkgs
    pkg = pkgs.pop()
    assert f"resources/{pkg}/fmi/slave.py" in names
    assert f"resources/{pkg}/errors.py" in names
    for host_only in ("master.py", "ssp.py", "cli.py", "fmi/build.py", "vehicle.py"):
        assert f"resources/{pkg}/{host_only}" not in names
    assert not [n for n in names if "__pycache__" in n]
    assert not [n for n in names if n.startswith("resources/pythonfmu/")]


def test_fmu_runs_without_uvms_fmu_installed(toys, tmp_path):
    """The FMU imports the uvms_fmu bundled in its resources, not the repository's."""
    code = f"""
import importlib.util, json, sys
repo = {str(REPO)!r}
sys.path[:] = [p for p in sys.path if p not in ('', '.') and (not p.startswith(repo) or 'site-packages' in p)]
sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]
assert importlib.util.find_spec('uvms_fmu') is None, 'uvms_fmu visible to the host'
from fmpy import simulate_fmu
r = simulate_fmu({str(toys["mass"])!r}, start_values={{'F': 2.0, 'm': 1.0}}, stop_time=1.0,
                 output_interval=0.1)
pkg = [m for m in sys.modules if m.startswith('_uvms_ToyMass_') and '.' not in m]
print(json.dumps({{'x': float(r['x'][-1]), 'v': float(r['v'][-1]),
                  'path': list(sys.modules[pkg[0]].__path__), 'uvms_fmu': 'uvms_fmu' in sys.modules}}))
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    # constant F = 2 N on m = 1 kg from rest: x(1) = F/(2m) t^2 = 1 m, v(1) = 2 m/s (exact
    # for the toy's step, up to rounding)
    assert res["x"] == pytest.approx(1.0, abs=1e-12)
    assert res["v"] == pytest.approx(2.0, abs=1e-12)
    assert all(not p.startswith(str(REPO)) for p in res["path"])
    assert any("resources" in p for p in res["path"])
    assert not res["uvms_fmu"]  # the FMU's code is its own bundle, not a module named uvms_fmu


# ------------------------------------------------------------------------------------------
# FMI behaviour through FMPy
# ------------------------------------------------------------------------------------------
class _Instance:
    """FMPy instance of a toy FMU with a logger capturing the FMU's messages."""

    def __init__(self, path: Path, name: str, tmp: Path):
        from fmpy import calloc, extract, free
        from fmpy.logging import addLoggerProxy

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        d = extract(str(path), unzipdir=str(tmp / name))
        self.fmu = FMU2Slave(
            guid=self.md.guid, unzipDirectory=d, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name
        )

        def logger(env, inst, status, cat, msg):
            self.messages.append((status, msg.decode()))

        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.cb))
        _ABANDONED.append(self.cb)  # FMPy's proxy keeps the last logger process-wide: never free it
        self.fmu.instantiate(callbacks=self.cb, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)

    def init(self, **params):
        for n, v in params.items():
            self.fmu.setReal([self.vr[n]], [v])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values):
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self, terminate=True):
        if terminate:
            self.fmu.terminate()
        self.fmu.freeInstance()


def test_feedthrough_outputs_follow_inputs_within_a_communication_point(toys, tmp_path):
    s = _Instance(toys["spring"], "spring", tmp_path).init(k=K, c=C)
    try:
        for x1, v1, x2, v2 in [(0.0, 0.0, 1.0, 0.5), (0.3, -1.0, 0.1, 2.0)]:
            s.set(x1=x1, v1=v1, x2=x2, v2=v2)  # no fmi2DoStep in between
            F, F2 = s.get("F", "F2")
            # F = k (x2 - x1) + c (v2 - v1), the spring law of toy_spring.py
            assert F == pytest.approx(K * (x2 - x1) + C * (v2 - v1), rel=1e-15)
            assert F2 == -F
    finally:
        s.close()


def test_fmu_state_rollback_restores_hidden_state_bit_for_bit(toys, tmp_path):
    m = _Instance(toys["mass"], "mass", tmp_path).init(m=2.0, x0=0.1, v0=-0.3)
    h = 0.01
    try:

        def run(k0, n):
            out = []
            for k in range(k0, k0 + n):
                m.set(F=math.sin(k * h))
                m.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
                out.append(tuple(m.get("x", "v", "a")))
            return out

        run(0, 10)
        state = m.fmu.getFMUstate()
        first = run(10, 10)
        m.fmu.setFMUstate(state)
        second = run(10, 10)
        m.fmu.setFMUstate(state)  # the same state object can be restored again
        third = run(10, 10)
        m.fmu.freeFMUstate(state)
        assert first == second == third  # exact equality: the x, v integrator is hidden
        assert first[0] != first[-1]
        blob = m.fmu.serializeFMUstate(m.fmu.getFMUstate())
        assert len(blob) > 0
    finally:
        m.close()


def test_nonfinite_input_is_an_error_status_naming_variable_and_time(toys, tmp_path):
    m = _Instance(toys["mass"], "mass", tmp_path).init()
    try:
        m.set(F=1.0)
        m.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.25)
        with pytest.raises(FMICallException) as e:
            m.set(F=math.nan)
        assert e.value.status == 3  # fmi2Error from fmi2SetReal (the guard, uvms_fmu/fmi/guard.c)
        status, msg = m.messages[-1]
        assert status == 3  # logged at error level
        assert "fmi2SetReal at t = 0.25 s: input 'F' = nan N is not finite; value not applied" in msg
        # the value was not applied: the instance steps on with F = 1 N
        m.fmu.doStep(currentCommunicationPoint=0.25, communicationStepSize=0.25)
        assert m.get("a")[0] == pytest.approx(1.0, rel=1e-15)  # a = F/m, m = 1 kg
    finally:
        m.close()  # the instance is still usable for fmi2Terminate


@pytest.mark.parametrize(
    "params, text",
    [
        (dict(m=-1.0), "parameter 'm' = -1.0 kg must be > 0"),
    ],
)
def test_setup_error_names_the_parameter(toys, tmp_path, params, text):
    m = _Instance(toys["mass"], "mass", tmp_path)
    with pytest.raises(FMICallException) as e:
        m.init(**params)
    assert e.value.status == 3  # fmi2Error, not fmi2Fatal
    assert any(text in msg for _, msg in m.messages), m.messages
    m.close()  # terminate and free after the error: no crash


def test_parameter_bounds_are_checked_before_setup(toys, tmp_path):
    s = _Instance(toys["spring"], "spring", tmp_path)
    with pytest.raises(FMICallException) as e:
        s.init(k=-3.0)
    assert e.value.status == 3  # rejected by fmi2SetReal with fmi2Error
    assert any("parameter 'k' = -3.0 N/m outside its range [0, inf] N/m" in msg for _, msg in s.messages), s.messages
    s.close(terminate=False)


# ------------------------------------------------------------------------------------------
# SSP
# ------------------------------------------------------------------------------------------
def test_ssd_round_trip(toys, tmp_path):
    spec = two_mass_system(toys, law=1, enabled=True, tag="k40")
    ssd = write_ssd(spec, tmp_path / "SystemStructure.ssd")
    back = read_ssd(ssd)
    assert back.components == spec.components
    assert back.connections == spec.connections
    assert back.parameters == spec.parameters  # types preserved: float/int/bool/str
    assert type(back.parameters["spring"]["law"]) is int
    root = ET.parse(ssd).getroot()
    ns = {
        "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
        "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
        "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    }
    conn = root.find(".//ssd:Component[@name='spring']/ssd:Connectors/ssd:Connector[@name='F']", ns)
    assert conn.get("kind") == "output" and conn.find("ssc:Real", ns).get("unit") == "N"
    k = root.find(".//ssd:Component[@name='spring']/ssd:Connectors/ssd:Connector[@name='k']", ns)
    assert k.get("kind") == "parameter"
    sets = root.findall(".//ssv:ParameterSet", ns)
    assert len(sets) == 3 and {s.get("name") for s in sets} == {"default"}


def test_ssp_archive_and_folder_readable_by_fmpy(toys, tmp_path):
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    spec = two_mass_system(toys)
    fmus = {"mass1": toys["mass"], "mass2": toys["mass"], "spring": toys["spring"]}
    ssp = write_ssp_archive(spec, fmus, tmp_path / "two_masses.ssp")
    names = zipfile.ZipFile(ssp).namelist()
    assert names[0] == "SystemStructure.ssd"
    assert sorted(names[1:]) == ["resources/ToyMass.fmu", "resources/ToySpring.fmu"]
    f = fmpy_read_ssd(str(ssp))  # validates against the SSP 1.0 XSD
    comps = {e.name: e.source for e in f.system.elements}
    assert comps == {
        "mass1": "resources/ToyMass.fmu",
        "mass2": "resources/ToyMass.fmu",
        "spring": "resources/ToySpring.fmu",
    }
    assert [
        (c.startElement, c.startConnector, c.endElement, c.endConnector) for c in f.system.connections
    ] == spec.connections
    spring = next(e for e in f.system.elements if e.name == "spring")
    pset = spring.parameterBindings[0].parameterValues[0]
    assert pset.name == "default"
    assert {p.name: float(p.value) for p in pset.parameters} == {"k": K, "c": C}
    back = read_ssd(ssp, extract_dir=tmp_path / "x")
    assert back.fmu_path("mass1").is_file() and back.parameters == spec.parameters
    ssd = write_ssp_folder(spec, fmus, tmp_path / "folder")
    assert read_ssd(ssd.parent).fmu_path("spring").is_file()


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda s: s.replace('endConnector="F"', ""), "ssd:Connection[1]: attribute 'endConnector'"),
        (
            lambda s: s.replace('<ssv:Real value="40.0"', '<ssv:Real value="forty"'),
            "ssv:Parameter 'k': value 'forty' is not a valid Real",
        ),
        (lambda s: s.replace('source="', 'sauce="', 1), "ssd:Component[1] (name='mass1'): attribute 'source' missing"),
        (lambda s: s[: len(s) // 2], "XML: not well-formed"),
    ],
)
def test_malformed_ssd_raises_system_file_error(toys, tmp_path, mutate, field):
    ssd = write_ssd(two_mass_system(toys), tmp_path / "SystemStructure.ssd")
    ssd.write_text(mutate(ssd.read_text()))
    with pytest.raises(SystemFileError) as e:
        read_ssd(ssd)
    msg = str(e.value)
    assert "\n" not in msg and str(ssd) in msg and field in msg


def test_missing_ssd_raises_system_file_error(tmp_path):
    with pytest.raises(SystemFileError, match="nope.ssp: path: file or folder not found"):
        read_ssd(tmp_path / "nope.ssp")
