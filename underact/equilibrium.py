r"""Equilibrium of a grasp: the constrained energy minimum (eq. 20) by SQP on ProxSuite.

For actuator inputs ``α`` the equilibrium is

.. math::  q^* = \arg\min_q V(q) - w^\top u \quad \text{s.t.}\quad ω(q) = 0,\; a(q) = α,\;
           \ell \le q \le h ,

with ``V`` the elastic energy, ``w`` a constant external wrench on the object and the box the
joint and pad limits. Each SQP step solves the QP

.. math::  \min_d \tfrac12 d^\top W d + ∇V^\top d \quad\text{s.t.}\quad
           Ω d = -ω,\; A d = α - a,\; \ell - q \le d \le h - q

with ``W = S`` (eq. 7), shifted on the null space of the constraints when it is not positive
definite there, and the step is globalised by a backtracking line search on the ℓ1 merit
``V − wᵀu + ρ (|ω|₁ + |a − α|₁)``. The QP's equality multipliers are ``λ`` and ``μ`` with the
signs of (5): ``∇V + Ωᵀλ + Aᵀμ + z = 0``, ``z`` the reactions of the active limits (ProxSuite's
convention ``H x + g + Aᵀy + z = 0``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.errors import InvalidArgumentError, UnderactError
from underact.grasp import Grasp
from underact.kinematics import KinematicState

FloatArray = NDArray[np.float64]

_BIG = 1e3  # bound standing in for "no limit" in the QP box


@dataclass(frozen=True)
class SolverSettings:
    """Tolerances and limits of the SQP solver (all explicit; recorded in every result).

    Attributes:
        stationarity_tol: ``|∇V + Ωᵀλ + Aᵀμ + z|∞`` to reach [N·m/rad, N].
        constraint_tol: ``|ω|∞`` and ``|a − α|∞`` to reach [m, rad].
        max_iterations: SQP iterations before giving up.
        qp_eps_abs: ProxSuite's absolute tolerance (its default 1e-5 is too loose).
        qp_max_iter: ProxSuite outer iterations per QP (an infeasible QP it does not detect
            stops here), and ``qp_max_iter_in`` its inner iterations (its defaults, 10000 and
            1500, let one undetected infeasible QP run for seconds).
        qp_tau_cuts: How many times an infeasible step's constraint correction is halved.
        qp_accept_residual: A QP stopped at ``qp_max_iter`` with primal and dual residuals below
            this (primal relative to the constraint residual) is taken as solved.
        max_step: Largest step per coordinate [rad, m]: a longer QP step is shortened.
        armijo: Sufficient-decrease constant of the line search.
        min_step_fraction: Smallest line-search fraction before declaring failure.
        curvature_floor: Smallest eigenvalue allowed for the reduced Hessian of the QP.
    """

    stationarity_tol: float = 1e-10
    constraint_tol: float = 1e-12
    max_iterations: int = 100
    qp_eps_abs: float = 1e-13
    qp_max_iter: int = 300
    qp_max_iter_in: int = 100
    qp_tau_cuts: int = 6
    qp_accept_residual: float = 1e-8
    max_step: float = 0.2
    armijo: float = 1e-4
    min_step_fraction: float = 1e-8
    curvature_floor: float = 1e-8


@dataclass(frozen=True)
class EquilibriumProblem:
    """The problem (20), built and inspectable before it is solved.

    Attributes:
        grasp: The grasp.
        alpha: Actuator inputs ``α`` (tendon lengths [m]), one per tendon.
        wrench: Constant external wrench on the object, world axes: planar
            ``(f_x, f_y, τ_ψ)`` [N, N, N·m]; spatial ``(f_x, f_y, f_z, τ_x, τ_y, τ_z)`` [N, N·m]
            (spatial torques must be zero: see :func:`build_equilibrium`).
        guess: Starting configuration.
        fixed: Tangent coordinates held at their value in ``guess``.
        use_contacts: Whether the contact rows are imposed (``False`` for a free hand).
        settings: Solver settings.
    """

    grasp: Grasp
    alpha: FloatArray
    wrench: FloatArray
    guess: FloatArray
    fixed: tuple[int, ...] = ()
    use_contacts: bool = True
    settings: SolverSettings = field(default_factory=SolverSettings)

    @property
    def free(self) -> NDArray[np.int64]:
        """Indices of the tangent coordinates that move."""
        mask = np.ones(self.grasp.nv, dtype=bool)
        mask[list(self.fixed)] = False
        return np.flatnonzero(mask)

    # ------------------------------------------------------------------ functions of q
    # Each broadcasts over a batch: ``q`` (B, nq) with a batch state, and ``alpha`` (B, n_t)
    # in a batch problem (see solve_equilibria).
    def energy(self, q: FloatArray, state: KinematicState | None = None) -> Any:
        """``V(q) − wᵀu`` [J] (``(B,)`` for a batch)."""
        state = state or self.grasp.state(q, order=1)
        value = self.grasp.energy(q) - self._object_position(state, q) @ self.wrench[:3]
        return float(value) if np.ndim(value) == 0 else value

    def _object_position(self, state: KinematicState, q: FloatArray) -> FloatArray:
        g = self.grasp
        if g.hand.motion == "planar":
            return np.asarray(q)[..., g.object_q]
        return state.position(g.hand.object_frame)  # spatial: forces only (torques are 0)

    def energy_gradient(self, state: KinematicState) -> FloatArray:
        """``∇(V − wᵀu)`` over the tangent coordinates."""
        g = self.grasp
        grad = g.energy_gradient(state.q)
        if g.hand.motion == "planar":
            grad[..., g.object_v] -= self.wrench
        else:
            jac = state.point_jacobian(g.hand.object_frame, np.zeros(3))
            grad -= np.einsum("...ka,k->...a", jac, self.wrench[:3])
        return grad

    def energy_hessian(self, state: KinematicState) -> FloatArray:
        """``∇²(V − wᵀu)``."""
        g = self.grasp
        hess = g.energy_hessian(state.q)
        if g.hand.motion == "spatial" and np.any(self.wrench):
            hp = state.point_hessian(g.hand.object_frame, np.zeros(3))
            hess -= np.einsum("k,...kab->...ab", self.wrench[:3], hp)
        return hess

    def constraints(
        self, state: KinematicState, alpha: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Residual ``[ω; a − α]`` and its Jacobian ``[Ω; A]`` (``alpha``: other inputs than
        the problem's, e.g. one row per configuration of a batch)."""
        g = self.grasp
        if self.use_contacts:
            return self.constraint_residual(state, alpha), g.constraint_jacobian(state)
        return self.constraint_residual(state, alpha), g.actuation_jacobian(state)

    def constraint_residual(
        self, state: KinematicState, alpha: FloatArray | None = None
    ) -> FloatArray:
        """Residual ``[ω; a − α]`` alone (no Jacobian: for the line search)."""
        g = self.grasp
        lengths = g.tendon_lengths(state) - (self.alpha if alpha is None else alpha)
        if self.use_contacts:
            return np.concatenate([g.contact_residual(state), lengths], axis=-1)
        return lengths

    def lagrangian_hessian(
        self, state: KinematicState, lam: FloatArray, mu: FloatArray
    ) -> FloatArray:
        """``S = ∇²V + Σ λ_i ∇²ω_i + Σ μ_j ∇²a_j`` (eq. 7)."""
        hess = self.energy_hessian(state) + self.grasp.tendon_curvature(state, mu)
        if self.use_contacts and lam.size:
            hess += self.grasp.contact_curvature(state, lam)
        return hess

    @property
    def n_contact_rows(self) -> int:
        """Contact rows imposed."""
        return self.grasp.n_contact_rows if self.use_contacts else 0


