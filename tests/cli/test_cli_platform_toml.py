"""`jacketctl platform import MODES.toml`: the TOML form of the modal data writes the same
preset (and jacket description) as the CSV form of the same content."""

import json
from pathlib import Path

import jacketctl.cli  # noqa: F401  (this file tests the cli layer)
from cli_run import run, run_json

DATA = Path(__file__).parents[1] / "_data"
TMD = ["--mT", "469.483", "--wT", "1.818", "--xiT", "0.15"]


def test_toml_and_csv_write_the_same_files(capsys, tmp_path):
    files = {}
    for ext in ("csv", "toml"):
        d = tmp_path / ext
        d.mkdir()
        out = d / "my.toml"
        doc = run_json(capsys, "platform", "import", str(DATA / f"modes4.{ext}"), "--out",
                       str(out), *TMD)
        assert doc["n_modes"] == 4
        files[ext] = (out.read_bytes(), (d / "my-jacket.toml").read_bytes())
    # byte for byte, but for the input file's name that the files record
    for a, b in zip(*files.values(), strict=True):
        assert b"modes4.csv" in a
        assert a.replace(b"modes4.csv", b"modes4.toml") == b


def test_toml_errors_exit_2_one_line(capsys, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[[modes]]\nmode = 2\nomega_rad_s = 2.0\ndamping = 0.01\n"
                 'shape = { tmd = 0.1 }\n')
    out = tmp_path / "p.toml"
    code, stdout, err = run(capsys, "platform", "import", str(f), "--out", str(out), *TMD)
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert "modes[0]: modes out of order" in err and not out.exists()
    code, stdout, _ = run(capsys, "platform", "import", str(f), "--out", str(out), *TMD,
                          "--json")
    assert code == 2 and "modes out of order" in json.loads(stdout)["error"]
