"""The installed package (issue 22): a wheel and an sdist of this checkout, installed into a fresh
virtual environment outside it, do what a user does, and a sweep runs on Dask workers that share
no file system with the client.

Item 1 (the wheel works anywhere): ``python -m build`` makes the sdist and, from it, the wheel;
a fresh venv gets the wheel with its ``[engines]`` extra and its dependencies from PyPI; then, in
a folder that does not hold the repository and with a fresh user cache (so the FMUs are built
from the package data, uvms_fmu/app/paths.py): ``uvms run 8.3.2_downwards_moving --reference``,
``uvms build``, ``uvms sweep`` (a copied spec, a package spec by name), ``uvms engines ...
--engine libcosim`` and the README's Python example; finally ``pip install`` of the sdist.
Expected values: the same commands of the checkout (this process's package, the repository's
FMUs): the same sources built elsewhere give the same FMU content (identity.fmu_digest) and the
same floats (tolerance 0); the README example's co-simulation against the monolithic reference,
within the README's 5e-7 rad.

Items 2-3 (no shared file system): a real ``dask scheduler`` and ``dask worker`` processes from
that venv, each in a private mount namespace (``unshare -m``) with a tmpfs over this checkout
and the client's environment, in their own folders with their own home, temporary and cache
folders (as root: the interpreter, pyenv's under /root, is not readable by another user here); the client (this checkout) ships the FMUs and the system
(uvms_fmu/app/sweep/ship.py). Expected values: the same sweep on a local cluster (identical
floats: the workers run the client's FMU bytes), and the store after a worker was killed and a
second one joined mid-sweep (every case once, none failed).

Slow (a venv with the dependencies, two FMU builds): 2 min 55 s on the quiet 2-core sandbox
(2026-12-21 20:03 UTC, load average 0.1: 64 s for the venv, the build and the install, 24 s and
15 s for the two FMU builds), about 10 minutes there under other sessions' load (load average
5-9: the install alone 2-4 min); ``.ci/run`` runs this file as its own step with
``UVMS_WHEEL_TEST=1`` and ``--durations=0`` (each phase's cost printed); the default ``python -m
pytest`` skips it with that reason. ``UVMS_WHEEL_VENV=DIR`` reuses a venv
that already has the dependencies (the new wheel is still installed into it), for development.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
ENABLED = os.environ.get("UVMS_WHEEL_TEST") == "1"
pytestmark = pytest.mark.skipif(
    not ENABLED,
    reason="slow (builds the wheel and a venv, 3-10 min): .ci/run runs it as its own step, "
    "UVMS_WHEEL_TEST=1 python -m pytest tests/test_wheel.py",
)
SPEC = """
[sweep]
name = "{name}"
scenario = "{base}"
metrics = ["steady_pitch_deg", "peak_mount_moment_Nm", "stable"]
steady_window = {window}
[fixed]
"scenario.stop_time" = {stop}
"scenario.step" = {step}
[grid]
"joint.shoulder_pitch_deg" = {shoulder}
"joint.elbow_pitch_deg" = [60, 120]
"""


@dataclass
class Install:
    root: Path  # temporary folder outside the checkout
    venv: Path
    wheel: Path
    sdist: Path
    env: dict
    work: Path  # the user's folder: no repository in it or above it
    times: list = field(default_factory=list)

    def bin(self, name: str) -> str:
        return str(self.venv / "bin" / name)

    def run(self, args, timeout=900, cwd=None, phase=None, check=True, env=None) -> subprocess.CompletedProcess:
        t0 = time.perf_counter()
        r = subprocess.run(
            args, cwd=cwd or self.work, env={**self.env, **(env or {})}, capture_output=True, text=True, timeout=timeout
        )
        if phase:
            self.times.append((phase, time.perf_counter() - t0))
        if check:
            assert r.returncode == 0, (
                f"{shlex.join(map(str, args))}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
            )
        return r


def _timed(times, phase, args, **kw):
    t0 = time.perf_counter()
    r = subprocess.run(args, capture_output=True, text=True, **kw)
    times.append((phase, time.perf_counter() - t0))
    assert r.returncode == 0, (
        f"{shlex.join(map(str, args))}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    )
    return r


@pytest.fixture(scope="session")
def installed(request):
    """The sdist and the wheel built from this checkout, the wheel installed with [engines] in a
    fresh venv (or UVMS_WHEEL_VENV's), a user folder and a fresh user cache outside the checkout."""
    root = Path(tempfile.mkdtemp(prefix="uvms_wheel_"))
    times: list = []
    clean = {
        k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "UVMS_FMU_DIR")
    }
    reuse = os.environ.get("UVMS_WHEEL_VENV")
    venv = Path(reuse) if reuse else root / "venv"
    if not reuse:
        _timed(times, "venv created", [sys.executable, "-m", "venv", str(venv)], env=clean, timeout=300)
    py = str(venv / "bin" / "python")
    _timed(times, "pip install build", [py, "-m", "pip", "install", "-q", "build"], env=clean, timeout=600)
    dist = root / "dist"
    _timed(
        times,
        "python -m build (sdist, then the wheel from the sdist)",
        [py, "-m", "build", "--outdir", str(dist), str(REPO)],
        env=clean,
        timeout=900,
    )
    (wheel,) = dist.glob("uvms_fmu-*.whl")
    (sdist,) = dist.glob("uvms_fmu-*.tar.gz")
    extra = ["--force-reinstall", "--no-deps"] if reuse else []
    _timed(
        times,
        "pip install the wheel [engines] with its dependencies" if not reuse else "pip install the wheel (reused venv)",
        [py, "-m", "pip", "install", "-q", *extra, f"{wheel}[engines]"],
        env=clean,
        timeout=1800,
    )
    work = root / "work"
    work.mkdir()
    env = {
        **clean,
        "PATH": f"{venv / 'bin'}{os.pathsep}{clean.get('PATH', '')}",
        "XDG_CACHE_HOME": str(root / "cache"),  # fresh: the FMUs are built from the package data
        "MPLBACKEND": "Agg",
    }
    inst = Install(root, venv, wheel, sdist, env, work, times)
    yield inst
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    if tr is not None:
        tr.write_line("")
        tr.write_line("tests/test_wheel.py, wall time per phase:")
        for phase, s in inst.times:
            tr.write_line(f"  {s:7.1f} s  {phase}")
        tr.write_line(f"  {sum(s for _, s in inst.times):7.1f} s  in all")
    if not os.environ.get("UVMS_WHEEL_KEEP"):
        shutil.rmtree(root, ignore_errors=True)


