"""`uvms view`'s page (issue 24 item 4): file size, open time and frame rate in headless Chromium.

For each page: the HTML file's size; its open time in a fresh headless Chromium (the first page
of a new browser, as a user opening the file gets), from navigation to the page API's
``window.uvmsView.ready``, measured by the page itself (``timing.ready_ms``,
``performance.now()`` counts from the navigation's start) with its breakdown (three.js and the
viewer's script parsed and run up to the viewer's first line ``module``; the inline data parsed
``parsed``; the base64 blocks decoded ``decoded``; the scene built ``scenes``; the plots drawn
``plots``; the first frame rendered ``render``), the CPU time of the browser's processes over the
same span (every process of the browser's tree, from /proc), best, median and worst of ``--runs``; then
the frame rate while playing at 1x for ``--play`` s (frames drawn per second of wall time, the
page's own count, ``uvmsView.playStats()``, and the mean and largest time a frame's drawing took).

The pages: a synthetic 60 s result at 10 ms (6001 rows) with every column the viewer draws (DP
thrust and reference, contact forces, the arm; the scene of int_valve_turn.toml), alone and two
side by side; and any result files given on the command line (e.g. a real
``uvms run scenarios/dp/8.2.2_extended_moving_dp_measured.toml``).

Run: python benchmarks/bench_view.py [RESULTS ...] [--runs 5] [--play 3]
     python benchmarks/bench_view.py --quick     (tests/test_benchmarks_smoke.py: one page of 2 s of rows,
                                                  1 run, 0.3 s of play; not the benchmark's figures)
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from uvms_fmu.app.browser import Chromium


def _tree_cpu_s(pid: int) -> float:
    """utime + stime of ``pid`` and every descendant (s), from /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    children: dict[int, list[int]] = {}
    stats: dict[int, float] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            raw = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        rest = raw.rsplit(")", 1)[1].split()
        ppid, ut, st = int(rest[1]), int(rest[11]), int(rest[12])
        children.setdefault(ppid, []).append(int(d))
        stats[int(d)] = (ut + st) / tick
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += stats.get(p, 0.0)
        todo += children.get(p, [])
    return total


def open_once(html: Path, play_s: float) -> dict:
    """One fresh browser: open ``html``, wait for ready, play at 1x for ``play_s`` s."""
    with Chromium(width=1400, height=800) as b:
        page = b.new_page()
        page.open(html.with_name("blank.html"))  # a warm tab, an empty page
        cpu0 = _tree_cpu_s(b.proc.pid)
        page.open(html, timeout=120)
        page.wait_for("window.uvmsView && window.uvmsView.ready", timeout=120, poll=0.01)
        cpu = _tree_cpu_s(b.proc.pid) - cpu0
        timing = page.evaluate("window.uvmsView.timing")
        page.evaluate("window.uvmsView.setSpeed(1)")
        page.evaluate("window.uvmsView.play()")
        time.sleep(play_s)
        stats = page.evaluate("window.uvmsView.playStats()")
        page.evaluate("window.uvmsView.pause()")
        if b.errors:
            raise SystemExit(f"{html}: the page reported errors: {b.errors}")
    return {"timing": timing, "cpu_s": cpu, "play": stats}


def pages(folder: Path, stop: float, given: list[str], pair: bool = True) -> list[tuple[str, Path, int]]:
    """(label, html, rows) of the pages measured."""
    import math

    import numpy as np

    from uvms_fmu.app import signals as sg
    from uvms_fmu.app.scenario import SCENARIO_DIR
    from uvms_fmu.app.view import write_view
    from uvms_fmu.cosim.results import Results

    n = int(round(stop / 0.01)) + 1
    t = np.arange(n) * 0.01
    w = 2 * math.pi / 20.0
    cols = {"time": t}
    groups = [
        (sg.POSITION, 0.3, 0.0),
        (sg.EULER, 0.05, 0.0),
        (sg.Q, 0.2, None),
        (sg.TAU_MANIPULATOR, 100.0, 0.0),
        (sg.THRUSTER_FORCE, 150.0, -40.0),
        (sg.REFERENCE_POSE, 0.01, 0.0),
        (sg.NORMAL_FORCE, 200.0, 0.0),
        (sg.TIP_NED, 0.05, 0.0),
    ]
    q0 = np.radians([0, -45, 100, 0, -55, -90])
    for g, amp, off in groups:
        for k, name in enumerate(g.names):
            base = q0[k] if off is None else off
            cols[name] = base + amp * np.sin(w * t + k)
    res = Results.from_columns(cols)
    scn = SCENARIO_DIR / "int_valve_turn.toml"
    out = []
    one, _ = write_view([res], folder / "synthetic.html", scenarios=[scn])
    out.append((f"synthetic {stop:g} s at 10 ms, every drawn column", one, n))
    if pair:
        two, _ = write_view([res, res], folder / "synthetic2.html", labels=["A", "B"], scenarios=[scn, scn])
        out.append(("the same two side by side", two, 2 * n))
    for k, p in enumerate(given):
        html, items = write_view([p], folder / f"given{k}.html")
        out.append((str(p), html, len(items[0].blocks["t"])))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="*", help="result files (CSV or npz) to measure too")
    ap.add_argument("--runs", type=int, default=5, help="fresh browsers per page (default 5)")
    ap.add_argument("--play", type=float, default=3.0, help="seconds of play at 1x (default 3)")
    ap.add_argument("--quick", action="store_true", help="smoke run: one page of 2 s of rows, 1 run, 0.3 s of play")
    a = ap.parse_args(argv)
    stop, runs, play = (2.0, 1, 0.3) if a.quick else (60.0, a.runs, a.play)
    load = os.getloadavg()
    print(f"# {platform.node()}, {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "blank.html").write_text("<!doctype html><title>blank</title>")
        t0 = time.perf_counter()
        todo = pages(folder, stop, a.results, pair=not a.quick)
        print(f"# pages written in {time.perf_counter() - t0:.1f} s")
        print(
            "| page | rows | size MB | ready ms (best, median, worst) | CPU s (median) | breakdown ms (median run) | fps | draw ms (mean, max) |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for label, html, rows in todo:
            got = [open_once(html, play) for _ in range(runs)]
            ready = sorted(g["timing"]["ready_ms"] for g in got)
            med = sorted(got, key=lambda g: g["timing"]["ready_ms"])[len(got) // 2]
            tm = med["timing"]
            marks = ("module", "parsed", "decoded", "scenes", "plots", "render", "ready")
            prev, parts = 0.0, []
            for m in marks:
                v = tm[f"{m}_ms"]
                parts.append(f"{m} {v - prev:.0f}")
                prev = v
            fps = statistics.median(g["play"]["fps"] for g in got)
            dm = statistics.median(g["play"]["draw_mean_ms"] for g in got)
            dx = max(g["play"]["draw_max_ms"] for g in got)
            cpu = statistics.median(g["cpu_s"] for g in got)
            print(
                f"| {label} | {rows} | {html.stat().st_size / 1e6:.2f} | {ready[0]:.0f}, {statistics.median(ready):.0f}, {ready[-1]:.0f} "
                f"| {cpu:.2f} | {', '.join(parts)} | {fps:.0f} | {dm:.1f}, {dx:.0f} |",
                flush=True,
            )
    load = os.getloadavg()
    print(f"# load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
