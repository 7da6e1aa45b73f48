"""Stream sources: bags written by rosbags (ROS 2 sqlite3 / MCAP, ROS 1), video via
cv2.VideoWriter, stamped manifests; and every way they can be broken."""

import json

import cv2
import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import CAMERA_OPTICAL_IN_LINK, Camera, Pose
from bpcsp.io import BagWriter, open_source, write_camera_info

pytest.importorskip("rosbags")

CAM = Camera.from_fov(64, 48, 60.0)
CAM_IN_BASE = Pose([0.15, 0.0, 0.5])          # camera_link in base_link


def base_at(t):
    """The robot drives along x at 0.5 m/s and turns slowly."""
    return Pose.from_euler([0.5 * (t - 100.0), 0.1, 0.0], yaw=0.2 * (t - 100.0))


def image_of(i):
    img = np.zeros((48, 64, 3), np.uint8)
    img[:, :, 1] = (30 * i) % 256
    cv2.rectangle(img, (10 + i, 10), (30 + i, 30), (255, 255, 255), -1)
    return img


def write_bag(path, *, storage="mcap", n=6, topic="/camera/image_raw", tf_camera=True,
              camera_info=True, encoding=None, compressed=None, corrupt=(), extra_topics=()):
    with BagWriter(path, storage=storage) as bag:
        if tf_camera:
            bag.write_tf(99.9, [("base_link", "camera_link", CAM_IN_BASE),
                                ("camera_link", "camera_optical_frame",
                                 CAMERA_OPTICAL_IN_LINK)], static=True)
        for k in range(5 * n):       # tf at 50 Hz, images at 10 Hz
            t = 99.95 + 0.02 * k
            bag.write_tf(t, [("odom", "base_link", base_at(t))])
        for i in range(n):
            t = 100.0 + 0.1 * i
            if camera_info:
                bag.write_camera_info(topic.rsplit("/", 2)[0] + "/camera_info"
                                      if topic.endswith("/compressed")
                                      else topic.rsplit("/", 1)[0] + "/camera_info", t, CAM)
            if i in corrupt:
                bag.write_image(topic, t, None, compressed=True, data=b"\xff\xd8garbage")
            else:
                bag.write_image(topic, t, image_of(i), encoding=encoding,
                                compressed=compressed)
        for et in extra_topics:
            bag.write_image(et, 100.0, image_of(0))
    return path


def expected_camera(t):
    return base_at(t).compose(CAM_IN_BASE).compose(CAMERA_OPTICAL_IN_LINK)


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "ros1"])
def test_bag_frames_carry_image_camera_and_pose(tmp_path, kind):
    path = tmp_path / ("in.bag" if kind == "ros1" else "bag")
    write_bag(path, storage="mcap" if kind == "ros1" else kind, encoding="rgb8")
    src = open_source(path)
    assert src.kind == ("ros1" if kind == "ros1" else "ros2")
    assert src.image_topic == "/camera/image_raw"
    assert src.camera_info_topic == "/camera/camera_info"
    frames = list(src)
    assert [f.index for f in frames] == list(range(6))
    assert [f.stamp for f in frames] == pytest.approx([100.0 + 0.1 * i for i in range(6)])
    for i, f in enumerate(frames):
        assert f.ok, f.error
        assert np.array_equal(f.image, image_of(i))          # rgb8 came back as BGR
        np.testing.assert_allclose(f.camera.K, CAM.K)
        assert f.camera_in_fixed.allclose(expected_camera(f.stamp), atol=1e-9)
        assert f.base_in_fixed.allclose(base_at(f.stamp), atol=1e-9)
        assert f.fixed_frame == "odom" and f.camera_frame == "camera_optical_frame"


def test_bare_mcap_file_and_compressed_images(tmp_path):
    bag = write_bag(tmp_path / "bag", topic="/cam/image_raw/compressed")
    mcap = next(bag.glob("*.mcap"))
    frames = list(open_source(mcap))
    assert len(frames) == 6 and all(f.ok for f in frames)
    # JPEG: close to the original, BGR
    assert np.abs(frames[2].image.astype(int) - image_of(2)).mean() < 6


def test_raw_mono8_image_is_gray(tmp_path):
    write_bag(tmp_path / "bag", storage="sqlite3", n=2)
    with BagWriter(tmp_path / "mono") as b:
        b.write_tf(0.0, [("odom", "camera_optical_frame", Pose.identity())], static=True)
        b.write_camera_info("/c/camera_info", 1.0, CAM)
        b.write_image("/c/image", 1.0, image_of(1)[:, :, 1])
    (f,) = list(open_source(tmp_path / "mono"))
    assert f.ok and f.image.ndim == 2 and np.array_equal(f.image, image_of(1)[:, :, 1])


