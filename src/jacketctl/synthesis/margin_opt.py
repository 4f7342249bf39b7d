"""Delay-margin-optimal state feedback under a performance floor (nonsmooth optimisation).

Maximising the exact delay margin alone is ill-posed here (A is Hurwitz, K = 0 tolerates
every delay). The problem solved is::

    maximise   tau_m(K)                      exact delay margin, s (:func:`delay_margin`)
    subject to alpha(A + B K) <= alpha_ref   decay rate at least the reference's (1/s)
               a_j(K) <= factor a_j(K_ref)   tau = 0 floor amplitudes, every floor j

with K_ref the SFC gain of (8). a_j is a **linear proxy** of the tau = 0 peak-to-peak floor
amplitude under the wave force: the steady-state response of the closed loop
x' = (A + B K) x + D f_ext(t) to the external part f_ext(t) = f(0, t) of the preset's
Morison force (periodic at the wave frequency; its first :data:`N_HARMONICS` harmonics, by
FFT of one period), y = C x, peak to peak on a fine grid of the period. It leaves out the
motion-dependent (hydrodynamic damping) part of f; the simulated amplitudes of the final
design are reported next to it (:mod:`jacketctl.studies.delay_conditions`).

Method: tau_m(K) is the minimum over gain crossings of (phase / frequency) and jumps when
crossings appear, so it is nonsmooth. Nelder-Mead (derivative free) on the exact penalty

    J(theta) = -min(tau_m, TAU_CAP)
               + rho [max(0, (alpha - alpha_ref) / |alpha_ref|)
                      + max(0, max_j a_j / a_j,ref - factor)]

(relative violations, rho = :data:`PENALTY` s), from several starts (K_ref, the given extra
starts, and :data:`N_RANDOM` perturbations of K_ref drawn with a fixed seed), in the scaled
gain coordinates theta = K T / beta (T, beta as in the LMI designs, so every coordinate is
O(1)); the best feasible point wins. Deterministic: fixed seed, fixed iteration limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize

from ..analysis.margin import NotStabilisingError, delay_margin
from ._inputs import plant_arrays

__all__ = [
    "MarginOptimalDesign",
    "WaveProxy",
    "design_margin_optimal",
    "N_HARMONICS",
    "PENALTY",
    "TAU_CAP",
]

N_HARMONICS = 8
PENALTY = 10.0  # s per unit relative constraint violation (exact penalty weight)
TAU_CAP = 10.0  # s: a delay-independent loop counts as this margin
N_RANDOM = 4
SEED = 20240607


@dataclass(frozen=True)
class WaveProxy:
    """Harmonics of the external force f(0, t) over one wave period (linear proxy).

    ``omega`` (rad/s) is the wave frequency, ``F`` (H + 1, N) complex: f(0, t) =
    Re sum_k F_k e^{j k omega t} (F_0 real, the mean, from the current); ``C`` (n_out, n)
    the floor outputs (m).
    """

    omega: float
    F: np.ndarray
    C: np.ndarray

    @classmethod
    def from_force(cls, force, C, omega: float, n_harmonics: int = N_HARMONICS,
                   n_samples: int = 256) -> WaveProxy:
        """Sample ``force.evaluate(t, 0)`` on one period 2 pi / omega and keep the harmonics."""
        C = np.atleast_2d(np.asarray(C, dtype=float))
        n = C.shape[1]
        T = 2.0 * math.pi / omega
        t = np.arange(n_samples) * T / n_samples
        f = np.asarray(force.evaluate(t, np.zeros((n_samples, n))), dtype=float)
        Fh = np.fft.rfft(f, axis=0) / n_samples
        Fh[1:] *= 2.0  # one-sided amplitudes
        return cls(float(omega), Fh[: n_harmonics + 1].copy(), C)

    def amplitudes(self, A, B, D, K, n_grid: int = 512) -> np.ndarray:
        """Peak-to-peak (m) of each floor in the steady state of the tau = 0 loop."""
        Acl = np.asarray(A, dtype=float) + np.outer(B, K)
        n = Acl.shape[0]
        Y = []
        for k in range(self.F.shape[0]):
            X = np.linalg.solve(1j * k * self.omega * np.eye(n) - Acl, np.asarray(D) @ self.F[k])
            Y.append(self.C @ X)
        Y = np.array(Y)  # (H + 1, n_out)
        ph = np.exp(1j * np.outer(np.arange(Y.shape[0]), np.linspace(0, 2 * np.pi, n_grid,
                                                                      endpoint=False)))
        y = np.real(Y.T @ ph)  # (n_out, n_grid)
        return y.max(axis=1) - y.min(axis=1)


@dataclass(frozen=True)
class MarginOptimalDesign:
    """Result of :func:`design_margin_optimal`.

    Attributes
    ----------
    gain : ndarray (n,)
        K (N per unit state).
    delay_margin_s : float or None
        Its exact delay margin (s); None: stable for every delay.
    abscissa : float
        alpha(A + B K), 1/s (decay rate -alpha).
    abscissa_ref : float
        alpha of the reference gain (the constraint: abscissa <= abscissa_ref).
    amplitudes_m, amplitudes_ref_m : ndarray (n_out,)
        Proxy tau = 0 floor amplitudes (m) of K and of the reference.
    factor : float
        Allowed amplitude ratio.
    feasible : bool
        Both constraints hold at ``gain``.
    ref_margin_s : float or None
        The reference gain's exact margin (s).
    starts : tuple of (start index, final margin or nan if infeasible, evaluations)
    solve_s : float
        Wall time (s).
    """

    gain: np.ndarray
    delay_margin_s: float | None
    abscissa: float
    abscissa_ref: float
    amplitudes_m: np.ndarray
    amplitudes_ref_m: np.ndarray
    factor: float
    feasible: bool
    ref_margin_s: float | None
    starts: tuple[tuple[int, float, int], ...]
    solve_s: float


def _abscissa(A, B, K) -> float:
    return float(np.max(np.linalg.eigvals(A + np.outer(B, K)).real))


def design_margin_optimal(
    A,
    B,
    D,
    K_ref,
    proxy: WaveProxy,
    *,
    factor: float = 1.1,
    extra_starts: Sequence = (),
    n_random: int = N_RANDOM,
    seed: int = SEED,
    max_evals: int = 3000,
) -> MarginOptimalDesign:
    """Maximise the exact delay margin of K over the performance floor (module docstring).

    Parameters
    ----------
    A, B, D : arrays (n, n), (n,), (n, N)
        Plant of eq. (3).
    K_ref : array (n,)
        Reference gain (the SFC of (8)): decay rate and amplitudes it sets are the floor.
    proxy : WaveProxy
        External wave force harmonics and floor outputs.
    factor : float
        Allowed ratio of the proxy floor amplitudes to the reference's, >= 1.
    extra_starts : sequence of gains
        More starting points (e.g. the DDSFC gain).
    n_random, seed : int
        Random perturbations of K_ref as further starts (numpy Generator with ``seed``).
    max_evals : int
        Nelder-Mead function evaluations per start.

    Raises
    ------
    ValueError
        Invalid arguments, or K_ref does not stabilise A + B K.
    """
    A, B, D = plant_arrays(A, B, D)  # one actuator (B (n,)): m > 1 refused in one line
    n = A.shape[0]
    K_ref = np.asarray(K_ref, dtype=float).ravel()
    if K_ref.shape != (n,) or not np.all(np.isfinite(K_ref)):
        raise ValueError(f"K_ref must be {n} finite numbers")
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not (
        math.isfinite(factor) and factor >= 1.0
    ):
        raise ValueError(f"factor must be a finite number >= 1, got {factor!r}")
    for name, v in (("n_random", n_random), ("max_evals", max_evals)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
    alpha_ref = _abscissa(A, B, K_ref)
    if not alpha_ref < 0:
        raise ValueError(f"K_ref does not stabilise A + B K (abscissa {alpha_ref:.3g} 1/s)")
    amp_ref = proxy.amplitudes(A, B, D, K_ref)
    t0 = time.perf_counter()

    # Scaled coordinates: theta = K T / beta (T from balancing A, beta a power of two).
    _, (tb, _) = sla.matrix_balance(A, permute=False, separate=True)
    tb = np.asarray(tb, dtype=float)
    Bs = B / tb
    beta = 2.0 ** -round(math.log2(np.linalg.norm(Bs)))

    def gain(theta):
        return beta * np.asarray(theta) / tb

    def evaluate(K) -> tuple[float, float, float, np.ndarray]:
        """(margin capped, relative decay violation, amplitude violation, amplitudes)."""
        alpha = _abscissa(A, B, K)
        if not alpha < 0:
            return 0.0, alpha / abs(alpha_ref) + 1.0, math.inf, np.full(amp_ref.shape, np.inf)
        try:
            dm = delay_margin(A, B, K)
        except (NotStabilisingError, ValueError):
            dm = 0.0
        dm = TAU_CAP if dm is None else min(dm, TAU_CAP)
        amp = proxy.amplitudes(A, B, D, K)
        v_alpha = max(0.0, (alpha - alpha_ref) / abs(alpha_ref))
        v_amp = max(0.0, float(np.max(amp / amp_ref)) - factor)
        return dm, v_alpha, v_amp, amp

    def J(theta) -> float:
        K = gain(theta)
        dm, va, vp, _ = evaluate(K)
        if not math.isfinite(vp):
            return PENALTY * (1.0 + va)
        return -dm + PENALTY * (va + vp)

    rng = np.random.default_rng(seed)
    th_ref = K_ref * tb / beta
    starts = [th_ref] + [np.asarray(k, dtype=float).ravel() * tb / beta for k in extra_starts]
    starts += [th_ref * (1.0 + 0.3 * rng.standard_normal(n)) for _ in range(n_random)]
    best_K, best_dm = K_ref, -math.inf
    log: list[tuple[int, float, int]] = []
    for i, th0 in enumerate(starts):
        # Simplex scaled to the start (initial steps of 10 % of each coordinate).
        step = 0.1 * np.maximum(np.abs(th0), 0.05 * np.max(np.abs(th0)))
        simplex = np.vstack([th0] + [th0 + step[j] * np.eye(n)[j] for j in range(n)])
        res = minimize(J, th0, method="Nelder-Mead",
                       options={"initial_simplex": simplex, "maxfev": max_evals,
                                "xatol": 1e-6, "fatol": 1e-7})
        # A restart from the end point (a collapsed simplex is a known Nelder-Mead failure).
        th = res.x
        step = 0.05 * np.maximum(np.abs(th), 0.05 * np.max(np.abs(th)))
        simplex = np.vstack([th] + [th + step[j] * np.eye(n)[j] for j in range(n)])
        res2 = minimize(J, th, method="Nelder-Mead",
                        options={"initial_simplex": simplex, "maxfev": max_evals,
                                 "xatol": 1e-7, "fatol": 1e-8})
        K = gain(res2.x)
        dm, va, vp, _ = evaluate(K)
        feas = va == 0.0 and vp == 0.0
        log.append((i, dm if feas else float("nan"), int(res.nfev + res2.nfev)))
        if feas and dm > best_dm:
            best_K, best_dm = K, dm
    dm_best = delay_margin(A, B, best_K)
    _, va, vp, amp = evaluate(best_K)
    return MarginOptimalDesign(
        gain=np.asarray(best_K, dtype=float), delay_margin_s=dm_best,
        abscissa=_abscissa(A, B, best_K), abscissa_ref=alpha_ref, amplitudes_m=amp,
        amplitudes_ref_m=amp_ref, factor=float(factor), feasible=(va == 0.0 and vp == 0.0),
        ref_margin_s=delay_margin(A, B, K_ref), starts=tuple(log),
        solve_s=time.perf_counter() - t0,
    )
