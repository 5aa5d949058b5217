"""A cylinder's rim as a body-contact feature (underact.bodies: the ``circle-*`` gap cases):
``φ = min_θ F(x, θ)`` with its gradient and Hessian against central differences, against
hpp-fcl's distances of real shapes touching on the rim (also after moving them along it,
where the rim taken as a vertex at the witness is off), and the row of the tripod's fingertips
meeting rim to side against central differences of hpp-fcl's distance."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import pytest
from gap_checks import gap_central_differences

import underact
import underact.bodies as ub
from underact.bodies import GapModel, _Item, feature_of, gap_function, gap_model


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.linalg.norm(v))


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return np.asarray(pin.exp3(rng.normal(size=3)))


def _rim_items(case: str, rng: np.random.Generator) -> tuple[GapModel, list[np.ndarray]]:
    """A rim (centre, e1, e2, radius 10 mm) and a face, a sphere's centre or a rounded line
    touching it from a direction ``ν`` inside the rim's normal cone, 1 mm apart; the search
    starts 0.05 rad off the nearest rim point."""
    frame = _rotation(rng)
    e1, e2, axis = frame[:, 0], frame[:, 1], frame[:, 2]
    centre = 0.01 * rng.normal(size=3)
    ring, theta = 0.01, float(rng.uniform(-np.pi, np.pi))
    radial = np.cos(theta) * e1 + np.sin(theta) * e2
    beta = float(rng.uniform(0.2, 1.3))
    nu = np.cos(beta) * radial + np.sin(beta) * axis
    w = centre + ring * radial
    r, gap = 0.005, 0.001
    if case == "circle-plane":
        other, radius = [-nu, w + gap * nu + 0.003 * _unit(np.cross(nu, axis))], 0.0
    elif case == "circle-point":
        other, radius = [w + (r + gap) * nu], r
    else:
        u = _unit(np.cross(nu, rng.normal(size=3)))
        other, radius = [w + (r + gap) * nu + 0.003 * u, u], r
    x = [centre, e1, e2, *other]
    points = [True, False, False, *([True] if case == "circle-point" else [])]
    if case != "circle-point":
        points += [False, True] if case == "circle-plane" else [True, False]
    items = [_Item(0 if i < 3 else 1, v, p) for i, (v, p) in enumerate(zip(x, points, strict=True))]
    return GapModel(case, items, radius, ring=ring, angle=theta + 0.05), x


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("case", ["circle-plane", "circle-point", "circle-line"])
def test_rim_gap_derivatives_match_central_differences(case: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    model, x = _rim_items(case, rng)
    value, grad, hess = gap_function(model, x)
    assert value == pytest.approx(0.001, abs=1e-15)  # the nearest rim point found
    num_grad, num_hess = gap_central_differences(model, x)
    np.testing.assert_allclose(grad.reshape(-1), num_grad, atol=1e-8)
    np.testing.assert_allclose(hess, num_hess, atol=1e-7 * (1 + np.abs(hess).max()))
    np.testing.assert_allclose(hess, hess.T, atol=1e-12)


@pytest.mark.parametrize("case", ["circle-plane", "circle-point", "circle-line"])
def test_rims_of_many_entries_are_each_entrys(case: str) -> None:
    """The search along the rim over entries at once (each its own Newton steps and
    halvings, from its own start; for the face, one rim lying flat: no ``1/F_θθ``
    correction there) gives, entry by entry, the gap and derivatives of each alone."""
    rng = np.random.default_rng(5)
    entries = [_rim_items(case, rng) for _ in range(4)]
    entries[1] = (replace(entries[1][0], angle=entries[1][0].angle + 1.2), entries[1][1])
    if case == "circle-plane":
        axis = np.array([0.0, 0.0, 1.0])
        x = [np.array([0.0, 0.0, 0.002]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
        x += [-axis, np.array([0.3, -0.2, 0.001])]
        entries.append((replace(entries[0][0], angle=0.4), x))
    models = [m for m, _ in entries]
    x = [np.array([e[1][i] for e in entries]) for i in range(len(entries[0][1]))]
    value, grad, hess = ub._rim_gaps(
        case,
        x,
        np.array([m.radius for m in models]),
        np.array([m.ring for m in models]),
        np.array([m.angle for m in models]),
    )
    assert grad is not None and hess is not None
    for n, (model, items) in enumerate(entries):
        v, g, h = gap_function(model, items)
        assert value[n] == pytest.approx(v, abs=1e-16)
        np.testing.assert_allclose(grad[n], g, rtol=0, atol=1e-13)
        np.testing.assert_allclose(hess[n], h, rtol=0, atol=1e-10 * (1 + np.abs(h).max()))
    np.testing.assert_allclose(value[:4], 0.001, atol=1e-15)  # each entry's nearest rim point
    alone = ub._rim_gaps(
        case,
        x,
        *(np.array([getattr(m, a) for m in models]) for a in ("radius", "ring", "angle")),
        order=0,
    )
    np.testing.assert_array_equal(alone[0], value)


def test_a_rim_witness_is_a_circle_unless_the_rim_lies_flat() -> None:
    cylinder = coal.Cylinder(0.01, 0.016)  # radius 10 mm, half-length 8 mm
    p = np.array([0.006, 0.008, 0.008])
    rim = feature_of(cylinder, p, _unit(np.array([0.6, 0.8, 1.0])))
    assert rim.kind == "circle" and rim.ring == 0.01
    np.testing.assert_allclose(rim.origin, [0.0, 0.0, 0.008])
    np.testing.assert_allclose(rim.direction, [0.0, 0.0, 1.0])
    assert rim.angle == pytest.approx(np.arctan2(0.008, 0.006))
    flat = feature_of(cylinder, p, _unit(np.array([0.6e-4, 0.8e-4, 1.0])))
    assert flat.kind == "point"  # every rim point about equally close: the witness as a vertex
    np.testing.assert_allclose(flat.origin, p)
    # a rim on a sharp vertex or on a rim: the vertex model of before
    vertex = ub.Feature("point", np.zeros(3), np.zeros(3), 0.0)
    model = gap_model(rim, vertex, np.zeros(3), 0.0, np.array([0.0, 0.0, 1.0]), p)
    assert model.case == "plane-point"
    np.testing.assert_array_equal(model.items[1].local, p)
    assert gap_model(rim, rim, p, 0.0, np.array([0.0, 0.0, 1.0]), p).case == "plane-point"


def test_a_rim_lying_flat_on_a_face_is_every_rim_point_alike() -> None:
    """``F_θθ = 0`` (the face normal to the rim's axis): the gap is the face's distance of the
    rim's plane, its gradient that of any rim point, and no correction by ``1/F_θθ``."""
    axis = np.array([0.0, 0.0, 1.0])
    x = [np.array([0.0, 0.0, 0.002]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    x += [-axis, np.array([0.3, -0.2, 0.001])]
    items = [_Item(0, v, p) for v, p in zip(x, [True, False, False, False, True], strict=True)]
    model = GapModel("circle-plane", items, 0.0, ring=0.01, angle=0.4)
    value, grad, hess = gap_function(model, x)
    assert value == pytest.approx(-0.001, abs=1e-15)
    assert np.all(np.isfinite(grad)) and np.all(np.isfinite(hess))
    np.testing.assert_allclose(grad[0], -axis, atol=1e-15)  # ∂φ/∂(centre) = n


# ------------------------------------------------------------------ against hpp-fcl
def _distance(s1: Any, m1: pin.SE3, s2: Any, m2: pin.SE3) -> tuple[float, Any]:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = req.epa_tolerance = 1e-14
    req.gjk_max_iterations = req.epa_max_iterations = 10000
    res = coal.DistanceResult()
    coal.distance(
        s1,
        coal.Transform3s(m1.rotation, m1.translation),
        s2,
        coal.Transform3s(m2.rotation, m2.translation),
        req,
        res,
    )
    return float(res.min_distance), res


def _models(s1: Any, m1: pin.SE3, s2: Any, m2: pin.SE3) -> tuple[GapModel, GapModel]:
    """The gap model of two shapes placed at ``m1``, ``m2`` (items in world coordinates at
    this placement, as ``BodyContacts.pair_geometry(world=True)`` builds it) and the model of
    before (the rim as a vertex at the witness)."""
    _, res = _distance(s1, m1, s2, m2)
    pa, pb, n = res.getNearestPoint1(), res.getNearestPoint2(), res.normal
    fa = ub._in_frame(feature_of(s1, m1.actInv(pa), m1.rotation.T @ n), m1)
    fb = ub._in_frame(feature_of(s2, m2.actInv(pb), -(m2.rotation.T @ n)), m2)
    new = gap_model(fa, fb, pb, 0.0, n, pa)
    old = gap_model(ub._rim_vertex(fa, pa), ub._rim_vertex(fb, pb), pb, 0.0, n, pa)
    return new, old


def _moved(model: GapModel, moves: tuple[pin.SE3, pin.SE3]) -> list[np.ndarray]:
    """The model's items after the bodies moved by ``moves`` (world displacements)."""
    return [
        moves[i.side].act(i.local) if i.point else moves[i.side].rotation @ i.local
        for i in model.items
    ]


def _tilted(axis_angle: float, lowest: float) -> pin.SE3:
    """The 10 mm × 16 mm cylinder tilted ``axis_angle`` about x, its bottom rim's lowest
    point at height ``lowest``."""
    rot = pin.exp3(np.array([axis_angle, 0.0, 0.0]))
    centre_bottom = -0.008 * rot[:, 2]
    drop = centre_bottom[2] - 0.01 * np.hypot(rot[2, 0], rot[2, 1])
    return pin.SE3(rot, np.array([0.001, -0.002, lowest - drop]))


def _about(axis_point: np.ndarray, axis: np.ndarray, angle: float) -> pin.SE3:
    """A world rotation by ``angle`` about the line through ``axis_point`` along ``axis``."""
    rot = pin.exp3(angle * axis)
    return pin.SE3(rot, axis_point - rot @ axis_point)


CYLINDER = coal.Cylinder(0.01, 0.016)
TOL = 1e-9  # hpp-fcl's distance of curved shapes to about 1e-11 m at its tightest


def _check_moves(
    s1: Any, m1: pin.SE3, s2: Any, m2: pin.SE3, moves: list[tuple[pin.SE3, pin.SE3]], case: str
) -> None:
    new, old = _models(s1, m1, s2, m2)
    assert new.case == case
    assert gap_function(new, [i.local for i in new.items])[0] == pytest.approx(
        _distance(s1, m1, s2, m2)[0], abs=TOL
    )
    for move_a, move_b in moves:
        truth = _distance(s1, move_a * m1, s2, move_b * m2)[0]
        phi_new = gap_function(new, _moved(new, (move_a, move_b)))[0]
        phi_old = gap_function(old, _moved(old, (move_a, move_b)))[0]
        assert abs(phi_new - truth) < TOL
        assert abs(phi_old - truth) > 1000 * TOL  # the vertex of before is off


def test_a_rim_on_a_box_face_matches_hpp_fcl_as_it_rolls_along_the_rim() -> None:
    box = coal.Box(0.1, 0.1, 0.02)  # top face at z = 0.01
    m_box = pin.SE3.Identity()
    m_cyl = _tilted(0.5, 0.011)  # 1 mm above the face
    axis, centre = m_cyl.rotation[:, 2], m_cyl.translation
    moves = [(_about(centre, axis, angle), pin.SE3.Identity()) for angle in (0.1, -0.2, 0.3)] + [
        (
            pin.SE3(np.eye(3), np.array([0.004, 0.003, -0.0005])) * _about(centre, axis, 0.2),
            pin.SE3.Identity(),
        )
    ]
    _check_moves(CYLINDER, m_cyl, box, m_box, moves, "circle-plane")


def test_a_sphere_on_a_rim_matches_hpp_fcl_as_it_slides_along_the_rim() -> None:
    m_cyl = pin.SE3(pin.exp3(np.array([0.3, -0.2, 0.1])), np.array([0.01, 0.0, -0.02]))
    rot = m_cyl.rotation
    theta, beta = 0.7, 0.6
    radial = rot @ np.array([np.cos(theta), np.sin(theta), 0.0])
    nu = np.cos(beta) * radial + np.sin(beta) * rot[:, 2]
    w = m_cyl.act(np.array([0.01 * np.cos(theta), 0.01 * np.sin(theta), 0.008]))
    sphere = coal.Sphere(0.005)
    m_sphere = pin.SE3(np.eye(3), w + 0.006 * nu)  # 1 mm apart
    top = m_cyl.act(np.array([0.0, 0.0, 0.008]))
    moves = [(pin.SE3.Identity(), _about(top, rot[:, 2], angle)) for angle in (0.2, -0.4)]
    tangent = rot @ np.array([-np.sin(theta), np.cos(theta), 0.0])
    moves += [(pin.SE3.Identity(), pin.SE3(np.eye(3), 0.002 * tangent + 0.0003 * nu))]
    _check_moves(CYLINDER, m_cyl, sphere, m_sphere, moves, "circle-point")


def test_a_rim_on_a_cylinders_side_matches_hpp_fcl_as_it_slides_along_the_rim() -> None:
    m_a = pin.SE3(pin.exp3(np.array([-0.2, 0.4, 0.3])), np.array([0.0, 0.01, 0.0]))
    rot = m_a.rotation
    theta, beta = -1.1, 0.9
    radial = rot @ np.array([np.cos(theta), np.sin(theta), 0.0])
    nu = np.cos(beta) * radial + np.sin(beta) * rot[:, 2]
    w = m_a.act(np.array([0.01 * np.cos(theta), 0.01 * np.sin(theta), 0.008]))
    u = _unit(np.cross(nu, rot[:, 2] + 0.3 * radial))
    frame_b = np.column_stack([nu, np.cross(u, nu), u])
    m_b = pin.SE3(frame_b, w + (0.01 + 0.001) * nu + 0.002 * u)
    top = m_a.act(np.array([0.0, 0.0, 0.008]))
    moves = [(pin.SE3.Identity(), _about(top, rot[:, 2], angle)) for angle in (0.15, -0.3)]
    moves += [(_about(top, rot[:, 2], 0.25), pin.SE3.Identity())]
    _check_moves(CYLINDER, m_a, CYLINDER, m_b, moves, "circle-line")


# ------------------------------------------------------------------ the tripod's fingertips
def test_the_tripods_fingertips_meeting_rim_to_side_match_hpp_fcl(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two fingertip cylinders of the bundled tripod, closed until they are 0.4 mm apart rim
    to side: the row's gap, Jacobian and curvature against hpp-fcl's distance (central
    differences: first along each coordinate, second along random directions) and against
    central differences of the row; the rim taken as a vertex misses the curvature."""
    hand = underact.load_hand("ihy-tripod")
    grasp = underact.Grasp(hand, underact.parse_object("sphere:diameter=40mm"), "point")
    root = underact.initial_grasp(grasp, squeeze=0.001).equilibrium
    bodies = grasp.bodies
    k = [p.label for p in bodies.pairs].index("f1_distal_link_1 – f2_distal_link_1")
    req = bodies._geometry_data.distanceRequests[k]
    req.gjk_tolerance, req.gjk_max_iterations = 1e-15, 10000  # hpp-fcl to about 1e-11 m

    def gap(q: np.ndarray) -> float:
        return float(bodies.gaps(grasp.to_pinocchio(q))[k])

    def closed(s: float) -> np.ndarray:
        q = root.q.copy()
        q[: grasp.n_theta] *= s
        return np.asarray(q)

    lo, hi = 1.2, 1.3  # the fingers closed alike, until the tips are 20 µm apart
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(closed(mid)) > 2e-5 else (lo, mid)
    rng = np.random.default_rng(0)
    q = grasp.integrate(closed(lo), 0.01 * rng.normal(size=grasp.nv))  # and a little askew
    assert 1e-4 < gap(q) < 1e-3
    g, jac, kept = bodies.pair_rows(q, grasp.to_pinocchio(q), [k], 2)
    assert kept[0][0].model.case == "circle-line"
    assert abs(g[0] - gap(q)) < 1e-10
    hess = bodies.curvature(kept, np.array([1.0]))
    h = 1e-4
    num_j = np.array(
        [
            (gap(grasp.integrate(q, h * e)) - gap(grasp.integrate(q, -h * e))) / (2 * h)
            for e in np.eye(grasp.nv)
        ]
    )
    np.testing.assert_allclose(jac[0], num_j, atol=1e-6)
    h = 1e-7
    num_h = np.zeros((grasp.nv, grasp.nv))
    for i, e in enumerate(np.eye(grasp.nv)):
        qp, qm = grasp.integrate(q, h * e), grasp.integrate(q, -h * e)
        jp = bodies.pair_rows(qp, grasp.to_pinocchio(qp), [k], 1)[1]
        jm = bodies.pair_rows(qm, grasp.to_pinocchio(qm), [k], 1)[1]
        num_h[i] = (jp[0] - jm[0]) / (2 * h)
    np.testing.assert_allclose(hess, num_h, atol=1e-5 * (1 + np.abs(hess).max()))
    monkeypatch.setattr(ub, "_RIM_TOL", np.inf)  # the rim as a vertex at the witness
    old = bodies.curvature(bodies.pair_rows(q, grasp.to_pinocchio(q), [k], 2)[2], np.array([1.0]))
    h = 1e-3
    worst_new = worst_old = 0.0
    for v in rng.normal(size=(5, grasp.nv)):
        v /= np.linalg.norm(v)
        second = (
            gap(grasp.integrate(q, h * v)) - 2 * gap(q) + gap(grasp.integrate(q, -h * v))
        ) / h**2
        worst_new = max(worst_new, abs(v @ hess @ v - second))
        worst_old = max(worst_old, abs(v @ old @ v - second))
    assert worst_new < 2e-4 < 1e-3 < worst_old  # |∇²g| ≈ 0.02 m/rad²


# ------------------------------------------------------------------ a witness off the rim
def test_a_witness_just_inside_the_rim_with_a_rims_normal_is_on_the_rim() -> None:
    """GJK's witness on a curved surface lies on a chord of support points, inside the surface
    by the chord's sagitta (2.5e-7 m measured on the tripod's fingertips, beyond FEATURE_TOL):
    with a normal that only the rim has (radial and axial components both well above zero),
    it is the rim — not the cap (whose plane-point gap with that normal was 1.4 mm off) nor a
    vertex inside the cylinder; a normal along the cap's or the side's is theirs."""
    cylinder = coal.Cylinder(0.01, 0.016)  # radius 10 mm, half-length 8 mm
    theta, inside = 0.9, 2.5e-7
    radial = np.array([np.cos(theta), np.sin(theta), 0.0])
    rim_normal = _unit(radial + np.array([0.0, 0.0, 2.0]))
    on_cap = (0.01 - inside) * radial + np.array([0.0, 0.0, 0.008])  # on the cap plane
    below = (0.01 - inside) * radial + np.array([0.0, 0.0, 0.008 - inside])  # on neither
    on_side = 0.01 * radial + np.array([0.0, 0.0, 0.008 - inside])  # on the side
    for p in (on_cap, below, on_side):
        rim = feature_of(cylinder, p, rim_normal)
        assert rim.kind == "circle" and rim.ring == 0.01
        np.testing.assert_allclose(rim.origin, [0.0, 0.0, 0.008])
        assert rim.angle == pytest.approx(theta)
    assert feature_of(cylinder, on_cap, np.array([0.0, 0.0, 1.0])).kind == "plane"
    assert feature_of(cylinder, on_side, radial).kind == "line"
    # inside the side or the cap away from the rim, with their normal: theirs (was: a vertex
    # inside the cylinder at the witness)
    side = feature_of(cylinder, (0.01 - inside) * radial, radial)
    assert side.kind == "line" and side.radius == 0.01
    np.testing.assert_allclose(side.origin, 0.0, atol=1e-15)
    inner = 0.004 * radial + np.array([0.0, 0.0, 0.008 - inside])
    cap = feature_of(cylinder, inner, np.array([0.0, 0.0, 1.0]))
    assert cap.kind == "plane"
    np.testing.assert_allclose(cap.direction, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(cap.origin, [*inner[:2], 0.008], rtol=0, atol=1e-15)
    # off the side with a normal that is not the side's: no feature there, the witness
    assert feature_of(cylinder, (0.01 - inside) * radial, rim_normal).kind == "point"
    far = 0.009 * radial + np.array([0.0, 0.0, 0.008])  # 1 mm in from the rim: the cap
    assert feature_of(cylinder, far, rim_normal).kind == "plane"


#: A configuration of the tripod's body map (ihy-tripod, 40 mm sphere, point contacts: the
#: node (−6, −7, −6) of the ±2 mm map of 0.25 mm steps) where the SQP's line search stalled,
#: and its last step: ``f1_distal_link_1 – f2_distal_link_1`` holds, rim (f2's fingertip) to
#: side (f1's), 37 nm apart; 2·10⁻⁸ of the step further hpp-fcl's witness on the rim lies
#: 1.04·10⁻⁷ m inside the side, which named it a cap and made the gap −1.41 mm.
_STALLED_Q = np.array(
    [
        2.8518951666515935e-01, 8.9722905272951881e-01, 2.6751512611502359e-01,
        -2.1696751669164011e-03, 2.7817530285165559e-01, 9.7090621138639810e-01,
        2.1400247479778792e-01, -6.3112485938814859e-03, 2.8227450180222091e-01,
        9.0340202537343761e-01, 1.7814096201437088e-01, -2.1956220836797818e-03,
        -6.2872759357933863e-05, 8.6070327524909504e-05, 6.7837780523045413e-02,
        -1.6042738684672334e-02, -1.1264322187240753e-02, 3.9105431026112923e-11,
        9.9980785433059949e-01,
    ]
)  # fmt: skip
_STALLED_STEP = np.array(
    [
        5.1801696733326531e-07, -1.0969771054067608e-06, -8.4548370736158547e-08,
        2.9214174035306665e-05, -2.0676832176596397e-06, 4.3786232791120211e-06,
        -6.8507055469899046e-05, -9.8030559533293001e-06, 4.6571499940395905e-07,
        -9.8622000297973708e-07, 1.3584497969008614e-05, 2.3983026941781596e-06,
        9.5577790699183720e-09, 1.1357348598758252e-08, -6.8390959537422583e-08,
        -3.2390287592723673e-06, 3.2814758309091074e-06, 8.9068186537678039e-08,
    ]
)  # fmt: skip


def _rim_to_side(bodies: Any, k: int, q_pin: np.ndarray) -> float:
    """The distance [m] of pair ``k``'s second cylinder's rim (the cap nearer the first) from
    the first's side, independently of hpp-fcl and of the gap models: the rim sampled at 2·10⁵
    angles, each point's distance from the first's axis segment less its radius, the least
    refined by a parabola through it and its neighbours."""
    i, j = bodies._ends[k]
    pin.updateGeometryPlacements(
        bodies.model, bodies._data, bodies.geometry, bodies._geometry_data, q_pin
    )
    ma, mb = bodies._geometry_data.oMg[i], bodies._geometry_data.oMg[j]
    sa, sb = bodies._shapes[i], bodies._shapes[j]
    axis, centre = ma.rotation[:, 2], ma.translation
    cap = np.sign((centre - mb.translation) @ mb.rotation[:, 2])
    rim_centre = mb.translation + cap * sb.halfLength * mb.rotation[:, 2]

    def distance(theta: np.ndarray) -> np.ndarray:
        c = rim_centre + sb.radius * (
            np.cos(theta)[:, None] * mb.rotation[:, 0] + np.sin(theta)[:, None] * mb.rotation[:, 1]
        )
        s = np.clip((c - centre) @ axis, -sa.halfLength, sa.halfLength)
        far = np.linalg.norm(c - centre - s[:, None] * axis, axis=1) - sa.radius
        assert np.abs(s[int(np.argmin(far))]) < sa.halfLength  # the nearest on a's side
        return np.asarray(far)

    theta = np.linspace(-np.pi, np.pi, 200_000, endpoint=False)
    f = distance(theta)
    m = int(np.argmin(f))
    h = theta[1] - theta[0]
    lo, mid, hi = distance(theta[m] + np.array([-h, 0.0, h]))
    return float(mid - (hi - lo) ** 2 / (8.0 * (hi - 2.0 * mid + lo)))


def test_the_tripods_stalled_rim_gap_is_continuous_and_the_true_distance() -> None:
    """Along the stalled step of the tripod's node (−6, −7, −6) the held gap is continuous
    (it jumped by 1.4 mm at a step of 7·10⁻¹⁰ rad, the witness just inside the rim taken as
    the cap) and is the rim-to-side distance sampled independently."""
    hand = underact.load_hand("ihy-tripod")
    grasp = underact.Grasp(hand, underact.parse_object("sphere:diameter=40mm"), "point")
    bodies = grasp.bodies
    k = [p.label for p in bodies.pairs].index("f1_distal_link_1 – f2_distal_link_1")
    gaps = []
    for t in (0.0, 1e-8, 2e-8, 1e-7, 1e-5, 1e-3):
        q_pin = grasp.to_pinocchio(grasp.integrate(_STALLED_Q, t * _STALLED_STEP))
        gaps.append(float(bodies.gap_values(q_pin, [k])[0]))
        assert bodies.touching([k], bodies.active_distances(q_pin, bodies.groups[k]).gap) == [k]
        assert abs(gaps[-1] - _rim_to_side(bodies, k, q_pin)) < 1e-12
    assert abs(gaps[0] - 3.6947e-8) < 1e-12
    # 10⁻⁵ of the step moves the gap by 4·10⁻¹³ m, all of it by 4·10⁻¹¹ m (was: 1.4 mm)
    assert np.abs(np.diff(gaps[:5])).max() < 1e-12 and abs(gaps[5] - gaps[0]) < 1e-10
