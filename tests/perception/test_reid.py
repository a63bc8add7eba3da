from __future__ import annotations

import numpy as np
import pytest

from frontal3d.perception.reid import ReidMemory, appearance_hsv


def test_appearance_is_a_normalised_histogram():
    img = np.zeros((50, 80, 3), np.uint8)
    img[10:40, 10:50] = (0, 0, 255)
    h = appearance_hsv(img, [10, 10, 50, 40])
    assert h.shape == (16, 8) and h.sum() == pytest.approx(1.0)
    assert h[0, 7] == pytest.approx(1.0)  # pure red: hue 0, saturation 255
    assert not appearance_hsv(img, [70, 45, 71, 46]).any()  # empty crop
    assert not appearance_hsv(img, [100, 60, 120, 80]).any()  # outside the image


def test_memory_forgets_and_matches_once():
    img = np.zeros((50, 80, 3), np.uint8)
    img[:, :40] = (0, 0, 255)
    red = appearance_hsv(img, [0, 0, 40, 50])
    m = ReidMemory(max_age_frames=10)
    m.remember(4, np.array([0.0, 0.0, 20.0, 20.0]), 0, red, 3, 0.9)
    assert len(m) == 1
    new = np.array([[5.0, 0.0, 25.0, 20.0], [6.0, 0.0, 26.0, 20.0]])
    assert m.match(new, [red, red], 5) == {0: 4}  # one detection gets the id
    assert len(m) == 0 and m.match(new, [red, red], 6) == {}
    m.remember(4, np.array([0.0, 0.0, 20.0, 20.0]), 0, red, 3, 0.9)
    m.forget_older_than(11)
    assert len(m) == 0
