"""The tendon-route extension point.

A tendon route gives the tendon length ``a(q)`` [m] as a function of the grasp coordinates,
its gradient ``A(q) = ∂a/∂q`` (one row of the actuation Jacobian, eq. 3) and the curvature term
``μ ∇²a`` of the pseudo-stiffness (eq. 7). The actuator holds ``a(q) = α``.

Sign convention: the multiplier ``μ`` of ``a(q) − α = 0`` is the tendon **tension** [N] when
flexing shortens the tendon (``∂a/∂θ < 0``); ``μ > 0`` pulls.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from underact.description.types import TendonAnnotation
from underact.registry import Param

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

FloatArray = NDArray[np.float64]


class TendonRoute(ABC):
    """Base class of tendon routes.

    Class attributes:
        name: Registry name (the ``route`` attribute of ``<underact:tendon>``).
        params: Schema of extra attributes on ``<underact:tendon>`` (third-party routes).
        unit: Unit dimension of the length ``a`` (``length``; ``angle`` for a direct drive of a
            revolute joint).
        batched: Whether the methods also accept a batch :class:`KinematicState` (leading
            axis; ``mu`` then has shape ``(B,)``).
    """

    name: ClassVar[str]
    params: ClassVar[tuple[Param, ...]] = ()
    batched: ClassVar[bool] = False

    def __init__(self, tendon: TendonAnnotation) -> None:
        self.tendon = tendon

    @property
    def label(self) -> str:
        """The actuator's name."""
        return self.tendon.name

    def unit(self, model: HandModel) -> str:
        """Unit dimension of ``α`` for this tendon."""
        return "length"

    @abstractmethod
    def bind(self, model: HandModel) -> None:
        """Look up frames and coordinate indices in ``model`` (called once)."""

    def frames(self) -> list[int]:
        """Pinocchio frames the route reads (a batch state evaluates only these)."""
        return []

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
