"""`freq --delays` and `spectral --delays` (one delay per actuator channel) on the 4-mode,
2-TMD test preset with an m x n gain file. Oracles: the `--tau T` object for equal delays,
an explicit numpy solve of (jwI - A - sum_i B_i K_i e^{-jw T_i})^-1 D at the inline FRF's
frequencies, the collocation roots of
:func:`jacketctl.analysis.margin.characteristic_roots_delays`, and `spectral --tau T1,..,Tm`
(the older spelling, kept) for `spectral --delays`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.analysis.margin import characteristic_roots_delays, loop_stability
from jacketctl.io.designfile import save_design
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.sfc import design_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")
FAST = ("--points", "200", "--frf-points", "12")
SEA = ("--sea", "jonswap:hs=2:tp=8")


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    K = design_sfc(A, B, D, 0.8).gain
    path = tmp_path_factory.mktemp("g") / "k2.toml"
    save_design(path, gain=K, kind="sfc", mu=0.8)
    return P, A, B, D, K, str(path)


def _close(x, y):
    """Equal JSON values, numbers to 1e-12 relative."""
    if isinstance(x, dict):
        assert x.keys() == y.keys()
        for k in x:
            _close(x[k], y[k])
    elif isinstance(x, list):
        assert len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            _close(u, v)
    elif isinstance(x, float):
        assert x == pytest.approx(y, rel=1e-12, abs=0)
    else:
        assert x == y


def test_freq_equal_delays_are_the_tau_object(capsys, loop):
    *_, path = loop
    (a,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", path, "--tau", "0.01", *FAST,
                    "--inline-frf")
    (b,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", path, "--delays", "0.01,0.01",
                    *FAST, "--inline-frf")
    assert b.pop("delays_s") == [0.01, 0.01]
    _close(a, b)


def test_freq_distinct_delays_frf_stability_and_peaks(capsys, loop):
    P, A, B, D, K, path = loop
    taus = (0.0, 0.05)  # channel 2 beyond the common-delay margin (~0.023 s): still stable
    (o,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", path, "--delays", "0,0.05",
                    *FAST, "--inline-frf", "--outputs", "floors,control")
    assert o["tau_s"] == 0.05 and o["delays_s"] == [0.0, 0.05] and o["actuators"] == 2
    z = characteristic_roots_delays(A, B, K, taus, n_roots=1)[0]
    assert o["stable"] is True and z.real < 0
    assert o["rightmost_root"] == pytest.approx([z.real, z.imag], rel=1e-8)
    assert not loop_stability(A, B, K, 0.05, root=False).stable  # not the common delay
    n, C = A.shape[0], P.output_matrix()
    w = np.array(o["frf"]["omega_rad_s"])
    ch = o["frf"]["channels"]
    for k in (0, 5, 11):
        th = np.exp(-1j * w[k] * np.asarray(taus))
        X = np.linalg.solve(1j * w[k] * np.eye(n) - A - B @ np.diag(th) @ K, D.astype(complex))
        F, U = C @ X, th[:, None] * (K @ X)
        for nm, h in (("floors[1]<-f1", F[1, 0]), ("floors[0]<-f3", F[0, 2]),
                      ("control[0]<-f1", U[0, 0]), ("control[1]<-f2", U[1, 1])):
            assert ch[nm]["gain"][k] == pytest.approx(abs(h), rel=1e-9)
            assert np.exp(1j * ch[nm]["phase_rad"][k]) == pytest.approx(h / abs(h), abs=1e-9)
    for nm, c in ch.items():  # the peak bounds the FRF on its grid
        assert o["hinf"][nm]["peak_gain"] >= max(c["gain"]) * (1 - 1e-12)
    # the other order: unstable, every peak null, no FRF
    (u,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", path, "--delays", "0.05,0",
                    *FAST, "--inline-frf", "--outputs", "floors")
    assert u["stable"] is False and u["frf"] is None
    assert all(v["peak_gain"] is None for v in u["hinf"].values())
    code, text, _ = run(capsys, "freq", "--preset", PRESET, "--gain", path, "--delays",
                        "0.05,0", *FAST, "--outputs", "floors")
    assert code == 0 and text.startswith("delays = 0.05,0 s: UNSTABLE")


def test_freq_delays_out_tables_and_loci_figure(capsys, tmp_path, loop):
    *_, path = loop
    (o,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", path, "--delays", "0,0.02",
                    *FAST, "--outputs", "floors", "--out", str(tmp_path))
    names = {Path(f).name for f in o["files"]}
    assert {"frf_tau0_0p02.csv", "freq_loci.png", "freq_loci_delays.png", "freq_frf.png",
            "freq_roots.png"} <= names
    assert all(Path(f).is_file() for f in o["files"])


def test_freq_delays_one_actuator_is_tau(capsys):
    kw = ("freq", "--gain", "paper-sfc", *FAST, "--outputs", "floors")
    a = run_json(capsys, *kw, "--tau", "0.01")
    b = run_json(capsys, *kw, "--delays", "0.01")
    assert a == b and "delays_s" not in b[0]


@pytest.mark.parametrize("argv, needle", [
    (["--delays", "0.01"], "expected 2 delays"),
    (["--delays", "0.01,0.02,0.03"], "expected 2 delays"),
    (["--delays", "0.01,-0.02"], ">= 0"),
    (["--delays", "0.01,x"], "not a number"),
    (["--delays", "0.01,0.02", "--tau", "0.01"], "not both"),
    ([], "--delays"),
])
@pytest.mark.parametrize("cmd", ["freq", "spectral"])
def test_delays_errors(capsys, loop, cmd, argv, needle):
    *_, path = loop
    extra = SEA if cmd == "spectral" else ()
    for js in (False, True):
        code, out, err = run(capsys, cmd, "--preset", PRESET, "--gain", path, *extra, *argv,
                             *(("--json",) if js else ()))
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and needle in lines[0], err
        assert "Traceback" not in err
        if js:
            assert "error" in json.loads(out)


def test_spectral_delays_is_tau_list(capsys, loop):
    *_, path = loop
    base = ("spectral", "--preset", PRESET, "--gain", path, *SEA)
    a = run_json(capsys, *base, "--delays", "0.005,0.02")
    b = run_json(capsys, *base, "--tau", "0.005,0.02")
    assert a == b and a["tau_s"] == [0.005, 0.02]
    assert [x["tau_s"] for x in a["actuators"]] == [0.005, 0.02]
    # each channel's delay matters: not the common delay of channel 1
    c = run_json(capsys, *base, "--tau", "0.005")
    assert c["std"]["control"] != pytest.approx(a["std"]["control"], rel=1e-6)
