"""Plots of a scenario run, laid out like the thesis's Figures 8.1-8.5: (a) displacement,
(b) orientation, (c) joint angles, with the monolithic reference dashed when given."""
from __future__ import annotations

from pathlib import Path

import numpy as np

JOINTS = ("base_yaw", "shoulder_pitch", "elbow_pitch", "forearm_roll", "wrist_pitch", "wrist_roll")


def response_figure(res, title: str, path: Path, ref=None) -> Path:
    """Write a three-panel PNG of a master result (structured array) to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = res["time"]
    dp = "dp.thruster_force[1]" in (res.dtype.names or ())   # the four-FMU system: two more panels
    fig, axes = plt.subplots(5 if dp else 3, 1, figsize=(8, 15 if dp else 9), sharex=True)
    ax = axes[0]
    for c, lab in zip(("north", "east", "down"), ("x (surge, north)", "y (sway, east)", "z (heave, down)")):
        line, = ax.plot(t, res[f"vehicle.position_ned.{c}"], label=lab)
        if ref is not None:
            ax.plot(ref.t, ref.p_n[:, ("north", "east", "down").index(c)], "--", color=line.get_color(), lw=1)
    ax.set_ylabel("displacement [m]")
    ax.set_title("(a) displacement of CO, NED")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    eul = ref.euler if ref is not None else None
    for i, a in enumerate(("roll", "pitch", "yaw")):
        line, = ax.plot(t, res[f"vehicle.euler.{a}"], label=a)
        if eul is not None:
            ax.plot(ref.t, eul[:, i], "--", color=line.get_color(), lw=1)
    ax.set_ylabel("orientation [rad]")
    ax.set_title("(b) orientation (ZYX Euler angles)")
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    for j in JOINTS:
        ax.plot(t, np.degrees(res[f"arm.q.{j}"]), label=j.replace("_", " "))
    ax.set_ylabel("joint angle [deg]")
    ax.set_xlabel("time [s]")
    ax.set_title("(c) joint angles")
    ax.legend(loc="best", fontsize=8, ncol=2)
    if dp:
        _dp_panels(res, t, axes[3], axes[4])
    for a in axes:
        a.grid(True, alpha=0.3)
    note = " (dashed: monolithic reference)" if ref is not None else ""
    fig.suptitle(title + note)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _dp_panels(res, t, ax_f, ax_w) -> None:
    """(d) the seven thruster forces the DP controller allocates (saturated stretches marked),
    (e) the arm's wrench on the vehicle at CO (coupling.tau_manipulator), forces and moments."""
    for i in range(1, 8):
        f = res[f"dp.thruster_force[{i}]"]
        line, = ax_f.plot(t, f, lw=1, label=f"thruster {i}")
        sat = f"dp.thruster_saturated[{i}]"
        if sat in res.dtype.names and np.any(res[sat] > 0.5):
            ax_f.plot(t[res[sat] > 0.5], f[res[sat] > 0.5], ".", ms=2, color=line.get_color())
    ax_f.set_ylabel("thrust [N]")
    ax_f.set_title("(d) thruster forces (DP allocation; dots: saturated)")
    ax_f.legend(loc="best", fontsize=7, ncol=4)
    for c in ("X", "Y", "Z", "K", "M", "N"):
        q = f"coupling.tau_manipulator.{c}"
        if q in res.dtype.names:
            ax_w.plot(t, res[q], lw=1, ls="-" if c in "XYZ" else "--", label=c + (" [N]" if c in "XYZ" else " [N m]"))
    ax_w.set_ylabel("arm wrench at CO")
    ax_w.set_xlabel("time [s]")
    ax_w.set_title("(e) wrench of the arm on the vehicle, body frame (coupling.tau_manipulator)")
    ax_w.legend(loc="best", fontsize=7, ncol=3)
