"""bpcsp.io: ROS camera_info YAML files, image reading and grayscale conversion."""

import textwrap

import cv2
import numpy as np
import pytest
import yaml

from bpcsp.errors import InputError
from bpcsp.geometry import Camera
from bpcsp.features import to_gray
from bpcsp.io import camera_info_dict, load_yaml, read_camera_info, read_image, write_camera_info

# A camera_info file as camera_calibration writes it (ROS camera_calibration_parsers keys)
ROS_CAMERA_INFO = """\
image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [600.0, 0.0, 320.5, 0.0, 610.0, 240.25, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.25, 0.08, 0.001, -0.0015, -0.01]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [598.5, 0.0, 321.0, 0.0, 0.0, 607.25, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
"""

K = np.array([[600.0, 0.0, 320.5], [0.0, 610.0, 240.25], [0.0, 0.0, 1.0]])
DIST = np.array([-0.25, 0.08, 0.001, -0.0015, -0.01])


# ---------------------------------------------------------------------------------------
# camera_info
# ---------------------------------------------------------------------------------------

def test_read_ros_camera_info(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text(ROS_CAMERA_INFO)
    cam = read_camera_info(path)
    assert (cam.width, cam.height, cam.name) == (640, 480, "narrow_stereo")
    assert cam.distortion_model == "plumb_bob"
    np.testing.assert_array_equal(cam.K, K)
    np.testing.assert_array_equal(cam.dist, DIST)
    np.testing.assert_array_equal(cam.rectification, np.eye(3))
    np.testing.assert_array_equal(cam.projection, [[598.5, 0, 321, 0], [0, 607.25, 239.5, 0],
                                                   [0, 0, 1, 0]])
    assert cam.has_distortion


def test_ros_camera_info_round_trip(tmp_path):
    src = tmp_path / "camera.yaml"
    src.write_text(ROS_CAMERA_INFO)
    cam = read_camera_info(src)
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    write_camera_info(cam, first)
    again = read_camera_info(first)
    write_camera_info(again, second)
    assert first.read_text() == second.read_text()
    for attr in ("K", "dist", "rectification", "projection"):
        np.testing.assert_array_equal(getattr(again, attr), getattr(cam, attr))
    assert (again.width, again.height, again.name, again.distortion_model) == \
        (cam.width, cam.height, cam.name, cam.distortion_model)
    # the written file holds the same values as the ROS original
    assert yaml.safe_load(first.read_text()) == yaml.safe_load(ROS_CAMERA_INFO)


@pytest.mark.parametrize("dist, model", [
    (None, "plumb_bob"),
    (DIST, "plumb_bob"),
    (np.random.default_rng(4).normal(scale=0.01, size=8), "rational_polynomial"),
])
def test_camera_round_trip(tmp_path, dist, model):
    cam = Camera(K, 1280, 720, dist=dist, name="head_camera", distortion_model=model)
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    write_camera_info(cam, first)
    text = first.read_text()
    back = read_camera_info(first)
    write_camera_info(back, second)
    assert second.read_text() == text
    np.testing.assert_array_equal(back.K, cam.K)
    np.testing.assert_array_equal(back.dist, cam.dist)
    np.testing.assert_array_equal(back.projection, cam.projection)
    assert (back.width, back.height, back.name, back.distortion_model) == \
        (1280, 720, "head_camera", model)
    assert list(yaml.safe_load(text)) == list(camera_info_dict(cam))


def test_minimal_camera_info_defaults(tmp_path):
    path = tmp_path / "min.yaml"
    path.write_text("image_width: 320\nimage_height: 240\ncamera_matrix:\n  rows: 3\n"
                    "  cols: 3\n  data: [300, 0, 160, 0, 300, 120, 0, 0, 1]\n")
    cam = read_camera_info(path)
    np.testing.assert_array_equal(cam.dist, np.zeros(5))
    assert cam.name == "camera" and cam.distortion_model == "plumb_bob"
    np.testing.assert_array_equal(cam.projection[:, :3], cam.K)


def _edit(**changes):
    """ROS_CAMERA_INFO with top-level keys replaced (None deletes the key)."""
    data = yaml.safe_load(ROS_CAMERA_INFO)
    for key, value in changes.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    return yaml.safe_dump(data, sort_keys=False)


def _matrix(rows, cols, data):
    return {"rows": rows, "cols": cols, "data": data}


_K9 = [600.0, 0.0, 320.5, 0.0, 610.0, 240.25, 0.0, 0.0, 1.0]

BAD_CAMERA_INFOS = [
    pytest.param(_edit(image_width=None), r"image_width: missing key", id="missing-width"),
    pytest.param(_edit(image_height=None), r"image_height: missing key", id="missing-height"),
    pytest.param(_edit(camera_matrix=None), r"camera_matrix: missing key", id="missing-K"),
    pytest.param(_edit(camera_matrix=_matrix(3, 3, [float("nan")] + _K9[1:])),
                 r"camera_matrix\.data: contains NaN or infinity", id="nan-in-K"),
    pytest.param(ROS_CAMERA_INFO.replace("data: [600.0,", "data: [.nan,"),
                 r"camera_matrix\.data: contains NaN or infinity", id="yaml-nan-in-K"),
    pytest.param(_edit(camera_matrix=_matrix(3, 3, [0.0] + _K9[1:])),
                 r"camera_matrix: focal lengths must be positive, got fx=0", id="zero-fx"),
    pytest.param(_edit(camera_matrix=_matrix(3, 3, _K9[:4] + [-610.0] + _K9[5:])),
                 r"camera_matrix: focal lengths must be positive.*fy=-610", id="negative-fy"),
    pytest.param(_edit(camera_matrix=_matrix(2, 3, _K9[:6])),
                 r"camera_matrix: expected rows: 3, cols: 3, got rows: 2, cols: 3",
                 id="K-2x3"),
    pytest.param(_edit(camera_matrix=_matrix(3, 3, _K9[:8])),
                 r"camera_matrix\.data: expected 9 values, got 8", id="K-8-values"),
    pytest.param(_edit(camera_matrix=_matrix(3, 3, ["a"] * 9)),
                 r"camera_matrix\.data: expected numbers in data", id="K-strings"),
    pytest.param(_edit(camera_matrix=[1, 2, 3]),
                 r"camera_matrix: expected a mapping with rows, cols and data", id="K-list"),
    pytest.param(_edit(projection_matrix=_matrix(3, 3, _K9)),
                 r"projection_matrix: expected rows: 3, cols: 4, got rows: 3, cols: 3",
                 id="P-3x3"),
    pytest.param(_edit(rectification_matrix=_matrix(3, 3, [1, 0, 0, 0, 1, 0, 0, 0])),
                 r"rectification_matrix\.data: expected 9 values, got 8", id="R-8-values"),
    pytest.param(_edit(distortion_model="kannala_brandt"),
                 r"distortion_model: unknown distortion model 'kannala_brandt'; expected "
                 r"plumb_bob or rational_polynomial", id="unknown-distortion-model"),
    pytest.param(_edit(distortion_model="equidistant",
                       distortion_coefficients=_matrix(1, 4, [0.1, 0, 0, 0])),
                 r"distortion_model: the equidistant \(fisheye\) model is not supported",
                 id="equidistant"),
    pytest.param(_edit(distortion_coefficients=_matrix(1, 6, [0.0] * 6)),
                 r"distortion_coefficients: expected 4, 5, 8, 12 or 14 coefficients, got 6",
                 id="six-coefficients"),
    pytest.param(_edit(distortion_coefficients=_matrix(2, 5, [0.0] * 5)),
                 r"distortion_coefficients: expected rows: 1, cols: 5, got rows: 2",
                 id="dist-rows"),
    pytest.param(_edit(distortion_coefficients=_matrix(1, 5, "0 0 0 0 0")),
                 r"distortion_coefficients\.data: expected a list of numbers",
                 id="dist-data-string"),
    pytest.param(_edit(distortion_coefficients=[0, 0, 0, 0, 0]),
                 r"distortion_coefficients: expected a mapping", id="dist-list"),
    pytest.param(_edit(image_width=-640), r"image_width: expected a positive integer, got -640",
                 id="negative-width"),
    pytest.param(_edit(image_height="480"),
                 r"image_height: expected a positive integer, got '480'", id="string-height"),
    pytest.param("image_width: 640\ncamera_matrix: {rows: 3, cols: [3\n",
                 r"not valid YAML", id="unparsable-yaml"),
    pytest.param("- 640\n- 480\n", r"expected a mapping at the top level, got list",
                 id="top-level-list"),
    pytest.param("", r"expected a mapping at the top level, got NoneType", id="empty-file"),
]


@pytest.mark.parametrize("text, match", BAD_CAMERA_INFOS)
def test_bad_camera_info(tmp_path, text, match):
    path = tmp_path / "bad_camera.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=r"bad_camera\.yaml: " + match) as info:
        read_camera_info(path)
    assert info.value.source == str(path)


def test_missing_camera_info_file(tmp_path):
    with pytest.raises(InputError, match=r"absent\.yaml: cannot read file"):
        read_camera_info(tmp_path / "absent.yaml")


def test_load_yaml_names_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("a: 1\nb: [1, 2]\n")
    assert load_yaml(path) == {"a": 1, "b": [1, 2]}
    path.write_text("a: [1, 2\n")
    with pytest.raises(InputError, match=r"x\.yaml: not valid YAML"):
        load_yaml(path)


# ---------------------------------------------------------------------------------------
# to_gray
# ---------------------------------------------------------------------------------------

@pytest.fixture
def bgr():
    return np.random.default_rng(0).integers(0, 256, (6, 7, 3), dtype=np.uint8)


def test_to_gray_uint8_gray_unchanged():
    img = np.random.default_rng(1).integers(0, 256, (5, 4), dtype=np.uint8)
    out = to_gray(img)
    assert out.dtype == np.uint8 and out.shape == (5, 4)
    np.testing.assert_array_equal(out, img)
    np.testing.assert_array_equal(to_gray(img[:, :, None]), img)  # (H, W, 1)


def test_to_gray_bgr_and_bgra(bgr):
    out = to_gray(bgr)
    assert out.dtype == np.uint8 and out.shape == (6, 7)
    np.testing.assert_array_equal(out, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    bgra = np.dstack([bgr, np.random.default_rng(2).integers(0, 256, (6, 7), dtype=np.uint8)])
    np.testing.assert_array_equal(to_gray(bgra), out)  # alpha is ignored


@pytest.mark.parametrize("bgr_pixel, gray", [
    ((255, 0, 0), 29),      # blue: 0.114
    ((0, 255, 0), 150),     # green: 0.587
    ((0, 0, 255), 76),      # red: 0.299
    ((255, 255, 255), 255),
])
def test_to_gray_channel_order_is_bgr(bgr_pixel, gray):
    img = np.zeros((2, 2, 3), np.uint8) + np.array(bgr_pixel, np.uint8)
    np.testing.assert_array_equal(to_gray(img), gray)


def test_to_gray_uint16_scaled():
    img = np.array([[0, 257, 257 * 128], [257 * 200, 65535, 256]], dtype=np.uint16)
    out = to_gray(img)
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, [[0, 1, 128], [200, 255, 1]])


def test_to_gray_uint16_bgr(bgr):
    np.testing.assert_allclose(to_gray(bgr.astype(np.uint16) * 257).astype(int),
                               to_gray(bgr).astype(int), atol=1)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_to_gray_float_unit_range(dtype):
    img = np.array([[0.0, 0.5, 1.0], [-0.2, 1.5, 0.25]], dtype=dtype)
    out = to_gray(img)
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, [[0, 128, 255], [0, 255, 64]])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_to_gray_float_colour(bgr, dtype):
    img = (bgr / 255.0).astype(dtype)
    np.testing.assert_allclose(to_gray(img).astype(int), to_gray(bgr).astype(int), atol=1)
    bgra = np.dstack([img, np.ones(img.shape[:2], dtype)])
    np.testing.assert_allclose(to_gray(bgra).astype(int), to_gray(bgr).astype(int), atol=1)


