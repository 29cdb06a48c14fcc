"""The lifecycle of a system's FMU instances on FMPy: load, instantiate, set up, initialise,
save/restore state, terminate and free; the logger callbacks.

Robustness rules kept here (each learnt from a crash):

* the logger callback structures are kept for the life of the process (:data:`_KEPT_CALLBACKS`):
  FMPy's logger proxy keeps the last registered logger in one process-wide slot that every FMU
  using FMPy's default callbacks also calls, so freeing one with its master would leave that
  slot dangling;
* an instance that returned fmi2Fatal is never called again (FMI 2.0 section 2.1.3;
  pythonfmu 0.7.0 crashes in fmi2FreeInstance after it): it is kept alive in
  :data:`_ABANDONED` with its callbacks;
* every FMPy call goes through :meth:`Instances.call`, which maps a failure to
  :class:`~uvms_fmu.cosim.ops.Fail` (an exception in FMPy itself counts as fatal and is logged
  to the instance's message buffer);
* :meth:`Instances.free_all` frees the saved FMU states, terminates the initialised instances,
  frees every instance and removes the extracted folders, whatever happened before.
"""

from __future__ import annotations

import ctypes
import logging
import shutil
from collections import deque
from pathlib import Path
from typing import Any, Callable, Mapping

from uvms_fmu.errors import SystemDefinitionError
from uvms_fmu.cosim.ops import Fail
from uvms_fmu.cosim.plan import ComponentInfo, Plan
from uvms_fmu.cosim.stale import clean_temp_dirs, temp_dir

__all__ = ["Instance", "Instances", "STATUS"]

log = logging.getLogger("uvms_fmu.cosim.master")

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
#: FMU objects (and their callbacks) of instances abandoned after fmi2Fatal
_ABANDONED: list = []
#: every logger callback structure registered with FMPy's logger proxy (see logger_callbacks)
_KEPT_CALLBACKS: list = []


def logger_callbacks(messages: dict[str, deque]) -> Any:
    """fmi2CallbackFunctions whose logger appends ``(status, category, message)`` to
    ``messages[instance name]`` and logs to the ``uvms_fmu.cosim.master`` logger (DEBUG for ok,
    WARNING, ERROR); kept alive for good (module docstring)."""
    from fmpy.fmi2 import (
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
    )
    from fmpy import calloc, free

    def logger(env, instance_name, status, category, message):  # noqa: ANN001
        name = instance_name.decode("utf-8", "replace") if instance_name else "?"
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        messages.setdefault(name, deque(maxlen=100)).append((status, cat, text))
        level = logging.ERROR if status > 1 else logging.WARNING if status == 1 else logging.DEBUG
        log.log(level, "[%s] %s (%s): %s", name, STATUS[status] if 0 <= status < 6 else status, cat, text)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception as e:  # pragma: no cover - formatting proxy is optional
        log.warning("FMPy logger proxy unavailable (%s); FMU messages are unformatted", e)
    _KEPT_CALLBACKS.append(cb)
    return cb


class Instance:
    """One FMU instance of a run: its static description and its FMPy objects."""

    def __init__(self, info: ComponentInfo):
        self.info = info
        self.fmu: Any = None
        self.component: Any = None
        #: saved fmi2FMUstate per purpose ('iterate', 'auto', ...)
        self.states: dict[str, Any] = {}
        self.initialized = False
        self.fatal = False

    @property
    def name(self) -> str:
        return self.info.name


