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

SCN = "8.3.2_downwards_moving.toml"  # the arm moves for the first 10 s (thesis 8.3.2)


def _uvms_master(uvms_fmus, adaptive):
    scn = scenario.load_scenario(SCN)
    spec = read_ssd(uvms_fmus / SSD_NAME)
    return Master(
        spec,
        order=["vehicle", "coupling", "arm"],
        record=scenario.RECORD,
        parameter_overrides=scenario.fmu_parameters(scn, spec, scn.coupling),
        adaptive=adaptive,
    )


def test_auto_step_meets_its_tolerance_against_the_reference(uvms_fmus):
    scn = scenario.load_scenario(SCN)
    T, tol = 4.0, 1e-5
    m = _uvms_master(uvms_fmus, AdaptiveStep(tolerance=tol, vars=scenario.AUTO_VARS))  # as scenario.run sets it
    res = m.run(T, "auto")
    # rows on the fixed 10 ms output grid, comparable with a fixed-step run
    assert np.allclose(res["time"], np.linspace(0.0, T, 401), rtol=0, atol=1e-12)
    ref = scenario.reference(scn, t_eval=res["time"], stop_time=T)
    err = max(
        np.abs(res[f"vehicle.euler.{a}"] - ref[f"vehicle.euler.{a}"]).max() for i, a in ((0, "roll"), (1, "pitch"))
    )
    assert err <= tol, err
    # not trivially accurate: the vehicle pitches by more than 1000 tolerances; and the step
    # grew beyond the fixed 10 ms (fewer than half the 400 fixed steps)
    assert np.abs(res["vehicle.euler.pitch"]).max() > 1000 * tol
    assert len(m.auto_step.accepted) < 200


def test_rejected_steps_roll_back_completely(uvms_fmus):
    T = 2.0
    opt = AdaptiveStep(tolerance=1e-7, vars=scenario.AUTO_VARS, h_initial=0.1)  # 0.1 s is far too long: rejected
    m = _uvms_master(uvms_fmus, opt)
    res = m.run(T, "auto")
    acc, rej = m.auto_step.accepted, m.auto_step.rejected
    assert len(rej) >= 1 and rej[0] == (0.0, 0.1)
    assert abs(sum(h for _, h in acc) - T) < 1e-9 and len({h for _, h in acc}) > 3  # the step varied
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


@pytest.mark.parametrize(
    "extra,problem",
    [
        ('step = "auto"', "missing"),
        ('step = "auto"\ntolerance = 0.0', "0.0 rad"),
        ('step = "auto"\ntolerance = -1e-5', "-1e-05 rad"),
        ('step = "auto"\ntolerance = 0.5', "0.5 rad"),
        ('step = "auto"\ntolerance = "tight"', "'tight' rad"),
        ("step = 0.01\ntolerance = 1e-5", 'only with step = "auto"'),
    ],
)
def test_bad_tolerance_names_file_field_value_and_unit(tmp_path, extra, problem):
    p = _scenario_file(tmp_path, extra)
    with pytest.raises(ScenarioError) as e:
        scenario.load_scenario(p)
    text = str(e.value)
    assert str(p) in text and "[scenario] tolerance" in text and problem in text


