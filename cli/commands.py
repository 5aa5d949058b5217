"""The subcommands of ``underact``: each reads its arguments, calls the API, prints."""

from __future__ import annotations

import argparse
from typing import Any

from underact import registry
from underact.cli._common import (
    console,
    limit,
    literal,
    load_hand,
    mm,
    print_json,
    split,
    squeeze_text,
    tendon_input,
    tendon_inputs,
)
from underact.errors import InvalidArgumentError

#: Exit status of ``report`` when the equilibrium was not found (the report says why).
NO_EQUILIBRIUM = 1


# ---------------------------------------------------------------------- hands
def hands(args: argparse.Namespace) -> int:
    """``underact hands``: one line per bundled hand."""
    from underact.hands import bundled_hands

    found = bundled_hands()
    if args.json:
        print_json({n: {"file": str(h.path), "summary": h.summary} for n, h in found.items()})
        return 0
    width = max((len(n) for n in found), default=0)
    for name, hand in found.items():
        print(f"{name:<{width}}  {hand.summary}")
    return 0


# ---------------------------------------------------------------------- info
def info(args: argparse.Namespace) -> int:
    """``underact info HAND``."""
    hand = load_hand(args)
    desc = hand.description
    data = _info_data(hand)
    if args.json:
        print_json(data)
        return 0
    from rich.markup import escape
    from rich.table import Table

    out = console()
    out.print(f"[bold]{literal(desc.name)}[/bold]  {literal(desc.urdf_path)}")
    extra = f", annotations from {literal(desc.annotation_path)}" if desc.annotation_path else ""
    if not desc.annotated:
        extra += (
            " — no underact annotations: every joint directly actuated,"
            " a point pad on each leaf link"
        )
    out.print(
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
            literal(label),
            "rad" if unit == "angle" else "m",
            limit(lo[i], unit),
            limit(hi[i], unit),
        )
    obj = (
        "x [m], y [m], ψ [rad]"
        if desc.motion == "planar"
        else "position [m] + orientation (tangent: x, y, z [m], rx, ry, rz [rad])"
    )
    # our own caption: its brackets are units, not markup
    table.caption = escape(
        f"then the contact parameters (one per rolling pad, [m]) and the object: {obj}"
    )
    out.print(table)

    table = Table(title="Joints")
    for col in ("joint", "URDF type", "model", "parent → child"):
        table.add_column(col)
    for j in hand.joints:
        table.add_row(
            literal(j.urdf.name),
            literal(j.urdf.type),
            literal(j.model.describe()),
            f"{literal(j.urdf.parent)} → {literal(j.urdf.child)}",
        )
    out.print(table)

    table = Table(title="Tendons and actuators (α = tendon length, or the input's angle)")
    for col in ("actuator", "route", "α unit", "crosses"):
        table.add_column(col)
    for t in data["tendons"]:
        table.add_row(
            literal(t["name"]), literal(t["route"]), literal(t["unit"]), literal(t["detail"])
        )
    out.print(table)

    if desc.couplings:
        how = (
            "each a constraint row"
            if desc.mimic == "rigid"
            else "synergy: one elastic input per leader"
        )
        table = Table(title=f"Couplings (q_follower = multiplier·q_leader + offset; {how})")
        for col in ("follower", "leader", "multiplier", "offset", "source"):
            table.add_column(col)
        for c in data["couplings"]:
            table.add_row(
                literal(c["follower"]),
                literal(c["leader"]),
                f"{c['multiplier']:.4g}",
                f"{c['offset']:.4g}",
                literal(c["source"].rsplit("/", 1)[-1]),
            )
        out.print(table)
    if desc.loops:
        table = Table(title="Loop closures (a point of link_a on a point of link_b)")
        for col in ("loop", "kind", "link_a", "point a", "link_b", "point b", "rows"):
            table.add_column(col)
        for lp in data["loops"]:
            table.add_row(
                literal(lp["name"]),
                literal(lp["kind"]),
                literal(lp["link_a"]),
                " ".join(mm(v) for v in lp["xyz_a"]),
                literal(lp["link_b"]),
                " ".join(mm(v) for v in lp["xyz_b"]),
                str(lp["rows"]),
            )
        out.print(table)
    if desc.base is not None:
        out.print(
            f"Cut at base {literal(desc.base)}: {len(desc.left_out)} joints of the robot held "
            "at neutral and left out"
            + (f" ({literal(', '.join(desc.left_out))})" if desc.left_out else "")
        )

    table = Table(title="Pads")
    for col in ("pad", "link", "shape", "length", "radius", "normal (link frame)"):
        table.add_column(col)
    for p in desc.pads:
        table.add_row(
            literal(p.name),
            literal(p.link),
            literal(p.shape),
            mm(p.length),
            mm(p.radius),
            " ".join(f"{v:.3g}" for v in p.normal),
        )
    out.print(table)
    b = data["bodies"]
    if b is not None:
        out.print(
            f"Body pairs that can touch: {len(b['pairs'])} (kept apart in every equilibrium "
            "unless --bodies ignore)"
        )
        for e in b["excluded"]:
            out.print(f"  left out: {literal(e['a'])} – {literal(e['b'])} ({literal(e['reason'])})")
    return 0


