"""A motion nothing resists is no stable grasp: a reduced stiffness zero to rounding.

Two point contacts on a sphere leave it free to spin about the line through them. Computed,
that mode's eigenvalue of ``Zᵀ S Z`` is not 0 but rounding of either sign (+5.3·10⁻¹⁷ N·m/rad
against ``max|S|`` 1.1 on the Allegro pinch below, −4.4·10⁻¹⁷ at a 1 mm squeeze), which a test
``λ > 0`` took for a stable grasp where it came out positive.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import underact
from underact.analysis.design_rules import design_rules
from underact.analysis.judge import judge
from underact.analysis.stability import ZERO_STIFFNESS_RTOL, analyse_stability, stability_core
from underact.hands import example_robot_data_urdfs
from underact.init import init_sidecar


@pytest.mark.skipif(
    "allegro_right_hand" not in example_robot_data_urdfs(), reason="example-robot-data missing"
)
def test_a_sphere_free_to_spin_between_two_point_contacts_is_not_stable(tmp_path: Path) -> None:
    sphere = underact.parse_object("sphere:diameter=60mm")
    sidecar = init_sidecar(
        "allegro_right_hand", sphere, tips=["link_3.0_tip", "link_15.0_tip"], check=False
    )
    path = tmp_path / "allegro.underact.xml"
    path.write_bytes(sidecar.xml)
    hand = underact.load_hand("allegro_right_hand", annotations=path)
    # pads only: with body contacts the sphere rests on the index's phalanges (docs/cli.md)
    grasp = underact.Grasp(hand, sphere, bodies="ignore")
    # the same free spin at another squeeze, whatever sign rounding gives its eigenvalue
    other = analyse_stability(underact.initial_grasp(grasp, squeeze=0.001).equilibrium)
    assert not other.stable
    assert "zero to rounding" in other.condition("positive reduced stiffness").detail
    eq = underact.initial_grasp(grasp).equilibrium
    assert eq.converged
    st = analyse_stability(eq)
    reduced = np.linalg.eigvalsh(st.reduced_stiffness)
    scale = float(np.abs(st.pseudo_stiffness).max())
    # one eigenvalue at rounding, the others well clear of the floor
    assert abs(reduced[0]) <= 1e3 * np.finfo(float).eps * scale
    assert reduced[1] > 1e6 * ZERO_STIFFNESS_RTOL * scale
    condition = st.condition("positive reduced stiffness")
    assert not condition.satisfied and not st.stable
    assert "zero to rounding" in condition.detail
    core = stability_core([eq])
    assert core.stiffness_floor[0] == pytest.approx(ZERO_STIFFNESS_RTOL * scale)
    assert not core.positive_stiffness[0]
    assert judge(eq).reason == "unstable"  # the map's judge the same way
    rules = design_rules(eq)
    assert not rules.restores  # rule 1 on ∇²V alone: the same free spin
    assert rules.buckling.squeeze is None and rules.buckling.reason.startswith("not run")
