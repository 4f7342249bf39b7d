"""The frequency study with two actuators (the 4-mode, 2-TMD test preset): the FRF has one
``control[i]`` / ``stroke[i]`` output per actuator and equals the simulated steady-state
harmonic response (an independent check: the time-domain kernel); the characteristic loci
cross the unit circle at the exact margin's crossover, where the common delay that brings
the locus to +1 is the delay margin."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jacketctl.analysis.margin import delay_analysis
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.studies import frequency_study as fs
from jacketctl.synthesis.sfc import design_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


@pytest.fixture(scope="module")
def loop():
    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    K = design_sfc(A, B, D, 0.8).gain
    return P, A, B, D, K


def _loop_eigs(A, B, K, w):
    """eig K (j w I - A)^-1 B by an explicit inverse (not the library's loop_transfer)."""
    L = K @ np.linalg.inv(1j * w * np.eye(A.shape[0]) - A) @ B
    return np.linalg.eigvals(L)


def test_loci_cross_the_unit_circle_at_the_margin(loop):
    P, A, B, D, K = loop
    res = delay_analysis(A, B, K, tau_max=0.1)
    assert res.delay_margin is not None and res.crossover is not None
    lam = _loop_eigs(A, B, K, res.crossover)
    i = int(np.argmin(np.abs(np.abs(lam) - 1.0)))
    assert abs(lam[i]) == pytest.approx(1.0, abs=1e-9)  # a locus on the unit circle
    # ... where the common delay tau = arg(lambda) / w brings e^{-j w tau} lambda to +1
    tau = np.mod(np.angle(lam[i]), 2 * np.pi) / res.crossover
    assert tau == pytest.approx(res.delay_margin, rel=1e-9)
    cr = fs.loci_crossings(P, K, res)
    assert [c["omega_rad_s"] for c in cr] == list(res.crossing_frequencies)
    assert all(c["modulus"] == pytest.approx(1.0, abs=1e-9) for c in cr)
    assert min(c["tau_s"] for c in cr) == pytest.approx(res.delay_margin, rel=1e-9)


def test_loci_figure_marks_the_crossings_on_the_loci(loop):
    P, A, B, D, K = loop
    res = delay_analysis(A, B, K, tau_max=0.1)
    fig = fs.loop_loci_figure(P, K, (0.1, 200.0), analysis=res)
    ax, ax2 = fig.axes
    marks = [ln for ln in ax.lines if ln.get_label() == "exact gain crossings"]
    assert len(marks) == 1
    z = marks[0].get_xdata() + 1j * marks[0].get_ydata()
    assert z.size == len(res.crossing_frequencies)
    np.testing.assert_allclose(np.abs(z), 1.0, atol=1e-9)
    for zc, w in zip(z, res.crossing_frequencies, strict=True):  # each is an eigenvalue
        assert np.min(np.abs(_loop_eigs(A, B, K, w) - zc)) < 1e-9
    # two branches, each drawn against the unit circle
    branches = [ln for ln in ax.lines if ln.get_label().startswith("lambda_")]
    assert len(branches) == 2
    loci = fs.characteristic_loci(P, K, [1.0, 5.0])
    np.testing.assert_allclose(np.sort_complex(loci[1]), np.sort_complex(_loop_eigs(A, B, K, 5.0)),
                               rtol=1e-10)


def test_frf_equals_the_simulated_steady_state(loop):
    """Harmonic f1 = sin(w t): the kernel's steady state (fitted over the last periods of a
    run whose transient has decayed) has the FRF's complex amplitude in every output."""
    P, A, B, D, K = loop
    tau, w = 0.01, 1.818
    r = fs.delay_response(P, K, tau, [w], outputs=("floors", "control", "stroke"),
                          band=(0.1, 200.0), points=64)
    assert r.stability.stable and r.frf is not None
    ch = r.frf.channels()
    assert {"control[0]<-f1", "control[1]<-f1", "stroke[0]<-f1", "stroke[1]<-f1"} <= set(ch)
    sim = simulate(A, B, D, K, tau, duration=70.0, force=f"harmonic:1.0:{w!r}:1", dt=2e-3)
    assert not sim.diverged
    t = sim.t
    keep = t >= t[-1] - 4 * 2 * np.pi / w
    X = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])

    def amplitude(y):
        (a, b), *_ = np.linalg.lstsq(X, y[keep], rcond=None)
        return a + 1j * b  # y = |H| sin(w t + arg H)

    S = P.stroke_matrix()
    C = P.output_matrix()
    for i in range(2):
        assert amplitude(sim.u[:, i]) == pytest.approx(ch[f"control[{i}]<-f1"], rel=1e-5)
        assert amplitude(sim.x @ S[i]) == pytest.approx(ch[f"stroke[{i}]<-f1"], rel=1e-5)
    assert amplitude(sim.x @ C[1]) == pytest.approx(ch["floors[1]<-f1"], rel=1e-5)
    # the two actuators' forces differ (a swap would be seen)
    assert abs(ch["control[0]<-f1"] - ch["control[1]<-f1"]) > 0.1 * abs(ch["control[0]<-f1"])


