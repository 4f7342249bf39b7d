"""Bar: the DDSFC design and ``reproduce``'s figures under two SCS patch versions.

Run by hand (not a test; a few minutes, most of it pip)::

    python benchmarks/bar_scs_versions.py [--other-scs 3.3.1] [--venv DIR] [--keep]

The DDSFC design is the first certifiable iterate of the cone complementarity sequence,
whose steps SCS solves, so its gain moves with the SCS version. This script builds a second
environment that differs from the running one in SCS only: a venv (under a temporary
directory, or ``--venv DIR``, reused if it exists) with the running environment's pinned
versions of everything (``pip freeze``) except ``scs==--other-scs``, and the project
installed from this checkout. In both environments it runs

* ``jacketctl design ddsfc --tau 0.08 --json``: must be certified with the exact delay
  margin in [0.100, 0.106] s (issue 10, requirement (a));
* ``jacketctl reproduce --quick --no-figures --json``: its tables, delay bounds and certified
  delays must be identical (it uses the design file shipped in the package, not a new one).

Prints one JSON summary on stdout; exit 0 when every bar holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARGIN_BAND_S = (0.100, 0.106)
# Keys of results.json that legitimately differ between runs/environments.
VOLATILE = {"wall_s", "environment", "files", "solve_s"}


def _run(cmd: list[str], env: dict, cwd: Path) -> dict:
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, check=False)
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}") from None


def _strip(obj):
    """results.json without what may differ between environments (times, versions)."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _diff(a, b, path="") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in one")
            else:
                out += _diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def _make_venv(venv: Path, other_scs: str) -> Path:
    py = venv / "bin" / "python"
    if py.exists():  # reused: only this checkout is installed again
        subprocess.run([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                        "--no-deps", "--force-reinstall", str(ROOT)], check=True)
        return py
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    freeze = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"],
                            capture_output=True, text=True, check=True).stdout
    pins = [ln for ln in freeze.splitlines()
            if ln and not ln.startswith(("#", "-e")) and "@" not in ln
            and not ln.lower().startswith(("scs==", "jacketctl"))]
    cons = venv / "constraints.txt"
    cons.write_text("\n".join(pins) + "\n", encoding="utf-8")
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run(pip + ["-c", str(cons), f"scs=={other_scs}", str(ROOT)], check=True)
    return py


def _version(py: str, mod: str) -> str:
    return subprocess.run([py, "-c", f"import {mod}; print({mod}.__version__)"],
                          capture_output=True, text=True, check=True).stdout.strip()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other-scs", default="3.3.1", help="SCS version of the second env")
    ap.add_argument("--venv", default=None, help="the second env (default: a temp dir)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary venv")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="jacketctl-bar-scs-"))
    venv = Path(a.venv) if a.venv else tmp / "venv"
    try:
        other = _make_venv(venv, a.other_scs)
        envs = {"this": sys.executable, "other": str(other)}
        summary: dict = {"schema": 1, "version": "bar-scs-1", "envs": {}}
        results = {}
        for label, py in envs.items():
            env = dict(os.environ, JACKETCTL_CACHE=str(tmp / f"cache-{label}"))
            if label == "this":  # the running env runs this checkout's sources
                env["PYTHONPATH"] = str(ROOT / "src")
            else:
                env.pop("PYTHONPATH", None)
            des = _run([py, "-m", "jacketctl", "design", "ddsfc", "--tau", "0.08", "--json"],
                       env, tmp)
            out = tmp / f"reproduce-{label}"
            rep = _run([py, "-m", "jacketctl", "reproduce", "--quick", "--no-figures",
                        "--json", "--out", str(out)], env, tmp)
            results[label] = rep
            m = des.get("delay_margin_s")
            summary["envs"][label] = {
                "python": py, "scs": _version(py, "scs"), "cvxpy": _version(py, "cvxpy"),
                "design_certified": des.get("certified"), "design_margin_s": m,
                "design_gain": des.get("gain"),
                "margin_in_band": (bool(des.get("certified")) and m is not None
                                   and MARGIN_BAND_S[0] <= m <= MARGIN_BAND_S[1]),
                "reproduce_design": rep.get("ddsfc_design", {}).get("used"),
            }
        diffs = _diff(_strip(results["this"]), _strip(results["other"]))
        summary["reproduce_identical"] = not diffs
        summary["reproduce_differences"] = diffs[:20]
        summary["margin_band_s"] = list(MARGIN_BAND_S)
        ok = summary["reproduce_identical"] and all(
            e["margin_in_band"] for e in summary["envs"].values())
        summary["ok"] = ok
        print(json.dumps(summary, indent=2))
        return 0 if ok else 1
    finally:
        if not a.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
