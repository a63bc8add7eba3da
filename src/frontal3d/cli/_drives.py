"""``run --drives`` / ``evaluate --drives``: the one-drive command on each drive, in parallel.

Each drive runs exactly the command a user would type for it alone: the command line given, with
SOURCE the drive and ``--out OUT/NAME`` (``--drives``, ``--backend``, ``--workers`` and
``--ray-address`` removed), through :func:`frontal3d.cli.main` in a worker
(:func:`frontal3d.parallel.parallel_map`). Its terminal output goes to ``OUT/NAME.log``; its figures
are read back from the ``run.json`` (and, for ``evaluate``, ``metrics.json``) it wrote. A drive
that fails gives its one-line error and exit code; the others complete. ``OUT`` gets
``drives.csv``, ``drives.md`` (:func:`frontal3d.pipeline.drives.write_drives_table`) and a
``run.json`` listing every drive.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from frontal3d.cli._runinfo import RunRecord
from frontal3d.cli._text import lit
from frontal3d.errors import InputDataError
from frontal3d.parallel import check_backend, parallel_map
from frontal3d.pipeline.drives import Drive, DriveOutcome, list_drives, write_drives_table
from frontal3d.pipeline.folder import claim_output_folder

__all__ = ["DRIVE_OPTIONS", "PER_DRIVE_FILES", "DriveJob", "drive_argv", "run_drive", "run_drives"]

#: Options of the many-drives form, not passed on to each drive's command (all take a value).
DRIVE_OPTIONS = ("--drives", "--backend", "--workers", "--ray-address", "--out")
#: Output-file options of the one-drive command: with many drives each drive writes its own file, the
#: given file's name in the drive's folder (``--rerun rec.rrd`` -> ``OUT/NAME/rec.rrd``).
PER_DRIVE_FILES = ("--rerun",)
#: Options of the root command (flags, before the command name).
_ROOT_FLAGS = ("--debug", "--verbose", "-v", "--quiet", "-q")


@dataclass(frozen=True)
class DriveJob:
    """One drive's command: what a worker runs (picklable)."""

    drive: Drive
    command: str
    argv: tuple[str, ...]
    out_dir: Path
    log_path: Path
    cwd: str


def drive_argv(
    argv: Sequence[str], *, command: str, source: Path, out_dir: Path, truth: Path | None = None
) -> list[str]:
    """The command line of one drive: ``argv`` with SOURCE and ``--out`` its own.

    Parameters
    ----------
    argv : sequence of str
        The many-drives command line without the program name, e.g.
        ``["-q", "run", "--drives", "list.txt", "--out", "runs", "--max-frames", "20"]``.
    command : str
        ``"run"`` or ``"evaluate"``.
    source, out_dir : pathlib.Path
        The drive and its output folder.
    truth : pathlib.Path, optional
        ``evaluate``: the drive's truth CSV (:func:`~frontal3d.pipeline.drives.truth_sidecar`), passed
        as ``--truth``.

    Returns
    -------
    list of str
        E.g. ``["-q", "run", SOURCE, "--out", OUT/NAME, "--max-frames", "20"]``; an output file of
        :data:`PER_DRIVE_FILES` moves into the drive's folder (``--rerun OUT/NAME/rec.rrd``), so the
        drives do not write one file.

    Raises
    ------
    InputDataError
        When ``argv`` does not hold ``command`` after the root flags.
    """
    args = list(argv)
    i = 0
    while i < len(args) and args[i] in _ROOT_FLAGS:
        i += 1
    if i >= len(args) or args[i] != command:
        raise InputDataError(f"--drives: cannot find the command {command!r} in the command line {args!r}")
    rest: list[str] = []
    tail = iter(args[i + 1:])
    for tok in tail:
        name, eq, value = tok.partition("=")
        if tok in DRIVE_OPTIONS:
            next(tail, None)  # its value
        elif name in DRIVE_OPTIONS and eq:
            continue
        elif name in PER_DRIVE_FILES:
            value = value if eq else next(tail, "")
            rest += [name, str(out_dir / Path(value).name)]
        else:
            rest.append(tok)
    if truth is not None and command == "evaluate":
        rest += ["--truth", str(truth)]
    return [*args[:i], command, str(source), "--out", str(out_dir), *rest]


