"""``TableSlave``: a pythonfmu ``Fmi2Slave`` driven by a declarative variable table.

A thin adapter subclasses :class:`TableSlave`, declares ``VARIABLES`` (a tuple of
:class:`~uvms_fmu.fmi.interface.Var`) and implements the hooks::

    class Mass(TableSlave):
        VARIABLES = (
            Var("m", "parameter", "fixed", "kg", "mass, kg", 1.0),
            Var("F", "input", "continuous", "N", "force on the mass along x, N, frame n", 0.0),
            Var("x", "output", "continuous", "m", "position along x, m, frame n", 0.0),
        )
        author = "..."; description = "..."
        DEFAULT_EXPERIMENT = (0.0, 10.0, 0.01)     # start, stop, step in s (optional)

        def setup(self):                 # parameters are final here; raise ValueError naming one
            if self.v.m <= 0: raise ValueError(f"parameter 'm' = {self.v.m} kg must be > 0")
        def step(self, t, h):            # advance from t to t+h (s); read inputs, write outputs
            ...

Values
------
``self.v`` holds every variable of the table:

* a vector Real variable is a float64 numpy **view** (``self.v.nu`` or ``self.v['nu']``) into
  one flat array that the FMI getters/setters index directly (value reference == index), so
  the adapter works on arrays. Write in place or assign (``self.v.nu = arr`` copies into the
  view; the binding is never replaced).
* a scalar Real reads as a Python ``float`` and assigns in place (``self.v.x = 1.0``).
* Integer/Boolean/String variables read/assign as Python ``int``/``bool``/``str``.
* ``self.real`` is the flat float64 array itself (value reference == index), for adapters
  that want to precompute index slices.

Each access is one property call (~0.1 us); in hot loops bind vector views to locals.

Hooks
-----
``setup()`` runs in ``exit_initialization_mode`` (never in ``__init__``: pythonfmu also runs
``__init__`` at build time). Parameter bounds (``min``/``max``) are checked before it. A
``ValueError`` raised by it is turned into an FMI error status carrying its message.

``step(t, h)`` advances the model. Inputs were checked when they were set (finite, within
their bounds); an exception raised by ``step`` and a non-finite output after it give
``fmi2Error`` naming the cause (the instance stays usable for ``fmi2Terminate``,
``fmi2Reset``, ``fmi2SetFMUstate`` and ``fmi2FreeInstance``).

``compute_outputs()`` (optional, for direct feedthrough): recomputes the outputs from the
current inputs and state; the base calls it lazily when an output is read after an input was
set (and after every step), so a stateless FMU's outputs follow its inputs within a
communication point. Before ``setup()`` (an ``fmi2GetReal`` in initialisation mode) outputs
keep their start values.

``hidden_state() -> dict[str, ndarray | None]`` / ``restore_hidden_state(d)`` (optional):
internal state that is not an FMI variable (integrator memory, ...), as named float arrays
(``None`` for "not yet set"; it is serialised as an empty array and restored as ``None``).
``fmi2GetFMUstate`` stores copies of them together with a copy of every variable;
``fmi2SetFMUstate`` restores both.

Errors and FMI statuses
-----------------------
pythonfmu 0.7.0 turns any Python exception into ``fmi2Fatal`` and then keeps using the Python
instance it has just released (the host crashes at the next call). So no method called by
pythonfmu raises: each is wrapped by :func:`_fmi_call`, which reports a failure through the
FMU's guard library (``uvms_fmu/fmi/guard.c``, the FMU's ``binaries/<platform>/<id>.so``) as
``fmi2Error`` with a message naming the variable, value, unit and time, and returns a harmless
value. Without the guard (at build time, or a build without a C compiler) the old behaviour
remains: the exception propagates.

What is checked, and where:

* ``fmi2SetReal/Integer/Boolean``: unknown value references, setting an output, changing a
  ``fixed`` parameter after initialisation, non-finite values, values outside the declared
  ``min``/``max`` (inputs are bounded by the magnitudes of ``uvms_fmu/physics/data/fmu_limits.toml``):
  ``fmi2Error``, nothing of the call is applied.
* ``fmi2ExitInitializationMode``: ``setup()`` (the adapter's physical validation of the
  parameters): a ``ValueError`` becomes ``fmi2Error`` naming the parameter.
* ``fmi2DoStep``: after the step, every Real output must be finite (``fmi2Error`` naming the first
  non-finite one, with the step and the largest input relative to its bound).
* ``fmi2GetReal``: unknown value references; outputs recomputed on demand (direct feedthrough)
  must be finite.
* The call order (FMI 2.0 section 4.2.4), the step size and the communication point are
  checked by the guard.

Values served by the guard
--------------------------
When the instance is created inside the guard, it shares with it (``uvms_fmi_share``, the
:class:`_Shared` record) the Real array, the int32 array of the Integer and Boolean values
(:class:`_Others`), the per-value-reference tables of :class:`_Layout` (type, settable before
and after initialisation, output, bounds) and three flags (``_dirty``, ``_set_up``,
``_initialized``, properties over the int32 array ``_flags``). The guard then serves an
``fmi2Get/Set{Real,Integer,Boolean}`` call in C when it passes every check above (every value
reference of the call's type, settable, within bounds; no stale output read), with the same
effect as the methods here (a set marks the outputs stale, or the model to be rebuilt in
initialisation mode); every other call comes here and is checked and reported as above. So the
arrays are never rebound (``self.real[:] = ...``, never ``self.real = ...``). ``fmi2DoStep``
calls :meth:`do_step` straight from the guard (a ctypes callback, not through pythonfmu), and
the guard checks the outputs after it for finiteness (this module formats the message of a
failure). ``fmi2GetFMUstate`` and ``fmi2SetFMUstate`` likewise call :meth:`_get_fmu_state` and
:meth:`_set_fmu_state` straight from the guard; the state object is the one pythonfmu would have
made and kept (so its ``fmi2FreeFMUstate`` and the serialisation take it unchanged), and a state
this class made itself (:class:`_OwnState`) is checked only for what a failed step can leave in
it. ``UVMS_GUARD_VALUES=python`` in the environment of the process (read when an
instance is created) turns all of this off: every call then goes through pythonfmu as before.

The serialised FMU state (``fmi2SerializeFMUstate``) is a versioned binary record of numbers
(:data:`STATE_MAGIC`; no pickle): the Real array, the other variables, the time and the adapter's
hidden state (a mapping of names to float arrays). Only the standard library, numpy and pythonfmu
are imported here (the module is bundled in FMUs).
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import struct
import sys
import traceback
from collections.abc import MutableMapping
from pathlib import Path
from typing import Any, Callable, ClassVar, Optional

import numpy as np
from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from uvms_fmu.fmi.interface import ScalarInfo, Var, check_table, value_slices

__all__ = ["TableSlave", "Values", "FmiError", "STATE_MAGIC", "initial_of"]

_CAUSALITY = {
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "parameter": Fmi2Causality.parameter,
    "local": Fmi2Causality.local,
}
_VARIABILITY = {
    "continuous": Fmi2Variability.continuous,
    "discrete": Fmi2Variability.discrete,
    "fixed": Fmi2Variability.fixed,
    "tunable": Fmi2Variability.tunable,
}
_PY_TYPE = {"Integer": int, "Boolean": bool, "String": str}
_FMI_CLASS = {"Integer": Integer, "Boolean": Boolean, "String": String}
_ERROR = int(Fmi2Status.error)
_FATAL = int(Fmi2Status.fatal)
_BIG = sys.float_info.max

#: first bytes of the Python part of a serialised FMU state (the guard adds its own header)
STATE_MAGIC = b"UVMSPY\x00\x01"


class FmiError(Exception):
    """A rejected FMI call (bad value, wrong variable, failed step): becomes ``fmi2Error``."""


def initial_of(var: Var) -> Optional[str]:
    """FMI ``initial`` attribute used for a variable of the table (``None`` = omitted).

    Inputs have none; outputs with direct feedthrough (``depends_on``) or computed from
    parameters at initialisation (``init_depends``) are ``calculated`` (they are then listed in
    ModelStructure/InitialUnknowns); every other output, parameter and local is ``exact`` with
    its start value.
    """
    if var.causality == "input":
        return None
    if var.causality == "output" and (var.depends_on or var.init_depends is not None):
        return "calculated"
    return "exact"


def _platform_dir() -> str:
    bits = "64" if sys.maxsize > 2**32 else "32"
    if sys.platform.startswith("win"):
        return "win" + bits
    if sys.platform == "darwin":
        return "darwin" + bits
    return "linux" + bits


def _platform_tuple() -> str:
    """The FMI 3.0 platform folder name of this machine (``x86_64-linux``, FMI 3.0 section 2.5.1.1)."""
    import platform

    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
    system = "windows" if sys.platform.startswith("win") else "darwin" if sys.platform == "darwin" else "linux"
    return f"{arch}-{system}"


def _guard_channel(dll: Optional[ctypes.CDLL]) -> Optional[Callable]:
    """``uvms_fmi_report(status, message)`` of this FMU's guard library ``dll``, or ``None``."""
    if dll is None:
        return None
    report = dll.uvms_fmi_report
    report.argtypes = (ctypes.c_int, ctypes.c_char_p)
    report.restype = None
    # the function object keeps the handle (it holds the library while this instance may report to it)
    return report


