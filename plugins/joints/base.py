"""The joint extension point.

A joint plugin turns one movable URDF joint into

* ``n_coords`` hand coordinates ``θ_j`` (labels from :meth:`JointPlugin.coordinate_labels`),
* ``n_sub`` Pinocchio sub-joints whose angles are a *linear* map of them, ``φ = B θ_j``
  (:attr:`JointPlugin.coordinate_map`), placed by :meth:`JointPlugin.sub_joint_offsets`,
* an elastic energy ``V_j(θ_j)`` with gradient and Hessian.

The joint's total angle (what a pulley wraps and a direct actuator sets) is
``1ᵀ B θ_j`` (:attr:`JointPlugin.angle_row`). The vocabulary it shares with the other
families is :class:`underact.plugins.base.Plugin`'s (``docs/plugins.md``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from underact.description.types import UrdfJoint
from underact.plugins.base import Plugin
from underact.registry import Param

FloatArray = NDArray[np.float64]


class JointPlugin(Plugin):
    """Base class of joint plugins. The default is a rigid-link joint with no elasticity.

    Args:
        joint: The URDF joint it realises.
        params: Its annotation's parameters, parsed to SI by its :attr:`params` schema.

    Class attributes:
        name: Registry name.
        element: Short annotation element (``spring`` for ``<underact:spring>``), if any.
        params: Parameter schema of the annotation.
        n_coords: Hand coordinates it contributes (1; a flexure sets its number of modes).
        nominal_dof: DOF this joint counts for in the Grübler count (a flexure counts as one
            bending DOF whatever its number of modes).
        joint_types: URDF joint types the model accepts.
        batched: Whether the energy methods also accept ``θ`` of shape ``(B, n_coords)`` (a
            batch of configurations) and return ``(B,)``, ``(B, n)``, ``(B, n, n)`` (or
            arrays that broadcast to those).
    """

    name: ClassVar[str] = "plain"
    element: ClassVar[str | None] = None
    params: ClassVar[tuple[Param, ...]] = ()
    nominal_dof: ClassVar[int] = 1
    joint_types: ClassVar[tuple[str, ...]] = ("revolute", "continuous", "prismatic")
    batched: ClassVar[bool] = False
    n_coords: int = 1

    def __init__(self, joint: UrdfJoint, params: dict[str, Any] | None = None) -> None:
        self.joint = joint
        self.values: dict[str, Any] = dict(params or {})

    @classmethod
    def check(cls, joint: UrdfJoint, params: dict[str, Any]) -> list[str]:
        """Problems with using this model on ``joint`` with ``params`` (beyond the schema)."""
        if joint.type not in cls.joint_types:
            return [
                f"joint {joint.name!r} is {joint.type}; the {cls.name} model needs one of: "
                + ", ".join(cls.joint_types)
            ]
        return []

    # --- coordinates -------------------------------------------------------------------
    def coordinate_labels(self) -> list[str]:
        """Labels of the coordinates, e.g. ``["proximal"]`` or ``["distal.mode1", ...]``."""
        return [self.joint.name]

    def coordinate_units(self) -> list[str]:
        """Unit dimension of each coordinate (``angle`` or ``length``)."""
        dim = "length" if self.joint.type == "prismatic" else "angle"
        return [dim] * self.n_coords

    @property
    def coordinate_map(self) -> FloatArray:
        """``B``: sub-joint angles per coordinate, shape ``(n_sub, n_coords)``."""
        return np.eye(1)

    @property
    def angle_row(self) -> FloatArray:
        """Total joint angle per coordinate, ``1ᵀ B``, shape ``(n_coords,)``."""
        return np.asarray(self.coordinate_map.sum(axis=0), dtype=float)

    def sub_joint_offsets(self) -> tuple[list[FloatArray], FloatArray]:
        """Translations of the sub-joints and of the child link, in the URDF joint frame.

        Returns ``(offsets, child_offset)``: ``offsets[k]`` is the translation [m] from
        sub-joint ``k-1`` (the URDF joint frame for ``k = 0``) to sub-joint ``k``, along the
        rest configuration; ``child_offset`` the translation from the last sub-joint to the
        child link frame. A plain joint has one sub-joint at the joint frame and no offset.
        """
        return [np.zeros(3)], np.zeros(3)

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the coordinates (``±inf`` where none)."""
        lo = -np.inf if self.joint.lower is None else self.joint.lower
        hi = np.inf if self.joint.upper is None else self.joint.upper
        return np.full(self.n_coords, lo), np.full(self.n_coords, hi)

    # --- energy ------------------------------------------------------------------------
    def energy(self, theta: FloatArray) -> float:
        """Elastic energy [J] at coordinates ``theta``."""
        return 0.0

    def energy_gradient(self, theta: FloatArray) -> FloatArray:
        """``∂V/∂θ`` [N·m/rad or N]."""
        return np.zeros(self.n_coords)

    def energy_hessian(self, theta: FloatArray) -> FloatArray:
        """``∂²V/∂θ²``."""
        return np.zeros((self.n_coords, self.n_coords))

    def describe(self) -> str:
        """One line for ``underact info``."""
        return f"{self.joint.type} joint, no spring"
