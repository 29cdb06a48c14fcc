"""A C host (tests/c_host/fmu_step.c, the steps of docs/other_tools.md "A C host") runs the arm
FMU with the environment ``uvms env`` prints: the Enumeration parameter ``profile`` set through
``fmi2SetInteger`` and Real parameters through ``fmi2SetReal``, 50 steps of 10 ms. Expected
values: the same FMU through FMPy's FMI calls with the same settings (same code, same inputs:
the printed ``%.17g`` values round-trip, so equal exactly), and the trajectory's analytic end
point (q_end reached at t_start + duration)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from uvms_fmu.cosim import engines

SRC = Path(__file__).parent / "c_host" / "fmu_step.c"
H, N = 0.01, 50
Q_END = {"q_end.shoulder_pitch": -0.4, "q_end.elbow_pitch": 0.9, "duration": 0.3}
PROFILE = 2  # 'quintic' of the Enumeration TrajectoryProfile
OUT = ["q.shoulder_pitch", "q.elbow_pitch", "tau.shoulder_pitch", "wrench_base.fz"]


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:  # pragma: no cover - the FMU build needs one too
        pytest.fail("no C compiler (cc/gcc): the FMU guard and this host need one")
    exe = tmp_path_factory.mktemp("c_host") / "fmu_step"
    inc = Path(fmpy.__file__).parent / "c-code"
    r = subprocess.run(
        [cc, "-std=c99", "-O1", f"-I{inc}", str(SRC), "-ldl", "-o", str(exe)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    return exe


def test_c_host_runs_the_arm_fmu_like_fmpy(uvms_fmus, host, tmp_path):
    fmu = uvms_fmus / "Orion7RDynamics.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    assert next(v for v in md.modelVariables if v.name == "profile").type == "Enumeration"
    unzip = Path(extract(str(fmu), unzipdir=str(tmp_path / "arm")))
    args = (
        [f"r:{vr[k]}={v!r}" for k, v in Q_END.items()] + [f"i:{vr['profile']}={PROFILE}"] + [f"o:{vr[k]}" for k in OUT]
    )
    p = subprocess.run(
        [str(host), str(unzip), "Orion7RDynamics", md.guid, repr(H), str(N), *args],
        env=engines.host_environ(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    c = np.array([[float(x) for x in line.split()] for line in p.stdout.splitlines()])
    assert c.shape == (N + 1, 1 + len(OUT))

    f = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="Orion7RDynamics", instanceName="fmpy")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr[k] for k in Q_END], list(Q_END.values()))
    f.setInteger([vr["profile"]], [PROFILE])
    f.exitInitializationMode()
    ref = [f.getReal([vr[k] for k in OUT])]
    for k in range(N):
        f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        ref.append(f.getReal([vr[k] for k in OUT]))
    f.terminate()
    f.freeInstance()
    np.testing.assert_array_equal(c[:, 1:], np.array(ref))
    np.testing.assert_allclose(c[:, 0], np.arange(N + 1) * H, rtol=0, atol=1e-15)
    # the quintic profile ran (profile reached the FMU): q_end from t = 0.3 s on, moving before
    k_end = int(round(Q_END["duration"] / H))
    np.testing.assert_allclose(c[k_end:, 1], Q_END["q_end.shoulder_pitch"], rtol=0, atol=1e-12)
    assert np.all(np.diff(c[: k_end + 1, 1]) < 0)  # q_start 0 (default) -> -0.4 rad, monotone
