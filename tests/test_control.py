"""DP controller numpy layer (issue 10): allocation, tuning/closed loop, reference model,
thruster dynamics, disturbance observer, anti-windup.

Where each expected value comes from is stated per test: analytic formulas (pseudo-inverse,
KKT system, partial-fraction step responses), independent solvers (scipy.optimize.lsq_linear,
brute-force enumeration of active sets, scipy.linalg.expm), or simulation with
:mod:`uvms_fmu.physics.vehicle`.
"""

import itertools
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import lsq_linear

from uvms_fmu.physics import control as ctl
from uvms_fmu.physics import vehicle as veh
from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.params import load_parameters
from uvms_fmu.physics.rotations import quat_to_euler


@pytest.fixture(scope="module")
def vm():
    return veh.VehicleModel.from_parameters(load_parameters())


@pytest.fixture(scope="module")
def dp():
    return ctl.load_dp_parameters()


def _stacked(T, tau, eps, wf=None, wt=None):
    wf = np.ones(7) if wf is None else wf
    wt = np.ones(6) if wt is None else wt
    A = np.vstack([np.sqrt(wt)[:, None] * T, np.diag(np.sqrt(eps * wf))])
    b = np.concatenate([np.sqrt(wt) * tau, np.zeros(7)])
    return A, b


# ------------------------------------------------------------------------------ allocation
def test_allocation_unsaturated_equals_pseudo_inverse(vm, rng):
    """Nothing saturates: f = T^T (T T^T)^-1 tau (Moore-Penrose, numpy.linalg.pinv) to 1e-10 N,
    T f = tau to 1e-10; with weights, f solves the KKT system [[W, T^T], [T, 0]] [f; l] = [0; tau]."""
    T = vm.T_thr
    for _ in range(20):
        tau = rng.normal(size=6) * np.array([200, 200, 200, 100, 100, 100])
        r = ctl.allocate(T, tau, vm.f_max)
        assert not r.constrained and not r.saturated.any()
        assert np.allclose(r.f, np.linalg.pinv(T) @ tau, rtol=0, atol=1e-10)
        assert np.allclose(r.tau_achieved, tau, rtol=0, atol=1e-10)
        w = rng.uniform(0.5, 2.0, 7)
        rw = ctl.allocate(T, tau, vm.f_max, thrust_weight=w)
        K = np.block([[np.diag(w), T.T], [T, np.zeros((6, 6))]])
        f_kkt = np.linalg.solve(K, np.concatenate([np.zeros(7), tau]))[:7]
        assert np.allclose(rw.f, f_kkt, rtol=0, atol=1e-10)


def _saturating_taus(rng, n):
    return [rng.normal(size=6) * np.array([2500, 2500, 2500, 1500, 1500, 3000]) for _ in range(n)]


def test_allocation_saturated_equals_lsq_linear(vm, dp, rng):
    """Something saturates: the active-set solve equals scipy.optimize.lsq_linear (BVLS, tight
    tolerance, test-only) on the same regularised problem to 1e-6 N; bounds respected to 1e-12 N;
    the saturation flag marks exactly the thrusters at a bound."""
    T, fmax, eps = vm.T_thr, vm.f_max, dp["allocation_regularisation"].value
    n_sat = 0
    for tau in _saturating_taus(rng, 40):
        r = ctl.allocate(T, tau, fmax, regularisation=eps)
        A, b = _stacked(T, tau, eps)
        ref = lsq_linear(A, b, bounds=(-fmax, fmax), method="bvls", tol=1e-15, lsmr_tol=None, max_iter=500)
        assert np.max(np.abs(r.f)) <= fmax + 1e-12
        if r.constrained:
            n_sat += 1
            assert np.allclose(r.f, np.clip(ref.x, -fmax, fmax), rtol=0, atol=1e-6)
            assert r.saturated.any()
        assert np.array_equal(r.saturated, np.abs(r.f) >= fmax * (1 - 1e-9))
        assert np.allclose(r.tau_achieved, T @ r.f, rtol=0, atol=1e-9)
    assert n_sat >= 30  # the test really exercises the bounded solve


def test_allocation_saturated_equals_brute_force(vm, rng):
    """Second independent solution: enumerate all 3^7 assignments (free / lower / upper) of the
    bounds, solve each equality-constrained least-squares problem, keep the feasible one of least
    cost; equal to the active-set result to 1e-6 N."""
    T, fmax, eps = vm.T_thr, vm.f_max, 1e-6
    for tau in _saturating_taus(rng, 3):
        A, b = _stacked(T, tau, eps)
        best, best_cost = None, np.inf
        for pattern in itertools.product((-1, 0, 1), repeat=7):
            p = np.array(pattern)
            x = np.where(p == -1, -fmax, np.where(p == 1, fmax, 0.0))
            free = p == 0
            if free.any():
                x[free] = np.linalg.lstsq(A[:, free], b - A[:, ~free] @ x[~free], rcond=None)[0]
            if np.any(np.abs(x) > fmax * (1 + 1e-12)):
                continue
            cost = float(np.sum((A @ x - b) ** 2))
            if cost < best_cost:
                best, best_cost = x, cost
        r = ctl.allocate(T, tau, fmax, regularisation=eps)
        assert r.constrained
        assert np.allclose(r.f, best, rtol=0, atol=1e-6)


def test_allocation_prefers_wrench_then_thrust(vm, rng):
    """When the wrench is attainable but the pseudo-inverse violates a bound, the weighted sum
    approximates the lexicographic optimum: wrench error below 1e-2 N (epsilon 1e-6 times thrusts
    of 1e3 N, module docstring), and f equal to the exact lexicographic solution (minimum norm
    on the line f* + s n of the null space n of T, inside the box: a 1-D problem solved in closed
    form) to 0.05 N."""
    T, fmax = vm.T_thr, vm.f_max
    n = np.linalg.svd(T)[2][-1]  # null vector
    P = np.linalg.pinv(T)
    found = 0
    for _ in range(2000):
        f0 = rng.uniform(-fmax, fmax, 7)
        tau = T @ f0
        if np.max(np.abs(P @ tau)) <= fmax:
            continue
        found += 1
        r = ctl.allocate(T, tau, fmax)
        assert r.constrained
        assert np.linalg.norm(r.tau_achieved - tau) < 1e-2
        # exact lexicographic: f = f0 + s n, |f| <= fmax, min |f|^2
        lo_s = np.max(np.where(n > 0, (-fmax - f0) / n, (fmax - f0) / n))
        hi_s = np.min(np.where(n > 0, (fmax - f0) / n, (-fmax - f0) / n))
        s = np.clip(-(n @ f0) / (n @ n), lo_s, hi_s)
        assert np.allclose(r.f, f0 + s * n, rtol=0, atol=0.05)
        if found >= 10:
            break
    assert found >= 10


def test_bounded_least_squares_interior_and_degenerate(rng):
    """Unconstrained optimum inside the box -> the plain least-squares solution (1e-12); a box
    of zero width fixes the variable."""
    A = rng.normal(size=(10, 4))
    b = rng.normal(size=10)
    x_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    x, _ = ctl.bounded_least_squares(A, b, x_ls - 1, x_ls + 1)
    assert np.allclose(x, x_ls, atol=1e-12)
    lo, hi = np.full(4, -10.0), np.full(4, 10.0)
    lo[2] = hi[2] = 0.3
    x, _ = ctl.bounded_least_squares(A, b, lo, hi)
    assert x[2] == 0.3
    ref = lsq_linear(A, b, bounds=(lo - np.r_[0, 0, 1e-15, 0], hi), method="bvls", tol=1e-15)
    assert np.allclose(x, ref.x, atol=1e-9)


