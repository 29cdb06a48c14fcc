"""Render the parameter files as Markdown tables (docs/parameters.md is generated from this)."""
from __future__ import annotations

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