@pytest.mark.parametrize("image, match", [
    (np.zeros((0, 5), np.uint8), r"image: image is empty \(shape \(0, 5\)\)"),
    (np.zeros((4, 0, 3), np.uint8), r"image: image is empty"),
    (np.zeros((4, 5, 2), np.uint8), r"image: expected 1, 3 or 4 channels, got 2"),
    (np.zeros((4, 5, 5), np.float32), r"image: expected 1, 3 or 4 channels, got 5"),
    (np.zeros(5, np.uint8), r"image: expected a 2-D or 3-D array, got shape \(5,\)"),
    (np.zeros((2, 3, 4, 3), np.uint8), r"image: expected a 2-D or 3-D array"),
    (np.zeros((4, 5), np.int32), r"image: unsupported pixel type int32; expected uint8, "
                                 r"uint16 or float"),
    (np.zeros((4, 5, 3), np.int32), r"image: unsupported pixel type int32"),
    (np.zeros((4, 5), bool), r"image: unsupported pixel type bool"),
    (np.full((4, 5), np.nan), r"image: float image contains NaN or infinity"),
    (np.full((4, 5, 3), np.inf, np.float32), r"image: float image contains NaN or infinity"),
    ([[0, 1], [2, 3]], r"image: expected a numpy array, got list"),
])
def test_to_gray_bad_input(image, match):
    with pytest.raises(InputError, match=match):
        to_gray(image)