class Instances:
    """The instances of a plan's components, in component order (``items[i]`` is component
    ``i``). One object per :class:`~uvms_fmu.cosim.master.Master`; :meth:`instantiate` ..
    :meth:`free_all` once per run."""

    def __init__(self, plan: Plan, *, logging_on: bool = True):
        self.plan = plan
        self.logging_on = logging_on
        self.items = [Instance(ci) for ci in plan.comp_list]
        #: per instance, its last 100 log messages ``(status, category, text)``
        self.messages: dict[str, deque] = {c.name: deque(maxlen=100) for c in self.items}
        self._extract_dirs: list[str] = []
        self._callbacks: Any = None

    def clear_messages(self) -> None:
        for q in self.messages.values():
            q.clear()

    def call(self, c: Instance, function: str, t: float, f: Callable[[], Any]) -> Any:
        """Run an FMPy high-level call, mapping its failure to :class:`Fail`."""
        from fmpy.fmi1 import FMICallException

        try:
            return f()
        except FMICallException as e:
            raise Fail(c.info.index, function, e.status, t) from None
        except Exception as e:
            self.messages[c.name].append((4, "master", f"{type(e).__name__}: {e}"))
            raise Fail(c.info.index, function, 4, t) from None

    def instantiate(self, start_time: float, stop_time: float) -> None:
        """Extract, load, fmi2Instantiate, fmi2SetupExperiment, set the plan's parameters,
        fmi2EnterInitializationMode."""
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        self._callbacks = logger_callbacks(self.messages)
        clean_temp_dirs()  # the unpacked FMUs of killed runs (once per process)
        unzipped: dict[Path, str] = {}
        for c in self.items:
            info = c.info
            key = info.path.resolve()
            if key not in unzipped:
                d = temp_dir(info.path.stem)  # uvms_<stem>_p<pid>_*: removed by a later run if this process dies
                self._extract_dirs.append(d)
                unzipped[key] = extract(str(info.path), unzipdir=d)
            try:
                cls = FMU2Slave
                if info.fmi3:
                    from fmpy.fmi3 import FMU3Slave as cls
                c.fmu = cls(
                    guid=info.md.guid,
                    unzipDirectory=unzipped[key],
                    modelIdentifier=info.md.coSimulation.modelIdentifier,
                    instanceName=info.name,
                )
            except Exception as e:
                from fmpy import platform

                text = " ".join(str(e).split()) or type(e).__name__
                raise SystemDefinitionError(
                    f"component {info.name!r}: FMU {info.path} cannot be loaded on {platform} "
                    f"(binaries/{platform}/{info.md.coSimulation.modelIdentifier}.so): "
                    f"{text}"
                ) from None
        for c in self.items:
            if c.info.fmi3:
                self._instantiate3(c, start_time)
                continue
            self.call(
                c,
                "instantiate",
                start_time,
                lambda: c.fmu.instantiate(callbacks=self._callbacks, loggingOn=self.logging_on),
            )
            c.component = c.fmu.component
            self.call(
                c,
                "fmi2SetupExperiment",
                start_time,
                lambda: c.fmu.setupExperiment(startTime=start_time, stopTime=stop_time),
            )
            self._set_parameters(c, self.plan.params[c.name], start_time)
        for c in self.items:
            if c.info.fmi3:
                self.call(
                    c,
                    "fmi3EnterInitializationMode",
                    start_time,
                    lambda: c.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time),
                )
                continue
            self.call(c, "fmi2EnterInitializationMode", start_time, c.fmu.enterInitializationMode)

    def _instantiate3(self, c: Instance, t: float) -> None:
        """An FMI 3.0 instance (uvms_fmu.cosim.fmi3view): fmi3InstantiateCoSimulation, its
        messages into :attr:`messages`, the parameters set whole-variable (an array's elements
        not given keep their start values), and a shadow of its Float64 inputs (an array input
        is set whole: the elements the master does not set keep what was last set)."""
        import numpy as np

        msgs = self.messages[c.name]

        def log(env, status, category, message):  # noqa: ANN001
            msgs.append((int(status), (category or b"").decode(errors="replace"), message.decode(errors="replace")))

        c._log3 = log  # FMPy keeps the ctypes wrapper; the Python function lives with the instance
        self.call(
            c, "fmi3InstantiateCoSimulation", t, lambda: c.fmu.instantiate(loggingOn=self.logging_on, logMessage=log)
        )
        c.component = c.fmu.component
        md = c.info.md
        c.shadow = np.array(
            [float(v.start) if v.type == "Real" and v.start is not None else 0.0 for v in md.modelVariables]
        )
        params = self.plan.params[c.name]
        groups: dict[int, dict[int, Any]] = {}
        for n, val in params.items():
            svr = c.info.vars[n].valueReference
            vr3, k, cnt, tag = md.address[svr]
            groups.setdefault(vr3, {})[k] = val
        setters = {
            "Float64": c.fmu.setFloat64,
            "Int32": c.fmu.setInt32,
            "Int64": c.fmu.setInt64,
            "Enumeration": c.fmu.setInt64,
            "Boolean": c.fmu.setBoolean,
            "String": c.fmu.setString,
        }
        for vr3, elems in groups.items():
            first, cnt, tag = md.variables[vr3]
            vals = []
            for k in range(cnt):
                v = md.modelVariables[first + k]
                vals.append(elems[k] if k in elems else v.start)
            if tag == "Float64":
                c.shadow[first : first + cnt] = [float(x) for x in vals]
            if tag not in setters:
                raise Fail(c.info.index, f"fmi3Set{tag}", 3, t)
            self.call(c, f"fmi3Set{tag}", t, lambda: setters[tag]([vr3], vals))

    def _set_parameters(self, c: Instance, params: Mapping[str, Any], t: float) -> None:
        vars_ = c.info.vars
        for typ, setter in (
            ("Real", c.fmu.setReal),
            ("Integer", c.fmu.setInteger),
            ("Boolean", c.fmu.setBoolean),
            ("String", c.fmu.setString),
        ):
            items = [
                (n, v)
                for n, v in params.items()
                if vars_[n].type == typ or (typ == "Integer" and vars_[n].type == "Enumeration")
            ]
            if items:
                vrs = [vars_[n].valueReference for n, _ in items]
                vals = [v for _, v in items]
                self.call(c, f"fmi2Set{typ}", t, lambda: setter(vrs, vals))

    def exit_initialization(self, start_time: float) -> None:
        for c in self.items:
            name = "fmi3ExitInitializationMode" if c.info.fmi3 else "fmi2ExitInitializationMode"
            self.call(c, name, start_time, c.fmu.exitInitializationMode)
            c.initialized = True

    def save_states(self, key: str, t: float) -> None:
        """fmi2GetFMUstate (fmi3GetFMUState) of every instance into ``states[key]``.

        FMI 2.0: the raw ctypes call (as the step operations make theirs, :mod:`~uvms_fmu.cosim.ops`)
        with the state saved under ``key`` before given back, which the FMU overwrites (FMI 2.0
        section 2.1.8: a non-NULL ``*FMUstate`` from an earlier call is overwritten); FMI 3.0:
        the previous state freed, a new one taken."""
        for c in self.items:
            if c.info.fmi3:
                old = c.states.pop(key, None)
                if old is not None:
                    c.fmu.freeFMUState(old)
                c.states[key] = self.call(c, "fmi3GetFMUState", t, c.fmu.getFMUState)
                continue
            st = c.states.get(key)
            if st is None:
                st = c.states[key] = ctypes.c_void_p()
            status = c.fmu.dll.fmi2GetFMUstate(c.component, ctypes.byref(st))
            if status > 1:
                raise Fail(c.info.index, "fmi2GetFMUstate", status, t)

    def restore_states(self, key: str, t: float) -> None:
        """fmi2SetFMUstate (fmi3SetFMUState) of every instance from ``states[key]``."""
        for c in self.items:
            s = c.states[key]
            if c.info.fmi3:
                self.call(c, "fmi3SetFMUState", t, lambda: c.fmu.setFMUState(s))
                continue
            status = c.fmu.dll.fmi2SetFMUstate(c.component, s)
            if status > 1:
                raise Fail(c.info.index, "fmi2SetFMUstate", status, t)

    def free_all(self) -> None:
        """Terminate and free every instance (module docstring: fatal ones are abandoned)."""
        for c in self.items:
            if c.fmu is None:
                continue
            for s in c.states.values():
                try:
                    if s is not None and not c.fatal:
                        (c.fmu.freeFMUState if c.info.fmi3 else c.fmu.freeFMUstate)(s)
                except Exception:
                    pass
            c.states.clear()
            if c.component is not None and c.fatal:
                log.warning("%s: not freed after fmi2Fatal (no FMI call is allowed after it)", c.name)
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
