"""A one-entry memo for CasADi callbacks: Ipopt asks the value and its derivatives at one point."""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["LastCall"]


class LastCall:
    """``fn(*arrays)``, recomputed only when the arrays differ from those of the previous call."""

    def __init__(self, fn: Callable):
        self.fn, self.arrays, self.result = fn, None, None

    def __call__(self, *arrays: np.ndarray):
        if self.arrays is None or any(not np.array_equal(a, b) for a, b in zip(arrays, self.arrays)):
            self.arrays, self.result = tuple(np.array(a, copy=True) for a in arrays), self.fn(*arrays)
        return self.result
