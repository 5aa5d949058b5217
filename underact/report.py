"""The ``underact report``: mobility, equilibrium, stability, sensitivity and design rules.

:func:`build_report` runs the whole analysis of docs/method.md §4–§8 on a grasp; :class:`Report`
holds the results and renders them as one JSON-ready dictionary (SI, with a ``units`` map, or
the paper's units: mm, N, rad, mN·m).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.analysis.design_rules import DesignRules, design_rules
from underact.analysis.judge import PENETRATION_TOL
from underact.analysis.mobility import MobilityCount, mobility
from underact.analysis.sensitivity import (
    LabelledMatrix,
    Sensitivity,
    SensitivityUndefined,
    analyse_sensitivity,
)
from underact.analysis.stability import Stability, active_contacts, analyse_stability
from underact.equilibrium import (
    Equilibrium,
    SolverSettings,
    build_equilibrium,
    solve_equilibrium,
)
from underact.errors import InvalidArgumentError
from underact.grasp import Grasp
from underact.grasping import (
    DEFAULT_SQUEEZE,
    InitialGrasp,
    initial_grasp,
    physical_causes,
    squeeze_resisted,
)

FloatArray = NDArray[np.float64]

#: Version of the JSON layout of :meth:`Report.to_dict`.
SCHEMA_VERSION = 1

#: SI unit → (paper unit, factor SI → paper).
PAPER_UNITS = {
    "m": ("mm", 1e3),
    "rad": ("rad", 1.0),
    "N": ("N", 1.0),
    "N·m": ("mN·m", 1e3),
}


@dataclass(frozen=True)
class Report:
    """Everything ``underact report`` says about a grasp.

    Attributes:
        grasp: The grasp analysed.
        initial: The initial grasp (close, impose contacts, squeeze).
        equilibrium: The equilibrium reported (the initial one, or re-solved with
            ``delta_alpha`` and ``wrench``).
        delta_alpha: Tendon changes relative to the initial grasp [m].
        wrench: The constant external wrench on the object.
        mobility: The mobility count at the equilibrium.
        stability: The stability conditions.
        sensitivity: ``C, M, L, K``, or ``None`` when refused (``sensitivity_refused`` says why).
        sensitivity_refused: Why the sensitivity is not defined, if it is not.
        rules: The design-rule checks, or ``None`` if not asked for.
        causes: When the equilibrium was not found, the physical causes at its last iterate
            (joints on their stops, contacts at the ends of their pads), one line each
            (:mod:`underact.analysis.diagnosis`); empty otherwise.
    """

    grasp: Grasp
    initial: InitialGrasp
    equilibrium: Equilibrium
    delta_alpha: FloatArray
    wrench: FloatArray
    mobility: MobilityCount
    stability: Stability
    sensitivity: Sensitivity | None
    sensitivity_refused: str | None
    rules: DesignRules | None
    causes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ values
    def object_pose(self) -> dict[str, float]:
        """The object's pose: planar ``x, y, psi``; spatial position and quaternion."""
        g = self.grasp
        u = self.equilibrium.q[g.object_q]
        if g.hand.motion == "planar":
            return {"x": float(u[0]), "y": float(u[1]), "psi": float(u[2])}
        keys = ("x", "y", "z", "qx", "qy", "qz", "qw")
        return {k: float(v) for k, v in zip(keys, u, strict=True)}

    def to_dict(self, units: str = "si") -> dict[str, Any]:
        """JSON-ready dictionary; ``units`` is ``si`` or ``paper`` (mm, N, rad, mN·m)."""
        if units not in ("si", "paper"):
            raise InvalidArgumentError(f"units {units!r}: allowed: si, paper", parameter="units")
        conv = _converter(units)
        g = self.grasp
        eq = self.equilibrium
        # each tendon's input in its own unit (m for a tendon length, rad for an angle input)
        alpha_units = ["m" if t.unit() == "length" else "rad" for t in g.tendons]
        squeeze_unit = alpha_units[0] if len(set(alpha_units)) == 1 else "m"
        contacts = []
        for c, f in zip(active_contacts(eq), self.stability.forces, strict=True):
            contacts.append(
                {
                    "pad": c.pad.name,
                    "type": c.name,
                    "normal": conv(f.normal, "N"),
                    "shear": [conv(v, "N") for v in f.tangential],
                    "shear_magnitude": conv(f.shear_magnitude, "N"),
                    "moment": None if f.moment is None else conv(f.moment, "N·m"),
                }
            )
        coords = {
            c.label: conv(float(v), "m" if c.unit == "length" else "rad")
            for c, v in zip(g.coordinates, g.difference(g.initial_guess_zero(), eq.q), strict=True)
        }
        pose_units = {"x": "m", "y": "m", "z": "m", "psi": "rad"}
        out: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "hand": g.hand.description.name,
            "object": {"kind": g.obj.kind, "radius": conv(g.obj.radius, "m")},
            "contacts": [{"pad": c.pad.name, "type": c.name} for c in g.contacts],
            "mobility": self.mobility.to_dict(),
            "initial_grasp": {
                "squeeze": conv(self.initial.squeeze, squeeze_unit),
                "squeeze_reached": conv(self.initial.squeeze_reached, squeeze_unit),
                "gave_way": None
                if (gw := self.initial.gave_way) is None
                else {
                    "squeeze_before": conv(gw.squeeze_before, squeeze_unit),
                    "squeeze_after": conv(gw.squeeze_after, squeeze_unit),
                    "smallest_eigenvalue": gw.eigenvalue,
                    "zero_at": conv(gw.zero_at, squeeze_unit),
                    "body_contact": gw.body_contact,
                },
                "alpha_touch": [
                    conv(a, u) for a, u in zip(self.initial.alpha_touch, alpha_units, strict=True)
                ],
                "alpha": [conv(a, u) for a, u in zip(self.initial.alpha, alpha_units, strict=True)],
                "closing": [float(c) for c in self.initial.closing],
                "alpha_units": [_unit_label(u, units) for u in alpha_units],
                "squeeze_unit": _unit_label(squeeze_unit, units),
            },
            "inputs": {
                "delta_alpha": [
                    conv(a, u) for a, u in zip(self.delta_alpha, alpha_units, strict=True)
                ],
                "alpha": [conv(a, u) for a, u in zip(eq.problem.alpha, alpha_units, strict=True)],
                "wrench": _wrench_dict(self.wrench, g.hand.motion, conv),
            },
            "equilibrium": {
                "converged": eq.converged,
                "status": eq.status.value,
                "reason": eq.reason,
                "iterations": eq.iterations,
                "stationarity": eq.stationarity,
                "constraint_violation": eq.constraint_violation,
                "solver": {
                    "status": eq.status.value,
                    "reason": eq.reason,
                    "iterations": eq.iterations,
                    "stationarity": eq.stationarity,
                    "constraint_violation": eq.constraint_violation,
                    "infeasible": eq.infeasible,
                },
                "object_pose": {
                    k: conv(v, pose_units.get(k, "1")) for k, v in self.object_pose().items()
                },
                "coordinates": coords,
                "active_limits": list(eq.active_limits.labels),
                "causes": list(self.causes),
                "energy": eq.energy,
                "settings": eq.settings.__dict__,
            },
            "forces": {
                "contacts": contacts,
                "tendons": [  # a tension [N], or a torque [N·m] for an angle input
                    {
                        "name": t.label,
                        "tension": conv(float(m), "N" if u == "m" else "N·m"),
                        "unit": _unit_label("N" if u == "m" else "N·m", units),
                    }
                    for t, m, u in zip(g.tendons, eq.mu, alpha_units, strict=True)
                ],
            },
            "stability": {
                "stable": self.stability.stable,
                "failed": list(self.stability.failed),
                "conditions": [
                    {
                        "name": c.name,
                        "satisfied": c.satisfied,
                        "margin": c.margin,
                        "unit": c.unit,
                        "detail": c.detail,
                    }
                    for c in self.stability.conditions
                ],
            },
            "finger_clearance": None
            if self.stability.finger_clearance is None
            else {
                "distance": conv(self.stability.finger_clearance[0], "m"),
                "pair": self.stability.finger_clearance[1],
                # with body contacts a contact's own gap is 0 to hpp-fcl's rounding
                "interpenetrating": self.stability.finger_clearance[0]
                < (-PENETRATION_TOL if g.bodies is not None else 0.0),
            },
            "bodies": _bodies_dict(g, eq, conv),
            "friction_cost": self.stability.friction_cost
            if np.isfinite(self.stability.friction_cost)
            else None,
            "sensitivity": None,
            "sensitivity_refused": self.sensitivity_refused,
            "design_rules": None,
            "units": _units_map(units),
        }
        if self.sensitivity is not None:
            s = self.sensitivity
            out["sensitivity"] = {
                "compliance": _matrix(s.compliance, units),
                "mobility": _matrix(s.mobility, units),
                "contact_stiffness": _matrix(s.contact_stiffness, units),
                "actuator_stiffness": _matrix(s.actuator_stiffness, units),
                "force_transmission": _matrix(s.force_transmission, units),
                "tension_transmission": _matrix(s.tension_transmission, units),
            }
        if self.rules is not None:
            r = self.rules
            out["design_rules"] = {
                "evaluated": r.evaluated,
                "elastic_restoration": {
                    "passes": r.restores,
                    "smallest_eigenvalue": r.elastic_restoration,
                },
                "passive_normal_force": {
                    "passes": r.passive_force,
                    "normal_forces": [conv(n, "N") for n in r.normal_forces],
                },
                "instant_centres": [
                    {
                        "pad": c.pad,
                        "centre": None if c.centre is None else [conv(v, "m") for v in c.centre],
                        "distance_to_force_line": conv(c.distance, "m")
                        if np.isfinite(c.distance)
                        else None,
                        "angle": c.angle,
                        "points_at_centre": bool(c.points_at_centre),
                    }
                    for c in r.centres
                ],
                "buckling": {
                    "squeeze": None
                    if r.buckling.squeeze is None
                    else conv(r.buckling.squeeze, squeeze_unit),
                    "event": r.buckling.event,
                    "reason": r.buckling.reason,
                    "held_to": conv(r.buckling.held_to, squeeze_unit),
                    "normal_forces": [conv(n, "N") for n in r.buckling.normal_forces],
                    "pairs": list(r.buckling.pairs),
                    "solver": r.buckling.solver,
                    "limits": list(r.buckling.limits),
                    "max_squeeze": conv(r.buckling.max_squeeze, squeeze_unit),
                },
                "flagged": list(r.flagged),
                "passes": r.restores and r.passive_force and not r.flagged,
            }
        return out


