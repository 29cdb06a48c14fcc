"""Render the parameter files as Markdown tables (docs/parameters.md is generated from this) or
as a terminal listing (``uvms params``: matrices one row a line, sources wrapped)."""

from __future__ import annotations

import textwrap

import numpy as np

from uvms_fmu.physics.params import FILES, load_parameters

BEGIN = "<!-- BEGIN GENERATED PARAMETER TABLES (uvms params --markdown) -->"
END = "<!-- END GENERATED PARAMETER TABLES -->"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    a = np.asarray(v)
    if a.ndim == 0:
        return f"{float(a):.6g}"
    return np.array2string(a, precision=6, separator=", ", max_line_width=10_000).replace("\n", " ")


def markdown(parameter_set: str = "default") -> str:
    ps = load_parameters(parameter_set)
    out = []
    for file in FILES:
        out.append(f"\n### `{file}.toml`\n")
        out.append("| key | value | unit | source |")
        out.append("|---|---|---|---|")
        for key, e in ps.entries.items():
            if key.startswith(file + "."):
                out.append(f"| `{key}` | `{_fmt(e.value)}` | {e.unit} | {e.source.replace('|', '/')} |")
    return "\n".join(out) + "\n"


def _value_lines(v) -> list[str]:
    """A value for the terminal: scalars and vectors on one line, a matrix one row a line,
    aligned, without numpy's padding of trailing zeros (``1381.6`` not ``1381.6 ,``)."""
    if isinstance(v, bool):
        return [str(v).lower()]
    a = np.asarray(v)
    if a.ndim == 0:
        return [f"{float(a):.6g}" if a.dtype.kind == "f" else str(a)]
    if a.ndim == 1:
        return ["[" + ", ".join(f"{x:.6g}" for x in a.astype(float)) + "]"]
    cells = [[f"{x:.6g}" for x in row] for row in a.reshape(a.shape[0], -1).astype(float)]
    w = max(len(c) for row in cells for c in row)
    rows = ["[" + ", ".join(c.rjust(w) for c in row) + "]" for row in cells]
    return ["[" + rows[0]] + [" " + r for r in rows[1:-1]] + ([" " + rows[-1] + "]"] if len(rows) > 1 else [])


def text(parameter_set: str = "default", width: int = 100) -> str:
    """Every parameter of ``parameter_set`` for a terminal of ``width`` columns: per data file,
    ``key  value  unit`` (a matrix on as many lines as it has rows), then the source wrapped
    and indented."""
    ps = load_parameters(parameter_set)
    width = max(60, int(width))
    out = [f"parameter set {parameter_set!r} (value, unit, source; `uvms params --markdown` for Markdown)"]
    for file in FILES:
        entries = [(k, e) for k, e in ps.entries.items() if k.startswith(file + ".")]
        if not entries:
            continue
        out += ["", f"{file}.toml"]
        kw = max(len(k) for k, _ in entries)
        for key, e in entries:
            lines = _value_lines(e.value)
            unit = f"  [{e.unit}]" if e.unit else ""
            out.append(f"  {key.ljust(kw)}  {lines[0]}{unit if len(lines) == 1 else ''}")
            out += [f"  {'':{kw}}  {ln}" for ln in lines[1:]]
            if len(lines) > 1 and unit:
                out[-1] += unit
            out += textwrap.wrap(e.source, width=width, initial_indent=" " * 6, subsequent_indent=" " * 6)
    return "\n".join(out)


def update_file(path) -> bool:
    """Rewrite the generated section of ``path``; return True if it changed."""
    from pathlib import Path

    p = Path(path)
    text = p.read_text(encoding="utf-8")
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    new = text[:a] + "\n" + markdown() + text[b:]
    if new != text:
        p.write_text(new, encoding="utf-8")
        return True
    return False