def _body_pairs(hand: Any) -> dict[str, Any] | None:
    """The hand's body pairs that can touch and those left out (the object's pairs depend on
    the grasp: not listed); ``None`` without collision geometry or pads."""
    from underact.errors import UnderactError
    from underact.grasp import Grasp
    from underact.objects import ObjectShape

    try:
        bodies = Grasp(hand, ObjectShape("sphere", 0.005, 0.0)).bodies
    except UnderactError:
        return None
    if bodies is None:
        return None
    return {
        "pairs": [p.label for p in bodies.pairs if p.kind == "hand"],
        "excluded": [
            {"a": e.a, "b": e.b, "reason": e.reason}
            for e in bodies.excluded
            if "underact_object" not in (e.a, e.b)
        ],
    }


def _loop_rows(kind: str, motion: str) -> int:
    """Constraint rows of a loop closure (as :class:`underact.closures.HandClosures` counts)."""
    if motion == "planar":
        return 3 if kind == "weld" else 2
    return {"hinge": 5, "weld": 6}.get(kind, 3)


def _info_data(hand: Any) -> dict[str, Any]:
    desc = hand.description
    lo, hi = hand.theta_limits()
    tendons = []
    for t in desc.tendons:
        detail = registry.tendons.get(t.route)(t, hand).describe()
        route = registry.tendons.get(t.route)(t, hand)
        tendons.append(
            {
                "name": t.name,
                "route": t.route,
                "unit": "m" if route.unit() == "length" else "rad",
                "detail": detail,
                "pulleys": [{"joint": p.joint, "radius": p.radius} for p in t.pulleys],
                "via_points": [{"link": v.link, "xyz": list(v.xyz)} for v in t.via_points],
                "joint": t.joint,
            }
        )
    return {
        "name": desc.name,
        "file": str(desc.urdf_path),
        "bodies": _body_pairs(hand),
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
        "mimic": desc.mimic,
        "base": desc.base,
        "left_out": list(desc.left_out),
        "couplings": [
            {
                "follower": c.follower,
                "leader": c.leader,
                "multiplier": c.multiplier,
                "offset": c.offset,
                "imposed_as": "row" if desc.mimic == "rigid" else "synergy",
                "source": str(c.source),
            }
            for c in desc.couplings
        ],
        "loops": [
            {
                "name": lp.name,
                "kind": lp.kind,
                "link_a": lp.link_a,
                "xyz_a": list(lp.xyz_a),
                "link_b": lp.link_b,
                "xyz_b": list(lp.xyz_b),
                "rows": _loop_rows(lp.kind, desc.motion),
                "source": str(lp.source),
            }
            for lp in desc.loops
        ],
        "units": {"length": "m", "angle": "rad", "stiffness": "N·m/rad", "EI": "N·m²"},
    }


# ---------------------------------------------------------------------- mobility
def grasp_from_args(args: argparse.Namespace) -> Any:
    """The grasp named by ``HAND``, ``--object``, ``--contact`` and ``--pads``."""
    from underact.grasp import Grasp
    from underact.objects import parse_object

    obj = parse_object(args.object)
    hand = load_hand(args)
    return Grasp(
        hand,
        obj,
        split(args.contact, "--contact"),
        pads=split(args.pads, "--pads", unique=True),
        bodies=getattr(args, "bodies", "contact"),
    )


def _closure_line(entry: dict[str, Any]) -> str:
    """One coupling or loop of :attr:`MobilityCount.couplings`, in words."""
    if entry["kind"] == "coupling":
        offset = f" {entry['offset']:+.4g}" if entry["offset"] else ""
        return (
            f"coupling {entry['follower']} = {entry['multiplier']:.4g}·{entry['leader']}{offset} "
            f"(1 row, {entry['source']})"
        )
    return (
        f"loop {entry['name']}: a point of {entry['link_a']} on a point of {entry['link_b']} "
        f"({entry['rows']} rows, {entry['source']})"
    )


