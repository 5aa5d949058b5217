"""Where a map's SQP iterations go, node by node (instrumentation only: no product code changed).

    python benchmarks/map_iterations.py [pinch|tripod] [--bodies contact|friction|ignore]
        [--step 0.00025] [--time N] [--levels] [--nodes] [--trace N] [--save FILE.npz]
        [--compare FILE.npz]

The map is the bench's (benchmarks/bench.py ``bodies_map``): ``pinch`` is ihy-pinch, 20 mm
cylinder, rolling, 1.5 mm squeeze, ±20 mm; ``tripod`` is ihy-tripod, 40 mm sphere, point
contacts, 1 mm squeeze, ±2 mm. It wraps ``sqp._solve`` (one SQP batch), ``sqp.solve_batches``
(one active-set round), ``sqp.sqp_steps`` (the QP steps) and ``sqp._line_search`` and prints:

- with ``--time N``: the best wall time of N maps without the instrumentation, stable nodes/s;
- nodes, stable nodes, wall time [s] (instrumented: the wrappers cost 30–100 %);
- active-set rounds, SQP batches ("groups"), Σ group-iterations (each batch costs its
  slowest row's iterations), Σ over rounds of the round's slowest row (one batch per round);
- the histogram of per-node iterations (summed over the node's rounds);
- with ``--levels``, per level: nodes, its groups (round:size:iterations:pairs held), the
  group-iterations and the slowest node;
- with ``--nodes``, per node: level, reason, iterations, rounds, pairs held at the start and
  the end, the predictor's kind (cubic, linear, parent), and the distance of the solution
  from the guess, from the linear predictor's guess and from the parent;
- with ``--trace N``: the N slowest nodes' iterations — ``|d|∞`` [rad, m] and its coordinate,
  the line search's first fraction (< 1: cut by ``max_step``) and the accepted one
  (backtracked where smaller), the box limits the QP step holds (coordinate labels), the least
  eigenvalue of the reduced Hessian (``λ_Z``, before the curvature floor), the pairs held; and
  the guess's distance to the node's solution ``|q* ⊖ guess|∞`` and its coordinate;
- with ``--save FILE``: each node's cell, iterations and solution (``q``), to compare two maps
  node by node (``--compare FILE`` prints the largest ``|Δq|∞`` over the nodes both converged).
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from typing import Any

import numpy as np

import underact
import underact.equilibrium.sqp as sqp
import underact.manifold as manifold
from underact.equilibrium.kkt import null_space
from underact.grasping import initial_grasp
from underact.manifold import map_manifold

_WORK = {
    "pinch": ("ihy-pinch", "cylinder:diameter=20mm", "rolling", 0.0015, (-0.02, 0.02)),
    "tripod": ("ihy-tripod", "sphere:diameter=40mm", "point", 0.001, (-0.002, 0.002)),
}


class Recorder:
    """Wraps the SQP's pieces and keeps, per SQP batch, per row, per iteration, what it did."""

    def __init__(self, curvature: bool = False) -> None:
        self.curvature = curvature  # the reduced Hessian's least eigenvalue per step (slow)
        self.groups: list[dict[str, Any]] = []
        self.round = 0
        self.batch: dict[str, Any] | None = None
        self.last_steps: Any = None
        self.level = 0
        self.orig = (sqp._solve, sqp.solve_batches, sqp.sqp_steps, sqp._line_search)
        self.predicted: dict[tuple[int, ...], dict[str, Any]] = {}  # by cell
        self.radius: Any = None

    def install(self) -> None:
        solve, batches, steps, search = self.orig

        def wrapped_solve(problems: Any, *, single: bool) -> Any:
            group = {
                "round": self.round,
                "level": self.level,
                "problems": list(problems),
                "trace": [[] for _ in problems],
            }
            self.batch = group
            t = time.perf_counter()
            out = solve(problems, single=single)
            group["seconds"] = time.perf_counter() - t
            group["results"] = out
            self.groups.append(group)
            self.batch = None
            return out

        def wrapped_batches(problems: Any) -> Any:
            self.round += 1
            return batches(problems)

        def wrapped_steps(
            H: Any, g: Any, J: Any, c: Any, lo: Any, hi: Any, s: Any, **kw: Any
        ) -> Any:
            out = steps(H, g, J, c, lo, hi, s, **kw)
            least = np.full(len(H), np.nan)
            basis, rank = null_space(J) if self.curvature else (None, None)
            for b in range(len(H) if self.curvature else 0):
                Z = basis[b][:, int(rank[b]) :]
                if Z.shape[1]:
                    least[b] = float(np.linalg.eigvalsh(Z.T @ (0.5 * (H[b] + H[b].T)) @ Z)[0])
            self.last_steps = (out, lo, hi, least)
            return out

        def wrapped_search(ev: Any, q: Any, rows: Any, d: Any, *args: Any) -> Any:
            out = search(ev, q, rows, d, *args)
            accepted, _, t, _, _, _ = out
            longest = np.abs(d).max(axis=-1, initial=0.0)
            # the step limit the line search began with
            radius = ev.problem.settings.max_step if self.radius is None else self.radius
            t0 = np.where(longest > radius, radius / np.maximum(longest, 1e-300), 1.0)
            steps_out, lo, _, least = self.last_steps
            solved = np.flatnonzero(steps_out.solved)
            labels = ev.grasp.labels
            free = ev.problem.free
            if self.batch is not None and len(solved) == len(rows):
                for j, r in enumerate(rows.tolist()):
                    k = solved[j]
                    held_lim = [
                        ("-" if steps_out.d[k, i] <= lo[k, i] + 1e-12 else "+") + labels[free[i]]
                        for i in np.flatnonzero(np.abs(steps_out.z[k]) > 0).tolist()
                    ]
                    self.batch["trace"][r].append(
                        {
                            "d": float(longest[j]),
                            "d_at": labels[int(np.argmax(np.abs(d[j])))],
                            "t0": float(t0[j]),
                            "t": float(t[j]),
                            "ok": bool(accepted[j]),
                            "limits": held_lim,
                            "lam_z": float(least[k]),
                        }
                    )
            return out

        if hasattr(sqp, "_StepLimit"):  # (absent before the step limit: max_step)
            radius_of = sqp._StepLimit.radius

            def wrapped_radius(limit: Any, rows: Any, d: Any) -> Any:
                self.radius = radius_of(limit, rows, d)
                return self.radius

            sqp._StepLimit.radius = wrapped_radius  # type: ignore[method-assign]
        predict = manifold._predict

        def wrapped_predict(
            grasp: Any, frontier: Any, which: Any, behind: Any, step: float, *more: Any
        ) -> Any:
            out = predict(grasp, frontier, which, behind, step, *more)
            linear = predict(grasp, frontier, which, [None] * len(which), step)
            for n, (f, i, sign) in enumerate(which):
                cell = list(frontier[f][0])
                cell[i] += sign
                self.predicted[tuple(cell)] = {
                    "parent": frontier[f][0],
                    "q_parent": frontier[f][2],
                    "tangent": frontier[f][3] is not None,
                    "cubic": behind[n] is not None,
                    "guess": out[n],
                    "linear": linear[n],
                    "at_parent": bool(np.array_equal(out[n], frontier[f][2])),
                }
            return out

        manifold._predict = wrapped_predict  # type: ignore[assignment]
        sqp._solve = wrapped_solve  # type: ignore[assignment]
        sqp.solve_batches = wrapped_batches  # type: ignore[assignment]
        sqp.sqp_steps = wrapped_steps  # type: ignore[assignment]
        sqp._line_search = wrapped_search  # type: ignore[assignment]


