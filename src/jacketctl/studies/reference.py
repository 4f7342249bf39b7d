"""The source paper's published numbers (Section 5): calibration targets and reference columns.

Two uses, and no other:

* ``jacketctl calibrate`` (:mod:`jacketctl.studies.calibrate`) **fits** the model's free constants
  (wave-force scale, floor mode shapes) to ``PAPER_TABLE``'s "no control" floors and "SFC
  tau=0" floors and force range (published SFC gain). On the calibrated preset those rows
  therefore agree with the source by construction: ``reproduce`` marks them *fitted*
  (``FITTED_ROWS`` of :mod:`jacketctl.studies.reproduce`).
* Every other value is a reference column printed next to a computed result (a
  *prediction*); no computation reads it.

Source: Zhang, Hu & Tang,
"Stabilization control for offshore steel jacket platforms with actuator
time-delays", Nonlinear Dynamics (2012), doi 10.1007/s11071-012-0559-z.
"""

from __future__ import annotations

__all__ = [
    "PAPER_TABLE",
    "PAPER_DELAY_BOUNDS_S",
    "PAPER_DELAY_BOUND_NOTE",
    "PAPER_CLAIMS",
    "PAPER_TABLE2_TAUS_S",
    "PAPER_TABLE3_TAUS_S",
]

#: Peak-to-peak floor displacements, floors 1-3 (m), and control-force range u_r (N).
#: ``None``: not reported.
PAPER_TABLE: dict[str, dict[str, object]] = {
    "no control": {"floors_pp_m": (1.3738, 1.4489, 1.5634), "control_range_n": None},
    "NLC": {"floors_pp_m": (0.3050, 0.3050, 0.3050), "control_range_n": 2.000e5},
    "DOFC": {"floors_pp_m": (0.2329, 0.2543, 0.2705), "control_range_n": 4.000e5},
    "ISMC": {"floors_pp_m": (0.2192, 0.2301, 0.2383), "control_range_n": 2.157e5},
    "SFC tau=0": {"floors_pp_m": (0.2226, 0.2434, 0.2590), "control_range_n": 0.573e5},
    "DDSFC tau=0.08": {"floors_pp_m": (0.2244, 0.2462, 0.2634), "control_range_n": 0.58106e5},
}

#: Largest delay (s) at which each controller still "works" in the source's
#: finite-length simulations (length not stated). Not an exact delay margin.
PAPER_DELAY_BOUNDS_S: dict[str, float] = {"SFC": 0.045, "DDSFC": 0.105}

PAPER_DELAY_BOUND_NOTE = (
    "the source's bounds come from simulations of unstated length; a slightly unstable "
    "loop grows slowly, so a simulated bound depends on the run length, while the exact "
    "delay margin of the linear loop does not"
)

#: The source's statements about delay (spec section 3, "Claims about delay"), as numbers
#: where it gives them: controller -> {tau_s: {"floor1_pp_m" | "control_range_n": value}}.
PAPER_CLAIMS: dict[str, dict[float, dict[str, float]]] = {
    "SFC": {0.046: {"floor1_pp_m": 3.7}},
    "DDSFC": {0.106: {"control_range_n": 1.5e6}, 0.107: {"floor1_pp_m": 0.9}},
}

#: Delays of the source's Table 2 (SFC) and Table 3 (DDSFC designed at 0.08 s), s.
PAPER_TABLE2_TAUS_S = (0.020, 0.026, 0.030, 0.040, 0.042, 0.045, 0.046)
PAPER_TABLE3_TAUS_S = (0.010, 0.016, 0.028, 0.040, 0.046, 0.070, 0.080, 0.100, 0.105, 0.106,
                       0.107)
