"""Parameter sweeps on Dask (issue 12, uvms_fmu/app/sweep.py, docs/workspace_maps.md).

A real Dask scheduler and two real workers run as separate processes on localhost (``dask
scheduler`` / ``dask worker`` on free ports); the sweep reaches them through ``uvms sweep
--scheduler``. Expected values: the same cases run serially in a fresh process without Dask
(identical floats: the same FMUs and parameters in another process must give the same numbers),
one case through ``uvms run`` of its exported scenario file with the metric recomputed here from
its definition (mean of the pitch over the window, in deg), the analytic relations of the
derived keys (current speed/direction to NED, payload added to the arm's masses), the
Latin-hypercube property (one sample per stratum), and the store's state after an interrupted
sweep (the stored cases are not run again).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="dask/distributed not installed (pyproject.toml dependencies)")

from uvms_fmu.app import sweep  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")
UVMS = [sys.executable, "-m", "uvms_fmu"]

SPEC = """
[sweep]
name = "{name}"
scenario = "{base}"
metrics = {metrics}
steady_window = 0.5
[fixed]
"scenario.stop_time" = {stop}
"scenario.step" = 0.05
[grid]
"joint.shoulder_pitch_deg" = [-60, 0]
"joint.elbow_pitch_deg" = {{start = 60, stop = 120, num = 2}}
"""
DP_BASE = REPO / "scenarios" / "dp" / "8.3.1_downwards_still_dp_measured.toml"
OL_BASE = REPO / "scenarios" / "8.3.1_downwards_still.toml"
DP_METRICS = [
    "steady_pitch_deg",
    "peak_mount_moment_Nm",
    "peak_thrust_N",
    "thrust_margin_frac",
    "max_position_error_m",
    "stable",
]


def _spec(tmp_path, name, base, metrics, stop=1.0, extra="") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(SPEC.format(name=name, base=base, metrics=json.dumps(metrics), stop=stop) + extra)
    return p


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


FAULTS = '''
import os, signal
from uvms_fmu.app.sweep import run_case

def crash_case_1(case):
    """Case 1 kills its worker process (as an FMU's segmentation fault would); the rest run."""
    if case["index"] == 1:
        os.kill(os.getpid(), signal.SIGSEGV)
    return run_case(case)
'''


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Dask scheduler and two single-threaded workers, separate processes on localhost."""
    from distributed import Client

    d = tmp_path_factory.mktemp("dask")
    (d / "sweep_faults.py").write_text(FAULTS)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(d), os.environ.get("PYTHONPATH", "")]),
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(sweep.ALLOWED_FAILURES),
        "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": str(sweep.WORKER_SATURATION),
        "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
    }
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    log = open(d / "dask.log", "w")
    # each in its own process group: a worker is a nanny process and its worker process
    procs = [
        subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=d,
            start_new_session=True,
        )
    ]
    for i in range(2):
        procs.append(
            subprocess.Popen(
                [
                    str(DASK),
                    "worker",
                    addr,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--name",
                    f"w{i}",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                    "--death-timeout",
                    "60",
                ],
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=d,
                start_new_session=True,
            )
        )
    try:
        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        sys.path.insert(0, str(d))
        yield addr
    finally:
        if str(d) in sys.path:
            sys.path.remove(str(d))
        for p in reversed(procs):  # workers first, then the scheduler
            os.killpg(p.pid, signal.SIGTERM)
        deadline = time.time() + 5
        for p in procs:
            try:
                p.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(p.pid, signal.SIGKILL)  # what is left of the group (a nanny's worker process)
            except ProcessLookupError:
                pass
            p.wait(10)
        log.close()


def _serial(spec: Path) -> list[dict]:
    """The spec's cases run one after another in a fresh process, no Dask."""
    code = textwrap.dedent(f"""
        import json, sys
        from uvms_fmu.app import sweep
        cases = sweep.build_cases(sweep.load_spec({str(spec)!r}))
        json.dump([sweep.run_case(c) for c in cases], sys.stdout)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout)


def test_sweep_on_external_scheduler_matches_serial_runs(cluster, tmp_path):
    spec = _spec(tmp_path, "ext", DP_BASE, DP_METRICS)
    r = subprocess.run(
        UVMS + ["sweep", str(spec), "--scheduler", cluster, "--out", str(tmp_path / "out"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"scheduler {cluster}: 2 workers" in r.stdout and "Dask dashboard:" in r.stdout
    df = sweep.read_table(tmp_path / "out" / "ext" / "ext.parquet")
    assert list(df["status"]) == ["ok"] * 4, df["error"].tolist()
    assert df["worker"].nunique() == 2, "both workers took cases"
    serial = _serial(spec)
    for rec in serial:
        row = df[df["case"] == rec["index"]].iloc[0]
        assert rec["status"] == "ok"
        for m in DP_METRICS:  # identical floats (tolerance 0)
            assert row[m] == rec["metrics"][m], (rec["index"], m, row[m], rec["metrics"][m])
    # thrust margin = 1 - peak / f_max, f_max = minerva2.thruster_max_force (1000 N, minerva2.toml)
    np.testing.assert_allclose(df["thrust_margin_frac"], 1 - df["peak_thrust_N"] / 1000.0, rtol=0, atol=1e-12)

    # one case through `uvms run` of its exported scenario file; steady pitch recomputed here
    case = sweep.write_case_file(sweep.build_cases(sweep.load_spec(spec))[3], tmp_path / "case_0003.toml")
    r = subprocess.run(
        UVMS + ["run", str(case), "--out", str(tmp_path / "run"), "--no-plot", "--quiet", "--format", "npz"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    from uvms_fmu.cosim.results import read_results

    res = read_results(tmp_path / "run" / "case_0003" / "results.npz")
    window = res["time"] >= res["time"][-1] - 0.5 * (1 + 1e-12)
    expected = float(np.mean(np.degrees(res["vehicle.euler.pitch"][window])))
    row = df[df["case"] == 3].iloc[0]
    assert row["steady_pitch_deg"] == pytest.approx(expected, rel=0, abs=1e-12)


def test_case_that_kills_its_worker_is_recorded_failed_and_the_rest_complete(cluster, tmp_path):
    import sweep_faults  # written by the fixture, importable by the workers (PYTHONPATH)
    from distributed import Client

    with Client(cluster, timeout="30s") as c:  # the other test may have left workers restarting
        c.wait_for_workers(2, timeout=60)
    spec = _spec(tmp_path, "crash", OL_BASE, ["steady_pitch_deg", "peak_mount_moment_Nm", "stable"], stop=0.5)
    r = sweep.run_sweep(
        spec,
        out=tmp_path / "out",
        scheduler=cluster,
        progress=False,
        task=sweep_faults.crash_case_1,
        log=lambda *a: None,
    )
    df = r.frame
    assert df.loc[df["case"] == 1, "status"].item() == "failed"
    err = df.loc[df["case"] == 1, "error"].item()
    assert "KilledWorker" in err and "died" in err, err
    assert df.loc[df["case"] == 1, "stable"].item() == 0.0
    ok = df[df["case"] != 1]
    assert list(ok["status"]) == ["ok"] * 3, ok["error"].tolist()
    assert np.isfinite(ok["steady_pitch_deg"]).all()
    # the stored record of the dead worker is marked as infrastructure: a repeated sweep retries it
    rec = json.loads(
        (tmp_path / "out" / "crash" / "cases" / f"{df.loc[df['case'] == 1, 'key'].item()}.json").read_text()
    )
    assert rec["infrastructure"] is True


def test_interrupted_sweep_resumes_with_only_the_missing_cases(tmp_path):
    spec = _spec(
        tmp_path,
        "resume",
        OL_BASE,
        ["steady_pitch_deg", "stable"],
        stop=1.0,
        extra='[random]\nn = 2\n"current.speed" = {low = 0.0, high = 0.2}\n',
    )
    out = tmp_path / "out"
    cmd = UVMS + ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    cases = out / "resume" / "cases"
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 180 and len(list(cases.glob("*.json"))) < 2 and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    so, se = p.communicate(timeout=120)
    stored = {f.name: (f.stat().st_mtime_ns, f.read_text()) for f in cases.glob("*.json")}
    assert p.returncode == 130, (so, se)
    assert "stopped by SIGINT" in se and "the same command resumes" in so
    assert 2 <= len(stored) < 8, f"{len(stored)} of 8 stored when interrupted: the test needs it stopped mid-way"
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{len(stored)} stored in {cases}, {8 - len(stored)} to run" in r.stdout
    after = {f.name: (f.stat().st_mtime_ns, f.read_text()) for f in cases.glob("*.json")}
    assert len(after) == 8
    assert all(after[k] == v for k, v in stored.items()), "a stored case was run again"
    df = sweep.read_table(out / "resume" / "resume.parquet")
    assert list(df["status"]) == ["ok"] * 8
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)  # all stored: nothing runs, no cluster
    assert "8 stored" in r.stdout and "0 to run" in r.stdout and "Dask" not in r.stdout


def test_bad_spec_is_one_line_naming_file_key_and_value(tmp_path):
    spec = _spec(
        tmp_path,
        "bad",
        OL_BASE,
        ["steady_pitch_deg"],
        extra='[lhs]\nn = 2\n"joint.wrist_pitch_deg" = {low = -150, high = -130}\n',
    )
    r = subprocess.run(
        UVMS + ["sweep", str(spec), "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert str(spec) in r.stderr and "[lhs] joint.wrist_pitch_deg" in r.stderr and "outside" in r.stderr
    bad = tmp_path / "bad2.toml"
    bad.write_text(
        spec.read_text()
        .replace('"stable"', '"stabel"')
        .replace('["steady_pitch_deg"]', '["steady_pitch_deg", "peak_thrust_N"]')
    )
    r = subprocess.run(UVMS + ["sweep", str(bad), "--dry-run"], capture_output=True, text=True, timeout=60)
    assert (
        r.returncode == 2 and "[sweep] metrics" in r.stderr and "peak_thrust_N" in r.stderr and "uvms_dp" in r.stderr
    ), r.stderr


def test_derived_keys_and_samples(tmp_path):
    spec = sweep.load_spec(
        _spec(
            tmp_path,
            "keys",
            OL_BASE,
            ["stable"],
            extra=textwrap.dedent("""
        [lhs]
        n = 5
        "current.speed" = {low = 0.0, high = 1.0}
        "current.direction_deg" = {low = 0.0, high = 360.0}
        "payload.mass_kg" = {low = 0.0, high = 68.0}
        """),
        )
    )
    cases = sweep.build_cases(spec, check_fmu_parameters=False)
    assert len(cases) == 4 * 5  # grid 2 x 2 times 5 samples
    from uvms_fmu.physics.params import load_parameters

    ps = load_parameters("default")
    for c in cases:
        v, raw = c["values"], c["raw"]
        s, d = v["current.speed"], np.radians(v["current.direction_deg"])
        np.testing.assert_allclose(
            raw["parameters"]["environment.current_ned"], [s * np.cos(d), s * np.sin(d), 0.0], atol=1e-15
        )
        for k in ("gripper_mass", "mass_air", "mass_water"):
            assert raw["parameters"][f"orion7r.{k}"] == pytest.approx(
                ps[f"orion7r.{k}"] + v["payload.mass_kg"], abs=1e-12
            )
        q = raw["trajectory"]["q_start_deg"]
        assert (q[1], q[2]) == (v["joint.shoulder_pitch_deg"], v["joint.elbow_pitch_deg"])
    # Latin hypercube: each of the n equal strata of every parameter holds exactly one sample
    first = [c["values"] for c in cases[:5]]
    for key, lo, hi in (("current.speed", 0, 1), ("current.direction_deg", 0, 360), ("payload.mass_kg", 0, 68)):
        strata = sorted(int((x[key] - lo) / (hi - lo) * 5) for x in first)
        assert strata == [0, 1, 2, 3, 4], (key, strata)
    assert len({c["key"] for c in cases}) == 20  # every case its own key
    again = sweep.build_cases(sweep.load_spec(spec.path), check_fmu_parameters=False)
    assert [c["key"] for c in again] == [c["key"] for c in cases]  # same spec, same keys (seeded samples)


def test_table_round_trips_through_parquet_and_csv(tmp_path, rng):
    """Every float64 of a table comes back bit for bit from both formats; text stays text."""
    spec = sweep.load_spec(_spec(tmp_path, "tbl", OL_BASE, ["steady_pitch_deg", "stable"]))
    cases = sweep.build_cases(spec, check_fmu_parameters=False)
    store = sweep.Store(tmp_path / "out" / "tbl")
    for c, x in zip(cases, rng.normal(size=len(cases)) * 1e-3):
        ok = c["index"] != 2
        store.put(
            {
                "key": c["key"],
                "index": c["index"],
                "values": c["values"],
                "worker": "w",
                "status": "ok" if ok else "failed",
                "error": "" if ok else "CoSimulationError: x",
                "metrics": {"steady_pitch_deg": float(x) if ok else float("nan"), "stable": 1.0 if ok else 0.0},
                "wall_s": 0.1 + x,
            }
        )
    df = sweep.table(spec, cases, store)
    for fmt in ("parquet", "csv"):
        back = sweep.read_table(sweep.write_table(df, tmp_path / f"t.{fmt}", fmt))
        assert list(back.columns) == list(df.columns)
        for col in df.columns:
            a, b = df[col].to_numpy(), back[col].to_numpy()
            if df[col].dtype.kind == "f":
                assert np.array_equal(a, b, equal_nan=True), (fmt, col)
            else:
                assert [str(v) for v in a] == [str(v) for v in b], (fmt, col)


def _doc_block(heading: str, lang: str) -> str:
    """The first ``lang`` block after ``heading`` in docs/workspace_maps.md."""
    text = (REPO / "docs" / "workspace_maps.md").read_text(encoding="utf-8")
    return text.split(heading, 1)[1].split(f"```{lang}\n", 1)[1].split("```", 1)[0]


def test_kubernetes_manifest_of_the_docs_carries_the_sweep_settings():
    """docs/workspace_maps.md's DaskCluster manifest: the scheduler settings a sweep needs
    (uvms_fmu.app.sweep.SCHEDULER_CONFIG) and the workers' (WORKER_CONFIG, one thread) in the
    form Dask reads from the environment, the image the Dockerfile above it builds."""
    import yaml

    text = (REPO / "docs" / "workspace_maps.md").read_text(encoding="utf-8")
    manifest = yaml.safe_load(_doc_block("### Kubernetes (dask-kubernetes operator)", "yaml"))
    dockerfile = _doc_block("### Kubernetes (dask-kubernetes operator)", "dockerfile")
    assert manifest["kind"] == "DaskCluster" and manifest["apiVersion"] == "kubernetes.dask.org/v1"
    want = {
        "DASK_" + k.upper().replace(".", "__").replace("-", "_"): str(v)
        for k, v in {**sweep.SCHEDULER_CONFIG, "distributed.worker.profile.enabled": False}.items()
    }
    for part in ("scheduler", "worker"):
        (c,) = manifest["spec"][part]["spec"]["containers"]
        assert {e["name"]: e["value"] for e in c["env"]} == want, part
        assert c["image"] == "uvms-fmu-worker:0.1.0" and f"-t {c['image']}" in text
    (w,) = manifest["spec"]["worker"]["spec"]["containers"]
    assert w["args"][:4] == ["dask", "worker", "--nthreads", "1"]
    import uvms_fmu

    assert "pip install" in dockerfile and f"uvms_fmu-{uvms_fmu.__version__}-py3-none-any.whl" in dockerfile
