"""A URDF joint as it is: one coordinate, no elasticity."""

from __future__ import annotations

from underact.plugins.joints.base import JointPlugin


class PlainJoint(JointPlugin):
    """A revolute, continuous or prismatic URDF joint with no spring (the default)."""

    name = "plain"
    batched = True  # zero energy broadcasts
