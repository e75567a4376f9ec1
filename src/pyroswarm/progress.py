"""Progress bars on stderr (rich), shared by the CLI and the long-running library calls it drives."""

from __future__ import annotations


def progress_bar():
    """A transient rich Progress on stderr: description, bar, done/total, elapsed time."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=True)
