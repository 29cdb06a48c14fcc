"""A system's FMUs against what a scenario asks of them: model descriptions (cached), the
connectors an SSD declares, the ``--record`` patterns."""

from __future__ import annotations

import difflib
import fnmatch
import functools
import zipfile
from pathlib import Path


from uvms_fmu.errors import ScenarioError, SystemFileError


def model_description(fmu: Path, component: str, system_file):
    """FMPy model description of a component's FMU; :class:`SystemFileError` naming the
    system file, the component and the FMU when it is missing or not a valid FMU. Read once per
    file version (cached on path, size and modification time: ``check_connectors`` asks for
    each connector, ~290 reads of ~28 ms each per run before the cache)."""
    fmu = Path(fmu)
    where = f"component {component!r} (FMU {fmu})"
    if not fmu.is_file():
        raise SystemFileError(system_file, where, "FMU file not found" if not fmu.exists() else "not a file")
    st = fmu.stat()
    try:
        return _read_model_description(str(fmu), st.st_mtime_ns, st.st_size)
    except _FmuProblem as p:
        raise SystemFileError(system_file, where, str(p)) from None


class _FmuProblem(Exception):
    pass


@functools.lru_cache(maxsize=64)
def _read_model_description(fmu: str, mtime_ns: int, size: int):
    if not zipfile.is_zipfile(fmu):
        raise _FmuProblem("not an FMU (not a zip archive: corrupt or truncated)")
    from uvms_fmu.cosim.fmi3view import binary_platform, read_scalar_model_description

    try:
        md = read_scalar_model_description(fmu)  # an FMI 3.0 FMU: its variables as scalars
    except Exception as e:
        text = " ".join(str(e).split()) or type(e).__name__
        raise _FmuProblem(f"unreadable modelDescription.xml: {text[:300]}") from None
    if md.coSimulation is None:
        raise _FmuProblem("not a Co-Simulation FMU")
    platform = binary_platform(md)
    with zipfile.ZipFile(fmu) as z:
        ident = md.coSimulation.modelIdentifier
        if not any(n.startswith(f"binaries/{platform}/{ident}.") for n in z.namelist()):
            raise _FmuProblem(f"has no binary for this platform (binaries/{platform}/{ident}.so missing)")
    return md


def _scalar_names(md_cache: dict, fmu: Path, var: str, component: str = "?", system_file="?") -> list[str]:
    if fmu not in md_cache:
        md_cache[fmu] = [v.name for v in model_description(fmu, component, system_file).modelVariables]
    names = [n for n in md_cache[fmu] if n == var or n.startswith(var + ".") or n.startswith(var + "[")]
    return names


def check_connectors(spec, system_file) -> None:
    """Each declared connector of the system file against its FMU: the variable exists, its
    kind matches the FMU's causality and its unit the FMU's unit (SSP 1.0 section 5.3.5)."""
    kinds = {
        "input": ("input", "inout"),
        "output": ("output", "inout"),
        "parameter": ("parameter", "calculatedParameter", "input"),
        "calculatedParameter": ("calculatedParameter", "output"),
    }
    for (comp, name), (kind, typ, unit, where) in getattr(spec, "connectors", {}).items():
        if comp not in spec.components:
            continue
        md = model_description(spec.fmu_path(comp), comp, system_file)
        v = next((x for x in md.modelVariables if x.name == name), None)
        if v is None:
            close = difflib.get_close_matches(name, [x.name for x in md.modelVariables], n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SystemFileError(
                system_file, where, f"the FMU {spec.fmu_path(comp).name} has no variable {name!r}{hint}"
            )
        if v.causality in kinds and kind not in kinds[v.causality]:
            raise SystemFileError(
                system_file, where, f"kind {kind!r} but {comp}.{name} has causality {v.causality!r} in its FMU"
            )
        if typ is not None and typ != v.type and not (typ == "Integer" and v.type == "Enumeration"):
            raise SystemFileError(system_file, where, f"type {typ} but {comp}.{name} is {v.type} in its FMU")
        if typ == "Real" and (unit or None) != (v.unit or None):
            raise SystemFileError(system_file, where, f"unit {unit!r} but {comp}.{name} has unit {v.unit!r} in its FMU")


def expand_record(spec, patterns, system_file, option: str = "--record") -> list[str]:
    """Glob patterns over ``'instance.variable'`` names of the FMUs' Real variables (e.g.
    ``'vehicle.nu.*'``, ``'arm.q.*'``), in FMU variable order; a pattern matching nothing is
    a :class:`ScenarioError` with the closest names."""
    names: list[str] = []
    for comp in spec.components:
        md = model_description(spec.fmu_path(comp), comp, system_file)
        names += [f"{comp}.{v.name}" for v in md.modelVariables if v.type == "Real"]
    out: list[str] = []
    for pat in patterns:
        hit = [pat] if pat in names else [n for n in names if fnmatch.fnmatchcase(n, pat)]
        if not hit:
            close = difflib.get_close_matches(pat, names, n=2)
            hint = (
                f"; did you mean {' or '.join(map(repr, close))}?"
                if close
                else f" (components: {', '.join(spec.components)}; e.g. 'vehicle.nu.*')"
            )
            raise ScenarioError(system_file, option, f"pattern {pat!r} matches no Real variable of the system{hint}")
        out += hit
    return list(dict.fromkeys(out))
