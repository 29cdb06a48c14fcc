"""Tests of uvms_fmu.cosim.master on the toy two-mass + spring-damper system (tests/toy_fmus).

Reference solutions: the closed-form solution of the coupled linear ODE
(``toy_fmus.build_toys.closed_form``, itself checked against scipy's solve_ivp below) and
hand-written loops with the documented exchange semantics.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from toy_fmus.build_toys import C, K, M1, M2, V1_0, V2_0, X1_0, X2_0, cached_toys, closed_form, two_mass_system
from uvms_fmu.errors import CoSimulationError, InitializationError, IterationNotConvergedError, SystemDefinitionError
from uvms_fmu.cosim.master import IterationOptions, Master, simulate
from uvms_fmu.cosim.ssp import write_ssp_archive

T_END = 2.0


@pytest.fixture(scope="session")
def toys(tmp_path_factory) -> dict[str, Path]:
    return cached_toys(tmp_path_factory.getbasetemp())


@pytest.fixture(scope="session")
def spec(toys):
    return two_mass_system(toys)


def run(spec, h, ordering="gauss-seidel", T=T_END, **kw):
    return simulate(spec, T, h, ordering=ordering, progress=False, **kw)


def max_err(res) -> float:
    """Max abs position error (m) of both masses against the closed-form solution."""
    x1, _, x2, _ = closed_form(res["time"])
    return float(max(np.abs(res["mass1.x"] - x1).max(), np.abs(res["mass2.x"] - x2).max()))


def test_closed_form_reference_matches_scipy():
    def rhs(t, y):
        x1, v1, x2, v2 = y
        F = K * (x2 - x1) + C * (v2 - v1)
        return [v1, F / M1, v2, -F / M2]

    t = np.linspace(0, T_END, 201)
    sol = solve_ivp(rhs, (0, T_END), [X1_0, V1_0, X2_0, V2_0], t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    for a, b in zip(closed_form(t), sol.y):
        np.testing.assert_allclose(a, b, atol=1e-8)


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi", "jacobi-delayed"])
def test_orderings_converge_first_order_to_the_exact_solution(spec, ordering):
    # The masses integrate exactly for a force held over the step, so the error is the
    # coupling error of the scheme: first order for every non-iterated ordering.
    errs = [max_err(run(spec, h, ordering)) for h in (4e-3, 2e-3, 1e-3)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(0.8 <= p <= 1.3 for p in orders), (errs, orders)
    # observed at h = 1 ms: GS 0.026 m, Jacobi 0.0076 m, delayed 0.023 m (amplitude ~0.8 m)
    assert errs[-1] < 0.04


def test_jacobi_delayed_matches_hand_written_reference_loop(spec):
    h, n = 1e-3, 500
    res = run(spec, h, "jacobi-delayed", T=n * h)
    spring = lambda x1, v1, x2, v2: K * (x2 - x1) + C * (v2 - v1)
    x1, v1, x2, v2 = X1_0, V1_0, X2_0, V2_0
    # at t_0 the feedthrough outputs are resolved (the FMUs compute their calculated outputs in
    # initialisation mode and libcosim/ecos propagate them before the first step)
    F = spring(x1, v1, x2, v2)
    u_m1, u_m2, u_s = F, -F, (x1, v1, x2, v2)  # inputs set at t_0
    rows = [(F, x1, v1, x2, v2)]
    for _ in range(n):
        # every FMU steps with the inputs set at t_k ...
        a1, a2 = u_m1 / M1, u_m2 / M2
        x1, v1 = x1 + v1 * h + 0.5 * a1 * h * h, v1 + a1 * h
        x2, v2 = x2 + v2 * h + 0.5 * a2 * h * h, v2 + a2 * h
        F = spring(*u_s)  # stateless spring: f(inputs at t_k)
        # ... then outputs are copied to the connected inputs
        u_m1, u_m2, u_s = F, -F, (x1, v1, x2, v2)
        rows.append((F, x1, v1, x2, v2))
    ref = np.array(rows)
    for j, name in enumerate(["spring.F", "mass1.x", "mass1.v", "mass2.x", "mass2.v"]):
        np.testing.assert_allclose(res[name], ref[:, j], rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(res["spring.F2"], -res["spring.F"])


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
def test_feedthrough_is_resolved_within_each_communication_point(spec, ordering):
    res = run(spec, 1e-3, ordering, T=0.5, record=["mass1.a"])
    f = K * (res["mass2.x"] - res["mass1.x"]) + C * (res["mass2.v"] - res["mass1.v"])
    np.testing.assert_allclose(res["spring.F"], f, rtol=0, atol=1e-12)
    # the mass's own feedthrough output a = F/m follows its resolved input too
    np.testing.assert_allclose(res["mass1.a"], res["spring.F"] / M1, rtol=0, atol=1e-12)


def test_jacobi_delayed_spring_output_lags_one_step(spec):
    res = run(spec, 1e-3, "jacobi-delayed", T=0.5)
    f = K * (res["mass2.x"] - res["mass1.x"]) + C * (res["mass2.v"] - res["mass1.v"])
    np.testing.assert_allclose(res["spring.F"][1:], f[:-1], rtol=0, atol=1e-12)
    assert np.abs(res["spring.F"][1:] - f[1:]).max() > 1e-3


def test_gauss_seidel_matches_hand_written_reference_loop(spec):
    h, n = 1e-3, 300
    res = run(spec, h, "gauss-seidel", T=n * h)
    spring = lambda x1, v1, x2, v2: K * (x2 - x1) + C * (v2 - v1)
    x1, v1, x2, v2 = X1_0, V1_0, X2_0, V2_0
    for k in range(n):
        a1 = spring(x1, v1, x2, v2) / M1  # mass1 first, with current values
        x1, v1 = x1 + v1 * h + 0.5 * a1 * h * h, v1 + a1 * h
        a2 = -spring(x1, v1, x2, v2) / M2  # mass2 sees mass1's new state
        x2, v2 = x2 + v2 * h + 0.5 * a2 * h * h, v2 + a2 * h
    assert res["mass1.x"][-1] == pytest.approx(x1, abs=1e-12)
    assert res["mass2.v"][-1] == pytest.approx(v2, abs=1e-12)


def test_ssp_archive_runs_identically(spec, toys, tmp_path):
    fmus = {"mass1": toys["mass"], "mass2": toys["mass"], "spring": toys["spring"]}
    ssp = write_ssp_archive(spec, fmus, tmp_path / "sys.ssp")
    a = run(spec, 2e-3, "jacobi", T=0.2)
    b = run(ssp, 2e-3, "jacobi", T=0.2)
    assert a.dtype.names == b.dtype.names
    for n in a.dtype.names:
        np.testing.assert_array_equal(a[n], b[n])


def test_typed_parameters_are_applied(spec):
    # law = 1 (Integer): spring only, c ignored; enabled = False (Boolean): F = 0;
    # tag (String) must not be empty (checked in setup)
    r = run(spec, 1e-3, "jacobi", T=0.1, parameter_overrides={"spring.law": 1, "spring.tag": "linear"})
    np.testing.assert_allclose(r["spring.F"], K * (r["mass2.x"] - r["mass1.x"]), atol=1e-12)
    r = run(spec, 1e-3, "jacobi", T=0.1, parameter_overrides={"spring.enabled": False})
    assert np.all(r["spring.F"] == 0.0) and np.all(r["mass1.x"] == X1_0)
    with pytest.raises(InitializationError) as e:
        run(spec, 1e-3, "jacobi", T=0.1, parameter_overrides={"spring.tag": ""})
    assert e.value.instance == "spring" and e.value.variable == "tag"


@pytest.mark.parametrize(
    "override, match",
    [
        ({"spring.law": 0.5}, r"spring.law = 0.5: Integer variable needs an integer"),
        ({"spring.kk": 1.0}, r"has no variable 'kk'; did you mean 'k'"),
        ({"mass1.x": 1.0}, r"mass1.x = 1.0: variable has causality 'output'"),
        ({"spring.k": "stiff"}, r"spring.k = 'stiff': Real variable \(N/m\) needs a number"),
    ],
)
def test_bad_parameter_values_are_rejected_before_running(spec, override, match):
    with pytest.raises(SystemDefinitionError, match=match):
        Master(spec, parameter_overrides=override)


def test_setup_failure_names_the_parameter(spec):
    with pytest.raises(InitializationError) as e:
        run(spec, 1e-3, parameter_overrides={"mass2.m": -1.0})
    err = e.value
    assert err.instance == "mass2" and err.variable == "m" and err.time == 0.0
    assert "parameter 'm' = -1.0 kg must be > 0" in str(err) and "\n" not in str(err)
    assert len(err.results) == 0


def test_nan_input_stops_with_fmu_variable_time_and_partial_results(spec, tmp_path):
    csv = tmp_path / "partial.csv"
    with pytest.raises(CoSimulationError) as e:
        run(spec, 1e-3, "gauss-seidel", T=1.0, output_csv=csv, parameter_overrides={"spring.F_nan_time": 0.4995})
    err = e.value
    # the spring's output would be NaN from its communication point t = 0.5 s: the spring FMU
    # catches it at its source (TableSlave checks every output after a step) and fails its own
    # step from t = 0.499 s, so the NaN never reaches mass1
    assert (err.instance, err.variable, err.function) == ("spring", "F", "fmi2DoStep")
    assert err.time == pytest.approx(0.499, abs=1e-12)
    assert "'spring'" in str(err) and "'F' = nan" in str(err)
    res = err.results
    assert len(res) == 500 and res["time"][-1] == pytest.approx(0.499)
    assert np.isfinite(res["spring.F"]).all()
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(data) == 500
    np.testing.assert_array_equal(data["mass1x"], res["mass1.x"])


def test_iterated_mode_converges_tighter_than_jacobi(spec):
    h = 2e-3
    jac = max_err(run(spec, h, "jacobi"))
    it = run(spec, h, "jacobi", iterate=IterationOptions(rel_tol=1e-10, abs_tol=1e-12, max_iter=30, hold="mean"))
    err = max_err(it)
    # measured: Jacobi 1.5e-2 m, iterated (trapezoidal hold) 7.6e-5 m at h = 2 ms
    assert err < jac / 50, (err, jac)
    # the iterated scheme is second order: halving h divides the error by ~4
    err2 = max_err(
        run(spec, h / 2, "jacobi", iterate=IterationOptions(rel_tol=1e-10, abs_tol=1e-12, max_iter=30, hold="mean"))
    )
    assert 1.8 <= math.log2(err / err2) <= 2.2


def test_iteration_that_cannot_converge_raises(spec):
    with pytest.raises(IterationNotConvergedError) as e:
        run(spec, 1e-2, "jacobi", T=0.1, iterate=IterationOptions(rel_tol=0.0, abs_tol=1e-300, max_iter=3))
    err = e.value
    assert err.iterations == 3 and err.time == 0.0
    assert err.worst_variable in {"spring.F", "spring.F2", "mass1.x", "mass1.v", "mass2.x", "mass2.v"}
    assert err.change > err.threshold
    assert len(err.results) == 1  # only the initial point was completed


def test_interval_must_be_whole_steps(spec):
    with pytest.raises(ValueError, match="not a positive whole number of steps"):
        run(spec, 0.3, T=1.0)
