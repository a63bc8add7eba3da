"""Options several commands share."""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = ["Overwrite"]

#: ``--overwrite``: replace an earlier run's outputs in ``--out`` (only those files).
Overwrite = Annotated[bool, typer.Option(
    "--overwrite", help="Replace the outputs of an earlier run in --out (only those files; others stay). "
    "Without it a folder holding them is refused.")]  # fmt: skip
