r"""The physical causes of a grasp that cannot be solved, each with a fix where one is known.

:func:`diagnose` reads a grasp at a configuration ``q`` (typically the last iterate of a failed
solve, or the last equilibrium reached) and names, in the hand designer's terms, what stands in
the way — never the solver's terms:

* :class:`JointAtStop` — a hand coordinate on (or past) one of its limits;
* :class:`ContactAtPadEnd` — a contact parameter ``s`` at an end of its pad (``s = 0`` or
  ``s = length``), with the pad length the object would need;
* :class:`PadGap` — a pad that does not reach the object (gap > 0) or overlaps it (gap < 0),
  with an ``object_xyz`` that fits the pads better;
* :class:`ObjectTooLarge` — the object is wider than the hand's opening;
* :class:`ObjectTooSmall` — the object is narrower than the gap left when the fingers meet.

The hand's *opening* is estimated on a few postures (the start posture, every joint at its
lower limit, every joint at its upper limit, and ``q``): the largest, over those postures, of
the smallest distance between two pads' middle points (minus the pads' own radii); the *closed
gap* is that distance at ``q`` once the fingers have closed onto their stops. Both are
estimates of what the fingers span, which is why the messages say "about".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.grasp import Grasp

FloatArray = NDArray[np.float64]

#: A coordinate within this fraction of its range (at least :data:`STOP_TOLERANCE_ABS`) of a
#: limit is on it.
STOP_TOLERANCE_REL = 1e-3
#: The smallest tolerance on a limit [m or rad].
STOP_TOLERANCE_ABS = 1e-4
#: A gap or overlap [m] larger than this is reported.
GAP_TOLERANCE = 1e-5


def _mm(value: float) -> str:
    return f"{value * 1e3:.4g} mm"


def _value(value: float, unit: str) -> str:
    """A coordinate value with its unit: ``0.1 rad (5.73°)`` or ``3 mm``."""
    if unit == "angle":
        return f"{value:.4g} rad ({math.degrees(value):.3g}°)"
    return _mm(value)


def _xyz(vector: Sequence[float]) -> str:
    """A point [m] as an annotation writes it, in mm to the µm (rounding noise shown as 0)."""
    return " ".join(f"{round(v * 1e3, 3) + 0.0:g}mm" for v in vector)


@dataclass(frozen=True)
class JointAtStop:
    """A hand coordinate on one of its limits.

    Attributes:
        label: The coordinate's label (a joint, or a flexure mode).
        value: Its value at the diagnosed configuration [rad or m].
        limit: The limit it sits on [rad or m].
        side: ``lower`` or ``upper``.
        unit: ``angle`` (rad) or ``length`` (m).
        squeeze_reached: A squeeze [m] at which the grasp holds (the largest reached, if the
            caller knows it), for the fix.
    """

    label: str
    value: float
    limit: float
    side: str
    unit: str
    squeeze_reached: float | None = None

    def message(self) -> str:
        """One line: which joint, on which stop, and the fix."""
        past = self.value - self.limit
        where = "on" if abs(past) <= _tolerance(self.limit, self.limit, self.unit) else "past"
        limit, value = _value(self.limit, self.unit), _value(self.value, self.unit)
        text = f"joint {self.label!r} is {where} its {self.side} stop {limit}"
        if value != limit:  # (where they print alike, the value says nothing more)
            text += f" (at {value})"
        fixes = []
        if self.squeeze_reached is not None and self.squeeze_reached > 0.0:
            fixes.append(f"a smaller squeeze ({_mm(self.squeeze_reached)} works)")
        widen = "lower" if self.side == "lower" else "raise"
        fixes.append(f"{widen} its {self.side} limit in the URDF if the mechanism allows it")
        return text + "; fix: " + ", or ".join(fixes)


@dataclass(frozen=True)
class ContactAtPadEnd:
    """A contact at one end of its pad.

    Attributes:
        pad: The pad's name.
        link: The link carrying it.
        s: The contact parameter [m].
        end: ``start`` (``s = 0``) or ``end`` (``s = length``).
        length: The pad's length [m].
        needed_length: The pad length [m] that would put the point nearest the object's centre
            on the pad (``None`` when the contact runs off its start: then the pad must start
            earlier, by ``−overrun``).
        overrun: How far past that end [m] the point nearest the object's centre is (≥ 0).
    """

    pad: str
    link: str
    s: float
    end: str
    length: float
    needed_length: float | None
    overrun: float

    def message(self) -> str:
        """One line: which contact, which end, and the pad that would hold it."""
        at = "s = 0" if self.end == "start" else f"s = {_mm(self.length)}"
        text = (
            f"the contact on pad {self.pad!r} (link {self.link!r}) has run to the {self.end} of "
            f"the pad ({at}, pad length {_mm(self.length)})"
        )
        if self.overrun <= GAP_TOLERANCE:
            return text + "; fix: a longer pad, or an object_xyz nearer the pad's middle"
        if self.end == "end" and self.needed_length is not None:
            return (
                text + f"; the object's centre faces the pad {_mm(self.overrun)} past its end: "
                f"fix: length ≥ {_mm(self.needed_length)}, or an object_xyz nearer the pad's "
                "middle"
            )
        return (
            text + f"; the object's centre faces the pad {_mm(self.overrun)} before its start: "
            f"fix: start the pad {_mm(self.overrun)} earlier (its xyz) and lengthen it as much, "
            "or an object_xyz nearer the pad's middle"
        )


@dataclass(frozen=True)
class PadGap:
    """A pad off the object's surface: ``gap > 0`` does not reach it, ``gap < 0`` overlaps it.

    Attributes:
        pad: The pad's name.
        gap: Signed distance from the pad to the object's surface [m].
        object_xyz: An object centre [m] (palm frame) that fits every pad better, if one was
            found.
    """

    pad: str
    gap: float
    object_xyz: tuple[float, float, float] | None = None

    def message(self) -> str:
        """One line: the gap (or overlap) and where the object would fit."""
        if self.gap > 0:
            text = f"pad {self.pad!r} does not reach the object: gap {_mm(self.gap)}"
        else:
            text = f"pad {self.pad!r} overlaps the object by {_mm(-self.gap)}"
        if self.object_xyz is not None:
            text += f'; fix: <underact:hand object_xyz="{_xyz(self.object_xyz)}">'
        return text


@dataclass(frozen=True)
class ObjectTooLarge:
    """The object is wider than the hand opens.

    Attributes:
        diameter: The object's diameter [m].
        opening: About the widest gap between the pads [m].
    """

    diameter: float
    opening: float

    def message(self) -> str:
        """One line: the sizes and the fix."""
        return (
            f"the object ({_mm(self.diameter)} across) is larger than the hand's opening "
            f"(about {_mm(self.opening)} between the pads at its widest); fix: an object "
            f"smaller than {_mm(self.opening)}"
        )


@dataclass(frozen=True)
class ObjectTooSmall:
    """The object is narrower than the gap left between the pads when the fingers meet.

    Attributes:
        diameter: The object's diameter [m].
        closed_gap: About the gap left between the pads, fingers closed onto their stops [m].
    """

    diameter: float
    closed_gap: float

    def message(self) -> str:
        """One line: the sizes and the fix."""
        return (
            f"the object ({_mm(self.diameter)} across) is smaller than the gap left when the "
            f"fingers close (about {_mm(self.closed_gap)} between the pads, fingers on their "
            "stops); "
            f"fix: an object larger than {_mm(self.closed_gap)}"
        )


Cause = JointAtStop | ContactAtPadEnd | PadGap | ObjectTooLarge | ObjectTooSmall


@dataclass(frozen=True)
class Diagnosis:
    """The physical causes found at a configuration, most fundamental first (object size,
    then pads off the object, then stops, then pad ends)."""

    causes: tuple[Cause, ...] = field(default_factory=tuple)

    def messages(self) -> list[str]:
        """One line per cause."""
        return [c.message() for c in self.causes]

    def __bool__(self) -> bool:
        return bool(self.causes)


def _tolerance(lo: float, hi: float, unit: str) -> float:
    span = hi - lo if math.isfinite(hi - lo) else 0.0
    return max(STOP_TOLERANCE_ABS, STOP_TOLERANCE_REL * span)


def joints_at_stops(
    grasp: Grasp, q: FloatArray, *, squeeze_reached: float | None = None
) -> list[JointAtStop]:
    """The hand coordinates of ``q`` on (within tolerance) or past a limit."""
    lo, hi = grasp.limits()
    x = grasp.difference(grasp.initial_guess_zero(), np.asarray(q, dtype=float))
    out = []
    for i in range(grasp.n_theta):
        coordinate = grasp.coordinates[i]
        tol = _tolerance(lo[i], hi[i], coordinate.unit)
        for side, bound, beyond in (
            ("lower", lo[i], x[i] <= lo[i] + tol),
            ("upper", hi[i], x[i] >= hi[i] - tol),
        ):
            if math.isfinite(bound) and beyond:
                out.append(
                    JointAtStop(
                        coordinate.label,
                        float(x[i]),
                        float(bound),
                        side,
                        coordinate.unit,
                        squeeze_reached,
                    )
                )
    return out


def contacts_at_pad_ends(grasp: Grasp, q: FloatArray) -> list[ContactAtPadEnd]:
    """The contacts of ``q`` whose parameter ``s`` is at an end of the pad (or past it)."""
    q = np.asarray(q, dtype=float)
    state = grasp.state(q, order=1)
    out = []
    for contact in grasp.contacts:
        if not contact.n_coords:
            continue
        lo, hi = (float(b[0]) for b in contact.limits())
        s = float(q[contact.coords.start])
        tol = max(1e-7, STOP_TOLERANCE_REL * (hi - lo))
        if lo + tol < s < hi - tol:
            continue
        end = "start" if s <= lo + tol else "end"
        facing = unclipped_parameter(contact, state)
        overrun = max(0.0, facing - hi) if end == "end" else max(0.0, lo - facing)
        needed = hi + overrun if end == "end" else None
        out.append(
            ContactAtPadEnd(
                contact.pad.name, contact.pad.link, s, end, hi - lo, needed, float(overrun)
            )
        )
    return out


def unclipped_parameter(contact: Any, state: Any) -> float:
    """The pad parameter of the point nearest the object's centre, not clipped to the pad."""
    curve = contact.curve
    local = contact.object_centre_on_pad(state)
    if curve.rho == 0.0:
        d = local - curve.x0
        return float(d @ curve.t0) if curve.pad.shape == "flat" else 0.0
    d = local - curve.centre
    return curve.rho * float(np.arctan2(d @ curve.t0, d @ curve.n0))


