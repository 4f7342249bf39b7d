"""Exact frequency responses and H-infinity norms of the delayed closed loop.

Conventions (docs/frequency.md): the plant of eq. (3), x' = A x + B u(t - tau) + D f, with
the control law u = +K x (no minus sign), so the loop transfer is

    L(s) = K (sI - A)^{-1} B                                  (critical point +1)

and the closed loop's characteristic function is det(sI - A) (1 - L(s) e^{-s tau}) (see
:mod:`jacketctl.analysis.margin`). The delay enters exactly, as e^{-j w tau}: no Pade
approximation anywhere.

Closed-loop responses to a harmonic modal force f = F e^{j w t} (F (N,), units of f in
eq. (3)) with a frequency-dependent gain row k(j w) (u = k X in the Laplace domain)::

    X = (j w I - A - B e^{-j w tau} k(j w))^{-1} D F          (n x N per unit F)

* ``floors``  y = C X (m per unit f), C = ``platform.output_matrix()``;
* ``accel``   absolute floor accelerations (m/s^2 per unit f). The base is fixed, so absolute
  equals relative. C reads displacement states only (C B = 0, C D = 0, checked), so
  y' = C x' = C A x and y'' = C A x' = C A (A x + B u(t - tau) + D f): the rows C A (A X +
  B U + D F). In steady state this equals -w^2 C X (tests check both);
* ``control`` the force as applied, u(t - tau): U = e^{-j w tau} k X (N per unit f);
* ``stroke``  TMD stroke zT - xd = s X (m per unit f).

The gain row k(j w) is K for a static gain, the augmented Ka of a dynamic LTI law
(:func:`frequency_response_loop`, state X = [x; xc], the delay on the actuator channel) and,
for the predictor u = K [e^{A h} x + int_{t-h}^t e^{A (t - s)} B u(s) ds] (assumed delay h),
the Laplace transform of the law (zero initial data):

    U (1 - K int_0^h e^{A th} B e^{-s th} d th) = K e^{A h} X,
    int_0^h e^{(A - sI) th} d th = (sI - A)^{-1} (I - e^{A h} e^{-s h}),

so k(s) = K e^{A h} / F(s), F(s) = 1 - L0(s) + e^{-s h} L1(s), L0 = K (sI - A)^{-1} B,
L1 = K (sI - A)^{-1} e^{A h} B; det(sI - A - B e^{-s tau} k) F = det(sI - A) (F - e^{-s
tau} L1), the predictor's characteristic function (P2) of
:mod:`jacketctl.controllers.predictor`.

The H-infinity norm (:func:`peak_gains`) of each SISO channel and the largest singular value
of each MIMO block (one output group, all force inputs) is the peak over 0 <= w <= w_max of
a fine log-spaced sweep plus the frequencies of the rightmost characteristic roots and the
poles, each local maximum refined by bounded Brent search: no sweep point exceeds the
reported peak. An unstable loop has no norm (``None``).

Only numpy and scipy are imported (scipy.optimize inside the refinement): this module backs
a light CLI command. It takes matrices, not controller objects.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..io.tables import frame
from .margin import augmented_realisation, characteristic_roots, loop_stability

__all__ = [
    "OUTPUT_GROUPS",
    "FrequencyResponse",
    "ChannelPeak",
    "HinfNorms",
    "loop_transfer",
    "state_response",
    "input_columns",
    "default_band",
    "frequency_response",
    "frequency_response_loop",
    "frequency_response_predictor",
    "predictor_gain_row",
    "predictor_characteristic_mismatch",
    "predictor_loop_stable",
    "augmented_loop",
    "peak_gains",
    "hinf_norms",
    "hinf_norms_loop",
    "hinf_norms_predictor",
]

#: The output groups, in this order; their names are the key stems of the time-domain
#: metrics (``floors``, ``control``, ``stroke``) plus ``accel``.
OUTPUT_GROUPS = ("floors", "accel", "control", "stroke")

#: Largest w tau (rad) for which the rightmost characteristic roots seed the sweep.
_ROOT_REACH = 96.0

#: Points of the log-spaced sweep of :func:`peak_gains` (before refinement).
DEFAULT_POINTS = 4000


def _as_omega(omega) -> np.ndarray:
    w = np.atleast_1d(np.asarray(omega, dtype=float)).reshape(-1)
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("omega: frequencies must be finite and >= 0 rad/s")
    return w


def _tau(tau) -> float:
    t = float(tau)
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"tau: must be a finite delay >= 0 s, got {tau!r}")
    return t


def loop_transfer(A, B, K, omega) -> np.ndarray:
    """L(j w) = K (j w I - A)^{-1} B (complex, shape (M,)) at the frequencies ``omega``
    (rad/s, (M,)); A (n, n), B (n,), K (n,). The delay-free loop: the delay multiplies it by
    e^{-j w tau} (critical point +1). For m actuators (B (n, m), K (m, n)) the m x m loop
    matrices, shape (M, m, m) (a common delay: instability where an eigenvalue of
    e^{-j w tau} L(j w) reaches +1)."""
    A = np.asarray(A, dtype=float)
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:
        Bm, Km = _mimo(A, B, K)
        w = _as_omega(omega)
        n = A.shape[0]
        Mx = (1j * w)[:, None, None] * np.eye(n) - A[None]
        return Km[None] @ np.linalg.solve(Mx, np.broadcast_to(Bm.astype(complex),
                                                               (w.size, *Bm.shape)))
    B = np.asarray(B, dtype=float).reshape(-1)
    K = np.asarray(K, dtype=float).reshape(-1)
    w = _as_omega(omega)
    n = A.shape[0]
    out = np.empty(w.size, dtype=complex)
    for i, wi in enumerate(w):
        out[i] = K @ np.linalg.solve(1j * wi * np.eye(n) - A, B.astype(complex))
    return out


def _mimo(A, B, K) -> tuple[np.ndarray, np.ndarray]:
    """B (n, m) and K (m, n) of m > 1 actuators as float arrays, or a one-line ValueError."""
    n = np.asarray(A).shape[0]
    B = np.asarray(B, dtype=float)
    m = B.shape[1]
    K = np.asarray(K, dtype=float)
    if B.shape != (n, m) or K.shape != (m, n):
        raise ValueError(f"B, K: expected ({n}, {m}) and ({m}, {n}) for {m} actuators, got "
                         f"{B.shape} and {K.shape}")
    return B, K


def _delays(tau, m: int) -> np.ndarray:
    """The per-channel delays (m,), s: a common delay or one per actuator."""
    t = np.atleast_1d(np.asarray(tau, dtype=float)).ravel()
    if t.size == 1:
        t = np.full(m, t[0])
    if t.size != m or not (np.all(np.isfinite(t)) and np.all(t >= 0)):
        raise ValueError(f"tau: expected a delay >= 0 s or {m} of them (one per actuator), "
                         f"got {tau!r}")
    return t


def default_band(A) -> tuple[float, float]:
    """(w_min, w_max), rad/s, of the default sweep: two decades below the slowest and two
    above the fastest oscillation (or decay rate) of A."""
    ev = np.linalg.eigvals(np.asarray(A, dtype=float))
    mags = np.abs(ev)
    mags = mags[mags > 0]
    if mags.size == 0:
        return 1e-3, 1e3
    return float(1e-2 * mags.min()), float(1e2 * mags.max())


@dataclass(frozen=True)
class FrequencyResponse:
    """Closed-loop frequency responses at one delay (module docstring).

    Attributes
    ----------
    omega : (m,) frequencies, rad/s
    tau : delay, s
    groups : dict group -> (m, p, N) complex array, p outputs of the group (``floors``:
        n_out, ``accel``: n_out, ``control``: 1, ``stroke``: 1), N force inputs; units per
        unit modal force (m, m/s^2, N, m)
    output_names : dict group -> (p,) names, e.g. ``floors[0]`` (0-based like the JSON lists)
    input_names : (N,) ``f1`` .. ``fN`` (the modal force components, as in the run tables),
        and ``eta`` for the wave elevation (per metre of wave amplitude: the RAO)
    linearisation : how the wave force was linearised for an ``eta`` input
        (``"small-amplitude"`` or ``"sea ..."``; None without one)
    """

    omega: np.ndarray
    tau: float
    groups: dict
    output_names: dict
    input_names: tuple[str, ...]
    linearisation: str | None = None

    def channels(self) -> dict[str, np.ndarray]:
        """Every SISO channel: name ``"<output><-<input>"`` (e.g. ``"floors[0]<-f1"``,
        ``"control<-f2"``) -> (m,) complex response."""
        out: dict[str, np.ndarray] = {}
        for g, H in self.groups.items():
            for i, oname in enumerate(self.output_names[g]):
                for j, iname in enumerate(self.input_names):
                    out[f"{oname}<-{iname}"] = H[:, i, j]
        return out

    def blocks(self) -> dict[str, np.ndarray]:
        """Every MIMO block: ``"<group><-f"`` -> (m, p, N_f), a group against all modal-force
        inputs ``f<j>``; every other input (the wave elevation ``eta``) is a block of its own,
        ``"<group><-eta"`` -> (m, p, 1) (inputs of different units are not mixed; not for
        the one-output groups ``control``, ``stroke``, whose block is the SISO channel)."""
        forces = [j for j, nm in enumerate(self.input_names) if _is_force(nm)]
        out: dict[str, np.ndarray] = {}
        for g, H in self.groups.items():
            if forces:
                out[f"{g}<-f"] = H if len(forces) == H.shape[2] else H[:, :, forces]
            for j, nm in enumerate(self.input_names):
                # a one-output group's block is its SISO channel (control, stroke): not twice
                if not _is_force(nm) and self.output_names[g] != (g,):
                    out[f"{g}<-{nm}"] = H[:, :, [j]]
        return out

    def to_dataframe(self):
        """Long table, one row per frequency and SISO channel: ``omega_rad_s``,
        ``channel``, ``output``, ``input``, ``re``, ``im``, ``gain`` (|H|, the output's unit
        per unit force), ``phase_rad``. Raises
        :class:`jacketctl.io.tables.PandasMissingError` without pandas."""
        rows = []
        for name, h in self.channels().items():
            out, inp = name.split("<-")
            for w, z in zip(self.omega, h, strict=True):
                rows.append({"omega_rad_s": float(w), "channel": name, "output": out,
                             "input": inp, "re": float(z.real), "im": float(z.imag),
                             "gain": float(abs(z)), "phase_rad": float(np.angle(z))})
        return frame(rows, ["omega_rad_s", "channel", "output", "input", "re", "im", "gain",
                            "phase_rad"])


def _is_force(name: str) -> bool:
    """A modal-force input name f<j>."""
    return name.startswith("f") and name[1:].isdigit()


def _outputs(outputs: Sequence[str] | None) -> tuple[str, ...]:
    if outputs is None:
        return OUTPUT_GROUPS
    outs = tuple(outputs)
    bad = [o for o in outs if o not in OUTPUT_GROUPS]
    if bad or not outs:
        raise ValueError(f"outputs: choose from {', '.join(OUTPUT_GROUPS)}, got "
                         f"{', '.join(bad) or 'none'}")
    return tuple(g for g in OUTPUT_GROUPS if g in outs)  # canonical order


#: An input matrix: constant D (n, m), frequency-dependent (M, n, m) on the given omega, or a
#: callable omega (M,) -> (M, n, m) (e.g. the wave elevation's column D G(w)).
Inputs = Any


def input_columns(inputs, omega: np.ndarray, n: int) -> np.ndarray:
    """The input matrix at the frequencies ``omega`` (M,) rad/s as a (M, n, m) complex array:
    ``inputs`` a constant (n, m) matrix (broadcast, no copy), a (M, n, m) array or a callable
    omega -> (M, n, m)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    Bw = inputs(w) if callable(inputs) else inputs
    Bw = np.asarray(Bw)
    if Bw.ndim == 1:
        Bw = Bw.reshape(n, 1)
    if Bw.ndim == 2:
        if Bw.shape[0] != n:
            raise ValueError(f"inputs: expected {n} rows, got shape {Bw.shape}")
        return np.broadcast_to(Bw.astype(complex), (w.size, *Bw.shape))
    if Bw.ndim != 3 or Bw.shape[:2] != (w.size, n):
        raise ValueError(f"inputs: expected ({n}, m) or ({w.size}, {n}, m), got shape "
                         f"{Bw.shape}")
    return Bw.astype(complex)


