"""Every Python package of the tree is listed in pyproject.toml, so a wheel is complete."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPPING = {
    "underact": "underact",
    "plugins": "underact.plugins",
    "cli": "underact.cli",
    "hands": "underact.hands",
}


def test_every_package_is_listed() -> None:
    text = (ROOT / "pyproject.toml").read_text()
    block = text[text.index("packages = [") : text.index("]", text.index("packages = ["))]
    listed = set(re.findall(r'"([\w.]+)"', block))
    found = set()
    for top, dotted in MAPPING.items():
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top).parts
            found.add(".".join((dotted, *rel)))
    # The folders of hand files are data packages: listed so that setuptools installs them
    # without warning that an importable (namespace) package is left out.
    for folder in (ROOT / "hands").iterdir():
        if folder.is_dir() and not folder.name.startswith((".", "_")):
            found.add(f"underact.hands.{folder.name}")
    assert found == listed, (
        f"missing from pyproject: {sorted(found - listed)}; stale: {sorted(listed - found)}"
    )


def test_public_names_survive_importing_every_module() -> None:
    """A lazily exported function must not share its name with a submodule: importing the
    submodule would replace the package attribute by the module."""
    import importlib
    import pkgutil

    import underact

    for info in pkgutil.walk_packages(underact.__path__, "underact."):
        if info.name.startswith("underact.viz"):
            continue  # optional dependencies
        importlib.import_module(info.name)
    for name in underact.__all__:
        obj = getattr(underact, name)
        assert not isinstance(obj, type(underact)), f"underact.{name} is a module"
