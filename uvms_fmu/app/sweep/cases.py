"""The cases of a sweep: sampling (grid, random, Latin hypercube), the sweep values applied to the
base scenario's tables, each case validated and keyed by its identity (:mod:`.identity`), and a
case written out as a scenario file."""

from __future__ import annotations

import copy
import functools
import itertools
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from uvms_fmu.boundary import JOINTS
from uvms_fmu.errors import ScenarioError, UvmsFmuError
from uvms_fmu.app import scenario as sc
from uvms_fmu.app import sweep_metrics as sm
from uvms_fmu.app.sweep import identity as idn
from uvms_fmu.app.sweep.spec import DERIVED, Spec, _err, _fields_of, _number, _parse_key


def _plain(v):
    """A TOML/JSON-able value (numpy scalars to Python)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    return v


def _base_vector(raw, section, name, pset, base=None):
    tbl = raw.get(section, {})
    if name in tbl:
        return list(tbl[name]) if isinstance(tbl[name], list) else tbl[name]
    if section == "parameters":
        from uvms_fmu.physics.params import load_parameters

        return np.asarray(load_parameters(pset)[name], float).tolist()
    if section == "trajectory" and name == "q_end_deg" and "q_start_deg" in tbl:
        return list(tbl["q_start_deg"])
    if section == "fmu_parameters" and base is not None:
        return _fmu_start_vector(str(base), *name.split(".", 1))
    return None


@functools.lru_cache(maxsize=64)
def _fmu_start_vector(base: str, inst: str, var: str):
    """Start values of an FMU vector parameter ``inst.var`` (its scalars ``var[i]`` or
    ``var.<component>``) in the base scenario's system, or ``None``."""
    from uvms_fmu.app.system import FMU_DIR, ensure_built, load_system

    scn = sc.load_scenario(base)
    if scn.system.parent == FMU_DIR:
        ensure_built(FMU_DIR)
    spec = load_system(scn.system)
    if inst not in spec.components:
        return None
    md = sc.model_description(spec.fmu_path(inst), inst, scn.system)
    vals = [v.start for v in md.modelVariables if v.name.startswith(var + "[") or v.name.startswith(var + ".")]
    return [float(x) for x in vals] if vals and all(x is not None for x in vals) else None


def _set(raw, spec_path, where, section, name, index, value, base=None):
    tbl = raw.setdefault(section, {})
    if index is None:
        tbl[name] = value
        return
    pset = raw.get("scenario", {}).get("parameter_set", "default")
    try:
        vec = _base_vector(raw, section, name, pset, base)
    except UvmsFmuError as e:
        raise _err(spec_path, where, str(e)) from None
    except KeyError:
        vec = None  # an unknown physics key: the loader names it below
        tbl[name] = value
        return
    if not isinstance(vec, list):
        raise _err(
            spec_path,
            where,
            f"{section}.{name} is not a vector in the base scenario; set the whole vector in [fixed] first",
        )
    if index >= len(vec):
        raise _err(
            spec_path,
            where,
            f"index {index} is out of range: {section}.{name} has {len(vec)} elements (0..{len(vec) - 1})",
        )
    vec = list(vec)
    vec[index] = value
    tbl[name] = vec


