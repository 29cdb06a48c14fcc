"""The UVMS co-simulation systems: their FMUs, how they are built, and how they are wired.

A system is data (docs/systems.md): a TOML file naming its components and connections. The
package's four systems are ``fmus/systems/uvms.toml`` (the thesis's three FMUs),
``uvms_dp.toml`` (+ the DP controller), ``uvms_armctl.toml`` (+ the arm controller) and
``uvms_contact.toml`` (+ the contact environment); what each FMU is to a system (instance name,
parameters, constant inputs, records, stepping order) is its component record
(:mod:`uvms_fmu.app.components`). A user's system file has the same format and may name any
FMU, built by this package or not.

``build_all()`` regenerates ``fmus/*.fmu`` from the sources in ``fmus/<name>/`` and writes each
package system in the three forms tools expect: an SSD next to the FMUs
(``fmus/SystemStructure.ssd``), an ``.ssp`` archive with the FMUs inside and an unzipped SSP
folder with an ``OspSystemStructure.xml`` beside the SSD for OSP's tools (libcosim's ``cosim``,
Vico), and its variant ``OspSystemStructureGroups.xml`` connected by the OSP-IS variable groups
each record declares (``[osp_groups]``, written as ``<Model>_OspModelDescription.xml`` beside
every FMU). :func:`load_system` turns any system file (TOML, SSD, ``.ssp``) into the
:class:`~uvms_fmu.cosim.ssp.SystemSpec` the master runs.
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description

from uvms_fmu.errors import SystemDefinitionError, SystemFileError
from uvms_fmu.app import paths, tomlfile
from uvms_fmu.app.components import SOURCE_DIR, Component, load_record, package_components
from uvms_fmu.cosim.osp import write_osp_folder
from uvms_fmu.cosim.ssp import SystemSpec, write_ssd, write_ssp_archive, write_ssp_folder

#: the repository root (None for an installed package), the uvms_fmu package folder, where the
#: package's FMUs are built (writable), the system files (uvms_fmu.app.paths: checkout or installed)
REPO, PACKAGE, FMU_DIR, SYSTEM_DIR = paths.REPO, paths.PACKAGE, paths.FMU_DIR, paths.SYSTEM_DIR
#: the folder of the FMI 3.0 variants, inside the FMU folder (fmus/fmi3/<Model>.fmu), and of
#: the FMI 3.0 variants without arrays inside it (fmus/fmi3/scalars/: for hosts that cannot
#: address array elements, ecos 0.7 and SSP 1.0 connectors; docs/other_tools.md)
FMI3_DIR_NAME = "fmi3"
FMI3_SCALAR_DIR_NAME = "scalars"
#: the package files an FMU runs (allow-list, relative to uvms_fmu/): the physics, the FMU side
#: of the FMI layer and the parameter data. Nothing else is bundled (tests/test_robustness.py
#: checks the built FMUs against it).
FMU_BUNDLE = (
    "__init__.py",
    "errors.py",
    "boundary.py",
    "physics/*",
    "fmi/__init__.py",
    "fmi/interface.py",
    "fmi/slave.py",
)
_SYSTEM_KEYS = ("name", "extends", "ssd", "ssp", "ssp_folder", "connections", "description")


@dataclass(frozen=True)
class SystemDef:
    """A system file read (:func:`read_system_file`): its components (instance -> record),
    connections ``(from instance, output variable, to instance, input variable)`` (vectors
    connect component-wise), the SSP system name and the files ``uvms build`` writes for it."""

    key: str
    file: Path
    name: str
    components: dict[str, Component]
    connections: list[tuple[str, str, str, str]] = field(default_factory=list)
    ssd: str = ""
    ssp: str = ""
    ssp_folder: str = ""

    @property
    def fmus(self) -> dict[str, tuple[str, str]]:
        """instance -> (source relative to fmus/ or absolute, model identifier)."""
        return {inst: (c.source, c.model_identifier) for inst, c in self.components.items()}


def _component_entry(value, file: Path, where: str) -> Component:
    """A ``[components]`` value: a package component (its folder name in fmus/components.toml
    or its instance name), a path to an ``.fmu`` or to a ``component.toml``, or a table
    ``{ fmu = "...", record = "..." }``."""
    pkg = package_components()
    by_folder = {c.record_file.parent.name: c for c in pkg.values()}
    if isinstance(value, str):
        if value in by_folder:
            return by_folder[value]
        if value in pkg:
            return pkg[value]
        value = {"fmu": value} if value.endswith(".fmu") else {"record": value} if value.endswith(".toml") else value
    if not isinstance(value, dict):
        raise SystemFileError(
            file,
            where,
            f"{value!r} is not a package component ({', '.join(by_folder)}), an .fmu file, a component.toml "
            "or a table { fmu = ..., record = ... }",
        )
    for k in value:
        if k not in ("fmu", "record"):
            raise SystemFileError(file, f"{where}.{k}", "unknown key (known: fmu, record)")
    rec = None
    if "record" in value:
        rec = load_record((file.parent / value["record"]).resolve())
    if "fmu" in value:
        fmu = (file.parent / value["fmu"]).resolve()
        if not fmu.is_file():
            raise SystemFileError(file, where, f"FMU file {fmu} not found")
        inst = where.rsplit(".", 1)[-1]
        if rec is None:
            return Component(instance=inst, record_file=file, fmu=fmu, description="(no record)")
        import dataclasses

        return dataclasses.replace(rec, fmu=fmu, adapter=None)
    if rec is None:
        raise SystemFileError(file, where, "needs fmu = 'Model.fmu' or record = 'component.toml'")
    return rec


def read_system_file(path: str | Path, key: str | None = None) -> SystemDef:
    """Read a system TOML (format: docs/systems.md); errors are :class:`SystemFileError` naming
    the file and the key."""
    path = Path(path).resolve()
    raw = tomlfile.read(path, SystemFileError, missing="system file not found", sections=("system", "components"))
    s = raw.get("system", {})
    tomlfile.check_keys(s, _SYSTEM_KEYS, SystemFileError, path, "system")
    comps: dict[str, Component] = {}
    conns: list[tuple[str, str, str, str]] = []
    if "extends" in s:
        base = s["extends"]
        base_file = SYSTEM_DIR / f"{base}.toml" if (SYSTEM_DIR / f"{base}.toml").is_file() else path.parent / base
        if not base_file.is_file():
            raise SystemFileError(path, "[system] extends", f"{base!r} is neither a package system nor a file")
        b = read_system_file(base_file)
        comps.update(b.components)
        conns += b.connections
    raw_comps = raw.get("components", {})
    if not isinstance(raw_comps, dict):
        raise SystemFileError(path, "[components]", "must be a table: instance = component")
    for inst, value in raw_comps.items():
        if not inst.isidentifier():
            raise SystemFileError(path, f"[components] {inst}", "an instance name must be letters, digits and _")
        if inst in comps:
            raise SystemFileError(path, f"[components] {inst}", "declared twice (also in the extended system)")
        rec = _component_entry(value, path, f"[components] {inst}")
        if rec.instance != inst and rec.description != "(no record)":
            raise SystemFileError(
                path, f"[components] {inst}", f"the component's record names its instance {rec.instance!r}"
            )
        comps[inst] = rec
    if not comps:
        raise SystemFileError(path, "[components]", "missing: a system needs at least one component")
    raw_conns = s.get("connections", [])
    if not isinstance(raw_conns, list):
        raise SystemFileError(path, "[system] connections", "must be a list of [from, to] pairs")
    for k, pair in enumerate(raw_conns):
        where = f"[system] connections[{k}]"
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and "." in x for x in pair)):
            raise SystemFileError(path, where, f"must be a pair ['instance.output', 'instance.input'], got {pair!r}")
        (a, va), (b, vb) = (x.split(".", 1) for x in pair)
        for inst in (a, b):
            if inst not in comps:
                raise SystemFileError(path, where, f"unknown component {inst!r} (components: {', '.join(comps)})")
        conns.append((a, va, b, vb))
    stem = path.stem
    return SystemDef(
        key=key or stem,
        file=path,
        name=str(s.get("name", stem)),
        components=comps,
        connections=conns,
        ssd=str(s.get("ssd", f"{stem}.ssd")),
        ssp=str(s.get("ssp", f"{stem}.ssp")),
        ssp_folder=str(s.get("ssp_folder", f"ssp_{stem}")),
    )


def _package_systems() -> dict[str, SystemDef]:
    defs = [read_system_file(p) for p in sorted(SYSTEM_DIR.glob("*.toml"))]
    defs.sort(key=lambda d: (len(d.components), d.key))
    return {d.key: d for d in defs}


#: the package's systems by name (fmus/systems/*.toml), smallest first
SYSTEMS = _package_systems()
#: the three FMUs of the thesis system (instance -> (source, model identifier))
FMUS = SYSTEMS["uvms"].fmus
WIRING = SYSTEMS["uvms"].connections
SSD_NAME, SSP_ARCHIVE, SSP_FOLDER = SYSTEMS["uvms"].ssd, SYSTEMS["uvms"].ssp, SYSTEMS["uvms"].ssp_folder
SSD_NAME_DP = SYSTEMS["uvms_dp"].ssd
SSD_NAME_ARMCTL = SYSTEMS["uvms_armctl"].ssd
SSD_NAME_CONTACT = SYSTEMS["uvms_contact"].ssd
#: every FMU of every package system (what build_all builds), in the package's record order
ALL_FMUS = {inst: (c.source, c.model_identifier) for inst, c in package_components().items()}
#: system file name -> package system (an SSD, archive or folder names its system)
SYSTEM_FILES = {f: key for key, d in SYSTEMS.items() for f in (d.ssd, d.ssp, d.ssp_folder)}


def _system(system: str | SystemDef) -> SystemDef:
    if isinstance(system, SystemDef):
        return system
    if system not in SYSTEMS:
        raise SystemDefinitionError(f"unknown system {system!r} (package systems: {', '.join(SYSTEMS)})")
    return SYSTEMS[system]


def _cache_dir() -> Path:
    return paths.cache_root() / "fmus"


def _bundle_digest() -> str:
    from uvms_fmu.fmi.build import _selected

    h = hashlib.sha256()
    for f in _selected(PACKAGE, FMU_BUNDLE):
        h.update(("uvms_fmu/" + f.relative_to(PACKAGE).as_posix()).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def component_fmu(rec: Component, fmu_dir: Path = FMU_DIR, build: bool = True) -> Path:
    """The FMU file of a component: a prebuilt one (``fmu = ...``), a package component's in
    ``fmu_dir``, or a user's adapter built (once per content: adapter, modules and the
    package's bundle) into the user cache folder (``~/.cache/uvms_fmu/fmus/<hash>/``)."""
    if rec.fmu is not None:
        return rec.fmu
    pkg = package_components().get(rec.instance)
    if pkg is not None and pkg.record_file == rec.record_file:
        return Path(fmu_dir) / f"{rec.model_identifier}.fmu"
    h = hashlib.sha256(_bundle_digest().encode())
    for f in (rec.adapter, *rec.modules):
        if not f.is_file():
            raise SystemFileError(rec.record_file, "[component]", f"{f} not found")
        h.update(f.name.encode())
        h.update(f.read_bytes())
    out = _cache_dir() / h.hexdigest()[:16] / f"{rec.model_identifier}.fmu"
    if build and not out.is_file():
        from uvms_fmu.fmi.build import build_fmu

        print(f"building {rec.model_identifier}.fmu from {rec.adapter} (first use)", flush=True)
        build_fmu(rec.adapter, out.parent, PACKAGE, FMU_BUNDLE, modules=rec.modules)
        write_groups(rec, out)
    return out


