"""sense(image): fit primed back-projections to image features (thesis 4.3, steps 1-7)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from ..features import (EdgeParams, OrientedEdges, extract_oriented_edges)
from ..features._matching import WAVE1, WAVE2, Tolerances, match_fitted, match_wave1
from ..geometry import Pose, PoseArray
from ..io import detection_record, rejected_record
from ._manifold import (associate_edges, params_from_poses, params_from_similarity,
                        poses_from_params, slide_to_height,
                        project_params, refine_on_edges_batch, solve_upright)
from ._prime import BackProjections

__all__ = ["SenseParams", "Detection", "SenseResult", "sense", "NoValidator"]


@dataclass(frozen=True)
class SenseParams:
    """Every tolerance and threshold of sense(); defaults are the thesis's values
    where it gives one (4.3.2-4.3.7), ours (documented) where it does not.

    Attributes
    ----------
    wave1, wave2 : Tolerances
        Matching tolerances: thesis wave 1 (0.20, 0.50, 10°), wave 2 (0.008, 0.08, 10°).
    max_matches_per_feature : int or None
        k of the thesis's k-NN pre-selection in wave 1 (ours: 10, its example).
    pairing : {"second-order", "exhaustive"}
        Thesis 4.3.3 heuristic (L*N - 1 pairs examined per back-projection) or all
        C(L,2)*N^2 pairs.
    pair_angle_deg : float
        Angle-similarity filter of match pairs (thesis: 10°).
    pair_scale_tol : float
        Scale-similarity filter: allowed relative difference of the two matches'
        length ratios (ours: 0.15; the thesis gives no figure).
    min_translation : float
        Translations shorter than this (image widths) have no meaningful direction
        and pass the angle filter (ours).
    min_pair_separation_px : float
        Below this midpoint separation (in the back-projection) the two-midpoint scale
        is ill-conditioned and the length ratios give the scale (DESIGN.md 8.1).
    min_matched_features : int
        Wave 2 must match at least this many features (thesis: 2).
    pose_method : {"manifold", "pnp"}
        "manifold": fit (x, y, z, yaw) of an upright model to the fitted outline
        (DESIGN.md 8.3); "pnp": the thesis's free solvePnP on the fitted points.
    max_fit_rms_px : float
        A fitted outline that no upright pose reproduces within this RMS (and 4% of
        its size) is rejected as not an upright object.
    validate_before_clustering : bool
        DESIGN.md 8.4 (True) or the thesis's order (False).
    refine : bool
        Constrained pose refinement against the image edges (issue 3, item 7).
    refine_free : tuple of str
        Components refined; the others are held (z at the nominal height).
    refine_alternatives : int
        Besides a cluster's strongest fit, refine up to this many of its fits whose
        yaw differs by more than 10° and keep the one that passes with the best score.
    height_relax : float
        Before refinement, value ± tolerance constraints (height) are checked with the
        tolerance widened by this factor on the z of the fitted outline; the strict
        check runs after refinement on a z-free fit to the image edges.
    nms_distance : float
        Detections closer than this (metres) are one object; the stronger is kept
        (ours: 0.15 m, closer than two wall plates can sit side by side).
    min_score : float
        Final score (wave-2 strength at the refined pose, one image edge per model
        edge) below which a detection is dropped (ours: 0.1, i.e. the final outline
        must still lie on image edges; 0 keeps the thesis's behaviour).
    min_edge_coverage, min_edges_seen : float, int
        At the final pose, a model edge counts as seen when image edges cover this
        fraction of it, and at least ``min_edges_seen`` edges must be seen.  Ours: one.
        Two would remove hypotheses resting on a single long line (the end of a wall
        covers one edge of a plate on it) but also the taped white covers of which
        only the shadowed bottom edge shows: on the protocol's challenge scenario at
        45° it costs 12 of 19 true positives.  ``min_edges_seen_on_wall`` (ours: one)
        applies on a bound wall.  Two was tried there (a hypothesis on the line has
        one free component, so one image line crossing the wall line "explains" it);
        with the height check on a z-free refinement it removed no false positive on
        the decoy and challenge scenarios, but it cost 17 of 40 taped covers at 45°.
    score_dist_px : float
        Image edges within this distance of a projected model edge cover it (final
        score and ``min_edge_coverage``).  Ours: 2.5 px.  A plate 6 mm thick with a
        bevelled rim shows its outline as up to three parallel edges: where the rim
        meets the wall (the model's outline), where it meets the flat face (a bevel's
        width inside) and the shadow line below; at the protocol's ranges those lie
        1-2.5 px apart, and on a white cover often only the face edge shows.  With
        1.5 px a cover held at the right place on a bound wall scored 0.
    feature_roi, roi_margin_px : bool, float
        Step 1 looks for image edges only where the primed model can be: the bounding
        box of every back-projection's outline, widened by ``roi_margin_px`` plus half
        the largest outline (a fit may move its back-projection that far and stay in
        the pose space).  An edge outside it can support no detection; with a wall
        bound the box is a band along the wall.  It also keeps only image edges whose
        direction some bp_feature has (within the wave tolerances, the 8 degrees the
        sub-pixel fit may turn an edge and ``orientation_margin_deg`` for the pose
        refinement): on a bound wall the outline's edges run in a few directions.
        False: the whole image, every direction (thesis).
    line_pairing : {"both", "first-order", "pairs"}
        How fits are made on a bound wall, where the pose space is a line and each
        back-projection's scale is known: "first-order" makes one fit per wave-1
        match (a translation), "pairs" pairs matches exhaustively (few
        back-projections, so C(L,2)*N^2 is affordable) with the scale filter
        ``line_pair_scale_tol`` (ours: 0.3, as occlusion shortens edges), "both"
        (ours) takes the union.  Second-order lists of a line's few back-projections
        rarely put two weak edges of a taped cover next to each other.
    border_px : float
        A detection's whole outline must lie this far inside the image: a plate cut by
        the image border has too little outline to be localised (ours).
    min_area_px : float
        Smallest projected outline area accepted (ours: 40 px², e.g. 2 px x 20 px);
        an edge-on or distant outline of a pixel's width is any two parallel lines.
    edges : EdgeParams
        Image feature extraction.
    """

    wave1: Tolerances = WAVE1
    wave2: Tolerances = WAVE2
    max_matches_per_feature: int | None = 10
    pairing: str = "second-order"
    pair_angle_deg: float = 10.0
    pair_scale_tol: float = 0.15
    min_translation: float = 0.005
    min_pair_separation_px: float = 6.0
    min_matched_features: int = 2
    pose_method: str = "manifold"
    max_fit_rms_px: float = 1.5
    validate_before_clustering: bool = True
    refine: bool = True
    refine_free: tuple = ("x", "y", "yaw")
    height_relax: float = 2.0
    refine_alternatives: int = 2
    nms_distance: float = 0.15
    min_score: float = 0.1
    border_px: float = 1.0
    min_edge_coverage: float = 0.3
    min_edges_seen: int = 1
    min_edges_seen_on_wall: int = 1
    line_pairing: str = "both"
    line_pair_scale_tol: float = 0.3
    min_area_px: float = 40.0
    score_dist_px: float = 2.5
    feature_roi: bool = True
    roi_margin_px: float = 24.0
    orientation_margin_deg: float = 5.0
    edges: EdgeParams = field(default_factory=EdgeParams)

    def __post_init__(self):
        for name, allowed in (("pairing", ("second-order", "exhaustive")),
                              ("line_pairing", ("both", "first-order", "pairs")),
                              ("pose_method", ("manifold", "pnp"))):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, "
                                 f"got {value!r}")
        bad = set(self.refine_free) - {"x", "y", "z", "yaw"}
        if bad:
            raise ValueError(f"refine_free: unknown components {sorted(bad)}")

    def with_(self, **changes) -> "SenseParams":
        return replace(self, **changes)


class NoValidator:
    """Accept every pose (post-validation switched off)."""

    nominal_height = None

    def check(self, poses, camera_in_base=None, *, relax=1.0):
        from types import SimpleNamespace

        n = len(poses)
        return SimpleNamespace(ok=np.ones(n, bool), failed=np.full(n, "", object),
                               amount=np.zeros(n), reasons=[""] * n)


@dataclass(eq=False)
class Detection:
    """One found object.

    Attributes
    ----------
    entity : str
    pose_base : Pose
        Model frame in base_link.
    pose_cam : Pose
        Model frame in camera_optical_frame.
    score : float
        Wave-2 strength at the final pose (thesis 4.3.5), 0..1.
    strength : float
        Wave-2 strength of the winning fit.
    corners_px : (P, 2) ndarray
        Model points projected at the final pose.
    fitted_px : (P, 2) ndarray
        The winning fit's outline (scaled and translated back-projection).
    support : ndarray of int
        Image features supporting the detection.
    backprojection : int
        Index of the back-projection the fit came from.
    bp_pose_base : Pose
    pose_before_refinement : Pose or None
    refine_rms_px : float
    valid : bool
    reason : str
        Why it was rejected ('' when valid).
    """

    entity: str
    pose_base: Pose
    pose_cam: Pose
    score: float
    strength: float
    corners_px: np.ndarray
    fitted_px: np.ndarray
    support: np.ndarray
    backprojection: int
    bp_pose_base: Pose
    pose_before_refinement: Pose | None = None
    refine_rms_px: float = float("nan")
    valid: bool = True
    reason: str = ""
    pose_checked: Pose | None = None
    edges_seen: int = 0

    @property
    def n_features(self) -> int:
        return int(len(self.support))

    def to_dict(self, *, parent: str | None = None) -> dict:
        """The detection record (:mod:`bpcsp.io`, DESIGN.md section 6); ``parent``
        names the wall it was found on."""
        return detection_record(self.entity, self.pose_base, score=self.score,
                                corners_px=self.corners_px, n_features=self.n_features,
                                parent=parent)


@dataclass(eq=False)
class SenseResult:
    """Detections of one sense() call and the record of every step."""

    detections: list
    rejected: list
    counts: dict
    times_ms: dict
    image_features: OrientedEdges
    refinements: list = field(default_factory=list)

    def __iter__(self):
        return iter(self.detections)

    def __len__(self):
        return len(self.detections)

    def record(self) -> dict:
        """Every step's counts and times, the rejected candidates (records with their
        reason) and the refinements."""
        return {"counts": dict(self.counts), "times_ms": {k: round(v, 3) for k, v in
                                                          self.times_ms.items()},
                "rejected": [rejected_record(r) for r in self.rejected],
                "refinements": self.refinements}


class _Timer:
    def __init__(self):
        self.times = {}
        self._t = time.perf_counter()

    def lap(self, name):
        now = time.perf_counter()
        self.times[name] = self.times.get(name, 0.0) + (now - self._t) * 1e3
        self._t = now


def _pairs(owner, edge, sim, mode):
    """Match pairs per back-projection; returns (a, b, examined) over match indices."""
    n = len(owner)
    if n < 2:
        return np.zeros(0, int), np.zeros(0, int), 0
    # by back-projection, then best first, stably: one float key sorts ~10x faster than
    # np.lexsort((-sim, owner)) and orders alike (similarities lie in [0, 1])
    order = np.argsort(owner * 2.0 + (1.0 - np.clip(sim, 0.0, 1.0)), kind="stable")
    o, e = owner[order], edge[order]
    if mode == "second-order":
        same = o[:-1] == o[1:]
        examined = int(same.sum())
        good = same & (e[:-1] != e[1:])
        return order[:-1][good], order[1:][good], examined
    # exhaustive: every pair of matches from different lists of one back-projection
    uniq, start, counts = np.unique(o, return_index=True, return_counts=True)
    kmax = int(counts.max())
    slot = np.arange(n) - np.repeat(start, counts)
    grid = np.full((len(uniq), kmax), -1)
    grid[np.repeat(np.arange(len(uniq)), counts), slot] = order
    ia, ib = np.triu_indices(kmax, 1)
    a, b = grid[:, ia].ravel(), grid[:, ib].ravel()
    ok = (a >= 0) & (b >= 0)
    a, b = a[ok], b[ok]
    diff = edge[a] != edge[b]
    return a[diff], b[diff], int(diff.sum())


def sense(image, primed: BackProjections, *, params: SenseParams | None = None,
          validator=None, entity: str = "object", image_features: OrientedEdges | None = None
          ) -> SenseResult:
    """Find the primed model in ``image``.

    Parameters
    ----------
    image : ndarray
        Gray or BGR image of the primed camera.
    primed : BackProjections
        Output of :func:`prime`.
    params : SenseParams, optional
    validator : object with ``check(poses_base, camera_in_base)``, optional
        The post-validator (``PoseSpace.check`` / a ConstraintSet); its optional
        attribute ``nominal_height`` is where refinement holds z.
    entity : str
        Name given to the detections.
    image_features : OrientedEdges, optional
        Precomputed step 1.

    Returns
    -------
    SenseResult

    Notes
    -----
    1. image features: oriented edges.
    2. wave-1 matching (lax tolerances, k best per bp_feature).
    3. match pairs per back-projection by second-order similarity, then the angle-
       and scale-similarity filters.
    4. a fit (2-D scale + translation of the back-projection) per surviving pair.
    5. wave-2 matching of each fit (tight tolerances); >= 2 features; strength.
    6. pose of each fit and post-validation, then fit clustering among valid fits.
    7. constrained refinement of each cluster's winner against the image edges.

    References: thesis 4.3; DESIGN.md 4 and 8.
    """
    p = params or SenseParams()
    validator = NoValidator() if validator is None else validator
    timer = _Timer()
    cam = primed.camera
    width = float(cam.width)
    model = primed.model
    n_edges = len(model.edges)
    counts = {"backprojections": len(primed), "bp_features": len(primed.bp_features)}

    # 1. image features ---------------------------------------------------------
    if image_features is None:
        image_features = extract_oriented_edges(image, p.edges, roi=_primed_roi(primed, p),
                                                orientations=_primed_orientations(primed, p))
    if image is not None:
        h, w = np.shape(image)[:2]
        if (w, h) != (cam.width, cam.height):
            raise ValueError(f"image is {w}x{h} but the camera is {cam.width}x{cam.height}")
    imf = image_features
    counts["image_features"] = len(imf)
    timer.lap("features")
    empty = SenseResult([], [], counts, timer.times, imf)
    if len(imf) == 0 or len(primed) == 0:
        for k in ("matches", "pairs_examined", "pairs", "fits", "fits_wave2", "valid",
                  "clusters", "accepted", "rejected"):
            counts[k] = 0
        return empty

    # 2. wave-1 matching ---------------------------------------------------------
    bp = primed.bp_features
    m = match_wave1(bp, imf, p.wave1, max_per_feature=p.max_matches_per_feature)
    counts["matches"] = len(m)
    timer.lap("wave1")

    wall = getattr(validator, "wall", None)
    line = getattr(validator, "_line", None)
    on_line = p.pose_method == "manifold" and wall is not None and line is not None
    a_line, d_line = line() if on_line else (None, None)   # p(s) = a + s d
    # 3'-4'. on a bound wall every back-projection is the model at a known depth, so
    # its scale is known and one match fixes a fit (a translation): "first-order"
    # fits need no pairs, which exist to estimate the scale; the few back-projections
    # of a line rarely put two weak edges of a taped cover next to each other in a
    # second-order list, and exhaustive pairs are affordable there
    first_order = on_line and p.line_pairing in ("both", "first-order")
    if not on_line:
        pair_p = p
    elif p.line_pairing in ("both", "pairs"):
        pair_p = p.with_(pairing="exhaustive", pair_scale_tol=p.line_pair_scale_tol)
    else:
        pair_p = None
    fits = []
    if first_order:
        fits.append((bp.owner[m.bp], np.ones(len(m)), imf.x[m.image] - bp.x[m.bp],
                     imf.y[m.image] - bp.y[m.bp]))
    if pair_p is not None:
        fits.append(_pair_fits(bp, imf, m, pair_p, counts, width, timer))
    else:
        counts["pairs_examined"] = counts["pairs_examined_max_per_bp"] = 0
        counts["pairs"] = 0
        timer.lap("pairing")
    fit_owner, scale, tx, ty = (np.concatenate(parts) for parts in zip(*fits))
    line_sz = None                  # per fit: (s, z) offset on a bound wall, sin(s, z)
    if on_line and len(fit_owner):
        # the pose space is a line: a fit may move its back-projection along the wall
        # and, within the height tolerance, up or down, no further.  The image
        # displacement of each fit's centre, expressed in the back-projection's local
        # (s, z) image basis, gives its height offset; fits far off the band are
        # dropped before wave 2 (step 6 would reject them anyway, at a higher cost)
        tol_z = getattr(validator, "height_tol", 0.0) or 0.0
        if tol_z > 0:
            sz, sin_sz = _line_offsets(primed, d_line, fit_owner, scale, tx, ty, width)
            # the band: the relaxed height tolerance plus the object's own height, as a
            # fit made from one partly hidden edge can put the outline's centre off by
            # up to that much
            extent = float(np.ptp(model.points[:, 2]))
            band = np.abs(sz[:, 1]) <= p.height_relax * tol_z + extent
            band = (band & np.all(np.isfinite(sz), axis=1)) | (sin_sz < np.sin(np.radians(30)))
            counts["fits_off_line"] = int((~band).sum())
            fit_owner, scale, tx, ty = fit_owner[band], scale[band], tx[band], ty[band]
            line_sz = np.c_[sz, sin_sz][band]
    counts["fits"] = int(len(fit_owner))
    timer.lap("fits")

    # 5. wave 2 --------------------------------------------------------------------
    # bp_features are back-projection-major with n_edges each (prime keeps only
    # fully visible back-projections)
    fi = fit_owner[:, None] * n_edges + np.arange(n_edges)[None, :]
    fx = scale[:, None] * bp.x[fi] + tx[:, None]
    fy = scale[:, None] * bp.y[fi] + ty[:, None]
    fl = scale[:, None] * bp.length[fi]
    fa = bp.angle[fi]
    tree = cKDTree(np.stack([imf.x, imf.y], 1))
    best, bsim = match_fitted(fx.ravel(), fy.ravel(), fl.ravel(), fa.ravel(), imf, p.wave2,
                              tree=tree)
    best = best.reshape(-1, n_edges)
    bsim = bsim.reshape(-1, n_edges)
    # count distinct image features (one image edge matched by two model edges is one)
    srt = np.sort(np.where(best >= 0, best, -1), axis=1)
    n_matched = ((srt >= 0) & np.concatenate([np.ones((len(srt), 1), bool),
                                              srt[:, 1:] != srt[:, :-1]], 1)).sum(1)
    strength = bsim.sum(1) / n_edges
    good = n_matched >= p.min_matched_features
    best, strength, fit_owner = best[good], strength[good], fit_owner[good]
    scale, tx, ty = scale[good], tx[good], ty[good]
    line_sz = None if line_sz is None else line_sz[good]
    # identical fits (same back-projection, same image features) are one fit
    if len(best):
        key = _row_keys(np.c_[fit_owner, best + 1])
        order = np.argsort(-strength, kind="stable")
        _, first = np.unique(key[order], axis=0, return_index=True)
        sel = order[np.sort(first)]
        best, strength, fit_owner = best[sel], strength[sel], fit_owner[sel]
        scale, tx, ty = scale[sel], tx[sel], ty[sel]
        line_sz = None if line_sz is None else line_sz[sel]
    counts["fits_wave2"] = int(len(best))
    timer.lap("wave2")

    # 6. pose of each fit and validation ------------------------------------------------
    fitted_px = scale[:, None, None] * primed.uv[fit_owner] + \
        np.stack([tx, ty], -1)[:, None, :] * width
    init = params_from_poses(primed.poses_base[fit_owner]) if len(fit_owner) else np.zeros((0, 4))
    nominal = getattr(validator, "nominal_height", None)
    on_wall_basis = None
    if on_line:
        # on a bound wall the pose space is a line: start every fit from its
        # back-projection (on the line, with the wall's yaw) and solve (s, z) there --
        # depth is known on the wall plane, so the fitted outline gives the height well
        a, d = a_line, d_line
        on_wall_basis = np.array([[d[0]], [d[1]], [0.0], [0.0]])
        theta_held = init.copy()
        s_par = (theta_held[:, :2] - a[:2]) @ d[:2] / (d[:2] @ d[:2])
        theta_held[:, :2] = a[:2] + s_par[:, None] * d[:2]
        theta_held[:, 3] = wall.euler[0]
        if nominal is not None:
            theta_held[:, 2] = nominal
        start = theta_held.copy()
        if len(fit_owner):
            # the solve starts moved by the fit's own (s, z) offset, where the image
            # tells s from z: two or three iterations instead of five
            if line_sz is None:
                sz, sin_sz = _line_offsets(primed, d_line, fit_owner, scale, tx, ty, width)
            else:                                   # from the height band, step 4
                sz, sin_sz = line_sz[:, :2], line_sz[:, 2]
            use = np.all(np.isfinite(sz), axis=1) & (sin_sz >= np.sin(np.radians(30)))
            start[:, :2] += np.where(use, sz[:, 0], 0.0)[:, None] * d[:2]
            start[:, 2] += np.where(use, sz[:, 1], 0.0)
        theta, _ = solve_upright(cam, primed.camera_in_base, model.points, fitted_px,
                                 start, basis=np.c_[on_wall_basis, [0, 0, 1, 0]])
        theta_held[:, :2] = theta[:, :2]
        if nominal is None:
            theta_held = theta.copy()
        poses_base = poses_from_params(theta) if len(theta) else PoseArray.empty()
        # the outline of a back-projection sampled elsewhere on the line, moved in
        # 2-D, need not be an exact upright projection; on the wall the pose is held
        # on the plane anyway, and refinement plus coverage judge the fit
        shape_ok = np.ones(len(theta), bool)
    elif p.pose_method == "manifold":
        # start from the 2-D fit turned into 3-D (its scale a depth, its shift a
        # direction): a few iterations instead of a dozen from the back-projection
        init = params_from_similarity(cam, primed.camera_in_base, model.points, init, scale,
                                      np.stack([tx, ty], 1) * width)
        theta, rms = solve_upright(cam, primed.camera_in_base, model.points, fitted_px, init)
        poses_base = poses_from_params(theta) if len(theta) else PoseArray.empty()
        size_px = np.linalg.norm(fitted_px.max(1) - fitted_px.min(1), axis=1)
        shape_ok = rms <= np.maximum(p.max_fit_rms_px, 0.04 * size_px)
        if nominal is not None and len(theta):
            # the output pose holds z where the constraint puts it; the z-free
            # estimate above is what the height check judges.  The z-held solve starts
            # from the z-free pose slid along its viewing ray to the nominal height and
            # runs only for fits that can pass that check and the shape test: a fit far
            # off the height converges slowly to a pose nothing uses
            theta_held = slide_to_height(primed.camera_in_base, model.points, theta, nominal)
            tol_z = getattr(validator, "height_tol", None)
            relax_z = p.height_relax if p.refine else 1.0
            held = shape_ok & (np.abs(theta[:, 2] - nominal) <= relax_z * tol_z + 1e-6) \
                if tol_z else shape_ok
            if held.any():
                theta_held[held], _ = solve_upright(
                    cam, primed.camera_in_base, model.points, fitted_px[held],
                    theta_held[held], free=(True, True, False, True))
        else:
            theta_held = theta
    else:
        poses_base, rms = _pnp_poses(cam, primed.camera_in_base, model.points, fitted_px)
        theta = params_from_poses(poses_base) if len(poses_base) else np.zeros((0, 4))
        shape_ok = np.isfinite(rms)
        theta_held = theta
    relax = p.height_relax if (p.refine and p.pose_method == "manifold") else 1.0
    if p.pose_method == "manifold" and len(theta):
        # judge the z-held pose (on the wall line when one is bound) at the z the
        # fitted outline implies
        th_c = theta_held.copy()
        th_c[:, 2] = theta[:, 2]
        poses_base = poses_from_params(th_c)
    chk = validator.check(poses_base, primed.camera_in_base, relax=relax)
    valid = chk.ok & shape_ok

    def reason_of(i):
        """Why fit i was rejected (written only for the fits reported)."""
        return _reason(chk, i) or ("" if shape_ok[i] else
                                 "shape: fitted outline is not the projection of an upright model")
    counts["valid"] = int(valid.sum())
    timer.lap("pose")

    # 6b. fit clustering --------------------------------------------------------------
    def clusters_of(mask):
        idx = np.flatnonzero(mask)
        if len(idx) == 0:
            return []
        lab = _shared_feature_components(best[idx])
        winners = []
        for c in np.unique(lab):
            members = idx[lab == c]
            winners.append(members[np.argmax(strength[members])])
            cluster_members[winners[-1]] = members
        return sorted(winners, key=lambda i: -strength[i])

    cluster_members = {}

    if p.validate_before_clustering:
        winners = clusters_of(valid)
        rejected_idx = clusters_of(~valid)
    else:
        all_w = clusters_of(np.ones(len(valid), bool))
        winners = [i for i in all_w if valid[i]]
        rejected_idx = [i for i in all_w if not valid[i]]
    counts["clusters"] = len(winners) + len(rejected_idx)
    timer.lap("clustering")

    # 7. refinement ---------------------------------------------------------------
    comps = ("x", "y", "z", "yaw")
    free = tuple(c in p.refine_free or (c == "z" and nominal is None) for c in comps)
    detections, refinements = [], []
    yaw_fit = theta_held[:, 3] if len(theta_held) else np.zeros(0)
    manifold = p.pose_method == "manifold"

    groups = []
    for w in winners:
        # the strongest fit of a cluster and up to `refine_alternatives` others of
        # clearly different yaw: a wrong-yaw back-projection can out-score the right
        # one on two edges and only refinement tells them apart
        members = cluster_members.get(w, np.array([w]))
        order = members[np.argsort(-strength[members], kind="stable")]
        chosen = [w]
        rest = order
        while len(chosen) <= p.refine_alternatives and len(rest):
            # the next member (by strength) more than 10° in yaw from every chosen one;
            # members skipped here stay too close, as the chosen set only grows
            dyaw = np.abs(np.angle(np.exp(1j * (yaw_fit[rest][:, None]
                                                - yaw_fit[chosen][None, :]))))
            far = np.flatnonzero(np.all(dyaw > np.radians(10), axis=1))
            if len(far) == 0:
                break
            chosen.append(int(rest[far[0]]))
            rest = rest[far[0] + 1:]
        groups.append(chosen)
    flat = [i for g in groups for i in g]
    th0 = theta_held[flat].copy() if flat else np.zeros((0, 4))
    th_ref, rms_ref = th0.copy(), np.full(len(flat), np.nan)
    do_refine = p.refine and manifold and len(flat) > 0
    on_wall_z = do_refine and on_wall_basis is not None and not free[2]
    if on_wall_z:
        # on a bound wall the along-wall offset and the height are nearly independent
        # in the image: one refinement in (s, z) gives the output's s (z held at the
        # nominal height) and the height check's z
        th_sz, infos = refine_on_edges_batch(
            cam, primed.camera_in_base, model.points, model.edges, th0, imf.p1, imf.p2,
            basis=np.c_[on_wall_basis, [0, 0, 1, 0]], prior_sigma=(0.05, 0.15))
        rms_ref = np.array([inf["rms_px"] for inf in infos])
        th_ref = th_sz.copy()
        th_ref[:, 2] = th0[:, 2]
        th_check = th_ref.copy()
        th_check[:, 2] = th_sz[:, 2]
    elif do_refine and on_wall_basis is not None:
        th_ref, infos = refine_on_edges_batch(cam, primed.camera_in_base, model.points,
                                              model.edges, th0, imf.p1, imf.p2,
                                              basis=on_wall_basis, prior_sigma=(0.05,))
        rms_ref = np.array([inf["rms_px"] for inf in infos])
    elif do_refine:
        th_ref, rms_ref = _refine_with_mirror(cam, primed.camera_in_base, model, th0, imf,
                                              free)
    if not on_wall_z:
        th_check = th_ref.copy()
    if do_refine and not free[2] and not on_wall_z:
        # the height is judged on a z-free refinement against the image edges, far
        # better determined than the z of the fitted outline; only its z is used
        th_free, _ = refine_on_edges_batch(
            cam, primed.camera_in_base, model.points, model.edges, th_ref, imf.p1, imf.p2,
            free=(True, True, True, True), rounds=3, max_dist_px=4.0,
            basis=None if on_wall_basis is None else np.c_[on_wall_basis, [0, 0, 1, 0]],
            prior_sigma=(0.05, 0.05, 0.15, np.radians(10.0)) if on_wall_basis is None
            else (0.05, 0.15))
        th_check[:, 2] = th_free[:, 2]
    by_index = {}
    if manifold and flat:
        # poses, corners and outline coverage of every candidate in one batch
        befores, afters = poses_from_params(th0), poses_from_params(th_ref)
        checks = poses_from_params(th_check)
        cams = primed.camera_in_base.inverse().compose(afters)
        corners_all = project_params(cam, primed.camera_in_base, model.points, th_ref)
        sc_all, sup_all, cov_all = _edge_scores(corners_all, model.edges, imf,
                                                max_dist_px=p.score_dist_px)
    for n, i in enumerate(flat):
        if manifold:
            before, pose_b = befores[n], afters[n]
            det = _make_detection(entity, pose_b, primed, i, fit_owner, strength, fitted_px,
                                  best, imf, p, before if p.refine else None,
                                  float(rms_ref[n]), pose_c=cams[n], corners=corners_all[n],
                                  scored=(sc_all[n], sup_all[n], cov_all[n]))
            det.pose_checked = checks[n]
        else:
            before = pose_b = poses_base[i]
            det = _make_detection(entity, pose_b, primed, i, fit_owner, strength, fitted_px,
                                  best, imf, p, before if p.refine else None,
                                  float(rms_ref[n]))
            det.pose_checked = pose_b
        if p.refine and manifold:
            refinements.append({"before": before.to_dict(), "after": pose_b.to_dict(),
                                "rms_px": round(float(rms_ref[n]), 4)})
        by_index[n] = det
    pos = 0
    for g in groups:
        detections.append(_best_of([by_index[pos + n] for n in range(len(g))], validator,
                                   primed.camera_in_base))
        pos += len(g)
    # re-validate refined poses (refinement moves x, y, yaw only)
    if detections:
        chk2 = validator.check(PoseArray.from_poses([d.pose_checked for d in detections]),
                               primed.camera_in_base)
        kept = []
        w, h = cam.width, cam.height
        need_edges = p.min_edges_seen if on_wall_basis is None else p.min_edges_seen_on_wall
        for k_d, (d, ok_) in enumerate(zip(detections, chk2.ok)):
            c = d.corners_px
            inside = bool(np.all(np.isfinite(c)) and c[:, 0].min() >= p.border_px
                          and c[:, 1].min() >= p.border_px
                          and c[:, 0].max() <= w - 1 - p.border_px
                          and c[:, 1].max() <= h - 1 - p.border_px)
            area = 0.5 * abs(np.dot(c[:, 0], np.roll(c[:, 1], 1))
                             - np.dot(c[:, 1], np.roll(c[:, 0], 1))) if inside else 0.0
            if not ok_:
                reason = _reason(chk2, k_d)
            elif not inside:
                reason = "in_view(camera): the outline leaves the image"
            elif area < p.min_area_px:
                reason = f"size: outline of {area:.0f} px² < {p.min_area_px:.0f} px²"
            elif d.score < p.min_score:
                reason = f"score {d.score:.3f} < {p.min_score}"
            elif d.edges_seen < need_edges:
                reason = (f"support: {d.edges_seen} model edge(s) seen at the final pose, "
                          f"need {need_edges}")
            else:
                kept.append(d)
                continue
            d.valid, d.reason = False, reason
            rejected_idx.append(d)
        detections = kept
    detections = _nms(detections, p.nms_distance)
    timer.lap("refinement")

    rejected = []
    # rejected fits: camera-frame poses and corners in one batch
    fit_idx = [i for i in rejected_idx if not isinstance(i, Detection)]
    if fit_idx:
        rej_poses = poses_base[np.asarray(fit_idx)]
        rej_cam = primed.camera_in_base.inverse().compose(rej_poses)
        rej_corners = cam.project_points(rej_cam.apply(model.points))
    k = 0
    for i in rejected_idx:
        if isinstance(i, Detection):
            rejected.append(i)
            continue
        d = _make_detection(entity, rej_poses[k], primed, i, fit_owner, strength, fitted_px,
                            best, imf, p, None, float("nan"), rescore=False,
                            pose_c=rej_cam[k], corners=rej_corners[k])
        k += 1
        d.valid, d.reason = False, reason_of(i)
        rejected.append(d)
    counts["accepted"] = len(detections)
    counts["rejected"] = len(rejected)
    return SenseResult(detections, rejected, counts, timer.times, imf, refinements)


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per row of non-negative ints (mixed radix) where that fits in 63 bits,
    so that np.unique sorts numbers instead of rows; else the rows themselves."""
    rows = np.asarray(rows, np.int64)
    if rows.size == 0:
        return rows
    radix = rows.max(0) + 1
    if np.sum(np.log2(radix.astype(float))) >= 62:
        return rows
    key = np.zeros(len(rows), np.int64)
    for j in range(rows.shape[1]):
        key = key * radix[j] + rows[:, j]
    return key