def _guard_library(resources: Optional[str], model_identifier: str) -> Optional[ctypes.CDLL]:
    """This FMU's guard library (the copy the host loaded, serving the current call), or ``None``."""
    if not resources:
        return None
    try:
        ext = {"win": ".dll", "darwin": ".dylib"}.get(_platform_dir()[:-2], ".so")
        # the FMI 2.0 platform folder (linux64), else the FMI 3.0 one (x86_64-linux: the FMI 3.0
        # variant, uvms_fmu/fmi/fmi3.py, whose guard is guard.c with an FMI 3.0 face)
        bins = Path(resources).parent / "binaries"
        lib = bins / _platform_dir() / f"{model_identifier}{ext}"
        if not lib.is_file():
            lib = bins / _platform_tuple() / f"{model_identifier}{ext}"
        if not lib.is_file():
            return None
        dll = ctypes.CDLL(str(lib))
        if not hasattr(dll, "uvms_fmi_guard_version") or dll.uvms_fmi_guard_version() < 1:
            return None
        if not hasattr(dll, "uvms_fmi_guard_serving") or not dll.uvms_fmi_guard_serving():
            return None  # not the copy the host loaded (e.g. the file was replaced)
        return dll
    except (OSError, AttributeError):
        return None


class _Shared(ctypes.Structure):
    """What the slave shares with its guard (``Shared`` in ``guard.c``, the same layout): the
    value arrays, the per-value-reference tables and the flags, so that the guard serves plain
    ``fmi2Get/Set{Real,Integer,Boolean}`` calls without entering Python."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("n_real", ctypes.c_uint32),
        ("n", ctypes.c_uint32),
        ("has_compute", ctypes.c_int32),
        ("real", ctypes.c_void_p),
        ("ints", ctypes.c_void_p),
        ("kind", ctypes.c_void_p),
        ("settable_init", ctypes.c_void_p),
        ("settable_run", ctypes.c_void_p),
        ("is_output", ctypes.c_void_p),
        ("lo", ctypes.c_void_p),
        ("hi", ctypes.c_void_p),
        ("ilo", ctypes.c_void_p),
        ("ihi", ctypes.c_void_p),
        ("flags", ctypes.c_void_p),
        ("refresh", ctypes.c_void_p),
        ("report_get", ctypes.c_void_p),
        ("report_step", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("get_state", ctypes.c_void_p),
        ("set_state", ctypes.c_void_p),
    ]


_REFRESH = ctypes.CFUNCTYPE(ctypes.c_int)
_REPORT_GET = ctypes.CFUNCTYPE(None, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t)
_REPORT_STEP = ctypes.CFUNCTYPE(None, ctypes.c_double, ctypes.c_double)
_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double)
#: fmi2GetFMUstate: a new reference to the state object (ctypes hands the C side its own
#: reference to a returned object; to None, a borrowed one); fmi2SetFMUstate: the object's address
_GET_STATE = ctypes.CFUNCTYPE(ctypes.py_object)
_SET_STATE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p)


_SHARE_VERSION = 2
#: value kinds in the shared ``kind`` table (``KIND_*`` in guard.c)
_KIND = {"Real": 0, "Integer": 1, "Boolean": 2, "String": 3}
#: indices into the shared flags (``FLAG_*`` in guard.c)
_DIRTY, _SET_UP, _INITIALIZED = 0, 1, 2


def _flag_property(k: int, doc: str) -> property:
    def get(self: "TableSlave") -> bool:
        return bool(self._flags[k])

    def set_(self: "TableSlave", value: bool) -> None:
        self._flags[k] = bool(value)

    return property(get, set_, doc=doc)


class _Others(MutableMapping):
    """The Integer, Boolean and String values by variable name: Integer and Boolean in an int32
    array (index value reference - number of Reals; shared with the guard, Boolean as 0/1), String
    in a dict. Reads give ``int``/``bool``/``str``; the set of names is fixed."""

    __slots__ = ("ints", "_slot", "_bool", "_strings")

    def __init__(self, lay: "_Layout"):
        self.ints = np.zeros(lay.n - lay.n_real, dtype=np.int32)
        self._slot, self._bool = lay.other_slot, lay.other_bool
        self._strings: dict[str, str] = {}
        for v in lay.others:
            self[v.name] = v.start

    def __getitem__(self, name: str) -> Any:
        k = self._slot[name]
        if k < 0:
            return self._strings[name]
        x = int(self.ints[k])
        return bool(x) if name in self._bool else x

    def __setitem__(self, name: str, value: Any) -> None:
        k = self._slot.get(name)
        if k is None:
            raise KeyError(f"no Integer, Boolean or String variable {name!r}")
        if k < 0:
            self._strings[name] = value
        else:
            self.ints[k] = int(value)

    def __delitem__(self, name: str) -> None:
        raise TypeError("the variables of a table cannot be removed")

    def __iter__(self):
        return iter(self._slot)

    def __len__(self) -> int:
        return len(self._slot)


def _fmi_call(default: Any = None) -> Callable:
    """Wrap an FMI method so that it never raises into pythonfmu (see the module docstring).

    :class:`FmiError` and ``ValueError`` are reported as ``fmi2Error`` with their message; any
    other exception as ``fmi2Error`` with its type and traceback summary. ``default`` (or
    ``default(self, *args)`` when callable) is returned instead.
    """

    def wrap(f: Callable) -> Callable:
        @functools.wraps(f)
        def inner(self: "TableSlave", *args: Any) -> Any:
            try:
                return f(self, *args)
            except Exception as e:  # noqa: BLE001 - the FMI boundary: nothing may escape
                if self._report is None:
                    raise
                if isinstance(e, (FmiError, ValueError)):
                    msg = str(e)
                else:
                    tb = traceback.extract_tb(e.__traceback__)[-1]
                    msg = f"{f.__name__}: internal error {type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})"
                self._fail(msg)
                return default(self, *args) if callable(default) else default

        return inner

    return wrap


class Values:
    """Attribute/item access to the variables of a :class:`TableSlave` (see module doc).

    One subclass per slave class carries a property per variable (built once by
    :meth:`TableSlave._values_class`), so ``self.v.x`` costs one small Python call.
    """

    __slots__ = ("_real", "_other")

    def __init__(self, real: np.ndarray, other: dict[str, Any]):
        self._real = real
        self._other = other

    _names: tuple[str, ...] = ()

    def __getitem__(self, name: str) -> Any:
        if name not in self._names:
            raise KeyError(f"no variable {name!r} in the table")
        return getattr(self, name)

    def __setitem__(self, name: str, value: Any) -> None:
        if name not in self._names:
            raise KeyError(f"no variable {name!r} in the table")
        setattr(self, name, value)


def _vector_property(a: int, b: int) -> property:
    def get(self: Values) -> np.ndarray:
        return self._real[a:b]

    def set_(self: Values, value: Any) -> None:
        self._real[a:b] = value

    return property(get, set_)


def _scalar_property(i: int) -> property:
    def get(self: Values) -> float:
        return self._real.item(i)

    def set_(self: Values, value: float) -> None:
        self._real[i] = value

    return property(get, set_)


def _other_property(name: str, conv: type) -> property:
    def get(self: Values) -> Any:
        return self._other[name]

    def set_(self: Values, value: Any) -> None:
        self._other[name] = conv(value)

    return property(get, set_)


def _range_text(lay: "_Layout", vr: int, x: Any) -> str:
    """``"input 'wrench_ee.fx' = 2000000.0 N outside its range [-1e+06, 1e+06]"`` (or ``is not
    finite``) for the value ``x`` of value reference ``vr``."""
    s = lay.scalars[vr]
    unit = f" {s.unit}" if s.unit != "1" else ""
    what = f"{s.var.causality} '{s.name}' = {x!r}{unit}"
    if isinstance(x, float) and not math.isfinite(x):
        return f"{what} is not finite"
    lo = "-inf" if s.min is None else f"{s.min:g}"
    hi = "inf" if s.max is None else f"{s.max:g}"
    return f"{what} outside its range [{lo}, {hi}]{unit}"


class _Layout:
    """Per-class tables derived once from ``VARIABLES`` (value reference == index)."""

    def __init__(self, cls: type):
        reals = [v for v in cls.VARIABLES if v.type == "Real"]
        others = [v for v in cls.VARIABLES if v.type != "Real"]
        self.reals, self.others = reals, others
        self.scalars: list[ScalarInfo] = [s for v in reals for s in v.scalars()] + [v.scalars()[0] for v in others]
        self.n_real = sum(v.size for v in reals)
        n = len(self.scalars)
        real_sc = self.scalars[: self.n_real]
        self.start = np.array([s.start for s in real_sc], dtype=float)
        self.lo = np.array([-_BIG if s.min is None else s.min for s in real_sc], dtype=float)
        self.hi = np.array([_BIG if s.max is None else s.max for s in real_sc], dtype=float)
        caus = [s.var.causality for s in self.scalars]
        varia = [s.var.variability for s in self.scalars]
        #: settable before the end of initialisation: inputs and parameters
        self.settable_init = np.array([c in ("input", "parameter") for c in caus], dtype=bool)
        #: settable afterwards: inputs and tunable parameters
        self.settable_run = np.array(
            [c == "input" or (c == "parameter" and w == "tunable") for c, w in zip(caus, varia)], dtype=bool
        )
        self.input_idx = np.array([i for i in range(self.n_real) if caus[i] == "input"], dtype=np.intp)
        self.output_idx = np.array([i for i in range(self.n_real) if caus[i] == "output"], dtype=np.intp)
        self.param_idx = np.array([i for i in range(self.n_real) if caus[i] == "parameter"], dtype=np.intp)
        self.output_mask = np.zeros(n, dtype=bool)
        self.output_mask[self.output_idx] = True
        self.is_real = np.zeros(n, dtype=bool)
        self.is_real[: self.n_real] = True
        self.type_of = [s.var.type for s in self.scalars]
        self.n = n
        #: Integer/Boolean/String variables: name -> index into the int array (vr - n_real; -1 String)
        self.other_slot = {v.name: (-1 if v.type == "String" else k) for k, v in enumerate(others, start=0)}
        self.other_bool = frozenset(v.name for v in others if v.type == "Boolean")
        self.params_other = tuple(v for v in others if v.causality == "parameter")
        # the tables shared with the guard (guard.c Shared), per value reference
        self.kind = np.array([_KIND[t] for t in self.type_of], dtype=np.uint8)
        self.settable_init_u8 = self.settable_init.astype(np.uint8)
        self.settable_run_u8 = self.settable_run.astype(np.uint8)
        self.is_output_u8 = self.output_mask.astype(np.uint8)
        lim = np.iinfo(np.int64)
        oth = self.scalars[self.n_real :]
        self.ilo = np.array([lim.min if s.min is None else int(s.min) for s in oth], dtype=np.int64)
        self.ihi = np.array([lim.max if s.max is None else int(s.max) for s in oth], dtype=np.int64)


class TableSlave(Fmi2Slave):
    """Base class of the table-driven pythonfmu slaves (see the module docstring).

    Class attributes a subclass sets:
        VARIABLES: tuple of :class:`Var` (the interface).
        author, description, license, version, copyright: model identity strings.
        DEFAULT_EXPERIMENT: ``(start_time, stop_time, step_size)`` in s, or ``None``.
    """

    VARIABLES: ClassVar[tuple[Var, ...]] = ()
    DEFAULT_EXPERIMENT: ClassVar[Optional[tuple[float, float, float]]] = None

    #: the outputs must be recomputed before the next get (shared with the guard)
    _dirty = _flag_property(_DIRTY, "outputs stale: recompute before the next get")
    #: setup() has run on the current parameters (shared with the guard)
    _set_up = _flag_property(_SET_UP, "setup() has run on the current parameters")
    #: exit_initialization_mode has completed (shared with the guard)
    _initialized = _flag_property(_INITIALIZED, "exit_initialization_mode has completed")

    def __init__(self, **kwargs: Any):
        self._flags = np.zeros(3, dtype=np.int32)
        # the channel first: everything after it reports rather than raises
        guard = _guard_library(kwargs.get("resources"), type(self).__name__)
        self._report: Optional[Callable] = _guard_channel(guard)
        super().__init__(**kwargs)
        cls = type(self)
        check_table(cls.VARIABLES, cls.__name__)
        if cls.DEFAULT_EXPERIMENT is not None:
            start, stop, step = cls.DEFAULT_EXPERIMENT
            self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop, step_size=step)
        lay = cls._layout()
        self._lay = lay
        #: flat float64 array of every Real variable; index == value reference
        self.real = self._real = lay.start.copy()
        self._n_real = lay.n_real
        self._scalars = lay.scalars
        other = _Others(lay)
        self._input_idx = lay.input_idx
        self.v = cls._values_class()(self._real, other)
        self.time = 0.0
        self._has_compute = type(self).compute_outputs is not TableSlave.compute_outputs
        self._dirty = False  # outputs must be recomputed before the next get
        self._set_up = False  # setup() has run on the current parameters
        self._initialized = False  # exit_initialization_mode has completed
        self._vr_cache: dict[tuple, np.ndarray] = {}
        self._register_all(lay.reals, lay.others)
        self._shared = self._share_with(guard)
        if guard is not None:  # the class reports for its deserialised states (a class method)
            known = cls.__dict__.get("_GUARDS")
            if known is None:
                known = cls._GUARDS = []
            if all(g._handle != guard._handle for g in known):
                known.append(guard)

    def _share_with(self, guard: Optional[ctypes.CDLL]) -> Optional[_Shared]:
        """Give the guard the value arrays, tables and flags (see guard.c ``uvms_fmi_share``);
        the returned record and the arrays it points to live as long as this instance."""
        if guard is None or not hasattr(guard, "uvms_fmi_share") or guard.uvms_fmi_guard_version() < 3:
            return None
        if os.environ.get("UVMS_GUARD_VALUES", "").strip().lower() == "python":
            return None  # every FMI call through pythonfmu into Python (tests, benchmarks)
        lay = self._lay
        ptr = lambda a: a.ctypes.data  # noqa: E731 - contiguous arrays owned by self or the class
        self._callbacks = (
            _REFRESH(self._guard_refresh),
            _REPORT_GET(self._guard_report_get),
            _REPORT_STEP(self._guard_report_step),
            _DO_STEP(self._guard_do_step),
            _GET_STATE(self._guard_get_state),
            _SET_STATE(self._guard_set_state),
        )
        cb = [ctypes.cast(f, ctypes.c_void_p).value for f in self._callbacks]
        sh = _Shared(
            _SHARE_VERSION,
            lay.n_real,
            lay.n,
            int(self._has_compute),
            ptr(self._real),
            ptr(self.v._other.ints),
            ptr(lay.kind),
            ptr(lay.settable_init_u8),
            ptr(lay.settable_run_u8),
            ptr(lay.is_output_u8),
            ptr(lay.lo),
            ptr(lay.hi),
            ptr(lay.ilo),
            ptr(lay.ihi),
            ptr(self._flags),
            *cb,
        )
        share = guard.uvms_fmi_share
        share.argtypes = (ctypes.POINTER(_Shared),)
        share.restype = ctypes.c_int
        return sh if share(ctypes.byref(sh)) == 1 else None

    # the guard's calls into Python (ctypes callbacks: nothing may escape them)
    def _guard_refresh(self) -> int:
        """Recompute stale outputs for an fmi2GetReal the guard serves: 0, or 1 after reporting."""
        try:
            self._outputs_now()
            return 0
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            self._fail(str(e) if isinstance(e, FmiError) else f"fmi2GetReal: internal error {type(e).__name__}: {e}")
            return 1

    def _guard_report_get(self, vr: Any, n: int) -> None:
        """Report the non-finite outputs among the value references ``vr[:n]`` of an fmi2GetReal."""
        try:
            idx = self._vrs([vr[i] for i in range(n)], True, "fmi2GetReal")
            self._check_outputs("fmi2GetReal", idx[self._lay.output_mask[idx]])
            self._fail("fmi2GetReal: an output is not finite")  # not reached: the guard found one
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            self._fail(str(e) if isinstance(e, FmiError) else f"fmi2GetReal: internal error {type(e).__name__}: {e}")

    def _guard_do_step(self, t: float, h: float) -> int:
        """fmi2DoStep from the guard: 0 (fmi2OK), or fmi2Error after reporting the failure."""
        try:
            return 0 if self.do_step(t, h) else _ERROR
        except Exception as e:  # noqa: BLE001 - the FMI boundary (do_step reports its own)
            self._fail(f"step from t = {t:.9g} s failed: internal error {type(e).__name__}: {e}")
            return _ERROR

    def _guard_get_state(self) -> Any:
        """fmi2GetFMUstate from the guard: the state object (as pythonfmu would have kept it), or
        None after reporting (``_get_fmu_state`` reports its own failures)."""
        try:
            return self._get_fmu_state()
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            self._fail(f"fmi2GetFMUstate: internal error {type(e).__name__}: {e}")
            return None

    def _guard_set_state(self, address: Optional[int]) -> int:
        """fmi2SetFMUstate from the guard of the state object at ``address`` (made by
        :meth:`_guard_get_state` or by pythonfmu: fmi2DeSerializeFMUstate; ``None`` for an empty
        state): 0, the failures reported by ``_set_fmu_state``."""
        try:
            self._set_fmu_state(None if not address else ctypes.cast(address, ctypes.py_object).value)
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            self._fail(f"fmi2SetFMUstate: internal error {type(e).__name__}: {e}")
        return 0

    def _guard_report_step(self, t: float, h: float) -> None:
        """Report the first non-finite output after the step from ``t`` by ``h`` (s)."""
        try:
            self._check_outputs(f"step from t = {t:.9g} s (h = {h:.9g} s)")
            self._fail(f"step from t = {t:.9g} s: an output is not finite")  # not reached
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            self._fail(str(e) if isinstance(e, FmiError) else f"step from t = {t:.9g} s failed: {e}")

    @classmethod
    def _layout(cls) -> _Layout:
        lay = cls.__dict__.get("_LAYOUT")
        if lay is None:
            lay = _Layout(cls)
            cls._LAYOUT = lay
        return lay

    @classmethod
    def _values_class(cls) -> type:
        """The :class:`Values` subclass of this slave class (built once, cached)."""
        vc = cls.__dict__.get("_VALUES_CLASS")
        if vc is not None:
            return vc
        props: dict[str, Any] = {"__slots__": ()}
        slices = value_slices(cls.VARIABLES)  # where each Real variable lies in the value array
        for v in cls.VARIABLES:
            if v.type == "Real":
                a, b = slices[v.name].start, slices[v.name].stop
                props[v.name] = _vector_property(a, b) if v.is_vector else _scalar_property(a)
        for v in cls.VARIABLES:
            if v.type != "Real":
                props[v.name] = _other_property(v.name, _PY_TYPE[v.type])
        props["_names"] = tuple(v.name for v in cls.VARIABLES)
        vc = type(f"{cls.__name__}Values", (Values,), props)
        cls._VALUES_CLASS = vc
        return vc

    # --- registration ----------------------------------------------------------------------
    def _register_all(self, reals: list[Var], others: list[Var]) -> None:
        real = self._real
        k = 0
        for v in reals:
            init = initial_of(v)
            for s in v.scalars():
                var = Real(
                    s.name,
                    causality=_CAUSALITY[v.causality],
                    variability=_VARIABILITY[v.variability],
                    initial=Fmi2Initial[init] if init else None,
                    description=s.description,
                    getter=(lambda i=k: real[i]),
                    setter=(lambda x, i=k: real.__setitem__(i, x)),
                )
                self.register_variable(var, nested=False)
                k += 1
        other = self.v._other
        for v in others:
            init = initial_of(v)
            conv = _PY_TYPE[v.type]
            var = _FMI_CLASS[v.type](
                v.name,
                causality=_CAUSALITY[v.causality],
                variability=_VARIABILITY[v.variability],
                initial=Fmi2Initial[init] if init else None,
                description=v.description,
                getter=(lambda n=v.name: other[n]),
                setter=(lambda x, n=v.name, c=conv: other.__setitem__(n, c(x))),
            )
            self.register_variable(var, nested=False)

    # --- hooks (override) ------------------------------------------------------------------
    def setup(self) -> None:
        """Called with final parameter values (exit_initialization_mode, or the first output
        read in initialisation mode); raise ``ValueError`` naming a parameter to reject it."""

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (s): read inputs, write outputs."""
        raise NotImplementedError(f"{type(self).__name__}.step")

    def compute_outputs(self) -> None:
        """Recompute direct-feedthrough outputs from inputs and state (optional)."""

    def hidden_state(self) -> dict[str, Optional[np.ndarray]]:
        """Internal state that is not a variable, as named float arrays (see module doc)."""
        return {}

    def restore_hidden_state(self, state: dict[str, Optional[np.ndarray]]) -> None:
        """Restore what :meth:`hidden_state` returned (private copies)."""

    # --- reporting -------------------------------------------------------------------------
    def _fail(self, message: str, status: int = _ERROR) -> None:
        """Report ``message`` with ``status`` (fmi2Error) through the guard, or raise."""
        text = f"{self.instance_name}: {message}"
        if self._report is None:
            raise FmiError(text)
        self._report(int(status), text.encode("utf-8", "replace"))

    def _describe(self, vr: int, value: Any) -> str:
        s = self._scalars[vr]
        unit = f" {s.unit}" if s.unit != "1" else ""
        return f"{s.var.causality} '{s.name}' = {value!r}{unit}"

    # --- FMI life cycle --------------------------------------------------------------------
    @_fmi_call()
    def setup_experiment(
        self, start_time: float, stop_time: Optional[float] = None, tolerance: Optional[float] = None
    ) -> None:
        self.time = float(start_time)

    @_fmi_call()
    def enter_initialization_mode(self) -> None:
        return None

    def _run_setup(self) -> None:
        self._check_parameters()
        try:
            self.setup()
        except ValueError as e:
            raise FmiError(f"parameters rejected: {e}") from None
        self._set_up = True
        self._dirty = self._has_compute

    @_fmi_call()
    def exit_initialization_mode(self) -> None:
        self._run_setup()  # with the final parameters and inputs (a get in initialisation
        # mode may have built the model from earlier values)
        self._check_outputs("fmi2ExitInitializationMode")
        self._initialized = True

    @_fmi_call()
    def terminate(self) -> None:
        return None

    def _check_parameters(self) -> None:
        lay = self._lay
        r = self._real
        for vr in lay.param_idx.tolist():
            x = r[vr]
            if not (lay.lo[vr] <= x <= lay.hi[vr]):
                s = self._scalars[vr]
                raise FmiError(self._bound_message(vr, x))
        for vr in range(lay.n_real, lay.n):
            s = self._scalars[vr]
            if s.var.causality != "parameter" or (s.min is None and s.max is None):
                continue
            x = self.v._other[s.name]
            if (s.min is not None and x < s.min) or (s.max is not None and x > s.max):
                raise FmiError(self._bound_message(vr, x))

    def _bound_message(self, vr: int, x: Any) -> str:
        s = self._scalars[vr]
        unit = f" {s.unit}" if s.unit != "1" else ""
        if isinstance(x, float) and not math.isfinite(x):
            return f"{self._describe(vr, x)} is not finite"
        lo = "-inf" if s.min is None else f"{s.min:g}"
        hi = "inf" if s.max is None else f"{s.max:g}"
        return f"{self._describe(vr, x)} outside its range [{lo}, {hi}]{unit}"

    def _check_outputs(self, where: str, vrs: Optional[np.ndarray] = None) -> None:
        idx = self._lay.output_idx if vrs is None else vrs
        vals = self._real[idx]
        if np.isfinite(vals).all():
            return
        k = int(np.flatnonzero(~np.isfinite(vals))[0])
        vr = int(idx[k])
        raise FmiError(
            f"{where}: {self._describe(vr, float(vals[k]))} is not finite at t = {self.time:.9g} s{self._suspect()}"
        )

    def _suspect(self) -> str:
        """The input largest relative to its bound (for a non-finite result)."""
        lay = self._lay
        if lay.input_idx.size == 0:
            return ""
        b = np.maximum(np.abs(lay.lo[lay.input_idx]), np.abs(lay.hi[lay.input_idx]))
        if not (b < 1e300).any():
            return ""  # no declared bounds: nothing to compare with
        x = np.abs(self._real[lay.input_idx])
        rel = np.where(b < 1e300, x / b, 0.0)
        k = int(np.argmax(rel))
        vr = int(lay.input_idx[k])
        return (
            f"; all inputs were finite and within bounds; the largest relative to its bound "
            f"was {self._describe(vr, float(self._real[vr]))} ({rel[k]:.2g} of its bound)"
        )

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if not self._initialized:
                raise FmiError("fmi2DoStep before initialisation completed")
            try:
                self.step(current_time, step_size)
            except (FmiError, ValueError, ArithmeticError) as e:
                raise FmiError(f"step from t = {current_time:.9g} s (h = {step_size:.9g} s) failed: {e}") from None
            self.time = current_time + step_size
            self._dirty = self._has_compute
            if self._dirty:
                self._dirty = False
                self.compute_outputs()
            if self._shared is None:  # else the guard checks them (guard.c outputs_finite)
                self._check_outputs(f"step from t = {current_time:.9g} s (h = {step_size:.9g} s)")
            return True
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            if self._report is None:
                raise
            if isinstance(e, FmiError):
                self._fail(str(e))
            else:
                tb = traceback.extract_tb(e.__traceback__)[-1]
                self._fail(
                    f"step from t = {current_time:.9g} s failed: internal error "
                    f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})"
                )
            return False

    # --- value references ------------------------------------------------------------------
    def _vrs(self, vrs: list[int], real: bool, what: str) -> np.ndarray:
        key = (tuple(vrs), real)
        idx = self._vr_cache.get(key)
        if idx is not None:
            return idx
        idx = np.asarray(vrs, dtype=np.int64)
        lay = self._lay
        bad = [v for v in vrs if not (0 <= v < lay.n) or bool(lay.is_real[v]) != real]
        if bad:
            v = bad[0]
            kind = "Real" if real else "non-Real"
            if 0 <= v < lay.n:
                raise FmiError(f"{what}: value reference {v} ('{self._scalars[v].name}') is not a {kind} variable")
            raise FmiError(f"{what}: unknown value reference {v} (this FMU has 0..{lay.n - 1})")
        idx = idx.astype(np.intp)
        if len(self._vr_cache) < 256:
            self._vr_cache[key] = idx
        return idx

    def _check_settable(self, idx: np.ndarray, what: str) -> None:
        lay = self._lay
        ok = lay.settable_run if self._initialized else lay.settable_init
        if ok[idx].all():
            return
        vr = int(idx[np.flatnonzero(~ok[idx])[0]])
        s = self._scalars[vr]
        if s.var.causality == "output":
            raise FmiError(f"{what}: '{s.name}' is an output and cannot be set")
        if s.var.causality == "parameter":
            raise FmiError(
                f"{what}: parameter '{s.name}' is {s.var.variability} and cannot change after initialisation"
            )
        raise FmiError(f"{what}: '{s.name}' ({s.var.causality}) cannot be set")

    # --- fast Real access (value reference == index in self._real) -------------------------
    def _outputs_now(self) -> None:
        if not self._set_up:
            # initialisation mode: calculated outputs are computed from the parameters set
            # so far (FMI 2.0 section 3.2.3); setup runs again at exit if a parameter changes
            self._run_setup()
        if self._dirty:
            self._dirty = False
            self.compute_outputs()

    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            idx = self._vrs(vrs, True, "fmi2GetReal")
            if self._dirty or not self._set_up:
                is_out = self._lay.output_mask[idx]
                if is_out.any():
                    self._outputs_now()
                    if self._has_compute:
                        self._check_outputs("fmi2GetReal", idx[is_out])
            return self._real[idx].tolist()
        except Exception as e:  # noqa: BLE001 - the FMI boundary
            if self._report is None:
                raise
            self._fail(str(e) if isinstance(e, FmiError) else f"fmi2GetReal: internal error {type(e).__name__}: {e}")
            return [0.0] * len(vrs)

    @_fmi_call()
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        idx = self._vrs(vrs, True, "fmi2SetReal")
        self._check_settable(idx, "fmi2SetReal")
        a = np.asarray(values, dtype=float)
        lay = self._lay
        inside = (a >= lay.lo[idx]) & (a <= lay.hi[idx])  # False for NaN
        if not inside.all():
            k = int(np.flatnonzero(~inside)[0])
            raise FmiError(
                f"fmi2SetReal at t = {self.time:.9g} s: "
                f"{self._bound_message(int(idx[k]), float(a[k]))}; value not applied"
            )
        self._real[idx] = a
        if not self._initialized:
            # initialisation mode: the calculated outputs follow the parameters and inputs set
            # so far (FMI 2.0 section 3.2.3), so the model is rebuilt before the next read
            self._set_up = False
        self._dirty = self._has_compute

    def _get_other(self, vrs: list[int], what: str, conv: type) -> list:
        idx = self._vrs(vrs, False, what)
        return [conv(self.v._other[self._scalars[i].name]) for i in idx.tolist()]

    def _set_other(self, vrs: list[int], values: list, what: str) -> None:
        idx = self._vrs(vrs, False, what)
        self._check_settable(idx, what)
        for i, x in zip(idx.tolist(), values):
            s = self._scalars[i]
            if (s.min is not None and x < s.min) or (s.max is not None and x > s.max):
                raise FmiError(f"{what}: {self._bound_message(i, x)}; value not applied")
        for i, x in zip(idx.tolist(), values):
            s = self._scalars[i]
            self.v._other[s.name] = _PY_TYPE[s.var.type](x)
        if not self._initialized:
            self._set_up = False
        self._dirty = self._has_compute

    @_fmi_call(lambda self, vrs: [0] * len(vrs))
    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get_other(vrs, "fmi2GetInteger", int)

    @_fmi_call(lambda self, vrs: [False] * len(vrs))
    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get_other(vrs, "fmi2GetBoolean", bool)

    @_fmi_call(lambda self, vrs: [""] * len(vrs))
    def get_string(self, vrs: list[int]) -> list[str]:
        return self._get_other(vrs, "fmi2GetString", str)

    @_fmi_call()
    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set_other(vrs, values, "fmi2SetInteger")

    @_fmi_call()
    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set_other(vrs, values, "fmi2SetBoolean")

    @_fmi_call()
    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set_other(vrs, values, "fmi2SetString")

    # --- FMU state ---------------------------------------------------------------------------
    def _hidden_copy(self) -> dict[str, Optional[np.ndarray]]:
        if not self._set_up:
            return {}
        return {k: (None if v is None else np.array(v, dtype=float, copy=True)) for k, v in self.hidden_state().items()}

    @_fmi_call()
    def _get_fmu_state(self) -> tuple:
        state = _OwnState(
            (
                "uvms",
                self._real.copy(),
                dict(self.v._other),
                self.time,
                (self._set_up, self._initialized),
                self._hidden_copy(),
            )
        )
        state.layout = self._lay
        return state

    @_fmi_call()
    def _set_fmu_state(self, state: Any) -> None:
        if isinstance(state, _BadState):
            raise FmiError(f"fmi2SetFMUstate: {state.reason}")
        if not (isinstance(state, tuple) and len(state) == 6 and state[0] == "uvms"):
            raise FmiError("fmi2SetFMUstate: not a state of this FMU")
        _, real, other, t, flags, hidden = state
        lay = self._lay
        # a state this class's fmi2GetFMUstate made (the rollback of step='auto' and of the
        # iterated step) has this class's layout and whole Integer/Boolean values by construction:
        # only what a failed step can leave in it is checked (non-finite or out-of-range values)
        own = type(state) is _OwnState and state.layout is lay
        problem = type(self)._state_problem(real, other, t, flags, hidden, own)
        if problem:
            raise FmiError(f"fmi2SetFMUstate: {problem}; state not accepted")
        params_changed = not np.array_equal(real[lay.param_idx], self._real[lay.param_idx]) or any(
            other[v.name] != self.v._other[v.name] for v in lay.params_other
        )
        was_set_up = self._set_up
        set_up, initialized = flags
        rebuild = set_up and (not was_set_up or params_changed)
        if rebuild:  # what to go back to if the state's parameters are refused
            before = (self._real.copy(), dict(self.v._other), self.time, self._set_up, self._initialized)
            hidden_before = self._hidden_copy()
        self._real[:] = real
        self.v._other.update(other)
        self.time = float(t)
        if rebuild:
            # build the model objects from the state's parameters (checked as at initialisation:
            # ranges and the adapter's physical validation), then overwrite their state
            try:
                self._run_setup()
            except FmiError as e:
                self._real[:] = before[0]  # the instance as it was (its model rebuilt if it had one)
                self.v._other.update(before[1])
                self.time = before[2]
                if before[3]:
                    self._run_setup()
                    self.restore_hidden_state(hidden_before)
                self._set_up, self._initialized = before[3], before[4]
                raise FmiError(f"fmi2SetFMUstate: {e}; state not accepted") from None
            self._real[:] = real
        self._initialized = initialized
        self._set_up = set_up
        if set_up:
            self.restore_hidden_state({k: (None if v is None else v.copy()) for k, v in hidden.items()})
        self._dirty = self._has_compute

    @classmethod
    def _state_problem(
        cls, real: np.ndarray, other: dict, t: Any, flags: tuple, hidden: dict, own: bool = False
    ) -> Optional[str]:
        """What is wrong with a state's contents, validated like any input (the first bad
        quantity, named as the FMU names it), or ``None``: the variables of this FMU; every
        Real finite and within its declared ``min``/``max``; every Integer and Boolean whole
        and within its range; the time finite; the flags consistent (initialised implies set
        up); the adapter's internal state finite. ``own``: a state this class's
        fmi2GetFMUstate made (its layout, its Integer/Boolean values, time and flags are
        right by construction): only the Reals and the internal state are checked."""
        lay = cls._layout()
        if not own and (
            not isinstance(real, np.ndarray) or real.shape != (lay.n_real,) or set(other) != set(lay.other_slot)
        ):
            return "the state belongs to an FMU with other variables"
        if not own and not (isinstance(t, (int, float)) and math.isfinite(t)):
            return f"its time {t!r} s is not finite"
        inside = (real >= lay.lo) & (real <= lay.hi)  # False for NaN
        if not inside.all():
            vr = int(np.flatnonzero(~inside)[0])
            return _range_text(lay, vr, float(real[vr]))
        if own:
            for name, a in hidden.items():
                if a is not None and not np.isfinite(a).all():
                    return f"its internal state '{name}' is not finite"
            return None
        for k, v in enumerate(lay.others):
            x, vr = other[v.name], lay.n_real + k
            if v.type == "String":
                continue
            if not (isinstance(x, (int, float)) and math.isfinite(x)):
                return f"{v.causality} '{v.name}' = {x!r} is not finite"
            if float(x) != int(x):
                return f"{v.causality} '{v.name}' = {x!r} is not a whole number ({v.type})"
            if v.type == "Boolean" and int(x) not in (0, 1):
                return f"{v.causality} '{v.name}' = {x!r} is not a Boolean (0 or 1)"
            if not (lay.ilo[k] <= int(x) <= lay.ihi[k]):
                return _range_text(lay, vr, int(x))
        set_up, initialized = flags
        if bool(initialized) and not bool(set_up):
            return "inconsistent flags: initialised but its parameters never set up"
        if not bool(set_up) and hidden:
            return "inconsistent flags: internal state of a model that was never set up"
        for name, a in hidden.items():
            if a is not None and not np.isfinite(a).all():
                return f"its internal state '{name}' is not finite"
        return None

    @classmethod
    def _class_fail(cls, message: str) -> bool:
        """Report ``message`` as fmi2Error to the copy of the guard serving the current call
        (for the class methods pythonfmu calls, e.g. deserialisation); False if none is."""
        for g in cls.__dict__.get("_GUARDS", ()):
            try:
                if g.uvms_fmi_guard_serving():
                    report = _guard_channel(g)
                    if report is not None:
                        report(_ERROR, f"{cls.__name__}: {message}".encode("utf-8", "replace"))
                        return True
            except (OSError, AttributeError):
                continue
        return False

    @staticmethod
    def _fmu_state_to_bytes(state: tuple) -> bytes:
        """Serialise a state: numbers only (see :data:`STATE_MAGIC`); never raises."""
        try:
            _, real, other, t, (set_up, initialized), hidden = state
            other_names = sorted(other)
            hid_names = sorted(hidden)
            names = "\n".join(other_names + hid_names).encode()
            parts = [
                STATE_MAGIC,
                struct.pack(
                    "<IIIId??",
                    1,
                    real.size,
                    len(other_names),
                    len(hid_names),
                    float(t),
                    bool(set_up),
                    bool(initialized),
                ),
                struct.pack("<I", len(names)),
                names,
                np.asarray(real, "<f8").tobytes(),
            ]
            for k in other_names:
                parts.append(struct.pack("<d", float(other[k])))
            for k in hid_names:
                v = hidden[k]
                a = np.zeros(0) if v is None else np.asarray(v, "<f8").ravel()
                shape = () if v is None else np.shape(v)
                parts.append(struct.pack("<iI", -1 if v is None else a.size, len(shape)))
                parts.append(struct.pack(f"<{len(shape)}I", *shape))
                parts.append(a.tobytes())
            return b"".join(parts)
        except Exception:  # noqa: BLE001 - an unserialisable state gives an empty record
            return STATE_MAGIC

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> Any:
        """Parse :meth:`_fmu_state_to_bytes`' format and validate the contents
        (:meth:`_state_problem`); bytes that are not such a state, or a state that fails the
        validation, are reported as fmi2Error by fmi2DeSerializeFMUstate (through the guard
        serving the call; without one, fmi2SetFMUstate refuses the state). Never raises, never
        runs code."""
        state = cls._parse_state(data)
        reason = state.reason if isinstance(state, _BadState) else cls._state_problem(*state[1:])
        if reason:
            msg = f"fmi2DeSerializeFMUstate: {reason}; state not accepted"
            cls._class_fail(msg)
            return _BadState(msg)
        return state

    @staticmethod
    def _parse_state(data: bytes) -> Any:
        """The state tuple of :meth:`_fmu_state_to_bytes`' bytes, or a :class:`_BadState`."""
        try:
            data = bytes(data)
            if not data.startswith(STATE_MAGIC):
                return _BadState("the bytes were not written by this FMU (no state header)")
            p = len(STATE_MAGIC)
            fmt = "<IIIId??"
            version, n_real, n_other, n_hid, t, set_up, initialized = struct.unpack_from(fmt, data, p)
            if version != 1:
                return _BadState(f"state format version {version}, this FMU reads version 1")
            p += struct.calcsize(fmt)
            (n_names,) = struct.unpack_from("<I", data, p)
            p += 4
            names = data[p : p + n_names].decode().split("\n") if n_names else []
            p += n_names
            if len(names) != n_other + n_hid:
                return _BadState("corrupted state (name table)")
            real = np.frombuffer(data, "<f8", n_real, p).astype(float)
            p += 8 * n_real
            other = {}
            for k in names[:n_other]:
                (other[k],) = struct.unpack_from("<d", data, p)
                p += 8
            hidden: dict[str, Optional[np.ndarray]] = {}
            for k in names[n_other:]:
                size, ndim = struct.unpack_from("<iI", data, p)
                p += 8
                shape = struct.unpack_from(f"<{ndim}I", data, p)
                p += 4 * ndim
                if size < 0:
                    hidden[k] = None
                    continue
                hidden[k] = np.frombuffer(data, "<f8", size, p).astype(float).reshape(shape)
                p += 8 * size
            if p != len(data):
                return _BadState(f"corrupted state ({len(data) - p} trailing bytes)")
            return ("uvms", real, other, t, (set_up, initialized), hidden)
        except Exception as e:  # noqa: BLE001
            return _BadState(f"corrupted state ({type(e).__name__}: {e})")


class _OwnState(tuple):
    """An FMU state made by :meth:`TableSlave._get_fmu_state` (the tuple of
    :meth:`TableSlave._fmu_state_to_bytes`' format) with the layout of the class that made it,
    so that fmi2SetFMUstate recognises its own states (and no other, e.g. a deserialised one)."""

    layout: Any = None


class _BadState:
    """What :meth:`TableSlave._fmu_state_from_bytes` returns for bytes it cannot read."""

    def __init__(self, reason: str):
        self.reason = reason
