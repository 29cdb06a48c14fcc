"""The sweep spec file (``scenarios/sweeps/*.toml``) and its checks; docs/workspace_maps.md.

A sweep spec::

    [sweep]
    name = "workspace_open_loop"          # folder and table name (default: the file's stem)
    scenario = "8.3.1_downwards_still"    # base scenario: a file relative to this one, or a
                                          # package scenario by name
    metrics = ["steady_pitch_deg", "peak_mount_moment_Nm", "stable"]   # sweep_metrics.METRICS
    steady_window = 10.0                  # s: steady values are means over the last 10 s
    stable_bound_deg = 30.0               # deg: peak roll/pitch above it is 'not stable'
    seed = 2019                           # random and Latin-hypercube samples

    [fixed]                               # set in every case
    "scenario.stop_time" = 40.0
    "scenario.step" = 0.02

    [grid]                                # full factorial: a list, or {start, stop, num}
    "joint.shoulder_pitch_deg" = [-60, -30, 0]
    "joint.elbow_pitch_deg" = {start = 0, stop = 120, num = 5}

    [random]                              # n independent samples: {low, high} or {choices}
    n = 10
    "current.speed" = {low = 0.0, high = 0.5}

    [lhs]                                 # n Latin-hypercube samples (scipy.stats.qmc): {low, high}
    n = 10
    "fmu_parameters.dp.ki_ratio" = {low = 0.05, high = 0.2}

    [[map]]                               # heat maps drawn after the sweep (uvms_fmu.app.maps)
    x = "joint.shoulder_pitch_deg"
    y = "joint.elbow_pitch_deg"
    color = "steady_pitch_deg"

The cases are the product of the grid with the random samples and the Latin-hypercube samples
(each block optional; :mod:`.cases`). A sweep parameter is a key of the scenario file
(:data:`KEY_FORMS`): ``scenario.<key>``, ``trajectory.<key>``, ``parameters.<physics key>``,
``fmu_parameters.<instance>.<variable>``, each with an optional ``[i]`` for one element of a
vector, or a derived key of :data:`DERIVED`. An error names the spec file, the key and the value.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from uvms_fmu.boundary import JOINTS
from uvms_fmu.errors import ScenarioError
from uvms_fmu.app import scenario as sc, tomlfile
from uvms_fmu.app import sweep_metrics as sm

SPEC_SECTIONS = ("sweep", "fixed", "grid", "random", "lhs", "map")
SWEEP_KEYS = ("name", "scenario", "metrics", "steady_window", "stable_bound_deg", "seed")
MAP_KEYS = ("x", "y", "color", "title")
KEY_FORMS = (
    "scenario.<key>",
    "trajectory.<key>[i]",
    "parameters.<physics key>[i]",
    "fmu_parameters.<instance>.<variable>[i]",
)
#: derived sweep keys -> (unit, what they set)
DERIVED = {
    **{
        f"joint.{j}_deg": ("deg", f"trajectory q_start_deg[{i}] (and q_end_deg[{i}] when the profile is 'hold')")
        for i, j in enumerate(JOINTS)
    },
    "current.speed": (
        "m/s",
        "the horizontal speed of environment.current_ned (direction kept or current.direction_deg)",
    ),
    "current.direction_deg": (
        "deg",
        "the direction environment.current_ned flows toward, from north, clockwise (speed kept or current.speed)",
    ),
    "payload.mass_kg": (
        "kg",
        "a payload in the gripper: added to orion7r.gripper_mass, mass_air and mass_water "
        "(assumption: negligible volume, as the rated-payload case of uvms_fmu/app/study.py)",
    ),
}
#: analysis defaults: steady values over the last quarter of the run; a peak roll or pitch above
#: 30 deg is far outside anything the thesis's cases show (< 6 deg, ch. 8) and means the run went wrong
DEFAULT_STEADY_FRACTION = 0.25
DEFAULT_STABLE_BOUND_DEG = 30.0


@dataclasses.dataclass
class Spec:
    path: Path
    name: str
    base: Path  # the base scenario file
    base_raw: dict  # its parsed tables
    metrics: list[str]
    steady_window: float  # s
    stable_bound_deg: float
    seed: int
    fixed: dict[str, Any]
    grid: dict[str, list]
    random: dict[str, dict]
    random_n: int
    lhs: dict[str, dict]
    lhs_n: int
    maps: list[dict]

    @property
    def swept(self) -> list[str]:
        return list(self.grid) + list(self.random) + list(self.lhs)


def _err(spec_path, where, problem):
    return ScenarioError(spec_path, where, problem)


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _grid_values(path, key, v) -> list:
    where = f"[grid] {key}"
    if isinstance(v, list):
        if not v:
            raise _err(path, where, "empty list of values")
        return v
    if isinstance(v, dict):
        unknown = set(v) - {"start", "stop", "num"}
        if (
            unknown
            or not all(_number(v.get(k)) for k in ("start", "stop"))
            or not isinstance(v.get("num"), int)
            or v["num"] < 1
        ):
            raise _err(
                path,
                where,
                f"{v!r}: a grid is a list of values or {{start = a, stop = b, num = n}} (n >= 1, inclusive)",
            )
        return [float(x) for x in np.linspace(v["start"], v["stop"], v["num"])]
    raise _err(path, where, f"{v!r}: a grid is a list of values or {{start = a, stop = b, num = n}}")


def _sample_block(path, raw, section, allow_choices):
    tbl = raw.get(section, {})
    if not isinstance(tbl, dict):
        raise _err(path, f"[{section}]", "must be a table")
    if not tbl:
        return {}, 0
    n = tbl.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise _err(path, f"[{section}] n", f"{n!r}: the number of samples must be a whole number >= 1")
    out = {}
    for key, v in tbl.items():
        if key == "n":
            continue
        where = f"[{section}] {key}"
        if isinstance(v, dict) and set(v) == {"low", "high"} and _number(v["low"]) and _number(v["high"]):
            if not (math.isfinite(v["low"]) and math.isfinite(v["high"]) and v["low"] < v["high"]):
                raise _err(path, where, f"{v!r}: low < high, both finite")
            out[key] = {"low": float(v["low"]), "high": float(v["high"])}
        elif (
            allow_choices
            and isinstance(v, dict)
            and set(v) == {"choices"}
            and isinstance(v["choices"], list)
            and v["choices"]
        ):
            out[key] = {"choices": v["choices"]}
        else:
            forms = "{low = a, high = b}" + (" or {choices = [...]}" if allow_choices else "")
            raise _err(path, where, f"{v!r}: a sampled parameter is {forms}")
    if not out:
        raise _err(path, f"[{section}]", "n is given but no parameter")
    return out, n


def find_spec(name: str | Path) -> Path:
    """A sweep spec by path, or by name among the package's (``scenarios/sweeps/``, in a checkout or
    an installed package: ``workspace_open_loop``, ``.toml`` optional); the path as given otherwise."""
    from uvms_fmu.app.paths import SWEEP_DIR

    path = Path(name)
    if path.exists() or len(path.parts) != 1:
        return path
    for cand in (SWEEP_DIR / path.name, SWEEP_DIR / f"{path.name}.toml"):
        if cand.is_file():
            return cand
    return path


def load_spec(path: str | Path) -> Spec:
    """Read a sweep spec (a file, or a package spec by name: :func:`find_spec`);
    :class:`ScenarioError` naming the spec file and the key."""
    path = find_spec(path)
    raw = tomlfile.read(path, _err, sections=SPEC_SECTIONS)
    s = raw.get("sweep")
    if not isinstance(s, dict):
        raise _err(path, "[sweep]", "missing")
    tomlfile.check_keys(s, SWEEP_KEYS, _err, path, "sweep")
    if not isinstance(s.get("scenario"), str):
        raise _err(path, "[sweep] scenario", "missing: the base scenario (a file relative to the spec, or a name)")
    base = (path.parent / s["scenario"]).resolve()
    if not base.is_file():  # a package scenario by name ("8.3.1_downwards_still_dp_none")
        try:
            base = sc.find_scenario(s["scenario"]).resolve()
        except sc.ScenarioError as e:
            raise _err(
                path,
                "[sweep] scenario",
                f"base scenario {s['scenario']!r} is neither a file relative to the spec nor a package scenario: {e.problem}",
            ) from None
    base_scn = sc.load_scenario(base)  # the base itself must be a valid scenario
    base_raw = tomllib.loads(base.read_text(encoding="utf-8"))
    metrics = s.get("metrics")
    if not (isinstance(metrics, list) and metrics and all(isinstance(m, str) for m in metrics)):
        raise _err(path, "[sweep] metrics", f"{metrics!r}: a list of metric names (known: {', '.join(sm.METRICS)})")
    for m in metrics:
        if m not in sm.METRICS:
            raise _err(path, "[sweep] metrics", f"{m!r}: {tomlfile.did_you_mean(m, sm.METRICS)}")
    stop = float(base_raw["scenario"]["stop_time"])
    fixed = raw.get("fixed", {})
    if not isinstance(fixed, dict):
        raise _err(path, "[fixed]", "must be a table")
    stop_from = f"the base scenario's [scenario] stop_time, {base}"
    if "scenario.stop_time" in fixed:
        v = fixed["scenario.stop_time"]
        if not (_number(v) and math.isfinite(v) and v > 0):
            raise _err(path, "[fixed] scenario.stop_time", f"{v!r} s: must be a positive, finite number of seconds")
        stop, stop_from = float(v), "[fixed] scenario.stop_time"
    window = s.get("steady_window", DEFAULT_STEADY_FRACTION * stop)
    if not _number(window) or not (0 < window <= stop):
        raise _err(
            path,
            "[sweep] steady_window",
            f"{window!r} s: must be > 0 and <= the stop time ({stop:g} s, {stop_from})",
        )
    bound = s.get("stable_bound_deg", DEFAULT_STABLE_BOUND_DEG)
    if not _number(bound) or not bound > 0:
        raise _err(path, "[sweep] stable_bound_deg", f"{bound!r} deg: must be > 0")
    seed = s.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _err(path, "[sweep] seed", f"{seed!r}: a whole number >= 0")
    gt = raw.get("grid", {})
    if not isinstance(gt, dict):
        raise _err(path, "[grid]", "must be a table")
    grid = {k: _grid_values(path, k, v) for k, v in gt.items()}
    rnd, rn = _sample_block(path, raw, "random", True)
    lhs, ln = _sample_block(path, raw, "lhs", False)
    seen: dict[str, str] = {}
    for sec, keys in (("fixed", fixed), ("grid", grid), ("random", rnd), ("lhs", lhs)):
        for k in keys:
            if k in seen:
                raise _err(path, f"[{sec}] {k}", f"also set in [{seen[k]}]")
            seen[k] = sec
            _parse_key(path, f"[{sec}] {k}", k)
    maps = raw.get("map", [])
    if not isinstance(maps, list):
        raise _err(path, "[[map]]", "must be an array of tables ([[map]])")
    columns = set(seen) | set(metrics)
    for i, m in enumerate(maps):
        where = f"[[map]] #{i + 1}"
        if (
            not isinstance(m, dict)
            or any(k not in MAP_KEYS for k in m)
            or not all(isinstance(m.get(k), str) for k in ("x", "y", "color"))
        ):
            raise _err(
                path, where, f"{m!r}: needs x, y, color (names of swept parameters or metrics) and optionally title"
            )
        for k in ("x", "y", "color"):
            if m[k] not in columns:
                raise _err(
                    path,
                    f"{where} {k}",
                    f"{m[k]!r} is not a swept parameter or metric of this spec; {tomlfile.did_you_mean(m[k], sorted(columns))}",
                )
    spec = Spec(
        path=path,
        name=s.get("name", path.stem),
        base=base,
        base_raw=base_raw,
        metrics=metrics,
        steady_window=float(window),
        stable_bound_deg=float(bound),
        seed=seed,
        fixed=fixed,
        grid=grid,
        random=rnd,
        random_n=rn,
        lhs=lhs,
        lhs_n=ln,
        maps=maps,
    )
    needs = {c for m in metrics for c in sm.METRICS[m].needs}
    if needs:
        from uvms_fmu.app.system import FMU_DIR, ensure_built, load_system

        if base_scn.system.parent == FMU_DIR:
            ensure_built(FMU_DIR)
        comps = load_system(base_scn.system).components
        for m in metrics:
            missing = [c for c in sm.METRICS[m].needs if c not in comps]
            if missing:
                raise _err(
                    path,
                    "[sweep] metrics",
                    f"{m!r} needs the {'/'.join(missing)} component, which the base scenario's system "
                    f'{base_scn.system.name} does not have (a DP metric needs system = "uvms_dp")',
                )
    if not re_safe(spec.name):
        raise _err(path, "[sweep] name", f"{spec.name!r}: letters, digits, '.', '_' and '-' only (it names a folder)")
    return spec


def re_safe(name: str) -> bool:
    return bool(name) and all(c.isalnum() or c in "._-" for c in name)


# ------------------------------------------------------------------------------ keys
def _parse_key(spec_path, where, key: str):
    """``(kind, section, name, index)`` of a sweep key; :class:`ScenarioError` if malformed."""
    if key in DERIVED:
        return ("derived", None, key, None)
    index = None
    name = key
    if key.endswith("]") and "[" in key:
        name, _, idx = key[:-1].rpartition("[")
        if not idx.isdigit():
            raise _err(spec_path, where, f"{key!r}: the index in [...] must be a whole number >= 0")
        index = int(idx)
    section, _, rest = name.partition(".")
    if section == "scenario" and rest in sc.SCENARIO_KEYS and rest != "name" and index is None:
        return ("plain", section, rest, None)
    if section == "trajectory" and rest in sc.TRAJECTORY_KEYS:
        return ("plain", section, rest, index)
    if section == "parameters" and rest:
        return ("plain", section, rest, index)
    if section == "fmu_parameters" and "." in rest:
        return ("plain", section, rest, index)
    known = (
        [f"scenario.{k}" for k in sc.SCENARIO_KEYS if k != "name"]
        + [f"trajectory.{k}" for k in sc.TRAJECTORY_KEYS]
        + list(DERIVED)
    )
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise _err(
        spec_path,
        where,
        f"{key!r} is not a sweep key; {hint}a key is one of {', '.join(KEY_FORMS)} or {', '.join(DERIVED)}",
    )


def _fields_of(key: str) -> tuple[str, ...]:
    """The scenario fields (as :class:`ScenarioError` names them) a sweep key sets."""
    if key.startswith("joint."):
        return ("[trajectory] q_start_deg", "[trajectory] q_end_deg")
    if key.startswith("current."):
        return ("[parameters] environment.current_ned", "[scenario] current_ned")
    if key == "payload.mass_kg":
        return tuple(f"[parameters] orion7r.{k}" for k in ("gripper_mass", "mass_air", "mass_water"))
    section, _, name = key.split("[")[0].partition(".")
    return (f"[{section}] {name}",)
