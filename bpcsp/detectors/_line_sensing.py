"""Top-down primed sensing on a bound wall's line: the main sensor of the wall-first
search (thesis chapter 7; issues 13.3-13.4 and 14.2; docs/topdown_sensing.md).

With a wall bound, the target's pose space is a line ``p(s) = origin + s * direction``
at the target's height and the wall's yaw: some 40 back-projections.  Instead of a
full-frame Canny pass, contours, segments and pairing (bottom-up, ~25 ms), every
back-projection's predicted silhouette is measured where it is predicted
(:func:`bpcsp.features.sense_edges`: gradient profiles across each predicted edge, the
frame's noise model), and the pose is refined along the line from those measurements:

1. **coarse**: the line's primed samples subdivided to at most ``coarse_px`` of image
   motion apart (about 160 poses seen square on, 40 edge-on), one ``sense_edges``
   call; each pose gets a robust cost (the truncated-quadratic mean of its samples'
   measured offsets; a sample with no edge above ``k_sigma`` costs the truncation)
   and its per-edge support.  One polarity sign per plate; square on or oblique, one
   per edge when that supports nothing.  The predicted edges are the outline the
   camera sees (``outline``: the model's ``outline_band`` and ``bevel``, as
   :func:`bpcsp.engine.visible_outline` gives the engine's refinement).
2. **candidates**: poses whose outline is supported (``min_edges`` of the model's
   edges each supported on ``min_edge_support`` of their samples, ``min_support`` of
   the whole outline, with 10 % slack), the cheapest first, at most
   ``max_candidates``, one plate width apart.
3. **refinement along the line** (:func:`_gauss_newton`): each found sample's offset
   along its edge normal is the image motion wanted there; least squares in ``s``
   (with a nuisance "band" term: every edge moved outwards alike, the rim / bevel /
   shadow a plate shows beyond its outline), the first step from the coarse scan's own
   measurements, re-measured at one pose per step.  Seen edge-on (85 degrees) the
   plate moves about 0.3 px per 5 mm along the wall and the support (a sample within
   2 px) is flat over +-5 cm; the offsets of the two long vertical silhouette edges
   place the sliver to a fraction of a pixel.
4. **height check**: one step free in (s, z) from the final measurement; rejected when
   z lies outside the height band (the z-free check of the engine's refinement,
   DESIGN.md 8.2).
5. **verdict** at the refined pose (z held at the nominal height): the support test
   without slack and the pose space's own check (the validator).

Measured with the default method against main at 1d4044e (bottom-up on the line first):
60-image quick set TP 0.867 -> 0.900, FP 0 -> 0, strict 0.783 -> 0.817, median error
1.6 -> 1.2 mm; 600 protocol images TP 84.2 -> 89.8 %, FP 0.2 -> 0.3 %, strict 76.3 ->
80.5 %, at 85 degrees TP 60.0 -> 76.5 %, strict 36.5 -> 48.5 % (docs/topdown_sensing.md).

Returns ``None`` when no back-projection is supported, and the caller falls back to the
bottom-up features.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..engine import Detection, SenseResult
from ..errors import InputError
from ..features import (FrameGradient, OrientedEdges, SensingParams, median, polarity_towards,
                        segments_from_projection, sense_edges, silhouette_segments)
from ..geometry import PoseArray
from ._line_partial import PartialParams

__all__ = ["LineSensingParams", "sense_line_top_down", "LINE_STAGES", "LineProjector",
           "score_poses", "linearize", "solve_step", "edge_on"]


@dataclass(frozen=True)
class LineSensingParams:
    """Parameters of :func:`sense_line_top_down`.

    Attributes
    ----------
    min_support : float
        Supported fraction of the visible predicted silhouette (by length) the final
        pose needs (0.8, the top-down rescue's bar).
    min_edge_support : float
        An edge is *measured* when this fraction of its valid samples is supported
        (0.6; at 0.5 a room's table leg -- one strong long edge, a second one and half
        of a two-sample short edge -- passed as a cover seen at 45 degrees).
    min_edges : int
        Measured edges a pose needs (3 of the rectangle's 4): a plain wall, a single
        long line (a baseboard, a door frame) or two parallel lines never pass.
    clip_px : float
        Truncation of the robust cost, pixels (3.0): a sample's cost is
        ``min(offset, clip_px) ** 2``, ``clip_px ** 2`` where no edge was found.
    outline : {"visible", "auto", "silhouette", "back"}
        The predicted edges.  ``visible`` (default): what the camera sees of the model
        (its ``outline_band`` and ``bevel``, :mod:`bpcsp.model`): per edge the outer,
        in the image, of the banded outline at the wall and the front face's edge, as
        the engine's refinement fits it; a model without a bevel falls back to
        ``auto``: the banded outline, or seen edge-on (``edge_on_deg``) the silhouette
        of it and its front face (:func:`bpcsp.features.silhouette_segments`).
        ``silhouette`` / ``back``: the model's own points, silhouette or outline at the
        wall.  Quick set, along-wall error within 5 mm: 59 % (``back`` / silhouette
        edge-on, no band) -> 71 % (``auto``) -> 80 % (``visible``); 85-degree errors
        6-16 mm -> 3-12 mm.
    edge_on_deg : float
        Viewed further than this from the wall's normal (70 degrees) the plate is a
        sliver: one polarity sign per back-projection is measured (its two flanks
        have opposite signs and a free sign would let each grab the other).  Nearer
        square on, one sign per back-projection is tried first and, when nothing is
        supported, one sign per edge (a white plate on a white wall shows a bright
        rim on one side and its shadow on the other); per edge first lets a rim and
        a shadow border pull the pose by 1-2 px (5 mm at 0 degrees, low contrast).
    coarse_px : float
        The coarse scan's spacing (4 px of image motion between neighbouring poses):
        the line's primed samples are subdivided until no neighbours are further apart,
        so that every position lies within ``support_px`` (2 px) of one (the sampler spaces
        them for wave-1 matching, up to 16 px apart seen square on).
    coarse_support_px : float
        A coarse sample supports its edge within this (3 px; the coarse poses are 4 px
        apart and a plate's band is 1-2 px wider than its outline).
    max_candidates : int
        Candidates refined at most (3, over both coarse sign rules), the cheapest
        first, one plate width apart: bounds the cost of a frame without the target.
    coarse_step_px, coarse_radius_px : float
        Spacing of the samples along each edge (5 px) and the profiles' half length
        (3 px) in the coarse scan; the refinement and the verdict use ``sensing``'s
        (2 px, 4 px).  The coarse scan is most of the cost: a bound line seen square
        on holds about 160 poses 4 px apart.
    iterations : int
        Gauss-Newton steps along the line at most (4; :func:`_gauss_newton`, each
        re-measured at one pose).  Against a scan of 17 poses and a parabola through
        the least truncated-quadratic cost, on the 60-image quick set: median
        along-wall error 2.4 mm against 3.6 mm, at a sixth of the poses.
    height_check : bool
        Judge the height on the pose free in (s, z): one Gauss-Newton step from the
        final measurement (True).
    max_detections : int
        Detections per line (1): the protocol's walls carry one target at the height.
    edge_level : bool
        An edge also counts as measured when its matched filter along the predicted
        edge (``SensingResult.edge_z``: the median profile of its samples) peaks at
        ``sensing.edge_z`` (5) standard errors within ``support_px`` of the
        prediction and no third of it is reversed (``sensing.edge_contra_z``, 3), and
        its valid length then counts as supported in the outline's support (True):
        under sensor noise (8 gray levels) a 60-px flank of an edge-on sliver has 3-5
        sigma per sample, 55-75 % of its samples supported, while its integrated
        evidence is 8-15 standard errors.  Edge-on only (``edge_on_deg``): square on
        and oblique (four edges of similar length, 6-20 samples each) it put covers
        on room clutter (rooms 96: FP 3.1 -> 5 %) and the per-sample count suffices.
    sensing : SensingParams
        The profiles (``radius_px`` 4, ``support_px`` 2, ``k_sigma`` 3).
    partial : PartialParams or None
        When neither this nor the bottom-up features accept anything: a pair of
        opposite edges and the model's inner features, seen edge-on the inner
        features' dark slits (:func:`._line_partial.sense_line_partial`: a taped
        cover); and edge-on, a fit whose residual shows it is not the predicted
        silhouette moved to the slits (:func:`._line_partial.relocate_edge_on`).
        None: neither.
    """

    min_support: float = 0.65
    min_edge_support: float = 0.6
    min_edges: int = 3
    clip_px: float = 3.0
    outline: str = "visible"
    edge_on_deg: float = 70.0
    coarse_px: float = 4.0
    coarse_step_px: float = 5.0
    coarse_radius_px: float = 3.0
    iterations: int = 4
    band: bool = True
    coarse_support_px: float = 3.0
    max_candidates: int = 3
    height_check: bool = True
    max_detections: int = 1
    edge_level: bool = True
    edge_level_support: bool = False
    sensing: SensingParams = field(default_factory=SensingParams)
    partial: "PartialParams | None" = field(default_factory=lambda: PartialParams())

    def __post_init__(self):
        for name in ("min_support", "min_edge_support"):
            v = getattr(self, name)
            if not (0.0 <= v <= 1.0):
                raise InputError(f"expected a fraction in [0, 1], got {v!r}", field=name)
        if not (np.isfinite(self.clip_px) and self.clip_px > 0):
            raise InputError(f"expected a positive number, got {self.clip_px!r}",
                             field="clip_px")
        for name in ("coarse_px", "coarse_step_px"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"expected a positive number, got {v!r}", field=name)
        for name in ("min_edges", "iterations", "max_detections", "max_candidates"):
            if int(getattr(self, name)) < 1:
                raise InputError(f"expected an integer >= 1, got {getattr(self, name)!r}",
                                 field=name)


class _LineProjector:
    """Model points of poses on the line (one yaw) in the camera, without building a
    PoseArray per call: ``pts_cam = R (P) + R_cb xyz + t_cb`` with ``R = R_cb R_yaw``."""

    def __init__(self, camera, camera_in_base, yaw):
        self.camera = camera
        cb = camera_in_base.inverse().matrix
        self.r_cb, self.t_cb = cb[:3, :3], cb[:3, 3]
        c, s_ = np.cos(yaw), np.sin(yaw)
        r_yaw = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        self.rot = self.r_cb @ r_yaw
        self.yaw = float(yaw)

    def __call__(self, points, xyz):
        """(N, Q, 2) pixels of model points (Q, 3) at positions xyz (N, 3)."""
        # the rotated model points, once per points array (the same few every call)
        cache = self.__dict__.setdefault("_rotated", {})
        hit = cache.get(id(points))
        if hit is not None and hit[0] is points:
            q = hit[1]
        else:
            q = np.asarray(points, float) @ self.rot.T                   # (Q, 3)
            if len(cache) < 8:
                cache[id(points)] = (points, q)
        c = np.atleast_2d(xyz) @ self.r_cb.T + self.t_cb                 # (N, 3)
        return self.camera.project_points(c[:, None, :] + q[None])


@dataclass(frozen=True, eq=False)
class _Scored:
    """What one ``sense_edges`` call says about N poses on the line."""

    xyz: np.ndarray           # (N, 3) positions
    uv: np.ndarray            # (N, P, 2) model points
    cost: np.ndarray          # (N,) truncated-quadratic mean, px^2
    support: np.ndarray       # (N,) outline support
    edge_support: np.ndarray  # (N, E)
    n_measured: np.ndarray    # (N,) edges with support >= min_edge_support
    res: object
    p1: np.ndarray
    p2: np.ndarray
    medge: np.ndarray
    support_pass: "np.ndarray | None" = None   # (N,) with the edge-level decision



def view_cosine(camera_in_base, xyz, yaw) -> float:
    """Cosine of the angle between a plate's normal (its +X, at ``yaw``) and the
    direction from it to the camera; ``xyz`` (N, 3) gives the median over the rows."""
    normal = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ray = np.asarray(camera_in_base.xyz, float)[None] - np.atleast_2d(xyz)
    # (np.median's value by one single-kth partition: features._order)
    return float(median(ray @ normal / np.linalg.norm(ray, axis=1)))


def _edge_on(camera_in_base, xyz, yaw, p: LineSensingParams) -> bool:
    """Whether the plate at ``xyz`` (median over the rows) is seen further than
    ``edge_on_deg`` from the wall's normal (the model's +X)."""
    return view_cosine(camera_in_base, xyz, yaw) < np.cos(np.radians(p.edge_on_deg))


def _score(grad, model, proj: _LineProjector, xyz, p: LineSensingParams,
           sensing: SensingParams | None = None, *, edge_on: bool = False,
           sign: str = "owner") -> _Scored:
    """Measure N poses at positions ``xyz`` on the line (``sign``: ``choose_sign`` of
    :func:`bpcsp.features.sense_edges`)."""
    xyz = np.atleast_2d(np.asarray(xyz, float))
    n = len(xyz)
    uv = proj(model.points, xyz)
    if p.outline == "visible" and model.bevel > 0 and model.thickness > 0:
        p1, p2, owner, medge = _visible_segments(model, proj, xyz)
    elif p.outline == "visible" or p.outline == "auto":
        if edge_on:
            p1, p2, owner, medge = silhouette_segments(
                model.outline_points, model.edges, model.thickness, lambda q: proj(q, xyz))
        else:
            p1, p2, owner, medge = segments_from_projection(proj(model.outline_points, xyz),
                                                            model.edges)
    elif p.outline == "silhouette":
        p1, p2, owner, medge = silhouette_segments(model.points, model.edges, model.thickness,
                                                   lambda q: proj(q, xyz))
    else:
        p1, p2, owner, medge = segments_from_projection(uv, model.edges)
    n_e = len(model.edges)
    if not len(p1):
        z = np.zeros(n)
        return _Scored(xyz, uv, np.full(n, np.inf), z, np.zeros((n, n_e)), z.astype(int),
                       None, p1, p2, medge)
    centre = np.nanmean(uv, 1)[owner]
    res = sense_edges(grad, p1, p2, owner=owner, choose_sign=sign,
                      polarity=polarity_towards(p1, p2, centre, 1),
                      params=sensing or p.sensing, edge_level=p.edge_level and edge_on)
    valid = res.valid
    off = np.where(res.found, np.abs(np.nan_to_num(res.offset)), p.clip_px)
    c = np.minimum(off, p.clip_px) ** 2
    so = owner[res.sample_edge]
    nv = np.bincount(so, valid, n)
    cost = np.where(nv > 0, np.bincount(so, np.where(valid, c, 0.0), n) / np.maximum(nv, 1),
                    np.inf)
    es = np.zeros((n, n_e))
    es[owner, medge] = res.support
    support = np.zeros(n)
    support[:len(res.outline_support)] = res.outline_support
    meas = es >= p.min_edge_support
    if p.edge_level and edge_on and res.edge_z is not None:
        # edge-on, the edge-level decision: the matched filter along the predicted
        # edge (SensingResult.edge_z) where the per-sample count falls short under
        # noise (square on and oblique, its sensitivity let room clutter through)
        sp = sensing or p.sensing
        seen = (res.edge_z >= sp.edge_z) & (res.edge_z_thirds >= -sp.edge_contra_z) & \
            (np.abs(np.nan_to_num(res.edge_z_offset, nan=np.inf)) <= sp.support_px)
        ez = np.zeros((n, n_e), bool)
        ez[owner, medge] = seen
        meas |= ez
        # ... and its valid length counts as supported in the outline support the
        # verdict asks for (not in the detection's score, the per-sample support:
        # the wall-first search weighs walls by it)
        nv_e = res.n_valid.astype(float)
        o_seen = np.bincount(owner, np.where(seen, nv_e, 0.0), n) / \
            np.maximum(np.bincount(owner, nv_e, n), 1.0)
        n_meas = meas.sum(1)
        return _Scored(xyz, uv, cost, support, es, n_meas, res, p1, p2, medge,
                       np.maximum(support, o_seen) if p.edge_level_support else None)
    n_meas = meas.sum(1)
    return _Scored(xyz, uv, cost, support, es, n_meas, res, p1, p2, medge)


def _visible_segments(model, proj, xyz):
    """Per pose and edge the outer, in the image, of the banded edge at the wall
    (``model.outline_points``) and the front face's edge (inset by the ``bevel``,
    ``thickness`` out: :func:`bpcsp.engine.front_face_points`) -- the outline the
    camera sees, as the engine's refinement fits it (:func:`bpcsp.engine.visible_outline`)."""
    pts, n_p = _outline_and_front(model)
    uv = proj(pts, xyz)
    ub, uf = uv[:, :n_p], uv[:, n_p:]
    e = np.asarray(model.edges, int)
    if not _REFERENCE:
        from ._line_kernels import visible_segments

        # the expressions below in one compiled loop (the same segments)
        return visible_segments(np.ascontiguousarray(uv, dtype=float), n_p,
                                np.ascontiguousarray(e, dtype=np.int64),
                                np.ascontiguousarray(np.nanmean(ub, 1)))
    mb = 0.5 * (ub[:, e[:, 0]] + ub[:, e[:, 1]])
    mf = 0.5 * (uf[:, e[:, 0]] + uf[:, e[:, 1]])
    d = ub[:, e[:, 1]] - ub[:, e[:, 0]]
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    centre = np.nanmean(ub, 1)[:, None]
    out = np.sign(np.einsum("nek,nek->ne", mb - centre, nrm))[..., None] * nrm
    use_front = (np.einsum("nek,nek->ne", mf - mb, out) > 0)[..., None]
    q1 = np.where(use_front, uf[:, e[:, 0]], ub[:, e[:, 0]]).reshape(-1, 2)
    q2 = np.where(use_front, uf[:, e[:, 1]], ub[:, e[:, 1]]).reshape(-1, 2)
    owner = np.repeat(np.arange(len(uv)), len(e))
    medge = np.tile(np.arange(len(e)), len(uv))
    ok = np.all(np.isfinite(q1), 1) & np.all(np.isfinite(q2), 1)
    return q1[ok], q2[ok], owner[ok], medge[ok]