def write_groups(rec: Component, fmu: Path) -> Path | None:
    """The OSP-IS variable groups of a component's record (``[osp_groups]``) as
    ``<Model>_OspModelDescription.xml`` beside its FMU (:mod:`uvms_fmu.cosim.ospis`), or None
    when the record declares none."""
    from uvms_fmu.cosim.ospis import write_model_description

    if not rec.osp_groups:
        return None
    return write_model_description(rec.osp_groups, fmu, rec.record_file)


def fmu_paths(fmu_dir: Path = FMU_DIR, system: str | SystemDef = "uvms", build: bool = False) -> dict[str, Path]:
    """instance -> FMU file of a system (``build``: build a user's adapters that are missing)."""
    return {inst: component_fmu(c, fmu_dir, build) for inst, c in _system(system).components.items()}


def _scalars(fmu: Path, var: str) -> list[str]:
    from uvms_fmu.cosim.fmi3view import read_scalar_model_description

    names = [v.name for v in read_scalar_model_description(fmu).modelVariables]  # FMI 3.0: as scalars
    out = [n for n in names if n == var or n.startswith(var + ".") or n.startswith(var + "[")]
    if not out:
        raise SystemDefinitionError(f"{fmu.name} has no variable {var!r}")
    return out


def system_spec(
    fmu_dir: Path = FMU_DIR, parameters: dict | None = None, system: str | SystemDef = "uvms"
) -> SystemSpec:
    """The system (``system``: a key of :data:`SYSTEMS` or a :class:`SystemDef` of a user's
    file) over the FMUs in ``fmu_dir`` (they must exist: the wiring is read from their model
    descriptions; a user's adapters are built on first use). The spec carries ``records``
    (instance -> component record) and ``source_file``."""
    sd = _system(system)
    fmu_files = fmu_paths(fmu_dir, sd, build=True)
    missing = [str(p) for p in fmu_files.values() if not p.exists()]
    if missing:
        raise SystemDefinitionError(f"FMU(s) not built: {', '.join(missing)}; run `uvms build`")
    conns = []
    for a, va, b, vb in sd.connections:
        try:
            sa, sb = _scalars(fmu_files[a], va), _scalars(fmu_files[b], vb)
        except SystemDefinitionError as e:
            raise SystemFileError(sd.file, f"connection {a}.{va} -> {b}.{vb}", str(e)) from None
        if [s[len(va) :] for s in sa] != [s[len(vb) :] for s in sb]:
            raise SystemFileError(
                sd.file, f"connection {a}.{va} -> {b}.{vb}", f"{a}.{va} and {b}.{vb} have different components"
            )
        conns += [(a, x, b, y) for x, y in zip(sa, sb)]
    fmu_dir = Path(fmu_dir)
    spec = SystemSpec(
        components={
            inst: (p.name if p.parent.resolve() == fmu_dir.resolve() else str(p)) for inst, p in fmu_files.items()
        },
        connections=conns,
        parameters=parameters or {},
        name=sd.name,
        start_time=0.0,
        stop_time=60.0,
        base_dir=fmu_dir,
    )
    spec.records = dict(sd.components)
    spec.source_file = sd.file
    return spec


