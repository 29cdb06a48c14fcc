"""Every script in benchmarks/ runs in its quick mode (``--quick``: small sizes, short runs, best
of 1) and prints its table, so that none can rot unnoticed (issue 19 item 5; benchmarks/speed.py
had crashed for a day on a renamed result attribute before anyone reran it).

A smoke test, not a timing test: it checks that each script exits 0 and prints the rows and
columns of its table (the labels below come from the scripts' own print statements), never
the timings, which on the shared 2-core machine vary by 3x between runs. The figures of the
full runs are in docs/benchmarks.md and docs/workspace_maps.md, dated. Each script runs in a
fresh interpreter, as a user would start it; the scripts that build FMUs get the repository's
built FMUs instead (``--fmus``, symlinked into a temporary folder so nothing is written into
fmus/). Cost: about 60 s on a quiet machine, the sweep benchmark's three local Dask clusters
and speed.py's build of the no-physics FMUs the largest part.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The repository's built FMUs and system files (built on first use), symlinked into a
    temporary folder: scripts that add files beside them (master_regression's toy FMUs) write
    there, not into fmus/."""
    from uvms_fmu.app.system import FMU_DIR, ensure_built

    ensure_built(FMU_DIR)
    d = tmp_path_factory.mktemp("bench_fmus")
    for p in FMU_DIR.iterdir():
        if p.suffix in (".fmu", ".ssd", ".ssp"):
            (d / p.name).symlink_to(p)
    sys.path.insert(0, str(REPO / "tests"))
    from toy_fmus.build_toys import build_toys

    build_toys(d / "toys")  # shared by bench_master and master_regression (which looks for them there)
    return d


