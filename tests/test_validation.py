"""The shared input checks: the exact wording of a refusal, and what is accepted (numpy scalars,
0-d arrays) -- every public entry relies on these messages naming the parameter and the range."""

from __future__ import annotations

import numpy as np
import pytest

from firmopt.validation import check_choice, check_int, check_number, check_positive


@pytest.mark.parametrize("value, kw, message", [
    ("2mm", dict(low=0.0, unit="m"), "d_min must be a finite number >= 0 (m), got '2mm'"),
    (True, dict(), "d_min must be a finite number, got True"),
    (float("nan"), dict(low=0.0, high=1.0), "d_min must be a finite number in [0, 1], got nan"),
    (float("inf"), dict(low=0.0), "d_min must be a finite number >= 0, got inf"),
    (1.0, dict(low=0.0, high=1.0, high_open=True), "d_min must be a finite number in [0, 1), got 1.0"),
    (0.0, dict(low=0.0, low_open=True), "d_min must be a finite number > 0, got 0.0"),
    (-np.inf, dict(high=5.0, allow_inf=True, low=0.0), "d_min must be a number in [0, 5], got -inf"),
    (np.array([1.0, 2.0]), dict(), "d_min must be a finite number, got array([1., 2.])"),
])
def test_a_refusal_names_the_parameter_the_range_and_the_value(value, kw, message):
    with pytest.raises(ValueError) as info:
        check_number(value, "d_min", **kw)
    assert str(info.value) == message


@pytest.mark.parametrize("value", [0.5, 1, np.float32(0.5), np.int64(1), np.array(0.5), np.array(1)])
def test_numpy_scalars_and_0d_arrays_are_numbers(value):
    assert check_number(value, "x", low=0.0, high=1.0) == float(value)
    assert type(check_number(value, "x")) is float


def test_the_named_forms():
    assert check_positive(2, "n") == 2.0
    with pytest.raises(ValueError, match="n must be a finite number > 0"):
        check_positive(0, "n")
    assert check_int(3, "k", low=1) == 3
    with pytest.raises(ValueError, match="k must be"):
        check_int(2.5, "k", low=1)
    assert check_choice("a", "mode", ("a", "b")) == "a"
    with pytest.raises(ValueError, match="mode"):
        check_choice("c", "mode", ("a", "b"))


def test_frozen_array_is_a_read_only_finite_copy_of_the_stated_shape():
    from firmopt.validation import frozen_array

    src = [[1.0, 2.0], [3.0, 4.0]]
    arr = frozen_array(src, "palm", (2, 2))
    assert arr.dtype == float and not arr.flags.writeable and arr.tolist() == src
    with pytest.raises(ValueError, match=r"^palm must have shape \(4, 4\), got \(2, 2\)$"):
        frozen_array(src, "palm", (4, 4))
    with pytest.raises(ValueError, match="^q must be finite$"):
        frozen_array([0.0, np.nan], "q")
