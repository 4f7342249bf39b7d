"""What the CLI's command modules share: the exit-code exceptions, the JSON envelope, the
argument parser class and the parsing of option values, the preset and platform of
``--preset`` / ``--config``, the actuator-limit options, progress lines on stderr.

Standard library only at module level (the light commands import this module): library
modules are imported inside the functions that use them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from collections.abc import Sequence
from typing import Any

from .. import __version__

SCHEMA = 1


# Options whose value may start with '-' (negative numbers): argparse would take
# "-12218,1066,..." for an option, so such values are glued on as "--opt=value".
VALUE_OPTS = ("--gain", "--x0", "--tau", "--window", "--force", "--roots-at", "--tau-max",
               "--duration", "--dt", "--tau-profile", "--delays")


class UserError(Exception):
    """A mistake in what the user asked for: exit 2."""


class ComputationError(Exception):
    """A computation that could not be done for valid input: exit 3."""


def package_version() -> str:
    return __version__


# ---------------------------------------------------------------- JSON output
def dumps(obj: Any) -> str:
    from ..io.jsonsafe import jsonable

    return json.dumps(jsonable(obj), allow_nan=False, indent=2)


def envelope(payload: dict[str, Any]) -> dict[str, Any]:
    return {"schema": SCHEMA, "version": package_version(), **payload}


# ------------------------------------------------------------ option parsing
class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UserError(f"{self.prog}: {message}")


def parse_floats(text: str, what: str, n: int | None = None) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise UserError(f"{what}: {p!r} is not a number") from None
        if not math.isfinite(v):
            raise UserError(f"{what}: {p!r} is not a finite number")
        out.append(v)
    if n is not None and len(out) != n:
        raise UserError(f"{what}: expected {n} comma-separated numbers, got {len(out)}")
    return out


def glue_values(argv: Sequence[str]) -> list[str]:
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        tok = argv[i]
        if tok in VALUE_OPTS and i + 1 < len(argv):
            out.append(f"{tok}={argv[i + 1]}")
            next(it, None)
        else:
            out.append(tok)
    return out


def add_common(p: argparse.ArgumentParser, *, config: bool = True, preset: str = "paper",
            preset_help: str | None = None) -> None:
    """--preset, --config (only where the command reads it) and --json."""
    p.add_argument("--preset", default=preset, metavar="NAME|FILE",
                   help=preset_help or f"built-in parameter set (default: {preset}) or a "
                   "preset file FILE.toml (docs/presets.md), e.g. the one `jacketctl "
                   "calibrate` writes")
    if config:
        p.add_argument("--config", metavar="FILE", help="TOML file with flat keys overriding "
                       "the preset (w1, xi1, wT, mT, KT, ...)")
        add_added_mass_option(p)
    p.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


def add_added_mass_option(p: argparse.ArgumentParser) -> None:
    """--added-mass of the commands that build the platform + wave model."""
    p.add_argument("--added-mass", default=None, choices=("none", "legs"),
                   help="none: the given modal frequencies are the model's (the paper's "
                   "choice); legs: they are dry and the submerged legs' added mass "
                   "(Ca = Cm - 1 of the preset's wave force) lowers them; default: the "
                   "preset's ([wave] added_mass, else none)")


def model_echo(preset) -> dict[str, Any]:
    """The ``added_mass`` key of the JSON outputs
    (:func:`jacketctl.model.presets.added_mass_echo`)."""
    from ..model.presets import added_mass_echo

    return added_mass_echo(preset)


#: --preset help of the commands that need the calibrated wave force and floors.
CALIBRATED_ONLY = ("parameter set (default: paper-calibrated, the calibrated wave force, "
                    "floors and measuring window; 'paper' has none of them and is refused) "
                    "or a preset file FILE.toml with them")


def add_redesign_option(p: argparse.ArgumentParser) -> None:
    """--redesign of the studies that use the shipped DDSFC design (reproduce, delays)."""
    p.add_argument("--redesign", action="store_true",
                   help="design DDSFC anew instead of using the design file shipped with "
                   "jacketctl (its certificate is re-checked either way)")


def add_limit_options(p: argparse.ArgumentParser) -> None:
    """--force-max, --rate-max, --stroke-max (simulate, compare)."""
    p.add_argument("--force-max", default=None, metavar="N",
                   help="actuator force limit |u| <= N (saturation); several actuators: one "
                   "value for all or m comma-separated values, one per actuator")
    p.add_argument("--rate-max", default=None, metavar="N/S",
                   help="actuator force-rate limit |du/dt| <= N/s (several actuators: as "
                   "--force-max)")
    p.add_argument("--stroke-max", default=None, metavar="M",
                   help="TMD stroke limit |zT - xd| <= M (reported when hit; several TMDs: one "
                   "for all, or one per TMD)")


def actuator_limits(args, m: int = 1):
    """The ActuatorLimits of --force-max / --rate-max / --stroke-max (None: none given).
    With m actuators each takes one value (every channel / TMD) or m comma values (a tuple,
    one per channel; --stroke-max: one per TMD)."""
    lim: list[Any] = [parse_scalar(v, name, positive=True) if m == 1 or v is None
                      or "," not in v else _per_channel(v, name, m)
                      for v, name in ((args.force_max, "--force-max"),
                                      (args.rate_max, "--rate-max"),
                                      (args.stroke_max, "--stroke-max"))]
    if all(v is None for v in lim):
        return None
    from ..controllers import ActuatorLimits

    return ActuatorLimits(force_max=lim[0], rate_max=lim[1], stroke_max=lim[2])


def _per_channel(text: str, what: str, m: int) -> tuple[float, ...]:
    vals = parse_floats(text, what)
    if len(vals) != m:
        raise UserError(f"{what}: one value for every actuator or {m} comma-separated values "
                        f"(one per actuator), got {len(vals)}")
    bad = [v for v in vals if v <= 0]
    if bad:
        raise UserError(f"{what}: must be > 0, got {bad[0]:g}")
    return tuple(vals)


def parse_delays(text: str, m: int) -> list[float]:
    """--delays T1,..,Tm: one delay per actuator channel, s (simulate, freq, spectral):
    exactly m finite numbers >= 0, else a one-line :class:`UserError`."""
    vals = parse_floats(text, "--delays")
    if len(vals) != m:
        raise UserError(f"--delays: expected {m} delay{'s' if m > 1 else ''} (one per "
                        f"actuator channel), got {len(vals)}")
    if any(t < 0 for t in vals):
        raise UserError(f"--delays: delays must be >= 0, got {text}")
    return vals


def parse_scalar(text: str | None, what: str, *, positive: bool = False,
            nonnegative: bool = False) -> float | None:
    if text is None:
        return None
    (v,) = parse_floats(text, what, 1)
    if positive and v <= 0:
        raise UserError(f"{what}: must be > 0, got {v:g}")
    if nonnegative and v < 0:
        raise UserError(f"{what}: must be >= 0, got {v:g}")
    return v


#: Finest bisection tolerance on a delay, s: finer ones cannot end (a bisection stops at
#: the float spacing of the delay, far above 1e-300) or cost solves for digits the LMI
#: solvers (~1e-8 relative) do not carry.
MIN_TOL = 1e-6


def parse_tolerance(text: str) -> float:
    tol = parse_scalar(text, "--tol", positive=True)
    if tol < MIN_TOL:
        raise UserError(f"--tol: must be >= {MIN_TOL:g} s (the finest delay resolution "
                        f"the bisection resolves), got {tol:g}")
    return tol


# ------------------------------------------------------ preset, platform, gain
#: The commands that take a platform with several actuators (named in refusals).
SEVERAL_ACTUATORS = ("model, margin, certify, verify, design, simulate, freq, spectral, compare, "
                     "sweep and the Python API")


def load_platform(args, *, actuators: bool = False):
    """(preset, platform, warnings) of --preset, --config, --added-mass: the preset as
    resolved (:func:`jacketctl.model.presets.resolve_preset`), its platform the model's.
    A platform with several actuators (TMDs) is refused unless the command handles them
    (``actuators``)."""
    from ..model.presets import get_preset, resolve_platform, resolve_preset

    get_preset(args.preset)  # an unknown preset or a bad file fails first
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        preset = resolve_preset(args.preset, args.config, getattr(args, "added_mass", None))
        plat = resolve_platform(preset)  # the resolved preset's own platform
        plat.check_consistency()
    msgs = [str(w.message) for w in caught]
    if plat.n_actuators > 1 and not actuators:
        command = getattr(args, "command", None) or "this command"
        raise UserError(f"--preset {args.preset}: a platform with {plat.n_actuators} "
                        f"actuators (TMDs); `jacketctl {command}` takes one actuator so far "
                        f"({SEVERAL_ACTUATORS} take several)")
    for m in msgs:
        print(f"jacketctl: warning: {m}", file=sys.stderr)
    return preset, plat, msgs


#: Largest magnitude of a gain or initial-state entry: beyond it the products the analyses
#: and the divergence test form (B K, K x, 1e6 |x0|, squares) overflow double precision.
MAX_MAGNITUDE = 1e100


def bounded(values, what: str):
    import numpy as np

    if np.max(np.abs(values), initial=0.0) > MAX_MAGNITUDE:
        raise UserError(f"{what}: entries above {MAX_MAGNITUDE:g} in magnitude overflow "
                        "double precision in the analyses")
    return values


def read_gain(spec: str, n: int, m: int = 1):
    """--gain for n states and m actuators: (n,), or (m, n) from a gain file for m > 1."""
    from ..io.gains import parse_gain

    return bounded(parse_gain(spec, n, m), "gain")


def gain_lines(K, indent: str = "  ") -> list[str]:
    """The text lines of a gain: ``K = [k1, ...]`` for one actuator's row (n,), else one
    ``actuator i: [...]`` line per row of the (m, n) matrix (u_i = K_i x, N per unit state)."""
    import numpy as np

    K = np.asarray(K, dtype=float)
    if K.ndim == 1:
        return [indent + "K = [" + ", ".join(f"{k:.6g}" for k in K) + "]"]
    return [f"{indent}K ({K.shape[0]} x {K.shape[1]}, one row per actuator):"] + [
        f"{indent}  actuator {i + 1}: [" + ", ".join(f"{k:.6g}" for k in row) + "]"
        for i, row in enumerate(K)]


def stderr_log(message: str) -> None:
    """Progress of a long command: one line on stderr (stdout stays for the result)."""
    print(f"jacketctl: {message}", file=sys.stderr, flush=True)


def refuse_uncalibrated(command: str, preset: str) -> None:
    """reproduce and delays need the calibrated wave force, floors and window, and one
    actuator (the source's studies: its published gain, its tables)."""
    if preset == "paper":
        raise UserError(f"{command}: --preset paper has no calibrated wave force, floors or "
                        "measuring window; use paper-calibrated (the default)")
    from ..model.presets import get_preset, resolve_preset

    get_preset(preset)  # an unknown preset or a bad file fails first, as everywhere
    m = resolve_preset(preset, None).platform.n_actuators
    if m > 1:
        raise UserError(f"{command}: --preset {preset}: a platform with {m} actuators (TMDs); "
                        f"`jacketctl {command}` is the source's one-actuator study "
                        f"({SEVERAL_ACTUATORS} take several)")


class Progress:
    """Progress on stderr: one updating line on a terminal; when stderr is piped, a line
    at most every ``every_s`` seconds (so a log stays short). stdout is never touched."""

    def __init__(self, enabled: bool, label: str, every_s: float = 5.0) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.label = label
        self.every_s = every_s
        self._last = -math.inf
        self._open = False

    def line(self, text: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            print(f"\r{self.label}: {text}", end="", file=sys.stderr, flush=True)
            self._open = True
        elif time.monotonic() - self._last >= self.every_s:
            self._last = time.monotonic()
            print(f"jacketctl: {self.label}: {text}", file=sys.stderr, flush=True)

    def __call__(self, it: int, objective: float, residual: float) -> None:
        self.line(f"iteration {it:4d}  objective {objective:.6e}  residual {residual:.3e}")

    def close(self) -> None:
        if self._open:
            print(file=sys.stderr)
            self._open = False
