"""Fixed-step lockstep co-simulation master for FMI 2.0 CS FMUs, on FMPy.

Usage::

    from uvms_fmu.cosim.master import simulate, IterationOptions
    res = simulate(spec, stop_time=10.0, step=0.01, ordering="gauss-seidel",
                   record=["vehicle.nu.u"], progress=False)
    res["time"], res["mass1.x"]            # numpy structured array, one row per point

Semantics (``t_k = start_time + k*step``; all values in the FMUs' units, SI here):

* **Initialisation**: every FMU is instantiated, ``fmi2SetupExperiment``, parameters are set
  (system parameters, then ``parameter_overrides``; typed Real/Integer/Boolean/String from the
  model description), ``fmi2EnterInitializationMode`` / ``fmi2ExitInitializationMode``; then
  the outputs are read and propagated to the connected inputs, resolving direct-feedthrough
  outputs (below; not in ``'jacobi-delayed'``, which copies them as read, like libcosim and
  ecos).
* **Feedthrough resolution**: an output whose ModelStructure ``dependencies`` name inputs of
  its FMU (absent attribute = all inputs, FMI 2.0 section 2.2.8) is *feedthrough*. At a
  communication point these outputs are evaluated in topological order of the variable
  graph (connection output -> input, dependency input -> output): set the FMU's inputs it
  depends on, get the outputs. A cycle is an algebraic loop and raises
  :class:`~uvms_fmu.errors.SystemDefinitionError`.
* ``'gauss-seidel'``: FMUs step one after another (``order``, default the system's component
  order); before its step an FMU's inputs are set from the latest values; after it, its
  outputs are read and propagated through the feedthrough outputs they reach, so FMUs later
  in the order see the new values.
* ``'jacobi'``: every FMU steps with inputs from ``t_k``; then all outputs are read and the
  feedthrough outputs are resolved at ``t_{k+1}``.
* ``'jacobi-delayed'``: the libcosim/ecos fixed-step semantics: every FMU, feedthrough ones
  included, steps with the inputs set at ``t_k``; then all outputs are read and copied to the
  connected inputs; no resolution, so each feedthrough hop adds one step of delay. At
  initialisation, too, the outputs read after ``fmi2ExitInitializationMode`` are copied as they
  are (a feedthrough FMU's outputs then follow its start inputs), as those engines do.
* **Iterated** (``ordering='jacobi', iterate=IterationOptions(...)``): each macro step is a Jacobi step repeated
  with every FMU rolled back (``fmi2GetFMUstate``/``fmi2SetFMUstate``) and its inputs held at
  the mean of start and latest end-of-step values (``hold='mean'``, default) or at the
  latest end-of-step values (``hold='end'``), until every checked variable changes by at most
  ``abs_tol + rel_tol*|value|`` between two iterations;
  :class:`~uvms_fmu.errors.IterationNotConvergedError` after ``max_iter`` iterations.

Recording: every connection source (``'comp.var'``; unless ``record_connections=False``)
plus the ``record`` names, at every communication point (every ``record_every``-th one, the
first and last always; a connected input equals its source). Rows are kept in memory and
returned, or, with ``sink=`` a :class:`uvms_fmu.cosim.results.ResultWriter`, streamed to a file in
chunks (memory bounded whatever the run length; written under a temporary name, renamed when
complete, kept as ``results.partial.*`` with the time reached otherwise). An FMU error status stops the run
with :class:`~uvms_fmu.errors.CoSimulationError` naming the instance, the variable of the
FMU's log message and the time, with the rows recorded so far attached (and written to
``output_csv`` when given). Instances are terminated and freed in all cases.

The per-step loop calls FMPy's ctypes functions of the shared library directly
(``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``) on pre-built value-reference arrays and
value buffers (outputs are read straight into one float64 array; inputs are gathered with
``numpy.take(..., out=...)``), so it allocates nothing per call.
"""
from __future__ import annotations

import ctypes
import difflib
import logging
import math
import os
import re
import shutil
import sys
import tempfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, Mapping, Optional, Sequence, Union

import numpy as np

from uvms_fmu.errors import (CoSimulationError, InitializationError, IterationNotConvergedError,
                     ResourceLimitError, RunInterrupted, SystemDefinitionError)
from uvms_fmu.cosim.results import csv_header
from uvms_fmu.cosim.ssp import SystemSpec, read_ssd

__all__ = ["simulate", "Master", "IterationOptions", "to_csv", "ORDERINGS", "INITIALIZATIONS"]

log = logging.getLogger(__name__)

Ordering = Literal["gauss-seidel", "jacobi", "jacobi-delayed"]
ORDERINGS: tuple[str, ...] = ("gauss-seidel", "jacobi", "jacobi-delayed")
#: how the initial values reach the connected inputs before the first step:
#: ``'resolved'`` the FMUs' calculated outputs are propagated in initialisation mode (two passes)
#: and the feedthrough outputs resolved at t_0 (libcosim's initialisation); ``'as-read'`` the
#: outputs read after fmi2ExitInitializationMode are copied as they are, with no exchange in
#: initialisation mode and no resolution (ecos's)
INITIALIZATIONS: tuple[str, ...] = ("resolved", "as-read")
_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


