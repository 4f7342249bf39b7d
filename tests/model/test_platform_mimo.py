"""Platforms with m TMDs (issue 14): state 2 N + 2 m, B (n, m) for m > 1, strokes (m, n).

Oracles, independent of the assembly code:

- a detached TMD (phi = 0) adds an isolated oscillator block and leaves the m = 1 model's A,
  B, D untouched (bit for bit, padded with zeros);
- two TMDs at the same point with half the mass, stiffness and damping each, driven by equal
  forces u/2, are the one TMD: with T the map x1 -> x2 (the TMD coordinates duplicated),
  A2 T = T A1, B2 [1/2, 1/2] = T B1, D2 = T D1, C2 T = C1. The antisymmetric motion
  zT1 - zT2 is invariant and decoupled from the structure, an oscillator s^2 + 2 xiT wT s
  + wT^2. Hence spec(A2) = spec(A1) + {the TMD's own pair}, and every transfer function
  from the common force or the wave force to a floor is the m = 1 one;
- reciprocity: in physical coordinates q = [z, zT] with M = diag(1, ..., 1, mT_1..mT_m),
  M K and M C are symmetric when each TMD is consistent (KT = mT wT^2, CT = 2 xiT wT mT),
  and the asymmetry is exactly (KT_j - mT_j wT_j^2) phi_ji otherwise; actuator j's force
  acts equal and opposite: M B_j = [-phi_j, e_j];
- round trips Platform <-> flat keys <-> preset TOML, and the modal import.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.model import linear_morison as lm
from jacketctl.model.modal_import import ModalImportError, parse_modes_csv, preset_document
from jacketctl.model.platform import ParameterError, Platform, Tmd
from jacketctl.model.presets import (
    ConfigError,
    get_preset,
    load_preset_file,
    preset_from_dict,
    resolve_platform,
)

DATA = Path(__file__).resolve().parents[1] / "_data"
PRESET_2TMD = DATA / "platform4_2tmd.toml"

# ------------------------------------------------------------------ strategies
_w = st.floats(0.5, 60.0)
# zero or a physical damping ratio: tiny ones (subnormal damping terms) test only underflow
_xi = st.one_of(st.just(0.0), st.floats(1e-6, 0.1))
# zero (a node of a mode) or a shape value of a physical size: tiny ones (subnormal products)
# would only test floating-point underflow
_phi = st.one_of(st.just(0.0), st.floats(1e-6, 1e-2), st.floats(-1e-2, -1e-6))
_mT = st.floats(10.0, 5e3)
_wT = st.floats(0.5, 60.0)
_xiT = st.one_of(st.just(0.0), st.floats(1e-6, 0.3))
_off = st.floats(0.8, 1.25)  # KT, CT off their consistent values by this factor
_extra_c = st.one_of(st.just(0.0), st.floats(1e-6, 10.0))  # N s/m added to CT


@st.composite
def modes(draw, n=None):
    n = draw(st.integers(1, 4)) if n is None else n
    return (tuple(draw(_w) for _ in range(n)), tuple(draw(_xi) for _ in range(n)))


@st.composite
def tmd(draw, n, consistent=False):
    phi = tuple(draw(_phi) for _ in range(n))
    mT, wT, xiT = draw(_mT), draw(_wT), draw(_xiT)
    if consistent:
        return Tmd.tuned(phi, mT, wT, xiT)
    return Tmd(phi=phi, wT=wT, xiT=xiT, mT=mT, KT=mT * wT**2 * draw(_off),
               CT=2.0 * xiT * wT * mT * draw(_off) + draw(_extra_c))


@st.composite
def platforms(draw, m=None, consistent=False):
    w, xi = draw(modes())
    m = draw(st.integers(1, 3)) if m is None else m
    return Platform.from_tmds(w, xi, [draw(tmd(len(w), consistent)) for _ in range(m)])


# ------------------------------------------------------------------ m = 1 stays as it was
def test_m1_shapes_and_spelling_unchanged():
    p = get_preset("paper").platform
    assert (p.n_tmds, p.n_actuators, p.n_states) == (1, 1, 6)
    A, B, D = p.matrices()
    assert B.shape == (6,) and A.shape == (6, 6) and D.shape == (6, 2)
    assert p.stroke_vector().shape == (6,)
    np.testing.assert_array_equal(p.stroke_matrix(), p.stroke_vector()[None, :])
    np.testing.assert_array_equal(p.stroke_velocity_matrix(), p.stroke_velocity_vector()[None])
    assert p.tmds == (Tmd(phi=p.phi, wT=p.wT, xiT=p.xiT, mT=p.mT, KT=p.KT, CT=p.CT),)
    assert "mT@2" not in p.to_flat() and p.floor_names == ("tmd",)
    assert list(p.consistency()) == ["KT", "CT"]
    # one TMD given as a [[platform.tmd]] array is the same platform as the scalar keys
    t = p.tmds[0]
    doc = {"base": "paper", "platform": {"tmd": [
        {"mT": t.mT, "wT": t.wT, "xiT": t.xiT, "KT": t.KT, "CT": t.CT, "phi": list(t.phi)}]}}
    assert preset_from_dict(doc).platform == p


# ------------------------------------------------------------------ detached TMD
@settings(max_examples=40, deadline=None)
@given(platforms(m=1), _mT, _wT, _xiT)
def test_detached_tmd_is_an_isolated_block(p1, mT2, wT2, xiT2):
    N = p1.n_modes
    k = 2 * N + 2
    t2 = Tmd(phi=(0.0,) * N, wT=wT2, xiT=xiT2, mT=mT2, KT=mT2 * wT2**2,
             CT=2 * xiT2 * wT2 * mT2)
    p2 = p1.replace(extra_tmds=(t2,))
    assert (p2.n_tmds, p2.n_actuators, p2.n_states) == (2, 2, k + 2)
    A1, B1, D1 = p1.matrices()
    A2, B2, D2 = p2.matrices()
    assert A2.shape == (k + 2, k + 2) and B2.shape == (k + 2, 2) and D2.shape == (k + 2, N)
    np.testing.assert_array_equal(A2[:k, :k], A1)  # bit for bit
    assert not A2[:k, k:].any() and not A2[k:, :k].any()
    np.testing.assert_array_equal(A2[k:, k:], [[0.0, 1.0], [-wT2**2, -2 * xiT2 * wT2]])
    np.testing.assert_array_equal(B2[:k, 0], B1)
    assert not B2[k:, 0].any() and not B2[:k, 1].any()
    np.testing.assert_array_equal(B2[k:, 1], [0.0, 1.0 / mT2])
    np.testing.assert_array_equal(D2[:k], D1)
    assert not D2[k:].any()
    np.testing.assert_array_equal(p2.stroke_matrix()[0, :k], p1.stroke_vector())
    np.testing.assert_array_equal(p2.stroke_matrix()[1], np.eye(k + 2)[k])
    np.testing.assert_array_equal(p2.stroke_velocity_matrix()[1], np.eye(k + 2)[k + 1])
    # the output map is unchanged (floors act on the modal coordinates only)
    p2f = p2.replace(floors=p1.floors, floor_names=p1.floor_names)
    C1, C2 = p1.output_matrix(), p2f.output_matrix()
    np.testing.assert_array_equal(C2[:, :k], C1)
    assert not C2[:, k:].any()
    assert p2.floor_names == ("tmd1", "tmd2") and p2.floors == (p1.phi, (0.0,) * N)


# ------------------------------------------------------------------ two halves = one
def _split(p1: Platform) -> Platform:
    t = p1.tmds[0]
    half = Tmd(phi=t.phi, wT=t.wT, xiT=t.xiT, mT=t.mT / 2, KT=t.KT / 2, CT=t.CT / 2)
    return Platform.from_tmds(p1.w, p1.xi, [half, half], floors=p1.floors,
                              floor_names=p1.floor_names)


def _dup(N: int) -> tuple[np.ndarray, np.ndarray]:
    """T (2N+4, 2N+2): x1 -> x2 with both TMDs at the one TMD's state; V (2N+4, 2): the
    antisymmetric TMD motion (zT1 - zT2 and its rate)."""
    k = 2 * N + 2
    T = np.zeros((k + 2, k))
    T[:k, :k] = np.eye(k)
    T[k, k - 2] = T[k + 1, k - 1] = 1.0
    V = np.zeros((k + 2, 2))
    V[k - 2, 0], V[k, 0] = 1.0, -1.0
    V[k - 1, 1], V[k + 1, 1] = 1.0, -1.0
    return T, V


def _match(got: np.ndarray, want: np.ndarray, rtol: float) -> None:
    """Every eigenvalue of ``want`` pairs with its own one of ``got`` (multiset equality)."""
    assert len(got) == len(want)
    left = list(got)
    scale = max(1.0, float(np.abs(want).max()))
    for lam in want:
        d = [abs(g - lam) for g in left]
        i = int(np.argmin(d))
        assert d[i] <= rtol * scale, (lam, left[i])
        left.pop(i)


@settings(max_examples=40, deadline=None)
@given(platforms(m=1))
def test_two_half_tmds_at_one_point_are_the_one_tmd(p1):
    N = p1.n_modes
    p2 = _split(p1)
    A1, B1, D1 = p1.matrices()
    A2, B2, D2 = p2.matrices()
    T, V = _dup(N)
    tol = 1e-13 * np.abs(A1).max()
    np.testing.assert_allclose(A2 @ T, T @ A1, rtol=0, atol=tol)
    np.testing.assert_allclose(B2 @ [0.5, 0.5], T @ B1, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(D2, T @ D1)
    np.testing.assert_array_equal(p2.output_matrix() @ T, p1.output_matrix())
    wT, xiT = p1.wT, p1.xiT
    AT = np.array([[0.0, 1.0], [-wT**2, -2 * xiT * wT]])
    np.testing.assert_allclose(A2 @ V, V @ AT, rtol=0, atol=tol)
    # hence the spectrum: the m = 1 eigenvalues plus the TMD's own pair
    _match(np.linalg.eigvals(A2), np.concatenate([np.linalg.eigvals(A1),
                                                  np.linalg.eigvals(AT)]), 1e-7)
    # and the transfer functions from the common force and the wave force to the floors
    C1, C2 = p1.output_matrix(), p2.output_matrix()
    for s in (0.1 + 0.3j, 0.2 + 1j * p1.w[0], 2.0 + 5j, 0.5 + 40j):  # Re s > 0: no poles
        G1 = C1 @ np.linalg.solve(s * np.eye(len(A1)) - A1, np.column_stack([B1, D1]))
        G2 = C2 @ np.linalg.solve(s * np.eye(len(A2)) - A2,
                                  np.column_stack([B2 @ [0.5, 0.5], D2]))
        np.testing.assert_allclose(G2, G1, rtol=1e-7, atol=1e-9 * np.abs(G1).max())


# ------------------------------------------------------------------ reciprocity
def _second_order(p: Platform) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, M K, M C, M Bu of M q'' + C q' + K q = Bu u, q = [z, zT], read off A and B."""
    A, B, _ = p.matrices()
    B = B.reshape(p.n_states, -1)
    M = np.diag([1.0] * p.n_modes + [t.mT for t in p.tmds])
    K, C = -A[1::2, 0::2], -A[1::2, 1::2]
    return M, M @ K, M @ C, M @ B[1::2]


