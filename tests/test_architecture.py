"""The package's layers (docs/architecture.md): imports run one way only, and the FMU bundle is
exactly the FMU-side layers.

Layers, from the bottom: ``errors`` (shared exception classes); ``physics`` (numpy only, runs
inside the FMUs, with its data files); ``fmi`` (the FMU side of FMI: variable tables, the
pythonfmu base slave, the guard; and the builder); ``boundary`` (the UVMS vocabulary at the FMU
boundary: component names, units, bounds, FMU parameter -> physics key); ``cosim`` (a generic
co-simulation host: master, SSP, results, third-party engines; it knows FMI and SSP, nothing of
vehicles or arms); ``app`` (the UVMS application). Checked by parsing every module's imports
(no import-linter dependency needed for six layers).
"""

from __future__ import annotations

import ast
import fnmatch
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "uvms_fmu"

#: layer -> the layers it may import (besides itself and the standard library / third party)
ALLOWED = {
    "errors": set(),
    "physics": {"errors"},
    "fmi": {"errors"},
    "boundary": {"errors", "physics"},
    "cosim": {"errors", "fmi"},
    "app": {"errors", "physics", "fmi", "boundary", "cosim"},
    "": {"errors", "physics", "fmi", "boundary", "cosim", "app"},  # uvms_fmu/__init__, __main__
}
#: modules of a layer that may use more than numpy and the standard library
NOT_NUMPY_ONLY_OK = {"fmi": {"build"}}
#: third-party packages the FMU-side layers may import (the FMU host has only these)
FMU_SIDE_THIRD_PARTY = {"numpy", "pythonfmu"}


def layer_of(path: Path) -> str:
    rel = path.relative_to(PKG)
    if len(rel.parts) == 1:
        return rel.stem if rel.stem in ALLOWED else ""
    return rel.parts[0]


def imports_of(path: Path) -> list[tuple[str, int]]:
    """Absolute names of the modules a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    rel = path.relative_to(PKG.parent).with_suffix("")
    pkg = list(rel.parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod == "uvms_fmu":
                out += [(f"uvms_fmu.{a.name}", node.lineno) for a in node.names]
            else:
                out.append((mod, node.lineno))
    return out


MODULES = sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_run_one_way(path):
    me = layer_of(path)
    bad = []
    for mod, line in imports_of(path):
        parts = mod.split(".")
        if parts[0] != "uvms_fmu":
            if me in ("physics", "boundary") or (me == "fmi" and path.stem not in NOT_NUMPY_ONLY_OK["fmi"]):
                if parts[0] not in FMU_SIDE_THIRD_PARTY and not _stdlib(parts[0]):
                    bad.append(f"line {line}: {mod} (the FMU host has only numpy)")
            continue
        target = parts[1] if len(parts) > 1 else ""
        target = target if target in ALLOWED else ""
        if target and target != me and target not in ALLOWED[me]:
            bad.append(f"line {line}: {mod} ({me or 'package root'} may not import {target})")
    assert not bad, f"{path.relative_to(PKG)}: " + "; ".join(bad)


def _stdlib(name: str) -> bool:
    import sys

    return name in sys.stdlib_module_names or name == "__future__"


def test_every_module_is_in_a_layer():
    """No module lies beside the layers (the folder listing is the architecture)."""
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert top == ["__init__.py", "__main__.py", "boundary.py", "errors.py"], top
    folders = sorted(p.name for p in PKG.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert folders == ["app", "cosim", "fmi", "physics"], folders


def test_bundle_allow_list_is_the_fmu_side_layers():
    """The FMU bundle (uvms_fmu.app.system.FMU_BUNDLE) covers exactly errors, boundary, the
    FMU side of fmi and all of physics (code and data); the built FMUs are checked against
    it in tests/test_robustness.py::TestIsolation::test_bundle_is_the_allow_list."""
    from uvms_fmu.app.system import FMU_BUNDLE

    files = [p.relative_to(PKG).as_posix() for p in PKG.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    bundled = {f for f in files if any(fnmatch.fnmatch(f, pat) for pat in FMU_BUNDLE)}
    expected = {
        f
        for f in files
        if f.startswith("physics/")
        or f in ("__init__.py", "errors.py", "boundary.py", "fmi/__init__.py", "fmi/interface.py", "fmi/slave.py")
    }
    assert bundled == expected, (sorted(bundled - expected), sorted(expected - bundled))
