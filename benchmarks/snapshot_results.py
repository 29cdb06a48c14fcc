"""Snapshot of the five thesis scenarios' co-simulation results, to measure what a change of the
FMUs' arithmetic does to them (the kernels and trims of the "performance" issue reorder
floating-point operations).

    python benchmarks/snapshot_results.py save before.npz      # on the old code
    python benchmarks/snapshot_results.py save after.npz       # on the new code
    python benchmarks/snapshot_results.py compare before.npz after.npz

Each scenario runs at its file's step (10 ms) with its default coupling through the project's
master (real FMUs, FMPy). Recorded: vehicle position (m), Euler angles and quaternion, arm joint
torques (N.m), the arm's base wrench (N, N.m, frame 0) and its wrench at CO (body frame b).
``compare`` prints, per scenario and group, the largest absolute difference over the run.
``save --quick``: 1 s of each scenario, a smoke run (tests/test_benchmarks_smoke.py); compare
snapshots of the same length.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from uvms_fmu.app import scenario as sc
from uvms_fmu.app.system import SSD_NAME

THESIS = sc.THESIS  # the five thesis scenarios of ch. 8
GROUPS = {
    "position m": ["vehicle.position_ned.*"],
    "euler rad": ["vehicle.euler.*"],
    "quaternion": ["vehicle.quaternion.*"],
    "arm tau N.m": ["arm.tau.*"],
    "wrench_base": ["arm.wrench_base.*"],
    "tau_manipulator(_free)": ["coupling.tau_manipulator.*", "coupling.tau_manipulator_free.*"],
}


def save(path: str, quick: bool = False, fmus=None) -> None:
    out = {}
    rec = [p for pats in GROUPS.values() for p in pats]
    kw = {"system": Path(fmus) / SSD_NAME} if fmus else {}
    for name in THESIS:
        scn = sc.load_scenario(sc.SCENARIO_DIR / f"{name}.toml")
        res = sc.run(scn, progress=False, record=rec, record_connections=False, stop_time=1.0 if quick else None, **kw)
        for col in res.dtype.names:
            out[f"{name}|{col}"] = np.asarray(res[col], float)
        print(f"{name}: {len(res)} rows", file=sys.stderr)
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


def compare(a_path: str, b_path: str) -> None:
    import fnmatch

    a, b = np.load(a_path), np.load(b_path)
    print(f"max |{b_path} - {a_path}| over each run")
    print(f"{'scenario':26s} " + " ".join(f"{g:>22s}" for g in GROUPS))
    for name in THESIS:
        row = []
        for pats in GROUPS.values():
            keys = [
                k
                for k in a.files
                if k.startswith(name + "|") and any(fnmatch.fnmatchcase(k.split("|", 1)[1], p) for p in pats)
            ]
            row.append(max(float(np.max(np.abs(a[k] - b[k]))) for k in keys))
        print(f"{name:26s} " + " ".join(f"{x:22.3e}" for x in row))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("save", help="run the five thesis scenarios and save their results")
    s.add_argument("path")
    s.add_argument("--quick", action="store_true", help="1 s of each scenario (a smoke run)")
    s.add_argument("--fmus", help="the system's FMUs built in DIR (default: the repository's fmus/)")
    c = sub.add_parser("compare", help="largest differences between two snapshots")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args()
    if args.cmd == "save":
        save(args.path, args.quick, args.fmus)
    else:
        compare(args.before, args.after)


if __name__ == "__main__":
    main()