@settings(max_examples=40, deadline=None)
@given(platforms(consistent=True))
def test_consistent_tmds_are_reciprocal(p):
    M, MK, MC, MB = _second_order(p)
    for X in (MK, MC):
        np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-12 * np.abs(X).max())
    assert np.linalg.eigvalsh((MK + MK.T) / 2).min() > 0  # a stiff structure: K > 0
    assert np.linalg.eigvalsh((MC + MC.T) / 2).min() >= -1e-12 * np.abs(MC).max()  # C >= 0
    N = p.n_modes
    for j, t in enumerate(p.tmds):  # actuator j: equal and opposite forces
        want = np.zeros(N + p.n_tmds)
        want[:N] = -np.asarray(t.phi)
        want[N + j] = 1.0
        np.testing.assert_allclose(MB[:, j], want, rtol=1e-15, atol=0)


@settings(max_examples=40, deadline=None)
@given(platforms())
def test_asymmetry_is_the_consistency_mismatch(p):
    M, MK, MC, _ = _second_order(p)
    N = p.n_modes
    dK, dC = MK - MK.T, MC - MC.T
    for j, t in enumerate(p.tmds):
        r = N + j
        phi = np.asarray(t.phi)
        np.testing.assert_allclose(dK[r, :N], (t.KT - t.mT * t.wT**2) * phi, rtol=1e-9,
                                   atol=1e-12 * np.abs(MK).max())
        np.testing.assert_allclose(dC[r, :N], (t.CT - 2 * t.xiT * t.wT * t.mT) * phi,
                                   rtol=1e-9, atol=1e-12 * np.abs(MC).max())
    # no TMD couples to another directly, and the structure block is symmetric anyway
    np.testing.assert_array_equal(dK[N:, N:], 0.0)
    np.testing.assert_allclose(dK[:N, :N], 0.0, atol=1e-12 * np.abs(MK).max())


