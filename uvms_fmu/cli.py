"""Command line: ``uvms <command>``; ``uvms --help`` and ``uvms <command> --help`` explain each.

A user's mistake (missing or malformed scenario or system file, bad parameter, failing run) is
reported as one line on stderr with exit code 2, never a traceback; results computed before a
failure are kept on disk.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from .errors import UvmsFmuError

DEFAULT_OUT = Path("results")


def _cmd_build(args) -> int:
    from .system import FMU_DIR, build_all

    build_all(Path(args.out) if args.out else FMU_DIR, verbose=True)
    return 0


def _run_one(path, args) -> dict:
    from . import plots, scenario
    from .master import to_csv

    scn = scenario.load_scenario(path)
    out = Path(args.out) / scn.slug
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    print(f"{scn.name}: {scn.stop_time:g} s at a {args.step or scn.step:g} s macro step ({args.ordering or scn.ordering}, {args.coupling or scn.coupling} coupling)")
    res = scenario.run(scn, step=args.step, ordering=args.ordering, coupling=args.coupling, progress=None if not args.quiet else False, output_csv=csv_path)
    to_csv(res, csv_path)
    ref = None
    if args.reference:
        ref = scenario.reference(scn, t_eval=res["time"])
    if not args.no_plot:
        png = plots.response_figure(res, f"{scn.name} (thesis {scn.thesis_section})", out / "response.png", ref)
        print(f"  wrote {csv_path} and {png}")
    else:
        print(f"  wrote {csv_path}")
    return scenario.summary_row(scn.slug, res)


def _print_summary(rows, path: Path | None):
    cols = ["scenario", "final_depth_m", "min_roll_rad", "max_roll_rad", "min_pitch_rad", "max_pitch_rad", "min_yaw_rad", "max_yaw_rad"]
    print("  ".join(f"{c:>14s}" if i else f"{c:24s}" for i, c in enumerate(cols)))
    for r in rows:
        print("  ".join(f"{r[c]:14.4f}" if i else f"{r[c]:24s}" for i, c in enumerate(cols)))
    if path:
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
        print(f"wrote {path}")


def _cmd_run(args) -> int:
    rows = [_run_one(args.scenario, args)]
    _print_summary(rows, None)
    return 0


def _cmd_run_all(args) -> int:
    from .scenario import list_scenarios

    rows = [_run_one(p, args) for p in list_scenarios(Path(args.scenarios))]
    _print_summary(rows, Path(args.out) / "summary.csv")
    return 0


def _cmd_summary(args) -> int:
    import numpy as np

    rows = []
    for p in sorted(Path(args.out).glob("*/results.csv")):
        data = np.genfromtxt(p, delimiter=",", names=True, deletechars="")
        from .scenario import summary_row

        rows.append(summary_row(p.parent.name, data))
    if not rows:
        raise UvmsFmuError(f"{args.out}: no */results.csv found; run `uvms run-all` first")
    _print_summary(rows, Path(args.out) / "summary.csv")
    return 0


def _cmd_params(args) -> int:
    from .paramdoc import markdown, update_file

    if args.update:
        changed = update_file(args.update)
        print(f"{args.update}: {'updated' if changed else 'up to date'}")
    else:
        print(markdown(args.set))
    return 0


def _cmd_calibrate(args) -> int:
    from . import calibration

    r = calibration.calibrate_thesis() if args.set == "thesis" else calibration.calibrate_default()
    print(f"r_b z = {r.r_b_z:.4f} m, mount x = {r.mount_x:.4f} m: steady pitch stowed {r.pitch_stowed:.4f} rad, extended {r.pitch_extended:.4f} rad")
    print("record these values in uvms_fmu/data (minerva2.toml r_b; thesis_calibrated.toml) with the date")
    return 0


def _cmd_docs(args) -> int:
    from .docgen import update_all

    changed = update_all()
    print("updated: " + ", ".join(changed) if changed else "generated docs are up to date")
    return 0


def _cmd_env(args) -> int:
    import shlex

    from .engines import python_host_env

    env = python_host_env()
    print("# environment for a non-Python FMI host (ecos CLI, C/C++ masters) to load the uvms FMUs")
    print(f"# with this Python ({sys.executable}); use in a subshell: ( eval \"$(uvms env)\"; ecos simulate ... )")
    for key, value in env.items():
        print(f"export {key}={shlex.quote(value)}")
    return 0


def _cmd_engines(args) -> int:
    from . import scenario
    from .engines import run_scenario, write_csv, write_scenario_ssp

    scn = scenario.load_scenario(args.scenario)
    out = Path(args.out) / scn.slug
    archive, folder = write_scenario_ssp(scn, out)
    ssp = folder if args.folder else archive
    csv_path = out / f"{args.engine}.csv"
    print(f"{scn.name}: {args.stop_time or scn.stop_time:g} s at {scn.step:g} s in {args.engine} from {ssp}")
    res = run_scenario(scn, args.engine, ssp, stop_time=args.stop_time, out_csv=csv_path if args.engine == "ecos-cli" else None)
    if args.engine != "ecos-cli":
        write_csv(res, csv_path)
    print(f"  wrote {csv_path}")
    return 0


def _cmd_study(args) -> int:
    from . import study

    steps = tuple(args.steps) if args.steps else study.STEPS
    variants = study.VARIANTS if not args.coupling else tuple(v for v in study.VARIANTS if v[0] in args.coupling)
    study.run_study(Path(args.out), steps=steps, case_names=args.cases, workers=args.workers, variants=variants, merge=bool(args.coupling or args.cases))
    print(f"wrote {Path(args.out) / 'study.csv'}, study_table.md, convergence.png")
    return 0


def _cmd_report(args) -> int:
    from .report import generate

    print(f"wrote {generate(Path(args.docs))}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uvms", description="Co-simulation of the Minerva 2 ROV with a Schilling Orion 7R arm (Groenstad 2019) as FMI 2.0 FMUs.")
    sub = p.add_subparsers(dest="command", required=True, metavar="command")

    b = sub.add_parser("build", help="build the three FMUs and the SSP system (fmus/*.fmu, SystemStructure.ssd, uvms.ssp, ssp/)")
    b.add_argument("--out", help="output folder (default: the repository's fmus/)")
    b.set_defaults(fn=_cmd_build)

    def run_opts(sp):
        sp.add_argument("--out", default=str(DEFAULT_OUT), help="results folder (default: results/); one sub-folder per scenario")
        sp.add_argument("--step", type=float, help="macro step in s (default: the scenario's)")
        sp.add_argument("--ordering", choices=("gauss-seidel", "jacobi", "jacobi-delayed"), help="master ordering (default: the scenario's)")
        sp.add_argument("--coupling", choices=("delayed", "delayed+extrapolation", "interface-inertia", "interface-inertia+extrapolation", "iterated"), help="vehicle-arm coupling variant (default: the scenario's; docs/coupling.md)")
        sp.add_argument("--reference", action="store_true", help="also compute the monolithic reference and draw it dashed")
        sp.add_argument("--no-plot", action="store_true", help="write the CSV only")
        sp.add_argument("--quiet", action="store_true", help="no progress bar")

    r = sub.add_parser("run", help="run one scenario: CSV and plots (displacement, orientation, joint angles) in results/<scenario>/")
    r.add_argument("scenario", help="scenario file, e.g. scenarios/8.3.2_downwards_moving.toml (or its file name)")
    run_opts(r)
    r.set_defaults(fn=_cmd_run)

    ra = sub.add_parser("run-all", help="run every scenario of a folder and print the summary table")
    ra.add_argument("--scenarios", default=str(Path(__file__).resolve().parents[1] / "scenarios"), help="scenario folder (default: scenarios/)")
    run_opts(ra)
    ra.set_defaults(fn=_cmd_run_all)

    s = sub.add_parser("summary", help="summary table (final depth, min/max roll, pitch, yaw) of the results in a folder")
    s.add_argument("--out", default=str(DEFAULT_OUT), help="results folder (default: results/)")
    s.set_defaults(fn=_cmd_summary)

    pa = sub.add_parser("params", help="print the parameter tables (value, unit, source) as Markdown")
    pa.add_argument("--set", default="default", choices=("default", "thesis"), help="parameter set")
    pa.add_argument("--update", metavar="FILE", help="rewrite the generated section of FILE (docs/parameters.md)")
    pa.set_defaults(fn=_cmd_params)

    c = sub.add_parser("calibrate", help="re-run the calibration of the centre of buoyancy (and mount, --set thesis) against the thesis's pitches")
    c.add_argument("--set", default="default", choices=("default", "thesis"), help="which parameter set to calibrate")
    c.set_defaults(fn=_cmd_calibrate)

    st = sub.add_parser("study", help="coupling convergence/stability study: every scenario and stress case, coupling variant, ordering and macro step 1-100 ms (takes about 20 min)")
    st.add_argument("--out", default="docs/study", help="output folder (default: docs/study)")
    st.add_argument("--steps", type=float, nargs="+", help="macro steps in s (default: 0.001 0.002 0.005 0.01 0.02 0.05 0.1)")
    st.add_argument("--cases", nargs="+", help="case names (default: all; see uvms_fmu/study.py)")
    st.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    st.add_argument("--coupling", nargs="+", help="redo only these coupling variants and merge them into the existing study.csv")
    st.set_defaults(fn=_cmd_study)

    rp = sub.add_parser("report", help="regenerate the validation report against the thesis (docs/validation.md and docs/figures/)")
    rp.add_argument("--docs", default=str(Path(__file__).resolve().parents[1] / "docs"), help="docs folder (default: the repository's docs/)")
    rp.set_defaults(fn=_cmd_report)

    d = sub.add_parser("docs", help="regenerate the FMU and parameter tables in README.md and docs/")
    d.set_defaults(fn=_cmd_docs)

    e = sub.add_parser("env", help="print the shell `export` lines a non-Python FMI host (ecos CLI, a C/C++ master) needs to load these pythonfmu FMUs with this Python",
                       description="Print LD_PRELOAD (shared libpython), PYTHONPATH (site-packages with numpy), PYTHONHOME (with this interpreter's own libpython) and LD_LIBRARY_PATH (libtbb for ecos) as `export` lines; use them in a subshell: ( eval \"$(uvms env)\"; ecos simulate --path fmus/uvms.ssp --stepSize 0.01 --stopTime 10.005 --parameterSet default ). Fails with a message if this Python has no shared libpython.")
    e.set_defaults(fn=_cmd_env)

    en = sub.add_parser("engines", help="run a scenario in a third-party engine (libcosim, ecos, ecos-cli) from its SSP and write results/<scenario>/<engine>.csv")
    en.add_argument("scenario", help="scenario file, e.g. scenarios/8.3.2_downwards_moving.toml (or its file name)")
    en.add_argument("--engine", choices=("libcosim", "ecos", "ecos-cli"), default="libcosim", help="engine (default: libcosim)")
    en.add_argument("--out", default=str(DEFAULT_OUT), help="results folder (default: results/); the scenario SSP is written there too")
    en.add_argument("--stop-time", type=float, help="stop time in s (default: the scenario's)")
    en.add_argument("--folder", action="store_true", help="run the folder form of the SSP instead of the .ssp archive")
    en.set_defaults(fn=_cmd_engines)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.fn(args)
    except UvmsFmuError as exc:
        print(f"uvms {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"uvms {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
