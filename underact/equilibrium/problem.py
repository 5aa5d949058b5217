r"""The problem (20): an equilibrium's energy, constraints and limits, built before it is solved.

For actuator inputs ``α`` the equilibrium is the constrained energy minimum

.. math::  q^* = \arg\min_q V(q) - w^\top u \quad \text{s.t.}\quad ω(q) = 0,\; a(q) = α,\;
           \ell \le q \le h ,

with ``V`` the elastic energy, ``w`` a constant external wrench on the object and the box the
joint and pad limits (docs/derivations.md, "The equilibrium solver"). Every function of ``q``
here broadcasts over a leading batch axis: ``q`` ``(B, nq)`` with a batch state, ``alpha``
``(B, n_t)`` for the rows of a batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.bodies import BodyAnchor
from underact.errors import InvalidArgumentError
from underact.grasp import Grasp
from underact.kinematics import KinematicState

FloatArray = NDArray[np.float64]
#: Body pairs held other than a problem's own: one tuple for every row, or one per row of a
#: batch state (``None``: the problem's :attr:`~EquilibriumProblem.bodies`).
Held = tuple[int, ...] | list[tuple[int, ...]] | None
#: Anchors of the body contacts with friction held other than a problem's own, likewise.
Anchors = tuple[BodyAnchor, ...] | list[tuple[BodyAnchor, ...]] | None
#: The body rows of every row of a batch whose rows hold different numbers of them: ``(gap
#: rows, tangent rows)``, each row's own first and then padding rows (zero) to these counts
#: (``None``: the most any row holds).
Slots = tuple[int, int] | None


def _each_row(given: Any, own: tuple[Any, ...], rows: int) -> list[Any]:
    """What each of ``rows`` configurations holds: ``given`` (one tuple for every row, or a
    list of one per row), or the problem's ``own`` where it is ``None``."""
    if given is None or isinstance(given, tuple):
        return [own if given is None else given] * rows
    return list(given)


def _memo_key(held: tuple[int, ...] | list[tuple[int, ...]], width: int) -> tuple[Any, ...]:
    """The state-memo key of the body rows of ``held``, padded to ``width`` rows."""
    return ("underact.bodies", held if isinstance(held, tuple) else tuple(held), width)


def _tangent_rows(anchors: tuple[BodyAnchor, ...]) -> int:
    """The tangent rows of ``anchors``."""
    return sum(len(a.tangents) for a in anchors)