@dataclass(frozen=True)
class Equilibrium:
    """A solved (or not) equilibrium.

    Attributes:
        q: Configuration reached.
        lam: Contact multipliers ``λ`` (rows as :attr:`Grasp.constraint_labels`); the force on
            the object is ``−λ`` on each contact's position rows.
        mu: Tendon multipliers ``μ`` [N]: tensions (positive pulls).
        limit_forces: ``z``, the multiplier of each coordinate's limit: ≥ 0 at an upper
            limit, ≤ 0 at a lower one, 0 where inactive; the limit's reaction is ``−z``.
        active_limits: Labels of coordinates at a limit, with ``lower``/``upper``.
        converged: Whether both tolerances were met.
        status: ``converged``, ``max_iterations``, ``line_search_failed`` or ``qp_failed``.
        reason: One line saying why it stopped.
        iterations: SQP iterations.
        stationarity: ``|∇V + Ωᵀλ + Aᵀμ + z|∞`` at ``q``.
        constraint_violation: ``|[ω; a − α]|∞`` at ``q``.
        energy: ``V(q) − wᵀu`` [J].
        problem: The problem solved.
        state: The kinematics at ``q``, kept (with what the solver computed there) for the
            analyses that follow, when the solver left it; ``None`` otherwise.
    """

    q: FloatArray
    lam: FloatArray
    mu: FloatArray
    limit_forces: FloatArray
    active_limits: tuple[str, ...]
    converged: bool
    status: str
    reason: str
    iterations: int
    stationarity: float
    constraint_violation: float
    energy: float
    problem: EquilibriumProblem
    state: KinematicState | None = field(default=None, repr=False, compare=False)

    @property
    def settings(self) -> SolverSettings:
        """The settings it was solved with."""
        return self.problem.settings

    def kinematics(self) -> KinematicState:
        """The kinematics at ``q`` (second order): the solver's own where it kept them for this
        ``q``, else evaluated anew."""
        state = self.state
        if state is not None and state.order >= 2 and np.array_equal(state.q, self.q):
            return state
        return self.problem.grasp.state(self.q)


class EquilibriumNotFound(UnderactError):
    """The solver did not converge; carries the :class:`Equilibrium` it reached."""

    def __init__(self, result: Equilibrium) -> None:
        self.result = result
        super().__init__(
            f"equilibrium not found ({result.status}): {result.reason}; stationarity "
            f"{result.stationarity:.3g}, constraint violation {result.constraint_violation:.3g} "
            f"after {result.iterations} iterations"
        )


