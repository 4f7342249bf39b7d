"""Exact frequency responses of the delayed loop against independent oracles: the delay-free
H-infinity norm (Hamiltonian bisection of the controller library), python-control's
evaluation of the delay-free loop, and time-domain runs with a sinusoid at the peak."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from jacketctl.analysis import frequency as fr
from jacketctl.analysis.margin import spectral_abscissa
from jacketctl.controllers.base import ControllerLaw
from jacketctl.controllers.linear import hinf_norm
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.controllers.predictor import PredictorController, predictor_characteristic
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.kernel import simulate

P = PRESETS["paper"].platform
A, B, D = P.matrices()
C, S = P.output_matrix(), P.stroke_vector()
K = np.asarray(NAMED_GAINS["paper-sfc"])
ACL = A + np.outer(B, K)


@pytest.fixture(scope="module")
def norms0():
    return fr.hinf_norms(A, B, D, K, 0.0, C=C, s=S)


@pytest.fixture(scope="module")
def norms03():
    return fr.hinf_norms(A, B, D, K, 0.03, C=C, s=S, outputs=["floors", "control"])


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("name,Cz,Bw", [
    ("floors[0]<-f1", C[[0]], D[:, [0]]),
    ("floors[0]<-f2", C[[0]], D[:, [1]]),
    ("floors<-f", C, D),
    ("stroke<-f1", S[None, :], D[:, [0]]),
    ("control<-f", K[None, :], D),
])
def test_delay_free_peaks_equal_the_hamiltonian_hinf_norm(norms0, name, Cz, Bw):
    ref = hinf_norm(ACL, Bw, Cz, rtol=1e-10)
    pk = norms0.peaks[name]
    assert _rel(pk.peak_gain, ref) < 1e-6
    # the reported frequency really carries the peak
    g = fr.frequency_response(A, B, D, K, 0.0, [pk.peak_omega], C=C, s=S)
    H = {**{k: abs(v[0]) for k, v in g.channels().items()},
         **{k: np.linalg.svd(v[0], compute_uv=False)[0] for k, v in g.blocks().items()}}
    assert H[name] == pytest.approx(pk.peak_gain, rel=1e-12)


def test_delay_free_floor_response_equals_python_control():
    ss = ClosedLoop(P, K, 0.0).statespace()
    w = np.array([0.3, 1.0, 1.8, 5.0, 30.0])
    ref = np.stack([ss(1j * x) for x in w])  # (m, n_out, N)
    got = fr.frequency_response(A, B, D, K, 0.0, w, C=C, s=S, outputs=["floors"])
    np.testing.assert_allclose(got.groups["floors"], ref, rtol=1e-10)


@pytest.mark.parametrize("tau", [0.0, 0.03])
def test_acceleration_from_the_state_derivative_equals_minus_w2_displacement(tau):
    w = np.geomspace(0.05, 200.0, 50)
    r = fr.frequency_response(A, B, D, K, tau, w, C=C, s=S)
    ref = -(w**2)[:, None, None] * r.groups["floors"]
    np.testing.assert_allclose(r.groups["accel"], ref, rtol=1e-9,
                               atol=1e-12 * np.abs(ref).max())


def test_no_finer_grid_point_exceeds_the_reported_peak(norms03):
    # 10x finer global grid plus a very fine one around each peak
    for name in ("floors[0]<-f1", "floors<-f", "control<-f2"):
        pk = norms03.peaks[name]
        w = np.concatenate([np.geomspace(*norms03.band, 40000),
                            np.linspace(0.95 * pk.peak_omega, 1.05 * pk.peak_omega, 20001)])
        r = fr.frequency_response(A, B, D, K, 0.03, w, C=C, s=S, outputs=["floors", "control"])
        if "<-f" == name[-3:]:
            g = np.linalg.svd(r.blocks()[name], compute_uv=False)[:, 0]
        else:
            g = np.abs(r.channels()[name])
        assert g.max() <= pk.peak_gain * (1 + 1e-6), name
        assert g.max() >= pk.peak_gain * (1 - 1e-3)  # and the peak is not inflated


def test_refinement_recovers_the_peak_from_a_coarse_sweep():
    # 64 sweep points, no hints: the Brent refinement, not the grid, must find the peak
    def ev(w):
        return fr.frequency_response(A, B, D, K, 0.03, w, C=C, s=S, outputs=["floors"])

    band = (0.01, 1000.0)
    nrm = fr.peak_gains(ev, band=band, stable=True, tau=0.03, points=64)
    pk = nrm.peaks["floors[0]<-f1"]
    w = np.linspace(0.8 * pk.peak_omega, 1.25 * pk.peak_omega, 40001)
    g = np.abs(ev(w).channels()["floors[0]<-f1"])
    assert g.max() <= pk.peak_gain * (1 + 1e-6)
    assert g.max() >= pk.peak_gain * (1 - 1e-9)


def _steady_amplitudes(run_floors, run_u, t, w, periods=5):
    T = 2 * np.pi / w
    m = t >= t[-1] - periods * T
    half = lambda y: (y[m].max() - y[m].min()) / 2  # noqa: E731
    return half(run_floors), half(run_u)


@pytest.mark.parametrize("tau", [0.03, 0.04])
def test_peak_gain_at_a_delay_matches_a_time_domain_run(tau):
    assert -spectral_abscissa(A, B, K, tau) >= 0.05
    nrm = fr.hinf_norms(A, B, D, K, tau, C=C, s=S, outputs=["floors"], points=2000)
    pk = nrm.peaks["floors[0]<-f1"]
    w = pk.peak_omega
    dur = 40.0 + 5 * 2 * np.pi / w
    r = simulate(A, B, D, K, tau, duration=dur, force=f"harmonic:1.0:{w!r}:1", dt=1e-3)
    y = r.x @ C[0]
    amp_y, amp_u = _steady_amplitudes(y, r.u, r.t, w)
    assert amp_y == pytest.approx(pk.peak_gain, rel=0.01)
    h = fr.frequency_response(A, B, D, K, tau, [w], C=C, s=S)
    assert amp_u == pytest.approx(abs(h.channels()["control<-f1"][0]), rel=0.01)
    # accelerations: second derivative of the recorded floor displacement
    T = 2 * np.pi / w
    acc = np.gradient(np.gradient(y, r.t), r.t)
    m = r.t >= r.t[-1] - 5 * T
    amp_a = (acc[m].max() - acc[m].min()) / 2
    assert amp_a == pytest.approx(abs(h.channels()["accel[0]<-f1"][0]), rel=0.01)
    # a channel where the delay's phase matters: the control force's peak under mode 2
    pk2 = fr.hinf_norms(A, B, D, K, tau, C=C, s=S, outputs=["control"],
                        points=2000).peaks["control<-f2"]
    w2 = pk2.peak_omega
    assert w2 > 5.0
    r2 = simulate(A, B, D, K, tau, duration=30.0 + 5 * 2 * np.pi / w2,
                  force=f"harmonic:1.0:{w2!r}:2", dt=1e-3)
    _, amp_u2 = _steady_amplitudes(r2.x[:, 0], r2.u, r2.t, w2)
    assert amp_u2 == pytest.approx(pk2.peak_gain, rel=0.01)


def test_unstable_delay_gives_no_norm():
    nrm = fr.hinf_norms(A, B, D, K, 0.06, C=C, s=S, points=200)
    assert nrm.stable is False
    assert all(v.peak_gain is None and v.peak_omega is None for v in nrm.peaks.values())
    assert set(nrm.to_dataframe()["channel"]) == set(nrm.peaks)


def _lowpass_law(a=150.0):
    # u_c = xc, xc' = -a xc + a K x: the SFC gain through a first-order actuator filter
    return ControllerLaw(name="LP-SFC", measures=tuple(f"x{i}" for i in range(6)),
                         Cy=np.eye(6), Ac=np.array([[-a]]), Bc=(a * K)[None, :],
                         Cc=np.array([1.0]), Dc=np.zeros(6))


def test_dynamic_law_delay_free_norm_and_time_domain():
    law = _lowpass_law()
    loop0 = ClosedLoop(P, law, 0.0)
    Aa, Ba, Da, Ka = fr.augmented_loop(A, B, D, law.Cy, law.Ac, law.Bc, law.Cc, law.Dc)
    Cp = np.hstack([C, np.zeros((C.shape[0], 1))])
    ref = hinf_norm(Aa + np.outer(Ba, Ka), Da[:, [0]], Cp[[0]], rtol=1e-10)
    n0 = loop0.hinf_norm(outputs=["floors"])
    assert _rel(n0.peaks["floors[0]<-f1"].peak_gain, ref) < 1e-6
    tau = 0.02
    loop = ClosedLoop(P, law, tau)
    pk = loop.hinf_norm(outputs=["floors"], points=2000).peaks["floors[0]<-f1"]
    w = pk.peak_omega
    res = loop.simulate(40.0 + 10 * np.pi / w, force=f"harmonic:1.0:{w!r}:1", dt=1e-3)
    amp_y, _ = _steady_amplitudes(res.floors[:, 0], res.u, res.t, w)
    assert amp_y == pytest.approx(pk.peak_gain, rel=0.01)


def test_predictor_transfer_matches_a_time_domain_run_with_mismatch():
    pred = PredictorController(K, 0.1, A, B)
    loop = ClosedLoop(P, pred, 0.08)  # true delay shorter than the assumed one
    w = 1.2
    h = loop.frequency_response([w], outputs=["floors", "control"], inputs=[1])
    res = loop.simulate(40.0 + 10 * np.pi / w, force=f"harmonic:1.0:{w!r}:1", dt=1e-3)
    amp_y, amp_u = _steady_amplitudes(res.floors[:, 0], res.u, res.t, w)
    assert amp_y == pytest.approx(abs(h.channels()["floors[0]<-f1"][0]), rel=0.01)
    assert amp_u == pytest.approx(abs(h.channels()["control<-f1"][0]), rel=0.01)
    # the transfer's characteristic function is the library's (P2): det(sI - A - B e^{-s tau}
    # k(s)) F(s) = Delta(s; tau), with F = K e^{A h} / k (first entry)
    row = fr.predictor_gain_row(A, B, K, 0.1)
    Kp = K @ expm(0.1 * A)
    for x in (0.7, 1.9, 12.0):
        k = row(x)
        F = Kp[0] / k[0]
        det = np.linalg.det(1j * x * np.eye(6) - A - np.exp(-0.08j * x) * np.outer(B, k))
        ref = predictor_characteristic(A, B, K, 0.1, 0.08, 1j * x)
        assert det * F == pytest.approx(complex(ref), rel=1e-9)


def test_switching_law_is_refused():
    law = ControllerLaw(name="ISMC", measures=tuple(f"x{i}" for i in range(6)), Cy=np.eye(6),
                        Ac=np.zeros((0, 0)), Bc=np.zeros((0, 6)), Cc=np.zeros(0), Dc=K,
                        switch_gain=100.0, switch_y=np.ones(6), boundary=0.1)
    with pytest.raises(ValueError, match="no frequency response"):
        ClosedLoop(P, law, 0.01).frequency_response([1.0])
    with pytest.raises(ValueError, match="no frequency response"):
        ClosedLoop(P, law, 0.01).hinf_norm()


def test_loop_transfer_and_dataframe():
    w = np.array([0.5, 2.0, 29.96032993056064])
    L = fr.loop_transfer(A, B, K, w)
    ref = [K @ np.linalg.solve(1j * x * np.eye(6) - A, B) for x in w]
    np.testing.assert_allclose(L, ref, rtol=1e-12)
    assert abs(L[2]) == pytest.approx(1.0, abs=1e-9)  # margin's gain crossover
    r = ClosedLoop(P, K, 0.01).frequency_response(w, outputs=["stroke"], inputs=[2])
    df = r.to_dataframe()
    assert list(df.columns) == ["omega_rad_s", "channel", "output", "input", "re", "im",
                                "gain", "phase_rad"]
    assert set(df["channel"]) == {"stroke<-f2"}  # the force component keeps its number
    with pytest.raises(ValueError, match="outputs"):
        fr.frequency_response(A, B, D, K, 0.0, w, C=C, s=S, outputs=["bogus"])
    with pytest.raises(ValueError, match="omega"):
        fr.frequency_response(A, B, D, K, 0.0, [-1.0], C=C, s=S)


def test_uncontrolled_norm_does_not_depend_on_the_delay():
    # K = 0: the FRF is the open structure's whatever tau; the sweep at a long delay (where
    # a hint equal to a pole up to rounding once gave a zero-width refinement bracket) must
    # report the same peak as at tau = 0, and no finer grid point may exceed it
    Z = np.zeros(6)
    n0 = fr.hinf_norms(A, B, D, Z, 0.0, C=C, s=S, outputs=["floors"], points=500)
    n1 = fr.hinf_norms(A, B, D, Z, 100.0, C=C, s=S, outputs=["floors"], points=500)
    for k in n0.peaks:
        assert n1.peaks[k].peak_gain == pytest.approx(n0.peaks[k].peak_gain, rel=1e-9)
    pk = n1.peaks["floors<-f"]
    w = np.linspace(0.99 * pk.peak_omega, 1.01 * pk.peak_omega, 20001)
    g = np.linalg.svd(fr.frequency_response(A, B, D, Z, 100.0, w, C=C, s=S,
                                            outputs=["floors"]).blocks()["floors<-f"],
                      compute_uv=False)[:, 0]
    assert g.max() <= pk.peak_gain * (1 + 1e-6)
    # hints equal to the poles up to rounding (as collocated roots are): still refined
    poles = [abs(z.imag) for z in np.linalg.eigvals(A)]

    def ev(x):
        return fr.frequency_response(A, B, D, Z, 0.0, x, C=C, s=S, outputs=["floors"])

    n2 = fr.peak_gains(ev, band=n0.band, stable=True, tau=0.0, points=500,
                       hints=poles + [p * (1 + 4e-16) for p in poles])
    assert n2.peaks["floors<-f"].peak_gain >= g.max() * (1 - 1e-9)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 5.0), st.sampled_from(["floors[0]<-f1", "floors[0]<-f2",
                                                 "control<-f1", "control<-f2"]))
def test_no_frequency_exceeds_the_peak(norms03, w, name):
    r = fr.frequency_response(A, B, D, K, 0.03, [w], C=C, s=S, outputs=["floors", "control"])
    assert abs(r.channels()[name][0]) <= norms03.peaks[name].peak_gain * (1 + 1e-9)