def state_response(A, B, gain, tau: float, omega, inputs: Inputs) -> np.ndarray:
    """The delayed loop's steady state per unit harmonic input, the one place it is solved.

    x' = A x + B u(t - tau) + Bw e^{j w t}, with u = k x in the Laplace domain
    (u = +K x for a static gain)::

        X(w) = (j w I - A - B e^{-j w tau} k(j w))^{-1} Bw(w)

    Parameters
    ----------
    A : (n, n);  B : (n,)
    gain : (n,) static gain K (N per unit state), a callable w (rad/s) -> (n,) complex
        gain row k(j w) (a predictor, :func:`predictor_gain_row`), or those rows on
        ``omega`` as a (M, n) complex array
    tau : delay, s (>= 0; exact, no Pade)
    omega : (M,) frequencies, rad/s (>= 0)
    inputs : constant (n, m) input matrix (the modal forces' D of eq. (4)), a (M, n, m)
        frequency-dependent one, or a callable omega -> (M, n, m) (:func:`input_columns`)

    Returns X (M, n, m) complex, the state per unit input.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:  # m actuators, static gain (m, n)
        Bm, Km = _mimo(A, B, gain)
        taus = _delays(tau, Bm.shape[1])
        w = _as_omega(omega)
        Bw = input_columns(inputs, w, n)
        E = np.exp(-1j * np.outer(w, taus))  # (M, m): each channel's own delay
        BK = np.einsum("ki,Mi,il->Mkl", Bm, E, Km)
        Mx = (1j * w)[:, None, None] * np.eye(n) - A[None] - BK
        return np.linalg.solve(Mx, Bw)
    B = np.asarray(B, dtype=float).reshape(n)
    tau = _tau(tau)
    w = _as_omega(omega)
    Bw = input_columns(inputs, w, n)
    e = np.exp(-1j * w * tau)
    if callable(gain) or np.ndim(gain) == 2:
        rows = np.asarray(gain, dtype=complex) if not callable(gain) else np.stack(
            [np.asarray(gain(float(x)), dtype=complex).reshape(n) for x in w]) \
            if w.size else np.zeros((0, n), dtype=complex)
        if rows.shape != (w.size, n):
            raise ValueError(f"gain: expected ({w.size}, {n}) rows, got {rows.shape}")
        BK = B[None, :, None] * rows[:, None, :]
    else:
        K = np.asarray(gain, dtype=float).reshape(n)
        BK = np.outer(B, K)[None]
    Mx = (1j * w)[:, None, None] * np.eye(n) - A[None] - e[:, None, None] * BK
    return np.linalg.solve(Mx, Bw)


def _force_names(m: int) -> tuple[str, ...]:
    return tuple(f"f{j + 1}" for j in range(m))


def _response_mimo(A, B, D, K, tau, omega, C, s, outputs,
                   input_names: Sequence[str] | None) -> FrequencyResponse:
    """:func:`_response` for m actuators: ``control`` per actuator (u_i(t - tau_i)),
    ``stroke`` per TMD (s an (m, n) stroke matrix, or one row)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    Bm, Km = _mimo(A, B, K)
    m_act = Bm.shape[1]
    taus = _delays(tau, m_act)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    S = np.atleast_2d(np.asarray(s, dtype=float))
    if C.shape[1] != n or S.shape[1] != n:
        raise ValueError(f"C and s: expected {n} columns, got {C.shape} and {S.shape}")
    w = _as_omega(omega)
    groups = _outputs(outputs)
    Bw = input_columns(D, w, n)
    if "accel" in groups and (np.any(C @ Bm) or np.any(C @ Bw)):
        raise ValueError("accel: C must read displacement states only (C B = 0, C D = 0)")
    X = state_response(A, Bm, Km, taus, w, Bw)  # (M, n, N)
    E = np.exp(-1j * np.outer(w, taus))  # (M, m)
    U = E[:, :, None] * np.einsum("ik,Mkj->Mij", Km, X)  # (M, m, N): each actuator's force
    p = C.shape[0]
    res: dict = {}
    if "floors" in groups:
        res["floors"] = np.einsum("pk,mkj->mpj", C, X)
    if "accel" in groups:
        xdot = np.einsum("kl,mlj->mkj", A, X) + np.einsum("ki,Mij->Mkj", Bm, U) + Bw
        res["accel"] = np.einsum("pk,mkj->mpj", C @ A, xdot)
    if "control" in groups:
        res["control"] = U
    if "stroke" in groups:
        res["stroke"] = np.einsum("ik,mkj->mij", S, X)
    names = {"floors": tuple(f"floors[{j}]" for j in range(p)),
             "accel": tuple(f"accel[{j}]" for j in range(p)),
             "control": tuple(f"control[{i}]" for i in range(m_act)),
             "stroke": tuple(f"stroke[{i}]" for i in range(S.shape[0]))}
    N = Bw.shape[2]
    inames = _force_names(N) if input_names is None else tuple(input_names)
    if len(inames) != N:
        raise ValueError(f"input_names: expected {N} names, got {len(inames)}")
    return FrequencyResponse(omega=w, tau=float(taus.max()), groups={g: res[g] for g in groups},
                             output_names={g: names[g] for g in groups},
                             input_names=inames)


