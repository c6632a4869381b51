"""scripts/posterior_spread.py: the standardised GPIS mean at true-surface points."""

from __future__ import annotations

import numpy as np

from tactile_scripts.posterior_spread import main, spread_table


def test_the_sphere_posterior_is_wider_than_its_error_at_the_surface(capsys) -> None:
    """The RMS of mu/sigma at the true surface is well below 1 (measured 0.36 after 5 touches on
    12 training episodes): the knowledge-free posterior is too wide about where the surface is,
    which is what the calibrated ``spread`` of posterior samples corrects."""
    table = spread_table(prior_mean="sphere", episodes=2, checkpoints=[3, 5], R=16, K=16)
    assert set(table) == {0, 3, 5}
    assert all(0.0 < v < 0.8 for v in table.values()), table
    pooled = np.sqrt(np.mean([table[3] ** 2, table[5] ** 2]))
    np.testing.assert_allclose(table[0], pooled, rtol=1e-12)
    assert main(["--episodes", "1", "--checkpoints", "2", "--R", "12", "--K", "8", "--json"]) == 0
    assert '"rms_z"' in capsys.readouterr().out
