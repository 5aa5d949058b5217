"""How many SQP batches and group-iterations a body map spends, with its speed.

A group-iteration is one iteration of one SQP batch (its cost is about that of the numpy calls
of one iteration, whatever the batch's size): their sum over the map's SQP batches (each
counted by its slowest row) is what the map pays for its body contacts' rounds and groups. The
maps are `bench.py`'s `bodies_map(0.00025)` ones:

- ``pinch``: ihy-pinch, 20 mm cylinder, rolling, 1.5 mm squeeze, ±20 mm;
- ``tripod``: ihy-tripod, 40 mm sphere, point contacts, 1 mm squeeze, ±2 mm.

It reports nodes, stable nodes, the best wall time of ``--repeat`` uncounted maps and stable
nodes per second, then (one counted map: it wraps the solver's private functions to count and
changes no result) the SQP batches, active-set rounds, levels, group-iterations and
row-iterations (each problem's iterations, summed over every problem the SQP solved), the
critical path (the most iterations along one chain of parents: each node's iterations summed
over its rounds, plus its parent's chain — a node's guess needs its parent's equilibrium, so no
order of solving the map takes fewer group-iterations than this), and, with ``--per-level``,
each level's batches. ``--save FILE.npz`` writes the map's ``q``,
``stable``, ``grid`` and ``body_contacts`` to compare maps node for node (``--compare
FILE.npz`` prints the largest difference of ``q`` over the nodes of both).

    .venv/bin/python benchmarks/level_iterations.py [--map pinch|tripod] [--bodies friction]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import underact
import underact.equilibrium.sqp as sqp
import underact.manifold as manifold
from underact.grasping import initial_grasp

MAPS = {
    "pinch": ("ihy-pinch", "cylinder:diameter=20mm", "rolling", 0.0015, (-0.02, 0.02)),
    "tripod": ("ihy-tripod", "sphere:diameter=40mm", "point", 0.001, (-0.002, 0.002)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", choices=sorted(MAPS), default="pinch")
    parser.add_argument("--bodies", choices=("contact", "friction", "ignore"), default="contact")
    parser.add_argument("--repeat", type=int, default=3, help="uncounted maps timed (best)")
    parser.add_argument("--per-level", action="store_true")
    parser.add_argument("--save", help="write q, stable, grid, body_contacts to this .npz")
    parser.add_argument("--compare", help="a .npz of --save to compare node for node")
    args = parser.parse_args()
    hand_name, shape, contact, squeeze, alpha_range = MAPS[args.map]
    hand = underact.load_hand(hand_name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact, bodies=args.bodies)
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium

    def run() -> Any:
        return manifold.map_manifold(grasp, root, step=0.00025, alpha_range=alpha_range)

    run()  # warm-up: collision geometry, caches
    best = float("inf")
    for _ in range(args.repeat):
        t = time.perf_counter()
        reach = run()
        best = min(best, time.perf_counter() - t)

    levels: list[list[int]] = []
    rounds: list[int] = []
    row_iterations = [0]
    node_iterations: dict[bytes, int] = {}  # per node (its inputs α), over its rounds
    current: list[int] | None = None
    solve, batches, equilibria = sqp._solve, sqp.solve_batches, manifold.solve_equilibria

    def counted_solve(problems: Sequence[Any], *, single: bool) -> Any:
        out = solve(problems, single=single)
        if current is not None:
            current.append(max(r.iterations for r in out))
            row_iterations[0] += sum(r.iterations for r in out)
            for p, r in zip(problems, out, strict=True):
                key = np.asarray(p.alpha, dtype=float).tobytes()
                node_iterations[key] = node_iterations.get(key, 0) + r.iterations
        return out

    def counted_batches(problems: Sequence[Any]) -> Any:
        out = batches(problems)
        rounds.append(max(r.iterations for r in out))
        return out

    def counted_level(problems: Sequence[Any], **kwargs: Any) -> Any:
        nonlocal current
        current = []
        out = equilibria(problems, **kwargs)
        levels.append(current)
        current = None
        return out

    sqp._solve = counted_solve  # type: ignore[assignment]
    sqp.solve_batches = counted_batches
    manifold.solve_equilibria = counted_level  # type: ignore[assignment]
    try:
        counted = run()
    finally:
        sqp._solve, sqp.solve_batches, manifold.solve_equilibria = solve, batches, equilibria
    same = counted.q.shape == reach.q.shape and np.array_equal(counted.q, reach.q, equal_nan=True)
    assert same, "the counted map differs from the timed one"
    nodes, stable = reach.grid.shape[0], int(reach.stable.sum())
    print(
        f"{args.map} body map ({args.bodies}): {nodes} nodes, {stable} stable, "
        f"{int(np.sum(reach.stable & (reach.body_contacts > 0)))} stable with body contacts; "
        f"{best:.3f} s (best of {args.repeat}) = {stable / best:.0f} stable nodes/s"
    )
    print(
        f"{sum(len(v) for v in levels)} SQP batches in {len(rounds)} active-set rounds over "
        f"{len(levels)} levels: {sum(sum(v) for v in levels)} group-iterations, "
        f"{row_iterations[0]} row-iterations (Σ over every problem solved of its iterations)"
    )
    chain = np.zeros(nodes)
    for k in range(1, nodes):  # parents come before their children
        key = np.asarray(counted.alpha[k], dtype=float).tobytes()
        chain[k] = node_iterations.get(key, 0) + chain[counted.parent[k]]
    print(
        f"critical path: {int(chain.max(initial=0))} iterations along the longest chain of "
        "parents (no schedule of these solves takes fewer group-iterations)"
    )
    if args.per_level:
        for level in levels:
            print(f"  {level}")
    if args.save:
        np.savez(
            args.save,
            q=reach.q,
            stable=reach.stable,
            grid=reach.grid,
            body_contacts=reach.body_contacts,
        )
    if args.compare:
        other = np.load(args.compare)
        mine = {tuple(g): k for k, g in enumerate(reach.grid.tolist())}
        theirs = {tuple(g): k for k, g in enumerate(other["grid"].tolist())}
        both = sorted(set(mine) & set(theirs))
        a = np.array([mine[g] for g in both], dtype=int)
        b = np.array([theirs[g] for g in both], dtype=int)
        here, there = reach.q[a], other["q"][b]
        nan = np.isnan(here) | np.isnan(there)
        dq = np.abs(np.where(nan, 0.0, here - there)).max(initial=0.0)
        nan_differs = int(np.sum(np.any(np.isnan(here) != np.isnan(there), axis=-1)))
        print(
            f"against {args.compare}: {len(both)} nodes in both ({len(mine)} here, "
            f"{len(theirs)} there); largest |Δq| {dq:.2e} (NaN at different nodes: "
            f"{nan_differs}); stable differs at "
            f"{int(np.sum(reach.stable[a] != other['stable'][b]))}, body contacts at "
            f"{int(np.sum(reach.body_contacts[a] != other['body_contacts'][b]))}"
        )


if __name__ == "__main__":
    main()
