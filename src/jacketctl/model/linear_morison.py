"""The linearised Morison force: the wave load of :mod:`jacketctl.model.waves` made linear in
the wave and in the structure's motion, for the frequency domain.

The force per unit length on a member at height s (m above the seabed), eq. (3)'s f through
the Morison equation of :mod:`jacketctl.model.waves`::

    F = kappa |v_r| v_r + inertia a,     v_r = U + u - v,
    kappa = rho Cd D / 2 (kg/m^2),       inertia = rho Cm pi D^2 / 4 (kg/m),

U the current, u the wave's particle velocity, v the structure's velocity and a the water
acceleration. The inertia term is linear already. The drag is linearised about a Gaussian
relative velocity of mean m = U and standard deviation sigma (Borgman; :func:`gaussian_drag`)::

    |v_r| v_r ~ E[|v_r| v_r] + c (v_r - m),    c = 2 E|v_r|,

c -> 2 |U| as sigma -> 0 (the small-amplitude limit: the drag linearised about the current
only, :func:`small_amplitude_coefficients`). Everything here is written over **per-node**
coefficient arrays (:class:`MorisonNodes`): one entry per quadrature node q of every member,
with its height s_q, its position X_q along the wave direction, its weight W_q (the Gauss
weight times the number of members at that position, m), kappa_q and inertia_q. The one place
that builds them from a jacket description is :func:`morison_nodes`. Projected on the modes
as eq. (3)'s f_i = sum_q W_q Phi_i(s_q) F(s_q), the linearised drag gives three terms:

* a static force f0_i = sum_q W_q Phi_i(s_q) kappa_q E[|v| v]_q (:func:`mean_drag_force`);
* an equivalent modal damping C_ij = sum_q W_q kappa_q c_q Phi_i(s_q) Phi_j(s_q) on the
  modal velocities (:func:`equivalent_damping`): x' = (A - D C S_v) x + ..., S_v selecting
  the z_j' of the state (:func:`velocity_selector`);
* a linear excitation by the wave. Per metre of wave amplitude, with the elevation
  eta(t) = cos(w t) at X = 0 (Airy, k from dispersion, :func:`dispersion_k_array`), the water
  velocity at node q is Re[T_q(w) e^{j w t}] (:func:`water_velocity_transfer`)::

      T_q(w) = w R(w, s_q) e^{-j k X_q},    R(w, s) = cosh(k s) / sinh(k h),

  the acceleration j w T_q, and the modal force is Re[G(w) e^{j w t}]
  (:func:`wave_force_transfer`)::

      G_i(w) = sum_q W_q Phi_i(s_q) (kappa_q c_q + j w inertia_q) T_q(w)   (per metre of
      wave amplitude, units of f in eq. (3) per m).

Off the dispersion relation the two velocity forms of :mod:`jacketctl.model.waves` differ;
here k always comes from dispersion, where the ``engineering`` and ``potential`` forms agree.
At w = 0 the shallow-water limit w R -> sqrt(g / h) is used (k -> w / sqrt(g h)).

This module imports only numpy (and the model's own modules).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "MorisonNodes",
    "morison_nodes",
    "gaussian_drag",
    "small_amplitude_coefficients",
    "dispersion_k_array",
    "water_velocity_transfer",
    "wave_force_transfer",
    "equivalent_damping",
    "mean_drag_force",
    "velocity_selector",
]

_ERF = np.vectorize(math.erf, otypes=[float])  # a few dozen nodes: no need for scipy


@dataclass(frozen=True)
class MorisonNodes:
    """The submerged jacket as per-node Morison coefficients (SI units; Q nodes, N modes).

    Attributes
    ----------
    s : (Q,) node heights above the seabed, m
    x : (Q,) node positions along the wave direction, m (wave phase k X)
    weight : (Q,) W_q: quadrature weight times the number of members at that node, m
    kappa : (Q,) rho Cd_q D_q / 2, kg/m^2 (drag per unit length per (m/s)^2)
    inertia : (Q,) rho Cm_q pi D_q^2 / 4, kg/m (inertia force per unit length per m/s^2)
    phi : (N, Q) mass-normalised mode shapes Phi_i(s_q) (eq. (3)'s projection)
    depth : water depth h, m;  g : gravity, m/s^2;  current : uniform current U, m/s
    """

    s: np.ndarray
    x: np.ndarray
    weight: np.ndarray
    kappa: np.ndarray
    inertia: np.ndarray
    phi: np.ndarray
    depth: float
    g: float
    current: float

    @property
    def n_nodes(self) -> int:
        return int(self.s.size)

    @property
    def n_modes(self) -> int:
        return int(self.phi.shape[0])


def morison_nodes(wave, jacket, k_max: float | None = None) -> MorisonNodes:
    """The per-node coefficients of a jacket description.

    Parameters
    ----------
    wave : :class:`jacketctl.model.waves.WaveSpec` (its depth, rho, g and current are used)
    jacket : :class:`jacketctl.model.waves.Jacket`
    k_max : the shortest wave component's wave number, 1/m; sets the Gauss node count when
        the jacket's ``quadrature_points`` is ``"auto"`` (ignored otherwise)

    The nodes are the jacket's own (:meth:`jacketctl.model.waves.Jacket.nodes`: Gauss
    points on every vertical member's wetted part, the member count in the weight), each
    with its member's hydrodynamic diameter (marine growth included), Cd and Cm.
    """
    nodes = jacket.nodes(wave.depth, k_max)
    return MorisonNodes(
        s=nodes.s.copy(), x=nodes.x.copy(), weight=nodes.weight.copy(),
        kappa=nodes.drag(wave.rho), inertia=nodes.inertia(wave.rho),
        phi=jacket.mode_shapes(nodes.s),
        depth=float(wave.depth), g=float(wave.g), current=float(wave.current))


def gaussian_drag(m: float, sigma) -> tuple[np.ndarray, np.ndarray]:
    """Borgman's Gaussian linearisation of |v| v for v ~ N(m, sigma^2).

    Returns (E[|v| v], c) with c = 2 E|v| = E[d(|v| v)/dv], the slope of the least
    mean-square linear fit |v| v ~ E[|v| v] + c (v - m)::

        E|v|    = sigma sqrt(2/pi) exp(-m^2 / (2 sigma^2)) + m erf(m / (sigma sqrt 2)),
        E[|v|v] = (m^2 + sigma^2) erf(m / (sigma sqrt 2))
                  + m sigma sqrt(2/pi) exp(-m^2 / (2 sigma^2)),

    m = 0: c = sqrt(8/pi) sigma, E[|v| v] = 0; sigma = 0: (|m| m, 2 |m|). m (m/s) a scalar
    (the current), sigma (m/s, any shape) >= 0; the results have sigma's shape, in (m/s)^2
    and m/s.
    """
    s = np.asarray(sigma, dtype=float)
    sq = np.sqrt(2.0 / math.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(s > 0.0, m / np.where(s > 0.0, s, 1.0), math.copysign(np.inf, m) if m
                     else 0.0)
    er = _ERF(r / math.sqrt(2.0))
    ex = np.exp(-0.5 * r * r)
    mean_abs = s * sq * ex + m * er
    mean_sq = (m * m + s * s) * er + m * s * sq * ex
    return mean_sq, 2.0 * mean_abs


def small_amplitude_coefficients(nodes: MorisonNodes) -> np.ndarray:
    """c_q (Q,) m/s of the infinitesimal wave: the drag linearised about the current only,
    c_q = 2 |U| (the sigma -> 0 limit of :func:`gaussian_drag`)."""
    return np.full(nodes.n_nodes, 2.0 * abs(nodes.current))


def dispersion_k_array(w, depth: float, g: float) -> np.ndarray:
    """Linear dispersion w^2 = g k tanh(k h) solved for k (1/m) at many w (rad/s, >= 0,
    any shape); vectorised Newton of :func:`jacketctl.model.waves.dispersion_k` (same start,
    decreasing iterates); k = 0 at w = 0."""
    w = np.asarray(w, dtype=float)
    k = np.maximum(w * w / g, w / math.sqrt(g * depth))
    pos = k > 0.0
    for _ in range(100):
        th = np.tanh(k * depth)
        den = g * th + g * k * depth * (1.0 - th * th)
        step = np.where(pos, (g * k * th - w * w) / np.where(pos, den, 1.0), 0.0)
        k = k - step
        if np.all(np.abs(step) <= 1e-15 * k):
            break
    return k


def water_velocity_transfer(nodes: MorisonNodes, w, k=None) -> np.ndarray:
    """T (M, Q) complex: the water velocity at each node per metre of wave amplitude,
    T_q(w) = w cosh(k s_q) / sinh(k h) e^{-j k X_q} (module docstring; m/s per m), at the
    frequencies w (M,) rad/s >= 0; k (M,) 1/m from dispersion unless given. Written with
    exponentials of k (s - h) <= 0 (no overflow for short waves); w = 0: sqrt(g / h)."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    k = dispersion_k_array(w, nodes.depth, nodes.g) if k is None else np.asarray(k, float)
    h = nodes.depth
    ks = k[:, None] * nodes.s[None, :]
    kh = k[:, None] * h
    pos = kh > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        R = (np.exp(ks - kh) + np.exp(-ks - kh)) / (1.0 - np.exp(-2.0 * kh))
    wR = np.where(pos, w[:, None] * np.where(pos, R, 0.0), math.sqrt(nodes.g / h))
    return wR * np.exp(-1j * k[:, None] * nodes.x[None, :])


def wave_force_transfer(nodes: MorisonNodes, w, c, T=None) -> np.ndarray:
    """G (M, N) complex: the modal wave force per metre of wave amplitude (units of f in
    eq. (3) per m) at the frequencies w (M,) rad/s, for the node drag coefficients c (Q,)
    m/s (:func:`gaussian_drag`'s c, or :func:`small_amplitude_coefficients`)::

        G_i(w) = sum_q W_q Phi_i(s_q) (kappa_q c_q + j w inertia_q) T_q(w)

    T (M, Q): :func:`water_velocity_transfer` (computed when not given).
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    T = water_velocity_transfer(nodes, w) if T is None else T
    c = np.asarray(c, dtype=float).reshape(nodes.n_nodes)
    per_node = (nodes.kappa * c)[None, :] + 1j * w[:, None] * nodes.inertia[None, :]
    return (nodes.weight[None, :] * per_node * T) @ nodes.phi.T


def equivalent_damping(nodes: MorisonNodes, c) -> np.ndarray:
    """C (N, N), 1/s: the linearised drag's modal damping on the modal velocities,
    C_ij = sum_q W_q kappa_q c_q Phi_i(s_q) Phi_j(s_q), for c (Q,) m/s; it enters eq. (3) as
    A_eq = A - D C S_v (:func:`velocity_selector`)."""
    c = np.asarray(c, dtype=float).reshape(nodes.n_nodes)
    return (nodes.phi * (nodes.weight * nodes.kappa * c)[None, :]) @ nodes.phi.T


def mean_drag_force(nodes: MorisonNodes, mean_drag) -> np.ndarray:
    """f0 (N,): the static modal force of the mean drag, f0_i = sum_q W_q Phi_i(s_q) kappa_q
    E[|v| v]_q, for E[|v| v] (Q,) (m/s)^2 (:func:`gaussian_drag`'s first result)."""
    md = np.asarray(mean_drag, dtype=float).reshape(nodes.n_nodes)
    return nodes.phi @ (nodes.weight * nodes.kappa * md)


def velocity_selector(n_modes: int, n_tmds: int = 1) -> np.ndarray:
    """S_v (N, 2 N + 2 m): picks the modal velocities z_i' from the state
    [z1, z1', ..., zN, zN', zT1, zT1', ..., zTm, zTm'] of a platform with m = ``n_tmds``
    TMDs (default 1)."""
    if isinstance(n_tmds, bool) or not isinstance(n_tmds, (int, np.integer)) or n_tmds < 1:
        raise ValueError(f"n_tmds: expected an integer >= 1, got {n_tmds!r}")
    n = 2 * n_modes + 2 * int(n_tmds)
    S = np.zeros((n_modes, n))
    # one entry per row (row i picks z_i'): an index array and a slice together would set
    # the whole block (every row picking every velocity)
    S[np.arange(n_modes), 2 * np.arange(n_modes) + 1] = 1.0
    return S