def test_study_objects_for_two_actuators(loop):
    """(The figures and tables with ``out``: tests/cli/test_cli_mimo_commands.py.)"""
    P, A, B, D, K = loop
    objs = fs.frequency_study(P, K, [0.0, 0.01], outputs=("control", "stroke"), points=64,
                              frf_points=20, inline_frf=True)
    assert len(objs) == 2
    o = objs[0]
    assert o["actuators"] == 2 and np.shape(o["gain"]) == (2, 12)
    assert {"control[0]<-f1", "control[1]<-f1", "stroke[1]<-f4", "control<-f"} <= set(o["hinf"])
    res = delay_analysis(A, B, K, tau_max=0.02)
    assert o["loop"]["delay_margin_s"] == res.delay_margin
    assert len(o["loop"]["crossings"]) == len(res.crossing_frequencies)
    assert {"control[0]<-f2", "control[1]<-f2"} <= set(o["frf"]["channels"])


def test_refusals_for_two_actuators(loop):
    P, A, B, D, K = loop
    with pytest.raises(ValueError, match="eta: expected a RaoInput"):
        fs.frequency_study(P, K, [0.0], eta=object())
    with pytest.raises(ValueError, match="loop_loci_figure"):
        fs.loop_bode_figure(P, K, [0.0], (0.1, 10.0))
    with pytest.raises(ValueError, match="2 x 12 gain matrix"):
        fs.frequency_study(P, K[0], [0.0])


# ------------------------------------------------- the wave-elevation input (RAO), m = 2
def _split(preset):
    """(P1, Ps): the preset's TMD 1 alone, and split into two identical half TMDs (half mass,
    stiffness and damping: the same wT, xiT) at the same attachment."""
    from jacketctl.model.platform import Platform, Tmd

    P2 = preset.platform
    t1 = P2.tmds[0]
    kw = {"floors": P2.floors, "floor_names": P2.floor_names}
    half = Tmd(t1.phi, t1.wT, t1.xiT, t1.mT / 2, t1.KT / 2, t1.CT / 2)
    return (Platform.from_tmds(P2.w, P2.xi, [t1], **kw),
            Platform.from_tmds(P2.w, P2.xi, [half, half], **kw))


def _split_gain(K1, N):
    """Each half actuator u_i = K1 x / 2 with zT the mean of the halves' displacements:
    identical motion of the halves is then the single TMD's (u1 + u2 = K1 x)."""
    Ks = np.zeros((2, 2 * N + 4))
    for i in range(2):
        Ks[i, :2 * N] = K1[:2 * N] / 2
        Ks[i, 2 * N:2 * N + 2] = K1[2 * N:] / 4
        Ks[i, 2 * N + 2:] = K1[2 * N:] / 4
    return Ks


@pytest.fixture(scope="module")
def split():
    pre = get_preset(PRESET)
    P1, Ps = _split(pre)
    A1, B1, D1 = P1.matrices()
    K1 = design_sfc(A1, B1, D1, 0.8).gain
    return pre, P1, Ps, K1, _split_gain(K1, P1.n_modes)


