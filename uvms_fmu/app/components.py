"""Component records: what each FMU is to a UVMS system, declared once, beside its adapter.

Every FMU source folder ``fmus/<name>/`` holds a ``component.toml`` (format below, docs/systems.md);
the package's records are listed, in their recording order, in ``fmus/components.toml``. A
user's component (an FMU this package never built, or an adapter of their own in any folder)
has a record of its own, or none: a component without a record is stepped where its
connections put it (:func:`stepping_order`) and its parameters come from the scenario's
``[fmu_parameters]`` only.

Everything the application derives about components comes from these records: the systems'
FMU lists (:mod:`uvms_fmu.app.system`), the signal instance names (:mod:`uvms_fmu.app.signals`),
the physics keys a scenario may set (:func:`settable_keys`), the constant inputs, the
scenario-to-FMU parameters, the default record lists and the Gauss-Seidel stepping order.

A record::

    [component]
    instance = "vehicle"                      # instance name in a system
    adapter = "Minerva2Hydrodynamics.py"       # TableSlave adapter (its class = model identifier);
                                              # or fmu = "Tether.fmu", a prebuilt FMU (path
                                              # relative to this file)
    modules = []                              # extra modules of the adapter bundled with it
    description = "..."
    parameter_groups = ["plant"]              # uvms_fmu.boundary.PARAMETER_GROUPS it carries
    record = ["position_ned", "euler"]        # recorded by default (variables, vectors whole;
                                              # "inst.var" names another component's variable)
    steps_after = ["dp"]                      # Gauss-Seidel: steps after these (when present)

    [parameters]                              # FMU parameter -> physics key, besides the groups
    [constant_inputs]                         # physics key -> FMU input, set from the scenario
    "environment.current_ned" = "current_ned"
    [scenario_inputs]                         # scenario quantity -> FMU parameter
    "coupling.mode" = "coupling"              #   (uvms_fmu.app.scenario.params.QUANTITIES)
    [osp_groups]                              # OSP-IS variable groups, written beside the FMU as
    position = ["LinearDisplacement", "position_ned"]  # <Model>_OspModelDescription.xml
                                              #   (format: uvms_fmu.cosim.ospis)
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from uvms_fmu.app import paths, tomlfile
from uvms_fmu.boundary import PARAMETER_GROUPS
from uvms_fmu.errors import SystemFileError

#: the folder of the package's FMU sources and their records (the repository's fmus/, or the
#: installed package's copy: uvms_fmu.app.paths)
SOURCE_DIR = paths.SOURCE_DIR
INDEX = "components.toml"
RECORD_FILE = "component.toml"
_COMPONENT_KEYS = (
    "instance",
    "adapter",
    "fmu",
    "modules",
    "description",
    "parameter_groups",
    "record",
    "steps_after",
)
_TABLES = ("component", "parameters", "constant_inputs", "scenario_inputs", "osp_groups")


@dataclass(frozen=True)
class Component:
    """One component record (module docstring). Paths are absolute."""

    instance: str
    record_file: Path
    adapter: Path | None = None
    fmu: Path | None = None
    modules: tuple[Path, ...] = ()
    description: str = ""
    parameter_groups: tuple[str, ...] = ()
    own_parameters: Mapping[str, str] = field(default_factory=dict)
    constant_inputs: Mapping[str, str] = field(default_factory=dict)
    scenario_inputs: Mapping[str, str] = field(default_factory=dict)
    record: tuple[str, ...] = ()
    steps_after: tuple[str, ...] = ()
    osp_groups: Mapping[str, Any] = field(default_factory=dict)

    @property
    def model_identifier(self) -> str:
        """The adapter's class name (the build's convention: file stem = class name) or the
        prebuilt FMU's file stem."""
        return (self.adapter or self.fmu).stem

    @property
    def parameters(self) -> dict[str, str]:
        """FMU parameter -> physics key: the shared groups, then the component's own."""
        out: dict[str, str] = {}
        for g in self.parameter_groups:
            out.update(PARAMETER_GROUPS[g])
        out.update(self.own_parameters)
        return out

    @property
    def source(self) -> str:
        """The adapter relative to the package's source folder (``minerva2/Minerva2Hydrodynamics.py``),
        or its absolute path for a record outside it."""
        p = self.adapter or self.fmu
        try:
            return p.relative_to(SOURCE_DIR).as_posix()
        except ValueError:
            return str(p)


