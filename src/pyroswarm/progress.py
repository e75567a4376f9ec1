"""Progress bars on stderr (rich), shared by the CLI and the long-running library calls it drives."""

from __future__ import annotations

import sys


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


def progress_bar():
    """A transient rich Progress on stderr: description, bar, done/total, elapsed and remaining time;
    a silent stand-in when stderr is not a terminal."""
    if not sys.stderr.isatty():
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

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), console=Console(stderr=True), transient=True)
