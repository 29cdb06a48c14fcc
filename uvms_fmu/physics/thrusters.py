"""Minerva 2 thruster layout: Tables 1.3 and 1.4 converted to the body frame, and the 6x7 thrust
configuration matrix ``T_thr`` with ``tau = T_thr f`` (Fossen 2011 section 11.2.1).

Reading of the tables (docs/parameters.md, "Thrusters"):

* Table 1.4 is in the CAD frame of section 1.2 (x port, y up, z forward), relative to CG.
  Body coordinates: ``x_b = z_cad``, ``y_b = -x_cad``, ``z_b = -y_cad``.
* Thrusters 1-4 lie in the horizontal plane (Fig. 1.6a). ``alpha_i`` is the heading of the
  thrust direction from ``+x_b`` about ``+z_b`` (towards starboard):
  ``d_i = (cos a, sin a, 0)``. This gives the usual vectored-X layout: all four push forward,
  diagonal pairs give sway and yaw.
* Thrusters 6-7 (Fig. 1.6b, transverse plane) and 5 (Fig. 1.6c, longitudinal plane) push the
  vehicle up, tilted so that their wash leaves the frame outwards (section 1.2): thruster 5,
  aft on the centre line, ``d = (sin a, 0, -cos a)``; thrusters 6-7, forward port/starboard,
  ``d = (0, -sin a, -cos a)``.

Positive force ``f_i`` (N) pushes the vehicle along ``d_i``.
"""

from __future__ import annotations

import math

import numpy as np

from uvms_fmu.physics.rotations import vcross


def cad_to_body(p_cad: np.ndarray) -> np.ndarray:
    """CAD-frame coordinates (..., 3) -> body-frame coordinates (..., 3), same units."""
    p_cad = np.asarray(p_cad, float)
    return np.stack([p_cad[..., 2], -p_cad[..., 0], -p_cad[..., 1]], axis=-1)


def directions(angles_deg: np.ndarray) -> np.ndarray:
    """Unit thrust directions (7, 3) in the body frame from Table 1.3's angles (deg)."""
    a = np.radians(np.asarray(angles_deg, float))
    d = np.zeros((7, 3))
    d[:4, 0], d[:4, 1] = np.cos(a[:4]), np.sin(a[:4])
    d[4] = (math.sin(a[4]), 0.0, -math.cos(a[4]))
    d[5:, 1], d[5:, 2] = -np.sin(a[5:]), -np.cos(a[5:])
    return d


def configuration_matrix(positions_cad_mm: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
    """Thrust configuration matrix ``T_thr`` (6, 7): column i is ``[d_i; r_i x d_i]`` (N -> N, N m).

    positions_cad_mm: (7, 3) Table 1.4 in mm; angles_deg: (7,) Table 1.3.
    """
    r = cad_to_body(positions_cad_mm) / 1000.0
    d = directions(angles_deg)
    return np.vstack([d.T, vcross(r, d).T])