def run(*args, timeout=600) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run(
        [sys.executable, *map(str, args)], cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert r.returncode == 0, f"{args}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return r.stdout


def has_rows(out: str, *patterns: str) -> None:
    """Each pattern (a regular expression) matches a line of the output."""
    for p in patterns:
        assert re.search(p, out, flags=re.M), f"no line matching {p!r} in:\n{out[-3000:]}"


NUM = r"-?\d+(\.\d+)?(e[-+]?\d+)?"

#: every script and the test that runs it; a new script must be added here (checked below)
SCRIPTS = {
    "auto_step.py",
    "bench_cosim.py",
    "bench_master.py",
    "bench_physics.py",
    "bench_summary.py",
    "bench_sweep.py",
    "bench_view.py",
    "fmi_calls.py",
    "master_regression.py",
    "proto_rne.py",
    "scenario_regression.py",
    "snapshot_results.py",
    "speed.py",
    "whole_runs.py",
}


def test_every_benchmark_script_has_a_smoke_test():
    assert {p.name for p in BENCH.glob("*.py")} == SCRIPTS


def test_speed(fmus):
    out = run(BENCH / "speed.py", "--quick", "--fmus", fmus)
    has_rows(
        out,
        r"^scenario\s+compiled s\s+RTF\s+numpy s",
        rf"^8\.3\.2_downwards_moving\s+{NUM} \(\s*{NUM}\)",
        rf"^  arm physics\s+{NUM}\s+{NUM}\s+{NUM}",
        rf"^8\.3\.2, values via pythonfmu\s+{NUM} \(\s*{NUM}\)",
        rf"^  coupling plain-C FMU raw \(same sizes\)\s+{NUM}",
        rf"^  whole step\s+{NUM}\s+{NUM}\s+{NUM}",
        rf"^  ecos\s+{NUM} s\s+RTF",
        rf"^  libcosim\s+{NUM} s\s+RTF",
    )
    # the compiled worker ran the compiled kernels, the other one the numpy fallback
    has_rows(out, r"^worker backends: c \(.*\); numpy$")


def test_auto_step(fmus):
    out = run(BENCH / "auto_step.py", "--quick", "--fmus", fmus)
    has_rows(
        out,
        r"^scenario\s+step\s+CPU s",
        r"^8\.3\.2_downwards_moving\s+10 ms",
        r"^8\.3\.2_downwards_moving\s+100 ms",
        r"auto 0\.0001.*cheapest|auto 0\.0001.*  (none|\d+ ms)",
    )
    out = run(BENCH / "auto_step.py", "--quick", "--estimate", "--fmus", fmus)
    has_rows(out, r"max\|y_H - y_H/2\| rad", rf"^ 0\.200\s+{NUM}", rf"^ 0\.100\s+{NUM}")


def test_whole_runs(fmus):
    out = run(BENCH / "whole_runs.py", "--quick", "--fmus", fmus)
    has_rows(
        out,
        r"^before: ",
        rf"^8\.3\.2_downwards_moving\s+10 ms\s+1\s+100\s+{NUM}",
        rf"^8\.3\.2_downwards_moving\s+auto 1e-05\s+1\s+100\s+{NUM}",
        rf"^dp/8\.3\.2_downwards_moving_dp_measured\s+10 ms\s+1\s+100\s+{NUM}",
        r"^after: ",
    )


def test_bench_cosim(fmus):
    out = run(BENCH / "bench_cosim.py", "--quick", "--fmus", fmus)
    has_rows(
        out,
        rf"^8\.3\.2_downwards_moving\s+10ms\s+{NUM}",
        rf"^  arm\s+raw set\+doStep\+get\s+{NUM}",
        r"master / raw FMI calls = ",
        *(rf"^  {re.escape(c)}\s+{NUM}\s+{NUM}x delayed" for c in ("delayed", "interface-inertia+extrapolation")),
        rf"^  iterated\s+{NUM}",
    )


def test_bench_master(fmus):
    out = run(BENCH / "bench_master.py", "--quick", "--toys", fmus / "toys")
    has_rows(out, r"^loop\s+us per FMU step", r"^raw ctypes set\+step\+get", r"^master gauss-seidel", r"iterated")


def test_bench_physics():
    out = run(BENCH / "bench_physics.py", "--quick")
    has_rows(
        out,
        rf"^vehicle state derivative, still water\s+{NUM}",
        rf"^arm inverse dynamics, moving base, no drag\s+{NUM}",
        rf"^Pinocchio rnea, floating base.*\s+{NUM}\s+1\.0$",  # Pinocchio is a test dependency: measured, not skipped
        r"^monolithic reference, 2 s downwards-moving",
    )


def test_bench_summary():
    out = run(BENCH / "bench_summary.py", "--quick")
    has_rows(out, r"^2 results, 202 rows", rf"^uvms summary \(fresh process\), s\s+{NUM}\s+{NUM}")


def test_bench_sweep():
    out = run(BENCH / "bench_sweep.py", "--quick")
    has_rows(
        out,
        r"^## 4-case sweep",
        rf"^\s+1\s+{NUM}\s+{NUM}",
        rf"^\s+2\s+{NUM}\s+{NUM}",
        r"tables identical: True",
        r"^## beyond the cases \(4 cases",
        rf"^local cluster start-up and close, 1 worker\s+{NUM} s",
        rf"^Dask's own time per case\s+{NUM} s with the start-up",
        rf"^client memory, resident MiB\s+before {NUM}, after 1 worker {NUM}",
        r"^travels per case, pickled bytes\s+case to the worker \d+ .*result back \d+",
        r"^travels once per sweep .*\s\d+ bytes",
        r"^one `uvms run` of the same case",
        r"^ok \(reference\).* 0/1 failed",
        r"^FMU rejects a parameter at initialisation .* 1/1 failed",
        r"^diverges .* 1/1 failed",
        r"^kills its worker .* 1/1 failed KilledWorker",
    )


def test_bench_view():
    """One page in one fresh headless Chromium (about 4 s): its row of size, open time, CPU, the
    open's breakdown and the frame rate. Without Chromium: failed where it is required
    (UVMS_REQUIRE_CHROMIUM=1, .ci/run), else skipped with the reason (as tests/test_view.py)."""
    from uvms_fmu.app.browser import BrowserError, find_chromium

    try:
        find_chromium()
    except BrowserError as e:
        if os.environ.get("UVMS_REQUIRE_CHROMIUM") == "1":
            pytest.fail(f"headless Chromium is required here (UVMS_REQUIRE_CHROMIUM=1): {e}")
        print(f"test_bench_view: no headless Chromium: {e}")
        pytest.skip(f"no headless Chromium: {e}")
    out = run(BENCH / "bench_view.py", "--quick")
    has_rows(
        out,
        r"^\| page \| rows \| size MB \| ready ms \(best, median, worst\)",
        rf"^\| synthetic 2 s at 10 ms, every drawn column \| 201 \| {NUM} \| {NUM}, {NUM}, {NUM} \| {NUM} \| module {NUM}, "
        rf"parsed {NUM}, decoded {NUM}, scenes {NUM}, plots {NUM}, render {NUM}, ready {NUM} \| {NUM} \| {NUM}, {NUM} \|$",
    )


def test_master_regression(fmus, tmp_path):
    """save, then compare on the same code: every case bit-identical (a deterministic master)."""
    f = tmp_path / "before.npz"
    run(BENCH / "master_regression.py", "save", f, "--quick", "--fmus", fmus)
    out = run(BENCH / "master_regression.py", "compare", f, "--quick", "--fmus", fmus)
    has_rows(out, r"^toy/iterated/end .* bit-identical", r"^scenario/8\.3\.2_downwards_moving\.toml .* bit-identical")
    assert out.rstrip().endswith("ALL BIT-IDENTICAL")


def test_proto_rne():
    out = run(BENCH / "proto_rne.py", "--quick")
    has_rows(out, rf"^  numpy \(fallback\)\s+{NUM}", rf"^  C via ctypes \(the package call\)\s+{NUM}", r"^  numba")


def test_snapshot_results(fmus, tmp_path):
    """Two snapshots of the same code compare to exactly zero."""
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for f in (a, b):
        run(BENCH / "snapshot_results.py", "save", f, "--quick", "--fmus", fmus)
    out = run(BENCH / "snapshot_results.py", "compare", a, b)
    rows = [line.split() for line in out.splitlines() if line.startswith("8.")]
    assert len(rows) == 5 and all(float(x) == 0.0 for r in rows for x in r[1:]), out


def test_fmi_calls(fmus):
    out = run(BENCH / "fmi_calls.py", "--quick", "--fmus", fmus)
    has_rows(
        out,
        *(
            rf"^  {inst}\s+{NUM} us\s+plain-C FMU with\s+\d+ variables\s+{NUM} us\s+ratio"
            for inst in ("vehicle", "arm")
        ),
    )


def test_scenario_regression(tmp_path):
    """save, then compare on the same code: every scenario bit-identical."""
    f = tmp_path / "before.npz"
    run(BENCH / "scenario_regression.py", "save", f, "--quick")
    out = run(BENCH / "scenario_regression.py", "compare", f, "--quick")
    has_rows(out, r"^8\.1_stowed\.toml: bit-identical", r"^dp/.*: bit-identical")
    assert out.rstrip().endswith("all bit-identical")