@pytest.mark.parametrize("sea", [None, "jonswap:hs=2:tp=8"])
def test_eta_rao_of_a_split_tmd_is_the_single_tmds(split, sea):
    """Two identical half TMDs sharing the gain in halves respond as the one TMD: the same
    floor and acceleration RAOs, each stroke the one TMD's, each force half its force --
    small-amplitude and sea-state (Borgman) linearisations alike."""
    pre, P1, Ps, K1, Ks = split
    w = np.array([0.5, 1.1, 1.818, 3.7, 10.0, 31.0])
    tau = 0.01
    kw = {"forces": [], "band": (0.1, 200.0), "points": 64}
    r1 = fs.delay_response(P1, K1, tau, w, eta=fs.rao_input(pre, P1, sea=sea), **kw)
    rs = fs.delay_response(Ps, Ks, tau, w, eta=fs.rao_input(pre, Ps, sea=sea), **kw)
    assert r1.stability.stable and rs.stability.stable and rs.rao_stable is True
    assert rs.rao_label == r1.rao_label
    c1, cs = r1.frf.channels(), rs.frf.channels()
    for k in ("floors[0]<-eta", "floors[1]<-eta", "accel[0]<-eta", "accel[1]<-eta"):
        np.testing.assert_allclose(cs[k], c1[k], rtol=1e-7)
    for i in range(2):
        np.testing.assert_allclose(cs[f"stroke[{i}]<-eta"], c1["stroke<-eta"], rtol=1e-7)
        np.testing.assert_allclose(cs[f"control[{i}]<-eta"], c1["control<-eta"] / 2,
                                   rtol=1e-7)
    p1, ps = r1.peaks, rs.peaks
    for k, k1, f in (("control[1]<-eta", "control<-eta", 0.5), ("stroke[0]<-eta", "stroke<-eta", 1),
                     ("floors<-eta", "floors<-eta", 1)):
        assert ps[k].peak_gain == pytest.approx(f * p1[k1].peak_gain, rel=1e-6), k


def test_eta_rao_of_two_different_actuators_by_explicit_inverse(loop):
    """The 2-TMD platform's own gain (two different actuators): control[i] / stroke[i] /
    floors RAOs equal [K_i e^{-jw tau}; S_i; C] (jwI - A_eq - B K e^{-jw tau})^-1 D G(w) by
    an explicit inverse (not the library's frequency_response)."""
    from jacketctl.controllers.loop import ClosedLoop

    P, A, B, D, K = loop
    pre = get_preset(PRESET)
    tau = 0.01
    w = np.array([0.7, 1.818, 4.0, 11.0])
    rao = fs.rao_input(pre, P)
    r = fs.delay_response(P, K, tau, w, forces=[], eta=rao, band=(0.1, 200.0), points=64)
    ch = r.frf.channels()
    el = ClosedLoop(P, K, tau).elevation_input(None, rao.base)
    cols = el.columns(w)
    S, C = P.stroke_matrix(), P.output_matrix()
    for j, wj in enumerate(w):
        e = np.exp(-1j * wj * tau)
        X = np.linalg.inv(1j * wj * np.eye(A.shape[0]) - el.A_eq - e * B @ K) @ cols[j, :, 0]
        for i in range(2):
            assert ch[f"control[{i}]<-eta"][j] == pytest.approx(e * K[i] @ X, rel=1e-9)
            assert ch[f"stroke[{i}]<-eta"][j] == pytest.approx(S[i] @ X, rel=1e-9)
        assert ch["floors[1]<-eta"][j] == pytest.approx(C[1] @ X, rel=1e-9)
    # the two actuators differ (a swap, or one actuator's RAO for both, would be seen)
    assert np.all(np.abs(ch["control[0]<-eta"] - ch["control[1]<-eta"])
                  > 0.1 * np.abs(ch["control[0]<-eta"]))
    assert np.all(np.abs(ch["stroke[0]<-eta"] - ch["stroke[1]<-eta"])
                  > 0.1 * np.abs(ch["stroke[0]<-eta"]))


def test_eta_in_the_study_objects(loop):
    P, A, B, D, K = loop
    objs = fs.frequency_study(P, K, [0.0, 0.01], outputs=("control", "stroke"), forces=[1],
                              eta=fs.rao_input(get_preset(PRESET), P), points=64,
                              frf_points=8, inline_frf=True)
    for o in objs:
        assert o["inputs"] == ["f1", "eta"] and o["actuators"] == 2
        assert {"control[0]<-eta", "control[1]<-eta", "stroke[1]<-eta", "control<-eta"} \
            <= set(o["hinf"])
        assert o["rao_linearisation"] == "small-amplitude" and o["rao_stable"] is True
        assert {"control[1]<-eta", "stroke[0]<-eta"} <= set(o["frf"]["channels"])
