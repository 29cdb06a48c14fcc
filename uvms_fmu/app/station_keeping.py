"""Station-keeping results of the DP scenarios (scenarios/dp/, docs/station_keeping.md): the
per-run figures of issue 10 item 6 from a master result of the four-FMU system.

Errors are the vehicle's pose minus the controller's reference pose ``dp.reference_pose`` (the
start pose while holding; the reference model's trajectory in a manoeuvre), angles wrapped to
[-pi, pi); at the first row (before the controller's first output) the error is 0, the reference
starting at the measured pose. Position error: Euclidean norm (m); attitude error: norm of the roll, pitch, yaw
errors (rad, reported in deg). Thrust: the allocated forces ``dp.thruster_force`` (N).
Saturated time: total time with at least one thruster at its bound, and the longest such
interval (s). Energy: the thrusters' mechanical work on the vehicle, ``int |(T f) . nu| dt``
(J; the thesis gives no propeller data, so no electrical power), and the thrust effort
``int sum_i |f_i| dt`` (N s).
"""

from __future__ import annotations

import numpy as np

from uvms_fmu.app.signals import (
    EULER,
    NU,
    POSITION,
    REFERENCE_POSE,
    TAU_ACHIEVED,
    TAU_FEEDFORWARD,
    TAU_MANIPULATOR,
    THRUSTER_FORCE,
    THRUSTER_SATURATED,
)

#: what a DP run must record for :func:`metrics`
RECORD_SK = (
    POSITION
    + EULER
    + NU
    + THRUSTER_FORCE
    + THRUSTER_SATURATED
    + TAU_ACHIEVED
    + REFERENCE_POSE
    + TAU_MANIPULATOR
    + TAU_FEEDFORWARD
)


def _wrap(a):
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def metrics(res) -> dict[str, float]:
    """The figures of the module docstring from a structured result array (columns
    :data:`RECORD_SK` and ``time``)."""
    t = np.asarray(res["time"], float)
    dt = np.diff(t)
    pos = POSITION.stack(res)
    ang = EULER.stack(res)
    ref = REFERENCE_POSE.stack(res)
    # the row of t0 holds the controller's start values (its first outputs appear one step later);
    # its reference starts at the pose measured at t0 (bumpless start), so the error there is 0
    ref[0] = np.concatenate([pos[0], ang[0]])
    ep = pos - ref[:, :3]
    ea = _wrap(ang - ref[:, 3:])
    f = THRUSTER_FORCE.stack(res)
    sat = THRUSTER_SATURATED.stack(res).any(axis=1)
    tau = TAU_ACHIEVED.stack(res)
    nu = NU.stack(res)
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

    kw.setdefault("progress", False)
    res = sc.run(scn, system=system, record=RECORD_SK + list(sc.RECORD), **kw)
    return metrics(res), res


# ------------------------------------------------------------------ the comparison table
#: below this (m, deg, J) a figure is printed as 0: with the ideal sensor read in the same
#: communication point the arm's wrench is cancelled to round-off in the still cases
ZERO = 1e-9


def _g(x: float) -> str:
    """3 significant digits, 0 below :data:`ZERO`."""
    return "0" if abs(x) < ZERO else f"{x:.3g}"


#: (header, formatter of a metrics dict) of the table in docs/station_keeping.md
COLUMNS = (
    ("max / RMS position error (m)", lambda m: f"{_g(m['max_position_error_m'])} / {_g(m['rms_position_error_m'])}"),
    ("max depth error (m)", lambda m: _g(m["max_depth_error_m"])),
    (
        "max / RMS attitude error (deg)",
        lambda m: f"{_g(m['max_attitude_error_deg'])} / {_g(m['rms_attitude_error_deg'])}",
    ),
    ("max roll / pitch / yaw error (deg)", lambda m: " / ".join(_g(m[f"max_{a}_error_deg"]) for a in EULER.components)),
    ("peak thrust (N)", lambda m: f"{m['peak_thrust_N']:.0f}"),
    ("time saturated / longest (s)", lambda m: f"{m['time_saturated_s']:.2f} / {m['longest_saturated_s']:.2f}"),
    ("mechanical work (J)", lambda m: "0" if m["energy_J"] < 0.5 else f"{m['energy_J']:.0f}"),
    ("thrust effort (kN s)", lambda m: f"{m['thrust_effort_Ns'] / 1000:.1f}"),
)
#: CSV columns: the scenario, then every scalar of :func:`metrics` at full precision
CSV_KEYS = (
    "max_position_error_m",
    "rms_position_error_m",
    "max_depth_error_m",
    "max_attitude_error_deg",
    "rms_attitude_error_deg",
    "max_roll_error_deg",
    "max_pitch_error_deg",
    "max_yaw_error_deg",
    "peak_thrust_N",
    "time_saturated_s",
    "longest_saturated_s",
    "energy_J",
    "thrust_effort_Ns",
)