# ------------------------------------------------------------------------------ thruster dynamics
def test_thruster_step_exact_against_fine_integration():
    """Exact lag + rate limit against explicit Euler of f_dot = clip((f_cmd - f)/T, -r, r) with
    1e-5 s steps (error O(1e-5 r) = 0.03 N): agreement to 0.05 N over 1 s; the rate limit holds
    (|f_next - f| <= r h); the pure lag equals f_cmd + (f - f_cmd) exp(-h/T) to 1e-9 N."""
    Tf, r = 0.2, 2500.0
    f = np.array([0.0, 0.0, 500.0, -900.0, 100.0, 0.0, 10.0])
    fc = np.array([1000.0, -50.0, -1000.0, 900.0, 100.0, 400.0, -300.0])
    x = f.copy()
    dt = 1e-5
    for _ in range(100000):
        x = x + dt * np.clip((fc - x) / Tf, -r, r)
    assert np.allclose(ctl.thruster_step(f, fc, 1.0, Tf, r), x, rtol=0, atol=0.05)
    for h in (0.01, 0.05, 0.3):
        fn = ctl.thruster_step(f, fc, h, Tf, r)
        assert np.all(np.abs(fn - f) <= r * h * (1 + 1e-12))
    fl = ctl.thruster_step(f, fc, 0.3, Tf, np.inf)
    assert np.allclose(fl, fc + (f - fc) * math.exp(-0.3 / Tf), rtol=0, atol=1e-9)
    # composition: two half steps = one step (exact solution of an autonomous ODE)
    assert np.allclose(
        ctl.thruster_step(ctl.thruster_step(f, fc, 0.15, Tf, r), fc, 0.15, Tf, r),
        ctl.thruster_step(f, fc, 0.3, Tf, r),
        rtol=0,
        atol=1e-9,
    )


# ------------------------------------------------------------------------------ reference model
def _ref_cfg(dp, **kw):
    c = ctl.ReferenceModelConfig(
        dp["reference_omega"].value,
        dp["reference_zeta"].value,
        dp["reference_velocity_max"].value,
        dp["reference_acceleration_max"].value,
        dp["reference_substep_ratio"].value,
    )
    from dataclasses import replace

    return replace(c, **kw)


def test_reference_model_limits_and_convergence(dp):
    """Setpoint steps of 20 m north, 2 m down and 90 deg heading: velocity and acceleration
    limits hold at every sample (1e-12) and are reached (north), and the reference reaches the
    setpoint (|error| < 1e-4 m, rad) with zero velocity (< 1e-4) after 200 s. Without the limits the first 1 m step
    follows the analytic third-order step response to 1 % of the step."""
    cfg = _ref_cfg(dp)
    s = ctl.reference_init(np.zeros(6))
    r = np.array([20.0, 0.0, 2.0, 0.0, 0.0, math.pi / 2])
    h = 0.05
    vmax_seen = np.zeros(6)
    amax_seen = np.zeros(6)
    for _ in range(4000):
        s = ctl.reference_step(cfg, s, r, h)
        assert np.all(np.abs(s.eta_d_dot) <= cfg.v_max + 1e-12)
        assert np.all(np.abs(s.eta_d_ddot) <= cfg.a_max + 1e-12)
        vmax_seen = np.maximum(vmax_seen, np.abs(s.eta_d_dot))
        amax_seen = np.maximum(amax_seen, np.abs(s.eta_d_ddot))
    assert np.allclose(s.eta_d, r, atol=1e-4) and np.allclose(s.eta_d_dot, 0, atol=1e-4)
    assert vmax_seen[0] == pytest.approx(cfg.v_max[0])  # the 20 m step does reach both limits
    assert amax_seen[0] == pytest.approx(cfg.a_max[0])
    big = np.full(6, 1e9)
    cfg_lin = _ref_cfg(dp, v_max=big, a_max=big)
    s = ctl.reference_init(np.zeros(6))
    t = np.arange(1, 801) * h
    xs = []
    for _ in t:
        s = ctl.reference_step(cfg_lin, s, np.r_[1.0, 0, 0, 0, 0, 0], h)
        xs.append(s.eta_d[0])
    x = cfg.omega[0] * t  # zeta = 1: omega^3 / (s + omega)^3, step 1 - exp(-x)(1 + x + x^2/2)
    assert cfg.zeta[0] == 1.0
    y = 1.0 - np.exp(-x) * (1.0 + x + 0.5 * x**2)
    assert np.max(np.abs(np.array(xs) - y)) < 0.01
    assert np.allclose(ctl.reference_model.linear_step_response(cfg.omega[0], 1.0, t), y, atol=1e-12)


