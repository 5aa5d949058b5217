r"""Planar rolling (no slip) of a round object on a pad, with the contact parameter ``s``.

Rows (3): the two position rows of :mod:`~underact.plugins.contacts.planar`, and equal rolled
arc lengths on both surfaces,

.. math::  ω_{roll} = (s - s_{ref}) - σ R\,\big[(γ - γ_{ref}) - (ψ - ψ_{ref})\big] = 0,

with ``σ = sign((t × n)·z)``. Check by hand: a disc rolling up a fixed wall on its left
(``n = +x``, ``t = +y``, ``σ = −1``) turns counter-clockwise and its centre rises by ``R δψ``.
The contact adds ``s`` to ``q`` and removes 2 DOF once ``s`` is eliminated.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from underact.plugins.contacts.base import FloatArray
from underact.plugins.contacts.planar import PlanarDiscContact

if TYPE_CHECKING:
    from underact.kinematics import KinematicState


class PlanarRolling(PlanarDiscContact):
    """Rolling without slip of a disc on a flat or round planar pad."""

    name = "rolling"
    rows = 3
    dof_removed = 2
    n_coords = 1
    row_labels = ("x", "y", "roll")
    pad_shapes = ("flat", "cylinder", "sphere")

    def _third_row(
        self, state: KinematicState, second: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        s = self.contact_parameter(state)
        angle, jac_a, hess_a = self._angle_row(state, second)
        k = self.sigma * self.obj.radius
        value = (s - self.s_ref) - k * angle
        jac = -k * jac_a
        jac[..., self.coords.start] += 1.0
        hess = None if hess_a is None else -k * hess_a
        return value, jac, hess

    def residual(self, state: KinematicState) -> FloatArray:
        return self._rows(state)[0]

    def jacobian(self, state: KinematicState) -> FloatArray:
        return self._rows(state)[1]

    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        return self._curvature3(state, lam, -self.sigma * self.obj.radius)
