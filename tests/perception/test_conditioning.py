"""Detector input conditioning: CLAHE, gamma, stretch, dark-channel dehazing and frame statistics."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.perception.detectors.conditioning import (
    clahe_luminance,
    dark_channel,
    dehaze_dark_channel,
    gamma_correct,
    rms_contrast,
    stretch_contrast,
)
from frontal3d.sim.haze import add_haze

OPERATIONS = [clahe_luminance, gamma_correct, stretch_contrast, dehaze_dark_channel]


@pytest.fixture
def scene() -> np.ndarray:
    """Random colour texture (the dark channel prior holds: a dark channel in every patch) under a
    sky band at the airlight's grey level (200)."""
    img = np.random.default_rng(3).integers(0, 256, size=(120, 160, 3), dtype=np.uint8)
    img[:20] = 200
    return img


@pytest.mark.parametrize("op", OPERATIONS)
def test_shape_dtype_and_input_untouched(op, scene):
    hazy = add_haze(scene, 0.4)
    before = hazy.copy()
    out = op(hazy)
    assert out.shape == hazy.shape and out.dtype == np.uint8
    assert np.array_equal(hazy, before)


@pytest.mark.parametrize("op", OPERATIONS)
def test_each_raises_the_contrast_of_a_hazy_frame(op, scene):
    hazy = add_haze(scene, 0.4)
    assert rms_contrast(op(hazy)) > 1.2 * rms_contrast(hazy)


@pytest.mark.parametrize("t", [0.3, 0.5, 0.7])
def test_rms_contrast_scales_with_uniform_transmission(scene, t):
    assert rms_contrast(add_haze(scene, t)) == pytest.approx(t * rms_contrast(scene), abs=0.003)


@pytest.mark.parametrize("t", [0.3, 0.5, 0.7])
def test_dark_channel_is_raised_to_the_haze_floor(scene, t):
    assert np.median(dark_channel(scene)) <= 5
    assert dark_channel(add_haze(scene, t)).min() >= np.floor(200 * (1 - t))


@pytest.mark.parametrize(("t", "bound"), [(0.3, 10.0), (0.5, 5.0), (0.7, 3.0)])
def test_dehazing_restores_the_clear_frame(scene, t, bound):
    """Airlight and transmission estimated from the frame: measured mean error 8.1 / 3.9 / 2.1 grey
    levels against 59 / 42 / 25 for the hazy frame (textured rows, below the sky band)."""
    hazy = add_haze(scene, t)
    out = dehaze_dark_channel(hazy)
    err = np.abs(out[30:].astype(int) - scene[30:]).mean()
    assert err <= bound
    assert err < 0.2 * np.abs(hazy[30:].astype(int) - scene[30:]).mean()


def test_gamma_known_values():
    img = np.full((4, 4, 3), 128, np.uint8)
    assert np.all(gamma_correct(img, gamma=2.0) == round(255 * (128 / 255) ** 2))
    assert np.array_equal(gamma_correct(img, gamma=1.0), img)
    # the default exponent maps the mean luminance to mid grey
    assert abs(int(gamma_correct(np.full((4, 4, 3), 200, np.uint8))[0, 0, 0]) - 128) <= 1


def test_stretch_spans_the_grey_range(scene):
    grey = np.repeat(scene[:, :, :1], 3, axis=2)  # neutral: the luminance is every channel
    out = stretch_contrast(add_haze(grey, 0.4))
    lum = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY)
    assert np.percentile(lum, 1) <= 1 and np.percentile(lum, 99) >= 254
    assert np.all(out[:, :, 0] == out[:, :, 2])
    flat = np.full((8, 8, 3), 90, np.uint8)
    assert np.array_equal(stretch_contrast(flat), flat)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda im: clahe_luminance(im, clip_limit=0), InputDataError, "clip_limit"),
        (lambda im: gamma_correct(im, gamma=-1), InputDataError, "gamma: expected an exponent > 0"),
        (lambda im: stretch_contrast(im, low_pct=50, high_pct=10), InputDataError, "percentiles"),
        (lambda im: dehaze_dark_channel(im, omega=0), InputDataError, "omega"),
        (lambda im: dehaze_dark_channel(im, t_min=1), InputDataError, "t_min"),
        (lambda im: dark_channel(im, patch_px=4), InputDataError, "patch_px: expected an odd integer"),
        (lambda im: rms_contrast(im[:, :, 0]), ShapeError, "uint8 BGR image"),
        (lambda im: clahe_luminance(im.astype(np.float32)), ShapeError, "uint8 BGR image"),
    ],
)
def test_bad_input_is_one_clear_error(scene, call, error, match):
    with pytest.raises(error, match=match):
        call(scene)
