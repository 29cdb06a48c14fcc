"""The compiled per-step FMI operations: named types, their compilation from a plan, execution.

Three operation types, each bound at compile time to one instance's raw FMPy ctypes function,
its value-reference array and its value buffer, so that executing one allocates nothing:

* :class:`SetReal` - ``fmi2SetReal`` of some inputs from their source slots. When the source
  slots are contiguous it passes a pointer into the value array (no copy); otherwise it
  gathers them into its own buffer with ``numpy.take(..., out=...)`` first.
* :class:`DoStep` - ``fmi2DoStep``.
* :class:`GetReal` - ``fmi2GetReal`` of a contiguous block of slots, read straight into the
  value array.

:func:`compile_ops` turns a :class:`~uvms_fmu.cosim.plan.Plan` into the operation lists of
each phase and ordering (:class:`CompiledOps`); :func:`execute` runs a list and raises
:class:`Fail` on an FMI error status (> fmi2Warning).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from uvms_fmu.cosim.plan import Batch, Plan

__all__ = [
    "SetReal",
    "DoStep",
    "GetReal",
    "SetReal3",
    "DoStep3",
    "GetReal3",
    "CompiledOps",
    "compile_ops",
    "execute",
    "Fail",
]

_c_double_p = ctypes.POINTER(ctypes.c_double)


class Fail(Exception):
    """An FMI call of component ``index`` returned ``status`` > fmi2Warning at time ``t``."""

    def __init__(self, index: int, function: str, status: int, t: float):
        super().__init__(index, function, status, t)
        self.index, self.function, self.status, self.t = index, function, status, t


@dataclass(eq=False)
class SetReal:
    """``fmi2SetReal(component, vrs, n, buffer)`` of ``inputs`` from slots ``src_idx`` of
    ``src`` (the value array, or the iterated mode's held values)."""

    comp_index: int
    inputs: tuple[str, ...]
    vrs: Any  # ctypes c_uint array
    n: int
    src: np.ndarray
    src_idx: np.ndarray  # slots of the sources, in the order of ``inputs``
    contiguous: bool  # the buffer points into ``src`` (no gather)
    buffer: Any  # ctypes pointer into src, or a c_double array of n
    buffer_np: Optional[np.ndarray]  # numpy view of the own buffer (None when contiguous)
    call: Callable[[float, float, int], int] = field(repr=False, default=None)
    function = "fmi2SetReal"

    @classmethod
    def bind(cls, fmu: Any, component: Any, **kw: Any) -> "SetReal":
        op = cls(**kw)
        fn, vrs, n, buf = fmu.dll.fmi2SetReal, op.vrs, op.n, op.buffer
        if op.contiguous:

            def call(t: float, h: float, no_prior: int) -> int:
                return fn(component, vrs, n, buf)
        else:
            take, src, idx, out = np.take, op.src, op.src_idx, op.buffer_np

            def call(t: float, h: float, no_prior: int) -> int:
                take(src, idx, out=out, mode="clip")
                return fn(component, vrs, n, buf)

        op.call = call
        return op


@dataclass(eq=False)
class DoStep:
    """``fmi2DoStep(component, t, h, noSetFMUStatePriorToCurrentPoint)``."""

    comp_index: int
    call: Callable[[float, float, int], int] = field(repr=False, default=None)
    function = "fmi2DoStep"

    @classmethod
    def bind(cls, fmu: Any, component: Any, comp_index: int) -> "DoStep":
        fn = fmu.dll.fmi2DoStep

        def call(t: float, h: float, no_prior: int) -> int:
            return fn(component, t, h, no_prior)

        return cls(comp_index, call)


@dataclass(eq=False)
class GetReal:
    """``fmi2GetReal`` of ``outputs`` into slots ``start .. start+n-1`` of the value array."""

    comp_index: int
    outputs: tuple[str, ...]
    start: int
    n: int
    call: Callable[[float, float, int], int] = field(repr=False, default=None)
    function = "fmi2GetReal"

    @classmethod
    def bind(
        cls,
        fmu: Any,
        component: Any,
        comp_index: int,
        outputs: Sequence[str],
        vrs: Sequence[int],
        start: int,
        vals: np.ndarray,
    ) -> "GetReal":
        n = len(outputs)
        fn = fmu.dll.fmi2GetReal
        vr = (ctypes.c_uint * n)(*vrs)
        ptr = ctypes.cast(vals.ctypes.data + 8 * start, _c_double_p)

        def call(t: float, h: float, no_prior: int) -> int:
            return fn(component, vr, n, ptr)

        return cls(comp_index, tuple(outputs), start, n, call)


# ---- FMI 3.0 (a component whose plan info has ``fmi3``: uvms_fmu.cosim.fmi3view) -------------
def _vars3(info, svrs: Sequence[int]) -> list[int]:
    """The FMI 3.0 variables (value references, in first-appearance order) holding the
    scalars ``svrs`` of the view."""
    return list(dict.fromkeys(info.md.address[v][0] for v in svrs))


class SetReal3(SetReal):
    """``fmi3SetFloat64`` of ``inputs``: the values go into the instance's shadow (one float per
    scalar of the view), and every variable they belong to is set whole from it."""

    function = "fmi3SetFloat64"

    @classmethod
    def bind3(cls, inst: Any, info: Any, src: np.ndarray, src_idx: np.ndarray, **kw: Any) -> "SetReal3":
        op = cls(src=src, src_idx=src_idx, contiguous=False, buffer=None, buffer_np=None, **kw)
        svrs = list(op.vrs)
        md = info.md
        shadow = inst.shadow
        pos = np.array(svrs, dtype=np.intp)
        vars3 = _vars3(info, svrs)
        gather = np.array([md.variables[v][0] + k for v in vars3 for k in range(md.variables[v][1])], dtype=np.intp)
        nv = len(gather)
        vr3 = (ctypes.c_uint * len(vars3))(*vars3)
        n3 = len(vars3)
        buf = (ctypes.c_double * nv)()
        buf_np = np.frombuffer(buf, dtype=np.float64)
        fn = inst.fmu.dll.fmi3SetFloat64
        component = inst.component
        take = np.take

        def call(t: float, h: float, no_prior: int) -> int:
            shadow[pos] = src[src_idx]
            take(shadow, gather, out=buf_np)
            return fn(component, vr3, n3, buf, nv)

        op.call = call
        return op


@dataclass(eq=False)
class DoStep3(DoStep):
    """``fmi3DoStep`` (no event handling, no early return)."""

    function = "fmi3DoStep"

    @classmethod
    def bind(cls, fmu: Any, component: Any, comp_index: int) -> "DoStep3":
        fn = fmu.dll.fmi3DoStep
        flags = [ctypes.c_bool(False) for _ in range(3)]
        last = ctypes.c_double(0.0)
        refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]

        def call(t: float, h: float, no_prior: int) -> int:
            return fn(component, t, h, bool(no_prior), *refs)

        return cls(comp_index, call)


