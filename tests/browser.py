"""Headless screenshots of HTML pages with Debian's Chromium (for the meshcat view tests).

Run as a real browser must be run here: software WebGL (SwiftShader), no network services, a
throw-away profile, and a virtual-time budget so that a heavy scene has rendered before the
shot. Chromium runs in its own session; the whole process group is killed when the shot is
taken, times out or fails, so no browser process is left behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

#: Where Debian's ``chromium`` package installs the browser (``UNDERACT_CHROMIUM`` overrides).
CHROMIUM = os.environ.get("UNDERACT_CHROMIUM", "/usr/bin/chromium")
#: How to get it.
INSTALL_HINT = "apt-get install -y chromium"


class BrowserError(RuntimeError):
    """Chromium is missing, failed, or took too long."""


def chromium_path() -> str | None:
    """The Chromium executable, or ``None`` when it is not installed."""
    if os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    return shutil.which("chromium")


def chromium_available() -> bool:
    """Whether headless Chromium can be run."""
    return chromium_path() is not None


def screenshot(
    html: Path,
    png: Path,
    *,
    size: tuple[int, int] = (800, 600),
    budget_ms: int = 10_000,
    timeout: float = 90.0,
) -> Path:
    """Render ``html`` in headless Chromium and save a ``size`` (width, height) PNG.

    Args:
        html: The page (a local file).
        png: Where to write the screenshot.
        size: Window size [px].
        budget_ms: Virtual time given to the page before the shot [ms] (the page's clock, not
            the wall clock: animations and timers advance by this much).
        timeout: Wall-clock limit [s]; then Chromium is killed and :class:`BrowserError`
            raised.

    Raises:
        BrowserError: Chromium is not installed (run ``apt-get install -y chromium``), failed,
            timed out, or wrote no image.
    """
    exe = chromium_path()
    if exe is None:
        raise BrowserError(f"headless Chromium not found at {CHROMIUM}: run `{INSTALL_HINT}`")
    html = Path(html).resolve()
    if not html.is_file():
        raise BrowserError(f"no page to render at {html}")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="underact-chromium-") as profile:
        args = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            html.as_uri(),
        ]
        proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            out, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            raise BrowserError(f"chromium took longer than {timeout:g} s on {html}") from None
        finally:
            _kill_group(proc)
    if proc.returncode != 0 or not png.is_file() or png.stat().st_size == 0:
        tail = out.decode("utf-8", "replace")[-2000:]
        raise BrowserError(
            f"chromium exited with status {proc.returncode} and no screenshot of {html}:\n{tail}"
        )
    return png


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    """Kill Chromium's whole process group (renderer, GPU and zygote helpers) and reap it."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10.0)
    # Give the kernel a moment to reap the helpers before a caller counts processes.
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and _group_alive(proc.pid):
        time.sleep(0.02)


def _group_alive(pgid: int) -> bool:
    """Whether any process of group ``pgid`` is still running (not a zombie)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            return True
    return False
