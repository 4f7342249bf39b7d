"""``jacketctl delays``: delay tolerance of every design, certified, exact and simulated.

Designs (on the preset's plant, mu of eq. (5) from the preset):

* ``SFC (ours)``: LMI (8) (:func:`jacketctl.synthesis.sfc.design_sfc`, feasp objective);
* ``SFC (published)``: the source's gain ``paper-sfc`` (no design, for comparison);
* ``DDSFC (Jensen, paper)``: Propositions 2-3 by cone complementarity at tau = 0.08 s, as
  in the source: the design file shipped in the package (:mod:`jacketctl.studies.shipped`, the same
  as ``reproduce``'s; its certificate of (22) re-checked on load), because the CCL path moves
  with the SCS patch version; ``redesign=True`` (``--redesign``) designs anew
  (:func:`jacketctl.synthesis.ddsfc.design_ddsfc`). The result's ``ddsfc_design`` says which
  design was used and how it was made;
* ``Wirtinger`` / ``Bessel-Legendre``: the design at the largest delay the
  Finsler/congruence synthesis certifies (:func:`jacketctl.synthesis.lkf.max_certified_delay`);
* ``margin-optimal``: :func:`jacketctl.synthesis.margin_opt.design_margin_optimal` (exact delay
  margin maximised with decay rate >= the SFC's, proxy tau = 0 floor amplitudes <= 1.1 x
  the SFC's).

Per design: the largest delay each condition (Jensen (22), Wirtinger, Bessel-Legendre)
certifies for its K with mu (analysis LMI, K fixed) and with mu = 0 (f = 0: the same footing
as the exact margin, to measure conservatism), the exact delay margin, the bound found by
simulation with the preset's wave force (:func:`jacketctl.studies.simbound.scan_simulated_bound`:
largest delay of the grid up to which every run's floor amplitudes stay within 10 % of
tau = 0; coarse 5 ms scan upward until the first failure, refined to 1 ms in the last
interval, capped at 2 x the exact margin and reported "beyond the scan" when nothing failed;
runs of the preset's length measured over its window), and the tau = 0 floor amplitudes and
control-force range.

Reproducibility across solver versions: the DDSFC row is the shipped design file, the same
under every SCS version. SFC and the Wirtinger / Bessel-Legendre designs are convex LMI
solves (Clarabel through cvxpy; the latter two at the end of a bisection on the design delay
to :data:`DESIGN_TOL`): a version change moves their gains at the solver's tolerance, unless it
flips an LMI answer within :data:`DESIGN_TOL` of the bisection's boundary. Measured with SCS
in place of Clarabel (``benchmarks/bar_design_sensitivity.py``): SFC and Wirtinger exact
margins within 1e-6 s, Bessel-Legendre (barely controlling, less well conditioned) 0.2322 vs
0.2307 s. The margin-optimal
design is path-dependent like CCL: Nelder-Mead on a nonsmooth function from the SFC (and
DDSFC) gain, where a relative 1e-9 perturbation of the start reaches another local optimum
(``benchmarks/bar_design_sensitivity.py``), so it moves with whatever moves the SFC gain
(Clarabel, cvxpy, numpy) and with scipy. The result records the versions (``environment``).

Designs are cached on disk (:mod:`jacketctl.studies.designcache`: keyed by their inputs, the design
code's hash and the solver versions; ``JACKETCTL_CACHE`` or ``~/.cache/jacketctl/delays``)
and re-verified in numpy when loaded.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.margin import delay_margin
from ..io.gains import NAMED_GAINS
from ..io.jsonsafe import jsonable
from ..io.provenance import environment
from ..io.report import Table
from ..io.tables import flat_rows, frame
from ..model.presets import get_preset
from ..synthesis.certificates import check_ddsfc, check_sfc
from ..synthesis.conditions import check_condition
from ..synthesis.errors import DesignError
from ..synthesis.lkf import max_certified_delay, max_certified_delay_fixed_gain
from .designcache import cache_root, cached
from .shipped import (
    DDSFC_DESIGN_TAU,
    ccl_settings,
    ddsfc_design_record,
    describe_ddsfc,
    load_shipped_ddsfc,
    make_ddsfc_design,
)
from .simbound import COARSE_FACTOR, SCAN_CAP_FACTOR, scan_cap, scan_simulated_bound

__all__ = ["DelaysSettings", "run_delays", "report_tables", "ddsfc_design", "DDSFC_TAU",
           "AMPLITUDE_FACTOR", "to_dataframe"]

DDSFC_TAU = DDSFC_DESIGN_TAU  # s, the source's design delay (the shipped design's)
CONDITION_DDSFC = "(22) (CCL, Proposition 3)"
AMPLITUDE_FACTOR = 1.1  # margin-optimal: proxy amplitudes within 10 % of the SFC's
ANALYSIS_TOL = 1e-4  # s, bisection tolerance of the fixed-K analysis
DESIGN_TOL = 1e-3  # s, bisection tolerance of the Wirtinger / Bessel-Legendre designs
CONDITIONS = ("jensen", "wirtinger", "bessel-legendre")


@dataclass(frozen=True)
class DelaysSettings:
    """What to run. ``grid_step_s``: fine delay grid of the simulated bounds (s);
    ``redesign``: design DDSFC anew instead of loading the shipped design file."""

    preset: str = "paper-calibrated"
    grid_step_s: float = 0.001
    solver: str = "CLARABEL"
    cache_dir: str | None = None
    use_cache: bool = True
    redesign: bool = False  # design DDSFC anew instead of using the shipped design file


# ------------------------------------------------------------------ cache
def _cached(s: DelaysSettings, kind: str, arrays: tuple, make: Callable[[], dict],
            verify: Callable[[dict], bool], **inputs) -> tuple[dict, bool]:
    """A JSON-able design dict from the design cache (:mod:`jacketctl.studies.designcache`: keyed by
    inputs, design code and solver versions) if it re-verifies, else ``make()`` (stored)."""
    return cached(kind, cache_root("delays", s.cache_dir), arrays, make, verify,
                  use_cache=s.use_cache, **inputs)


# ------------------------------------------------------------------ designs
def ddsfc_design(A, B, D, mu: float, s: DelaysSettings = DelaysSettings(),
                 log: Callable[[str], None] = lambda m: None) -> dict[str, Any]:
    """The DDSFC design of ``delays`` at :data:`DDSFC_TAU` (s) on the plant ``A`` (n, n),
    ``B``, ``D`` (n,) with the bound ``mu`` of eq. (5): the shipped design file
    (:func:`jacketctl.studies.shipped.load_shipped_ddsfc`, certificate of (22) re-checked) unless
    ``s.redesign``, then designed anew (design cache). The dict has ``gain`` (n,),
    ``certificate``, ``origin`` ("shipped" / "redesigned"), ``file``, ``lmi_max_eig``,
    ``made`` (:func:`jacketctl.studies.shipped.describe_ddsfc`). Raises
    :class:`~jacketctl.synthesis.errors.DesignError` if the design does not certify."""
    # The CCL path moves with the SCS patch version: the shipped file keeps DDSFC's row fixed.
    t = time.perf_counter()
    if s.redesign:
        def make_dd():
            d = make_ddsfc_design(A, B, D, mu, solver=s.solver)
            return {**d, "design_tau_s": DDSFC_TAU, "condition": CONDITION_DDSFC}

        def ver_dd(d):
            c = d["certificate"]
            return check_ddsfc(A, B, D, d["gain"], c["P"], c["Q"], c["R"], DDSFC_TAU,
                               mu).certified

        dd, hit = _cached(s, "ddsfc", (A, B, D), make_dd, ver_dd, mu=mu, tau=DDSFC_TAU,
                          solver=s.solver, method=repr(sorted(ccl_settings().items())))
        dd = {**dd, "origin": "redesigned", "file": None}
        c = dd["certificate"]
        dd["lmi_max_eig"] = check_ddsfc(A, B, D, dd["gain"], c["P"], c["Q"], c["R"],
                                        DDSFC_TAU, mu).lmi_max_eig
        how = "cache" if hit else "designed"
    else:
        dd = {**load_shipped_ddsfc(A, B, D, mu, command="delays"), "origin": "shipped",
              "design_tau_s": DDSFC_TAU, "condition": CONDITION_DDSFC}
        how = f"shipped {dd['file']}, certificate re-checked"
    dd["made"] = describe_ddsfc(dd)
    log(f"DDSFC at {DDSFC_TAU} s: {how} ({time.perf_counter() - t:.1f} s)")
    return dd


def _designs(A, B, D, mu: float, proxy, s: DelaysSettings, log) -> dict[str, dict]:
    from ..synthesis.margin_opt import design_margin_optimal
    from ..synthesis.sfc import design_sfc

    AB = (A, B, D)
    out: dict[str, dict] = {}

    def make_sfc():
        d = design_sfc(A, B, D, mu, solver=s.solver)
        if not d.certified:
            raise DesignError("SFC not certified: " + "; ".join(d.check.reasons))
        return {"gain": d.gain, "certificate": {"P": d.Pb, "Kb": d.Kb}, "design_tau_s": 0.0,
                "condition": "(8)", "solve_s": d.solve_s}

    def ver_sfc(d):
        c = d["certificate"]
        return check_sfc(A, B, D, c["P"], c["Kb"], mu).certified

    t = time.perf_counter()
    out["SFC (ours)"], hit = _cached(s, "sfc", AB, make_sfc, ver_sfc, mu=mu, solver=s.solver)
    log(f"SFC: {'cache' if hit else 'designed'} ({time.perf_counter() - t:.1f} s)")
    out["SFC (published)"] = {"gain": list(NAMED_GAINS["paper-sfc"]), "design_tau_s": None,
                              "condition": None, "certificate": None}

    out["DDSFC (Jensen, paper)"] = ddsfc_design(A, B, D, mu, s, log)

    for label, cond in (("Wirtinger", "wirtinger"), ("Bessel-Legendre", "bessel-legendre")):
        def make(cond=cond):
            r = max_certified_delay(cond, A, B, D, mu, tol=DESIGN_TOL, solver=s.solver)
            if r.design is None:
                raise DesignError(f"{cond}: no certified design at any delay tried")
            c = r.design.certificate
            return {"gain": r.design.gain, "certificate": {"P": c.P, "Q": c.Q, "R": c.R},
                    "design_tau_s": r.max_certified_tau, "bracket_s": r.bracket,
                    "condition": f"{cond} (Finsler/congruence + fixed-K LMI)",
                    "eps": r.design.eps, "solve_s": r.solve_s}

        def ver(d, cond=cond):
            c = d["certificate"]
            return check_condition(cond, A, B, D, d["gain"], c["P"], c["Q"], c["R"],
                                   d["design_tau_s"], mu).certified

        t = time.perf_counter()
        out[label], hit = _cached(s, f"lkf-{cond}", AB, make, ver, mu=mu, tol=DESIGN_TOL,
                                  solver=s.solver)
        log(f"{label} (max certified design delay): {'cache' if hit else 'designed'} "
            f"({time.perf_counter() - t:.1f} s)")

    K_sfc = np.asarray(out["SFC (ours)"]["gain"], dtype=float)
    K_dd = np.asarray(out["DDSFC (Jensen, paper)"]["gain"], dtype=float)

    def make_mo():
        r = design_margin_optimal(A, B, D, K_sfc, proxy, factor=AMPLITUDE_FACTOR,
                                  extra_starts=[K_dd])
        return {"gain": r.gain, "certificate": None, "design_tau_s": None,
                "condition": "exact margin maximised (Nelder-Mead, multistart)",
                "feasible": r.feasible, "abscissa_ref_per_s": r.abscissa_ref,
                "proxy_amplitudes_m": r.amplitudes_m,
                "proxy_amplitudes_ref_m": r.amplitudes_ref_m, "factor": r.factor,
                "starts": r.starts, "solve_s": r.solve_s}

    t = time.perf_counter()
    out["margin-optimal"], hit = _cached(
        s, "margin-opt", (A, B, D, K_sfc, K_dd, proxy.F.real, proxy.F.imag, proxy.C),
        make_mo, lambda d: len(d["gain"]) == A.shape[0], factor=AMPLITUDE_FACTOR)
    log(f"margin-optimal: {'cache' if hit else 'designed'} ({time.perf_counter() - t:.1f} s)")
    for d in out.values():
        d["gain"] = np.asarray(d["gain"], dtype=float)
    return out


# ------------------------------------------------------------------ simulations
def _simulate(A, B, D, cases, preset, force, C) -> list[dict]:
    from ..simulation.kernel import simulate_batch
    from ..simulation.metrics import measure

    rows = []
    for i in range(0, len(cases), 16):  # chunks: memory
        part = cases[i:i + 16]
        runs = simulate_batch(A, B, D, [(K, tau) for _, K, tau in part],
                              duration=preset.duration_s, force=force)
        for (name, _, tau), r in zip(part, runs, strict=True):
            a, b = preset.window_s
            end = float(r.t[-1])
            if end < b:  # diverged: the same window length, ending where the run stopped
                a, b = max(0.0, end - (b - a)), end
            m = measure(r, C, preset.platform.stroke_vector(), (a, b))
            rows.append({"name": name, "tau_s": float(tau), "diverged": bool(r.diverged),
                         "floors_pp_m": [float(v) for v in m.floors_pp],
                         "control_range_n": float(m.control_range)})
    return rows


# ------------------------------------------------------------------ main
def run_delays(settings: DelaysSettings = DelaysSettings(),
               log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every design's certified delays, exact margin and simulated bound (module docstring).

    Returns a JSON-able dict (without ``schema``/``version``; the CLI adds them).
    """
    from ..synthesis.margin_opt import WaveProxy

    log = log or (lambda m: print(m, file=sys.stderr))
    t_start = time.perf_counter()
    preset = get_preset(settings.preset)
    P = preset.platform
    if preset.window_s is None or P.floors == (P.phi,):
        raise ValueError(f"preset {settings.preset!r} has no floors/measuring window: "
                         "delays needs the calibrated preset (run `jacketctl calibrate`)")
    step = float(settings.grid_step_s)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"grid_step_s must be > 0, got {step!r}")
    A, B, D = P.matrices()
    C = P.output_matrix()
    mu = preset.mu
    force = preset.wave_force()
    proxy = WaveProxy.from_force(force, C, force.wave.frequency)
    designs = _designs(A, B, D, mu, proxy, settings, log)

    rows: list[dict] = []
    log(f"fixed-K analysis: {len(designs)} gains x {len(CONDITIONS)} conditions (bisections)")
    for name, d in designs.items():
        K = d["gain"]
        t = time.perf_counter()
        cert = {}
        cert0 = {}
        status = {}
        for cond in CONDITIONS:
            r = max_certified_delay_fixed_gain(cond, A, B, D, K, mu, tol=ANALYSIS_TOL,
                                               solver=settings.solver)
            r0 = max_certified_delay_fixed_gain(cond, A, B, D, K, 0.0, tol=ANALYSIS_TOL,
                                                solver=settings.solver)
            cert[cond], cert0[cond] = r.max_certified_tau, r0.max_certified_tau
            status[cond] = {"mu": r.status, "mu0": r0.status}  # "ok" unless a breakdown
        best = max(CONDITIONS, key=lambda c: cert[c])
        log(f"{name}: fixed-K analysis ({time.perf_counter() - t:.1f} s)")
        rows.append({
            "name": name, "gain": K, "design_condition": d.get("condition"),
            "design_tau_s": d.get("design_tau_s"),
            "abscissa_per_s": float(np.max(np.linalg.eigvals(A + np.outer(B, K)).real)),
            "delay_margin_s": delay_margin(A, B, K),
            "certified_delay_s": cert, "largest_certified_delay_s": cert[best],
            "best_condition": best, "certified_delay_mu0_s": cert0,
            "certified_status": status,
        })

    # Simulations: tau = 0, then each design's simulated bound (jacketctl.studies.simbound: scan up
    # until the floors leave the 10 % band, capped at 2 x the exact margin).
    t = time.perf_counter()
    log(f"simulations: tau = 0 and an upward scan on the {step * 1e3:g} ms grid for "
        f"{len(rows)} gains")
    base = _simulate(A, B, D, [(r["name"], r["gain"], 0.0) for r in rows], preset, force, C)
    n_runs = len(base)
    for r, b0 in zip(rows, base, strict=True):
        def run(taus, r=r):
            return _simulate(A, B, D, [(r["name"], r["gain"], x) for x in taus], preset,
                             force, C)

        sb = scan_simulated_bound(run, b0["floors_pp_m"], grid_step_s=step,
                                  cap_s=scan_cap(r["delay_margin_s"]))
        n_runs += len(sb.rows)
        r["tau0_floors_pp_m"] = b0["floors_pp_m"]
        r["tau0_control_range_n"] = b0["control_range_n"]
        r["simulated_bound_s"] = sb.bound_s
        r["simulated_bound_beyond_scan"] = sb.beyond_scan
        r["simulated_scan"] = sb.to_dict()
    coarse = COARSE_FACTOR * step
    log(f"simulations: {n_runs} runs ({time.perf_counter() - t:.1f} s)")
    sfc0 = np.asarray(next(r for r in rows if r["name"] == "SFC (ours)")["tau0_floors_pp_m"])
    for r in rows:
        r["tau0_floors_vs_sfc"] = float(np.max(np.asarray(r["tau0_floors_pp_m"]) / sfc0))

    conservatism = [{
        "name": r["name"], "delay_margin_s": r["delay_margin_s"],
        "certified_mu0_s": r["certified_delay_mu0_s"],
        "fraction_of_margin": {c: (None if not r["delay_margin_s"] else
                                   r["certified_delay_mu0_s"][c] / r["delay_margin_s"])
                               for c in CONDITIONS},
    } for r in rows]
    mo = designs["margin-optimal"]
    return jsonable({
        "preset": preset.name, "mu": mu,
        "simulation": {
            "duration_s": preset.duration_s, "window_s": list(preset.window_s), "x0": "zero",
            "force": force.spec, "grid_step_s": step, "coarse_step_s": coarse,
            "cap_factor": SCAN_CAP_FACTOR,
            "criterion": "floor amplitudes within 10 % of tau = 0, no divergence, at every "
                         "grid delay up to the bound (coarse scan upward until the first "
                         "failure, refined to the grid step in the last interval; cap "
                         f"{SCAN_CAP_FACTOR:g} x the exact margin, 'beyond the scan' when "
                         "nothing failed)"},
        "analysis": {"tol_s": ANALYSIS_TOL, "conditions": list(CONDITIONS),
                     "note": "largest delay certified for the fixed K (analysis LMI, "
                             "bisection on [0, 2 x exact margin]; a certificate at or past "
                             "the margin is a bug and raises); mu0: with f = 0"},
        "margin_optimal": {k: mo.get(k) for k in (
            "feasible", "factor", "abscissa_ref_per_s", "proxy_amplitudes_m",
            "proxy_amplitudes_ref_m", "starts", "solve_s")}
        | {"proxy": "steady-state floor peak-to-peak of the linear tau = 0 loop driven by "
                    "the external wave force f(0, t) (8 harmonics)"},
        "ddsfc_design": ddsfc_design_record(designs["DDSFC (Jensen, paper)"]),
        "environment": environment(),
        "designs": rows, "conservatism": conservatism,
        "wall_s": time.perf_counter() - t_start,
    })


