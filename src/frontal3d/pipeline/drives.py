"""Many drives: which sources a ``--drives`` folder or list file names, and their combined table.

``--drives PATH`` is one of (nothing else, so that it cannot be mistaken for one drive):

* a **list file** ``*.txt``: one SOURCE per line (a KITTI sequence folder, a video file or an image
  folder, as ``run`` takes it); blank lines and lines starting with ``#`` are skipped; a relative
  path is relative to the list file's folder. A listed path that does not exist is kept: that
  drive fails with its own error and the others run.
* a **folder of drives**: each sub-folder not starting with ``.`` and each video file
  (:data:`VIDEO_SUFFIXES`) directly in it is a drive, in name order; other files are ignored.
  A folder that is itself a drive (a KITTI sequence folder, or a folder holding images) is refused
  with a message saying to pass it as SOURCE.

A drive that is not a KITTI sequence carries its truth for ``evaluate --drives`` in a file beside
it (:func:`truth_sidecar`): ``NAME.truth.csv`` next to the video ``NAME.mp4``, ``truth.csv`` inside an
image folder; ``evaluate`` then scores that drive with ``--truth`` that file.

Each drive writes into ``OUT/NAME/``: ``NAME`` is the folder's name or the video's stem (characters
other than letters, digits, ``.``, ``_`` and ``-`` become ``_``), with ``-2``, ``-3``... for a name
already taken (the same folder listed twice).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from frontal3d.errors import InputDataError
from frontal3d.io.files import write_atomic
from frontal3d.io.video import IMAGE_SUFFIXES
from frontal3d.pipeline.sources import is_kitti_sequence_dir

__all__ = ["VIDEO_SUFFIXES", "DRIVES_CSV", "DRIVES_MD", "TRUTH_NAME", "Drive", "DriveOutcome", "list_drives",
           "truth_sidecar", "write_drives_table"]  # fmt: skip

#: File suffixes (lower case) of the videos a folder of drives may hold.
VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg")
#: The combined tables written into ``--out``.
DRIVES_CSV = "drives.csv"
DRIVES_MD = "drives.md"
#: The truth CSV of a drive (``evaluate --drives``): inside an image folder; ``STEM.`` + it beside a video.
TRUTH_NAME = "truth.csv"


@dataclass(frozen=True)
class Drive:
    """One drive of a ``--drives`` list: its output folder name, its SOURCE and its truth file, if any."""

    name: str
    source: Path
    truth: Path | None = None


def truth_sidecar(source: str | Path) -> Path | None:
    """The truth CSV that goes with a drive (the format of ``evaluate --truth``), or None.

    ``NAME.truth.csv`` beside a video ``NAME.mp4``; ``truth.csv`` inside an image folder. A KITTI
    sequence folder carries its truth in its labels: None.
    """
    src = Path(source)
    if src.suffix.lower() in VIDEO_SUFFIXES:
        cand = src.with_name(f"{src.stem}.{TRUTH_NAME}")
    elif src.is_dir() and not is_kitti_sequence_dir(src):
        cand = src / TRUTH_NAME
    else:
        return None
    return cand if cand.is_file() else None


@dataclass(frozen=True)
class DriveOutcome:
    """What one drive gave: its status and figures (NaN / None where it did not get that far).

    Attributes
    ----------
    name : str
        The drive's output folder name (under ``--out``).
    source : str
    status : str
        ``"completed"``, ``"failed"``, ``"interrupted"`` or ``"not run"``.
    exit_code : int or None
        The command's exit code for this drive (0 completed, 2 an error, 130 interrupted).
    error : str
        The one-line error of a failed drive, else ``""``.
    n_frames, n_tracks, n_rows : int or None
    fps : float
        Frames per second of the pipeline (NaN if unknown).
    wall_s : float
        Wall time of the drive's command (s).
    abs_rel_pct : mapping of str to float
        ``evaluate`` only: overall longitudinal abs-rel error (%) per filter, headline reference.
    """

    name: str
    source: str
    status: str
    exit_code: int | None = None
    error: str = ""
    n_frames: int | None = None
    n_tracks: int | None = None
    n_rows: int | None = None
    fps: float = math.nan
    wall_s: float = math.nan
    abs_rel_pct: Mapping[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether the drive completed."""
        return self.status == "completed"


def _safe_name(path: Path) -> str:
    base = path.stem if path.suffix.lower() in VIDEO_SUFFIXES else path.name
    return re.sub(r"[^A-Za-z0-9._-]", "_", base).strip(".") or "drive"


def _named(sources: Sequence[Path]) -> list[Drive]:
    taken: set[str] = set()
    drives = []
    for src in sources:
        base = _safe_name(src)
        name, k = base, 1
        while name.lower() in taken:
            k += 1
            name = f"{base}-{k}"
        taken.add(name.lower())
        drives.append(Drive(name=name, source=src, truth=truth_sidecar(src)))
    return drives


