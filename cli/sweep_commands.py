"""``underact sweep``: a design study on Dask, one row per design."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from underact.cli._common import (
    FIGURES,
    check_output,
    console,
    input_range,
    literal,
    print_json,
    split,
    squeeze_text,
    step_text,
    tendon_input,
    unchecked_bodies,
)
from underact.errors import InvalidArgumentError


def sweep(args: argparse.Namespace) -> int:
    """``underact sweep``."""
    from underact.sweeping import SweepFileError

    try:
        return _sweep(args)
    except SweepFileError as exc:
        raise InvalidArgumentError(f"--out: {exc}") from None


def _sweep(args: argparse.Namespace) -> int:
    from underact.grasping import MAX_SQUEEZE
    from underact.objects import parse_object
    from underact.sweeping import check_plot, parse_variation, plot_sweep, sweep

    if getattr(args, "mimic", None) is not None:  # the designs are rebuilt from the hand's text
        raise InvalidArgumentError(
            "--mimic: a sweep takes the mimic mode from the hand's annotations; write "
            '<underact:hand mimic="..."/> in them instead'
        )
    if args.max_nodes < 1:
        raise InvalidArgumentError(f"--max-nodes {args.max_nodes}: must be ≥ 1")
    if args.seed is not None and args.samples is None:
        raise InvalidArgumentError("--seed draws a Latin hypercube: give --samples N too")
    if args.workers is not None and args.scheduler is not None:
        raise InvalidArgumentError(
            "--workers and --scheduler: give one (a local or an existing cluster)"
        )
    check_output(args.out, "--out", (".parquet", ".csv"))
    check_output(args.plot, "--plot", FIGURES)
    axes = split(args.plot_axes, "--plot-axes", unique=True)
    if (args.plot_axes or args.plot_metric) and not args.plot:
        raise InvalidArgumentError("--plot-metric and --plot-axes need --plot FILE")
    obj = parse_object(args.object)
    from underact.cli._common import load_hand

    hand = load_hand(args)
    from underact.grasp import Grasp

    inputs = Grasp(hand, obj, bodies="ignore")  # its inputs: the unit of --squeeze, --map-step
    squeeze = tendon_input(
        squeeze_text(args.squeeze, inputs), "--squeeze", inputs, largest=MAX_SQUEEZE
    )
    map_step = tendon_input(
        step_text(args.map_step, inputs, "0.5mm", "0.01rad"),
        "--map-step",
        inputs,
        largest=0.01 + 1e-12,
    )
    lo, hi = input_range(args.alpha_range, inputs)
    sampled = args.samples is not None
    variations = [
        parse_variation(
            v,
            hand,
            sampled=sampled,
            what="--vary",
            allow_outside_includes=args.allow_outside_includes,
        )
        for v in args.vary
    ]
    if args.plot:
        check_plot(variations, args.plot_metric or "workspace_area", axes)
    _require_dask()
    update, close = _progress()
    try:
        result = sweep(
            hand,
            obj,
            variations,
            samples=args.samples,
            seed=args.seed or 0,
            contacts=split(args.contact, "--contact"),
            pads=split(args.pads, "--pads", unique=True),
            bodies=args.bodies,
            squeeze=squeeze,
            map_step=map_step,
            alpha_range=(lo, hi),
            max_nodes=args.max_nodes,
            max_friction=args.max_friction,
            workers=args.workers,
            scheduler=args.scheduler,
            out=args.out,
            progress=update,
            allow_outside_includes=args.allow_outside_includes,
        )
    except KeyboardInterrupt:
        close()
        print(
            f"underact: interrupted; the designs finished are in {args.out} (run the same "
            "command again to resume)",
            file=sys.stderr,
        )
        return 130
    finally:
        close()
    if args.plot:
        plot_sweep(result, args.plot, metric=args.plot_metric or "workspace_area", axes=axes)
    summary = result.summary()
    # the base hand's bodies without collision geometry (a variation changes sizes, not which
    # links carry geometry): their collisions are not checked in any design
    unchecked = list(hand.body_coverage.unchecked) if args.bodies != "ignore" else []
    if args.json:
        summary.update({"out": args.out, "plot": args.plot, "unchecked_bodies": unchecked})
        print_json(_json_safe(summary))
        return 0
    _print_summary(result, summary, args)
    if unchecked:
        console().print(
            "[yellow]not checked for collisions:[/yellow] "
            + (
                (
                    "the hand's collision geometry could not be loaded"
                    if hand.body_coverage.unreadable
                    else "the hand has no collision geometry"
                )
                + ", so 'physically possible' counts only the pads"
                if not hand.body_coverage.any_checked
                else unchecked_bodies(unchecked)
            )
        )
    return 0


def _require_dask() -> None:
    """Refuse before any work when Dask or pyarrow is missing."""
    from importlib.util import find_spec

    from underact.sweeping import SweepDependencyError

    missing = [m for m in ("distributed", "pyarrow") if find_spec(m) is None]
    if missing:
        raise SweepDependencyError(
            f"underact sweep needs {' and '.join(missing)}, not installed: "
            "pip install 'underact[sweep]'"
        )


def _progress() -> tuple[Any, Any]:
    """A rich progress bar on a terminal (``None`` otherwise) and its closer."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    bar = Progress(
        TextColumn("designs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        transient=True,
    )
    task = bar.add_task("designs", total=None, status="starting the cluster")
    bar.start()
    stopped = False

    def update(p: Any) -> None:
        bar.update(
            task,
            total=p.total,
            completed=p.done,
            status=f"{p.failed} failed, {p.rate:.3g} designs/s"
            + (f", {p.skipped} already done" if p.skipped else ""),
        )

    def close() -> None:
        nonlocal stopped
        if not stopped:
            bar.stop()
            stopped = True

    return update, close


