"""A squeeze continuation whose fingertips meet and then buckle within its shortest step
(underact.grasping.initial_grasp): the paper's 25 mm pinch squeezed 2.5 mm."""

from __future__ import annotations

import json
from typing import Any

import pytest

import underact
from underact.analysis.design_rules import buckling_squeeze
from underact.analysis.stability import analyse_stability, stability_core
from underact.equilibrium import build_equilibrium, solve_equilibrium


@pytest.fixture(scope="module")
def pinch() -> Any:
    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=25mm")
    )
    return grasp, underact.initial_grasp(grasp)


def _symmetric(grasp: Any, squeeze: float, start: Any) -> Any:
    """The equilibrium at ``squeeze`` solved from the symmetric grasp ``start`` holding the
    fingertip pair (no branch switch: the SQP from a symmetric guess stays symmetric)."""
    alpha = start.alpha_touch + start.closing * squeeze
    return solve_equilibrium(
        build_equilibrium(grasp, alpha, guess=start.equilibrium.q, settings=None)
    )


def test_fingertips_that_meet_and_buckle_within_the_shortest_step_give_way(pinch: Any) -> None:
    """The fingertips meet 0.19 mm past the 2 mm squeeze (the design rules' event), and
    pressed together they buckle about 5 µm later — less than the continuation's shortest
    step (2.5 mm / 256), from a single equilibrium on the new piece, which gives no chord of
    the reduced stiffness's eigenvalue. The continuation now takes smaller steps on the new
    piece until it has two, sees λ falling, and switches branch; before, it stopped at
    2.196 mm with "no equilibrium"."""
    grasp, paper = pinch
    meet = buckling_squeeze(paper.equilibrium)
    assert meet.event == "body contact" and meet.squeeze is not None
    meets_at = paper.squeeze + meet.squeeze
    start = underact.initial_grasp(grasp, squeeze=0.0025)
    assert start.squeeze_reached == pytest.approx(0.0025)
    gave = start.gave_way
    assert gave is not None and gave.body_contact
    assert meets_at < gave.squeeze_before < gave.zero_at < gave.squeeze_after < meets_at + 2e-5
    # independently: the symmetric grasp with the fingertips pressed, solved from the last
    # equilibrium before the switch, is stable before it and not stable past it
    held = underact.initial_grasp(grasp, squeeze=gave.squeeze_before)
    assert held.gave_way is None and held.equilibrium.problem.bodies
    before = stability_core([held.equilibrium])
    assert before.independent[0] and before.smallest_eigenvalue[0] > 0.0
    past = _symmetric(grasp, gave.squeeze_after + 2e-6, held)
    if past.converged:
        psi = past.q[grasp.object_q][2]
        lam = stability_core([past]).smallest_eigenvalue[0]
        assert abs(psi) > 1e-6 or lam < 0.0  # off the symmetric branch, or unstable on it
    # past the buckle the pads pull: no grasp (the report says NOT stable)
    eq = start.equilibrium
    assert eq.converged and abs(eq.q[grasp.object_q][2]) > 0.1
    assert min(f.normal for f in analyse_stability(eq).forces) < 0.0


def test_a_squeeze_with_no_equilibrium_past_first_contact_says_how_it_is_resisted(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The buckling-prone equilibrium-point pinch (its contact forces point at the fingers'
    instant centres): within 6 µm of squeeze its pads press 101 N, and no step of the
    continuation past first contact converges. The report's cause is the physical one — the
    pads' normal forces rise some 6,900 N per mm of squeeze at first contact (against the
    secant of an equilibrium solved 0.1 µm on, within 2 %) — not the solver's words, and it
    says that nothing past first contact converged, not "an equilibrium exists up to a squeeze
    of 0 m"."""
    from underact.cli.main import main

    code = main(
        ["report", "equilibrium-point-pinch", "--object", "cylinder:diameter=25mm",
         "--no-design-rules"]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 1 and "Equilibrium NOT found" in out
    cause = next(line for line in out.splitlines() if "cause:" in line)
    assert "at first contact the pads' normal forces rise f1_pad " in cause
    rate = float(cause.split("f1_pad ")[1].split(",")[0])  # N per mm
    assert "the solver: status" not in out
    assert "no equilibrium was found past first contact" in out
    assert "up to a squeeze of 0 m" not in out
    grasp = underact.Grasp(
        underact.load_hand("equilibrium-point-pinch"),
        underact.parse_object("cylinder:diameter=25mm"),
    )
    near = underact.initial_grasp(grasp, squeeze=1e-7).equilibrium
    secant = analyse_stability(near).forces[0].normal / 1e-7 * 1e-3  # N per mm
    assert rate == pytest.approx(secant, rel=0.02)


def test_design_rules_without_an_equilibrium_say_they_were_not_checked(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Where no equilibrium was found, rules 1 and 2 were not evaluated: the text says so
    instead of "elastic restoration FAILS (smallest eigenvalue nan …); passive normal force
    FAILS ()", and the JSON marks them ``evaluated`` false; the instant centres at first
    contact are still given."""
    from underact.cli.main import main

    argv = ["report", "equilibrium-point-pinch", "--object", "cylinder:diameter=25mm"]
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 1 and "Equilibrium NOT found" in out
    assert (
        "Design rules: elastic restoration and passive normal force not checked: there is no "
        "equilibrium to check them on" in out
    )
    assert "FAILS" not in out and "nan" not in out
    assert "f1_pad: instant centre (" in out
    code = main([*argv, "--json"])
    rules = json.loads(capsys.readouterr().out)["design_rules"]
    assert code == 1 and rules["evaluated"] is False and rules["passes"] is False
