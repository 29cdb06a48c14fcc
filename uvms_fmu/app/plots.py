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
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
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
