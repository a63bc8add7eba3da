"""The bank's outputs on a seeded synthetic sequence against the ones saved before its costs were cut.

``bank_reference.npz`` was written by ``python tests/pipeline/bank_reference.py`` from the bank as it
was before issue 14's work on its per-call costs; every column of every frame (and the counters of
re-initialised, ended and dropped tracks) must match to 1e-9 relative, in every configuration of
:data:`bank_reference.CASES` (switched SDRE at 1, 4 and 12 live tracks, SDRE, EKF, the scene horizon,
other cue sets, a short coast, the geometry baseline).
"""

from __future__ import annotations

import numpy as np
import pytest
from bank_reference import CASES, COLUMNS, PATH, run_case


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(PATH) as f:
        return {k: f[k] for k in f.files}


@pytest.mark.parametrize("name", list(CASES))
def test_outputs_match_the_saved_reference(name: str, reference: dict[str, np.ndarray]) -> None:
    got = run_case(name)
    assert got["counters"].tolist() == reference[f"{name}/counters"].tolist()
    for c in (*COLUMNS, "frame"):
        ref = reference[f"{name}/{c}"]
        assert got[c].shape == ref.shape, c
        if ref.dtype.kind in "fc":
            np.testing.assert_allclose(got[c], ref, rtol=1e-9, atol=0, err_msg=f"{name}: {c}")
        else:
            np.testing.assert_array_equal(got[c], ref, err_msg=f"{name}: {c}")


def test_reference_sequence_exercises_the_lifecycle(reference: dict[str, np.ndarray]) -> None:
    n_reinit, n_ended, n_dropped = np.sum([reference[f"{n}/counters"] for n in CASES], axis=0)
    assert n_reinit > 0 and n_ended > 0 and n_dropped > 0
    cues = np.concatenate([reference[f"{n}/cues"] for n in CASES])
    assert {"contact+height", "top+width", "contact+height+edge"} <= set(cues.tolist())
