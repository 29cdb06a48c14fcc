"""Benchmark of ``uvms sweep`` (issue 12 item 6; printed, not a timed test; docs/workspace_maps.md).

1. A 200-case sweep (8.3.1 open loop, shoulder pitch x elbow pitch 20 x 10, 2 s at a 20 ms step)
   on a local Dask cluster of one worker and of two: wall time and speed-up.
2. Per-case overhead: the sweep's wall time per case with one worker against the same cases run
   one after another in one process without Dask (``sweep.run_case``), and against one
   ``uvms run`` of the same case (a fresh process: start-up, imports, FMU loads, run, CSV).
3. The cost of a failed case: an FMU that rejects a parameter at initialisation, a run that
   diverges (8.3.2 with the arm 30 times heavier, delayed coupling at 100 ms: an exchanged value leaves its range) and a case that kills its worker process (retried once, then
   recorded), each against an ok case.

4. What a sweep costs beyond its cases (issue 22): the cluster's start-up, Dask's own time per
   case, the client's memory (resident set before and after, and its peak), what travels per
   case (the submitted case and its result, pickled) and once per sweep (the shipped FMUs and
   system descriptors, uvms_fmu/app/sweep/ship.py).

Run: ``python benchmarks/bench_sweep.py [--cases 200] [--stop 2] [--quick] [--scale-only]``;
the 1000-case figures of docs/workspace_maps.md: ``python benchmarks/bench_sweep.py --cases 1000
--stop 0.2 --scale-only`` (parts 1 and 4 only). The machine's load average is
printed with the figures: the 2-core machine is shared, and a busy neighbour halves a speed-up.
``--quick``: a smoke run of every part (tests/test_benchmarks_smoke.py): 4 cases of 1 s, one
case per failure kind, no repeats; its figures are not the benchmark's.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms_fmu.app import sweep

REPO = Path(__file__).resolve().parents[1]

SPEC = """
[sweep]
name = "{name}"
scenario = "{base}"
metrics = ["steady_pitch_deg", "peak_mount_moment_Nm", "stable"]
steady_window = {window}
[fixed]
"scenario.stop_time" = {stop}
"scenario.step" = {step}
{fixed}
[grid]
"joint.shoulder_pitch_deg" = {{start = -60, stop = 60, num = {n1}}}
"joint.elbow_pitch_deg" = {{start = 0, stop = 120, num = {n2}}}
"""


def crash_task(case):
    """Kills its worker process (as an FMU's segmentation fault would)."""
    os.kill(os.getpid(), signal.SIGSEGV)


def write_spec(
    d: Path, name: str, n1: int, n2: int, stop=2.0, step=0.02, fixed="", base="8.3.1_downwards_still.toml", window=0.5
) -> Path:
    p = d / f"{name}.toml"
    p.write_text(
        SPEC.format(
            name=name, base=REPO / "scenarios" / base, stop=stop, step=step, fixed=fixed, n1=n1, n2=n2, window=window
        )
    )
    return p


def timed_sweep(spec, out, workers, task=sweep.run_case, scheduler=None):
    t = time.perf_counter()
    r = sweep.run_sweep(
        spec,
        out=out,
        workers=workers,
        scheduler=scheduler,
        progress=False,
        task=task,
        maps=False,
        log=lambda *a: print(*a) if str(a[0]).startswith("note:") else None,
    )
    return time.perf_counter() - t, r


def rss_mib() -> tuple[float, float]:
    """(resident set, its peak) of this process, MiB (/proc/self/status VmRSS, VmHWM)."""
    f = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        k, _, v = line.partition(":")
        if k in ("VmRSS", "VmHWM"):
            f[k] = int(v.split()[0]) / 1024
    return f.get("VmRSS", float("nan")), f.get("VmHWM", float("nan"))


def startup_s(workers: int) -> float:
    """Wall time to start a local cluster of ``workers`` as run_sweep does, connect, and close it."""
    import logging

    from distributed import Client, LocalCluster

    t = time.perf_counter()
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.CRITICAL,
        ) as c,
        Client(c) as cl,
    ):
        cl.wait_for_workers(workers)
    return time.perf_counter() - t


