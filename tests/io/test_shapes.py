"""io.shapes: the one home of a gain's shape (a row for one actuator, (m, n) for m)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from jacketctl.io import designfile
from jacketctl.io.shapes import gain_array, gain_from_barred


def test_gain_array_shapes():
    assert gain_array([1, 2, 3]).shape == (3,)
    assert gain_array([[1, 2, 3]]).shape == (3,)  # a nested single row is one actuator's
    assert gain_array([[1, 2], [3, 4]]).shape == (2, 2)
    assert gain_array(5.0).shape == (1,)
    with pytest.raises(ValueError, match="shape"):
        gain_array(np.zeros((2, 2, 2)))
    assert designfile.gain_array is gain_array  # the design files' re-export


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 6), m=st.integers(1, 3), seed=st.integers(0, 2**31 - 1))
def test_gain_from_barred_inverts_the_congruence(n, m, seed):
    # K Pb = Kb, checked by the product, independently of how it is solved
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, n))
    Pb = X + 3 * n * np.eye(n)  # not symmetric: K Pb = Kb, not Pb K = Kb
    K = rng.normal(size=(m, n)) if m > 1 else rng.normal(size=n)
    out = gain_from_barred(Pb, K @ Pb)
    assert out.shape == K.shape
    np.testing.assert_allclose(out @ Pb, K @ Pb, rtol=1e-9, atol=1e-9 * np.abs(K @ Pb).max())


@given(arrays(float, (1, 4), elements=st.floats(-1e3, 1e3)))
def test_one_row_is_the_vector(row):
    Pb = np.diag([1.0, 2.0, 4.0, 8.0])
    assert gain_from_barred(Pb, row).shape == (4,)


def test_singular_barred_matrix_raises():
    with pytest.raises(np.linalg.LinAlgError):
        gain_from_barred(np.zeros((2, 2)), [1.0, 2.0])