def test_reference_model_heading_wraps(dp):
    """From 179 deg to -179 deg the reference turns the short way (2 deg), never below 179 deg."""
    cfg = _ref_cfg(dp)
    s = ctl.reference_init(np.r_[0, 0, 0, 0, 0, math.radians(179)])
    r = np.r_[0, 0, 0, 0, 0, math.radians(-179)]
    for _ in range(2000):
        s = ctl.reference_step(cfg, s, r, 0.05)
        psi = s.eta_d[5]
        assert abs(psi) >= math.radians(179) - 1e-9
    assert abs(ctl.wrap_angle(s.eta_d[5] - r[5])) < 1e-6


# ------------------------------------------------------------------------------ PID law
def test_pid_law_signs_feedforward_and_wrap(vm):
    """At the setpoint at rest the command is c g(eta) - tau_ff (the arm's wrench is subtracted);
    the yaw error at psi = 179 deg, psi_d = -179 deg is -2 deg (shortest), giving +K_p 2 deg of
    yaw moment; a preloaded integral supplies the requested wrench."""
    cfg = ctl.build_config(vm, use_reference_model=False)
    eta = np.r_[1.0, 2.0, 3.0, 0.05, -0.03, 0.4]
    ref = ctl.reference_init(eta)
    w = np.array([10.0, -20.0, 300.0, 40.0, -500.0, 6.0])
    tau, e = ctl.pid_wrench(cfg, eta, np.zeros(6), ref, np.zeros(6), tau_ff=w)
    assert np.allclose(tau, ctl.restoring(cfg, eta) - w, atol=1e-9)
    from uvms_fmu.physics.rotations import euler_to_rot

    assert np.allclose(
        ctl.restoring(cfg, eta), veh.restoring_force(vm.W, vm.B, vm.r_g, vm.r_b, euler_to_rot(*eta[3:])), atol=1e-9
    )
    eta2 = np.r_[0, 0, 0, 0, 0, math.radians(179)]
    ref2 = ctl.reference_init(np.r_[0, 0, 0, 0, 0, math.radians(-179)])
    tau2, e2 = ctl.pid_wrench(cfg, eta2, np.zeros(6), ref2, np.zeros(6))
    assert e2[5] == pytest.approx(math.radians(-2), abs=1e-12)
    assert tau2[5] == pytest.approx(cfg.gains.Kp[5] * math.radians(2), rel=1e-9)
    z = ctl.preload_integral(cfg, eta, w)
    tau3, _ = ctl.pid_wrench(cfg, eta, np.zeros(6), ref, z)
    assert np.allclose(tau3 - ctl.restoring(cfg, eta), w, atol=1e-9)


def test_tuning_rule_and_restoring_stiffness(vm, dp):
    """K_p = m w^2 - (1-c) G, K_d = 2 zeta w m - d, K_i = 0.1 w K_p, with G_44 = G_55 = -z_b B
    (Fossen 2011 section 4.1 for r_g = 0) to 1e-6 relative; the linearised characteristic
    polynomial divided by m is s^3 + 2 zeta w s^2 + w^2 s + 0.1 w K_p / m (0.1 w^3 if c = 1)."""
    G = ctl.restoring_stiffness(vm)
    assert G[3] == pytest.approx(-vm.r_b[2] * vm.B, rel=1e-6) and G[4] == pytest.approx(-vm.r_b[2] * vm.B, rel=1e-6)
    assert np.all(G[[0, 1, 2, 5]] == 0)
    w, z = dp["omega_n"].value, dp["zeta"].value
    m = np.diag(vm.M_RB + vm.M_A)
    for c in (np.ones(6), np.r_[1, 1, 1, 0, 0, 1]):
        g = ctl.tune_vehicle(vm, w, z, 0.1, c)
        assert np.allclose(g.Kp, m * w**2 - (1 - c) * G, rtol=1e-9)
        assert np.allclose(g.Kd, 2 * z * w * m - vm.D_L, rtol=1e-9)
        assert np.allclose(g.Ki, 0.1 * w * g.Kp, rtol=1e-9)
        mm, d, k = ctl.linearised_plant(vm, c)
        for i in range(6):
            _, den = ctl.closed_loop(mm[i], d[i], k[i], g.Kp[i], g.Kd[i], g.Ki[i])
            assert np.allclose(den / mm[i], [1, 2 * z[i] * w[i], w[i] ** 2, 0.1 * w[i] * g.Kp[i] / mm[i]], rtol=1e-9)
            if c[i] == 1:
                assert den[3] / mm[i] == pytest.approx(0.1 * w[i] ** 3, rel=1e-9)