@settings(max_examples=40, deadline=None)
@given(platforms())
def test_strokes_are_the_relative_coordinates(p):
    """d/dt (S x) = S A x = V x: the stroke rates are the relative velocities, and neither
    force reaches a displacement row (S B = 0, S D = 0)."""
    A, B, D = p.matrices()
    S, V = p.stroke_matrix(), p.stroke_velocity_matrix()
    assert S.shape == V.shape == (p.n_tmds, p.n_states)
    np.testing.assert_array_equal(S @ A, V)
    assert not (S @ B.reshape(p.n_states, -1)).any() and not (S @ D).any()
    # stroke j is zTj minus the structure at TMD j: x with only zTj = 1, or only z_i = 1
    for j, t in enumerate(p.tmds):
        np.testing.assert_array_equal(S[:, 2 * p.n_modes + 2 * j], np.eye(p.n_tmds)[j])
        np.testing.assert_array_equal(S[j, 0:2 * p.n_modes:2], -np.asarray(t.phi))
    assert B.shape == ((p.n_states,) if p.n_tmds == 1 else (p.n_states, p.n_tmds))


# ------------------------------------------------------------------ round trips
@settings(max_examples=60, deadline=None)
@given(platforms())
def test_flat_round_trip(p):
    flat = p.to_flat()
    assert Platform.from_flat(flat) == p
    assert sum(k.startswith("mT") for k in flat) == p.n_tmds


