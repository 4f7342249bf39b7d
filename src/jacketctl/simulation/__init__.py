"""Time-domain simulation: the compiled DDE kernel (:mod:`.kernel`, numba), time-varying delay
profiles (:mod:`.delay_profiles`) and response metrics (:mod:`.metrics`).

Importing this package imports no module of it: numba loads with :mod:`.kernel` only.
"""
