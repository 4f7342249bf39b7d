"""The curated public API resolves lazily, and importing the package stays light."""

import subprocess
import sys

import jacketctl


def test_every_public_name_resolves():
    for name in jacketctl.__all__:
        assert getattr(jacketctl, name) is not None
    assert sorted(dir(jacketctl)) == sorted(jacketctl.__all__)


def test_import_is_light():
    code = ("import sys, jacketctl; jacketctl.Platform; jacketctl.delay_margin;"
            "print(','.join(m for m in ('numba', 'cvxpy', 'control', 'matplotlib')"
            " if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""
