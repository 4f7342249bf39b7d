"""simulate --force-max / --rate-max / --stroke-max: applied in the simulation (the kernel
of jacketctl.controllers, as in compare) and reported in the JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jacketctl.cli import main

BASE = ["simulate", "--gain", "paper-sfc", "--tau", "0.01", "--duration", "20",
        "--x0", "0.1,0,0,0,0,0", "--json"]


def rows(capsys, *extra):
    code = main([*BASE, *extra])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def free():
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(BASE) == 0
    return json.loads(buf.getvalue())[0]


def test_no_limits_reports_null(free):
    assert free["limits"] is None
    for k in ("stroke_peak_m", "stroke_limit_hit", "saturated_fraction",
              "rate_limited_fraction"):
        assert free[k] is None


def test_binding_force_limit_changes_the_run(capsys, free):
    (r,) = rows(capsys, "--force-max", "500")
    assert r["limits"]["force_max_n"] == 500.0 and r["limits"]["rate_max_n_s"] is None
    assert free["control_range_n"] > 1000.0  # unlimited: the limit binds
    assert r["control_range_n"] <= 1000.0 * (1 + 1e-12)
    assert 0.0 < r["saturated_fraction"] < 0.1
    assert r["floors_pp_m"][0] != pytest.approx(free["floors_pp_m"][0], rel=1e-4)


def test_loose_force_limit_is_the_unlimited_run(capsys, free):
    (r,) = rows(capsys, "--force-max", "1e9")
    assert r["saturated_fraction"] == 0.0
    np.testing.assert_allclose(r["floors_pp_m"], free["floors_pp_m"], rtol=1e-12)
    assert r["control_range_n"] == pytest.approx(free["control_range_n"], rel=1e-5)
    assert r["control_rms_n"] == pytest.approx(free["control_rms_n"], rel=2e-3)


def test_stroke_limit_is_reported(capsys):
    (hit,) = rows(capsys, "--stroke-max", "0.01")
    (miss,) = rows(capsys, "--stroke-max", "1")
    assert hit["stroke_limit_hit"] is True and hit["stroke_peak_m"] > 0.01
    assert miss["stroke_limit_hit"] is False and miss["stroke_peak_m"] < 1
    assert hit["floors_pp_m"] == miss["floors_pp_m"]  # reported only, no end-stop model
    code = main(BASE[:-1] + ["--stroke-max", "0.01"])
    out, _ = capsys.readouterr()
    assert code == 0 and "STROKE LIMIT HIT" in out and "unlimited linear loop" in out


def test_rate_limit_is_applied(capsys, free, tmp_path):
    csv = tmp_path / "run.csv"
    (r,) = rows(capsys, "--rate-max", "2000", "--output", str(csv))
    assert r["rate_limited_fraction"] > 0.5
    assert r["floors_pp_m"][0] > 10 * free["floors_pp_m"][0]  # a slew-limited loop cycles
    header = csv.read_text().splitlines()[0].split(",")
    assert header == ["t", "x1", "x2", "x3", "x4", "x5", "x6", "u", "f1", "f2"]


@pytest.mark.parametrize("opt", ["--force-max", "--rate-max", "--stroke-max"])
@pytest.mark.parametrize("bad", ["0", "-1", "nan"])
def test_bad_limit_is_one_line(capsys, opt, bad):
    code = main([*BASE[:-1], opt, bad])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1 and opt in err


def test_rate_limit_step_cap_is_stated(capsys):
    (r,) = rows(capsys, "--rate-max", "5000", "--dt", "0.01")
    assert r["dt_requested_s"] == 0.01 and r["dt_s"] == 1 / 400
    assert "rate-limited actuator" in r["dt_note"]
