"""The cue samples of a drive (pipeline/cue_samples.py): the boxes the self-calibration fits."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.pipeline.cue_samples import FULL_BOX_MARGIN_PX, cue_samples, drive_cue_samples
from frontal3d.pipeline.types import ObservationBatch


def _batch(frame: int, boxes: list[list[float]], *, with_boxes: bool = True) -> ObservationBatch:
    xyxy = np.array(boxes, dtype=float).reshape(-1, 4)
    contact = np.stack([(xyxy[:, 0] + xyxy[:, 2]) / 2, xyxy[:, 3]], axis=1)
    return ObservationBatch(frame_index=frame, t_s=0.1 * frame, track_ids=np.arange(len(boxes)),
                            class_names=("car",) * len(boxes), contact_uv_px=contact,
                            box_height_px=xyxy[:, 3] - xyxy[:, 1], box_xyxy=xyxy if with_boxes else None)


def test_boxes_cut_by_the_top_or_a_side_are_left_out():
    w = 640
    boxes = [[100.0, 50.0, 160.0, 90.0],  # whole
             [100.0, 0.5, 160.0, 90.0],  # cut by the top
             [0.0, 50.0, 60.0, 90.0],  # cut by the left side
             [600.0, 50.0, w - 1.0, 90.0],  # cut by the right side
             [300.0, 50.0, 360.0, 479.0]]  # touching the bottom: the run's own border rule, kept here
    s = cue_samples([_batch(3, boxes), _batch(4, [])], image_size=(w, 480), source="x")
    assert s.track_id.tolist() == [0, 4]
    assert s.n_boxes_seen == 5 and s.frame.tolist() == [3, 3] and s.source == "x"
    np.testing.assert_allclose(s.contact_v_px, [90.0, 479.0])
    np.testing.assert_allclose(s.contact_u_px, [130.0, 330.0])
    np.testing.assert_allclose(s.box_height_px, [40.0, 429.0])
    assert FULL_BOX_MARGIN_PX > 0


def test_tentative_rows_are_left_out():
    b = _batch(2, [[100.0, 50.0, 160.0, 90.0], [200.0, 50.0, 260.0, 95.0]])
    tentative = ObservationBatch(frame_index=2, t_s=0.2, track_ids=b.track_ids, class_names=b.class_names,
                                 contact_uv_px=b.contact_uv_px, box_height_px=b.box_height_px,
                                 box_xyxy=b.box_xyxy, confirmed=np.array([True, False]))  # fmt: skip
    assert cue_samples([tentative], image_size=(640, 480)).track_id.tolist() == [0]
    assert cue_samples([b], image_size=(640, 480)).track_id.tolist() == [0, 1]


def test_no_batches_give_no_samples():
    s = cue_samples([], image_size=(640, 480))
    assert len(s) == 0 and s.n_tracks == 0


def test_observations_without_their_boxes_are_refused():
    with pytest.raises(InputDataError, match="without their boxes"):
        cue_samples([_batch(7, [[100.0, 50.0, 160.0, 90.0]], with_boxes=False)], image_size=(640, 480))


@pytest.mark.slow  # a run over the 154 frames
def test_kitti_truth_boxes_give_the_truth_fits_free_ground_line(kitti_dir):
    """Truth-free estimate on the labels' 2-D boxes vs the line v = g/Z + v_h fitted to their 3-D truth.

    Both assume only a flat road under a pinhole: the self-calibration's horizon row and camera
    height must agree with the free line's horizon and the height its gain implies.
    """
    from frontal3d.eval.calibration import calibrate_kitti
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence
    from frontal3d.models.self_calibration import SelfCalibrationOptions, self_calibrate
    from frontal3d.pipeline import open_source

    seq = KittiSequence.open(kitti_dir, camera=3)
    src = open_source(kitti_dir)
    samples = drive_cue_samples(src, tracks=kitti_truth(seq).tracked_boxes(), handle_sigint=False)
    assert samples.n_boxes_seen > len(samples) > 300
    intr = src.intrinsics
    res = self_calibrate(samples, fy_px=intr.fy, cy_px=intr.cy, cx_px=intr.cx,
                         options=SelfCalibrationOptions(n_bootstrap=50))  # fmt: skip
    free = calibrate_kitti(seq, camera_height_m=1.65).ground_plane  # the free line does not use it
    assert abs(res.horizon_row_px - free.free_horizon_row_px) < 1.0
    assert res.camera_height_m == pytest.approx(free.implied_camera_height_m, rel=0.03)
    assert res.horizon_ci95_px[0] < free.free_horizon_row_px < res.horizon_ci95_px[1]
