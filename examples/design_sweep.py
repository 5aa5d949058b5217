"""The iHY pinch's workspace over its stiffness ratio and pulley ratio (the paper's §3, measured).

Odhner & Dollar's design discussion (§3) picks the ratio of the proximal to the distal joint
stiffness, ``k1/k2``, and of the proximal to the distal pulley radius, ``r1/r2``, so that the
fingers close in the right order and hold the object in a stable pinch. This example measures
what those two ratios do to the pinch's reachable workspace: a 9 × 9 grid of the bundled
``ihy-pinch`` (the 13-DOF model, SCM distal flexures), varying the proximal spring stiffness
``k1`` (the flexure's ``k2`` = 195 mN·m/rad stays) and the proximal pulley radius ``r1``
(``r2`` = 4.25 mm stays), on both fingers at once. Each design's initial grasp (25 mm
cylinder, 2 mm squeeze) is reported and its map drawn at a 0.5 mm step.

Run it from the repository root (it needs ``pip install 'underact[sweep,viz]'``)::

    python examples/design_sweep.py --out out/design_sweep.parquet --figure out/design_sweep.png

The sweep is resumable: run it again with the same ``--out`` and only missing designs are
computed. ``docs/sweep.md`` shows the figure and discusses the result.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import underact
from underact.sweeping import SweepResult

#: The bundled pinch's distal flexure stiffness [N·m/rad] and distal pulley radius [m].
K_DISTAL = 0.195
R_DISTAL = 0.00425
#: The paper's hardware: proximal spring [N·m/rad] and proximal pulley radius [m].
K_PROXIMAL = 0.044
R_PROXIMAL = 0.009

K1 = "spring.f*_proximal.stiffness"
R1 = "pulley.*.f*_proximal.radius"


def run(out: str | None, workers: int | None, step: float, n: int) -> SweepResult:
    """The sweep: ``n`` × ``n`` designs, k1 from 14 to 134 mN·m/rad, r1 from 4 to 12 mm."""
    return underact.sweep(
        "ihy-pinch",
        "cylinder:diameter=25mm",
        [f"{K1}=14mN*m/rad:134mN*m/rad:{n}", f"{R1}=4mm:12mm:{n}"],
        squeeze=0.002,  # [m]
        map_step=step,  # [m]
        workers=workers,
        out=out,
    )


def figure(result: SweepResult, path: str) -> Path:
    """Three heat maps over (k1/k2, r1/r2): the workspace area of the stable grasps, of the
    physically possible ones (fingers not interpenetrating), and the friction coefficient the
    initial grasp needs; the paper's design marked."""
    from matplotlib.figure import Figure

    k_ratio = result.column(K1) / K_DISTAL
    r_ratio = result.column(R1) / R_DISTAL
    kx, ry = np.unique(k_ratio), np.unique(r_ratio)
    failed = np.array([bool(e) for e in result.column("error")])
    fig = Figure(figsize=(14.0, 4.2), layout="constrained")
    panels = (
        ("workspace_area", 1e6, "stable grasps", "x–y workspace area [mm²]"),
        ("workspace_area_possible", 1e6, "physically possible grasps", "x–y workspace area [mm²]"),
        ("friction_cost", 1.0, "initial grasp", "friction coefficient needed"),
    )
    for k, (column, scale, title, label) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1)
        grid = np.full((ry.size, kx.size), np.nan)
        values = result.column(column) * scale
        for v, kr, rr, bad in zip(values, k_ratio, r_ratio, failed, strict=True):
            grid[np.searchsorted(ry, rr), np.searchsorted(kx, kr)] = np.nan if bad else v
        cmap = "viridis_r" if column == "friction_cost" else "viridis"
        mesh = ax.pcolormesh(_edges(kx), _edges(ry), grid, cmap=cmap, shading="flat")
        fig.colorbar(mesh, ax=ax, label=label)
        ax.plot(K_PROXIMAL / K_DISTAL, R_PROXIMAL / R_DISTAL, "r*", ms=12, label="iHY (paper)")
        ax.set_xlabel("stiffness ratio k1/k2 (proximal spring / distal flexure)")
        ax.set_ylabel("pulley ratio r1/r2")
        ax.set_title(title, fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"ihy-pinch, 25 mm cylinder, 2 mm squeeze: {len(result.rows)} designs "
        f"(map step {result.meta['setup']['map_step'] * 1e3:g} mm)"
    )
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=100)
    return target


def _edges(centres: np.ndarray) -> np.ndarray:
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/design_sweep.parquet", help="rows (resumable)")
    parser.add_argument("--figure", default="out/design_sweep.png", help="the heat maps")
    parser.add_argument("--workers", type=int, help="local worker processes (one per core)")
    parser.add_argument("--step", type=float, default=0.0005, help="map step [m] (0.0005)")
    parser.add_argument("--n", type=int, default=9, help="values per ratio (9)")
    args = parser.parse_args()
    result = run(args.out, args.workers, args.step, args.n)
    s = result.summary()
    print(
        f"{s['designs']} designs ({s['computed']} computed, {s['skipped']} from {args.out}, "
        f"{s['failed_total']} failed) in {s['seconds']:.3g} s"
        + (f", {s['designs_per_second']:.3g} designs/s" if s["designs_per_second"] else "")
    )
    for column in ("workspace_area", "workspace_area_possible"):
        area = result.column(column)
        if np.all(np.isnan(area)):
            continue
        best = result.rows[int(np.nanargmax(area))]
        print(
            f"largest {column}: {np.nanmax(area) * 1e6:.4g} mm² at k1/k2 = "
            f"{best[K1] / K_DISTAL:.3g}, r1/r2 = {best[R1] / R_DISTAL:.3g} "
            f"(k1 = {best[K1] * 1e3:.3g} mN·m/rad, r1 = {best[R1] * 1e3:.3g} mm)"
        )
    paper = [
        r for r in result.rows if abs(r[K1] - K_PROXIMAL) < 1e-3 and abs(r[R1] - R_PROXIMAL) < 5e-4
    ]
    for r in paper:
        print(
            f"near the paper's design (k1 {r[K1] * 1e3:.3g} mN·m/rad, r1 {r[R1] * 1e3:.3g} mm): "
            f"{r['workspace_area'] * 1e6:.4g} mm² stable, "
            f"{r['workspace_area_possible'] * 1e6:.4g} mm² physically possible"
        )
    print(f"wrote {figure(result, args.figure)}")


if __name__ == "__main__":
    main()
