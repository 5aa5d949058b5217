r"""Stability of an equilibrium (METHOD §5, paper eqs. 7 and 9) and the friction cost (21).

A configuration is a stable grasp when

1. the equilibrium residuals are within tolerance;
2. the active constraints ``J = [Ω; A; E]`` (``E``: rows of the active limits) have full row
   rank — the constraints are independent;
3. the reduced pseudo-stiffness ``Zᵀ S Z`` is positive definite, ``Z`` a basis of ``null(J)``;
4. every contact's normal force pushes;
5. every joint and pad coordinate is within its limits.

Each condition is reported with its margin (how far it is from failing, in its own unit).
The friction cost is ``f = max_i |λ_S,i| / λ_N,i``, the friction coefficient the grasp needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.equilibrium import Equilibrium
from underact.kinematics import KinematicState
from underact.plugins.contacts.base import ContactForce

FloatArray = NDArray[np.float64]

#: Normal force [N] a contact must exceed to count as pushing (see :func:`analyse_stability`).
MIN_NORMAL_FORCE = 1e-6
#: Singular values of ``J`` below this fraction of the largest count as zero.
RANK_RTOL = 1e-9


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
        """The condition called ``name``."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the conditions that fail."""
        return tuple(c.name for c in self.conditions if not c.satisfied)


def active_contacts(eq: Equilibrium) -> list[Any]:
    """The contacts whose rows the equilibrium imposed (none for a free hand)."""
    return list(eq.problem.grasp.contacts) if eq.problem.use_contacts else []


def contact_forces(eq: Equilibrium, state: KinematicState) -> tuple[ContactForce, ...]:
    """Each imposed contact's force on the object, split into normal and shear."""
    out = []
    start = 0
    for c in active_contacts(eq):
        out.append(c.split_force(state, eq.lam[start : start + c.rows]))
        start += c.rows
    return tuple(out)


def friction_cost(forces: tuple[ContactForce, ...]) -> float:
    """``max_i |λ_S,i| / λ_N,i`` (eq. 21); ``inf`` if a normal force is not positive."""
    if not forces:
        return 0.0
    costs = [f.shear_magnitude / f.normal if f.normal > 0 else np.inf for f in forces]
    return float(max(costs))


def active_constraints(
    eq: Equilibrium, state: KinematicState
) -> tuple[FloatArray, tuple[str, ...]]:
    """``J = [Ω; A; E]`` at ``eq`` with the labels of its rows."""
    g = eq.problem.grasp
    _, jac = eq.problem.constraints(state)
    labels = list(g.constraint_labels)
    if not eq.problem.use_contacts:
        labels = labels[g.n_contact_rows :]
    rows = [jac]
    fixed = set(eq.problem.fixed)
    for i in sorted(fixed):
        e = np.zeros((1, g.nv))
        e[0, i] = 1.0
        rows.append(e)
        labels.append(f"{g.labels[i]} held")
    for text in eq.active_limits:
        label, _, side = text.rpartition(" ")
        i = g.labels.index(label)
        if i in fixed:
            continue
        e = np.zeros((1, g.nv))
        e[0, i] = 1.0
        rows.append(e)
        labels.append(f"{label} at {side} limit")
    return np.vstack(rows), tuple(labels)


def analyse_stability(
    eq: Equilibrium,
    *,
    min_normal_force: float = MIN_NORMAL_FORCE,
    rank_rtol: float = RANK_RTOL,
    check_clearance: bool = True,
) -> Stability:
    """Evaluate the conditions of METHOD §5 at the equilibrium ``eq``.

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
    state = eq.kinematics()
    S = eq.problem.lagrangian_hessian(state, eq.lam, eq.mu)
    S = 0.5 * (S + S.T)
    J, labels = active_constraints(eq, state)
    conditions = []

    worst = max(eq.stationarity / s.stationarity_tol, eq.constraint_violation / s.constraint_tol)
    conditions.append(
        Condition(
            "equilibrium",
            eq.converged,
            float(1.0 - worst),
            "1 (fraction of tolerance left)",
            f"stationarity {eq.stationarity:.3g} (tol {s.stationarity_tol:.1g}), constraint "
            f"violation {eq.constraint_violation:.3g} (tol {s.constraint_tol:.1g}); {eq.reason}",
        )
    )

    _, sv, vh = np.linalg.svd(J, full_matrices=True)
    full_rank = J.shape[0] <= J.shape[1] and sv[-1] > rank_rtol * sv[0]
    conditions.append(
        Condition(
            "independent constraints",
            bool(full_rank),
            float(sv[-1] / sv[0]) if J.shape[0] <= J.shape[1] else 0.0,
            "1 (σ_min/σ_max of [Ω; A; limits])",
            f"{J.shape[0]} active rows, {g.nv} coordinates, σ_min {sv[-1]:.3g}",
        )
    )

    # null(J): the right singular vectors past the rank (SciPy's null_space, rcond=rank_rtol)
    rank = int(np.sum(sv > rank_rtol * sv[0])) if sv.size else 0
    Z = vh[rank:].T
    reduced = Z.T @ S @ Z
    eig = np.linalg.eigvalsh(reduced) if Z.shape[1] else np.zeros(0)
    smallest = float(eig[0]) if eig.size else np.inf
    conditions.append(
        Condition(
            "positive reduced stiffness",
            bool(smallest > 0.0),
            smallest,
            "N·m/rad (mixed: smallest eigenvalue of ZᵀSZ)",
            f"{Z.shape[1]} free motion(s) with the constraints held",
        )
    )

    forces = contact_forces(eq, state)
    normals = [f.normal for f in forces]
    weakest = float(min(normals)) if normals else np.inf
    conditions.append(
        Condition(
            "normal forces push",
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

    lo, hi = g.limits()
    x = g.difference(g.initial_guess_zero(), eq.q)
    clearance = np.minimum(x - lo, hi - x)
    finite = np.isfinite(clearance)
    free = [i for i in np.flatnonzero(finite) if i not in eq.problem.fixed]
    least = float(np.min(clearance[free])) if free else np.inf
    at = g.labels[free[int(np.argmin(clearance[free]))]] if free else "—"
    conditions.append(
        Condition(
            "within limits",
            bool(least >= -1e-9),
            least,
            "m or rad",
            f"least clearance at {at}"
            + (f"; active: {', '.join(eq.active_limits)}" if eq.active_limits else ""),
        )
    )
    return Stability(
        stable=all(c.satisfied for c in conditions),
        conditions=tuple(conditions),
        forces=forces,
        friction_cost=friction_cost(forces),
        pseudo_stiffness=S,
        active_jacobian=J,
        active_labels=labels,
        null_basis=Z,
        reduced_stiffness=reduced,
        finger_clearance=g.hand.finger_clearance(state.q_pin) if check_clearance else None,
    )
