"""Run the UVMS SSP system in third-party co-simulation engines, and the environment a
non-Python FMI host needs to load these (pythonfmu) FMUs.

Engines (all return ``dict[str, numpy.ndarray]``: ``"time"`` plus one array per requested
variable ``"instance.var"``; sample 0 is the state after initialisation at t = 0, sample k
the state after k macro steps):

* :func:`run_libcosim` -- OSP libcosim through libcosimpy (``CosimExecution.from_ssp_file``).
  Each run happens in its own subprocess (a process that ran several libcosim executions
  sometimes aborts at exit with a glibc heap error; see docs/other_tools.md).
* :func:`run_ecos` -- Ecos through ecospy, in this process.
* :func:`run_ecos_cli` -- the ``ecos`` command-line tool shipped in the ecospy wheel, a
  non-Python host, in a subprocess with :func:`python_host_env`.

Both engines exchange values Jacobi-style with one macro step of delay per FMU and no
feedthrough ordering: the master's ``ordering='jacobi-delayed'``.

Scenario support: :func:`write_scenario_ssp` writes an SSP (archive and folder) whose inline
parameter set ``'default'`` holds ``scenario.fmu_parameters(scn, spec)``, the values the
project's master gets as ``parameter_overrides``; :func:`run_scenario` runs it in an engine.

Tested 2026-12-13 with libcosimpy 0.0.6 (libcosim 0.11.2), ecospy 0.7.2 (ecos v0.7.2),
tbb 2023.2 (pip), pythonfmu 0.7.0, CPython 3.11.7 (pyenv, --enable-shared), Debian 12.
"""
from __future__ import annotations

import csv
import ctypes
import hashlib
import importlib.util
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from .errors import UvmsFmuError

__all__ = ["ENGINES", "SCENARIO_VARIABLES", "python_host_env", "host_environ", "find_libpython",
           "find_tbb_dir", "run_libcosim", "run_ecos", "run_ecos_cli", "ecos_binary",
           "read_ecos_csv", "ssp_parameter_sets", "write_scenario_ssp", "run_scenario",
           "write_csv", "HostEnvironmentError"]

ENGINES = ("libcosim", "ecos", "ecos-cli")

_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
_SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"

#: the variables compared across engines: vehicle position and Euler angles, arm joint torques
SCENARIO_VARIABLES: tuple[str, ...] = tuple(
    [f"vehicle.position_ned.{c}" for c in ("north", "east", "down")]
    + [f"vehicle.euler.{c}" for c in ("roll", "pitch", "yaw")]
    + [f"arm.tau.{c}" for c in ("base_yaw", "shoulder_pitch", "elbow_pitch", "forearm_roll",
                                 "wrist_pitch", "wrist_roll")])


class HostEnvironmentError(UvmsFmuError, RuntimeError):
    """A shared library a non-Python host needs (libpython, libtbb) is missing."""


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------
def _n_steps(stop: float, step: float) -> int:
    n = int(round(stop / step))
    if n < 1 or abs(n * step - stop) > 1e-9 * max(1.0, stop):
        raise ValueError(f"stop = {stop} s must be a positive whole number of steps of {step} s")
    return n


def _split(names: Iterable[str]) -> list[tuple[str, str]]:
    out = []
    for q in names:
        inst, _, var = q.partition(".")
        if not var:
            raise ValueError(f"variable {q!r}: expected 'instance.variable'")
        out.append((inst, var))
    return out


def read_ssd_text(ssp_path: str | os.PathLike) -> str:
    """``SystemStructure.ssd`` text of a ``.ssp`` archive, a folder or an ``.ssd`` file."""
    p = Path(ssp_path)
    if p.is_dir():
        return (p / "SystemStructure.ssd").read_text()
    if p.suffix.lower() == ".ssd":
        return p.read_text()
    with zipfile.ZipFile(p) as z:
        return z.read("SystemStructure.ssd").decode()


def ssp_parameter_sets(ssp_path) -> dict[str, dict[str, float]]:
    """Inline ``ssv:ParameterSet`` s: ``{set name: {"instance.param": value}}``."""
    root = ET.fromstring(read_ssd_text(ssp_path))
    out: dict[str, dict[str, float]] = {}
    for comp in root.iter(f"{_SSD}Component"):
        for ps in comp.iter(f"{_SSV}ParameterSet"):
            d = out.setdefault(ps.get("name"), {})
            for par in ps.iter(f"{_SSV}Parameter"):
                for child in par:
                    v = child.get("value")
                    if v is not None:
                        d[f"{comp.get('name')}.{par.get('name')}"] = (
                            float(v == "true") if v in ("true", "false") else float(v))
    return out