def timed(work: str, bodies: str, step: float, repeat: int) -> tuple[int, int, float]:
    """Nodes, stable nodes and the best wall time [s] of ``repeat`` maps, not instrumented."""
    hand_name, shape, contact, squeeze, alpha_range = _WORK[work]
    hand = underact.load_hand(hand_name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact, bodies=bodies)
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    best, reach = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        reach = map_manifold(grasp, root, step=step, alpha_range=alpha_range)
        best = min(best, time.perf_counter() - t)
    assert reach is not None
    return reach.grid.shape[0], int(reach.stable.sum()), best


def run(
    work: str, bodies: str, step: float, curvature: bool = False
) -> tuple[Any, Recorder, float, Any]:
    hand_name, shape, contact, squeeze, alpha_range = _WORK[work]
    hand = underact.load_hand(hand_name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact, bodies=bodies)
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    rec = Recorder(curvature)
    rec.install()
    rec.round = 0
    rec.groups.clear()

    def progress(_visited: int, _queued: int) -> None:
        rec.level += 1

    rec.level = 1
    t = time.perf_counter()
    reach = map_manifold(grasp, root, step=step, alpha_range=alpha_range, progress=progress)
    seconds = time.perf_counter() - t
    return reach, rec, seconds, grasp


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("work", nargs="?", default="pinch", choices=sorted(_WORK))
    ap.add_argument("--bodies", default=os.environ.get("BODIES", "contact"))
    ap.add_argument("--step", type=float, default=0.00025)
    ap.add_argument("--trace", type=int, default=0)
    ap.add_argument("--levels", action="store_true")
    ap.add_argument("--nodes", action="store_true")
    ap.add_argument("--save", default="")
    ap.add_argument("--compare", default="")
    ap.add_argument("--time", type=int, default=0, help="best of N maps, not instrumented")
    a = ap.parse_args()
    if a.time:
        n, stable, best = timed(a.work, a.bodies, a.step, a.time)
        print(
            f"{a.work} bodies={a.bodies}: {n} nodes, {stable} stable, best of {a.time}: "
            f"{best:.3f} s = {stable / best:.0f} stable nodes/s, {n / best:.0f} nodes/s"
        )
    reach, rec, seconds, grasp = run(a.work, a.bodies, a.step, curvature=a.trace > 0)
    stable = int(reach.stable.sum())
    print(
        f"{a.work} bodies={a.bodies} step={a.step * 1e3:g} mm: nodes {reach.grid.shape[0]}, "
        f"stable {stable}, {seconds:.2f} s (instrumented), {stable / seconds:.0f} stable nodes/s"
    )
    groups = rec.groups
    rounds = collections.defaultdict(list)
    for gr in groups:
        rounds[gr["round"]].append(gr)
    its = [max((r.iterations for r in gr["results"]), default=0) for gr in groups]
    per_round = sum(
        max(max(r.iterations for r in gr["results"]) for gr in v) for v in rounds.values()
    )
    print(
        f"rounds {len(rounds)}, groups {len(groups)}, Σ group-iterations {sum(its)}, "
        f"Σ per round (one batch per round) {per_round}, "
        f"SQP time {sum(g['seconds'] for g in groups):.2f} s"
    )
    # what a batch costs: least squares of its time on its iterations and its rows' iterations
    row_its = [sum(r.iterations for r in gr["results"]) for gr in groups]
    A = np.array([[1.0, m, n] for m, n in zip(its, row_its, strict=True)])
    secs = np.array([gr["seconds"] for gr in groups])
    coef = np.linalg.lstsq(A, secs, rcond=None)[0]
    print(
        f"Σ row-iterations {sum(row_its)}; a batch's time ≈ {coef[0] * 1e3:.2f} ms + "
        f"{coef[1] * 1e3:.2f} ms × its iterations + {coef[2] * 1e3:.3f} ms × its rows' "
        "iterations (least squares over the batches, instrumented)"
    )
    # per node: sum of iterations over its rounds (by tendon inputs)
    alpha0, h = reach.alpha0, reach.step
    nodes: dict[tuple[int, ...], list[tuple[dict[str, Any], int]]] = collections.defaultdict(list)
    for gr in groups:
        for j, p in enumerate(gr["problems"]):
            cell = tuple(np.rint((np.asarray(p.alpha) - alpha0) / h).astype(int).tolist())
            nodes[cell].append((gr, j))
    total = {c: sum(g["results"][j].iterations for g, j in v) for c, v in nodes.items()}
    hist = collections.Counter(total.values())
    print("per-node iterations (summed over rounds): count")
    print("  " + ", ".join(f"{k}: {hist[k]}" for k in sorted(hist)))
    print(
        f"  mean {np.mean(list(total.values())):.2f}, nodes in > 1 round "
        f"{sum(len(v) > 1 for v in nodes.values())}"
    )
    index = {tuple(g.tolist()): k for k, g in enumerate(reach.grid)}
    if a.levels:
        levels = collections.defaultdict(list)
        for gr, it in zip(groups, its, strict=True):
            levels[gr["level"]].append((gr, it))
        print("level: nodes, groups (round:size:max-it:held), slowest node")
        for lv, v in sorted(levels.items()):
            cells = {
                tuple(np.rint((np.asarray(p.alpha) - alpha0) / h).astype(int).tolist())
                for gr, _ in v
                for p in gr["problems"]
            }
            slow = max(cells, key=lambda c: total[c])
            desc = " ".join(
                f"{gr['round']}:{len(gr['problems'])}:{it}:{len(gr['problems'][0].bodies)}"
                for gr, it in v
            )
            print(
                f"  {lv:3d}: {len(cells):3d} nodes, {sum(it for _, it in v):3d} it  [{desc}]  "
                f"slowest {slow} {total[slow]} it"
            )
    if a.nodes:
        labels = grasp.labels
        print(
            "cell level reason it rounds start->end guess(kind) |q*⊖guess| |q*⊖linear| "
            "|q*⊖parent| [rad or m, at]"
        )
        level_of = {}
        for gr in groups:
            for p in gr["problems"]:
                cell = tuple(np.rint((np.asarray(p.alpha) - alpha0) / h).astype(int).tolist())
                level_of.setdefault(cell, gr["level"])
        for cell in sorted(total, key=lambda c: (level_of[c], -total[c])):
            k = index.get(cell)
            first_p = nodes[cell][0][0]["problems"][nodes[cell][0][1]]
            last_r = nodes[cell][-1][0]["results"][nodes[cell][-1][1]]
            pr = rec.predicted.get(cell)
            if pr is None:
                continue

            def miss(q0: Any, q1: Any = last_r.q) -> str:
                dq = grasp.difference(q0, q1)
                i = int(np.argmax(np.abs(dq)))
                return f"{abs(dq[i]):.1e}@{labels[i]}"

            kind = "parent" if pr["at_parent"] else "cubic" if pr["cubic"] else "linear"
            print(
                f"{cell} {level_of[cell]} {reach.reason[k] or 'ok'} {total[cell]} "
                f"{len(nodes[cell])} {first_p.bodies}->{last_r.problem.bodies} {kind} "
                f"{miss(pr['guess'])} {miss(pr['linear'])} {miss(pr['q_parent'])}"
            )
    if a.trace:
        labels = grasp.labels
        for cell in sorted(total, key=lambda c: -total[c])[: a.trace]:
            k = index.get(cell)
            print(f"node {cell} (map index {k}, reason {reach.reason[k]!r}): {total[cell]} it")
            for gr, j in nodes[cell]:
                p, r = gr["problems"][j], gr["results"][j]
                miss = grasp.difference(p.guess, r.q)
                i = int(np.argmax(np.abs(miss)))
                print(
                    f"  round {gr['round']} level {gr['level']}, group of {len(gr['problems'])}, "
                    f"holds {p.bodies}, {r.iterations} it, {r.status.value}; "
                    f"|q*⊖guess|∞ {abs(miss[i]):.2e} at {labels[i]}"
                )
                for n, tr in enumerate(gr["trace"][j]):
                    print(
                        f"    {n:2d} |d| {tr['d']:.2e} {tr['d_at']:>10s} t0 {tr['t0']:.3f} "
                        f"t {tr['t']:.3g} λZ {tr['lam_z']:+.1e} lim {' '.join(tr['limits'])}"
                    )
    if a.save:
        it_arr = np.array([total.get(tuple(g.tolist()), -1) for g in reach.grid])
        np.savez(a.save, grid=reach.grid, q=reach.q, reason=reach.reason, iterations=it_arr)
    if a.compare:
        old = np.load(a.compare)
        old_index = {tuple(g.tolist()): k for k, g in enumerate(old["grid"])}
        diffs, missing, changed = [], [], []
        for k, g in enumerate(reach.grid):
            o = old_index.get(tuple(g.tolist()))
            if o is None:
                missing.append(tuple(g.tolist()))
                continue
            if str(old["reason"][o]) != str(reach.reason[k]):
                changed.append((tuple(g.tolist()), str(old["reason"][o]), str(reach.reason[k])))
            if np.all(np.isfinite(old["q"][o])) and np.all(np.isfinite(reach.q[k])):
                diffs.append((float(np.abs(old["q"][o] - reach.q[k]).max()), tuple(g.tolist())))
        diffs.sort(reverse=True)
        print(
            f"compare {a.compare}: {len(old['grid'])} nodes then, {reach.grid.shape[0]} now; "
            f"new cells {len(missing)}, reasons changed {len(changed)}; largest |Δq|∞ "
            f"{diffs[0] if diffs else None}; > 1e-8 at {sum(d > 1e-8 for d, _ in diffs)} nodes"
        )
        for c in changed[:20]:
            print("  reason", c)
        for d, c in diffs[:10]:
            if d > 1e-8:
                print(f"  |Δq|∞ {d:.2e} at {c}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
