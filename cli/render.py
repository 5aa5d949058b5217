"""Printing a report (``underact report``) as text: the equilibrium, forces, stability,
sensitivities and design rules, every number with its unit.

Works from the report's JSON dictionary (:meth:`underact.report.Report.to_dict`), so the text
and ``--json`` say the same. Names from the hand file are printed literally.
"""

from __future__ import annotations

import math
from typing import Any

from underact.cli._common import console, fmt, literal, unchecked_bodies


def print_report(d: dict[str, Any], *, verbose: bool = False) -> None:
    """Print the report ``d`` (a :meth:`~underact.report.Report.to_dict`) on stdout.

    An equilibrium that was not found is shown as such — its physical causes, how far the
    squeeze got — without the forces, stability table and sensitivities of a grasp that does
    not exist; the solver's own account (status, residuals, reason) with ``verbose``, or when
    no physical cause is found.
    """
    out = console()
    u = d["units"]
    L = u["length"]
    eq = d["equilibrium"]
    out.print(
        f"[bold]{literal(d['hand'])}[/bold] holding a {d['object']['kind']} of radius "
        f"{fmt(d['object']['radius'], L)}; contacts: "
        + ", ".join(f"{literal(c['pad'])} {literal(c['type'])}" for c in d["contacts"])
    )
    m = d["mobility"]
    out.print(
        f"Mobility: Grübler {m['grubler']} DOF, instantaneous {m['instantaneous']} DOF "
        f"({m['instantaneous_nominal']} DOF without extra flexure modes), overconstraint "
        f"{m['overconstraint']}, {m['actuators']} actuators"
        + (
            f", {len(m['body_contacts'])} body contact(s) held (each removes 1 DOF"
            + (
                ", and 1 per tangent along which it does not slide"
                if d.get("bodies", {}).get("mode") == "friction"
                else ""
            )
            + ")"
            if m.get("body_contacts")
            else ""
        )
    )
    ig = d["initial_grasp"]
    au = ig.get("alpha_units") or [L] * len(ig["alpha_touch"])
    out.print(
        "Initial grasp: tendons at first contact "
        + ", ".join(fmt(a, u) for a, u in zip(ig["alpha_touch"], au, strict=True))
        + f", squeezed by {fmt(ig['squeeze'], ig.get('squeeze_unit', L))}"
        + (
            "; then δα "
            + ", ".join(fmt(a, u) for a, u in zip(d["inputs"]["delta_alpha"], au, strict=True))
            if any(d["inputs"]["delta_alpha"])
            else ""
        )
        + (
            "; wrench " + ", ".join(f"{k} {fmt(v)}" for k, v in d["inputs"]["wrench"].items())
            if any(d["inputs"]["wrench"].values())
            else ""
        )
    )
    gw = ig.get("gave_way")
    if gw is not None:
        su = ig.get("squeeze_unit", L)
        out.print(
            "  the grasp lost its stability between a squeeze of "
            f"{fmt(gw['squeeze_before'], su)} and {fmt(gw['squeeze_after'], su)}: the smallest "
            f"eigenvalue of its reduced stiffness ZᵀSZ had fallen to "
            f"{gw['smallest_eigenvalue']:.3g} N·m/rad (mixed units), falling toward zero (its "
            f"chord over the last two steps reaches zero at {fmt(gw['zero_at'], su)}); the "
            "squeeze went on along its softest mode"
            + (" (the bodies pressed together gave way sideways)" if gw["body_contact"] else "")
            + ". The grasp below is past it, on one side; a mirror-symmetric hand can give way "
            "to either side"
        )
    if not eq["converged"]:
        _print_failed(out, eq, ig, L, verbose)
        _print_design_rules(out, d)
        return
    pose = eq["object_pose"]
    out.print(
        f"Equilibrium: converged in {eq['iterations']} SQP iterations (stationarity "
        f"{eq['stationarity']:.2g}, constraint violation {eq['constraint_violation']:.2g}); "
        "object at "
        + ", ".join(
            f"{k} {fmt(v, L if k in 'xyz' else ('rad' if k == 'psi' else ''))}"
            for k, v in pose.items()
        )
        + (
            f"; active limits: {', '.join(literal(a) for a in eq['active_limits'])}"
            if eq["active_limits"]
            else ""
        )
    )
    _print_forces(out, d)
    _print_stability(out, d)
    if d["sensitivity"] is None:
        out.print(f"[yellow]{literal(d['sensitivity_refused'])}[/yellow]")
    else:
        for key, title in (
            ("compliance", "Compliance C"),
            ("mobility", "Mobility M"),
            ("contact_stiffness", "Contact-force sensitivity K_λ"),
        ):
            out.print(matrix_table(d["sensitivity"][key], title))
    _print_design_rules(out, d)