def write_csv(res: Mapping[str, np.ndarray], path) -> Path:
    """Write an engine result (``time`` first) as CSV with 17 significant digits."""
    path = Path(path)
    names = ["time"] + [k for k in res if k != "time"]
    np.savetxt(path, np.column_stack([res[n] for n in names]), delimiter=",",
               header=",".join(names), comments="", fmt="%.17g")
    return path


# ------------------------------------------------------------------------------------------
# environment of a non-Python host
# ------------------------------------------------------------------------------------------
def _site_packages() -> list[str]:
    """site-packages folders of this interpreter (the venv's first) that exist."""
    dirs: list[str] = []
    paths = sysconfig.get_paths()
    for d in [paths["purelib"], paths["platlib"], *site.getsitepackages()]:
        if d not in dirs and Path(d).is_dir():
            dirs.append(d)
    return dirs


def _numpy_site_packages() -> list[str]:
    """site-packages folders needed to import numpy (and the rest of this venv)."""
    dirs = _site_packages()
    spec = importlib.util.find_spec("numpy")
    if spec is not None and spec.origin:
        np_dir = str(Path(spec.origin).resolve().parents[1])
        if np_dir not in [str(Path(d).resolve()) for d in dirs]:
            dirs.insert(0, np_dir)
    return dirs