def test_tf_without_the_camera_chain_gives_per_frame_errors(tmp_path):
    frames = list(open_source(write_bag(tmp_path / "bag", tf_camera=False)))
    assert len(frames) == 6
    for f in frames:
        assert not f.ok and f.camera_in_fixed is None and f.image is not None
        assert f.error.startswith("no camera pose at t=")
        assert "unknown frame 'camera_optical_frame'" in f.error
        assert "\n" not in f.error


def test_a_fixed_camera_pose_completes_the_chain(tmp_path):
    src = open_source(write_bag(tmp_path / "bag", tf_camera=False),
                      camera_pose={"parent": "base_link", "child": "camera_link",
                                   "xyz": list(CAM_IN_BASE.xyz),
                                   "quat_xyzw": list(CAM_IN_BASE.quat_xyzw)})
    f = list(src)[3]
    assert f.ok and f.camera_in_fixed.allclose(expected_camera(f.stamp), atol=1e-9)


def test_tf_extrapolation_is_a_per_frame_error(tmp_path):
    # images past the end of tf by more than the tolerance
    path = tmp_path / "bag"
    with BagWriter(path) as bag:
        bag.write_tf(0.0, [("base_link", "camera_optical_frame", Pose.identity())],
                     static=True)
        bag.write_tf(1.0, [("odom", "base_link", Pose.identity())])
        bag.write_tf(1.1, [("odom", "base_link", Pose.identity())])
        bag.write_camera_info("/camera/camera_info", 1.0, CAM)
        for t in (1.0, 1.12, 1.5):
            bag.write_image("/camera/image_raw", t, image_of(0))
    frames = list(open_source(path))
    assert [f.ok for f in frames] == [True, True, False]
    assert "extrapolation" in frames[2].error and "0.400 s after the last" in frames[2].error


def test_camera_info_never_arriving_is_one_line_input_error(tmp_path):
    path = write_bag(tmp_path / "bag", camera_info=False)
    with pytest.raises(InputError, match=r"no camera_info topic for /camera/image_raw"):
        open_source(path)
    # a topic that exists but carries nothing: connection without messages is not
    # writable with rosbags, so name a topic that is absent
    with pytest.raises(InputError, match=r"no topic '/camera/camera_info'"):
        open_source(path, camera_info_topic="/camera/camera_info")
    # a YAML rescues it
    yaml_path = tmp_path / "cam.yaml"
    write_camera_info(CAM, yaml_path)
    assert all(f.ok for f in open_source(path, camera_info=yaml_path))


def test_unreadable_encoding_and_corrupt_jpeg_are_per_frame_errors(tmp_path):
    frames = list(open_source(write_bag(tmp_path / "a", encoding="16UC1")))
    assert all(f.error == "unsupported image encoding '16UC1'; expected one of mono8, "
               "8UC1, bgr8, rgb8, 8UC3, bgra8, rgba8" for f in frames)
    frames = list(open_source(write_bag(tmp_path / "b", topic="/camera/image/compressed",
                                        corrupt={2})))
    assert [f.ok for f in frames] == [True, True, False, True, True, True]
    assert frames[2].error.startswith("cannot decode the jpeg image (9 bytes")
    assert frames[2].camera is not None and frames[2].image is None