def apply_values(spec: Spec, values: dict[str, Any], where_of: dict[str, str]) -> dict:
    """The base scenario's tables with ``values`` ({sweep key: value}) set."""
    raw = copy.deepcopy(spec.base_raw)
    derived = {}
    for key, v in values.items():
        kind, section, name, index = _parse_key(spec.path, where_of[key], key)
        if kind == "derived":
            derived[key] = v
        else:
            _set(raw, spec.path, where_of[key], section, name, index, _plain(v), spec.base)
    traj = raw.setdefault("trajectory", {})
    for key, v in derived.items():
        if not _number(v):
            raise _err(spec.path, where_of[key], f"{v!r} {DERIVED[key][0]}: must be a number")
        if key.startswith("joint."):
            i = JOINTS.index(key[len("joint.") : -len("_deg")])
            hold = traj.get("profile", "hold") == "hold"
            for name in ("q_start_deg",) + (("q_end_deg",) if hold and "q_end_deg" in traj else ()):
                if name not in traj:
                    raise _err(spec.path, where_of[key], f"the base scenario has no [trajectory] {name}")
                traj[name] = list(traj[name])
                traj[name][i] = float(v)
    pset = raw.get("scenario", {}).get("parameter_set", "default")
    params = raw.setdefault("parameters", {})
    if "current.speed" in derived or "current.direction_deg" in derived:
        from uvms_fmu.physics.params import load_parameters

        scn_tbl = raw.get("scenario", {})
        cur = (
            scn_tbl.pop("current_ned", None)
            or params.get("environment.current_ned")
            or load_parameters(pset)["environment.current_ned"]
        )
        cur = [float(x) for x in cur]
        speed = float(derived.get("current.speed", math.hypot(cur[0], cur[1])))
        d = (
            math.radians(derived["current.direction_deg"])
            if "current.direction_deg" in derived
            else math.atan2(cur[1], cur[0])
        )
        params["environment.current_ned"] = [speed * math.cos(d), speed * math.sin(d), cur[2]]
    if "payload.mass_kg" in derived:
        from uvms_fmu.physics.params import load_parameters

        m = float(derived["payload.mass_kg"])
        if m < 0:
            raise _err(spec.path, where_of["payload.mass_kg"], f"{m!r} kg: a payload mass must be >= 0")
        try:
            ps = load_parameters(pset, overrides={k: v for k, v in params.items() if k.startswith("orion7r.")})
        except UvmsFmuError as e:
            raise _err(spec.path, where_of["payload.mass_kg"], str(e)) from None
        for k in ("orion7r.gripper_mass", "orion7r.mass_air", "orion7r.mass_water"):
            params[k] = float(ps[k]) + m
    if not params:
        raw.pop("parameters")
    return raw


# ------------------------------------------------------------------------------ cases
def _samples(block: dict, n: int, rng, lhs: bool) -> list[dict]:
    keys = list(block)
    if lhs:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(keys), seed=rng).random(n)
    else:
        u = rng.random((n, len(keys)))
    out = []
    for row in u:
        d = {}
        for k, x in zip(keys, row):
            b = block[k]
            if "choices" in b:
                d[k] = b["choices"][min(int(x * len(b["choices"])), len(b["choices"]) - 1)]
            else:
                d[k] = float(b["low"] + x * (b["high"] - b["low"]))
        out.append(d)
    return out


def case_values(spec: Spec) -> list[dict]:
    """The swept values of every case, in order (grid x random x Latin hypercube)."""
    rng = np.random.default_rng(spec.seed)
    grid = [dict(zip(spec.grid, combo)) for combo in itertools.product(*spec.grid.values())] if spec.grid else [{}]
    rnd = _samples(spec.random, spec.random_n, rng, False) if spec.random else [{}]
    lhs = _samples(spec.lhs, spec.lhs_n, rng, True) if spec.lhs else [{}]
    return [{**g, **r, **h} for g, r, h in itertools.product(grid, rnd, lhs)]