def _response(A, B, D, gain, tau: float, omega, C, s, outputs,
              input_names: Sequence[str] | None = None) -> FrequencyResponse:
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:
        return _response_mimo(A, B, D, gain, tau, omega, C, s, outputs, input_names)
    B = np.asarray(B, dtype=float).reshape(n)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    s = np.asarray(s, dtype=float).reshape(-1)
    if C.shape[1] != n or s.size != n:
        raise ValueError(f"C and s: expected {n} columns, got {C.shape} and {s.shape}")
    tau = _tau(tau)
    w = _as_omega(omega)
    groups = _outputs(outputs)
    Bw = input_columns(D, w, n)  # (m, n, N)
    if "accel" in groups and (np.any(C @ B) or np.any(C @ Bw)):
        raise ValueError("accel: C must read displacement states only (C B = 0, C D = 0)")
    Cv = C @ A  # y' = C A x (velocity rows)
    m, N, p = w.size, Bw.shape[2], C.shape[0]
    X = state_response(A, B, gain, tau, w, Bw)  # (m, n, N)
    if callable(gain):
        rows = np.stack([np.asarray(gain(float(x)), dtype=complex).reshape(n) for x in w]) \
            if m else np.zeros((0, n), dtype=complex)
    else:
        rows = np.broadcast_to(np.asarray(gain, dtype=float).reshape(n).astype(complex), (m, n))
    ed = np.exp(-1j * w * tau)
    U = ed[:, None] * np.einsum("mk,mkj->mj", rows, X)  # (m, N) applied force u(t - tau)
    res: dict = {}
    if "floors" in groups:
        res["floors"] = np.einsum("pk,mkj->mpj", C, X)
    if "accel" in groups:
        xdot = np.einsum("kl,mlj->mkj", A, X) + B[None, :, None] * U[:, None, :] + Bw
        res["accel"] = np.einsum("pk,mkj->mpj", Cv, xdot)
    if "control" in groups:
        res["control"] = U[:, None, :]
    if "stroke" in groups:
        res["stroke"] = np.einsum("k,mkj->mj", s, X)[:, None, :]
    names = {"floors": tuple(f"floors[{j}]" for j in range(p)),
             "accel": tuple(f"accel[{j}]" for j in range(p)),
             "control": ("control",), "stroke": ("stroke",)}
    inames = _force_names(N) if input_names is None else tuple(input_names)
    if len(inames) != N:
        raise ValueError(f"input_names: expected {N} names, got {len(inames)}")
    return FrequencyResponse(omega=w, tau=tau, groups={g: res[g] for g in groups},
                             output_names={g: names[g] for g in groups},
                             input_names=inames)


