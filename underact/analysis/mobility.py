r"""Mobility of a grasp (docs/method.md §7): the Grübler count and the instantaneous rank count.

* **Chebyshev–Grübler–Kutzbach**: nominal DOF of hand and object minus the DOF every contact
  removes (its own coordinates eliminated) minus the DOF the hand's closures remove (one per
  coupling, 2 planar or 3 spatial per point loop) minus one per actuator. A flexure counts as one
  bending DOF; its extra modes and the contact parameters are *internal* DOF, elastically
  restrained or eliminated by the contacts, listed apart.
* **Instantaneous**: ``n − rank([Ω; A])`` over all ``n`` tangent coordinates, and the degree of
  overconstraint ``rows − rank``. Removing the flexures' extra modes gives the nominal
  instantaneous mobility, comparable with the Grübler count.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from underact.bodies import BodyAnchor
from underact.grasp import Grasp
from underact.kinematics import FloatArray


@dataclass(frozen=True)
class MobilityCount:
    """Mobility of a grasp.

    Attributes:
        grubler: Chebyshev–Grübler–Kutzbach mobility.
        hand_dof: Nominal DOF of the hand (one per joint, one per flexure).
        object_dof: DOF of the free object (3 planar, 6 spatial).
        contact_dof_removed: DOF removed by the contacts, summed.
        closure_dof_removed: DOF removed by the hand's couplings and loop closures.
        actuators: Number of actuators (tendons and direct drives).
        coordinates: Labels of all tangent coordinates (``n`` of them).
        internal_dof: Coordinates beyond the nominal DOF: extra flexure modes and contact
            parameters.
        rows: Rows of ``[Ω; A]``.
        rank: Numerical rank of ``[Ω; A]`` at the evaluated configuration.
        instantaneous: ``n − rank``.
        instantaneous_nominal: ``instantaneous`` less the extra flexure modes.
        overconstraint: ``rows − rank``.
        smallest_singular_value: Smallest of the ``min(rows, n)`` singular values of
            ``[Ω; A]`` (how far it is from losing rank; mixed units).
        contact_residual: ``|ω|`` at the evaluated configuration [m/rad].
        contacts_closed: Whether the pads touch the object there.
        couplings: The hand's coupling and loop rows: one entry per coupling (``follower``,
            ``leader``, ``multiplier``, ``offset``) and per loop (``name``, ``link_a``,
            ``link_b``), each with its ``rows`` (they are among ``rows``).
        body_contacts: Labels of the body contacts held there (:mod:`underact.bodies`): each
            removes one DOF in both counts (its row ``g = 0`` joins ``[Ω; A]``), and with
            friction (``bodies="friction"``) one more per tangent (1 planar, 2 spatial: its
            no-slip rows join too; the rank counts those the other rows already imply once).
        body_dof_removed: The DOF the body contacts remove from the Grübler count (one each,
            and with friction one more per tangent).
    """

    grubler: int
    hand_dof: int
    object_dof: int
    contact_dof_removed: int
    actuators: int
    coordinates: list[str]
    internal_dof: list[str]
    rows: int
    rank: int
    instantaneous: int
    instantaneous_nominal: int
    overconstraint: int
    smallest_singular_value: float
    contact_residual: float
    contacts_closed: bool
    closure_dof_removed: int = 0
    couplings: list[dict[str, object]] = field(default_factory=list)
    body_contacts: list[str] = field(default_factory=list)
    body_dof_removed: int = 0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary."""
        return asdict(self)


def grubler_count(grasp: Grasp) -> tuple[int, int, int, int, int]:
    """``(mobility, hand_dof, object_dof, contact_dof_removed, actuators)``; the mobility also
    subtracts the closures' DOF (``grasp.closures.dof_removed``)."""
    hand_dof = grasp.hand.nominal_dof()
    object_dof = grasp.hand.object_nv
    removed = sum(c.dof_removed for c in grasp.contacts)
    actuators = len(grasp.tendons)
    closures = grasp.closures.dof_removed
    mobility = hand_dof + object_dof - removed - closures - actuators
    return mobility, hand_dof, object_dof, removed, actuators


def mobility(
    grasp: Grasp,
    q: FloatArray,
    *,
    contacts_closed: bool = True,
    rtol: float = 1e-9,
    bodies: Sequence[int] | None = None,
    anchors: Sequence[BodyAnchor] | None = None,
) -> MobilityCount:
    """Count the mobility of ``grasp`` at configuration ``q``.

    Args:
        grasp: The grasp.
        q: Configuration at which ``[Ω; A]`` is evaluated (the pads on the object).
        contacts_closed: Whether ``q`` satisfies the contacts (recorded in the result).
        rtol: Singular values below ``rtol · σ_max`` count as zero.
        bodies: The body pairs in contact at ``q`` (an equilibrium's ``problem.bodies``);
            ``None``: those whose gap is within ``START_GAP`` of zero there.
        anchors: With friction, their anchors (an equilibrium's ``problem.anchors``: the
            tangent rows it holds); ``None``: each set at ``q`` with every tangent.
    """
    g, hand_dof, object_dof, removed, actuators = grubler_count(grasp)
    state = grasp.state(q, order=1)
    jac = grasp.constraint_jacobian(state)
    held: list[int] = []
    body_removed = 0
    pairs = grasp.bodies
    if pairs is not None:
        if bodies is None:
            from underact.bodies import START_GAP

            gaps = pairs.gaps(grasp.to_pinocchio(q))
            bodies = [int(k) for k in np.flatnonzero(np.abs(gaps) <= START_GAP)]
        held = list(bodies)
        if held:
            q_pin = grasp.to_pinocchio(q)
            jac = np.vstack([jac, pairs.rows(q, q_pin, held, 1)[1]])
            body_removed = len(held)
            if grasp.body_friction:  # a contact that does not slide: its tangent rows too
                if anchors is None or len(anchors) != len(held):
                    anchors = [pairs.anchor(q_pin, k) for k in held]
                jac = np.vstack([jac, pairs.anchor_rows(q, q_pin, anchors)[1]])
                body_removed += sum(len(a.tangents) for a in anchors)
            g -= body_removed
    n = grasp.nv
    rows = jac.shape[0]
    sv = np.linalg.svd(jac, compute_uv=False) if rows else np.zeros(0)
    rank = int(np.sum(sv > rtol * sv[0])) if sv.size and sv[0] > 0 else 0
    smallest = float(sv[-1]) if sv.size else 0.0
    extra_modes = grasp.hand.internal_coordinates()
    params = [lab for c in grasp.contacts for lab in c.coordinate_labels()]
    return MobilityCount(
        grubler=g,
        hand_dof=hand_dof,
        object_dof=object_dof,
        contact_dof_removed=removed,
        actuators=actuators,
        coordinates=grasp.labels,
        internal_dof=extra_modes + params,
        rows=rows,
        rank=rank,
        instantaneous=n - rank,
        instantaneous_nominal=n - rank - len(extra_modes),
        overconstraint=rows - rank,
        smallest_singular_value=smallest,
        contact_residual=float(np.linalg.norm(grasp.contact_residual(state))),
        contacts_closed=contacts_closed,
        closure_dof_removed=grasp.closures.dof_removed,
        couplings=grasp.closures.describe(),
        body_contacts=[pairs.pairs[k].label for k in held] if pairs is not None else [],
        body_dof_removed=body_removed,
    )
