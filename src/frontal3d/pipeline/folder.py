"""The output folder of a run: claimed by one run at a time, never mixed with an earlier run's files.

:func:`claim_output_folder` (what the command line does before it writes anything):

* a path that is a file, or a folder that cannot be made (read-only disk, a name too long), is an
  :class:`~frontal3d.errors.OutputError` naming it;
* a lock file (:data:`LOCK_NAME`, holding the process id) is created exclusively: a second run into
  the same folder at the same time is refused; a lock left by a process that no longer runs is
  taken over with a warning;
* a folder holding files of an earlier run (:data:`OUTPUT_NAMES`) is refused unless ``overwrite``,
  which removes those files (and only those: a user's own files in the folder stay).

Whole files are written by :func:`frontal3d.io.files.write_atomic`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from frontal3d.errors import OutputError
from frontal3d.io.files import output_error

__all__ = ["OUTPUT_NAMES", "LOCK_NAME", "claim_output_folder"]

log = logging.getLogger(__name__)

#: What the commands write into an output folder (``--overwrite`` removes exactly these).
OUTPUT_NAMES: tuple[str, ...] = (
    "tracks.csv", "tracks.csv.partial", "tracks.parquet", "annotated.mp4", "plots", "metrics.json",
    "metrics.md", "estimates.csv", "truth.csv", "error_vs_range.png", "ablation.png", "tracks",
    "vs_truth", "tracks_2d.csv", "tracks_2d.mp4", "summary.json", "claims.md", "states.png", "errors.png",
    "mc_mean_error.png", "mc_error_variance.png", "p_condition.png", "switching_sweep.png", "run.json",
    "tracks_kitti.txt", "tracks_kitti.txt.partial", "tracks_mot.txt", "tracks_mot.txt.partial",
    "drives.csv", "drives.md",
)  # fmt: skip
#: The lock file of a folder a run is writing into.
LOCK_NAME = ".frontal3d.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


@contextlib.contextmanager
def claim_output_folder(path: str | Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Claim ``path`` as the output folder of this run for the ``with`` block (see the module docstring).

    Parameters
    ----------
    path : path
        The folder (created with its parents).
    overwrite : bool, keyword-only
        Remove an earlier run's outputs (:data:`OUTPUT_NAMES`) instead of refusing the folder.

    Yields
    ------
    pathlib.Path
        The folder.

    Raises
    ------
    OutputError
        ``path`` is a file, cannot be made, is being written by another run, or holds an earlier
        run's outputs and ``overwrite`` is False.
    """
    d = Path(path)
    try:
        if d.exists() and not d.is_dir():
            raise OutputError(f"--out {str(d)!r} is a file, not a folder: choose a folder")
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise output_error(exc, d, "cannot create the output folder") from None
    lock = d / LOCK_NAME
    _take_lock(lock)
    try:
        ours = [n for n in OUTPUT_NAMES if (d / n).exists()]
        if ours and not overwrite:
            more = f" and {len(ours) - 4} more" if len(ours) > 4 else ""
            raise OutputError(
                f"--out {str(d)!r} holds the outputs of an earlier run ({', '.join(ours[:4])}{more}): pass "
                "--overwrite to replace them, or choose another folder"
            )
        for n in ours:
            target = d / n
            try:
                shutil.rmtree(target) if target.is_dir() and not target.is_symlink() else target.unlink()
            except OSError as exc:
                raise output_error(exc, target, "cannot remove the earlier output") from None
        yield d
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()


def _take_lock(lock: Path) -> None:
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid > 0 and _alive(pid):
                raise OutputError(
                    f"--out {str(lock.parent)!r} is being written by another frontal3d run (process {pid}): "
                    "wait for it to end or choose another folder"
                ) from None
            log.warning("%s: lock of a run that no longer runs (process %s) taken over", lock.parent, pid)
            with contextlib.suppress(OSError):
                lock.unlink()
            continue
        except OSError as exc:
            raise output_error(exc, lock.parent, "cannot write into the output folder") from None
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()}\n")
        return
    raise OutputError(f"--out {str(lock.parent)!r}: cannot take its lock file {LOCK_NAME}")
