"""Validation of the plant arrays shared by the design and analysis routines."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.platform import Platform


def plant_arrays(A, B, D, *, actuators: bool = False) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray]:
    """A (n, n), B (n,), D (n, N) as finite float arrays, or a one-line ValueError.

    B may be given as (n, 1) and D as (n,) (one force channel). With ``actuators`` (a
    routine that handles several actuators) B may be (n, m): returned (n, m) for m > 1,
    (n,) for m = 1; otherwise m > 1 is refused, naming the routine's limit.
    """
    try:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        D = np.asarray(D, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("A, B, D must be real numeric arrays") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A must be a square n x n matrix, got shape {A.shape}")
    n = A.shape[0]
    if B.ndim == 2 and B.shape[0] == n and B.shape[1] > 1:
        if not actuators:
            raise ValueError(f"B: {B.shape[1]} actuators (shape {B.shape}); this routine "
                             "handles one actuator only (B of shape (n,))")
    elif B.shape not in ((n,), (n, 1)):
        raise ValueError(f"B must have shape ({n},), ({n}, 1) or ({n}, m), got {B.shape}")
    if D.ndim == 1 and D.shape == (n,):
        D = D.reshape(n, 1)
    if D.ndim != 2 or D.shape[0] != n or D.shape[1] == 0:
        raise ValueError(f"D must have shape ({n}, N) with N >= 1, got {D.shape}")
    for name, M in (("A", A), ("B", B), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{name} must contain only finite numbers")
    return A, (B if B.ndim == 2 and B.shape[1] > 1 else B.ravel()), D


def plant_of(A, B, D, *, actuators: bool = False) -> tuple[np.ndarray, np.ndarray,
                                                           np.ndarray, Any]:
    """(A, B, D, platform) of a design's plant argument: ``A`` a
    :class:`~jacketctl.model.platform.Platform` with B, D omitted (its matrices, eq. (4)),
    or the arrays A (n, n), B (n,), D (n, N) (platform None). One-line ValueError otherwise.
    """
    if isinstance(A, Platform):
        if B is not None or D is not None:
            raise ValueError("a design from a Platform takes no B, D (give the other "
                             "arguments by keyword, e.g. mu=0.8)")
        return (*plant_arrays(*A.matrices(), actuators=actuators), A)
    if B is None or D is None:
        raise ValueError("give a Platform, or the arrays A, B and D")
    return (*plant_arrays(A, B, D, actuators=actuators), None)