def load_system(path: str | Path, fmu_dir: Path = FMU_DIR, extract_dir: Path | None = None) -> SystemSpec:
    """Any system file as a :class:`SystemSpec`: a system TOML (docs/systems.md), an SSD, an
    ``.ssp`` archive (extracted into ``extract_dir``) or an SSP folder."""
    from uvms_fmu.cosim.ssp import read_ssd

    path = Path(path)
    if path.suffix == ".toml":
        return system_spec(fmu_dir, system=read_system_file(path))
    return read_ssd(path, extract_dir=extract_dir)


def write_fmi3_system_file(
    system: str | SystemDef, fmi3: tuple[str, ...] | None, path: Path, fmu_dir: Path = FMU_DIR
) -> Path:
    """A system TOML (docs/systems.md) of a package system whose components ``fmi3`` (instance
    names; None: all) are their FMI 3.0 variants (``fmu_dir/fmi3/<Model>.fmu``, ``uvms build
    --fmi 3``) and the others their FMI 2.0 FMUs, each with its package record; the same
    connections. Returns ``path``."""
    sd = _system(system)
    chosen = set(sd.components) if fmi3 is None else set(fmi3)
    unknown = chosen - set(sd.components)
    if unknown:
        raise SystemDefinitionError(f"system {sd.key!r} has no component {sorted(unknown)} (has {list(sd.components)})")
    lines = ["# written by uvms_fmu.app.system.write_fmi3_system_file", "[system]", f'name = "{sd.name}"']
    lines.append("connections = [")
    lines += [f'    ["{a}.{va}", "{b}.{vb}"],' for a, va, b, vb in sd.connections]
    lines += ["]", "", "[components]"]
    for inst, rec in sd.components.items():
        folder = Path(fmu_dir) / FMI3_DIR_NAME if inst in chosen else Path(fmu_dir)
        fmu = (folder / f"{rec.model_identifier}.fmu").resolve()
        lines.append(f'{inst} = {{ fmu = "{fmu.as_posix()}", record = "{rec.record_file.as_posix()}" }}')
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def default_step(paths: dict[str, Path]) -> float:
    """The smallest ``DefaultExperiment`` step size of the FMUs ``paths`` (s; 0.01 s for the
    UVMS FMUs), the communication step of the system files that need one (OspSystemStructure)."""
    steps = [
        md.defaultExperiment.stepSize
        for md in (read_model_description(str(p)) for p in paths.values())
        if md.defaultExperiment is not None and md.defaultExperiment.stepSize
    ]
    return min(float(s) for s in steps) if steps else 0.01


