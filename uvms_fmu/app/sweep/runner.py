"""Running a sweep: one case in a worker (:func:`run_case`), the cases on Dask (a local cluster
or a scheduler's workers) or reused from the store, interruption and resume, the table and the
maps at the end (:func:`run_sweep`); the dry run (:func:`check_sweep`).

A case that fails (an FMU error, a non-finite value, an iteration that does not converge, a
worker process that dies twice) is recorded as failed with its error and the sweep goes on; a
task lost with its worker is run again on another (the scheduler's ``allowed-failures``,
:data:`ALLOWED_FAILURES`). A worker runs a case on the FMUs and the system the client shipped
(:mod:`.ship`: by content digest, once per worker host, through the scheduler), so the workers
need only the installed package: no shared file system, no checkout, any working folder.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import time
from pathlib import Path
from typing import Any, Callable

from uvms_fmu.errors import UvmsFmuError
from uvms_fmu.app import scenario as sc
from uvms_fmu.app import sweep_metrics as sm
from uvms_fmu.app.sweep import identity as idn
from uvms_fmu.app.sweep import ship
from uvms_fmu.app.sweep.cases import build_cases, write_case_file
from uvms_fmu.app.sweep.spec import Spec, load_spec
from uvms_fmu.app.paths import writable_folder
from uvms_fmu.app.sweep.store import Store
from uvms_fmu.app.sweep.tables import table, write_table

#: a task whose worker dies is run again once on another worker before it is recorded as failed
ALLOWED_FAILURES = 1
#: the scheduler gives a worker no more tasks than it has threads (Dask's default 1.1 queues one
#: more, and a task waiting on a worker that dies counts as suspect as well as the one that killed it)
WORKER_SATURATION = 1.0
#: the scheduler settings a sweep needs (a local cluster gets them; an external scheduler needs them
#: in its environment, docs/workspace_maps.md)
SCHEDULER_CONFIG = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    "distributed.scheduler.worker-saturation": WORKER_SATURATION,
}
#: worker settings: no statistical profiler (it samples the task thread's stack every 10 ms and made
#: a 2 s case 29 % slower: 0.865 s against 0.671 s per case, benchmarks/bench_sweep.py, 2026-12-14),
#: no GIL monitor
WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False}


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def _local_raw(case: dict) -> dict:
    """The case's tables as a process of the client's install runs them without shipping: a
    system of the package's own is this install's (its FMU folder), any other the client's path;
    :func:`~uvms_fmu.app.sweep.identity.check_files` then checks the content."""
    if not case.get("package_system"):
        return case["raw"]
    from uvms_fmu.app.system import FMU_DIR

    raw = dict(case["raw"])
    raw["scenario"] = {**raw.get("scenario", {}), "system": str(FMU_DIR / case["package_system"])}
    return raw


def case_scenario(case: dict):
    """``(scenario, system)`` of a case as this process runs it: shipped (``case['ship']``, a
    worker: the scenario from the case's tables, the system from the shipped files,
    :func:`uvms_fmu.app.sweep.ship.case_system`; the client's system path only labels it), or
    on the client's files where they are (``system`` None: the scenario's own)."""
    if case.get("ship"):
        raw = dict(case["raw"])
        raw["scenario"] = {**raw.get("scenario", {}), "system": "uvms"}  # resolved below, not read
        scn = dataclasses.replace(sc.scenario_from_raw(raw, Path(case["base"])), system=Path(case["system"]))
        return scn, ship.case_system(case)
    scn = sc.scenario_from_raw(_local_raw(case), Path(case["base"]))
    idn.check_files(case, scn.system)
    return scn, None


def run_case(case: dict) -> dict:
    """Run one case (in a worker process, or serially) and return its record: status 'ok' with
    the metrics, or 'failed' with the error; never raises for a failing run."""
    t0 = time.perf_counter()
    rec = {"key": case["key"], "index": case["index"], "values": case["values"], "worker": _worker_name()}
    scn = None
    try:
        scn, system = case_scenario(case)
        res = sc.run(
            scn,
            system=system,
            progress=False,
            record=sm.record_for(case["metrics"]),
            record_connections=False,
            ensure_fmus=False,
        )
        ctx = sm.Context(case["steady_window"], case["stable_bound_deg"], case["thruster_max_force"])
        rec.update(status="ok", error="", metrics=sm.compute(case["metrics"], res, ctx))
    except Exception as e:  # the run's failure is the result: recorded, the sweep goes on
        rec.update(
            status="failed",
            error=f"{type(e).__name__}: {' '.join(str(e).split())[:500]}",
            metrics={m: (0.0 if m == "stable" else math.nan) for m in case["metrics"]},
        )
    rec["wall_s"] = time.perf_counter() - t0
    try:  # how the case was made, on this worker (uvms_fmu.app.provenance); never fails the case
        from uvms_fmu.app.provenance import case_record

        rec["provenance"] = case_record(case, scn)
    except Exception as e:
        rec["provenance"] = {"error": f"{type(e).__name__}: {' '.join(str(e).split())[:300]}"}
    return rec


def _client_provenance(case: dict, rec: dict) -> dict:
    """A record's provenance as the client completes it when the worker could not make it (a
    worker that cannot see the case's scenario and spec files: it ran the shipped copies, whose
    digests the client's files have): the client's record of the case, saying so."""
    prov = rec.get("provenance")
    if not (isinstance(prov, dict) and "error" in prov and case.get("ship")):
        return prov
    try:
        from uvms_fmu.app.provenance import case_record

        out = case_record(case, sc.scenario_from_raw(_local_raw(case), Path(case["base"])))
    except Exception as e:
        return {**prov, "client_error": f"{type(e).__name__}: {' '.join(str(e).split())[:300]}"}
    out["recorded_by"] = f"the client (the worker ran the shipped files: {prov['error'][:200]})"
    return out


def _died_record(case, exc) -> dict:
    return {
        "key": case["key"],
        "index": case["index"],
        "values": case["values"],
        "worker": "",
        "status": "failed",
        "infrastructure": True,
        "error": f"{type(exc).__name__}: the worker process died running this case "
        f"({ALLOWED_FAILURES + 1} attempts): {' '.join(str(exc).split())[:300]}",
        "metrics": {m: (0.0 if m == "stable" else math.nan) for m in case["metrics"]},
        "wall_s": math.nan,
    }


# ------------------------------------------------------------------------------ running
@dataclasses.dataclass
class SweepResult:
    table_path: Path
    frame: Any  # pandas DataFrame
    total: int
    reused: int
    ran: int
    failed: int
    wall_s: float
    dashboard: str | None
    maps: list[Path]


def run_sweep(
    spec: Spec | str | Path,
    out: str | Path = "results/sweeps",
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    fmt: str = "parquet",
    retry_failed: bool = False,
    task: Callable = run_case,
    maps: bool = True,
    log: Callable = print,
) -> SweepResult:
    """Run (or resume) a sweep on Dask and write its table (and the spec's maps); the cases
    whose key (:mod:`uvms_fmu.app.sweep.identity`) is stored in ``out/<name>/cases/`` are reused,
    the others run (a stored failure only with ``retry_failed`` or when its worker died).

    ``scheduler``: the address of a running Dask scheduler (``tcp://host:8786``); ``None``: a
    local cluster of ``workers`` processes (default: one per core), one thread each. ``task``:
    the function a worker runs per case (:func:`run_case`; importable by the workers)."""
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    t_start = time.perf_counter()
    store = Store(writable_folder(Path(out)) / spec.name)
    cases = build_cases(spec)  # builds the package's FMUs first if stale: the workers never build
    todo, reused = [], 0
    for c in cases:
        rec = store.get(c["key"])
        if rec is None or (rec.get("status") == "failed" and (retry_failed or rec.get("infrastructure"))):
            todo.append(c)
        else:
            reused += 1
    unique = list({c["key"]: c for c in todo}.values())  # a case listed twice runs once
    log(
        f"{spec.name}: {len(cases)} cases of {spec.base.name} ({', '.join(spec.swept) or 'no swept parameter'}); "
        f"{reused} stored in {store.cases}, {len(unique)} to run"
    )
    dashboard = None
    failed_now = 0
    if unique:
        dashboard, failed_now = _run_on_dask(unique, store, scheduler, workers, progress, task, log)
    df = table(spec, cases, store)
    table_path = write_table(df, store.folder / f"{spec.name}.{'parquet' if fmt == 'parquet' else 'csv'}", fmt)
    pngs = []
    if maps and spec.maps:
        from uvms_fmu.app import maps as mp

        for i, m in enumerate(spec.maps):
            pngs.append(
                mp.heatmap(
                    df,
                    m["x"],
                    m["y"],
                    m["color"],
                    store.folder / f"map_{i + 1}_{m['color']}.png",
                    title=m.get("title") or f"{spec.name}: {m['color']}",
                )
            )
    failed = int((df["status"] != "ok").sum())
    wall = time.perf_counter() - t_start
    log(f"wrote {table_path} ({len(df)} cases, {failed} failed; {wall:.1f} s)" + "".join(f", {p}" for p in pngs))
    return SweepResult(table_path, df, len(cases), reused, len(unique), failed, wall, dashboard, pngs)


def check_sweep(spec: Spec | str | Path, write_cases: str | Path | None = None, log: Callable = print) -> list[dict]:
    """The dry run: validate the spec and build every case (a bad value is a
    :class:`~uvms_fmu.errors.ScenarioError` naming the spec, the key and the value), run nothing;
    with ``write_cases``, write each case as a scenario file ``write_cases/<name>/case_NNNN.toml``
    (:func:`~uvms_fmu.app.sweep.cases.write_case_file`). Returns the cases."""
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    cases = build_cases(spec)
    log(f"{spec.name}: {len(cases)} cases of {spec.base.name}, all valid")
    if write_cases:
        d = writable_folder(Path(write_cases) / spec.name, "--write-cases")
        for c in cases:
            write_case_file(c, d / f"case_{c['index']:04d}.toml")
        log(f"wrote {len(cases)} scenario files to {d}")
    return cases


#: how long the local cluster may take to close after the sweep, s (its results are stored by then)
CLOSE_TIMEOUT = 60


def _close_cluster(cluster, log) -> None:
    """Close the local cluster; one that does not close in :data:`CLOSE_TIMEOUT` does not fail
    the sweep (every result is stored): a note, and its processes end with this one."""
    t = time.perf_counter()
    try:
        cluster.close(timeout=CLOSE_TIMEOUT)
    except (TimeoutError, OSError) as e:
        log(
            f"note: the local Dask cluster did not close in {time.perf_counter() - t:.0f} s ({type(e).__name__}); "
            "the results are stored, its worker processes end with this process"
        )


def _delete(variables) -> None:
    for v in variables:
        try:
            v.delete()
        except Exception:  # the scheduler is gone: nothing left to delete
            pass


def _run_on_dask(todo, store, scheduler, workers, progress, task, log):
    import contextlib
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    from uvms_fmu.app.progress import Progress

    if not os.environ.get("UVMS_DEBUG"):  # a dying worker is reported in the table, not as log noise
        for name in (
            "distributed",
            "distributed.nanny",
            "distributed.scheduler",
            "distributed.worker",
            "distributed.core",
        ):
            logging.getLogger(name).setLevel(logging.CRITICAL)
    done = failed = 0
    with contextlib.ExitStack() as stack:
        stack.enter_context(
            dask.config.set({**SCHEDULER_CONFIG, **WORKER_CONFIG})
        )  # the nanny passes it to the workers
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler, timeout="20s"))
            except (OSError, TimeoutError) as e:
                raise UvmsFmuError(
                    f"--scheduler {scheduler}: cannot connect to a Dask scheduler there ({' '.join(str(e).split())[:200]})"
                ) from None
            n = len(client.scheduler_info().get("workers", {}))
            if n == 0:
                log("the scheduler has no workers yet; waiting for one (start them with `dask worker ADDRESS`)")
                client.wait_for_workers(1, timeout=300)
            log(f"scheduler {scheduler}: {len(client.scheduler_info()['workers'])} workers")
        else:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
            )
            stack.callback(_close_cluster, cluster, log)
            client = stack.enter_context(Client(cluster))
            log(f"local Dask cluster: {n} worker processes, 1 thread each")
        dashboard = client.dashboard_link
        log(f"Dask dashboard: {dashboard}")
        shipped, variables = ship.publish(client, todo)  # the systems' files, once per sweep (ship.py)
        stack.callback(_delete, variables)
        by_key = {f"uvms-case-{c['key']}": c for c in shipped}
        futures = [client.submit(task, c, key=k, pure=False) for k, c in by_key.items()]
        bar = Progress(len(futures), "sweep", "case", enabled=progress)  # a bar on a terminal, lines in a log
        try:
            for fut in as_completed(futures):
                case = by_key[fut.key]
                try:
                    rec = fut.result()
                except KilledWorker as e:
                    rec = _died_record(case, e)
                except Exception as e:  # e.g. the task function itself raised
                    rec = {
                        **_died_record(case, e),
                        "infrastructure": False,
                        "error": f"{type(e).__name__}: {' '.join(str(e).split())[:500]}",
                    }
                if "provenance" in rec:
                    rec["provenance"] = _client_provenance(case, rec)
                store.put(rec)
                fut.release()
                done += 1
                failed += rec["status"] != "ok"
                bar.note(f"{failed} failed")
                bar.update(1)
        except BaseException:
            bar.close()
            log(
                f"stopped: {done} of {len(futures)} cases of this run stored in {store.cases}; the same command resumes"
            )
            for f in futures:
                f.cancel()
            raise
        bar.close()
    return dashboard, failed
