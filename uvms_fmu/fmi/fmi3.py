"""The FMI 3.0 co-simulation variant of a built FMI 2.0 FMU (host side, build time; standard
library only).

One declaration, two standards: the FMI 3.0 ``modelDescription.xml`` is written from the same
variable table (:class:`~uvms_fmu.fmi.interface.Var`) as the FMI 2.0 one, and the FMU runs the
same Python slave behind the same guard: ``guard3.c`` is ``guard.c`` plus the FMI 3.0 functions,
each mapped onto the guard's FMI 2.0 call. So an FMI 3.0 variant computes what its FMI 2.0
variant computes, bit for bit.

The variables:

* a vector or matrix whose elements share one unit (``thruster_force``, ``q``, ``position_ned``,
  the quaternion) is one FMI 3.0 array variable named as the table names it, with ``Dimension``
  elements (``shape=(6, 6)``: two, row-major start values); FMI 3.0 gives an array one unit, so a
  vector of several units (a wrench ``[X Y Z K M N]`` in N and N.m, a twist in m/s and rad/s, the
  6x6 inertias in kg, kg.m and kg.m2) stays scalars under the FMI 2.0 structured names
  (``nu.u``, ``interface_inertia[1,1]``), each with its unit; an array's ``min``/``max`` are
  written where every element has the same bound (the guard checks every element's own);
* an Integer with items is an FMI 3.0 ``Enumeration`` (``EnumerationType``, Int64 functions), its
  FMI 2.0 Integer alias ``<name>_code`` an ``Int32`` of its own value reference onto the same value;
* the independent variable ``time`` (value reference 0) reads the guard's clock.

Value references are 0 .. N-1 in this order; ``uvms_fmi3_map.h`` (compiled into the guard) maps
each onto the FMI 2.0 value references of its elements. The FMU is the FMI 2.0 one with this
model description, ``binaries/x86_64-linux/<id>.so`` (the guard with its FMI 3.0 face) and
pythonfmu's wrapper beside it; ``resources/`` unchanged.
"""

from __future__ import annotations

import io
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence
from xml.dom import minidom
from xml.etree import ElementTree as ET

from uvms_fmu.errors import FmuBuildError
from uvms_fmu.fmi.build import compile_guard
from uvms_fmu.fmi.interface import Var

__all__ = [
    "FMI3_PLATFORM",
    "ELEMENT_NAMES_ANNOTATION",
    "Fmi3Var",
    "fmi3_variables",
    "fmi3_model_description",
    "build_fmi3",
    "build_fmi3_from_adapter",
]

FMI3_PLATFORM = "x86_64-linux"
GUARD3_SOURCE = Path(__file__).with_name("guard3.c")
_FMI2_PLATFORM = "linux64"


@dataclass(frozen=True)
class Fmi3Var:
    """One FMI 3.0 variable: its name, value reference, type letter (guard3.c: R Float64, I Int32,
    E Enumeration, B Boolean, S String, T time), the FMI 2.0 scalars it stands for (names, in
    order) and its dimensions (``()`` for a scalar)."""

    name: str
    vr: int
    type: str
    scalars: tuple[str, ...]
    dims: tuple[int, ...] = ()
    var: Optional[Var] = None
    alias_of: Optional[str] = None


def _type_letter(v: Var) -> str:
    if v.enum:
        return "E"
    return {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}[v.type]


def fmi3_variables(variables: Sequence[Var], alias_suffix: str = "_code", arrays: bool = True) -> list[Fmi3Var]:
    """The FMI 3.0 variables of a variable table (module docstring), value references 0 .. N-1;
    ``arrays=False``: every variable as scalars under its FMI 2.0 names (the variant for hosts
    that cannot address array elements, such as ecos 0.7 and SSP 1.0 connectors)."""
    out = [Fmi3Var("time", 0, "T", ())]
    for v in variables:
        sc = list(v.scalars())
        names = tuple(s.name for s in sc)
        units = {s.unit for s in sc}
        array = arrays and (v.shape is not None or len(sc) > 1) and (v.type != "Real" or len(units) == 1)
        if array:
            dims = tuple(v.shape) if v.shape is not None else (len(sc),)
            out.append(Fmi3Var(v.name, len(out), _type_letter(v), names, dims, v))
        else:
            for s in sc:
                out.append(Fmi3Var(s.name, len(out), _type_letter(v), (s.name,), (), v))
    for v in variables:
        if v.enum:
            for s in v.scalars():
                out.append(Fmi3Var(f"{s.name}{alias_suffix}", len(out), "I", (s.name,), (), v, alias_of=s.name))
    return out


