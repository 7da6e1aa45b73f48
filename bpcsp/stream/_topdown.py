"""Mapped objects verified and refined top-down, all of a frame's at once.

A mapped object's prediction is strong (its pose is known to millimetres, the camera's
from tf): instead of extracting edges bottom-up (Canny, contours, segments) in its
window and matching them, the frame's gradient is measured *across its predicted
outline edges* (correspondence lines, :func:`bpcsp.features.sense_edges`) against the
frame's noise model, and the pose is refined from those measurements by Gauss-Newton
on the point-to-line residuals -- a contour tracker in the manner of RAPiD / SRT3D.

Everything is batched over the frame's objects: the gradient of every object's window
is computed once (the windows packed side by side into one array, one noise sigma),
every object's edge samples are read by one ``cv2.remap`` per round, and the normal
equations of all objects are accumulated in one pass.  The cost scales with the
predicted outline lengths, not with the image or the number of Python calls per
object.

The same residuals give the measurement's covariance the fusion needs (the
``info`` / ``cov`` of :func:`bpcsp.engine.edge_covariance`, the same
noise model: the residuals' robust scale, an inflation for correlated edge pixels
and a systematic half pixel over the outline).

An object is *verified* when, at the refined pose, enough of its predicted outline is
supported (a gradient peak above ``k_sigma`` noise sigmas within ``support_px`` of
the outline), including an edge across its wall (that fixes its position along the
wall): two long edges suffice when tape or a grazing view hides the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..engine import project_params, project_params_jac
from ..features import SensingParams, to_gray
from ..geometry import Camera, Pose

__all__ = ["TopDownParams", "TopDownItem", "TopDownResult", "refine_top_down"]

_MAD = 1.4826


@dataclass(frozen=True)
class TopDownParams:
    """Parameters of :func:`refine_top_down`.

    Attributes
    ----------
    rounds : int
        Sense-and-solve rounds; the last one's sensing verifies.
    radius_px : float
        Half length of the profiles across the predicted edges in the first round
        (later rounds use ``sensing.radius_px``).
    huber_px : float
        Huber threshold of the point-to-line residuals, pixels.
    min_support : float
        Fraction of the valid outline samples that must be supported.
    min_length_px : float
        Supported outline length, pixels, at least.
    min_across_support : float
        Support of the best edge across the wall (vertical edges), at least; the
        position along the wall is measured (not only verified) when every edge
        across it is supported this much.
    max_rms_px : float
        RMS of the supported residuals at the refined pose, at most.
    min_pair_support : float
        Or: two opposite (parallel) edges each supported this much -- the two long
        edges of a taped cover, the top and bottom of a white cover on a white wall
        seen obliquely.  What they leave unmeasured (the position along them) has
        no information in the measurement: the map keeps it.
    max_step_px : float
        The refinement may move the outline by at most this (mean over its points).
    settle_px : float
        When the first round's step moves no found sample by more than this, its
        sensing (offsets from the refined outline) verifies: no second round.
    inflation, systematic_px, min_sigma_px
        The covariance's noise model (as :func:`bpcsp.engine.edge_covariance`).
    margin_px : float
        Each object's gradient window is its predicted outline plus this, the first
        round's profile radius and the blur's and profiles' own pad.
    sensing : SensingParams
    """

    rounds: int = 2
    radius_px: float = 5.0
    huber_px: float = 1.0
    min_support: float = 0.45
    min_length_px: float = 20.0
    min_across_support: float = 0.5
    max_rms_px: float = 1.5
    min_pair_support: float = 0.5
    max_step_px: float = 6.0
    settle_px: float = 1.5
    inflation: float = 4.0
    systematic_px: float = 0.5
    min_sigma_px: float = 0.15
    margin_px: float = 2.0
    sensing: SensingParams = SensingParams()


@dataclass(eq=False)
class TopDownItem:
    """One object to refine: its model outline, the predicted (x, y, z, yaw), the free
    directions ``basis`` (4, f) in (x, y, z, yaw) and their prior sigmas (f,)."""

    points: np.ndarray
    edges: np.ndarray
    theta: np.ndarray
    basis: np.ndarray
    prior_sigma: np.ndarray
    across: np.ndarray          # (E,) bool: edges across the wall (fix s)
    thickness: float = 0.0      # the front face stands this far out along the model's +X
    pairs: tuple = ()           # (i, j) of opposite (parallel) edges
    front: np.ndarray | None = None   # (P, 3) the flat front face's outline (a bevelled
    #                                   plate's: :func:`bpcsp.engine.front_face_points`);
    #                                   None: ``points`` moved ``thickness`` along +X


@dataclass(eq=False)
class TopDownResult:
    """What the refinement of one item gave (``ok``: verified)."""

    ok: bool
    theta: np.ndarray
    corners_px: np.ndarray
    support: float
    length_px: float
    rms_px: float
    n_points: int
    info4: np.ndarray | None      # (4, 4) information of (x, y, z, yaw), noise-scaled
    sigma_px: float
    edge_support: np.ndarray
    reason: str = ""
    partial: bool = False       # verified by a pair of opposite edges only
    theta_data: np.ndarray | None = None   # what the image alone says (no prior)


class _Atlas:
    """The gradient of several image windows packed side by side in one array (each
    window with its own margin for the blur and the profiles), so one blur, one Sobel
    pass and one remap serve all of them (as :class:`bpcsp.features.FrameGradient`:
    blur, 3x3 Sobel / 8, gray levels per pixel)."""

    def __init__(self, image, rois, params: SensingParams):
        h, w = image.shape[:2]
        pad = int(np.ceil(3 * params.blur_sigma + params.radius_px + 3))
        boxes, shift = [], []
        x_at, hh = 0, 0
        for (x0, y0, x1, y1) in rois:
            xa = max(0, int(np.floor(x0)) - pad)
            ya = max(0, int(np.floor(y0)) - pad)
            xb = min(w, int(np.ceil(x1)) + pad)
            yb = min(h, int(np.ceil(y1)) + pad)
            if xb - xa < 5 or yb - ya < 5:
                xa, ya, xb, yb = 0, 0, 5, 5
            boxes.append((xa, ya, xb, yb, x_at))
            # a window's pixel (x, y) is the atlas's (x - xa + x_at, y - ya)
            shift.append((x_at - xa, -ya))
            x_at += xb - xa + pad
            hh = max(hh, yb - ya)
        crops = [to_gray(image[ya:yb, xa:xb]) for xa, ya, xb, yb, _ in boxes]
        gray = np.zeros((hh, max(x_at, 1)), np.float32)
        for (xa, ya, xb, yb, xo), crop in zip(boxes, crops):
            gray[:yb - ya, xo:xo + xb - xa] = crop
        if params.blur_sigma > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), params.blur_sigma)
        gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
        gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
        # the gradient noise (robust MAD of the components) on the windows, every
        # second pixel, not on the empty gaps between them
        parts = []
        for xa, ya, xb, yb, xo in boxes:
            parts.append(gx[1:yb - ya - 1:2, xo + 1:xo + xb - xa - 1:2].ravel())
            parts.append(gy[1:yb - ya - 1:2, xo + 1:xo + xb - xa - 1:2].ravel())
        vals = np.abs(np.concatenate(parts))
        sigma = _MAD * float(np.median(vals)) if vals.size else 0.0
        self.sigma = max(sigma, params.min_sigma)
        self.g = cv2.merge([gx, gy])
        self.shift = np.array(shift, float)


def _segments(items, thetas, camera, cam):
    """Projected silhouettes of all items: p1, p2 (M, 2), owner (M,), ja, jb (M, 2, 4)
    (the Jacobians of the ends), corners (list of (P, 2), the model's outline); one
    projection for all.

    Each outline edge is sensed where the plate's silhouette is (as
    :func:`bpcsp.features.silhouette_segments`): the outer of the edge at the wall and
    its copy on the front face.  Seen obliquely the two differ by the thickness over
    the tangent of the view angle -- at 80 degrees a 6-mm plate's front edge is 34 mm
    along the wall from its back edge in the image's terms.  A bevelled plate's front
    face is its outline inset by the bevel (``TopDownItem.front``): without the inset
    the far side's edge is predicted a bevel too far out, which biased the position
    along the wall by up to 6 mm at 60 degrees where the near side is not seen."""
    groups = {}
    for k, it in enumerate(items):
        groups.setdefault((id(it.points), id(it.edges), float(it.thickness), id(it.front)),
                          []).append(k)
    th_all = np.asarray(thetas, float).reshape(-1, 4)
    n = len(items)
    p1s, p2s, own, jas, jbs = [], [], [], [], []
    corners = [None] * n
    for ks in groups.values():
        it = items[ks[0]]
        back = np.asarray(it.points, float)
        if it.front is not None:
            front = np.asarray(it.front, float)
        else:
            front = back.copy()
            front[:, 0] += float(it.thickness)
        pts = np.concatenate([back, front])
        th = th_all[ks]
        # lens distortion: forward differences
        uv, jac = project_params_jac(camera, cam, pts, th, differences=1e-6)
        npt = len(back)
        e = np.asarray(it.edges)
        ub, uf = uv[:, :npt], uv[:, npt:]
        centre = ub.mean(1, keepdims=True)
        mb = 0.5 * (ub[:, e[:, 0]] + ub[:, e[:, 1]])                       # (g, E, 2)
        mf = 0.5 * (uf[:, e[:, 0]] + uf[:, e[:, 1]])
        d = ub[:, e[:, 1]] - ub[:, e[:, 0]]
        nrm = np.stack([-d[..., 1], d[..., 0]], -1)
        out = np.sign(np.einsum("gek,gek->ge", mb - centre, nrm))[..., None] * nrm
        use_front = np.einsum("gek,gek->ge", mf - mb, out) > 0              # (g, E)
        i0 = e[None, :, 0] + np.where(use_front, npt, 0)
        i1 = e[None, :, 1] + np.where(use_front, npt, 0)
        rows = np.arange(len(ks))[:, None]
        p1s.append(uv[rows, i0].reshape(-1, 2))
        p2s.append(uv[rows, i1].reshape(-1, 2))
        jas.append(jac[rows, i0].reshape(-1, 2, 4))
        jbs.append(jac[rows, i1].reshape(-1, 2, 4))
        own.append(np.repeat(np.asarray(ks), len(e)))
        for i, k in enumerate(ks):
            corners[k] = ub[i]
    owner = np.concatenate(own)
    # owner-major order (each item's edges together, in edge order)
    order = np.argsort(owner, kind="stable")
    return (np.concatenate(p1s)[order], np.concatenate(p2s)[order], owner[order],
            np.concatenate(jas)[order], np.concatenate(jbs)[order], corners)


@dataclass(eq=False)
class _Sensed:
    seg: np.ndarray         # (S,) the segment of each sample
    t: np.ndarray           # (S,) its position along the segment (0..1)
    normal: np.ndarray      # (S, 2)
    valid: np.ndarray
    found: np.ndarray
    offset: np.ndarray      # NaN unless found
    supported: np.ndarray
    n_per: np.ndarray       # (M,) samples per segment


def _sense(atlas: _Atlas, p1, p2, owner, centres, radius_px, params: SensingParams
           ) -> _Sensed:
    """The gradient across the predicted segments (as :func:`bpcsp.features.sense_edges`
    with ``choose_sign``: a plate is brighter or darker than its wall all round, so the
    polarity is known up to one sign per object), all objects in one remap."""
    n_obj = len(centres)
    d = p2 - p1
    length = np.hypot(d[:, 0], d[:, 1])
    ok_seg = np.isfinite(length) & (length > 1e-6)
    safe = np.where(ok_seg, length, 1.0)
    nrm = np.stack([-d[:, 1], d[:, 0]], 1) / safe[:, None]
    n_per = np.where(ok_seg, np.maximum(1, np.round(np.nan_to_num(length) / params.step_px)),
                     0).astype(np.int64)
    seg = np.repeat(np.arange(len(p1)), n_per)
    start = np.cumsum(n_per) - n_per
    t = (np.arange(len(seg)) - start[seg] + 0.5) / np.maximum(n_per[seg], 1)
    sh = atlas.shift[owner]
    base = (p1 + sh)[seg] + t[:, None] * d[seg]
    nr = nrm[seg]
    k = int(round(radius_px / params.profile_step_px))
    taps = (np.arange(-k, k + 1) * params.profile_step_px).astype(np.float32)
    tx = (base[:, 0:1] + taps[None] * nr[:, 0:1]).astype(np.float32)
    ty = (base[:, 1:2] + taps[None] * nr[:, 1:2]).astype(np.float32)
    gh, gw = atlas.g.shape[:2]
    valid = (np.minimum(tx[:, 0], tx[:, -1]) >= 1) & (np.maximum(tx[:, 0], tx[:, -1]) <= gw - 2) \
        & (np.minimum(ty[:, 0], ty[:, -1]) >= 1) & (np.maximum(ty[:, 0], ty[:, -1]) <= gh - 2)
    if len(seg):
        vals = cv2.remap(atlas.g, tx, ty, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0)
    else:
        vals = np.zeros((0, 2 * k + 1, 2), np.float32)
    nr32 = nr.astype(np.float32)
    proj = vals[..., 0] * nr32[:, 0:1] + vals[..., 1] * nr32[:, 1:2]
    side = np.sign(np.einsum("ij,ij->i", centres[owner] + sh - (p1 + sh + 0.5 * d), nrm))
    signed = proj * side[seg][:, None].astype(np.float32)
    rows = np.arange(len(seg))
    so = owner[seg]
    best = None
    for sign in (1.0, -1.0):
        resp = signed if sign > 0 else -signed
        j = np.argmax(resp, axis=1) if len(seg) else np.zeros(0, int)
        peak = resp[rows, j]
        inner = (j > 0) & (j < 2 * k)
        jj = np.clip(j, 1, 2 * k - 1)
        a, b, c = resp[rows, jj - 1], peak, resp[rows, jj + 1]
        b = resp[rows, jj]
        den = a - 2 * b + c
        frac = np.where(inner & (den < 0), 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
        off = (j + np.clip(frac, -0.5, 0.5) - k) * params.profile_step_px
        found = valid & inner & (peak >= params.k_sigma * atlas.sigma)
        sup = found & (np.abs(off) <= params.support_px)
        if best is None:
            best = (off, found, sup)
        else:
            flip = (np.bincount(so, sup, n_obj) > np.bincount(so, best[2], n_obj))[so]
            best = tuple(np.where(flip, x, y) for x, y in zip((off, found, sup), best))
    off, found, sup = best
    return _Sensed(seg, t, nr, valid, found, np.where(found, off, np.nan), sup, n_per)


def _sample_jacobian(res: _Sensed, ja, jb):
    """(S, 4): d(normal offset of each sample's predicted point) / d(x, y, z, yaw)."""
    t = res.t
    j = (1.0 - t)[:, None, None] * ja[res.seg] + t[:, None, None] * jb[res.seg]
    nr = res.normal
    return nr[:, 0:1] * j[:, 0] + nr[:, 1:2] * j[:, 1]


def refine_top_down(image: np.ndarray, camera: Camera, cam: Pose, items: list,
                    params: TopDownParams | None = None) -> list:
    """Refine and verify every item from its prediction (see the module notes).

    Parameters
    ----------
    image : ndarray
        The frame (BGR or gray).
    camera, cam : the camera and its pose in the fixed frame.
    items : list of TopDownItem

    Returns
    -------
    list of TopDownResult, one per item.
    """
    p = params or TopDownParams()
    n = len(items)
    if n == 0:
        return []
    thetas = [np.asarray(it.theta, float).copy() for it in items]
    seg = _segments(items, thetas, camera, cam)
    p1, p2, owner, ja, jb, corners = seg
    m = p.margin_px + p.radius_px
    rois = []
    for c in corners:
        rois.append((c[:, 0].min() - m, c[:, 1].min() - m, c[:, 0].max() + m + 1,
                     c[:, 1].max() + m + 1))
    atlas = _Atlas(image, rois, p.sensing)
    wide = max(p.radius_px, p.sensing.radius_px)
    start_uv = [c.copy() for c in corners]
    # the free components of all items padded to the widest basis (a padded component
    # has a zero column and a unit prior: its step is zero), solved in one batch
    f = max(np.asarray(it.basis).shape[1] for it in items)
    bases = np.zeros((n, 4, f))
    prior = np.tile(np.eye(f), (n, 1, 1))
    for k, it in enumerate(items):
        bk = np.asarray(it.basis, float)
        bases[k, :, :bk.shape[1]] = bk
        prior[k, :bk.shape[1], :bk.shape[1]] = np.diag(
            1.0 / np.square(np.asarray(it.prior_sigma, float)))
    z = np.zeros((n, f))                  # the free components' steps from the prediction
    th_stack = np.array(thetas)
    kk = np.arange(n)
    res = None
    for rnd in range(p.rounds):
        # the last round's sensing is also the verification (at the pose it started
        # from; its own step is a fraction of a pixel)
        centres = np.array([c.mean(0) for c in corners])
        res = _sense(atlas, p1, p2, owner, centres,
                     wide if rnd == 0 else p.sensing.radius_px, p.sensing)
        ok = res.found
        so = owner[res.seg]
        jn = _sample_jacobian(res, ja, jb)
        r = np.where(ok, res.offset, 0.0)
        w = np.where(ok, np.minimum(1.0, p.huber_px / np.maximum(np.abs(r), 1e-9)), 0.0)
        # every sample stands for step length of the outline
        step = (np.hypot(*(p2 - p1).T) / np.maximum(res.n_per, 1))[res.seg]
        w = w * step
        onehot = (so[:, None] == kk[None]).astype(float)                   # (S, n)
        a = np.einsum("sk,si,sj->kij", onehot * w[:, None], jn, jn)
        b = np.einsum("sk,si->ki", onehot * (w * r)[:, None], jn)
        lhs = np.einsum("kia,kij,kjb->kab", bases, a, bases) + prior
        rhs = np.einsum("kia,ki->ka", bases, b) - np.einsum("kab,kb->ka", prior, z)
        try:
            delta = np.linalg.solve(lhs, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        z = z + delta
        th_stack = th_stack + np.einsum("kia,ka->ki", bases, delta)
        a_data = lhs - prior
        thetas = list(th_stack)
        if rnd < p.rounds - 1:
            # settled (the step moves no found sample by more than settle_px): this
            # round's sensing, its offsets taken from the refined outline, verifies
            disp = np.einsum("si,sia,sa->s", jn, bases[so], delta[so])
            if p.settle_px > 0 and np.all(np.abs(disp[ok]) <= p.settle_px):
                off = res.offset - disp
                res.offset = off
                res.supported = res.found & (np.abs(np.nan_to_num(off, nan=np.inf))
                                             <= p.sensing.support_px)
                break
            p1, p2, owner, ja, jb, corners = _segments(items, thetas, camera, cam)
    # the estimate of the image alone (to be fused: the prior is the map, and the map
    # must not be measured by itself): at the optimum A (z - z_data) + prior z = 0
    theta_data = [None] * n
    if res is not None and p.rounds > 0:
        try:
            z_data = z + np.linalg.solve(a_data + 1e-3 * prior,
                                         np.einsum("kab,kb->ka", prior, z)[..., None])[..., 0]
            th_d = np.array([np.asarray(it.theta, float) for it in items]) + \
                np.einsum("kia,ka->ki", bases, z_data)
            theta_data = list(th_d)
        except np.linalg.LinAlgError:
            pass
    sup = res.supported
    so = owner[res.seg]
    jn = _sample_jacobian(res, ja, jb)
    step = (np.hypot(*(p2 - p1).T) / np.maximum(res.n_per, 1))[res.seg]
    n_valid_e = np.bincount(res.seg, res.valid, len(p1))
    edge_sup = np.bincount(res.seg, sup, len(p1)) / np.maximum(n_valid_e, 1)
    # the outlines at the refined pose (one projection per model)
    corners = [None] * n
    by_model = {}
    for k, it in enumerate(items):
        by_model.setdefault(id(it.points), []).append(k)
    for ks in by_model.values():
        uv = project_params(camera, cam, items[ks[0]].points, th_stack[ks])
        for i, k in enumerate(ks):
            corners[k] = uv[i]
    out = []
    edge_start = np.cumsum([0] + [len(it.edges) for it in items])
    for k, it in enumerate(items):
        sel = sup & (so == k)
        valid_k = res.valid & (so == k)
        es = edge_sup[edge_start[k]:edge_start[k + 1]]
        length = float(step[sel].sum())
        support = float(sel.sum() / max(valid_k.sum(), 1))
        r = res.offset[sel]
        rms = float(np.sqrt(np.mean(r ** 2))) if len(r) else float("nan")
        moved = float(np.mean(np.linalg.norm(corners[k] - start_uv[k], axis=1)))
        reason = ""
        pair = any(min(es[i], es[j]) >= p.min_pair_support for i, j in it.pairs)
        # the position along the wall is measured when both edges across it show
        # (one side alone is biased by a bevel, a shadow or the tape's edge)
        full = support >= p.min_support and not (
            it.across.any() and float(es[it.across].min()) < p.min_across_support)
        if support < p.min_support and not pair:
            reason = f"support {support:.2f}"
        elif length < p.min_length_px:
            reason = f"length {length:.0f} px"
        elif not np.isfinite(rms) or rms > p.max_rms_px:
            reason = f"rms {rms:.2f} px"
        elif it.across.any() and float(es[it.across].max()) < p.min_across_support \
                and not pair:
            reason = "no edge across the wall"
        elif moved > p.max_step_px:
            reason = f"moved {moved:.1f} px"
        info4, sigma = None, float("nan")
        if len(r) >= 3:
            med = np.median(r)
            sigma = max(_MAD * float(np.median(np.abs(r - med))), p.min_sigma_px)
            wk = step[sel]
            info = np.einsum("s,si,sj->ij", wk, jn[sel], jn[sel])
            scale = sigma ** 2 * p.inflation + p.systematic_px ** 2 * length
            info4 = info / scale
        out.append(TopDownResult(ok=not reason and info4 is not None, theta=thetas[k],
                                 corners_px=corners[k], support=support, length_px=length,
                                 rms_px=rms, n_points=int(sel.sum()), info4=info4,
                                 sigma_px=sigma, edge_support=np.asarray(es),
                                 reason=reason or ("" if info4 is not None else "points"),
                                 partial=not full, theta_data=theta_data[k]))
    return out
