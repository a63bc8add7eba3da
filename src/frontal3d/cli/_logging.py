"""The command line's logging: one verbosity for frontal3d's own log, OpenCV's and FFmpeg's, and Ray's.

``-q`` errors only, default warnings, ``-v`` information (a track re-initialised, ended or dropped
by the estimator bank, a frame skipped). Lines go to stderr as ``warning: ...``. OpenCV and FFmpeg
log natively (not through Python): their levels follow the same verbosity through
``OPENCV_LOG_LEVEL``/``cv2.setLogLevel`` and ``OPENCV_FFMPEG_LOGLEVEL``, which are set before OpenCV is
first used (a user's own setting of those variables is kept).
"""

from __future__ import annotations

import logging
import os
import sys

__all__ = ["quiet_native_logs", "configure_logging"]

#: Python level -> (OpenCV's OPENCV_LOG_LEVEL name, FFmpeg's AV_LOG level number).
_NATIVE = {logging.ERROR: ("ERROR", "16"), logging.WARNING: ("ERROR", "16"), logging.INFO: ("INFO", "32")}


def quiet_native_logs() -> None:
    """Before OpenCV is imported: its own and FFmpeg's logs at the default verbosity (errors)."""
    cv, ff = _NATIVE[logging.WARNING]
    os.environ.setdefault("OPENCV_LOG_LEVEL", cv)
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", ff)


class _Lowercase(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"{record.levelname.lower()}: {record.getMessage()}"


def configure_logging(level: int) -> None:
    """Send frontal3d's (and Ray's) log records of ``level`` and above to stderr, one line each.

    The loggers themselves pass warnings on at any verbosity (``-q`` hides them on the terminal
    only), so that ``run.json`` records them (:mod:`frontal3d.cli._runinfo`).
    """
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Lowercase())
    handler.setLevel(level)
    for name in ("frontal3d", "ray"):
        lg = logging.getLogger(name)
        lg.handlers[:] = [handler]
        lg.setLevel(min(level, logging.WARNING))
        lg.propagate = False
    cv, ff = _NATIVE.get(level, _NATIVE[logging.WARNING])
    os.environ["OPENCV_FFMPEG_LOGLEVEL"] = ff
    os.environ["OPENCV_LOG_LEVEL"] = cv
    cv2 = sys.modules.get("cv2")
    if cv2 is not None and hasattr(cv2, "setLogLevel"):
        cv2.setLogLevel({"ERROR": 2, "INFO": 4}[cv])  # cv::utils::logging::LOG_LEVEL_ERROR / _INFO
