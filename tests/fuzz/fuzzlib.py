"""Shared pieces of the parser fuzz tests: settings, input strategies, the outcome check, counts.

Every parser must turn any input into either a valid result or an error of the project's own
family (:class:`~frontal3d.errors.Frontal3dError`); any other exception fails the test with the
input hypothesis shrank it to.

The default run is short (``FUZZ`` below: ``FRONTAL3D_FUZZ_EXAMPLES`` examples per test, default
60) and, under the "ci" hypothesis profile of ``tests/conftest.py``, derandomized: the same inputs
every run. A long session sets the variable, e.g. ``FRONTAL3D_FUZZ_EXAMPLES=5000``, which also
loads the "fuzz" profile: new random inputs every run (as does ``HYPOTHESIS_PROFILE=fuzz``).
The number of inputs each parser saw, and how they ended (valid result, own error, known bug of a
file owned elsewhere) is printed at the end of the session (``conftest.py``) and written as JSON
to ``FRONTAL3D_FUZZ_REPORT`` when that is set.
"""

from __future__ import annotations

import copy
import math
import os
import sys
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from frontal3d.errors import Frontal3dError

EXAMPLES = int(os.environ.get("FRONTAL3D_FUZZ_EXAMPLES", "60"))

#: Hypothesis settings of every fuzz test. The files go to the test's ``tmp_path`` (one file,
#: overwritten per example), hence the function-scoped-fixture health check is off.
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large, HealthCheck.filter_too_much],
)  # fmt: skip

#: Per parser: inputs tried and how they ended ("valid", "own_error", "known_bug").
COUNTS: defaultdict[str, Counter] = defaultdict(Counter)


# ------------------------------------------------------------------------------------ outcome
@dataclass(frozen=True)
class KnownBug:
    """A bug of a file owned elsewhere, pinned by an ``xfail(strict=True)`` test named ``test``.

    While it is open, an input for which ``applies(input)`` holds may raise one of ``exceptions``
    without failing the fuzz test (it is counted as ``known_bug``); anything else still fails.
    """

    test: str
    exceptions: tuple[type[BaseException], ...]
    applies: Callable[[Any], bool]


def outcome(
    name: str, fn: Callable[..., Any], *args: Any, known: Sequence[KnownBug] = (), about: Any = None,
    **kwargs: Any,
) -> Any:
    """Call ``fn``; return its result, or None on a Frontal3dError; let any other error through.

    ``about`` is what the :class:`KnownBug` predicates look at (the generated document).
    """
    COUNTS[name]["inputs"] += 1
    try:
        result = fn(*args, **kwargs)
    except Frontal3dError:
        COUNTS[name]["own_error"] += 1
        return None
    except Exception as exc:
        for bug in known:
            if isinstance(exc, bug.exceptions) and bug.applies(about):
                COUNTS[name]["known_bug"] += 1
                return None
        raise
    COUNTS[name]["valid"] += 1
    return result


def write(tmp_path: Path, data: bytes, name: str = "input.txt") -> Path:
    """Write ``data`` to ``tmp_path / name`` (overwritten by every example) and return the path."""
    p = tmp_path / name
    p.write_bytes(data)
    return p


# ------------------------------------------------------------------------------ text strategies
#: Replacement tokens: non-finite and huge numbers, empties, junk, odd numerals, separators.
SPECIAL_TOKENS: tuple[str, ...] = (
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "-1e308", "1.8e308", "1e400",
    "-1e400", "1e-400", "5e-324", "0", "-0", "0.0", "-1", "", "x", "--", "+", ".", "e5", "1e",
    "9" * 25, "-" + "9" * 25, "9" * 400, "0x1F", "1_000", "\u0661\u0662", "\uff11\uff12",
    "\x00", "\t", ",", ";", '"', "#", "[", "]", "=", ":", "True", "None", "2011-09-26",
    "13:02:25", "2011-09-26 13:02:25.594360375", "9999-12-31 23:59:59.999999999",
    "0000-01-01 00:00:00", "1677-01-01 00:00:00", "2262-04-12 00:00:00",
)  # fmt: skip

numbers_as_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers().map(str),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)
tokens = st.one_of(st.sampled_from(SPECIAL_TOKENS), numbers_as_text, st.text(max_size=8))


def _split(line: str, sep: str | None) -> list[str]:
    return line.split(sep) if sep is not None else line.split()


def _join(toks: list[str], sep: str | None) -> str:
    return (sep if sep is not None else " ").join(toks)


_NUDGES = (0.0, -1.0, 0.5, 1.0 + 1e-9, 2.0, 1e6)
_TEXT_OPS = ("replace", "replace", "nudge", "nudge", "drop_token", "dup_token", "add_token", "drop_line",
             "dup_line", "swap_lines", "cut_line")  # fmt: skip


