"""Mesh collision geometry in body contacts, by its convex hull (docs/derivations.md, "Body
contacts"): the hull's vertices, edges and faces are the box's features, so a box drawn as a
mesh gives the box's rows and equilibria; a prism's rows against central differences; a mesh
with no hull is left out with its reason."""

from __future__ import annotations

import math
import struct
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pytest
import test_body_mechanics as mechanics
from gap_checks import pair_row_central_differences
from test_body_mechanics import OPEN, PRESSED, _finger_urdf, _pressed_finger

import underact
import underact.bodies as bodies_module
from underact.bodies import _convex_hull, feature_of
from underact.grasping import free_hand_equilibrium


def _write_stl(path: Path, triangles: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
    """A binary STL of ``triangles`` (float32 coordinates, as mesh files store them)."""
    with path.open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(triangles)))
        for tri in triangles:
            f.write(struct.pack("<3f", 0.0, 0.0, 0.0))
            for v in tri:
                f.write(struct.pack("<3f", *map(float, v)))
            f.write(b"\0\0")


def _box_triangles(size: tuple[float, float, float]) -> list[Any]:
    """The 12 triangles of a box of ``size`` [m] centred at the origin (two per face)."""
    half = np.asarray(size) / 2
    corners = {
        (i, j, k): half * np.array([i, j, k]) for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)
    }
    tris = []
    for axis in range(3):
        for side in (-1, 1):
            quad = []
            for a in (-1, 1):
                for b in (-1, 1):
                    key = [0, 0, 0]
                    key[axis] = side
                    others = [x for x in range(3) if x != axis]
                    key[others[0]], key[others[1]] = a, b
                    quad.append(corners[tuple(key)])
            tris += [(quad[0], quad[1], quad[3]), (quad[0], quad[3], quad[2])]
    return tris


def _prism_triangles(radius: float, length: float, sides: int) -> list[Any]:
    """A regular prism about z: ``sides`` faces around, caps at ``±length/2`` [m]."""
    angles = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    ring = [np.array([radius * math.cos(a), radius * math.sin(a)]) for a in angles]
    top = [np.array([*r, length / 2]) for r in ring]
    bottom = [np.array([*r, -length / 2]) for r in ring]
    tris = []
    for i in range(sides):
        j = (i + 1) % sides
        tris += [(bottom[i], bottom[j], top[j]), (bottom[i], top[j], top[i])]
        tris += [(np.array([0, 0, length / 2]), top[i], top[j])]
        tris += [(np.array([0, 0, -length / 2]), bottom[j], bottom[i])]
    return tris


def _mesh_hull(tmp_path: Path, triangles: list[Any]) -> Any:
    """The convex hull body contacts take for the mesh of ``triangles``."""
    _write_stl(tmp_path / "shape.stl", triangles)
    mesh = coal.MeshLoader().load(str(tmp_path / "shape.stl"), np.ones(3))
    return _convex_hull(mesh)


def test_a_box_meshs_hull_has_the_boxs_features(tmp_path: Path) -> None:
    size = (0.02, 0.04, 0.06)
    box, hull = coal.Box(*size), _mesh_hull(tmp_path, _box_triangles(size))
    cases = [  # witness, normal: vertex, edges, faces (one on a triangle's diagonal)
        ([0.01, 0.02, 0.03], [1.0, 1.0, 1.0]),
        ([0.01, 0.02, 0.005], [1.0, 1.0, 0.0]),
        ([-0.01, 0.007, -0.03], [-1.0, 0.0, -2.0]),
        ([0.01, 0.003, 0.004], [1.0, 0.0, 0.0]),
        ([0.002, 0.004, 0.03], [0.0, 0.0, 1.0]),  # on the diagonal x/0.01 = y/0.02
        ([0.01, 0.02, 0.005], [1.0, 0.0, 0.0]),  # an edge pressed flat: the face
    ]
    for witness, normal in cases:
        p = np.array(witness)
        n = np.array(normal) / np.linalg.norm(normal)
        expected, got = feature_of(box, p, n), feature_of(hull, p, n)
        assert got.kind == expected.kind, (witness, normal)
        if got.kind == "line":  # an edge's direction either way along it
            assert abs(abs(float(got.direction @ expected.direction)) - 1.0) < 1e-12
        else:
            np.testing.assert_allclose(got.direction, expected.direction, atol=1e-12)
        if got.kind == "point":  # the vertex itself
            np.testing.assert_allclose(got.origin, expected.origin, atol=1e-9)
        else:  # a point of the same line or plane
            offset = got.origin - expected.origin
            along = offset @ got.direction
            rest = offset - along * got.direction if got.kind == "line" else along
            assert float(np.linalg.norm(rest)) < 1e-9


def _finger_with_meshes(tmp_path: Path, tip_sides: int | None) -> tuple[Any, Any]:
    """The finger over the palm of test_body_mechanics with its palm box drawn as a mesh, and
    its tip cylinder as a ``tip_sides`` prism mesh (``None``: the cylinder kept)."""
    urdf = _finger_urdf()
    start = urdf.index('<geometry><box size="', urdf.index('<link name="palm">'))
    end = urdf.index("</geometry>", start)
    sizes = urdf[start:end].split('size="')[1].split('"')[0]
    _write_stl(tmp_path / "palm.stl", _box_triangles(tuple(float(v) for v in sizes.split())))
    urdf = urdf[:start] + '<geometry><mesh filename="palm.stl"/>' + urdf[end:]
    if tip_sides is not None:
        start = urdf.index("<geometry><cylinder")
        end = urdf.index("</geometry>", start)
        radius = float(urdf[start:end].split('radius="')[1].split('"')[0])
        _write_stl(tmp_path / "tip.stl", _prism_triangles(radius, 0.02, tip_sides))
        urdf = urdf[:start] + '<geometry><mesh filename="tip.stl"/>' + urdf[end:]
    path = tmp_path / "finger.urdf"
    path.write_text(urdf)
    grasp = underact.Grasp(
        underact.load_hand(path), underact.parse_object("cylinder:diameter=10mm")
    )
    primitive = tmp_path / "primitive.urdf"
    primitive.write_text(_finger_urdf())
    reference = underact.Grasp(
        underact.load_hand(primitive), underact.parse_object("cylinder:diameter=10mm")
    )
    return grasp, reference