def frequency_response(A, B, D, K, tau: float, omega, *, C, s,
                       outputs: Sequence[str] | None = None,
                       input_names: Sequence[str] | None = None) -> FrequencyResponse:
    """Closed-loop responses of x' = A x + B K x(t - tau) + D f at ``omega`` (rad/s, (m,)).

    A (n, n), B (n,), D (n, N), K (n,) (u = +K x, N per unit state; zeros: the uncontrolled
    structure), tau (s, >= 0); C (n_out, n) floor displacements, s (n,) stroke; for m
    actuators B (n, m), K (m, n), tau a common delay or one per actuator (m,), s the (m, n)
    stroke matrix: ``control`` and ``stroke`` then have one output per actuator / TMD;
    ``outputs`` a subset of :data:`OUTPUT_GROUPS` (default all). Exact in the delay.
    D may also be frequency dependent ((m, n, N) or a callable, :func:`input_columns`: the
    wave elevation's column D G(w)); ``input_names`` default ``f1`` .. ``fN``.
    """
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:  # m actuators: K (m, n), tau one per channel
        return _response(A, B, D, K, tau, omega, C, s, outputs, input_names)
    K = np.asarray(K, dtype=float).reshape(-1)
    return _response(A, B, D, K, tau, omega, C, s, outputs, input_names)


