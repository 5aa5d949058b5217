r"""Via-point route: the tendon is a polyline through points fixed on links.

.. math::  a(q) = \sum_k \lVert x_{k+1}(q) - x_k(q) \rVert,

configuration dependent, as the paper's §3.3 computes the free tendon length over the
flexure and the proximal guide. With ``d = x_{k+1} − x_k``, ``ℓ = |d|``, ``u = d/ℓ`` and
``D = ∂d/∂q``:

.. math::  ∇ℓ = Dᵀ u, \qquad ∇²ℓ = \frac{Dᵀ (I - u uᵀ) D}{ℓ} + \sum_i u_i ∇² d_i .
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import TendonAnnotation
from underact.errors import ModelError
from underact.plugins.tendons.base import FloatArray, TendonRoute

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel


class ViaPointRoute(TendonRoute):
    """Tendon through via points on links (configuration-dependent length)."""

    name = "via_point"
    batched = True

    def __init__(self, tendon: TendonAnnotation, hand: HandModel) -> None:
        super().__init__(tendon, hand)
        if len(tendon.via_points) < 2:
            raise ModelError(f"tendon {tendon.name!r}: a via-point route needs ≥ 2 points")
        self._points = [
            (hand.link_frame(v.link), np.asarray(v.xyz, dtype=float)) for v in tendon.via_points
        ]

    def describe(self) -> str:
        points = self.tendon.via_points
        return f"{len(points)} via points: " + " → ".join(v.link for v in points)

    def joints(self) -> list[str]:
        return []

    def frames(self) -> list[int]:
        return [f for f, _ in self._points]

    def _segments(self, state: KinematicState) -> list[tuple[FloatArray, FloatArray]]:
        xs = [state.point(f, r) for f, r in self._points]
        js = [state.point_jacobian(f, r) for f, r in self._points]
        return [(xs[k + 1] - xs[k], js[k + 1] - js[k]) for k in range(len(xs) - 1)]

    def length(self, state: KinematicState) -> FloatArray:
        xs = [state.point(f, r) for f, r in self._points]
        return np.asarray(
            sum(np.linalg.norm(xs[k + 1] - xs[k], axis=-1) for k in range(len(xs) - 1))
        )

    def jacobian(self, state: KinematicState) -> FloatArray:
        grad = np.zeros((*state.shape, state.nv))
        for d, jd in self._segments(state):
            u = d / np.linalg.norm(d, axis=-1, keepdims=True)
            grad += np.einsum("...ka,...k->...a", jd, u)
        return grad

    def curvature(self, state: KinematicState, mu: float | FloatArray) -> FloatArray:
        out = np.zeros((*state.shape, state.nv, state.nv))
        hs = [state.point_hessian(f, r) for f, r in self._points]
        for k, (d, jd) in enumerate(self._segments(state)):
            ell = np.linalg.norm(d, axis=-1)
            u = d / ell[..., None]
            proj = np.eye(3) - u[..., :, None] * u[..., None, :]
            out += np.swapaxes(jd, -1, -2) @ proj @ jd / ell[..., None, None]
            out += np.einsum("...k,...kab->...ab", u, hs[k + 1] - hs[k])
        return np.asarray(mu)[..., None, None] * 0.5 * (out + np.swapaxes(out, -1, -2))
