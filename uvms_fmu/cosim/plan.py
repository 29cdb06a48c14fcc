"""The static plan of a co-simulation, built from the FMUs' model descriptions alone.

No FMU is loaded or instantiated here: :func:`build_plan` reads each FMU's
``modelDescription.xml`` (FMPy's ``read_model_description``), checks the system (components,
connections, parameters, recorded names) and lays out

* the **variable graph**: connection output -> input, and, inside an FMU, input -> output for
  every direct-feedthrough output (ModelStructure ``dependencies``; absent attribute = all
  inputs, FMI 2.0 section 2.2.8);
* the **feedthrough order**: the feedthrough outputs that are read, topologically sorted, in
  *batches* (consecutive outputs of one FMU, evaluated with one fmi2SetReal/fmi2GetReal pair);
  a cycle is an algebraic loop (:class:`~uvms_fmu.errors.SystemDefinitionError`);
* the **value slots**: one float64 per variable read, per component ``[non-feedthrough
  reads][feedthrough reads by batch]``, so that every fmi2GetReal writes one contiguous block;
* the Gauss-Seidel stepping order and the batches each FMU's step affects.

:mod:`uvms_fmu.cosim.ops` compiles a plan into FMI calls; :mod:`uvms_fmu.cosim.master` runs
them.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

from uvms_fmu.errors import SystemDefinitionError
from uvms_fmu.cosim.ssp import SystemSpec

__all__ = ["ComponentInfo", "Plan", "build_plan", "split_name"]

#: a variable of one component: (component name, variable name)
VarKey = tuple[str, str]


class ComponentInfo:
    """One FMU of the system as its model description describes it (nothing loaded)."""

    def __init__(self, name: str, path: Path, index: int):
        from fmpy import read_model_description

        self.name, self.path, self.index = name, path, index
        if not path.is_file():
            raise SystemDefinitionError(f"component {name!r}: FMU file {path} not found")
        try:
            self.md = read_model_description(str(path), validate=False)
        except Exception as e:
            raise SystemDefinitionError(
                f"component {name!r}: cannot read the model description of {path}: {e}"
            ) from None
        if self.md.coSimulation is None:
            raise SystemDefinitionError(f"component {name!r}: {path} is not a Co-Simulation FMU")
        #: an FMI 3.0 FMU: its variables as scalars with addresses (uvms_fmu.cosim.fmi3view)
        self.fmi3 = str(self.md.fmiVersion).startswith("3")
        if self.fmi3:
            from uvms_fmu.cosim.fmi3view import scalar_view

            self.md = scalar_view(self.md, path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        # output name -> list of input names it depends on (direct feedthrough)
        self.deps: dict[str, list[str]] = {}
        for u in self.md.outputs:
            if u.dependencies is None:
                self.deps[u.variable.name] = list(self.inputs)
            else:
                self.deps[u.variable.name] = [d.name for d in u.dependencies if d.causality == "input"]

    def var(self, name: str, what: str) -> Any:
        v = self.vars.get(name)
        if v is None:
            close = difflib.get_close_matches(name, self.vars, n=3)
            hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
            raise SystemDefinitionError(
                f"{what}: component {self.name!r} ({self.path.name}) has no variable {name!r}{hint}"
            )
        return v

    def is_ft(self, out: str) -> bool:
        return bool(self.deps.get(out))

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference


def split_name(qname: str, comps: Mapping[str, ComponentInfo], what: str) -> tuple[ComponentInfo, str]:
    """``'comp.var'`` -> (component, variable name); a clear error naming ``what`` otherwise."""
    comp, _, var = qname.partition(".")
    if comp not in comps or not var:
        raise SystemDefinitionError(
            f"{what} {qname!r}: expected 'component.variable' with a component among {list(comps)}"
        )
    return comps[comp], var


@dataclass(frozen=True)
class Column:
    """A recorded column: its name and the (component, variable) slot it is read from (a
    connected input is read from its source)."""

    name: str
    comp: str
    var: str


@dataclass(frozen=True)
class Batch:
    """Consecutive feedthrough outputs of one component, evaluated together."""

    comp: str
    outputs: tuple[str, ...]


@dataclass
class Plan:
    """Everything the master needs that follows from the model descriptions (see the module
    docstring). Attributes are read-only by convention."""

    comps: dict[str, ComponentInfo]
    params: dict[str, dict[str, Any]]
    #: (comp, input) -> (comp, output) feeding it
    sources: dict[VarKey, VarKey]
    connections: list[tuple[str, str, str, str]]
    columns: list[Column]
    #: variables read from each component (connection sources and recorded names)
    reads: dict[str, list[str]]
    #: the read feedthrough outputs in evaluation (topological) order
    feedthrough_order: list[VarKey]
    batches: list[Batch]
    #: (comp, var) -> index in the value array
    slot: dict[VarKey, int]
    #: comp -> (first slot, count) of its non-feedthrough reads
    post: dict[str, tuple[int, int]]
    #: comp -> (first slot, count) of all its reads
    block: dict[str, tuple[int, int]]
    n_slots: int
    #: Gauss-Seidel stepping order
    order: list[ComponentInfo]
    #: comp -> the batches to re-evaluate after its step (Gauss-Seidel)
    affected: dict[str, list[Batch]] = field(default_factory=dict)

    @property
    def comp_list(self) -> list[ComponentInfo]:
        return list(self.comps.values())

    def check_slots(self, names: Sequence[str], what: str) -> list[int]:
        """Slots of qualified names that must be connected or recorded (``what`` names the
        option in the error)."""
        idx = []
        for q in names:
            c, v = split_name(q, self.comps, what)
            if (c.name, v) not in self.slot:
                raise SystemDefinitionError(f"{what} {q!r}: not a connected or recorded variable")
            idx.append(self.slot[(c.name, v)])
        return idx

    @property
    def connection_sources(self) -> list[str]:
        return list(dict.fromkeys(f"{fc}.{fv}" for (fc, fv, _, _) in self.connections))


def build_plan(
    system: SystemSpec,
    *,
    record: Iterable[str] = (),
    record_connections: bool = True,
    order: Optional[Sequence[str]] = None,
    parameter_overrides: Optional[Mapping[str, Any]] = None,
    base_dir: Optional[Union[str, Path]] = None,
) -> Plan:
    """The :class:`Plan` of ``system`` (arguments as in :class:`uvms_fmu.cosim.master.Master`).

    Raises:
        SystemDefinitionError: see :class:`~uvms_fmu.cosim.master.Master`.
    """
    base = (
        Path(base_dir)
        if base_dir is not None
        else (Path(system.base_dir) if system.base_dir is not None else Path.cwd())
    )
    comps: dict[str, ComponentInfo] = {}
    for i, (name, src) in enumerate(system.components.items()):
        if "." in name:
            raise SystemDefinitionError(f"component name {name!r} must not contain '.'")
        p = Path(src)
        comps[name] = ComponentInfo(name, p if p.is_absolute() else base / p, i)
    params = _collect_parameters(comps, system.parameters, parameter_overrides or {})
    sources, connections = _build_graph(comps, system.connections)
    columns, reads = _columns(comps, sources, connections, list(dict.fromkeys(record)), bool(record_connections))
    ft_order = _feedthrough_order(comps, sources, reads)
    batches: list[Batch] = []
    for c, o in ft_order:
        if batches and batches[-1].comp == c:
            batches[-1] = Batch(c, batches[-1].outputs + (o,))
        else:
            batches.append(Batch(c, (o,)))
    slot, post, block, n_slots = _slots(comps, reads, batches)
    plan = Plan(
        comps=comps,
        params=params,
        sources=sources,
        connections=connections,
        columns=columns,
        reads=reads,
        feedthrough_order=ft_order,
        batches=batches,
        slot=slot,
        post=post,
        block=block,
        n_slots=n_slots,
        order=_stepping_order(comps, order),
    )
    plan.affected = _affected(plan)
    return plan


def _collect_parameters(
    comps: Mapping[str, ComponentInfo], params: Mapping[str, Mapping[str, Any]], overrides: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {c: {} for c in comps}
    for comp, values in params.items():
        if comp not in comps:
            raise SystemDefinitionError(f"parameters given for unknown component {comp!r} (components: {list(comps)})")
        for var, value in values.items():
            out[comp][var] = typed_value(comps[comp], var, value, "system parameter")
    for qname, value in overrides.items():
        c, var = split_name(qname, comps, "parameter override")
        out[c.name][var] = typed_value(c, var, value, "parameter override")
    return out


def typed_value(c: ComponentInfo, var: str, value: Any, what: str) -> Any:
    """``value`` converted to the type of ``c.var`` (Real/Integer/Boolean/String), which must
    be settable (a parameter or an input)."""
    v = c.var(var, what)
    where = f"{what} {c.name}.{var} = {value!r}"
    if v.causality not in ("parameter", "input") and not (
        v.causality == "local" and v.variability in ("fixed", "tunable")
    ):
        raise SystemDefinitionError(
            f"{where}: variable has causality {v.causality!r}; only parameters (and inputs) can be set"
        )
    if v.type == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SystemDefinitionError(f"{where}: Real variable ({v.unit or 'no unit'}) needs a number")
        return float(value)
    if v.type == "Enumeration" and v.declaredType is not None and v.declaredType.items:
        # an item name ("torque") or its value; anything else names the items
        items = {it.name: int(it.value) for it in v.declaredType.items}
        listing = ", ".join(f"{k} = {n}" for n, k in items.items())
        if isinstance(value, str) and value in items:
            return items[value]
        if (
            not isinstance(value, bool)
            and isinstance(value, (int, float))
            and float(value) == int(value)
            and int(value) in items.values()
        ):
            return int(value)
        raise SystemDefinitionError(f"{where}: not an item of the Enumeration {v.declaredType.name} ({listing})")
    if v.type in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise SystemDefinitionError(f"{where}: {v.type} variable needs an integer")
        return int(value)
    if v.type == "Boolean":
        if not isinstance(value, (bool, int)) or value not in (0, 1):
            raise SystemDefinitionError(f"{where}: Boolean variable needs true/false")
        return bool(value)
    if v.type == "String":
        if not isinstance(value, str):
            raise SystemDefinitionError(f"{where}: String variable needs a string")
        return value
    raise SystemDefinitionError(f"{where}: variable type {v.type} not supported")


def _build_graph(comps: Mapping[str, ComponentInfo], connections: Sequence[tuple[str, str, str, str]]):
    sources: dict[VarKey, VarKey] = {}
    kept: list[tuple[str, str, str, str]] = []
    for fc, fv, tc, tv in connections:
        for comp in (fc, tc):
            if comp not in comps:
                raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: unknown component {comp!r}")
        a = comps[fc].var(fv, f"connection {fc}.{fv} -> {tc}.{tv}")
        b = comps[tc].var(tv, f"connection {fc}.{fv} -> {tc}.{tv}")
        if a.causality != "output":
            raise SystemDefinitionError(
                f"connection {fc}.{fv} -> {tc}.{tv}: start {fc}.{fv} has causality {a.causality!r}, not output"
            )
        if b.causality != "input":
            raise SystemDefinitionError(
                f"connection {fc}.{fv} -> {tc}.{tv}: end {tc}.{tv} has causality {b.causality!r}, not input"
            )
        if a.type != "Real" or b.type != "Real":
            raise SystemDefinitionError(
                f"connection {fc}.{fv} -> {tc}.{tv}: only Real connections are supported ({a.type} -> {b.type})"
            )
        if a.unit and b.unit and a.unit != b.unit:  # FMI 2.0: the unit is optional (pythonfmu 0.7 declares none)
            raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: unit {a.unit!r} does not match {b.unit!r}")
        if (tc, tv) in sources:
            raise SystemDefinitionError(
                f"input {tc}.{tv} is connected twice (from {'.'.join(sources[(tc, tv)])} and {fc}.{fv})"
            )
        sources[(tc, tv)] = (fc, fv)
        kept.append((fc, fv, tc, tv))
    return sources, kept


def _columns(comps, sources, connections, record_names: list[str], record_connections: bool):
    needed: dict[str, list[str]] = {c: [] for c in comps}  # vars read per comp
    for fc, fv, _, _ in connections:
        if fv not in needed[fc]:
            needed[fc].append(fv)
    columns: list[Column] = []
    if record_connections:
        for fc, fv in dict.fromkeys((fc, fv) for (fc, fv, _, _) in connections):
            columns.append(Column(f"{fc}.{fv}", fc, fv))
    for qname in record_names:
        c, var = split_name(qname, comps, "record")
        v = c.var(var, "record")
        if v.type != "Real":
            raise SystemDefinitionError(f"record {qname!r}: only Real variables can be recorded (type {v.type})")
        src = sources.get((c.name, var), (c.name, var))
        if src[1] not in needed[src[0]]:
            needed[src[0]].append(src[1])
        if qname not in [col.name for col in columns]:
            columns.append(Column(qname, src[0], src[1]))
    return columns, needed


def _feedthrough_order(comps, sources, needed) -> list[VarKey]:
    """The read feedthrough outputs, topologically sorted on the variable graph; among the
    ready ones, outputs of the component just evaluated first (longer batches), then by
    component order."""
    ft_nodes = [(c, v) for c in comps for v in needed[c] if comps[c].is_ft(v)]
    preds: dict[VarKey, set] = {n: set() for n in ft_nodes}
    for c, o in ft_nodes:
        for i in comps[c].deps[o]:
            src = sources.get((c, i))
            if src is not None and src in preds:
                preds[(c, o)].add(src)
    order: list[VarKey] = []
    remaining = dict(preds)
    while remaining:
        ready = [n for n, p in remaining.items() if not (p & remaining.keys())]
        if not ready:
            raise SystemDefinitionError(
                "algebraic loop through the direct-feedthrough outputs "
                + ", ".join(f"{c}.{v}" for c, v in remaining)
                + " (use an FMU without feedthrough on the loop)"
            )
        last = order[-1][0] if order else None
        ready.sort(key=lambda n: (n[0] != last, comps[n[0]].index))
        n = ready[0]
        order.append(n)
        del remaining[n]
    return order


def _slots(comps, needed, batches: list[Batch]):
    slot: dict[VarKey, int] = {}
    post: dict[str, tuple[int, int]] = {}
    block: dict[str, tuple[int, int]] = {}
    k = 0
    for c in comps:
        start = k
        for v in needed[c]:
            if not comps[c].is_ft(v):
                slot[(c, v)] = k
                k += 1
        post[c] = (start, k - start)
        for b in batches:
            if b.comp == c:
                for v in b.outputs:
                    slot[(c, v)] = k
                    k += 1
        block[c] = (start, k - start)
    return slot, post, block, k


def _stepping_order(comps: Mapping[str, ComponentInfo], order: Optional[Sequence[str]]) -> list[ComponentInfo]:
    if order is None:
        return list(comps.values())
    order = list(order)
    if sorted(order) != sorted(comps):
        raise SystemDefinitionError(f"order {order} must list every component exactly once ({list(comps)})")
    return [comps[n] for n in order]


def _affected(plan: Plan) -> dict[str, list[Batch]]:
    """Gauss-Seidel: the batches to re-evaluate after each component's step (its own and those
    reached from its outputs through the feedthrough chain), in feedthrough order."""
    out: dict[str, list[Batch]] = {}
    for c in plan.comp_list:
        hit: set[int] = set()
        changed = {(c.name, v) for v in plan.reads[c.name]}
        for bi, b in enumerate(plan.batches):
            deps = {i for o in b.outputs for i in plan.comps[b.comp].deps[o]}
            srcs = {plan.sources.get((b.comp, i)) for i in deps}
            if b.comp == c.name or srcs & changed:
                hit.add(bi)
                changed |= {(b.comp, o) for o in b.outputs}
        out[c.name] = [plan.batches[bi] for bi in sorted(hit)]
    return out
