"""The TOML form of the modal import (jacketctl.model.modal_import.parse_modes_toml): the same
content as the CSV form gives the same ModalData; the same one-line errors."""

from pathlib import Path

import pytest

from jacketctl.model.modal_import import (
    ModalImportError,
    parse_modes_toml,
    read_modes,
    read_modes_csv,
)

DATA = Path(__file__).parents[1] / "_data"

OK = """
[[modes]]
mode = 1
frequency_hz = 0.3
damping = 0.01
modal_mass_kg = 4.0
shape = { "tmd@90" = -2.0, "floor:deck" = -1.8, "leg@30" = -0.4 }
[[modes]]
mode = 2
frequency_hz = 1.5
damping = 0.02
modal_mass_kg = 9.0
shape = { "tmd@90" = 3.0, "floor:deck" = 2.4, "leg@30" = 0.9 }
"""


def test_toml_equals_csv():
    a = read_modes(DATA / "modes4.toml")
    b = read_modes_csv(DATA / "modes4.csv")
    assert a == b
    assert read_modes(DATA / "modes4.csv") == b  # the extension picks the reader
    m = parse_modes_toml(OK, "m.toml")
    assert m.phi == pytest.approx((-1.0, 1.0), rel=1e-15)  # psi / sqrt(modal mass)
    assert m.floors["deck"] == pytest.approx((-0.9, 0.8), rel=1e-15)
    assert m.legs[0][0] == 30.0 and m.tmd_elevation == 90.0


def _bad(old, new, count=1):
    assert old in OK
    return OK.replace(old, new, count)


@pytest.mark.parametrize("text,needle", [
    (_bad('"tmd@90" = -2.0, ', ""), "missing node: the TMD"),
    (_bad("mode = 2", "mode = 3"), r"modes\[1\]: modes out of order: expected mode 2"),
    (_bad("frequency_hz = 1.5", "frequency_hz = 0.1"), "modes out of order: mode 2's freq"),
    (_bad(', "leg@30" = 0.9', ""), r"modes\[1\]: inconsistent sizes: .*missing leg@30"),
    (_bad("modal_mass_kg = 9.0\n", ""), r"inconsistent sizes: .*missing modal_mass_kg"),
    (_bad("modal_mass_kg = 9.0", "modal_mass_kg = 0.0"), "modal_mass_kg must be > 0"),
    (_bad("damping = 0.02", 'damping = "x"'), r"modes\[1\]\.damping: expected a number"),
    (_bad('"leg@30" = 0.9', '"leg@30" = true'), r"shape\.'leg@30': expected a number"),
    (_bad("damping = 0.02", "dampin = 0.02"), r"modes\[1\]\.dampin: unknown key"),
    (_bad('"floor:deck" = -1.8', '"colour" = 1.0'), "column 'colour': unknown"),
    ('schema = "jacketctl.modes/2"\n' + OK, "schema: expected"),
    ("[modes]\nmode = 1\n", "no mode rows"),
    ("modes = [", "not valid TOML"),
])
def test_bad_toml_one_line(text, needle):
    with pytest.raises(ModalImportError, match=needle) as e:
        parse_modes_toml(text, "m.toml")
    assert "\n" not in str(e.value) and str(e.value).startswith("m.toml")


def test_missing_toml_file(tmp_path):
    with pytest.raises(ModalImportError, match="not found"):
        read_modes(tmp_path / "none.toml")
