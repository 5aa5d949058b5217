r"""Stability of an equilibrium (docs/derivations.md, "Stability"; paper eqs. 7 and 9) and the
friction cost (21).

A configuration is a stable grasp when

1. the equilibrium residuals are within tolerance;
2. the active constraints ``J = [Ω; A; E]`` (``E``: rows of the held coordinates and of the
   active limits) have full row rank — the constraints are independent;
3. the reduced pseudo-stiffness ``Zᵀ S Z`` is positive definite, ``Z`` a basis of ``null(J)``;
4. every contact's normal force pushes;
5. every joint and pad coordinate is within its limits.

:func:`stability_core` computes the numbers behind these conditions on arrays, for a batch of
equilibria, from the KKT data the solver left (:class:`~underact.equilibrium.KKTData`);
:func:`analyse_stability` (labels, margins, details for one equilibrium) and the map's node
judge (:mod:`underact.analysis.judge`) are both built on it.
The friction cost is ``f = max_i |λ_S,i| / λ_N,i``, the friction coefficient the grasp needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from underact.equilibrium import Equilibrium
from underact.equilibrium.kkt import certify_full_rank
from underact.equilibrium.problem import limit_offsets
from underact.kinematics import KinematicState
from underact.plugins.contacts.base import ContactForce

FloatArray = NDArray[np.float64]

#: Normal force [N] a contact must exceed to count as pushing (see :func:`analyse_stability`).
MIN_NORMAL_FORCE = 1e-6
#: Singular values of ``J`` below this fraction of the largest count as zero.
RANK_RTOL = 1e-9
#: A coordinate this far past its limit [m or rad] still counts as within it.
LIMIT_SLACK = 1e-9
#: A reduced stiffness at most this fraction of ``S``'s largest entry is zero to the rounding
#: of ``S`` (docs/derivations.md, "Stability"): a motion nothing resists. Two point contacts
#: leave a sphere free to spin about the line through them: its eigenvalue comes out
#: ±(4–14)·10⁻¹⁷ N·m/rad against ``max|S|`` 1.1 (the Allegro pinch, by squeeze), below one
#: rounding of ``S`` (2.5·10⁻¹⁶); the floor is about 45,000 roundings, and the bundled maps'
#: stable nodes have at least 0.29 of their ``Zᵀ S Z``'s largest eigenvalue.
ZERO_STIFFNESS_RTOL = 1e-11


def stiffness_floor(S: FloatArray) -> FloatArray:
    """The eigenvalue of a reduced stiffness of ``S`` (``(…, n, n)``) at or below which it is
    zero to rounding: :data:`ZERO_STIFFNESS_RTOL` ``· max|S|`` (``(…)``, the unit of ``S``)."""
    return np.asarray(ZERO_STIFFNESS_RTOL * np.abs(S).max(axis=(-2, -1), initial=0.0))


class ConditionName(str, Enum):
    """The stability conditions, in the order :func:`analyse_stability` reports them."""

    EQUILIBRIUM = "equilibrium"
    INDEPENDENT_CONSTRAINTS = "independent constraints"
    POSITIVE_REDUCED_STIFFNESS = "positive reduced stiffness"
    NORMAL_FORCES_PUSH = "normal forces push"
    WITHIN_LIMITS = "within limits"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Condition:
    """One stability condition: ``name``, whether it holds, its ``margin`` in ``unit``."""

    name: str
    satisfied: bool
    margin: float
    unit: str
    detail: str


@dataclass(frozen=True)
class Stability:
    """Stability of an equilibrium.

    Attributes:
        stable: All conditions hold.
        conditions: Each condition with its margin.
        forces: Per contact, its normal and shear force.
        friction_cost: ``f`` of eq. 21 (``inf`` when a normal force vanishes).
        pseudo_stiffness: ``S`` (eq. 7), ``nv × nv``.
        active_jacobian: ``J = [Ω; A; E]`` of the active constraints.
        active_labels: Labels of the rows of ``J``.
        null_basis: ``Z``, orthonormal basis of ``null(J)``.
        reduced_stiffness: ``Zᵀ S Z``.
        finger_clearance: Smallest distance [m] between the collision geometry of different
            fingers and the pair (negative: they interpenetrate, which the mechanics does not
            prevent); ``None`` without collision geometry. Reported, not part of ``stable``.
    """

    stable: bool
    conditions: tuple[Condition, ...]
    forces: tuple[ContactForce, ...]
    friction_cost: float
    pseudo_stiffness: FloatArray
    active_jacobian: FloatArray
    active_labels: tuple[str, ...]
    null_basis: FloatArray
    reduced_stiffness: FloatArray
    finger_clearance: tuple[float, str] | None = None

    def condition(self, name: str) -> Condition:
        """The condition called ``name`` (a :class:`ConditionName` or its string)."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the conditions that fail."""
        return tuple(c.name for c in self.conditions if not c.satisfied)


