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

Each round solves the problems still open together, as one SQP batch
(:func:`~underact.equilibrium.sqp.solve_batches`: each row evaluates its own pairs, its body
rows padded to the most any row holds). Every result carries the smallest gap of all pairs
(``clearance``); one that penetrates is judged ``collision`` (:mod:`underact.analysis.judge`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from underact.bodies import ADD_GAP, DROP_FORCE, START_GAP, BodyAnchor, BodyContacts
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
    origins: Sequence[np.ndarray | None] | None = None,
    stop_entering: bool = False,
    guess_depth: float = GUESS_DEPTH,
) -> list[Equilibrium]:
    """Solve the problems with their body contacts as unilateral constraints (see the module);
    ``single``: one problem, solved as :func:`~underact.equilibrium.solve_equilibrium` does;
    ``starts``: for each problem the pairs it starts holding, exactly (``None``: step 1 of the
    module), such as those of a map node's parent still pushing at the node to first order;
    ``origins``: with friction, the configuration each problem's solve continues from (a map
    node's parent's equilibrium; ``None``: none): where the anchors of the ``starts`` pairs
    are set (else at the first guess), and those of a pair the first guess is already through,
    where it touches on the way from there.

    With friction (``bodies="friction"``) every contact held has an anchor
    (:class:`~underact.bodies.BodyAnchor`), set where the contact is taken up — at the first
    guess (or the origin), or where a pair that enters first touches — and kept while it
    is held.

    ``stop_entering``: a problem whose solution a pair penetrates (step 2) is not solved again
    but returned as it is, converged with a ``clearance`` below −``ADD_GAP`` (a caller that
    only needs to know that a contact begins, such as a continuation step to be cut).

    ``guess_depth`` [m]: the deepest interpenetration at the first guess that step 1 takes as
    a contact (a map's guesses are predicted equilibria: a pair through at one is a contact
    the step crosses, held from the start instead of found after a solve without it)."""
    from underact.equilibrium.sqp import solve_batches, solve_single

    n = len(problems)
    out: list[Equilibrium | None] = [None] * n
    current = list(problems)
    tried: list[set[tuple[int, ...]]] = [set() for _ in range(n)]  # by _key
    # with friction: each problem's anchors, by the group of the pairs they were set on
    anchors: list[dict[tuple[int, ...], BodyAnchor]] = [{} for _ in range(n)]
    pending: list[int] = []
    plain: list[int] = []
    for i, p in enumerate(problems):
        bodies = p.grasp.bodies
        if bodies is None:
            plain.append(i)
            continue
        for k, a in zip(p.bodies, p.anchors, strict=False):
            anchors[i][bodies.groups[k]] = a
        chosen = None if starts is None else starts[i]
        if chosen is not None:
            at = None if origins is None else origins[i]
            current[i] = _holding(
                p, tuple(sorted(chosen)), anchors[i], p.guess if at is None else at
            )
        else:
            gaps = _gaps(p, p.guess)
            touch = (gaps <= START_GAP) & (gaps >= -guess_depth) & np.isfinite(gaps)
            near = np.flatnonzero(touch).tolist()
            given = {bodies.groups[k] for k in p.bodies}
            start = _one_per_group(bodies, [k for k in near if bodies.groups[k] not in given], gaps)
            if start:
                through = [k for k in start if gaps[k] < 0.0]
                met = _met_from(p, None if origins is None else origins[i], p.guess, through)
                if met is not None:  # those set first, where they touch
                    _holding(p, tuple(sorted(through)), anchors[i], met)
                current[i] = _holding(p, tuple(sorted({*p.bodies, *start})), anchors[i], p.guess)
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
                # (each within its group: the anchors, kept by group, stay theirs)
                p = replace(p, bodies=tuple(bodies.touching(p.bodies, gaps)))
                r = replace(r, problem=p)
            r = replace(r, clearance=float(gaps[k]), clearance_pair=k)
            out[i] = r
            if not r.converged:
                locking = [a.label(bodies) for a in p.anchors if a.locks]
                if locking:  # the physical cause first
                    out[i] = replace(r, reason=f"{_locked(locking)}; {r.reason}")
                continue
            held = set(p.bodies)
            held_groups = {bodies.groups[j] for j in held}
            entering = [
                int(j)
                for j in np.flatnonzero(gaps < -ADD_GAP)
                if bodies.groups[j] not in held_groups
            ]
            if entering:
                if stop_entering:
                    continue  # returned as it is: a contact begins here
                first_guess = problems[i].guess
                entering, guess = _first_to_touch(p, first_guess, r.q, entering)
                entering = list(_one_per_group(bodies, entering, gaps))
                new = tuple(sorted(held | set(entering)))
                met = None
                if guess is first_guess:  # the guess is already through them
                    origin = None if origins is None else origins[i]
                    met = _met_from(p, origin, first_guess, entering)
                anchor_at = guess if met is None else met
            else:
                forces = r.body_forces
                if not forces.size or forces.min() >= -DROP_FORCE:
                    continue  # settled
                leaving = p.bodies[int(np.argmin(forces))]
                new = tuple(j for j in p.bodies if j != leaving)
                guess = anchor_at = r.q
                anchors[i].pop(bodies.groups[leaving], None)
            if _key(bodies, new) in tried[i]:
                continue  # the active set would repeat: left as it is
            tried[i].add(_key(bodies, new))
            current[i] = _holding(replace(p, guess=guess), new, anchors[i], anchor_at)
            again.append(i)
        pending = again
    assert all(r is not None for r in out)
    return [r for r in out if r is not None]


