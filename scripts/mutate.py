#!/usr/bin/env python
"""Targeted mutation testing: plant known bugs, check that the tests covering them fail.

Run by hand from the repository root (not part of the test suite)::

    python scripts/mutate.py                   # every mutant, table on stdout
    python scripts/mutate.py --only rk4-weight --only flag-rtol
    python scripts/mutate.py --json out.json --update-readme

Each mutant is a list of exact text edits (file, original snippet, replacement) and the
tests that must catch it. For each mutant the script copies ``src/``, ``tests/`` and
``pyproject.toml`` into a fresh temporary directory, applies the edits there (the working
tree is never modified), and runs ``pytest -x -q`` on the covering tests with
``PYTHONPATH`` at the copy's ``src`` (so neither the working tree nor an installed
package is what is tested) and fresh numba / design caches (so a mutated jitted kernel is
recompiled and no design computed by the unmutated code is reused).

Outcomes: ``caught`` (the tests fail), ``survived`` (they pass), ``timeout`` (they do
not finish within ``--timeout``: not counted as caught, a slow mutant is not a detected
one), ``not-applied`` (an original snippet no longer occurs exactly as often as expected,
or the mutated file does not compile: the table must be updated, a mutant must not rot
silently), ``error`` (pytest could not run the tests: collection or usage error).
Before the mutants, the same tests run once on the unmutated copy (``baseline``): they
must pass, or no result means anything.

Exit status: 0 when every mutant is caught, 1 when one survived, timed out or did not apply,
2 when the baseline fails or the setup is broken.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
BEGIN, END = "<!-- mutation:begin -->", "<!-- mutation:end -->"
SCHEMA, VERSION = 1, "1"


@dataclass(frozen=True)
class Edit:
    """Replace ``old`` by ``new`` in ``path`` (relative to the repository root); ``old``
    must occur exactly ``count`` times (all occurrences are replaced)."""

    path: str
    old: str
    new: str
    count: int = 1


@dataclass(frozen=True)
class Mutant:
    name: str
    what: str
    edits: tuple[Edit, ...]
    tests: tuple[str, ...]  # pytest node ids or files (relative to the repository root)


COND = "src/jacketctl/synthesis/conditions.py"
LKF = "src/jacketctl/synthesis/lkf.py"
TVD = "src/jacketctl/synthesis/tvd.py"
CERT = "src/jacketctl/synthesis/certificates.py"
SIM = "src/jacketctl/simulation/kernel.py"
REP = "src/jacketctl/studies/reproduce.py"
DLY = "src/jacketctl/analysis/margin.py"
SBD = "src/jacketctl/studies/simbound.py"
LMO = "src/jacketctl/model/linear_morison.py"
SEA = "src/jacketctl/controllers/seastate.py"
PLAT = "src/jacketctl/model/platform.py"
# The search's upper end: 2 x the exact margin; the mutant stops it at the margin itself.
CAP = "hi0 = tau_hi if tau_hi is not None else (None if dm is None else 2.0 * dm)"
CAPPED = "hi0 = tau_hi if tau_hi is not None else dm"
COND_TESTS = ("tests/synthesis/test_soundness.py", "tests/synthesis/test_conditions.py")

MUTANTS: tuple[Mutant, ...] = (
    # --- Wirtinger / Bessel-Legendre coefficients (x4). Each is planted consistently in
    # the numpy form (conditions.py, the independent check) and the cvxpy form (lkf.py:
    # analysis and synthesis), so the test that the two forms agree cannot see it: only
    # tests of what the conditions certify can.
    Mutant("wirtinger-c1-v0",
           "Wirtinger term c_1 = x + x_h - 2 v_0 -> x + x_h - v_0 (numpy and cvxpy forms)",
           (Edit(COND, "(1.0, 1.0, -2.0, 0.0)", "(1.0, 1.0, -1.0, 0.0)"),
            Edit(LKF, 'c.append(E["x"] + E["xh"] - 2 * E["v0"])',
                 'c.append(E["x"] + E["xh"] - 1 * E["v0"])')),
           COND_TESTS),
    Mutant("bessel-legendre-c2-v1",
           "Bessel-Legendre term c_2 = x - x_h - 6 v_1 -> x - x_h - 3 v_1 (both forms)",
           (Edit(COND, "(1.0, -1.0, 0.0, -6.0)", "(1.0, -1.0, 0.0, -3.0)"),
            Edit(LKF, 'c.append(E["x"] - E["xh"] - 6 * E["v1"])',
                 'c.append(E["x"] - E["xh"] - 3 * E["v1"])')),
           COND_TESTS),
    Mutant("bessel-legendre-c2-xh",
           "Bessel-Legendre term c_2 = x - x_h - 6 v_1 -> x + x_h - 6 v_1 (both forms)",
           (Edit(COND, "(1.0, -1.0, 0.0, -6.0)", "(1.0, 1.0, 0.0, -6.0)"),
            Edit(LKF, 'c.append(E["x"] - E["xh"] - 6 * E["v1"])',
                 'c.append(E["x"] + E["xh"] - 6 * E["v1"])')),
           COND_TESTS),
    Mutant("legendre-weights",
           "Bessel weights (2k + 1) -> (3k + 1), Jensen's k = 0 kept (both forms)",
           (Edit(COND, "M[sa, sb] -= (2 * k + 1) * a * b * R",
                 "M[sa, sb] -= (3 * k + 1) * a * b * R"),
            Edit(LKF, "- (2 * k + 1) * (c.T @ R", "- (3 * k + 1) * (c.T @ R", count=2)),
           COND_TESTS),
    # --- the certified-delay search
    Mutant("margin-cap-restored",
           "certified-delay bisection capped at the exact margin (lkf and tvd)",
           (Edit(LKF, CAP, CAPPED), Edit(TVD, CAP, CAPPED)),
           ("tests/synthesis/test_soundness.py", "tests/synthesis/test_conditions.py",
            "tests/simulation/test_delay_profiles.py")),
    Mutant("ddsfc-check-at-half-tau",
           "check_ddsfc builds (22) at tau / 2",
           (Edit(CERT, "M = lmi22(A, B, D, K, P, Q, R, tau, mu)",
                 "M = lmi22(A, B, D, K, P, Q, R, tau / 2, mu)"),),
           ("tests/synthesis/test_certificates.py", "tests/cli/test_cli_certify.py")),
    # --- reproduce / delays rules
    Mutant("flag-rtol",
           "reproduce: rows flagged beyond 50 % instead of 5 % of the source",
           (Edit(REP, "FLAG_RTOL = 0.05", "FLAG_RTOL = 0.5"),),
           ("tests/studies/test_reproduce.py::test_rows_beyond_5_percent_of_the_source_are_flagged",)),
    Mutant("sim-bound-rtol",
           "simulated bound (reproduce, delays) within 30 % instead of 10 % of tau = 0",
           (Edit(SBD, "SIM_BOUND_RTOL = 0.10", "SIM_BOUND_RTOL = 0.30"),),
           ("tests/studies/test_delay_conditions.py", "tests/studies/test_simbound.py")),
    # --- simulator kernel
    Mutant("rk4-weight",
           "RK4 update k1 + 2 k2 + 2 k3 + k4 -> k1 + 3 k2 + 2 k3 + k4",
           (Edit(SIM, "ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i]",
                 "ks[0, i] + 3.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i]"),),
           ("tests/simulation/test_kernel.py",)),
    Mutant("hermite-jump-side",
           "delayed-input interpolant on the step starting at t = tau uses x'(tau-) "
           "(before the jump of u) instead of x'(tau+)",
           (Edit(SIM, "d0 = kfl[p, c]\n",
                 "d0 = kfr[p - 1, c] if p == idx_tau[c] else kfl[p, c]\n"),),
           ("tests/simulation/test_kernel.py",)),
    Mutant("predictor-implicit-term",
           "predictor law (P): the implicit own term W[L, 0] u_k dropped",
           (Edit(SIM, "    return acc / (1.0 - W[L, 0])", "    return acc"),),
           ("tests/controllers/test_predictor.py",)),
    # --- exact delay margin
    Mutant("margin-crossing-direction",
           "delay margin: crossings where |L| (|lambda_i| for m inputs) increases through 1 taken "
           "as destabilising",
           (Edit(DLY, "per_freq.append((w, phase / w, _TWO_PI / w, dg < 0.0))",
                 "per_freq.append((w, phase / w, _TWO_PI / w, dg > 0.0))", count=2),),
           ("tests/analysis/test_margin.py", "tests/analysis/test_margin_mimo.py")),
    # --- spectral (stochastic) sea-state analysis and the RAO
    Mutant("spectral-velocity-selector",
           "equivalent drag damping on the sum of all modal velocities (S_v filled as a block, "
           "the bug found in issue 12)",
           (Edit(LMO, "S[np.arange(n_modes), 2 * np.arange(n_modes) + 1] = 1.0",
                 "S[np.arange(n_modes)[:, None], 1 : 2 * n_modes : 2] = 1.0"),),
           ("tests/controllers/test_rao.py",)),
    Mutant("spectral-surface-ignored",
           "the spectral method ignores kinematics_above_swl instead of refusing it",
           (Edit(SEA, '    require_mean_level(base, "spectral")  # no surface term in the '
                 'linearisation\n', ""),),
           ("tests/controllers/test_rao.py",)),
    # --- several actuators (issue 14): each only changes what m > 1 computes
    Mutant("mimo-kron-sign",
           "MIMO margin: the Kronecker matrix's coupling block -K (x) B -> +K (x) B",
           (Edit(DLY, "[-np.kron(K, B), -np.kron(eye_m, A)]",
                 "[np.kron(K, B), -np.kron(eye_m, A)]"),),
           ("tests/analysis/test_margin_mimo.py",)),
    Mutant("mimo-stroke-row",
           "stroke_matrix: every TMD's stroke measured on the first TMD's displacement",
           (Edit(PLAT, "S[t, 2 * self.n_modes + 2 * t] = 1.0", "S[t, 2 * self.n_modes] = 1.0"),),
           ("tests/model/test_platform_mimo.py",)),
    Mutant("mimo-channel-onset",
           "kernel mesh: every channel's delayed input switched on at the largest delay",
           (Edit(SIM, "for t in tau], dtype=np.int64)",
                 "for t in [max(tau)] * len(tau)], dtype=np.int64)"),),
           ("tests/simulation/test_kernel_mimo.py",)),
    Mutant("mimo-gain-reshape",
           "certificates: B K with K (m, n) reshaped to (n, m) and transposed (m = 1 unchanged)",
           (Edit(CERT, "return B @ np.asarray(K, dtype=float).reshape(B.shape[1], B.shape[0])",
                 "return B @ np.asarray(K, dtype=float).reshape(B.shape[0], B.shape[1]).T"),),
           ("tests/synthesis/test_certificates_mimo.py",)),
)


# ------------------------------------------------------------------ running
def _copy_tree(dst: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", ".hypothesis",
                                    "*.egg-info")
    for d in ("src", "tests"):
        shutil.copytree(ROOT / d, dst / d, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", dst / "pyproject.toml")


def _apply(m: Mutant, dst: Path) -> list[str]:
    """Apply the edits of ``m`` in the copy ``dst``; return the problems (empty: applied)."""
    problems = []
    for e in m.edits:
        f = dst / e.path
        if e.old == e.new:
            problems.append(f"{e.path}: replacement equals the original")
            continue
        text = f.read_text() if f.exists() else ""
        found = text.count(e.old)
        if found != e.count:
            problems.append(f"{e.path}: snippet {e.old!r} found {found} times, "
                            f"expected {e.count}")
            continue
        f.write_text(text.replace(e.old, e.new))
    if not problems:
        for path in sorted({e.path for e in m.edits}):
            r = subprocess.run([sys.executable, "-m", "py_compile", str(dst / path)],
                               capture_output=True, text=True)
            if r.returncode != 0:
                problems.append(f"{path}: mutated file does not compile: {r.stderr.strip()}")
    return problems


def _env(dst: Path, scratch: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(dst / "src")
    env["NUMBA_CACHE_DIR"] = str(scratch / "numba")  # a mutated kernel is compiled afresh
    env["JACKETCTL_CACHE"] = str(scratch / "jacketctl")  # no design from unmutated code
    env["XDG_CACHE_HOME"] = str(scratch / "xdg")
    env["MPLBACKEND"] = "Agg"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("PYTEST_ADDOPTS", None)
    return env


def _pytest(dst: Path, tests: Sequence[str], env: dict[str, str],
            timeout: float) -> tuple[str, int | None, float, str, list[str]]:
    """Run pytest in the copy; (outcome, return code, seconds, last output lines, failed
    test ids)."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "--no-header", *tests]
    t0 = time.perf_counter()
    # own process group: a timeout or Ctrl-C ends pytest and whatever it started
    p = subprocess.Popen(cmd, cwd=dst, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        return "timeout", None, time.perf_counter() - t0, _tail(out), []
    except BaseException:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        raise
    dt = time.perf_counter() - t0
    # pytest: 0 all passed, 1 some failed; 2-5 interrupted/internal/usage/no tests
    outcome = {0: "passed", 1: "failed"}.get(p.returncode, "error")
    failed = re.findall(r"^FAILED (\S+)", out or "", re.M)
    return outcome, p.returncode, dt, _tail(out), failed


def _tail(out: str, n: int = 6) -> str:
    lines = [ln for ln in (out or "").splitlines() if ln.strip()]
    return "\n".join(lines[-n:])


def _check_import(dst: Path, env: dict[str, str]) -> None:
    r = subprocess.run([sys.executable, "-c", "import jacketctl; print(jacketctl.__file__)"],
                       cwd=dst, env=env, capture_output=True, text=True)
    got = Path(r.stdout.strip()).resolve() if r.returncode == 0 else None
    if got is None or not got.is_relative_to((dst / "src").resolve()):
        raise SystemExit(f"mutate.py: jacketctl is not imported from the copy "
                         f"({r.stdout.strip() or r.stderr.strip()})")


def run_mutant(m: Mutant, timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix=f"mut-{m.name}-") as tmp:
        dst, scratch = Path(tmp) / "repo", Path(tmp) / "scratch"
        _copy_tree(dst)
        problems = _apply(m, dst)
        row = {"name": m.name, "what": m.what, "files": sorted({e.path for e in m.edits}),
               "tests": list(m.tests)}
        if problems:
            return {**row, "status": "not-applied", "seconds": 0.0, "detail": problems}
        env = _env(dst, scratch)
        _check_import(dst, env)
        outcome, code, dt, tail, failed = _pytest(dst, m.tests, env, timeout)
    status = {"failed": "caught", "passed": "survived"}.get(outcome, outcome)
    return {**row, "status": status, "seconds": round(dt, 1), "pytest_returncode": code,
            "failed_tests": failed, "detail": tail}


def run_baseline(mutants: Sequence[Mutant], timeout: float) -> dict:
    tests = list(dict.fromkeys(t for m in mutants for t in m.tests))
    with tempfile.TemporaryDirectory(prefix="mut-baseline-") as tmp:
        dst, scratch = Path(tmp) / "repo", Path(tmp) / "scratch"
        _copy_tree(dst)
        env = _env(dst, scratch)
        _check_import(dst, env)
        outcome, code, dt, tail, _ = _pytest(dst, tests, env, timeout)
    return {"status": outcome, "seconds": round(dt, 1), "pytest_returncode": code,
            "tests": tests, "detail": tail}


# ------------------------------------------------------------------ reporting
CAUGHT = ("caught",)


def _commit() -> str | None:
    try:
        r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                           capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src", "tests",
                                "scripts"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return r.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return None


def markdown(result: dict) -> str:
    rows = result["mutants"]
    n_caught = sum(r["status"] in CAUGHT for r in rows)
    base = result["baseline"]
    base_s = "" if base["seconds"] is None else f", {base['seconds']:.0f} s"
    lines = [
        f"Last run: **{n_caught}/{len(rows)} mutants caught**, "
        f"{result['total_seconds'] / 60:.1f} min in all (baseline {base['status']}{base_s}; "
        f"load average {result['load_average_at_start']} on {result['cpus']} CPUs at the "
        f"start), commit {result['commit'] or 'unknown'}.",
        "",
        "| mutant | planted bug | tests run | result | s |",
        "|---|---|---|---|---:|",
    ]

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    for r in rows:
        files = dict.fromkeys(t.split("::")[0].removeprefix("tests/") for t in r["tests"])
        tests = ", ".join(f"`{f}`" for f in files)
        res = r["status"]
        if r.get("failed_tests"):  # the first test that failed (-x: usually the only one)
            res += f" by `{r['failed_tests'][0].split('::', 1)[-1]}`"
        lines.append(f"| `{r['name']}` | {cell(r['what'])} | {tests} | {cell(res)} | "
                     f"{r['seconds']:.0f} |")
    return "\n".join(lines)


def update_readme(block: str, path: Path = README) -> None:
    text = path.read_text()
    pat = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if len(pat.findall(text)) != 1:
        raise SystemExit(f"mutate.py: {path.name} needs exactly one {BEGIN} ... {END} block")
    path.write_text(pat.sub(lambda _: f"{BEGIN}\n{block}\n{END}", text))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="run only this mutant (repeatable)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--timeout", type=float, default=600.0,
                    help="seconds per pytest run (default 600)")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the unmutated run of the covering tests")
    ap.add_argument("--json", metavar="PATH", help="write the result as JSON to PATH")
    ap.add_argument("--update-readme", action="store_true",
                    help="rewrite the README block between the mutation markers "
                         "(only with all mutants and the baseline)")
    a = ap.parse_args(argv)

    if a.list:
        for m in MUTANTS:
            print(f"{m.name:34s} {m.what}")
        return 0
    chosen = list(MUTANTS)
    if a.only:
        unknown = set(a.only) - {m.name for m in MUTANTS}
        if unknown:
            print(f"mutate.py: unknown mutant(s): {', '.join(sorted(unknown))}",
                  file=sys.stderr)
            return 2
        chosen = [m for m in MUTANTS if m.name in a.only]
    if a.update_readme and (a.only or a.no_baseline):
        print("mutate.py: --update-readme records complete runs only "
              "(no --only, no --no-baseline)", file=sys.stderr)
        return 2

    t0 = time.perf_counter()
    load = round(os.getloadavg()[0], 1) if hasattr(os, "getloadavg") else None
    baseline = {"status": "skipped", "seconds": None}
    if not a.no_baseline:
        print("baseline (unmutated) ...", flush=True)
        baseline = run_baseline(chosen, a.timeout)
        print(f"  {baseline['status']} in {baseline['seconds']:.0f} s", flush=True)
        if baseline["status"] != "passed":
            print(baseline["detail"], file=sys.stderr)
            print("mutate.py: the covering tests fail without any mutation", file=sys.stderr)
            return 2
    rows = []
    for m in chosen:
        print(f"{m.name} ...", flush=True)
        r = run_mutant(m, a.timeout)
        rows.append(r)
        print(f"  {r['status']} ({r['seconds']:.0f} s)", flush=True)
        if r["status"] not in CAUGHT:
            detail = r["detail"] if isinstance(r["detail"], str) else "\n".join(r["detail"])
            print("    " + detail.replace("\n", "\n    "), flush=True)
    result = {"schema": SCHEMA, "version": VERSION, "commit": _commit(),
              "total_seconds": round(time.perf_counter() - t0, 1), "baseline": baseline,
              "load_average_at_start": load, "cpus": os.cpu_count(),
              "mutants": rows,
              "all_caught": all(r["status"] in CAUGHT for r in rows)}
    block = markdown(result)
    print()
    print(block)
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    if a.update_readme:
        update_readme(block)
    return 0 if result["all_caught"] else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # pytest's process group is killed, the copies removed
        print("mutate.py: interrupted", file=sys.stderr)
        sys.exit(130)