def _converter(units: str) -> Callable[[float, str], float]:
    def conv(value: float, unit: str) -> float:
        if units == "si" or unit not in PAPER_UNITS:
            return float(value)
        return float(value) * PAPER_UNITS[unit][1]

    return conv


def _units_map(units: str) -> dict[str, str]:
    if units == "si":
        return {"length": "m", "angle": "rad", "force": "N", "moment": "N·m", "energy": "J"}
    return {"length": "mm", "angle": "rad", "force": "N", "moment": "mN·m", "energy": "J"}


def _unit_label(unit: str, units: str) -> str:
    return PAPER_UNITS[unit][0] if units == "paper" and unit in PAPER_UNITS else unit


def _matrix(m: LabelledMatrix, units: str) -> dict[str, Any]:
    """A labelled matrix in ``units``: entry (i, j) scales by f(row unit) / f(col unit)."""
    values = np.array(m.matrix, dtype=float)
    if units == "paper":
        rf = np.array([PAPER_UNITS.get(u, (u, 1.0))[1] for u in m.row_units])
        cf = np.array([PAPER_UNITS.get(u, (u, 1.0))[1] for u in m.col_units])
        values = values * rf[:, None] / cf[None, :]
    return {
        "rows": list(m.rows),
        "cols": list(m.cols),
        "matrix": values.tolist(),
        "row_units": [_unit_label(u, units) for u in m.row_units],
        "col_units": [_unit_label(u, units) for u in m.col_units],
    }


