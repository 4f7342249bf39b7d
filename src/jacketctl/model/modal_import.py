"""Modal data from a structural model (FE program) into a preset file (docs/platform.md).

The generic CSV format, one row per mode, one column per quantity or node::

    mode,omega_rad_s,damping,modal_mass_kg,tmd@91.44,floor:floor1,floor:deck,leg@0,leg@38.1,leg@76.2
    1,1.818,0.005,84250.0,-1.0,-0.9,-1.0,0.0,-0.21,-0.62
    2,10.8683,0.005,84250.0,1.0,0.35,1.0,0.0,0.55,0.71

- ``mode``: 1, 2, ..., N in this order (the modes of the structural model, ascending
  frequency);
- ``omega_rad_s`` (rad/s) or ``frequency_hz`` (Hz, converted w = 2 pi f): natural frequency;
- ``damping``: damping ratio (-);
- ``modal_mass_kg`` (optional): the generalised mass m_i = psi_i^T M psi_i (kg) of the shape
  as given; the shapes are mass-normalised on import, phi_i = psi_i / sqrt(m_i) (without the
  column they are taken as mass-normalised already, units 1/sqrt(kg));
- node columns: ``tmd`` or ``tmd@Z`` (the TMD attachment, required; Z its height above the
  seabed, m), ``floor:NAME`` (an output floor), ``leg@Z`` (a submerged leg node at height
  Z m above the seabed, for the wave force's mode shapes). Several TMDs: ``tmd2`` or
  ``tmd2@Z``, ``tmd3``, ... (TMD j's attachment; TMD 1 is ``tmd`` or ``tmd1``, numbered
  1..m without gaps).

Lines starting with ``#`` and blank lines are skipped. Errors are one-line
:class:`ModalImportError` (a ``ValueError``) naming the file, the line and the column.

The same content as TOML (:func:`parse_modes_toml`; :func:`read_modes` picks the form by the
file's extension), one ``[[modes]]`` table per CSV row, the node columns in its ``shape``
table::

    schema = "jacketctl.modes/1"
    [[modes]]
    mode = 1
    omega_rad_s = 1.818
    damping = 0.005
    modal_mass_kg = 84250.0
    shape = { "tmd@91.44" = -1.0, "floor:deck" = -1.0, "leg@38.1" = -0.21 }

With leg nodes, :func:`jacket_document` gives a jacket description (the layout of
``data/jacket_paper.toml``) whose mode shapes are the imported ones (``shape = "table"``
at the leg heights and the TMD), its wave and Morison constants taken from a template.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..io.tomlfile import parse_toml
from .platform import ParameterError, Platform, Tmd

__all__ = ["ModalImportError", "ModalData", "read_modes_csv", "parse_modes_csv",
           "read_modes", "parse_modes_toml",
           "preset_document", "jacket_document", "MODES_SCHEMA"]

#: Format name of the modal CSV (docs/platform.md); a ``# jacketctl.modes/1`` first line is
#: optional.
MODES_SCHEMA = "jacketctl.modes/1"


class ModalImportError(ValueError):
    """A modal data file that is missing, malformed or inconsistent (one line)."""


@dataclass(frozen=True)
class ModalData:
    """Imported modes, shapes mass-normalised (SI units).

    Attributes
    ----------
    w, xi : (N,) natural frequencies (rad/s) and damping ratios (-)
    phi : (N,) mass-normalised shape values at (the first) TMD's attachment (1/sqrt(kg)),
        eq. (1)
    floors : {name: (N,)} mass-normalised shape values at the floors
    legs : ((Z, (N,)), ...) submerged leg nodes: height above the seabed (m), shape values
    tmd_elevation : TMD 1's height above the seabed, m (None when the file does not say)
    modal_mass : (N,) generalised masses of the shapes as given (kg; 1.0 when none given)
    tmd_phis : (m, N) shape values at every TMD's attachment (row 0 is ``phi``; empty:
        ``(phi,)``, one TMD)
    tmd_elevations : (m,) every TMD's height above the seabed, m, or None where not given
    """

    w: tuple[float, ...]
    xi: tuple[float, ...]
    phi: tuple[float, ...]
    floors: dict[str, tuple[float, ...]]
    legs: tuple[tuple[float, tuple[float, ...]], ...]
    tmd_elevation: float | None
    modal_mass: tuple[float, ...]
    tmd_phis: tuple[tuple[float, ...], ...] = ()
    tmd_elevations: tuple[float | None, ...] = ()

    @property
    def n_modes(self) -> int:
        return len(self.w)

    @property
    def n_tmds(self) -> int:
        """m, the number of TMD attachments in the file."""
        return max(1, len(self.tmd_phis))

    def platform(self, *, mT: float | Sequence[float], wT: float | Sequence[float],
                 xiT: float | Sequence[float], KT: float | Sequence[float | None] | None = None,
                 CT: float | Sequence[float | None] | None = None) -> Platform:
        """The :class:`Platform` of these modes with a TMD of mass mT (kg), frequency wT
        (rad/s), damping ratio xiT at each attachment; KT (N/m), CT (N s/m) default to the
        consistent mT wT^2 and 2 xiT wT mT. With m TMDs each value is a number (the same
        for every TMD) or a sequence of m numbers (one per TMD, in the file's order; None
        entries of KT, CT: the consistent value)."""
        m = self.n_tmds
        if m == 1 and not any(_is_list(v) for v in (mT, wT, xiT, KT, CT)):
            KT = mT * wT**2 if KT is None else KT
            CT = 2.0 * xiT * wT * mT if CT is None else CT
            names = tuple(self.floors)
            return Platform(w=self.w, xi=self.xi, phi=self.phi, wT=wT, xiT=xiT, mT=mT, KT=KT,
                            CT=CT, floors=tuple(self.floors[n] for n in names),
                            floor_names=names)
        per = {k: _per_tmd(k, v, m) for k, v in
               (("mT", mT), ("wT", wT), ("xiT", xiT), ("KT", KT), ("CT", CT))}
        tmds = []
        for j in range(m):
            mj, wj, xj = per["mT"][j], per["wT"][j], per["xiT"][j]
            if any(v is None for v in (mj, wj, xj)):
                raise ParameterError(f"mT, wT, xiT: needed for every TMD (TMD {j + 1})")
            kj = mj * wj**2 if per["KT"][j] is None else per["KT"][j]
            cj = 2.0 * xj * wj * mj if per["CT"][j] is None else per["CT"][j]
            tmds.append(Tmd(phi=self.tmd_phis[j] if self.tmd_phis else self.phi, wT=wj,
                            xiT=xj, mT=mj, KT=kj, CT=cj))
        names = tuple(self.floors)
        return Platform.from_tmds(self.w, self.xi, tmds,
                                  floors=tuple(self.floors[n] for n in names),
                                  floor_names=names)


def _is_list(value: Any) -> bool:
    return hasattr(value, "__len__") and not isinstance(value, (str, bytes))


def _per_tmd(name: str, value: Any, m: int) -> list[Any]:
    """``value`` for each of m TMDs: a number (or None) for all, or a sequence of m."""
    if _is_list(value):
        if len(value) != m:
            raise ParameterError(f"{name}: expected one value per TMD ({m}), got "
                                 f"{len(value)}")
        return list(value)
    return [value] * m


def _num(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ModalImportError(f"{where}: expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ModalImportError(f"{where}: expected a finite number, got {text!r}")
    return v


def _height(col: str, src: str) -> float:
    z = _num(col.split("@", 1)[1], f"{src}: column {col!r}: height after '@'")
    if z < 0:
        raise ModalImportError(f"{src}: column {col!r}: height must be >= 0 m above the "
                               f"seabed, got {z:g}")
    return z


_TMD_COLUMN = re.compile(r"tmd([1-9][0-9]*)?(@.*)?")


def _check_header(header: list[str], src: str):
    """The columns (node names) of a modal file: (frequency column, TMD columns (one per
    TMD, in order), floor columns, leg columns by height, TMD heights (None where not
    given)); one-line errors."""
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise ModalImportError(f"{src}: column {dup!r} given twice")
    known = {"mode", "omega_rad_s", "frequency_hz", "damping", "modal_mass_kg"}
    for h in header:
        if h not in known and not (_TMD_COLUMN.fullmatch(h) or h.startswith(("floor:",
                                                                               "leg@"))):
            raise ModalImportError(
                f"{src}: column {h!r}: unknown (known: {', '.join(sorted(known))}, tmd[@Z], "
                "floor:NAME, leg@Z)")
    for need in ("mode", "damping"):
        if need not in header:
            raise ModalImportError(f"{src}: missing column {need!r}")
    freq = [h for h in header if h in ("omega_rad_s", "frequency_hz")]
    if len(freq) != 1:
        raise ModalImportError(f"{src}: give exactly one of the columns omega_rad_s, "
                               f"frequency_hz (got {len(freq)})")
    by_tmd: dict[int, list[str]] = {}
    for h in header:
        mt = _TMD_COLUMN.fullmatch(h)
        if mt:
            by_tmd.setdefault(int(mt.group(1) or 1), []).append(h)
    if 1 not in by_tmd:
        raise ModalImportError(f"{src}: missing node: the TMD attachment (a column tmd or "
                               "tmd@Z)")
    for j, cols in sorted(by_tmd.items()):
        if len(cols) != 1:
            raise ModalImportError(f"{src}: more than one tmd column" if j == 1 else
                                   f"{src}: more than one column for TMD {j} "
                                   f"({', '.join(cols)})")
    for j in range(1, max(by_tmd) + 1):
        if j not in by_tmd:
            raise ModalImportError(f"{src}: missing node: TMD {j}'s attachment (column "
                                   f"tmd{j} or tmd{j}@Z; TMDs are numbered 1..m without "
                                   "gaps)")
    tmd = [by_tmd[j][0] for j in sorted(by_tmd)]
    floors = [h for h in header if h.startswith("floor:")]
    for h in floors:
        if not h[len("floor:"):]:
            raise ModalImportError(f"{src}: column {h!r}: floor name missing (floor:NAME)")
    legs = sorted((h for h in header if h.startswith("leg@")), key=lambda h: _height(h, src))
    tmd_z = [_height(h, src) if "@" in h else None for h in tmd]
    if legs and tmd_z[0] is None:
        raise ModalImportError(f"{src}: leg nodes need the TMD's height: name its column "
                               f"{tmd[0]}@Z (Z in m above the seabed)")
    return freq[0], tmd, floors, legs, tmd_z


def _modal_data(header: list[str], values: list[dict[str, float]], where: list[str],
                src: str) -> ModalData:
    """:class:`ModalData` of checked columns ``header`` and one dict of numbers per mode
    (``where[k]``: mode k's place in the file, for the errors): order, signs, masses."""
    freq, tmd, floors, legs, tmd_z = _check_header(header, src)
    if not values:
        raise ModalImportError(f"{src}: no mode rows")
    for k, (v, at) in enumerate(zip(values, where, strict=True)):
        if v["mode"] != k + 1:
            raise ModalImportError(f"{src}: {at}: modes out of order: expected mode "
                                   f"{k + 1}, got {v['mode']:g} (modes 1..N, one row each)")
    w = [v["omega_rad_s"] if freq == "omega_rad_s" else 2.0 * math.pi * v["frequency_hz"]
         for v in values]
    for k in range(len(w)):
        at = where[k]
        if w[k] <= 0:
            raise ModalImportError(f"{src}: {at}: {freq} must be > 0, got "
                                   f"{values[k][freq]:g}")
        if k and w[k] < w[k - 1]:
            raise ModalImportError(f"{src}: {at}: modes out of order: mode {k + 1}'s "
                                   f"frequency {w[k]:g} rad/s is below mode {k}'s "
                                   f"{w[k - 1]:g} rad/s (list the modes by ascending "
                                   "frequency)")
        if values[k]["damping"] < 0:
            raise ModalImportError(f"{src}: {at}: damping must be >= 0, got "
                                   f"{values[k]['damping']:g}")
    if "modal_mass_kg" in header:
        mass = [v["modal_mass_kg"] for v in values]
        for k, m in enumerate(mass):
            if m <= 0:
                raise ModalImportError(f"{src}: {where[k]}: modal_mass_kg must "
                                       f"be > 0, got {m:g}")
    else:
        mass = [1.0] * len(values)
    scale = [1.0 / math.sqrt(m) for m in mass]  # phi = psi / sqrt(m): mass-normalised

    def shape(col: str) -> tuple[float, ...]:
        return tuple(v[col] * s for v, s in zip(values, scale, strict=True))

    return ModalData(
        w=tuple(w), xi=tuple(v["damping"] for v in values), phi=shape(tmd[0]),
        floors={h[len("floor:"):]: shape(h) for h in floors},
        legs=tuple((_height(h, src), shape(h)) for h in legs),
        tmd_elevation=tmd_z[0], modal_mass=tuple(mass),
        tmd_phis=tuple(shape(h) for h in tmd), tmd_elevations=tuple(tmd_z))


def parse_modes_csv(text: str, src: str = "<csv>") -> ModalData:
    """:class:`ModalData` from the CSV text (module docstring). ``src`` names it in errors."""
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ModalImportError(f"{src}: no header line (expected mode,omega_rad_s,damping,...)")
    rows = list(csv.reader([ln for _, ln in lines]))
    header = [h.strip() for h in rows[0]]
    _check_header(header, src)  # the columns first, then the rows
    values: list[dict[str, float]] = []
    for (line, _), row in zip(lines[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise ModalImportError(f"{src}: line {line}: {len(row)} values for "
                                   f"{len(header)} columns")
        values.append({h: _num(v.strip(), f"{src}: line {line}, column {h!r}")
                       for h, v in zip(header, row, strict=True)})
    return _modal_data(header, values, [f"line {ln}" for ln, _ in lines[1:]], src)


#: Keys of a ``[[modes]]`` entry of the TOML form besides its ``shape`` table.
_TOML_MODE_KEYS = ("mode", "omega_rad_s", "frequency_hz", "damping", "modal_mass_kg")


def parse_modes_toml(text: str | bytes, src: str = "<toml>") -> ModalData:
    """:class:`ModalData` from the TOML form (docs/platform.md): ``schema`` (optional,
    ``"jacketctl.modes/1"``) and one ``[[modes]]`` table per mode, in order, with the CSV's
    columns as keys (``mode``, ``omega_rad_s`` or ``frequency_hz``, ``damping``, optional
    ``modal_mass_kg``) and a ``shape`` table: node name (the CSV's node columns ``tmd@Z``,
    ``floor:NAME``, ``leg@Z``) -> the shape value there. Every mode names the same
    quantities and nodes. The same checks and conversion as :func:`parse_modes_csv`."""
    data = parse_toml(text if isinstance(text, bytes) else text.encode("utf-8"), src,
                      ModalImportError)
    for k in data:
        if k not in ("schema", "modes"):
            raise ModalImportError(f"{src}: {k}: unknown key (known: schema, modes)")
    if data.get("schema", MODES_SCHEMA) != MODES_SCHEMA:
        raise ModalImportError(f"{src}: schema: expected {MODES_SCHEMA!r}, got "
                               f"{data['schema']!r}")
    modes = data.get("modes")
    if not isinstance(modes, list) or not modes or not all(isinstance(m, dict) for m in modes):
        raise ModalImportError(f"{src}: no mode rows (expected [[modes]] tables)")
    header: list[str] = []
    values: list[dict[str, float]] = []
    for k, m in enumerate(modes):
        at = f"modes[{k}]"
        for key in m:
            if key not in _TOML_MODE_KEYS and key != "shape":
                raise ModalImportError(f"{src}: {at}.{key}: unknown key (known: "
                                       f"{', '.join(_TOML_MODE_KEYS)}, shape)")
        shape = m.get("shape")
        if not isinstance(shape, dict):
            raise ModalImportError(f"{src}: {at}.shape: missing (a table: node name -> "
                                   "shape value)")
        cols = [key for key in _TOML_MODE_KEYS if key in m] + list(shape)
        if k == 0:
            header = cols
            _check_header(header, src)
        elif set(cols) != set(header):
            missing = sorted(set(header) - set(cols))
            extra = sorted(set(cols) - set(header))
            raise ModalImportError(
                f"{src}: {at}: inconsistent sizes: mode {k + 1} does not give what mode 1 "
                f"gives (" + "; ".join(p for p in (
                    missing and f"missing {', '.join(missing)}",
                    extra and f"extra {', '.join(extra)}") if p) + ")")
        row = {**{key: m[key] for key in _TOML_MODE_KEYS if key in m}, **shape}
        values.append({h: _toml_num(row[h], f"{src}: {at}." + (h if h in m else
                                                               f"shape.{h!r}"))
                       for h in header})
    return _modal_data(header, values, [f"modes[{k}]" for k in range(len(modes))], src)


def _toml_num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ModalImportError(f"{where}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise ModalImportError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def read_modes(path: str | Path) -> ModalData:
    """The modal data file ``path``: the TOML form (:func:`parse_modes_toml`) for a
    ``.toml`` name, else the CSV form (:func:`parse_modes_csv`)."""
    p = Path(path)
    if p.suffix.lower() != ".toml":
        return read_modes_csv(p)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ModalImportError(f"modal data file not found: {p}") from None
    except OSError as e:
        raise ModalImportError(f"cannot read modal data file {p}: {e}") from None
    return parse_modes_toml(data, str(p))


def read_modes_csv(path: str | Path) -> ModalData:
    """:func:`parse_modes_csv` of a file; a missing file is a :class:`ModalImportError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ModalImportError(f"modal data file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ModalImportError(f"cannot read modal data file {p}: {e}") from None
    return parse_modes_csv(text, str(p))


def preset_document(modes: ModalData, platform: Platform, *, name: str, duration_s: float,
                    mu: float, source: str | None = None,
                    description: str = "") -> dict[str, Any]:
    """The preset file layout (``jacketctl.preset/1``, docs/presets.md) of an imported
    platform: ``base = "none"``, the N-mode list form of ``[platform]``, and ``[wave] source``
    when a jacket description was written (``source``, relative to the preset file). Several
    TMDs are a ``tmd`` array (``[[platform.tmd]]``), one TMD the single-TMD keys."""
    plat: dict[str, Any] = {"w": list(platform.w), "xi": list(platform.xi)}
    if platform.n_tmds == 1:
        plat.update({"phi": list(platform.phi), "wT": platform.wT, "xiT": platform.xiT,
                     "mT": platform.mT, "KT": platform.KT, "CT": platform.CT})
    else:
        plat["tmd"] = [{"mT": t.mT, "wT": t.wT, "xiT": t.xiT, "KT": t.KT, "CT": t.CT,
                        "phi": list(t.phi)} for t in platform.tmds]
    if modes.floors:
        plat["floors"] = [list(r) for r in platform.floors]
        plat["floor_names"] = list(platform.floor_names)
    doc: dict[str, Any] = {"schema": "jacketctl.preset/1", "name": name, "base": "none",
                           "description": description, "duration_s": float(duration_s),
                           "mu": float(mu), "platform": plat}
    if source is not None:
        doc["wave"] = {"source": source}
    return doc


def jacket_document(modes: ModalData, template: dict[str, Any]) -> dict[str, Any]:
    """A jacket description (layout of ``data/jacket_paper.toml``) with the imported mode
    shapes: each mode a ``"table"`` shape at the leg nodes and the TMD (psi = 0 added at
    the seabed when the lowest node is above it), ``phi_tmd`` its TMD value; ``[wave]`` and
    ``[jacket]`` (diameter, cd, cm, legs) from ``template`` (a parsed description),
    ``tmd_elevation`` from the modal file. Needs leg nodes and the TMD height."""
    if not modes.legs or modes.tmd_elevation is None:
        raise ModalImportError("a jacket description needs leg@Z columns and tmd@Z")
    pts: dict[float, tuple[float, ...]] = {z: v for z, v in modes.legs}
    if modes.tmd_elevation in pts and pts[modes.tmd_elevation] != modes.phi:
        raise ModalImportError(f"leg@{modes.tmd_elevation:g} and tmd@{modes.tmd_elevation:g} "
                               "disagree")
    # TMDs 2..m: the description's reference is TMD 1; another TMD at a leg node's height
    # must agree with it (a node has one shape value per mode)
    for j, (z, ph) in enumerate(zip(modes.tmd_elevations[1:], modes.tmd_phis[1:],
                                    strict=True), start=2):
        if z is not None and z == modes.tmd_elevation and ph != modes.phi:
            raise ModalImportError(f"tmd@{z:g} and tmd{j}@{z:g} disagree")
        if z is not None and z in pts and pts[z] != ph:
            raise ModalImportError(f"leg@{z:g} and tmd{j}@{z:g} disagree")
    pts[modes.tmd_elevation] = modes.phi
    if 0.0 not in pts:
        pts[0.0] = (0.0,) * modes.n_modes  # clamped at the seabed
    zs = sorted(pts)
    if zs[-1] > modes.tmd_elevation:
        raise ModalImportError(f"leg node at {zs[-1]:g} m above the TMD "
                               f"({modes.tmd_elevation:g} m)")
    jacket = {k: v for k, v in template["jacket"].items()}
    jacket["tmd_elevation"] = modes.tmd_elevation
    doc: dict[str, Any] = {"schema": "jacketctl.jacket/1", "wave": dict(template["wave"]),
                           "jacket": jacket}
    doc["modes"] = [{"shape": "table", "s": zs, "values": [pts[z][i] for z in zs],
                     "phi_tmd": modes.phi[i]} for i in range(modes.n_modes)]
    return doc
