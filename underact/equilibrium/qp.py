r"""The SQP step: the QP ``min ½dᵀWd + gᵀd  s.t.  J d = −τ c,  lo ≤ d ≤ hi`` for a batch of rows.

Solved exactly wherever possible (docs/derivations.md, "The equilibrium solver"):

1. the equality-constrained step, one KKT solve (:func:`~underact.equilibrium.kkt.solve_kkt`);
   where it stays in the box that is the step;
2. where it leaves the box, the limits it crosses are held by an active-set iteration
   (:func:`box_step`), each pass a KKT solve with the held coordinates at their bounds;
3. only the rows that neither settles go to ProxSuite (:func:`proxsuite_step`), whose active
   set is then *polished*: re-solved exactly by KKT with those coordinates at their bounds.
   A ``PRIMAL_INFEASIBLE`` from ProxSuite is believed only when the least-squares check
   :func:`_box_infeasibility` agrees; otherwise (a false certificate: its test trips on
   feasible QPs with small rows, such as a linkage's loop rows in metres) the QP is solved
   again without the early exit.

The multipliers keep ProxSuite's convention ``W d + g + Jᵀy + z = 0``: ``z ≥ 0`` at an upper
bound, ``≤ 0`` at a lower one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.equilibrium.kkt import convexify, kkt_matrix, solve_kkt
from underact.equilibrium.problem import SolverSettings

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Slack on the box of the step [rad, m].
_BOX_TOL = 1e-12
#: The bound standing in for "no limit" in a QP's box [rad, m]: the SQP's for coordinates
#: without limits, and the dummy coordinates' of a padded batch (:func:`pad_with_dummies`).
NO_LIMIT = 1e3
#: Multiplier of the wrong sign tolerated at a held limit.
_SIGN_TOL = 1e-10
#: ProxSuite's own infeasibility tolerance (its default).
_PROXQP_INFEASIBILITY_TOL = 1e-4
#: Least constraint violation within the box [m, rad] below which a QP counts as feasible.
_FEASIBLE_GAP = 1e-9


@dataclass
class Steps:
    """The SQP steps of a batch of rows.

    Attributes:
        d: Steps ``(B, n)``; ``y`` the equality multipliers ``(B, m)``; ``z`` the box
            multipliers ``(B, n)``.
        tau: The constraint correction each step achieves (1 but where ProxSuite cut it).
        solved: Which rows have a step.
        failure: For a row without a step, one line saying why; ``infeasible`` whether its
            linearised constraints cannot be met within the box.
    """

    d: FloatArray
    y: FloatArray
    z: FloatArray
    tau: FloatArray
    solved: BoolArray
    failure: dict[int, str]
    infeasible: BoolArray


def sqp_steps(
    H: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    settings: SolverSettings,
    *,
    symmetric: bool = False,
) -> Steps:
    """The step of every row, ``W`` the Hessian ``H`` made positive definite on ``null(J)``
    (:func:`~underact.equilibrium.kkt.convexify`); ``symmetric``: every ``H`` is exactly
    symmetric already (``H`` is not modified either way)."""
    n_batch, n = g.shape
    m = J.shape[1]
    finite = (
        np.isfinite(H).all(axis=(-2, -1))
        & np.isfinite(g).all(axis=-1)
        & np.isfinite(J).all(axis=(-2, -1))
        & np.isfinite(c).all(axis=-1)
    )
    if not finite.all():  # no step from numbers that are not (no distance of a body pair)
        good = np.flatnonzero(finite)
        sub = sqp_steps(
            H[good], g[good], J[good], c[good], lo[good], hi[good], settings, symmetric=symmetric
        )
        steps = Steps(
            np.zeros((n_batch, n)),
            np.zeros((n_batch, m)),
            np.zeros((n_batch, n)),
            np.ones(n_batch),
            np.zeros(n_batch, dtype=bool),
            {int(good[k]): text for k, text in sub.failure.items()},
            np.zeros(n_batch, dtype=bool),
        )
        steps.d[good], steps.y[good], steps.z[good] = sub.d, sub.y, sub.z
        steps.tau[good], steps.solved[good], steps.infeasible[good] = (
            sub.tau,
            sub.solved,
            sub.infeasible,
        )
        for i in np.flatnonzero(~finite).tolist():
            steps.failure[i] = (
                "the problem's functions are not finite at this configuration (a body pair "
                "without a distance: its shapes deep through each other)"
            )
        return steps
    # J of full row rank first (the KKT system refuses any other), with the rank where refused
    W = convexify(H, J, settings.curvature_floor, full_rank=True, symmetric=symmetric)
    K = kkt_matrix(W, J)
    sol, solved = solve_kkt(K, np.concatenate([-g, -c], axis=-1))
    if not solved.all():
        refused = np.flatnonzero(~solved)
        if W is H:  # convexify returned the caller's array: shift a copy
            W = W.copy()
        W[refused] = convexify(H[refused], J[refused], settings.curvature_floor)
    d, y = sol[:, :n], sol[:, n:]
    z = np.zeros((n_batch, n))
    tau = np.ones(n_batch)
    inside = ((d >= lo - _BOX_TOL) & (d <= hi + _BOX_TOL)).all(axis=-1)
    outside = solved & ~inside
    if outside.any():
        rows = np.flatnonzero(outside)
        d_b, y_b, z_b, ok = box_step(
            K[rows], W[rows], g[rows], J[rows], c[rows], lo[rows], hi[rows], d[rows]
        )
        d[rows], y[rows], z[rows] = d_b, y_b, z_b
        solved[rows] = ok
    failure: dict[int, str] = {}
    infeasible = np.zeros(n_batch, dtype=bool)
    for i in np.flatnonzero(~solved).tolist():
        step = proxsuite_step(W[i], g[i], J[i], c[i], lo[i], hi[i], settings)
        if step.solved:
            d[i], y[i], z[i], tau[i] = step.d, step.y, step.z, step.tau
            solved[i] = True
        else:
            failure[i], infeasible[i] = step.failure, step.infeasible
            d[i], y[i], z[i] = 0.0, np.zeros(m), 0.0
    return Steps(d, y, z, tau, solved, failure, infeasible)


def dummy_columns(J: FloatArray, padding: BoolArray) -> FloatArray:
    """``J`` ``(B, m, n)`` with one dummy coordinate per slot of its last ``r`` rows appended,
    ``(B, m, n + r)``: a padding row (``padding`` ``(B, r)``, its ``J`` row zero) becomes
    ``e_dummyᵀ``, a real row has 0 on every dummy (:func:`pad_with_dummies`). ``J`` keeps full
    row rank where its real rows have it."""
    n_batch, m, n = J.shape
    r = padding.shape[1]
    out = np.zeros((n_batch, m, n + r))
    out[:, :, :n] = J
    slots = np.arange(r)
    out[:, m - r + slots, n + slots] = padding
    return out


def pad_with_dummies(
    H: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    padding: BoolArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The QPs of a batch whose rows hold different numbers of constraint rows, made one size
    without changing any of them (docs/derivations.md, "Body contacts": padded batches).

    ``padding`` ``(B, r)`` marks which of the last ``r`` rows of each ``J`` (``(B, m, n)``)
    are padding (their ``J`` and ``c`` rows zero: a problem holding fewer body rows than the
    batch's most). One dummy coordinate is appended per slot, ``W = 1``, ``g = 0``, box
    ± :data:`NO_LIMIT`; a padding row becomes ``e_dummyᵀ d = 0`` (:func:`dummy_columns`), a
    real row leaves its dummy free. The step, multipliers and convexification of the real
    coordinates and rows are those of the problem without the padding (the dummies are pinned
    or free with nothing to gain: their steps and multipliers are 0), and ``J`` keeps full row
    rank where the real rows have it. Returns ``H, g, J, c, lo, hi`` of ``n + r`` coordinates."""
    n_batch, n = g.shape
    r = padding.shape[1]
    H_out = np.zeros((n_batch, n + r, n + r))
    H_out[:, :n, :n] = H
    H_out[:, np.arange(n, n + r), np.arange(n, n + r)] = 1.0
    g_out = np.concatenate([g, np.zeros((n_batch, r))], axis=-1)
    lo_out = np.concatenate([lo, np.full((n_batch, r), -NO_LIMIT)], axis=-1)
    hi_out = np.concatenate([hi, np.full((n_batch, r), NO_LIMIT)], axis=-1)
    return H_out, g_out, dummy_columns(J, padding), c.copy(), lo_out, hi_out


