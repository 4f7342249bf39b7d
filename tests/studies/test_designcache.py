"""The design cache (jacketctl.studies.designcache): hits re-verify; a change of the design code's
hash, of a solver version or of an input misses; bad entries are recomputed."""

from __future__ import annotations

import json

import numpy as np

import jacketctl.studies.designcache as dc

ARR = (np.eye(2), np.ones(2))


def _calls():
    made = []

    def make():
        made.append(1)
        return {"gain": np.array([1.0, 2.0]), "certificate": {"P": np.eye(2)}}

    return made, make


def test_hit_then_code_hash_change_misses(tmp_path, monkeypatch):
    made, make = _calls()
    d, hit = dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.8)
    assert not hit and d["gain"] == [1.0, 2.0] and made == [1]
    d, hit = dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.8)
    assert hit and made == [1]
    monkeypatch.setattr(dc, "code_hash", lambda: "another-code")
    _, hit = dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.8)
    assert not hit and made == [1, 1]


def test_solver_version_change_misses(tmp_path, monkeypatch):
    made, make = _calls()
    dc.cached("k", tmp_path, ARR, make, lambda d: True)
    real = dc.library_versions()
    monkeypatch.setattr(dc, "library_versions", lambda: {**real, "scs": "0.0.0"})
    _, hit = dc.cached("k", tmp_path, ARR, make, lambda d: True)
    assert not hit and made == [1, 1]


def test_inputs_arrays_verify_and_bad_entries(tmp_path):
    made, make = _calls()
    dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.8)
    assert not dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.7)[1]
    assert not dc.cached("k", tmp_path, (np.eye(2) * 2, np.ones(2)), make, lambda d: True,
                         mu=0.8)[1]
    assert not dc.cached("k", tmp_path, ARR, make, lambda d: False, mu=0.8)[1]  # re-verify
    for f in tmp_path.glob("k-*.json"):
        f.write_text("{not json")
    assert not dc.cached("k", tmp_path, ARR, make, lambda d: True, mu=0.8)[1]
    assert not dc.cached("k", tmp_path, ARR, make, lambda d: True, use_cache=False, mu=0.8)[1]
    doc = json.loads((tmp_path / f"k-{dc.cache_key('k', ARR, mu=0.8)}.json").read_text())
    assert doc["environment"]["versions"]["scs"] == dc.library_versions()["scs"]
    assert doc["environment"]["code_hash"] == dc.code_hash()


def test_unwritable_cache_is_ignored(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    made, make = _calls()
    d, hit = dc.cached("k", blocker / "sub", ARR, make, lambda d: True)
    assert not hit and d["gain"] == [1.0, 2.0]
