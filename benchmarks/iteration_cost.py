"""What one SQP iteration costs, fixed and per row: the floor under a map's speed.

Solves batches of ``N`` problems of ``bench.py``'s pinch grasp (ihy-pinch, 20 mm cylinder,
rolling, 1.5 mm squeeze; each problem's inputs moved by a few µm from the initial grasp, so
that none holds a body contact and every one converges in 2–3 iterations) for ``N`` = 1, 5,
20 and 80, with the pads alone (``bodies="ignore"``) and with body contacts (``"contact"``:
the clearance of every pair is checked, none is held). For each it prints the best of
``--repeat`` timings and the cost per group-iteration (the batch's time over its iterations),
then the line ``a + b·N`` through the N = 1 and N = 80 points: ``a`` [ms] the fixed cost of
an iteration whatever its rows, ``b`` [ms] the cost of each row in it.

A map spends at least ``a`` per iteration along its critical path
(``benchmarks/level_iterations.py`` prints it) and ``b`` per row-iteration, before its body
rows, judging and distance queries (benchmarks/README.md, "The floor under the body map").

    .venv/bin/python benchmarks/iteration_cost.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import underact
from underact.equilibrium import build_equilibrium, solve_equilibria
from underact.grasping import initial_grasp

SIZES = (1, 5, 20, 80)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timings per batch (best kept)")
    args = parser.parse_args()
    hand = underact.load_hand("ihy-pinch")
    shape = underact.parse_object("cylinder:diameter=20mm")
    for mode in ("ignore", "contact"):
        grasp = underact.Grasp(hand, shape, "rolling", bodies=mode)
        root = initial_grasp(grasp, squeeze=0.0015).equilibrium
        rng = np.random.default_rng(0)
        per_iteration: dict[int, float] = {}
        for n in SIZES:
            problems = [
                build_equilibrium(
                    grasp,
                    root.problem.alpha + rng.normal(0.0, 2e-5, len(grasp.tendons)),
                    guess=root.q,
                    wrench=root.problem.wrench,
                    settings=root.settings,
                )
                for _ in range(n)
            ]
            out = solve_equilibria(problems)  # warm-up
            best = float("inf")
            for _ in range(args.repeat):
                t = time.perf_counter()
                out = solve_equilibria(problems)
                best = min(best, time.perf_counter() - t)
            assert all(r.converged and not r.problem.bodies for r in out)
            iterations = max(r.iterations for r in out)
            per_iteration[n] = best / iterations
            print(
                f"bodies={mode} N={n:3d}: {best * 1e3:6.2f} ms, {iterations} iterations "
                f"(mean {np.mean([r.iterations for r in out]):.2f}), "
                f"{per_iteration[n] * 1e3:.2f} ms per group-iteration"
            )
        b = (per_iteration[SIZES[-1]] - per_iteration[SIZES[0]]) / (SIZES[-1] - SIZES[0])
        a = per_iteration[SIZES[0]] - b * SIZES[0]
        print(
            f"bodies={mode}: an iteration costs {a * 1e3:.2f} ms + {b * 1e3:.3f} ms per row "
            "(the line through N = 1 and N = 80)"
        )


if __name__ == "__main__":
    main()
