"""The SQP's step length: the second-order correction of a refused trial (the Maratos effect)
and the step limit that widens along a step the QP model keeps predicting (a trust region on
``max_step``). Each is checked against the solver without it: the same equilibrium, in fewer
iterations."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import underact
import underact.equilibrium.sqp as sqp
from underact.equilibrium import build_equilibrium, solve_equilibrium
from underact.grasping import initial_grasp

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def pinch():  # type: ignore[no-untyped-def]
    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"),
        underact.parse_object("cylinder:diameter=25mm"),
        "rolling",
        bodies="ignore",
    )
    return grasp, initial_grasp(grasp).equilibrium


def test_second_order_correction_cancels_the_curvature_of_the_constraints(pinch) -> None:  # type: ignore[no-untyped-def]
    """A step of length ε in the null space of ``J`` leaves ``|c| = O(ε²)`` (rolling contacts
    are curved); the corrected point leaves ``O(ε³)``, and moves no held coordinate."""
    grasp, root = pinch
    problem = build_equilibrium(grasp, root.problem.alpha, guess=root.q)
    ev = sqp._Rows(problem, np.array([problem.alpha]), single=False)
    q = root.q[None]
    state = ev.state(q)
    rows = np.arange(1)
    c0, jac = ev.constraints(state, rows)
    assert np.abs(c0).max() < 1e-11
    _, _, vt = np.linalg.svd(jac[0])
    direction = vt[-1] / np.abs(vt[-1]).max()  # in null(J)
    before, after = [], []
    for eps in (1e-2, 5e-3):
        step = eps * direction[None]
        c_trial = ev.residual(ev.state(grasp.integrate(q, step)), rows)
        at, q_soc = sqp._second_order_correction(ev, q, step, c_trial, jac)
        assert at.tolist() == [0]
        c_soc = ev.residual(ev.state(q_soc), rows)
        before.append(np.abs(c_trial).max())
        after.append(np.abs(c_soc).max())
        # a padding row (no coordinate, no residual: a batch row holding fewer body pairs)
        # changes nothing
        padded = sqp._second_order_correction(
            ev,
            q,
            step,
            np.concatenate([c_trial, np.zeros((1, 1))], axis=-1),
            np.concatenate([jac, np.zeros((1, 1, grasp.nv))], axis=1),
        )
        assert padded is not None
        np.testing.assert_allclose(padded[1], q_soc, rtol=0, atol=1e-15)
        # a second-order move
        assert np.abs(grasp.difference(grasp.integrate(q, step), q_soc)).max() < 50 * eps**2
    assert before[0] / before[1] == pytest.approx(4.0, rel=0.1)  # O(ε²)
    assert after[0] / after[1] > 6.0  # O(ε³)
    assert after[1] < 1e-2 * before[1]


def test_a_step_backtracked_without_the_correction_is_taken_with_it(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A recorded tripod problem (tests/data, the batch tests' record): backtracked steps without
    the correction (5 iterations), whole steps with it (3); the same equilibrium, the recorded
    one, to the stationarity tolerance."""
    recorded = json.loads((DATA / "equilibria-1e6a78a-on-t42-geometry.json").read_text())
    grasp = underact.Grasp(
        underact.load_hand("ihy-tripod"),
        underact.parse_object("sphere:diameter=25mm"),
        "point",
        bodies="ignore",
    )
    root = initial_grasp(grasp).equilibrium
    entry = recorded["ihy-tripod"]["eq"][1]
    problem = build_equilibrium(grasp, root.problem.alpha + np.array(entry["offset"]), guess=root.q)
    with_it = solve_equilibrium(problem)
    monkeypatch.setattr(sqp, "_second_order_correction", lambda *args: None)
    without = solve_equilibrium(problem)
    assert with_it.converged and without.converged
    assert with_it.iterations == 3 and without.iterations == 5
    np.testing.assert_allclose(with_it.q, entry["q"], rtol=0, atol=2e-10)
    np.testing.assert_allclose(without.q, entry["q"], rtol=0, atol=1e-13)
    assert with_it.active_limits == without.active_limits


