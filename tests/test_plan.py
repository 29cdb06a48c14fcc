"""The master's static plan (uvms_fmu.cosim.plan) and its compiled operations (uvms_fmu.cosim.ops),
built from the UVMS FMUs' modelDescription.xml files alone: no FMU is loaded or instantiated
(only the XML files are extracted; the compiled operations are bound to stand-in functions).

Expected values come from the model descriptions read independently with ElementTree (which
outputs are direct feedthrough, FMI 2.0 section 2.2.8) and from the orderings' definitions in
the uvms_fmu.cosim.master docstring.
"""

import xml.etree.ElementTree as ET
import zipfile
from types import SimpleNamespace

import numpy as np
import pytest

from uvms_fmu.app.system import SSD_NAME
from uvms_fmu.cosim.master import ORDERINGS
from uvms_fmu.cosim.ops import DoStep, GetReal, SetReal, compile_ops, execute
from uvms_fmu.cosim.plan import build_plan
from uvms_fmu.cosim.ssp import SystemSpec, read_ssd

ORDER = ["vehicle", "coupling", "arm"]  # the scenarios' stepping order (uvms_fmu.app.scenario)


@pytest.fixture(scope="module")
def xml_system(uvms_fmus, tmp_path_factory):
    """The UVMS system with every FMU replaced by its bare modelDescription.xml."""
    spec = read_ssd(uvms_fmus / SSD_NAME)
    d = tmp_path_factory.mktemp("md_only")
    comps = {}
    for name, src in spec.components.items():
        with zipfile.ZipFile(uvms_fmus / src if not str(src).startswith("/") else src) as z:
            (d / f"{name}.xml").write_bytes(z.read("modelDescription.xml"))
        comps[name] = str(d / f"{name}.xml")
    return SystemSpec(components=comps, connections=spec.connections, parameters=spec.parameters, name=spec.name)


def _feedthrough_outputs(xml_path):
    """Outputs with direct feedthrough, read with ElementTree: ModelStructure/Outputs/Unknown
    whose ``dependencies`` name an input (absent attribute: all inputs)."""
    root = ET.parse(xml_path).getroot()
    svs = root.find("ModelVariables").findall("ScalarVariable")
    inputs = {i + 1 for i, v in enumerate(svs) if v.get("causality") == "input"}
    out = set()
    for u in root.find("ModelStructure").find("Outputs").findall("Unknown"):
        deps = u.get("dependencies")
        idx = inputs if deps is None else {int(k) for k in deps.split()}
        if idx & inputs:
            out.add(svs[int(u.get("index")) - 1].get("name"))
    return out


def test_plan_from_model_descriptions_only(xml_system):
    plan = build_plan(xml_system, order=ORDER)
    # every connection source and nothing else has a slot; slots 0..n-1, each used once
    sources = {(fc, fv) for (fc, fv, _, _) in xml_system.connections}
    assert set(plan.slot) == sources
    assert sorted(plan.slot.values()) == list(range(plan.n_slots)) and plan.n_slots == len(sources)
    # per component one contiguous block, the non-feedthrough reads first
    for name, ci in plan.comps.items():
        start, n = plan.block[name]
        ps, pn = plan.post[name]
        own = sorted(i for (c, _), i in plan.slot.items() if c == name)
        assert own == list(range(start, start + n)) and ps == start
        ft = _feedthrough_outputs(ci.path)
        for (c, v), i in plan.slot.items():
            if c == name:
                assert (i >= ps + pn) == (v in ft), (name, v)
    # the feedthrough order holds exactly the read feedthrough outputs (the coupling FMU's:
    # it maps the vehicle's motion to the arm's base and the arm's wrench to the vehicle)
    ft_read = {(c, v) for (c, v) in sources if v in _feedthrough_outputs(plan.comps[c].path)}
    assert set(plan.feedthrough_order) == ft_read and {c for c, _ in ft_read} == {"coupling"}
    # and is topological: an output comes after the feedthrough outputs feeding its inputs
    pos = {n: k for k, n in enumerate(plan.feedthrough_order)}
    for c, o in plan.feedthrough_order:
        for i in plan.comps[c].deps[o]:
            src = plan.sources.get((c, i))
            if src in pos:
                assert pos[src] < pos[(c, o)]
    # one batch per run of one component's outputs, slots in feedthrough order
    assert [v for b in plan.batches for v in b.outputs] == [v for _, v in plan.feedthrough_order]
    assert [plan.slot[n] for n in plan.feedthrough_order] == sorted(plan.slot[n] for n in plan.feedthrough_order)


class _StandIn:
    """An instance whose fmi2SetReal/fmi2DoStep/fmi2GetReal only log their calls."""

    def __init__(self, name, log):
        self.component = name

        def setr(comp, vr, n, buf):
            log.append(("set", comp, n))
            return 0

        def step(comp, t, h, no_prior):
            log.append(("step", comp, 0))
            return 0

        def getr(comp, vr, n, buf):
            log.append(("get", comp, n))
            return 0

        self.fmu = SimpleNamespace(dll=SimpleNamespace(fmi2SetReal=setr, fmi2DoStep=step, fmi2GetReal=getr))


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_step_operations_of_each_ordering(xml_system, ordering):
    """The compiled step of each ordering, as FMI calls (kind, instance) on the UVMS system,
    following the definitions in the uvms_fmu.cosim.master docstring: the coupling is the only
    feedthrough FMU; its outputs are re-evaluated after each FMU's step in Gauss-Seidel, once
    after all steps in Jacobi, never in Jacobi-delayed (where every block is read after the
    steps). fmi2SetReal calls whose inputs are unchanged since the last set are dropped."""
    plan = build_plan(xml_system, order=ORDER)
    log = []
    inst = [_StandIn(c, log) for c in plan.comps]
    vals = np.zeros(plan.n_slots)
    ops = compile_ops(plan, inst, vals, ordering=ordering, initialization="resolved")
    assert all(isinstance(op, (SetReal, DoStep, GetReal)) for op in ops.step)
    execute(ops.step, 0.0, 0.01, 1)
    calls = [(k, c) for (k, c, _) in log]
    v, c, a = "vehicle", "coupling", "arm"
    resolve_c = [("set", c), ("get", c)]
    expected = {
        "gauss-seidel": [("set", v), ("step", v), ("get", v)]
        + resolve_c
        + [("step", c), ("get", c)]  # its inputs are still those just set
        + [("set", a), ("step", a), ("get", a)]
        + resolve_c,
        "jacobi": [("set", v), ("set", a), ("step", v), ("step", c), ("step", a), ("get", v), ("get", a)] + resolve_c,
        "jacobi-delayed": [
            ("set", v),
            ("set", c),
            ("set", a),
            ("step", v),
            ("step", c),
            ("step", a),
            ("get", v),
            ("get", c),
            ("get", a),
        ],
    }[ordering]
    assert calls == expected
    # every get reads one contiguous block: a component's non-feedthrough reads (after its
    # step), its feedthrough batch, or (Jacobi-delayed, initialisation) all its reads
    sizes = {
        name: {plan.post[name][1], plan.block[name][1]} | {len(b.outputs) for b in plan.batches if b.comp == name}
        for name in plan.comps
    }
    for k, cc, n in log:
        if k == "get":
            assert n in sizes[cc] and n > 0, (ordering, cc, n)
    # the arm steps after the coupling has turned the vehicle's new motion into its base motion
    if ordering == "gauss-seidel":
        assert calls.index(("step", a)) > calls.index(("get", c), calls.index(("step", v)))