def report_tables(res: dict[str, Any]) -> list:
    """:class:`jacketctl.io.report.Table` objects of a :func:`run_delays` result (for reports)."""
    sim = res["simulation"]
    rows = []
    for r in res["designs"]:
        c = r["certified_delay_s"]
        rows.append({**r, "jensen": c["jensen"], "wirtinger": c["wirtinger"],
                     "bl": c["bessel-legendre"], "f1": r["tau0_floors_pp_m"][0],
                     "f2": r["tau0_floors_pp_m"][1], "f3": r["tau0_floors_pp_m"][2]})
    t1 = Table("delays", f"Delay tolerance (mu = {res['mu']:g})", [
        ("name", "design"), ("design_tau_s", "design tau (s)"),
        ("jensen", "Jensen (22) (s)"), ("wirtinger", "Wirtinger (s)"),
        ("bl", "Bessel-Legendre (s)"), ("delay_margin_s", "exact margin (s)"),
        ("simulated_bound_s", "simulated bound (s)"), ("abscissa_per_s", "alpha(A+BK) (1/s)"),
        ("f1", "floor 1 (m)"), ("f2", "floor 2 (m)"), ("f3", "floor 3 (m)"),
        ("tau0_control_range_n", "u_r (N)")], rows,
        note=f"Certified: largest delay each condition proves for the fixed K. Simulated: "
             f"{sim['duration_s']:g} s runs with the wave force, window {sim['window_s']}, "
             f"grid {sim['grid_step_s'] * 1e3:g} ms; amplitudes at tau = 0."
             + (f" DDSFC: {res['ddsfc_design']['made']}." if res.get("ddsfc_design") else ""))
    rows2 = [{"name": r["name"], "delay_margin_s": r["delay_margin_s"],
              **{k.replace("-", "_"): r["certified_mu0_s"][k] for k in CONDITIONS},
              **{f"{k.replace('-', '_')}_frac": r["fraction_of_margin"][k] for k in CONDITIONS}}
             for r in res["conservatism"]]
    t2 = Table("conservatism", "Conservatism on the same footing (mu = 0, fixed K)", [
        ("name", "design"), ("delay_margin_s", "exact margin (s)"),
        ("jensen", "Jensen (s)"), ("jensen_frac", "/ margin"),
        ("wirtinger", "Wirtinger (s)"), ("wirtinger_frac", "/ margin"),
        ("bessel_legendre", "Bessel-Legendre (s)"), ("bessel_legendre_frac", "/ margin")],
        rows2)
    return [t1, t2]


