"""--added-mass on the commands that build the platform + wave model: every command sees the
same wet model (one resolution, presets.resolve_preset), and says so in its JSON."""

import numpy as np

import jacketctl.cli  # noqa: F401  (this file tests the cli layer)
from cli_run import run, run_json
from jacketctl.analysis.margin import delay_analysis
from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import MorisonWave
from jacketctl.model.presets import PRESETS, resolve_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure

WET = resolve_preset("paper", added_mass="legs")
DRY_W = list(PRESETS["paper"].platform.w)


def test_same_wet_model_in_every_command(capsys):
    wet_w = list(WET.platform.w)
    assert wet_w[0] < 0.8 * DRY_W[0]
    K = parse_gain("paper-sfc")
    echo = {"option": "legs", "w_rad_s": wet_w, "given_w_rad_s": DRY_W}
    m = run_json(capsys, "model", "--added-mass", "legs")
    assert m["added_mass"] == echo
    A, B, D = WET.platform.matrices()
    np.testing.assert_array_equal(np.array(m["A"]), A)
    mg = run_json(capsys, "margin", "--gain", "paper-sfc", "--added-mass", "legs")
    assert mg["added_mass"] == echo
    assert mg["delay_margin_s"] == delay_analysis(A, B, K, tau_max=1.0).delay_margin
    # the dry model's margin differs: the option is not ignored
    dry = run_json(capsys, "margin", "--gain", "paper-sfc")
    assert dry["added_mass"]["option"] == "none" and dry["added_mass"]["w_rad_s"] == DRY_W
    assert dry["delay_margin_s"] != mg["delay_margin_s"]
    rows = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.01", "--force",
                    "wave", "--duration", "3", "--dt", "0.0025", "--added-mass", "legs")
    assert rows[0]["added_mass"] == echo
    r = simulate(A, B, D, K, 0.01, duration=3.0, force=WET.wave_force(), dt=0.0025)
    ms = measure(r, WET.platform.output_matrix(), WET.platform.stroke_vector(), (0.0, 3.0))
    np.testing.assert_allclose(rows[0]["floors_pp_m"], ms.floors_pp, rtol=1e-12)
    fq = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.01", "--outputs",
                  "floors", "--points", "200", "--added-mass", "legs")
    assert fq[0]["added_mass"] == echo
    assert fq[0]["loop"]["delay_margin_s"] == mg["delay_margin_s"]


def test_added_mass_from_a_preset_file_and_config(capsys, tmp_path):
    p = tmp_path / "wet.toml"
    p.write_text('schema = "jacketctl.preset/1"\n[wave]\nadded_mass = "legs"\n')
    m = run_json(capsys, "model", "--preset", str(p))
    assert m["added_mass"]["w_rad_s"] == list(WET.platform.w)
    assert run_json(capsys, "model", "--preset", str(p), "--added-mass", "none"
                    )["added_mass"]["w_rad_s"] == DRY_W
    c = tmp_path / "c.toml"
    c.write_text('added_mass = "legs"\n')
    assert run_json(capsys, "model", "--config", str(c))["added_mass"]["w_rad_s"] == list(
        WET.platform.w)


def test_added_mass_errors_are_one_line(capsys, tmp_path):
    code, out, err = run(capsys, "margin", "--gain", "paper-sfc", "--preset",
                         "paper-calibrated", "--added-mass", "legs")
    assert code == 2 and "Cm >= 1" in err and "paper-calibrated" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    code, out, err = run(capsys, "margin", "--gain", "paper-sfc", "--added-mass", "hull")
    assert code == 2 and "--added-mass" in err
    p = tmp_path / "low.toml"
    p.write_text('schema = "jacketctl.preset/1"\n[wave]\ncm = 0.9\nadded_mass = "legs"\n')
    code, out, err = run(capsys, "model", "--preset", str(p))
    assert code == 2 and "wave.added_mass" in err and len(err.strip().splitlines()) == 1


def test_spectral_uses_the_wet_model(capsys):
    from jacketctl.model.seas import SeaState
    from jacketctl.studies.spectral import spectral_analysis

    K = parse_gain("paper-sfc")
    for sea_spec, base in (("jonswap:hs=2:tp=8", WET.wave_force()),
                           ("jonswap:hs=2:tp=8:cd=0.7",
                            WET.model_force(MorisonWave.for_platform(WET.dry_platform,
                                                                     cd=0.7)))):
        d = run_json(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.01", "--sea",
                     sea_spec, "--added-mass", "legs")
        assert d["added_mass"]["w_rad_s"] == list(WET.platform.w)
        ref = spectral_analysis(WET.platform, K, 0.01, SeaState("jonswap", 2.0, 8.0),
                                base, duration=3 * 3600.0)
        np.testing.assert_allclose(d["std"]["floors"], ref.std["floors"], rtol=1e-12)
        np.testing.assert_allclose(d["std"]["control"], ref.std["control"], rtol=1e-12)


def test_compare_uses_the_wet_model(capsys):
    d = run_json(capsys, "compare", "--preset", "paper", "--added-mass", "legs", "--tau", "0",
                 "--duration", "3", "--no-figures")
    assert d["added_mass"]["w_rad_s"] == list(WET.platform.w)
    assert d["measuring"]["force"] == WET.wave_force().spec
    assert d["measuring"]["force"].endswith(":added_mass=legs")
