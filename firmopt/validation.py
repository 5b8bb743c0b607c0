"""Input checks shared by every public entry point: one helper, one wording.

Every numeric option is checked once, where it enters, by :func:`check_number` (or one of its
named forms); the error is a ``ValueError`` that names the parameter, says what is allowed and
shows what was given, e.g. ``d_min must be a finite number >= 0 (m), got '2mm'``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["check_number", "check_positive", "check_nonnegative", "check_int", "check_choice", "frozen_array"]


def _num(x: float) -> str:
    """A bound as written by hand: integers in full (``4294967295``), others as ``%g``."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"


def _describe(low, high, low_open: bool, high_open: bool) -> str:
    parts = []
    if low is not None and high is not None:
        left, right = ("(" if low_open else "["), (")" if high_open else "]")
        return f"in {left}{_num(low)}, {_num(high)}{right}"
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {_num(low)}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {_num(high)}")
    return " and ".join(parts)


def check_number(
    value: Any,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    allow_inf: bool = False,
) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``name`` and the allowed range.

    Parameters
    ----------
    value : Any
        A real number (Python or numpy scalar); booleans and strings are refused.
    name : str
        The parameter's name as the caller spelled it (``"d_min"``, ``"--beta"``).
    low, high : float, optional
        Bounds of the allowed range; ``low_open`` / ``high_open`` exclude them.
    unit : str
        Unit shown in the message (``"m"``, ``"s"``).
    allow_inf : bool
        Accept ``+-inf`` (within the bounds); NaN is always refused.
    """
    given = value

    def refused() -> ValueError:  # the message is only written for a refused value
        rng = _describe(low, high, low_open, high_open)
        what = f"a finite number{' ' + rng if rng else ''}" if not allow_inf else f"a number{' ' + rng if rng else ''}"
        return ValueError(f"{name} must be {what}{f' ({unit})' if unit else ''}, got {given!r}")

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        try:  # numpy 0-d arrays and the like
            import numpy as np

            if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu":
                value = value.item()
            else:
                raise refused()
        except ImportError:  # pragma: no cover
            raise refused() from None
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise refused()
    if low is not None and (v < low or (low_open and v == low)):
        raise refused()
    if high is not None and (v > high or (high_open and v == high)):
        raise refused()
    return v


def check_positive(value: Any, name: str, unit: str = "") -> float:
    """A finite number > 0."""
    return check_number(value, name, low=0.0, low_open=True, unit=unit)


def check_nonnegative(value: Any, name: str, unit: str = "") -> float:
    """A finite number >= 0."""
    return check_number(value, name, low=0.0, unit=unit)


def check_int(value: Any, name: str, *, low: int | None = None, high: int | None = None) -> int:
    """An integer (an integral float such as ``3.0`` is accepted) within ``[low, high]``."""
    rng = _describe(low, high, False, False)
    message = f"{name} must be an integer{' ' + rng if rng else ''}, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(message)
    v = float(value)
    if not math.isfinite(v) or v != int(v):
        raise ValueError(message)
    k = int(v)
    if (low is not None and k < low) or (high is not None and k > high):
        raise ValueError(message)
    return k


def check_choice(value: Any, name: str, choices) -> Any:
    """``value`` if it is one of ``choices``, else a ``ValueError`` listing them."""
    choices = tuple(choices)
    if not isinstance(value, (str, int, type(None))) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def frozen_array(value: Any, name: str, shape: tuple[int, ...] | None = None):
    """``value`` as a read-only finite float array (of ``shape`` when given), or a ``ValueError``
    naming ``name``: the array fields of the frozen records (grasps, execution targets)."""
    import numpy as np

    arr = np.array(value, dtype=float)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr
