"""The subcommands of ``underact``: each reads its arguments, calls the API, prints."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from underact import registry
from underact.errors import InvalidArgumentError


def _console() -> Any:
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True, markup=True)


def _print_json(obj: object) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False, default=_json_default)
    sys.stdout.write("\n")


def _json_default(value: object) -> object:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _split(text: str | None, what: str) -> list[str] | None:
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise InvalidArgumentError(f"{what} {text!r}: empty item in the comma-separated list")
    return items


def _mm(value: float) -> str:
    return f"{value * 1e3:.4g} mm"


def _limit(value: float, unit: str) -> str:
    import math

    if not math.isfinite(value):
        return "—"
    return f"{value:.4g} rad" if unit == "angle" else _mm(value)


# ---------------------------------------------------------------------- hands
def hands(args: argparse.Namespace) -> int:
    """``underact hands``: one line per bundled hand."""
    from underact.hands import bundled_hands

    found = bundled_hands()
    if args.json:
        _print_json({n: {"file": str(h.path), "summary": h.summary} for n, h in found.items()})
        return 0
    width = max((len(n) for n in found), default=0)
    for name, hand in found.items():
        print(f"{name:<{width}}  {hand.summary}")
    return 0


# ---------------------------------------------------------------------- info
def _load(args: argparse.Namespace) -> Any:
    from underact.api import load_hand

    return load_hand(
        args.hand,
        annotations=args.annotations,
        allow_outside_includes=args.allow_outside_includes,
    )


def info(args: argparse.Namespace) -> int:
    """``underact info HAND``."""
    hand = _load(args)
    desc = hand.description
    data = _info_data(hand)
    if args.json:
        _print_json(data)
        return 0
    from rich.table import Table

    console = _console()
    console.print(f"[bold]{desc.name}[/bold]  {desc.urdf_path}")
    extra = f", annotations from {desc.annotation_path}" if desc.annotation_path else ""
    if not desc.annotated:
        extra += (
            " — no underact annotations: every joint directly actuated,"
            " a point pad on each leaf link"
        )
    console.print(
        f"{desc.motion} hand, {len(hand.joints)} movable joints, "
        f"{hand.n_theta} hand coordinates{extra}"
    )

    table = Table(title="Hand coordinates θ")
    for col in ("#", "coordinate", "unit", "lower", "upper"):
        table.add_column(col)
    lo, hi = hand.theta_limits()
    for i, (label, unit) in enumerate(zip(hand.theta_labels, hand.theta_units, strict=True)):
        table.add_row(
            str(i),
            label,
            "rad" if unit == "angle" else "m",
            _limit(lo[i], unit),
            _limit(hi[i], unit),
        )
    obj = (
        "x [m], y [m], ψ [rad]"
        if desc.motion == "planar"
        else "position [m] + orientation (tangent: x, y, z [m], rx, ry, rz [rad])"
    )
    table.caption = f"then the contact parameters (one per rolling pad, [m]) and the object: {obj}"
    console.print(table)

    table = Table(title="Joints")
    for col in ("joint", "URDF type", "model", "parent → child"):
        table.add_column(col)
    for j in hand.joints:
        table.add_row(
            j.urdf.name, j.urdf.type, j.model.describe(), f"{j.urdf.parent} → {j.urdf.child}"
        )
    console.print(table)

    table = Table(title="Tendons and actuators (α = tendon length)")
    for col in ("actuator", "route", "crosses"):
        table.add_column(col)
    for t in data["tendons"]:
        table.add_row(t["name"], t["route"], t["detail"])
    console.print(table)

    table = Table(title="Pads")
    for col in ("pad", "link", "shape", "length", "radius", "normal (link frame)"):
        table.add_column(col)
    for p in desc.pads:
        table.add_row(
            p.name,
            p.link,
            p.shape,
            _mm(p.length),
            _mm(p.radius),
            " ".join(f"{v:.3g}" for v in p.normal),
        )
    console.print(table)
    return 0


def _info_data(hand: Any) -> dict[str, Any]:
    desc = hand.description
    lo, hi = hand.theta_limits()
    tendons = []
    for t in desc.tendons:
        detail = registry.tendons.get(t.route)(t, hand).describe()
        tendons.append(
            {
                "name": t.name,
                "route": t.route,
                "detail": detail,
                "pulleys": [{"joint": p.joint, "radius": p.radius} for p in t.pulleys],
                "via_points": [{"link": v.link, "xyz": list(v.xyz)} for v in t.via_points],
                "joint": t.joint,
            }
        )
    return {
        "name": desc.name,
        "file": str(desc.urdf_path),
        "motion": desc.motion,
        "annotated": desc.annotated,
        "coordinates": [
            {
                "label": lab,
                "unit": "rad" if u == "angle" else "m",
                "lower": None if not abs(lo[i]) < float("inf") else float(lo[i]),
                "upper": None if not abs(hi[i]) < float("inf") else float(hi[i]),
            }
            for i, (lab, u) in enumerate(zip(hand.theta_labels, hand.theta_units, strict=True))
        ],
        "joints": [
            {
                "name": j.urdf.name,
                "type": j.urdf.type,
                "model": j.model.name,
                "params": {
                    k: (list(v) if isinstance(v, tuple) else v) for k, v in j.model.values.items()
                },
                "summary": j.model.describe(),
            }
            for j in hand.joints
        ],
        "tendons": tendons,
        "pads": [
            {
                "name": p.name,
                "link": p.link,
                "shape": p.shape,
                "xyz": list(p.xyz),
                "normal": list(p.normal),
                "tangent": list(p.tangent),
                "length": p.length,
                "width": p.width,
                "radius": p.radius,
            }
            for p in desc.pads
        ],
        "units": {"length": "m", "angle": "rad", "stiffness": "N·m/rad", "EI": "N·m²"},
    }


# ---------------------------------------------------------------------- mobility
def mobility(args: argparse.Namespace) -> int:
    """``underact mobility HAND --object SHAPE``."""
    from underact.analysis.mobility import mobility as count
    from underact.grasp import Grasp
    from underact.objects import parse_object

    obj = parse_object(args.object)
    hand = _load(args)
    contacts = _split(args.contact, "--contact") or [
        "rolling" if hand.motion == "planar" else "point"
    ]
    grasp = Grasp(hand, obj, contacts, pads=_split(args.pads, "--pads"))
    closure = grasp.close_contacts()
    result = count(grasp, closure.q, contacts_closed=closure.converged)
    pairs = [(c.pad.name, c.name) for c in grasp.contacts]
    if args.json:
        data = result.to_dict()
        data.update(
            {
                "hand": hand.description.name,
                "object": {"kind": obj.kind, "radius": obj.radius, "length": obj.length},
                "contacts": [{"pad": p, "type": t} for p, t in pairs],
                "limits_violated": list(closure.limits_violated),
                "units": {
                    "mobility": "DOF",
                    "contact_residual": "m (rad for angular rows)",
                    "object.radius": "m",
                },
            }
        )
        _print_json(data)
        return 0
    console = _console()
    console.print(
        f"[bold]{hand.description.name}[/bold] holding a {obj.kind} of diameter "
        f"{obj.diameter * 1e3:.4g} mm; contacts: " + ", ".join(f"{p} {t}" for p, t in pairs)
    )
    console.print(
        f"Grübler–Kutzbach mobility: hand {result.hand_dof} + object {result.object_dof} "
        f"− contacts {result.contact_dof_removed} − actuators {result.actuators} = "
        f"[bold]{result.grubler} DOF[/bold]"
    )
    extra = len(hand.internal_coordinates())
    console.print(
        f"Instantaneous mobility: n {len(result.coordinates)} − rank {result.rank} of "
        f"[Ω; A] ({result.rows} rows) = {result.instantaneous} DOF"
        + (
            f"; {result.instantaneous_nominal} DOF without the {extra} extra flexure modes"
            if extra
            else ""
        )
    )
    console.print(f"Degree of overconstraint: {result.overconstraint} rows")
    if result.internal_dof:
        console.print(
            "Internal DOF (elastic or eliminated by contacts): " + ", ".join(result.internal_dof)
        )
    console.print(
        f"Smallest singular value of [Ω; A]: {result.smallest_singular_value:.3g} "
        "(mixed units: m/rad, 1)"
    )
    verdict = (
        "manipulable: independent constraints and mobility ≥ 0"
        if result.overconstraint == 0 and result.grubler >= 0
        else "not manipulable as modelled: overconstrained"
    )
    console.print(f"Verdict: {verdict}")
    if not closure.converged:
        console.print(
            f"[yellow]warning:[/yellow] the pads could not all be brought onto the object "
            f"(contact residual {closure.residual:.3g} m); the instantaneous count is at the "
            "closest configuration found",
            style=None,
        )
    if closure.limits_violated:
        console.print(
            "[yellow]warning:[/yellow] outside joint/pad limits at the evaluated "
            "configuration: " + ", ".join(closure.limits_violated)
        )
    return 0


# ---------------------------------------------------------------------- report
def _quantities(text: str | None, dims: list[str], what: str) -> list[float] | None:
    from underact.units import parse_quantity

    if text is None:
        return None
    items = _split(text, what) or []
    if len(items) != len(dims):
        raise InvalidArgumentError(f"{what} {text!r}: {len(items)} values; expected {len(dims)}")
    return [parse_quantity(t, d, what=what) for t, d in zip(items, dims, strict=True)]


def report(args: argparse.Namespace) -> int:
    """``underact report HAND --object SHAPE``."""
    from underact.grasp import Grasp
    from underact.objects import parse_object
    from underact.report import build_report
    from underact.units import parse_quantity

    obj = parse_object(args.object)
    squeeze = parse_quantity(args.squeeze, "length", what="--squeeze")
    hand = _load(args)
    contacts = _split(args.contact, "--contact") or [
        "rolling" if hand.motion == "planar" else "point"
    ]
    grasp = Grasp(hand, obj, contacts, pads=_split(args.pads, "--pads"))
    delta = None
    if args.delta_alpha is not None:
        delta = _quantities(args.delta_alpha, ["length"] * len(grasp.tendons), "--delta-alpha")
    wrench = None
    if args.wrench is not None:
        dims = (
            ["force", "force", "torque"]
            if hand.motion == "planar"
            else ["force"] * 3 + ["torque"] * 3
        )
        wrench = _quantities(args.wrench, dims, "--wrench")
    rep = build_report(
        grasp, squeeze=squeeze, delta_alpha=delta, wrench=wrench, rules=not args.no_design_rules
    )
    data = rep.to_dict(args.units)
    if args.json:
        _print_json(data)
        return 0
    _print_report(data)
    return 0


def _fmt(value: float | None, unit: str = "", digits: int = 4) -> str:
    if value is None:
        return "—"
    text = f"{value:.{digits}g}"
    return f"{text} {unit}".rstrip()


def _print_report(d: dict[str, Any]) -> None:
    from rich.markup import escape
    from rich.table import Table

    console = _console()
    u = d["units"]
    L, F, Mo = u["length"], u["force"], u["moment"]
    eq = d["equilibrium"]
    console.print(
        f"[bold]{d['hand']}[/bold] holding a {d['object']['kind']} of radius "
        f"{_fmt(d['object']['radius'], L)}; contacts: "
        + ", ".join(f"{c['pad']} {c['type']}" for c in d["contacts"])
    )
    m = d["mobility"]
    console.print(
        f"Mobility: Grübler {m['grubler']} DOF, instantaneous {m['instantaneous']} DOF "
        f"({m['instantaneous_nominal']} DOF without extra flexure modes), overconstraint "
        f"{m['overconstraint']}, {m['actuators']} actuators"
    )
    ig = d["initial_grasp"]
    console.print(
        "Initial grasp: tendons at first contact "
        + ", ".join(_fmt(a, L) for a in ig["alpha_touch"])
        + f", squeezed by {_fmt(ig['squeeze'], L)}"
        + (
            "; then δα " + ", ".join(_fmt(a, L) for a in d["inputs"]["delta_alpha"])
            if any(d["inputs"]["delta_alpha"])
            else ""
        )
        + (
            "; wrench " + ", ".join(f"{k} {_fmt(v)}" for k, v in d["inputs"]["wrench"].items())
            if any(d["inputs"]["wrench"].values())
            else ""
        )
    )
    pose = eq["object_pose"]
    console.print(
        f"Equilibrium: {'converged' if eq['converged'] else 'NOT converged'} in "
        f"{eq['iterations']} SQP iterations (stationarity {eq['stationarity']:.2g}, "
        f"constraint violation {eq['constraint_violation']:.2g}); object at "
        + ", ".join(
            f"{k} {_fmt(v, L if k in 'xyz' else ('rad' if k == 'psi' else ''))}"
            for k, v in pose.items()
        )
        + (f"; active limits: {', '.join(eq['active_limits'])}" if eq["active_limits"] else "")
    )
    table = Table(title="Forces")
    for col in ("contact", "normal", "shear", "moment"):
        table.add_column(col)
    for c in d["forces"]["contacts"]:
        table.add_row(
            c["pad"],
            _fmt(c["normal"], F),
            ", ".join(_fmt(s, F) for s in c["shear"]),
            _fmt(c["moment"], Mo),
        )
    console.print(table)
    console.print(
        "Tendon tensions: "
        + ", ".join(f"{t['name']} {_fmt(t['tension'], F)}" for t in d["forces"]["tendons"])
    )
    st = d["stability"]
    table = Table(title=f"Stability: {'STABLE' if st['stable'] else 'NOT stable'}")
    for col in ("condition", "holds", "margin", "detail"):
        table.add_column(col)
    for c in st["conditions"]:
        table.add_row(
            c["name"],
            "yes" if c["satisfied"] else "NO",
            escape(f"{c['margin']:.4g} {c['unit']}"),
            escape(c["detail"]),
        )
    console.print(table)
    console.print(
        f"Friction cost f (eq. 21): {_fmt(d['friction_cost'])} (friction coefficient needed)"
    )
    fc = d["finger_clearance"]
    if fc is not None:
        line = f"Finger clearance: {_fmt(fc['distance'], L)} ({escape(fc['pair'])})"
        if fc["interpenetrating"]:
            line = (
                "[yellow]warning:[/yellow] the fingers interpenetrate: "
                f"{_fmt(-fc['distance'], L)} of overlap ({escape(fc['pair'])}); nothing in the "
                "mechanics stops one finger passing through another"
            )
        console.print(line)
    if d["sensitivity"] is None:
        console.print(f"[yellow]{escape(d['sensitivity_refused'])}[/yellow]")
    else:
        for key, title in (
            ("compliance", "Compliance C"),
            ("mobility", "Mobility M"),
            ("contact_stiffness", "Contact-force sensitivity K_λ"),
        ):
            console.print(_matrix_table(d["sensitivity"][key], title))
    r = d["design_rules"]
    if r is not None:
        console.print(
            "Design rules: elastic restoration "
            f"{'passes' if r['elastic_restoration']['passes'] else 'FAILS'} "
            f"(smallest eigenvalue {r['elastic_restoration']['smallest_eigenvalue']:.4g}); "
            f"passive normal force {'passes' if r['passive_normal_force']['passes'] else 'FAILS'} ("
            + ", ".join(_fmt(n, F) for n in r["passive_normal_force"]["normal_forces"])
            + ")"
        )
        for c in r["instant_centres"]:
            where = (
                "at infinity"
                if c["centre"] is None
                else "(" + ", ".join(_fmt(v, L) for v in c["centre"]) + ")"
            )
            console.print(
                f"  {c['pad']}: instant centre {where}, "
                f"{_fmt(c['distance_to_force_line'], L)} from the "
                f"force line, force at {_fmt(c['angle'] * 180 / 3.141592653589793, 'deg', 3)} to it"
                + (
                    " — [red]points at the centre: buckling-prone[/red]"
                    if c["points_at_centre"]
                    else ""
                )
            )
        b = r["buckling"]
        console.print(
            "  squeeze continuation: "
            + (
                f"grasp lost {_fmt(b['squeeze'], L)} past the initial squeeze "
                f"({escape(b['reason'])})"
                if b["squeeze"] is not None
                else f"stable up to {_fmt(b['max_squeeze'], L)} more"
            )
        )


def _matrix_table(m: dict[str, Any], title: str) -> Any:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=title)
    table.add_column("")
    for col, unit in zip(m["cols"], m["col_units"], strict=True):
        table.add_column(escape(f"per {col} [{unit}]"), justify="right")
    for row, unit, values in zip(m["rows"], m["row_units"], m["matrix"], strict=True):
        table.add_row(escape(f"{row} [{unit}]"), *(f"{v:.4g}" for v in values))
    return table