def build_equilibrium(
    grasp: Grasp,
    alpha: Sequence[float] | FloatArray,
    *,
    guess: FloatArray,
    wrench: Sequence[float] | FloatArray | None = None,
    fixed: Sequence[int] = (),
    use_contacts: bool = True,
    settings: SolverSettings | None = None,
) -> EquilibriumProblem:
    """Build problem (20) for actuator inputs ``alpha``, starting from ``guess``.

    Raises:
        InvalidArgumentError: wrong number of inputs or wrench components.
    """
    alpha = np.asarray(alpha, dtype=float).reshape(-1)
    if alpha.size != len(grasp.tendons):
        raise InvalidArgumentError(
            f"alpha: {alpha.size} values for {len(grasp.tendons)} tendons "
            f"({', '.join(t.label for t in grasp.tendons)})"
        )
    n_w = 3 if grasp.hand.motion == "planar" else 6
    w = np.zeros(n_w) if wrench is None else np.asarray(wrench, dtype=float)
    if w.ndim != 1:
        w = w.reshape(-1)
    if w.size != n_w:
        what = (
            "(f_x, f_y, τ_ψ)" if grasp.hand.motion == "planar" else "(f_x, f_y, f_z, τ_x, τ_y, τ_z)"
        )
        raise InvalidArgumentError(
            f"wrench: {w.size} values; a {grasp.hand.motion} object takes {what}"
        )
    if n_w == 6 and np.any(w[3:] != 0.0):
        raise InvalidArgumentError(
            "wrench: a constant torque on a spatial object has no potential on SO(3) and is "
            "not supported in equilibria yet; give τ = 0 (the compliance still reports the "
            "response to torques)"
        )
    guess = np.asarray(guess, dtype=float)
    if guess.size != grasp.nq:
        raise InvalidArgumentError(f"guess: {guess.size} values for {grasp.nq} coordinates")
    return EquilibriumProblem(
        grasp,
        alpha,
        w,
        guess.copy(),
        tuple(int(i) for i in fixed),
        use_contacts,
        settings or SolverSettings(),
    )


def solve_equilibrium(problem: EquilibriumProblem) -> Equilibrium:
    """Solve problem (20) by SQP; a non-converged result says why (never raises for that)."""

    g = problem.grasp
    s = problem.settings
    free = problem.free
    lo_all, hi_all = g.limits()
    zero = g.initial_guess_zero()
    q = problem.guess.copy()
    m_c = problem.n_contact_rows
    n_rows = m_c + len(g.tendons)

    state = g.state(q)
    c, jac = problem.constraints(state)
    grad = problem.energy_gradient(state)
    y: FloatArray = np.zeros(n_rows)
    if n_rows:
        y = -np.asarray(np.linalg.lstsq(jac[:, free].T, grad[free], rcond=None)[0], dtype=float)
    z = np.zeros(g.nv)
    rho = 1.0
    status, reason = "max_iterations", f"no convergence in {s.max_iterations} iterations"
    iterations = 0
    for iterations in range(s.max_iterations + 1):
        lam, mu = y[:m_c], y[m_c:]
        stat = grad + jac.T @ y + z
        stat[list(problem.fixed)] = 0.0
        if (
            np.max(np.abs(stat), initial=0.0) <= s.stationarity_tol
            and np.max(np.abs(c), initial=0.0) <= s.constraint_tol
        ):
            status, reason = "converged", "stationarity and constraints within tolerance"
            break
        if iterations == s.max_iterations:
            break
        W = problem.lagrangian_hessian(state, lam, mu)[np.ix_(free, free)]
        W = _convexify(W, jac[:, free], s.curvature_floor)
        x = g.difference(zero, q)[free]
        lo = np.where(np.isfinite(lo_all[free]), lo_all[free] - x, -_BIG)
        hi = np.where(np.isfinite(hi_all[free]), hi_all[free] - x, _BIG)
        lo = np.minimum(lo, 0.0)
        hi = np.maximum(hi, 0.0)
        step = _solve_step(W, grad[free], jac[:, free], c, lo, hi, s)
        res, tau = step.qp, step.tau
        if not step.solved:
            status = "qp_failed"
            gap = _box_infeasibility(jac[:, free], c, lo, hi)
            what = (
                "infeasible: the linearised constraints cannot be met within the limits "
                f"(least violation {gap:.3g}); "
                if gap > 1e-9 or "INFEASIBLE" in res.info.status.name
                else ""
            )
            reason = (
                f"QP step not solved ({what}{res.info.status.name}; primal residual "
                f"{res.info.pri_res:.3g}, dual residual {res.info.dua_res:.3g}), "
                f"even with the constraint correction cut to {tau:.2g}"
            )
            break
        d = np.zeros(g.nv)
        d[free] = step.d
        y_new = step.y
        z_new = np.zeros(g.nv)
        z_new[free] = step.z
        longest = float(np.max(np.abs(d), initial=0.0))
        t_max = min(1.0, s.max_step / longest) if longest > 0 else 1.0
        # ℓ1 merit line search
        rho = max(rho, 2.0 * float(np.max(np.abs(y_new), initial=0.0)))
        phi0 = problem.energy(q, state) + rho * float(np.abs(c).sum())
        slope = float(grad @ d) - tau * rho * float(np.abs(c).sum())
        t = t_max
        while True:
            q_try = g.integrate(q, t * d)
            st_try = g.state(q_try)  # order 2: it is the next iterate's state if accepted
            c_try = problem.constraint_residual(st_try)
            phi = problem.energy(q_try, st_try) + rho * float(np.abs(c_try).sum())
            # Near the solution the merit changes by less than its rounding error: allow it.
            noise = 1e-13 * (1.0 + abs(phi0))
            if (
                phi <= phi0 + s.armijo * t * min(slope, 0.0) + noise
                or np.max(np.abs(d)) * t < 1e-14
            ):
                break
            t *= 0.5
            if t < s.min_step_fraction:
                break
        if t < s.min_step_fraction:
            status = "line_search_failed"
            reason = (
                "no decrease of the merit function along the QP step "
                f"(|d|∞ {np.max(np.abs(d)):.3g})"
            )
            break
        q = q_try
        y = y + t * (y_new - y) if t < 1.0 else y_new
        z = z_new
        state = st_try
        c, jac = problem.constraints(state)
        grad = problem.energy_gradient(state)
    return _result(
        problem, q, np.asarray(y, dtype=float), z, status, reason, iterations, state, c, jac, grad
    )


