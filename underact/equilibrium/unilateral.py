r"""The active set of the unilateral body contacts around the SQP (docs/derivations.md,
"Body contacts").

Every body pair ``k`` of the grasp (:mod:`underact.bodies`) must keep ``g_k(q) ≥ 0`` with a
force ``f_k ≥ 0`` that vanishes where the gap is open, ``f_k g_k = 0``. The pairs held in
contact are equality rows ``g_k(q) = 0`` of the problem (:attr:`EquilibriumProblem.bodies`),
so that every SQP step, its KKT system, ``S`` and the stability judgement see them; which pairs
are held is settled here, the outer loop of an active-set method:

1. start with the pairs the problem holds and those that touch at
   the first guess (``−``:data:`GUESS_DEPTH` ``≤ g ≤`` :data:`~underact.bodies.START_GAP`; a
   pair deeper through at the guess is no contact carried over but a guess that does not meet
   the constraints, such as a linkage's guess with its loops open, and is left to step 2; a
   map, whose guesses are predicted equilibria, takes a pair through at any depth:
   ``guess_depth``), one per two bodies (:attr:`~underact.bodies.BodyContacts.groups`) — or
   with the pairs given (a map node: those of its parent still pushing there to first order);
2. solve; the pairs that now penetrate (``g <`` −:data:`~underact.bodies.ADD_GAP`, hpp-fcl's
   distance at the solution) join — of several, those that meet first on the straight path
   from the first guess to the solution — and the problem is solved again from where they
   first touch on that path;
3. else, if a pair held pulls (``f <`` −:data:`~underact.bodies.DROP_FORCE`), the one pulling
   hardest leaves and the problem is solved again from the solution;
4. until neither happens, an active set repeats, or :data:`MAX_ROUNDS` rounds.

Each round solves the problems still open together
(:func:`~underact.equilibrium.sqp.solve_batches` groups those holding as many pairs; each row
evaluates its own). Every result carries the smallest gap of all pairs (``clearance``); one
that penetrates is judged ``collision`` (:mod:`underact.analysis.judge`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from underact.bodies import ADD_GAP, DROP_FORCE, START_GAP, BodyContacts
from underact.equilibrium.problem import EquilibriumProblem
from underact.equilibrium.result import Equilibrium

#: Active-set rounds before a problem is left with the result it has.
MAX_ROUNDS = 12
#: Deepest interpenetration [m] of a pair at the first guess still taken as a contact carried
#: over (the predictor's error over a map step is far smaller).
GUESS_DEPTH = 1e-4


def solve_unilateral(
    problems: Sequence[EquilibriumProblem],
    *,
    single: bool = False,
    starts: Sequence[tuple[int, ...] | None] | None = None,
    guess_depth: float = GUESS_DEPTH,
) -> list[Equilibrium]:
    """Solve the problems with their body contacts as unilateral constraints (see the module);
    ``single``: one problem, solved as :func:`~underact.equilibrium.solve_equilibrium` does;
    ``starts``: for each problem the pairs it starts holding, exactly (``None``: step 1 of the
    module), such as those of a map node's parent still pushing at the node to first order;
    ``guess_depth`` [m]: the deepest interpenetration at the first guess that step 1 takes as
    a contact (a map's guesses are predicted equilibria: a pair through at one is a contact
    the step crosses, held from the start instead of found after a solve without it)."""
    from underact.equilibrium.sqp import solve_batches, solve_single

    n = len(problems)
    out: list[Equilibrium | None] = [None] * n
    current = list(problems)
    tried: list[set[tuple[int, ...]]] = [set() for _ in range(n)]  # by _key
    pending: list[int] = []
    plain: list[int] = []
    for i, p in enumerate(problems):
        bodies = p.grasp.bodies
        if bodies is None:
            plain.append(i)
            continue
        chosen = None if starts is None else starts[i]
        if chosen is not None:
            current[i] = replace(p, bodies=tuple(sorted(chosen)))
        else:
            gaps = _gaps(p, p.guess)
            touch = (gaps <= START_GAP) & (gaps >= -guess_depth) & np.isfinite(gaps)
            near = np.flatnonzero(touch).tolist()
            given = {bodies.groups[k] for k in p.bodies}
            start = _one_per_group(bodies, [k for k in near if bodies.groups[k] not in given], gaps)
            if start:
                current[i] = replace(p, bodies=tuple(sorted({*p.bodies, *start})))
        tried[i].add(_key(bodies, current[i].bodies))
        pending.append(i)
    if plain:
        for i, r in zip(plain, solve_batches([problems[i] for i in plain]), strict=True):
            out[i] = r
    for _ in range(MAX_ROUNDS):
        if not pending:
            break
        batch = [current[i] for i in pending]
        results = [solve_single(batch[0])] if single else solve_batches(batch)
        again: list[int] = []
        for i, r in zip(pending, results, strict=True):
            p = current[i]
            bodies = p.grasp.bodies
            assert bodies is not None
            gaps = _gaps(p, r.q)
            k = int(np.argmin(gaps))
            if p.bodies:  # named by the shapes that touch at the solution (rows unchanged)
                p = replace(p, bodies=tuple(bodies.touching(p.bodies, gaps)))
                r = replace(r, problem=p)
            r = replace(r, clearance=float(gaps[k]), clearance_pair=k)
            out[i] = r
            if not r.converged:
                continue
            held = set(p.bodies)
            held_groups = {bodies.groups[j] for j in held}
            entering = [
                int(j)
                for j in np.flatnonzero(gaps < -ADD_GAP)
                if bodies.groups[j] not in held_groups
            ]
            if entering:
                entering, guess = _first_to_touch(p, problems[i].guess, r.q, entering)
                entering = list(_one_per_group(bodies, entering, gaps))
                new = tuple(sorted(held | set(entering)))
            else:
                forces = r.body_forces
                if not forces.size or forces.min() >= -DROP_FORCE:
                    continue  # settled
                leaving = p.bodies[int(np.argmin(forces))]
                new = tuple(j for j in p.bodies if j != leaving)
                guess = r.q
            if _key(bodies, new) in tried[i]:
                continue  # the active set would repeat: left as it is
            tried[i].add(_key(bodies, new))
            current[i] = replace(p, bodies=new, guess=guess)
            again.append(i)
        pending = again
    assert all(r is not None for r in out)
    return [r for r in out if r is not None]


def _one_per_group(bodies: BodyContacts, pairs: list[int], gaps: np.ndarray) -> tuple[int, ...]:
    """Of ``pairs``, the one of least gap between each two bodies (:attr:`BodyContacts.groups`:
    one contact, held on the shapes closest)."""
    best: dict[tuple[int, ...], int] = {}
    for k in pairs:
        group = bodies.groups[k]
        if group not in best or gaps[k] < gaps[best[group]]:
            best[group] = k
    return tuple(sorted(best.values()))


def _key(bodies: BodyContacts, held: tuple[int, ...]) -> tuple[int, ...]:
    """The contacts ``held`` stand for (a group's first pair for each), to tell active sets
    apart."""
    return tuple(sorted(bodies.groups[k][0] for k in held))


def _first_to_touch(
    problem: EquilibriumProblem, start: np.ndarray, end: np.ndarray, entering: list[int]
) -> tuple[list[int], np.ndarray]:
    """Of the pairs that penetrate at ``end``, those that meet first on the straight path
    ``start ⊕ t (end ⊖ start)`` (bisection on ``t`` to 2⁻¹², then the pairs within 1 µm of the
    least gap there): where fingers pass through each other deeply, the pairs they would have
    touched first; and the configuration where they touch, the next solve's first guess."""
    g = problem.grasp
    step = g.difference(start, end)

    def gaps(t: float) -> np.ndarray:
        return np.asarray(_gaps(problem, g.integrate(start, t * step))[entering])

    at = gaps(0.0)
    if np.any(at < 0.0):  # already through at the start
        return [k for k, gap in zip(entering, at.tolist(), strict=True) if gap < 0.0], start
    lo, hi = 0.0, 1.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if np.any(gaps(mid) < 0.0):
            hi = mid
        else:
            lo = mid
    at = gaps(hi)
    first = [k for k, gap in zip(entering, at.tolist(), strict=True) if gap <= at.min() + 1e-6]
    return first, g.integrate(start, lo * step)


def _gaps(problem: EquilibriumProblem, q: np.ndarray) -> np.ndarray:
    """The gap [m] of every body pair at ``q`` (``−inf`` for one without a distance); a free
    hand (no contacts imposed) leaves the object's pairs out (``inf``): the object is held
    where it is, not touched."""
    bodies = problem.grasp.bodies
    assert bodies is not None
    gaps = bodies.gaps(problem.grasp.to_pinocchio(q))
    # a pair without a distance (hpp-fcl's answer was none: shapes deep through each other)
    # counts as through each other
    gaps = np.where(np.isnan(gaps), -np.inf, gaps)
    if not problem.use_contacts:
        gaps = np.where(bodies.object_mask, np.inf, gaps)
    return gaps


__all__ = ["MAX_ROUNDS", "solve_unilateral"]
