r"""Local sensitivity of an equilibrium (docs/derivations.md; paper eqs. 10–14).

Differentiating the equilibrium (5) with the active constraints ``J = [Ω; A; E]`` gives

.. math::
    \begin{bmatrix} S & J^\top \\ J & 0 \end{bmatrix}
    \begin{bmatrix} δq \\ δy \end{bmatrix} =
    \begin{bmatrix} δτ \\ (0;\, δα;\, 0) \end{bmatrix},

``δτ`` an external generalised force on the object (the ``--wrench`` of the report), ``δα`` a
change of the tendon inputs. Read off (12)–(14): the compliance ``C = ∂u/∂w``, the mobility
``M = ∂u/∂α``, the force transmissions ``L_λ = ∂λ/∂w``, ``L_μ = ∂μ/∂w`` and the contact and
actuator stiffnesses ``K_λ = ∂λ/∂α``, ``K_μ = ∂μ/∂α``. Contact forces are reported as each
contact's normal and shear force; their rates include the turning of the contact frame
(``ContactModel.force_jacobian``).
The matrix is invertible exactly when the constraints are independent and ``Zᵀ S Z ≻ 0``; when
either fails, or a limit is weakly active (the derivative is one-sided there), the sensitivity
is refused with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.analysis.stability import (
    ConditionName,
    Stability,
    active_contacts,
    analyse_stability,
)
from underact.equilibrium import Equilibrium, kkt_matrix
from underact.errors import UnderactError

FloatArray = NDArray[np.float64]


class SensitivityUndefined(UnderactError):
    """The sensitivity is not defined at this equilibrium; ``condition`` says which failed."""

    def __init__(self, condition: str, detail: str) -> None:
        self.condition = condition
        super().__init__(f"sensitivity refused: {condition} — {detail}")


@dataclass(frozen=True)
class LabelledMatrix:
    """A matrix with labelled rows and columns and the unit of each."""

    rows: tuple[str, ...]
    cols: tuple[str, ...]
    matrix: FloatArray
    row_units: tuple[str, ...]
    col_units: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``rows``, ``cols``, ``matrix`` (SI), ``row_units``, ``col_units``."""
        return {
            "rows": list(self.rows),
            "cols": list(self.cols),
            "matrix": self.matrix.tolist(),
            "row_units": list(self.row_units),
            "col_units": list(self.col_units),
        }

    def entry(self, row: str, col: str) -> float:
        """The entry at the labelled row and column."""
        return float(self.matrix[self.rows.index(row), self.cols.index(col)])


@dataclass(frozen=True)
class Sensitivity:
    """The blocks of (12), in object coordinates, with contact forces as normal and shear.

    Attributes:
        compliance: ``C``: object pose per external wrench.
        mobility: ``M``: object pose per tendon input.
        force_transmission: ``L_λ``: contact normal/shear forces per external wrench.
        tension_transmission: ``L_μ``: tendon tensions per external wrench.
        contact_stiffness: ``K_λ``: contact normal/shear forces per tendon input.
        actuator_stiffness: ``K_μ``: tendon tensions per tendon input.
        dq_dalpha: Every coordinate per tendon input (``nv × n_tendons``).
        dq_dwrench: Every coordinate per external wrench component.
    """

    compliance: LabelledMatrix
    mobility: LabelledMatrix
    force_transmission: LabelledMatrix
    tension_transmission: LabelledMatrix
    contact_stiffness: LabelledMatrix
    actuator_stiffness: LabelledMatrix
    dq_dalpha: FloatArray
    dq_dwrench: FloatArray


def object_rows(eq: Equilibrium) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Labels and units of the object pose rows."""
    if eq.problem.grasp.hand.motion == "planar":
        return ("x", "y", "psi"), ("m", "m", "rad")
    return ("x", "y", "z", "rx", "ry", "rz"), ("m", "m", "m", "rad", "rad", "rad")


def wrench_columns(eq: Equilibrium) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Labels and units of the external wrench components (``--wrench``)."""
    if eq.problem.grasp.hand.motion == "planar":
        return ("fx", "fy", "tau"), ("N", "N", "N·m")
    return ("fx", "fy", "fz", "tx", "ty", "tz"), ("N", "N", "N", "N·m", "N·m", "N·m")


