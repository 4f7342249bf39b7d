"""The CLI on a preset whose jacket description is inline: the same results as with the
description in a [wave] source file."""

from pathlib import Path

import jacketctl.cli  # noqa: F401  (this file tests the cli layer)
from cli_run import run_json

DATA = Path(__file__).parents[1] / "_data"
GAIN = "--gain=0,0,0,0,0,0,0,0,0,0"  # the open loop (any gain does)


def _strip(rows):
    # the warnings name the preset, the wall time varies
    return [{k: v for k, v in r.items() if k not in ("wall_s", "warnings")} for r in rows]


def test_simulate_and_spectral_identical(capsys):
    out = {}
    for name in ("platform4.toml", "platform4_inline.toml"):
        pre = str(DATA / name)
        sim = run_json(capsys, "simulate", "--preset", pre, GAIN, "--tau", "0.01",
                       "--force", "wave", "--duration", "2", "--dt", "0.005")
        sea = run_json(capsys, "simulate", "--preset", pre, GAIN, "--tau", "0.01",
                       "--force", "sea:jonswap:hs=2:tp=8:components=16", "--duration", "2",
                       "--dt", "0.005")
        spec = run_json(capsys, "spectral", "--preset", pre, GAIN, "--tau", "0.01",
                        "--sea", "jonswap:hs=2:tp=8")
        model = run_json(capsys, "model", "--preset", pre)
        out[name] = (_strip(sim), _strip(sea), spec["std"], model["A"], model["B"], model["D"])
    a, b = out.values()
    assert a == b
    assert a[0][0]["floors_pp_m"][0] > 0