def _preset_doc(p: Platform) -> dict:
    return {"schema": "jacketctl.preset/1", "name": "two", "base": "none", "duration_s": 10.0,
            "mu": 0.8, "platform": {
                "w": list(p.w), "xi": list(p.xi),
                "tmd": [{"mT": t.mT, "wT": t.wT, "xiT": t.xiT, "KT": t.KT, "CT": t.CT,
                         "phi": list(t.phi)} for t in p.tmds]}}


@settings(max_examples=25, deadline=None)
@given(platforms(m=2))
def test_preset_toml_round_trip_m2(tmp_path_factory, p):
    f = tmp_path_factory.mktemp("rt") / "two.toml"
    f.write_text(tomli_w.dumps(_preset_doc(p)), encoding="utf-8")
    q = load_preset_file(f).platform
    assert q == p
    np.testing.assert_array_equal(q.matrices()[1], p.matrices()[1])
    # and back through the flat keys of a --config file (quoted "mT@2" keys)
    g = f.with_name("flat.toml")
    g.write_text(tomli_w.dumps(p.to_flat()), encoding="utf-8")
    assert resolve_platform(str(f), g) == p


def test_the_2tmd_preset_file():
    pre = get_preset(str(PRESET_2TMD))
    p = pre.platform
    assert (p.n_modes, p.n_tmds, p.n_states) == (4, 2, 12)
    A, B, D = p.matrices()
    assert B.shape == (12, 2) and p.stroke_matrix().shape == (2, 12)
    assert np.linalg.eigvals(A).real.max() < 0  # passive platform: stable
    t1, t2 = p.tmds
    assert (t1.KT, t1.CT) == (775.75, 128.0)  # given: kept as given
    assert t2.KT == t2.mT * t2.wT**2 and t2.CT == 2 * t2.xiT * t2.wT * t2.mT  # derived
    assert p.floor_names == ("floor1", "deck")
    with pytest.warns(UserWarning):  # the packaged test wave is steep: a warning, not an error
        assert pre.wave_force().params().size > 0  # the 4-mode jacket's wave force builds


def test_config_overrides_on_the_2tmd_preset(tmp_path):
    flat, one = tmp_path / "flat.toml", tmp_path / "one.toml"
    flat.write_text('xi1 = 0.006\n"mT@2" = 300.0\n', encoding="utf-8")
    one.write_text('[[tmd]]\nmT = 400.0\nwT = 1.8\nxiT = 0.1\nphi = [-0.003, 0.003, '
                   '-0.003, 0.002]\n', encoding="utf-8")
    base = get_preset(str(PRESET_2TMD)).platform
    p = resolve_platform(str(PRESET_2TMD), flat)  # flat keys: the TMDs stay, one value moves
    assert p.n_tmds == 2 and p.tmds[1].mT == 300.0 and p.xi[0] == 0.006
    assert p.tmds[1].KT == base.tmds[1].KT and p.tmds[0] == base.tmds[0]
    q = resolve_platform(str(PRESET_2TMD), one)  # a [[tmd]] array: every TMD, here one
    assert q.n_tmds == 1 and q.mT == 400.0 and q.w == base.w
    assert q.floor_names == base.floor_names  # the preset's explicit floors stay


