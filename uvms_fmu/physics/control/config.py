"""``control/data/dp.toml``: loading and validation (same table format as ``uvms_fmu/data``:
every entry ``value``, ``unit``, ``source``; a broken entry raises
:class:`uvms_fmu.errors.ParameterError` naming the key and the file)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.params import Entry, read_toml, read_entry

DP_FILE = Path(__file__).resolve().parent / "data" / "dp.toml"


def _pos(a):
    if np.any(a <= 0):
        raise ValueError(f"must be > 0, got {a.tolist()}")


def _nonneg(a):
    if np.any(a < 0):
        raise ValueError(f"must be >= 0, got {a.tolist()}")


def _flag(a):
    if np.any((a != 0) & (a != 1)):
        raise ValueError(f"must be 0 or 1, got {a.tolist()}")


def _fraction(a):
    if np.any(a <= 0) or np.any(a > 1):
        raise ValueError(f"must be in (0, 1], got {a.tolist()}")


_BOOL = "bool"

SCHEMA: dict[str, tuple[tuple[int, ...], Any]] = {
    "sample_period": ((), _pos),
    "omega_n": ((6,), _pos),
    "zeta": ((6,), _pos),
    "ki_ratio": ((), _nonneg),
    "restoring_compensation": ((6,), _flag),
    "integral_limit_fraction": ((), _fraction),
    "conditional_integration": ((), _BOOL),
    "reference_feedforward": ((), _BOOL),
    "reference_omega": ((6,), _pos),
    "reference_zeta": ((6,), _pos),
    "reference_velocity_max": ((6,), _pos),
    "reference_acceleration_max": ((6,), _pos),
    "reference_substep_ratio": ((), _pos),
    "allocation_wrench_weight": ((6,), _pos),
    "allocation_thrust_weight": ((7,), _pos),
    "allocation_regularisation": ((), _pos),
    "allocation_saturation_tolerance": ((), _nonneg),
    "allocation_max_iterations": ((), _pos),
    "thruster_time_constant": ((), _nonneg),
    "thruster_rate_limit": ((), _pos),
    "observer_gain": ((6,), _pos),
    "time_tolerance": ((), _nonneg),
    "pitch_singularity_margin": ((), _fraction),
}


def _check(key: str, raw: Any, origin: str) -> Any:
    shape, rule = SCHEMA[key]
    if rule is _BOOL:
        if not isinstance(raw, (bool, np.bool_)):
            raise ParameterError(f"dp.{key}", origin, f"must be true or false, got {raw!r}")
        return bool(raw)
    try:
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"dp.{key}", origin, f"must be numeric with shape {shape}, got {raw!r}") from None
    if arr.shape != shape:
        raise ParameterError(f"dp.{key}", origin, f"must have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"dp.{key}", origin, f"must be finite, got {arr.tolist()}")
    try:
        rule(arr)
    except ValueError as exc:
        raise ParameterError(f"dp.{key}", origin, str(exc)) from None
    return float(arr) if shape == () else arr


def load_dp_parameters(path: Path | None = None, overrides: Mapping[str, Any] | None = None) -> dict[str, Entry]:
    """Entries of ``dp.toml`` keyed by name (``"omega_n"``, ...), validated; ``overrides``
    ``{name: value}`` replace values (validated the same way, source 'override')."""
    path = Path(path) if path else DP_FILE
    raw = read_toml(path)
    out: dict[str, Entry] = {}
    for key in SCHEMA:
        if key not in raw:
            raise ParameterError(f"dp.{key}", str(path), "missing")
        value, unit, source = read_entry(path, f"dp.{key}", raw[key])
        out[key] = Entry(_check(key, value, str(path)), unit, source, str(path))
    extra = set(raw) - set(SCHEMA)
    if extra:
        raise ParameterError(f"dp.{sorted(extra)[0]}", str(path), "unknown parameter")
    for key, value in (overrides or {}).items():
        if key not in out:
            raise ParameterError(f"dp.{key}", "override", f"unknown parameter; known: {', '.join(sorted(out))}")
        old = out[key]
        out[key] = Entry(_check(key, value, "override"), old.unit, f"override (was: {old.source})", "override")
    return out


__all__ = ["DP_FILE", "SCHEMA", "load_dp_parameters"]
