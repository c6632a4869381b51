"""The thesis reproductions' measured findings (Fig. 3.2, Table 3.3)."""

from __future__ import annotations

import numpy as np

from tactile_envs.gpis import SquaredExponentialKernel
from tactile_scripts.reproduce_fig3_2 import circle_selection, on_boundary
from tactile_scripts.reproduce_table3_3 import select_conventional, select_sequential


def test_fig3_2_variance_picks_the_region_boundary_and_mi_does_not() -> None:
    var_frac, mi_frac = [], []
    for seed in range(5):
        v = circle_selection("variance", seed)
        m = circle_selection("mi", seed)
        var_frac.append(on_boundary(v["selected"], v["spacing"]).mean())
        mi_frac.append(on_boundary(m["selected"], m["spacing"]).mean())
    assert np.mean(var_frac) >= 0.9, var_frac
    assert np.mean(mi_frac) <= 0.3, mi_frac


def test_table3_3_sequential_selects_exactly_what_the_conventional_method_selects() -> None:
    kernel = SquaredExponentialKernel(1.0, 1.0, 1.0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        x = rng.uniform(-2, 2, size=60)
        first = rng.choice(60, size=2, replace=False)
        assert select_sequential(x, 8, first, kernel) == select_conventional(x, 8, first, kernel)