def test_the_step_limit_widens_along_a_soft_mode(pinch, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A guess 1.5 rad off along a distal flexure's mode: with ``max_step`` = 0.2 rad on every
    iteration, 10 iterations; with the limit doubling while the QP steps agree, 6 — to the
    same equilibrium (the root's)."""
    grasp, root = pinch
    guess = root.q.copy()
    guess[grasp.labels.index("f1_distal.mode2")] += 1.5
    problem = build_equilibrium(grasp, root.problem.alpha, guess=guess)
    widening = solve_equilibrium(problem)
    monkeypatch.setattr(sqp, "_AGREEMENT", -1.0)  # never agrees: max_step on every step
    fixed = solve_equilibrium(problem)
    assert widening.converged and fixed.converged
    assert fixed.iterations == 10
    assert widening.iterations == 6
    np.testing.assert_allclose(widening.q, fixed.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(widening.q, root.q, rtol=0, atol=1e-12)


def test_the_step_limit_rule() -> None:
    """Doubles (to at most ``_WIDEST`` · max_step) where the QP step is the rest of the last cut
    step, returns to max_step where it is not or where a step was backtracked."""
    limit = sqp._StepLimit(2, 3, 0.2)
    rows = np.arange(2)
    d = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(limit.radius(rows, d), [0.2, 0.2])
    limit.record(rows, d, np.array([0.2, 0.2]), np.array([0.2, 0.2]))  # both cut, taken
    # row 0 goes on as predicted (the rest 0.8 e0), row 1 turns
    np.testing.assert_allclose(limit.radius(rows, np.array([[0.8, 0, 0], [0.8, 0, 0]])), [0.4, 0.2])
    for _ in range(4):
        limit.record(rows[:1], np.array([[0.8, 0, 0]]), np.array([0.25]), np.array([0.25]))
        limit.radius(rows[:1], np.array([[0.6, 0, 0]]))
    assert limit.limit[0] == pytest.approx(sqp._WIDEST * 0.2)
    limit.record(rows[:1], np.array([[0.8, 0, 0]]), np.array([0.125]), np.array([0.25]))
    assert limit.limit[0] == 0.2  # backtracked


def _first_step(problem, n):  # type: ignore[no-untyped-def]
    """The SQP's first QP step from ``problem``'s guess for a batch of ``n`` copies of it,
    with what the line search takes: ``ev, q, rows, d, ρ, φ0, slope, c, jac`` (the merit's
    ``ρ = 2|y|∞``; the root is far from its limits, so the box is open)."""
    from underact.equilibrium.qp import sqp_steps

    ev = sqp._Rows(problem, np.array([problem.alpha] * n), single=False)
    q, rows = np.array([problem.guess] * n), np.arange(n)
    state = ev.state(q)
    c, jac = ev.constraints(state, rows)
    grad = ev.gradient(state)
    y = sqp._least_squares_multipliers(jac, grad)
    box = np.full((n, problem.grasp.nv), 1e3)
    steps = sqp_steps(
        ev.hessian(state, y, rows), grad, jac, c, -box, box, problem.settings, symmetric=True
    )
    d = steps.d
    rho = 2.0 * np.abs(steps.y).max(axis=-1)
    phi0 = ev.energy(q, state) + rho * np.abs(c).sum(axis=-1)
    slope = (grad * d).sum(axis=-1) - rho * np.abs(c).sum(axis=-1)
    return ev, q, rows, d, rho, phi0, slope, c, jac


def test_a_cut_step_corrects_only_its_curvature(pinch, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """From a point off the constraints (a tendon input 0.5 mm from the root's), a step cut by
    ``max_step`` to ``t`` leaves ``(1 − t) c`` of its own linear correction to the next steps;
    its first trial refused, the corrected trial cancels only the residual beyond that, so the
    point taken keeps ``(1 − t) c`` (to second order), not a residual corrected to zero."""
    from dataclasses import replace

    grasp, root = pinch
    problem = build_equilibrium(grasp, root.problem.alpha + np.array([0.0005, 0.0]), guess=root.q)
    problem = replace(problem, settings=replace(problem.settings, max_step=0.01))
    ev, q, rows, d, rho, phi0, slope, c, jac = _first_step(problem, 1)
    calls = [0]
    armijo = sqp._armijo

    def first_refused(*args):  # type: ignore[no-untyped-def]
        calls[0] += 1
        return armijo(*args) & (calls[0] > 1)

    monkeypatch.setattr(sqp, "_armijo", first_refused)
    limit = sqp._StepLimit(1, grasp.nv, problem.settings.max_step)
    accepted, q_new, t, *_ = sqp._line_search(ev, q, rows, d, rho, phi0, slope, c, jac, limit)
    assert accepted.all() and calls[0] == 2  # taken at the corrected trial
    assert 0.05 < t[0] < 0.2  # cut
    rest = (1.0 - t[0]) * c
    residual = ev.residual(ev.state(q_new), rows)
    assert np.abs(rest).max() > 4e-4
    assert np.abs(residual - rest).max() < 1e-7


@pytest.mark.parametrize("refused", [(True, True), (True, False)])
def test_the_line_search_hands_on_the_kinematics_of_the_points_it_took(
    pinch, monkeypatch, refused
) -> None:  # type: ignore[no-untyped-def]
    """A batch of two rows whose first trials are refused (both, or the first alone) and taken
    at their corrected trials: the kinematics the line search returns (the next iterate's) are
    at the points taken, and its residual and energy are theirs. Where one round took every row
    (both refused first), that round's state is handed on as it is, with no evaluation again;
    where the rows were taken in different rounds, the state is evaluated at the points
    taken."""
    grasp, root = pinch
    problem = build_equilibrium(grasp, root.problem.alpha + np.array([0.0005, 0.0]), guess=root.q)
    ev, q, rows, d, rho, phi0, slope, c, jac = _first_step(problem, 2)
    calls = [0]
    armijo = sqp._armijo

    def first_refused(*args):  # type: ignore[no-untyped-def]
        calls[0] += 1
        ok = armijo(*args)
        return ok & ~np.array(refused) if calls[0] == 1 else ok

    evaluated: list[object] = []
    evaluate = sqp._Rows.state

    def counted(self, q_rows):  # type: ignore[no-untyped-def]
        evaluated.append(evaluate(self, q_rows))
        return evaluated[-1]

    monkeypatch.setattr(sqp, "_armijo", first_refused)
    monkeypatch.setattr(sqp._Rows, "state", counted)
    limit = sqp._StepLimit(2, grasp.nv, problem.settings.max_step)
    accepted, q_new, _, trial, c_new, energy_new = sqp._line_search(
        ev, q, rows, d, rho, phi0, slope, c, jac, limit
    )
    assert accepted.all() and calls[0] == 2  # the corrected trials taken
    # the first round's trial and the corrected trials'; the latter handed on where they
    # hold both rows, else a state at the points taken
    assert len(evaluated) == (2 if all(refused) else 3)
    assert trial is evaluated[-1]
    np.testing.assert_array_equal(trial.q, q_new)
    fresh = evaluate(ev, q_new)
    np.testing.assert_array_equal(ev.residual(trial, rows), ev.residual(fresh, rows))
    np.testing.assert_array_equal(c_new, ev.residual(fresh, rows))
    np.testing.assert_array_equal(energy_new, ev.energy(q_new, fresh))
    np.testing.assert_array_equal(ev.jacobian(trial, rows), ev.jacobian(fresh, rows))
