"""The tendon-route extension point.

A tendon route gives the tendon length ``a(q)`` [m] as a function of the grasp coordinates,
its gradient ``A(q) = ∂a/∂q`` (one row of the actuation Jacobian, eq. 3) and the curvature term
``μ ∇²a`` of the pseudo-stiffness (eq. 7). The actuator holds ``a(q) = α``.

Sign convention: the multiplier ``μ`` of ``a(q) − α = 0`` is the tendon **tension** [N] when
flexing shortens the tendon (``∂a/∂θ < 0``); ``μ > 0`` pulls.

A route is finished when constructed (``Route(tendon, hand)``: it looks up its frames and
coordinates then); it adds no coordinates of its own. The vocabulary it shares with the other
families is :class:`underact.plugins.base.Plugin`'s (``docs/plugins.md``).
"""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from underact.description.types import TendonAnnotation
from underact.plugins.base import Plugin
from underact.registry import Param

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

FloatArray = NDArray[np.float64]


class TendonRoute(Plugin):
    """Base class of tendon routes.

    Args:
        tendon: The tendon's annotation.
        hand: The hand model it is routed on (frames and coordinates are looked up in it).

    Class attributes:
        name: Registry name (the ``route`` attribute of ``<underact:tendon>``).
        params: Schema of extra attributes on ``<underact:tendon>`` (third-party routes).
        unit: Unit dimension of the length ``a`` (``length``; ``angle`` for a direct drive of a
            revolute joint).
        batched: Whether the methods also accept a batch :class:`KinematicState` (leading
            axis; ``mu`` then has shape ``(B,)``).
        linear: Whether ``a(q)`` is linear in ``q``, so that :meth:`curvature` is zero: the
            grasp then leaves the route out of the curvature sum (default ``False``).
    """

    name: ClassVar[str]
    params: ClassVar[tuple[Param, ...]] = ()
    batched: ClassVar[bool] = False
    linear: ClassVar[bool] = False

    def __init__(self, tendon: TendonAnnotation, hand: HandModel) -> None:
        self.tendon = tendon
        self.hand = hand

    @property
    def label(self) -> str:
        """The actuator's name."""
        return self.tendon.name

    def unit(self) -> str:
        """Unit dimension of ``α`` for this tendon (``length``, or ``angle``)."""
        return "length"

    @abstractmethod
    def length(self, state: KinematicState) -> float | FloatArray:
        """Tendon length ``a(q)`` [m]."""

    @abstractmethod
    def jacobian(self, state: KinematicState) -> FloatArray:
        """``∂a/∂q``, shape ``(nv,)``."""

    @abstractmethod
    def curvature(self, state: KinematicState, mu: float | FloatArray) -> FloatArray:
        """``μ ∇²a``, shape ``(nv, nv)``, symmetric."""

    def joints(self) -> list[str]:
        """URDF joints the tendon crosses (for ``underact info``)."""
        return [p.joint for p in self.tendon.pulleys]

    def describe(self) -> str:
        """One line for ``underact info``: by default the route's parameters."""
        return ", ".join(f"{k}={v}" for k, v in self.tendon.params.items())
