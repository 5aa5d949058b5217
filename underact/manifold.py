r"""The reachable manifold (paper §4.3; docs/derivations.md) and actuator paths (Fig. 13).

:func:`map_manifold` explores a grid of tendon inputs breadth-first from the initial grasp:
each neighbour ``α ± h e_i`` is solved warm-started from its parent's equilibrium (moved by a
predictor built from ``∂q/∂α``) and joins the map when it is a stable grasp
(docs/derivations.md, "Stability") — and, when asked, when its friction cost is at most
``max_friction``; its neighbours are then queued. Every node visited is recorded, the
rejected ones with the reason. :func:`follow` drives the tendons along a piecewise-linear path
with continuation and reports where the grasp is lost.

A :class:`ReachableMap` saves to a versioned, self-contained ``.npz`` file (it carries the hand
it was made from), written atomically and validated when read (:mod:`underact.map_file`).
"""

from __future__ import annotations

import csv
import functools
import io
import itertools
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from underact.analysis.judge import REASONS, NodeResult, judge, judge_batch, kkt_rates
from underact.equilibrium import (
    Equilibrium,
    EquilibriumProblem,
    SolverSettings,
    build_equilibrium,
    solve_equilibria,
    solve_equilibrium,
)
from underact.equilibrium.problem import limit_offsets
from underact.errors import InvalidArgumentError
from underact.files import atomic_write_text
from underact.grasp import Grasp
from underact.map_file import MAP_FORMAT_VERSION as MAP_FORMAT_VERSION
from underact.map_file import HandText, read_map, write_map
from underact.map_file import MapFileError as MapFileError

FloatArray = NDArray[np.float64]

# REASONS (why a node was rejected; the strings map files store), NodeResult, judge and
# judge_batch are defined with the judge, underact.analysis.judge, and re-exported here.
__all__ = [
    "MAP_FORMAT_VERSION",
    "REASONS",
    "MapFileError",
    "NodeResult",
    "ReachableMap",
    "Trajectory",
    "follow",
    "judge",
    "judge_batch",
    "map_manifold",
    "package_versions",
    "parse_path",
]


