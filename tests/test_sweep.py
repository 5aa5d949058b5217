"""Design sweeps: addresses, designs, rows against the single-design API, Dask clusters.

The clusters are real: a ``LocalCluster`` of two worker processes (through ``underact.sweep()``
and through the CLI), and a separate ``dask scheduler`` + ``dask worker`` on 127.0.0.1. Maps
are coarse (1 mm step, ±6 mm of tendon travel) to keep the suite fast.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import underact
from underact.errors import InvalidArgumentError
from underact.grasping import initial_grasp
from underact.hands import resolve_hand
from underact.manifold import map_manifold

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from underact.sweeping import (
    SweepFileError,
    annotation_root,
    apply_design,
    dask_client,
    designs,
    parse_variation,
    plot_sweep,
    read_rows,
    sweep,
    write_rows,
)

HAND = "ihy-pinch"
OBJECT = "cylinder:diameter=25mm"
# the bundled iHY geometry has its fingertips meet in this pinch: only the pads touch here
FAST = {"map_step": 0.001, "alpha_range": (-0.006, 0.006), "bodies": "ignore"}
STIFFNESS = "spring.f*_proximal.stiffness"
#: Two designs that grasp and one (a 300 mm cylinder) that cannot.
VARY_SMALL = [f"{STIFFNESS}=30mN*m/rad:44mN*m/rad:2"]


@pytest.fixture(scope="module")
def hand() -> underact.HandModel:
    return underact.load_hand(HAND)


# ---------------------------------------------------------------------- addresses
def test_addresses_resolve_with_units_and_globs(hand: underact.HandModel) -> None:
    v = parse_variation(f"{STIFFNESS}=20mN*m/rad:60mN*m/rad:5", hand)
    assert (v.dimension, v.lo, v.hi, v.count) == ("rotational_stiffness", 0.02, 0.06, 5)
    assert v.grid() == pytest.approx([0.02, 0.03, 0.04, 0.05, 0.06])
    r = parse_variation("pulley.f1_tendon.f1_distal.radius=3mm:5mm:3", hand)
    assert (r.dimension, r.lo, r.hi) == ("length", 0.003, 0.005)
    assert parse_variation("flexure.f1_distal.length=8mm:16mm:2", hand).dimension == "length"
    assert parse_variation("flexure.f*_distal.modes=1:5:5", hand).grid() == [1, 2, 3, 4, 5]
    assert parse_variation("spring.f1_proximal.rest=0deg:10deg:2", hand).hi == pytest.approx(
        0.17453292519943295
    )
    assert parse_variation("object.diameter=20mm:30mm:3", hand).dimension == "length"
    assert parse_variation("squeeze=1mm:3mm:3", hand).hi == 0.003


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("spring.f3_proximal.stiffness=1:2:2", "springs: f1_proximal, f2_proximal"),
        ("spring.f1_proximal.damping=1:2:2", "numeric attributes: rest, stiffness"),
        ("flexure.f1_distal.EI=1:2:2", "EI is not given on this <underact:flexure> and has no"),
        ("sprung.f1.stiffness=1:2:2", "elements: flexure, hand, pad, pulley, spring, tendon"),
        ("pulley.f1_tendon.radius=1:2:2", "pulleys: f1_tendon.f1_proximal"),
        ("xacro.finger_length=40mm:60mm:3", "not from a .xacro file; xacro arguments vary a"),
        ("object.length=1:2:2", "only object.diameter"),
        ("pad.f1_pad.normal=1:2:2", "numeric attributes: length, radius, width"),
        ("spring.f1_proximal.stiffness=1mm:2mm:2", "not a rotational stiffness unit"),
        ("spring.f1_proximal.stiffness=2:1:2", "LO must not exceed HI"),
        ("spring.f1_proximal.stiffness=1:2", "expected NAME=LO:HI:N"),
        ("spring.f1_proximal.stiffness=1:2:0", "whole number of values"),
        ("spring.f1_proximal.stiffness", "expected NAME=LO:HI:N"),
        ("spring.f1;rm.stiffness=1:2:2", "an address is"),
        ("object.diameter=0mm:20mm:3", "object.diameter must lie in (0, "),
        ("squeeze=1mm:200mm:3", "squeeze must lie in (0, 100) mm"),
    ],
)
def test_bad_addresses_refused_listing_what_exists(
    hand: underact.HandModel, text: str, says: str
) -> None:
    with pytest.raises(InvalidArgumentError) as info:
        parse_variation(text, hand, what="--vary")
    message = str(info.value)
    assert says in message and message.startswith("--vary") and "\n" not in message


def test_a_glob_sets_every_match_exactly(hand: underact.HandModel) -> None:
    urdf, sidecar = apply_design(hand.description.urdf_xml, None, {STIFFNESS: 0.0301})
    assert sidecar is None
    root = annotation_root(urdf, None)
    ns = "{urn:underact:hand:1}"
    springs = {e.get("joint"): e.get("stiffness") for e in root.iter(f"{ns}spring")}
    assert springs == {"f1_proximal": "0.0301", "f2_proximal": "0.0301"}
    flexures = [e.get("stiffness") for e in root.iter(f"{ns}flexure")]
    assert flexures == ["0.195", "0.195"]  # untouched


def test_grid_and_latin_hypercube(hand: underact.HandModel) -> None:
    a = parse_variation(f"{STIFFNESS}=20mN*m/rad:60mN*m/rad:3", hand)
    b = parse_variation("squeeze=1mm:3mm:2", hand)
    grid = designs([a, b])
    assert len(grid) == 6 and grid[0] == (0.02, 0.001) and grid[-1] == (0.06, 0.003)
    la = parse_variation(f"{STIFFNESS}=20mN*m/rad:60mN*m/rad", hand, sampled=True)
    lb = parse_variation("squeeze=1mm:3mm", hand, sampled=True)
    drawn = np.array(designs([la, lb], samples=8, seed=3))
    assert drawn.shape == (8, 2)
    assert np.array_equal(drawn, np.array(designs([la, lb], samples=8, seed=3)))
    assert not np.array_equal(drawn, np.array(designs([la, lb], samples=8, seed=4)))
    # a Latin hypercube: one draw in each of the 8 strata of every parameter
    for column, (lo, hi) in zip(drawn.T, ((0.02, 0.06), (0.001, 0.003)), strict=True):
        strata = np.floor((column - lo) / (hi - lo) * 8).astype(int)
        assert sorted(strata) == list(range(8))
    with pytest.raises(InvalidArgumentError, match="at most"):
        designs(
            [parse_variation(f"{STIFFNESS}=1:2:1000", hand)] * 1
            + [parse_variation("squeeze=1mm:3mm:1000", hand)]
        )
    with pytest.raises(InvalidArgumentError, match="varied twice"):
        designs([a, a])


# ---------------------------------------------------------------------- rows
def _design_alone(stiffness: float, tmp: Path) -> dict[str, Any]:
    """The design built independently: the URDF edited as text, then the single-design API."""
    text = resolve_hand(HAND).read_text(encoding="utf-8")
    old = 'rest="0" stiffness="0.044"'
    assert text.count(old) == 2
    path = tmp / f"edited-{stiffness!r}.urdf"
    path.write_text(text.replace(old, f'rest="0" stiffness="{stiffness!r}"'), encoding="utf-8")
    return _metrics_alone(path)


def _metrics_alone(path: Path) -> dict[str, Any]:
    """`underact report --no-design-rules` and `underact map` of the hand file ``path``."""
    hand = underact.load_hand(path)
    grasp = underact.Grasp(hand, underact.parse_object(OBJECT), "rolling", bodies="ignore")
    report = underact.build_report(grasp, squeeze=0.002, rules=False)
    fresh = underact.Grasp(hand, underact.parse_object(OBJECT), "rolling", bodies="ignore")
    root = initial_grasp(fresh, squeeze=0.002).equilibrium  # as `underact map` does
    reachable = map_manifold(fresh, root, step=FAST["map_step"], alpha_range=FAST["alpha_range"])
    summary = reachable.summary()
    return {
        "stable": report.stability.stable,
        "friction_cost": report.stability.friction_cost,
        "C.x.fx": report.sensitivity.compliance.entry("x", "fx"),
        "M.y.f1_tendon": report.sensitivity.mobility.entry("y", "f1_tendon"),
        "nodes_stable": summary["nodes"]["stable"],
        "nodes_possible": summary["nodes"]["stable"] - summary["nodes"]["fingers_interpenetrating"],
        "workspace_area": reachable.area(),
        "x_max": summary["extents"]["x"]["max"],
        "friction_max": summary["friction_cost"]["max"],
    }


def _assert_rows_match_designs_alone(rows: list[dict[str, Any]], tmp: Path) -> None:
    for row in rows:
        if row["error"]:
            continue
        alone = _design_alone(row[STIFFNESS], tmp)
        for key, value in alone.items():
            assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-15), key
        assert row["equilibrium_status"] == "converged" and row["error_type"] == ""
        assert row["workspace_area"] > 0


def test_local_cluster_rows_equal_each_design_alone(tmp_path: Path) -> None:
    out = tmp_path / "sweep.parquet"
    seen: list[Any] = []
    result = sweep(
        HAND,
        OBJECT,
        [*VARY_SMALL, "object.diameter=25mm:300mm:2"],
        workers=2,
        out=out,
        progress=seen.append,
        **FAST,
    )
    assert result.workers == 2 and result.computed == 4 and len(result.rows) == 4
    assert [p.done for p in seen] == [1, 2, 3, 4] and seen[-1].total == 4
    failed = [r for r in result.rows if r["error"]]
    assert len(failed) == 2 and all(r["object.diameter"] == 0.3 for r in failed)
    assert result.failed == 2 and seen[-1].failed == 2
    assert all("\n" not in r["error"] and r["error_type"] for r in failed)
    _assert_rows_match_designs_alone(result.rows, tmp_path)
    # the file: same rows, SI units in its metadata
    rows, meta = read_rows(out)
    assert len(rows) == 4 and meta["units"]["workspace_area"] == "m²"
    assert meta["units"][STIFFNESS] == "N·m/rad" and meta["units"]["C.x.fx"] == "m/N"
    import pyarrow.parquet as pq

    schema = pq.read_schema(out)
    assert schema.field("object.diameter").metadata == {b"unit": b"m"}
    assert json.loads(schema.metadata[b"underact.sweep"])["setup"]["hand"] == HAND
    for a, b in zip(rows, result.rows, strict=True):
        assert a["workspace_area"] == b["workspace_area"] or math.isnan(b["workspace_area"])
    # re-running computes nothing and starts no cluster
    again = sweep(HAND, OBJECT, [*VARY_SMALL, "object.diameter=25mm:300mm:2"], out=out, **FAST)
    assert (again.computed, again.skipped, again.workers) == (0, 4, 0)
    # another setup in the same file is refused
    with pytest.raises(SweepFileError, match="map_step"):
        sweep(HAND, OBJECT, VARY_SMALL, out=out, map_step=0.002, bodies="ignore")
    # and so is the same sweep with another body mode (its rows are of other mechanics)
    with pytest.raises(SweepFileError, match="bodies"):
        sweep(HAND, OBJECT, VARY_SMALL, out=out, **{**FAST, "bodies": "friction"})


def test_local_workers_single_threaded_and_local_only(monkeypatch: pytest.MonkeyPatch) -> None:
    threadpoolctl = pytest.importorskip("threadpoolctl")
    psutil = pytest.importorskip("psutil")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    monkeypatch.setenv("OMP_NUM_THREADS", "2")

    def threads() -> list[int]:
        import numpy  # noqa: F401 - load BLAS

        return [i["num_threads"] for i in threadpoolctl.threadpool_info()]

    with dask_client(workers=1) as client:
        seen = client.run(threads)
        pids = [os.getpid(), *client.run(os.getpid).values()]
        listening = {
            c.laddr
            for pid in pids
            for c in psutil.Process(pid).net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        }
    assert seen and all(t == [1] * len(t) and t for t in seen.values())
    assert listening and {a.ip for a in listening} == {"127.0.0.1"}, listening
    assert 8787 not in {a.port for a in listening}  # no dashboard on its fixed port
    assert os.environ["OPENBLAS_NUM_THREADS"] == "2"  # this process's setting restored


def test_a_killed_worker_loses_no_design(tmp_path: Path) -> None:
    vary = [f"{STIFFNESS}=30mN*m/rad:50mN*m/rad:6"]
    killed: list[int] = []
    with dask_client(workers=2) as client:
        address = client.scheduler.address

        def kill_a_busy_worker(progress: Any) -> None:
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            assert busy  # the worker killed is running a design
            pids = client.run(os.getpid, workers=busy[:1])
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        result = sweep(HAND, OBJECT, vary, scheduler=address, progress=kill_a_busy_worker, **FAST)
    assert killed
    assert len(result.rows) == 6 and result.computed == 6
    assert [r["error"] for r in result.rows] == [""] * 6
    assert sorted(r[STIFFNESS] for r in result.rows) == pytest.approx(np.linspace(0.03, 0.05, 6))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(process: subprocess.Popen[bytes]) -> None:
    process.terminate()
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=15)


def test_separate_scheduler_and_worker_processes(tmp_path: Path) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__LOGGING__DISTRIBUTED": "error"}
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", str(port), "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    worker = None
    try:
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host", "127.0.0.1",
             "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--death-timeout", "60"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )  # fmt: skip
        from distributed import Client

        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        out = tmp_path / "remote.csv"
        result = sweep(HAND, OBJECT, VARY_SMALL, scheduler=address, out=out, **FAST)
        assert result.computed == 2 and result.workers == 1
        _assert_rows_match_designs_alone(result.rows, tmp_path)
        rows, meta = read_rows(out)
        assert [r["workspace_area"] for r in rows] == [r["workspace_area"] for r in result.rows]
        assert meta["units"]["workspace_area"] == "m²"
        assert out.read_text(encoding="utf-8").startswith("#underact-sweep {")
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)


# ---------------------------------------------------------------------- files and figures
def test_csv_and_parquet_round_trip(tmp_path: Path) -> None:
    rows = [
        {"squeeze": 0.001, "error": "", "error_type": "", "stable": True, "nodes_stable": 3,
         "workspace_area": 1.5e-4, "friction_cost": math.inf, "equilibrium_status": "converged"},
        {"squeeze": 0.002, "error": 'no, "grasp"\n# here', "error_type": "GraspError",
         "stable": None, "nodes_stable": None, "workspace_area": math.nan,
         "friction_cost": math.nan, "equilibrium_status": None},
    ]  # fmt: skip
    columns = list(rows[0])
    units = {"squeeze": "m", "workspace_area": "m²"}
    meta = {"setup": {"hand": "x"}, "variations": []}
    for suffix in (".csv", ".parquet"):
        path = write_rows(tmp_path / f"rows{suffix}", rows, columns, units, meta)
        back, info = read_rows(path)
        assert info["units"]["workspace_area"] == "m²" and info["setup"] == {"hand": "x"}
        assert back[0] == rows[0]
        assert back[1]["error"] == rows[1]["error"] and back[1]["stable"] is None
        assert math.isnan(back[1]["workspace_area"]) and back[1]["nodes_stable"] is None
    (tmp_path / "other.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(SweepFileError, match="not an underact sweep"):
        read_rows(tmp_path / "other.csv")


def _fake_result(two: bool) -> Any:
    from underact.sweeping import SweepResult, column_unit

    a = parse_variation(f"{STIFFNESS}=20mN*m/rad:60mN*m/rad:3", underact.load_hand(HAND))
    b = parse_variation("squeeze=1mm:3mm:2", underact.load_hand(HAND))
    variations = [a, b] if two else [a]
    rows = []
    for d in designs(variations):
        row = {v.address: x for v, x in zip(variations, d, strict=True)}
        row.update(error="", error_type="", workspace_area=sum(d) * 1e-3)
        rows.append(row)
    rows[0]["error"] = "no grasp"
    columns = [*(v.address for v in variations), "error", "error_type", "workspace_area"]
    meta = {
        "setup": {"hand": HAND},
        "variations": [
            {"address": v.address, "lo": v.lo, "hi": v.hi, "count": v.count, "unit": v.unit}
            for v in variations
        ],
    }
    return SweepResult(rows, columns, {c: column_unit(c, variations) for c in columns}, meta)


def test_plots_a_line_and_a_heat_map(tmp_path: Path) -> None:
    line = plot_sweep(_fake_result(False), tmp_path / "line.png")
    heat = plot_sweep(_fake_result(True), tmp_path / "heat.svg")
    assert line.read_bytes().startswith(b"\x89PNG") and b"<svg" in heat.read_bytes()[:500]
    with pytest.raises(InvalidArgumentError, match="metrics: "):
        plot_sweep(_fake_result(True), tmp_path / "x.png", metric="nope")
    with pytest.raises(InvalidArgumentError, match="not a varied parameter"):
        plot_sweep(_fake_result(True), tmp_path / "x.png", axes=["object.diameter"])


def test_underact_sweep_is_the_function() -> None:
    import underact.sweeping

    assert underact.sweep is sweep is underact.sweeping.sweep


# ---------------------------------------------------------------------- command line
def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    from underact.cli.main import main

    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_sweep_writes_resumes_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, figure = tmp_path / "s.csv", tmp_path / "s.png"
    argv = [
        "sweep", HAND, "--object", OBJECT, "--bodies", "ignore",
        "--vary", f"{STIFFNESS}=30mN*m/rad:44mN*m/rad:2",
        "--vary", "object.diameter=25mm:300mm:2", "--map-step", "1mm",
        "--alpha-range", "-6mm,6mm", "--workers", "2", "--out", str(out), "--plot", str(figure),
        "--plot-axes", STIFFNESS,
    ]  # fmt: skip
    code, stdout, err = _cli(argv, capsys)
    assert code == 0, err
    assert "4 designs — 4 computed, 0 already in the file, 2 with an error" in stdout
    assert "largest workspace:" in stdout and " mm² " in stdout and "mN·m/rad" in stdout
    assert figure.read_bytes().startswith(b"\x89PNG")
    rows, _ = read_rows(out)
    assert len(rows) == 4 and sum(bool(r["error"]) for r in rows) == 2
    code, stdout, err = _cli([*argv[:-4], "--json"], capsys)
    assert code == 0, err
    data = json.loads(stdout)
    assert (data["computed"], data["skipped"], data["designs"]) == (0, 4, 4)
    assert data["units"]["workspace_area"] == "m²"


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--vary", "spring.f9.stiffness=1:2:2", "--out", "o.csv"], "--vary 'spring.f9"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.txt"], "--out 'o.txt': use a .parquet"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--seed", "1"], "--seed"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--map-step", "5"], "--map-step"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--workers", "0"], "--workers 0"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--scheduler", "x"], "--scheduler"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--mimic", "rigid"], "--mimic: a sweep"),
        (["--vary", "squeeze=1mm:2mm", "--samples", "0", "--out", "o.csv"], "--samples 0"),
        (["--vary", "xacro.l=1:2:2", "--out", "o.csv"], "--vary 'xacro.l': hand 'ihy-pinch' was"),
        (["--vary", "squeeze=1mm:2mm:2", "--out", "o.csv", "--plot-axes", "x"], "need --plot"),
        (
            [
                "--vary",
                "squeeze=1mm:2mm:2",
                "--out",
                "o.csv",
                "--plot",
                "f.png",
                "--plot-metric",
                "nope",
            ],
            "--plot-metric 'nope': allowed: friction_cost",
        ),
        (
            [
                "--vary",
                "squeeze=1mm:2mm:2",
                "--out",
                "o.csv",
                "--plot",
                "f.png",
                "--plot-axes",
                "object.diameter",
            ],
            "--plot-axes 'object.diameter' is not a varied",
        ),
        (
            [
                "--vary",
                "squeeze=1mm:2mm:2",
                "--vary",
                "object.diameter=20mm:30mm:2",
                "--vary",
                "spring.f1_proximal.stiffness=0.03:0.04:2",
                "--out",
                "o.csv",
                "--plot",
                "f.png",
            ],
            "--plot-axes: 3 parameters vary",
        ),
    ],
)
def test_cli_errors_are_one_line_naming_the_flag(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    extra: list[str],
    says: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, err = _cli(
        ["sweep", HAND, "--object", OBJECT, "--bodies", "ignore", *extra], capsys
    )
    assert code == 2 and stdout == ""
    assert says in err and err.count("\n") == 1, err
    assert not (tmp_path / "o.csv").exists() and not (tmp_path / "f.png").exists()


def test_other_commands_never_import_dask() -> None:
    code = (
        "import sys; from underact.cli.main import main; "
        "main(['mobility', 'ihy-pinch-simple', '--object', 'cylinder:diameter=25mm']); "
        "import underact; underact.Grasp; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'pyarrow')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_sidecar_hand_sweeps_like_the_same_hand_inline(
    hand: underact.HandModel, tmp_path: Path
) -> None:
    """The design goes into the sidecar when the hand has one: same rows as inline."""
    from lxml import etree

    from underact.description import trusted_mesh_folders, write_annotations
    from underact.description._xml import safe_parser
    from underact.sweeping import SweepSetup, evaluate_design

    root = etree.fromstring(hand.description.urdf_xml, safe_parser())
    for element in [e for e in root.iter() if "urn:underact:hand:1" in str(e.tag)]:
        if element.getparent() is root:
            root.remove(element)
    plain, sidecar = tmp_path / "plain.urdf", tmp_path / "plain.underact.xml"
    plain.write_bytes(etree.tostring(root, xml_declaration=True, encoding="utf-8"))
    sidecar.write_bytes(write_annotations(hand.description))
    vendor = underact.load_hand(plain, annotations=sidecar)
    rows = []
    for model in (hand, vendor):
        v = parse_variation(f"{STIFFNESS}=30mN*m/rad:30mN*m/rad:1", model)
        desc = model.description
        setup = SweepSetup(
            HAND,
            desc.urdf_xml,
            desc.annotations_xml,
            str(desc.urdf_path),
            tuple(str(d) for d in trusted_mesh_folders(desc.urdf_path.parent)),
            {"kind": "cylinder", "radius": 0.0125, "length": 0.025},
            None,
            None,
            0.002,
            FAST["map_step"],
            FAST["alpha_range"],
            100_000,
            None,
            (v,),
            "ignore",
        )
        rows.append(evaluate_design(setup, (0.03,)))
    inline, vendored = rows
    assert inline["error"] == vendored["error"] == ""
    assert b"stiffness=" not in plain.read_bytes()  # the design went into the sidecar
    for key in ("stable", "friction_cost", "workspace_area", "nodes_stable", "C.x.fx"):
        assert vendored[key] == pytest.approx(inline[key], rel=1e-9), key
    assert inline["workspace_area"] != pytest.approx(
        _design_alone(0.044, tmp_path)["workspace_area"], rel=1e-6
    )  # the value took effect


def test_an_invalid_design_is_its_rows_error(hand: underact.HandModel) -> None:
    from underact.description import trusted_mesh_folders
    from underact.sweeping import SweepSetup, evaluate_design

    v = parse_variation("pulley.f1_tendon.f1_distal.radius=0:0:1", hand)
    desc = hand.description
    setup = SweepSetup(
        HAND, desc.urdf_xml, None, str(desc.urdf_path), tuple(map(str, trusted_mesh_folders())),
        {"kind": "cylinder", "radius": 0.0125, "length": 0.025}, None, None, 0.002,
        FAST["map_step"], FAST["alpha_range"], 100_000, None, (v,),
    )  # fmt: skip
    row = evaluate_design(setup, (0.0,))
    assert row["error_type"] == "InvalidArgumentError"
    assert row["error"].startswith("invalid hand: <underact:pulley")
    assert "radius" in row["error"] and "underact-design-" not in row["error"]


def test_rows_written_as_they_arrive_and_an_interrupted_sweep_resumes(tmp_path: Path) -> None:
    out = tmp_path / "partial.csv"
    vary = [f"{STIFFNESS}=30mN*m/rad:50mN*m/rad:5"]
    in_file: list[int] = []

    def interrupt_after_three(progress: Any) -> None:
        in_file.append(len(read_rows(out)[0]) if out.exists() else 0)
        if progress.done == 3:
            raise KeyboardInterrupt

    with dask_client(workers=2) as client:
        address = client.scheduler.address
        with pytest.raises(KeyboardInterrupt):
            sweep(
                HAND, OBJECT, vary, scheduler=address, out=out, save_every=0.0,
                progress=interrupt_after_three, **FAST,
            )  # fmt: skip
        assert in_file == [0, 1, 2]  # rewritten after every result (save_every=0)
        assert len(read_rows(out)[0]) == 3  # and once more when interrupted
        rest = sweep(HAND, OBJECT, vary, scheduler=address, out=out, **FAST)
    assert (rest.computed, rest.skipped, len(rest.rows)) == (2, 3, 5)
    assert [r["error"] for r in rest.rows] == [""] * 5


def test_plots_a_latin_hypercube_as_points(tmp_path: Path) -> None:
    from underact.sweeping import SweepResult

    hand = underact.load_hand(HAND)
    variations = [
        parse_variation(f"{STIFFNESS}=20mN*m/rad:60mN*m/rad", hand, sampled=True),
        parse_variation("squeeze=1mm:3mm", hand, sampled=True),
    ]
    rows = [
        {variations[0].address: a, "squeeze": b, "error": "", "workspace_area": a * b}
        for a, b in designs(variations, samples=12, seed=1)
    ]
    meta = {
        "setup": {"hand": HAND},
        "variations": [
            {"address": v.address, "lo": v.lo, "hi": v.hi, "count": None, "unit": v.unit}
            for v in variations
        ],
    }
    columns = [variations[0].address, "squeeze", "error", "workspace_area"]
    result = SweepResult(rows, columns, {"workspace_area": "m²"}, meta)
    assert plot_sweep(result, tmp_path / "lhs.png").read_bytes().startswith(b"\x89PNG")


# ---------------------------------------------------------------------- xacro arguments
#: The argument the test's xacro hand declares: the proximal link length (proximal joint to
#: distal pivot).
XACRO_ARG = "proximal_length"


def _xacro_pinch(folder: Path, default: str = "0.061") -> Path:
    """The bundled ihy-pinch xacro (and its finger macro) copied into ``folder``, declaring
    ``<xacro:arg name="proximal_length">`` for the finger's proximal length ``ihy_L1`` [m]."""
    source = resolve_hand(HAND).with_suffix(".urdf.xacro")
    for name in ("ihy_finger.xacro",):
        (folder / name).write_bytes((source.parent / name).read_bytes())
    text = source.read_text(encoding="utf-8")
    include = '<xacro:include filename="ihy_finger.xacro"/>'
    assert text.count(include) == 1
    declared = (
        f'{include}\n  <xacro:arg name="{XACRO_ARG}" default="{default}"/>\n'
        f'  <xacro:property name="ihy_L1" value="$(arg {XACRO_ARG})"/>'
    )
    path = folder / f"ihy-pinch-{default}.urdf.xacro"
    path.write_text(text.replace(include, declared), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def xacro_hand(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _xacro_pinch(tmp_path_factory.mktemp("xacro-hand"))


def test_xacro_arguments_resolve_and_unknown_ones_list_the_declared(xacro_hand: Path) -> None:
    model = underact.load_hand(xacro_hand)
    v = parse_variation(f"xacro.{XACRO_ARG}=58mm:64mm:4", model)
    assert (v.dimension, v.lo, v.hi, v.unit) == ("length", 0.058, 0.064, "m")
    assert parse_variation(f"xacro.{XACRO_ARG}=0.058:0.064:2", model).dimension == "dimensionless"
    with pytest.raises(InvalidArgumentError) as info:
        parse_variation("xacro.distal_length=50mm:60mm:2", model, what="--vary")
    message = str(info.value)
    assert message.startswith("--vary 'xacro.distal_length': ") and "\n" not in message
    assert message.endswith(
        "declares no xacro argument 'distal_length'; declared <xacro:arg> names: proximal_length"
    )
    with pytest.raises(InvalidArgumentError, match="units of different kinds"):
        parse_variation(f"xacro.{XACRO_ARG}=58mm:1rad:2", model)
    with pytest.raises(InvalidArgumentError, match="unit 'furlong'"):
        parse_variation(f"xacro.{XACRO_ARG}=58furlong:64mm:2", model)


def test_a_xacro_argument_is_expanded_by_the_checked_expander(xacro_hand: Path) -> None:
    from underact.sweeping import expand_design_xacro

    default = underact.load_hand(xacro_hand).description.urdf_xml
    assert expand_design_xacro(str(xacro_hand), {XACRO_ARG: 0.061}) == default
    shorter = expand_design_xacro(str(xacro_hand), {XACRO_ARG: 0.058})
    assert shorter != default
    alone = underact.load_hand(_xacro_pinch(xacro_hand.parent, "0.058"))
    assert shorter == alone.description.urdf_xml  # as if the file said so
    with pytest.raises(
        InvalidArgumentError,
        match="'nope' is not declared; declared <xacro:arg> names: proximal_length",
    ):
        expand_design_xacro(str(xacro_hand), {"nope": 0.01})


def test_xacro_argument_sweep_rows_equal_each_hand_expanded_alone(
    xacro_hand: Path, tmp_path: Path
) -> None:
    """A sweep over the proximal link length: each row is `report` + `map` of the hand whose
    xacro declares that length as its argument's default (expanded alone)."""
    out = tmp_path / "lengths.csv"
    vary = [f"xacro.{XACRO_ARG}=58mm:64mm:2"]
    result = sweep(xacro_hand, OBJECT, vary, workers=1, out=out, **FAST)
    assert result.computed == 2 and result.failed == 0
    areas = []
    for row in result.rows:
        assert row["error"] == "" and row["equilibrium_status"] == "converged"
        hand_alone = _xacro_pinch(tmp_path, repr(row[f"xacro.{XACRO_ARG}"]))
        for key, value in _metrics_alone(hand_alone).items():
            assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-15), key
        areas.append(row["workspace_area"])
    assert areas[0] != pytest.approx(areas[1], rel=1e-3)  # the length took effect
    rows, meta = read_rows(out)
    assert meta["units"][f"xacro.{XACRO_ARG}"] == "m" and len(rows) == 2
    assert len(meta["setup"]["xacro_sha256"]) == 64
    again = sweep(xacro_hand, OBJECT, vary, out=out, **FAST)  # resumed: nothing new
    assert (again.computed, again.skipped) == (0, 2)


def test_cli_unknown_xacro_argument_is_one_line(
    xacro_hand: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", str(xacro_hand), "--object", OBJECT, "--vary", "xacro.L2=1:2:2"]
    code, stdout, err = _cli([*argv, "--out", "o.csv"], capsys)
    assert code == 2 and stdout == "" and err.count("\n") == 1, err
    assert err.startswith("underact: error: --vary 'xacro.L2': ")
    assert "declared <xacro:arg> names: proximal_length" in err
    assert not (tmp_path / "o.csv").exists()


def test_a_xacro_argument_that_breaks_the_hand_is_its_rows_error(xacro_hand: Path) -> None:
    from underact.description import trusted_mesh_folders
    from underact.sweeping import SweepSetup, evaluate_design

    hand = underact.load_hand(xacro_hand)
    v = parse_variation(f"xacro.{XACRO_ARG}=1e9:1e9:1", hand)
    desc = hand.description
    setup = SweepSetup(
        "ihy-pinch-xacro", desc.urdf_xml, None, str(desc.urdf_path),
        tuple(map(str, trusted_mesh_folders(xacro_hand.parent))),
        {"kind": "cylinder", "radius": 0.0125, "length": 0.025}, None, None, 0.002,
        FAST["map_step"], FAST["alpha_range"], 100_000, None, (v,), xacro_file=str(xacro_hand),
    )  # fmt: skip
    row = evaluate_design(setup, (1e9,))
    assert row["error_type"] == "InvalidArgumentError" and "\n" not in row["error"]
    assert (
        row["error"].startswith("invalid hand: ") and "is the file in millimetres?" in row["error"]
    )


# ---------------------------------------------------------------------- angle inputs
SYNERGY = Path(__file__).parent / "data" / "description" / "synergy_pinch.urdf"


def test_a_squeeze_of_angle_inputs_is_an_angle() -> None:
    """synergy_pinch's one input is an angle: its squeeze varies in rad, a length is refused
    (and ihy-pinch's tendons refuse an angle)."""
    angles = underact.load_hand(SYNERGY)
    v = parse_variation("squeeze=0.01rad:2deg:3", angles)
    assert (v.dimension, v.unit, v.lo, v.hi) == ("angle", "rad", 0.01, pytest.approx(math.pi / 90))
    with pytest.raises(InvalidArgumentError) as info:
        parse_variation("squeeze=1mm:3mm:3", angles)
    assert "are angles (rad)" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(InvalidArgumentError, match=r"must lie in \(0, 0.1\) rad"):
        parse_variation("squeeze=0.01rad:0.2rad:3", angles)
    with pytest.raises(InvalidArgumentError, match="is not a length unit"):
        parse_variation("squeeze=0.01rad:0.02rad:3", underact.load_hand(HAND))


def test_an_angle_squeeze_design_is_the_report_at_that_squeeze() -> None:
    from underact.description import trusted_mesh_folders
    from underact.grasp import Grasp
    from underact.objects import ObjectShape
    from underact.report import build_report
    from underact.sweeping import SweepSetup, evaluate_design

    hand = underact.load_hand(SYNERGY)
    v = parse_variation("squeeze=0.02rad:0.02rad:1", hand)
    desc = hand.description
    obj = {"kind": "cylinder", "radius": 0.0125, "length": 0.025}
    setup = SweepSetup(
        desc.name, desc.urdf_xml, None, str(desc.urdf_path),
        tuple(map(str, trusted_mesh_folders(desc.urdf_path.parent))), obj, ("rolling",), None,
        0.002, FAST["map_step"], FAST["alpha_range"], 3, None, (v,), bodies="ignore",
    )  # fmt: skip
    row = evaluate_design(setup, (0.02,))
    assert "error" not in row or not row["error"], row.get("error")
    grasp = Grasp(hand, ObjectShape.from_dict(obj), "rolling", bodies="ignore")
    report = build_report(grasp, squeeze=0.02, rules=False)
    assert row["stable"] is True and report.stability.stable
    expected = min(f.normal for f in report.stability.forces)
    assert row["normal_force_min"] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--vary", "squeeze=1mm:2mm:2"], "are angles (rad); give the squeeze as angles"),
        (["--vary", "object.diameter=20mm:30mm:2", "--squeeze", "2mm"], "are angles (rad)"),
    ],
)
def test_cli_sweep_of_angle_inputs_refuses_a_length_squeeze(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    extra: list[str],
    says: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", str(SYNERGY), "--object", OBJECT, "--out", "o.csv", *extra]
    code, stdout, err = _cli(argv, capsys)
    assert code == 2 and stdout == ""
    assert says in err and err.count("\n") == 1, err
    assert not (tmp_path / "o.csv").exists()


def test_cli_sweep_of_angle_inputs_takes_its_map_bounds_in_rad(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    base = ["sweep", str(SYNERGY), "--object", OBJECT, "--out", "o.csv"]
    base += ["--vary", "squeeze=0.02rad:0.02rad:1"]
    code, _, err = _cli([*base, "--map-step", "0.5mm"], capsys)
    assert code == 2 and "--map-step '0.5mm'" in err and "are angles" in err, err
    code, _, err = _cli([*base, "--alpha-range", "-20mm,20mm"], capsys)
    assert code == 2 and "--alpha-range" in err and "are angles" in err, err
    code, _, err = _cli([*base, "--map-step", "0.02rad"], capsys)
    assert code == 2 and "--map-step '0.02rad'" in err and "less than 0.01" in err, err
