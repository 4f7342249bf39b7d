"""The frequency study with one delay per actuator channel (u_i(t) = K_i x(t - T_i)) on the
4-mode, 2-TMD test preset. Oracles independent of the study: an explicit numpy solve of
(jwI - A - sum_i B_i K_i e^{-jw T_i})^-1 D, the collocation roots of
:func:`jacketctl.analysis.margin.characteristic_roots_delays`, the common-delay object for
equal delays, and det(I - L Theta) det(jwI - A) = det(jwI - A - B Theta K) for the loci."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jacketctl.analysis.margin import characteristic_roots_delays, loop_stability
from jacketctl.model.presets import get_preset
from jacketctl.studies import frequency_study as fs
from jacketctl.synthesis.sfc import design_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")
BAND = (0.1, 200.0)
#: channel 2 delayed far beyond the common-delay margin (~0.023 s): still stable, while the
#: same delay on both channels (or on channel 1 alone) is not
TAUS = (0.0, 0.05)


@pytest.fixture(scope="module")
def loop():
    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    K = design_sfc(A, B, D, 0.8).gain
    return P, A, B, D, K


def _explicit(P, A, B, D, K, taus, w):
    """(floors, control, stroke) responses (p, N), (m, N), (m, N) at w by a direct solve."""
    n = A.shape[0]
    th = np.exp(-1j * w * np.asarray(taus))
    M = 1j * w * np.eye(n) - A - sum(th[i] * np.outer(B[:, i], K[i]) for i in range(len(th)))
    X = np.linalg.solve(M, D.astype(complex))
    return P.output_matrix() @ X, th[:, None] * (K @ X), P.stroke_matrix() @ X


def test_frf_with_one_delay_per_channel_is_the_explicit_solve(loop):
    P, A, B, D, K = loop
    w = np.array([0.3, 1.03, 3.4, 15.9, 58.0])
    r = fs.delay_response(P, K, TAUS, w, outputs=("floors", "control", "stroke"), band=BAND,
                          points=64)
    assert r.frf is not None
    for k, wk in enumerate(w):
        fl, u, st = _explicit(P, A, B, D, K, TAUS, wk)
        for got, want in ((r.frf.groups["floors"][k], fl), (r.frf.groups["control"][k], u),
                          (r.frf.groups["stroke"][k], st)):
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    # and it is not the common delay's (each channel's own delay matters)
    common = fs.delay_response(P, K, 0.0, w, outputs=("control",), band=BAND, points=64)
    assert not np.allclose(common.frf.groups["control"], r.frf.groups["control"], rtol=1e-3)


def test_stability_is_the_collocation_at_the_delay_vector(loop):
    P, A, B, D, K = loop
    w = [1.0]
    for taus, stable in ((TAUS, True), (TAUS[::-1], False)):
        r = fs.delay_response(P, K, taus, w, outputs=("floors",), band=BAND, points=64)
        z = characteristic_roots_delays(A, B, K, taus, n_roots=1)[0]
        assert r.stability.stable is stable and bool(z.real < 0) is stable
        assert r.stability.rightmost_root == pytest.approx(z, rel=1e-8, abs=1e-10)
        assert (r.frf is None) is (not stable)
        if not stable:
            assert all(v.peak_gain is None for v in r.peaks.values())
    # the largest delay taken as a common one would be unstable: not what (0, 0.05) is
    assert not loop_stability(A, B, K, max(TAUS), root=False).stable


def test_hinf_peaks_at_a_delay_vector_bound_the_frf_and_are_attained(loop):
    P, A, B, D, K = loop
    w = np.geomspace(*BAND, 600)
    r = fs.delay_response(P, K, TAUS, w, outputs=("floors", "stroke"), band=BAND, points=400)
    ch = r.frf.channels()
    for name, h in ch.items():
        pk = r.peaks[name]
        assert pk.peak_gain >= np.max(np.abs(h)) * (1 - 1e-12), name
        # the peak is |H| at its own frequency (explicit solve, not the library's FRF)
        fl, _, st = _explicit(P, A, B, D, K, TAUS, pk.peak_omega)
        grp, idx = name.split("<-")
        out = fl if grp.startswith("floors") else st
        i, j = int(grp[grp.index("[") + 1:-1]), int(idx[1:]) - 1
        assert pk.peak_gain == pytest.approx(abs(out[i, j]), rel=1e-9)
    blk = r.peaks["floors<-f"].peak_gain
    sig = np.linalg.svd(r.frf.groups["floors"], compute_uv=False)[:, 0]
    assert blk >= sig.max() * (1 - 1e-12)


def test_equal_delays_are_exactly_the_common_delay_object(loop):
    P, A, B, D, K = loop
    kw = {"points": 200, "frf_points": 20, "inline_frf": True}
    (a,) = fs.frequency_study(P, K, [0.01], **kw)
    (b,) = fs.frequency_study(P, K, [(0.01, 0.01)], **kw)
    assert b.pop("delays_s") == [0.01, 0.01]
    assert "delays_s" not in a and list(a) == list(b)
    _same(a, b)


def _same(x, y):
    """Equal JSON-like values, numbers to 1e-12 relative."""
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        x, y = np.asarray(x).tolist(), np.asarray(y).tolist()
    if isinstance(x, dict):
        assert x.keys() == y.keys()
        for k in x:
            _same(x[k], y[k])
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            _same(u, v)
    elif isinstance(x, (float, complex)) and not isinstance(x, bool):
        assert x == pytest.approx(y, rel=1e-12, abs=0)
    else:
        assert x == y


def test_study_object_of_a_delay_vector(loop):
    P, A, B, D, K = loop
    objs = fs.frequency_study(P, K, [TAUS, TAUS[::-1]], outputs=("floors",), points=200,
                              frf_points=10)
    assert [o["tau_s"] for o in objs] == [0.05, 0.05]
    assert [o["delays_s"] for o in objs] == [list(TAUS), list(TAUS[::-1])]
    assert [o["stable"] for o in objs] == [True, False]
    assert objs[0]["decay_rate_1_s"] > 0 and objs[1]["decay_rate_1_s"] < 0
    with pytest.raises(ValueError, match="delays"):
        fs.frequency_study(P, K, [(0.01, 0.02, 0.03)])
    with pytest.raises(ValueError, match="delays"):
        fs.frequency_study(P, K, [(0.01, -0.02)])
    assert fs.frf_table_name(TAUS) == "frf_tau0_0p05"


def test_delay_vector_loci_are_the_characteristic_equation(loop):
    """det(I - L Theta) det(jwI - A) = det(jwI - A - B Theta K): the loci's eigenvalues
    lambda_i give prod (1 - lambda_i) of that ratio (Theta = diag e^{-jw T_i})."""
    P, A, B, D, K = loop
    w = np.array([0.7, 5.0, 31.0])
    ev = fs.delay_vector_loci(P, K, TAUS, w)
    n = A.shape[0]
    for k, wk in enumerate(w):
        th = np.exp(-1j * wk * np.asarray(TAUS))
        lhs = np.prod(1.0 - ev[k])
        rhs = (np.linalg.det(1j * wk * np.eye(n) - A - B @ np.diag(th) @ K)
               / np.linalg.det(1j * wk * np.eye(n) - A))
        assert lhs == pytest.approx(rhs, rel=1e-8)
    fig = fs.delay_vector_loci_figure(P, K, [TAUS], (0.5, 50.0))
    assert sum(ln.get_label().startswith("branch") for ln in fig.axes[0].lines) == 2


def test_eta_channels_at_a_delay_vector_are_the_explicit_solve(loop):
    """The wave elevation's column at a delay vector: the equivalent loop A_eq (the
    linearised drag's damping) solved directly, per metre of wave amplitude."""
    from jacketctl.analysis.frequency import input_columns
    from jacketctl.controllers.loop import ClosedLoop

    P, A, B, D, K = loop
    preset = get_preset(PRESET)
    rao = fs.rao_input(preset, P)
    w = np.array([0.9, 1.1, 3.0])
    r = fs.delay_response(P, K, TAUS, w, outputs=("floors",), forces=[], eta=rao, band=BAND,
                          points=64)
    assert r.rao_stable is True and r.frf.input_names == ("eta",)
    el = ClosedLoop(P, K, TAUS).elevation_input(None, rao.base)
    G = input_columns(el.columns, w, A.shape[0])
    for k, wk in enumerate(w):
        th = np.exp(-1j * wk * np.asarray(TAUS))
        X = np.linalg.solve(1j * wk * np.eye(A.shape[0]) - el.A_eq - B @ np.diag(th) @ K, G[k])
        np.testing.assert_allclose(r.frf.groups["floors"][k], P.output_matrix() @ X, rtol=1e-9)
    g = np.abs(r.frf.channels()["floors[1]<-eta"])
    assert r.peaks["floors[1]<-eta"].peak_gain >= g.max() * (1 - 1e-12)