@pytest.mark.parametrize("kind", ["ros1", "mcap", "sqlite3"])
def test_truncated_bag_is_one_line_error_and_keeps_earlier_frames(tmp_path, kind):
    path = tmp_path / ("in.bag" if kind == "ros1" else "bag")
    write_bag(path, storage="mcap" if kind == "ros1" else kind, n=30)
    data_file = path if kind == "ros1" else next(f for f in path.iterdir()
                                                 if f.suffix in (".mcap", ".db3"))
    raw = data_file.read_bytes()
    # a truncated header: nothing readable
    data_file.write_bytes(raw[:20])
    with pytest.raises(InputError, match=r"cannot read the bag") as info:
        list(open_source(path))
    assert "\n" not in str(info.value)
    # cut in the middle: frames before the cut, or a one-line error at open
    data_file.write_bytes(raw[:len(raw) * 2 // 3])
    got = []
    try:
        for f in open_source(path):
            got.append(f)
    except InputError as exc:
        assert "\n" not in str(exc)
        assert "cannot read the bag" in str(exc) or "breaks off after" in str(exc)
    assert all(f.ok for f in got)


def test_killed_mcap_recording_yields_its_complete_chunks(tmp_path):
    # rosbags closes an MCAP chunk every MiB: 30 raw 320x240 frames make 6 or 7 chunks
    cam = Camera.from_fov(320, 240, 60.0)
    path = tmp_path / "bag"
    rng = np.random.default_rng(0)
    with BagWriter(path) as bag:
        bag.write_tf(0.0, [("odom", "camera_optical_frame", Pose.identity())], static=True)
        for i in range(30):
            bag.write_camera_info("/camera/camera_info", 1.0 + 0.1 * i, cam)
            bag.write_image("/camera/image_raw", 1.0 + 0.1 * i,
                            rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    data_file = next(path.glob("*.mcap"))
    raw = data_file.read_bytes()
    data_file.write_bytes(raw[:len(raw) * 2 // 3])
    (path / "metadata.yaml").unlink()          # a killed recorder writes none
    src = open_source(path)
    assert src.warnings[0].startswith("rosbags cannot open the bag (FileNotFoundError: ")
    assert "complete messages of bag.mcap in file order" in src.warnings[0]
    got = list(src)
    assert 10 <= len(got) < 30 and all(f.ok for f in got)
    assert [f.index for f in got] == list(range(len(got)))
    assert [f.stamp for f in got] == pytest.approx([1.0 + 0.1 * i for i in range(len(got))])


def test_default_topics_and_their_errors(tmp_path):
    path = write_bag(tmp_path / "two", extra_topics=("/other/image_raw",))
    with pytest.raises(InputError, match=r"several image topics \(/camera/image_raw, "
                       r"/other/image_raw\); choose one with --image-topic"):
        open_source(path)
    assert open_source(path, image_topic="/camera/image_raw").image_topic == \
        "/camera/image_raw"
    with pytest.raises(InputError, match=r"no topic '/nope'"):
        open_source(path, image_topic="/nope")
    with BagWriter(tmp_path / "notf") as b:
        b.write_camera_info("/camera/camera_info", 0.0, CAM)
    with pytest.raises(InputError, match=r"no sensor_msgs/Image or CompressedImage topic; "
                       r"topics: /camera/camera_info \(sensor_msgs/msg/CameraInfo\)"):
        open_source(tmp_path / "notf")


def test_unknown_paths(tmp_path):
    with pytest.raises(InputError, match="no such file or directory"):
        open_source(tmp_path / "missing.bag")
    (tmp_path / "x.txt").write_text("hi")
    with pytest.raises(InputError, match="unknown kind of source '.txt'"):
        open_source(tmp_path / "x.txt")


# --- video ----------------------------------------------------------------------------
def _video(tmp_path, n=8, fps=10.0):
    path = tmp_path / "v.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (64, 48))
    assert vw.isOpened()
    for i in range(n):
        vw.write(image_of(i))
    vw.release()
    yaml_path = tmp_path / "cam.yaml"
    write_camera_info(CAM, yaml_path)
    return path, yaml_path


def test_video_with_stamped_base_poses_and_a_fixed_mount(tmp_path):
    path, yaml_path = _video(tmp_path)
    poses = tmp_path / "poses.jsonl"
    with poses.open("w") as fh:
        for k in range(50):
            t = 100.0 + 0.02 * k
            fh.write(json.dumps({"stamp": t, "parent": "odom", "child": "base_link",
                                 **base_at(t).to_dict()}) + "\n")
    mount = {"parent": "base_link", "child": "camera_link", **CAM_IN_BASE.to_dict()}
    frames = list(open_source(path, camera_info=yaml_path, poses=poses, camera_pose=mount))
    assert len(frames) == 8 and all(f.ok for f in frames)
    assert [f.stamp for f in frames] == pytest.approx([100.0 + 0.1 * i for i in range(8)])
    for f in frames:
        assert f.camera_in_fixed.allclose(expected_camera(f.stamp), atol=1e-9)
    assert np.abs(frames[3].image.astype(int) - image_of(3)).mean() < 8


def test_video_with_a_fixed_camera_and_its_errors(tmp_path):
    path, yaml_path = _video(tmp_path, n=3)
    frames = list(open_source(path, camera_info=yaml_path, camera_pose="0 0 1 0 0 0 1"))
    assert [f.stamp for f in frames] == pytest.approx([0.0, 0.1, 0.2])
    assert all(f.ok and f.camera_in_fixed == Pose([0, 0, 1]) for f in frames)
    with pytest.raises(InputError, match="a video needs a camera_info YAML"):
        open_source(path, camera_pose="0 0 1 0 0 0 1")
    with pytest.raises(InputError, match="a video needs a camera pose"):
        open_source(path, camera_info=yaml_path)
    bad = tmp_path / "p.jsonl"
    bad.write_text('{"stamp": 0, "xyz": [0, 0, 0], "quat_xyzw": [0, 0, 0, 0]}\n')
    with pytest.raises(InputError, match=r"p\.jsonl:1: quat_xyzw: expected a unit quat"):
        open_source(path, camera_info=yaml_path, poses=bad)
    # poses that end before the video does: per-frame errors
    short = tmp_path / "s.jsonl"
    short.write_text('{"stamp": 0, "xyz": [0, 0, 0], "quat_xyzw": [0, 0, 0, 1]}\n'
                     '{"stamp": 0.1, "xyz": [0, 0, 0], "quat_xyzw": [0, 0, 0, 1]}\n')
    frames = list(open_source(path, camera_info=yaml_path, poses=short))
    assert [f.ok for f in frames] == [True, True, False]
    assert "extrapolation" in frames[2].error


# --- stamped manifest -----------------------------------------------------------------
def test_stamped_manifest_in_stamp_order_with_bad_lines(tmp_path):
    write_camera_info(CAM, tmp_path / "cam.yaml")
    lines = []
    for i, t in enumerate([2.0, 1.0, 3.0]):
        cv2.imwrite(str(tmp_path / f"{i}.png"), image_of(i))
        cam = expected_camera(100 + t)
        lines.append({"image": f"{i}.png", "stamp": t, "camera_info": "cam.yaml",
                      "camera_pose": {"parent": "odom", "child": "camera_optical_frame",
                                      **cam.to_dict()}})
    lines.append({"image": "0.png", "stamp": 4.0, "camera_info": "cam.yaml",
                  "camera_pose": {"parent": "base_link", "child": "camera_link",
                                  **CAM_IN_BASE.to_dict()},
                  "base_pose": {"parent": "odom", "child": "base_link",
                                **base_at(104.0).to_dict()}})
    lines.append({"image": "missing.png", "stamp": 5.0, "camera_info": "cam.yaml",
                  "camera_pose": lines[0]["camera_pose"]})
    lines.append({"image": "0.png", "stamp": 6.0, "camera_info": "cam.yaml",
                  "camera_pose": {"parent": "map", **expected_camera(0).to_dict()}})
    text = "\n".join(json.dumps(x) for x in lines) + "\nnot json\n"
    (tmp_path / "m.jsonl").write_text(text)
    frames = list(open_source(tmp_path / "m.jsonl"))
    assert [f.name for f in frames[:3]] == ["1.png", "0.png", "2.png"]
    assert [f.stamp for f in frames[:4]] == [1.0, 2.0, 3.0, 4.0]
    assert all(f.ok for f in frames[:4])
    assert frames[0].camera_in_fixed.allclose(expected_camera(101.0), atol=1e-12)
    assert frames[3].camera_in_fixed.allclose(expected_camera(104.0), atol=1e-9)
    assert frames[3].base_in_fixed.allclose(base_at(104.0), atol=1e-12)
    assert "no such image file" in frames[4].error
    assert frames[5].error.endswith("m.jsonl:6: camera_pose.parent is 'map'; expected the "
                                    "fixed frame 'odom' (or 'base_link' with a base_pose)")
    assert frames[6].error.endswith("m.jsonl:7: not valid JSON (Expecting value)")


def test_the_bundled_bag_reads_and_matches_its_truth():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "examples" / "data"
    src = open_source(root / "approach_easy")
    assert (src.kind, src.image_topic, src.camera_info_topic, src.n_frames) == \
        ("ros2", "/camera/image_raw/compressed", "/camera/camera_info", 40)
    truth = json.loads((root / "approach_easy_truth.json").read_text())
    frames = list(src)
    assert len(frames) == len(truth["frames"]) == 40
    for f, tr in zip(frames, truth["frames"]):
        assert f.ok and f.image.shape == (480, 640, 3)
        want = Pose(tr["camera_in_odom"]["xyz"], tr["camera_in_odom"]["quat_xyzw"])
        assert f.camera_in_fixed.allclose(want, atol=1e-9)
        assert all(o["in_view"] for o in tr["objects"].values())


def test_frames_come_in_header_stamp_order_and_gray_jpeg_stays_gray(tmp_path):
    path = tmp_path / "bag"
    stamps = [1.0, 1.2, 1.1, 1.3]          # header stamps; log times in write order
    with BagWriter(path) as bag:
        bag.write_tf(0.0, [("odom", "camera_optical_frame", Pose.identity())], static=True)
        bag.write_camera_info("/camera/camera_info", 0.5, CAM)
        T = bag.typestore.types["sensor_msgs/msg/CompressedImage"]
        for i, st in enumerate(stamps):
            ok, buf = cv2.imencode(".jpg", image_of(i)[:, :, 1])      # a gray JPEG
            msg = T(header=bag.header(st, "camera_optical_frame"), format="jpeg",
                    data=np.frombuffer(buf.tobytes(), np.uint8))
            bag.write_raw("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage",
                          1.0 + 0.1 * i, msg)
    frames = list(open_source(path))
    assert [f.stamp for f in frames] == pytest.approx(sorted(stamps))
    assert [f.index for f in frames] == [0, 2, 1, 3]
    assert all(f.ok and f.image.ndim == 2 for f in frames)
