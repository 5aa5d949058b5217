"""The batch solver and judge give what the single solver and judge give, problem by problem."""

from __future__ import annotations

import numpy as np
import pytest

import underact
import underact.manifold
from underact.equilibrium import BatchSolution, build_equilibrium, solve_batch, solve_equilibrium
from underact.grasping import initial_grasp
from underact.manifold import judge, judge_batch, map_manifold


@pytest.fixture(scope="module")
def mapped():  # type: ignore[no-untyped-def]
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(hand, underact.parse_object("cylinder:diameter=20mm"), "rolling")
    root = initial_grasp(grasp).equilibrium
    m = map_manifold(grasp, root, step=0.001)
    # every node again, from its parent's equilibrium moved by the first-order predictor
    problems = []
    for k in range(1, len(m.grid)):
        parent = judge(
            solve_equilibrium(
                build_equilibrium(grasp, m.alpha[m.parent[k]], guess=m.q[m.parent[k]])
            )
        )
        offset = (m.grid[k] - m.grid[m.parent[k]]) * m.step
        assert parent.dq_dalpha is not None
        guess = grasp.integrate(parent.equilibrium.q, parent.dq_dalpha @ offset)
        problems.append(build_equilibrium(grasp, m.alpha[k], guess=guess))
    return grasp, root, m, problems


def test_batch_results_equal_single_results(mapped) -> None:  # type: ignore[no-untyped-def]
    _, _, _, problems = mapped
    batch = solve_batch(problems)
    fast = [r for r in batch if isinstance(r, BatchSolution)]
    # the fast path carries most problems, some of them to an active limit
    assert len(fast) > 0.8 * len(problems)
    assert any(r.equilibrium.active_limits for r in fast)
    for problem, result in zip(problems, batch, strict=True):
        together = result.equilibrium if isinstance(result, BatchSolution) else result
        alone = solve_equilibrium(problem)
        assert (together.status, together.iterations) == (alone.status, alone.iterations)
        assert together.active_limits == alone.active_limits
        # the same steps, rounded differently (numpy's batched LU, SciPy's symmetric solve):
        # both meet the stationarity tolerance 1e-10, which fixes the soft flexure modes to
        # ~1e-10 rad
        np.testing.assert_allclose(together.q, alone.q, rtol=0, atol=1e-9)
        if judge(alone).reason == "singular":
            continue  # dependent constraints (limits on): the multipliers are not unique
        np.testing.assert_allclose(together.lam, alone.lam, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(together.mu, alone.mu, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(together.limit_forces, alone.limit_forces, atol=1e-9)


def test_batch_judgement_equals_single_judgement(mapped) -> None:  # type: ignore[no-untyped-def]
    _, _, _, problems = mapped
    batch = solve_batch(problems)
    for result, node in zip(batch, judge_batch(batch), strict=True):
        eq = result.equilibrium if isinstance(result, BatchSolution) else result
        alone = judge(eq)
        assert node.reason == alone.reason
        for a, b in [
            (node.margin, alone.margin),
            (node.friction, alone.friction),
            (node.min_normal, alone.min_normal),
        ]:
            assert (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, rel=1e-7, abs=1e-10)
        # hpp-fcl's distance of interpenetrating meshes is good to about a micrometre
        assert node.clearance == pytest.approx(alone.clearance, abs=1e-6)
        assert (node.dq_dalpha is None) == (alone.dq_dalpha is None)
        if node.dq_dalpha is not None and alone.dq_dalpha is not None:
            np.testing.assert_allclose(node.dq_dalpha, alone.dq_dalpha, rtol=1e-7, atol=1e-9)


def test_map_does_not_depend_on_batching(mapped, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    grasp, root, m, _ = mapped
    monkeypatch.setattr(
        underact.manifold, "solve_batch", lambda ps: [solve_equilibrium(p) for p in ps]
    )
    monkeypatch.setattr(
        underact.manifold,
        "judge_batch",
        lambda rs, max_friction=None: [judge(r, max_friction=max_friction) for r in rs],
    )
    single = map_manifold(grasp, root, step=0.001)
    np.testing.assert_array_equal(single.grid, m.grid)
    np.testing.assert_array_equal(single.parent, m.parent)
    np.testing.assert_array_equal(single.reason, m.reason)
    np.testing.assert_allclose(single.q, m.q, atol=1e-11)
    np.testing.assert_allclose(single.margin, m.margin, rtol=1e-7, atol=1e-10)


def test_kept_solver_state_survives_other_evaluations(mapped) -> None:  # type: ignore[no-untyped-def]
    """The state an equilibrium keeps gives the same stability and sensitivity as a fresh one,
    after the shared Pinocchio data has been used for other configurations."""
    from dataclasses import replace

    from underact.analysis.sensitivity import analyse_sensitivity
    from underact.analysis.stability import analyse_stability

    grasp, _, m, problems = mapped
    eq = solve_equilibrium(problems[3])
    assert eq.converged and eq.state is not None and eq.kinematics() is eq.state
    for q in m.q[1:6]:
        grasp.state(q)  # overwrite the shared Pinocchio data
    kept, fresh = eq, replace(eq, state=None)
    a, b = analyse_stability(kept), analyse_stability(fresh)
    np.testing.assert_allclose(a.pseudo_stiffness, b.pseudo_stiffness, atol=1e-13)
    np.testing.assert_allclose(a.active_jacobian, b.active_jacobian, atol=1e-15)
    ca = analyse_sensitivity(kept, a).compliance.matrix
    np.testing.assert_allclose(ca, analyse_sensitivity(fresh, b).compliance.matrix, rtol=1e-10)
    # a configuration changed by hand is not paired with the old kinematics
    moved = replace(eq, q=m.q[5])
    assert moved.kinematics() is not eq.state
    with pytest.raises(KeyError, match="kept state"):
        eq.state.jacobian(
            next(f for f in range(grasp.hand.pin_model.nframes) if f not in grasp.frames)
        )
