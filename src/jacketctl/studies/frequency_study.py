"""The frequency-domain study of ``jacketctl freq``: exact closed-loop frequency responses and
H-infinity norms of the delayed loop u(t) = K x(t - tau) over a list of delays, the loop
transfer's gain crossovers and the delay margin, FRF tables and figures; for m actuators
also at a delay vector (one delay per channel, u_i(t) = K_i x(t - T_i)).

The computations are :mod:`jacketctl.analysis.frequency` (FRFs, H-infinity norms, the loop
transfer L = K (jwI - A)^-1 B), :mod:`jacketctl.analysis.margin` (exact stability at each
delay, crossovers, the delay margin) and, for the wave elevation ``eta`` (the RAO, per metre
of wave amplitude, through the linearised Morison force),
:meth:`jacketctl.controllers.loop.ClosedLoop.elevation_input`. docs/frequency.md explains
the conventions (u = +K x, critical point +1, the delay as the exact factor e^{-j w tau}).

Channel names (stable): ``"<output><-<input>"`` with outputs ``floors[i]``, ``accel[i]``
(0-based, the order of ``floors_pp_m``), ``control``, ``stroke`` and inputs ``f1`` .. ``fN``
(the modal force components) and ``eta``; MIMO blocks ``"<group><-f"`` (largest singular
value over the force inputs) and ``"<group><-eta"``.

Entry points:

* :func:`frequency_study`: the JSON objects of ``jacketctl freq --json``, one per delay
  (and, with ``out``, the tables and figures);
* :func:`delay_response`: the numbers of one delay (stability, peaks, the FRF);
* :func:`rao_input`: the linearised wave-elevation input (``--rao-sea`` / ``--rao-wave``);
* :func:`write_frf_tables`: an FRF as CSV (and Parquet);
* the figures, each a matplotlib :class:`~matplotlib.figure.Figure` (no pyplot state, no
  backend switch): :func:`loop_bode_figure`, :func:`loop_nyquist_figure`, :func:`frf_figure`,
  :func:`rao_figure`, :func:`root_locus_figure`; :func:`save_figure` writes one,
  :func:`frequency_figures` writes them all as ``jacketctl freq --out`` does.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import permutations
from typing import Any

import numpy as np

try:  # Parquet is optional: the CSV carries the same numbers (pyarrow loads in ~30 ms)
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError:  # pragma: no cover - pyarrow is a dependency
    pa = pq = None

from .. import __version__
from ..analysis import frequency as fr
from ..analysis import margin as delay
from ..controllers.loop import ClosedLoop
from ..controllers.seastate import SpectralError
from ..model.forces import IrregularWave, MorisonWave
from ..model.presets import added_mass_echo, parse_preset_spec

__all__ = ["OUTPUT_GROUPS", "RaoInput", "DelayResponse", "rao_input", "delay_response",
           "default_frequency_band", "frequency_study", "frf_table_name", "write_frf_tables",
           "loop_bode_figure", "loop_nyquist_figure", "frf_figure", "rao_figure",
           "root_locus_figure", "save_figure", "frequency_figures", "characteristic_loci",
           "loci_crossings", "loop_loci_figure", "delay_vector", "delay_text",
           "delay_vector_loci", "delay_vector_loci_figure"]

#: The output groups, in the order of the objects' ``outputs`` and of the FRF's groups.
OUTPUT_GROUPS = ("floors", "accel", "control", "stroke")


@dataclass(frozen=True)
class RaoInput:
    """What the wave-elevation input ``eta`` is linearised with.

    Attributes
    ----------
    base : MorisonWave
        The regular-wave Morison force of the jacket and water (modal, on the platform's
        modes).
    sea : SeaState or None
        The sea state of the Borgman linearisation of the drag; None: the small-amplitude
        limit (the drag linearised about the current).
    label : str or None
        ``"sea <SPEC>"`` with a sea state; None otherwise (the objects then carry the
        linearisation's own name, ``"small-amplitude"``).
    warnings : tuple of str
        Warnings about the input (an uncalibrated wave force).
    """

    base: Any
    sea: Any = None
    label: str | None = None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class DelayResponse:
    """The frequency-domain numbers of one delay (:func:`delay_response`).

    Attributes
    ----------
    tau : float or tuple of float
        Delay, s; a tuple: one delay per actuator channel (distinct values).
    stability : LoopStability or DelayVectorStability
        Exact stability of the loop at ``tau`` with its rightmost root
        (:func:`jacketctl.analysis.margin.loop_stability`); for a delay vector the
        collocation's (:func:`jacketctl.analysis.margin.loop_stability_delays`, ``stable``
        None when it has not settled).
    peaks : dict
        Channel or block name -> :class:`~jacketctl.analysis.frequency.ChannelPeak` (peak
        gain in the output's unit per unit input, at rad/s; both None when unstable).
    frf : FrequencyResponse or None
        The FRF on the given frequencies, force columns then ``eta``; None when the loop is
        unstable at ``tau`` (no steady state).
    rao_stable : bool or None
        Exact stability of the ``eta`` channels' equivalent loop (None without ``eta``, or
        when a sea-state linearisation failed where the loop is unstable).
    rao_label : str or None
        The ``eta`` linearisation (``"small-amplitude"``, ``"sea <SPEC>"``; None without
        ``eta``).
    warnings : tuple of str
        Warnings of this delay (a failed linearisation where the loop is unstable).
    """

    tau: float
    stability: Any
    peaks: dict
    frf: Any
    rao_stable: bool | None = None
    rao_label: str | None = None
    warnings: tuple[str, ...] = ()


# ------------------------------------------------------------------ inputs
def rao_input(preset, platform, *, sea: str | None = None, wave: str | None = None,
              name: str | None = None) -> RaoInput:
    """The linearised wave-elevation input of ``eta`` (``jacketctl freq --rao-sea`` /
    ``--rao-wave``).

    Parameters
    ----------
    preset : Preset
        The resolved preset (:func:`jacketctl.model.presets.resolve_preset`): its jacket
        description and wave force.
    platform : Platform
        Its platform (the modes the force is projected on).
    sea : str, optional
        A sea state ``SPECTRUM:hs=H:tp=T[:gamma=G][:FILE][:key=value...]`` (a leading
        ``sea:`` is allowed): the drag is linearised at its Borgman fixed point.
    wave : str, optional
        ``wave[:FILE][:key=value...]``: the jacket and water of the small-amplitude
        linearisation (default: the preset's wave force).
    name : str, optional
        The preset's name in the warning about an uncalibrated wave force (default
        ``preset.name``).

    Returns
    -------
    RaoInput

    Raises
    ------
    ValueError
        Both ``sea`` and ``wave``, a bad specification
        (:class:`~jacketctl.model.forces.ForceError`), or a specification of another kind.
    """
    if sea is not None and wave is not None:
        raise ValueError("give the jacket and water keys in the sea state instead of a wave")
    if sea is not None:
        text = sea.strip()
        if text.lower().startswith("sea:"):
            text = text[4:]
        # the preset's jacket description (file or inline) lends itself to the sea
        force = parse_preset_spec(f"sea:{text}", platform.n_modes, preset)
        if not isinstance(force, IrregularWave):  # parse_force of "sea:..." is one
            raise ValueError(f"not a sea state: {sea!r}")
        own = ("wave", f"wave:{preset.wave_source()}")
        # (with added_mass = "legs": the force as given, projected on the wet modes)
        base = (preset.wave_force(platform) if force.base.spec in own
                else preset.model_force(force.base))
        plain, sea_state, label = force.base.spec == "wave", force.sea, f"sea {text}"
    elif wave is not None:
        base = preset.model_force(parse_preset_spec(wave.strip(), platform.n_modes, preset))
        if not isinstance(base, MorisonWave):
            raise ValueError(f"expected wave[:FILE][:key=value...], got {wave!r}")
        plain, sea_state, label = False, None, None
    else:
        base, plain, sea_state, label = preset.wave_force(platform), True, None, None
    msgs: tuple[str, ...] = ()
    if plain and not preset.wave_calibrated:
        who = preset.name if name is None else name
        msgs = (f"preset {who!r}: its wave force's Cd, Cm are not calibrated (the "
                "packaged placeholder jacket); --preset paper-calibrated has a regular-wave "
                "fit",)
    return RaoInput(base, sea_state, label, msgs)


def _check_forces(forces, n: int) -> list[int] | None:
    if forces is None:
        return None
    out = [int(i) for i in forces]
    if any(i != f for i, f in zip(out, forces, strict=True)) or len(set(out)) != len(out) \
            or not all(1 <= i <= n for i in out):
        raise ValueError(f"forces: distinct 1-based force components from 1..{n}, "
                         f"got {list(forces)}")
    return out


def _check_outputs(outputs: Sequence[str]) -> list[str]:
    if isinstance(outputs, str):
        outputs = [outputs]
    bad = [o for o in outputs if o not in OUTPUT_GROUPS]
    if bad or not outputs:
        raise ValueError(f"outputs: choose from {', '.join(OUTPUT_GROUPS)}, got "
                         f"{list(outputs)}")
    return [g for g in OUTPUT_GROUPS if g in outputs]


def _check_gain(K, n: int, m: int = 1) -> np.ndarray:
    K = np.asarray(K, dtype=float)
    want = (n,) if m == 1 else (m, n)
    if K.shape != want or not np.all(np.isfinite(K)):
        what = f"a finite gain row of {n} entries" if m == 1 else \
            f"a finite {m} x {n} gain matrix (one row per actuator)"
        raise ValueError(f"K: {what}, got shape {K.shape}")
    return K


def _gain_of(platform, K) -> np.ndarray:
    """K checked against the platform: (n,) for one actuator, (m, n) for m."""
    return _check_gain(K, platform.n_states, platform.n_actuators)


def _bk(B, K) -> np.ndarray:
    """B K: np.outer for one actuator (the m = 1 operation), the product for m."""
    return np.outer(B, K) if np.ndim(K) == 1 else B @ K


def _strokes(platform) -> np.ndarray:
    """The stroke output: the row s (n,) for one TMD, the (m, n) stroke matrix for m."""
    return platform.stroke_vector() if platform.n_actuators == 1 else platform.stroke_matrix()


def default_frequency_band(A, B, K) -> tuple[float, float]:
    """The study's default band, rad/s: two decades beyond the poles of A and of A + B K
    (:func:`jacketctl.analysis.frequency.default_band` of each, joined); m actuators:
    B (n, m), K (m, n)."""
    b1, b2 = fr.default_band(A), fr.default_band(A + _bk(B, K))
    return (min(b1[0], b2[0]), max(b1[1], b2[1]))


def delay_vector(tau, m: int) -> float | tuple[float, ...]:
    """A delay of the study as it is computed: a float for a common delay (also for m
    equal entries: the common delay's exact path), or a tuple of m distinct-valued delays
    (s), one per actuator channel. One actuator: a float only.

    Raises
    ------
    ValueError
        Not finite and >= 0, or a vector whose length is not m.
    """
    if np.ndim(tau) == 0:
        t = float(tau)
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"tau: a finite delay >= 0 s, got {tau!r}")
        return t
    v = tuple(float(x) for x in np.asarray(tau, dtype=float).ravel())
    if len(v) != m or not all(math.isfinite(x) and x >= 0 for x in v):
        raise ValueError(f"delays: {m} finite delays >= 0 s (one per actuator channel), "
                         f"got {tau!r}")
    if all(x == v[0] for x in v):  # a common delay: the exact (interval-walk) numbers
        return v[0]
    return v


def delay_text(tau) -> str:
    """A delay for labels and messages: ``T`` (``%g``) or ``T1,..,Tm`` for a vector."""
    if isinstance(tau, tuple):
        return ",".join(f"{t:g}" for t in tau)
    return f"{tau:g}"


def _largest(tau) -> float:
    """The largest delay of a float or a delay vector, s."""
    return float(max(tau)) if isinstance(tau, tuple) else float(tau)


# ------------------------------------------------------------------ one delay
def delay_response(platform, K, tau, omega, *, outputs: Sequence[str] = OUTPUT_GROUPS,
                   forces: Sequence[int] | None = None, eta: RaoInput | None = None,
                   band: tuple[float, float], points: int = 4000) -> DelayResponse:
    """Stability, H-infinity peaks and the FRF of the delayed loop at one delay (or one
    delay vector: u_i(t) = K_i x(t - T_i)).

    Parameters
    ----------
    platform : Platform
        The model (N modes, n = 2 N + 2 states).
    K : (n,) or (m, n) array_like
        Static gain, u = +K x(t - tau), N per state unit (m actuators: one row each).
    tau : float or sequence of float
        Actuator delay, s (>= 0); m actuators: also one delay per channel (m,), the FRF
        then (jwI - A - sum_i B_i K_i e^{-jw T_i})^-1 D, the stability
        :func:`jacketctl.analysis.margin.loop_stability_delays` (collocation; ``stable``
        None when unsettled) and the peaks those of
        :meth:`jacketctl.controllers.loop.ClosedLoop.hinf_norm` at the delay vector. Equal
        entries are the common delay (the exact path, identical numbers).
    omega : (M,) array_like
        Frequencies of the FRF, rad/s.
    outputs : sequence of str
        Output groups from :data:`OUTPUT_GROUPS` (put in that order).
    forces : sequence of int, optional
        1-based modal force components; None: all of them (the columns of ``D``, exactly
        the default of ``jacketctl freq``); may be empty with ``eta``.
    eta : RaoInput, optional
        Add the wave-elevation input ``eta`` (per metre of wave amplitude).
    band : (w_min, w_max)
        Sweep band of the H-infinity search, rad/s.
    points : int
        Log-spaced sweep points of the search (each local maximum is then refined).

    Returns
    -------
    DelayResponse

    Raises
    ------
    SpectralError
        The sea-state linearisation of ``eta`` fails where the loop is stable (where it is
        unstable the ``eta`` peaks are None and a warning says so).
    """
    A, B, D = platform.matrices()
    C, s = platform.output_matrix(), _strokes(platform)
    K = _gain_of(platform, K)
    omega = np.asarray(omega, dtype=float)
    outputs = _check_outputs(outputs)
    sel = _check_forces(forces, D.shape[1])
    tau = delay_vector(tau, platform.n_actuators)
    vec = isinstance(tau, tuple)
    # one delay per channel: collocation (no interval walk exists over a delay vector)
    st = (delay.loop_stability_delays(A, B, K, tau) if vec
          else delay.loop_stability(A, B, K, tau, root=True))
    peaks: dict[str, Any] = {}
    frf = None
    if sel is None or sel:
        # the default (all force components) is exactly what freq computed before
        kw = {} if sel is None else {"input_names": tuple(f"f{i}" for i in sel)}
        Dsel = D if sel is None else D[:, [i - 1 for i in sel]]
        if vec:  # the controllers layer's m-input norms at a delay vector
            norms = ClosedLoop(platform, K, tau).hinf_norm(
                outputs=outputs, inputs=None if sel is None else sel, points=points,
                band=band)
        else:
            norms = fr.hinf_norms(A, B, Dsel, K, tau, C=C, s=s, outputs=outputs, band=band,
                                  points=points, **kw)
        peaks.update(norms.peaks)
        if st.stable:  # an unstable loop has no steady state: no FRF
            frf = fr.frequency_response(A, B, Dsel, K, tau, omega, C=C, s=s, outputs=outputs,
                                        **kw)
    rao_stable = rao_label = None
    msgs: list[str] = []
    if eta is not None:
        frf, eta_peaks, rao_stable, rao_label = _eta(platform, K, tau, eta, frf, omega,
                                                     outputs, band, points, bool(st.stable),
                                                     msgs)
        peaks.update(eta_peaks)
    return DelayResponse(tau, st, peaks, frf if st.stable else None, rao_stable, rao_label,
                         tuple(msgs))


def _eta(plat, K, tau, rao: RaoInput, frf, omega, outputs, band, points, stable, msgs):
    """The eta channels at one delay: (the FRF with the eta column appended when its loop is
    stable, their peaks, that loop's stability, the linearisation's label). A sea-state
    linearisation that fails where the loop itself is unstable gives null channels (no
    stationary response to linearise about) and rao_stable None; elsewhere it raises."""
    B = plat.matrices()[1]
    C, s = plat.output_matrix(), _strokes(plat)
    try:
        el = ClosedLoop(plat, K, tau).elevation_input(rao.sea, rao.base)
    except SpectralError as e:
        if stable:
            raise
        msgs.append(f"tau = {delay_text(tau)} s: --rao-sea: {e} (the loop is unstable): no "
                    "eta channels")
        probe = ClosedLoop(plat, K, tau).elevation_input(None, rao.base)  # for the names only
        names = fr.frequency_response(probe.A_eq, B, probe.columns, K, tau, omega[:1], C=C,
                                      s=s, outputs=outputs, input_names=("eta",))
        nulls = {k: fr.ChannelPeak(None, None) for k in (*names.channels(), *names.blocks())}
        return frf, nulls, None, rao.label
    kw = {"C": C, "s": s, "outputs": outputs, "input_names": ("eta",)}
    if isinstance(tau, tuple):  # a delay vector: the controllers layer's m-input norms
        norms = ClosedLoop(plat, K, tau).hinf_norm(outputs=outputs, inputs=["eta"],
                                                   points=points, sea=rao.sea, base=rao.base,
                                                   band=band)
    else:
        norms = fr.hinf_norms(el.A_eq, B, el.columns, K, tau, band=band, points=points, **kw)
    if norms.stable and stable:  # (only a stable loop's FRF is kept)
        r = fr.frequency_response(el.A_eq, B, el.columns, K, tau, omega, **kw)
        if frf is None:
            frf = r
        else:
            frf = dataclasses.replace(
                frf, groups={g: np.concatenate([frf.groups[g], r.groups[g]], axis=2)
                             for g in frf.groups},
                input_names=(*frf.input_names, "eta"))
    return frf, norms.peaks, bool(norms.stable), rao.label or el.linearisation


# ------------------------------------------------------------------ the study
def _finite(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def frequency_study(platform, K, taus: Sequence[float], *,
                    outputs: Sequence[str] = OUTPUT_GROUPS,
                    forces: Sequence[int] | None = None, eta: RaoInput | None = None,
                    band: tuple[float, float] | None = None, points: int = 4000,
                    frf_points: int = 400, inline_frf: bool = False, out: str | None = None,
                    preset=None, warnings: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The frequency-domain study of ``jacketctl freq``: one object per delay.

    Parameters
    ----------
    platform : Platform
        The model (N modes, n = 2 N + 2 states).
    K : (n,) or (m, n) array_like
        Static gain of u = +K x(t - tau) (m actuators: one row each; ``control[i]``,
        ``stroke[i]`` are then one output per actuator / TMD, for the forces and ``eta``
        alike: the elevation input, the Morison force per metre of wave amplitude, does not
        depend on the gain).
    taus : sequence of float or of (m,) sequences
        Distinct delays, s (>= 0), one object each, in this order; m actuators: an item
        may be a delay vector (one delay per channel, u_i(t) = K_i x(t - T_i),
        :func:`delay_response`); its object's ``tau_s`` is then the largest delay and
        ``delays_s`` the vector (m equal entries: exactly the common delay's object plus
        ``delays_s``).
    outputs : sequence of str
        Output groups from :data:`OUTPUT_GROUPS` (floor displacements m, absolute floor
        accelerations m/s^2, the applied force N, the TMD stroke m); reported in that order.
    forces : sequence of int, optional
        1-based modal force components; None: all of them (``jacketctl freq`` without
        ``--inputs``); may be empty with ``eta``.
    eta : RaoInput, optional
        Add the wave-elevation input ``eta`` (:func:`rao_input`).
    band : (w_min, w_max), optional
        Band of the H-infinity sweep and of the FRF, rad/s (default
        :func:`default_frequency_band`).
    points : int
        Log-spaced sweep points of the H-infinity search, 16 .. 1 000 000.
    frf_points : int
        Log-spaced FRF frequencies over the band, 2 .. 100 000.
    inline_frf : bool
        Put the FRF arrays into the objects (key ``frf``).
    out : str, optional
        Folder (created) of the FRF tables (:func:`write_frf_tables`) and the figures
        (:func:`frequency_figures`), listed in each object's ``files``.
    preset : Preset, optional
        The resolved preset of ``platform``, for the ``added_mass`` key (without one: the
        platform as given, option None).
    warnings : sequence of str
        Warnings of the run so far (e.g. of resolving the preset); the study adds its own
        (``eta``'s, a failed linearisation's).

    Returns
    -------
    list of dict
        Exactly the objects ``jacketctl freq --json`` prints (docs/frequency.md), in its key
        order: ``schema``, ``version``, ``tau_s``, ``stable``, ``gain`` ((n,) array),
        ``outputs``, ``inputs``, ``rao_linearisation``, ``rao_stable``, ``hinf``, ``loop``,
        ``rightmost_root``, ``decay_rate_1_s``, ``band_rad_s``, ``sweep_points``,
        ``warnings`` (the run's: the same list in every object), ``added_mass``, for m
        actuators ``actuators`` (m; ``gain`` then (m, n), ``loop`` also has ``crossings``,
        :func:`loci_crossings`), then
        ``frf`` (with ``inline_frf``; arrays, None when unstable) and ``files`` (with
        ``out``). Arrays are numpy arrays where the JSON has lists
        (:func:`jacketctl.io.jsonsafe.jsonable` converts) and a missing number is None.

    Raises
    ------
    ValueError
        Bad delays, outputs, forces, band or point counts; ``eta`` not a :class:`RaoInput`.
    SpectralError
        A sea-state linearisation of ``eta`` fails where the loop is stable.
    """
    A, B, D = platform.matrices()
    K = _gain_of(platform, K)
    m_act = platform.n_actuators
    if eta is not None and not isinstance(eta, RaoInput):
        raise ValueError(f"eta: expected a RaoInput (rao_input), got {type(eta).__name__}")
    vectors = [np.ndim(t) > 0 for t in taus]  # the items given as delay vectors
    if m_act == 1 and any(vectors):
        raise ValueError("taus: one actuator: one delay per object, not a delay vector")
    if any(vectors):
        taus = [delay_vector(t, m_act) for t in taus]
    else:
        taus = [float(t) for t in taus]
        if not taus or any(not (math.isfinite(t) and t >= 0) for t in taus):
            raise ValueError(f"taus: finite delays >= 0 s, got {taus}")
    if not taus:
        raise ValueError("taus: at least one delay")
    if len(set(taus)) != len(taus):
        raise ValueError(f"taus: repeated delay in {taus}")
    outputs = _check_outputs(outputs)
    sel = _check_forces(forces, D.shape[1])
    if sel is not None and not sel and eta is None:
        raise ValueError("forces: empty without eta: no input")
    if not 16 <= points <= 1_000_000:
        raise ValueError(f"points: between 16 and 1000000, got {points}")
    if not 2 <= frf_points <= 100_000:
        raise ValueError(f"frf_points: between 2 and 100000, got {frf_points}")
    if band is None:
        band = default_frequency_band(A, B, K)
    else:
        band = (float(band[0]), float(band[1]))
        if not 0 < band[0] < band[1] or not math.isfinite(band[1]):
            raise ValueError(f"band: need 0 < w_min < w_max rad/s, got {band}")
    msgs = [*warnings, *(eta.warnings if eta is not None else ())]
    fnames = [f"f{i}" for i in (range(1, D.shape[1] + 1) if sel is None else sel)]
    omega = np.geomspace(band[0], band[1], frf_points)
    top = max(_largest(t) for t in taus)
    res = delay.delay_analysis(A, B, K, tau_max=top + 0.01, max_crossings=0)
    if out is not None:
        os.makedirs(out, exist_ok=True)
    objs: list[dict[str, Any]] = []
    frfs = []
    for tau, given_vec in zip(taus, vectors, strict=True):
        r = delay_response(platform, K, tau, omega, outputs=outputs, forces=sel, eta=eta,
                           band=band, points=points)
        msgs.extend(r.warnings)
        frfs.append(r.frf)
        z = r.stability.rightmost_root
        obj: dict[str, Any] = {
            "schema": 1,
            "version": __version__,
            "tau_s": _largest(tau),
            # a delay vector's collocation may not settle: null, not a guess
            "stable": None if r.stability.stable is None else bool(r.stability.stable),
            "gain": K,
            "outputs": outputs,
            "inputs": [*fnames, *(("eta",) if eta is not None else ())],
            "rao_linearisation": r.rao_label,
            "rao_stable": r.rao_stable,
            "hinf": {k: {"peak_gain": v.peak_gain, "peak_omega_rad_s": v.peak_omega}
                     for k, v in r.peaks.items()},
            "loop": {"crossovers_rad_s": list(res.crossing_frequencies),
                     "delay_margin_s": res.delay_margin,
                     "stable_at_zero": res.stable_at_zero},
            "rightmost_root": None if z is None else [z.real, z.imag],
            "decay_rate_1_s": None if z is None else _finite(-z.real),
            "band_rad_s": list(band),
            "sweep_points": points,
            "warnings": msgs,  # the run's warnings: one list, shared by every object
            **added_mass_echo(preset, platform),
        }
        if m_act > 1:  # control[i], stroke[i]: one output per actuator / TMD
            obj["actuators"] = m_act
            obj["loop"]["crossings"] = loci_crossings(platform, K, res)
        if given_vec:  # the delay of each actuator channel, s
            obj["delays_s"] = (list(tau) if isinstance(tau, tuple)
                               else [tau] * m_act)
        # An unstable loop has no steady state: no FRF (None), no table, not in the figure.
        if inline_frf:
            obj["frf"] = None if r.frf is None else {
                "omega_rad_s": r.frf.omega,
                "channels": {k: {"gain": np.abs(h), "phase_rad": np.angle(h)}
                             for k, h in r.frf.channels().items()}}
        if out is not None:
            obj["files"] = [] if r.frf is None else write_frf_tables(r.frf, out, tau)
        objs.append(obj)
    if out is not None:
        figs = frequency_figures(platform, K, taus, frfs, omega, out, outputs=outputs,
                                 forces=sel, analysis=res)
        for o in objs:
            o["files"] = o["files"] + figs
    return objs


# ------------------------------------------------------------------ tables
def frf_table_name(tau) -> str:
    """The file stem of the FRF tables at delay ``tau`` (s): ``frf_tau<T>``, the delay
    written with 6 significant digits and its ``.`` as ``p`` (``frf_tau0p03``); a delay
    vector (a tuple, one per channel) ``frf_tau<T1>_<T2>..`` (``frf_tau0p005_0p02``)."""
    if isinstance(tau, tuple):
        return "frf_tau" + "_".join(f"{t:.6g}" for t in tau).replace(".", "p")
    return "frf_" + f"tau{tau:.6g}".replace(".", "p")


def write_frf_tables(frf, out_dir: str, tau: float) -> list[str]:
    """Write an FRF as a wide table: ``<out_dir>/frf_tau<T>.csv`` and ``.parquet``.

    Columns: ``omega_rad_s`` (rad/s), then ``<channel>_gain`` (|H|, the output's unit per
    unit input) and ``<channel>_phase_rad`` (arg H, rad) per SISO channel of
    :meth:`~jacketctl.analysis.frequency.FrequencyResponse.channels`, one row per frequency.
    The CSV writes every number with ``repr`` (it reads back exactly); the Parquet file has
    the same columns (skipped when pyarrow is not importable).

    Parameters
    ----------
    frf : FrequencyResponse
        The responses, (m,) frequencies.
    out_dir : str
        Existing folder.
    tau : float or tuple of float
        The delay (or delay vector), s (the file name, :func:`frf_table_name`).

    Returns
    -------
    list of str
        The paths written (CSV first).
    """
    cols = {"omega_rad_s": np.asarray(frf.omega, dtype=float)}
    for k, h in frf.channels().items():
        cols[f"{k}_gain"] = np.abs(h)
        cols[f"{k}_phase_rad"] = np.angle(h)
    path = os.path.join(out_dir, f"{frf_table_name(tau)}.csv")
    names = list(cols)
    data = np.column_stack([cols[c] for c in names])
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(f'"{c}"' for c in names) + "\n")
        for row in data:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    files = [path]
    if pq is None:
        return files
    ppath = os.path.join(out_dir, f"{frf_table_name(tau)}.parquet")
    pq.write_table(pa.table({c: cols[c] for c in names}), ppath)
    return files + [ppath]


