"""Parameter sweeps on Dask (``uvms sweep SPEC.toml``; docs/workspace_maps.md): many co-simulations
of one base scenario, each through the FMUs in a Dask worker process with its own FMU
instances, summarised by the metrics of :mod:`uvms_fmu.app.sweep_metrics` into one table.

One module per concern, each importing only those above it:

* :mod:`.spec`: the spec file's grammar and its checks (:func:`load_spec`; the format is in its
  docstring), the sweep keys (:data:`KEY_FORMS`, :data:`DERIVED`);
* :mod:`.identity`: what decides a case's result, hashed into its key (the FMUs and the system
  file the case loads, by content; its resolved inputs; the analysis settings);
* :mod:`.cases`: sampling (grid, random, Latin hypercube), the values applied to the base
  scenario, the cases validated and keyed (:func:`build_cases`), a case as a scenario file;
* :mod:`.store`: the per-case records ``<out>/<name>/cases/<key>.json`` (:class:`Store`);
* :mod:`.ship`: what travels to the workers (the systems' FMUs and descriptors, by content
  digest, once per worker host, through the scheduler): the workers need only the installed package;
* :mod:`.tables`: the table from the store, Parquet/CSV (:func:`read_table`), its heat maps;
* :mod:`.runner`: one case in a worker (:func:`run_case`), the sweep on Dask with resume
  (:func:`run_sweep`), the dry run (:func:`check_sweep`).

``uvms sweep`` and ``uvms sweep-map`` call :func:`run_sweep` / :func:`check_sweep` and
:func:`draw_map`, as a Python caller does.
"""

from uvms_fmu.app.sweep.spec import (
    DEFAULT_STABLE_BOUND_DEG,
    DEFAULT_STEADY_FRACTION,
    DERIVED,
    JOINTS,
    KEY_FORMS,
    Spec,
    load_spec,
    re_safe,
)
from uvms_fmu.app.sweep.identity import case_key, fmu_digest, system_digests
from uvms_fmu.app.sweep.cases import apply_values, build_cases, case_values, write_case_file
from uvms_fmu.app.sweep.store import Store
from uvms_fmu.app.sweep.tables import draw_map, read_table, table, write_table
from uvms_fmu.app.sweep.runner import (
    ALLOWED_FAILURES,
    SCHEDULER_CONFIG,
    WORKER_CONFIG,
    WORKER_SATURATION,
    SweepResult,
    check_sweep,
    run_case,
    run_sweep,
)

__all__ = [
    "ALLOWED_FAILURES",
    "DEFAULT_STABLE_BOUND_DEG",
    "DEFAULT_STEADY_FRACTION",
    "DERIVED",
    "JOINTS",
    "KEY_FORMS",
    "SCHEDULER_CONFIG",
    "WORKER_CONFIG",
    "WORKER_SATURATION",
    "Spec",
    "Store",
    "SweepResult",
    "apply_values",
    "build_cases",
    "case_key",
    "case_values",
    "check_sweep",
    "draw_map",
    "fmu_digest",
    "load_spec",
    "re_safe",
    "read_table",
    "run_case",
    "run_sweep",
    "system_digests",
    "table",
    "write_case_file",
    "write_table",
]
