"""Ecos: through ecospy in this process, and its command-line tool (a non-Python host)."""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np

from uvms_fmu.cosim.engines.common import _n_steps, _split, recorded, require_package, ssp_parameter_sets, write_csv
from uvms_fmu.cosim.engines.hostenv import _preload_tbb, host_environ
from uvms_fmu.cosim.results import Results


# ------------------------------------------------------------------------------------------
# ecos (in-process)
# ------------------------------------------------------------------------------------------
def run_ecos(
    ssp_path,
    stop: float,
    step: float,
    variables: Optional[Sequence[str]] = None,
    parameter_set: Optional[str] = "default",
    log_level: str = "warn",
) -> Results:
    """Simulate an SSP (archive or folder) in ecos through ecospy, in this process, recording
    ``variables`` (``"instance.variable"``; default: every Real output of every component,
    :func:`~uvms_fmu.cosim.engines.common.system_outputs`).

    ecos applies SSP parameters ONLY from the set named in ``init(0, parameter_set)``; with
    none or an unknown name it silently keeps the FMU defaults, so an unknown name raises
    ``ValueError`` here. ecos accumulates time in floating point (``time`` drifts by ulps).
    """
    require_package("ecospy")
    if parameter_set is not None:
        sets = ssp_parameter_sets(ssp_path)
        if parameter_set not in sets:
            raise ValueError(
                f"parameter set {parameter_set!r} not in {ssp_path} (has {sorted(sets)}); ecos would silently ignore it"
            )
    _preload_tbb()
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level(log_level)
    n = _n_steps(stop, step)
    variables = recorded(ssp_path, variables)
    ids = [f"{i}::{v}" for i, v in _split(variables)]
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp_path))
    try:
        if not sim.init(0, parameter_set):
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        data = np.empty((n + 1, len(ids) + 1))
        sample = _sampler(sim, ids, data)

        sample(0)
        for k in range(1, n + 1):
            sim.step(1)
            sample(k)
        sim.terminate()
    finally:
        sim.free()
    return Results.from_matrix(["time", *variables], data)


def _sampler(sim, ids: Sequence[str], data: np.ndarray):
    """``sample(k)``: row ``k`` of ``data`` = the time and the values of ``ids`` now.

    ecos reads one variable per call (``ecos_simulation_get_real(sim, "instance::variable",
    &value)``, which parses the identifier and looks it up each time; ecospy has no batch read,
    and its CSV writer prints 6 decimals). ecospy's ``get_real`` adds, per call, the encoding of
    the identifier, a new ``c_double`` and its conversion (3.1 us a variable, against 1.9 us for
    the bare call: docs/benchmarks.md); here the identifiers are encoded once and the bare
    ctypes function of ecospy writes into one ``c_double``: the same values, bit for bit."""
    raw = getattr(sim, "_get_real", None)
    if raw is None or getattr(raw, "restype", None) is None:  # another ecospy: its public call
        get, time_of = sim.get_real, sim.get_time

        def sample(k: int) -> None:
            data[k, 0] = time_of()
            for j, ident in enumerate(ids):
                data[k, j + 1] = get(ident)

        return sample
    import ctypes

    from ecospy import EcosLib

    handle, val = sim.sim, ctypes.c_double()
    ref = ctypes.byref(val)
    encoded = [(j + 1, ident.encode()) for j, ident in enumerate(ids)]
    time_of = sim.get_time

    def sample(k: int) -> None:
        row = data[k]
        row[0] = time_of()
        for j, ident in encoded:
            if not raw(handle, ident, ref):
                raise RuntimeError(f"ecos get_real({ident.decode()!r}): {EcosLib.get_last_error()}")
            row[j] = val.value

    return sample


# ------------------------------------------------------------------------------------------
# ecos CLI (non-Python host)
# ------------------------------------------------------------------------------------------
def ecos_binary() -> str:
    """An executable copy of the ``ecos`` CLI of the ecospy wheel (which installs it without
    the execute bit): copied once to ``$TMPDIR/ecospy-bin-<sha1>/`` and chmod 755."""
    require_package("ecospy")
    spec = importlib.util.find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("ecospy is not installed (pip install 'uvms-fmu[engines]')")
    bindir = Path(list(spec.submodule_search_locations)[0]) / "binaries"
    src = bindir / "ecos"
    if os.access(src, os.X_OK):
        return str(src)
    digest = hashlib.sha1(src.read_bytes()).hexdigest()[:12]
    cache = Path(tempfile.gettempdir()) / f"ecospy-bin-{digest}"
    if not (cache / "ecos").exists():
        tmp = Path(tempfile.mkdtemp(dir=tempfile.gettempdir()))
        for name in ("ecos", "proxyfmu"):
            if (bindir / name).exists():
                shutil.copy(bindir / name, tmp / name)
                os.chmod(tmp / name, 0o755)
        try:
            tmp.rename(cache)
        except OSError:  # a concurrent caller won
            shutil.rmtree(tmp, ignore_errors=True)
    return str(cache / "ecos")


