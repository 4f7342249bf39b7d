"""The object layer (jacketctl.controllers.loop): ClosedLoop, LoopResult, design.loop.

The oracles are the library's functions: every method must give what the function it
wraps gives for the same arguments (bit for bit where the function is deterministic).
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jacketctl
from jacketctl import ClosedLoop, LoopResult
from jacketctl.analysis.margin import (
    NotStabilisingError,
    characteristic_roots,
    delay_analysis_loop,
    delay_margin,
    loop_stability,
)
from jacketctl.controllers import (
    ActuatorLimits,
    ControllerLaw,
    PredictorController,
    simulate_controller,
    simulate_predictor,
)
from jacketctl.controllers.linear import bryson_weights, design_lqr
from jacketctl.controllers.loop import PandasMissingError
from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import ForceError, Harmonic, parse_force
from jacketctl.model.presets import PRESETS, force_from_spec, get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure

README = Path(__file__).resolve().parents[2] / "README.md"
PRESET = PRESETS["paper"]
PLAT = PRESET.platform
A, B, D = PLAT.matrices()
C, S = PLAT.output_matrix(), PLAT.stroke_vector()
K = parse_gain("paper-sfc", PLAT.n_states)
TAU = 0.02
FORCE = "harmonic:0.5:1.8:1"
X0 = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])


def _same_run(a, b) -> None:
    for k in ("t", "x", "u", "f", "dx_left", "dx_right"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert (a.tau, a.dt, a.diverged) == (b.tau, b.dt, b.diverged)


@pytest.fixture(scope="module")
def loop():
    return ClosedLoop(PLAT, K, TAU)


@pytest.fixture(scope="module")
def run(loop):
    return loop.simulate(30.0, force=FORCE, x0=X0)


# ------------------------------------------------------------------ static gain
def test_margin_roots_stability_are_the_functions(loop):
    assert loop.margin() == delay_margin(A, B, K)
    assert np.array_equal(loop.roots(), characteristic_roots(A, B, K, TAU))
    assert np.array_equal(loop.roots(3), characteristic_roots(A, B, K, TAU, n_roots=3))
    assert loop.stability() == loop_stability(A, B, K, TAU)
    assert loop.gain is not None and np.array_equal(loop.gain, K)


@settings(max_examples=8, deadline=None)
# Delays below ~1e-10 s are left out: characteristic_roots itself returns spurious roots
# there (collocation at |s| tau ~ N; e.g. +2.88 1/s at tau = 1e-12 s, NaN below 1e-308 s),
# a limitation of analysis.margin, not of the object layer.
@given(tau=st.just(0.0) | st.floats(1e-6, 0.1))
def test_roots_follow_the_delay(tau):
    lp = ClosedLoop(PLAT, K, 0.0).with_delay(tau)
    assert lp.tau == tau
    assert np.array_equal(lp.roots(2), characteristic_roots(A, B, K, tau, n_roots=2))
    assert lp.margin() == delay_margin(A, B, K)  # the margin does not depend on tau


def test_simulate_is_the_kernel_bit_for_bit(loop, run):
    ref = simulate(A, B, D, K, TAU, duration=30.0, x0=X0, force=parse_force(FORCE, 2))
    assert isinstance(run, LoopResult)
    _same_run(run.result, ref)
    assert run.force == parse_force(FORCE, 2)
    assert run.loop is loop and run.platform is PLAT


def test_metrics_are_measure(run):
    for window in (None, (10.0, 30.0), (5.0, 12.5)):
        got, ref = run.metrics(window), measure(run.result, C, S, window)
        assert got.window == ref.window
        assert np.array_equal(got.floors_pp, ref.floors_pp)
        assert np.array_equal(got.floors_rms, ref.floors_rms)
        assert np.array_equal(got.floors_accel_peak, ref.floors_accel_peak)
        assert np.array_equal(got.floors_accel_rms_g, ref.floors_accel_rms_g)
        assert (got.control_range, got.stroke_range, got.control_rms) == (
            ref.control_range, ref.stroke_range, ref.control_rms)
    with pytest.raises(ValueError, match="window"):
        run.metrics((20.0, 10.0))


def test_result_properties(run):
    r = run.result
    assert np.array_equal(run.t, r.t) and np.array_equal(run.x, r.x)
    assert np.array_equal(run.u, r.u) and np.array_equal(run.f, r.f)
    assert np.array_equal(run.floors, r.x @ C.T) and run.floors.shape == (r.t.size, 1)
    assert np.array_equal(run.stroke, r.x @ S)
    assert run.diverged is False


def test_statespace_is_the_delay_free_loop(loop):
    import control

    sys_ = loop.statespace()
    assert isinstance(sys_, control.StateSpace)
    assert sys_.ninputs == D.shape[1] and sys_.noutputs == C.shape[0]
    got = np.sort_complex(sys_.poles())
    ref = np.sort_complex(np.linalg.eigvals(A + np.outer(B, K)))
    assert np.allclose(got, ref, rtol=1e-12, atol=0)
    assert np.array_equal(sys_.B, D) and np.array_equal(sys_.C, C)


def test_not_hurwitz_has_no_margin():
    lp = ClosedLoop(PLAT, -50.0 * K, 0.0)
    with pytest.raises(NotStabilisingError):
        lp.margin()


# ------------------------------------------------------------------ presets and forces
def test_preset_name_gives_duration_window_and_wave():
    pre = get_preset("paper-calibrated")
    lp = ClosedLoop("paper-calibrated", K, TAU)
    assert lp.preset == pre and lp.platform == pre.platform
    assert lp.force("wave") == pre.wave_force(pre.platform)
    assert ClosedLoop(pre, K, TAU).preset is pre
    # no preset: plain "wave" is the paper preset's wave force
    assert ClosedLoop(PLAT, K, TAU).force("wave") == PRESET.wave_force(PLAT)
    assert ClosedLoop(PLAT, K, TAU).force(FORCE) == Harmonic(0.5, 1.8, 1)
    assert ClosedLoop(PLAT, K, TAU).force(None) == parse_force("none", 2)


def test_force_from_spec_errors_are_one_line():
    for bad in ("harmonic:1", "nonsense", 3.0):
        with pytest.raises(ForceError) as e:
            force_from_spec(bad, PLAT)
        assert "\n" not in str(e.value)
    with pytest.raises(ForceError, match="mode 3 out of range"):
        force_from_spec(Harmonic(1.0, 1.0, 3), PLAT)


def test_preset_duration_default():
    lp = ClosedLoop("paper", K, TAU)
    r = lp.simulate(force="none", x0=X0, dt=0.05)
    assert r.result.duration == PRESET.duration_s
    with pytest.raises(ValueError, match="duration"):
        ClosedLoop(PLAT, K, TAU).simulate()


# ------------------------------------------------------------------ controller laws
def _filtered_law(tc: float = 0.02) -> ControllerLaw:
    """u = K x through a first-order lag of time constant tc (s): one controller state."""
    n = PLAT.n_states
    return ControllerLaw(name="lag", measures=tuple(f"x{i}" for i in range(n)),
                         Cy=np.eye(n), Ac=[[-1.0 / tc]], Bc=(K / tc).reshape(1, n), Cc=[1.0],
                         Dc=np.zeros(n))


def test_lqr_law_equals_its_gain():
    law = design_lqr(A, B, *bryson_weights(PLAT))
    lp = ClosedLoop(PLAT, law, TAU)
    assert lp.gain is None
    ref = simulate_controller(A, B, D, law, TAU, duration=10.0, x0=X0, force=FORCE)
    got = lp.simulate(10.0, force=FORCE, x0=X0)
    _same_run(got.result, ref.result)
    as_gain = ClosedLoop(PLAT, law.Dc, TAU)
    _same_run(got.result, as_gain.simulate(10.0, force=FORCE, x0=X0).result)
    assert lp.margin() == pytest.approx(as_gain.margin(), rel=1e-12)
    assert np.allclose(lp.roots(), as_gain.roots(), rtol=1e-10)
    m, m0 = got.metrics((2.0, 10.0)), measure(ref.result, C, S, (2.0, 10.0))
    assert np.array_equal(m.floors_pp, m0.floors_pp) and m.control_range == m0.control_range


def test_dynamic_law_uses_the_augmented_loop():
    law = _filtered_law()
    lp = ClosedLoop(PLAT, law, TAU)
    Aa, Ba, _, Ka, _ = law.augmented(A, B, D)
    ref = delay_analysis_loop(A, B, law.Cy, law.Ac, law.Bc, law.Cc, law.Dc)
    assert lp.margin() == ref.delay_margin and ref.delay_margin is not None
    assert np.array_equal(lp.roots(), characteristic_roots(Aa, Ba, Ka, TAU))
    poles = np.sort_complex(lp.statespace().poles())
    assert poles.size == PLAT.n_states + 1
    assert np.allclose(poles, np.sort_complex(np.linalg.eigvals(law.closed_loop(A, B))),
                       rtol=1e-10)
    got = lp.simulate(5.0, force=FORCE, x0=X0)
    _same_run(got.result, simulate_controller(A, B, D, law, TAU, duration=5.0, x0=X0,
                                              force=FORCE).result)
    assert got.x.shape == (got.t.size, PLAT.n_states)  # the plant part of [x; xc]
    ref_m = measure(got.result, np.pad(C, ((0, 0), (0, 1))), np.pad(S, (0, 1)))
    assert np.array_equal(got.metrics().floors_pp, ref_m.floors_pp)
    # accelerations from the plant rows of [x; xc]' (the controller state is not a floor)
    Cv = np.zeros_like(C)
    Cv[:, 1::2] = C[:, 0::2]
    mesh = np.abs(got.result.dx_left[:, : PLAT.n_states] @ Cv.T).max(axis=0)
    acc = got.metrics().floors_accel_peak
    assert np.all(acc >= mesh) and np.all(acc <= mesh * (1 + 1e-3))


def test_dofc_design_loop():
    from jacketctl.controllers import controller_delay_analysis
    from jacketctl.controllers.dofc import design_dofc

    d = design_dofc(PLAT)
    lp = d.loop(TAU)
    assert lp.controller is d.controller and lp.controller.n_states == PLAT.n_states
    assert lp.margin() == controller_delay_analysis(A, B, d.controller).delay_margin
    got = lp.simulate(3.0, force=FORCE, x0=X0)
    _same_run(got.result, simulate_controller(A, B, D, d.controller, TAU, duration=3.0,
                                              x0=X0, force=FORCE).result)


def test_switching_law_and_predictor_simulate_but_have_no_exact_margin():
    sw = dataclasses.replace(_filtered_law(), switch_gain=10.0, switch_y=np.ones(6))
    lp = ClosedLoop(PLAT, sw, TAU)
    with pytest.raises(ValueError, match="linearised"):
        lp.margin()
    assert lp.simulate(2.0, x0=X0).metrics().sigma_peak is not None  # ControlMetrics
    pred = PredictorController(gain=K, h=TAU, A=A, B=B)
    lpp = ClosedLoop(PLAT, pred, TAU)
    with pytest.raises(ValueError, match="mismatch_analysis"):
        lpp.roots()
    got = lpp.simulate(3.0, force=FORCE, x0=X0)
    ref = simulate_predictor(A, B, D, pred, TAU, duration=3.0, x0=X0, force=FORCE)
    assert np.array_equal(got.x, ref.x) and np.array_equal(got.u, ref.u)
    assert got.metrics().floors_pp.shape == (1,)



def test_predictor_loop_passes_its_actuator_limits():
    # the predictor is a law of the one kernel: ClosedLoop hands it the same limits object
    pred = PredictorController(gain=K, h=TAU, A=A, B=B)
    free = ClosedLoop(PLAT, pred, TAU).simulate(3.0, force=FORCE, x0=X0)
    cap = 0.5 * float(np.max(np.abs(free.u)))
    lim = ActuatorLimits(force_max=cap)
    got = ClosedLoop(PLAT, pred, TAU, limits=lim).simulate(3.0, force=FORCE, x0=X0)
    ref = simulate_predictor(A, B, D, pred, TAU, duration=3.0, x0=X0, force=FORCE, limits=lim)
    assert np.array_equal(got.x, ref.x) and np.array_equal(got.u, ref.u)
    assert np.max(np.abs(got.u)) <= cap * (1 + 1e-12)
    assert got.metrics().saturated_fraction > 0

# ------------------------------------------------------------------ designs
@pytest.fixture(scope="module")
def sfc():
    return jacketctl.design_sfc(PLAT, mu=0.8)


def test_sfc_design_loop(sfc):
    assert sfc.platform is PLAT
    lp = sfc.loop(0.01)
    assert isinstance(lp, ClosedLoop) and lp.tau == 0.01 and lp.platform is PLAT
    assert np.array_equal(lp.gain, sfc.gain)
    assert lp.margin() == sfc.delay_margin_s == delay_margin(A, B, sfc.gain)
    assert ClosedLoop.from_design(sfc, 0.01).margin() == lp.margin()
    with pytest.raises(ValueError, match="give tau"):
        sfc.loop()
    # from matrices: the same gain, no platform remembered
    bare = jacketctl.design_sfc(A, B, D, 0.8)
    assert bare.platform is None and np.allclose(bare.gain, sfc.gain, rtol=1e-9)
    with pytest.raises(ValueError, match="platform="):
        bare.loop(0.01)
    assert bare.loop(0.01, platform="paper").preset == PRESET
    with pytest.raises(ValueError, match="by keyword"):
        jacketctl.design_sfc(PLAT, 0.8)


def test_ddsfc_design_loop_defaults_to_its_delay():
    d = jacketctl.design_ddsfc(PLAT, tau=0.03, mu=0.8)
    lp = d.loop()
    assert lp.tau == d.tau == 0.03 and np.array_equal(lp.gain, d.gain)
    assert lp.margin() == d.delay_margin_s
    assert lp.stability().stable
    assert d.loop(0.05).tau == 0.05
    with pytest.raises(ValueError, match="tau"):
        jacketctl.design_ddsfc(PLAT, mu=0.8)


def test_design_loop_hook_needs_only_the_root_package():
    # A fresh interpreter importing the synthesis layer only: the factory is registered
    # (by the root package, imported first) and nothing heavy is loaded.
    code = ("import sys\nfrom jacketctl.synthesis import designs\n"
            "print(designs.loop_factory().__name__, "
            "[m for m in ('numba', 'cvxpy', 'control', 'numpy') if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True)
    assert r.stdout.split() == ["_loop_of_design", "[]"], r.stderr


# ------------------------------------------------------------------ tables
def test_to_dataframe_columns(run):
    df = run.to_dataframe()
    assert list(df.columns) == ["t", "z1", "z1'", "z2", "z2'", "zT", "zT'", "u", "f1", "f2",
                                "y_tmd", "stroke"]
    assert len(df) == run.t.size
    assert np.array_equal(df["y_tmd"].to_numpy(), run.floors[:, 0])
    assert np.array_equal(df["u"].to_numpy(), run.u)


def test_to_dataframe_without_pandas(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas -> ImportError
    with pytest.raises(ImportError) as e:
        run.to_dataframe()
    assert isinstance(e.value, PandasMissingError)
    assert str(e.value) == "to_dataframe() needs pandas: pip install 'jacketctl[pandas]'"


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("args, match", [
    ((PLAT, K[:4], TAU), r"shape \(6,\)"),
    ((PLAT, np.full(6, np.nan), TAU), "finite"),
    ((PLAT, "paper-sfc", TAU), "gain"),
    ((PLAT, K, -0.1), "tau"),
    ((PLAT, K, True), "tau"),
    ((PLAT, K, float("inf")), "tau"),
    ((A, K, TAU), "platform"),
    (("no-such-preset", K, TAU), "no-such-preset"),
])
def test_bad_input_is_a_one_line_value_error(args, match):
    with pytest.raises(ValueError, match=match) as e:
        ClosedLoop(*args)
    assert "\n" not in str(e.value)


def test_loop_is_frozen(loop):
    with pytest.raises(dataclasses.FrozenInstanceError):
        loop.tau = 0.5  # type: ignore[misc]
    with pytest.raises(ValueError):
        loop.gain[0] = 1.0  # read-only array


def test_wrong_plant_order_law():
    law = design_lqr(A[:4, :4], B[:4], np.eye(4), 1e-8)
    with pytest.raises(ValueError, match="4-state"):
        ClosedLoop(PLAT, law, TAU)


# ------------------------------------------------------------------ README
def test_readme_python_api_example_runs():
    text = README.read_text()
    sec = text.split("## Python API", 1)
    assert len(sec) == 2, "README has no 'Python API' section"
    blocks = re.findall(r"```python\n(.*?)```", sec[1].split("\n## ", 1)[0], re.S)
    assert blocks, "the Python API section has no python block"
    exec(compile(blocks[0], "README.md", "exec"), {})
