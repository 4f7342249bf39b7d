"""LMI solver plumbing shared by the delay-condition analyses and designs (:mod:`.lkf`, eqs.
(22), (26)-(30), and the time-varying-delay conditions of :mod:`.tvd`): argument validation,
the solver names, diagonal power-of-two balancing of the state coordinates and one cvxpy solve
with the solver's output kept off stdout.

cvxpy is imported by :func:`solve` only (when a problem is solved).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.linalg as sla

from ..io.quiet import solver_output_to_stderr
from ._inputs import plant_arrays

__all__ = ["SOLVERS", "check_number", "check_plant", "check_gain", "check_solver",
           "pow2_input_scale", "pow2_balance", "solve"]


#: cvxpy solvers the conditions may be solved with.
SOLVERS = ("CLARABEL", "SCS", "MOSEK")


def check_number(name: str, v, *, positive: bool = False, allow_zero: bool = True) -> float:
    """``v`` as a finite float >= 0 (> 0 if ``positive`` or not ``allow_zero``), else
    ValueError naming ``name``."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f) or f < 0 or (f == 0 and (positive or not allow_zero)):
        rel = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} must be finite and {rel}, got {v!r}")
    return f


def check_plant(A, B, D, *, actuators: bool = False) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """The plant (A (n, n), B (n,), D (n, N)) as validated float arrays; with ``actuators``
    B may be (n, m) for m actuators (see :func:`~._inputs.plant_arrays`)."""
    return plant_arrays(A, B, D, actuators=actuators)


def check_gain(K, n: int, m: int = 1) -> np.ndarray:
    """The state-feedback gain as ``n`` finite floats (shape (n,)), or for ``m`` actuators
    an (m, n) matrix, else ValueError."""
    try:
        K = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("K must be a real numeric array") from None
    if m > 1:
        if K.shape != (m, n) or not np.all(np.isfinite(K)):
            raise ValueError(f"K must be an {m} x {n} matrix of finite numbers (one row per "
                             f"actuator), got shape {K.shape}")
        return K
    K = K.ravel()
    if K.shape != (n,) or not np.all(np.isfinite(K)):
        raise ValueError(f"K must be {n} finite numbers, got shape {K.shape}")
    return K


def check_solver(solver) -> str:
    """The solver name, upper case, if one of :data:`SOLVERS`; else ValueError."""
    if not isinstance(solver, str) or solver.upper() not in SOLVERS:
        raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return solver.upper()


def pow2_balance(M: np.ndarray) -> np.ndarray:
    """Diagonal of T (powers of two) balancing M (matrix_balance, no permutation)."""
    _, (t, _) = sla.matrix_balance(M, permute=False, separate=True)
    return np.asarray(t, dtype=float)


def pow2_input_scale(Bs: np.ndarray):
    """The power of two beta making ||Bs beta|| ~ 1 (undone without rounding): a float for
    one input column Bs (n,), one per column, (m,), for Bs (n, m)."""
    if Bs.ndim == 2:
        return np.array([pow2_input_scale(Bs[:, j]) for j in range(Bs.shape[1])])
    return 2.0 ** -round(math.log2(np.linalg.norm(Bs))) if np.any(Bs) else 1.0


def solve(prob, solver: str) -> bool:
    """Solve cvxpy problem ``prob`` with ``solver``: True if (inaccurately) optimal."""
    import cvxpy as cp

    with warnings.catch_warnings(), solver_output_to_stderr():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        try:
            prob.solve(solver=solver)
        except cp.SolverError:
            return False
    return prob.status in ("optimal", "optimal_inaccurate")
