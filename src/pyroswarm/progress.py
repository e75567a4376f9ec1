"""Progress bars on stderr (rich), shared by the CLI and the long-running library calls it drives."""

from __future__ import annotations

import sys


def log(msg: str) -> None:
    """A log line of a command: on stderr, where results never go."""
    print(msg, file=sys.stderr)


class _Quiet:
    """The part of rich's Progress that pyroswarm uses, doing nothing. Where stderr is not a terminal
    rich draws no live bar anyway, and not importing it saves a short command a third of its start-up
    (docs/fire.md, "Start-up")."""

    is_terminal = False

    def __enter__(self) -> _Quiet:
        return self

    def __exit__(self, *exc) -> bool:
        return False

    @property
    def console(self) -> _Quiet:
        return self

    def add_task(self, description: str, total: float | None = None, **fields) -> int:
        return 0

    def advance(self, task: int, advance: float = 1) -> None:
        pass

    def update(self, task: int, **fields) -> None:
        pass


class _Terminal:
    """The bar's stderr: once the terminal is gone (hung up: writes fail with EIO), what the bar writes
    is dropped, so that neither its refresh nor its clean-up on the way out of an interrupted command
    raises in place of the interrupt."""

    def __init__(self, stream):
        self._stream = stream
        self.gone = False

    def write(self, text: str) -> int:
        if not self.gone:
            try:
                return self._stream.write(text)
            except (OSError, ValueError):
                self.gone = True
        return len(text)

    def flush(self) -> None:
        if not self.gone:
            try:
                self._stream.flush()
            except (OSError, ValueError):
                self.gone = True

    def __getattr__(self, name: str):  # isatty, fileno, encoding: the stream's
        return getattr(self._stream, name)


def progress_bar():
    """A transient rich Progress on stderr: description, bar, done/total, elapsed and remaining time;
    a silent stand-in when stderr is not a terminal."""
    try:
        tty = sys.stderr.isatty()
    except (OSError, ValueError, AttributeError):  # closed or replaced
        tty = False
    if not tty:
        return _Quiet()
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(file=_Terminal(sys.stderr)),
        transient=True,
    )
