"""Build the toy FMUs (bundling ``uvms_fmu``) and describe the two-mass system.

System: mass1 (m1) and mass2 (m2) on a line joined by the spring-damper (k, c)::

    spring.F  -> mass1.F        mass1.x, mass1.v -> spring.x1, spring.v1
    spring.F2 -> mass2.F        mass2.x, mass2.v -> spring.x2, spring.v2
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uvms_fmu.fmi.build import build_fmu
from uvms_fmu.cosim.ssp import SystemSpec

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parents[1] / "uvms_fmu"
#: the toys run only the FMU side of the FMI layer
TOY_BUNDLE = ("__init__.py", "errors.py", "fmi/__init__.py", "fmi/interface.py", "fmi/slave.py")

#: default physical parameters of the test system (SI)
M1, M2, K, C = 1.0, 2.0, 40.0, 0.8
X1_0, X2_0, V1_0, V2_0 = 0.0, 1.2, 0.0, 0.0  # spring rest length is 0 (F = k (x2 - x1))


def build_toys(dest: Path) -> dict[str, Path]:
    """Build ToyMass.fmu and ToySpring.fmu into ``dest`` (once; reused when present)."""
    dest = Path(dest)
    out = {}
    for key, script in (("mass", "toy_mass.py"), ("spring", "toy_spring.py")):
        out[key] = build_fmu(HERE / script, dest, PACKAGE, TOY_BUNDLE)
    return out


def two_mass_system(fmus: dict[str, Path], **spring_params) -> SystemSpec:
    """SystemSpec of the two masses and the spring (absolute FMU paths)."""
    return SystemSpec(
        components={"mass1": str(fmus["mass"]), "mass2": str(fmus["mass"]), "spring": str(fmus["spring"])},
        connections=[
            ("spring", "F", "mass1", "F"),
            ("spring", "F2", "mass2", "F"),
            ("mass1", "x", "spring", "x1"),
            ("mass1", "v", "spring", "v1"),
            ("mass2", "x", "spring", "x2"),
            ("mass2", "v", "spring", "v2"),
        ],
        parameters={
            "mass1": {"m": M1, "x0": X1_0, "v0": V1_0},
            "mass2": {"m": M2, "x0": X2_0, "v0": V2_0},
            "spring": {"k": K, "c": C, **spring_params},
        },
        name="two_masses",
    )


def closed_form(
    t: np.ndarray,
    m1: float = M1,
    m2: float = M2,
    k: float = K,
    c: float = C,
    x10: float = X1_0,
    x20: float = X2_0,
    v10: float = V1_0,
    v20: float = V2_0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact (x1, v1, x2, v2) of m1 x1'' = F, m2 x2'' = -F, F = k d + c d', d = x2 - x1.

    The relative coordinate obeys mu d'' + c d' + k d = 0 with mu = m1 m2/(m1 + m2) (an
    underdamped oscillator for the defaults); the centre of mass moves uniformly.
    """
    mu = m1 * m2 / (m1 + m2)
    M = m1 + m2
    zeta_w = c / (2 * mu)
    wd = math.sqrt(k / mu - zeta_w**2)
    d0, dd0 = x20 - x10, v20 - v10
    e = np.exp(-zeta_w * t)
    A, B = d0, (dd0 + zeta_w * d0) / wd
    d = e * (A * np.cos(wd * t) + B * np.sin(wd * t))
    dd = e * ((-zeta_w * A + wd * B) * np.cos(wd * t) + (-zeta_w * B - wd * A) * np.sin(wd * t))
    xc = (m1 * x10 + m2 * x20) / M + (m1 * v10 + m2 * v20) / M * t
    vc = (m1 * v10 + m2 * v20) / M + 0 * t
    return xc - m2 / M * d, vc - m2 / M * dd, xc + m1 / M * d, vc + m1 / M * dd


def cached_toys(basetemp: Path) -> dict[str, Path]:
    """Build the toys once per pytest session into ``basetemp/toy_fmus`` (shared by the test
    modules through the file system)."""
    d = Path(basetemp) / "toy_fmus"
    paths = {"mass": d / "ToyMass.fmu", "spring": d / "ToySpring.fmu"}
    if not all(p.is_file() for p in paths.values()):
        return build_toys(d)
    return paths
