"""Calibration of the parameters the thesis does not give (docs/parameters.md).

The thesis reports a steady pitch of about 0.04 rad with the arm stowed (sections 8.1, 9.1) and
about 8.6 deg fully extended forward (section 9.2), but gives neither the centre of buoyancy nor
the mount pose. "Steady" is taken as the mean pitch magnitude over the last 10 s of the 60 s
scenario (the thesis's plots end at 60 s, when the oscillations have died out), computed with
the monolithic reference (link drag off, as in the thesis scenarios).

* default set: the mount stays where an Orion is mounted (``mount.toml``); only the height of
  the centre of buoyancy ``r_b[2]`` is calibrated, to the stowed pitch.
* "thesis" set: ``r_b[2]`` and the mount's forward position ``mount.position[0]`` together, to
  both pitches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, least_squares

from uvms_fmu.physics.params import ParameterSet, load_parameters
from uvms_fmu.app.reference import MonolithicUVMS, UVMSModel
from uvms_fmu.physics.trajectory import JointTrajectory

STOWED = np.radians([0.0, 0.0, 0.0, 0.0, -90.0, 0.0])  # section 8.1
EXTENDED = np.radians([0.0, -60.0, 120.0, 0.0, -60.0, 0.0])  # eq. 8.1
TARGET_STOWED = 0.04  # rad, sections 8.1 and 9.1
TARGET_EXTENDED = np.radians(8.6)  # rad, section 9.2


def steady_pitch(
    ps: ParameterSet, q: np.ndarray, t_end: float = 60.0, window: float = 10.0, rtol: float = 1e-8
) -> float:
    """Mean pitch (rad) over the last ``window`` s of a ``t_end`` s run with the arm held at ``q``."""
    model = UVMSModel.from_parameters(ps).with_drag(False)
    t_eval = np.linspace(t_end - window, t_end, 101)
    r = MonolithicUVMS(model, JointTrajectory(q)).simulate(t_end, t_eval=t_eval, rtol=rtol, atol=1e-10)
    return float(np.mean(r.euler[:, 1]))


@dataclass
class CalibrationResult:
    r_b_z: float
    mount_x: float
    pitch_stowed: float
    pitch_extended: float


def calibrate_default(ps: ParameterSet | None = None) -> CalibrationResult:
    """Centre-of-buoyancy height for the stowed pitch magnitude, mount as given."""
    ps = ps or load_parameters("default")
    r_b = np.array(ps["minerva2.r_b"])

    def f(zb):
        rb = r_b.copy()
        rb[2] = zb
        return abs(steady_pitch(ps.with_overrides({"minerva2.r_b": rb}), STOWED)) - TARGET_STOWED

    zb = brentq(f, -1.0, -0.02, xtol=1e-5)
    rb = r_b.copy()
    rb[2] = zb
    ps2 = ps.with_overrides({"minerva2.r_b": rb})
    return CalibrationResult(zb, float(ps["mount.position"][0]), steady_pitch(ps2, STOWED), steady_pitch(ps2, EXTENDED))


def calibrate_thesis(ps: ParameterSet | None = None, x0=(-0.1, 0.3)) -> CalibrationResult:
    """Centre-of-buoyancy height and mount forward position for both pitch magnitudes."""
    ps = ps or load_parameters("default")
    r_b = np.array(ps["minerva2.r_b"])
    pos = np.array(ps["mount.position"])

    def overrides(p):
        rb, mp = r_b.copy(), pos.copy()
        rb[2], mp[0] = p
        return ps.with_overrides({"minerva2.r_b": rb, "mount.position": mp})

    def res(p):
        pp = overrides(p)
        return [abs(steady_pitch(pp, STOWED)) - TARGET_STOWED, abs(steady_pitch(pp, EXTENDED)) - TARGET_EXTENDED]

    sol = least_squares(res, x0, bounds=([-1.0, -1.0], [-0.01, 1.5]), diff_step=1e-3, xtol=1e-6)
    pp = overrides(sol.x)
    return CalibrationResult(float(sol.x[0]), float(sol.x[1]), steady_pitch(pp, STOWED), steady_pitch(pp, EXTENDED))
