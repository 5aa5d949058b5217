"""Object shapes held by a hand: ``cylinder:diameter=25mm``, ``sphere:diameter=40mm``.

A planar grasp sees the object as a disc of the shape's radius in the palm's x–y plane
(a cylinder's axis is the plane normal). A spatial grasp uses the full surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from underact.errors import InvalidArgumentError
from underact.units import parse_quantity

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ObjectShape:
    """A rigid object shape.

    Attributes:
        kind: ``cylinder`` or ``sphere``.
        radius: Radius [m].
        length: Axial length of a cylinder [m] (for drawing; 0 for a sphere).
    """

    kind: str
    radius: float
    length: float = 0.0

    @property
    def diameter(self) -> float:
        """Diameter [m]."""
        return 2.0 * self.radius

    def to_dict(self) -> dict[str, float | str]:
        """The shape in SI (``kind``, ``radius`` [m], ``length`` [m]), as reports and map files
        store it."""
        return {"kind": self.kind, "radius": self.radius, "length": self.length}

    @classmethod
    def from_dict(cls, data: object) -> ObjectShape:
        """The shape :meth:`to_dict` wrote, checked (``data`` may come from a file).

        Raises:
            InvalidArgumentError: not a dict, an unknown kind, a radius that is not a positive
                length below :data:`MAX_RADIUS`, a length that is negative or 10 m or more.
        """
        if not isinstance(data, dict):
            raise _object_error(f"object {data!r}: expected a dict with kind, radius, length")
        kind = data.get("kind")
        if kind not in SHAPES:
            raise _object_error(f"object kind {kind!r}: allowed: {', '.join(SHAPES)}")
        values: dict[str, float] = {}
        for name, upper in (("radius", MAX_RADIUS), ("length", 10.0)):
            value = data.get(name, 0.0)
            if (
                not isinstance(value, int | float)
                or isinstance(value, bool)
                or not 0.0 <= value < upper
                or (name == "radius" and value == 0.0)
            ):
                raise _object_error(
                    f"object {name} {value!r}: allowed: a number of metres in "
                    f"{'(0' if name == 'radius' else '[0'}, {upper:g})"
                )
            values[name] = float(value)
        length = values["length"] if kind == "cylinder" else 0.0
        return cls(str(kind), values["radius"], length)

    def spec(self) -> str:
        """The shape as the CLI writes it, e.g. ``cylinder:diameter=25mm``."""
        text = f"{self.kind}:diameter={self.diameter * 1e3:g}mm"
        if self.kind == "cylinder":
            text += f",length={self.length * 1e3:g}mm"
        return text

    def project_to_surface(self, local: FloatArray) -> FloatArray:
        """The surface point [m, object frame] nearest the direction of ``local`` from the centre.

        Sphere: ``R · local/|local|``. Cylinder (axis z): the radial part scaled to ``R``, the
        axial part kept (clamped to the half length).
        """
        local = np.asarray(local, dtype=float)
        if self.kind == "sphere":
            norm = float(np.linalg.norm(local))
            direction = local / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
            return self.radius * direction
        radial = np.array([local[0], local[1], 0.0])
        norm = float(np.linalg.norm(radial))
        radial = radial / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
        axial = float(np.clip(local[2], -0.5 * self.length, 0.5 * self.length))
        return self.radius * radial + np.array([0.0, 0.0, axial])

    def outward_normal(self, surface_point: FloatArray) -> FloatArray:
        """Outward unit normal [object frame] at a surface point."""
        p = np.asarray(surface_point, dtype=float)
        if self.kind == "cylinder":
            p = np.array([p[0], p[1], 0.0])
        return p / np.linalg.norm(p)


SHAPES = ("cylinder", "sphere")

#: Largest radius [m] taken for a hand-held object: beyond it, a unit slip is likelier.
MAX_RADIUS = 0.5


def parse_object(text: str) -> ObjectShape:
    """Parse ``KIND:key=value[,key=value]`` (e.g. ``cylinder:diameter=25mm``).

    Keys: ``diameter`` or ``radius`` (one of them, a length > 0), and for a cylinder
    ``length`` (default: the diameter). Lengths take unit suffixes; no suffix means metres.

    Raises:
        InvalidArgumentError: naming what was wrong and what is allowed.
    """
    kind, sep, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind not in SHAPES:
        raise _object_error(
            f"object {text!r}: unknown shape {kind!r}; allowed: "
            + ", ".join(f"{s}:diameter=25mm" for s in SHAPES)
        )
    if not sep or not rest.strip():
        raise _object_error(f"object {text!r}: give the size, e.g. {kind}:diameter=25mm")
    values: dict[str, float] = {}
    allowed = ("diameter", "radius", "length") if kind == "cylinder" else ("diameter", "radius")
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        key = key.strip().lower()
        if not eq:
            raise _object_error(
                f"object {text!r}: {item!r} is not key=value; allowed keys: {', '.join(allowed)}"
            )
        if key not in allowed:
            raise _object_error(
                f"object {text!r}: unknown key {key!r} for a {kind}; allowed: {', '.join(allowed)}"
            )
        if key in values:
            raise _object_error(f"object {text!r}: {key!r} given twice")
        try:
            values[key] = parse_quantity(value, "length", what=f"object {key}")
        except InvalidArgumentError as exc:
            raise _object_error(str(exc)) from None
        if not values[key] > 0.0:
            raise _object_error(f"object {text!r}: {key} must be > 0")
    if ("diameter" in values) == ("radius" in values):
        raise _object_error(f"object {text!r}: give exactly one of diameter= and radius=")
    radius = values["radius"] if "radius" in values else 0.5 * values["diameter"]
    if radius >= MAX_RADIUS:
        raise _object_error(
            f"object {text!r}: a radius of {radius:g} m is implausible for a hand-held object; "
            "did you mean mm? (no suffix means metres; write e.g. diameter=25mm)"
        )
    length = values.get("length", 2.0 * radius) if kind == "cylinder" else 0.0
    return ObjectShape(kind, radius, length)


def _object_error(message: str) -> InvalidArgumentError:
    return InvalidArgumentError(message, parameter="object")