def test_config_tmd_array_replaces_the_tmds(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[[tmd]]\nmT = 400.0\nwT = 1.8\nxiT = 0.1\nphi = [-0.003, 0.003]\n'
                 '[[tmd]]\nmT = 100.0\nKT = 12000.0\nCT = 300.0\nphi = [0.001, 0.002]\n',
                 encoding="utf-8")
    p = resolve_platform("paper", f)
    assert p.n_tmds == 2 and p.w == get_preset("paper").platform.w
    t2 = p.tmds[1]
    assert t2.wT == pytest.approx(np.sqrt(120.0)) and t2.xiT == pytest.approx(
        300.0 / (2 * np.sqrt(120.0) * 100.0))
    assert p.tmds[0].KT == 400.0 * 1.8**2


# ------------------------------------------------------------------ modal import
CSV2 = """mode,omega_rad_s,damping,modal_mass_kg,tmd@90,tmd2@45,floor:deck,leg@30,leg@60
1,1.8,0.01,4.0,-2.0,-0.8,-1.8,-0.4,-1.1
2,9.5,0.02,9.0,3.0,1.2,2.4,0.9,1.5
"""


def test_modal_import_two_tmds_round_trip(tmp_path):
    md = parse_modes_csv(CSV2)
    assert md.n_tmds == 2 and md.tmd_elevations == (90.0, 45.0)
    np.testing.assert_allclose(md.tmd_phis, [[-1.0, 1.0], [-0.4, 0.4]])
    assert md.phi == md.tmd_phis[0]
    p = md.platform(mT=np.array([300.0, 100.0]), wT=[1.8, 9.5], xiT=0.1)
    assert p.n_tmds == 2 and p.tmds[1].mT == 100.0 and p.tmds[1].xiT == 0.1
    assert p.tmds[1].phi == md.tmd_phis[1] and p.floor_names == ("deck",)
    doc = preset_document(md, p, name="imp", duration_s=20.0, mu=0.8)
    assert "tmd" in doc["platform"] and "mT" not in doc["platform"]
    f = tmp_path / "imp.toml"
    f.write_text(tomli_w.dumps(doc), encoding="utf-8")
    assert load_preset_file(f).platform == p
    with pytest.raises(ParameterError, match="mT: expected one value per TMD"):
        md.platform(mT=[1.0, 2.0, 3.0], wT=1.8, xiT=0.1)


@pytest.mark.parametrize("header, msg", [
    ("mode,omega_rad_s,damping,tmd,tmd3", "missing node: TMD 2's attachment"),
    ("mode,omega_rad_s,damping,tmd,tmd2,tmd2@4", "more than one column for TMD 2"),
    ("mode,omega_rad_s,damping,tmd2", "missing node: the TMD attachment"),
])
def test_modal_import_tmd_columns_refused(header, msg):
    n = header.count(",") + 1
    with pytest.raises(ModalImportError, match=msg) as e:
        parse_modes_csv(header + "\n" + ",".join(["1"] * n) + "\n")
    assert "\n" not in str(e.value)


def test_velocity_selector_counts_the_tmds():
    S = lm.velocity_selector(3, 2)
    x = np.arange(10.0)
    assert S.shape == (3, 10)
    np.testing.assert_array_equal(S @ x, x[1:6:2])
    np.testing.assert_array_equal(lm.velocity_selector(3), lm.velocity_selector(3, 1))
    with pytest.raises(ValueError, match="n_tmds"):
        lm.velocity_selector(3, 0)


# ------------------------------------------------------------------ validation
def _two(**t2) -> Platform:
    """The paper platform with a second TMD, its values ``t2`` overriding a valid one."""
    second = {"wT@2": 2.0, "xiT@2": 0.1, "mT@2": 100.0, "KT@2": 400.0, "CT@2": 40.0,
              "phi1@2": 0.001, "phi2@2": 0.002}
    second.update({f"{k}@2": v for k, v in t2.items()})
    return Platform.from_flat({**get_preset("paper").platform.to_flat(), **second})