def analyse_sensitivity(eq: Equilibrium, stability: Stability | None = None) -> Sensitivity:
    """Solve (10) for every wrench component and every tendon input.

    Raises:
        SensitivityUndefined: the equilibrium did not converge, the constraints are dependent,
            ``Zᵀ S Z`` is not positive definite, or a limit is weakly active.
    """
    g = eq.problem.grasp
    stability = stability or analyse_stability(eq)
    for name in (
        ConditionName.EQUILIBRIUM,
        ConditionName.INDEPENDENT_CONSTRAINTS,
        ConditionName.POSITIVE_REDUCED_STIFFNESS,
    ):
        cond = stability.condition(name)
        if not cond.satisfied:
            raise SensitivityUndefined(name.value, cond.detail)
    z = eq.limit_forces
    for i, text in zip(eq.active_limits.index.tolist(), eq.active_limits.labels, strict=True):
        scale = max(1.0, float(np.max(np.abs(eq.mu), initial=0.0)))
        if abs(z[i]) < 1e-8 * scale:
            raise SensitivityUndefined(
                "weakly active limit",
                f"{text}: the limit holds with no reaction ({z[i]:.2g}), so the derivative is "
                "one-sided there",
            )
    state = eq.kinematics()
    S = stability.pseudo_stiffness
    J = stability.active_jacobian
    nv, nj = g.nv, J.shape[0]
    kkt = kkt_matrix(S, J)
    wrench_labels, wrench_units = wrench_columns(eq)
    n_t = len(g.tendons)
    m_c = g.n_contact_rows
    # right-hand sides: one per wrench component, one per tendon input
    obj_jac = state.jacobian(g.hand.object_frame)  # (v; ω) of the object, world axes
    rhs = np.zeros((nv + nj, len(wrench_labels) + n_t))
    for k in range(len(wrench_labels)):
        if g.hand.motion == "planar":
            rhs[g.object_v.start + k, k] = 1.0
        else:
            rhs[:nv, k] = obj_jac[k]  # a force does work on v, a torque on ω
    for j in range(n_t):
        rhs[nv + m_c + j, len(wrench_labels) + j] = 1.0
    sol = np.asarray(np.linalg.solve(kkt, rhs), dtype=np.float64)
    dq, dy = sol[:nv], sol[nv:]
    n_w = len(wrench_labels)

    pose_rows, pose_units = object_rows(eq)
    pose_map = _pose_map(eq, state)
    tendon_labels = tuple(t.label for t in g.tendons)
    tendon_units = tuple("m" if t.unit() == "length" else "rad" for t in g.tendons)
    force_rows, force_units = _force_labels(eq)
    dforce = _force_rates(eq, state, dq, dy[:m_c])

    def block(
        rows: tuple[str, ...],
        runits: tuple[str, ...],
        cols: tuple[str, ...],
        cunits: tuple[str, ...],
        m: FloatArray,
    ) -> LabelledMatrix:
        return LabelledMatrix(rows, cols, m, runits, cunits)

    return Sensitivity(
        compliance=block(
            pose_rows, pose_units, wrench_labels, wrench_units, pose_map @ dq[:, :n_w]
        ),
        mobility=block(pose_rows, pose_units, tendon_labels, tendon_units, pose_map @ dq[:, n_w:]),
        force_transmission=block(
            force_rows, force_units, wrench_labels, wrench_units, dforce[:, :n_w]
        ),
        tension_transmission=block(
            tuple(f"tension.{t}" for t in tendon_labels),
            ("N",) * n_t,
            wrench_labels,
            wrench_units,
            dy[m_c : m_c + n_t, :n_w],
        ),
        contact_stiffness=block(
            force_rows, force_units, tendon_labels, tendon_units, dforce[:, n_w:]
        ),
        actuator_stiffness=block(
            tuple(f"tension.{t}" for t in tendon_labels),
            ("N",) * n_t,
            tendon_labels,
            tendon_units,
            dy[m_c : m_c + n_t, n_w:],
        ),
        dq_dalpha=dq[:, n_w:],
        dq_dwrench=dq[:, :n_w],
    )


def _pose_map(eq: Equilibrium, state: Any) -> FloatArray:
    """Rows mapping ``δq`` to the object pose rows (world axes)."""
    g = eq.problem.grasp
    if g.hand.motion == "planar":
        m = np.zeros((3, g.nv))
        m[:, g.object_v] = np.eye(3)
        return m
    return np.asarray(state.jacobian(g.hand.object_frame))


def _force_labels(eq: Equilibrium) -> tuple[tuple[str, ...], tuple[str, ...]]:
    rows: list[str] = []
    for c in active_contacts(eq):
        n_t = 1 if c.motion == "planar" else 2
        rows.append(f"{c.pad.name}.normal")
        rows.extend(f"{c.pad.name}.shear" + ("" if n_t == 1 else f"{k + 1}") for k in range(n_t))
    return tuple(rows), ("N",) * len(rows)


def force_vector(grasp: Any, state: Any, lam: FloatArray) -> FloatArray:
    """Stack each contact's ``(normal, signed shear components)`` [N]."""
    out: list[FloatArray] = [
        c.force_components(state, lam[sl])
        for c, sl in zip(grasp.contacts, grasp.contact_rows, strict=True)
    ]
    return np.concatenate(out) if out else np.zeros(0)


def _force_rates(eq: Equilibrium, state: Any, dq: FloatArray, dlam: FloatArray) -> FloatArray:
    """``∂F/∂q δq + ∂F/∂λ δλ`` for each column: the rates of the normal and shear forces."""
    blocks = []
    for c, sl in zip(active_contacts(eq), eq.problem.grasp.contact_rows, strict=False):
        fq, fl = c.force_jacobian(state, eq.lam[sl])
        blocks.append(fq @ dq + fl @ dlam[sl])
    return np.vstack(blocks) if blocks else np.zeros((0, dq.shape[1]))
