"""Scenarios: data files of a co-simulation run (scenarios/*.toml), their runner and reference.

The concerns, one module each:

* :mod:`.file`: the scenario file format (documented there) and its checks, the command
  line's overrides (:func:`with_overrides`), the system a scenario names;
* :mod:`.connectors`: the system's FMUs against what the scenario asks of them (model
  descriptions, SSD connectors, ``--record`` patterns);
* :mod:`.params`: scenario -> FMU parameters, through each component's record;
* :mod:`.runner`: the run's decisions (:func:`decide`) and :func:`run`, with the stepping
  order and the default record lists derived from the records;
* :mod:`.reference`: the monolithic reference of the same scenario;
* :mod:`.summary`: the summary row of a result.

Everything is importable from here (``from uvms_fmu.app.scenario import load_scenario, run``).
"""

from uvms_fmu.errors import ScenarioError
from uvms_fmu.app.scenario.file import (
    AUTO_OUTPUT_INTERVAL,
    AUTO_SCALES,
    AUTO_TOLERANCE_RANGE,
    AUTO_VARS,
    COUPLINGS,
    DEFAULT_COUPLING,
    DEFAULT_SYSTEM,
    MAX_STEPS,
    PHYSICS_FILES,
    REPO,
    SCENARIO_DIR,
    SCENARIO_KEYS,
    STARTS,
    STEP_RTOL,
    THESIS,
    TRAJECTORY_KEYS,
    Scenario,
    check_step,
    check_tolerance,
    find_scenario,
    list_scenarios,
    load_scenario,
    package_system,
    parse_assignment,
    resolve_system,
    scenario_from_raw,
    with_overrides,
)
from uvms_fmu.app.scenario.connectors import check_connectors, expand_record, model_description
from uvms_fmu.app.scenario.params import QUANTITIES, fmu_parameters, initial_attitude, quantities
from uvms_fmu.app.scenario.runner import (
    ITERATION_VARS,
    RECORD,
    SUMMARY_RECORD,
    RunDecisions,
    decide,
    default_iteration,
    default_record,
    feedthrough,
    run,
)
from uvms_fmu.app.scenario.reference import reference
from uvms_fmu.app.scenario.summary import summary_row

__all__ = [n for n in dir() if not n.startswith("__")]
