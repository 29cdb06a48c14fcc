"""Whole scenario runs in CPU time: the five thesis cases at their 10 ms step and at step = "auto"
(1e-5 rad), and the closed-loop systems (DP station keeping, interventions), side by side in one
process (issue 21 item 5; figures in docs/benchmarks.md).

Per scenario: the CPU time of this process for ``scenario.run`` (connector checks, instantiation,
initialisation, stepping, recording in memory; best of ``--repeat``), its wall time, the real-time
factor on CPU time, the set-up (the same run stopped after its first output point) and what is
left per macro step (CPU of the run minus the set-up, over the steps). The first run of the
process also imports every FMU's bundle; a warm-up run of each system comes first and is not
counted. ``uptime`` before and after: on the shared 2-core machine the load enters even the CPU
time (shared caches and clock).

    python benchmarks/whole_runs.py [--scenarios NAME ...] [--repeat 1] [--fmus DIR] [--quick]

(--quick: a smoke run, tests/test_benchmarks_smoke.py: 8.3.2 at 10 ms and auto, and one DP case,
each over 1 s; not the benchmark's figures. --fmus: a folder the FMUs are built into once,
outside the package's fmus/, so that an edit of the package does not rebuild them mid-run.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

from uvms_fmu.app import scenario
from uvms_fmu.app.system import build_all

THESIS = scenario.THESIS  # the five thesis scenarios of ch. 8
#: (scenario, step) rows of the full run; None: the scenario's own step
DEFAULT = (
    *[(s, None) for s in THESIS],
    *[(s, "auto") for s in THESIS],
    ("dp/8.2.2_extended_moving_dp_measured", None),
    ("dp/8.3.2_downwards_moving_dp_measured", None),
    ("int_8.3.2_downwards_moving_torque", None),
    ("int_pick_stow", None),
    ("int_push_panel", None),
    ("int_valve_turn", None),
)


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "uptime: not available"


def system_file(scn, fmus: Path) -> Path:
    """The scenario's system file, from ``fmus`` (built there) instead of the package's fmus/."""
    return fmus / Path(scn.system).name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", help="scenario names (scenarios/NAME.toml), each at its own step")
    ap.add_argument("--repeat", type=int, default=1, help="CPU time = best of N runs")
    ap.add_argument("--fmus", type=Path, default=Path(tempfile.gettempdir()) / "uvms_whole_runs_fmus")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 3 rows over 1 s")
    a = ap.parse_args(argv)
    rows = [(s, None) for s in a.scenarios] if a.scenarios else list(DEFAULT)
    stop = None
    if a.quick:
        rows = [
            ("8.3.2_downwards_moving", None),
            ("8.3.2_downwards_moving", "auto"),
            ("dp/8.3.2_downwards_moving_dp_measured", None),
        ]
        stop = 1.0
    scenarios_dir = Path(scenario.__file__).resolve().parents[3] / "scenarios"
    if not all(
        (a.fmus / Path(scenario.load_scenario(scenarios_dir / f"{s}.toml").system).name).is_file() for s, _ in rows
    ):
        build_all(a.fmus)
    print(f"before: {uptime()}")
    print(f"commit: {os.popen('git rev-parse --short HEAD 2>/dev/null').read().strip() or '?'}")
    print(
        f"{'scenario':40s} {'step':>10s} {'stop s':>6s} {'steps':>6s} {'CPU s':>7s} {'wall s':>7s} {'RTF':>6s} "
        f"{'set-up CPU s':>12s} {'per step us':>11s}"
    )
    warm = set()
    for name, step in rows:
        scn = scenario.load_scenario(scenarios_dir / f"{name}.toml")
        system = system_file(scn, a.fmus)
        T = stop or scn.stop_time
        kw = dict(step="auto", tolerance=1e-5) if step == "auto" else {}
        if system not in warm:  # the bundles' import, once per system
            scenario.run(scn, system=system, progress=False, stop_time=scn.step)
            warm.add(system)
        c0 = time.process_time()
        scenario.run(scn, system=system, progress=False, stop_time=scn.step)
        setup = time.process_time() - c0
        best, wall = float("inf"), float("inf")
        for _ in range(max(1, a.repeat)):
            c0, w0 = time.process_time(), time.perf_counter()
            scenario.run(scn, system=system, progress=False, stop_time=T, **kw)
            best, wall = min(best, time.process_time() - c0), min(wall, time.perf_counter() - w0)
        n = int(round(T / scn.step))
        label = "auto 1e-05" if step == "auto" else f"{scn.step * 1000:g} ms"
        print(
            f"{name:40s} {label:>10s} {T:6g} {n:6d} {best:7.3f} {wall:7.3f} {T / best:6.1f} {setup:12.3f} "
            f"{(best - setup) / n * 1e6:11.1f}"
        )
    print(f"after: {uptime()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
