"""The scenario file format (scenarios/*.toml) and its checks.

A scenario file::

    [scenario]
    name = "8.3.2 downwards, moving"      # free text
    system = "uvms"                       # a package system by name (uvms, uvms_dp, uvms_armctl,
                                          # uvms_contact; built on demand), or a system file
                                          # relative to this file: a system TOML (docs/systems.md),
                                          # an SSD, an .ssp archive or an SSP folder
    thesis_section = "8.3.2"              # where the case comes from
    parameter_set = "default"             # or "thesis" (docs/parameters.md)
    stop_time = 60.0                      # s
    step = 0.01                           # macro (communication) step, s; or "auto": the
                                          # error-controlled step (uvms_fmu.cosim.adaptive) with
    # tolerance = 1e-5                    # its bound on roll, pitch and yaw over the run, rad;
                                          # results on the AUTO_OUTPUT_INTERVAL grid
    ordering = "gauss-seidel"             # master ordering (uvms_fmu.cosim.master.ORDERINGS)
    coupling = "interface-inertia+extrapolation"  # or "delayed", "interface-inertia",
                                          # "delayed+extrapolation", "iterated" (docs/coupling.md)
    start = "rest"                        # or "trim": the vehicle starts at the static attitude
                                          # equilibrium of the arm's start configuration
                                          # (uvms_fmu/physics/trim.py, docs/station_keeping.md)

    [trajectory]                          # prescribed joint motion (arm FMU mode 0)
    q_start_deg = [0, -60, 60, 0, -90, 0] # eq. 8.5
    q_end_deg = [0, 0, 0, 0, -90, 0]      # eq. 8.6
    t_start = 0.0                         # s
    duration = 10.0                       # s
    profile = "constant_rate"             # "hold" | "constant_rate" | "quintic"
                                          # (uvms_fmu.physics.modes.TRAJECTORY_PROFILE)

    [parameters]                          # physics overrides, keys of uvms_fmu/physics/data/*.toml
    "orion7r.drag_enabled" = false

    [fmu_parameters]                      # raw FMU parameter values, "instance.variable" (any
                                          # component of the system, the package's or not)
    "vehicle.n_substeps" = 2

Everything a scenario sets reaches the FMUs as parameter values of the SSP system, and the
monolithic reference is built from the same parameter set, so the two are comparable.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uvms_fmu.errors import ParameterError, ResourceLimitError, ScenarioError
from uvms_fmu.app import paths, signals, tomlfile
from uvms_fmu.app.components import settable_keys as scenario_settable_keys
from uvms_fmu.app.system import FMU_DIR, SYSTEM_DIR, SYSTEMS
from uvms_fmu.physics.modes import MANIPULATOR_COUPLING as _MC, WRENCH_EXTRAPOLATION as _WE
from uvms_fmu.physics.params import SCHEMA, ParameterSet, check_joint_range, load_parameters
from uvms_fmu.physics.trajectory import PROFILES, JointTrajectory
from uvms_fmu.cosim.master import ORDERINGS

#: the repository root (None for an installed package) and the package's scenarios (the
#: repository's scenarios/ or the installed copy: uvms_fmu.app.paths)
REPO, SCENARIO_DIR = paths.REPO, paths.SCENARIO_DIR
DEFAULT_SYSTEM = FMU_DIR / SYSTEMS["uvms"].ssd
#: the physics data files (their keys are 'file.name'; an 'instance.variable' is an FMU parameter)
PHYSICS_FILES = tuple(SCHEMA)
#: coupling variant -> (vehicle.coupling, vehicle.extrapolation, iterated); docs/coupling.md
COUPLINGS = {
    "delayed": (_MC.delayed_wrench.code, _WE.hold.code, False),
    "delayed+extrapolation": (_MC.delayed_wrench.code, _WE.linear.code, False),
    "interface-inertia": (_MC.interface_inertia.code, _WE.hold.code, False),
    "interface-inertia+extrapolation": (_MC.interface_inertia.code, _WE.arm_rate.code, False),
    "iterated": (_MC.delayed_wrench.code, _WE.previous_to_current.code, True),
}
DEFAULT_COUPLING = "interface-inertia+extrapolation"
#: the five thesis scenarios of ch. 8 (sections 8.1-8.3, the open-loop three-FMU system), by
#: name: ``scenarios/<name>.toml``; the benchmarks, the figure checks and the report run these
THESIS = (
    "8.1_stowed",
    "8.2.1_extended_still",
    "8.2.2_extended_moving",
    "8.3.1_downwards_still",
    "8.3.2_downwards_moving",
)
#: the sections of a scenario file (docs/scenarios: the format)
SECTIONS = ("scenario", "trajectory", "parameters", "fmu_parameters")
SCENARIO_KEYS = (
    "name",
    "system",
    "thesis_section",
    "parameter_set",
    "stop_time",
    "step",
    "ordering",
    "coupling",
    "current_ned",
    "start",
    "tolerance",
)
#: ``[scenario] start``: "rest" (level, at rest: the thesis cases) or "trim" (:func:`initial_attitude`)
STARTS = ("rest", "trim")
#: step = "auto": the output grid (s), the variables the tolerance bounds (rad) and its range
AUTO_OUTPUT_INTERVAL = 0.01
AUTO_VARS = (signals.EULER["roll"], signals.EULER["pitch"], signals.EULER["yaw"])
AUTO_SCALES = None
AUTO_TOLERANCE_RANGE = (0.0, 0.1)  # rad, exclusive .. inclusive: above 0.1 rad (5.7 deg) it bounds nothing useful
TRAJECTORY_KEYS = ("q_start_deg", "q_end_deg", "t_start", "duration", "profile")
#: a run of more macro steps is refused before it starts: at the measured ~0.65 ms of wall
#: time per step of the three UVMS FMUs (2-core machine, 2026-12-14) that is about 18 hours;
#: a 10 h run at 10 ms is 3.6e6 steps
MAX_STEPS = 10**8
#: relative round-off within which a step divides the stop time: |n*h - T| <= 1e-9*T
STEP_RTOL = 1e-9


def check_tolerance(tol, file, field: str) -> float:
    """The ``step = "auto"`` tolerance (rad) or :class:`ScenarioError` naming ``field``."""
    lo, hi = AUTO_TOLERANCE_RANGE
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or not lo < tol <= hi:
        raise ScenarioError(
            file,
            field,
            f'{tol!r} rad: the step = "auto" tolerance on roll, pitch and yaw must be a number in ({lo:g}, {hi:g}] rad',
        )
    return float(tol)


def check_step(stop_time: float, step: float, file, stop_field: str, step_field: str) -> int:
    """Number of macro steps ``n = round(T/h)``; :class:`ScenarioError` unless ``h`` is
    positive and finite and divides ``T`` within round-off (``|n*h - T| <= 1e-9*T``),
    :class:`ResourceLimitError` above :data:`MAX_STEPS` steps."""
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0:
        raise ScenarioError(
            file, step_field, f"{step!r} s: the macro step must be a positive, finite number of seconds"
        )
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise ScenarioError(file, stop_field, f"{stop_time!r} s must be positive and finite")
    if step > stop_time:
        raise ScenarioError(file, step_field, f"{step!r} s is longer than stop_time = {stop_time!r} s")
    ratio = stop_time / step
    if ratio > MAX_STEPS:
        raise ResourceLimitError(
            f"{file}: {stop_field} = {stop_time!r} s at a {step!r} s step ({step_field}) is "
            f"{ratio:.3g} macro steps, more than the limit of {MAX_STEPS:.0e} (about 18 h of wall time at 0.65 ms per step)"
        )
    n = int(round(ratio))
    if abs(n * step - stop_time) > STEP_RTOL * stop_time:
        raise ScenarioError(
            file,
            step_field,
            f"{step!r} s does not divide stop_time = {stop_time!r} s "
            f"({ratio:.6g} steps; |n*h - T| must be <= {STEP_RTOL:g}*T); choose e.g. "
            f"{stop_time / max(n, 1):.9g} s",
        )
    return n


@dataclass
class Scenario:
    name: str
    path: Path
    thesis_section: str
    parameter_set: str
    stop_time: float
    step: float
    ordering: str
    coupling: str
    trajectory: JointTrajectory
    system: Path
    parameters: dict[str, Any] = field(default_factory=dict)
    fmu_parameters: dict[str, Any] = field(default_factory=dict)
    start: str = "rest"
    #: step = "auto": the tolerance (rad; ``step`` is then the output grid)
    tolerance: float | None = None

    @property
    def slug(self) -> str:
        return self.path.stem

    def parameter_set_obj(self) -> ParameterSet:
        return load_parameters(self.parameter_set, overrides=self.parameters)


def _get(tbl: dict, key: str, kind, file: Path, section: str, default: Any = ...):
    if key not in tbl:
        if default is ...:
            raise ScenarioError(file, f"[{section}] {key}", "missing")
        return default
    v = tbl[key]
    if kind is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if not isinstance(v, kind):
        raise ScenarioError(file, f"[{section}] {key}", f"must be {kind.__name__}, got {v!r}")
    if kind is float and not math.isfinite(v):
        raise ScenarioError(file, f"[{section}] {key}", f"must be finite, got {v!r}")
    return v


def find_scenario(name: str | Path, directory: Path = SCENARIO_DIR) -> Path:
    """A scenario file by path, or by name in the package's scenarios (``8.1_stowed``,
    ``8.3.1_downwards_still_dp_none``: found in any subfolder, ``.toml`` optional);
    :class:`ScenarioError` when there is none or the name is ambiguous."""
    path = Path(name)
    if path.exists():
        return path
    for cand in (Path(directory) / path, Path(directory) / path.with_name(path.name + ".toml")):
        if cand.is_file():
            return cand
    if len(path.parts) == 1:
        stem = path.name[:-5] if path.name.endswith(".toml") else path.name
        hits = sorted(Path(directory).rglob(f"{stem}.toml"))
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise ScenarioError(path, "<file>", f"ambiguous name: {', '.join(str(h) for h in hits)}")
        names = [p.stem for p in Path(directory).rglob("*.toml")]
        close = difflib.get_close_matches(stem, names, n=1)
        if close:
            raise ScenarioError(path, "<file>", f"not found; did you mean {close[0]!r}?")
    raise ScenarioError(path, "<file>", "not found")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; errors are :class:`ScenarioError` naming file and field."""
    path = find_scenario(path)
    return scenario_from_raw(tomlfile.read(path, ScenarioError), path)