def _py(inst: Install, code: str, **kw) -> str:
    return inst.run([inst.bin("python"), "-c", textwrap.dedent(code)], **kw).stdout


def _checkout_env() -> dict:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        "MPLBACKEND": "Agg",
    }


def _csv(path: Path) -> dict[str, np.ndarray]:
    from uvms_fmu.cosim.results import read_results

    res = read_results(path)
    return {n: np.asarray(res[n]) for n in res.dtype.names}


@pytest.fixture(scope="session")
def checkout_fmus():
    from uvms_fmu.app.system import FMU_DIR, ensure_built

    ensure_built(FMU_DIR)
    return FMU_DIR


# ------------------------------------------------------------------------------------ item 1
def test_installed_package_finds_its_data_and_runs_a_scenario_by_name(installed, checkout_fmus, tmp_path):
    out = _py(
        installed,
        """
        import uvms_fmu
        from uvms_fmu.app import paths
        print(paths.layout()); print(uvms_fmu.__file__); print(paths.SOURCE_DIR); print(paths.SCENARIO_DIR); print(paths.FMU_DIR)
        """,
    ).split("\n")
    layout, init, source, scenarios, fmu_dir = out[:5]
    site = str(installed.venv / "lib")
    assert layout == "installed"
    assert init.startswith(site) and source.startswith(site) and scenarios.startswith(site), out
    assert fmu_dir.startswith(str(installed.root / "cache" / "uvms_fmu" / "fmus")), out
    r = installed.run(
        ["uvms", "run", "8.3.2_downwards_moving", "--reference", "--stop-time", "2"],
        phase="uvms run 8.3.2 --reference (builds the FMUs)",
    )
    assert "building the FMUs into " + fmu_dir in r.stderr, r.stderr[-2000:]
    got = _csv(installed.work / "results" / "8.3.2_downwards_moving" / "results.csv")
    # the same command in the checkout (this package, the repository's FMUs), in another folder
    subprocess.run(
        [sys.executable, "-m", "uvms_fmu", "run", "8.3.2_downwards_moving", "--reference", "--stop-time", "2"],
        cwd=tmp_path,
        env=_checkout_env(),
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    want = _csv(tmp_path / "results" / "8.3.2_downwards_moving" / "results.csv")
    assert set(got) == set(want) and len(got["time"]) == 201  # 2 s at 10 ms, both ends
    for name in want:  # the same sources built elsewhere: identical floats (tolerance 0)
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)
    assert (installed.work / "results" / "8.3.2_downwards_moving" / "response.png").stat().st_size > 10_000