# ------------------------------------------------------------------ figures
def _figure(**kw):
    from matplotlib.figure import Figure

    return Figure(**kw)


def _loop_grid(band) -> np.ndarray:
    # L on a dense grid of its own (the tables' grid may be coarse)
    return np.geomspace(float(band[0]), float(band[1]), 4000)


def loop_bode_figure(platform, K, taus: Sequence[float], band: tuple[float, float], *,
                     crossovers: Sequence[float] | None = None):
    """Bode plot of the loop transfer L(jw) = K (jwI - A)^-1 B (u = +K x, critical point +1).

    Top: |L| (log-log, 4000 points over ``band``) with |L| = 1 and the gain crossovers
    (dashed); bottom: the unwrapped phase of L e^{-j w tau} (deg) at each delay and the
    delay's own phase lag -w tau at the largest delay (the delay leaves |L| unchanged).

    Parameters
    ----------
    platform : Platform
    K : (n,) array_like
        Static gain.
    taus : sequence of float
        Delays, s.
    band : (w_min, w_max)
        Frequencies, rad/s.
    crossovers : sequence of float, optional
        Gain crossovers, rad/s (default: those of
        :func:`jacketctl.analysis.margin.delay_analysis`).

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: ``axes[0]`` |L|, ``axes[1]`` the phases (one line per delay, then the
        lag).
    """
    A, B, _ = platform.matrices()
    _single_loop(platform, "loop_bode_figure")
    K = _check_gain(K, A.shape[0])
    if crossovers is None:
        crossovers = delay.delay_analysis(A, B, K, tau_max=max(taus) + 0.01,
                                          max_crossings=0).crossing_frequencies
    omega_l = _loop_grid(band)
    L = fr.loop_transfer(A, B, K, omega_l)
    fig = _figure(figsize=(7, 6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.loglog(omega_l, np.abs(L), color="k")
    ax1.axhline(1.0, color="gray", ls=":")
    for w in crossovers:
        ax1.axvline(w, color="tab:red", ls="--", lw=0.8)
        ax2.axvline(w, color="tab:red", ls="--", lw=0.8)
    ax1.set_ylabel("|L(jw)|")
    ax1.set_title("Loop transfer L = K (jwI - A)^-1 B (u = +K x, critical point +1)")
    for tau in taus:
        ph = np.unwrap(np.angle(L * np.exp(-1j * omega_l * tau)))
        ax2.semilogx(omega_l, np.degrees(ph), label=f"arg L e^(-jw tau), tau = {tau:g} s")
    ax2.semilogx(omega_l, -np.degrees(omega_l * max(taus)), ls=":", color="gray",
                 label=f"delay phase lag -w tau, tau = {max(taus):g} s")
    ax2.set_xlabel("w (rad/s)")
    ax2.set_ylabel("phase (deg)")
    ax2.legend(fontsize=7)
    return fig


def loop_nyquist_figure(platform, K, taus: Sequence[float], band: tuple[float, float]):
    """Nyquist plot of L(jw) e^{-jw tau} at each delay (4000 points over ``band``, rad/s;
    the mirror image for w < 0 faint), the unit circle and the critical point +1, in the
    window |Re|, |Im| <= 3 that decides stability (|L| may reach ~1e3).

    Returns
    -------
    matplotlib.figure.Figure
        One axes: the unit circle, then per delay its curve and mirror, then the point +1.
    """
    A, B, _ = platform.matrices()
    _single_loop(platform, "loop_nyquist_figure")
    K = _check_gain(K, A.shape[0])
    omega_l = _loop_grid(band)
    L = fr.loop_transfer(A, B, K, omega_l)
    fig = _figure(figsize=(6, 6))
    ax = fig.subplots()
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="gray", ls=":", label="unit circle")
    for tau in taus:
        Ld = L * np.exp(-1j * omega_l * tau)
        ax.plot(Ld.real, Ld.imag, label=f"tau = {tau:g} s")
        ax.plot(Ld.real, -Ld.imag, color=ax.lines[-1].get_color(), alpha=0.3)
    ax.plot([1.0], [0.0], "r+", ms=12, label="critical point +1")
    ax.set_xlim(-3.0, 3.0)
    ax.set_ylim(-3.0, 3.0)
    ax.set_aspect("equal")
    ax.set_title("Nyquist of L(jw) e^(-jw tau) (window |Re|, |Im| <= 3)")
    ax.legend(fontsize=7)
    return fig


def _single_loop(platform, what: str) -> None:
    if platform.n_actuators > 1:
        raise ValueError(f"{what}: a SISO loop plot; this platform has "
                         f"{platform.n_actuators} actuators: use loop_loci_figure (the "
                         "characteristic loci of the m x m loop)")


def characteristic_loci(platform, K, omega) -> np.ndarray:
    """The characteristic loci: the eigenvalues lambda_i(j w) of the m x m loop transfer
    L(j w) = K (j w I - A)^-1 B at ``omega`` (rad/s, (M,)), shape (M, m) complex.

    A common delay tau multiplies every eigenvalue by e^{-j w tau}: the loop loses stability
    where a locus e^{-j w tau} lambda_i(j w) reaches +1, i.e. where |lambda_i| = 1 (the gain
    crossings of :func:`jacketctl.analysis.margin.delay_analysis`) at w tau = arg lambda_i
    (mod 2 pi). Each column is one branch, continued from frequency to frequency by the
    closest matching of eigenvalues (so a line per locus can be drawn); m = 1: the column
    is L itself.
    """
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    L = fr.loop_transfer(A, B, K, omega)
    if L.ndim == 1:
        return L[:, None]
    return _branches(np.linalg.eigvals(L))  # (M, m)


def _branches(ev: np.ndarray) -> np.ndarray:
    """Eigenvalues (M, m) reordered row by row into continuous branches (closest match)."""
    m = ev.shape[1]
    if m > 6:  # the matching below is over m! orderings; larger m: unordered branches
        return ev
    perms = [list(p) for p in permutations(range(m))]
    for i in range(1, ev.shape[0]):
        prev = ev[i - 1]
        best = min(perms, key=lambda p, row=ev[i]: float(np.sum(np.abs(row[p] - prev))))
        ev[i] = ev[i][best]
    return ev


def delay_vector_loci(platform, K, taus, omega) -> np.ndarray:
    """The loci of the delayed m x m loop with one delay per channel: the eigenvalues of
    L(j w) diag(e^{-j w T_1}, .., e^{-j w T_m}) (L = K (j w I - A)^-1 B) at ``omega``
    (rad/s, (M,)), shape (M, m) complex, as continuous branches.

    The characteristic equation det(sI - A - sum_i B_i K_i e^{-s T_i}) = 0 is
    det(I - L(s) diag(e^{-s T_i})) = 0: the loop is on the stability boundary where a
    locus passes through +1 (the generalised Nyquist criterion, critical point +1 as
    u = +K x). ``taus`` (m,) delays, s.
    """
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    omega = np.asarray(omega, dtype=float)
    t = np.asarray(taus, dtype=float).ravel()
    if t.size != platform.n_actuators:
        raise ValueError(f"taus: {platform.n_actuators} delays, got {t.size}")
    L = fr.loop_transfer(A, B, K, omega)
    if L.ndim == 1:
        return (L * np.exp(-1j * omega * t[0]))[:, None]
    theta = np.exp(-1j * omega[:, None] * t[None, :])  # (M, m): the channels' delay factors
    return _branches(np.linalg.eigvals(L * theta[:, None, :]))


def delay_vector_loci_figure(platform, K, delay_vectors: Sequence, band: tuple[float, float]):
    """The loci of L(j w) diag(e^{-j w T_i}) (:func:`delay_vector_loci`, 4000 points over
    ``band``, rad/s) for each delay vector (one delay per channel, s), against the unit
    circle and the critical point +1, in the window |Re|, |Im| <= 3.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: the unit circle, then per delay vector one line per branch (the mirror
        image for w < 0 faint), then the point +1.
    """
    omega_l = _loop_grid(band)
    fig = _figure(figsize=(6, 6))
    ax = fig.subplots()
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="gray", ls=":", label="unit circle")
    for tv in delay_vectors:
        ev = delay_vector_loci(platform, K, tv, omega_l)
        lab = delay_text(tuple(float(x) for x in tv))
        for i in range(ev.shape[1]):
            ax.plot(ev[:, i].real, ev[:, i].imag, label=f"branch {i + 1}, T = {lab} s")
            ax.plot(ev[:, i].real, -ev[:, i].imag, color=ax.lines[-1].get_color(), alpha=0.3)
    ax.plot([1.0], [0.0], "r+", ms=12, label="critical point +1")
    ax.set_xlim(-3.0, 3.0)
    ax.set_ylim(-3.0, 3.0)
    ax.set_aspect("equal")
    ax.set_title("Loci of L(jw) diag(e^(-jw T_i)) (one delay per channel)", fontsize=9)
    ax.legend(fontsize=7)
    return fig


