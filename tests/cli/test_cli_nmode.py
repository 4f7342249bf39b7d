"""A 4-mode platform end to end (issue 12, "your own platform"): the CLI and the Python API
on tests/_data/platform4.toml (model, design sfc --save, margin, verify, certify, design
ddsfc, simulate with a harmonic and the wave force, compare)."""

import json
from pathlib import Path

import numpy as np
import pytest

import jacketctl.cli  # noqa: F401  (this file tests the cli layer)
from cli_run import run, run_json
from jacketctl.analysis.margin import delay_margin
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset

DATA = Path(__file__).parents[1] / "_data"
P4 = str(DATA / "platform4.toml")
N_STATES = 10


@pytest.fixture(scope="module")
def sfc_file(tmp_path_factory):
    """An SFC gain designed for the 4-mode platform (design sfc --save)."""
    f = tmp_path_factory.mktemp("k4") / "K4.toml"
    import jacketctl.cli as cli

    assert cli.main(["design", "sfc", "--preset", P4, "--save", str(f), "--json"]) == 0
    return f


def test_model_has_the_four_modes(capsys):
    d = run_json(capsys, "model", "--preset", P4)
    A, B, D = (np.array(d[k]) for k in ("A", "B", "D"))
    assert A.shape == (N_STATES, N_STATES) and B.shape == (N_STATES,) and D.shape == (10, 4)
    plat = get_preset(P4).platform
    # mode 4's row by hand, eq. (1): -w4^2 - KT phi4^2 on z4, KT phi4 on zT, -phi4 on u
    w4, p4, KT = plat.w[3], plat.phi[3], plat.KT
    assert A[7, 6] == pytest.approx(-w4**2 - KT * p4 * p4, rel=1e-15)
    assert A[7, 8] == pytest.approx(KT * p4, rel=1e-15) and B[7] == -p4 and D[7, 3] == 1.0
    code, out, _ = run(capsys, "model", "--preset", P4)
    assert code == 0 and "z4, z4', zT, zT'" in out


def test_sfc_margin_verify_certify(capsys, sfc_file):
    K = parse_gain(str(sfc_file), N_STATES)
    plat = get_preset(P4).platform
    A, B, _ = plat.matrices()
    assert np.max(np.linalg.eigvals(A + np.outer(B, K)).real) < 0  # LMI (8): stable at 0
    m = run_json(capsys, "margin", "--preset", P4, "--gain", str(sfc_file))
    tau_m = m["delay_margin_s"]
    assert m["stable_at_zero"] and 0 < tau_m < 1
    assert tau_m == pytest.approx(delay_margin(A, B, K), rel=1e-9)
    # independent oracle: the time-domain loop decays below the margin and grows above it
    loop = ClosedLoop(get_preset(P4), K, 0.8 * tau_m)
    x0 = np.zeros(N_STATES)
    x0[0] = 1.0
    below = loop.simulate(20.0, x0=x0).x
    above = loop.with_delay(1.25 * tau_m).simulate(20.0, x0=x0).x
    late = slice(-400, None)
    assert np.abs(below[late]).max() < 0.5 * np.abs(below[:400]).max()
    assert np.abs(above[late]).max() > 2.0 * np.abs(above[:400]).max()
    v = run_json(capsys, "verify", "--preset", P4, "--gain", str(sfc_file),
                 "--certificate", str(sfc_file))
    assert v["certified"] is True
    c = run_json(capsys, "certify", "--preset", P4, "--gain", str(sfc_file),
                 "--condition", "jensen", "--tol", "1e-3")
    # a sufficient condition: it never certifies beyond the exact margin
    assert 0 < c["max_certified_tau_s"] <= tau_m


def test_paper_gain_refused_in_one_line(capsys):
    code, out, err = run(capsys, "margin", "--preset", P4, "--gain", "paper-sfc")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "paper-sfc: is for the 2-mode paper model" in err
    code, _, err = run(capsys, "margin", "--preset", P4, "--gain", "1,2,3,4,5,6")
    assert code == 2 and "expected 10 gain entries" in err and err.count("\n") == 1


def test_ddsfc_small(capsys, tmp_path):
    f = tmp_path / "D4.toml"
    d = run_json(capsys, "design", "ddsfc", "--preset", P4, "--tau", "0.005", "--max-iter",
                 "15", "--save", str(f))
    assert len(d["gain"]) == N_STATES and d["tau_s"] == 0.005
    assert d["certified"] is True
    # the certificate verifies independently, and stands the exact margin test
    v = run_json(capsys, "verify", "--preset", P4, "--gain", str(f), "--certificate", str(f))
    assert v["certified"] is True
    m = run_json(capsys, "margin", "--preset", P4, "--gain", str(f))
    assert m["delay_margin_s"] is None or m["delay_margin_s"] >= 0.005


def test_simulate_harmonic_and_wave_cli_equals_api(capsys, sfc_file):
    K = parse_gain(str(sfc_file), N_STATES)
    pre = get_preset(P4)
    for force in ("harmonic:0.5:30.4:3", "wave"):
        (d,) = run_json(capsys, "simulate", "--preset", P4, "--gain", str(sfc_file),
                        "--tau", "0.002", "--force", force, "--duration", "5")
        assert d["floor_names"] == ["floor1", "deck"] and not d["diverged"]
        r = ClosedLoop(pre, K, 0.002).simulate(5.0, force=force, dt=d["dt_s"])
        np.testing.assert_allclose(d["floors_pp_m"], r.metrics().floors_pp, rtol=1e-12)
        # and the measure is the motion's: the floor histories' range, to the sampling
        np.testing.assert_allclose(d["floors_pp_m"], np.ptp(r.floors, axis=0), rtol=1e-2)
        if force == "wave":
            # the wave force loads all four modes (the jacket description's shapes)
            assert r.f.shape[1] == 4 and np.all(np.abs(r.f).max(axis=0) > 0)
        else:
            # a harmonic on mode 3 only: mode 3's coordinate moves most at its resonance
            z = np.abs(r.x[:, 0:8:2]).max(axis=0) * np.abs(pre.platform.phi)
            assert np.argmax(z) == 2


