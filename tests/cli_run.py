"""Running the CLI in-process for the tests (``jacketctl.cli.main`` with captured output)."""

from __future__ import annotations

import json

from jacketctl.cli import main


def run(capsys, *argv):
    """(exit code, stdout, stderr) of ``jacketctl ARGV``."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv, code=0):
    """The JSON document of ``jacketctl ARGV --json``, whose exit code must be ``code``."""
    c, out, err = run(capsys, *argv, "--json")
    assert c == code, err
    return json.loads(out)