@dataclass(frozen=True)
class BatchSolution:
    """One problem of :func:`solve_equilibria` solved on the batch's fast path, with what the
    stability judgement needs, evaluated at the solution with its multipliers.

    Attributes:
        equilibrium: The result (as :func:`solve_equilibrium` would give it).
        pseudo_stiffness: ``S`` (eq. 7), symmetrised.
        jacobian: ``[Ω; A]``.
        forces: Each contact's ``force_components`` (normal, tangential) [N].
    """

    equilibrium: Equilibrium
    pseudo_stiffness: FloatArray
    jacobian: FloatArray
    forces: tuple[FloatArray, ...]


def solve_equilibria(problems: Sequence[EquilibriumProblem]) -> list[Equilibrium]:
    """Solve several problems of one grasp together; each result is what
    :func:`solve_equilibrium` gives for that problem.

    See :func:`solve_batch`, which also returns what a stability judgement needs.
    """
    return [r.equilibrium if isinstance(r, BatchSolution) else r for r in solve_batch(problems)]


def solve_batch(problems: Sequence[EquilibriumProblem]) -> list[BatchSolution | Equilibrium]:
    """Solve problems of one grasp as a batch: Newton–KKT steps vectorised over the batch.

    The fast path takes the same steps as :func:`solve_equilibrium` wherever that solver's
    step is an exact KKT solve (with the limits it reaches held, found by an active-set
    iteration instead of ProxSuite) — the usual case for warm-started map nodes — with the
    same convexity shift and the same ℓ1-merit line search. A problem that leaves this path
    (an infeasible step, an active set the iteration does not settle, too many iterations, a
    singular KKT matrix) is solved again on its own by :func:`solve_equilibrium` from its
    guess, so results never depend on the batching.

    The batch path needs every contact, tendon and joint model of the grasp to be batched
    (:attr:`Grasp.batched`), one grasp, wrench and settings, and no held coordinates;
    otherwise every problem is solved on its own.

    Returns, per problem, a :class:`BatchSolution` (fast path, converged) or the
    :class:`Equilibrium` of :func:`solve_equilibrium`.
    """
    if not problems:
        return []
    first = problems[0]
    uniform = all(
        p.grasp is first.grasp
        and not p.fixed
        and p.use_contacts
        and (p.settings is first.settings or p.settings == first.settings)
        and (p.wrench is first.wrench or np.array_equal(p.wrench, first.wrench))
        for p in problems
    )
    out: list[BatchSolution | Equilibrium | None] = [None] * len(problems)
    if uniform and first.grasp.batched:
        out[:] = _newton_batch(problems)
    return [
        r if r is not None else solve_equilibrium(p) for r, p in zip(out, problems, strict=True)
    ]


#: Newton iterations on the batch's fast path before a problem is handed to the full SQP.
_FAST_ITERATIONS = 8


