"""How the `pyroswarm` process meets the world around it: signals (SIGTERM and SIGHUP take Ctrl-C's
path, a signal after the command ends exits 130 at once), a stdout whose reader is gone, streams whose
encoding cannot print everything. The CLI (`pyroswarm.cli.main`) uses these; nothing here parses
arguments or runs a command."""

from __future__ import annotations

import sys
import time


def caused_by_interrupt(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


# Signals that take Ctrl-C's path. SIGINT keeps Python's own handler: plan.scip stops a running SCIP
# solve on it only while that handler is in place.
SIGNALS = ("SIGTERM", "SIGHUP")
signalled: list[float] = []  # when the signal that started the interrupt came (monotonic s)
REPEAT_S = 2.0  # a repeat within this long of the first is let pass


def terminated(signum, frame):
    """SIGTERM and SIGHUP take Ctrl-C's path: KeyboardInterrupt, the same clean-up, the old output kept.
    A repeat soon after is let pass: raised inside the clean-up, it would cut it short."""
    now = time.monotonic()
    if signalled and now - signalled[-1] < REPEAT_S:
        return
    signalled.append(now)
    raise KeyboardInterrupt


def exit_now(signum, frame):
    """A signal after the command finished (its outputs are complete): exit 130 at once."""
    flush_quietly()
    import os

    os._exit(130)


def say(msg: str) -> None:
    """One line on stderr, if stderr can still take it (after SIGHUP the terminal may be gone)."""
    try:
        print(msg, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def flush_quietly() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass


def stdout_closed() -> int:
    """stdout's reader is gone (`pyroswarm run ... | head -0`): say so on stderr, exit 2. Whatever the
    command wrote to files stays; stdout is pointed at the null device so that Python's own flush at
    exit does not fail again."""
    import os

    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)
    except (OSError, ValueError, AttributeError):
        pass
    say("pyroswarm: stdout closed")
    return 2


def stdout_broken() -> bool:
    """Is stdout a pipe nobody reads any more? (A BrokenPipeError can also come from a worker's pipe.)"""
    import select

    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError, AttributeError):  # stdout replaced in-process: the pipe was another one
        return False
    if not hasattr(select, "poll"):  # Windows: most likely stdout all the same
        return True
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(ev & select.POLLERR for _, ev in poller.poll(0))


def any_encoding() -> None:
    """Printing never fails on the terminal's or the locale's encoding (PYTHONIOENCODING=cp1252, a C
    locale): what it cannot encode is written as a backslash escape."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):  # not a text stream of io's (a test's capture)
            pass


def ending(argv: list[str] | None) -> None:
    """In the process's own run (argv None), once the command is over, ended or interrupted: a signal
    from now on exits 130 at once. The clean-up is done or under way, and a KeyboardInterrupt raised
    now would escape `main` as a traceback."""
    import signal
    import threading

    if argv is not None or threading.current_thread() is not threading.main_thread():
        return
    for name in ("SIGINT", *SIGNALS):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, exit_now)


def ours_to_take(handler) -> bool:
    """A signal's handler main may replace: the default, or the early one `python -m pyroswarm` and
    the console script put in before the imports (`pyroswarm.__main__`)."""
    import signal

    return handler is signal.SIG_DFL or getattr(handler, "pyroswarm_early", False)
