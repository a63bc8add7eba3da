"""Writers of a run's outputs and the bird's-eye view."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.pipeline import FrameResult, ObservationBatch
from frontal3d.pipeline.annotate import track_colour_bgr
from frontal3d.pipeline.birdseye import BirdseyeView, TrailBuffer
from frontal3d.pipeline.outputs import (
    TRACK_COLUMNS,
    DistanceVideoWriter,
    TrackPlotWriter,
    TracksCsvWriter,
    TracksParquetWriter,
    make_output_sinks,
    read_tracks_csv,
    result_columns,
)


def result(k: int, ids=(1, 2), *, vel: bool = True, image: bool = False, std_nan: bool = False):
    n = len(ids)
    box = np.array([[100.0 + 50 * i, 60.0, 140.0 + 50 * i, 100.0] for i in range(n)]).reshape(-1, 4)
    uv = np.stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]], axis=1)
    img = np.full((120, 320, 3), 90, np.uint8) if image else None
    batch = ObservationBatch(k, 0.1 * k, list(ids), ("car",) * n, uv, box[:, 3] - box[:, 1],
                             box_xyxy=box, image_bgr=img)  # fmt: skip
    z = 10.0 + np.arange(n) + 0.1 * k
    nan = np.full(n, np.nan)
    return FrameResult(
        batch=batch, filter="switched_sdre" if vel else "geometry",
        track_ids=np.array(ids, np.int64), class_names=("car",) * n, rows=np.arange(n),
        u_px=uv[:, 0], v_px=uv[:, 1], z_long_m=z, x_lat_m=np.linspace(-1, 1, n),
        vz_mps=np.full(n, -1.5) if vel else nan, vx_mps=np.full(n, 0.25) if vel else nan,
        std_z_m=nan if std_nan else np.full(n, 0.5), std_x_m=np.full(n, 0.1), reinit=np.zeros(n, bool),
    )  # fmt: skip


def test_result_columns_match_the_schema():
    cols = result_columns(result(3))
    assert tuple(cols) == TRACK_COLUMNS
    assert all(len(v) == 2 for v in cols.values())
    assert cols["frame"].tolist() == [3, 3] and cols["t_s"][0] == pytest.approx(0.3)


def test_csv_is_flushed_per_frame_and_never_holds_nan(tmp_path):
    p = tmp_path / "tracks.csv"
    partial = tmp_path / "tracks.csv.partial"  # the file's name until it is closed
    w = TracksCsvWriter(p)
    assert partial.read_text().strip() == ",".join(TRACK_COLUMNS) and not p.exists()
    w.write(result(0))
    # readable before close: written through
    assert len(read_tracks_csv(partial)) == 2
    w.write(result(1, ids=()))  # a frame without tracks adds nothing
    w.write(result(2, vel=False, std_nan=True))
    assert len(partial.read_text().splitlines()) == 5
    w.close()
    assert p.is_file() and not partial.exists()
    w.close()  # idempotent
    text = p.read_text()
    assert "nan" not in text.lower()
    last = text.splitlines()[-1].split(",")
    for col in ("vz_mps", "vx_mps", "std_z_m"):
        assert last[TRACK_COLUMNS.index(col)] == ""
    df = read_tracks_csv(p)
    assert df["vz_mps"].isna().sum() == 2 and df["z_long_m"].notna().all()
    assert df["class"].tolist() == ["car"] * 4 and df["frame"].dtype.kind == "i"
    assert w.n_rows == 4


def test_read_tracks_csv_errors(tmp_path):
    with pytest.raises(InputDataError, match="not found"):
        read_tracks_csv(tmp_path / "x.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(InputDataError, match="expected columns"):
        read_tracks_csv(bad)


def test_parquet_has_the_schema_and_nulls(tmp_path):
    import pyarrow.parquet as pq

    p = tmp_path / "tracks.parquet"
    w = TracksParquetWriter(p)
    w.write(result(0))
    w.write(result(1, vel=False))
    w.close()
    t = pq.read_table(p)
    assert t.column_names == list(TRACK_COLUMNS)
    assert str(t.schema.field("frame").type) == "int64" and str(t.schema.field("class").type) == "string"
    assert t.column("vz_mps").null_count == 2 and t.column("z_long_m").null_count == 0
    assert b"frontal3d.units" in t.schema.metadata
    df = pd.read_parquet(p)
    assert len(df) == 4 and np.isnan(df["vz_mps"].to_numpy()[2:]).all()


def test_parquet_with_no_rows_keeps_the_schema(tmp_path):
    import pyarrow.parquet as pq

    p = tmp_path / "tracks.parquet"
    w = TracksParquetWriter(p)
    w.close()
    t = pq.read_table(p)
    assert t.num_rows == 0 and t.column_names == list(TRACK_COLUMNS)


def test_video_is_playable_and_annotated(tmp_path):
    p = tmp_path / "a.mp4"
    w = DistanceVideoWriter(p, 10.0)
    for k in range(6):
        w.write(result(k, image=True))
    frame = w.draw(result(6, image=True))
    w.close()
    assert frame.shape == (360, 960, 3)  # 120 px tall -> scale 3
    # the bird's-eye inset sits in the top-right corner and differs from the plain image
    assert np.abs(frame[10:60, -60:-10].astype(int) - 90).mean() > 20
    cap = cv2.VideoCapture(str(p))
    assert cap.isOpened()
    n = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        assert img.shape == (360, 960, 3)
        n += 1
    cap.release()
    assert n == 6


def test_video_needs_images_and_a_frame_rate(tmp_path):
    with pytest.raises(InputDataError, match="fps"):
        DistanceVideoWriter(tmp_path / "a.mp4", 0.0)
    w = DistanceVideoWriter(tmp_path / "a.mp4", 10.0, scale=1.0, birdseye=False)
    with pytest.raises(InputDataError, match="keep_images=True"):
        w.write(result(0))
    w.close()
    assert not (tmp_path / "a.mp4").exists()


def test_video_odd_sizes_are_made_even(tmp_path):
    w = DistanceVideoWriter(tmp_path / "a.mp4", 10.0, scale=1.5)
    w.write(result(0, image=True))  # 320x120 * 1.5 = 480x180
    w.close()
    cap = cv2.VideoCapture(str(tmp_path / "a.mp4"))
    assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (480, 180)
    cap.release()


def test_plots_per_track(tmp_path):
    w = TrackPlotWriter(tmp_path / "plots")
    for k in range(5):
        w.write(result(k, ids=(1, 2) if k < 4 else (1,)))
    w.write(result(5, ids=(7,)))  # one row only: no plot
    w.close()
    names = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert names == ["track_0001.png", "track_0002.png"]
    img = cv2.imread(str(tmp_path / "plots" / "track_0001.png"))
    assert img is not None and img.shape[0] > 200


def test_make_output_sinks(tmp_path):
    sinks, paths = make_output_sinks(tmp_path / "out", video_fps=10.0)
    assert len(sinks) == 4 and paths.video.name == "annotated.mp4" and paths.plots_dir.name == "plots"
    for s in sinks:
        s.close()
    sinks, paths = make_output_sinks(tmp_path / "out2", video_fps=None, plots=False, parquet=False)
    assert len(sinks) == 1 and paths.video is None and paths.parquet is None
    sinks[0].close()


# ---------------------------------------------------------------------------- bird's-eye view
def test_birdseye_geometry():
    v = BirdseyeView(width_px=200, height_px=240, x_range_m=(-20, 20), z_max_m=60)
    ego = v.to_px(0.0, 0.0)
    assert ego[0] == pytest.approx(99.5) and ego[1] > 220  # bottom centre
    ahead, right = v.to_px(0.0, 30.0), v.to_px(5.0, 0.0)
    assert ahead[1] < ego[1] and ahead[0] == pytest.approx(ego[0])
    assert right[0] > ego[0] and right[1] == pytest.approx(ego[1])
    # same scale on both axes: 10 m ahead spans twice the pixels of 5 m to the right
    assert ego[1] - v.to_px(0.0, 10.0)[1] == pytest.approx(2 * (right[0] - ego[0]))
    assert v.to_px(np.zeros(4), np.ones(4)).shape == (4, 2)


def test_birdseye_render_draws_tracks_and_trails():
    v = BirdseyeView()
    bg = v.background()
    assert bg.shape == (240, 200, 3)
    tr = TrailBuffer(window_s=1.0)
    for k in range(20):
        tr.push(0.25 * k, [3], [1.0], [20.0 - 0.2 * k])
    trails = tr.trails()
    assert trails[3].shape == (5, 3)  # the last second only: t = 3.75 .. 4.75 s
    img = v.render(trails, background=bg)
    c, r = np.round(v.to_px(1.0, trails[3][-1, 2])).astype(int)
    assert tuple(img[r, c]) == track_colour_bgr(3)
    tr.drop([3])
    assert tr.trails() == {}


def test_birdseye_draws_the_depth_interval_the_note_and_the_lane():
    v = BirdseyeView()
    bg = v.background()
    lane = v.draw_lane(bg.copy(), 1.75)
    c_lane = round(v.to_px(1.75, 0.0)[0])
    assert (lane[:, c_lane] != bg[:, c_lane]).any(axis=1).sum() > 20  # dashes along the lane's edge
    img = v.render({}, current={3: (-8.0, 30.0)}, background=bg, z_intervals={3: (22.0, 40.0)})
    c = round(v.to_px(-8.0, 0.0)[0])
    for z in (24.0, 38.0):  # on the bar, away from the dot
        assert tuple(img[round(v.to_px(-8.0, z)[1]), c]) == track_colour_bgr(3)
    assert tuple(img[round(v.to_px(-8.0, 45.0)[1]), c]) == tuple(bg[round(v.to_px(-8.0, 45.0)[1]), c])
    plain = v.render({}, current={3: (-8.0, 30.0)}, background=bg)
    noted = v.render({}, current={3: (-8.0, 30.0)}, background=bg, notes={3: "2.4 s"})
    assert (noted != plain).any(axis=2).sum() > (plain != bg).any(axis=2).sum() / 4  # the text is longer


@pytest.mark.parametrize("kwargs", [dict(width_px=10), dict(x_range_m=(5, -5)), dict(z_max_m=0)])
def test_birdseye_errors(kwargs):
    with pytest.raises(InputDataError, match="BirdseyeView"):
        BirdseyeView(**kwargs)


def test_trail_window_error():
    with pytest.raises(InputDataError, match="window_s"):
        TrailBuffer(window_s=0)


def _cue_result(k: int, *, image: bool = False) -> FrameResult:
    """Two tracks: 1 clear, 2 cut by the image's lower border (its visibility flags)."""
    from frontal3d.pipeline.visibility import CUT_BOTTOM, HIDDEN_BOTTOM

    r = result(k, image=image)
    b = r.batch
    batch = ObservationBatch(b.frame_index, b.t_s, b.track_ids, b.class_names, b.contact_uv_px,
                             b.box_height_px, box_xyxy=b.box_xyxy, image_bgr=b.image_bgr,
                             visibility=np.array([0, CUT_BOTTOM | HIDDEN_BOTTOM], np.uint8))  # fmt: skip
    est = {c: getattr(r, c) for c in ("z_long_m", "x_lat_m", "vz_mps", "vx_mps", "std_z_m", "std_x_m")}
    from frontal3d.pipeline.estimation import TrackEstimates

    unknown = ("z_lo_m", "z_hi_m", "x_lo_m", "x_hi_m", "cov_zx_m2", "ttc_s", "ttc_lo_s", "ttc_hi_s")
    te = TrackEstimates(r.track_ids, reinit=r.reinit, height_m=np.full(2, np.nan),
                        cues=np.array(["contact+height", "top+width"], dtype=object),
                        **est, **{c: np.full(2, np.nan) for c in unknown})  # fmt: skip
    return FrameResult.from_estimates(batch, te, "sdre")


