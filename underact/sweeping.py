r"""Design sweeps: many variants of one hand, each grasped, reported and mapped, on Dask.

A *design* gives a value to each varied parameter. Parameters are addressed as

* ``object.diameter`` — the object's diameter [m];
* ``squeeze`` — the initial grasp's input change past first contact [m, or rad for a hand
  whose inputs are all angles (fixed tendons over hinges, synergies): ``squeeze=0.01rad:0.04rad:4``;
  a length is refused there, as an angle is for a hand with tendon lengths];
* ``ELEMENT.NAME.ATTRIBUTE`` — a numeric attribute of an annotation element:
  ``spring.f1_proximal.stiffness`` (a joint model, named by its joint),
  ``pulley.f1_tendon.f1_distal.radius`` (a pulley, named by its tendon and joint),
  ``tendon.f1_tendon.rest_length``, ``pad.f1_pad.length``; a ``*`` in a name is a glob and
  applies the one value to every match (``spring.f*_proximal.stiffness``);
* ``xacro.ARG`` — an argument a ``<xacro:arg>`` of a hand given as a ``.xacro`` file declares
  (a link length): the xacro is expanded again for each design with ``$(arg ARG)`` set, by
  underact's own expander (never xacro's ``eval``).

Values are ``LO:HI:N`` (``N`` evenly spaced values, the grid is the product over parameters) or,
with ``samples``, ``LO:HI`` (a Latin hypercube of ``samples`` designs, scipy.stats.qmc), each
with a unit suffix of the attribute's dimension (``20mN*m/rad``, ``4mm``).

Each design is applied to the hand's annotation XML (never to a parsed model), the hand is
built and validated from that text, and one row is computed (:func:`evaluate_design`): the
initial grasp's report (stability, friction cost, smallest eigenvalue of ``Zᵀ S Z``, the
diagonal of ``C``, ``M``) and the map of its reachable poses (stable and physically possible
nodes, area of the x–y workspace, extents, friction range) — or the design's error in one line.

Designs run as tasks on Dask distributed: an embedded ``LocalCluster`` (one single-threaded
worker process per core, BLAS pinned to one thread) or an existing scheduler. The output file
(Parquet or CSV, units in its metadata) is rewritten atomically as results arrive and is
resumable: designs already in it are skipped. Dask is imported only inside the functions that
run a sweep.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from underact.description import trusted_mesh_folders
from underact.errors import HandDescriptionError, InvalidArgumentError, UnderactError
from underact.files import atomic_write
from underact.grasping import DEFAULT_SQUEEZE, MAX_SQUEEZE, input_dimension
from underact.objects import MAX_RADIUS as MAX_OBJECT_RADIUS
from underact.units import SI_SYMBOL, UNITS, parse_quantity

if TYPE_CHECKING:
    from lxml import etree

    from underact.description._xacro import XacroSource
    from underact.model import HandModel
    from underact.objects import ObjectShape

#: Version of the sweep file layout.
SWEEP_FORMAT_VERSION = 1

#: Largest number of designs in one sweep (a grid grows as a product: a typo in ``N`` should
#: be refused, not run for a month).
MAX_DESIGNS = 100_000

#: Seconds between rewrites of the output file while results arrive (and always at the end).
SAVE_EVERY = 5.0

#: Times Dask re-runs a design whose task raised (a design's own failure is a row, so this is
#: for a lost worker or connection); a design whose worker died is re-run by the scheduler too.
RETRIES = 2

#: Seconds to wait for a worker to join an existing scheduler before giving up.
WORKER_WAIT = 60.0

#: Error types of rows that say nothing about the design (a worker lost for good, a cancelled
#: task): a resumed sweep computes those designs again.
INFRASTRUCTURE_ERRORS = ("KilledWorker", "CancelledError", "CommClosedError", "TimeoutError")

#: Environment that pins BLAS and OpenMP to one thread in each worker process: one process per
#: core, so threaded BLAS would only oversubscribe the cores.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: Addresses that are not annotation attributes.
OBJECT_DIAMETER = "object.diameter"
SQUEEZE = "squeeze"
#: The head of the addresses of xacro arguments (``xacro.ARG``).
XACRO = "xacro"

_NAMESPACE = "urn:underact:hand:1"
_ADDRESS = re.compile(r"^[A-Za-z_][\w.*-]*$")
_ADDRESS_PART = re.compile(r"^[\w*-]+$")
_SUFFIX = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*([A-Za-z*/^0-9·]*)\s*$")
_SCHEDULER = re.compile(r"^(tcp|tls)://[\w.\-\[\]:]+:\d{1,5}$")


# ---------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Variation:
    """One varied parameter: its address, dimension and range.

    Attributes:
        address: What varies (``spring.f*_proximal.stiffness``), the name of its column.
        dimension: Its unit dimension (a key of :data:`underact.units.UNITS`).
        lo: Smallest value (SI).
        hi: Largest value (SI).
        count: Number of grid values, or ``None`` for a Latin hypercube's ``LO:HI``.
        integer: The attribute takes whole numbers (values are rounded).
    """

    address: str
    dimension: str
    lo: float
    hi: float
    count: int | None
    integer: bool = False

    @property
    def unit(self) -> str:
        """The SI unit of its values."""
        return SI_SYMBOL[self.dimension] or "1"

    def grid(self) -> list[float]:
        """The ``count`` evenly spaced values from ``lo`` to ``hi``."""
        n = self.count or 1
        values = [float(v) for v in np.linspace(self.lo, self.hi, n)] if n > 1 else [self.lo]
        return [float(round(v)) for v in values] if self.integer else values

    def scale(self, unit_interval: float) -> float:
        """The value at ``unit_interval`` ∈ [0, 1] of the range (a hypercube's coordinate)."""
        value = self.lo + (self.hi - self.lo) * unit_interval
        return float(round(value)) if self.integer else float(value)


def parse_variation(
    text: str,
    hand: HandModel,
    *,
    sampled: bool = False,
    what: str = "vary",
    allow_outside_includes: bool = False,
) -> Variation:
    """``NAME=LO:HI:N`` (or ``NAME=LO:HI`` when ``sampled``) → a :class:`Variation`.

    The address is resolved against ``hand``'s annotations, so a name that matches nothing or
    an attribute that does not exist is refused here, listing what exists. ``xacro.ARG`` must
    be declared by a ``<xacro:arg>`` of the ``.xacro`` file ``hand`` was loaded from (read
    again, its includes allowed outside its folder if ``allow_outside_includes``); its values'
    unit suffixes give its dimension (none: a plain number, passed as it is).

    Raises:
        InvalidArgumentError: naming ``what`` and the text.
    """
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        form = "NAME=LO:HI" if sampled else "NAME=LO:HI:N"
        raise InvalidArgumentError(f"{what} {text!r}: expected {form} (e.g. squeeze=1mm:3mm:5)")
    parts = [p.strip() for p in values.split(":")]
    if name.split(".", 1)[0] == XACRO:
        dimension = _xacro_dimension(name, parts[:2], hand, what, allow_outside_includes)
        integer = False
    else:
        dimension, integer = _dimension(name, hand, what)
    if sampled and len(parts) != 2:
        raise InvalidArgumentError(
            f"{what} {text!r}: with samples give NAME=LO:HI (the hypercube draws the values)"
        )
    if not sampled and len(parts) != 3:
        raise InvalidArgumentError(
            f"{what} {text!r}: expected NAME=LO:HI:N (N values from LO to HI; or give samples "
            "for a Latin hypercube over NAME=LO:HI)"
        )
    if name == SQUEEZE and dimension == "angle":
        for part in parts[:2]:
            try:
                parse_quantity(part, "angle", what=what)
            except InvalidArgumentError:
                raise InvalidArgumentError(
                    f"{what} {text!r}: the inputs of hand {hand.description.name!r} are angles "
                    "(rad); give the squeeze as angles, e.g. squeeze=0.01rad:0.04rad:4"
                ) from None
    lo, hi = (parse_quantity(p, dimension, what=f"{what} {name}") for p in parts[:2])
    count: int | None = None
    if not sampled:
        if not re.fullmatch(r"\d{1,6}", parts[2]) or int(parts[2]) < 1:
            raise InvalidArgumentError(
                f"{what} {text!r}: N {parts[2]!r} must be a whole number of values ≥ 1"
            )
        count = int(parts[2])
        if count == 1 and lo != hi:
            raise InvalidArgumentError(f"{what} {text!r}: one value needs LO = HI")
    if lo > hi:
        raise InvalidArgumentError(f"{what} {text!r}: LO must not exceed HI")
    limits = {OBJECT_DIAMETER: 2.0 * MAX_OBJECT_RADIUS, SQUEEZE: MAX_SQUEEZE}
    if name in limits and not (lo > 0.0 and hi < limits[name]):
        allowed = (
            f"(0, {limits[name]:g}) rad"
            if dimension == "angle"
            else f"(0, {limits[name] * 1e3:g}) mm"
        )
        raise InvalidArgumentError(f"{what} {text!r}: {name} must lie in {allowed}")
    return Variation(name, dimension, lo, hi, count, integer)


def _squeeze_unit(hand: HandModel) -> str:
    return "rad" if input_dimension(hand) == "angle" else "m"


def _dimension(address: str, hand: HandModel, what: str) -> tuple[str, bool]:
    """The dimension of the parameter ``address`` (and whether it is an integer)."""
    if not _ADDRESS.match(address):
        raise InvalidArgumentError(
            f"{what} {address!r}: an address is object.diameter, squeeze or "
            "ELEMENT.NAME.ATTRIBUTE (letters, digits, _, -, and * as a glob in names)"
        )
    if address == OBJECT_DIAMETER:
        return "length", False
    if address == SQUEEZE:
        return input_dimension(hand), False
    head = address.split(".", 1)[0]
    if head == "object":
        raise InvalidArgumentError(
            f"{what} {address!r}: of the object only object.diameter can be varied"
        )
    root = annotation_root(hand.description.urdf_xml, _sidecar_bytes(hand))
    targets, spec = _resolve(root, address, what)
    del targets
    return spec


def _xacro_dimension(
    address: str, texts: Sequence[str], hand: HandModel, what: str, allow_outside: bool
) -> str:
    """Check that ``xacro.ARG`` names an argument the hand's xacro declares; the dimension of
    its values is that of their unit suffixes (``45mm``: length; none: a plain number)."""
    argument = address.split(".", 1)[1] if "." in address else ""
    source = xacro_source(hand, what=f"{what} {address!r}", allow_outside_includes=allow_outside)
    if argument not in source.arguments:
        declared = ", ".join(source.arguments) or "none"
        raise InvalidArgumentError(
            f"{what} {address!r}: {hand.description.urdf_path} declares no xacro argument "
            f"{argument!r}; declared <xacro:arg> names: {declared}"
        )
    dimensions = set()
    for text in texts:
        match = _SUFFIX.match(text.replace("·", "*"))
        suffix = match.group(1) if match else ""
        if suffix:
            found = [d for d, units in UNITS.items() if suffix in units]
            if not found:
                raise InvalidArgumentError(
                    f"{what} {address!r}: unit {suffix!r} in {text!r} is not one underact knows "
                    "(a length: m, cm, mm, um, in; an angle: rad, mrad, deg; or no suffix)"
                )
            dimensions.add(found[0])
    if len(dimensions) > 1:
        raise InvalidArgumentError(
            f"{what} {address!r}: LO and HI have units of different kinds "
            f"({', '.join(sorted(dimensions))})"
        )
    return dimensions.pop() if dimensions else "dimensionless"


def xacro_source(
    hand: HandModel, *, what: str = "xacro", allow_outside_includes: bool = False
) -> XacroSource:
    """The arguments and the content digest of the ``.xacro`` file ``hand`` was loaded from
    (read and checked again, its includes allowed as when it was loaded).

    Raises:
        InvalidArgumentError: the hand was not given as a ``.xacro`` file, or it cannot be
            read again.
    """
    from underact.description._problems import ProblemLog
    from underact.description._xacro import is_xacro, read_xacro_source

    path = hand.description.urdf_path
    if not is_xacro(path):
        raise InvalidArgumentError(
            f"{what}: hand {hand.description.name!r} was loaded from {path.name}, not from a "
            ".xacro file; xacro arguments vary a hand given as its .xacro (e.g. "
            "hands/ihy/ihy-pinch.urdf.xacro)"
        )
    log = ProblemLog()
    source = read_xacro_source(
        path, str(path), log, package_dirs=(), allow_outside_includes=allow_outside_includes
    )
    if source is None:
        raise InvalidArgumentError(f"{what}: " + _problems_line(log.problems))
    return source


def expand_design_xacro(
    xacro_file: str, arguments: dict[str, float], *, allow_outside_includes: bool = False
) -> bytes:
    """The URDF text of the xacro hand ``xacro_file`` expanded with each argument set to its
    SI value (``$(arg NAME)`` reads ``repr(value)``), by underact's checked expander (every
    ``${...}`` evaluated by underact's grammar, never by xacro's ``eval``).

    Raises:
        InvalidArgumentError: an argument not declared, or the expansion refused or failed
            (every problem, one line).
    """
    from underact.description._problems import ProblemLog
    from underact.description._xacro import expand_xacro

    log = ProblemLog()
    path = Path(xacro_file)
    text = {name: repr(float(value)) for name, value in arguments.items()}
    expanded = expand_xacro(
        path,
        xacro_file,
        log,
        package_dirs=(),
        allow_outside_includes=allow_outside_includes,
        arguments=text,
    )
    if expanded is None:
        raise InvalidArgumentError("invalid hand: " + _problems_line(log.problems))
    return expanded


def _problems_line(problems: Sequence[Any]) -> str:
    return "; ".join(
        f"{p.file}{'' if p.line is None else f':{p.line}'}: {p.message}" for p in problems
    )


def _sidecar_bytes(hand: HandModel) -> bytes | None:
    return hand.description.annotations_xml


def annotation_root(urdf_xml: bytes, sidecar_xml: bytes | None) -> etree._Element:
    """The element holding the annotations: the sidecar's root, or the URDF's ``<robot>``."""
    from lxml import etree

    from underact.description._xml import safe_parser

    return etree.fromstring(sidecar_xml if sidecar_xml is not None else urdf_xml, safe_parser())


def _local(element: etree._Element) -> str | None:
    """The local name of an underact element (``None`` for any other node)."""
    tag = element.tag
    if not isinstance(tag, str) or not tag.startswith("{" + _NAMESPACE + "}"):
        return None
    return tag.split("}", 1)[1]


def _elements(root: etree._Element) -> dict[str, list[tuple[tuple[str, ...], etree._Element]]]:
    """Annotation elements by tag, each with its names (a pulley: its tendon's, its joint)."""
    out: dict[str, list[tuple[tuple[str, ...], etree._Element]]] = {}
    for element in root:
        tag = _local(element)
        if tag is None:
            continue
        own = element.get("name") or element.get("joint") or ""
        out.setdefault(tag, []).append(((own,), element))
        if tag == "tendon":
            for child in element:
                child_tag = _local(child)
                if child_tag is not None:
                    names = (own, child.get("joint") or child.get("link") or "")
                    out.setdefault(child_tag, []).append((names, child))
    return out


def _numeric_params(tag: str, element: etree._Element) -> dict[str, Any]:
    """The numeric scalar (and integer) attributes the schema allows on ``element``."""
    from underact import registry
    from underact.description.schema import BUILTIN_ELEMENTS, GENERIC_JOINT_TAG
    from underact.description.schema import joint_model_elements as joint_tags
    from underact.registry import Param

    params: tuple[Any, ...] = ()
    if tag in BUILTIN_ELEMENTS:
        params = BUILTIN_ELEMENTS[tag].attributes
        if tag == "tendon":
            route = element.get("route")
            if route and route in registry.tendons.names():
                params += tuple(getattr(registry.tendons.get(route), "params", ()))
    else:
        model = element.get("model") if tag == GENERIC_JOINT_TAG else joint_tags().get(tag)
        if model and model in registry.joints.names():
            params = tuple(registry.joints.get(model).params)
    return {p.name: p for p in params if isinstance(p, Param) and p.kind in ("scalar", "integer")}


def _glob(pattern: str) -> re.Pattern[str]:
    return re.compile(".*".join(re.escape(part) for part in pattern.split("*")) + r"\Z")


def _resolve(
    root: etree._Element, address: str, what: str
) -> tuple[list[etree._Element], tuple[str, bool]]:
    """The elements ``address`` reaches and the attribute's (dimension, integer).

    Raises:
        InvalidArgumentError: no such element, no element of that name, no such attribute —
            listing what exists.
    """
    parts = address.split(".")
    by_tag = _elements(root)
    extras = f"{OBJECT_DIAMETER}, {SQUEEZE}"
    tag = parts[0]
    if tag not in by_tag:
        tags = ", ".join(sorted(by_tag)) or "none"
        raise InvalidArgumentError(
            f"{what} {address!r}: this hand has no <underact:{tag}>; elements: {tags} "
            f"(also {extras})"
        )
    candidates = by_tag[tag]
    depth = len(candidates[0][0])
    if len(parts) != depth + 2 or not all(_ADDRESS_PART.match(p) for p in parts[1:]):
        example = ".".join([tag, *("NAME" for _ in range(depth)), "ATTRIBUTE"])
        names = ", ".join(".".join(n) for n, _ in candidates)
        raise InvalidArgumentError(
            f"{what} {address!r}: a {tag} is addressed as {example}; {tag}s: {names}"
        )
    patterns = [_glob(p) for p in parts[1:-1]]
    matched = [
        e
        for names, e in candidates
        if all(p.match(n) for p, n in zip(patterns, names, strict=True))
    ]
    if not matched:
        names = ", ".join(".".join(n) for n, _ in candidates)
        raise InvalidArgumentError(
            f"{what} {address!r}: no <underact:{tag}> matches {'.'.join(parts[1:-1])!r}; "
            f"{tag}s: {names}"
        )
    attribute = parts[-1]
    dims: set[tuple[str, bool]] = set()
    for element in matched:
        params = _numeric_params(tag, element)
        if attribute not in params:
            allowed = ", ".join(sorted(params)) or "none"
            raise InvalidArgumentError(
                f"{what} {address!r}: <underact:{tag}> has no numeric attribute "
                f"{attribute!r}; numeric attributes: {allowed}"
            )
        p = params[attribute]
        if element.get(attribute) is None and p.default is None:
            given = ", ".join(a for a in sorted(params) if element.get(a) is not None)
            raise InvalidArgumentError(
                f"{what} {address!r}: {attribute} is not given on this <underact:{tag}> and "
                f"has no default (it may exclude one that is: {given or 'none'}); vary one "
                "the hand gives"
            )
        dims.add((p.dimension, p.kind == "integer"))
    if len(dims) != 1:
        raise InvalidArgumentError(
            f"{what} {address!r}: the matches have attributes of different units; name them apart"
        )
    return matched, dims.pop()


def designs(
    variations: Sequence[Variation], *, samples: int | None = None, seed: int = 0
) -> list[tuple[float, ...]]:
    """The designs: the grid over every variation, or ``samples`` Latin-hypercube draws.

    Raises:
        InvalidArgumentError: no variation, a parameter varied twice, too many designs.
    """
    if not variations:
        raise InvalidArgumentError("vary: give at least one NAME=LO:HI:N", parameter="vary")
    seen = [v.address for v in variations]
    for name in seen:
        if seen.count(name) > 1:
            raise InvalidArgumentError(f"vary: {name!r} is varied twice", parameter="vary")
    if samples is not None:
        if not 1 <= samples <= MAX_DESIGNS:
            raise InvalidArgumentError(
                f"samples {samples}: allowed 1 … {MAX_DESIGNS:,}", parameter="samples"
            )
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(variations), seed=seed).random(samples)
        return [
            tuple(v.scale(float(u)) for v, u in zip(variations, row, strict=True)) for row in unit
        ]
    total = math.prod(v.count or 1 for v in variations)
    if total > MAX_DESIGNS:
        raise InvalidArgumentError(
            f"vary: the grid has {total:,} designs; at most {MAX_DESIGNS:,} (use samples for "
            "a Latin hypercube)",
            parameter="vary",
        )
    return [tuple(d) for d in itertools.product(*(v.grid() for v in variations))]


