"""What the solver returns: an :class:`Equilibrium` with its status, active limits and KKT data.

Every result of :func:`~underact.equilibrium.solve_equilibrium` and
:func:`~underact.equilibrium.solve_equilibria` is an :class:`Equilibrium`, converged or not; it
keeps what the solver computed at its last iterate (the pseudo-stiffness ``S``, the constraint
Jacobian ``[Ω; A]`` and each contact's force components) so that the stability judgement that
follows need not evaluate them again (docs/derivations.md, "The equilibrium solver").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from underact.equilibrium.problem import EquilibriumProblem, SolverSettings
from underact.errors import UnderactError
from underact.kinematics import KinematicState

FloatArray = NDArray[np.float64]
#: A friction force [N] at most this, at a body contact that does not push, is none.
_SHEAR_TOL = 1e-9
IndexArray = NDArray[np.int64]


class Status(str, Enum):
    """Why the solver stopped (the value is the string reports and map files show)."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    LINE_SEARCH_FAILED = "line_search_failed"
    QP_FAILED = "qp_failed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True, eq=False)
class ActiveLimits:
    """The coordinates at a limit: tangent indices and which side, the labels derived.

    Attributes:
        index: Tangent coordinate indices at a limit, increasing.
        upper: For each, whether it is the upper limit (else the lower).
        coordinate_labels: The labels of every tangent coordinate (:attr:`Grasp.labels`).
    """

    index: IndexArray
    upper: NDArray[np.bool_]
    coordinate_labels: tuple[str, ...] = field(repr=False)

    @classmethod
    def none(cls, coordinate_labels: tuple[str, ...] = ()) -> ActiveLimits:
        """No limit active."""
        return cls(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), coordinate_labels)

    @classmethod
    def from_masks(
        cls,
        at_lower: NDArray[np.bool_],
        at_upper: NDArray[np.bool_],
        coordinate_labels: tuple[str, ...],
    ) -> ActiveLimits:
        """From per-coordinate masks (a coordinate at both counts as at its lower limit)."""
        index = np.flatnonzero(at_lower | at_upper).astype(np.int64)
        return cls(index, ~at_lower[index], coordinate_labels)

    @classmethod
    def from_labels(
        cls, labels: tuple[str, ...] | list[str], coordinate_labels: list[str]
    ) -> ActiveLimits:
        """From ``"<coordinate> lower|upper"`` labels (e.g. to build a case by hand)."""
        pairs = sorted(
            (coordinate_labels.index(text.rsplit(" ", 1)[0]), text.rsplit(" ", 1)[1] == "upper")
            for text in labels
        )
        return cls(
            np.array([i for i, _ in pairs], dtype=np.int64),
            np.array([u for _, u in pairs], dtype=bool),
            tuple(coordinate_labels),
        )

    @property
    def labels(self) -> tuple[str, ...]:
        """``"<coordinate label> lower"`` or ``"… upper"`` for each active limit."""
        return tuple(
            f"{self.coordinate_labels[i]} {'upper' if u else 'lower'}"
            for i, u in zip(self.index.tolist(), self.upper.tolist(), strict=True)
        )

    def __len__(self) -> int:
        return int(self.index.size)

    def __bool__(self) -> bool:
        return bool(self.index.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ActiveLimits):
            return NotImplemented
        return np.array_equal(self.index, other.index) and np.array_equal(self.upper, other.upper)

    __hash__ = None  # type: ignore[assignment]