def _shared_feature_components(best: np.ndarray) -> np.ndarray:
    """Connected components of fits (rows of ``best``, image feature per model edge,
    -1 for none) linked by a shared image feature: each fit's label is the smallest fit
    index of its component (min-label propagation over the fit-feature graph, a few
    array passes; a scipy sparse graph costs more to build for a few hundred fits)."""
    n = len(best)
    lab = np.arange(n)
    rows, cols = np.nonzero(best >= 0)
    if len(rows) == 0:
        return lab
    _, feat = np.unique(best[rows, cols], return_inverse=True)
    n_feat = int(feat.max()) + 1
    while True:
        flab = np.full(n_feat, n)
        np.minimum.at(flab, feat, lab[rows])
        new = lab.copy()
        np.minimum.at(new, rows, flab[feat])
        if np.array_equal(new, lab):
            return lab
        lab = new


def _line_offsets(primed: BackProjections, d_line, fit_owner, scale, tx, ty, width):
    """(s, z) offsets (F, 2) on a bound wall's plane that move each fit's back-projection
    to the fit (its centre's image displacement in the local (s, z) image basis), and
    the sine of the angle between the s and z image directions (F,): near 0 where the
    wall recedes steeply and moving along it looks like moving up."""
    cam, model = primed.camera, primed.model
    owners, inv = np.unique(fit_owner, return_inverse=True)
    th_bp = params_from_poses(primed.poses_base[owners])
    eps = 1e-3
    shifted = np.concatenate([th_bp, th_bp + eps * np.r_[d_line[:2], 0, 0],
                              th_bp + eps * np.array([0, 0, 1.0, 0])])
    centre = project_params(cam, primed.camera_in_base, model.points.mean(0)[None],
                            shifted)[:, 0].reshape(3, len(owners), 2)
    # per back-projection: the 2x2 image Jacobian of its centre in (s, z), inverted in
    # closed form, and the sine between its columns; then per fit
    js, jz = (centre[1] - centre[0]) / eps, (centre[2] - centre[0]) / eps       # (B, 2)
    det = js[:, 0] * jz[:, 1] - js[:, 1] * jz[:, 0]
    sin_b = np.abs(det) / np.maximum(np.sqrt((js * js).sum(1) * (jz * jz).sum(1)), 1e-12)
    c_bp = primed.uv[owners].mean(1)[inv]                                  # (F, 2) px
    dx = (scale - 1.0) * c_bp[:, 0] + tx * width
    dy = (scale - 1.0) * c_bp[:, 1] + ty * width
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = 1.0 / det[inv]
        s_off = (jz[inv, 1] * dx - jz[inv, 0] * dy) * inv_det
        z_off = (js[inv, 0] * dy - js[inv, 1] * dx) * inv_det
    sz = np.stack([s_off, z_off], 1)
    sin_sz = sin_b[inv]
    return sz, sin_sz


