"""Fixtures the CLI tests of several actuators share."""

from __future__ import annotations

from pathlib import Path

import pytest

from jacketctl.io.designfile import save_design
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.sfc import design_sfc

#: the 4-mode, 2-TMD test platform (12 states)
TWO_TMD_PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


@pytest.fixture(scope="session")
def gain_file(tmp_path_factory):
    """(path of a saved 2 x 12 SFC gain, the platform, the design) on TWO_TMD_PRESET."""
    P = get_preset(TWO_TMD_PRESET).platform
    d = design_sfc(P, mu=0.8)
    path = tmp_path_factory.mktemp("g") / "k2.toml"
    save_design(path, gain=d.gain, kind="sfc", mu=0.8)
    return path, P, d