def augmented_loop(A, B, D, Cy, Ac, Bc, Cc, Dc):
    """(Aa, Ba, Da, Ka) of a dynamic LTI law in X = [x; xc]
    (:func:`jacketctl.analysis.margin.augmented_realisation`, the realisation of
    :func:`~jacketctl.analysis.margin.delay_analysis_loop`): measurements y = Cy x (p, n),
    xc' = Ac xc + Bc y, u_c = Cc xc + Dc y; the plant receives u_c(t - tau); Da = [D; 0]."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    Aa, Ba, Ka = augmented_realisation(A, np.asarray(B, dtype=float).reshape(n), Cy, Ac, Bc,
                                       Cc, Dc)
    D = np.asarray(D, dtype=float).reshape(n, -1)
    Da = np.vstack([D, np.zeros((Aa.shape[0] - n, D.shape[1]))])
    return Aa, Ba, Da, Ka


def _augmented_inputs(D, n: int, extra: int):
    """The plant's input matrix padded with zero rows for the controller's states."""
    if not callable(D):
        Dm = np.asarray(D)
        if Dm.ndim == 3:
            return np.concatenate([Dm, np.zeros((Dm.shape[0], extra, Dm.shape[2]))], axis=1)
        Dm = Dm.reshape(n, -1)
        return np.vstack([Dm, np.zeros((extra, Dm.shape[1]))])

    def padded(w):
        Bw = input_columns(D, w, n)
        return np.concatenate([Bw, np.zeros((Bw.shape[0], extra, Bw.shape[2]))], axis=1)

    return padded


def frequency_response_loop(A, B, D, Cy, Ac, Bc, Cc, Dc, tau: float, omega, *, C, s,
                            outputs: Sequence[str] | None = None,
                            input_names: Sequence[str] | None = None) -> FrequencyResponse:
    """Closed-loop responses of the plant under a dynamic LTI law with the delay on the
    actuator channel (:func:`augmented_loop`); C (n_out, n), s (n,) of the plant. Shapes and
    units otherwise as :func:`frequency_response` (D may be frequency dependent)."""
    n = np.asarray(A).shape[0]
    Aa, Ba, _, Ka = augmented_loop(A, B, np.zeros((n, 1)), Cy, Ac, Bc, Cc, Dc)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    extra = Aa.shape[0] - C.shape[1]
    Cp = np.hstack([C, np.zeros((C.shape[0], extra))])
    sp = np.concatenate([np.asarray(s, dtype=float).reshape(-1), np.zeros(extra)])
    return _response(Aa, Ba, _augmented_inputs(D, n, extra), Ka, tau, omega, Cp, sp, outputs,
                     input_names)


def predictor_gain_row(A, B, K, h: float) -> Callable[[float], np.ndarray]:
    """w -> k(j w) = K e^{A h} / F(j w) of the predictor with assumed delay h (module
    docstring); A (n, n), B (n,), K (n,)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n)
    K = np.asarray(K, dtype=float).reshape(n)
    h = _tau(h)
    eA = sla.expm(A * h)
    Kp = K @ eA
    eB = eA @ B

    def row(w: float) -> np.ndarray:
        r = np.linalg.solve(1j * w * np.eye(n) - A, np.column_stack([B, eB]).astype(complex))
        F = 1.0 - K @ r[:, 0] + np.exp(-1j * w * h) * (K @ r[:, 1])
        return Kp / F

    return row


