r"""A flexure joint by the Smooth Curvature Model (Odhner & Dollar 2011).

The flexure is a beam of length ``L`` bending about the URDF joint axis. Its curvature is a
sum of ``m`` modes,

.. math::  \kappa(s) = \sum_{j=1}^{m} \theta_j\, p_j(s), \qquad
           p_j(s) = \frac{1}{L} P_{j-1}\!\left(\frac{2s}{L} - 1\right),

with ``P_k`` the Legendre polynomials, so ``θ_1`` is the flexure's total bending angle
(``∫ p_1 = 1``, ``∫ p_j = 0`` for ``j > 1``). The elastic energy is

.. math::  V = \tfrac12 \theta^\top K \theta, \qquad K = EI \int_0^L p\,p^\top ds
           = \frac{EI}{L}\,\mathrm{diag}\!\left(1, \tfrac13, \tfrac15, \dots\right),

so the rotational stiffness of the constant-curvature mode is ``EI / L``.

In Pinocchio the flexure is ``N`` revolute sub-joints at the midpoints of ``N`` equal
segments, the angle of sub-joint ``k`` being the curvature integrated over its segment,
``φ_k = Σ_j B[k, j] θ_j`` with ``B[k, j] = ∫_{segment k} p_j ds``. The tip pose converges to
the continuous beam's as ``N`` grows (second order, the midpoint rule).

Convention: the URDF joint frame is the flexure's base and the child link frame coincides
with it at rest; the flexure occupies the first ``L`` of the child link along ``direction``
(a unit vector in the joint frame, orthogonal to the axis).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre

from underact.description.types import UrdfJoint
from underact.plugins.joints.base import FloatArray, JointPlugin
from underact.registry import Param


def scm_coordinate_map(n_modes: int, n_segments: int) -> FloatArray:
    """``B[k, j] = ∫ over segment k of p_j(s) ds`` (dimensionless), shape ``(N, m)``."""
    edges = np.linspace(-1.0, 1.0, n_segments + 1)
    B = np.empty((n_segments, n_modes))
    for j in range(n_modes):
        coeffs = np.zeros(j + 1)
        coeffs[j] = 1.0
        antiderivative = legendre.legint(coeffs)
        values = legendre.legval(edges, antiderivative)
        B[:, j] = 0.5 * np.diff(values)  # ds = L/2 dx and p_j carries 1/L
    return B


def scm_stiffness(n_modes: int, bending_stiffness: float, length: float) -> FloatArray:
    """``K = EI ∫ p pᵀ ds = (EI/L) diag(1/(2j−1))`` [N·m/rad]."""
    return (bending_stiffness / length) * np.diag(1.0 / (2.0 * np.arange(n_modes) + 1.0))


class SCMFlexure(JointPlugin):
    """Flexure by the Smooth Curvature Model; counts as one nominal bending DOF.

    Annotation::

        <underact:flexure joint="distal" length="12mm" modes="3" stiffness="195mN*m/rad"
                          segments="8" direction="1 0 0"/>

    ``stiffness`` is the rotational stiffness ``EI / L`` of the constant-curvature mode;
    give ``EI`` [N·m²] instead if known (one of the two).
    """

    name = "scm_flexure"
    batched = True
    element = "flexure"
    joint_types = ("revolute", "continuous")
    params = (
        Param("length", "length", "flexure length L [m]", positive=True, plausible_max=0.3),
        Param(
            "modes",
            "count",
            "number of curvature modes m",
            required=False,
            default=3,
            kind="integer",
            minimum=1,
            plausible_max=10,
        ),
        Param(
            "stiffness",
            "rotational_stiffness",
            "rotational stiffness EI/L [N·m/rad]",
            required=False,
            positive=True,
            plausible_max=1000.0,
        ),
        Param(
            "EI",
            "bending_stiffness",
            "bending stiffness EI [N·m²]",
            required=False,
            positive=True,
            plausible_max=100.0,
        ),
        Param(
            "segments",
            "count",
            "number N of Pinocchio sub-joints",
            required=False,
            default=8,
            kind="integer",
            minimum=1,
            plausible_max=200,
        ),
        Param(
            "direction",
            "dimensionless",
            "neutral-axis direction at rest, joint frame",
            required=False,
            default=(1.0, 0.0, 0.0),
            kind="vector3",
            positive=True,
        ),
    )

    @classmethod
    def check(cls, joint: UrdfJoint, params: dict[str, object]) -> list[str]:
        problems = super().check(joint, params)
        has_k, has_ei = "stiffness" in params, "EI" in params
        if has_k == has_ei:
            problems.append(
                "give exactly one of 'stiffness' (EI/L, N·m/rad) and 'EI' (N·m²)"
                + (" — both were given" if has_k else " — neither was given")
            )
        modes = params.get("modes", 3)
        segments = params.get("segments", 8)
        if isinstance(modes, int) and isinstance(segments, int) and segments < modes:
            problems.append(
                f"segments={segments} is fewer than modes={modes}: the modes would not be "
                "independent; use segments ≥ modes (8 or more is typical)"
            )
        direction = params.get("direction", (1.0, 0.0, 0.0))
        if isinstance(direction, tuple):
            d = np.asarray(direction, dtype=float)
            a = np.asarray(joint.axis, dtype=float)
            if np.linalg.norm(d) > 0 and abs(d @ a) > 1e-6 * np.linalg.norm(d) * np.linalg.norm(a):
                problems.append(
                    f"direction {tuple(direction)} is not orthogonal to the joint axis "
                    f"{tuple(joint.axis)}; the neutral axis must be perpendicular to the "
                    "bending axis"
                )
        return problems

    def __init__(self, joint: UrdfJoint, params: dict[str, object] | None = None) -> None:
        super().__init__(joint, params)
        self.length = float(self.values["length"])
        self.n_modes = int(self.values.get("modes", 3))
        self.n_coords = self.n_modes
        self.n_segments = int(self.values.get("segments", 8))
        if "EI" in self.values:
            self.bending_stiffness = float(self.values["EI"])
        else:
            self.bending_stiffness = float(self.values["stiffness"]) * self.length
        direction = np.asarray(self.values.get("direction", (1.0, 0.0, 0.0)), dtype=float)
        self.direction = direction / np.linalg.norm(direction)
        self._B = scm_coordinate_map(self.n_modes, self.n_segments)
        self._K = scm_stiffness(self.n_modes, self.bending_stiffness, self.length)

    def coordinate_labels(self) -> list[str]:
        return [f"{self.joint.name}.mode{j + 1}" for j in range(self.n_modes)]

    def coordinate_units(self) -> list[str]:
        return ["angle"] * self.n_modes

    @property
    def coordinate_map(self) -> FloatArray:
        return self._B

    def sub_joint_offsets(self) -> tuple[list[FloatArray], FloatArray]:
        h = self.length / self.n_segments
        offsets = [0.5 * h * self.direction] + [h * self.direction] * (self.n_segments - 1)
        child = -(self.length - 0.5 * h) * self.direction
        return offsets, child

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """The URDF limits bound the total bending angle ``θ_1``; other modes are free."""
        lo = np.full(self.n_modes, -np.inf)
        hi = np.full(self.n_modes, np.inf)
        if self.joint.lower is not None:
            lo[0] = self.joint.lower
        if self.joint.upper is not None:
            hi[0] = self.joint.upper
        return lo, hi

    @property
    def stiffness_matrix(self) -> FloatArray:
        """``K`` [N·m/rad], shape ``(m, m)``."""
        return self._K

    def energy(self, theta: FloatArray) -> float:
        return 0.5 * np.einsum("...i,ij,...j->...", theta, self._K, theta)

    def energy_gradient(self, theta: FloatArray) -> FloatArray:
        return np.asarray(np.asarray(theta) @ self._K, dtype=float)  # K is symmetric

    def energy_hessian(self, theta: FloatArray) -> FloatArray:
        return self._K.copy()

    def describe(self) -> str:
        return (
            f"SCM flexure L {self.length * 1e3:.4g} mm, {self.n_modes} modes, "
            f"EI/L {self.bending_stiffness / self.length * 1e3:.4g} mN·m/rad, "
            f"{self.n_segments} sub-joints"
        )
