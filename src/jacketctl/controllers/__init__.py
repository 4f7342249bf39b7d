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

__all__ = [
    "ActuatorLimits",
    "ControlledRun",
    "ControllerLaw",
    "ControlMetrics",
    "controller_delay_analysis",
    "measure_controller",
    "simulate_controller",
    "simulate_controller_batch",
    "state_feedback",
]
