"""The delay bound found by simulation: the one rule of ``reproduce`` and ``delays``.

"Still working" at delay tau: the run does not diverge and every floor's peak-to-peak
amplitude stays within 10 % (:data:`SIM_BOUND_RTOL`) of the tau = 0 level. The simulated
bound is the largest delay of the grid up to which every run of the scan still works.

The scan (:func:`scan_simulated_bound`) does not stop at a delay derived from the exact
margin: it walks up a coarse grid (``coarse_factor`` x the grid step) until the first run
leaves the band, then refines the last coarse interval to the grid step. It stops at a stated
cap (:func:`scan_cap`: 2 x the exact margin, or :data:`DEFAULT_CAP_S` for a loop with no
finite margin); when nothing failed up to the cap, the bound is reported as "beyond the scan"
(``beyond_scan``), with the cap, not as a number the loop was found to fail at.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["SIM_BOUND_RTOL", "SCAN_CAP_FACTOR", "DEFAULT_CAP_S", "COARSE_FACTOR",
           "SimulatedBound", "still_working", "bound_from_rows", "scan_cap",
           "scan_simulated_bound"]

SIM_BOUND_RTOL = 0.10  # "still working": amplitudes within 10 % of the tau = 0 level
SCAN_CAP_FACTOR = 2.0  # the scan stops at 2 x the exact margin ...
DEFAULT_CAP_S = 0.5  # ... or here (s) when the loop has no finite margin
COARSE_FACTOR = 5  # coarse step = 5 grid steps


def still_working(row: dict[str, Any], ref_floors: Sequence[float]) -> bool:
    """True if the run ``row`` (keys ``diverged``, ``floors_pp_m``) did not diverge and its
    floor amplitudes (m) are all within :data:`SIM_BOUND_RTOL` of ``ref_floors`` (m)."""
    if row["diverged"]:
        return False
    amp = np.asarray(row["floors_pp_m"], dtype=float)
    ref = np.asarray(ref_floors, dtype=float)
    return bool(np.all(np.isfinite(amp)) and np.all(np.abs(amp / ref - 1.0) <= SIM_BOUND_RTOL))


def bound_from_rows(rows: Sequence[dict[str, Any]], ref_floors: Sequence[float]) -> float | None:
    """Largest ``tau_s`` (s) up to which every row (sorted by delay) still works; None if
    the first one fails already."""
    last = None
    for r in sorted(rows, key=lambda r: r["tau_s"]):
        if not still_working(r, ref_floors):
            break
        last = float(r["tau_s"])
    return last


def scan_cap(delay_margin_s: float | None) -> float:
    """The scan's cap (s): :data:`SCAN_CAP_FACTOR` x the exact margin, or
    :data:`DEFAULT_CAP_S` when there is none."""
    if delay_margin_s is None or not math.isfinite(delay_margin_s) or delay_margin_s <= 0:
        return DEFAULT_CAP_S
    return SCAN_CAP_FACTOR * float(delay_margin_s)


@dataclass
class SimulatedBound:
    """Result of :func:`scan_simulated_bound` (delays in s).

    ``bound_s``: largest grid delay up to which every scanned run still works (None: the
    first one failed); ``beyond_scan``: nothing failed up to ``cap_s`` (then ``bound_s`` is
    the last delay scanned, a lower bound only); ``first_failure_s``: the smallest scanned
    delay that failed (None if none did); ``rows``: every run of the scan.
    """

    bound_s: float | None
    beyond_scan: bool
    first_failure_s: float | None
    cap_s: float
    grid_step_s: float
    coarse_step_s: float
    rows: list[dict[str, Any]] = field(default_factory=list, repr=False)

    def describe(self) -> str:
        """The bound for a table cell, e.g. ``"0.103 s"`` or ``"beyond the scan (> 0.2 s)"``."""
        if self.beyond_scan:
            return f"beyond the scan (no failure up to {self.cap_s:.3g} s)"
        if self.bound_s is None:
            return "none (fails at the first delay)"
        return f"{self.bound_s:.3f} s"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (without the rows)."""
        return {"bound_s": self.bound_s, "beyond_scan": self.beyond_scan,
                "first_failure_s": self.first_failure_s, "cap_s": self.cap_s,
                "grid_step_s": self.grid_step_s, "coarse_step_s": self.coarse_step_s,
                "runs": len(self.rows), "rtol": SIM_BOUND_RTOL}


def scan_simulated_bound(run: Callable[[list[float]], list[dict[str, Any]]],
                         ref_floors: Sequence[float], *, grid_step_s: float, cap_s: float,
                         coarse_factor: int = COARSE_FACTOR, chunk: int = 8) -> SimulatedBound:
    """The simulated delay bound (module docstring).

    Parameters
    ----------
    run : callable
        ``run(taus)`` simulates the loop at each delay of ``taus`` (s) and returns one row per
        delay, in order, with keys ``diverged`` (bool) and ``floors_pp_m`` (3 floats, m).
    ref_floors : sequence of float
        The tau = 0 floor amplitudes (m).
    grid_step_s : float
        Grid step (s), > 0; the coarse step is ``coarse_factor`` x it.
    cap_s : float
        Largest delay scanned (s) (:func:`scan_cap`).
    chunk : int
        Coarse delays simulated per call of ``run`` (one batch).
    """
    step = float(grid_step_s)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"grid_step_s must be > 0, got {grid_step_s!r}")
    if not (math.isfinite(cap_s) and cap_s >= step):
        raise ValueError(f"cap_s must be >= the grid step, got {cap_s!r}")
    if int(coarse_factor) < 1 or int(chunk) < 1:
        raise ValueError("coarse_factor and chunk must be >= 1")
    coarse = int(coarse_factor) * step
    n_coarse = int(math.ceil(cap_s / coarse - 1e-9))
    grid = [round(k * coarse, 9) for k in range(1, n_coarse + 1)]
    rows: list[dict[str, Any]] = []
    last_ok, fail = 0.0, None
    for i in range(0, len(grid), int(chunk)):
        taus = grid[i:i + int(chunk)]
        got = run(taus)
        for t, r in zip(taus, got, strict=True):
            rows.append({**r, "tau_s": t})
        for t, r in zip(taus, got, strict=True):
            if not still_working(r, ref_floors):
                fail = t
                break
            last_ok = t
        if fail is not None:
            break
    if fail is None:
        return SimulatedBound(last_ok, True, None, float(cap_s), step, coarse, rows)
    fine = [round(last_ok + k * step, 9) for k in range(1, int(coarse_factor))]
    fine = [t for t in fine if t < fail - step / 2]
    if fine:
        got = run(fine)
        for t, r in zip(fine, got, strict=True):
            rows.append({**r, "tau_s": t})
            if still_working(r, ref_floors):
                last_ok = t
            else:
                fail = t
                break
    # Every delay up to last_ok (on the coarse grid below it, then the fine grid) worked.
    return SimulatedBound(last_ok if last_ok > 0 else None, False, fail, float(cap_s), step,
                          coarse, rows)
