"""Command-line interface: a thin layer over the library.

Exit codes: 0 success, 2 user mistake (bad option, file, gain, preset, value),
3 computation that fails (e.g. a gain that does not stabilise the delay-free loop),
130 interrupted (Ctrl-C: one line on stderr, see :mod:`jacketctl.io.quiet`).
Every command has ``--json`` (strict JSON: non-finite numbers become ``null``);
every JSON object carries ``"schema": 1`` and ``"version"``.

One module per command (``cli/model.py``, ``cli/margin.py``, ..., each with its
``add_parser`` and ``cmd_<name>``) over the shared helpers of :mod:`jacketctl.cli.args`;
this package builds the parser (:func:`build_parser`) and runs a command (:func:`main`).

Heavy modules (numba via ``simulate``, cvxpy via the designs) are imported inside
the commands that use them, so ``--help``, ``model`` and ``margin`` start fast: the command
modules import nothing heavy at module level.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections.abc import Sequence

from ..io import compilenotice
from ..io.quiet import (
    INTERRUPT_EXIT,
    exit_interrupted,
    interrupt_exits,
    report_interrupt,
    signal_received,
)
from ..synthesis.errors import SoundnessError
from . import (
    calibrate,
    certify,
    compare,
    delays,
    design,
    freq,
    margin,
    model,
    platform,
    reproduce,
    simulate,
    spectral,
    sweep,
    verify,
    warmup,
)
from .args import (
    SCHEMA,
    ComputationError,
    Parser,
    UserError,
    dumps,
    envelope,
    glue_values,
    package_version,
)
from .calibrate import cmd_calibrate
from .certify import cmd_certify
from .compare import cmd_compare
from .delays import cmd_delays
from .design import cmd_design
from .freq import cmd_freq
from .margin import cmd_margin
from .model import cmd_model
from .platform import cmd_platform
from .reproduce import cmd_reproduce
from .simulate import cmd_simulate
from .spectral import cmd_spectral
from .sweep import cmd_sweep
from .verify import cmd_verify
from .warmup import cmd_warmup

__all__ = ["SCHEMA", "BROKEN_PIPE_EXIT", "ComputationError", "UserError", "build_parser",
           "main", "cmd_calibrate", "cmd_certify", "cmd_compare", "cmd_delays", "cmd_design",
           "cmd_margin", "cmd_model", "cmd_reproduce", "cmd_simulate", "cmd_sweep",
           "cmd_verify", "cmd_platform", "cmd_freq", "cmd_spectral", "cmd_warmup"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``jacketctl`` and every command (each command module's ``add_parser``);
    light: it imports nothing heavy."""
    parser = Parser(
        prog="jacketctl",
        description="Active vibration control of an offshore jacket platform with an active "
        "TMD whose actuator acts with a time delay (SI units; frequencies in rad/s).",
        epilog="Exit codes: 0 success, 2 user mistake, 3 computation failed, 130 interrupted "
        "(Ctrl-C). Progress goes to stderr; stdout carries only the result.",
    )
    parser.add_argument("--version", action="version", version=f"jacketctl {package_version()}")
    parser.add_argument("--json", dest="global_json", action="store_true",
                        help="as the command's --json (may come before the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    model.add_parser(sub)
    margin.add_parser(sub)
    simulate.add_parser(sub)
    design.add_parser(sub)
    verify.add_parser(sub)
    certify.add_parser(sub)
    calibrate.add_parser(sub)
    delays.add_parser(sub)
    reproduce.add_parser(sub)
    sweep.add_parser(sub)
    compare.add_parser(sub)
    platform.add_parser(sub)
    freq.add_parser(sub)
    spectral.add_parser(sub)
    warmup.add_parser(sub)
    return parser


_COMMANDS = {"compare": cmd_compare,
             "model": cmd_model, "margin": cmd_margin, "simulate": cmd_simulate,
             "reproduce": cmd_reproduce, "verify": cmd_verify, "design": cmd_design,
             "calibrate": cmd_calibrate, "sweep": cmd_sweep}
_COMMANDS["delays"] = cmd_delays
_COMMANDS["certify"] = cmd_certify
_COMMANDS["platform"] = cmd_platform
_COMMANDS["freq"] = cmd_freq
_COMMANDS["spectral"] = cmd_spectral
_COMMANDS["warmup"] = cmd_warmup


def _user_error_types() -> tuple[type[BaseException], ...]:
    # numpy-loading modules: inside the function (the CLI's lean rule, docs/architecture.md)
    from ..io.gains import GainError
    from ..model.forces import ForceError
    from ..model.platform import ParameterError
    from ..model.presets import ConfigError

    return (UserError, GainError, ParameterError, ConfigError, ForceError)


#: Exit code when stdout is closed before the output is written (128 + SIGPIPE, as a shell
#: reports a program ended by a broken pipe).
BROKEN_PIPE_EXIT = 141


def _broken_pipe() -> int:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass
    return BROKEN_PIPE_EXIT


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings of the wave model (outside linear theory's range) as one stderr line."""
    if category.__name__ == "WaveSteepnessWarning":
        print(f"jacketctl: warning: {str(message).splitlines()[0]}", file=sys.stderr)
        return
    _SHOW_WARNING(message, category, filename, lineno, file, line)


_SHOW_WARNING = warnings.showwarning


def main(argv: Sequence[str] | None = None) -> int:
    warnings.showwarning = _one_line_warning
    compilenotice.enable(sys.stderr)  # one line before numba compiles (a cache miss)
    try:
        return _main(argv)
    finally:
        warnings.showwarning = _SHOW_WARNING
        compilenotice.disable()


def _main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    want_json = "--json" in argv
    parser = build_parser()

    try:
        with interrupt_exits(want_json, package_version()):
            args = parser.parse_args(glue_values(argv))
            args.json = getattr(args, "json", False) or args.global_json
            if args.command is None:
                parser.print_help()
                return 2
            payload = _COMMANDS[args.command](args)
    except KeyboardInterrupt:  # Ctrl-C: one line (+ the JSON error), no traceback
        report_interrupt(want_json, package_version())
        if signal_received():  # a real Ctrl-C: end now (see quiet.exit_interrupted)
            exit_interrupted()
        return INTERRUPT_EXIT
    except SystemExit as e:  # --help / --version
        return int(e.code or 0)
    except BrokenPipeError:  # stdout closed early (e.g. `| head`): no traceback
        return _broken_pipe()
    except Exception as e:  # noqa: BLE001 - classify, then one line, no traceback
        if signal_received():
            # a Ctrl-C that a library turned into its own error (numba interrupted in its
            # first compile raises "no compiled object yet"): an interrupt, not a failure
            report_interrupt(want_json, package_version())
            exit_interrupted()
        user = isinstance(e, _user_error_types())
        if not user and not isinstance(e, ComputationError):
            from ..analysis.margin import NotStabilisingError

            if isinstance(e, (NotStabilisingError, SoundnessError)):
                user = False
            elif isinstance(e, ValueError):
                user = True  # library input validation: the user's numbers
            elif isinstance(e, OSError) and e.filename is not None:
                user = True  # a path the user gave cannot be read or written
                e = UserError(f"{e.filename}: {e.strerror}")
            elif os.environ.get("JACKETCTL_TRACEBACK"):
                raise  # a developer asked for the traceback
            else:  # a library's failure (e.g. a solver's): one line, exit 3, never a traceback
                first = str(e).splitlines()[0] if str(e) else ""
                e = ComputationError(f"{type(e).__name__}: {first} (an internal failure; "
                                     "JACKETCTL_TRACEBACK=1 shows where)")
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if not msg.startswith("jacketctl"):
            msg = f"jacketctl: error: {msg}"
        print(msg, file=sys.stderr)
        if want_json:
            print(json.dumps({"schema": SCHEMA, "version": package_version(), "error": msg}))
        return 2 if user else 3
    code = payload.pop("_exit", 0) if isinstance(payload, dict) else 0
    if args.json:
        try:
            if isinstance(payload, list):
                print(dumps([envelope(p) for p in payload]))
            else:
                print(dumps(envelope(payload)))
            sys.stdout.flush()
        except BrokenPipeError:
            return _broken_pipe()
    if code and isinstance(payload, dict) and "error" in payload:  # --json too: one line
        print(f"jacketctl: error: {str(payload['error']).splitlines()[0]}", file=sys.stderr)
    return code
