r"""The map file: a reachable map as a self-contained ``.npz`` archive, validated when read.

A map file may come from anyone, so reading one opens no other file and runs nothing: the
hand a map was made from travels inside it (the URDF, xacro already expanded, and its sidecar
annotations, if any), and every part of the archive is checked before and while it is read —
the archive, each member's declared size against what the meta and the node count allow
(before anything is inflated), each ``.npy`` header (shape, dtype; no object arrays, no
pickles), the meta's keys, types and ranges, the values (finite where they must be, parents
and reasons consistent) and the hand itself (validated as :func:`~underact.load_hand`
validates a hand file). Any failure is one :class:`MapFileError` line naming the file, what is
wrong and what is allowed.

Format version 2 (``docs/cli.md`` has the table): the members of version 1 plus
``hand_urdf`` and ``hand_annotations`` (UTF-8 bytes), the meta as UTF-8 JSON bytes and the
rejection reasons as ``uint8`` codes into the meta's ``reasons`` table. Version 1 maps (which
name their hand by path) are read for their numbers; their grasp is not rebuilt.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import struct
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from underact.description.types import MIMIC_MODES
from underact.errors import UnderactError
from underact.files import atomic_write

if TYPE_CHECKING:
    from underact.description.types import HandDescription
    from underact.grasp import Grasp

#: The ``format`` of a map file's meta.
MAP_FORMAT = "underact-map"
#: Version of the map file layout written by this underact.
MAP_FORMAT_VERSION = 2
#: Versions this underact reads.
READABLE_VERSIONS = (1, 2)

#: Largest meta (UTF-8 JSON) [bytes].
MAX_META_BYTES = 1 << 20
#: Largest hand URDF or sidecar carried by a map [bytes] (the limit of a hand file).
MAX_HAND_TEXT_BYTES = 64 << 20
#: Every map may inflate to this many bytes [bytes] ...
INFLATE_FLOOR = 64 << 20
#: ... and a larger one to at most this many times its size on disk.
INFLATE_RATIO = 32
#: Most members an archive may have (a map has 16).
MAX_MEMBERS = 32
#: Longest name (hand, pad, tendon, coordinate, contact type) in the meta [characters].
MAX_NAME_CHARS = 1024
#: Longest list (coordinates, tendons, contacts) in the meta.
MAX_LIST = 10_000
#: Largest object radius or length [m].
MAX_OBJECT_SIZE = 10.0

#: The arrays of a map: dtype and dimensions (``N`` nodes, ``T`` tendons, ``Q`` configuration
#: coordinates, ``M`` contact rows), in the order of :class:`~underact.manifold.ReachableMap`.
ARRAYS: dict[str, tuple[str, tuple[str, ...]]] = {
    "alpha0": ("<f8", ("T",)),
    "step": ("<f8", ()),
    "grid": ("<i8", ("N", "T")),
    "q": ("<f8", ("N", "Q")),
    "lam": ("<f8", ("N", "M")),
    "mu": ("<f8", ("N", "T")),
    "friction": ("<f8", ("N",)),
    "margin": ("<f8", ("N",)),
    "min_normal": ("<f8", ("N",)),
    "clearance": ("<f8", ("N",)),
    "body_contacts": ("<i8", ("N",)),
    "parent": ("<i8", ("N",)),
    "reason": ("|u1", ("N",)),
}
#: The hand members of a version-2 map (UTF-8 bytes; ``hand_annotations`` empty: no sidecar).
HAND_MEMBERS = ("hand_urdf", "hand_annotations")

_DTYPE_NAMES = {"<f8": "float64", "<i8": "int64", "|u1": "uint8"}
_END_RECORD = b"PK\x05\x06"
_END_RECORD_SIZE = 22
_ZIP64_LOCATOR = b"PK\x06\x07"
_MAX_DIRECTORY_BYTES = MAX_MEMBERS * (46 + 2 * 1024)
_READ_CHUNK = 1 << 20
_MAX_NPY_HEADER = 10_000
_REBUILD = "rebuild it with `underact map HAND --object SHAPE ... --out FILE.npz`"


class MapFileError(UnderactError):
    """A map file that cannot be read or written: missing, not a map, damaged, of an unknown
    version or inconsistent. The message names the file, what is wrong and what is allowed."""


class _Invalid(Exception):
    """What is wrong, without the file (the caller adds it)."""


@dataclass(frozen=True)
class HandText:
    """The hand description a map was made from, as the bytes that were validated.

    Attributes:
        urdf_xml: The URDF (a xacro's expansion), underact annotations left in.
        annotations_xml: The sidecar annotations, if the hand had one.
        origin: Where it was read from, for messages (``<memory>`` for a new map).
    """

    urdf_xml: bytes
    annotations_xml: bytes | None = None
    origin: str = field(default="<memory>", compare=False)

    @classmethod
    def of(cls, description: HandDescription) -> HandText:
        """The text of a loaded hand."""
        return cls(description.urdf_xml, description.annotations_xml)

    def description(self, mimic: str | None = None) -> HandDescription:
        """The hand, validated as :func:`~underact.load_hand` validates files, opening none
        (:func:`~underact.description.load_hand_from_text`); ``mimic``: the map's mimic mode
        (meta ``mimic``), which may have been chosen on the command line, not in the text.

        Raises:
            MapFileError: the hand is invalid (its first problem, and how many there are).
        """
        from underact.description import load_hand_from_text
        from underact.errors import HandDescriptionError

        try:
            return load_hand_from_text(
                self.urdf_xml,
                annotations_xml=self.annotations_xml,
                name=f"{self.origin} (hand URDF)",
                annotations_name=f"{self.origin} (hand annotations)",
                mimic=mimic,
            )
        except HandDescriptionError as exc:
            more = len(exc.problems) - 1
            extra = f" (and {more} more problem{'s' * (more > 1)})" if more else ""
            raise MapFileError(
                f"map file {self.origin!r}: the hand it carries is invalid: "
                f"{_one_line(str(exc.problems[0]))}{extra}"
            ) from None


@dataclass
class MapContents:
    """What a map file holds, validated.

    Attributes:
        version: Its format version.
        meta: The self-description (without ``format``, ``version`` and ``reasons``).
        arrays: The arrays of :data:`ARRAYS`, ``reason`` as strings (``""``: in the map).
        hand: The hand it was made from (``None`` for version 1).
    """

    version: int
    meta: dict[str, Any]
    arrays: dict[str, NDArray[Any]]
    hand: HandText | None


# --------------------------------------------------------------------------------- writing
def write_map(
    path: Path,
    meta: Mapping[str, Any],
    arrays: Mapping[str, NDArray[Any]],
    hand: HandText | None,
    reasons: Sequence[str],
) -> Path:
    """Validate and write a version-2 map file atomically (a crash leaves any old file).

    The checks of :func:`read_map` run first, so a file is never written that could not be
    read back.

    Args:
        path: The ``.npz`` file.
        meta: The self-description.
        arrays: The arrays of :data:`ARRAYS` (``reason`` as strings).
        hand: The hand the map was made from.
        reasons: Every rejection reason there is (the file's code table).

    Raises:
        MapFileError: something would not read back, naming what.
    """
    file = str(path)
    if hand is None:
        raise MapFileError(
            f"map file {file!r} not written: the map carries no hand description (a map "
            f"made by map_manifold does; one read from a version-1 file does not): {_REBUILD}"
        )
    try:
        table = list(reasons)
        full = {**meta, "format": MAP_FORMAT, "version": MAP_FORMAT_VERSION, "reasons": table}
        try:
            text = json.dumps(full).encode("utf-8")
        except (TypeError, ValueError) as exc:
            raise _Invalid(f"the meta is not JSON data ({_one_line(str(exc))})") from None
        if len(text) > MAX_META_BYTES:
            raise _Invalid(f"the meta is {len(text):,} bytes; allowed: ≤ {MAX_META_BYTES:,}")
        for name, data in (
            ("hand_urdf", hand.urdf_xml),
            ("hand_annotations", hand.annotations_xml),
        ):
            if data is not None and len(data) > MAX_HAND_TEXT_BYTES:
                raise _Invalid(f"{name} is {len(data):,} bytes; allowed: ≤ {MAX_HAND_TEXT_BYTES:,}")
        layout = _check_meta(json.loads(text), set(table), MAP_FORMAT_VERSION)
        members = _encode_arrays(arrays, table)
        shapes = {name: a.shape for name, a in members.items()}
        _check_shapes(shapes, layout, MAP_FORMAT_VERSION)
        values = dict(members)
        values["reason"] = _decode_reasons(members["reason"], table)
        _check_values(values, layout)
    except _Invalid as exc:
        raise MapFileError(f"map file {file!r} not written: {exc}") from None
    members["meta"] = np.frombuffer(text, dtype=np.uint8)
    members["hand_urdf"] = np.frombuffer(hand.urdf_xml, dtype=np.uint8)
    members["hand_annotations"] = np.frombuffer(hand.annotations_xml or b"", dtype=np.uint8)
    atomic_write(path, lambda f: np.savez_compressed(f, **members))
    return path


def _encode_arrays(arrays: Mapping[str, NDArray[Any]], table: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, (dtype, _) in ARRAYS.items():
        if name not in arrays:
            raise _Invalid(f"the array {name!r} is missing")
        value = np.asarray(arrays[name])
        if name == "reason":
            codes = {reason: k + 1 for k, reason in enumerate(table)} | {"": 0}
            found, inverse = np.unique(value.astype(str), return_inverse=True)
            unknown = [str(r) for r in found if str(r) not in codes]
            if unknown:
                raise _Invalid(
                    f"reason {_show(unknown[0])} is not a rejection reason; allowed: "
                    + ", ".join(repr(r) for r in ["", *table])
                )
            lookup = np.array([codes[str(r)] for r in found], dtype=np.uint8)
            out[name] = lookup[inverse].reshape(value.shape)
        elif dtype == "<i8":
            if value.dtype.kind not in "iu":
                raise _Invalid(f"{name} has dtype {value.dtype}; allowed: integers")
            out[name] = np.array(value, dtype=dtype, order="C")
        else:
            out[name] = np.array(value, dtype=dtype, order="C")
    return out


# --------------------------------------------------------------------------------- reading
def read_map(path: str | os.PathLike[str], reasons: Sequence[str]) -> MapContents:
    """Read and validate a map file (format version 1 or 2) without opening any other file.

    Args:
        path: The ``.npz`` file.
        reasons: Every rejection reason there is (a file's reasons must be among them).

    Raises:
        MapFileError: one line naming the file, what is wrong and what is allowed.
    """
    file = str(path)
    try:
        with _open_regular(file) as f:
            return _read(f, file, set(reasons))
    except _Invalid as exc:
        raise MapFileError(f"map file {file!r}: {exc}") from None


def _open_regular(file: str) -> IO[bytes]:
    """The file opened for reading, if it is a regular file (a FIFO is not waited on)."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(file, flags)
    except FileNotFoundError:
        raise _Invalid("no such file") from None
    except IsADirectoryError:
        raise _Invalid("is a folder, not a map file") from None
    except ValueError as exc:  # an embedded NUL
        raise _Invalid(f"cannot be opened: {exc}") from None
    except OSError as exc:
        raise _Invalid(f"cannot be opened: {exc.strerror or exc}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        what = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a FIFO, device or socket)"
        raise _Invalid(f"is {what}; a map file is a .npz archive written by `underact map --out`")
    return os.fdopen(fd, "rb")


def _read(f: IO[bytes], file: str, reasons: set[str]) -> MapContents:
    size = os.fstat(f.fileno()).st_size
    if size == 0:
        raise _Invalid("is empty (0 bytes); a map file is a .npz archive: " + _REBUILD)
    _check_end_record(f, size)
    try:
        archive = zipfile.ZipFile(f)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as exc:
        raise _Invalid(f"is not a readable zip archive ({_clip(str(exc), 200)})") from None
    except (struct.error, NotImplementedError, KeyError, IndexError, UnicodeError) as exc:
        raise _Invalid(f"is not a readable zip archive ({_clip(str(exc), 200)})") from None
    with archive:
        infos = _members(archive)
        _check_budget(infos, size)
        if "meta" not in infos:
            raise _Invalid("has no member 'meta.npy': not an underact map (" + _REBUILD + ")")
        meta_header = _header(archive, infos["meta"])
        version = 2 if meta_header.dtype == "|u1" else 1
        meta = _read_meta(archive, infos["meta"], meta_header, version)
        layout = _check_meta(meta, reasons, version)
        # version 1 coded the reasons there were then, sorted (collision came later)
        table = list(meta["reasons"]) if version == 2 else sorted(reasons - {"collision"})
        _check_member_names(infos, version)
        headers = {name: _header(archive, infos[name]) for name in infos if name != "meta"}
        _check_headers(headers, layout, version)
        arrays = {name: _read_data(archive, infos[name], headers[name]) for name in headers}
    if version == 2:
        arrays["reason"] = _decode_reasons(arrays["reason"], table)
    else:
        arrays["reason"] = _check_reason_strings(arrays["reason"], reasons)
        if "clearance" not in arrays or arrays["clearance"].size == 0:
            arrays["clearance"] = np.full(arrays["grid"].shape[0], np.nan)
    if "body_contacts" not in arrays:
        arrays["body_contacts"] = np.zeros(arrays["grid"].shape[0], dtype=np.int64)
    _check_values(arrays, layout)
    hand = None
    if version == 2:
        annotations = arrays.pop("hand_annotations").tobytes()
        hand = HandText(arrays.pop("hand_urdf").tobytes(), annotations or None, origin=file)
        _check_hand(hand, meta)
    for key in ("format", "version", "reasons"):
        meta.pop(key, None)
    return MapContents(version, meta, arrays, hand)


def _check_end_record(f: IO[bytes], size: int) -> None:
    """The zip's end record: one disk, at most :data:`MAX_MEMBERS` members, no zip64.

    Checked on the raw bytes before :mod:`zipfile` reads the central directory (whose size
    would otherwise be the attacker's choice), found where :mod:`zipfile` finds it.
    """
    tail_size = min(size, _END_RECORD_SIZE + 0xFFFF)
    f.seek(size - tail_size)
    tail = f.read(tail_size)
    last = tail[-_END_RECORD_SIZE:]
    if last[:4] == _END_RECORD and last[-2:] == b"\0\0":
        at = len(tail) - _END_RECORD_SIZE
    else:
        at = tail.rfind(_END_RECORD)
        if at < 0 or at + _END_RECORD_SIZE > len(tail):
            raise _Invalid(
                "is not an underact map: not a zip archive (an .npz map is one); truncated, "
                "or another kind of file (a .npy array renamed?)"
            )
    record = struct.unpack("<4s4H2LH", tail[at : at + _END_RECORD_SIZE])
    disk, disk_of_directory, on_disk, members, directory_size = record[1:6]
    where = size - tail_size + at
    if where >= 20:
        f.seek(where - 20)
        if f.read(4) == _ZIP64_LOCATOR:
            raise _Invalid("is a zip64 archive (over 4 GB); a map underact reads is smaller")
    if disk or disk_of_directory or on_disk != members:
        raise _Invalid("is a multi-disk zip archive; a map is one file")
    if members > MAX_MEMBERS or directory_size > _MAX_DIRECTORY_BYTES:
        raise _Invalid(
            f"declares {members:,} members in a {directory_size:,}-byte directory; a map has "
            f"at most {MAX_MEMBERS}"
        )


def _members(archive: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
    """The members by array name (``q`` for ``q.npy``); no duplicates, encryption or exotic
    compression."""
    infos = archive.infolist()
    if len(infos) > MAX_MEMBERS:
        raise _Invalid(f"has {len(infos):,} members; a map has at most {MAX_MEMBERS}")
    out: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        shown = _show(info.filename)
        if not info.filename.endswith(".npy"):
            raise _Invalid(f"member {shown} is not a .npy array; a map holds only .npy members")
        name = info.filename[: -len(".npy")]
        if name in out:
            raise _Invalid(f"member {shown} appears twice")
        if info.flag_bits & 0x1:
            raise _Invalid(f"member {shown} is encrypted; a map is not")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise _Invalid(
                f"member {shown} uses compression method {info.compress_type}; allowed: "
                "stored (0) or deflated (8)"
            )
        out[name] = info
    return out


def _check_budget(infos: Mapping[str, zipfile.ZipInfo], size: int) -> None:
    """The declared inflated sizes, before anything is inflated: at most
    ``max(INFLATE_FLOOR, INFLATE_RATIO × size)`` in all."""
    total = sum(info.file_size for info in infos.values())
    budget = max(INFLATE_FLOOR, INFLATE_RATIO * size)
    if total > budget:
        raise _Invalid(
            f"its members declare {_mb(total)} once inflated from {_mb(size)} on disk; a map "
            f"may inflate to at most {_mb(budget)} (the larger of {_mb(INFLATE_FLOOR)} and "
            f"{INFLATE_RATIO}× its size): a zip bomb or a damaged file"
        )


def _check_member_names(infos: Mapping[str, zipfile.ZipInfo], version: int) -> None:
    expected = ["meta", *ARRAYS, *(HAND_MEMBERS if version == 2 else ())]
    # maps made before body contacts have no body_contacts (read as 0 per node)
    optional = {"clearance", "body_contacts"} if version == 1 else {"body_contacts"}
    unknown = sorted(set(infos) - set(expected))
    if unknown:
        raise _Invalid(
            f"has an unexpected member {_show(unknown[0] + '.npy')}; a version-{version} map "
            f"has: {', '.join(n + '.npy' for n in expected)}"
        )
    missing = [n for n in expected if n not in infos and n not in optional]
    if missing:
        raise _Invalid(
            f"has no member {missing[0] + '.npy'!r}; a version-{version} map has: "
            f"{', '.join(n + '.npy' for n in expected)}"
        )


@dataclass(frozen=True)
class _Header:
    """A member's ``.npy`` header: dtype (``numpy.dtype.str``), shape and length [bytes]."""

    name: str
    dtype: str
    shape: tuple[int, ...]
    offset: int

    @property
    def data_bytes(self) -> int:
        return math.prod(self.shape) * np.dtype(self.dtype).itemsize


def _header(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> _Header:
    """Read a member's ``.npy`` header (no data): C order, no object dtype, and a declared
    size that is exactly the header and the data it describes."""
    name = info.filename[: -len(".npy")]
    shown = repr(name + ".npy")
    try:
        with archive.open(info) as member:
            magic = member.read(8)
            if len(magic) < 8 or magic[:6] != b"\x93NUMPY" or magic[6] not in (1, 2):
                raise _Invalid(f"member {shown} is not a .npy array (version 1 or 2)")
            length_bytes = member.read(2 if magic[6] == 1 else 4)
            length = int.from_bytes(length_bytes, "little")
            if length > _MAX_NPY_HEADER:
                raise _Invalid(
                    f"member {shown} has a .npy header of {length:,} bytes; allowed: at most "
                    f"{_MAX_NPY_HEADER:,}"
                )
            header_bytes = member.read(length)
            # numpy's own header parser (ast.literal_eval of a dict), on these bytes only
            buffer = io.BytesIO(length_bytes + header_bytes)
            read = (
                np.lib.format.read_array_header_1_0
                if magic[6] == 1
                else np.lib.format.read_array_header_2_0
            )
            shape, fortran, dtype = read(buffer, max_header_size=_MAX_NPY_HEADER)
            offset = len(magic) + len(length_bytes) + len(header_bytes)
    except _Invalid:
        raise
    except (ValueError, TypeError, SyntaxError, EOFError, OSError, RuntimeError) as exc:
        raise _Invalid(
            f"member {shown} is not a readable .npy array ({_clip(str(exc), 200)})"
        ) from None
    except (zipfile.BadZipFile, zlib.error, NotImplementedError) as exc:
        raise _Invalid(f"member {shown} is damaged ({_clip(str(exc), 200)})") from None
    if dtype.hasobject or dtype.kind in "OV":
        raise _Invalid(
            f"member {name + '.npy'!r} holds Python objects (dtype {dtype.str!r}); a map holds "
            "only numbers and text (no pickles)"
        )
    if fortran:
        raise _Invalid(f"member {name + '.npy'!r} is in Fortran order; a map's are in C order")
    if any(n < 0 for n in shape):
        raise _Invalid(f"member {name + '.npy'!r} has shape {shape}; allowed: sizes ≥ 0")
    header = _Header(name, dtype.str, tuple(int(n) for n in shape), offset)
    if info.file_size != offset + header.data_bytes:
        raise _Invalid(
            f"member {name + '.npy'!r} declares {info.file_size:,} bytes once inflated, but its "
            f"header describes {offset + header.data_bytes:,} (shape {header.shape}, "
            f"{dtype.str}): damaged, or a zip bomb"
        )
    return header


def _read_data(archive: zipfile.ZipFile, info: zipfile.ZipInfo, header: _Header) -> NDArray[Any]:
    """The member's array: exactly the bytes its header describes, CRC checked."""
    out = np.empty(header.shape, dtype=np.dtype(header.dtype))
    view = out.reshape(-1).view(np.uint8).data
    total, got = header.data_bytes, 0
    try:
        with archive.open(info) as member:
            member.read(header.offset)
            while got < total:
                chunk = member.read(min(_READ_CHUNK, total - got))
                if not chunk:
                    break
                view[got : got + len(chunk)] = chunk
                got += len(chunk)
            if got == total:
                member.read(1)  # to the end: the CRC is checked there
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as exc:
        shown = repr(header.name + ".npy")
        raise _Invalid(f"member {shown} is damaged ({_clip(str(exc), 200)})") from None
    if got != total:
        raise _Invalid(
            f"member {header.name + '.npy'!r} ends after {got:,} of {total:,} bytes: truncated"
        )
    return out


def _read_meta(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo, header: _Header, version: int
) -> dict[str, Any]:
    """The meta: UTF-8 JSON bytes (version 2) or a 0-d unicode array (version 1) of at most
    :data:`MAX_META_BYTES`, holding a JSON object with ``format`` and ``version``."""
    if version == 2:
        if len(header.shape) != 1 or header.shape[0] > MAX_META_BYTES:
            raise _Invalid(
                f"member 'meta.npy' has shape {header.shape}; allowed: ({MAX_META_BYTES:,} "
                "bytes or fewer,)"
            )
    elif header.dtype[:2] != "<U" or header.shape != () or header.data_bytes > 4 * MAX_META_BYTES:
        raise _Invalid(
            f"member 'meta.npy' has dtype {header.dtype!r} and shape {header.shape}; allowed: "
            f"uint8 text of at most {MAX_META_BYTES:,} bytes"
        )
    data = _read_data(archive, info, header).tobytes()
    try:
        text = data.decode("utf-8") if version == 2 else data.decode("utf-32-le").rstrip("\0")
        meta = json.loads(text)
    except (UnicodeError, ValueError, RecursionError) as exc:
        raise _Invalid(f"its meta is not JSON text ({_clip(str(exc))})") from None
    if not isinstance(meta, dict):
        raise _Invalid(
            f"its meta is a JSON {type(meta).__name__}; allowed: a JSON object (the map's "
            "self-description)"
        )
    if meta.get("format") != MAP_FORMAT:
        raise _Invalid(f"is not an underact map (meta format {_show(meta.get('format'))})")
    found = meta.get("version")
    if found not in READABLE_VERSIONS or isinstance(found, bool):
        raise _Invalid(
            f"has format version {_show(found)}; this underact reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}: " + _REBUILD
        )
    if found != version:
        raise _Invalid(f"says format version {found} but is laid out as version {version}: damaged")
    return meta


# ------------------------------------------------------------------------ the meta's checks
@dataclass(frozen=True)
class _Layout:
    """What the meta fixes about the arrays."""

    n_tendons: int
    n_coordinates: int
    n_contacts: int
    spatial: bool
    nq: int | None
    contact_rows: int | None
    step: float
    grid_low: int
    grid_high: int


def _check_meta(meta: Mapping[str, Any], reasons: set[str], version: int) -> _Layout:
    """Keys, types and ranges of the meta; what it fixes about the arrays."""
    if version == 2:
        table = _strings(_key(meta, "reasons"), "reasons", low=0, unique=True)
        unknown = [r for r in table if r not in reasons]
        if unknown:
            raise _Invalid(
                f"meta 'reasons' holds {_show(unknown[0])}; allowed: "
                + ", ".join(repr(r) for r in sorted(reasons))
            )
    _text(_key(meta, "hand"), "hand", low=1)
    for key in ("hand_file", "annotations_file", "created"):
        # the first version-1 maps had no annotations_file
        value = meta.get(key, "") if version == 1 and key == "annotations_file" else None
        _text(_key(meta, key) if value is None else value, key, low=0, high=4096)
    obj = _mapping(_key(meta, "object"), "object")
    from underact.objects import SHAPES

    _choice(_key(obj, "kind", "object."), "object.kind", SHAPES)
    _number(
        _key(obj, "radius", "object."), "object.radius", 0.0, MAX_OBJECT_SIZE, "m", open_low=True
    )
    _number(obj.get("length", 0.0), "object.length", 0.0, MAX_OBJECT_SIZE, "m")
    contacts = _key(meta, "contacts")
    if not isinstance(contacts, list) or not 1 <= len(contacts) <= MAX_LIST:
        raise _Invalid(
            f"meta 'contacts' is {_show(contacts)}; allowed: a list of 1 to {MAX_LIST:,} "
            '{"pad": NAME, "type": NAME} objects'
        )
    for k, contact in enumerate(contacts):
        contact = _mapping(contact, f"contacts[{k}]")
        _text(_key(contact, "pad", f"contacts[{k}]."), f"contacts[{k}].pad", low=1)
        _text(_key(contact, "type", f"contacts[{k}]."), f"contacts[{k}].type", low=1)
    motion = _choice(_key(meta, "motion"), "motion", ("planar", "spatial"))
    if "mimic" in meta:  # maps before mimic couplings have none: rigid
        _choice(meta["mimic"], "mimic", MIMIC_MODES)
    coordinates = _strings(_key(meta, "coordinates"), "coordinates", low=1, unique=True)
    tendons = _strings(_key(meta, "tendons"), "tendons", low=1, unique=True)
    settings = _mapping(_key(meta, "settings"), "settings")
    step = _number(
        _key(settings, "step", "settings."), "settings.step", 0.0, 1.0, "m", open_low=True
    )
    friction = _key(settings, "max_friction", "settings.")
    if friction is not None:
        _number(friction, "settings.max_friction", 0.0, math.inf, "", allow_inf=True)
    bounds = _key(settings, "alpha_range", "settings.")
    if not isinstance(bounds, list) or len(bounds) != 2:
        raise _Invalid(f"meta 'settings.alpha_range' is {_show(bounds)}; allowed: [LO, HI] [m]")
    low = _number(bounds[0], "settings.alpha_range[0]", -1.0, 0.0, "m")
    high = _number(bounds[1], "settings.alpha_range[1]", 0.0, 1.0, "m")
    _integer(_key(settings, "max_nodes", "settings."), "settings.max_nodes", 1, None)
    _mapping(_key(settings, "solver", "settings."), "settings.solver")
    _mapping(_key(meta, "versions"), "versions")
    _mapping(_key(meta, "units"), "units")
    _number(_key(meta, "seconds"), "seconds", 0.0, math.inf, "s")
    if not isinstance(meta.get("complete", True), bool):
        raise _Invalid(f"meta 'complete' is {_show(meta['complete'])}; allowed: true, false")
    spatial = motion == "spatial"
    nq = contact_rows = None
    n_c = len(coordinates)
    if version == 2:
        nq = _integer(_key(meta, "nq"), "nq", n_c + spatial, 2 * n_c + 1)
        # the contacts' rows and the hand's closure rows (at most a few per hand coordinate)
        contact_rows = _integer(
            _key(meta, "contact_rows"), "contact_rows", 1, 6 * len(contacts) + 6 * n_c
        )
    return _Layout(
        n_tendons=len(tendons),
        n_coordinates=n_c,
        n_contacts=len(contacts),
        spatial=spatial,
        nq=nq,
        contact_rows=contact_rows,
        step=step,
        grid_low=math.ceil(low / step - 1e-9),
        grid_high=math.floor(high / step + 1e-9),
    )


def _key(d: Mapping[str, Any], key: str, prefix: str = "") -> Any:
    if key not in d:
        raise _Invalid(f"its meta has no key {prefix + key!r}: damaged, or not a map")
    return d[key]


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _Invalid(f"meta {where!r} is {_show(value)}; allowed: a JSON object")
    return value


def _text(value: Any, where: str, *, low: int, high: int = MAX_NAME_CHARS) -> str:
    if not isinstance(value, str) or not low <= len(value) <= high:
        raise _Invalid(
            f"meta {where!r} is {_show(value)}; allowed: text of {low} to {high:,} characters"
        )
    return value


def _choice(value: Any, where: str, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise _Invalid(f"meta {where!r} is {_show(value)}; allowed: {', '.join(allowed)}")
    return value


def _strings(value: Any, where: str, *, low: int, unique: bool) -> list[str]:
    ok = isinstance(value, list) and low <= len(value) <= MAX_LIST
    if ok and not all(isinstance(v, str) and 1 <= len(v) <= MAX_NAME_CHARS for v in value):
        ok = False
    if not ok:
        raise _Invalid(
            f"meta {where!r} is {_show(value)}; allowed: a list of {low} to {MAX_LIST:,} names "
            f"(text of 1 to {MAX_NAME_CHARS:,} characters)"
        )
    if unique and len(set(value)) != len(value):
        twice = next(v for v in value if value.count(v) > 1)
        raise _Invalid(f"meta {where!r} names {_show(twice)} twice; allowed: distinct names")
    return list(value)


def _number(
    value: Any,
    where: str,
    low: float,
    high: float,
    unit: str,
    *,
    open_low: bool = False,
    allow_inf: bool = False,
) -> float:
    number = value if isinstance(value, (int, float)) and not isinstance(value, bool) else None
    ok = number is not None and (math.isfinite(number) or (allow_inf and number == math.inf))
    if ok and number is not None:
        ok = (low < number if open_low else low <= number) and number <= high
    if not ok or number is None:
        span = f"{'>' if open_low else '≥'} {low:g}" + (
            f" and ≤ {high:g}" if high < math.inf else ""
        )
        unit = f" {unit}" if unit else ""
        raise _Invalid(f"meta {where!r} is {_show(value)}; allowed: a number {span}{unit}")
    return float(number)


def _integer(value: Any, where: str, low: int, high: int | None) -> int:
    ok = isinstance(value, int) and not isinstance(value, bool) and low <= value
    if not ok or (high is not None and value > high):
        span = f"{low} to {high}" if high is not None else f"≥ {low}"
        raise _Invalid(f"meta {where!r} is {_show(value)}; allowed: an integer {span}")
    return int(value)


# ---------------------------------------------------------------------- the arrays' checks
def _check_headers(headers: Mapping[str, _Header], layout: _Layout, version: int) -> None:
    """Dtypes and shapes of every array, from the headers alone (nothing read yet)."""
    for name, header in headers.items():
        expected = _expected_dtype(name, version)
        ok = header.dtype == expected or (
            expected == "<U" and header.dtype[:2] == "<U" and int(header.dtype[2:]) <= 32
        )
        if not ok:
            shown = _DTYPE_NAMES.get(expected, "text of at most 32 characters")
            raise _Invalid(
                f"member {name + '.npy'!r} has dtype {header.dtype!r}; allowed: {expected!r} "
                f"({shown})"
            )
    for name in HAND_MEMBERS:
        if name in headers:
            shape = headers[name].shape
            least = 1 if name == "hand_urdf" else 0
            if len(shape) != 1 or not least <= shape[0] <= MAX_HAND_TEXT_BYTES:
                raise _Invalid(
                    f"member {name + '.npy'!r} has shape {shape}; allowed: ({least} to "
                    f"{MAX_HAND_TEXT_BYTES:,} bytes,)"
                )
    _check_shapes({n: h.shape for n, h in headers.items()}, layout, version)


def _expected_dtype(name: str, version: int) -> str:
    if name in HAND_MEMBERS:
        return "|u1"
    if name == "reason" and version == 1:
        return "<U"
    return ARRAYS[name][0]


def _check_shapes(shapes: Mapping[str, tuple[int, ...]], layout: _Layout, version: int) -> None:
    """Every array's shape against the meta and one node count ``N`` (that of ``grid``)."""
    grid = shapes["grid"]
    if len(grid) != 2 or grid[0] < 1:
        raise _Invalid(f"member 'grid.npy' has shape {grid}; allowed: (N ≥ 1 nodes, tendons)")
    dims = {"N": grid[0], "T": layout.n_tendons}
    n_q, n_c = layout.n_coordinates, layout.n_contacts
    for symbol, name, given, low, high in (
        ("Q", "q", layout.nq, n_q + layout.spatial, 2 * n_q + 1),
        ("M", "lam", layout.contact_rows, 1, 6 * n_c + 6 * n_q),
    ):
        found = shapes[name][1] if len(shapes[name]) == 2 else -1
        dims[symbol] = given if given is not None else (found if low <= found <= high else -1)
    for name, (_, symbols) in ARRAYS.items():
        if name not in shapes:
            continue
        want = tuple(dims[s] for s in symbols)
        shape = shapes[name]
        if name == "clearance" and version == 1 and shape == (0,):
            continue
        if shape != want:
            shown = ", ".join(f"{s}={dims[s]}" if dims[s] >= 0 else s for s in symbols)
            raise _Invalid(
                f"member {name + '.npy'!r} has shape {shape}; allowed: ({shown}) — "
                f"{_dimension_note(symbols)}"
            )


def _dimension_note(symbols: Sequence[str]) -> str:
    notes = {
        "N": "N nodes as in grid.npy",
        "T": "one column per tendon of the meta",
        "Q": "the grasp's configuration coordinates (meta 'nq')",
        "M": "the grasp's contact rows (meta 'contact_rows')",
    }
    return "; ".join(notes[s] for s in dict.fromkeys(symbols)) or "a scalar"


def _check_values(arrays: Mapping[str, NDArray[Any]], layout: _Layout) -> None:
    """Finite where they must be; root, parents, grid and reasons consistent."""
    stable = arrays["reason"] == ""
    alpha0, step = arrays["alpha0"], float(arrays["step"])
    if not np.all(np.isfinite(alpha0)):
        raise _Invalid("alpha0 is not finite; allowed: finite tendon inputs [m]")
    if not (math.isfinite(step) and step > 0 and step == layout.step):
        raise _Invalid(f"step is {step!r} m; allowed: > 0 and equal to meta 'settings.step'")
    for name in ("q", "lam", "mu"):
        value = arrays[name]
        finite = np.isfinite(value).all(axis=1)
        nan = np.isnan(value).all(axis=1)
        bad = np.flatnonzero(~(finite | nan) | (stable & ~finite))
        if bad.size:
            raise _Invalid(
                f"{name} of node {int(bad[0])} is not finite; allowed: finite numbers (a row of "
                "NaN only for a node that did not converge, never in the map)"
            )
    for name in ("margin", "min_normal"):
        # +inf: no free motion left (a grasp the constraints hold rigidly), or no contact
        value = arrays[name]
        bad = np.flatnonzero(stable & ~(np.isfinite(value) | (value == np.inf)))
        if bad.size:
            raise _Invalid(
                f"{name} of stable node {int(bad[0])} is {float(value[bad[0]])!r}; allowed: a "
                "number or +inf (no free motion, or no contact)"
            )
    held = arrays["body_contacts"]
    bad = np.flatnonzero(held < 0)
    if bad.size:
        raise _Invalid(
            f"body_contacts of node {int(bad[0])} is {int(held[bad[0]])}; allowed: a count ≥ 0"
        )
    friction = arrays["friction"]
    bad = np.flatnonzero((friction < 0) | (stable & np.isnan(friction)))
    if bad.size:
        raise _Invalid(
            f"friction of node {int(bad[0])} is {float(friction[bad[0]])!r}; allowed: ≥ 0 "
            "(inf where a normal force vanishes; NaN only off the map)"
        )
    grid, parent = arrays["grid"], arrays["parent"]
    n = grid.shape[0]
    if grid.size and not (grid.min() >= layout.grid_low and grid.max() <= layout.grid_high):
        raise _Invalid(
            f"grid has offsets outside {layout.grid_low}…{layout.grid_high} steps; allowed: "
            "within meta 'settings.alpha_range'"
        )
    if np.any(grid[0] != 0) or parent[0] != -1:
        raise _Invalid("node 0 is not the root (grid offset 0, parent -1)")
    k = np.arange(1, n)
    p = parent[1:]
    bad = np.flatnonzero((p < 0) | (p >= k))
    if bad.size:
        j = int(bad[0]) + 1
        raise _Invalid(
            f"parent of node {j} is {int(parent[j])}; allowed: an earlier node (0 to {j - 1})"
        )
    bad = np.flatnonzero(~stable[p] | (np.abs(grid[1:] - grid[p]).sum(axis=1) != 1))
    if bad.size:
        j = int(bad[0]) + 1
        raise _Invalid(
            f"node {j} and its parent {int(parent[j])} are not a stable node and its grid neighbour"
        )
    if _distinct_rows(grid, layout.grid_low, layout.grid_high) != n:
        raise _Invalid("grid visits a node twice; allowed: each grid node once")


def _distinct_rows(grid: NDArray[np.int64], low: int, high: int) -> int:
    """How many distinct rows ``grid`` (offsets within ``low…high``) has: one integer key per
    row when they fit in 62 bits (a sort of ``N`` numbers), else rows compared whole."""
    span = high - low + 1
    if span ** grid.shape[1] < 1 << 62:
        weights = span ** np.arange(grid.shape[1], dtype=np.int64)
        return int(np.unique((grid - low) @ weights).size)
    return int(np.unique(grid, axis=0).shape[0])


def _decode_reasons(codes: NDArray[Any], table: Sequence[str]) -> NDArray[np.str_]:
    names = np.array(["", *table], dtype="U32")
    if codes.size and int(codes.max()) >= len(names):
        raise _Invalid(
            f"reason code {int(codes.max())} is not in the meta's table of {len(table)} reasons"
        )
    return names[codes.astype(np.intp)]


def _check_reason_strings(reason: NDArray[Any], reasons: set[str]) -> NDArray[np.str_]:
    known = np.isin(reason, np.array(["", *sorted(reasons)], dtype="U32"))
    if not known.all():
        k = int(np.flatnonzero(~known)[0])
        raise _Invalid(
            f"reason of node {k} is {_show(str(reason[k]))}; allowed: "
            + ", ".join(repr(r) for r in ["", *sorted(reasons)])
        )
    return np.asarray(reason.astype("U32"))


def _check_hand(hand: HandText, meta: Mapping[str, Any]) -> None:
    """The hand validates, and is the hand the meta describes (name, motion, pads)."""
    description = hand.description(meta.get("mimic"))
    mismatches = []
    if description.name != meta["hand"]:
        mismatches.append(f"is called {description.name!r}, not {meta['hand']!r}")
    if description.motion != meta["motion"]:
        mismatches.append(f"is {description.motion}, not {meta['motion']}")
    pads = {p.name for p in description.pads}
    missing = [c["pad"] for c in meta["contacts"] if c["pad"] not in pads]
    if missing:
        mismatches.append(f"has no pad {missing[0]!r}")
    if mismatches:
        raise MapFileError(
            f"map file {hand.origin!r}: the hand it carries {_clip(mismatches[0])} as its meta "
            "says: damaged, or parts of two maps"
        )


# -------------------------------------------------------------------------- the grasp
def rebuild_grasp(meta: Mapping[str, Any], hand: HandText | None, *, nq: int, source: str) -> Grasp:
    """The grasp a map was made from, built from the hand it carries (no file is opened).

    Checked to be that grasp: the same coordinates, tendons, contact rows and ``nq``. The
    contact references are not restored (use the map's ``q`` for poses, not for new solves).

    Raises:
        MapFileError: a map without a hand (version 1, or built by hand), or one whose hand
            does not give the map's grasp.
    """
    where = f"map file {source!r}" if source else "the map"
    if hand is None:
        raise MapFileError(
            f"{where} carries no hand description (a version-1 map names its hand by path, and "
            f"a path inside a map file is not opened): {_REBUILD}"
        )
    from underact.grasp import Grasp
    from underact.model import HandModel
    from underact.objects import ObjectShape

    description = hand.description(meta.get("mimic"))
    o = meta["object"]
    contacts = meta["contacts"]
    try:
        model = HandModel(description)
        obj = ObjectShape(o["kind"], float(o["radius"]), float(o.get("length", 0.0)))
        # a map made before body contacts says nothing: only its pads touched
        bodies = meta.get("bodies", "ignore")
        grasp = Grasp(
            model,
            obj,
            [c["type"] for c in contacts],
            pads=[c["pad"] for c in contacts],
            bodies=bodies if isinstance(bodies, str) else "?",
        )
    except UnderactError as exc:
        raise MapFileError(f"{where}: its grasp cannot be rebuilt: {_one_line(str(exc))}") from None
    checks = (
        ("coordinates", grasp.labels, meta.get("coordinates")),
        ("tendons", [t.label for t in grasp.tendons], meta.get("tendons")),
        ("nq", grasp.nq, nq),
        ("contact_rows", grasp.n_contact_rows, meta.get("contact_rows", grasp.n_contact_rows)),
    )
    for key, rebuilt, recorded in checks:
        if rebuilt != recorded:
            raise MapFileError(
                f"{where}: the rebuilt grasp has {key} {_clip(repr(rebuilt))}, the map "
                f"{_clip(repr(recorded))}: damaged, or made by another underact"
            )
    return grasp


# ------------------------------------------------------------------------------ helpers
def _show(value: Any) -> str:
    """A value from the file, for a message: its JSON type and a clipped ``repr``."""
    if isinstance(value, (dict, list)):
        return f"a JSON {'object' if isinstance(value, dict) else 'list'} {_clip(repr(value))}"
    if value is None:
        return "missing (null)"
    return _clip(repr(value))


def _clip(text: str, limit: int = 80) -> str:
    """``text`` on one line, at most ``limit`` characters."""
    text = _one_line(text)
    return text if len(text) <= limit else text[: limit - 1] + "…"


#: Control characters, written as escapes so that a message stays one line of plain text.
_CONTROLS = {c: f"\\x{c:02x}" for c in (*range(0x20), 0x7F)} | {
    ord("\n"): "\\n",
    ord("\r"): "\\r",
    ord("\t"): "\\t",
}


def _one_line(text: str) -> str:
    """``text`` with its control characters escaped."""
    return text.translate(_CONTROLS)


def _mb(n: int) -> str:
    return f"{n / (1 << 20):,.1f} MiB"