class GetReal3(GetReal):
    """``fmi3GetFloat64`` of the variables holding ``outputs``, the wanted elements copied into
    slots ``start .. start+n-1``."""

    function = "fmi3GetFloat64"

    @classmethod
    def bind3(
        cls,
        inst: Any,
        info: Any,
        comp_index: int,
        outputs: Sequence[str],
        svrs: Sequence[int],
        start: int,
        vals: np.ndarray,
    ) -> "GetReal3":
        md = info.md
        n = len(outputs)
        vars3 = _vars3(info, svrs)
        offset, k = {}, 0
        for v in vars3:
            offset[v] = k
            k += md.variables[v][1]
        nv = k
        pick = np.array([offset[md.address[s][0]] + md.address[s][1] for s in svrs], dtype=np.intp)
        vr3 = (ctypes.c_uint * len(vars3))(*vars3)
        n3 = len(vars3)
        buf = (ctypes.c_double * nv)()
        buf_np = np.frombuffer(buf, dtype=np.float64)
        out = vals[start : start + n]
        fn = inst.fmu.dll.fmi3GetFloat64
        component = inst.component
        take = np.take

        def call(t: float, h: float, no_prior: int) -> int:
            st = fn(component, vr3, n3, buf, nv)
            take(buf_np, pick, out=out)
            return st

        return cls(comp_index, tuple(outputs), start, n, call)


