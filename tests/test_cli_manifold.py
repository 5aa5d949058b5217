"""``underact map | follow | plot`` as a user runs them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from underact.cli.main import main

BASE = ["ihy-pinch", "--object", "cylinder:diameter=20mm", "--bodies", "ignore"]
FAST = ["--step", "1mm", "--alpha-range=-6mm,6mm"]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_map_json_summary_and_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_map, out_png = tmp_path / "m.npz", tmp_path / "m.png"
    code, out, err = run(
        capsys, "map", *BASE, *FAST, "--out", str(out_map), "--plot", str(out_png), "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["nodes"]["stable"] > 0 and isinstance(d["nodes"]["rejected"], dict)
    for axis in ("x", "y", "psi"):
        assert d["extents"][axis]["min"] <= d["extents"][axis]["max"]
    assert d["extents"]["x"]["min"] == pytest.approx(-d["extents"]["x"]["max"], abs=1e-9)
    assert d["area"] > 0 and d["seconds"] > 0 and d["nodes_per_second"] > 0
    assert out_map.is_file() and out_png.stat().st_size > 1000
    code, out, err = run(capsys, "plot", str(out_map), "--out", str(tmp_path / "again.svg"))
    assert code == 0, err
    assert (tmp_path / "again.svg").read_text().lstrip().startswith("<?xml")


def test_follow_prints_poses_and_the_loss(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys, "follow", *BASE, "--path", "0,0; -0.5,-0.5; 4,4", "--step", "0.5mm"
    )
    assert code == 0, err
    assert "x [mm]" in out and "grasp lost (normal force lost)" in out
    code, out, _ = run(capsys, "follow", *BASE, "--path", "0,0; -0.5,-0.5", "--json")
    d = json.loads(out)
    assert d["lost"] is None and len(d["alpha"]) == len(d["object_pose"])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["map", *BASE, "--step", "0mm"], "must be more than 0 mm"),
        (["map", *BASE, "--alpha-range", "1mm,2mm"], "LO ≤ 0 ≤ HI"),
        (["map", *BASE, "--out", "m.json"], "use a .npz file"),
        (["map", *BASE, "--plot", "m.gif"], "use a .png or .svg file"),
        (["follow", *BASE, "--path", "0,0; 1"], "waypoint 2"),
        (["plot", "missing.npz"], "no such file"),
        (["map", *BASE, "--max-friction", "-1"], "must be ≥ 0"),
        (["follow", *BASE, "--path", "0,0; 1,1", "--step", "0mm"], "must be more than 0 mm"),
    ],
)
def test_bad_manifold_arguments(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert (
        err.startswith("underact: error:") and message in err and len(err.strip().splitlines()) == 1
    )


def test_a_map_stopped_at_max_nodes_says_it_is_incomplete(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = run(capsys, "map", *BASE, "--step", "1mm", "--max-nodes", "5", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["complete"] is False and summary["nodes"]["visited"] == 5
    code, out, _ = run(capsys, "map", *BASE, "--step", "1mm", "--max-nodes", "5")
    assert "incomplete: stopped at --max-nodes 5" in out
    code, out, _ = run(capsys, "map", *BASE, "--step", "2mm", "--alpha-range", "-2mm,2mm", "--json")
    assert json.loads(out)["complete"] is True


def test_a_map_whose_initial_grasp_is_rejected_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["map", *BASE, "--step", "1mm", "--max-friction", "0.001"]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    assert "the initial grasp itself is not a stable grasp (friction)" in out
    code, out, _ = run(capsys, *argv, "--json")
    assert json.loads(out)["root_rejected"] == "friction"


def test_a_map_whose_initial_grasp_rests_on_a_limit_names_the_limit(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The 20 mm pinch squeezed 2 mm gives way sideways onto a distal stop: the report counts
    that grasp as stable (its limit is a constraint row, met), the map keeps grasps off their
    limits. The map names the limit rather than sending the user to a report in which no
    condition fails."""
    argv = ["ihy-pinch", "--object", "cylinder:diameter=20mm"]
    code, out, err = run(capsys, "map", *argv, "--step", "0.5mm")
    assert code == 0, err
    assert "the initial grasp rests on a limit (f2_distal.mode1 upper)" in out
    assert "shows which condition fails" not in out
    code, out, err = run(capsys, "report", *argv, "--no-design-rules", "--json")
    stability = json.loads(out)["stability"]
    assert (
        stability["stable"]
        and "f2_distal.mode1 upper" in json.loads(out)["equilibrium"]["active_limits"]
    )
