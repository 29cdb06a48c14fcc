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

``step(t, h)`` advances the model. Before it, every Real input that was set to NaN/inf since
the last check makes ``do_step`` log an error naming the variable, value, unit and time and
return ``False`` (pythonfmu reports that as ``fmi2Discard``; the instance stays usable for
``fmi2Terminate``). An exception raised by ``step`` is logged the same way.

``compute_outputs()`` (optional, for direct feedthrough): recomputes the outputs from the
current inputs and state; the base calls it lazily when an output is read after an input was
set (and after every step), so a stateless FMU's outputs follow its inputs within a
communication point. Before ``setup()`` (an ``fmi2GetReal`` in initialisation mode) outputs
keep their start values.

``hidden_state() -> object`` / ``restore_hidden_state(s)`` (optional): internal state that is
not an FMI variable (integrator memory, ...). ``fmi2GetFMUstate`` stores a deep copy of it
together with a copy of every variable; ``fmi2SetFMUstate`` restores both.

Error statuses in pythonfmu 0.7.0: a ``False`` return of ``do_step`` gives ``fmi2Discard``;
any Python exception gives ``fmi2Fatal`` with ``repr(exception)`` in the log. Only the
standard library, numpy and pythonfmu are imported here (the module is bundled in FMUs).
"""
from __future__ import annotations

import copy
import math
import pickle
from typing import Any, ClassVar, Optional

import numpy as np
from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from .interface import ScalarInfo, Var, check_table

__all__ = ["TableSlave", "Values"]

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


def initial_of(var: Var) -> Optional[str]:
    """FMI ``initial`` attribute used for a variable of the table (``None`` = omitted).

    Inputs have none; outputs with direct feedthrough (``depends_on``) are ``calculated`` (they
    are then listed in ModelStructure/InitialUnknowns); every other output, parameter and local
    is ``exact`` with its start value.
    """
    if var.causality == "input":
        return None
    if var.causality == "output" and var.depends_on:
        return "calculated"
    return "exact"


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


class TableSlave(Fmi2Slave):
    """Base class of the table-driven pythonfmu slaves (see the module docstring).

    Class attributes a subclass sets:
        VARIABLES: tuple of :class:`Var` (the interface).
        author, description, license, version, copyright: model identity strings.
        DEFAULT_EXPERIMENT: ``(start_time, stop_time, step_size)`` in s, or ``None``.
    """

    VARIABLES: ClassVar[tuple[Var, ...]] = ()
    DEFAULT_EXPERIMENT: ClassVar[Optional[tuple[float, float, float]]] = None

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        cls = type(self)
        check_table(cls.VARIABLES, cls.__name__)
        if cls.DEFAULT_EXPERIMENT is not None:
            start, stop, step = cls.DEFAULT_EXPERIMENT
            self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop,
                                                        step_size=step)
        reals = [v for v in cls.VARIABLES if v.type == "Real"]
        others = [v for v in cls.VARIABLES if v.type != "Real"]
        n_real = sum(v.size for v in reals)
        #: flat float64 array of every Real variable; index == value reference
        self.real = self._real = np.zeros(n_real)
        self._n_real = n_real
        self._scalars: list[ScalarInfo] = []     # index == value reference
        other: dict[str, Any] = {}
        input_idx: list[int] = []
        k = 0
        for v in reals:
            for s in v.scalars():
                self._real[k] = s.start
                self._scalars.append(s)
                if v.causality == "input":
                    input_idx.append(k)
                k += 1
        for v in others:
            other[v.name] = v.start
            self._scalars.append(v.scalars()[0])
        self._input_idx = np.array(input_idx, dtype=np.intp)
        self.v = cls._values_class()(self._real, other)
        self.time = 0.0
        self._has_compute = type(self).compute_outputs is not TableSlave.compute_outputs
        self._dirty = False          # outputs must be recomputed before the next get
        self._nonfinite = False      # a non-finite Real was set since the last check
        self._set_up = False         # setup() has run (exit_initialization_mode)
        self._register_all(reals, others)

    @classmethod
    def _values_class(cls) -> type:
        """The :class:`Values` subclass of this slave class (built once, cached)."""
        vc = cls.__dict__.get("_VALUES_CLASS")
        if vc is not None:
            return vc
        props: dict[str, Any] = {"__slots__": ()}
        k = 0
        for v in cls.VARIABLES:
            if v.type != "Real":
                continue
            props[v.name] = _vector_property(k, k + v.size) if v.is_vector \
                else _scalar_property(k)
            k += v.size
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
                    description=v.description,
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
        """Called once in exit_initialization_mode, with final parameter values."""

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (s): read inputs, write outputs."""
        raise NotImplementedError(f"{type(self).__name__}.step")

    def compute_outputs(self) -> None:
        """Recompute direct-feedthrough outputs from inputs and state (optional)."""

    def hidden_state(self) -> Any:
        """Internal state that is not a variable (saved by fmi2GetFMUstate)."""
        return None

    def restore_hidden_state(self, state: Any) -> None:
        """Restore what :meth:`hidden_state` returned (a private deep copy)."""

    # --- FMI life cycle --------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: Optional[float] = None,
                         tolerance: Optional[float] = None) -> None:
        self.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        self._check_parameter_bounds()
        try:
            self.setup()
        except ValueError as e:
            # pythonfmu turns an exception into an FMI error status carrying repr(e)
            raise ValueError(f"{self.instance_name}: setup failed: {e}") from None
        self._set_up = True
        self._dirty = self._has_compute

    def _check_parameter_bounds(self) -> None:
        for vr, s in enumerate(self._scalars):
            if s.var.causality != "parameter" or (s.min is None and s.max is None):
                continue
            value = self._real[vr] if vr < self._n_real else self.v._other[s.name]
            if not (s.min is None or value >= s.min) or not (s.max is None or value <= s.max) \
                    or (isinstance(value, float) and math.isnan(value)):
                raise ValueError(f"{self.instance_name}: parameter '{s.name}' = {value} {s.unit} "
                                 f"outside [{s.min}, {s.max}] {s.unit}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._nonfinite:
            bad = self._first_nonfinite_input()
            if bad is not None:
                s = self._scalars[bad]
                self.log(f"{self.instance_name}: input '{s.name}' = {self._real[bad]} {s.unit} "
                         f"is not finite at t = {current_time:.9g} s", Fmi2Status.error)
                return False
            self._nonfinite = False
        try:
            self.step(current_time, step_size)
        except Exception as e:  # report through the FMI log, keep the instance alive
            self.log(f"{self.instance_name}: step from t = {current_time:.9g} s "
                     f"(h = {step_size:.9g} s) failed: {type(e).__name__}: {e}",
                     Fmi2Status.error)
            return False
        self.time = current_time + step_size
        self._dirty = self._has_compute
        return True

    def _first_nonfinite_input(self) -> Optional[int]:
        r = self._real
        for i in self._input_idx.tolist():
            if not math.isfinite(r[i]):
                return i
        return None

    # --- fast Real access (value reference == index in self._real) -------------------------
    def get_real(self, vrs: list[int]) -> list[float]:
        # before setup() (fmi2GetReal in initialisation mode, as libcosim does) the model is
        # not built yet: outputs keep their start values until exit_initialization_mode
        if self._dirty and self._set_up:
            self._dirty = False
            self.compute_outputs()
        try:
            return self._real[vrs].tolist()
        except IndexError:
            raise TypeError(f"valueReference in {vrs} is not of type Real") from None

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            self._real[vrs] = values
        except IndexError:
            raise TypeError(f"valueReference in {vrs} is not of type Real") from None
        if not math.isfinite(sum(values)):
            self._nonfinite = True
        self._dirty = self._has_compute

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        super().set_integer(vrs, values)
        self._dirty = self._has_compute

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        super().set_boolean(vrs, values)
        self._dirty = self._has_compute

    # --- FMU state ---------------------------------------------------------------------------
    def _get_fmu_state(self) -> tuple:
        return (self._real.copy(), dict(self.v._other), self.time, self._nonfinite,
                copy.deepcopy(self.hidden_state()))

    def _set_fmu_state(self, state: tuple) -> None:
        real, other, t, nonfinite, hidden = state
        self._real[:] = real
        self.v._other.update(other)
        self.time = t
        self._nonfinite = nonfinite
        self.restore_hidden_state(copy.deepcopy(hidden))
        self._dirty = self._has_compute

    @staticmethod
    def _fmu_state_to_bytes(state: tuple) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> tuple:
        return pickle.loads(state)
