"""Text the command line prints literally: paths, messages and values never pass through markup.

rich interprets ``[...]`` as markup: ``[onnx]`` in an install hint, ``clip[night].mp4`` in a path
or ``K = [[fx, 0, cx], ...`` in a message would vanish, and ``[/x]`` would crash the printer.
Everything the user or the library wrote goes through :func:`lit`; only the styles we add are
markup.
"""

from __future__ import annotations

from rich.markup import escape

__all__ = ["lit"]


def lit(value: object) -> str:
    """``value`` as text with rich markup escaped (printed exactly as it is)."""
    return escape(str(value))