class StabilityCore(NamedTuple):
    """The numbers behind the stability conditions for a batch of ``B`` equilibria.

    Attributes:
        independent: Whether ``J = [Ω; A; E]`` has full row rank (``(B,)``).
        rank_ratio: ``σ_min / σ_max`` of ``J`` (0 with more rows than coordinates; NaN where
            not computed, see ``singular_values`` of :func:`stability_core`).
        smallest_eigenvalue: Smallest eigenvalue of ``Zᵀ S Z`` (``inf`` without free motion).
        stiffness_floor: The eigenvalue at or below which ``Zᵀ S Z`` counts as singular,
            :func:`stiffness_floor` of ``S`` (``(B,)``, the unit of ``S``).
        weakest_normal: Smallest contact normal force [N] (``inf`` without contacts).
        friction_cost: ``f`` of eq. 21 (``inf`` where a normal force is not positive).
        limit_clearance: Least distance to a limit of the coordinates not held [m or rad]
            (``inf`` without limits); ``limit_at`` its coordinate index (−1 if none).
        active_jacobian: Each ``J``; ``null_basis`` each ``Z``; ``reduced`` each ``Zᵀ S Z``.
        singular_values: Each ``J``'s singular values (largest first; empty where not
            computed).
    """

    independent: NDArray[np.bool_]
    rank_ratio: FloatArray
    smallest_eigenvalue: FloatArray
    weakest_normal: FloatArray
    friction_cost: FloatArray
    limit_clearance: FloatArray
    limit_at: NDArray[np.int64]
    active_jacobian: list[FloatArray]
    null_basis: list[FloatArray]
    reduced: list[FloatArray]
    singular_values: list[FloatArray]
    stiffness_floor: FloatArray

    @property
    def positive_stiffness(self) -> NDArray[np.bool_]:
        """Whether ``Zᵀ S Z`` is positive definite: its smallest eigenvalue above
        :attr:`stiffness_floor` (``(B,)``)."""
        return np.asarray(self.smallest_eigenvalue > self.stiffness_floor)


def active_rows(eq: Equilibrium, jacobian: FloatArray) -> FloatArray:
    """``J = [Ω; A; E]`` from the imposed rows ``[Ω; A]``: ``E`` the unit rows of the held
    coordinates, then of the active limits not held (labels: :func:`active_labels`)."""
    index = _held_and_limited(eq)
    if not index:
        return jacobian
    E = np.zeros((len(index), jacobian.shape[-1]))
    E[np.arange(len(index)), index] = 1.0
    return np.vstack([jacobian, E])


def _held_and_limited(eq: Equilibrium) -> list[int]:
    if not eq.problem.fixed and not eq.active_limits:
        return []
    fixed = sorted(set(eq.problem.fixed))
    if not eq.active_limits:
        return fixed
    return fixed + [i for i in eq.active_limits.index.tolist() if i not in fixed]


