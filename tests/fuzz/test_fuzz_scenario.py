"""Fuzz the scenario TOML loader (sim/scenario.py): study files as text and as parsed documents."""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from fuzzlib import FUZZ, any_input, json_values, mutated_doc, outcome, write
from hypothesis import given
from hypothesis import strategies as st

from frontal3d.errors import InputDataError
from frontal3d.sim.scenario import Study, load_study, parse_study

STUDY_TEXT = resources.files("frontal3d.sim").joinpath("scenarios/study.toml").read_text(encoding="utf-8")
STUDY_DOC = tomllib.loads(STUDY_TEXT)

#: TOML value literals, odd ones included (huge and non-finite numbers, dates, nesting).
_SCALAR_LITERALS = st.one_of(
    st.sampled_from((
        "0", "-0", "1", "-1", "0.0", "1e-3", "1e400", "-1e400", "5e-324", "1.8e308", "nan", "-inf",
        "+inf", "9" * 30, "-" + "9" * 30, "9" * 5000, "0x7fffffffffffffffffff", "0b1", "0o7",
        "1_000", "true", "false", '""', '"sin"', '"cos"', "'x'", "1979-05-27", "07:32:00",
        "1979-05-27T07:32:00Z", "[]", "{}", "[[]]", "[" * 200 + "]" * 200, "{a = {b = {c = 1}}}",
        '"""\nmulti\n"""', "", "=", "[1, 2", "{a = 1", "1 2",
    )),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers().map(str),
)  # fmt: skip
_LITERALS = st.recursive(
    _SCALAR_LITERALS,
    lambda inner: st.lists(inner, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
    max_leaves=6,
)


@st.composite
def study_with_new_values(draw: st.DrawFn) -> bytes:
    """The packaged study with 1-4 assignments given a new right-hand side (or dropped, doubled)."""
    lines = STUDY_TEXT.splitlines()
    assigns = [i for i, s in enumerate(lines) if "=" in s and not s.lstrip().startswith("#")]
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.sampled_from(assigns))
        key = lines[i].split("=", 1)[0]
        op = draw(st.sampled_from(("value", "value", "value", "drop", "double", "header")))
        if op == "value":
            lines[i] = f"{key}= {draw(_LITERALS)}"
        elif op == "drop":
            lines[i] = ""
        elif op == "double":
            lines.insert(i, lines[i])
        else:
            lines.insert(i, draw(st.sampled_from(("[common]", "[scenarios]", "[scenarios.extra]",
                                                  "[[design]]", "[motion.x]", "[]"))))  # fmt: skip
    return ("\n".join(lines) + "\n").encode("utf-8", errors="surrogatepass")


def _check_study(study: Study) -> None:
    assert study.scenarios
    for sc in study.scenarios.values():
        assert math.isfinite(sc.dt_s) and sc.dt_s > 0 and sc.duration_s >= sc.dt_s
        assert sc.runs >= 1 and sc.truth_substeps >= 1 and sc.initial_point_m[2] > 0
        assert np.isfinite(sc.design.Q).all() and np.isfinite(sc.design.P0).all()


@FUZZ
@given(data=any_input(STUDY_TEXT) | study_with_new_values())
def test_load_study_any_text(tmp_path, data):
    study = outcome("scenario.load_study", load_study, write(tmp_path, data, "study.toml"))
    if study is not None:
        _check_study(study)


@FUZZ
@given(doc=mutated_doc(STUDY_DOC, null=False, giant=True) | json_values(null=False, giant=True))
def test_parse_study_any_document(doc):
    study = outcome("scenario.parse_study", parse_study, doc, source="fuzz")
    if study is not None:
        _check_study(study)


# ------------------------------------------------------------ the bugs found, fixed (regressions)
def test_binary_study_file_is_an_input_error(tmp_path):
    """Was UnicodeDecodeError (only OSError was caught)."""
    with pytest.raises(InputDataError, match="study file: .* is not UTF-8 text"):
        load_study(write(tmp_path, b"[common]\ndt_s = \xff\n"))


@pytest.mark.parametrize(
    ("text", "match"),
    [("x = " + "9" * 5000, r"not valid TOML \(Exceeds the limit"),  # was ValueError
     ("x = " + "[" * 5000, r"not valid TOML \(nested too deeply\)"),  # was RecursionError
     ("x = " + "{a = " * 3000, r"not valid TOML \(nested too deeply\)")],
)  # fmt: skip
def test_toml_the_parser_refuses_is_an_input_error(tmp_path, text, match):
    with pytest.raises(InputDataError, match=match):
        load_study(write(tmp_path, text.encode()))


@pytest.mark.parametrize(("sign", "exponent"), [(1, 400), (-1, 400), (1, 5000)])
def test_integer_beyond_float_range_is_an_input_error(sign, exponent):
    """Was OverflowError from math.isfinite (10**5000: ValueError from its repr in the message)."""
    doc = copy.deepcopy(STUDY_DOC)
    doc["common"]["dt_s"] = sign * 10**exponent
    with pytest.raises(InputDataError, match=r"\[scenarios.nominal\]: dt_s: expected a finite number"):
        parse_study(doc)


def test_document_that_is_not_a_table_is_an_input_error():
    """Was TypeError."""
    with pytest.raises(InputDataError, match="expected a document \\(a table\\), got float"):
        parse_study(0.0)  # type: ignore[arg-type]