#: (result key, column) of :func:`to_dataframe`: lists and dicts spread over columns
#: (:func:`jacketctl.io.tables.flat_rows`).
DESIGN_COLUMNS = (
    ("name", "name"), ("design_condition", "design_condition"),
    ("design_tau_s", "design_tau_s"), ("abscissa_per_s", "abscissa_per_s"),
    ("delay_margin_s", "delay_margin_s"), ("certified_delay_s", "certified_{k}_s"),
    ("largest_certified_delay_s", "largest_certified_delay_s"),
    ("best_condition", "best_condition"), ("certified_delay_mu0_s", "certified_mu0_{k}_s"),
    ("tau0_floors_pp_m", "tau0_floor{i}_pp_m"), ("tau0_control_range_n", "tau0_control_range_n"),
    ("tau0_floors_vs_sfc", "tau0_floors_vs_sfc"), ("simulated_bound_s", "simulated_bound_s"),
    ("simulated_bound_beyond_scan", "simulated_bound_beyond_scan"),
)


def to_dataframe(res: dict[str, Any]):
    """The designs of a :func:`run_delays` result as a ``pandas.DataFrame``, one row per
    design (``res["designs"]``, in order).

    Columns (:data:`DESIGN_COLUMNS`): ``name``, ``design_condition``, ``design_tau_s``,
    ``abscissa_per_s`` (1/s), ``delay_margin_s``, ``certified_<condition>_s`` (``jensen``,
    ``wirtinger``, ``bessel_legendre``), ``largest_certified_delay_s``, ``best_condition``,
    ``certified_mu0_<condition>_s``, ``tau0_floor<i>_pp_m``, ``tau0_control_range_n``,
    ``tau0_floors_vs_sfc``, ``simulated_bound_s``, ``simulated_bound_beyond_scan``. Raises
    :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
    """
    return frame(*flat_rows(res["designs"], DESIGN_COLUMNS))