def find_tbb_dir() -> str:
    """Folder holding ``libtbb.so.12`` (pip's ``tbb`` wheel puts it into ``<prefix>/lib``;
    Debian's ``libtbb12`` into /usr/lib/x86_64-linux-gnu)."""
    cands = [Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib",
             Path(sysconfig.get_config_var("LIBDIR") or "/nonexistent"),
             Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/lib64"), Path("/usr/lib")]
    for d in cands:
        if (d / "libtbb.so.12").exists():
            return str(d)
    raise HostEnvironmentError("libtbb.so.12 not found (ecos needs it): `pip install tbb` "
                               "(installs it into <venv>/lib) or `apt-get install libtbb12`")


def find_libpython() -> tuple[str, bool]:
    """``(path, own)``: the shared libpython of this interpreter's version.

    ``own`` is True for the running interpreter's own library (sysconfig ``LIBDIR`` /
    ``INSTSONAME``, present when Python was built with ``--enable-shared``, i.e.
    ``Py_ENABLE_SHARED=1``), False for the distribution's library of the same version
    (Debian's package ``libpython3.X``: /usr/lib/x86_64-linux-gnu/libpython3.X.so.1.0).

    Raises:
        HostEnvironmentError: neither exists, with how to get one.
    """
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    if sysconfig.get_config_var("Py_ENABLE_SHARED"):
        for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
            if name and ".so" in name and (Path(libdir) / name).exists():
                return str(Path(libdir) / name), True
    ver = f"{sys.version_info.major}.{sys.version_info.minor}"
    multiarch = sysconfig.get_config_var("MULTIARCH") or "x86_64-linux-gnu"
    for d in (f"/usr/lib/{multiarch}", "/usr/lib64", "/usr/lib"):
        p = Path(d) / f"libpython{ver}.so.1.0"
        if p.exists():
            return str(p), False
    raise HostEnvironmentError(
        f"this Python ({sys.executable}) has no shared libpython{ver} (built without "
        f"--enable-shared) and none is installed: a non-Python FMI host cannot load pythonfmu "
        f"FMUs without one. Install it: `apt-get install libpython{ver}` (Debian/Ubuntu; the "
        f"same {ver} ABI works with this interpreter's packages), or rebuild Python with "
        f"--enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install {ver})")


def python_host_env() -> dict[str, str]:
    """The environment a non-Python FMI 2.0 host (the ecos CLI, a C++ master, ...) needs to
    load the pythonfmu FMUs with this Python:

    * ``LD_PRELOAD`` = the shared libpython (:func:`find_libpython`): pythonfmu's
      ``binaries/linux64/*.so`` use the ``Py*`` symbols but do not NEED libpython (they
      expect a Python host); without it the host crashes (SIGSEGV) loading the FMU.
    * ``PYTHONPATH`` = this interpreter's site-packages (numpy; the embedded interpreter is
      the base Python, never a venv, so it does not see the venv's packages otherwise).
    * ``PYTHONHOME`` = ``sys.base_prefix``, only with the interpreter's own libpython (the
      standard library is found from it); not set with the distribution's libpython.
    * ``LD_LIBRARY_PATH`` = the folder of ``libtbb.so.12`` (ecos NEEDs it; pip's ``tbb``).

    Returns only these variables, with exact values (merge with :func:`host_environ`).
    """
    libpython, own = find_libpython()
    env = {"LD_PRELOAD": libpython,
           "PYTHONPATH": os.pathsep.join(_numpy_site_packages())}
    if own:
        env["PYTHONHOME"] = sys.base_prefix
    env["LD_LIBRARY_PATH"] = find_tbb_dir()
    return env


def host_environ(base: Optional[Mapping[str, str]] = None) -> dict[str, str]:
    """``base`` (default ``os.environ``) with :func:`python_host_env` applied: its path
    variables prepended to existing ones, ``PYTHONHOME`` set or removed."""
    env = dict(os.environ if base is None else base)
    host = python_host_env()
    for key in ("LD_PRELOAD", "LD_LIBRARY_PATH", "PYTHONPATH"):
        sep = ":" if key == "LD_PRELOAD" else os.pathsep
        old = [p for p in env.get(key, "").split(sep) if p and p not in host[key].split(sep)]
        env[key] = sep.join([host[key]] + old)
    if "PYTHONHOME" in host:
        env["PYTHONHOME"] = host["PYTHONHOME"]
    else:
        env.pop("PYTHONHOME", None)
    return env


def _preload_tbb() -> None:
    """``import ecospy`` needs libtbb.so.12; LD_LIBRARY_PATH is read only at process start,
    so load the library RTLD_GLOBAL first."""
    try:
        ctypes.CDLL(str(Path(find_tbb_dir()) / "libtbb.so.12"), mode=ctypes.RTLD_GLOBAL)
    except (HostEnvironmentError, OSError):
        pass  # let the import fail with its own message


# ------------------------------------------------------------------------------------------
# libcosim
# ------------------------------------------------------------------------------------------
def _libcosim_inprocess(ssp_path: str, stop: float, step: float, names: Sequence[str],
                        log_level: str = "WARNING") -> dict[str, np.ndarray]:
    """One libcosim run in this process (use :func:`run_libcosim`, which isolates it)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import libcosimc, wrap_function

    log_output_level(CosimLogLevel[log_level])
    n = _n_steps(stop, step)
    read = _split(names)
    ex = CosimExecution.from_ssp_file(str(ssp_path), step_size=int(round(step * 1e9)))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = []
    for inst, var in read:
        if inst not in index:
            raise KeyError(f"no instance {inst!r} in {sorted(index)}")
        vrs = {v.name.decode(): v.reference for v in ex.slave_variables(index[inst])}
        if var not in vrs:
            raise KeyError(f"no variable {var!r} in {inst}")
        refs.append((index[inst], vrs[var]))
    ts = CosimObserver.create_time_series()
    ex.add_observer(ts)
    for si, vr in refs:
        ts.start_time_series(si, vr, CosimVariableType.REAL)
    if not ex.step(n):                       # the first step() also initialises
        raise RuntimeError("libcosim step failed")
    # CosimObserver.time_series_real_samples drops one sample: call the C function directly
    count = n + 1
    get = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                        argtypes=[ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                                  ctypes.c_size_t, ctypes.c_double * count,
                                  ctypes.c_int64 * count, ctypes.c_int64 * count],
                        restype=ctypes.c_int64)
    out: dict[str, np.ndarray] = {}
    for q, (si, vr) in zip(names, refs):
        vals = (ctypes.c_double * count)()
        steps, times = (ctypes.c_int64 * count)(), (ctypes.c_int64 * count)()
        got = get(ctypes.cast(ts.ptr(), ctypes.c_void_p), si, vr, 0, count, vals, steps, times)
        if got != count or list(steps) != list(range(count)):
            raise RuntimeError(f"libcosim returned {got} samples of {q}, expected {count}")
        out.setdefault("time", np.array(times[:], dtype=float) * 1e-9)
        out[q] = np.array(vals[:])
    return out


def run_libcosim(ssp_path, stop: float, step: float, variables: Sequence[str] = SCENARIO_VARIABLES,
                 timeout: float = 1200) -> dict[str, np.ndarray]:
    """Simulate an SSP (archive, folder or .ssd) in libcosim, in a fresh subprocess.

    libcosim applies, per component, the FIRST inline ``ParameterBinding`` whatever its set
    name (libcosimc cannot choose a set); the SSPs of this package have one, ``'default'``.
    Time is integer nanoseconds (``step`` is rounded to 1 ns).
    """
    variables = list(variables)
    with tempfile.TemporaryDirectory(prefix="uvms_libcosim_") as d:
        out = Path(d) / "out.npz"
        job = json.dumps({"ssp": str(Path(ssp_path).resolve()), "stop": stop, "step": step,
                          "names": variables, "out": str(out)})
        r = subprocess.run([sys.executable, "-c",
                            "import json,sys,numpy as np; from uvms_fmu.engines import "
                            "_libcosim_inprocess as f; j=json.loads(sys.argv[1]); "
                            "r=f(j['ssp'],j['stop'],j['step'],j['names']); "
                            "np.savez(j['out'],**r)", job],
                           capture_output=True, text=True, timeout=timeout)
        # the results are saved before teardown: a glibc abort at exit does not lose them
        if not out.exists():
            raise RuntimeError(f"libcosim subprocess failed (exit {r.returncode}):\n"
                               f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
        with np.load(out) as z:
            return {"time": z["time"], **{q: z[q] for q in variables}}


# ------------------------------------------------------------------------------------------
# ecos (in-process)
# ------------------------------------------------------------------------------------------
def run_ecos(ssp_path, stop: float, step: float, variables: Sequence[str] = SCENARIO_VARIABLES,
             parameter_set: Optional[str] = "default", log_level: str = "warn") -> dict[str, np.ndarray]:
    """Simulate an SSP (archive or folder) in ecos through ecospy, in this process.

    ecos applies SSP parameters ONLY from the set named in ``init(0, parameter_set)``; with
    none or an unknown name it silently keeps the FMU defaults, so an unknown name raises
    ``ValueError`` here. ecos accumulates time in floating point (``time`` drifts by ulps).
    """
    if parameter_set is not None:
        sets = ssp_parameter_sets(ssp_path)
        if parameter_set not in sets:
            raise ValueError(f"parameter set {parameter_set!r} not in {ssp_path} (has "
                             f"{sorted(sets)}); ecos would silently ignore it")
    _preload_tbb()
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level(log_level)
    n = _n_steps(stop, step)
    ids = [f"{i}::{v}" for i, v in _split(variables)]
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp_path))
    try:
        if not sim.init(0, parameter_set):
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        data = np.empty((n + 1, len(ids) + 1))
        get = sim.get_real

        def sample(k: int) -> None:
            data[k, 0] = sim.get_time()
            for j, ident in enumerate(ids):
                data[k, j + 1] = get(ident)

        sample(0)
        for k in range(1, n + 1):
            sim.step(1)
            sample(k)
        sim.terminate()
    finally:
        sim.free()
    out = {"time": data[:, 0]}
    for j, q in enumerate(variables):
        out[q] = data[:, j + 1]
    return out


# ------------------------------------------------------------------------------------------
# ecos CLI (non-Python host)
# ------------------------------------------------------------------------------------------
def ecos_binary() -> str:
    """An executable copy of the ``ecos`` CLI of the ecospy wheel (which installs it without
    the execute bit): copied once to ``$TMPDIR/ecospy-bin-<sha1>/`` and chmod 755."""
    spec = importlib.util.find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("ecospy is not installed (pip install ecospy)")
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
        except OSError:                      # a concurrent caller won
            shutil.rmtree(tmp, ignore_errors=True)
    return str(cache / "ecos")


def read_ecos_csv(path, variables: Optional[Sequence[str]] = None) -> dict[str, np.ndarray]:
    """Parse an ecos CSV (``iterations, time, inst::var[REAL], ...``; values printed with
    ``%f``, 6 decimals) into ``{"time", "inst.var"}`` arrays."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    header = [h.split("[")[0].strip().replace("::", ".") for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:] if r])
    cols = {h: data[:, i] for i, h in enumerate(header)}
    keys = list(variables) if variables else [h for h in header if h not in ("time", "iterations")]
    return {"time": cols["time"], **{k: cols[k] for k in keys}}


def ecos_cli_command(ssp_path, stop: float, step: float, parameter_set: Optional[str] = "default",
                     binary: Optional[str] = None) -> list[str]:
    """The ``ecos simulate`` command line for ``stop`` s at ``step`` s (see run_ecos_cli)."""
    n = max(_n_steps(stop, step), 10)
    cmd = [binary or ecos_binary(), "simulate", "--path", str(ssp_path), "--stepSize", repr(step),
           "--stopTime", repr(n * step + step / 2), "-l", "warn"]
    if parameter_set is not None:
        cmd += ["--parameterSet", parameter_set]
    return cmd


def run_ecos_cli(ssp_path, stop: float, step: float, out_csv=None,
                 variables: Optional[Sequence[str]] = SCENARIO_VARIABLES,
                 parameter_set: Optional[str] = "default", env: Optional[Mapping[str, str]] = None,
                 timeout: float = 1200) -> dict[str, np.ndarray]:
    """Run ``ecos simulate`` (a non-Python host) in a subprocess with :func:`host_environ`
    and return its CSV (6 decimals) as arrays; ``out_csv`` keeps a copy of the CSV.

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
        r = subprocess.run(cmd, cwd=cwd, env=dict(env) if env is not None else host_environ(),
                           capture_output=True, text=True, timeout=timeout)
        produced = Path(cwd) / f"{ssp_path.stem}.csv"
        if r.returncode != 0 or not produced.exists():
            raise RuntimeError(f"ecos CLI exit {r.returncode}: {' '.join(cmd)}\n"
                               f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
        rows = produced.read_text().splitlines()
        if len(rows) != n_run + 2:
            raise RuntimeError(f"ecos CSV has {len(rows) - 1} rows, expected {n_run + 1}")
        target = Path(out_csv) if out_csv is not None else Path(cwd) / "trimmed.csv"
        target.write_text("\n".join(rows[: n + 2]) + "\n")
        return read_ecos_csv(target, variables)


# ------------------------------------------------------------------------------------------
# scenarios
# ------------------------------------------------------------------------------------------
def _typed_parameters(params: Mapping[str, Any], fmu_paths: Mapping[str, Path]) -> dict[str, dict[str, Any]]:
    """``{'inst.var': v}`` -> ``{inst: {var: v}}`` with the Python type of the FMU variable's
    type (Real -> float, Integer/Enumeration -> int, Boolean -> bool), so the SSP carries
    ``ssv:Real`` for a Real parameter given as an int."""
    from fmpy import read_model_description

    types = {inst: {v.name: v.type for v in read_model_description(str(p)).modelVariables}
             for inst, p in fmu_paths.items()}
    out: dict[str, dict[str, Any]] = {}
    for q, v in params.items():
        inst, var = q.split(".", 1)
        t = types[inst][var]
        conv = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool}.get(t, str)
        out.setdefault(inst, {})[var] = conv(v)
    return out


def write_scenario_ssp(scn, dest_dir, fmu_dir=None, name: Optional[str] = None) -> tuple[Path, Path]:
    """Write ``<dest_dir>/<name>.ssp`` and the folder ``<dest_dir>/<name>/`` for a scenario:
    the UVMS system over the FMUs of ``fmu_dir`` (default: the repository's ``fmus/``, built
    on demand) with one inline parameter set ``'default'`` holding exactly
    ``scenario.fmu_parameters(scn, spec)`` (what :func:`uvms_fmu.scenario.run` passes to the
    master as ``parameter_overrides``). Returns ``(archive, folder)``."""
    from . import scenario as scenario_mod
    from .ssp import write_ssp_archive, write_ssp_folder
    from .system import FMU_DIR, ensure_built, fmu_paths, system_spec

    if fmu_dir is None:
        ensure_built(FMU_DIR)
        fmu_dir = FMU_DIR
    dest = Path(dest_dir)
    dest.mkdir(parents=True, exist_ok=True)
    name = name or scn.slug
    paths = fmu_paths(Path(fmu_dir))
    spec = system_spec(Path(fmu_dir))
    params = scenario_mod.fmu_parameters(scn, spec)
    spec.parameters = _typed_parameters(params, paths)
    spec.stop_time = scn.stop_time
    archive = write_ssp_archive(spec, paths, dest / f"{name}.ssp")
    folder = dest / name
    write_ssp_folder(spec, paths, folder)
    return archive, folder


def run_scenario(scn, engine: str, ssp_path, stop_time: Optional[float] = None,
                 step: Optional[float] = None, variables: Sequence[str] = SCENARIO_VARIABLES,
                 out_csv=None) -> dict[str, np.ndarray]:
    """Run a scenario SSP (from :func:`write_scenario_ssp`) in ``engine`` (one of
    :data:`ENGINES`) for ``stop_time`` (default the scenario's) at ``step``."""
    stop = stop_time or scn.stop_time
    h = step or scn.step
    if engine == "libcosim":
        return run_libcosim(ssp_path, stop, h, variables)
    if engine == "ecos":
        return run_ecos(ssp_path, stop, h, variables)
    if engine == "ecos-cli":
        return run_ecos_cli(ssp_path, stop, h, out_csv, variables)
    raise ValueError(f"engine {engine!r} not one of {ENGINES}")


# ------------------------------------------------------------------------------------------
# the project's master with the engines' initialisation
# ------------------------------------------------------------------------------------------
