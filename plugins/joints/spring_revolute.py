"""A joint with a linear torsional spring: ``V = ½ k (θ − θ_rest)²``."""

from __future__ import annotations

import numpy as np

from underact.plugins.joints.base import FloatArray, JointPlugin
from underact.registry import Param


class SpringRevolute(JointPlugin):
    """Revolute (or continuous) joint with a torsional spring in parallel.

    Annotation: ``<underact:spring joint="J" stiffness="44mN*m/rad" rest="0"/>``.

    Energy ``V = ½ k (θ − θ_rest)²`` with ``k`` = ``stiffness`` [N·m/rad] and ``θ_rest`` =
    ``rest`` [rad]. On a prismatic joint the same formula holds with ``k`` in N/m; this model
    accepts revolute and continuous joints only.
    """

    name = "spring_revolute"
    batched = True
    element = "spring"
    joint_types = ("revolute", "continuous")
    params = (
        Param(
            "stiffness",
            "rotational_stiffness",
            "torsional stiffness k [N·m/rad]",
            positive=True,
            plausible_max=1000.0,
        ),
        Param("rest", "angle", "rest angle θ_rest [rad]", required=False, default=0.0),
    )

    @property
    def stiffness(self) -> float:
        """Torsional stiffness ``k`` [N·m/rad]."""
        return float(self.values["stiffness"])

    @property
    def rest(self) -> float:
        """Rest angle ``θ_rest`` [rad]."""
        return float(self.values.get("rest", 0.0))

    def energy(self, theta: FloatArray) -> float:
        return 0.5 * self.stiffness * (theta[..., 0] - self.rest) ** 2

    def energy_gradient(self, theta: FloatArray) -> FloatArray:
        return self.stiffness * (np.asarray(theta)[..., :1] - self.rest)

    def energy_hessian(self, theta: FloatArray) -> FloatArray:
        return np.array([[self.stiffness]])

    def describe(self) -> str:
        return f"spring {self.stiffness * 1e3:.4g} mN·m/rad, rest {self.rest:.4g} rad"