@contextlib.contextmanager
def _isolated(job: DriveJob) -> Iterator[None]:
    """The process state one drive's command changes, restored after it (for in-process drives)."""
    saved_argv, saved_cwd = sys.argv, os.getcwd()
    loggers = [logging.getLogger(n) for n in ("frontal3d", "ray")]
    saved = [(lg.handlers[:], lg.level, lg.propagate) for lg in loggers]
    try:
        os.chdir(job.cwd)  # a Ray worker starts elsewhere; the paths of the options are the user's
        sys.argv = ["frontal3d", *job.argv]
        yield
    finally:
        sys.argv = saved_argv
        os.chdir(saved_cwd)
        for lg, (handlers, level, propagate) in zip(loggers, saved, strict=True):
            lg.handlers[:] = handlers
            lg.setLevel(level)
            lg.propagate = propagate


def _read_json(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def _error_line(log_text: str) -> str:
    lines = [ln.strip() for ln in log_text.splitlines()]
    errors = [ln for ln in lines if ln.startswith(("error:", "internal error:"))]
    if not errors:
        return ""
    return errors[-1].removeprefix("error:").strip()  # "internal error: ..." keeps its word


def _num(value: object) -> float:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan


def run_drive(job: DriveJob) -> DriveOutcome:
    """Run one drive's command (in a worker); its outcome, read from what it wrote.

    The command's terminal output goes to ``job.log_path``. Never raises for a drive that fails:
    its exit code and one-line error are in the outcome.
    """
    from frontal3d.cli import main  # the package's own entry point, as the console script

    t0 = time.perf_counter()
    code: int
    with _isolated(job), open(job.log_path, "w", encoding="utf-8") as fh:
        with contextlib.redirect_stdout(fh), contextlib.redirect_stderr(fh):
            try:
                main()
                code = 0
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except BaseException as exc:  # main() turns errors into a line; anything else is one too
                print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
                code = 1
    wall_s = time.perf_counter() - t0
    run_doc = _read_json(job.out_dir / "run.json")
    log_text = job.log_path.read_text(encoding="utf-8", errors="replace")
    status = "completed" if code == 0 else "interrupted" if code == 130 else "failed"
    pipeline = run_doc.get("pipeline") or {}
    abs_rel: dict[str, float] = {}
    if job.command == "evaluate":
        metrics = _read_json(job.out_dir / "metrics.json")
        pipeline = metrics.get("pipeline") or pipeline
        for f, res in (metrics.get("results") or {}).items():
            abs_rel[f] = 100.0 * _num(((res or {}).get("overall") or {}).get("long_abs_rel"))
    error = "" if code == 0 else (_error_line(log_text) or f"exit code {code} (see {job.log_path})")
    return DriveOutcome(
        name=job.drive.name, source=str(job.drive.source), status=status, exit_code=code, error=error,
        n_frames=pipeline.get("n_frames"), n_tracks=pipeline.get("n_tracks"), n_rows=pipeline.get("n_rows"),
        fps=_num(pipeline.get("fps")), wall_s=wall_s, abs_rel_pct=abs_rel,
    )  # fmt: skip


def _line(o: DriveOutcome, out: Path) -> str:
    if not o.ok:
        return f"[red]{o.status}[/] {lit(o.name)}: {lit(o.error)}"
    fps = "-" if not math.isfinite(o.fps) else f"{o.fps:.1f}"
    scores = "".join(f", {f} {v:.1f} %" for f, v in o.abs_rel_pct.items() if math.isfinite(v))
    return (f"[green]completed[/] {lit(o.name)}: {o.n_frames} frames, {o.n_tracks} tracks, {o.n_rows} rows, "
            f"{fps} FPS, {o.wall_s:.1f} s{scores} ({lit(out / o.name)})")  # fmt: skip


def _table(outcomes: Sequence[DriveOutcome]) -> Table:
    filters = list(dict.fromkeys(f for o in outcomes for f in o.abs_rel_pct))
    t = Table(title="drives", title_justify="left")
    for c in ("drive", "status", "frames", "tracks", "rows", "FPS", "wall s"):
        t.add_column(c)
    for f in filters:
        t.add_column(f"{f} abs-rel %")
    for o in outcomes:
        def cell(v: object) -> str:
            return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else (
                f"{v:.1f}" if isinstance(v, float) else str(v))  # fmt: skip

        t.add_row(lit(o.name), o.status, cell(o.n_frames), cell(o.n_tracks), cell(o.n_rows), cell(o.fps),
                  cell(o.wall_s), *[cell(o.abs_rel_pct.get(f)) for f in filters])  # fmt: skip
    return t


def run_drives(
    rec: RunRecord, command: str, *, drives: Path, out: Path, backend: str, workers: int,
    ray_address: str | None, overwrite: bool,
) -> None:
    """Run ``command`` on every drive of ``drives`` into ``out/NAME``; write the combined table.

    Raises
    ------
    InputDataError
        A bad ``--drives``, backend or worker count (nothing runs).
    SystemExit
        With code 1 when a drive failed (the others completed and are in the table), 130 when
        interrupted.
    """
    check_backend(backend, workers, ray_address)
    out = Path(out).absolute()
    items = list_drives(drives, exclude=out)
    argv = sys.argv[1:]
    jobs = [DriveJob(drive=d, command=command, out_dir=out / d.name, log_path=out / f"{d.name}.log",
                     cwd=os.getcwd(),
                     argv=tuple(drive_argv(argv, command=command, source=d.source.absolute(),
                                           out_dir=out / d.name,
                                           truth=None if d.truth is None else d.truth.absolute())))
            for d in items]  # fmt: skip
    err = Console(stderr=True, soft_wrap=True)
    console = Console(soft_wrap=True)
    outcomes: dict[int, DriveOutcome] = {}
    with claim_output_folder(out, overwrite=overwrite), rec.writing(out):
        err.print(f"{command}: {len(jobs)} drive(s) from {lit(drives)}, backend {backend}, {workers} "
                  f"worker(s); each drive's output in {lit(out)}/NAME.log", highlight=False)  # fmt: skip
        try:
            for i, res in parallel_map(run_drive, jobs, workers=workers, backend=backend,
                                       ray_address=ray_address, return_exceptions=True):  # fmt: skip
                if not isinstance(res, DriveOutcome):  # the worker itself failed (e.g. killed)
                    d = jobs[i].drive
                    res = DriveOutcome(name=d.name, source=str(d.source), status="failed",
                                       error=f"worker failed: {type(res).__name__}: {res}")  # fmt: skip
                outcomes[i] = res
                err.print(_line(res, out), highlight=False)
                if res.status == "interrupted":  # Ctrl-C reached the drive's command: stop them all
                    raise KeyboardInterrupt
        finally:
            done = [outcomes.get(i) or DriveOutcome(name=j.drive.name, source=str(j.drive.source),
                                                    status="not run")
                    for i, j in enumerate(jobs)]  # fmt: skip
            if outcomes:
                write_drives_table(done, out)
            rec.extra["drives"] = [asdict(o) for o in done]
            n_failed = sum(not o.ok for o in done)
            rec.status = "completed" if not n_failed else "failed"
        console.print(_table(done))
        console.print(f"wrote {lit(out / 'drives.csv')} and drives.md", highlight=False)
        if n_failed:
            err.print(f"[red]{n_failed} of {len(done)} drive(s) failed[/] (their errors: drives.md and "
                      "NAME.log); the others completed. Exit code 1", highlight=False)  # fmt: skip
            raise SystemExit(1)