# ---------------------------------------------------------------------- one design
@dataclass(frozen=True)
class SweepSetup:
    """Everything a worker needs for a design, picklable (no Pinocchio object inside).

    Attributes:
        hand_name: The hand's name (for the output's metadata).
        urdf_xml: The hand's (expanded) URDF text.
        sidecar_xml: Its sidecar annotations file, if it has one.
        hand_file: The hand's file, as problems name it.
        mesh_folders: The folders its meshes may be read from (its own and the trusted ones).
        obj: The object (``ObjectShape.to_dict()``).
        contacts: Contact types (one for all pads, or one per pad), or ``None``: the default.
        pads: Pads in contact, or ``None``: all.
        squeeze: Input change past first contact [m, or rad for angle inputs] (unless varied).
        map_step: Grid step of each map [m].
        alpha_range: Bounds on each tendon's change from the initial grasp [m].
        max_nodes: Largest map.
        max_friction: Nodes needing more friction are rejected, if given.
        variations: The varied parameters, in column order.
        xacro_file: The hand's ``.xacro`` file, expanded again for each design, when xacro
            arguments vary (it must be at this path on the workers too).
        xacro_sha256: Digest of that xacro and the files it includes.
        allow_outside_includes: Its includes may leave its folder (as when it was loaded).
    """

    hand_name: str
    urdf_xml: bytes
    sidecar_xml: bytes | None
    hand_file: str
    mesh_folders: tuple[str, ...]
    obj: dict[str, Any]
    contacts: tuple[str, ...] | None
    pads: tuple[str, ...] | None
    squeeze: float
    map_step: float
    alpha_range: tuple[float, float]
    max_nodes: int
    max_friction: float | None
    variations: tuple[Variation, ...]
    bodies: str = "contact"
    xacro_file: str | None = None
    xacro_sha256: str | None = None
    allow_outside_includes: bool = False

    def identity(self) -> dict[str, Any]:
        """What must match for a saved sweep to be resumed (all but the ranges)."""
        digest = hashlib.sha256(self.urdf_xml + b"\0" + (self.sidecar_xml or b"")).hexdigest()
        return {
            "hand": self.hand_name,
            "hand_sha256": digest,
            "object": self.obj,
            "contacts": None if self.contacts is None else list(self.contacts),
            "pads": None if self.pads is None else list(self.pads),
            "squeeze": self.squeeze,
            "map_step": self.map_step,
            "alpha_range": list(self.alpha_range),
            "max_nodes": self.max_nodes,
            "max_friction": self.max_friction,
            "parameters": [v.address for v in self.variations],
            **({} if self.xacro_sha256 is None else {"xacro_sha256": self.xacro_sha256}),
            # (the default left out: files written before the mode was recorded resume)
            **({} if self.bodies == "contact" else {"bodies": self.bodies}),
        }


