"""The ``frontal3d`` command line: typer commands that only parse arguments and call the library.

Each sub-module defines ``register(app)``, adding its commands to the one :data:`app`. Errors of the
:class:`~frontal3d.errors.Frontal3dError` family are printed as one line with a non-zero exit code;
``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import importlib
import logging
import sys

from frontal3d.cli._logging import configure_logging, quiet_native_logs

quiet_native_logs()  # before any command module imports OpenCV

import typer  # noqa: E402
from rich.console import Console  # noqa: E402

from frontal3d.cli._text import lit  # noqa: E402
from frontal3d.errors import Frontal3dError  # noqa: E402

__all__ = ["app", "main"]

app = typer.Typer(
    name="frontal3d",
    help="3-D tracking of frontal dynamic objects from one camera (switched SDRE filter).",
    no_args_is_help=False,  # a bare `frontal3d` is a one-line usage error, not a page of help
    add_completion=False,
    pretty_exceptions_enable=False,
)

_state = {"debug": False}

# Command modules, in the order their commands appear in --help.
_COMMAND_MODULES = ("simulate", "track", "calibrate", "run", "evaluate", "demo")


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show full tracebacks on errors."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Also show information (tracks "
                                 "re-initialised, ended or dropped by the estimator, skipped frames)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Show errors only, no warnings."),
) -> None:
    """3-D tracking of frontal dynamic objects from one camera (switched SDRE filter)."""
    from frontal3d.errors import InputDataError

    if verbose and quiet:
        raise InputDataError("give at most one of --verbose and --quiet")
    _state["debug"] = debug
    configure_logging(logging.INFO if verbose else logging.ERROR if quiet else logging.WARNING)


for _name in _COMMAND_MODULES:
    try:
        _mod = importlib.import_module(f"frontal3d.cli.{_name}")
    except ModuleNotFoundError as _exc:  # a command module not written yet
        if _exc.name != f"frontal3d.cli.{_name}":
            raise
        continue
    _mod.register(app)


def _usage_line(exc: Exception) -> str:
    """One line for a usage error: what was wrong and where to look."""
    ctx = getattr(exc, "ctx", None)
    path = getattr(ctx, "command_path", None) or "frontal3d"
    fmt = getattr(exc, "format_message", None)
    msg = fmt() if callable(fmt) else str(exc)
    return f"{msg} (try '{path} --help')"


def main() -> None:
    """Console entry point: run the app, turning library errors into one clear line."""
    # soft_wrap: an error stays one line in a pipe or CI log (rich wraps at 80 columns there).
    err = Console(stderr=True, soft_wrap=True)
    try:
        rc = app(standalone_mode=False)
        if isinstance(rc, int) and rc:
            sys.exit(rc)
    except Frontal3dError as exc:
        if _state["debug"]:
            raise
        err.print(f"[bold red]error:[/] {type(exc).__name__}: {lit(exc)}", highlight=False)
        sys.exit(2)
    except OSError as exc:  # a file system error nothing above turned into a project error
        if _state["debug"]:
            raise
        where = f": {lit(exc.filename)}" if getattr(exc, "filename", None) else ""
        err.print(f"[bold red]error:[/] {type(exc).__name__}: {lit(exc.strerror or exc)}{where}; check the "
                  "path, its permissions and the free disk space", highlight=False)
        sys.exit(2)
    except KeyboardInterrupt:
        err.print("[yellow]interrupted[/]: outputs written so far are complete up to the last frame")
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        err.print("[yellow]aborted[/]")
        sys.exit(1)
    except typer.TyperException as exc:  # usage errors (typer's own click: no click package needed)
        err.print(f"[bold red]error:[/] {lit(_usage_line(exc))}", highlight=False)
        sys.exit(2)
    except Exception as exc:
        if _state["debug"]:
            raise
        err.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {lit(exc)} "
            "(re-run with --debug for the traceback and please report it)",
            highlight=False,
        )
        sys.exit(1)
