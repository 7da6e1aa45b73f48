"""ROS ``camera_info`` YAML files (the camera_calibration_parsers format)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ..errors import InputError
from ..geometry import Camera
from ._yaml import load_yaml

__all__ = ["read_camera_info", "write_camera_info", "load_yaml"]

_DIST_SIZES = {"plumb_bob": (5,), "rational_polynomial": (8,), "equidistant": (4,)}
#: Physically meaningful bounds (beyond them a file is a mistake or an attack).
MAX_IMAGE_SIDE = 100_000            # pixels
MIN_IMAGE_SIDE = 16                 # pixels: smaller is not a camera image (the wall
#                                     detector's pyramid needs a few levels)
MIN_FOCAL_PX = 1.0                  # pixels: below, one pixel spans most of the view
MAX_ABS = {"camera_matrix": 1e7, "distortion_coefficients": 1e6, "projection_matrix": 1e10}


def _matrix(data: dict, key: str, shape: tuple[int, int], source: str) -> np.ndarray:
    if key not in data:
        raise InputError("missing key", source=source, field=key)
    m = data[key]
    if not isinstance(m, dict) or "data" not in m:
        raise InputError("expected a mapping with rows, cols and data", source=source, field=key)
    rows, cols = m.get("rows"), m.get("cols")
    values = m["data"]
    try:
        arr = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"expected numbers in data, got {values!r:.60}",
                         source=source, field=f"{key}.data") from exc
    if (rows, cols) != shape:
        raise InputError(f"expected rows: {shape[0]}, cols: {shape[1]}, got rows: {rows}, "
                         f"cols: {cols}", source=source, field=key)
    if arr.size != shape[0] * shape[1]:
        raise InputError(f"expected {shape[0] * shape[1]} values, got {arr.size}",
                         source=source, field=f"{key}.data")
    if not np.all(np.isfinite(arr)):
        raise InputError("contains NaN or infinity", source=source, field=f"{key}.data")
    big = np.abs(arr) > MAX_ABS.get(key, 1e10)
    if np.any(big):
        raise InputError(f"absurd magnitude {arr[big][0]:g} (the limit is "
                         f"{MAX_ABS.get(key, 1e10):g})", source=source, field=f"{key}.data")
    return arr.reshape(shape)


def read_camera_info(path) -> Camera:
    """Read a ROS ``camera_info`` YAML file into a :class:`~bpcsp.geometry.Camera`.

    Errors name the file and the key and say what was expected.
    """
    source = str(path)
    data = load_yaml(path, "camera_info")
    for key in ("image_width", "image_height", "camera_matrix"):
        if key not in data:
            raise InputError("missing key", source=source, field=key)
    w, h = data["image_width"], data["image_height"]
    for key, v in (("image_width", w), ("image_height", h)):
        if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
            raise InputError(f"expected a positive integer, got {v!r:.40}", source=source,
                             field=key)
        if v > MAX_IMAGE_SIDE:
            raise InputError(f"absurd image size {v} (the limit is {MAX_IMAGE_SIDE} pixels)",
                             source=source, field=key)
        if v < MIN_IMAGE_SIDE:
            raise InputError(f"image too small: {v} pixels (at least {MIN_IMAGE_SIDE})",
                             source=source, field=key)
    K = _matrix(data, "camera_matrix", (3, 3), source)
    if 0 < min(K[0, 0], K[1, 1]) < MIN_FOCAL_PX:
        raise InputError(f"absurd focal length fx={K[0, 0]:g}, fy={K[1, 1]:g} pixels (at "
                         f"least {MIN_FOCAL_PX:g})", source=source, field="camera_matrix")
    model = data.get("distortion_model", "plumb_bob")
    if not isinstance(model, str):
        raise InputError(f"expected a string, got {model!r:.40}", source=source,
                         field="distortion_model")
    if "distortion_coefficients" in data:
        dc = data["distortion_coefficients"]
        if not isinstance(dc, dict) or "data" not in dc:
            raise InputError("expected a mapping with rows, cols and data",
                             source=source, field="distortion_coefficients")
        if not isinstance(dc["data"], list):
            raise InputError(f"expected a list of numbers, got {dc['data']!r:.60}",
                             source=source, field="distortion_coefficients.data")
        n = len(dc["data"])
        dist = _matrix(data, "distortion_coefficients", (1, max(n, 0)), source).reshape(-1) \
            if n > 0 else np.zeros(5)
    else:
        dist = np.zeros(5)
    if model == "equidistant":
        raise InputError("the equidistant (fisheye) model is not supported; expected "
                         "plumb_bob or rational_polynomial", source=source,
                         field="distortion_model")
    if model not in _DIST_SIZES:
        raise InputError(f"unknown distortion model {model!r}; expected plumb_bob or "
                         "rational_polynomial", source=source, field="distortion_model")
    rect = _matrix(data, "rectification_matrix", (3, 3), source) \
        if "rectification_matrix" in data else None
    if rect is not None:
        # a rotation (rectified stereo cameras) or the identity; anything else is a typo
        if not np.allclose(rect @ rect.T, np.eye(3), atol=1e-3) or np.linalg.det(rect) < 0:
            raise InputError("expected a rotation matrix (orthonormal, determinant +1), got "
                             f"determinant {np.linalg.det(rect):.3g}", source=source,
                             field="rectification_matrix")
    proj = _matrix(data, "projection_matrix", (3, 4), source) \
        if "projection_matrix" in data else None
    try:
        return Camera(K, w, h, dist, name=str(data.get("camera_name", "camera")),
                      distortion_model=model, rectification=rect, projection=proj)
    except InputError as exc:
        raise InputError(str(exc), source=source) from exc


def _block(m: np.ndarray) -> dict:
    m = np.atleast_2d(m)
    return {"rows": int(m.shape[0]), "cols": int(m.shape[1]),
            "data": [float(v) for v in m.reshape(-1)]}


def camera_info_dict(camera: Camera) -> dict:
    return {
        "image_width": camera.width,
        "image_height": camera.height,
        "camera_name": camera.name,
        "camera_matrix": _block(camera.K),
        "distortion_model": camera.distortion_model,
        "distortion_coefficients": _block(camera.dist.reshape(1, -1)),
        "rectification_matrix": _block(camera.rectification),
        "projection_matrix": _block(camera.projection),
    }


def write_camera_info(camera: Camera, path) -> None:
    """Write ``camera`` as a ROS ``camera_info`` YAML file (same keys as read)."""
    Path(path).write_text(yaml.safe_dump(camera_info_dict(camera), sort_keys=False))
