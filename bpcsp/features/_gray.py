"""The 8-bit grayscale every image-feature step works on."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["to_gray"]


def to_gray(image, name: str = "image") -> np.ndarray:
    """8-bit single-channel view of a gray, BGR, BGRA, 16-bit or float image.

    16-bit images are scaled by 1/257; float images are taken as 0..1.
    """
    if not isinstance(image, np.ndarray):
        raise InputError(f"expected a numpy array, got {type(image).__name__}", field=name)
    if image.size == 0:
        raise InputError(f"image is empty (shape {image.shape})", field=name)
    if not (image.dtype in (np.uint8, np.uint16) or np.issubdtype(image.dtype, np.floating)):
        raise InputError(f"unsupported pixel type {image.dtype}; expected uint8, uint16 or "
                         "float", field=name)
    if np.issubdtype(image.dtype, np.floating):
        if not np.all(np.isfinite(image)):
            raise InputError("float image contains NaN or infinity", field=name)
        # cv2.cvtColor takes 8U, 16U and 32F only
        image = np.clip(image, 0.0, 1.0).astype(np.float32)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3:
        if image.shape[2] == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        elif image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
        else:
            raise InputError(f"expected 1, 3 or 4 channels, got {image.shape[2]}", field=name)
    elif image.ndim != 2:
        raise InputError(f"expected a 2-D or 3-D array, got shape {image.shape}", field=name)
    if image.dtype == np.uint8:
        return image
    if image.dtype == np.uint16:
        return (image.astype(np.float32) / 257.0 + 0.5).astype(np.uint8)
    if np.issubdtype(image.dtype, np.floating):
        return np.clip(image * 255.0 + 0.5, 0, 255).astype(np.uint8)
    raise InputError(f"unsupported pixel type {image.dtype}; expected uint8, uint16 or float",
                     field=name)
