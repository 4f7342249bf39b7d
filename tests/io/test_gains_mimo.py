"""Gains of m actuators: (m, n) matrices in gain and design files; one-actuator spellings
(names, comma lists) refused for m > 1; every m = 1 shape unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.io.designfile import gain_array, load_design, save_design
from jacketctl.io.gains import GainError, load_gain_file, parse_gain

N = 8  # states of a platform with 2 modes and 2 TMDs (2 N + 2 m)


@settings(max_examples=25, deadline=None)
@given(m=st.integers(2, 3), suffix=st.sampled_from([".toml", ".json", ".mat"]),
       values=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3 * N,
                       max_size=3 * N))
def test_matrix_round_trips_exactly_in_every_format(tmp_path_factory, m, suffix, values):
    K = np.array(values[: m * N]).reshape(m, N)
    path = tmp_path_factory.mktemp("g") / f"k{suffix}"
    save_design(path, gain=K, kind="sfc")
    got = load_design(path)["gain"]
    assert got.shape == (m, N) and np.array_equal(got, K)
    assert np.array_equal(parse_gain(str(path), N, m=m), K)


@pytest.mark.parametrize("suffix", [".toml", ".json", ".mat"])
def test_one_actuator_files_keep_the_vector_shape(suffix, tmp_path):
    k = np.arange(1.0, 7.0)
    path = tmp_path / f"k{suffix}"
    save_design(path, gain=k, kind="sfc")
    assert load_design(path)["gain"].shape == (6,)
    assert parse_gain(str(path), 6).shape == (6,)
    save_design(path, gain=k[None, :], kind="sfc")  # a (1, n) matrix is the row
    assert load_design(path)["gain"].shape == (6,)


def test_plain_toml_gain_matrix(tmp_path):
    f = tmp_path / "k2.toml"
    f.write_text("gain = [[1, 2, 3, 4, 5, 6, 7, 8], [8, 7, 6, 5, 4, 3, 2, 1]]\n")
    K = parse_gain(str(f), N, m=2)
    assert K.shape == (2, N) and K[1, 0] == 8.0
    with pytest.raises(GainError, match="2 actuators"):
        parse_gain(str(f), N)  # a one-actuator platform
    with pytest.raises(GainError, match="expected an 3 x 8"):
        load_gain_file(f, N, m=3)
    ragged = tmp_path / "r.toml"
    ragged.write_text("gain = [[1, 2], [3]]\n")
    with pytest.raises(GainError, match="equal-length"):
        parse_gain(str(ragged), None, m=2)


@pytest.mark.parametrize("spec, match", [
    ("paper-sfc", "published one-actuator gain"),
    ("1,2,3,4,5,6,7,8", "one actuator's row"),
    ("5", "one actuator's row"),
])
def test_one_actuator_spellings_refused_for_several(spec, match):
    with pytest.raises(GainError, match=match) as e:
        parse_gain(spec, N, m=2)
    assert "gain file" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("m", [0, -1, 1.5, True])
def test_bad_actuator_count(m):
    with pytest.raises(GainError, match="m: expected a positive number"):
        parse_gain("1,2", None, m=m)


def test_gain_array_shapes():
    assert gain_array([1, 2, 3]).shape == (3,)
    assert gain_array([[1, 2, 3]]).shape == (3,)
    assert gain_array([[1, 2], [3, 4]]).shape == (2, 2)
    with pytest.raises(ValueError):
        gain_array([[[1.0]]])
    with pytest.raises(ValueError):
        gain_array([[1, 2], [3]])
