"""Platform model: eqs. (1), (3), (4) against the printed matrices and independent forms."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.model.platform import ConsistencyWarning, ParameterError, Platform
from jacketctl.model.presets import PRESETS

PAPER = PRESETS["paper"].platform

# Printed in the source (spec, "Numeric matrices printed in the source").
A_PRINTED = np.array(
    [
        [0, 1, 0, 0, 0, 0],
        [-3.3235, -0.0212, 0.0184, 0.0030, -5.3449, -0.8819],
        [0, 0, 0, 1, 0, 0],
        [0.0184, 0.0030, -118.1385, -0.1118, 5.3465, 0.8822],
        [0, 0, 0, 0, 0, 1],
        [-0.0114, -0.0019, 0.0114, 0.0019, -3.3051, -0.5454],
    ]
)
B_PRINTED = np.array([0, 0.003445, 0, -0.00344628, 0, 0.00213])


def test_paper_matrices_match_print():
    A, B, D = PAPER.matrices()
    err = np.abs(A - A_PRINTED)
    assert err.max() <= 5e-4
    # Every entry but the one flagged rounding slip (A[4,5] in 1-based spelling) to 1.5e-4.
    mask = np.ones_like(err, dtype=bool)
    mask[3, 4] = False
    assert err[mask].max() <= 1.5e-4
    assert np.abs(B - B_PRINTED).max() <= 5e-6
    assert D.shape == (6, 2)
    assert np.array_equal(D, [[0, 0], [1, 0], [0, 0], [0, 1], [0, 0], [0, 0]])


def _second_order_form(p: Platform):
    """Independent build: M q'' + C q' + K q = ... with q = [z, zT], then first order."""
    n = p.n_modes
    phi = np.asarray(p.phi)
    # Structure rows (eq. 1): z'' = -2 xi w z' - w^2 z + phi (KT (zT - phi.z) + CT (...))
    Ks = np.zeros((n + 1, n + 1))
    Cs = np.zeros((n + 1, n + 1))
    Ks[:n, :n] = np.diag(np.asarray(p.w) ** 2) + p.KT * np.outer(phi, phi)
    Ks[:n, n] = -p.KT * phi
    Cs[:n, :n] = np.diag(2 * np.asarray(p.xi) * np.asarray(p.w)) + p.CT * np.outer(phi, phi)
    Cs[:n, n] = -p.CT * phi
    Ks[n, :n] = -p.wT**2 * phi
    Ks[n, n] = p.wT**2
    Cs[n, :n] = -2 * p.xiT * p.wT * phi
    Cs[n, n] = 2 * p.xiT * p.wT
    m = n + 1
    A2 = np.block([[np.zeros((m, m)), np.eye(m)], [-Ks, -Cs]])
    # reorder [q, q'] -> interleaved [z1, z1', ..., zT, zT']
    perm = [k for i in range(m) for k in (i, m + i)]
    return A2[np.ix_(perm, perm)]


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 4),
    data=st.data(),
)
def test_matrices_equal_second_order_form(n, data):
    pos = st.floats(0.1, 50.0)
    p = Platform(
        w=tuple(data.draw(pos) for _ in range(n)),
        xi=tuple(data.draw(st.floats(0.0, 0.2)) for _ in range(n)),
        phi=tuple(data.draw(st.floats(-0.01, 0.01)) for _ in range(n)),
        wT=data.draw(pos),
        xiT=data.draw(st.floats(0.0, 0.3)),
        mT=data.draw(st.floats(1.0, 1e4)),
        KT=data.draw(st.floats(1.0, 1e5)),
        CT=data.draw(st.floats(0.0, 1e3)),
    )
    A, B, D = p.matrices()
    np.testing.assert_allclose(A, _second_order_form(p), rtol=1e-13, atol=1e-13)
    assert B.shape == (2 * n + 2,) and D.shape == (2 * n + 2, n)
    # u pushes the TMD with +1/mT and every mode with -phi_i (eq. 1)
    assert B[-1] == pytest.approx(1 / p.mT)
    np.testing.assert_allclose(B[1:2 * n:2], -np.asarray(p.phi))


