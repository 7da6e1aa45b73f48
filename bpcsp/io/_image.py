"""Reading images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["read_image"]


def read_image(path) -> np.ndarray:
    """Read an image file as it is stored (8/16-bit, gray or colour)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such image file", source=str(path))
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None or image.size == 0:
        raise InputError("cannot decode image (corrupt or unsupported format)", source=str(path))
    return image