def test_compare_designs_for_four_modes(capsys):
    d = run_json(capsys, "compare", "--preset", P4, "--tau", "0", "--duration", "2",
                 "--no-figures")
    names = {r["controller"] for r in d["rows"]}
    assert "SFC (LMI (8))" in names and "SFC (published)" not in names
    assert all(not r["diverged"] for r in d["rows"] if r["controller"] != "bare")


def test_sea_force_takes_the_presets_four_mode_jacket(capsys):
    pre = get_preset(P4)
    loop = ClosedLoop(pre, np.zeros(N_STATES), 0.0)
    own = loop.simulate(3.0, force="sea:jonswap:hs=2:tp=8:seed=3")
    named = loop.simulate(3.0, force=f"sea:jonswap:hs=2:tp=8:seed=3:{DATA / 'jacket4.toml'}")
    assert own.f.shape[1] == 4
    np.testing.assert_array_equal(own.f, named.f)
    # the packaged 2-mode jacket cannot load four modes: said in one line
    code, out, err = run(capsys, "simulate", "--preset", "paper", "--gain", "paper-sfc",
                         "--tau", "0", "--force", f"sea:jonswap:hs=2:tp=8:{DATA / 'jacket4.toml'}")
    assert code == 2 and err.count("\n") == 1


# ---------------------------------------------------------------- platform import
TMD = ["--mT", "469.483", "--wT", "1.818", "--xiT", "0.15"]


def test_platform_import_writes_a_preset_that_runs(capsys, tmp_path):
    out = tmp_path / "my-platform.toml"
    d = run_json(capsys, "platform", "import", str(DATA / "modes4.csv"), "--out", str(out),
                 *TMD)
    assert d["n_modes"] == 4 and d["floor_names"] == ["floor1", "deck"]
    assert d["jacket"] == str(tmp_path / "my-platform-jacket.toml")
    plat = get_preset(str(out)).platform
    # mass normalisation: psi(tmd) = -1.0 with modal mass 84250 kg -> phi1 = -1/sqrt(84250)
    assert plat.phi[0] == pytest.approx(-1.0 / 84250.0**0.5, rel=1e-15)
    assert plat.phi[3] == pytest.approx(0.8 / 95000.0**0.5, rel=1e-15)
    assert plat.KT == pytest.approx(469.483 * 1.818**2, rel=1e-15)
    m = run_json(capsys, "model", "--preset", str(out))
    assert len(m["A"]) == 10
    (s,) = run_json(capsys, "simulate", "--preset", str(out), "--gain", ",".join(["0"] * 10),
                    "--tau", "0", "--force", "wave", "--duration", "2")
    assert not s["diverged"] and s["floors_pp_m"][1] > 0
    # an existing file is not overwritten silently
    code, _, err = run(capsys, "platform", "import", str(DATA / "modes4.csv"), "--out",
                       str(out), *TMD)
    assert code == 2 and "exists" in err and err.count("\n") == 1


@pytest.mark.parametrize("csv,needle", [
    ("mode,omega_rad_s,damping,floor:a\n1,2.0,0.01,0.1\n", "missing node"),
    ("mode,omega_rad_s,damping,tmd\n1,9.0,0.01,0.1\n2,2.0,0.01,0.1\n", "modes out of order"),
    ("mode,omega_rad_s,damping,tmd\n1,2.0,0.01,0.1\n2,9.0,0.01\n", "3 values for 4 columns"),
])
def test_platform_import_errors_exit_2_one_line(capsys, tmp_path, csv, needle):
    f = tmp_path / "m.csv"
    f.write_text(csv)
    out = tmp_path / "p.toml"
    code, stdout, err = run(capsys, "platform", "import", str(f), "--out", str(out), *TMD)
    assert code == 2 and stdout == "" and err.count("\n") == 1 and needle in err
    assert not out.exists()
    code, stdout, _ = run(capsys, "platform", "import", str(f), "--out", str(out), *TMD,
                          "--json")
    assert code == 2 and needle in json.loads(stdout)["error"]


def test_freq_and_spectral_on_four_modes(capsys, sfc_file):
    # the frequency domain and the spectral sea analysis take the 4-mode platform and its own
    # 4-mode jacket description (not the packaged 2-mode one)
    K = parse_gain(str(sfc_file), N_STATES)
    plat = get_preset(P4).platform
    docs = run_json(capsys, "freq", "--preset", P4, "--gain", str(sfc_file), "--tau", "0,0.005")
    assert [d["tau_s"] for d in docs] == [0.0, 0.005] and all(d["stable"] for d in docs)
    assert docs[0]["loop"]["delay_margin_s"] == pytest.approx(delay_margin(*plat.matrices()[:2],
                                                                             K), rel=1e-9)
    assert {f"floors[1]<-f{j}" for j in range(1, 5)} <= set(docs[0]["hinf"])
    sp = run_json(capsys, "spectral", "--preset", P4, "--gain", str(sfc_file), "--tau", "0.005",
                  "--sea", "jonswap:hs=4:tp=9")
    assert sp["converged"] and len(sp["std"]["floors"]) == plat.output_matrix().shape[0]
    assert all(v > 0 for v in sp["std"]["floors"])