def test_statespace_matches_matrices():
    import control

    sys = PAPER.statespace()
    A, B, _ = PAPER.matrices()
    assert isinstance(sys, control.StateSpace)
    np.testing.assert_array_equal(sys.A, A)
    np.testing.assert_array_equal(np.asarray(sys.B).ravel(), B)
    np.testing.assert_array_equal(sys.C, PAPER.output_matrix())


def test_outputs_and_stroke():
    x = np.array([1.0, 9.0, 2.0, 9.0, 3.0, 9.0])
    assert PAPER.output_matrix() @ x == pytest.approx([PAPER.phi[0] + 2 * PAPER.phi[1]])
    assert PAPER.stroke_vector() @ x == pytest.approx(3.0 - PAPER.phi[0] - 2 * PAPER.phi[1])
    assert PAPER.floor_names == ("tmd",)


def test_frozen():
    from dataclasses import FrozenInstanceError

    with pytest.raises(FrozenInstanceError):
        PAPER.mT = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "field,value,needle",
    [
        ("mT", 0.0, "mT"),
        ("mT", -1.0, "mT"),
        ("KT", -5.0, "KT"),
        ("CT", -1.0, "CT"),
        ("wT", math.nan, "wT"),
        ("xiT", math.inf, "xiT"),
        ("w", (1.0, -2.0), "w2"),
        ("xi", (0.01, -0.1), "xi2"),
        ("phi", (0.1,), "phi"),
        ("mT", "heavy", "mT"),
        ("mT", True, "mT"),
    ],
)
def test_nonphysical_values_name_the_field(field, value, needle):
    with pytest.raises(ParameterError, match=needle):
        PAPER.replace(**{field: value})


def test_consistency_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert PAPER.check_consistency() == []  # the paper's set is within 1 %
    off = PAPER.replace(KT=1.05 * PAPER.KT)
    with pytest.warns(ConsistencyWarning, match="KT"):
        msgs = off.check_consistency()
    assert len(msgs) == 1
    with pytest.warns(ConsistencyWarning, match="CT"):
        PAPER.replace(CT=300.0).check_consistency()


def test_flat_round_trip():
    flat = PAPER.to_flat()
    assert set(flat) == {"w1", "w2", "xi1", "xi2", "wT", "xiT", "mT", "KT", "CT", "phi1", "phi2"}
    assert Platform.from_flat(flat) == PAPER
    with pytest.raises(ParameterError, match="bogus"):
        Platform.from_flat({**flat, "bogus": 1})
    bad = dict(flat)
    del bad["CT"]
    with pytest.raises(ParameterError, match="CT"):
        Platform.from_flat(bad)


def test_custom_floors():
    p = PAPER.replace(floors=((1.0, 0.0), (0.5, 0.5)), floor_names=("a", "b"))
    C = p.output_matrix()
    assert C.shape == (2, 6)
    np.testing.assert_array_equal(C[1], [0.5, 0, 0.5, 0, 0, 0])
    with pytest.raises(ParameterError, match="floors"):
        PAPER.replace(floors=((1.0,),))
    assert Platform.from_flat(p.to_flat()) == p


