"""Helpers the studies' analyses share: stage timing, hand groups, and two readings of the records."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Mapping, Sequence

from firmopt.prior_specs import parse_prior

__all__ = ["timed", "hand_groups", "force_closed", "v_beta"]


@contextmanager
def timed(timings: dict, name: str):
    """Add the wall time of the ``with`` block to ``timings[name]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


def hand_groups(hands: Sequence[str], rows: Sequence[Mapping]) -> list[tuple[str, list]]:
    """``[(hand, its rows), ...]`` plus ``("combined", all rows)`` when there are several hands."""
    groups = [(h, [r for r in rows if r["hand"] == h]) for h in hands]
    if len(hands) > 1:
        groups.append(("combined", list(rows)))
    return groups


def force_closed(cert: Mapping) -> bool:
    """``eps_nom > tol`` of a stored certificate."""
    return float(cert["eps_nom"]) > float(cert["tol"])


def v_beta(prior: str, beta: float) -> float:
    """The risk-adjusted friction ``CVaR_beta(mu)`` of a prior spec."""
    return float(parse_prior(prior).cvar(beta))