def _reason(check_result, i: int) -> str:
    """Reason i of a validator's verdict: written on demand where the verdict can (a
    ConstraintSet's), else taken from its list."""
    one = getattr(check_result, "reason", None)
    return one(i) if callable(one) else check_result.reasons[i]


def _primed_orientations(primed: BackProjections, p: SenseParams):
    """(180,) bool: the 1-degree direction bins image edges need to match a
    bp_feature -- within the wave tolerances, plus the 8 degrees the sub-pixel
    refinement may turn an edge and ``orientation_margin_deg`` for the pose refinement
    -- or None for all (``feature_roi`` off, or every direction wanted anyway)."""
    if not p.feature_roi or len(primed) == 0:
        return None
    ang = np.degrees(np.asarray(primed.bp_features.angle)) % 180.0
    hist = np.bincount(np.minimum(ang.astype(int), 179), minlength=180) > 0
    reach = int(np.ceil(max(p.wave1.angle_deg, p.wave2.angle_deg) + 8.0
                        + p.orientation_margin_deg))
    if reach >= 90:
        return None
    want = np.zeros(180, bool)
    want[(np.flatnonzero(hist)[:, None] + np.arange(-reach, reach + 1)[None, :]) % 180] = True
    return None if want.all() else want


def _primed_roi(primed: BackProjections, p: SenseParams):
    """(x0, y0, x1, y1) where the primed model can appear, or None for the whole image."""
    if not p.feature_roi or len(primed) == 0:
        return None
    uv = primed.uv.reshape(-1, len(primed.model.points), 2)
    if not np.isfinite(uv).all():                     # prime keeps visible ones only
        uv = uv[np.all(np.isfinite(uv), axis=(1, 2))]
        if len(uv) == 0:
            return None
    # 1-D reductions per coordinate and point: numpy's reductions over a short inner
    # axis ((N, 2) along 0, (N, 4) along 1) cost ~20x more
    x, y = uv[..., 0], uv[..., 1]
    lo, hi = np.array([x.min(), y.min()]), np.array([x.max(), y.max()])
    extent = 0.0
    for c in (x, y):
        cols = [c[:, k] for k in range(c.shape[1])]
        extent = max(extent, float((np.maximum.reduce(cols) - np.minimum.reduce(cols)).max()))
    margin = p.roi_margin_px + 0.5 * extent
    return (lo[0] - margin, lo[1] - margin, hi[0] + margin + 1, hi[1] + margin + 1)