def _simulate_dof(vm, cfg, i, step, k, t_end):
    """Decoupled linear DOF i: m x'' + d x' + k x + g0_i = tau_i (g0 = the model's restoring at
    rest, cancelled by the compensation when c_i = 1), exact ZOH discretisation over T_s (expm),
    controlled by dp_update with the real control law."""
    m = (vm.M_RB + vm.M_A)[i, i]
    d = vm.D_L[i]
    g0 = cfg.restoring_compensation[i] * ctl.restoring(cfg, np.zeros(6))[i]
    Ts = cfg.sample_period
    Ac = np.array([[0.0, 1.0], [-k / m, -d / m]])
    Bc = np.array([0.0, 1.0 / m])
    E = expm(np.block([[Ac, Bc[:, None]], [np.zeros((1, 3))]]) * Ts)
    Ad, Bd = E[:2, :2], E[:2, 2]
    x = np.zeros(2)
    sp = np.zeros(6)
    sp[i] = step
    st = ctl.dp_init(cfg, np.zeros(6))
    n = int(round(t_end / Ts))
    ys = np.empty(n + 1)
    ys[0] = 0.0
    for j in range(n):
        eta = np.zeros(6)
        nu = np.zeros(6)
        eta[i], nu[i] = x
        st = ctl.dp_update(cfg, st, j * Ts, eta, nu, sp)
        x = Ad @ x + Bd * (st.tau_cmd[i] - g0)
        ys[j + 1] = x[0]
    return np.arange(n + 1) * Ts, ys


def _metrics_from_samples(t, y, final, band=0.02):
    out = np.nonzero(np.abs(y - final) > band * abs(final))[0]
    ts = t[out[-1] + 1] if len(out) else 0.0
    return ts, max(0.0, y.max() / final - 1.0)


@pytest.mark.parametrize("dof,step,comp", [(2, 0.1, 1.0), (3, 0.02, 0.0)])
def test_step_matches_characteristic_polynomial(vm, dp, dof, step, comp):
    """Heave step 0.1 m (restoring compensated) and roll step 0.02 rad with the restoring
    *not* compensated (K_p = m w^2 - G_44): overshoot of the sampled PID on the linear decoupled
    model equals the one from the characteristic polynomial (tuning.step_metrics) to 0.3 percentage
    points and the 2 % settling time to 1 % (T_s = 2 ms: the zero-order hold's delay T_s/2 moves
    the poles by ~w T_s/2 = 0.15 %; settling is read off the 2 ms samples)."""
    c = np.ones(6)
    c[dof] = comp
    entries = ctl.load_dp_parameters(overrides={"sample_period": 2e-3, "restoring_compensation": c})
    cfg = ctl.build_config(vm, entries, use_reference_model=False)
    m, d, k = ctl.linearised_plant(vm, c)
    g = cfg.gains
    num, den = ctl.closed_loop(m[dof], d[dof], k[dof], g.Kp[dof], g.Kd[dof], g.Ki[dof])
    ref = ctl.step_metrics(num, den)
    t, y = _simulate_dof(vm, cfg, dof, step, k[dof], 1.5 * ref["settling_time"])
    ts, os = _metrics_from_samples(t, y, step)
    assert abs(os - ref["overshoot"]) < 3e-3
    assert ts == pytest.approx(ref["settling_time"], rel=0.01)
    # and the simulated trajectory equals the analytic step response (1 % of the step)
    assert np.max(np.abs(y - step * ctl.step_response(num, den, t))) < 0.01 * step


