"""Reading images."""

from __future__ import annotations

import os

import cv2
import numpy as np

from ..errors import InputError
from .._files import LIMITS, MAX_PIXELS, open_regular, read_capped
from ._png import PNG_SIGNATURE, decode_png

# OpenCV's own decoder limit, for the formats whose header is not read here
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(MAX_PIXELS))

__all__ = ["read_image"]


def _jpeg_size(data: bytes):
    """(width, height) from the first SOF marker of a JPEG, or None."""
    i = 2
    n = len(data)
    for _ in range(10000):          # real files have a few dozen segments before the SOF
        if i + 4 > n:
            return None
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:                      # fill byte
            i += 1
            continue
        if marker in (0x01,) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        length = int.from_bytes(data[i + 2:i + 4], "big")
        if length < 2:
            return None
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            if i + 9 > n:
                return None
            h = int.from_bytes(data[i + 5:i + 7], "big")
            w = int.from_bytes(data[i + 7:i + 9], "big")
            return w, h
        if marker == 0xDA:                      # start of scan before any SOF
            return None
        i += 2 + length
    return None


def _pnm_size(data: bytes):
    fields, i = [], 2
    while len(fields) < 2 and i < len(data):
        c = data[i:i + 1]
        if c == b"#":
            j = data.find(b"\n", i)
            i = len(data) if j < 0 else j + 1
        elif c.isspace():
            i += 1
        else:
            j = i
            while j < len(data) and data[j:j + 1].isdigit():
                j += 1
            if j == i:
                return None
            fields.append(int(data[i:j]))
            i = j
    return tuple(fields) if len(fields) == 2 else None


def image_header_size(data: bytes):
    """(width, height) from the header of a PNG, JPEG (its first SOF segment), BMP or PNM
    file; None when the format is not one of these or the header is cut."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and len(data) >= 24:
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data[:2] == b"\xff\xd8":
        return _jpeg_size(data)
    if data[:2] == b"BM" and len(data) >= 26:
        w = int.from_bytes(data[18:22], "little", signed=True)
        h = int.from_bytes(data[22:26], "little", signed=True)
        return abs(w), abs(h)
    if len(data) >= 3 and data[:1] == b"P" and data[1:2] in b"123456" and data[2:3].isspace():
        return _pnm_size(data[:4096])
    return None


def read_image(path, size: tuple[int, int] | None = None, *, gray: bool = False
               ) -> np.ndarray:
    """Read an image file as it is stored (8/16-bit, gray or colour).

    ``gray``: the caller wants 8-bit gray only (the unbound searches and the baseline
    read gray alone; the wall-first search reads the colour frame), so a
    JPEG is decoded to its luma alone (no chroma upsampling nor colour conversion: 1.8
    instead of 3.2 ms for a 640x480 frame) and a plain 8-bit RGB PNG is returned as
    :func:`bpcsp.features.to_gray` of its colours (the same bits; libpng's own gray
    conversion rounds differently, one gray level in half the pixels).  Other formats
    are decoded as stored and converted later.

    A plain PNG (8-bit gray or RGB, the None / Sub / Up row filters: what ``bpcsp
    synth`` and most drivers write) is decoded by :func:`bpcsp.io._png.decode_png`
    (libdeflate's inflate, numpy's unfiltering: 2.5 instead of 8 ms for a noisy 640x480
    frame, the same pixels); any other PNG by OpenCV.

    The file must be a regular file within ``LIMITS["image"]`` bytes; its width and
    height are read from the header (PNG, JPEG, BMP, PNM) before decoding and checked
    against ``size`` (the camera's (width, height), when given) and :data:`MAX_PIXELS`.
    """
    source = str(path)
    f, n = open_regular(path, "image")
    with f:
        try:
            data = read_capped(f, n, LIMITS["image"])
        except OSError as exc:
            raise InputError(f"cannot read image ({exc.strerror or exc})", source=source) \
                from None
    if len(data) > LIMITS["image"]:
        raise InputError("image file too large", source=source)
    dims = image_header_size(data) if data else None
    if dims is None and (data[:4] in (b"II*\x00", b"MM\x00*") or data[:4] == b"RIFF"):
        dims = None                 # TIFF / WebP: OpenCV's own pixel limit applies
    elif dims is None:
        raise InputError("cannot decode image (corrupt or unsupported format)", source=source)
    if dims is not None:
        w, h = dims
        if w <= 0 or h <= 0:
            raise InputError(f"cannot decode image (header says {w}x{h})", source=source)
        if size is not None and (w, h) != tuple(size):
            raise InputError(f"image is {w}x{h} but the camera file says {size[0]}x{size[1]}",
                             source=source)
        if w * h > MAX_PIXELS:
            raise InputError(f"image too large: {w}x{h} pixels (the limit is "
                             f"{MAX_PIXELS / 1e6:g} megapixels)", source=source)
    image = decode_png(data, gray=gray) if data[:8] == PNG_SIGNATURE else None
    try:
        luma = gray and data[:2] == b"\xff\xd8"
        if image is None:
            # the sensor's pixels, as calibrated: an EXIF orientation is not applied
            # (IMREAD_UNCHANGED ignores it; IMREAD_GRAYSCALE alone would rotate the
            # image, and detect refused with --draw what it read without)
            image = cv2.imdecode(np.frombuffer(data, np.uint8),
                                 cv2.IMREAD_GRAYSCALE | cv2.IMREAD_IGNORE_ORIENTATION
                                 if luma else cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise InputError(f"cannot decode image ({str(exc).strip().splitlines()[-1]:.80})",
                         source=source) from None
    if image is None or image.size == 0:
        raise InputError("cannot decode image (corrupt or unsupported format)", source=source)
    if size is not None and image.shape[1::-1] != tuple(size):
        raise InputError(f"image is {image.shape[1]}x{image.shape[0]} but the camera file says "
                         f"{size[0]}x{size[1]}", source=source)
    return image