def _wrench_dict(
    w: FloatArray, motion: str, conv: Callable[[float, str], float]
) -> dict[str, float]:
    keys = ("fx", "fy", "tau") if motion == "planar" else ("fx", "fy", "fz", "tx", "ty", "tz")
    units = ("N", "N", "N·m") if motion == "planar" else ("N",) * 3 + ("N·m",) * 3
    return {k: conv(float(v), u) for k, v, u in zip(keys, w, units, strict=True)}


def build_report(
    grasp: Grasp,
    *,
    squeeze: float = DEFAULT_SQUEEZE,
    delta_alpha: Sequence[float] | None = None,
    wrench: Sequence[float] | None = None,
    rules: bool = True,
    settings: SolverSettings | None = None,
) -> Report:
    """Run the analysis of docs/method.md §4–§8 on ``grasp``.

    Args:
        grasp: The grasp.
        squeeze: Tendon shortening past first contact [m] for the initial grasp.
        delta_alpha: Tendon changes [m] relative to the initial grasp (positive lengthens),
            one per tendon, in tendon order — exactly the inputs the mobility ``M`` is per.
        wrench: Constant external wrench on the object (see
            :class:`~underact.equilibrium.EquilibriumProblem`), the inputs of ``C``.
        rules: Also evaluate the design rules (a squeeze continuation: the slow part).
        settings: Solver settings.

    An equilibrium that is not found is reported, not raised: ``report.equilibrium.converged``
    is false, its ``reason`` says why, the stability conditions and the refused sensitivity
    follow from it, and the design rules are still checked at first contact.

    Raises:
        GraspError: the pads cannot reach the object.
        InvalidArgumentError: wrong number of ``delta_alpha`` or ``wrench`` values.
    """
    initial = initial_grasp(grasp, squeeze=squeeze, settings=settings, require=False)
    n_t = len(grasp.tendons)
    da = np.zeros(n_t) if delta_alpha is None else np.asarray(delta_alpha, dtype=float)
    if da.size != n_t:
        raise InvalidArgumentError(
            f"delta_alpha: {da.size} values for {n_t} tendons "
            f"({', '.join(t.label for t in grasp.tendons)})",
            parameter="delta_alpha",
        )
    eq = initial.equilibrium
    moved = np.any(da != 0.0) or (wrench is not None and np.any(np.asarray(wrench) != 0.0))
    if eq.converged and moved:
        eq = _load(grasp, initial.alpha, eq, da, wrench, settings)
    count = mobility(
        grasp,
        eq.q if eq.problem.use_contacts else initial.touch_q,
        bodies=eq.problem.bodies if eq.problem.use_contacts else None,
        anchors=eq.problem.anchors if eq.problem.use_contacts else None,
    )
    stability = analyse_stability(eq)
    sensitivity: Sensitivity | None = None
    refused: str | None = None
    try:
        sensitivity = analyse_sensitivity(eq, stability)
    except SensitivityUndefined as exc:
        refused = str(exc)
    # the free hand's multipliers at first contact are its closure rows' (couplings, loops)
    touch = (initial.touch_q, initial.touch.mu, initial.touch.lam)
    return Report(
        grasp=grasp,
        initial=initial,
        equilibrium=eq,
        delta_alpha=da,
        wrench=np.asarray(eq.problem.wrench),
        mobility=count,
        stability=stability,
        sensitivity=sensitivity,
        sensitivity_refused=refused,
        rules=design_rules(
            eq, touch=touch, grasp=grasp, stability=stability, closing=initial.closing
        )
        if rules
        else None,
        causes=() if eq.converged else _causes(grasp, eq, initial, settings),
    )


