"""Keep stdout clean: solver chatter goes to stderr, Ctrl-C ends the CLI in one line.

:func:`solver_output_to_stderr` wraps every call into a conic solver. SCS prints through
Python's ``sys.stdout`` and Clarabel (Rust) and other C code write to file descriptor 1
directly, so both are pointed at stderr for the duration of the call: the descriptor is
swapped with :func:`os.dup2` and C's stdio buffers are flushed before it is restored (a
pipe makes ``printf`` buffer, and a buffer flushed later would land on stdout). The swap is
process-global, so it is reference counted under a lock: nested and concurrent (threaded)
solves share one swap, which ends when the last of them leaves.

:func:`interrupt_exits` is the CLI's Ctrl-C policy: SIGINT raises ``KeyboardInterrupt`` in
the main thread (so ``finally`` blocks restore what they changed), and a watchdog thread,
which receives the signal itself (solvers cannot swallow it) and runs even while the main
thread sits in a compiled kernel that released the GIL, ends the process with exit code 130
if it is still alive ``deadline_s`` after the signal. Either way the one report
(:func:`report_interrupt`) is written once: one line on stderr and, with ``--json``, one
JSON object on the real stdout.
"""

from __future__ import annotations

import _thread
import contextlib
import ctypes
import json
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterator

__all__ = ["solver_output_to_stderr", "stdout_fd", "interrupt_exits", "report_interrupt",
           "signal_received", "exit_interrupted", "INTERRUPT_EXIT", "INTERRUPT_MESSAGE"]

#: Exit status of an interrupted command (128 + SIGINT, the shell's convention).
INTERRUPT_EXIT = 130
#: The one stderr line of an interrupted command.
INTERRUPT_MESSAGE = "jacketctl: interrupted"

_lock = threading.RLock()
_depth = 0
_saved_fd: int | None = None  # a duplicate of the real stdout while fd 1 points at stderr
_saved_stdout = None


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)  # every C output stream (NULL: all of them)
    except (OSError, AttributeError):  # pragma: no cover - no C library to ask
        pass


def stdout_fd() -> int:
    """The file descriptor of the process's real stdout (1, or its saved duplicate while
    :func:`solver_output_to_stderr` is active)."""
    with _lock:
        return 1 if _saved_fd is None else _saved_fd


@contextlib.contextmanager
def solver_output_to_stderr() -> Iterator[None]:
    """Send everything written to stdout (fd 1 and ``sys.stdout``) to stderr meanwhile.

    Reentrant and thread-safe (reference counted); a no-op where fd 1 or 2 is not open.
    """
    global _depth, _saved_fd, _saved_stdout
    if _active.is_set() and threading.current_thread() is threading.main_thread():
        # a library may have unblocked SIGINT; a solver's own handler would swallow it
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    with _lock:
        if _depth == 0:
            try:
                sys.stdout.flush()
                _flush_c_stdio()
                saved = os.dup(1)
                os.dup2(2, 1)
            except (OSError, ValueError, AttributeError):
                saved = None
            _saved_fd = saved
            _saved_stdout = sys.stdout
            sys.stdout = sys.stderr
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                with contextlib.suppress(OSError, ValueError, AttributeError):
                    sys.stdout.flush()
                _flush_c_stdio()
                sys.stdout = _saved_stdout
                if _saved_fd is not None:
                    os.dup2(_saved_fd, 1)
                    os.close(_saved_fd)
                _saved_fd = None
                _saved_stdout = None


_reported = threading.Event()
_report_lock = threading.Lock()
_signalled = threading.Event()  # a real SIGINT reached interrupt_exits' watcher


def signal_received() -> bool:
    """True once a real SIGINT has been taken by :func:`interrupt_exits` in this process."""
    return _signalled.is_set()


def exit_interrupted() -> None:
    """End the process now with :data:`INTERRUPT_EXIT` (130), after flushing Python's
    streams. For the CLI after a real Ctrl-C, once ``finally`` blocks have run: the normal
    interpreter exit can take longer (joining worker threads), and after an interrupt
    during the heavy imports it was measured to end by SIGINT (exit status -2) instead of
    130 (5 of 6 runs of ``design ddsfc --max-tau`` interrupted 0.6 s in)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    _stop_resource_trackers()
    os._exit(INTERRUPT_EXIT)


def _stop_resource_trackers() -> None:
    """Kill the resource-tracker helper processes of multiprocessing and loky (process
    pools of sweeps): left alone, they outlive us and print "leaked semaphore" warnings
    on the shared stderr after the one interrupt line."""
    for name in ("multiprocessing.resource_tracker",
                 "joblib.externals.loky.backend.resource_tracker"):
        mod = sys.modules.get(name)
        pid = getattr(getattr(mod, "_resource_tracker", None), "_pid", None)
        if isinstance(pid, int) and pid > 0:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def report_interrupt(json_mode: bool, version: str) -> None:
    """Write the interrupt report once per command (later calls do nothing): the line
    :data:`INTERRUPT_MESSAGE` on stderr and, if ``json_mode``, ``{"schema": 1, "version":
    ..., "error": "interrupted"}`` on the real stdout. Raw ``os.write``: safe from any
    thread, whatever state Python's buffered streams are in."""
    with _report_lock:
        if _reported.is_set():
            return
        _reported.set()
        with contextlib.suppress(OSError):
            os.write(2, (INTERRUPT_MESSAGE + "\n").encode())
        if json_mode:
            doc = json.dumps({"schema": 1, "version": version, "error": "interrupted"})
            with contextlib.suppress(OSError):
                os.write(stdout_fd(), (doc + "\n").encode())