def markdown_table(rows: list[tuple[str, dict]]) -> str:
    """The Markdown table of docs/station_keeping.md from ``[(scenario, metrics), ...]``."""
    lines = ["| scenario | " + " | ".join(h for h, _ in COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(f(m) for _, f in COLUMNS) + " |" for name, m in rows]
    return "\n".join(lines) + "\n"


def csv_table(rows: list[tuple[str, dict]]) -> str:
    """CSV of ``[(scenario, metrics), ...]``: scenario and :data:`CSV_KEYS` (repr precision)."""
    out = ["scenario," + ",".join(CSV_KEYS)]
    out += [name + "," + ",".join(repr(float(m[k])) for k in CSV_KEYS) for name, m in rows]
    return "\n".join(out) + "\n"


def run_table(
    scenarios, stop_time: float | None = None, progress: bool = True, system=None, keep=()
) -> list[tuple[str, dict]]:
    """Run each DP scenario (paths or :class:`uvms_fmu.app.scenario.Scenario`) through the FMUs
    with :func:`run_metrics` (``stop_time`` s replaces the scenarios'), with progress over the runs
    (a bar on a terminal, a line per run otherwise: :mod:`uvms_fmu.app.progress`);
    returns ``[(scenario slug, metrics), ...]`` in the given order. The results of the slugs in
    ``keep`` are returned too, as ``metrics["result"]`` (for :func:`write_figures`)."""
    from uvms_fmu.app import scenario as sc
    from uvms_fmu.app.progress import Progress

    scns = [s if isinstance(s, sc.Scenario) else sc.load_scenario(s) for s in scenarios]
    rows = []
    with Progress(len(scns), "station keeping", "run", enabled=progress, lines=len(scns)) as bar:
        for i, scn in enumerate(scns):
            bar.stage(f"{scn.slug} ({i + 1}/{len(scns)})")
            m, res = run_metrics(scn, system=system, stop_time=stop_time)
            if scn.slug in keep:
                m["result"] = res
            rows.append((scn.slug, m))
            bar.update()
    return rows


#: the figures of docs/station_keeping.md: file name -> the scenarios they draw
FIGURES = {
    "dp_8.2.2_variants.png": tuple(f"8.2.2_extended_moving_dp_{v}" for v in ("none", "measured", "model", "observer")),
    "dp_manoeuvre.png": ("manoeuvre_surge_heading_dp_measured",),
}


def write_figures(rows: list[tuple[str, dict]], folder) -> list:
    """Write each figure of :data:`FIGURES` whose scenarios are all among ``rows`` (run with
    ``keep``) into ``folder``; returns the paths written."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = {name: m["result"] for name, m in rows if "result" in m}
    out = []
    names = FIGURES["dp_8.2.2_variants.png"]
    if all(n in res for n in names):
        from matplotlib.lines import Line2D

        from uvms_fmu.app.plots import line_style

        fig, axes = plt.subplots(3, 1, figsize=(7.2, 8.6), sharex=True)
        widths = (2.6, 2.0, 1.4, 0.9)  # the first drawn widest: a line on top of another shows both
        for k, n in enumerate(names):
            r, lab = res[n], n.rsplit("_", 1)[1]
            st = dict(line_style(k), lw=widths[k % len(widths)], label=lab)
            axes[0].plot(r["time"], np.degrees(_wrap(r[EULER["pitch"]] - r[REFERENCE_POSE["pitch"]])), **st)
            axes[1].plot(r["time"], r[POSITION["down"]] - r[REFERENCE_POSE["down"]], **st)
        # the thrusters: colour and style per thruster, the variant by its width and marker
        variant_style = {names[0]: dict(lw=1.4), names[1]: dict(lw=0.8, marker="o", ms=2.5, markevery=0.05)}
        for n, vs in variant_style.items():
            r = res[n]
            for i, name in enumerate(THRUSTER_FORCE, 1):
                axes[2].plot(r["time"], r[name], **line_style(i - 1), **vs)
        handles = [
            Line2D([], [], **line_style(i - 1), lw=1.2, label=f"f{i}") for i in range(1, len(THRUSTER_FORCE) + 1)
        ]
        handles += [
            Line2D([], [], color="0.3", **vs, label=n.rsplit("_", 1)[1] + (" (thin, dots)" if "marker" in vs else ""))
            for n, vs in variant_style.items()
        ]
        axes[0].set_title("8.2.2 extended, moving, under DP: feed-forward variants")
        axes[2].set_title(
            f"thruster forces f1..f{len(THRUSTER_FORCE)} (Tables 1.3-1.4), feed-forward {' and '.join(n.rsplit('_', 1)[1] for n in variant_style)}",
            fontsize=8,
        )
        for ax, yl in zip(axes, ("pitch error (deg)", "depth error (m)", "thruster forces (N)")):
            ax.set_ylabel(yl)
            ax.grid(True)
        axes[0].legend(fontsize=7, loc="best")
        axes[1].legend(fontsize=7, loc="best")
        axes[2].legend(handles=handles, fontsize=7, loc="upper left", ncol=5)
        axes[2].set_xlabel("time (s)")
        fig.tight_layout()
        out.append(Path(folder) / "dp_8.2.2_variants.png")
        fig.savefig(out[-1], dpi=100)
        plt.close(fig)
    n = FIGURES["dp_manoeuvre.png"][0]
    if n in res:
        r = res[n]
        t = r["time"]
        fig, axes = plt.subplots(3, 1, figsize=(7.2, 7.2), sharex=True)
        axes[0].plot(t, r[POSITION["north"]], label="north")
        axes[0].plot(t, r[REFERENCE_POSE["north"]], "--", label="reference")
        axes[1].plot(t, np.degrees(r[EULER["yaw"]]), label="yaw")
        axes[1].plot(t, np.degrees(r[REFERENCE_POSE["yaw"]]), "--", label="reference")
        from uvms_fmu.app.plots import line_style

        for i, name in enumerate(THRUSTER_FORCE, 1):
            axes[2].plot(t, r[name], lw=0.9, label=f"f{i}", **line_style(i - 1))
        axes[0].set_title(
            "manoeuvre: 1 m surge + 30 deg heading at t = 5 s while the arm moves (measured feed-forward)", fontsize=9
        )
        for ax, yl in zip(axes, ("m", "deg", "N")):
            ax.set_ylabel(yl)
            ax.grid(True)
            ax.legend(fontsize=7, loc="upper left", ncol=4)
        axes[2].set_xlabel("time (s)")
        fig.tight_layout()
        out.append(Path(folder) / "dp_manoeuvre.png")
        fig.savefig(out[-1], dpi=100)
        plt.close(fig)
    return out


__all__ = [
    "RECORD_SK",
    "metrics",
    "run_metrics",
    "COLUMNS",
    "markdown_table",
    "csv_table",
    "run_table",
    "FIGURES",
    "write_figures",
]


# ------------------------------------------------------------------ macro step scan
#: docs/station_keeping.md, "Macro step and sampling period": the steps (s) run per ordering
SCAN_STEPS = {
    "gauss-seidel": (0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.75),
    "jacobi-delayed": (0.01, 0.05, 0.1, 0.15, 0.2, 0.3),
}
SCAN_SCENARIO = "scenarios/dp/8.2.2_extended_moving_dp_none.toml"
#: min sample period of the scan (s): the controller's default, dp.toml
SCAN_PERIOD = 0.05
#: after this time (s) the attitude error of a stable run has settled ("late pitch")
SCAN_LATE = 40.0


def step_scan_cell(res) -> str:
    """One cell of the scan table: max attitude error (deg) / late pitch (max |pitch error|
    after :data:`SCAN_LATE` s, deg) / time saturated (s), peak thrust."""
    m = metrics(res)
    t = np.asarray(res["time"], float)
    if t[-1] <= SCAN_LATE:
        raise ValueError(
            f"the scan needs runs longer than {SCAN_LATE:g} s (the late pitch), this one ends at {t[-1]:g} s"
        )
    ea = _wrap(EULER.stack(res) - REFERENCE_POSE.stack(res)[:, 3:])
    late = float(np.degrees(np.abs(ea[t > SCAN_LATE, 1]).max()))
    cell = (
        f"{_g(m['max_attitude_error_deg'])} / {_g(late)} / {_g(m['time_saturated_s'])}, peak {m['peak_thrust_N']:.0f} N"
    )
    if late > 1e-3:
        cell += " (limit cycle at the thrust bounds)" if m["time_saturated_s"] > 0 else " (not settled)"
    return cell


def step_scan(scenario=SCAN_SCENARIO, steps=SCAN_STEPS, system=None, stop_time=None, progress=print) -> str:
    """The table of docs/station_keeping.md's macro step scan (sample period = macro step h,
    at least :data:`SCAN_PERIOD`): ``scenario`` at each step of ``steps`` {ordering: steps}
    through the FMUs (``system``: another system file). About 2 min of CPU at 60 s."""
    import dataclasses

    from uvms_fmu.app import scenario as sc

    base = sc.load_scenario(scenario)
    hs = sorted({h for v in steps.values() for h in v})
    cells = {}
    for ordering, values in steps.items():
        for h in values:
            progress(f"{ordering} h = {h:g} s")
            fp = {**base.fmu_parameters, "dp.sample_period": max(h, SCAN_PERIOD)}
            scn = dataclasses.replace(base, fmu_parameters=fp)
            _, res = run_metrics(scn, system=system, step=h, ordering=ordering, stop_time=stop_time)
            cells[ordering, h] = step_scan_cell(res)
    head = "| h = T_s (s) | Gauss-Seidel, controller first: max attitude error (deg) / late pitch (deg) / saturated (s), peak thrust | Jacobi (`jacobi-delayed`): same |"
    rows = [head, "|---|---|---|"]
    for h in hs:
        rows.append(f"| {h:g} | {cells.get(('gauss-seidel', h), '-')} | {cells.get(('jacobi-delayed', h), '-')} |")
    return "\n".join(rows) + "\n"
