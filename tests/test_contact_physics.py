"""Physics that finite differences cannot see: a sign slip in a constraint still has correct
derivatives. For motions that keep the contacts, the touching material points must move
together (no slip), and a rolling contact point must travel the same arc on both surfaces."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg
from conftest import planar_grasp, spatial_grasp
from factories import SRC, description, joint

from underact.description.types import PadAnnotation, TendonAnnotation
from underact.grasp import Grasp
from underact.model import HandModel
from underact.objects import ObjectShape


def contact_material_velocities(grasp: Grasp, q: np.ndarray, dq: np.ndarray):  # type: ignore[no-untyped-def]
    """Velocity of the pad's and the object's material points at each contact."""
    state = grasp.state(q, order=1)
    out = []
    for c in grasp.contacts:
        s = c.contact_parameter(state)
        r_pad = c.curve.point(s)
        p = state.point(c.pad_frame, r_pad)
        rot_o = state.rotation(c.object_frame)
        r_obj = rot_o.T @ (p - state.position(c.object_frame))
        v_pad = state.point_jacobian(c.pad_frame, r_pad) @ dq
        v_obj = state.point_jacobian(c.object_frame, r_obj) @ dq
        out.append((v_pad, v_obj))
    return out


@pytest.mark.parametrize("pad_shape", ["flat", "cylinder"])
@pytest.mark.parametrize("contact", ["rolling", "no-slide"])
def test_planar_contacts_do_not_slip(
    contact: str, pad_shape: str, rng: np.random.Generator
) -> None:
    grasp = planar_grasp(contact, pad_shape=pad_shape, flexure=True)
    q = grasp.assemble().q
    omega = grasp.contact_jacobian(grasp.state(q, order=1))
    null = scipy.linalg.null_space(omega)
    assert null.shape[1] == grasp.nv - grasp.n_contact_rows
    for _ in range(5):
        dq = null @ rng.standard_normal(null.shape[1])
        for v_pad, v_obj in contact_material_velocities(grasp, q, dq):
            np.testing.assert_allclose(v_pad, v_obj, atol=1e-12)


@pytest.mark.parametrize("pad_shape", ["flat", "cylinder"])
def test_rolling_arc_lengths_are_equal(pad_shape: str, rng: np.random.Generator) -> None:
    grasp = planar_grasp("rolling", pad_shape=pad_shape, flexure=True)
    q = grasp.assemble().q
    state = grasp.state(q, order=1)
    null = scipy.linalg.null_space(grasp.contact_jacobian(state))
    R = grasp.obj.radius
    for _ in range(5):
        dq = null @ rng.standard_normal(null.shape[1])
        for c in grasp.contacts:
            ds = dq[c.coords.start]
            _, jg, _, _, jpsi, _ = c._angles(state)
            dbeta = (jg - jpsi) @ dq  # change of the contact point's angle on the object
            assert abs(ds) == pytest.approx(R * abs(dbeta), rel=1e-9, abs=1e-15)
            assert abs(ds) > 1e-6  # the contact point does move: the test is not vacuous


@pytest.mark.parametrize("contact", ["point", "soft-finger"])
def test_spatial_contacts_do_not_slip(contact: str, rng: np.random.Generator) -> None:
    grasp = spatial_grasp(contact, pad_shape="sphere")
    q = grasp.assemble().q
    state = grasp.state(q, order=1)
    null = scipy.linalg.null_space(grasp.contact_jacobian(state))
    for _ in range(5):
        dq = null @ rng.standard_normal(null.shape[1])
        for c in grasp.contacts:
            v_pad = state.point_jacobian(c.pad_frame, c.finger_point) @ dq
            v_obj = state.point_jacobian(c.object_frame, c.object_point) @ dq
            np.testing.assert_allclose(v_pad, v_obj, atol=1e-12)


def wall_grasp(radius: float) -> Grasp:
    """A fixed vertical wall at x = 0 (pad normal +x, tangent +y) and a disc on its right."""
    links = ["palm", "wall"]
    joints = [joint("slide", "palm", "wall", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0, 1.0)]
    pad = PadAnnotation(
        "wall",
        "wall",
        "flat",
        (0.0, -0.05, 0.0),
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        0.1,
        0.0,
        0.0,
        SRC,
    )
    desc = description(
        "wall",
        links,
        joints,
        models=(),
        tendons=(TendonAnnotation("lock", "direct", joint="slide", source=SRC),),
        pads=(pad,),
        object_xyz=(radius, 0.0, 0.0),
    )
    return Grasp(HandModel(replace(desc)), ObjectShape("cylinder", radius, 0.01), "rolling")


def test_disc_rolling_up_a_wall_turns_counter_clockwise() -> None:
    """docs/method.md §3 by hand: the wall is on the disc's left; rolling up, the disc turns CCW and
    its centre rises by R δψ."""
    R = 0.02
    grasp = wall_grasp(R)
    q = grasp.assemble().q
    jac = grasp.constraint_jacobian(grasp.state(q, order=1))
    null = scipy.linalg.null_space(jac)
    assert null.shape[1] == 1
    dq = null[:, 0] / null[grasp.labels.index("object.psi"), 0]  # δψ = +1 (CCW)
    assert dq[grasp.labels.index("object.y")] == pytest.approx(R, rel=1e-12)
    assert dq[grasp.labels.index("object.x")] == pytest.approx(0.0, abs=1e-12)
    assert dq[grasp.labels.index("wall.s")] == pytest.approx(R, rel=1e-12)
