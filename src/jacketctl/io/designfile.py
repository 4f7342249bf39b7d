"""Saved designs: a gain with its certificate and provenance, as TOML, JSON or MATLAB .mat.

Layout (the same keys in every format)::

    schema = 1
    kind = "sfc" | "ddsfc" | "gain"
    gain = [k1, ..., kn]            # u = K x, N per unit state
    tau_s = 0.08                    # design delay, s (0 for the SFC)
    mu = 0.8                        # bound of eq. (5)
    [certificate]                   # SFC: P (= Pb of (8)) and Kb; DDSFC: P, Q, R of (22)
    P = [[...]]
    [provenance]                    # version, preset, solver, objective, checks ...
    code_hash = "..."               # jacketctl.io.provenance.code_hash() of the design code
    [provenance.versions]           # numpy, scipy, cvxpy, scs, clarabel, numba, jacketctl

Any saved file works wherever ``--gain`` is accepted. Reading a file never trusts
its ``certified`` flag: ``jacketctl verify`` re-checks the certificate.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from scipy.io import loadmat, savemat

from .provenance import code_hash, library_versions
from .shapes import gain_array  # re-exported: the design files' gain shape

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["DesignFileError", "save_design", "load_design", "gain_array", "FORMATS"]

FORMATS = (".toml", ".json", ".mat")


class DesignFileError(ValueError):
    """A design file that cannot be written or read, or lacks what is needed."""


def _plain(obj: Any) -> Any:
    """numpy -> Python lists/floats; non-finite floats and None are dropped by the caller."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items() if _keep(v)}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    return obj


def _keep(v: Any) -> bool:
    if v is None:
        return False
    if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
        return False
    return True


def _suffix(path: Path) -> str:
    suf = path.suffix.lower()
    if suf not in FORMATS:
        raise DesignFileError(
            f"{path}: unknown design file type {suf or '(none)'!r}; use one of {', '.join(FORMATS)}"
        )
    return suf


def save_design(
    path: str | Path,
    *,
    gain,
    kind: str,
    tau_s: float = 0.0,
    mu: float | None = None,
    certificate: dict[str, Any] | None = None,
    provenance: dict[str, Any] | None = None,
) -> Path:
    """Write a design; the format follows the suffix (.toml, .json, .mat).

    ``provenance`` gets ``versions`` (:func:`jacketctl.io.provenance.library_versions`) and
    ``code_hash`` (:func:`jacketctl.io.provenance.code_hash`) unless it has them already.
    """
    p = Path(path)
    suf = _suffix(p)
    doc: dict[str, Any] = {
        "schema": 1,
        "kind": kind,
        "gain": gain_array(gain),
        "tau_s": float(tau_s),
    }
    if mu is not None:
        doc["mu"] = float(mu)
    if certificate:
        doc["certificate"] = {k: np.asarray(v, dtype=float) for k, v in certificate.items()}
    # Every saved design records what made it: library versions and the design code's hash.
    prov = dict(provenance or {})
    prov.setdefault("versions", dict(library_versions()))
    prov.setdefault("code_hash", code_hash())
    doc["provenance"] = prov
    data = _plain(doc)
    try:
        if suf == ".toml":
            p.write_text(tomli_w.dumps(data), encoding="utf-8")
        elif suf == ".json":
            p.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        else:
            mat = {k: v for k, v in data.items() if k not in ("certificate", "provenance")}
            mat["gain"] = np.atleast_2d(np.asarray(data["gain"], dtype=float))  # (m, n)
            for k, v in data.get("certificate", {}).items():
                mat[f"certificate_{k}"] = np.asarray(v, dtype=float)
            mat["provenance_json"] = json.dumps(data.get("provenance", {}))
            savemat(p, mat)
    except OSError as e:
        raise DesignFileError(f"cannot write {p}: {e.strerror}") from None
    return p


def load_design(path: str | Path) -> dict[str, Any]:
    """Read a design file: dict with ``gain`` (ndarray), ``kind``, ``tau_s``, ``mu``,
    ``certificate`` (dict of ndarrays, maybe empty), ``provenance`` (dict)."""
    p = Path(path)
    suf = _suffix(p)
    try:
        if suf == ".mat":
            try:
                raw = loadmat(p)
            except (ValueError, TypeError, NotImplementedError) as e:
                raise DesignFileError(f"{p}: not a readable .mat file ({e})") from None
            data: dict[str, Any] = {"certificate": {}, "provenance": {}}
            for k, v in raw.items():
                if k.startswith("__"):
                    continue
                if k.startswith("certificate_"):
                    data["certificate"][k[len("certificate_"):]] = np.asarray(v, dtype=float)
                elif k == "provenance_json":
                    data["provenance"] = json.loads(str(np.asarray(v).ravel()[0]))
                elif k == "kind":
                    data["kind"] = str(np.asarray(v).ravel()[0])
                else:
                    arr = np.asarray(v)
                    data[k] = float(arr.ravel()[0]) if k in ("tau_s", "mu", "schema") else arr
        else:
            text = p.read_text(encoding="utf-8")
            if suf == ".toml":
                try:
                    data = tomllib.loads(text)
                except tomllib.TOMLDecodeError as e:
                    raise DesignFileError(f"{p}: not valid TOML ({e})") from None
            else:
                try:
                    data = json.loads(text)
                except json.JSONDecodeError as e:
                    raise DesignFileError(f"{p}: not valid JSON ({e})") from None
                if not isinstance(data, dict):
                    raise DesignFileError(f"{p}: expected a JSON object")
    except FileNotFoundError:
        raise DesignFileError(f"design file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise DesignFileError(f"cannot read {p}: {e}") from None
    if "gain" not in data:
        raise DesignFileError(f"{p}: no 'gain' entry")
    try:
        gain = gain_array(data["gain"])
    except (TypeError, ValueError):
        raise DesignFileError(f"{p}: 'gain' must be a list of numbers, or a list of m "
                              "equal-length lists (one row per actuator)") from None
    cert = {}
    for k, v in (data.get("certificate") or {}).items():
        try:
            cert[k] = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise DesignFileError(f"{p}: certificate {k!r} must be a numeric array") from None
    return {
        "gain": gain,
        "kind": str(data.get("kind", "gain")),
        "tau_s": float(data.get("tau_s", 0.0)),
        "tau_given": "tau_s" in data,  # verify: a (22) file without tau_s needs --tau
        "mu": None if data.get("mu") is None else float(data["mu"]),
        "certificate": cert,
        "provenance": dict(data.get("provenance") or {}),
    }