#: With friction at body contacts, ``--delta-alpha`` and ``--wrench`` are applied in this many
#: equal steps from the initial grasp (a contact that sticks makes the answer depend on the
#: loading path; in one step it would depend on where the solver meets the bodies). The
#: re-anchoring at each step errs by O(1/steps): on the cradle of tests/test_body_friction.py
#: under its push, 64 steps give its contact force within 0.02 % of 256 steps (16: 2 %).
FRICTION_LOADING_STEPS = 64


def _load(
    grasp: Grasp,
    alpha: FloatArray,
    eq: Equilibrium,
    delta_alpha: FloatArray,
    wrench: Sequence[float] | None,
    settings: SolverSettings | None,
) -> Equilibrium:
    """The equilibrium at ``alpha + delta_alpha`` under ``wrench``, from the initial grasp
    ``eq``: in one solve, or with friction at body contacts loaded in
    :data:`FRICTION_LOADING_STEPS` equal steps, each from the one before (its contacts set
    where the step before left them: they roll without slipping along the way)."""
    steps = FRICTION_LOADING_STEPS if grasp.body_friction else 1
    w = None if wrench is None else np.asarray(wrench, dtype=float)
    for k in range(1, steps + 1):
        s = k / steps
        problem = build_equilibrium(
            grasp,
            alpha + s * delta_alpha,
            guess=eq.q,
            wrench=None if w is None else s * w,
            settings=settings,
        )
        eq = solve_equilibrium(problem)
        if not eq.converged:
            if steps > 1:
                eq = replace(eq, reason=f"at {k} of {steps} loading steps: {eq.reason}")
            break
    return eq


