"""Running a scenario with the project's master: the system loaded, its components' records,
the stepping order and default record lists derived from them, the step strategy chosen."""

from __future__ import annotations

import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path

from uvms_fmu.errors import ScenarioError, SystemFileError
from uvms_fmu.app import signals
from uvms_fmu.app.scenario.file import (
    AUTO_OUTPUT_INTERVAL,
    AUTO_SCALES,
    AUTO_VARS,
    COUPLINGS,
    Scenario,
    check_step,
    check_tolerance,
)
from uvms_fmu.app.scenario.connectors import _scalar_names, check_connectors, expand_record, model_description
from uvms_fmu.app.scenario.params import fmu_parameters
from uvms_fmu.app.scenario.file import package_system
from uvms_fmu.app.components import records_of, stepping_order
from uvms_fmu.cosim.stale import temp_dir


def default_iteration():
    """IterationOptions of the ``iterated`` coupling (see ITERATION_VARS)."""
    from uvms_fmu.cosim.master import IterationOptions

    return IterationOptions(rel_tol=1e-8, abs_tol=1e-6, max_iter=30, vars=tuple(ITERATION_VARS), hold="end")


#: exchanged variables checked by the iterated coupling (base acceleration and wrench); the
#: default tolerance is 1e-6 (m/s2, rad/s2, N, N m) + 1e-8 relative, above the round-off
#: (~1e-9 N m) at which the fixed point stagnates
ITERATION_VARS = signals.BASE_ACCELERATION + signals.TAU_MANIPULATOR


def default_record(spec, records, system_file) -> list[str]:
    """The columns a run records by default: each component's record list (vectors whole),
    components in the package's record order (fmus/components.toml), then those of other
    records and, for components without a record, none (name them with ``record``)."""
    from uvms_fmu.app.components import package_components

    pkg = list(package_components())
    comps = sorted(
        (c for c in spec.components if records.get(c) is not None),
        key=lambda c: (pkg.index(c) if c in pkg else len(pkg), list(spec.components).index(c)),
    )
    cache: dict = {}
    out: list[str] = []
    for c in comps:
        for entry in records[c].record:
            inst, var = entry.split(".", 1) if "." in entry else (c, entry)
            if inst not in spec.components:
                continue  # another component's variable, recorded when that component is there
            names = _scalar_names(cache, spec.fmu_path(inst), var, inst, system_file)
            if not names:
                raise SystemFileError(
                    records[c].record_file, "[component] record", f"{inst} has no variable {var!r} to record"
                )
            out += [f"{inst}.{n}" for n in names]
    return list(dict.fromkeys(out))


#: the default record of the thesis system (vehicle position and attitude, the arm's joints,
#: torques and end effector, the mount's power and wrench): what the response plot shows
RECORD = (
    signals.POSITION
    + signals.EULER
    + signals.Q
    + signals.QD
    + signals.TAU
    + signals.EE_POSITION
    + [signals.MOUNT_POWER]
    + signals.TAU_MANIPULATOR  # the response plot's wrench panels
)
#: columns the summary table and the response plot need; always recorded by the command line
SUMMARY_RECORD = signals.POSITION + signals.EULER + signals.Q


@dataclass(frozen=True)
class RunDecisions:
    """What a run of a scenario will do, decided once from the scenario and the overrides
    (:func:`decide`; ``uvms run`` prints it): stop time (s), the output step (s; the macro step,
    or the output grid of the error-controlled step), whether the step is error-controlled and
    its tolerance (rad), the coupling variant, the master ordering (the iterated coupling is a
    repeated Jacobi step) and whether the step is iterated."""

    stop_time: float
    output_step: float
    auto: bool
    tolerance: float | None
    coupling: str
    ordering: str
    iterated: bool