@dataclass(frozen=True)
class IterationOptions:
    """Fixed-point iteration of each macro step (see the module docstring).

    Attributes:
        rel_tol, abs_tol: converged when ``|x_j - x_{j-1}| <= abs_tol + rel_tol*|x_j|`` for
            every checked variable (``abs_tol`` in the variable's unit).
        max_iter: maximum number of step evaluations per macro step (>= 2).
        vars: qualified names (``'mass1.x'``) of the exchanged outputs to check; ``None`` =
            every connection source.
        hold: input held over the step: ``'mean'`` (default: mean of the start and the
            latest end-of-step value, trapezoidal, second order) or ``'end'`` (latest
            end-of-step value, the classical implicit scheme, first order). Measured on the
            toy two-mass system at h = 1 ms: max position error 1.9e-5 m ('mean'), 7.4e-3 m
            ('end'), 7.6e-3 m (non-iterated Jacobi).
    """

    rel_tol: float = 1e-8
    abs_tol: float = 1e-10
    max_iter: int = 20
    vars: Optional[tuple[str, ...]] = None
    hold: Literal["end", "mean"] = "mean"

    def __post_init__(self) -> None:
        if self.max_iter < 2:
            raise ValueError(f"IterationOptions.max_iter = {self.max_iter} must be >= 2")
        if not (self.rel_tol >= 0 and self.abs_tol >= 0) or self.rel_tol + self.abs_tol == 0:
            raise ValueError(f"IterationOptions tolerances rel_tol = {self.rel_tol}, abs_tol = "
                             f"{self.abs_tol} must be >= 0 and not both 0")
        if self.hold not in ("end", "mean"):
            raise ValueError(f"IterationOptions.hold = {self.hold!r} not 'end' or 'mean'")


class _Fail(Exception):
    """Internal: an FMI call of component ``idx`` returned ``status`` > warning."""

    def __init__(self, idx: int, function: str, status: int, t: float):
        self.idx, self.function, self.status, self.t = idx, function, status, t


_c_double_p = ctypes.POINTER(ctypes.c_double)
#: FMU objects (and their callbacks) of instances abandoned after fmi2Fatal
_ABANDONED: list = []
#: every logger callback structure registered with FMPy's logger proxy (see _logger_callbacks)
_KEPT_CALLBACKS: list = []