def apply_design(
    urdf_xml: bytes, sidecar_xml: bytes | None, values: dict[str, float]
) -> tuple[bytes, bytes | None]:
    """The hand's texts with each annotation attribute in ``values`` set (SI, exactly).

    ``object.diameter``, ``squeeze`` and ``xacro.ARG`` are not annotations and are skipped
    here.
    """
    from lxml import etree

    root = annotation_root(urdf_xml, sidecar_xml)
    for address, value in values.items():
        if address in (OBJECT_DIAMETER, SQUEEZE) or _is_xacro_argument(address):
            continue
        elements, (_, integer) = _resolve(root, address, "vary")
        text = str(int(value)) if integer else repr(float(value))
        for element in elements:
            element.set(address.rsplit(".", 1)[1], text)
    text = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    return (urdf_xml, text) if sidecar_xml is not None else (text, None)


def _is_xacro_argument(address: str) -> bool:
    return address.startswith(XACRO + ".")


def hand_from_text(
    urdf_xml: bytes, sidecar_xml: bytes | None, mesh_folders: Sequence[str], name: str
) -> HandModel:
    """Build and validate a design's hand from its URDF text (and sidecar text), exactly as a
    hand file is validated (:func:`~underact.description.load_hand_from_text`); meshes only
    from ``mesh_folders``.

    Raises:
        InvalidArgumentError: the design makes the hand invalid (every problem, one line).
    """
    from underact.description import load_hand_from_text
    from underact.model import HandModel

    try:
        description = load_hand_from_text(
            urdf_xml, annotations_xml=sidecar_xml, name=name, mesh_folders=mesh_folders
        )
    except HandDescriptionError as exc:
        raise InvalidArgumentError(
            "invalid hand: " + "; ".join(f"{p.element}: {p.message}" for p in exc.problems)
        ) from None
    return HandModel(description)