def _pair_fits(bp, imf, m, p, counts, width, timer):
    """Steps 3-4: match pairs per back-projection, the angle and scale filters, and a
    2-D scale + translation fit per surviving pair."""
    owner = bp.owner[m.bp]
    medge = bp.model_edge[m.bp]
    a, b, examined = _pairs(owner, medge, m.similarity, p.pairing)
    counts["pairs_examined"] = examined
    counts["pairs_examined_max_per_bp"] = int(np.bincount(owner).max() - 1) if len(owner) else 0
    ba, bb, ia, ib = m.bp[a], m.bp[b], m.image[a], m.image[b]
    ta = np.stack([imf.x[ia] - bp.x[ba], imf.y[ia] - bp.y[ba]], 1)
    tb = np.stack([imf.x[ib] - bp.x[bb], imf.y[ib] - bp.y[bb]], 1)
    na, nb = np.linalg.norm(ta, axis=1), np.linalg.norm(tb, axis=1)
    cosang = np.einsum("ij,ij->i", ta, tb) / np.maximum(na * nb, 1e-12)
    angle_ok = (cosang >= np.cos(np.radians(p.pair_angle_deg))) | \
        ((na < p.min_translation) & (nb < p.min_translation))
    ra = imf.length[ia] / bp.length[ba]
    rb = imf.length[ib] / bp.length[bb]
    scale_ok = np.abs(ra / rb - 1.0) <= p.pair_scale_tol
    # a match pair is two different image features: one feature matched by two model
    # edges carries no scale and lets an edge-on back-projection "match" twice
    keep = angle_ok & scale_ok & (ia != ib)
    ba, bb, ia, ib, ra, rb = ba[keep], bb[keep], ia[keep], ib[keep], ra[keep], rb[keep]
    counts["pairs"] = int(len(ba))
    timer.lap("pairing")

    # 4. fits: 2-D scale + translation -------------------------------------------
    d_im = np.stack([imf.x[ia] - imf.x[ib], imf.y[ia] - imf.y[ib]], 1)
    d_bp = np.stack([bp.x[ba] - bp.x[bb], bp.y[ba] - bp.y[bb]], 1)
    sep = np.linalg.norm(d_bp, axis=1)
    s_mid = np.einsum("ij,ij->i", d_im, d_bp) / np.maximum(sep ** 2, 1e-12)
    s_len = np.sqrt(ra * rb)
    well = sep * width >= p.min_pair_separation_px
    scale = np.where(well & (s_mid > 0), s_mid, s_len)
    tx = 0.5 * ((imf.x[ia] - scale * bp.x[ba]) + (imf.x[ib] - scale * bp.x[bb]))
    ty = 0.5 * ((imf.y[ia] - scale * bp.y[ba]) + (imf.y[ib] - scale * bp.y[bb]))
    fit_owner = bp.owner[ba]
    ok = (scale > 0.2) & (scale < 5.0)
    fit_owner, scale, tx, ty = fit_owner[ok], scale[ok], tx[ok], ty[ok]
    return fit_owner, scale, tx, ty


