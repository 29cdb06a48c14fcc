"""`uvms build`: the FMUs and the system files. Handlers and options (uvms_fmu.app.cli.COMMANDS)."""

from __future__ import annotations

from pathlib import Path


def _cmd_build(args) -> int:
    from uvms_fmu.app.system import FMU_DIR, build_all

    build_all(Path(args.out) if args.out else FMU_DIR, verbose=True, fmi3=args.fmi == "3")
    return 0


def add_parser(sub) -> None:
    """Add this module's subcommands to ``sub`` (the choices from the registries)."""

    b = sub.add_parser(
        "build",
        help="build the six FMUs and the SSP and OSP files of every system (fmus/*.fmu, fmus/*.ssd, fmus/*.ssp, fmus/ssp*/)",
    )
    b.add_argument(
        "--out",
        help="output folder (default: the repository's fmus/; installed: the user cache, uvms_fmu/app/paths.py)",
    )
    b.add_argument(
        "--fmi",
        choices=("2", "3"),
        default="2",
        help="3: also the FMI 3.0 variant of each FMU into <out>/fmi3/ (docs/other_tools.md)",
    )
    b.set_defaults(fn=_cmd_build)