#: the Annotation type of an array variable naming its elements (space-separated, row-major)
ELEMENT_NAMES_ANNOTATION = "org.uvms-fmu.element-names"


def _indexed(name: str, dims: Sequence[int]) -> list[str]:
    if len(dims) == 1:
        return [f"{name}[{i}]" for i in range(1, dims[0] + 1)]
    return [f"{name}[{i},{j}]" for i in range(1, dims[0] + 1) for j in range(1, dims[1] + 1)]


def build_fmi3_from_adapter(slave_script: Path, fmi2_fmu: Path, dest_dir: Path, arrays: bool = True) -> Path:
    """:func:`build_fmi3` with the variable table of the adapter ``slave_script``."""
    from uvms_fmu.fmi.build import _adapter_class

    return build_fmi3(fmi2_fmu, _adapter_class(Path(slave_script)).VARIABLES, dest_dir, arrays=arrays)


def _fmt(x) -> str:
    return f"{float(x):.16g}"


def _values(texts: Sequence[str]) -> str:
    return " ".join(texts)


def fmi3_model_description(fmi2_xml: bytes, variables: Sequence[Var], arrays: bool = True) -> tuple[bytes, str]:
    """The FMI 3.0 ``modelDescription.xml`` (bytes) and the guard's ``uvms_fmi3_map.h`` (text)
    for the FMU whose (post-processed) FMI 2.0 model description is ``fmi2_xml``.

    Raises:
        FmuBuildError: a table variable is not in the FMI 2.0 model description.
    """
    r2 = ET.fromstring(fmi2_xml)
    sv2 = {sv.get("name"): sv for sv in r2.find("ModelVariables").findall("ScalarVariable")}
    index2 = {sv.get("name"): i for i, sv in enumerate(r2.find("ModelVariables").findall("ScalarVariable"), 1)}
    by_index2 = {i: n for n, i in index2.items()}
    f3 = fmi3_variables(variables, arrays=arrays)
    for fv in f3:
        for n in fv.scalars:
            if n not in sv2:
                raise FmuBuildError(f"{r2.get('modelName')}: {n!r} is not in the FMI 2.0 model description")
    owner = {n: fv for fv in f3 if fv.alias_of is None for n in fv.scalars}  # FMI 2.0 scalar -> FMI 3.0 variable

    cs2 = r2.find("CoSimulation")
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "3.0",
            "modelName": r2.get("modelName"),
            "instantiationToken": r2.get("guid"),
            "description": r2.get("description", ""),
            "author": r2.get("author", ""),
            "generationTool": f"uvms_fmu (FMI 3.0 face) over {r2.get('generationTool', '')}",
            "generationDateAndTime": r2.get("generationDateAndTime", ""),
            "variableNamingConvention": "structured",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": cs2.get("modelIdentifier"),
            "needsExecutionTool": cs2.get("needsExecutionTool", "true"),
            "canBeInstantiatedOnlyOncePerProcess": cs2.get("canBeInstantiatedOnlyOncePerProcess", "false"),
            "canGetAndSetFMUState": cs2.get("canGetAndSetFMUstate", "false"),
            "canSerializeFMUState": cs2.get("canSerializeFMUstate", "false"),
            "canHandleVariableCommunicationStepSize": cs2.get("canHandleVariableCommunicationStepSize", "true"),
            "hasEventMode": "false",
        },
    )
    ud2 = r2.find("UnitDefinitions")
    units2 = list(ud2.findall("Unit")) if ud2 is not None else []
    if not any(u.get("name") == "s" for u in units2):  # the unit of time
        su = ET.Element("Unit", name="s")
        ET.SubElement(su, "BaseUnit", s="1")
        units2 = sorted([*units2, su], key=lambda u: u.get("name"))
    if units2:
        ud = ET.SubElement(root, "UnitDefinitions")
        for u in units2:
            ue = ET.SubElement(ud, "Unit", name=u.get("name"))
            b = u.find("BaseUnit")
            if b is not None:
                ET.SubElement(ue, "BaseUnit", dict(b.attrib))
            for d in u.findall("DisplayUnit"):
                ET.SubElement(ue, "DisplayUnit", dict(d.attrib))
    td2 = r2.find("TypeDefinitions")
    if td2 is not None:
        td = ET.SubElement(root, "TypeDefinitions")
        for st in td2.findall("SimpleType"):
            en = st.find("Enumeration")
            if en is None:
                continue
            et = ET.SubElement(td, "EnumerationType", name=st.get("name"))
            for it in en.findall("Item"):
                ET.SubElement(et, "Item", dict(it.attrib))
    lc2 = r2.find("LogCategories")
    if lc2 is not None:
        lc = ET.SubElement(root, "LogCategories")
        for c in lc2.findall("Category"):
            ET.SubElement(lc, "Category", dict(c.attrib))
    de2 = r2.find("DefaultExperiment")
    if de2 is not None:
        ET.SubElement(root, "DefaultExperiment", dict(de2.attrib))

    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(
        mv,
        "Float64",
        name="time",
        valueReference="0",
        causality="independent",
        variability="continuous",
        description="simulation time, s",
        unit="s",
    )
    tags = {"R": "Float64", "I": "Int32", "E": "Enumeration", "B": "Boolean", "S": "String"}
    for fv in f3[1:]:
        first = sv2[fv.scalars[0]]
        t2 = next(iter(first))  # <Real>, <Integer>, <Enumeration>, <Boolean>, <String>
        attrs = {"name": fv.name, "valueReference": str(fv.vr)}
        if fv.alias_of is not None:
            attrs["description"] = sv2[fv.name].get("description", "") if fv.name in sv2 else fv.alias_of
        elif fv.dims:
            attrs["description"] = fv.var.description
        else:
            attrs["description"] = first.get("description", "")
        for k in ("causality", "variability", "initial"):
            if first.get(k):
                attrs[k] = first.get(k)
        if fv.type == "E" and fv.alias_of is None:
            attrs["declaredType"] = t2.get("declaredType")
        if fv.type == "R":
            for k in ("unit", "displayUnit"):
                if t2.get(k):
                    attrs[k] = t2.get(k)
        elems = [next(iter(sv2[n])) for n in fv.scalars]
        for k in ("min", "max"):
            vals = {e.get(k) for e in elems}
            if len(vals) == 1 and None not in vals:
                attrs[k] = vals.pop()
        starts = [e.get("start") for e in elems]
        has_start = all(s is not None for s in starts)
        if has_start and fv.type != "S":
            if fv.type == "B":
                starts = ["true" if s in ("true", "1") else "false" for s in starts]
            attrs["start"] = _values(starts)
        e = ET.SubElement(mv, tags[fv.type], attrs)
        if fv.dims and list(fv.scalars) != _indexed(fv.name, fv.dims):
            # the elements' FMI 2.0 names (nu.u, q.base_yaw): a host may show them, and the
            # project's master names the elements by them (uvms_fmu.cosim.fmi3view)
            an = ET.SubElement(ET.SubElement(e, "Annotations"), "Annotation", type=ELEMENT_NAMES_ANNOTATION)
            an.text = " ".join(fv.scalars)
        if fv.type == "S" and has_start:
            for s in starts:
                ET.SubElement(e, "Start", value=s)
        for d in fv.dims:
            ET.SubElement(e, "Dimension", start=str(d))

    # ModelStructure: the FMI 2.0 dependencies, scalar indices -> FMI 3.0 variables
    ms = ET.SubElement(root, "ModelStructure")
    ms2 = r2.find("ModelStructure")

    def deps_of(unknowns, tag: str) -> None:
        seen: dict[int, Optional[set]] = {}
        for u in unknowns:
            fv = owner[by_index2[int(u.get("index"))]]
            d = u.get("dependencies")
            if d is None:
                seen[fv.vr] = None
                continue
            got = {owner[by_index2[int(i)]].vr for i in d.split()}
            if fv.vr in seen and seen[fv.vr] is None:
                continue
            seen[fv.vr] = seen.get(fv.vr, set()) | got
        for vr, ds in sorted(seen.items()):
            a = {"valueReference": str(vr)}
            if ds is not None:
                a["dependencies"] = " ".join(map(str, sorted(ds)))
            ET.SubElement(ms, tag, a)

    if ms2 is not None:
        out2 = ms2.find("Outputs")
        deps_of(out2.findall("Unknown") if out2 is not None else [], "Output")
        iu2 = ms2.find("InitialUnknowns")
        deps_of(iu2.findall("Unknown") if iu2 is not None else [], "InitialUnknown")

    xml = minidom.parseString(ET.tostring(root, encoding="utf-8")).toprettyxml(indent="  ", encoding="UTF-8")
    xml = b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"

    # the guard's table: FMI 3.0 value reference -> FMI 2.0 value references of its elements
    flat: list[int] = []
    rows = []
    for fv in f3:
        first = len(flat)
        flat += [int(sv2[n].get("valueReference")) for n in fv.scalars]
        n = len(fv.scalars) if fv.type != "T" else 1  # time: one value, from the guard's clock
        rows.append(f"    {{'{fv.type}', {first}u, {n}u}}, /* {fv.vr}: {fv.name} */")
    header = (
        f"/* generated by uvms_fmu/fmi/fmi3.py for {r2.get('modelName')}: FMI 3.0 value reference -> FMI 2.0 */\n"
        f"#define UVMS3_N {len(f3)}u\n"
        "typedef struct { char type; uint32_t first; uint32_t n; } Uvms3VarDecl;\n"
        "#define Uvms3Var Uvms3VarDecl\n"
        f"static const unsigned int UVMS3_VR2[{max(len(flat), 1)}] = {{{', '.join(map(str, flat)) or '0'}}};\n"
        "static const Uvms3VarDecl UVMS3_MAP[UVMS3_N] = {\n" + "\n".join(rows) + "\n};\n"
    )
    return xml, header


