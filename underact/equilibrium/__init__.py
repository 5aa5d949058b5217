r"""Equilibrium of a grasp: the constrained energy minimum (eq. 20) by one SQP loop.

For actuator inputs ``α`` the equilibrium is

.. math::  q^* = \arg\min_q V(q) - w^\top u \quad \text{s.t.}\quad ω(q) = 0,\; a(q) = α,\;
           \ell \le q \le h .

The package, one job per module (the method: docs/derivations.md, "The equilibrium solver"):

* :mod:`~underact.equilibrium.problem` — :class:`SolverSettings`, :class:`EquilibriumProblem`,
  :func:`build_equilibrium`;
* :mod:`~underact.equilibrium.result` — :class:`Equilibrium`, :class:`Status`,
  :class:`ActiveLimits`, :class:`KKTData`;
* :mod:`~underact.equilibrium.kkt` — the KKT matrix, its factorisation and ill-conditioning
  rule, the null space and the convexity rule;
* :mod:`~underact.equilibrium.qp` — the QP step: exact KKT, active set, ProxSuite for the
  rows the active set cannot settle;
* :mod:`~underact.equilibrium.sqp` — the one SQP loop over a batch: :func:`solve_equilibrium`
  (a batch of one) and :func:`solve_equilibria`.
"""

from dataclasses import replace

from underact.equilibrium.kkt import kkt_matrix
from underact.equilibrium.problem import EquilibriumProblem, SolverSettings, build_equilibrium
from underact.equilibrium.result import (
    ActiveLimits,
    Equilibrium,
    EquilibriumNotFound,
    KKTData,
    Status,
    require_converged,
)
from underact.equilibrium.sqp import solve_equilibria, solve_equilibrium

__all__ = [
    "ActiveLimits",
    "Equilibrium",
    "EquilibriumNotFound",
    "EquilibriumProblem",
    "KKTData",
    "SolverSettings",
    "Status",
    "build_equilibrium",
    "kkt_matrix",
    "replace",
    "require_converged",
    "solve_equilibria",
    "solve_equilibrium",
]