def _padded(values: FloatArray, jac: FloatArray, width: int) -> tuple[FloatArray, FloatArray]:
    """Rows ``values`` ``(r,)`` and ``jac`` ``(r, nv)`` followed by zero rows to ``width``."""
    extra = width - values.shape[0]
    if not extra:
        return values, jac
    return (
        np.concatenate([values, np.zeros(extra)]),
        np.concatenate([jac, np.zeros((extra, jac.shape[-1]))]),
    )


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
        use_contacts: Whether the contact rows are imposed (``False`` for a free hand; the
            hand's own closure rows, couplings and loops, are imposed either way).
        settings: Solver settings.
        bodies: The body pairs held in contact (:mod:`underact.bodies`), each a row
            ``g_k(q) = 0`` after the tendon rows; the solver's active set of the unilateral
            body contacts chooses them (:mod:`underact.equilibrium.unilateral`).
        anchors: With ``bodies="friction"``, the :class:`~underact.bodies.BodyAnchor` of each
            pair held (in the order of ``bodies``): its tangent rows follow the gap rows.
    """

    grasp: Grasp
    alpha: FloatArray
    wrench: FloatArray
    guess: FloatArray
    fixed: tuple[int, ...] = ()
    use_contacts: bool = True
    settings: SolverSettings = field(default_factory=SolverSettings)
    bodies: tuple[int, ...] = ()
    anchors: tuple[BodyAnchor, ...] = ()

    @property
    def free(self) -> NDArray[np.int64]:
        """Indices of the tangent coordinates that move."""
        mask = np.ones(self.grasp.nv, dtype=bool)
        mask[list(self.fixed)] = False
        return np.flatnonzero(mask)

    # ------------------------------------------------------------------ functions of q
    # Each broadcasts over a batch: ``q`` (B, nq) with a batch state, and ``alpha`` (B, n_t)
    # in a batch (see :func:`~underact.equilibrium.solve_equilibria`).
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
        self,
        state: KinematicState,
        alpha: FloatArray | None = None,
        held: Held = None,
        anchors: Anchors = None,
        *,
        slots: Slots = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Residual ``[ω; a − α]`` and its Jacobian ``[Ω; A]`` (``alpha``: other inputs than
        the problem's, e.g. one row per configuration of a batch; ``held``: other body pairs
        held than :attr:`bodies`, one tuple per row of a batch state; ``anchors`` likewise
        for :attr:`anchors`; ``slots``: the body rows' counts, each row's own rows padded to
        them with zero rows — a batch whose rows hold different numbers of pairs)."""
        return (
            self.constraint_residual(state, alpha, held, anchors, slots=slots),
            self.constraint_jacobian(state, held, anchors, slots=slots),
        )

    def _slots(self, held: Held, anchors: Anchors, slots: Slots) -> tuple[int, int]:
        """The gap rows and tangent rows of the body rows: ``slots``, else the most that any
        row holds (the pairs ``held``, the anchors ``anchors``, or the problem's own)."""
        if slots is not None:
            return slots
        pairs = held if isinstance(held, list) else [self.bodies if held is None else held]
        each = (
            anchors if isinstance(anchors, list) else [self.anchors if anchors is None else anchors]
        )
        return (
            max((len(h) for h in pairs), default=0),
            max((_tangent_rows(a) for a in each), default=0),
        )

    def constraint_jacobian(
        self,
        state: KinematicState,
        held: Held = None,
        anchors: Anchors = None,
        *,
        slots: Slots = None,
    ) -> FloatArray:
        """``[Ω; A]`` alone (without contacts: the closure rows of ``Ω`` and ``A``), then the
        body rows (``held``, ``anchors``, ``slots``: see :meth:`constraints`)."""
        g = self.grasp
        if self.use_contacts:
            jac = g.constraint_jacobian(state)
        elif not g.n_closure_rows:
            jac = g.actuation_jacobian(state)
        else:
            jac = np.concatenate([g.closure_jacobian(state), g.actuation_jacobian(state)], axis=-2)
        n_gap, n_tangent = self._slots(held, anchors, slots)
        if n_gap:
            jac = np.concatenate([jac, self._body_rows(state, held, n_gap)[1]], axis=-2)
        if n_tangent:
            jac = np.concatenate([jac, self._anchor_rows(state, anchors, n_tangent)[1]], axis=-2)
        return jac

    def constraint_residual(
        self,
        state: KinematicState,
        alpha: FloatArray | None = None,
        held: Held = None,
        anchors: Anchors = None,
        *,
        slots: Slots = None,
    ) -> FloatArray:
        """Residual ``[ω; a − α]`` alone, then the body rows' (no Jacobian: for the line
        search; the arguments as :meth:`constraints`)."""
        g = self.grasp
        lengths = g.tendon_lengths(state) - (self.alpha if alpha is None else alpha)
        if self.use_contacts:
            lengths = np.concatenate([g.contact_residual(state), lengths], axis=-1)
        elif g.n_closure_rows:
            lengths = np.concatenate([g.closure_residual(state), lengths], axis=-1)
        n_gap, n_tangent = self._slots(held, anchors, slots)
        if n_gap:
            lengths = np.concatenate([lengths, self._body_gaps(state, held, n_gap)], axis=-1)
        if n_tangent:
            lengths = np.concatenate(
                [lengths, self._anchor_rows(state, anchors, n_tangent)[0]], axis=-1
            )
        return lengths

    def _held(self, held: Held, rows: int) -> list[tuple[int, ...]]:
        """The pairs held in each of ``rows`` configurations."""
        return _each_row(held, self.bodies, rows)

    def _body_gaps(self, state: KinematicState, held: Held, width: int) -> FloatArray:
        """The gaps ``(…, width)`` of the body pairs held (padded with zeros): from the rows
        where they were evaluated at this state, else alone (the line search needs no
        derivatives; the gap models are kept in the state's memo for the rows, should the
        state become the next iterate's)."""
        key = _memo_key(self.bodies if held is None else held, width)
        memo: Any = state.memo.get(key)
        if memo is not None:
            return np.asarray(memo.gap)
        bodies = self.grasp.bodies
        assert bodies is not None
        pairs = self._held(held, int(np.prod(np.shape(state.q_pin)[:-1], dtype=int)))
        geometry = bodies.batch_geometry(state, pairs)
        state.memo[(*key, "geometry")] = geometry
        return bodies.batch_gaps(state, pairs, geometry, pad_to=width)

    def _body_rows(
        self, state: KinematicState, held: Held, width: int
    ) -> tuple[FloatArray, FloatArray, Any]:
        """Gaps ``(…, width)`` and Jacobians ``(…, width, nv)`` of the body pairs held (padded
        with zero rows), for every configuration of the state at once
        (:meth:`~underact.bodies.BodyContacts.batch_rows`; kept in the state's memo for the
        curvature)."""
        key = _memo_key(self.bodies if held is None else held, width)
        memo: Any = state.memo.get(key)
        if memo is None:
            bodies = self.grasp.bodies
            assert bodies is not None  # (a problem holds body pairs only of a grasp with them)
            pairs = self._held(held, int(np.prod(np.shape(state.q_pin)[:-1], dtype=int)))
            geometry: Any = state.memo.get((*key, "geometry"))
            memo = bodies.batch_rows(state, pairs, geometry, pad_to=width)
            state.memo[key] = memo
        return memo.gap, memo.jac, memo

    def lagrangian_hessian(
        self,
        state: KinematicState,
        lam: FloatArray,
        mu: FloatArray,
        held: Held = None,
        anchors: Anchors = None,
        *,
        slots: Slots = None,
    ) -> FloatArray:
        """``S = ∇²V + Σ λ_i ∇²ω_i + Σ μ_j ∇²a_j`` (eq. 7), ``+ Σ ν_k ∇²g_k`` of the body pairs
        held, whose multipliers ``ν`` follow the tendons' in ``mu``, ``+ Σ ν_i ∇²h_i`` of the
        tangent rows of their anchors (with friction) after them (the arguments as
        :meth:`constraints`: with ``slots``, ``mu`` has the padded layout, and the padding
        rows' multipliers are not read)."""
        n_t = len(self.grasp.tendons)
        hess = self.energy_hessian(state) + self.grasp.tendon_curvature(state, mu[..., :n_t])
        if self.use_contacts and lam.size:
            hess += self.grasp.contact_curvature(state, lam)
        elif lam.size:
            hess += self.grasp.closure_curvature(state, lam)
        n_gap, n_tangent = self._slots(held, anchors, slots)
        k = n_t + n_gap  # mu continues with the body pairs' multipliers ν, then the tangents'
        if n_gap:
            hess += self._body_curvature(state, mu[..., n_t:k], held, n_gap)
        if n_tangent:
            hess += self._anchor_curvature(state, mu[..., k:], anchors, n_tangent)
        return hess

    def _body_curvature(
        self, state: KinematicState, nu: FloatArray, held: Held, width: int
    ) -> FloatArray:
        """``Σ_k ν_k ∇²g_k`` of the body pairs held (every configuration of the state at
        once; ``nu`` ``(…, width)``, a row's padding not read)."""
        bodies = self.grasp.bodies
        assert bodies is not None
        return bodies.batch_curvature(self._body_rows(state, held, width)[2], nu)

    def _anchors(self, anchors: Anchors, rows: int) -> list[tuple[BodyAnchor, ...]]:
        """The anchors held in each of ``rows`` configurations."""
        return _each_row(anchors, self.anchors, rows)

    def _anchor_rows(
        self, state: KinematicState, anchors: Anchors, width: int
    ) -> tuple[FloatArray, FloatArray, list[Any]]:
        """Values ``(…, width)`` and Jacobians ``(…, width, nv)`` of the anchors' tangent rows
        (padded with zero rows), one configuration at a time (kept in the state's memo for
        the curvature)."""
        chosen = self.anchors if anchors is None else anchors
        key = ("underact.anchors", chosen if isinstance(chosen, tuple) else tuple(chosen), width)
        memo: Any = state.memo.get(key)
        if memo is None:
            q, q_pin = np.asarray(state.q), np.asarray(state.q_pin)
            if q.ndim == 1:
                memo = self._anchor_rows_at(q, q_pin, self._anchors(anchors, 1)[0], width)
            else:
                each = [
                    self._anchor_rows_at(a, b, h, width)
                    for a, b, h in zip(q, q_pin, self._anchors(anchors, len(q)), strict=True)
                ]
                memo = (
                    np.array([e[0] for e in each]),
                    np.array([e[1] for e in each]),
                    [e[2] for e in each],
                )
            state.memo[key] = memo
        return memo[0], memo[1], memo[2]

    def _anchor_rows_at(
        self, q: FloatArray, q_pin: FloatArray, anchors: tuple[BodyAnchor, ...], width: int
    ) -> tuple[FloatArray, FloatArray, list[Any]]:
        """:meth:`~underact.bodies.BodyContacts.anchor_rows` at one configuration, padded
        with zero rows to ``width``."""
        if not _tangent_rows(anchors):  # (a row of a padded batch without any)
            return np.zeros(width), np.zeros((width, self.grasp.nv)), []
        bodies = self.grasp.bodies
        assert bodies is not None
        h, jac, kept = bodies.anchor_rows(q, q_pin, anchors)
        return (*_padded(h, jac, width), kept)

    def _anchor_curvature(
        self, state: KinematicState, nu: FloatArray, anchors: Anchors, width: int
    ) -> Any:
        """``Σ_i ν_i ∇²h_i`` of the anchors' tangent rows (``nu`` ``(…, width)``, a row's
        padding not read)."""
        bodies = self.grasp.bodies
        assert bodies is not None
        _, _, kept = self._anchor_rows(state, anchors, width)
        if np.ndim(nu) == 1:
            return bodies.curvature(kept, nu)
        return np.array([bodies.curvature(k, n) for k, n in zip(kept, nu, strict=True)])

    @property
    def n_body_rows(self) -> int:
        """Rows of the body contacts held: a gap row per pair, then the tangent rows of their
        anchors (with friction)."""
        return len(self.bodies) + sum(len(a.tangents) for a in self.anchors)

    @property
    def n_rows(self) -> int:
        """Rows imposed: contacts, tendons, body contacts held."""
        return self.n_contact_rows + len(self.grasp.tendons) + self.n_body_rows

    @property
    def n_contact_rows(self) -> int:
        """Rows of ``ω`` imposed: the contacts' and the closures', or the closures' alone."""
        return self.grasp.n_contact_rows if self.use_contacts else self.grasp.n_closure_rows


def limit_offsets(grasp: Grasp, q: FloatArray) -> FloatArray:
    """The offsets ``q ⊖ q₀`` from the zero configuration
    (:meth:`~underact.grasp.Grasp.initial_guess_zero`) that
    :meth:`~underact.grasp.Grasp.limits` bounds, for tests against the limits: ``q − q₀`` on
    the coordinates before the object's (joints, pads), the same numbers as
    ``grasp.difference(q₀, q)`` there, and 0 on the object's, which is free (its limits are
    infinite: such a test reads none of its entries). A spatial object's pose thus needs no
    Lie-group difference row by row. Broadcasts over the rows of a batch ``(B, nq)``."""
    q = np.asarray(q)
    n = grasp.object_q.start
    lo, hi = grasp.limits()
    if np.isfinite(lo[n:]).any() or np.isfinite(hi[n:]).any():  # (an object with limits)
        return grasp.difference(grasp.initial_guess_zero(), q)
    out = np.zeros((*q.shape[:-1], grasp.nv))
    out[..., :n] = q[..., :n] - grasp.initial_guess_zero()[:n]
    return out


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


__all__ = ["EquilibriumProblem", "SolverSettings", "build_equilibrium", "limit_offsets"]