def box_step(
    K: FloatArray,
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    d0: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """The QP step ``min ½dᵀWd + gᵀd, J d = −c, lo ≤ d ≤ hi`` for a batch, by active sets.

    Starting from the limits the unconstrained step ``d0`` crosses, each pass solves the KKT
    system ``K`` with the held coordinates at their bounds, then holds the limits the step
    still crosses and frees those whose multiplier has the wrong sign. With ``W`` positive
    definite on ``null(J)`` the QP's solution is unique, so where this settles it is the QP's
    solution; ``solved`` is false where it does not (that row goes to ProxSuite).
    """
    n_batch, n = W.shape[0], W.shape[1]
    m = J.shape[1]
    at_lo, at_hi = d0 < lo - _BOX_TOL, d0 > hi + _BOX_TOL
    base_rhs = np.concatenate([-g, -c], axis=-1)
    diagonal = np.arange(n)
    done = np.zeros(n_batch, dtype=bool)
    ok = np.zeros(n_batch, dtype=bool)
    d, y, z = d0, np.zeros((n_batch, m)), np.zeros((n_batch, n))
    sol = np.zeros((n_batch, n + m))
    for _ in range(n + 1):
        fixed = at_lo | at_hi
        values = np.where(at_hi, hi, np.where(at_lo, lo, 0.0))
        # hold d_i = value_i: move its column to the right-hand side, replace its row by e_i
        rhs = base_rhs - (K[:, :, :n] @ values[..., None])[..., 0]
        held = np.concatenate([fixed, np.zeros((n_batch, m), dtype=bool)], axis=-1)
        reduced = np.where(held[:, :, None] | held[:, None, :], 0.0, K)
        reduced[:, diagonal, diagonal] += fixed
        rhs = np.where(held, np.concatenate([values, np.zeros((n_batch, m))], axis=-1), rhs)
        sol, ok = solve_kkt(reduced, rhs)  # refused where the held limits make J dependent
        d, y = sol[:, :n], sol[:, n:]
        stationarity = (
            (W @ d[..., None])[..., 0] + g + (np.swapaxes(J, -1, -2) @ y[..., None])[..., 0]
        )
        z = np.where(fixed, -stationarity, 0.0)
        cross_lo, cross_hi = ~fixed & (d < lo - _BOX_TOL), ~fixed & (d > hi + _BOX_TOL)
        wrong_hi, wrong_lo = at_hi & (z < -_SIGN_TOL), at_lo & (z > _SIGN_TOL)
        done = ~np.any(cross_lo | cross_hi | wrong_hi | wrong_lo, axis=-1)
        if done.all():
            break
        at_lo = (at_lo & ~wrong_lo) | cross_lo
        at_hi = (at_hi & ~wrong_hi) | cross_hi
    residual = np.max(
        np.abs(
            (K @ sol[..., None])[..., 0]
            - base_rhs
            + np.concatenate([z, np.zeros((n_batch, m))], axis=-1)
        ),
        axis=-1,
    )
    solved = done & ok & (residual <= 1e-9 * (1.0 + np.max(np.abs(base_rhs), axis=-1)))
    return d, y, z, solved


@dataclass
class _Single:
    solved: bool
    d: FloatArray
    y: FloatArray
    z: FloatArray
    tau: float
    failure: str = ""
    infeasible: bool = False


def proxsuite_step(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    s: SolverSettings,
) -> _Single:
    """One row's step by ProxSuite, polished by KKT on the active set it finds.

    The polished step is kept if it stays in the box with multipliers of the right sign;
    ProxSuite's own step is used when polishing fails.
    """
    from proxsuite import proxqp

    n, m = W.shape[0], J.shape[0]
    unmet = _range_gap(J, c)
    if unmet > _FEASIBLE_GAP:  # J d = −τc has no solution for any τ > 0: no QP to solve
        failure = (
            "QP step not solved (infeasible: the linearised constraints are dependent and "
            f"contradict each other, least violation {unmet:.3g} without limits)"
        )
        return _Single(False, np.zeros(n), np.zeros(m), np.zeros(n), 1.0, failure, False)
    res, tau = _solve_qp(W, g, J, c, lo, hi, s)
    if res.info.status != proxqp.PROXQP_SOLVED:
        gap = _box_infeasibility(J, c, lo, hi)
        infeasible = gap > _FEASIBLE_GAP or "INFEASIBLE" in res.info.status.name
        what = (
            "infeasible: the linearised constraints cannot be met within the limits "
            f"(least violation {gap:.3g}); "
            if infeasible
            else ""
        )
        failure = (
            f"QP step not solved ({what}{res.info.status.name}; primal residual "
            f"{res.info.pri_res:.3g}, dual residual {res.info.dua_res:.3g}), "
            f"even with the constraint correction cut to {tau:.2g}"
        )
        return _Single(False, np.zeros(n), np.zeros(m), np.zeros(n), tau, failure, infeasible)
    x = np.asarray(res.x, dtype=np.float64)
    at_lo = np.abs(x - lo) <= 1e-9 * (1.0 + np.abs(lo))
    at_hi = np.abs(x - hi) <= 1e-9 * (1.0 + np.abs(hi))
    fixed = np.flatnonzero(at_lo | at_hi)
    values = np.where(at_hi, hi, lo)[fixed]
    k = fixed.size
    K = np.zeros((n + m + k, n + m + k))
    K[: n + m, : n + m] = kkt_matrix(W, J)
    K[n + m + np.arange(k), fixed] = 1.0
    K[fixed, n + m + np.arange(k)] = 1.0
    rhs = np.concatenate([-g, -tau * c, values])
    sol, ok = solve_kkt(K[None], rhs[None])
    if ok[0]:
        d = sol[0, :n]
        z = np.zeros(n)
        z[fixed] = sol[0, n + m :]
        signs_ok = np.all(z[at_hi] >= -_SIGN_TOL) and np.all(z[at_lo] <= _SIGN_TOL)
        if signs_ok and np.all(d >= lo - _BOX_TOL) and np.all(d <= hi + _BOX_TOL):
            return _Single(True, d, sol[0, n : n + m], z, tau)
    y_qp = np.asarray(res.y, dtype=np.float64)
    z_qp = np.asarray(res.z, dtype=np.float64)
    return _Single(True, x, y_qp, z_qp, tau)


def _range_gap(J: FloatArray, c: FloatArray) -> float:
    """``min_d |J d + c|`` without bounds, relative to ``1 + |c|``: above zero only where ``J``
    is rank deficient and ``c`` leaves its range (then every correction ``τ > 0`` of
    :func:`_solve_qp` is infeasible too)."""
    if not J.shape[0]:
        return 0.0
    d = np.linalg.lstsq(J, -c, rcond=None)[0]
    return float(np.linalg.norm(J @ d + c)) / (1.0 + float(np.linalg.norm(c)))


def _box_infeasibility(J: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray) -> float:
    """``min |J d + c|`` over the box ``lo ≤ d ≤ hi``: 0 when the step's constraints can be met.

    Where :func:`_point_in_box` finds a point of the box that meets them to
    :data:`_FEASIBLE_GAP`, its residual is returned instead — an upper bound of the minimum,
    so that every comparison with :data:`_FEASIBLE_GAP` decides as the minimum does — and
    SciPy's bounded least squares (whose import costs 0.2–0.4 s the first time) is not run."""
    pinned = ~(hi > lo)  # a zero-width box (a coordinate on both its bounds) is no variable
    if pinned.any():
        c = c + J[:, pinned] @ lo[pinned]
        J, lo, hi = J[:, ~pinned], lo[~pinned], hi[~pinned]
        if not J.shape[1]:
            return float(np.linalg.norm(c))
    met = _point_in_box(J, c, lo, hi)
    if met <= _FEASIBLE_GAP:
        return met
    from scipy.optimize import lsq_linear

    result = lsq_linear(J, -c, bounds=(lo, hi), method="bvls")
    return float(np.linalg.norm(J @ result.x + c))


def _point_in_box(
    J: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray, rounds: int = 8
) -> float:
    """The least ``|J d + c|`` over a few points ``d`` of the box ``lo ≤ d ≤ hi``: the
    least-squares solution on the coordinates still free, clipped into the box, the worst
    violator then held at its bound, ``rounds`` times at most — a certificate of feasibility
    where it comes out within :data:`_FEASIBLE_GAP`, not the minimum (``inf`` without one).
    On the pinch maps' QPs whose infeasibility certificate ProxSuite gives falsely, the
    second point meets the constraints to the minimum's own 10⁻¹⁶."""
    n = J.shape[1]
    held = np.zeros(n, dtype=bool)
    at = np.zeros(n)
    best = np.inf
    for _ in range(rounds):
        free = ~held
        d = at.copy()
        if free.any():
            d[free] = np.linalg.lstsq(J[:, free], -(c + J[:, held] @ at[held]), rcond=None)[0]
        best = min(best, float(np.linalg.norm(J @ np.clip(d, lo, hi) + c)))
        over = np.where(free, np.maximum(lo - d, d - hi), -np.inf)
        worst = int(np.argmax(over))
        if best <= _FEASIBLE_GAP or not over[worst] > 0.0:
            break
        held[worst], at[worst] = True, lo[worst] if d[worst] < lo[worst] else hi[worst]
    return best


def _proxqp(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    b: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    s: SolverSettings,
    infeasibility_tol: float,
) -> Any:
    """ProxSuite's result for ``min ½dᵀWd + gᵀd, J d = b, lo ≤ d ≤ hi``; ``infeasibility_tol``
    is its primal and dual infeasibility tolerance (0: no early exit on a certificate)."""
    from proxsuite import proxqp

    qp = proxqp.dense.QP(W.shape[0], J.shape[0], 0, True)
    qp.settings.eps_abs = s.qp_eps_abs
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.settings.max_iter = s.qp_max_iter
    qp.settings.max_iter_in = s.qp_max_iter_in
    qp.settings.eps_primal_inf = infeasibility_tol
    qp.settings.eps_dual_inf = infeasibility_tol
    qp.init(W, g, J, b, None, None, None, lo, hi)
    qp.solve()
    return qp.results


def _solve_qp(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    s: SolverSettings,
) -> tuple[Any, float]:
    """The QP ``min ½dᵀWd + gᵀd, J d = −τ c, lo ≤ d ≤ hi`` by ProxSuite.

    ``τ = 1`` is the ordinary step. When that QP is infeasible within the limits (a full
    linearised correction would cross them, as near a singular configuration) or ProxSuite
    does not finish it, the constraint correction is cut, ``τ = ½, ¼, …`` — a shorter step
    toward the constraints that stays in the box (``d = 0`` is feasible at ``τ = 0``); the
    merit line search then decides how far to go. Returns the ProxSuite result and ``τ``.
    """
    from proxsuite import proxqp

    tau = 1.0
    res = None
    for _ in range(s.qp_tau_cuts + 1):
        res = _proxqp(W, g, J, -tau * c, lo, hi, s, _PROXQP_INFEASIBILITY_TOL)
        if (
            res.info.status == proxqp.PROXQP_PRIMAL_INFEASIBLE
            and _box_infeasibility(J, tau * c, lo, hi) <= _FEASIBLE_GAP
        ):
            # a false certificate: ProxSuite's test ‖Jᵀδy + δz‖ ≤ ε‖δy, δz‖ (ε = 10⁻⁴) trips
            # on feasible QPs whose rows are small (loop rows in metres, ~0.04 per rad) while
            # our least-squares check meets the constraints in the box; solve it again
            # without the early exit
            res = _proxqp(W, g, J, -tau * c, lo, hi, s, 0.0)
        if res.info.status == proxqp.PROXQP_SOLVED:
            return res, tau
        if (
            res.info.status == proxqp.PROXQP_MAX_ITER_REACHED
            and res.info.pri_res
            <= s.qp_accept_residual * (1.0 + tau * float(np.max(np.abs(c), initial=0.0)))
            and res.info.dua_res <= s.qp_accept_residual
        ):
            # ProxSuite stopped just short of eps_abs: the step is good; the SQP's own KKT
            # test decides convergence.
            res.info.status = proxqp.PROXQP_SOLVED
            return res, tau
        tau *= 0.5
    return res, 2.0 * tau


__all__ = [
    "Steps",
    "box_step",
    "dummy_columns",
    "pad_with_dummies",
    "proxsuite_step",
    "sqp_steps",
]