def write_system_files(sd: SystemDef, fmu_dir: Path, out_dir: Path, verbose: bool = False) -> None:
    """The SSD (beside the FMUs of ``fmu_dir``), the ``.ssp`` archive and the SSP folder (with
    its OspSystemStructure.xml) of one system, under the names its system file gives."""
    spec = system_spec(fmu_dir, system=sd)
    arch = fmu_paths(fmu_dir, sd)
    out_dir = Path(out_dir)
    write_ssd(spec, out_dir / sd.ssd, fmu_paths=arch)
    write_ssp_archive(spec, arch, out_dir / sd.ssp)
    write_ssp_folder(spec, arch, out_dir / sd.ssp_folder)
    osp = write_osp_folder(spec, arch, out_dir / sd.ssp_folder, default_step(arch))
    if verbose:
        print(f"wrote {out_dir / sd.ssd}, {out_dir / sd.ssp}, {out_dir / sd.ssp_folder}/ (SSP and {osp.name})")


def build_all(
    fmu_dir: Path = FMU_DIR,
    source_dir: Path = SOURCE_DIR,
    verbose: bool = False,
    progress: bool | None = None,
    fmi3: bool = False,
) -> dict[str, Path]:
    """Build the package's FMUs from ``source_dir`` into ``fmu_dir`` and write the SSP files of
    every package system; returns instance -> FMU of the thesis system. ``progress`` (default:
    as ``verbose``) shows it (uvms_fmu.app.progress.build_progress). ``fmi3``: also the FMI 3.0
    variant of each FMU, ``fmu_dir/fmi3/<Model>.fmu`` (:mod:`uvms_fmu.fmi.fmi3`: the same variable
    table, Python slave and guard)."""
    from uvms_fmu.app.progress import build_progress
    from uvms_fmu.fmi.build import build_fmu

    fmu_dir, source_dir = Path(fmu_dir), Path(source_dir)
    out = {}
    bar = build_progress(len(ALL_FMUS) + len(SYSTEMS), enabled=verbose if progress is None else progress)
    for k, (inst, rec) in enumerate(package_components().items()):
        script = source_dir / rec.source
        bar.stage(f"{rec.model_identifier}.fmu ({k + 1}/{len(ALL_FMUS)})")
        out[inst] = build_fmu(
            script,
            fmu_dir,
            PACKAGE,
            FMU_BUNDLE,
            modules=rec.modules,
            progress=lambda t: bar.stage(t, False),
        )
        write_groups(rec, out[inst])
        if fmi3:
            from uvms_fmu.fmi.fmi3 import build_fmi3_from_adapter

            v3 = build_fmi3_from_adapter(script, out[inst], fmu_dir / FMI3_DIR_NAME)
            s3 = build_fmi3_from_adapter(
                script, out[inst], fmu_dir / FMI3_DIR_NAME / FMI3_SCALAR_DIR_NAME, arrays=False
            )
            if verbose:
                print(f"built {v3} and {s3} (FMI 3.0; without arrays)")
        bar.update()
        if verbose:
            print(f"built {out[inst]}")
    bar.stage(f"the SSP and OSP files of the systems {', '.join(SYSTEMS)}")
    for sd in SYSTEMS.values():
        write_system_files(sd, fmu_dir, fmu_dir, verbose)
        bar.update()
    bar.close()
    return {inst: out[inst] for inst in FMUS}