def predictor_characteristic_mismatch(A, B, K, h: float, tau: float, omega, *,
                                      model: tuple | None = None) -> np.ndarray:
    """chi(j w) (complex, (m,)) of the predictor loop whose plant (A, B) differs from the
    prediction model (A_m, B_m) = ``model`` (default the plant)::

        chi(s) = det(sI - A) [F_m(s) - e^{-s tau} K e^{A_m h} (sI - A)^{-1} B],
        F_m(s) = 1 - K int_0^h e^{A_m th} B_m e^{-s th} d th
               = 1 - K (sI - A_m)^{-1} (I - e^{A_m h} e^{-s h}) B_m,

    the Schur complement of the loop [[sI - A, -B e^{-s tau}], [-K e^{A_m h}, F_m]] (an
    entire function: F_m is the integral, not a rational function). With the model equal to
    the plant it is the characteristic function (P2) of
    :mod:`jacketctl.controllers.predictor`; with h = 0 it is det(sI - A)(1 - e^{-s tau} L(s)).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n)
    K = np.asarray(K, dtype=float).reshape(n)
    Am, Bm = (A, B) if model is None else (np.asarray(model[0], dtype=float),
                                           np.asarray(model[1], dtype=float).reshape(n))
    h, tau = _tau(h), _tau(tau)
    w = _as_omega(omega)
    eA = sla.expm(Am * h)
    Kp, eB = K @ eA, eA @ Bm
    s = 1j * w
    eye = np.eye(n)
    Mm = s[:, None, None] * eye - Am[None]
    rm = np.linalg.solve(Mm, np.broadcast_to(np.column_stack([Bm, eB]).astype(complex),
                                             (w.size, n, 2)))
    F = 1.0 - rm[:, :, 0] @ K + np.exp(-s * h) * (rm[:, :, 1] @ K)
    Mp = s[:, None, None] * eye - A[None]
    rp = np.linalg.solve(Mp, np.broadcast_to(B.astype(complex)[:, None], (w.size, n, 1)))
    return np.linalg.det(Mp) * (F - np.exp(-s * tau) * (rp[:, :, 0] @ Kp))


def predictor_loop_stable(A, B, K, h: float, tau: float, *, model: tuple | None = None,
                          w_max: float | None = None) -> bool:
    """Exact exponential stability of the predictor loop with plant (A, B), prediction model
    ``model`` (default the plant), gain K, assumed delay h and true delay tau (s), by the
    argument principle: chi (:func:`predictor_characteristic_mismatch`) is entire and of
    retarded type, chi(s) ~ s^n in Re s >= 0, so g(s) = chi(s) / (s + a)^n -> 1 there and the
    number of its zeros in Re s > 0 is -(arg g(j inf) - arg g(0)) / pi (real coefficients).
    The phase is followed on a grid refined until no step turns it by more than 0.3 rad, up
    to w_max (default: where |g - 1| < 0.1 and 10^3 (1 + the largest |eig|)). A root on the
    axis (g = 0, or a phase jump still unresolved after 60 bisections, i.e. at rounding
    level) counts as not stable.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    Am = A if model is None else np.asarray(model[0], dtype=float)
    scale = 1.0 + float(max(np.max(np.abs(np.linalg.eigvals(A))),
                            np.max(np.abs(np.linalg.eigvals(Am)))))
    a = scale

    def g(w):
        return predictor_characteristic_mismatch(A, B, K, h, tau, w, model=model) / (
            1j * w + a) ** n

    W = 1e3 * scale if w_max is None else float(w_max)
    if w_max is None:
        for _ in range(8):  # push the end out until g has settled near 1
            if abs(g(np.array([W]))[0] - 1.0) < 0.1:
                break
            W *= 10.0
    w = np.unique(np.concatenate([np.linspace(0.0, min(W, 50.0 * scale), 20001),
                                  np.geomspace(1e-3 * scale, W, 4001)]))
    gv = g(w)
    for _ in range(60):
        if not np.all(np.isfinite(gv)) or np.any(gv == 0.0):
            return False  # a root on the axis
        turn = np.abs(np.angle(gv[1:] / gv[:-1]))
        bad = np.flatnonzero(turn > 0.3)
        if bad.size == 0:
            break
        mid = 0.5 * (w[bad] + w[bad + 1])
        w = np.concatenate([w, mid])
        gv = np.concatenate([gv, g(mid)])
        order = np.argsort(w)
        w, gv = w[order], gv[order]
    else:  # a phase jump unresolved at ~1e-16 relative: a root on the axis to rounding
        return False
    # arg g(j inf) - arg g(0): the turning on [0, W], less g(j W)'s own small angle (g -> 1)
    delta = float(np.sum(np.angle(gv[1:] / gv[:-1]))) - float(np.angle(gv[-1]))
    return int(round(-delta / math.pi)) == 0


def frequency_response_predictor(A, B, D, K, h: float, tau: float, omega, *, C, s,
                                 outputs: Sequence[str] | None = None,
                                 input_names: Sequence[str] | None = None,
                                 model: tuple | None = None) -> FrequencyResponse:
    """Closed-loop responses under the predictor (assumed delay h, s) with the true delay tau
    (s): the exact transfer k(s) = K e^{A h} / F(s) (module docstring). Shapes as
    :func:`frequency_response` (D may be frequency dependent). ``model`` (A_m, B_m): the
    prediction model when it differs from the plant (A, B) (e.g. a plant with the wave's
    equivalent damping); default the plant. Stability is the caller's to check
    (:func:`jacketctl.controllers.mismatch_analysis`)."""
    Am, Bm = (A, B) if model is None else model
    return _response(A, B, D, predictor_gain_row(Am, Bm, K, h), tau, omega, C, s, outputs,
                     input_names)


@dataclass(frozen=True)
class ChannelPeak:
    """Peak of one channel: ``peak_gain`` (|H| of a SISO channel, sigma_max of a block; the
    output's unit per unit force) at ``peak_omega`` (rad/s); both None when unstable."""

    peak_gain: float | None
    peak_omega: float | None


