"""Controller library: one protocol (:mod:`.base`), one module per controller family.

Importing this package imports numpy only; the LMI designs import cvxpy when called.
"""

from .base import (
    ActuatorLimits,
    ControlledRun,
    ControllerLaw,
    ControlMetrics,
    controller_delay_analysis,
    measure_controller,
    simulate_controller,
    simulate_controller_batch,
    state_feedback,
)
from .predictor import (
    PredictorController,
    mismatch_analysis,
    simulate_predictor,
    simulate_predictor_batch,
)

__all__ = [
    "ActuatorLimits",
    "ControlledRun",
    "ControllerLaw",
    "ControlMetrics",
    "PredictorController",
    "controller_delay_analysis",
    "measure_controller",
    "mismatch_analysis",
    "simulate_controller",
    "simulate_controller_batch",
    "simulate_predictor",
    "simulate_predictor_batch",
    "state_feedback",
]
