"""Speed of the co-simulation with the compiled kernels and with the numpy fallback, side by side
in one run (issue "performance"; figures recorded in docs/benchmarks.md):

* the five thesis scenarios at 10 ms, the scenarios' default coupling, the project's master:
  wall time, real-time factor, largest attitude error against the monolithic reference
  (``uvms_fmu/app/reference.py``), compiled kernels vs ``UVMS_KERNELS=numpy``;
* one macro step of 8.3.2 split into the arm, the vehicle, the coupling (each: raw set + doStep
  + get of its connected variables through ctypes, ``bench_cosim.raw_fmu_costs``) minus the
  same for the no-physics floor, and the plumbing: the floor FMUs (copies of the three FMUs
  with the same variable tables and setup/step/compute_outputs emptied) and the master;
* ecos and libcosim running the same scenario SSP (8.3.2), compiled kernels;
* the monolithic reference (in-process, DOP853) of each scenario.

Each backend runs in its own subprocess (an FMU's code reads ``UVMS_KERNELS`` when its bundle is
first imported in a process). Run: python benchmarks/speed.py [--quick] [--fmus DIR]
(--quick: a smoke run of every part, tests/test_benchmarks_smoke.py: 8.3.2 only, 1 s runs, short
timing loops, the engines 1 s; its figures are not the benchmark's; --fmus: the system's FMUs
already built there, e.g. fmus/, instead of a fresh build)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms_fmu.app import scenario as sc
from uvms_fmu.app.system import FMU_BUNDLE, FMUS, REPO, SSD_NAME, build_all
from uvms_fmu.fmi.build import build_fmu

THESIS = sc.THESIS  # the five thesis scenarios of ch. 8
FLOOR_PATCH = """

