"""``underact init``: write a sidecar of annotations for a hand and an object."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from underact.cli._common import check_output, console, literal, mm, print_json, split


def _default_out(robot: str) -> str:
    """``<robot>.underact.xml`` in the current folder, the name reduced to safe characters."""
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", robot).lstrip(".") or "hand"
    return f"{stem}.underact.xml"


def _vector_mm(vector: Any) -> str:
    return "(" + ", ".join(f"{v * 1e3:.4g}" for v in vector) + ") mm"


def init(args: argparse.Namespace) -> int:
    """``underact init HAND --object SHAPE [--out FILE]``."""
    from underact.files import atomic_write_text
    from underact.init import init_sidecar
    from underact.objects import parse_object

    check_output(args.out, "--out", (".xml",))
    obj = parse_object(args.object)
    tips = split(args.pads, "--pads", unique=True)
    sidecar = init_sidecar(
        args.hand,
        obj,
        annotations=args.annotations,
        allow_outside_includes=args.allow_outside_includes,
        tips=tips,
        check=not args.no_check,
    )
    desc = sidecar.description
    out = args.out or _default_out(desc.name)
    if args.out is None:
        check_output(out, "--out", (".xml",))
    atomic_write_text(out, sidecar.xml.decode("utf-8"))
    data = _data(sidecar, obj, out)
    if args.json:
        print_json(data)
        return 0
    _print(data)
    return 0


def _data(sidecar: Any, obj: Any, out: str) -> dict[str, Any]:
    desc = sidecar.description
    check = sidecar.check
    return {
        "hand": desc.name,
        "object": obj.to_dict(),
        "out": str(Path(out)),
        "object_xyz": list(sidecar.object_xyz),
        "placement": sidecar.placement,
        "pads": [
            {
                "name": c.pad.name,
                "link": c.pad.link,
                "shape": c.pad.shape,
                "from": c.source,
                "xyz": list(c.pad.xyz),
                "normal": list(c.pad.normal),
                "tangent": list(c.pad.tangent),
                "length": c.pad.length,
                "radius": c.pad.radius,
            }
            for c in sidecar.pads
        ],
        "assumed": {
            "springs": [
                {"joint": s.joint, "stiffness": s.params["stiffness"], "rest": s.params["rest"]}
                for s in sidecar.assumed_springs
            ],
            "tendons": [
                {
                    "name": t.name,
                    "pulleys": [{"joint": p.joint, "radius": p.radius} for p in t.pulleys],
                }
                for t in sidecar.assumed_tendons
            ],
            "direct": list(sidecar.direct),
        },
        "notes": list(sidecar.notes),
        "check": None
        if check is None
        else {
            "touched": check.touched,
            "converged": check.converged,
            "squeeze": check.squeeze,
            "messages": list(check.messages),
            "works": check.works,
        },
        "units": {
            "length": "m",
            "stiffness": "N·m/rad",
            "rest": "rad",
            "squeeze": "m",
        },
    }


def _print(data: dict[str, Any]) -> None:
    out = console()
    out.print(
        f"[bold]{literal(data['hand'])}[/bold]: sidecar written to {literal(data['out'])} "
        f"for a {data['object']['kind']} of diameter {mm(2 * data['object']['radius'])}"
    )
    out.print(
        f"object_xyz {_vector_mm(data['object_xyz'])} (palm frame): {literal(data['placement'])}"
    )
    for pad in data["pads"]:
        size = f"length {mm(pad['length'])}" if pad["shape"] != "sphere" else ""
        if pad["radius"]:
            size = (size + ", " if size else "") + f"radius {mm(pad['radius'])}"
        out.print(
            f"pad {literal(pad['name'])}: {pad['shape']} {size}, from its {literal(pad['from'])}"
        )
    assumed = data["assumed"]
    if assumed["springs"] or assumed["tendons"]:
        out.print(
            "[yellow]assumed[/yellow] (the URDF does not say; replace them with your hand's):"
        )
        for spring in assumed["springs"]:
            starts = (
                " (directly driven: it only sets where the joint starts)"
                if spring["joint"] in assumed["direct"]
                else ""
            )
            out.print(
                f"  spring on {literal(spring['joint'])}: "
                f"{spring['stiffness'] * 1e3:.4g} mN·m/rad, rest {spring['rest']:.4g} rad{starts}"
            )
        for tendon in assumed["tendons"]:
            pulleys = ", ".join(
                f"{literal(p['joint'])} {mm(p['radius'])}" for p in tendon["pulleys"]
            )
            out.print(f"  tendon {literal(tendon['name'])}: pulleys {pulleys}")
    if assumed["direct"]:
        out.print(
            "directly driven (as in the URDF): " + ", ".join(literal(j) for j in assumed["direct"])
        )
    for note in data["notes"]:
        out.print(f"note: {literal(note)}")
    check = data["check"]
    if check is None:
        return
    if check["converged"]:
        out.print(
            f"checked: the initial grasp at the default {mm(check['squeeze'])} squeeze "
            "reaches an equilibrium"
        )
        return
    where = (
        "the tendons bring every pad onto the object"
        if check["touched"]
        else ("the tendons do not bring every pad onto the object")
    )
    out.print(
        f"[yellow]checked:[/yellow] {where}, but the initial grasp at the default "
        f"{mm(check['squeeze'])} squeeze finds no equilibrium:"
        if check["touched"]
        else f"[yellow]checked:[/yellow] {where}:"
    )
    for message in check["messages"]:
        out.print(f"  {literal(message)}")
    if len(data["pads"]) > 2:
        out.print("  hint: every pad must meet the object; try --pads with two opposing fingertips")