class _Comp:
    """One FMU instance: model description, FMPy object, raw functions."""

    def __init__(self, name: str, path: Path, index: int):
        from fmpy import read_model_description

        self.name, self.path, self.index = name, path, index
        if not path.is_file():
            raise SystemDefinitionError(f"component {name!r}: FMU file {path} not found")
        try:
            self.md = read_model_description(str(path), validate=False)
        except Exception as e:
            raise SystemDefinitionError(f"component {name!r}: cannot read the model "
                                        f"description of {path}: {e}") from None
        if self.md.coSimulation is None:
            raise SystemDefinitionError(f"component {name!r}: {path} is not a "
                                        "Co-Simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        # output name -> list of input names it depends on (direct feedthrough)
        self.deps: dict[str, list[str]] = {}
        for u in self.md.outputs:
            if u.dependencies is None:
                self.deps[u.variable.name] = list(self.inputs)
            else:
                self.deps[u.variable.name] = [d.name for d in u.dependencies
                                              if d.causality == "input"]
        self.fmu: Any = None
        self.component: Any = None
        self.state: Any = None          # fmi2FMUstate of the iterated mode
        self.initialized = False
        self.fatal = False

    def var(self, name: str, what: str) -> Any:
        v = self.vars.get(name)
        if v is None:
            close = difflib.get_close_matches(name, self.vars, n=3)
            hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
            raise SystemDefinitionError(f"{what}: component {self.name!r} ({self.path.name}) "
                                        f"has no variable {name!r}{hint}")
        return v

    def is_ft(self, out: str) -> bool:
        return bool(self.deps.get(out))


def _split(qname: str, comps: Mapping[str, _Comp], what: str) -> tuple[_Comp, str]:
    comp, _, var = qname.partition(".")
    if comp not in comps or not var:
        raise SystemDefinitionError(f"{what} {qname!r}: expected 'component.variable' with a "
                                    f"component among {list(comps)}")
    return comps[comp], var


def _available_memory() -> Optional[int]:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or ``None``."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def to_csv(results: np.ndarray, path: Union[str, Path]) -> Path:
    """Write a results array (structured, ``'time'`` first) as CSV with a header row."""
    path = Path(path)
    names = results.dtype.names or ()
    data = np.column_stack([results[n] for n in names]) if len(results) else \
        np.zeros((0, len(names)))
    np.savetxt(path, data, delimiter=",", header=csv_header(names), comments="", fmt="%.17g")
    return path


class Master:
    """Lockstep master for one system. Build once, :meth:`run` any number of times.

    Args:
        system: a :class:`~uvms_fmu.cosim.ssp.SystemSpec` or a path to an SSD/SSP file or folder.
        ordering: ``'gauss-seidel'``, ``'jacobi'`` or ``'jacobi-delayed'``.
        order: Gauss-Seidel stepping order (instance names); default: component order.
        record: extra variables to record, qualified (``'vehicle.nu.u'``).
        record_connections: also record every connection source (default ``True``, the
            historical behaviour); ``False`` records only ``record``.
        iterate: :class:`IterationOptions` for the iterated mode (Jacobi-based), or ``None``.
        parameter_overrides: ``{'comp.var': value}`` applied after the system's parameters.
        base_dir: folder relative FMU sources resolve against (default ``system.base_dir``,
            else the current directory).
        logging_on: ``loggingOn`` passed to fmi2Instantiate. Default ``True``: pythonfmu FMUs
            drop every log message (errors included) when it is off, and the master needs
            them to name the failing variable. Messages go to a bounded per-instance buffer
            and to the ``uvms_fmu.cosim.master`` Python logger (DEBUG for ok, WARNING, ERROR).

    Raises:
        SystemDefinitionError: unknown component/variable, connection from a non-output or to
            a non-input, an input fed twice, non-Real connections, algebraic loops.
    """

    def __init__(
        self,
        system: Union[SystemSpec, str, Path],
        *,
        ordering: Ordering = "gauss-seidel",
        order: Optional[Sequence[str]] = None,
        record: Iterable[str] = (),
        iterate: Optional[IterationOptions] = None,
        parameter_overrides: Optional[Mapping[str, Any]] = None,
        base_dir: Optional[Union[str, Path]] = None,
        logging_on: bool = True,
        record_connections: bool = True,
        initialization: str = "resolved",
    ):
        if not isinstance(system, SystemSpec):
            system = read_ssd(system)
        if ordering not in ORDERINGS:
            raise ValueError(f"ordering {ordering!r} not one of {ORDERINGS}")
        if iterate is not None and ordering != "jacobi":
            raise ValueError(f"iterate needs ordering='jacobi' (the iterated step is a "
                             f"repeated Jacobi step), got ordering={ordering!r}")
        if initialization not in INITIALIZATIONS:
            raise ValueError(f"initialization {initialization!r} not one of {INITIALIZATIONS}")
        self.system = system
        self.ordering = ordering
        self.initialization = initialization
        self.iterate = iterate
        self.logging_on = logging_on
        base = Path(base_dir) if base_dir is not None else (
            Path(system.base_dir) if system.base_dir is not None else Path.cwd())
        self.comps: dict[str, _Comp] = {}
        for i, (name, src) in enumerate(system.components.items()):
            if "." in name:
                raise SystemDefinitionError(f"component name {name!r} must not contain '.'")
            p = Path(src)
            self.comps[name] = _Comp(name, p if p.is_absolute() else base / p, i)
        self.comp_list = list(self.comps.values())
        self._params = self._collect_parameters(system.parameters, parameter_overrides or {})
        self._build_graph(system.connections)
        self._record_names = list(dict.fromkeys(record))
        self._record_connections = bool(record_connections)
        self._build_layout()
        self.order = self._stepping_order(order)
        self._messages: dict[str, deque] = {c.name: deque(maxlen=100) for c in self.comp_list}
        self._extract_dirs: list[str] = []

    # ---------------------------------------------------------------------------------------
    # static analysis
    # ---------------------------------------------------------------------------------------
    def _collect_parameters(self, params: Mapping[str, Mapping[str, Any]],
                            overrides: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {c: {} for c in self.comps}
        for comp, values in params.items():
            if comp not in self.comps:
                raise SystemDefinitionError(f"parameters given for unknown component {comp!r} "
                                            f"(components: {list(self.comps)})")
            for var, value in values.items():
                out[comp][var] = self._typed(self.comps[comp], var, value, "system parameter")
        for qname, value in overrides.items():
            c, var = _split(qname, self.comps, "parameter override")
            out[c.name][var] = self._typed(c, var, value, "parameter override")
        return out

    @staticmethod
    def _typed(c: _Comp, var: str, value: Any, what: str) -> Any:
        v = c.var(var, what)
        where = f"{what} {c.name}.{var} = {value!r}"
        if v.causality not in ("parameter", "input") and not (
                v.causality == "local" and v.variability in ("fixed", "tunable")):
            raise SystemDefinitionError(f"{where}: variable has causality {v.causality!r}; "
                                        "only parameters (and inputs) can be set")
        if v.type == "Real":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SystemDefinitionError(f"{where}: Real variable ({v.unit or 'no unit'}) "
                                            "needs a number")
            return float(value)
        if v.type == "Enumeration" and v.declaredType is not None and v.declaredType.items:
            # an item name ("torque") or its value; anything else names the items
            items = {it.name: int(it.value) for it in v.declaredType.items}
            listing = ", ".join(f"{k} = {n}" for n, k in items.items())
            if isinstance(value, str) and value in items:
                return items[value]
            if not isinstance(value, bool) and isinstance(value, (int, float)) and \
                    float(value) == int(value) and int(value) in items.values():
                return int(value)
            raise SystemDefinitionError(f"{where}: not an item of the Enumeration "
                                        f"{v.declaredType.name} ({listing})")
        if v.type in ("Integer", "Enumeration"):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    float(value) != int(value):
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

    def _build_graph(self, connections: Sequence[tuple[str, str, str, str]]) -> None:
        self.sources: dict[tuple[str, str], tuple[str, str]] = {}   # (comp,in) -> (comp,out)
        self.connections = []
        for (fc, fv, tc, tv) in connections:
            for comp in (fc, tc):
                if comp not in self.comps:
                    raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: unknown "
                                                f"component {comp!r}")
            a = self.comps[fc].var(fv, f"connection {fc}.{fv} -> {tc}.{tv}")
            b = self.comps[tc].var(tv, f"connection {fc}.{fv} -> {tc}.{tv}")
            if a.causality != "output":
                raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: start "
                                            f"{fc}.{fv} has causality {a.causality!r}, not output")
            if b.causality != "input":
                raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: end "
                                            f"{tc}.{tv} has causality {b.causality!r}, not input")
            if a.type != "Real" or b.type != "Real":
                raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: only Real "
                                            f"connections are supported ({a.type} -> {b.type})")
            if a.unit != b.unit:
                raise SystemDefinitionError(f"connection {fc}.{fv} -> {tc}.{tv}: unit "
                                            f"{a.unit!r} does not match {b.unit!r}")
            if (tc, tv) in self.sources:
                raise SystemDefinitionError(f"input {tc}.{tv} is connected twice (from "
                                            f"{'.'.join(self.sources[(tc, tv)])} and {fc}.{fv})")
            self.sources[(tc, tv)] = (fc, fv)
            self.connections.append((fc, fv, tc, tv))

    def _build_layout(self) -> None:
        """Slots in the value array, feedthrough plan, recorded columns."""
        needed: dict[str, list[str]] = {c: [] for c in self.comps}   # vars read per comp
        for (fc, fv, _, _) in self.connections:
            if fv not in needed[fc]:
                needed[fc].append(fv)
        self.columns: list[tuple[str, str, str]] = []   # (column name, comp, var to read)
        if self._record_connections:
            for (fc, fv) in dict.fromkeys((fc, fv) for (fc, fv, _, _) in self.connections):
                self.columns.append((f"{fc}.{fv}", fc, fv))
        for qname in self._record_names:
            c, var = _split(qname, self.comps, "record")
            v = c.var(var, "record")
            if v.type != "Real":
                raise SystemDefinitionError(f"record {qname!r}: only Real variables can be "
                                            f"recorded (type {v.type})")
            src = self.sources.get((c.name, var), (c.name, var))
            if src[1] not in needed[src[0]]:
                needed[src[0]].append(src[1])
            if qname not in [col[0] for col in self.columns]:
                self.columns.append((qname, src[0], src[1]))

        # feedthrough outputs that are needed, topologically sorted (variable graph)
        ft_nodes = [(c, v) for c in self.comps for v in needed[c]
                    if self.comps[c].is_ft(v)]
        preds: dict[tuple[str, str], set] = {n: set() for n in ft_nodes}
        for (c, o) in ft_nodes:
            for i in self.comps[c].deps[o]:
                src = self.sources.get((c, i))
                if src is not None and src in preds:
                    preds[(c, o)].add(src)
        order: list[tuple[str, str]] = []
        remaining = dict(preds)
        while remaining:
            ready = [n for n, p in remaining.items() if not (p & remaining.keys())]
            if not ready:
                raise SystemDefinitionError(
                    "algebraic loop through the direct-feedthrough outputs "
                    + ", ".join(f"{c}.{v}" for c, v in remaining)
                    + " (use an FMU without feedthrough on the loop)")
            last = order[-1][0] if order else None
            ready.sort(key=lambda n: (n[0] != last, self.comps[n[0]].index))
            n = ready[0]
            order.append(n)
            del remaining[n]
        # batches: consecutive feedthrough outputs of the same component
        batches: list[tuple[str, list[str]]] = []
        for (c, o) in order:
            if batches and batches[-1][0] == c:
                batches[-1][1].append(o)
            else:
                batches.append((c, [o]))
        self.batches = batches

        # slot layout: per component [non-feedthrough reads][feedthrough reads by batch]
        self.slot: dict[tuple[str, str], int] = {}
        self.post: dict[str, tuple[int, int]] = {}     # comp -> (start, n) non-FT block
        self.block: dict[str, tuple[int, int]] = {}    # comp -> (start, n) all reads
        k = 0
        for c in self.comps:
            start = k
            for v in needed[c]:
                if not self.comps[c].is_ft(v):
                    self.slot[(c, v)] = k
                    k += 1
            self.post[c] = (start, k - start)
            for (bc, outs) in batches:
                if bc == c:
                    for v in outs:
                        self.slot[(c, v)] = k
                        k += 1
            self.block[c] = (start, k - start)
        self.n_slots = k
        self.reads = needed

    def _stepping_order(self, order: Optional[Sequence[str]]) -> list[_Comp]:
        if order is None:
            return list(self.comp_list)
        order = list(order)
        if sorted(order) != sorted(self.comps):
            raise SystemDefinitionError(f"order {order} must list every component exactly once "
                                        f"({list(self.comps)})")
        return [self.comps[n] for n in order]

    # ---------------------------------------------------------------------------------------
    # FMI plumbing
    # ---------------------------------------------------------------------------------------
    def _logger_callbacks(self) -> Any:
        from fmpy.fmi2 import (fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
        from fmpy import calloc, free

        messages = self._messages

        def logger(env, instance_name, status, category, message):  # noqa: ANN001
            name = instance_name.decode("utf-8", "replace") if instance_name else "?"
            text = message.decode("utf-8", "replace") if message else ""
            cat = category.decode("utf-8", "replace") if category else ""
            messages.setdefault(name, deque(maxlen=100)).append((status, cat, text))
            level = logging.ERROR if status > 1 else logging.WARNING if status == 1 else \
                logging.DEBUG
            log.log(level, "[%s] %s (%s): %s", name, _STATUS[status] if 0 <= status < 6
                    else status, cat, text)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception as e:  # pragma: no cover - formatting proxy is optional
            log.warning("FMPy logger proxy unavailable (%s); FMU messages are unformatted", e)
        # FMPy's proxy keeps the last registered logger in one process-wide slot, which every
        # FMU using FMPy's default callbacks also calls: a logger freed with its Master would
        # leave that slot dangling (a crash at the next FMU message), so it is kept for good
        _KEPT_CALLBACKS.append(cb)
        return cb

    def _instantiate(self, start_time: float, stop_time: float) -> None:
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        self._callbacks = self._logger_callbacks()
        unzipped: dict[Path, str] = {}
        for c in self.comp_list:
            key = c.path.resolve()
            if key not in unzipped:
                d = tempfile.mkdtemp(prefix=f"uvms_{c.path.stem}_")
                self._extract_dirs.append(d)
                unzipped[key] = extract(str(c.path), unzipdir=d)
            try:
                c.fmu = FMU2Slave(guid=c.md.guid, unzipDirectory=unzipped[key],
                                  modelIdentifier=c.md.coSimulation.modelIdentifier,
                                  instanceName=c.name)
            except Exception as e:
                from fmpy import platform
                text = " ".join(str(e).split()) or type(e).__name__
                raise SystemDefinitionError(
                    f"component {c.name!r}: FMU {c.path} cannot be loaded on {platform} "
                    f"(binaries/{platform}/{c.md.coSimulation.modelIdentifier}.so): "
                    f"{text}") from None
        for c in self.comp_list:
            self._call(c, "instantiate", start_time, lambda: c.fmu.instantiate(
                callbacks=self._callbacks, loggingOn=self.logging_on))
            c.component = c.fmu.component
            self._call(c, "fmi2SetupExperiment", start_time,
                       lambda: c.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))
            params = self._params[c.name]
            for typ, setter in (("Real", c.fmu.setReal), ("Integer", c.fmu.setInteger),
                                ("Boolean", c.fmu.setBoolean), ("String", c.fmu.setString)):
                items = [(n, v) for n, v in params.items() if c.vars[n].type == typ or
                         (typ == "Integer" and c.vars[n].type == "Enumeration")]
                if items:
                    vrs = [c.vars[n].valueReference for n, _ in items]
                    vals = [v for _, v in items]
                    self._call(c, f"fmi2Set{typ}", start_time, lambda: setter(vrs, vals))
        for c in self.comp_list:
            self._call(c, "fmi2EnterInitializationMode", start_time,
                       c.fmu.enterInitializationMode)

    def _exit_initialization(self, start_time: float) -> None:
        for c in self.comp_list:
            self._call(c, "fmi2ExitInitializationMode", start_time,
                       c.fmu.exitInitializationMode)
            c.initialized = True

    def _call(self, c: _Comp, function: str, t: float, f: Any) -> Any:
        """Run an FMPy high-level call, mapping its failure to :class:`_Fail`."""
        from fmpy.fmi1 import FMICallException

        try:
            return f()
        except FMICallException as e:
            raise _Fail(c.index, function, e.status, t) from None
        except Exception as e:
            self._messages[c.name].append((4, "master", f"{type(e).__name__}: {e}"))
            raise _Fail(c.index, function, 4, t) from None

    def _free_all(self) -> None:
        """Terminate and free every instance. An instance that returned fmi2Fatal is not
        called again (FMI 2.0 section 2.1.3 forbids it; pythonfmu 0.7.0 crashes in
        fmi2FreeInstance after a fatal error): it is kept alive in ``_ABANDONED``."""
        for c in self.comp_list:
            if c.fmu is None:
                continue
            try:
                if c.state is not None and not c.fatal:
                    c.fmu.freeFMUstate(c.state)
            except Exception:
                pass
            c.state = None
            if c.component is not None and c.fatal:
                log.warning("%s: not freed after fmi2Fatal (no FMI call is allowed after it)",
                            c.name)
                _ABANDONED.append((c.fmu, self._callbacks))
            elif c.component is not None:
                if c.initialized:
                    try:
                        c.fmu.terminate()
                    except Exception as e:
                        log.warning("%s: fmi2Terminate failed: %s", c.name, e)
                try:
                    c.fmu.freeInstance()
                except Exception as e:
                    log.warning("%s: fmi2FreeInstance failed: %s", c.name, e)
            c.fmu = c.component = None
            c.initialized = False
            c.fatal = False
        for d in self._extract_dirs:
            shutil.rmtree(d, ignore_errors=True)
        self._extract_dirs.clear()

    # ---------------------------------------------------------------------------------------
    # operation lists (pre-built, allocation-free execution)
    # ---------------------------------------------------------------------------------------
    def _prepare_ops(self) -> None:
        vals = self.vals
        base = vals.ctypes.data
        comps = self.comps

        def get_op(c: _Comp, start: int, n: int) -> tuple:
            names = [v for v in self.reads[c.name] if self.slot[(c.name, v)] >= start
                     and self.slot[(c.name, v)] < start + n]
            names.sort(key=lambda v: self.slot[(c.name, v)])
            vr = (ctypes.c_uint * n)(*[c.vars[v].valueReference for v in names])
            ptr = ctypes.cast(base + 8 * start, _c_double_p)
            return (2, c.index, c.fmu.dll.fmi2GetReal, c.component, vr, n, ptr, None, None)

        def set_op(c: _Comp, inputs: list[str], src: np.ndarray) -> Optional[tuple]:
            inputs = [i for i in inputs if (c.name, i) in self.sources]
            if not inputs:
                return None
            n = len(inputs)
            vr = (ctypes.c_uint * n)(*[c.vars[i].valueReference for i in inputs])
            idx = np.array([self.slot[self.sources[(c.name, i)]] for i in inputs],
                           dtype=np.intp)
            if np.all(np.diff(idx) == 1):
                # sources contiguous in the value array: pass a pointer into it (no copy)
                ptr = ctypes.cast(src.ctypes.data + 8 * int(idx[0]), _c_double_p)
                return (3, c.index, c.fmu.dll.fmi2SetReal, c.component, vr, n, ptr, None,
                        (src, idx))
            buf = (ctypes.c_double * n)()
            buf_np = np.frombuffer(buf, dtype=np.float64)
            return (0, c.index, c.fmu.dll.fmi2SetReal, c.component, vr, n, buf, buf_np,
                    (src, idx))

        def step_op(c: _Comp) -> tuple:
            return (1, c.index, c.fmu.dll.fmi2DoStep, c.component, None, 0, None, None, None)

        def gets_post(c: _Comp) -> list:
            s, n = self.post[c.name]
            return [get_op(c, s, n)] if n else []

        def gets_all(c: _Comp) -> list:
            s, n = self.block[c.name]
            return [get_op(c, s, n)] if n else []

        def plan(batches: Sequence[tuple[str, list[str]]], src: np.ndarray) -> list:
            ops = []
            for (cn, outs) in batches:
                c = comps[cn]
                deps = list(dict.fromkeys(i for o in outs for i in c.deps[o]))
                op = set_op(c, deps, src)
                if op:
                    ops.append(op)
                s = self.slot[(cn, outs[0])]
                ops.append(get_op(c, s, len(outs)))
            return ops

        def set_all(c: _Comp, src: np.ndarray) -> list:
            op = set_op(c, c.inputs, src)
            return [op] if op else []

        full_plan = plan(self.batches, vals)
        # every ordering resolves the feedthrough outputs at t_0: the FMUs compute their
        # calculated outputs in initialisation mode (FMI 2.0 section 3.2.3), and libcosim and
        # ecos propagate them there before the first step
        self.init_ops = [op for c in self.comp_list for op in gets_all(c)]
        self.init_mode_ops = []
        if self.initialization == "resolved":
            self.init_ops += full_plan
            one_pass = [op for c in self.comp_list for op in gets_all(c)] + \
                [op for c in self.comp_list for op in set_all(c, vals)]
            self.init_mode_ops = one_pass + one_pass

        # Gauss-Seidel: batches affected by each component's step
        affected: dict[str, list] = {}
        for c in self.comp_list:
            hit: set[int] = set()
            changed = {(c.name, v) for v in self.reads[c.name]}
            for bi, (cn, outs) in enumerate(self.batches):
                deps = {i for o in outs for i in comps[cn].deps[o]}
                srcs = {self.sources.get((cn, i)) for i in deps}
                if cn == c.name or srcs & changed:
                    hit.add(bi)
                    changed |= {(cn, o) for o in outs}
            affected[c.name] = [self.batches[bi] for bi in sorted(hit)]

        if self.ordering == "gauss-seidel":
            ops: list = []
            for c in self.order:
                ops += set_all(c, vals) + [step_op(c)] + gets_post(c) + \
                    plan(affected[c.name], vals)
            self.step_ops = ops
        elif self.ordering == "jacobi":
            self.step_ops = [op for c in self.comp_list for op in set_all(c, vals)] + \
                [step_op(c) for c in self.comp_list] + \
                [op for c in self.comp_list for op in gets_post(c)] + full_plan
        else:  # jacobi-delayed
            self.step_ops = [op for c in self.comp_list for op in set_all(c, vals)] + \
                [step_op(c) for c in self.comp_list] + \
                [op for c in self.comp_list for op in gets_all(c)]
        self.step_ops = self._drop_redundant_sets(self.init_ops, self.step_ops)
        if self.iterate is not None:
            src = self.mix if self.iterate.hold == "mean" else vals
            # first evaluation: inputs from t_k (vals); later ones: from src
            tail = [step_op(c) for c in self.comp_list] + \
                [op for c in self.comp_list for op in gets_post(c)] + full_plan
            self.iter_first = [op for c in self.comp_list for op in set_all(c, vals)] + tail
            self.iter_next = [op for c in self.comp_list for op in set_all(c, src)] + tail
            if self.iterate.vars is None:
                names = list(dict.fromkeys(f"{fc}.{fv}" for (fc, fv, _, _) in self.connections))
            else:
                names = list(self.iterate.vars)
            idx = []
            for q in names:
                c, v = _split(q, self.comps, "IterationOptions.vars")
                if (c.name, v) not in self.slot:
                    raise SystemDefinitionError(f"IterationOptions.vars {q!r}: not a connected "
                                                "or recorded variable")
                idx.append(self.slot[(c.name, v)])
            self._check_names = names
            self._check_idx = np.array(idx, dtype=np.intp)

    def _drop_redundant_sets(self, init_ops: list, step_ops: list) -> list:
        """Remove fmi2SetReal ops whose inputs already hold the current source values.

        An input is *fresh* after a set op and stale once its source slot is read again. The
        cyclic step list is simulated from the state after ``init_ops`` and then from its own
        end state (the steady state); a set op is dropped only when redundant in both.
        """
        def written(op: tuple) -> set:
            ptr_start = (ctypes.cast(op[6], ctypes.c_void_p).value - self.vals.ctypes.data) // 8
            return set(range(ptr_start, ptr_start + op[5]))

        def run(ops: list, fresh: set, mark: Optional[list]) -> set:
            fresh = set(fresh)
            for j, op in enumerate(ops):
                if op[0] in (0, 3):
                    vr_keys = {(op[1], vr) for vr in op[4]}
                    if mark is not None and vr_keys <= fresh:
                        mark[j] = True
                    fresh |= vr_keys
                elif op[0] == 2:
                    w = written(op)
                    fresh = {key for key in fresh if self._src_slot[key] not in w}
            return fresh

        self._src_slot = {}
        for op in init_ops + step_ops:
            if op[0] in (0, 3):
                for vr, i in zip(op[4], op[8][1].tolist()):
                    self._src_slot[(op[1], vr)] = int(i)
        s0 = run(init_ops, set(), None)
        first = [False] * len(step_ops)
        s1 = run(step_ops, s0, first)
        steady = [False] * len(step_ops)
        run(step_ops, s1, steady)
        return [op for j, op in enumerate(step_ops) if not (first[j] and steady[j])]

    @staticmethod
    def _exec(ops: list, t: float, h: float, no_prior: int) -> None:
        take = np.take
        for (kind, idx, f, comp, vr, n, buf, buf_np, src) in ops:
            if kind == 1:
                st = f(comp, t, h, no_prior)
            else:
                if kind == 0:
                    take(src[0], src[1], out=buf_np, mode="clip")
                st = f(comp, vr, n, buf)
            if st > 1:
                name = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal")[kind]
                raise _Fail(idx, name, st, t)

    # ---------------------------------------------------------------------------------------
    # run
    # ---------------------------------------------------------------------------------------
    def run(
        self,
        stop_time: float,
        step: float,
        *,
        start_time: float = 0.0,
        progress: Optional[bool] = None,
        output_csv: Optional[Union[str, Path]] = None,
        sink: Any = None,
        record_every: int = 1,
        interrupt: Optional[Callable[[], Optional[str]]] = None,
    ) -> Any:
        """Simulate from ``start_time`` to ``stop_time`` (s) with macro step ``step`` (s).

        Args:
            output_csv: also write the returned rows there (``to_csv``, 17 digits), on
                success and on failure (in-memory mode only).
            sink: a :class:`uvms_fmu.cosim.results.ResultWriter` (``open(names)``,
                ``write(block)``, ``commit()``, ``abort(reason, t_reached)``): rows are
                handed to it in chunks of :data:`uvms_fmu.cosim.results.CHUNK_ROWS` rows instead
                of being kept, so memory does not grow with the run. It is committed on
                success and aborted (partial file marked with the time reached) on any
                failure or interrupt; ``run`` then returns the sink.
            record_every: record every N-th communication point (N >= 1); ``t_0`` and the
                last point are always recorded.
            interrupt: polled once per macro step; a non-empty return value (e.g.
                ``'SIGINT'``) stops the run with :class:`~uvms_fmu.errors.RunInterrupted`
                after the step in progress. Signal handlers that only set a flag read here
                keep the interrupt out of the FMUs' own (Python) code.

        Returns:
            numpy structured array: ``'time'`` (s) then one float64 column per recorded
            variable (``'comp.var'``), one row per recorded communication point; or the
            ``sink`` when given.

        Raises:
            ValueError: ``step`` <= 0 or the interval is not a whole number of steps.
            ResourceLimitError: the in-memory result would not fit in the available memory.
            InitializationError, CoSimulationError, IterationNotConvergedError: see the module
                docstring; ``.results`` holds the rows recorded so far (with a sink: its
                decimated preview).
            RunInterrupted: ``interrupt`` returned a reason.
        """
        if not (step > 0 and math.isfinite(step)):
            raise ValueError(f"step = {step!r} s must be a positive finite number")
        span = stop_time - start_time
        if not math.isfinite(span):
            raise ValueError(f"stop_time - start_time = {span!r} s must be finite")
        n_steps = int(round(span / step))
        if n_steps < 1 or abs(n_steps * step - span) > 1e-9 * max(1.0, abs(span)):
            raise ValueError(f"stop_time - start_time = {span!r} s is not a positive whole "
                             f"number of steps of {step!r} s")
        if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
            raise ValueError(f"record_every = {record_every!r} must be an integer >= 1")
        every = record_every
        n_rows = n_steps // every + 1 + (1 if n_steps % every else 0)
        ncol = len(self.columns) + 1
        if progress is None:
            progress = sys.stderr.isatty()
        if sink is None:
            need = n_rows * ncol * 8
            avail = _available_memory()
            if avail is not None and need > avail:
                raise ResourceLimitError(
                    f"{n_steps} steps of {step!r} s to {stop_time!r} s: the in-memory result "
                    f"({n_rows} rows x {ncol} columns x 8 B = {need / 2**30:.3g} GiB) exceeds "
                    f"the available memory ({avail / 2**30:.3g} GiB); record fewer points "
                    "(record_every) or stream to a file (sink=uvms_fmu.cosim.results.ResultWriter)")
            buf = np.full((n_rows, ncol), np.nan)
        else:
            from uvms_fmu.cosim.results import CHUNK_ROWS
            buf = np.full((min(CHUNK_ROWS, n_rows), ncol), np.nan)
            sink.open(["time"] + [col[0] for col in self.columns], expected_rows=n_rows)
        cap = len(buf)
        self.vals = np.zeros(self.n_slots)
        self.mix = np.zeros(self.n_slots)
        col_idx = np.array([self.slot[(c, v)] for (_, c, v) in self.columns], dtype=np.intp)
        fill = 0             # rows of buf that are complete
        flushed = 0          # rows handed to the sink
        t_done: Optional[float] = None   # last communication point completed
        t = start_time
        phase = "instantiate"
        for q in self._messages.values():
            q.clear()

        def flush() -> None:
            nonlocal fill, flushed
            if sink is not None and fill:
                sink.write(buf[:fill])
                flushed += fill
                fill = 0

        def results_so_far() -> np.ndarray:
            if sink is None:
                return self._results(buf, fill)
            return sink.preview() if getattr(sink, "names", None) else self._results(buf, 0)

        def stop(reason: str, text: str) -> None:
            flush()
            if sink is not None:
                sink.abort(text, t_done)
            raise RunInterrupted(text, reason=reason, time=t_done, stop_time=stop_time,
                                 results=results_so_far())

        try:
            self._instantiate(start_time, stop_time)
            self._prepare_ops()
            phase = "initialize"
            # in initialisation mode: the calculated outputs (FMI 2.0 section 3.2.3) propagated
            # to the connected inputs, twice (vehicle -> coupling -> arm -> coupling -> vehicle),
            # so that every FMU starts from its neighbours' initial values rather than from its
            # own start values (as libcosim and ecos do)
            self._exec(self.init_mode_ops, t, step, 1)
            self._exit_initialization(start_time)
            self._exec(self.init_ops, t, step, 1)
            buf[0, 0] = start_time
            np.take(self.vals, col_idx, out=buf[0, 1:], mode="clip")
            fill = 1
            t_done = start_time
            phase = "step"
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=n_steps, unit="step", desc=self.system.name, leave=False)
            chunk = max(1, n_steps // 200)
            try:
                ops, exec_ = self.step_ops, self._exec
                vals = self.vals
                take = np.take
                iterated = self.iterate is not None
                last = n_steps - 1
                for k in range(n_steps):
                    if interrupt is not None:
                        why = interrupt()
                        if why:
                            stop(why, f"interrupted by {why} at t = {t_done:.9g} s of "
                                      f"{stop_time:.9g} s")
                    t = start_time + step * k
                    if iterated:
                        self._iterated_step(t, step)
                    else:
                        exec_(ops, t, step, 1)
                    t_done = start_time + step * (k + 1)
                    if (k + 1) % every == 0 or k == last:
                        if fill == cap:
                            flush()
                        row = buf[fill]
                        row[0] = t_done
                        take(vals, col_idx, out=row[1:], mode="clip")
                        fill += 1
                    if bar is not None and (k + 1) % chunk == 0:
                        bar.update(chunk)
            finally:
                if bar is not None:
                    bar.close()
            flush()
        except _Fail as f:
            c = self.comp_list[f.idx]
            if f.status >= 4:
                c.fatal = True
            flush()
            results = results_so_far()
            err = self._error(c, f, phase, results)
            if sink is not None:
                sink.abort(str(err), t_done)
            elif output_csv is not None:
                to_csv(results, output_csv)
            raise err from None
        except IterationNotConvergedError as e:
            flush()
            e.results = results_so_far()
            if sink is not None:
                sink.abort(str(e), t_done)
            elif output_csv is not None:
                to_csv(e.results, output_csv)
            raise
        except RunInterrupted:
            raise
        except BaseException as e:
            # KeyboardInterrupt, SystemExit, MemoryError, a bug: keep what was recorded
            if sink is not None:
                try:
                    flush()
                except Exception:
                    pass
                sink.abort(f"{type(e).__name__}: {e}".rstrip(": "), t_done)
            raise
        finally:
            self._free_all()
        if sink is not None:
            sink.commit()
            return sink
        results = self._results(buf, fill)
        if output_csv is not None:
            to_csv(results, output_csv)
        return results

    def _results(self, rec: np.ndarray, n: int) -> np.ndarray:
        names = ["time"] + [col[0] for col in self.columns]
        out = np.zeros(n, dtype=[(nm, "f8") for nm in names])
        for j, nm in enumerate(names):
            out[nm] = rec[:n, j]
        return out

    def _error(self, c: _Comp, f: _Fail, phase: str, results: np.ndarray) -> CoSimulationError:
        msgs = [m for (st, _, m) in self._messages.get(c.name, ()) if st >= 1]
        variable = None
        for m in reversed(msgs):
            for cand in re.findall(r"'([A-Za-z_][\w.\[\]]*)'", m):
                if cand in c.vars:
                    variable = cand
                    break
            if variable:
                break
        label = _STATUS[f.status] if 0 <= f.status < 6 else str(f.status)
        where = "during initialisation" if phase != "step" else f"in the step from t = {f.t:.9g} s"
        text = (f"FMU instance {c.name!r} ({c.path.name}): {f.function} returned {label} "
                f"{where}")
        if variable:
            text += f"; variable {variable!r}"
        if msgs:
            text += "; FMU log: " + " | ".join(ln.strip() for ln in msgs[-1].splitlines()
                                              if ln.strip())
        text += f"; {len(results)} communication points recorded"
        cls = InitializationError if phase != "step" else CoSimulationError
        return cls(text, instance=c.name, variable=variable, time=f.t, function=f.function,
                   status=f.status, log=msgs, results=results)

    def _iterated_step(self, t: float, h: float) -> None:
        it = self.iterate
        assert it is not None
        vals, mix = self.vals, self.mix
        start = vals.copy()
        for c in self.comp_list:
            if c.state is not None:
                c.fmu.freeFMUstate(c.state)
                c.state = None
            self._call(c, "fmi2GetFMUstate", t, lambda: setattr(c, "state",
                                                                c.fmu.getFMUstate()))
        check = self._check_idx
        prev = None
        for j in range(it.max_iter):
            if j > 0:
                for c in self.comp_list:
                    self._call(c, "fmi2SetFMUstate", t, lambda: c.fmu.setFMUstate(c.state))
                if it.hold == "mean":
                    np.add(start, vals, out=mix)
                    mix *= 0.5
                self._exec(self.iter_next, t, h, 0)
            else:
                self._exec(self.iter_first, t, h, 0)
            cur = vals[check]
            if prev is not None:
                change = np.abs(cur - prev)
                thr = it.abs_tol + it.rel_tol * np.abs(cur)
                if np.all(change <= thr):
                    return
                worst = int(np.argmax(change - thr))
            prev = cur
        name = self._check_names[worst]
        raise IterationNotConvergedError(
            f"iterated step from t = {t:.9g} s did not converge in {it.max_iter} iterations: "
            f"{name} changed by {change[worst]:.3g} > {thr[worst]:.3g} (abs_tol {it.abs_tol:g}"
            f" + rel_tol {it.rel_tol:g} * |{cur[worst]:.6g}|)",
            iterations=it.max_iter, worst_variable=name, change=float(change[worst]),
            threshold=float(thr[worst]), time=t)


def simulate(
    system: Union[SystemSpec, str, Path],
    stop_time: float,
    step: float,
    *,
    start_time: float = 0.0,
    ordering: Ordering = "gauss-seidel",
    order: Optional[Sequence[str]] = None,
    record: Iterable[str] = (),
    iterate: Optional[IterationOptions] = None,
    progress: Optional[bool] = None,
    parameter_overrides: Optional[Mapping[str, Any]] = None,
    output_csv: Optional[Union[str, Path]] = None,
    base_dir: Optional[Union[str, Path]] = None,
    record_connections: bool = True,
    sink: Any = None,
    record_every: int = 1,
    interrupt: Optional[Callable[[], Optional[str]]] = None,
    initialization: str = "resolved",
) -> Any:
    """Build a :class:`Master` and run it once (arguments as there and in :meth:`Master.run`).

    ``progress=None`` shows a tqdm bar only when stderr is a terminal.
    """
    m = Master(system, ordering=ordering, order=order, record=record, iterate=iterate,
               parameter_overrides=parameter_overrides, base_dir=base_dir,
               record_connections=record_connections, initialization=initialization)
    return m.run(stop_time, step, start_time=start_time, progress=progress,
                 output_csv=output_csv, sink=sink, record_every=record_every,
                 interrupt=interrupt)
