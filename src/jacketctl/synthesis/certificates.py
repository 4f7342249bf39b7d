"""Independent (numpy-only) checks of the design certificates, eqs. (8), (13), (22).

A solver's "optimal" status is not a proof. These functions rebuild the matrix
inequality at the returned point and test it with eigenvalues:

* a variable meant to be positive definite must have its smallest eigenvalue above
  ``pd_rtol`` times its largest;
* the symmetrised left-hand side M of the inequality must satisfy
  ``max eig(M) < -margin_rtol * ||M||_2`` (default 1e-8): strictly negative with a
  margin relative to its size, so rounding cannot turn a boundary point into a proof;
* the gain K must make A + B K Hurwitz.

Shapes: A (n, n), B (n,), D (n, N), K and Kb (n,), P-type matrices (n, n).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..io.shapes import gain_array, gain_from_barred

__all__ = [
    "CertificateCheck",
    "lmi8",
    "lmi13",
    "lmi22",
    "check_sfc",
    "check_ddsfc",
    "check_ddsfc_barred",
]

MARGIN_RTOL = 1e-8
PD_RTOL = 1e-12


@dataclass(frozen=True)
class CertificateCheck:
    """Outcome of an independent certificate check.

    Attributes
    ----------
    certified : bool
        Every test passed.
    lmi_max_eig : float
        Largest eigenvalue of the symmetrised left-hand side of the inequality.
    lmi_norm : float
        Its spectral norm (the scale of the margin test).
    min_eigs : dict
        Smallest eigenvalue of each variable that must be positive definite.
    closed_loop_abscissa : float
        max Re eig(A + B K) (1/s); must be < 0.
    reasons : tuple of str
        Why it failed (empty when certified).
    """

    certified: bool
    lmi_max_eig: float
    lmi_norm: float
    min_eigs: dict = field(default_factory=dict)
    closed_loop_abscissa: float = float("nan")
    reasons: tuple[str, ...] = ()


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * (M + M.T)


def _arrays(A, B, D):
    """A (n, n), B as a matrix (n, m) (m = 1: the column of B (n,)), D (n, N)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float)
    B = B.reshape(n, 1) if B.ndim < 2 else B.reshape(n, -1)
    D = np.asarray(D, dtype=float).reshape(n, -1)
    return A, B, D


def _bk(B: np.ndarray, K) -> np.ndarray:
    """B K (n, n) for B (n, m) and a gain K of m rows ((n,) or (1, n) for m = 1)."""
    return B @ np.asarray(K, dtype=float).reshape(B.shape[1], B.shape[0])


def lmi8(A, B, D, Pb, Kb, mu: float) -> np.ndarray:
    """Left-hand side of (8): ``[[A Pb + Pb A^T + B Kb + Kb^T B^T, D, mu Pb], [*, -I, 0],
    [*, *, -I]]``, size (2 n + N)."""
    A, B, D = _arrays(A, B, D)
    n, N = D.shape
    Pb = np.asarray(Pb, dtype=float)
    BK = _bk(B, Kb)
    Z = np.zeros
    return np.block(
        [
            [A @ Pb + Pb @ A.T + BK + BK.T, D, mu * Pb],
            [D.T, -np.eye(N), Z((N, n))],
            [mu * Pb, Z((n, N)), -np.eye(n)],
        ]
    )


def lmi22(A, B, D, K, P, Q, R, tau: float, mu: float) -> np.ndarray:
    """Left-hand side of (22) in the original variables (P, Q, R) for a fixed gain K."""
    A, B, D = _arrays(A, B, D)
    n, N = D.shape
    P, Q, R = (np.asarray(M, dtype=float) for M in (P, Q, R))
    BK = _bk(B, K)
    Z = np.zeros
    I = np.eye(n)
    return np.block(
        [
            [P @ A + A.T @ P + Q - R, P @ BK + R, P @ D, tau * A.T @ R, mu * I],
            [(P @ BK + R).T, -Q - R, Z((n, N)), tau * BK.T @ R, Z((n, n))],
            [(P @ D).T, Z((N, n)), -np.eye(N), tau * D.T @ R, Z((N, n))],
            [tau * R @ A, tau * R @ BK, tau * R @ D, -R, Z((n, n))],
            [mu * I, Z((n, n)), Z((n, N)), Z((n, n)), -I],
        ]
    )


def lmi13(A, B, D, Pb, Qb, Rb, Kb, tau: float, mu: float, S=None) -> np.ndarray:
    """Left-hand side of (13) in the barred variables; with ``S`` given, of (26)
    (``-S`` in place of ``-Pb Rb^-1 Pb``)."""
    A, B, D = _arrays(A, B, D)
    n, N = D.shape
    Pb, Qb, Rb = (np.asarray(M, dtype=float) for M in (Pb, Qb, Rb))
    BK = _bk(B, Kb)
    S = Pb @ np.linalg.solve(Rb, Pb) if S is None else np.asarray(S, dtype=float)
    Lam = A @ Pb + Pb @ A.T + Qb - Rb
    Z = np.zeros
    return np.block(
        [
            [Lam, BK + Rb, D, tau * Pb @ A.T, mu * Pb],
            [(BK + Rb).T, -Qb - Rb, Z((n, N)), tau * BK.T, Z((n, n))],
            [D.T, Z((N, n)), -np.eye(N), tau * D.T, Z((N, n))],
            [tau * A @ Pb, tau * BK, tau * D, -S, Z((n, n))],
            [mu * Pb, Z((n, n)), Z((n, N)), Z((n, n)), -np.eye(n)],
        ]
    )