def test_loop_margins(vm, dp):
    """tuning.loop_margins: |L(j omega_c)| = 1 (1e-9), the phase margin equals pi + arg L there,
    the delay margin makes 1 + L e^(-j omega tau) vanish at omega_c (analytic, 1e-9); on a dense
    grid no frequency above omega_c has |L| >= 1. The 2026-12-14 figures of the pitch loop with
    the old omega_n = 1.5 rad/s (docs/station_keeping.md, before the retune): 2.40 rad/s, 70.1 deg."""
    m, d, k = ctl.linearised_plant(vm)
    for wn, wc_doc, pm_doc in ((1.5, 2.40, 70.1), (dp["omega_n"].value[4], None, None)):
        g = ctl.tune(m, d, k, np.full(6, wn), dp["zeta"].value, dp["ki_ratio"].value)
        for lag in (0.0, 0.2):
            r = ctl.loop_margins(m[4], d[4], k[4], g.Kp[4], g.Kd[4], g.Ki[4], lag)
            s = 1j * r["omega_c"]
            L = (g.Kp[4] + g.Kd[4] * s + g.Ki[4] / s) / ((m[4] * s + d[4]) * s + k[4]) / (lag * s + 1)
            assert abs(abs(L) - 1) < 1e-9
            assert abs(1 + L * np.exp(-s * r["delay_margin"])) < 1e-9
            w = np.linspace(r["omega_c"] * 1.001, 100 * r["omega_c"], 20000)
            sw = 1j * w
            Lw = (g.Kp[4] + g.Kd[4] * sw + g.Ki[4] / sw) / ((m[4] * sw + d[4]) * sw + k[4]) / (lag * sw + 1)
            assert np.all(np.abs(Lw) < 1)
            if wc_doc is not None and lag == 0.0:
                assert round(r["omega_c"], 2) == wc_doc and round(math.degrees(r["phase_margin"]), 1) == pm_doc


# ------------------------------------------------------------------------------ observer
def test_momentum_observer_converges_to_constant_disturbance(vm, dp):
    """Free vehicle (uvms_fmu.physics.vehicle.integrate, RK4) under a constant thrust and a constant
    external wrench, in a 0.3 m/s current: after 8 s (16 observer time constants in the slowest
    DOF) d_hat equals the external wrench to 0.1 % of its largest component; the first-order
    convergence d_hat = tau_ext (1 - exp(-K t)) holds at t = 0.5 s to 2 %."""
    K = dp["observer_gain"].value
    tau_ext = np.array([60.0, -40.0, 150.0, 30.0, -80.0, 20.0])
    tau_thr = np.array([20.0, 10.0, -30.0, 0.0, 5.0, -5.0])
    v_c = np.array([0.3, 0.0, 0.0])
    x = veh.initial_state()
    h = 0.01
    obs = ctl.observer_init(vm, x[3:7], x[7:], tau_thr, K, v_c)
    for j in range(800):
        x = veh.integrate(vm, x, h, 2, tau_thr + tau_ext, v_c)
        obs = ctl.observer_step(vm, obs, x[3:7], x[7:], tau_thr, h, K, v_c)
        if j == 49:
            assert np.allclose(
                obs.d_hat, tau_ext * (1 - np.exp(-K * 0.5)), rtol=0.02, atol=0.02 * np.abs(tau_ext).max() * 0.1
            )
    assert np.max(np.abs(obs.d_hat - tau_ext)) < 1e-3 * np.abs(tau_ext).max()
    # preload: starts at d_hat0
    o2 = ctl.observer_init(vm, x[3:7], x[7:], tau_thr, K, v_c, d_hat0=tau_ext)
    assert np.allclose(o2.d_hat, tau_ext)