def _make_detection(entity, pose_b, primed, i, fit_owner, strength, fitted_px, best, imf, p,
                    before, rms_px, rescore=True, pose_c=None, corners=None, scored=None):
    """A Detection of fit ``i`` at ``pose_b``; ``pose_c``, ``corners`` and ``scored``
    (score, support, coverage from :func:`_edge_scores`) may come precomputed."""
    cam = primed.camera
    if pose_c is None:
        pose_c = primed.camera_in_base.inverse().compose(pose_b)
    if corners is None:
        corners = cam.project(primed.model.points, pose_c)
    score = float(strength[i])
    support = best[i][best[i] >= 0]
    edges_seen = 0
    if rescore and np.all(np.isfinite(corners)):
        if scored is None:
            scored = _edge_score(corners, primed.model.edges, imf, max_dist_px=p.score_dist_px)
        score, sup, cover = scored
        score = float(score)
        support = np.union1d(support, sup)
        edges_seen = int((cover >= p.min_edge_coverage).sum())
    j = int(fit_owner[i])
    return Detection(entity=entity, pose_base=pose_b, pose_cam=pose_c, score=score,
                     strength=float(strength[i]), corners_px=corners, fitted_px=fitted_px[i],
                     support=np.asarray(support, int), backprojection=j,
                     bp_pose_base=primed.poses_base[j], pose_before_refinement=before,
                     refine_rms_px=rms_px, edges_seen=edges_seen)


