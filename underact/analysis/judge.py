r"""The map's node judge: whether an equilibrium is a grasp the map keeps, and if not, why.

Built on :func:`~underact.analysis.stability.stability_core` (the same numbers as
:func:`~underact.analysis.stability.analyse_stability`), for one node or a batch. A node is
rejected for the first of these that applies — the one precedence of rejection reasons
(docs/derivations.md, "Stability"):

1. ``not converged`` — the solver stopped short; ``limit`` instead when its step was
   infeasible within the limits (the tendons cannot be moved so far with the joints on their
   stops);
2. ``collision`` — two bodies interpenetrate at the equilibrium (by more than
   ``PENETRATION_TOL``), or a body contact held pulls: the solver could reach this node only
   through penetration (:mod:`underact.equilibrium.unilateral`);
3. ``singular`` — the active constraints ``[Ω; A; E]`` are dependent;
4. ``unstable`` — ``Zᵀ S Z`` is not positive definite;
5. ``normal force lost`` — a contact's normal force is at most ``MIN_NORMAL_FORCE``;
6. ``limit`` — a joint or pad limit is active or crossed (the contact at a pad's end, a joint
   on its stop);
7. ``friction`` — the friction cost is above ``max_friction``.

The strings are those map files store (:data:`REASONS`); ``""`` is a node in the map.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from underact.analysis.stability import LIMIT_SLACK, MIN_NORMAL_FORCE, stability_core
from underact.bodies import DROP_FORCE as BODY_DROP_FORCE
from underact.equilibrium import Equilibrium, kkt_matrix

FloatArray = NDArray[np.float64]

#: Why a node was rejected (``""`` for a node in the map): the strings map files store.
REASONS = (
    "normal force lost",
    "unstable",
    "limit",
    "singular",
    "not converged",
    "friction",
    "collision",
)

#: Interpenetration [m] of two bodies beyond which a node is rejected as ``collision``.
PENETRATION_TOL = 1e-6


class Rejection(str, Enum):
    """Why a node is rejected; the values are :data:`REASONS`."""

    NORMAL_FORCE_LOST = REASONS[0]
    UNSTABLE = REASONS[1]
    LIMIT = REASONS[2]
    SINGULAR = REASONS[3]
    NOT_CONVERGED = REASONS[4]
    FRICTION = REASONS[5]
    COLLISION = REASONS[6]

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class NodeResult:
    """One grid node solved and judged: the equilibrium and why it is rejected (``""``: kept).

    Attributes:
        equilibrium: The equilibrium.
        reason: A :data:`REASONS` string, ``""`` for a kept node.
        friction: Friction cost ``f`` (eq. 21).
        margin: Smallest eigenvalue of ``Zᵀ S Z``.
        min_normal: Weakest contact normal force [N].
        dq_dalpha: ``∂q/∂α`` (12) at a kept node, for the next nodes' warm start.
        dforce_dalpha: ``∂f/∂α`` (k, n_tendons) of the body pairs held [N/m, or N/rad for an
            angle input] (``f = −ν``, from the same system) at a kept node: whether a contact
            lasts into the next nodes.
        clearance: Smallest distance between fingers [m] (NaN without collision geometry);
            with body contacts, the smallest gap of every body pair.
        body_contacts: How many body contacts the equilibrium holds.
    """

    equilibrium: Equilibrium
    reason: str
    friction: float
    margin: float
    min_normal: float
    dq_dalpha: FloatArray | None = None
    clearance: float = float("nan")
    body_contacts: int = 0
    dforce_dalpha: FloatArray | None = None


def kkt_rates(
    S: FloatArray, J: FloatArray, n_tendons: int, m_contact: int
) -> tuple[FloatArray, FloatArray] | None:
    """``∂q/∂α`` (..., nv, n_tendons) at judged nodes, for the next nodes' first guess, and the
    multipliers' ``∂y/∂α`` (..., m, n_tendons) of every row of ``J`` (contacts, tendons, body
    pairs held), for whether their contacts last, from the KKT system (10): ``S`` (..., nv, nv),
    ``J`` (..., m, nv); ``None`` where singular (for a batch: if any node's system is; those
    nodes' children start from the parent)."""
    nv, nj = S.shape[-1], J.shape[-2]
    rhs = np.zeros((nv + nj, n_tendons))
    rhs[nv + m_contact + np.arange(n_tendons), np.arange(n_tendons)] = 1.0
    try:
        sol = np.linalg.solve(kkt_matrix(S, J), rhs)
    except np.linalg.LinAlgError:
        return None
    return np.asarray(sol[..., :nv, :], dtype=np.float64), np.asarray(
        sol[..., nv:, :], dtype=np.float64
    )


def _collided(equilibria: Sequence[Equilibrium]) -> NDArray[np.bool_]:
    """Which equilibria interpenetrate or hold a body contact that pulls (see the module)."""
    out = np.zeros(len(equilibria), dtype=bool)
    for k, eq in enumerate(equilibria):
        if eq.clearance < -PENETRATION_TOL:
            out[k] = True
        elif eq.problem.bodies:
            forces = eq.body_forces
            out[k] = bool(forces.size and forces.min() < -BODY_DROP_FORCE)
    return out


def judge(eq: Equilibrium, *, max_friction: float | None = None) -> NodeResult:
    """Classify one equilibrium as a map node (see the module for the precedence)."""
    return judge_batch([eq], max_friction=max_friction)[0]


def judge_batch(
    equilibria: Sequence[Equilibrium], *, max_friction: float | None = None
) -> list[NodeResult]:
    """Classify equilibria as map nodes, together (see the module for the precedence)."""
    nan = float("nan")
    out: list[NodeResult | None] = [None] * len(equilibria)
    solved = []
    for i, eq in enumerate(equilibria):
        if not eq.converged:
            reason = Rejection.LIMIT if eq.infeasible else Rejection.NOT_CONVERGED
            out[i] = NodeResult(eq, reason.value, nan, nan, nan)
        else:
            solved.append(i)
    if solved:
        eqs = [equilibria[i] for i in solved]
        core = stability_core(eqs, singular_values=False)  # independence is all it needs
        reasons = np.full(len(eqs), "", dtype=object)
        # assigned from the last in precedence to the first, so that the first wins
        if max_friction is not None:
            reasons[~(core.friction_cost <= max_friction)] = Rejection.FRICTION.value
        limited = np.array([bool(eq.active_limits) for eq in eqs])
        reasons[limited | (core.limit_clearance < -LIMIT_SLACK)] = Rejection.LIMIT.value
        reasons[~(core.weakest_normal > MIN_NORMAL_FORCE)] = Rejection.NORMAL_FORCE_LOST.value
        reasons[~core.positive_stiffness] = Rejection.UNSTABLE.value
        reasons[~core.independent] = Rejection.SINGULAR.value
        reasons[_collided(eqs)] = Rejection.COLLISION.value
        kept = np.flatnonzero(reasons == "")
        tangents: dict[int, FloatArray] = {}
        force_rates: dict[int, FloatArray] = {}
        g = eqs[0].problem.grasp
        n_t, m_c = len(g.tendons), g.n_contact_rows
        # nodes with the same active rows solved together (the usual case: all of them)
        groups: dict[tuple[int, ...], list[int]] = {}
        for k in kept.tolist():
            groups.setdefault(core.active_jacobian[k].shape, []).append(k)
        for members in groups.values():
            S = np.array([eqs[k].kkt_data().pseudo_stiffness for k in members])
            J = np.array([core.active_jacobian[k] for k in members])
            rates = kkt_rates(S, J, n_t, m_c)
            if rates is not None and np.all(np.isfinite(rates[0])):
                tangents.update(zip(members, rates[0], strict=True))
                for k, dy in zip(members, rates[1], strict=True):
                    # the body rows follow the contacts' and the tendons' ([Ω; A; bodies; E])
                    force_rates[k] = -dy[m_c + n_t : m_c + n_t + len(eqs[k].problem.bodies)]
        # the fingers' clearance from the hand's collision geometry, where the grasp has no
        # body contacts (with them, the equilibrium's own clearance of every body pair)
        q_pin = (
            g.to_pinocchio(np.array([eq.q for eq in eqs]))
            if any(eq.problem.grasp.bodies is None for eq in eqs)
            else None
        )
        for k, (i, eq) in enumerate(zip(solved, eqs, strict=True)):
            if q_pin is None or eq.problem.grasp.bodies is not None:
                gap: tuple[float, str] | None = (eq.clearance, "")
            else:
                gap = eq.problem.grasp.hand.finger_clearance(q_pin[k])
            out[i] = NodeResult(
                eq,
                str(reasons[k]),
                float(core.friction_cost[k]),
                float(core.smallest_eigenvalue[k]),
                float(core.weakest_normal[k]),
                tangents.get(k) if reasons[k] == "" else None,
                gap[0] if gap is not None else nan,
                len(eq.problem.bodies),
                force_rates.get(k) if reasons[k] == "" else None,
            )
    return [r for r in out if r is not None]


__all__ = [
    "PENETRATION_TOL",
    "REASONS",
    "NodeResult",
    "Rejection",
    "judge",
    "judge_batch",
    "kkt_rates",
]