def _newton_batch(problems: Sequence[EquilibriumProblem]) -> list[BatchSolution | None]:
    """The fast path of :func:`solve_batch`; ``None`` where a problem left it."""
    first = problems[0]
    g, s = first.grasp, first.settings
    n_batch, nv = len(problems), g.nv
    m_c = g.n_contact_rows
    batch = replace(
        first,
        alpha=np.array([p.alpha for p in problems]),
        guess=np.array([p.guess for p in problems]),
    )
    lo_all, hi_all = g.limits()
    finite_lo, finite_hi = np.isfinite(lo_all), np.isfinite(hi_all)
    zero = g.initial_guess_zero()
    out: list[BatchSolution | None] = [None] * n_batch

    rows = np.arange(n_batch)  # problems still on the fast path
    alpha = batch.alpha
    q = batch.guess.copy()
    state = g.state(q)
    c, jac = batch.constraints(state, alpha)
    grad = batch.energy_gradient(state)
    gram = jac @ np.swapaxes(jac, -1, -2)
    try:  # least-squares multipliers, as the single solver starts
        y = np.asarray(-np.linalg.solve(gram, jac @ grad[..., None])[..., 0], dtype=np.float64)
    except np.linalg.LinAlgError:
        return out
    rho = np.ones(n_batch)
    z = np.zeros((n_batch, nv))  # limit multipliers
    for iteration in range(_FAST_ITERATIONS + 1):
        jac_t = np.swapaxes(jac, -1, -2)
        stat = np.max(np.abs(grad + (jac_t @ y[..., None])[..., 0] + z), axis=-1)
        violation = np.max(np.abs(c), axis=-1)
        converged = (stat <= s.stationarity_tol) & (violation <= s.constraint_tol)
        lag = batch.lagrangian_hessian(state, y[:, :m_c], y[:, m_c:])
        lag = 0.5 * (lag + np.swapaxes(lag, -1, -2))
        if converged.any():
            energy = batch.energy(q, state)
            forces = [
                np.asarray(c_.force_components(state, y[:, k : k + c_.rows]))
                for c_, k in zip(g.contacts, _row_starts(g), strict=True)
            ]
            x = g.difference(zero, q)
            at_lo = finite_lo & (x <= lo_all + 1e-9)
            at_hi = finite_hi & (x >= hi_all - 1e-9)
            at_any = np.any(at_lo | at_hi, axis=-1)
            labels = g.labels
            q_c, y_c, z_c = q.copy(), y.copy(), z.copy()  # rows of these are kept
            for i in np.flatnonzero(converged):
                active: tuple[str, ...] = ()
                if at_any[i]:
                    active = tuple(
                        f"{labels[j]} {'lower' if at_lo[i, j] else 'upper'}"
                        for j in np.flatnonzero(at_lo[i] | at_hi[i])
                    )
                eq = Equilibrium(
                    q=q_c[i],
                    lam=y_c[i, :m_c],
                    mu=y_c[i, m_c:],
                    limit_forces=z_c[i],
                    active_limits=active,
                    converged=True,
                    status="converged",
                    reason="stationarity and constraints within tolerance",
                    iterations=iteration,
                    stationarity=float(stat[i]),
                    constraint_violation=float(violation[i]),
                    energy=float(energy[i]),
                    problem=problems[rows[i]],
                )
                out[rows[i]] = BatchSolution(eq, lag[i], jac[i], tuple(f[i] for f in forces))
        going = ~converged
        if iteration == _FAST_ITERATIONS or not going.any():
            break
        # one exact KKT step for every problem still going
        W, J, gr, cc = lag[going], jac[going], grad[going], c[going]
        nj = J.shape[1]
        ok = np.ones(len(W), dtype=bool)
        if nv > nj:  # shift W where its reduced Hessian is not positive definite (_convexify)
            basis = np.linalg.qr(np.swapaxes(J, -1, -2), mode="complete")[0][:, :, nj:]
            reduced = np.swapaxes(basis, -1, -2) @ W @ basis
            floor = s.curvature_floor * np.eye(nv - nj)
            try:  # every reduced Hessian ≥ the floor (the usual case): no shift anywhere
                np.linalg.cholesky(reduced - floor)
            except np.linalg.LinAlgError:
                smallest = np.linalg.eigvalsh(reduced)[:, 0]
                shift = np.where(smallest < s.curvature_floor, s.curvature_floor - smallest, 0.0)
                W = W + shift[:, None, None] * np.eye(nv)
        kkt = kkt_matrix(W, J)
        rhs = np.concatenate([-gr, -cc], axis=-1)
        sol = _solve_rows(kkt, rhs)  # a singular row is NaN: that problem leaves the path
        residual = np.max(np.abs((kkt @ sol[..., None])[..., 0] - rhs), axis=-1)
        ok &= np.all(np.isfinite(sol), axis=-1)
        ok &= residual <= 1e-9 * (1.0 + np.max(np.abs(rhs), axis=-1))
        d, y_new = sol[:, :nv], sol[:, nv:]
        x = g.difference(zero, q[going])
        lo = np.minimum(np.where(finite_lo, lo_all - x, -_BIG), 0.0)
        hi = np.maximum(np.where(finite_hi, hi_all - x, _BIG), 0.0)
        z_new = np.zeros_like(d)
        outside = ok & ~(np.all(d >= lo - 1e-12, axis=-1) & np.all(d <= hi + 1e-12, axis=-1))
        if outside.any():  # the step with its active limits, as the single solver's polish
            d_box, y_box, z_box, solved = _box_step(
                W[outside],
                gr[outside],
                J[outside],
                cc[outside],
                lo[outside],
                hi[outside],
                d[outside],
            )
            d[outside], y_new[outside], z_new[outside] = d_box, y_box, z_box
            ok[outside] = solved
        # the ℓ1 merit and its slope along the step, as the single solver
        r = np.maximum(rho[going], 2.0 * np.max(np.abs(y_new), axis=-1))
        sum_c = np.sum(np.abs(cc), axis=-1)
        phi0 = np.asarray(batch.energy(q, state))[going] + r * sum_c
        slope = np.sum(gr * d, axis=-1) - r * sum_c
        keep = np.flatnonzero(going)[ok]  # positions among the rows still on the fast path
        if keep.size == 0:
            break
        d, y_new, z_new, r = d[ok], y_new[ok], z_new[ok], r[ok]
        done, q_new, t, trial = _line_search_batch(
            batch, q[keep], alpha[keep], d, r, phi0[ok], slope[ok]
        )
        if not done.any():
            break
        tk = t[done, None]
        rows = rows[keep[done]]
        q, alpha, rho = q_new[done], alpha[keep[done]], r[done]
        y = np.where(tk < 1.0, y[keep[done]] + tk * (y_new[done] - y[keep[done]]), y_new[done])
        z = z_new[done]
        state = trial
        c, jac = batch.constraints(state, alpha)
        grad = batch.energy_gradient(state)
    return out