def list_drives(path: str | Path, *, exclude: str | Path | None = None) -> list[Drive]:
    """The drives of a ``--drives`` list file or folder (see the module docstring).

    Parameters
    ----------
    path : path
        A ``.txt`` list file, or a folder whose sub-folders and videos are the drives.
    exclude : path, optional, keyword-only
        A sub-folder of a folder of drives that is not a drive: the output folder, when it is
        inside the folder of drives.

    Returns
    -------
    list of Drive
        In the file's order (a list file) or by name (a folder); at least one.

    Raises
    ------
    InputDataError
        ``path`` does not exist, is another kind of file, is itself a drive, or names no drive.
    """
    p = Path(path)
    if not p.exists():
        raise InputDataError(f"--drives: not found: {str(p)!r} (a folder of drives or a .txt list file)")
    if p.is_file():
        if p.suffix.lower() != ".txt":
            raise InputDataError(f"--drives {str(p)!r}: expected a folder of drives or a .txt list file "
                                 "(one SOURCE per line); a single video is SOURCE, not --drives")  # fmt: skip
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputDataError(f"--drives {str(p)!r}: cannot read the list file: {exc}") from None
        lines = [ln.strip() for ln in text.splitlines()]
        sources = [Path(ln).expanduser() for ln in lines if ln and not ln.startswith("#")]
        sources = [s if s.is_absolute() else p.parent / s for s in sources]
        if not sources:
            raise InputDataError(f"--drives {str(p)!r}: the list file names no drive (one SOURCE per line)")
        return _named(sources)
    if is_kitti_sequence_dir(p):
        raise InputDataError(f"--drives {str(p)!r} is a KITTI sequence folder, one drive: give it as SOURCE "
                             "(--drives takes a folder whose sub-folders and videos are drives)")  # fmt: skip
    skip = None if exclude is None else Path(exclude).resolve()
    children = sorted(c for c in p.iterdir() if not c.name.startswith(".") and c.resolve() != skip)
    if any(c.is_file() and c.suffix.lower() in IMAGE_SUFFIXES for c in children):
        raise InputDataError(f"--drives {str(p)!r} holds images: it is an image folder, one drive: give it "
                             "as SOURCE (--drives takes a folder whose sub-folders and videos are "
                             "drives)")  # fmt: skip
    sources = [c for c in children if c.is_dir() or c.suffix.lower() in VIDEO_SUFFIXES]
    if not sources:
        raise InputDataError(f"--drives {str(p)!r}: no drive in it (sub-folders, or videos "
                             f"{', '.join(VIDEO_SUFFIXES)})")  # fmt: skip
    return _named(sources)


def _cell(value: object) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _rows(outcomes: Sequence[DriveOutcome], filters: Sequence[str]) -> list[dict[str, object]]:
    return [
        {"drive": o.name, "status": o.status, "frames": o.n_frames, "tracks": o.n_tracks, "rows": o.n_rows,
         "fps": o.fps, "wall_s": o.wall_s,
         **{f"abs_rel_pct_{f}": o.abs_rel_pct.get(f, math.nan) for f in filters},
         "exit_code": o.exit_code, "source": o.source, "error": o.error}
        for o in outcomes
    ]  # fmt: skip


def write_drives_table(outcomes: Sequence[DriveOutcome], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``drives.csv`` and ``drives.md`` into ``out_dir`` (atomically): one row per drive.

    Columns: drive, status, frames, tracks, rows, fps, wall_s, then for ``evaluate``
    ``abs_rel_pct_FILTER`` (the overall longitudinal abs-rel error in %, one per filter scored),
    exit_code, source, error. ``drives.md`` has the same rows with the errors listed below the
    table.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The CSV and the Markdown file.
    """
    out = Path(out_dir)
    filters = list(dict.fromkeys(f for o in outcomes for f in o.abs_rel_pct))
    rows = _rows(outcomes, filters)
    columns = list(rows[0]) if rows else ["drive", "status"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(v) for k, v in r.items()})
    csv_path = write_atomic(out / DRIVES_CSV, buf.getvalue())
    shown = [c for c in columns if c not in ("source", "error", "exit_code")]
    heads = [c.replace("abs_rel_pct_", "abs-rel % ") for c in shown]
    n_ok = sum(o.ok for o in outcomes)
    lines = [f"# Drives: {n_ok} of {len(outcomes)} completed", "",
             "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]  # fmt: skip
    lines += ["| " + " | ".join(_cell(r[c]).replace("|", "\\|") for c in shown) + " |" for r in rows]
    failed = [o for o in outcomes if o.error]
    if failed:
        lines += ["", "## Errors", ""] + [f"- `{o.name}` ({o.source}): {o.error}" for o in failed]
    if filters:
        lines += ["", "abs-rel %: overall longitudinal abs-rel error of each filter (its metrics.md has the "
                  "bins)."]  # fmt: skip
    md_path = write_atomic(out / DRIVES_MD, "\n".join(lines) + "\n")
    return csv_path, md_path
