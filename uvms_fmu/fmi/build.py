"""Build a :class:`~uvms_fmu.fmi.slave.TableSlave` script into an FMI 2.0 CS FMU.

:func:`build_fmu` runs pythonfmu's builder (``FmuBuilder.build_FMU``) with project files and
package folders bundled into ``resources/`` (so ``import uvms_fmu.<module>`` works inside the
FMU with a host Python that has only numpy and scipy), then post-processes
``modelDescription.xml`` inside the zip from the class's ``VARIABLES`` table:

* ``<UnitDefinitions>`` with SI ``<BaseUnit>`` exponents, and a ``unit`` (plus ``min``/``max``)
  attribute on every ``<Real>``;
* descriptions, ``<DefaultExperiment>``, ``variableNamingConvention="structured"``;
* ``<ModelStructure>``: ``<Outputs>`` with the declared ``dependencies`` (indices of the input
  scalars of ``depends_on``; empty = no direct feedthrough) and ``<InitialUnknowns>`` for the
  ``calculated`` (feedthrough) outputs.

This module needs pythonfmu's builder and is not bundled into FMUs.
"""
from __future__ import annotations

import fnmatch
import io
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Iterable, Optional, Sequence
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..errors import FmuBuildError
from .interface import BASE_UNITS, ScalarInfo, Var, unit_exponents

__all__ = ["build_fmu", "postprocess_model_description", "DEFAULT_EXCLUDE"]

#: Glob patterns (relative to a bundled package folder, ``/``-separated) left out of FMUs:
#: the co-simulation side of ``uvms_fmu`` (master, SSP, CLI, this builder) is host-only.
DEFAULT_EXCLUDE: tuple[str, ...] = (
    "__pycache__", "*.pyc", "*.pyo", "*.egg-info",
    "master.py", "ssp.py", "cli.py", "fmi/build.py",
)


def _excluded(rel: str, patterns: Sequence[str]) -> bool:
    name = rel.rsplit("/", 1)[-1]
    return any(fnmatch.fnmatch(rel, p) or fnmatch.fnmatch(name, p) for p in patterns)


def _stage(src: Path, dst_root: Path, patterns: Sequence[str]) -> Path:
    """Copy a file or folder into ``dst_root`` leaving out ``patterns``; return the copy."""
    dst = dst_root / src.name
    if src.is_file():
        shutil.copy2(src, dst)
        return dst
    for f in sorted(src.rglob("*")):
        rel = f.relative_to(src).as_posix()
        parts = rel.split("/")
        if any(_excluded("/".join(parts[:i + 1]), patterns) for i in range(len(parts))):
            continue
        if f.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst / rel)
    dst.mkdir(exist_ok=True)
    return dst


def build_fmu(
    slave_script: Path,
    dest_dir: Path,
    project_files: Iterable[Path] = (),
    *,
    exclude: Sequence[str] = DEFAULT_EXCLUDE,
    can_get_and_set_state: bool = True,
) -> Path:
    """Build ``slave_script`` (a module defining one :class:`TableSlave` subclass) into
    ``dest_dir/<ClassName>.fmu`` and return its path.

    Args:
        slave_script: the ``.py`` file with the slave class (its stem becomes the module name
            the FMU imports: keep it unique among the FMUs loaded in one process).
        dest_dir: output folder (created if missing).
        project_files: files and folders bundled under ``resources/``; a package folder
            (e.g. ``uvms_fmu/``) keeps its name so ``import uvms_fmu.x`` works in the FMU.
        exclude: glob patterns left out of bundled folders (see :data:`DEFAULT_EXCLUDE`).
        can_get_and_set_state: declare ``canGetAndSetFMUstate``/``canSerializeFMUstate``.

    Raises:
        FmuBuildError: the script or a project file is missing, or pythonfmu fails.
    """
    from pythonfmu.builder import FmuBuilder, get_model_class

    slave_script = Path(slave_script).resolve()
    if not slave_script.is_file():
        raise FmuBuildError(f"slave script {slave_script} not found")
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="uvms_fmu_stage_") as tmp:
        staged = []
        for p in map(Path, project_files):
            if not p.exists():
                raise FmuBuildError(f"project file {p} (for {slave_script.name}) not found")
            staged.append(_stage(p.resolve(), Path(tmp), exclude))
        try:
            fmu = FmuBuilder.build_FMU(
                slave_script, dest=dest_dir, project_files=staged,
                canGetAndSetFMUstate=can_get_and_set_state,
                canSerializeFMUstate=can_get_and_set_state,
            )
        except Exception as e:
            raise FmuBuildError(f"pythonfmu failed to build {slave_script}: "
                                f"{type(e).__name__}: {e}") from e
    if str(slave_script.parent) not in sys.path:
        sys.path.insert(0, str(slave_script.parent))
    cls = get_model_class(slave_script)
    variables = getattr(cls, "VARIABLES", None)
    if not variables:
        raise FmuBuildError(f"{slave_script}: class {cls.__name__} has no VARIABLES table")
    postprocess_model_description(Path(fmu), variables, cls.DEFAULT_EXPERIMENT)
    return Path(fmu)


