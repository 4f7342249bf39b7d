"""calibrate fits one Cd and one Cm: a jacket whose members differ in them is refused."""

from __future__ import annotations

import pytest

from jacketctl.model import waves as W
from jacketctl.model.waves import Member
from jacketctl.studies import calibrate as cal


def test_calibrate_refuses_members_with_different_coefficients(monkeypatch):
    _, base = W.load_description()
    unlike = base.with_members([Member(diameter=1.2, cd=1.0, cm=2.0, count=2),
                                Member(x=5.0, diameter=1.2, cd=0.6, cm=2.0, count=2)])
    real = W.load_description
    monkeypatch.setattr(W, "load_description",
                        lambda path=None: (real(path)[0], unlike))
    with pytest.raises(ValueError, match="one Cd and one Cm") as exc:
        cal.check_uniform_coefficients()
    assert "\n" not in str(exc.value)
    monkeypatch.setattr(W, "load_description", real)
    cal.check_uniform_coefficients()  # the packaged legs: one Cd, one Cm
