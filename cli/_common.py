"""What every subcommand shares: printing text from files literally, JSON, lists, lengths with
their units, output paths checked before the work starts.

Names in a hand file come from strangers: :func:`literal` prints them as text — rich markup
(``[bold]``, ``[/]``) escaped, control and bidirectional-override characters shown as escapes —
and the console never turns ``:x:`` into an emoji. Our own captions keep their markup.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from underact.errors import InvalidArgumentError

#: C0 and C1 control characters, zero-width and bidirectional-override characters: shown as
#: escapes so that a name cannot move the cursor, recolour the terminal or reorder a line.
_UNPRINTABLE = re.compile(r"[\x00-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2066-\u2069\ufeff]")


def printable(text: object) -> str:
    """``text`` as one printable line: control characters as ``\\xNN`` / ``\\uNNNN``."""

    def escape(match: re.Match[str]) -> str:
        code = ord(match.group())
        return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"

    return _UNPRINTABLE.sub(escape, str(text))


def literal(text: object) -> str:
    """``text`` (a name from a file) for a rich console: printable, with markup escaped."""
    from rich.markup import escape

    return escape(printable(text))


def unchecked_bodies(names: Iterable[str]) -> str:
    """The bodies body contacts cannot keep apart, as the outputs name them."""
    return ", ".join(literal(name) for name in names) + " (no collision geometry)"


def console() -> Any:
    """A rich console: our markup on, emoji codes and automatic highlighting off."""
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True, markup=True, emoji=False)


def print_json(obj: object) -> None:
    """``obj`` as indented JSON on stdout; a number that is not finite (NaN, ±inf: a quantity
    that does not exist, such as the forces of an equilibrium not found) is ``null``."""
    json.dump(_finite(obj), sys.stdout, indent=2, allow_nan=False, default=_json_default)
    sys.stdout.write("\n")


def _finite(obj: object) -> object:
    """``obj`` with every non-finite float (numpy's included) replaced by ``None``."""
    import numpy as np

    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    return obj


def _json_default(value: object) -> object:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def split(text: str | None, flag: str, *, unique: bool = False) -> list[str] | None:
    """The items of a comma-separated flag value (``None`` when the flag is absent).

    Raises:
        InvalidArgumentError: an empty item, or (``unique``) an item given twice.
    """
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise InvalidArgumentError(f"{flag} {text!r}: empty item in the comma-separated list")
    if unique:
        seen: set[str] = set()
        for item in items:
            if item in seen:
                raise InvalidArgumentError(f"{flag} {text!r}: {item!r} is given twice")
            seen.add(item)
    return items


def mm(value: float) -> str:
    """A length [m] printed in mm with its unit."""
    return f"{value * 1e3:.4g} mm"


def fmt(value: float | None, unit: str = "", digits: int = 4) -> str:
    """A number with its unit; ``—`` for a missing value."""
    if value is None:
        return "—"
    text = f"{value:.{digits}g}"
    return f"{text} {unit}".rstrip()


def limit(value: float, unit: str) -> str:
    """A joint limit: rad for an angle, mm for a length, ``—`` when unbounded."""
    if not math.isfinite(value):
        return "—"
    return f"{value:.4g} rad" if unit == "angle" else mm(value)


def length(text: str, flag: str, *, largest: float, signed: bool = False) -> float:
    """A length flag's value in metres: positive (or, ``signed``, any sign) and below
    ``largest`` in magnitude.

    A number without a unit is metres, as everywhere; when that makes the value implausibly
    large, the message asks whether millimetres were meant (``--squeeze 2`` is 2 m).

    Raises:
        InvalidArgumentError: naming the flag, the value, the range allowed and the likely fix.
    """
    from underact.units import parse_quantity

    value = parse_quantity(text, "length", what=flag)
    if not signed and not value > 0.0:
        raise InvalidArgumentError(f"{flag} {text!r}: must be more than 0 mm")
    if abs(value) >= largest:
        hint = ""
        if re.fullmatch(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*", text):
            hint = f"; no unit means metres: did you mean {text.strip()}mm?"
        allowed = f"{'magnitude ' if signed else ''}less than {mm(largest)}"
        raise InvalidArgumentError(f"{flag} {text!r} is {value:.4g} m; allowed: {allowed}{hint}")
    return value


#: The squeeze of an initial grasp unless told, for a hand whose every input is an angle
#: (direct drives of revolute joints, fixed tendons over them, mimic synergies) [rad].
DEFAULT_ANGLE_SQUEEZE = "0.02rad"


def input_dimension(grasp: Any) -> str:
    """:func:`underact.grasping.input_dimension` of the grasp's hand."""
    from underact.grasping import input_dimension as of_hand

    return of_hand(grasp.hand)


def tendon_input(
    text: str, flag: str, grasp: Any, *, largest: float, signed: bool = False
) -> float:
    """A tendon-input flag's value in SI, in the unit of the hand's inputs: ``2mm`` for
    tendon lengths, ``0.02rad`` (or ``1deg``) for angle inputs; positive (or, ``signed``, any
    sign) and below ``largest`` in magnitude.

    Raises:
        InvalidArgumentError: a value of the other unit (naming the hand's), or out of range.
    """
    from underact.units import parse_quantity

    dimension = input_dimension(grasp)
    mixed = len({t.unit() for t in grasp.tendons}) > 1
    if dimension == "length" and not mixed:
        return length(text, flag, largest=largest, signed=signed)
    found: float | None = None
    for candidate in ("length", "angle") if mixed else (dimension,):
        try:
            found = parse_quantity(text, candidate, what=flag)
            break
        except InvalidArgumentError:
            if mixed and candidate == "angle":
                raise
    if found is None:
        name = grasp.hand.description.name
        raise InvalidArgumentError(
            f"{flag} {text!r}: the inputs of hand {name!r} are angles (rad); give an angle, "
            "e.g. 0.02rad or 1deg"
        )
    value = found
    if not signed and not value > 0.0:
        raise InvalidArgumentError(f"{flag} {text!r}: must be more than 0")
    if abs(value) >= largest:
        allowed = f"{'magnitude ' if signed else ''}less than {largest:g} rad"
        raise InvalidArgumentError(f"{flag} {text!r} is {value:.4g} rad; allowed: {allowed}")
    return value


def tendon_inputs(text: str, flag: str, grasp: Any, *, largest: float) -> list[float]:
    """One signed tendon-input value per tendon (comma-separated), see :func:`tendon_input`."""
    items = split(text, flag) or []
    count = len(grasp.tendons)
    if len(items) != count:
        raise InvalidArgumentError(f"{flag} {text!r}: {len(items)} values; expected {count}")
    return [tendon_input(item, flag, grasp, largest=largest, signed=True) for item in items]


def squeeze_text(text: str | None, grasp: Any) -> str:
    """``--squeeze`` as given, else its default in the unit of the hand's inputs."""
    if text is not None:
        return text
    return DEFAULT_ANGLE_SQUEEZE if input_dimension(grasp) == "angle" else "2mm"


def lengths(text: str, flag: str, count: int, *, largest: float) -> list[float]:
    """``count`` comma-separated signed lengths [m], each of magnitude below ``largest``."""
    items = split(text, flag) or []
    if len(items) != count:
        raise InvalidArgumentError(f"{flag} {text!r}: {len(items)} values; expected {count}")
    return [length(item, flag, largest=largest, signed=True) for item in items]


#: Figure files the commands write.
FIGURES = (".png", ".svg")

#: Largest magnitude [m] of a tendon change from the initial grasp (a hand's travel is far less).
MAX_TRAVEL = 0.5


def alpha_range(text: str, flag: str = "--alpha-range") -> tuple[float, float]:
    """``LO,HI`` [m]: each tendon's change from the initial grasp, ``LO ≤ 0 ≤ HI``, ``LO < HI``,
    each of magnitude below :data:`MAX_TRAVEL`.

    Raises:
        InvalidArgumentError: naming the flag, what was wrong and an example.
    """
    parts = split(text, flag) or []
    if len(parts) != 2:
        raise InvalidArgumentError(f"{flag} {text!r}: give LO,HI (e.g. -20mm,20mm)")
    lo, hi = (length(v, flag, largest=MAX_TRAVEL, signed=True) for v in parts)
    if not lo <= 0.0 <= hi or lo == hi:
        raise InvalidArgumentError(f"{flag} {text!r}: LO ≤ 0 ≤ HI and LO < HI (e.g. -20mm,20mm)")
    return lo, hi


def input_range(text: str | None, grasp: Any, flag: str = "--alpha-range") -> tuple[float, float]:
    """``LO,HI`` in the unit of the hand's inputs (:func:`tendon_input`), ``LO ≤ 0 ≤ HI``,
    ``LO < HI``; default ``-20mm,20mm`` for tendons, ``-0.5rad,0.5rad`` for angle inputs."""
    angle = input_dimension(grasp) == "angle"
    if text is None:
        text = "-0.5rad,0.5rad" if angle else "-20mm,20mm"
    if not angle:
        return alpha_range(text, flag)
    parts = split(text, flag) or []
    if len(parts) != 2:
        raise InvalidArgumentError(f"{flag} {text!r}: give LO,HI (e.g. -0.5rad,0.5rad)")
    lo, hi = (tendon_input(v, flag, grasp, largest=math.pi, signed=True) for v in parts)
    if not lo <= 0.0 <= hi or lo == hi:
        raise InvalidArgumentError(
            f"{flag} {text!r}: LO ≤ 0 ≤ HI and LO < HI (e.g. -0.5rad,0.5rad)"
        )
    return lo, hi


def step_text(text: str | None, grasp: Any, length_default: str, angle_default: str) -> str:
    """A step flag as given, else its default in the unit of the hand's inputs."""
    if text is not None:
        return text
    return angle_default if input_dimension(grasp) == "angle" else length_default


def check_output(path: str | None, flag: str, suffixes: Sequence[str]) -> None:
    """Refuse an output path before any work: wrong suffix, a folder, an unwritable place.

    The file's folder must exist and be writable, or be creatable inside a writable folder
    (outputs are written atomically into it later).

    Raises:
        InvalidArgumentError: naming the flag, the path and what is wrong.
    """
    if path is None:
        return
    target = Path(path)
    if target.suffix.lower() not in suffixes:
        raise InvalidArgumentError(f"{flag} {path!r}: use a {' or '.join(suffixes)} file")
    if target.is_dir():
        raise InvalidArgumentError(f"{flag} {path!r} is a folder; give a file name")
    folder = target.absolute().parent
    existing = folder
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidArgumentError(
            f"{flag} {path!r}: {existing} is a file, so the folder {folder} cannot be made"
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "its folder" if existing == folder else f"{existing}, where its folder would go,"
        raise InvalidArgumentError(f"{flag} {path!r}: {where} is not writable")


def load_hand(args: argparse.Namespace) -> Any:
    """The hand named by ``HAND``, ``--annotations``, ``--allow-outside-includes``,
    ``--mimic`` and ``--base``."""
    from underact.api import load_hand as load

    return load(
        args.hand,
        annotations=args.annotations,
        allow_outside_includes=args.allow_outside_includes,
        mimic=getattr(args, "mimic", None),
        base=getattr(args, "base", None),
    )