#: _visible_segments in numpy instead of its compiled kernel (tests only)
_REFERENCE = False

_OUTLINE_FRONT: dict = {}


def _outline_and_front(model):
    """(the model's outline at the wall and its front face's outline, stacked (2P, 3);
    P), computed once per model (models are immutable)."""
    hit = _OUTLINE_FRONT.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1], hit[2]
    from ..engine import front_face_points

    base = np.asarray(model.outline_points, float)
    pts = np.concatenate([base, front_face_points(model)])
    pts.setflags(write=False)
    if len(_OUTLINE_FRONT) > 64:
        _OUTLINE_FRONT.clear()
    _OUTLINE_FRONT[id(model)] = (model, pts, len(base))
    return pts, len(base)


def _passes(sc: _Scored, p: LineSensingParams, slack: float = 1.0,
            edges: int | None = None) -> np.ndarray:
    return (sc.n_measured >= (p.min_edges if edges is None else edges)) & \
        ((sc.support if sc.support_pass is None else sc.support_pass) >=
         slack * p.min_support) & np.isfinite(sc.cost)


def _linearize(model, proj: _LineProjector, sc: _Scored, dirs, p: LineSensingParams):
    """Rows ``a`` (S, k): each found sample's image motion along its edge normal per
    metre along ``dirs`` (interpolated between its edge's projected corners), ``r``
    (S,) its measured offset, ``w`` (S,) Huber weights (1 px); None with < 3 samples."""
    res = sc.res
    if res is None:
        return None
    ok = res.found & (np.abs(np.nan_to_num(res.offset)) <= p.clip_px)
    if ok.sum() < 3:
        return None
    eps = 1e-3
    x = sc.xyz[0]
    k = len(dirs)
    uvd = proj(model.points, np.concatenate([x[None] + eps * dirs, x[None] - eps * dirs]))
    jac = (uvd[:k] - uvd[k:]) / (2 * eps)                             # (k, P, 2)
    seg = res.sample_edge[ok]
    e = model.edges[sc.medge[seg]]
    d = sc.p2[seg] - sc.p1[seg]
    t = np.einsum("ij,ij->i", res.base[ok] - sc.p1[seg], d) / \
        np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    js = (1 - t)[None, :, None] * jac[:, e[:, 0]] + t[None, :, None] * jac[:, e[:, 1]]
    a = np.einsum("ksj,sj->sk", js, res.normal[ok])
    if p.band:
        # a nuisance column: every edge moved outwards by the same amount (the band a
        # plate shows -- rim, bevel, cast shadow -- is wider than the model's outline)
        centre = np.nanmean(sc.uv[0], 0)
        out = np.sign(np.einsum("ij,ij->i", res.base[ok] - centre, res.normal[ok]))
        a = np.c_[a, out]
    r = res.offset[ok]
    w = np.minimum(1.0, 1.0 / np.maximum(np.abs(r), 1e-9))
    return a, r, w


