"""Bit-identity check of the master across a refactoring: save results, change code, compare.

Runs, through ``uvms_fmu.cosim.master``, the five thesis scenarios (ch. 8) at their default
settings (60 s, 10 ms, interface inertia + extrapolation, Gauss-Seidel) and the toy two-mass
system (tests/toy_fmus) under every ordering, both initialisations, the iterated step (both
holds) and ``record_every``; saves every result column to an ``.npz`` file, or compares a new
run with a saved file column by column with ``np.array_equal`` (bit-identical, NaN-free).

    python benchmarks/master_regression.py save    /tmp/master_before.npz [--fmus DIR]
    python benchmarks/master_regression.py compare /tmp/master_before.npz [--fmus DIR]

``--fmus`` is a folder the FMUs are built into once and reused (so both runs use the same FMU
files); default a folder under the system's temporary directory. ``--quick`` (both runs): the toy
cases over 0.2 s and the scenarios over 1 s, a smoke run (tests/test_benchmarks_smoke.py).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from toy_fmus.build_toys import build_toys, two_mass_system  # noqa: E402
from uvms_fmu.app import scenario  # noqa: E402
from uvms_fmu.app.system import SSD_NAME, build_all  # noqa: E402
from uvms_fmu.cosim.master import IterationOptions, simulate  # noqa: E402

THESIS = tuple(f"{name}.toml" for name in scenario.THESIS)  # the five thesis scenarios of ch. 8


def runs(fmus: Path, quick: bool = False):
    """Yield (case name, structured result array); ``quick``: toy 0.2 s, scenarios 1 s."""
    t_toy = 0.2 if quick else 2.0
    toys = fmus / "toys"
    paths = {"mass": toys / "ToyMass.fmu", "spring": toys / "ToySpring.fmu"}
    if not all(p.is_file() for p in paths.values()):
        paths = build_toys(toys)
    spec = two_mass_system(paths)
    for ordering in ("gauss-seidel", "jacobi", "jacobi-delayed"):
        for init in ("resolved", "as-read"):
            yield (
                f"toy/{ordering}/{init}",
                simulate(spec, t_toy, 1e-3, ordering=ordering, initialization=init, record=["mass1.F"], progress=False),
            )
    for hold in ("mean", "end"):
        yield (
            f"toy/iterated/{hold}",
            simulate(spec, t_toy, 1e-3, ordering="jacobi", progress=False, iterate=IterationOptions(hold=hold)),
        )
    yield (
        "toy/gs/record_every",
        simulate(
            spec, t_toy, 1e-3, record_every=7, progress=False, record_connections=False, record=["mass2.x", "spring.F"]
        ),
    )
    if not (fmus / SSD_NAME).is_file():
        build_all(fmus)
    for name in THESIS:
        scn = scenario.load_scenario(name)
        stop = 1.0 if quick else None
        yield f"scenario/{name}", scenario.run(scn, system=fmus / SSD_NAME, progress=False, stop_time=stop)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("save", "compare"))
    ap.add_argument("file", type=Path)
    ap.add_argument("--fmus", type=Path, default=Path(tempfile.gettempdir()) / "uvms_master_regression_fmus")
    ap.add_argument("--quick", action="store_true", help="a smoke run: toy 0.2 s, scenarios 1 s")
    a = ap.parse_args(argv)
    a.fmus.mkdir(parents=True, exist_ok=True)
    saved = dict(np.load(a.file)) if a.mode == "compare" else {}
    out, bad = {}, 0
    t0 = time.perf_counter()
    for case, res in runs(a.fmus, a.quick):
        wall, t0 = time.perf_counter() - t0, time.perf_counter()
        cols = {f"{case}|{n}": np.asarray(res[n]) for n in res.dtype.names}
        out.update(cols)
        if a.mode == "compare":
            diff = [k for k, v in cols.items() if k not in saved or not np.array_equal(saved[k], v)]
            missing = [k for k in saved if k.startswith(case + "|") and k not in cols]
            ok = not diff and not missing
            bad += not ok
            print(
                f"{case:45s} {len(res):6d} rows {len(cols):3d} columns: "
                f"{'bit-identical' if ok else f'DIFFERS in {len(diff) + len(missing)} columns, e.g. {(diff + missing)[:3]}'}"
                f" ({wall:.1f} s)"
            )
        else:
            print(f"{case:45s} {len(res):6d} rows {len(cols):3d} columns ({wall:.1f} s)")
    if a.mode == "save":
        np.savez(a.file, **out)
        print(f"saved {len(out)} columns to {a.file}")
        return 0
    extra = sorted({k.split("|")[0] for k in saved} - {k.split("|")[0] for k in out})
    if extra:
        print(f"cases in {a.file} not run: {extra}")
        bad += len(extra)
    print("ALL BIT-IDENTICAL" if not bad else f"{bad} cases differ")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
