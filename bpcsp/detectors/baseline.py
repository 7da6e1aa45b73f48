"""The thesis's bottom-up baseline (5.6): quadrilateral contours -> solvePnP -> validation.

No priming: every convex quadrilateral contour is a candidate cover.  Its four
vertices are paired with the model's points in left-to-right / top-down order, the
pose comes from ``solvePnP``, and the same post-validator as sense() step 7 accepts
or rejects it (roll and pitch 0 ± 5°, height 11-13 in for an outlet).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..engine import (Detection, NoValidator, SenseResult, params_from_poses, poses_from_params,
                     solve_upright)
from ..features import EdgeParams, OrientedEdges, gradient_magnitude, refine_segments, to_gray
from ..geometry import Camera, Pose, PoseArray
from ..model import ObjectModel

__all__ = ["BaselineParams", "detect_baseline", "order_corners"]


@dataclass(frozen=True)
class BaselineParams:
    """Parameters of the baseline.

    Attributes
    ----------
    edges : EdgeParams
        Canny thresholds, pre-blur and dilation.  A bottom-up detector has nothing to
        tell a weak edge from clutter, so it runs Canny at the customary 50/150; the
        priming detector can afford lower thresholds because features that fit no
        back-projection are ignored.
    approx_fraction : float
        approxPolyDP tolerance as a fraction of the contour perimeter (ours: 0.03).
    min_area_px : float
        Smaller quadrilaterals are ignored.
    pnp_method : str
        ``Camera.solve_pnp`` method (the thesis used cv2.solvePnP's default).
    subpixel : bool
        Move the corners to the intersections of sub-pixel refined sides (off by
        default: on bevelled, shadowed covers it follows the shadow).
    prefer : {"inner", "outer"}
        Of the inner and outer contour of one dilated outline, which quad is kept.
    upright_test : {"residual", "angle"}
        "angle": the thesis's check of the free PnP's roll/pitch (±5°), at PnP's
        resolution limit for a 25-40 px plate; "residual": the quadrilateral passes as
        upright when an upright pose reproduces its corners within
        ``corner_noise_px`` (or 3% of its size), and that pose is the estimate.
    """

    edges: EdgeParams = field(default_factory=lambda: EdgeParams(canny_low=50.0,
                                                                 canny_high=150.0))
    approx_fraction: float = 0.03
    min_area_px: float = 30.0
    pnp_method: str = "iterative"
    subpixel: bool = False
    prefer: str = "outer"
    upright_test: str = "residual"
    corner_noise_px: float = 1.5


def _subpixel_corners(mag: np.ndarray, quads: np.ndarray) -> list:
    """Corners as intersections of the quadrilateral's sides moved onto the gradient ridge.

    The vertices of approxPolyDP on a dilated contour sit 1-3 px off the true corners
    (rounded corners, band width); each side is refined to sub-pixel (the same
    refinement as the oriented edges) and adjacent sides are intersected.
    """
    q = quads.reshape(-1, 4, 2)
    p1 = q.reshape(-1, 2)
    p2 = np.roll(q, -1, axis=1).reshape(-1, 2)
    r1, r2, _, ok = refine_segments(mag, p1, p2, 3.0)
    r1, r2, ok = r1.reshape(-1, 4, 2), r2.reshape(-1, 4, 2), ok.reshape(-1, 4)
    out = []
    for k in range(len(q)):
        if not ok[k].all():
            out.append(q[k])
            continue
        corners = []
        for i in range(4):
            a1, a2 = r1[k, i - 1], r2[k, i - 1]        # side ending at corner i
            b1, b2 = r1[k, i], r2[k, i]                # side starting at corner i
            da, db = a2 - a1, b2 - b1
            den = da[0] * db[1] - da[1] * db[0]
            if abs(den) < 1e-9:
                corners.append(q[k, i])
                continue
            t = ((b1[0] - a1[0]) * db[1] - (b1[1] - a1[1]) * db[0]) / den
            c = a1 + t * da
            corners.append(c if np.linalg.norm(c - q[k, i]) < 6.0 else q[k, i])
        out.append(np.array(corners))
    return out


def order_corners(quad: np.ndarray) -> np.ndarray:
    """Order four image points top-left, top-right, bottom-right, bottom-left.

    The two upper points (smaller y) are the top, each pair is sorted left to right,
    matching the model's ``top_left, top_right, bottom_right, bottom_left`` order
    (thesis 5.6: "left-to-right, top-down").
    """
    q = np.asarray(quad, float).reshape(4, 2)
    by_y = q[np.argsort(q[:, 1], kind="stable")]
    top = by_y[:2][np.argsort(by_y[:2, 0], kind="stable")]
    bottom = by_y[2:][np.argsort(by_y[2:, 0], kind="stable")]
    return np.array([top[0], top[1], bottom[1], bottom[0]])


def detect_baseline(image, model: ObjectModel, camera: Camera, camera_in_base: Pose, *,
                    validator=None, params: BaselineParams | None = None,
                    entity: str = "object") -> SenseResult:
    """Bottom-up detection of a rectangular model (thesis 5.6).

    Returns a :class:`~bpcsp.engine.SenseResult` like sense(): accepted detections,
    rejected candidates with the failed constraint, counts and per-step times.
    """
    p = params or BaselineParams()
    validator = NoValidator() if validator is None else validator
    if len(model.points) != 4:
        raise ValueError(f"the baseline needs a 4-point model; {model.name} has "
                         f"{len(model.points)}")
    times = {}
    t0 = time.perf_counter()
    gray = to_gray(image)
    if gray.shape[::-1] != (camera.width, camera.height):
        raise ValueError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera is "
                         f"{camera.width}x{camera.height}")
    e = p.edges
    smooth = cv2.GaussianBlur(gray, (0, 0), e.blur_sigma) if e.blur_sigma > 0 else gray
    edges = cv2.Canny(smooth, e.canny_low, e.canny_high, L2gradient=True)
    if e.dilate_px > 1:
        edges = cv2.dilate(edges, np.ones((e.dilate_px, e.dilate_px), np.uint8))
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    quads = []
    for c in contours:
        peri = cv2.arcLength(c, True)
        poly = cv2.approxPolyDP(c, p.approx_fraction * peri, True)
        if len(poly) == 4 and cv2.isContourConvex(poly) and cv2.contourArea(poly) >= p.min_area_px:
            quads.append(order_corners(poly.reshape(4, 2)))
    # inner and outer contour of one dilated outline: keep one of near-identical quads
    uniq = []
    for q in sorted(quads, key=lambda q: cv2.contourArea(q.astype(np.float32))
                    * (1 if p.prefer == "inner" else -1)):
        if all(np.abs(q - u).max() > 3.0 for u in uniq):
            uniq.append(q)
    if p.subpixel and uniq:
        uniq = _subpixel_corners(gradient_magnitude(smooth), np.array(uniq))
    times["features"] = (time.perf_counter() - t0) * 1e3
    t1 = time.perf_counter()
    poses, cands = [], []
    for q in uniq:
        res = camera.solve_pnp(model.points, q, method=p.pnp_method)
        if res:
            poses.append(camera_in_base.compose(res.pose))
            cands.append((q, res))
    pa = PoseArray.from_poses(poses) if poses else PoseArray.empty()
    if p.upright_test == "residual" and len(pa):
        # is the quadrilateral the projection of an upright plate?  Fit the upright
        # manifold (x, y, z, yaw) to its corners; within the corner noise, the upright
        # pose is the estimate and the free PnP's tilt was noise (DESIGN.md 8.3)
        quads = np.array([c[0] for c in cands])
        theta, rms = solve_upright(camera, camera_in_base, model.points, quads,
                                   params_from_poses(pa))
        size = np.linalg.norm(quads.max(1) - quads.min(1), axis=1)
        upright = rms <= np.maximum(p.corner_noise_px, 0.03 * size)
        up = poses_from_params(theta)
        pa = PoseArray(np.where(upright[:, None], up.xyz, pa.xyz),
                       np.where(upright[:, None], up.quat_xyzw, pa.quat_xyzw))
        cands = [(q, res if not u else res._replace(
            pose=camera_in_base.inverse().compose(pa[k])))
            for k, ((q, res), u) in enumerate(zip(cands, upright))]
    chk = validator.check(pa, camera_in_base)
    dets, rejected = [], []
    for k, (q, res) in enumerate(cands):
        pose_b = pa[k]
        d = Detection(entity=entity, pose_base=pose_b, pose_cam=res.pose, score=1.0,
                      strength=1.0, corners_px=camera.project(model.points, res.pose),
                      fitted_px=q, support=np.arange(4), backprojection=-1)
        if chk.ok[k]:
            dets.append(d)
        else:
            d.valid, d.reason = False, chk.reasons[k]
            rejected.append(d)
    times["pose"] = (time.perf_counter() - t1) * 1e3
    counts = {"contours": len(contours), "quadrilaterals": len(uniq), "candidates": len(cands),
              "accepted": len(dets), "rejected": len(rejected)}
    return SenseResult(dets, rejected, counts, times, OrientedEdges.empty(camera.width))
