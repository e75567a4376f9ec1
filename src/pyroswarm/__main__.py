"""`python -m pyroswarm` = the `pyroswarm` command (the console script calls `run` too)."""

import os
import sys

try:  # the C module: `signal` itself imports enum, which costs a loaded machine 10 ms and more
    import _signal as signal
except ImportError:  # another Python than CPython
    import signal

_EARLY = ("SIGTERM", "SIGHUP")


def _early(signum, frame):
    raise KeyboardInterrupt


_early.pyroswarm_early = True  # main may replace it (under `python -m` this module is __main__)


def run() -> None:
    """The command, with SIGTERM and SIGHUP taken as an interrupt before the CLI's imports (tens of
    milliseconds): a signal that early exits 130 with nothing written, not by the signal. What comes
    before this function (the interpreter's own start, under 20 ms) no program can catch."""
    for name in _EARLY:
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) == signal.SIG_DFL:  # nohup's ignored SIGHUP stays ignored
            signal.signal(sig, _early)
    try:
        from pyroswarm.cli import main
    except KeyboardInterrupt:
        print("pyroswarm: interrupted", file=sys.stderr)
        sys.stderr.flush()
        os._exit(130)
    sys.exit(main())  # main puts its own handlers in place of these


if __name__ == "__main__":
    run()
