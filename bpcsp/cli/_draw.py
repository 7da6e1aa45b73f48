"""Annotated pictures of features, back-projections, fits and detections (thesis fig. 4.2, 5.5)."""

from __future__ import annotations

import cv2
import numpy as np

from ..features import to_gray

__all__ = ["draw_result", "draw_backprojections"]

GREEN = (60, 220, 60)
RED = (40, 40, 230)
CYAN = (230, 200, 40)
YELLOW = (40, 220, 240)
MAGENTA = (220, 60, 220)
GREY = (150, 150, 150)
ORANGE = (0, 160, 255)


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


def draw_result(image, result, *, camera=None, scale: int = 2,
                max_rejected: int = 6, walls=()) -> np.ndarray:
    """Image features (grey), each detection's back-projection (cyan), its fit (yellow),
    its outline (green) and axes; rejected candidates in red with the failed constraint;
    the floor line of each wall found (orange).
    """
    img = _canvas(image, scale)
    for k, w in enumerate(walls):
        if w.bottom_line_px is None or np.size(w.bottom_line_px) < 4:
            # a wall with no foot in the image (from the wall lines, square on): say why
            cv2.putText(img, f"wall {w.score:.2f}: {w.reason}"[:90],
                        (8 * scale, (40 + 14 * k) * scale), cv2.FONT_HERSHEY_SIMPLEX,
                        0.45, ORANGE, 1, cv2.LINE_AA)
            continue
        line = np.asarray(w.bottom_line_px, float).reshape(-1, 2)
        for a, b in zip(line[:-1], line[1:]):
            cv2.line(img, _pt(a, scale), _pt(b, scale), ORANGE, 2, cv2.LINE_AA)
        cv2.putText(img, f"wall {w.score:.2f}", _pt(line[0] + [4, -6], scale),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, ORANGE, 1, cv2.LINE_AA)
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
        if d.backprojection_px is not None:
            _poly(img, d.backprojection_px, CYAN, scale, 1)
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


def plot_pose_space(pose_space, primed, path, *, image=None, title: str | None = None) -> None:
    """Thesis figure 4.1 grown up: a top view of the pose-space samples (right) and the
    image with their back-projections (left), written as a PNG.

    The top view shows the camera, the visible region of the target's plane (the
    cvxpy domain's half-planes clipped to the range limit), every sample as an arrow
    along its visible-side normal and, if bound, the wall line.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 5.2), dpi=100)
    ax_img = fig.add_subplot(1, 2, 1)
    ax_top = fig.add_subplot(1, 2, 2)
    bp_img = draw_backprojections(image, primed, every=max(1, len(primed) // 400))
    ax_img.imshow(bp_img[:, :, ::-1])
    ax_img.set_title(f"{len(primed)} back-projections of {primed.model.name}")
    ax_img.axis("off")
    cam = pose_space.camera_in_base.xyz
    xy = primed.poses_base.xyz[:, :2]
    yaw = primed.poses_base.euler[:, 0]
    if len(xy):
        ax_top.quiver(xy[:, 0], xy[:, 1], np.cos(yaw), np.sin(yaw), angles="xy",
                      scale_units="xy", scale=12, width=0.003, color="tab:purple",
                      alpha=0.6)
        ax_top.plot(xy[:, 0], xy[:, 1], ".", ms=3, color="tab:purple")
    ax_top.plot([cam[0]], [cam[1]], "k^", ms=9, label="camera")
    # visible region of the plane: sample a grid and keep what the domain admits
    if pose_space.wall is None and not pose_space.empty:
        b = pose_space.bounds
        gx, gy = np.meshgrid(np.linspace(b["x"][0], b["x"][1], 200),
                             np.linspace(b["y"][0], b["y"][1], 200))
        inside = pose_space.contains_xy(np.c_[gx.ravel(), gy.ravel()]).reshape(gx.shape)
        ax_top.contourf(gx, gy, inside.astype(float), levels=[0.5, 1.5], colors=["#cfe8cf"],
                        alpha=0.6)
    if pose_space.wall is not None:
        w = pose_space.wall
        d = w.rotation.apply([0.0, 1.0, 0.0])
        pts = w.xyz[None, :2] + np.linspace(-2, 2, 2)[:, None] * d[None, :2]
        ax_top.plot(pts[:, 0], pts[:, 1], "-", color="tab:brown", lw=3, label="wall (bound)")
    free = ", ".join(pose_space.free)
    fixed = ", ".join(f"{k}={v:.3f}" for k, v in pose_space.fixed.items())
    ax_top.set_title(title or f"{pose_space.target}: free ({free}); fixed {fixed}",
                     fontsize=9)
    ax_top.set_xlabel("x in base_link (m)")
    ax_top.set_ylabel("y in base_link (m)")
    ax_top.set_aspect("equal")
    ax_top.grid(True, alpha=0.3)
    ax_top.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
