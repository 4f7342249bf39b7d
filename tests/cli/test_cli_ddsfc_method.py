"""`design ddsfc --method`: the JSON's "method" key, every method certified, bad names exit 2."""

from __future__ import annotations

import pytest

from cli_run import run, run_json
from jacketctl.analysis.margin import delay_margin
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.certificates import check_ddsfc

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")


@pytest.mark.parametrize("method", [None, "ccl", "eps-start"])
def test_design_ddsfc_method_key(capsys, method):
    import numpy as np

    extra = () if method is None else ("--method", method)
    d = run_json(capsys, "design", "ddsfc", "--tau", "0.03", *extra)
    assert d["method"] == (method or "ccl")
    assert d["certified"] is True and {"gain", "certificate", "proved_by"} <= set(d)
    pre = get_preset("paper-calibrated")
    A, B, D = pre.platform.matrices()
    K = np.asarray(d["gain"])
    c = d["certificate"]
    assert check_ddsfc(A, B, D, K, np.asarray(c["P"]), np.asarray(c["Q"]), np.asarray(c["R"]),
                       0.03, d["mu"]).certified
    dm = delay_margin(A, B, K)
    assert dm is None or dm >= 0.03


def test_design_ddsfc_bad_method_exit_2(capsys):
    c, _, err = run(capsys, "design", "ddsfc", "--tau", "0.03", "--method", "fast")
    assert c == 2 and "--method" in err
