"""FMI 3.0 FMUs as the master sees them: every variable as scalars, each with its address.

The master (plan, ops, instances) works on scalar variables by name. An FMI 3.0 FMU names whole
variables, an array being one; :func:`scalar_view` turns its model description into the FMI
2.0-like view the plan reads: one scalar per element, named by the element-names annotation
where the FMU has one (``org.uvms-fmu.element-names``, uvms_fmu/fmi/fmi3.py: the FMI 2.0
structured names, so the same system files and result columns fit both variants), else
``name[i]`` / ``name[i,j]`` (FMI 3.0 section 2.4.7.4's order, row-major); types as FMI 2.0 names
them (Float64 -> Real, Int32 and the other integers -> Integer, Enumeration, Boolean, String).
Each scalar gets a synthetic value reference, its index in the view (elements of one variable
consecutive), and :attr:`Fmi3View.address` gives, per synthetic reference, the variable's FMI
3.0 value reference, the element's index and the variable's element count. ModelStructure
dependencies are expanded element-wise (every element of an output depends on every element of
the inputs its variable depends on).
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Optional
from xml.etree import ElementTree as ET

__all__ = [
    "ELEMENT_NAMES_ANNOTATION",
    "Fmi3View",
    "is_fmi3",
    "scalar_view",
    "read_scalar_model_description",
    "binary_platform",
]

ELEMENT_NAMES_ANNOTATION = "org.uvms-fmu.element-names"
_TYPES = {
    "Float64": "Real",
    "Float32": "Real",
    "Int32": "Integer",
    "Int16": "Integer",
    "Int8": "Integer",
    "UInt32": "Integer",
    "UInt16": "Integer",
    "UInt8": "Integer",
    "Int64": "Integer",
    "UInt64": "Integer",
    "Enumeration": "Enumeration",
    "Boolean": "Boolean",
    "String": "String",
}


def is_fmi3(md) -> bool:
    return str(getattr(md, "fmiVersion", "")).startswith("3")


@dataclass
class Fmi3View:
    """The scalar view of an FMI 3.0 model description (module docstring); the attributes the
    master reads of an FMPy model description, plus the addresses."""

    md: Any  # FMPy's FMI 3.0 model description
    modelVariables: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    #: synthetic value reference -> (FMI 3.0 value reference, element index, element count, FMI 3.0 type)
    address: dict = field(default_factory=dict)
    #: FMI 3.0 value reference -> (first synthetic value reference, element count, FMI 3.0 type)
    variables: dict = field(default_factory=dict)
    fmi3 = True

    @property
    def guid(self) -> str:
        return self.md.instantiationToken

    def __getattr__(self, name: str) -> Any:  # fmiVersion, coSimulation, defaultExperiment, ...
        return getattr(self.md, name)


def _element_names(e: ET.Element, name: str, dims: list[int]) -> list[str]:
    an = e.find(f"Annotations/Annotation[@type='{ELEMENT_NAMES_ANNOTATION}']")
    if an is not None and an.text and len(an.text.split()) == math.prod(dims):
        return an.text.split()
    if len(dims) == 1:
        return [f"{name}[{i}]" for i in range(1, dims[0] + 1)]
    idx = [[]]
    for d in dims:
        idx = [p + [i] for p in idx for i in range(1, d + 1)]
    return [f"{name}[{','.join(map(str, p))}]" for p in idx]


def scalar_view(md, path: Path) -> Fmi3View:
    """The scalar view of the FMI 3.0 FMU ``path`` whose FMPy model description is ``md``."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    by_vr = {v.valueReference: v for v in md.modelVariables}
    view = Fmi3View(md)
    scalars_of: dict[int, list] = {}
    for e in root.find("ModelVariables"):
        tag = e.tag
        vr3 = int(e.get("valueReference"))
        if e.get("causality") == "independent" or tag not in _TYPES or tag == "Clock":
            continue
        v3 = by_vr.get(vr3)
        dims = []
        for d in e.findall("Dimension"):
            if d.get("start") is None:
                dims = None  # a dimension given by a structural parameter: not supported here
                break
            dims.append(int(d.get("start")))
        if dims is None:
            continue
        n = math.prod(dims) if dims else 1
        names = _element_names(e, e.get("name"), dims) if dims else [e.get("name")]
        if tag == "String":
            starts = [s.get("value") for s in e.findall("Start")] or [None] * n
        else:
            st = e.get("start")
            starts = st.split() if st is not None else [None] * n
        if len(starts) == 1 and n > 1:
            starts = starts * n
        first = len(view.modelVariables)
        view.variables[vr3] = (first, n, tag)
        out = []
        for k, nm in enumerate(names):
            s = starts[k] if k < len(starts) else None
            if s is not None and tag not in ("String", "Boolean"):
                s = float(s) if _TYPES[tag] == "Real" else int(s)
            elif s is not None and tag == "Boolean":
                s = s in ("true", "1")
            sv = SimpleNamespace(
                name=nm,
                valueReference=first + k,
                causality=e.get("causality", "local"),
                variability=e.get("variability"),
                initial=e.get("initial"),
                type=_TYPES[tag],
                start=s,
                unit=e.get("unit"),
                declaredType=getattr(v3, "declaredType", None),
                description=e.get("description"),
            )
            view.address[first + k] = (vr3, k, n, tag)
            out.append(sv)
        view.modelVariables += out
        scalars_of[vr3] = out
    for u in md.outputs:
        vr3 = u.variable.valueReference
        if vr3 not in scalars_of:
            continue
        if u.dependencies is None:
            deps: Optional[list] = None
        else:
            deps = [s for d in u.dependencies for s in scalars_of.get(d.valueReference, [])]
        for s in scalars_of[vr3]:
            view.outputs.append(SimpleNamespace(variable=s, dependencies=deps if deps is not None else None))
    return view


def read_scalar_model_description(path, validate: bool = False):
    """FMPy's model description of the FMU ``path``; for an FMI 3.0 FMU its :func:`scalar_view`."""
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=validate)
    return scalar_view(md, Path(path)) if is_fmi3(md) else md


def binary_platform(md) -> str:
    """The binaries folder this machine's FMUs of ``md``'s FMI version use (``linux64`` for FMI 2.0,
    ``x86_64-linux`` for FMI 3.0: FMPy's ``platform`` and ``platform_tuple``)."""
    from fmpy import platform, platform_tuple

    return platform_tuple if is_fmi3(md) else platform
