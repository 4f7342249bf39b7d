"""Controller synthesis: SFC (Proposition 1, eq. (8)) and DDSFC (Propositions 2-3, eqs. (13),
(22), (26)-(30)), each with an independent certificate check (:mod:`.certificates`).

cvxpy is imported only by the design modules, never by :mod:`.certificates`.
"""
