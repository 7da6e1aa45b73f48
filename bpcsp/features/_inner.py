"""Inner features as verification after the outline fit (issue 16.4).

A rectangle of the right size is not yet a plate: a box corner, table legs over a floor
line, a blank or decora plate all have one.  A model may declare what lies inside its
outline (``inner_features`` in its YAML: the receptacle faces, the screw, the toggle
opening); after a fit, each is measured top-down where the fit predicts it
(:func:`bpcsp.features.sense_edges` along its projected boundary).

Occlusion (tape, a chair leg) must not turn a true plate into a miss: only features that
are *measurable* are required — inside the image, not seen at a grazing angle, large
enough in pixels — and a pose passes with at least ``min_seen_fraction`` of those seen.
A pose with none measurable, and a model without inner features, pass (undetermined:
the outline fit decides, as before).

References: thesis chapter 7 (false positives; "additional feature types that allow
modeling of the socket holes"); issue 16.4-16.5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry import Pose, PoseArray
from ._sensing import FrameGradient, SensingParams, polarity_towards, sense_edges

__all__ = ["InnerParams", "InnerResult", "verify_inner_features", "feature_boundaries"]


@dataclass(frozen=True)
class InnerParams:
    """Parameters of :func:`verify_inner_features`.

    Attributes
    ----------
    seen_support : float
        A feature is *seen* when this fraction of its visible boundary is supported
        (0.35): a receptacle face seen at 45 degrees and 2 m is faint.
    min_seen_fraction : float
        A pose passes when at least this fraction of its measurable features is seen
        (0.5: one of two sockets hidden by tape still passes).
    max_view_angle_deg : float
        Features seen at more than this angle from the face's normal are not required
        (75): at 85 degrees a socket is a sliver of 1-2 px.
    min_size_px : float
        Features whose smaller projected extent is below this are not required (3.0 px):
        a 0.28 in screw head at 2 m is under 2 px.
    min_visible : float
        Features with less of their boundary inside the image are not required (0.9).
    part_support, max_weak_sides : float, int
        Of the sides of a seen feature (a rectangle's four sides, a duplex face's flats
        and arcs, a circle's quadrants) at most ``max_weak_sides`` (1: one may be
        occluded, e.g. by a chair leg) have less support than ``part_support`` (0.2) —
        and of a duplex face that one may only be an arc: its two flats are what tells
        it from a decora plate's large opening, which has the outer sides of both faces
        but not the flats facing each other across the cover's bridge.
    far_side_deg : float
        A side is exempt from ``part_support`` when the camera looks at it from the
        other side of the feature by more than this angle from the face normal (25):
        seen at 45 degrees, the far rim of a recessed receptacle face is softened by
        the recess's side wall.
    arc_segments : int
        Straight pieces per full circle of a round boundary (16).
    sensing : SensingParams
        Sensing of inner features: they are small (a receptacle face is 7-10 px at
        2 m) and sit where the outline fit puts them, so the profiles are short
        (radius 2 px, support within 1 px), sampled every pixel, with a 2.5 sigma bar.
    """

    seen_support: float = 0.35
    min_seen_fraction: float = 0.5
    max_view_angle_deg: float = 75.0
    min_size_px: float = 3.0
    min_visible: float = 0.9
    arc_segments: int = 16
    part_support: float = 0.2
    max_weak_sides: int = 1
    far_side_deg: float = 25.0
    sensing: SensingParams = SensingParams(step_px=1.0, radius_px=2.0, support_px=1.0,
                                           k_sigma=2.5)


@dataclass(frozen=True, eq=False)
class InnerResult:
    """Per pose (N,): ``passed`` (bool), ``score`` (mean boundary support of the
    measurable features; NaN if none), ``n_seen``, ``n_required`` (measurable),
    ``n_declared``, ``reason`` (list of str, e.g. ``"inner_features: 1 of 2 seen"``).
    Per pose and feature (N, F): ``support``, ``required``, ``seen``; ``names`` (F,);
    ``side_support`` (N, F, 4): support of each side (NaN: no such side / none in view)."""

    passed: np.ndarray
    score: np.ndarray
    n_seen: np.ndarray
    n_required: np.ndarray
    n_declared: int
    reason: list
    support: np.ndarray
    required: np.ndarray
    seen: np.ndarray
    names: tuple
    side_support: np.ndarray

    def __len__(self) -> int:
        return len(self.passed)


#: outward direction (y, z) on the face of each side (part) of a feature, by kind
_SIDE_DIRS = {
    "rectangle": ((0, 1), (1, 0), (0, -1), (-1, 0)),     # top, right, bottom, left
    "duplex": ((1, 0), (0, 1), (-1, 0), (0, -1)),        # right arc, top, left arc, bottom
    "circle": ((0, 1), (-1, 0), (0, -1), (1, 0)),        # quadrants from 45 degrees
    "segment": ((0, 0), (0, 0), (0, 0), (0, 0)),
}


#: sides that may be the one weak side of a seen feature (a duplex face: only an arc)
_MAY_BE_WEAK = {
    "rectangle": (True, True, True, True),
    "duplex": (True, False, True, False),
    "circle": (True, True, True, True),
    "segment": (True, True, True, True),
}


def feature_boundaries(model, arc_segments: int = 16):
    """3-D boundary segments of a model's inner features on its front face (x = 0).

    Returns
    -------
    a, b : (K, 3) ndarray
        Segment ends, model frame, metres.
    feature : (K,) ndarray of int
        Index of the feature each segment belongs to.
    part : (K,) ndarray of int
        Side of the feature (0..3): a rectangle's four sides, a duplex face's two flats
        and two arcs, a circle's four quadrants; a segment has one part.
    inside : (F, 3) ndarray
        A point on each feature's inside (its centre; a segment: the plate centre).
    """
    a_list, b_list, fid, pid = [], [], [], []
    inside = []
    n = max(8, int(arc_segments) // 4 * 4)
    for i, f in enumerate(model.inner_features):
        cy, cz = f.centre
        w, h = f.size
        if f.kind == "rectangle":
            q = np.array([[-w, h], [w, h], [w, -h], [-w, -h]]) / 2
            yz = np.stack([q, np.roll(q, -1, 0)], 1)
            part = np.arange(4)
        elif f.kind == "segment":
            yz = np.array([[[-w / 2, -h / 2], [w / 2, h / 2]]])
            part = np.zeros(1, int)
        elif f.kind == "circle":
            r = w / 2
            ang = np.linspace(0, 2 * np.pi, n + 1) + np.pi / 4
            q = np.stack([r * np.cos(ang), r * np.sin(ang)], 1)
            yz = np.stack([q[:-1], q[1:]], 1)
            part = np.arange(n) * 4 // n
        else:   # duplex: a circle of diameter w cut by flats at z = +-h/2
            r = w / 2
            a0 = np.arcsin(min(1.0, (h / 2) / r))
            k = max(2, int(round(n * 2 * a0 / (2 * np.pi))))
            right = np.linspace(-a0, a0, k + 1)
            left = np.linspace(np.pi - a0, np.pi + a0, k + 1)
            ar = np.stack([r * np.cos(right), r * np.sin(right)], 1)
            al = np.stack([r * np.cos(left), r * np.sin(left)], 1)
            # right arc bottom -> top, top flat, left arc top -> bottom, bottom flat
            poly = np.concatenate([ar, al])
            yz = np.stack([poly, np.roll(poly, -1, 0)], 1)
            part = np.concatenate([np.zeros(k, int), [1], np.full(k, 2), [3]])
        yz = yz + [cy, cz]
        a_list.append(np.column_stack([np.zeros(len(yz)), yz[:, 0]]))
        b_list.append(np.column_stack([np.zeros(len(yz)), yz[:, 1]]))
        fid.append(np.full(len(yz), i))
        pid.append(part)
        inside.append([0.0, 0.0, 0.0] if f.kind == "segment" else [0.0, cy, cz])
    if not a_list:
        z = np.zeros((0, 3))
        return z, z, np.zeros(0, int), np.zeros(0, int), z
    return (np.concatenate(a_list), np.concatenate(b_list), np.concatenate(fid),
            np.concatenate(pid), np.asarray(inside, float))


#: feature_boundaries per model (the last few; identity-checked): they depend only on
#: the model and arc_segments, and the plate check measures them several times a frame
_BOUNDARIES: list = []


def _boundaries_of(model, arc_segments: int):
    """:func:`feature_boundaries`, computed once per model object (read-only arrays)."""
    for m, k, out in _BOUNDARIES:
        if m is model and k == arc_segments:
            return out
    out = feature_boundaries(model, arc_segments)
    for x in out:
        x.setflags(write=False)
    _BOUNDARIES.insert(0, (model, arc_segments, out))
    del _BOUNDARIES[8:]
    return out


def _as_pose_array(poses) -> PoseArray:
    if isinstance(poses, PoseArray):
        return poses
    if isinstance(poses, Pose):
        return PoseArray.from_poses([poses])
    return PoseArray.from_poses(list(poses))


def verify_inner_features(frame, model, camera, camera_in_base, poses, *,
                          params: InnerParams | None = None,
                          sensing: SensingParams | None = None) -> InnerResult:
    """Check the inner features a model declares where fitted poses predict them.

    Parameters
    ----------
    frame : FrameGradient or ndarray
        The frame's gradient (computed once per frame and shared with other sensing), or
        the gray / BGR image.
    model : ObjectModel
        Its ``inner_features`` are checked; none: every pose passes.
    camera : Camera
    camera_in_base : Pose
        Pose of ``camera_optical_frame`` in ``base_link``.
    poses : Pose, PoseArray or list of Pose
        Object poses in ``base_link`` (the fits).
    params : InnerParams, optional
    sensing : SensingParams, optional
        Default ``params.sensing``; when ``frame`` is an image its gradient is computed
        with these (the noise model does not depend on the profile parameters).

    Returns
    -------
    InnerResult

    Notes
    -----
    1. Each feature's boundary (16 pieces per circle) on the front face is projected
       for all poses at once; one :func:`sense_edges` call measures all of them, with
       the declared polarity of the feature's inside.
    2. A feature is required when its boundary lies in the image (``min_visible``), it
       faces the camera within ``max_view_angle_deg`` and spans ``min_size_px``.
    3. Seen: boundary support >= ``seen_support``, at most ``max_weak_sides`` weak
       sides (of a duplex face: an arc).  Pass: no required feature, or ``n_seen >=
       min_seen_fraction * n_required``.
    """
    params = params or InnerParams()
    pa = _as_pose_array(poses)
    n = len(pa)
    feats = tuple(model.inner_features)
    names = tuple(f.name for f in feats)
    nf = len(feats)
    if nf == 0 or n == 0:
        return InnerResult(passed=np.ones(n, bool), score=np.full(n, np.nan),
                           n_seen=np.zeros(n, int), n_required=np.zeros(n, int),
                           n_declared=nf,
                           reason=["inner_features: none declared" if nf == 0 else ""] * n,
                           support=np.zeros((n, nf)), required=np.zeros((n, nf), bool),
                           seen=np.zeros((n, nf), bool), names=names,
                           side_support=np.full((n, nf, 4), np.nan))
    if isinstance(frame, FrameGradient):
        grad = frame
    elif isinstance(frame, np.ndarray):
        grad = FrameGradient.from_gray(frame, params=sensing or params.sensing)
    else:
        raise InputError(f"expected a FrameGradient or an image array, got "
                         f"{type(frame).__name__}", field="frame")
    a, b, fid, part, inside = _boundaries_of(model, params.arc_segments)
    k = len(a)
    in_cam = camera_in_base.inverse().compose(pa)            # object in camera, (N,)
    uv = camera.project(np.concatenate([a, b, inside]), in_cam)      # (N, 2K+F, 2)
    uv = np.asarray(uv, float).reshape(n, 2 * k + nf, 2)
    p1 = uv[:, :k].reshape(-1, 2)
    p2 = uv[:, k:2 * k].reshape(-1, 2)
    c_uv = uv[:, 2 * k:]                                      # (N, F, 2)
    owner = (np.arange(n)[:, None] * nf + fid[None, :]).reshape(-1)
    sub = owner * 4 + np.tile(part, n)                        # (pose, feature, part)
    ok = np.all(np.isfinite(p1), 1) & np.all(np.isfinite(p2), 1)
    pol_sign = np.array([f.polarity for f in feats], float)[fid]
    pol = polarity_towards(p1, p2, c_uv.reshape(-1, 2)[owner], np.tile(pol_sign, n))
    sensing = sensing or params.sensing
    res = sense_edges(grad, p1[ok], p2[ok], owner=sub[ok], polarity=pol[ok],
                      params=sensing)
    m = len(res.outline_support)
    sup_p = np.zeros(n * nf * 4)
    val_p = np.zeros(n * nf * 4)
    sup_p[:m] = res.outline_support * res.outline_valid
    val_p[:m] = res.outline_valid
    sup_p, val_p = sup_p.reshape(n, nf, 4), val_p.reshape(n, nf, 4)
    valid = val_p.sum(2).reshape(-1)
    support = sup_p.sum(2) / np.maximum(val_p.sum(2), 1)
    side_support = np.where(val_p > 0, sup_p / np.maximum(val_p, 1), np.nan)
    # samples the boundary would have if all of it were in view: lengths / step
    seg_len = np.where(ok, np.hypot(*(p2 - p1).T), 0.0)
    step = sensing.step_px
    expected = np.bincount(owner, np.maximum(1, np.round(seg_len / step)) * ok, n * nf)
    visible = (valid / np.maximum(expected, 1)).reshape(n, nf)

    # view angle and size of each feature
    rot = in_cam.rotation_matrices                            # (N, 3, 3)
    normal_cam = rot[:, :, 0]                                 # model +X in the camera
    centres = np.array([[0.0, *f.centre] for f in feats])    # (F, 3)
    c_cam = in_cam.apply(centres).reshape(n, nf, 3)
    ray = c_cam / np.linalg.norm(c_cam, axis=2, keepdims=True)
    cos_view = -np.einsum("nfk,nk->nf", ray, normal_cam)
    half = np.array([[[0.0, f.size[0] / 2, 0.0], [0.0, 0.0, f.size[1] / 2]] for f in feats])
    ends = np.concatenate([centres[:, None] + half, centres[:, None] - half], 1)  # (F,4,3)
    e_uv = np.asarray(camera.project(ends.reshape(-1, 3), in_cam), float).reshape(n, nf, 4, 2)
    ext = np.linalg.norm(e_uv[:, :, :2] - e_uv[:, :, 2:], axis=3)        # (N, F, 2)
    is_seg = np.array([f.kind == "segment" for f in feats])
    ext = np.nan_to_num(ext, nan=0.0)                         # behind the camera: no size
    size_px = np.where(is_seg[None, :], ext.max(axis=2), ext.min(axis=2))
    # sides of a recessed opening on the far side from the camera are seen across the
    # recess (its side wall hides or softens the rim): not required of a seen feature
    cam_model = in_cam.inverse().xyz                          # camera in the model frame
    dirs = np.array([_SIDE_DIRS[f.kind] for f in feats], float)       # (F, 4, 2)
    rel = cam_model[:, None, 1:] - centres[None, :, 1:]                # (N, F, 2)
    depth = np.maximum(cam_model[:, 0], 1e-6)[:, None, None]
    lateral = np.einsum("nfk,fsk->nfs", rel, dirs) / depth
    far = lateral < -np.tan(np.radians(params.far_side_deg))
    # weak sides (in view, not exempt, support below part_support): of a rectangle or
    # a circle one may be weak (occluded); of a duplex face only an arc, never a flat
    weak = (val_p > 0) & ~far & (side_support < params.part_support)        # (N, F, 4)
    may = np.array([_MAY_BE_WEAK[f.kind] for f in feats], bool)             # (F, 4)
    ok_sides = (weak & ~may[None]).sum(2) == 0
    seen_shape = ok_sides & (weak.sum(2) <= params.max_weak_sides)
    with np.errstate(invalid="ignore"):
        required = (visible >= params.min_visible) & \
            (cos_view >= np.cos(np.radians(params.max_view_angle_deg))) & \
            (size_px >= params.min_size_px)
    seen = required & (support >= params.seen_support) & seen_shape
    n_req = required.sum(1)
    n_seen = seen.sum(1)
    passed = (n_req == 0) | (n_seen >= params.min_seen_fraction * n_req - 1e-9)
    with np.errstate(invalid="ignore"):
        score = np.where(n_req > 0, (support * required).sum(1) / np.maximum(n_req, 1), np.nan)
    reason = [f"inner_features: {sn} of {r} seen" + ("" if r == nf else
                                                      f" ({nf - r} of {nf} not measurable)")
              if r else f"inner_features: none of {nf} measurable"
              for sn, r in zip(n_seen.tolist(), n_req.tolist())]
    return InnerResult(passed=passed, score=score, n_seen=n_seen, n_required=n_req,
                       n_declared=nf, reason=reason, support=support, required=required,
                       seen=seen, names=names, side_support=side_support)
