"""Speed of the equilibrium and the map, ours beside a SciPy SLSQP baseline, in one run.

    python benchmarks/bench.py [--quick]        (or: make bench)

The baseline is SciPy's SLSQP given the same energy, constraints, analytic gradients and
Jacobians, limits and the same warm starts (a fair baseline, not a strawman); for the spatial
object it works on the tangent ``δ`` of ``q = q₀ ⊕ δ`` with the exact chain rule
(``pin.dIntegrate``). Prints, per problem, the time per equilibrium of each, the ratio and the
largest difference between the two solutions; the map's nodes per second; the cold single
equilibrium with its report; a design sweep's designs per second on 1 and 2 workers; the
start-up of ``underact --help``; the memory of a
100,000-node map (a child process); and where one SQP iteration's time goes. Writes
``benchmarks/results.json``. Times are the best of several repeats (this machine's timings
vary by ±10 % from run to run).
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

import underact
from underact.analysis.sensitivity import analyse_sensitivity
from underact.analysis.stability import analyse_stability
from underact.equilibrium import (
    EquilibriumProblem,
    build_equilibrium,
    solve_equilibria,
    solve_equilibrium,
)
from underact.equilibrium.qp import sqp_steps
from underact.grasping import initial_grasp
from underact.manifold import judge_batch, map_manifold, package_versions

HERE = Path(__file__).resolve().parent


# ---------------------------------------------------------------------- the baseline
def slsqp(problem: EquilibriumProblem, guess: np.ndarray) -> tuple[np.ndarray, bool, int]:
    """Problem (20) by SLSQP on ``δ`` with ``q = guess ⊕ δ``: same functions, exact derivatives.

    Returns the configuration, whether SLSQP reports success, and its iterations.
    """
    g = problem.grasp
    lo, hi = g.limits()
    x0 = g.difference(g.initial_guess_zero(), guess)
    bounds = [
        (None if not np.isfinite(a) else a - b, None if not np.isfinite(c) else c - b)
        for a, c, b in zip(lo, hi, x0, strict=True)
    ]
    spatial = g.hand.motion == "spatial"
    obj = g.object_v
    # SLSQP stops when the objective changes by less than ftol (absolute); these energies are
    # ~1e-3 J. Scaled by 30 its stopping test matches the 1e-10 N·m stationarity of ours on
    # the soft flexure modes; unscaled it stops up to 1e-7 rad short, scaled by 1000 it stalls
    # in rounding on the cold problems.
    scale = 30.0

    def chain(delta: np.ndarray) -> np.ndarray:
        """``∂(guess ⊕ δ)/∂δ`` as a map of tangents (identity but for a spatial object)."""
        out = np.eye(g.nv)
        if spatial:
            q_obj = guess[g.object_q]
            out[obj, obj] = pin.dIntegrate(g._lie, q_obj, delta[obj], pin.ARG1)
        return out

    cache: dict[bytes, tuple[np.ndarray, Any]] = {}

    def at(delta: np.ndarray) -> tuple[np.ndarray, Any]:
        """The configuration and its kinematics, evaluated once per iterate (SLSQP asks for
        the energy, the constraints and their derivatives at the same point)."""
        key = delta.tobytes()
        hit = cache.get(key)
        if hit is None:
            q = g.integrate(guess, delta)
            hit = (q, g.state(q, order=1))
            cache.clear()
            cache[key] = hit
        return hit

    def fun(delta: np.ndarray) -> float:
        q, state = at(delta)
        return scale * float(problem.energy(q, state))

    def jac(delta: np.ndarray) -> np.ndarray:
        _, state = at(delta)
        return scale * problem.energy_gradient(state) @ chain(delta)

    def cons(delta: np.ndarray) -> np.ndarray:
        return problem.constraint_residual(at(delta)[1])

    def cons_jac(delta: np.ndarray) -> np.ndarray:
        return problem.constraints(at(delta)[1])[1] @ chain(delta)

    res = minimize(
        fun,
        np.zeros(g.nv),
        jac=jac,
        method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": cons, "jac": cons_jac}],
        options={"ftol": 1e-16, "maxiter": 500},
    )
    return g.integrate(guess, res.x), bool(res.success), int(res.nit)


def kkt_residual(problem: EquilibriumProblem, q: np.ndarray) -> tuple[float, float]:
    """Stationarity with least-squares multipliers [N·m, N] and constraint violation [m, rad]
    of a configuration: how far a solution is from satisfying (5), whoever found it. Limits
    held are left out of the stationarity (their reactions are free)."""
    g = problem.grasp
    state = g.state(q, order=1)
    c, jac = problem.constraints(state)
    grad = problem.energy_gradient(state)
    lo, hi = g.limits()
    x = g.difference(g.initial_guess_zero(), q)
    free = ~((x <= lo + 1e-9) | (x >= hi - 1e-9))
    y = np.linalg.lstsq(jac[:, free].T, -grad[free], rcond=None)[0]
    return float(np.max(np.abs(grad[free] + jac[:, free].T @ y))), float(np.max(np.abs(c)))


def best_of(fn: Any, repeat: int) -> tuple[float, Any]:
    """Smallest wall time [s] of ``repeat`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def pose_difference(grasp: Any, a: np.ndarray, b: np.ndarray, *, pose: bool = False) -> float:
    """Largest coordinate difference [m, rad] between two configurations (``pose``: of the
    object pose only)."""
    d = np.abs(grasp.difference(a, b))
    return float(np.max(d[grasp.object_v] if pose else d))


# ---------------------------------------------------------------------- problems
def single(name: str, shape: str, contact: str, repeat: int) -> dict[str, Any]:
    """One equilibrium from the configuration of first contact (a cold start)."""
    hand = underact.load_hand(name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact, bodies="ignore")
    ig = initial_grasp(grasp)
    problem = build_equilibrium(grasp, ig.alpha, guess=ig.touch_q)
    t_ours, eq = best_of(lambda: solve_equilibrium(problem), repeat)
    t_base, (q, ok, nit) = best_of(lambda: slsqp(problem, ig.touch_q.copy()), repeat)
    return {
        "problem": f"{name} equilibrium, {shape}, {contact}, from first contact",
        "ms_ours": t_ours * 1e3,
        "iterations_ours": eq.iterations,
        "converged_ours": eq.converged,
        "ms_slsqp": t_base * 1e3,
        "iterations_slsqp": nit,
        "converged_slsqp": ok,
        "ratio_vs_slsqp": t_base / t_ours,
        "max_difference": pose_difference(grasp, q, eq.q) if ok and eq.converged else None,
    }


def cold_report(repeat: int) -> dict[str, Any]:
    """A cold ihy-pinch equilibrium with its stability and sensitivities (the report's core)."""
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=25mm"), "rolling", bodies="ignore"
    )
    ig = initial_grasp(grasp)
    problem = build_equilibrium(grasp, ig.alpha, guess=ig.touch_q)

    def run() -> None:
        eq = solve_equilibrium(problem)
        analyse_sensitivity(eq, analyse_stability(eq))

    t, _ = best_of(run, repeat)
    eq = solve_equilibrium(problem)
    t_solve, _ = best_of(lambda: solve_equilibrium(problem), repeat)
    t_stab, st = best_of(lambda: analyse_stability(eq), repeat)
    t_sens, _ = best_of(lambda: analyse_sensitivity(eq, st), repeat)
    return {
        "problem": "ihy-pinch, 25 mm cylinder: cold equilibrium + stability + sensitivities",
        "ms_total": t * 1e3,
        "ms_solve": t_solve * 1e3,
        "ms_stability": t_stab * 1e3,
        "ms_sensitivity": t_sens * 1e3,
        "iterations": eq.iterations,
    }


def full_map(
    step: float,
    rounds: int,
    baseline_nodes: int | None,
    *,
    hand_name: str = "ihy-pinch",
    shape: str = "cylinder:diameter=20mm",
    contact: str = "rolling",
    alpha_range: tuple[float, float] = (-0.02, 0.02),
) -> dict[str, Any]:
    """A map (by default the ihy-pinch map, 20 mm cylinder); SLSQP on its nodes from the same
    warm starts.

    ``rounds`` times: our map, then SLSQP on each node (interleaved, so that both see the
    same state of the machine); ours is the best map, SLSQP the sum of each node's best.
    """
    hand = underact.load_hand(hand_name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact, bodies="ignore")
    root = initial_grasp(grasp).equilibrium
    problems: list[EquilibriumProblem] = []

    def run() -> Any:
        problems.clear()
        return map_manifold(
            grasp, root, step=step, alpha_range=alpha_range, observe=problems.extend
        )

    run()  # first use: the hand's collision geometry is loaded
    seconds, m = np.inf, None
    best: list[float] = []
    solutions: list[tuple[np.ndarray, bool]] = []
    for _ in range(rounds):
        t = time.perf_counter()
        m = run()
        seconds = min(seconds, time.perf_counter() - t)
        # the baseline: node j + 1 of the map is problems[j], with the warm start the map used
        n_base = len(problems) if baseline_nodes is None else min(len(problems), baseline_nodes)
        for j in range(n_base):
            t = time.perf_counter()
            q, ok, _ = slsqp(problems[j], problems[j].guess)
            t = time.perf_counter() - t
            if len(best) <= j:
                best.append(t)
                solutions.append((q, ok))
            else:
                best[j] = min(best[j], t)
    assert m is not None
    nodes, stable = int(m.grid.shape[0]), int(m.stable.sum())
    picked = range(len(best))
    t_base = float(sum(best))
    ok_base = 0
    diff, diff_pose, kkt_base, kkt_ours = [], [], [], []
    for j in picked:
        q, ok = solutions[j]
        ok_base += ok
        if ok and m.reason[j + 1] != "not converged":
            diff.append(pose_difference(grasp, q, m.q[j + 1]))
            diff_pose.append(pose_difference(grasp, q, m.q[j + 1], pose=True))
            kkt_base.append(kkt_residual(problems[j], q))
            kkt_ours.append(kkt_residual(problems[j], m.q[j + 1]))
    ms_ours = 1e3 * seconds / nodes
    ms_base = 1e3 * t_base / max(len(picked), 1)
    return {
        "problem": f"{hand_name} map, {shape}, {contact}, {step * 1e3:g} mm step, "
        f"±{alpha_range[1] * 1e3:g} mm",
        "nodes": nodes,
        "stable": stable,
        "seconds_ours": seconds,
        "nodes_per_second": nodes / seconds,
        "stable_nodes_per_second": stable / seconds,
        "ms_per_node_ours": ms_ours,
        "ms_per_node_slsqp": ms_base,
        "ratio_vs_slsqp": ms_base / ms_ours,
        "max_difference": max(diff, default=0.0),
        "max_difference_object_pose": max(diff_pose, default=0.0),
        "nodes_within_1e-8": int(np.sum(np.array(diff) <= 1e-8)),
        # where the two differ, which one satisfies (5): the largest stationarity [N·m, N]
        # and constraint violation [m, rad] of each solver's solutions
        "stationarity_slsqp": max((k[0] for k in kkt_base), default=0.0),
        "stationarity_ours": max((k[0] for k in kkt_ours), default=0.0),
        "violation_slsqp": max((k[1] for k in kkt_base), default=0.0),
        "violation_ours": max((k[1] for k in kkt_ours), default=0.0),
        "baseline_nodes": len(picked),
        "rounds": rounds,
        "baseline_converged": ok_base,
        "compared_nodes": len(diff),
    }


#: The sweep of the throughput in docs/sweep.md: ihy-pinch, k1 × r1 = 6 × 8, 0.5 mm maps.
SWEEP_VARY = (
    "spring.f*_proximal.stiffness=14mN*m/rad:134mN*m/rad:6",
    "pulley.*.f*_proximal.radius=4mm:12mm:8",
)


def sweep_throughput(workers: int, rounds: int) -> dict[str, Any]:
    """Designs per second of ``underact.sweep`` on an embedded ``LocalCluster`` of ``workers``
    processes (the 48 designs of :data:`SWEEP_VARY`), best of ``rounds`` runs.

    ``designs_per_second`` is the sweep's own rate (wall time of the call, the cluster's start
    included); ``steady_designs_per_second`` counts from the first result to the last. The
    load average (1 min) before each run says how shared the machine was.
    """
    import os

    runs = []
    for _ in range(rounds):
        load = os.getloadavg()[0]
        stamps: list[float] = []
        t = time.perf_counter()
        result = underact.sweep(
            "ihy-pinch",
            "cylinder:diameter=25mm",
            list(SWEEP_VARY),
            workers=workers,
            progress=lambda _p, stamps=stamps: stamps.append(time.perf_counter()),
        )
        wall = time.perf_counter() - t
        assert result.failed == 0 and result.computed == len(stamps)
        steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else None
        runs.append(
            {
                "designs": result.computed,
                "seconds": wall,
                "designs_per_second": result.computed / wall,
                "steady_designs_per_second": steady,
                "cpu_seconds_per_design": result.summary()["cpu_seconds_per_design"],
                "load_average_before": load,
            }
        )
    best = max(runs, key=lambda r: r["designs_per_second"])
    return {"workers": workers, **best, "runs": runs}


def startup(repeat: int) -> dict[str, Any]:
    """Wall time of ``underact --help`` in a fresh interpreter [ms]."""
    exe = Path(sys.executable).with_name("underact")
    cmd = (
        [str(exe), "--help"]
        if exe.exists()
        else [sys.executable, "-m", "underact.cli.main", "--help"]
    )
    t, _ = best_of(lambda: subprocess.run(cmd, check=True, capture_output=True), repeat)
    return {"command": "underact --help", "ms": t * 1e3}


def memory(nodes: int) -> dict[str, Any]:
    """Peak memory of a map of ``nodes`` nodes, in a child process, above the same process
    before the map [MB]."""
    out = subprocess.run(
        [sys.executable, __file__, "--memory-child", str(nodes)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _memory_child(nodes: int) -> None:
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=20mm"), "rolling", bodies="ignore"
    )
    root = initial_grasp(grasp).equilibrium
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB → MB (Linux)
    t = time.perf_counter()
    m = map_manifold(grasp, root, step=0.00002, max_nodes=nodes)
    seconds = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    arrays = sum(
        a.nbytes for a in (m.grid, m.q, m.lam, m.mu, m.friction, m.margin, m.min_normal, m.parent)
    )
    print(
        json.dumps(
            {
                "nodes": int(m.grid.shape[0]),
                "stable": int(m.stable.sum()),
                "step_mm": 0.02,
                "seconds": seconds,
                "peak_rss_mb_before": before,
                "peak_rss_mb_after": after,
                "map_mb": after - before,
                "map_arrays_mb": arrays / 1e6,
            }
        )
    )


def profile(repeat: int) -> dict[str, Any]:
    """Where one SQP iteration goes, one problem alone and per node of a map level."""
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=20mm"), "rolling", bodies="ignore"
    )
    ig = initial_grasp(grasp)
    eq = ig.equilibrium
    p = eq.problem

    def parts(q: np.ndarray, lam: np.ndarray, mu: np.ndarray, n: int) -> dict[str, float]:
        t_kin, _ = best_of(lambda: grasp.state(q), repeat * 20)

        def first() -> Any:
            state = grasp.state(q)
            return state, p.constraints(state), p.energy_gradient(state)

        t_first, (state, (c, jac), grad) = best_of(first, repeat * 20)
        t_curv, W = best_of(lambda: p.lagrangian_hessian(state, lam, mu), repeat * 20)
        return {
            "kinematics_ms": t_kin * 1e3 / n,
            "residuals_jacobians_ms": (t_first - t_kin) * 1e3 / n,
            "curvature_ms": t_curv * 1e3 / n,
        }, (state, c, jac, grad, W)

    one, (_, c, jac, grad, W) = parts(eq.q, eq.lam, eq.mu, 1)
    lo, hi = np.full(grasp.nv, -1e3), np.full(grasp.nv, 1e3)

    def step() -> Any:  # the convexity shift, the KKT solve and the box test
        return sqp_steps(W[None], grad[None], jac[None], c[None], lo[None], hi[None], p.settings)

    t_step, _ = best_of(step, repeat * 20)
    one["kkt_step_ms"] = t_step * 1e3
    t_solve, solved = best_of(
        lambda: solve_equilibrium(build_equilibrium(grasp, p.alpha + 2.5e-4, guess=eq.q)),
        repeat * 5,
    )
    one["one_iteration_ms"] = t_solve * 1e3 / max(solved.iterations, 1)
    one["python_and_line_search_ms"] = one["one_iteration_ms"] - sum(
        one[k] for k in ("kinematics_ms", "residuals_jacobians_ms", "curvature_ms", "kkt_step_ms")
    )

    # a map level: 40 nodes around the root, solved and judged as one batch
    n = 40
    rng = np.random.default_rng(0)
    offsets = 2.5e-4 * rng.integers(-1, 2, size=(n, len(grasp.tendons)))
    problems = [build_equilibrium(grasp, p.alpha + o, guess=eq.q) for o in offsets]
    qs = np.array([eq.q] * n)
    batch, _ = parts(qs, np.array([eq.lam] * n), np.array([eq.mu] * n), n)
    t_batch, sols = best_of(lambda: solve_equilibria(problems), repeat)
    its = np.mean([s.iterations for s in sols])
    t_judge, _ = best_of(lambda: judge_batch(sols), repeat)
    batch["one_iteration_ms"] = t_batch * 1e3 / n / max(its, 1)
    batch["judge_ms"] = t_judge * 1e3 / n
    batch["iterations"] = float(its)
    return {"single": one, "batch_per_node": batch}


def _best_single(samples: list[dict[str, Any]]) -> dict[str, Any]:
    """One problem measured several times: the best of each side, and their ratio."""
    out = dict(samples[0])
    out["ms_ours"] = min(r["ms_ours"] for r in samples)
    out["ms_slsqp"] = min(r["ms_slsqp"] for r in samples)
    out["ratio_vs_slsqp"] = out["ms_slsqp"] / out["ms_ours"]
    out["samples"] = len(samples)
    return out


def bodies_map(
    step: float,
    *,
    hand_name: str = "ihy-pinch",
    shape: str = "cylinder:diameter=20mm",
    contact: str = "rolling",
    squeeze: float = 0.0015,
    alpha_range: tuple[float, float] = (-0.02, 0.02),
    max_nodes: int = 100_000,
) -> dict[str, Any]:
    """A map with body contacts (the default ``bodies="contact"``), and the share of its time
    in hpp-fcl's distance queries. The pinch's squeeze is the README's 1.5 mm: with the assumed
    iHY geometry its fingertips meet at 1.6 mm and buckle past each other before the 2 mm of
    the other maps."""
    from underact import bodies as b

    hand = underact.load_hand(hand_name)
    grasp = underact.Grasp(hand, underact.parse_object(shape), contact)
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    spent = [0.0, 0]
    originals = (b.BodyContacts.gaps, b.BodyContacts.active_distances)

    def timed(fn: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[0] += time.perf_counter() - t0
            spent[1] += 1
            return out

        return wrapper

    b.BodyContacts.gaps = timed(originals[0])  # type: ignore[method-assign]
    b.BodyContacts.active_distances = timed(originals[1])  # type: ignore[method-assign]
    try:
        t = time.perf_counter()
        reach = map_manifold(grasp, root, step=step, alpha_range=alpha_range, max_nodes=max_nodes)
        seconds = time.perf_counter() - t
    finally:
        b.BodyContacts.gaps, b.BodyContacts.active_distances = originals  # type: ignore[method-assign]
    stable = int(reach.stable.sum())
    return {
        "problem": f"{hand_name} {shape} map with body contacts, squeeze {squeeze * 1e3:g} mm",
        "nodes": int(reach.grid.shape[0]),
        "stable": stable,
        "with_body_contacts": int(np.sum(reach.stable & (reach.body_contacts > 0))),
        "seconds": seconds,
        "stable_nodes_per_second": stable / seconds,
        "distance_queries": spent[1],
        "distance_seconds": spent[0],
        "distance_share": spent[0] / seconds,
        "ms_distance_per_node": 1e3 * spent[0] / max(1, int(reach.grid.shape[0])),
        "min_stable_clearance": float(np.min(reach.clearance[reach.stable])) if stable else None,
    }


def main() -> int:
    if "--memory-child" in sys.argv:
        _memory_child(int(sys.argv[sys.argv.index("--memory-child") + 1]))
        return 0
    quick = "--quick" in sys.argv
    repeat = 3 if quick else 10
    # This machine's speed drifts in phases of seconds (CPU time drifts with it, so it is not
    # time stolen by other guests): the short measurements are taken at several points of the
    # run, each the best of its repeats, and the best of those kept.
    colds, singles = [], []

    def sample() -> None:
        colds.append(cold_report(repeat * 3))
        singles.append(
            [
                single("ihy-pinch", "cylinder:diameter=25mm", "rolling", repeat),
                single("ihy-tripod", "sphere:diameter=25mm", "point", repeat),
            ]
        )

    sample()
    mapped = full_map(0.001 if quick else 0.00025, 2 if quick else 4, 60 if quick else None)
    tripod = full_map(
        0.001 if quick else 0.00025,
        1 if quick else 2,
        60 if quick else None,
        hand_name="ihy-tripod",
        shape="sphere:diameter=40mm",
        contact="point",
        alpha_range=(-0.002, 0.002),
    )
    with_bodies = bodies_map(0.001 if quick else 0.00025, max_nodes=60 if quick else 100_000)
    tripod_bodies = bodies_map(
        0.001 if quick else 0.00025,
        hand_name="ihy-tripod",
        shape="sphere:diameter=40mm",
        contact="point",
        squeeze=0.001,
        alpha_range=(-0.002, 0.002),
        max_nodes=60 if quick else 100_000,
    )
    sample()
    sweeps = [sweep_throughput(n, 1 if quick else 2) for n in (1, 2)]
    start = startup(3 if quick else 7)
    mem = memory(5_000 if quick else 100_000)
    sample()
    prof = profile(repeat)
    sample()
    cold = min(colds, key=lambda r: r["ms_total"])
    rows = [_best_single([s[k] for s in singles]) for k in range(2)]

    print(f"{'problem':72s} {'ours':>9s} {'SLSQP':>9s} {'ratio':>7s} {'max diff':>9s}")
    for r in rows:
        diff = "n/a" if r["max_difference"] is None else f"{r['max_difference']:.1e}"
        print(
            f"{r['problem']:72s} {r['ms_ours']:7.2f}ms {r['ms_slsqp']:7.2f}ms "
            f"{r['ratio_vs_slsqp']:6.1f}x {diff:>9s}"
        )
    print(
        f"{mapped['problem'] + ', per node (ours: solve + judge)':72s} "
        f"{mapped['ms_per_node_ours']:7.3f}ms {mapped['ms_per_node_slsqp']:7.2f}ms "
        f"{mapped['ratio_vs_slsqp']:6.1f}x {mapped['max_difference']:9.1e}"
    )
    print(
        f"{tripod['problem'] + ', per node':72s} "
        f"{tripod['ms_per_node_ours']:7.3f}ms {tripod['ms_per_node_slsqp']:7.2f}ms "
        f"{tripod['ratio_vs_slsqp']:6.1f}x {tripod['max_difference']:9.1e}"
    )
    print(
        f"tripod map: {tripod['nodes']} nodes ({tripod['stable']} stable) in "
        f"{tripod['seconds_ours'] * 1e3:.0f} ms = {tripod['nodes_per_second']:.0f} nodes/s"
    )
    print(
        f"map: {mapped['nodes']} nodes ({mapped['stable']} stable) in "
        f"{mapped['seconds_ours'] * 1e3:.0f} ms = {mapped['nodes_per_second']:.0f} nodes/s, "
        f"{mapped['stable_nodes_per_second']:.0f} stable nodes/s; SLSQP on "
        f"{mapped['baseline_nodes']} of its nodes from the same warm starts: "
        f"{mapped['nodes_within_1e-8']} of {mapped['compared_nodes']} agree within 1e-8 in every "
        f"coordinate, the object pose within {mapped['max_difference_object_pose']:.1e} (m, rad); "
        f"largest stationarity / constraint violation: SLSQP {mapped['stationarity_slsqp']:.1e} / "
        f"{mapped['violation_slsqp']:.1e}, ours {mapped['stationarity_ours']:.1e} / "
        f"{mapped['violation_ours']:.1e}"
    )
    print(
        f"cold ihy-pinch equilibrium + stability + sensitivities: {cold['ms_total']:.2f} ms "
        f"(solve {cold['ms_solve']:.2f} ms in {cold['iterations']} iterations, stability "
        f"{cold['ms_stability']:.2f} ms, sensitivities {cold['ms_sensitivity']:.2f} ms)"
    )
    for d in (with_bodies, tripod_bodies):
        print(
            f"{d['problem']}: {d['nodes']} nodes ({d['stable']} stable, "
            f"{d['with_body_contacts']} holding a body contact) in {d['seconds']:.2f} s = "
            f"{d['stable_nodes_per_second']:.0f} stable nodes/s; distance queries "
            f"{d['distance_queries']} ({d['ms_distance_per_node']:.3f} ms per node, "
            f"{100 * d['distance_share']:.1f} % of the time)"
        )
    for sw in sweeps:
        loads = ", ".join(f"{r['load_average_before']:.1f}" for r in sw["runs"])
        print(
            f"sweep, {sw['designs']} ihy-pinch designs on {sw['workers']} worker(s): "
            f"{sw['designs_per_second']:.2f} designs/s (cluster start included; steady "
            f"{sw['steady_designs_per_second']:.2f}/s; {sw['cpu_seconds_per_design']:.3f} s CPU "
            f"per design; load average before each run: {loads})"
        )
    speedup = sweeps[1]["designs_per_second"] / sweeps[0]["designs_per_second"]
    print(f"sweep speed-up with 2 workers: {speedup:.2f}x")
    print(f"start-up of underact --help: {start['ms']:.0f} ms")
    print(
        f"memory of a {mem['nodes']}-node map: {mem['map_mb']:.0f} MB above the process "
        f"before it (arrays {mem['map_arrays_mb']:.0f} MB; {mem['seconds']:.1f} s)"
    )
    for name, label in (("single", "one problem"), ("batch_per_node", "per node of a batch")):
        d = prof[name]
        print(
            f"one SQP iteration, {label}: kinematics {d['kinematics_ms']:.3f} ms, residuals and "
            f"Jacobians {d['residuals_jacobians_ms']:.3f} ms, curvature {d['curvature_ms']:.3f} ms"
            + (
                f", KKT step {d['kkt_step_ms']:.3f} ms, Python and line search "
                f"{d['python_and_line_search_ms']:.3f} ms"
                if name == "single"
                else f", judging {d['judge_ms']:.3f} ms"
            )
            + f"; whole iteration {d['one_iteration_ms']:.3f} ms"
        )
    targets = {
        "map_ratio_vs_slsqp": {"value": mapped["ratio_vs_slsqp"], "target": 20.0, "unit": "x"},
        "cold_report_ms": {"value": cold["ms_total"], "target": 5.0, "unit": "ms"},
    }
    print(
        f"targets: ihy-pinch map {mapped['ratio_vs_slsqp']:.1f}x SLSQP [>= 20x: "
        f"{'met' if mapped['ratio_vs_slsqp'] >= 20.0 else 'NOT met'}], cold equilibrium + "
        f"stability + sensitivities {cold['ms_total']:.2f} ms [< 5 ms: "
        f"{'met' if cold['ms_total'] < 5.0 else 'NOT met'}]"
    )
    results = {
        "targets": targets,
        "equilibrium": {
            "ms_ours": rows[0]["ms_ours"],
            "ms_slsqp": rows[0]["ms_slsqp"],
            "problems": rows,
        },
        "map": mapped,
        "tripod_map": tripod,
        "map_with_bodies": with_bodies,
        "tripod_map_with_bodies": tripod_bodies,
        "sweep": {"runs": sweeps, "speedup_2_workers": speedup},
        "cold_report": cold,
        "startup": start,
        "memory": mem,
        "profile": prof,
        "quick": quick,
        "versions": package_versions(),
    }
    (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {HERE / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
