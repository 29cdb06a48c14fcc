"""``control/data/dp.toml``: loading and validation (same table format as ``uvms_fmu/data``:
every entry ``value``, ``unit``, ``source``; a broken entry raises
:class:`uvms_fmu.errors.ParameterError` naming the key and the file)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.params import Entry, boolean, check_value, load_table, nonnegative, positive

DP_FILE = Path(__file__).resolve().parent / "data" / "dp.toml"


_pos, _nonneg, _BOOL = positive, nonnegative, boolean


def _flag(a):
    if np.any((a != 0) & (a != 1)):
        raise ValueError(f"must be 0 or 1, got {a.tolist()}")


def _fraction(a):
    if np.any(a <= 0) or np.any(a > 1):
        raise ValueError(f"must be in (0, 1], got {a.tolist()}")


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
    return check_value(f"dp.{key}", raw, origin, *SCHEMA[key])


def load_dp_parameters(path: Path | None = None, overrides: Mapping[str, Any] | None = None) -> dict[str, Entry]:
    """Entries of ``dp.toml`` keyed by name (``"omega_n"``, ...), validated; ``overrides``
    ``{name: value}`` replace values (validated the same way, source 'override')."""
    path = Path(path) if path else DP_FILE
    out = load_table(path, "dp", SCHEMA)
    for key, value in (overrides or {}).items():
        if key not in out:
            raise ParameterError(f"dp.{key}", "override", f"unknown parameter; known: {', '.join(sorted(out))}")
        old = out[key]
        out[key] = Entry(_check(key, value, "override"), old.unit, f"override (was: {old.source})", "override")
    return out


__all__ = ["DP_FILE", "SCHEMA", "load_dp_parameters"]
