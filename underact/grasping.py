r"""The initial grasp (docs/method.md §4, paper §3.3 and §4.4).

1. With no contacts, pull the tendons until every pad touches the object at its given pose:
   Newton's method on the tendon inputs ``α`` for the pad-to-surface gaps, each gap evaluated at
   the free hand's equilibrium (the object and the contact parameters held).
2. Impose the contacts there: the touching material points become the contacts' references.
3. Squeeze: move every tendon input a further ``Δ`` past first contact in the direction that
   closes the hand (shortening, for the paper's tendons: 2 mm; :func:`closing_directions`)
   and solve the equilibrium with the contacts, in a few continuation steps.

A symmetric hand gives a symmetric grasp: nothing here prefers one finger.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from underact.equilibrium import (
    Equilibrium,
    EquilibriumNotFound,
    EquilibriumProblem,
    SolverSettings,
    Status,
    build_equilibrium,
    solve_equilibrium,
)
from underact.errors import GraspError, InvalidArgumentError
from underact.grasp import Grasp
from underact.model import HandModel

FloatArray = NDArray[np.float64]

#: The squeeze [m] of an initial grasp unless told: the paper's 2 mm of tendon past first contact.
DEFAULT_SQUEEZE = 0.002

#: Squeezes [m, or rad for angle inputs] from this on are refused: a hand's tendon travel is
#: tens of millimetres, a driver's range a radian or so.
MAX_SQUEEZE = 0.1


@dataclass(frozen=True)
class InitialGrasp:
    """The initial grasp.

    Attributes:
        alpha_touch: Tendon inputs at first contact [m, or rad for an angle input].
        alpha: Tendon inputs after the squeeze, ``alpha_touch + closing · squeeze``.
        squeeze: The squeeze ``Δ`` [m, or rad: the tendons' input unit].
        touch: The free hand's equilibrium at first contact (no contact rows).
        equilibrium: The squeezed equilibrium with the contacts (check ``converged``).
        touch_q: The first-contact configuration with the contact parameters set.
        squeeze_reached: The largest squeeze [m] at which the continuation found an
            equilibrium: ``squeeze`` when the grasp was found, less when it stopped short.
        reached: The equilibrium at ``squeeze_reached`` (the first-contact one if none).
        closing: Per tendon, the sign (±1) of the input change that closes the hand
            (:func:`closing_directions`; −1, shortening, for the usual tendon).
        gave_way: Where the grasp lost its stability and the continuation went on along its
            softest mode (:class:`GaveWay`; fingertips pressed together buckle sideways),
            ``None`` where it did not.
    """

    alpha_touch: FloatArray
    alpha: FloatArray
    squeeze: float
    touch: Equilibrium
    equilibrium: Equilibrium
    touch_q: FloatArray
    squeeze_reached: float
    reached: Equilibrium
    closing: FloatArray = field(default_factory=lambda: np.zeros(0))
    gave_way: GaveWay | None = None


@dataclass(frozen=True)
class GaveWay:
    """Where the squeeze continuation went on past a loss of stability (:func:`initial_grasp`).

    Attributes:
        squeeze_before: The last squeeze [m, or rad] on the branch followed until then.
        squeeze_after: The first squeeze on the branch past it (found along the softest mode).
        eigenvalue: The smallest eigenvalue of ``Zᵀ S Z`` at ``squeeze_before`` [N·m/rad,
            mixed units], falling.
        zero_at: The squeeze at which it reaches zero, extrapolated from the last two steps.
        body_contact: Whether a body contact was held there (fingertips pressed together
            buckle sideways).
    """

    squeeze_before: float
    squeeze_after: float
    eigenvalue: float
    zero_at: float
    body_contact: bool


class SqueezeNotReached(EquilibriumNotFound):
    """The squeeze continuation stopped short of the squeeze asked for.

    Attributes:
        result: The failed equilibrium (its last iterate).
        squeeze: The squeeze asked for [m, or rad for a hand whose inputs are angles].
        squeeze_reached: The largest squeeze at which an equilibrium was found (its unit).
        angle: Whether the inputs are angles (the squeezes in rad).
        causes: The physical causes at the failed iterate, one line each.
    """

    def __init__(
        self,
        result: Equilibrium,
        squeeze: float,
        squeeze_reached: float,
        causes: Sequence[str],
        *,
        angle: bool = False,
    ) -> None:
        """``angle``: the hand's inputs are angles, its squeeze in rad (else in m)."""
        self.squeeze, self.squeeze_reached, self.causes = squeeze, squeeze_reached, tuple(causes)
        self.angle = angle
        super().__init__(result)

        reached = squeeze_size(squeeze_reached, angle=angle, digits=3)
        found = (
            f"an equilibrium exists up to a squeeze of {reached}"
            if squeeze_reached > 0.0
            else "no squeeze past first contact has an equilibrium"
        )
        because = "; ".join(self.causes) if self.causes else f"the solver: {result.reason}"
        self.args = (
            f"squeeze {squeeze_size(squeeze, angle=angle, digits=3)}: no equilibrium of the "
            "initial grasp there; "
            f"{found}; at the failure: {because}",
        )


def _hand_only(grasp: Grasp) -> tuple[int, ...]:
    """Tangent coordinates held while the free hand closes: contact parameters and object."""
    return tuple(range(grasp.n_theta, grasp.nv))


def free_hand_equilibrium(
    grasp: Grasp, alpha: FloatArray, guess: FloatArray, settings: SolverSettings | None = None
) -> Equilibrium:
    """Equilibrium of the hand alone (no contacts) for tendon inputs ``alpha``."""
    problem = build_equilibrium(
        grasp, alpha, guess=guess, fixed=_hand_only(grasp), use_contacts=False, settings=settings
    )
    result = solve_equilibrium(problem)
    if not result.converged:
        raise EquilibriumNotFound(result)
    return result


def _gaps(grasp: Grasp, q: FloatArray) -> FloatArray:
    state = grasp.state(q, order=1)
    return np.array([c.gap(state) for c in grasp.contacts])


#: Halvings of a closing step that overshoots the object into a body contact.
OVERSHOOT_HALVINGS = 12


def close_on_object(
    grasp: Grasp,
    *,
    settings: SolverSettings | None = None,
    tol: float = 1e-11,
    max_iterations: int = 40,
    max_step: float = 0.003,
    max_angle_step: float = 0.05,
    closing: FloatArray | None = None,
) -> tuple[FloatArray, Equilibrium]:
    """Tendon inputs at which every pad touches the object, and the free hand there.

    ``closing``: each input's closing sign (:func:`closing_directions`, computed unless given).
    A Newton step moves no input by more than ``max_step`` [m] (a length input) or
    ``max_angle_step`` [rad] (an angle input: a fixed tendon, a synergy).

    Raises:
        GraspError: when the pads cannot reach the object (the gaps stop closing).
    """
    q = grasp.initial_guess()
    closing = closing_directions(grasp, settings) if closing is None else np.asarray(closing)
    # Start with the tendons 0.1 mm taut: at rest the joints may sit on their stops, where a
    # tendon could only go slack (a tendon pulls, it never pushes).
    alpha = grasp.tendon_lengths(grasp.state(q, order=1)) + 1e-4 * closing
    step_limit = np.array(
        [max_step if t.unit() == "length" else max_angle_step for t in grasp.tendons]
    )
    eq: Equilibrium | None = None
    try:
        eq = free_hand_equilibrium(grasp, alpha, q, settings)
        gaps = _gaps(grasp, eq.q)
        h = 1e-6
        for _ in range(max_iterations):
            if np.max(np.abs(gaps)) < tol:
                return alpha, eq
            jac = np.empty((gaps.size, alpha.size))
            for j in range(alpha.size):  # one-sided: closing a tendon is always feasible
                da = np.zeros(alpha.size)
                da[j] = h * closing[j]
                moved = free_hand_equilibrium(grasp, alpha + da, eq.q, settings)
                jac[:, j] = (_gaps(grasp, moved.q) - gaps) / (h * closing[j])
            step = -np.linalg.lstsq(jac, gaps, rcond=None)[0]
            longest = float(np.max(np.abs(step) / step_limit))
            if longest > 1.0:
                step /= longest
            moved = free_hand_equilibrium(grasp, alpha + step, eq.q, settings)
            for _ in range(OVERSHOOT_HALVINGS):
                # a step past the object in which hand bodies meet (the free hand does not see
                # the object: its fingertips can meet where the object is) is halved, so that
                # the pads reach the object before the bodies press on each other
                met = set(moved.problem.bodies) - set(eq.problem.bodies)
                if not (met and np.min(_gaps(grasp, moved.q)) < -tol):
                    break
                step = 0.5 * step
                moved = free_hand_equilibrium(grasp, alpha + step, eq.q, settings)
            alpha, eq = alpha + step, moved
            gaps = _gaps(grasp, eq.q)
    except EquilibriumNotFound as failed:  # the free hand cannot close that far
        raise _not_reaching(
            grasp,
            failed.result.q,
            "the free hand has no equilibrium as its tendons close",
            failed.result.problem,
        ) from None
    raise _not_reaching(
        grasp,
        eq.q,
        "gaps "
        + ", ".join(
            f"{c.pad.name} {g * 1e3:.3g} mm" for c, g in zip(grasp.contacts, gaps, strict=True)
        )
        + f" after {max_iterations} Newton steps on the tendons (active limits: "
        + (", ".join(eq.active_limits.labels) or "none")
        + ")",
    )


def closing_directions(
    grasp: Grasp,
    settings: SolverSettings | None = None,
    *,
    h: float = 1e-4,
) -> FloatArray:
    """Per tendon, the sign (±1) of the input change that closes the hand on the object.

    The hand's geometry decides, not the source's sign convention (a pulley tendon closes the
    hand as it shortens; a direct drive or a synergy as its joints' axes say; the Robotiq
    2F-85's MJCF fixed tendon as it lengthens): from the start of :func:`close_on_object`
    (:meth:`Grasp.initial_guess`), the free hand is solved with input ``j`` moved by ``−h``
    and the pads' gaps to the object summed against the start's (the free hand at the start's
    inputs, or the guess where it has no equilibrium); if they shrink, shortening
    closes (``−1``, the usual tendon: one solve per input). Otherwise the input is moved by
    ``+h``, and lengthening closes (``+1``) if the gaps shrink more that way. Shortening is kept
    when neither side shrinks them (the input moves no pad, or the free hand has no
    equilibrium on either side).
    """
    q = grasp.initial_guess()
    alpha0 = grasp.tendon_lengths(grasp.state(q, order=1))
    # The start is the free hand at those inputs: the guess itself may not be a posture of the
    # hand (a linkage's springs at rest leave its loops open), and gaps compared with it
    # would measure the loops closing rather than the input moving.
    with contextlib.suppress(EquilibriumNotFound):  # else the guess is the start
        q = free_hand_equilibrium(grasp, alpha0, q, settings).q
    start = float(np.sum(_gaps(grasp, q)))
    out = -np.ones(alpha0.size)

    def gap_sum(j: int, sign: float) -> float:
        da = np.zeros(alpha0.size)
        da[j] = sign * h
        try:
            eq = free_hand_equilibrium(grasp, alpha0 + da, q, settings)
        except EquilibriumNotFound:
            return np.inf
        return float(np.sum(_gaps(grasp, eq.q)))

    for j in range(alpha0.size):
        shorter = gap_sum(j, -1.0)
        if shorter < start - 1e-3 * h:
            continue
        if gap_sum(j, 1.0) < min(shorter, start) - 1e-3 * h:
            out[j] = 1.0
    return out


def _not_reaching(
    grasp: Grasp, q: FloatArray, detail: str, problem: EquilibriumProblem | None = None
) -> GraspError:
    """The error of pads that cannot be brought onto the object, with its physical cause: the
    fingers meeting first (``problem``: the free hand's failed problem, whose body contacts
    held touch), an object larger than the hand's opening or smaller than its closed gap,
    else the pads off the object with an ``object_xyz`` that fits them
    (:mod:`underact.analysis.diagnosis`)."""
    from underact.analysis.diagnosis import object_size_causes, pad_gaps

    met = fingers_meet(grasp, q, () if problem is None else problem.bodies)
    if met is not None:
        locked = problem is not None and any(a.locks for a in problem.anchors)
        return GraspError(
            f"the pads do not reach the {grasp.obj.spec()} object: {met}"
            + (
                " (with friction they stick there and lock the tendons; --bodies contact "
                "lets them slide)"
                if locked
                else ""
            )
        )
    causes = [c.message() for c in object_size_causes(grasp, q)]
    if not causes:
        causes = [c.message() for c in pad_gaps(grasp, q)]
    return GraspError(
        f"the pads do not reach the {grasp.obj.spec()} object ({detail})"
        + ("; " + "; ".join(causes) if causes else "")
    )


def fingers_meet(grasp: Grasp, q: FloatArray, held: Sequence[int] = ()) -> str | None:
    """``"the fingers meet at … before touching the object"`` when two hand bodies touch (or
    interpenetrate) at the free hand's configuration ``q``, or are held in contact there
    (``held``: pairs of a solve), while the pads are still off the object; ``None`` otherwise
    (or with ``bodies="ignore"``)."""
    from underact.bodies import START_GAP

    bodies = grasp.bodies
    if bodies is None:
        return None
    d = bodies.distances(grasp.to_pinocchio(q))
    hand = ~bodies.object_mask
    touching = np.flatnonzero(hand & ((d.gap <= START_GAP) | np.isin(np.arange(hand.size), held)))
    if touching.size == 0:
        return None
    k = int(touching[np.argmin(d.gap[touching])])
    # [mm], rounded as printed; + 0.0 makes a −0.00 (a point on the plane x = 0 to rounding) 0.00
    where = np.round(0.5 * (d.point_a[k] + d.point_b[k]) * 1e3, 2) + 0.0
    return (
        f"the fingers meet at {bodies.pairs[k].label} (palm frame x {where[0]:.2f} mm, "
        f"y {where[1]:.2f} mm, z {where[2]:.2f} mm) before touching the object"
    )


def input_dimension(hand: HandModel) -> str:
    """``angle`` when every tendon input of ``hand`` is an angle, else ``length`` — the
    dimension of its squeeze (a hand mixing both takes each number in SI in each tendon's own
    unit, and its squeeze as ``length``)."""
    from underact import registry

    units = {registry.tendons.get(t.route)(t, hand).unit() for t in hand.description.tendons}
    return "angle" if units == {"angle"} else "length"


def check_squeeze(squeeze: float, unit: str = "m") -> float:
    """``squeeze`` [``unit``: m, or rad for angle inputs] if it is a usable squeeze: more than
    0 (the pads must press) and less than :data:`MAX_SQUEEZE`.

    Raises:
        InvalidArgumentError: naming ``squeeze``, its value and the range allowed, in ``unit``.
    """
    if not 0.0 < squeeze < MAX_SQUEEZE:
        raise InvalidArgumentError(
            f"squeeze {squeeze:g} {unit}: allowed: more than 0 {unit} (the pads must press on "
            f"the object) and less than {MAX_SQUEEZE:g} {unit}",
            parameter="squeeze",
        )
    return squeeze


def initial_grasp(
    grasp: Grasp,
    *,
    squeeze: float = DEFAULT_SQUEEZE,
    steps: int = 4,
    settings: SolverSettings | None = None,
    require: bool = True,
) -> InitialGrasp:
    """Close the hand on the object, impose the contacts, squeeze by ``squeeze`` [m].

    Args:
        grasp: The grasp.
        squeeze: Input change past first contact [m, or rad for angle inputs], in
            ``(0, MAX_SQUEEZE)``, each tendon moved the way that closes the hand
            (:func:`closing_directions`).
        steps: Continuation steps for the squeeze (shortened where a step fails to converge
            or a body contact begins, down to 1/64 of the first, and to 1/64 of that after a
            step that took up a body contact; past a loss of stability,
            continued along the softest mode: :attr:`InitialGrasp.gave_way`).
        settings: Solver settings.
        require: Raise if the squeezed equilibrium is not found; with ``False`` the result
            carries the unconverged equilibrium (its ``status`` and ``reason`` say why).

    Raises:
        InvalidArgumentError: a squeeze that is not in ``(0, MAX_SQUEEZE)`` or ``steps < 1``.
        GraspError: the pads cannot reach the object.
        SqueezeNotReached: the squeezed equilibrium was not found (an
            :class:`~underact.equilibrium.EquilibriumNotFound` carrying the result, the
            largest squeeze reached and the physical causes at the failure).
    """
    check_squeeze(squeeze, "rad" if input_dimension(grasp.hand) == "angle" else "m")
    if not (isinstance(steps, int) and steps >= 1):
        raise InvalidArgumentError(
            f"steps {steps!r}: must be a whole number ≥ 1", parameter="steps"
        )
    closing = closing_directions(grasp, settings)
    alpha_touch, touch = close_on_object(grasp, settings=settings, closing=closing)
    q = touch.q.copy()
    state = grasp.state(q, order=1)
    for c in grasp.contacts:
        q[c.coords] = c.initial_coordinates(state)
    grasp.set_references(q)
    touch_q = q.copy()
    result = reached = before = touch
    done, done_before, step = 0.0, 0.0, squeeze / steps
    shortest = squeeze / (steps * 64)
    gave_way: GaveWay | None = None
    while done < squeeze * (1 - 1e-12):
        step = min(step, squeeze - done)
        alpha = alpha_touch + closing * (done + step)
        problem = build_equilibrium(grasp, alpha, guess=q, settings=settings)
        # before a branch switch every step is solved briefly first: where that stops on an
        # unstable branch, a step toward a loss of stability (the failed step's test, made on
        # the squeeze aimed at: the chord of λ reaches zero within reach of it) switches
        # branch at once, and another step is cut without the solve in full
        brief = gave_way is None and before is not touch
        crossing = (
            _stability_crossing((done_before, before), (done, reached), done + step)
            if brief
            else None
        )
        cut = step > shortest
        result, begins = _squeeze_step(
            problem, cut=cut, max_iterations=CROSSING_ITERATIONS if brief else None
        )
        past = None
        if brief and not result.converged:
            stopped = result.status is Status.MAX_ITERATIONS  # by the cap, not a failure
            unstable = stopped and _past_stability(result)
            if crossing is not None and (unstable or not stopped):
                past = _give_way(grasp, reached, alpha, settings)
            if past is None and stopped and not (unstable and cut):  # the solve in full
                result, begins = _squeeze_step(problem, cut=cut)
                if crossing is not None and not (result.converged or unstable):
                    past = _give_way(grasp, reached, alpha, settings)
        if crossing is not None and past is not None:  # on along the branch past it
            eigenvalue, zero_at = crossing
            gave_way = GaveWay(done, done + step, eigenvalue, zero_at, bool(reached.problem.bodies))
            result, accepted = past, True
        else:
            accepted = (
                result.converged
                and not begins
                and not (_new_contact(grasp, reached, result) and cut)
            )
        if accepted:
            done_before, done = done, done + step
            q, before, reached = result.q, reached, result
            step *= 1.5
            continue
        if step > shortest:  # adaptive continuation: a smaller step (or a contact located)
            step *= 0.25
            continue
        if (
            step > shortest * NEW_PIECE_STEP
            and gave_way is None
            and _new_contact(grasp, before, reached)
        ):
            # the last step took up a body contact: one equilibrium on the new piece gives no
            # chord of λ to see a loss of stability coming (the 25 mm iHY pinch's fingertips
            # meet at 2.192 mm of squeeze and buckle 9.7 µm on, within the shortest step), so
            # smaller steps until a second one is on it
            step *= 0.25
            continue
        if require:
            causes = physical_causes(
                grasp, result.q, squeeze_reached=done or None, held=result.problem.bodies
            )
            if not causes and done == 0.0:
                causes = squeeze_resisted(grasp, alpha_touch, touch_q, closing, settings)
            angle = input_dimension(grasp.hand) == "angle"
            raise SqueezeNotReached(result, squeeze, done, causes, angle=angle)
        break

    return InitialGrasp(
        alpha_touch,
        alpha_touch + closing * squeeze,
        squeeze,
        touch,
        result,
        touch_q,
        done,
        reached,
        closing,
        gave_way,
    )


#: Where the last step of :func:`initial_grasp` took up a body contact, a failed step is cut
#: down to this fraction of its shortest step (1/64 of the first) before it gives up.
NEW_PIECE_STEP = 1.0 / 64

#: How far :func:`initial_grasp` sets the guess off a grasp that lost its stability, along its
#: softest mode: the largest coordinate change [rad, or object radii for a length], the larger
#: first (past a buckling the branch grows fast: 0.07 rad of object rotation 5 µm of squeeze
#: past the iHY pinch's), then the smaller.
GIVE_WAY_STEPS = (0.1, 0.01)


def _squeeze_step(
    problem: EquilibriumProblem, *, cut: bool, max_iterations: int | None = None
) -> tuple[Equilibrium, bool]:
    """The equilibrium of one squeeze step, and whether a body contact begins in it.

    ``cut``: the step would be cut where a body contact begins (it is longer than the
    shortest), so the solve stops at the first solution that a pair of two bodies not held
    penetrates (:func:`~underact.equilibrium.unilateral.solve_unilateral`, ``stop_entering``)
    instead of solving again with the pair held from where it first touches; that result
    (converged, penetrating) is returned with ``True``. Past a buckling the solve holding the
    new pair starts on the unstable symmetric branch and takes 30 to 100 SQP iterations of
    about 10 ms (the QP steps go to ProxSuite, the line search cuts them 2¹² times), only for
    the step to be cut. Otherwise the result is :func:`solve_equilibrium`'s, and ``False``.

    ``max_iterations``: fewer SQP iterations than the settings' (the brief solve of a step
    before a branch switch, :data:`CROSSING_ITERATIONS`). A solve that converges or fails
    within them is the one the settings give, iterate for iterate, and is returned with their
    settings.
    """
    cap = problem.settings.max_iterations if max_iterations is None else max_iterations
    solved = problem
    if cap < problem.settings.max_iterations:
        solved = replace(problem, settings=replace(problem.settings, max_iterations=cap))
    if not cut or problem.grasp.bodies is None:
        result, begins = solve_equilibrium(solved), False
    else:
        from underact.bodies import ADD_GAP
        from underact.equilibrium.unilateral import solve_unilateral

        result = solve_unilateral([solved], single=True, stop_entering=True)[0]
        begins = bool(result.converged and result.clearance < -ADD_GAP)
    if solved is not problem and result.status is not Status.MAX_ITERATIONS:
        # converged, or failed, within the iterations given: the settings' solve
        result = replace(result, problem=replace(result.problem, settings=problem.settings))
    return result, begins


def _new_contact(grasp: Grasp, reached: Equilibrium, result: Equilibrium) -> bool:
    """Whether ``result`` holds a body contact (two bodies: a group of pairs) that ``reached``
    does not."""
    bodies = grasp.bodies
    if bodies is None or not result.problem.bodies:
        return False
    held = {bodies.groups[k] for k in reached.problem.bodies}
    return any(bodies.groups[k] not in held for k in result.problem.bodies)


def _stability_crossing(
    before: tuple[float, Equilibrium], reached: tuple[float, Equilibrium], target: float
) -> tuple[float, float] | None:
    """``(λ, s₀)`` where the smallest eigenvalue ``λ`` of the reduced stiffness ``Zᵀ S Z``,
    falling from the continuation's last but one equilibrium to its last (each with its
    squeeze ``s``), extrapolates linearly to zero at ``s₀`` within :data:`CROSSING_STEPS`
    steps the size of the one that failed (to ``target``): a loss of stability, not a step too
    long (``λ`` the last one's); ``None`` otherwise."""
    from underact.analysis.stability import stability_core

    (s_b, eq_b), (s_r, eq_r) = before, reached
    if not s_r > s_b:
        return None
    if set(eq_b.problem.bodies) != set(eq_r.problem.bodies):  # a chord across a new contact's
        return None  # kink says nothing (λ jumps where the contact's row is taken up)
    core = stability_core([eq_b, eq_r])
    lam_b, lam_r = core.smallest_eigenvalue.tolist()
    # (a value within the stiffness floor is a free motion, zero to rounding: no fall to chord)
    if not (core.independent.all() and float(core.stiffness_floor[1]) < lam_r < lam_b):
        return None
    zero_at = s_r + lam_r * (s_r - s_b) / (lam_b - lam_r)
    # a fall that steepens (as toward a fold) reaches zero sooner than its chord says
    reach = s_r + CROSSING_STEPS * (target - s_r)
    return (lam_r, zero_at) if zero_at <= reach else None


#: SQP iterations of a squeeze step before a branch switch (:func:`initial_grasp`) after which
#: its last iterate is looked at before it is solved in full. Such steps converge in 2 to 4
#: iterations up to the loss of stability (the iHY pinch on 20 mm: 3 at λ = 2.4·10⁻⁵ N·m/rad,
#: 1.6054 mm). Past it, 2 iterations reach the unstable branch (the constraints met to 10⁻¹²,
#: ``Zᵀ S Z`` indefinite: −0.047 N·m/rad at 1.612 mm), a saddle the SQP leaves in 6 to 100
#: iterations of 10 to 60 ms (its QP steps, their reduced Hessian shifted to the curvature
#: floor, leave the box by radians: ProxSuite's, cut 2¹² times by the line search), failing or
#: on a side rounding picks.
CROSSING_ITERATIONS = 4

#: How many steps the size of the failed one the extrapolated zero of the smallest eigenvalue
#: may lie beyond the last equilibrium for :func:`initial_grasp` to take the failure as a loss
#: of stability (measured: the iHY pinch with 134 mN·m/rad proximal springs falls from 0.039 to
#: 0.025 N·m/rad in 5 µm of squeeze and fails 7 µm on, its chord's zero 9 µm on).
CROSSING_STEPS = 3.0


def _past_stability(result: Equilibrium) -> bool:
    """Whether the last iterate of an unconverged solve is on an unstable branch: its
    constraints met (to :data:`ON_CONSTRAINTS`) and independent, and ``Zᵀ S Z`` there with a
    negative eigenvalue (the saddle past a buckling, which :func:`initial_grasp` does not
    solve on)."""
    from underact.analysis.stability import stability_core

    if not result.constraint_violation <= ON_CONSTRAINTS:
        return False
    try:
        core = stability_core([result])
    except np.linalg.LinAlgError:  # numbers that are not finite: no judgement, solve on
        return False
    # negative beyond rounding (a free motion's eigenvalue, zero to rounding, is no saddle)
    return bool(
        core.independent[0] and core.smallest_eigenvalue[0] < -float(core.stiffness_floor[0])
    )


#: Largest constraint violation [m, rad] of an iterate taken as on the constraints by
#: :func:`_past_stability` (the saddle past the iHY pinch's buckling is reached to 10⁻¹²).
ON_CONSTRAINTS = 1e-9


def _give_way(
    grasp: Grasp, reached: Equilibrium, alpha: FloatArray, settings: SolverSettings | None
) -> Equilibrium | None:
    """The equilibrium at ``alpha`` past a loss of stability of ``reached``, or ``None``.

    Where the smallest eigenvalue of the reduced stiffness ``Zᵀ S Z`` falls to zero along the
    squeeze (fingertips pressed together that buckle sideways), the equilibrium of the deeper
    squeeze lies off the path the continuation followed, and a guess on that path sits on a
    saddle that the SQP leaves too slowly. The guess is set off along the softest mode
    ``Z v`` (``v`` the eigenvector of the smallest eigenvalue) by each of
    :data:`GIVE_WAY_STEPS`, one way then the other, as continuation methods switch branches at
    a bifurcation: first the way that turns the object positively (where the mode turns it
    noticeably), else the way of its largest component (which way a real hand gives way
    depends on its imperfections)."""
    from underact.analysis.stability import stability_core

    core = stability_core([reached])
    if not core.independent[0] or core.reduced[0].size == 0:
        return None
    _, vectors = np.linalg.eigh(core.reduced[0])
    mode = core.null_basis[0] @ vectors[:, 0]
    # lengths measured in object radii, so that its largest component is +1 rad or +1 radius
    scale = np.array([grasp.obj.radius if c.unit == "length" else 1.0 for c in grasp.coordinates])
    weighted = mode / scale
    # the way the object turns, where it turns (the same side for every squeeze of a hand),
    # else the way of the largest component
    turns = [
        i for i, c in enumerate(grasp.coordinates) if c.group == "object" and c.unit == "angle"
    ]
    largest = int(np.argmax(np.abs(weighted)))
    turn = max(turns, key=lambda i: abs(weighted[i]), default=largest)
    lead = turn if abs(weighted[turn]) >= 0.1 * abs(weighted[largest]) else largest
    mode *= float(np.sign(weighted[lead])) / float(np.max(np.abs(weighted)))
    for size in GIVE_WAY_STEPS:
        for sign in (1.0, -1.0):
            guess = grasp.integrate(reached.q, sign * size * mode)
            problem = build_equilibrium(grasp, alpha, guess=guess, settings=settings)
            result = solve_equilibrium(problem)
            if result.converged:
                return result
    return None


def physical_causes(
    grasp: Grasp,
    q: FloatArray,
    *,
    squeeze_reached: float | None = None,
    held: Sequence[int] = (),
) -> tuple[str, ...]:
    """Body contacts, joints on their stops, contacts at the ends of their pads at ``q``, and a
    hand with no compliance at all (a vendor URDF's rigid joints), one line each
    (:mod:`underact.analysis.diagnosis`); ``squeeze_reached`` [m], if known, becomes the fix
    for a joint on its stop; ``held`` the body pairs the failed solve held in contact."""
    from underact.analysis.diagnosis import contacts_at_pad_ends, joints_at_stops

    stops = [
        cause.message() for cause in joints_at_stops(grasp, q, squeeze_reached=squeeze_reached)
    ]
    ends = [cause.message() for cause in contacts_at_pad_ends(grasp, q)]
    rigid = []
    if not np.any(grasp.hand.elastic_hessian(np.asarray(q)[: grasp.n_theta])):
        rigid.append(
            f"hand {grasp.hand.description.name!r} has no compliance (no joint has a spring, "
            "flexure or other elastic model), so with rigid contacts no input past first "
            "contact has an equilibrium; fix: annotate its elasticity (underact init writes "
            "assumed springs), or count its mobility only"
        )
    return (*body_contacts_touching(grasp, q, held), *stops, *ends, *rigid)


def squeeze_size(squeeze: float, *, angle: bool, digits: int) -> str:
    """A squeeze [m, or rad for angle inputs] as text in its unit, to ``digits`` significant
    digits: ``1.93 mm`` or ``0.02 rad``."""
    return f"{squeeze:.{digits}g} rad" if angle else f"{squeeze * 1e3:.{digits}g} mm"


def squeeze_option(squeeze: float, *, angle: bool) -> str | None:
    """``--squeeze`` for a squeeze that is known to work [m, or rad for angle inputs]: rounded
    down, to 10 µm (``1.92mm``) or 10⁻⁴ rad (``0.0123rad``); ``None`` below that."""
    value = math.floor(squeeze * 1e4) / 1e4 if angle else math.floor(squeeze * 1e5) / 100
    if value <= 0.0:
        return None
    return f"{value:g}rad" if angle else f"{value:g}mm"


def squeeze_resisted(
    grasp: Grasp,
    alpha_touch: FloatArray,
    touch_q: FloatArray,
    closing: FloatArray,
    settings: SolverSettings | None = None,
) -> tuple[str, ...]:
    """Where no step of the squeeze past first contact converged and no other cause is seen:
    how steeply the pads' normal forces rise along the squeeze at first contact (the contact
    equilibrium there, zero forces, and its sensitivity ``∂f_n/∂α · closing``), one line; empty
    if that equilibrium or its sensitivity cannot be had. The bundled equilibrium-point pinch's
    rise 6871 N per mm of squeeze (the 25 mm iHY pinch's: 4.2 N per mm)."""
    from underact.analysis.sensitivity import analyse_sensitivity
    from underact.errors import UnderactError

    try:
        eq = solve_equilibrium(
            build_equilibrium(grasp, alpha_touch, guess=touch_q, settings=settings)
        )
        if not eq.converged:
            return ()
        stiffness = analyse_sensitivity(eq).contact_stiffness
    except (UnderactError, np.linalg.LinAlgError, ValueError, IndexError):
        return ()
    normal = [i for i, row in enumerate(stiffness.rows) if row.endswith(".normal")]
    rates = np.asarray(stiffness.matrix)[normal] @ np.asarray(closing, dtype=float)
    if not (rates.size and np.all(np.isfinite(rates))):
        return ()
    angle = input_dimension(grasp.hand) == "angle"
    unit, scale = ("N per rad", 1.0) if angle else ("N per mm", 1e-3)
    each = ", ".join(
        f"{stiffness.rows[i].removesuffix('.normal')} {rate * scale:.4g}"
        for i, rate in zip(normal, rates.tolist(), strict=True)
    )
    return (
        f"at first contact the pads' normal forces rise {each} {unit} of squeeze, and no step "
        "past it converged: the squeeze is resisted about rigidly; fix: more compliance along "
        "the contact forces (softer springs, or contact forces that do not point at the "
        "fingers' instant centres: design rule 3, docs/method.md §8)",
    )


def body_contacts_touching(
    grasp: Grasp, q: FloatArray, held: Sequence[int] = ()
) -> tuple[str, ...]:
    """One line per body pair touching (or through each other) at ``q`` or held in contact by
    the solve (``held``); none with ``bodies="ignore"``: where fingers meet, the pads can press
    no further."""
    from underact.bodies import START_GAP

    bodies = grasp.bodies
    if bodies is None:
        return ()
    gaps = bodies.gaps(grasp.to_pinocchio(q))
    out = []
    for k in sorted(set(np.flatnonzero(gaps <= START_GAP).tolist()) | set(held)):
        pair = bodies.pairs[k]
        what = (
            "the object rests on a hand body off its pads"
            if pair.kind == "object"
            else "the hand's bodies press on each other"
        )
        hint = (
            "with friction they stick where they touched, which can lock the tendons; --bodies "
            "contact lets them slide, --bodies ignore pass through each other"
            if grasp.body_friction
            else "--bodies ignore lets them pass through each other"
        )
        out.append(f"{pair.label} meet (a body contact): {what}, which holds the squeeze ({hint})")
    return tuple(out)
