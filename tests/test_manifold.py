"""The reachable manifold: BFS, node judging, the map file, and the path follower."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import underact
from underact.equilibrium import ActiveLimits, Status, build_equilibrium, solve_equilibrium
from underact.grasping import initial_grasp
from underact.manifold import (
    MapFileError,
    ReachableMap,
    follow,
    judge,
    map_manifold,
    parse_path,
)

STEP = 0.002


@pytest.fixture(scope="module")
def pinch():  # type: ignore[no-untyped-def]
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=20mm"), "rolling", bodies="ignore"
    )
    ig = initial_grasp(grasp)
    reachable = map_manifold(grasp, ig.equilibrium, step=STEP, alpha_range=(-0.01, 0.01))
    return grasp, ig, reachable


def test_bfs_visits_each_grid_node_once(pinch) -> None:  # type: ignore[no-untyped-def]
    _, _, m = pinch
    cells = [tuple(g) for g in m.grid]
    assert len(cells) == len(set(cells))
    assert m.stable.sum() > 5 and (~m.stable).sum() > 0
    # every visited node is a grid neighbour of its parent, and parents are stable
    for k in range(1, len(cells)):
        p = m.parent[k]
        assert m.reason[p] == ""
        assert np.abs(m.grid[k] - m.grid[p]).sum() == 1
    # every neighbour of a stable node inside the range was visited
    seen = set(cells)
    for k in np.flatnonzero(m.stable):
        for i in range(m.grid.shape[1]):
            for s in (-1, 1):
                n = m.grid[k].copy()
                n[i] += s
                if abs(n[i]) * STEP <= 0.01 + 1e-12:
                    assert tuple(n) in seen


def test_warm_starts_reach_the_same_equilibria_as_cold_starts(pinch) -> None:  # type: ignore[no-untyped-def]
    grasp, ig, m = pinch
    for k in np.flatnonzero(m.stable)[1:6]:
        cold = solve_equilibrium(build_equilibrium(grasp, m.alpha[k], guess=ig.equilibrium.q))
        assert cold.converged
        np.testing.assert_allclose(cold.q, m.q[k], atol=1e-9)


def test_symmetric_pinch_gives_a_mirror_symmetric_map(pinch) -> None:  # type: ignore[no-untyped-def]
    _, _, m = pinch
    index = {tuple(g): k for k, g in enumerate(m.grid)}
    pose = m.object_pose()
    for k in np.flatnonzero(m.stable):
        j = index.get((m.grid[k][1], m.grid[k][0]))  # swap the tendons
        assert j is not None and m.reason[j] == ""
        np.testing.assert_allclose(pose[j], pose[k] * [-1, 1, -1], atol=1e-9)


def test_rejection_reasons_on_constructed_cases(pinch) -> None:  # type: ignore[no-untyped-def]
    grasp, ig, _ = pinch
    eq = ig.equilibrium
    assert judge(eq).reason == ""
    assert judge(eq, max_friction=0.01).reason == "friction"
    assert judge(replace(eq, converged=False, reason="no convergence")).reason == "not converged"
    infeasible = replace(eq, converged=False, status=Status.QP_FAILED, infeasible=True)
    assert judge(infeasible).reason == "limit"
    # lengthen both tendons far: the fingers open and the normal forces vanish
    opened = solve_equilibrium(build_equilibrium(grasp, eq.problem.alpha + 0.003, guess=eq.q))
    assert judge(opened).reason == "normal force lost"
    at_limit = ActiveLimits.from_labels(("f1_pad.s upper",), grasp.labels)
    assert judge(replace(eq, active_limits=at_limit)).reason == "limit"


def test_map_file_round_trip(pinch, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _, _, m = pinch
    path = m.save(tmp_path / "map.npz")
    back = ReachableMap.load(path)
    for name in (
        "alpha0",
        "grid",
        "q",
        "lam",
        "mu",
        "friction",
        "margin",
        "min_normal",
        "parent",
        "reason",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    assert back.step == m.step and back.meta == m.meta
    assert back.meta["versions"]["pin"] and back.meta["hand"] == "ihy-pinch"
    assert back.summary() == m.summary()
    csv = m.to_csv(tmp_path / "map.csv").read_text().splitlines()
    assert len(csv) == m.grid.shape[0] + 1 and csv[0].startswith("node,parent,stable,reason")


def test_interrupted_write_leaves_the_old_file(pinch, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    _, _, m = pinch
    path = m.save(tmp_path / "map.npz")
    before = path.read_bytes()

    def crash(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", crash)
    with pytest.raises(KeyboardInterrupt):
        m.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]


def test_bad_map_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(MapFileError, match="no such file"):
        ReachableMap.load(tmp_path / "none.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(MapFileError, match="not an underact map"):
        ReachableMap.load(junk)


def test_path_follower_agrees_with_the_map_at_grid_nodes(pinch) -> None:  # type: ignore[no-untyped-def]
    grasp, ig, m = pinch
    index = {tuple(g): k for k, g in enumerate(m.grid)}
    target = (1, -1)
    k = index[target]
    assert m.reason[k] == ""
    tr = follow(grasp, ig.equilibrium, [[0, 0], [STEP, -STEP]], step=STEP / 4)
    assert tr.lost == ""
    np.testing.assert_allclose(tr.alpha[-1], m.alpha[k], atol=1e-15)
    np.testing.assert_allclose(tr.q[-1], m.q[k], atol=1e-9)


def test_path_follower_reports_where_the_grasp_is_lost(pinch) -> None:  # type: ignore[no-untyped-def]
    grasp, ig, _ = pinch
    tr = follow(grasp, ig.equilibrium, [[0, 0], [0.006, 0.006]], step=0.0005)  # release
    assert tr.lost == "normal force lost"
    assert tr.lost_at is not None and tr.lost_at[0] > tr.alpha[-1][0]  # absolute inputs [m]


def test_path_parsing() -> None:
    np.testing.assert_allclose(
        parse_path("0,0; 2,-2; 4mm,4", 2), [[0, 0], [0.002, -0.002], [0.004, 0.004]]
    )
    with pytest.raises(underact.InvalidArgumentError, match="waypoint 2"):
        parse_path("0,0; 2", 2)


def test_a_prediction_that_crosses_a_limit_is_cut_halfway_to_it(pinch) -> None:  # type: ignore[no-untyped-def]
    """``_predict``: a move within the limits is the tangent's; one that would cross a limit
    goes half the way to the first limit it reaches, every coordinate by the same fraction;
    a parent without a tangent is its own prediction."""
    from underact.manifold import _predict

    grasp, ig, _ = pinch
    q = ig.equilibrium.q
    lo, hi = grasp.limits()
    zero = grasp.initial_guess_zero()
    x0 = grasp.difference(zero, q)
    room = np.where(np.isfinite(hi), hi - x0, np.inf)
    i = int(np.argmin(np.where(room > 1e-3, room, np.inf)))  # a coordinate with room to go
    step = 0.001
    rng = np.random.default_rng(2)
    tangent = np.zeros((grasp.nv, len(grasp.tendons)))
    tangent[:, 0] = 1e-3 * rng.normal(size=grasp.nv) * np.isfinite(hi) * np.isfinite(lo)
    tangent[i, 0] = 3.0 * room[i] / step  # three times the way to its upper limit
    inside = tangent.copy()
    inside[i, 0] = 0.5 * room[i] / step
    frontier = [((0, 0), 0, q, tangent), ((0, 1), 0, q, inside), ((0, 2), 0, q, None)]
    which = [(0, 0, 1), (1, 0, 1), (2, 0, 1)]
    cut, within, parent = _predict(grasp, frontier, which, [None] * 3, step)
    np.testing.assert_allclose(grasp.difference(q, within), step * inside[:, 0], atol=1e-15)
    np.testing.assert_array_equal(parent, q)
    moved = grasp.difference(q, cut)
    s = room[i] / (3.0 * room[i])  # the fraction that reaches the limit
    np.testing.assert_allclose(moved, 0.5 * s * step * tangent[:, 0], atol=1e-15)
    x = grasp.difference(zero, cut)
    assert np.all((x >= lo) & (x <= hi))
    assert x[i] == pytest.approx(x0[i] + 0.5 * room[i], abs=1e-15)


def test_a_held_contacts_rounding_is_no_interpenetration(pinch) -> None:  # type: ignore[no-untyped-def]
    """With body contacts a held contact's gap is 0 only to hpp-fcl's rounding (−2.7·10⁻¹³ m
    was seen): the map's summary and the sweep's physically possible nodes both count a node
    as interpenetrating only below −PENETRATION_TOL, and without body contacts below 0."""
    from dataclasses import replace

    from underact.analysis.judge import PENETRATION_TOL
    from underact.sweeping import map_metrics

    _, _, reachable = pinch
    clearance = np.full(reachable.grid.shape[0], 0.01)
    some = np.flatnonzero(reachable.stable)[:3]  # three stable nodes
    clearance[some] = [-2.7e-13, -0.5 * PENETRATION_TOL, -2.0 * PENETRATION_TOL]
    stable = int(reachable.stable.sum())
    for mode, through in (("contact", 1), ("friction", 1), ("ignore", 3)):
        m = replace(reachable, clearance=clearance, meta={**reachable.meta, "bodies": mode})
        assert m.interpenetrating.sum() == through
        assert m.summary()["nodes"]["fingers_interpenetrating"] == through
        assert map_metrics(m)["nodes_possible"] == stable - through