@pytest.mark.parametrize("bad, msg", [
    ({"mT": -1.0}, "mT@2: must be > 0, got -1"),
    ({"CT": -1.0}, "CT@2: must be >= 0"),
    ({"wT": float("nan")}, "wT@2: must be a finite number"),
    ({"mT": 1e-300}, "mT@2: out of range"),
    ({"xiT": 1e5}, "xiT@2: out of range"),
])
def test_second_tmd_errors_name_the_key(bad, msg):
    with pytest.raises(ParameterError, match=msg) as e:
        _two(**bad)
    assert "\n" not in str(e.value)


def test_structural_errors_name_the_field():
    p = get_preset("paper").platform
    flat = {**p.to_flat(), "mT@2": 1.0, "wT@2": 1.0, "xiT@2": 0.1, "KT@2": 1.0, "CT@2": 0.1,
            "phi1@2": 0.0}
    with pytest.raises(ParameterError, match="phi2@2: missing"):
        Platform.from_flat(flat)
    flat["phi2@2"] = 0.0
    with pytest.raises(ParameterError, match="CT@3: missing"):  # TMD 3 named: complete it
        Platform.from_flat({**flat, "mT@3": 1.0})
    with pytest.raises(ParameterError, match="mT@1: unknown parameter"):  # TMD 1: no suffix
        Platform.from_flat({**flat, "mT@1": 1.0})
    with pytest.raises(ParameterError, match=r"phi@2: expected 2 values \(one per mode\)"):
        p.replace(extra_tmds=(Tmd.tuned((0.1,), 1.0, 1.0, 0.1),))
    with pytest.raises(ParameterError, match=r"extra_tmds\[0\]: expected a Tmd"):
        p.replace(extra_tmds=({"mT": 1.0},))
    with pytest.raises(ParameterError, match="mT: must be > 0"):
        Tmd(phi=(0.1,), wT=1.0, xiT=0.1, mT=0.0, KT=1.0, CT=1.0)
    with pytest.raises(ParameterError, match="tmds: expected a non-empty sequence"):
        Platform.from_tmds((1.0,), (0.01,), [])
    two = p.replace(extra_tmds=(Tmd.tuned((0.001, 0.0), 10.0, 2.0, 0.1),))
    for meth, other in (("stroke_vector", "stroke_matrix"),
                        ("stroke_velocity_vector", "stroke_velocity_matrix")):
        with pytest.raises(ValueError, match=f"has 2 TMDs; use {other}\\(\\)"):
            getattr(two, meth)()
    with pytest.raises(AttributeError):
        two.mT = 3.0  # immutable
    assert two.check_consistency() == []  # TMD 1 consistent to 1 %, TMD 2 exactly


@pytest.mark.parametrize("platform_toml, msg", [
    ('mT = 3.0\n[[platform.tmd]]\nmT = 1.0\nwT = 1.0\nxiT = 0.1\nphi = [0.0, 0.0]',
     "platform.mT: given twice"),
    ('[[platform.tmd]]\nmT = 1.0\nxiT = 0.1\nphi = [0.0, 0.0]',
     r"platform.tmd\[0\].wT: missing \(give wT, KT or both\)"),
    ('[[platform.tmd]]\nmT = 1.0\nwT = 1.0\nxiT = 0.1\nphi = [0.0, 0.0]\n'
     '[[platform.tmd]]\nmT = 1.0\nwT = 1.0\nxiT = 0.1\nphi = [0.0]',
     r"platform.tmd\[1\].phi: expected 2 values"),
    ('[[platform.tmd]]\nmT = -1.0\nwT = 1.0\nxiT = 0.1\nphi = [0.0, 0.0]',
     r"platform.tmd\[0\].mT: must be > 0"),
    ('"mT@2" = -1.0', "platform.mT@2: must be > 0"),
])
def test_preset_tmd_errors_are_one_line(tmp_path, platform_toml, msg):
    f = tmp_path / "bad.toml"
    head, _, rest = platform_toml.partition("[[")
    body = "[platform]\n" + head + ("\n[[" + rest if rest else "")
    f.write_text('schema = "jacketctl.preset/1"\n' + body + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=msg) as e:
        load_preset_file(f)
    assert "\n" not in str(e.value)


def test_statespace_has_m_inputs():
    p = get_preset(str(PRESET_2TMD)).platform
    ss = p.statespace()
    assert ss.B.shape == (12, 2) and ss.D.shape == (2, 2)
