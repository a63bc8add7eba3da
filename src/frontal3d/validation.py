"""One shape-validation helper used by every public function of frontal3d, and one text-file reader.

:func:`as_array` checks array arguments; :func:`readonly_copy` freezes a private copy for the
immutable value types; :func:`read_text` reads the text files users hand to the
parsers, turning undecodable bytes and OS errors into the project's own error.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from frontal3d.errors import Frontal3dError, InputDataError, ShapeError

__all__ = ["as_array", "readonly_copy", "read_text", "opencv_path"]


def _describe(arr: NDArray) -> str:
    flat = arr.ravel()
    preview = np.array2string(flat[:6], precision=4, separator=", ")
    more = "..." if flat.size > 6 else ""
    return f"shape {arr.shape}, values {preview}{more}"


def as_array(
    value: ArrayLike,
    *,
    name: str,
    shape: Sequence[int | str | None] | None = None,
    finite: bool = True,
    dtype: type = np.float64,
) -> NDArray:
    """Convert ``value`` to an array and check its trailing shape and finiteness.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        Name used in the error message (e.g. ``"P0"``).
    shape : sequence of int, str or None, optional
        Expected shape. A leading ``"..."`` admits any number of leading (batch) dimensions;
        ``None`` or a string other than ``"..."`` in another position admits any length there
        (strings name the dimension in the message, and equal names must have equal lengths).
    finite : bool, default True
        Reject NaN and infinite values.
    dtype : type, default numpy.float64
        Dtype of the returned array.

    Returns
    -------
    numpy.ndarray
        The array (a new array only when a conversion was needed; never mutated here).

    Raises
    ------
    ShapeError
        On a shape mismatch, a value that cannot be converted, or a non-finite value.
    """
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: cannot convert {value!r:.80} to a {dtype.__name__} array") from exc
    if shape is not None:
        spec = list(shape)
        batched = bool(spec) and spec[0] == "..."
        core = spec[1:] if batched else spec
        ok = arr.ndim >= len(core) if batched else arr.ndim == len(core)
        named: dict[str, int] = {}
        if ok:
            tail = arr.shape[arr.ndim - len(core):] if core else ()
            for want, got in zip(core, tail, strict=True):
                if isinstance(want, int) and want != got:
                    ok = False
                elif isinstance(want, str):
                    if named.setdefault(want, got) != got:
                        ok = False
        if not ok:
            want_txt = "(" + ", ".join(str(s) for s in spec) + ")"
            raise ShapeError(f"{name}: expected shape {want_txt}, got {_describe(arr)}")
    if finite and not np.all(np.isfinite(arr)):
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ShapeError(f"{name}: expected finite values, got non-finite at {where} ({_describe(arr)})")
    return arr


def readonly_copy(a: ArrayLike, dtype: DTypeLike = None, shape: tuple[int, ...] | None = None) -> NDArray:
    """A private, write-protected copy of ``a`` (optionally cast to ``dtype`` and reshaped).

    For the immutable value types of the package: the caller's array is never frozen or aliased.
    """
    out = np.array(a, dtype=dtype, copy=True)
    if shape is not None:
        out = out.reshape(shape)
    out.setflags(write=False)
    return out


def read_text(path: str | Path, *, what: str, error: type[Frontal3dError] = InputDataError) -> str:
    """Read a user's text file as UTF-8 (a leading byte-order mark is dropped).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    what : str
        What the file is, for the message (e.g. ``"labels"``).
    error : type, default InputDataError
        The :class:`~frontal3d.errors.Frontal3dError` subclass to raise.

    Returns
    -------
    str

    Raises
    ------
    Frontal3dError
        ``error``, naming the file, when it cannot be read (missing, a folder, no permission) or
        is not UTF-8 text (naming the first bad byte's offset).
    """
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(
            f"{what}: {str(p)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
            f"{exc.start})"
        ) from exc
    except OSError as exc:
        raise error(f"{what}: cannot read {str(p)!r} ({exc.strerror or exc})") from exc


def opencv_path(path: str | os.PathLike[str], *, what: str = "file") -> str:
    """``path`` as the ``str`` OpenCV takes, or an :class:`InputDataError` when it cannot take it.

    OpenCV converts a path to UTF-8; a name holding bytes that are not UTF-8 (Python keeps them as
    surrogate escapes) makes ``cv2.VideoCapture`` and ``cv2.imread`` crash the interpreter
    (segmentation fault). Such a name is refused here with a message instead.
    """
    s = os.fspath(path)
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(s).decode("utf-8", "backslashreplace")  # the raw bytes as \\xNN
        raise InputDataError(
            f"{what} '{shown}': its name holds bytes that are not UTF-8, which OpenCV cannot open; "
            "rename it"
        ) from None
    return s
