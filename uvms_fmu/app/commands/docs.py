"""`uvms study`, `uvms report`, `uvms docs`: the studies and generated documentation. Handlers and options (uvms_fmu.app.cli.COMMANDS)."""

from __future__ import annotations

from pathlib import Path

from uvms_fmu.app import paths


from uvms_fmu.app.commands.common import (
    positive_float,
    positive_int,
)


def _cmd_study(args) -> int:
    from uvms_fmu.app import study

    steps = tuple(args.steps) if args.steps else study.STEPS
    variants = study.VARIANTS if not args.coupling else tuple(v for v in study.VARIANTS if v[0] in args.coupling)
    study.run_study(
        Path(args.out),
        steps=steps,
        case_names=args.cases,
        workers=args.workers,
        variants=variants,
        merge=bool(args.coupling or args.cases),
    )
    print(f"wrote {Path(args.out) / 'study.csv'}, study_table.md, convergence.png")
    return 0


def _cmd_report(args) -> int:
    from uvms_fmu.app.report import generate

    print(f"wrote {generate(Path(args.docs))}")
    return 0


def _cmd_docs(args) -> int:
    from uvms_fmu.app.docgen import docs_command

    return docs_command(check=args.check, figures=args.figures, quiet=args.quiet)


def add_parser(sub) -> None:
    """Add this module's subcommands to ``sub`` (the choices from the registries)."""

    st = sub.add_parser(
        "study",
        help="coupling convergence/stability study: every scenario and stress case, coupling variant, ordering and macro step 1-100 ms (takes about 20 min)",
    )
    st.add_argument("--out", default="docs/study", help="output folder (default: docs/study)")
    st.add_argument(
        "--steps",
        type=positive_float("--steps"),
        nargs="+",
        help="macro steps in s (default: 0.001 0.002 0.005 0.01 0.02 0.05 0.1)",
    )
    st.add_argument("--cases", nargs="+", help="case names (default: all; see uvms_fmu/app/study.py)")
    st.add_argument("--workers", type=positive_int, default=2, help="parallel processes (default 2)")
    st.add_argument(
        "--coupling", nargs="+", help="redo only these coupling variants and merge them into the existing study.csv"
    )
    st.set_defaults(fn=_cmd_study)

    rp = sub.add_parser(
        "report", help="regenerate the validation report against the thesis (docs/validation.md and docs/figures/)"
    )
    rp.add_argument(
        "--docs",
        default=str((paths.REPO or Path.cwd()) / "docs"),
        help="docs folder (default: the repository's docs/)",
    )
    rp.set_defaults(fn=_cmd_report)

    d = sub.add_parser("docs", help="regenerate the FMU and parameter tables in README.md and docs/")
    d.add_argument(
        "--figures",
        action="store_true",
        help="also the figures stated about results, from fresh runs (docs/figures.md; about 70 s of CPU)",
    )
    d.add_argument(
        "--check", action="store_true", help="write nothing; list what is stale or drifted, exit 1 if anything is"
    )
    d.add_argument("--quiet", action="store_true", help="no progress lines")
    d.set_defaults(fn=_cmd_docs)
