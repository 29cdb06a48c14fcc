"""``uvms animate RESULTS.csv [--out anim.gif]``: a 3D animation of a results file (issue 11, item 6).

Drawn in NED (z down, shown upwards-inverted so that the seabed is below): the vehicle as the box
spanning its seven thruster positions (Table 1.4, body frame; margin ``animation_box_margin`` of
intervention.toml) with the thrusters as points and short arrows along their thrust directions
(Table 1.3), posed by ``vehicle.position_ned.*`` and ``vehicle.euler.*``; the arm's links as the
polyline through the frame origins ``o_0 .. o_6`` of the forward kinematics (thesis eq. 4.1-4.6) of
the recorded ``arm.q.*``, placed by the mount; the contact surfaces (seabed, panel) when given or
when the file has the environment's columns (``env.*``: intervention.toml's surfaces unless
given); the time in the title. One frame per ``1/fps`` s of simulated time (``fps`` default
``animation_fps``), written with matplotlib's PillowWriter (GIF) or FFMpegWriter (.mp4).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uvms_fmu.errors import UvmsFmuError
from uvms_fmu.physics import thrusters
from uvms_fmu.physics.intervention import load_intervention
from uvms_fmu.physics.manipulator import ArmModel, forward_kinematics
from uvms_fmu.physics.mount import MountModel
from uvms_fmu.physics.params import load_parameters
from uvms_fmu.physics.rotations import euler_to_rot

from uvms_fmu.app.signals import EULER, POSITION, Q as JOINT_ANGLES

NEEDED = POSITION + EULER + JOINT_ANGLES
# the 12 edges of a box by corner index (bit 0: x, bit 1: y, bit 2: z)
EDGES = [(a, b) for a in range(8) for b in range(8) if a < b and bin(a ^ b).count("1") == 1]


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Row indices of the frames: the first row at or after each ``t_0 + k / fps`` (s)."""
    t = np.asarray(t, float)
    if len(t) == 0:
        return np.zeros(0, int)
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    targets = t[0] + np.arange(n) / fps
    return np.unique(np.minimum(np.searchsorted(t, targets - 1e-9), len(t) - 1))