def build_cases(spec: Spec, check_fmu_parameters: bool = True) -> list[dict]:
    """Every case of the spec as a task description (validated: a bad value is a
    :class:`ScenarioError` naming the spec, the key and the value), keyed by its identity
    (:mod:`.identity`). Builds the package's FMUs first when a case's system is one of the
    package's (they are hashed). Every case's FMU parameters are resolved, for its identity,
    so ``check_fmu_parameters`` no longer changes anything (kept for callers)."""
    where_of = {k: f"[fixed] {k}" for k in spec.fixed}
    for sec, block in (("grid", spec.grid), ("random", spec.random), ("lhs", spec.lhs)):
        where_of.update({k: f"[{sec}] {k}" for k in block})
    fspec_cache: dict = {}
    cases = []
    for i, values in enumerate(case_values(spec)):
        allv = {**spec.fixed, **values}
        raw = apply_values(spec, allv, where_of)
        shown = ", ".join(f"{k} = {_plain(v)!r}" for k, v in values.items()) or "the base case"
        try:
            scn = sc.scenario_from_raw(raw, spec.base)
            if scn.system not in fspec_cache:
                fspec_cache[scn.system] = _system(scn.system)
            ssd, digests = fspec_cache[scn.system]
            fmu_params = sc.fmu_parameters(scn, ssd)
        except ScenarioError as e:
            keys = [k for k in list(values) + list(spec.fixed) if e.field in _fields_of(k)] or list(values) + list(
                spec.fixed
            )
            joint = re.search(r"joint (\d+) angle", e.problem)  # check_joint_range names the joint, 1-based
            if joint and 1 <= int(joint.group(1)) <= len(JOINTS):
                j = int(joint.group(1)) - 1
                keys = [k for k in keys if k == f"joint.{JOINTS[j]}_deg" or k.endswith(f"[{j}]")] or keys
            where = where_of[keys[0]] if keys else "[sweep] scenario"
            raise _err(
                spec.path, where, f"case {i} ({shown}): {e.field}: {e.problem} (base scenario {spec.base.name})"
            ) from None
        except KeyError as e:  # a component the scenario needs is not in the system
            raise _err(
                spec.path, "[sweep] scenario", f"case {i} ({shown}): the system {scn.system} has no component {e}"
            ) from None
        ps = scn.parameter_set_obj()
        analysis = {
            "metrics": spec.metrics,
            "record": sm.record_for(spec.metrics),
            "steady_window": spec.steady_window,
            "stable_bound_deg": spec.stable_bound_deg,
            "thruster_max_force": float(np.max(ps["minerva2.thruster_max_force"])),
        }
        key = idn.case_key(idn.identity(raw, scn, ps, fmu_params, digests, analysis))
        cases.append(
            {
                "index": i,
                "key": key,
                "values": {k: _plain(v) for k, v in values.items()},
                "raw": raw,
                "base": str(spec.base),
                "metrics": spec.metrics,
                "steady_window": spec.steady_window,
                "stable_bound_deg": spec.stable_bound_deg,
                "thruster_max_force": analysis["thruster_max_force"],
                "system_sha256": digests[0],
                "fmus": digests[1],
                "package_system": _package_system(scn.system),
                "system": str(scn.system),  # the client's file: what ship.py sends (a label on a worker)
                "spec": str(Path(spec.path).resolve()),  # for the case's provenance (not its key)
                "applied": {k: _plain(v) for k, v in allv.items()},
            }
        )
    return cases


def _package_system(system: Path) -> str | None:
    """The file name of a system of the package's own (``fmus/``), which a worker takes from its
    own install (:func:`uvms_fmu.app.sweep.runner.run_case`); ``None`` for any other system."""
    from uvms_fmu.app.system import FMU_DIR

    return system.name if system.resolve().parent == FMU_DIR.resolve() else None


def _system(system: Path):
    """The system read for the FMU parameters, and its digests; the package's FMUs built first."""
    from uvms_fmu.app.system import FMU_DIR, ensure_built, load_system

    if system.parent == FMU_DIR:
        ensure_built(FMU_DIR)  # the FMUs are hashed: they must be current
    return load_system(system), idn.system_digests(system)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def write_case_file(case: dict, path: Path) -> Path:
    """The case as a scenario file (``uvms run`` runs it): the system path made absolute.
    Written by hand (four flat tables of numbers, strings, booleans and lists; the standard
    library reads TOML but does not write it)."""
    raw = copy.deepcopy(case["raw"])
    scn = sc.scenario_from_raw(raw, Path(case["base"]))
    raw["scenario"]["system"] = str(scn.system)
    lines = [f"# case {case['index']} of a sweep (key {case['key']}): {case['values']}"]
    for sec in ("scenario", "trajectory", "parameters", "fmu_parameters"):
        if raw.get(sec):
            lines.append(f"[{sec}]")
            lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in raw[sec].items()]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
