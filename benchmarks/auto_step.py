"""Fixed macro steps against the error-controlled step (step = "auto") on the thesis scenarios.

For each scenario (default: the five of ch. 8, 60 s, the default coupling, Gauss-Seidel): the fixed
10 ms step, the fixed steps of ``--fixed-steps`` (default none; ``--compare`` gives the list of
docs/benchmarks.md) and ``step = "auto"`` at each tolerance: CPU time of the master run
(``simulate``: instantiation, initialisation, stepping, recording; best of ``--repeat``), the same
minus the run's set-up (a run to the first output point: what the stepping and recording cost),
the max roll, pitch and yaw error against the monolithic reference (uvms_fmu.app.reference, DOP853
at rtol 1e-10) at the run's own output times, and for "auto" the steps accepted and rejected, their
mean length and the step evaluations (fixed: one per step; auto: three per attempt, one of H and
two of H/2: the machine-independent cost). With fixed steps compared, each auto row names the
cheapest fixed step (least stepping CPU) whose error meets the tolerance and the ratio of the two
(the issue 21 item 3 measure: >= 1.5 wanted). Also the error estimate of step doubling against
the true error (``--estimate``, 8.3.2 over 20 s or ``--stop-time``: fixed runs at H and H/2; the
largest difference of the two, which the doubling estimate is per step, against the error of each
against the reference), the measurement behind the choice of estimator (uvms_fmu.cosim.adaptive).

    python benchmarks/auto_step.py [--tolerances 1e-4 1e-5] [--scenarios 8.3.2_downwards_moving.toml]
                                   [--fixed-steps 0.05 0.1 | --compare] [--stop-time 60] [--repeat 1]
                                   [--fmus DIR] [--quick]

(--quick: a smoke run, tests/test_benchmarks_smoke.py: 8.3.2 over 2 s at 1e-4 rad with the fixed
steps 0.02 and 0.1 s, and with --estimate H = 0.2 and 0.1 s over 2 s; not the benchmark's figures.)
"""

from __future__ import annotations

import argparse
import logging
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms_fmu.app import scenario
from uvms_fmu.app.system import SSD_NAME, build_all
from uvms_fmu.cosim import master

_simulate = master.simulate
_WALL = []
_CPU = []  # CPU time of this process: what other jobs on a shared machine do not enter


def _timed_simulate(*args, **kw):
    """master.simulate, timed: the wall time of the co-simulation alone (scenario.run also reads
    every FMU's model description to check the connectors, about as long again)."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        return _simulate(*args, **kw)
    finally:
        _WALL.append(time.perf_counter() - t0)
        _CPU.append(time.process_time() - c0)


THESIS = tuple(f"{name}.toml" for name in scenario.THESIS)  # the five thesis scenarios of ch. 8


class _Steps(logging.Handler):
    """Catches the master's step='auto' summary (accepted, rejected, mean step)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.last = None

    def emit(self, record):
        m = re.search(r"(\d+) steps accepted .*mean ([\d.e+-]+) s\), (\d+) rejected", record.getMessage())
        if m:
            self.last = (int(m.group(1)), float(m.group(2)), int(m.group(3)))


def attitude_error(res, ref) -> float:
    """Max |roll|, |pitch|, |yaw| error, rad (yaw wrapped to (-pi, pi])."""
    out = 0.0
    for a in ("roll", "pitch", "yaw"):
        d = res[f"vehicle.euler.{a}"] - ref[f"vehicle.euler.{a}"]
        d = (d + np.pi) % (2 * np.pi) - np.pi
        out = max(out, float(np.abs(d).max()))
    return out