def loci_crossings(platform, K, analysis=None) -> list[dict[str, Any]]:
    """At each gain crossing w_c (rad/s) of the m x m loop (those of
    :func:`jacketctl.analysis.margin.delay_analysis`; ``analysis`` its result, default
    computed to tau_max = 1 s), the eigenvalue of L(j w_c) on the unit circle: a list of
    ``{"omega_rad_s", "eigenvalue": [re, im], "modulus", "tau_s"}``, ``tau_s`` the first
    common delay at which that locus e^{-j w tau} lambda passes through +1, arg(lambda) /
    w_c with the argument in [0, 2 pi) (the delay margin is the least over the
    destabilising crossings)."""
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    if analysis is None:
        analysis = delay.delay_analysis(A, B, K, tau_max=1.0, max_crossings=0)
    out = []
    for w in analysis.crossing_frequencies:
        L = fr.loop_transfer(A, B, K, [w])
        ev = np.linalg.eigvals(L[0]) if L.ndim == 3 else L
        lam = complex(ev[int(np.argmin(np.abs(np.abs(ev) - 1.0)))])
        out.append({"omega_rad_s": float(w), "eigenvalue": [lam.real, lam.imag],
                    "modulus": abs(lam),
                    "tau_s": float(np.mod(np.angle(lam), 2.0 * np.pi) / w)})
    return out


