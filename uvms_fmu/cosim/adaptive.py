"""The error-controlled macro step (``step='auto'``): step doubling with FMU state rollback.

Each macro step from ``t`` with a candidate length ``H``:

1. every FMU's state is saved (``fmi2GetFMUstate``), with the master's value array;
2. one step of ``H`` gives the checked variables ``y_H``;
3. the state is restored (``fmi2SetFMUstate``) and two steps of ``H/2`` give ``y_H/2`` (and
   the values at the midpoint);
4. the error estimate is ``e = max_i |y_H/2,i - y_H,i| / (tol_H + rel_tol |y_H/2,i|)``: the
   difference of the two solutions, which for a scheme of global order p is ``(2^p - 1)``
   times the local error of the finer one (3 for p = 2), so it bounds that error
   conservatively. With ``control='global'`` (default) the bound is the tolerance's share of
   the step, ``tol_H = tolerance * H / (t_stop - t_0)`` (error per unit step): the local
   errors, summed over the run, stay within ``tolerance``, which is then a bound on the
   accumulated error (where the dynamics do not amplify it); with ``control='local'``,
   ``tol_H = tolerance`` per step;
5. ``e <= 1``: accepted, the system continues from the two half steps; else rejected: the
   state is restored and the step retried shorter. The next length is
   ``H * min(grow, max(shrink, safety * e^(-0.7/q) * e_prev^(0.4/q)))`` after an accepted step
   that follows another (PI control, Gustafsson 1991, Hairer-Wanner II section IV.2; ``e_prev``
   the previous accepted step's ``e``), ``H * min(grow, max(shrink, safety * e^(-1/q)))``
   otherwise (``controller='i'``: always), with ``e ~ H^q`` (``q = p`` with 'global', ``p + 1``
   with 'local'), kept within ``[h_min, h_max]``, not beyond the stop time and ending on each
   of ``breakpoints`` (times where an input of the FMUs has a kink, e.g. the start and end of
   the arm's constant-rate motion: a step across one has an error of lower order, which the
   estimate then meets by shrinking the step around it). A step that fails at ``h_min`` raises
   :class:`~uvms_fmu.errors.StepSizeError`.

Rows are recorded on the fixed output grid ``t_0 + k*output_interval`` (so they compare with a
fixed-step run): a grid point inside an accepted step is the quadratic through the values at the
step's start, midpoint and end (third-order accurate in the step), a grid point a step ends on
(within 1e-9 of the step) is the value itself. The FMUs must declare
``canHandleVariableCommunicationStepSize`` and ``canGetAndSetFMUstate``; the run refuses them
otherwise.

Why step doubling (measured, docs/benchmarks.md 'Error-controlled macro step'): it needs only FMI
calls (no knowledge of what the FMUs compute, as the cosim layer must not), estimates the error
of exactly the variables the tolerance is stated on, and its estimate followed the true error
against the monolithic reference; a residual of the wrench extrapolation would need the master
to know which inputs are extrapolated and how.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from uvms_fmu.errors import StepSizeError
from uvms_fmu.cosim.instances import Instances
from uvms_fmu.cosim.ops import execute

__all__ = ["AdaptiveStep", "AutoStep"]


@dataclass(frozen=True)
class AdaptiveStep:
    """Options of the error-controlled macro step (module docstring).

    Attributes:
        tolerance: the bound on the estimated error of every checked variable, in that
            variable's unit (for the scenarios: rad, on roll, pitch and yaw); > 0; over the whole run
            (``control='global'``) or per macro step (``'local'``).
        control: ``'global'`` (error per unit step, default) or ``'local'`` (module docstring).
        scales: per checked variable, a factor on its bound (``tolerance*scale`` in its unit; for
            a rate whose error integrates into the checked angle over the run, ``1/(t_stop -
            t_0)``); ``None``: all 1.
        vars: qualified names of the checked variables (connected or recorded); ``None``:
            every connection source.
        output_interval: the output grid, s (rows at ``t_0 + k*output_interval``); > 0 and
            dividing the run.
        rel_tol: relative part of the bound (``tolerance + rel_tol*|x|``), >= 0.
        h_initial: the first candidate step, s (default ``output_interval``).
        h_min, h_max: limits of the macro step, s (default ``h_max``: 10 ``output_interval``:
            above about 0.15 s the step-doubling estimate misses part of the UVMS coupling's
            error while the arm moves; measured on 8.3.2 over 4 s at 1e-5 rad, max pitch error
            1.7e-5 rad with steps up to 0.23 s (h_max 0.5 s), 1.7e-6 rad with h_max 0.1 s; with
            the PI controller 1.34e-5, 1.02e-5 and 1.73e-6 rad with h_max 0.5, 0.2 and 0.1 s).
        safety: factor on the predicted step, in (0, 1].
        grow, shrink: limits of the step ratio between two steps (``grow`` > 1, 0 < ``shrink`` < 1).
            ``grow`` = 1.25: the UVMS coupling's error jumps when the step grows fast (the arm's
            wrench rate assumes the next step as long as the last); measured on 8.1 over 10 s at
            1e-5 rad: 71 accepted and 57 rejected steps with 2.0, 66 and 36 with 1.5, 65 and 9
            with 1.25.
        replay: the ``accepted`` steps ``(t, H)`` of an earlier run: taken as they are (two
            half steps each, no error estimate, no rollback), to reproduce that run or to check
            that its rejected attempts left no trace (tests/test_auto_step.py).
        order: global order p of the coupling scheme (the exponent of the controller is 1/(p+1));
            2 for the scenarios' default coupling (tests/test_scenarios.py measures it).
        estimate: ``'difference'`` (default: ``e`` from ``|y_H/2 - y_H|``, conservative) or
            ``'richardson'`` (that difference / (2^p - 1), the finer solution's own error if the
            error were asymptotic; measured too optimistic on 8.2.2's yaw and 8.3.2: 2.4e-5 and
            1.0e-5 rad at 1e-5, docs/benchmarks.md).
        controller: ``'pi'`` (default) or ``'i'`` (module docstring, step 5).
        breakpoints: times (s) every macro step ends on (module docstring, step 5).
    """

    tolerance: float
    vars: Optional[tuple[str, ...]] = None
    control: str = "global"
    scales: Optional[tuple[float, ...]] = None
    output_interval: float = 0.01
    rel_tol: float = 0.0
    h_initial: Optional[float] = None
    h_min: float = 1e-4
    h_max: Optional[float] = None
    safety: float = 0.9
    grow: float = 1.25
    shrink: float = 0.2
    order: int = 2
    replay: Optional[tuple[tuple[float, float], ...]] = None
    estimate: str = "difference"
    controller: str = "pi"
    breakpoints: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        def bad(name: str, value, need: str) -> ValueError:
            return ValueError(
                f"AdaptiveStep.{name} = {value!r}{' s' if name.startswith(('h_', 'output')) else ''} must be {need}"
            )

        num = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)  # noqa: E731
        if not (num(self.tolerance) and self.tolerance > 0):
            raise bad("tolerance", self.tolerance, "a positive finite number (the unit of the checked variables)")
        if self.scales is not None and (
            self.vars is None or len(self.scales) != len(self.vars) or not all(num(x) and x > 0 for x in self.scales)
        ):
            raise bad("scales", self.scales, "positive numbers, one per variable of vars")
        if self.control not in ("global", "local"):
            raise ValueError(f"AdaptiveStep.control = {self.control!r} not 'global' or 'local'")
        if not (num(self.output_interval) and self.output_interval > 0):
            raise bad("output_interval", self.output_interval, "a positive finite number")
        if not (num(self.rel_tol) and self.rel_tol >= 0):
            raise bad("rel_tol", self.rel_tol, ">= 0")
        if not (num(self.h_min) and self.h_min > 0):
            raise bad("h_min", self.h_min, "a positive finite number")
        for name in ("h_initial", "h_max"):
            v = getattr(self, name)
            if v is not None and not (num(v) and v >= self.h_min):
                raise bad(name, v, f">= h_min = {self.h_min!r} s")
        if self.h_initial is not None and self.h_max is not None and self.h_initial > self.h_max:
            raise bad("h_initial", self.h_initial, f"<= h_max = {self.h_max!r} s")
        if not (num(self.safety) and 0 < self.safety <= 1):
            raise bad("safety", self.safety, "in (0, 1]")
        if not (num(self.grow) and self.grow > 1):
            raise bad("grow", self.grow, "> 1")
        if not (num(self.shrink) and 0 < self.shrink < 1):
            raise bad("shrink", self.shrink, "in (0, 1)")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or self.order < 1:
            raise bad("order", self.order, "an integer >= 1")
        if not all(num(b) for b in self.breakpoints):
            raise bad("breakpoints", self.breakpoints, "finite times in s")
        if self.estimate not in ("difference", "richardson"):
            raise ValueError(f"AdaptiveStep.estimate = {self.estimate!r} not 'difference' or 'richardson'")
        if self.controller not in ("i", "pi"):
            raise ValueError(f"AdaptiveStep.controller = {self.controller!r} not 'i' or 'pi'")

    @property
    def max_step(self) -> float:
        return self.h_max if self.h_max is not None else 10.0 * self.output_interval


class AutoStep:
    """The step strategy of ``step='auto'`` (plugs into the master's run loop like
    :class:`~uvms_fmu.cosim.master.PlainStep`): ``__call__(t, h)`` advances the system to at
    least ``t + h`` with error-controlled steps and returns the values at ``t + h``.

    ``accepted`` and ``rejected`` list the ``(t, H)`` of every accepted and rejected step.
    """

    def __init__(
        self,
        step_ops: Sequence,
        vals: np.ndarray,
        instances: Instances,
        options: AdaptiveStep,
        check_idx: np.ndarray,
        check_names: Sequence[str],
        start_time: float,
        stop_time: float,
    ):
        self.ops, self.vals, self.instances, self.opt = list(step_ops), vals, instances, options
        self.check_idx, self.check_names = check_idx, list(check_names)
        self.stop_time = stop_time
        self.t = start_time  # time the FMUs have reached
        self.h = min(options.h_initial or options.output_interval, options.max_step)
        self.expo = -1.0 / (options.order + (1 if options.control == "local" else 0))
        self.span = stop_time - start_time
        self.scale = np.ones(len(check_idx)) if options.scales is None else np.asarray(options.scales, float)
        n = len(vals)
        # the last accepted step: times and value arrays at start, midpoint, end
        self.t0 = self.tm = self.t1 = start_time
        self.y0, self.ym, self.y1 = np.zeros(n), np.zeros(n), vals.copy()
        self.out = np.zeros(n)
        self.accepted: list[tuple[float, float]] = []
        self.rejected: list[tuple[float, float]] = []
        self.max_error = 0.0  # largest accepted error ratio
        self.breaks = sorted(b for b in options.breakpoints if start_time < b < stop_time)
        # the estimate of the accepted (two half steps) solution's own error: the difference, or
        # the difference / (2^p - 1) (Richardson: the finer solution's share of it)
        self.divide = 2.0**options.order - 1.0 if options.estimate == "richardson" else 1.0
        self.err_prev: Optional[float] = None  # the last accepted step's error ratio (PI control)

    def __call__(self, t: float, h: float) -> np.ndarray:
        target = t + h
        tol_t = 1e-9 * max(1.0, abs(target))
        while self.t < target - tol_t:
            self._macro_step()
        if abs(target - self.t1) <= tol_t:
            return self.y1
        # quadratic (Lagrange) through (t0, y0), (tm, ym), (t1, y1)
        t0, tm, t1 = self.t0, self.tm, self.t1
        l0 = (target - tm) * (target - t1) / ((t0 - tm) * (t0 - t1))
        lm = (target - t0) * (target - t1) / ((tm - t0) * (tm - t1))
        l1 = (target - t0) * (target - tm) / ((t1 - t0) * (t1 - tm))
        np.multiply(self.y0, l0, out=self.out)
        self.out += lm * self.ym
        self.out += l1 * self.y1
        return self.out

    def rows(self, targets: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The values of slots ``cols`` at the output times ``targets`` (s), all within the last
        accepted step: as :meth:`__call__` gives them one by one (the end value itself at the
        step's end, else the quadratic), one row per time."""
        t0, tm, t1 = self.t0, self.tm, self.t1
        y1 = self.y1[cols]
        end = np.abs(targets - t1) <= 1e-9 * np.maximum(1.0, np.abs(targets))
        if end.all():
            return np.broadcast_to(y1, (len(targets), len(cols)))
        l0 = (targets - tm) * (targets - t1) / ((t0 - tm) * (t0 - t1))
        lm = (targets - t0) * (targets - t1) / ((tm - t0) * (tm - t1))
        l1 = (targets - t0) * (targets - tm) / ((t1 - t0) * (t1 - tm))
        out = np.multiply.outer(l0, self.y0[cols])
        out += np.multiply.outer(lm, self.ym[cols])
        out += np.multiply.outer(l1, y1)
        out[end] = y1
        return out

    def _replay_step(self) -> None:
        t, h = self.opt.replay[len(self.accepted)]
        if t != self.t:
            raise ValueError(
                f"AdaptiveStep.replay: step {len(self.accepted)} starts at t = {t!r} s, the run is at {self.t!r} s"
            )
        y_start = self.vals.copy()
        execute(self.ops, t, 0.5 * h, 0)
        mid = self.vals.copy()
        execute(self.ops, t + 0.5 * h, 0.5 * h, 0)
        self.accepted.append((t, h))
        self.y0, self.ym, self.y1 = y_start, mid, self.vals.copy()
        self.t0, self.tm, self.t1 = t, t + 0.5 * h, t + h
        self.t = t + h
        if abs(self.t - self.stop_time) <= 1e-9 * max(1.0, abs(self.stop_time)):
            self.t = self.t1 = self.stop_time

    def _macro_step(self) -> None:
        if self.opt.replay is not None:
            return self._replay_step()
        opt, vals, inst, ops = self.opt, self.vals, self.instances, self.ops
        t = self.t
        # the next breakpoint ahead (a kink of an input the FMUs know of) ends the step, as the
        # stop time does
        end = self.stop_time
        for b in self.breaks:
            if b > t + opt.h_min:
                end = min(end, b)
                break
        left = end - t
        y_start = vals.copy()
        inst.save_states("auto", t)
        while True:
            h = min(self.h, opt.max_step)
            if h >= left * (1 - 1e-9) or left - h < opt.h_min:
                h = left  # land on the stop time, no sliver step
            execute(ops, t, h, 0)
            big = vals[self.check_idx].copy()
            inst.restore_states("auto", t)
            vals[:] = y_start
            execute(ops, t, 0.5 * h, 0)
            mid = vals.copy()
            execute(ops, t + 0.5 * h, 0.5 * h, 0)
            fine = vals[self.check_idx]
            tol_h = opt.tolerance * h / self.span if opt.control == "global" else opt.tolerance
            ratio = np.abs(fine - big) / (tol_h * self.scale + opt.rel_tol * np.abs(fine))
            err = float(ratio.max()) / self.divide if len(ratio) else 0.0
            if err == 0.0:
                factor = opt.grow
            elif opt.controller == "pi" and self.err_prev is not None and err <= 1.0:
                # PI control (Gustafsson 1991; Hairer-Wanner II, IV.2): exponents 0.7/q and 0.4/q
                prev = max(self.err_prev, 1e-10)
                factor = min(
                    opt.grow, max(opt.shrink, opt.safety * err ** (0.7 * self.expo) * prev ** (-0.4 * self.expo))
                )
            else:
                factor = min(opt.grow, max(opt.shrink, opt.safety * err**self.expo))
            if err <= 1.0:
                self.err_prev = err
                self.accepted.append((t, h))
                self.max_error = max(self.max_error, err)
                self.y0, self.ym, self.y1 = y_start, mid, vals.copy()
                self.t0, self.tm, self.t1 = t, t + 0.5 * h, t + h
                self.t = t + h
                if h == left:
                    self.t = self.t1 = end
                if h != left or self.h <= h:  # a step cut short by a breakpoint does not set the next
                    self.h = max(opt.h_min, min(opt.max_step, h * factor))
                return
            self.rejected.append((t, h))
            if h <= opt.h_min * (1 + 1e-12):
                worst = int(np.argmax(ratio))
                raise StepSizeError(
                    f"step='auto': the macro step from t = {t:.9g} s fails its tolerance even at "
                    f"h_min = {opt.h_min:g} s: {self.check_names[worst]} differs by "
                    f"{abs(fine[worst] - big[worst]):.3g} between one step and two half steps "
                    f"(bound {tol_h:.3g} = tolerance {opt.tolerance:g}"
                    f"{f' * h / {self.span:g} s' if opt.control == 'global' else ''} + rel_tol {opt.rel_tol:g} * |x|)",
                    time=t,
                    step=h,
                    variable=self.check_names[worst],
                )
            inst.restore_states("auto", t)
            vals[:] = y_start
            self.h = max(opt.h_min, h * min(factor, 0.9))