def vehicle_geometry(ps, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(corners (8, 3), thruster positions (7, 3), thrust directions (7, 3))`` in the body frame, m."""
    r = thrusters.cad_to_body(ps["minerva2.thruster_positions_cad"]) / 1000.0
    d = thrusters.directions(ps["minerva2.thruster_angles"])
    lo, hi = r.min(axis=0) - margin, r.max(axis=0) + margin
    corners = np.array([[(hi if (i >> k) & 1 else lo)[k] for k in range(3)] for i in range(8)])
    return corners, r, d


def arm_points(model: ArmModel, mount: MountModel, q: np.ndarray) -> np.ndarray:
    """Frame origins ``o_0 .. o_6`` (7, 3) of the arm in the body frame, m."""
    kin = forward_kinematics(model, q)
    return np.array([mount.r + mount.R_b0 @ o for o in kin.o])


def animate(
    results: str | Path,
    out: str | Path,
    fps: float | None = None,
    seabed: float | None = None,
    panel: tuple | None = None,
    dpi: int = 60,
    title: str | None = None,
) -> tuple[Path, int]:
    """Write the animation of ``results`` (CSV or npz of the master) to ``out`` (.gif or .mp4);
    ``seabed`` the seabed depth m (NED z), ``panel`` (point (3,), normal (3,)) NED. Returns
    ``(path, number of frames)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from uvms_fmu.cosim.results import read_results

    res = read_results(results)
    missing = [n for n in NEEDED if n not in res.dtype.names]
    if missing:
        raise UvmsFmuError(
            f"{results}: the animation needs the columns {', '.join(missing)} (record them: uvms run records them by default)"
        )
    ip = load_intervention()
    ps = load_parameters()
    model, mount = ArmModel.from_parameters(ps), MountModel.from_parameters(ps)
    fps = float(ip["animation_fps"] if fps is None else fps)
    if not fps > 0:
        raise UvmsFmuError(f"--fps {fps} must be > 0")
    has_env = any(n.startswith("env.") for n in res.dtype.names)
    if has_env and seabed is None:
        seabed = ip["seabed_depth"]
    if has_env and panel is None:
        panel = (ip["panel_point"], ip["panel_normal"])
    t = res["time"]
    idx = frame_indices(t, fps)
    if len(idx) == 0:
        raise UvmsFmuError(f"{results}: no rows")
    P = np.column_stack([res[n] for n in NEEDED[:3]])
    E = np.column_stack([res[n] for n in NEEDED[3:6]])
    Q = np.column_stack([res[n] for n in NEEDED[6:]])
    corners, r_thr, d_thr = vehicle_geometry(ps, ip["animation_box_margin"])

    def world(i, pts):
        return P[i] + (euler_to_rot(*E[i]) @ np.asarray(pts).T).T

    # fixed axes: the box and arm over all frames, plus some room
    allpts = np.vstack([np.vstack([world(i, corners), world(i, arm_points(model, mount, Q[i]))]) for i in idx])
    c = 0.5 * (allpts.min(0) + allpts.max(0))
    half = 0.5 * float((allpts.max(0) - allpts.min(0)).max()) + 0.5
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_zlim(c[2] + half, c[2] - half)  # NED z down: draw down as down
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")
    ax.set_zlabel("down (m)")
    if seabed is not None and c[2] - half <= seabed <= c[2] + half + 5:
        g = np.linspace(-half, half, 2)
        X, Y = np.meshgrid(c[0] + g, c[1] + g)
        ax.plot_surface(X, Y, np.full_like(X, seabed), color="tan", alpha=0.3)
    if panel is not None:
        p0, n = np.asarray(panel[0], float), np.asarray(panel[1], float)
        u = np.cross(n, [0.0, 0.0, 1.0])
        u /= np.linalg.norm(u)
        s = np.linspace(-0.75, 0.75, 2)
        S, Z = np.meshgrid(s, s)
        base = p0 + np.dot(c - p0, u) * u
        ax.plot_surface(base[0] + S * u[0], base[1] + S * u[1], c[2] + Z, color="grey", alpha=0.4)
    box_lines = [ax.plot([], [], [], color="tab:blue", lw=1.2)[0] for _ in EDGES]
    thr_pts = ax.plot([], [], [], "o", color="tab:orange", ms=4)[0]
    thr_lines = [ax.plot([], [], [], color="tab:orange", lw=1)[0] for _ in range(7)]
    arm_line = ax.plot([], [], [], "-o", color="tab:red", lw=2.5, ms=3)[0]
    head = ax.set_title("")
    label = title or Path(results).parent.name

    def draw(k):
        i = idx[k]
        C = world(i, corners)
        for ln, (a, b) in zip(box_lines, EDGES):
            ln.set_data_3d(*C[[a, b]].T)
        R = world(i, r_thr)
        thr_pts.set_data_3d(*R.T)
        D = euler_to_rot(*E[i]) @ d_thr.T
        for j, ln in enumerate(thr_lines):
            seg = np.vstack([R[j], R[j] - 0.2 * D[:, j]])  # the wash, opposite to the thrust
            ln.set_data_3d(*seg.T)
        A = world(i, arm_points(model, mount, Q[i]))
        arm_line.set_data_3d(*A.T)
        head.set_text(f"{label}   t = {t[i]:6.2f} s")
        return box_lines + thr_lines + [thr_pts, arm_line, head]

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
    writer = animation.FFMpegWriter(fps=fps) if out.suffix.lower() == ".mp4" else animation.PillowWriter(fps=fps)
    anim.save(str(out), writer=writer, dpi=dpi)
    plt.close(fig)
    return out, len(idx)