def _causes(
    grasp: Grasp, eq: Equilibrium, initial: InitialGrasp, settings: SolverSettings | None
) -> tuple[str, ...]:
    """The physical causes of a failed equilibrium (:func:`~underact.grasping.physical_causes`),
    and, where there are none and no step past first contact converged, how steeply the
    squeeze is resisted there (:func:`~underact.grasping.squeeze_resisted`)."""
    causes = physical_causes(
        grasp,
        eq.q,
        squeeze_reached=initial.squeeze_reached
        if eq is initial.equilibrium and 0.0 < initial.squeeze_reached < initial.squeeze
        else None,
        held=eq.problem.bodies,
    )
    if not causes and eq is initial.equilibrium and initial.squeeze_reached == 0.0:
        causes = squeeze_resisted(
            grasp, initial.alpha_touch, initial.touch_q, initial.closing, settings
        )
    return causes


def _bodies_dict(g: Grasp, eq: Equilibrium, conv: Any) -> dict[str, Any]:
    """The body contacts of the report: the mode, each active contact (pair, gap, force) and
    the smallest clearance of every body pair (docs/derivations.md, "Body contacts"), and the
    bodies it cannot keep apart for want of collision geometry (``unchecked``; every body of
    the hand when ``collision_geometry`` is false)."""
    bodies = g.bodies
    coverage = g.hand.body_coverage
    out: dict[str, Any] = {
        "mode": g.body_mode,
        "contacts": [],
        "clearance": None,
        "unchecked": list(coverage.unchecked),
        "collision_geometry": coverage.any_checked,
        "unreadable": coverage.unreadable,
    }
    if bodies is None:
        return out
    gaps = bodies.gaps(g.to_pinocchio(eq.q))
    out["contacts"] = [
        {
            "pair": bodies.pairs[k].label,
            "kind": bodies.pairs[k].kind,
            "gap": conv(float(gaps[k]), "m"),
            "force": conv(float(f), "N"),
        }
        for k, f in zip(eq.problem.bodies, eq.body_forces.tolist(), strict=True)
    ]
    if g.body_friction:  # the friction force along the tangents each holds, and its share
        for entry, shear, cost, anchor in zip(
            out["contacts"],
            eq.body_shear,
            eq.body_friction.tolist(),
            eq.problem.anchors,
            strict=True,
        ):
            entry["shear"] = [conv(float(s), "N") for s in shear]  # along each tangent held
            entry["friction"] = cost if np.isfinite(cost) else None
            # tangents along which the other constraints keep it from slipping whatever the
            # inputs do: no row, its friction force there not determined (taken as zero)
            entry["undetermined_tangents"] = bodies.n_tangents - len(anchor.tangents)
            entry["locks_inputs"] = anchor.locks
    k = int(np.argmin(gaps))
    out["clearance"] = {"distance": conv(float(gaps[k]), "m"), "pair": bodies.pairs[k].label}
    return out