@dataclass
class ReachableMap:
    """Every grid node visited from the initial grasp.

    Node ``k`` sits at tendon inputs ``alpha[k] = alpha0 + step · grid[k]``.

    Attributes:
        meta: Self-description: ``hand`` (name), ``hand_file`` and ``annotations_file`` (where
            the hand was read from; information only, never opened again), ``object`` (kind,
            radius, length), ``contacts`` (pad, type), ``motion``, ``coordinates`` (labels of
            ``q``'s tangent), ``nq``, ``contact_rows``, ``tendons``, ``settings``, ``versions``
            (underact, pin, proxsuite, numpy), ``created``, ``seconds``.
        alpha0: Tendon inputs of the initial grasp [m].
        step: Grid step [m].
        grid: Integer grid offsets, ``(N, n_tendons)``.
        q: Equilibrium configuration of each node, ``(N, nq)`` (NaN where not converged).
        lam: Contact multipliers, ``(N, n_contact_rows)``.
        mu: Tendon tensions [N], ``(N, n_tendons)``.
        friction: Friction cost ``f`` (eq. 21), ``(N,)`` (inf where a normal force vanishes).
        margin: Smallest eigenvalue of ``Zᵀ S Z``, ``(N,)``.
        min_normal: Smallest contact normal force [N], ``(N,)``.
        parent: Index of the node it was warm-started from (−1 for the root), ``(N,)``.
        reason: ``""`` for a node in the map, else one of :data:`REASONS`, ``(N,)``.
        clearance: Smallest distance between the collision geometry of different fingers [m],
            ``(N,)``: negative where the fingers interpenetrate (reported, not a rejection);
            NaN without collision geometry. With body contacts, the smallest gap of every body
            pair (:mod:`underact.bodies`), never below −``PENETRATION_TOL`` on the map.
        body_contacts: How many body contacts each node's equilibrium holds, ``(N,)``.
        hand_text: The hand the map was made from, as text (saved in the file; ``None`` for a
            version-1 file or a map built by hand: then :meth:`grasp` cannot rebuild it).
        source: The file the map was read from (``""`` if it was not).
    """

    meta: dict[str, Any]
    alpha0: FloatArray
    step: float
    grid: NDArray[np.int64]
    q: FloatArray
    lam: FloatArray
    mu: FloatArray
    friction: FloatArray
    margin: FloatArray
    min_normal: FloatArray
    parent: NDArray[np.int64]
    reason: NDArray[np.str_]
    clearance: FloatArray = field(default_factory=lambda: np.zeros(0))
    body_contacts: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    hand_text: HandText | None = None
    source: str = ""

    # ------------------------------------------------------------------ views
    @property
    def alpha(self) -> FloatArray:
        """Tendon inputs of every node [m], ``(N, n_tendons)``."""
        return self.alpha0 + self.step * self.grid

    @property
    def held_bodies(self) -> NDArray[np.int64]:
        """:attr:`body_contacts`, zeros for a map that did not record them."""
        if self.body_contacts.size == self.grid.shape[0]:
            return self.body_contacts
        return np.zeros(self.grid.shape[0], dtype=np.int64)

    @property
    def stable(self) -> NDArray[np.bool_]:
        """Which nodes are in the map."""
        return self.reason == ""

    def object_pose(self) -> FloatArray:
        """Object pose of every node: planar ``(x, y, ψ)``; spatial position and quaternion."""
        nq_obj = 3 if self.meta["motion"] == "planar" else 7
        return self.q[:, -nq_obj:]

    def rejected_by_reason(self) -> dict[str, int]:
        """How many nodes were rejected for each reason."""
        return {r: int(np.sum(self.reason == r)) for r in REASONS if np.any(self.reason == r)}

    def edges(self) -> NDArray[np.int64]:
        """Pairs of stable nodes one grid step apart, ``(E, 2)``."""
        index = {tuple(g): k for k, g in enumerate(self.grid) if self.reason[k] == ""}
        out = []
        for g, k in index.items():
            for i in range(len(g)):
                n = list(g)
                n[i] += 1
                j = index.get(tuple(n))
                if j is not None:
                    out.append((k, j))
        return np.array(out, dtype=np.int64).reshape(-1, 2)

    def triangles(self) -> NDArray[np.int64]:
        """Triangles of the mesh of a two-tendon map (each grid square of four stable nodes
        gives two), ``(T, 3)``; empty for other tendon counts."""
        if self.grid.shape[1] != 2:
            return np.zeros((0, 3), dtype=np.int64)
        index = {tuple(g): k for k, g in enumerate(self.grid) if self.reason[k] == ""}
        out = []
        for (i, j), a in index.items():
            b, c, d = index.get((i + 1, j)), index.get((i + 1, j + 1)), index.get((i, j + 1))
            if b is not None and c is not None:
                out.append((a, b, c))
            if c is not None and d is not None:
                out.append((a, c, d))
        return np.array(out, dtype=np.int64).reshape(-1, 3)

    @property
    def _overlap(self) -> float:
        """The clearance [m] below which bodies interpenetrate: 0, or with body contacts the
        judge's ``PENETRATION_TOL`` (a contact's own gap is 0 to hpp-fcl's rounding)."""
        from underact.analysis.judge import PENETRATION_TOL
        from underact.bodies import TOUCHING_MODES

        touching = self.meta.get("bodies", "ignore") in TOUCHING_MODES
        return -PENETRATION_TOL if touching else 0.0

    @property
    def interpenetrating(self) -> NDArray[np.bool_]:
        """Which nodes' bodies pass through each other, ``(N,)``: a clearance below 0, or with
        body contacts below −``PENETRATION_TOL`` (a held contact's own gap is 0 only to
        hpp-fcl's rounding, e.g. −3·10⁻¹³ m); ``False`` where no clearance was measured."""
        n = self.grid.shape[0]
        if self.clearance.size != n:
            return np.zeros(n, dtype=bool)
        return np.asarray(self.clearance < self._overlap)

    def summary(self) -> dict[str, Any]:
        """The JSON summary of ``underact map``: node counts, extents (SI), area, speed."""
        ok = self.stable
        pose = self.object_pose()[ok]
        out: dict[str, Any] = {
            "nodes": {
                "visited": int(self.grid.shape[0]),
                "stable": int(ok.sum()),
                "rejected": self.rejected_by_reason(),
                "fingers_interpenetrating": int(np.sum(self.interpenetrating[ok])),
                "with_body_contacts": int(np.sum(self.held_bodies[ok] > 0)),
            },
            "bodies": self.meta.get("bodies", "ignore"),
            "complete": self.complete,
            "root_rejected": str(self.reason[0]) if self.reason.size and self.reason[0] else None,
            "extents": {},
            "seconds": float(self.meta.get("seconds", 0.0)),
        }
        names = ("x", "y", "psi") if self.meta["motion"] == "planar" else ("x", "y", "z")
        for i, name in enumerate(names):
            if pose.shape[0]:
                out["extents"][name] = {
                    "min": float(pose[:, i].min()),
                    "max": float(pose[:, i].max()),
                }
        if self.meta["motion"] == "spatial" and pose.shape[0]:
            angles = _rotation_angles(pose[:, 3:])
            out["extents"]["rotation"] = {"min": 0.0, "max": float(angles.max())}
        out["area"] = self.area()
        seconds = out["seconds"]
        out["nodes_per_second"] = float(self.grid.shape[0] / seconds) if seconds > 0 else None
        friction = self.friction[ok]
        finite = friction[np.isfinite(friction)]
        out["friction_cost"] = {
            "min": float(finite.min()) if finite.size else None,
            "max": float(finite.max()) if finite.size else None,
        }
        out["units"] = {"length": "m", "angle": "rad", "area": "m²", "seconds": "s"}
        return out

    @property
    def complete(self) -> bool:
        """Whether the search visited every node it reached (``False``: stopped at
        ``max_nodes``; maps written before this was recorded count as complete)."""
        return bool(self.meta.get("complete", True))

    def area(self) -> float:
        """Area [m²] of the x–y projection of the mesh (planar two-tendon maps; else 0)."""
        tri = self.triangles()
        if tri.size == 0 or self.meta["motion"] != "planar":
            return 0.0
        p = self.object_pose()[:, :2]
        a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
        cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (
            c[:, 0] - a[:, 0]
        )
        return float(0.5 * np.abs(cross).sum())

    def grasp(self) -> Grasp:
        """Rebuild the map's grasp from the hand it carries (:attr:`hand_text`), the object and
        the contacts of its meta; no file is opened (the meta's ``hand_file`` is information).

        Meshes outside the trusted folders are not loaded
        (:func:`~underact.description.load_hand_from_text`). The contact references are not
        restored: use the map's ``q`` for poses, not for new solves.

        Raises:
            MapFileError: the map carries no hand (a version-1 file: rebuild it with
                ``underact map ... --out``), or its hand does not give its grasp.
        """
        from underact.map_file import rebuild_grasp

        return rebuild_grasp(self.meta, self.hand_text, nq=self.q.shape[1], source=self.source)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the map to ``path`` (``.npz``, format version 2, with its hand) atomically: a
        crash leaves any old file intact. Checked first as :meth:`load` checks it.

        Raises:
            InvalidArgumentError: ``path`` does not end in ``.npz``.
            MapFileError: the map would not read back (no hand, a meta key missing, ...).
        """
        path = Path(path)
        if path.suffix != ".npz":
            raise InvalidArgumentError(f"map file {str(path)!r}: use the .npz extension")
        arrays = {
            "alpha0": self.alpha0,
            "step": np.array(self.step),
            "grid": self.grid,
            "q": self.q,
            "lam": self.lam,
            "mu": self.mu,
            "friction": self.friction,
            "margin": self.margin,
            "min_normal": self.min_normal,
            # no clearance recorded (a map built by hand): NaN, as without collision geometry
            "clearance": self.clearance
            if self.clearance.size
            else np.full(self.grid.shape[0], np.nan),
            "body_contacts": self.held_bodies,
            "parent": self.parent,
            "reason": self.reason,
        }
        return write_map(path, self.meta, arrays, self.hand_text, REASONS)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReachableMap:
        """Read and validate a map written by :meth:`save` (format version 2, or 1 without
        its hand); no other file is opened. ``docs/cli.md`` lists what is checked.

        Raises:
            MapFileError: one line naming the file, what is wrong and what is allowed.
        """
        contents = read_map(path, REASONS)
        a = contents.arrays
        return cls(
            meta=contents.meta,
            alpha0=a["alpha0"],
            step=float(a["step"]),
            grid=a["grid"],
            q=a["q"],
            lam=a["lam"],
            mu=a["mu"],
            friction=a["friction"],
            margin=a["margin"],
            min_normal=a["min_normal"],
            parent=a["parent"],
            reason=a["reason"],
            clearance=a["clearance"],
            body_contacts=a["body_contacts"],
            hand_text=contents.hand,
            source=str(path),
        )

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write one row per node (inputs, object pose, tensions, friction, reason), atomically.

        Written with the :mod:`csv` module: a name holding a comma, a quote or a line break is
        quoted. Numbers are ``repr(float)`` (SI: m, N); ``nan``/``inf`` as Python writes them.
        """
        path = Path(path)
        pose_names = (
            ["x", "y", "psi"]
            if self.meta["motion"] == "planar"
            else ["x", "y", "z", "qx", "qy", "qz", "qw"]
        )
        tendons = self.meta["tendons"]
        header = (
            ["node", "parent", "stable", "reason"]
            + [f"alpha.{t}" for t in tendons]
            + [f"object.{p}" for p in pose_names]
            + [f"tension.{t}" for t in tendons]
            + ["friction_cost", "reduced_stiffness_min", "normal_force_min", "finger_clearance"]
        )
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(header)
        pose = self.object_pose()
        alpha = self.alpha
        for k in range(self.grid.shape[0]):
            row = [k, int(self.parent[k]), bool(self.reason[k] == ""), str(self.reason[k])]
            row += [repr(float(v)) for v in alpha[k]] + [repr(float(v)) for v in pose[k]]
            row += [repr(float(v)) for v in self.mu[k]]
            row += [
                repr(float(self.friction[k])),
                repr(float(self.margin[k])),
                repr(float(self.min_normal[k])),
                repr(float(self.clearance[k])) if self.clearance.size else "nan",
            ]
            writer.writerow(row)
        atomic_write_text(path, out.getvalue())
        return path