def test_cli_step_auto_with_a_bad_tolerance_is_a_one_line_error(tmp_path):
    p = _scenario_file(tmp_path, "step = 0.01")
    r = subprocess.run(
        [sys.executable, "-m", "uvms_fmu.app.cli", "run", str(p), "--step", "auto", "--tolerance", "-1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "--tolerance" in lines[0] and "-1.0 rad" in lines[0] and str(p) in lines[0]


def test_three_point_wrench_rate_on_an_uneven_grid():
    """For a quadratic wrench F(t) the rate is the slope whose linear wrench has the quadratic's
    impulse over the coming step (taken as long as the last), on an even grid (the thesis-case
    formula) and an uneven one (step = "auto"): exact, from the formula's definition."""
    from uvms_fmu.physics.manipulator import wrench_rate_three_point

    a, b, c = np.arange(1.0, 7.0), np.linspace(-2.0, 3.0, 6), np.linspace(0.5, -0.7, 6)
    F = lambda t: a + b * t + c * t**2  # noqa: E731
    for t2, t1, t0 in ((0.8, 0.9, 1.0), (0.6, 0.9, 1.0), (0.95, 0.97, 1.0)):
        h = t0 - t1
        rate = wrench_rate_three_point(t0, F(t0), (t1, F(t1)), (t2, F(t2)))
        impulse = a * h + b * (t0 + h) ** 2 / 2 - b * t0**2 / 2 + c * ((t0 + h) ** 3 - t0**3) / 3
        assert np.allclose(F(t0) * h + rate * h**2 / 2, impulse, rtol=1e-12, atol=1e-12)


def test_vehicle_mid_step_inertia_follows_a_varying_step(model):
    """With interface inertia and extrapolation the vehicle uses the locked inertia at mid-step,
    extrapolated from the last two values over the previous step's length: for an inertia linear
    in time the extrapolation is exact whatever the two step lengths (here checked through the
    step's result against the exact mid-step inertia)."""
    from uvms_fmu.physics import vehicle as veh

    x = np.concatenate([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.1, 0.0, 0.05, 0.0, 0.02, 0.0]])
    M0, dM = np.diag([80.0, 90.0, 100.0, 5.0, 6.0, 7.0]), np.diag([4.0, -3.0, 2.0, 0.5, -0.4, 0.3])  # per s
    w, tau = np.zeros(6), np.zeros(6)
    h_prev, h = 0.02, 0.05
    M_prev, M_now = M0, M0 + h_prev * dM

    def step(M_b, M_prev, h_prev=None):
        """One vehicle step with interface inertia and the arm-provided rate (extrapolation 2)."""
        return veh.manipulator_coupled_step(
            model.vehicle,
            x,
            h,
            1,
            tau,
            w,
            np.zeros(3),
            interface=True,
            extrapolation=2,
            w_prev=None,
            M_b=M_b,
            M_prev=M_prev,
            w_rate=np.zeros(6),
            h_prev=h_prev,
        )

    out = step(M_now, M_prev, h_prev)
    M_mid = M_now + 0.5 * h * dM
    # the same step with the exact mid-step inertia given directly (no previous value: M_b is used as it is)
    exact = step(M_mid, None)
    for got, want in ((out[0], exact[0]), (out[2], exact[2])):  # state and end-of-step acceleration
        assert np.allclose(got, want, rtol=1e-12, atol=1e-15)
    assert np.abs(out[2]).max() > 1e-3  # the step does accelerate (restoring and damping)
    # the equal-step formula (1.5 M_b - 0.5 M_prev) is what the same call gives with h_prev = h
    out_eq, eq = step(M_now, M_prev, h), step(1.5 * M_now - 0.5 * M_prev, None)
    assert np.array_equal(out_eq[0], eq[0]) and np.array_equal(out_eq[2], eq[2])


def test_a_step_failing_at_h_min_is_a_clear_error(uvms_fmus):
    """A tolerance no step can meet (1e-15 rad, below the round-off of the 0.5 rad-scale angles
    times the step's share) stops the run at t = 0 with StepSizeError naming the variable."""
    from uvms_fmu.errors import StepSizeError

    m = _uvms_master(uvms_fmus, AdaptiveStep(tolerance=1e-15, vars=scenario.AUTO_VARS, h_min=0.005, h_initial=0.01))
    with pytest.raises(StepSizeError) as e:
        m.run(1.0, "auto")
    err = e.value
    assert err.time == 0.0 and err.step == pytest.approx(0.005) and err.variable in scenario.AUTO_VARS
    assert "h_min = 0.005 s" in str(err) and len(err.results) == 1  # the row at t = 0


def test_steps_end_on_the_breakpoints(uvms_fmus):
    """A breakpoint (a kink of an input, e.g. the end of the arm's constant-rate motion) ends a
    macro step: the step is cut to land on it (exactly: the next starts at the breakpoint
    itself), no accepted step straddles it, and the controller's step after it is the one it
    had before the cut (the run: 8.3.2 over 1 s, the arm moving, a breakpoint put at 0.555 s,
    off the 10 ms grid and off the steps the run would take)."""
    opt = AdaptiveStep(tolerance=1e-5, vars=scenario.AUTO_VARS, breakpoints=(0.555, 7.0))  # 7 s: beyond the run
    m = _uvms_master(uvms_fmus, opt)
    res = m.run(1.0, "auto")
    acc = m.auto_step.accepted
    assert abs(sum(h for _, h in acc) - 1.0) < 1e-9 and len(res) == 101
    starts = [t for t, _ in acc]
    assert 0.555 in starts  # a step starts exactly on it
    assert not any(t < 0.555 < t + h - 1e-12 for t, h in acc)  # none across it
    k = starts.index(0.555)
    assert abs(acc[k - 1][0] + acc[k - 1][1] - 0.555) < 1e-12 and acc[k][1] > acc[k - 1][1]