def mobility(args: argparse.Namespace) -> int:
    """``underact mobility HAND --object SHAPE``."""
    from underact.analysis.mobility import mobility as count

    grasp = grasp_from_args(args)
    hand, obj = grasp.hand, grasp.obj
    closure = grasp.close_contacts()
    result = count(grasp, closure.q, contacts_closed=closure.converged)
    pairs = [(c.pad.name, c.name) for c in grasp.contacts]
    if args.json:
        data = result.to_dict()
        data.update(
            {
                "hand": hand.description.name,
                "object": obj.to_dict(),
                "contacts": [{"pad": p, "type": t} for p, t in pairs],
                "limits_violated": list(closure.limits_violated),
                "units": {
                    "mobility": "DOF",
                    "contact_residual": "m (rad for angular rows)",
                    "object.radius": "m",
                    "object.length": "m",
                },
            }
        )
        print_json(data)
        return 0
    out = console()
    out.print(
        f"[bold]{literal(hand.description.name)}[/bold] holding a {obj.kind} of diameter "
        f"{obj.diameter * 1e3:.4g} mm; contacts: "
        + ", ".join(f"{literal(p)} {literal(t)}" for p, t in pairs)
    )
    closures = (
        f"− couplings and loops {result.closure_dof_removed} " if result.closure_dof_removed else ""
    )
    out.print(
        f"Grübler–Kutzbach mobility: hand {result.hand_dof} + object {result.object_dof} "
        f"− contacts {result.contact_dof_removed} {closures}− actuators {result.actuators}"
        + (f" − body contacts {result.body_dof_removed}" if result.body_contacts else "")
        + f" = [bold]{result.grubler} DOF[/bold]"
    )
    for entry in result.couplings:
        out.print("  " + literal(_closure_line(entry)))
    if result.body_contacts:
        out.print("Body contacts held: " + ", ".join(literal(b) for b in result.body_contacts))
    extra = len(hand.internal_coordinates())
    out.print(
        f"Instantaneous mobility: n {len(result.coordinates)} − rank {result.rank} of "
        f"[Ω; A] ({result.rows} rows) = {result.instantaneous} DOF"
        + (
            f"; {result.instantaneous_nominal} DOF without the {extra} extra flexure modes"
            if extra
            else ""
        )
    )
    out.print(f"Degree of overconstraint: {result.overconstraint} rows")
    if result.internal_dof:
        out.print(
            "Internal DOF (elastic or eliminated by contacts): "
            + ", ".join(literal(d) for d in result.internal_dof)
        )
    out.print(
        f"Smallest singular value of [Ω; A]: {result.smallest_singular_value:.3g} "
        "(mixed units: m/rad, 1)"
    )
    verdict = (
        "manipulable: independent constraints and mobility ≥ 0"
        if result.overconstraint == 0 and result.grubler >= 0
        else "not manipulable as modelled: overconstrained"
    )
    out.print(f"Verdict: {verdict}")
    if not closure.converged:
        out.print(
            f"[yellow]warning:[/yellow] the pads could not all be brought onto the object "
            f"(contact residual {closure.residual:.3g} m); the instantaneous count is at the "
            "closest configuration found",
            style=None,
        )
    if closure.limits_violated:
        out.print(
            "[yellow]warning:[/yellow] outside joint/pad limits at the evaluated "
            "configuration: " + ", ".join(literal(v) for v in closure.limits_violated)
        )
    return 0


# ---------------------------------------------------------------------- report
def _quantities(text: str, dims: list[str], flag: str) -> list[float]:
    from underact.units import parse_quantity

    items = split(text, flag) or []
    if len(items) != len(dims):
        raise InvalidArgumentError(f"{flag} {text!r}: {len(items)} values; expected {len(dims)}")
    return [parse_quantity(t, d, what=flag) for t, d in zip(items, dims, strict=True)]


def report(args: argparse.Namespace) -> int:
    """``underact report HAND --object SHAPE``."""
    from underact.grasping import MAX_SQUEEZE
    from underact.report import build_report

    grasp = grasp_from_args(args)
    squeeze = tendon_input(
        squeeze_text(args.squeeze, grasp), "--squeeze", grasp, largest=MAX_SQUEEZE
    )
    delta = None
    if args.delta_alpha is not None:
        delta = tendon_inputs(args.delta_alpha, "--delta-alpha", grasp, largest=MAX_SQUEEZE)
    wrench = None
    if args.wrench is not None:
        dims = (
            ["force", "force", "torque"]
            if grasp.hand.motion == "planar"
            else ["force"] * 3 + ["torque"] * 3
        )
        wrench = _quantities(args.wrench, dims, "--wrench")
    rep = build_report(
        grasp, squeeze=squeeze, delta_alpha=delta, wrench=wrench, rules=not args.no_design_rules
    )
    data = rep.to_dict(args.units)
    if args.json:
        print_json(data)
    else:
        from underact.cli.render import print_report

        print_report(data, verbose=args.verbose)
    return 0 if data["equilibrium"]["converged"] else NO_EQUILIBRIUM