def _line_search_batch(
    batch: EquilibriumProblem,
    q: FloatArray,
    alpha: FloatArray,
    d: FloatArray,
    rho: FloatArray,
    phi0: FloatArray,
    slope: FloatArray,
) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, KinematicState]:
    """The single solver's ℓ1-merit line search, for each row of a batch.

    From the longest step allowed (``max_step``), halving until ``V − wᵀu + ρ|c|₁`` decreases
    enough; the rows that do not by ``min_step_fraction`` leave the fast path. Returns which
    rows were accepted, their new configurations, step fractions, and the kinematics at the
    accepted configurations (order 2: the next iterate's state).
    """
    g, s = batch.grasp, batch.settings
    n = len(q)
    longest = np.max(np.abs(d), axis=-1)
    t = np.where(longest > s.max_step, s.max_step / np.maximum(longest, 1e-300), 1.0)
    done = np.zeros(n, dtype=bool)
    q_new = np.empty_like(q)
    trial, first_round = None, True
    pending = np.arange(n)
    while pending.size:
        q_try = g.integrate(q[pending], t[pending, None] * d[pending])
        trial = g.state(q_try)
        c_try = batch.constraint_residual(trial, alpha[pending])
        phi = np.asarray(batch.energy(q_try, trial)) + rho[pending] * np.sum(np.abs(c_try), axis=-1)
        # near the solution the merit changes by less than its rounding error: allow it
        noise = 1e-13 * (1.0 + np.abs(phi0[pending]))
        accepted = (
            phi <= phi0[pending] + s.armijo * t[pending] * np.minimum(slope[pending], 0.0) + noise
        ) | (longest[pending] * t[pending] < 1e-14)
        q_new[pending[accepted]] = q_try[accepted]
        done[pending[accepted]] = True
        first_round = first_round and bool(accepted.all())
        pending = pending[~accepted]
        t[pending] *= 0.5
        pending = pending[t[pending] >= s.min_step_fraction]
    if done.any() and not (first_round and done.all()):  # accepted in different rounds
        trial = g.state(q_new[done])
    assert trial is not None  # (n > 0: the loop ran)
    return done, q_new, t, trial


