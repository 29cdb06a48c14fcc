"""Generated documentation is up to date with the variable tables and the parameter files."""

from uvms_fmu.app.docgen import stale


def test_generated_docs_are_current():
    assert stale() == [], "run `uvms docs` and commit the result"


def test_the_readme_command_table_lists_exactly_the_cli_commands():
    """The README's table of commands (its rows ``| `uvms NAME ...` | ...``) names every
    subcommand the parser of ``uvms`` has (uvms_fmu.app.cli.COMMANDS), once, and nothing else:
    a command added without its row, or a row left after a command went, fails here."""
    import argparse
    import re
    from pathlib import Path

    from uvms_fmu.app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `uvms ([a-z][a-z-]*)[^`]*` \|", readme, flags=re.M)
    assert sorted(rows) == sorted(set(rows)), f"a command has two rows: {rows}"
    assert set(rows) == set(sub.choices), (
        f"README table vs `uvms --help`: missing rows {sorted(set(sub.choices) - set(rows))}, "
        f"rows without a command {sorted(set(rows) - set(sub.choices))}"
    )
