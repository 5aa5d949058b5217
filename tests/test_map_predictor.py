"""The map's predictor across the kinks of ``q(α)`` where a body contact begins or ends: the
cubic only through nodes on one piece, and a child that starts without a contact its parent
holds predicted along the tangent without it past the point where its force vanishes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import underact
import underact.manifold as manifold
from underact.analysis.judge import kkt_rates
from underact.grasping import initial_grasp
from underact.manifold import follow, map_manifold


@pytest.fixture(scope="module")
def pinch():  # type: ignore[no-untyped-def]
    """The bench's body map: ihy-pinch, 20 mm cylinder, rolling, 1.5 mm squeeze; the fingertips
    meet where a tendon is let out from there."""
    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=20mm"), "rolling"
    )
    return grasp, initial_grasp(grasp, squeeze=0.0015).equilibrium


def _guess_errors(grasp, root, monkeypatch=None, **kwargs):  # type: ignore[no-untyped-def]
    seen: list = []
    reach = map_manifold(grasp, root, observe=seen.extend, **kwargs)
    errors = {
        tuple(reach.grid[k].tolist()): float(np.abs(grasp.difference(p.guess, reach.q[k])).max())
        for k, p in enumerate(seen, start=1)
    }
    return reach, errors


def test_a_contact_that_ends_is_predicted_past_its_end(pinch, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """At 0.25 mm: (−1, 0) holds the fingertips' contact, (−1, 2) and (−3, 3) do not.
    (−1, 2)'s guess is the first-order one from its parent (the cubic through (−1, 0), on the
    other piece, was 0.39 rad off); (−3, 3), whose parent holds the contact, is predicted
    along the tangent without it past where its force vanishes (0.065 rad off, not 0.28).
    The equilibria are the same either way."""
    grasp, root = pinch
    kwargs = {"step": 0.00025, "alpha_range": (-0.00075, 0.00075)}
    reach, errors = _guess_errors(grasp, root, **kwargs)
    index = {tuple(g.tolist()): k for k, g in enumerate(reach.grid)}
    held = {c: int(reach.body_contacts[k]) for c, k in index.items()}
    assert held[(-1, 0)] == 1 and held[(-1, 2)] == 0 and held[(-3, 3)] == 0
    assert held[tuple(reach.grid[reach.parent[index[(-3, 3)]]].tolist())] == 1
    assert errors[(-1, 2)] < 1e-3
    assert errors[(-3, 3)] < 0.1
    monkeypatch.setattr(manifold, "_released_move", lambda *args: None)
    plain, plain_errors = _guess_errors(grasp, root, **kwargs)
    assert plain_errors[(-3, 3)] > 0.2
    np.testing.assert_array_equal(plain.grid, reach.grid)
    np.testing.assert_array_equal(plain.reason, reach.reason)
    ok = np.isfinite(reach.q).all(axis=1)
    np.testing.assert_allclose(plain.q[ok], reach.q[ok], rtol=0, atol=1e-9)


def test_the_map_follows_the_branch_across_a_contact_that_begins(pinch) -> None:  # type: ignore[no-untyped-def]
    """At 0.5 mm, (−2, 0) lies past the fingertips' meeting: the cubic through the root (apart)
    and (−1, 0) (touching) sent its guess to the mirror branch (the object turned +0.68 rad,
    the pads losing it: 'normal force lost'). Now it is the equilibrium that following the
    tendon path in 0.025 mm steps reaches (turned −0.67 rad), a stable node."""
    grasp, root = pinch
    reach = map_manifold(grasp, root, step=0.0005, alpha_range=(-0.001, 0.001))
    k = next(i for i, g in enumerate(reach.grid) if tuple(g.tolist()) == (-2, 0))
    assert reach.reason[k] == ""
    path = follow(grasp, root, [[0.0, 0.0], [-0.001, 0.0]], step=2.5e-5)
    assert path.lost == ""
    np.testing.assert_allclose(reach.q[k], path.q[-1], rtol=0, atol=1e-8)
    assert reach.q[k][grasp.labels.index("object.psi")] == pytest.approx(-0.672, abs=1e-3)


def test_released_move_formula() -> None:
    """``δq = δ (s T + (1 − s) T′) e_i`` with ``s = f / (f − f_child)``, ``T′`` from the KKT
    system without the contact's row; ``None`` where no contact ends or a held contact has
    rows besides its gap row (friction)."""
    grasp = SimpleNamespace(tendons=[object()], n_contact_rows=0)
    S = np.diag([2.0, 3.0, 5.0])
    J = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]])  # a tendon row, a body pair's gap row
    T = kkt_rates(S, J, 1, 0)[0]  # type: ignore[index]
    T_free = kkt_rates(S, J[:1], 1, 0)[0]  # type: ignore[index]
    forces, rates = np.array([0.3]), np.array([[-2000.0]])  # N, N/m: vanishes at δ = 0.15 mm
    held = ((7,), forces, rates)
    delta = 0.00025
    move = manifold._released_move(grasp, held, (S, J), (), T, 0, delta)  # type: ignore[arg-type]
    s = 0.3 / (0.3 - (0.3 + delta * -2000.0))
    assert s == pytest.approx(0.6)
    assert move is not None
    np.testing.assert_allclose(move, delta * (s * T[:, 0] + (1 - s) * T_free[:, 0]), rtol=1e-12)
    # the contact lasts: no release move
    assert manifold._released_move(grasp, held, (S, J), (7,), T, 0, delta) is None  # type: ignore[arg-type]
    # a contact with a tangent row as well (friction): not predicted this way
    J3 = np.vstack([J, [1.0, 0.0, 1.0]])
    assert manifold._released_move(grasp, held, (S, J3), (), T, 0, delta) is None  # type: ignore[arg-type]
