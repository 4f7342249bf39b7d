"""Design failures shared by the synthesis modules (SFC, DDSFC).

The CLI maps every :class:`DesignError` to exit code 3.
"""

from __future__ import annotations

__all__ = ["DesignError", "InfeasibleError", "NotConvergedError"]


class DesignError(RuntimeError):
    """A design did not produce a certified gain."""


class InfeasibleError(DesignError):
    """The (convex) design problem is infeasible: no certificate exists in its class."""


class NotConvergedError(DesignError):
    """An iterative design stopped without a certificate.

    Attributes
    ----------
    best_residual : float
        Smallest complementarity residual reached (for the CCL of eq. (29):
        Tr(Sbar S + Lbar Pb + Mbar Rb) - 3 n, zero exactly when (28) holds).
    iterations : int
        Iterations performed.
    """

    def __init__(self, message: str, *, best_residual: float, iterations: int) -> None:
        super().__init__(message)
        self.best_residual = float(best_residual)
        self.iterations = int(iterations)