def scenario_from_raw(raw: dict, path: Path) -> Scenario:
    """Validate the parsed tables of a scenario file (``raw``, as :func:`tomllib.loads` gives
    them) as :func:`load_scenario` does; ``path`` names the file in errors and anchors relative
    system paths (a sweep builds each case this way, uvms_fmu.app.sweep)."""
    path = Path(path)
    tomlfile.check_sections(raw, SECTIONS, ScenarioError, path)
    s = raw.get("scenario")
    if not isinstance(s, dict):
        raise ScenarioError(path, "[scenario]", "missing")
    tomlfile.check_keys(s, SCENARIO_KEYS, ScenarioError, path, "scenario")
    stop = _get(s, "stop_time", float, path, "scenario")
    tolerance = None
    if s.get("step") == "auto":
        if "tolerance" not in s:
            raise ScenarioError(
                path,
                "[scenario] tolerance",
                'missing: step = "auto" needs a tolerance on roll, pitch and yaw, rad (e.g. 1e-5)',
            )
        tolerance = check_tolerance(s["tolerance"], path, "[scenario] tolerance")
        step = AUTO_OUTPUT_INTERVAL
    else:
        if "tolerance" in s:
            raise ScenarioError(path, "[scenario] tolerance", 'only with step = "auto"')
        step = _get(s, "step", float, path, "scenario")
    if not stop > 0:
        raise ScenarioError(path, "[scenario] stop_time", f"{stop} s must be > 0")
    if not 0 < step <= stop:
        raise ScenarioError(path, "[scenario] step", f"{step} s must be > 0 and <= stop_time")
    check_step(stop, step, path, "[scenario] stop_time", "[scenario] step")
    ordering = _get(s, "ordering", str, path, "scenario", "gauss-seidel")
    if ordering not in ORDERINGS:
        raise ScenarioError(path, "[scenario] ordering", f"{ordering!r} is not one of {', '.join(ORDERINGS)}")
    coupling = _get(s, "coupling", str, path, "scenario", DEFAULT_COUPLING)
    if coupling not in COUPLINGS:
        raise ScenarioError(path, "[scenario] coupling", f"{coupling!r} is not one of {', '.join(COUPLINGS)}")
    pset = _get(s, "parameter_set", str, path, "scenario", "default")
    start = _get(s, "start", str, path, "scenario", "rest")
    if start not in STARTS:
        raise ScenarioError(path, "[scenario] start", f"{start!r} is not one of {', '.join(STARTS)}")
    params = raw.get("parameters", {})
    if not isinstance(params, dict):
        raise ScenarioError(path, "[parameters]", "must be a table")
    settable = scenario_settable_keys()
    for k in params:
        if k not in settable:
            close = difflib.get_close_matches(k, settable, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ScenarioError(
                path,
                f"[parameters] {k}",
                f"does not reach the FMUs (built into the models); {hint}a scenario may set: {', '.join(settable)}",
            )
    if "current_ned" in s:  # [scenario] current_ned: shorthand for [parameters] environment.current_ned
        if "environment.current_ned" in params:
            raise ScenarioError(
                path, "[scenario] current_ned", "given twice: also [parameters] environment.current_ned"
            )
        params = {**params, "environment.current_ned": s["current_ned"]}
    try:
        ps = load_parameters(pset, overrides=params)
    except ParameterError as exc:
        raise ScenarioError(
            path, f"[parameters] {exc.key}" if exc.key in params else "[scenario] parameter_set", exc.reason
        ) from None
    t = raw.get("trajectory")
    if not isinstance(t, dict):
        raise ScenarioError(path, "[trajectory]", "missing")
    tomlfile.check_keys(t, TRAJECTORY_KEYS, ScenarioError, path, "trajectory")
    profile = _get(t, "profile", str, path, "trajectory", "hold")
    if profile not in PROFILES:
        raise ScenarioError(path, "[trajectory] profile", f"{profile!r} is not one of {', '.join(PROFILES)}")
    qs = []
    for key in ("q_start_deg", "q_end_deg"):
        if key == "q_end_deg" and profile == "hold" and key not in t:
            qs.append(qs[0])
            continue
        v = t.get(key)
        if not (
            isinstance(v, list)
            and len(v) == 6
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ):
            raise ScenarioError(path, f"[trajectory] {key}", f"must be a list of 6 joint angles in deg, got {v!r}")
        q = np.radians(np.asarray(v, float))
        try:
            check_joint_range(
                q, np.radians(ps["orion7r.joint_lower_deg"]), np.radians(ps["orion7r.joint_upper_deg"]), key
            )
        except ParameterError as exc:
            raise ScenarioError(path, f"[trajectory] {key}", exc.reason) from None
        qs.append(q)
    t_start = _get(t, "t_start", float, path, "trajectory", 0.0)
    duration = _get(t, "duration", float, path, "trajectory", 0.0)
    if profile != "hold" and not duration > 0:
        raise ScenarioError(path, "[trajectory] duration", f"{duration} s must be > 0 for profile {profile!r}")
    if t_start < 0:
        raise ScenarioError(path, "[trajectory] t_start", f"{t_start} s must be >= 0")
    fmu_params = raw.get("fmu_parameters", {})
    if not isinstance(fmu_params, dict):
        raise ScenarioError(path, "[fmu_parameters]", "must be a table")
    for k in fmu_params:
        if "." not in k or not k.split(".", 1)[0].isidentifier():
            raise ScenarioError(path, f"[fmu_parameters] {k}", "must be 'instance.variable', e.g. 'vehicle.n_substeps'")
        if start == "trim" and k == "vehicle.euler_0":
            raise ScenarioError(path, f"[fmu_parameters] {k}", 'given twice: start = "trim" sets the initial attitude')
    system = resolve_system(_get(s, "system", str, path, "scenario", "uvms"), path, "[scenario] system")
    return Scenario(
        system=system,
        name=_get(s, "name", str, path, "scenario", path.stem),
        path=path,
        thesis_section=_get(s, "thesis_section", str, path, "scenario", ""),
        parameter_set=pset,
        stop_time=stop,
        step=step,
        ordering=ordering,
        coupling=coupling,
        trajectory=JointTrajectory(qs[0], qs[1], t_start, duration, profile),
        parameters=params,
        fmu_parameters=fmu_params,
        start=start,
        tolerance=tolerance,
    )


def parse_assignment(text: str, option: str = "--param") -> tuple[str, Any]:
    """``'KEY=VALUE'`` -> ``(KEY, value)``, the value read as a TOML value (a number,
    ``true``/``false``, a list such as ``[0.1, 0, 0]``); :class:`ScenarioError` naming the
    option otherwise."""
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        raise ScenarioError(
            "<command line>",
            f"{option} {text!r}",
            "expected KEY=VALUE, e.g. orion7r.mass_air=60 or environment.current_ned=[0.2,0,0] or vehicle.n_substeps=2",
        )
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        raise ScenarioError(
            "<command line>",
            f"{option} {key}",
            f"value {value!r} is not a number, true/false or a list of numbers such as [0.2, 0, 0]",
        ) from None


def with_overrides(
    scn: Scenario,
    *,
    stop_time: float | None = None,
    parameter_set: str | None = None,
    params: dict[str, Any] | None = None,
    option: str = "--param",
    system: str | None = None,
) -> Scenario:
    """A copy of ``scn`` with the command line's overrides, checked as the scenario file's
    keys are: ``stop_time`` (s; the step must divide it), ``parameter_set``, and ``params``,
    each either a physics key a scenario may set (``[parameters]``, e.g. ``orion7r.mass_air``,
    :func:`uvms_fmu.app.components.settable_keys`) or a raw FMU parameter
    ``instance.variable`` (``[fmu_parameters]``, e.g. ``vehicle.n_substeps``). Errors are
    :class:`ScenarioError` naming the option, the key and the value with its unit. ``system``
    replaces the scenario's system (:func:`resolve_system`, relative to the current folder)."""
    import dataclasses

    from uvms_fmu.physics.params import PARAMETER_SETS

    changes: dict[str, Any] = {}
    if system is not None:  # a package system by name, or a file relative to the current folder
        changes["system"] = resolve_system(str(system), Path.cwd() / "<command line>", "--system")
    if stop_time is not None:
        check_step(stop_time, scn.step, scn.path, "--stop-time", "[scenario] step")
        changes["stop_time"] = float(stop_time)
    pset = scn.parameter_set
    if parameter_set is not None:
        if parameter_set not in PARAMETER_SETS:
            raise ScenarioError(scn.path, "--set", f"{parameter_set!r} is not one of {', '.join(PARAMETER_SETS)}")
        changes["parameter_set"] = pset = parameter_set
    physics, raw = dict(scn.parameters), dict(scn.fmu_parameters)
    settable = scenario_settable_keys()
    for key, value in (params or {}).items():
        if key in settable:
            physics[key] = value
        elif "." in key and key.split(".", 1)[0].isidentifier() and key.split(".", 1)[0] not in PHYSICS_FILES:
            raw[key] = value  # an FMU parameter 'instance.variable', checked against the system at run time
        else:
            close = difflib.get_close_matches(key, list(settable), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ScenarioError(
                scn.path,
                f"{option} {key}",
                f"not a parameter a scenario may set; {hint}physics keys: "
                f"{', '.join(settable)}; or an FMU parameter 'instance.variable' of a component of the system",
            )
    if params:
        try:
            load_parameters(pset, overrides=physics)
        except ParameterError as exc:
            if exc.key in params:
                unit = load_parameters(pset).entries[exc.key].unit
                raise ScenarioError(
                    scn.path, f"{option} {exc.key}", f"{exc.reason}{f' ({unit})' if unit else ''}"
                ) from None
            raise ScenarioError(scn.path, "--set", f"{exc.key}: {exc.reason}") from None
        changes["parameters"], changes["fmu_parameters"] = physics, raw
    elif parameter_set is not None:
        try:
            load_parameters(pset, overrides=physics)
        except ParameterError as exc:
            raise ScenarioError(scn.path, "--set", f"{exc.key}: {exc.reason}") from None
    return dataclasses.replace(scn, **changes) if changes else scn


def resolve_system(value: str, file, field: str) -> Path:
    """The system file a scenario names: a package system by name (``"uvms"``, ``"uvms_dp"``,
    ...: its SSD beside the package's FMUs, built on demand), or a path to a system TOML
    (docs/systems.md), an SSD, an ``.ssp`` archive or an SSP folder, relative to the scenario
    file; :class:`ScenarioError` naming ``field`` when it does not exist."""
    if value in SYSTEMS:
        return (FMU_DIR / SYSTEMS[value].ssd).resolve()
    p = Path(value)
    if not p.is_absolute():
        p = (Path(file).parent / p).resolve()
    if package_system(p) is not None:
        return p  # a package system file: built on demand
    if not p.exists():
        raise ScenarioError(
            file,
            field,
            f"system file {p} not found; name a package system ({', '.join(SYSTEMS)}) or a path relative "
            "to the scenario file",
        )
    return p


def package_system(path: Path) -> str | None:
    """The package system whose file ``path`` is (SSD, archive or folder beside the package's
    FMUs, or its system TOML), else None."""
    path = Path(path).resolve()
    if path.parent == SYSTEM_DIR.resolve() and path.stem in SYSTEMS:
        return path.stem
    if path.parent != FMU_DIR.resolve():
        return None
    return next((k for k, d in SYSTEMS.items() if path.name in (d.ssd, d.ssp, d.ssp_folder)), None)


def list_scenarios(directory: Path = SCENARIO_DIR) -> list[Path]:
    return sorted(Path(directory).glob("*.toml"))
