"""What travels to a sweep's workers: everything a case runs, by content digest, so that a worker
needs only the installed package (no shared file system, no checkout, any working folder, any
user, its own temporary folders).

A case (:func:`uvms_fmu.app.sweep.cases.build_cases`) carries its scenario by value (the tables
after the sweep's values are applied) and names its system's content by digest
(``system_sha256``, ``fmus``: :mod:`.identity`). The files behind those digests travel
separately, once per worker host, not once per case:

* **the client** (:func:`publish`), for each system its cases run, makes a *shipment*
  (:func:`shipment`): the system as the master runs it (the :class:`~uvms_fmu.cosim.ssp.SystemSpec`
  with its connections and the component records the client resolved), each FMU named by its
  content digest (:func:`uvms_fmu.app.sweep.identity.fmu_digest`), pickled into a small
  *descriptor*; an ``.ssp`` archive travels whole instead. The descriptor and every FMU are put
  on the scheduler as Dask ``Variable`` s named ``uvms-blob-<run>-<digest>`` (bytes, held by
  the scheduler, so a worker that joins late, or replaces one that died, still finds them), and
  each submitted case names its run prefix and descriptor digest (``case["ship"]``). The
  client removes the variables when the sweep ends.
* **a worker** (:func:`case_system`), for each case, takes the descriptor and the FMUs from its
  blob cache (:func:`blob_dir`: ``<user cache>/uvms_fmu/sweep_blobs/<digest>.<kind>``), and
  fetches what is missing from the scheduler (once per host and blob), checks each file's content
  digest against its name before it is used (a corrupted or foreign file is refused), and runs
  the case on those files. It never builds an FMU and never reads the client's paths (they are
  labels in messages only).

A case run without Dask (``run_case`` called directly, as the serial checks of the tests do) has
no ``ship`` entry: it runs on the client's files where they are, checked against the case's
digests (:func:`uvms_fmu.app.sweep.identity.check_files`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import pickle
import uuid
import zipfile
from pathlib import Path

from uvms_fmu.errors import UvmsFmuError
from uvms_fmu.app.sweep import identity as idn

#: name prefix of the Dask variables holding the blobs of a sweep run
VARIABLE_PREFIX = "uvms-blob-"
#: a worker waits at most this long for a blob from the scheduler, s
FETCH_TIMEOUT = 120
#: the pickle protocol of descriptors (readable by every Python >= 3.8)
PICKLE_PROTOCOL = 5


def blob_dir() -> Path:
    """The worker's (and a local cluster's) cache of shipped files, created."""
    from uvms_fmu.app.paths import cache_root

    d = cache_root() / "sweep_blobs"
    d.mkdir(parents=True, exist_ok=True)
    return d


@dataclasses.dataclass(frozen=True)
class Shipment:
    """One system as it travels: ``descriptor`` (pickled, named by its SHA-256 ``digest``) and
    the client's ``files`` it needs (blob name ``<digest>.<fmu|ssp>`` -> client path)."""

    digest: str
    descriptor: bytes
    files: dict[str, Path]


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@functools.lru_cache(maxsize=32)
def _shipment(path: str, mtime_ns: int, size: int, fmus: tuple = ()) -> Shipment:
    system = Path(path)
    if system.is_file() and zipfile.is_zipfile(system):  # an .ssp archive: its FMUs are inside it
        d = idn.fmu_digest(system)
        desc = {"kind": "ssp", "archive": f"{d}.ssp", "source_file": str(system)}
        files = {f"{d}.ssp": system}
    else:
        from uvms_fmu.app import scenario as sc
        from uvms_fmu.app.components import records_of
        from uvms_fmu.app.system import load_system
        from uvms_fmu.cosim.ssp import SystemSpec

        spec = load_system(system)
        source = getattr(spec, "source_file", system)
        comps, files, mids = {}, {}, {}
        for inst in spec.components:
            p = spec.fmu_path(inst)
            name = f"{idn.fmu_digest(p)}.fmu"
            comps[inst], files[name] = name, p
            mids[inst] = sc.model_description(p, inst, source).coSimulation.modelIdentifier
        records = {i: r for i, r in records_of(spec, mids).items() if r is not None}
        portable = SystemSpec(
            components=comps,
            connections=list(spec.connections),
            parameters=spec.parameters,
            name=spec.name,
            start_time=spec.start_time,
            stop_time=spec.stop_time,
        )
        desc = {"kind": "spec", "spec": portable, "records": records, "source_file": str(source)}
    data = pickle.dumps(desc, protocol=PICKLE_PROTOCOL)
    return Shipment(_sha256(data), data, files)