def _pose_view(sc: _Scored, k: int):
    """The measurements of pose k of a multi-pose :class:`_Scored`, as one pose (for
    :func:`_linearize`: the first Gauss-Newton step needs no new measurement)."""
    from types import SimpleNamespace

    res = sc.res
    if res is None:
        return None
    seg_owner = res.owner[res.sample_edge]
    sel = seg_owner == k
    segs = np.flatnonzero(res.owner == k)
    remap = np.full(len(res.owner), -1)
    remap[segs] = np.arange(len(segs))
    view = SimpleNamespace(found=res.found[sel], offset=res.offset[sel],
                           sample_edge=remap[res.sample_edge[sel]], base=res.base[sel],
                           normal=res.normal[sel])
    return SimpleNamespace(xyz=sc.xyz[k:k + 1], uv=sc.uv[k:k + 1], res=view,
                           p1=sc.p1[segs], p2=sc.p2[segs], medge=sc.medge[segs])


def _solve(a, r, w):
    ata = (a * w[:, None]).T @ a
    atb = (a * w[:, None]).T @ r
    try:
        return np.linalg.solve(ata + 1e-9 * np.trace(ata) * np.eye(len(ata)), atb)
    except np.linalg.LinAlgError:
        return None


def _gauss_newton(grad, model, proj, xyz, direction, p: LineSensingParams, *, sc=None,
                  check_dirs=None, start=None, **kw):
    """Refine one position ``xyz`` along ``direction`` from the measured edge offsets:
    each found sample's offset along its edge normal is the image motion wanted there
    (:func:`_linearize`); weighted least squares, re-measured after every step, at
    most ``p.iterations`` steps, none once no sample would move 0.05 px.  ``start``
    (a :func:`_pose_view` of the coarse scan) gives the first step's measurements.

    Returns (xyz, _Scored at it, step along ``check_dirs`` from the final
    measurement or None): the one-step estimate of a pose free along ``check_dirs``
    (the line and z: the height check's z).
    """
    xyz = np.asarray(xyz, float).copy()
    direction = np.atleast_2d(np.asarray(direction, float))
    first = start
    if sc is None and first is None:
        sc = _score(grad, model, proj, xyz, p, **kw)
    for _ in range(p.iterations):
        lin = _linearize(model, proj, first if first is not None else sc, direction, p)
        if first is not None and lin is None:
            first = None
            sc = _score(grad, model, proj, xyz, p, **kw)
            lin = _linearize(model, proj, sc, direction, p)
        first = None
        if lin is None:
            break
        step = _solve(*lin)
        if step is not None:
            step = step[:len(direction)]
        if step is None or np.max(np.abs(lin[0][:, :len(direction)] @ step)) < 0.05:
            if sc is None:
                sc = _score(grad, model, proj, xyz, p, **kw)
            break
        xyz = xyz + step @ direction
        sc = _score(grad, model, proj, xyz, p, **kw)
    if sc is None:
        sc = _score(grad, model, proj, xyz, p, **kw)
    extra = None
    if check_dirs is not None:
        cd = np.atleast_2d(np.asarray(check_dirs, float))
        lin = _linearize(model, proj, sc, cd, p)
        if lin is not None:
            extra = _solve(*lin)
            extra = None if extra is None else extra[:len(cd)]
    return xyz, sc, extra


