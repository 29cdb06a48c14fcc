"""The error-controlled macro step (step = "auto", uvms_fmu.cosim.adaptive) through the real FMUs.

* Accuracy: the max roll/pitch error against the monolithic reference (uvms_fmu.app.reference,
  an independent DOP853 solution of the coupled equations at rtol 1e-10) stays within the
  requested tolerance, with steps longer than the scenarios' fixed 10 ms on average.
* Rollback: a run that rejected steps equals, bit for bit, a run that takes only its accepted
  steps (AdaptiveStep.replay: no error estimate, no rollback): the rejected attempts and the
  doubled steps left no trace in any FMU (vehicle w_prev/M_prev/h_prev, the arm's wrench history).
* Input: the scenario file and the CLI accept step = "auto" with a tolerance and reject a bad one
  with an error naming the value, its unit and where it came from.
"""
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from uvms_fmu.app import scenario
from uvms_fmu.app.system import SSD_NAME
from uvms_fmu.cosim.adaptive import AdaptiveStep
from uvms_fmu.cosim.master import Master
from uvms_fmu.cosim.ssp import read_ssd
from uvms_fmu.errors import ScenarioError

SCN = "8.3.2_downwards_moving.toml"   # the arm moves for the first 10 s (thesis 8.3.2)


def test_auto_step_meets_its_tolerance_against_the_reference(uvms_fmus):
    scn = scenario.load_scenario(SCN)
    T, tol = 4.0, 1e-5
    res = scenario.run(scn, system=uvms_fmus / SSD_NAME, progress=False, stop_time=T, step="auto", tolerance=tol)
    # rows on the fixed 10 ms output grid, comparable with a fixed-step run
    assert np.allclose(res["time"], np.linspace(0.0, T, 401), rtol=0, atol=1e-12)
    ref = scenario.reference(scn, t_eval=res["time"], stop_time=T)
    err = max(np.abs(res[f"vehicle.euler.{a}"] - ref[f"vehicle.euler.{a}"]).max() for i, a in ((0, "roll"), (1, "pitch")))
    assert err <= tol, err
    # and the run is not trivially accurate: the vehicle pitches by more than 1000 tolerances
    assert np.abs(res["vehicle.euler.pitch"]).max() > 1000 * tol


def _uvms_master(uvms_fmus, adaptive):
    scn = scenario.load_scenario(SCN)
    spec = read_ssd(uvms_fmus / SSD_NAME)
    return Master(spec, order=["vehicle", "coupling", "arm"], record=scenario.RECORD,
                  parameter_overrides=scenario.fmu_parameters(scn, spec, scn.coupling), adaptive=adaptive)


def test_rejected_steps_roll_back_completely(uvms_fmus):
    T = 2.0
    opt = AdaptiveStep(tolerance=1e-7, vars=scenario.AUTO_VARS, h_initial=0.1)  # 0.1 s is far too long: rejected
    m = _uvms_master(uvms_fmus, opt)
    res = m.run(T, "auto")
    acc, rej = m.auto_step.accepted, m.auto_step.rejected
    assert len(rej) >= 1 and rej[0] == (0.0, 0.1)
    assert abs(sum(h for _, h in acc) - T) < 1e-9 and len({h for _, h in acc}) > 3   # the step varied
    again = _uvms_master(uvms_fmus, replace(opt, replay=tuple(acc))).run(T, "auto")
    for name in res.dtype.names:
        assert np.array_equal(res[name], again[name]), name


def _scenario_file(tmp_path, extra):
    p = tmp_path / "case.toml"
    p.write_text(f"[scenario]\nstop_time = 1.0\n{extra}\n[trajectory]\nq_start_deg = [0, 0, 0, 0, -90, 0]\n")
    return p


def test_scenario_accepts_step_auto(tmp_path):
    scn = scenario.load_scenario(_scenario_file(tmp_path, 'step = "auto"\ntolerance = 1e-5'))
    assert scn.tolerance == 1e-5 and scn.step == scenario.AUTO_OUTPUT_INTERVAL


@pytest.mark.parametrize("extra,problem", [
    ('step = "auto"', "missing"),
    ('step = "auto"\ntolerance = 0.0', "0.0 rad"),
    ('step = "auto"\ntolerance = -1e-5', "-1e-05 rad"),
    ('step = "auto"\ntolerance = 0.5', "0.5 rad"),
    ('step = "auto"\ntolerance = "tight"', "'tight' rad"),
    ('step = 0.01\ntolerance = 1e-5', 'only with step = "auto"'),
])
def test_bad_tolerance_names_file_field_value_and_unit(tmp_path, extra, problem):
    p = _scenario_file(tmp_path, extra)
    with pytest.raises(ScenarioError) as e:
        scenario.load_scenario(p)
    text = str(e.value)
    assert str(p) in text and "[scenario] tolerance" in text and problem in text


def test_cli_step_auto_with_a_bad_tolerance_is_a_one_line_error(tmp_path):
    p = _scenario_file(tmp_path, "step = 0.01")
    r = subprocess.run([sys.executable, "-m", "uvms_fmu.app.cli", "run", str(p), "--step", "auto", "--tolerance", "-1"],
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "--tolerance" in lines[0] and "-1.0 rad" in lines[0] and str(p) in lines[0]