def shipment(system: str | Path, fmus: dict[str, str] | None = None) -> Shipment:
    """The shipment of a system file (SSD, SSP folder, system TOML or ``.ssp`` archive), made
    once per version of the file and of its FMUs (cached by path, modification time and size,
    and ``fmus``, the FMU digests of the cases: a rebuilt FMU makes a new shipment)."""
    p = Path(system).resolve()
    st = p.stat()
    return _shipment(str(p), st.st_mtime_ns, st.st_size, tuple(sorted((fmus or {}).items())))


def publish(client, cases: list[dict]) -> tuple[list[dict], list]:
    """Client side: put the blobs of ``cases``' systems on the scheduler and return the cases
    with their ``ship`` entry, and the Dask variables (to delete when the sweep ends)."""
    from distributed import Variable

    prefix = f"{VARIABLE_PREFIX}{uuid.uuid4().hex[:8]}-"
    blobs: dict[str, bytes | Path] = {}
    by_system: dict[str, str] = {}
    for c in cases:
        if c["system"] not in by_system:
            s = shipment(c["system"], c.get("fmus"))
            want = {f"{d}.fmu" for d in (c.get("fmus") or {}).values()}
            if not want <= set(s.files):  # an FMU changed between building the cases and now
                raise UvmsFmuError(
                    f"{c['system']}: its FMUs changed since the sweep's cases were made; run the sweep again"
                )
            by_system[c["system"]] = s.digest
            blobs[f"{s.digest}.system"] = s.descriptor
            blobs.update(s.files)
    variables = []
    for name, data in blobs.items():
        v = Variable(prefix + name, client=client)
        v.set(data if isinstance(data, bytes) else Path(data).read_bytes())
        variables.append(v)
    shipped = [{**c, "ship": {"prefix": prefix, "system": by_system[c["system"]]}} for c in cases]
    return shipped, variables


def shipped_bytes(client_cases: list[dict]) -> int:
    """The bytes the blobs of ``client_cases`` put on the scheduler (each once per sweep)."""
    seen: dict[str, int] = {}
    for c in client_cases:
        s = shipment(c["system"], c.get("fmus"))
        seen[f"{s.digest}.system"] = len(s.descriptor)
        seen.update({n: p.stat().st_size for n, p in s.files.items()})
    return sum(seen.values())


def _check(path: Path, name: str) -> None:
    digest, kind = name.rsplit(".", 1)
    have = _sha256(path.read_bytes()) if kind == "system" else idn.fmu_digest(path)
    if have != digest:
        raise UvmsFmuError(
            f"{path}: content sha256 {have[:12]} is not the {digest[:12]} it was shipped as (a damaged blob; "
            "delete it and run the case again)"
        )


def _fetch(prefix: str, name: str) -> Path:
    """The blob ``name`` from this host's cache, fetched from the scheduler when missing."""
    path = blob_dir() / name
    if path.is_file():
        return path
    from distributed import Variable

    try:
        data = Variable(prefix + name).get(timeout=FETCH_TIMEOUT)
    except Exception as e:  # timeout, no client: the client is gone or did not publish it
        raise UvmsFmuError(
            f"cannot fetch {name} from the scheduler (variable {prefix + name}): {type(e).__name__}: {e}"
        ) from None
    tmp = path.with_name(f".{name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    try:
        _check(tmp, name)
    except UvmsFmuError:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


@functools.lru_cache(maxsize=16)
def _system(prefix: str, digest: str):
    desc_path = _fetch(prefix, f"{digest}.system")
    _check(desc_path, desc_path.name)
    desc = pickle.loads(desc_path.read_bytes())
    if desc["kind"] == "ssp":
        archive = _fetch(prefix, desc["archive"])
        _check(archive, archive.name)
        return archive
    spec = desc["spec"]
    folder = blob_dir()
    for inst, name in spec.components.items():
        _check(_fetch(prefix, name), name)  # checked once per process, before the first use
    spec.base_dir = folder
    spec.records = desc["records"]
    spec.source_file = desc["source_file"]
    return spec


def case_system(case: dict):
    """Worker side: the system a shipped case runs (a :class:`~uvms_fmu.cosim.ssp.SystemSpec`
    over the shipped FMUs, or the shipped ``.ssp`` archive's path)."""
    ship = case["ship"]
    return _system(ship["prefix"], ship["system"])
