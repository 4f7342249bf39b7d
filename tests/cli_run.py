"""Running the CLI in-process for the tests (``jacketctl.cli.main`` with captured output)."""

from __future__ import annotations

import contextlib
import io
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


def cli_json(*argv):
    """The JSON of ``jacketctl ARGV --json`` outside a test's capsys (module fixtures); the
    exit code must be 0, stderr is discarded."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main([*argv, "--json"]) == 0
    return json.loads(out.getvalue())