def test_uvms_build_writes_the_user_cache_and_the_fmus_equal_the_checkouts(installed, checkout_fmus):
    from uvms_fmu.app.sweep.identity import fmu_digest
    from uvms_fmu.app.system import ALL_FMUS

    fmu_dir = Path(_py(installed, "from uvms_fmu.app import paths; print(paths.FMU_DIR)").strip())
    r = installed.run(["uvms", "build"], phase="uvms build")
    names = [f"{mid}.fmu" for _, mid in ALL_FMUS.values()]
    for n in names:
        assert f"built {fmu_dir / n}" in r.stdout, r.stdout[-2000:]
        # same content as the checkout's build of the same sources (build stamps aside): the
        # installed package's sweep cases have the checkout's keys
        assert fmu_digest(fmu_dir / n) == fmu_digest(checkout_fmus / n), n
    assert not list(installed.venv.rglob("*.fmu")), "nothing is built into site-packages"
    assert (fmu_dir / "uvms.ssp").is_file() and (fmu_dir / "SystemStructureDP.ssd").is_file()


def test_uvms_sweep_of_a_copied_spec_equals_the_checkouts_cases(installed, checkout_fmus):
    from uvms_fmu.app import sweep

    spec = installed.work / "small.toml"  # base scenario by name: the installed package's
    spec.write_text(
        SPEC.format(name="small", base="8.3.1_downwards_still", window=0.5, stop=1.0, step=0.02, shoulder="[-60, 0]")
    )
    installed.run(
        ["uvms", "sweep", str(spec), "--workers", "1", "--quiet"], phase="uvms sweep (4 cases, local cluster)"
    )
    df = sweep.read_table(installed.work / "results" / "sweeps" / "small" / "small.parquet")
    assert list(df["status"]) == ["ok"] * 4, df["error"].tolist()
    here = [sweep.run_case(c) for c in sweep.build_cases(sweep.load_spec(spec))]  # this checkout, serially
    for rec in here:
        row = df[df["case"] == rec["index"]].iloc[0]
        assert row["key"] == rec["key"]  # the same case: the same FMU content, system and inputs
        for m, v in rec["metrics"].items():
            assert row[m] == v, (rec["index"], m)  # tolerance 0
    # a package spec by name (validated, not run)
    n = len(sweep.check_sweep("workspace_open_loop", log=lambda *a: None))
    r = installed.run(["uvms", "sweep", "workspace_open_loop", "--dry-run"], phase="uvms sweep NAME --dry-run")
    assert f"workspace_open_loop: {n} cases of 8.3.1_downwards_still.toml, all valid" in r.stdout, r.stdout


def test_uvms_engines_libcosim_equals_the_checkouts(installed, checkout_fmus, tmp_path):
    args = ["engines", "8.2.2_extended_moving", "--engine", "libcosim", "--stop-time", "1"]
    installed.run(["uvms", *args], phase="uvms engines --engine libcosim")
    got = _csv(installed.work / "results" / "8.2.2_extended_moving" / "libcosim.csv")
    subprocess.run(
        [sys.executable, "-m", "uvms_fmu", *args],
        cwd=tmp_path,
        env=_checkout_env(),
        capture_output=True,
        timeout=600,
        check=True,
    )
    want = _csv(tmp_path / "results" / "8.2.2_extended_moving" / "libcosim.csv")
    assert set(got) == set(want) and len(got["time"]) >= 100
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)  # the same FMU content: tolerance 0


