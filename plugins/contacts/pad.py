r"""The surface of a fingertip pad as a curve in the link frame.

The pad's contact parameter ``s`` is arc length from the pad's reference point ``x0`` along
``t0`` in the plane spanned by the outward normal ``n0`` and the tangent ``t0``:

* ``flat``: :math:`r(s) = x_0 + s\,t_0`, :math:`n(s) = n_0`;
* ``cylinder`` / ``sphere`` of radius ``ρ > 0`` about :math:`c = x_0 - ρ n_0`:
  :math:`n(s) = \cos(s/ρ)\,n_0 + \sin(s/ρ)\,t_0`, :math:`r(s) = c + ρ\,n(s)`;
* a ``sphere`` of radius 0 is a point: :math:`r(s) = x_0`.

Every method takes ``s`` as a number or as an array of shape ``(B,)`` (a batch of
configurations) and returns ``(3,)`` or ``(B, 3)`` — or ``(3,)`` for a batch where the value
does not depend on ``s`` (it broadcasts; callers must not write into it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from underact.description.types import PadAnnotation

FloatArray = NDArray[np.float64]


class PadCurve:
    """Position, normal and tangent of a pad surface and their ``s``-derivatives (link frame)."""

    def __init__(self, pad: PadAnnotation) -> None:
        self.pad = pad
        self.x0 = np.asarray(pad.xyz, dtype=float)
        self.n0 = np.asarray(pad.normal, dtype=float)
        self.t0 = np.asarray(pad.tangent, dtype=float)
        self.rho = 0.0 if pad.shape == "flat" else float(pad.radius)
        self.centre = self.x0 - self.rho * self.n0
        self.length = float(pad.length)

    def _angle(self, s: float | FloatArray) -> tuple[FloatArray, FloatArray]:
        a = np.asarray(s, dtype=float)[..., None] / self.rho
        return np.cos(a), np.sin(a)

    @staticmethod
    def _constant(v: FloatArray, s: float | FloatArray) -> FloatArray:
        if isinstance(s, float) or np.ndim(s) == 0:  # (a float first: np.ndim is slow)
            return v.copy()
        return v  # the same for every configuration of a batch: (3,) broadcasts

    def normal(self, s: float | FloatArray) -> FloatArray:
        """Outward unit normal ``n(s)``."""
        if self.rho == 0.0:
            return self._constant(self.n0, s)
        c, si = self._angle(s)
        return c * self.n0 + si * self.t0

    def tangent(self, s: float | FloatArray) -> FloatArray:
        """Unit tangent ``t(s) = r'(s)`` (for a point pad, ``t0``)."""
        if self.rho == 0.0:
            return self._constant(self.t0, s)
        c, si = self._angle(s)
        return c * self.t0 - si * self.n0

    def dtangent(self, s: float | FloatArray) -> FloatArray:
        """``t'(s)``."""
        if self.rho == 0.0:
            return self._constant(np.zeros(3), s)
        return -self.normal(s) / self.rho

    def point(self, s: float | FloatArray) -> FloatArray:
        """``r(s)`` [m]."""
        if self.rho == 0.0:
            if self.pad.shape == "flat":
                return self.x0 + np.asarray(s, dtype=float)[..., None] * self.t0
            return self._constant(self.x0, s)
        return self.centre + self.rho * self.normal(s)

    def dpoint(self, s: float | FloatArray) -> FloatArray:
        """``r'(s)``."""
        if self.pad.shape == "sphere" and self.rho == 0.0:
            return self._constant(np.zeros(3), s)
        return self.tangent(s)

    def ddpoint(self, s: float | FloatArray) -> FloatArray:
        """``r''(s)``."""
        if self.rho == 0.0:
            return self._constant(np.zeros(3), s)
        return -self.normal(s) / self.rho

    def dnormal(self, s: float | FloatArray) -> FloatArray:
        """``n'(s)``."""
        if self.rho == 0.0:
            return self._constant(np.zeros(3), s)
        return self.tangent(s) / self.rho

    def ddnormal(self, s: float | FloatArray) -> FloatArray:
        """``n''(s)``."""
        if self.rho == 0.0:
            return self._constant(np.zeros(3), s)
        return -self.normal(s) / self.rho**2

    def vectors(self, s: float | FloatArray) -> tuple[FloatArray, ...]:
        """``r, n, r', n', r'', n''`` at ``s`` at once (each as its own method gives it), for
        one ``cos``/``sin`` of ``s/ρ`` instead of one per vector."""
        if self.rho == 0.0:  # n' = r'' = n'' = 0; r' = t0 on a flat pad, 0 on a point
            if isinstance(s, float) or np.ndim(s) == 0:  # one configuration: copies
                x0, n0, t0 = self.x0.copy(), self.n0.copy(), self.t0.copy()
            else:  # a batch: the constants broadcast (as _constant gives them)
                x0, n0, t0 = self.x0, self.n0, self.t0
            if self.pad.shape == "flat":
                point, dpoint = self.x0 + np.asarray(s, dtype=float)[..., None] * self.t0, t0
            else:
                point, dpoint = x0, np.zeros(3)
            return point, n0, dpoint, np.zeros(3), np.zeros(3), np.zeros(3)
        c, si = self._angle(s)
        normal = c * self.n0 + si * self.t0
        tangent = c * self.t0 - si * self.n0
        return (
            self.centre + self.rho * normal,
            normal,
            tangent,
            tangent / self.rho,
            -normal / self.rho,
            -normal / self.rho**2,
        )

    def closest_parameter(self, local_point: FloatArray) -> float:
        """The ``s ∈ [0, length]`` whose surface point is nearest ``local_point``."""
        d = np.asarray(local_point, dtype=float) - (self.x0 if self.rho == 0 else self.centre)
        if self.rho == 0.0:
            s = float(d @ self.t0) if self.pad.shape == "flat" else 0.0
        else:
            s = self.rho * float(np.arctan2(d @ self.t0, d @ self.n0))
        return float(np.clip(s, 0.0, self.length))
