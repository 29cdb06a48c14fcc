"""Station-keeping results of the DP scenarios (scenarios/dp/, docs/station_keeping.md): the
per-run figures of issue 10 item 6 from a master result of the four-FMU system.

Errors are the vehicle's pose minus the controller's reference pose ``dp.reference_pose`` (the
start pose while holding; the reference model's trajectory in a manoeuvre), angles wrapped to
[-pi, pi). Position error: Euclidean norm (m); attitude error: norm of the roll, pitch, yaw
errors (rad, reported in deg). Thrust: the allocated forces ``dp.thruster_force`` (N).
Saturated time: total time with at least one thruster at its bound, and the longest such
interval (s). Energy: the thrusters' mechanical work on the vehicle, ``int |(T f) . nu| dt``
(J; the thesis gives no propeller data, so no electrical power), and the thrust effort
``int sum_i |f_i| dt`` (N s).
"""
from __future__ import annotations

import numpy as np

NED = ("north", "east", "down")
RPY = ("roll", "pitch", "yaw")
DOF = ("u", "v", "w", "p", "q", "r")
GEN = ("X", "Y", "Z", "K", "M", "N")
#: what a DP run must record for :func:`metrics`
RECORD_SK = ([f"vehicle.position_ned.{c}" for c in NED] + [f"vehicle.euler.{c}" for c in RPY]
             + [f"vehicle.nu.{c}" for c in DOF] + [f"dp.thruster_force[{i}]" for i in range(1, 8)]
             + [f"dp.thruster_saturated[{i}]" for i in range(1, 8)] + [f"dp.tau_achieved.{c}" for c in GEN]
             + [f"dp.reference_pose.{c}" for c in NED + RPY] + [f"coupling.tau_manipulator.{c}" for c in GEN]
             + [f"dp.tau_feedforward.{c}" for c in GEN])


def _wrap(a):
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def metrics(res) -> dict[str, float]:
    """The figures of the module docstring from a structured result array (columns
    :data:`RECORD_SK` and ``time``)."""
    t = np.asarray(res["time"], float)
    dt = np.diff(t)
    pos = np.column_stack([res[f"vehicle.position_ned.{c}"] for c in NED])
    ang = np.column_stack([res[f"vehicle.euler.{c}"] for c in RPY])
    ref = np.column_stack([res[f"dp.reference_pose.{c}"] for c in NED + RPY])
    ep = pos - ref[:, :3]
    ea = _wrap(ang - ref[:, 3:])
    f = np.column_stack([res[f"dp.thruster_force[{i}]"] for i in range(1, 8)])
    sat = np.column_stack([res[f"dp.thruster_saturated[{i}]"] for i in range(1, 8)]).any(axis=1)
    tau = np.column_stack([res[f"dp.tau_achieved.{c}"] for c in GEN])
    nu = np.column_stack([res[f"vehicle.nu.{c}"] for c in DOF])
    npos, nang = np.linalg.norm(ep, axis=1), np.linalg.norm(ea, axis=1)
    # a sample holds over the interval that follows it (zero-order hold)
    run, longest = 0.0, 0.0
    for s, d in zip(sat[:-1], dt):
        run = run + d if s else 0.0
        longest = max(longest, run)
    power = np.abs(np.einsum("ij,ij->i", tau, nu))
    mean = lambda x: float(np.sum(x[:-1] * dt) / (t[-1] - t[0]))
    return {
        "max_position_error_m": float(npos.max()),
        "rms_position_error_m": float(np.sqrt(mean(npos**2))),
        "max_depth_error_m": float(np.abs(ep[:, 2]).max()),
        "max_attitude_error_deg": float(np.degrees(nang.max())),
        "rms_attitude_error_deg": float(np.degrees(np.sqrt(mean(nang**2)))),
        "max_roll_error_deg": float(np.degrees(np.abs(ea[:, 0]).max())),
        "max_pitch_error_deg": float(np.degrees(np.abs(ea[:, 1]).max())),
        "max_yaw_error_deg": float(np.degrees(np.abs(ea[:, 2]).max())),
        "peak_thrust_N": float(np.abs(f).max()),
        "peak_thrust_per_thruster_N": np.abs(f).max(axis=0).tolist(),
        "time_saturated_s": float(np.sum(dt[sat[:-1]])),
        "longest_saturated_s": float(longest),
        "energy_J": float(np.sum(power[:-1] * dt)),
        "thrust_effort_Ns": float(np.sum(np.abs(f).sum(axis=1)[:-1] * dt)),
    }


def run_metrics(scn, system=None, **kw) -> tuple[dict, np.ndarray]:
    """Run a DP scenario with the project's master and return ``(metrics, result)``."""
    from uvms_fmu.app import scenario as sc

    res = sc.run(scn, system=system, progress=False, record=RECORD_SK + list(sc.RECORD), **kw)
    return metrics(res), res


__all__ = ["RECORD_SK", "metrics", "run_metrics"]
