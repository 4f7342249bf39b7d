"""The shapes a gain takes: one actuator's row K (n,), or an (m, n) matrix for m actuators.

Numpy only, so that every layer (synthesis, the design files, the CLI's gain reader) can
share it without loading what the design files need (scipy.io for .mat files).
"""

from __future__ import annotations

import numpy as np


def gain_array(gain) -> np.ndarray:
    """A gain as an array: one actuator's row K (n,), or an (m, n) matrix for m actuators
    (one row per actuator, u = K x). A single row, however nested ((1, n) as a .mat file or
    a cvxpy variable stores it), is the vector (n,): the one-actuator shape every m = 1
    result keeps. ValueError for more than two dimensions."""
    g = np.asarray(gain, dtype=float)
    if g.ndim > 2:
        raise ValueError(f"gain: expected a row or an (m, n) matrix, got shape {g.shape}")
    if g.ndim == 2 and g.shape[0] > 1:
        return g
    return g.ravel()


def gain_from_barred(Pb: np.ndarray, Kb) -> np.ndarray:
    """K = Kb Pb^-1 for barred (congruence-transformed) variables: Pb (n, n), Kb a row (n,)
    or (m, n); the result has Kb's shape. Solved as Pb^T K^T = Kb^T (no inverse formed).
    numpy.linalg.LinAlgError when Pb is exactly singular."""
    Kb = gain_array(Kb)
    if Kb.ndim == 1:
        return np.linalg.solve(Pb.T, Kb)
    return np.linalg.solve(Pb.T, Kb.T).T
