"""Fixed-step lockstep co-simulation master for FMI 2.0 CS FMUs, on FMPy.

Usage::

    from uvms_fmu.cosim.master import simulate, IterationOptions
    res = simulate(spec, stop_time=10.0, step=0.01, ordering="gauss-seidel",
                   record=["vehicle.nu.u"], progress=False)
    res["time"], res["mass1.x"]            # uvms_fmu.cosim.results.Results, one row per point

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
* **Error-controlled step** (``Master(adaptive=AdaptiveStep(tolerance=...))``, ``run(stop,
  'auto')``): the ordering's step taken with lengths chosen by step doubling with FMU state
  rollback, rows on the fixed grid ``t_0 + k*output_interval`` (:mod:`uvms_fmu.cosim.adaptive`);
  :class:`~uvms_fmu.errors.StepSizeError` when a step fails at ``h_min``.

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

The parts (``docs/architecture.md``): :mod:`~uvms_fmu.cosim.plan` (graph, feedthrough order and
value slots from the model descriptions alone), :mod:`~uvms_fmu.cosim.instances` (the FMU
lifecycle), :mod:`~uvms_fmu.cosim.ops` (the compiled FMI operations),
:mod:`~uvms_fmu.cosim.recording` (rows, sinks, error text); this module holds the one run loop
and the step strategies that plug into it (:class:`PlainStep`, :class:`IteratedStep`).
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, Mapping, Optional, Sequence, Union

import numpy as np

from uvms_fmu.errors import IterationNotConvergedError, RunInterrupted, StepSizeError, SystemDefinitionError
from uvms_fmu.cosim.adaptive import AdaptiveStep, AutoStep
from uvms_fmu.cosim.instances import Instances
from uvms_fmu.cosim.ops import CompiledOps, Fail, compile_ops, execute
from uvms_fmu.cosim.plan import Plan, build_plan
from uvms_fmu.cosim.recording import Recorder, fmu_error, to_csv
from uvms_fmu.cosim.ssp import SystemSpec, read_ssd

__all__ = [
    "simulate",
    "Master",
    "IterationOptions",
    "AdaptiveStep",
    "to_csv",
    "ORDERINGS",
    "INITIALIZATIONS",
    "PlainStep",
    "IteratedStep",
    "AutoStep",
]

log = logging.getLogger(__name__)

Ordering = Literal["gauss-seidel", "jacobi", "jacobi-delayed"]
ORDERINGS: tuple[str, ...] = ("gauss-seidel", "jacobi", "jacobi-delayed")
#: how the initial values reach the connected inputs before the first step:
#: ``'resolved'`` the FMUs' calculated outputs are propagated in initialisation mode (two passes)
#: and the feedthrough outputs resolved at t_0 (libcosim's initialisation); ``'as-read'`` the
#: outputs read after fmi2ExitInitializationMode are copied as they are, with no exchange in
#: initialisation mode and no resolution (ecos's)
INITIALIZATIONS: tuple[str, ...] = ("resolved", "as-read")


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
            raise ValueError(
                f"IterationOptions tolerances rel_tol = {self.rel_tol}, abs_tol = "
                f"{self.abs_tol} must be >= 0 and not both 0"
            )
        if self.hold not in ("end", "mean"):
            raise ValueError(f"IterationOptions.hold = {self.hold!r} not 'end' or 'mean'")


# -------------------------------------------------------------------------------------------
# step strategies: advance the system over one communication interval [t, t + h]
# -------------------------------------------------------------------------------------------
class PlainStep:
    """One execution of the ordering's step operations per interval."""

    def __init__(self, ops: CompiledOps, vals: np.ndarray):
        self.ops, self.vals = ops.step, vals

    def __call__(self, t: float, h: float) -> np.ndarray:
        """Advance from ``t`` over ``h``; return the value array at ``t + h``."""
        execute(self.ops, t, h, 1)
        return self.vals