def _err(path, where, problem):
    return SystemFileError(path, where, problem)


def _strs(v, path, where) -> tuple[str, ...]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise _err(path, where, f"must be a list of strings, got {v!r}")
    return tuple(v)


def _table(raw, name, path) -> dict[str, str]:
    t = raw.get(name, {})
    if not isinstance(t, dict) or not all(isinstance(v, str) for v in t.values()):
        raise _err(path, f"[{name}]", "must be a table of strings")
    return dict(t)


def load_record(path: str | Path) -> Component:
    """Read and check one ``component.toml``; :class:`SystemFileError` naming the file and key."""
    path = Path(path).resolve()
    raw = tomlfile.read(path, _err, missing="component record not found", sections=_TABLES)
    c = raw.get("component")
    if not isinstance(c, dict):
        raise _err(path, "[component]", "missing")
    tomlfile.check_keys(c, _COMPONENT_KEYS, _err, path, "component")
    inst = c.get("instance")
    if not isinstance(inst, str) or not inst.isidentifier():
        raise _err(path, "[component] instance", f"must be a name (letters, digits, _), got {inst!r}")
    if ("adapter" in c) == ("fmu" in c):
        raise _err(path, "[component]", "needs exactly one of adapter = 'Model.py' or fmu = 'Model.fmu'")
    src = path.parent / c.get("adapter", c.get("fmu", ""))
    groups = _strs(c.get("parameter_groups", []), path, "[component] parameter_groups")
    for g in groups:
        if g not in PARAMETER_GROUPS:
            raise _err(path, "[component] parameter_groups", f"{g!r} is not one of {', '.join(PARAMETER_GROUPS)}")
    return Component(
        instance=inst,
        record_file=path,
        adapter=src if "adapter" in c else None,
        fmu=src if "fmu" in c else None,
        modules=tuple(path.parent / m for m in _strs(c.get("modules", []), path, "[component] modules")),
        description=str(c.get("description", "")),
        parameter_groups=groups,
        own_parameters=_table(raw, "parameters", path),
        constant_inputs=_table(raw, "constant_inputs", path),
        scenario_inputs=_table(raw, "scenario_inputs", path),
        record=_strs(c.get("record", []), path, "[component] record"),
        steps_after=_strs(c.get("steps_after", []), path, "[component] steps_after"),
        osp_groups=_osp_table(raw, path),
    )


def _osp_table(raw, path) -> dict[str, Any]:
    """The ``[osp_groups]`` table as written (checked against the FMU when it is written out,
    :func:`uvms_fmu.cosim.ospis.write_model_description`)."""
    t = raw.get("osp_groups", {})
    if not isinstance(t, dict) or not all(isinstance(v, list) for v in t.values()):
        raise _err(path, "[osp_groups]", "must be a table of name = [TYPE, MEMBERS] (uvms_fmu.cosim.ospis)")
    return dict(t)


@functools.lru_cache(maxsize=4)
def package_components(source_dir: Path = SOURCE_DIR) -> dict[str, Component]:
    """The package's records, instance name -> record, in the order of ``fmus/components.toml``
    (the recording order)."""
    index = Path(source_dir) / INDEX
    raw = tomlfile.read(index, _err, missing="the package's component index not found")
    out: dict[str, Component] = {}
    for folder in _strs(raw.get("components"), index, "components"):
        rec = load_record(Path(source_dir) / folder / RECORD_FILE)
        if rec.instance in out:
            raise _err(index, "components", f"instance {rec.instance!r} declared twice")
        out[rec.instance] = rec
    return out


