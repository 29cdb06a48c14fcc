"""Thrust allocation over Minerva 2's seven fixed thrusters (Tables 1.3-1.4).

``tau = T f`` with ``T`` the (6, 7) thrust configuration matrix of :mod:`uvms_fmu.physics.thrusters`
(``VehicleModel.T_thr``), ``tau`` (6,) N, N m in b at CO, ``f`` (7,) N, each bounded
``|f_i| <= f_max_i``.

Two regimes (Fossen 2011, section 12.3, "Control allocation"):

1. *Unconstrained*: the weighted pseudo-inverse (Fossen 2011, section 12.3.2, explicit solution
   by Lagrange multipliers) ::

       f = T_W^+ tau,   T_W^+ = W_f^-1 T^T (T W_f^-1 T^T)^-1

   solves ``min f^T W_f f  s.t.  T f = tau`` exactly (``T`` has full row rank 6, one-dimensional
   null space). It is used whenever it respects every bound; then the wrench is met exactly.

2. *Saturated*: if some ``|f_i| > f_max_i``, the box-constrained least-squares problem ::

       min_f  ||T f - tau||^2_{W_tau} + epsilon ||f||^2_{W_f}    s.t.  -f_max <= f <= f_max

   i.e. ``min ||A f - b||^2`` with ``A = [W_tau^1/2 T; epsilon^1/2 W_f^1/2]``,
   ``b = [W_tau^1/2 tau; 0]``. With ``epsilon`` small (``allocation_regularisation``, 1e-6) this
   is the lexicographic order "wrench error first, then thrust" to O(epsilon): the wrench error
   of the weighted sum exceeds the lexicographic optimum by a relative O(epsilon). ``A`` has full
   column rank, so the problem is strictly convex and has one solution; as epsilon -> 0 the
   unconstrained solution of the weighted sum tends to ``T_W^+ tau``, so the two regimes join
   continuously up to O(epsilon).

Why a hand-written active-set solver (:func:`bounded_least_squares`) and not a library:
the allocation runs inside the controller FMU, whose host may have numpy only. ``scipy``'s
``lsq_linear`` (BVLS/TRF), ``quadprog``, ``qpsolvers`` and ``osqp`` are all installable on a
development machine but would add a compiled dependency to every FMU host, and OSQP (ADMM) is
only accurate to its tolerance (1e-3 relative by default), worse than needed for a test against
an independent solution at 1e-6. With seven variables an active-set method on the bounds (the
primal method of Nocedal & Wright 2006, algorithm 16.3, specialised to box constraints; the same
working-set idea as Stark & Parker's 1995 BVLS) terminates in a few iterations with the exact
KKT point up to rounding, costs one 13 x k least-squares solve per iteration, and has no
tolerance to tune. ``tests/test_control.py`` checks it against ``scipy.optimize.lsq_linear``
and against brute-force enumeration of all 3^7 active sets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AllocationResult:
    """Result of :func:`allocate`.

    f: (7,) N thruster forces; tau_achieved: (6,) N, N m, ``T f`` in b at CO; saturated: (7,)
    bool, ``|f_i| >= (1 - tol) f_max_i``; constrained: the bounded solve was used (the weighted
    pseudo-inverse violated a bound); iterations: active-set iterations (0 if unconstrained).
    """

    f: np.ndarray
    tau_achieved: np.ndarray
    saturated: np.ndarray
    constrained: bool
    iterations: int


def weighted_pseudo_inverse(T: np.ndarray, thrust_weight: np.ndarray | None = None) -> np.ndarray:
    """``T_W^+ = W_f^-1 T^T (T W_f^-1 T^T)^-1`` (7, 6) for T (6, 7) of full row rank.

    thrust_weight: (7,) diagonal of ``W_f`` (1/N^2), default ones. ``T T_W^+ = I_6``.
    """
    T = np.asarray(T, float)
    w = np.ones(T.shape[1]) if thrust_weight is None else np.asarray(thrust_weight, float)
    if np.any(w <= 0):
        raise ValueError("thrust weights must be > 0")
    Winv_Tt = T.T / w[:, None]
    return Winv_Tt @ np.linalg.inv(T @ Winv_Tt)


def bounded_least_squares(
    A: np.ndarray,
    b: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iterations: int = 50,
    x0: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """``min ||A x - b||^2  s.t.  lower <= x <= upper`` by a primal active-set method (numpy only).

    A: (m, n) of full column rank (strictly convex problem); b: (m,); lower, upper: (n,) with
    lower <= upper. Returns ``(x, iterations)``. Raises RuntimeError if ``max_iterations`` is
    reached (does not happen for a strictly convex problem barring rounding-induced cycling).

    Method (Nocedal & Wright 2006, algorithm 16.3 for box constraints): keep a feasible x and a
    working set of variables fixed at a bound. Each iteration solves the least-squares problem in
    the free variables; if that point is feasible, check the sign of the gradient
    ``g = A^T (A x - b)`` at the fixed variables (KKT: ``g_i >= 0`` at a lower bound,
    ``g_i <= 0`` at an upper bound) and release the most violating one, or stop; if it is not
    feasible, step towards it until the first bound is hit and fix that variable.
    """
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    n = A.shape[1]
    if np.any(lo > hi):
        raise ValueError("lower bound above upper bound")
    if x0 is None:
        x0 = np.linalg.lstsq(A, b, rcond=None)[0]
    x = np.clip(x0, lo, hi)
    # working set: -1 at lower, +1 at upper, 0 free
    ws = np.zeros(n, dtype=int)
    ws[x <= lo] = -1
    ws[x >= hi] = 1
    ws[lo == hi] = -1
    scale = max(1.0, float(np.abs(A.T @ b).max()), float(np.abs(A).max() ** 2 * np.abs(x).max()))
    gtol = 1e-12 * scale * n
    for it in range(1, max_iterations + 1):
        free = ws == 0
        x_trial = x.copy()
        x_trial[ws == -1] = lo[ws == -1]
        x_trial[ws == 1] = hi[ws == 1]
        if free.any():
            r = b - A[:, ~free] @ x_trial[~free]
            x_trial[free] = np.linalg.lstsq(A[:, free], r, rcond=None)[0]
        d = x_trial - x
        below = free & (x_trial < lo)
        above = free & (x_trial > hi)
        if not (below.any() or above.any()):
            x = x_trial
            g = A.T @ (A @ x - b)
            viol = np.where(ws == -1, -g, np.where(ws == 1, g, 0.0))
            viol[lo == hi] = 0.0
            j = int(np.argmax(viol))
            if viol[j] <= gtol:
                return x, it
            ws[j] = 0
            continue
        # step length to the first bound
        alpha = np.ones(n)
        alpha[below] = (lo[below] - x[below]) / d[below]
        alpha[above] = (hi[above] - x[above]) / d[above]
        blocking = below | above
        a = float(np.clip(alpha[blocking].min(), 0.0, 1.0))
        x = x + a * d
        hit = blocking & (alpha <= a + 1e-15)
        ws[hit & below] = -1
        ws[hit & above] = 1
        x = np.clip(x, lo, hi)
    raise RuntimeError(f"bounded_least_squares: no convergence in {max_iterations} iterations")


def allocate(
    T: np.ndarray,
    tau: np.ndarray,
    f_max: float | np.ndarray,
    thrust_weight: np.ndarray | None = None,
    wrench_weight: np.ndarray | None = None,
    regularisation: float = 1e-6,
    saturation_tolerance: float = 1e-9,
    max_iterations: int = 50,
    T_pinv: np.ndarray | None = None,
) -> AllocationResult:
    """Thruster forces for the commanded wrench (module docstring for the two regimes).

    T: (6, 7) configuration matrix; tau: (6,) N, N m commanded wrench in b at CO; f_max: scalar
    or (7,) N, symmetric bounds; thrust_weight: (7,) 1/N^2 (``W_f``); wrench_weight: (6,)
    1/N^2, 1/(N m)^2 (``W_tau``); regularisation: epsilon (-); T_pinv: precomputed
    :func:`weighted_pseudo_inverse` for the same thrust weights (saves a 6x6 inverse per call).
    """
    T = np.asarray(T, float)
    tau = np.asarray(tau, float)
    n = T.shape[1]
    fmax = np.broadcast_to(np.asarray(f_max, float), (n,)).copy()
    if np.any(fmax <= 0):
        raise ValueError("f_max must be > 0")
    wf = np.ones(n) if thrust_weight is None else np.asarray(thrust_weight, float)
    wt = np.ones(T.shape[0]) if wrench_weight is None else np.asarray(wrench_weight, float)
    P = weighted_pseudo_inverse(T, wf) if T_pinv is None else T_pinv
    f = P @ tau
    limit = (1.0 - saturation_tolerance) * fmax
    if np.all(np.abs(f) <= fmax):
        return AllocationResult(f, T @ f, np.abs(f) >= limit, False, 0)
    sw, sf = np.sqrt(wt), np.sqrt(regularisation * wf)
    A = np.vstack([sw[:, None] * T, np.diag(sf)])
    b = np.concatenate([sw * tau, np.zeros(n)])
    f, it = bounded_least_squares(A, b, -fmax, fmax, max_iterations, x0=f)
    return AllocationResult(f, T @ f, np.abs(f) >= limit, True, it)


def single_dof_capacity(T: np.ndarray, f_max: float | np.ndarray) -> np.ndarray:
    """Largest ``|tau_i|`` (6,) N, N m the thrusters give in DOF i alone if the other DOFs were
    free: ``sum_j |T_ij| f_max_j`` (an upper bound of the attainable set's extent along axis i)."""
    T = np.asarray(T, float)
    fmax = np.broadcast_to(np.asarray(f_max, float), (T.shape[1],))
    return np.abs(T) @ fmax


__all__ = ["AllocationResult", "allocate", "bounded_least_squares", "weighted_pseudo_inverse", "single_dof_capacity"]