def test_to_gray_names_the_image():
    with pytest.raises(InputError, match=r"^left_frame: image is empty"):
        to_gray(np.zeros((0, 0), np.uint8), name="left_frame")


# ---------------------------------------------------------------------------------------
# read_image
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("shape, dtype", [((9, 11), np.uint8), ((9, 11, 3), np.uint8),
                                          ((9, 11), np.uint16), ((9, 11, 4), np.uint8)])
def test_read_image_lossless_round_trip(tmp_path, shape, dtype):
    rng = np.random.default_rng(6)
    img = rng.integers(0, np.iinfo(dtype).max, shape, dtype=dtype, endpoint=True)
    path = tmp_path / "img.png"
    assert cv2.imwrite(str(path), img)
    back = read_image(path)
    assert back.dtype == dtype and back.shape == shape
    np.testing.assert_array_equal(back, img)


def test_read_image_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"missing\.png: no such image file"):
        read_image(tmp_path / "missing.png")
    with pytest.raises(InputError, match=r"not a regular file \(a directory\)"):
        read_image(tmp_path)  # a directory is not an image file


@pytest.mark.parametrize("content", [
    np.random.default_rng(9).integers(0, 256, 2000, dtype=np.uint8).tobytes(),
    b"",
    b"\x89PNG\r\n\x1a\n" + b"\x00" * 40,  # a PNG signature and garbage
])
def test_read_image_corrupt_file(tmp_path, content):
    path = tmp_path / "x.png"
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"x\.png: cannot decode image \(corrupt or "
                                         r"unsupported format\)") as info:
        read_image(path)
    assert info.value.source == str(path)


def test_read_image_then_gray(tmp_path):
    img = np.random.default_rng(10).integers(0, 65536, (8, 8, 3), dtype=np.uint16)
    path = tmp_path / "deep.png"
    assert cv2.imwrite(str(path), img)
    gray = to_gray(read_image(path))
    assert gray.dtype == np.uint8 and gray.shape == (8, 8)


def test_camera_info_text_is_plain_yaml(tmp_path):
    """The writer emits the ROS key order and plain lists, readable by any YAML parser."""
    path = tmp_path / "c.yaml"
    write_camera_info(Camera(K, 640, 480), path)
    text = path.read_text()
    assert text.splitlines()[0] == "image_width: 640"
    assert "!!" not in text  # no python/numpy tags
    assert textwrap.dedent(text) == text