def _gain(Pb: np.ndarray, Kb) -> np.ndarray | None:
    """K = Kb Pb^-1 (a row (n,) for one actuator, (m, n) for m), or None when Pb is exactly
    singular (the check then fails)."""
    try:
        return gain_from_barred(Pb, Kb)
    except np.linalg.LinAlgError:
        return None


def _finish(M, pds: dict, A, B, K, margin_rtol: float, pd_rtol: float) -> CertificateCheck:
    reasons = []
    if K is None:
        # A singular Pb is no certificate; say so instead of raising LinAlgError.
        e = np.linalg.eigvalsh(_sym(np.asarray(pds["P"], dtype=float)))
        ev = np.linalg.eigvalsh(_sym(M)) if np.all(np.isfinite(M)) else np.array([np.nan])
        return CertificateCheck(False, float(ev[-1]), float(np.max(np.abs(ev))),
                                {"P": float(e[0])}, float("nan"),
                                ("P is singular: K = Kb P^-1 is undefined",))
    if not all(np.all(np.isfinite(np.asarray(v))) for v in (M, K, *pds.values())):
        return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"),
                                ("certificate has non-finite entries",))
    Ms = _sym(M)
    ev = np.linalg.eigvalsh(Ms)
    lmax = float(ev[-1])
    norm = float(np.max(np.abs(ev)))
    if not lmax < -margin_rtol * norm:
        reasons.append(
            f"matrix inequality not strict: max eig {lmax:.3e} >= -{margin_rtol:g} x norm "
            f"{norm:.3e}"
        )
    mins = {}
    for name, X in pds.items():
        e = np.linalg.eigvalsh(_sym(np.asarray(X, dtype=float)))
        mins[name] = float(e[0])
        if not e[0] > pd_rtol * max(abs(e[-1]), np.finfo(float).tiny):
            reasons.append(f"{name} is not positive definite (min eig {e[0]:.3e})")
    A, B, _ = _arrays(A, B, np.zeros((np.asarray(A).shape[0], 1)))
    acl = A + _bk(B, K)
    alpha = float(np.max(np.linalg.eigvals(acl).real))
    if not alpha < 0:
        reasons.append(f"A + B K is not Hurwitz (spectral abscissa {alpha:.3e} 1/s)")
    return CertificateCheck(not reasons, lmi_max_eig=lmax, lmi_norm=norm, min_eigs=mins,
                            closed_loop_abscissa=alpha, reasons=tuple(reasons))


def check_sfc(A, B, D, Pb, Kb, mu: float, *, margin_rtol: float = MARGIN_RTOL,
              pd_rtol: float = PD_RTOL) -> CertificateCheck:
    """Check (8) at (Pb, Kb) and that K = Kb Pb^-1 stabilises A + B K."""
    Pb = np.asarray(Pb, dtype=float)
    Kb = gain_array(Kb)
    with np.errstate(all="ignore"):  # non-finite input is reported, not warned about
        K = _gain(Pb, Kb) if np.all(np.isfinite(Pb)) else np.full(Kb.shape, np.nan)
        M = lmi8(A, B, D, Pb, Kb, mu)
    return _finish(M, {"P": Pb}, A, B, K, margin_rtol, pd_rtol)


def check_ddsfc(A, B, D, K, P, Q, R, tau: float, mu: float, *, margin_rtol: float = MARGIN_RTOL,
                pd_rtol: float = PD_RTOL) -> CertificateCheck:
    """Check (22) at (P, Q, R) for the fixed gain K (original variables)."""
    with np.errstate(all="ignore"):  # non-finite input is reported, not warned about
        M = lmi22(A, B, D, K, P, Q, R, tau, mu)
    return _finish(M, {"P": P, "Q": Q, "R": R}, A, B, gain_array(K),
                   margin_rtol, pd_rtol)


def check_ddsfc_barred(A, B, D, Pb, Qb, Rb, Kb, tau: float, mu: float, *,
                       margin_rtol: float = MARGIN_RTOL,
                       pd_rtol: float = PD_RTOL) -> CertificateCheck:
    """Check (13) pointwise at a (Pb, Qb, Rb, Kb) iterate."""
    Pb = np.asarray(Pb, dtype=float)
    Kb = gain_array(Kb)
    with np.errstate(all="ignore"):  # non-finite input is reported, not warned about
        K = _gain(Pb, Kb) if np.all(np.isfinite(Pb)) else np.full(Kb.shape, np.nan)
        try:
            M = lmi13(A, B, D, Pb, Qb, Rb, Kb, tau, mu)
        except np.linalg.LinAlgError:  # singular Rb in -Pb Rb^-1 Pb
            return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"),
                                    ("R is singular: -Pb Rb^-1 Pb is undefined",))
    return _finish(M, {"P": Pb, "Q": Qb, "R": Rb}, A, B, K, margin_rtol, pd_rtol)
