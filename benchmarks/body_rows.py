"""What the body rows cost per batch of configurations, and inside a body map.

On the nodes of ``bench.py``'s body maps at a 1 mm step (``--map pinch``: ihy-pinch, 20 mm
cylinder, rolling, 1.5 mm squeeze, ±20 mm; ``--map tripod``: ihy-tripod, 40 mm sphere, point
contacts, 1 mm squeeze, ±2 mm), in batches of 5 configurations each holding one or two pairs
(the closest ones), it prints the best of 7 timings, in µs per batch, of:

- ``geometry``: ``BodyContacts.batch_geometry`` (hpp-fcl's distances of the pairs' groups and
  the features that touch, configuration by configuration);
- ``gaps``: ``batch_gaps`` on that geometry (the line search's);
- ``rows``: ``batch_rows`` on that geometry, order 2 (gaps, Jacobians, what the curvature reads);
- ``curvature``: ``batch_curvature`` of those rows;
- ``every pair``: ``BodyContacts.gaps`` of the 5 configurations (the active set's).

With ``--in-map`` it times instead the body functions inside the 0.25 mm map itself (best of
3 maps after a warm-up, each function's own best): ``_chosen`` (the geometry),
``_evaluate_rows``, ``_curvature_rows`` and ``gaps``. Run alternately against another
checkout with ``PYTHONPATH`` (from outside the worktree, so that its own ``underact`` is
not imported)::

    .venv/bin/python benchmarks/body_rows.py --map pinch [--in-map]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

import underact
import underact.bodies as bodies_module
from underact.grasping import initial_grasp
from underact.manifold import map_manifold

MAPS = {
    "pinch": ("ihy-pinch", "cylinder:diameter=20mm", "rolling", 0.0015, (-0.02, 0.02)),
    "tripod": ("ihy-tripod", "sphere:diameter=40mm", "point", 0.001, (-0.002, 0.002)),
}


def _best(fn: Callable[[], Any], repeat: int = 7) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def parts(grasp: Any, root: Any, alpha_range: tuple[float, float]) -> str:
    reach = map_manifold(grasp, root, step=0.001, alpha_range=alpha_range)
    Q = reach.q[~np.isnan(reach.q).any(axis=1)]
    bodies = grasp.bodies
    rng = np.random.default_rng(0)
    held = []
    for q_pin in grasp.to_pinocchio(Q):
        order = np.argsort(np.nan_to_num(bodies.gaps(q_pin), nan=1.0))
        held.append(tuple(sorted(int(k) for k in order[: int(rng.integers(1, 3))])))
    frames = bodies.frames_held(list(range(len(bodies.pairs))))
    batches = [
        (
            grasp.state(Q[s : s + 5], order=1, frames=frames),
            grasp.state(Q[s : s + 5], order=2, frames=frames),
            held[s : s + 5],
        )
        for s in range(0, len(Q) - 4, 5)
    ]
    geoms = [bodies.batch_geometry(one, h) for one, _, h in batches]
    rows = [bodies.batch_rows(two, h, g) for (_, two, h), g in zip(batches, geoms, strict=True)]
    nus = [rng.normal(size=r.gap.shape) for r in rows]
    q_pins = grasp.to_pinocchio(Q[: 5 * len(batches)])
    n = len(batches)
    times = {
        "geometry": _best(lambda: [bodies.batch_geometry(one, h) for one, _, h in batches]),
        "gaps": _best(
            lambda: [
                bodies.batch_gaps(one, h, g) for (one, _, h), g in zip(batches, geoms, strict=True)
            ]
        ),
        "rows": _best(
            lambda: [
                bodies.batch_rows(two, h, g) for (_, two, h), g in zip(batches, geoms, strict=True)
            ]
        ),
        "curvature": _best(
            lambda: [bodies.batch_curvature(r, nu) for r, nu in zip(rows, nus, strict=True)]
        ),
        "every pair": _best(lambda: [bodies.gaps(q) for q in q_pins]),
    }
    per_batch = ", ".join(f"{k} {v / n * 1e6:.0f}" for k, v in times.items())
    return f"{n} batches of 5 configurations; µs per batch: {per_batch}"


def in_map(grasp: Any, root: Any, alpha_range: tuple[float, float]) -> str:
    spent: Counter[str] = Counter()

    def timed(name: str, fn: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - t

        return wrapper

    contacts = bodies_module.BodyContacts
    saved = (
        contacts._chosen,
        contacts.gaps,
        bodies_module._evaluate_rows,
        bodies_module._curvature_rows,
    )
    contacts._chosen = timed("geometry (_chosen)", saved[0])  # type: ignore[method-assign]
    contacts.gaps = timed("every pair (gaps)", saved[1])  # type: ignore[method-assign]
    bodies_module._evaluate_rows = timed("_evaluate_rows", saved[2])
    bodies_module._curvature_rows = timed("_curvature_rows", saved[3])
    try:
        map_manifold(grasp, root, step=0.00025, alpha_range=alpha_range)
        best: dict[str, float] = {}
        total = float("inf")
        for _ in range(3):
            spent.clear()
            t = time.perf_counter()
            map_manifold(grasp, root, step=0.00025, alpha_range=alpha_range)
            total = min(total, time.perf_counter() - t)
            for k, v in spent.items():
                best[k] = min(best.get(k, float("inf")), v)
    finally:
        contacts._chosen, contacts.gaps = saved[0], saved[1]  # type: ignore[method-assign]
        bodies_module._evaluate_rows, bodies_module._curvature_rows = saved[2], saved[3]
    inside = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in best.items())
    return f"map {total * 1e3:.0f} ms (best of 3, timers on); inside it: {inside}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", choices=sorted(MAPS), default="pinch")
    parser.add_argument("--in-map", action="store_true", help="time the functions in the map")
    args = parser.parse_args()
    hand, shape, contact, squeeze, alpha_range = MAPS[args.map]
    grasp = underact.Grasp(
        underact.load_hand(hand), underact.parse_object(shape), contact, bodies="contact"
    )
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    run = in_map if args.in_map else parts
    print(f"{args.map}: {run(grasp, root, alpha_range)}")


if __name__ == "__main__":
    main()
