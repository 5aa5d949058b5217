"""Central differences of a body-contact gap function (``underact.bodies.gap_function``), shared
by the tests of its point, line and plane cases and of its rim cases."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from underact.bodies import GapModel, gap_function


def gap_central_differences(
    model: GapModel, x: Sequence[np.ndarray], h: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """``∂φ/∂x`` (flat, ``3k``) from central differences of ``φ``, and ``∂²φ/∂x∂x``
    (``3k × 3k``) from central differences of the gradient, at the world items ``x``."""
    flat = np.concatenate(x)

    def at(v: np.ndarray) -> tuple[float, np.ndarray]:
        val, g, _ = gap_function(model, list(v.reshape(-1, 3)))
        return val, g.reshape(-1)

    num_grad = np.zeros(flat.size)
    num_hess = np.zeros((flat.size, flat.size))
    for i in range(flat.size):
        e = np.zeros(flat.size)
        e[i] = h
        (vp, gp), (vm, gm) = at(flat + e), at(flat - e)
        num_grad[i] = (vp - vm) / (2 * h)
        num_hess[i] = (gp - gm) / (2 * h)
    return num_grad, num_hess


def pair_row_central_differences(
    grasp: Any, k: int, q: np.ndarray, h: float = 1e-7
) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobian ``(nv,)`` of body pair ``k``'s gap row from central differences of the gap
    in the grasp's tangent coordinates at ``q``, and its curvature ``(nv, nv)`` from central
    differences of that row's Jacobian (``BodyContacts.pair_rows``)."""
    bodies = grasp.bodies
    num_j, num_h = np.zeros(grasp.nv), np.zeros((grasp.nv, grasp.nv))
    for i in range(grasp.nv):
        e = np.zeros(grasp.nv)
        e[i] = h
        qp, qm = grasp.integrate(q, e), grasp.integrate(q, -e)
        gp, jp, _ = bodies.pair_rows(qp, grasp.to_pinocchio(qp), [k], 1)
        gm, jm, _ = bodies.pair_rows(qm, grasp.to_pinocchio(qm), [k], 1)
        num_j[i] = (gp[0] - gm[0]) / (2 * h)
        num_h[i] = (jp[0] - jm[0]) / (2 * h)
    return num_j, num_h
