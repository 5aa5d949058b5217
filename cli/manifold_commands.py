"""``underact map | follow | plot | view``: the reachable manifold and its pictures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from underact.bodies import TOUCHING_MODES
from underact.cli._common import (
    FIGURES,
    MAX_TRAVEL,
    check_output,
    console,
    input_dimension,
    input_range,
    literal,
    print_json,
    printable,
    squeeze_text,
    step_text,
    tendon_input,
    unchecked_bodies,
)
from underact.cli.commands import grasp_from_args
from underact.errors import InvalidArgumentError
from underact.manifold import MAX_FOLLOW_STEPS


def _initial(args: argparse.Namespace, grasp: Any = None) -> tuple[Any, Any]:
    """The grasp (built from ``args`` unless given) and its initial equilibrium (raises if the
    initial grasp is not found)."""
    from underact.grasping import MAX_SQUEEZE, initial_grasp

    grasp = grasp if grasp is not None else grasp_from_args(args)
    squeeze = tendon_input(
        squeeze_text(args.squeeze, grasp), "--squeeze", grasp, largest=MAX_SQUEEZE
    )
    return grasp, initial_grasp(grasp, squeeze=squeeze).equilibrium


def _path(text: str, grasp: Any, parse_path: Any) -> Any:
    """``--path`` waypoints in SI: mm unless suffixed for tendons (:func:`parse_path`), rad
    unless suffixed (``1deg``) for a hand whose inputs are angles."""
    if input_dimension(grasp) != "angle":
        return parse_path(text, len(grasp.tendons))
    from underact.units import parse_quantity

    points = []
    for k, item in enumerate(text.split(";")):
        values = [v.strip() for v in item.split(",")]
        if len(values) != len(grasp.tendons) or not all(values):
            raise InvalidArgumentError(
                f"--path {text!r}: waypoint {k + 1} ({item.strip()!r}) needs "
                f"{len(grasp.tendons)} comma-separated input offsets (rad)"
            )
        points.append([parse_quantity(v, "angle", what="--path") for v in values])
    return np.array(points, dtype=float)


def _in_unit(value: float, grasp: Any) -> str:
    """An input value [m or rad] printed in mm, or in rad for angle inputs."""
    if input_dimension(grasp) == "angle":
        return f"{value:.4g} rad"
    return f"{value * 1e3:.4g} mm"


def _progress(what: str) -> tuple[Any, Any]:
    """A rich progress bar on a terminal (``None`` otherwise) and its closer.

    The callback takes ``(done, pending)``: nodes visited and queued for a map, steps taken
    and the path's total for a path.
    """
    if not sys.stderr.isatty():
        return None, lambda: None
    from rich.progress import Progress

    bar = Progress(transient=True)
    task = bar.add_task(what, total=None)
    bar.start()

    def update(done: int, pending: int) -> None:
        bar.update(task, completed=done, description=f"{what}: {done} done, {pending} queued")

    return update, bar.stop


def map(args: argparse.Namespace) -> int:
    """``underact map``."""
    from underact.manifold import map_manifold

    if args.max_nodes < 1:
        raise InvalidArgumentError(f"--max-nodes {args.max_nodes}: must be ≥ 1")
    check_output(args.out, "--out", (".npz",))
    check_output(args.csv, "--csv", (".csv",))
    check_output(args.plot, "--plot", FIGURES)
    grasp = grasp_from_args(args)
    lo, hi = input_range(args.alpha_range, grasp)
    step_given = step_text(args.step, grasp, "0.25mm", "0.01rad")
    step = tendon_input(step_given, "--step", grasp, largest=hi - lo)
    grasp, root = _initial(args, grasp)
    update, close = _progress("mapping")
    try:
        reachable = map_manifold(
            grasp,
            root,
            step=step,
            max_friction=args.max_friction,
            alpha_range=(lo, hi),
            max_nodes=args.max_nodes,
            progress=update,
        )
    finally:
        close()
    if args.out:
        reachable.save(args.out)
    if args.csv:
        reachable.to_csv(args.csv)
    if args.plot:
        from underact.viz.figures import plot_map

        plot_map(reachable, args.plot)
    summary = reachable.summary()
    coverage = grasp.hand.body_coverage
    if args.json:
        summary.update({"hand": grasp.hand.description.name, "out": args.out, "plot": args.plot})
        summary["unchecked_bodies"] = list(coverage.unchecked)
        print_json(summary)
        return 0
    out = console()
    n = summary["nodes"]
    out.print(
        f"[bold]{literal(grasp.hand.description.name)}[/bold] with a {grasp.obj.kind} of diameter "
        f"{grasp.obj.diameter * 1e3:.4g} mm: {n['stable']} stable grasps of {n['visited']} grid "
        f"nodes (step {_in_unit(step, grasp)}) in {summary['seconds']:.3g} s "
        f"({summary['nodes_per_second'] or 0:.4g} nodes/s)"
    )
    if summary["root_rejected"] == "limit" and root.active_limits:
        # report counts a grasp on its stops as stable (its limits are constraint rows, met);
        # the map keeps grasps off their limits: say which limit, not "a condition fails"
        out.print(
            "[yellow]the initial grasp rests on a limit[/yellow] "
            f"({literal(', '.join(root.active_limits.labels))}): the map keeps only grasps "
            "off their limits (there a coordinate stops following the inputs), so it has "
            "nowhere to start; a smaller --squeeze may start it off the limit (`underact "
            "report` counts a grasp on its limits as stable and lists them under 'within "
            "limits')"
        )
    elif summary["root_rejected"]:
        out.print(
            f"[yellow]the initial grasp itself is not a stable grasp[/yellow] "
            f"({literal(summary['root_rejected'])}): the map has nowhere to start; "
            "`underact report` with the same arguments shows which condition fails"
        )
    if not summary["complete"]:
        out.print(
            f"[yellow]incomplete:[/yellow] stopped at --max-nodes {args.max_nodes}; nodes the "
            "search would visit next are left out (a larger --max-nodes maps them)"
        )
    if n["rejected"]:
        out.print("rejected: " + ", ".join(f"{r} {c}" for r, c in n["rejected"].items()))
    if summary["bodies"] in TOUCHING_MODES and not coverage.any_checked:
        out.print(
            "[yellow]body contacts not checked:[/yellow] "
            + (
                "the hand's collision geometry could not be loaded "
                f"({literal(coverage.unreadable)})"
                if coverage.unreadable
                else "the hand has no collision geometry (box, cylinder, sphere, capsule or mesh)"
            )
            + ", so its stable grasps are the pads' only "
            "(fingers may pass through each other); add a <collision> to each link "
            "(docs/hand-format.md)"
        )
    elif summary["bodies"] in TOUCHING_MODES:
        out.print(
            f"body contacts: {n['with_body_contacts']} of the stable grasps hold one or more "
            "(a finger on a finger, the palm or the object off its pads)"
            + (
                f"; not checked for {unchecked_bodies(coverage.unchecked)}"
                if coverage.unchecked
                else ""
            )
        )
    elif n["fingers_interpenetrating"]:
        out.print(
            f"[yellow]warning:[/yellow] {n['fingers_interpenetrating']} stable grasps have "
            "interpenetrating fingers (--bodies ignore)"
        )
    for name, ext in summary["extents"].items():
        unit, scale = ("rad", 1.0) if name in ("psi", "rotation") else ("mm", 1e3)
        out.print(
            f"  {name}: {ext['min'] * scale:.4g} … {ext['max'] * scale:.4g} {unit} "
            f"(range {(ext['max'] - ext['min']) * scale:.4g} {unit})"
        )
    if summary["area"]:
        out.print(f"  area of the x–y projection: {summary['area'] * 1e6:.4g} mm²")
    fc = summary["friction_cost"]
    if fc["min"] is not None:
        out.print(f"  friction coefficient needed: {fc['min']:.3g} … {fc['max']:.3g}")
    for label, value in (("map", args.out), ("CSV", args.csv), ("figure", args.plot)):
        if value:
            out.print(f"wrote {label} {literal(value)}")
    return 0


def follow(args: argparse.Namespace) -> int:
    """``underact follow``."""
    from underact.grasping import MAX_SQUEEZE, initial_grasp
    from underact.manifold import ReachableMap, parse_path, path_steps
    from underact.manifold import follow as follow_path

    check_output(args.plot, "--plot", FIGURES)
    if args.plot is not None and args.map is None:
        raise InvalidArgumentError("--plot needs --map MAPFILE (the map to draw the path on)")
    reachable = ReachableMap.load(args.map) if args.plot else None
    grasp = grasp_from_args(args)
    squeeze = tendon_input(
        squeeze_text(args.squeeze, grasp), "--squeeze", grasp, largest=MAX_SQUEEZE
    )
    step_given = step_text(args.step, grasp, "0.1mm", "0.005rad")
    step = tendon_input(step_given, "--step", grasp, largest=MAX_TRAVEL)
    waypoints = _path(args.path, grasp, parse_path)
    total = sum(path_steps(np.vstack([np.zeros(len(grasp.tendons)), waypoints]), step))
    if total > MAX_FOLLOW_STEPS:
        raise InvalidArgumentError(
            f"--step {args.step!r}: the path would take {total:,} continuation steps; at most "
            f"{MAX_FOLLOW_STEPS:,} are taken: give a larger --step"
        )
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    update, close = _progress("following the path")
    try:
        tr = follow_path(
            grasp, root, waypoints, step=step, max_friction=args.max_friction, progress=update
        )
    finally:
        close()
    pose = tr.object_pose()
    if reachable is not None:
        from underact.viz.figures import plot_path

        plot_path(reachable, tr, args.plot, grasp=grasp)
    if args.json:
        print_json(
            {
                "alpha": tr.alpha.tolist(),
                "object_pose": pose.tolist(),
                "friction_cost": tr.friction.tolist(),
                "segment": tr.segment.tolist(),
                "lost": tr.lost or None,
                "lost_at": None if tr.lost_at is None else tr.lost_at.tolist(),
                "body_events": [
                    {"sample": i, "event": e, "pair": pair} for i, e, pair in tr.body_events
                ],
                "units": {
                    "alpha": "rad" if input_dimension(grasp) == "angle" else "m",
                    "object_pose": "m, m, rad (planar)",
                },
            }
        )
        return 0
    out = console()
    from rich.table import Table

    table = Table(title=f"{literal(grasp.hand.description.name)}: object along the tendon path")
    angle = input_dimension(grasp) == "angle"
    cols = (
        ["δα [rad]" if angle else "δα [mm]"]
        + (
            ["x [mm]", "y [mm]", "ψ [rad]"]
            if grasp.hand.motion == "planar"
            else ["x [mm]", "y [mm]", "z [mm]"]
        )
        + ["f"]
    )
    for c in cols:
        table.add_column(literal(c), justify="right")
    alpha0 = tr.alpha[0]
    marks = sorted({0, len(tr.alpha) - 1, *[int(i) for i in _segment_ends(tr.segment)]})
    for i in marks:
        da = ", ".join(f"{v * (1.0 if angle else 1e3):.3g}" for v in tr.alpha[i] - alpha0)
        p = pose[i]
        vals = [p[0] * 1e3, p[1] * 1e3, p[2] if grasp.hand.motion == "planar" else p[2] * 1e3]
        table.add_row(da, *(f"{v:.4g}" for v in vals), f"{tr.friction[i]:.3g}")
    out.print(table)
    for i, event, pair in tr.body_events:
        out.print(
            f"body contact {literal(pair)} {event} at δα = "
            + ", ".join(f"{v * 1e3:.4g} mm" for v in (tr.alpha[i] - alpha0))
        )
    if tr.lost:
        out.print(
            f"grasp lost ({tr.lost}) at δα = "
            + ", ".join(_in_unit(v, grasp) for v in (tr.lost_at - alpha0))
        )
    else:
        out.print("path followed to its end without losing the grasp")
    return 0


def _segment_ends(segment: Any) -> list[int]:
    """Indices of the last sample on each segment (the waypoints reached)."""
    return [i - 1 for i in range(1, len(segment)) if segment[i] != segment[i - 1]]


def plot(args: argparse.Namespace) -> int:
    """``underact plot MAPFILE``."""
    from underact.manifold import ReachableMap
    from underact.viz.figures import plot_map

    out = args.out or str(Path(args.mapfile).with_suffix(".png"))
    check_output(out, "--out", FIGURES)
    written = plot_map(ReachableMap.load(args.mapfile), out)
    print(f"wrote {printable(written)}")
    return 0


def view(args: argparse.Namespace) -> int:
    """``underact view HAND|MAPFILE``."""

    from underact.manifold import ReachableMap, parse_path
    from underact.manifold import follow as follow_path

    check_output(args.html, "--html", (".html",))
    if args.target.endswith(".npz"):
        from underact.viz.meshcat_view import map_configurations

        reachable = ReachableMap.load(args.target)
        grasp = reachable.grasp()
        dropped = grasp.hand.description.dropped_geometry
        if dropped:
            more = f" and {len(dropped) - 1} more" if len(dropped) > 1 else ""
            print(
                f"underact: note: meshes outside the trusted folders are not drawn: "
                f"{dropped[0]}{more}",
                file=sys.stderr,
            )
        qs = list(map_configurations(reachable))
    else:
        if args.object is None:
            raise InvalidArgumentError("view HAND needs --object SHAPE (or give a .npz map)")
        args.hand = args.target
        args.max_friction = None
        grasp, root = _initial(args)
        reachable = None
        qs = [root.q]
        if args.path:
            tr = follow_path(grasp, root, parse_path(args.path, len(grasp.tendons)))
            qs = list(tr.q)
    from underact.viz import meshcat_view

    if args.html:
        written = meshcat_view.write_static_html(grasp, qs, args.html, reachable=reachable)
        print(f"wrote {printable(written)}")
        return 0
    with meshcat_view.serve(grasp, qs, reachable=reachable) as url:
        print(f"meshcat view at {url} (Ctrl-C to stop)", flush=True)
        try:
            import time

            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0