@pytest.mark.parametrize(
    "flat,key",
    [
        ({"w1": 1e308}, "w1"),
        ({"w2": 1e100}, "w2"),
        ({"w1": 1e-300}, "w1"),
        ({"mT": 1e-300}, "mT"),
        ({"mT": 1e300}, "mT"),
        ({"xi1": 1e6}, "xi1"),
        ({"xiT": 1e6}, "xiT"),
        ({"xiT": 1e308}, "xiT"),
        ({"KT": 1e308}, "KT"),
        ({"CT": 1e308}, "CT"),
        ({"wT": 1e308}, "wT"),
        ({"phi2": 1e308}, "phi2"),
        ({"phi1": 1e100, "KT": 1e60}, "phi1"),
        ({"KT": 1e100}, "KT"),  # the TMD's spring on mode 1: ~1e47 rad/s
        ({"CT": 1e100}, "CT"),  # the TMD's damper on mode 1: overdamped
        ({"phi1": 1e10}, "phi1"),
    ],
)
def test_extreme_values_name_the_flat_key(flat, key):
    """Values the float64 model cannot carry fail at construction, naming the flat key
    (w1, not w[0]), without a RuntimeWarning from computing them."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match=rf"^{key}: out of range") as e:
            Platform.from_flat({**PAPER.to_flat(), **flat})
    assert "\n" not in str(e.value)


def test_nonfinite_vector_entry_is_named_like_the_flat_key():
    with pytest.raises(ParameterError, match=r"^w2: must be a finite"):
        Platform.from_flat({**PAPER.to_flat(), "w2": math.inf})


@settings(max_examples=60, deadline=None)
@given(st.floats(-6.0, 6.0), st.floats(-3.0, 3.0), st.floats(-3.0, 2.0))
def test_moderate_values_build_finite_matrices(lw, lm, lxi):
    """Within the documented ranges the matrices are finite and nothing warns."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = PAPER.replace(w=(10.0**lw * 1.8, 10.0**lw * 10.9), wT=10.0**lw * 1.8,
                          mT=469.0 * 10.0**lm, xi=(10.0**lxi, 0.005))
        A, B, _ = p.matrices()
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(B))


def test_huge_mismatch_is_a_short_percentage():
    p = PAPER.replace(mT=1e-6)
    with pytest.warns(ConsistencyWarning) as rec:
        msgs = p.check_consistency()
    assert len(msgs) == 2 and "by 4.69e+10 %" in msgs[0]
    assert all(len(m) < 120 for m in msgs) and len(str(rec[0].message)) < 120


# ------------------------------------------------------------ N modes (issue 12)
@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 2**31 - 1))
def test_n_modes_energy_balance_and_decoupling(n, seed):
    """For any N: the TMD's spring and damper act on the relative motion only (A's rows
    obey the same projections as eq. (1)), and with the TMD detached (phi = 0) the modes
    are the N uncoupled oscillators: eigenvalues -xi w +- j w sqrt(1 - xi^2)."""
    rng = np.random.default_rng(seed)
    w = np.sort(rng.uniform(0.5, 50.0, n))
    xi = rng.uniform(0.001, 0.2, n)
    phi = rng.uniform(-5e-3, 5e-3, n)
    p = Platform(w=tuple(w), xi=tuple(xi), phi=tuple(phi), wT=1.8, xiT=0.1, mT=400.0,
                 KT=400.0 * 1.8**2, CT=2 * 0.1 * 1.8 * 400.0)
    A, B, D = p.matrices()
    assert A.shape == (2 * n + 2, 2 * n + 2) and D.shape == (2 * n + 2, n)
    s = p.stroke_vector()
    # a rigid relative motion: the structure at the TMD moves with the TMD -> no TMD force
    x = np.zeros(2 * n + 2)
    x[0:2 * n:2] = rng.normal(size=n)
    x[2 * n] = phi @ x[0:2 * n:2]
    assert abs(s @ x) < 1e-15 * max(1.0, np.abs(x).max())
    np.testing.assert_allclose(A[2 * n + 1] @ x, 0.0, atol=1e-12)
    np.testing.assert_allclose((A @ x)[1:2 * n:2], -(w**2) * x[0:2 * n:2], rtol=1e-10)
    q = p.replace(phi=(0.0,) * n, KT=p.KT, CT=p.CT)
    ev = np.linalg.eigvals(q.matrices()[0])
    want = np.concatenate([-xi * w + 1j * w * np.sqrt(1 - xi**2),
                           -xi * w - 1j * w * np.sqrt(1 - xi**2)])
    for z in want:
        assert np.min(np.abs(ev - z)) < 1e-8 * abs(z)