_ECOS_TYPE_RE = re.compile(r"\[(REAL|INT|INTEGER|BOOL|BOOLEAN|STRING|ENUM)\]$")


def _ecos_header(tokens: Sequence[str]) -> list[str]:
    """Column names of an ecos CSV header, as ``inst.var``: ecos writes ``inst::var[TYPE]``
    unquoted, so a structured name with a comma (``vehicle::added_mass[4,1][REAL]``) spans two
    comma-separated tokens, which are joined again until the ``[TYPE]`` suffix."""
    out: list[str] = []
    acc: Optional[str] = None
    for tok in tokens:
        acc = tok.strip() if acc is None else f"{acc},{tok.strip()}"
        if acc in ("iterations", "time") or _ECOS_TYPE_RE.search(acc):
            out.append(_ECOS_TYPE_RE.sub("", acc).replace("::", "."))
            acc = None
    if acc is not None:
        raise ValueError(f"ecos CSV header: column {acc!r} has no [TYPE] suffix")
    return out


def read_ecos_csv(path, variables: Optional[Sequence[str]] = None) -> Results:
    """Parse an ecos CSV (``iterations, time, inst::var[REAL], ...``; values printed with
    ``%f``, 6 decimals) into ``{"time", "inst.var"}`` arrays (structured names such as
    ``added_mass[4,1]`` kept whole, see :func:`_ecos_header`)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    header = _ecos_header(rows[0])
    data = np.array([[float(x) for x in r] for r in rows[1:] if r])
    cols = {h: data[:, i] for i, h in enumerate(header)}
    keys = list(variables) if variables else [h for h in header if h not in ("time", "iterations")]
    return Results.from_columns({"time": cols["time"], **{k: cols[k] for k in keys}})


def ecos_cli_command(
    ssp_path, stop: float, step: float, parameter_set: Optional[str] = "default", binary: Optional[str] = None
) -> list[str]:
    """The ``ecos simulate`` command line for ``stop`` s at ``step`` s (see run_ecos_cli)."""
    n = max(_n_steps(stop, step), 10)
    cmd = [
        binary or ecos_binary(),
        "simulate",
        "--path",
        str(ssp_path),
        "--stepSize",
        repr(step),
        "--stopTime",
        repr(n * step + step / 2),
        "-l",
        "warn",
    ]
    if parameter_set is not None:
        cmd += ["--parameterSet", parameter_set]
    return cmd


def run_ecos_cli(
    ssp_path,
    stop: float,
    step: float,
    out_csv=None,
    variables: Optional[Sequence[str]] = None,
    parameter_set: Optional[str] = "default",
    env: Optional[Mapping[str, str]] = None,
    timeout: float = 1200,
) -> Results:
    """Run ``ecos simulate`` (a non-Python host) in a subprocess with :func:`host_environ`
    and return its CSV (6 decimals) as arrays; ``out_csv`` keeps a copy of the CSV, with the
    co-simulation's column names (``time, arm.rho, ...``, as :func:`write_csv` writes the other
    engines' results), not ecos's (``iterations, time, arm::rho[REAL], ...``). ``variables``:
    the columns kept (default: every Real output of every component, as the other runners).

    Workarounds for the ecos v0.7.2 CLI: it writes ``<ssp stem>.csv`` into the current
    folder (run in a temporary one); it loops on an accumulated float time, so the last step
    is dropped unless ``--stopTime`` is ``stop + step/2``; fewer than 10 steps crash it
    (SIGFPE): at least 10 are run and the rows truncated.
    """
    ssp_path = Path(ssp_path).resolve()
    if parameter_set is not None and parameter_set not in ssp_parameter_sets(ssp_path):
        raise ValueError(f"parameter set {parameter_set!r} not in {ssp_path}; ecos would ignore it")
    n = _n_steps(stop, step)
    n_run = max(n, 10)
    cmd = ecos_cli_command(ssp_path, stop, step, parameter_set)
    with tempfile.TemporaryDirectory(prefix="uvms_ecos_cli_") as cwd:
        r = subprocess.run(
            cmd,
            cwd=cwd,
            env=dict(env) if env is not None else host_environ(),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        produced = Path(cwd) / f"{ssp_path.stem}.csv"
        if r.returncode != 0 or not produced.exists():
            raise RuntimeError(f"ecos CLI exit {r.returncode}: {' '.join(cmd)}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
        rows = produced.read_text().splitlines()
        if len(rows) != n_run + 2:
            raise RuntimeError(f"ecos CSV has {len(rows) - 1} rows, expected {n_run + 1}")
        trimmed = Path(cwd) / "trimmed.csv"
        trimmed.write_text("\n".join(rows[: n + 2]) + "\n")
        res = read_ecos_csv(trimmed, recorded(ssp_path, variables))
    if out_csv is not None:
        # the co-simulation's names ('arm.rho', time first), like the other engines' CSVs,
        # not ecos's own ('arm::rho[REAL]'); the values keep ecos's 6 decimals
        write_csv(res, out_csv)
    return res
