"""Metrics of one co-simulation run, for sweeps (``uvms sweep``, :mod:`uvms_fmu.app.sweep`): the
registry :data:`METRICS` (name -> function, unit, description, what it records, which component
it needs). The spec's ``metrics``, ``uvms sweep --help`` and docs/workspace_maps.md draw from it.

A metric is ``fn(res, ctx) -> float`` over the master's structured result (``time`` and the
recorded columns). Definitions:

* steady values: the mean over the last ``steady_window`` seconds of the run (the spec's
  ``[sweep] steady_window``); ``*_spread_deg`` is max - min over the same window, which tells
  whether the run had settled (a steady value with a large spread is not steady);
* peaks: the largest absolute value over the whole run;
* the wrench at the mount: ``coupling.tau_manipulator`` (the arm's wrench on the vehicle, body
  frame, at the vehicle's origin; docs/coupling.md), force norm of X, Y, Z and moment norm of
  K, M, N;
* thrust (DP system only): the allocated thruster forces ``dp.thruster_force`` (N); the
  saturation margin ``f_max - max_t max_i |f_i|`` with ``f_max`` = ``minerva2.thruster_max_force``
  of the case's parameter set (N), also as a fraction of ``f_max``;
* DP errors: :func:`uvms_fmu.app.station_keeping.metrics` (reference pose minus pose);
* ``stable``: 1 when the run completed with every recorded value finite and the peak roll and
  pitch below ``stable_bound_deg`` (the spec's ``[sweep] stable_bound_deg``), else 0 (a failed
  run is recorded as failed, with ``stable`` = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from uvms_fmu.app import station_keeping as sk

from uvms_fmu.app import signals

EULER = signals.EULER.names
WRENCH = signals.TAU_MANIPULATOR.names
POS = signals.POSITION.names
THRUST = signals.THRUSTER_FORCE.names
SATURATED = signals.THRUSTER_SATURATED.names
EE = signals.EE_POSITION.names


@dataclass
class Context:
    """What a metric needs besides the result: the analysis settings of the spec and the case's
    thruster rating; ``cache`` holds values shared by several metrics of one run."""

    steady_window: float  # s
    stable_bound_deg: float  # deg
    thruster_max_force: float  # N
    cache: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Metric:
    fn: Callable
    unit: str
    description: str
    record: tuple[str, ...]  # variables the run must record
    needs: tuple[str, ...] = ()  # components the system must have


def _window(res, ctx: Context):
    t = np.asarray(res["time"], float)
    return t >= t[-1] - ctx.steady_window * (1 + 1e-12)


def _deg(res, name):
    return np.degrees(np.asarray(res[name], float))


def _steady(name):
    return lambda res, ctx: float(np.mean(_deg(res, name)[_window(res, ctx)]))


def _spread(name):
    def fn(res, ctx):
        x = _deg(res, name)[_window(res, ctx)]
        return float(x.max() - x.min())

    return fn


def _peak(name):
    return lambda res, ctx: float(np.abs(_deg(res, name)).max())


def _norm_peak(cols):
    return lambda res, ctx: float(np.linalg.norm(np.column_stack([res[c] for c in cols]), axis=1).max())


def _thrust(res):
    return np.abs(np.column_stack([res[c] for c in THRUST]))


def _sk(key):
    def fn(res, ctx):
        if "station_keeping" not in ctx.cache:
            ctx.cache["station_keeping"] = sk.metrics(res)
        return float(ctx.cache["station_keeping"][key])

    return fn


def _stable(res, ctx):
    finite = all(np.all(np.isfinite(np.asarray(res[n], float))) for n in res.dtype.names)
    peak = max(float(np.abs(_deg(res, n)).max()) for n in EULER[:2])
    return float(finite and peak < ctx.stable_bound_deg)


def _max_drift(res, ctx):
    p = np.column_stack([res[c] for c in POS])
    return float(np.linalg.norm(p - p[0], axis=1).max())


def _mean_thrust(res, ctx):
    t = np.asarray(res["time"], float)
    f = _thrust(res).mean(axis=1)
    return float(np.sum(f[:-1] * np.diff(t)) / (t[-1] - t[0]))  # zero-order hold, as station_keeping


DP = (signals.DP,)
METRICS: dict[str, Metric] = {
    "steady_roll_deg": Metric(_steady(EULER[0]), "deg", "mean roll over the last steady_window s", EULER),
    "steady_pitch_deg": Metric(_steady(EULER[1]), "deg", "mean pitch over the last steady_window s", EULER),
    "steady_roll_spread_deg": Metric(
        _spread(EULER[0]), "deg", "max - min of roll over the last steady_window s (settled?)", EULER
    ),
    "steady_pitch_spread_deg": Metric(
        _spread(EULER[1]), "deg", "max - min of pitch over the last steady_window s (settled?)", EULER
    ),
    "peak_roll_deg": Metric(_peak(EULER[0]), "deg", "largest |roll| over the run", EULER),
    "peak_pitch_deg": Metric(_peak(EULER[1]), "deg", "largest |pitch| over the run", EULER),
    "peak_mount_force_N": Metric(
        _norm_peak(WRENCH[:3]),
        "N",
        "largest |(X, Y, Z)| of the arm's wrench at the mount (coupling.tau_manipulator)",
        WRENCH,
    ),
    "peak_mount_moment_Nm": Metric(
        _norm_peak(WRENCH[3:]),
        "N.m",
        "largest |(K, M, N)| of the arm's wrench at the mount (coupling.tau_manipulator)",
        WRENCH,
    ),
    "max_drift_m": Metric(_max_drift, "m", "largest distance of the vehicle from its start position", POS),
    "reach_m": Metric(
        lambda res, ctx: float(np.linalg.norm([res[c][0] for c in EE])),
        "m",
        "distance from the arm's base (frame 0) to the end effector at t = 0",
        EE,
    ),
    "peak_thrust_N": Metric(
        lambda res, ctx: float(_thrust(res).max()), "N", "largest |f_i| of the allocated thruster forces", THRUST, DP
    ),
    "mean_thrust_N": Metric(_mean_thrust, "N", "time mean of the thrusters' mean |f_i|", THRUST, DP),
    "thrust_margin_N": Metric(
        lambda res, ctx: float(ctx.thruster_max_force - _thrust(res).max()),
        "N",
        "saturation margin f_max - max |f_i| (f_max = minerva2.thruster_max_force)",
        THRUST,
        DP,
    ),
    "thrust_margin_frac": Metric(
        lambda res, ctx: float(1.0 - _thrust(res).max() / ctx.thruster_max_force),
        "1",
        "saturation margin as a fraction of f_max",
        THRUST,
        DP,
    ),
    "time_saturated_s": Metric(
        _sk("time_saturated_s"), "s", "time with at least one thruster at its bound", tuple(sk.RECORD_SK), DP
    ),
    "max_position_error_m": Metric(
        _sk("max_position_error_m"), "m", "largest DP position error (norm)", tuple(sk.RECORD_SK), DP
    ),
    "rms_position_error_m": Metric(
        _sk("rms_position_error_m"), "m", "RMS DP position error (norm)", tuple(sk.RECORD_SK), DP
    ),
    "max_attitude_error_deg": Metric(
        _sk("max_attitude_error_deg"),
        "deg",
        "largest DP attitude error (norm of roll, pitch, yaw errors)",
        tuple(sk.RECORD_SK),
        DP,
    ),
    "rms_attitude_error_deg": Metric(
        _sk("rms_attitude_error_deg"), "deg", "RMS DP attitude error", tuple(sk.RECORD_SK), DP
    ),
    "stable": Metric(
        _stable, "1", "1 if the run completed, finite, with peak roll and pitch below stable_bound_deg", EULER
    ),
}


def record_for(names) -> list[str]:
    """The variables the run must record for the metrics ``names``."""
    out: list[str] = []
    for n in names:
        out += METRICS[n].record
    return list(dict.fromkeys(out))


def compute(names, res, ctx: Context) -> dict[str, float]:
    return {n: METRICS[n].fn(res, ctx) for n in names}


def help_text() -> str:
    return "; ".join(f"{n} ({m.unit}{', DP system' if m.needs else ''})" for n, m in METRICS.items())


def markdown_table() -> str:
    rows = ["| metric | unit | needs | definition |", "|---|---|---|---|"]
    rows += [f"| `{n}` | {m.unit} | {', '.join(m.needs) or '-'} | {m.description} |" for n, m in METRICS.items()]
    return "\n".join(rows)
