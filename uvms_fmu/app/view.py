"""``uvms view RESULTS [RESULTS] [--out view.html] [--serve]``: an interactive 3D viewer of results
in one self-contained HTML file (issue 24).

The file opens from disk with no network and no server: three.js (r170, MIT, vendored as package
data in ``uvms_fmu/app/viewer/vendor/`` with its licence) and the viewer's own script
(``viewer/viewer.js``) are inlined as ``data:`` URLs of an import map, the results as base64
float64 arrays in a JSON block. The scene is drawn in NED (x north, y east, z down; the camera's up
is -z):

* the Minerva 2 hull as a box of its main dimensions with the origin at CO
  (intervention.toml ``viewer_hull_box_min/max``), the seven thrusters of Tables 1.3-1.4 with
  arrows scaled by their forces when the result has them (DP systems, ``dp.thruster_force``),
  the arm's force on the vehicle at CO (``coupling.tau_manipulator``);
* the Orion 7R links from the recorded joint angles through the DH chain of Table 4.1, placed by
  the mount (mount.toml): the forward kinematics (eq. 4.1-4.6) runs in the page on the DH table of
  the result's parameter set, the same product ``A_1 ... A_6`` as
  :func:`uvms_fmu.physics.manipulator.forward_kinematics`; the gripper (Table 1.1 opening) and the
  payload between its grasp and release times;
* the contact environment's seabed and panel (and the valve) when the result has the
  environment's columns, the DP reference pose as a ghost hull, the NED axes, a seabed grid.

What the scene was run with (parameter set, physics overrides, the environment's and the payload's
FMU parameters, which components the system has) comes from ``--scenario`` when given, else from
the result's provenance (:mod:`uvms_fmu.app.provenance`: the sidecar ``results.stats.json`` of ``uvms run``,
``<engine>.provenance.json`` of ``uvms engines``, a sweep store's case record): the scenario file it
records with the run's ``--set``/``--param``/``--system``, or a sweep case's base scenario with the
sweep's values; else the scenario file under ``scenarios/`` named as the
result's folder (a result older than provenance); else a one-line error asking for ``--scenario``
(:func:`find_source`; the page says which). The package's components are found in the system by
their model identifiers, so a user's system that names them otherwise is drawn too. Results without joint angles (the engine runs record pose and torques only) get
them from the scenario's trajectory when the arm follows it (``arm.mode`` 0), else no arm.

Rows are decimated to at most ``viewer_sample_rate`` per second of simulated time (intervention.toml;
every row of a 10 ms result), exact values at the kept rows and linear interpolation between them.
The page API ``window.uvmsView`` (``setTime(t)``, ``state(k)``, ``play()``, ``pause()``,
``setSpeed(x)``, ``setCamera('follow'|'fixed')``, ``armBox(k)``, ``sceneRect(k)``, ``ready``,
``timing``) is what ``tests/test_view.py`` drives in headless Chromium.
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from uvms_fmu.errors import OutputPathError, UvmsFmuError
from uvms_fmu.physics.modes import ARM_MODE
from uvms_fmu.app import signals as sg

VIEWER_DIR = Path(__file__).resolve().parent / "viewer"
VENDOR_DIR = VIEWER_DIR / "vendor"
THREE = VENDOR_DIR / "three.module.min.js"
ORBIT = VENDOR_DIR / "OrbitControls.js"
THREE_LICENSE = VENDOR_DIR / "LICENSE-three.txt"
#: the import-map names the viewer script imports
THREE_SPEC, ORBIT_SPEC = "three", "three/addons/controls/OrbitControls.js"
NEEDED = sg.POSITION + sg.EULER
SPEEDS = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0)


# --------------------------------------------------------------------------------- rows
def sample_indices(t: np.ndarray, rate: float) -> np.ndarray:
    """Row indices kept for the display: the first row at or after each ``t_0 + k / rate`` s,
    and always the last row. A result sampled at ``1/rate`` or coarser keeps every row."""
    t = np.asarray(t, float)
    if len(t) == 0:
        return np.zeros(0, int)
    n = int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    targets = t[0] + np.arange(n) / rate
    idx = np.searchsorted(t, targets - 1e-9 / rate)
    idx = np.unique(np.concatenate([np.minimum(idx, len(t) - 1), [len(t) - 1]]))
    return idx


def _b64(a) -> str:
    return base64.b64encode(np.ascontiguousarray(np.asarray(a, dtype="<f8")).tobytes()).decode("ascii")


# --------------------------------------------------------------------------------- the scenario
@dataclass
class Source:
    """What a result was run with, for its scene: the scenario (overrides applied), where that
    was found (``note``, shown on the page) and the FMU file of each component the run loaded
    (``fmus``: instance -> path; empty when unknown, then the package's FMUs)."""

    scenario: Any
    note: str
    fmus: dict[str, Path] = field(default_factory=dict)


def _sidecars(p: Path) -> list[Path]:
    """The files beside a result that can hold its provenance: ``uvms run``'s
    ``<stem>.stats.json`` and partial marker, ``uvms engines``' ``<stem>.provenance.json``."""
    from uvms_fmu.app.provenance import engine_record_path
    from uvms_fmu.cosim.results import stats_path

    return [stats_path(p), p.with_name(f"{p.stem}.partial.json"), engine_record_path(p)]


def _provenance_of(record: Any) -> dict | None:
    """The provenance (:data:`uvms_fmu.app.provenance.FORMAT`) in a JSON record: the record
    itself (an engine run's), under ``metadata`` (a run's sidecar) or under ``provenance`` (a
    sweep store's case record, ``<out>/<name>/cases/<key>.json``)."""
    from uvms_fmu.app.provenance import FORMAT

    if not isinstance(record, dict):
        return None
    for prov in (record, record.get("metadata"), record.get("provenance")):
        if isinstance(prov, dict) and prov.get("format") == FORMAT:
            return prov
    return None


def _read_json(path: Path, what: str):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise UvmsFmuError(
            f"{path}: not a readable {what} ({e}); say which scenario the result ran with --scenario"
        ) from None


def _recorded_fmus(prov: dict) -> dict[str, Path]:
    """instance -> FMU file of the provenance's ``fmus`` (those still there)."""
    out = {}
    for inst, f in (prov.get("fmus") or {}).items():
        p = Path(str((f or {}).get("path") or ""))
        if p.is_file():
            out[inst] = p
    return out


def _sha_note(path: Path, want: str | None) -> str:
    from uvms_fmu.app.provenance import sha256_file

    have = sha256_file(path)
    return (
        ""
        if not want or have == want
        else f"; {path.name} changed since the run (sha256 {have[:12]}, recorded {want[:12]})"
    )


def _case_scenario(prov: dict, where: str):
    """The scenario of a sweep case from its provenance (the store's record): the sweep's
    values (``overrides.sweep``) applied to its spec's base scenario, as the sweep built it
    (:func:`uvms_fmu.app.sweep.cases.apply_values`)."""
    from uvms_fmu.app.scenario import scenario_from_raw
    from uvms_fmu.app.sweep.cases import apply_values
    from uvms_fmu.app.sweep.spec import load_spec

    spec_rec = prov.get("spec") or {}
    spec_path = Path(str(spec_rec.get("path") or ""))
    if not spec_path.is_file():
        raise UvmsFmuError(
            f"{where}: a sweep case whose spec file {spec_path} is not there; say which scenario it ran with --scenario"
        )
    spec = load_spec(spec_path)
    values = dict((prov.get("overrides") or {}).get("sweep") or {})
    raw = apply_values(spec, values, {k: f"{where}: sweep value {k}" for k in values})
    scn = scenario_from_raw(raw, spec.base)
    base = Path(str((prov.get("scenario") or {}).get("path") or spec.base))
    note = f"scene of sweep case {(prov.get('case') or {}).get('index')} of {spec_path.name} on {spec.base.name}"
    note += _sha_note(spec_path, spec_rec.get("sha256")) + _sha_note(base, (prov.get("scenario") or {}).get("sha256"))
    return scn, note


def scenario_from_provenance(prov: dict, where: str) -> tuple[Any, str]:
    """``(scenario, note)`` of a provenance record (``where`` names its file in errors): the
    recorded scenario file with the recorded ``--set``, ``--param`` and ``--system`` applied
    (:func:`uvms_fmu.app.scenario.with_overrides`, as ``uvms run`` applied them), or a sweep
    case's scenario (:func:`_case_scenario`)."""
    from uvms_fmu.app.scenario import load_scenario, with_overrides

    if prov.get("kind") == "sweep case":
        return _case_scenario(prov, where)
    rec = prov.get("scenario") or {}
    path = Path(str(rec.get("path") or ""))
    if not path.is_file():
        raise UvmsFmuError(
            f"{where}: records the scenario file {path}, which is not there; say which scenario it ran with --scenario"
        )
    ov = prov.get("overrides") or {}
    scn = with_overrides(
        load_scenario(path),
        parameter_set=ov.get("set"),
        params={k: v for k, v in ov.get("param") or ()},
        system=ov.get("system"),
        option=f"{where}: --param",
    )
    shown = " ".join(
        x
        for x in (
            "--set" if "set" in ov else "",
            "--param" if "param" in ov else "",
            "--system" if "system" in ov else "",
        )
        if x
    )
    note = f"scene of {path.name}" + (f" with the run's {shown}" if shown else "") + f" ({prov.get('kind')})"
    return scn, note + _sha_note(path, rec.get("sha256"))


def find_source(results_path: Path | None, scenario=None) -> Source:
    """Where the scene of the result at ``results_path`` comes from, in this order: ``scenario``
    (``--scenario``: a scenario file, a loaded Scenario, or a JSON record with a provenance:
    a sidecar or a sweep store's case record); the provenance beside the result (:func:`_sidecars`);
    the scenario file under ``scenarios/`` named as the result's folder (a result written before
    results carried their provenance). Neither: a one-line :class:`UvmsFmuError` naming the file
    and asking for ``--scenario``. No path (a Results object) and no scenario: the defaults."""
    from uvms_fmu.app.scenario import SCENARIO_DIR, load_scenario

    if scenario is not None and hasattr(scenario, "fmu_parameters"):
        return Source(scenario, f"scene of scenario {Path(scenario.path).name} (given)")
    if scenario is not None:
        sp = Path(scenario)
        if sp.suffix == ".json":
            prov = _provenance_of(_read_json(sp, "provenance record"))
            if prov is None:
                raise UvmsFmuError(
                    f"--scenario {sp}: holds no provenance (neither a result's sidecar nor a sweep case record)"
                )
            scn, note = scenario_from_provenance(prov, str(sp))
            return Source(scn, note + f", from {sp.name}", _recorded_fmus(prov))
        return Source(load_scenario(sp), f"scene of scenario {sp.name} (--scenario)")
    if results_path is None:
        return Source(None, "no scenario given: drawn with the default parameter set and the FMUs' defaults")
    results_path = Path(results_path)
    for sp in _sidecars(results_path):
        if sp.is_file():
            prov = _provenance_of(_read_json(sp, "provenance sidecar"))
            if prov is not None:
                scn, note = scenario_from_provenance(prov, str(sp))
                return Source(scn, note + f", from {sp.name}", _recorded_fmus(prov))
    slug = results_path.resolve().parent.name
    hits = sorted(Path(SCENARIO_DIR).rglob(f"{slug}.toml"))
    if len(hits) == 1:
        return Source(
            load_scenario(hits[0]), f"scene of scenario {hits[0].name} (found by the folder's name; no provenance)"
        )
    names = " or ".join(p.name for p in _sidecars(results_path)[::2])
    why = (
        f"several scenario files are named {slug}.toml ({', '.join(map(str, hits))})"
        if hits
        else f"no scenario file is named {slug}.toml under {SCENARIO_DIR}"
    )
    raise UvmsFmuError(
        f"{results_path}: no provenance beside it ({names}) and {why}; say which scenario it ran with --scenario"
    )


# --------------------------------------------------------------------------------- the system
def _model_identifier(path: Path) -> str | None:
    from fmpy import read_model_description

    try:
        md = read_model_description(str(path), validate=False)
    except Exception:  # noqa: BLE001 - a component the viewer cannot read is simply not drawn
        return None
    cs = md.coSimulation
    return cs.modelIdentifier if cs is not None else None


def _system_components(src: Source) -> dict[str, tuple[str, Path]]:
    """The package's components in the result's system: the signals' instance name
    (:mod:`uvms_fmu.app.signals`) -> (the instance in the system, its FMU file), by model
    identifier, from the FMUs the run recorded, else the scenario's system file; empty when
    neither is known (an ``.ssp`` archive, no scenario)."""
    from uvms_fmu.app.components import package_components

    fmus = dict(src.fmus)
    if not fmus and src.scenario is not None:
        from uvms_fmu.app.sweep.identity import system_fmu_paths

        try:
            fmus = system_fmu_paths(src.scenario.system)
        except (UvmsFmuError, OSError):
            fmus = {}
    canonical = {c.model_identifier: c.instance for c in package_components().values()}
    out: dict[str, tuple[str, Path]] = {}
    for inst, path in fmus.items():
        name = canonical.get(_model_identifier(path) or "")
        if name is not None and name not in out:
            out[name] = (inst, Path(path))
    return out


def _renamed(results, comps: dict[str, tuple[str, Path]]):
    """``results`` with the columns of a package component that the system names otherwise
    (``contact.normal_force.panel`` for the environment as ``contact``) under the signals'
    names (``env.normal_force.panel``)."""
    from uvms_fmu.cosim.results import Results

    ren = {actual: name for name, (actual, _) in comps.items() if actual != name}
    if not ren:
        return results
    cols = {}
    for n in results.dtype.names:
        inst, _, rest = n.partition(".")
        cols[f"{ren[inst]}.{rest}" if inst in ren and rest else n] = results[n]
    return Results.from_columns(cols)


def _md_starts(instance: str, path: Path | None = None) -> dict[str, Any]:
    """Start values of the parameters of ``instance``'s FMU (``path``, else the package's,
    built if stale), under the signals' instance name."""
    from fmpy import read_model_description

    if path is None:
        from uvms_fmu.app.system import ALL_FMUS, FMU_DIR, ensure_built

        ensure_built(FMU_DIR)
        path = FMU_DIR / f"{ALL_FMUS[instance][1]}.fmu"
    md = read_model_description(str(path), validate=False)
    out: dict[str, Any] = {}
    for v in md.modelVariables:
        if v.causality != "parameter" or v.start is None:
            continue
        s = str(v.start)
        if v.type == "Boolean":
            out[f"{instance}.{v.name}"] = s.lower() in ("true", "1")
        elif v.type in ("Integer", "Enumeration"):
            out[f"{instance}.{v.name}"] = int(s)
        elif v.type == "Real":
            out[f"{instance}.{v.name}"] = float(s)
    return out


class _FmuValues:
    """The FMU parameters a result was run with: the FMU's start values overlaid with the
    scenario's ``[fmu_parameters]`` (vectors as lists under their group's prefix), under the
    signals' instance names."""

    def __init__(self, scn, instances: Sequence[str], comps: dict[str, tuple[str, Path]]):
        self.starts: dict[str, Any] = {}
        for inst in instances:
            self.starts.update(_md_starts(inst, comps[inst][1] if inst in comps else None))
        ren = {actual: name for name, (actual, _) in comps.items() if actual != name}
        self.given = {}
        for k, v in (dict(scn.fmu_parameters) if scn is not None else {}).items():
            inst, _, rest = k.partition(".")
            self.given[f"{ren[inst]}.{rest}" if inst in ren else k] = v

    def scalar(self, name: str):
        return self.given.get(name, self.starts.get(name))

    def vector(self, group: sg.Group) -> list[float]:
        if group.prefix in self.given:
            return [float(x) for x in np.ravel(self.given[group.prefix])]
        return [float(self.starts[n]) for n in group.names]


# --------------------------------------------------------------------------------- one result
@dataclass
class ViewResult:
    """One result prepared for the page: its label, the rows kept, the blocks shipped, the
    scene it was run with and the notes shown on the page."""

    label: str
    blocks: dict[str, np.ndarray]
    scene: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    rows_in: int = 0

    def to_json(self) -> dict:
        return {
            "label": self.label,
            "n": int(len(self.blocks["t"])),
            "rows_in": int(self.rows_in),
            "blocks": {
                k: {"cols": int(v.shape[1]) if v.ndim == 2 else 1, "data": _b64(v)} for k, v in self.blocks.items()
            },
            "scene": self.scene,
            "notes": self.notes,
        }


def _geometry(ps, ip) -> dict:
    from uvms_fmu.physics import thrusters
    from uvms_fmu.physics.manipulator import ArmModel
    from uvms_fmu.physics.mount import MountModel

    arm, mount = ArmModel.from_parameters(ps), MountModel.from_parameters(ps)
    return {
        "hull": {"min": ip["viewer_hull_box_min"].tolist(), "max": ip["viewer_hull_box_max"].tolist()},
        "thrusters": {
            "positions": (thrusters.cad_to_body(ps["minerva2.thruster_positions_cad"]) / 1000.0).tolist(),
            "directions": thrusters.directions(ps["minerva2.thruster_angles"]).tolist(),
            "radius": float(ip["viewer_thruster_radius"]),
            "arrow_scale": float(ip["viewer_thrust_arrow_scale"]),
        },
        "wrench_arrow_scale": float(ip["viewer_wrench_arrow_scale"]),
        "mount": {"r": mount.r.tolist(), "R_b0": mount.R_b0.tolist()},
        "dh": {
            "alpha": arm.alpha.tolist(),
            "a": arm.a.tolist(),
            "d": arm.d.tolist(),
            "offset": arm.offset.tolist(),
        },
        "link_diameter": float(arm.diameter),
        "housing": np.asarray(ps["orion7r.housing_length"], float).tolist(),
        "gripper": {"opening": float(ip["viewer_gripper_opening"]), "length": float(ip["viewer_gripper_length"])},
    }


def prepare(
    results,
    label: str | None = None,
    scenario=None,
    results_path: Path | None = None,
    rate: float | None = None,
) -> ViewResult:
    """A :class:`ViewResult` of ``results`` (:class:`~uvms_fmu.cosim.results.Results` or a path
    of a CSV/npz result), run with ``scenario`` (a scenario file, a loaded Scenario, a JSON
    record with a provenance, or None: found from the result's provenance, :func:`find_source`)."""
    from uvms_fmu.cosim.results import read_results
    from uvms_fmu.physics.intervention import load_intervention
    from uvms_fmu.physics.params import load_parameters

    if not hasattr(results, "dtype"):
        results_path = Path(results)
        results = read_results(results_path)
    where = str(results_path) if results_path is not None else (label or "results")
    if len(results) == 0:
        raise UvmsFmuError(f"{where}: no rows")
    ip = load_intervention()
    rate = float(ip["viewer_sample_rate"] if rate is None else rate)
    if not (rate > 0 and math.isfinite(rate)):
        raise UvmsFmuError(f"--rate {rate}: must be a positive number of rows per second of simulated time, 1/s")
    src = find_source(results_path, scenario)
    scn = src.scenario
    comps = _system_components(src)
    results = _renamed(results, comps)
    names = results.dtype.names or ()
    missing = [n for n in NEEDED if n not in names]
    if missing:
        raise UvmsFmuError(f"{where}: the viewer needs the columns {', '.join(missing)} (the vehicle's pose)")
    t = np.asarray(results["time"], float)
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        raise UvmsFmuError(f"{where}: the time column must increase from row to row")
    notes: list[str] = []
    if scn is not None:
        ps = scn.parameter_set_obj()
        notes.append(f"{src.note} (parameter set {scn.parameter_set!r})")
    else:
        ps = load_parameters()
        notes.append(src.note)
    has = {
        "q": sg.Q.present(names),
        "thr": sg.THRUSTER_FORCE.present(names),
        "wrench": sg.TAU_MANIPULATOR.present(names),
        "ref": sg.REFERENCE_POSE.present(names),
        "contact": sg.NORMAL_FORCE.present(names),
        "tip": sg.TIP_NED.present(names),
    }
    # the contact environment: a component of the result's system when that is known, else
    # whatever of its columns the result has
    if comps:
        env = sg.ENV in comps
    else:
        env = has["contact"] or has["tip"] or any(n.startswith(sg.ENV + ".") for n in names)
    instances = [sg.ARM] + ([sg.ENV] if env else [])
    fmu = _FmuValues(scn, instances, comps)

    idx = sample_indices(t, rate)
    blocks: dict[str, np.ndarray] = {
        "t": t[idx],
        "pos": sg.POSITION.stack(results)[idx],
        "eul": sg.EULER.stack(results)[idx],
    }
    if has["q"]:
        blocks["q"] = sg.Q.stack(results)[idx]
    elif scn is not None and int(fmu.scalar(sg.ARM_MODE) or 0) == ARM_MODE.trajectory.code:
        blocks["q"] = np.array([scn.trajectory(float(ti))[0] for ti in t[idx]])
        notes.append("joint angles not recorded: taken from the scenario's trajectory")
    else:
        notes.append("joint angles not recorded (and no prescribed trajectory): no arm drawn")
    for key, group in (
        ("thr", sg.THRUSTER_FORCE),
        ("wrench", sg.TAU_MANIPULATOR),
        ("ref", sg.REFERENCE_POSE),
        ("contact", sg.NORMAL_FORCE),
        ("tip", sg.TIP_NED),
    ):
        if has[key]:
            blocks[key] = group.stack(results)[idx]
    if not np.all(np.isfinite(np.concatenate([b.ravel() for b in blocks.values()]))):
        raise UvmsFmuError(f"{where}: non-finite values in the columns the viewer draws")

    scene: dict[str, Any] = {"geometry": _geometry(ps, ip), "env": None, "payload": None}
    if env:
        scene["env"] = {
            "seabed": bool(fmu.scalar(sg.SEABED_ENABLED)),
            "seabed_depth": float(fmu.scalar(sg.SEABED_DEPTH)),
            "panel": bool(fmu.scalar(sg.PANEL_ENABLED)),
            "panel_point": fmu.vector(sg.PANEL_POINT),
            "panel_normal": fmu.vector(sg.PANEL_NORMAL),
            "panel_size": ip["viewer_panel_size"].tolist(),
            "valve": bool(fmu.scalar(sg.VALVE_ENABLED)),
            "valve_key": fmu.vector(sg.VALVE_KEY),
            "valve_radius": float(ip["viewer_valve_radius"]),
            "tool_offset": float(fmu.scalar(sg.TOOL_OFFSET)),
        }
    scene["grid_depth"] = (
        scene["env"]["seabed_depth"]
        if env and scene["env"]["seabed"]
        else float(blocks["pos"][:, 2].max() + ip["viewer_grid_clearance"])
    )
    kind = int(fmu.scalar(sg.PAYLOAD) or 0)
    if kind:
        from uvms_fmu.physics.intervention.payload import payload_from_selector

        p = payload_from_selector(
            ip,
            kind,
            float(fmu.scalar(sg.PAYLOAD_MASS)),
            float(fmu.scalar(sg.PAYLOAD_VOLUME)),
            fmu.vector(sg.PAYLOAD_COM),
            fmu.vector(sg.PAYLOAD_INERTIA),
            float(fmu.scalar(sg.PAYLOAD_T_GRASP)),
            float(fmu.scalar(sg.PAYLOAD_T_RELEASE)),
            "scenario [fmu_parameters]",
        )
        scene["payload"] = {
            "mass": p.mass,
            "volume": p.volume,
            # a sphere of the payload's volume (the gyration radius when it displaces nothing)
            "radius": float((3 * p.volume / (4 * math.pi)) ** (1 / 3))
            if p.volume > 0
            else float(ip["payload_gyration_radius"]),
            "com_6": np.asarray(p.com_6, float).tolist(),
            "t_grasp": p.t_grasp,
            "t_release": p.t_release,
        }
    if len(idx) < len(t):
        notes.append(f"{len(idx)} of {len(t)} rows shown ({rate:g} per s of simulated time)")
    if label is None:
        label = f"{results_path.parent.name}/{results_path.name}" if results_path is not None else "results"
    return ViewResult(label, blocks, scene, notes, rows_in=len(t))


# --------------------------------------------------------------------------------- the page
def _plots() -> list[dict]:
    """The plots beside the scene: (block, column, label, scale) lines, degrees for angles."""
    deg = 180.0 / math.pi
    out = [
        {
            "title": "roll, pitch, yaw",
            "unit": "deg",
            "lines": [["eul", i, c, deg] for i, c in enumerate(sg.EULER.components)],
        },
        {
            "title": "position of CO",
            "unit": "m, NED",
            "lines": [["pos", i, c, 1.0] for i, c in enumerate(sg.POSITION.components)],
        },
        {
            "title": "arm's force on the vehicle at CO",
            "unit": "N, body",
            "lines": [["wrench", i, c, 1.0] for i, c in enumerate(sg.TAU_MANIPULATOR.components[:3])],
        },
        {
            "title": "arm's moment on the vehicle at CO",
            "unit": "N m, body",
            "lines": [["wrench", 3 + i, c, 1.0] for i, c in enumerate(sg.TAU_MANIPULATOR.components[3:])],
        },
        {"title": "thrust", "unit": "N", "lines": [["thr", i, str(i + 1), 1.0] for i in range(len(sg.THRUSTER_FORCE))]},
        {
            "title": "contact normal force",
            "unit": "N",
            "lines": [["contact", i, c, 1.0] for i, c in enumerate(sg.SURFACES)],
        },
        {"title": "joint angles", "unit": "deg", "lines": [["q", i, c, deg] for i, c in enumerate(sg.Q.components)]},
    ]
    return out


def _data_url(path: Path) -> str:
    return "data:text/javascript;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(items: Sequence[ViewResult], title: str = "uvms view") -> str:
    """The self-contained page of ``items`` (one or two results side by side)."""
    if not 1 <= len(items) <= 2:
        raise UvmsFmuError(f"uvms view shows one or two results side by side, got {len(items)}")
    data = {"title": title, "results": [v.to_json() for v in items], "plots": _plots(), "speeds": list(SPEEDS)}
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    imports = json.dumps(
        {"imports": {THREE_SPEC: _data_url(THREE), ORBIT_SPEC: _data_url(ORBIT)}}, separators=(",", ":")
    )
    licence = THREE_LICENSE.read_text(encoding="utf-8").strip().replace("--", "- -")
    html = (VIEWER_DIR / "viewer.html").read_text(encoding="utf-8")
    for key, value in (
        ("/*CSS*/", (VIEWER_DIR / "viewer.css").read_text(encoding="utf-8")),
        ("<!--LICENCE-->", f"<!-- three.js r170, vendored from npm (uvms_fmu/app/viewer/vendor):\n{licence}\n-->"),
        ("{{TITLE}}", _html_escape(title)),
        ("{{IMPORTMAP}}", imports),
        ("{{DATA}}", payload),
        ("/*APP*/", (VIEWER_DIR / "viewer.js").read_text(encoding="utf-8")),
    ):
        html = html.replace(key, value, 1)
    return html


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def write_view(
    results: Sequence,
    out: str | Path,
    labels: Sequence[str] | None = None,
    scenarios: Sequence | None = None,
    rate: float | None = None,
    title: str | None = None,
) -> tuple[Path, list[ViewResult]]:
    """Write the viewer of ``results`` (one or two: Results or paths) to ``out``; returns the path
    and the prepared results. ``scenarios``: one per result (path, Scenario or None)."""
    results = list(results)
    if not 1 <= len(results) <= 2:
        raise UvmsFmuError(f"uvms view shows one or two results side by side, got {len(results)}")
    scenarios = list(scenarios) if scenarios is not None else [None] * len(results)
    labels = list(labels) if labels is not None else [None] * len(results)
    if len(scenarios) != len(results) or len(labels) != len(results):
        raise UvmsFmuError(f"{len(results)} results but {len(scenarios)} scenarios and {len(labels)} labels")
    items = [prepare(r, label=lb, scenario=s, rate=rate) for r, lb, s in zip(results, labels, scenarios)]
    out = Path(out)
    if out.exists() and out.is_dir():
        raise OutputPathError(f"--out {out}: is a folder (--out names the HTML file)")
    if out.suffix.lower() not in (".html", ".htm"):
        raise OutputPathError(f"--out {out}: must end in .html")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(render_html(items, title or " | ".join(v.label for v in items)), encoding="utf-8")
        tmp.replace(out)
    except OSError as e:
        raise OutputPathError(f"--out {out}: cannot write: {e.strerror}") from None
    return out, items


# --------------------------------------------------------------------------------- command line
def add_parser(sub) -> None:
    """The ``view`` subcommand (its handler :func:`cmd_view`)."""
    v = sub.add_parser(
        "view",
        help="interactive 3D viewer of one or two results in a self-contained HTML file, with plots beside it",
    )
    v.add_argument("results", nargs="+", help="one or two result files (CSV or npz) of uvms run / engines")
    v.add_argument("--out", help="the HTML file (default: view.html next to the first result)")
    v.add_argument(
        "--scenario",
        nargs="+",
        help="the scenario file of each result, or a JSON record with its provenance (a sidecar, a sweep store's "
        "cases/<key>.json); default: from the result's provenance",
    )
    v.add_argument("--label", nargs="+", help="the label of each result (default: folder/file)")
    v.add_argument(
        "--rate",
        type=float,
        help="rows kept per second of simulated time (default: intervention.toml viewer_sample_rate)",
    )
    v.add_argument("--serve", action="store_true", help="serve the file on a local http.server and print its URL")
    v.add_argument("--port", type=int, default=8000, help="port of --serve (default 8000; 0: any free port)")
    v.add_argument("--screenshot", help="also write a PNG of the page in headless Chromium (at --time)")
    v.add_argument("--time", type=float, help="simulated time of --screenshot, s (default: the middle)")
    v.set_defaults(fn=cmd_view)


def cmd_view(args) -> int:
    paths = [Path(p) for p in args.results]
    if len(paths) > 2:
        raise UvmsFmuError(f"uvms view shows one or two results side by side, got {len(paths)}")
    if args.scenario and len(args.scenario) != len(paths):
        raise UvmsFmuError(f"--scenario: give one per result ({len(paths)}), got {len(args.scenario)}")
    if args.label and len(args.label) != len(paths):
        raise UvmsFmuError(f"--label: give one per result ({len(paths)}), got {len(args.label)}")
    out = Path(args.out) if args.out else paths[0].parent / "view.html"
    path, items = write_view(paths, out, labels=args.label, scenarios=args.scenario, rate=args.rate)
    for v in items:
        print(f"  {v.label}: {len(v.blocks['t'])} rows; " + "; ".join(v.notes))
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    if args.screenshot:
        png = screenshot(path, args.screenshot, args.time)
        print(f"wrote {png}")
    if args.serve:
        serve(path, args.port)
    return 0


def screenshot(html: Path, png: str | Path, t: float | None = None, width: int = 1400, height: int = 800) -> Path:
    """A PNG of the page ``html`` at simulated time ``t`` (default the middle) in headless Chromium."""
    from uvms_fmu.app.browser import Chromium

    with Chromium(width=width, height=height) as b:
        page = b.new_page()
        page.open(Path(html))
        page.wait_for("window.uvmsView && window.uvmsView.ready")
        page.evaluate(f"window.uvmsView.setTime({'null' if t is None else float(t)})")
        data = page.screenshot()
        if b.errors:
            raise UvmsFmuError(f"{html}: the page reported errors: {b.errors}")
    png = Path(png)
    png.write_bytes(data)
    return png


def serve(path: Path, port: int = 8000) -> None:
    """Serve ``path``'s folder on 127.0.0.1:``port`` until Ctrl-C."""
    import functools
    import http.server

    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(Path(path).parent.resolve()))
    try:
        httpd = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    except OSError as e:
        raise OutputPathError(f"--port {port}: cannot serve: {e.strerror}") from None
    with httpd:
        print(f"serving http://127.0.0.1:{httpd.server_address[1]}/{Path(path).name} (Ctrl-C stops)", flush=True)
        try:
            httpd.serve_forever()
        except KeyboardInterrupt:
            pass
