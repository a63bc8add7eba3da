"""The Rerun recording (--rerun FILE.rrd): written by the sink, read back with rerun-sdk's RRD reader."""

from __future__ import annotations

import math
from collections import defaultdict

import cv2
import numpy as np
import pytest
from formats_helpers import CAMERA, random_results, table

from frontal3d.errors import InputDataError, OutputError

rr = pytest.importorskip("rerun", reason="the Rerun recording needs rerun-sdk (pip install 'frontal3d[viz]')")

from frontal3d.pipeline.formats.rerun_recording import (  # noqa: E402
    TRACK_SCALARS,
    Z_FAR_DRAWN_M,
    RerunRecordingWriter,
    check_rerun_path,
)


def _read(path) -> dict[str, dict[int, dict[str, list]]]:
    """entity -> frame -> component -> value, from every chunk of the recording."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[int, dict[str, list]]] = defaultdict(dict)
    for chunk in RrdReader(str(path)).stream().to_chunks():
        d = chunk.to_record_batch().to_pydict()
        frames = d.get("frame", [None] * chunk.num_rows)
        for i, f in enumerate(frames):
            row = out[chunk.entity_path].setdefault(-1 if f is None else int(f), {})
            row.update({k: v[i] for k, v in d.items() if ":" in k or k == "time"})
    return out


def test_round_trip_gives_the_run_values(tmp_path):
    results = random_results(np.random.default_rng(7), 6, image=True)
    t = table(results)
    p = tmp_path / "run.rrd"
    w = RerunRecordingWriter(p, camera=CAMERA)
    for r in results:
        w.write(r)
    w.close()
    w.close()  # idempotent
    assert w.n_frames == len(results)
    rec = _read(p)
    for k, r in enumerate(results):
        c = r.columns()
        n = len(r)
        # the frame itself, JPEG
        img = rec["/camera/image"][k]
        assert img["EncodedImage:media_type"] == ["image/jpeg"]
        frame = cv2.imdecode(np.frombuffer(bytes(img["EncodedImage:blob"][0]), np.uint8), cv2.IMREAD_COLOR)
        assert frame.shape == r.batch.image_bgr.shape
        assert np.abs(frame.astype(int) - r.batch.image_bgr).max() <= 3  # a flat frame survives JPEG
        # the boxes (stored as centres and half sizes), labelled, one class id per track
        boxes = rec["/camera/image/boxes"][k]
        if k == 2:  # no boxes in that frame
            assert not boxes.get("Boxes2D:centers")
        else:
            centres = np.array(boxes["Boxes2D:centers"]).reshape(-1, 2)
            half = np.array(boxes["Boxes2D:half_sizes"]).reshape(-1, 2)
            xyxy = np.concatenate([centres - half, centres + half], axis=1)
            want = np.stack([c[f"box_{a}_px"] for a in ("x1", "y1", "x2", "y2")], axis=1)
            np.testing.assert_allclose(xyxy, want, rtol=1e-5, atol=1e-3)
            assert boxes["Boxes2D:class_ids"] == c["track_id"].tolist()
            labels = boxes["Boxes2D:labels"]
            assert all(lb.startswith(f"id {i} ") for lb, i in zip(labels, c["track_id"], strict=True))
        # the bird's-eye points: (x_lat, contact-ray height, z_long)
        pts = np.array(rec["/world/tracks"][k]["Points3D:positions"]).reshape(-1, 3)
        y = (c["v_px"] - CAMERA.cy) * c["z_long_m"] / CAMERA.fy
        np.testing.assert_allclose(pts, np.stack([c["x_lat_m"], y, c["z_long_m"]], 1), rtol=1e-6, atol=1e-5)
        assert rec["/world/tracks"][k]["Points3D:labels"] == [str(i) for i in c["track_id"]]
        # the intervals: one segment along z per finite near end, one along x per finite pair
        strips = [np.array(s) for s in rec["/world/intervals"][k].get("LineStrips3D:strips") or []]
        want_strips = []
        for i in range(n):
            if math.isfinite(c["z_lo_m"][i]):
                want_strips.append([[c["x_lat_m"][i], y[i], c["z_lo_m"][i]],
                                    [c["x_lat_m"][i], y[i], min(c["z_hi_m"][i], Z_FAR_DRAWN_M)]])  # fmt: skip
            if math.isfinite(c["x_lo_m"][i]) and math.isfinite(c["x_hi_m"][i]):
                want_strips.append([[c["x_lo_m"][i], y[i], c["z_long_m"][i]],
                                    [c["x_hi_m"][i], y[i], c["z_long_m"][i]]])  # fmt: skip
        assert len(strips) == len(want_strips)
        for got, want in zip(strips, want_strips, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-5)
    # per-track plots over time: every finite value of each column, at its frame
    n_checked = 0
    for i in range(len(t["frame"])):
        for col in TRACK_SCALARS:
            v = t[col][i]
            entity = rec.get(f"/tracks/{t['track_id'][i]}/{col}", {})
            if math.isfinite(v):
                assert entity[int(t["frame"][i])]["Scalars:scalars"] == pytest.approx([v])
                n_checked += 1
            else:
                assert int(t["frame"][i]) not in entity
    assert n_checked > 50
    # the frame timeline holds every frame; the time timeline counts from the first frame
    assert set(rec["/world/tracks"]) == set(range(len(results)))
    for k, r in enumerate(results):
        assert rec["/world/tracks"][k]["time"].total_seconds() == pytest.approx(r.t_s - results[0].t_s)


def test_check_rerun_path(tmp_path):
    assert check_rerun_path(tmp_path / "a.rrd") == tmp_path / "a.rrd"
    with pytest.raises(InputDataError, match="expected a file name ending in .rrd"):
        check_rerun_path(tmp_path / "a.mp4")
    d = tmp_path / "dir.rrd"
    d.mkdir()
    with pytest.raises(InputDataError, match="is a folder"):
        check_rerun_path(d)


def test_unwritable_recording_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot write .*a.rrd.*Not a directory"):
        RerunRecordingWriter(blocker / "sub" / "a.rrd", camera=CAMERA)
