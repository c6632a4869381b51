"""tactile_envs.validation: the one set of input checks (GPIS, objects, sim, SOM estimators)."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.validation import (
    check_choice,
    check_data,
    finite_float,
    positive_float,
    positive_int,
)


def test_scalar_checks_name_the_value_and_what_is_allowed() -> None:
    assert positive_int(np.int64(3), "n") == 3 and positive_int(0, "n", minimum=0) == 0
    with pytest.raises(TypeError, match=r"n must be an integer >= 2, got 2.5 \(float\)"):
        positive_int(2.5, "n", minimum=2)
    with pytest.raises(ValueError, match="n must be an integer >= 1, got 0"):
        positive_int(0, "n")
    with pytest.raises(TypeError, match="real number"):
        positive_float(True, "x")
    assert positive_float(0, "x", allow_zero=True) == 0.0
    with pytest.raises(ValueError, match="x must be a finite number > 0, got 0"):
        positive_float(0, "x")
    with pytest.raises(ValueError, match="finite"):
        finite_float(float("nan"), "y")
    assert check_choice("a", "mode", ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"mode must be one of \('a', 'b'\), got 'c'"):
        check_choice("c", "mode", ("a", "b"))


def test_check_data_is_a_finite_sample_matrix() -> None:
    X = check_data([[1, 2], [3, 4]])
    assert X.dtype == np.float64 and X.shape == (2, 2)
    with pytest.raises(ValueError, match=r"reshape\(-1, 1\)"):
        check_data([1.0, 2.0])
    with pytest.raises(ValueError, match="at least 3 sample"):
        check_data([[1.0]], min_samples=3)
    with pytest.raises(ValueError, match="NaN or infinite"):
        check_data([[np.inf]])
    with pytest.raises(TypeError, match="array-like of numbers"):
        check_data("abc")
