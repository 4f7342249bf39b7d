"""Modal import (jacketctl.model.modal_import): CSV -> ModalData -> preset -> Platform, the
matrices of eqs. (1), (3), (4) checked against a hand computation with phi = psi / sqrt(m)."""

import math
from importlib import resources

import numpy as np
import pytest
import tomli_w

from jacketctl.io.tomlfile import parse_toml
from jacketctl.model.modal_import import (
    ModalImportError,
    jacket_document,
    parse_modes_csv,
    preset_document,
)
from jacketctl.model.presets import load_preset_file
from jacketctl.model.waves import load_description

CSV = """# jacketctl.modes/1
mode,frequency_hz,damping,modal_mass_kg,tmd@90,floor:deck,leg@30,leg@60
1,0.3,0.01,4.0,-2.0,-1.8,-0.4,-1.1
2,1.5,0.02,9.0,3.0,2.4,0.9,1.5
3,4.0,0.03,16.0,-4.0,1.0,-2.0,0.8
"""
TMD = {"mT": 500.0, "wT": 1.9, "xiT": 0.1}


def _hand_A(w, xi, phi, mT, wT, xiT, KT, CT):
    """eqs. (1), (3), (4) written out entry by entry for N modes."""
    n = len(w)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    B = np.zeros(2 * n + 2)
    for i in range(n):
        A[2 * i, 2 * i + 1] = 1.0
        for j in range(n):
            A[2 * i + 1, 2 * j] = -KT * phi[i] * phi[j] - (w[i] ** 2 if i == j else 0.0)
            A[2 * i + 1, 2 * j + 1] = -CT * phi[i] * phi[j] - (2 * xi[i] * w[i] if i == j
                                                                else 0.0)
        A[2 * i + 1, 2 * n], A[2 * i + 1, 2 * n + 1] = KT * phi[i], CT * phi[i]
        A[2 * n + 1, 2 * i], A[2 * n + 1, 2 * i + 1] = wT**2 * phi[i], 2 * xiT * wT * phi[i]
        B[2 * i + 1] = -phi[i]
    A[2 * n, 2 * n + 1] = 1.0
    A[2 * n + 1, 2 * n], A[2 * n + 1, 2 * n + 1] = -(wT**2), -2 * xiT * wT
    B[2 * n + 1] = 1.0 / mT
    return A, B


def test_round_trip_csv_preset_platform(tmp_path):
    m = parse_modes_csv(CSV, "m.csv")
    w = [2 * math.pi * f for f in (0.3, 1.5, 4.0)]
    phi = [-2.0 / 2.0, 3.0 / 3.0, -4.0 / 4.0]  # psi / sqrt(modal mass)
    assert m.w == pytest.approx(w, rel=1e-15) and m.xi == (0.01, 0.02, 0.03)
    assert m.phi == pytest.approx(phi, rel=1e-15)
    assert m.floors["deck"] == pytest.approx([-0.9, 0.8, 0.25], rel=1e-15)
    assert m.tmd_elevation == 90.0 and [z for z, _ in m.legs] == [30.0, 60.0]
    plat = m.platform(**TMD)
    KT, CT = 500.0 * 1.9**2, 2 * 0.1 * 1.9 * 500.0  # consistent defaults
    assert (plat.KT, plat.CT) == pytest.approx((KT, CT), rel=1e-15)
    jac = tmp_path / "p-jacket.toml"
    jac.write_text(tomli_w.dumps(jacket_document(m, load_template())))
    doc = preset_document(m, plat, name="p", duration_s=60.0, mu=0.8, source=jac.name)
    f = tmp_path / "p.toml"
    f.write_text(tomli_w.dumps(doc))
    pre = load_preset_file(f)
    A, B, D = pre.platform.matrices()
    Ah, Bh = _hand_A(w, [0.01, 0.02, 0.03], phi, 500.0, 1.9, 0.1, KT, CT)
    np.testing.assert_allclose(A, Ah, rtol=1e-14, atol=0)
    np.testing.assert_allclose(B, Bh, rtol=1e-14, atol=0)
    assert D.shape == (8, 3)
    C = pre.platform.output_matrix()
    np.testing.assert_allclose(C[0, 0:6:2], [-0.9, 0.8, 0.25], rtol=1e-15)
    # the wave force's shapes: the imported mass-normalised values at the leg nodes
    _, jacket = load_description(jac)
    psi = jacket.mode_shapes(np.array([0.0, 30.0, 60.0, 90.0]))
    np.testing.assert_allclose(psi[:, 1], [-0.2, 0.3, -0.5], rtol=1e-14)
    np.testing.assert_allclose(psi[:, 3], phi, rtol=1e-14)
    np.testing.assert_array_equal(psi[:, 0], 0.0)
    assert pre.wave_force().jacket.n_modes == 3


def load_template():
    path = resources.files("jacketctl") / "data" / "jacket_paper.toml"
    return parse_toml(path.read_bytes(), "jacket_paper.toml", ValueError)


def test_without_modal_mass_shapes_are_taken_as_normalised():
    text = "mode,omega_rad_s,damping,tmd\n1,2.0,0.01,0.003\n2,9.0,0.01,-0.002\n"
    m = parse_modes_csv(text)
    assert m.phi == (0.003, -0.002) and m.modal_mass == (1.0, 1.0) and m.w == (2.0, 9.0)


@pytest.mark.parametrize("text,needle", [
    ("mode,omega_rad_s,damping,floor:a\n1,2.0,0.01,0.1\n", "missing node: the TMD"),
    ("mode,omega_rad_s,damping,tmd\n2,2.0,0.01,0.1\n", "modes out of order: expected mode 1"),
    ("mode,omega_rad_s,damping,tmd\n1,9.0,0.01,0.1\n2,2.0,0.01,0.1\n",
     "modes out of order: mode 2's frequency"),
    ("mode,omega_rad_s,damping,tmd\n1,2.0,0.01\n", "line 2: 3 values for 4 columns"),
    ("mode,omega_rad_s,damping,tmd,leg@10\n1,2.0,0.01,0.1,0.0\n", "need the TMD's height"),
    ("mode,omega_rad_s,damping,modal_mass_kg,tmd\n1,2.0,0.01,-1,0.1\n", "modal_mass_kg must"),
    ("mode,omega_rad_s,damping,tmd,colour\n1,2.0,0.01,0.1,3\n", "column 'colour': unknown"),
    ("mode,damping,tmd\n1,0.01,0.1\n", "exactly one of the columns omega_rad_s"),
    ("mode,omega_rad_s,damping,tmd\n1,2.0,x,0.1\n", "column 'damping': expected a number"),
])
def test_bad_files_one_line(text, needle):
    with pytest.raises(ModalImportError, match=needle) as e:
        parse_modes_csv(text, "m.csv")
    assert "\n" not in str(e.value) and str(e.value).startswith("m.csv")