def evaluate_design(setup: SweepSetup, values: Sequence[float]) -> dict[str, Any]:
    """One row: the design's parameters, its report and map metrics, or its error.

    Runs in a worker. Every exception becomes the row's ``error`` (one line) and
    ``error_type``: a design that fails never fails the sweep.
    """
    started, cpu = time.perf_counter(), time.process_time()
    design = {v.address: float(x) for v, x in zip(setup.variations, values, strict=True)}
    row: dict[str, Any] = dict(design)
    try:
        row.update(_metrics(setup, design))
        row["error"], row["error_type"] = "", ""
    except Exception as exc:
        if isinstance(exc, _NoEquilibrium):
            row.update(exc.metrics)
        message = " ".join(str(exc).split()) or type(exc).__name__
        row["error"], row["error_type"] = message, type(exc).__name__
    row["seconds"] = time.perf_counter() - started
    row["cpu_seconds"] = time.process_time() - cpu
    return row


def _metrics(setup: SweepSetup, design: dict[str, float]) -> dict[str, Any]:
    from underact.grasp import Grasp
    from underact.manifold import map_manifold
    from underact.objects import ObjectShape
    from underact.report import build_report

    urdf_xml = setup.urdf_xml
    arguments = {a.split(".", 1)[1]: v for a, v in design.items() if _is_xacro_argument(a)}
    if arguments:
        if setup.xacro_file is None:
            raise InvalidArgumentError("xacro arguments vary, but the sweep has no xacro file")
        urdf_xml = expand_design_xacro(
            setup.xacro_file, arguments, allow_outside_includes=setup.allow_outside_includes
        )
    urdf_xml, sidecar_xml = apply_design(urdf_xml, setup.sidecar_xml, design)
    hand = hand_from_text(urdf_xml, sidecar_xml, setup.mesh_folders, setup.hand_file)
    obj = ObjectShape.from_dict(setup.obj)
    if OBJECT_DIAMETER in design:
        obj = ObjectShape.from_dict({**setup.obj, "radius": design[OBJECT_DIAMETER] / 2.0})
    squeeze = design.get(SQUEEZE, setup.squeeze)
    if not 0.0 < squeeze < MAX_SQUEEZE:
        unit = _squeeze_unit(hand)
        raise InvalidArgumentError(
            f"squeeze {squeeze:g} {unit}: allowed (0, {MAX_SQUEEZE:g}) {unit}"
        )
    contacts = list(setup.contacts) if setup.contacts is not None else None
    pads = list(setup.pads) if setup.pads is not None else None
    grasp = Grasp(hand, obj, contacts, pads=pads, bodies=setup.bodies)
    report = build_report(grasp, squeeze=squeeze, rules=False)
    eq, stability = report.equilibrium, report.stability
    out: dict[str, Any] = {
        "equilibrium_status": eq.status,
        "stable": bool(stability.stable),
        "friction_cost": float(stability.friction_cost),
        "reduced_stiffness_min": _smallest_eigenvalue(stability.reduced_stiffness),
        "normal_force_min": min((f.normal for f in stability.forces), default=math.nan),
        "finger_clearance": math.nan
        if stability.finger_clearance is None
        else float(stability.finger_clearance[0]),
    }
    if report.sensitivity is not None:
        c, m = report.sensitivity.compliance, report.sensitivity.mobility
        for i, (r, col) in enumerate(zip(c.rows, c.cols, strict=True)):
            out[f"C.{r}.{col}"] = float(c.matrix[i, i])
        for i, r in enumerate(m.rows):
            for j, col in enumerate(m.cols):
                out[f"M.{r}.{col}"] = float(m.matrix[i, j])
    if not eq.converged:
        reached = report.initial.squeeze_reached
        angle = input_dimension(hand) == "angle"
        scale, unit = (1.0, "rad") if angle else (1e3, "mm")
        why = "; ".join(report.causes) or f"the solver stopped: {eq.reason}"
        raise _NoEquilibrium(
            f"no initial equilibrium at the {squeeze * scale:.3g} {unit} squeeze (one exists up "
            f"to {reached * scale:.3g} {unit}): {why}",
            out,
        )
    reachable = map_manifold(
        grasp,
        eq,
        step=setup.map_step,
        alpha_range=setup.alpha_range,
        max_nodes=setup.max_nodes,
        max_friction=setup.max_friction,
    )
    out.update(map_metrics(reachable))
    return out


class _NoEquilibrium(UnderactError):
    """The initial equilibrium was not found: the row keeps the report's metrics."""

    def __init__(self, message: str, metrics: dict[str, Any]) -> None:
        super().__init__(message)
        self.metrics = metrics


def _smallest_eigenvalue(matrix: np.ndarray) -> float:
    if matrix.size == 0:
        return math.nan
    return float(np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min())


