"""Plugin registries: contact models, joint models and tendon routes.

Each family is an entry-point group. Built-in plugins are registered in underact's own
``pyproject.toml`` exactly as a third-party distribution would register its own::

    [project.entry-points."underact.contacts"]
    rolling = "underact.plugins.contacts.rolling:PlanarRolling"

A registry maps a plugin name to its class, loading entry points on first use. Tests and
applications may also call :meth:`Registry.register` directly. Every plugin derives from
:class:`underact.plugins.base.Plugin` (``docs/plugins.md``), and the derivative and batch tests
iterate over these registries, so an installed plugin is checked like the built-ins.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from underact.errors import InvalidArgumentError, UnderactError, UnknownNameError
from underact.units import SI_SYMBOL, parse_quantity

if TYPE_CHECKING:
    from underact.plugins.contacts.base import ContactModel
    from underact.plugins.joints.base import JointPlugin
    from underact.plugins.tendons.base import TendonRoute


class PluginLoadError(UnderactError):
    """An installed plugin's entry point could not be imported."""


T = TypeVar("T")

#: Entry-point group of each plugin family.
GROUPS = {
    "contact": "underact.contacts",
    "joint": "underact.joints",
    "tendon": "underact.tendons",
}


class Registry(Generic[T]):
    """Name → plugin class for one family, filled from the family's entry-point group."""

    def __init__(self, family: str) -> None:
        self.family = family
        self.group = GROUPS[family]
        self._classes: dict[str, type[T]] = {}
        self._loaded = False

    def _load(self) -> None:
        if self._loaded:
            return
        for ep in entry_points(group=self.group):
            if ep.name in self._classes:
                continue
            try:
                self._classes[ep.name] = ep.load()
            except Exception as exc:  # a broken plugin must say so, not vanish
                raise PluginLoadError(
                    f"{self.family} plugin {ep.name!r} ({ep.value}, entry point group "
                    f"{self.group}) failed to load: {type(exc).__name__}: {exc}"
                ) from exc
        self._loaded = True

    def register(self, name: str, cls: type[T]) -> None:
        """Register ``cls`` under ``name`` (replacing nothing: duplicate names raise)."""
        self._load()
        if name in self._classes and self._classes[name] is not cls:
            raise InvalidArgumentError(f"{self.family} plugin {name!r} is already registered")
        self._classes[name] = cls

    def unregister(self, name: str) -> None:
        """Remove ``name`` (for tests)."""
        self._classes.pop(name, None)

    def get(self, name: str) -> type[T]:
        """The class registered as ``name``; raises :class:`UnknownNameError` listing all."""
        self._load()
        try:
            return self._classes[name]
        except KeyError:
            raise UnknownNameError(f"{self.family} model", name, self.names()) from None

    def names(self) -> list[str]:
        """Registered names, sorted."""
        self._load()
        return sorted(self._classes)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._classes

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def reload(self) -> None:
        """Forget what was loaded and read the entry points again (after ``sys.path`` changes)."""
        self._classes.clear()
        self._loaded = False


@dataclass(frozen=True)
class Param:
    """One parameter of a plugin, as written in a hand annotation.

    Attributes:
        name: Attribute name in the annotation element.
        dimension: Unit dimension (a key of :data:`underact.units.UNITS`); values may carry a
            unit suffix (``9mm``) and are stored in SI.
        doc: One line saying what the parameter is.
        required: Whether the attribute must be given.
        default: Value used when it is not given (SI).
        kind: ``scalar``, ``integer`` or ``vector3`` (three numbers separated by spaces).
        positive: Value must be > 0.
        minimum: Smallest allowed value (inclusive), if any.
        plausible_max: Largest value plausible for a robot hand (SI); larger values are refused
            with a hint about units (a 9 m pulley was meant to be 9 mm).
    """

    name: str
    dimension: str
    doc: str
    required: bool = True
    default: float | int | tuple[float, float, float] | None = None
    kind: str = "scalar"
    positive: bool = False
    minimum: float | None = None
    plausible_max: float | None = None

    def parse(self, text: str) -> float | int | tuple[float, float, float]:
        """Parse attribute text into an SI value; raise :class:`InvalidArgumentError` if invalid."""
        if self.kind == "vector3":
            parts = text.split()
            if len(parts) != 3:
                raise InvalidArgumentError(
                    f"{self.name}={text!r}: expected three numbers separated by spaces"
                )
            x, y, z = (parse_quantity(p, self.dimension, what=self.name) for p in parts)
            if self.positive and math.sqrt(x * x + y * y + z * z) == 0.0:
                raise InvalidArgumentError(f"{self.name}={text!r}: the vector must not be zero")
            return (x, y, z)
        value = parse_quantity(text, self.dimension, what=self.name)
        self.check(value)
        if self.kind == "integer":
            if value != int(value):
                raise InvalidArgumentError(f"{self.name}={text!r}: expected a whole number")
            return int(value)
        return value

    def check(self, value: float) -> None:
        """Raise :class:`InvalidArgumentError` if ``value`` (SI) is out of range."""
        unit = SI_SYMBOL[self.dimension]
        unit_txt = f" {unit}" if unit else ""
        if self.positive and not value > 0.0:
            raise InvalidArgumentError(f"{self.name}={value:g}{unit_txt}: must be > 0")
        if self.minimum is not None and value < self.minimum:
            raise InvalidArgumentError(
                f"{self.name}={value:g}{unit_txt}: must be ≥ {self.minimum:g}{unit_txt}"
            )
        if self.plausible_max is not None and abs(value) > self.plausible_max:
            hint = ""
            if self.dimension == "length":
                hint = f"; did you mean {value:g}mm? (annotations are SI unless suffixed)"
            raise InvalidArgumentError(
                f"{self.name}={value:g}{unit_txt} is implausible for a robot hand "
                f"(at most {self.plausible_max:g}{unit_txt}){hint}"
            )


def parse_params(
    params: tuple[Param, ...], attributes: dict[str, str], *, element: str
) -> tuple[dict[str, Any], list[str]]:
    """Parse ``attributes`` against a plugin's ``params`` schema.

    Returns the SI values (defaults filled in) and the list of problems found (each one
    line naming the attribute, what was wrong and what is allowed). Unknown attributes are
    problems too.
    """
    known = {p.name: p for p in params}
    values: dict[str, Any] = {}
    problems: list[str] = []
    for key, text in attributes.items():
        if key not in known:
            problems.append(
                f"unknown attribute {key!r}; allowed: {', '.join(sorted(known)) or '(none)'}"
            )
            continue
        try:
            values[key] = known[key].parse(text)
        except InvalidArgumentError as exc:
            problems.append(str(exc))
    for p in params:
        if p.name not in values and p.name not in attributes:
            if p.required:
                problems.append(f"missing required attribute {p.name!r} ({p.doc})")
            elif p.default is not None:
                values[p.name] = p.default
    return values, problems


#: Contact models (base class :class:`~underact.plugins.contacts.base.ContactModel`).
contacts: Registry[ContactModel] = Registry("contact")
#: Joint plugins (base class :class:`~underact.plugins.joints.base.JointPlugin`).
joints: Registry[JointPlugin] = Registry("joint")
#: Tendon routes (base class :class:`~underact.plugins.tendons.base.TendonRoute`).
tendons: Registry[TendonRoute] = Registry("tendon")
