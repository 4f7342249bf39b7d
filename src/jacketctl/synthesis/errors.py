"""Design failures shared by the synthesis modules (SFC, DDSFC).

The CLI maps every :class:`DesignError` to exit code 3.
:class:`SoundnessError` is not a design failure but a bug: a sufficient condition
"certified" a delay at or beyond the exact delay margin, which no sound condition can do.
"""

from __future__ import annotations

__all__ = ["DesignError", "InfeasibleError", "NotConvergedError", "SoundnessError"]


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


class SoundnessError(RuntimeError):
    """A certified delay at or beyond the exact delay margin: a bug, never a result.

    Every condition of :mod:`.conditions` (and (22), and the time-varying conditions of
    :mod:`.tvd`) is sufficient for stability at the delay certified, so a certificate at
    tau >= the exact margin of the same gain proves that the condition, its solver form or
    its check is wrong. Raised instead of clamping the result to the margin.

    Attributes
    ----------
    tau : float
        The delay (s) that was certified.
    delay_margin : float
        The exact delay margin (s) of the gain.
    """

    def __init__(self, message: str, *, tau: float, delay_margin: float) -> None:
        super().__init__(message)
        self.tau = float(tau)
        self.delay_margin = float(delay_margin)