def map_metrics(reachable: Any) -> dict[str, Any]:
    """The map's row metrics: node counts, workspace areas [m²], extents, friction range.

    Physically possible nodes are stable nodes whose bodies do not pass through each other
    (:attr:`~underact.manifold.ReachableMap.interpenetrating` false: a clearance of at least 0,
    or −``PENETRATION_TOL`` with body contacts, whose held contacts' gaps are 0 only to
    rounding; without collision geometry nothing is checked, and every stable node counts:
    :attr:`~underact.model.HandModel.body_coverage` says which bodies are unchecked);
    ``workspace_area_possible`` is the area of their mesh alone.
    """
    from dataclasses import replace

    summary = reachable.summary()
    stable = reachable.stable
    touching = reachable.interpenetrating
    possible = stable & ~touching
    only_possible = replace(reachable, reason=np.where(touching, "fingers", reachable.reason))
    out: dict[str, Any] = {
        "nodes_visited": int(summary["nodes"]["visited"]),
        "nodes_stable": int(stable.sum()),
        "nodes_possible": int(possible.sum()),
        "workspace_area": float(summary["area"]),
        "workspace_area_possible": float(only_possible.area()),
    }
    names = ("x", "y", "psi") if reachable.meta["motion"] == "planar" else ("x", "y", "z")
    for name in (*names, "rotation"):
        if name == "rotation" and reachable.meta["motion"] == "planar":
            continue
        ext = summary["extents"].get(name)
        out[f"{name}_min"] = math.nan if ext is None else float(ext["min"])
        out[f"{name}_max"] = math.nan if ext is None else float(ext["max"])
    fc = summary["friction_cost"]
    out["friction_min"] = math.nan if fc["min"] is None else float(fc["min"])
    out["friction_max"] = math.nan if fc["max"] is None else float(fc["max"])
    return out


# ---------------------------------------------------------------------- columns and units
#: Type of each fixed column: ``str``, ``bool``, ``int``; every other column is a float.
_TYPES = {
    "error": "str",
    "error_type": "str",
    "equilibrium_status": "str",
    "stable": "bool",
    "nodes_visited": "int",
    "nodes_stable": "int",
    "nodes_possible": "int",
}

_UNITS = {
    "error": "",
    "error_type": "",
    "equilibrium_status": "",
    "stable": "",
    "friction_cost": "1",
    "reduced_stiffness_min": "N·m/rad (mixed: smallest eigenvalue of Zᵀ S Z)",
    "normal_force_min": "N",
    "finger_clearance": "m",
    "nodes_visited": "count",
    "nodes_stable": "count",
    "nodes_possible": "count",
    "workspace_area": "m²",
    "workspace_area_possible": "m²",
    "x_min": "m",
    "x_max": "m",
    "y_min": "m",
    "y_max": "m",
    "z_min": "m",
    "z_max": "m",
    "psi_min": "rad",
    "psi_max": "rad",
    "rotation_min": "rad",
    "rotation_max": "rad",
    "friction_min": "1",
    "friction_max": "1",
    "seconds": "s",
    "cpu_seconds": "s",
}

_POSE_UNITS = {"x": "m", "y": "m", "z": "m", "psi": "rad", "rx": "rad", "ry": "rad", "rz": "rad"}
_INPUT_UNITS = {"fx": "N", "fy": "N", "fz": "N", "tau": "N·m", "tx": "N·m", "ty": "N·m"}


def column_unit(name: str, variations: Sequence[Variation] = ()) -> str:
    """The SI unit of column ``name`` (``C.x.fx`` is m/N; ``M.psi.f1_tendon`` rad/m)."""
    for v in variations:
        if v.address == name:
            return v.unit
    if name in _UNITS:
        return _UNITS[name]
    head, _, rest = name.partition(".")
    if head in ("C", "M") and "." in rest:
        row, col = rest.split(".", 1)
        top = _POSE_UNITS.get(row, "?")
        bottom = _INPUT_UNITS.get(col, "N·m") if head == "C" else "m"
        return f"{top}/({bottom})" if "·" in bottom else f"{top}/{bottom}"
    return ""


def _column_order(rows: Sequence[dict[str, Any]], variations: Sequence[Variation]) -> list[str]:
    """Parameters, error, report metrics, ``C`` and ``M`` entries, map metrics, seconds."""
    fixed = [v.address for v in variations] + ["error", "error_type"]
    seen: dict[str, None] = {}
    for row in rows:
        for key in row:
            if key not in fixed and key not in ("seconds", "cpu_seconds"):
                seen.setdefault(key, None)
    report = [k for k in _REPORT_COLUMNS if k in seen]
    matrices = [k for k in seen if k.startswith("C.")] + [k for k in seen if k.startswith("M.")]
    known = [k for k in _UNITS if k in seen and k not in report]
    rest = [k for k in seen if k not in report and k not in matrices and k not in known]
    return [*fixed, *report, *matrices, *known, *rest, "seconds", "cpu_seconds"]


_REPORT_COLUMNS = (
    "equilibrium_status",
    "stable",
    "friction_cost",
    "reduced_stiffness_min",
    "normal_force_min",
    "finger_clearance",
)


def _typed(name: str, value: Any) -> Any:
    kind = _TYPES.get(name, "float")
    if value is None or (isinstance(value, str) and value == "" and kind != "str"):
        return None if kind != "float" else math.nan
    if kind == "str":
        return str(value)
    if kind == "bool":
        return value if isinstance(value, bool) else str(value).lower() == "true"
    if kind == "int":
        return int(value)
    return float(value)