def loop_loci_figure(platform, K, band: tuple[float, float], *, analysis=None):
    """The characteristic loci of the m x m loop L(j w) = K (j w I - A)^-1 B
    (:func:`characteristic_loci`, 4000 points over ``band``, rad/s) against the unit circle
    and the critical point +1, with the exact gain crossings of
    :func:`jacketctl.analysis.margin.delay_analysis` marked (:func:`loci_crossings`: the
    eigenvalue of modulus 1 at each crossing frequency); the MIMO counterpart of
    :func:`loop_bode_figure` and :func:`loop_nyquist_figure`.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: ``axes[0]`` the loci in the complex plane (window |Re|, |Im| <= 3; one
        line per branch, the mirror image for w < 0 faint, then the unit circle, the
        crossings as red crosses and +1); ``axes[1]`` |lambda_i(j w)| against w (log-log)
        with |lambda| = 1 and the crossing frequencies (dashed).
    """
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    if analysis is None:
        analysis = delay.delay_analysis(A, B, K, tau_max=1.0, max_crossings=0)
    omega_l = _loop_grid(band)
    ev = characteristic_loci(platform, K, omega_l)
    cross = loci_crossings(platform, K, analysis)
    fig = _figure(figsize=(11, 5))
    ax, ax2 = fig.subplots(1, 2)
    for i in range(ev.shape[1]):
        ax.plot(ev[:, i].real, ev[:, i].imag, label=f"lambda_{i + 1}(jw)")
        ax.plot(ev[:, i].real, -ev[:, i].imag, color=ax.lines[-1].get_color(), alpha=0.3)
        ax2.loglog(omega_l, np.abs(ev[:, i]), color=ax.lines[-1].get_color(),
                   label=f"|lambda_{i + 1}(jw)|")
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="gray", ls=":", label="unit circle")
    if cross:
        ax.plot([c["eigenvalue"][0] for c in cross], [c["eigenvalue"][1] for c in cross],
                "x", color="tab:red", ms=9, label="exact gain crossings")
    ax.plot([1.0], [0.0], "r+", ms=12, label="critical point +1")
    ax.set_xlim(-3.0, 3.0)
    ax.set_ylim(-3.0, 3.0)
    ax.set_aspect("equal")
    ax.set_title("Characteristic loci: eig K (jwI - A)^-1 B (u = +K x)", fontsize=9)
    ax.legend(fontsize=7)
    ax2.axhline(1.0, color="gray", ls=":")
    for c in cross:
        ax2.axvline(c["omega_rad_s"], color="tab:red", ls="--", lw=0.8)
    dm = analysis.delay_margin
    ax2.set_title("gain crossings |lambda_i| = 1; common-delay margin "
                  + ("none (delay-independent)" if dm is None else f"{dm:.6g} s"), fontsize=9)
    ax2.set_xlabel("w (rad/s)")
    ax2.legend(fontsize=7)
    return fig


