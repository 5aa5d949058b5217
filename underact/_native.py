"""Capturing what native code (Pinocchio's URDF parser, urdfdom) prints on the process's stderr.

urdfdom reports a bad URDF by printing ``Error: ... at line N in joint.cpp`` to file
descriptor 2 and then raising a generic message. :func:`captured_stderr` redirects the
descriptor for the duration of a call, so the lines can be folded into one message of ours
instead of appearing raw before it.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

#: At most this many bytes of captured output are kept (a parser could print without bound).
MAX_CAPTURED = 64 * 1024


class Captured:
    """What was printed on stderr inside :func:`captured_stderr` (available after it exits)."""

    def __init__(self) -> None:
        self.text = ""

    def summary(self) -> str:
        """The captured lines as one line: urdfdom's ``Error:`` messages without their
        ``at line N in file.cpp`` locations, joined by ``; ``."""
        lines = [line.strip() for line in self.text.splitlines()]
        kept = [
            re.sub(r"^(Error|Warning):\s*", "", line)
            for line in lines
            if line and not re.match(r"at line \d+ in \S+", line)
        ]
        return "; ".join(kept)


def exception_line(text: str) -> str:
    """A C++ exception's message (hpp-fcl's, Pinocchio's) as one line: without its ``From
    file:``, ``in function:`` and ``at line:`` locations and its ``Hint:``, the rest joined by
    ``; ``."""
    location = re.compile(r"^(From file|in function|at line|Hint):", re.IGNORECASE)
    kept = [
        re.sub(r"^message:\s*", "", line.strip())
        for line in text.splitlines()
        if line.strip() and not location.match(line.strip())
    ]
    return "; ".join(kept)


@contextmanager
def captured_stderr() -> Iterator[Captured]:
    """Redirect file descriptor 2 (and ``sys.stderr``) into a buffer while the block runs."""
    captured = Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as buffer:
        os.dup2(buffer.fileno(), 2)
        try:
            yield captured
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            buffer.seek(0)
            captured.text = buffer.read(MAX_CAPTURED).decode("utf-8", "replace")
