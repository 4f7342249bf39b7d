"""The bisection behind every "largest certified delay" search."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def bisect_largest(ok: Callable[[float], T | None], hi: float | None, tol: float, *,
                   start: float = 1.0, cap: float = 100.0) -> tuple[float, float, T | None]:
    """Largest tau in [0, hi] with ``ok(tau)`` not None, by bisection to ``tol`` (s).

    ``hi`` None: start at ``start`` and double while ``ok`` succeeds (up to ``cap``).
    Returns (lo, hi, the result of ``ok`` at lo or None); lo = 0 when nothing succeeded;
    lo == hi when ``ok`` still succeeded at the first upper end at or above ``cap``.
    """
    lo, best = 0.0, None
    if hi is None:
        hi = start
        while (r := ok(hi)) is not None:
            lo, best = hi, r
            if hi >= cap:  # still succeeding at the cap: report it, do not drop it
                return lo, hi, best
            hi = 2.0 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        r = ok(mid)
        if r is not None:
            lo, best = mid, r
        else:
            hi = mid
    return lo, hi, best
