from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.video import VideoFileReader
from frontal3d.perception.detections import Detections
from frontal3d.pipeline.track2d import CSV_COLUMNS, run_tracking

W, H = 160, 96


class BoxDetector:
    """Detects the one bright rectangle of the synthetic frames (thresholding)."""

    class_names = {3: "car"}

    def detect(self, frame_bgr):
        mask = (frame_bgr.max(axis=2) > 200).astype(np.uint8)
        x, y, w, h = cv2.boundingRect(mask)
        if w == 0:
            return Detections.empty(self.class_names)
        return Detections([[x, y, x + w, y + h]], [0.9], [3], self.class_names)


def _scene(folder, n, *, corrupt=()):
    folder.mkdir()
    rng = np.random.default_rng(5)
    tex = rng.integers(201, 256, (24, 36, 3), dtype=np.uint8)
    for i in range(n):
        img = np.full((H, W, 3), 40, np.uint8)
        x = 20 + 3 * i
        img[40:64, x : x + 36] = tex
        p = folder / f"{i:03d}.png"
        cv2.imwrite(str(p), img)
        if i in corrupt:
            p.write_bytes(b"broken")
    return folder


def test_run_writes_csv_and_playable_video(tmp_path):
    src = _scene(tmp_path / "imgs", 12, corrupt={7})
    res = run_tracking(src, tmp_path / "out", detector=BoxDetector(), detect_every=3, fps=10.0,
                       schedule="fixed")  # fmt: skip
    assert res.n_frames == 11 and res.n_skipped == 1
    with res.csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == CSV_COLUMNS
    # confirmed after the 2nd detector frame (frame 3): frames 3..11 minus the corrupt one
    assert [int(r["frame"]) for r in rows] == [3, 4, 5, 6, 8, 9, 10, 11]
    assert {r["track_id"] for r in rows} == {"0"} and res.n_tracks == 1 and res.n_rows == 8
    assert [r["source"] for r in rows[:4]] == ["detector", "tracker", "tracker", "detector"]
    r = rows[1]
    assert r["class"] == "car" and r["truncated"] == "0"
    assert float(r["u_px"]) == pytest.approx((float(r["x1"]) + float(r["x2"])) / 2, abs=0.01)
    assert float(r["v_px"]) == pytest.approx(float(r["y2"]), abs=0.01)
    assert float(r["t_s"]) == pytest.approx(0.4)
    assert float(r["x1"]) == pytest.approx(20 + 3 * 4, abs=1.0)  # tracked, not just held
    assert len(list(VideoFileReader(res.video_path))) == 11


def test_run_max_frames_progress_and_no_video(tmp_path):
    src = _scene(tmp_path / "imgs", 10)
    seen = []
    res = run_tracking(src, tmp_path / "o", detector=BoxDetector(), max_frames=4, fps=5.0, write_video=False,
                       progress=lambda d, t: seen.append((d, t)))  # fmt: skip
    assert res.n_frames == 4 and res.video_path is None
    assert not (tmp_path / "o" / "tracks_2d.mp4").exists()
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]


def test_run_errors(tmp_path):
    with pytest.raises(InputDataError, match="source not found"):
        run_tracking(tmp_path / "none", tmp_path / "o", detector=BoxDetector())
    src = _scene(tmp_path / "imgs", 2, corrupt={0, 1})
    with pytest.raises(InputDataError, match="no frame could be decoded"):
        run_tracking(src, tmp_path / "o", detector=BoxDetector(), fps=10.0)
    with pytest.raises(InputDataError, match="max_frames"):
        run_tracking(src, tmp_path / "o", detector=BoxDetector(), fps=10.0, max_frames=0)