def test_a_finger_pressed_on_a_mesh_palm_is_the_closed_form(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    grasp, reference = _finger_with_meshes(tmp_path, None)
    assert grasp.hand.body_coverage.unchecked == ()
    (pair,) = [k for k, p in enumerate(grasp.bodies.pairs) if p.kind != "object"]
    open_eq = free_hand_equilibrium(grasp, np.array([OPEN]), grasp.initial_guess())
    eq = free_hand_equilibrium(grasp, np.array([PRESSED]), open_eq.q)
    assert eq.converged and eq.problem.bodies == (pair,)
    ref_open = free_hand_equilibrium(reference, np.array([OPEN]), reference.initial_guess())
    ref = free_hand_equilibrium(reference, np.array([PRESSED]), ref_open.q)
    assert ref.problem.bodies == eq.problem.bodies
    # the mesh file stores the box's corners in float32: its top face, 0.01 m above the box's
    # centre at y = −0.02 m, is float32(0.01) above it, 2.2·10⁻¹⁰ m lower than the box's
    monkeypatch.setattr(mechanics, "PALM_DEPTH", 0.02 - float(np.float32(0.01)))
    theta, tension, force = _pressed_finger(PRESSED)
    np.testing.assert_allclose(eq.q[:2], theta, rtol=1e-8, atol=0)
    np.testing.assert_allclose(eq.mu[0], tension, rtol=1e-8)
    np.testing.assert_allclose(eq.body_forces[0], force, rtol=1e-8)
    assert float(np.abs(eq.q[:2] - ref.q[:2]).max()) > 1e-9  # the 2.2·10⁻¹⁰ m is seen


@pytest.mark.parametrize("sides", [8, 7])
def test_mesh_on_mesh_rows_match_hpp_fcl_and_central_differences(
    tmp_path: Path, sides: int
) -> None:
    """A prism tip (8 or 7 sides: two postures) pressed on the mesh palm, an edge of its hull
    on the palm hull's face: the held row's gap is hpp-fcl's, its Jacobian and curvature those
    of central differences."""
    grasp, _ = _finger_with_meshes(tmp_path, sides)
    open_eq = free_hand_equilibrium(grasp, np.array([OPEN]), grasp.initial_guess())
    eq = free_hand_equilibrium(grasp, np.array([PRESSED]), open_eq.q)
    assert eq.converged and len(eq.problem.bodies) == 1
    (k,) = eq.problem.bodies
    bodies, q, h = grasp.bodies, eq.q, 1e-7
    assert abs(bodies.gaps(grasp.to_pinocchio(q))[k]) < 1e-8
    assert eq.body_forces[0] > 0.5
    _, jac, kept = bodies.pair_rows(q, grasp.to_pinocchio(q), [k], 2)
    hess = bodies.curvature(kept, np.array([1.0]))
    num_j, num_h = pair_row_central_differences(grasp, k, q, h)
    np.testing.assert_allclose(jac[0], num_j, atol=1e-7)
    np.testing.assert_allclose(hess, num_h, atol=1e-5 * (1 + np.abs(hess).max()))


def test_a_flat_mesh_is_left_out_with_its_reason(tmp_path: Path) -> None:
    square = [np.array(v, dtype=float) for v in ([0, 0, 0], [0.01, 0, 0], [0.01, 0.01, 0])]
    _write_stl(tmp_path / "flat.stl", [tuple(square)])
    urdf = _finger_urdf().replace(
        '<geometry><cylinder radius="',
        '<geometry><mesh filename="flat.stl"/></geometry><!-- <geometry><cylinder radius="',
        1,
    )
    urdf = urdf.replace('length="0.02"/></geometry>', 'length="0.02"/></geometry> -->', 1)
    path = tmp_path / "flat.urdf"
    path.write_text(urdf)
    grasp = underact.Grasp(
        underact.load_hand(path), underact.parse_object("cylinder:diameter=10mm")
    )
    reasons = {e.a: e.reason for e in grasp.bodies.excluded if e.b == "any"}
    assert reasons == {
        "distal_link_0": "a mesh with no convex hull (flat, or fewer than four points)"
    }


def test_a_mesh_too_large_for_its_hull_is_left_out_with_its_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A mesh file must not cost more than a bounded hull (qhull's time and memory grow with
    the points on the hull): over :data:`MAX_HULL_VERTICES` it is left out, said so."""
    monkeypatch.setattr(bodies_module, "MAX_HULL_VERTICES", 10)
    grasp, _ = _finger_with_meshes(tmp_path, 8)  # the palm box: 8 vertices; the prism: 18
    reasons = {e.a: e.reason for e in grasp.bodies.excluded if e.b == "any"}
    assert list(reasons) == ["distal_link_0"]
    assert reasons["distal_link_0"].startswith("a mesh of 18 vertices: body contacts take")
    assert grasp.hand.body_coverage.unchecked == ("distal_link",)