def shared_cluster():
    """One local cluster (1 worker) with the sweep's scheduler settings, for --quick: the failure
    kinds then share its start-up instead of starting a cluster each."""
    import logging

    import dask
    from distributed import LocalCluster

    with dask.config.set({**sweep.SCHEDULER_CONFIG, **sweep.WORKER_CONFIG}):
        return LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=200, help="cases of the speed-up sweep (default 200: 20 x 10)")
    ap.add_argument("--stop", type=float, default=2.0, help="stop time of each case, s (default 2)")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 4 cases of 1 s, no repeats")
    ap.add_argument("--scale-only", action="store_true", help="parts 1 and 4 only (the speed-up, the costs per case)")
    args = ap.parse_args()
    n = 4 if args.quick else args.cases
    n1 = 40 if n >= 1000 else 20 if n >= 20 else (2 if args.quick else n)
    n2 = max(1, n // n1)
    stop = 1.0 if args.quick else args.stop  # s, each case
    nk = 1 if args.quick else 2  # grid nk x nk of each failure kind
    from uvms_fmu.app.system import FMU_DIR, ensure_built

    ensure_built(FMU_DIR)
    d = Path(tempfile.mkdtemp(prefix="uvms_bench_sweep_"))
    print(
        f"# bench_sweep  {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}  {platform.node()}  {os.cpu_count()} cores  "
        f"python {platform.python_version()}"
    )
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    try:
        spec = write_spec(d, "speed", n1, n2, stop=stop, window=min(0.5, stop / 2))
        ncase = n1 * n2
        # the serial loop, before and after the one-worker sweep (the machine's load drifts)
        k = 2 if args.quick else 20
        cases = sweep.build_cases(sweep.load_spec(spec))[:k]
        sweep.run_case(cases[0])  # the first FMU load of a process imports the FMU bundle: not counted

        def serial_pass():
            t = time.perf_counter()
            for c in cases:
                sweep.run_case(c)
            return (time.perf_counter() - t) / k

        s_before = serial_pass()
        # 1. speed-up
        t = time.perf_counter()
        all_cases = sweep.build_cases(sweep.load_spec(spec))
        t_build = time.perf_counter() - t
        rss0 = rss_mib()
        w1, r1 = timed_sweep(spec, d / "w1", 1)
        la1 = os.getloadavg()[0]
        rss1 = rss_mib()
        s_after = serial_pass()
        w2, r2 = timed_sweep(spec, d / "w2", 2)
        la2 = os.getloadavg()[0]
        rss2 = rss_mib()
        assert r1.failed == 0 and r2.failed == 0, (r1.frame["error"].unique(), r2.frame["error"].unique())
        same = all(
            np.array_equal(r1.frame[m].to_numpy(), r2.frame[m].to_numpy())
            for m in ("steady_pitch_deg", "peak_mount_moment_Nm")
        )
        print(f"\n## {ncase}-case sweep ({stop:g} s at 20 ms each), local cluster")
        print(f"{'workers':>8s} {'wall s':>8s} {'s/case':>8s} {'in-task s/case':>15s} {'load avg':>9s}")
        print(f"{1:8d} {w1:8.1f} {w1 / ncase:8.3f} {r1.frame['wall_s'].mean():15.3f} {la1:9.2f}")
        print(f"{2:8d} {w2:8.1f} {w2 / ncase:8.3f} {r2.frame['wall_s'].mean():15.3f} {la2:9.2f}")
        print(f"speed-up 2 vs 1 worker: {w1 / w2:.2f} (target >= 1.8); tables identical: {same}")

        # 4. beyond the cases: start-up, Dask's time per case, client memory, what travels
        from uvms_fmu.app.sweep import ship

        up1 = startup_s(1)
        in1 = r1.frame["wall_s"].mean()
        shipped = [{**c, "ship": {"prefix": "uvms-blob-0123abcd-", "system": "0" * 64}} for c in all_cases]
        sent = np.array([len(pickle.dumps(c, protocol=5)) for c in shipped])
        recs = [sweep.Store(d / "w1" / "speed").get(c["key"]) for c in all_cases]
        back = np.array([len(pickle.dumps({k: v for k, v in r.items() if k != "finished"}, protocol=5)) for r in recs])
        print(f"\n## beyond the cases ({ncase} cases, 1 worker unless said)")
        print(
            f"building the {ncase} cases on the client   {t_build:8.2f} s ({1e3 * t_build / ncase:.2f} ms per case; part of the wall time)"
        )
        print(f"local cluster start-up and close, 1 worker  {up1:8.2f} s (once per sweep)")
        print(f"time per case, wall / cases             {w1 / ncase:8.4f} s;  in its task {in1:.4f} s")
        print(
            f"Dask's own time per case                {w1 / ncase - in1:8.4f} s with the start-up, "
            f"{(w1 - up1 - t_build) / ncase - in1:.4f} s without it and the case building "
            f"({100 * ((w1 - up1 - t_build) / ncase - in1) / in1:+.1f} % of the task)"
        )
        print(
            f"client memory, resident MiB             before {rss0[0]:.0f}, after 1 worker {rss1[0]:.0f}, after 2 workers "
            f"{rss2[0]:.0f}; peak {rss2[1]:.0f}"
        )
        print(
            f"travels per case, pickled bytes         case to the worker {sent.mean():.0f} (min {sent.min()}, max "
            f"{sent.max()}); result back {back.mean():.0f}"
        )
        print(
            f"travels once per sweep (to the scheduler, then once per worker host)  {ship.shipped_bytes(all_cases)} bytes "
            "(the system's FMUs and descriptor)"
        )
        if args.scale_only:
            print(f"\nload average at end: {os.getloadavg()[0]:.2f}")
            return

        # 2. per-case overhead
        serial = 0.5 * (s_before + s_after)
        sweep.write_case_file(cases[1], d / "case.toml")
        reps = 1 if args.quick else 5
        runs = []
        for _ in range(reps):
            t = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "uvms_fmu",
                    "run",
                    str(d / "case.toml"),
                    "--out",
                    str(d / "run"),
                    "--no-plot",
                    "--quiet",
                ],
                check=True,
                capture_output=True,
            )
            runs.append(time.perf_counter() - t)
        uvms_run = float(np.median(runs))
        per_case = w1 / ncase
        print("\n## per-case cost (one worker)")
        print(f"sweep, 1 worker, wall / cases       {per_case:8.3f} s")
        in_task = r1.frame["wall_s"].mean()
        print(
            f"  of which the case in its task       {in_task:8.3f} s;  Dask, store, start-up: {per_case - in_task:.3f} s "
            f"({100 * (per_case / in_task - 1):+.1f} % of the task, measured in the same run)"
        )
        print(
            f"serial run_case in one process      {serial:8.3f} s   (before / after the sweep: {s_before:.3f} / {s_after:.3f} s; "
            f"sweep overhead {100 * (per_case / serial - 1):+.1f} %)"
        )
        print(
            f"one `uvms run` of the same case     {uvms_run:8.3f} s   (sweep / uvms run = {per_case / uvms_run:.2f}; "
            f"overhead against it {100 * (per_case / uvms_run - 1):+.1f} %, target <= +10 %)"
        )

        # 3. failed cases
        nc = nk * nk
        shared = shared_cluster() if args.quick else None
        where = "one local cluster for all kinds" if shared else "a local cluster each"
        print(f"\n## cost of a failed case ({where}, 1 worker; {nc} cases each)")
        kinds = {
            "ok (reference)": (write_spec(d, "ok", nk, nk, stop=stop), sweep.run_case),
            "FMU rejects a parameter at initialisation": (
                write_spec(d, "init", nk, nk, stop=stop, fixed='"fmu_parameters.vehicle.n_substeps" = 0'),
                sweep.run_case,
            ),
            "diverges (an exchanged value leaves its range)": (
                write_spec(
                    d,
                    "div",
                    nk,
                    nk,
                    stop=20.0,
                    step=0.1,
                    fixed='"scenario.coupling" = "delayed"\n'
                    '"parameters.orion7r.mass_air" = 1620.0\n"parameters.orion7r.mass_water" = 1140.0\n'
                    '"parameters.orion7r.gripper_mass" = 180.0',
                    base="8.3.2_downwards_moving.toml",
                ),
                sweep.run_case,
            ),
            "kills its worker (retried once)": (write_spec(d, "crash", nk, nk, stop=stop), crash_task),
        }
        print(f"{'case kind':44s} {'wall s':>8s} {'vs ok, s/case':>14s}  status / error")
        w_ok = None
        for label, (sp, task) in kinds.items():
            w, r = timed_sweep(sp, d / sp.stem, 1, task=task, scheduler=shared and shared.scheduler_address)
            w_ok = w if w_ok is None else w_ok
            err = r.frame["error"].iloc[0][:100] if r.failed else ""
            print(f"{label:44s} {w:8.1f} {(w - w_ok) / nc:+14.3f}  {r.failed}/{nc} failed {err}")
        if shared is not None:
            shared.close()
        print(f"\nload average at end: {os.getloadavg()[0]:.2f}")
    finally:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main()
