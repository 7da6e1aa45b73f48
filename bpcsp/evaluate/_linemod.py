"""OpenCV's LINE-2D (``cv2.linemod``) as a peer detector for ``bpcsp bench --peers``.

LINE-2D (Hinterstoisser et al., 2012) matches quantised gradient orientations of
templates against an image.  Here its templates come from the same pose samples that
priming back-projects: each back-projection's outline is rendered as a filled
polygon (cover brighter than the wall; LINE-2D's orientations are polarity-free) and
added as one template.  A match is a template at a pixel offset; its pose is the
template's pose moved on the constraint plane (the sample's height, upright) so that
the model centre projects to the shifted pixel, with the yaw turned by the change of
the line of sight -- the natural "template pose + 2-D shift" reading of a match.

``cv2.linemod`` ships only with ``opencv-contrib-python-headless`` (an optional extra;
it must be the same version as ``opencv-python-headless`` since both provide ``cv2``).
Without it :func:`linemod_available` is False and :class:`Line2D` raises
:class:`LinemodUnavailable` with :data:`LINEMOD_MISSING` as the message.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import BpcspError
from ..geometry import Camera, Pose, PoseArray
from ..model import ObjectModel

__all__ = ["Line2D", "Line2DParams", "LinemodUnavailable", "linemod_available",
           "LINEMOD_MISSING"]

#: Why the LINE-2D peer is skipped when ``cv2.linemod`` is absent.
LINEMOD_MISSING = ("LINE-2D skipped: cv2.linemod is not available in this OpenCV build "
                   f"({cv2.__version__}); it ships with the optional extra "
                   "opencv-contrib-python-headless (install the same version as "
                   "opencv-python-headless, which it replaces)")


class LinemodUnavailable(BpcspError, RuntimeError):
    """``cv2.linemod`` is missing (install opencv-contrib-python-headless)."""


def linemod_available() -> bool:
    """Whether this OpenCV build has ``cv2.linemod`` (opencv-contrib)."""
    return hasattr(cv2, "linemod") and hasattr(cv2.linemod, "Detector")


@dataclass(frozen=True)
class Line2DParams:
    """Parameters of the LINE-2D peer.

    Attributes
    ----------
    threshold : float
        Match similarity threshold, percent (ours: 90).
    weak_threshold, num_features, strong_threshold : float, int, float
        ``ColorGradient`` modality; OpenCV's ``getDefaultLINE`` values (10, 63, 55).
    pyramid : tuple of int
        Spreading ``T`` per pyramid level; ``getDefaultLINE``'s (5, 8).
    nms_distance : float
        Matches whose poses are closer than this (metres) are one detection, the
        most similar kept (as sense()'s ``nms_distance``).
    max_detections : int or None
        Keep at most this many detections per image (None: all above threshold).
    margin_px : int
        Border around a template's outline in its rendering.
    mask_dilate_px : int
        The template mask is the filled outline dilated by this much, so that the
        outline's gradients lie inside it.
    object_gray, background_gray : int
        Gray levels of the rendered template.
    """

    threshold: float = 90.0
    weak_threshold: float = 10.0
    num_features: int = 63
    strong_threshold: float = 55.0
    pyramid: tuple = (5, 8)
    nms_distance: float = 0.10
    max_detections: int | None = None
    margin_px: int = 12
    mask_dilate_px: int = 3
    object_gray: int = 200
    background_gray: int = 90


class Line2D:
    """LINE-2D templates of one model at the back-projections of one camera pose.

    Parameters
    ----------
    model : ObjectModel
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    samples : PoseArray
        Template poses in base_link (the pose samples priming uses).
    params : Line2DParams, optional
    entity : str
        Entity name written into the detections.

    Attributes
    ----------
    n_templates : int
        Templates OpenCV accepted (it rejects outlines with too few features).

    Example
    -------
    >>> lm = Line2D(model, camera, cam_in_base, samples).train()       # doctest: +SKIP
    >>> dets, ms = lm.detect(image)                                     # doctest: +SKIP
    """

    def __init__(self, model: ObjectModel, camera: Camera, camera_in_base: Pose,
                 samples: PoseArray, *, params: Line2DParams | None = None,
                 entity: str = "outlet"):
        if not linemod_available():
            raise LinemodUnavailable(LINEMOD_MISSING)
        self.model = model
        self.camera = camera
        self.camera_in_base = camera_in_base
        self.samples = samples
        self.params = params or Line2DParams()
        self.entity = entity
        self.n_templates = 0
        self._detector = None
        self._info: dict[int, tuple[int, np.ndarray]] = {}

    # ------------------------------------------------------------------ training
    def train(self) -> "Line2D":
        """Render one template per visible sample and add it to a fresh detector."""
        from ..engine import prime

        p = self.params
        primed = prime(self.model, self.camera, self.camera_in_base, self.samples)
        self._poses = primed.poses_base
        det = cv2.linemod.Detector(
            [cv2.linemod.ColorGradient_create(float(p.weak_threshold), int(p.num_features),
                                              float(p.strong_threshold))],
            [int(t) for t in p.pyramid])
        kernel = np.ones((2 * p.mask_dilate_px + 1,) * 2, np.uint8)
        self._info = {}
        for i, uv in enumerate(primed.uv):
            lo = np.floor(uv.min(0)).astype(int) - p.margin_px
            hi = np.ceil(uv.max(0)).astype(int) + p.margin_px
            size = hi - lo + 1
            img = np.full((size[1], size[0], 3), p.background_gray, np.uint8)
            poly = np.round((uv - lo) * 16).astype(np.int32)
            cv2.fillPoly(img, [poly], (p.object_gray,) * 3, lineType=cv2.LINE_AA, shift=4)
            mask = np.zeros(img.shape[:2], np.uint8)
            cv2.fillPoly(mask, [poly], 255, shift=4)
            mask = cv2.dilate(mask, kernel)
            tid, bbox = det.addTemplate([img], self.entity, mask)
            if tid < 0:
                continue
            # top-left corner of the template's feature box in full-image pixels
            self._info[int(tid)] = (i, np.array([bbox[0] + lo[0], bbox[1] + lo[1]], float))
        self._detector = det
        self.n_templates = len(self._info)
        # model centre (outline centroid) of each sample, base_link, and its pixel
        centre = self.model.points.mean(0)
        self._centre_base = self._poses.apply(centre[None])[:, 0] if len(self._poses) \
            else np.zeros((0, 3))
        self._centre_px = primed.uv.mean(1)
        return self

    # ------------------------------------------------------------------ matching
    def match(self, image):
        """Raw LINE-2D matches above the threshold: (template index, dx, dy, similarity).

        Returns
        -------
        sample : (K,) int
            Index into the visible samples.
        shift : (K, 2) float
            Pixel shift of the template relative to where it was rendered.
        similarity : (K,) float
            Percent.
        """
        if self._detector is None:
            self.train()
        img = np.asarray(image)
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        elif img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
        if img.dtype != np.uint8:
            from ..features import to_gray

            img = cv2.cvtColor(to_gray(img), cv2.COLOR_GRAY2BGR)
        if self.n_templates == 0:
            return np.zeros(0, int), np.zeros((0, 2)), np.zeros(0)
        matches, _ = self._detector.match([img], float(self.params.threshold))
        if not matches:
            return np.zeros(0, int), np.zeros((0, 2)), np.zeros(0)
        sample, shift, sim = [], [], []
        for m in matches:
            i, tl = self._info[int(m.template_id)]
            sample.append(i)
            shift.append((m.x - tl[0], m.y - tl[1]))
            sim.append(m.similarity)
        return np.array(sample, int), np.array(shift, float), np.array(sim, float)

    def poses_of(self, sample: np.ndarray, shift: np.ndarray) -> PoseArray:
        """Poses (base_link) of matches: each template's pose moved on its height plane."""
        if len(sample) == 0:
            return PoseArray.empty()
        c = self.camera_in_base.xyz
        px = self._centre_px[sample] + shift
        rays = self.camera_in_base.rotation.apply(self.camera.rays(px))
        z = self._centre_base[sample, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (z - c[2]) / rays[:, 2]
        t = np.where(np.isfinite(t) & (t > 0), t, np.nan)
        old_centre = self._centre_base[sample]
        new_centre = c + t[:, None] * rays
        # a shift onto a ray that never meets the plane keeps the template's pose
        new_centre = np.where(np.isfinite(new_centre), new_centre, old_centre)
        bearing_old = np.arctan2(old_centre[:, 1] - c[1], old_centre[:, 0] - c[0])
        bearing_new = np.arctan2(new_centre[:, 1] - c[1], new_centre[:, 0] - c[0])
        poses = self._poses[sample]
        euler = poses.euler
        yaw = euler[:, 0] + (bearing_new - bearing_old)
        # move the origin with the centre, rotating the centre offset with the yaw
        off = poses.xyz - old_centre
        dyaw = bearing_new - bearing_old
        cs, sn = np.cos(dyaw), np.sin(dyaw)
        off = np.c_[cs * off[:, 0] - sn * off[:, 1], sn * off[:, 0] + cs * off[:, 1], off[:, 2]]
        xyz = new_centre + off
        return PoseArray.from_euler(xyz, yaw, euler[:, 1], euler[:, 2])

    def detect(self, image) -> tuple[list, float]:
        """Detections in the interchange format (DESIGN.md 6) and the match time (ms).

        Matches above the threshold, turned into poses, non-maximum suppressed by
        pose distance (strongest first).
        """
        t0 = time.perf_counter()
        sample, shift, sim = self.match(image)
        poses = self.poses_of(sample, shift)
        order = np.argsort(-sim, kind="stable")
        kept: list[int] = []
        p = self.params
        for k in order:
            if p.max_detections is not None and len(kept) >= p.max_detections:
                break
            if all(np.linalg.norm(poses.xyz[k] - poses.xyz[j]) >= p.nms_distance for j in kept):
                kept.append(int(k))
        base_to_cam = self.camera_in_base.inverse()
        dets = []
        for k in kept:
            pose = poses[k]
            corners = self.camera.project(self.model.points, base_to_cam.compose(pose))
            dets.append({
                "entity": self.entity, "frame": "base_link",
                "xyz": [round(float(v), 6) for v in pose.xyz],
                "quat_xyzw": [round(float(v), 8) for v in pose.quat_xyzw],
                "rpy": [round(float(v), 6) for v in pose.rpy],
                "score": round(float(sim[k]) / 100.0, 6),
                "corners_px": [[round(float(u), 3), round(float(v), 3)] for u, v in corners],
                "n_features": int(p.num_features),
            })
        return dets, (time.perf_counter() - t0) * 1e3