def _rotation_angles(quats: FloatArray) -> FloatArray:
    """Rotation angle [rad] of unit quaternions ``(x, y, z, w)`` from the identity."""
    w = np.clip(np.abs(quats[:, 3]), 0.0, 1.0)
    return 2.0 * np.arccos(w)


def package_versions() -> dict[str, str]:
    """Versions of underact and its numerical stack, for the map's self-description."""
    return dict(_package_versions())


@functools.cache
def _package_versions() -> tuple[tuple[str, str], ...]:
    # read once per process: the metadata look-ups take ~10 ms, as long as a small map
    out = []
    for name in ("underact", "pin", "proxsuite", "numpy", "scipy"):
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            out.append((name, "not installed"))
    return tuple(out)


#: The fraction of the way to its first limit a cut prediction goes (:func:`_predict`).
_CUT = 0.5


def _predict(
    grasp: Grasp,
    frontier: Sequence[tuple[tuple[int, ...], int, FloatArray, FloatArray | None]],
    which: Sequence[tuple[int, int, int]],
    behind: Sequence[tuple[FloatArray, FloatArray] | None],
    step: float,
    moves: Sequence[FloatArray | None] | None = None,
) -> FloatArray:
    r"""Warm starts of the next level: each candidate ``cell + sign·e_i`` of a frontier node.

    From the parent ``p``, ``q_p ⊕ δq`` with ``δq = h T_p u`` to first order (``T = ∂q/∂α``
    of (12), ``u = ±e_i``). When the node one step behind the parent on the same line,
    ``b = p − u``, is a stable node of the previous level (``behind``), the cubic through
    ``q_b, T_b u, q_p, T_p u`` (Hermite) extrapolated one step,

    .. math::  δq = 5\,(q_b ⊖ q_p) + h\,(4 T_p + 2 T_b)\,u ,

    an error of ``O(h⁴)`` instead of ``O(h²)``, so that one Newton step usually converges.
    A prediction that crosses a limit is cut halfway (:data:`_CUT`) to the first limit it
    reaches, ``q_p ⊕ s δq`` with ``s`` half the largest ``s ∈ [0, 1]`` that keeps every
    coordinate within its limits: the tangent is not valid past a limit (it could land on
    another branch), a start on the limit itself sets the soft mode against its bound (QP
    steps of 4–8 rad near the 20 mm pinch's buckling at a 1 mm step), and a start at the parent
    costs the SQP 10–29 iterations there (a distal flexure's coordinates move about 0.1 rad per
    0.25 mm step). A parent without a tangent, or a cut prediction still outside the limits (a
    coordinate not linear in ``δq``), gives the parent itself.
    """
    n = len(which)
    if n == 0:
        return np.zeros((0, grasp.nq))
    f = np.array([w[0] for w in which])
    col = np.array([w[1] for w in which])
    h = step * np.array([w[2] for w in which], dtype=float)
    start = np.array([entry[2] for entry in frontier])[f]
    has_tangent = np.array([entry[3] is not None for entry in frontier])[f]
    zero_t = np.zeros((grasp.nv, len(grasp.tendons)))
    tangents = np.array([zero_t if entry[3] is None else entry[3] for entry in frontier])
    t_p = tangents[f, :, col]
    move = h[:, None] * t_p
    back = np.array([b is not None for b in behind]) & has_tangent
    if back.any():
        q_b = np.array([b[0] for b, use in zip(behind, back, strict=True) if use and b])
        t_b = np.array([b[1] for b, use in zip(behind, back, strict=True) if use and b])
        t_b = t_b[np.arange(len(t_b)), :, col[back]]
        move[back] = 5.0 * grasp.difference(start[back], q_b) + h[back, None] * (
            4.0 * t_p[back] + 2.0 * t_b
        )
    for k, given in enumerate(moves or ()):
        if given is not None and has_tangent[k]:
            move[k] = given
    lo, hi = grasp.limits()
    x0 = limit_offsets(grasp, start)
    predicted = grasp.integrate(start, move)
    x = x1 = limit_offsets(grasp, predicted)
    # the fraction of the move to the first limit reached (1 where none is crossed)
    out_lo, out_hi = x1 < lo, x1 > hi
    crossing = out_lo | out_hi
    if crossing.any():
        reach = np.where(out_lo, lo, hi) - x0
        span = np.where(crossing, x1 - x0, 1.0)
        room = np.where(crossing, np.clip(reach / span, 0.0, 1.0), 1.0)
        move = move * np.where(crossing.any(axis=-1), room.min(axis=-1) * _CUT, 1.0)[:, None]
        predicted = grasp.integrate(start, move)
        x = limit_offsets(grasp, predicted)
    use = has_tangent & np.all((x >= lo) & (x <= hi), axis=-1)
    return np.asarray(np.where(use[:, None], predicted, start))


