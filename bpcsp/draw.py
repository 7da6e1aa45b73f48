"""Annotated pictures of features, back-projections, fits and detections (thesis fig. 4.2, 5.5)."""

from __future__ import annotations

import cv2
import numpy as np

from .io import to_gray

__all__ = ["draw_result", "draw_backprojections"]

GREEN = (60, 220, 60)
RED = (40, 40, 230)
CYAN = (230, 200, 40)
YELLOW = (40, 220, 240)
MAGENTA = (220, 60, 220)
GREY = (150, 150, 150)


def _canvas(image, scale):
    g = to_gray(image)
    bgr = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)
    bgr = (0.6 * bgr + 40).astype(np.uint8)   # dim so annotations stand out
    if scale != 1:
        bgr = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    return bgr


def _pt(p, s):
    return (int(round((p[0] + 0.5) * s - 0.5)), int(round((p[1] + 0.5) * s - 0.5)))


def _poly(img, pts, color, s, thickness=1, closed=True):
    pts = np.asarray(pts, float)
    if not np.all(np.isfinite(pts)):
        return
    cv2.polylines(img, [np.array([_pt(p, s) for p in pts], np.int32)], closed, color,
                  thickness, cv2.LINE_AA)


def draw_result(image, result, *, camera=None, primed=None, scale: int = 2,
                max_rejected: int = 6) -> np.ndarray:
    """Image features (grey), each detection's back-projection (cyan), its fit (yellow),
    its outline (green) and axes; rejected candidates in red with the failed constraint.
    """
    img = _canvas(image, scale)
    f = result.image_features
    for a, b in zip(f.p1, f.p2):
        cv2.line(img, _pt(a, scale), _pt(b, scale), GREY, 1, cv2.LINE_AA)
    for d in result.rejected[:max_rejected]:
        _poly(img, d.corners_px, RED, scale, 1)
        c = np.nanmean(d.corners_px, 0)
        if np.all(np.isfinite(c)):
            cv2.putText(img, d.reason.split(":")[0][:28], _pt(c + [6, 0], scale),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, RED, 1, cv2.LINE_AA)
    for k, d in enumerate(result.detections):
        if primed is not None and d.backprojection >= 0:
            _poly(img, primed.uv[d.backprojection], CYAN, scale, 1)
        _poly(img, d.fitted_px, YELLOW, scale, 1)
        _poly(img, d.corners_px, GREEN, scale, 2)
        if camera is not None:
            axes = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05]])
            uv = camera.project(axes, d.pose_cam)
            if np.all(np.isfinite(uv)):
                for j, col in ((1, (0, 0, 255)), (2, (0, 255, 0)), (3, (255, 0, 0))):
                    cv2.line(img, _pt(uv[0], scale), _pt(uv[j], scale), col, 2, cv2.LINE_AA)
        c = d.corners_px.max(0)
        x, y, z = d.pose_base.xyz
        label = f"{d.entity} {k + 1}: ({x:.2f}, {y:.2f}, {z:.3f}) m  score {d.score:.2f}"
        cv2.putText(img, label, _pt([8, 16 + 16 * k], scale), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    GREEN, 1, cv2.LINE_AA)
        cv2.putText(img, str(k + 1), _pt(c + [3, 0], scale), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    GREEN, 1, cv2.LINE_AA)
    if not result.detections:
        cv2.putText(img, "no detection", _pt([8, 16], scale), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    RED, 1, cv2.LINE_AA)
    return img


def draw_backprojections(image, primed, *, scale: int = 1, every: int = 1) -> np.ndarray:
    """The composite of all back-projections over the image (thesis figure 4.1, left)."""
    img = _canvas(image, scale) if image is not None else np.full(
        (primed.camera.height * scale, primed.camera.width * scale, 3), 30, np.uint8)
    for uv in primed.uv[::every]:
        _poly(img, uv, MAGENTA, scale, 1)
    return img
