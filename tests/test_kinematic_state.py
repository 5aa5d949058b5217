"""A kinematic state keeps describing the configuration it was built at.

Every state of a grasp is built with the grasp's one Pinocchio data; a state must nevertheless
give its own configuration's frames — positions, rotations, Jacobians and Hessians — whatever
states are built and evaluated after it. The reference values come from a Pinocchio data of
their own.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import planar_grasp, spatial_grasp

from underact.grasp import Grasp
from underact.kinematics import KinematicState, kinematic_hessian


def _reference(g: Grasp, q: np.ndarray, frame: int) -> tuple[np.ndarray, ...]:
    """Position, rotation, grasp Jacobian and grasp Hessian of ``frame`` at ``q``, from a
    Pinocchio data no state ever sees."""
    model = g.hand.pin_model
    data = model.createData()
    pin.computeJointJacobians(model, data, g.to_pinocchio(q))
    pin.updateFramePlacements(model, data)
    pin.computeJointKinematicHessians(model, data)
    jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED) @ g.G
    hess = np.einsum("pa,kpr,rb->kab", g.G, kinematic_hessian(model, data, frame), g.G)
    return (
        np.array(data.oMf[frame].translation),
        np.array(data.oMf[frame].rotation),
        jac,
        hess,
    )


def _configurations(g: Grasp, rng: np.random.Generator, n: int) -> np.ndarray:
    q0 = g.assemble().q
    return np.array([g.integrate(q0, 0.2 * rng.standard_normal(g.nv)) for _ in range(n)])


def _read(state: KinematicState, frame: int) -> tuple[np.ndarray, ...]:
    return (
        state.position(frame),
        state.rotation(frame),
        state.jacobian(frame),
        state.hessian(frame),
    )


@pytest.mark.parametrize("make", [planar_grasp, spatial_grasp], ids=["planar", "spatial"])
def test_a_single_state_keeps_its_configuration(make, rng: np.random.Generator) -> None:  # type: ignore[no-untyped-def]
    g = make()
    q1, q2 = _configurations(g, rng, 2)
    first = g.state(q1)
    second = g.state(q2)  # overwrites the grasp's Pinocchio data
    for frame in g.frames:
        _read(second, frame)
        g.contact_curvature(second, np.ones(g.n_contact_rows))
        for got, want in zip(_read(first, frame), _reference(g, q1, frame), strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12)
        for got, want in zip(_read(second, frame), _reference(g, q2, frame), strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12)
    # the two configurations are far enough apart for the check to mean something
    assert not np.allclose(first.position(g.frames[0]), second.position(g.frames[0]))


def test_a_batch_state_keeps_its_configurations(rng: np.random.Generator) -> None:
    g = planar_grasp("rolling", flexure=True)
    qs = _configurations(g, rng, 4)
    batch = g.state(qs[:2])
    g.state(qs[2:])  # another batch
    g.state(qs[3])  # and a single state
    for frame in g.frames:
        for k in range(2):
            want = _reference(g, qs[k], frame)
            for got, ref in zip(_read(batch, frame), want, strict=True):
                np.testing.assert_allclose(got[k], ref, atol=1e-12)


def test_contact_rows_of_an_old_state_are_unchanged(rng: np.random.Generator) -> None:
    """What a plugin computes from an old state is what it computed when it was new."""
    g = planar_grasp("rolling", flexure=True)
    q1, q2 = _configurations(g, rng, 2)
    lam = rng.standard_normal(g.n_contact_rows)
    before = [
        g.contact_residual(g.state(q1)),
        g.contact_jacobian(g.state(q1)),
        g.contact_curvature(g.state(q1), lam),
    ]
    kept = g.state(q1)
    g.state(q2)
    after = [g.contact_residual(kept), g.contact_jacobian(kept), g.contact_curvature(kept, lam)]
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_state_refuses_a_frame_it_did_not_evaluate(rng: np.random.Generator) -> None:
    g = planar_grasp()
    state = g.state(_configurations(g, rng, 1)[0])
    missing = next(f for f in range(g.hand.pin_model.nframes) if f not in g.frames)
    assert state.frames == g.frames
    with pytest.raises(KeyError, match="declare it in the plugin's frames"):
        state.position(missing)


def test_extra_frames_are_evaluated_on_request(rng: np.random.Generator) -> None:
    from underact.errors import InvalidArgumentError

    g = planar_grasp()
    q = _configurations(g, rng, 1)[0]
    extra = next(f for f in range(g.hand.pin_model.nframes) if f not in g.frames)
    state = g.state(q, frames=[extra])
    for got, want in zip(_read(state, extra), _reference(g, q, extra), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)
    assert g.frames == g.state(q).frames  # the grasp's own frames are unchanged
    with pytest.raises(InvalidArgumentError, match="frames: 100000 is not a Pinocchio frame"):
        g.state(q, frames=[100000])


def test_a_displaced_state_moves_pinocchio_exactly(rng: np.random.Generator) -> None:
    g = spatial_grasp()
    q = _configurations(g, rng, 1)[0]
    dv = 1e-3 * rng.standard_normal(g.nv)
    moved = g.state(q).displaced(dv)
    direct = g.state(g.integrate(q, dv))
    for frame in g.frames:
        for got, want in zip(_read(moved, frame), _read(direct, frame), strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12)
    with pytest.raises(ValueError, match="one configuration"):
        g.state(q[None, :]).displaced(dv)
