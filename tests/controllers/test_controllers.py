"""Controller library: protocol, compiled simulation, designs and their certificates."""

import json

import numpy as np
import pytest

from jacketctl.analysis.margin import spectral_abscissa
from jacketctl.controllers import (
    ActuatorLimits,
    ControllerLaw,
    ControlMetrics,
    controller_delay_analysis,
    measure_controller,
    simulate_controller,
    simulate_controller_batch,
    state_feedback,
)
from jacketctl.controllers.linear import (
    bare_matrices,
    bryson_weights,
    design_hinf_sf,
    design_lqr,
    hinf_norm,
    passive,
    performance_output,
)
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate, simulate_batch

PAPER_SFC = np.array([-12218.0, 1066.0, 44527.0, 1782.0, -4894.0, -11949.0])


@pytest.fixture(scope="module")
def preset():
    return get_preset("paper-calibrated")


@pytest.fixture(scope="module")
def plant(preset):
    return preset.platform.matrices()


@pytest.fixture(scope="module")
def wave(preset):
    return preset.wave_force()


@pytest.fixture(scope="module")
def hinf(preset, plant):
    A, B, D = plant
    return design_hinf_sf(A, B, D, performance_output(preset.platform))


@pytest.fixture(scope="module")
def dofc(preset):
    from jacketctl.controllers.dofc import design_dofc

    return design_dofc(preset.platform)


@pytest.fixture(scope="module")
def rho(plant, wave, hinf):
    from jacketctl.controllers.sliding import matched_force_peak

    A, B, D = plant
    r = simulate_controller(A, B, D, hinf.controller, 0.0, duration=60.0, force=wave)
    return 1.2 * matched_force_peak(B, D, r.result.f[r.t >= 30.0])


# ------------------------------------------------------------------ protocol / kernel
@pytest.mark.parametrize("tau", [0.0, 0.001, 0.02, 0.0417])
def test_state_feedback_as_controller_is_bit_identical(plant, wave, tau):
    A, B, D = plant
    x0 = np.array([50.0, 0.0, 1.0, 0.0, 0.1, 0.0])
    ref = simulate(A, B, D, PAPER_SFC, tau, duration=10.0, force=wave, x0=x0)
    run = simulate_controller(A, B, D, state_feedback(PAPER_SFC), tau, duration=10.0,
                              force=wave, x0=x0)
    assert np.array_equal(run.x, ref.x) and np.array_equal(run.u, ref.u)
    assert np.array_equal(run.t, ref.t)


def test_batch_matches_serial(plant, wave):
    A, B, D = plant
    law = state_feedback(PAPER_SFC)
    cases = [(law, t) for t in (0.0, 0.01, 0.03)]
    runs = simulate_controller_batch(A, B, D, cases, duration=5.0, force=wave)
    refs = simulate_batch(A, B, D, [(PAPER_SFC, t) for t in (0.0, 0.01, 0.03)], duration=5.0,
                          force=wave)
    for r, q in zip(runs, refs, strict=True):
        assert np.array_equal(r.x, q.x)