# ------------------------------------------------------------------------------ closed loop, anti-windup
def _closed_loop(vm, cfg, tau_ext, t_end, x0=None, setpoint=None):
    x = veh.initial_state() if x0 is None else x0
    eta = np.r_[x[:3], quat_to_euler(x[3:7])]
    sp = eta.copy() if setpoint is None else setpoint
    st = ctl.dp_init(cfg, eta)
    Ts = cfg.sample_period
    zs = []
    for j in range(int(round(t_end / Ts))):
        eta = np.r_[x[:3], quat_to_euler(x[3:7])]
        st = ctl.dp_update(cfg, st, j * Ts, eta, x[7:], sp)
        zs.append(st.z.copy())
        x = veh.integrate(vm, x, Ts, 1, vm.T_thr @ st.f + tau_ext, np.zeros(3))
    return x, st, np.array(zs)


def _heave_with_allocation(vm, cfg, disturbance, t_end):
    """Decoupled linear heave (m w_dot + d w = Z_thr + Z_ext), the thrusters' heave force being
    the *allocated* one, (T f)_3, of the heave-only command; exact ZOH over T_s (expm)."""
    m, d = (vm.M_RB + vm.M_A)[2, 2], vm.D_L[2]
    Ts = cfg.sample_period
    E = expm(np.array([[0.0, 1.0, 0.0], [0.0, -d / m, 1.0 / m], [0.0, 0.0, 0.0]]) * Ts)
    x = np.zeros(2)
    st = ctl.dp_init(cfg, np.zeros(6))
    zs, sat = [], []
    for j in range(int(round(t_end / Ts))):
        eta, nu = np.zeros(6), np.zeros(6)
        eta[2], nu[2] = x
        st = ctl.dp_update(cfg, st, j * Ts, eta, nu, np.zeros(6))
        zs.append(st.z.copy())
        sat.append(st.saturated.any())
        x = E[:2, :2] @ x + E[:2, 2] * (st.tau_achieved[2] + disturbance)
    return np.array(zs), np.array(sat), x


def test_anti_windup_bounds_integral(vm, dp):
    """A 4 kN downward force on the linear heave model, more than the 2.7 kN the vertical
    thrusters give: the allocation saturates and |K_i z_i| never exceeds integral_limit_fraction
    x the single-DOF capacity (1e-9 relative), with conditional integration (default) and with
    clamping alone (which then holds it at the limit); without either
    (fraction 1, no conditional integration) the same run drives |K_i z| in heave past 1.5 x the
    default limit, so the bound is what holds it. With a 1 kN load (within capacity) nothing
    saturates for long and the integral settles to the load, K_i z = -1000 N (1 %)."""
    cfg = ctl.build_config(vm, dp, use_reference_model=False)
    zs, sat, _ = _heave_with_allocation(vm, cfg, 4000.0, 120.0)
    assert sat[-1]
    Kz = np.abs(zs * cfg.gains.Ki)
    assert np.all(Kz <= cfg.integral_limit * (1 + 1e-9))
    # clamping alone (conditional integration off) holds the integral at the limit exactly
    clamp = ctl.build_config(
        vm, ctl.load_dp_parameters(overrides={"conditional_integration": False}), use_reference_model=False
    )
    zc, _, _ = _heave_with_allocation(vm, clamp, 4000.0, 120.0)
    Kzc = np.abs(zc * clamp.gains.Ki)
    assert np.all(Kzc <= clamp.integral_limit * (1 + 1e-9))
    assert Kzc[:, 2].max() == pytest.approx(clamp.integral_limit[2], rel=1e-9)
    loose = ctl.build_config(
        vm,
        ctl.load_dp_parameters(overrides={"integral_limit_fraction": 1.0, "conditional_integration": False}),
        use_reference_model=False,
    )
    zs2, _, _ = _heave_with_allocation(vm, loose, 4000.0, 120.0)
    assert np.abs(zs2[:, 2] * loose.gains.Ki[2]).max() > 1.5 * cfg.integral_limit[2]
    zs3, sat3, x3 = _heave_with_allocation(vm, cfg, 1000.0, 300.0)
    assert not sat3[-100:].any()
    assert cfg.gains.Ki[2] * zs3[-1, 2] == pytest.approx(1000.0, rel=0.01)
    assert abs(x3[0]) < 1e-3


