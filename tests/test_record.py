"""The MCAP recording, read back with the mcap package."""

import cv2
import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import Camera, Pose

pytest.importorskip("foxglove")
mcap_reader = pytest.importorskip("mcap.reader")

from bpcsp.stream import Recorder  # noqa: E402

CAM = Camera.from_fov(64, 48, 60.0)


def _image(i):
    img = np.zeros((48, 64, 3), np.uint8)
    cv2.rectangle(img, (5 + 3 * i, 8), (25 + 3 * i, 30), (255, 255, 255), -1)
    return img


def _read(path):
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        msgs = [(ch.topic, sc.name, sc.encoding, m.log_time, bytes(m.data))
                for sc, ch, m in reader.iter_messages()]
    return summary, msgs


def test_recording_has_every_topic_per_frame(tmp_path):
    path = tmp_path / "run.mcap"
    outline = np.array([[10, 10], [30, 10], [30, 30], [10, 30]], float)
    with Recorder(path) as rec:
        for i in range(5):
            t = 1000.0 + 0.1 * i
            boxes = [("outlet_0", "odom", Pose([2.0, 0.1 * i, 0.3]), (0.006, 0.07, 0.115),
                      (0.1, 0.9, 0.2))]
            if i < 3:
                boxes.append(("light_switch_0", "odom", Pose([2.0, 0.3, 1.2]),
                              (0.006, 0.07, 0.114), (0.9, 0.8, 0.3, 0.8)))
            rec.write_frame(t, _image(i), [outline + i], [outline + i + 0.5] if i else [],
                            {"base_link": ("odom", Pose([0.1 * i, 0, 0])),
                             "camera_optical_frame": ("base_link", Pose([0.1, 0, 0.5]))},
                            boxes, camera=CAM)
        assert rec.n_frames == 5
    summary, msgs = _read(path)
    topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert topics == {"/camera/image/compressed": "foxglove.CompressedImage",
                      "/camera/calibration": "foxglove.CameraCalibration",
                      "/camera/annotations": "foxglove.ImageAnnotations",
                      "/tf": "foxglove.FrameTransforms", "/map": "foxglove.SceneUpdate"}
    counts = {summary.channels[cid].topic: n
              for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts == {t: 5 for t in topics}
    assert {m[2] for m in msgs} == {"protobuf"}
    times = sorted({m[3] for m in msgs})
    assert times == [int(round((1000.0 + 0.1 * i) * 1e9)) for i in range(5)]
    # the JPEG inside each image message decodes to the frame that was written
    images = [m[4] for m in msgs if m[0] == "/camera/image/compressed"]
    for i, data in enumerate(images):
        jpg = np.frombuffer(data[data.index(b"\xff\xd8"):], np.uint8)
        img = cv2.imdecode(jpg, cv2.IMREAD_COLOR)
        assert img.shape == (48, 64, 3)
        assert np.abs(img.astype(int) - _image(i)).mean() < 8
    # a fitted outline adds to the annotations; the switch's deletion shows in /map
    ann = [len(m[4]) for m in msgs if m[0] == "/camera/annotations"]
    assert ann[1] > ann[0]
    scene = [m[4] for m in msgs if m[0] == "/map"]
    assert b"light_switch_0" in scene[2] and b"light_switch_0" in scene[3]   # deletion
    assert b"light_switch_0" not in scene[4]


def test_recorder_errors(tmp_path):
    path = tmp_path / "r.mcap"
    rec = Recorder(path)
    rec.write_frame(0.0, None)
    with pytest.raises(InputError, match=r"expected \(r, g, b\[, a\]\) in \[0, 1\]"):
        rec.write_frame(0.1, None, boxes=[("a", "odom", Pose.identity(), (1, 1, 1),
                                           (2, 0, 0))])
    rec.close()
    with pytest.raises(InputError, match="the recording is closed"):
        rec.write_frame(0.2, None)
    with pytest.raises(InputError, match="exists already"):
        Recorder(path)
    summary, msgs = _read(path)
    assert [m[0] for m in msgs] == ["/camera/annotations"]
    Recorder(path, overwrite=True).close()


def test_two_recordings_do_not_share_channels(tmp_path):
    a, b = Recorder(tmp_path / "a.mcap"), Recorder(tmp_path / "b.mcap")
    a.write_frame(1.0, _image(0))
    b.write_frame(2.0, _image(1))
    b.write_frame(3.0, _image(2))
    a.close()
    b.close()
    assert len(_read(tmp_path / "a.mcap")[1]) == 2    # image + annotations
    assert len(_read(tmp_path / "b.mcap")[1]) == 4


def test_example_record_bag_on_the_bundled_bag(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "record_bag.py"
    spec = importlib.util.spec_from_file_location("record_bag", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "approach.mcap"
    assert mod.main(["--out", str(out), "--frames", "4"]) == 0
    summary, msgs = _read(out)
    counts = {summary.channels[cid].topic: n
              for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts["/camera/image/compressed"] == 4 and counts["/map"] == 4
    scene = [m[4] for m in msgs if m[0] == "/map"]
    assert all(b"outlet_1" in s and b"light_switch_0" in s for s in scene)