def _released_move(
    grasp: Grasp,
    held: tuple[tuple[int, ...], FloatArray, FloatArray | None],
    kkt: tuple[FloatArray, FloatArray] | None,
    start: tuple[int, ...] | None,
    tangent: FloatArray | None,
    tendon: int,
    delta: float,
) -> FloatArray | None:
    r"""The predictor's move ``δq`` to a child that starts without body contacts its parent
    holds (:func:`_lasting`: their force ``f + δ ∂f/∂α_i`` is predicted to vanish on the way),
    or ``None`` for any other child.

    ``q(α)`` has a kink where a contact ends: the parent's tangent ``T`` (with the contact's
    row) holds up to the fraction ``s = f / (f − f_child)`` of the step where the force
    vanishes, and past it the tangent ``T'`` of the KKT system (10) without the contact's rows
    (``S`` as at the parent: its term ``−f ∇²g`` vanishes with the force):

    .. math::  δq = δ\,(s\, T + (1 − s)\, T')\, e_i .

    Of several contacts ending, the first to end sets ``s``. ``None`` too with friction (a
    contact's tangent rows besides its gap row) or where the system without the rows is
    singular: the child is then predicted along ``T`` as any other."""
    pairs, forces, rates = held
    if start is None or tangent is None or kkt is None or rates is None:
        return None
    ending = [j for j, k in enumerate(pairs) if k not in start]
    if not ending or rates.shape[0] != len(pairs):
        return None
    S, J = kkt
    n_t, m_c = len(grasp.tendons), grasp.n_contact_rows
    if J.shape[0] != m_c + n_t + len(pairs):  # rows besides one gap row per pair held
        return None
    f = forces[ending]
    f_child = f + delta * rates[ending, tendon]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = float(np.min(np.clip(f / (f - f_child), 0.0, 1.0)))
    keep = np.delete(np.arange(J.shape[0]), [m_c + n_t + j for j in ending])
    rates_without = kkt_rates(S, J[keep], n_t, m_c)
    if rates_without is None or not np.all(np.isfinite(rates_without[0])):
        return None
    return np.asarray(delta * (s * tangent[:, tendon] + (1.0 - s) * rates_without[0][:, tendon]))


