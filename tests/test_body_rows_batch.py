"""The body rows of a batch assembled at once equal the rows taken one at a time.

:func:`underact.bodies._case_items` gathers every item of every row of a gap case in one
pass (the frames read taken from the state once, :class:`underact.bodies._FramesRead`), and
:func:`underact.bodies._curvature_rows` contracts the second-derivative terms of each frame
once: checked here against the curvature of each row alone
(:func:`~underact.bodies.gap_hessian`), weighted by its multiplier, on batches whose
configurations hold different numbers of pairs on shared frames, with some multipliers zero
(those rows read nothing), for the pinch (plane–point, point–line) and the tripod (rims
against the sphere)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import underact
from underact.bodies import gap_hessian


def _grasp(hand: str, shape: str, contact: str, squeeze: float) -> Any:
    grasp = underact.Grasp(
        underact.load_hand(hand), underact.parse_object(shape), contact, bodies="contact"
    )
    return grasp, underact.initial_grasp(grasp, squeeze=squeeze).equilibrium


@pytest.fixture(
    scope="module",
    params=[
        ("ihy-pinch", "cylinder:diameter=20mm", "rolling", 0.0015),
        ("ihy-tripod", "sphere:diameter=40mm", "point", 0.001),
    ],
    ids=["pinch", "tripod"],
)
def grasp_in_contact(request: Any) -> Any:
    return _grasp(*request.param)


def _held(bodies: Any, rng: np.random.Generator, sizes: list[int]) -> list[tuple[int, ...]]:
    """For each configuration, ``sizes[b]`` pairs of different groups (each row on the
    closest pair of its group), the configuration's closest among them."""
    groups = list(dict.fromkeys(bodies.groups))
    return [
        tuple(sorted(int(groups[g][0]) for g in rng.choice(len(groups), size, replace=False)))
        for size in sizes
    ]


def test_batch_curvature_is_the_weighted_sum_of_each_rows_curvature(
    grasp_in_contact: Any,
) -> None:
    grasp, eq = grasp_in_contact
    bodies = grasp.bodies
    rng = np.random.default_rng(3)
    sizes = [3, 1, 0, 2, 6, 5]
    Q = np.array([grasp.integrate(eq.q, 2e-3 * rng.normal(size=grasp.nv)) for _ in sizes])
    held = _held(bodies, rng, sizes)
    frames = bodies.frames_held(sorted({k for h in held for k in h}))
    state = grasp.state(Q, order=2, frames=frames)
    rows = bodies.batch_rows(state, held)
    width = max(sizes)
    assert rows.gap.shape == (len(sizes), width)
    nu = rng.normal(size=(len(sizes), width))
    nu[0, 1] = nu[4, 0] = nu[4, 2] = 0.0  # rows of weight zero
    curv = bodies.batch_curvature(rows, nu)
    cases = set()
    shared = False
    for b, q in enumerate(Q):
        one = grasp.state(q, order=2, frames=frames)
        expected = np.zeros((grasp.nv, grasp.nv))
        read: list[int] = []
        for r, pg in enumerate(rows.geometry[b]):
            cases.add(pg.model.case)
            shared |= bool(set(pg.frames) & set(read))
            read += pg.frames
            expected += nu[b, r] * gap_hessian(one, pg)
        scale = 1.0 + np.abs(expected).max()
        np.testing.assert_allclose(curv[b], expected, rtol=0, atol=1e-12 * scale)
        # one configuration without a batch axis: the same
        single = bodies.batch_rows(one, [held[b]])
        alone = bodies.batch_curvature(single, nu[b, : len(held[b])])
        np.testing.assert_allclose(alone, expected, rtol=0, atol=1e-12 * scale)
    assert shared  # some configuration holds two rows on one frame
    assert len(cases) >= 2  # two gap cases in one batch