def decide(
    scn: Scenario,
    *,
    step: float | str | None = None,
    stop_time: float | None = None,
    coupling: str | None = None,
    ordering: str | None = None,
    tolerance: float | None = None,
    option_names: dict[str, str] | None = None,
) -> RunDecisions:
    """The :class:`RunDecisions` of a run; every value checked as the scenario file's are
    (:class:`ScenarioError` naming the option, ``option_names`` maps ``step``, ``stop_time``,
    ``tolerance``, ``coupling`` to the caller's names, e.g. ``--step``)."""
    names = {"step": "step", "stop_time": "stop_time", "tolerance": "tolerance", "coupling": "coupling"}
    names.update(option_names or {})
    T = stop_time if stop_time is not None else scn.stop_time
    auto = step == "auto" or (step is None and scn.tolerance is not None)
    tol = None
    if auto:
        tol = tolerance if tolerance is not None else scn.tolerance
        if tol is None:
            raise ScenarioError(
                scn.path,
                names["tolerance"],
                'missing: step = "auto" needs a tolerance on roll, pitch and yaw, rad (e.g. 1e-5)',
            )
        tol = check_tolerance(tol, scn.path, names["tolerance"] if tolerance is not None else "[scenario] tolerance")
        h = AUTO_OUTPUT_INTERVAL
    elif tolerance is not None:
        raise ScenarioError(scn.path, names["tolerance"], 'only with step = "auto"')
    else:
        h = step if step is not None else scn.step
    if step is not None and not auto:
        step_field = names["step"]
    elif stop_time is not None:
        step_field = f"{names['stop_time']} (with [scenario] step)"
    else:
        step_field = "[scenario] step"
    check_step(T, h, scn.path, names["stop_time"] if stop_time is not None else "[scenario] stop_time", step_field)
    coupling = coupling or scn.coupling
    if coupling not in COUPLINGS:
        raise ScenarioError(scn.path, names["coupling"], f"{coupling!r} is not one of {', '.join(COUPLINGS)}")
    iterated = COUPLINGS[coupling][2]
    if iterated and auto:
        raise ScenarioError(
            scn.path,
            names["coupling"],
            f'{coupling!r} (an iterated step) cannot be combined with step = "auto" (why: docs/coupling.md)',
        )
    order = "jacobi" if iterated else (ordering or scn.ordering)
    return RunDecisions(T, float(h), auto, tol, coupling, order, iterated)


def feedthrough(mds) -> dict[str, bool]:
    """instance -> whether any output of its FMU depends directly on an input (ModelStructure;
    no dependency list = all inputs, FMI 2.0 section 2.2.8)."""
    out = {}
    for inst, md in mds.items():
        has_inputs = any(v.causality == "input" for v in md.modelVariables)
        out[inst] = any((u.dependencies is None and has_inputs) or bool(u.dependencies) for u in md.outputs)
    return out