def _print_failed(out: Any, eq: dict[str, Any], ig: dict[str, Any], L: str, verbose: bool) -> None:
    out.print("[bold red]Equilibrium NOT found[/bold red]")
    if not eq["causes"]:
        out.print(
            "  no physical cause found at the failure: no joint on its stop, no contact at the "
            "end of its pad, no body contact (what the solver said, for a bug report:)"
        )
    if verbose or not eq["causes"]:
        out.print(
            f"  the solver: status {literal(eq['status'])} after {eq['iterations']} SQP "
            f"iterations (stationarity {eq['stationarity']:.2g}, constraint violation "
            f"{eq['constraint_violation']:.2g}): {literal(eq['reason'])}"
        )
    for cause in eq["causes"]:
        out.print(f"  cause: {literal(cause)}")
    if eq["active_limits"] and not eq["causes"]:
        out.print(
            "  at the last iterate, on their limits: "
            + ", ".join(literal(a) for a in eq["active_limits"])
        )
    reached = ig.get("squeeze_reached")
    su = ig.get("squeeze_unit", L)
    if reached == 0.0:  # not even the shortest step past first contact
        out.print(
            "  no equilibrium was found past first contact: the squeeze's first step failed "
            "however short it was cut"
        )
    elif reached is not None and reached < ig["squeeze"]:
        from underact.grasping import squeeze_option

        option = squeeze_option(reached, angle=False) if su == "m" else None
        out.print(
            f"  an equilibrium exists up to a squeeze of {fmt(reached, su)}"
            + (f" (--squeeze {option} gives a grasp to report)" if option else "")
        )
    out.print(
        "  no forces, stability or sensitivities are reported: there is no grasp to report on "
        "(try a smaller --squeeze, or check that the pads can reach the object)"
    )


def _print_forces(out: Any, d: dict[str, Any]) -> None:
    from rich.table import Table

    u = d["units"]
    F, Mo = u["force"], u["moment"]
    table = Table(title="Forces")
    for col in ("contact", "normal", "shear", "moment"):
        table.add_column(col)
    for c in d["forces"]["contacts"]:
        table.add_row(
            literal(c["pad"]),
            fmt(c["normal"], F),
            ", ".join(fmt(s, F) for s in c["shear"]),
            fmt(c["moment"], Mo),
        )
    out.print(table)
    tendons = d["forces"]["tendons"]
    # a direct drive's or a synergy's effort is a torque: say which the line lists
    tensions = [t.get("unit", F) == F for t in tendons]
    if all(tensions):
        title = "Tendon tensions"
    elif not any(tensions):
        title = "Input torques"
    else:
        title = "Input tensions and torques"
    out.print(
        f"{title}: "
        + ", ".join(f"{literal(t['name'])} {fmt(t['tension'], t.get('unit', F))}" for t in tendons)
    )


def _print_stability(out: Any, d: dict[str, Any]) -> None:
    from rich.table import Table

    L = d["units"]["length"]
    st = d["stability"]
    caveat = _unchecked_caveat(d.get("bodies")) if st["stable"] else ""
    table = Table(title=f"Stability: {'STABLE' if st['stable'] else 'NOT stable'}{caveat}")
    for col in ("condition", "holds", "margin", "detail"):
        table.add_column(col)
    for c in st["conditions"]:
        table.add_row(
            literal(c["name"]),
            "yes" if c["satisfied"] else "NO",
            literal(f"{c['margin']:.4g} {c['unit']}"),
            literal(c["detail"]),
        )
    out.print(table)
    out.print(f"Friction cost f (eq. 21): {fmt(d['friction_cost'])} (friction coefficient needed)")
    fc = d["finger_clearance"]
    if fc is not None:
        line = f"Finger clearance: {fmt(fc['distance'], L)} ({literal(fc['pair'])})"
        if fc["interpenetrating"]:
            line = (
                "[yellow]warning:[/yellow] the fingers interpenetrate: "
                f"{fmt(-fc['distance'], L)} of overlap ({literal(fc['pair'])}); nothing in the "
                "mechanics stops one finger passing through another"
            )
        out.print(line)
    _print_bodies(out, d)


def _unchecked_caveat(b: dict[str, Any] | None) -> str:
    """What a STABLE verdict has not checked: bodies without collision geometry."""
    if b is None:
        return ""
    if b["mode"] == "ignore":
        return " (pads only: body contacts ignored, --bodies ignore)"
    if b.get("unreadable"):
        return " (pads only: the hand's collision geometry could not be loaded)"
    if not b["collision_geometry"]:
        return (
            " (pads only: the hand has no collision geometry, bodies passing through each "
            "other not checked)"
        )
    if b["unchecked"]:
        return f" (not checked for collisions: {', '.join(literal(n) for n in b['unchecked'])})"
    return ""


