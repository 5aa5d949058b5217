"""Whether a QP step's constraints can be met within its box, without SciPy where a point shows it.

``qp._box_infeasibility`` decides whether ProxSuite's infeasibility certificate is false (then
the QP is solved again without the early exit). A point of the box found cheaply that meets
the constraints to ``_FEASIBLE_GAP`` decides it as the exact minimum would; only where none is
found does SciPy's bounded least squares (0.2–0.4 s to import) give the minimum.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from underact.equilibrium.qp import _FEASIBLE_GAP, _box_infeasibility, _point_in_box


def _least(J: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    result = lsq_linear(J, -c, bounds=(lo, hi), method="bvls")
    return float(np.linalg.norm(J @ result.x + c))


def test_the_point_is_an_upper_bound_and_the_decision_is_the_minimums() -> None:
    rng = np.random.default_rng(7)
    certified = decided = 0
    for trial in range(400):
        m, n = int(rng.integers(1, 6)), int(rng.integers(2, 10))
        J = rng.normal(size=(m, n))
        if trial % 5 == 0 and m > 1:  # dependent rows, as a held contact's copy
            J[-1] = J[0]
        lo, hi = -rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
        d = rng.uniform(lo, hi) * rng.choice([0.5, 1.0, 3.0])  # inside, on, or out of the box
        c = -J @ d + (rng.normal(size=m) * 1e-3 if trial % 7 == 0 else 0.0)
        least = _least(J, c, lo, hi)
        point = _point_in_box(J, c, lo, hi)
        assert point >= least - 1e-12  # a point of the box: never below the minimum
        gap = _box_infeasibility(J, c, lo, hi)
        assert (gap <= _FEASIBLE_GAP) == (least <= _FEASIBLE_GAP)
        certified += point <= _FEASIBLE_GAP
        decided += least <= _FEASIBLE_GAP
    # the cheap point settles most feasible steps (and the test sees both kinds)
    assert 0 < certified <= decided < 400
    assert certified >= 0.8 * decided


def test_a_pinned_coordinate_and_an_empty_box() -> None:
    J = np.array([[1.0, 1.0]])
    lo, hi = np.array([0.5, -1.0]), np.array([0.5, 1.0])  # the first pinned at 0.5
    assert _box_infeasibility(J, np.array([-0.2]), lo, hi) <= _FEASIBLE_GAP  # d = (0.5, −0.3)
    assert abs(_box_infeasibility(J, np.array([-2.0]), lo, hi) - 0.5) < 1e-12  # d₂ = 1 at most
    both = np.array([0.5, 0.25])
    assert abs(_box_infeasibility(J, np.array([0.0]), both, both) - 0.75) < 1e-12