#: the fixed steps of --compare (s): multiples of the 10 ms output grid and the 8 ms step that
#: meets 1e-5 rad in the yaw of 8.2.2 (docs/benchmarks.md)
COMPARE_STEPS = (0.008, 0.02, 0.04, 0.05, 0.06, 0.08, 0.1, 0.12)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tolerances", type=float, nargs="+", default=[1e-4, 1e-5], help="auto-step tolerances, rad")
    ap.add_argument("--scenarios", nargs="+", default=list(THESIS))
    ap.add_argument("--fixed-steps", type=float, nargs="*", default=[], help="fixed steps to compare, s")
    ap.add_argument("--compare", action="store_true", help=f"--fixed-steps {' '.join(map(str, COMPARE_STEPS))}")
    ap.add_argument("--stop-time", type=float, default=None, help="s (default: the scenario's, 60 s)")
    ap.add_argument("--repeat", type=int, default=1, help="CPU time = best of N runs")
    ap.add_argument("--fmus", type=Path, default=Path(tempfile.gettempdir()) / "uvms_auto_step_fmus")
    ap.add_argument("--estimate", action="store_true", help="only the estimator measurement")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 8.3.2, 2 s, 1e-4 rad")
    a = ap.parse_args(argv)
    if a.quick:
        a.scenarios, a.stop_time, a.tolerances = ["8.3.2_downwards_moving.toml"], a.stop_time or 2.0, [1e-4]
        a.fixed_steps = a.fixed_steps or [0.02, 0.1]
    if a.compare:
        a.fixed_steps = list(COMPARE_STEPS)
    if not (a.fmus / SSD_NAME).is_file():
        build_all(a.fmus)
    if a.estimate:
        scn = scenario.load_scenario("8.3.2_downwards_moving.toml")
        print(
            f"{'H s':>6s} {'max|y_H - y_H/2| rad':>21s} {'err(y_H) rad':>13s} {'err(y_H/2) rad':>15s} {'diff/err(y_H)':>13s}"
        )
        T = a.stop_time or 20.0
        for H in (0.2, 0.1) if a.quick else (0.2, 0.1, 0.04, 0.02):
            r1 = scenario.run(scn, system=a.fmus / SSD_NAME, progress=False, stop_time=T, step=H)
            r2 = scenario.run(scn, system=a.fmus / SSD_NAME, progress=False, stop_time=T, step=H / 2)
            ref = scenario.reference(scn, t_eval=r1["time"], stop_time=T)
            r2 = r2[::2]
            diff = max(
                float(np.abs(r1[f"vehicle.euler.{c}"] - r2[f"vehicle.euler.{c}"]).max()) for c in ("roll", "pitch")
            )
            e1, e2 = attitude_error(r1, ref), attitude_error(r2, ref)
            print(f"{H:6.3f} {diff:21.3g} {e1:13.3g} {e2:15.3g} {diff / e1:13.2f}")
        return 0
    master.simulate = _timed_simulate
    handler = _Steps()
    lg = logging.getLogger("uvms_fmu.cosim.master")
    lg.addHandler(handler)
    lg.setLevel(logging.INFO)
    print(
        f"{'scenario':28s} {'step':>12s} {'CPU s':>6s} {'RTF':>6s} {'step. CPU s':>11s} {'max r/p/y err rad':>17s} "
        f"{'accepted':>8s} {'rejected':>8s} {'mean h s':>8s} {'step evals':>10s}  cheapest fixed step meeting the tolerance"
    )
    for name in a.scenarios:
        scn = scenario.load_scenario(name)
        T = a.stop_time or scn.stop_time
        # the set-up of a run (instantiation, initialisation, one output point), subtracted; the
        # first run of the process also imports the FMUs' bundles (not counted anywhere)
        for _ in range(1 + max(1, a.repeat)):
            scenario.run(scn, system=a.fmus / SSD_NAME, progress=False, stop_time=0.01, step=0.01)
        setup = min(_CPU[-max(1, a.repeat) :])
        fixed = {}  # step -> (stepping CPU, error)
        for step in [0.01] + [h for h in a.fixed_steps if h != 0.01] + [("auto", tol) for tol in a.tolerances]:
            auto = isinstance(step, tuple)
            best_cpu = np.inf
            for _ in range(a.repeat):
                res = scenario.run(
                    scn,
                    system=a.fmus / SSD_NAME,
                    progress=False,
                    stop_time=T,
                    step="auto" if auto else step,
                    tolerance=step[1] if auto else None,
                )
                best_cpu = min(best_cpu, _CPU[-1])
            ref = scenario.reference(scn, t_eval=res["time"], stop_time=T)
            err = attitude_error(res, ref)
            stepping = best_cpu - setup
            rtf = T / best_cpu
            if not auto:
                fixed[step] = (stepping, err)
                n = int(round(T / step))
                label = f"{step * 1000:g} ms"
                print(
                    f"{scn.slug:28s} {label:>12s} {best_cpu:6.2f} {rtf:6.1f} {stepping:11.3f} {err:17.3g} {n:8d} {0:8d} {step:8.4f} {n:10d}"
                )
                continue
            tol = step[1]
            acc, mean_h, rej = handler.last
            meets = {h: c for h, (c, e) in fixed.items() if e <= tol}
            cheapest = ""
            if len(fixed) > 1:
                if meets:
                    h = min(meets, key=meets.get)
                    cheapest = f"  {h * 1000:g} ms: {meets[h]:.3f} s, {meets[h] / stepping:.2f}x the auto step's"
                else:
                    cheapest = "  none of those compared"
            print(
                f"{scn.slug:28s} {f'auto {tol:g}':>12s} {best_cpu:6.2f} {rtf:6.1f} {stepping:11.3f} {err:17.3g} {acc:8d} {rej:8d} {mean_h:8.4f} {3 * (acc + rej):10d}{cheapest}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