def active_labels(eq: Equilibrium) -> tuple[str, ...]:
    """Labels of the rows of :func:`active_rows`."""
    g = eq.problem.grasp
    labels = list(g.constraint_labels)
    if not eq.problem.use_contacts:  # the closure rows stay
        labels = labels[g.closure_rows] + labels[g.n_contact_rows :]
    if eq.problem.bodies and g.bodies is not None:  # the body contacts held follow the tendons
        labels += [f"body {g.bodies.pairs[k].label}" for k in eq.problem.bodies]
        for k, anchor in zip(eq.problem.bodies, eq.problem.anchors, strict=False):
            n = len(anchor.tangents)
            labels += [
                f"body {g.bodies.pairs[k].label} no slip" + (f" {t + 1}" if n > 1 else "")
                for t in range(n)
            ]
    fixed = sorted(set(eq.problem.fixed))
    labels += [f"{g.labels[i]} held" for i in fixed]
    limits = eq.active_limits
    labels += [
        f"{g.labels[i]} at {'upper' if u else 'lower'} limit"
        for i, u in zip(limits.index.tolist(), limits.upper.tolist(), strict=True)
        if i not in fixed
    ]
    return tuple(labels)


def stability_core(
    equilibria: Sequence[Equilibrium],
    *,
    rank_rtol: float = RANK_RTOL,
    singular_values: bool = True,
) -> StabilityCore:
    """Rank, reduced stiffness, forces, friction and limit clearance of each equilibrium, from
    the KKT data its solver left; vectorised over the equilibria of one problem shape (grasp,
    held coordinates, number of active rows).

    ``singular_values=False`` (the map's judge): where a cheap bound already shows ``J`` to be
    independent (:func:`~underact.equilibrium.kkt.certify_full_rank`), its singular values are
    not computed — ``rank_ratio`` is then NaN and ``singular_values`` empty for that
    equilibrium; every other number is the same.
    """
    n = len(equilibria)
    data = [eq.kkt_data() for eq in equilibria]
    J_all = [active_rows(eq, d.jacobian) for eq, d in zip(equilibria, data, strict=True)]
    independent = np.zeros(n, dtype=bool)
    ratio = np.zeros(n)
    smallest = np.full(n, np.inf)
    floor = np.zeros(n)
    bases: list[FloatArray] = [np.zeros((0, 0))] * n
    reduced: list[FloatArray] = [np.zeros((0, 0))] * n
    singular: list[FloatArray] = [np.zeros(0)] * n
    weakest = np.full(n, np.inf)
    friction = np.zeros(n)
    clearance = np.full(n, np.inf)
    at = np.full(n, -1, dtype=np.int64)
    groups: dict[tuple[int, tuple[int, ...], int, int], list[int]] = {}
    for i, (eq, J) in enumerate(zip(equilibria, J_all, strict=True)):
        key = (id(eq.problem.grasp), eq.problem.fixed, len(data[i].forces), J.shape[0])
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        idx = np.array(members)
        first = equilibria[members[0]]
        g = first.problem.grasp
        J = np.array([J_all[i] for i in members])
        S = np.array([data[i].pseudo_stiffness for i in members])
        floor[idx] = stiffness_floor(S)
        m, nv = J.shape[1:]
        certified = np.zeros(len(members), dtype=bool)
        if not singular_values:
            certified = certify_full_rank(J, rank_rtol)[0]
        sv = np.full((len(members), min(m, nv)), np.nan)
        unsure = np.flatnonzero(~certified)
        if unsure.size == len(members):
            sv = np.linalg.svd(J, compute_uv=False)
        elif unsure.size:
            sv[unsure] = np.linalg.svd(J[unsure], compute_uv=False)
        if sv.shape[-1] == 0:
            full = np.full(len(members), m <= nv)
            rank = np.zeros(len(members), dtype=np.int64)
            r_ratio = np.ones(len(members))
        else:
            full = (m <= nv) & (sv[:, -1] > rank_rtol * sv[:, 0])
            rank = np.sum(sv > rank_rtol * sv[:, :1], axis=-1)
            r_ratio = sv[:, -1] / sv[:, 0] if m <= nv else np.zeros(len(members))
            if certified.any():
                full[certified], rank[certified] = True, m
        independent[idx], ratio[idx] = full, r_ratio
        # null(J): past the rank, the complete QR of Jᵀ where J has full row rank (the same
        # space), else the right singular vectors (SciPy's null_space rule, rcond=rank_rtol)
        if m <= nv and m:
            V = np.linalg.qr(np.swapaxes(J, -1, -2), mode="complete")[0]
        else:
            V = np.broadcast_to(np.eye(nv), (len(members), nv, nv)).copy()
        deficient = rank < min(m, nv)
        if deficient.any():
            V[deficient] = np.swapaxes(np.linalg.svd(J[deficient], full_matrices=True)[2], -1, -2)
        for r in np.unique(rank).tolist():
            sub = np.flatnonzero(rank == r)
            Z = V[sub][:, :, r:]
            red = np.swapaxes(Z, -1, -2) @ S[sub] @ Z
            if nv > r:
                smallest[idx[sub]] = np.linalg.eigvalsh(red)[:, 0]
            for k, i in enumerate(idx[sub].tolist()):
                bases[i], reduced[i] = Z[k], red[k]
        for k, i in enumerate(members):
            singular[i] = sv[k] if not certified[k] else np.zeros(0)
        # forces: (normal, tangential…) per contact
        if data[members[0]].forces:
            per_contact = [
                np.array([data[i].forces[c] for i in members])
                for c in range(len(data[members[0]].forces))
            ]
            normal = np.stack([f[:, 0] for f in per_contact], axis=-1)
            shear = np.stack([np.linalg.norm(f[:, 1:], axis=-1) for f in per_contact], axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                costs = np.where(normal > 0, shear / np.where(normal > 0, normal, 1.0), np.inf)
            weakest[idx], friction[idx] = normal.min(axis=-1), costs.max(axis=-1)
        # body contacts with friction (bodies="friction") need their share too
        for i in members:
            if equilibria[i].problem.anchors:
                friction[i] = max(friction[i], body_friction_cost(equilibria[i]))
        # limit clearance of the coordinates not held
        lo, hi = g.limits()
        x = limit_offsets(g, np.array([equilibria[i].q for i in members]))
        gap = np.minimum(x - lo, hi - x)
        gap[:, list(first.problem.fixed)] = np.inf
        gap = np.where(np.isfinite(gap), gap, np.inf)
        k = np.argmin(gap, axis=-1)
        least = gap[np.arange(len(members)), k]
        clearance[idx] = least
        at[idx] = np.where(np.isfinite(least), k, -1)
    return StabilityCore(
        independent,
        ratio,
        smallest,
        weakest,
        friction,
        clearance,
        at,
        J_all,
        bases,
        reduced,
        singular,
        floor,
    )


def active_contacts(eq: Equilibrium) -> list[Any]:
    """The contacts whose rows the equilibrium imposed (none for a free hand)."""
    return list(eq.problem.grasp.contacts) if eq.problem.use_contacts else []


def contact_forces(eq: Equilibrium, state: KinematicState) -> tuple[ContactForce, ...]:
    """Each imposed contact's force on the object, split into normal and shear."""
    rows = eq.problem.grasp.contact_rows
    return tuple(
        c.split_force(state, eq.lam[sl]) for c, sl in zip(active_contacts(eq), rows, strict=False)
    )


def body_friction_cost(eq: Equilibrium) -> float:
    """The largest ``|shear| / f`` of the body contacts ``eq`` holds with friction (0 for
    none; :attr:`~underact.equilibrium.Equilibrium.body_friction`)."""
    return float(np.max(eq.body_friction, initial=0.0))


def friction_cost(forces: tuple[ContactForce, ...]) -> float:
    """``max_i |λ_S,i| / λ_N,i`` (eq. 21); ``inf`` if a normal force is not positive."""
    if not forces:
        return 0.0
    costs = [f.shear_magnitude / f.normal if f.normal > 0 else np.inf for f in forces]
    return float(max(costs))


def active_constraints(
    eq: Equilibrium, state: KinematicState
) -> tuple[FloatArray, tuple[str, ...]]:
    """``J = [Ω; A; E]`` at ``eq`` with the labels of its rows (see :func:`active_rows`)."""
    return active_rows(eq, eq.problem.constraint_jacobian(state)), active_labels(eq)


def analyse_stability(
    eq: Equilibrium,
    *,
    min_normal_force: float = MIN_NORMAL_FORCE,
    rank_rtol: float = RANK_RTOL,
    check_clearance: bool = True,
) -> Stability:
    """Evaluate the stability conditions at the equilibrium ``eq`` (:func:`stability_core`
    with the labels, margins and details).

    Args:
        eq: A solved equilibrium (converged or not: the first condition says).
        min_normal_force: Normal force [N] a contact must exceed to count as pushing (the
            default 1 µN is a margin above rounding: at the tendon inputs of first contact
            the normal force is zero to rounding and must not count as a grasp).
        rank_rtol: Singular values of ``J`` below ``rank_rtol · σ_max`` count as zero.
        check_clearance: Also measure the clearance between fingers (collision geometry).
    """
    g = eq.problem.grasp
    s = eq.settings
    core = stability_core([eq], rank_rtol=rank_rtol)
    data = eq.kkt_data()
    S = data.pseudo_stiffness
    J, labels = core.active_jacobian[0], active_labels(eq)
    conditions = []

    worst = max(eq.stationarity / s.stationarity_tol, eq.constraint_violation / s.constraint_tol)
    conditions.append(
        Condition(
            ConditionName.EQUILIBRIUM.value,
            eq.converged,
            float(1.0 - worst),
            "1 (fraction of tolerance left)",
            f"stationarity {eq.stationarity:.3g} (tol {s.stationarity_tol:.1g}), constraint "
            f"violation {eq.constraint_violation:.3g} (tol {s.constraint_tol:.1g}); {eq.reason}",
        )
    )
    sv = core.singular_values[0]
    conditions.append(
        Condition(
            ConditionName.INDEPENDENT_CONSTRAINTS.value,
            bool(core.independent[0]),
            float(core.rank_ratio[0]),
            "1 (σ_min/σ_max of [Ω; A; limits])",
            f"{J.shape[0]} active rows, {g.nv} coordinates, σ_min {sv[-1]:.3g}",
        )
    )
    Z, reduced = core.null_basis[0], core.reduced[0]
    smallest = float(core.smallest_eigenvalue[0])
    zero = abs(smallest) <= float(core.stiffness_floor[0])  # of either sign
    conditions.append(
        Condition(
            ConditionName.POSITIVE_REDUCED_STIFFNESS.value,
            bool(core.positive_stiffness[0]),
            smallest,
            "N·m/rad (mixed: smallest eigenvalue of ZᵀSZ)",
            f"{Z.shape[1]} free motion(s) with the constraints held"
            + (
                f"; the smallest is zero to rounding (at most {ZERO_STIFFNESS_RTOL:g} of "
                "max|S|): a motion nothing resists"
                if zero
                else ""
            ),
        )
    )

    state = eq.kinematics() if active_contacts(eq) else None
    forces = contact_forces(eq, state) if state is not None else ()
    weakest = float(core.weakest_normal[0])
    conditions.append(
        Condition(
            ConditionName.NORMAL_FORCES_PUSH.value,
            bool(weakest > min_normal_force),
            weakest - min_normal_force,
            "N",
            ", ".join(
                f"{c.pad.name} {f.normal:.4g} N"
                for c, f in zip(active_contacts(eq), forces, strict=True)
            )
            or "no contacts",
        )
    )

    least = float(core.limit_clearance[0])
    at = g.labels[int(core.limit_at[0])] if core.limit_at[0] >= 0 else "—"
    conditions.append(
        Condition(
            ConditionName.WITHIN_LIMITS.value,
            bool(least >= -LIMIT_SLACK),
            least,
            "m or rad",
            f"least clearance at {at}"
            + (f"; active: {', '.join(eq.active_limits.labels)}" if eq.active_limits else ""),
        )
    )
    return Stability(
        stable=all(c.satisfied for c in conditions),
        conditions=tuple(conditions),
        forces=forces,
        friction_cost=max(friction_cost(forces), body_friction_cost(eq)),
        pseudo_stiffness=S,
        active_jacobian=J,
        active_labels=labels,
        null_basis=Z,
        reduced_stiffness=reduced,
        finger_clearance=g.hand.finger_clearance(g.to_pinocchio(eq.q)) if check_clearance else None,
    )
