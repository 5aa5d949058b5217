"""The SQP equilibrium solver and the initial grasp."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import planar_grasp, spatial_grasp
from factories import SRC, description, joint

from underact.description.types import (
    JointAnnotation,
    PadAnnotation,
    Pulley,
    TendonAnnotation,
)
from underact.equilibrium import (
    EquilibriumNotFound,
    SolverSettings,
    Status,
    build_equilibrium,
    require_converged,
    solve_equilibrium,
)
from underact.errors import InvalidArgumentError
from underact.grasp import Grasp
from underact.grasping import initial_grasp
from underact.model import HandModel
from underact.objects import ObjectShape

K, R = 0.044, 0.009  # spring [N·m/rad], pulley radius [m]


def one_finger(lower: float = -2.0, upper: float = 2.0) -> Grasp:
    links = ["palm", "link"]
    joints = [joint("j", "palm", "link", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), lower, upper)]
    desc = description(
        "one",
        links,
        joints,
        models=(JointAnnotation("j", "spring_revolute", {"stiffness": K, "rest": 0.0}, SRC),),
        tendons=(TendonAnnotation("t", "pulley", pulleys=(Pulley("j", R, SRC),), source=SRC),),
        pads=(
            PadAnnotation(
                "p",
                "link",
                "flat",
                (0.05, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                (1.0, 0.0, 0.0),
                0.02,
                0.0,
                0.0,
                SRC,
            ),
        ),
        object_xyz=(0.06, 0.1, 0.0),
    )
    return Grasp(HandModel(desc), ObjectShape("cylinder", 0.01, 0.01), "rolling")


def solve_free(grasp: Grasp, alpha: float):  # type: ignore[no-untyped-def]
    q = grasp.initial_guess()
    fixed = tuple(range(grasp.n_theta, grasp.nv))
    return solve_equilibrium(
        build_equilibrium(grasp, [alpha], guess=q, fixed=fixed, use_contacts=False)
    )


def test_single_spring_finger_matches_closed_form() -> None:
    """``a = −rθ = α`` and ``kθ − rμ = 0``: ``θ = −α/r``, ``μ = kθ/r``."""
    grasp = one_finger()
    alpha = -0.004  # tendon 4 mm shorter
    eq = solve_free(grasp, alpha)
    assert eq.converged, eq.reason
    theta = -alpha / R
    assert eq.q[0] == pytest.approx(theta, abs=1e-12)
    assert eq.mu[0] == pytest.approx(K * theta / R, rel=1e-10)  # tension [N], pulls
    assert eq.stationarity < 1e-10 and eq.constraint_violation < 1e-12


def two_joint_finger(upper2: float) -> Grasp:
    links = ["palm", "l1", "l2"]
    joints = [
        joint("j1", "palm", "l1", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -2.0, 2.0),
        joint("j2", "l1", "l2", (0.05, 0.0, 0.0), (0.0, 0.0, 1.0), -2.0, upper2),
    ]
    desc = description(
        "two",
        links,
        joints,
        models=(
            JointAnnotation("j1", "spring_revolute", {"stiffness": K, "rest": 0.0}, SRC),
            JointAnnotation("j2", "spring_revolute", {"stiffness": 4 * K, "rest": 0.0}, SRC),
        ),
        tendons=(
            TendonAnnotation(
                "t", "pulley", pulleys=(Pulley("j1", R, SRC), Pulley("j2", R / 2, SRC)), source=SRC
            ),
        ),
        pads=(
            PadAnnotation(
                "p",
                "l2",
                "flat",
                (0.03, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                (1.0, 0.0, 0.0),
                0.02,
                0.0,
                0.0,
                SRC,
            ),
        ),
        object_xyz=(0.06, 0.1, 0.0),
    )
    return Grasp(HandModel(desc), ObjectShape("cylinder", 0.01, 0.01), "rolling")


def test_joint_limit_becomes_active_with_its_reaction() -> None:
    """Distal joint stopped at its limit u: θ1 = (−α − r2 u)/r1, μ = k1 θ1 / r1, and the limit
    carries the rest: k2 u − r2 μ + z = 0."""
    u, alpha = 0.05, -0.004
    grasp = two_joint_finger(u)
    eq = solve_free(grasp, alpha)
    assert eq.converged, eq.reason
    theta1 = (-alpha - R / 2 * u) / R
    assert eq.q[1] == pytest.approx(u, abs=1e-12)
    assert eq.q[0] == pytest.approx(theta1, abs=1e-10)
    assert eq.mu[0] == pytest.approx(K * theta1 / R, rel=1e-9)
    assert eq.active_limits.labels == ("j2 upper",)
    assert 4 * K * u - R / 2 * eq.mu[0] + eq.limit_forces[1] == pytest.approx(0.0, abs=1e-10)
    assert eq.limit_forces[1] > 0  # z > 0 at an upper limit: its reaction −z opposes flexion


def test_infeasible_step_is_reported_with_residuals() -> None:
    """A tendon pulled further than the joint limit allows: the QP is infeasible."""
    grasp = one_finger(upper=0.3)
    eq = solve_free(grasp, -0.004)  # needs 0.444 rad
    assert not eq.converged
    assert eq.status is Status.QP_FAILED and eq.infeasible
    assert "infeasible" in eq.reason and "least violation" in eq.reason
    assert "primal residual" in eq.reason


def test_non_convergence_is_a_result_with_a_reason() -> None:
    grasp = one_finger()
    q = grasp.initial_guess()
    fixed = tuple(range(grasp.n_theta, grasp.nv))
    problem = build_equilibrium(
        grasp,
        [-0.004],
        guess=q,
        fixed=fixed,
        use_contacts=False,
        settings=SolverSettings(max_iterations=0),
    )
    eq = solve_equilibrium(problem)
    assert not eq.converged and eq.status == "max_iterations"
    with pytest.raises(EquilibriumNotFound, match=r"max_iterations.*stationarity"):
        require_converged(eq)


def test_bad_arguments_are_named() -> None:
    grasp = planar_grasp()
    with pytest.raises(InvalidArgumentError, match="alpha: 1 values for 2 tendons"):
        build_equilibrium(grasp, [0.0], guess=grasp.initial_guess())
    with pytest.raises(InvalidArgumentError, match=r"wrench: 2 values.*\(f_x, f_y, τ_ψ\)"):
        build_equilibrium(grasp, [0.0, 0.0], guess=grasp.initial_guess(), wrench=[1.0, 2.0])


def test_initial_grasp_of_symmetric_pinch_is_mirror_symmetric() -> None:
    grasp = planar_grasp("rolling", flexure=True)
    ig = initial_grasp(grasp)
    eq = ig.equilibrium
    assert eq.converged
    labels = grasp.labels
    q = dict(zip(labels, eq.q, strict=True))
    for name in ("prox", "dist.mode1", "dist.mode2", "dist.mode3", "pad.s"):
        assert q[f"l_{name}"] == pytest.approx(q[f"r_{name}"], abs=1e-12)
    assert q["object.x"] == pytest.approx(0.0, abs=1e-12)
    assert q["object.psi"] == pytest.approx(0.0, abs=1e-12)
    assert eq.mu[0] == pytest.approx(eq.mu[1], rel=1e-12)
    np.testing.assert_allclose(ig.alpha, ig.alpha_touch - 0.002)


def test_tripod_initial_grasp_converges() -> None:
    grasp = spatial_grasp("point")
    eq = initial_grasp(grasp).equilibrium
    assert eq.converged, eq.reason
    assert np.all(eq.mu > 0)


@pytest.mark.parametrize("make", [planar_grasp, spatial_grasp])
def test_limit_offsets_are_the_difference_where_there_are_limits(make) -> None:  # type: ignore[no-untyped-def]
    """``limit_offsets`` is ``q ⊖ q₀`` bit for bit on every coordinate with a limit (joints,
    pads), and 0 on the free object's (a spatial object's pose moved and turned too)."""
    from underact.equilibrium.problem import limit_offsets

    grasp = make()
    rng = np.random.default_rng(3)
    q = np.array([grasp.initial_guess_zero()] * 4)
    q = grasp.integrate(q, rng.uniform(-0.3, 0.3, size=(4, grasp.nv)))
    lo, hi = grasp.limits()
    limited = np.isfinite(lo) | np.isfinite(hi)
    assert limited.any() and not limited[grasp.object_v].any()
    exact = grasp.difference(grasp.initial_guess_zero(), q)
    offsets = limit_offsets(grasp, q)
    assert offsets.shape == exact.shape
    np.testing.assert_array_equal(offsets[:, limited], exact[:, limited])
    np.testing.assert_array_equal(offsets[:, grasp.object_v], 0.0)
    assert np.abs(exact[:, grasp.object_v]).min() > 0.0  # (the object did move)
    np.testing.assert_array_equal(limit_offsets(grasp, q[0]), offsets[0])