def _stale(fmu_dir: Path) -> str | None:
    """Why the package's FMUs in ``fmu_dir`` need a build (None: they are current)."""
    fmus = {inst: Path(fmu_dir) / f"{mid}.fmu" for inst, (_, mid) in ALL_FMUS.items()}
    by_content = paths.FMU_DIR_BY_CONTENT and Path(fmu_dir).resolve() == FMU_DIR.resolve()
    newest_src = (
        0.0
        if by_content
        else max(
            p.stat().st_mtime
            for p in list(PACKAGE.rglob("*.py"))
            + list((PACKAGE / "physics").rglob("*.toml"))
            + list(SOURCE_DIR.glob("*/*.py"))
            + list(SOURCE_DIR.glob("*/*.toml"))
            + list(SOURCE_DIR.glob("*.toml"))
            + list(SYSTEM_DIR.glob("*.toml"))
            + list(PACKAGE.rglob("*.c"))
        )
    )
    if all(p.exists() and p.stat().st_mtime >= newest_src for p in fmus.values()) and all(
        (Path(fmu_dir) / sd.ssd).exists() for sd in SYSTEMS.values()
    ):
        return None
    return "first use" if not any(p.exists() for p in fmus.values()) else "the sources changed since the last build"


def ensure_built(fmu_dir: Path = FMU_DIR) -> None:
    """Build the FMUs if any is missing or older than its sources, its record or the package
    (one process at a time: a lock file in ``fmu_dir``; a second process waits, then finds them
    built)."""
    import fcntl

    if _stale(fmu_dir) is None:
        return
    fmu_dir = Path(fmu_dir)
    fmu_dir.mkdir(parents=True, exist_ok=True)
    with open(fmu_dir / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        why = _stale(fmu_dir)
        if why is None:
            return
        print(f"uvms: building the FMUs into {fmu_dir} ({why}; once, under a minute)", file=sys.stderr, flush=True)
        build_all(fmu_dir, progress=True)