@dataclass(frozen=True)
class HinfNorms:
    """H-infinity norms at one delay.

    Attributes
    ----------
    tau : delay, s
    stable : the closed loop is exponentially stable at tau (else every peak is None)
    peaks : dict channel -> :class:`ChannelPeak` (SISO names as
        :meth:`FrequencyResponse.channels`, blocks ``"<group><-f"``, ``"<group><-eta"``)
    band : (w_min, w_max), rad/s, of the sweep (0 is also evaluated)
    linearisation : the wave-force linearisation of ``eta`` channels (None without them)
    rao_stable : the equivalent loop of the ``eta`` channels (with the linearised drag's
        damping) is exponentially stable at tau (their peaks are None otherwise); None
        without ``eta`` channels
    """

    tau: float
    stable: bool
    peaks: dict
    band: tuple[float, float]
    linearisation: str | None = None
    rao_stable: bool | None = None

    def to_dataframe(self):
        """One row per channel: ``channel``, ``peak_gain``, ``peak_omega_rad_s``, ``stable``.
        Raises :class:`jacketctl.io.tables.PandasMissingError` without pandas."""
        return frame([{"channel": k, "peak_gain": v.peak_gain,
                       "peak_omega_rad_s": v.peak_omega, "stable": self.stable}
                      for k, v in self.peaks.items()],
                     ["channel", "peak_gain", "peak_omega_rad_s", "stable"])


def _sigma_max(M: np.ndarray) -> np.ndarray:
    """(m,) largest singular value of each (p, N) slice of M (m, p, N)."""
    return np.linalg.svd(M, compute_uv=False)[:, 0]


def peak_gains(evaluate: Callable[[np.ndarray], FrequencyResponse], *, band: tuple[float, float],
               stable: bool, tau: float, points: int = DEFAULT_POINTS,
               hints: Sequence[float] = ()) -> HinfNorms:
    """Peak gains of every SISO channel and MIMO block of ``evaluate(omega)``.

    A sweep of ``points`` log-spaced frequencies over ``band`` (rad/s), plus 0, the ``hints``
    (e.g. the frequencies of the rightmost characteristic roots) and 1e-3-relative points
    around each hint; every local maximum of the sweep within a factor 2 of the channel's
    largest is refined by bounded Brent search between its neighbours (xatol 1e-12 relative),
    and the largest value seen is reported. ``stable`` False: every peak is None.
    """
    from scipy.optimize import minimize_scalar  # heavy: only when a norm is computed

    lo, hi = band
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"band: need 0 < w_min < w_max, got {band}")
    if int(points) < 16:
        raise ValueError("points: at least 16")
    w = np.geomspace(lo, hi, int(points))
    hs = [x for x in hints if math.isfinite(x) and lo < x < hi]
    extra = [x * f for x in hs for f in (1 - 1e-3, 1.0, 1 + 1e-3)]
    w = np.unique(np.concatenate([[0.0], w, extra]))
    # merge points closer than 1e-9 relative (a hint equal to a pole up to rounding): twin
    # points would give a refinement bracket of zero width
    keep = np.concatenate([[True], np.diff(w) > 1e-9 * w[1:]])
    w = w[keep]
    probe = evaluate(w[:1])
    names = list(probe.channels()) + list(probe.blocks())
    if not stable:
        return HinfNorms(tau=tau, stable=False, band=(lo, hi),
                         peaks={k: ChannelPeak(None, None) for k in names})
    frf = evaluate(w)
    curves: dict[str, np.ndarray] = {k: np.abs(v) for k, v in frf.channels().items()}
    curves.update({k: _sigma_max(v) for k, v in frf.blocks().items()})

    def value(name: str, x: float) -> float:
        r = evaluate(np.array([x]))
        if name in r.channels():
            return float(abs(r.channels()[name][0]))
        return float(_sigma_max(r.blocks()[name])[0])

    peaks: dict[str, ChannelPeak] = {}
    for name in names:
        g = curves[name]
        best_i = int(np.argmax(g))
        best_g, best_w = float(g[best_i]), float(w[best_i])
        if best_g > 0.0:
            interior = np.flatnonzero((g[1:-1] >= g[:-2]) & (g[1:-1] >= g[2:])) + 1
            for i in interior:
                if g[i] < 0.5 * best_g:
                    continue
                a, b = float(w[i - 1]), float(w[i + 1])
                r = minimize_scalar(lambda x, nm=name: -value(nm, x), bounds=(a, b),
                                    method="bounded",
                                    options={"xatol": 1e-12 * b, "maxiter": 200})
                gx = -float(r.fun)
                if gx > best_g:
                    best_g, best_w = gx, float(r.x)
        peaks[name] = ChannelPeak(best_g, best_w)
    return HinfNorms(tau=tau, stable=True, peaks=peaks, band=(lo, hi))