def test_cue_columns_are_written_and_read_back(tmp_path):
    r = _cue_result(4)
    assert r.cues.tolist() == ["contact+height", "top+width"]
    assert r.occluded.tolist() == [False, True] and r.truncated.tolist() == ["", "bottom"]
    assert TRACK_COLUMNS[-3:] == ("cues", "occluded", "truncated")
    w = TracksCsvWriter(tmp_path / "tracks.csv")
    w.write(r)
    w.close()
    df = read_tracks_csv(tmp_path / "tracks.csv")
    assert df["cues"].tolist() == ["contact+height", "top+width"]
    assert df["occluded"].tolist() == [False, True] and df["truncated"].tolist() == ["", "bottom"]
    pq = TracksParquetWriter(tmp_path / "tracks.parquet")
    pq.write(r)
    pq.close()
    back = pd.read_parquet(tmp_path / "tracks.parquet")
    assert back["cues"].tolist() == df["cues"].tolist() and back["occluded"].dtype == bool
    assert back["truncated"].tolist() == ["", "bottom"]


def test_a_tracks_csv_of_the_earlier_columns_is_still_read(tmp_path):
    w = TracksCsvWriter(tmp_path / "new.csv")
    w.write(result(1))
    w.close()
    old = pd.read_csv(tmp_path / "new.csv", dtype=str, keep_default_na=False).iloc[:, :-3]
    old.to_csv(tmp_path / "old.csv", index=False)
    df = read_tracks_csv(tmp_path / "old.csv")
    assert tuple(df.columns) == TRACK_COLUMNS
    assert df["cues"].tolist() == ["", ""] and df["truncated"].tolist() == ["", ""]
    assert not df["occluded"].any()
    pd.testing.assert_frame_equal(df.iloc[:, :-3], read_tracks_csv(tmp_path / "new.csv").iloc[:, :-3])
    bad = tmp_path / "bad.csv"
    bad.write_text((tmp_path / "new.csv").read_text().replace(",false,", ",maybe,", 1))
    with pytest.raises(InputDataError, match="occluded: expected true or false"):
        read_tracks_csv(bad)


