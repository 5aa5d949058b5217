"""The meshcat server's start: its URLs are read from a log file the child writes to."""

from __future__ import annotations

import tempfile
import time
from typing import Any

import pytest

from underact.viz import meshcat_server

_TEMPORARY_FILE = tempfile.TemporaryFile  # (the test replaces the module's)

# a child that prints its first URL, then its second where the file's offset is 0 (a reader's
# seek back to the start), or after 2 s
_CHILD = """
import os, time
print("zmq_url=tcp://127.0.0.1:1")
deadline = time.monotonic() + 2.0
while time.monotonic() < deadline and os.lseek(1, 0, os.SEEK_CUR) != 0:
    pass
print("web_url=http://127.0.0.1:2/static/")
time.sleep(30)
"""


class _SlowSeekFile:
    """A temporary file whose seek takes 50 ms after it has moved the offset: the window in
    which a child writing to it writes at the start of the file, widened from the
    microseconds it is (or the milliseconds a loaded machine makes of it)."""

    def __init__(self) -> None:
        self._file = _TEMPORARY_FILE()  # (closed by its close)

    def seek(self, *args: Any) -> int:
        out = self._file.seek(*args)
        time.sleep(0.05)
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._file, name)


def test_the_urls_are_read_without_moving_the_offset_the_child_writes_at(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The child's stdout is the log file, and its offset is shared with this process: a reader
    that seeks it back to 0 to read has the child's next line written over its first, and never
    sees both URLs (the meshcat server that "did not start within 30 s" now and then in a full
    test run). The URLs are read without moving the offset."""
    monkeypatch.setattr(meshcat_server, "_SERVER_CODE", _CHILD)
    monkeypatch.setattr(meshcat_server.tempfile, "TemporaryFile", _SlowSeekFile)
    proc, zmq_url, web_url = meshcat_server.start_server(timeout=5.0)
    try:
        assert (zmq_url, web_url) == ("tcp://127.0.0.1:1", "http://127.0.0.1:2/static/")
    finally:
        meshcat_server.kill(proc)
    assert proc.poll() is not None