class KKTData(NamedTuple):
    """What the solver evaluated at its last iterate ``(q, λ, μ)``.

    Attributes:
        pseudo_stiffness: ``S = ∇²V + Σ λ_i ∇²ω_i + Σ μ_j ∇²a_j`` (eq. 7), symmetrised,
            ``nv × nv`` [N·m/rad, N/m].
        jacobian: ``[Ω; A]`` of the imposed rows (contact rows only with contacts).
        forces: Each imposed contact's ``force_components`` ``(normal, tangential…)`` [N].
        q: The configuration they were evaluated at; ``lam`` and ``mu`` the multipliers.
    """

    pseudo_stiffness: FloatArray
    jacobian: FloatArray
    forces: tuple[FloatArray, ...]
    q: FloatArray
    lam: FloatArray
    mu: FloatArray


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
        active_limits: The coordinates at a limit (held coordinates excluded).
        converged: Whether both tolerances were met.
        status: Why it stopped (:class:`Status`).
        reason: One line saying why it stopped.
        iterations: SQP iterations.
        stationarity: ``|∇V + Ωᵀλ + Aᵀμ + z|∞`` at ``q``.
        constraint_violation: ``|[ω; a − α]|∞`` at ``q``.
        energy: ``V(q) − wᵀu`` [J].
        problem: The problem solved.
        infeasible: The last step's linearised constraints could not be met within the limits
            (the tendons cannot be moved so far with the joints on their stops).
        kkt: ``S``, ``[Ω; A]`` and the contact forces at ``(q, λ, μ)``, as the solver left them.
        state: The kinematics at ``q``, kept (with what the solver computed there) for the
            analyses that follow, when the solver left it; ``None`` otherwise.
        body_multipliers: ``ν`` of the body rows held: a gap row per pair of
            ``problem.bodies``, then the tangent rows of their anchors (``problem.anchors``,
            with friction); their contact forces are :attr:`body_forces` and
            :attr:`body_shear`.
        clearance: The smallest gap [m] of every body pair at ``q`` (negative: two bodies
            interpenetrate), NaN without body contacts; ``clearance_pair`` its pair's index.
    """

    q: FloatArray
    lam: FloatArray
    mu: FloatArray
    limit_forces: FloatArray
    active_limits: ActiveLimits
    converged: bool
    status: Status
    reason: str
    iterations: int
    stationarity: float
    constraint_violation: float
    energy: float
    problem: EquilibriumProblem
    infeasible: bool = False
    kkt: KKTData | None = field(default=None, repr=False, compare=False)
    state: KinematicState | None = field(default=None, repr=False, compare=False)
    body_multipliers: FloatArray = field(default_factory=lambda: np.zeros(0), compare=False)
    clearance: float = float("nan")
    clearance_pair: int = -1

    @property
    def body_forces(self) -> FloatArray:
        """The force [N] pushing apart each body pair held, ``f_k = −ν_k`` (≥ 0 when the
        active set settled)."""
        return -np.asarray(self.body_multipliers)[: len(self.problem.bodies)]

    @property
    def body_shear(self) -> list[FloatArray]:
        """For each body pair held, the friction force [N] along its anchor's tangents,
        ``−ν_i`` of its tangent rows (empty without friction, or where the other constraints
        already keep the contact from slipping: see :class:`~underact.bodies.BodyAnchor`)."""
        nu = np.asarray(self.body_multipliers)
        start = len(self.problem.bodies)
        out = []
        for anchor in self.problem.anchors:
            out.append(-nu[start : start + len(anchor.tangents)])
            start += len(anchor.tangents)
        if not self.problem.anchors:
            out = [np.zeros(0)] * len(self.problem.bodies)
        return out

    @property
    def body_friction(self) -> FloatArray:
        """For each body pair held, the friction it needs, ``|shear| / f`` (0 without a tangent
        row; where it does not push, ``inf`` if it shears, else 0)."""
        forces = self.body_forces
        out = np.zeros(len(forces))
        for k, (f, shear) in enumerate(zip(forces.tolist(), self.body_shear, strict=True)):
            t = float(np.linalg.norm(shear))
            out[k] = t / f if f > 0.0 else (np.inf if t > _SHEAR_TOL else 0.0)
        return out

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

    def kkt_data(self) -> KKTData:
        """:attr:`kkt` when it was evaluated at this ``(q, λ, μ)``, else evaluated anew."""
        data = self.kkt
        if data is not None and (
            (data.q is self.q and data.lam is self.lam and data.mu is self.mu)
            or (
                np.array_equal(data.q, self.q)
                and np.array_equal(data.lam, self.lam)
                and np.array_equal(data.mu, self.mu)
            )
        ):
            return data
        state = self.kinematics()
        problem = self.problem
        mu = np.concatenate([self.mu, self.body_multipliers]) if problem.bodies else self.mu
        S = problem.lagrangian_hessian(state, self.lam, mu)
        _, jac = problem.constraints(state)
        contacts = problem.grasp.contacts if problem.use_contacts else []
        rows = problem.grasp.contact_rows
        forces = tuple(
            np.asarray(c.force_components(state, self.lam[sl]), dtype=np.float64)
            for c, sl in zip(contacts, rows, strict=False)
        )
        return KKTData(0.5 * (S + S.T), jac, forces, self.q, self.lam, self.mu)


class EquilibriumNotFound(UnderactError):
    """The solver did not converge; carries the :class:`Equilibrium` it reached."""

    def __init__(self, result: Equilibrium) -> None:
        self.result = result
        super().__init__(
            f"equilibrium not found ({result.status}): {result.reason}; stationarity "
            f"{result.stationarity:.3g}, constraint violation {result.constraint_violation:.3g} "
            f"after {result.iterations} iterations"
        )


def require_converged(result: Equilibrium) -> Equilibrium:
    """``result`` if it converged, else raise :class:`EquilibriumNotFound` carrying it."""
    if not result.converged:
        raise EquilibriumNotFound(result)
    return result


__all__ = [
    "ActiveLimits",
    "Equilibrium",
    "EquilibriumNotFound",
    "KKTData",
    "Status",
    "require_converged",
]