def test_video_draws_a_box_without_every_cue_dashed_with_a_label_suffix(tmp_path):
    from frontal3d.pipeline.annotate import cue_suffix

    w = DistanceVideoWriter(tmp_path / "v.mp4", fps=10.0, scale=1.0, birdseye=False)
    frame = w.draw(_cue_result(0, image=True))
    col2 = np.array(track_colour_bgr(2))
    box = np.round(_cue_result(0).batch.box_xyxy[1]).astype(int)
    top_edge = frame[box[1] + 1, box[0] + 3 : box[2] - 3]  # inside the line width of 2 px
    drawn = (np.abs(top_edge.astype(int) - col2).sum(axis=1) < 60).mean()
    assert 0.2 < drawn < 0.8  # dashed: part of the edge in the track's colour, part not
    col1 = np.array(track_colour_bgr(1))
    box1 = np.round(_cue_result(0).batch.box_xyxy[0]).astype(int)
    left1 = frame[box1[1] + 14 : box1[3] - 3, box1[0]]
    assert (np.abs(left1.astype(int) - col1).sum(axis=1) < 60).mean() > 0.9  # solid
    assert cue_suffix(True, "bottom", "top+width") == "  [occl, cut bottom: top+width]"
    assert cue_suffix(False, "", "contact+height") == ""
    w.close()