def test_dynamic_controller_matches_reference_ode(preset, plant, dofc):
    """The augmented kernel run equals an independent solve_ivp of plant + controller."""
    from scipy.integrate import solve_ivp

    A, B, D = plant
    law = dofc.controller
    x0 = np.array([100.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    run = simulate_controller(A, B, D, law, 0.0, duration=5.0, x0=x0)

    def rhs(t, X):
        x, xc = X[:6], X[6:]
        y = law.Cy @ x
        return np.concatenate([A @ x + B * law.output(xc, y), law.derivative(xc, y)])

    sol = solve_ivp(rhs, (0, 5.0), np.concatenate([x0, law.reset(x0)]), rtol=1e-11,
                    atol=1e-9, t_eval=run.t[::200], method="DOP853")
    err = np.max(np.abs(sol.y[:6].T - run.x[::200])) / np.max(np.abs(run.x))
    assert err < 1e-6


def test_controller_law_validation():
    with pytest.raises(ValueError, match="measures"):
        ControllerLaw(name="x", measures=("a",), Cy=np.eye(2), Ac=np.zeros((0, 0)),
                      Bc=np.zeros((0, 2)), Cc=np.zeros(0), Dc=np.zeros(2))
    with pytest.raises(ValueError, match="boundary"):
        ControllerLaw(name="x", measures=("a", "b"), Cy=np.eye(2), Ac=np.zeros((0, 0)),
                      Bc=np.zeros((0, 2)), Cc=np.zeros(0), Dc=np.zeros(2), boundary=0.0)


# ------------------------------------------------------------------ designs
def test_passive_and_bare(preset, plant):
    A, B, D = plant
    Ab, Bb, Db = bare_matrices(preset.platform)
    assert np.all(Ab[[1, 3]][:, 4:] == 0)  # the structure no longer sees the TMD
    # structural rows are the bare modes: -w^2, -2 xi w
    assert Ab[1, 0] == pytest.approx(-preset.platform.w[0] ** 2)
    assert not np.any(Bb)
    law = passive()
    assert law.is_linear and not np.any(law.Dc)


def test_lqr_stabilises_and_solves_riccati(preset, plant):
    A, B, D = plant
    Q, R = bryson_weights(preset.platform)
    law = design_lqr(A, B, Q, R)
    P = law.info["P"]
    K = law.Dc
    res = A.T @ P + P @ A - np.outer(P @ B, B @ P) / R + Q
    assert np.max(np.abs(res)) < 1e-8 * np.max(np.abs(Q)) * 1e3
    assert np.max(np.linalg.eigvals(A + np.outer(B, K)).real) < 0


def test_hinf_sf_certificate_and_independent_norm(plant, hinf):
    import control

    A, B, D = plant
    assert hinf.certified
    Acl = A + np.outer(B, hinf.gain)
    Cz = np.vstack([hinf.Cz, hinf.du * hinf.gain[None, :]])
    # python-control's own evaluation of the closed loop on a fine grid (linfnorm needs
    # slycot, not installed): a lower bound that must come within 1e-3 of the bisection.
    sys = control.ss(Acl, D, Cz, np.zeros((Cz.shape[0], D.shape[1])))
    w = np.unique(np.concatenate([np.logspace(-2, 3, 4000),
                                  *[abs(p.imag) * (1 + np.linspace(-0.02, 0.02, 801))
                                    for p in np.linalg.eigvals(Acl)]]))
    resp = sys(1j * w)  # (nz, nw, len(w))
    ref = max(np.linalg.svd(resp[:, :, k], compute_uv=False)[0] for k in range(w.size))
    assert ref <= hinf.hinf * (1 + 1e-9)
    assert ref == pytest.approx(hinf.hinf, rel=1e-3)
    assert hinf.hinf <= hinf.gamma * (1 + 1e-6)
    assert hinf_norm(Acl, D, Cz) == pytest.approx(hinf.hinf, rel=1e-6)


def test_dofc_certificate_and_displacements_only(plant, dofc):
    A, B, D = plant
    assert dofc.certified, dofc.checks
    for k in ("synthesis_lmi_ok", "closed_loop_brl_ok", "hurwitz", "hinf_le_gamma"):
        assert dofc.checks[k]
    law = dofc.controller
    assert not np.any(law.Cy[:, 1::2])  # no velocity is measured
    assert all("displacement" in m or "stroke" in m for m in law.measures)
    # closed loop stable (numpy, independent of the checks above)
    assert np.max(np.linalg.eigvals(law.closed_loop(A, B)).real) < 0


def test_dofc_exact_margin_agrees_with_spectral_roots(plant, dofc):
    A, B, D = plant
    law = dofc.controller
    dm = controller_delay_analysis(A, B, law).delay_margin
    assert dm is not None and dm > 0
    Aa, Ba, _, Ka, _ = law.augmented(A, B, D)
    assert spectral_abscissa(Aa, Ba, Ka, 0.98 * dm) < 0
    assert spectral_abscissa(Aa, Ba, Ka, 1.02 * dm) > 0


def test_ismc_sigma_stays_in_boundary_layer(preset, plant, wave, rho):
    from jacketctl.controllers.sliding import design_ismc

    A, B, D = plant
    d = design_ismc(preset.platform, rho=rho)
    assert d.nominal.certified
    assert d.G @ B == pytest.approx(1.0)
    run = simulate_controller(A, B, D, d.controller, 0.0, duration=60.0, force=wave)
    assert not run.diverged
    assert run.sigma[0] == 0.0  # reset: sigma(0) = 0
    assert np.max(np.abs(run.sigma)) < d.phi
    m = measure_controller(run, preset.platform.output_matrix(), preset.platform.stroke_vector())
    assert m.sigma_peak < d.phi


def test_nlc_lyapunov_and_stability(preset, plant, rho):
    from jacketctl.controllers.lyapunov import design_nlc

    A, B, D = plant
    law = design_nlc(preset.platform, rho=rho)
    P0 = law.info["P0"]
    assert np.min(np.linalg.eigvalsh(P0)) > 0
    assert not law.is_linear
    # damping injection: the linear part alone and the law inside the layer are stable
    for K in (law.Dc, law.linearised().Dc):
        assert np.max(np.linalg.eigvals(A + np.outer(B, K)).real) < 0
    with pytest.raises(ValueError, match="not a linear law"):
        controller_delay_analysis(A, B, law)


# ------------------------------------------------------------------ actuator limits
def test_force_saturation_and_rate_limit(preset, plant, wave):
    A, B, D = plant
    P = preset.platform
    law = state_feedback(PAPER_SFC)
    lim = ActuatorLimits(force_max=2e4, rate_max=5e4, stroke_max=10.0)
    run = simulate_controller(A, B, D, law, 0.02, duration=40.0, force=wave, limits=lim)
    assert not run.diverged
    assert np.max(np.abs(run.u)) <= 2e4 * (1 + 1e-12)
    du = run.result.dx_left[:, -1]  # the actuator state's rate
    assert np.max(np.abs(du)) <= 5e4 * (1 + 1e-12)
    m = measure_controller(run, P.output_matrix(), P.stroke_vector(), (20.0, 40.0))
    assert m.rate_limited_fraction > 0 and m.saturated_fraction is not None
    assert m.stroke_limit_hit is True  # the paper's TMD strokes are tens of metres
    assert m.control_range <= 4e4 * (1 + 1e-12)
    with pytest.raises(ValueError, match="force_max"):
        ActuatorLimits(force_max=-1.0)


def test_saturation_only_at_tau_zero(plant, wave):
    A, B, D = plant
    run = simulate_controller(A, B, D, state_feedback(PAPER_SFC), 0.0, duration=20.0,
                              force=wave, limits=ActuatorLimits(force_max=1e4))
    assert np.max(np.abs(run.u)) == pytest.approx(1e4)


# ------------------------------------------------------------------ compare CLI
def test_compare_cli_json(tmp_path, capsys):
    from jacketctl.cli import main
    from jacketctl.studies.compare import ROW_KEYS

    code = main(["compare", "--tau", "0,0.06", "--duration", "30", "--out", str(tmp_path),
                 "--no-figures", "--json"])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert res["schema"] == 1 and "version" in res
    names = {r["controller"] for r in res["rows"]}
    assert {"passive", "bare", "SFC (published)", "LQR", "Hinf-SF", "DOFC", "ISMC",
            "NLC"} <= names
    for r in res["rows"]:
        for k in ROW_KEYS:
            assert k in r
        assert len(r["floors_pp_m"]) == 3
        if not r["diverged"]:  # absolute floor accelerations, m/s^2 and g, every law
            assert len(r["floors_accel_peak_m_s2"]) == 3
            np.testing.assert_allclose(r["floors_accel_peak_g"],
                                       np.array(r["floors_accel_peak_m_s2"]) / 9.80665)
            np.testing.assert_allclose(r["floors_accel_rms_g"],
                                       np.array(r["floors_accel_rms_m_s2"]) / 9.80665)
            assert all(0 < q <= p for q, p in zip(r["floors_accel_rms_m_s2"],
                                                   r["floors_accel_peak_m_s2"], strict=True))
    sfc = [r for r in res["rows"] if r["controller"] == "SFC (published)"]
    assert sfc[0]["delay_margin_s"] == pytest.approx(0.0444, abs=1e-3)
    assert not sfc[0]["diverged"] and sfc[1]["floors_pp_m"][0] > 1.0  # 0.06 s > margin
    assert all(r["delay_margin_s"] is None for r in res["rows"]
               if r["controller"] in ("ISMC", "NLC", "passive"))
    for f in ("compare.json", "compare.csv", "compare.md"):
        assert (tmp_path / f).exists()
    assert main(["compare", "--tau", "-1", "--json"]) == 2


def test_control_metrics_frame_is_the_floor_measures():
    m = ControlMetrics(window=(0.0, 1.0), floors_pp=np.array([0.4, 0.1]), control_range=2.0,
                       stroke_range=0.3, stroke_peak=0.2, stroke_limit_hit=None,
                       saturated_fraction=0.5, rate_limited_fraction=None, sigma_peak=None)
    df = m.to_dataframe(["deck", "base"])
    assert list(df.columns) == ["floor", "peak_to_peak_m"]
    assert list(df["floor"]) == ["deck", "base"]
    assert np.array_equal(df["peak_to_peak_m"].to_numpy(), m.floors_pp)
    assert list(m.to_dataframe()["floor"]) == [1, 2]
    with pytest.raises(ValueError, match="floor_names"):
        m.to_dataframe(["deck"])


def test_limited_run_floor_accelerations(preset, plant, wave):
    # The floor accelerations of a saturated, rate-limited run contain the *applied* force:
    # a = Cv (A x + B u_applied + D f) at the mesh points from the stored x, u and f (not
    # from x'); the measured peak is at least the mesh peak and barely above it.
    A, B, D = plant
    P = preset.platform
    C = P.output_matrix()
    Cv = np.zeros_like(C)
    Cv[:, 1 : 2 * P.n_modes : 2] = C[:, 0 : 2 * P.n_modes : 2]
    lim = ActuatorLimits(force_max=2e4, rate_max=5e4)
    run = simulate_controller(A, B, D, state_feedback(PAPER_SFC), 0.02, duration=30.0,
                              force=wave, limits=lim)
    win = (10.0, 30.0)
    m = measure_controller(run, C, P.stroke_vector(), win)
    r = run.result
    n = A.shape[0]
    sel = (r.t >= win[0]) & (r.t <= win[1])
    a_mesh = (r.x[sel, :n] @ A.T + np.outer(r.u[sel], B) + r.f[sel] @ D.T) @ Cv.T
    peak_mesh = np.max(np.abs(a_mesh), axis=0)
    assert m.floors_accel_peak.shape == (C.shape[0],)
    assert np.all(m.floors_accel_peak >= peak_mesh * (1 - 1e-12))
    assert np.all(m.floors_accel_peak <= peak_mesh * (1 + 1e-3))
    rms_mesh = np.sqrt(np.trapezoid(a_mesh ** 2, r.t[sel], axis=0) / (win[1] - win[0]))
    np.testing.assert_allclose(m.floors_accel_rms, rms_mesh, rtol=1e-3)
    np.testing.assert_allclose(m.floors_accel_peak_g, m.floors_accel_peak / 9.80665)
    df = m.to_dataframe()
    assert list(df.columns) == ["floor", "peak_to_peak_m", "accel_peak_m_s2", "accel_peak_g",
                                "accel_rms_m_s2", "accel_rms_g"]