def hinf_norms(A, B, D, K, tau: float, *, C, s, outputs: Sequence[str] | None = None,
               band: tuple[float, float] | None = None, points: int = DEFAULT_POINTS,
               input_names: Sequence[str] | None = None) -> HinfNorms:
    """H-infinity norms of the static-gain loop x' = A x + B K x(t - tau) + D f at ``tau``.

    Stability from :func:`jacketctl.analysis.margin.loop_stability` (exact); the rightmost
    characteristic roots' frequencies seed the sweep (:func:`peak_gains`). ``band``
    default :func:`default_band` of A and A + B K. Shapes as :func:`frequency_response`
    (m actuators: B (n, m), K (m, n), a common delay tau).
    """
    A = np.asarray(A, dtype=float)
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:  # m actuators: B (n, m), K (m, n)
        B, K = _mimo(A, B, K)
    else:
        B = np.asarray(B, dtype=float).reshape(-1)
        K = np.asarray(K, dtype=float).reshape(-1)
    tau = _tau(tau)
    stable = loop_stability(A, B, K, tau, root=False).stable
    return _norms(A, B, K, tau, stable,
                  lambda w: frequency_response(A, B, D, K, tau, w, C=C, s=s, outputs=outputs,
                                               input_names=input_names),
                  band, points)


def _closed(B, K) -> np.ndarray:
    """B K of u = K x: np.outer of one actuator's B (n,), K (n,) (the m = 1 operation), the
    product of B (n, m) and K (m, n) for m actuators."""
    return B @ K if np.ndim(B) == 2 else np.outer(B, K)


def _norms(A, B, K, tau, stable, evaluate, band, points) -> HinfNorms:
    hints: list[float] = []
    if stable:
        ev = np.linalg.eigvals(A + _closed(B, K))
        hints += [float(abs(z.imag)) for z in ev]
        eA = np.linalg.eigvals(A)
        hints += [float(abs(z.imag)) for z in eA]
        # The rightmost roots seed the sweep where they are cheap and resolved: with K = 0
        # they are eig(A); for long delays (w tau beyond the collocation's reach, as in
        # margin.loop_stability) the sweep and refinement work alone.
        w_top = float(max(np.max(np.abs(eA)), np.max(np.abs(ev))))
        if np.any(K) and w_top * tau <= _ROOT_REACH:
            try:
                # fixed collocation, no Newton: a hint needs ~1e-3 (the refinement does
                # the rest), and the adaptive, refined roots cost seconds at long delays
                nodes = int(min(_ROOT_REACH, max(24.0, 2.0 * w_top * tau)))
                hints += [float(abs(z.imag)) for z in characteristic_roots(
                    A, B, K, tau, n_roots=8, n_nodes=nodes, refine=False)]
            except (ValueError, np.linalg.LinAlgError):  # the sweep alone still applies
                pass
    if band is None:
        b1, b2 = default_band(A), default_band(A + _closed(B, K))
        band = (min(b1[0], b2[0]), max(b1[1], b2[1]))
    return peak_gains(evaluate, band=band, stable=stable, tau=tau, points=points, hints=hints)


def hinf_norms_loop(A, B, D, Cy, Ac, Bc, Cc, Dc, tau: float, *, C, s,
                    outputs: Sequence[str] | None = None,
                    band: tuple[float, float] | None = None, points: int = DEFAULT_POINTS,
                    input_names: Sequence[str] | None = None) -> HinfNorms:
    """As :func:`hinf_norms` for a dynamic LTI law (:func:`frequency_response_loop`); the
    exact stability is that of the augmented realisation (Aa, Ba, Ka)."""
    n = np.asarray(A).shape[0]
    Aa, Ba, _, Ka = augmented_loop(A, B, np.zeros((n, 1)), Cy, Ac, Bc, Cc, Dc)
    tau = _tau(tau)
    stable = loop_stability(Aa, Ba, Ka, tau, root=False).stable
    return _norms(Aa, Ba, Ka, tau, stable,
                  lambda w: frequency_response_loop(A, B, D, Cy, Ac, Bc, Cc, Dc, tau, w, C=C,
                                                    s=s, outputs=outputs,
                                                    input_names=input_names), band, points)


def hinf_norms_predictor(A, B, D, K, h: float, tau: float, *, stable: bool, C, s,
                         outputs: Sequence[str] | None = None,
                         band: tuple[float, float] | None = None,
                         points: int = DEFAULT_POINTS,
                         input_names: Sequence[str] | None = None,
                         model: tuple | None = None) -> HinfNorms:
    """As :func:`hinf_norms` for the predictor (assumed delay h, true delay tau, s);
    ``stable`` is the caller's exact verdict (the predictor's characteristic function (P2),
    :func:`jacketctl.controllers.mismatch_analysis`)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    K = np.asarray(K, dtype=float).reshape(-1)
    tau = _tau(tau)
    ev = np.linalg.eigvals(A + np.outer(B, K))
    hints = [float(abs(z.imag)) for z in (*ev, *np.linalg.eigvals(A))]
    if band is None:
        b1, b2 = default_band(A), default_band(A + np.outer(B, K))
        band = (min(b1[0], b2[0]), max(b1[1], b2[1]))
    return peak_gains(
        lambda w: frequency_response_predictor(A, B, D, K, h, tau, w, C=C, s=s,
                                               outputs=outputs, input_names=input_names,
                                               model=model),
        band=band, stable=bool(stable), tau=tau, points=points, hints=hints)
