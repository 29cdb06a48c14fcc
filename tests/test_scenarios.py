"""The five thesis scenarios (ch. 8) co-simulated through the FMUs and the project's master,
against the monolithic reference of the physics core (uvms_fmu.reference, an independent
solution of the coupled equations of ch. 6 with DOP853 at rtol 1e-10).

Tolerances at the default 10 ms macro step come from the one-step delay of the coupling
(measured on 2026-12-13: 0.8e-4 to 1.5e-4 rad in pitch, 2.2e-3 rad in the yaw that drifts to
2.5 rad in 8.2.2, 0.9 cm in position); each is set at about twice the measured value.
"""
import numpy as np
import pytest

from uvms_fmu import scenario
from uvms_fmu.system import SSD_NAME

SCENARIOS = [p.name for p in scenario.list_scenarios()]
TOL_ANGLE = {"roll": 3e-4, "pitch": 3e-4, "yaw": 5e-3}  # rad
TOL_POS = 0.02  # m


def test_five_thesis_scenarios_exist():
    secs = sorted(scenario.load_scenario(p).thesis_section for p in SCENARIOS)
    assert secs == ["8.1", "8.2.1", "8.2.2", "8.3.1", "8.3.2"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_agrees_with_monolithic_reference(uvms_fmus, name):
    scn = scenario.load_scenario(name)
    res = scenario.run(scn, system=uvms_fmus / SSD_NAME, progress=False)
    ref = scenario.reference(scn, t_eval=res["time"])
    eul = ref.euler
    for i, a in enumerate(("roll", "pitch", "yaw")):
        err = np.abs(res[f"vehicle.euler.{a}"] - eul[:, i]).max()
        assert err < TOL_ANGLE[a], (a, err)
    pos = np.column_stack([res[f"vehicle.position_ned.{c}"] for c in ("north", "east", "down")])
    assert np.abs(pos - ref.p_n).max() < TOL_POS
    # and the response is not trivial: the UVMS sinks (every case of ch. 8) and pitches
    assert res["vehicle.position_ned.down"][-1] > 10.0
    assert np.abs(res["vehicle.euler.pitch"]).max() > 0.03


def test_error_shrinks_with_the_macro_step(uvms_fmus):
    """8.3.2 over 20 s: the max pitch error against the reference falls about linearly with the
    macro step (one-step delay: first order; accepted order 0.8-1.3)."""
    scn = scenario.load_scenario("8.3.2_downwards_moving.toml")
    errs = []
    for h in (0.04, 0.02, 0.01):
        res = scenario.run(scn, system=uvms_fmus / SSD_NAME, step=h, stop_time=20.0, progress=False)
        ref = scenario.reference(scn, t_eval=res["time"], stop_time=20.0)
        errs.append(np.abs(res["vehicle.euler.pitch"] - ref.euler[:, 1]).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 0.8) & (orders < 1.3)), (errs, orders)
