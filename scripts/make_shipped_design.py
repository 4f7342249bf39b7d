"""Make the DDSFC design file that ``jacketctl reproduce`` and ``delays`` use (package data).

Run from a checkout (developers only; it writes into the source tree)::

    python scripts/make_shipped_design.py [--out FILE]   # default: the package data file

Designs DDSFC at tau = 0.08 s on the ``paper-calibrated`` preset with the default CCL
settings (:func:`jacketctl.studies.shipped.make_ddsfc_design`), checks its certificate of (22) in
numpy, and writes it with its provenance: the script, the date (UTC), the library versions
(numpy, scipy, cvxpy, SCS, Clarabel, numba, jacketctl), the design code's hash, the CCL
settings, the plant's hash, and how the certificate was found. Both commands re-check the
certificate on load and refuse the file if it fails; ``--redesign`` designs anew.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    sys.path.insert(0, str(ROOT / "src"))
    from jacketctl.io.designfile import save_design
    from jacketctl.io.provenance import code_hash, library_versions
    from jacketctl.model.presets import get_preset
    from jacketctl.studies.shipped import (
        DDSFC_DESIGN_TAU,
        SHIPPED_DDSFC,
        load_shipped_ddsfc,
        make_ddsfc_design,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "src" / "jacketctl" / "data" / SHIPPED_DDSFC))
    ap.add_argument("--preset", default="paper-calibrated")
    a = ap.parse_args()
    preset = get_preset(a.preset)
    A, B, D = preset.platform.matrices()
    d = make_ddsfc_design(A, B, D, preset.mu)
    h = hashlib.sha256()
    for M in (A, B, D):
        h.update(np.ascontiguousarray(M, dtype=float).tobytes())
    prov = {
        "made_by": "scripts/make_shipped_design.py",
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
        "preset": preset.name,
        "plant_sha256": h.hexdigest()[:16],
        "versions": dict(library_versions()),
        "code_hash": code_hash(),
        "ccl_settings": d["ccl_settings"],
        **{k: d[k] for k in ("solver", "ccl_solver", "iterations", "proved_by", "lmi_max_eig",
                             "delay_margin_s", "solve_s", "condition")},
    }
    out = save_design(a.out, gain=d["gain"], kind="ddsfc", tau_s=DDSFC_DESIGN_TAU,
                      mu=preset.mu, certificate=d["certificate"], provenance=prov)
    back = load_shipped_ddsfc(A, B, D, preset.mu, out)  # the check reproduce and delays run
    print(f"wrote {out}: K = [{', '.join(f'{k:.6g}' for k in d['gain'])}], exact margin "
          f"{d['delay_margin_s']:.6f} s, SCS {prov['versions']['scs']}, (22) max eig "
          f"{back['lmi_max_eig']:.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
