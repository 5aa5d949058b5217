"""The paper's Fig. 13 task: pinch, roll to one side, release — on the bundled iHY pinch.

    python examples/pinch_roll_release.py [OUT_FOLDER]

The tendons are first co-contracted (a tighter pinch), then one is shortened while the other is
lengthened (the object rolls to the side), then both are lengthened until the grasp is lost
(release). Prints the object pose at each waypoint and where the grasp is lost; with
matplotlib installed, also draws the path on the map (``pinch_roll_release.png``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import underact
from underact.manifold import follow, map_manifold

MM = 1e-3  # [m] per [mm]

hand = underact.load_hand("ihy-pinch")
grasp = underact.Grasp(hand, underact.parse_object("cylinder:diameter=20mm"), "rolling")
root = underact.initial_grasp(grasp, squeeze=1 * MM).equilibrium  # fingertips meet at 1.6 mm

# tendon changes from the initial grasp [m]: pinch, roll, release
path = [[0, 0], [-0.25 * MM, -0.25 * MM], [-2.25 * MM, 1.75 * MM], [3.5 * MM, 7.5 * MM]]
trajectory = follow(grasp, root, path, step=0.1 * MM)

for alpha, (x, y, psi) in zip(trajectory.alpha, trajectory.object_pose(), strict=True):
    da = (alpha - trajectory.alpha[0]) / MM
    print(
        f"δα = ({da[0]:+.1f}, {da[1]:+.1f}) mm → x {x / MM:+7.2f} mm, "
        f"y {y / MM:6.2f} mm, ψ {psi:+.3f} rad"
    )
print(f"grasp lost: {trajectory.lost or 'no'}")

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
try:
    from underact.viz.figures import plot_path
except ImportError:  # matplotlib is the optional extra `viz`
    sys.exit(0)
reachable = map_manifold(grasp, root, step=0.5 * MM, alpha_range=(-10 * MM, 10 * MM))
print(f"wrote {plot_path(reachable, trajectory, out / 'pinch_roll_release.png')}")
