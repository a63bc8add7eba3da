"""The progress bar of the commands that run the pipeline over a source (run, evaluate)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

__all__ = ["frame_progress"]


@contextmanager
def frame_progress(label: str, total: int | None, console: Console) -> Iterator[Callable[[object], None]]:
    """A bar over the frames; yields the ``progress`` callback for ``run_source`` / ``evaluate``."""
    with Progress(
        TextColumn(f"[bold]{label}[/]"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(), console=console, transient=False,
    ) as bar:  # fmt: skip
        task = bar.add_task(label, total=total or None, info="")

        def progress(result: object) -> None:
            n = len(result)  # type: ignore[arg-type]
            bar.update(task, advance=1, info=f"frame {result.frame_index}  tracks {n}")  # type: ignore[attr-defined]

        try:
            yield progress
        finally:
            bar.stop()