class IteratedStep:
    """A Jacobi step repeated with every FMU rolled back until the checked variables settle
    (:class:`IterationOptions`)."""

    def __init__(
        self,
        ops: CompiledOps,
        vals: np.ndarray,
        held: np.ndarray,
        instances: Instances,
        options: IterationOptions,
        check_idx: np.ndarray,
        check_names: Sequence[str],
    ):
        self.first, self.next = ops.iter_first, ops.iter_next
        self.vals, self.held, self.instances, self.options = vals, held, instances, options
        self.check_idx, self.check_names = check_idx, list(check_names)

    def __call__(self, t: float, h: float) -> np.ndarray:
        it = self.options
        vals, mix = self.vals, self.held
        start = vals.copy()
        self.instances.save_states("iterate", t)
        check = self.check_idx
        prev = None
        for j in range(it.max_iter):
            if j > 0:
                self.instances.restore_states("iterate", t)
                if it.hold == "mean":
                    np.add(start, vals, out=mix)
                    mix *= 0.5
                execute(self.next, t, h, 0)
            else:
                execute(self.first, t, h, 0)
            cur = vals[check]
            if prev is not None:
                change = np.abs(cur - prev)
                thr = it.abs_tol + it.rel_tol * np.abs(cur)
                if np.all(change <= thr):
                    return vals
                worst = int(np.argmax(change - thr))
            prev = cur
        name = self.check_names[worst]
        raise IterationNotConvergedError(
            f"iterated step from t = {t:.9g} s did not converge in {it.max_iter} iterations: "
            f"{name} changed by {change[worst]:.3g} > {thr[worst]:.3g} (abs_tol {it.abs_tol:g}"
            f" + rel_tol {it.rel_tol:g} * |{cur[worst]:.6g}|)",
            iterations=it.max_iter,
            worst_variable=name,
            change=float(change[worst]),
            threshold=float(thr[worst]),
            time=t,
        )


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
        adaptive: :class:`~uvms_fmu.cosim.adaptive.AdaptiveStep`, the options of
            ``run(step='auto')`` (error-controlled macro step), or ``None``.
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
        adaptive: Optional[AdaptiveStep] = None,
    ):
        if not isinstance(system, SystemSpec):
            system = read_ssd(system)
        if ordering not in ORDERINGS:
            raise ValueError(f"ordering {ordering!r} not one of {ORDERINGS}")
        if iterate is not None and ordering != "jacobi":
            raise ValueError(
                f"iterate needs ordering='jacobi' (the iterated step is a "
                f"repeated Jacobi step), got ordering={ordering!r}"
            )
        if initialization not in INITIALIZATIONS:
            raise ValueError(f"initialization {initialization!r} not one of {INITIALIZATIONS}")
        self.system = system
        self.ordering = ordering
        self.initialization = initialization
        self.iterate = iterate
        self.logging_on = logging_on
        self.plan: Plan = build_plan(
            system,
            record=record,
            record_connections=record_connections,
            order=order,
            parameter_overrides=parameter_overrides,
            base_dir=base_dir,
        )
        if iterate is not None:
            self._check_names = self.plan.connection_sources if iterate.vars is None else list(iterate.vars)
            self._check_idx = np.array(self.plan.check_slots(self._check_names, "IterationOptions.vars"), dtype=np.intp)
        self.adaptive = adaptive
        if adaptive is not None:
            if iterate is not None:
                raise ValueError("adaptive (step='auto') and iterate cannot be combined")
            self._auto_names = self.plan.connection_sources if adaptive.vars is None else list(adaptive.vars)
            self._auto_idx = np.array(self.plan.check_slots(self._auto_names, "AdaptiveStep.vars"), dtype=np.intp)
            for ci in self.plan.comp_list:
                cs = ci.md.coSimulation
                for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate"):
                    # FMI 3.0 spells the second canGetAndSetFMUState
                    if not (getattr(cs, flag, False) or getattr(cs, flag.replace("FMUstate", "FMUState"), False)):
                        raise SystemDefinitionError(
                            f"step='auto': component {ci.name!r} ({ci.path.name}) does not declare "
                            f'{flag}="true" (needed to vary the step and to roll a step back)'
                        )
        self.instances = Instances(self.plan, logging_on=logging_on)

    # the plan's layout, as attributes of the master (historical names)
    @property
    def columns(self) -> list:
        return self.plan.columns

    @property
    def comps(self) -> dict:
        return self.plan.comps

    @property
    def n_slots(self) -> int:
        return self.plan.n_slots

    def _strategy(
        self, ops: CompiledOps, auto: bool, start_time: float, stop_time: float
    ) -> Callable[[float, float], np.ndarray]:
        if auto:
            self.auto_step = AutoStep(
                ops.step,
                self.vals,
                self.instances,
                self.adaptive,
                self._auto_idx,
                self._auto_names,
                start_time,
                stop_time,
            )
            return self.auto_step
        if self.iterate is None:
            return PlainStep(ops, self.vals)
        return IteratedStep(ops, self.vals, self.mix, self.instances, self.iterate, self._check_idx, self._check_names)

    def run(
        self,
        stop_time: float,
        step: Union[float, str],
        *,
        start_time: float = 0.0,
        progress: Optional[bool] = None,
        output_csv: Optional[Union[str, Path]] = None,
        sink: Any = None,
        record_every: int = 1,
        interrupt: Optional[Callable[[], Optional[str]]] = None,
    ) -> Any:
        """Simulate from ``start_time`` to ``stop_time`` (s) with macro step ``step`` (s), or
        with ``step='auto'`` the error-controlled step of the master's ``adaptive`` options
        (:mod:`uvms_fmu.cosim.adaptive`; rows on its ``output_interval`` grid; the steps taken
        in ``self.auto_step.accepted`` / ``.rejected``).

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
        auto = isinstance(step, str)
        if auto:
            if step != "auto":
                raise ValueError(f"step = {step!r}: a number of seconds or 'auto'")
            if self.adaptive is None:
                raise ValueError("step='auto' needs Master(adaptive=AdaptiveStep(tolerance=...))")
            step = self.adaptive.output_interval
        if not (step > 0 and math.isfinite(step)):
            raise ValueError(f"step = {step!r} s must be a positive finite number")
        span = stop_time - start_time
        if not math.isfinite(span):
            raise ValueError(f"stop_time - start_time = {span!r} s must be finite")
        n_steps = int(round(span / step))
        if n_steps < 1 or abs(n_steps * step - span) > 1e-9 * max(1.0, abs(span)):
            raise ValueError(
                f"stop_time - start_time = {span!r} s is not a positive whole number of steps of {step!r} s"
            )
        if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
            raise ValueError(f"record_every = {record_every!r} must be an integer >= 1")
        every = record_every
        n_rows = n_steps // every + 1 + (1 if n_steps % every else 0)
        if progress is None:
            progress = sys.stderr.isatty()
        plan = self.plan
        col_idx = np.array([plan.slot[(c.comp, c.var)] for c in plan.columns], dtype=np.intp)
        rec = Recorder(
            [c.name for c in plan.columns],
            col_idx,
            n_rows,
            sink,
            what=f"{n_steps} steps of {step!r} s to {stop_time!r} s",
        )
        self.vals = np.zeros(plan.n_slots)
        self.mix = np.zeros(plan.n_slots)
        self._t_done: Optional[float] = None  # last communication point completed
        phase = "instantiate"
        inst = self.instances
        inst.clear_messages()
        try:
            inst.instantiate(start_time, stop_time)
            ops = compile_ops(
                plan,
                inst.items,
                self.vals,
                ordering=self.ordering,
                initialization=self.initialization,
                held=(None if self.iterate is None else self.mix if self.iterate.hold == "mean" else self.vals),
            )
            phase = "initialize"
            # in initialisation mode: the calculated outputs (FMI 2.0 section 3.2.3) propagated
            # to the connected inputs, twice (vehicle -> coupling -> arm -> coupling -> vehicle),
            # so that every FMU starts from its neighbours' initial values rather than from its
            # own start values (as libcosim and ecos do)
            execute(ops.init_mode, start_time, step, 1)
            inst.exit_initialization(start_time)
            execute(ops.init, start_time, step, 1)
            rec.add(start_time, self.vals)
            self._t_done = start_time
            phase = "step"
            (self._auto_loop if auto else self._loop)(
                self._strategy(ops, auto, start_time, stop_time),
                rec,
                start_time,
                stop_time,
                step,
                n_steps,
                every,
                progress,
                interrupt,
            )
            if auto:
                a_ = self.auto_step
                hs = [h for _, h in a_.accepted]
                log.info(
                    "step='auto' (%s): %d steps accepted (h %.4g .. %.4g s, mean %.4g s), %d rejected; "
                    "largest accepted error %.3g of the tolerance",
                    self.system.name,
                    len(hs),
                    min(hs),
                    max(hs),
                    (stop_time - start_time) / len(hs),
                    len(a_.rejected),
                    a_.max_error,
                )
            rec.flush()
        except Fail as f:
            c = inst.items[f.index]
            if f.status >= 4:
                c.fatal = True
            rec.flush()
            results = rec.so_far()
            err = fmu_error(c.info, f, phase, inst.messages.get(c.name, ()), results)
            rec.fail(str(err), self._t_done, results, output_csv)
            raise err from None
        except (IterationNotConvergedError, StepSizeError) as e:
            rec.flush()
            e.results = rec.so_far()
            rec.fail(str(e), self._t_done, e.results, output_csv)
            raise
        except RunInterrupted:
            raise
        except BaseException as e:
            # KeyboardInterrupt, SystemExit, MemoryError, a bug: keep what was recorded
            if sink is not None:
                try:
                    rec.flush()
                except Exception:
                    pass
                sink.abort(f"{type(e).__name__}: {e}".rstrip(": "), self._t_done)
            raise
        finally:
            inst.free_all()
        return rec.finish(output_csv)

    def _progress_bar(self, n_steps: int):
        """The run's tqdm bar over its ``n_steps`` output points (closed by the run loop)."""
        from tqdm import tqdm

        return tqdm(total=n_steps, unit="step", desc=self.system.name, leave=False)

    def _interrupted(self, why: str, rec: Recorder, stop_time: float):
        """End the run interrupted by ``why`` (a signal's name) at the last time reached: the
        rows so far flushed and the sink told, :class:`RunInterrupted` carrying them."""
        t_done = self._t_done
        text = f"interrupted by {why} at t = {t_done:.9g} s of {stop_time:.9g} s"
        rec.flush()
        if rec.sink is not None:
            rec.sink.abort(text, t_done)
        raise RunInterrupted(text, reason=why, time=t_done, stop_time=stop_time, results=rec.so_far())

    def _loop(
        self,
        advance: Callable[[float, float], np.ndarray],
        rec: Recorder,
        start_time: float,
        stop_time: float,
        step: float,
        n_steps: int,
        every: int,
        progress: bool,
        interrupt: Optional[Callable[[], Optional[str]]],
    ) -> None:
        """The run loop: ``n_steps`` communication intervals of ``step``, each advanced by the
        strategy ``advance(t, h) -> values at t + h``; rows recorded every ``every``-th point
        and at the last; interrupts polled and the progress bar updated per interval.
        ``self._t_done`` holds the last time reached (for the error paths)."""
        bar = self._progress_bar(n_steps) if progress else None
        chunk = max(1, n_steps // 200)
        last = n_steps - 1
        try:
            for k in range(n_steps):
                if interrupt is not None:
                    why = interrupt()
                    if why:
                        self._interrupted(why, rec, stop_time)
                values = advance(start_time + step * k, step)
                self._t_done = start_time + step * (k + 1)
                if (k + 1) % every == 0 or k == last:
                    rec.add(self._t_done, values)
                if bar is not None and (k + 1) % chunk == 0:
                    bar.update(chunk)
        finally:
            if bar is not None:
                bar.close()

    def _auto_loop(
        self,
        auto: AutoStep,
        rec: Recorder,
        start_time: float,
        stop_time: float,
        step: float,
        n_steps: int,
        every: int,
        progress: bool,
        interrupt: Optional[Callable[[], Optional[str]]],
    ) -> None:
        """The run loop of ``step='auto'``: :meth:`_loop`'s output points (the same times, the
        same values as ``auto(t, step)`` gives them one by one), recorded a macro step at a time:
        after each accepted step every output point it reached, interpolated in one call
        (:meth:`AutoStep.rows`). Interrupts are polled once per macro step."""
        bar = self._progress_bar(n_steps) if progress else None
        k = np.arange(n_steps)
        times = start_time + step * (k + 1)  # the output times of _loop, bit for bit
        targets = (start_time + step * k) + step  # where _loop's auto(t, step) interpolates
        keep = ((k + 1) % every == 0) | (k == n_steps - 1)
        tol = 1e-9 * np.maximum(1.0, np.abs(targets))
        cols = rec.col_idx
        done = 0  # output points emitted
        try:
            while done < n_steps:
                if interrupt is not None:
                    why = interrupt()
                    if why:
                        self._interrupted(why, rec, stop_time)
                auto._macro_step()
                reached = done
                while reached < n_steps and auto.t >= targets[reached] - tol[reached]:
                    reached += 1
                if reached == done:
                    continue
                sel = np.flatnonzero(keep[done:reached]) + done
                if len(sel):
                    rec.add_rows(times[sel], auto.rows(targets[sel], cols))
                if bar is not None:
                    bar.update(reached - done)
                done = reached
                self._t_done = float(times[done - 1])
        finally:
            if bar is not None:
                bar.close()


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
    adaptive: Optional[AdaptiveStep] = None,
) -> Any:
    """Build a :class:`Master` and run it once (arguments as there and in :meth:`Master.run`).

    ``progress=None`` shows a tqdm bar only when stderr is a terminal.
    """
    m = Master(
        system,
        ordering=ordering,
        order=order,
        record=record,
        iterate=iterate,
        parameter_overrides=parameter_overrides,
        base_dir=base_dir,
        record_connections=record_connections,
        initialization=initialization,
        adaptive=adaptive,
    )
    return m.run(
        stop_time,
        step,
        start_time=start_time,
        progress=progress,
        output_csv=output_csv,
        sink=sink,
        record_every=record_every,
        interrupt=interrupt,
    )