def _box_step(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    d0: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """The QP step ``min ½dᵀWd + gᵀd, J d = −c, lo ≤ d ≤ hi`` for a batch, by active sets.

    Starting from the limits the unconstrained step ``d0`` crosses, each pass solves the KKT
    system with the active coordinates held at their bounds, then adds the limits the step
    still crosses and frees those whose multiplier has the wrong sign (``z ≥ 0`` at an upper
    bound, ``≤ 0`` at a lower one, as in :func:`_solve_step`). With ``W`` positive definite on
    ``null(J)`` the QP's solution is unique, so where this converges it is the step the single
    solver takes; ``solved`` is false where it does not (that problem leaves the fast path).
    """
    n_batch, n = W.shape[0], W.shape[1]
    m = J.shape[1]
    tol = 1e-12
    at_lo, at_hi = d0 < lo - tol, d0 > hi + tol
    kkt = kkt_matrix(W, J)
    base_rhs = np.concatenate([-g, -c], axis=-1)
    diagonal = np.arange(n)
    done = np.zeros(n_batch, dtype=bool)
    d, y, z = d0, np.zeros((n_batch, m)), np.zeros((n_batch, n))
    for _ in range(n + 1):
        fixed = at_lo | at_hi
        values = np.where(at_hi, hi, np.where(at_lo, lo, 0.0))
        # hold d_i = value_i: move its column to the right-hand side, replace its row by e_i
        rhs = base_rhs - (kkt[:, :, :n] @ values[..., None])[..., 0]
        held = np.concatenate([fixed, np.zeros((n_batch, m), dtype=bool)], axis=-1)
        reduced = np.where(held[:, :, None] | held[:, None, :], 0.0, kkt)
        reduced[:, diagonal, diagonal] += fixed
        rhs = np.where(held, np.concatenate([values, np.zeros((n_batch, m))], axis=-1), rhs)
        # NaN where the held limits make the constraints dependent: that problem is not solved
        sol = _solve_rows(reduced, rhs)
        d, y = sol[:, :n], sol[:, n:]
        stationarity = (
            (W @ d[..., None])[..., 0] + g + (np.swapaxes(J, -1, -2) @ y[..., None])[..., 0]
        )
        z = np.where(fixed, -stationarity, 0.0)
        cross_lo, cross_hi = ~fixed & (d < lo - tol), ~fixed & (d > hi + tol)
        wrong_hi, wrong_lo = at_hi & (z < -1e-10), at_lo & (z > 1e-10)
        done = ~np.any(cross_lo | cross_hi | wrong_hi | wrong_lo, axis=-1)
        if done.all():
            break
        at_lo = (at_lo & ~wrong_lo) | cross_lo
        at_hi = (at_hi & ~wrong_hi) | cross_hi
    residual = np.max(
        np.abs(
            (kkt @ sol[..., None])[..., 0]
            - base_rhs
            + np.concatenate([z, np.zeros((n_batch, m))], axis=-1)
        ),
        axis=-1,
    )
    solved = done & np.all(np.isfinite(sol), axis=-1)
    solved &= residual <= 1e-9 * (1.0 + np.max(np.abs(base_rhs), axis=-1))
    return d, y, z, solved


def _solve_rows(A: FloatArray, b: FloatArray) -> FloatArray:
    """``A⁻¹ b`` for a batch of systems (``(B, n, n)``, ``(B, n)``); rows whose matrix is
    singular come back NaN instead of failing the batch."""
    try:
        return np.asarray(np.linalg.solve(A, b[..., None])[..., 0], dtype=np.float64)
    except np.linalg.LinAlgError:
        out = np.full(b.shape, np.nan)
        for i in range(len(A)):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[i] = np.linalg.solve(A[i], b[i])
        return out


def _row_starts(g: Grasp) -> list[int]:
    starts, k = [], 0
    for contact in g.contacts:
        starts.append(k)
        k += contact.rows
    return starts


@dataclass
class _Step:
    """An SQP step: ``d``, equality multipliers ``y``, box multipliers ``z``, the constraint
    correction ``τ`` it achieves, and the ProxSuite result when the QP solver was needed."""

    solved: bool
    d: FloatArray
    y: FloatArray
    z: FloatArray
    tau: float
    qp: Any = None


def _kkt(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    rhs_c: FloatArray,
    fixed: NDArray[np.int64],
    values: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Solve ``min ½dᵀWd + gᵀd`` s.t. ``J d = rhs_c``, ``d[fixed] = values`` exactly (LU);
    ``None`` if the KKT matrix is singular."""
    n, m, k = W.shape[0], J.shape[0], fixed.size
    kkt = np.zeros((n + m + k, n + m + k))
    kkt[:n, :n] = W
    kkt[n : n + m, :n] = J
    kkt[:n, n : n + m] = J.T
    kkt[n + m + np.arange(k), fixed] = 1.0
    kkt[fixed, n + m + np.arange(k)] = 1.0
    rhs = np.concatenate([-g, rhs_c, values])
    sol = _symmetric_solve(kkt, rhs)
    if (
        sol is None
        or not np.all(np.isfinite(sol))
        or np.max(np.abs(kkt @ sol - rhs)) > 1e-9 * (1.0 + np.max(np.abs(rhs)))
    ):
        return None
    d = sol[:n]
    z = np.zeros(n)
    z[fixed] = sol[n + m :]
    return d, sol[n : n + m], z


def kkt_matrix(W: FloatArray, J: FloatArray) -> FloatArray:
    """``[[W, Jᵀ], [J, 0]]``, over the last two axes (a batch of them too)."""
    n, m = W.shape[-1], J.shape[-2]
    kkt = np.zeros((*W.shape[:-2], n + m, n + m))
    kkt[..., :n, :n] = W
    kkt[..., :n, n:] = J.swapaxes(-1, -2)
    kkt[..., n:, :n] = J
    return kkt


def _symmetric_solve(A: FloatArray, b: FloatArray) -> FloatArray | None:
    """``A⁻¹ b`` for a symmetric ``A`` (LAPACK's Bunch–Kaufman ``sytrf``/``sytrs``), ``None``
    when ``A`` is singular or ill-conditioned (reciprocal condition estimate below machine
    precision: SciPy's ``LinAlgWarning`` rule), at half the cost of ``scipy.linalg.solve``."""
    from scipy.linalg import lapack

    factor, pivots, info = lapack.dsytrf(A)
    if info != 0:
        return None
    rcond, info = lapack.dsycon(factor, pivots, np.linalg.norm(A, 1))
    if info != 0 or not rcond >= lapack.dlamch("E"):
        return None
    x, info = lapack.dsytrs(factor, pivots, b)
    return np.asarray(x) if info == 0 else None


def _solve_step(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    s: SolverSettings,
) -> _Step:
    """The SQP step, exact wherever possible.

    1. The equality-constrained step by one KKT solve; if it stays in the box, done.
    2. Otherwise ProxSuite finds the active set (with the box), and the step is *polished*:
       re-solved exactly by KKT with the active coordinates fixed at their bounds, kept if it
       stays in the box with multipliers of the right sign (``z ≥ 0`` at an upper bound,
       ``≤ 0`` at a lower one). ProxSuite's own step is used when polishing fails.
    """
    from proxsuite import proxqp

    none = np.zeros(0, dtype=np.int64)
    tol = 1e-12
    exact = _kkt(W, g, J, -c, none, np.zeros(0))
    if exact is not None and np.all(exact[0] >= lo - tol) and np.all(exact[0] <= hi + tol):
        return _Step(True, exact[0], exact[1], exact[2], 1.0)
    res, tau = _solve_qp(W, g, J, c, lo, hi, s)
    if res.info.status != proxqp.PROXQP_SOLVED:
        return _Step(
            False, np.zeros(W.shape[0]), np.zeros(J.shape[0]), np.zeros(W.shape[0]), tau, res
        )
    x = np.asarray(res.x, dtype=np.float64)
    at_lo = np.abs(x - lo) <= 1e-9 * (1.0 + np.abs(lo))
    at_hi = np.abs(x - hi) <= 1e-9 * (1.0 + np.abs(hi))
    fixed = np.flatnonzero(at_lo | at_hi).astype(np.int64)
    values = np.where(at_hi, hi, lo)[fixed]
    polished = _kkt(W, g, J, -tau * c, fixed, values)
    if polished is not None:
        d, y, z = polished
        signs_ok = np.all(z[at_hi] >= -1e-10) and np.all(z[at_lo] <= 1e-10)
        if signs_ok and np.all(d >= lo - tol) and np.all(d <= hi + tol):
            return _Step(True, d, y, z, tau, res)
    y_qp = np.asarray(res.y, dtype=np.float64)
    z_qp = np.asarray(res.z, dtype=np.float64)
    return _Step(True, x, y_qp, z_qp, tau, res)


def _box_infeasibility(J: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray) -> float:
    """``min |J d + c|`` over the box ``lo ≤ d ≤ hi``: 0 when the step's constraints can be met."""
    from scipy.optimize import lsq_linear

    result = lsq_linear(J, -c, bounds=(lo, hi), method="bvls")
    return float(np.linalg.norm(J @ result.x + c))


def _solve_qp(
    W: FloatArray,
    g: FloatArray,
    J: FloatArray,
    c: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    s: SolverSettings,
) -> tuple[Any, float]:
    """The SQP step's QP: ``min ½dᵀWd + gᵀd, J d = −τ c, lo ≤ d ≤ hi``.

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
        qp = proxqp.dense.QP(W.shape[0], J.shape[0], 0, True)
        qp.settings.eps_abs = s.qp_eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.verbose = False
        qp.settings.max_iter = s.qp_max_iter
        qp.settings.max_iter_in = s.qp_max_iter_in
        qp.init(W, g, J, -tau * c, None, None, None, lo, hi)
        qp.solve()
        res = qp.results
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


def _null_space(jac: FloatArray) -> FloatArray:
    """Orthonormal basis of ``null(jac)`` (SciPy's ``null_space`` rank rule: singular values
    above ``max(m, n) · eps · σ_max``)."""
    _, sv, vh = np.linalg.svd(jac, full_matrices=True)
    tol = max(jac.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0)
    rank = int(np.sum(sv > tol))
    return np.asarray(vh[rank:].T)


def _convexify(W: FloatArray, jac: FloatArray, floor: float) -> FloatArray:
    """Shift ``W`` so that its reduced Hessian on ``null(jac)`` has eigenvalues ≥ ``floor``."""
    W = 0.5 * (W + W.T)
    Z = _null_space(jac) if jac.shape[0] else np.eye(W.shape[0])
    if Z.shape[1] == 0:
        return W
    reduced = Z.T @ W @ Z
    try:  # the usual case, every eigenvalue above the floor, settled by one Cholesky
        np.linalg.cholesky(reduced - floor * np.eye(Z.shape[1]))
        return W
    except np.linalg.LinAlgError:
        pass
    smallest = float(np.linalg.eigvalsh(reduced)[0])
    if smallest >= floor:
        return W
    return W + (floor - smallest) * np.eye(W.shape[0])


def _result(
    problem: EquilibriumProblem,
    q: FloatArray,
    y: FloatArray,
    z: FloatArray,
    status: str,
    reason: str,
    iterations: int,
    state: KinematicState,
    c: FloatArray,
    jac: FloatArray,
    grad: FloatArray,
) -> Equilibrium:
    g = problem.grasp
    m_c = problem.n_contact_rows
    stat = grad + jac.T @ y + z
    stat[list(problem.fixed)] = 0.0
    lo, hi = g.limits()
    x = g.difference(g.initial_guess_zero(), q)
    active = []
    for i, label in enumerate(g.labels):
        if i in problem.fixed:
            continue
        if np.isfinite(lo[i]) and x[i] <= lo[i] + 1e-9:
            active.append(f"{label} lower")
        elif np.isfinite(hi[i]) and x[i] >= hi[i] - 1e-9:
            active.append(f"{label} upper")
    return Equilibrium(
        q=q,
        lam=np.asarray(y[:m_c]),
        mu=np.asarray(y[m_c:]),
        limit_forces=z,
        active_limits=tuple(active),
        converged=status == "converged",
        status=status,
        reason=reason,
        iterations=iterations,
        stationarity=float(np.max(np.abs(stat), initial=0.0)),
        constraint_violation=float(np.max(np.abs(c), initial=0.0)),
        energy=problem.energy(q, state),
        problem=problem,
        state=state,
    )


def require_converged(result: Equilibrium) -> Equilibrium:
    """``result`` if it converged, else raise :class:`EquilibriumNotFound` carrying it."""
    if not result.converged:
        raise EquilibriumNotFound(result)
    return result


__all__ = [
    "BatchSolution",
    "Equilibrium",
    "EquilibriumNotFound",
    "EquilibriumProblem",
    "SolverSettings",
    "build_equilibrium",
    "kkt_matrix",
    "replace",
    "require_converged",
    "solve_batch",
    "solve_equilibria",
    "solve_equilibrium",
]
