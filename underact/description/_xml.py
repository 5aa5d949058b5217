"""Reading XML safely: from bytes, no entities, no network, no DTD.

A URDF or annotations file may come from anywhere, so an entity declaration is refused before
lxml ever sees the document (no billion-laughs expansion, no ``SYSTEM "file:///etc/passwd"``
disclosure), and the parser itself never resolves entities, loads a DTD or uses the network.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from lxml import etree

from underact.description._problems import ProblemLog

#: ``<!ENTITY`` in the encodings an XML document may use (UTF-8 and ASCII, UTF-16 both ways).
_ENTITY_MARKERS = (b"<!ENTITY", "<!ENTITY".encode("utf-16-le"), "<!ENTITY".encode("utf-16-be"))
_NEWLINES = (b"\n", "\n".encode("utf-16-le"), "\n".encode("utf-16-be"))

#: Element name used in problems about a whole document.
DOCUMENT = "document"

#: Largest hand, sidecar, xacro, ``package.xml`` or mesh file that is read [bytes] (64 MiB).
MAX_FILE_BYTES = 64 * 1024 * 1024
_CHUNK_BYTES = 1024 * 1024


def safe_parser(*, huge_tree: bool = False) -> etree.XMLParser:
    """An lxml parser that resolves no entity, loads no DTD and never touches the network.

    ``huge_tree`` lifts libxml2's limits on text length and depth (for meshes, whose vertex
    lists are long text; the file size is bounded before).
    """
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        huge_tree=huge_tree,
        remove_comments=False,
    )


class FileRefused(Exception):
    """A file that is not read: missing, not a regular file, too large or unreadable.

    ``str()`` is the reason, without the file's name (the caller names it).
    """

    def __init__(self, reason: str, *, missing: bool = False) -> None:
        super().__init__(reason)
        self.missing = missing


def regular_file_size(path: Path | str) -> int:
    """The size [bytes] of the regular file ``path`` (symbolic links followed), checked.

    Raises:
        FileRefused: ``path`` does not exist, is a folder, a FIFO, a device or a socket, or is
            larger than :data:`MAX_FILE_BYTES`.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise FileRefused("no such file", missing=True) from None
    except OSError as exc:
        raise FileRefused(f"cannot read it: {exc.strerror or exc}") from None
    _check_regular(info)
    return info.st_size


def _check_regular(info: os.stat_result) -> None:
    if stat.S_ISDIR(info.st_mode):
        raise FileRefused("it is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise FileRefused(
            "it is not a regular file (a FIFO, a device or a socket); only regular files are read"
        )
    if info.st_size > MAX_FILE_BYTES:
        raise FileRefused(_too_large(info.st_size))


def _too_large(size: int | None) -> str:
    shown = f"{size / 1024**2:.1f} MiB" if size is not None else "more than that"
    return f"it is {shown}, over the {MAX_FILE_BYTES // 1024**2} MiB limit on files read"


def read_limited(path: Path | str) -> bytes:
    """The bytes of the regular file ``path``, read once, at most :data:`MAX_FILE_BYTES`.

    The file is checked with ``stat`` before it is opened (a FIFO or a device is never opened),
    opened non-blocking, checked again on the open descriptor, and read in chunks that stop
    past the limit (a file that grows while it is read is refused too).

    Raises:
        FileRefused: why the file is not read.
    """
    regular_file_size(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    flags |= getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise FileRefused("no such file", missing=True) from None
    except OSError as exc:
        raise FileRefused(f"cannot read it: {exc.strerror or exc}") from None
    try:
        _check_regular(os.fstat(fd))  # the file may have been swapped since the stat
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, _CHUNK_BYTES)
            if not chunk:
                break
            total += len(chunk)
            if total > MAX_FILE_BYTES:
                raise FileRefused(_too_large(None))
            chunks.append(chunk)
    except OSError as exc:
        raise FileRefused(f"cannot read it: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def read_bytes(path: Path, file: str, log: ProblemLog) -> bytes | None:
    """The bytes of ``path`` (see :func:`read_limited`), or ``None`` after logging why not."""
    try:
        return read_limited(path)
    except FileRefused as refused:
        if refused.missing:
            log.add(file, None, DOCUMENT, f"no such file: {path}")
        else:
            log.add(file, None, DOCUMENT, f"{path} is not read: {refused}")
    return None


def entity_declaration_line(data: bytes) -> int | None:
    """1-based line of the first ``<!ENTITY`` in ``data``, or ``None`` if there is none."""
    for marker, newline in zip(_ENTITY_MARKERS, _NEWLINES, strict=True):
        index = data.find(marker)
        if index >= 0:
            return data.count(newline, 0, index) + 1
    return None


def parse_document(
    data: bytes, file: str, log: ProblemLog, *, huge_tree: bool = False
) -> etree._Element | None:
    """Parse ``data`` into its root element, or log why not and return ``None``.

    Refused with one problem each: a DOCTYPE declaring entities (checked on the raw bytes, so
    nothing is expanded) and malformed XML (with lxml's line and message).
    """
    entity_line = entity_declaration_line(data)
    if entity_line is not None:
        log.add(
            file,
            entity_line,
            DOCUMENT,
            "the document declares XML entities (<!ENTITY ...>); entities are refused for "
            "safety (entity expansion bombs, external files): write the values out instead",
        )
        return None
    try:
        root = etree.fromstring(data, safe_parser(huge_tree=huge_tree))
    except etree.XMLSyntaxError as exc:
        log.add(file, exc.lineno, DOCUMENT, f"malformed XML: {_syntax_message(exc)}")
        return None
    dtd = root.getroottree().docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        log.add(file, 1, DOCUMENT, "the document declares XML entities; entities are refused")
        return None
    return root


def _syntax_message(exc: etree.XMLSyntaxError) -> str:
    """lxml's message without its trailing ``(<string>, line N)``."""
    return re.sub(r",? \(<string>, line \d+\)$", "", str(exc.msg or exc))


def elements(parent: etree._Element) -> list[etree._Element]:
    """Child elements of ``parent``, without comments and processing instructions."""
    return [child for child in parent if isinstance(child.tag, str)]


def namespace_of(element: etree._Element) -> str | None:
    """The namespace URI of ``element``, ``None`` if it has none."""
    return etree.QName(element).namespace


def local_name(element: etree._Element) -> str:
    """The tag of ``element`` without its namespace."""
    return etree.QName(element).localname