@st.composite
def mutated_text(draw: st.DrawFn, sample: str, *, sep: str | None = None) -> bytes:
    """``sample`` with 1-4 edits: tokens replaced or nudged (a number scaled), dropped, doubled or
    added; lines dropped, doubled, swapped or cut; a run of random bytes inserted."""
    lines = sample.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            lines = [draw(tokens)]
        i = draw(st.integers(0, len(lines) - 1))
        toks = _split(lines[i], sep)
        op = draw(st.sampled_from(_TEXT_OPS))
        if op in ("replace", "nudge", "drop_token", "dup_token") and toks:
            j = draw(st.integers(0, len(toks) - 1))
            if op == "replace":
                toks[j] = draw(tokens)
            elif op == "nudge":  # a plausible number: the structure stays valid more often
                try:
                    toks[j] = repr(float(toks[j]) * draw(st.sampled_from(_NUDGES)))
                except ValueError:
                    toks[j] = draw(numbers_as_text)
            elif op == "drop_token":
                del toks[j]
            else:
                toks.insert(j, toks[j])
            lines[i] = _join(toks, sep)
        elif op == "add_token":
            toks.insert(draw(st.integers(0, len(toks))), draw(tokens))
            lines[i] = _join(toks, sep)
        elif op == "drop_line":
            del lines[i]
        elif op == "dup_line":
            lines.insert(i, lines[i])
        elif op == "swap_lines":
            k = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[k] = lines[k], lines[i]
        elif op == "cut_line":
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
    text = "\n".join(lines) + draw(st.sampled_from(("\n", "", "\r\n", "\n\n")))
    data = text.encode("utf-8", errors="surrogatepass")
    if draw(st.integers(0, 9)) == 0:
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=16)) + data[at:]
    return data


@st.composite
def truncated(draw: st.DrawFn, sample: str) -> bytes:
    """A prefix of ``sample`` (a file cut while being written), possibly mid-character."""
    data = sample.encode("utf-8")
    return data[: draw(st.integers(0, len(data)))]


def any_input(sample: str, *, sep: str | None = None) -> st.SearchStrategy[bytes]:
    """Random bytes, random text, empty and blank files, a truncated or mutated real file."""
    return st.one_of(
        st.binary(max_size=512),
        st.text(max_size=256).map(lambda s: s.encode("utf-8", errors="surrogatepass")),
        st.sampled_from((b"", b"\n", b"   \n\t\n", b"\xef\xbb\xbf", b"\x00" * 64)),
        truncated(sample),
        mutated_text(sample, sep=sep),
        mutated_text(sample, sep=sep),
        mutated_text(sample, sep=sep),
    )


# ------------------------------------------------------------------------ document strategies
HUGE_INTS = (2**63, -(2**63) - 1, 2**64, 10**30, 10**400, -(10**400))


def json_scalars(*, huge_ints: bool = True, null: bool = True, giant: bool = False) -> st.SearchStrategy[Any]:
    """Scalars of a JSON/TOML document: odd numbers first, strings and booleans.

    ``giant`` adds an integer of 5000 digits (its repr and str raise ValueError; json.dumps too).
    """
    ints = st.integers() | st.sampled_from(HUGE_INTS) if huge_ints else st.integers(-(2**62), 2**62)
    if giant:
        ints = ints | st.just(5000).map(lambda n: 10**n)
    parts = [
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from((0, -1, 0.0, -0.0, 1e-300, 5e-324, 1e308, math.inf, -math.inf, math.nan)),
        ints, st.booleans(), st.text(max_size=12),
    ]  # fmt: skip
    if null:
        parts.append(st.none())
    return st.one_of(*parts)


def json_values(*, huge_ints: bool = True, null: bool = True, giant: bool = False) -> st.SearchStrategy[Any]:
    """Any document value: scalars, lists and objects nested a few levels."""
    return st.recursive(
        json_scalars(huge_ints=huge_ints, null=null, giant=giant),
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
        max_leaves=10,
    )


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


def _get(node: Any, path: tuple) -> Any:
    for k in path:
        node = node[k]
    return node


@st.composite
def mutated_doc(
    draw: st.DrawFn, doc: dict, *, huge_ints: bool = True, null: bool = True, giant: bool = False
) -> dict:
    """``doc`` with 1-4 edits: a value replaced or nudged (a number scaled), a key or item
    dropped, a key or item added."""
    doc = copy.deepcopy(doc)
    values = json_values(huge_ints=huge_ints, null=null, giant=giant)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(_paths(doc)))
        if not path:
            doc[draw(st.text(max_size=8))] = draw(values)
            continue
        parent, key = _get(doc, path[:-1]), path[-1]
        op = draw(st.sampled_from(("replace", "replace", "nudge", "nudge", "drop", "add")))
        old = parent[key]
        if op == "nudge" and isinstance(old, int | float) and not isinstance(old, bool) and abs(old) < 1e300:
            parent[key] = type(old)(old * draw(st.sampled_from(_NUDGES)))  # keeps int an int
        elif op in ("replace", "nudge"):
            parent[key] = draw(values)
        elif op == "drop":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(values)
        else:
            parent.insert(key, draw(values))
    return doc


def has_huge_int(node: Any, *, beyond: int = int(sys.float_info.max)) -> bool:
    """Whether ``node`` holds an integer of magnitude above ``beyond`` (default: too large for a
    float; ``GIANT`` for one whose str/repr raises)."""
    if isinstance(node, bool):
        return False
    if isinstance(node, int):
        return abs(node) > beyond
    if isinstance(node, dict):
        return any(has_huge_int(k, beyond=beyond) or has_huge_int(v, beyond=beyond) for k, v in node.items())
    if isinstance(node, list):
        return any(has_huge_int(v, beyond=beyond) for v in node)
    return False


#: Integers above this have more than 4300 digits: ``str``/``repr`` raise ValueError on them.
GIANT = 10**4300
