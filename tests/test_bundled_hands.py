"""The bundled hands through underact itself: the Yale OpenHand T42 is the hand its sources say,
and every bundled planar pinch holds the object it is made for with its fingers apart.

`tests/test_hands_files.py` checks the files with lxml and Pinocchio alone; these tests load the
hands with underact (parser, model, initial grasp, report), as a user does. The numbers quoted are
those of `hands/openhand/README.md` and `hands/ihy/README.md`. SI units.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import underact
from underact.analysis.mobility import mobility
from underact.grasping import initial_grasp
from underact.hands import HANDS_DIR
from underact.report import build_report

INDEX = json.loads((HANDS_DIR / "index.json").read_text(encoding="utf-8"))
PLANAR = sorted(n for n, e in INDEX.items() if e["motion"] == "planar")

#: The paper's case (§3.3): a 25 mm round object, tendons 2 mm past first contact.
SQUEEZE = 0.002  # [m]
#: Interpenetration tolerated by the issue's criterion (hpp-fcl on boxes and cylinders) [m].
OVERLAP_TOLERANCE = 1e-4


def pinch(name: str, diameter: float = 0.025) -> underact.Grasp:
    hand = underact.load_hand(name)
    return underact.Grasp(hand, underact.parse_object(f"cylinder:diameter={diameter}"), "rolling")


# ---------------------------------------------------------------------------------------------
# openhand-t42: the published numbers
# ---------------------------------------------------------------------------------------------
def test_t42_is_the_published_t42() -> None:
    """Link length, finger spacing, joint travel, pad and plate are those of the T42 files
    (grablab/openhand_simulation, ros_pkg: t42/pin_pin_round/t42_round.urdf)."""
    hand = underact.load_hand("openhand-t42")
    model = hand.pin_model
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    joints = {model.names[j]: data.oMi[j].translation for j in range(1, model.njoints)}
    assert joints["f1_proximal"] == pytest.approx([0.01778, 0.0, 0.0], abs=1e-12)
    assert joints["f2_proximal"] == pytest.approx([-0.01778, 0.0, 0.0], abs=1e-12)
    # at the zero pose the fingers lie flat along the palm, pointing outward
    assert joints["f1_distal"] == pytest.approx([0.01778 + 0.062551, 0.0, 0.0], abs=1e-12)
    assert joints["f2_distal"] == pytest.approx([-0.01778 - 0.062551, 0.0, 0.0], abs=1e-12)
    grasp = pinch("openhand-t42")
    lo, hi = grasp.limits()
    for j in ("f1_proximal", "f1_distal", "f2_proximal", "f2_distal"):
        k = grasp.labels.index(j)
        assert (lo[k], hi[k]) == (0.0, 3.0)  # [rad], the T42 URDF's travel
    k = grasp.labels.index("f1_pad.s")
    assert (lo[k], hi[k]) == pytest.approx((0.0, 0.024025), abs=1e-12)  # 13.5 … 37.525 mm
    # flexing the proximal joint by π/2 points the finger along +y (away from the palm)
    q[model.idx_qs[model.getJointId("f1_proximal")]] = np.pi / 2
    q[model.idx_qs[model.getJointId("f2_proximal")]] = np.pi / 2
    pin.forwardKinematics(model, data, q)
    for j, x in (("f1_distal", 0.01778), ("f2_distal", -0.01778)):
        assert data.oMi[model.getJointId(j)].translation == pytest.approx(
            [x, 0.062551, 0.0], abs=1e-12
        )
    # the pad is the palmar face, 11.95 mm from the joint line, from 13.5 mm past the pin
    pad = grasp.contacts[0].pad
    assert pad.name == "f1_pad" and pad.link == "f1_distal_link"
    assert np.asarray(pad.xyz) == pytest.approx([0.0135, 0.01195, 0.0], abs=1e-12)


def test_t42_mobility_is_one() -> None:
    """2 × 2 joints + 3 object − 2 × 2 rolling-contact rows − 2 tendons = 1 (the roll), both
    counted and at the grasp (the rank of [Ω; A])."""
    grasp = pinch("openhand-t42")
    ig = initial_grasp(grasp, squeeze=SQUEEZE)
    count = mobility(grasp, ig.equilibrium.q)
    assert count.grubler == 1
    assert count.instantaneous == 1 and count.overconstraint == 0


def test_t42_stable_pinch_with_the_fingers_apart() -> None:
    """The 25 mm pinch squeezed 2 mm: stable, both pads pushing, the fingertips apart; the
    first contact as the model card says (3.2 mm up the pad, pads 2.4° from parallel)."""
    grasp = pinch("openhand-t42")
    report = build_report(grasp, squeeze=SQUEEZE, rules=False)
    assert report.stability.stable
    clearance = report.stability.finger_clearance
    assert clearance is not None and clearance[0] > 0.001 and "distal" in clearance[1]
    d = report.to_dict("si")
    normals = [c["normal"] for c in d["forces"]["contacts"]]
    assert min(normals) > 1.0 and normals[0] == pytest.approx(normals[1], rel=1e-9)
    touch = dict(zip(grasp.labels, report.initial.touch_q, strict=True))
    assert touch["f1_pad.s"] == pytest.approx(0.0032, abs=2e-4)
    assert touch["f1_proximal"] == pytest.approx(np.pi / 2 - 0.6 + 0.505, abs=0.01)


def test_t42_is_the_pin_joint_ihy_finger_measured_from_first_contact() -> None:
    """Same link geometry, springs and radii as ihy-pinch-simple (README): the same squeezed
    grasp, up to the proximal angle's origin (flat zero against the iHY's splayed zero)."""
    a = build_report(pinch("openhand-t42"), squeeze=SQUEEZE, rules=False).to_dict("si")
    b = build_report(pinch("ihy-pinch-simple"), squeeze=SQUEEZE, rules=False).to_dict("si")
    ca, cb = a["equilibrium"]["coordinates"], b["equilibrium"]["coordinates"]
    assert ca["object.y"] == pytest.approx(cb["object.y"], abs=1e-9)
    assert ca["f1_distal"] == pytest.approx(cb["f1_distal"], abs=1e-9)
    assert ca["f1_proximal"] - cb["f1_proximal"] == pytest.approx(np.pi / 2 - 0.6, abs=1e-9)
    assert a["forces"]["tendons"][0]["tension"] == pytest.approx(
        b["forces"]["tendons"][0]["tension"], rel=1e-8
    )


# ---------------------------------------------------------------------------------------------
# every bundled planar pinch: the paper's case with the fingers apart
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PLANAR)
def test_no_stable_pinch_with_interpenetrating_fingers(name: str) -> None:
    """The issue's criterion on the paper's case: a stable report of the 25 mm object squeezed
    2 mm never has the two fingers' collision geometry overlapping by more than 0.1 mm (the
    buckling-prone equilibrium-point variant has no stable 2 mm squeeze at all)."""
    report = build_report(pinch(name), squeeze=SQUEEZE, rules=False)
    if name == "equilibrium-point-pinch":
        assert not report.stability.stable
        return
    assert report.stability.stable
    clearance = report.stability.finger_clearance
    assert clearance is not None and clearance[0] > -OVERLAP_TOLERANCE, clearance


def test_tripod_fingertips_meet_above_a_25mm_sphere_and_clear_a_40mm_one() -> None:
    """Three fingers flexing toward one axis meet above the 25 mm sphere (hands/ihy/README.md):
    with body contacts the squeeze stops there, naming the pair; a 40 mm sphere is held stably
    with the fingertips apart."""
    hand = underact.load_hand("ihy-tripod")
    small = underact.Grasp(hand, underact.parse_object("sphere:diameter=25mm"), "point")
    failed = build_report(small, squeeze=SQUEEZE, rules=False)
    assert not failed.stability.stable
    assert failed.initial.squeeze_reached < SQUEEZE
    assert len([c for c in failed.causes if "distal_link_1 meet (a body contact)" in c]) == 3
    large = underact.Grasp(hand, underact.parse_object("sphere:diameter=40mm"), "point")
    report = build_report(large, squeeze=SQUEEZE, rules=False)
    clearance = report.stability.finger_clearance
    assert report.stability.stable and clearance is not None
    assert clearance[0] > 1e-3


#: Bundled hands with no equilibrium on their own object at the default 2 mm squeeze, and why.
NO_GRASP_AT_DEFAULT_SQUEEZE = {
    "equilibrium-point-pinch": "its pads' normal forces rise ~6,900 N per mm at first contact",
    "ihy-tripod": "on the 25 mm sphere its three fingertips meet within the squeeze",
}


@pytest.mark.parametrize("name", sorted(json.loads((HANDS_DIR / "index.json").read_text())))
def test_no_stable_report_or_map_node_of_a_bundled_hand_interpenetrates(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every bundled hand on its own object at the default squeeze (body contacts on, the
    default): a stable report, and every stable node of a small map from it, keep every body
    pair at least −0.1 mm apart (a held contact's gap is 0 to hpp-fcl's rounding). The hands
    of :data:`NO_GRASP_AT_DEFAULT_SQUEEZE` say they have no grasp there (exit 1)."""
    from underact.cli.main import main
    from underact.manifold import ReachableMap

    entry = json.loads((HANDS_DIR / "index.json").read_text())[name]
    kind = "cylinder" if entry["motion"] == "planar" else "sphere"
    shape = ["--object", f"{kind}:diameter={entry['object_diameter'] * 1e3:g}mm"]
    code = main(["report", name, *shape, "--no-design-rules", "--json"])
    out = capsys.readouterr().out
    report = json.loads(out)
    if name in NO_GRASP_AT_DEFAULT_SQUEEZE:
        assert code == 1 and not report["equilibrium"]["converged"], out
        return
    assert code == 0, out
    clearance = report["bodies"]["clearance"]
    if report["stability"]["stable"] and clearance is not None:
        assert clearance["distance"] > -1e-4, clearance
    path = tmp_path / "m.npz"
    code = main(["map", name, *shape, "--max-nodes", "40", "--out", str(path), "--json"])
    out = capsys.readouterr().out
    assert code == 0, out
    reach = ReachableMap.load(path)
    if reach.clearance.size:
        assert np.all(reach.clearance[reach.stable] > -1e-4)
    assert json.loads(out)["nodes"]["fingers_interpenetrating"] == 0