def pad_gaps(grasp: Grasp, q: FloatArray) -> list[PadGap]:
    """The pads of ``q`` off the object's surface by more than :data:`GAP_TOLERANCE`, each with
    the object centre that fits every pad best (the mean of the centres each pad would put
    the object at, touching it along its normal)."""
    q = np.asarray(q, dtype=float)
    state = grasp.state(q, order=1)
    gaps = [float(c.gap(state)) for c in grasp.contacts]
    if all(abs(g) <= GAP_TOLERANCE for g in gaps):
        return []
    centre = np.asarray(state.position(grasp.contacts[0].object_frame), dtype=float)
    seen = []
    for contact, gap in zip(grasp.contacts, gaps, strict=True):
        seen.append(centre - gap * _outward_normal(contact, state, centre))
    fit = np.mean(seen, axis=0)
    if grasp.hand.motion == "planar":
        fit[2] = 0.0
    moved = float(np.linalg.norm(fit - centre)) > GAP_TOLERANCE
    xyz = (float(fit[0]), float(fit[1]), float(fit[2])) if moved else None
    return [
        PadGap(c.pad.name, g, xyz)
        for c, g in zip(grasp.contacts, gaps, strict=True)
        if abs(g) > GAP_TOLERANCE
    ]


def _outward_normal(contact: object, state: object, centre: FloatArray) -> FloatArray:
    """The unit direction from the pad toward the object's centre (the pad's normal, or the
    centre's direction for a point pad): moving the centre by ``−gap`` along it closes the
    gap."""
    curve = contact.curve  # type: ignore[attr-defined]
    rotation = state.rotation(contact.pad_frame)  # type: ignore[attr-defined]
    origin = state.position(contact.pad_frame)  # type: ignore[attr-defined]
    local = rotation.T @ (centre - origin)
    s = curve.closest_parameter(local)
    point = origin + rotation @ curve.point(s)
    pad = contact.pad  # type: ignore[attr-defined]
    if pad.shape == "sphere" and pad.radius == 0.0:
        d = centre - point
        norm = float(np.linalg.norm(d))
        if norm > 0.0:
            return np.asarray(d / norm)
    return np.asarray(rotation @ curve.normal(s))