def sense_line_top_down(gray, primed, validator, entity: str,
                        params: LineSensingParams | None = None) -> SenseResult | None:
    """Detections of ``primed`` (the back-projections of a bound wall's line) measured
    top-down in ``gray``; ``None`` when no back-projection's outline is supported (the
    caller senses bottom-up then).  ``validator`` is the bound pose space (its
    ``bound_line``, ``nominal_height``, ``height_tol`` and ``check``)."""
    p = params or LineSensingParams()
    t0 = time.perf_counter()
    line = validator.bound_line() if validator is not None else None
    if primed is None or not len(primed) or line is None:
        return None
    cam, model, cib = primed.camera, primed.model, primed.camera_in_base
    xyz0 = np.asarray(primed.poses_base.xyz, float)
    s_coarse = (xyz0 - line.origin) @ line.direction
    order = np.argsort(s_coarse)
    s_coarse, xyz0 = s_coarse[order], xyz0[order]
    z_nom = float(xyz0[0, 2])
    # subdivide the sampler's spacing to at most coarse_px of image motion
    uv0 = primed.uv[order]
    if len(s_coarse) > 1:
        move = np.nanmax(np.linalg.norm(np.diff(uv0, axis=0), axis=2), axis=1)
        sub = np.maximum(1, np.ceil(np.nan_to_num(move, nan=1.0) / p.coarse_px)).astype(int)
        # s[i] + (s[i+1] - s[i]) * j / sub[i], j < sub[i], for every gap at once (the
        # same expressions per element)
        gap = np.repeat(np.arange(len(sub)), sub)
        j = np.arange(len(gap)) - np.repeat(np.cumsum(sub) - sub, sub)
        s_coarse = np.concatenate([s_coarse[gap] + (s_coarse[gap + 1] - s_coarse[gap]) * j
                                   / sub[gap], s_coarse[-1:]])
        xyz0 = line.origin[None] + s_coarse[:, None] * line.direction[None]
        xyz0[:, 2] = z_nom
    margin = 12.0 + p.sensing.radius_px
    uv_all = primed.uv.reshape(-1, 2)
    lo = np.nanmin(uv_all, 0) - margin
    hi = np.nanmax(uv_all, 0) + margin
    t_grad = time.perf_counter()
    grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]), params=p.sensing)
    t_grad = time.perf_counter() - t_grad
    t_coarse = t_refine = 0.0

    def at(s, z=None):
        s = np.atleast_1d(np.asarray(s, float))
        xyz = line.origin[None] + s[:, None] * line.direction[None]
        if z is not None:
            xyz[:, 2] = z
        return xyz

    coarse_sensing = replace(p.sensing, step_px=p.coarse_step_px,
                             radius_px=p.coarse_radius_px, support_px=p.coarse_support_px)
    proj = _LineProjector(cam, cib, line.yaw)
    edge_on = _edge_on(cib, xyz0, line.yaw, p)
    spacing = np.diff(s_coarse) if len(s_coarse) > 1 else np.array([0.01])
    half_width = float(np.max(np.abs(model.points[:, 1])))
    counts = {"backprojections": len(primed), "top_down_line": len(s_coarse),
              "top_down_edge_on": bool(edge_on), "top_down_sigma": round(grad.sigma, 3)}

    zdir = np.array([0.0, 0.0, 1.0])

    def refine(k, coarse, sign, coarse_sign):
        """The candidate k refined along the line; (Detection, measured lines)."""
        h = float(spacing[0] if k == 0 else spacing[k - 1] if k == len(s_coarse) - 1 else
                  0.5 * (spacing[k - 1] + spacing[k]))
        kw = dict(edge_on=edge_on, sign=sign)
        start = _pose_view(coarse, k) if sign == coarse_sign else None
        xyz_b, final, sz = _gauss_newton(grad, model, proj, xyz0[k], line.direction, p,
                                         check_dirs=[line.direction, zdir], start=start,
                                         **kw)
        s_best = float((xyz_b - line.origin) @ line.direction)
        if abs(s_best - s_coarse[k]) > 4 * max(h, 1e-4):   # ran off: the coarse pose
            s_best = float(s_coarse[k])
            final = _score(grad, model, proj, at(s_best), p, **kw)
            sz = None
        reason = ""
        if not _passes(final, p)[0]:
            reason = (f"top-down: {int(final.n_measured[0])} of {len(model.edges)} edges "
                      f"measured, outline support {final.support[0]:.2f}")
        z_best = z_nom
        if p.height_check and sz is not None:
            z_best = z_nom + float(sz[1])
        if not reason and p.height_check and validator.height_tol and \
                abs(z_best - z_nom) > float(validator.height_tol):
            reason = (f"height: {z_best:.3f} m from the measured edges (z free), outside "
                      f"{z_nom:.3f} +- {float(validator.height_tol):.3f} m")
        pose_b = PoseArray.from_euler(at(s_best), np.full(1, line.yaw))
        if not reason:
            chk = validator.check(pose_b, cib)
            if not chk.ok[0]:
                reason = chk.reason(0)
        checked = PoseArray.from_euler(at(s_best, z_best), np.full(1, line.yaw))[0]
        rms = float(np.sqrt(final.cost[0])) if np.isfinite(final.cost[0]) else float("nan")
        pose_b = pose_b[0]
        det = Detection(entity=entity, pose_base=pose_b,
                        pose_cam=cib.inverse().compose(pose_b),
                        score=float(final.support[0]), strength=float(coarse.support[k]),
                        corners_px=final.uv[0], fitted_px=coarse.uv[k],
                        support=np.arange(int(final.n_measured[0])), backprojection=-1,
                        refine_rms_px=rms, valid=not reason, reason=reason,
                        pose_checked=checked, edges_seen=int(final.n_measured[0]))
        lines = []
        if final.res is not None and not reason:
            c, d, _ = final.res.edge_lines()
            for i in np.flatnonzero(np.all(np.isfinite(c), 1)):
                lines.append((c[i] + np.dot(final.p1[i] - c[i], d[i]) * d[i],
                              c[i] + np.dot(final.p2[i] - c[i], d[i]) * d[i]))
        return det, lines

    # the coarse scan with one sign per plate; square on or oblique, one sign per
    # edge when that supports nothing (a coarse scan per edge first finds the same
    # plates but starts the refinement on a rim or a shadow border 2 px off)
    signs = ("owner",) if edge_on else ("owner", "edge")
    detections, rejected, feats = [], [], []
    n_ok = n_refined = 0
    for i, coarse_sign in enumerate(signs):
        t1 = time.perf_counter()
        coarse = _score(grad, model, proj, xyz0, p, coarse_sensing, edge_on=edge_on,
                        sign=coarse_sign)
        t_coarse += time.perf_counter() - t1
        ok = _passes(coarse, p, slack=0.9)
        n_ok = max(n_ok, int(ok.sum()))
        taken = []
        for k in np.flatnonzero(ok)[np.argsort(coarse.cost[ok])]:
            if len(detections) >= p.max_detections or n_refined >= p.max_candidates:
                break
            if any(abs(s_coarse[k] - t) < 2 * half_width for t in taken):
                continue
            taken.append(s_coarse[k])
            n_refined += 1
            t1 = time.perf_counter()
            for sign in signs[i:]:
                det, lines = refine(k, coarse, sign, coarse_sign)
                if not det.reason:
                    break
            t_refine += time.perf_counter() - t1
            counts["top_down_sign"] = sign
            (rejected if det.reason else detections).append(det)
            feats += lines
        if detections:
            break
    counts["top_down_supported"] = n_ok
    if not detections and not rejected:
        return None
    if feats:
        q = np.array(feats)
        imf = OrientedEdges(q[:, 0], q[:, 1], np.arange(len(q)), float(cam.width))
    else:
        imf = OrientedEdges.empty(cam.width)
    counts["image_features"] = len(imf)
    counts["accepted"] = len(detections)
    counts["rejected"] = len(rejected)
    return SenseResult(detections, rejected, counts,
                       _line_times(time.perf_counter() - t0, t_grad, t_coarse, t_refine), imf)


#: The stages of :func:`sense_line_top_down` in ``SenseResult.times_ms`` (their sum is
#: the call's time), with the names ``bpcsp bench`` prints.
LINE_STAGES = (("line_gradient", "gradient of the line's roi"),
               ("line_coarse", "coarse scan"),
               ("line_refine", "refinement along the line + verdict"),
               ("line_other", "subdivision, projector, result"))


def _line_times(total: float, grad: float, coarse: float, refine: float) -> dict:
    """Milliseconds per stage (seconds in), the rest of ``total`` as ``line_other``."""
    ms = {"line_gradient": grad * 1e3, "line_coarse": coarse * 1e3,
          "line_refine": refine * 1e3}
    ms["line_other"] = max(0.0, total * 1e3 - sum(ms.values()))
    return ms


# The line's measurement as the line's other sensors use it (_line_partial's pair and
# slit sensors, _line_faint, _plate_check): public names of the functions above (the
# functions keep their names: bpcsp bench attributes its profile by them).
LineProjector = _LineProjector
score_poses = _score
linearize = _linearize
solve_step = _solve
edge_on = _edge_on