def _fmt(x: float) -> str:
    return f"{x:.16g}"


def postprocess_model_description(
    fmu_path: Path,
    variables: Sequence[Var],
    default_experiment: Optional[tuple[float, float, float]] = None,
) -> None:
    """Rewrite ``modelDescription.xml`` inside ``fmu_path`` from the variable table (units,
    bounds, descriptions, DefaultExperiment, ModelStructure). See the module docstring.

    Raises:
        FmuBuildError: a ScalarVariable of the table is missing in the XML (or vice versa).
    """
    from .slave import initial_of

    fmu_path = Path(fmu_path)
    with zipfile.ZipFile(fmu_path) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    try:
        root = ET.fromstring(entries["modelDescription.xml"])
    except (KeyError, ET.ParseError) as e:
        raise FmuBuildError(f"{fmu_path}: modelDescription.xml unreadable: {e}") from None

    info: dict[str, ScalarInfo] = {s.name: s for v in variables for s in v.scalars()}
    root.set("variableNamingConvention", "structured")

    mv = root.find("ModelVariables")
    svs = list(mv.findall("ScalarVariable"))
    index: dict[str, int] = {}
    for i, sv in enumerate(svs, start=1):
        name = sv.get("name")
        if name not in info:
            raise FmuBuildError(f"{fmu_path}: ScalarVariable {name!r} is not in the table")
        index[name] = i
        s = info[name]
        sv.set("description", s.var.description)
        init = initial_of(s.var)
        if init is None:
            sv.attrib.pop("initial", None)
        else:
            sv.set("initial", init)
        typ = sv.find(s.var.type)
        if typ is None:
            raise FmuBuildError(f"{fmu_path}: {name!r} has no <{s.var.type}> element")
        if s.var.type == "Real":
            typ.set("unit", s.unit)
        if s.min is not None:
            typ.set("min", _fmt(s.min) if s.var.type == "Real" else str(int(s.min)))
        if s.max is not None:
            typ.set("max", _fmt(s.max) if s.var.type == "Real" else str(int(s.max)))
        if init == "calculated":
            typ.attrib.pop("start", None)
    missing = set(info) - set(index)
    if missing:
        raise FmuBuildError(f"{fmu_path}: table variables {sorted(missing)} not in the XML")

    # UnitDefinitions: after CoSimulation/ModelExchange, before everything else
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    units = sorted({s.unit for s in info.values() if s.var.type == "Real"})
    ud = ET.Element("UnitDefinitions")
    for u in units:
        ue = ET.SubElement(ud, "Unit", name=u)
        exps = unit_exponents(u)
        ET.SubElement(ue, "BaseUnit", {b: str(exps[b]) for b in BASE_UNITS if b in exps})
    children = list(root)
    pos = max((i + 1 for i, c in enumerate(children)
               if c.tag in ("CoSimulation", "ModelExchange")), default=0)
    if units:
        root.insert(pos, ud)

    if default_experiment is not None:
        for old in root.findall("DefaultExperiment"):
            root.remove(old)
        start, stop, step = default_experiment
        de = ET.Element("DefaultExperiment", startTime=_fmt(start), stopTime=_fmt(stop),
                        stepSize=_fmt(step))
        children = list(root)
        pos = next(i for i, c in enumerate(children) if c.tag == "ModelVariables")
        root.insert(pos, de)

    # ModelStructure
    ms = root.find("ModelStructure")
    for child in list(ms):
        ms.remove(child)
    by_var: dict[str, list[str]] = {v.name: list(v.scalar_names()) for v in variables}
    outputs = [(index[s.name], s) for s in info.values() if s.var.causality == "output"]
    outputs.sort(key=lambda t: t[0])
    if outputs:
        oe = ET.SubElement(ms, "Outputs")
        for i, s in outputs:
            deps = sorted(index[n] for d in s.var.depends_on for n in by_var[d])
            ET.SubElement(oe, "Unknown", index=str(i),
                          dependencies=" ".join(map(str, deps)))
    calculated = [(i, s) for i, s in outputs if initial_of(s.var) == "calculated"]
    if calculated:
        ie = ET.SubElement(ms, "InitialUnknowns")
        for i, s in calculated:
            ET.SubElement(ie, "Unknown", index=str(i))

    xml = minidom.parseString(ET.tostring(root, encoding="utf-8")).toprettyxml(
        indent="  ", encoding="UTF-8")
    xml = b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"
    entries["modelDescription.xml"] = xml
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)
    fmu_path.write_bytes(buf.getvalue())