# ---------------------------------------------------------------------- results
@dataclass
class SweepResult:
    """The rows of a sweep, with their units and self-description.

    Attributes:
        rows: One dict per design, SI values (``error`` is ``""`` for a design that worked).
        columns: Column names, in order: the varied parameters first.
        units: SI unit of each column.
        meta: Self-description: ``setup`` (hand, object, settings, parameters), ``variations``
            (ranges), ``samples``, ``seed``, versions.
        computed: Designs computed in this run.
        skipped: Designs found in ``out`` and not computed again.
        failed: Rows (of this run) with an error.
        seconds: Wall time of this run [s].
        workers: Workers the designs ran on (at the start).
    """

    rows: list[dict[str, Any]]
    columns: list[str]
    units: dict[str, str]
    meta: dict[str, Any]
    computed: int = 0
    skipped: int = 0
    failed: int = 0
    seconds: float = 0.0
    workers: int = 0

    def column(self, name: str) -> np.ndarray:
        """Column ``name`` as an array (floats, or objects for text columns)."""
        values = [row.get(name) for row in self.rows]
        kind = _TYPES.get(name, "float")
        if kind == "float":
            return np.array([math.nan if v is None else v for v in values], dtype=float)
        return np.array(values, dtype=object)

    @property
    def designs_per_second(self) -> float | None:
        """Designs computed per second of wall time in this run."""
        return self.computed / self.seconds if self.seconds > 0 and self.computed else None

    def summary(self) -> dict[str, Any]:
        """JSON-ready counts, the best design by workspace area, the units."""
        ok = [r for r in self.rows if not r.get("error")]
        best = max(ok, key=lambda r: _finite(r.get("workspace_area")), default=None)
        return {
            "designs": len(self.rows),
            "computed": self.computed,
            "skipped": self.skipped,
            "failed": self.failed,
            "failed_total": len(self.rows) - len(ok),
            "seconds": self.seconds,
            "designs_per_second": self.designs_per_second,
            "cpu_seconds_per_design": _mean(self.column("cpu_seconds"))
            if "cpu_seconds" in self.columns
            else None,
            "workers": self.workers,
            "best": None
            if best is None
            else {k: best[k] for k in self.columns if k in best and k != "error"},
            "units": {
                **self.units,
                "seconds": "s",
                "designs_per_second": "1/s",
                "cpu_seconds_per_design": "s",
            },
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the rows to ``path`` (``.parquet`` or ``.csv``) atomically."""
        return write_rows(path, self.rows, self.columns, self.units, self.meta)


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else None


def _finite(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else -math.inf


def write_rows(
    path: str | os.PathLike[str],
    rows: Sequence[dict[str, Any]],
    columns: Sequence[str],
    units: dict[str, str],
    meta: dict[str, Any],
) -> Path:
    """Write ``rows`` atomically: Parquet (units in the key-value metadata ``underact.sweep``
    and each field's ``unit``) or CSV (a first line ``#underact-sweep {json}``, then a header).
    """
    path = Path(path)
    info = {
        "format": "underact-sweep",
        "version": SWEEP_FORMAT_VERSION,
        **meta,
        "columns": list(columns),
        "units": {c: units.get(c, "") for c in columns},
        "types": {c: _TYPES.get(c, "float") for c in columns},
    }
    text = json.dumps(info, allow_nan=False, ensure_ascii=False, default=_json_default)
    if path.suffix.lower() == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        kinds = {"str": pa.string(), "bool": pa.bool_(), "int": pa.int64()}
        fields = [
            pa.field(c, kinds.get(_TYPES.get(c, "float"), pa.float64()), True,
                     metadata={"unit": units.get(c, "")})
            for c in columns
        ]  # fmt: skip
        schema = pa.schema(fields, metadata={"underact.sweep": text})
        data = {c: [_typed(c, r.get(c)) for r in rows] for c in columns}
        table = pa.table(data, schema=schema)
        buffer = io.BytesIO()
        pq.write_table(table, buffer)
        return atomic_write(path, lambda f: f.write(buffer.getvalue()))
    out = io.StringIO()
    out.write("#underact-sweep " + text + "\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow([_csv_cell(c, r.get(c)) for c in columns])
    data_bytes = out.getvalue().encode("utf-8")
    return atomic_write(path, lambda f: f.write(data_bytes))


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _csv_cell(name: str, value: Any) -> str:
    value = _typed(name, value)
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class SweepFileError(UnderactError):
    """A sweep file that cannot be resumed: not a sweep, a newer version, another setup."""


def read_rows(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The rows and metadata of a file :func:`write_rows` wrote.

    Raises:
        SweepFileError: not a sweep file, or of another format version.
    """
    path = Path(path)
    where = f"sweep file {str(path)!r}"
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            raw = (table.schema.metadata or {}).get(b"underact.sweep")
            if raw is None:
                raise SweepFileError(f"{where} is not an underact sweep (no metadata)")
            meta = json.loads(raw)
            rows = table.to_pylist()
        else:
            with path.open(encoding="utf-8", newline="") as f:
                first = f.readline()
                if not first.startswith("#underact-sweep "):
                    raise SweepFileError(f"{where} is not an underact sweep (no #underact-sweep)")
                meta = json.loads(first[len("#underact-sweep ") :])
                rows = list(csv.DictReader(f))
    except SweepFileError:
        raise
    except (OSError, ValueError, KeyError) as exc:
        raise SweepFileError(f"{where} cannot be read ({' '.join(str(exc).split())})") from None
    if meta.get("format") != "underact-sweep":
        raise SweepFileError(f"{where} is not an underact sweep")
    if meta.get("version") != SWEEP_FORMAT_VERSION:
        raise SweepFileError(
            f"{where} has format version {meta.get('version')}; this underact reads "
            f"version {SWEEP_FORMAT_VERSION}"
        )
    typed = [{k: _typed(k, v) for k, v in row.items()} for row in rows]
    return typed, meta


def design_key(values: Sequence[float]) -> tuple[float, ...]:
    """The key a design is recognised by in a saved sweep: its parameter values (SI)."""
    return tuple(float(v) for v in values)


# ---------------------------------------------------------------------- Dask
@dataclass(frozen=True)
class SweepProgress:
    """Where a running sweep is.

    Attributes:
        done: Designs finished in this run (including failed ones).
        failed: Of those, designs with an error.
        total: Designs to compute in this run.
        skipped: Designs found in the output file.
        seconds: Wall time so far [s].
        row: The row just finished.
    """

    done: int
    failed: int
    total: int
    skipped: int
    seconds: float
    row: dict[str, Any] = field(default_factory=dict)

    @property
    def rate(self) -> float:
        """Designs per second so far."""
        return self.done / self.seconds if self.seconds > 0 else 0.0


@contextmanager
def _single_thread_blas() -> Iterator[None]:
    """Pin BLAS threads to one in the worker processes started inside the block.

    distributed's nanny sets ``distributed.nanny.pre-spawn-environ`` in the environment a
    worker process starts with (before it imports numpy), but takes each value from this
    process's environment first when set there: so it is set here for the block.
    """
    import dask

    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        with dask.config.set(
            {f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in SINGLE_THREAD_ENV.items()}
        ):
            yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: on an embedded ``LocalCluster`` of ``workers`` single-threaded processes
    on 127.0.0.1 (no dashboard, BLAS pinned to one thread), or on the scheduler at
    ``scheduler`` (``tcp://HOST:PORT``).

    Raises:
        InvalidArgumentError: both or a malformed address, a worker count below 1, Dask
            missing, a scheduler that does not answer.
    """
    _check_cluster(workers, scheduler)
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise SweepDependencyError(
            "sweeps need Dask distributed and pyarrow, which are not installed: "
            "pip install 'underact[sweep]'"
        ) from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InvalidArgumentError(
                f"scheduler {scheduler!r}: no Dask scheduler answered ({exc})",
                parameter="scheduler",
            ) from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT)
            except TimeoutError:
                raise InvalidArgumentError(
                    f"scheduler {scheduler!r}: no worker joined it in {WORKER_WAIT:g} s "
                    f"(start one with: dask worker {scheduler} --nthreads 1)",
                    parameter="scheduler",
                ) from None
            yield client
        finally:
            client.close()
        return
    with _single_thread_blas():
        cluster = LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # no dashboard; the scheduler's HTTP routes (health, metrics) on a free local port
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _check_cluster(workers: int | None, scheduler: str | None) -> None:
    if workers is not None and scheduler is not None:
        raise InvalidArgumentError(
            "workers: give workers (a local cluster) or scheduler (an existing one), not both",
            parameter="workers",
        )
    if workers is not None and not 1 <= workers <= 1024:
        raise InvalidArgumentError(f"workers {workers}: allowed 1 … 1024", parameter="workers")
    if scheduler is not None and not _SCHEDULER.match(scheduler):
        raise InvalidArgumentError(
            f"scheduler {scheduler!r}: give tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)",
            parameter="scheduler",
        )


class SweepDependencyError(UnderactError, ImportError):
    """Dask distributed (or pyarrow), which sweeps need, is not installed."""


def sweep(
    hand: HandModel | str | os.PathLike[str],
    obj: ObjectShape | str,
    vary: Sequence[str | Variation],
    *,
    samples: int | None = None,
    seed: int = 0,
    contacts: str | Sequence[str] | None = None,
    pads: Sequence[str] | None = None,
    bodies: str = "contact",
    squeeze: float = DEFAULT_SQUEEZE,
    map_step: float = 0.0005,
    alpha_range: tuple[float, float] = (-0.02, 0.02),
    max_nodes: int = 100_000,
    max_friction: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: Callable[[SweepProgress], None] | None = None,
    save_every: float = SAVE_EVERY,
    allow_outside_includes: bool = False,
) -> SweepResult:
    """Run a design sweep on Dask: one row per design (see the module's docstring).

    Args:
        hand: The hand (a loaded model, a bundled name or a path).
        obj: The object (an :class:`~underact.objects.ObjectShape` or ``cylinder:diameter=25mm``).
        vary: The varied parameters, ``NAME=LO:HI:N`` (``NAME=LO:HI`` with ``samples``).
        samples: Draw this many designs from a Latin hypercube instead of the grid.
        seed: The hypercube's seed.
        contacts: Contact types, as for :class:`~underact.grasp.Grasp`.
        pads: Pads in contact (default all).
        bodies: ``contact``, ``friction`` or ``ignore``, as for :class:`~underact.grasp.Grasp`.
        squeeze: Input change past first contact [m, or rad for a hand whose inputs are all
            angles], unless varied.
        map_step: Grid step of each design's map [m].
        alpha_range: Bounds on each tendon's change from the initial grasp [m].
        max_nodes: Largest map (nodes).
        max_friction: Reject map nodes needing a friction coefficient above this.
        workers: Worker processes of the embedded ``LocalCluster`` (default: one per core).
        scheduler: Address of an existing Dask scheduler (``tcp://HOST:PORT``) instead.
        out: ``.parquet`` or ``.csv`` file: designs already in it are skipped, and it is
            rewritten atomically as results arrive (every ``save_every`` seconds) and at the end.
        progress: Called after each finished design.
        save_every: Seconds between rewrites of ``out``.
        allow_outside_includes: Let a xacro hand's includes leave its folder, when it is
            loaded here from a path and when ``xacro.ARG`` designs expand it again.

    Returns:
        Every row (those read from ``out`` and those computed), in design order.

    Raises:
        InvalidArgumentError: a malformed or unknown parameter, a bad setting.
        SweepFileError: ``out`` holds a sweep of another setup.
        SweepDependencyError: Dask is not installed.
    """
    from underact.api import load_hand
    from underact.grasp import Grasp
    from underact.objects import ObjectShape, parse_object

    _check_cluster(workers, scheduler)
    model = (
        load_hand(hand, allow_outside_includes=allow_outside_includes)
        if isinstance(hand, str | os.PathLike)
        else hand
    )
    shape = parse_object(obj) if isinstance(obj, str) else obj
    if not 0.0 < squeeze < MAX_SQUEEZE:
        unit = _squeeze_unit(model)
        raise InvalidArgumentError(
            f"squeeze {squeeze:g} {unit}: allowed (0, {MAX_SQUEEZE:g}) {unit}",
            parameter="squeeze",
        )
    if not 0.0 < map_step <= 0.01:
        raise InvalidArgumentError(
            f"map_step {map_step:g} m: allowed (0, 0.01] m", parameter="map_step"
        )
    if out is not None and Path(out).suffix.lower() not in (".parquet", ".csv"):
        raise InvalidArgumentError(
            f"out {str(out)!r}: use a .parquet or .csv file", parameter="out"
        )
    if max_nodes < 1:
        raise InvalidArgumentError(f"max_nodes {max_nodes}: must be ≥ 1", parameter="max_nodes")
    if not alpha_range[0] <= 0.0 <= alpha_range[1] or alpha_range[0] == alpha_range[1]:
        raise InvalidArgumentError(
            f"alpha_range {alpha_range[0]:g},{alpha_range[1]:g} m: LO ≤ 0 ≤ HI and LO < HI",
            parameter="alpha_range",
        )
    if max_friction is not None and not (math.isfinite(max_friction) and max_friction > 0):
        raise InvalidArgumentError(
            f"max_friction {max_friction!r}: a positive coefficient", parameter="max_friction"
        )
    contact_list = [contacts] if isinstance(contacts, str) else contacts
    grasp = Grasp(model, shape, contact_list, pads=pads, bodies=bodies)  # checks the arguments
    del grasp
    variations = tuple(
        v
        if isinstance(v, Variation)
        else parse_variation(
            v,
            model,
            sampled=samples is not None,
            allow_outside_includes=allow_outside_includes,
        )
        for v in vary
    )
    todo = designs(variations, samples=samples, seed=seed)
    desc = model.description
    varies_xacro = any(_is_xacro_argument(v.address) for v in variations)
    xacro_sha256 = (
        xacro_source(model, allow_outside_includes=allow_outside_includes).sha256
        if varies_xacro
        else None
    )
    setup = SweepSetup(
        hand_name=desc.name,
        urdf_xml=desc.urdf_xml,
        sidecar_xml=_sidecar_bytes(model),
        hand_file=str(desc.urdf_path),
        mesh_folders=tuple(str(d) for d in trusted_mesh_folders(desc.urdf_path.parent)),
        obj=ObjectShape.to_dict(shape),
        contacts=None if contact_list is None else tuple(contact_list),
        pads=None if pads is None else tuple(pads),
        bodies=bodies,
        squeeze=float(squeeze),
        map_step=float(map_step),
        alpha_range=(float(alpha_range[0]), float(alpha_range[1])),
        max_nodes=int(max_nodes),
        max_friction=max_friction,
        variations=variations,
        xacro_file=str(desc.urdf_path) if varies_xacro else None,
        xacro_sha256=xacro_sha256,
        allow_outside_includes=allow_outside_includes,
    )
    meta = {
        "setup": setup.identity(),
        "variations": [
            {"address": v.address, "lo": v.lo, "hi": v.hi, "count": v.count, "unit": v.unit}
            for v in variations
        ],
        "samples": samples,
        "seed": seed if samples is not None else None,
        "versions": _versions(),
    }
    kept = _previous_rows(out, setup) if out is not None else {}
    wanted = {design_key(d): d for d in todo}
    pending = [d for k, d in wanted.items() if k not in kept]
    skipped = len(wanted) - len(pending)
    rows_by_key = dict(kept)
    started = time.perf_counter()
    computed = failed = n_workers = 0

    def result() -> SweepResult:
        ordered = sorted(rows_by_key.values(), key=lambda r: _row_key(r, variations))
        columns = _column_order(ordered, variations)
        units = {c: column_unit(c, variations) for c in columns}
        return SweepResult(
            [{c: _typed(c, r.get(c)) for c in columns} for r in ordered],
            columns,
            units,
            meta,
            computed=computed,
            skipped=skipped,
            failed=failed,
            seconds=time.perf_counter() - started,
            workers=n_workers,
        )

    if pending:
        with dask_client(workers, scheduler) as client:
            n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
            last_save = time.perf_counter()
            unsaved = False
            try:
                for row in _run(client, setup, pending):
                    rows_by_key[_row_key(row, variations)] = row
                    computed += 1
                    failed += bool(row.get("error"))
                    unsaved = True
                    if progress is not None:
                        seconds = time.perf_counter() - started
                        progress(
                            SweepProgress(computed, failed, len(pending), skipped, seconds, row)
                        )
                    if out is not None and time.perf_counter() - last_save >= save_every:
                        result().save(out)
                        last_save, unsaved = time.perf_counter(), False
            finally:  # also on Ctrl-C: what is finished is kept
                if out is not None and unsaved:
                    result().save(out)
    elif out is not None and not Path(out).exists():
        result().save(out)
    return result()


def _row_key(row: dict[str, Any], variations: Sequence[Variation]) -> tuple[float, ...]:
    return design_key([row[v.address] for v in variations])


def _previous_rows(
    out: str | os.PathLike[str], setup: SweepSetup
) -> dict[tuple[float, ...], dict[str, Any]]:
    """Rows of an earlier run of the same setup in ``out`` (none if ``out`` does not exist);
    rows that failed for want of a worker are dropped, to be computed again."""
    if not Path(out).exists():
        return {}
    rows, meta = read_rows(out)
    previous = meta.get("setup", {})
    mine = json.loads(json.dumps(setup.identity()))
    if previous != mine:
        differ = sorted(k for k in set(previous) | set(mine) if previous.get(k) != mine.get(k))
        raise SweepFileError(
            f"sweep file {str(out)!r} holds a sweep of another setup (differs in "
            f"{', '.join(differ)}); give another output file or remove it"
        )
    return {
        _row_key(r, setup.variations): r
        for r in rows
        if r.get("error_type") not in INFRASTRUCTURE_ERRORS
    }


def _run(client: Any, setup: SweepSetup, pending: Sequence[tuple[float, ...]]) -> Iterator[dict]:
    """Submit every design and yield its row as it finishes (an error row if Dask gives up)."""
    from distributed import as_completed

    token = hashlib.sha256(repr((setup.identity(), time.time_ns())).encode()).hexdigest()[:12]
    setup_future = client.submit(_identity, setup, key=f"underact-setup-{token}")
    futures = {
        client.submit(
            evaluate_design,
            setup_future,
            values,
            key=f"underact-design-{token}-{i}",
            retries=RETRIES,
            pure=False,
        ): values
        for i, values in enumerate(pending)
    }
    try:
        for future in as_completed(futures, loop=client.loop):
            values = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # the task itself never raises: Dask gave up on it
                row = {v.address: float(x) for v, x in zip(setup.variations, values, strict=True)}
                row["error"] = f"not computed: {' '.join(str(exc).split()) or type(exc).__name__}"
                row["error_type"] = type(exc).__name__
            future.release()
            yield row
    finally:
        client.cancel(list(futures))
        setup_future.release()


def _identity(setup: SweepSetup) -> SweepSetup:
    return setup


def _versions() -> dict[str, str]:
    from underact.manifold import package_versions

    versions = package_versions()
    for name in ("dask", "distributed"):
        try:
            from importlib import metadata

            versions[name] = metadata.version(name)
        except Exception:  # pragma: no cover - not installed
            continue
    return versions


# ---------------------------------------------------------------------- figure
#: Display scale of each dimension for figures: (factor from SI, unit).
_DISPLAY = {
    "length": (1e3, "mm"),
    "rotational_stiffness": (1e3, "mN·m/rad"),
    "bending_stiffness": (1e6, "N·mm²"),
    "m²": (1e6, "mm²"),
    "m": (1e3, "mm"),
}


def check_plot(
    variations: Sequence[Variation],
    metric: str = "workspace_area",
    axes: Sequence[str] | None = None,
) -> None:
    """Refuse a figure :func:`plot_sweep` could not draw, before the sweep runs.

    Raises:
        InvalidArgumentError: ``metric`` is no numeric column of a sweep, ``axes`` names a
            parameter that is not varied, or not one or two parameters vary (``axes`` unset).
    """
    numeric = [k for k in _UNITS if _TYPES.get(k) not in ("str", "bool")]
    if metric not in numeric and not re.fullmatch(r"[CM]\.[\w]+\.[\w-]+", metric):
        raise InvalidArgumentError(
            f"metric {metric!r}: allowed: {', '.join(numeric)}, or C.ROW.COL, M.ROW.TENDON",
            parameter="metric",
        )
    names = [v.address for v in variations]
    for a in axes or ():
        if a not in names:
            raise InvalidArgumentError(
                f"axes {a!r} is not a varied parameter; varied: {', '.join(names)}",
                parameter="axes",
            )
    shown = list(axes) if axes else [v.address for v in variations if v.count != 1]
    if len(shown) not in (1, 2):
        raise InvalidArgumentError(
            f"axes: {len(shown)} parameters vary ({', '.join(shown) or 'none'}); name one or "
            "two to draw against",
            parameter="axes",
        )


def plot_sweep(
    result: SweepResult,
    path: str | os.PathLike[str],
    *,
    metric: str = "workspace_area",
    axes: Sequence[str] | None = None,
) -> Path:
    """Draw ``metric`` against one varied parameter (a line) or two (a heat map), atomically.

    ``axes`` names the parameters (default: those that vary, when one or two do). Designs
    with an error are left out (gaps in the line, blank cells in the map).

    Raises:
        InvalidArgumentError: an unknown metric or axis, or no one-or-two axes to draw against.
    """
    from underact.viz.figures import _figure_class, _output, _save

    variations = {v["address"]: v for v in result.meta["variations"]}
    if metric not in result.columns or metric in variations:
        metrics = [c for c in result.columns if c not in variations and _TYPES.get(c) != "str"]
        raise InvalidArgumentError(
            f"metric {metric!r} is not a column; metrics: {', '.join(metrics)}",
            parameter="metric",
        )
    if axes is None:
        axes = [a for a in variations if len({r[a] for r in result.rows}) > 1]
    axes = list(axes)
    for a in axes:
        if a not in variations:
            raise InvalidArgumentError(
                f"axes {a!r} is not a varied parameter; varied: {', '.join(variations)}",
                parameter="axes",
            )
    if len(axes) not in (1, 2):
        raise InvalidArgumentError(
            f"axes: {len(axes)} parameters vary ({', '.join(axes)}); name one or two to draw "
            "against",
            parameter="axes",
        )
    target, fmt = _output(path)
    m_scale, m_unit = _DISPLAY.get(result.units.get(metric, ""), (1.0, result.units.get(metric)))
    ok = [r for r in result.rows if not r.get("error")]

    def scaled(address: str) -> tuple[float, str]:
        dim = next(v.dimension for v in _variations(result) if v.address == address)
        return _DISPLAY.get(dim, (1.0, SI_SYMBOL.get(dim, "")))

    fig = _figure_class()(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    label = f"{metric} [{m_unit}]" if m_unit and m_unit != "1" else metric
    xs, xu = scaled(axes[0])
    if len(axes) == 1:
        ordered = sorted(ok, key=lambda r: r[axes[0]])
        x = np.array([r[axes[0]] * xs for r in ordered])
        y = np.array([_nan(r.get(metric)) * m_scale for r in ordered])
        ax.plot(x, y, "o-", color="tab:blue")
        ax.set_ylabel(label)
    else:
        ys, yu = scaled(axes[1])
        x = np.array([r[axes[0]] * xs for r in ok])
        y = np.array([r[axes[1]] * ys for r in ok])
        z = np.array([_nan(r.get(metric)) * m_scale for r in ok])
        gx, gy = np.unique(x), np.unique(y)
        mesh: Any
        if gx.size * gy.size <= 4 * max(len(ok), 1) and len(ok) > 0:
            grid = np.full((gy.size, gx.size), np.nan)
            for xi, yi, zi in zip(x, y, z, strict=True):
                grid[np.searchsorted(gy, yi), np.searchsorted(gx, xi)] = zi
            mesh = ax.pcolormesh(_edges(gx), _edges(gy), grid, cmap="viridis", shading="flat")
        else:  # a Latin hypercube: scattered designs
            mesh = ax.scatter(x, y, c=z, cmap="viridis", s=40)
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_ylabel(f"{axes[1]} [{yu}]")
    ax.set_xlabel(f"{axes[0]} [{xu}]")
    ax.set_title(f"{result.meta['setup']['hand']}: {metric} over {len(result.rows)} designs")
    return _save(fig, target, fmt)


def _variations(result: SweepResult) -> list[Variation]:
    return [
        Variation(v["address"], _dimension_of_unit(v["unit"]), v["lo"], v["hi"], v["count"])
        for v in result.meta["variations"]
    ]


def _dimension_of_unit(unit: str) -> str:
    for dim, symbol in SI_SYMBOL.items():
        if symbol == unit or (not symbol and unit == "1"):
            return dim
    return "dimensionless"


def _nan(value: Any) -> float:
    return math.nan if value is None else float(value)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres (half-way between neighbours)."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])