def compile_guard3(header: str, out: Path, cc: Optional[str] = None) -> Path:
    """Compile ``guard3.c`` with the FMU's table ``header`` into the shared library ``out``
    (:func:`uvms_fmu.fmi.build.compile_guard`, the table's folder on the include path)."""
    hdr = out.with_name("uvms_fmi3_map.h")
    hdr.write_text(header)
    return compile_guard(out, cc, source=GUARD3_SOURCE, include_dirs=(hdr.parent,))


def build_fmi3(fmi2_fmu: Path, variables: Sequence[Var], dest_dir: Path, arrays: bool = True) -> Path:
    """The FMI 3.0 variant of the built FMI 2.0 FMU ``fmi2_fmu`` (with the guard) as
    ``dest_dir/<id>.fmu``; returns its path. ``arrays=False``: no array variables
    (:func:`fmi3_variables`).

    Raises:
        FmuBuildError: the FMU has no guarded Linux binary, or the guard does not compile.
    """
    fmi2_fmu = Path(fmi2_fmu)
    with zipfile.ZipFile(fmi2_fmu) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist() if not i.is_dir()}
    xml2 = entries["modelDescription.xml"]
    mid = ET.fromstring(xml2).find("CoSimulation").get("modelIdentifier")
    wrapper = f"binaries/{_FMI2_PLATFORM}/{mid}.pythonfmu.so"
    if wrapper not in entries:
        raise FmuBuildError(f"{fmi2_fmu}: no guarded {_FMI2_PLATFORM} binary ({wrapper}); the FMI 3.0 face needs it")
    xml3, header = fmi3_model_description(xml2, variables, arrays=arrays)
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="uvms_fmi3_") as tmp:
        lib = compile_guard3(header, Path(tmp) / f"{mid}.so")
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml3)
            z.writestr(f"binaries/{FMI3_PLATFORM}/{mid}.so", lib.read_bytes())
            z.writestr(f"binaries/{FMI3_PLATFORM}/{mid}.pythonfmu.so", entries[wrapper])
            for name, data in entries.items():
                if name == "modelDescription.xml" or name.startswith("binaries/"):
                    continue
                z.writestr(name, data)
    final = dest_dir / f"{mid}.fmu"
    tmp_final = dest_dir / f".{mid}.fmu.{os.getpid()}.tmp"
    tmp_final.write_bytes(buf.getvalue())
    os.replace(tmp_final, final)
    return final