_active = threading.Event()  # inside interrupt_exits: solver sections re-block SIGINT
_arm_lock = threading.RLock()  # reentrant: the signal handler may run inside it


def _arm_watchdog(json_mode: bool, version: str, deadline_s: float) -> None:
    """Once per process: end it ``deadline_s`` (s) from now, whatever the main thread does."""
    with _arm_lock:
        if _signalled.is_set():
            return
        _signalled.set()

    def fire() -> None:
        time.sleep(deadline_s)
        report_interrupt(json_mode, version)
        exit_interrupted()

    threading.Thread(target=fire, name="jacketctl-interrupt-deadline", daemon=True).start()


@contextlib.contextmanager
def interrupt_exits(json_mode: bool, version: str, deadline_s: float = 1.0) -> Iterator[None]:
    """Ctrl-C policy of the CLI around one command (see the module docstring).

    SIGINT is blocked in the calling (main) thread, and so in every thread it starts
    meanwhile, and taken by a watcher thread with :func:`signal.sigwait`: conic solvers
    (SCS) install their own SIGINT handler while they run and would swallow the signal.
    The watcher raises ``KeyboardInterrupt`` in the main thread (the caller reports it with
    :func:`report_interrupt`, then calls :func:`exit_interrupted`); if the process has not
    ended ``deadline_s`` (s) later (the main thread may sit in a compiled kernel or wait for
    one), a watchdog reports and calls ``os._exit(130)``. Some libraries unblock SIGINT in
    the main thread (CPython 3.11's multiprocessing resource tracker does, when a process
    pool starts): a Python-level handler then does the same as the watcher, and every
    :func:`solver_output_to_stderr` section blocks the signal again. A SIGINT ignored at
    start (a background job) stays ignored. Outside the main thread, or where signals
    cannot be masked, it does nothing.
    """
    if (threading.current_thread() is not threading.main_thread()
            or not hasattr(signal, "pthread_sigmask") or not hasattr(signal, "sigwait")):
        yield
        return
    _reported.clear()  # one report per command
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    done = threading.Event()
    got = threading.Event()

    def watch() -> None:
        signal.sigwait({signal.SIGINT})
        got.set()
        if done.is_set():
            return  # woken by the exit below: the command ended
        _arm_watchdog(json_mode, version, deadline_s)
        _thread.interrupt_main(signal.SIGINT)

    def on_sigint(signum, frame) -> None:  # SIGINT unblocked by a library
        _arm_watchdog(json_mode, version, deadline_s)
        raise KeyboardInterrupt

    old_handler = signal.getsignal(signal.SIGINT)
    if old_handler is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, on_sigint)
    old_hook = sys.unraisablehook

    def hook(unraisable) -> None:
        # The KeyboardInterrupt can land in a callback whose exception Python can only
        # print ("Exception ignored in ..."): not a traceback the user should see; the
        # watchdog still ends the process.
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            return
        old_hook(unraisable)

    sys.unraisablehook = hook
    watcher = threading.Thread(target=watch, name="jacketctl-interrupt", daemon=True)
    watcher.start()  # created with SIGINT blocked, as sigwait needs
    # Where a library unblocked SIGINT, the main thread takes it, and runs on_sigint only
    # once it is back in Python: the C-level handler's wakeup byte arms the watchdog now.
    rsock, wsock = socket.socketpair()
    wsock.setblocking(False)
    try:
        old_fd = signal.set_wakeup_fd(wsock.fileno(), warn_on_full_buffer=False)
    except (ValueError, OSError):  # pragma: no cover
        old_fd = None
    sigint_byte = bytes([int(signal.SIGINT)])

    def wake_watch() -> None:
        while True:
            try:
                data = rsock.recv(64)
            except OSError:
                return
            if not data or done.is_set():
                return
            if sigint_byte in data:
                _arm_watchdog(json_mode, version, deadline_s)

    waker = threading.Thread(target=wake_watch, name="jacketctl-interrupt-wakeup",
                             daemon=True)
    waker.start()
    _active.set()
    try:
        yield
    finally:
        _active.clear()
        sys.unraisablehook = old_hook
        done.set()
        if old_fd is not None:
            with contextlib.suppress(ValueError, OSError):
                signal.set_wakeup_fd(old_fd)
        with contextlib.suppress(OSError):
            rsock.shutdown(socket.SHUT_RDWR)
        rsock.close()
        wsock.close()
        # Wake the watcher only while it waits: a signal sent to it later would stay
        # pending on it (blocked) and could end the process at shutdown.
        if not got.is_set() and watcher.is_alive() and watcher.ident is not None:
            with contextlib.suppress(OSError, ValueError):
                signal.pthread_kill(watcher.ident, signal.SIGINT)  # wake sigwait
            watcher.join(timeout=0.5)
        if old_handler is not signal.SIG_IGN and old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