def frf_figure(platform, K, taus: Sequence[float], frfs: Sequence, omega, *,
               outputs: Sequence[str] = OUTPUT_GROUPS, force: int = 1):
    """Closed-loop FRF magnitudes from the modal force component ``force``, controlled at
    each delay against uncontrolled (K = 0): one log-log panel per floor, acceleration and
    stroke channel (the applied force is 0 uncontrolled: not drawn).

    Parameters
    ----------
    platform : Platform
    K : (n,) array_like
        Static gain (its shape only: the controlled curves are ``frfs``).
    taus : sequence of float or of tuple
        Delays (or delay vectors, one delay per channel), s.
    frfs : sequence of FrequencyResponse or None
        The FRF at each delay on ``omega`` (:attr:`DelayResponse.frf`); None: unstable there,
        left out and named in the title.
    omega : (m,) array_like
        Frequencies, rad/s.
    outputs : sequence of str
        Output groups.
    force : int
        1-based force component.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per channel ``"<output><-f<force>"``; in each the uncontrolled line first,
        then one per stable delay.
    """
    A, B, D = platform.matrices()
    K = _gain_of(platform, K)
    omega = np.asarray(omega, dtype=float)
    outputs = _check_outputs(outputs)
    unstable = [delay_text(t) for t, f in zip(taus, frfs, strict=True) if f is None]
    unc = fr.frequency_response(A, B, D, np.zeros_like(K), 0.0, omega,
                                C=platform.output_matrix(), s=_strokes(platform),
                                outputs=outputs)
    names = [k for k in unc.channels() if k.endswith(f"<-f{force}")
             and not k.startswith("control")]
    if not names:
        raise ValueError(f"frf_figure: no channel from f{force} among outputs {outputs} "
                         "(the control force is not drawn)")
    fig = _figure(figsize=(7, 2.2 * len(names) + 1))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
    for ax, nm in zip(axes[:, 0], names, strict=True):
        ax.loglog(omega, np.abs(unc.channels()[nm]), color="k", ls="--", label="uncontrolled")
        for tau, f in zip(taus, frfs, strict=True):
            if f is None:  # unstable at this delay: no steady-state response
                continue
            if nm in f.channels():
                ax.loglog(omega, np.abs(f.channels()[nm]),
                          label=f"controlled, tau = {delay_text(tau)} s")
        ax.set_ylabel(f"|{nm}|", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    if unstable:
        sep = "; " if any("," in u for u in unstable) else ", "  # m = 1: as before
        axes[0, 0].set_title("unstable (no steady state, not shown): tau = "
                             + sep.join(unstable) + " s", fontsize=8)
    axes[-1, 0].set_xlabel("w (rad/s)")
    return fig


def rao_figure(taus: Sequence[float], frfs: Sequence, omega):
    """The RAO: floor, acceleration and stroke responses per metre of wave amplitude
    (channels ``"<output><-eta"``, log-log) at each delay whose FRF has ``eta``.

    Parameters
    ----------
    taus : sequence of float
        Delays, s.
    frfs : sequence of FrequencyResponse or None
        The FRF at each delay on ``omega`` (None: unstable, left out).
    omega : (m,) array_like
        Frequencies, rad/s.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per ``eta`` channel (the force's excluded), one line per delay.

    Raises
    ------
    ValueError
        No FRF has an ``eta`` input.
    """
    omega = np.asarray(omega, dtype=float)
    rao = [(tau, f) for tau, f in zip(taus, frfs, strict=True)
           if f is not None and "eta" in f.input_names]
    if not rao:
        raise ValueError("rao_figure: no stable delay has an eta input")
    names = [k for k in rao[0][1].channels() if k.endswith("<-eta")
             and not k.startswith("control")]
    if not names:
        raise ValueError("rao_figure: no eta channel but the control force's")
    fig = _figure(figsize=(7, 2.2 * len(names) + 1))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
    for ax, nm in zip(axes[:, 0], names, strict=True):
        for tau, f in rao:
            ax.loglog(omega, np.abs(f.channels()[nm]), label=f"tau = {delay_text(tau)} s")
        ax.set_ylabel(f"|{nm}| per m", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].set_title("RAO: response per metre of wave amplitude (linearised Morison "
                         "force)", fontsize=8)
    axes[-1, 0].set_xlabel("w (rad/s)")
    return fig


def root_locus_figure(platform, K, taus: Sequence[float], *,
                      delay_margin: float | None = None, grid_points: int = 31):
    """The real parts of the 4 rightmost characteristic roots (1/s) against the delay,
    0 .. max(max(taus), 1.5 x the delay margin) s on ``grid_points`` delays, with the exact
    stability switches of :func:`jacketctl.analysis.margin.delay_analysis` (dashed: red
    destabilising, green stabilising) and Re s = 0.

    Parameters
    ----------
    platform : Platform
    K : (n,) array_like
        Static gain.
    taus : sequence of float
        Delays, s (the range's lower end).
    delay_margin : float, optional
        The delay margin, s (default: computed; None or 0: delay-independent).
    grid_points : int
        Delays of the locus.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: per delay of the grid a line of root markers, then the switches.
    """
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    if delay_margin is None:
        delay_margin = delay.delay_analysis(A, B, K, tau_max=max(taus) + 0.01,
                                            max_crossings=0).delay_margin
    top = max(taus)
    if delay_margin:
        top = max(top, 1.5 * delay_margin)
    top = top if top > 0 else 0.1
    grid = np.linspace(0.0, top, grid_points)
    full = delay.delay_analysis(A, B, K, tau_max=top, max_crossings=50)
    fig = _figure(figsize=(7, 4))
    ax = fig.subplots()
    for t in grid:
        try:
            z = delay.characteristic_roots(A, B, K, float(t), n_roots=4)
        except ValueError:
            continue
        ax.plot([t] * len(z), z.real, "k.", ms=3)
    for c in full.crossings:
        ax.axvline(c.tau, color="tab:red" if c.direction == "destabilising" else "tab:green",
                   ls="--", lw=0.8)
    ax.axhline(0.0, color="gray", lw=0.8)
    ax.set_xlabel("tau (s)")
    ax.set_ylabel("Re s of the rightmost roots (1/s)")
    ax.set_title("Root locus in the delay (dashed: exact stability switches)")
    return fig


def save_figure(fig, out_dir: str, name: str) -> str:
    """Write ``fig`` as ``<out_dir>/<name>`` (PNG, 110 dpi, tight layout); returns the
    path."""
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def frequency_figures(platform, K, taus: Sequence[float], frfs: Sequence, omega, out_dir: str,
                      *, outputs: Sequence[str] = OUTPUT_GROUPS,
                      forces: Sequence[int] | None = None, analysis=None) -> list[str]:
    """Write the figures of ``jacketctl freq --out`` into ``out_dir``: ``freq_bode.png``
    (:func:`loop_bode_figure`), ``freq_nyquist.png`` (:func:`loop_nyquist_figure`) (for m
    actuators instead ``freq_loci.png``, :func:`loop_loci_figure`),
    for delay vectors also ``freq_loci_delays.png``, :func:`delay_vector_loci_figure`),
    ``freq_frf.png`` (:func:`frf_figure` from the first force component), ``freq_rao.png``
    (:func:`rao_figure`, only when a stable delay has ``eta``) and ``freq_roots.png``
    (:func:`root_locus_figure`, in the common delay up to the largest delay given). With
    the output ``control`` alone there is no FRF or RAO
    figure (the uncontrolled force is 0, and the figures draw no force channel).

    Parameters
    ----------
    platform : Platform
    K : (n,) array_like
        Static gain.
    taus : sequence of float
        Delays, s.
    frfs : sequence of FrequencyResponse or None
        The FRF at each delay on ``omega`` (None: unstable).
    omega : (m,) array_like
        The FRFs' frequencies, rad/s (its ends are the loop figures' band).
    out_dir : str
        Existing folder.
    outputs : sequence of str
        Output groups of the FRF figure.
    forces : sequence of int, optional
        The force components of the FRFs (the figure uses the first; None or empty: f1).
    analysis : DelayAnalysis, optional
        :func:`jacketctl.analysis.margin.delay_analysis` of the loop (crossovers, delay
        margin); default computed.

    Returns
    -------
    list of str
        The paths written, in the order above.
    """
    A, B, _ = platform.matrices()
    K = _gain_of(platform, K)
    top = [_largest(t) for t in taus]  # the common-delay figures' range
    if analysis is None:
        analysis = delay.delay_analysis(A, B, K, tau_max=max(top) + 0.01, max_crossings=0)
    band = (float(omega[0]), float(omega[-1]))
    first = forces[0] if forces else 1
    outputs = _check_outputs(outputs)
    # the control force alone has nothing to draw against (0 uncontrolled): no FRF, RAO figure
    drawable = any(g != "control" for g in outputs)
    if platform.n_actuators > 1:  # an m x m loop: its characteristic loci, not a SISO Bode
        figs = [("freq_loci.png", loop_loci_figure(platform, K, band, analysis=analysis))]
        vecs = [t for t in taus if isinstance(t, tuple)]
        if vecs:  # one delay per channel: the loci of L(jw) diag(e^{-jw T_i}) against +1
            figs.append(("freq_loci_delays.png",
                         delay_vector_loci_figure(platform, K, vecs, band)))
    else:
        figs = [("freq_bode.png", loop_bode_figure(platform, K, taus, band,
                                                   crossovers=analysis.crossing_frequencies)),
                ("freq_nyquist.png", loop_nyquist_figure(platform, K, taus, band))]
    if drawable:
        figs.append(("freq_frf.png", frf_figure(platform, K, taus, frfs, omega,
                                                outputs=outputs, force=first)))
    if drawable and any(f is not None and "eta" in f.input_names for f in frfs):
        figs.append(("freq_rao.png", rao_figure(taus, frfs, omega)))
    figs.append(("freq_roots.png", root_locus_figure(platform, K, top,
                                                     delay_margin=analysis.delay_margin)))
    return [save_figure(fig, out_dir, name) for name, fig in figs]