def execute(ops: Sequence[Any], t: float, h: float, no_prior: int) -> None:
    """Run ``ops`` in order; :class:`Fail` at the first status > fmi2Warning."""
    for op in ops:
        st = op.call(t, h, no_prior)
        if st > 1:
            raise Fail(op.comp_index, op.function, st, t)


@dataclass
class CompiledOps:
    """The operation lists of one run (bound to the instances of that run).

    Attributes:
        init_mode: in initialisation mode, the outputs of the source components (no connected
            input) propagated first, then every calculated output propagated to the connected
            inputs, twice (``initialization='resolved'`` only).
        init: after fmi2ExitInitializationMode: read every output, resolve the feedthrough
            outputs (``'resolved'``).
        step: one macro step of the ordering (redundant fmi2SetReal calls dropped).
        iter_first, iter_next: the iterated step's first evaluation (inputs from t_k) and the
            later ones (inputs from the held values), when iterating.
    """

    init_mode: list
    init: list
    step: list
    iter_first: list = field(default_factory=list)
    iter_next: list = field(default_factory=list)


def compile_ops(
    plan: Plan,
    instances: Sequence[Any],
    vals: np.ndarray,
    *,
    ordering: str,
    initialization: str,
    held: Optional[np.ndarray] = None,
) -> CompiledOps:
    """Bind the operations of ``plan`` to ``instances`` (objects with ``fmu``, ``component``,
    indexed like ``plan.comp_list``) and the value array ``vals``. ``held`` (the iterated
    mode's input array, or ``None``: no iterated lists)."""
    comps = plan.comps

    def get_op(ci, start: int, n: int) -> GetReal:
        names = [v for v in plan.reads[ci.name] if start <= plan.slot[(ci.name, v)] < start + n]
        names.sort(key=lambda v: plan.slot[(ci.name, v)])
        inst = instances[ci.index]
        if getattr(ci, "fmi3", False):
            return GetReal3.bind3(inst, ci, ci.index, names, [ci.vr(v) for v in names], start, vals)
        return GetReal.bind(inst.fmu, inst.component, ci.index, names, [ci.vr(v) for v in names], start, vals)

    def set_op(ci, inputs: Sequence[str], src: np.ndarray) -> Optional[SetReal]:
        inputs = [i for i in inputs if (ci.name, i) in plan.sources]
        if not inputs:
            return None
        n = len(inputs)
        vrs = (ctypes.c_uint * n)(*[ci.vr(i) for i in inputs])
        idx = np.array([plan.slot[plan.sources[(ci.name, i)]] for i in inputs], dtype=np.intp)
        inst = instances[ci.index]
        if getattr(ci, "fmi3", False):
            return SetReal3.bind3(inst, ci, src, idx, comp_index=ci.index, inputs=tuple(inputs), vrs=vrs, n=n)
        common = dict(comp_index=ci.index, inputs=tuple(inputs), vrs=vrs, n=n, src=src, src_idx=idx)
        if np.all(np.diff(idx) == 1):
            # sources contiguous in the value array: pass a pointer into it (no copy)
            ptr = ctypes.cast(src.ctypes.data + 8 * int(idx[0]), _c_double_p)
            return SetReal.bind(inst.fmu, inst.component, contiguous=True, buffer=ptr, buffer_np=None, **common)
        buf = (ctypes.c_double * n)()
        return SetReal.bind(
            inst.fmu,
            inst.component,
            contiguous=False,
            buffer=buf,
            buffer_np=np.frombuffer(buf, dtype=np.float64),
            **common,
        )

    def step_op(ci) -> DoStep:
        inst = instances[ci.index]
        if getattr(ci, "fmi3", False):
            return DoStep3.bind(inst.fmu, inst.component, ci.index)
        return DoStep.bind(inst.fmu, inst.component, ci.index)

    def gets_post(ci) -> list:
        s, n = plan.post[ci.name]
        return [get_op(ci, s, n)] if n else []

    def gets_all(ci) -> list:
        s, n = plan.block[ci.name]
        return [get_op(ci, s, n)] if n else []

    def resolve(batches: Sequence[Batch], src: np.ndarray) -> list:
        ops = []
        for b in batches:
            ci = comps[b.comp]
            deps = list(dict.fromkeys(i for o in b.outputs for i in ci.deps[o]))
            op = set_op(ci, deps, src)
            if op:
                ops.append(op)
            ops.append(get_op(ci, plan.slot[(b.comp, b.outputs[0])], len(b.outputs)))
        return ops

    def set_all(ci, src: np.ndarray) -> list:
        op = set_op(ci, ci.inputs, src)
        return [op] if op else []

    comp_list = plan.comp_list
    full = resolve(plan.batches, vals)
    # every ordering resolves the feedthrough outputs at t_0 (with 'resolved'): the FMUs
    # compute their calculated outputs in initialisation mode (FMI 2.0 section 3.2.3), and
    # libcosim propagates them there before the first step
    init = [op for c in comp_list for op in gets_all(c)]
    init_mode: list = []
    if initialization == "resolved":
        init += full
        one_pass = [op for c in comp_list for op in gets_all(c)] + [op for c in comp_list for op in set_all(c, vals)]
        # sources first: the outputs of components with no connected input depend on their
        # parameters alone, so they reach their consumers before anything is read, as a value
        # set directly would (a system without such components runs exactly as before)
        sources = {c.name for c in comp_list if not any((c.name, i) in plan.sources for i in c.inputs)}
        pre = [op for c in comp_list if c.name in sources for op in gets_all(c)]
        if pre:
            for c in comp_list:
                fed = [i for i in c.inputs if plan.sources.get((c.name, i), ("",))[0] in sources]
                op = set_op(c, fed, vals)
                if op:
                    pre.append(op)
        init_mode = pre + one_pass + one_pass

    if ordering == "gauss-seidel":
        step: list = []
        for c in plan.order:
            step += set_all(c, vals) + [step_op(c)] + gets_post(c) + resolve(plan.affected[c.name], vals)
    elif ordering == "jacobi":
        step = (
            [op for c in comp_list for op in set_all(c, vals)]
            + [step_op(c) for c in comp_list]
            + [op for c in comp_list for op in gets_post(c)]
            + full
        )
    else:  # jacobi-delayed
        step = (
            [op for c in comp_list for op in set_all(c, vals)]
            + [step_op(c) for c in comp_list]
            + [op for c in comp_list for op in gets_all(c)]
        )
    out = CompiledOps(init_mode=init_mode, init=init, step=drop_redundant_sets(init, step))
    if held is not None:
        # first evaluation: inputs from t_k (vals); later ones: from the held values
        tail = [step_op(c) for c in comp_list] + [op for c in comp_list for op in gets_post(c)] + full
        out.iter_first = [op for c in comp_list for op in set_all(c, vals)] + tail
        out.iter_next = [op for c in comp_list for op in set_all(c, held)] + tail
    return out