def test_readme_python_example_runs_in_the_installed_package(installed):
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = text.split("## Using the FMUs from Python", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    (installed.work / "example.py").write_text(block)
    out = installed.run([installed.bin("python"), "example.py"], phase="README Python example").stdout
    m = re.search(r"max pitch difference: (\S+) rad", out)
    assert m, out
    # README: within 5e-7 rad of the monolithic reference at 10 ms over every 60 s scenario
    assert 0 <= float(m.group(1)) < 5e-7, out


def test_sdist_installs_the_same_package(installed):
    digest = "from uvms_fmu.app import paths; print(paths.layout(), paths.install_digest(), paths.FMU_DIR)"
    _py(installed, "from uvms_fmu.app.system import ensure_built; ensure_built()")  # built by the tests above
    before = _py(installed, digest).split()
    installed.run(
        [installed.bin("python"), "-m", "pip", "install", "-q", "--force-reinstall", "--no-deps", str(installed.sdist)],
        phase="pip install the sdist",
    )
    after = _py(installed, digest).split()
    assert after == before and after[0] == "installed"  # the same files: the same FMU folder
    r = installed.run(["uvms", "run", "8.1_stowed", "--stop-time", "1"], phase="uvms run after the sdist install")
    assert "building the FMUs" not in r.stderr, "the sdist's package is the wheel's: its FMUs are already built"
    assert (installed.work / "results" / "8.1_stowed" / "results.csv").is_file()


SBATCH = r"""#!/bin/bash
# stand-in for SLURM's sbatch (tests/test_wheel.py): runs the job script on this machine, in the
# background, in a session of its own (its process group id is the job id scancel gets)
d="${SBATCH_STANDIN_DIR:?}"; n=$(date +%s%N)
cp "${@: -1}" "$d/job.$n.sh"
setsid bash "$d/job.$n.sh" > "$d/job.$n.log" 2>&1 < /dev/null &
echo "Submitted batch job $!"
"""
SCANCEL = r"""#!/bin/bash
# stand-in for SLURM's scancel (tests/test_wheel.py): ends the job's process group
for id in "$@"; do kill -TERM -- "-$id" 2>/dev/null; done; exit 0
"""


def doc_block(page: str, heading: str, lang: str = "python") -> str:
    """The first ``lang`` block after ``heading`` in ``page``."""
    text = (REPO / page).read_text(encoding="utf-8")
    return text.split(heading, 1)[1].split(f"```{lang}\n", 1)[1].split("```", 1)[0]


def test_slurm_example_of_the_docs_runs_with_a_stand_in_sbatch(installed, checkout_fmus):
    """docs/workspace_maps.md's SLURM example as written (but the dashboard on a free port),
    with dask-jobqueue installed beside the wheel and stand-ins for sbatch and scancel that run
    the job scripts here: dask-jobqueue writes and submits the job scripts, the workers they
    start (the installed venv's python) join the scheduler in the client process, and the
    package's sweep completes; two of its cases equal this checkout's serial runs (tolerance 0)."""
    from uvms_fmu.app import sweep

    installed.run(
        [installed.bin("python"), "-m", "pip", "install", "-q", "dask-jobqueue"], phase="pip install dask-jobqueue"
    )
    stub = installed.root / "slurm"
    stub.mkdir()
    for name, text in (("sbatch", SBATCH), ("scancel", SCANCEL)):
        (stub / name).write_text(text)
        (stub / name).chmod(0o755)
    code = doc_block("docs/workspace_maps.md", "### SLURM (dask-jobqueue)")
    assert ":8787" in code
    (installed.work / "slurm_sweep.py").write_text(code.replace(":8787", ":0"))
    r = installed.run(
        [installed.bin("python"), "slurm_sweep.py"],
        env={"PATH": f"{stub}{os.pathsep}{installed.env['PATH']}", "SBATCH_STANDIN_DIR": str(stub)},
        phase="the docs' SLURM example (4 worker jobs, stand-in sbatch)",
    )
    assert "#SBATCH -J dask-worker" in r.stdout and "#SBATCH --cpus-per-task=1" in r.stdout, r.stdout
    assert f"{installed.venv}/bin/python -m distributed.cli.dask_worker tcp://" in r.stdout, r.stdout
    assert "--nthreads 1" in r.stdout and "export DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False" in r.stdout
    assert len(list(stub.glob("job.*.sh"))) == 4  # cluster.scale(jobs=4)
    df = sweep.read_table(installed.work / "results" / "sweeps" / "workspace_open_loop" / "workspace_open_loop.parquet")
    assert len(df) == 49 and list(df["status"]) == ["ok"] * 49, df["error"].unique()
    assert df["worker"].nunique() > 1, "more than one worker job took cases"
    cases = sweep.build_cases(sweep.load_spec("workspace_open_loop"))
    for c in (cases[0], cases[-1]):
        rec = sweep.run_case(c)
        row = df[df["case"] == c["index"]].iloc[0]
        assert row["key"] == c["key"] and all(row[m] == v for m, v in rec["metrics"].items()), (c["index"], rec)


# -------------------------------------------------------------------------------- items 2-3
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _hidden_paths() -> list[Path]:
    """What the workers must not see: this checkout and the client's environment."""
    import uvms_fmu

    out = {REPO, Path(uvms_fmu.__file__).resolve().parents[1], Path(sys.prefix).resolve()}
    return sorted(p for p in out if not any(q != p and q in p.parents for q in out))


def _start_hidden(inst: Install, cmd: list[str], folder: Path, log: Path) -> subprocess.Popen:
    """``cmd`` from the installed venv in ``folder`` (its home, temporary and cache folders inside
    it), in a private mount namespace where a tmpfs covers :func:`_hidden_paths`."""
    folder.mkdir(parents=True, exist_ok=True)
    for sub in ("tmp", "cache"):
        (folder / sub).mkdir()
    mounts = " && ".join(
        f"mount -t tmpfs -o size=1m,mode=0755 uvms-hidden {shlex.quote(str(p))}" for p in _hidden_paths()
    )
    run = shlex.join(cmd)
    env = {
        **inst.env,
        "HOME": str(folder),
        "TMPDIR": str(folder / "tmp"),
        "XDG_CACHE_HOME": str(folder / "cache"),
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",  # uvms_fmu.app.sweep.SCHEDULER_CONFIG
        "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0",
        "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
    }
    return subprocess.Popen(
        ["unshare", "--mount", "--propagation", "private", "sh", "-c", f"{mounts} && exec {run}"],
        cwd=folder,
        env=env,
        stdout=open(log, "w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _stop(p: subprocess.Popen) -> None:
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    p.wait(30)


@pytest.fixture(scope="module")
def scheduler(installed):
    """A Dask scheduler from the installed venv, hidden from the checkout like the workers."""
    port = _free_port()
    d = installed.root / "scheduler"
    p = _start_hidden(
        installed,
        [installed.bin("dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        d,
        installed.root / "scheduler.log",
    )
    addr = f"tcp://127.0.0.1:{port}"
    try:
        from distributed import Client

        with Client(addr, timeout="60s"):
            pass
        yield addr
    finally:
        _stop(p)


class Workers:
    def __init__(self, inst: Install, addr: str):
        self.inst, self.addr, self.procs = inst, addr, {}

    def start(self, name: str) -> Path:
        folder = Path(tempfile.mkdtemp(dir=self.inst.root, prefix=f"worker_{name}_"))
        self.procs[name] = _start_hidden(
            self.inst,
            [
                self.inst.bin("dask"),
                "worker",
                self.addr,
                "--name",
                name,
                "--nthreads",
                "1",
                "--nworkers",
                "1",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                "--death-timeout",
                "60",
                "--local-directory",
                str(folder / "tmp"),
            ],
            folder,
            folder.with_suffix(".log"),
        )
        return folder

    def kill(self, name: str) -> None:
        _stop(self.procs.pop(name))

    def close(self) -> None:
        for name in list(self.procs):
            self.kill(name)


@pytest.fixture
def workers(installed, scheduler):
    w = Workers(installed, scheduler)
    yield w
    w.close()


def _wait_for(client, names: set, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        have = {w["name"] for w in client.scheduler_info()["workers"].values()}
        if names <= have:
            return
        time.sleep(0.2)
    raise AssertionError(f"workers {names} did not join in {timeout} s")


@pytest.fixture(scope="module")
def long_spec(installed, checkout_fmus, tmp_path_factory):
    """Twelve cases of about a second each (20 s at 10 ms), and their table on a local cluster:
    the reference of the cluster runs."""
    from uvms_fmu.app import sweep

    d = tmp_path_factory.mktemp("spec")
    spec = d / "nofs.toml"
    spec.write_text(
        SPEC.format(
            name="nofs",
            base="8.3.1_downwards_still",
            window=5.0,
            stop=20.0,
            step=0.01,
            shoulder="[-60, -36, -12, 12, 36, 60]",
        )
    )
    t0 = time.perf_counter()
    ref = sweep.run_sweep(spec, out=d / "local", workers=1, progress=False, maps=False, log=lambda *a: None)
    installed.times.append(("the 12-case sweep on a local cluster (reference)", time.perf_counter() - t0))
    assert ref.failed == 0 and ref.total == 12
    return spec, ref.frame


def _same_table(df, ref):
    df, ref = df.sort_values("case").reset_index(drop=True), ref.sort_values("case").reset_index(drop=True)
    assert list(df["key"]) == list(ref["key"])
    for m in ("steady_pitch_deg", "peak_mount_moment_Nm", "stable"):  # the client's FMU bytes: tolerance 0
        np.testing.assert_array_equal(df[m].to_numpy(), ref[m].to_numpy(), err_msg=m)


def test_sweep_on_a_worker_that_cannot_see_the_checkout_equals_the_local_cluster(
    installed, workers, long_spec, tmp_path
):
    from distributed import Client

    from uvms_fmu.app import sweep

    spec, ref = long_spec
    folder = workers.start("a")
    with Client(workers.addr, timeout="60s") as c:
        _wait_for(c, {"a"})
        (seen,) = c.run(os.path.exists, str(REPO / "pyproject.toml")).values()
        assert seen is False, "the worker sees the checkout"
        (where,) = c.run(eval, "__import__('uvms_fmu').__file__").values()
        assert where.startswith(str(installed.venv)), where
        (home,) = c.run(os.path.expanduser, "~").values()
        assert home == str(folder)
    t0 = time.perf_counter()
    r = sweep.run_sweep(
        spec, out=tmp_path / "out", scheduler=workers.addr, progress=False, maps=False, log=lambda *a: None
    )
    installed.times.append(("the 12-case sweep on the hidden worker", time.perf_counter() - t0))
    assert r.failed == 0 and r.ran == 12
    assert set(r.frame["worker"]) == {next(iter(set(r.frame["worker"])))} and r.frame["worker"].iloc[0].startswith(
        "tcp://127.0.0.1:"
    )
    _same_table(r.frame, ref)
    stored = [json.loads(p.read_text()) for p in (tmp_path / "out" / "nofs" / "cases").glob("*.json")]
    assert all("error" not in s["provenance"] for s in stored), stored[0]["provenance"]
    # what the worker ran: the client's FMUs, in its own cache, by content digest
    case = sweep.build_cases(sweep.load_spec(spec))[0]
    blobs = sorted(p.name for p in (folder / "cache" / "uvms_fmu" / "sweep_blobs").iterdir())
    assert {f"{d}.fmu" for d in case["fmus"].values()} <= set(blobs), blobs
    assert sum(b.endswith(".system") for b in blobs) == 1, blobs


def test_worker_killed_and_worker_joining_mid_sweep_complete_every_case_once(installed, workers, long_spec, tmp_path):
    from distributed import Client

    from uvms_fmu.app import sweep

    spec, ref = long_spec
    out = tmp_path / "out"
    cases_dir = out / "nofs" / "cases"
    workers.start("a")
    with Client(workers.addr, timeout="60s") as c:
        _wait_for(c, {"a"})
        client = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "uvms_fmu",
                "sweep",
                str(spec),
                "--scheduler",
                workers.addr,
                "--out",
                str(out),
                "--quiet",
                "--no-maps",
            ],
            env=_checkout_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

        def stored() -> int:
            return len(list(cases_dir.glob("*.json"))) if cases_dir.is_dir() else 0

        def wait(n, timeout=300):
            t0 = time.time()
            while stored() < n:
                assert client.poll() is None, client.communicate()
                assert time.time() - t0 < timeout, f"{stored()} of {n} cases after {timeout} s"
                time.sleep(0.1)

        t0 = time.perf_counter()
        wait(2)
        workers.start("b")  # joins mid-sweep: its own folder and cache, nothing shipped to it yet
        _wait_for(c, {"a", "b"})
        addr_a = next(a for a, w in c.scheduler_info()["workers"].items() if w["name"] == "a")
        wait(stored() + 2)
        done_before_kill = stored()
        workers.kill("a")  # mid-case: a worker's task is never idle while cases remain (saturation 1)
        killed_at = time.time()
        stdout, stderr = client.communicate(timeout=600)
        installed.times.append(("the 12-case sweep, a worker killed and one joining", time.perf_counter() - t0))
    assert client.returncode == 0, stderr[-3000:]
    assert done_before_kill < 12, "the kill came after the last case: nothing was tested"
    assert "(12 cases, 0 failed" in stdout, stdout
    records = [json.loads(p.read_text()) for p in cases_dir.glob("*.json")]
    assert len(records) == 12 and len({r["key"] for r in records}) == 12  # one record per case
    assert sorted(r["index"] for r in records) == list(range(12))
    assert all(r["status"] == "ok" for r in records), [r["error"] for r in records if r["status"] != "ok"]
    by = {r["worker"] for r in records}
    assert addr_a in by and len(by) == 2, by  # both workers completed cases
    import datetime

    for r in records:  # after the kill only b completes cases (1 s of slack for the clocks' resolution)
        fin = datetime.datetime.fromisoformat(r["finished"]).timestamp()
        assert r["worker"] != addr_a or fin <= killed_at + 1, r
    _same_table(sweep.read_table(out / "nofs" / "nofs.parquet"), ref)
