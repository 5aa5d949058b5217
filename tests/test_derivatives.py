"""Every Jacobian and curvature term against central finite differences.

Parameterised over the plugin registries — every registered contact, joint and tendon plugin,
built in or installed through entry points — so a new plugin gets the same checks
(``tests/plugin_cases.py`` builds each a grasp from the registries alone). Configurations are
random (fixed seed) perturbations of an assembled grasp, where the contact residual is *not*
zero: the derivatives must hold everywhere, not just on the constraint set.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import spatial_grasp
from plugin_cases import contact_cases, contact_grasp, joint_grasp, tendon_grasp

from underact import registry
from underact.grasp import Grasp
from underact.kinematics import kinematic_hessian

H = 1e-6


def perturbed(grasp: Grasp, rng: np.random.Generator, scale: float = 0.05) -> np.ndarray:
    closure = grasp.assemble()
    return grasp.integrate(closure.q, scale * rng.standard_normal(grasp.nv))


def fd_jacobian(grasp: Grasp, f, q: np.ndarray, h: float = H) -> np.ndarray:  # type: ignore[no-untyped-def]
    cols = []
    for i in range(grasp.nv):
        e = np.zeros(grasp.nv)
        e[i] = h
        cols.append((f(grasp.integrate(q, e)) - f(grasp.integrate(q, -e))) / (2 * h))
    return np.stack(cols, axis=-1)


def test_kinematic_hessian_layout_matches_finite_differences(rng: np.random.Generator) -> None:
    """Pinocchio 4.1 scrambles the Hessian layout (docs/derivations.md); our reordering must
    match FD, so that an upstream fix is caught."""
    grasp = spatial_grasp()
    model = grasp.hand.pin_model
    data = model.createData()
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    fid = grasp.hand.link_frame("f1_distal")

    def jac(qp: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)

    jac(q)
    pin.computeJointKinematicHessians(model, data)
    hess = kinematic_hessian(model, data, fid)
    for b in range(model.nv):
        e = np.zeros(model.nv)
        e[b] = H
        fd = (jac(pin.integrate(model, q, e)) - jac(pin.integrate(model, q, -e))) / (2 * H)
        np.testing.assert_allclose(hess[:, :, b], fd, atol=1e-7)


@pytest.mark.parametrize(("contact", "pad_shape"), contact_cases())
def test_contact_jacobian(contact: str, pad_shape: str, rng: np.random.Generator) -> None:
    check_contact_jacobian(contact_grasp(contact, pad_shape), rng)


def check_contact_curvature(grasp: Grasp, rng: np.random.Generator) -> None:
    """``Σ λ_i ∇²ω_i`` against FD of ``Ωᵀλ`` (symmetrised: Lie-group object coordinates)."""
    for _ in range(3):
        q = perturbed(grasp, rng)
        lam = rng.standard_normal(grasp.n_contact_rows)
        curv = grasp.contact_curvature(grasp.state(q), lam)
        np.testing.assert_allclose(curv, curv.T, atol=1e-12)
        fd = fd_jacobian(
            grasp, lambda x, lam=lam: grasp.contact_jacobian(grasp.state(x, order=1)).T @ lam, q
        )
        np.testing.assert_allclose(curv, 0.5 * (fd + fd.T), atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize(("contact", "pad_shape"), contact_cases())
def test_contact_curvature(contact: str, pad_shape: str, rng: np.random.Generator) -> None:
    check_contact_curvature(contact_grasp(contact, pad_shape), rng)


@pytest.mark.parametrize(("contact", "pad_shape"), contact_cases())
def test_contact_second_difference_along_directions(
    contact: str, pad_shape: str, rng: np.random.Generator
) -> None:
    """``vᵀ(Σλ∇²ω)v = d²/dε² λᵀω(q ⊕ εv)``: the curvature from the residual alone."""
    grasp = contact_grasp(contact, pad_shape)
    q = perturbed(grasp, rng)
    lam = rng.standard_normal(grasp.n_contact_rows)
    curv = grasp.contact_curvature(grasp.state(q), lam)
    h = 1e-4
    for _ in range(4):
        v = rng.standard_normal(grasp.nv)

        def f(eps: float, v: np.ndarray = v) -> float:
            return float(
                lam @ grasp.contact_residual(grasp.state(grasp.integrate(q, eps * v), order=1))
            )

        second = (f(h) - 2 * f(0.0) + f(-h)) / h**2
        assert second == pytest.approx(v @ curv @ v, rel=1e-4, abs=1e-6)


def check_contact_jacobian(grasp: Grasp, rng: np.random.Generator) -> None:
    """``Ω`` against central differences of ``ω`` at three perturbed configurations."""
    for _ in range(3):
        q = perturbed(grasp, rng)
        jac = grasp.contact_jacobian(grasp.state(q))
        fd = fd_jacobian(grasp, lambda x: grasp.contact_residual(grasp.state(x, order=1)), q)
        np.testing.assert_allclose(jac, fd, atol=1e-7, rtol=1e-6)


@pytest.mark.parametrize(("contact", "pad_shape"), contact_cases())
def test_contact_force_jacobian(contact: str, pad_shape: str, rng: np.random.Generator) -> None:
    """``∂F/∂q`` and ``∂F/∂λ`` of the force components against central differences, and the
    split force built from the components."""
    grasp = contact_grasp(contact, pad_shape)
    q = perturbed(grasp, rng, 0.01)
    state = grasp.state(q)
    for c in grasp.contacts:
        lam = rng.standard_normal(c.rows)
        fq, fl = c.force_jacobian(state, lam)
        fd = fd_jacobian(grasp, lambda x, c=c, lam=lam: c.force_components(grasp.state(x), lam), q)
        np.testing.assert_allclose(fq, fd, atol=1e-6)
        base = c.force_components(state, lam)
        for k in range(c.rows):
            e = np.zeros(c.rows)
            e[k] = 1e-6
            want = (c.force_components(state, lam + e) - c.force_components(state, lam - e)) / 2e-6
            np.testing.assert_allclose(fl[:, k], want, atol=1e-7)
        split = c.split_force(state, lam)
        np.testing.assert_array_equal([split.normal, *split.tangential], base)
        assert split.shear_magnitude == pytest.approx(float(np.linalg.norm(base[1:])))


@pytest.mark.parametrize("route", registry.tendons.names())
def test_tendon_jacobian_and_curvature(route: str, rng: np.random.Generator) -> None:
    grasp = tendon_grasp(route)
    assert [t.name for t in grasp.tendons] == [route, route]
    for _ in range(3):
        q = perturbed(grasp, rng)
        state = grasp.state(q)
        fd = fd_jacobian(grasp, lambda x: grasp.tendon_lengths(grasp.state(x, order=1)), q)
        np.testing.assert_allclose(grasp.actuation_jacobian(state), fd, atol=1e-8)
        mu = rng.standard_normal(len(grasp.tendons))
        curv = grasp.tendon_curvature(state, mu)
        np.testing.assert_allclose(curv, curv.T, atol=1e-12)
        fdc = fd_jacobian(
            grasp, lambda x, mu=mu: grasp.actuation_jacobian(grasp.state(x, order=1)).T @ mu, q
        )
        np.testing.assert_allclose(curv, 0.5 * (fdc + fdc.T), atol=1e-6)


@pytest.mark.parametrize("model", registry.joints.names())
def test_joint_energy_and_kinematics(model: str, rng: np.random.Generator) -> None:
    """A joint plugin on the pinch's distal joints: its energy's gradient and Hessian, and
    the contact Jacobian through its sub-joints, against central differences."""
    grasp = joint_grasp(model)
    joints = [j for j in grasp.hand.joints if j.model.name == model]
    assert len(joints) >= 2
    for j in joints:
        plugin = j.model
        assert len(plugin.coordinate_labels()) == plugin.n_coords == j.coords.stop - j.coords.start
        assert len(plugin.coordinate_units()) == plugin.n_coords
        lo, hi = plugin.limits()
        assert lo.shape == hi.shape == (plugin.n_coords,)
        assert plugin.coordinate_map.shape[1] == plugin.n_coords
        assert isinstance(plugin.describe(), str) and plugin.describe()
    q = perturbed(grasp, rng, 0.3)
    fd = fd_jacobian(grasp, lambda x: np.array([grasp.energy(x)]), q)[0]
    np.testing.assert_allclose(grasp.energy_gradient(q), fd, atol=1e-9)
    fdh = fd_jacobian(grasp, grasp.energy_gradient, q)
    np.testing.assert_allclose(grasp.energy_hessian(q), fdh, atol=1e-8)
    check_contact_jacobian(grasp, rng)