def _edge_score(uv, edges, imf, *, max_dist_px: float = 1.5,
                max_angle: float = np.radians(6.0)):
    """Outline coverage of one projected model (see :func:`_edge_scores`).

    Returns (mean coverage in 0..1, supporting image feature indices, (E,) coverage
    per model edge).
    """
    score, support, cover = _edge_scores(np.asarray(uv, float)[None], edges, imf,
                                         max_dist_px=max_dist_px, max_angle=max_angle)
    return float(score[0]), support[0], cover[0]


def _edge_scores(uvs, edges, imf, *, max_dist_px: float = 1.5,
                 max_angle: float = np.radians(6.0)):
    """Outline coverage of C projected models (C, P, 2) at once: the fraction of each
    model edge's length that image edges lie on (within ``max_dist_px`` and
    ``max_angle``), averaged over the model's edges; each image edge supports one model
    edge only (the nearest), so an outline collapsed edge-on onto one image edge cannot
    score.

    Partial (occluded) edges count for the part that is seen, unlike wave-2
    similarity, which penalises their length.

    Returns (scores (C,), list of C supporting image feature index arrays, (C, E)
    coverage per model edge).
    """
    uvs = np.asarray(uvs, float)
    n_c, n_e = len(uvs), len(edges)
    cover = np.zeros((n_c, n_e))
    supports = [np.zeros(0, int) for _ in range(n_c)]
    finite = np.flatnonzero(np.all(np.isfinite(uvs), axis=(1, 2))) if n_c else np.zeros(0, int)
    if len(imf) == 0 or len(finite) == 0:
        return cover.mean(1) if n_e else np.zeros(n_c), supports, cover
    cc, seg, edge = associate_edges(uvs[finite], edges, imf.p1, imf.p2,
                                     max_dist_px=max_dist_px, max_angle=max_angle,
                                     min_overlap=0.0)
    if len(cc) == 0:
        return cover.mean(1), supports, cover
    cc = finite[cc]
    a = uvs[cc, edges[edge, 0]]
    d = uvs[cc, edges[edge, 1]] - a
    le = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    u = d / le[:, None]
    mid = 0.5 * (imf.p1[seg] + imf.p2[seg])
    perp = np.abs((mid[:, 0] - a[:, 0]) * -u[:, 1] + (mid[:, 1] - a[:, 1]) * u[:, 0])
    # each image edge supports the nearest model edge of its candidate only
    order = np.lexsort((perp, seg, cc))
    key_c, key_s = cc[order], seg[order]
    first = np.ones(len(order), bool)
    first[1:] = (key_c[1:] != key_c[:-1]) | (key_s[1:] != key_s[:-1])
    sel = order[first]
    cc, seg, edge, a, u, le = cc[sel], seg[sel], edge[sel], a[sel], u[sel], le[sel]
    t1 = np.einsum("qi,qi->q", imf.p1[seg] - a, u)
    t2 = np.einsum("qi,qi->q", imf.p2[seg] - a, u)
    lo = np.clip(np.minimum(t1, t2), 0, le)
    hi = np.clip(np.maximum(t1, t2), 0, le)
    # union length of the intervals of each (candidate, edge): sorted by start, each
    # interval adds what reaches beyond the furthest end before it in its group
    g = cc * n_e + edge
    order = np.lexsort((lo, g))
    g, lo, hi = g[order], lo[order], hi[order]
    big = float(np.max(le)) * 4.0 + 1.0
    run = np.maximum.accumulate(hi + g * big) - g * big
    prev = np.empty_like(run)
    prev[0] = -np.inf
    prev[1:] = run[:-1]
    prev[np.r_[True, g[1:] != g[:-1]]] = -np.inf
    total = np.bincount(g, weights=np.clip(hi - np.maximum(lo, prev), 0, None),
                        minlength=n_c * n_e).reshape(n_c, n_e)
    edge_len = np.linalg.norm(uvs[:, edges[:, 1]] - uvs[:, edges[:, 0]], axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        cover = np.where(np.isfinite(edge_len), np.minimum(1.0, total / np.maximum(edge_len, 1e-9)), 0.0)
    seg_sorted = np.lexsort((seg, cc))
    cs, ss = cc[seg_sorted], seg[seg_sorted]
    bounds = np.searchsorted(cs, np.arange(n_c + 1))
    for c in np.unique(cs):
        supports[c] = np.unique(ss[bounds[c]:bounds[c + 1]])
    return cover.mean(1), supports, cover


def _refine_with_mirror(cam, camera_in_base, model, th, imf, free):
    """Refine (C, 4) poses from the fit's yaw and from its mirror image about the line
    of sight, all in one batch.

    A small planar object seen from one side projects almost the same at relative yaw
    +a and -a; only perspective tells them apart, and a local refinement cannot cross
    from one to the other.  Both starts are refined; the one whose projected edges
    match the image best (outline coverage, then edge RMS) wins; the unrefined pose
    competes too, with a small handicap.

    Returns (theta (C, 4), rms_px (C,)).
    """
    th = np.asarray(th, float).reshape(-1, 4)
    n = len(th)
    los = np.arctan2(camera_in_base.xyz[1] - th[:, 1], camera_in_base.xyz[0] - th[:, 0])
    mirrored = th.copy()
    mirrored[:, 3] = 2 * los - th[:, 3]
    refined, infos = refine_on_edges_batch(cam, camera_in_base, model.points, model.edges,
                                           np.concatenate([th, mirrored]), imf.p1, imf.p2,
                                           free=free)
    cands = np.stack([refined[:n], refined[n:], th], 1)                # (C, 3, 4)
    rms = np.stack([[inf["rms_px"] for inf in infos[:n]], [inf["rms_px"] for inf in infos[n:]],
                    np.full(n, np.nan)], 1)
    uv = project_params(cam, camera_in_base, model.points, cands.reshape(-1, 4))
    scores = _edge_scores(uv, model.edges, imf)[0].reshape(n, 3)
    finite = np.all(np.isfinite(uv), axis=(1, 2)).reshape(n, 3)
    out_t, out_r = th.copy(), np.full(n, np.nan)
    for c in range(n):
        best = None
        for j in range(3):
            if not finite[c, j]:
                continue
            sc = float(scores[c, j])
            # the unrefined pose competes with a small handicap
            key = (round(sc, 3) - 0.0125, -np.inf) if j == 2 else (round(sc, 3), -rms[c, j])
            if best is None or key > best[0]:
                best = (key, j)
        if best is not None:
            out_t[c], out_r[c] = cands[c, best[1]], rms[c, best[1]]
    return out_t, out_r


def _best_of(group, validator, camera_in_base):
    """The alternative that passes the constraints with the highest score."""
    if len(group) == 1:
        return group[0]
    chk = validator.check(PoseArray.from_poses([d.pose_checked or d.pose_base for d in group]),
                          camera_in_base)
    return max(zip(group, chk.ok), key=lambda t: (bool(t[1]), t[0].score))[0]


def _nms(dets, distance, max_iou: float = 0.3):
    """One detection per object: the higher score wins over one that is closer than
    ``distance`` in 3-D or whose image outline overlaps it (bounding-box IoU above
    ``max_iou``) -- two plates on an opaque wall cannot cover each other."""
    def iou(a, b):
        lo = np.maximum(a.min(0), b.min(0))
        hi = np.minimum(a.max(0), b.max(0))
        inter = np.prod(np.clip(hi - lo, 0, None))
        area = lambda c: np.prod(c.max(0) - c.min(0))  # noqa: E731
        return inter / max(area(a) + area(b) - inter, 1e-9)

    out = []
    for d in sorted(dets, key=lambda d: -d.score):
        if all(d.pose_base.distance_to(o.pose_base) >= distance
               and iou(d.corners_px, o.corners_px) <= max_iou for o in out):
            out.append(d)
    return out


def _pnp_poses(cam, camera_in_base, points, fitted_px):
    """The thesis's step 7 input: free solvePnP on each fit's points, in base_link."""
    poses, rms = [], []
    for uv in fitted_px:
        res = cam.solve_pnp(points, uv, method="iterative")
        if res:
            poses.append(camera_in_base.compose(res.pose))
            rms.append(res.reprojection_error_px)
        else:
            poses.append(Pose.identity())
            rms.append(np.inf)
    return (PoseArray.from_poses(poses) if poses else PoseArray.empty()), np.array(rms)
