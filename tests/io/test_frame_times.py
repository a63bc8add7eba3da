"""Frame times of image folders: stamp files of every form, stamps in file names, which one was used."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.frame_times import read_stamp_file
from frontal3d.io.video import ImageFolderReader, read_timestamps_file


def _images(d: Path, names: list[str]) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for n in names:
        cv2.imwrite(str(d / n), np.full((8, 8, 3), 100, np.uint8))
    return d


def test_index_time_file_with_more_stamps_than_images(tmp_path):
    d = _images(tmp_path / "cam", ["000003.png", "000005.png", "000006.png"])
    stamps = tmp_path / "stamps.txt"
    rows = "".join(f"{i} {1513274400_000000000 + i * 50_000_000}\n" for i in range(10))
    stamps.write_text("# index timestamp_ns\n" + rows)
    r = ImageFolderReader(d, timestamps=stamps)
    np.testing.assert_allclose(r.times_s, [0.0, 0.1, 0.15], atol=1e-12)
    assert r.timing == ("stamps.txt ('index time' lines (ns), 10 stamps, by the frame index in the image "
                        "names)")
    assert [f.t_s for f in r] == pytest.approx([0.0, 0.1, 0.15])
    stamps.write_text("frame,time_s\n0,100.00\n3,100.30\n5,100.50\n")  # a header, commas; frame 6 missing
    with pytest.raises(InputDataError, match=r"no stamp for frame index 6 \(000006.png\)"):
        ImageFolderReader(d, timestamps=stamps)
    stamps.write_text("3 1.0\n5 2.0\n6 3.0\n")  # as many stamps as images: in order
    np.testing.assert_allclose(ImageFolderReader(d, timestamps=stamps).times_s, [0.0, 1.0, 2.0])
    stamps.write_text("0 1.0\n0 2.0\n")
    with pytest.raises(InputDataError, match="frame index 0 appears twice"):
        read_stamp_file(stamps)


def test_one_stamp_per_line_in_s_ms_us_ns_and_kitti(tmp_path):
    p = tmp_path / "t.txt"
    for lines, unit in ((["10.0", "10.1", "10.25"], "s"),
                        (["1513274400000", "1513274400100", "1513274400250"], "ms"),
                        (["1513274400000000", "1513274400100000", "1513274400250000"], "us"),
                        (["1513274400000000000", "1513274400100000000", "1513274400250000000"], "ns")):
        p.write_text("\n".join(lines) + "\n")
        np.testing.assert_allclose(read_timestamps_file(p), [0.0, 0.1, 0.25], atol=1e-9)
        assert read_stamp_file(p).form == f"one stamp per line ({unit})"
    p.write_text("2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.074268829\n")
    assert read_stamp_file(p).form == "KITTI date-time lines"
    np.testing.assert_allclose(read_timestamps_file(p), [0.0, 0.109879384], atol=1e-9)
    # a KITTI raw stamp file listing more frames than the folder holds: matched by the image index
    d = _images(tmp_path / "data", ["0000000001.png", "0000000002.png"])
    p.write_text("2011-09-26 13:02:25.9\n2011-09-26 13:02:26.0\n2011-09-26 13:02:26.2\n")
    np.testing.assert_allclose(ImageFolderReader(d, timestamps=p).times_s, [0.0, 0.2], atol=1e-9)


def test_time_name_files(tmp_path):
    d = _images(tmp_path / "rgb", ["a.png", "b.png", "c.png"])
    tum = tmp_path / "rgb.txt"  # TUM RGB-D: "timestamp filename", comments
    tum.write_text("# color images\n# timestamp filename\n1305031102.175304 rgb/a.png\n"
                   "1305031102.211214 rgb/b.png\n1305031102.243211 rgb/c.png\n1305031102.275326 rgb/d.png\n")
    r = ImageFolderReader(d, timestamps=tum)
    np.testing.assert_allclose(r.times_s, [0.0, 0.03591, 0.067907], atol=1e-9)
    assert "by file name" in r.timing and "'time name' lines (s)" in r.timing
    tum.write_text("a.png 5.0\nc.png 5.2\n")
    with pytest.raises(InputDataError, match="no stamp for the image 'b.png'"):
        ImageFolderReader(d, timestamps=tum)
    tum.write_text("1 2 3\n")
    with pytest.raises(InputDataError, match="expected one stamp per line, 'index time' or 'time name'"):
        read_stamp_file(tum)


def test_stamps_in_the_file_names(tmp_path):
    d = _images(tmp_path / "s", ["1513274400.100000.png", "1513274400.150000.png", "1513274400.300000.png"])
    r = ImageFolderReader(d)
    np.testing.assert_allclose(r.times_s, [0.0, 0.05, 0.2], atol=1e-9)
    assert r.timing == "stamps in the image names (s)" and r.fps == pytest.approx(1 / 0.1)
    ns = _images(tmp_path / "ns", ["left_1513274400100000000.png", "left_1513274400200000000.png"])
    np.testing.assert_allclose(ImageFolderReader(ns).times_s, [0.0, 0.1], atol=1e-9)
    kitti = _images(tmp_path / "k", ["0000000000.png", "0000000001.png"])  # indices, not stamps
    with pytest.raises(InputDataError, match="frame times unknown: give fps=.*--timestamps FILE"):
        ImageFolderReader(kitti)
    odd = _images(tmp_path / "b", ["img_2.5.png", "img_10.5.png", "img_3.5.png"])  # natural order
    np.testing.assert_allclose(ImageFolderReader(odd).times_s, [0.0, 1.0, 8.0])


def test_stamp_files_beside_the_images_and_which_was_used(tmp_path):
    seq = tmp_path / "sequences" / "00"
    d = _images(seq / "image_2", ["000000.png", "000001.png"])
    (seq / "times.txt").write_text("0.000000e+00\n1.036000e-01\n")  # KITTI odometry layout
    r = ImageFolderReader(d)
    np.testing.assert_allclose(r.times_s, [0.0, 0.1036])
    assert r.timing == "times.txt (one stamp per line (s), 2 stamps, in order)"
    assert ImageFolderReader(d, fps=5.0).timing == "5 fps (frame k at k / fps)"