def by_model_identifier(model_identifier: str) -> Component | None:
    """The package record of an FMU, by its model identifier (an SSD names FMUs, not records)."""
    return next((c for c in package_components().values() if c.model_identifier == model_identifier), None)


def settable_keys(records: Iterable[Component] | None = None) -> tuple[str, ...]:
    """The physics keys a scenario's ``[parameters]`` may set: those that reach an FMU, as a
    parameter (the records' parameter maps) or a constant input. The rest of the schema (the DH
    geometry, the thruster layout, drag points, joint limits) is built into the models."""
    recs = list(package_components().values()) if records is None else list(records)
    keys = {k for r in recs for k in r.parameters.values()} | {k for r in recs for k in r.constant_inputs}
    return tuple(sorted(keys))


def stepping_order(
    components: Sequence[str],
    records: Mapping[str, Component | None],
    connections: Iterable[tuple[str, str, str, str]],
    feedthrough: Mapping[str, bool] | None = None,
) -> list[str]:
    """The Gauss-Seidel stepping order of a system's components.

    A component with a record steps after the components its ``steps_after`` names (those
    present). A component without one steps after the components it reads from and before
    those that read from it, where that makes no cycle (edges are added in the system's order
    and one that would close a cycle is dropped): its inputs are then the values of the same
    communication point where the wiring allows. Among components free to step: those with
    a record first (in the package's order), then the others, direct-feedthrough ones
    (``feedthrough[name]``) first, in the system's declaration order. An
    algebraic loop (a cycle of direct-feedthrough outputs) is refused by the plan
    (:func:`uvms_fmu.cosim.plan.build_plan`) with the outputs named.
    """
    comps = list(components)
    ft = dict(feedthrough or {})
    pkg = list(package_components())
    rank = {c: (pkg.index(c) if records.get(c) is not None and c in pkg else len(pkg) + comps.index(c)) for c in comps}
    succ: dict[str, set[str]] = {c: set() for c in comps}

    def reaches(a: str, b: str) -> bool:
        seen, todo = set(), [a]
        while todo:
            n = todo.pop()
            if n == b:
                return True
            if n not in seen:
                seen.add(n)
                todo.extend(succ[n])
        return False

    def add(a: str, b: str) -> None:
        if a != b and b not in succ[a] and not reaches(b, a):
            succ[a].add(b)

    for c in comps:
        rec = records.get(c)
        if rec is not None:
            for a in rec.steps_after:
                if a in succ:
                    add(a, c)
    conns = [(fc, tc) for fc, _, tc, _ in connections if fc != tc]
    unknown = [c for c in comps if records.get(c) is None]
    for u in unknown:
        for fc, tc in conns:
            if tc == u:
                add(fc, u)
    for u in unknown:
        for fc, tc in conns:
            if fc == u:
                add(u, tc)
    indeg = {c: 0 for c in comps}
    for a in comps:
        for b in succ[a]:
            indeg[b] += 1
    order: list[str] = []
    ready = [c for c in comps if indeg[c] == 0]
    while ready:
        ready.sort(key=lambda c: (records.get(c) is None, records.get(c) is None and not ft.get(c, False), rank[c]))
        n = ready.pop(0)
        order.append(n)
        for b in succ[n]:
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
    return order


def records_of(spec, model_identifiers: Mapping[str, str]) -> dict[str, Component | None]:
    """The record of each component of a system: the one its system file names
    (``spec.records``, a user's TOML system), else the package's record of its FMU's model
    identifier when the instance name is the record's, else none."""
    given = getattr(spec, "records", None) or {}
    out: dict[str, Component | None] = {}
    for inst in spec.components:
        if inst in given:
            out[inst] = given[inst]
            continue
        rec = by_model_identifier(model_identifiers.get(inst, ""))
        out[inst] = rec if rec is not None and rec.instance == inst else None
    return out
