"""A third party adds a contact type from outside the package, through entry points only.

The test writes a tiny distribution (a module and its ``.dist-info`` with ``entry_points.txt``)
into a temporary folder, puts it on ``sys.path``, and checks that underact finds the new contact
by name, that the CLI-level machinery (``Grasp``, mobility) uses it, and that it passes the same
derivative and batch checks as the built-ins. The plugin is the example of ``docs/plugins.md``:
it uses only the public helpers documented there.
"""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import planar_grasp
from test_batch import check_batch_rows
from test_derivatives import check_contact_curvature, check_contact_jacobian

from underact import registry
from underact.analysis.mobility import mobility

PLUGIN = '''
"""A frictionless sliding contact: the disc stays on the pad but may slide along it."""
from underact.plugins.contacts.base import contract
from underact.plugins.contacts.planar import PlanarDiscContact


class PlanarSliding(PlanarDiscContact):
    name = "sliding"
    rows = 2
    dof_removed = 1
    n_coords = 1
    row_labels = ("x", "y")

    def residual(self, state):
        return self.position_rows(state).value

    def jacobian(self, state):
        return self.position_rows(state).jacobian

    def curvature(self, state, lam):
        return contract(lam, self.position_rows(state, second=True).hessian)
'''


@pytest.fixture
def third_party(tmp_path: Path) -> Iterator[None]:
    (tmp_path / "thirdparty_contact.py").write_text(PLUGIN)
    info = tmp_path / "thirdparty_contact-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: thirdparty-contact\nVersion: 0.1\n"
    )
    (info / "entry_points.txt").write_text(
        textwrap.dedent(
            """\
            [underact.contacts]
            sliding = thirdparty_contact:PlanarSliding
            """
        )
    )
    sys.path.insert(0, str(tmp_path))
    registry.contacts.reload()
    yield
    sys.path.remove(str(tmp_path))
    sys.modules.pop("thirdparty_contact", None)
    registry.contacts.reload()


def test_entry_point_contact_is_found_and_used(third_party: None, rng: np.random.Generator) -> None:
    assert "sliding" in registry.contacts.names()
    assert {"rolling", "no-slide", "point", "soft-finger"} <= set(registry.contacts.names())
    grasp = planar_grasp("sliding")
    closure = grasp.assemble()
    count = mobility(grasp, closure.q)
    assert count.grubler == 4 + 3 - 2 * 1 - 2
    assert count.instantaneous == count.grubler  # pin joints: no internal modes; s eliminated
    check_contact_jacobian(grasp, rng)
    check_contact_curvature(grasp, rng)
    check_batch_rows(grasp, rng)


def test_plugin_is_gone_without_its_distribution() -> None:
    assert "sliding" not in registry.contacts.names()
