"""The exception hierarchy of underact.

Every error that underact raises on purpose derives from :class:`UnderactError`, so a caller
(and the CLI) can catch one class and print one clear line.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass


class UnderactError(Exception):
    """Base class of every error raised by underact on purpose."""


@dataclass(frozen=True)
class Problem:
    """One problem found in a hand description.

    Attributes:
        file: Path of the file the problem is in.
        line: 1-based line number in that file, or ``None`` when unknown.
        element: The element concerned, e.g. ``<underact:spring joint="proximal">``.
        message: What is wrong and what is allowed.
    """

    file: str
    line: int | None
    element: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        return f"{where}: {self.element}: {self.message}"


class HandDescriptionError(UnderactError):
    """A hand description (URDF, xacro or annotations) is invalid.

    Carries every problem found, not just the first, in :attr:`problems`.
    """

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = tuple(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class UnknownNameError(UnderactError, KeyError):
    """A joint, link, frame, pad, tendon or plugin name that does not exist.

    The message lists the valid names.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        shown = ", ".join(self.valid) if self.valid else "(none)"
        super().__init__(f"unknown {kind} {name!r}; valid {kind} names: {shown}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class InvalidArgumentError(UnderactError, ValueError):
    """An argument (from Python or the command line) is malformed or out of range.

    The library names its own parameters (``squeeze``, ``contacts``); the command line shows
    the flag instead (:meth:`for_flag`), so each speaks its caller's language.

    Attributes:
        parameter: The name of the parameter at fault, when the message starts with it.
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter

    def for_flag(self, flag: str) -> str:
        """The message with its leading parameter name replaced by ``flag``."""
        message = str(self)
        if self.parameter and message.startswith(self.parameter):
            return flag + message[len(self.parameter) :]
        return f"{flag}: {message}"


class ModelError(UnderactError):
    """A hand model cannot be built or evaluated (e.g. an unsupported joint type)."""


class GraspError(UnderactError):
    """A grasp cannot be assembled, e.g. the object cannot be brought into contact."""