def _pad_spread(grasp: Grasp, theta: FloatArray) -> tuple[float, FloatArray, FloatArray] | None:
    """The smallest distance [m] between two pads, measured between their middle points
    (minus their radii), with the hand at ``theta``, and those two points (world);
    ``None`` for fewer than two pads."""
    if len(grasp.contacts) < 2:
        return None
    q = grasp.initial_guess_zero()
    q[: grasp.n_theta] = theta
    state = grasp.state(q, order=1)
    points = []
    for contact in grasp.contacts:
        curve = contact.curve
        middle = 0.5 * curve.length
        points.append((state.point(contact.pad_frame, curve.point(middle)), curve.rho))
    best: tuple[float, FloatArray, FloatArray] | None = None
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            (a, ra), (b, rb) = points[i], points[j]
            distance = float(np.linalg.norm(a - b)) - ra - rb
            if best is None or distance < best[0]:
                best = (distance, a, b)
    return best


def object_size_causes(grasp: Grasp, q: FloatArray) -> list[ObjectTooLarge | ObjectTooSmall]:
    """Whether the object is larger than the hand's opening or smaller than its closed gap.

    *Too large*: a pad overlaps the object at ``q`` and the object is wider than the hand's
    opening, the widest spread of the pads over a few postures (the start posture, every joint
    at its lower limit, every joint at its upper limit, and ``q``). *Too small*: a pad does not
    reach the object at ``q``, the fingers have closed onto stops they did not start on (they
    can close no further), and the gap left between the pads is wider than the object.
    Fewer than two pads: neither is decided.
    """
    q = np.asarray(q, dtype=float)
    closest = _pad_spread(grasp, q[: grasp.n_theta])
    if closest is None:
        return []
    here = closest[0]
    state = grasp.state(q, order=1)
    gaps = [float(c.gap(state)) for c in grasp.contacts]
    diameter = grasp.obj.diameter
    lo, hi = grasp.hand.theta_limits()
    start = grasp.initial_guess()[: grasp.n_theta]
    if min(gaps) < -GAP_TOLERANCE:
        postures = [start] + [np.where(np.isfinite(b), b, start) for b in (lo, hi)]
        spreads = [here] + [s[0] for s in map(lambda p: _pad_spread(grasp, p), postures) if s]
        opening = max(spreads)
        if diameter > opening + GAP_TOLERANCE:
            return [ObjectTooLarge(diameter, opening)]
    start_q = grasp.initial_guess_zero()
    start_q[: grasp.n_theta] = start
    started_on = {(s.label, s.side) for s in joints_at_stops(grasp, start_q)}
    closed_onto_stops = any((s.label, s.side) not in started_on for s in joints_at_stops(grasp, q))
    if max(gaps) > GAP_TOLERANCE and closed_onto_stops and diameter < here - GAP_TOLERANCE:
        return [ObjectTooSmall(diameter, here)]
    return []


def diagnose(grasp: Grasp, q: FloatArray, *, squeeze_reached: float | None = None) -> Diagnosis:
    """The physical causes that stand in the way of an equilibrium at configuration ``q``.

    Args:
        grasp: The grasp (its contacts' references as the failed solve had them).
        q: A configuration of the grasp: the last iterate of the failed solve, or the last
            equilibrium reached on the way.
        squeeze_reached: The largest squeeze [m] at which an equilibrium was found, if the
            caller knows it: it becomes the fix for a joint on its stop.

    Returns:
        The causes, most fundamental first: the object's size against the hand, pads off the
        object, joints on their stops, contacts at the ends of their pads. Empty if none of
        them is found at ``q``.
    """
    q = np.asarray(q, dtype=float)
    causes: list[Cause] = []
    causes.extend(object_size_causes(grasp, q))
    causes.extend(pad_gaps(grasp, q))
    if causes and isinstance(causes[0], ObjectTooLarge | ObjectTooSmall):
        return Diagnosis(tuple(causes))  # the size is the cause: stops there are its effect
    causes.extend(joints_at_stops(grasp, q, squeeze_reached=squeeze_reached))
    causes.extend(contacts_at_pad_ends(grasp, q))
    return Diagnosis(tuple(causes))
