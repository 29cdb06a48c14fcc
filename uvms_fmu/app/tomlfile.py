"""The one reader of the project's TOML files (scenarios, sweep specs, system files, component
records): the file read and parsed, its sections and keys checked against the known ones, a
close match suggested. Each caller passes its error type (:class:`~uvms_fmu.errors.ScenarioError`,
:class:`~uvms_fmu.errors.SystemFileError`: ``error(path, where, problem)``), so a message names
the file, the section or key, and what is wrong with it, whatever the file."""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path

#: ``error(path, where, problem)`` -> the exception to raise
ErrorType = Callable[[Path, str, str], Exception]


def read(
    path: str | Path, error: ErrorType, *, missing: str = "not found", sections: Iterable[str] | None = None
) -> dict:
    """The parsed tables of the TOML file ``path``; ``missing`` is the problem stated when it does
    not exist (e.g. "system file not found"); with ``sections``, a top-level table not among them
    is refused (:func:`check_sections`)."""
    path = Path(path)
    if not path.is_file():
        raise error(path, "<file>", missing if not path.exists() else "not a file")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise error(path, "<file>", f"not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise error(path, "<file>", "not a text file") from None
    if sections is not None:
        check_sections(raw, sections, error, path)
    return raw


def did_you_mean(key: str, known: Iterable[str], what: str = "key") -> str:
    """``"unknown key; did you mean 'x'?"``, or the known ones listed when none is close."""
    known = list(known)
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    return f"unknown {what}; did you mean {close[0]!r}?" if close else f"unknown {what} (known: {', '.join(known)})"


def check_sections(raw: dict, known: Iterable[str], error: ErrorType, path: Path) -> None:
    """Every top-level table of ``raw`` is one of ``known``."""
    known = list(known)
    for sec in raw:
        if sec not in known:
            raise error(path, f"[{sec}]", _section_problem(sec, known))


def _section_problem(sec: str, known: list[str]) -> str:
    close = difflib.get_close_matches(sec, known, n=1, cutoff=0.6)
    listed = ", ".join(f"[{k}]" for k in known)
    return (
        f"unknown section; did you mean [{close[0]}]? (known: {listed})"
        if close
        else f"unknown section (known: {listed})"
    )


def check_keys(table: dict, known: Iterable[str], error: ErrorType, path: Path, section: str) -> None:
    """Every key of the table ``[section]`` is one of ``known``."""
    known = list(known)
    for key in table:
        if key not in known:
            raise error(path, f"[{section}] {key}", did_you_mean(key, known))