# ---- no-physics floor (benchmarks/speed.py): the same variable table, nothing computed
from uvms_fmu.fmi.slave import TableSlave as _FloorBase
{cls}.setup = _FloorBase.setup
{cls}.step = lambda self, t, h: None
{cls}.compute_outputs = _FloorBase.compute_outputs
{cls}.hidden_state = _FloorBase.hidden_state
{cls}.restore_hidden_state = _FloorBase.restore_hidden_state
"""


def build_floor(real_dir: Path, floor_dir: Path) -> None:
    """A copy of the system whose three FMUs keep their tables but compute nothing."""
    shutil.copytree(real_dir, floor_dir)
    with tempfile.TemporaryDirectory() as tmp:
        for inst, (src, cls) in FMUS.items():
            script = Path(tmp) / Path(src).name
            script.write_text((REPO / "fmus" / src).read_text() + FLOOR_PATCH.format(cls=cls))
            out = build_fmu(script, Path(tmp) / "out", REPO / "uvms_fmu", FMU_BUNDLE)
            shutil.copy2(out, floor_dir / out.name)


def attitude_error(res, ref) -> float:
    return max(
        float(
            np.abs(np.asarray(res[f"vehicle.euler.{a}"]) - ref[: len(np.asarray(res[f"vehicle.euler.{a}"])), i]).max()
        )
        for i, a in enumerate(("roll", "pitch", "yaw"))
    )


#: --quick: stop time of the runs (s), raw-loop steps, master slope run lengths (steps)
QUICK_STOP, QUICK_RAW_STEPS, QUICK_SLOPE = 1.0, 100, (20, 60)


def worker(fmu_dir: Path, floor_dir: Path, refs: Path, quick: bool) -> dict:
    """Everything measured with one kernel backend (this process's UVMS_KERNELS)."""
    import types

    import bench_cosim as bc

    from uvms_fmu.physics import kernels

    # per-step costs in CPU time of this process: on the shared machine the wall clock counts the
    # other jobs' time slices too (bench_cosim's own timings use perf_counter)
    bc.time = types.SimpleNamespace(perf_counter=time.process_time)

    out = {"backend": "c" if kernels.LIB is not None else "numpy", "reason": kernels.REASON, "scenarios": {}}
    # UVMS_GUARD_VALUES=python: every FMI call through pythonfmu into Python, as before the guard
    # served the values (uvms_fmu/fmi/slave.py); measured for 8.3.2 and the per-step split only
    through_python = os.environ.get("UVMS_GUARD_VALUES", "") == "python"
    out["guard"] = "python" if through_python else "shared"
    R = np.load(refs)
    if quick:
        bc.REPEAT = 1
    raw_kw = {"n_steps": QUICK_RAW_STEPS} if quick else {}
    slope_kw = {"n": QUICK_SLOPE} if quick else {}
    for name in THESIS[-1:] if quick or through_python else THESIS:
        scn = sc.load_scenario(sc.SCENARIO_DIR / f"{name}.toml")
        stop = QUICK_STOP if quick else scn.stop_time
        m, h = bc._master(scn, fmu_dir / SSD_NAME)
        t0, c0 = time.perf_counter(), time.process_time()
        res = m.run(stop, h, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        out["scenarios"][name] = {
            "wall": wall,
            "cpu": cpu,
            "rtf": stop / cpu,
            "att_err": attitude_error(res, R[name]),
        }
    scn = sc.load_scenario(sc.SCENARIO_DIR / "8.3.2_downwards_moving.toml")
    # real and floor interleaved, best of two rounds of bench_cosim's best-of-3 (a noisy machine)
    for _ in range(1 if quick else 2):
        for key, d in (("raw", fmu_dir), ("raw_floor", floor_dir)):
            r = bc.raw_fmu_costs(scn, d / SSD_NAME, **raw_kw)
            out[key] = {k: min(v, out.get(key, {}).get(k, math.inf)) for k, v in r.items()}
        for key, d in (("step", fmu_dir), ("step_floor", floor_dir)):
            out[key] = min(out.get(key, math.inf), bc.master_step_cost(scn, d / SSD_NAME, **slope_kw))
    if out["backend"] == "c" and not through_python:
        # a plain-C FMU with as many variables and connected inputs and outputs as each FMU: its raw
        # loop is the cost of the FMI calls through ctypes alone (benchmarks/fmi_calls.py)
        import fmi_calls
        from fmpy import read_model_description

        from uvms_fmu.cosim.ssp import read_ssd

        spec = read_ssd(fmu_dir / SSD_NAME)
        out["plain_c"] = {}
        for inst in ("arm", "vehicle", "coupling"):
            n_vars = len(read_model_description(str(spec.fmu_path(inst))).modelVariables)
            n_in = len([c for c in spec.connections if c[2] == inst])
            n_out = len({c[1] for c in spec.connections if c[0] == inst})
            out["plain_c"][inst] = fmi_calls.plain_c_cost(n_vars, n_in, QUICK_RAW_STEPS if quick else 2000, k_out=n_out)
    if out["backend"] == "c" and not through_python:
        from uvms_fmu.app.engine_runs import run_scenario, write_scenario_ssp

        out["engines"] = {}
        with tempfile.TemporaryDirectory() as tmp:
            archive, _ = write_scenario_ssp(scn, Path(tmp), fmu_dir=fmu_dir)
            for eng in ("ecos", "libcosim"):
                try:
                    stop = QUICK_STOP if quick else scn.stop_time
                    t0 = time.perf_counter()
                    res = run_scenario(scn, eng, archive, stop_time=stop)
                    wall = time.perf_counter() - t0
                    out["engines"][eng] = {
                        "wall": wall,
                        "rtf": stop / wall,
                        "att_err": attitude_error(res, R["8.3.2_downwards_moving"]),
                    }
                except Exception as e:  # noqa: BLE001 - an engine missing here is reported, not fatal
                    out["engines"][eng] = {"error": f"{type(e).__name__}: {str(e)[:200]}"}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: 8.3.2 only, 1 s runs, short timing loops")
    ap.add_argument("--fmus", type=Path, help="the system's FMUs already built in DIR (default: a fresh build)")
    ap.add_argument("--worker", nargs=3, metavar=("FMU_DIR", "FLOOR_DIR", "REFS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(Path(args.worker[0]), Path(args.worker[1]), Path(args.worker[2]), args.quick)))
        return
    from uvms_fmu.physics import kernels

    d = Path(tempfile.mkdtemp(prefix="uvms_speed_"))
    t0 = time.perf_counter()
    real = args.fmus if args.fmus is not None else d / "real"
    if not (real / SSD_NAME).is_file():
        build_all(real)
    build_floor(real, d / "floor")
    print(
        f"uvms_fmu speed benchmark, {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}; build {time.perf_counter() - t0:.0f} s"
    )
    print(f"compiled kernels in this process: {kernels.REASON}")
    refs, t_ref = {}, {}
    for name in THESIS[-1:] if args.quick else THESIS:
        scn = sc.load_scenario(sc.SCENARIO_DIR / f"{name}.toml")
        t0 = time.process_time()
        r = sc.reference(scn, stop_time=QUICK_STOP if args.quick else None)
        t_ref[name] = time.process_time() - t0
        refs[name] = r.block("vehicle.euler")
    np.savez(d / "refs.npz", **refs)
    runs = {}
    for backend in ("c", "numpy", "c-python"):
        env = {k: v for k, v in os.environ.items() if k not in ("UVMS_KERNELS", "UVMS_GUARD_VALUES")}
        if backend == "numpy":
            env["UVMS_KERNELS"] = "numpy"
        if backend == "c-python":  # the values through pythonfmu, as before the guard shared them
            env["UVMS_GUARD_VALUES"] = "python"
        cmd = [sys.executable, __file__, "--worker", str(real), str(d / "floor"), str(d / "refs.npz")]
        r = subprocess.run(cmd + (["--quick"] if args.quick else []), env=env, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"{backend} worker failed:\n{r.stderr[-3000:]}")
        runs[backend] = json.loads(r.stdout.strip().splitlines()[-1])
    c, n, cp = runs["c"], runs["numpy"], runs["c-python"]
    print(f"worker backends: {c['backend']} ({c['reason']}); {n['backend']}")
    if args.quick:
        print(f"--quick: {QUICK_STOP:g} s runs and short timing loops, a smoke run (not the benchmark's figures)")
    print(
        f"\nwhole {QUICK_STOP if args.quick else 60:g} s runs at 10 ms, the project's master; CPU s of the process (wall s), real-time factor on CPU time;"
        " attitude error: max |euler - reference| rad; reference: monolithic DOP853 in-process (CPU s)"
    )
    print(
        f"{'scenario':26s} {'compiled s':>15s} {'RTF':>6s} {'numpy s':>15s} {'RTF':>6s} {'speed-up':>8s}"
        f" {'att. err c':>11s} {'att. err np':>11s} {'reference s':>11s}"
    )
    for name in c["scenarios"]:
        a, b = c["scenarios"][name], n["scenarios"][name]
        print(
            f"{name:26s} {a['cpu']:6.2f} ({a['wall']:6.2f}) {a['rtf']:6.1f} {b['cpu']:6.2f} ({b['wall']:6.2f}) {b['rtf']:6.1f}"
            f" {b['cpu'] / a['cpu']:7.2f}x {a['att_err']:11.2e} {b['att_err']:11.2e} {t_ref[name]:11.2f}"
        )
    a, b = c["scenarios"]["8.3.2_downwards_moving"], cp["scenarios"]["8.3.2_downwards_moving"]
    print(
        f"{'8.3.2, values via pythonfmu':26s} {b['cpu']:6.2f} ({b['wall']:6.2f}) {b['rtf']:6.1f}"
        f"   (compiled kernels, UVMS_GUARD_VALUES=python: {b['cpu'] / a['cpu']:.2f}x the CPU of the shared values)"
    )
    print(
        "\none 10 ms macro step of 8.3.2, CPU us (raw = set + doStep + get of the FMU's connected variables;"
        " physics = raw - raw of its no-physics floor copy; via pythonfmu: compiled kernels, UVMS_GUARD_VALUES=python):"
    )
    print(f"  {'part':34s} {'compiled':>9s} {'numpy':>9s} {'via pythonfmu':>13s}")
    runs3 = (c, n, cp)
    for inst in ("arm", "vehicle", "coupling"):
        pc, pn, pp = (x["raw"][inst] - x["raw_floor"][inst] for x in runs3)
        print(f"  {inst + ' physics':34s} {pc * 1e6:9.1f} {pn * 1e6:9.1f} {pp * 1e6:13.1f}")
    for inst in ("arm", "vehicle", "coupling"):
        fc, fn, fp = (x["raw_floor"][inst] for x in runs3)
        print(f"  {inst + ' floor raw FMI calls':34s} {fc * 1e6:9.1f} {fn * 1e6:9.1f} {fp * 1e6:13.1f}")
    if "plain_c" in c:
        for inst in ("arm", "vehicle", "coupling"):
            pc = c["plain_c"][inst]
            print(
                f"  {inst + ' plain-C FMU raw (same sizes)':34s} {pc * 1e6:9.1f}"
                f"   floor / plain C: {c['raw_floor'][inst] / pc:5.2f}x shared, {cp['raw_floor'][inst] / pc:5.2f}x via pythonfmu"
            )
    for x in runs3:
        x["floor_fmus"] = sum(x["raw_floor"].values())
        x["master"] = x["step_floor"] - x["floor_fmus"]
    for label, key in (
        ("plumbing: floor FMUs raw FMI calls", "floor_fmus"),
        ("plumbing: master (floor step - raw)", "master"),
        ("no-physics floor, whole step", "step_floor"),
    ):
        print(f"  {label:34s} {c[key] * 1e6:9.1f} {n[key] * 1e6:9.1f} {cp[key] * 1e6:13.1f}")
    print(
        f"  {'whole step':34s} {c['step'] * 1e6:9.1f} {n['step'] * 1e6:9.1f} {cp['step'] * 1e6:13.1f}"
        f"   (numpy {n['step'] / c['step']:.2f}x, via pythonfmu {cp['step'] / c['step']:.2f}x the compiled step)"
    )
    if "engines" in c:
        print(
            "\nthird-party engines, 8.3.2 SSP at 10 ms (compiled kernels; Jacobi with one step of delay; wall time,"
            " libcosim runs in a subprocess):"
        )
        for eng, e in c["engines"].items():
            if "error" in e:
                print(f"  {eng:10s} unavailable: {e['error']}")
            else:
                print(f"  {eng:10s} {e['wall']:7.2f} s  RTF {e['rtf']:6.1f}  attitude error {e['att_err']:.2e} rad")
    print('\nauto step (step="auto" in the master): benchmarks/auto_step.py')
    shutil.rmtree(d, ignore_errors=True)
    if math.isnan(c["step"]):
        sys.exit(1)


if __name__ == "__main__":
    main()
