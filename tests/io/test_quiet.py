"""Clean stdout: solver output goes to stderr (fd level), Ctrl-C ends the CLI in one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from jacketctl.io.quiet import signal_received, solver_output_to_stderr, stdout_fd

SRC = str(Path(__file__).resolve().parents[2] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}


# About 7 s of compiled kernel on 2 cores (a few hundred MB at most): still running at 1.5 s.
LONG_SIM = ["--duration", "1000", "--preset", "paper-calibrated", "--force", "wave"]


def _wait_until_in_main(p: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until the CLI's main() has taken over SIGINT (blocked in its main thread: bit 2 of
    SigBlk in /proc), so a slow start on a loaded machine is not mistaken for the command."""
    status = Path(f"/proc/{p.pid}/status")
    if not status.exists():  # pragma: no cover - not Linux
        time.sleep(3.0)
        return
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert p.poll() is None, p.communicate()
        try:
            blk = next(ln for ln in status.read_text().splitlines() if ln.startswith("SigBlk"))
        except (OSError, StopIteration):
            blk = "SigBlk: 0"
        if int(blk.split()[1], 16) & (1 << (signal.SIGINT - 1)):
            return
        time.sleep(0.02)
    raise AssertionError("the command did not start")


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=ENV, timeout=120)


def test_in_process_the_redirect_saves_fd_1_and_restores_it():
    assert stdout_fd() == 1 and not signal_received()
    with solver_output_to_stderr():
        saved = stdout_fd()
        assert saved != 1
        with solver_output_to_stderr():  # nested: the outer saved descriptor stays the real one
            assert stdout_fd() == saved
    assert stdout_fd() == 1


def test_redirect_catches_fd1_sys_stdout_and_c_stdio_nested_and_threaded():
    r = _python("""
        import ctypes, os, sys, threading
        from jacketctl.io.quiet import solver_output_to_stderr, stdout_fd
        libc = ctypes.CDLL(None)
        print("before", flush=True)
        def noisy(tag):
            with solver_output_to_stderr():
                os.write(1, f"fd1-{tag}\\n".encode())
                print(f"py-{tag}")
                libc.printf(f"c-{tag} (buffered, no newline)".encode())
        with solver_output_to_stderr():
            assert stdout_fd() != 1
            noisy("outer")
            ts = [threading.Thread(target=noisy, args=(i,)) for i in range(4)]
            for t in ts: t.start()
            for t in ts: t.join()
        assert stdout_fd() == 1
        print("after")
    """)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "before\nafter\n"
    for tag in ("outer", "0", "3"):
        assert f"fd1-{tag}" in r.stderr and f"py-{tag}" in r.stderr and f"c-{tag}" in r.stderr


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "jacketctl", *args], capture_output=True,
                          text=True, env=ENV, timeout=300, **kw)


@pytest.mark.parametrize("kind", ["sfc", "ddsfc"])
def test_design_json_stdout_is_only_json_with_scs(kind):
    extra = ["--tau", "0.05"] if kind == "ddsfc" else []
    r = _cli("design", kind, "--solver", "SCS", *extra, "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)  # nothing but the one JSON document
    assert doc["certified"] is True and doc["schema"] == 1


@pytest.mark.parametrize("args", [
    ["simulate", "--gain", "paper-sfc", "--tau", "0.02", *LONG_SIM],
    ["design", "ddsfc", "--max-tau"],
    ["reproduce", "--out", "{tmp}", "--no-figures"],
], ids=["simulate", "ddsfc-max-tau", "reproduce"])
def test_sigint_exits_130_fast_one_line(args, tmp_path):
    args = [a.replace("{tmp}", str(tmp_path / "rep")) for a in args]
    p = subprocess.Popen([sys.executable, "-m", "jacketctl", *args, "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                         cwd=tmp_path)
    _wait_until_in_main(p)
    time.sleep(1.0)  # 1 s into the command: inside the computation
    assert p.poll() is None, p.communicate()
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    elapsed = time.perf_counter() - t0
    assert p.returncode == 130, err
    assert elapsed < 2.0
    # progress lines of the steps done before may precede it: the report is one last line
    assert err.splitlines()[-1] == "jacketctl: interrupted"
    assert err.count("interrupted") == 1 and "Traceback" not in err
    doc = json.loads(out)
    assert doc["error"] == "interrupted" and doc["schema"] == 1 and "version" in doc
    assert out.count("\n") == 1


def test_sigint_without_json_prints_nothing_on_stdout(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "jacketctl", "simulate", "--gain", "paper-sfc",
                          "--tau", "0.02", *LONG_SIM], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=ENV, cwd=tmp_path)
    _wait_until_in_main(p)
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130 and out == ""
    # one line for the interrupt; before it only the model's one-line warnings (the paper's
    # regular wave is beyond the breaking limit: jacketctl warns, never refuses), and with an
    # empty numba cache the one-line compile notice (jacketctl.io.compilenotice)
    *before, last = err.splitlines()
    assert last == "jacketctl: interrupted" and err.endswith("\n")
    assert all(line.startswith(("jacketctl: warning: ", "jacketctl: compiling "))
               for line in before), err


@pytest.mark.parametrize("blocker", [
    # a C call that does not return to Python for 5 s (ctypes releases the GIL)
    "libc.sleep(5)",
    # a library that installs its own SIGINT handler while it runs, as SCS does
    "signal.signal(signal.SIGINT, lambda *a: None); [libc.usleep(10000) for _ in range(500)]",
    # the interrupt lands in a C callback, whose exception Python can only print
    "f = ctypes.CFUNCTYPE(None)(lambda: [0 for _ in iter(lambda: time.sleep(1e-3), 1)]); "
    "f(); time.sleep(5)",
    # a library unblocks SIGINT in the main thread (multiprocessing's resource tracker)
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); time.sleep(5)",
    # ... and the main thread is in a long C computation (GIL released, no signal checks)
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); "
    "hashlib.pbkdf2_hmac('sha256', b'x', b'y', 30_000_000)",
    # ... and then a solver section installs its own handler
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); "
    "ctx = solver_output_to_stderr(); ctx.__enter__(); "
    "signal.signal(signal.SIGINT, lambda *a: None); [libc.usleep(10000) for _ in range(500)]",
], ids=["blocking-c-call", "solver-own-handler", "in-a-callback", "unblocked",
        "unblocked-in-c", "unblocked-then-solver"])
def test_interrupt_policy_ends_within_deadline(blocker):
    code = textwrap.dedent(f"""
        import ctypes, hashlib, signal, sys, time
        from jacketctl.io.quiet import (exit_interrupted, interrupt_exits, report_interrupt,
                                     signal_received, solver_output_to_stderr)
        libc = ctypes.CDLL(None)
        try:
            with interrupt_exits(True, "test"):
                print("ready", file=sys.stderr, flush=True)
                {blocker}
        except KeyboardInterrupt:  # as jacketctl.cli.main does
            report_interrupt(True, "test")
            if signal_received():
                exit_interrupted()
            sys.exit(130)
        print("not interrupted")
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    assert p.stderr.readline() == "ready\n"
    time.sleep(0.2)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert time.perf_counter() - t0 < 2.0
    assert p.returncode == 130
    assert json.loads(out) == {"schema": 1, "version": "test", "error": "interrupted"}
    assert err == "jacketctl: interrupted\n"
