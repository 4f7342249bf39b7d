"""Compute README's delay-margin and time-varying-delay numbers of the published SFC gain.

Run from a checkout (developers; writes ``docs/results/margin.json`` unless ``--out``)::

    python scripts/make_margin_numbers.py [--out FILE]

For the gain ``paper-sfc`` on the ``paper-calibrated`` preset's plant (mu of eq. (5) from the
preset), with the library only:

* ``margin``: the exact delay margin (s) and the crossing frequency (rad/s)
  (:func:`jacketctl.analysis.margin.delay_analysis`), and the spectral abscissa (1/s, the
  growth rate)
  just above the margin, at :data:`GROWTH_AT` x the margin
  (:func:`jacketctl.analysis.margin.spectral_abscissa`);
* ``constant_delay``: the largest constant delay Jensen (22) certifies for the fixed gain
  (:func:`jacketctl.synthesis.lkf.max_certified_delay_fixed_gain`, bisection to ``tol_s``);
* ``time_varying``: the largest tau_max certified for 0 <= tau(t) <= tau_max with
  tau' <= d, for d = 0 and with no rate bound (d = None)
  (:func:`jacketctl.synthesis.tvd.max_certified_delay_tv`, Jensen with the reciprocally
  convex bound, bisection to ``tol_s``).

``scripts/render_readme.py`` renders README's "Time-varying delay" and "Numerical methods"
numbers from the file; ``tests/test_readme_results.py`` checks README against it and
recomputes the margin numbers from the code.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "margin.json"
GAIN = "paper-sfc"
PRESET = "paper-calibrated"
GROWTH_AT = 1.002  # x the exact margin: "just above"
TOL_S = 1e-4  # bisection tolerance of the certified delays (s)


def compute(preset_name: str = PRESET, gain: str = GAIN) -> dict:
    """The payload of ``margin.json`` (strict JSON, ``schema`` and ``version``)."""
    from jacketctl import __version__
    from jacketctl.analysis.margin import delay_analysis, spectral_abscissa
    from jacketctl.io.gains import parse_gain
    from jacketctl.io.jsonsafe import jsonable
    from jacketctl.io.provenance import environment
    from jacketctl.model.presets import get_preset
    from jacketctl.synthesis.lkf import max_certified_delay_fixed_gain
    from jacketctl.synthesis.tvd import max_certified_delay_tv

    t0 = time.perf_counter()
    pre = get_preset(preset_name)
    A, B, D = pre.platform.matrices()
    K = parse_gain(gain, A.shape[0])
    mu = pre.mu
    res = delay_analysis(A, B, K)
    dm = res.delay_margin
    growth = spectral_abscissa(A, B, K, GROWTH_AT * dm)
    const = max_certified_delay_fixed_gain("jensen", A, B, D, K, mu, tol=TOL_S)
    tv = {}
    for key, d in (("d0", 0.0), ("no_rate_bound", None)):
        r = max_certified_delay_tv(A, B, D, K, mu, d, condition="jensen", tol=TOL_S)
        tv[key] = {"d": d, "max_certified_s": r.max_certified_tau, "bracket_s": r.bracket,
                   "status": r.status}
    return jsonable({
        "schema": 1, "version": __version__, "preset": pre.name, "gain_name": gain,
        "gain": K, "mu": mu, "tol_s": TOL_S,
        "margin": {"delay_margin_s": dm, "crossover_rad_s": res.crossover,
                   "growth_at_factor": GROWTH_AT, "growth_tau_s": GROWTH_AT * dm,
                   "growth_rate_per_s": growth},
        "constant_delay": {"condition": "jensen (22), fixed K",
                           "max_certified_s": const.max_certified_tau},
        "time_varying": {"condition": "jensen, reciprocally convex", **tv},
        "environment": environment(),
        "made_by": "scripts/make_margin_numbers.py",
        "wall_s": time.perf_counter() - t0,
    })


def main() -> int:
    sys.path.insert(0, str(ROOT / "src"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    doc = compute()
    Path(a.out).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    m = doc["margin"]
    print(f"wrote {a.out}: margin {m['delay_margin_s']:.9f} s at {m['crossover_rad_s']:.3f} "
          f"rad/s, growth {m['growth_rate_per_s']:.4f} 1/s at {GROWTH_AT} x; Jensen "
          f"{doc['constant_delay']['max_certified_s']:.4f} s; TV d=0 "
          f"{doc['time_varying']['d0']['max_certified_s']:.4f} s, no rate bound "
          f"{doc['time_varying']['no_rate_bound']['max_certified_s']:.4f} s "
          f"({doc['wall_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