def _check_friction(max_friction: float | None) -> None:
    if max_friction is not None and not max_friction >= 0.0:
        raise InvalidArgumentError(
            f"--max-friction {max_friction:g}: a friction coefficient must be ≥ 0"
        )


def _lasting(
    held: tuple[tuple[int, ...], FloatArray, FloatArray | None], tendon: int, delta: float
) -> tuple[int, ...]:
    """Of a parent's body pairs ``held`` (pairs, forces ``f`` [N], ``∂f/∂α``), those still
    pushing at the child ``α + delta·e_tendon`` to first order, ``f + delta ∂f/∂α_i > 0``
    (all of them without the rates): the child starts holding these."""
    pairs, forces, rates = held
    if rates is None or rates.shape[0] != len(pairs):
        return pairs
    predicted = forces + delta * rates[:, tendon]
    return tuple(k for k, f in zip(pairs, predicted.tolist(), strict=True) if f > 0.0)


def map_manifold(
    grasp: Grasp,
    root: Equilibrium,
    *,
    step: float = 0.00025,
    max_friction: float | None = None,
    alpha_range: tuple[float, float] = (-0.02, 0.02),
    max_nodes: int = 100_000,
    settings: SolverSettings | None = None,
    progress: Callable[[int, int], None] | None = None,
    meta: dict[str, Any] | None = None,
    observe: Callable[[Sequence[EquilibriumProblem]], None] | None = None,
) -> ReachableMap:
    """Breadth-first search of the tendon-input grid from the equilibrium ``root``.

    Args:
        grasp: The grasp (contact references as set by the initial grasp).
        root: The initial grasp's equilibrium; its tendon inputs are the grid origin.
        step: Grid step ``h`` [m].
        max_friction: Reject nodes whose friction cost exceeds this coefficient.
        alpha_range: Bounds on every tendon's offset from the origin [m].
        max_nodes: Stop after visiting this many nodes; the map then records
            ``complete = False`` (:attr:`ReachableMap.complete`).
        settings: Solver settings.
        progress: Called as ``progress(visited, queued)`` after every level of the search.
        meta: Extra self-description for the saved map.
        observe: Called with each level's problems (with their warm starts) before they are
            solved; problem ``j`` over all calls is node ``j + 1`` of the map (benchmarks).

    Each node is solved warm-started from its parent's equilibrium moved by the predictor
    (:func:`_predictor_move`: first order from ``∂q/∂α`` of (12), from the parent's KKT system,
    or the cubic through the parent and the node behind it); it joins the map when
    :func:`judge` keeps it, and then its ``2 n_tendons`` neighbours are queued (each grid node
    is visited once). The search goes level by level, each level's nodes solved as one batch
    (:func:`~underact.equilibrium.solve_equilibria`,
    :func:`~underact.analysis.judge.judge_batch`); the visiting order and the parents are those
    of a node-by-node breadth-first search.
    """
    if not step > 0:
        raise InvalidArgumentError(f"--step {step:g} m: must be > 0")
    _check_friction(max_friction)
    lo_k = int(np.ceil(alpha_range[0] / step - 1e-9))
    hi_k = int(np.floor(alpha_range[1] / step + 1e-9))
    if lo_k > 0 or hi_k < 0:
        raise InvalidArgumentError(
            f"--alpha-range {alpha_range[0]:g},{alpha_range[1]:g} m must contain 0 "
            "(the initial grasp)"
        )
    n_t = len(grasp.tendons)
    alpha0 = np.asarray(root.problem.alpha, dtype=float)
    settings = settings or root.settings
    started = time.perf_counter()
    table = _NodeTable(grasp)
    origin = (0,) * n_t
    seen = {origin}
    first = judge(root, max_friction=max_friction)
    table.add(origin, -1, first)
    # Level by level: the stable nodes of one level queue the next, which is solved as one
    # batch. Visiting order and parents are those of a node-by-node breadth-first search.
    frontier: list[tuple[tuple[int, ...], int, FloatArray, FloatArray | None]] = []
    if first.reason == "":
        frontier.append((origin, 0, root.q, first.dq_dalpha))
    # (q, ∂q/∂α, body pairs held) of the stable nodes of the level before the frontier, for
    # the predictor
    previous: dict[tuple[int, ...], tuple[FloatArray, FloatArray, tuple[int, ...]]] = {}
    complete = True  # until a node the search would visit is left out for max_nodes
    # the body pairs each frontier node holds, their forces [N] and ∂f/∂α [N/m]
    held_at: dict[int, tuple[tuple[int, ...], FloatArray, FloatArray | None]] = {
        0: (root.problem.bodies, root.body_forces, first.dforce_dalpha)
    }
    # (S, J) of the KKT system (10) of the frontier nodes that hold body contacts
    kkt_at: dict[int, tuple[FloatArray, FloatArray]] = {}
    if root.problem.bodies and root.kkt is not None:
        kkt_at[0] = (root.kkt.pseudo_stiffness, root.kkt.jacobian)
    while frontier:
        cells: list[tuple[int, ...]] = []
        parents: list[int] = []
        which: list[tuple[int, int, int]] = []  # (frontier entry, tendon, sign) per candidate
        behind: list[tuple[FloatArray, FloatArray, tuple[int, ...]] | None] = []
        for f, (cell, k, _, _) in enumerate(frontier):
            for i in range(n_t):
                for sign in (1, -1):
                    n = list(cell)
                    n[i] += sign
                    nb = tuple(n)
                    if nb in seen or not lo_k <= nb[i] <= hi_k:
                        continue
                    if len(table) + len(cells) >= max_nodes:
                        complete = False
                        continue
                    seen.add(nb)
                    cells.append(nb)
                    parents.append(k)
                    which.append((f, i, sign))
                    n[i] -= 2 * sign
                    behind.append(previous.get(tuple(n)))
        if not cells:
            break
        # a parent's body contacts still pushing at the child, held from the start
        starts = [
            _lasting(held_at[k], i, sign * step) if held_at[k][0] else None
            for k, (_, i, sign) in zip(parents, which, strict=True)
        ]
        # the cubic only through nodes on one piece of the map: the node behind, the parent
        # and the child's start holding the same body contacts (across a contact that begins
        # or ends, q(α) has a kink and the cubic extrapolates it)
        smooth = [
            b if b is not None and b[2] == held_at[k][0] == (start or ()) else None
            for b, k, start in zip(behind, parents, starts, strict=True)
        ]
        # a child that starts without a contact its parent holds: along the parent's tangent
        # to where the contact's force vanishes, then along the tangent without it
        moves = [
            _released_move(grasp, held_at[k], kkt_at.get(k), start, frontier[f][3], i, sign * step)
            for k, start, (f, i, sign) in zip(parents, starts, which, strict=True)
        ]
        guesses = _predict(
            grasp, frontier, which, [None if b is None else b[:2] for b in smooth], step, moves
        )
        problems = [
            build_equilibrium(
                grasp,
                alpha0 + step * np.array(nb),
                guess=guess,
                wrench=root.problem.wrench,
                settings=settings,
            )
            for nb, guess in zip(cells, guesses, strict=True)
        ]
        # each child continues from its parent: with friction its contacts are set where the
        # parent holds them (they roll from there without slipping), and a pair its guess is
        # already through is met on the way from the parent
        origins = [frontier[f][2] for f, _, _ in which]
        if observe is not None:
            observe(problems)
        solved = (
            solve_equilibria(problems, body_starts=starts, body_origins=origins, guess_depth=np.inf)
            if grasp.bodies is not None
            else solve_equilibria(problems)
        )
        nodes = judge_batch(solved, max_friction=max_friction)
        previous = {c: (q, t, held_at[k][0]) for c, k, q, t in frontier if t is not None}
        frontier = []
        first_index = table.add_level(cells, parents, nodes)
        for index, (nb, node) in enumerate(zip(cells, nodes, strict=True), start=first_index):
            if node.reason == "":
                frontier.append((nb, index, node.equilibrium.q, node.dq_dalpha))
                held_at[index] = (
                    node.equilibrium.problem.bodies,
                    node.equilibrium.body_forces,
                    node.dforce_dalpha,
                )
                kkt = node.equilibrium.kkt
                if node.equilibrium.problem.bodies and kkt is not None:
                    kkt_at[index] = (kkt.pseudo_stiffness, kkt.jacobian)
        if progress is not None:
            progress(len(table), len(frontier))
    seconds = time.perf_counter() - started
    info = {
        "hand": grasp.hand.description.name,
        "hand_file": str(grasp.hand.description.urdf_path),
        "annotations_file": str(grasp.hand.description.annotation_path or ""),
        "object": {"kind": grasp.obj.kind, "radius": grasp.obj.radius, "length": grasp.obj.length},
        "contacts": [{"pad": c.pad.name, "type": c.name} for c in grasp.contacts],
        "bodies": grasp.body_mode,
        "motion": grasp.hand.motion,
        "mimic": grasp.hand.description.mimic,
        "coordinates": grasp.labels,
        "nq": grasp.nq,
        "contact_rows": grasp.n_contact_rows,
        "tendons": [t.label for t in grasp.tendons],
        "settings": {
            "step": step,
            "max_friction": max_friction,
            "alpha_range": list(alpha_range),
            "max_nodes": max_nodes,
            "solver": settings.__dict__,
        },
        "complete": complete,
        "versions": package_versions(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "seconds": seconds,
        # per tendon, in tendon order: an angle input (fixed tendon, synergy) is in rad and
        # its tension a torque
        "units": {
            "alpha": ["m" if t.unit() == "length" else "rad" for t in grasp.tendons],
            "q": "SI (m, rad)",
            "mu": ["N" if t.unit() == "length" else "N·m" for t in grasp.tendons],
            "lam": "N",
        },
        **(meta or {}),
    }
    reachable = table.to_map(info, alpha0, step)
    reachable.hand_text = HandText.of(grasp.hand.description)
    return reachable


class _NodeTable:
    """The visited nodes, stored as rows of preallocated arrays that double when full (no
    solver objects are kept: a 100,000-node map is its numbers)."""

    def __init__(self, grasp: Grasp) -> None:
        self.grasp = grasp
        self.size = 0
        n_t, m_c = len(grasp.tendons), grasp.n_contact_rows
        # one row per node: grid, parent | q, lam, mu, friction, margin, min_normal, clearance
        self._ints = np.zeros((64, n_t + 1), dtype=np.int64)
        self.held: list[int] = []  # body contacts held per node
        self._floats = np.zeros((64, grasp.nq + m_c + n_t + 4))
        self.reason: list[str] = []

    def __len__(self) -> int:
        return self.size

    def add(self, cell: tuple[int, ...], parent: int, node: NodeResult) -> int:
        """Store one node; returns its index."""
        return self.add_level([cell], [parent], [node])

    def add_level(
        self, cells: Sequence[tuple[int, ...]], parents: Sequence[int], nodes: Sequence[NodeResult]
    ) -> int:
        """Store the nodes of a level (``cells[j]``, its parent's index, its result) as rows
        ``k, k + 1, …``; returns ``k``."""
        k, n = self.size, len(nodes)
        while k + n > len(self._ints):
            self._ints = np.concatenate([self._ints, np.zeros_like(self._ints)])
            self._floats = np.concatenate([self._floats, np.zeros_like(self._floats)])
        if not n:
            return k
        g = self.grasp
        self._ints[k : k + n, :-1] = cells
        self._ints[k : k + n, -1] = parents
        rows = self._floats[k : k + n]
        nq, m_c = g.nq, g.n_contact_rows
        converged = [j for j, node in enumerate(nodes) if node.equilibrium.converged]
        rows[:, :-4] = np.nan  # (the nodes not converged keep no numbers)
        if converged:
            eqs = [nodes[j].equilibrium for j in converged]
            rows[converged, :nq] = [eq.q for eq in eqs]
            rows[converged, nq : nq + m_c] = [eq.lam for eq in eqs]
            rows[converged, nq + m_c : -4] = [eq.mu for eq in eqs]
        rows[:, -4:] = [
            (node.friction, node.margin, node.min_normal, node.clearance) for node in nodes
        ]
        self.reason.extend(node.reason for node in nodes)
        self.held.extend(node.body_contacts for node in nodes)
        self.size += n
        return k

    def to_map(self, meta: dict[str, Any], alpha0: FloatArray, step: float) -> ReachableMap:
        n, g = self.size, self.grasp
        nq, m_c = g.nq, g.n_contact_rows
        ints, floats = self._ints[:n], self._floats[:n]
        return ReachableMap(
            meta=meta,
            alpha0=alpha0,
            step=step,
            grid=ints[:, :-1].copy(),
            q=floats[:, :nq].copy(),
            lam=floats[:, nq : nq + m_c].copy(),
            mu=floats[:, nq + m_c : -4].copy(),
            friction=floats[:, -4].copy(),
            margin=floats[:, -3].copy(),
            min_normal=floats[:, -2].copy(),
            parent=ints[:, -1].copy(),
            reason=np.array(self.reason, dtype="U32"),
            clearance=floats[:, -1].copy(),
            body_contacts=np.array(self.held, dtype=np.int64),
        )


@dataclass
class Trajectory:
    """The grasp along an actuator path.

    Attributes:
        alpha: Tendon inputs at each sample [m], ``(K, n_tendons)``.
        q: Equilibria, ``(K, nq)``.
        friction: Friction cost at each sample.
        segment: Which path segment each sample lies on.
        lost: Why the grasp was lost at the sample after the last one (``""`` if the path was
            followed to its end).
        lost_at: Tendon inputs where it was lost [m] (``None`` if not lost).
        body_events: Where a body contact begins or ends along the path: ``(sample, "begins"
            or "ends", pair label)``, the sample the first with (or without) it.
    """

    alpha: FloatArray
    q: FloatArray
    friction: FloatArray
    segment: NDArray[np.int64]
    lost: str = ""
    lost_at: FloatArray | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    body_events: list[tuple[int, str, str]] = field(default_factory=list)

    def object_pose(self) -> FloatArray:
        """Object pose along the path."""
        nq_obj = 3 if self.meta.get("motion", "planar") == "planar" else 7
        return self.q[:, -nq_obj:]


def _with_mm(value: str) -> str:
    """A bare number in a ``--path`` means millimetres."""
    try:
        float(value)
    except ValueError:
        return value
    return value + "mm"


def parse_path(text: str, n_tendons: int) -> FloatArray:
    """``"0,0; 2,-2; 4,4"`` (mm unless suffixed) → waypoints [m], ``(W, n_tendons)``."""
    from underact.units import parse_quantity

    points = []
    for k, item in enumerate(text.split(";")):
        values = [v.strip() for v in item.split(",")]
        if len(values) != n_tendons or not all(values):
            raise InvalidArgumentError(
                f"--path {text!r}: waypoint {k + 1} ({item.strip()!r}) needs {n_tendons} "
                "comma-separated tendon offsets"
            )
        points.append([parse_quantity(_with_mm(v), "length", what="--path") for v in values])
    return np.array(points, dtype=float)


#: Most continuation steps :func:`follow` takes unless told (a step of 1e-6 mm would take hours).
MAX_FOLLOW_STEPS = 100_000


def path_steps(waypoints: FloatArray, step: float) -> list[int]:
    """Continuation steps of each segment of a path at most ``step`` [m] long per input."""
    return [
        max(1, int(np.ceil(np.max(np.abs(b - a)) / step - 1e-9)))
        for a, b in itertools.pairwise(waypoints)
    ]


def follow(
    grasp: Grasp,
    root: Equilibrium,
    waypoints: Sequence[Sequence[float]] | FloatArray,
    *,
    step: float = 0.0001,
    max_friction: float | None = None,
    settings: SolverSettings | None = None,
    max_steps: int = MAX_FOLLOW_STEPS,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Drive the tendons through ``waypoints`` (offsets from the root's inputs [m]) by
    continuation in steps of at most ``step`` [m]; stop where the grasp is lost (:func:`judge`).

    ``progress(done, total)`` is called after each step. A path that would need more than
    ``max_steps`` steps is refused before any is taken.

    Raises:
        InvalidArgumentError: ``step`` not positive, waypoints of the wrong shape or not
            finite, or more than ``max_steps`` steps needed (the message says how many).
    """
    _check_friction(max_friction)
    if not step > 0:
        raise InvalidArgumentError(f"step {step:g} m: must be > 0", parameter="step")
    points = np.asarray(waypoints, dtype=float)
    n_t = len(grasp.tendons)
    if points.ndim != 2 or points.shape[1] != n_t or not np.all(np.isfinite(points)):
        raise InvalidArgumentError(
            f"waypoints: need {n_t} finite tendon offsets each", parameter="waypoints"
        )
    if not np.allclose(points[0], 0.0):
        points = np.vstack([np.zeros(n_t), points])
    counts = path_steps(points, step)
    total = sum(counts)
    if total > max_steps:
        raise InvalidArgumentError(
            f"step {step:g} m: the path would take {total:,} continuation steps; at most "
            f"{max_steps:,} are taken: use a step of at least "
            f"{max(np.abs(np.diff(points, axis=0)).max(axis=1).sum() / max_steps, step):.3g} m",
            parameter="step",
        )
    alpha0 = np.asarray(root.problem.alpha, dtype=float)
    alphas, qs, fs, segs = [alpha0.copy()], [root.q.copy()], [judge(root).friction], [0]
    q = root.q
    lost, lost_at = "", None
    done = 0
    held, events = set(root.problem.bodies), []
    pairs = grasp.bodies.pairs if grasp.bodies is not None else []
    for s, n in enumerate(counts):
        a, b = points[s], points[s + 1]
        for k in range(1, n + 1):
            target = alpha0 + a + (b - a) * k / n
            problem = build_equilibrium(
                grasp,
                target,
                guess=q,
                wrench=root.problem.wrench,
                settings=settings or root.settings,
            )
            node = judge(solve_equilibrium(problem), max_friction=max_friction)
            if node.reason:
                lost, lost_at = node.reason, target
                break
            q = node.equilibrium.q
            now = set(node.equilibrium.problem.bodies)
            events += [(len(alphas), "begins", pairs[k].label) for k in sorted(now - held)]
            events += [(len(alphas), "ends", pairs[k].label) for k in sorted(held - now)]
            held = now
            alphas.append(target)
            qs.append(q.copy())
            fs.append(node.friction)
            segs.append(s)
            done += 1
            if progress is not None:
                progress(done, total)
        if lost:
            break
    return Trajectory(
        np.array(alphas),
        np.array(qs),
        np.array(fs),
        np.array(segs, dtype=np.int64),
        lost,
        lost_at,
        {"motion": grasp.hand.motion, "tendons": [t.label for t in grasp.tendons]},
        events,
    )