def _met_from(
    p: EquilibriumProblem, origin: np.ndarray | None, guess: np.ndarray, pairs: list[int]
) -> np.ndarray | None:
    """With friction, where ``pairs``, through at ``guess``, first touch on the way from
    ``origin`` (a map node's parent, clear of them: the guess is the parent moved by the
    predictor), so that their anchors are set there and not at points of bodies through each
    other; ``None`` without friction, origin or pairs, or where the origin is not clear."""
    if not (p.grasp.body_friction and origin is not None and pairs):
        return None
    if not np.all(_gaps(p, origin)[pairs] >= 0.0):
        return None
    return _first_to_touch(p, origin, guess, pairs)[1]


def _holding(
    p: EquilibriumProblem,
    pairs: tuple[int, ...],
    anchors: dict[tuple[int, ...], BodyAnchor],
    at: np.ndarray,
) -> EquilibriumProblem:
    """``p`` holding ``pairs``; with friction, each with the anchor of its group in
    ``anchors``, or one set at the configuration ``at`` (and kept in ``anchors``) holding the
    tangents that the rows not involving the inputs leave free
    (:meth:`BodyContacts.independent_tangents`)."""
    g = p.grasp
    bodies = g.bodies
    if bodies is None or not g.body_friction:
        return replace(p, bodies=pairs)
    new = [k for k in pairs if bodies.groups[k] not in anchors]
    if new:
        q_pin = g.to_pinocchio(at)
        fresh = {k: bodies.anchor(q_pin, k) for k in new}
        # the rows held so far (the new contacts' gap rows among them), on the free coordinates
        so_far = tuple(
            anchors[bodies.groups[k]] if k not in fresh else fresh[k].with_tangents(())
            for k in pairs
        )
        state = g.state(at, order=1)
        rows = replace(p, bodies=pairs, anchors=so_far).constraint_jacobian(state)[:, p.free]
        # the tendon rows left out: a contact that can slip only as the inputs change locks
        # them (it keeps its tangent rows), not one that cannot slip at all
        m_c = p.n_contact_rows
        inputs = rows[m_c : m_c + len(g.tendons)]
        rows = np.delete(rows, np.s_[m_c : m_c + len(g.tendons)], axis=0)
        for k in new:
            _, jac, _ = bodies.anchor_rows(at, q_pin, [fresh[k]])
            anchor = bodies.independent_tangents(rows, jac[:, p.free], fresh[k])
            if anchor.tangents:
                _, jac, _ = bodies.anchor_rows(at, q_pin, [anchor])
                # implied with the inputs' rows: sticking, it locks them
                with_inputs = bodies.independent_tangents(
                    np.vstack([rows, inputs]), jac[:, p.free], anchor
                )
                anchor = replace(anchor, locks=len(with_inputs.tangents) < len(anchor.tangents))
                rows = np.vstack([rows, jac[:, p.free]])
            anchors[bodies.groups[k]] = anchor
    return replace(p, bodies=pairs, anchors=tuple(anchors[bodies.groups[k]] for k in pairs))


def _locked(labels: list[str]) -> str:
    """Why a problem holding contacts with friction that lock the inputs has no solution."""
    return (
        f"with friction, {', '.join(labels)} "
        + (
            "sticks where it touched and locks"
            if len(labels) == 1
            else "stick where they touched and lock"
        )
        + " the inputs: it would have to slip for them to change (--bodies contact lets it "
        "slide)"
    )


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