def run(
    scn: Scenario,
    system: Path | None = None,
    step: float | None = None,
    ordering: str | None = None,
    progress: bool | None = None,
    output_csv: Path | None = None,
    stop_time: float | None = None,
    coupling: str | None = None,
    iterate=None,
    record=None,
    record_connections: bool = True,
    sink=None,
    record_every: int = 1,
    interrupt=None,
    ensure_fmus: bool = True,
    tolerance: float | None = None,
    **master_kw,
):
    """Co-simulate a scenario with the project's master; returns the master's structured array
    (or ``sink``, a :class:`uvms_fmu.cosim.results.ResultWriter`, when given: results streamed).

    ``system`` replaces the scenario's system file (an SSD, .ssp archive or folder, a system
    TOML), or is the :class:`~uvms_fmu.cosim.ssp.SystemSpec` to run (a sweep's worker: the FMUs
    the client shipped, :mod:`uvms_fmu.app.sweep.ship`);
    ``coupling`` the scenario's coupling variant (:data:`COUPLINGS`); ``iterate`` the
    :class:`~uvms_fmu.cosim.master.IterationOptions` of the iterated variant. ``step`` and
    ``stop_time`` replace the scenario's (``None``: the scenario's; a given value is checked
    as the file's are, :func:`check_step`). ``record``: qualified names to record (default
    :func:`default_record`: each component's record list); ``record_connections``, ``sink``, ``record_every``, ``interrupt``: see
    :meth:`uvms_fmu.cosim.master.Master.run`. ``ensure_fmus=False``: do not (re)build the
    project's FMUs when stale (a sweep's workers: the client builds them once). ``step='auto'``
    (or the scenario's ``step = "auto"`` when ``step`` is None): the error-controlled step with
    ``tolerance`` (rad, default the scenario's) on :data:`AUTO_VARS`, rows every
    :data:`AUTO_OUTPUT_INTERVAL`. An ``.ssp`` archive is extracted into a temporary folder
    removed afterwards."""
    from uvms_fmu.errors import SystemDefinitionError
    from uvms_fmu.cosim.master import simulate
    from uvms_fmu.app.system import FMU_DIR, ensure_built, load_system

    from uvms_fmu.cosim.ssp import SystemSpec

    given = system if isinstance(system, SystemSpec) else None
    system = scn.system if given is not None or not system else Path(system)
    d = decide(scn, step=step, stop_time=stop_time, coupling=coupling, ordering=ordering, tolerance=tolerance)
    T, h, auto = d.stop_time, d.output_step, d.auto
    if given is None and ensure_fmus and (package_system(system) is not None or system.suffix == ".toml"):
        ensure_built(FMU_DIR)  # a system TOML may name the package's components
    extract = None
    if given is None and system.is_file() and zipfile.is_zipfile(system):
        extract = Path(temp_dir("ssp"))
    try:
        spec = given if given is not None else load_system(system, FMU_DIR, extract_dir=extract)
        source = getattr(spec, "source_file", system)
        check_connectors(spec, source)
        mds = {i: model_description(spec.fmu_path(i), i, source) for i in spec.components}
        records = records_of(spec, {i: md.coSimulation.modelIdentifier for i, md in mds.items()})
        if not any("trajectory.mode" in r.scenario_inputs for r in records.values() if r is not None):
            raise ScenarioError(
                source,
                f"component {signals.ARM!r}",
                "missing: no component of the system takes the scenario's [trajectory] (the package's arm "
                f"FMU does, as instance {signals.ARM!r})",
            )
        params = fmu_parameters(scn, spec, d.coupling, records)
        record = default_record(spec, records, source) if record is None else expand_record(spec, record, source)
        if d.iterated:
            iterate = iterate or default_iteration()
        if auto:
            from uvms_fmu.cosim.adaptive import AdaptiveStep

            master_kw["adaptive"] = AdaptiveStep(
                tolerance=d.tolerance,
                vars=tuple(AUTO_VARS),
                output_interval=h,
                scales=None if AUTO_SCALES is None else tuple(x if x else 1.0 / T for x in AUTO_SCALES),
                breakpoints=tuple(scn.trajectory.breakpoints),  # the arm's kinks: steps land on them
            )
        order = stepping_order(list(spec.components), records, spec.connections, feedthrough(mds))
        try:
            return simulate(
                spec,
                stop_time=T,
                step="auto" if auto else h,
                ordering=d.ordering,
                iterate=iterate,
                record=record,
                record_connections=record_connections,
                progress=progress,
                parameter_overrides=params,
                output_csv=output_csv,
                order=order,
                sink=sink,
                record_every=record_every,
                interrupt=interrupt,
                **master_kw,
            )
        except SystemDefinitionError as e:
            if str(e).startswith("parameter override"):
                raise ScenarioError(scn.path, "[fmu_parameters]", str(e)) from None
            raise SystemFileError(source, "system", str(e)) from None
    finally:
        if extract is not None:
            shutil.rmtree(extract, ignore_errors=True)
