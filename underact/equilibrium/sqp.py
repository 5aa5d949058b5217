r"""The one SQP loop, over a leading batch axis (docs/derivations.md, "The equilibrium solver").

Each iteration, for every row ``b`` still going: the convergence test on the KKT residuals;
the QP step (:func:`~underact.equilibrium.qp.sqp_steps`) with ``W = S`` (eq. 7) on the free
coordinates, shifted where its reduced Hessian is not positive definite
(:func:`~underact.equilibrium.kkt.convexify`); a backtracking line search on the ℓ1 merit
``φ = V − wᵀu + ρ |[ω; a − α]|₁`` with ``ρ ≥ 2 |y|∞``. :func:`solve_equilibrium` is this loop on
a batch of one; :func:`solve_equilibria` on many problems of one grasp at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.bodies import BodyAnchor
from underact.equilibrium.kkt import certify_full_rank, matrix_rank
from underact.equilibrium.problem import EquilibriumProblem, limit_offsets
from underact.equilibrium.qp import (
    NO_LIMIT,
    Steps,
    dummy_columns,
    pad_with_dummies,
    sqp_steps,
)
from underact.equilibrium.result import ActiveLimits, Equilibrium, KKTData, Status

FloatArray = NDArray[np.float64]

_EPS = float(np.finfo(float).eps)
_CONVERGED = "stationarity and constraints within tolerance"


class _Rows:
    """The functions of the problem for a batch of rows ``(B, …)``.

    Three ways to evaluate, the same numbers: ``single`` (a batch of one: the single-state
    evaluation with a leading axis added), one batch state when the grasp broadcasts
    (:attr:`Grasp.batched`), else one state per row, stacked.

    Rows holding different numbers of body rows share the batch: every row gets
    :attr:`slots` body rows (gap rows, then tangent rows), its own first, then padding rows
    ``0 = 0`` (:attr:`padding`) that the QP pins with a dummy coordinate each
    (:func:`~underact.equilibrium.qp.pad_with_dummies`) and :func:`_results` drops.
    """

    def __init__(
        self,
        problem: EquilibriumProblem,
        alpha: FloatArray,
        single: bool,
        held: list[tuple[int, ...]] | None = None,
        anchors: list[tuple[BodyAnchor, ...]] | None = None,
    ) -> None:
        self.problem = problem
        self.grasp = problem.grasp
        self.alpha = alpha
        self.single = single
        self.looped = not single and not problem.grasp.batched
        # the body pairs each row holds, where the rows do not all hold the problem's, and
        # likewise the anchors of their contacts with friction
        self.held = held if held is not None and any(h != problem.bodies for h in held) else None
        self.anchors = (
            anchors if anchors is not None and any(a != problem.anchors for a in anchors) else None
        )
        # the body rows' slots: as many gap and tangent rows as the rows holding most, and
        # which of each row's are padding ((B, gap slots + tangent slots); None: none is)
        pairs = held or [problem.bodies]
        tangents = [sum(len(a.tangents) for a in each) for each in anchors or [problem.anchors]]
        self.slots = (max(len(h) for h in pairs), max(tangents))
        padding = np.concatenate(
            [
                np.array([len(h) for h in pairs])[:, None] <= np.arange(self.slots[0]),
                np.array(tangents)[:, None] <= np.arange(self.slots[1]),
            ],
            axis=1,
        )
        self.padding: NDArray[np.bool_] | None = padding if padding.any() else None
        # the frames the body rows read, evaluated with the grasp's (one kinematic evaluation
        # for the contacts, the tendons and the body rows of every row of the batch)
        bodies = problem.grasp.bodies
        every = {k for h in held or [problem.bodies] for k in h} | set(problem.bodies)
        self.frames = bodies.frames_held(sorted(every)) if bodies is not None and every else []
        self._held_for: tuple[bytes, tuple[list[Any], ...]] | None = None  # the last rows'

    def _held_args(self, rows: NDArray[np.int64]) -> tuple[list[Any], ...]:
        """The body pairs and the anchors each of ``rows`` holds, as the last arguments of the
        problem's functions (``held``, ``anchors``); none where every row holds the problem's
        own."""
        if self.held is None and self.anchors is None:
            return ()
        key = rows.tobytes()  # (the rows of an iteration: its residual, Jacobian, Hessian)
        if self._held_for is not None and self._held_for[0] == key:
            return self._held_for[1]
        index = rows.tolist()
        own = (self.problem.bodies, self.problem.anchors)
        args = tuple(
            [mine] * len(index) if each is None else [each[r] for r in index]
            for each, mine in zip((self.held, self.anchors), own, strict=True)
        )
        self._held_for = (key, args)
        return args

    def state(self, q: FloatArray) -> Any:
        frames = self.frames
        if self.single:
            return self.grasp.state(q[0], frames=frames)
        if self.looped:  # one state per row (each keeps its own frames)
            return [self.grasp.state(row, frames=frames) for row in q]
        return self.grasp.state(q, frames=frames)

    def _map(self, fn: Any, state: Any, *args: Any) -> FloatArray:
        """``fn(state, *args)`` per row, stacked (``args`` sliced by row)."""
        if self.single:
            return np.asarray(fn(state, *[a[0] for a in args]), dtype=np.float64)[None]
        if self.looped:
            return np.array(
                [fn(st, *(a[k] for a in args)) for k, st in enumerate(state)], dtype=np.float64
            )
        return np.asarray(fn(state, *args), dtype=np.float64)

    def energy(self, q: FloatArray, state: Any) -> FloatArray:
        if self.single:
            return np.array([self.problem.energy(q[0], state)], dtype=np.float64)
        return self._map(lambda st, qq: self.problem.energy(qq, st), state, q)

    def gradient(self, state: Any) -> FloatArray:
        return self._map(self.problem.energy_gradient, state)

    def _map_held(self, fn: Any, state: Any, rows: NDArray[np.int64], *args: Any) -> FloatArray:
        """:meth:`_map` of ``fn(state, *args[, held, anchors], slots=slots)``, ``held`` the
        body pairs of each of ``rows`` and ``anchors`` their anchors, where they are not the
        problem's own (:meth:`_held_args`), padded to the batch's :attr:`slots`."""
        return self._map(partial(fn, slots=self.slots), state, *args, *self._held_args(rows))

    def residual(self, state: Any, rows: NDArray[np.int64]) -> FloatArray:
        return self._map_held(self.problem.constraint_residual, state, rows, self.alpha[rows])

    def constraints(self, state: Any, rows: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        alpha, held = self.alpha[rows], self._held_args(rows)
        if self.looped:
            pairs = [
                self.problem.constraints(st, a, *(h[k] for h in held), slots=self.slots)
                for k, (st, a) in enumerate(zip(state, alpha, strict=True))
            ]
            return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
        c, jac = self.problem.constraints(
            state, alpha[0] if self.single else alpha, *held, slots=self.slots
        )
        if self.single:
            return np.asarray(c, dtype=np.float64)[None], np.asarray(jac, dtype=np.float64)[None]
        return np.asarray(c, dtype=np.float64), np.asarray(jac, dtype=np.float64)

    def jacobian(self, state: Any, rows: NDArray[np.int64]) -> FloatArray:
        return self._map_held(self.problem.constraint_jacobian, state, rows)

    def hessian(self, state: Any, y: FloatArray, rows: NDArray[np.int64]) -> FloatArray:
        m_c = self.problem.n_contact_rows

        def lagrangian(st: Any, yy: FloatArray, *held: Any, slots: Any) -> FloatArray:
            return self.problem.lagrangian_hessian(
                st, yy[..., :m_c], yy[..., m_c:], *held, slots=slots
            )

        S = self._map_held(lagrangian, state, rows, y)
        return 0.5 * (S + np.swapaxes(S, -1, -2))

    def forces(self, state: Any, y: FloatArray) -> list[FloatArray]:
        problem = self.problem
        contacts = self.grasp.contacts if problem.use_contacts else []
        return [
            self._map(lambda st, yy, c=c, sl=sl: c.force_components(st, yy[..., sl]), state, y)
            for c, sl in zip(contacts, self.grasp.contact_rows, strict=False)
        ]


def solve_equilibrium(problem: EquilibriumProblem) -> Equilibrium:
    """Solve problem (20) by SQP; a non-converged result says why (never raises for that).

    With body contacts (:attr:`Grasp.bodies`) the SQP runs inside the active set of the
    unilateral body contacts (:func:`~underact.equilibrium.unilateral.solve_unilateral`)."""
    if _with_bodies(problem):
        from underact.equilibrium.unilateral import solve_unilateral

        return solve_unilateral([problem], single=True)[0]
    return _solve([problem], single=True)[0]


def _with_bodies(problem: EquilibriumProblem) -> bool:
    """Whether the problem keeps body contacts (a grasp with body pairs; a free hand, without
    its contacts, keeps those between hand bodies)."""
    return problem.grasp.bodies is not None


def solve_equilibria(
    problems: Sequence[EquilibriumProblem],
    *,
    body_starts: Sequence[tuple[int, ...] | None] | None = None,
    body_origins: Sequence[FloatArray | None] | None = None,
    guess_depth: float | None = None,
) -> list[Equilibrium]:
    """:func:`solve_batches`, inside the active set of the unilateral body contacts where the
    grasp has them (:func:`~underact.equilibrium.unilateral.solve_unilateral`, ``body_starts``
    its ``starts``, ``body_origins`` its ``origins``, ``guess_depth`` its own where given)."""
    if problems and any(_with_bodies(p) for p in problems):
        from underact.equilibrium.unilateral import GUESS_DEPTH, solve_unilateral

        depth = GUESS_DEPTH if guess_depth is None else guess_depth
        return solve_unilateral(
            problems, single=False, starts=body_starts, origins=body_origins, guess_depth=depth
        )
    return solve_batches(problems)


def solve_batches(problems: Sequence[EquilibriumProblem]) -> list[Equilibrium]:
    """Solve many problems, those of one grasp (with the same held coordinates, wrench and
    settings) together as one batch of the SQP loop; each result is what
    :func:`solve_equilibrium` gives for that problem (to rounding: the batch's numbers are
    summed in another order). Problems holding different numbers of body pairs (and tangent
    rows, with friction) share the batch: each row's body rows are padded to the most any
    holds with rows that change none of its numbers (:class:`_Rows`).

    A grasp whose contact, tendon and joint models do not all broadcast over a batch
    (:attr:`Grasp.batched`) is evaluated row by row inside the same loop.
    """
    if not problems:
        return []
    first = problems[0]
    if all(_same_batch(p, first) for p in problems):  # the usual case: one map level
        return _solve(list(problems), single=False)
    out: list[Equilibrium | None] = [None] * len(problems)
    groups: dict[Any, list[int]] = {}
    for i, p in enumerate(problems):
        key = (
            id(p.grasp),
            p.fixed,
            p.use_contacts,
            p.settings,
            p.wrench.tobytes(),
        )
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        results = _solve([problems[i] for i in members], single=False)
        for i, r in zip(members, results, strict=True):
            out[i] = r
    return [r for r in out if r is not None]


def solve_single(problem: EquilibriumProblem) -> Equilibrium:
    """The SQP loop on one problem as it is (its body pairs held as given)."""
    return _solve([problem], single=True)[0]


def _same_batch(p: EquilibriumProblem, first: EquilibriumProblem) -> bool:
    """Whether ``p`` can share ``first``'s batch: the same grasp, held coordinates, contacts,
    settings and wrench (compared by identity first: a map's level shares them all; the body
    pairs held may differ, each row evaluates its own, padded: :class:`_Rows`)."""
    return (
        p.grasp is first.grasp
        and p.fixed == first.fixed
        and p.use_contacts == first.use_contacts
        and (p.settings is first.settings or p.settings == first.settings)
        and (p.wrench is first.wrench or np.array_equal(p.wrench, first.wrench))
    )


def _solve(problems: Sequence[EquilibriumProblem], *, single: bool) -> list[Equilibrium]:
    """The SQP loop for problems sharing a grasp, held coordinates, wrench and settings."""
    first = problems[0]
    g, s = first.grasp, first.settings
    n_batch, nv = len(problems), g.nv
    free = first.free
    fixed = list(first.fixed)
    lo_all, hi_all = g.limits()
    lo_free, hi_free = lo_all[free], hi_all[free]
    finite_lo, finite_hi = np.isfinite(lo_free), np.isfinite(hi_free)
    alpha_all = np.array([p.alpha for p in problems])
    ev = _Rows(
        first, alpha_all, single, [p.bodies for p in problems], [p.anchors for p in problems]
    )

    # per-row outcome, filled as rows finish
    q_out = np.array([p.guess for p in problems], dtype=np.float64)
    status = [Status.MAX_ITERATIONS] * n_batch
    reason = [f"no convergence in {s.max_iterations} iterations"] * n_batch
    infeasible = np.zeros(n_batch, dtype=bool)
    iterations = np.zeros(n_batch, dtype=np.int64)
    finals: list[dict[str, Any]] = []  # the evaluations at each row's last iterate

    rows_all = np.arange(n_batch)
    rows = rows_all  # rows still going
    q = q_out.copy()
    state = ev.state(q)
    c, jac = ev.constraints(state, rows)
    energy = ev.energy(q, state)
    grad = ev.gradient(state)
    jf = jac[:, :, free]
    n_rows = jac.shape[1]
    y = np.zeros((n_batch, n_rows))
    pads = ev.padding
    if n_rows and pads is None:  # least-squares multipliers to start: y = −(Jᵀ)⁺ g
        y = _least_squares_multipliers(jf, grad[:, free])
    elif n_rows and pads is not None:  # with a dummy coordinate per padding row (y = 0 there)
        dummies = np.zeros((n_batch, pads.shape[1]))
        y = _least_squares_multipliers(
            dummy_columns(jf, pads), np.concatenate([grad[:, free], dummies], axis=-1)
        )
    z = np.zeros((n_batch, nv))
    rho = np.ones(n_batch)
    step_limit = _StepLimit(n_batch, nv, s.max_step)

    def finish(done: NDArray[np.bool_], lag: FloatArray, energy: FloatArray, at: Any) -> None:
        """Record the rows ``done`` (positions among the rows going) at their iterate, ``at``
        its kinematics (one state, a batch state, or a list of states: see ``_Rows``)."""
        if not done.any():
            return
        forces = ev.forces(at, y)
        finals.append(
            {
                "rows": rows[done],
                "q": q[done],
                "y": y[done],
                "z": z[done],
                "c": c[done],
                "jac": jac[done],
                "grad": grad[done],
                "lag": lag[done],
                "energy": energy[done],
                "forces": [f[done] for f in forces],
                "states": [at]
                if single
                else [st for st, d in zip(at, done, strict=True) if d]
                if ev.looped
                else None,
            }
        )

    for iteration in range(s.max_iterations + 1):
        iterations[rows] = iteration
        stat = grad + (np.swapaxes(jac, -1, -2) @ y[..., None])[..., 0] + z
        if fixed:
            stat[:, fixed] = 0.0
        converged = (np.abs(stat).max(axis=-1, initial=0.0) <= s.stationarity_tol) & (
            np.abs(c).max(axis=-1, initial=0.0) <= s.constraint_tol
        )
        lag = ev.hessian(state, y, rows)
        any_converged = bool(converged.any())
        if any_converged:
            for i in rows[converged].tolist():
                status[i], reason[i] = Status.CONVERGED, _CONVERGED
        if iteration == s.max_iterations or (any_converged and converged.all()):
            finish(np.ones(len(rows), dtype=bool), lag, energy, state)
            break
        # the QP step of every row going (every row but where some converged: no indexing)
        idx = np.flatnonzero(~converged) if any_converged else rows_all[: len(rows)]
        every = not any_converged
        if fixed:
            lag_f, jac_f, grad_f = (
                lag[idx][:, free][:, :, free],
                jac[idx][:, :, free],
                grad[idx][:, free],
            )
            x = limit_offsets(g, q[idx])[:, free]
        elif every:
            lag_f, jac_f, grad_f = lag, jac, grad
            x = limit_offsets(g, q)
        else:
            lag_f, jac_f, grad_f = lag[idx], jac[idx], grad[idx]
            x = limit_offsets(g, q[idx])
        lo = np.minimum(np.where(finite_lo, lo_free - x, -NO_LIMIT), 0.0)
        hi = np.maximum(np.where(finite_hi, hi_free - x, NO_LIMIT), 0.0)
        c_f = c if every else c[idx]
        padding = None if ev.padding is None else ev.padding[rows[idx]]
        if padding is not None and padding.any():  # a dummy coordinate per body-row slot
            n_f = grad_f.shape[-1]
            padded = pad_with_dummies(lag_f, grad_f, jac_f, c_f, lo, hi, padding)
            steps = sqp_steps(*padded, s, symmetric=True)
            y_pad = steps.y.copy()
            y_pad[:, n_rows - padding.shape[1] :][padding] = 0.0  # (rounding: ~1e-17 there)
            steps = Steps(
                steps.d[:, :n_f],
                y_pad,
                steps.z[:, :n_f],
                steps.tau,
                steps.solved,
                steps.failure,
                steps.infeasible,
            )
        else:
            steps = sqp_steps(lag_f, grad_f, jac_f, c_f, lo, hi, s, symmetric=True)
        for k, text in steps.failure.items():
            i = int(rows[idx[k]])
            status[i], reason[i], infeasible[i] = Status.QP_FAILED, text, steps.infeasible[k]
        ok = steps.solved
        if not steps.failure:  # every row has its step
            moving = idx
            d_free, z_free, y_new, tau = steps.d, steps.z, steps.y, steps.tau
        else:
            moving = idx[ok]
            d_free, z_free, y_new, tau = steps.d[ok], steps.z[ok], steps.y[ok], steps.tau[ok]
            every = False
        if fixed:
            d = np.zeros((moving.size, nv))
            d[:, free] = d_free
            z_new = np.zeros_like(d)
            z_new[:, free] = z_free
        else:
            d, z_new = d_free, z_free
        # the ℓ1 merit and its slope along the step
        rho_m, c_m, energy_m, grad_m = (
            (rho, c, energy, grad)
            if every
            else (rho[moving], c[moving], energy[moving], grad[moving])
        )
        r = np.maximum(rho_m, 2.0 * np.abs(y_new).max(axis=-1, initial=0.0))
        sum_c = np.abs(c_m).sum(axis=-1)
        phi0 = energy_m + r * sum_c
        slope = (grad_m * d).sum(axis=-1) - tau * r * sum_c
        if not moving.size:
            finish(np.ones(len(rows), dtype=bool), lag, energy, state)
            break
        accepted, q_new, t, trial, c_new, energy_new = _line_search(
            ev,
            q if every else q[moving],
            rows if every else rows[moving],
            d,
            r,
            phi0,
            slope,
            c_m,
            jac if every else jac[moving],
            step_limit,
        )
        if accepted.all():
            keep = moving
        else:
            for j in np.flatnonzero(~accepted).tolist():
                i = int(rows[moving[j]])
                status[i] = Status.LINE_SEARCH_FAILED
                reason[i] = (
                    "no decrease of the merit function along the QP step "
                    f"(|d|∞ {np.max(np.abs(d[j])):.3g})"
                )
            keep = moving[accepted]
            every = False
        if not every:  # rows stop here: converged, without a step, or not accepted
            stop = np.ones(len(rows), dtype=bool)
            stop[keep] = False
            if single:
                state = ev.state(q)  # the line search evaluated other configurations since
            finish(stop, lag, energy, state)
            if keep.size == 0:
                break
            tk = t[accepted, None]
            y_kept = y[keep]
            y_acc = y_new[accepted]
            y = np.where(tk < 1.0, y_kept + tk * (y_acc - y_kept), y_acc)
            z = z_new[accepted]
            q = q_new[accepted]
            rho = r[accepted]
            rows = rows[keep]
            # the residual and energy at the accepted configurations come from the line search
            c, energy = c_new[accepted], energy_new[accepted]
        else:
            tk = t[:, None]
            y = np.where(tk < 1.0, y + tk * (y_new - y), y_new)
            z, q, rho, c, energy = z_new, q_new, r, c_new, energy_new
        state = trial
        jac = ev.jacobian(state, rows)
        grad = ev.gradient(state)
    slots = None if ev.padding is None else ev.slots
    return _results(problems, finals, status, reason, infeasible, iterations, slots)


def _least_squares_multipliers(J: FloatArray, g: FloatArray) -> FloatArray:
    """``y = −(Jᵀ)⁺ g`` for each row: by the normal equations where ``J`` has full row rank
    (:func:`~underact.equilibrium.kkt.matrix_rank`; rows a cheap bound certifies,
    :func:`~underact.equilibrium.kkt.certify_full_rank`, need no singular values), else by
    least squares."""
    m, n = J.shape[1:]
    full, gram = certify_full_rank(J, max(m, n) * _EPS)
    if not full.all():
        unsure = np.flatnonzero(~full)
        rank, _ = matrix_rank(J[unsure])
        full[unsure] = rank == m
    y: FloatArray = np.zeros(J.shape[:2])
    if full.any():
        every = bool(full.all())
        Jf = J if every else J[full]
        gf = g if every else g[full]
        solved = np.asarray(
            -np.linalg.solve(gram if every else gram[full], Jf @ gf[..., None])[..., 0],
            dtype=np.float64,
        )
        if every:
            y = solved
        else:
            y[full] = solved
    for i in np.flatnonzero(~full).tolist():
        y[i] = -np.linalg.lstsq(J[i].T, g[i], rcond=None)[0]
    return y


class _StepLimit:
    """The longest step each row of a batch may take [rad, m], over its iterations: a trust
    region on the QP step.

    It starts at ``max_step``. A step cut to ``t < 1`` of the QP step ``d`` and accepted as
    cut leaves the rest ``(1 − t) d`` to go; where the next QP step is that rest to
    :data:`_AGREEMENT` (``|d' − (1 − t) d|∞ ≤ 0.1 |(1 − t) d|∞``: the QP model held along the
    step, as it holds exactly for a quadratic energy on linear constraints) the limit
    doubles, to at most :data:`_WIDEST` times ``max_step``, else it returns to ``max_step``;
    a step backtracked, or not cut, predicts nothing. Along a soft mode whose QP step is a
    few radians (a flexure near a buckling) the iterations then take ``max_step``, twice,
    four times it, four times it, ... instead of ``max_step`` each."""

    def __init__(self, n_batch: int, nv: int, max_step: float) -> None:
        self.max_step = max_step
        self.limit = np.full(n_batch, max_step)
        self.rest = np.full((n_batch, nv), np.nan)  # the rest of the last cut step

    def radius(self, rows: NDArray[np.int64], d: FloatArray) -> FloatArray:
        """The limit of each of ``rows`` for its QP step ``d`` (updated from the last step)."""
        rest = self.rest[rows]
        told = np.isfinite(rest[:, 0])
        if told.any():
            size = np.abs(rest[told]).max(axis=-1)
            miss = np.abs(d[told] - rest[told]).max(axis=-1)
            held = miss <= _AGREEMENT * size
            at = rows[told]
            self.limit[at] = np.where(
                held, np.minimum(2.0 * self.limit[at], _WIDEST * self.max_step), self.max_step
            )
        return self.limit[rows]

    def record(
        self,
        rows: NDArray[np.int64],
        d: FloatArray,
        t: FloatArray,
        first: FloatArray,
        corrected: NDArray[np.bool_] | None = None,
    ) -> None:
        """After the line search: ``t`` the fraction each row took (0 where refused),
        ``first`` the one it tried first, ``corrected`` the rows that took it with its
        second-order correction (they predict nothing: the step alone was refused)."""
        cut = (t == first) & (t < 1.0) & (t > 0.0)
        if corrected is not None:
            cut &= ~corrected
        self.rest[rows] = np.where(cut[:, None], (1.0 - t)[:, None] * d, np.nan)
        backtracked = (t < first) | (t == 0.0)
        self.limit[rows[backtracked]] = self.max_step


#: How closely a QP step must be the rest of the last cut step for the step limit to double
#: (:class:`_StepLimit`), relative to that rest.
_AGREEMENT = 0.1
#: The widest step limit, in ``max_step``: 0.8 rad by default (at 8 or 16 the pinch map takes
#: no fewer iterations, and a tripod problem without a solution wanders further before its QP
#: fails, at an iteration that then depends on rounding).
_WIDEST = 4.0


def _line_search(
    ev: _Rows,
    q: FloatArray,
    rows: NDArray[np.int64],
    d: FloatArray,
    rho: FloatArray,
    phi0: FloatArray,
    slope: FloatArray,
    c: FloatArray,
    jac: FloatArray,
    limit: _StepLimit,
) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, Any, FloatArray, FloatArray]:
    """Backtracking on the ℓ1 merit for each row: from the longest step allowed (``limit``,
    :class:`_StepLimit`: ``max_step``, or up to ``_WIDEST`` times it along a step the QP model
    keeps predicting), halving until ``φ`` decreases by the Armijo fraction of the slope; a
    row not accepted by ``min_step_fraction`` fails. A row whose first trial is refused tries
    that trial with its second-order correction first (:func:`_second_order_correction`,
    ``c`` and ``jac`` the constraint residual and Jacobian at ``q``). Returns which rows were
    accepted, their new configurations, step fractions, the kinematics at the accepted
    configurations (the next iterate's state), and the constraint residual and energy there
    (rows as ``q``)."""
    g, s = ev.grasp, ev.problem.settings
    n = len(q)
    longest = np.abs(d).max(axis=-1, initial=0.0)
    radius = limit.radius(rows, d)
    t = np.where(longest > radius, radius / np.maximum(longest, 1e-300), 1.0)
    first = t.copy()
    # the first round tries every row (no indexing); the rows it does not accept go on
    q_try = g.integrate(q, t[:, None] * d)
    trial = ev.state(q_try)
    c_try = ev.residual(trial, rows)
    energy = ev.energy(q_try, trial)
    accepted = _armijo(energy, c_try, rho, phi0, slope, t, longest, s)
    if accepted.all():
        limit.record(rows, d, t, first)
        return accepted, q_try, t, trial, c_try, energy
    done = accepted.copy()
    q_new = q.copy()
    c_new = np.zeros((n, c_try.shape[-1]))
    energy_new = np.zeros(n)
    q_new[accepted] = q_try[accepted]
    c_new[accepted] = c_try[accepted]
    energy_new[accepted] = energy[accepted]
    pending = np.flatnonzero(~accepted)
    # the rounds that accept rows: whether each accepted every row it tried, and its trial
    # state (the first round's, which did not, is not kept); the only round that accepts any
    # row, if it accepted every row it tried, has the next iterate's kinematics already (with
    # what the residual left in its memo: no evaluation again)
    taken: list[tuple[bool, Any]] = [(False, None)] if done.any() else []
    # the refused trials again with their second-order correction (the Maratos effect: a
    # step along curved constraints leaves a violation O(|d|²) that ρ|c| weighs more than the
    # energy it gains, so that backtracking would cut every step of the fast local phase)
    corrected = np.zeros(n, dtype=bool)
    # the residual the step leaves beyond its linear part: (1 − t) c of a cut step is the
    # rest of the step's own correction, not a curvature to correct
    beyond = c_try[pending] - (1.0 - t[pending, None]) * c[pending]
    soc = _second_order_correction(
        ev, q[pending], t[pending, None] * d[pending], beyond, jac[pending]
    )
    if soc is not None:
        at, q_soc = soc
        tried = pending[at]
        trial = ev.state(q_soc)
        c_soc = ev.residual(trial, rows[tried])
        energy = ev.energy(q_soc, trial)
        accepted = _armijo(
            energy, c_soc, rho[tried], phi0[tried], slope[tried], t[tried], longest[tried], s
        )
        q_new[tried[accepted]] = q_soc[accepted]
        c_new[tried[accepted]] = c_soc[accepted]
        energy_new[tried[accepted]] = energy[accepted]
        done[tried[accepted]] = True
        corrected[tried[accepted]] = True
        if accepted.any():
            taken.append((bool(accepted.all()), trial))
        pending = np.flatnonzero(~done)
    t[pending] *= 0.5
    pending = pending[t[pending] >= s.min_step_fraction]
    while pending.size:
        q_try = g.integrate(q[pending], t[pending, None] * d[pending])
        trial = ev.state(q_try)
        c_try = ev.residual(trial, rows[pending])
        energy = ev.energy(q_try, trial)
        accepted = _armijo(
            energy,
            c_try,
            rho[pending],
            phi0[pending],
            slope[pending],
            t[pending],
            longest[pending],
            s,
        )
        q_new[pending[accepted]] = q_try[accepted]
        c_new[pending[accepted]] = c_try[accepted]
        energy_new[pending[accepted]] = energy[accepted]
        done[pending[accepted]] = True
        if accepted.any():
            taken.append((bool(accepted.all()), trial))
        pending = pending[~accepted]
        t[pending] *= 0.5
        pending = pending[t[pending] >= s.min_step_fraction]
    if len(taken) == 1 and taken[0][0]:  # one round tried exactly the rows accepted, in order
        trial = taken[0][1]
    elif done.any():  # accepted in different rounds
        trial = ev.state(q_new[done])
    limit.record(rows, d, np.where(done, t, 0.0), first, corrected)
    return done, q_new, t, trial, c_new, energy_new


def _second_order_correction(
    ev: _Rows, q: FloatArray, step: FloatArray, c_trial: FloatArray, jac: FloatArray
) -> tuple[NDArray[np.int64], FloatArray] | None:
    r"""The trial points ``q ⊕ (step + d̂)`` with the second-order correction

    .. math::  d̂ = −J_Fᵀ (J_F J_Fᵀ)^{-1} r

    (Nocedal & Wright, *Numerical Optimization*, §15.6): the least-norm move, on the free
    coordinates ``F`` not held at a limit by the step, that cancels to first order the part
    ``r`` (``c_trial``) of the constraint residual at the trial point ``q ⊕ t d`` beyond its
    linear part, ``r = c(q ⊕ t d) − (1 − t) c(q)`` (``J`` the constraint Jacobian at ``q``,
    ``jac``). ``r = O(t² |d|²)`` on curved constraints, so ``d̂`` is of second order and leaves
    the step's slope and convergence as they are. Only rows whose corrected point
    keeps every coordinate within its limits, and whose ``J_F`` has full row rank (rows without
    a movable coordinate aside), are
    returned: their indices among the rows given and their corrected configurations (``None``
    if there are none). A constraint row with no movable coordinate is left uncorrected."""
    if not c_trial.shape[-1] or not len(q):
        return None
    g = ev.grasp
    lo, hi = g.limits()
    x_end = limit_offsets(g, g.integrate(q, step))
    # coordinates the step leaves on a limit stay there, held coordinates do not move
    movable = ~(
        (np.isfinite(lo) & (x_end <= lo + 1e-12)) | (np.isfinite(hi) & (x_end >= hi - 1e-12))
    )
    fixed = np.ones(g.nv, dtype=bool)
    fixed[ev.problem.free] = False
    movable &= ~fixed
    J = jac * movable[:, None, :]
    gram = J @ np.swapaxes(J, -1, -2)
    # a row without a movable coordinate (such as a padding row of a batch holding fewer body
    # pairs) cannot be corrected: a unit diagonal keeps the system regular, its move is none
    empty = ~np.any(J != 0.0, axis=-1)
    gram = gram + np.eye(gram.shape[-1]) * empty[:, :, None]
    try:
        multipliers = np.linalg.solve(gram, c_trial[..., None])
    except np.linalg.LinAlgError:
        return None
    correction = -(np.swapaxes(J, -1, -2) @ multipliers)[..., 0]
    ok = np.all(np.isfinite(correction), axis=-1)
    # a J_F without full row rank (rows dependent once coordinates are held) gives no correction
    ok &= np.linalg.cond(gram) < 1e12
    q_soc = g.integrate(q, step + correction)
    x = limit_offsets(g, q_soc)
    ok &= np.all((x >= lo - 1e-12) | ~np.isfinite(lo), axis=-1)
    ok &= np.all((x <= hi + 1e-12) | ~np.isfinite(hi), axis=-1)
    at = np.flatnonzero(ok)
    if not at.size:
        return None
    return at, q_soc[at]


def _armijo(
    energy: FloatArray,
    c: FloatArray,
    rho: FloatArray,
    phi0: FloatArray,
    slope: FloatArray,
    t: FloatArray,
    longest: FloatArray,
    s: Any,
) -> NDArray[np.bool_]:
    """Whether the merit at the trial points decreases by the Armijo fraction of the slope."""
    phi = energy + rho * np.abs(c).sum(axis=-1)
    # near the solution the merit changes by less than its rounding error: allow it
    noise = 1e-13 * (1.0 + np.abs(phi0))
    return np.asarray(
        (phi <= phi0 + s.armijo * t * np.minimum(slope, 0.0) + noise) | (longest * t < 1e-14)
    )


def _results(
    problems: Sequence[EquilibriumProblem],
    finals: list[dict[str, Any]],
    status: list[Status],
    reason: list[str],
    infeasible: NDArray[np.bool_],
    iterations: NDArray[np.int64],
    slots: tuple[int, int] | None = None,
) -> list[Equilibrium]:
    """The problems' results from the rows' last iterates (``finals``); ``slots``: the body
    rows' gap and tangent slots of a padded batch (:class:`_Rows`), whose padding rows each
    result drops (its ``kkt`` Jacobian and ``body_multipliers`` hold its own rows only)."""
    first = problems[0]
    g = first.grasp
    m_c = first.n_contact_rows
    m_ct = m_c + len(g.tendons)  # the body pairs' rows follow
    held = set(first.fixed)
    lo, hi = g.limits()
    for i in held:
        lo[i], hi[i] = -np.inf, np.inf
    labels = tuple(g.labels)
    out: list[Equilibrium | None] = [None] * len(problems)
    none = ActiveLimits.none(labels)
    n_iterations, is_infeasible = iterations.tolist(), infeasible.tolist()
    # a padded row's own rows (its gap rows, its tangent rows), by its numbers of them
    owns: dict[tuple[int, int], NDArray[np.int64]] = {}
    for f in finals:
        q, y, z = f["q"], f["y"], f["z"]  # fresh arrays (fancy-indexed): rows are not shared
        stat = f["grad"] + (np.swapaxes(f["jac"], -1, -2) @ y[..., None])[..., 0] + z
        stat[:, list(held)] = 0.0
        stationarity = np.abs(stat).max(axis=-1, initial=0.0).tolist()
        violation = np.abs(f["c"]).max(axis=-1, initial=0.0).tolist()
        energy = f["energy"].tolist()
        x = limit_offsets(g, q)
        at_lo = np.isfinite(lo) & (x <= lo + 1e-9)
        at_hi = np.isfinite(hi) & (x >= hi - 1e-9) & ~at_lo
        any_limit: list[bool] = np.any(at_lo | at_hi, axis=-1).tolist()
        lam_all, mu_all, nu_all = y[:, :m_c], y[:, m_c:m_ct], y[:, m_ct:]
        lag, jac, forces = f["lag"], f["jac"], f["forces"]
        states = f["states"]
        for k, i in enumerate(f["rows"].tolist()):
            problem = problems[i]
            lam, mu, q_k = lam_all[k], mu_all[k], q[k]
            jac_k, nu_k = jac[k], nu_all[k]
            if slots is not None:  # the row's own body rows: its gap rows, its tangent rows
                counts = (len(problem.bodies), problem.n_body_rows)
                own = owns.get(counts)
                if own is None:
                    own = owns[counts] = np.concatenate(
                        [
                            np.arange(m_ct + counts[0]),
                            m_ct + slots[0] + np.arange(counts[1] - counts[0]),
                        ]
                    )
                jac_k, nu_k = jac_k[own], y[k, own[m_ct:]]
            out[i] = Equilibrium(
                q=q_k,
                lam=lam,
                mu=mu,
                limit_forces=z[k],
                active_limits=ActiveLimits.from_masks(at_lo[k], at_hi[k], labels)
                if any_limit[k]
                else none,
                converged=status[i] is Status.CONVERGED,
                status=status[i],
                reason=reason[i],
                iterations=n_iterations[i],
                stationarity=stationarity[k],
                constraint_violation=violation[k],
                energy=energy[k],
                problem=problem,
                infeasible=is_infeasible[i],
                kkt=KKTData(lag[k], jac_k, tuple([a[k] for a in forces]), q_k, lam, mu),
                state=states[k] if states is not None else None,
                body_multipliers=nu_k,
            )
    assert all(r is not None for r in out)
    return [r for r in out if r is not None]


__all__ = ["solve_batches", "solve_equilibria", "solve_equilibrium", "solve_single"]
