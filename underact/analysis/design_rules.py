r"""The paper's three design rules (§3.1) turned into numbers (docs/method.md §8).

1. **Elastic restoration**: every motion the constraints leave free has an elastic element,
   ``Zᵀ ∇²V Z ≻ 0`` (``Z`` the null space of the active constraints): the smallest eigenvalue.
2. **Passive normal force**: the elastic forces give a real normal force at each contact
   (the iHY was designed for about 10 N).
3. **Instant centre of compliance**: with its tendon locked, each finger moves its pad link
   about an instant centre (the four-bar of the paper's Fig. 6). A contact force whose line
   passes near that centre (an "equilibrium point" behind the fingertip, Fig. 7b) invites
   buckling. Reported: the centre, its distance from the line of the contact force, the angle
   between the force and the direction from the contact to the centre, and how much further
   the grasp can be squeezed (:func:`buckling_squeeze`): the first squeeze at which ``Zᵀ S Z``
   loses definiteness, a pad lets go, no equilibrium exists, a joint reaches its stop or a
   contact its pad's end, or a body contact begins (the fingers meet: the grasp is then no
   longer one by the pads), found by continuation.

The finger's motion with the tendon locked is its compliant response to the contact force:
``δθ = Z_f (Z_fᵀ H_f Z_f)⁻¹ Z_fᵀ J_cᵀ F``, with ``H_f = ∇²V + μ∇²a`` on the finger's
coordinates and ``Z_f`` the null space of its tendon rows — for a two-pin finger the unique
four-bar motion, for a flexure finger the motion the force actually excites.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from underact.analysis.stability import (
    MIN_NORMAL_FORCE,
    Stability,
    analyse_stability,
    stiffness_floor,
)
from underact.equilibrium import Equilibrium, Status, build_equilibrium

FloatArray = NDArray[np.float64]

#: A force line closer than this angle to the instant centre is flagged [rad].
ICC_ANGLE_LIMIT = np.deg2rad(15.0)


@dataclass(frozen=True)
class FingerCentre:
    """Instant centre of compliance of one finger (planar hands).

    Attributes:
        pad: The pad whose link the finger moves.
        centre: The instant centre, palm frame [m] (``None`` for a pure translation).
        distance: Distance from the centre to the line of the contact force [m].
        angle: Angle between the contact force and the direction from the contact to the
            centre [rad]; small means the force points at the centre.
        points_at_centre: ``angle`` below :data:`ICC_ANGLE_LIMIT`.
    """

    pad: str
    centre: FloatArray | None
    distance: float
    angle: float
    points_at_centre: bool


@dataclass(frozen=True)
class DesignRules:
    """The design-rule checks of docs/method.md §8.

    Attributes:
        elastic_restoration: Smallest eigenvalue of ``Zᵀ ∇²V Z`` [N·m/rad, mixed].
        restores: Rule 1 holds.
        normal_forces: Normal force at each contact [N].
        passive_force: Rule 2 holds (every normal force > 0).
        centres: Rule 3, per finger (planar hands; empty for spatial ones).
        buckling: The squeeze continuation: where the grasp is first lost (or the fingers
            meet) and why.
        flagged: Pads whose contact force points at the finger's instant centre.
        evaluated: Whether rules 1 and 2 were checked: ``False`` where there is no converged
            equilibrium to check them on (then ``elastic_restoration`` is NaN and neither
            holds; the instant centres are those at first contact, if given).
    """

    elastic_restoration: float
    restores: bool
    normal_forces: tuple[float, ...]
    passive_force: bool
    centres: tuple[FingerCentre, ...]
    buckling: BucklingSearch
    flagged: tuple[str, ...]
    evaluated: bool = True


def _finger_coordinates(grasp: Any, state: Any, contact: Any) -> NDArray[np.int64]:
    """Hand coordinates of the contact's finger: those that move its pad link, and those
    joined to them by a loop closure (a linkage's driver moves the pad through its loop)."""
    g = grasp
    jac = state.jacobian(contact.pad_frame)
    finger = np.any(np.abs(jac[:, : g.n_theta]) > 0.0, axis=0)
    loops = [k for k, label in enumerate(g.closures.labels) if label.startswith("loop.")]
    if loops:
        rows = np.abs(g.closure_jacobian(state)[loops, : g.n_theta]) > 0.0
        while True:
            grown = finger | np.any(rows[np.any(rows[:, finger], axis=1)], axis=0)
            if np.array_equal(grown, finger):
                break
            finger = grown
    return np.flatnonzero(finger)


def instant_centres(
    grasp: Any,
    q: FloatArray,
    mu: FloatArray,
    forces: list[FloatArray] | None = None,
    closure_multipliers: FloatArray | None = None,
) -> tuple[FingerCentre, ...]:
    """Rule 3 for every contact of a planar grasp at configuration ``q``.

    Args:
        grasp: The grasp.
        q: Configuration (contact parameters set: where each pad touches).
        mu: Tendon tensions there [N] (for the tendon-curvature term of ``H_f``).
        forces: Force on the object at each contact, world xy [N]; default the pad normal
            (a pinch force is mostly normal) — which lets the rule be checked at first contact,
            before any squeeze.
        closure_multipliers: The multipliers ``ν`` of the hand's coupling and loop rows there
            (for their curvature term ``Σ ν_k ∇²c_k`` in ``H_f``); ``None``: zero. Each finger
            yields with its tendons held and its couplings and loops closed.
    """
    if grasp.hand.motion != "planar":
        return ()
    state = grasp.state(q)
    H = grasp.energy_hessian(q) + grasp.tendon_curvature(state, mu)
    if closure_multipliers is not None and grasp.n_closure_rows:
        H = H + grasp.closure_curvature(state, np.asarray(closure_multipliers, dtype=float))
    # the finger moves with its tendons held and its couplings and loops closed
    A = np.concatenate([grasp.actuation_jacobian(state), grasp.closure_jacobian(state)])
    out = []
    for k, c in enumerate(grasp.contacts):
        s = c.contact_parameter(state)
        idx = _finger_coordinates(grasp, state, c)
        rows = np.array([j for j in range(A.shape[0]) if np.any(A[j, idx] != 0.0)], dtype=int)
        Af = A[np.ix_(rows, idx)]
        Z = scipy.linalg.null_space(Af) if rows.size else np.eye(idx.size)
        Hf = H[np.ix_(idx, idx)]
        p = state.point(c.pad_frame, c.curve.point(s))
        if forces is None:
            force = state.vector(c.pad_frame, c.curve.normal(s))[:2]
        else:
            force = np.asarray(forces[k], dtype=float)
        jp = state.point_jacobian(c.pad_frame, c.curve.point(s))[:2, idx]
        reduced = Z.T @ Hf @ Z
        dtheta = Z @ np.linalg.solve(reduced, Z.T @ (jp.T @ -force))  # finger yields to F
        twist = state.jacobian(c.pad_frame)[:, idx] @ dtheta
        v_origin, omega = twist[:2], float(twist[5])
        origin = state.position(c.pad_frame)[:2]
        f_hat = force / np.linalg.norm(force)
        if abs(omega) < 1e-12 * max(1.0, float(np.linalg.norm(v_origin))):
            out.append(FingerCentre(c.pad.name, None, np.inf, np.pi / 2, False))
            continue
        centre = origin + np.array([-v_origin[1], v_origin[0]]) / omega
        arm = centre - p[:2]
        distance = abs(float(arm[0] * f_hat[1] - arm[1] * f_hat[0]))
        cos = abs(float(arm @ f_hat)) / float(np.linalg.norm(arm))
        angle = float(np.arccos(np.clip(cos, 0.0, 1.0)))
        out.append(FingerCentre(c.pad.name, centre, distance, angle, angle < ICC_ANGLE_LIMIT))
    return tuple(out)


#: What ends the squeeze continuation (:attr:`BucklingSearch.event`): a body contact begins
#: (fingers that meet, a finger on the palm, the object on a link off its pads), a limit is
#: reached (a joint on its stop, a contact at the end of its pad), the grasp buckles, a pad
#: lets go, or no equilibrium exists further on.
SQUEEZE_EVENTS = ("body contact", "limit", "buckling", "pads let go", "no equilibrium")

#: Resolution [m, or rad for angle inputs] to which the squeeze continuation locates its event.
SQUEEZE_RESOLUTION = 1e-6

#: SQP iterations a squeeze step of the design rules' continuation gets before it is cut:
#: warm-started steps of a fraction of a millimetre converge in 2 or 3 (the iHY pinch on
#: 25 mm: 2 for steps of 0.1 mm); a step that needs more is past an event or too long, and a
#: shorter one is cheaper than the full solve (past the fingertips meeting, 40 to 90
#: iterations and 0.4 to 1.4 s that end in ProxSuite's iteration limit).
SQUEEZE_STEP_ITERATIONS = 6

#: SQP iterations of the last, shortest step when :data:`SQUEEZE_STEP_ITERATIONS` did not
#: settle it, before it is called a failure (past the pin-jointed pinch's distal stop with
#: ``bodies="ignore"`` the solve runs 45 iterations, 1.3 s, to fail in its line search).
SQUEEZE_CHECK_ITERATIONS = 25


@dataclass(frozen=True)
class BucklingSearch:
    """Result of the squeeze continuation (:func:`buckling_squeeze`).

    Attributes:
        squeeze: Extra squeeze past the initial grasp [m, or rad for angle inputs] at which
            the grasp is first lost or stops being a grasp by the pads (to
            :data:`SQUEEZE_RESOLUTION`), ``None`` if never up to ``max_squeeze``.
        reason: The physical cause there and its fix, one sentence (``stable throughout``
            when ``squeeze`` is ``None``).
        max_squeeze: Largest extra squeeze tried [m, or rad].
        event: What happened (one of :data:`SQUEEZE_EVENTS`), ``None`` if nothing did.
        held_to: The largest extra squeeze at which the grasp was still as it started: stable,
            every pad pushing, no body contact or limit beyond those it started with [m, or
            rad].
        normal_forces: Each pad's normal force at ``held_to`` [N].
        pairs: The body pairs that meet (``event == "body contact"``), by label.
        solver: For ``no equilibrium``: the solver's status and reason at the failed solve (a
            secondary detail; ``reason`` gives the physical cause), else ``None``.
        limits: The limits reached (``event == "limit"``), by the labels of
            :attr:`Equilibrium.active_limits` (``f1_distal upper``, ``f1_pad.s upper``).
    """

    squeeze: float | None
    reason: str
    max_squeeze: float
    event: str | None = None
    held_to: float = 0.0
    normal_forces: tuple[float, ...] = ()
    pairs: tuple[str, ...] = ()
    solver: str | None = None
    limits: tuple[str, ...] = ()


def buckling_squeeze(
    eq: Equilibrium,
    *,
    step: float = 1e-5,
    max_step: float = 0.002,
    max_squeeze: float = 0.01,
    resolution: float = SQUEEZE_RESOLUTION,
    closing: FloatArray | None = None,
) -> BucklingSearch:
    """Extra squeeze beyond ``eq`` at which the grasp is first lost, and why.

    Continuation: every tendon is moved the way that closes the hand (``closing``, ±1 per
    tendon, :func:`~underact.grasping.closing_directions`; default: shortened), each step's
    equilibrium warm-started from the last one and given :data:`SQUEEZE_STEP_ITERATIONS` SQP
    iterations. A step that converges with the grasp as it was (stable, every pad pushing,
    no new body contact or limit) is taken and the next one doubled, up to ``max_step`` and,
    while the smallest eigenvalue ``λ`` of ``Zᵀ S Z`` falls, to half the distance to where the
    chord of the last two ``λ`` reaches zero (past that zero a step lands on the unstable branch, a
    saddle on which SQP iterations cost tens of ms each). Any other step is cut to a quarter,
    until it is no longer than ``resolution``: there the event is located, and that step's
    outcome names it (:data:`SQUEEZE_EVENTS`):

    - **body contact**: a pair of bodies not held at ``eq`` enters (the step's solve stops
      there: :func:`~underact.grasping._squeeze_step`, ``stop_entering``). Squeezed further,
      the tendons press the fingers on each other (or the object on a link off its pads): a
      grasp by the pads no longer, which is where the continuation stops.
    - **limit**: a limit not active at the last step becomes active: a joint on its stop, a
      contact at the end of its pad (:attr:`Equilibrium.active_limits`; the map's judge
      rejects such a node as ``limit`` too). Squeezed further, the tendons press the joint onto
      its stop, or the object rolls over the pad's end; the reason names them with their fixes.
    - **buckling**: ``Zᵀ S Z`` loses definiteness, at a solution or at an iterate on the
      constraints past it (the unstable symmetric branch, where the SQP is not left to run).
    - **pads let go**: a pad's normal force stops pushing.
    - **no equilibrium**: the step, given :data:`SQUEEZE_CHECK_ITERATIONS`, still fails, or
      its constraints become dependent; the reason is the physical cause at its last iterate
      (:func:`~underact.grasping.physical_causes`: a joint on its stop, a contact off its
      pad, bodies pressing), the solver's words only in ``solver``.

    ``step`` is the first step [m, or rad]. Each step costs a few ms (the iHY pinch on 25 mm:
    its fingertips located to 1 µm in 12 steps, 0.04 s).
    """
    from underact.grasping import _past_stability, _squeeze_step

    g = eq.problem.grasp
    alpha0 = eq.problem.alpha
    sign = -np.ones(alpha0.size) if closing is None or not len(closing) else np.asarray(closing)
    settings = eq.settings
    first = analyse_stability(eq)
    if not first.condition("positive reduced stiffness").satisfied:  # nothing to lose
        return BucklingSearch(
            None,
            "not run: the grasp is not stable to begin with (its reduced stiffness is not "
            "positive)",
            max_squeeze,
        )
    done, reached, forces = 0.0, eq, tuple(f.normal for f in first.forces)
    softest = [(0.0, first.condition("positive reduced stiffness").margin)]  # (squeeze, λ)
    while done < max_squeeze * (1 - 1e-12):
        step = min(step, max_squeeze - done)
        problem = build_equilibrium(
            g,
            alpha0 + sign * (done + step),
            guess=reached.q,
            wrench=eq.problem.wrench,
            settings=settings,
        )
        result, begins = _squeeze_step(problem, cut=True, max_iterations=SQUEEZE_STEP_ITERATIONS)
        located = step <= resolution
        if (
            located and result.status is Status.MAX_ITERATIONS and not _past_stability(result)
        ):  # the last, shortest step, stopped by the cap: solved longer before it is judged
            result, begins = _squeeze_step(
                problem, cut=True, max_iterations=SQUEEZE_CHECK_ITERATIONS
            )
        event, st = _squeeze_event(g, reached, forces, result, begins)
        if event is None and st is not None:
            done, reached, forces = done + step, result, tuple(f.normal for f in st.forces)
            softest = [softest[-1], (done, st.condition("positive reduced stiffness").margin)]
            step = min(2.0 * step, max_step)
            (s0, lam0), (s1, lam1) = softest
            if 0.0 < lam1 < lam0:  # softening: half the way to the chord's zero
                step = min(step, max(resolution, 0.5 * lam1 * (s1 - s0) / (lam0 - lam1)))
            continue
        if event is None or not located:
            step *= 0.25
            continue
        kind, reason, names = event
        return BucklingSearch(
            done + step,
            reason,
            max_squeeze,
            kind,
            done,
            forces,
            names if kind == "body contact" else (),
            None if kind != "no equilibrium" else f"{result.status}: {result.reason}",
            names if kind == "limit" else (),
        )
    return BucklingSearch(None, "stable throughout", max_squeeze, None, done, forces)


def _squeeze_event(
    grasp: Any,
    reached: Equilibrium,
    forces: tuple[float, ...],
    result: Equilibrium,
    begins: bool,
) -> tuple[tuple[str, str, tuple[str, ...]] | None, Stability | None]:
    """What ends the grasp of ``reached`` (its pads' normal forces ``forces`` [N]) in the step
    to ``result`` (``begins``: a body pair not held enters there): ``(event, physical reason,
    pairs)``, or ``None`` if the grasp goes on as it was; with ``result``'s stability where it
    was judged."""
    from underact.grasping import _new_contact, _past_stability, physical_causes

    bodies = grasp.bodies
    if bodies is not None and (begins or _new_contact(grasp, reached, result)):
        from underact.bodies import ADD_GAP

        held = {bodies.groups[k] for k in reached.problem.bodies}
        gaps = bodies.gaps(grasp.to_pinocchio(result.q))
        met = np.flatnonzero(gaps < -ADD_GAP) if begins else result.problem.bodies
        entering = [int(k) for k in met if bodies.groups[k] not in held]
        return _body_contact(grasp, entering, forces), None
    if not result.converged:
        if _past_stability(result):
            return ("buckling", _BUCKLES, ()), None
        causes = physical_causes(grasp, result.q, held=result.problem.bodies)
        return (
            "no equilibrium",
            "beyond it no equilibrium holds the pads on the object, because "
            + ("; ".join(causes) if causes else _FOLD),
            (),
        ), None
    st = analyse_stability(result)
    if not st.condition("positive reduced stiffness").satisfied:
        return ("buckling", _BUCKLES, ()), st
    if not st.condition("normal forces push").satisfied:
        let_go = [
            c.pad.name
            for c, f in zip(grasp.contacts, st.forces, strict=True)
            if not f.normal > MIN_NORMAL_FORCE
        ]
        return (
            "pads let go",
            f"the pads let go, the normal force at {', '.join(let_go) or 'a pad'} falling to "
            "zero: the fingers no longer press the object (fix: a squeeze short of it)",
            (),
        ), st
    reached_limits = set(result.active_limits.labels) - set(reached.active_limits.labels)
    if reached_limits:
        return _limit(grasp, result, sorted(reached_limits)), st
    if not st.condition("independent constraints").satisfied:
        causes = physical_causes(grasp, result.q, held=result.problem.bodies)
        return (
            "no equilibrium",
            "the hand locks, its constraints dependent, because " + ("; ".join(causes) or _FOLD),
            (),
        ), st
    return None, st


_BUCKLES = (
    "the grasp buckles, the smallest eigenvalue of its reduced stiffness Zᵀ S Z falling to "
    "zero: the object gives way along the softest mode (fix: a squeeze short of it, or contact "
    "forces that point farther from the fingers' instant centres, rule 3)"
)

_FOLD = (
    "the equilibrium path folds back: the tendons cannot close the hand further with the "
    "pads on the object (fix: a squeeze short of it)"
)


def _body_contact(
    grasp: Any, entering: list[int], forces: tuple[float, ...]
) -> tuple[str, str, tuple[str, ...]]:
    """The event of body pairs ``entering`` (indices of :attr:`Grasp.bodies`' pairs) after a
    grasp whose pads pressed with normal forces ``forces`` [N]: the bodies named, the pads'
    forces, what follows."""
    bodies = grasp.bodies
    pairs = tuple(dict.fromkeys(bodies.pairs[k].label for k in entering))
    kinds = {bodies.pairs[k].kind for k in entering}
    pressing = ", ".join(f"{f:.3g} N" for f in forces)
    where = ", ".join(pairs) or "two bodies"
    if kinds == {"object"}:
        what = (
            f"the object meets a hand body off its pads ({where}), the pads pressing "
            f"{pressing} just before; squeezed further, the object rests on that body too"
        )
    else:
        palm = grasp.hand.description.root_link
        on_palm = any(
            palm in (bodies.pairs[k].link_a, bodies.pairs[k].link_b)
            for k in entering
            if bodies.pairs[k].kind == "hand"
        )
        who, pressed = (
            ("a finger meets the palm", "the finger on the palm")
            if on_palm
            else ("the fingers meet", "the fingers on each other")
        )
        what = (
            f"{who} ({where}), the pads pressing {pressing} just before; squeezed further, "
            f"the tendons press {pressed} instead of the pads on the object"
        )
    return (
        "body contact",
        what + " (fix: a squeeze short of it, or more clearance between those bodies)",
        pairs,
    )


def _limit(grasp: Any, result: Equilibrium, labels: list[str]) -> tuple[str, str, tuple[str, ...]]:
    """The event of limits ``labels`` (:attr:`Equilibrium.active_limits`' labels) reached at
    ``result``: the joints on their stops and the contacts at their pads' ends, with fixes."""
    from underact.analysis.diagnosis import contacts_at_pad_ends, joints_at_stops

    stops = [
        j.message() for j in joints_at_stops(grasp, result.q) if f"{j.label} {j.side}" in labels
    ]
    ends = [
        c.message()
        for c in contacts_at_pad_ends(grasp, result.q)
        if any(label.startswith(f"{c.pad}.") for label in labels)
    ]
    what = "; ".join(stops + ends) or f"the limits {', '.join(labels)} are reached"
    then = []
    if stops:
        then.append(
            "the tendons press the joints onto their stops rather than the pads onto the object"
        )
    if ends:
        then.append("the object rolls over the pads' ends")
    return (
        "limit",
        what + "; squeezed further, " + (" and ".join(then) or "the limits take the load"),
        tuple(labels),
    )


def design_rules(
    eq: Equilibrium | None,
    *,
    touch: tuple[FloatArray, FloatArray] | tuple[FloatArray, FloatArray, FloatArray] | None = None,
    grasp: Any = None,
    max_squeeze: float = 0.01,
    stability: Stability | None = None,
    closing: FloatArray | None = None,
) -> DesignRules:
    """Evaluate the three design rules.

    Args:
        eq: The squeezed equilibrium, or ``None`` if there is none (then rules 1 and 2 are not
            evaluated, :attr:`DesignRules.evaluated` false, the continuation is not run, and
            rule 3 is still checked at ``touch``).
        touch: ``(q, μ)`` or ``(q, μ, ν)`` at first contact (``ν``: the free hand's coupling
            and loop multipliers); rule 3 is checked there with the pad normals as the
            force directions. Without it, rule 3 uses ``eq`` and its contact forces.
        grasp: The grasp (needed when ``eq`` is ``None``).
        max_squeeze: Largest extra squeeze for the continuation [m].
        stability: ``eq``'s stability if the caller has it (saves recomputing it).
        closing: Per tendon, the sign of the input change that closes the hand (the initial
            grasp's :attr:`~underact.grasping.InitialGrasp.closing`; default: shortening).
    """
    g = grasp if eq is None else eq.problem.grasp
    if touch is not None:
        centres = instant_centres(g, touch[0], touch[1], None, touch[2] if len(touch) > 2 else None)
    elif eq is not None:
        rows = np.cumsum([0] + [c.rows for c in g.contacts])
        forces = [-np.asarray(eq.lam[rows[k] : rows[k] + 2]) for k in range(len(g.contacts))]
        centres = instant_centres(g, eq.q, eq.mu, forces, eq.lam[g.closure_rows])
    else:
        centres = ()
    if eq is None or not eq.converged:
        return DesignRules(
            elastic_restoration=float("nan"),
            restores=False,
            normal_forces=(),
            passive_force=False,
            centres=centres,
            buckling=BucklingSearch(
                None, "not run: there is no squeezed equilibrium to start from", max_squeeze
            ),
            flagged=tuple(c.pad for c in centres if c.points_at_centre),
            evaluated=False,
        )
    st = stability or analyse_stability(eq)
    state = g.state(eq.q)
    Z = st.null_basis
    hessV = eq.problem.energy_hessian(state)
    eig = np.linalg.eigvalsh(Z.T @ hessV @ Z) if Z.shape[1] else np.array([np.inf])
    normals = tuple(f.normal for f in st.forces)
    return DesignRules(
        elastic_restoration=float(eig[0]),
        restores=bool(eig[0] > stiffness_floor(hessV)),  # zero to rounding restores nothing
        normal_forces=normals,
        passive_force=all(n > 0 for n in normals),
        centres=centres,
        buckling=buckling_squeeze(eq, max_squeeze=max_squeeze, closing=closing),
        flagged=tuple(c.pad for c in centres if c.points_at_centre),
    )
