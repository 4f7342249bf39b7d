"""``jacketctl spectral``: JSON contract, exit codes, one-line errors."""

from __future__ import annotations

import pytest

from cli_run import run, run_json
from jacketctl.cli import spectral as cli_spectral

SEA = "jonswap:hs=4:tp=9"


def test_spectral_json_keys(capsys):
    d = run_json(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea", SEA,
                 "--duration-h", "3")
    for key in ("schema", "version", "sea", "iterations", "converged", "std", "significant",
                "expected_max"):
        assert key in d
    assert d["converged"] is True and d["sea"]["hs_m"] == 4.0 and d["sea"]["tp_s"] == 9.0
    # the platform's floors (the paper preset's one output, the TMD level), as simulate
    assert d["floor_names"] == ["tmd"] and d["floor_source"] == "platform"
    assert len(d["std"]["floors"]) == 1 and d["std"]["control"] > 0.0
    dj = run_json(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea", SEA,
                  "--floors", "jacket")
    assert dj["floor_names"] == ["floor1", "floor2", "floor3"] and dj["floor_source"] == "jacket"
    # floor 3 of the description is the TMD level: the same output
    assert dj["std"]["floors"][2] == pytest.approx(d["std"]["floors"][0], rel=1e-12)
    assert dj["std"]["control"] == d["std"]["control"]
    assert d["significant"]["floors_sig_pp"][0] == pytest.approx(4 * d["std"]["floors"][0])
    # a longer storm has a larger expected maximum
    d6 = run_json(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea", SEA,
                  "--duration-h", "6")
    assert d6["expected_max"]["floors"][0] > d["expected_max"]["floors"][0]
    assert d6["std"] == d["std"]


def test_spectral_text_and_current(capsys):
    code, out, err = run(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea",
                         SEA)
    assert code == 0 and "expected max" in out and "not calibrated" in err
    d = run_json(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea",
                 SEA + ":current=0.5")
    assert d["sea"]["current_m_s"] == 0.5


@pytest.mark.parametrize("argv, code, needle", [
    (["--tau", "0.06", "--sea", SEA], 3, "unstable"),
    (["--tau", "0.03", "--sea", SEA, "--max-iter", "1"], 3, "did not converge"),
    (["--tau", "0.03", "--sea", "jonswap:hs=4"], 2, "tp is required"),
    (["--tau", "0.03", "--sea", "swell:hs=4:tp=9"], 2, "sea.spectrum"),
    (["--tau", "-1", "--sea", SEA], 2, "--tau"),
    (["--tau", "0.03", "--sea", SEA, "--duration-h", "0"], 2, "--duration-h"),
])
def test_spectral_errors(capsys, argv, code, needle):
    c, out, err = run(capsys, "spectral", "--gain", "paper-sfc", *argv, "--json")
    assert c == code
    errors = [ln for ln in err.splitlines() if ln.startswith("jacketctl: error")]
    assert len(errors) == 1 and needle in errors[0]
    assert '"error"' in out


def test_cli_module_is_lean():
    assert "numpy" not in cli_spectral.__dict__