def _json_safe(value: Any) -> Any:
    """NaN and infinities (not JSON) as ``None``."""
    import math

    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def _quantity(value: Any, unit: str) -> str:
    """A value with its unit, lengths in mm, areas in mm², stiffnesses in mN·m/rad."""
    if value is None:
        return "—"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return literal(value)
    scaled = {"m": (1e3, "mm"), "m²": (1e6, "mm²"), "N·m/rad": (1e3, "mN·m/rad")}
    factor, shown = scaled.get(unit, (1.0, unit))
    shown = "" if shown in ("1", "count") else shown
    return f"{value * factor:.4g} {shown}".rstrip()


def _print_summary(result: Any, summary: dict[str, Any], args: argparse.Namespace) -> None:
    out = console()
    rate = summary["designs_per_second"]
    workers = summary["workers"]
    speed = (
        f" ({rate:.3g} designs/s on {workers} worker{'' if workers == 1 else 's'})" if rate else ""
    )
    out.print(
        f"[bold]{literal(result.meta['setup']['hand'])}[/bold]: {summary['designs']} designs — "
        f"{summary['computed']} computed, {summary['skipped']} already in the file, "
        f"{summary['failed_total']} with an error — in {summary['seconds']:.3g} s{speed}"
    )
    best = summary["best"]
    if best is not None:
        params = [v["address"] for v in result.meta["variations"]]
        design = ", ".join(f"{literal(p)} = {_quantity(best[p], result.units[p])}" for p in params)
        out.print(
            f"largest workspace: {_quantity(best.get('workspace_area'), 'm²')} "
            f"({best.get('nodes_stable')} stable nodes, {best.get('nodes_possible')} physically "
            f"possible) at {design}"
        )
    errors = [r["error"] for r in result.rows if r.get("error")]
    if errors:
        out.print(f"first error: {literal(errors[0])}")
    out.print(f"wrote sweep {literal(args.out)}")
    if args.plot:
        out.print(f"wrote figure {literal(args.plot)}")
