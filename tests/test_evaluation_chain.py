"""The shortcuts of the evaluation chain give exactly what the general code gives.

Each is a faster way to the same floating-point numbers (the maps are compared node for node
against the code without them: ``benchmarks/level_iterations.py --compare``); these tests keep
the shortcuts equal, bit for bit, to the methods they stand for.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import planar_grasp, spatial_grasp
from plugin_cases import tendon_grasp

from underact import registry
from underact.kinematics import matvec


@pytest.mark.parametrize("pad_shape", ["flat", "cylinder"])
@pytest.mark.parametrize("batched", [False, True])
def test_pad_curve_vectors_are_its_methods(pad_shape: str, batched: bool) -> None:
    """``PadCurve.vectors`` is ``point, normal, dpoint, dnormal, ddpoint, ddnormal``, and for one
    configuration each is a copy the caller may write into."""
    for c in planar_grasp("rolling", pad_shape=pad_shape).contacts:
        curve = c.curve
        s = np.array([0.0, 0.3, 0.9]) * curve.length if batched else 0.4 * curve.length
        want = (
            curve.point(s),
            curve.normal(s),
            curve.dpoint(s),
            curve.dnormal(s),
            curve.ddpoint(s),
            curve.ddnormal(s),
        )
        got = curve.vectors(s)
        assert len(got) == len(want)
        for a, b in zip(got, want, strict=True):
            assert np.shape(a) == np.shape(b)
            assert np.array_equal(a, b)
        if not batched:
            n0, x0 = curve.n0.copy(), curve.x0.copy()
            for v in got:
                v += 1.0
            assert np.array_equal(curve.n0, n0)
            assert np.array_equal(curve.x0, x0)


@pytest.mark.parametrize("batched", [False, True])
def test_weighted_second_derivative_world_is_the_local_one(
    batched: bool, rng: np.random.Generator
) -> None:
    """Terms given in world axes (``r = R·local``) give the same numbers as in the frame."""
    g = spatial_grasp("point")
    q = g.assemble().q
    qs = g.integrate(np.repeat(q[None], 3, axis=0), 1e-3 * rng.standard_normal((3, g.nv)))
    state = g.state(qs if batched else qs[0])
    lead = (3,) if batched else ()
    local = np.array([0.003, -0.01, 0.002])
    axis = np.array([0.0, 0.6, 0.8])
    w, w2 = rng.standard_normal((*lead, 3)), rng.standard_normal((*lead, 3))
    for frame in g.frames:
        rot = state.rotation(frame)
        terms = [(None, w2, True), (local, w, True), (axis, w2, False)]
        world = [(None, w2, True), (matvec(rot, local), w, True), (matvec(rot, axis), w2, False)]
        want = state.weighted_second_derivative(frame, terms)
        got = state.weighted_second_derivative_world(frame, world)
        assert np.array_equal(got, want)


@pytest.mark.parametrize("route", registry.tendons.names())
def test_a_linear_route_has_zero_curvature(route: str, rng: np.random.Generator) -> None:
    """A route that says it is ``linear`` has zero curvature (the grasp leaves it out of
    ``tendon_curvature``, whose sum is then the same as over every route)."""
    g = tendon_grasp(route)
    q = g.close_contacts().q
    state = g.state(q)
    mu = rng.standard_normal(len(g.tendons))
    total = np.zeros((g.nv, g.nv))
    for t, m in zip(g.tendons, mu, strict=True):
        curvature = t.curvature(state, float(m))
        if t.linear:
            assert not np.any(curvature)
        total += curvature
    assert np.array_equal(g.tendon_curvature(state, mu), total)


def test_planar_difference_and_integrate_are_plain_arithmetic(rng: np.random.Generator) -> None:
    """On a planar grasp ``q`` and ``δq`` have the same coordinates: ``⊖`` and ``⊕`` are a
    subtraction and an addition, for one configuration and for a batch."""
    g = planar_grasp("rolling")
    q0 = g.assemble().q
    qs = q0 + 1e-3 * rng.standard_normal((4, g.nq))
    dq = 1e-3 * rng.standard_normal((4, g.nv))
    assert np.array_equal(g.difference(q0, qs), qs - q0)
    assert np.array_equal(g.difference(qs[0], qs[1]), qs[1] - qs[0])
    assert np.array_equal(g.integrate(qs, dq), qs + dq)
    assert np.array_equal(g.integrate(q0, dq[0]), q0 + dq[0])
    assert g.difference(q0, qs).dtype == np.float64


def test_a_kept_frame_list_is_still_checked_for_what_it_holds() -> None:
    """The grasp keeps the frame lists it checked: one equal to a kept list but not of plain
    ``int`` ids (``5.0`` hashes as ``5``) is checked again, and refused."""
    from underact.errors import InvalidArgumentError

    g = planar_grasp("rolling")
    q = g.initial_guess()
    frame = g.frames[0]
    first = g.state(q, frames=[frame])
    again = g.state(q, frames=[frame])
    assert first.frames == again.frames
    assert np.array_equal(first.jacobian(frame), again.jacobian(frame))
    with pytest.raises(InvalidArgumentError, match="not a Pinocchio frame id"):
        g.state(q, frames=[float(frame)])
    with pytest.raises(InvalidArgumentError, match="not a Pinocchio frame id"):
        g.state(q, frames=[g.hand.pin_model.nframes])