def _print_bodies(out: Any, d: dict[str, Any]) -> None:
    """The body contacts: each active one (pair, gap, force) and the smallest clearance."""
    b = d.get("bodies")
    if b is None:
        return
    if b["mode"] == "ignore":
        out.print("Body contacts: ignored (--bodies ignore): only the pads touch")
        return
    if b.get("unreadable"):
        out.print(
            "Body contacts: not checked — the hand's collision geometry could not be loaded: "
            f"{literal(b['unreadable'])}"
        )
        return
    if not b["collision_geometry"]:
        out.print(
            "Body contacts: not checked — the hand has no collision geometry (box, cylinder, "
            "sphere, capsule or mesh), so nothing keeps its fingers from passing through each "
            "other, the palm or the object; add a <collision> to each link (docs/hand-format.md)"
        )
        return
    if b["unchecked"]:
        out.print(f"Body contacts: not checked for {unchecked_bodies(b['unchecked'])}")
    if b["clearance"] is None:
        out.print("Body contacts: none (no two bodies that can touch have collision geometry)")
        return
    L, F = d["units"]["length"], d["units"]["force"]
    held = "; ".join(
        f"{literal(c['pair'])} gap {fmt(c['gap'], L, 3)}, force {fmt(c['force'], F)}"
        + (
            (
                f", friction force {fmt(math.hypot(*c['shear']), F)} (friction cost "
                + ("∞" if c["friction"] is None else f"{c['friction']:.3g}")
                + ")"
                if c["shear"]
                else ""
            )
            + (
                ", friction force not determined (the other constraints keep it from slipping)"
                if c["undetermined_tangents"]
                else ""
            )
            + (", locks the tendons while it sticks" if c["locks_inputs"] else "")
            if "shear" in c
            else ""
        )
        for c in b["contacts"]
    )
    c = b["clearance"]
    out.print(
        f"Body contacts: {held or 'none'}; smallest clearance {fmt(c['distance'], L, 3)} "
        f"({literal(c['pair'])})"
    )


def _print_design_rules(out: Any, d: dict[str, Any]) -> None:
    r = d["design_rules"]
    if r is None:
        return
    u = d["units"]
    L, F = u["length"], u["force"]
    if not r.get("evaluated", True):
        out.print(
            "Design rules: elastic restoration and passive normal force not checked: there is "
            "no equilibrium to check them on"
        )
    else:
        _print_rules_1_and_2(out, r, F)
    _print_centres_and_buckling(out, d, r, L)


def _print_rules_1_and_2(out: Any, r: dict[str, Any], F: str) -> None:
    out.print(
        "Design rules: elastic restoration "
        f"{'passes' if r['elastic_restoration']['passes'] else 'FAILS'} "
        f"(smallest eigenvalue {r['elastic_restoration']['smallest_eigenvalue']:.4g} N·m/rad, "
        "mixed units); "
        f"passive normal force {'passes' if r['passive_normal_force']['passes'] else 'FAILS'} ("
        + ", ".join(fmt(n, F) for n in r["passive_normal_force"]["normal_forces"])
        + ")"
    )


def _print_centres_and_buckling(out: Any, d: dict[str, Any], r: dict[str, Any], L: str) -> None:
    for c in r["instant_centres"]:
        where = (
            "at infinity"
            if c["centre"] is None
            else "(" + ", ".join(fmt(v, L) for v in c["centre"]) + ")"
        )
        out.print(
            f"  {literal(c['pad'])}: instant centre {where}, "
            f"{fmt(c['distance_to_force_line'], L)} from the "
            f"force line, force at {fmt(math.degrees(c['angle']), 'deg', 3)} to it"
            + (
                " — [red]points at the centre: buckling-prone[/red]"
                if c["points_at_centre"]
                else ""
            )
        )
    b = r["buckling"]
    su = d["initial_grasp"].get("squeeze_unit", L)
    if b["squeeze"] is not None:
        ends = {"body contact": "precision grasp ends", "limit": "a limit is reached"}.get(
            b.get("event"), "grasp lost"
        )
        line = f"{ends} {fmt(b['squeeze'], su)} past the initial squeeze: {literal(b['reason'])}"
    elif b["reason"] == "stable throughout":
        line = f"stable up to {fmt(b['max_squeeze'], su)} more"
    else:
        line = literal(b["reason"])
    out.print("  squeeze continuation: " + line)


def matrix_table(m: dict[str, Any], title: str) -> Any:
    """A labelled matrix (rows and columns with their units) as a rich table."""
    from rich.table import Table

    table = Table(title=title)
    table.add_column("")
    for col, unit in zip(m["cols"], m["col_units"], strict=True):
        table.add_column(literal(f"per {col} [{unit}]"), justify="right")
    for row, unit, values in zip(m["rows"], m["row_units"], m["matrix"], strict=True):
        table.add_row(literal(f"{row} [{unit}]"), *(f"{v:.4g}" for v in values))
    return table