def drop_redundant_sets(init_ops: list, step_ops: list) -> list:
    """Remove fmi2SetReal ops whose inputs already hold the current source values.

    An input is *fresh* after a set op and stale once its source slot is read again. The
    cyclic step list is simulated from the state after ``init_ops`` and then from its own
    end state (the steady state); a set op is dropped only when redundant in both.
    """
    src_slot: dict[tuple[int, int], int] = {}
    for op in init_ops + step_ops:
        if isinstance(op, SetReal):
            for vr, i in zip(op.vrs, op.src_idx.tolist()):
                src_slot[(op.comp_index, vr)] = int(i)

    def run(ops: list, fresh: set, mark: Optional[list]) -> set:
        fresh = set(fresh)
        for j, op in enumerate(ops):
            if isinstance(op, SetReal):
                keys = {(op.comp_index, vr) for vr in op.vrs}
                if mark is not None and keys <= fresh:
                    mark[j] = True
                fresh |= keys
            elif isinstance(op, GetReal):
                w = range(op.start, op.start + op.n)
                fresh = {key for key in fresh if src_slot[key] not in w}
        return fresh

    s0 = run(init_ops, set(), None)
    first = [False] * len(step_ops)
    s1 = run(step_ops, s0, first)
    steady = [False] * len(step_ops)
    run(step_ops, s1, steady)
    return [op for j, op in enumerate(step_ops) if not (first[j] and steady[j])]