def test_dp_holds_position_against_constant_wrench(vm, dp):
    """Full nonlinear vehicle, DP at the default gains and T_s = 50 ms, a constant arm-like
    wrench (373 N down, 500 N m pitch, 200 N m roll): the integral removes the offset; after 150
    s position within 1 mm and attitude within 1e-3 rad of the start, no thruster saturated."""
    tau_ext = np.r_[0.0, 0.0, 373.0, 200.0, 500.0, 0.0]
    cfg = ctl.build_config(vm, dp)
    x, st, _ = _closed_loop(vm, cfg, tau_ext, 150.0)
    assert np.max(np.abs(x[:3])) < 1e-3
    assert np.max(np.abs(quat_to_euler(x[3:7]))) < 1e-3
    assert not st.saturated.any()


def test_dp_update_zero_order_hold(vm, dp):
    """Between samples dp_update returns the same state object (outputs held); at the sample
    instant it runs and schedules the next one T_s later."""
    cfg = ctl.build_config(vm, dp)
    st = ctl.dp_init(cfg, np.zeros(6))
    st1 = ctl.dp_update(cfg, st, 0.0, np.r_[0.1, 0, 0, 0, 0, 0], np.zeros(6), np.zeros(6))
    assert st1 is not st and st1.t_next == pytest.approx(cfg.sample_period)
    st2 = ctl.dp_update(cfg, st1, 0.5 * cfg.sample_period, np.r_[5.0, 0, 0, 0, 0, 0], np.zeros(6), np.zeros(6))
    assert st2 is st1
    assert st1.tau_cmd[0] == pytest.approx(-cfg.gains.Kp[0] * 0.1, rel=1e-9)


def test_dp_parameters_validated(tmp_path):
    """A dp.toml entry without a source, or with a wrong shape, is rejected naming the key."""
    text = ctl.DP_FILE.read_text()
    bad = text.replace('[ki_ratio]\nvalue = 0.1\nunit = "-"\n', '[ki_ratio]\nvalue = 0.1\nunit = "-"\nsource = ""\n', 1)
    bad = bad.replace(
        'source = "Fossen (2011), section 12.2 (PID pole placement for a mass-damper-spring system): K_i',
        'note = "x',
        1,
    )
    p = tmp_path / "dp.toml"
    p.write_text(bad)
    with pytest.raises(ParameterError, match="ki_ratio"):
        ctl.load_dp_parameters(p)
    with pytest.raises(ParameterError, match="omega_n"):
        ctl.load_dp_parameters(overrides={"omega_n": [1.0, 2.0]})


# ------------------------------------------------------------------------------------------ feed-forward
@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.7)])
def test_model_feedforward_at_rest_is_the_arms_wet_weight(euler):
    """Vehicle and arm at rest (drag off, no current): the predicted arm wrench at CO is the arm's
    weight in water, ``sum_i (m_i - rho V_i) g`` (Table 1.1: orion7r.mass_water), along the NED
    down axis seen in b: ``R_nb^T [0 0 W_wet]``; exact to rounding (1e-9 N). Any q (here the
    8.3.2 start, eq. 8.5) gives the same force (its moment depends on q)."""
    from uvms_fmu.physics.control.feedforward import model_wrench
    from uvms_fmu.physics.manipulator import ArmModel
    from uvms_fmu.physics.mount import MountModel
    from uvms_fmu.physics.rotations import euler_to_quat, euler_to_rot

    ps = load_parameters()
    arm = ArmModel.from_parameters(ps)
    mount = MountModel.from_parameters(ps)
    g = ps["environment.g"]
    q = np.radians([0, -60, 60, 0, -90, 0])
    tau = model_wrench(arm, mount, q, np.zeros(6), np.zeros(6), euler_to_quat(*euler), np.zeros(6), g)
    W_wet = g * float(np.sum(arm.wet_mass))
    expected = euler_to_rot(*euler).T @ np.array([0.0, 0.0, W_wet])
    np.testing.assert_allclose(tau[:3], expected, rtol=0, atol=1e-9)
    assert abs(W_wet - ps["orion7r.mass_water"] * g) < 1e-9 * W_wet
